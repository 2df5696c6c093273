"""Newton's method on the free coordinates x, written once for every engine, statics and dynamics.

Each iteration evaluates the residual R(x) (and, when the refresh rule asks, the iteration
matrix A), factorises A, and takes x ← x − A⁻¹R. Converged when the scaled increment
‖Δx‖ / (atol + rtol‖x‖) ≤ 1 (the criterion Exudyn calls residualMode 1); with ``criterion='both'``
also ‖R(x)‖ ≤ rtol_residual · max(‖λF‖, ‖f‖).

Modified Newton keeps the factors of an earlier iteration (``Engine.factors_for`` says what they
were made for); the two rules that decide when to refresh them are written here, once:

- ``Contraction`` (statics): refresh at the next iteration when an increment did not contract by
  THETA_MODIFIED; factors are kept across load steps;
- ``FromIteration`` (the time loop): a fresh matrix at a step's first iteration when the kept one is
  for another step size, and at every iteration from the REFRESH_FROM-th on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from ..engines.base import Engine, NonFiniteMatrix
from ..errors import SingularModelError
from .schemes import THETA_MODIFIED

REFRESH_FROM = 5  # the time loop's modified Newton: a fresh iteration matrix from this iteration of a step on


@dataclass(frozen=True)
class Tolerances:
    """Convergence of one Newton solve: ‖Δx‖ ≤ atol + rtol‖x‖ within ``max_iter`` iterations."""

    atol: float
    rtol: float
    max_iter: int
    criterion: str = "increment"  # or 'both': the residual test too (statics)
    rtol_residual: float = 1e-8


class Contraction:
    """Statics: full Newton (``modified`` False), or keep the factors while ‖Δx_k‖ ≤ θ‖Δx_k−1‖."""

    tag = ("static",)

    def __init__(self, modified: bool, theta: float = THETA_MODIFIED):
        self.modified, self.theta = modified, theta

    def first(self, eng: Engine) -> bool:
        return not (self.modified and eng.factors_for == self.tag)

    def next(self, it: int, refreshed: bool, inc: float, inc_prev: float) -> bool:
        return not self.modified or (not refreshed and it > 1 and inc > self.theta * inc_prev)


class FromIteration:
    """The time loop: full Newton, or a kept matrix refreshed from iteration REFRESH_FROM on."""

    def __init__(self, full: bool, h: float):
        self.full, self.tag = full, ("step", h)

    def first(self, eng: Engine) -> bool:
        return self.full or eng.factors_for != self.tag

    def next(self, it: int, refreshed: bool, inc: float, inc_prev: float) -> bool:
        return self.full or it + 1 >= REFRESH_FROM


@dataclass
class Outcome:
    x: object
    converged: bool
    iterations: int = 0
    factorizations: int = 0


def newton(eng: Engine, x, residual: Callable, rule, tol: Tolerances, *,
           on_iteration: Callable[[int, float, float], None] | None = None,
           residual_scale: Callable | None = None, singular_fails_step: bool = False) -> Outcome:
    """Newton iterations from x. ``residual(x, tangent)`` returns (R, f) and, with ``tangent``,
    has the engine assemble the iteration matrix. ``on_iteration(it, increment, ‖R‖)`` records
    the history. A singular matrix raises SingularModelError, except after the first iteration
    of a time step (``singular_fails_step``: a diverging iterate, the step is reduced); a
    non-finite one fails the solve."""
    out = Outcome(x, False)
    refresh, inc_prev = rule.first(eng), 0.0
    for it in range(1, tol.max_iter + 1):
        R, f = residual(x, refresh)
        rnorm = eng.norm(R)
        if not math.isfinite(rnorm):
            out.iterations = it  # counted, as where the solve runs on (the C loops)
            if on_iteration:
                on_iteration(it, math.inf, rnorm)
            break
        if refresh:
            eng.factors_for = None
            try:
                eng.factorise()
            except NonFiniteMatrix:
                if on_iteration:
                    on_iteration(it, math.inf, rnorm)
                break
            except SingularModelError:
                if singular_fails_step and it > 1:
                    break  # a refused factorisation is no iteration
                raise
            eng.factors_for = rule.tag
            out.factorizations += 1
        try:
            dx = eng.solve(-R)
        except SingularModelError:
            if singular_fails_step and it > 1:
                break
            raise
        x = x + dx
        out.x, out.iterations = x, it
        inc = eng.norm(dx) / (tol.atol + tol.rtol * eng.norm(x))
        if on_iteration:
            on_iteration(it, inc, rnorm)
        if not math.isfinite(inc):
            break
        if inc <= 1.0:
            if tol.criterion == "increment" or residual_scale is None:
                out.converged = True
                return out
            # the residual test: ‖R(x)‖ ≤ rtol_residual · max(‖λF‖, ‖f‖ at this iteration's start)
            ref = max(residual_scale(f), 1e-300)
            R1, _ = residual(x, False)
            if eng.norm(R1) <= tol.rtol_residual * ref:
                out.converged = True
                return out
        refresh = rule.next(it, refresh, inc, inc_prev)
        inc_prev = inc
    eng.factors_for = None  # not converged: the next attempt (a smaller step) starts afresh
    return out
