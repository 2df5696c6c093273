"""Where the memory of a model build goes: peak and retained bytes per stage, per coordinate.

    python benchmarks/build_memory.py [--sizes 64 128] [--petsc]
    python benchmarks/build_memory.py --sizes 64 --petsc --ranks 2   (each child under mpiexec -n 2)

The problem is the static benchmark of benchmarks/plates_at_scale.py (a clamped square bfs_plate
under its weight). Every size runs in a fresh child process. Stages: the Model (nodes, elements,
constraints), ``Model.build()`` (numbering, constraint elimination, element buffers, the
pattern, the mass matrix), the set-up of the engine (the native engine's context, or with
``--petsc`` the PETSc engine's distributed objects), and one static solve. For each: the peak of
the Python heap during the stage (tracemalloc: numpy's arrays are traced, the C libraries'
— CHOLMOD, MUMPS, PETSc — are not) and what the stage leaves allocated, both in bytes per
coordinate of the model; then the process's peak resident memory (getrusage) after the stage,
which includes the C libraries. Below the table: the largest arrays the built System holds.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _held(obj, prefix: str, out: dict, seen: set, depth: int = 0) -> None:
    """numpy arrays reachable from obj's attributes (lists, tuples, dicts followed), by name."""
    import numpy as np
    if id(obj) in seen or depth > 4:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        base = obj if obj.base is None else None
        if base is not None:
            out[prefix] = out.get(prefix, 0) + obj.nbytes
        return
    if isinstance(obj, (list, tuple)):
        for k, v in enumerate(obj):
            _held(v, f"{prefix}[]", out, seen, depth + 1)
    elif isinstance(obj, dict):
        for k, v in list(obj.items())[:64]:
            _held(v, f"{prefix}.{k}" if isinstance(k, str) else f"{prefix}{{}}", out, seen, depth + 1)
    elif hasattr(obj, "__dict__") and type(obj).__module__.startswith("ancfgen"):
        for k, v in vars(obj).items():
            _held(v, f"{prefix}.{k}", out, seen, depth + 1)


def child(n: int, petsc: bool) -> None:
    from petsc_solvers import PLATE
    from ancfgen.runtime.model import Model
    from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge
    from ancfgen.runtime.static import solve_static
    from ancfgen.runtime.element import load_element
    load_element("bfs_plate")  # the kernels' module, outside the figures
    rank = 0
    if petsc:
        from ancfgen.runtime.petsc_engine import petsc as _p
        PETSc = _p()
        rank = PETSc.COMM_WORLD.getRank()
    rows = []
    tracemalloc.start()

    def stage(name, fn):
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        c0 = time.process_time()
        out = fn()
        cpu = time.process_time() - c0
        cur, peak = tracemalloc.get_traced_memory()
        rows.append(dict(stage=name, peak=peak - before, kept=cur - before, total=cur, cpu=cpu, rss=_rss_mb()))
        return out

    p = PLATE

    def make():
        m = Model(3)
        mesh = add_plate_rectangle(m, "bfs_plate", n, n, p["a"], p["a"], E=p["E"], nu=p["nu"], h=p["h"],
                                   rhoh=p["rho"] * p["h"])
        for e in ("left", "right", "bottom", "top"):
            clamp_edge(m, mesh, e)
        m.add_gravity((0.0, 0.0, -9.81))
        return m

    m = stage("model", make)
    s = stage("build", m.build)
    if petsc:
        from ancfgen.runtime.petsc_engine import _context
        stage("engine set-up", lambda: _context(s))
        stage("static solve", lambda: solve_static(s, engine="petsc"))
    else:
        from ancfgen.runtime.native import _Lease
        stage("  pattern", lambda: s.pattern)
        stage("  mass", lambda: s.M_data)
        stage("  CHOLMOD", lambda: s.pattern.cholmod)

        def setup():
            with _Lease(s):
                pass
        stage("engine set-up", setup)
        stage("static solve", lambda: solve_static(s))
    held: dict = {}
    _held(s, "system", held, set())
    top = sorted(held.items(), key=lambda kv: -kv[1])[:12]
    res = dict(n=n, rank=rank, coords=int(s.n), free=int(s.free.size), rows=rows, held=top)
    if petsc:
        allr = PETSc.COMM_WORLD.tompi4py().gather(res, root=0)
        if rank == 0:
            print(json.dumps(allr))
    else:
        print(json.dumps([res]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--petsc", action="store_true", help="the PETSc engine (run under mpiexec for ranks)")
    ap.add_argument("--ranks", type=int, default=1, help="MPI ranks of each --petsc child (mpiexec -n)")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        child(a.child, a.petsc)
        return
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    for n in a.sizes:
        cmd = [sys.executable, os.path.abspath(__file__), "--child", str(n)] + (["--petsc"] if a.petsc else [])
        if a.petsc and a.ranks > 1:
            cmd = ["mpiexec", "-n", str(a.ranks)] + cmd
        pr = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if pr.returncode:
            print(pr.stderr[-3000:], file=sys.stderr)
            continue
        for res in json.loads([ln for ln in pr.stdout.splitlines() if ln.startswith("[")][-1]):
            N = res["coords"]
            print(f"\n{n} × {n} bfs_plate, {N} coordinates ({res['free']} free), rank {res['rank']}")
            print(f"  {'stage':<16} {'peak B/coord':>12} {'kept B/coord':>12} {'heap MB':>9} {'CPU s':>7} {'peak RSS MB':>11}")
            for r in res["rows"]:
                print(f"  {r['stage']:<16} {r['peak'] / N:>12.0f} {r['kept'] / N:>12.0f} {r['total'] / 2**20:>9.1f} "
                      f"{r['cpu']:>7.2f} {r['rss']:>11.0f}")
            print("  largest arrays held by the System (B/coord): "
                  + ", ".join(f"{k.removeprefix('system.')} {v / N:.0f}" for k, v in res["held"][:8]))


if __name__ == "__main__":
    main()
