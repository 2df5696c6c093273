"""Model building: nodes with ANCF coordinates, element sets, constraints, loads.

Every node carries vectors of m components (r, r_x, …) taken from the stress-free reference
geometry. Constraints are exact and eliminated from the system, never penalties:

- ``fix`` prescribes coordinates (clamp = r and its slopes, pin = r);
- ``joint`` identifies coordinates of two nodes (pinned: r_A = r_B; rigid: every vector equal),
  so both nodes share the same unknowns (elimination by identification).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from ..system.assembly import COMPONENTS, System
from ..kernels.element import Element, load_element
from ..system.validate import model_fits_in_memory, show
from ..errors import ModelError

# Conversions from engineering data to the beam kernels' parameters.
_BEAM_ALIASES = {"EA": ("E", "A"), "EI": ("E", "I"), "rhoA": ("rho", "A")}
# The densities a kernel takes, named for what they are.
_DENSITY = {"rho": ("mass per unit volume", ""), "rhoh": ("mass per unit area", " (= rho·h)"),
            "rhoA": ("mass per unit length", " (= rho·A)")}


def _densities(el: Element, section: dict) -> dict:
    """``section`` with the density the kernel takes: rho (per volume: fully parameterised beams,
    shells), rhoh (per area: plates, triangles) or rhoA (per length: beams). The other one is
    converted where the thickness makes it unambiguous (rhoh = rho·h on a plate, rho = rhoh/h on a
    shell; rhoA = rho·A on a beam is ``_BEAM_ALIASES``), refused with what to give otherwise."""
    takes = [d for d in _DENSITY if d in el.params]
    if len(takes) != 1:
        return section
    want = takes[0]
    wrong = [d for d in _DENSITY if d != want and d in section]
    shell = {"a", "b", "h"} <= set(el.params) and "L" not in el.params  # h is the thickness
    convertible = {"rhoh": ("rho",), "rho": ("rhoh",) if shell else (), "rhoA": ("rho",)}[want]
    also = {"rhoA": " (or rho with A)", "rhoh": " (or rho with h)", "rho": ""}[want]
    for d in wrong:
        if d not in convertible:
            how = " = rhoA / A, A the section area" if d == "rhoA" and want == "rho" else also
            raise ModelError(f"{el.name} takes {_DENSITY[want][0]} {want}{_DENSITY[want][1]}; got {d} "
                             f"({_DENSITY[d][0]}): give {want}{how}")
    if want == "rhoA" or not wrong:
        return section
    (d,) = wrong
    if "h" not in section:
        raise ModelError(f"{el.name} takes {_DENSITY[want][0]} {want}{_DENSITY[want][1]}; got {d} "
                         f"({_DENSITY[d][0]}) and no thickness h to convert it")
    h = _finite_positive("h", section["h"])
    value = _finite_positive(d, section[d]) * h if want == "rhoh" else _finite_positive(d, section[d]) / h
    if want in section:
        if not np.allclose(_floats(want, section[want]), value, rtol=1e-12, atol=0):
            raise ModelError(f"{el.name}: {want} = {show(section[want])} and {d} = {show(section[d])} disagree "
                             f"(h = {show(section['h'])}); give one density")
    out = {k: v for k, v in section.items() if k != d}
    out.setdefault(want, value)
    return out


def _floats(what: str, value, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float array (of ``shape``, broadcast if it fits), or a ModelError naming it."""
    if isinstance(value, (str, bytes, dict, set, bool, np.bool_)) or value is None \
            or (isinstance(value, np.ndarray) and value.dtype.kind == "b"):  # E=True was taken as 1.0
        raise ModelError(f"{what} = {show(value)} must be numbers")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{what} = {show(value)} must be numbers"
                         + (f" (shape {shape})" if shape is not None else "")) from None
    if shape is not None:
        try:
            a = np.broadcast_to(a, shape)
        except ValueError:
            raise ModelError(f"{what} = {show(value)} has shape {a.shape}, expected {shape}") from None
    return a


