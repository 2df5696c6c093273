"""Checks of the independent reference solutions in ``ancfgen.examples.references``.

The references are compared with published numbers and with each other
(analytic vs FEM, BVP vs quadrature, continuum ODE vs direct energy
minimisation), so a wrong reference cannot silently pass wrong elements.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from ancfgen.examples import references as ref


# ---------------------------------------------------------------------------
# Linear beams
# ---------------------------------------------------------------------------
def test_cantilever_beta_L_published_values():
    published = [1.875104, 4.694091, 7.854757, 10.995541]  # Blevins, Table 8-1
    for k, v in enumerate(published, start=1):
        x = ref.cantilever_beta_L(k)
        assert abs(x - v) < 1e-6
        assert abs(1.0 + math.cos(x) * math.cosh(x)) < 1e-9 * math.cosh(x)
    # asymptotics (2k − 1)π/2
    for k in (6, 10, 20):
        assert abs(ref.cantilever_beta_L(k) - (2 * k - 1) * math.pi / 2) < 1e-6
    with pytest.raises(ValueError):
        ref.cantilever_beta_L(0)


def test_cantilever_frequencies_formula():
    L, EI, rhoA = 2.0, 3.0e3, 1.5
    f = ref.cantilever_frequencies_hz(4, L, EI, rhoA)
    assert f.shape == (4,)
    assert np.all(np.diff(f) > 0)
    assert f[0] == pytest.approx(1.875104**2 / L**2 * math.sqrt(EI / rhoA) / (2 * math.pi), rel=1e-6)


def test_static_formulas():
    assert ref.eb_cantilever_uniform_tip(2.0, 3.0, 5.0) == pytest.approx(2.0 * 81.0 / 40.0)
    assert ref.eb_cantilever_tip_load(2.0, 3.0, 5.0) == pytest.approx(2.0 * 27.0 / 15.0)
    assert ref.timoshenko_cantilever_tip(2.0, 3.0, 5.0, 7.0) == pytest.approx(2.0 * 27.0 / 15.0 + 6.0 / 7.0)
    assert ref.timoshenko_cantilever_tip(2.0, 3.0, 5.0, 1e30) == pytest.approx(ref.eb_cantilever_tip_load(2.0, 3.0, 5.0))


def test_hermite_fem_matrices():
    L, EI, rhoA = 1.3, 2.0, 0.7
    K, M = ref.hermite_beam_fem(5, L, EI, rhoA)
    assert K.shape == M.shape == (10, 10)
    np.testing.assert_allclose(K, K.T, atol=0)
    np.testing.assert_allclose(M, M.T, atol=0)
    assert np.all(np.linalg.eigvalsh(K) > 0) and np.all(np.linalg.eigvalsh(M) > 0)
    # one element, free node only: M_ww = ∫ρA s3² dx = 13/35 ρAL, K_ww = 12 EI/L³
    K1, M1 = ref.hermite_beam_fem(1, L, EI, rhoA)
    assert M1[0, 0] == pytest.approx(13.0 / 35.0 * rhoA * L)
    assert K1[0, 0] == pytest.approx(12.0 * EI / L**3)


def test_hermite_fem_static_is_nodally_exact():
    L, EI, rhoA, P, q = 1.7, 4.0, 1.0, 0.3, 0.9
    n = 6
    K, _ = ref.hermite_beam_fem(n, L, EI, rhoA)
    f = np.zeros(2 * n)
    f[-2] = P
    assert np.linalg.solve(K, f)[-2] == pytest.approx(ref.eb_cantilever_tip_load(P, L, EI), rel=1e-12)
    # consistent load vector of a uniform load: q l [1/2, l/12, 1/2, −l/12] per element
    l = L / n
    fq = np.zeros(2 * (n + 1))
    for e in range(n):
        fq[2 * e : 2 * e + 4] += q * l * np.array([0.5, l / 12, 0.5, -l / 12])
    assert np.linalg.solve(K, fq[2:])[-2] == pytest.approx(ref.eb_cantilever_uniform_tip(q, L, EI), rel=1e-12)


def test_hermite_fem_frequencies_converge_to_analytic():
    L, EI, rhoA = 1.0, 175.0, 0.785  # steel strip 10×10 mm, SI
    exact = ref.cantilever_frequencies_hz(4, L, EI, rhoA)
    errs = []
    ns = (8, 16, 32, 64, 128)
    for n in ns:
        fem = ref.hermite_fem_frequencies_hz(n, L, EI, rhoA, 4)
        assert np.all(fem > exact)  # consistent mass: upper bound (also checks the round-off floor)
        errs.append((fem - exact) / exact)
    errs = np.array(errs)
    assert np.all(errs[-1] < 1e-7)
    # clean O(h^4) convergence (≈ 16 per halving) down to 1e-11, i.e. no round-off floor
    rate = errs[:-1] / errs[1:]
    assert np.all(rate > 14.5) and np.all(rate < 16.5)
    # plain eigh(K, M) agrees where it is not round-off limited
    from scipy.linalg import eigh

    K, M = ref.hermite_beam_fem(8, L, EI, rhoA)
    plain = np.sqrt(eigh(K, M, eigvals_only=True)[:4]) / (2 * math.pi)
    np.testing.assert_allclose(plain, ref.hermite_fem_frequencies_hz(8, L, EI, rhoA, 4), rtol=1e-8)
    with pytest.raises(ValueError):
        ref.hermite_fem_frequencies_hz(1, L, EI, rhoA, 3)


# ---------------------------------------------------------------------------
# Elastica
# ---------------------------------------------------------------------------
# Mattiasson (1981), Table (also Bisshopp & Drucker 1945): k = PL²/EI → (−u/L, v/L, tip angle)
MATTIASSON = {1.0: (0.05643, 0.30172, 0.46135), 10.0: (0.55500, 0.81061, 1.43029)}


@pytest.mark.parametrize("k", sorted(MATTIASSON))
def test_elastica_published_values(k):
    u, v, _ = MATTIASSON[k]
    x, y = ref.elastica_tip_load(k)
    assert abs(y - v) < 1e-4
    assert abs(x - (1.0 - u)) < 1e-4


@pytest.mark.parametrize("k", [0.1, 1.0, 3.0, 10.0, 20.0])
def test_elastica_bvp_matches_quadrature(k):
    xb, yb = ref.elastica_tip_load(k)
    xq, yq, t1 = ref.elastica_tip_load_quadrature(k)
    assert abs(xb - xq) < 1e-9 and abs(yb - yq) < 1e-9
    if k in MATTIASSON:
        assert abs(t1 - MATTIASSON[k][2]) < 1e-4
    sol = ref.elastica_solution(k)
    assert abs(sol.theta[-1] - t1) < 1e-8
    assert abs(sol.moment[-1]) < 1e-10 and abs(sol.theta[0]) < 1e-12
    # equilibrium of the free part: M(s) = k (x_tip − x(s))
    np.testing.assert_allclose(sol.moment, k * (sol.x[-1] - sol.x), atol=1e-7)


def test_elastica_small_k_limit():
    k = 1e-3
    x, y = ref.elastica_tip_load(k)
    assert y == pytest.approx(k / 3.0, rel=1e-5)  # PL³/(3EI), divided by L
    assert 1.0 - x == pytest.approx(k * k / 15.0, rel=1e-4)  # ½∫w'² ds with w' = k(s − s²/2)
    assert ref.elastica_tip_load(0.0) == (1.0, 0.0)


def test_extensible_limits():
    k = 5.0
    inext = np.array(ref.elastica_tip_load(k))
    for model in ("green", "simple", "reissner"):
        assert np.allclose(ref.elastica_tip_load_extensible(k, math.inf, model=model), inext, atol=1e-12)
        d3 = np.abs(np.array(ref.elastica_tip_load_extensible(k, 1e3, model=model)) - inext).max()
        d5 = np.abs(np.array(ref.elastica_tip_load_extensible(k, 1e5, model=model)) - inext).max()
        assert d5 < 1e-3 and d5 < d3 / 50.0  # O(1/S)
    with pytest.raises(ValueError):
        ref.elastica_tip_load_extensible(k, 1e3, model="nonsense")
    # small load: extensibility does not change the linear bending deflection
    assert ref.elastica_tip_load_extensible(1e-3, 100.0)[1] == pytest.approx(1e-3 / 3.0, rel=1e-4)


def _discrete_tip(k: float, S: float, N: int, law: str = "green") -> tuple[float, float]:
    """Direct minimisation of a discretised beam energy (independent of the ODE).

    Unknowns: nodal angles θ_1..θ_N (θ_0 = 0) and per-segment stretch λ_j; midpoint rule
    (dimensionless, Π L/EI):
    "green":    Π = Σ h [ S/8 (λ² − 1)² + ½ (Δθ/h)²/λ² − k λ sin θ_mid ]   (ANCF, Green strain)
    "reissner": Π = Σ h [ S/2 (λ − 1)²  + ½ (Δθ/h)²     − k λ sin θ_mid ]   (Exudyn's cable law)
    """
    green = law == "green"
    h = 1.0 / N

    def f(z):
        th = np.concatenate([[0.0], z[:N]])
        lam = z[N:]
        d = (th[1:] - th[:-1]) / h
        tm = 0.5 * (th[1:] + th[:-1])
        if green:
            E = h * np.sum(S / 8 * (lam**2 - 1) ** 2 + 0.5 * d**2 / lam**2 - k * lam * np.sin(tm))
            gd = d / lam**2
            glam = h * (S / 2 * (lam**2 - 1) * lam - d**2 / lam**3 - k * np.sin(tm))
        else:
            E = h * np.sum(S / 2 * (lam - 1) ** 2 + 0.5 * d**2 - k * lam * np.sin(tm))
            gd = d
            glam = h * (S * (lam - 1) - k * np.sin(tm))
        gtm = -h * k * lam * np.cos(tm)
        gth = np.zeros(N + 1)
        gth[1:] += gd + 0.5 * gtm
        gth[:-1] += -gd + 0.5 * gtm
        return E, np.concatenate([gth[1:], glam])

    z0 = np.concatenate([np.zeros(N), np.ones(N)])
    res = minimize(f, z0, jac=True, method="L-BFGS-B",
                   options=dict(maxiter=100000, ftol=1e-15, gtol=1e-12, maxcor=10))
    th = np.concatenate([[0.0], res.x[:N]])
    lam = res.x[N:]
    tm = 0.5 * (th[1:] + th[:-1])
    return h * float(np.sum(lam * np.cos(tm))), h * float(np.sum(lam * np.sin(tm)))


@pytest.mark.parametrize("law", ["green", "reissner"])
def test_extensible_matches_energy_minimisation(law):
    # S = 100 makes the extensibility (and the difference between the laws) large: k/S = 0.1
    k, S = 10.0, 100.0
    a = np.array(_discrete_tip(k, S, 50, law))
    b = np.array(_discrete_tip(k, S, 100, law))
    rich = (4.0 * b - a) / 3.0  # midpoint rule: O(h²)
    sol = np.array(ref.elastica_tip_load_extensible(k, S, model=law))
    assert np.abs(rich - sol).max() < 2e-5
    others = {"green", "simple", "reissner"} - {law}
    for other in others:  # the laws really differ at this slenderness
        assert np.abs(np.array(ref.elastica_tip_load_extensible(k, S, model=other)) - sol).max() > 1e-2


# ---------------------------------------------------------------------------
# Plates
# ---------------------------------------------------------------------------
def test_ss_plate_lambda():
    assert ref.ss_plate_lambda(1, 1) == pytest.approx(19.7392, abs=1e-4)  # Leissa: 2π²
    assert ref.ss_plate_lambda(1, 2) == pytest.approx(49.3480, abs=1e-4)
    assert ref.ss_plate_lambda(2, 2) == pytest.approx(78.9568, abs=1e-4)


def test_navier_uniform():
    a, D, q = 2.0, 3.0, 5.0
    c = ref.ss_plate_center_deflection_uniform(q, a, D, 0.3) * D / (q * a**4)
    assert abs(c - 0.00406) < 5e-6  # Timoshenko & Woinowsky-Krieger, Table 8
    assert abs(c - 0.0040624) < 1e-7
    c_few = ref.ss_plate_center_deflection_uniform(1.0, 1.0, 1.0, 0.3, terms=5)
    assert abs(c_few - c) < 1e-6  # fast convergence


def test_navier_point():
    a, D, P = 2.0, 3.0, 5.0
    c = ref.ss_plate_center_deflection_point(P, a, D) * D / (P * a**2)
    assert abs(c - 0.01160) < 5e-6  # Timoshenko & Woinowsky-Krieger, Table 23
    c_more = ref.ss_plate_center_deflection_point(1.0, 1.0, 1.0, terms=1600)
    assert 0 < c_more - c < 1e-7  # monotone, tail ~ 1/terms²


def test_uniform_load_elastica_small_load_and_published_limit():
    """Small k: y → k/8 (qL⁴/(8EI)); the reference is an independent BVP, so check its limit
    and that a finer mesh and tolerance do not move it."""
    x, y = ref.elastica_uniform_load(1e-3)
    assert y == pytest.approx(1e-3 / 8, rel=1e-3) and x == pytest.approx(1.0, abs=1e-6)
    a = ref.elastica_uniform_load(5.0)
    b = ref.elastica_uniform_load(5.0, n_eval=801, tol=1e-9)
    assert np.allclose(a, b, atol=1e-9)
