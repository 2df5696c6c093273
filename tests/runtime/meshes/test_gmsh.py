"""Gmsh meshes (runtime/meshes/gmsh.py): a mesh read from a .msh file builds the same model as the structured
helpers (the reference: add_body_plate_grid, add_plate_rectangle, add_triangle_mesh, add_body_beam_line, add_beam_line
on the same geometry; equal to 1e-12 after solving), physical groups are the names of supports and loads, and
what the element cannot use is a ModelError that says so. The .msh files in data/ are written by gmsh_files.py
(MSH 2.2 ASCII); a test checks they are what it writes."""
from __future__ import annotations

import numpy as np
import pytest

import ancfgen
from ancfgen import (AncfgenError, ModelError, Model, add_beam_line, add_body_beam_line, add_body_plate_grid,
                     add_mesh, add_plate_rectangle, add_triangle_mesh, clamp, read_gmsh, solve_static,
                     structured_triangulation, support)
from ancfgen.runtime.meshes.conditions import add_edge_load, add_surface_load

import gmsh_files as G

SHELL = dict(h=0.02, E=1.0e6, nu=0.3, rho=1.0)
DATA = G.DATA


def _solved(m: Model, nodes, res) -> dict:
    """Reference position → the solved changes of every vector of the node (q − q0), to match nodes across
    numberings."""
    s = m._system
    return {tuple(np.round(np.asarray(m.node_vectors[n]["r"], float), 9)):
            np.array([[res.q[s.index(n, v, c)] - s.q0[s.index(n, v, c)] for c in range(m.m)]
                      for v in sorted(m.node_vectors[n])])
            for n in nodes}


def _solve(m: Model, **kw):
    s = m.build()
    m._system = s
    return solve_static(s, **kw)


def _same(m1, n1, r1, m2, n2, r2, tol=1e-12):
    a, b = _solved(m1, n1, r1), _solved(m2, n2, r2)
    assert a.keys() == b.keys()
    scale = max(float(np.max(np.abs(np.array(list(a.values()))))), 1e-300)
    worst = max(float(np.max(np.abs(a[k] - b[k]))) for k in a)
    assert worst <= tol * scale, (worst, scale)


def test_shipped_files_are_what_the_script_writes():
    for name, make in G.SHIPPED.items():
        assert (DATA / name).read_text() == make(), f"{name}: run python tests/runtime/meshes/gmsh_files.py"


def test_read_gmsh_groups_and_cells():
    f = read_gmsh(DATA / "square_plate_4x4.msh")
    assert f.groups["left"] == (1, 1) and f.groups["plate"] == (2, 6) and f.groups["centre"] == (0, 5)
    assert f.cell_types == ["line", "quad", "vertex"]
    left = f.points[f.group_points("left")]
    assert np.allclose(left[:, 0], 0.0) and len(left) == 5


@pytest.mark.parametrize("element", ["fp_shell_48_ans_eas", "fp_shell_48_eas"])
def test_gmsh_shell_plate_equals_add_body_plate_grid(element):
    """Simply supported square shell plate under a pressure large enough to be nonlinear (w/h ≈ 1): the Gmsh
    mesh (scrambled numbering and starting corners) and the grid give the same state at every node."""
    results = []
    for build in ("grid", "gmsh"):
        m = Model(3)
        mesh = (add_body_plate_grid(m, element, 4, 4, 1.0, 1.0, **SHELL) if build == "grid"
                else add_mesh(m, element, DATA / "square_plate_4x4.msh", **SHELL))
        for side in ("left", "right", "bottom", "top"):
            support(m, mesh, side)
        add_surface_load(m, mesh, (0.0, 0.0, -2.0))
        res = _solve(m, load_steps=2)
        results.append((m, mesh.node_set("all"), res))
    _same(*results[0], *results[1])
    m, nodes, res = results[1]
    w = min(res.q[m._system.index(n, "r", 2)] for n in nodes)
    assert w < -0.3 * SHELL["h"]  # a deflection of the order of the thickness: the nonlinear regime


def test_gmsh_rectangle_clamped_with_edge_load_equals_the_grid():
    """6 × 4 elements on 1.5 × 1 (a ≠ b), clamped on 'left', a line load on the curve 'right'."""
    results = []
    for build in ("grid", "gmsh"):
        m = Model(3)
        mesh = (add_body_plate_grid(m, "fp_shell_48_ans_eas", 6, 4, 1.5, 1.0, **SHELL) if build == "grid"
                else add_mesh(m, "fp_shell_48_ans_eas", DATA / "rect_plate_6x4.msh", **SHELL))
        clamp(m, mesh, "left")
        add_edge_load(m, mesh, "right", (1.0, 0.0, -0.05))
        results.append((m, mesh.node_set("all"), _solve(m, load_steps=2)))
    _same(*results[0], *results[1])


