"""Strain-energy models written in the local kinematic quantities of the ANCF position field.

The energy density W is a function of a few local quantities u = (r', r'') (beams) or
(r_x, r_y, r_xx, r_yy, r_xy) (plates), each linear in q: u_d = (s_d ⊗ I) q. Only ∂W/∂u and
∂²W/∂u² are symbolic; the chain rule to q is done with numeric shape-function tables (derive.py).

Each energy term measures strains relative to the stress-free reference, W_t = ½ (e − e0)ᵀ D (e − e0),
so curved references are stress-free. Two kinds of term:

- ``quadratic``: e(u) is smooth (Green strain, signed planar curvature);
- ``magnitude``: only e² is smooth (spatial curvature κ = |r'×r''|/|r'|³ has a kink at κ = 0), so
  the term is written with e2 = κ² and the guarded ratio e0/e, which vanishes for a straight reference.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

COMPONENTS = "xyz"


def local_name(order: tuple[int, ...]) -> str:
    """C-friendly name of the derivative D^order r: (1,) → 'rx', (2,) → 'rxx', (1, 1) → 'rxy'."""
    return "r" + "".join(c * k for c, k in zip("xy", order)) if any(order) else "r"


def local_symbols(order: tuple[int, ...], m: int) -> sp.Matrix:
    """The m components of D^order r as sympy symbols (rx0, rx1, ...)."""
    name = local_name(order)
    return sp.Matrix([sp.Symbol(f"{name}{k}", real=True) for k in range(m)])


@dataclass
class EnergyTerm:
    """One term ½ (e − e0)ᵀ D (e − e0) of the energy density, integrated with its own quadrature."""

    name: str
    derivatives: list[tuple[int, ...]]  # which D^d r the term depends on, in this order
    measures: list[sp.Expr]  # e(u); for kind 'magnitude' a single entry e² (smooth)
    measure_names: list[str]
    stiffness: sp.Matrix  # D, symmetric, in the material parameters
    kind: str = "quadratic"  # or 'magnitude'
    order: int = 3  # default quadrature order (points per direction)
    latex: dict[str, str] = field(default_factory=dict)  # notation for the formulas file

    def local_vector(self, m: int) -> sp.Matrix:
        return sp.Matrix.vstack(*[local_symbols(d, m) for d in self.derivatives])

    def reference_symbols(self) -> list[sp.Symbol]:
        return [sp.Symbol(f"e0_{self.name}_{k}", real=True) for k in range(len(self.measures))]


@dataclass
class EnergyModel:
    """A strain energy U = Σ_t ∫ W_t dΩ for ANCF elements of dimension m."""

    name: str
    description: str
    m: int
    terms: list[EnergyTerm]
    material: list[sp.Symbol]  # stiffness parameters, in kernel argument order
    density: sp.Symbol  # mass per unit length / area
    linear_stiffness: dict[str, tuple[sp.Expr, list[list[tuple[int, tuple[int, ...]]]], sp.Matrix]]
    # FEM K = factor ∫ (Bs)ᵀ C (Bs): name → (factor, rows of Σ coef·D^order, C)
    notes: str = ""

    def canonical(self) -> str:
        parts = [f"energy {self.name} m={self.m}"]
        for t in self.terms:
            parts.append(f"term {t.name} {t.kind} {t.derivatives} {[sp.srepr(e) for e in t.measures]} "
                         f"{sp.srepr(t.stiffness)}")
        parts.append(f"material {[str(s) for s in self.material]} density {self.density}")
        return "\n".join(parts)


def _dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0, 0]


def beam_energy(m: int, EA: sp.Symbol | None = None, EI: sp.Symbol | None = None,
                rhoA: sp.Symbol | None = None, axial_order: int = 5, bending_order: int = 3) -> EnergyModel:
    """The paper's beam/cable energy (eq. 31–33): U = ½∫EA (ε − ε0)² dx + ½∫EI (κ − κ0)² dx.

    ε = ½(r'·r' − 1) (Green strain of the centre line); κ = |r' × r''| / |r'|³ — signed
    e3·(r'×r'')/|r'|³ in the plane (m = 2), written through κ² = |r'×r''|²/|r'|⁶ in
    space (m = 3). The default quadrature integrates ε² exactly for cubic elements (5 points) and the
    linearised bending term exactly (3 points ≥ the 2 that s''s''ᵀ needs).
    """
    if m not in (2, 3):
        raise ValueError(f"beam energy needs m = 2 or 3, got {m}")
    EA = EA or sp.Symbol("EA", positive=True)
    EI = EI or sp.Symbol("EI", positive=True)
    rhoA = rhoA or sp.Symbol("rhoA", positive=True)
    rp, rpp = local_symbols((1,), m), local_symbols((2,), m)
    eps = (_dot(rp, rp) - 1) / 2
    axial = EnergyTerm("axial", [(1,)], [eps], ["ε"], sp.Matrix([[EA]]), "quadratic", axial_order,
                       {"measure": r"\varepsilon = \tfrac12\left(\mathbf r'\cdot\mathbf r' - 1\right)",
                        "W": r"W_\varepsilon = \tfrac12 EA\,(\varepsilon-\varepsilon_0)^2"})
    if m == 2:
        kappa = (rp[0] * rpp[1] - rp[1] * rpp[0]) / _dot(rp, rp) ** sp.Rational(3, 2)
        bending = EnergyTerm("bending", [(1,), (2,)], [kappa], ["κ"], sp.Matrix([[EI]]), "quadratic", bending_order,
                             {"measure": r"\kappa = \frac{\mathbf e_3\cdot(\mathbf r'\times\mathbf r'')}{|\mathbf r'|^3}",
                              "W": r"W_\kappa = \tfrac12 EI\,(\kappa-\kappa_0)^2"})
    else:
        # |r'×r''|² as a sum of squares: never negative, unlike the Lagrange form after round-off.
        c = rp.cross(rpp)
        kappa2 = _dot(c, c) / _dot(rp, rp) ** 3
        bending = EnergyTerm("bending", [(1,), (2,)], [kappa2], ["κ²"], sp.Matrix([[EI]]), "magnitude", bending_order,
                             {"measure": r"\kappa^2 = \frac{|\mathbf r'\times\mathbf r''|^2}{|\mathbf r'|^6}",
                              "W": r"W_\kappa = \tfrac12 EI\,(\kappa-\kappa_0)^2,\quad \kappa=\sqrt{\kappa^2}"})
    return EnergyModel(
        name=f"beam{m}d_green_curvature",
        description=("planar beam: Green axial strain ε = ½(r'·r' − 1), signed curvature κ = e3·(r'×r'')/|r'|³"
                     if m == 2 else
                     "spatial cable: Green axial strain ε = ½(r'·r' − 1), curvature κ = |r'×r''|/|r'|³ (no torsion)"),
        m=m, terms=[axial, bending], material=[EA, EI], density=rhoA,
        linear_stiffness={"K_FEM": (EI, [[(1, (2,))]], sp.Matrix([[1]])), "K_axial": (EA, [[(1, (1,))]], sp.Matrix([[1]]))},
        notes="Strains relative to the stress-free reference (ε − ε0, κ − κ0): curved references are stress-free.",
    )
