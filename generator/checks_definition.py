"""The checks of what an element is built from: the generated folder against its definition, the
basis (Kronecker property, polynomial completeness) and the exact mass and load matrices.

They compare with exact, symbolic quantities of the prototype, so they hold for any energy model.
"""
from __future__ import annotations

import hashlib
import itertools

import numpy as np
import sympy as sp

from .check_framework import TOLERANCES, Check, Subject, judge, max_rel_diff, numeric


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
    return [judge("completeness", "polynomial completeness of span(s) (complete degree, symbolic)", found, need,
                  "complete degree", detail, relation="≥")]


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
    out.append(judge("mass_kernel", "compiled mass kernel equals M_FEM ⊗ I", max_rel_diff(Mk, Mn), TOLERANCES["mass_kernel"],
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
    out.append(judge("load_kernel", "compiled load kernel (p = ρg) equals Q_FEM ⊗ g", max_rel_diff(Qk, Qn),
                     TOLERANCES["load_kernel"], "relative max difference", "random unit direction g"))
    return out
