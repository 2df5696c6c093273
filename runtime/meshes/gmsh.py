"""Gmsh meshes (.msh, read through meshio) for shells, plates, triangles and beams, with the physical
groups as named node and edge sets.

``read_gmsh(path)`` reads the file once (``GmshFile``: points, cells with their physical tag, the
physical names); ``add_mesh(model, element, mesh_or_path, **section)`` builds the elements of the
element's family on it and returns a mesh of the protocol in ``meshes.base`` whose boundary names
are the file's physical names, so ``clamp(model, mesh, "clamped")``, ``support``, ``add_edge_load``
(``meshes.conditions``) take them:

- shells (fp_shell_48, _eas, _ans_eas) and rectangular plates (acm_plate, bfs_plate): quadrilateral
  cells. These elements are parametrised by their sides a, b on a flat reference, so every quad
  must be a rectangle with its sides along the mesh's two in-plane directions e1, e2 (a structured,
  transfinite rectangle mesh), the mesh must be planar, and every quad must turn the same way
  about the normal (a left-handed quad is refused). Nodes get r, r_x = e1, r_y = e2 and, on a
  shell, the director r_z = e1 × e2; the plate's higher slopes are 0. e1 is the first quad's side
  nearest the global x axis (pointing to +x), the normal that of the first quad's winding.
- triangle elements (specht_triangle, morley_triangle): the triangle cells, through
  ``add_triangle_mesh`` (planar, re-oriented counter-clockwise), physical curves as named edges.
- beams (centre-line and fully parameterised): line cells (``line`` for two-node, ``line3`` for
  three-node elements), chained through shared points. A node's tangent is the mean direction of
  its segments (the exact tangent on a straight line), the element length the chord, and the
  cross-section of a fully parameterised beam is ``section_axes(t, m, up)`` at every node, as in
  ``add_body_beam_line``. A branch point (three segments at a point) or a corner sharper than
  MAX_TURN is refused: an ANCF node carries one tangent (join two meshes with a weld instead).

A physical group of any dimension is a node set (``mesh.node_set(name)``); physical points and
curves are boundaries (``mesh.boundary_names``). A name the file does not have, a cell type the
element cannot use and a file meshio cannot parse are ModelErrors that say so.
"""
from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import ModelError
from ..model.model import ElementSet, Model
from ..system.validate import show
from .base import BEAM, BODY_BEAM, PLATE, SHELL, TRIANGLES, Mesh, _nearest, family, load
from .beams import BeamMesh, _extra_vectors
from .body_beams import section_axes

MAX_TURN = 30.0  # degrees: the sharpest turn between two line cells at a shared node of one beam
LINE_CELLS = {2: "line", 3: "line3"}


@dataclass
class GmshFile:
    """A .msh file's content: points (n, 3), cell blocks (type, connectivity, physical tag per cell:
    0 where none) and the physical groups, name → (dimension, tag)."""

    path: str
    points: np.ndarray
    cells: list[tuple[str, np.ndarray, np.ndarray]]
    groups: dict[str, tuple[int, int]]

    @property
    def cell_types(self) -> list[str]:
        return sorted({t for t, _, _ in self.cells})

    def of_type(self, *types: str) -> tuple[np.ndarray, np.ndarray]:
        """(connectivity, physical tags) of all cells of the given types."""
        blocks = [(c, p) for t, c, p in self.cells if t in types]
        if not blocks:
            return np.zeros((0, 0), np.int64), np.zeros(0, np.int64)
        return np.concatenate([c for c, _ in blocks]), np.concatenate([p for _, p in blocks])

    def group_cells(self, name: str) -> list[np.ndarray]:
        """The connectivities of the cells of the physical group ``name`` (one array per cell block)."""
        dim, tag = self.group(name)
        return [c[p == tag] for t, c, p in self.cells if _DIM.get(t) == dim and np.any(p == tag)]

    def group(self, name: str) -> tuple[int, int]:
        if name not in self.groups:
            have = sorted(self.groups) or "none (name them in Gmsh: Physical Curve(\"clamped\") = {…})"
            raise ModelError(f"{self.path} has no physical group {show(name)}; its physical groups are {have}")
        return self.groups[name]

    def group_points(self, name: str) -> list[int]:
        """The point indices of the cells of a physical group, sorted."""
        cells = self.group_cells(name)
        return sorted({int(k) for c in cells for k in c.ravel()})


