"""Stage 3 — exact symbolic derivation.

From the transformed element:
- constant blocks: M_FEM = ∫ρ s sᵀ, Q_FEM = ∫ρ s (per unit gravity), ∫s (line/pressure loads),
  the conventional stiffness K_FEM (e.g. EI∫s''s''ᵀ); M_ANC = M_FEM ⊗ I_m and Q_ANC = Q_FEM ⊗ k
  are formed in the kernels from these N×N and N blocks;
- per energy term and quadrature point: the numeric shape-function tables B_d = D^d s(ξ_qp)
  (expressions in the geometry parameters only);
- per energy term: W_t(u), ∂W_t/∂u and ∂²W_t/∂u² as straight-line "blocks" that the optimiser
  and the C emitter consume. Nothing here is simplified; these are the pre-CSE formulas.

The chain rule to q is f = Σ_qp w J Σ_d B_dᵀ ∂W/∂u_d and K = Σ_qp w J Σ_{d,e} B_dᵀ ∂²W/∂u_d∂u_e B_e.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import sympy as sp

from .body import term_domain
from .domain import QuadraturePoint
from .energy import EnergyTerm, split_quantity, term_locals, tying_label
from .transform import AncfElement


@dataclass
class Assign:
    """Straight-line assignments ``target = expr`` optimised together (one CSE scope)."""

    targets: list[str]
    exprs: list[sp.Expr]


@dataclass
class Guard:
    """A hand-written guarded C statement (used where a formula has a removable 0/0)."""

    target: str
    c_code: str
    doc: str


@dataclass
class DerivedTerm:
    term: EnergyTerm
    order: int
    quadrature: list[QuadraturePoint]
    tables: list[dict[tuple[int, ...], list[sp.Expr]]]  # qp → derivative order → D^d s_i at the point
    u: sp.Matrix  # local quantities the term depends on (nu symbols)
    e0: list[sp.Symbol]
    blocks: dict[str, list]  # 'energy' | 'force' | 'jacobian' | 'measures' → [Assign | Guard]
    W: sp.Expr  # pre-CSE energy density (for the formulas file)
    gradient: sp.Matrix  # pre-CSE ∂W/∂u
    hessian: sp.Matrix  # pre-CSE ∂²W/∂u²
    strain_names: list[str] = field(default_factory=list)  # the stress kernel's fields (ASCII), see stress_names
    stress_names: list[str] = field(default_factory=list)
    # A stiffness D̂(e0) that depends on the reference measures (strain from a curved reference, continuum.py):
    # W, gradient and hessian are written in the symbols Dh<i>_<j> of its entries, given here (symbol → D̂_ij(e0)).
    stiffness_values: dict[sp.Symbol, sp.Expr] | None = None

    @property
    def nu(self) -> int:
        return self.u.rows

    @property
    def nmeas(self) -> int:
        return len(self.e0)


@dataclass
class Derivation:
    element: AncfElement
    params: list[sp.Symbol]  # kernel parameter order: geometry, material, density
    M_FEM: sp.Matrix
    Q_FEM: sp.Matrix  # ∫ρ s (multiply by the gravity vector: Q_ANC = Q_FEM ⊗ g)
    load_shape: sp.Matrix  # ∫ s (multiply by a distributed load vector)
    K_FEM: dict[str, sp.Matrix]
    terms: list[DerivedTerm] = field(default_factory=list)

    @property
    def damping(self) -> bool:
        """Whether the element has the Kelvin–Voigt damping kernels (EnergyModel.damping)."""
        return bool(self.element.spec.energy.damping)

    @property
    def spec(self):
        return self.element.spec

    @property
    def n_measures(self) -> int:
        """Reference strain measures per element: Σ_t nqp_t · nmeas_t."""
        return sum(len(t.quadrature) * t.nmeas for t in self.terms)


def _upper(n: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i, n)]


def reference_stiffness(term: EnergyTerm, e0: list[sp.Symbol]) -> tuple[sp.Matrix, dict] | None:
    """For a stiffness D̂(e0) that depends on the reference measures: (D written in the symbols Dh<i>_<j> of its
    upper triangle, {symbol: D̂_ij(e0)}); None for a constant D. The kernels compute the Dh once per quadrature
    point, ahead of the gradient and Hessian, which then stay as short as with a constant D."""
    D = term.stiffness
    if not (D.free_symbols & set(e0)):
        return None
    n = D.rows
    sym = {(i, j): sp.Symbol(f"Dh{i}_{j}", real=True) for i, j in _upper(n)}
    return (sp.Matrix(n, n, lambda i, j: sym[min(i, j), max(i, j)]),
            {sym[i, j]: D[i, j] for i, j in _upper(n)})


def _derive_quadratic(term: EnergyTerm, u: sp.Matrix, e0: list[sp.Symbol]):
    e = sp.Matrix(term.measures)
    r = e - sp.Matrix(e0)
    D = term.stiffness
    curved = reference_stiffness(term, e0)
    if curved is not None:
        D, values = curved
    J = e.jacobian(u)
    Dr = D * r
    W = (r.T * D * r)[0, 0] / 2
    g = J.T * Dr
    H = J.T * D * J
    for k in range(e.rows):
        H += Dr[k] * sp.hessian(e[k], u)
    nu = u.rows
    up = _upper(nu)
    blocks = {
        "energy": [Assign(["Wqp"], [W])],
        "force": [Assign([f"g[{i}]" for i in range(nu)], list(g))],
        "jacobian": [Assign([f"g[{i}]" for i in range(nu)] + [f"H[{i}][{j}]" for i, j in up],
                            list(g) + [H[i, j] for i, j in up])],
        "measures": [Assign([f"e[{k}]" for k in range(e.rows)], list(e))],
    }
    if curved is not None:  # D̂(e0) first, as named locals
        for kind in ("energy", "force", "jacobian"):
            blocks[kind].insert(0, Assign([s.name for s in values], list(values.values())))
    return blocks, W, g, H


def _derive_magnitude(term: EnergyTerm, u: sp.Matrix, e0: list[sp.Symbol]):
    """W = ½k(e − e0)² with e = √e2: ∂W/∂u = ½k(1 − e0/e)∇e2,
    ∂²W/∂u² = ½k[(1 − e0/e)∇²e2 + (e0/e³)/2 ∇e2∇e2ᵀ]; e0/e and e0/e³ are set to 0 when e0 = 0
    (straight reference), which removes the 0/0 of an exactly straight state."""
    (e2,), (ref,) = term.measures, e0
    k = term.stiffness[0, 0]
    nu = u.rows
    ratio = sp.Symbol("ratio")
    G = sp.Matrix([sp.Symbol(f"G{i}") for i in range(nu)])
    HH = {(i, j): sp.Symbol(f"HH{i}_{j}") for i, j in _upper(nu)}
    grad_e2 = sp.Matrix([e2]).jacobian(u).T
    hess_e2 = sp.hessian(e2, u)
    up = _upper(nu)
    ratio_guard = Guard("ratio", f"const double ratio = ({ref} == 0.0) ? 0.0 : {ref} / sqrt(E2);",
                        "e0/e, zero for a straight reference (removes 0/0 at κ = 0)")
    ratio3_guard = Guard("ratio3", f"const double ratio3 = ({ref} == 0.0) ? 0.0 : ratio / E2;",
                         "e0/e³, zero for a straight reference (removes 0/0 at κ = 0)")
    ratio3 = sp.Symbol("ratio3")
    c = k * (1 - ratio) / 2
    blocks = {
        # (√e2 − e0)² directly: the expanded e2 − 2e0√e2 + e0² cancels near a curved reference.
        "energy": [Assign(["Wqp"], [k * (sp.sqrt(e2) - ref) ** 2 / 2])],
        "force": [Assign(["E2"] + [f"G{i}" for i in range(nu)], [e2] + list(grad_e2)), ratio_guard,
                  Assign([f"g[{i}]" for i in range(nu)], [c * G[i] for i in range(nu)])],
        "jacobian": [Assign(["E2"] + [f"G{i}" for i in range(nu)] + [f"HH{i}_{j}" for i, j in up],
                            [e2] + list(grad_e2) + [hess_e2[i, j] for i, j in up]), ratio_guard, ratio3_guard,
                     Assign([f"g[{i}]" for i in range(nu)] + [f"H[{i}][{j}]" for i, j in up],
                            [c * G[i] for i in range(nu)]
                            + [c * HH[i, j] + k * ratio3 / 4 * G[i] * G[j] for i, j in up])],
        "measures": [Assign(["e[0]"], [sp.sqrt(e2)])],
    }
    # Pre-CSE formulas, as functions of u and e0 (for the formulas file and the reference evaluator).
    e = sp.sqrt(e2)
    W = k * (e - ref) ** 2 / 2
    g = k * (1 - ref / e) / 2 * grad_e2
    H = k * (1 - ref / e) / 2 * hess_e2 + k * ref / (4 * e ** 3) * grad_e2 * grad_e2.T
    return blocks, W, g, H


def _derive_density(term: EnergyTerm, u: sp.Matrix, e0: list[sp.Symbol]):
    """A hyperelastic density W(u) given as such (no reference measures: stress-free at the straight
    reference only): ∂W/∂u and ∂²W/∂u² by differentiation; the measures are reported, not used."""
    W = sp.sympify(term.density)
    g = sp.Matrix([W]).jacobian(u).T
    H = sp.hessian(W, u)
    nu = u.rows
    up = _upper(nu)
    blocks = {
        "energy": [Assign(["Wqp"], [W])],
        "force": [Assign([f"g[{i}]" for i in range(nu)], list(g))],
        "jacobian": [Assign([f"g[{i}]" for i in range(nu)] + [f"H[{i}][{j}]" for i, j in up],
                            list(g) + [H[i, j] for i, j in up])],
        "measures": [Assign([f"e[{k}]" for k in range(len(term.measures))], list(term.measures))],
    }
    return blocks, W, g, H


# The generalised stress conjugate to each strain measure (∂W/∂e), by the measure's name: section forces of
# beams (N, Q, M), membrane forces and moments per unit length of plates, the second Piola–Kirchhoff stress
# of the continuum (its Voigt components, conjugate to the engineering shear strains 2E_ab).
_CONJUGATE = {"ε": "N", "γ": "Q", "κ": "M", "κ²": "M", "ε_xx": "N_xx", "ε_yy": "N_yy", "γ_xy": "N_xy",
              "κ_xx": "M_xx", "κ_yy": "M_yy", "2κ_xy": "M_xy"}
_ASCII = (("²", "2"), ("ε", "eps"), ("γ", "gamma"), ("κ", "kappa"), ("σ", "sigma"), ("/", "_"), (".", "_"))


def ascii_name(name: str) -> str:
    """A field name without Greek letters or separators (VTK arrays, Python keys): 'κ_xx' → 'kappa_xx'."""
    for a, b in _ASCII:
        name = name.replace(a, b)
    return name


def stress_names(term: EnergyTerm) -> tuple[list[str], list[str]]:
    """(strain names, conjugate stress names) of a term's measures, ASCII. A magnitude term reports
    κ = √(κ²) − κ0, so its strain is 'kappa'; a continuum measure E_ab / 2E_ab has the stress S_ab."""
    strains, stresses = [], []
    for nm in term.measure_names:
        strain = "κ" if term.kind == "magnitude" else nm
        if nm in _CONJUGATE:
            stress = _CONJUGATE[nm]
        elif re.fullmatch(r"2?E_[xyz]{2}", nm):
            stress = "S_" + nm.split("_", 1)[1]
        else:
            stress = f"σ({nm})"
        strains.append(ascii_name(strain))
        stresses.append(ascii_name(stress))
    return strains, stresses


def _stress_block(term: EnergyTerm, u: sp.Matrix, gradient: sp.Matrix, m: int) -> list[Assign]:
    """The stress kernel's block: sig = ∂W/∂e at a point. A quadratic or magnitude term has
    sig = D (e − e0) in the strains de_k = e_k − e0_k (symbols bound by the kernel); a density term (a
    hyperelastic W(F)) has the second Piola–Kirchhoff stress S = F⁻¹ ∂W/∂F in the Voigt order of its
    Green–Lagrange measures."""
    n = len(term.measures)
    if term.kind != "density":
        de = sp.Matrix([sp.Symbol(f"de{k}", real=True) for k in range(n)])
        return [Assign([f"sig[{k}]" for k in range(n)], list(term.stiffness * de))]
    units = [tuple(1 if k == a else 0 for k in range(m)) for a in range(m)]
    if list(term.derivatives) != units or n != m * (m + 1) // 2:
        raise ValueError(f"energy term {term.name}: a density term reports stresses only as a continuum law "
                         f"W(F) with F = [r_x, r_y(, r_z)] and the Voigt Green–Lagrange strains as its measures")
    F = sp.Matrix(m, m, lambda i, a: u[a * m + i])  # column a of F is r_a
    P = sp.Matrix(m, m, lambda i, a: gradient[a * m + i])  # P_ia = ∂W/∂F_ia, first Piola–Kirchhoff
    S = F.adjugate() * P / F.det()
    pairs = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)] if m == 3 else [(0, 0), (1, 1), (0, 1)]
    return [Assign([f"sig[{k}]" for k in range(n)], [S[a, b] for a, b in pairs])]


def rate_symbols(u: sp.Matrix) -> sp.Matrix:
    """The rates u̇ = (B ⊗ I) v of the local quantities, named v_<name> in C (v_rx0, …)."""
    return sp.Matrix([sp.Symbol(f"v_{s.name}", real=True) for s in u])


def damping_blocks(term: EnergyTerm, u: sp.Matrix, D: sp.Matrix) -> dict[str, list]:
    """Kelvin–Voigt damping of one term, per unit α (the kernel multiplies by the term's α):
    Ψ = ½ ėᵀ D ė with ė = (∂e/∂u) u̇ (e: the term's ``rate_measures``, else its measures; D its stiffness —
    for a magnitude term D = k I on the rate vector), the local damping force d = ∂Ψ/∂u̇ = (∂e/∂u)ᵀ D ė and
    its exact Jacobians ∂d/∂u̇ = (∂e/∂u)ᵀ D (∂e/∂u) (symmetric) and ∂d/∂u (not symmetric: ė depends on u).
    The chain rule to q, v is the force kernel's: D_q = Σ wJ α Bᵀ d, ∂D/∂q = Σ wJ α Bᵀ (∂d/∂u) B, …"""
    if term.tying:
        raise ValueError(f"energy term {term.name}: Kelvin–Voigt damping of tied quantities is not derived")
    if term.kind == "magnitude":
        if not term.rate_measures:
            raise ValueError(f"energy term {term.name}: a magnitude term needs rate_measures for damping")
        e = sp.Matrix(term.rate_measures)
        D = D[0, 0] * sp.eye(e.rows)
    else:
        e = sp.Matrix(term.rate_measures or term.measures)
    ud = rate_symbols(u)
    J = e.jacobian(u)
    edot = J * ud
    Dedot = D * edot
    psi = (edot.T * Dedot)[0, 0] / 2
    d = J.T * Dedot
    Hv = J.T * D * J
    Hq = d.jacobian(u)
    nu = u.rows
    up = _upper(nu)
    g = [f"g[{i}]" for i in range(nu)]
    return {"damping": [Assign(["Pqp"] + g, [psi] + list(d))],
            "damping_jacobian": [Assign(g + [f"Hv[{i}][{j}]" for i, j in up]
                                        + [f"Hq[{i}][{j}]" for i in range(nu) for j in range(nu)],
                                        list(d) + [Hv[i, j] for i, j in up] + list(Hq))]}


def point_tables(proto, term: EnergyTerm, ref: tuple) -> Assign:
    """Bp[d][i] = D^d s_i at the reference point ``ref`` (symbols ξ0, ξ1, …) for the stress kernel, as
    the shape kernel evaluates s_i there (a composite domain: a Piecewise over its pieces)."""
    dom = proto.domain
    expand = getattr(dom, "expand", sp.expand)
    shape_of = getattr(dom, "shape_expression", None)
    targets, exprs = [], []
    for di, d in enumerate(term.derivatives):
        for i, f in enumerate(quantity_functions(proto, d)):
            targets.append(f"Bp[{di}][{i}]")
            exprs.append(shape_of(f, ref) if shape_of else expand(sp.sympify(f).subs(dom.to_material(ref))))
    return Assign(targets, exprs)


def quantity_functions(proto, key) -> list[sp.Expr]:
    """D^order of the shape functions of a local quantity's vector field (r: the prototype's s, d: the
    field ψ's M), one per coordinate: the quantity is (these ⊗ I) q."""
    vector, order = split_quantity(key)
    return [proto.domain.derivative(sp.sympify(f), order) for f in proto.vector_functions(vector)]


def _sample_point(dom, term: EnergyTerm, key: tuple, qp: QuadraturePoint) -> dict:
    """Where a local quantity is evaluated: the quadrature point, or for a tied quantity (assumed natural
    strains) its tying point, the same at every quadrature point."""
    label = tying_label(key)
    if label is None:
        return qp.point
    if not term.tying or label not in term.tying:
        raise ValueError(f"energy term {term.name}: local quantity {key} is tied to point {label!r}, which the "
                         f"term's tying points {sorted(term.tying or {})} do not define")
    return dom.to_material(tuple(sp.sympify(c) for c in term.tying[label]))


def derive(element: AncfElement) -> Derivation:
    """All symbolic content of one ANCF element (exact; nothing simplified)."""
    spec = element.spec
    proto, energy = spec.prototype, spec.energy
    dom = proto.domain
    s = [sp.sympify(f) for f in proto.shape_functions]
    N = len(s)
    rho = energy.density

    M = sp.Matrix(N, N, lambda i, j: rho * dom.integrate(s[i] * s[j]) if i <= j else 0)
    M = M + M.T - sp.diag(*[M[i, i] for i in range(N)])
    load = sp.Matrix([dom.integrate(si) for si in s])
    K = {}
    for name, (factor, rows, C) in energy.linear_stiffness.items():
        fn = {o: quantity_functions(proto, o) for row in rows for _, o in row}
        R = [[sum(coef * fn[order][i] for coef, order in row) for i in range(N)] for row in rows]
        K[name] = sp.Matrix(N, N, lambda i, j: factor * dom.integrate(
            sum(R[a][i] * C[a, b] * R[b][j] for a in range(len(rows)) for b in range(len(rows)))))

    params = list(dom.geometry) + list(energy.material) + [rho]
    deriv = Derivation(element, params, M, rho * load, load, K)

    # A domain may keep its own normal form (Triangle: its values at quadrature points are already
    # polynomials in its named constants); the interval and the rectangle use sp.expand.
    expand = getattr(dom, "expand", sp.expand)
    derivative_cache: dict[tuple[int, ...], list[sp.Expr]] = {}
    ref = sp.symbols(f"xi0:{dom.dim}")
    for term in energy.terms:
        order = spec.order(term.name)
        qps = term_domain(dom, term).quadrature(order)
        for d in term.derivatives:
            if d not in derivative_cache:
                derivative_cache[d] = [expand(f) for f in quantity_functions(proto, d)]
        tables = [{d: [expand(dom.evaluate(f, _sample_point(dom, term, d, qp))) for f in derivative_cache[d]]
                   for d in term.derivatives} for qp in qps]
        u = term_locals(term, energy.m)
        e0 = term.reference_symbols()
        derive_term = {"magnitude": _derive_magnitude, "density": _derive_density}.get(term.kind, _derive_quadratic)
        blocks, W, g, H = derive_term(term, u, e0)
        curved = reference_stiffness(term, e0) if term.kind == "quadratic" else None
        if energy.damping:  # D̂(e0) of a curved reference first, as in the force kernels
            blocks.update(damping_blocks(term, u, curved[0] if curved else term.stiffness))
            if curved:
                for kind in ("damping", "damping_jacobian"):
                    blocks[kind].insert(0, Assign([x.name for x in curved[1]], list(curved[1].values())))
        # the stress kernel (any material point): D^d s there, and the conjugate stresses
        blocks["point"] = [point_tables(proto, term, ref)]
        blocks["stress"] = _stress_block(term, u, g, energy.m)
        if curved:  # D̂(e0) at the point: its reference measures er[k] (the stress kernel's) are the e0 there
            blocks["stress"].insert(0, Assign([str(x) for x in e0], [sp.Symbol(f"er[{k}]") for k in range(len(e0))]))
        strains, stresses = stress_names(term)
        deriv.terms.append(DerivedTerm(term, order, qps, tables, u, e0, blocks, W, g, H, strains, stresses,
                                       stiffness_values=curved[1] if curved else None))
    return deriv
