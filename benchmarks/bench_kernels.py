"""Kernel throughput: µs per element for the batched force and force + Jacobian kernels, with the
op counts from the manifest and what they mean as a fraction of the machine's scalar peak.

Also times generation, a cold compile and a warm cache load of the beam elements (each in a fresh
process, as users meet them).

    python benchmarks/bench_kernels.py [--n 10000] [--repeat 50] [--elements planar_beam spatial_cable] [--json PATH]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def _state(el, n, rng):
    """A batch of large-deformation states around a straight reference."""
    par_row = {"L": 0.1, "EA": 2.1e7, "EI": 175.0, "kGA": 6.7e6, "rhoA": 0.785, "a": 0.1, "b": 0.1, "E": 2.1e11, "nu": 0.3,
               "h": 0.01, "rho": 7850.0, "rhoh": 78.5}
    par = np.array([[par_row.get(p, 1.0) for p in el.params]] * n)
    q0 = np.zeros(el.ndof)
    q = q0 + 0.05 * rng.standard_normal((n, el.ndof))
    for (node, vec, comp), idx in el.local_index.items():
        if vec in ("r_x", "d") and comp == 0:  # the director of a shear beam is the unit tangent
            q[:, idx] += 1.0
        if vec == "r_y" and comp == 1:
            q[:, idx] += 1.0
    e0 = np.zeros((n, el.n_measures))
    return np.ascontiguousarray(q), e0, np.ascontiguousarray(par)


def time_kernels(name: str, n: int, repeat: int) -> dict:
    from ancfgen.runtime.element import load_element
    el = load_element(name)
    rng = np.random.default_rng(0)
    q, e0, par = _state(el, n, rng)
    f = np.empty((n, el.ndof))
    K = np.empty((n, el.ndof, el.ndof))
    p = el.ptr
    pq, pe, pp, pf, pK = p(q), p(e0), p(par), p(f, True), p(K, True)
    force, jac = el.kernel("force"), el.kernel("jacobian")
    out = {"element": name, "ndof": el.ndof, "n": n}
    for label, call in (("force", lambda: force(n, pq, pe, pp, pf)), ("force+jacobian", lambda: jac(n, pq, pe, pp, pf, pK))):
        call()
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            call()
            ts.append(time.perf_counter() - t0)
        out[label] = float(np.median(ts)) / n * 1e6
    ops = el.manifest["op_counts"]
    nqp = {t.name: t.nqp for t in el.terms}
    out["ops_force"] = sum(v["after_cse"] * nqp[t] for t, v in ops["force"]["per_term"].items())
    out["ops_jacobian"] = sum(v["after_cse"] * nqp[t] for t, v in ops["jacobian"]["per_term"].items())
    return out


def _fresh(code: str, env=None) -> float:
    """Seconds a snippet takes in a fresh interpreter (measured inside it)."""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def time_pipeline(names: list[str]) -> dict:
    out = {}
    gen = ("import time\nfrom ancfgen.generator.registry import builtin_specs\nfrom ancfgen.generator.pipeline import generate\n"
           f"specs = builtin_specs()\nt = time.perf_counter()\nfor n in {names!r}: generate(*specs[n])\nprint(time.perf_counter() - t)")
    out["generate"] = _fresh(gen)
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, ANCFGEN_CACHE_DIR=cache)
        imp = "import time\nt0 = time.perf_counter()\nfrom ancfgen.runtime.element import load_element\n"
        load = imp + f"t = time.perf_counter()\ne = load_element({names[0]!r}); e.lib\nprint(time.perf_counter() - t)"
        out["cold compile (one element)"] = _fresh(load, env)
        out["warm load (cache hit, after import)"] = _fresh(load, env)
        out["import ancfgen.runtime (numpy, cffi)"] = _fresh(imp + "print(time.perf_counter() - t0)", env)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--elements", nargs="*", default=["planar_beam", "spatial_cable"])
    ap.add_argument("--json")
    args = ap.parse_args()
    rows = [time_kernels(e, args.n, args.repeat) for e in args.elements]
    print(f"Kernel throughput, batched over n = {args.n} elements (median of {args.repeat} calls)")
    print(f"{'element':<16}{'DOF':>5}{'force µs/el':>13}{'ops':>7}{'f+J µs/el':>12}{'ops':>7}{'GFlop/s f':>11}{'GFlop/s f+J':>13}")
    for r in rows:
        gf = r["ops_force"] / r["force"] / 1e3
        gj = r["ops_jacobian"] / r["force+jacobian"] / 1e3
        print(f"{r['element']:<16}{r['ndof']:>5}{r['force']:>13.3f}{r['ops_force']:>7}{r['force+jacobian']:>12.3f}"
              f"{r['ops_jacobian']:>7}{gf:>11.2f}{gj:>13.2f}")
    print("ops = sympy count_ops of the CSE'd W-derivative blocks × quadrature points (the chain-rule loops come on top);")
    print("targets (issue 2, planar beam): force ≤ 0.15 µs, force + Jacobian ≤ 0.8 µs per element")
    pipe = time_pipeline(args.elements)
    print("\nPipeline (fresh processes)")
    for k, v in pipe.items():
        print(f"  {k:<34}{v * 1e3:>9.1f} ms")
    print("targets: generate both beams ≤ 5 s, compile one ≤ 3 s, load from the cache ≤ 50 ms")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"kernels": rows, "pipeline": pipe}, fh, indent=2)


if __name__ == "__main__":
    main()
