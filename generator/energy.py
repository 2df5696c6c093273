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
    """C-friendly name of the derivative D^order r: (1,) → 'rx', (2,) → 'rxx', (1, 1) → 'rxy', (0, 0, 1) → 'rz'."""
    return "r" + "".join(c * k for c, k in zip("xyz", order)) if any(order) else "r"


def local_symbols(order: tuple[int, ...], m: int) -> sp.Matrix:
    """The m components of D^order r as sympy symbols (rx0, rx1, ...)."""
    name = local_name(order)
    return sp.Matrix([sp.Symbol(f"{name}{k}", real=True) for k in range(m)])

# Local quantities of further ANCF vector fields (the director d of a shear beam) are keyed by the
# field's name and the derivative order, ("d", 0) = d and ("d", 1) = d' on a 1D domain; a plain order
# tuple (1,) is a derivative of the position r, as before.
# A derivative of r sampled at a fixed *tying point* of the element instead of at the quadrature point
# (assumed natural strains, continuum.py): the key ("@A", 1, 0, 0) is r_x at the term's tying point "A"
# (EnergyTerm.tying), named rx_A in C.
TIED = "@"


def tied(label: str, order: tuple[int, ...]) -> tuple:
    """The key of D^order r at the tying point ``label`` of a term (EnergyTerm.tying)."""
    return (TIED + label,) + tuple(order)


def tying_label(key: tuple) -> str | None:
    """The tying-point label of a local-quantity key, None for a quantity taken at the quadrature point."""
    return key[0][len(TIED):] if key and isinstance(key[0], str) and key[0].startswith(TIED) else None


def split_quantity(key: tuple) -> tuple[str, tuple[int, ...]]:
    """A local-quantity key → (ANCF vector field, derivative order): (1,) → ('r', (1,)), ('d', 1) → ('d', (1,));
    a tied key ('@A', 1, 0, 0) → ('r', (1, 0, 0))."""
    if key and isinstance(key[0], str):
        return ("r" if tying_label(key) is not None else key[0]), tuple(key[1:])
    return "r", tuple(key)


def quantity_name(key: tuple) -> str:
    """C-friendly name of a local quantity: as ``local_name`` for r; 'd', 'dx' for the director and d';
    'rx_A' for r_x at the tying point A."""
    vector, order = split_quantity(key)
    label = tying_label(key)
    if label is not None:
        return f"{local_name(order)}_{label}"
    if vector == "r":
        return local_name(order)
    return vector + "".join(c * k for c, k in zip("xyz", order))


def quantity_symbols(key: tuple, m: int) -> sp.Matrix:
    """The m components of a local quantity as sympy symbols (rx0, …; d0, d1, dx0, dx1; rx_A0, …)."""
    vector, order = split_quantity(key)
    if vector == "r" and tying_label(key) is None:
        return local_symbols(order, m)
    name = quantity_name(key)
    return sp.Matrix([sp.Symbol(f"{name}{k}", real=True) for k in range(m)])


def term_locals(term: "EnergyTerm", m: int) -> sp.Matrix:
    """The local quantities u of a term, in its order (``EnergyTerm.local_vector`` for any field)."""
    return sp.Matrix.vstack(*[quantity_symbols(d, m) for d in term.derivatives])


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
    # Body domains (generator/body.py): points per cross-section direction for this term, overriding
    # the domain's rule (the Poisson part of an enhanced-continuum energy uses 1); None: the domain's.
    section_points: int | None = None
    # kind "density": the energy density W(u) itself (a hyperelastic law); ``measures`` are then only reported
    # (the measures kernel) and ``stiffness`` is W's linearisation in those measures at the reference.
    density: sp.Expr | None = None
    # Tying points of the tied local quantities (keys made by ``tied``): label → reference coordinates in
    # [0, 1] (the domain's ``to_material`` maps them); None: every quantity is taken at the quadrature point.
    tying: dict[str, tuple] | None = None
    # Kelvin–Voigt damping (EnergyModel.damping): the measures whose rates enter the dissipation potential
    # ½ α ėᵀ D ė when they are not ``measures`` — a magnitude term's smooth vector whose norm is its measure
    # (the spatial curvature vector r'×r''/|r'|^k, as Exudyn's ANCFCable), with D = k I; None: ``measures``.
    rate_measures: list[sp.Expr] | None = None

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
    # Kelvin–Voigt material damping: the generator also emits the damping force of the dissipation potential
    # Ψ = Σ_t α_t ∫ ½ ėᵀ D_t ė and its Jacobians (derive.py ``damping_blocks``); False: no damping kernels.
    damping: bool = False

    def canonical(self) -> str:
        parts = [f"energy {self.name} m={self.m}"]
        for t in self.terms:
            parts.append(f"term {t.name} {t.kind} {t.derivatives} {[sp.srepr(e) for e in t.measures]} "
                         f"{sp.srepr(t.stiffness)}")
            if t.tying:  # only terms with tied quantities: the other elements' spec text is unchanged
                parts.append(f"tying {t.name} " + ", ".join(f"{k}={tuple(str(c) for c in v)}"
                                                           for k, v in sorted(t.tying.items())))
        parts.append(f"material {[str(s) for s in self.material]} density {self.density}")
        if self.damping:  # only elements with damping kernels: the others' spec text is unchanged
            parts.append("damping kelvin-voigt " + "; ".join(f"{t.name}: {[sp.srepr(e) for e in t.rate_measures]}"
                                                             for t in self.terms if t.rate_measures))
        return "\n".join(parts)


