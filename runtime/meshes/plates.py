"""Plates: structured rectangular meshes, edge conditions and edge loads.

The flat stress-free reference lies in a plane with material coordinates x, y along the plate's
sides: r = origin + x e1 + y e2, r_x = e1, r_y = e2, r_xy = 0 (and any higher slope 0).

Edge conditions, per edge ('left' x = 0, 'right' x = W, 'bottom' y = 0, 'top' y = H):
- clamped: r and every slope of the edge's nodes fixed (along a clamped edge r_t, r_n and their
  tangential derivative r_xy are all determined);
- simply supported: r and the tangential slope r_t fixed (optionally only some components, e.g.
  (2,) for a roller that leaves the in-plane motion free); r_xy stays free, also at corners, where
  fixing it would over-constrain;
- free: nothing.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..system.validate import show
from ..errors import ModelError
from ..model.model import ElementSet, Model

EDGES = ("left", "right", "bottom", "top")
_TANGENT = {"left": "r_y", "right": "r_y", "bottom": "r_x", "top": "r_x"}
# the element edge lying on each plate edge, as (fixed reference coordinate index, value)
_ELEMENT_EDGE = {"left": (0, 0.0), "right": (0, 1.0), "bottom": (1, 0.0), "top": (1, 1.0)}


@dataclass
class PlateMesh:
    grid: np.ndarray  # (ny + 1, nx + 1) node indices; grid[j, i] at x = i·a, y = j·b
    elements: ElementSet
    element_grid: np.ndarray  # (ny, nx) element indices within the set
    width: float
    height: float
    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray

    @property
    def nx(self) -> int:
        return self.grid.shape[1] - 1

    @property
    def ny(self) -> int:
        return self.grid.shape[0] - 1

    def edge(self, name: str) -> list[int]:
        """Nodes of an edge, in increasing x or y."""
        if name not in EDGES:
            raise ModelError(f"unknown plate edge {show(name)}; edges are {EDGES}")
        g = self.grid
        return [int(k) for k in {"left": g[:, 0], "right": g[:, -1], "bottom": g[0, :], "top": g[-1, :]}[name]]

    def edge_elements(self, name: str) -> list[int]:
        if name not in EDGES:
            raise ModelError(f"unknown plate edge {show(name)}; edges are {EDGES}")
        eg = self.element_grid
        return [int(k) for k in {"left": eg[:, 0], "right": eg[:, -1], "bottom": eg[0, :], "top": eg[-1, :]}[name]]

    def node_at(self, x: float, y: float) -> int:
        """The grid node at material coordinates (x, y) (must lie on the grid)."""
        i, j = x / self.width * self.nx, y / self.height * self.ny
        if abs(i - round(i)) > 1e-9 or abs(j - round(j)) > 1e-9 or not (0 <= round(i) <= self.nx and 0 <= round(j) <= self.ny):
            raise ModelError(f"({x}, {y}) is not a node of the {self.nx} × {self.ny} grid")
        return int(self.grid[round(j), round(i)])


def add_plate_rectangle(model: Model, element, nx: int, ny: int, width: float, height: float,
                        origin: Sequence[float] = (0.0, 0.0, 0.0), e1: Sequence[float] = (1.0, 0.0, 0.0),
                        e2: Sequence[float] = (0.0, 1.0, 0.0), **section) -> PlateMesh:
    """An nx × ny mesh of equal rectangular plate elements on a flat W × H reference."""
    from ..kernels.element import Element, load_element
    el = element if isinstance(element, Element) else load_element(element)
    if el.dim != 2:
        raise ModelError(f"{el.name} is not a plate element (its domain is {el.dim}D)")
    for name, v in (("nx", nx), ("ny", ny)):
        if not isinstance(v, (int, np.integer)) or v < 1:
            raise ModelError(f"{name} = {show(v)} must be a positive integer")
    for name, v in (("width", width), ("height", height)):
        if not np.isfinite(v) or v <= 0:
            raise ModelError(f"plate {name} = {show(v)} must be > 0 (elements of zero area are refused)")
    o = np.asarray(origin, float)
    u, w = np.asarray(e1, float), np.asarray(e2, float)
    if o.shape != (model.m,) or u.shape != (model.m,) or w.shape != (model.m,):
        raise ModelError(f"origin, e1 and e2 need {model.m} components")
    u, w = u / np.linalg.norm(u), w / np.linalg.norm(w)
    if abs(u @ w) > 1e-12:
        raise ModelError("e1 and e2 must be orthogonal")
    a, b = width / nx, height / ny
    vectors = set(v for nd in el.node_dofs for v in nd)
    grid = np.empty((ny + 1, nx + 1), dtype=np.int64)
    for j in range(ny + 1):
        for i in range(nx + 1):
            vec = {"r": o + i * a * u + j * b * w}
            for v in vectors - {"r"}:
                vec[v] = u if v == "r_x" else w if v == "r_y" else np.zeros(model.m)
            grid[j, i] = model.add_node(**vec)
    corners = el.node_reference
    conn = []
    for j in range(ny):
        for i in range(nx):
            conn.append([grid[j + int(round(eta)), i + int(round(xi))] for xi, eta in corners])
    es = model.add_elements(el, conn, a=a, b=b, **section)
    return PlateMesh(grid, es, np.arange(nx * ny).reshape(ny, nx), float(width), float(height), o, u, w)


def clamp_edge(model: Model, mesh: PlateMesh, edge: str) -> None:
    """Clamped edge: r and every slope vector of its nodes keep their reference values."""
    for node in mesh.edge(edge):
        for vec in model.node_vectors[node]:
            model.fix(node, vec)


def support_edge(model: Model, mesh: PlateMesh, edge: str, components: Sequence[int] = (0, 1, 2)) -> None:
    """Simply supported edge: r and the tangential slope fixed in ``components``; r_n and r_xy free."""
    for node in mesh.edge(edge):
        model.fix(node, "r", components)
        model.fix(node, _TANGENT[edge], components)


def add_edge_load(model: Model, mesh: PlateMesh, edge: str, p: Sequence[float], points: int = 4) -> None:
    """A dead line load p (force per unit reference length) along an edge, as consistent nodal loads
    Q_i = ∫_edge s_i dℓ ⊗ p (Gauss–Legendre with ``points`` points per element edge)."""
    p = np.asarray(p, float)
    if p.shape != (model.m,) or not np.all(np.isfinite(p)):
        raise ModelError(f"edge load {show(p)} must be {model.m} finite components")
    es = mesh.elements
    el = es.element
    fixed_dir, value = _ELEMENT_EDGE[edge]
    t, wts = np.polynomial.legendre.leggauss(points)
    t, wts = 0.5 * (t + 1), 0.5 * wts
    xi = np.zeros((points, 2))
    xi[:, fixed_dir] = value
    xi[:, 1 - fixed_dir] = t
    length_param = el.params.index("b" if fixed_dir == 0 else "a")
    Q = np.zeros((es.n, el.ndof))
    for e in mesh.edge_elements(edge):
        S = el.shape(xi, es.par[e])
        integral = (wts[:, None] * S).sum(axis=0) * es.par[e, length_param]
        Q[e] = np.kron(integral, p)
    model.add_element_forces(es, Q)