def _index(what: str, value) -> int:
    """An integer index (Python or numpy int, not a bool), or a ModelError naming the value."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ModelError(f"{what} {show(value)} must be an integer")
    return int(value)


def _finite_positive(name: str, value, allow_zero: bool = False) -> np.ndarray:
    """The value as an array, or a ModelError naming the first offending entry."""
    if type(value) is float and math.isfinite(value) and (value > 0 or allow_zero and value == 0):
        return np.asarray(value)  # the usual section datum: no ufuncs (≈ 10 µs each call, issue 25)
    a = _floats(f"parameter {name}", value)
    bad = ~np.isfinite(a) | (a < 0) | ((a == 0) if not allow_zero else False)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        v = float(a.flat[k])
        where = f" (element {k})" if a.ndim and a.size > 1 else ""
        why = "is not finite" if not math.isfinite(v) else f"must be {'≥' if allow_zero else '>'} 0"
        raise ModelError(f"parameter {name} = {show(v)}{where} {why}")
    return a


@dataclass(eq=False)
class ElementSet:
    """Elements of one type sharing a kernel; ``connectivity[e]`` lists the element's nodes."""

    element: Element
    connectivity: np.ndarray  # (n_el, n_nodes) int
    par: np.ndarray  # (n_el, npar)
    name: str = ""

    @property
    def n(self) -> int:
        return self.connectivity.shape[0]