def _dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0, 0]


def beam_energy(m: int, EA: sp.Symbol | None = None, EI: sp.Symbol | None = None,
                rhoA: sp.Symbol | None = None, axial_order: int = 5, bending_order: int = 3,
                strain: str = "green", curvature: str = "paper") -> EnergyModel:
    """The paper's beam/cable energy (eq. 31–33): U = ½∫EA (ε − ε0)² dx + ½∫EI (κ − κ0)² dx.

    ε = ½(r'·r' − 1) (Green strain of the centre line); κ = |r' × r''| / |r'|³ — signed
    e3·(r'×r'')/|r'|³ in the plane (m = 2), written through κ² = |r'×r''|²/|r'|⁶ in
    space (m = 3). The default quadrature integrates ε² exactly for cubic elements (5 points) and the
    linearised bending term exactly (3 points ≥ the 2 that s''s''ᵀ needs).

    Options (the defaults are the paper's formulation above):

    - ``strain="stretch"``: ε = |r'| − 1 (the engineering strain of the stretch, as Exudyn's
      ANCFCable2D / ANCFCable);
    - ``curvature="material"``: the material measure κ = e3·(r'×r'')/|r'|² (m = 2; Gerstmayr &
      Irschik 2008, Exudyn's ANCFCable2D), or κ = |r'×r''|/|r'|² written through
      κ² = |r'×r''|²/|r'|⁴ (m = 3, a magnitude-type term like the paper's; for a straight reference it
      equals Exudyn's ANCFCable vector form ½EI|r'×r''|²/|r'|⁴, for a curved one it differs).

    Both options leave the linearisation at a straight reference unchanged (K_FEM, K_axial), so
    small deflections and frequencies are the same; they differ at finite strain (O(ε) in the
    axial force, O(ε κ) in the bending moment).
    """
    if m not in (2, 3):
        raise ValueError(f"beam energy needs m = 2 or 3, got {m}")
    if strain not in ("green", "stretch"):
        raise ValueError(f"beam energy: strain must be 'green' or 'stretch', got {strain!r}")
    if curvature not in ("paper", "material"):
        raise ValueError(f"beam energy: curvature must be 'paper' or 'material', got {curvature!r}")
    EA = EA or sp.Symbol("EA", positive=True)
    EI = EI or sp.Symbol("EI", positive=True)
    rhoA = rhoA or sp.Symbol("rhoA", positive=True)
    rp, rpp = local_symbols((1,), m), local_symbols((2,), m)
    eps = (_dot(rp, rp) - 1) / 2
    axial = EnergyTerm("axial", [(1,)], [eps], ["ε"], sp.Matrix([[EA]]), "quadratic", axial_order,
                       {"measure": r"\varepsilon = \tfrac12\left(\mathbf r'\cdot\mathbf r' - 1\right)",
                        "W": r"W_\varepsilon = \tfrac12 EA\,(\varepsilon-\varepsilon_0)^2"})
    if strain == "stretch":
        axial = EnergyTerm("axial", [(1,)], [sp.sqrt(_dot(rp, rp)) - 1], ["ε"], sp.Matrix([[EA]]), "quadratic",
                           axial_order,
                           {"measure": r"\varepsilon = |\mathbf r'| - 1",
                            "W": r"W_\varepsilon = \tfrac12 EA\,(\varepsilon-\varepsilon_0)^2"})
    if curvature == "material":
        return _beam_energy_material(m, EA, EI, rhoA, rp, rpp, axial, strain, bending_order)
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
                              "W": r"W_\kappa = \tfrac12 EI\,(\kappa-\kappa_0)^2,\quad \kappa=\sqrt{\kappa^2}"},
                             rate_measures=list(c / _dot(rp, rp) ** sp.Rational(3, 2)))
    if strain == "stretch":
        return EnergyModel(
            name=f"beam{m}d_stretch_curvature",
            description=("planar beam: axial strain ε = |r'| − 1, signed curvature κ = e3·(r'×r'')/|r'|³" if m == 2 else
                         "spatial cable: axial strain ε = |r'| − 1, curvature κ = |r'×r''|/|r'|³ (no torsion)"),
            m=m, terms=[axial, bending], material=[EA, EI], density=rhoA, linear_stiffness=_beam_linear(EA, EI), damping=True,
            notes="Strains relative to the stress-free reference (ε − ε0, κ − κ0): curved references are stress-free.")
    return EnergyModel(
        name=f"beam{m}d_green_curvature",
        description=("planar beam: Green axial strain ε = ½(r'·r' − 1), signed curvature κ = e3·(r'×r'')/|r'|³"
                     if m == 2 else
                     "spatial cable: Green axial strain ε = ½(r'·r' − 1), curvature κ = |r'×r''|/|r'|³ (no torsion)"),
        m=m, terms=[axial, bending], material=[EA, EI], density=rhoA,
        linear_stiffness={"K_FEM": (EI, [[(1, (2,))]], sp.Matrix([[1]])), "K_axial": (EA, [[(1, (1,))]], sp.Matrix([[1]]))},
        damping=True,
        notes="Strains relative to the stress-free reference (ε − ε0, κ − κ0): curved references are stress-free.",
    )


