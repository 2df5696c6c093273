"""Stage 2 — the formal ANCF transform of a prototype.

Shape functions stay; S = s ⊗ I_m, and each nodal scalar u_k becomes a nodal vector q_k of the
same kind (w → r, ∂w/∂x → r_x, …), node-major as in the paper: q = [r1, r1_x, r2, r2_x] for the
Hermite beam. Every local quantity is linear in q: D^d r = (D^d s ⊗ I_m) q.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import sympy as sp

from .energy import COMPONENTS, EnergyModel
from .prototype import IDENTIFIER, Prototype, PrototypeError


@dataclass
class ElementSpec:
    """What to generate: a prototype, the dimension m of the position field, an energy and options."""

    name: str
    prototype: Prototype
    energy: EnergyModel
    quadrature: dict[str, int] = field(default_factory=dict)  # term name → order (overrides the term default)
    description: str = ""

    @property
    def m(self) -> int:
        return self.energy.m

    def order(self, term_name: str) -> int:
        for t in self.energy.terms:
            if t.name == term_name:
                return int(self.quadrature.get(term_name, t.order))
        raise KeyError(term_name)

    def validate(self) -> "ElementSpec":
        if not IDENTIFIER.match(self.name):
            raise PrototypeError(f"element name {self.name!r} is not a C identifier ([A-Za-z_][A-Za-z0-9_]*)")
        unknown = set(self.quadrature) - {t.name for t in self.energy.terms}
        if unknown:
            raise PrototypeError(f"element {self.name}: quadrature given for unknown energy terms {sorted(unknown)}; "
                                 f"terms are {[t.name for t in self.energy.terms]}")
        for t in self.energy.terms:
            o = self.order(t.name)
            if not 1 <= o <= 20:
                raise PrototypeError(f"element {self.name}: quadrature order {o} for term {t.name} is out of range 1..20")
            for d in t.derivatives:
                if len(d) != self.prototype.domain.dim:
                    raise PrototypeError(f"element {self.name}: energy term {t.name} needs derivative {d}, "
                                         f"which does not fit the {self.prototype.domain.dim}D domain of {self.prototype.name}")
        if self.m not in (2, 3):
            raise PrototypeError(f"element {self.name}: m = {self.m}, must be 2 or 3")
        self.prototype.validate()
        return self

    def canonical(self) -> str:
        q = ", ".join(f"{t.name}={self.order(t.name)}" for t in self.energy.terms)
        return "\n".join([f"element {self.name}", self.prototype.canonical(), self.energy.canonical(), f"quadrature {q}"])

    def hash(self) -> str:
        return hashlib.sha256(self.canonical().encode()).hexdigest()


@dataclass
class Coordinate:
    index: int
    node: int
    dof: int  # index of the FEM DOF it comes from
    vector: str  # r, r_x, r_y, r_xy, r_n
    component: int

    @property
    def label(self) -> str:
        return f"{self.vector}{self.node + 1}.{COMPONENTS[self.component]}"


@dataclass
class AncfElement:
    """The transformed element: coordinates q = u ⊗ ℜ and S = s ⊗ I_m."""

    spec: ElementSpec
    coordinates: list[Coordinate]

    @property
    def m(self) -> int:
        return self.spec.m

    @property
    def ndof(self) -> int:
        return len(self.coordinates)

    def S(self) -> sp.Matrix:
        """S = s ⊗ I_m (m × N·m): r = S q."""
        s = sp.Matrix([self.spec.prototype.shape_functions])
        return sp.kronecker_product(s, sp.eye(self.m))

    def q_symbols(self) -> sp.Matrix:
        return sp.Matrix([sp.Symbol(f"q{c.index}", real=True) for c in self.coordinates])


def transform(spec: ElementSpec) -> AncfElement:
    """The ANCF transform: each FEM DOF j gives m coordinates j·m + k (node-major, DOF order kept)."""
    spec.validate()
    m = spec.m
    coords = []
    for j, dof in enumerate(spec.prototype.dofs):
        for k in range(m):
            coords.append(Coordinate(j * m + k, dof.node, j, dof.ancf_name, k))
    return AncfElement(spec, coords)
