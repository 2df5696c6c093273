"""The time-integration scheme (runtime/solvers/schemes.py, the step of runtime/engines/python.py and
native/) checked by its properties, not by restating its formulas: on an axially vibrating
cantilever tip (one or two free coordinates, amplitude 1e-7 L: linear to ~1e-7) the amplification
matrix of one step, measured from runs of the integrator, has spectral radius ρ∞ as ωh → ∞; the
period error falls as h²; Newmark (and generalized-α with ρ∞ = 1) conserves the energy of a
linear system, ρ∞ < 1 does not."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import builders
from ancfgen.runtime.dynamic import generalized_alpha, integrate

AMP = 1e-7  # the tip's axial displacement: linear to ~1e-7, above round-off of r ≈ 1 (1e-16/1e-7)


def axial_tip(free: int = 1):
    """A one-element cantilever whose tip may only stretch it: r_x (and, for ``free=2``, the
    x-slope's x component) free. Returns the built system, the tip's r_x index and the highest ω."""
    m, b = builders.cantilever(1)
    m.fix(b.last, "r", [1])
    m.fix(b.last, "r_x", [1] if free == 2 else None)
    s = m.build()
    assert s.free.size == free
    K, M = (s.reduce(X).toarray() for X in (s.stiffness_matrix(s.q0), s.M))
    return s, s.index(b.last, "r", 0), float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))


def amplification(s, i, w, wh, **kw):
    """The 3 × 3 matrix mapping (u, h v, h² a) over one step, from runs of one and two steps (the
    integrator is linear here): images of the consistent starts (u, 0, −(ωh)² u), (0, h v, 0) and of
    the state one step after the first."""
    h = wh / w

    def run(k, u0, hv0):
        q0, v0 = s.q0.copy(), np.zeros(s.n)
        q0[i] += u0
        v0[i] = hv0 / h
        with warnings.catch_warnings():  # a dissipative run at huge ωh breaks the energy balance on purpose
            warnings.simplefilter("ignore")
            st = integrate(s, k * h, h, q0=q0, v0=v0, newton="full", engine="python", **kw).final
        return np.array([st.q[i] - s.q0[i], h * st.v[i], h * h * st.a[i]])

    xa, xb = np.array([AMP, 0.0, -wh * wh * AMP]), np.array([0.0, AMP, 0.0])
    Axa = run(1, AMP, 0.0)
    C = np.array([xa, xb, Axa]).T
    D = np.array([Axa, run(1, 0.0, AMP), run(2, AMP, 0.0)]).T
    return D @ np.linalg.inv(C)


def test_rho_inf_outside_zero_one_is_refused():
    with pytest.raises(ValueError):
        generalized_alpha(1.5)
    with pytest.raises(ValueError):
        generalized_alpha(-0.1)


@pytest.mark.parametrize("rho_inf", [0.0, 0.5, 0.8])
def test_spectral_radius_at_infinite_frequency_is_rho_inf(rho_inf):
    """Replaces test_runtime's re-derivation of (α_m, α_f, γ, β) from the same formulas."""
    s, i, w = axial_tip()
    radius = {wh: np.max(np.abs(np.linalg.eigvals(amplification(s, i, w, wh, rho_inf=rho_inf)))) for wh in (1e2, 1e4)}
    assert radius[1e2] > radius[1e4] + 0.005  # still approaching the limit at ωh = 100 ...
    assert radius[1e4] == pytest.approx(rho_inf, abs=5e-3)  # ... and there at ωh = 10⁴ (exact: ρ∞ + 0.0017)


@pytest.mark.parametrize("kw", [dict(rho_inf=0.9), dict(rho_inf=0.5), dict(scheme="newmark")])
def test_period_error_falls_as_h_squared(kw):
    """The discrete frequency is the phase of the principal (oscillating) eigenvalue pair."""
    s, i, w = axial_tip()
    errors = []
    for steps in (20, 40, 80):  # steps per period
        wh = 2 * np.pi / steps
        lam = np.linalg.eigvals(amplification(s, i, w, wh, **kw))
        principal = lam[np.argmax(np.abs(lam.imag))]
        errors.append(wh / abs(np.angle(principal)) - 1)  # T_h / T − 1
    assert 1e-4 < errors[0] < 0.05  # an error that is measurable, and lengthens the period
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 2.0, atol=0.05)


@pytest.mark.parametrize("kw, conserved", [(dict(scheme="newmark"), True), (dict(rho_inf=1.0), True),
                                           (dict(rho_inf=0.8), False)])
def test_newmark_conserves_the_energy_of_a_linear_system(engine, kw, conserved):
    """200 steps at ωh = 0.5 (of the higher mode): Newmark and ρ∞ = 1 keep T + U to the model's
    nonlinearity (~1e-7), ρ∞ = 0.8 dissipates (the check would see a loss)."""
    s, i, w = axial_tip(free=2)
    q0 = s.q0.copy()
    q0[i] += AMP
    h = 0.5 / w
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = integrate(s, 200 * h, h, q0=q0, newton="full", engine=engine, **kw)
    E = r.kinetic + r.strain
    loss = np.max(np.abs(E - E[0])) / E[0]
    assert (loss < 1e-6) if conserved else (loss > 1e-4)
