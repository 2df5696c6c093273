"""Post-processing: sampled positions interpolate the nodes, VTK files read back, plots are written;
for beams, rectangular plates and triangles (sampled on the reference triangle, VTK triangle cells)."""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.element import load_element
from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.mesh import add_beam_arc, add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_plate_rectangle
from ancfgen.runtime.post import beam_polyline, reference_cells, reference_points, sample_mesh, sample_positions
from ancfgen.runtime.trimesh import add_triangle_mesh, structured_triangulation


def arc_system(n=6, m=2):
    model = Model(m)
    center = (0.0,) * m
    add_beam_arc(model, "planar_beam" if m == 2 else "spatial_cable", n, center, 2.0, 0.0, np.pi / 2,
                 EA=1e6, EI=1.0, rhoA=1.0)
    return model.build()


@pytest.mark.parametrize("m", [2, 3])
def test_sampled_positions_hit_the_nodes_and_stay_near_the_circle(m):
    s = arc_system(8, m)
    r = sample_positions(s, s.q0, 5)
    nodes = s.node_positions(s.q0)
    np.testing.assert_allclose(r[:, 0], nodes[:-1], atol=1e-14)
    np.testing.assert_allclose(r[:, -1], nodes[1:], atol=1e-14)
    # cubic Hermite interpolation of a circle with exact end slopes: radial error ∝ (Δφ)⁴
    radius = np.linalg.norm(r, axis=-1)
    assert np.max(np.abs(radius - 2.0)) < 2.0 * (np.pi / 2 / 8) ** 4
    assert beam_polyline(s, s.q0, 5).shape == (8 * 4 + 1, m)


def test_vtu_round_trip(tmp_path):
    meshio = pytest.importorskip("meshio")
    from ancfgen.runtime.vtk import write_vtu
    s = arc_system(4)
    q = s.q0.copy()
    q[s.index(4, "r", 1)] += 0.1
    path = write_vtu(s, q, tmp_path / "arc.vtu", points=5)
    mesh = meshio.read(path)
    assert mesh.points.shape == (4 * 5, 3)
    assert mesh.cells_dict["line"].shape == (4 * 4, 2)
    disp = mesh.point_data["displacement"]
    assert disp[-1, 1] == pytest.approx(0.1) and np.allclose(disp[0], 0.0)


def test_plots_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    from ancfgen.runtime import plot
    from ancfgen.runtime.eigen import natural_frequencies
    model = Model(2)
    beam = add_beam_line(model, "planar_beam", 4, (0, 0), (1, 0), EA=1e6, EI=1.0, rhoA=1.0)
    model.clamp(beam.first)
    s = model.build()
    modes = natural_frequencies(s, 3)
    files = [plot.deformed_shapes(s, [s.q0 + 0.1 * modes.shapes[:, 0]], ["mode 1"], tmp_path / "a.png"),
             plot.mode_shapes(s, modes, tmp_path / "b.png", 3),
             plot.time_history(np.arange(3.0), {"x": np.arange(3.0)}, tmp_path / "c.png")]
    for f in files:
        assert f.stat().st_size > 1000


# --------------------------------------------------------------------------- plates and triangles
# Independent references below: exact polynomial fields (the triangles reproduce every quadratic,
# the rectangles every bilinear field), barycentric coordinates and areas computed here with numpy
# from the mesh points, never from the post-processing module's own reference points.

TRIANGLES = ["specht_triangle", "morley_triangle"]
PLATE = dict(E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
# a tilted reference plane: the plate's material x, y are not the global x, y
ORIGIN = np.array([0.3, -0.2, 0.5])
E1 = np.array([np.cos(0.4), np.sin(0.4), 0.0])
E2 = np.array([-np.sin(0.4) * np.cos(0.7), np.cos(0.4) * np.cos(0.7), np.sin(0.7)])


def triangle_system(name, nx=3, ny=2, pattern="crossed", seed=3):
    """An irregular triangle mesh (interior points moved) on a tilted plane, some triangles clockwise."""
    pts, tri = structured_triangulation(nx, ny, 1.2, 0.8, pattern)
    rng = np.random.default_rng(seed)
    inner = (pts[:, 0] > 1e-9) & (pts[:, 0] < 1.2 - 1e-9) & (pts[:, 1] > 1e-9) & (pts[:, 1] < 0.8 - 1e-9)
    pts[inner] += rng.uniform(-0.06, 0.06, (int(inner.sum()), 2))
    tri[::3] = tri[::3][:, [0, 2, 1]]  # clockwise input: add_triangle_mesh re-orders these
    model = Model(3)
    mesh = add_triangle_mesh(model, name, pts, tri, origin=ORIGIN, e1=E1, e2=E2, **PLATE)
    return model, mesh, model.build()


def barycentric(mesh, XY):
    """(n_el, npts, 3) area coordinates of material points XY (n_el, npts, 2) in each element's triangle."""
    P = mesh.points[mesh.triangles]  # (n_el, 3, 2), counter-clockwise
    T = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=-1)  # columns: edges from vertex 1
    L23 = np.linalg.solve(T[:, None], (XY - P[:, None, 0])[..., None])[..., 0]
    return np.concatenate([1 - L23.sum(-1, keepdims=True), L23], axis=-1)