def _beam_linear(EA: sp.Expr, EI: sp.Expr) -> dict:
    """The conventional beam matrices (the same for every beam formulation: they agree to first order)."""
    return {"K_FEM": (EI, [[(1, (2,))]], sp.Matrix([[1]])), "K_axial": (EA, [[(1, (1,))]], sp.Matrix([[1]]))}


def _beam_energy_material(m: int, EA, EI, rhoA, rp: sp.Matrix, rpp: sp.Matrix, axial: EnergyTerm, strain: str,
                          bending_order: int) -> EnergyModel:
    """beam_energy(..., curvature="material"): κ = e3·(r'×r'')/|r'|² (m = 2), |r'×r''|/|r'|² (m = 3)."""
    if m == 2:
        kappa = (rp[0] * rpp[1] - rp[1] * rpp[0]) / _dot(rp, rp)
        bending = EnergyTerm("bending", [(1,), (2,)], [kappa], ["κ"], sp.Matrix([[EI]]), "quadratic", bending_order,
                             {"measure": r"\kappa = \frac{\mathbf e_3\cdot(\mathbf r'\times\mathbf r'')}{|\mathbf r'|^2}",
                              "W": r"W_\kappa = \tfrac12 EI\,(\kappa-\kappa_0)^2"})
    else:
        c = rp.cross(rpp)  # |r'×r''|² as a sum of squares, as in the paper's spatial term
        kappa2 = _dot(c, c) / _dot(rp, rp) ** 2
        bending = EnergyTerm("bending", [(1,), (2,)], [kappa2], ["κ²"], sp.Matrix([[EI]]), "magnitude", bending_order,
                             {"measure": r"\kappa^2 = \frac{|\mathbf r'\times\mathbf r''|^2}{|\mathbf r'|^4}",
                              "W": r"W_\kappa = \tfrac12 EI\,(\kappa-\kappa_0)^2,\quad \kappa=\sqrt{\kappa^2}"},
                             rate_measures=list(c / _dot(rp, rp)))
    eps_text = "axial strain ε = |r'| − 1" if strain == "stretch" else "Green axial strain ε = ½(r'·r' − 1)"
    return EnergyModel(
        name=f"beam{m}d_{strain}_material",
        description=(f"planar beam: {eps_text}, material curvature κ = e3·(r'×r'')/|r'|² (Gerstmayr–Irschik)" if m == 2 else
                     f"spatial cable: {eps_text}, material curvature κ = |r'×r''|/|r'|² (no torsion)"),
        m=m, terms=[axial, bending], material=[EA, EI], density=rhoA, linear_stiffness=_beam_linear(EA, EI), damping=True,
        notes="Strains relative to the stress-free reference (ε − ε0, κ − κ0): curved references are stress-free.",
    )


