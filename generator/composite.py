"""Composite (macro-element) prototypes: a rectangle cut into sub-triangles, C¹ piecewise bases on it.

A macro-element's shape functions are piecewise polynomials. They are written as one sympy
expression Σ_t χ_t p_t(x, y), with an indicator symbol χ_t per sub-triangle (χ_t = 1 on triangle t,
0 elsewhere; χ_t χ_u = δ_tu χ_t). Derivatives in x, y act on the pieces (χ_t is constant on each);
``CompositeRectangle`` integrates piece by piece (exactly) and puts every quadrature point in one
piece (χ set to 0/1), so derive.py, the optimiser and the C printer see ordinary polynomials in the
geometry parameters. Nothing downstream knows the element is composite; only the shape kernel
branches on the piece containing ξ.

``c1_basis`` builds the basis of a macro-element from its pieces: polynomial pieces of one degree,
C¹ continuity across every interior edge and a lowered degree of the normal slope along the outer
edges as linear constraints on the piece coefficients, corner DOFs (w, w_x, w_y). What the
constraints leave beyond the corner DOFs (the "interior coordinates") is eliminated before the
ANCF transform, w = N_e u_e + N_i u_i with u_i = T u_e; ``MacroBasis.elimination`` says how.
"""
from __future__ import annotations

import functools

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.polys.domains import QQ

from .domain import (QUAD_DIGITS, TRIANGLE_RULES, QuadraturePoint, Rectangle,
                     triangle_rule, triangle_rule_degree, x, y)

# The rectangle cut by its two diagonals into four triangles meeting at the centre, in reference
# coordinates (ξ, η) = (x/a, y/b), each counter-clockwise: bottom, right, top, left. Piece t has
# corner t as its first vertex.
DIAGONAL_SPLIT = (((0, 0), (1, 0), ("1/2", "1/2")), ((1, 0), (1, 1), ("1/2", "1/2")),
                  ((1, 1), (0, 1), ("1/2", "1/2")), ((0, 1), (0, 0), ("1/2", "1/2")))
CORNERS = ((0, 0), (1, 0), (1, 1), (0, 1))  # node order of the rectangle prototypes
XI, ETA = sp.symbols("xi eta", real=True)  # reference coordinates of the basis construction


def _rational_point(p) -> tuple[sp.Rational, sp.Rational]:
    """A vertex as two exact rationals ('1/2', 0.5, 1 → 1/2, 1/2, 1; a float by its shortest decimal)."""
    if len(p) != 2:
        raise ValueError(f"vertex {p!r} must have two coordinates (ξ, η)")
    return tuple(sp.nsimplify(c, rational=True) if isinstance(c, float) else sp.Rational(c) for c in p)


def _area(tri) -> sp.Rational:
    (x0, y0), (x1, y1), (x2, y2) = tri
    return ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)) / 2


@lru_cache(maxsize=None)
@functools.lru_cache(maxsize=4096)  # the same few (piece, i, j) recur in every energy and load integral
def _moment(tri: tuple, i: int, j: int) -> sp.Rational:
    """∫ ξ^i η^j dξ dη over a reference triangle (exact): ξ, η in the area coordinates L2, L3 and
    ∫ L2^b L3^c dA = 2A b! c!/(b + c + 2)!."""
    (x0, y0), (x1, y1), (x2, y2) = tri
    l2, l3 = sp.symbols("l2 l3")
    poly = sp.Poly((x0 + l2 * (x1 - x0) + l3 * (x2 - x0)) ** i * (y0 + l2 * (y1 - y0) + l3 * (y2 - y0)) ** j, l2, l3)
    twice = 2 * _area(tri)
    return sum((c * twice * sp.factorial(p) * sp.factorial(q) / sp.factorial(p + q + 2) for (p, q), c in poly.terms()),
               sp.Integer(0))


def _sides(tri, px, py):
    """The three edge functions of a counter-clockwise triangle at (px, py): all ≥ 0 inside."""
    (x0, y0), (x1, y1), (x2, y2) = tri
    return [(bx - ax) * (py - ay) - (by - ay) * (px - ax)
            for (ax, ay), (bx, by) in (((x1, y1), (x2, y2)), ((x2, y2), (x0, y0)), ((x0, y0), (x1, y1)))]


