"""Fully parameterised beams in the runtime, against analytic beam theory.

References (none taken from the code's output):
- Timoshenko cantilever under a tip load, δ = PL³/(3EI) + PL/(κGA), κ = 10(1 + ν)/(12 + 11ν) (Cowper);
- Euler–Bernoulli cantilever frequencies ω = (βL)² √(EI/(ρA L⁴)), βL = 1.875104, 4.694091, 7.854757;
- Saint-Venant torsion, twist TL/(GJ) with J of a rectangle from its series; and the twist TL/(G J_p) of a
  section that rotates rigidly without warping (J_p = I_y + I_z), which is what a linear cross-section
  field can represent;
- Poisson locking: a linear cross-section field cannot contract trapezoidally, so the bending stiffness is
  E* I with E* = E(1 − ν)/((1 + ν)(1 − 2ν)) in 3-D (ε_yy = ε_zz = 0 across the section), E/(1 − ν²) in plane
  stress — an analytic prediction of the locked result.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from ancfgen.runtime.body_beam import add_body_beam_line, add_distributed_torque, add_tip_torque, section_axes
from ancfgen.runtime.eigen import natural_frequencies
from ancfgen.runtime.element import load_element
from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.model import Model
from ancfgen.runtime.static import solve_static

BETA_L = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])


def linear_solve(system):
    """Δq = K(q0)⁻¹ F on the free coordinates: the small-deflection solution."""
    K = system.reduce(system.stiffness_matrix(system.q0)).tocsc()
    dq = np.zeros(system.n)
    dq[system.free] = spla.spsolve(K, system.F_ext[system.free])
    return dq


def cantilever_tip(name, n, L, b, h, E, nu, P=1e-6):
    """Tip deflection of a clamped beam along x under a tip force P along z (3-D) or y (2-D)."""
    el = load_element(name)
    m = Model(el.m)
    mesh = add_body_beam_line(m, el, n, (0.0,) * el.m, (L, 0.0, 0.0)[:el.m], b=b, h=h, E=E, nu=nu, rho=1.0)
    m.clamp(mesh.first)
    F = np.zeros(el.m)
    F[-1] = P
    m.add_nodal_force(mesh.last, F)
    s = m.build()
    return linear_solve(s)[s.index(mesh.last, "r", el.m - 1)], P


def timoshenko_tip(P, L, b, h, E, nu, kappa):
    G = E / (2 * (1 + nu))
    return P * L**3 / (3 * E * b * h**3 / 12) + P * L / (kappa * G * b * h)


def cowper(nu):
    return 10 * (1 + nu) / (12 + 11 * nu)


@pytest.mark.parametrize("name", ["fp_beam3d_24", "fp_beam2d_12"])
def test_cantilever_tip_against_timoshenko_nu0(name):
    """ν = 0 (no Poisson locking): within 0.6 % of Timoshenko at L/h = 5 … 100 on 16 elements (measured
    −0.50 % at L/h = 5, −0.10 % at 100). The remaining difference at L/h = 5 is the shear coefficient: a
    linear cross-section field has a uniform shear strain, i.e. κ = 1 instead of 5/6, and with κ = 1 the
    converged mesh (64 elements) agrees to 0.05 %."""
    b, h, E = 1.0, 1.0, 1.0
    for Lh in (5, 10, 20, 100):
        L = Lh * h
        w, P = cantilever_tip(name, 16, L, b, h, E, 0.0)
        assert abs(w / timoshenko_tip(P, L, b, h, E, 0.0, cowper(0.0)) - 1) < 6e-3, Lh
    for Lh in (5, 20):
        w, P = cantilever_tip(name, 64, Lh * h, b, h, E, 0.0)
        assert abs(w / timoshenko_tip(P, Lh * h, b, h, E, 0.0, 1.0) - 1) < 5e-4, Lh


@pytest.mark.parametrize("name, dim", [("fp_beam3d_24", 3), ("fp_beam3d_27", 3), ("fp_beam2d_12", 2)])
def test_poisson_locking_is_the_predicted_one(name, dim):
    """ν = 0.3: the deflection is 25.7 % (3-D) / 9.0 % (plane stress) below Timoshenko, and equals the
    locked prediction with E* to 0.05 % (64 elements, L/h = 5 and 20; measured 0.012 %)."""
    b, h, E, nu = 1.0, 1.0, 1.0, 0.3
    Estar = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) if dim == 3 else E / (1 - nu**2)
    G = E / (2 * (1 + nu))
    for Lh in (5, 20):
        L = Lh * h
        w, P = cantilever_tip(name, 64, L, b, h, E, nu)
        err = w / timoshenko_tip(P, L, b, h, E, nu, cowper(nu)) - 1
        assert (-0.26 < err < -0.25) if dim == 3 else (-0.095 < err < -0.088), err
        locked = P * L**3 / (3 * Estar * b * h**3 / 12) + P * L / (G * b * h)  # κ = 1, as above
        assert abs(w / locked - 1) < 5e-4, (Lh, w / locked - 1)


def test_linear_element_locks_in_shear_and_converges():
    """The 18-DOF element (linear along the axis) shear-locks: on 4 elements at L/h = 20 it is 93 % too stiff;
    on 64 elements at L/h = 5 it is within 1 % of Timoshenko (ν = 0)."""
    w4, P = cantilever_tip("fp_beam3d_18", 4, 20.0, 1.0, 1.0, 1.0, 0.0)
    assert w4 / timoshenko_tip(P, 20.0, 1.0, 1.0, 1.0, 0.0, cowper(0.0)) < 0.1
    w, P = cantilever_tip("fp_beam3d_18", 64, 5.0, 1.0, 1.0, 1.0, 0.0)
    assert abs(w / timoshenko_tip(P, 5.0, 1.0, 1.0, 1.0, 0.0, cowper(0.0)) - 1) < 1e-2


@pytest.mark.parametrize("name", ["fp_beam3d_24", "fp_beam2d_12"])
def test_bending_frequencies_of_a_slender_cantilever(name):
    """L/h = 100, ν = 0, 32 elements: the first three bending frequencies within 0.3 % of Euler–Bernoulli
    (measured +0.01 %, +0.09 %, +0.22 %); the square section gives each twice in 3-D (y and z)."""
    el = load_element(name)
    b = h = 1.0
    L, E, rho = 100.0, 1.0, 1.0
    m = Model(el.m)
    mesh = add_body_beam_line(m, el, 32, (0.0,) * el.m, (L, 0.0, 0.0)[:el.m], b=b, h=h, E=E, nu=0.0, rho=rho)
    m.clamp(mesh.first)
    w = 2 * np.pi * np.asarray(natural_frequencies(m.build(), 6).frequencies_hz)
    want = BETA_L**2 * np.sqrt(E * b * h**3 / 12 / (rho * b * h * L**4))
    got = w[:6:2] if el.m == 3 else w[:3]
    if el.m == 3:
        np.testing.assert_allclose(w[0:6:2], w[1:6:2], rtol=1e-8)  # y and z bending of a square section
    assert np.all(np.abs(got / want - 1) < 3e-3), got / want - 1


def saint_venant_J(b, h, terms=200):
    """J of a b × h rectangle: (1/3) a c³ [1 − (192/π⁵)(c/a) Σ_{k odd} tanh(kπa/(2c))/k⁵], a ≥ c."""
    a, c = max(b, h), min(b, h)
    k = np.arange(1, 2 * terms, 2)
    return a * c**3 / 3 * (1 - 192 / np.pi**5 * c / a * np.sum(np.tanh(k * np.pi * a / (2 * c)) / k**5))


@pytest.mark.parametrize("b, h", [(1.0, 1.0), (1.0, 0.5)])
def test_tip_torque_twist(b, h):
    """A dead tip couple T on a clamped shaft (ν = 0.3, 1 and 4 elements of each spatial element): the twist is TL/(G J_p) to 1e-9 — a
    rigidly rotating section without warping — so against Saint-Venant's TL/(GJ) it is 15.65 % (square,
    J = 0.14058 a⁴) and 45.1 % (2:1 rectangle) too small: a linear cross-section field cannot warp."""
    E, nu, L, T = 1.0, 0.3, 10.0, 1e-6
    G = E / (2 * (1 + nu))
    Jp = b * h**3 / 12 + h * b**3 / 12
    assert abs(saint_venant_J(1.0, 1.0) - 0.140577) < 1e-6  # the tabulated value for a square
    for el, n in [(load_element(name), n) for name in ("fp_beam3d_24", "fp_beam3d_18", "fp_beam3d_27") for n in (1, 4)]:
        m = Model(3)
        mesh = add_body_beam_line(m, el, n, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=b, h=h, E=E, nu=nu, rho=1.0)
        m.clamp(mesh.first)
        add_tip_torque(m, mesh.last, T, b, h)
        s = m.build()
        dq = linear_solve(s)
        ry = np.array([dq[s.index(mesh.last, "r_y", c)] for c in range(3)])
        rz = np.array([dq[s.index(mesh.last, "r_z", c)] for c in range(3)])
        # small rotation θ about x: δr_y = θ e_z, δr_z = −θ e_y
        assert abs(ry[2] + rz[1]) < 1e-9 * abs(ry[2]) and max(abs(ry[:2]).max(), abs(rz[::2]).max()) < 1e-9 * abs(ry[2])
        twist = ry[2]
        assert abs(twist / (T * L / (G * Jp)) - 1) < 1e-9
        err_sv = twist / (T * L / (G * saint_venant_J(b, h))) - 1
        assert abs(err_sv - (saint_venant_J(b, h) / Jp - 1)) < 1e-9
        assert (-0.157 < err_sv < -0.156) if b == h else (-0.452 < err_sv < -0.451)


def test_clamp_fixes_the_cross_section_and_helper_errors():
    el = load_element("fp_beam3d_24")
    m = Model(3)
    mesh = add_body_beam_line(m, el, 2, (0.0, 0.0, 0.0), (0.0, 2.0, 0.0), b=0.1, h=0.2, E=1.0, nu=0.3, rho=1.0)
    m.clamp(mesh.first)
    assert sorted({v for (nd, v, c) in m.fixed if nd == mesh.first}) == ["r", "r_x", "r_y", "r_z"]
    # a beam along y: the section directions (t, e_y, e_z) are right-handed with e_z = global z
    t = np.array([0.0, 1.0, 0.0])
    ey, ez = section_axes(t, 3)
    np.testing.assert_allclose(ez, [0, 0, 1])
    np.testing.assert_allclose(np.cross(t, ey), ez, atol=1e-15)
    np.testing.assert_allclose(m.node_vectors[mesh.last]["r_y"], ey)
    # three-node elements share their end nodes: 2n + 1 nodes, the middle one at the element centre
    m3 = Model(3)
    mesh3 = add_body_beam_line(m3, "fp_beam3d_27", 3, (0.0, 0.0, 0.0), (3.0, 0.0, 0.0), b=0.1, h=0.1, E=1.0, nu=0.3,
                               rho=1.0)
    assert len(m3.node_vectors) == 7 and len(mesh3.nodes) == 4
    conn = mesh3.elements.connectivity
    assert [list(c) for c in conn] == [[0, 1, 2], [2, 3, 4], [4, 5, 6]]
    np.testing.assert_allclose([m3.node_vectors[k]["r"][0] for k in conn[1]], [1.0, 1.5, 2.0])
    with pytest.raises(ModelError, match="not a fully parameterised beam"):
        add_body_beam_line(Model(3), "spatial_cable", 2, (0, 0, 0), (1, 0, 0), b=1, h=1, E=1, nu=0, rho=1)
    with pytest.raises(ModelError, match="zero or non-finite length"):
        add_body_beam_line(Model(3), el, 2, (0, 0, 0), (0, 0, 0), b=1, h=1, E=1, nu=0, rho=1)
    with pytest.raises(ModelError, match="parallel to the beam axis"):
        section_axes(t, 3, up=(0, 2, 0))
    with pytest.raises(ModelError, match="needs a 3-D model"):
        add_tip_torque(Model(2), 0, 1.0, 1.0, 1.0)
    with pytest.raises(ModelError, match="section parameter 'E' missing"):
        add_body_beam_line(Model(3), el, 1, (0, 0, 0), (1, 0, 0), b=1, h=1, nu=0.3, rho=1)


@pytest.mark.parametrize("name", ["fp_beam3d_24_ecm", "fp_beam3d_18_ecm", "fp_beam3d_27_ecm", "fp_beam2d_12_ecm"])
def test_locking_remedies_recover_timoshenko(name):
    """ν = 0.3 with the remedies (Poisson split, Cowper's k, and for the 18-DOF element the transverse shear at one
    axial point): within 0.15 % of Timoshenko (Cowper's κ) at L/h = 5, 20, 100 on 16 elements (measured
    −0.12 … −0.09 %), and within 0.02 % on 64 — where the plain elements are 25.7 % (3-D), 9 % (2-D) or
    up to 94 % (18-DOF) too stiff."""
    b, h, E, nu = 1.0, 1.0, 1.0, 0.3
    for Lh in (5, 20, 100):
        for n, tol in ((16, 1.5e-3), (64, 2e-4)):
            w, P = cantilever_tip(name, n, Lh * h, b, h, E, nu)
            assert abs(w / timoshenko_tip(P, Lh * h, b, h, E, nu, cowper(nu)) - 1) < tol, (Lh, n)


@pytest.mark.parametrize("b, h", [(1.0, 1.0), (1.0, 0.5)])
def test_twist_with_cowper_factor(b, h):
    """Cowper's k multiplies the transverse shear moduli, which are the torsion shears: the twist is TL/(k G J_p)
    (to 1e-9), 0.73 % below Saint-Venant for a square (k J_p = 0.1416 a⁴ against J = 0.1406 a⁴, a near
    coincidence) but still 35.4 % below for the 2:1 rectangle."""
    el = load_element("fp_beam3d_24_ecm")
    E, nu, L, T = 1.0, 0.3, 10.0, 1e-6
    G, k = E / (2 * (1 + nu)), cowper(nu)
    Jp = b * h**3 / 12 + h * b**3 / 12
    m = Model(3)
    mesh = add_body_beam_line(m, el, 4, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=b, h=h, E=E, nu=nu, rho=1.0)
    m.clamp(mesh.first)
    add_tip_torque(m, mesh.last, T, b, h)
    s = m.build()
    twist = linear_solve(s)[s.index(mesh.last, "r_y", 2)]
    assert abs(twist / (T * L / (k * G * Jp)) - 1) < 1e-9
    err_sv = twist / (T * L / (G * saint_venant_J(b, h))) - 1
    assert (-0.0074 < err_sv < -0.0072) if b == h else (-0.355 < err_sv < -0.353), err_sv


def test_docs_example_runs_and_twists_as_documented():
    """The Python block of docs/fully_parameterised.md runs; its shaft twists by TL/(k G J_p) (small load,
    nonlinear static solution: within 1e-4)."""
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "docs" / "fully_parameterised.md").read_text(encoding="utf-8")
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    ns: dict = {}
    exec(compile(block, "docs/fully_parameterised.md", "exec"), ns)
    m, beam, result = ns["m"], ns["beam"], ns["result"]
    s = m.build()
    ry = result.q[[s.index(beam.last, "r_y", c) for c in range(3)]]
    twist = np.arctan2(ry[2], ry[1])
    E, nu, a, L, T = 2.1e11, 0.3, 0.1, 2.0, 100.0
    want = T * L / (cowper(nu) * E / (2 * (1 + nu)) * a**4 / 6)
    assert abs(twist / want - 1) < 1e-4


@pytest.mark.parametrize("name", ["fp_beam3d_24_ecm", "fp_beam2d_12_ecm"])
def test_large_deflection_elastica(name):
    """A slender (L/h = 100) cantilever under a dead tip force with k = PL²/EI = 1 and 10: the nonlinear static
    solution converges to the inextensible elastica (the BVP of ancfgen.examples.references, which agrees
    with Mattiasson's table: k = 1: x/L = 0.94357, δ/L = 0.30172; k = 10: 0.44500, 0.81061). Measured on
    32 elements, the larger relative error of x and δ: 4.8e-4 (k = 1), 2.5e-3 (k = 10); it falls > 8× from
    16 to 32 elements."""
    from ancfgen.examples.references import elastica_tip_load
    el = load_element(name)
    L, b, h, E = 1.0, 0.01, 0.01, 1.0
    EI = E * b * h**3 / 12
    for k, mattiasson, tol in ((1.0, (0.94357, 0.30172), 6e-4), (10.0, (0.44500, 0.81061), 3e-3)):
        ref = elastica_tip_load(k)
        assert np.allclose(ref, mattiasson, atol=1e-5)
        errs = []
        for n in (16, 32):
            m = Model(el.m)
            mesh = add_body_beam_line(m, el, n, (0.0,) * el.m, (L, 0.0, 0.0)[:el.m], b=b, h=h, E=E, nu=0.3, rho=1.0)
            m.clamp(mesh.first)
            F = np.zeros(el.m)
            F[-1] = k * EI / L**2
            m.add_nodal_force(mesh.last, F)
            s = m.build()
            q = solve_static(s, load_steps=10 if k > 5 else 3).q
            tip = np.array([q[s.index(mesh.last, "r", 0)], q[s.index(mesh.last, "r", el.m - 1)]])
            errs.append(np.abs(tip / np.array(ref) - 1).max())
        assert errs[1] < tol and errs[1] < errs[0] / 8, (k, errs)


@pytest.mark.parametrize("name", ["fp_beam3d_24", "fp_beam3d_18", "fp_beam3d_27"])
def test_distributed_torque(name):
    """A uniform dead couple m per unit length on a clamped shaft (2:1 section, ν = 0.3, 3 elements): θ(x) =
    m(Lx − x²/2)/(G J_p) for a section without warping, so the tip twist is mL²/(2 G J_p) — exactly, at the
    nodes, for a linear or quadratic θ interpolation with the consistent load; the load's work on a rigid
    rotation of every section is mL."""
    el = load_element(name)
    E, nu, L, mt, b, h = 1.0, 0.3, 6.0, 1e-6, 1.0, 0.5
    G, Jp = E / (2 * (1 + nu)), b * h**3 / 12 + h * b**3 / 12
    m = Model(3)
    mesh = add_body_beam_line(m, el, 3, (0.0, 0.0, 0.0), (0.0, 0.0, L), b=b, h=h, E=E, nu=nu, rho=1.0)  # along z
    m.clamp(mesh.first)
    add_distributed_torque(m, mesh, mt)
    s = m.build()
    rot = np.zeros(s.n)  # a rigid rotation δθ = 1 about the axis t = e_y × e_z: δr_y = e_z, δr_z = −e_y
    for nd, vecs in enumerate(m.node_vectors):
        for c in range(3):
            rot[s.index(nd, "r_y", c)] = vecs["r_z"][c]
            rot[s.index(nd, "r_z", c)] = -vecs["r_y"][c]
    assert abs(s.F_ext @ rot - mt * L) < 1e-12 * mt * L
    dq = linear_solve(s)
    ey, ez = (np.asarray(m.node_vectors[mesh.last][v]) for v in ("r_y", "r_z"))
    twist = np.array([dq[s.index(mesh.last, "r_y", c)] for c in range(3)]) @ ez
    assert abs(twist / (mt * L**2 / (2 * G * Jp)) - 1) < 1e-9


def shell_strip_tip(nx, ny, L, W, h, E, nu, P=1e-6):
    """Mean tip deflection of an fp_shell_48 strip clamped along x = 0 under a uniform dead line load P/W
    along z on the edge x = L (lumped to the edge nodes with the trapezoidal rule)."""
    from ancfgen.runtime.body_plate import add_body_plate_grid
    m = Model(3)
    g = add_body_plate_grid(m, "fp_shell_48", nx, ny, L, W, h=h, E=E, nu=nu, rho=1.0)
    for j in range(ny + 1):
        m.clamp(int(g.nodes[j, 0]))
        m.add_nodal_force(int(g.nodes[j, -1]), (0.0, 0.0, P / ny * (0.5 if j in (0, ny) else 1.0)))
    s = m.build()
    dq = linear_solve(s)
    return float(np.mean([dq[s.index(int(g.nodes[j, -1]), "r", 2)] for j in range(ny + 1)])), P


def test_shell_strip_is_a_timoshenko_beam_with_nu0():
    """fp_shell_48, a strip of square section (W = h), ν = 0, one element across: the tip deflection converges
    to Timoshenko's at L/h = 5, 20, 100 — within 0.7 % on 8 elements (measured −0.62 %, −0.42 %, −0.39 %:
    the −1/(4n²) of a section rotation linear per element) and 0.2 % on 32."""
    for Lh in (5, 20, 100):
        for n, tol in ((8, 7e-3), (32, 2e-3)):
            w, P = shell_strip_tip(n, 1, float(Lh), 1.0, 1.0, 1.0, 0.0)
            assert abs(w / timoshenko_tip(P, float(Lh), 1.0, 1.0, 1.0, 0.0, cowper(0.0)) - 1) < tol, (Lh, n)


def test_shell_thickness_locking_is_measured():
    """A wide strip (W = 10 h, L = 20 h, 16 × 4 elements, free edges), against Kirchhoff's cylindrical bending
    PL³/(3 D W), D = Eh³/(12(1 − ν²)): ν = 0 within 0.1 %; ν = 0.3 8.1 % too stiff — the Poisson (thickness)
    locking of a field linear through the thickness, partly: with free edges the strip can bend anticlastically, so
    the reference is not exact for ν ≠ 0 (tests/integration/test_fp_shell_eas.py has exact references and the EAS remedy)."""
    L, W, h, E = 20.0, 10.0, 1.0, 1.0
    for nu, lo, hi in ((0.0, -1e-3, 1e-3), (0.3, -0.085, -0.075)):
        w, P = shell_strip_tip(16, 4, L, W, h, E, nu)
        err = w / (P * L**3 / (3 * E * h**3 / (12 * (1 - nu**2)) * W)) - 1
        assert lo < err < hi, (nu, err)
