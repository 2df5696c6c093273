"""Edge conditions and edge loads on rectangle grids: Kirchhoff plates (``add_plate_rectangle``) and
shells (``add_body_plate_grid``) alike, per edge 'left' (x = 0), 'right' (x = W), 'bottom' (y = 0),
'top' (y = H).

- clamp: every vector of the edge's nodes keeps its reference value. Along a clamped edge r, the
  tangential slope r_t, the normal slope r_n and their tangential derivative r_xy are determined;
  a shell's director r_z is its normal slope through the thickness, determined as well.
- support (simple support): r and the tangential slope r_t fixed in ``components``; r_n and r_xy stay
  free, also at corners, where fixing r_xy would over-constrain. On a shell also the tangential
  component of the director r_z (a hard support: the director turns about the edge only, as a
  Kirchhoff plate's normal does).
- edge load: Q_i = ∫_edge s_i dℓ ⊗ p on the mid-surface (a shell's ζ = ½).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import ModelError
from ..model.model import Model
from ..system.validate import show
from .base import SHELL, Grid

_TANGENT = {"left": "r_y", "right": "r_y", "bottom": "r_x", "top": "r_x"}
# the element edge lying on each plate edge, as (fixed reference coordinate index, value)
_ELEMENT_EDGE = {"left": (0, 0.0), "right": (0, 1.0), "bottom": (1, 0.0), "top": (1, 1.0)}


def _grid(mesh, what: str) -> Grid:
    if not isinstance(mesh, Grid):
        raise ModelError(f"{what}: {type(mesh).__name__} is not a rectangle grid (add_plate_rectangle, "
                         "add_body_plate_grid); use runtime.meshes.conditions, which takes every mesh")
    return mesh


def clamp(model: Model, mesh: Grid, edge: str) -> None:
    """Clamp an edge: r and every slope vector of its nodes keep their reference values."""
    for node in _grid(mesh, "clamp").edge(edge):
        for vec in model.node_vectors[node]:
            model.fix(node, vec)


def support(model: Model, mesh: Grid, edge: str, components: Sequence[int] = (0, 1, 2)) -> None:
    """Simply support an edge: r and r_t in ``components``; on a shell also the director's r_t component."""
    nodes = _grid(mesh, "support").edge(edge)
    shell = mesh.family == SHELL
    if shell:
        t = mesh.e1 if _TANGENT[edge] == "r_x" else mesh.e2
        along = int(np.argmax(np.abs(t)))
        if abs(abs(t[along]) - 1) > 1e-12:
            raise ModelError("support on a shell needs a grid along the global axes (add_body_plate_grid's)")
    for node in nodes:
        model.fix(node, "r", components)
        model.fix(node, _TANGENT[edge], components)
        if shell:
            model.fix(node, "r_z", [along])


def add_edge_load(model: Model, mesh: Grid, edge: str, p: Sequence[float], points: int = 4) -> None:
    """Consistent nodal loads of a dead line load p (per unit reference length) along an edge."""
    mesh = _grid(mesh, "add_edge_load")
    mesh._check_side(edge)
    p = np.asarray(p, float)
    if p.shape != (model.m,) or not np.all(np.isfinite(p)):
        raise ModelError(f"edge load {show(p)} must be {model.m} finite components")
    es = mesh.elements
    el = es.element
    fixed_dir, value = _ELEMENT_EDGE[edge]
    t, wts = np.polynomial.legendre.leggauss(points)
    t, wts = 0.5 * (t + 1), 0.5 * wts
    xi = np.full((points, el.dim), 0.5)  # a shell's ζ = ½ is its mid-surface
    xi[:, fixed_dir] = value
    xi[:, 1 - fixed_dir] = t
    length_param = el.params.index("b" if fixed_dir == 0 else "a")
    Q = np.zeros((es.n, el.ndof))
    for e in mesh.edge_elements(edge):
        S = el.shape(xi, es.par[e])
        integral = (wts[:, None] * S).sum(axis=0) * es.par[e, length_param]
        Q[e] = np.kron(integral, p)
    model.add_element_forces(es, Q)