def material_xy(r):
    """Material coordinates of points r on the reference plane origin + x e1 + y e2."""
    d = r - ORIGIN
    assert np.allclose(d @ np.cross(E1, E2), 0.0, atol=1e-13)  # on the plane
    return np.stack([d @ E1, d @ E2], axis=-1)


def set_field(system, mesh, field, grad):
    """The ANCF coordinates of r = field(x, y): vertex r, r_x, r_y (Specht) and Morley's mid-side r_n
    = ∇r · ν along the edge's global normal ν. Morley's mid-side r (bookkeeping only, not an element
    coordinate) is set to NaN: a position read from it would poison the samples."""
    q = system.q0.copy()
    for p, node in enumerate(mesh.vertex_nodes):
        x, y = mesh.points[p]
        rx, ry = grad(x, y)
        for vec, val in (("r", field(x, y)), ("r_x", rx), ("r_y", ry)):
            if vec in system.model.node_vectors[node]:
                q[[system.index(node, vec, c) for c in range(3)]] = val
    for e, node in enumerate(mesh.edge_nodes):
        if node < 0:
            continue
        mid = mesh.points[mesh.edges[e]].mean(axis=0)
        nu = mesh.edge_normal(e)
        rx, ry = grad(*mid)
        q[[system.index(int(node), "r_n", c) for c in range(3)]] = nu[0] * rx + nu[1] * ry
        q[[system.index(int(node), "r", c) for c in range(3)]] = np.nan
    return q


def lattice(k):
    """The (L2, L3) lattice of k points per edge, as a sorted array of integer pairs × (k − 1)."""
    return np.array(sorted((i, j) for j in range(k) for i in range(k - j)))


