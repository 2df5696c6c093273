"""Reference domains of prototypes: coordinates, geometry parameters, exact integrals, quadrature.

A domain maps reference coordinates (ξ ∈ [0, 1] for an interval; (ξ, η) ∈ [0, 1]² for a
rectangle) to material coordinates of the stress-free reference (x = Lξ; x = aξ, y = bη). Shape
functions are written in material coordinates, so derivatives ∂/∂x, ∂/∂y are plain sympy
derivatives and quadrature points are expressions in the geometry parameters. The exact sparse
polynomial arithmetic under the integrals is in polynomials.py.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.integrals.quadrature import gauss_legendre
from sympy.polys.domains import QQ

from .polynomials import BITS, MASK, NotLaurent, PackedPolynomials, laurent_poly, monomial, pmul, ppow, psum

x, y = sp.symbols("x y", real=True)

# Digits carried by the quadrature abscissae and weights before rounding to double; sympy's
# Gauss–Legendre routine is pure Python, so the generated tables are identical on every machine.
QUAD_DIGITS = 30


@lru_cache(maxsize=None)
def gauss_legendre_01(n: int) -> tuple[tuple[sp.Float, sp.Float], ...]:
    """n-point Gauss–Legendre rule on [0, 1] (exact for degree 2n − 1)."""
    if not 1 <= n <= 20:
        raise ValueError(f"Gauss–Legendre order {n} is out of range 1..20")
    pts, wts = gauss_legendre(n, QUAD_DIGITS)
    half = sp.Rational(1, 2)
    return tuple((sp.Float(half * (p + 1), QUAD_DIGITS), sp.Float(half * w, QUAD_DIGITS)) for p, w in zip(pts, wts))


@dataclass(frozen=True)
class QuadraturePoint:
    reference: tuple[sp.Float, ...]  # (ξ,) or (ξ, η)
    point: dict  # material coordinate symbol → expression in geometry parameters
    weight: sp.Expr  # includes the Jacobian of the map


class Domain:
    dim: int
    coordinates: tuple[sp.Symbol, ...]
    geometry: tuple[sp.Symbol, ...]
    extra_symbols: tuple[sp.Symbol, ...] = ()
    admissible_description = "a polynomial in the material coordinates"

    def derivative(self, expr: sp.Expr, order: tuple[int, ...]) -> sp.Expr:
        for c, k in zip(self.coordinates, order):
            if k:
                expr = sp.diff(expr, c, k)
        if any(order[len(self.coordinates):]):
            return sp.Integer(0)
        return expr

    def evaluate(self, expr: sp.Expr, point: dict) -> sp.Expr:
        # xreplace where it gives what subs gives (symbols replaced by values free of them): subs'
        # generic matching was half of a plate's derivation
        point = {k: sp.sympify(v) for k, v in point.items()}
        if all(isinstance(k, sp.Symbol) for k in point) and not any(v.has(*point) for v in point.values()):
            return sp.sympify(expr).xreplace(point)
        return sp.sympify(expr).subs(point)

    def is_admissible(self, expr: sp.Expr) -> bool:
        return sp.sympify(expr).is_polynomial(*self.coordinates)

    def integrate(self, expr: sp.Expr) -> sp.Expr:
        raise NotImplementedError

    def quadrature(self, order: int) -> list[QuadraturePoint]:
        raise NotImplementedError

    def to_material(self, reference: tuple) -> dict:
        raise NotImplementedError

    def canonical(self) -> str:
        raise NotImplementedError

    def describe_quadrature(self, order: int) -> str:
        raise NotImplementedError


class Interval(Domain):
    """0 ≤ x ≤ L, reference ξ = x/L."""

    dim = 1

    def __init__(self, length: sp.Symbol | None = None):
        self.L = length if length is not None else sp.Symbol("L", positive=True)
        self.coordinates = (x,)
        self.geometry = (self.L,)

    def integrate(self, expr):
        # Term by term, c x^k → c L^(k+1)/(k+1), when every term of the expanded integrand is a
        # monomial in x (every product of shape functions and their derivatives is): the result of
        # sp.integrate, term for term, without its general machinery (half of a beam's derivation)
        e = sp.expand(expr)
        out = []
        for t in sp.Add.make_args(e):
            c, k = t.as_coeff_exponent(x)
            if c.has(x) or not (k.is_Integer and k >= 0):
                return sp.integrate(e, (x, 0, self.L))
            out.append(c * self.L ** (k + 1) / (k + 1))
        return sp.Add(*out)

    def to_material(self, reference):
        return {x: self.L * reference[0]}

    def quadrature(self, order):
        return [QuadraturePoint((p,), self.to_material((p,)), w * self.L) for p, w in gauss_legendre_01(order)]

    def describe_quadrature(self, order):
        return f"{order}-point Gauss–Legendre on [0, L] (exact to degree {2 * order - 1})"

    def canonical(self):
        return f"Interval(L={self.L})"


class Rectangle(Domain):
    """0 ≤ x ≤ a, 0 ≤ y ≤ b, reference ξ = x/a, η = y/b."""

    dim = 2

    def __init__(self, a: sp.Symbol | None = None, b: sp.Symbol | None = None):
        self.a = a if a is not None else sp.Symbol("a", positive=True)
        self.b = b if b is not None else sp.Symbol("b", positive=True)
        self.coordinates = (x, y)
        self.geometry = (self.a, self.b)

    def integrate(self, expr):
        """Exact ∫∫ expr dx dy. Polynomials in x, y (coefficients Laurent polynomials in the other
        symbols, as products of shape-function derivatives are) are integrated monomial by monomial
        with sparse polynomial arithmetic — ∫∫ x^i y^j = a^(i+1) b^(j+1)/((i+1)(j+1)) — which is
        exact and ~100× faster than ``sp.integrate`` for 16 × 16 plate matrices; anything else falls
        back to ``sp.integrate``."""
        expr = sp.sympify(expr)
        syms = tuple(sorted((expr.free_symbols - {x, y}) | {self.a, self.b} | set(self.indicators),
                            key=lambda s: s.name))
        try:
            p = laurent_poly(expr, (x, y), syms)
        except NotLaurent:
            return self._integrate_fallback(expr)
        n, ia, ib = len(syms), syms.index(self.a), syms.index(self.b)
        acc: dict[tuple[int, ...], object] = {}  # net exponents of syms → QQ coefficient
        for monom, coeff in p.terms():
            i, j = monom[0], monom[1]
            net = [monom[2 + k] - monom[2 + n + k] for k in range(n)]
            moment = self._moment(expr, i, j, net, syms)  # may clear the indicators' exponents in net
            if not moment:
                continue
            net[ia] += i + 1
            net[ib] += j + 1
            key = tuple(net)
            acc[key] = acc.get(key, QQ(0)) + coeff * moment
        return sp.Add(*[sp.Rational(int(c.numerator), int(c.denominator)) * sp.Mul(*[s ** e for s, e in zip(syms, key)])
                        for key, c in sorted(acc.items()) if c])

    # piecewise subclasses (composite.CompositeRectangle) integrate per piece through these two
    indicators: tuple = ()

    def _moment(self, expr, i: int, j: int, net: list, syms: tuple):
        """∫∫ ξ^i η^j dξ dη over the unit square, as a QQ."""
        return QQ(1, (i + 1) * (j + 1))

    def _integrate_fallback(self, expr):
        return sp.integrate(sp.expand(expr), (x, 0, self.a), (y, 0, self.b))

    def to_material(self, reference):
        return {x: self.a * reference[0], y: self.b * reference[1]}

    def quadrature(self, order):
        rule = gauss_legendre_01(order)
        return [QuadraturePoint((px, py), self.to_material((px, py)), wx * wy * self.a * self.b)
                for py, wy in rule for px, wx in rule]

    def describe_quadrature(self, order):
        return f"{order}×{order}-point tensor Gauss–Legendre on [0, a]×[0, b]"

    def canonical(self):
        return f"Rectangle(a={self.a}, b={self.b})"


# --------------------------------------------------------------------------- triangles
L1, L2, L3 = sp.symbols("L1 L2 L3", real=True)
AREA_COORDINATES = (L1, L2, L3)

# Named geometry constants of a triangle. Shape functions may use them; the Triangle domain
# replaces them by their expressions in the vertex coordinates (``Triangle.values``) whenever a
# result leaves the domain (evaluate, integrate, to_material), so nothing but kernel parameters
# reaches the C source. Edge i is the edge opposite vertex i; (i, j, k) cyclic.
TRIANGLE_B = sp.symbols("b_1 b_2 b_3", real=True)  # b_i = y_j − y_k
TRIANGLE_C = sp.symbols("c_1 c_2 c_3", real=True)  # c_i = x_k − x_j
TRIANGLE_D = sp.Symbol("Delta", positive=True)  # Δ = 2A (twice the signed area; > 0 counter-clockwise)
TRIANGLE_LSQ = sp.symbols("lsq_1 lsq_2 lsq_3", positive=True)  # l_i² = b_i² + c_i²
TRIANGLE_L = sp.symbols("l_1 l_2 l_3", positive=True)  # l_i = √(l_i²), length of edge i
TRIANGLE_MU = sp.symbols("mu_1 mu_2 mu_3", real=True)  # μ_i = (l_k² − l_j²)/l_i² (Specht)

# Exact sparse polynomials of the triangle's integrals, point values and zero tests: the area
# coordinates take slots 0–2 (their exponents are read directly below), any other symbol the next.
_PACKED = PackedPolynomials(AREA_COORDINATES)

# Symmetric quadrature rules on the triangle, as orbits in area coordinates with weights normalised
# to Σ w = 1 (∫ f dA ≈ A Σ_p w_p f(p)). '3': the centroid; '21' (a, w): the 3 points (a, a, 1 − 2a);
# '111' (a, b, w): the 6 permutations of (a, b, 1 − a − b). Degrees 1, 2, 5 are closed forms
# (centroid; the interior 3-point rule of Strang & Fix 1973; Radon's 7-point rule, 1948). Degrees 4
# and 6 are Dunavant's rules (Int. J. Numer. Meth. Eng. 21 (1985) 1129–1148, 6 and 12 points, all
# points interior, positive weights), re-solved here from his 15-digit values by Newton iterations on
# the moment equations of every monomial up to the degree at 60 digits (residual < 1e-60) and
# tabulated with 40 digits; tests/generator/library/test_triangles.py re-checks exactness against
# ∫ L1^a L2^b L3^c dA = 2A a! b! c!/(a + b + c + 2)!.
_R15 = sp.sqrt(15)
TRIANGLE_RULES: dict[int, tuple[str, list]] = {
    1: ("1-point centroid rule", [("3", 1)]),
    2: ("3-point interior rule (Strang & Fix 1973)", [("21", sp.Rational(1, 6), sp.Rational(1, 3))]),
    4: ("6-point rule (Dunavant 1985)", [
        ("21", "0.09157621350977074345957146340220150785433", "0.1099517436553218676383263249002105289631"),
        ("21", "0.4459484909159648863183292538830519883991", "0.2233815896780114656950070084331228043703")]),
    5: ("7-point rule (Radon 1948)", [
        ("3", sp.Rational(9, 40)),
        ("21", (6 - _R15) / 21, (155 - _R15) / 1200),
        ("21", (6 + _R15) / 21, (155 + _R15) / 1200)]),
    6: ("12-point rule (Dunavant 1985)", [
        ("21", "0.063089014491502228340331602870819157341", "0.05084490637020681692093680910686898404679"),
        ("21", "0.249286745170910421291638553107019076088", "0.1167862757263793660252896113855794413261"),
        ("111", "0.05314504984481694735324967163139814699377", "0.3103524510337844054166077339565521532032",
         "0.08285107561837357519355345642044245398023")]),
}


def _qf(v) -> sp.Float:
    """A tabulated value (decimal string or exact sympy number) as a QUAD_DIGITS-digit Float."""
    return sp.Float(v, QUAD_DIGITS) if isinstance(v, str) else sp.Float(sp.N(v, QUAD_DIGITS + 10), QUAD_DIGITS)


def triangle_rule_degree(order: int) -> int:
    """The tabulated degree used for a requested degree: the lowest one ≥ ``order``."""
    for d in sorted(TRIANGLE_RULES):
        if d >= order:
            return d
    raise ValueError(f"no symmetric triangle rule of degree {order}; tabulated degrees are {sorted(TRIANGLE_RULES)}")


@lru_cache(maxsize=None)
def triangle_rule(order: int) -> tuple[tuple[tuple[sp.Float, sp.Float, sp.Float], sp.Float], ...]:
    """((L1, L2, L3), w) of the symmetric rule exact to degree ≥ ``order``; Σ w = 1."""
    import itertools
    out = []
    for orbit in TRIANGLE_RULES[triangle_rule_degree(order)][1]:
        kind, *vals = orbit
        if kind == "3":
            third = sp.Float(sp.Rational(1, 3), QUAD_DIGITS)
            out.append(((third, third, third), _qf(vals[0])))
        elif kind == "21":
            a, w = _qf(vals[0]), _qf(vals[1])
            c = sp.Float(1 - 2 * a, QUAD_DIGITS)
            out += [((a, a, c), w), ((a, c, a), w), ((c, a, a), w)]
        else:
            a, b, w = _qf(vals[0]), _qf(vals[1]), _qf(vals[2])
            c = sp.Float(1 - a - b, QUAD_DIGITS)
            out += [(p, w) for p in itertools.permutations((a, b, c))]
    return tuple(out)


class Triangle(Domain):
    """A triangle with vertices (x1, y1), (x2, y2), (x3, y3), counter-clockwise, in area coordinates.

    Kernel inputs: the element's geometry parameters are the six vertex coordinates
    ``x1, y1, x2, y2, x3, y3`` (any translated frame gives the same kernels: every result depends on
    coordinate differences only), followed by optional extra parameters ``signs`` (Morley's edge
    signs σ_i). All of them may take either sign (``signed_geometry``).

    Shape functions are written in the area coordinates L1, L2, L3 (``local_coordinates``, symmetric:
    L1 + L2 + L3 = 1 holds at every point the domain evaluates) and in the named triangle constants
    (``constant_definitions``, in this order; (i, j, k) cyclic, edge i opposite vertex i):

        b_i = y_j − y_k,  c_i = x_k − x_j,  Δ = 2A = b_1 c_2 − b_2 c_1,
        lsq_i = l_i² = b_i² + c_i²,  l_i = √(lsq_i) (length of edge i),  μ_i = (l_k² − l_j²)/l_i² (Specht),

    The unit outward normal of edge i is n_i = −(b_i, c_i)/l_i and its height h_i = Δ/l_i.
    Derived expressions (quadrature tables and weights, M, Q, K) keep these constants as symbols: the
    generated C evaluates each once per element (``const double G_b_1 = P_y2 - P_y3;``), and
    ``resolve`` replaces them by their expressions in the vertex coordinates (``values``) for sympy
    and numpy consumers. Values at nodes, ``to_material`` and ``reduce`` are resolved.

    ``coordinates`` are the material coordinates x, y (what DOF kinds and energy derivatives mean):
    x = Σ L_i x_i, ∂L_i/∂x = b_i/Δ, ∂L_i/∂y = c_i/Δ. ``derivative`` eliminates L1 = 1 − L2 − L3 and
    applies ∂/∂x = (b_2 ∂/∂L2 + b_3 ∂/∂L3)/Δ, ∂/∂y = (c_2 ∂/∂L2 + c_3 ∂/∂L3)/Δ (equal to
    Σ_i b_i/Δ ∂/∂L_i on L1 + L2 + L3 = 1, with two terms instead of three); an expression may also
    contain x, y, which are replaced by Σ L_i x_i, Σ L_i y_i. Nodes are given in x, y (expressions in
    the vertex coordinates); quadrature points map the area coordinates to numbers.

    Exact integrals: ∫ L1^a L2^b L3^c dA = Δ a! b! c!/(a + b + c + 2)! (exact sparse polynomial
    arithmetic). Quadrature ``order`` is the polynomial degree of the rule (``TRIANGLE_RULES``:
    degrees 1, 2, 4, 5, 6 with 1, 3, 6, 7, 12 points; degree 3 uses the degree-4 rule). The reference
    coordinates of the shape kernel and of ``node_reference`` are (ξ, η) = (L2, L3): vertex 1 at
    (0, 0), 2 at (1, 0), 3 at (0, 1), x = x1 + ξ(x2 − x1) + η(x3 − x1). Kernels assume a
    counter-clockwise triangle (Δ > 0): a clockwise one gives negative weights and masses; the
    runtime (runtime/trimesh.py) refuses it.
    """

    dim = 2
    admissible_description = ("a polynomial in the area coordinates L1, L2, L3 (and x, y), with coefficients in "
                              "the vertex coordinates and the triangle constants b_i, c_i, Delta, lsq_i, l_i, mu_i")

    def __init__(self, vertices: tuple | None = None, signs: tuple = ()):
        v = tuple(vertices) if vertices is not None else sp.symbols("x1 y1 x2 y2 x3 y3", real=True)
        if len(v) != 6:
            raise ValueError("Triangle(vertices=...) takes six symbols x1, y1, x2, y2, x3, y3")
        self.vertices = v
        self.signs = tuple(signs)
        self.X = ((v[0], v[1]), (v[2], v[3]), (v[4], v[5]))
        self.coordinates = (x, y)
        self.geometry = v + self.signs
        self.signed_geometry = self.geometry
        self.local_coordinates = AREA_COORDINATES
        self.b, self.c, self.D, self.l, self.mu = TRIANGLE_B, TRIANGLE_C, TRIANGLE_D, TRIANGLE_L, TRIANGLE_MU
        self.lsq = TRIANGLE_LSQ
        self.constants = self.b + self.c + (self.D,) + self.lsq + self.l + self.mu
        self.internal_symbols = AREA_COORDINATES + self.constants
        self.extra_symbols = self.internal_symbols  # allowed in shape functions (Prototype.validate)
        X, b, c = self.X, self.b, self.c
        cyc = ((0, 1, 2), (1, 2, 0), (2, 0, 1))
        defs = [(b[i], X[j][1] - X[k][1]) for i, j, k in cyc] + [(c[i], X[k][0] - X[j][0]) for i, j, k in cyc]
        defs.append((self.D, b[0] * c[1] - b[1] * c[0]))
        lsq = self.lsq
        defs += [(lsq[i], b[i] ** 2 + c[i] ** 2) for i in range(3)]
        defs += [(self.l[i], sp.sqrt(lsq[i])) for i in range(3)]
        defs += [(self.mu[i], (lsq[k] - lsq[j]) / lsq[i]) for i, j, k in cyc]
        self.constant_definitions = defs
        values: dict = {}
        for sym, d in defs:
            values[sym] = d.xreplace(values)
        # Δ in the usual vertex form (equal to b_1 c_2 − b_2 c_1)
        values[self.D] = (X[1][0] - X[0][0]) * (X[2][1] - X[0][1]) - (X[2][0] - X[0][0]) * (X[1][1] - X[0][1])
        self.values = values
        self._integrals: dict = {}

    # ---------------------------------------------------------------- helpers
    def resolve(self, expr: sp.Expr) -> sp.Expr:
        """Replace the triangle constants by their expressions in the vertex coordinates."""
        return sp.sympify(expr).xreplace(self.values)

    def _xy(self, lv: dict) -> dict:
        return {x: sum(lv[L] * X[0] for L, X in zip(AREA_COORDINATES, self.X)),
                y: sum(lv[L] * X[1] for L, X in zip(AREA_COORDINATES, self.X))}

    def _no_xy(self, expr: sp.Expr) -> sp.Expr:
        expr = sp.sympify(expr)
        return expr.xreplace(self._xy({L: L for L in AREA_COORDINATES})) if expr.has(x) or expr.has(y) else expr

    def area_coordinates_of(self, px, py) -> dict:
        """Exact area coordinates of the material point (px, py) (expressions in the vertices)."""
        X = self.X
        den = self.values[self.D]
        out = {}
        for L, (i, j, k) in zip(AREA_COORDINATES, ((0, 1, 2), (1, 2, 0), (2, 0, 1))):
            num = (X[j][0] - px) * (X[k][1] - py) - (X[k][0] - px) * (X[j][1] - py)
            out[L] = sp.cancel(num / den)
        return out

    def reference_of(self, point: dict) -> tuple:
        """(ξ, η) = (L2, L3) of a node given in material coordinates."""
        lv = self.area_coordinates_of(sp.sympify(point[x]), sp.sympify(point[y]))
        return (lv[L2], lv[L3])

    def expand(self, expr: sp.Expr) -> sp.Expr:
        """derive.py's normal form: none (this domain's derivatives and quadrature-point values are
        already in their final form; multiplying them out would only make them longer)."""
        return expr

    def reduce(self, expr: sp.Expr) -> sp.Expr:
        """An exact zero test for identities (``ancfgen check``'s completeness): 0 when expr vanishes
        identically, else one non-zero term of its reduced numerator.

        x, y and L1 are eliminated and every constant is resolved; the denominators Δ, l_i², l_i and
        any other symbol are cleared by multiplying with a monomial; then Δ and l_i² become their
        polynomials in the vertex coordinates and l_i^n = (l_i²)^(n//2) l_i^(n%2). What remains is a
        polynomial in L2, L3, the vertex coordinates, the l_i (to the powers 0 or 1, linearly
        independent over the rational functions of the vertices) and any other symbol: it is zero iff
        all its coefficients are (exact integer arithmetic; sympy's cancel takes minutes here)."""
        e = self.resolve(self._no_xy(expr)).xreplace({L1: 1 - L2 - L3})
        e = e.xreplace({self.values[self.D]: self.D, **{self.values[q]: q for q in self.lsq}})
        e = e.replace(lambda t: t.is_Pow and t.base in self.lsq and t.exp.is_Rational and t.exp.q == 2,
                      lambda t: self.l[self.lsq.index(t.base)] ** int(t.exp.p))
        try:
            terms, den = _PACKED.to_poly(sp.sympify(e))
        except NotLaurent:
            return sp.cancel(sp.expand(e))
        decoded = []
        for ex, cf in terms.items():
            net = dict(_PACKED.net_exponents(ex >> 3 * BITS))
            for k, L in enumerate(AREA_COORDINATES):
                if (ex >> k * BITS) & MASK:
                    net[L] = (ex >> k * BITS) & MASK
            decoded.append((net, cf))
        shift = {}
        for net, _ in decoded:
            for sym, k in net.items():
                shift[sym] = min(shift.get(sym, 0), k)
        lsq_of = {L: q for L, q in zip(self.l, self.lsq)}
        subst = {self.D: _PACKED.to_poly(self.values[self.D]),
                 **{q: _PACKED.to_poly(self.values[q]) for q in self.lsq}}
        powers: dict = {}

        def power(sym, k):  # the same few powers recur in every term
            if (sym, k) not in powers:
                powers[sym, k] = ppow(subst[sym], k)
            return powers[sym, k]

        parts = []
        for net, cf in decoded:
            part = ({0: cf}, 1)
            for sym in set(net) | set(shift):
                k = net.get(sym, 0) - shift.get(sym, 0)
                if not k:
                    continue
                if sym in lsq_of:
                    part = pmul(part, power(lsq_of[sym], k // 2))
                    k %= 2
                    if not k:
                        continue
                base = subst.get(sym)
                part = pmul(part, power(sym, k) if base is not None else _PACKED.to_poly(sym ** k))
            parts.append(part)
        total = psum(parts)
        if not total[0]:
            return sp.Integer(0)
        ex, cf = next(iter(total[0].items()))
        lv = [(ex >> k * BITS) & MASK for k in range(3)]
        return sp.Rational(cf, total[1]) * sp.Mul(*[L ** k for L, k in zip(AREA_COORDINATES, lv)]) \
            * monomial(_PACKED.net_exponents(ex >> 3 * BITS))

    def polynomial_degree(self, expr: sp.Expr) -> int:
        """Total degree in the area coordinates (L1 eliminated), what a rule of that degree integrates."""
        e = sp.expand(self._no_xy(expr).xreplace({L1: 1 - L2 - L3}))
        return sp.Poly(e, L2, L3).total_degree() if e != 0 else 0

    # ---------------------------------------------------------------- Domain interface
    def is_admissible(self, expr):
        return sp.sympify(expr).is_polynomial(x, y, *AREA_COORDINATES)

    def derivative(self, expr, order):
        expr = sp.sympify(expr)
        if any(order[2:]):
            return sp.Integer(0)
        if not any(order):
            return expr
        expr = self._no_xy(expr).xreplace({L1: 1 - L2 - L3})
        b, c, D = self.b, self.c, self.D
        for _ in range(order[0]):
            expr = (b[1] * sp.diff(expr, L2) + b[2] * sp.diff(expr, L3)) / D
        for _ in range(order[1] if len(order) > 1 else 0):
            expr = (c[1] * sp.diff(expr, L2) + c[2] * sp.diff(expr, L3)) / D
        return expr

    def evaluate(self, expr, point):
        """expr at a point given in material coordinates {x: …, y: …} (a node: exact, constants
        resolved) or in area coordinates {L1: …, L2: …, L3: …} (a quadrature point: a polynomial in
        the constants with QUAD_DIGITS-digit coefficients; round-off below 1e-24 is dropped)."""
        keys = set(point)
        expr = sp.sympify(expr)
        if keys == {x, y}:
            lv = self.area_coordinates_of(sp.sympify(point[x]), sp.sympify(point[y]))
            e = expr.xreplace({x: point[x], y: point[y]}).xreplace(lv)
            return self.resolve(e)
        if not keys or not keys <= set(AREA_COORDINATES):
            raise ValueError(f"triangle point {point}: give x, y or the area coordinates L1, L2, L3")
        lv = {L: sp.sympify(v) for L, v in point.items()}
        missing = [L for L in AREA_COORDINATES if L not in lv]
        if len(missing) > 1:
            raise ValueError(f"triangle point {point} needs at least two area coordinates")
        if missing:
            lv[missing[0]] = 1 - sum(lv.values())
        expr = self._no_xy(expr)
        try:
            terms, den = _PACKED.to_poly(expr)
        except NotLaurent:
            return sp.expand(expr.xreplace(lv))
        import mpmath
        with mpmath.workdps(QUAD_DIGITS + 10):
            lm = [mpmath.mpf(lv[L]) if not lv[L].is_Rational else mpmath.mpf(int(lv[L].p)) / int(lv[L].q)
                  for L in AREA_COORDINATES]
            acc: dict = {}
            for e, cf in terms.items():
                v = mpmath.mpf(cf) / den * lm[0] ** (e & MASK) * lm[1] ** ((e >> BITS) & MASK) \
                    * lm[2] ** ((e >> 2 * BITS) & MASK)
                rest = e >> 3 * BITS
                acc[rest] = acc.get(rest, 0) + v
            tiny = mpmath.mpf(10) ** -24
            return _PACKED.from_rest(acc, lambda v: sp.Float(v, QUAD_DIGITS) if abs(v) > tiny else 0)

    def integrate(self, expr):
        """Exact ∫ expr dA over the triangle, in the constants (see the class docstring)."""
        expr = sp.sympify(expr)
        hit = self._integrals.get(expr)
        if hit is not None:
            return hit
        e = self._no_xy(expr)
        try:
            terms, den = _PACKED.to_poly(e)
        except NotLaurent:  # e.g. square roots of vertex coordinates: resolve and integrate with sympy
            poly = sp.Poly(sp.expand(self.resolve(e)), *AREA_COORDINATES)
            out = self.D * sum((coef * sp.factorial(a) * sp.factorial(b) * sp.factorial(c) / sp.factorial(a + b + c + 2)
                                for (a, b, c), coef in poly.terms()), sp.Integer(0))
            self._integrals[expr] = out
            return out
        degs = [(e & MASK, (e >> BITS) & MASK, (e >> 2 * BITS) & MASK) for e in terms]
        top = max((a + b + c for a, b, c in degs), default=0) + 2
        fact = [1]
        for k in range(1, top + 1):
            fact.append(fact[-1] * k)
        acc: dict = {}
        for (e, cf), (a, b, c) in zip(terms.items(), degs):
            rest = e >> 3 * BITS
            acc[rest] = acc.get(rest, 0) + cf * fact[a] * fact[b] * fact[c] * (fact[top] // fact[a + b + c + 2])
        scale = den * fact[top]
        out = self.D * _PACKED.from_rest(acc, lambda v: sp.Rational(v, scale))
        self._integrals[expr] = out
        return out

    def to_material(self, reference):
        xi, eta = reference
        lv = {L1: 1 - xi - eta, L2: xi, L3: eta}
        return {**lv, **self._xy(lv), **self.values}

    def quadrature(self, order):
        return [QuadraturePoint((p[1], p[2]), {L1: p[0], L2: p[1], L3: p[2]}, w * self.D / 2)
                for p, w in triangle_rule(order)]

    def describe_quadrature(self, order):
        d = triangle_rule_degree(order)
        asked = f", for degree {order}" if d != order else ""
        return f"symmetric {TRIANGLE_RULES[d][0]} on the triangle, exact to degree {d}{asked}"

    def canonical(self):
        v = ", ".join(f"({a}, {b})" for a, b in self.X)
        s = f"; signs {', '.join(map(str, self.signs))}" if self.signs else ""
        return f"Triangle(vertices {v}; area coordinates L1, L2, L3{s})"
