"""Stage 1 — the conventional FEM prototype as pure data.

A prototype describes a small transverse field ``w = s·u`` on a reference domain: the domain and
its geometry parameters, the nodes, the DOF functional of each coordinate of ``u`` and the shape
functions ``s`` as sympy expressions in the material coordinates (x for beams; x, y for plates).

``Prototype.validate()`` checks the Kronecker property ``φ_j(s_i) = δ_ij`` symbolically; every
later stage relies on it.
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from typing import Sequence

import sympy as sp

from .domain import Domain

IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

# DOF kind → (derivative multi-index or None for r_n, ANCF vector name, description).
# Every FEM DOF must have a vector counterpart on the position field r (the transform's rule).
DOF_KINDS: dict[str, tuple[tuple[int, ...] | None, str, str]] = {
    "w": ((0, 0), "r", "value"),
    "w_x": ((1, 0), "r_x", "slope ∂/∂x"),
    "w_y": ((0, 1), "r_y", "slope ∂/∂y"),
    "w_xx": ((2, 0), "r_xx", "second derivative ∂²/∂x²"),
    "w_yy": ((0, 2), "r_yy", "second derivative ∂²/∂y²"),
    "w_xy": ((1, 1), "r_xy", "mixed derivative ∂²/∂x∂y"),
    "w_n": (None, "r_n", "normal slope ∂/∂n"),
}


class PrototypeError(ValueError):
    """A prototype definition is malformed; the message names the offending part."""


@dataclass(frozen=True)
class Dof:
    """One FEM coordinate: a linear functional of w at a node.

    ``kind`` is a key of ``DOF_KINDS``; ``normal`` (for ``w_n``) is the reference unit normal as
    a pair of sympy expressions in the geometry parameters.
    """

    node: int
    kind: str
    normal: tuple[sp.Expr, sp.Expr] | None = None

    @property
    def ancf_name(self) -> str:
        return DOF_KINDS[self.kind][1]

    def apply(self, expr: sp.Expr, domain: Domain, point: dict) -> sp.Expr:
        """φ(expr): the functional applied to a scalar field, evaluated at the node."""
        order, _, _ = DOF_KINDS[self.kind]
        if order is None:
            nx, ny = self.normal
            val = nx * domain.derivative(expr, (1, 0)) + ny * domain.derivative(expr, (0, 1))
        else:
            val = domain.derivative(expr, order)
        return domain.evaluate(val, point)


@dataclass
class Prototype:
    """A conventional element with transverse displacements and slopes as coordinates."""

    name: str
    domain: Domain
    nodes: list[dict]  # node → {coordinate symbol: expression in geometry parameters}
    dofs: list[Dof]
    shape_functions: list[sp.Expr]
    description: str = ""
    reference: str = ""
    parameters: dict[str, float] = field(default_factory=dict)  # generator parameters (e.g. Φ)

    @property
    def n(self) -> int:
        return len(self.shape_functions)

    def dofs_of_node(self, node: int) -> list[Dof]:
        return [d for d in self.dofs if d.node == node]

    def validate(self) -> "Prototype":
        """Check names, counts, symbols and the Kronecker property φ_j(s_i) = δ_ij."""
        if not IDENTIFIER.match(self.name):
            raise PrototypeError(f"prototype name {self.name!r} is not an identifier ([A-Za-z_][A-Za-z0-9_]*)")
        if len(self.dofs) != len(self.shape_functions):
            raise PrototypeError(
                f"prototype {self.name}: {len(self.shape_functions)} shape functions but {len(self.dofs)} DOFs; "
                "each DOF needs exactly one shape function")
        for j, d in enumerate(self.dofs):
            if d.kind not in DOF_KINDS:
                raise PrototypeError(
                    f"prototype {self.name}: DOF {j} has kind {d.kind!r}, which has no vector counterpart on r; "
                    f"use one of {sorted(DOF_KINDS)} (convert rotations to slopes first)")
            if not 0 <= d.node < len(self.nodes):
                raise PrototypeError(f"prototype {self.name}: DOF {j} refers to node {d.node}, but there are {len(self.nodes)} nodes")
            if d.kind == "w_n" and d.normal is None:
                raise PrototypeError(f"prototype {self.name}: DOF {j} is a normal slope but gives no normal")
            order = DOF_KINDS[d.kind][0]
            if order is not None and self.domain.dim == 1 and order[1] != 0:
                raise PrototypeError(f"prototype {self.name}: DOF {j} ({d.kind}) needs a y direction, but the domain is 1D")
        for i, n in enumerate(range(len(self.nodes))):
            if not self.dofs_of_node(i):
                raise PrototypeError(f"prototype {self.name}: node {i} carries no DOF")
        allowed = set(self.domain.coordinates) | set(self.domain.geometry) | set(self.domain.extra_symbols)
        allowed |= {sp.Symbol(k) for k in self.parameters}
        for i, s in enumerate(self.shape_functions):
            s = sp.sympify(s)
            unknown = s.free_symbols - allowed
            if unknown:
                raise PrototypeError(
                    f"prototype {self.name}: shape function s{i + 1} uses undefined symbols "
                    f"{sorted(map(str, unknown))}; allowed are coordinates {list(map(str, self.domain.coordinates))}, "
                    f"geometry {list(map(str, self.domain.geometry))} and parameters {sorted(self.parameters)}")
            if not self.domain.is_admissible(s):
                raise PrototypeError(
                    f"prototype {self.name}: shape function s{i + 1} = {s} is not {self.domain.admissible_description}")
        for j, d in enumerate(self.dofs):
            point = self.nodes[d.node]
            for i, s in enumerate(self.shape_functions):
                val = sp.simplify(d.apply(sp.sympify(s), self.domain, point) - (1 if i == j else 0))
                if val != 0:
                    raise PrototypeError(
                        f"prototype {self.name}: shape functions do not interpolate their DOFs: "
                        f"DOF {j + 1} ({d.kind} at node {d.node + 1}) applied to s{i + 1} gives "
                        f"{sp.simplify(val + (1 if i == j else 0))}, expected {1 if i == j else 0}")
        return self

    def canonical(self) -> str:
        """A canonical text of the prototype, hashed into the spec hash."""
        parts = [f"prototype {self.name}", self.domain.canonical()]
        parts += [f"node {i}: " + ", ".join(f"{k}={sp.srepr(v)}" for k, v in sorted(p.items(), key=lambda kv: str(kv[0])))
                  for i, p in enumerate(self.nodes)]
        parts += [f"dof {d.node} {d.kind} {sp.srepr(d.normal) if d.normal else ''}" for d in self.dofs]
        parts += [f"s{i}: {sp.srepr(sp.expand(sp.sympify(s)))}" for i, s in enumerate(self.shape_functions)]
        parts += [f"param {k}={v!r}" for k, v in sorted(self.parameters.items())]
        return "\n".join(parts)

    def hash(self) -> str:
        return hashlib.sha256(self.canonical().encode()).hexdigest()


def polynomial_degree(expr: sp.Expr, coords: Sequence[sp.Symbol]) -> int:
    """Total degree of a polynomial in ``coords`` (raises if not polynomial)."""
    return sp.Poly(sp.expand(expr), *coords).total_degree()
