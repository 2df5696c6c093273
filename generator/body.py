"""Reference *bodies* for continuum prototypes: a beam as a thin solid with cross-section coordinates.

A fully parameterised ANCF element is the paper's transform applied to a conventional continuum
element: its prototype interpolates each displacement component of the body by scalar shape
functions s(x, y[, z]) whose DOFs are values and slopes, including the transverse ones (w_y, w_z).
With S = s ⊗ I_m (m = dim) the position field over the reference body is r(x, y, z) = S q.

``BeamBody`` is the reference body of such a beam, in material coordinates of the straight
stress-free reference (no reference map to invert: J0 = ∂r0/∂X = I, and the tables of ∂s/∂X at the
quadrature points already carry the element's J0 of the map ξ → X through L, b, h):

- ``dim = 3``: 0 ≤ x ≤ L along the axis, −b/2 ≤ y ≤ b/2, −h/2 ≤ z ≤ h/2 (rectangular b × h
  section), reference coordinates ξ = x/L, η = y/b + ½, ζ = z/h + ½ ∈ [0, 1];
- ``dim = 2`` (planar, plane stress): 0 ≤ x ≤ L, −h/2 ≤ y ≤ h/2, out-of-plane thickness b (every
  integral carries the factor b), reference ξ = x/L, η = y/h + ½.

``section="ellipse"`` (3-D only): the elliptic section (y/(b/2))² + (z/(h/2))² ≤ 1 with diameters b and h (a
circle for b = h), the same reference coordinates (those of its bounding box). Its section rules: 1 point (the
centre, weight πbh/4) or 4 points at (±b/(2√2), 0), (0, ±h/(2√2)), weight πbh/16 each — the disk rule at
r = R/√2, mapped affinely, exact to degree 3, i.e. for the quadratic section integrands of
the linearisation.

Geometry parameters (kernel inputs, in this order): L, b, h. Integrals are over the reference
volume: M_FEM = ρ ∫ s sᵀ dV, the distributed load p is per unit volume (gravity p = ρ g).
Quadrature: ``order`` Gauss–Legendre points along the axis × ``section_points`` per cross-section
direction (default 2: exact for the linear cross-section fields of every element here, whose
integrands are at most quadratic in y and z).
"""
from __future__ import annotations

import sympy as sp

from .domain import Domain, QuadraturePoint, gauss_legendre_01, x, y

z = sp.Symbol("z", real=True)