def _inside(tri, px, py, slack=0):
    """sympy condition 'point (px, py) lies in the closed triangle' (every edge function ≥ 0;
    ≥ −slack with a slack, so that a point a round-off outside still counts as inside)."""
    conds = []
    for side in _sides(tri, px, py):
        side = sp.expand(side)
        if side.free_symbols:  # integer coefficients with no common factor, for a readable condition in C
            side = sp.Poly(side, *sorted(side.free_symbols, key=lambda s: s.name)).primitive()[1].as_expr()
        conds.append(side >= -slack)
    return sp.And(*conds)


class CompositeRectangle(Rectangle):
    """0 ≤ x ≤ a, 0 ≤ y ≤ b cut into sub-triangles (``pieces``, counter-clockwise vertex triples in
    the reference coordinates ξ = x/a, η = y/b; default: the two diagonals, four triangles).

    Shape functions are Σ_t χ_t p_t(x, y) (polynomials p_t in x, y; ``chi`` the indicators).
    Integrals are exact, piece by piece; quadrature uses the symmetric triangle rule of the asked
    degree on every piece; a point on a piece boundary (a node) is evaluated in the first piece
    containing it, which is exact for the values and slopes of a C¹ basis."""

    def __init__(self, pieces=DIAGONAL_SPLIT, a: sp.Symbol | None = None, b: sp.Symbol | None = None):
        super().__init__(a, b)
        self.pieces = tuple(tuple(_rational_point(p) for p in tri) for tri in pieces)
        for k, tri in enumerate(self.pieces):
            if len(tri) != 3:
                raise ValueError(f"sub-triangle {k} has {len(tri)} vertices, not 3")
            if _area(tri) <= 0:
                raise ValueError(f"sub-triangle {k} {tri} is clockwise or degenerate; give its vertices "
                                 "counter-clockwise")
            if any(not (0 <= c <= 1) for p in tri for c in p):
                raise ValueError(f"sub-triangle {k} {tri} leaves the unit square of (ξ, η)")
        if sum(_area(t) for t in self.pieces) != 1:
            raise ValueError("the sub-triangles must tile the unit square of (ξ, η): their areas sum to "
                             f"{sum(_area(t) for t in self.pieces)}, not 1")
        # Areas summing to 1 do not make a tiling: every edge is shared by two pieces or lies on a
        # side of the square, and no piece's centroid lies inside another piece.
        for edge, owners in _edges(self.pieces).items():
            A, B = sorted(edge)
            on_side = (A[0] == B[0] and A[0] in (0, 1)) or (A[1] == B[1] and A[1] in (0, 1))
            if len(owners) > 2 or (len(owners) == 1 and not on_side):
                raise ValueError(f"the sub-triangles do not tile the unit square conformingly: edge {A}–{B} "
                                 f"belongs to {len(owners)} piece(s) {owners}")
        for t, tri in enumerate(self.pieces):
            g = tuple(sum(p[k] for p in tri) / 3 for k in range(2))
            for u, other in enumerate(self.pieces):
                if u != t and all(s > 0 for s in _sides(other, *g)):
                    raise ValueError(f"sub-triangles {t} and {u} overlap")
        self.chi = sp.symbols(f"chi1:{len(self.pieces) + 1}", real=True)
        self._chi_positions: dict = {}  # integrand symbols → positions of the χ's (_moment)
        self._moments: dict = {}  # (piece or −1 for all, i, j) → ∫ ξ^i η^j (_moment)
        self.indicators = self.chi  # Rectangle.integrate then works piece by piece (_moment)
        self.internal_symbols = self.chi
        self.extra_symbols = self.chi  # allowed in shape functions (Prototype.validate)
        self.local_coordinates = self.chi
        self.admissible_description = ("Σ_t chi_t p_t(x, y): polynomials in x, y per sub-triangle, with the domain's "
                                       "indicators chi_t")

    # ---------------------------------------------------------------- pieces
    def piece_values(self, t: int) -> dict:
        """χ on piece t: χ_t = 1, the others 0."""
        return {c: sp.Integer(1 if k == t else 0) for k, c in enumerate(self.chi)}

    def piece(self, expr: sp.Expr, t: int) -> sp.Expr:
        """The polynomial of expr on piece t."""
        return sp.sympify(expr).xreplace(self.piece_values(t))

    def piece_of(self, xi, eta) -> int:
        """The first piece whose closed triangle contains the reference point (ξ, η): exact for
        rational coordinates, within 1e-12 for floating-point ones."""
        xi, eta = sp.sympify(xi), sp.sympify(eta)
        exact = xi.is_Rational and eta.is_Rational
        if not exact and not (xi.is_number and eta.is_number):
            raise ValueError(f"reference point ({xi}, {eta}) must be numeric (give the geometry's values)")
        for t, tri in enumerate(self.pieces):
            sides = _sides(tri, xi, eta) if exact else _sides(tri, float(xi), float(eta))
            if all(s >= (0 if exact else -1e-12) for s in sides):
                return t
        raise ValueError(f"reference point ({xi}, {eta}) lies in no sub-triangle")

    def shape_expression(self, expr: sp.Expr, reference: tuple) -> sp.Expr:
        """expr at reference point (ξ, η) = ``reference`` (symbols) as a Piecewise over the pieces,
        for the shape kernel (the first piece containing the point wins on shared edges)."""
        xi, eta = reference
        mat = {x: self.a * xi, y: self.b * eta}
        # a slack of 1e-12: a point a round-off outside the square (or across a diagonal) still gets
        # the polynomial of the piece it is next to, not the last branch's
        branches = [(sp.expand(self.piece(expr, t).xreplace(mat)), _inside(tri, xi, eta, sp.Float(1e-12)))
                    for t, tri in enumerate(self.pieces)]
        branches[-1] = (branches[-1][0], True)
        return sp.Piecewise(*branches)

    def shape_latex(self, expr: sp.Expr, latex) -> str:
        """LaTeX of a piecewise function as cases, one line per sub-triangle (vertices in x, y)."""
        rows = []
        for t, tri in enumerate(self.pieces):
            verts = ",\\ ".join(f"({sp.latex(self.a * px)}, {sp.latex(self.b * py)})" for px, py in tri)
            rows.append(f"{latex(self.piece(expr, t))} & \\text{{on }} T_{{{t + 1}}} = [{verts}]")
        return "\\begin{cases} " + " \\\\ ".join(rows) + " \\end{cases}"

    def polynomial_degree(self, expr: sp.Expr) -> int:
        """Highest total degree in x, y over the pieces (what a rule of that degree integrates)."""
        degs = [sp.Poly(e, x, y).total_degree() for t in range(len(self.pieces))
                if (e := sp.expand(self.piece(expr, t))) != 0]
        return max(degs, default=0)

    # ---------------------------------------------------------------- Domain interface
    def is_admissible(self, expr):
        return sp.sympify(expr).is_polynomial(x, y, *self.chi)

    def evaluate(self, expr, point):
        expr = sp.sympify(expr)
        if all(c in point for c in self.chi):  # a quadrature point: symbols → values free of them
            return super().evaluate(expr, point)
        # the geometry may be symbolic (a node {x: a, y: 0}) or given in the point itself
        a, b = sp.sympify(self.a).subs(point), sp.sympify(self.b).subs(point)
        t = self.piece_of(sp.sympify(point[x]) / a, sp.sympify(point[y]) / b)
        return self.piece(expr, t).subs(point)

    def reduce(self, expr: sp.Expr) -> sp.Expr:
        """Exact zero test for identities (``ancfgen check``): 0 when expr vanishes on every piece,
        else its expanded polynomial on the first piece where it does not."""
        for t in range(len(self.pieces)):
            e = sp.expand(self.piece(expr, t))
            if e != 0:
                return e
        return sp.Integer(0)

    # integrate: Rectangle's exact monomial loop, with the moments of the pieces (below)
    def _moment(self, expr, i, j, net, syms):
        """∫_{T_t} ξ^i η^j dξ dη for a monomial with χ_t (∫_{T_t} x^i y^j = a^(i+1) b^(j+1) × this); a
        χ-free monomial counts on every piece, one with two different χ's nowhere. Clears the χ
        exponents in ``net``."""
        ichi = self._chi_positions.get(syms)
        if ichi is None:  # one lookup per integrand's symbol set, not per monomial
            ichi = self._chi_positions[syms] = [syms.index(c) for c in self.chi]
        if any(net[k] < 0 for k in ichi):
            raise ValueError(f"{expr} divides by a piece indicator χ_t: not a piecewise polynomial")
        on = [t for t, k in enumerate(ichi) if net[k]]
        for k in ichi:
            net[k] = 0
        if len(on) > 1:
            return None
        key = (on[0] if on else -1, i, j)
        hit = self._moments.get(key)
        if hit is None:
            m = sum((_moment(tri, i, j) for tri in self.pieces), sp.Integer(0)) if not on \
                else _moment(self.pieces[on[0]], i, j)
            hit = self._moments[key] = QQ(int(m.p), int(m.q))
        return hit

    def _integrate_fallback(self, expr):
        out = sp.Integer(0)
        for t, tri in enumerate(self.pieces):
            (x0, y0), (x1, y1), (x2, y2) = tri
            l2, l3 = sp.symbols("l2 l3")
            X = self.a * (x0 + l2 * (x1 - x0) + l3 * (x2 - x0))
            Y = self.b * (y0 + l2 * (y1 - y0) + l3 * (y2 - y0))
            e = sp.expand(self.piece(expr, t).xreplace({x: X, y: Y}))
            out += 2 * _area(tri) * self.a * self.b * sp.integrate(e, (l3, 0, 1 - l2), (l2, 0, 1))
        return out

    def to_material(self, reference):
        """x, y and the indicators χ_t (as Piecewise in ξ, η) of a reference point."""
        xi, eta = reference
        out = {x: self.a * xi, y: self.b * eta}
        for t, c in enumerate(self.chi):
            branches = [(sp.Integer(0), _inside(tri, xi, eta)) for tri in self.pieces[:t]]
            out[c] = sp.Piecewise(*branches, (sp.Integer(1), _inside(self.pieces[t], xi, eta)), (sp.Integer(0), True))
        return out

    def quadrature(self, order):
        out = []
        for t, tri in enumerate(self.pieces):
            (x0, y0), (x1, y1), (x2, y2) = tri
            area = _area(tri)
            for (l1, l2, l3), w in triangle_rule(order):
                xi = sp.Float(l1 * x0 + l2 * x1 + l3 * x2, QUAD_DIGITS)
                eta = sp.Float(l1 * y0 + l2 * y1 + l3 * y2, QUAD_DIGITS)
                out.append(QuadraturePoint((xi, eta), {x: self.a * xi, y: self.b * eta, **self.piece_values(t)},
                                           w * area * self.a * self.b))
        return out

    def describe_quadrature(self, order):
        d = triangle_rule_degree(order)
        name = TRIANGLE_RULES[d][0]
        npts = len(triangle_rule(order))
        asked = f", for degree {order}" if d != order else ""
        return (f"symmetric {name} on each of the {len(self.pieces)} sub-triangles ({npts * len(self.pieces)} points), "
                f"exact to degree {d} per piece{asked}")

    def canonical(self):
        tris = "; ".join("(" + ", ".join(f"({px}, {py})" for px, py in tri) + ")" for tri in self.pieces)
        return f"CompositeRectangle(a={self.a}, b={self.b}; sub-triangles in (x/a, y/b): {tris})"


