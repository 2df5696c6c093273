"""Boundary conditions and loads on any mesh of ``meshes.base``, dispatching on its family.

**Clamp** has one meaning everywhere: fix the position r and every slope that the clamped boundary
determines, at their reference values. At a point (a beam end, ``Model.clamp(node)``) that is r and
the first-order slopes r_x, r_y, r_z, r_n and the director d; along an edge also the slopes'
derivative along the edge (a BFS plate's r_xy = ∂r_x/∂y on x = const). Derivatives across the
boundary (a C² beam's r_xx) stay free: they carry the clamping moment. Hence

- beams, fully parameterised beams: ``Model.clamp`` of the end node (r, r_x; the section r_y, r_z);
- plates, shells (rectangle grids): every vector of the edge's nodes (r, r_x, r_y, r_xy; r_z);
- triangle meshes: every vector of the edge's vertices (r, r_x, r_y) and Morley's mid-side r_n.

**Support** (simple support) fixes r and the slopes *along* the boundary, leaving those across it
free: a beam end is a hinge (r); a plate or triangle edge fixes r and the tangential slope r_t; a
shell edge also the tangential component of its director (a hard support). ``components`` limits
the fixed components, e.g. (2,) for a roller.

**Loads**: ``add_edge_load`` (per unit length along a surface's edge), ``add_line_load`` (per unit
length along a beam), ``add_surface_load`` (per unit area of a surface), ``add_torque`` (a couple
about the axis of a 3-D fully parameterised beam, at an end or per unit length). Body elements
(fully parameterised beams, shells) take loads per unit volume in ``Model.add_distributed_load``;
these functions convert, so the same call means the same load on every family.

Where a condition or load has no meaning for a family, a ModelError says so and what to use.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..errors import ModelError
from ..model.model import Model
from ..system.validate import show
from . import gmsh, grids, triangles
from .base import BEAM, BODY_BEAM, SHELL, Ends, Grid, Mesh
from .gmsh import GmshSurface
from .body_beams import add_distributed_torque, add_tip_torque
from .triangles import TriMesh

Where = str | Sequence[int] | Callable


def _mesh(mesh, what: str) -> Mesh:
    if not isinstance(mesh, Mesh):
        raise ModelError(f"{what}: {show(mesh) if not hasattr(mesh, '__dict__') else type(mesh).__name__} is not a "
                         "mesh from the mesh helpers (add_beam_line, add_plate_rectangle, add_body_plate_grid, …)")
    return mesh


def _name(mesh: Mesh) -> str:
    return f"{mesh.elements.element.name} ({mesh.family or 'custom'})"


def _edges(mesh: TriMesh, where: Where) -> list[int]:
    """The edges of a triangle mesh's boundary: a name, a list of edges, or ``where(x, y)``."""
    if isinstance(where, str):
        return mesh.edge_ids(where)
    if callable(where):
        return mesh.boundary_edges(where)
    try:
        edges = [int(e) for e in where]
    except TypeError:
        raise ModelError(f"boundary {show(where)} of a triangle mesh must be a name {mesh.boundary_names}, a list "
                         "of edges or a function where(x, y)") from None
    if edges and (min(edges) < 0 or max(edges) >= len(mesh.edges)):
        raise ModelError(f"edges {show(edges)} outside 0..{len(mesh.edges) - 1}")
    return edges


def _end(mesh: Ends, where, what: str) -> int:
    return _ends(mesh, where, what)[0]


def _ends(mesh: Ends, where, what: str) -> list[int]:
    """The nodes of a beam's boundary: an end, or a physical group of a Gmsh beam (several points)."""
    if not isinstance(where, str) or where not in mesh.boundary_names:
        raise ModelError(f"{what} on the beam {_name(mesh)}: a beam's boundary is its ends {mesh.boundary_names}, "
                         f"got {show(where)}")
    return mesh.boundary(where)


def clamp(model: Model, mesh: Mesh, where: Where) -> None:
    """Clamp a boundary of ``mesh`` (a beam end, a plate, shell or triangle edge): fix r and every
    slope the boundary determines (module docstring)."""
    mesh = _mesh(mesh, "clamp")
    if isinstance(mesh, Ends):
        for node in _ends(mesh, where, "clamp"):
            model.clamp(node)
    elif isinstance(mesh, GmshSurface):
        gmsh.clamp(model, mesh, where)
    elif isinstance(mesh, Grid):
        grids.clamp(model, mesh, where)
    elif isinstance(mesh, TriMesh):
        triangles.clamp_edges(model, mesh, _edges(mesh, where))
    else:
        for node in mesh.boundary(where):
            model.clamp(node)


def support(model: Model, mesh: Mesh, where: Where, components: Sequence[int] | None = None) -> None:
    """Simply support a boundary: r and the slopes along it fixed (in ``components``), those across it
    free. A beam end becomes a hinge (r only)."""
    mesh = _mesh(mesh, "support")
    comps = tuple(range(model.m)) if components is None else tuple(components)
    if isinstance(mesh, Ends):
        for node in _ends(mesh, where, "support"):
            model.fix(node, "r", comps)
    elif isinstance(mesh, GmshSurface):
        gmsh.support(model, mesh, where, comps)
    elif isinstance(mesh, Grid):
        grids.support(model, mesh, where, comps)
    elif isinstance(mesh, TriMesh):
        triangles.support_edges(model, mesh, _edges(mesh, where), comps)
    else:
        raise ModelError(f"support: no simple support is defined for the custom mesh {_name(mesh)}; fix its "
                         "coordinates with Model.fix")


