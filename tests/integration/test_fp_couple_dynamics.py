"""A circular shaft twisted by a suddenly applied tip couple, in dynamics (fp_beam3d_24_ellipse, generalized-α).

The shaft (L = 1, d = 0.05, E = 2e5, ν = 0.3, ρ = 1000: c = √(G/ρ) = 8.77 m/s) is clamped at x = 0; at t = 0 the dead
couple of ``add_tip_torque`` acts on its tip section. A circle does not warp and its linear section field rotates
rigidly, so the twist obeys the wave equation θ_tt = c² θ_xx. References (none taken from the code's output):

- small twist: d'Alembert's solution, a triangle wave at the tip — θ(L, t) = θ_s c t/L rising to 2θ_s at t = 2L/c and
  back to 0 at 4L/c, θ_s = TL/(GJ), J = πd⁴/32;
- large twist: the couple is dead on the section slopes (Q(r_y) ∥ e_z, Q(r_z) ∥ e_y fixed), so on a section turned
  by θ it does the work T sin θ: the tip condition is GJ θ_x(L, t) = T cos θ(L, t). With θ = ψ(t + (x − L)/c) −
  ψ(t − (x + L)/c) (θ(0, t) = 0) it becomes the neutral delay equation ψ'(t) = a cos(ψ(t) − ψ(t − τ)) − ψ'(t − τ),
  a = cT/(GJ), τ = 2L/c, ψ = 0 for t ≤ 0, θ(L, t) = ψ(t) − ψ(t − τ), integrated here by the trapezoidal rule on a
  fine grid aligned with τ (the kinks of ψ' fall on grid points);
- the energy balance: kinetic + strain energy − the work of the dead couple F·(q − q0) stays constant.

The solution has kinks (the wave front), so the twist converges at O(1/n) in L2 over one period (not faster), and
the energy error of the trapezoidal rule (ρ∞ = 1) on this nonlinear system is O(h²).
"""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.body_beam import add_body_beam_line, add_tip_torque
from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.model import Model

L, D, E, NU, RHO = 1.0, 0.05, 2e5, 0.3, 1000.0
G = E / (2 * (1 + NU))
GJ = G * np.pi * D**4 / 32
C = np.sqrt(G / RHO)


def _shaft(n: int, h: float, theta_s: float, rho_inf: float = 1.0):
    """(t, tip twist θ(t), kinetic + strain energy − work of the couple, max work) over one period 4L/c."""
    m = Model(3)
    mesh = add_body_beam_line(m, "fp_beam3d_24_ellipse", n, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=D, h=D, E=E, nu=NU,
                              rho=RHO)
    m.clamp(mesh.first)
    add_tip_torque(m, mesh.last, theta_s * GJ / L, D, D)
    s = m.build()
    loaded = np.nonzero(s.F_ext)[0]
    ry = [s.index(mesh.last, "r_y", k) for k in (1, 2)]
    res = integrate(s, 4 * L / C, h, rho_inf=rho_inf, outputs=list(loaded) + ry, progress=False)
    work = (res.outputs[:, :len(loaded)] - s.q0[loaded]) @ s.F_ext[loaded]
    theta = np.arctan2(res.outputs[:, -1], res.outputs[:, -2])  # r_y turns from e_y towards e_z
    return res.t, theta, res.kinetic + res.strain - work, float(work.max())


def _delay_reference(theta_s: float, t_end: float, N: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    a, tau = C * theta_s / L, 2 * L / C
    dt = tau / N
    K = int(np.ceil(t_end / dt)) + 1
    psi, F = np.zeros(K + 1), np.zeros(K + 1)
    F[0] = a
    for i in range(K):
        p_d, F_d = (psi[i + 1 - N], F[i + 1 - N]) if i + 1 >= N else (0.0, 0.0)
        Fn = F[i]
        for _ in range(6):  # fixed point of the implicit trapezoidal step (contracts by dt a/2 per sweep)
            pn = psi[i] + dt / 2 * (F[i] + Fn)
            Fn = a * np.cos(pn - p_d) - F_d
        psi[i + 1], F[i + 1] = pn, Fn
    t = np.arange(K + 1) * dt
    return t, psi - np.concatenate([np.zeros(N), psi[:-N]])


def _l2(t, th, ref) -> float:
    return float(np.sqrt(np.trapezoid((th - ref) ** 2, t) / np.trapezoid(ref**2, t)))


def _triangle(t, theta_s):
    return np.where(t < 2 * L / C, t * C / L, 4 - t * C / L) * theta_s


def test_delay_reference_is_the_triangle_wave_for_small_twist():
    """The reference itself: for a small couple cos θ ≈ 1 and it is d'Alembert's triangle wave (max 2θ_s), to 1.3e-4
    of the amplitude (the step across a kink of ψ' is first order: a dt/2 = 2.5e-8 here)."""
    t, th = _delay_reference(1e-4, 4 * L / C)
    one = t <= 4 * L / C
    assert np.max(np.abs(th - _triangle(t, 1e-4))[one]) < 2e-4 * 2e-4
    assert th.max() == pytest.approx(2e-4, rel=2e-4)


def test_small_twist_follows_dalembert():
    """θ_s = 1e-3 rad: L2 error of the tip twist over one period against the triangle wave, h = 0.5 ms: ≤ 1.6 % on 16
    elements, ≤ 0.8 % on 32 (measured 1.46 %, 0.72 %: O(1/n), the wave front's kink)."""
    errs = []
    for n, tol in ((16, 0.016), (32, 0.008)):
        t, th, _, _ = _shaft(n, 5e-4, 1e-3)
        errs.append(_l2(t, th, _triangle(t, 1e-3)))
        assert errs[-1] < tol, (n, errs[-1])
    assert errs[0] / errs[1] > 1.8


def test_large_twist_follows_the_dead_couple_reference():
    """θ_s = 1.5 rad (the tip turns by up to 1.47 rad, 84°): against the delay-equation reference, h = 0.5 ms, L2 ≤ 3.5 %
    on 16 elements and ≤ 1.6 % on 32 (measured 3.07 %, 1.37 %), while the linear triangle wave is off by > 10 % (the
    dead couple's moment falls as T cos θ)."""
    t_ref, th_ref = _delay_reference(1.5, 4 * L / C)
    errs = []
    for n, tol in ((16, 0.035), (32, 0.016)):
        t, th, _, _ = _shaft(n, 5e-4, 1.5)
        ref = np.interp(t, t_ref, th_ref)
        errs.append(_l2(t, th, ref))
        assert errs[-1] < tol, (n, errs[-1])
    assert errs[0] / errs[1] > 1.8
    assert th.max() > 1.4 and _l2(t, th, _triangle(t, 1.5)) > 0.10


def test_energy_balance_under_the_couple_is_second_order():
    """θ_s = 1.5 rad, 16 elements, ρ∞ = 1: max |E(t) − E(0)| / max W = 3.4e-4, 7.5e-5, 2.0e-5 at h = 2, 1, 0.5 ms —
    asserted: ÷ 3.3 … 5 per halving, and below 3e-5 at 0.5 ms."""
    drift = []
    for h in (2e-3, 1e-3, 5e-4):
        _, _, En, wmax = _shaft(16, h, 1.5)
        drift.append(np.max(np.abs(En - En[0])) / wmax)
    for a, b in zip(drift, drift[1:]):
        assert 3.3 < a / b < 5.0, drift
    assert drift[-1] < 3e-5, drift
