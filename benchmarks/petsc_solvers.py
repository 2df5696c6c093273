"""Iterative against direct solvers on PETSc for the thin clamped plate: does CG converge, and at
what cost?

    python benchmarks/petsc_solvers.py [--sizes 16 32 64] [--rtol 1e-10] [--maxit 20000]
    mpiexec -n 2 python benchmarks/petsc_solvers.py ...        (the same study on 2 ranks)

The problem is the static benchmark of benchmarks/plates_at_scale.py: a square bfs_plate, 1 m,
h = 10 mm (a/h = 100), clamped on all four edges, under its weight. One linear system per size,
the first Newton step's: K(q0) Δq = F on the free coordinates, assembled by the PETSc engine
(runtime/engines/petsc/engine.py). Solvers:

- MUMPS: the engine's default, a Cholesky factorisation (``preonly`` + ``cholesky``);
- CG + GAMG, PETSc's smoothed aggregation, once plain and once with the near-null space the engine
  sets on its tangent (runtime/engines/petsc/engine.py, ``_Distributed._rigid_modes``): the plate's
  rigid-body motions, translations and infinitesimal rotations applied to every nodal vector r,
  r_x, r_y, r_xy of the reference, orthonormalised — what an AMG for elasticity needs to build its
  coarse spaces. ``solve_static(engine="petsc")`` with ``-ksp_type cg -pc_type gamg`` gets it;
- CG + hypre BoomerAMG (if PETSc was built with hypre; Debian's is).

Each iterative solve runs to ‖K x − F‖ ≤ rtol ‖F‖ (the unpreconditioned residual), from x = 0.
Columns: Krylov iterations, CPU seconds of the set-up (factorisation or AMG hierarchy) and of the
solve (this process's CPU time: the machine this runs on may be loaded, wall time would measure
the load), the true relative residual, and the distance to MUMPS's solution. 'no' in the converged
column: the iteration limit was hit or the KSP diverged.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

PLATE = dict(a=1.0, E=2.1e11, nu=0.3, h=0.01, rho=7850.0)


def model(n: int, element: str = "bfs_plate"):
    from ancfgen.runtime.model import Model
    from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge
    p = PLATE
    m = Model(3)
    mesh = add_plate_rectangle(m, element, n, n, p["a"], p["a"], E=p["E"], nu=p["nu"], h=p["h"],
                               rhoh=p["rho"] * p["h"])
    for e in ("left", "right", "bottom", "top"):
        clamp_edge(m, mesh, e)
    m.add_gravity((0.0, 0.0, -9.81))
    return m.build()


def study(n: int, rtol: float, maxit: int) -> list[dict]:
    from ancfgen.runtime.petsc_engine import _context
    s = model(n)
    ctx = _context(s)
    PETSc = ctx.PETSc
    q = s.q0.copy()
    q[s.fixed_idx] = s.fixed_val
    ctx.element_forces(q, None, ctx.A)
    F = ctx.x.duplicate()
    F.setArray(s.F_ext[s.free[ctx.lo:ctx.hi]])
    rows = []
    x_ref = None
    configs = [("MUMPS Cholesky", dict(ksp="preonly", pc="cholesky", solver="mumps")),
               ("CG + GAMG", dict(ksp="cg", pc="gamg")),
               ("CG + GAMG, engine near-null", dict(ksp="cg", pc="gamg", nullspace=True))]
    if PETSc.Sys.hasExternalPackage("hypre"):
        configs.append(("CG + hypre BoomerAMG", dict(ksp="cg", pc="hypre")))
    for name, c in configs:
        A = ctx.A.duplicate(copy=True)
        if c.get("nullspace"):  # the engine's: ctx.A carries it, a duplicate does not
            A.setNearNullSpace(ctx.near_null)
        ksp = PETSc.KSP().create(comm=ctx.comm)
        ksp.setOptionsPrefix(f"study{len(rows)}_")
        ksp.setOperators(A)
        ksp.setType(c["ksp"])
        pc = ksp.getPC()
        pc.setType(c["pc"])
        if c["pc"] == "hypre":
            pc.setHYPREType("boomeramg")
        if "solver" in c:
            pc.setFactorSolverType(c["solver"])
        if c["ksp"] != "preonly":
            ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
            ksp.setTolerances(rtol=rtol, atol=0.0, max_it=maxit)
        ksp.setFromOptions()
        x = F.duplicate()
        t0 = time.process_time()
        ksp.setUp()
        t1 = time.process_time()
        ksp.solve(F, x)
        t2 = time.process_time()
        r = F.duplicate()
        A.mult(x, r)
        r.axpy(-1.0, F)
        res = r.norm() / F.norm()
        if x_ref is None:
            x_ref = x.copy()
        d = x.copy()
        d.axpy(-1.0, x_ref)
        cpu = np.array([t1 - t0, t2 - t1])
        if ctx.size > 1:
            cpu = ctx.comm.tompi4py().allreduce(cpu)  # summed over the ranks
        rows.append(dict(n=n, free=s.free.size, solver=name, its=ksp.getIterationNumber(),
                         converged=ksp.getConvergedReason() > 0 and res <= 10 * rtol or c["ksp"] == "preonly",
                         setup=cpu[0], solve=cpu[1], residual=res, error=d.norm() / x_ref.norm()))
        ksp.destroy()
        A.destroy()
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 64])
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--maxit", type=int, default=20000)
    args, _ = ap.parse_known_args()  # the rest: PETSc options
    from ancfgen.runtime.petsc_engine import petsc
    PETSc = petsc()
    rank, size = PETSc.COMM_WORLD.getRank(), PETSc.COMM_WORLD.getSize()
    out = []
    for n in args.sizes:
        out += study(n, args.rtol, args.maxit)
        if rank == 0:
            print(f"... {n} x {n} done", file=sys.stderr, flush=True)
    if rank:
        return
    print(f"bfs_plate clamped, a/h = 100, K(q0) x = F, rtol {args.rtol:g} (unpreconditioned), {size} rank(s); "
          "CPU s summed over ranks")
    hdr = f"{'n':>4} {'free':>7}  {'solver':<28} {'its':>6} {'conv':>4} {'setup s':>8} {'solve s':>8} {'total s':>8}" \
          f" {'rel. residual':>13} {'vs MUMPS':>9}"
    print(hdr)
    print("-" * len(hdr))
    for r in out:
        print(f"{r['n']:>4} {r['free']:>7}  {r['solver']:<28} {r['its']:>6} {'yes' if r['converged'] else 'no':>4} "
              f"{r['setup']:>8.3f} {r['solve']:>8.3f} {r['setup'] + r['solve']:>8.3f} {r['residual']:>13.2e} "
              f"{r['error']:>9.1e}")


if __name__ == "__main__":
    main()
