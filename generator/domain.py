"""Reference domains of prototypes: coordinates, geometry parameters, exact integrals, quadrature.

A domain maps reference coordinates (ξ ∈ [0, 1] for an interval; (ξ, η) ∈ [0, 1]² for a
rectangle) to material coordinates of the stress-free reference (x = Lξ; x = aξ, y = bη). Shape
functions are written in material coordinates, so derivatives ∂/∂x, ∂/∂y are plain sympy
derivatives and quadrature points are expressions in the geometry parameters.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.integrals.quadrature import gauss_legendre
from sympy.polys.domains import QQ
from sympy.polys.rings import ring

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
        return sp.integrate(sp.expand(expr), (x, 0, self.L))

    def to_material(self, reference):
        return {x: self.L * reference[0]}

    def quadrature(self, order):
        return [QuadraturePoint((p,), self.to_material((p,)), w * self.L) for p, w in gauss_legendre_01(order)]

    def describe_quadrature(self, order):
        return f"{order}-point Gauss–Legendre on [0, L] (exact to degree {2 * order - 1})"

    def canonical(self):
        return f"Interval(L={self.L})"


class _NotLaurent(Exception):
    pass


@lru_cache(maxsize=None)
def _laurent_ring(syms: tuple):
    """Sparse polynomial ring over QQ in x, y, the symbols and their inverses."""
    inv = tuple(sp.Dummy(f"inv_{s.name}") for s in syms)
    R, *_ = ring((x, y) + syms + inv, QQ)
    return R


@lru_cache(maxsize=8192)
def _laurent_poly(expr: sp.Expr, syms: tuple):
    """expr as a sparse polynomial in x, y, syms and 1/syms (raises _NotLaurent otherwise), built
    bottom-up so that shared factors (shape-function derivatives) are converted once."""
    R = _laurent_ring(syms)
    if expr.is_Add or expr.is_Mul:
        parts = [_laurent_poly(t, syms) for t in expr.args]
        out = parts[0]
        for q in parts[1:]:
            out = out + q if expr.is_Add else out * q
        return out
    if expr.is_Rational:
        return R(QQ(int(expr.p), int(expr.q)))
    if expr.is_Symbol:
        if expr in (x, y):
            return R.gens[(x, y).index(expr)]
        if expr in syms:
            return R.gens[2 + syms.index(expr)]
    if expr.is_Pow and expr.exp.is_Integer:
        n = int(expr.exp)
        if n > 0:
            return _laurent_poly(expr.base, syms) ** n
        if expr.base in syms:
            return R.gens[2 + len(syms) + syms.index(expr.base)] ** (-n)
    raise _NotLaurent(expr)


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
        syms = tuple(sorted((expr.free_symbols - {x, y}) | {self.a, self.b}, key=lambda s: s.name))
        try:
            p = _laurent_poly(expr, syms)
        except _NotLaurent:
            return sp.integrate(sp.expand(expr), (x, 0, self.a), (y, 0, self.b))
        n, ia, ib = len(syms), syms.index(self.a), syms.index(self.b)
        acc: dict[tuple[int, ...], object] = {}  # net exponents of syms → QQ coefficient
        for monom, coeff in p.terms():
            i, j = monom[0], monom[1]
            net = [monom[2 + k] - monom[2 + n + k] for k in range(n)]
            net[ia] += i + 1
            net[ib] += j + 1
            key = tuple(net)
            acc[key] = acc.get(key, QQ(0)) + coeff / QQ((i + 1) * (j + 1))
        return sp.Add(*[sp.Rational(int(c.numerator), int(c.denominator)) * sp.Mul(*[s ** e for s, e in zip(syms, key)])
                        for key, c in sorted(acc.items()) if c])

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
