"""Meshes for shell elements from plate-body prototypes (generator/body.py, PlateBody).

Every node carries r, the in-plane slopes r_x, r_y and the thickness slope r_z (the unit normal of the
flat stress-free reference); the element parameters are its sides a, b and the thickness h.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError
from ..system.validate import show
from ..model.model import ElementSet, Model
from .base import SHELL, Grid, element_counts, load, refuse_other_family


@dataclass
class PlateGrid(Grid):
    """A rectangle grid of shell elements (the mesh protocol of ``meshes.base``): the same edges,
    ``node_at`` and boundary conditions as a plate's ``PlateMesh``."""

    nodes: np.ndarray  # (ny + 1, nx + 1) node ids, [j, i] at (i·a, j·b)
    elements: ElementSet
    model: Model | None = field(default=None, repr=False, compare=False)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    e1: np.ndarray = field(default_factory=lambda: np.eye(3)[0], repr=False)
    e2: np.ndarray = field(default_factory=lambda: np.eye(3)[1], repr=False)

    @property
    def grid(self) -> np.ndarray:
        return self.nodes

    @property
    def element_grid(self) -> np.ndarray:
        """(ny, nx) element indices; ``add_body_plate_grid`` numbers them row by row."""
        return np.arange(self.nx * self.ny).reshape(self.ny, self.nx)

    def _side(self, p: str, n: int) -> float:
        return float(self.elements.par[0, self.elements.element.params.index(p)]) * n

    @property
    def width(self) -> float:
        return self._side("a", self.nx)

    @property
    def height(self) -> float:
        return self._side("b", self.ny)


def add_body_plate_grid(model: Model, element, nx: int, ny: int, size_x: float, size_y: float, *, h: float,
                        **section) -> PlateGrid:
    """nx × ny equal rectangular shell elements on [0, size_x] × [0, size_y] in the plane z = 0 of a 3-D model,
    thickness h; nodes get r_x = e1, r_y = e2, r_z = e3. Section data: E, nu, rho (mass per unit volume)."""
    el = load(element)
    refuse_other_family(el, "add_body_plate_grid", SHELL, "a shell element")
    if model.m != 3 or el.m != 3:
        raise ModelError("add_body_plate_grid needs a 3-D model and a 3-D shell element")
    element_counts(nx=nx, ny=ny)
    for what, v in (("size_x", size_x), ("size_y", size_y), ("h", h)):
        if not np.isfinite(v) or v <= 0:
            raise ModelError(f"{what} = {show(v)} must be finite and > 0")
    vectors = {v for nd in el.node_dofs for v in nd}
    if vectors != {"r", "r_x", "r_y", "r_z"} or el.n_nodes != 4:
        raise ModelError(f"add_body_plate_grid: {el.name} is not a four-node shell with (r, r_x, r_y, r_z)")
    a, b = size_x / nx, size_y / ny
    e = np.eye(3)
    ids = np.array([[model.add_node(r=(i * a, j * b, 0.0), r_x=e[0], r_y=e[1], r_z=e[2]) for i in range(nx + 1)]
                    for j in range(ny + 1)])
    corners = [(int(round(p[0])), int(round(p[1]))) for p in el.node_reference]  # (ξ, η) ∈ {0, 1}²
    conn = [[ids[j + dj, i + di] for di, dj in corners] for j in range(ny) for i in range(nx)]
    return PlateGrid(ids, model.add_elements(el, conn, a=a, b=b, h=h, **section), model)


def add_body_shell_cylinder(model: Model, element, nx: int, ny: int, length: float, radius: float,
                            angles: tuple[float, float], *, h: float, **section) -> PlateGrid:
    """nx × ny shell elements on the cylindrical patch r(x, s) = (x, R sin θ, R cos θ), θ = s/R, of a 3-D model:
    x ∈ [0, length] along the global x axis, θ from ``angles[0]`` to ``angles[1]`` (radians, measured from +z
    towards +y). The material coordinates are lines of curvature with unit speed, so every node carries
    r_x = e_x, r_y = the unit circumferential tangent (0, cos θ, −sin θ) and the director r_z = r_x × r_y =
    (0, sin θ, cos θ), the outward unit normal; the elements' sides are a = length/nx and the arc b = R Δθ/ny.
    The reference is stress-free through e0 = e(q0) (docs/fully_parameterised.md: exact at the mid-surface, an
    O(h/R) error in the strain off it). Edges by name as ``add_body_plate_grid``'s: 'left' (x = 0), 'right',
    'bottom' (θ = angles[0]), 'top'; ``node_at(x, s)`` takes material coordinates (s the arc length from
    angles[0]). Supports that fix slope components along non-global directions need ``Model.fix`` by hand."""
    el = load(element)
    refuse_other_family(el, "add_body_shell_cylinder", SHELL, "a shell element")
    if model.m != 3 or el.m != 3:
        raise ModelError("add_body_shell_cylinder needs a 3-D model and a 3-D shell element")
    element_counts(nx=nx, ny=ny)
    for what, v in (("length", length), ("radius", radius), ("h", h)):
        if not np.isfinite(v) or v <= 0:
            raise ModelError(f"{what} = {show(v)} must be finite and > 0")
    th = np.asarray(angles, float)
    if th.shape != (2,) or not np.all(np.isfinite(th)) or not 0 < th[1] - th[0] <= 2 * np.pi:
        raise ModelError(f"angles = {show(angles)} must be two finite angles θ0 < θ1 ≤ θ0 + 2π (radians)")
    vectors = {v for nd in el.node_dofs for v in nd}
    if vectors != {"r", "r_x", "r_y", "r_z"} or el.n_nodes != 4:
        raise ModelError(f"add_body_shell_cylinder: {el.name} is not a four-node shell with (r, r_x, r_y, r_z)")
    a, b = length / nx, radius * (th[1] - th[0]) / ny
    ids = np.empty((ny + 1, nx + 1), np.int64)
    for j in range(ny + 1):
        t = th[0] + (th[1] - th[0]) * j / ny
        c, s = np.cos(t), np.sin(t)
        for i in range(nx + 1):
            ids[j, i] = model.add_node(r=(i * a, radius * s, radius * c), r_x=(1.0, 0.0, 0.0), r_y=(0.0, c, -s),
                                       r_z=(0.0, s, c))
    corners = [(int(round(p[0])), int(round(p[1]))) for p in el.node_reference]
    conn = [[ids[j + dj, i + di] for di, dj in corners] for j in range(ny) for i in range(nx)]
    return PlateGrid(ids, model.add_elements(el, conn, a=a, b=b, h=h, **section), model)
