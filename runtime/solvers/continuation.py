"""Arc-length continuation (Crisfield's cylindrical arc length): the static path f(q) = λ F past limit points.

Load control (``solve_static``) cannot pass a maximum of the load: beyond it there is no nearby equilibrium
at a larger λ, and Newton fails (snap-through). Here the load factor λ is an unknown beside the free
coordinates x, and each step adds the constraint ‖Δx‖ = Δl on the step's increment (Crisfield 1981, the
cylindrical form: the load does not enter the arc length, so its scale does not matter). Per iteration,
with K the tangent at the iterate (Batoz & Dhatt's bordering: two solves with one factorisation),

    δx_R = −K⁻¹ R,   δx_F = K⁻¹ F,   δx = δx_R + δλ δx_F,   ‖Δx + δx‖² = Δl²,

a quadratic in δλ whose root is the one that keeps the step's direction (the larger Δx_new·Δx_old);
complex roots fail the step, which is retried with half the arc length. The predictor follows the
previous step's direction (the sign of Δx_prev·δx_F, Feng et al. 1996), so the path turns at limit
points in λ, and snap-backs (limit points in x) are followed because the constraint does not involve λ.
The arc length adapts to the iterations: Δl ← Δl·√(target_iter / iterations), within [½, 2]×.

Models with joints (multipliers) work on the coordinates: the arc length measures their part of the
unknowns only. Torques on rigid bodies (loads that depend on q and scale with the load factor) are refused.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..engines.base import select
from ..errors import ConvergenceError, ModelError, SettingsError
from ..system import validate
from . import settings

log = logging.getLogger("ancfgen")


@dataclass
class ContinuationResult:
    """The equilibrium path: ``load_factors[k]`` and ``states[k]`` (all coordinates) at each converged point,
    the start included; ``iterations[k]`` and ``arc_lengths[k]`` of the step that reached it."""

    load_factors: np.ndarray
    states: np.ndarray
    iterations: list[int] = field(default_factory=list)
    arc_lengths: list[float] = field(default_factory=list)
    finished: bool = False  # reached lambda_max or the ``until`` condition (False: max_steps ran out)
    multipliers: list = field(default_factory=list, repr=False)

    def coordinate(self, index: int) -> np.ndarray:
        """One coordinate along the path (e.g. ``system.index(node, "r", 1)``)."""
        return self.states[:, index]

    @property
    def limit_points(self) -> list[int]:
        """Indices of the path points where λ has a local maximum or minimum (the path turns in λ)."""
        d = np.diff(self.load_factors)
        return [k + 1 for k in range(len(d) - 1) if d[k] * d[k + 1] < 0]


def solve_continuation(system, *, arc_length: float | None = None, first_step: float = 0.1, max_steps: int = 200,
                       lambda_max: float = 1.0, until: Callable[[np.ndarray, float], bool] | None = None,
                       atol: float = 1e-10, rtol: float = 1e-10, criterion: str = "increment",
                       rtol_residual: float = 1e-8, max_iter: int = 20,
                       target_iter: int = 5, min_arc: float | None = None, max_arc: float | None = None,
                       q_start: np.ndarray | None = None, engine: str = "auto", t: float = 0.0) -> ContinuationResult:
    """Follow the equilibrium path f(q) = λ F_ext from q_start (default: the reference) at λ = 0.

    ``arc_length``: the first step's Δl on the free coordinates; by default that of a linear step of
    ``first_step`` in λ (Δl = first_step·‖K⁻¹F‖). Stops when λ ≥ ``lambda_max``, when ``until(q, λ)`` is
    true (q all coordinates; e.g. a displacement beyond a value) or after ``max_steps`` steps. A point is
    converged when the corrector's increments are small, ‖δx‖ ≤ atol + rtol‖x‖ and |δλ| ≤ atol + rtol|λ|
    (``criterion='both'``: also ‖R‖ ≤ rtol_residual·max(‖λF‖, ‖f‖), as in solve_static). A step that fails is retried with half
    the arc length down to ``min_arc`` (default Δl₀·1e-6); then a ConvergenceError keeps the path so far
    in ``.state``. ``engine``: 'auto', 'python' or 'native' (its primitives; the loop is this module's).
    """
    settings.engine(engine, ("auto", "python", "native"))
    settings.choice(criterion, "criterion", ("increment", "both"))
    a, r = settings.tolerances(atol, rtol)
    rr = settings.positive(rtol_residual, "rtol_residual")
    max_iter = settings.positive_int(max_iter, "max_iter", settings.MAX_COUNT)
    target = settings.positive_int(target_iter, "target_iter", max_iter)
    max_steps = settings.positive_int(max_steps, "max_steps", 10**7)
    lam_max = settings.real(lambda_max, "lambda_max")
    first = settings.positive(first_step, "first_step")
    if q_start is not None:
        q_start = validate.state_vector(system, q_start, "q_start")
    validate.system_data(system)
    q = (system.q0 if q_start is None else np.asarray(q_start, float)).copy()
    q[system.fixed_idx] = system.fixed_val
    n = int(system.free.size)
    with select(system, engine, {"static"}).lease() as eng:
        if getattr(getattr(eng, "mb", None), "has_torques", False):  # their amplitude is inside f(q)
            raise ModelError("solve_continuation: torques on rigid bodies scale with the load factor inside the "
                             "q-dependent forces, which the arc-length loop does not differentiate; use dead loads")
        eng.at_time(t, 1.0)
        F = np.asarray(eng.external(), float)
        if not np.any(F[:n]) or not np.all(np.isfinite(F)):
            raise ModelError("solve_continuation: the model has no (finite) external load to scale; add loads")
        x = np.asarray(eng.static_start(eng.vector(q), 0.0 * F), float)

        def residual(x, lam, tangent):
            return np.asarray(eng.forces(x, tangent), float) - lam * F

        def bordered(x, lam):
            R = residual(x, lam, True)
            eng.factors_for = None
            eng.factorise()
            return R, np.asarray(eng.solve(-R), float), np.asarray(eng.solve(F), float)

        lam = 0.0
        R, _, dxF = bordered(x, lam)
        if arc_length is None:
            dl = first * float(np.linalg.norm(dxF[:n]))
        else:
            dl = settings.positive(arc_length, "arc_length")
        dl_min = settings.positive(min_arc, "min_arc") if min_arc is not None else dl * 1e-6
        dl_max = settings.positive(max_arc, "max_arc") if max_arc is not None else dl * 1e3
        lams, states = [lam], [eng.full(x).copy()]  # stacked into the result once (np.vstack per step is O(steps²))
        out = ContinuationResult(np.array(lams), np.array(states), [0], [0.0], False, [eng.multipliers(x)])
        prev = None  # the last step's increment (Δx, Δλ)
        steps = 0
        while steps < max_steps:
            step = _step(x, lam, dl, dxF, F, prev, bordered, residual, n, a, r, rr if criterion == "both" else None,
                         max_iter)
            if step is None:
                dl /= 2
                if dl < dl_min:
                    out.load_factors, out.states = np.array(lams), np.array(states)
                    raise ConvergenceError(
                        f"arc-length step failed at λ = {lam:.6g} with the arc length down to {dl:.3g} (min_arc "
                        f"{dl_min:.3g}); the path so far is in .state (a bifurcation, or a tighter tolerance than the "
                        "residual can meet?)", state=out)
                log.info("arc-length step failed at λ = %.6g; halving the arc length to %.3g", lam, dl)
                _, _, dxF = bordered(x, lam)
                continue
            x_new, lam_new, its, dxF = step
            prev = (x_new - x, lam_new - lam)
            x, lam = x_new, lam_new
            steps += 1
            lams.append(lam)
            states.append(eng.full(x).copy())
            out.iterations.append(its)
            out.arc_lengths.append(dl)
            out.multipliers.append(eng.multipliers(x))
            if lam >= lam_max or (until is not None and until(states[-1], lam)):
                out.finished = True
                break
            dl = min(dl_max, dl * min(2.0, max(0.5, math.sqrt(target / max(its, 1)))))
    out.load_factors, out.states = np.array(lams), np.array(states)
    return out


def _step(x, lam, dl, dxF, F, prev, bordered, residual, n, atol, rtol, rtol_residual, max_iter):
    """One arc-length step from the converged (x, λ) with the tangent solve δx_F = K⁻¹F there: the
    predictor, then corrector iterations on the cylinder ‖Δx‖ = Δl. Returns (x, λ, iterations, δx_F at the
    new point) or None (diverged, complex roots, or not converged in max_iter)."""
    u = dxF[:n]
    nu = float(np.linalg.norm(u))
    if not math.isfinite(nu) or nu == 0:
        return None
    sign = 1.0 if prev is None else (1.0 if float(prev[0][:n] @ u) >= 0 else -1.0)
    dlam = sign * dl / nu
    Dx, Dlam = dlam * dxF, dlam
    for it in range(1, max_iter + 1):
        try:
            R, dxR, dxF = bordered(x + Dx, lam + Dlam)
        except (ArithmeticError, SettingsError):
            return None
        if not np.all(np.isfinite(R)):
            return None
        A, B = dxF[:n], Dx[:n] + dxR[:n]
        qa, qb, qc = float(A @ A), 2.0 * float(A @ B), float(B @ B) - dl * dl
        disc = qb * qb - 4 * qa * qc
        if qa == 0 or disc < 0:
            return None
        roots = [(-qb + s * math.sqrt(disc)) / (2 * qa) for s in (1.0, -1.0)]
        # the root whose new increment keeps the direction of the current one (Crisfield's angle criterion)
        dl_ = max(roots, key=lambda d: float((Dx[:n] + dxR[:n] + d * A) @ Dx[:n]))
        dx = dxR + dl_ * dxF
        Dx, Dlam = Dx + dx, Dlam + dl_
        if not np.all(np.isfinite(Dx)):
            return None
        xn, ln = x + Dx, lam + Dlam
        if float(np.linalg.norm(dx)) <= atol + rtol * float(np.linalg.norm(xn)) and abs(dl_) <= atol + rtol * abs(ln):
            if rtol_residual is not None:  # ‖R‖ ≤ rtol_residual·max(‖λF‖, ‖f‖)
                R1 = residual(xn, ln, False)
                lamF = ln * F
                if float(np.linalg.norm(R1)) > rtol_residual * max(float(np.linalg.norm(lamF)),
                                                                   float(np.linalg.norm(R1 + lamF))):
                    continue
            _, _, dxF_new = bordered(xn, ln)
            return xn, ln, it, dxF_new
    return None
