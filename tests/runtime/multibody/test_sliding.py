"""The sliding joint (``slide_along``): a point sliding along an ANCF cable with its arc coordinate
s as a massless unknown. Against independent references: finite differences of Φ and Φ_qᵀλ over
every coordinate (the s column and the s–q, s–s tangent entries included), the exact motion down
a frictionless incline, the bead on a light rigid rod (its two-coordinate equations of motion),
energy conservation, and Exudyn's ObjectJointSliding2D on its own example model."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.meshes.beams import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate

G = 9.81


def _bead(L=1.0, s0=0.3, EA=1e7, EI=1e4, rhoA=0.05, mass=1.0):
    """A light stiff cable hinged at the origin, lying along +x, and a bead (a rigid body, jointed at
    its centre of mass) sliding along it under gravity."""
    m = Model(2)
    beam = add_beam_line(m, "planar_beam_gi", 1, (0.0, 0.0), (L, 0.0), EA=EA, EI=EI, rhoA=rhoA)
    m.add_gravity((0, -G))
    joints.revolute(m, None, beam.nodes[0], (0.0, 0.0), name="pivot")
    b = bodies.add_rigid_body(m, mass, 1e-3, r=(s0, 0.0))
    jt = joints.slide_along(m, beam, 0, b, (s0, 0.0), name="bead")
    return m, beam, b, jt


def test_phi_jacobian_and_tangent_of_the_sliding_joint_equal_finite_differences_over_every_coordinate():
    m, beam, b, jt = _bead()
    s = m.build()
    mb = s.multibody
    rng = np.random.default_rng(7)
    q = s.q0 + rng.uniform(-0.05, 0.05, s.n)
    q[s.fixed_idx] = s.fixed_val
    lam = rng.uniform(-1, 1, mb.n_eq)
    g_s = s.slot_of[(jt.slide.node, "r", 0)]
    _, J = mb.jacobian(q)
    J = J.toarray()
    H = mb.hessian(q, lam).toarray()
    eps = 1e-6
    for j in s.free:
        d = np.zeros(s.n)
        d[j] = eps
        fd = (mb.phi(q + d) - mb.phi(q - d)) / (2 * eps)
        assert np.allclose(J[:, j], fd, rtol=1e-8, atol=1e-9), j
        gp = mb.jacobian(q + d)[1].T @ lam
        gm = mb.jacobian(q - d)[1].T @ lam
        assert np.allclose(H[:, j], (gp - gm) / (2 * eps), rtol=1e-7, atol=1e-8), j
    rows = [i for i, lab in enumerate(mb.labels) if lab.startswith("bead:")]
    assert np.abs(J[rows, g_s]).min() > 1e-3  # ∂Φ/∂s = −r'(s): the s column
    assert abs(H[g_s, g_s]) > 1e-6  # −λ·r''(s) (the perturbed cable is curved)
    node1 = [s.slot_of[(beam.nodes[1], v, c)] for v in ("r", "r_x") for c in (0, 1)]
    assert np.abs(H[g_s, node1]).min() > 1e-6  # the s–q entries −λ·N_k'(s)
    assert np.allclose(H, H.T, atol=1e-12)


@pytest.mark.parametrize("element, m_dim, n_el", [("planar_beam_gi", 2, 1), ("spatial_cable", 3, 1),
                                                  ("planar_beam_gi", 2, 4)])
def test_a_point_slides_down_a_fixed_incline_as_half_g_sin_alpha_t_squared(element, m_dim, n_el):
    alpha, L, s0, mass = math.radians(30), 4.0, 0.5, 2.0
    u = np.array([math.cos(alpha), -math.sin(alpha), 0.0][:m_dim])  # down the slope
    if m_dim == 3:  # turned out of the plane about the vertical: any direction with the same slope
        u = np.array([math.cos(alpha) * 0.6, -math.sin(alpha), math.cos(alpha) * 0.8])
    m = Model(m_dim)
    beam = add_beam_line(m, element, n_el, (0.0,) * m_dim, tuple(L * u), EA=1e7, EI=1e3, rhoA=1.0)
    for n in beam.nodes:
        m.clamp(n)
    gvec = np.zeros(m_dim)
    gvec[1] = -G
    m.add_gravity(tuple(gvec))
    p0 = tuple(s0 * u)
    b = bodies.add_rigid_body(m, mass, 0.01 if m_dim == 2 else [0.01, 0.01, 0.01], r=p0)
    jt = joints.slide_along(m, beam, None, b, p0, name="slider")  # along all n_el elements
    assert sum(jt.slide.L) == pytest.approx(L)
    res = integrate(m.build(), 1.0 if n_el == 1 else 1.15, 1e-2, rho_inf=0.9, newton="full")
    s = res.multibody.slide_coordinate(jt)
    exact = s0 + 0.5 * G * math.sin(alpha) * res.t ** 2
    assert exact[-1] > 3.0 or n_el == 1  # the chain: it crossed three nodes
    assert np.abs(s - exact).max() < 1e-10 * L
    assert np.abs(res.multibody.body_position(b) - exact[:, None] * u).max() < 1e-10 * L
    lam = res.multibody.reaction(jt)
    assert np.allclose(np.linalg.norm(lam, axis=1), mass * G * math.cos(alpha), rtol=1e-7)  # the normal force (λ to the Newton tolerance)
    assert np.abs(lam @ u).max() < 1e-7  # frictionless: no force along the cable
    assert res.multibody.violation < 1e-12


def _bead_reference(t, L=1.0, s0=0.3, rhoA=0.05, mass=1.0):
    """The bead on a rigid rod of the same mass: θ the rod's angle, s the bead's distance from the pivot,
    m s̈ = m s θ̇² − m g sin θ, (I_rod + m s²) θ̈ + 2 m s ṡ θ̇ = −(m s + ρA L²/2) g cos θ."""
    from scipy.integrate import solve_ivp
    I_rod = rhoA * L ** 3 / 3

    def rhs(_, y):
        s, th, sd, thd = y
        return [sd, thd, s * thd ** 2 - G * math.sin(th),
                -(2 * mass * s * sd * thd + (mass * s + rhoA * L ** 2 / 2) * G * math.cos(th)) / (I_rod + mass * s ** 2)]

    sol = solve_ivp(rhs, (0, t[-1]), [s0, 0, 0, 0], rtol=1e-12, atol=1e-12, dense_output=True)
    return sol.sol(t)


def test_a_bead_on_a_stiff_light_pendulum_cable_follows_the_rigid_rod_and_conserves_energy_to_h_squared():
    drifts = []
    for h in (2e-3, 1e-3):
        m, beam, b, jt = _bead()
        s = m.build()
        res = integrate(s, 0.4, h, rho_inf=1.0, newton="full")
        ref = _bead_reference(res.t)
        sv = res.multibody.slide_coordinate(jt)
        assert sv[-1] > 0.75  # it slid out along the falling cable
        # the cable's sag under the bead (~3e-4 m) bounds the angle's agreement with the rigid rod
        assert np.abs(sv - ref[0]).max() < 5e-6
        x, y = (res.multibody.q[:, s.slot_of[(beam.nodes[1], "r", c)]] for c in (0, 1))
        assert np.abs(np.arctan2(y, x) - ref[1]).max() < 1e-5
        drifts.append(res.energy_drift() / res.energy_scale())
        assert res.multibody.violation < 1e-12
    assert drifts[1] < 1e-6
    assert 3.0 < drifts[0] / drifts[1] < 5.0, drifts  # O(h²) at ρ∞ = 1


def test_a_bead_sliding_across_a_node_of_a_two_element_cable_follows_the_rigid_rod():
    drifts = []
    for h in (2e-3, 1e-3):
        m = Model(2)
        beam = add_beam_line(m, "planar_beam_gi", 2, (0.0, 0.0), (2.0, 0.0), EA=1e8, EI=1e5, rhoA=0.05)
        m.add_gravity((0, -G))
        joints.revolute(m, None, beam.nodes[0], (0.0, 0.0), name="pivot")
        b = bodies.add_rigid_body(m, 1.0, 1e-3, r=(0.6, 0.0))
        jt = joints.slide_along(m, beam, None, b, (0.6, 0.0), name="bead")
        res = integrate(m.build(), 0.5, h, rho_inf=1.0, newton="full")
        sv = res.multibody.slide_coordinate(jt)
        assert sv[-1] > 1.2  # crossed the middle node at s = 1
        assert np.abs(sv - _bead_reference(res.t, L=2.0, s0=0.6)[0]).max() < 1e-5  # measured 4.6e-6, 1.5e-6
        drifts.append(res.energy_drift() / res.energy_scale())
    assert 3.0 < drifts[0] / drifts[1] < 5.0, drifts  # still O(h²) across the node


def test_a_system_with_a_sliding_joint_takes_the_numpy_path():
    # the range check and the switch between elements are in Python; the C assembly and loop have neither
    from ancfgen.runtime.engines.multipliers import MultiplierEngine
    assert MultiplierEngine(_bead()[0].build())._native is None
    m, _, _, jt = _bead()
    m.constraints = [c for c in m.constraints if c is not jt]
    m.fix(jt.slide.node)  # the slide's node, now unused
    assert MultiplierEngine(m.build())._native is not None  # the same model without it: C


def test_the_sliding_point_leaving_its_element_stops_the_run_clearly():
    m, beam, b, jt = _bead()
    with pytest.raises(ModelError, match=r"bead: the sliding point left its element at t = .*a longer chain"):
        integrate(m.build(), 0.5, 4e-3, rho_inf=1.0, newton="full")


def test_bad_sliding_joints_are_refused_clearly():
    from ancfgen.runtime.meshes.body_beams import add_body_beam_line
    m = Model(2)
    beam = add_beam_line(m, "planar_beam_gi", 2, (0.0, 0.0), (2.0, 0.0), EA=1e7, EI=1e3, rhoA=1.0)
    with pytest.raises(ModelError, match="not on the centreline of element 0"):
        joints.slide_along(m, beam, 0, None, (0.5, 0.1))
    with pytest.raises(ModelError, match="outside the elements"):
        joints.slide_along(m, beam, 0, None, (0.5, 0.0), s0=1.5)
    with pytest.raises(ModelError, match="element 2 does not exist"):
        joints.slide_along(m, beam, 2, None, (0.5, 0.0))
    with pytest.raises(ModelError, match="s0 .* must be a finite number"):
        joints.slide_along(m, beam, 0, None, (0.5, 0.0), s0=float("nan"))
    with pytest.raises(ModelError, match="not a chain"):
        joints.slide_along(m, beam, [1, 0], None, (0.5, 0.0))
    jt = joints.slide_along(m, beam, 1, None, (1.25, 0.0))  # s counts from the chain's first node
    assert jt.slide.element == 1 and jt.params == {"L": 1.0, "d": 0.0}
    assert m.node_vectors[jt.slide.node]["r"][0] == pytest.approx(0.25, abs=1e-14)
    jt = joints.slide_along(m, beam, None, None, (1.25, 0.0))  # the whole beam: s from its first node
    assert jt.slide.element == 1 and jt.params == {"L": 1.0, "d": 1.0}
    assert m.node_vectors[jt.slide.node]["r"][0] == pytest.approx(1.25, abs=1e-14)
    m3 = Model(3)
    quad = add_body_beam_line(m3, "fp_beam3d_27", 1, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), b=0.1, h=0.1, E=2e11, nu=0.3,
                              rho=7800)
    with pytest.raises(ModelError, match="two-node cable or beam element with r and r_x"):
        joints.slide_along(m3, quad, 0, None, (0.5, 0.0, 0.0))
    fp = add_body_beam_line(Model(3), "fp_beam3d_24", 1, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), b=0.1, h=0.1, E=2e11,
                            nu=0.3, rho=7800)
    assert fp.elements.element.name == "fp_beam3d_24"  # a body beam's centreline (η = ζ = ½) is accepted


def test_the_gondola_sliding_along_exudyns_wire_matches_objectjointsliding2d():
    pytest.importorskip("exudyn")
    import warnings

    from ancfgen.examples import sliding_joint as ex
    h, T = 2.5e-4, 0.1
    ours = ex.simulate(h, T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        x = ex.simulate_exudyn(h, T)
    # the same step and scheme (generalized-α, ρ∞ = 0.6, index 3): the runs differ by ~1e-9 m over a slide of
    # 6.5 mm, a difference that shrinks with h (both converge to one solution; at h = 6.25e-5 they agree to 2e-10)
    moved = abs(ours["s"][-1] - ours["s"][0])
    assert moved > 5e-3
    assert np.abs(ours["s"] - x["s"]).max() < 1e-6 * moved
    assert np.abs(ours["body"] - x["body"]).max() < 1e-6 * moved


def test_the_gondola_crossing_into_the_next_element_converges_to_exudyns_run():
    pytest.importorskip("exudyn")
    import warnings

    from ancfgen.examples import sliding_joint as ex
    T, s0, side = 0.4, 1.25, 0.005  # a 5 mm wire: the gondola crosses into element 2 (s = 4/3) at t ≈ 0.263 s
    diffs = []
    for h in (1e-3, 5e-4):
        ours = ex.simulate(h, T, s0=s0, side=side)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            x = ex.simulate_exudyn(h, T, s0=s0, side=side)
        assert ours["s"][-1] > 1.5 and ours["result"].multibody.violation < 1e-12
        diffs.append(np.abs(ours["s"] - x["s"]).max())
    # measured: 1.7e-5 → 8.6e-6 m; after the crossing Exudyn's s converges as O(h) (its marker switches after a
    # step), ours faster (1.5497575, 1.5497650, 1.5497661, 1.5497662 m at t = 0.4 s for h = 1e-3 … 1.25e-4)
    assert diffs[0] < 3e-5
    assert diffs[1] < 0.6 * diffs[0], diffs