_DIM = {"vertex": 0, "line": 1, "line3": 1, "triangle": 2, "triangle6": 2, "quad": 2, "quad8": 2, "quad9": 2,
        "tetra": 3, "tetra10": 3, "hexahedron": 3, "hexahedron20": 3, "hexahedron27": 3, "wedge": 3, "pyramid": 3}


def read_gmsh(path) -> GmshFile:
    """Read a Gmsh .msh file (MSH 2.2 or 4.1, ASCII or binary) with meshio."""
    if isinstance(path, GmshFile):
        return path
    try:
        import meshio
    except ImportError as exc:
        raise ModelError("reading Gmsh meshes needs meshio: pip install meshio (or pip install 'ancfgen[gmsh]')") from exc
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"Gmsh mesh {str(path)!r} is not a file")
    said = io.StringIO()
    try:  # meshio prints "Error: …" and calls sys.exit on some files it cannot parse: neither may reach the user
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said), warnings.catch_warnings():
            # numpy's cast and overflow warnings inside meshio mean a damaged number (a NaN node tag became an
            # arbitrary integer): an error, not a mesh built on it
            warnings.simplefilter("error", RuntimeWarning)
            m = meshio.read(str(p), file_format="gmsh")
    except (Exception, SystemExit) as exc:  # noqa: BLE001 — meshio raises many kinds (ReadError, KeyError, …)
        why = " ".join(said.getvalue().split()) if isinstance(exc, SystemExit) else f"{type(exc).__name__}: {exc}"
        raise ModelError(f"cannot read {path} as a Gmsh mesh: {(why or 'meshio gave up')[:300]}; write it from Gmsh "
                         "as MSH 4.1 or 2.2 (File > Export, or gmsh -save)") from None
    pts = np.asarray(m.points, float)
    if pts.ndim != 2 or pts.shape[0] == 0 or not np.all(np.isfinite(pts)):
        raise ModelError(f"{path}: the mesh has no points, or non-finite coordinates")
    if np.max(np.abs(pts)) > 1e100:  # their squares (lengths, areas) would overflow
        raise ModelError(f"{path}: a coordinate is {float(np.max(np.abs(pts))):.3g}; coordinates beyond 1e100 are "
                         "refused (the file is damaged, or rescale its units)")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    phys = m.cell_data.get("gmsh:physical")
    cells = []
    for k, block in enumerate(m.cells):
        conn = np.asarray(block.data)
        if conn.dtype.kind not in "iu" or conn.ndim != 2:
            raise ModelError(f"{path}: the {block.type} cells' point indices are not an integer table")
        conn = conn.astype(np.int64)
        if conn.size and (conn.min() < 0 or conn.max() >= len(pts)):
            raise ModelError(f"{path}: {block.type} cells name points outside 0..{len(pts) - 1}: the file is damaged")
        tags = np.asarray(phys[k], np.int64) if phys is not None else np.zeros(len(conn), np.int64)
        cells.append((block.type, conn, tags))
    groups = {}
    for name, data in (m.field_data or {}).items():
        tag, dim = (int(v) for v in np.ravel(data)[:2])
        groups[str(name)] = (dim, tag)
    return GmshFile(str(path), pts, cells, groups)


def _plane(path: str, pts: np.ndarray) -> tuple[np.ndarray, float]:
    """The plane's centre and the mesh size; a ModelError when the points do not lie in one plane."""
    c = pts.mean(axis=0)
    size = max(float(np.max(np.ptp(pts, axis=0))), 1e-300)
    _, s, vt = np.linalg.svd(pts - c, full_matrices=False)
    off = float(np.max(np.abs((pts - c) @ vt[-1]))) if len(s) == 3 else 0.0
    if off > 1e-9 * size:
        raise ModelError(f"{path}: the mesh is not planar (points {off:.3g} off their mean plane, size {size:.3g}); "
                         "these plate and shell elements take a flat reference")
    return c, size