# --------------------------------------------------------------------------- C¹ macro bases
@dataclass(frozen=True)
class MacroBasis:
    """Shape functions of a C¹ macro-element and how they were obtained."""

    shape_functions: list[sp.Expr]  # Σ_t χ_t p_t(x, y), in the DOF order of ``dofs``
    dofs: list[tuple[int, str]]  # (corner, 'w' | 'w_x' | 'w_y')
    n_coefficients: int  # Σ_t dim P_degree
    n_constraints: int  # rank of the continuity and edge constraints
    n_interior: int  # parameters the constraints leave beyond the corner DOFs
    elimination: str  # how the interior parameters were eliminated
    # the interior directions N_i (zero corner DOFs) before elimination; empty when none are left
    interior_functions: list[sp.Expr] = ()


def _edges(pieces):
    """{frozenset of two vertices: [pieces having that edge]}."""
    out: dict = {}
    for t, tri in enumerate(pieces):
        for k in range(3):
            out.setdefault(frozenset((tri[k], tri[(k + 1) % 3])), []).append(t)
    return out


def _on_line(expr, A, B):
    """Coefficients of expr restricted to the segment A + s(B − A), as a polynomial in s."""
    s = sp.Symbol("s")
    e = sp.expand(expr.xreplace({XI: A[0] + s * (B[0] - A[0]), ETA: A[1] + s * (B[1] - A[1])}))
    return sp.Poly(e, s).all_coeffs() if e != 0 else []


