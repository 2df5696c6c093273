"""Peak resident memory per rank of the PETSc engine on 1, 2 and 4 ranks: the replicated build
(every rank builds the whole Model and System, today's path) against the distributed build
(``DistributedPlateGrid``: each rank builds only its partition and a halo).

    python benchmarks/parallel_memory.py [--sizes 128 256] [--ranks 1 2 4] [--modes replicated distributed]
                                         [--solve] [--json out.json]

The plate is the static benchmark of benchmarks/plates_at_scale.py: a square bfs_plate, 1 m,
h = 10 mm, clamped on all edges, under its weight. Every measurement is a fresh
``mpiexec -n R python parallel_memory.py --child ...``; each rank reports its peak RSS (getrusage)
after loading PETSc (a constant of every rank: the libraries), after the build, after the engine's
set-up (its local pattern, the matrix, the near-null space) and after one tangent and residual
assembly at the reference state. ``--solve`` adds a static solve with MUMPS (one load step, full
Newton), whose factors then dominate the peak: they are split over the ranks by MUMPS on both paths.
Memory is meaningful on an oversubscribed machine; the times printed are not.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def _env() -> dict:
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


def _rss() -> float:
    """Peak RSS of this process so far, MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child(n: int, mode: str, solve: bool) -> None:
    import numpy as np
    from ancfgen.runtime.petsc_engine import _context, petsc
    PETSc = petsc()
    comm = PETSc.COMM_WORLD
    rss = {"petsc": _rss()}
    t0 = time.perf_counter()
    if mode == "replicated":
        from petsc_solvers import model
        s = model(n)
    else:
        from petsc_solvers import PLATE as p
        from ancfgen.runtime.engines.petsc.distributed import DistributedPlateGrid
        d = DistributedPlateGrid("bfs_plate", n, n, p["a"], p["a"], E=p["E"], nu=p["nu"], h=p["h"],
                                 rhoh=p["rho"] * p["h"])
        for e in ("left", "right", "bottom", "top"):
            d.clamp_edge(e)
        d.add_gravity((0.0, 0.0, -9.81))
        s = d.build()
    rss["build"] = _rss()
    ctx = _context(s)
    rss["setup"] = _rss()
    q = s.q0.copy()
    q[s.fixed_idx] = s.fixed_val
    f = ctx.x.duplicate()
    ctx.element_forces(q, f, ctx.A)
    rss["assembly"] = _rss()
    t1 = time.perf_counter()
    if solve:
        from ancfgen.runtime.static import solve_static
        solve_static(s, engine="petsc")
        rss["solve"] = _rss()
    own = ctx.hi - ctx.lo
    rec = dict(rank=comm.getRank(), rss=rss, own=int(own), ghost=int(ctx.need.size - own),
               n=int(ctx.x.getSize()), t_setup=t1 - t0, t_total=time.perf_counter() - t0)
    out = comm.tompi4py().gather(rec, root=0)
    if comm.getRank() == 0:
        print("RESULT " + json.dumps(out), flush=True)
    del np


def run(n: int, ranks: int, mode: str, solve: bool) -> list[dict]:
    cmd = ["mpiexec", "-n", str(ranks), sys.executable, os.path.abspath(__file__), "--child", str(n), mode]
    if solve:
        cmd.append("--solve")
    p = subprocess.run(cmd, env=_env(), capture_output=True, text=True)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"{' '.join(cmd)} failed:\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256])
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--modes", nargs="+", default=["replicated", "distributed"])
    ap.add_argument("--solve", action="store_true")
    ap.add_argument("--repeat", type=int, default=1, help="runs per case: the table gives the lowest and highest peak")
    ap.add_argument("--json")
    ap.add_argument("--child", nargs=2)
    a = ap.parse_args()
    if a.child:
        child(int(a.child[0]), a.child[1], a.solve)
        return
    rows = []
    phases = ["petsc", "build", "setup", "assembly"] + (["solve"] if a.solve else [])
    print(f"peak RSS per rank, MB (largest rank); phases: {', '.join(phases)}")
    print("| plate | coordinates (free) | path | ranks | " + " | ".join(phases) + " | ghost coords (max) | vs 1 rank |")
    print("| --- " * (6 + len(phases)) + "|")
    for n in a.sizes:
        for mode in a.modes:
            base = None
            for r in a.ranks:
                runs = [run(n, r, mode, a.solve) for _ in range(a.repeat)]
                peaks = [{ph: max(o["rss"][ph] for o in out) for ph in phases} for out in runs]
                lo = {ph: min(p[ph] for p in peaks) for ph in phases}
                hi = {ph: max(p[ph] for p in peaks) for ph in phases}
                top = (lo[phases[-1]], hi[phases[-1]])
                base = top if r == 1 else base
                # the ratio's range: the lowest over the highest 1-rank peak, and the other way round
                ratio = (f"{top[0] / base[1]:.2f}–{top[1] / base[0]:.2f}×" if a.repeat > 1 else f"{top[0] / base[0]:.2f}×")
                rows.append(dict(n=n, mode=mode, ranks=r, peaks=peaks, runs=runs))
                cell = (lambda ph: f"{lo[ph]:.0f}–{hi[ph]:.0f}" if a.repeat > 1 else f"{lo[ph]:.0f}")
                print(f"| {n}² | {runs[0][0]['n']:,} | {mode} | {r} | " + " | ".join(cell(ph) for ph in phases)
                      + f" | {max(o['ghost'] for o in runs[0]):,} | {ratio} |", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