class BeamBody(Domain):
    """Straight beam-shaped reference body with a rectangular cross-section (see the module docstring)."""

    body = True  # a continuum prototype: the ANCF field r has m = dim components (transform.py)
    measure_word = "volume"
    admissible_description = "a polynomial in the material coordinates x, y (, z)"

    def __init__(self, dim: int = 3, section_points: int = 2, L: sp.Symbol | None = None,
                 b: sp.Symbol | None = None, h: sp.Symbol | None = None, section: str = "rectangle"):
        if dim not in (2, 3):
            raise ValueError(f"BeamBody: dim must be 2 (planar, plane stress) or 3, got {dim!r}")
        if isinstance(section_points, bool) or not isinstance(section_points, int) or not 1 <= section_points <= 20:
            raise ValueError(f"BeamBody: section_points must be an integer in 1..20, got {section_points!r}")
        if section not in ("rectangle", "ellipse"):
            raise ValueError(f"BeamBody: section must be 'rectangle' or 'ellipse', got {section!r}")
        if section == "ellipse" and (dim != 3 or section_points not in (1, 2)):
            raise ValueError(f"BeamBody: the elliptic section is 3-D with section_points 1 (centre) or 2 (the 4-point "
                             f"rule, degree 3); got dim = {dim!r}, section_points = {section_points!r}")
        self.section = section
        self.dim = dim
        self.section_points = section_points
        self.L = L if L is not None else sp.Symbol("L", positive=True)
        self.b = b if b is not None else sp.Symbol("b", positive=True)
        self.h = h if h is not None else sp.Symbol("h", positive=True)
        self.coordinates = (x, y, z)[:dim]
        self.geometry = (self.L, self.b, self.h)
        # extent of each cross-section coordinate; in 2-D b is the out-of-plane thickness
        self.extents = (self.b, self.h) if dim == 3 else (self.h,)
        self.thickness = sp.Integer(1) if dim == 3 else self.b

    def with_section_points(self, n: int) -> "BeamBody":
        """The same body with another cross-section rule (n Gauss points per section direction)."""
        return self if n == self.section_points else BeamBody(self.dim, n, self.L, self.b, self.h, self.section)

    def section_area(self) -> sp.Expr:
        """A = b h (rectangle; in 2-D h times the thickness b) or π b h/4 (ellipse)."""
        if self.section == "ellipse":
            return sp.pi * self.b * self.h / 4
        area = self.thickness
        for ext in self.extents:
            area *= ext
        return area

    def _section_moment(self, j: int, k: int) -> sp.Expr:
        """∫_A y^j z^k dA (3-D) or ∫ y^j dy · thickness (2-D, k = 0), exact."""
        if any(e % 2 for e in (j, k)):
            return sp.Integer(0)
        if self.section == "ellipse":  # y = (b/2) ρ cos θ, z = (h/2) ρ sin θ, dA = (b h/4) ρ dρ dθ
            ang = 2 * sp.gamma(sp.Rational(j + 1, 2)) * sp.gamma(sp.Rational(k + 1, 2)) / sp.gamma(sp.Rational(j + k + 2, 2))
            return (self.b / 2) ** (j + 1) * (self.h / 2) ** (k + 1) * ang / (j + k + 2)
        val = self.thickness
        for e, c in zip((j, k)[:self.dim - 1], self.extents):
            val *= 2 * (c / 2) ** (e + 1) / (e + 1)
        return val

    def integrate_section(self, expr: sp.Expr) -> sp.Expr:
        """Exact ∫_A expr dA (2-D: times the thickness), a polynomial in x."""
        expr = sp.expand(sp.sympify(expr))
        if expr == 0:
            return sp.Integer(0)
        sec = self.coordinates[1:]
        total = sp.Integer(0)
        for monom, coeff in sp.Poly(expr, *sec).terms():
            total += coeff * self._section_moment(monom[0], monom[1] if len(monom) > 1 else 0)
        return sp.expand(total)

    def integrate(self, expr: sp.Expr) -> sp.Expr:
        """Exact ∫ expr dV over the body, monomial by monomial: ∫_0^L x^i dx = L^(i+1)/(i+1),
        ∫_{−c/2}^{c/2} y^j dy = 2 (c/2)^(j+1)/(j+1) for even j and 0 for odd j."""
        expr = sp.expand(sp.sympify(expr))
        if expr == 0:
            return sp.Integer(0)
        poly = sp.Poly(expr, *self.coordinates)
        total = sp.Integer(0)
        if self.section == "ellipse":
            for monom, coeff in poly.terms():
                total += coeff * self.L ** (monom[0] + 1) / (monom[0] + 1) * self._section_moment(monom[1], monom[2])
            return sp.expand(total)
        for monom, coeff in poly.terms():
            if any(k % 2 for k in monom[1:]):
                continue
            val = coeff * self.L ** (monom[0] + 1) / (monom[0] + 1)
            for k, c in zip(monom[1:], self.extents):
                val *= 2 * (c / 2) ** (k + 1) / (k + 1)
            total += val
        return sp.expand(total * self.thickness)

    def to_material(self, reference: tuple) -> dict:
        out = {x: self.L * reference[0]}
        for c, r, ext in zip(self.coordinates[1:], reference[1:], self.extents):
            out[c] = ext * (r - sp.Rational(1, 2))
        return out

    def reference_of(self, point: dict) -> tuple:
        """Reference coordinates (ξ, η[, ζ]) ∈ [0, 1] of a node given in material coordinates."""
        ref = [sp.sympify(point[x]) / self.L]
        ref += [sp.sympify(point[c]) / ext + sp.Rational(1, 2) for c, ext in zip(self.coordinates[1:], self.extents)]
        return tuple(sp.simplify(r) for r in ref)

    def _ellipse_rule(self) -> list[tuple[tuple, sp.Expr]]:
        """(η, ζ) and weight fraction of the elliptic section rule (see the module docstring)."""
        half = sp.Rational(1, 2)
        if self.section_points == 1:
            return [((half, half), sp.Integer(1))]
        d = 1 / (2 * sp.sqrt(2))  # η − ½ = y/b at y = ±b/(2√2)
        return [((half + d, half), sp.Rational(1, 4)), ((half, half + d), sp.Rational(1, 4)),
                ((half - d, half), sp.Rational(1, 4)), ((half, half - d), sp.Rational(1, 4))]

    def quadrature(self, order: int) -> list[QuadraturePoint]:
        axis = gauss_legendre_01(order)
        if self.section == "ellipse":
            area = self.section_area()
            return [QuadraturePoint((p,) + ref, self.to_material((p,) + ref), w * ws * self.L * area)
                    for p, w in axis for ref, ws in self._ellipse_rule()]
        sec = gauss_legendre_01(self.section_points)
        out = []
        grids = [[(p, w)] for p, w in axis]
        for _ in range(self.dim - 1):
            grids = [g + [(p, w)] for g in grids for p, w in sec]
        vol = self.L * self.thickness
        for ext in self.extents:
            vol *= ext
        for g in grids:
            ref = tuple(p for p, _ in g)
            wt = sp.Integer(1)
            for _, w in g:
                wt *= w
            out.append(QuadraturePoint(ref, self.to_material(ref), wt * vol))
        return out

    def describe_quadrature(self, order: int) -> str:
        if self.section == "ellipse":
            rule = ("1 point (the centre) in the elliptic section (exact to degree 1 across)" if self.section_points == 1
                    else "the 4-point rule at 1/√2 of the semi-axes in the elliptic section (exact to degree 3 across)")
            return f"{order}-point Gauss–Legendre along the axis × {rule} (exact to degree {2 * order - 1} in x)"
        sec = "×".join([str(self.section_points)] * (self.dim - 1))
        return (f"{order}-point Gauss–Legendre along the axis × {sec} in the cross-section "
                f"(exact to degree {2 * order - 1} in x, {2 * self.section_points - 1} across)")

    def canonical(self) -> str:
        if self.section == "ellipse":
            return (f"BeamBody(dim=3, x in [0, {self.L}], elliptic section (2y/{self.b})**2 + (2z/{self.h})**2 <= 1, "
                    f"section points {self.section_points})")
        if self.dim == 3:
            return (f"BeamBody(dim=3, x in [0, {self.L}], y in [-{self.b}/2, {self.b}/2], "
                    f"z in [-{self.h}/2, {self.h}/2], section points {self.section_points})")
        return (f"BeamBody(dim=2, x in [0, {self.L}], y in [-{self.h}/2, {self.h}/2], thickness {self.b}, "
                f"section points {self.section_points})")


