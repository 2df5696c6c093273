"""The native engine: the solvers' primitives in C, and the static Newton loop and the
generalized-α time loop run whole in C as declared fast paths.

Primitives (``forces``, ``factorise``, ``solve``) call the engine's C assembly and band LDLᵀ/LU
or CHOLMOD (c/assembly.c, c/band.c; the context of runtime/engines/native/context.py), so the
shared loops of runtime/solvers/ run on them unchanged. The fast paths (c/loops.c) are the same
loops written in C: the shared loop's Python per iteration costs 1.06× (a plate's static
solve, where the factorisation dominates) to 11× (a 16-element pendulum) the C loop's time
(benchmarks/fast_paths.py), so the solvers
call them when the request fits (``static_newton``, ``run_dynamic``), and tests prove that
they take the same iterations as the shared loop over these primitives.

What the fast paths add, all deliberate:

- modified Newton in the time loop can use a contraction-based refresh (``refresh='contraction'``,
  documented in c/loops.c), or that refresh with a co-rotated iteration matrix
  (``refresh='corotated'``: the stale factors applied in each node's frame rotated since the
  factorisation, c/loops.c: rot_save); ``'reference'`` is the shared loop's rule;
- a non-finite iteration matrix is a failed Newton iteration (step reduction, load-step halving,
  finally ConvergenceError), as in the shared loop over these primitives (NonFiniteMatrix);
- the singular-pivot message maps band columns to global coordinates;
- the first Newton iteration of a step reuses f(q_n) (the predictor is q_n): one force
  evaluation less per step, bitwise the same result.
"""
from __future__ import annotations

import contextlib
import math
from typing import Callable, Iterator

import numpy as np

from ...errors import SettingsError, SingularModelError
from ...system import damping
from ...linalg import cholmod, linsolve
from ..base import NonFiniteMatrix, SerialEngine
from .context import (  # noqa: F401  (re-exported: tests and benchmarks reach them here)
    BLOCK, CHUNK, CHUNK_STEPS, CHUNK_STEPS_QUIET, EXTRA_FLAGS, INDEFINITE, K_COROT, K_REFRESH, MAX_RECORDS,
    NOCONV, NONFINITE, OK, REFRESH, ROT_FROM, SINGULAR, THETA_COROT, THETA_MAX, THETA_ROT2, _Context, _engine,
    available)


