"""Shells on a curved reference: the cylindrical patch of add_body_shell_cylinder (director along the normal) and
the Scordelis–Lo roof.

Reference (not from the code's output): the Scordelis–Lo roof (Scordelis & Lo 1964, in the shell obstacle course
of Belytschko et al., CMAME 51 (1985) 221): R = 25, L = 50, half-angle 40°, h = 0.25, E = 4.32e8, ν = 0,
self-weight 90 per unit area, rigid diaphragms at the curved ends, the straight edges free; the vertical
deflection at the midpoint of a free edge is 0.3024 (MacNeal & Harder 1985 give 0.3086 from deep-shell theory). A quarter is modelled with its two symmetry planes. The stress-free curved
reference is e0 = e(q0), the only reference the EAS/ANS shells have (O(h/R) = 1 % strain error off the
mid-surface)."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from ancfgen import Model, add_body_shell_cylinder, add_surface_load
from ancfgen.runtime.errors import ModelError

R, HALF_L, THETA, W_REF = 25.0, 25.0, np.radians(40.0), 0.3024


def roof(element: str, n: int) -> float:
    """The free edge's mid-span deflection of the n × n quarter roof (x = 0 the diaphragm, x = L/2 and the crown
    θ = 0 symmetry planes), a linear solve at the reference."""
    m = Model(3)
    g = add_body_shell_cylinder(m, element, n, n, HALF_L, R, (0.0, THETA), h=0.25, E=4.32e8, nu=0.0, rho=1.0)
    G = g.nodes  # [j (θ), i (x)]
    for j in range(n + 1):
        d = int(G[j, 0])  # diaphragm: rigid in its plane (y, z of r and of the slope along it and of the director)
        m.fix(d, "r", [1, 2])
        m.fix(d, "r_y", [1, 2])
        m.fix(d, "r_z", [1, 2])
        s = int(G[j, n])  # symmetry plane x = L/2: u_x = 0, ∂(u_y, u_z)/∂x = 0, ∂u_x/∂s = 0, director d_x = 0
        m.fix(s, "r", [0])
        m.fix(s, "r_x", [1, 2])
        m.fix(s, "r_y", [0])
        m.fix(s, "r_z", [0])
    for i in range(n + 1):
        c = int(G[0, i])  # symmetry plane y = 0 (the crown): u_y = 0 and the y-odd parts of the slopes
        m.fix(c, "r", [1])
        m.fix(c, "r_x", [1])
        m.fix(c, "r_y", [0, 2])
        m.fix(c, "r_z", [1])
    add_surface_load(m, g, (0.0, 0.0, -90.0))
    s = m.build()
    K = s.reduce(s.stiffness_matrix(s.q0)).tocsc()
    dq = np.zeros(s.n)
    dq[s.free] = spla.spsolve(K, s.F_ext[s.free])
    return -float(dq[s.index(int(G[n, n]), "r", 2)])


def test_the_cylinder_patch_is_a_stress_free_cylinder_with_the_director_along_the_normal():
    m = Model(3)
    g = add_body_shell_cylinder(m, "fp_shell_48_ans_eas", 3, 4, 2.0, 5.0, (-0.3, 0.9), h=0.1, E=1.0, nu=0.3, rho=1.0)
    for node in g.node_set("all"):
        v = {k: np.asarray(x, float) for k, x in m.node_vectors[node].items()}
        assert abs(np.hypot(v["r"][1], v["r"][2]) - 5.0) < 1e-12
        np.testing.assert_allclose(v["r_z"], v["r"] * [0, 1, 1] / 5.0, atol=1e-15)  # the outward unit normal
        np.testing.assert_allclose(np.cross(v["r_x"], v["r_y"]), v["r_z"], atol=1e-15)
    s = m.build()
    assert np.max(np.abs(s.internal_force(s.q0))) < 1e-12  # stress-free (e0 = e(q0))
    assert s.strain_energy(s.q0) == pytest.approx(0.0, abs=1e-24)
    assert g.elements.par[0, g.elements.element.params.index("b")] == pytest.approx(5.0 * 1.2 / 4, rel=1e-15)
    with pytest.raises(ModelError, match="angles"):
        add_body_shell_cylinder(Model(3), "fp_shell_48_ans_eas", 2, 2, 1.0, 1.0, (1.0, 0.5), h=0.1, E=1.0, nu=0.3,
                                rho=1.0)


def test_scordelis_lo_roof_converges_to_the_published_deflection():
    w = [roof("fp_shell_48_ans_eas", n) for n in (4, 8, 16)]
    assert w[0] < w[1] < w[2]  # from below, monotone
    assert abs(w[2] / W_REF - 1) < 0.01
    assert abs(w[1] / W_REF - 1) < 0.02
