"""Exact sparse Laurent polynomials, the arithmetic under the domains' exact integrals (domain.py).

Polynomials in some variables, other symbols and the inverses of symbols, with rational
coefficients: what products of shape functions and their derivatives are. They know nothing of
domains; two representations, for two hot spots of a derivation:

- ``laurent_poly``: sympy's sparse ring over QQ (the rectangle's integrals, monomial by monomial);
- ``PackedPolynomials``: integer coefficients over one common denominator, a monomial packed into
  one Python integer with ``BITS`` bits per variable slot, so that multiplying monomials is adding
  integers. sympy's ring does the same ~10× slower; the Specht triangle's 4 × 81 stiffness
  integrals are the hot spot of its generation. A polynomial is a pair (terms, den):
  {packed monomial: integer coefficient} and the common denominator.
"""
from __future__ import annotations

import math
from functools import lru_cache

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.rings import ring


class NotLaurent(Exception):
    """The expression is not a Laurent polynomial of the kind asked for: the caller falls back to sympy."""


# --------------------------------------------------------------------------- sympy's sparse ring
@lru_cache(maxsize=None)
def laurent_ring(gens: tuple, syms: tuple):
    """Sparse polynomial ring over QQ in ``gens``, ``syms`` and the inverses of ``syms``."""
    inv = tuple(sp.Dummy(f"inv_{s.name}") for s in syms)
    R, *_ = ring(gens + syms + inv, QQ)
    return R


@lru_cache(maxsize=8192)
def laurent_poly(expr: sp.Expr, gens: tuple, syms: tuple):
    """expr as a sparse polynomial in ``gens``, ``syms`` and 1/``syms`` (raises NotLaurent otherwise),
    built bottom-up so that shared factors (shape-function derivatives) are converted once."""
    R = laurent_ring(gens, syms)
    if expr.is_Add or expr.is_Mul:
        parts = [laurent_poly(t, gens, syms) for t in expr.args]
        out = parts[0]
        for q in parts[1:]:
            out = out + q if expr.is_Add else out * q
        return out
    if expr.is_Rational:
        return R(QQ(int(expr.p), int(expr.q)))
    if expr.is_Symbol:
        if expr in gens:
            return R.gens[gens.index(expr)]
        if expr in syms:
            return R.gens[len(gens) + syms.index(expr)]
    if expr.is_Pow and expr.exp.is_Integer:
        n = int(expr.exp)
        if n > 0:
            return laurent_poly(expr.base, gens, syms) ** n
        if expr.base in syms:
            return R.gens[len(gens) + len(syms) + syms.index(expr.base)] ** (-n)
    raise NotLaurent(expr)


# --------------------------------------------------------------------------- packed monomials
BITS = 8
MASK = (1 << BITS) - 1


def padd(p, q):
    """p + q."""
    (tp, dp), (tq, dq) = p, q
    den = dp * dq // math.gcd(dp, dq)
    fp, fq = den // dp, den // dq
    out = {e: c * fp for e, c in tp.items()} if fp != 1 else dict(tp)
    get = out.get
    for e, c in tq.items():
        out[e] = get(e, 0) + c * fq
    return _pnorm({e: c for e, c in out.items() if c}, den)


def psum(parts):
    """Σ parts in one pass over a common denominator (adding them pairwise with padd copies the
    growing sum each time: quadratic, most of a triangle's completeness check)."""
    den = 1
    for _, d in parts:
        den = den * d // math.gcd(den, d)
    out: dict[int, int] = {}
    get = out.get
    for tp, dp in parts:
        f = den // dp
        for e, c in tp.items():
            out[e] = get(e, 0) + c * f
    return _pnorm({e: c for e, c in out.items() if c}, den)


def pmul(p, q):
    """p · q."""
    (tp, dp), (tq, dq) = p, q
    if len(tp) < len(tq):
        tp, tq = tq, tp
    out: dict[int, int] = {}
    get = out.get
    for e2, c2 in tq.items():
        for e1, c1 in tp.items():
            k = e1 + e2
            out[k] = get(k, 0) + c1 * c2
    return _pnorm({e: c for e, c in out.items() if c}, dp * dq)


