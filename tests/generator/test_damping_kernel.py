"""The generated Kelvin–Voigt damping kernels against their definition.

References, independent of the kernels' symbolic derivation:
- the dissipation potential Ψ = Σ_t α_t Σ_qp wJ ½ ėᵀ D_t ė formed here from the element's own measures kernel:
  the strain rates ė by central differences in time of e(q + τ v), the quadrature weights of the manifest's
  Gauss–Legendre rule on [0, L], D = EA, EI (the gradient-deficient beams);
- D = ∂Ψ/∂v, ∂D/∂q and ∂D/∂v by central differences of the kernels' own Ψ and D (every damped built-in);
- vᵀD = 2Ψ (Ψ is quadratic in v) and ∂D/∂v = ∂D/∂vᵀ.
"""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.errors import ElementNotFoundError
from ancfgen.runtime.kernels.element import available, load_element

DAMPED = ["fp_beam2d_12", "fp_beam2d_12_ecm", "fp_beam3d_18", "fp_beam3d_18_ecm", "fp_beam3d_24", "fp_beam3d_24_curved",
          "fp_beam3d_24_ecm", "fp_beam3d_24_ellipse", "fp_beam3d_24_nh", "fp_beam3d_27", "fp_beam3d_27_ecm",
          "fp_shell_48", "na_beam", "planar_beam", "planar_beam_gi", "spatial_cable", "spatial_cable_gi"]
# without the kernels so far: the Kirchhoff plates and the shells with EAS / ANS (item 1's remaining families)
UNDAMPED = ["acm_plate", "acm_plate_linear", "bfs_plate", "bfs_plate_linear", "clough_felippa_quad", "fp_shell_48_eas",
            "fp_shell_48_ans_eas", "morley_triangle", "specht_triangle"]


def _params(el) -> np.ndarray:
    """Geometry and material values of a plausible element (lengths ~1, stiffnesses ~1, ν = 0.3)."""
    val = {"L": 1.3, "b": 0.2, "h": 0.15, "a": 0.9, "E": 2.0, "nu": 0.3, "EA": 3.0, "EI": 0.7, "kGA": 1.1}
    return np.array([val.get(p, 0.8 + 0.1 * k) for k, p in enumerate(el.params)])


def _state(el, seed=3):
    """A reference (the element's node layout, slopes unit vectors) and a large random state off it."""
    rng = np.random.default_rng(seed)
    par = _params(el)
    q0 = np.zeros(el.ndof)
    size = [par[el.params.index(g)] for g in el.manifest["geometry"]]
    for (node, vec, comp), i in el.local_index.items():
        if vec == "r":  # the node's reference coordinates in [0, 1] times the element's sides
            ref = el.node_reference[node]
            q0[i] = ref[comp] * size[comp] if comp < len(ref) and comp < len(size) else 0.0
        elif vec in ("r_x", "r_y", "r_z"):
            q0[i] = float("xyz".index(vec[-1]) == comp)
        elif vec == "d":  # the director of the shear beam: the section normal e_y... of a beam along x
            q0[i] = float(comp == 0)
    if el.name == "fp_beam3d_24_curved":  # a curved reference: its D̂(e0) enters the damping too
        q0 = q0 + 0.05 * rng.normal(size=el.ndof)
    e0 = el.measures(q0, par)
    q = q0 + 0.15 * rng.normal(size=el.ndof)
    v = rng.normal(size=el.ndof)
    alpha = 0.2 + 0.5 * rng.random(len(el.damping_terms))
    return par, e0, q, v, alpha


def test_the_damped_families_are_the_beams_and_bodies():
    names = {p.name for p in available()}
    assert set(DAMPED) | set(UNDAMPED) == names - {"constraints"}
    for name in UNDAMPED:
        el = load_element(name)
        assert el.damping_terms == []
        with pytest.raises(ElementNotFoundError, match="no Kelvin–Voigt damping kernels"):
            el.damping(np.zeros(el.ndof), np.zeros(el.ndof), np.zeros(el.n_measures), _params(el), [])


@pytest.mark.parametrize("name", DAMPED)
def test_damping_force_and_jacobians_against_finite_differences(name):
    el = load_element(name)
    par, e0, q, v, alpha = _state(el)
    D, P = el.damping(q, v, e0, par, alpha)
    D2, Dq, Dv = el.damping_jacobian(q, v, e0, par, alpha)
    D, P, D2, Dq, Dv = D[0], P[0], D2[0], Dq[0], Dv[0]
    assert P > 0
    np.testing.assert_allclose(D2, D, rtol=1e-12, atol=1e-12 * np.abs(D).max())
    assert v @ D == pytest.approx(2 * P, rel=1e-11)  # Ψ quadratic in v
    h = 1e-6
    E = np.eye(el.ndof)
    dPsi = np.array([(el.damping(q, v + h * E[i], e0, par, alpha)[1] - el.damping(q, v - h * E[i], e0, par, alpha)[1])[0]
                     for i in range(el.ndof)]) / (2 * h)
    Jq = np.array([(el.damping(q + h * E[i], v, e0, par, alpha)[0] - el.damping(q - h * E[i], v, e0, par, alpha)[0])[0]
                   for i in range(el.ndof)]).T / (2 * h)
    Jv = np.array([(el.damping(q, v + h * E[i], e0, par, alpha)[0] - el.damping(q, v - h * E[i], e0, par, alpha)[0])[0]
                   for i in range(el.ndof)]).T / (2 * h)
    scale = np.abs(D).max()
    assert np.abs(dPsi - D).max() <= 1e-6 * scale
    assert np.abs(Jq - Dq).max() <= 1e-6 * np.abs(Dq).max()
    assert np.abs(Jv - Dv).max() <= 1e-6 * np.abs(Dv).max()
    np.testing.assert_allclose(Dv, Dv.T, atol=1e-12 * np.abs(Dv).max())
    assert np.linalg.eigvalsh(Dv).min() >= -1e-10 * np.abs(Dv).max()  # Ψ ≥ 0 for every v


@pytest.mark.parametrize("name", ["planar_beam", "planar_beam_gi", "spatial_cable", "spatial_cable_gi"])
def test_dissipation_potential_of_the_beams_from_their_strain_rates(name):
    """Ψ = ∫ ½ (α_a EA ε̇² + α_b EI κ̇²) dx with the rates of the element's measures at its Gauss points (a
    spatial cable moving in a plane: the rate of its curvature vector is that of the signed curvature)."""
    el = load_element(name)
    par, e0, q, v, alpha = _state(el, seed=5)
    if el.m == 3:  # planar motion of the spatial cable: the z components vanish
        for (node, vec, comp), i in el.local_index.items():
            if comp == 2:
                q[i] = v[i] = 0.0
    L, EA, EI = (par[el.params.index(k)] for k in ("L", "EA", "EI"))
    tau = 1e-6
    rate = (el.measures(q + tau * v, par) - el.measures(q - tau * v, par))[0] / (2 * tau)
    psi = 0.0
    for t, a, D in zip(el.terms, alpha, (EA, EI)):
        x, w = np.polynomial.legendre.leggauss(t.nqp)
        r = rate[t.offset:t.offset + t.nqp]  # a magnitude term's measures kernel reports κ = √κ²
        psi += a * D * np.sum(L / 2 * w * r ** 2) / 2
    assert el.damping(q, v, e0, par, alpha)[1][0] == pytest.approx(psi, rel=1e-7)