@pytest.mark.parametrize("name", TRIANGLES)
@pytest.mark.parametrize("k", [2, 3, 5])
def test_triangle_samples_lie_on_the_reference_lattice_inside_each_triangle(name, k):
    model, mesh, s = triangle_system(name)
    assert mesh.reoriented  # the clockwise input was re-ordered, so the vertex order is not the input's
    r0 = sample_positions(s, s.q0, k)
    assert r0.shape == (len(mesh.triangles), k * (k + 1) // 2, 3)
    L = barycentric(mesh, material_xy(r0))
    assert L.min() > -1e-12  # inside (or on the boundary of) its own triangle
    for e in range(len(mesh.triangles)):  # exactly the lattice, each point once
        got = np.array(sorted(map(tuple, np.rint(L[e, :, 1:] * (k - 1)).astype(int))))
        np.testing.assert_array_equal(got, lattice(k))
        np.testing.assert_allclose(L[e, :, 1:] * (k - 1), np.rint(L[e, :, 1:] * (k - 1)), atol=1e-10)


@pytest.mark.parametrize("name", TRIANGLES)
def test_triangle_samples_of_a_quadratic_field_are_exact(name):
    """A rigid rotation + stretch in the plane and a quadratic out-of-plane bulge: both triangles
    reproduce quadratics, so the samples equal the field at the sample points (which come from the
    reference-state sampling); Morley's mid-side r is NaN and must not be read."""
    model, mesh, s = triangle_system(name)
    R = np.linalg.qr(np.random.default_rng(5).standard_normal((3, 3)))[0]
    A = R @ np.array([[1.3, 0.2], [-0.1, 0.8], [0.0, 0.0]])  # affine part, then rotated
    c, nrm = np.array([0.4, -1.0, 2.0]), R[:, 2]
    a, b, d = 0.7, -0.4, 0.25

    def field(x, y):
        return c + A @ np.array([x, y]) + nrm * (a * x * x + b * x * y + d * y * y)

    def grad(x, y):
        return A[:, 0] + nrm * (2 * a * x + b * y), A[:, 1] + nrm * (b * x + 2 * d * y)

    q = set_field(s, mesh, field, grad)
    assert np.isnan(q).any() == (name == "morley_triangle")
    XY = material_xy(sample_positions(s, s.q0, 4))
    r = sample_positions(s, q, 4)
    exact = np.array([[field(x, y) for x, y in pts] for pts in XY])
    np.testing.assert_allclose(r, exact, atol=1e-13)


def test_rectangle_samples_are_the_reference_grid_xi_fastest():
    model = Model(3)
    add_plate_rectangle(model, "bfs_plate", 3, 2, 1.2, 0.8, origin=ORIGIN, e1=E1, e2=E2, **PLATE)
    s = model.build()
    k = 4
    XY = material_xy(sample_positions(s, s.q0, k))
    t = np.linspace(0.0, 1.0, k)
    for e, (i, j) in enumerate((i, j) for j in range(2) for i in range(3)):  # elements row by row
        gx, gy = np.meshgrid((i + t) * 0.4, (j + t) * 0.4)  # ξ (x) runs fastest
        np.testing.assert_allclose(XY[e], np.column_stack([gx.ravel(), gy.ravel()]), atol=1e-14)


def test_reference_cells_tile_the_reference_domains():
    tri, rect = load_element("specht_triangle"), load_element("acm_plate")
    for k in (2, 3, 6):
        kind, cells = reference_cells(tri, k)
        xi = reference_points(tri, k)
        v = xi[cells]
        area = 0.5 * ((v[:, 1, 0] - v[:, 0, 0]) * (v[:, 2, 1] - v[:, 0, 1])
                      - (v[:, 1, 1] - v[:, 0, 1]) * (v[:, 2, 0] - v[:, 0, 0]))
        assert kind == "triangle" and len(cells) == (k - 1) ** 2
        np.testing.assert_allclose(area, 0.5 / (k - 1) ** 2)  # equal, counter-clockwise, summing to ½
        assert np.all(xi >= 0) and np.all(xi.sum(axis=1) <= 1 + 1e-15)
        assert len(np.unique(cells)) == len(xi)  # every sample point is a vertex of some cell
        kind, cells = reference_cells(rect, k)
        assert kind == "quad" and len(cells) == (k - 1) ** 2


def _polygon_areas(P, cells):
    """Areas of planar polygons (3D points) by the vector shoelace formula."""
    v = P[cells]
    return 0.5 * np.linalg.norm(sum(np.cross(v[:, i], v[:, (i + 1) % v.shape[1]]) for i in range(v.shape[1])), axis=1)


@pytest.mark.parametrize("name", TRIANGLES)
def test_triangle_vtu_cells_counts_areas_and_displacement(tmp_path, name):
    meshio = pytest.importorskip("meshio")
    from ancfgen.runtime.vtk import write_vtu
    model, mesh, s = triangle_system(name)
    F = np.array([[1.2, 0.3], [0.1, 0.9]])  # in-plane affine stretch, det 1.05
    c = np.array([0.05, -0.02, 0.01])

    def field(x, y):
        u = F @ np.array([x, y])
        return ORIGIN + c + u[0] * E1 + u[1] * E2

    q = set_field(s, mesh, field, lambda x, y: (F[0, 0] * E1 + F[1, 0] * E2, F[0, 1] * E1 + F[1, 1] * E2))
    k, n_el = 5, len(mesh.triangles)
    out = meshio.read(write_vtu(s, q, tmp_path / f"{name}.vtu", points=k))
    assert set(out.cells_dict) == {"triangle"}
    cells = out.cells_dict["triangle"]
    assert cells.shape == (n_el * (k - 1) ** 2, 3) and out.points.shape == (n_el * k * (k + 1) // 2, 3)
    P = mesh.points[mesh.triangles]
    d1, d2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    mesh_area = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]).sum()
    assert mesh_area == pytest.approx(1.2 * 0.8, rel=1e-12)
    assert _polygon_areas(out.points, cells).sum() == pytest.approx(np.linalg.det(F) * mesh_area, rel=1e-12)
    # counter-clockwise about the deformed normal F-image of e1 × e2 (= e1 × e2, det F > 0)
    v = out.points[cells]
    assert np.all(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]) @ np.cross(E1, E2) > 0)
    XY = material_xy(out.points - out.point_data["displacement"])  # reference positions of the points
    exact = np.array([field(x, y) for x, y in XY])
    np.testing.assert_allclose(out.points, exact, atol=1e-13)


