"""Thickness locking of the 3443 shell and its EAS remedy (fp_shell_48 against fp_shell_48_eas).

References (none taken from the code's output):
- cylindrical bending of a cantilever strip (u_y = 0 everywhere, a plane-strain plate):
  δ = PL³/(3 D W) + PL/(κ G h W), D = E h³/(12(1 − ν²));
- the simply supported square plate under a uniform load: Navier's series for the Kirchhoff centre
  deflection, plus Mindlin's shear term 𝓜/(κ G h) with 𝓜 = (M_xx + M_yy)/(1 + ν) of the Kirchhoff solution;
- the locked result, predicted: with r linear in z, E_zz is constant through the thickness, so in cylindrical
  bending the bending strain meets the plane-strain modulus λ + 2μ = E(1 − ν)/((1 + ν)(1 − 2ν)) instead of
  E/(1 − ν²) (1.2250× for ν = 0.3);
- with ν = 0 the enhanced strain has nothing to relax: both elements have the same energy at every state.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ancfgen.runtime.body_plate import add_body_plate_grid
from ancfgen.runtime.model import Model

KAPPA = 5 / 6


def _linear_solve(system) -> np.ndarray:
    K = system.reduce(system.stiffness_matrix(system.q0)).tocsc()
    dq = np.zeros(system.n)
    dq[system.free] = spla.spsolve(K, system.F_ext[system.free])
    return dq


def _cylindrical_tip(name: str, n: int, L: float, nu: float, E: float = 1.0, h: float = 1.0, P: float = 1e-6):
    """Mean tip deflection of a strip (width 1, one element across) clamped at x = 0, u_y = 0 at every node."""
    m = Model(3)
    g = add_body_plate_grid(m, name, n, 1, L, 1.0, h=h, E=E, nu=nu, rho=1.0)
    for node in g.nodes.ravel():
        for vec in ("r", "r_x", "r_y", "r_z"):
            m.fix(int(node), vec, [1])
    for j in range(2):
        m.clamp(int(g.nodes[j, 0]))
        m.add_nodal_force(int(g.nodes[j, -1]), (0.0, 0.0, P / 2))
    s = m.build()
    dq = _linear_solve(s)
    return float(np.mean([dq[s.index(int(g.nodes[j, -1]), "r", 2)] for j in range(2)]))


def _ss_centre(name: str, n: int, a: float, nu: float, E: float = 1.0, h: float = 1.0, q: float = 1e-6) -> float:
    """Centre deflection of a hard simply supported square plate (n × n elements) under the uniform load q."""
    m = Model(3)
    g = add_body_plate_grid(m, name, n, n, a, a, h=h, E=E, nu=nu, rho=1.0)
    for j in range(n + 1):
        for i in range(n + 1):
            node = int(g.nodes[j, i])
            if i in (0, n):
                m.fix(node, "r")
                m.fix(node, "r_y", [2])
                m.fix(node, "r_z", [1])
            if j in (0, n):
                m.fix(node, "r")
                m.fix(node, "r_x", [2])
                m.fix(node, "r_z", [0])
    m.add_distributed_load(g.elements, (0.0, 0.0, q / h))  # per unit volume
    s = m.build()
    return float(_linear_solve(s)[s.index(int(g.nodes[n // 2, n // 2]), "r", 2)])


def _navier_mindlin(q: float, a: float, h: float, E: float, nu: float, terms: int = 401) -> float:
    D = E * h**3 / (12 * (1 - nu**2))
    k = np.arange(1, terms + 1, 2)
    M, N = np.meshgrid(k, k, indexing="ij")
    sign = np.sin(M * np.pi / 2) * np.sin(N * np.pi / 2)
    lam2 = (M * np.pi / a) ** 2 + (N * np.pi / a) ** 2
    qmn = 16 * q / (np.pi**2 * M * N)
    return float(np.sum(sign * qmn / (D * lam2**2)) + np.sum(sign * qmn / lam2) / (KAPPA * E / (2 * (1 + nu)) * h))


def test_navier_series_is_the_textbook_coefficient():
    """Timoshenko & Woinowsky-Krieger, Table 8: w_max = 0.00406 q a⁴/D for the square plate (thin limit; to more
    digits 0.00406235, Taylor & Govindjee, Commun. Numer. Meth. Engng 20 (2004) 757); and the Mindlin term
    𝓜/(κGh) of the centre, 0.0737 q a²/(κGh) (𝓜_max = 0.0737 q a², ibid.)."""
    h, nu = 1e-5, 0.3
    D = h**3 / (12 * (1 - nu**2))
    assert abs(_navier_mindlin(1.0, 1.0, h, 1.0, nu) * D - 0.00406235) < 1e-8
    shear = _navier_mindlin(1.0, 1.0, 0.1, 1.0, nu) - _navier_mindlin(1.0, 1.0, 0.1, 1.0, nu, terms=1) * 0
    kirchhoff = 0.00406235 / (0.1**3 / (12 * (1 - nu**2)))
    assert abs((shear - kirchhoff) * KAPPA * 0.1 / (2 * (1 + nu)) - 0.0737) < 2e-4


def test_cylindrical_bending_locks_without_eas_and_converges_with_it():
    """L/h = 20, ν = 0.3. fp_shell_48: the deflection of the locked plane-strain beam (modulus λ + 2μ), 18 % too
    stiff, on 4 and 8 elements alike. fp_shell_48_eas: within 0.5 % on 8 elements (measured −0.43 %), second
    order (−1.60 % on 4)."""
    L, nu, E, h, P = 20.0, 0.3, 1.0, 1.0, 1e-6
    G = E / (2 * (1 + nu))
    ref = P * L**3 / (3 * E * h**3 / (12 * (1 - nu**2))) + P * L / (KAPPA * G * h)
    lam_2mu = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    locked = P * L**3 / (3 * lam_2mu * h**3 / 12) + P * L / (KAPPA * G * h)
    for n in (4, 8):
        plain = _cylindrical_tip("fp_shell_48", n, L, nu) / ref - 1
        assert plain < -0.18, (n, plain)
        assert abs(_cylindrical_tip("fp_shell_48", n, L, nu) / locked - 1) < 0.02, n
    e4 = _cylindrical_tip("fp_shell_48_eas", 4, L, nu) / ref - 1
    e8 = _cylindrical_tip("fp_shell_48_eas", 8, L, nu) / ref - 1
    assert -5e-3 < e8 < 0 and e4 < e8, (e4, e8)
    assert 3.3 < e4 / e8 < 4.5, (e4, e8)


def test_simply_supported_plate_with_eas_converges_to_kirchhoff_mindlin():
    """Square plate a/h = 20, ν = 0.3: fp_shell_48 stays ≥ 18 % too stiff (−19.1 % on 8 × 8, −18.5 % on 16 × 16);
    fp_shell_48_eas is within 1.5 % on 8 × 8 (measured −1.18 %) and within 0.5 % on 16 × 16 (−0.40 %)."""
    a, nu = 20.0, 0.3
    ref = _navier_mindlin(1e-6, a, 1.0, 1.0, nu)
    assert _ss_centre("fp_shell_48", 8, a, nu) / ref - 1 < -0.18
    e8 = _ss_centre("fp_shell_48_eas", 8, a, nu) / ref - 1
    e16 = _ss_centre("fp_shell_48_eas", 16, a, nu) / ref - 1
    assert -0.015 < e8 < e16 < 0 and e16 > -0.005, (e8, e16)


def test_eas_changes_nothing_without_poisson():
    """ν = 0: the condensed thickness strain has no Poisson coupling to relax, so fp_shell_48_eas and fp_shell_48
    have the same energy, force and Jacobian at a large, random deformation (the plain element integrates the
    same 2-point thickness rule); with ν = 0.3 they differ."""
    rng = np.random.default_rng(3)
    systems = {}
    for name in ("fp_shell_48", "fp_shell_48_eas"):
        for nu in (0.0, 0.3):
            m = Model(3)
            add_body_plate_grid(m, name, 2, 2, 1.0, 0.8, h=0.4, E=1.0, nu=nu, rho=1.0)
            systems[name, nu] = m.build()
    s0 = systems["fp_shell_48", 0.0]
    q = s0.q0 + 0.2 * rng.standard_normal(s0.n)
    a, b = systems["fp_shell_48", 0.0], systems["fp_shell_48_eas", 0.0]
    f_a, f_b = a.internal_force(q), b.internal_force(q)
    assert abs(a.strain_energy(q) - b.strain_energy(q)) <= 1e-12 * abs(a.strain_energy(q))
    assert np.max(np.abs(f_a - f_b)) <= 1e-12 * np.max(np.abs(f_a))
    K_a, K_b = a.stiffness_matrix(q).toarray(), b.stiffness_matrix(q).toarray()
    assert np.max(np.abs(K_a - K_b)) <= 1e-12 * np.max(np.abs(K_a))
    c, d = systems["fp_shell_48", 0.3], systems["fp_shell_48_eas", 0.3]
    bend = [c.index(nd, "r_z", k) for nd in range(9) for k in (0, 1)]  # the director's rotations: the bending block
    K_c = c.stiffness_matrix(c.q0).toarray()[np.ix_(bend, bend)]
    K_d = d.stiffness_matrix(d.q0).toarray()[np.ix_(bend, bend)]
    assert np.max(np.abs(K_c - K_d)) > 0.03 * np.max(np.abs(K_c))


def test_thickness_eas_refuses_what_it_is_not_for():
    """Bad input: an unknown thickness option, beam options with the EAS, and the EAS on a beam body."""
    import pytest

    from ancfgen.generator.continuum import svk_energy
    from ancfgen.generator.library.fp_beam import _beam24
    from ancfgen.generator.prototype import PrototypeError
    from ancfgen.generator.transform import ElementSpec
    with pytest.raises(ValueError, match="thickness must be 'full' or 'eas'"):
        svk_energy(3, thickness="ans")
    with pytest.raises(ValueError, match="takes no beam option"):
        svk_energy(3, thickness="eas", poisson="split")
    with pytest.raises(PrototypeError, match="plate body"):
        ElementSpec("bad_eas_beam", _beam24(), svk_energy(3, thickness="eas")).validate()