def plate_energy(E: sp.Symbol | None = None, nu: sp.Symbol | None = None, h: sp.Symbol | None = None,
                 rhoh: sp.Symbol | None = None, bending: str = "exact", membrane_order: int = 4,
                 bending_order: int = 4) -> EnergyModel:
    """Kirchhoff ANCF thin plate (m = 3): U = ½∫(ε − ε0)ᵀ D_ε (ε − ε0) dA + ½∫(κ − κ0)ᵀ D_κ (κ − κ0) dA.

    Measures (x, y material coordinates of the stress-free reference):

    - membrane: Green strains ε = [½(r_x·r_x − 1), ½(r_y·r_y − 1), r_x·r_y] (the last is the
      engineering shear γ_xy = 2ε_xy), D_ε = Eh/(1 − ν²) C;
    - bending, ``bending="exact"``: κ = [n·r_xx, n·r_yy, 2 n·r_xy] with the unit normal
      n = (r_x × r_y)/|r_x × r_y|, D_κ = Eh³/(12(1 − ν²)) C;
    - bending, ``bending="linear"`` (the paper's K_ANC,lin, Dmitrochenko & Pogorelov 2003): the
      curvature vectors are replaced by their components, κ_k ≈ [r_xx,k, r_yy,k, 2 r_xy,k] for
      k = x, y, z, i.e. nine measures e = [r_xx,x, r_yy,x, 2r_xy,x, r_xx,y, …] with
      D = I_3 ⊗ D_κ, so W_b = ½ Σ_k (κ_k − κ_k0)ᵀ D_κ (κ_k − κ_k0) is quadratic in q and its
      Jacobian is the constant K_FEM,bend ⊗ I_3 (when the bending quadrature integrates K_FEM
      exactly). Not invariant under finite rotations of a curved element. At the flat state its
      out-of-plane block equals the exact model's, but the in-plane components carry the extra
      stiffness K_FEM,bend each (the linearised model penalises in-plane "bending" r_ij,x, r_ij,y).

    C = [[1, ν, 0], [ν, 1, 0], [0, 0, (1 − ν)/2]]. Both terms are measured relative to the
    stress-free reference (e − e0), so curved references are stress-free.

    Parameters: the material enters through ``E, nu, h`` (Young's modulus, Poisson's ratio,
    thickness) — the kernel parameter order is therefore (geometry, E, nu, h, rhoh) — and the
    density parameter is ``rhoh`` = ρh, the mass per unit area (M_FEM = ρh ∫ s sᵀ dA, gravity
    Q = ρh ∫ s dA ⊗ g). Pass other symbols to rename them.

    Quadrature defaults (points per direction, tensor Gauss–Legendre, exact to degree 2n − 1):

    - ``bending_order = 4``: at the flat reference the bending integrand is the conventional one,
      w_,ij D_κ w_,kl. For the bicubic BFS element w_xx = H''(ξ)H(η) is of degree 1 in ξ but 3
      in η, so w_xx² has degree 6 in η (w_xx w_yy and w_xy² are of degree 4 in each direction):
      4 points are needed to integrate K_FEM,bend exactly (3 points are exact only to degree 5).
      For the 12-term ACM space w_,ij has degree ≤ 2 per direction (integrand ≤ 4), so 3 points
      are exact there — its library definition passes ``bending_order=3``. The exact (nonlinear)
      integrand is rational (through |r_x × r_y|) and no rule integrates it exactly.
    - ``membrane_order = 4``: the linearised membrane stiffness (u_x, v_y, u_y + v_x)ᵀ C (…) of a
      bicubic (BFS) or 12-term (ACM) field has degree ≤ 6 per direction, so 4 points integrate
      K_membrane exactly and the linearisation identity holds to round-off. The full Green-strain
      integrand ε² is of degree up to 8 × 12 (BFS) and would need 7 × 7 points — the usual
      (slightly) reduced integration of the nonlinear membrane term, which also softens membrane
      locking; raise it per element with ``ElementSpec(quadrature={"membrane": n})``.

    ``linear_stiffness`` gives the conventional plate matrices (exact integrals, derive.py):
    ``K_FEM`` = D_κ-weighted bending stiffness ∫ [w_xx, w_yy, 2w_xy] C […]ᵀ · Eh³/(12(1 − ν²)); and
    the membrane stiffness of the two in-plane fields u, v with the same shape functions, in the
    single-field (factor, rows, C) form: ``K_uu`` (rows u_x, u_y), ``K_vv`` (rows v_y, v_x) and the
    cross block ``K_uv`` (rows ∂x, ∂y with the non-symmetric C_uv = [[0, ν], [(1 − ν)/2, 0]]),
    K_vu = K_uvᵀ. K_membrane = [[K_uu, K_uv], [K_uvᵀ, K_vv]] (u-block first).
    """
    if bending not in ("exact", "linear"):
        raise ValueError(f"plate energy: bending must be 'exact' or 'linear', got {bending!r}")
    E = E or sp.Symbol("E", positive=True)
    nu = nu or sp.Symbol("nu", real=True)
    h = h or sp.Symbol("h", positive=True)
    rhoh = rhoh or sp.Symbol("rhoh", positive=True)
    m = 3
    C = sp.Matrix([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    Deps = E * h / (1 - nu**2)
    Dkap = E * h**3 / (12 * (1 - nu**2))
    dx, dy, dxx, dyy, dxy = (1, 0), (0, 1), (2, 0), (0, 2), (1, 1)
    rx, ry = local_symbols(dx, m), local_symbols(dy, m)
    rxx, ryy, rxy = local_symbols(dxx, m), local_symbols(dyy, m), local_symbols(dxy, m)

    eps = [(_dot(rx, rx) - 1) / 2, (_dot(ry, ry) - 1) / 2, _dot(rx, ry)]
    membrane = EnergyTerm(
        "membrane", [dx, dy], eps, ["ε_xx", "ε_yy", "γ_xy"], Deps * C, "quadratic", membrane_order,
        {"measure": r"\boldsymbol\varepsilon = \left[\tfrac12(\mathbf r_x\cdot\mathbf r_x - 1),\ "
                    r"\tfrac12(\mathbf r_y\cdot\mathbf r_y - 1),\ \mathbf r_x\cdot\mathbf r_y\right]",
         "W": r"W_\varepsilon = \tfrac12 (\boldsymbol\varepsilon-\boldsymbol\varepsilon_0)^T \frac{Eh}{1-\nu^2}"
              r"\mathbf C\,(\boldsymbol\varepsilon-\boldsymbol\varepsilon_0)"})

    if bending == "exact":
        # κ_ij = n·r_ij = (c·r_ij)/|c|, c = r_x × r_y, differentiated directly w.r.t. the 15 local
        # quantities. Measured (bending g + upper H): 1.6 s sympy diff + CSE, 1368 ops after CSE.
        # Named intermediates c, 1/|c| with generic forward-mode chain rule: 0.55 s but 1568 ops; with
        # the hand rule ∂(1/|c|)/∂c = −c/|c|³ written through 1/|c|: 830 ops (the pipeline has no hook for
        # supplied partials; the saving is ≈ 4 % of the force + Jacobian time, which the contraction dominates).
        c = rx.cross(ry)
        nc = sp.sqrt(_dot(c, c))
        kappa = [_dot(c, rxx) / nc, _dot(c, ryy) / nc, 2 * _dot(c, rxy) / nc]
        bend = EnergyTerm(
            "bending", [dx, dy, dxx, dyy, dxy], kappa, ["κ_xx", "κ_yy", "2κ_xy"], Dkap * C, "quadratic",
            bending_order,
            {"measure": r"\boldsymbol\kappa = \left[\mathbf n\cdot\mathbf r_{xx},\ \mathbf n\cdot\mathbf r_{yy},\ "
                        r"2\,\mathbf n\cdot\mathbf r_{xy}\right],\quad "
                        r"\mathbf n = \frac{\mathbf r_x\times\mathbf r_y}{|\mathbf r_x\times\mathbf r_y|}",
             "W": r"W_\kappa = \tfrac12 (\boldsymbol\kappa-\boldsymbol\kappa_0)^T \frac{Eh^3}{12(1-\nu^2)}"
                  r"\mathbf C\,(\boldsymbol\kappa-\boldsymbol\kappa_0)"})
        desc_b = "curvature κ = [n·r_xx, n·r_yy, 2n·r_xy], n = r_x×r_y/|r_x×r_y|"
    else:
        kap = []
        names = []
        for k in range(m):
            kap += [rxx[k], ryy[k], 2 * rxy[k]]
            names += [f"r_xx.{COMPONENTS[k]}", f"r_yy.{COMPONENTS[k]}", f"2r_xy.{COMPONENTS[k]}"]
        bend = EnergyTerm(
            "bending", [dxx, dyy, dxy], kap, names, sp.kronecker_product(sp.eye(m), Dkap * C), "quadratic",
            bending_order,
            {"measure": r"\boldsymbol\kappa_k = \left[r_{xx,k},\ r_{yy,k},\ 2r_{xy,k}\right],\ k = x, y, z",
             "W": r"W_\kappa = \tfrac12 \sum_k (\boldsymbol\kappa_k-\boldsymbol\kappa_{k0})^T \frac{Eh^3}{12(1-\nu^2)}"
                  r"\mathbf C\,(\boldsymbol\kappa_k-\boldsymbol\kappa_{k0})"})
        desc_b = "linearised bending κ_k = [r_xx,k, r_yy,k, 2r_xy,k] (constant K_FEM,bend ⊗ I)"

    ex, ey = [(1, dx)], [(1, dy)]
    linear = {
        "K_FEM": (Dkap, [[(1, dxx)], [(1, dyy)], [(2, dxy)]], C),
        "K_uu": (Deps, [ex, [], ey], C),
        "K_vv": (Deps, [[], ey, ex], C),
        "K_uv": (Deps, [ex, ey], sp.Matrix([[0, nu], [(1 - nu) / 2, 0]])),
    }
    return EnergyModel(
        name=f"plate_kirchhoff_{bending}",
        description=f"Kirchhoff thin plate: Green membrane strains ε = [½(r_x·r_x − 1), ½(r_y·r_y − 1), r_x·r_y], {desc_b}; "
                    "D_ε = Eh/(1−ν²)·C, D_κ = Eh³/(12(1−ν²))·C",
        m=m, terms=[membrane, bend], material=[E, nu, h], density=rhoh, linear_stiffness=linear,
        notes="Strains and curvatures relative to the stress-free reference (ε − ε0, κ − κ0). Parameters E, nu, h; "
              "rhoh = ρh is the mass per unit area. K_FEM is the conventional bending stiffness; K_uu, K_uv, K_vv "
              "are the blocks of the conventional membrane stiffness of the in-plane fields (u, v).",
    )



def shear_beam_energy(m: int = 2, EA: sp.Symbol | None = None, EI: sp.Symbol | None = None,
                      kGA: sp.Symbol | None = None, rhoA: sp.Symbol | None = None, axial_order: int = 3,
                      bending_order: int = 3) -> EnergyModel:
    """Planar shear-deformable beam with a cross-section director (Reissner's geometrically exact beam):
    U = ½∫EA (ε − ε0)² dx + ½∫κGA (γ − γ0)² dx + ½∫EI (κ − κ0)² dx.

    Two interpolated vector fields (``Prototype.fields``): the centre line r = (N ⊗ I) q and the
    director d = (M ⊗ I) q. d is the normal of the cross-section: d = (cos ψ, sin ψ) for a cross-section
    rotated by ψ, d = r'/|r'| when there is no shear. Only its direction d̂ = d/|d| enters the strains
    (|d| is not a strain; it is not free either, since the nodal d also weights the centre-line
    interpolation, like the slope r' of the Hermite beam):

    - axial ε = r'·d̂ − 1 (stretch of the centre line along the cross-section normal);
    - shear γ = e3·(d̂ × r') = r'·(e3 × d̂) (component of r' in the plane of the cross-section;
      = |r'| sin(angle between d̂ and r'));
    - bending κ = e3·(d × d')/|d|² (= ψ', the rate of rotation of the cross-section).

    All three are invariant under rigid motions (dot and cross products of r', d, d'). At the straight
    reference r' = d = e1 they linearise to δε = δr'_x, δγ = δr'_y − δd_y, δκ = δd'_y, so the
    transverse stiffness is the Timoshenko one, K_FEM = ∫ EI M'M'ᵀ + κGA (N' − M)(N' − M)ᵀ dx (exact
    Timoshenko for the Narayanaswami–Adelman functions), and the axial block is EA ∫ N'N'ᵀ dx.

    Terms and default quadrature (Gauss–Legendre points): ``axial_shear`` (ε, γ; D = diag(EA, κGA)) with
    ``axial_order = 3`` — its linearisation EA N'N'ᵀ has degree 4 and needs 3, κGA (N' − M)(N' − M)ᵀ is
    constant for the NA functions; ``bending`` (κ; EI) with ``bending_order = 3`` — EI M'M'ᵀ has
    degree 2 and needs 2. So the linearisation at the straight reference is integrated exactly; the
    nonlinear integrands are rational (through |d|) and no rule is exact for them (measured on a
    large-deflection cantilever of 8 elements: 4 or 5 points move the tip by ≈ 1e-6 relative to the
    3-point result, far below the discretisation error of 6e-4; 3 points are ≈ 20 % faster).
    Parameters: EA, EI, kGA = κGA (the shear stiffness), rhoA (mass per length; the mass is the
    prototype's consistent mass of w, ρA ∫ N Nᵀ, with no rotary inertia of the cross-section).
    """
    if m != 2:
        raise ValueError(f"shear beam energy is planar (m = 2), got m = {m}")
    EA = EA or sp.Symbol("EA", positive=True)
    EI = EI or sp.Symbol("EI", positive=True)
    kGA = kGA or sp.Symbol("kGA", positive=True)
    rhoA = rhoA or sp.Symbol("rhoA", positive=True)
    D0, D1 = ("d", 0), ("d", 1)
    rp, d, dp = local_symbols((1,), m), quantity_symbols(D0, m), quantity_symbols(D1, m)
    dd = _dot(d, d)
    nd = sp.sqrt(dd)
    eps = _dot(rp, d) / nd - 1
    gam = (d[0] * rp[1] - d[1] * rp[0]) / nd
    kap = (d[0] * dp[1] - d[1] * dp[0]) / dd
    axial_shear = EnergyTerm(
        "axial_shear", [(1,), D0], [eps, gam], ["ε", "γ"], sp.diag(EA, kGA), "quadratic", axial_order,
        {"measure": r"\varepsilon = \mathbf r'\cdot\hat{\mathbf d} - 1,\quad "
                    r"\gamma = \mathbf e_3\cdot(\hat{\mathbf d}\times\mathbf r'),\quad \hat{\mathbf d} = \mathbf d/|\mathbf d|",
         "W": r"W_{\varepsilon\gamma} = \tfrac12 EA\,(\varepsilon-\varepsilon_0)^2 + \tfrac12 \kappa GA\,(\gamma-\gamma_0)^2"})
    bending = EnergyTerm(
        "bending", [D0, D1], [kap], ["κ"], sp.Matrix([[EI]]), "quadratic", bending_order,
        {"measure": r"\kappa = \frac{\mathbf e_3\cdot(\mathbf d\times\mathbf d')}{|\mathbf d|^2}",
         "W": r"W_\kappa = \tfrac12 EI\,(\kappa-\kappa_0)^2"})
    return EnergyModel(
        name="beam2d_reissner_director",
        description="planar shear beam with a cross-section director d (Reissner): axial ε = r'·d̂ − 1, "
                    "shear γ = e3·(d̂×r'), bending κ = e3·(d×d')/|d|², d̂ = d/|d|",
        m=m, terms=[axial_shear, bending], material=[EA, EI, kGA], density=rhoA,
        linear_stiffness={"K_FEM": (sp.Integer(1), [[(1, D1)], [(1, (1,)), (-1, D0)]], sp.diag(EI, kGA)),
                          "K_axial": (EA, [[(1, (1,))]], sp.Matrix([[1]]))},
        damping=True,
        notes="Strains relative to the stress-free reference (ε − ε0, γ − γ0, κ − κ0). K_FEM is the Timoshenko "
              "stiffness ∫ EI ψ'² + κGA (w' − ψ)² of the prototype's w and ψ fields; the mass is ρA ∫ N Nᵀ (no "
              "rotary inertia).",
    )
