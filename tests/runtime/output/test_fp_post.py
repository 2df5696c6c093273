"""Post-processing of the body elements (fully parameterised beams and the 3443 shell): the sampled solid.

References: the reference body itself (x ∈ [0, L], y ∈ [−b/2, b/2], z ∈ [−h/2, h/2] about the beam axis;
the plate's mid-surface ± h/2), and a rigid rotation Q of the whole state, under which r(ξ) = Σ s_i q_i
rotates exactly (S = s ⊗ I); the hexahedra must have positive volume (VTK's point order).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ancfgen.runtime import post
from ancfgen.runtime.body_beam import add_body_beam_line
from ancfgen.runtime.model import Model

L, B, H = 2.0, 0.3, 0.1


def rotated(s, m, Q: np.ndarray, shift: np.ndarray) -> np.ndarray:
    q = s.q0.copy()
    for nd, vecs in enumerate(m.node_vectors):
        for v in vecs:
            g = [s.index(nd, v, c) for c in range(m.m)]
            q[g] = Q @ q[g] + (shift if v == "r" else 0.0)
    return q


def hex_volumes(r: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Volume of each hexahedron from its 8 points as the sum of 6 tetrahedra over the diagonal 0–6."""
    tets = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
    vol = np.zeros(len(cells))
    for a, b, c, d in tets:
        p = r[cells[:, [a, b, c, d]]]
        vol += np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6
    return vol


@pytest.mark.parametrize("name", ["fp_beam3d_24", "fp_beam3d_18", "fp_beam3d_27"])
def test_beam_body_samples_are_the_section_corners(name):
    m = Model(3)
    add_body_beam_line(m, name, 4, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=B, h=H, E=1.0, nu=0.3, rho=1.0)
    s = m.build()
    r, kind, cells = post.sample_mesh(s, s.q0, 5)
    assert kind == "hexahedron" and cells.shape == (4 * 4, 8)
    # every sample is a corner of the b × h section at some x, and the samples fill the box's corners
    assert np.allclose(np.abs(r[:, 1]), B / 2) and np.allclose(np.abs(r[:, 2]), H / 2)
    assert r[:, 0].min() == pytest.approx(0.0, abs=1e-14) and r[:, 0].max() == pytest.approx(L)
    # the cells tile the box: positive volumes summing to L b h
    vol = hex_volumes(r, cells)
    assert np.all(vol > 0) and vol.sum() == pytest.approx(L * B * H, rel=1e-12)
    # a rigid motion moves every sample rigidly
    Q = Rotation.from_rotvec([0.3, -1.2, 2.0]).as_matrix()
    shift = np.array([1.0, -2.0, 0.5])
    r1 = post.sample_mesh(s, rotated(s, m, Q, shift), 5)[0]
    np.testing.assert_allclose(r1, r @ Q.T + shift, atol=1e-13)


def test_planar_beam_body_is_quads_and_the_shell_is_hexahedra(tmp_path):
    m = Model(2)
    add_body_beam_line(m, "fp_beam2d_12", 3, (0.0, 0.0), (L, 0.0), b=B, h=H, E=1.0, nu=0.3, rho=1.0)
    s = m.build()
    r, kind, cells = post.sample_mesh(s, s.q0, 4)
    assert kind == "quad" and cells.shape == (3 * 3, 4) and np.allclose(np.abs(r[:, 1]), H / 2)
    e1, e2 = r[cells[:, 1]] - r[cells[:, 0]], r[cells[:, 3]] - r[cells[:, 0]]
    assert np.all(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0)  # counter-clockwise
    from ancfgen.runtime.body_plate import add_body_plate_grid
    mp = Model(3)
    add_body_plate_grid(mp, "fp_shell_48", 2, 3, 1.0, 1.5, h=H, E=1.0, nu=0.3, rho=1.0)
    sp = mp.build()
    r, kind, cells = post.sample_mesh(sp, sp.q0, 3)
    assert kind == "hexahedron" and cells.shape == (6 * 4, 8) and np.allclose(np.abs(r[:, 2]), H / 2)
    vol = hex_volumes(r, cells)
    assert np.all(vol > 0) and vol.sum() == pytest.approx(1.0 * 1.5 * H, rel=1e-12)
    pytest.importorskip("meshio")
    import meshio

    from ancfgen.runtime.vtk import write_vtu
    path = write_vtu(sp, sp.q0, tmp_path / "shell.vtu", points=3)
    back = meshio.read(path)
    assert back.cells[0].type == "hexahedron" and back.cells[0].data.shape == cells.shape
    np.testing.assert_allclose(back.points, r)


def _linear_solve(system) -> np.ndarray:
    """Δq = K(q0)⁻¹ F on the free coordinates: the small-deflection solution."""
    import scipy.sparse.linalg as spla
    K = system.reduce(system.stiffness_matrix(system.q0)).tocsc()
    dq = np.zeros(system.n)
    dq[system.free] = spla.spsolve(K, system.F_ext[system.free])
    return dq


