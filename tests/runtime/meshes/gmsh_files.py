"""Small Gmsh meshes for the tests, written as MSH 2.2 ASCII by hand (the format Gmsh itself writes with
``-format msh22``), so the tests need neither Gmsh nor its Python API. ``python gmsh_files.py`` writes the
shipped files in data/ (and docs/examples/square_plate_8x8.msh); tests/runtime/meshes/test_gmsh.py checks that they are what this script writes.

Each writer takes points, cells (Gmsh element type, physical tag, point ids) and physical names. The node
numbering and the quads' starting corners are scrambled on purpose: the reader must not depend on them.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"
DOCS = Path(__file__).resolve().parents[3] / "docs" / "examples"
LINE, TRIANGLE, QUAD, LINE3, POINT, QUAD8 = 1, 2, 3, 8, 15, 16


def msh22(points: np.ndarray, cells: list[tuple[int, int, list[int]]], names: dict[str, tuple[int, int]]) -> str:
    """MSH 2.2 ASCII text: points (n, 3) numbered 1..n; cells (type, physical tag, 0-based point ids)."""
    out = ["$MeshFormat", "2.2 0 8", "$EndMeshFormat", "$PhysicalNames", str(len(names))]
    out += [f'{dim} {tag} "{name}"' for name, (dim, tag) in names.items()]
    out += ["$EndPhysicalNames", "$Nodes", str(len(points))]
    out += [f"{i + 1} {x!r} {y!r} {z!r}" for i, (x, y, z) in enumerate(np.asarray(points, float).tolist())]
    out += ["$EndNodes", "$Elements", str(len(cells))]
    out += [f"{k + 1} {t} 2 {tag} {tag} " + " ".join(str(p + 1) for p in pts) for k, (t, tag, pts) in enumerate(cells)]
    out += ["$EndElements", ""]
    return "\n".join(out)


def plate(nx: int, ny: int, w: float, h: float, *, seed: int = 1, flip: int | None = None) -> str:
    """An nx × ny rectangle of quads on [0, w] × [0, h] in z = 0, counter-clockwise about +z (``flip``: that quad
    clockwise), with physical curves left, right, bottom, top, the surface 'plate' and the point 'centre'."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation((nx + 1) * (ny + 1))  # grid point (i, j) → file point perm[j (nx + 1) + i]
    pid = lambda i, j: int(perm[j * (nx + 1) + i])  # noqa: E731
    pts = np.zeros(((nx + 1) * (ny + 1), 3))
    for j in range(ny + 1):
        for i in range(nx + 1):
            pts[pid(i, j)] = (w * i / nx, h * j / ny, 0.0)
    names = {"left": (1, 1), "right": (1, 2), "bottom": (1, 3), "top": (1, 4), "centre": (0, 5), "plate": (2, 6)}
    cells = []
    if nx % 2 == 0 and ny % 2 == 0:
        cells.append((POINT, 5, [pid(nx // 2, ny // 2)]))
    cells += [(LINE, 1, [pid(0, j + 1), pid(0, j)]) for j in range(ny)]
    cells += [(LINE, 2, [pid(nx, j), pid(nx, j + 1)]) for j in range(ny)]
    cells += [(LINE, 3, [pid(i, 0), pid(i + 1, 0)]) for i in range(nx)]
    cells += [(LINE, 4, [pid(i + 1, ny), pid(i, ny)]) for i in range(nx)]
    for k, (j, i) in enumerate((j, i) for j in range(ny) for i in range(nx)):
        ring = [pid(i, j), pid(i + 1, j), pid(i + 1, j + 1), pid(i, j + 1)]
        s = int(rng.integers(4))
        ring = ring[s:] + ring[:s]  # any starting corner
        cells.append((QUAD, 6, ring[::-1] if k == flip else ring))
    return msh22(pts, cells, names)


def beam(n: int, start, end, *, split: int | None = None) -> str:
    """n line cells from start to end; the ones from ``split`` on are written end → start (a second curve of
    the other orientation, as Gmsh writes two curves joined at a point). Physical points 'clamped' (start),
    'tip' (end), the curve 'beam'."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    pts = [a + (b - a) * k / n for k in range(n + 1)]
    pts = np.array([np.pad(p, (0, 3 - len(p))) for p in pts])
    order = list(range(n + 1))[::-1]  # file points numbered from the tip
    idx = {k: order.index(k) for k in range(n + 1)}
    pts = pts[order]
    cells = [(POINT, 1, [idx[0]]), (POINT, 2, [idx[n]])]
    for k in range(n):
        seg = [idx[k], idx[k + 1]]
        cells.append((LINE, 3, seg[::-1] if split is not None and k >= split else seg))
    return msh22(pts, cells, {"clamped": (0, 1), "tip": (0, 2), "beam": (1, 3)})


def triangles(nx: int, ny: int, w: float, h: float) -> str:
    """A rectangle [0, w] × [0, h] of right triangles (2 per cell, diagonals lower-left → upper-right), physical
    curves left, right, bottom, top and 'clamped' (= left)."""
    pid = lambda i, j: j * (nx + 1) + i  # noqa: E731
    pts = np.array([(w * i / nx, h * j / ny, 0.0) for j in range(ny + 1) for i in range(nx + 1)])
    names = {"left": (1, 1), "right": (1, 2), "bottom": (1, 3), "top": (1, 4), "plate": (2, 5)}
    cells = [(LINE, 1, [pid(0, j), pid(0, j + 1)]) for j in range(ny)]
    cells += [(LINE, 2, [pid(nx, j), pid(nx, j + 1)]) for j in range(ny)]
    cells += [(LINE, 3, [pid(i, 0), pid(i + 1, 0)]) for i in range(nx)]
    cells += [(LINE, 4, [pid(i, ny), pid(i + 1, ny)]) for i in range(nx)]
    for j in range(ny):
        for i in range(nx):
            cells.append((TRIANGLE, 5, [pid(i, j), pid(i + 1, j), pid(i + 1, j + 1)]))
            cells.append((TRIANGLE, 5, [pid(i, j), pid(i + 1, j + 1), pid(i, j + 1)]))
    return msh22(pts, cells, names)


SHIPPED = {
    "square_plate_4x4.msh": lambda: plate(4, 4, 1.0, 1.0),
    "rect_plate_6x4.msh": lambda: plate(6, 4, 1.5, 1.0, seed=7),
    "beam_line_8.msh": lambda: beam(8, (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), split=5),
    "beam_line_2d_8.msh": lambda: beam(8, (0.0, 0.0), (1.0, 0.0)),
    "triangles_4x4.msh": lambda: triangles(4, 4, 1.0, 1.0),
    DOCS / "square_plate_8x8.msh": lambda: plate(8, 8, 1.0, 1.0, seed=3),  # docs/gmsh.md
}

if __name__ == "__main__":
    DATA.mkdir(exist_ok=True)
    for name, make in SHIPPED.items():
        (DATA / name).write_text(make())
        print(DATA / name)