def _other_cells(f: GmshFile, wanted: set[str], what: str, el_name: str) -> None:
    """Refuse cells of the element's dimension that it cannot use (lower-dimensional cells are boundaries)."""
    dim = max(_DIM.get(t, 0) for t in wanted)
    extra = sorted({t for t, c, _ in f.cells if t not in wanted and (_DIM.get(t, 99) >= dim) and len(c)})
    if extra:
        hint = {"triangle": "; mesh quads (Mesh.RecombineAll = 1 with a transfinite surface) or use a triangle element "
                "(specht_triangle, morley_triangle)",
                "quad": "; mesh triangles, or use a quadrilateral shell or plate element"}.get(extra[0], "")
        raise ModelError(f"{f.path}: {el_name} takes {what} cells, and the mesh has {extra} cells too{hint}")


@dataclass
class GmshSurface(Mesh):
    """Rectangular shell or plate elements on a Gmsh quad mesh (the mesh protocol of ``meshes.base``)."""

    points: np.ndarray  # (n, 3) reference positions of the used points
    nodes: np.ndarray  # (n,) model node of each point
    elements: ElementSet
    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    normal: np.ndarray
    corner_points: np.ndarray  # (n_el, 4) point of each element node (element node order)
    file: GmshFile = field(repr=False)
    point_of: dict = field(repr=False, default_factory=dict)  # file point index → row of points
    model: Model | None = field(default=None, repr=False, compare=False)

    @property
    def boundary_names(self) -> tuple[str, ...]:
        return tuple(n for n, (d, _) in self.file.groups.items() if d in (0, 1))

    def _boundary(self, name: str) -> list[int]:
        nodes = [int(self.nodes[self.point_of[k]]) for k in self.file.group_points(name) if k in self.point_of]
        if not nodes:
            raise ModelError(f"the physical group {name!r} of {self.file.path} has no point on the mesh's quads")
        return nodes

    def node_set(self, name: str) -> list[int]:
        if name in self.file.groups and name not in self.__dict__.get("_named", {}):
            return self._boundary(name)
        return super().node_set(name)

    def edges(self, name: str) -> list[tuple[int, int]]:
        """The (element, side) pairs along the physical curve ``name``; side = (reference coordinate
        fixed along it, its value), as in ``grids``."""
        dim, _ = self.file.group(name)
        if dim != 1:
            raise ModelError(f"{name!r} is a physical group of dimension {dim}, not a curve: edge loads and edge "
                             "supports need a physical curve")
        sides = _sides(self)
        out = []
        for c in self.file.group_cells(name):
            for a, b in c[:, :2]:
                key = (min(int(a), int(b)), max(int(a), int(b)))
                if key not in sides:
                    raise ModelError(f"{self.file.path}: the segment {key} of curve {name!r} is no element side")
                out.append(sides[key])
        return out

    def node_at(self, point, tol: float = 1e-9) -> int:
        """The node nearest the position ``point`` (3 coordinates), within tol × the mesh's size."""
        return _nearest(self.model, self.nodes, point, tol, "Gmsh surface")


def _sides(mesh: GmshSurface) -> dict:
    """(lower point, higher point) of every element side → (element, (fixed coordinate, value))."""
    ref = np.rint(np.asarray(mesh.elements.element.node_reference, float)[:, :2]).astype(int)
    out = {}
    for e, pts in enumerate(mesh.corner_points):
        for i in range(4):
            for j in range(i + 1, 4):
                same = np.flatnonzero(ref[i] == ref[j])
                if len(same) == 1:
                    key = (min(int(pts[i]), int(pts[j])), max(int(pts[i]), int(pts[j])))
                    out[key] = (e, (int(same[0]), float(ref[i][same[0]])))
    return out


