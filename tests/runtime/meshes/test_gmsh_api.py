"""Meshes made by Gmsh itself (its Python API, ``pip install gmsh``; skipped without it), written in both MSH
formats: a transfinite, recombined rectangle and a meshed line give the structured helpers' solutions
(add_body_plate_grid, add_body_beam_line) with the physical groups as names. Gmsh places its transfinite points
by its own interpolation, up to 3e-12 off i·a (measured on the 6 × 4 rectangle), and the solution moves by as
much relatively (5e-12); hence 1e-10 here, where the hand-written files of test_gmsh.py (points written as i·a) agree to 1e-12."""
from __future__ import annotations

import pytest

from ancfgen import Model, add_body_beam_line, add_body_plate_grid, add_mesh, clamp, support
from ancfgen.runtime.meshes.conditions import add_edge_load, add_surface_load

from test_gmsh import SHELL, _same, _solve

gmsh = pytest.importorskip("gmsh")


def _write(path, version: float, build) -> None:
    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.model.add("m")
        build(gmsh.model)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def _rectangle(nx: int, ny: int, w: float, h: float):
    def build(model):
        geo = model.geo
        p = [geo.addPoint(x, y, 0.0) for x, y in ((0, 0), (w, 0), (w, h), (0, h))]
        lines = [geo.addLine(p[k], p[(k + 1) % 4]) for k in range(4)]  # bottom, right, top, left
        loop = geo.addCurveLoop(lines)
        surf = geo.addPlaneSurface([loop])
        for c, n in zip(lines, (nx, ny, nx, ny)):
            geo.mesh.setTransfiniteCurve(c, n + 1)
        geo.mesh.setTransfiniteSurface(surf)
        geo.mesh.setRecombine(2, surf)
        geo.synchronize()
        for name, c in zip(("bottom", "right", "top", "left"), lines):
            model.setPhysicalName(1, model.addPhysicalGroup(1, [c]), name)
        model.setPhysicalName(2, model.addPhysicalGroup(2, [surf]), "plate")
        model.mesh.generate(2)
    return build


@pytest.mark.parametrize("version", [4.1, 2.2])
def test_a_gmsh_rectangle_equals_add_body_plate_grid(tmp_path, version):
    path = tmp_path / "rect.msh"
    _write(path, version, _rectangle(6, 4, 1.5, 1.0))
    results = []
    for build in ("grid", "gmsh"):
        m = Model(3)
        mesh = (add_body_plate_grid(m, "fp_shell_48_ans_eas", 6, 4, 1.5, 1.0, **SHELL) if build == "grid"
                else add_mesh(m, "fp_shell_48_ans_eas", path, **SHELL))
        clamp(m, mesh, "left")
        support(m, mesh, "right")
        add_surface_load(m, mesh, (0.0, 0.0, -1.0))
        add_edge_load(m, mesh, "top", (0.0, 0.0, -0.5))
        results.append((m, mesh.node_set("all"), _solve(m, load_steps=2)))
    _same(*results[0], *results[1], tol=1e-10)


@pytest.mark.parametrize("version", [4.1, 2.2])
def test_a_gmsh_line_equals_add_body_beam_line(tmp_path, version):
    def build(model):
        geo = model.geo
        a, b = geo.addPoint(0, 0, 0), geo.addPoint(1.0, 0.5, 0.25)
        c = geo.addLine(a, b)
        geo.mesh.setTransfiniteCurve(c, 9)
        geo.synchronize()
        model.setPhysicalName(0, model.addPhysicalGroup(0, [a]), "clamped")
        model.setPhysicalName(0, model.addPhysicalGroup(0, [b]), "tip")
        model.setPhysicalName(1, model.addPhysicalGroup(1, [c]), "beam")
        model.mesh.generate(1)

    path = tmp_path / "line.msh"
    _write(path, version, build)
    sec = dict(b=0.05, h=0.1, E=2.0e9, nu=0.3, rho=1000.0)
    results = []
    for kind in ("line", "gmsh"):
        m = Model(3)
        mesh = (add_body_beam_line(m, "fp_beam3d_24", 8, (0, 0, 0), (1.0, 0.5, 0.25), **sec) if kind == "line"
                else add_mesh(m, "fp_beam3d_24", path, **sec))
        clamp(m, mesh, "first" if kind == "line" else "clamped")
        tip = mesh.last if kind == "line" else mesh.node_set("tip")[0]
        m.add_nodal_force(tip, (0.0, 0.0, -300.0))
        results.append((m, mesh.node_set("all"), _solve(m, load_steps=2)))
    _same(*results[0], *results[1], tol=1e-10)