def term_domain(dom, term):
    """The domain whose quadrature integrates ``term``: ``dom`` itself, or for a term with its own
    ``section_points`` (the Poisson part of an enhanced-continuum energy) the body with that section rule."""
    n = getattr(term, "section_points", None)
    if n is None:
        return dom
    if not hasattr(dom, "with_section_points"):
        raise ValueError(f"energy term {term.name} asks for {n} cross-section points, but domain {dom.canonical()} "
                         "has no cross-section (section_points is for body domains, generator/body.py)")
    return dom.with_section_points(n)


class PlateBody(Domain):
    """Flat plate-shaped reference body of thickness h: 0 ≤ x ≤ a, 0 ≤ y ≤ b, −h/2 ≤ z ≤ h/2, reference
    coordinates ξ = x/a, η = y/b, ζ = z/h + ½ ∈ [0, 1]; geometry parameters a, b, h. Nodes sit on the
    mid-surface (z = 0). Quadrature: ``order`` Gauss points per in-plane direction × ``section_points``
    through the thickness (default 2)."""

    body = True
    measure_word = "volume"
    admissible_description = "a polynomial in the material coordinates x, y, z"
    dim = 3

    def __init__(self, section_points: int = 2, a: sp.Symbol | None = None, b: sp.Symbol | None = None,
                 h: sp.Symbol | None = None):
        if isinstance(section_points, bool) or not isinstance(section_points, int) or not 1 <= section_points <= 20:
            raise ValueError(f"PlateBody: section_points must be an integer in 1..20, got {section_points!r}")
        self.section_points = section_points
        self.a = a if a is not None else sp.Symbol("a", positive=True)
        self.b = b if b is not None else sp.Symbol("b", positive=True)
        self.h = h if h is not None else sp.Symbol("h", positive=True)
        self.coordinates = (x, y, z)
        self.geometry = (self.a, self.b, self.h)

    def with_section_points(self, n: int) -> "PlateBody":
        return self if n == self.section_points else PlateBody(n, self.a, self.b, self.h)

    def integrate(self, expr: sp.Expr) -> sp.Expr:
        """Exact ∫ expr dV: ∫_0^a x^i = a^(i+1)/(i+1), ∫_0^b y^j = b^(j+1)/(j+1), ∫_{−h/2}^{h/2} z^k = 2 (h/2)^(k+1)/(k+1)
        for even k, 0 for odd k."""
        expr = sp.expand(sp.sympify(expr))
        if expr == 0:
            return sp.Integer(0)
        total = sp.Integer(0)
        for (i, j, k), coeff in sp.Poly(expr, x, y, z).terms():
            if k % 2:
                continue
            total += coeff * self.a ** (i + 1) / (i + 1) * self.b ** (j + 1) / (j + 1) * 2 * (self.h / 2) ** (k + 1) / (k + 1)
        return sp.expand(total)

    def to_material(self, reference: tuple) -> dict:
        return {x: self.a * reference[0], y: self.b * reference[1], z: self.h * (reference[2] - sp.Rational(1, 2))}

    def reference_of(self, point: dict) -> tuple:
        return tuple(sp.simplify(v) for v in (sp.sympify(point[x]) / self.a, sp.sympify(point[y]) / self.b,
                                               sp.sympify(point[z]) / self.h + sp.Rational(1, 2)))

    def quadrature(self, order: int) -> list[QuadraturePoint]:
        rule, thick = gauss_legendre_01(order), gauss_legendre_01(self.section_points)
        return [QuadraturePoint((px, py, pz), self.to_material((px, py, pz)), wx * wy * wz * self.a * self.b * self.h)
                for pz, wz in thick for py, wy in rule for px, wx in rule]

    def describe_quadrature(self, order: int) -> str:
        return (f"{order}×{order}-point Gauss–Legendre on the mid-surface × {self.section_points} through the "
                f"thickness (exact to degree {2 * order - 1} in x, y, {2 * self.section_points - 1} in z)")

    def canonical(self) -> str:
        return (f"PlateBody(x in [0, {self.a}], y in [0, {self.b}], z in [-{self.h}/2, {self.h}/2], "
                f"thickness points {self.section_points})")