def _surface(model: Model, el, f: GmshFile, section: dict) -> GmshSurface:
    fam = family(el)
    if model.m != 3 or el.m != 3:
        raise ModelError(f"{el.name} on a Gmsh mesh needs Model(3)")
    if el.n_nodes != 4 or not {"a", "b"} <= set(el.params):
        raise ModelError(f"{el.name}: the Gmsh reader builds four-node rectangles with sides a, b")
    _other_cells(f, {"quad"}, "quadrilateral (quad)", el.name)
    quads, _ = f.of_type("quad")
    if not len(quads):
        raise ModelError(f"{f.path} has no quadrilateral cells (cell types: {f.cell_types}); {el.name} needs quads")
    used = np.unique(quads)
    point_of = {int(k): i for i, k in enumerate(used)}
    pts = f.points[used]
    origin, size = _plane(f.path, pts)
    P = f.points[quads]  # (n_el, 4, 3)
    wind = np.cross(P[:, 1] - P[:, 0], P[:, 3] - P[:, 0]) + np.cross(P[:, 3] - P[:, 2], P[:, 1] - P[:, 2])
    area = np.linalg.norm(wind, axis=1)
    flat = np.flatnonzero(area <= 1e-12 * size**2)
    if len(flat):
        k = int(flat[0])
        raise ModelError(f"{f.path}: quad {k} (points {quads[k].tolist()}) has zero area: its corners coincide or are "
                         "collinear")
    n = wind[0] / area[0]
    left = np.flatnonzero(wind @ n <= 0)
    if len(left):
        k = int(left[0])
        raise ModelError(f"{f.path}: {len(left)} quad(s) turn the other way about the normal {show(n.round(12))} of the "
                         f"first (first: cell {k}, points {quads[k].tolist()}): a left-handed quad; orient the surface "
                         "consistently in Gmsh (ReverseMesh, or Geometry.OrientedPhysicals)")
    sides = [P[0, 1] - P[0, 0], P[0, 3] - P[0, 0]]
    if min(np.linalg.norm(d) for d in sides) <= 1e-12 * size:
        raise ModelError(f"{f.path}: quad 0 (points {quads[0].tolist()}) has a side of zero length")
    e1 = max(sides, key=lambda d: abs(d[0]) / np.linalg.norm(d))
    e1 = e1 / np.linalg.norm(e1)
    if e1[0] < -1e-12 or (abs(e1[0]) <= 1e-12 and e1[1] < 0):
        e1 = -e1
    e2 = np.cross(n, e1)
    UV = np.stack([(P - origin) @ e1, (P - origin) @ e2], axis=-1)  # (n_el, 4, 2)
    lo, hi = UV.min(axis=1), UV.max(axis=1)
    tol = 1e-9 * size
    onside = np.minimum(np.abs(UV - lo[:, None]), np.abs(UV - hi[:, None])) <= tol
    if not onside.all() or np.any(hi - lo <= tol):
        k = int(np.flatnonzero(~onside.all(axis=(1, 2)) | np.any(hi - lo <= tol, axis=1))[0])
        raise ModelError(f"{f.path}: quad {k} (points {quads[k].tolist()}) is not a rectangle with sides along "
                         f"e1 = {show(e1.round(12))}, e2 = {show(e2.round(12))}: {el.name} takes rectangles of sides a, b; "
                         "mesh a transfinite rectangle (Mesh.RecombineAll = 1)")
    vectors = {v for nd in el.node_dofs for v in nd}
    nodes = np.empty(len(used), np.int64)
    for i, p in enumerate(pts):
        vec = {"r": p}
        for v in vectors - {"r"}:
            vec[v] = e1 if v == "r_x" else e2 if v == "r_y" else n if (v == "r_z" and fam == SHELL) else np.zeros(3)
        nodes[i] = model.add_node(**vec)
    ref = np.rint(np.asarray(el.node_reference, float)[:, :2]).astype(int)
    corner = np.empty((len(quads), 4), np.int64)
    for i, (xi, eta) in enumerate(ref):
        want = np.stack([np.where(xi, hi[:, 0], lo[:, 0]), np.where(eta, hi[:, 1], lo[:, 1])], axis=-1)
        k = np.argmin(np.linalg.norm(UV - want[:, None], axis=-1), axis=1)
        corner[:, i] = quads[np.arange(len(quads)), k]
    conn = np.vectorize(point_of.get)(corner)
    es = model.add_elements(el, nodes[conn], a=hi[:, 0] - lo[:, 0], b=hi[:, 1] - lo[:, 1], **section)
    return GmshSurface(pts, nodes, es, origin, e1, e2, n, corner, f, point_of, model)