def _pnorm(terms, den):
    g = den
    for c in terms.values():
        g = math.gcd(g, c)
        if g == 1:
            break
    if g != 1:
        terms = {e: c // g for e, c in terms.items()}
        den //= g
    return terms, den


def ppow(p, n: int):
    """p ** n (n ≥ 0) by repeated squaring."""
    out = ({0: 1}, 1)
    while n:
        if n & 1:
            out = pmul(out, p)
        n >>= 1
        if n:
            p = pmul(p, p)
    return out


@lru_cache(maxsize=65536)
def monomial(net: tuple) -> sp.Expr:
    """The sympy monomial of ((symbol, exponent), …)."""
    return sp.Mul(*[s ** e for s, e in net])


def _term(c: sp.Expr, mono: sp.Expr) -> sp.Expr:
    """c·mono for a number c and a monomial, built directly (the canonical Mul: number first, then the
    monomial's sorted factors) instead of through Mul.flatten, the hot spot of the Specht integrals."""
    if mono == 1 or c == 1:
        return c * mono
    args = mono.args if mono.is_Mul else (mono,)
    return sp.Mul._from_args((c,) + args)


class PackedPolynomials:
    """Packed polynomials whose first slots are the ``lead`` variables, in order (the triangle's area
    coordinates: their exponents are read directly, slot k at bit k·BITS); every other symbol, and the
    inverse of a symbol (key ("inv", symbol)), gets the next free slot when first met. One instance per
    set of lead variables: slots and the expression cache are shared by everything it converts."""

    def __init__(self, lead: tuple[sp.Symbol, ...]) -> None:
        self.lead = tuple(lead)
        self._slot: dict = {s: k for k, s in enumerate(self.lead)}  # symbol or ("inv", symbol) → slot
        self._slot_key: list = list(self.lead)
        self._cache: dict = {}
        self.net_exponents = lru_cache(maxsize=65536)(self._net_exponents)

    def slot(self, key) -> int:
        k = self._slot.get(key)
        if k is None:
            k = self._slot[key] = len(self._slot_key)
            self._slot_key.append(key)
        return k

    def to_poly(self, expr: sp.Expr):
        """expr as an exact packed polynomial (raises NotLaurent for anything else); cached by expression."""
        hit = self._cache.get(expr)
        if hit is not None:
            return hit
        if expr.is_Add or expr.is_Mul:
            parts = [self.to_poly(t) for t in expr.args]
            out = parts[0]
            for q in parts[1:]:
                out = padd(out, q) if expr.is_Add else pmul(out, q)
        elif expr.is_Rational:
            out = ({0: int(expr.p)}, int(expr.q)) if expr.p else ({}, 1)
        elif expr.is_Symbol:
            out = ({1 << (BITS * self.slot(expr)): 1}, 1)
        elif expr.is_Pow and expr.exp.is_Integer and (expr.exp > 0 or expr.base.is_Symbol):
            n = int(expr.exp)
            if n > 0:
                out = ppow(self.to_poly(expr.base), n)
            else:
                out = ({(-n) << (BITS * self.slot(("inv", expr.base))): 1}, 1)
        else:
            raise NotLaurent(expr)
        if len(self._cache) > 200000:
            self._cache.clear()
        self._cache[expr] = out
        return out

    def _net_exponents(self, rest: int) -> tuple:
        """((symbol, net exponent), …) of the slots above the lead ones packed in ``rest`` (the first of
        them at bit 0), s·(1/s) cancelled, sorted by name."""
        net: dict = {}
        k = len(self.lead)
        while rest:
            e = rest & MASK
            if e:
                key = self._slot_key[k]
                sym, sign = (key[1], -1) if isinstance(key, tuple) else (key, 1)
                net[sym] = net.get(sym, 0) + sign * e
            rest >>= BITS
            k += 1
        return tuple(sorted(((s, e) for s, e in net.items() if e), key=lambda kv: kv[0].name))

    def from_rest(self, acc: dict, make) -> sp.Expr:
        """Σ over packed monomials above the lead slots with coefficients make(v); the common monomial
        factor is taken out (Δ⁻² × (…) instead of a Δ⁻² in every term)."""
        merged: dict = {}
        for rest, v in acc.items():
            key = self.net_exponents(rest)
            merged[key] = merged.get(key, 0) + v
        terms = [(dict(k), make(v)) for k, v in merged.items() if v != 0]
        terms = [(k, c) for k, c in terms if c != 0]
        if not terms:
            return sp.Integer(0)
        syms = set().union(*[set(k) for k, _ in terms])
        common = {s: min(k.get(s, 0) for k, _ in terms) for s in syms}
        common = {s: e for s, e in common.items() if e}
        order = sorted(syms, key=lambda s: s.name)
        body = sp.Add(*[_term(c, monomial(tuple((s, k.get(s, 0) - common.get(s, 0)) for s in order
                                                if k.get(s, 0) != common.get(s, 0))))
                        for k, c in terms])
        return monomial(tuple(sorted(common.items(), key=lambda kv: kv[0].name))) * body
