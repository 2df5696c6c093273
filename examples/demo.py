"""``ancfgen demo``: generate, check and simulate — the project's main job.

1. generate: re-derive the built-in elements from their prototypes and compare them with the
   shipped kernels in generated/ (byte for byte);
2. build/load: compile (or load from the cache) the kernels;
3. check: the paper's invariants (``ancfgen check``) on every shipped element;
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


from ancfgen.examples._report import Row, print_table

EXAMPLES = ["cantilever_gravity", "elastica", "pendulum", "cantilever_frequencies", "spatial_cable", "plate",
            "timoshenko"]


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def step_generate() -> list[Row]:
    from ancfgen.generator.pipeline import generate_many
    from ancfgen.generator.registry import builtin_specs
    from ancfgen.runtime.element import load_element
    rows = []
    specs = sorted(builtin_specs().items())
    for (name, _), (rendered, dt) in zip(specs, generate_many([job for _, job in specs])):  # one worker per core
        shipped = load_element(name)
        same = sum(int((shipped.directory / fn).read_text(encoding="utf-8") == txt) for fn, txt in rendered.files.items())
        rows.append(Row(f"generate {name}: files identical to generated/{name}", same, len(rendered.files), dt, "files",
                        f"jacobian ops {rendered.manifest['op_counts']['jacobian']['after_cse']} after CSE", 0.0))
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


def _check_one(name: str, seed: int) -> tuple[int, list[str], float]:
    """(number of checks, ids of the failed ones, seconds) of ``ancfgen check name``."""
    from ancfgen.generator.check import run_checks, subjects
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as work:
        checks = [c for subj in subjects(name, None, None, Path(work)) for c in run_checks(subj, seed)]
    return len(checks), [c.id for c in checks if not c.passed], time.perf_counter() - t0


def step_check(names: list[str], seed: int = 1) -> list[Row]:
    """The paper's invariants (``ancfgen check``) on each element: one row per element, listing any
    check that fails. Elements are independent: one forked worker per core."""
    from ancfgen.generator.pipeline import run_in_workers
    results = run_in_workers(_check_one, [(name, seed) for name in names])
    rows = []
    for name, (n, failed, dt) in zip(names, results):
        rows.append(Row(f"check {name}: invariants that hold (ancfgen check {name})", n - len(failed), n, dt,
                        "checks", "failed: " + ", ".join(failed) if failed else "all pass", 0.0))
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
    from ancfgen.runtime.element import available
    names = [d.name for d in available()]
    if args.quick:  # one element of each kind
        names = [n for n in names if n in ("planar_beam", "spatial_cable", "acm_plate_linear")]
    _say(f"[3/4] check: the paper's invariants on {', '.join(names)} …")
    rows += step_check(names)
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