def _chains(path: str, segs: np.ndarray) -> list[list[int]]:
    """Segment indices ordered along each connected line, with the orientation of the walk (sign: −1 − index
    for a segment walked backwards)."""
    touch: dict[int, list[int]] = {}
    for s, (a, b) in enumerate(segs):
        for p in (int(a), int(b)):
            touch.setdefault(p, []).append(s)
    branch = [p for p, ss in touch.items() if len(ss) > 2]
    if branch:
        raise ModelError(f"{path}: {len(touch[branch[0]])} line cells meet at point {branch[0]}: a beam mesh must be "
                         "unbranched (an ANCF node carries one tangent); mesh the branches separately and weld them")
    seen = np.zeros(len(segs), bool)
    chains = []
    starts = [p for p, ss in touch.items() if len(ss) == 1] + list(touch)
    for p0 in starts:
        if all(seen[s] for s in touch[p0]):
            continue
        chain, p = [], p0
        while True:
            nxt = [s for s in touch[p] if not seen[s]]
            if not nxt:
                break
            s = nxt[0]
            seen[s] = True
            fwd = int(segs[s, 0]) == p
            chain.append(s if fwd else -1 - s)
            p = int(segs[s, 1] if fwd else segs[s, 0])
        chains.append(chain)
    return chains


@dataclass
class GmshBeam(BeamMesh):
    """Beam elements on Gmsh line cells; ``nodes`` are the element end nodes along each chain."""

    file: GmshFile | None = field(default=None, repr=False)
    node_of: dict = field(default_factory=dict, repr=False)  # file point index → model node

    @property
    def boundary_names(self) -> tuple[str, ...]:
        return ("first", "start", "last", "end") + tuple(n for n, (d, _) in self.file.groups.items() if d in (0, 1))

    def _boundary(self, name: str) -> list[int]:
        if name in self.file.groups:
            nodes = [self.node_of[k] for k in self.file.group_points(name) if k in self.node_of]
            if not nodes:
                raise ModelError(f"the physical group {name!r} of {self.file.path} has no point on the beam's cells")
            return nodes
        return super()._boundary(name)

    def node_set(self, name: str) -> list[int]:
        if name in self.file.groups and name not in self.__dict__.get("_named", {}):
            return self._boundary(name)
        return super().node_set(name)


