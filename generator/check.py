"""``ancfgen check ELEMENT``: the paper's invariants, verified on any generated element.

ELEMENT is a built-in element name, a generated element folder (or the name of one on
$ANCFGEN_ELEMENT_PATH), or a prototype definition file (``.py``; its elements are generated into a
temporary folder first). The checks need both the compiled kernels and the definition the folder
was generated from:

- built-in elements: the definition comes from the registry (``registry.builtin_specs()``); a
  built-in that has not been generated is generated into a temporary folder;
- a folder of a user element: ``--prototype FILE``, else the file named in its manifest
  (``defined_in``, a file name only) is looked for next to the folder (in the folder's parent,
  then its grandparent), then in the current directory.

One line per check: PASS/FAIL (or SKIP, WARN), what is measured, the measured number and the
tolerance. Exit code 0 when nothing failed, 1 otherwise (2: the element or its definition cannot
be found). ``--json`` prints machine-readable results; ``--markdown FILE`` writes a report.

The checks (tolerances in ``TOLERANCES``; "relative" means max|a − b| divided by the largest entry
of the reference quantity b — or, where that quantity vanishes (the force and strains of the
stress-free state, the energy of a rigid motion), by the size it has for the deformations tested,
from the stiffness scale max|K(q0)| and the element size Lc):

1. the generated folder is the definition's (spec hash), and its C source is the generated one;
2. Kronecker property φ_j(s_i) = δ_ij (symbolic) and polynomial completeness of span(s) (the
   largest complete degree, symbolic; ≥ ``Prototype.completeness`` if declared, else ≥ 1);
3. M_ANC = ∫ρ SᵀS = M_FEM ⊗ I_m (symbolic, exact) and on the compiled mass kernel;
4. Q_ANC = ∫ρ Sᵀ g = Q_FEM ⊗ g (symbolic, exact) and on the compiled load kernel;
5. zero strain energy and force under random finite rigid rotations and translations of the
   straight/flat reference;
6. at that reference, the transverse blocks of the exact Jacobian equal K_FEM, the in-plane block
   equals the conventional axial/membrane stiffness and the cross blocks vanish;
7. natural frequencies of a small ANCF mesh (beams: a 3-element cantilever; rectangles: a 2×1
   patch clamped along x = 0; otherwise one element with its x = x_min nodes clamped) equal those of
   the conventional FEM mesh assembled from K_FEM and M_FEM with the same constraints;
8. central finite differences energy → force and force → Jacobian at random large-deformation
   states (straight and curved references); the Jacobian is symmetric;
9. the compiled kernels agree with the pre-CSE formulas (generator/reference.py) at random states.
"""
from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import sympy as sp

# Material and geometry values used by the checks, by kernel parameter name; any other parameter
# gets a value in [1, 2) derived from its position. Moderate ratios (EA/EI ≈ 30) keep the
# large-deformation finite differences well conditioned.
PARAMETER_VALUES = {"L": 0.9, "a": 1.1, "b": 0.8, "EA": 40.0, "EI": 1.3, "rhoA": 0.8,
                    "E": 2.0, "nu": 0.3, "h": 0.05, "rhoh": 0.7,
                    # triangles: a general counter-clockwise triangle with two vertices (and the edge
                    # between them) at x = x_min, which the element-level frequency check clamps;
                    # Morley's edge signs σ_i of both kinds
                    "x1": 0.2, "y1": 0.1, "x2": 1.3, "y2": 0.4, "x3": 0.2, "y3": 1.0,
                    "sigma1": 1.0, "sigma2": -1.0, "sigma3": 1.0}

TOLERANCES = {
    "mass_kernel": 1e-13, "load_kernel": 1e-13,
    "rigid_energy": 1e-10, "rigid_force": 1e-10,
    "linear_transverse": 1e-10, "linear_inplane": 1e-10,
    "frequencies": 1e-8,
    "fd_force": 1e-6, "fd_jacobian": 1e-6, "symmetry": 1e-12,
    "reference": 1e-11,
}

N_RIGID = 8  # random rigid motions
N_STATES = 3  # random large-deformation states (the first with the straight reference)
AMPLITUDE = 0.3  # size of the random deformation, relative to the element size


@dataclass
class Check:
    id: str
    name: str
    status: str  # "pass" | "fail" | "skip" | "warn" (only "fail" fails)
    value: float | None = None
    relation: str = "≤"
    tolerance: float | None = None
    measure: str = ""  # what ``value`` is
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.status != "fail"

    def as_dict(self) -> dict:
        return {"id": self.id, "name": self.name, "status": self.status, "passed": self.passed,
                "value": _json_number(self.value), "relation": self.relation,
                "tolerance": _json_number(self.tolerance), "measure": self.measure, "detail": self.detail}