def test_beam_body_centre_line_is_the_timoshenko_deflection(tmp_path):
    """post.beam_polyline of a fully parameterised beam is its line y = z = 0: a cantilever (fp_beam3d_24_ecm, 16
    elements, L/h = 10, ν = 0.3) under a small tip force P along z against Timoshenko's deflection curve
    w(x) = P x²(3L − x)/(6EI) + P x/(κGA) (Cowper's κ) at every sample point, within 0.3 % of the tip value
    (the mesh error is −0.1 % at the tip); the undeformed line is the axis itself. The plots draw it."""
    from ancfgen.runtime import plot
    Lb, b, h, E, nu, P = 1.0, 0.1, 0.1, 1.0, 0.3, 1e-7
    m = Model(3)
    beam = add_body_beam_line(m, "fp_beam3d_24_ecm", 16, (0.0, 0.0, 0.0), (Lb, 0.0, 0.0), b=b, h=h, E=E, nu=nu, rho=1.0)
    m.clamp(beam.first)
    m.add_nodal_force(beam.last, (0.0, 0.0, P))
    s = m.build()
    r0 = post.beam_polyline(s, s.q0, 5)
    assert r0.shape == (16 * 4 + 1, 3)
    np.testing.assert_allclose(r0[:, 1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(r0[:, 0], np.linspace(0.0, Lb, 65), atol=1e-14)
    q = s.q0 + _linear_solve(s)
    r = post.beam_polyline(s, q, 5)
    x = r0[:, 0]
    I, A, G = b * h**3 / 12, b * h, E / (2 * (1 + nu))
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    w = P * x**2 * (3 * Lb - x) / (6 * E * I) + P * x / (kappa * G * A)
    assert np.max(np.abs(r[:, 2] - w)) < 3e-3 * w[-1]
    assert plot.deformed_shapes(s, [q], ["tip force"], tmp_path / "beam.png", axes=(0, 2)).stat().st_size > 1000


def test_shell_mid_surface_is_the_plate_solution(tmp_path):
    """post.centre_positions of the 3443 shell is its mid-surface z = 0 (plot.plate_surface draws it): a hard simply
    supported square plate (fp_shell_48_eas, 8 × 8, a/h = 20, ν = 0.3) under a uniform load q, against the
    Navier series of Kirchhoff's w(x, y) plus Mindlin's 𝓜/(κGh) at every sample point, within 1.5 % of the centre
    deflection (measured −1.2 % at the centre)."""
    from ancfgen.runtime import plot
    from ancfgen.runtime.body_plate import add_body_plate_grid
    a, h, E, nu, qz, n = 20.0, 1.0, 1.0, 0.3, 1e-6, 8
    m = Model(3)
    g = add_body_plate_grid(m, "fp_shell_48_eas", n, n, a, a, h=h, E=E, nu=nu, rho=1.0)
    for j in range(n + 1):
        for i in range(n + 1):
            node = int(g.nodes[j, i])
            if i in (0, n) or j in (0, n):
                m.fix(node, "r")
            if i in (0, n):
                m.fix(node, "r_y", [2])
                m.fix(node, "r_z", [1])
            if j in (0, n):
                m.fix(node, "r_x", [2])
                m.fix(node, "r_z", [0])
    m.add_distributed_load(g.elements, (0.0, 0.0, qz / h))
    s = m.build()
    r0 = post.centre_positions(s, s.q0, 4)
    assert r0.shape == (n * n, 16, 3)
    np.testing.assert_allclose(r0[..., 2], 0.0, atol=1e-15)
    q = s.q0 + _linear_solve(s)
    r = post.centre_positions(s, q, 4).reshape(-1, 3)
    X, Y = r0.reshape(-1, 3)[:, 0], r0.reshape(-1, 3)[:, 1]
    D, G, kappa = E * h**3 / (12 * (1 - nu**2)), E / (2 * (1 + nu)), 5 / 6
    w = np.zeros_like(X)
    for mm in range(1, 200, 2):
        for nn in range(1, 200, 2):
            lam2 = (mm * np.pi / a) ** 2 + (nn * np.pi / a) ** 2
            qmn = 16 * qz / (np.pi**2 * mm * nn)
            w += qmn * (1 / (D * lam2**2) + 1 / (lam2 * kappa * G * h)) * np.sin(mm * np.pi * X / a) * np.sin(nn * np.pi * Y / a)
    assert np.max(np.abs(r[:, 2] - w)) < 0.015 * w.max()
    assert plot.plate_surface(s, q, tmp_path / "shell.png", scale=1e3).stat().st_size > 1000
    assert plot.static_result(s, type("R", (), {"q": q, "load_factor": 1.0})(), tmp_path / "st.png").stat().st_size > 1000
