"""The fully parameterised beam on an elliptic (circular) section, fp_beam3d_24_ellipse, against beam theory.

References (none taken from the code's output):
- torsion of a circular shaft: twist TL/(GJ) with J = πd⁴/32, the polar moment — exact in Saint-Venant's theory,
  since a circle does not warp, and the section field of the element is a rigid rotation without warping;
- torsion of an ellipse with semi-axes a, c: Saint-Venant's J = π a³c³/(a² + c²), which warps; the element gives
  TL/(G J_p) with the polar moment J_p = π a c (a² + c²)/4 (no warping), so its error is J/J_p − 1;
- the Timoshenko cantilever with a circular section, δ = PL³/(3EI) + PL/(κGA), I = πd⁴/64, A = πd²/4, with κ = 1:
  the transverse shear moduli of this element are not scaled (a linear section field has a uniform shear strain);
- the mass per unit length ρA of the section, from the ANCF mass matrix (a rigid translation).
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from ancfgen.runtime.body_beam import add_body_beam_line, add_distributed_torque, add_tip_torque
from ancfgen.runtime.model import Model

NAME = "fp_beam3d_24_ellipse"


def _linear_solve(system) -> np.ndarray:
    K = system.reduce(system.stiffness_matrix(system.q0)).tocsc()
    dq = np.zeros(system.n)
    dq[system.free] = spla.spsolve(K, system.F_ext[system.free])
    return dq


def _twist(n: int, b: float, h: float, L: float = 4.0, E: float = 1.0, nu: float = 0.3, T: float = 1e-6) -> float:
    m = Model(3)
    mesh = add_body_beam_line(m, NAME, n, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=b, h=h, E=E, nu=nu, rho=1.0)
    m.clamp(mesh.first)
    add_tip_torque(m, mesh.last, T, b, h)
    s = m.build()
    return float(_linear_solve(s)[s.index(mesh.last, "r_y", 2)])  # r_y turns by θ: its z-component


@pytest.mark.parametrize("n", [1, 4])
def test_circular_shaft_twists_by_saint_venant(n):
    """d = 0.2, L = 4, ν = 0.3: the tip twist is TL/(GJ), J = πd⁴/32, to 1e-9 on 1 and 4 elements."""
    d, L, E, nu, T = 0.2, 4.0, 1.0, 0.3, 1e-6
    G = E / (2 * (1 + nu))
    assert _twist(n, d, d, L, E, nu, T) == pytest.approx(T * L / (G * np.pi * d**4 / 32), rel=1e-9)


def test_elliptic_shaft_twists_without_warping():
    """A 2:1 ellipse (b = 0.3, h = 0.15): twist TL/(G J_p) to 1e-9 (the section rotates rigidly), which is 36 % below
    Saint-Venant's TL/(GJ) (J/J_p = 4a²c²/(a² + c²)² = 0.64): a linear section field cannot warp."""
    b, h, L, E, nu, T = 0.3, 0.15, 4.0, 1.0, 0.3, 1e-6
    G = E / (2 * (1 + nu))
    a, c = b / 2, h / 2
    Jp, J = np.pi * a * c * (a**2 + c**2) / 4, np.pi * a**3 * c**3 / (a**2 + c**2)
    tw = _twist(2, b, h, L, E, nu, T)
    assert tw == pytest.approx(T * L / (G * Jp), rel=1e-9)
    assert tw / (T * L / (G * J)) - 1 == pytest.approx(-0.36, abs=1e-9)


def test_distributed_torque_on_a_circular_shaft():
    """A distributed couple m per unit length on a clamped circular shaft: tip twist mL²/(2GJ), J = πd⁴/32."""
    d, L, E, nu, mt = 0.2, 4.0, 1.0, 0.3, 1e-6
    m = Model(3)
    mesh = add_body_beam_line(m, NAME, 4, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=d, h=d, E=E, nu=nu, rho=1.0)
    m.clamp(mesh.first)
    add_distributed_torque(m, mesh, mt)
    s = m.build()
    tw = _linear_solve(s)[s.index(mesh.last, "r_y", 2)]
    assert tw == pytest.approx(mt * L**2 / (2 * E / (2 * (1 + nu)) * np.pi * d**4 / 32), rel=1e-9)


def test_circular_cantilever_bends_as_timoshenko():
    """d = 0.1, L/d = 10, ν = 0.3, tip force P along z: against PL³/(3EI) + PL/(GA) (κ = 1) within 0.5 % on 8 (measured −0.40 %)
    elements and 0.05 % on 32 (the Poisson split removes the locking; the mesh error is O(1/n²)); the mass of the
    beam is ρ π d²/4 L."""
    d, L, E, nu, P, rho = 0.1, 1.0, 1.0, 0.3, 1e-8, 7.0
    A, I, G = np.pi * d**2 / 4, np.pi * d**4 / 64, E / (2 * (1 + nu))
    ref = P * L**3 / (3 * E * I) + P * L / (G * A)
    for n, tol in ((8, 5e-3), (32, 5e-4)):
        m = Model(3)
        mesh = add_body_beam_line(m, NAME, n, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=d, h=d, E=E, nu=nu, rho=rho)
        m.clamp(mesh.first)
        m.add_nodal_force(mesh.last, (0.0, 0.0, P))
        s = m.build()
        w = _linear_solve(s)[s.index(mesh.last, "r", 2)]
        assert abs(w / ref - 1) < tol, (n, w / ref - 1)
    M = s.M
    e = np.zeros(s.n)
    e[[s.index(nd, "r", 0) for nd in range(len(m.node_vectors))]] = 1.0  # a unit rigid translation along x
    assert e @ (M @ e) == pytest.approx(rho * A * L, rel=1e-12)


def test_elliptic_body_refuses_what_it_cannot_integrate():
    from ancfgen.generator.body import BeamBody
    with pytest.raises(ValueError, match="section must be 'rectangle' or 'ellipse'"):
        BeamBody(3, section="circle")
    with pytest.raises(ValueError, match="elliptic section is 3-D"):
        BeamBody(2, section="ellipse")
    with pytest.raises(ValueError, match="section_points 1 .* or 2"):
        BeamBody(3, section_points=3, section="ellipse")