def test_gmsh_kirchhoff_plate_equals_add_plate_rectangle():
    sec = dict(E=1.0e6, nu=0.3, h=0.02, rhoh=1.0)
    results = []
    for build in ("grid", "gmsh"):
        m = Model(3)
        mesh = (add_plate_rectangle(m, "acm_plate", 6, 4, 1.5, 1.0, **sec) if build == "grid"
                else add_mesh(m, "acm_plate", DATA / "rect_plate_6x4.msh", **sec))
        clamp(m, mesh, "bottom")
        support(m, mesh, "top")
        add_surface_load(m, mesh, (0.0, 0.0, -1.0))
        results.append((m, mesh.node_set("all"), _solve(m)))
    _same(*results[0], *results[1])


def test_gmsh_triangles_equal_add_triangle_mesh():
    sec = dict(E=1.0e6, nu=0.3, h=0.02, rhoh=1.0)
    results = []
    for build in ("arrays", "gmsh"):
        m = Model(3)
        if build == "arrays":
            mesh = add_triangle_mesh(m, "specht_triangle", *structured_triangulation(4, 4, 1.0, 1.0, "right"), **sec)
        else:
            mesh = add_mesh(m, "specht_triangle", DATA / "triangles_4x4.msh", **sec)
        clamp(m, mesh, "left")
        add_surface_load(m, mesh, (0.0, 0.0, -1.0))
        results.append((m, mesh.node_set("all"), _solve(m)))
    _same(*results[0], *results[1])


def test_gmsh_body_beam_equals_add_body_beam_line():
    """A cantilever of fp_beam3d_24 under a tip force and its own line load, the file's second curve written
    the other way round (the reader chains the cells), section 'up' along y."""
    sec = dict(b=0.05, h=0.1, E=2.0e9, nu=0.3, rho=1000.0)
    results = []
    for build in ("line", "gmsh"):
        m = Model(3)
        mesh = (add_body_beam_line(m, "fp_beam3d_24", 8, (0, 0, 0), (2.0, 0, 0), up=(0, 1, 0), **sec) if build == "line"
                else add_mesh(m, "fp_beam3d_24", DATA / "beam_line_8.msh", up=(0, 1, 0), **sec))
        tip = mesh.node_at((2.0, 0.0, 0.0))
        clamp(m, mesh, "first" if build == "line" else "clamped")
        m.add_nodal_force(tip, (0.0, -2.0e3, 5.0e2))
        results.append((m, mesh.node_set("all"), _solve(m, load_steps=2)))
    _same(*results[0], *results[1])
    gm = results[1][0]
    assert np.allclose(gm.node_vectors[results[1][1][0]]["r_z"], (0, 1, 0))


def test_gmsh_planar_beam_equals_add_beam_line():
    sec = dict(E=2.1e11, A=1e-4, I=1e-4**2 / 12, rho=7850.0)
    results = []
    for build in ("line", "gmsh"):
        m = Model(2)
        mesh = (add_beam_line(m, "planar_beam", 8, (0, 0), (1.0, 0), **sec) if build == "line"
                else add_mesh(m, "planar_beam", DATA / "beam_line_2d_8.msh", **sec))
        clamp(m, mesh, "first" if build == "line" else "clamped")
        nodes = mesh.node_set("tip") if build == "gmsh" else [mesh.last]
        m.add_nodal_force(nodes[0], (0.0, -50.0))
        results.append((m, mesh.node_set("all"), _solve(m, load_steps=4)))
    _same(*results[0], *results[1])


# ---------------------------------------------------------------- what the reader refuses


