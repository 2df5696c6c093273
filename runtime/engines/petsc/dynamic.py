"""The generalized-α time loop on PETSc: ``integrate(system, t_end, h, engine="petsc")``.

Every step is one SNES Newton solve (no line search) for q_{n+1} on the free coordinates,
distributed as in runtime/engines/petsc/engine.py; the scheme, step control and errors are those of the
serial loop (runtime/engines/python.py):

  R(q) = M [(1 − α_m) a(q) + α_m a_n] + (1 − α_f) f(q) + α_f f(q_n) − F,
  a(q) = (q − q_n − h v_n)/(β h²) − (½ − β)/β a_n,
  J(q) = (1 − α_m)/(β h²) M + (1 − α_f) K(q),

with Chung–Hulbert's α_m = (2ρ∞ − 1)/(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1) and the consistent initial
acceleration M a_0 = F − f(q_0). Why not PETSc's TS ``alpha2``: its parameters for a radius are
the same scheme written for the new state (α_m^P = 1 − α_m, α_f^P = 1 − α_f, equal γ and β), but it
evaluates the residual at the interpolated state, f(q_n + α_f^P (q_{n+1} − q_n)), where this scheme
interpolates the forces (different for nonlinear f), and it starts every solve with an estimated
acceleration (two backward-Euler half steps and a backward difference, TSAlpha_Restart in
src/ts/impls/implicit/alpha/alpha2.c) that cannot be replaced by the consistent one through its
interface. benchmarks/petsc_alpha2_check.py measures both on one degree of freedom: alpha2 is
1e-3 off after one step (1e-2 after four); started from alpha2's estimated acceleration, this
scheme equals alpha2 to the last digit on a linear spring (the conventions agree) and differs by
4e-8 … 6e-6 on a cubic one (the state interpolation), far from the 1e-9 at which the engines must
agree.

Modified Newton (``newton='modified'``) is SNES Jacobian lagging with the serial rule: the
Jacobian (and MUMPS's factors) is kept across iterations and steps (lag −1), recomputed at a
step's first iteration after a failure or a change of h (lag −2), and at every iteration from the
fifth on (lag 1). Convergence is the serial increment test ‖Δq‖ ≤ atol + rtol‖q‖ (SNES's own
tolerances are off). Energies and the requested outputs are computed in parallel (each rank its
elements' strain energy, summed), so no rank gathers the whole state during the run; the result,
the same on every rank, is the usual DynamicResult, and rank 0 writes ``output_file``.
"""
from __future__ import annotations

import csv
import ctypes
import logging
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ...errors import ConvergenceError, SingularModelError
from .engine import _Distributed, _singular
from ...solvers.results import DynamicResult, Progress, State
from ...solvers.schemes import scheme_parameters

log = logging.getLogger("ancfgen")
REFRESH_AFTER = 4  # the serial rule: from the fifth iteration of a step on, a fresh Jacobian each iteration


def _libpetsc():
    """The loaded PETSc C library: petsc4py 3.18 wraps neither SNESSetLagJacobian (the lag changes
    between iterations of one solve) nor SNESGetLineSearch."""
    with open("/proc/self/maps") as fh:
        for line in fh:
            if "libpetsc" in line and ".so" in line:
                return ctypes.CDLL(line.split()[-1])
    raise RuntimeError("libpetsc not found among the loaded libraries")


