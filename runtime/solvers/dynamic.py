"""Implicit time integration: generalized-α (Chung & Hulbert 1993), Newmark as a special case.

Equation of motion M q̈ + f(q) = F (M constant, F dead loads). With the spectral radius at
infinite frequency ρ∞: α_m = (2ρ∞ − 1)/(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1), γ = ½ − α_m + α_f,
β = ¼(1 − α_m + α_f)²; the balance is taken at the intermediate points
  M [(1 − α_m) a_{n+1} + α_m a_n] + (1 − α_f) f(q_{n+1}) + α_f f(q_n) = F,
with Newmark's q_{n+1} = q_n + h v_n + h²[(½ − β) a_n + β a_{n+1}],
v_{n+1} = v_n + h[(1 − γ) a_n + γ a_{n+1}]. ``scheme='newmark'`` sets α_m = α_f = 0 (γ = ½, β = ¼:
the trapezoidal rule). The iteration matrix is (1 − α_m)/(βh²) M + (1 − α_f) K.

Newton: 'full' refactors every iteration; 'modified' keeps the factorisation across iterations
and steps and refreshes it when convergence slows (runtime/solvers/newton.py). A step whose
Newton fails is retried with h/2 (down to ``min_step``); then a ConvergenceError keeps the last
good state. This loop runs on every engine's primitives; the native engine runs the same loop
in C (its fast path, with two more refresh rules).
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..engines.base import select
from ..errors import ConvergenceError
from ..output.progress import Progress
from ..output.recorder import DeadLoads, Recorder
from ..system import validate
from . import settings
from .newton import FromIteration, Tolerances, newton as newton_solve
from .results import DynamicResult, MultibodyOutput, State  # noqa: F401  (re-exported: the result types live in results.py)
from .schemes import generalized_alpha, scheme_parameters  # noqa: F401

log = logging.getLogger("ancfgen")
REFRESH_RULES = ("reference", "contraction", "corotated")


def integrate(system, t_end: float, h: float, *, rho_inf: float = 0.9, scheme: str = "generalized-alpha",
              newton: str = "modified", atol: float = 1e-10, rtol: float = 1e-10, max_iter: int = 12,
              min_step: float | None = None, outputs: Sequence[int] = (), save_every: int = 1,
              v0: np.ndarray | None = None, q0: np.ndarray | None = None, output_file: str | Path | None = None,
              progress: bool | None = None, engine: str = "auto", refresh: str | None = None) -> DynamicResult:
    """Integrate from the reference (or ``q0``) at rest (or ``v0``) to ``t_end`` with step ``h``.

    ``outputs``: global coordinate indices to record (``system.index(node, 'r', 1)``); the energies
    are always recorded. ``output_file``: a CSV written as the run goes (an interrupted run keeps
    its rows). Convergence: ‖Δq‖ ≤ atol + rtol‖q‖ on the free coordinates.

    ``engine``: 'python' (numpy/scipy primitives), 'native' (C primitives, and this loop in C:
    a banded pattern, or a sparse one with CHOLMOD), 'auto' (native when it can, else Python) or
    'petsc' (the same loop with distributed vectors and matrices under ``mpiexec -n N``,
    runtime/engines/petsc/engine.py; the result on every rank).
    ``refresh``: the modified-Newton refresh rule, 'reference' (runtime/solvers/newton.py:
    FromIteration), or, in the native engine's C loop only, 'contraction' (keep the matrix across
    steps, refresh it when ‖Δq_k‖/‖Δq_k−1‖ exceeds THETA_MAX, see
    runtime/engines/native/c/loops.c) or 'corotated' (the reference rule, with the stale iteration
    matrix applied in each node's frame rotated since the factorisation, from r_x in the plane and
    from a slope pair in space ((r_x, r_y), or (r_y, r_z) for a beam node without r_x; r_x alone
    for a cable); the cost per step stays flat in n on short elements, where the other rules
    refactorise more and more often). Default (None): 'corotated' for modified Newton with
    ``engine='auto'`` when the native engine runs, else 'reference' (so ``engine='native'`` runs
    the shared loop's rule).

    A run whose energy balance is violated by more than ``validate.ENERGY_TOL`` of its largest
    energy ends with an EnergyBalanceWarning (the step is probably too large, even if Newton
    converged).
    """
    t_end, h, atol, rtol, max_iter, min_step, save_every = settings.dynamic(
        t_end=t_end, h=h, atol=atol, rtol=rtol, max_iter=max_iter, min_step=min_step, save_every=save_every,
        newton=newton, engine=engine)
    outputs = validate.coordinate_indices(system, outputs, "outputs")
    q0 = None if q0 is None else validate.state_vector(system, q0, "q0")
    v0 = None if v0 is None else validate.state_vector(system, v0, "v0")
    validate.system_data(system, e0=engine != "petsc")  # the PETSc engine checks its own elements'
    params = scheme_parameters(t_end, h, scheme, rho_inf, newton)
    if refresh is not None:
        settings.choice(refresh, "refresh", REFRESH_RULES)
    loads = DeadLoads.of(system, outputs)  # their potential is recorded through extra outputs
    run = _Run(system, t_end, h, params, newton == "full", Tolerances(atol, rtol, max_iter),
               min_step, outputs + loads.extra, save_every)
    with select(system, engine, {"dynamic"} | ({f"refresh:{refresh}"} if refresh else set())).lease() as eng:
        fast = "dynamic" in eng.fast_paths and eng.use_fast_paths
        if refresh is None:  # 'corotated' exists in the native engine's C loop only
            refresh = "corotated" if engine == "auto" and newton == "modified" and fast and \
                "refresh:corotated" in eng.features else "reference"
        progress = (t_end / h > 20000) if progress is None else progress
        run.bar = Progress(t_end, progress and eng.on_root())
        run.rec = Recorder([system.label(i) for i in outputs], output_file, write=eng.on_root(), loads=loads)
        q = (system.q0 if q0 is None else q0).copy()
        q[system.fixed_idx] = system.fixed_val
        v = np.zeros(system.n) if v0 is None else v0.copy()
        v[system.fixed_idx] = 0.0
        try:
            if fast:
                res = run.fast(eng, q, v, refresh, chunked=output_file is not None or bool(progress))
            else:
                if refresh != "reference":
                    raise settings.SettingsError(f"refresh {refresh!r}: the shared loop has only the 'reference' rule "
                                     f"(the native engine's fast path has the others)")
                res = run.shared(eng, q, v)
        finally:
            run.rec.close()
    validate.energy_balance(system, res, q0, h)
    return res


class _Run:
    """One integration: its settings, recorder and counters, and the two ways to run it."""

    def __init__(self, system, t_end, h, params, full, tol, min_step, outputs, save_every):
        self.system, self.t_end, self.h, self.params = system, t_end, h, params
        self.full, self.tol, self.min_step = full, tol, min_step
        self.outputs, self.save_every = outputs, save_every
        self.bar: Progress | None = None
        self.rec: Recorder | None = None
        self.lam: list = []  # multipliers per saved step (systems with joints)
        self.states: list = []  # all coordinates per saved step (systems with rigid bodies)
        self.violation = 0.0
        self.power: list = []  # the power of the drivers and loads in time, per saved step

    def error(self, t: float, hs: float, state: State, why: str = "", step: int | None = None) -> ConvergenceError:
        where = f"time step {step + 1}, t = {t:.6g} → {t + hs:.6g}," if step is not None else \
            f"time step t = {t:.6g} → {t + hs:.6g}"
        return ConvergenceError(
            f"{where} did not converge even at h = {hs:.3g} (min_step {self.min_step:.3g}){why}; the last good "
            f"state at t = {t:.6g} is kept in .state. Try a smaller h, full Newton, or more damping (smaller rho_inf)",
            state=state)

    def result(self, state: State, steps, iters, facts, reductions, wall0) -> DynamicResult:
        t, o, T, U, V = self.rec.arrays()
        res = DynamicResult(t, o, self.rec.labels, T, U, V, state, steps, iters, facts, reductions,
                            time.perf_counter() - wall0, loads=self.rec.load_potential())
        if self.lam:  # joints: reactions, every coordinate, and the work of the drivers and loads in time
            res.multibody = MultibodyOutput(self.system, np.array(self.lam), np.array(self.states), self.violation,
                                            res.t, np.array(self.power))
            res.work = res.multibody.work
        return res

    # ------------------------------------------------------------------ the shared loop
    def shared(self, eng, q: np.ndarray, v: np.ndarray) -> DynamicResult:
        am, af, gamma, beta = self.params
        t_end, h, tol = self.t_end, self.h, self.tol
        x, vx = eng.vector(q), eng.vector(v)
        eng.at_time(0.0)
        F = eng.external()
        x, a = eng.start(x, vx, F)  # consistent initial acceleration: M a0 = F − f(q0) (− Φ_qᵀλ0)
        f = eng.forces(x, False)
        wall0 = time.perf_counter()
        self.record(eng, 0.0, x, vx)
        t, step_no, iters, facts, reductions = 0.0, 0, 0, 0, 0
        eng.factors_for = None
        hh = h
        while t < t_end - 1e-12 * t_end:
            hs = min(hh, t_end - t)
            ib, ca = 1.0 / (beta * hs * hs), (0.5 - beta) / beta
            c_m = (1 - am) * ib
            xn, vn, an, fn = x, vx, a, f
            pn = xn + hs * vn  # a(x) = (x − q_n − h v_n)/(β h²) − (½ − β)/β a_n
            if eng.loads_vary:  # drivers and loads at t_{n+1}; the load averaged like the forces
                eng.at_time(t + hs)
                F1 = eng.external()
                rc = af * (fn - F) - (1 - af) * F1
            else:
                F1 = F
                rc = af * fn - F

            def residual(xk, tangent):
                # R = M[(1 − α_m) a_k + α_m a_n] + (1 − α_f) f_k + α_f f_n − F (predictor x_k = q_n)
                ak = (xk - pn) * ib - ca * an
                fk = eng.forces(xk, tangent, 1 - af, c_m)
                return eng.mass_times((1 - am) * ak + am * an) + (1 - af) * fk + rc, fk

            out = newton_solve(eng, xn, residual, FromIteration(self.full, hs), tol, singular_fails_step=True)
            iters += out.iterations
            facts += out.factorizations
            if not out.converged:
                eng.factors_for = None
                if eng.loads_vary:
                    eng.at_time(t)
                if hs / 2 < self.min_step:
                    raise self.error(t, hs, State(t, eng.full(xn), eng.full(vn, False), eng.full(an, False)))
                hh = hs / 2
                reductions += 1
                log.info("Newton failed at t = %.6g; reducing the step to %.3g", t, hh)
                continue
            x = out.x
            a = (x - pn) * ib - ca * an
            vx = vn + hs * ((1 - gamma) * an + gamma * a)
            f = eng.forces(x, False)
            F = F1
            t += hs
            step_no += 1
            if hh < h:  # grow back towards the requested step after a reduction
                hh = min(h, 2 * hh)
            if step_no % self.save_every == 0 or t >= t_end - 1e-12 * t_end:
                self.record(eng, t, x, vx)
            self.bar.update(t)
        state = State(t, eng.full(x), eng.full(vx, False), eng.full(a, False))
        return self.result(state, step_no, iters, facts, reductions, wall0)

    def record(self, eng, t: float, x, v) -> None:
        T = eng.kinetic_energy(v)
        self.rec.add(t, eng.values(x, self.outputs), T, eng.strain_energy(x), eng.gravity_potential(x))
        lam = eng.multipliers(x)
        if lam is not None:  # joint reactions and the position-level violation, per saved step
            self.lam.append(lam)
            self.power.append(eng.power(x, v))
            self.states.append(eng.full(x))
            self.violation = max(self.violation, eng.violation(x))

    # ------------------------------------------------------------------ the native engine's C loop
    def fast(self, eng, q: np.ndarray, v: np.ndarray, refresh: str, chunked: bool) -> DynamicResult:
        wall0 = time.perf_counter()

        def reductions(k: int, t: float) -> None:
            log.info("Newton failed %d time(s) up to t = %.6g; the step was reduced", k, t)

        out = eng.run_dynamic(q, v, t_end=self.t_end, h=self.h, min_step=self.min_step, params=self.params,
                              atol=self.tol.atol, rtol=self.tol.rtol, max_iter=self.tol.max_iter, full=self.full,
                              save_every=self.save_every, outputs=self.outputs, refresh=refresh,
                              record=self.rec.add, progress=self.bar.update, log_reductions=reductions,
                              chunked=chunked)
        a = out["a"]
        status = out.get("status")
        if "multibody" in out:  # an engine with multipliers: its reactions, coordinates, power and violation
            lam, states, power, self.violation = out["multibody"]
            self.lam, self.states, self.power = list(lam), list(states), list(power)
        if status == "initial":
            raise ConvergenceError("the initial acceleration is not finite (check the model's loads and state)",
                                   state=State(0.0, q.copy(), v.copy(), a.copy()))
        if status in ("noconv", "nonfinite"):
            why = " (non-finite values in the Newton iteration)" if status == "nonfinite" else ""
            raise self.error(out["t"], out["h"], State(out["t"], q.copy(), v.copy(), a.copy()), why, out["steps"])
        return self.result(State(out["t"], q, v, a), out["steps"], out["iters"], out["facts"], out["reductions"],
                           wall0)