def _damping_coefficient(what: str, v, why: str) -> float:
    """A damping coefficient as a finite float ≥ 0, or a ModelError naming ``what`` (and ``why``)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ModelError(f"{what} = {show(v)} is not a number") from None
    if not math.isfinite(x) or x < 0:
        raise ModelError(f"{what} = {show(v)} must be finite and ≥ 0 {why}")
    return x


@dataclass
class Model:
    """A structure under construction. ``build()`` turns it into an assembled ``System``."""

    m: int
    node_vectors: list[dict[str, np.ndarray]] = field(default_factory=list)
    element_sets: list[ElementSet] = field(default_factory=list)
    fixed: dict[tuple[int, str, int], float | None] = field(default_factory=dict)  # None: keep reference value
    joints: list[tuple[int, int, tuple[str, ...]]] = field(default_factory=list)
    gravity: np.ndarray | None = None
    nodal_forces: list[tuple[int, str, np.ndarray]] = field(default_factory=list)
    distributed: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (set index, p per element)
    element_forces: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (set index, Q per element)
    # multibody (runtime/multibody/): rigid bodies, constraints kept by Lagrange multipliers, loads in time
    rigid_bodies: list = field(default_factory=list)
    constraints: list = field(default_factory=list)
    time_loads: list = field(default_factory=list)
    rayleigh: tuple[float, float] | None = None  # (α_M, β_K) of C = α_M M + β_K K(q_ref): system/damping.py
    # Kelvin–Voigt material damping: (set index, α per element and energy term (n_el, n_terms)), system/damping.py
    material_damping: list[tuple[int, np.ndarray]] = field(default_factory=list)

    def __post_init__(self):
        if self.m not in (2, 3):
            raise ModelError(f"model dimension m = {self.m} must be 2 or 3")

    # ------------------------------------------------------------------ nodes
    def add_node(self, **vectors: Sequence[float]) -> int:
        """A node with reference vectors, e.g. ``add_node(r=(0, 0), r_x=(1, 0))``; returns its index."""
        node = {}
        for k, v in vectors.items():
            a = _floats(f"node vector {k}", v)
            if a.shape != (self.m,):
                raise ModelError(f"node vector {k} = {show(v)} must have {self.m} components")
            if not np.all(np.isfinite(a)):
                raise ModelError(f"node vector {k} = {show(v)} is not finite")
            node[k] = a
        if "r" not in node:
            raise ModelError("every node needs a position r")
        self.node_vectors.append(node)
        return len(self.node_vectors) - 1

    def add_nodes(self, **vectors) -> range:
        """Many nodes at once (mesh helpers): each vector an (n, m) array of per-node values or one
        (m,) value for all; returns their indices. The same checks as ``add_node``, on whole arrays."""
        rows: dict[str, np.ndarray] = {}
        for k, v in vectors.items():
            a = _floats(f"node vector {k}", v)
            if a.shape[-1:] != (self.m,) or a.ndim > 2:
                raise ModelError(f"node vector {k} must have {self.m} components per node, got shape {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ModelError(f"node vector {k} is not finite")
            rows[k] = a
        if "r" not in rows or rows["r"].ndim != 2:
            raise ModelError("add_nodes needs the positions r of every node as an (n, m) array")
        n = rows["r"].shape[0]
        if any(a.ndim == 2 and a.shape[0] != n for a in rows.values()):
            raise ModelError(f"add_nodes: every per-node vector needs {n} rows, as r")
        start = len(self.node_vectors)
        per_node = {k: list(a) if a.ndim == 2 else None for k, a in rows.items()}  # row views
        self.node_vectors.extend({k: (per_node[k][i] if per_node[k] is not None else a) for k, a in rows.items()}
                                 for i in range(n))
        return range(start, start + n)

    def _check_node(self, node: int, vector: str | None = None) -> int:
        """The node's index as an int, after checking that it (and its ``vector``) exist."""
        node = _index("node", node)
        if vector is not None and not isinstance(vector, str):
            raise ModelError(f"coordinate vector {show(vector)} must be a name such as 'r' or 'r_x'")
        if not 0 <= node < len(self.node_vectors):
            raise ModelError(f"node {node} does not exist (the model has {len(self.node_vectors)} nodes)")
        if vector is not None and vector not in self.node_vectors[node]:
            raise ModelError(f"node {node} has no coordinate vector {vector!r} (it has {sorted(self.node_vectors[node])})")
        return node

    # ------------------------------------------------------------------ elements
    def add_elements(self, element: Element | str, connectivity: Iterable[Sequence[int]], **section) -> ElementSet:
        """Add elements of one type. Section data by kernel parameter name (e.g. EA, EI, rhoA) or,
        for beams, E, A, I, rho; geometry (L, a, b) defaults to what the reference nodes give."""
        if not isinstance(element, (Element, str)):
            raise ModelError(f"element {show(element)} must be an element name or a loaded Element")
        el = element if isinstance(element, Element) else load_element(element)
        if el.m != self.m:
            raise ModelError(f"element {el.name} moves in {el.m}-D space (m = {el.m}) and the model is Model({self.m}): "
                             f"use Model({el.m}) for it")
        # whole-array checks (a large mesh is 10⁴–10⁵ elements); the per-entry conversion, with its exact
        # message, only for input that is not already an integer array
        try:
            raw = connectivity if isinstance(connectivity, np.ndarray) else np.asarray(list(connectivity))
        except (TypeError, ValueError):
            raise ModelError(f"{el.name}: connectivity {show(connectivity)} must be rows of {el.n_nodes} node "
                             "indices") from None
        if raw.ndim != 2 or raw.shape[0] < 1 or raw.shape[1] != el.n_nodes:
            raise ModelError(f"{el.name}: connectivity must be (n_elements ≥ 1, {el.n_nodes}) node indices, got "
                             f"{show(raw.tolist() if raw.size < 50 else raw.shape)}")
        if raw.dtype.kind in "iu":
            conn = raw.astype(np.int64)
        else:
            conn = np.array([[_index(f"{el.name}: connectivity node", k) for k in r] for r in raw.tolist()],
                            dtype=np.int64)
        srt = np.sort(conn, axis=1)
        dup = np.flatnonzero((srt[:, 1:] == srt[:, :-1]).any(axis=1))
        if dup.size:
            # the element would add its coupling onto one node twice (the native engine's band
            # bookkeeping assumes distinct rows): a degenerate element, never intended
            e = int(dup[0])
            raise ModelError(f"{el.name}: element {e} has the nodes {conn[e].tolist()}, with a node repeated; "
                             "every node of an element must be a different node")
        nn = len(self.node_vectors)
        if conn.min() < 0 or conn.max() >= nn:
            self._check_node(int(conn[(conn < 0) | (conn >= nn)][0]))
        for i in range(conn.shape[1]):  # one pass per local node and vector, not per element
            nodes = conn[:, i]
            for vec in el.node_dofs[i]:
                if vec != "r":
                    has = np.fromiter((vec in self.node_vectors[k] for k in nodes), bool, nodes.size)
                    if not has.all():
                        self._check_node(int(nodes[~has][0]), vec)
        n = conn.shape[0]
        section = _densities(el, dict(section))
        aliases = {a for target, pair in _BEAM_ALIASES.items() if target in el.params for a in pair}
        unknown = set(section) - set(el.params) - aliases
        if unknown:  # before "missing": a misspelt keyword is the likelier mistake (Inertia= for I=)
            raise ModelError(f"{el.name}: unknown section parameters {sorted(unknown)}; this element takes "
                             f"{', '.join(el.params)}" + (" (or E, A, I, rho for beams)" if aliases else ""))
        used = set()
        for target, (a, b) in _BEAM_ALIASES.items():
            if target not in el.params or a not in section or b not in section:
                continue
            if target in section:
                raise ModelError(f"{el.name}: {target} is given, and so are {a} and {b}, which make it: give "
                                 f"{target} or {a} and {b}, not both")
            section[target] = _finite_positive(a, section[a]) * _finite_positive(b, section[b])
            used |= {a, b}
        idle = sorted(k for k in set(section) & aliases - set(el.params) - used)
        if idle:
            raise ModelError(f"{el.name}: {', '.join(idle)} given but not used (every parameter it would make is "
                             f"given or lacks its partner: EA = E·A, EI = E·I, rhoA = rho·A); give each "
                             f"parameter once")
        geometry = set(el.manifest["geometry"])
        par = np.empty((n, len(el.params)))
        for j, p in enumerate(el.params):
            if p in section:
                val = section[p]
            elif p in geometry:
                val = self._geometry(el, conn, p)
            else:
                raise ModelError(f"{el.name}: section parameter {p!r} missing; give {', '.join(el.params)}"
                                 + (" (or E, A, I, rho for beams)" if "EA" in el.params else ""))
            arr = _floats(f"{el.name}: parameter {p}", val, (n,))
            if p == "nu":
                if not np.all(np.isfinite(arr)) or np.any(arr <= -1) or np.any(arr >= 0.5):
                    raise ModelError(f"{el.name}: Poisson ratio nu = {show(val)} must be in (−1, 0.5)")
            elif p in el.manifest["prototype"].get("signed_parameters", ()):  # e.g. triangle vertex coordinates
                if not np.all(np.isfinite(arr)):
                    raise ModelError(f"{el.name}: parameter {p} = {show(val)} is not finite")
            else:
                _finite_positive(p, arr)
            par[:, j] = arr
        if el.dim == 2 and len(el.node_reference) == 4:
            self._check_rectangles(el, conn, par)
        if "L" in section and "L" in geometry:
            self._check_lengths(el, conn, par[:, el.params.index("L")])
        es = ElementSet(el, conn, par, el.name)
        self.element_sets.append(es)
        return es

    def _check_rectangles(self, el: Element, conn: np.ndarray, par: np.ndarray) -> None:
        """Rectangle elements (BFS, ACM) need rectangular reference elements with sides a, b."""
        ref = np.array(el.node_reference)
        pos = np.array([[self.node_vectors[int(k)]["r"] for k in row] for row in conn])
        i0 = int(np.argmin(ref.sum(axis=1)))
        ia = int(np.argmin(np.abs(ref - (1, 0)).sum(axis=1)))
        ib = int(np.argmin(np.abs(ref - (0, 1)).sum(axis=1)))
        ic = int(np.argmin(np.abs(ref - (1, 1)).sum(axis=1)))
        ea, eb = pos[:, ia] - pos[:, i0], pos[:, ib] - pos[:, i0]
        la, lb = np.linalg.norm(ea, axis=1), np.linalg.norm(eb, axis=1)
        a, b = par[:, el.params.index("a")], par[:, el.params.index("b")]
        size = np.maximum(la, lb)
        with np.errstate(divide="ignore", invalid="ignore"):
            cos_all = np.abs(np.einsum("ij,ij->i", ea, eb)) / (la * lb)
        gap_all = np.linalg.norm(pos[:, ic] - pos[:, i0] - ea - eb, axis=1)
        bad = ((la * lb == 0) | ~(cos_all <= 1e-9) | (gap_all > 1e-9 * size)
               | (np.abs(la - a) > 1e-9 * size) | (np.abs(lb - b) > 1e-9 * size))
        for e in np.flatnonzero(bad)[:1]:  # the first offending element, with its numbers
            if la[e] * lb[e] == 0:
                raise ModelError(f"{el.name}: element {e} has zero area")
            cos = abs(ea[e] @ eb[e]) / (la[e] * lb[e])
            gap = np.linalg.norm(pos[e, ic] - pos[e, i0] - ea[e] - eb[e])
            if cos > 1e-9 or gap > 1e-9 * size[e]:
                raise ModelError(f"{el.name}: element {e} is not a rectangle (corner angle "
                                 f"{np.degrees(np.arccos(min(cos, 1.0))):.4g}°, corner gap {gap:.3g}); "
                                 "these elements are exact only on rectangular meshes")
            if abs(la[e] - a[e]) > 1e-9 * size[e] or abs(lb[e] - b[e]) > 1e-9 * size[e]:
                raise ModelError(f"{el.name}: element {e} has sides {la[e]:.6g} × {lb[e]:.6g} but a = {a[e]:.6g}, "
                                 f"b = {b[e]:.6g}")

    def _check_lengths(self, el: Element, conn: np.ndarray, L: np.ndarray) -> None:
        """A given reference length L must fit the end nodes: the chord c for a straight element, an
        arc for a curved one, so c ≤ L ≤ π/2 c (at most a half circle per element). Before, L = 5
        between nodes 1 m apart was taken (and the first frequency was 1.33 Hz instead of 2.91)."""
        pos = np.array([[self.node_vectors[int(k)]["r"] for k in row] for row in conn])
        c = np.linalg.norm(pos[:, -1] - pos[:, 0], axis=1)
        bad = np.flatnonzero((L < c * (1 - 1e-9)) | (L > np.pi / 2 * c * (1 + 1e-9)))
        if bad.size:
            e = int(bad[0])
            raise ModelError(f"{el.name}: element {e} has L = {L[e]:.6g}, but its end nodes are {c[e]:.6g} apart; L is "
                             f"the reference length (the distance of the nodes for a straight element, the arc, at "
                             f"most π/2 times it, for a curved one): leave L out to take it from the nodes")

    def _geometry(self, el: Element, conn: np.ndarray, p: str) -> np.ndarray:
        pos = np.array([[self.node_vectors[int(k)]["r"] for k in row] for row in conn])
        if p == "L":  # beams: chord length between the end nodes (mesh helpers pass arc lengths)
            return np.linalg.norm(pos[:, -1] - pos[:, 0], axis=1)
        if p in ("a", "b") and el.dim == 2:  # side lengths of rectangle elements from their corners
            ref = np.array(el.node_reference)
            i0 = int(np.argmin(ref.sum(axis=1)))
            i1 = int(np.argmin(np.abs(ref - ((1, 0) if p == "a" else (0, 1))).sum(axis=1)))
            return np.linalg.norm(pos[:, i1] - pos[:, i0], axis=1)
        raise ModelError(f"{el.name}: geometry parameter {p!r} must be given explicitly")

    # ------------------------------------------------------------------ constraints
    def fix(self, node: int, vector: str = "r", components: Iterable[int] | None = None,
            value: Sequence[float] | float | None = None) -> None:
        """Prescribe coordinates of ``node``'s ``vector`` (default: keep their reference values)."""
        node = self._check_node(node, vector)
        try:
            comps = list(range(self.m)) if components is None else [_index("component", c) for c in components]
        except TypeError:
            raise ModelError(f"components {show(components)} must be a list of component indices") from None
        vals = [None] * len(comps) if value is None else list(_floats(f"prescribed value of node {node} {vector}",
                                                                        value, (len(comps),)))
        for c, v in zip(comps, vals):
            if not 0 <= c < self.m:
                raise ModelError(f"component {c} out of range for m = {self.m}")
            if v is not None and not math.isfinite(v):
                raise ModelError(f"prescribed value {v} for node {node} {vector}.{COMPONENTS[c]} is not finite")
            key = (node, vector, c)
            if key in self.fixed:
                ref = float(self.node_vectors[node][vector][c])
                old = ref if self.fixed[key] is None else float(self.fixed[key])
                new = ref if v is None else float(v)
                if abs(old - new) > 1e-14 * (1 + abs(old)):
                    raise ModelError(f"node {node} {vector}.{COMPONENTS[c]} is prescribed twice with different "
                                     f"values ({old} and {new}): inconsistent boundary conditions")
            self.fixed[key] = v

    def clamp(self, node: int) -> None:
        """Clamp a point: fix r and the first-order slopes (r_x, r_y, r_z, r_n, d) of ``node`` — the one
        meaning of clamp (runtime.meshes.conditions: r and every slope the clamped set determines).
        A point determines no derivative of the slopes, so r_xx of a C² beam and r_xy of a plate corner
        stay free; a clamped edge (``conditions.clamp``) also fixes r_xy, which it determines. The
        transverse slopes r_y, r_z of a fully parameterised beam are its cross-section: clamping fixes them."""
        node = self._check_node(node)
        for vec in self.node_vectors[node]:
            if vec in ("r", "r_x", "r_y", "r_z", "r_n", "d"):
                self.fix(node, vec)

    def pin(self, node: int) -> None:
        """Fix the position of ``node`` (slopes free): a pin to the ground."""
        self.fix(node, "r")

    def joint(self, a: int, b: int, kind: str = "rigid") -> None:
        """Connect two nodes exactly: 'pin' shares r; 'rigid' shares every vector of both nodes."""
        a, b = self._check_node(a), self._check_node(b)
        if a == b:
            raise ModelError(f"joint({a}, {b}): a node cannot be joined to itself; give two different nodes")
        if kind == "pin":
            vecs = ("r",)
        elif kind == "rigid":
            if set(self.node_vectors[a]) != set(self.node_vectors[b]):
                raise ModelError(f"rigid joint {a}–{b}: the nodes carry different vectors")
            vecs = tuple(sorted(self.node_vectors[a]))
        else:
            raise ModelError(f"joint kind {kind!r}: use 'pin' or 'rigid'")
        for v in vecs:
            if not np.allclose(self.node_vectors[a][v], self.node_vectors[b][v], rtol=1e-12, atol=1e-12):
                raise ModelError(f"joint {a}–{b}: {v} differs at the reference "
                                 f"({show(self.node_vectors[a][v])} vs {show(self.node_vectors[b][v])}); joined coordinates must coincide")
        self.joints.append((a, b, vecs))

    # ------------------------------------------------------------------ loads
    def add_gravity(self, g: Sequence[float]) -> None:
        """Gravity acceleration vector (m components); the exact Q = Q_FEM ⊗ g of every element."""
        g = _floats("gravity", g)
        if g.shape != (self.m,) or not np.all(np.isfinite(g)):
            raise ModelError(f"gravity {show(g)} must be {self.m} finite components")
        self.gravity = g

    def add_rayleigh_damping(self, alpha_m: float = 0.0, beta_k: float = 0.0) -> None:
        """Rayleigh damping C = α_M M + β_K K(q_ref), K at the reference state (system/damping.py): a mode
        of circular frequency ω gets the damping ratio ζ = (α_M/ω + β_K ω)/2."""
        self.rayleigh = tuple(_damping_coefficient(f"Rayleigh damping {name}", v, "(a negative coefficient feeds "
                                                   "energy in); for target ratios use damping.rayleigh_coefficients")
                              for name, v in (("alpha_m", alpha_m), ("beta_k", beta_k)))

    def add_material_damping(self, element_set: ElementSet, alpha: float | dict[str, float]) -> None:
        """Kelvin–Voigt damping of an element set's material, from its generated damping kernels: the
        dissipation potential Ψ = Σ_t α_t ∫ ½ ėᵀ D_t ė in the rates of the strain measures of each energy
        term t (D_t its stiffness), so the viscous stress is α_t D_t ė. ``alpha`` (a time, s): one number
        for every term (Chrono's σ_v = α C : Ė), or {term: α} (beams: {"axial": α_a, "bending": α_b};
        Exudyn's axialDamping = α_a EA, bendingDamping = α_b EI; terms not named get 0). A mode of circular
        frequency ω dominated by one term gets ζ ≈ α ω / 2 (docs/damping.md)."""
        idx = self._set_index(element_set, "add_material_damping")
        el = element_set.element
        terms = el.damping_terms
        if not terms:
            raise ModelError(f"add_material_damping: element {el.name} has no Kelvin–Voigt damping kernels (plates and "
                             "the EAS/ANS shells have none yet; an element from an earlier ancfgen: regenerate it); "
                             "use add_rayleigh_damping instead")
        if isinstance(alpha, dict):
            unknown = sorted(set(alpha) - set(terms))
            if unknown:
                raise ModelError(f"add_material_damping: {el.name} has no energy term {', '.join(map(repr, unknown))}; "
                                 f"its terms are {', '.join(map(repr, terms))}")
            values = [alpha.get(t, 0.0) for t in terms]
        else:
            values = [alpha] * len(terms)
        row = [_damping_coefficient(f"material damping α of term {t!r}", v, "(a time in s; a negative one feeds "
                                    "energy in)") for t, v in zip(terms, values)]
        self.material_damping = [(i, a) for i, a in self.material_damping if i != idx]  # the last call counts
        self.material_damping.append((idx, np.tile(np.array(row), (element_set.n, 1))))

    def add_nodal_force(self, node: int, force: Sequence[float], vector: str = "r") -> None:
        """A dead force on the position of a node (or a generalised force on a slope vector)."""
        node = self._check_node(node, vector)
        f = _floats("nodal force", force)
        if f.shape != (self.m,) or not np.all(np.isfinite(f)):
            raise ModelError(f"nodal force {show(force)} must be {self.m} finite components")
        self.nodal_forces.append((node, vector, f))

    def _set_index(self, element_set: ElementSet, what: str) -> int:
        idx = next((i for i, es in enumerate(self.element_sets) if es is element_set), None)
        if idx is None:
            raise ModelError(f"{what}: that element set does not belong to this model")
        return idx

    def add_element_forces(self, element_set: ElementSet, Q) -> None:
        """Dead generalized forces per element, Q[e] in the element's coordinate order (n_el × ndof);
        e.g. the consistent load of a line load along a plate edge."""
        idx = self._set_index(element_set, "add_element_forces")
        Q = _floats("element forces", Q)
        if Q.shape != (element_set.n, element_set.element.ndof) or not np.all(np.isfinite(Q)):
            raise ModelError(f"element forces must be finite with shape {(element_set.n, element_set.element.ndof)}, "
                             f"got {Q.shape}")
        self.element_forces.append((idx, Q.copy()))

    def add_distributed_load(self, element_set: ElementSet, p: Sequence[float]) -> None:
        """A dead load per unit reference length (beams) or area (plates) on every element of a set."""
        idx = self._set_index(element_set, "add_distributed_load")
        p = _floats("distributed load", p, (element_set.n, self.m)).copy()
        if not np.all(np.isfinite(p)):
            raise ModelError("distributed load is not finite")
        self.distributed.append((idx, p))

    def build(self, check_memory: bool = True):
        """Number coordinates, eliminate constraints, assemble constant blocks → ``System``.

        ``check_memory``: refuse first (a ModelError saying what fits) a model whose build, or in a
        single process the serial solve of a plate or shell model, surely needs more memory than is
        available (runtime/system/validate.py: model_fits_in_memory)."""
        if check_memory:
            model_fits_in_memory(self, sum(len(v) for v in self.node_vectors) * self.m)
        return System(self)