def test_vtu_mixes_beam_lines_rectangle_quads_and_triangles(tmp_path):
    meshio = pytest.importorskip("meshio")
    from ancfgen.runtime.vtk import write_vtu
    model = Model(3)
    add_beam_line(model, "spatial_cable", 3, (0, 0, 1), (1, 0, 1), EA=1e6, EI=1.0, rhoA=1.0)
    add_plate_rectangle(model, "acm_plate", 2, 2, 1.0, 1.0, **PLATE)
    pts, tri = structured_triangulation(2, 1, 1.0, 0.5, "right", origin=(2.0, 0.0))
    add_triangle_mesh(model, "morley_triangle", pts, tri, **PLATE)
    s = model.build()
    k = 3
    out = meshio.read(write_vtu(s, s.q0, tmp_path / "mixed.vtu", points=k))
    cd = out.cells_dict
    assert {t: len(c) for t, c in cd.items()} == {"line": 3 * (k - 1), "quad": 4 * (k - 1) ** 2,
                                                  "triangle": 4 * (k - 1) ** 2}
    assert len(out.points) == 3 * k + 4 * k * k + 4 * k * (k + 1) // 2
    # each block's cells point at its own set's samples: beam at z = 1, plate in [0, 1]², triangles x ≥ 2
    np.testing.assert_allclose(out.points[cd["line"]][..., 2], 1.0)
    q_pts = out.points[cd["quad"]]
    assert np.all((q_pts[..., :2] >= -1e-14) & (q_pts[..., :2] <= 1 + 1e-14)) and np.allclose(q_pts[..., 2], 0)
    assert np.all(out.points[cd["triangle"]][..., 0] >= 2.0 - 1e-14)
    assert _polygon_areas(out.points, cd["quad"]).sum() == pytest.approx(1.0, rel=1e-12)
    assert _polygon_areas(out.points, cd["triangle"]).sum() == pytest.approx(0.5, rel=1e-12)


def test_sample_mesh_cells_are_per_element():
    model, mesh, s = triangle_system("specht_triangle", 1, 1, "right")
    r, kind, cells = sample_mesh(s, s.q0, 3)
    assert kind == "triangle" and r.shape == (2 * 6, 3) and cells.shape == (2 * 4, 3)
    assert cells[:4].max() < 6 <= cells[4:].min()  # element 0's cells use its own six samples only


def test_plate_surface_plots_triangles_and_rectangles(tmp_path):
    pytest.importorskip("matplotlib")
    from ancfgen.runtime import plot
    for name in TRIANGLES:
        model, mesh, s = triangle_system(name)
        q = s.q0.copy()
        q[[s.index(int(n), "r", 2) for n in mesh.vertex_nodes]] += 0.01
        assert plot.plate_surface(s, q, tmp_path / f"{name}.png", name, scale=3.0).stat().st_size > 1000
    model = Model(3)
    add_plate_rectangle(model, "acm_plate", 2, 2, 1.0, 1.0, **PLATE)
    s = model.build()
    assert plot.plate_surface(s, s.q0, tmp_path / "rect.png").stat().st_size > 1000


def test_output_refuses_bad_requests(tmp_path):
    from ancfgen.runtime import plot
    model, mesh, s = triangle_system("morley_triangle", 1, 1, "right")
    with pytest.raises(ModelError, match="not a beam set"):
        beam_polyline(s, s.q0)
    with pytest.raises(ModelError, match="points"):
        sample_positions(s, s.q0, 1)
    with pytest.raises(ModelError, match="points"):
        sample_positions(s, s.q0, 2.5)
    with pytest.raises(ModelError, match="shape"):
        sample_positions(s, s.q0[:-1])
    with pytest.raises(ModelError, match="element sets"):
        sample_positions(s, s.q0, 3, set_index=1)
    pytest.importorskip("matplotlib")
    with pytest.raises(ModelError, match="no beam set"):
        plot.deformed_shapes(s, [s.q0], ["q0"], tmp_path / "x.png")
    beams = arc_system(3)
    with pytest.raises(ModelError, match="not a plate set"):
        plot.plate_surface(beams, beams.q0, tmp_path / "y.png")


class _FakeElement:
    def __init__(self, domain, dim=2):
        self.name, self.dim, self.manifest = "fake", dim, {"prototype": {"domain": domain}}


def test_reference_domain_names():
    from ancfgen.runtime.errors import AncfgenError
    from ancfgen.runtime.post import reference_domain
    assert reference_domain(load_element("specht_triangle")) == "triangle"
    assert reference_domain(load_element("bfs_plate")) == "rectangle"
    assert reference_domain(load_element("planar_beam")) == "interval"
    # a macro-element on a rectangle keeps the rectangle's (ξ, η) = (x/a, y/b)
    assert reference_domain(_FakeElement("CompositeRectangle(a=a, b=b; sub-triangles ...)")) == "rectangle"
    with pytest.raises(AncfgenError, match="reference domains"):
        reference_domain(_FakeElement("Hexagon(r=r)"))
    with pytest.raises(AncfgenError, match="does not match"):
        reference_domain(_FakeElement("Interval(L=L)", dim=2))
