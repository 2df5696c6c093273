"""Meshes for shell elements from plate-body prototypes (generator/body.py, PlateBody).

Every node carries r, the in-plane slopes r_x, r_y and the thickness slope r_z (the unit normal of the
flat stress-free reference); the element parameters are its sides a, b and the thickness h.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model.model import ElementSet, Model


@dataclass
class PlateGrid:
    nodes: np.ndarray  # (ny + 1, nx + 1) node ids, [j, i] at (i·a, j·b)
    elements: ElementSet


def add_body_plate_grid(model: Model, element, nx: int, ny: int, size_x: float, size_y: float, *, h: float,
                        **section) -> PlateGrid:
    """nx × ny equal rectangular shell elements on [0, size_x] × [0, size_y] in the plane z = 0 of a 3-D model,
    thickness h; nodes get r_x = e1, r_y = e2, r_z = e3. Section data: E, nu, rho (mass per unit volume)."""
    from ..kernels.element import Element, load_element
    el = element if isinstance(element, Element) else load_element(element)
    if model.m != 3 or el.m != 3:
        raise ModelError("add_body_plate_grid needs a 3-D model and a 3-D shell element")
    for what, n in (("nx", nx), ("ny", ny)):
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ModelError(f"{what} = {n!r} must be a positive integer")
    for what, v in (("size_x", size_x), ("size_y", size_y), ("h", h)):
        if not np.isfinite(v) or v <= 0:
            raise ModelError(f"{what} = {v!r} must be finite and > 0")
    vectors = {v for nd in el.node_dofs for v in nd}
    if vectors != {"r", "r_x", "r_y", "r_z"} or el.n_nodes != 4:
        raise ModelError(f"add_body_plate_grid: {el.name} is not a four-node shell with (r, r_x, r_y, r_z)")
    a, b = size_x / nx, size_y / ny
    e = np.eye(3)
    ids = np.array([[model.add_node(r=(i * a, j * b, 0.0), r_x=e[0], r_y=e[1], r_z=e[2]) for i in range(nx + 1)]
                    for j in range(ny + 1)])
    corners = [(int(round(p[0])), int(round(p[1]))) for p in el.node_reference]  # (ξ, η) ∈ {0, 1}²
    conn = [[ids[j + dj, i + di] for di, dj in corners] for j in range(ny) for i in range(nx)]
    return PlateGrid(ids, model.add_elements(el, conn, a=a, b=b, h=h, **section))
