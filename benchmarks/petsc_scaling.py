"""The PETSc engine at scale: strong scaling, the largest plate, the engine's overhead, and a
projection to 10⁷ coordinates from what is measured here.

    python benchmarks/petsc_scaling.py [--quick] [--sizes-scaling 128] [--large 256] [--overhead 64]
                                       [--ranks 1 2] [--json out.json]
    python benchmarks/petsc_scaling.py --large-only --large 256     (the 256 × 256 plate on 2 ranks alone)

Run it on an otherwise idle machine with at least 2 cores (the figures of a loaded machine measure
the load: the wall times and the 1 → 2 speed-up mean nothing there; the CPU times, memory, fill and
ghost counts still do). ``--quick`` runs 32 × 32 and 64 × 64 only, for a loaded machine.

The problem is the static benchmark of benchmarks/plates_at_scale.py: a square bfs_plate, 1 m,
h = 10 mm, clamped on all edges, under its weight, one load step, full Newton, MUMPS Cholesky.
Every measurement is a fresh ``mpiexec -n R python petsc_scaling.py --child ...``; each rank
reports its wall and CPU time for the build (Model → System, done by every rank) and for
solve_static, its peak resident memory (getrusage) after the build, after the engine's set-up
(its local pattern and matrix share) and at the end, its owned and ghost coordinates, and MUMPS's
factor size (INFOG(29), entries of the factors over all ranks) and memory (INFOG(21): the largest
rank's MB, INFOG(22): all ranks').

Sections:
1. strong scaling, the 128 × 128 plate on 1 and 2 ranks (target: −n 2 at least 1.6× faster);
2. the 256 × 256 plate (≈ 790 000 coordinates) on 2 ranks: time and peak memory per rank;
3. overhead: the PETSc engine on 1 rank against the serial native engine on 64 × 64 (target ≤ 2×);
4. the projection to 10⁷ coordinates (model and its inputs printed below the table).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def _env() -> dict:
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


# ---------------------------------------------------------------------------------- child side
def child_petsc(n: int) -> None:
    from petsc_solvers import model
    from ancfgen.runtime.petsc_engine import _context, petsc
    from ancfgen.runtime.static import solve_static
    import numpy as np
    petsc()  # PETSc's libraries loaded before anything is measured (a constant of every rank)
    w0, c0 = time.perf_counter(), time.process_time()
    s = model(n)
    w1, c1 = time.perf_counter(), time.process_time()
    rss_build = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    ctx = _context(s)  # the engine's set-up: this rank's local pattern, the matrix, the KSP
    rss_setup = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    r = solve_static(s, engine="petsc")
    w2, c2 = time.perf_counter(), time.process_time()
    F = ctx.ksp.getPC().getFactorMatrix()
    own = (ctx.need >= ctx.lo) & (ctx.need < ctx.hi)
    info = ctx.A.getInfo(ctx.PETSc.Mat.InfoType.GLOBAL_SUM)
    me = dict(rank=ctx.rank, build_wall=w1 - w0, build_cpu=c1 - c0, solve_wall=w2 - w1, solve_cpu=c2 - c1,
              rss_build_mb=rss_build / 1024, rss_setup_mb=rss_setup / 1024, rss_peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
              owned=ctx.hi - ctx.lo, ghosts=int(np.sum(~own)), iterations=r.iterations)
    allr = ctx.comm.tompi4py().gather(me, root=0)
    if ctx.rank == 0:
        print(json.dumps(dict(n=n, ranks=ctx.size, free=int(s.free.size), per_rank=allr,
                              factor_entries=float(F.getMumpsInfog(29)), mumps_mb_max=float(F.getMumpsInfog(21)),
                              mumps_mb_sum=float(F.getMumpsInfog(22)), nnz=float(info["nz_used"]))))


def child_native(n: int) -> None:
    from petsc_solvers import model
    from ancfgen.runtime.static import solve_static
    s = model(n)
    w1, c1 = time.perf_counter(), time.process_time()
    r = solve_static(s)
    w2, c2 = time.perf_counter(), time.process_time()
    print(json.dumps(dict(n=n, ranks=1, free=int(s.free.size), solve_wall=w2 - w1, solve_cpu=c2 - c1,
                          iterations=r.iterations, solver=s.pattern.solver,
                          rss_peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))


def run(args: list[str], ranks: int | None, timeout: float = 7200) -> dict | None:
    cmd = [sys.executable, os.path.abspath(__file__), "--child"] + args
    if ranks is not None:
        cmd = [shutil.which("mpiexec"), "-n", str(ranks)] + cmd
    p = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        print(f"FAILED: {' '.join(cmd)}\n{p.stderr[-2000:]}", file=sys.stderr)
        return None
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("{")][-1]
    return json.loads(line)


def fit(xs, ys) -> tuple[float, float]:
    """y = c x^p by least squares in log–log: (c, p)."""
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    p = sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)
    return math.exp(my - p * mx), p


def projection(runs: list[dict], target: float = 1e7, ranks=(64, 256, 1024)) -> list[str]:
    """The model behind the 10⁷ projection, from the single-rank and two-rank runs measured here."""
    one = sorted((r for r in runs if r and r["ranks"] == 1), key=lambda r: r["free"])
    two = sorted((r for r in runs if r and r["ranks"] == 2), key=lambda r: r["free"])
    if len(one) < 2:
        return ["(projection: needs at least two single-rank sizes)"]
    out = []
    ns = [r["free"] for r in one]
    c_f, p_f = fit(ns, [r["factor_entries"] for r in one])
    # the build's memory: affine in n (the interpreter, numpy, PETSc and the kernels are the constant);
    # every rank builds the System (numbering, constraints, loads: replicated), then the engine's
    # set-up (the rank's local pattern and its share of the matrix: distributed) adds to it
    ms = [r["per_rank"][0]["rss_build_mb"] for r in one]
    mn, mm = sum(ns) / len(ns), sum(ms) / len(ms)
    b_m = sum((a - mn) * (b - mm) for a, b in zip(ns, ms)) / sum((a - mn) ** 2 for a in ns)
    a_m = mm - b_m * mn
    per = [(r["free"] / r["ranks"], p.get("rss_setup_mb", p["rss_build_mb"]) - p["rss_build_mb"])
           for r in runs if r for p in r["per_rank"]]
    b_d = sum(d for _, d in per) / max(sum(x for x, _ in per), 1)  # MB per local coordinate
    nnz_row = one[-1]["nnz"] / one[-1]["free"]
    mumps_b = one[-1]["mumps_mb_sum"] * 1e6 / one[-1]["factor_entries"]  # MUMPS bytes per factor entry
    out.append("inputs (measured here):")
    out.append(f"  factor entries  L(n) = {c_f:.3g} n^{p_f:.3f}   (MUMPS INFOG(29), {len(one)} sizes on 1 rank; "
               "2-D nested dissection: ~n log n)")
    out.append(f"  MUMPS memory    {mumps_b:.1f} bytes per factor entry (INFOG(22) / INFOG(29) at n = {ns[-1]})")
    out.append(f"  model build     {a_m:.0f} MB + {b_m * 1e6:.0f} bytes × n per rank (peak RSS after Model.build(), affine "
               "fit: replicated on every rank)")
    out.append(f"  engine set-up   {b_d * 1e6:.0f} bytes × n/P per rank (peak RSS growth of the set-up per local coordinate: "
               "the rank's pattern and matrix share)")
    out.append(f"  matrix          {nnz_row:.1f} non-zeros per row (AIJ: 12 bytes each)")
    if two:
        g = two[-1]
        gh = max(p["ghosts"] for p in g["per_rank"])
        side = math.sqrt(g["free"])
        out.append(f"  ghosts          {gh} per rank at n = {g['free']} on 2 ranks = {gh / side:.2f} √n "
                   "(contiguous blocks of the mesh order: strips, one cut per neighbour)")
        gcoef = gh / side
    else:
        gcoef = 2 * math.sqrt(12) * 2
        out.append(f"  ghosts          assumed {gcoef:.1f} √n per cut (no 2-rank run)")
    N = target
    L = c_f * N ** p_f
    out.append("")
    out.append(f"projection for n = {N:.0e} coordinates (≈ {N / 12 / 1e6:.2f} M plate nodes):")
    out.append(f"  MUMPS factor {L:.3g} entries = {L * mumps_b / 1e9:.0f} GB in all; iterative (CG + AMG): matrix "
               f"{N * nnz_row * 12 / 1e9:.0f} GB + hierarchy ≈ 0.5× that + 6 vectors {6 * N * 8 / 1e9:.1f} GB")
    hdr = f"  {'ranks':>6} {'model/rank GB':>14} {'(local build)':>14} {'MUMPS/rank GB':>14} {'CG+AMG/rank GB':>15}" \
          f" {'ghosts MB, strips':>17} {'2-D blocks':>10} {'final gather MB':>15}"
    out.append(hdr)
    for P in ranks:
        model_rank = (a_m + b_m * N + b_d * N / P) / 1e3
        part = (a_m + (b_m + b_d) * N / P) / 1e3
        mumps_rank = L * mumps_b / P / 1e9
        it_rank = 1.5 * N * nnz_row * 12 / P / 1e9 + 6 * N / P * 8 / 1e9
        # strips: each rank exchanges 2 cuts of gcoef·√N coordinates; with a 2-D block partition of P
        # blocks a cut is √(N/P)·(coords per node ≈ the same coefficient) long: use the smaller
        ghost_strip = 2 * gcoef * math.sqrt(N) * 8 / 1e6
        ghost_block = 4 * gcoef * math.sqrt(N / P) * 8 / 1e6
        gather = N * 8 / 1e6  # the whole x to every rank, once when a solve returns
        out.append(f"  {P:>6} {model_rank:>14.1f} {part:>14.2f} {mumps_rank:>14.2f} {it_rank:>15.2f} "
                   f"{ghost_strip:>17.2f} {ghost_block:>10.3f} {gather:>15.0f}")
    out.append("  model/rank: the replicated System (every rank numbers the whole model) + this rank's share of the")
    out.append("  engine's set-up; (local build): if the System too were built per rank. ghosts MB: what one rank receives per residual or")
    out.append("  matrix-vector product, with today's strips of the mesh order (two cuts across the plate) and")
    out.append("  with a 2-D block partition; final gather: the result's whole x to every rank, once per solve.")
    out.append("  MUMPS adds its own traffic (the factorisation's fronts), not modelled here.")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--child", nargs=2, metavar=("KIND", "N"))
    ap.add_argument("--quick", action="store_true", help="32 and 64 only (a loaded machine)")
    ap.add_argument("--sizes-scaling", type=int, nargs="+", default=[128])
    ap.add_argument("--large", type=int, default=256)
    ap.add_argument("--overhead", type=int, default=64)
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--large-only", action="store_true", help="only the --large plate on 2 ranks")
    ap.add_argument("--json")
    args = ap.parse_args()
    if args.child:
        kind, n = args.child[0], int(args.child[1])
        (child_petsc if kind == "petsc" else child_native)(n)
        return
    if args.large_only:
        r = run(["petsc", str(args.large)], 2)
        print(json.dumps(r, indent=1))
        return
    if args.quick:
        scaling, large, over = [32, 64], None, 32
    else:
        scaling, large, over = args.sizes_scaling, args.large, args.overhead
    runs: list[dict] = []
    rows = []
    # fill sizes for the projection's fit: single rank at 32, 64 and the scaling sizes
    for n in sorted(set([32, 64] + scaling)):
        for R in args.ranks:
            if R > 1 and n not in scaling:
                continue
            r = run(["petsc", str(n)], R)
            if r:
                runs.append(r)
                rows.append(("scaling" if n in scaling else "fill", r))
            print(f"... {n} x {n} on {R} rank(s) done", file=sys.stderr, flush=True)
    if large:
        r = run(["petsc", str(large)], 2)
        if r:
            runs.append(r)
            rows.append(("large", r))
    native = run(["native", str(over)], None)
    petsc1 = next((r for r in runs if r["n"] == over and r["ranks"] == 1), None) or run(["petsc", str(over)], 1)
    print("PETSc engine, clamped bfs_plate (a/h = 100), static, full Newton, MUMPS; times per rank "
          "(max over ranks), memory = peak RSS per rank")
    hdr = f"{'section':<8} {'n':>4} {'free':>8} {'ranks':>5} {'build s':>8} {'solve s':>8} {'solve CPU s':>11} " \
          f"{'its':>4} {'peak MB/rank':>13} {'MUMPS MB max':>12} {'factor nnz':>11} {'ghosts/rank':>11}"
    print(hdr)
    print("-" * len(hdr))
    for sec, r in rows:
        pr = r["per_rank"]
        print(f"{sec:<8} {r['n']:>4} {r['free']:>8} {r['ranks']:>5} {max(p['build_wall'] for p in pr):>8.2f} "
              f"{max(p['solve_wall'] for p in pr):>8.2f} {max(p['solve_cpu'] for p in pr):>11.2f} "
              f"{pr[0]['iterations']:>4} {max(p['rss_peak_mb'] for p in pr):>13.0f} {r['mumps_mb_max']:>12.0f} "
              f"{r['factor_entries']:>11.3g} {max(p['ghosts'] for p in pr):>11}")
    for n in scaling:
        a = next((r for r in runs if r["n"] == n and r["ranks"] == 1), None)
        b = next((r for r in runs if r["n"] == n and r["ranks"] == 2), None)
        if a and b:
            sa = max(p["solve_wall"] for p in a["per_rank"])
            sb = max(p["solve_wall"] for p in b["per_rank"])
            print(f"strong scaling {n} x {n}: solve_static 1 → 2 ranks {sa:.2f} s → {sb:.2f} s, speed-up {sa / sb:.2f} "
                  "(target ≥ 1.6 on an idle machine)")
    if native and petsc1:
        p1 = petsc1["per_rank"][0]
        print(f"overhead {over} x {over}: PETSc engine on 1 rank {p1['solve_wall']:.2f} s wall / {p1['solve_cpu']:.2f} s CPU, "
              f"serial native ({native['solver']}) {native['solve_wall']:.2f} s / {native['solve_cpu']:.2f} s CPU: "
              f"ratio {p1['solve_cpu'] / native['solve_cpu']:.2f} by CPU (target ≤ 2)")
    print()
    for line in projection(runs):
        print(line)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(runs=runs, native=native), fh, indent=1)


if __name__ == "__main__":
    main()