def _linear_row(e: sp.Expr, coef: tuple, where: dict) -> list:
    """The row [∂e/∂k for k in coef] of an expression linear and homogeneous in coef (``where``: k →
    its position). Read from the expanded terms (the constraint rows of a macro element have
    rational coefficients), and from derivatives where a term is anything else."""
    row = [sp.Integer(0)] * len(coef)
    for term, c in sp.expand(e).as_coefficients_dict().items():
        i = where.get(term)
        if i is None:
            return [sp.diff(e, k) for k in coef]
        row[i] += c
    return row


def c1_basis(domain: CompositeRectangle, degree: int = 3, normal_slope_degree: int = 1,
             aspect: sp.Rational = sp.Integer(1)) -> MacroBasis:
    """The C¹ piecewise-polynomial basis on ``domain``'s pieces with corner DOFs (w, w_x, w_y).

    Constraints on the Σ_t dim P_degree piece coefficients (in ξ, η; C¹ in ξ, η is C¹ in x, y):
    on every interior edge the jump of the value and of both first derivatives vanishes identically;
    on every outer edge the normal slope is a polynomial of degree ≤ ``normal_slope_degree`` along
    the edge (degree 1: linear, as Clough–Felippa's outer edges, so that the slope along a shared edge
    depends on that edge's two corners only and neighbours are C¹). Interior parameters left after
    the constraints are eliminated by static condensation of ∫(Δw)² dA, the minimiser for given corner
    DOFs (``aspect`` = a/b enters Δ = (∂ξξ + (a/b)² ∂ηη)/a²). With the outer trace of w and ∇w fixed by
    the corner DOFs, ∫(w_xx w_yy − w_xy²) dA = ∮ w_x ∂_s w_y ds is fixed as well, so this is also the
    condensation of the linear Kirchhoff bending energy for every ν: T depends on the geometry only —
    on a/b, which is a number here (``aspect``): the element stays valid (C¹) for other rectangles,
    but is the energy minimiser only for that aspect ratio. (The built-in diagonal split leaves no
    interior parameter, so none of this applies to it.)"""
    pieces = domain.pieces
    for tri in pieces:  # the per-segment outer conditions only make the trace the edge's own if …
        for v in tri:
            if v not in CORNERS and (v[0] in (0, 1) or v[1] in (0, 1)):
                raise ValueError(f"sub-triangle vertex {v} lies inside a side of the square: c1_basis imposes the "
                                 "outer-edge conditions per segment, so interior functions could keep a trace on "
                                 "that side and neighbours would not match; split with vertices on the sides "
                                 "only at the corners")
    mons = [XI ** i * ETA ** j for i in range(degree + 1) for j in range(degree + 1 - i)]
    nm = len(mons)
    coef = sp.symbols(f"k0:{nm * len(pieces)}")
    P = [sum((coef[nm * t + k] * mons[k] for k in range(nm)), sp.Integer(0)) for t in range(len(pieces))]
    eqs = []
    for edge, owners in _edges(pieces).items():
        A, B = sorted(edge)
        if len(owners) == 2:
            d = P[owners[0]] - P[owners[1]]
            for e in (d, sp.diff(d, XI), sp.diff(d, ETA)):
                eqs += _on_line(e, A, B)
        else:  # an outer edge (CompositeRectangle checked the tiling): on x = const or y = const
            dn = sp.diff(P[owners[0]], XI if A[0] == B[0] else ETA)
            cs = _on_line(dn, A, B)[::-1]  # ascending powers of s
            eqs += cs[normal_slope_degree + 1:]
    where = {k: i for i, k in enumerate(coef)}
    Amat = sp.Matrix([_linear_row(e, coef, where) for e in eqs if e != 0])
    Z = sp.Matrix.hstack(*Amat.nullspace())  # coefficients of the constrained space, one column each
    rank = len(coef) - Z.cols

    # corner DOFs (in ξ, η: w, w_ξ, w_η); corner c is evaluated in the first piece containing it
    dofs = [(c, kind) for c in range(4) for kind in ("w", "w_x", "w_y")]
    F = []
    for c, kind in dofs:
        vx, vy = CORNERS[c]
        t = domain.piece_of(vx, vy)
        e = {"w": P[t], "w_x": sp.diff(P[t], XI), "w_y": sp.diff(P[t], ETA)}[kind]
        F.append([sp.diff(e.xreplace({XI: vx, ETA: vy}), k) for k in coef])
    F = sp.Matrix(F) * Z
    if F.rank() < len(dofs):
        raise ValueError(f"the corner DOFs are not independent on the constrained space (rank {F.rank()} of "
                         f"{len(dofs)}): the pieces and edge conditions do not give a {len(dofs)}-DOF element")
    n_int = Z.cols - len(dofs)
    if n_int == 0:
        G = Z * F.inv()
        how = (f"none left: the {rank} independent C¹ and outer-edge constraints on {len(coef)} piece coefficients "
               f"leave exactly the {len(dofs)} corner DOFs (the basis is unique; T is empty)")
    else:
        # particular solution for the corner DOFs + the interior directions (F Zi = 0), then condensation
        Zi = Z * sp.Matrix.hstack(*F.nullspace())
        Ze = Z * F.pinv()  # any right inverse works: the condensed basis is unique
        ka = sp.Rational(aspect) ** 2
        # ∫_t Δu Δv dA is a bilinear form in the piece coefficients: with the Gram matrix of the
        # monomials' Laplacians on each piece, H_t[k, l] = ∫_t Δm_k Δm_l, it is U_tᵀ H_t V_t (exact
        # rationals, the same numbers as integrating each product, in a fraction of the time)
        lap = [sp.Poly(sp.diff(mk, XI, 2) + ka * sp.diff(mk, ETA, 2), XI, ETA) for mk in mons]
        gram = []
        for tri in pieces:
            H = sp.zeros(nm, nm)
            for k in range(nm):
                for l in range(k, nm):
                    prod = lap[k] * lap[l]
                    H[k, l] = H[l, k] = sum((cf * _moment(tri, p, q) for (p, q), cf in prod.terms()), sp.Integer(0))
            gram.append(H)

        def energy_matrix(U, V):
            out = sp.zeros(U.cols, V.cols)
            for t, H in enumerate(gram):
                out += U[nm * t:nm * (t + 1), :].T * H * V[nm * t:nm * (t + 1), :]
            return out
        Kii, Kie = energy_matrix(Zi, Zi), energy_matrix(Zi, Ze)
        G = Ze - Zi * Kii.LUsolve(Kie)
        how = (f"static condensation: the {rank} constraints on {len(coef)} piece coefficients leave {n_int} interior "
               f"parameters, set to minimise ∫(Δw)² dA for given corner DOFs (a/b = {aspect}; independent of ν)")
    a, b = domain.a, domain.b
    scale = {"w": sp.Integer(1), "w_x": a, "w_y": b}  # ∂/∂x = (1/a)∂/∂ξ: the slope functions carry a, b
    to_xy = {XI: x / a, ETA: y / b}

    def functions(cols, scales):
        out = []
        for j, sc in enumerate(scales):
            pj = [sp.expand(sum((cols[nm * t + k, j] * mons[k] for k in range(nm)), sp.Integer(0))) for t in range(len(pieces))]
            out.append(sum((c * sc * p.xreplace(to_xy) for c, p in zip(domain.chi, pj)), sp.Integer(0)))
        return out
    shapes = functions(G, [scale[kind] for _, kind in dofs])
    interior = functions(Zi, [sp.Integer(1)] * n_int) if n_int else []
    return MacroBasis(shapes, dofs, len(coef), rank, n_int, how, interior)