def _json_number(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else str(v)


def _judge(id: str, name: str, value: float, tol: float, measure: str, detail: str = "", relation: str = "≤") -> Check:
    v = float(value)
    ok = (v <= tol) if relation == "≤" else (v >= tol) if relation == "≥" else (v == tol)
    return Check(id, name, "pass" if ok and math.isfinite(v) else "fail", v, relation, tol, measure, detail)


def _rel(a, b) -> float:
    """max|a − b| / max|b| (max|b| floored at the smallest normal double)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), np.finfo(float).tiny)) if b.size else 0.0


# --------------------------------------------------------------------------- the element under test
@dataclass
class Subject:
    spec: object  # ElementSpec (as transformed: generator parameters substituted)
    deriv: object  # Derivation
    element: object  # runtime Element
    folder: Path
    definition: str  # where the definition came from
    notes: list[str] = field(default_factory=list)

    # Filled in by prepare()
    par: np.ndarray | None = None
    subs: dict | None = None
    q0: np.ndarray | None = None
    e0: np.ndarray | None = None
    K0: np.ndarray | None = None
    # reference quantities that more than one check needs (e.g. a continuum prototype's stiffness)
    cache: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def m(self) -> int:
        return self.spec.m

    @property
    def proto(self):
        return self.spec.prototype

    @property
    def dim(self) -> int:
        return self.proto.domain.dim


def parameter_values(params: list[sp.Symbol]) -> np.ndarray:
    return np.array([PARAMETER_VALUES.get(p.name, 1.0 + ((0.37 * (k + 1)) % 1.0)) for k, p in enumerate(params)])


def characteristic_length(s: Subject) -> float:
    geo = [float(s.subs[g]) for g in s.proto.domain.geometry]
    return max(geo) if geo else 1.0


def derivative_order(kind: str) -> int:
    from .prototype import DOF_KINDS
    order = DOF_KINDS[kind][0]
    return 1 if order is None else sum(order)


def reference_state(s: Subject) -> np.ndarray:
    """q of the straight/flat stress-free reference r(X) = (x, 0[, 0]) or (x, y, 0): each DOF
    functional applied to each component of the reference map."""
    dom, m = s.proto.domain, s.m
    comps = [sp.sympify(c) for c in dom.coordinates] + [sp.Integer(0)] * (m - dom.dim)
    q = []
    for d in s.proto.dofs:
        for k in range(m):
            q.append(float(sp.sympify(d.apply(comps[k], dom, s.proto.nodes[d.node])).subs(s.subs)))
    return np.array(q)


def coordinate_scales(s: Subject) -> np.ndarray:
    """Natural size of each coordinate: Lc for positions, 1 for slopes, 1/Lc for second derivatives."""
    Lc = characteristic_length(s)
    return np.repeat([Lc ** (1 - derivative_order(d.kind)) for d in s.proto.dofs], s.m)


def is_position(s: Subject) -> np.ndarray:
    return np.repeat([d.kind == "w" for d in s.proto.dofs], s.m)


def random_rotation(m: int, rng: np.random.Generator) -> np.ndarray:
    if m == 2:
        th = rng.uniform(-np.pi, np.pi)
        return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def rigid_motion(s: Subject, q: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Rotate every nodal vector by R and translate the positions by c."""
    Q = q.reshape(-1, s.m) @ R.T
    Q[is_position(s)[::s.m]] += c
    return Q.ravel()


def clean_e0(s: Subject, e0: np.ndarray) -> np.ndarray:
    """Like the runtime's assembly: a magnitude-type measure of a straight reference is exactly 0."""
    e0 = np.array(e0, float).reshape(-1)
    Lc = characteristic_length(s)
    for t in s.element.terms:
        if t.kind == "magnitude":
            sl = e0[t.offset:t.offset + t.nqp * t.nmeas]
            sl[np.abs(sl) * Lc < 1e-9] = 0.0
    return e0


def prepare(s: Subject) -> None:
    s.par = parameter_values(s.deriv.params)
    s.subs = {p: sp.nsimplify(v) for p, v in zip(s.deriv.params, s.par)}  # exact rationals: symbolic checks stay exact
    s.q0 = reference_state(s)
    s.e0 = clean_e0(s, s.element.measures(s.q0, s.par)[0])
    s.K0 = s.element.force_jacobian(s.q0, s.e0, s.par)[1][0]


def numeric(s: Subject, M) -> np.ndarray:
    M = sp.Matrix(M)
    defs = getattr(s.proto.domain, "constant_definitions", ())  # a domain's named constants (Triangle: b_i, Δ, …)
    if defs:
        vals = dict(s.subs)
        for c, d in defs:  # in dependency order: exact values at the check's parameters
            vals[c] = sp.sympify(d).xreplace(vals)
        M = M.xreplace({c: vals[c] for c, _ in defs})
    return np.array(M.subs(s.subs).evalf(30), dtype=float)


def random_states(s: Subject, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(q, e0, label): large deformations of a rotated reference; the first with the straight
    reference's e0, the others measured from a randomly curved reference."""
    sc = coordinate_scales(s)
    Lc = characteristic_length(s)
    out = []
    for k in range(N_STATES):
        R = random_rotation(s.m, rng)
        c = rng.uniform(-1, 1, s.m) * Lc
        q = rigid_motion(s, s.q0 + AMPLITUDE * sc * rng.uniform(-1, 1, s.q0.size), R, c)
        if k == 0:
            out.append((q, s.e0, "straight reference"))
        else:
            qr = s.q0 + 0.5 * AMPLITUDE * sc * rng.uniform(-1, 1, s.q0.size)
            out.append((q, s.element.measures(qr, s.par)[0], "curved reference"))
    return out


# --------------------------------------------------------------------------- checks
def check_definition(s: Subject) -> list[Check]:
    man = s.element.manifest
    out = []
    same = man.get("spec_hash") == s.spec.hash()
    out.append(Check("definition", "generated folder matches its definition (spec hash)", "pass" if same else "fail",
                     0.0 if same else 1.0, "=", 0.0, "differing hashes",
                     "" if same else f"manifest {str(man.get('spec_hash'))[:12]}…, definition {s.spec.hash()[:12]}…: "
                                     "regenerate the element (or pass the right --prototype)"))
    expected = man.get("files", {}).get(f"{s.element.name}.c")
    actual = hashlib.sha256(s.element.c_source.encode()).hexdigest()
    edited = expected is not None and expected != actual
    out.append(Check("source", "C source is the generated one (SHA-256 in the manifest)", "warn" if edited else "pass",
                     1.0 if edited else 0.0, "=", 0.0, "edited files",
                     f"{s.element.name}.c was edited after generation: the checks below test the edited kernels"
                     if edited else ""))
    return out


def _kronecker_matrix(s: Subject) -> sp.Matrix:
    p = s.proto
    # DOF j applied to basis function i of its own field (w, or e.g. ψ for a rotation DOF)
    return sp.Matrix(len(p.dofs), p.n, lambda j, i: sp.sympify(p.interpolation_value(j, i)))


def d_apply(p, j: int, f) -> sp.Expr:
    d = p.dofs[j]
    return sp.sympify(d.apply(sp.sympify(f), p.domain, p.nodes[d.node]))


def check_kronecker(s: Subject) -> list[Check]:
    D = _kronecker_matrix(s) - sp.eye(s.proto.n)
    bad = [(j, i) for j in range(D.rows) for i in range(D.cols) if sp.simplify(D[j, i]) != 0]
    val = float(np.max(np.abs(numeric(s, D)))) if D.rows else 0.0
    detail = ""
    if bad:
        j, i = bad[0]
        d = s.proto.dofs[j]
        detail = (f"{len(bad)} entries differ, first DOF {j + 1} ({d.kind} at node {d.node + 1}) applied to s{i + 1} "
                  f"= {sp.simplify(D[j, i] + (1 if i == j else 0))}")
    return [Check("kronecker", "Kronecker property φ_j(s_i) = δ_ij (symbolic)", "fail" if bad else "pass", val, "=", 0.0,
                  "max |φ_j(s_i) − δ_ij|", detail)]


def _monomials(coords, degree: int):
    for powers in itertools.product(range(degree + 1), repeat=len(coords)):
        if sum(powers) == degree:
            yield sp.Mul(*[c ** k for c, k in zip(coords, powers)])


def completeness_degree(proto) -> tuple[int, sp.Expr | None]:
    """(p, first monomial of degree p + 1 that span(s) does not reproduce): the interpolant
    Σ_j φ_j(f) s_j of every monomial f of total degree ≤ p is f itself (exact, symbolic)."""
    coords = list(proto.domain.coordinates)
    # A domain may write shape functions in its own coordinates (Triangle: area coordinates) and give
    # its canonical form for identity tests (``reduce``); otherwise polynomials in x, y and sp.expand.
    gens = coords + list(getattr(proto.domain, "local_coordinates", ()))
    reduce = getattr(proto.domain, "reduce", sp.expand)
    top = max(sp.Poly(sp.expand(f), *gens).total_degree() for f in proto.shape_functions)
    found = -1
    for deg in range(top + 2):
        for f in _monomials(coords, deg):
            interp = sum((d_apply(proto, j, f) * sp.sympify(s) for j, s in enumerate(proto.shape_functions)),
                         sp.Integer(0))
            diff = reduce(interp - f)
            if diff != 0 and sp.simplify(diff) != 0:
                return found, f
        found = deg
    return found, None


def check_completeness(s: Subject) -> list[Check]:
    found, first = completeness_degree(s.proto)
    declared = getattr(s.proto, "completeness", None)
    need = 1 if declared is None else int(declared)
    src = f"declared Prototype.completeness = {declared}" if declared is not None else "no degree declared: need ≥ 1"
    detail = f"{src}; first missing monomial: {first}" if first is not None else src
    return [_judge("completeness", "polynomial completeness of span(s) (complete degree, symbolic)", found, need,
                   "complete degree", detail, relation="≥")]


def _integrate_products(s: Subject) -> dict[tuple[int, int], sp.Expr]:
    dom, sf = s.proto.domain, [sp.sympify(f) for f in s.proto.shape_functions]
    return {(i, j): dom.integrate(sf[i] * sf[j]) for i in range(len(sf)) for j in range(i, len(sf))}


def check_mass(s: Subject) -> list[Check]:
    """∫ρ SᵀS over the domain, entry by entry from S = s ⊗ I (transform.py), vs M_FEM ⊗ I."""
    m, N = s.m, s.proto.n
    S = s.deriv.element.S()
    rho = s.spec.energy.density
    dom = s.proto.domain
    cache: dict[sp.Expr, sp.Expr] = {}
    M_def = sp.zeros(N * m, N * m)
    for a in range(N * m):
        for b in range(a, N * m):
            prod = sum((S[k, a] * S[k, b] for k in range(m)), sp.Integer(0))
            if prod == 0:
                continue
            # the m components of one pair s_i s_j give the same product. Not expanded here: every
            # domain's integrate takes products as they come (derive passes s_i s_j unexpanded),
            # and expanding a composite element's piecewise products took most of this check's time
            if prod not in cache:
                cache[prod] = dom.integrate(prod)
            M_def[a, b] = M_def[b, a] = rho * cache[prod]
    M_anc = sp.kronecker_product(s.deriv.M_FEM, sp.eye(m))
    diff = M_def - M_anc
    nbad = sum(1 for e in diff if sp.simplify(e) != 0)
    out = [Check("mass_symbolic", "M_ANC = ∫ρ SᵀS equals M_FEM ⊗ I (symbolic, exact)", "fail" if nbad else "pass",
                 float(nbad), "=", 0.0, "entries that differ", f"{N * m}×{N * m} entries compared")]
    Mk = s.element.mass(s.par)[0]
    Mn = np.kron(numeric(s, s.deriv.M_FEM), np.eye(m))
    out.append(_judge("mass_kernel", "compiled mass kernel equals M_FEM ⊗ I", _rel(Mk, Mn), TOLERANCES["mass_kernel"],
                      "relative max difference"))
    return out


def check_load(s: Subject, rng: np.random.Generator) -> list[Check]:
    m, N = s.m, s.proto.n
    S = s.deriv.element.S()
    rho = s.spec.energy.density
    g = sp.Matrix(sp.symbols(f"g0:{m}", real=True))
    dom = s.proto.domain
    # ∫ρ Sᵀ g, entry by entry (g a symbolic constant vector).
    Q_def = sp.Matrix([rho * dom.integrate(sp.expand(sum((S[k, a] * g[k] for k in range(m)), sp.Integer(0))))
                       for a in range(N * m)])
    Q_anc = sp.Matrix([s.deriv.Q_FEM[i] * g[k] for i in range(N) for k in range(m)])
    nbad = sum(1 for e in (Q_def - Q_anc) if sp.simplify(e) != 0)
    out = [Check("load_symbolic", "Q_ANC = ∫ρ Sᵀg equals Q_FEM ⊗ g (symbolic, exact)", "fail" if nbad else "pass",
                 float(nbad), "=", 0.0, "entries that differ")]
    gv = rng.normal(size=m)
    gv /= np.linalg.norm(gv)
    rho_v = float(s.par[[p.name for p in s.deriv.params].index(rho.name)])
    Qk = s.element.distributed_load(s.par, rho_v * gv)[0]
    Qn = np.kron(numeric(s, s.deriv.Q_FEM).reshape(-1), gv)
    out.append(_judge("load_kernel", "compiled load kernel (p = ρg) equals Q_FEM ⊗ g", _rel(Qk, Qn),
                      TOLERANCES["load_kernel"], "relative max difference", "random unit direction g"))
    return out


def check_rigid(s: Subject, rng: np.random.Generator) -> list[Check]:
    Lc = characteristic_length(s)
    kscale = float(np.max(np.abs(s.K0)))
    qs = [rigid_motion(s, s.q0, np.eye(s.m), rng.uniform(-2, 2, s.m) * Lc)]
    qs += [rigid_motion(s, s.q0, random_rotation(s.m, rng), rng.uniform(-2, 2, s.m) * Lc) for _ in range(N_RIGID)]
    qs = np.array(qs)
    U = s.element.energy(qs, s.e0, s.par)
    f = s.element.force(qs, s.e0, s.par)
    fj, _ = s.element.force_jacobian(qs, s.e0, s.par)
    det = f"{len(qs)} motions (one pure translation), stiffness scale max|K(q0)| = {kscale:.3g}, length {Lc:g}"
    return [
        _judge("rigid_energy", "zero strain energy under finite rigid motions", float(np.max(np.abs(U))) / (kscale * Lc**2),
               TOLERANCES["rigid_energy"], "max |U| / (max|K0| Lc²)", det),
        _judge("rigid_force", "zero elastic force under finite rigid motions",
               max(float(np.max(np.abs(f))), float(np.max(np.abs(fj)))) / (kscale * Lc), TOLERANCES["rigid_force"],
               "max |f| / (max|K0| Lc)", "force and jacobian kernels"),
    ]


def exact_points_needed(s: Subject, kname: str) -> list[int]:
    """The quadrature order that integrates the conventional stiffness ``kname`` exactly: Gauss points
    per direction (intervals, rectangles), or, for domains with rules by polynomial degree (triangles,
    sub-triangles: ``polynomial_degree``), the degree of the product of two of its functions."""
    dom = s.proto.domain
    _, rows, _ = s.spec.energy.linear_stiffness[kname]
    from .derive import quantity_functions
    orders = {o for row in rows for _, o in row}
    if hasattr(dom, "polynomial_degree"):
        return [2 * max(dom.polynomial_degree(f) for o in orders for f in quantity_functions(s.proto, o))]
    need = []
    for c in dom.coordinates:
        deg = 0
        for o in orders:
            degs = [sp.Poly(sp.expand(f), *dom.coordinates).degree(c) for f in quantity_functions(s.proto, o)]
            deg = max(deg, max(max(degs), 0))
        need.append(math.ceil((2 * deg + 1) / 2))
    return need


def _quadrature_hint(s: Subject, kname: str) -> str:
    """Why a linearisation identity may fail: the energy term that carries ``kname`` (the one with the
    fewest derivatives among those containing all of kname's) integrates it inexactly."""
    need = max(exact_points_needed(s, kname))
    _, rows, _ = s.spec.energy.linear_stiffness[kname]
    orders = {o for row in rows for _, o in row}
    terms = sorted((t for t in s.spec.energy.terms if orders <= set(t.derivatives)), key=lambda t: len(t.derivatives))
    if not terms or s.spec.order(terms[0].name) >= need:
        return ""
    t = terms[0]
    what = "a rule of degree" if hasattr(s.proto.domain, "polynomial_degree") else "Gauss points per direction"
    return (f"; term {t.name} uses {what} {s.spec.order(t.name)}, {kname} needs ≥ {need} to be "
            f"integrated exactly: ElementSpec(quadrature={{'{t.name}': {need}}})")


def bending_acts_in_plane(s: Subject) -> bool:
    """Whether, at the stress-free reference, some strain measure varies to first order with an
    in-plane component of a derivative that K_FEM uses (r''_x of a beam, r_xx,x of a plate) — true
    for linearised bending (κ_k = r_xx,k), false for the exact curvature (∂κ/∂r'' = normal)."""
    from .energy import quantity_symbols, split_quantity
    _, rows, _ = s.spec.energy.linear_stiffness["K_FEM"]
    orders = {o for row in rows for _, o in row}
    # Quantities that the in-plane (axial/membrane) stiffness uses too are not bending-only: the shear
    # beam's K_FEM has r' (shear γ = w' − ψ), whose in-plane component is the axial strain.
    orders -= {o for k, (_, rws, _) in s.spec.energy.linear_stiffness.items() if k != "K_FEM" for row in rws for _, o in row}
    for t in s.spec.energy.terms:
        u0 = {}
        for key in t.derivatives:
            vec, d = split_quantity(key)
            if vec != "r":  # the director's reference value is r_x of the straight reference (e1)
                d = tuple(a + (1 if c == 0 else 0) for c, a in enumerate(d))
            for k, sym in enumerate(quantity_symbols(key, s.m)):
                u0[sym] = 1 if (k < s.dim and sum(d) == 1 and d[k] == 1) else 0
        for d in t.derivatives:
            if d not in orders:
                continue
            for k, sym in enumerate(quantity_symbols(d, s.m)):
                if k < s.dim and any(sp.simplify(sp.diff(e, sym).subs(u0)) != 0 for e in t.measures):
                    return True
    return False


def check_linear(s: Subject) -> list[Check]:
    if getattr(s.spec.energy, "continuum", False):  # body prototypes (generator/continuum.py)
        from .continuum import check_linear_continuum
        return check_linear_continuum(s)
    m, dim = s.m, s.dim
    K = s.K0
    Kf = s.deriv.K_FEM
    out = []
    blk = lambda k, l: K[k::m, l::m]  # noqa: E731  (N×N block of components k, l)
    transverse = list(range(dim, m))
    inplane = list(range(dim))
    cross = max(float(np.max(np.abs(blk(k, l)))) for k in range(m) for l in range(m)
                if k != l and (k in transverse or l in transverse))
    cross_rel = cross / max(float(np.max(np.abs(K))), np.finfo(float).tiny)
    if "K_FEM" in Kf:
        Kn = numeric(s, Kf["K_FEM"])
        err = max(_rel(blk(k, k), Kn) for k in transverse)
        val = max(err, cross_rel)
        names = "xyz"
        det = (f"components {', '.join(names[k] for k in transverse)} vs K_FEM (relative {err:.2g}); "
               f"cross blocks {cross_rel:.2g}")
        if val > TOLERANCES["linear_transverse"]:
            det += _quadrature_hint(s, "K_FEM")
        out.append(_judge("linear_transverse", "transverse block of K(q0) equals K_FEM ⊗ (transverse unit vector)",
                          val, TOLERANCES["linear_transverse"], "relative max difference", det))
    else:
        out.append(Check("linear_transverse", "transverse block of K(q0) equals K_FEM ⊗ (transverse unit vector)",
                         "skip", detail="the energy model gives no conventional K_FEM"))
    ref = None
    if dim == 1 and "K_axial" in Kf:
        ref, what = numeric(s, Kf["K_axial"]), "K_axial"
    elif dim == 2 and all(k in Kf for k in ("K_uu", "K_vv", "K_uv")):
        Kuv = numeric(s, Kf["K_uv"])
        ref = np.block([[numeric(s, Kf["K_uu"]), Kuv], [Kuv.T, numeric(s, Kf["K_vv"])]])
        what = "K_membrane = [[K_uu, K_uv], [K_uvᵀ, K_vv]]"
    if ref is None:
        out.append(Check("linear_inplane", "in-plane block of K(q0) equals the axial/membrane stiffness", "skip",
                         detail="the energy model gives no conventional in-plane stiffness"))
    else:
        Kin = np.block([[blk(k, l) for l in inplane] for k in inplane])
        val = _rel(Kin, ref)
        det = f"vs {what}"
        if "K_FEM" in Kf and bending_acts_in_plane(s):
            # A linearised-bending model (the paper's K_ANC,lin = K_FEM ⊗ I_m + membrane) puts the
            # bending stiffness on the in-plane components too.
            val = _rel(Kin, ref + np.kron(np.eye(dim), numeric(s, Kf["K_FEM"])))
            det = f"vs {what} + K_FEM ⊗ I_{dim} (the energy's bending measures act on every component)"
        if val > TOLERANCES["linear_inplane"]:
            det += _quadrature_hint(s, "K_axial" if dim == 1 else "K_uu")
        out.append(_judge("linear_inplane", "in-plane block of K(q0) equals the axial/membrane stiffness", val,
                          TOLERANCES["linear_inplane"], "relative max difference", det))
    return out


# ---- natural frequencies
def _mesh_layout(s: Subject):
    """(element offsets, description, use the runtime Model?)."""
    from .domain import Interval, Rectangle
    dom = s.proto.domain
    has_normal = any(d.kind == "w_n" for d in s.proto.dofs)
    every_node_has_w = all(any(d.kind == "w" for d in s.proto.dofs_of_node(i)) for i in range(len(s.proto.nodes)))
    if isinstance(dom, Interval) and not has_normal and every_node_has_w:
        Lv = float(s.subs[dom.L])
        return [(e * Lv,) for e in range(3)], "3-element cantilever (runtime Model) vs FEM mesh of K_FEM, M_FEM", True
    if isinstance(dom, Rectangle) and not has_normal and every_node_has_w:
        av = float(s.subs[dom.a])
        return ([(0.0, 0.0), (av, 0.0)], "2×1 plate patch clamped along x = 0 (runtime Model) vs FEM mesh of "
                                          "K_FEM, M_FEM", True)
    return [tuple([0.0] * dom.dim)], ("element level: one element, nodes at x = x_min clamped (kernels "
                                      "directly) vs the FEM element"), False


def _node_points(s: Subject) -> list[tuple[float, ...]]:
    return [tuple(float(sp.sympify(node[c]).subs(s.subs)) for c in s.proto.domain.coordinates) for node in s.proto.nodes]


def frequency_pair(s: Subject) -> tuple[np.ndarray, np.ndarray, str]:
    """(ANCF transverse ω², FEM ω², description) of the same small mesh with the same constraints."""
    import scipy.linalg as sla
    m, dim, proto = s.m, s.dim, s.proto
    offsets, desc, use_model = _mesh_layout(s)
    pts = _node_points(s)
    # Global nodes by position; the straight/flat reference is one linear map, so every element
    # sees the same nodal vectors at a shared node.
    gnodes: dict[tuple, int] = {}
    conn = []
    for off in offsets:
        row = []
        for i, p in enumerate(pts):
            key = tuple(round(a + b, 10) for a, b in zip(p, off))
            row.append(gnodes.setdefault(key, len(gnodes)))
        conn.append(row)
    xmin = min(k[0] for k in gnodes)
    clamped = {g for k, g in gnodes.items() if abs(k[0] - xmin) < 1e-12}
    free_kinds = {"w_xx"}  # a clamp fixes value and slopes; the curvature at the support stays free

    # FEM mesh: DOFs (global node, kind)
    fem_index: dict[tuple[int, str], int] = {}
    for row in conn:
        for d in proto.dofs:
            fem_index.setdefault((row[d.node], d.kind), len(fem_index))
    nf = len(fem_index)
    Kfem, Mfem = numeric(s, s.deriv.K_FEM["K_FEM"]), numeric(s, s.deriv.M_FEM)
    KG, MG = np.zeros((nf, nf)), np.zeros((nf, nf))
    for row in conn:
        idx = [fem_index[(row[d.node], d.kind)] for d in proto.dofs]
        KG[np.ix_(idx, idx)] += Kfem
        MG[np.ix_(idx, idx)] += Mfem
    fixed_fem = {i for (g, kind), i in fem_index.items() if g in clamped and kind not in free_kinds}
    keep = [i for i in range(nf) if i not in fixed_fem]
    w2_fem = sla.eigh(KG[np.ix_(keep, keep)], MG[np.ix_(keep, keep)], eigvals_only=True)

    el = s.element
    if use_model:
        from ancfgen.runtime.eigen import natural_frequencies
        from ancfgen.runtime.model import Model
        model = Model(m)
        vectors: dict[int, dict[str, np.ndarray]] = {}
        for off, row in zip(offsets, conn):
            for j, d in enumerate(proto.dofs):
                v = s.q0[j * m:(j + 1) * m].copy()
                if d.kind == "w":
                    v[:dim] += off
                vectors.setdefault(row[d.node], {})[d.ancf_name] = v
        for g in range(len(gnodes)):
            assert model.add_node(**{k: tuple(v) for k, v in vectors[g].items()}) == g
        model.add_elements(el, conn, **{p.name: float(v) for p, v in zip(s.deriv.params, s.par)})
        kind_of = {d.ancf_name: d.kind for d in proto.dofs}
        for g in sorted(clamped):
            for vec in sorted(vectors[g]):
                if kind_of[vec] not in free_kinds:
                    model.fix(g, vec)
        system = model.build()
        modes = natural_frequencies(system, n_modes=len(system.free), dense=True)
        comp = np.zeros(system.n, int)
        for (node, vec, c), gi in system.slot_of.items():
            comp[gi] = c
        sh = modes.shapes
        frac = np.sum(sh[comp >= dim] ** 2, axis=0) / np.maximum(np.sum(sh ** 2, axis=0), 1e-300)
        w2_ancf = np.sort(modes.omega[frac > 0.5] ** 2)
    else:
        M = el.mass(s.par)[0]
        fixed = {j * m + k for j, d in enumerate(proto.dofs) if conn[0][d.node] in clamped and d.kind not in free_kinds
                 for k in range(m)}
        keep = [c for c in range(el.ndof) if c not in fixed]
        w2, V = sla.eigh(s.K0[np.ix_(keep, keep)], M[np.ix_(keep, keep)])
        comp = np.array([c % m for c in keep])
        frac = np.sum(V[comp >= dim] ** 2, axis=0) / np.sum(V ** 2, axis=0)
        w2_ancf = np.sort(w2[frac > 0.5])
    return w2_ancf, np.sort(w2_fem), desc


def check_frequencies(s: Subject) -> list[Check]:
    if getattr(s.spec.energy, "continuum", False):
        from .continuum import check_frequencies_continuum
        return check_frequencies_continuum(s)
    if "K_FEM" not in s.deriv.K_FEM:
        return [Check("frequencies", "natural frequencies: ANCF mesh equals conventional FEM mesh", "skip",
                      detail="the energy model gives no conventional K_FEM")]
    w2_ancf, w2_fem, desc = frequency_pair(s)
    copies = s.m - s.dim
    expected = np.repeat(np.sqrt(np.clip(w2_fem, 0, None)), copies)
    got = np.sqrt(np.clip(w2_ancf, 0, None))
    if got.size != expected.size:
        return [Check("frequencies", "natural frequencies: ANCF mesh equals conventional FEM mesh", "fail", float("inf"),
                      "≤", TOLERANCES["frequencies"], "max relative difference",
                      f"{desc}: {got.size} transverse ANCF modes but {expected.size} FEM modes (×{copies})")]
    rel = float(np.max(np.abs(got - expected) / expected))
    low = ", ".join(f"{w:.6g}" for w in expected[::copies][:4])
    det = f"{desc}; all {expected.size // copies} FEM modes (×{copies} transverse directions), lowest ω = {low}"
    if not rel <= TOLERANCES["frequencies"]:
        det += _quadrature_hint(s, "K_FEM")
    return [_judge("frequencies", "natural frequencies: ANCF mesh equals conventional FEM mesh", rel,
                   TOLERANCES["frequencies"], "max relative difference", det)]


# ---- finite differences
def check_finite_differences(s: Subject, states) -> list[Check]:
    el = s.element
    sc = coordinate_scales(s)
    h = 1e-6 * sc
    n = el.ndof
    ef = ej = asym_k = asym_fd = 0.0
    for q, e0, _ in states:
        P = q + np.diag(h)
        Mn = q - np.diag(h)
        both = np.vstack([P, Mn])
        U = el.energy(both, e0, s.par)
        f_fd = (U[:n] - U[n:]) / (2 * h)
        f = el.force(q, e0, s.par)[0]
        ef = max(ef, _rel(f_fd, f))
        F = el.force(both, e0, s.par)
        K_fd = ((F[:n] - F[n:]) / (2 * h)[:, None]).T  # column c = ∂f/∂q_c
        _, K = el.force_jacobian(q, e0, s.par)
        K = K[0]
        ej = max(ej, _rel(K_fd, K))
        kmax = max(float(np.max(np.abs(K))), np.finfo(float).tiny)
        asym_k = max(asym_k, float(np.max(np.abs(K - K.T))) / kmax)
        asym_fd = max(asym_fd, float(np.max(np.abs(K_fd - K_fd.T))) / kmax)
    det = f"{len(states)} random states (rotated, deformation {AMPLITUDE:g} × element size; straight and curved references), h = 1e-6 × coordinate size"
    return [
        _judge("fd_force", "central differences: energy → force", ef, TOLERANCES["fd_force"],
               "relative max difference", det),
        _judge("fd_jacobian", "central differences: force → Jacobian", ej, TOLERANCES["fd_jacobian"],
               "relative max difference", det),
        _judge("symmetry", "Jacobian symmetric", asym_k, TOLERANCES["symmetry"], "max |K − Kᵀ| / max|K|",
               f"finite-difference Jacobian: {asym_fd:.2g}"),
    ]


# ---- compiled vs pre-CSE reference
def check_reference(s: Subject, states, rng: np.random.Generator, ref=None) -> list[Check]:
    """The compiled kernels against the pre-CSE formulas (``ref``: a ReferenceElement of s.deriv,
    built here if not given; ``sync`` compares two kernel sets with one)."""
    from .reference import ReferenceElement
    ref = ref if ref is not None else ReferenceElement(s.deriv)
    el = s.element
    tol = TOLERANCES["reference"]
    errs = {"energy": 0.0, "force": 0.0, "jacobian": 0.0, "measures": 0.0}
    # Relative to max(|reference value|, the size that value has for the deformations tested), so
    # that the zero force and measures of the stress-free state compare round-off with round-off.
    Lc, kscale = characteristic_length(s), float(np.max(np.abs(s.K0)))
    floor = {"energy": AMPLITUDE ** 2 * kscale * Lc ** 2, "force": AMPLITUDE * kscale * Lc,
             "jacobian": kscale, "measures": AMPLITUDE * max(1.0, 1.0 / Lc)}

    def err(a, b, kind):
        b = np.asarray(b, float)
        return float(np.max(np.abs(np.asarray(a, float) - b))) / max(float(np.max(np.abs(b))), floor[kind])

    for q, e0, _ in [(s.q0, s.e0, "reference")] + list(states):
        f_ref, K_ref = ref.force_jacobian(q, e0, s.par)
        f2, K = el.force_jacobian(q, e0, s.par)
        errs["energy"] = max(errs["energy"], err(el.energy(q, e0, s.par)[0], ref.energy(q, e0, s.par), "energy"))
        errs["force"] = max(errs["force"], err(el.force(q, e0, s.par)[0], f_ref, "force"), err(f2[0], f_ref, "force"))
        errs["jacobian"] = max(errs["jacobian"], err(K[0], K_ref, "jacobian"))
        errs["measures"] = max(errs["measures"], err(el.measures(q, s.par)[0], ref.measures(q, s.par), "measures"))
    out = [_judge(f"reference_{k}", f"compiled {k} kernel equals the pre-CSE formulas", v, tol,
                  "relative max difference", f"the reference and {len(states)} random states"
                  + ("; force and jacobian kernels" if k == "force" else ""))
           for k, v in errs.items()]
    g = rng.normal(size=s.m)
    e_mass = max(_rel(el.mass(s.par)[0], ref.mass(s.par)), _rel(el.distributed_load(s.par, g)[0], ref.distributed_load(s.par, g)))
    out.append(_judge("reference_mass_load", "compiled mass and load kernels equal the pre-CSE formulas", e_mass, tol,
                      "relative max difference"))
    dom = s.proto.domain
    xi = rng.uniform(0, 1, size=(7, dom.dim))
    refsyms = sp.symbols(f"xi0:{dom.dim}")
    shape = [sp.sympify(f).subs(dom.to_material(refsyms)) for f in s.proto.shape_functions]
    fn = sp.lambdify([list(refsyms), list(s.deriv.params)], shape, "numpy")
    sv = np.array([np.asarray(fn(list(p), list(s.par)), dtype=float) for p in xi])
    out.append(_judge("reference_shape", "compiled shape kernel equals the prototype's s(ξ)", _rel(el.shape(xi, s.par), sv),
                      tol, "relative max difference", "7 random points"))
    return out


# (label, check ids) of each group, in the order run_checks runs them: for progress reports
STAGES = [("definition and source", ["definition", "source"]), ("Kronecker property", ["kronecker"]),
          ("completeness", ["completeness"]), ("mass", ["mass_symbolic", "mass_kernel"]),
          ("load", ["load_symbolic", "load_kernel"]), ("rigid motions", ["rigid_energy", "rigid_force"]),
          ("K_FEM at the reference", ["linear_transverse", "linear_inplane"]), ("frequencies", ["frequencies"]),
          ("finite differences", ["fd_force", "fd_jacobian", "symmetry"]),
          ("kernels vs pre-CSE formulas",
           [f"reference_{k}" for k in ("energy", "force", "jacobian", "measures", "mass_load", "shape")])]


def run_checks(s: Subject, seed: int, on_check: Callable[[Check], None] | None = None,
               on_stage: Callable[[int, int, str], None] | None = None) -> list[Check]:
    """Every check on one element. ``on_check(check)`` is called as each result is known and
    ``on_stage(k, n, label)`` before each of the n groups starts (progress reports)."""
    rng = np.random.default_rng(seed)
    results: list[Check] = []
    stage = iter(enumerate(STAGES, 1))

    def emit(checks: list[Check]) -> None:
        results.extend(checks)
        for c in checks:
            if on_check is not None:
                on_check(c)

    def guarded(fn: Callable[[], list[Check]], ids: list[str]) -> None:
        k, (label, _) = next(stage)
        if on_stage is not None:
            on_stage(k, len(STAGES), label)
        try:
            checks = fn()
        except Exception as exc:  # a broken kernel (NaN, crash in a solver) fails its checks, not the report
            msg = f"raised {type(exc).__name__}: {exc}".splitlines()[0]
            checks = [Check(i, i, "fail", float("nan"), "≤", None, "", msg) for i in ids]
        emit(checks)

    guarded(lambda: check_definition(s), STAGES[0][1])
    try:
        prepare(s)
    except Exception as exc:
        emit([Check("prepare", "evaluate the kernels at the reference state", "fail", None, detail=
                    f"raised {type(exc).__name__}: {exc}".splitlines()[0])])
        return results
    states = random_states(s, rng)
    guarded(lambda: check_kronecker(s), STAGES[1][1])
    guarded(lambda: check_completeness(s), STAGES[2][1])
    guarded(lambda: check_mass(s), STAGES[3][1])
    guarded(lambda: check_load(s, rng), STAGES[4][1])
    guarded(lambda: check_rigid(s, rng), STAGES[5][1])
    guarded(lambda: check_linear(s), STAGES[6][1])
    guarded(lambda: check_frequencies(s), STAGES[7][1])
    guarded(lambda: check_finite_differences(s, states), STAGES[8][1])
    guarded(lambda: check_reference(s, states, rng), STAGES[9][1])
    return results


# --------------------------------------------------------------------------- finding the element and its definition
def _error(msg: str) -> Exception:
    from ancfgen.runtime.errors import ElementNotFoundError
    return ElementNotFoundError(f"check: {msg}")


def _spec_from_folder(folder: Path, manifest: dict, prototype: str | None):
    from .registry import builtin_specs, load_file
    name = manifest["name"]
    defined_in = str(manifest.get("defined_in", ""))
    if prototype:
        specs = {s.name: s for s in load_file(prototype)}
        if name not in specs:
            raise _error(f"{prototype} defines {sorted(specs)}, not {name!r} (the element in {folder})")
        return specs[name], str(prototype)
    builtins = builtin_specs()
    if defined_in.startswith("ancfgen.generator.library.") and name in builtins:
        return builtins[name][0], defined_in
    if defined_in and Path(defined_in).name == defined_in and defined_in.endswith(".py"):
        for base in (folder.parent, folder.parent.parent, Path.cwd()):
            cand = base / defined_in
            if cand.is_file():
                specs = {s.name: s for s in load_file(cand)}
                if name in specs:
                    return specs[name], str(cand)
    raise _error(f"cannot find the definition of {name!r} ({folder}): its manifest says it was defined in "
                 f"{defined_in!r}, which is not next to the folder nor in the current directory; "
                 "pass --prototype FILE")


def subjects(target: str, prototype: str | None, only: str | None, workdir: Path) -> list[Subject]:
    """The elements to check (generating into ``workdir`` when needed)."""
    from ancfgen.runtime.element import Element, find
    from .derive import derive
    from .pipeline import generate, write
    from .registry import builtin_specs, load_file
    from .transform import transform

    def from_generation(specs, source: str, definition: str, note: str) -> list[Subject]:
        out = []
        for spec in specs:
            g = generate(spec, source)
            folder = write(g, workdir)
            out.append(Subject(g.derivation.spec, g.derivation, Element(folder), folder, definition, [note]))
        return out

    p = Path(target)
    if target.endswith(".py") or p.is_file():
        specs = load_file(p)
        if only:
            specs = [s for s in specs if s.name == only]
            if not specs:
                raise _error(f"{target} defines no element {only!r}")
        return from_generation(specs, p.name, str(p), "generated into a temporary folder for the check")
    builtins = builtin_specs()
    if not (p / "manifest.json").is_file() and target in builtins and not prototype:
        spec, mod = builtins[target]
        try:
            folder = find(target)
        except Exception:
            return from_generation([spec], mod, mod, "not generated yet: generated into a temporary folder")
        el = Element(folder, allow_edited=True)  # check reports an edited source (check "source")
        d = derive(transform(spec))
        return [Subject(d.spec, d, el, folder, mod)]
    try:
        folder = find(target)
    except Exception as exc:
        raise _error(str(exc)) from exc
    el = Element(folder, allow_edited=True)
    spec, definition = _spec_from_folder(folder, el.manifest, prototype)
    d = derive(transform(spec))
    return [Subject(d.spec, d, el, folder, definition)]


# --------------------------------------------------------------------------- reporting
def _fmt(v) -> str:
    if v is None:
        return "—"
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    if v == int(v) and abs(v) < 1e6:
        return str(int(v))
    return f"{v:.2e}"


class _Status:
    """A one-line status on a terminal (stderr), overwritten in place and erased before output."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.shown = False

    def show(self, msg: str) -> None:
        width = shutil.get_terminal_size((100, 20)).columns - 1
        self.stream.write("\r\033[K" + msg[:width])
        self.stream.flush()
        self.shown = True

    def clear(self) -> None:
        if self.shown:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self.shown = False


def format_line(c: Check) -> str:
    """``STATUS  name  measured  tolerance  (what is measured; details)``."""
    tol = f"{c.relation} {_fmt(c.tolerance)}" if c.tolerance is not None else ""
    notes = "; ".join(x for x in (c.measure, c.detail) if x)
    return f"  {c.status.upper():<4}  {c.name:<68} {_fmt(c.value) if c.value is not None else '':>9}  {tol:<10}  {notes}".rstrip()


def header(s: Subject) -> list[str]:
    pars = ", ".join(f"{p.name} = {v:g}" for p, v in zip(s.deriv.params, s.par)) if s.par is not None else ""
    lines = [f"{s.name}: {s.element.ndof} DOF (prototype {s.proto.name}, {s.proto.n} FEM DOF, m = {s.m}) at {s.folder}",
             f"  definition: {s.definition}"]
    if pars:
        lines.append(f"  parameters: {pars}")
    lines += [f"  note: {n}" for n in s.notes]
    return lines


def markdown(reports: list[tuple[Subject, list[Check]]], seed: int) -> str:
    out = ["# ancfgen check report", "", f"Seed {seed}. One row per invariant; only FAIL fails.", ""]
    for s, checks in reports:
        ok = all(c.passed for c in checks)
        out += [f"## {s.name} — {'all checks pass' if ok else 'FAILED'}", ""]
        out += [f"- {ln.strip()}" for ln in header(s)]
        out += ["", "| check | result | measured | tolerance | details |", "|---|---|---|---|---|"]
        for c in checks:
            meas = f"{c.measure} = {_fmt(c.value)}" if c.value is not None else ""
            tol = f"{c.relation} {_fmt(c.tolerance)}" if c.tolerance is not None else ""
            cells = [c.name, c.status.upper(), meas, tol, c.detail]
            out.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="ancfgen check", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Check the paper's invariants on a generated element (built-in or user-defined).",
        epilog="ELEMENT: a built-in name, a generated element folder (or its name on $ANCFGEN_ELEMENT_PATH), or a\n"
               "prototype file (.py, generated into a temporary folder first). For a folder of a user element the\n"
               "definition is --prototype FILE, else the file named in its manifest, looked for in the folder's\n"
               "parent, its grandparent and the current directory. Exit code 0: every check passed; 1: a check\n"
               "failed; 2: the element or its definition was not found. See docs/custom_prototype.md.")
    ap.add_argument("element", help="built-in element name, generated element folder, or prototype file (.py)")
    ap.add_argument("--prototype", metavar="FILE", help="definition file of a generated user element (default: the file named in "
                                        "its manifest, next to the folder)")
    ap.add_argument("--element", dest="only", metavar="NAME", help="with a .py file: check only this element")
    ap.add_argument("--json", action="store_true", help="print machine-readable results")
    ap.add_argument("--markdown", metavar="FILE", help="write a Markdown report")
    ap.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the random states (default 0)")
    args = ap.parse_args(argv)

    workdir = Path(tempfile.mkdtemp(prefix="ancfgen-check-"))
    live = not args.json  # print each line as its check finishes
    status = _Status(sys.stderr) if live and sys.stderr.isatty() else None
    try:
        t0 = time.perf_counter()
        if status:
            status.show(f"loading {args.element} and deriving its formulas …")
        subs = subjects(args.element, args.prototype, args.only, workdir)
        reports = []
        for s in subs:
            if live:
                if status:
                    status.clear()
                print("\n".join(header(s)), flush=True)
            t_el = time.perf_counter()

            def on_check(c: Check) -> None:
                if status:
                    status.clear()
                print(format_line(c), flush=True)

            def on_stage(k: int, n: int, label: str, t_el=t_el) -> None:
                if status:
                    status.show(f"[{k}/{n}] {label} … ({time.perf_counter() - t_el:.1f} s so far)")

            checks = run_checks(s, args.seed, on_check if live else None, on_stage if status else None)
            if status:
                status.clear()
            reports.append((s, checks))
            if live:
                nf = sum(not c.passed for c in checks)
                print(f"  {s.name}: {len(checks)} checks, {len(checks) - nf} passed, {nf} failed "
                      f"({time.perf_counter() - t_el:.1f} s)", flush=True)
        elapsed = time.perf_counter() - t0
    finally:
        if status:
            status.clear()
        shutil.rmtree(workdir, ignore_errors=True)
    passed = all(c.passed for _, checks in reports for c in checks)
    if args.json:
        doc = {"seed": args.seed, "passed": passed, "elements": [
            {"element": s.name, "folder": str(s.folder), "definition": s.definition, "notes": s.notes,
             "ndof": s.element.ndof, "m": s.m, "prototype": s.proto.name,
             "parameters": {p.name: float(v) for p, v in zip(s.deriv.params, s.par)} if s.par is not None else {},
             "passed": all(c.passed for c in checks), "checks": [c.as_dict() for c in checks]}
            for s, checks in reports]}
        print(json.dumps(doc, indent=2, ensure_ascii=False))
    else:
        print(f"ancfgen check: {'all checks pass' if passed else 'FAILED'} ({elapsed:.1f} s, seed {args.seed})")
    if args.markdown:
        Path(args.markdown).write_text(markdown(reports, args.seed) + "\n", encoding="utf-8")
    return 0 if passed else 1


if __name__ == "__main__":
    from .cli import main as cli_main
    sys.exit(cli_main(["check", *sys.argv[1:]]))