def add_edge_load(model: Model, mesh: Mesh, where: Where, p: Sequence[float], points: int = 4) -> None:
    """A dead line load p (force per unit reference length) along an edge of a plate, shell or triangle
    mesh, as consistent nodal loads Q_i = ∫_edge s_i dℓ ⊗ p."""
    mesh = _mesh(mesh, "add_edge_load")
    if isinstance(mesh, Ends):
        raise ModelError(f"add_edge_load: the beam {_name(mesh)} has no edges, its ends are points; load an end with "
                         "Model.add_nodal_force(mesh.end('last'), force), or the span with add_line_load")
    if isinstance(mesh, GmshSurface):
        gmsh.add_edge_load(model, mesh, where, p, points)
    elif isinstance(mesh, Grid):
        grids.add_edge_load(model, mesh, where, p, points)
    elif isinstance(mesh, TriMesh):
        triangles.add_edge_load(model, mesh, _edges(mesh, where), p, points)
    else:
        raise ModelError(f"add_edge_load: no edges are known on the custom mesh {_name(mesh)}; apply the consistent "
                         "loads with Model.add_element_forces")


def _volume_per_reference(mesh: Mesh) -> np.ndarray:
    """Per element, volume / reference measure (a body beam's section area, a shell's thickness):
    the body kernels take loads per unit volume. V_e = ∫ Σ s_r dV is the load on the position
    coordinates of a unit p (the position shape functions sum to 1, rigid translation)."""
    es = mesh.elements
    el = es.element
    unit = np.zeros((es.n, el.m))
    unit[:, 0] = 1.0
    Q = el.distributed_load(es.par, unit)
    rows = [el.local_index[(i, "r", 0)] for i in range(el.n_nodes) if "r" in el.node_dofs[i]]
    volume = Q[:, rows].sum(axis=1)
    par = {p: es.par[:, k] for k, p in enumerate(el.params)}
    measure = par["L"] if "L" in par else par["a"] * par["b"]
    return volume / measure


def _per_volume(model: Model, mesh: Mesh, p) -> np.ndarray:
    """p per unit reference length or area (m components, or one row per element) → per unit volume."""
    try:
        rows = np.broadcast_to(np.asarray(p, float), (mesh.elements.n, model.m))
    except (TypeError, ValueError):
        raise ModelError(f"load {show(p)} must be {model.m} components or one row of them per element") from None
    return rows / _volume_per_reference(mesh)[:, None]


def add_line_load(model: Model, mesh: Mesh, p: Sequence[float]) -> None:
    """A dead load p per unit reference length along every element of a beam (centre-line or fully
    parameterised: then p / A per unit volume, A the section area)."""
    mesh = _mesh(mesh, "add_line_load")
    if not isinstance(mesh, Ends):
        raise ModelError(f"add_line_load: {_name(mesh)} is a surface; load it per unit area with add_surface_load, "
                         "or along an edge with add_edge_load")
    model.add_distributed_load(mesh.elements, _per_volume(model, mesh, p) if mesh.family == BODY_BEAM else p)


def add_surface_load(model: Model, mesh: Mesh, p: Sequence[float]) -> None:
    """A dead load p per unit reference area on every element of a plate, shell (p / h per unit
    volume) or triangle mesh, e.g. a pressure (0, 0, −q)."""
    mesh = _mesh(mesh, "add_surface_load")
    if isinstance(mesh, Ends):
        raise ModelError(f"add_surface_load: the beam {_name(mesh)} is a line; load it per unit length with "
                         "add_line_load")
    model.add_distributed_load(mesh.elements, _per_volume(model, mesh, p) if mesh.family == SHELL else p)


def add_torque(model: Model, mesh: Mesh, torque: float, where: str | None = None) -> None:
    """A dead couple about the axis of a straight 3-D fully parameterised beam: at an end ('first',
    'last'; ``add_tip_torque``) or, with ``where=None``, per unit length along it
    (``add_distributed_torque``). The section sides b, h come from the elements."""
    mesh = _mesh(mesh, "add_torque")
    fam = mesh.family
    if fam == BEAM:
        raise ModelError(f"add_torque: {_name(mesh)} has no cross-section (its nodes carry r and a slope only), so a "
                         "couple about its axis does no work; use a fully parameterised beam (add_body_beam_line with "
                         "fp_beam3d_*)")
    if not isinstance(mesh, Ends) or fam != BODY_BEAM:
        raise ModelError(f"add_torque: a couple about a beam axis is for fully parameterised beams; {_name(mesh)} is not "
                         "one (load a surface with add_edge_load or add_surface_load)")
    if where is None:
        add_distributed_torque(model, mesh, torque)
        return
    node = _end(mesh, where, "add_torque")
    es = mesh.elements
    e = int(np.flatnonzero((es.connectivity == node).any(axis=1))[0])
    names = es.element.params
    add_tip_torque(model, node, torque, float(es.par[e, names.index("b")]), float(es.par[e, names.index("h")]))