def _write(tmp_path, text: str, name: str = "m.msh"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_an_unknown_physical_name_lists_the_names():
    m = Model(3)
    mesh = add_mesh(m, "fp_shell_48_ans_eas", DATA / "square_plate_4x4.msh", **SHELL)
    with pytest.raises(ModelError, match=r"unknown boundary 'clampd'.*left"):
        clamp(m, mesh, "clampd")
    with pytest.raises(ModelError, match="no physical group 'edge'.*'bottom'"):
        read_gmsh(DATA / "square_plate_4x4.msh").group("edge")
    with pytest.raises(ModelError, match="not a curve"):
        add_edge_load(m, mesh, "centre", (0, 0, 1.0))


def test_unsupported_cells_are_refused(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [.5, 0, 0], [1, .5, 0], [.5, 1, 0], [0, .5, 0]], float)
    quad8 = _write(tmp_path, G.msh22(pts, [(G.QUAD8, 1, list(range(8)))], {"s": (2, 1)}))
    with pytest.raises(ModelError, match=r"quad8"):
        add_mesh(Model(3), "fp_shell_48_ans_eas", quad8, **SHELL)
    tris = DATA / "triangles_4x4.msh"
    with pytest.raises(ModelError, match="triangle.*RecombineAll"):
        add_mesh(Model(3), "fp_shell_48_ans_eas", tris, **SHELL)
    with pytest.raises(ModelError, match="no line cells|takes line cells"):
        add_mesh(Model(3), "fp_beam3d_24", DATA / "square_plate_4x4.msh", b=.1, h=.1, E=1.0, nu=.3, rho=1.0)
    with pytest.raises(ModelError, match="no triangle cells|takes triangle"):
        add_mesh(Model(3), "specht_triangle", DATA / "square_plate_4x4.msh", E=1.0, nu=.3, h=.1, rhoh=1.0)


@pytest.mark.parametrize("cut", [0.3, 0.6, 0.9])
def test_a_malformed_file_is_a_model_error(tmp_path, cut):
    text = (DATA / "square_plate_4x4.msh").read_text()
    bad = _write(tmp_path, text[: int(len(text) * cut)])
    with pytest.raises(AncfgenError, match="cannot read .* as a Gmsh mesh"):
        add_mesh(Model(3), "fp_shell_48_ans_eas", bad, **SHELL)
    with pytest.raises(ModelError, match="not a file"):
        read_gmsh(tmp_path / "none.msh")
    garbage = _write(tmp_path, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\nthree\n", "g.msh")
    with pytest.raises(ModelError, match="cannot read"):
        read_gmsh(garbage)


def test_left_handed_skewed_and_curved_quads_are_refused(tmp_path):
    with pytest.raises(ModelError, match="left-handed quad"):
        add_mesh(Model(3), "fp_shell_48_ans_eas", _write(tmp_path, G.plate(2, 2, 1.0, 1.0, flip=3)), **SHELL)
    f = read_gmsh(DATA / "square_plate_4x4.msh")
    skew = f.points.copy()
    skew[:, 0] += 0.2 * skew[:, 1]  # a parallelogram mesh: not rectangles
    f.points = skew
    with pytest.raises(ModelError, match="not a rectangle"):
        add_mesh(Model(3), "fp_shell_48_ans_eas", f, **SHELL)
    f = read_gmsh(DATA / "square_plate_4x4.msh")
    f.points = f.points.copy()
    f.points[:, 2] = 0.1 * f.points[:, 0] ** 2  # curved
    with pytest.raises(ModelError, match="not planar"):
        add_mesh(Model(3), "acm_plate", f, E=1.0, nu=.3, h=.1, rhoh=1.0)


def test_a_beam_corner_or_branch_is_refused(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0]], float)
    corner = _write(tmp_path, G.msh22(pts, [(G.LINE, 1, [0, 1]), (G.LINE, 1, [1, 2])], {"b": (1, 1)}), "c.msh")
    with pytest.raises(ModelError, match="turns by 90°.*weld"):
        add_mesh(Model(3), "fp_beam3d_24", corner, b=.1, h=.1, E=1.0, nu=.3, rho=1.0)
    branch = _write(tmp_path, G.msh22(pts, [(G.LINE, 1, [0, 1]), (G.LINE, 1, [1, 2]), (G.LINE, 1, [1, 3])],
                                      {"b": (1, 1)}), "b.msh")
    with pytest.raises(ModelError, match="unbranched"):
        add_mesh(Model(3), "fp_beam3d_24", branch, b=.1, h=.1, E=1.0, nu=.3, rho=1.0)


def test_add_mesh_is_public():
    assert ancfgen.add_mesh is add_mesh and ancfgen.read_gmsh is read_gmsh


def test_a_physical_point_off_the_mesh_is_named_as_such(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 0]], float)
    f = _write(tmp_path, G.msh22(pts, [(G.QUAD, 1, [0, 1, 2, 3]), (G.POINT, 2, [4])], {"s": (2, 1), "far": (0, 2)}))
    m = Model(3)
    mesh = add_mesh(m, "fp_shell_48_ans_eas", f, **SHELL)
    with pytest.raises(ModelError, match="'far'.*no point on the mesh"):
        clamp(m, mesh, "far")
