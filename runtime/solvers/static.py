"""Static equilibrium f(q) = λ F_ext by Newton–Raphson with load stepping.

Convergence is tested on the scaled increment ‖Δq‖ ≤ atol + rtol‖q‖ (the criterion Exudyn calls
residualMode 1) and the residual ‖R‖ is reported beside it; ``criterion='both'`` also requires
‖R‖ ≤ rtol_residual · max(‖λF‖, ‖f‖). A failed load step is halved (adaptive stepping) down to
``min_step``; then a ConvergenceError keeps the last converged state.

The loops are this module's and runtime/solvers/newton.py's, on any engine's primitives
(runtime/engines/base.py); the native engine runs the Newton loop of a load step in C when it can.
"""
from __future__ import annotations

import dataclasses
import logging

import numpy as np

from ..engines.base import select
from ..errors import ConvergenceError
from ..system import validate
from . import settings
from .newton import Contraction, Tolerances, newton
from .results import Iteration, StaticResult  # noqa: F401  (re-exported: the result types live in results.py)
from .schemes import THETA_MODIFIED  # noqa: F401

log = logging.getLogger("ancfgen")


def solve_static(system, *, load_steps: int = 1, atol: float = 1e-10, rtol: float = 1e-10,
                 max_iter: int = 25, adaptive: bool = True, min_step: float = 1e-4,
                 criterion: str = "increment", rtol_residual: float = 1e-8,
                 q_start: np.ndarray | None = None, engine: str = "auto", newton: str = "full",
                 t: float = 0.0) -> StaticResult:
    """Equilibrium under the model's loads, reached in ``load_steps`` equal load increments.

    Returns the converged state and the Newton history (load factor, iteration, scaled increment,
    residual). A step that fails is halved while ``adaptive``; below ``min_step`` the solve stops
    with a ConvergenceError whose ``state`` is the last converged StaticResult.

    ``engine``: 'python' (numpy/scipy primitives), 'native' (C primitives, and the Newton loop in
    C: a banded pattern, or a sparse one with CHOLMOD), 'auto' (native when it can, else Python) or
    'petsc' (PETSc over MPI: ``mpiexec -n N python script.py``, runtime/engines/petsc/engine.py).
    ``newton``: 'full' (a factorisation per iteration) or 'modified' (factors kept while the
    increments contract by THETA_MODIFIED, across load steps too: on large plate models, where the
    factorisation is most of the cost, one or two per solve instead of one per iteration).
    ``t``: the time at which drivers and loads in time are evaluated (models with joints; the load
    factor λ scales the dead loads and the loads in time alike). The multipliers of the converged
    state are in ``result.multipliers`` (None for a model without joints).
    """
    load_steps, atol, rtol, max_iter, min_step, rtol_residual = settings.static(
        load_steps=load_steps, atol=atol, rtol=rtol, max_iter=max_iter, min_step=min_step, criterion=criterion,
        rtol_residual=rtol_residual, newton=newton, engine=engine)
    if q_start is not None:
        q_start = validate.state_vector(system, q_start, "q_start")
    validate.system_data(system, e0=engine != "petsc")  # the PETSc engine checks its own elements'
    tol = Tolerances(atol, rtol, max_iter, criterion, rtol_residual)
    rule = Contraction(newton == "modified")
    q = (system.q0 if q_start is None else np.asarray(q_start, float)).copy()
    q[system.fixed_idx] = system.fixed_val
    result = StaticResult(q.copy(), 0.0, False)
    with select(system, engine, {"static"}).lease() as eng:
        lam, step = 0.0, 1.0 / load_steps
        fresh = True  # the first load step does not reuse factors of an earlier solve
        while lam < 1.0 - 1e-14:
            target = min(1.0, lam + step)
            q_new, ok, multipliers = _load_step(eng, result.q, target, tol, rule, result.history, fresh, t)
            fresh = False
            if ok:
                lam = target
                result.q, result.load_factor, result.multipliers = q_new, lam, multipliers
                result.steps.append(lam)
                step = min(1.0 / load_steps, 2 * step)  # grow back towards the requested step (as the time loop does)
                continue
            if not adaptive or step / 2 < min_step:
                last = result.history[-1] if result.history else None
                raise ConvergenceError(
                    f"Newton did not converge at load factor {target:.6g} (step {step:.3g}, last scaled increment "
                    f"{last.increment if last else float('nan'):.3g}, residual {last.residual if last else float('nan'):.3g}); "
                    f"the last converged load factor is {lam:.6g} (kept in .state). Try more load steps, "
                    f"a larger max_iter, or check for a snap-through/instability (solve_continuation follows the path past a "
                    f"limit point)", state=result, history=result.history)
            step /= 2
            log.info("load step failed at λ = %.6g; halving the step to %.3g", target, step)
    result.converged = True
    return result


def _load_step(eng, q: np.ndarray, lam: float, tol: Tolerances, rule: Contraction,
               history: list, fresh: bool, t: float = 0.0) -> tuple[np.ndarray, bool, np.ndarray | None]:
    """Newton at load factor λ from q (all coordinates): the engine's C loop where it has one
    (``fast_paths``), else (or where the C loop hands over) the shared loop over its primitives.
    Returns (q, converged, the multipliers: None for an engine without them)."""
    done = 0
    if fresh:
        eng.factors_for = None
    if "static" in eng.fast_paths and eng.use_fast_paths:
        q = q.copy()
        status, inc, res = eng.static_newton(q, lam, atol=tol.atol, rtol=tol.rtol, max_iter=tol.max_iter,
                                             criterion=tol.criterion, rtol_residual=tol.rtol_residual,
                                             theta=rule.theta if rule.modified else 0.0,
                                             keep=rule.modified and not fresh)
        history.extend(Iteration(lam, i + 1, inc[i], res[i]) for i in range(len(inc)))
        if status != "fallback":
            return q, status == "ok", None
        done = len(inc)  # CHOLMOD refused the tangent: the shared loop over the pivoted LU continues
        eng.factors_for = None
    eng.at_time(t, lam)
    F = eng.external()
    lamF = lam * F

    def residual(x, tangent):
        f = eng.forces(x, tangent)
        return f - lamF, f

    def record(it, inc, rnorm):
        history.append(Iteration(lam, done + it, inc, rnorm))

    out = newton(eng, eng.static_start(eng.vector(q), lamF), residual, rule,
                 dataclasses.replace(tol, max_iter=tol.max_iter - done),
                 on_iteration=record, residual_scale=lambda f: max(eng.norm(lamF), eng.norm(f)))
    return eng.full(out.x), out.converged, eng.multipliers(out.x)