def _beam(model: Model, el, f: GmshFile, up, section: dict) -> GmshBeam:
    fam = family(el)
    cell = LINE_CELLS.get(el.n_nodes)
    if cell is None:
        raise ModelError(f"{el.name} has {el.n_nodes} nodes; the Gmsh reader builds beams of two (line) or three "
                         "(line3) nodes")
    _other_cells(f, {cell}, f"{cell}", el.name)
    lines, _ = f.of_type(cell)
    if not len(lines):
        raise ModelError(f"{f.path} has no {cell} cells (cell types: {f.cell_types}); {el.name} needs {cell} cells"
                         + (" (Mesh.ElementOrder = 2 for three-node beams)" if cell == "line3" else ""))
    m = model.m
    X = f.points[:, :m]
    if m == 2 and np.any(np.abs(f.points[np.unique(lines), 2]) > 1e-12 * max(1.0, float(np.ptp(X)))):
        raise ModelError(f"{f.path}: a planar beam's mesh must lie in z = 0")
    vectors = {v for nd in el.node_dofs for v in nd}
    extra = _extra_vectors(model, el, lambda r: np.zeros(m)) if fam == BEAM else {}
    xis = np.array([p[0] for p in el.node_reference])
    order = np.argsort(xis)
    chord = X[lines[:, 1]] - X[lines[:, 0]]
    length = np.linalg.norm(chord, axis=1)
    if np.any(length <= 1e-14 * max(1.0, float(np.ptp(X)))):
        raise ModelError(f"{f.path}: line cell {int(np.argmin(length))} has zero length")
    node_of: dict[int, int] = {}
    conn, L, ends = [], [], []
    for chain in _chains(f.path, lines[:, :2]):
        segs = [(s if s >= 0 else -1 - s, s >= 0) for s in chain]
        dirs = [chord[s] / length[s] * (1 if fwd else -1) for s, fwd in segs]
        for k in range(1, len(dirs)):
            turn = np.degrees(np.arccos(np.clip(dirs[k - 1] @ dirs[k], -1, 1)))
            if turn > MAX_TURN:
                p = int(lines[segs[k][0], 0 if segs[k][1] else 1])
                raise ModelError(f"{f.path}: the beam turns by {turn:.3g}° at point {p} (more than MAX_TURN = {MAX_TURN}°): "
                                 "an ANCF node carries one tangent; make the corner two meshes joined by a weld")
            if turn > 1e-9 and "r_xx" in vectors:
                raise ModelError(f"{f.path}: {el.name} carries the curvature r_xx, which a polyline does not give; the "
                                 "Gmsh reader builds C² beams on straight lines only (use add_beam_arc for arcs)")

        def tangent(i: int) -> np.ndarray:  # at the chain's i-th end point: mean of the adjacent directions
            t = sum(dirs[k] for k in (i - 1, i) if 0 <= k < len(dirs))
            return t / np.linalg.norm(t)

        def node(p: int, t: np.ndarray) -> int:
            if p not in node_of:
                vec = {"r": X[p]}
                if fam == BEAM:
                    vec.update({v: fn(X[p], t) for v, fn in extra.items()})
                    if "r_x" in vectors:
                        vec["r_x"] = t
                else:
                    axes = dict(zip(("r_y", "r_z"), section_axes(t, m, up)))
                    vec.update({v: (t if v == "r_x" else axes[v]) for v in vectors - {"r"}})
                node_of[p] = model.add_node(**vec)
            return node_of[p]

        chain_nodes = []
        for k, (s, fwd) in enumerate(segs):
            a, b = (int(lines[s, 0]), int(lines[s, 1])) if fwd else (int(lines[s, 1]), int(lines[s, 0]))
            row = [0] * el.n_nodes
            for rank, i in enumerate(order):
                if xis[i] == 0:
                    row[i] = node(a, tangent(k))
                elif xis[i] == 1:
                    row[i] = node(b, tangent(k + 1))
                else:  # line3: its third point is the middle node
                    row[i] = node(int(lines[s, 2]), dirs[k])
            if k == 0:
                chain_nodes.append(row[order[0]])
            chain_nodes.append(row[order[-1]])
            conn.append(row)
            L.append(length[s])
        ends.extend(chain_nodes)
    es = model.add_elements(el, conn, L=np.asarray(L), **section)
    return GmshBeam(ends, es, model, f, node_of)


def add_mesh(model: Model, element, mesh, *, up: Sequence[float] | None = None, **section) -> Mesh:
    """Elements of ``element`` on a Gmsh mesh (a path or a ``GmshFile``), by the element's family (module
    docstring). ``section``: the element's section data (as for add_body_plate_grid, add_plate_rectangle,
    add_triangle_mesh, add_beam_line, add_body_beam_line); ``up`` orients a fully parameterised beam's section.
    The returned mesh names its boundaries by the file's physical groups."""
    el = load(element)
    f = read_gmsh(mesh)
    fam = family(el)
    if fam in (SHELL, PLATE):
        return _surface(model, el, f, section)
    if fam in (BEAM, BODY_BEAM):
        return _beam(model, el, f, up, section)
    if fam == TRIANGLES:
        return _triangles(model, el, f, section)
    raise ModelError(f"add_mesh: {el.name} is of no family the Gmsh reader knows (shells, plates, triangles, beams)")


