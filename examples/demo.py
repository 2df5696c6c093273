"""``ancfgen demo``: generate, check and simulate — the project's main job.

1. generate: re-derive the built-in elements from their prototypes and compare them with the
   shipped kernels in generated/ (byte for byte);
2. build/load: compile (or load from the cache) the kernels;
3. check: rigid-motion invariance and finite-difference consistency of every shipped kernel;
4. simulate: run the examples and print one table (case, result, reference, error, time),
   writing the plots into the output folder.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ancfgen.examples._report import Row, print_table

EXAMPLES = ["cantilever_gravity", "elastica", "pendulum", "cantilever_frequencies", "spatial_cable", "plate"]


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def step_generate() -> list[Row]:
    from ancfgen.generator.pipeline import generate
    from ancfgen.generator.registry import builtin_specs
    from ancfgen.runtime.element import load_element
    rows = []
    for name, (spec, src) in sorted(builtin_specs().items()):
        t0 = time.perf_counter()
        g = generate(spec, src)
        dt = time.perf_counter() - t0
        shipped = load_element(name)
        same = sum(int((shipped.directory / fn).read_text(encoding="utf-8") == txt) for fn, txt in g.rendered.files.items())
        rows.append(Row(f"generate {name}: files identical to generated/{name}", same, len(g.rendered.files), dt, "files",
                        f"jacobian ops {g.rendered.manifest['op_counts']['jacobian']['after_cse']} after CSE", 0.0))
    return rows


def step_build() -> list[Row]:
    from ancfgen.runtime.element import available, Element
    rows = []
    for d in available():
        el = Element(d)
        t0 = time.perf_counter()
        mod = el.module
        rows.append(Row(f"build {el.name}: {'cache hit' if mod.cache_hit else 'compiled'}", 1.0, 1.0,
                        time.perf_counter() - t0, "", str(mod.path.parent)))
    return rows


def _random_rotation(rng, m: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((m, m)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    return Q


def step_check(seed: int = 1) -> list[Row]:
    """Invariants on every shipped beam kernel: rigid motions of a straight reference give zero
    force; central differences of the energy give the force, and of the force the Jacobian."""
    from ancfgen.runtime.element import available, Element
    rng = np.random.default_rng(seed)
    rows = []
    for d in available():
        el = Element(d)
        if el.dim != 1:
            continue
        t0 = time.perf_counter()
        m, L = el.m, 0.7
        par = np.array([L, 1e3, 2.0, 1.0])[: len(el.params)]
        r1, t = np.zeros(m), np.eye(m)[0]
        q0 = np.concatenate([r1, t, r1 + L * t, t])
        e0 = el.measures(q0, par)
        Rm = _random_rotation(rng, m)
        qr = np.concatenate([Rm @ v for v in q0.reshape(-1, m)]) + np.tile(rng.standard_normal(m), 4) * np.repeat([1, 0, 1, 0], m)
        f_rigid = float(np.max(np.abs(el.force(qr, e0, par))))
        rows.append(Row(f"check {el.name}: |f| under a random rigid motion", f_rigid, 0.0, time.perf_counter() - t0,
                        "N", "", 1e-9))
        q = q0 + 0.2 * rng.standard_normal(q0.size)
        f, K = el.force_jacobian(q, e0, par)
        h = 1e-6
        fd = np.array([(el.energy(q + h * e, e0, par)[0] - el.energy(q - h * e, e0, par)[0]) / (2 * h) for e in np.eye(q.size)])
        Kd = np.array([(el.force(q + h * e, e0, par)[0] - el.force(q - h * e, e0, par)[0]) / (2 * h) for e in np.eye(q.size)]).T
        rows.append(Row(f"check {el.name}: energy → force, central differences", float(np.max(np.abs(fd - f[0]))),
                        0.0, 0.0, "", f"relative to |f| = {np.max(np.abs(f)):.3g}", 1e-5 * float(np.max(np.abs(f)))))
        rows.append(Row(f"check {el.name}: force → Jacobian, central differences", float(np.max(np.abs(Kd - K[0]))),
                        0.0, 0.0, "", f"relative to |K| = {np.max(np.abs(K)):.3g}", 1e-5 * float(np.max(np.abs(K)))))
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ancfgen demo", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="ancfgen-demo", help="folder for plots and the table (default: ./ancfgen-demo)")
    p.add_argument("--quick", action="store_true", help="fewer refinements and shorter runs")
    p.add_argument("--no-generate", action="store_true", help="skip re-deriving the built-in elements")
    args = p.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    try:
        import matplotlib  # noqa: F401
        plots = True
    except ImportError:
        plots = False
        _say("matplotlib is not installed: no plots (pip install 'ancfgen[plot]')")
    rows: list[Row] = []
    t_all = time.perf_counter()
    if not args.no_generate:
        _say("[1/4] generate: re-deriving the built-in elements from their prototypes …")
        rows += step_generate()
    _say("[2/4] build: compiling or loading the kernels …")
    rows += step_build()
    _say("[3/4] check: invariants of the kernels …")
    rows += step_check()
    _say("[4/4] simulate: " + ", ".join(EXAMPLES))
    for name in EXAMPLES:
        _say(f"  … {name}")
        mod = importlib.import_module(f"ancfgen.examples.{name}")
        rows += mod.run(out if plots else None, quick=args.quick)
    print_table(rows)
    with open(out / "results.txt", "w", encoding="utf-8") as fh:
        print_table(rows, fh)
    failed = [r for r in rows if not r.ok]
    print(f"\n{len(rows) - len(failed)} of {len(rows)} rows within tolerance; total {time.perf_counter() - t_all:.1f} s")
    print(f"plots and results.txt written to {out}" if plots else f"results.txt written to {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