class NativeEngine(SerialEngine):
    name = "native"
    title = "native"
    features = frozenset({"static", "dynamic", "refresh:reference", "refresh:contraction", "refresh:corotated",
                          "damping"})
    fast_paths = frozenset({"static", "dynamic"})
    chunk_steps: int | None = None  # steps per C call of run_dynamic (None: CHUNK_STEPS or CHUNK_STEPS_QUIET)

    @classmethod
    def usable(cls, system, explicit: bool) -> bool:
        if system.free.size == 0:  # nothing to solve; the band code needs at least one row
            return False
        if not system.pattern.banded and system.pattern.cholmod is None:
            if explicit:
                raise ValueError(f"engine='native' needs a banded pattern (half-bandwidth {system.pattern.kl} here "
                                 "exceeds linsolve.BAND_LIMIT) or CHOLMOD for a sparse one (runtime/linalg/cholmod.py: "
                                 f"{cholmod.INSTALL_HINT}); use engine='auto' or 'python'")
            return False
        d = damping.of(system)
        if d is not None and not d.symmetric and not system.pattern.banded:
            if explicit:  # CHOLMOD reads one triangle; the non-symmetric ∂D/∂q needs the pivoted LU
                raise SettingsError("engine='native' runs Kelvin–Voigt damping on banded patterns (beams) only; this "
                                    "mesh's sparse pattern needs the Python engine's LU: use engine='auto' or 'python'")
            return False
        if explicit:
            _engine()  # let a build error propagate
            return True
        return available()

    def __init__(self, system, ctx: _Context | None = None):
        super().__init__(system)
        self.ctx = ctx or _Context(system)
        # the all-coordinate q and f the C primitives read and write, with their pointers made once
        self._q = system.full(np.zeros(system.free.size))
        self._f = np.zeros(system.n)
        self._pq = self.ctx.ffi.from_buffer("double[]", self._q)
        self._pf = self.ctx.ffi.from_buffer("double[]", self._f)
        self._status = OK
        self._v = None  # the all-coordinate velocities of a damped forces() call, and their pointer
        self._damp = None
        self._lu = None  # the pivoted LU of a matrix CHOLMOD refused (sparse storage)
        self._perm = system.pattern.perm  # band row i holds free coordinate perm[i]

    def matches(self, system) -> bool:
        return self.system is system and self.ctx.matches(system)

    @contextlib.contextmanager
    def lease(self) -> Iterator["NativeEngine"]:
        eng = self
        if not self.ctx.lock.acquire(blocking=False):  # another thread runs on it: a private context
            eng = NativeEngine(self.system)
            eng.ctx.lock.acquire()
        try:
            eng.ctx.S.pivot_tol = linsolve.PIVOT_TOL  # follow the Python engine's setting
            yield eng
        finally:
            eng.ctx.lock.release()

    # ------------------------------------------------------------------ primitives
    def forces(self, x, tangent: bool, c_f: float = 1.0, c_m: float = 0.0, v=None, c_v: float = 0.0):
        """f(q), and with velocities ``v`` (free coordinates) the damping force D(q, v) too, and c_f (∂D/∂q +
        c_v ∂D/∂v) in the iteration matrix (the C passes' S->vel, S->cv)."""
        ctx, s = self.ctx, self.system
        self._q[s.free] = x  # the fixed coordinates keep their prescribed values
        if v is not None and ctx.S.damped:
            if self._v is None:
                self._v = np.zeros(s.n)
                self._pv = ctx.ffi.from_buffer("double[]", self._v)
            self._v[s.free] = v
            ctx.S.vel, ctx.S.cv = self._pv, float(c_v)
            self._damp = (None, float(c_v))
        else:
            ctx.S.vel, self._damp = ctx.ffi.NULL, None
        try:
            return self._forces(tangent, c_f, c_m)
        finally:
            ctx.S.vel = ctx.ffi.NULL

    def _forces(self, tangent: bool, c_f: float, c_m: float):
        ctx, s = self.ctx, self.system
        pq, pf = self._pq, self._pf
        if tangent:
            self._status = int(ctx.lib.anc_tangent_factor(ctx.S, pq, pf, float(c_f), float(c_m)))
            self._coef = (c_f, c_m)
            ctx.S.fact_valid = 0  # the C loops' kept factors are overwritten
        else:
            ctx.lib.anc_eval_force(ctx.S, pq, pf, ctx.ffi.NULL)
        return self._f[s.free]

    def factorise(self) -> None:
        st, self._lu = self._status, None
        if st == OK:
            return
        if st == NONFINITE:
            raise NonFiniteMatrix("the iteration matrix is not finite")
        s = self.system
        if st in (SINGULAR, INDEFINITE) and not s.pattern.banded:
            # CHOLMOD refused it (not positive definite, or singular): the pivoted LU continues, and
            # names the free coordinates if the matrix is singular
            c_f, c_m = self._coef
            data = c_f * s.force_and_tangent_data(self._q)[1]
            if c_m != 0.0:
                data += c_m * s.M_data
            if self._damp is not None:  # Rayleigh only here (sparse Kelvin–Voigt runs in the Python engine)
                data += c_f * self._damp[1] * damping.of(s).C_data
            self._lu = s.pattern.factor(data)
            return
        raise self.ctx.singular_error()

    def solve(self, b):
        if self._lu is not None:
            return self._lu.solve(b)
        rb = np.ascontiguousarray(b[self._perm], dtype=float)
        self.ctx.lib.anc_solve(self.ctx.S, self.ctx.ffi.from_buffer("double[]", rb))
        out = np.empty_like(rb)
        out[self._perm] = rb
        return out

    # ------------------------------------------------------------------ fast path: statics
    def static_newton(self, q: np.ndarray, lam: float, *, atol: float, rtol: float, max_iter: int,
                      criterion: str, rtol_residual: float, theta: float, keep: bool) -> tuple[str, list, list]:
        """The shared static Newton loop (runtime/solvers/newton.py) in C at one load factor; q
        (all coordinates) is updated in place. ``theta`` > 0: modified Newton with that
        contraction rule, reusing the factors of the previous load step when ``keep``. Returns
        (status, increments, residuals): status 'ok', 'noconv' or 'fallback' (CHOLMOD refused
        the tangent: the caller continues the load step with the shared loop over the pivoted LU)."""
        ctx = self.ctx
        self.factors_for = None  # the shared loop's factors (if any) are not the C loop's
        p_inc, p_res = ctx.history_buffers(max_iter)
        if not keep:
            ctx.S.fact_valid = 0
        st = ctx.lib.anc_static_newton(ctx.S, ctx.ffi.from_buffer("double[]", q), float(lam), float(atol),
                                       float(rtol), int(max_iter), 0 if criterion == "increment" else 1,
                                       float(rtol_residual), p_inc, p_res, ctx.n_iter, float(theta))
        k = int(ctx.n_iter[0])
        inc, res = ctx.hist_inc[:k].tolist(), ctx.hist_res[:k].tolist()
        if st in (SINGULAR, INDEFINITE) and not self.system.pattern.banded:
            return "fallback", inc, res
        if st == SINGULAR:
            raise ctx.singular_error()
        return ("ok" if st == OK else "noconv"), inc, res

    # ------------------------------------------------------------------ fast path: dynamics
    def run_dynamic(self, q: np.ndarray, v: np.ndarray, *, t_end: float, h: float, min_step: float,
                    params: tuple[float, float, float, float], atol: float, rtol: float, max_iter: int,
                    full: bool, save_every: int, outputs: list[int], refresh: str,
                    record: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None],
                    progress: Callable[[float], None], log_reductions: Callable[[int, float], None],
                    chunked: bool, dissipated: Callable[[np.ndarray], None] | None = None) -> dict:
        """The shared generalized-α loop (runtime/solvers/dynamic.py) in C, from (q, v) at rest
        forces: the consistent acceleration, the steps, and the records, which come back through
        ``record(t, outputs, T, U, V)`` in chunks (a chunk of ``chunk_steps`` steps per C call,
        so output files and the progress bar follow the run and Ctrl-C is honoured between
        chunks). Returns the final (t, q, v, a), the counts, and on failure 'status' with the
        failed step's (t, h)."""
        if refresh not in REFRESH:
            raise ValueError(f"refresh {refresh!r}: use {', '.join(map(repr, REFRESH))}")
        ctx, s = self.ctx, self.system
        self.factors_for = None
        ffi, lib = ctx.ffi, ctx.lib
        n = s.n
        am, af, gamma, beta = params
        chunk_steps = self.chunk_steps or (CHUNK_STEPS if chunked else CHUNK_STEPS_QUIET)
        chunk_steps = max(1, int(chunk_steps))
        n_steps = math.ceil(t_end / h * (1 + 1e-12))
        rec_cap = int(min(min(chunk_steps, n_steps + 2) // save_every + 3, MAX_RECORDS))
        n_out = len(outputs)
        out_idx = np.array(outputs if outputs else [0], dtype=np.int64)
        a, fq, qk, fk = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        rec = {k: np.zeros(rec_cap) for k in ("t", "T", "U", "V")}
        rec_o = np.zeros((rec_cap, max(n_out, 1)))
        rec_Wd = np.zeros(rec_cap)  # the dissipated energy per record (a damped system)
        keep = []

        def P(x, ctype="double"):
            c = ffi.from_buffer(f"{ctype}[]", x)
            keep.append(c)
            return c

        D = ffi.new("anc_dyn *")
        D.t, D.t_end, D.h, D.hh, D.min_step = 0.0, float(t_end), float(h), float(h), float(min_step)
        D.am, D.af, D.gamma, D.beta, D.atol, D.rtol = am, af, gamma, beta, float(atol), float(rtol)
        D.max_iter, D.full, D.save_every, D.policy = int(max_iter), bool(full), int(save_every), REFRESH[refresh]
        D.theta_max, D.k_refresh = (THETA_COROT, K_COROT) if refresh == "corotated" else (THETA_MAX, K_REFRESH)
        D.rot_from, D.theta_rot2, D.rot2 = ROT_FROM, THETA_ROT2, 0
        if refresh == "corotated" and not full:
            ctx.rotation_tables()
        D.max_steps = chunk_steps
        D.q, D.v, D.a, D.fq, D.qk, D.fk = P(q), P(v), P(a), P(fq), P(qk), P(fk)
        D.n_out, D.out_idx = n_out, P(out_idx, "int64_t")
        D.rec_cap, D.n_rec = rec_cap, 0
        D.rec_t, D.rec_o, D.rec_T, D.rec_U, D.rec_V = P(rec["t"]), P(rec_o), P(rec["T"]), P(rec["U"]), P(rec["V"])
        if ctx.S.damped:
            D.vk, D.rec_Wd, D.e_diss = P(np.zeros(n)), P(rec_Wd), 0.0
        ctx.S.fact_valid = 0

        def harvest() -> None:
            k = int(D.n_rec)
            if k:
                record(rec["t"][:k].copy(), rec_o[:k, :n_out].copy(), rec["T"][:k].copy(), rec["U"][:k].copy(),
                       rec["V"][:k].copy())
                if dissipated is not None and ctx.S.damped:
                    dissipated(rec_Wd[:k].copy())
                D.n_rec = 0

        out = {"a": a}
        st = lib.anc_dyn_init(ctx.S, D, 1)
        if st == SINGULAR:
            raise ctx.singular_error("mass matrix", s.M_data)
        if st == NONFINITE:
            out.update(status="initial", t=0.0)
            return out
        reductions = 0
        while True:
            st = lib.anc_dyn_run(ctx.S, D)
            harvest()
            if D.reductions > reductions:
                log_reductions(int(D.reductions - reductions), float(D.t))
                reductions = int(D.reductions)
            progress(float(D.t))
            if st != CHUNK:
                break
        out.update(t=float(D.t), steps=int(D.step_no), iters=int(D.iters), facts=int(D.facts),
                   reductions=int(D.reductions))
        if st == SINGULAR:
            hs = float(D.fail_h)
            data = None
            if not s.pattern.banded:
                data = (1 - af) * s.force_and_tangent_data(q)[1] + (1 - am) / (beta * hs * hs) * s.M_data
            raise ctx.singular_error(data=data)
        if st in (NOCONV, NONFINITE):
            out.update(status="nonfinite" if st == NONFINITE else "noconv", t=float(D.fail_t), h=float(D.fail_h),
                       steps=int(D.step_no))
        return out


# ---------------------------------------------------------------------------- the older entry points

def use_native(system, engine: str) -> bool:
    """Whether ``engine=`` ('python', 'native' — an error if it cannot run —, 'auto') runs the
    native engine on ``system``."""
    if engine == "python":
        return False
    if engine not in ("auto", "native"):
        raise ValueError(f"engine {engine!r}: use 'auto', 'native' or 'python' here (the solvers' engine= also takes "
                         "'petsc', under mpiexec)")
    return NativeEngine.usable(system, explicit=engine == "native")


@contextlib.contextmanager
def _Lease(system) -> Iterator[_Context]:
    """The system's native context for one run (tests and benchmarks reach the C side through it)."""
    from ..base import instance
    with instance(system, NativeEngine).lease() as eng:
        yield eng.ctx
