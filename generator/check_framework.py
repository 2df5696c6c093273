"""The framework of ``ancfgen check``: one result (``Check``), the element under test (``Subject``),
the fixed parameter values and tolerances, and the states every check measures at (the stress-free
reference, rigid motions, random large deformations).

Kept apart from the checks (``checks_*.py``), which build on it, and from the discovery, the report
and the command line (``check_subjects``, ``check_report``, ``check_cli``), which build on the checks:
``generate --check`` (``sync``) measures with this framework and ``checks_kernels`` alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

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
    """One invariant's result: what was measured, the number and the tolerance it is judged by."""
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


def judge(id: str, name: str, value: float, tol: float, measure: str, detail: str = "", relation: str = "≤") -> Check:
    """A measured ``value`` against ``tol`` (``relation`` ≤, ≥ or =); NaN and inf fail."""
    v = float(value)
    ok = (v <= tol) if relation == "≤" else (v >= tol) if relation == "≥" else (v == tol)
    return Check(id, name, "pass" if ok and math.isfinite(v) else "fail", v, relation, tol, measure, detail)


def max_rel_diff(a, b) -> float:
    """max|a − b| / max|b| (max|b| floored at the smallest normal double)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), np.finfo(float).tiny)) if b.size else 0.0


# --------------------------------------------------------------------------- the element under test
@dataclass
class Subject:
    """An element under test with the definition it was generated from; ``prepare`` fills in the
    reference state the checks share."""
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