def _triangles(model: Model, el, f: GmshFile, section: dict):
    from .triangles import add_triangle_mesh
    _other_cells(f, {"triangle"}, "triangle", el.name)
    tri, _ = f.of_type("triangle")
    if not len(tri):
        raise ModelError(f"{f.path} has no triangle cells (cell types: {f.cell_types}); {el.name} needs triangles")
    used = np.unique(tri)
    remap = -np.ones(len(f.points), np.int64)
    remap[used] = np.arange(len(used))
    pts = f.points[used]
    _plane(f.path, pts)
    if np.ptp(pts[:, 2]) > 1e-9 * max(float(np.max(np.ptp(pts, axis=0))), 1e-300):
        raise ModelError(f"{f.path}: a triangle mesh must lie in a plane z = const")
    z = float(pts[0, 2])
    tm = add_triangle_mesh(model, el, pts[:, :2], remap[tri], origin=(0.0, 0.0, z), **section)
    lookup = {(int(a), int(b)): k for k, (a, b) in enumerate(tm.edges)}
    for name, (dim, _) in f.groups.items():
        if dim == 1:
            segs = [remap[c[:, :2]] for c in f.group_cells(name)]
            ids = [lookup[(min(a, b), max(a, b))] for s in segs for a, b in s.tolist() if (min(a, b), max(a, b)) in lookup]
            if ids:
                tm.named_edges[name] = ids
        elif name not in tm.boundary_names:
            tm.name_nodes(name, [int(tm.vertex_nodes[remap[k]]) for k in f.group_points(name) if remap[k] >= 0])
    return tm


# ---------------------------------------------------------------- conditions on a Gmsh surface (meshes.conditions)
def clamp(model: Model, mesh: GmshSurface, name: str) -> None:
    """Every vector of the nodes of the group ``name`` keeps its reference value (as a grid's clamped edge)."""
    for node in mesh.boundary(name):
        for vec in model.node_vectors[node]:
            model.fix(node, vec)


def support(model: Model, mesh: GmshSurface, name: str, components: Sequence[int]) -> None:
    """Simple support along a physical curve: r and the slope along each of its segments (r_x on a side along
    e1, r_y along e2) in ``components``; a shell also keeps its director's component along the side (a hard
    support), which needs e1, e2 along global axes. On a physical point: r only (a hinge)."""
    dim, _ = mesh.file.group(name)
    if dim == 0:
        for node in mesh.boundary(name):
            model.fix(node, "r", components)
        return
    shell = mesh.family == SHELL
    ref = np.rint(np.asarray(mesh.elements.element.node_reference, float)[:, :2]).astype(int)
    for e, (fixed, value) in mesh.edges(name):
        slope = "r_y" if fixed == 0 else "r_x"  # ξ fixed: the side runs along η, i.e. e2
        t = mesh.e2 if fixed == 0 else mesh.e1
        along = int(np.argmax(np.abs(t)))
        if shell and abs(abs(t[along]) - 1) > 1e-12:
            raise ModelError(f"support on a shell needs sides along global axes; {name!r} runs along {show(t.round(12))}")
        for i in np.flatnonzero(ref[:, fixed] == int(round(value))):
            node = int(mesh.elements.connectivity[e][i])
            model.fix(node, "r", components)
            model.fix(node, slope, components)
            if shell:
                model.fix(node, "r_z", [along])


def add_edge_load(model: Model, mesh: GmshSurface, name: str, p: Sequence[float], points: int = 4) -> None:
    """Consistent nodal loads Q_i = ∫_side s_i dℓ ⊗ p of a dead line load p (per unit reference length) along the
    physical curve ``name`` (a shell's mid-surface ζ = ½)."""
    p = np.asarray(p, float)
    if p.shape != (model.m,) or not np.all(np.isfinite(p)):
        raise ModelError(f"edge load {show(p)} must be {model.m} finite components")
    es = mesh.elements
    el = es.element
    t, wts = np.polynomial.legendre.leggauss(points)
    t, wts = 0.5 * (t + 1), 0.5 * wts
    Q = np.zeros((es.n, el.ndof))
    for e, (fixed, value) in mesh.edges(name):
        xi = np.full((points, el.dim), 0.5)
        xi[:, fixed], xi[:, 1 - fixed] = value, t
        side = es.par[e, el.params.index("b" if fixed == 0 else "a")]
        Q[e] += np.kron((wts[:, None] * el.shape(xi, es.par[e])).sum(axis=0) * side, p)
    model.add_element_forces(es, Q)