class _Stepper:
    """One SNES per system, with the distributed vectors of the time loop."""

    def __init__(self, system):
        from .engine import _context
        ctx = self.ctx = _context(system)
        PETSc = self.PETSc = ctx.PETSc
        s = self.system = system
        lo, hi = ctx.lo, ctx.hi
        n = s.free.size
        self.M = ctx.mass_matrix()  # in parallel, on the tangent's pattern
        own = s.free[lo:hi]
        self.F = ctx.x.duplicate()
        self.F.setArray(s.F_ext[own])
        self.Qg = ctx.x.duplicate()
        self.Qg.setArray(s.Q_gravity[own])
        self.Xn, self.Vn, self.An, self.fn, self.f = (ctx.x.duplicate() for _ in range(5))
        self.W = ctx.x.duplicate()
        self.Rv = ctx.x.duplicate()
        self.J = ctx.new_matrix()  # the iteration matrix, on the tangent's preallocated pattern
        # Newton without line search (the serial scheme's full steps); the KSP reads the same
        # options database as the static engine's (MUMPS Cholesky unless overridden)
        snes = self.snes = PETSc.SNES().create(comm=ctx.comm)
        snes.setType("newtonls")
        self._c = _libpetsc()
        ls = ctypes.c_void_p()
        if (self._c.SNESGetLineSearch(ctypes.c_void_p(snes.handle), ctypes.byref(ls))
                or self._c.SNESLineSearchSetType(ls, b"basic")):
            raise RuntimeError("PETSc: could not set the line search to 'basic'")
        snes.setFunction(self._residual, self.Rv)
        snes.setJacobian(self._jacobian, self.J, self.J)
        snes.setConvergenceTest(self._converged)
        snes.setFromOptions()
        self._c.SNESSetLagJacobian.argtypes = [ctypes.c_void_p, ctypes.c_int]
        self.jac_at = -1  # SNES iteration of the last Jacobian
        self.jacobians = 0
        self.singular = False
        # this rank's outputs and a q template with the fixed values, for the ghost gathers
        self.q = s.q0.copy()
        self.q[s.fixed_idx] = s.fixed_val

    # ---------------------------------------------------------------- SNES callbacks
    def lag(self, k: int) -> None:
        """SNESSetLagJacobian: −2 fresh now then kept, −1 kept, 1 fresh every iteration."""
        err = self._c.SNESSetLagJacobian(ctypes.c_void_p(self.snes.handle), k)
        if err:
            raise RuntimeError(f"SNESSetLagJacobian failed ({err})")

    def _state(self, X) -> np.ndarray:
        """The full q with this rank's coordinates (own and ghost) from the distributed X."""
        ctx = self.ctx
        ctx.scatter.scatter(X, ctx.xloc, addv=self.PETSc.InsertMode.INSERT_VALUES,
                            mode=self.PETSc.ScatterMode.FORWARD)
        self.q[self.system.free[ctx.need]] = ctx.xloc.getArray(readonly=True)
        return self.q

    def _accel(self, X, out) -> None:
        """out ← a(X) = (X − q_n − h v_n)/(β h²) − (½ − β)/β a_n."""
        b, hs = self.beta, self.hs
        X.copy(out)
        out.axpy(-1.0, self.Xn)
        out.axpy(-hs, self.Vn)
        out.scale(1.0 / (b * hs * hs))
        out.axpy(-(0.5 - b) / b, self.An)

    def _residual(self, snes, X, R) -> None:
        q = self._state(X)
        self.ctx.element_forces(q, self.f, None)
        self._accel(X, self.W)
        self.W.scale(1 - self.am)
        self.W.axpy(self.am, self.An)
        self.M.mult(self.W, R)
        R.axpy(1 - self.af, self.f)
        R.axpy(self.af, self.fn)
        R.axpy(-1.0, self.F)

    def _jacobian(self, snes, X, J, P) -> None:
        q = self._state(X)
        self.ctx.element_forces(q, None, P, scale=1 - self.af)
        P.axpy(self.c_m, self.M, structure=self.PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        self.jac_at = snes.getIterationNumber()
        self.jacobians += 1

    def _converged(self, snes, it, norms):
        xnorm, ynorm, fnorm = norms
        R = self.PETSc.SNES.ConvergedReason
        if not np.isfinite(fnorm):
            return R.DIVERGED_FNORM_NAN
        if it == 0:
            return R.ITERATING
        if self.jac_at == it - 1 and self.ctx.null_pivots() > 0:  # a factor of this iteration
            self.singular = True
            return R.DIVERGED_LINEAR_SOLVE
        if not np.isfinite(ynorm):
            return R.DIVERGED_FNORM_NAN
        if ynorm <= self.atol + self.rtol * xnorm:
            return R.CONVERGED_SNORM_RELATIVE
        if self.modified and it == REFRESH_AFTER:
            self.lag(1)
        return R.ITERATING

    # ---------------------------------------------------------------- parallel measures
    def allsum(self, x: float) -> float:
        if self.ctx.size == 1:
            return x
        return float(self.ctx.comm.tompi4py().allreduce(x))

    def strain_energy(self, X) -> float:
        q = self._state(X)
        return self.allsum(sum(float(np.sum(st.el.energy(np.ascontiguousarray(q[dm]), e0, st.par[a:b])))
                               for (st, a, b, dm, red), e0 in zip(self.ctx.parts, self.ctx.e0s) if b > a))


def integrate_petsc(system, t_end: float, h: float, *, rho_inf: float = 0.9, scheme: str = "generalized-alpha",
                    newton: str = "modified", atol: float = 1e-10, rtol: float = 1e-10, max_iter: int = 12,
                    min_step: float | None = None, outputs: Sequence[int] = (), save_every: int = 1,
                    v0: np.ndarray | None = None, q0: np.ndarray | None = None,
                    output_file: str | Path | None = None, progress: bool | None = None) -> DynamicResult:
    """The generalized-α loop of runtime/engines/python.py with every step a distributed SNES solve."""
    am, af, gamma, beta = scheme_parameters(t_end, h, scheme, rho_inf, newton)
    min_step = h / 64 if min_step is None else min_step
    st = system.__dict__.get("_ancfgen_petsc_dyn")
    if st is None:
        st = system.__dict__["_ancfgen_petsc_dyn"] = _Stepper(system)
    ctx, PETSc, s = st.ctx, st.PETSc, system
    st.am, st.af, st.beta, st.atol, st.rtol, st.modified = am, af, beta, atol, rtol, newton == "modified"
    snes = st.snes
    snes.setTolerances(rtol=0.0, atol=0.0, stol=0.0, max_it=max_iter)
    lo, hi = ctx.lo, ctx.hi
    own = s.free[lo:hi]
    q = (s.q0 if q0 is None else np.asarray(q0, float)).copy()
    q[s.fixed_idx] = s.fixed_val
    v = np.zeros(s.n) if v0 is None else np.asarray(v0, float).copy()
    v[s.fixed_idx] = 0.0
    X = ctx.x.duplicate()
    X.setArray(q[own])
    V = ctx.x.duplicate()
    V.setArray(v[own])
    A = ctx.x.duplicate()
    f = ctx.x.duplicate()
    st.q[:] = q
    # consistent initial acceleration: M a0 = F − f(q0), by the same direct solver on M
    ctx.element_forces(st._state(X), f, None)
    rhs = st.F.copy()
    rhs.axpy(-1.0, f)
    kspM = PETSc.KSP().create(comm=ctx.comm)
    kspM.setType("preonly")
    kspM.getPC().setType("cholesky")
    kspM.getPC().setFactorSolverType("mumps")
    kspM.setOperators(st.M)
    kspM.solve(rhs, A)
    if kspM.getConvergedReason() < 0:
        raise SingularModelError("the mass matrix on the free coordinates is singular: every free coordinate "
                                 "needs mass (check the density of every element set)")
    kspM.destroy()

    outputs = [int(i) for i in outputs]
    labels = [s.label(i) for i in outputs]
    # the outputs' values on every rank: the free ones scattered from X, the fixed ones constant
    red = s.reduced[outputs] if outputs else np.zeros(0, np.int64)
    is_out = PETSc.IS().createGeneral(red[red >= 0].astype(PETSc.IntType), comm=PETSc.COMM_SELF)
    out_loc = PETSc.Vec().createSeq(int(np.sum(red >= 0)), comm=PETSc.COMM_SELF)
    out_scatter = PETSc.Scatter().create(X, is_out, out_loc, None)
    qg_fixed = float(q[s.fixed_idx] @ s.Q_gravity[s.fixed_idx]) if s.fixed_idx.size else 0.0
    MV = ctx.x.duplicate()

    rec_t, rec_o, rec_T, rec_U, rec_V = [], [], [], [], []
    writer = fh = None
    if output_file is not None and ctx.rank == 0:
        fh = open(output_file, "w", newline="")
        writer = csv.writer(fh)
        writer.writerow(["t"] + labels + ["kinetic", "strain", "gravity"])

    def record(t: float) -> None:
        st.M.mult(V, MV)
        T = 0.5 * V.dot(MV)
        U = st.strain_energy(X)
        Vg = -(X.dot(st.Qg) + qg_fixed)
        out_scatter.scatter(X, out_loc, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
        o = q[outputs].copy()
        o[red >= 0] = out_loc.getArray(readonly=True)
        rec_t.append(t); rec_o.append(o); rec_T.append(T); rec_U.append(U); rec_V.append(Vg)
        if writer is not None:
            writer.writerow([repr(t)] + [repr(float(x)) for x in o] + [repr(T), repr(U), repr(Vg)])

    def full(vec) -> np.ndarray:
        out = np.zeros(s.n)
        out[s.free] = ctx.full(vec)
        return out

    progress = (t_end / h > 20000) if progress is None else progress
    bar = Progress(t_end, progress and ctx.rank == 0)
    t, step_no, iters, reductions = 0.0, 0, 0, 0
    fact_h = None  # the step of the kept Jacobian; None: none kept
    st.jacobians = 0
    wall0 = time.perf_counter()
    record(t)
    Xk = X.duplicate()
    try:
        hh = h
        while t < t_end - 1e-12 * t_end:
            hs = min(hh, t_end - t)
            st.hs, st.c_m = hs, (1 - am) / (beta * hs * hs)
            X.copy(st.Xn); V.copy(st.Vn); A.copy(st.An); f.copy(st.fn)
            X.copy(Xk)  # predictor q_{n+1} = q_n
            refresh = newton == "full" or fact_h != hs
            st.lag(1 if newton == "full" else (-2 if refresh else -1))
            st.singular, st.jac_at = False, -1
            snes.solve(None, Xk)
            its = snes.getIterationNumber()
            reason = snes.getConvergedReason()
            iters += its
            if st.jac_at >= 0:
                fact_h = hs
            if reason < 0 and (st.singular or reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE):
                first = (st.jac_at == 0 and its <= 1) if st.singular else (st.jac_at == 0 and its == 0)
                if first:  # singular at the predictor: the model itself is under-constrained
                    raise _singular(s, _with_fixed(s, full(st.Xn)))
            if reason <= 0:
                fact_h = None
                if hs / 2 < min_step:
                    raise ConvergenceError(
                        f"time step t = {t:.6g} → {t + hs:.6g} did not converge even at h = {hs:.3g} "
                        f"(min_step {min_step:.3g}); the last good state at t = {t:.6g} is kept in .state. "
                        "Try a smaller h, full Newton, or more damping (smaller rho_inf)",
                        state=State(t, _with_fixed(s, full(st.Xn)), full(st.Vn), full(st.An)))
                hh = hs / 2
                reductions += 1
                log.info("Newton failed at t = %.6g; reducing the step to %.3g", t, hh)
                continue
            # accept: a, v from Newmark; f(q_{n+1}) from the residual's last evaluation
            st._accel(Xk, A)
            V.axpy(hs * (1 - gamma), st.An)
            V.axpy(hs * gamma, A)
            Xk.copy(X)
            st.f.copy(f)
            t += hs
            step_no += 1
            if hh < h:
                hh = min(h, 2 * hh)
            if step_no % save_every == 0 or t >= t_end - 1e-12 * t_end:
                record(t)
                if fh is not None and step_no % (50 * save_every) == 0:
                    fh.flush()
            bar.update(t)
    finally:
        if fh is not None:
            fh.close()
    state = State(t, _with_fixed(s, full(X)), full(V), full(A))
    return DynamicResult(np.array(rec_t), np.array(rec_o).reshape(len(rec_t), len(outputs)), labels,
                         np.array(rec_T), np.array(rec_U), np.array(rec_V), state, step_no, iters,
                         st.jacobians, reductions, time.perf_counter() - wall0)


def _with_fixed(system, q: np.ndarray) -> np.ndarray:
    q = q.copy()
    q[system.fixed_idx] = system.fixed_val
    return q
