"""Continuum energies for body prototypes (generator/body.py), and their independent linear reference.

The local quantities are the columns of the deformation gradient F = ∂r/∂X = [r_x, r_y, r_z]
(9 entries in 3-D, [r_x, r_y] = 4 in 2-D): each is linear in q, r_a = (s_a ⊗ I) q. The energy
density is St. Venant–Kirchhoff, W = ½ E : C : E with the Green–Lagrange strain
E = ½(FᵀF − I), written in Voigt form e = [E_xx, E_yy, E_zz, 2E_yz, 2E_xz, 2E_xy] (3-D) or
[E_xx, E_yy, 2E_xy] (2-D, plane stress), W = ½ (e − e0)ᵀ D (e − e0). It is an ordinary quadratic
energy term, so the generator's local chain rule (only ∂W/∂F and ∂²W/∂F² symbolic, the sums over
quadrature points and shape-function tables in C) gives the exact force and Jacobian kernels, as
for every element.

The tables hold ∂s/∂X of the straight reference body, which is the reference of every element the
runtime's mesh helper builds: there J0 = I and e0 = 0, so the strain is measured from the
stress-free reference exactly. For a curved reference the runtime's e0 = e(q0) makes it stress-free
with the strain E − E0 (the convention of every ancfgen element), which is not the Green–Lagrange
strain of F J0⁻¹ at finite strain.

``small_strain_stiffness`` is the prototype's own linear-elastic stiffness ∫ (λ div u_i div u_j +
2μ ε(u_i):ε(u_j)) dV of the vector fields u_i = s_j e_k (exact integrals of the shape functions), used
by ``ancfgen check`` (generator/checks_continuum.py) as the independent reference for K(q0): it
involves no energy expression, quadrature rule, table or kernel of the generated element.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .energy import COMPONENTS, EnergyModel, EnergyTerm, _dot, local_symbols

VOIGT_3D = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
VOIGT_2D = [(0, 0), (1, 1), (0, 1)]


@dataclass
class ContinuumEnergy(EnergyModel):
    """An energy model over a body prototype: r has m = dim components and u = F."""

    continuum: bool = True
    plane: str = ""  # 2-D: "stress" (the only one offered so far); "" in 3-D
    poisson: str = "full"  # "full" | "split" (enhanced continuum mechanics, see svk_energy)
    shear_factor: sp.Expr = sp.Integer(1)  # factor k on the transverse shear moduli
    shear_order: int | None = None  # axial Gauss points of a separate transverse-shear term (None: not split off)
    thickness: str = "full"  # "full" | "eas" (plates: enhanced assumed thickness strain, see svk_energy)
    thickness_symbol: sp.Symbol | None = None  # the plate thickness h of an "eas" energy (a geometry parameter)
    transverse_shear: str = "full"  # "full" | "ans" (plates: assumed natural transverse shear strains, see svk_energy)

    def canonical(self) -> str:
        text = super().canonical()
        sec = [f"{t.name}={t.section_points}" for t in self.terms if t.section_points is not None]
        text += f"\nsection points {', '.join(sec)}" if sec else ""
        dens = [f"density {t.name}: {sp.srepr(t.density)}" for t in self.terms if t.density is not None]
        return text + ("\n" + "\n".join(dens) if dens else "")


def _unit(dim: int, a: int) -> tuple[int, ...]:
    return tuple(1 if k == a else 0 for k in range(dim))


def svk_energy(dim: int = 3, E: sp.Symbol | None = None, nu: sp.Symbol | None = None,
               rho: sp.Symbol | None = None, order: int = 3, poisson: str = "full",
               shear_factor: str | None = None, shear_order: int | None = None, thickness: str = "full",
               h: sp.Symbol | None = None, transverse_shear: str = "full",
               reference: str = "e0") -> ContinuumEnergy:
    """St. Venant–Kirchhoff continuum, W = ½ (e − e0)ᵀ D (e − e0), e the Voigt Green–Lagrange strain.

    ``dim = 3``: e = [½(r_x·r_x − 1), ½(r_y·r_y − 1), ½(r_z·r_z − 1), r_y·r_z, r_x·r_z, r_x·r_y] and the
    isotropic D with λ = Eν/((1 + ν)(1 − 2ν)) on the normal block (λ + 2μ on its diagonal) and
    μ = E/(2(1 + ν)) on the shear diagonal. ``dim = 2``: plane stress, e = [½(r_x·r_x − 1),
    ½(r_y·r_y − 1), r_x·r_y], D = E/(1 − ν²) [[1, ν, 0], [ν, 1, 0], [0, 0, (1 − ν)/2]].

    ``order``: Gauss points along the axis (the cross-section rule is the body's). The default 3 (with
    2 × 2 in the section: Chrono's rule for the 3243 beam) is exact for the linearisation ∫ Bᵀ D B of
    the Hermite-cubic × linear elements (∂s/∂X of degree ≤ 2 in x, ≤ 1 in y, z: integrand of degree
    ≤ 4 in x, ≤ 2 across), so K(q0) equals the prototype's small-strain stiffness to round-off; an
    element linear along the axis needs 2. The nonlinear integrand (W quartic in F) is integrated
    approximately.

    Locking remedies (energy options; the default is the plain continuum):

    - ``poisson="split"`` (the "enhanced continuum mechanics" of Nachbagauer, Gruber & Gerstmayr 2013):
      D = D0 + Dν with D0 = diag(E, E, E, μ, μ, μ) (plane stress: diag(E, E, μ)) free of Poisson coupling,
      integrated with the full rule (term ``elastic``), and Dν = D − D0, which acts on the normal strains
      only, integrated with one point in the cross-section, on the centre line (term ``poisson``). Bending
      strains vanish there, so Poisson's ratio no longer stiffens bending (Poisson locking), while uniform
      stretching keeps the full 3-D law;
    - ``shear_factor="cowper"``: the transverse shear moduli (of 2E_xz, 2E_xy; 2-D: 2E_xy) times
      k = 10(1 + ν)/(12 + 11ν), Cowper's coefficient of a rectangle (as Chrono's 3243): a linear cross-section
      field has a uniform shear strain, i.e. k = 1, otherwise;
    - ``shear_order=n``: the transverse shear strains as a separate term (``shear``) with n Gauss points
      along the axis — selective reduced integration against shear locking (n = 1 for the element linear
      along the axis). The split is exact: D has no normal–shear coupling.

    - ``thickness="eas"`` (plate bodies only, PlateBody; ``h`` is the body's thickness symbol): an enhanced
      assumed strain for the thickness strain against Poisson thickness locking (Büchter, Ramm & Roehl 1994). A
      field linear in z (r = r̄ + z r_z) has E_zz = ½(r_z·r_z − 1) constant through the thickness, so bending
      (E_xx, E_yy linear in z) meets σ_zz ≠ 0 and sees λ + 2μ instead of the plane-stress modulus. EAS adds
      α ζ to E_zz (ζ = 2z/h; ∫ ζ dz = 0, so constant stresses are unaffected and the patch test holds), with
      one α per in-plane quadrature point. W is quadratic in α, so α is condensed in closed form: with the
      thickness rule of the plain element (2 points z = ±c, c = h/(2√3)) and E(z) = E0 + z E1 + z² E2, the
      mean of the two points is W = ½ ēᵀ D ē + ½ c² E1ᵀ D̃ E1, ē = E0 + c² E2, where D̃ = D − D g gᵀ D/(gᵀ D g)
      (g = the E_zz direction) has the plane-stress normal block E/(1 − ν²)[[1, ν], [ν, 1]]. One term
      (``elastic``) on the mid-surface (one thickness point, z = 0) in the local quantities r_x, r_y, r_z,
      r_xz, r_yz; its measures are E0 (6), E1 (5: E1_zz = 0) and E2 (3: xx, yy, xy), and D is the 14 × 14
      matrix of that quadratic form (it carries h through c² = h²/12). ν = 0 gives the plain element exactly.
    - ``transverse_shear="ans"`` (with ``thickness="eas"``, on the 4-node plate body): assumed natural strains for
      the mid-surface transverse shears against shear locking (the tying-point idea of Dvorkin & Bathe 1984 /
      MITC4 and Betsch & Stein 1995, Chrono's 3423 ANS-EAS). 2E_xz = r_x·r_z is sampled at the tying points
      ξ ∈ {0, ½, 1} on the edges η = 0 and η = 1 (the corners and the midpoints of those edges) and interpolated
      quadratically in ξ (Lagrange) and linearly in η; 2E_yz = r_y·r_z likewise with ξ and η exchanged. The
      edge field is quadratic because the ACM mid-surface gives a quadratic slope along an edge: MITC4's single
      midpoint per edge leaves the nodal slopes of that richer field free (zero-energy modes), three per edge
      constrain them. Both shears are then polynomials, integrated exactly: W_s = ½ k μ γᵀ M γ over the volume,
      M the Gram matrix ∫∫ N_a N_b dξ dη of the interpolation functions (one term ``shear`` on one point with
      the element volume as weight; its local quantities are r_x, r_y, r_z at the tying points, ``energy.tied``).
      The rest of the EAS energy is unchanged (its z-linear shear parts too). ``shear_factor="reissner"``:
      k = 5/6 on these shear moduli (Reissner–Mindlin's), else k = 1 (the uniform shear of a field linear in z).

    Reference configuration (``reference``):

    - ``"e0"`` (default): W = ½ (e − e0)ᵀ D (e − e0) with e the Green–Lagrange strain of F_X = ∂r/∂X, X the
      coordinates of the straight (flat) parameter body. Exact where the reference is that body (J0 = ∂r0/∂X = I:
      every mesh of straight beams and flat plates); a curved reference is stress-free, but e − e0 is not the
      strain of the curved body (it differs by O(h/R) through J0).
    - ``"curved"``: the strain measured from the curved reference, F = F_X J0⁻¹ at each quadrature point (Chrono's
      and the ANCF literature's J0⁻¹). No new kernel input is needed: E(F) = J0⁻ᵀ (E_X − E0_X) J0⁻¹, and J0 = R U
      (R a rotation, U upper triangular: Gram–Schmidt of J0's columns) with UᵀU = J0ᵀJ0 = I + 2E0_X, so in the
      reference's local orthonormal frame R (tangent first) the strain is E_loc = U⁻ᵀ (E_X − E0_X) U⁻¹ and the volume
      element is det U dX — functions of e0 alone. The term's D becomes D̂(e0) = det U · Tᵀ D T, T the Voigt form of
      E ↦ U⁻ᵀ E U⁻¹ (U = the Cholesky factor of I + 2E0_X); D̂ = D at e0 = 0, so at a straight reference the element
      is the "e0" one exactly. The material law (and Cowper's k) act in the local frame. It needs the whole strain
      in one term (poisson="full", no shear_order). The mass stays ρ ∫ s sᵀ dX (not weighted by det J0).

    Parameters: E, nu (kernel order: geometry, E, nu, rho); rho is the mass per unit volume.
    """
    if dim not in (2, 3):
        raise ValueError(f"svk_energy: dim must be 2 or 3, got {dim!r}")
    if poisson not in ("full", "split"):
        raise ValueError(f"svk_energy: poisson must be 'full' or 'split', got {poisson!r}")
    if transverse_shear not in ("full", "ans"):
        raise ValueError(f"svk_energy: transverse_shear must be 'full' or 'ans', got {transverse_shear!r}")
    if transverse_shear == "ans" and thickness != "eas":
        raise ValueError("svk_energy: transverse_shear='ans' is defined for the plate body with the thickness EAS; "
                         "pass thickness='eas' as well")
    if transverse_shear == "ans" and shear_factor not in (None, "reissner"):
        raise ValueError(f"svk_energy: with transverse_shear='ans' the shear_factor is None (k = 1) or 'reissner' "
                         f"(k = 5/6), got {shear_factor!r}")
    if transverse_shear != "ans" and shear_factor not in (None, "cowper"):
        raise ValueError(f"svk_energy: shear_factor must be None or 'cowper', got {shear_factor!r}")
    if shear_order is not None and (isinstance(shear_order, bool) or not isinstance(shear_order, int)
                                    or not 1 <= shear_order <= 20):
        raise ValueError(f"svk_energy: shear_order must be an integer in 1..20 or None, got {shear_order!r}")
    if reference not in ("e0", "curved"):
        raise ValueError(f"svk_energy: reference must be 'e0' or 'curved', got {reference!r}")
    if reference == "curved" and (poisson != "full" or shear_order is not None or thickness != "full"):
        raise ValueError("svk_energy: reference='curved' transforms the whole strain of one term; it takes no Poisson "
                         "split, no separate shear rule and no thickness EAS")
    if thickness not in ("full", "eas"):
        raise ValueError(f"svk_energy: thickness must be 'full' or 'eas', got {thickness!r}")
    if thickness == "eas" and (dim != 3 or poisson != "full" or shear_factor not in (None, "reissner")
                               or shear_order is not None):
        raise ValueError("svk_energy: thickness='eas' is the plate (PlateBody) remedy; it needs dim = 3 and takes "
                         "no beam option (poisson, shear_factor, shear_order)")
    E = E or sp.Symbol("E", positive=True)
    nu = nu or sp.Symbol("nu", real=True)
    rho = rho or sp.Symbol("rho", positive=True)
    if thickness == "eas":
        k = sp.Rational(5, 6) if shear_factor == "reissner" else sp.Integer(1)
        return _svk_eas_plate(E, nu, rho, order, h if h is not None else sp.Symbol("h", positive=True),
                              ans=transverse_shear == "ans", kappa=k)
    m = dim
    cols = [local_symbols(_unit(dim, a), m) for a in range(dim)]  # F = [r_x, r_y(, r_z)]
    pairs = VOIGT_3D if dim == 3 else VOIGT_2D
    eps = [(_dot(cols[a], cols[a]) - 1) / 2 if a == b else _dot(cols[a], cols[b]) for a, b in pairs]
    names = [f"E_{COMPONENTS[a]}{COMPONENTS[b]}" if a == b else f"2E_{COMPONENTS[a]}{COMPONENTS[b]}" for a, b in pairs]
    latex_names = [f"E_{{{COMPONENTS[a]}{COMPONENTS[b]}}}" if a == b else f"2E_{{{COMPONENTS[a]}{COMPONENTS[b]}}}"
                   for a, b in pairs]
    mu = E / (2 * (1 + nu))
    nv = len(pairs)
    normal = list(range(dim))
    transverse_shear = [k for k, (a, b) in enumerate(pairs) if a == 0 and b != 0]  # 2E_xz, 2E_xy (2-D: 2E_xy)
    if dim == 3:
        lam = E * nu / ((1 + nu) * (1 - 2 * nu))
        D = sp.zeros(6, 6)
        for i in range(3):
            for j in range(3):
                D[i, j] = lam + (2 * mu if i == j else 0)
            D[i + 3, i + 3] = mu
        Fdef = r"\mathbf F = [\mathbf r_x, \mathbf r_y, \mathbf r_z]"
        desc = ("St. Venant–Kirchhoff continuum: Green–Lagrange strain E = ½(FᵀF − I), F = [r_x, r_y, r_z], "
                "W = ½ E:C:E (isotropic, λ, μ from E, ν)")
    else:
        D = E / (1 - nu**2) * sp.Matrix([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
        Fdef = r"\mathbf F = [\mathbf r_x, \mathbf r_y]"
        desc = ("St. Venant–Kirchhoff plane stress: Green–Lagrange strain E = ½(FᵀF − I), F = [r_x, r_y], "
                "W = ½ eᵀ D e, D = E/(1−ν²)[[1, ν, 0], [ν, 1, 0], [0, 0, (1−ν)/2]]")
    k = 10 * (1 + nu) / (12 + 11 * nu) if shear_factor == "cowper" else sp.Integer(1)
    D_main = D
    if poisson == "split":
        D_main = sp.diag(*([E] * dim + [mu] * (nv - dim)))
        D_nu = sp.simplify(D - D_main)[:dim, :dim]
    D_main = sp.Matrix(D_main)
    for c in transverse_shear:
        D_main[c, c] = k * D_main[c, c]

    def term(name: str, idx: list[int], Dt: sp.Matrix, n_axis: int, section: int | None = None) -> EnergyTerm:
        e = r"\left[" + ", ".join(latex_names[i] for i in idx) + r"\right]"
        return EnergyTerm(name, [_unit(dim, a) for a in range(dim)], [eps[i] for i in idx], [names[i] for i in idx],
                          Dt, "quadratic", n_axis,
                          {"measure": r"\mathbf e = " + e + r",\quad \mathbf E = \tfrac12(\mathbf F^T\mathbf F - "
                                      r"\mathbf I),\quad " + Fdef,
                           "W": r"W = \tfrac12 (\mathbf e-\mathbf e_0)^T \mathbf D\,(\mathbf e-\mathbf e_0)"},
                          section_points=section)

    main = [i for i in range(nv) if shear_order is None or i not in transverse_shear]
    terms = [term("elastic", main, D_main.extract(main, main), order)]
    if reference == "curved":
        terms[0].stiffness = curved_reference_stiffness(D_main, dim, terms[0].reference_symbols())
        terms[0].latex["W"] = (r"W = \tfrac12 (\mathbf e-\mathbf e_0)^T \hat{\mathbf D}(\mathbf e_0)\,(\mathbf e-"
                               r"\mathbf e_0),\quad \hat{\mathbf D} = \det\mathbf U\,\mathbf T^T\mathbf D\mathbf T,\quad "
                               r"\mathbf U^T\mathbf U = \mathbf I + 2\mathbf E_0")
        terms[0].latex["D"] = (r"\hat{\mathbf D}(\mathbf e_0) = \det\mathbf U\,\mathbf T^T\mathbf D\mathbf T"
                               r"\ \text{(the kernels compute its entries } D^h_{ij}\text{ from } \mathbf e_0\text{ first)},"
                               r"\ \mathbf D = " + sp.latex(D_main.extract(main, main)))
    if shear_order is not None:
        terms.append(term("shear", transverse_shear, D_main.extract(transverse_shear, transverse_shear), shear_order))
    if poisson == "split":
        terms.append(term("poisson", normal, D_nu, order, section=1))
    options = []
    if poisson == "split":
        options.append("Poisson split D = D0 + Dν (Dν on the centre line)")
        desc += "; enhanced continuum mechanics: D0 = diag(E, …, μ, …) full, Dν = D − D0 at one cross-section point"
    if shear_factor == "cowper":
        options.append("Cowper shear factor")
        desc += "; transverse shear moduli × k = 10(1+ν)/(12+11ν)"
    if shear_order is not None:
        options.append(f"transverse shear with {shear_order} axial point(s)")
        desc += f"; transverse shear strains integrated with {shear_order} point(s) along the axis"
    suffix = ("_ecm" if poisson == "split" else "") + ("_cowper" if shear_factor else "") + \
             (f"_shear{shear_order}" if shear_order is not None else "") + ("_curved" if reference == "curved" else "")
    if reference == "curved":
        options.append("strain from the curved reference, F J0⁻¹")
        desc += "; strain measured from the curved reference (F J0⁻¹, in its local frame: D̂(e0) = det U TᵀDT)"
    return ContinuumEnergy(
        name=f"svk{dim}d" + ("_plane_stress" if dim == 2 else "") + suffix,
        description=desc, m=m, terms=terms, material=[E, nu], density=rho, linear_stiffness={}, damping=True,
        notes="Strains relative to the stress-free reference (e − e0; e0 = 0 for the straight reference body). "
              "rho is the mass per unit volume; the distributed load is per unit volume (gravity p = rho g).",
        plane="stress" if dim == 2 else "", poisson=poisson, shear_factor=k, shear_order=shear_order)


# The tying points of the ANS transverse shear (svk_energy, transverse_shear="ans"), in reference coordinates
# (ξ, η, ζ) of the plate body: the corners c0..c3 in the prototype's node order and the edge midpoints
# s (η = 0), e (ξ = 1), n (η = 1), w (ξ = 0), all on the mid-surface (ζ = ½).
_HALF = sp.Rational(1, 2)
ANS_POINTS = {"c0": (0, 0, _HALF), "c1": (1, 0, _HALF), "c2": (1, 1, _HALF), "c3": (0, 1, _HALF),
              "s": (_HALF, 0, _HALF), "e": (1, _HALF, _HALF), "n": (_HALF, 1, _HALF), "w": (0, _HALF, _HALF)}
# γ_xz at (ξ_i, η_j), ξ ∈ {0, ½, 1}, η ∈ {0, 1}, i fastest; γ_yz at (ξ_j, η_i), η ∈ {0, ½, 1}, ξ ∈ {0, 1}
ANS_XZ = ["c0", "s", "c1", "c3", "n", "c2"]
ANS_YZ = ["c0", "w", "c3", "c1", "e", "c2"]


def _lagrange(nodes: list, t: sp.Symbol) -> list[sp.Expr]:
    return [sp.prod([(t - nodes[j]) / sp.sympify(nodes[i] - nodes[j]) for j in range(len(nodes)) if j != i])
            for i in range(len(nodes))]


def ans_gram() -> sp.Matrix:
    """M_ab = ∫∫ N_a N_b dξ dη of the ANS interpolation of one shear (6 × 6, exact): quadratic Lagrange at
    0, ½, 1 in the edge direction times linear at 0, 1 across, ordered as ANS_XZ (the same for γ_yz by symmetry)."""
    t = sp.Symbol("t")
    along, across = _lagrange([0, _HALF, 1], t), _lagrange([0, 1], t)
    Ma = sp.Matrix(3, 3, lambda i, j: sp.integrate(sp.expand(along[i] * along[j]), (t, 0, 1)))
    Mc = sp.Matrix(2, 2, lambda i, j: sp.integrate(sp.expand(across[i] * across[j]), (t, 0, 1)))
    return sp.kronecker_product(Mc, Ma)  # index j·3 + i: across slow, along fast


def _ans_shear_term(E: sp.Expr, nu: sp.Expr, k: sp.Expr) -> EnergyTerm:
    """The ANS transverse-shear term (svk_energy, transverse_shear="ans"): measures r_x·r_z at ANS_XZ and
    r_y·r_z at ANS_YZ, D = k μ diag(M, M), one quadrature point weighted by the volume."""
    from .energy import quantity_symbols, tied
    uses = {lab: set() for lab in ANS_POINTS}
    for lab in ANS_XZ:
        uses[lab] |= {(1, 0, 0), (0, 0, 1)}
    for lab in ANS_YZ:
        uses[lab] |= {(0, 1, 0), (0, 0, 1)}
    keys = [tied(lab, o) for lab in ANS_POINTS for o in [(1, 0, 0), (0, 1, 0), (0, 0, 1)] if o in uses[lab]]
    vec = {key: quantity_symbols(key, 3) for key in keys}
    gxz = [_dot(vec[tied(lab, (1, 0, 0))], vec[tied(lab, (0, 0, 1))]) for lab in ANS_XZ]
    gyz = [_dot(vec[tied(lab, (0, 1, 0))], vec[tied(lab, (0, 0, 1))]) for lab in ANS_YZ]
    mu = E / (2 * (1 + nu))
    M = ans_gram()
    D = sp.diag(k * mu * M, k * mu * M)
    names = [f"2E_xz({lab})" for lab in ANS_XZ] + [f"2E_yz({lab})" for lab in ANS_YZ]
    return EnergyTerm(
        "shear", keys, gxz + gyz, names, D, "quadratic", 1,
        {"measure": r"\gamma_{xz,a} = (\mathbf r_x\cdot\mathbf r_z)(\xi_a, \eta_a),\ \gamma_{yz,a} = "
                    r"(\mathbf r_y\cdot\mathbf r_z)(\xi_a, \eta_a)\ \text{at the tying points (corners, edge midpoints)}",
         "W": r"W_s = \tfrac12 k\mu\,(\boldsymbol\gamma_{xz}^T\mathbf M\boldsymbol\gamma_{xz} + "
              r"\boldsymbol\gamma_{yz}^T\mathbf M\boldsymbol\gamma_{yz}),\quad M_{ab} = \int\!\!\int N_a N_b\,"
              r"d\xi\,d\eta\ \text{(per unit volume)}"},
        section_points=1, tying=dict(ANS_POINTS))


def curved_reference_stiffness(D: sp.Matrix, dim: int, e0: list[sp.Symbol]) -> sp.Matrix:
    """D̂(e0) = det U · Tᵀ D T (svk_energy, reference="curved"): U the upper Cholesky factor of C0 = I + 2E0 (E0 from
    the Voigt e0: diagonal e0_i, shears e0/2), T the Voigt (engineering-shear) matrix of ΔE ↦ U⁻ᵀ ΔE U⁻¹."""
    pairs = VOIGT_3D if dim == 3 else VOIGT_2D
    C0 = sp.eye(dim)
    for k, (a, b) in enumerate(pairs):
        if a == b:
            C0[a, a] += 2 * e0[k]
        else:
            C0[a, b] = C0[b, a] = e0[k]
    U = sp.zeros(dim, dim)  # C0 = UᵀU, U upper triangular (Gram–Schmidt of J0's columns in order)
    for i in range(dim):
        U[i, i] = sp.sqrt(C0[i, i] - sum(U[k, i] ** 2 for k in range(i)))
        for j in range(i + 1, dim):
            U[i, j] = (C0[i, j] - sum(U[k, i] * U[k, j] for k in range(i))) / U[i, i]
    A = sp.zeros(dim, dim)  # U⁻¹, upper triangular, by back substitution
    for j in range(dim):
        A[j, j] = 1 / U[j, j]
        for i in range(j - 1, -1, -1):
            A[i, j] = -sum(U[i, k] * A[k, j] for k in range(i + 1, j + 1)) / U[i, i]
    T = sp.zeros(len(pairs), len(pairs))
    for col, (a, b) in enumerate(pairs):
        dE = sp.zeros(dim, dim)  # the tensor of a unit Voigt strain (engineering shear: ½ in each slot)
        if a == b:
            dE[a, a] = 1
        else:
            dE[a, b] = dE[b, a] = sp.Rational(1, 2)
        El = A.T * dE * A
        for row, (c, d) in enumerate(pairs):
            T[row, col] = El[c, d] if c == d else 2 * El[c, d]
    detU = sp.prod([U[i, i] for i in range(dim)])
    M = T.T * D * T
    # symmetric by construction, and written so (the upper triangle mirrored): validation compares D_ij with D_ji
    return sp.Matrix(M.rows, M.cols, lambda i, j: detU * M[min(i, j), max(i, j)])


def _svk_eas_plate(E: sp.Symbol, nu: sp.Symbol, rho: sp.Symbol, order: int, h: sp.Symbol, ans: bool = False,
                   kappa: sp.Expr = sp.Integer(1)) -> ContinuumEnergy:
    """svk_energy(3, thickness="eas"[, transverse_shear="ans"]) on a plate body: the condensed EAS energy, with
    the mid-surface transverse shears of E0 moved to the ANS term (see svk_energy)."""
    zs = sp.Symbol("zeta_thickness", real=True)  # a placeholder for z, eliminated below
    rx, ry, rz = (local_symbols(_unit(3, a), 3) for a in range(3))
    rxz, ryz = local_symbols((1, 0, 1), 3), local_symbols((0, 1, 1), 3)
    cols = [rx + zs * rxz, ry + zs * ryz, rz]  # F(z) of r = r̄ + z r_z
    Ez = [sp.expand((_dot(cols[a], cols[a]) - 1) / 2 if a == b else _dot(cols[a], cols[b])) for a, b in VOIGT_3D]
    coeff = [[sp.expand(e).coeff(zs, k) for e in Ez] for k in range(3)]
    if any(sp.expand(e - sum(c[i] * zs**k for k, c in enumerate(coeff))) != 0 for i, e in enumerate(Ez)):
        raise AssertionError("E(z) is not quadratic in z")  # F is linear in z, so E is quadratic
    i1 = [i for i in range(6) if coeff[1][i] != 0]  # xx, yy, yz, xz, xy (E_zz is constant through the thickness)
    i2 = [i for i in range(6) if coeff[2][i] != 0]  # xx, yy, xy
    assert i1 == [0, 1, 3, 4, 5] and i2 == [0, 1, 5], (i1, i2)
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    D = sp.zeros(6, 6)
    for i in range(3):
        for j in range(3):
            D[i, j] = lam + (2 * mu if i == j else 0)
        D[i + 3, i + 3] = mu
    g = sp.Matrix([0, 0, 1, 0, 0, 0])
    Dt = (D - D * g * g.T * D / (g.T * D * g)[0, 0]).applyfunc(sp.simplify)  # α condensed: σ_zz-free bending
    c2 = h**2 / 12  # c² of the 2-point thickness rule z = ±h/(2√3)
    P = sp.zeros(6, len(i2))  # E2's entries into their Voigt slots
    for k, i in enumerate(i2):
        P[i, k] = 1
    n0, n1, n2 = 6, len(i1), len(i2)
    Dbig = sp.zeros(n0 + n1 + n2, n0 + n1 + n2)
    Dbig[:n0, :n0] = D
    Dbig[:n0, n0 + n1:] = c2 * D * P
    Dbig[n0 + n1:, :n0] = c2 * P.T * D
    Dbig[n0 + n1:, n0 + n1:] = c2**2 * P.T * D * P
    Dbig[n0:n0 + n1, n0:n0 + n1] = c2 * Dt.extract(i1, i1)
    voigt = [f"{COMPONENTS[a]}{COMPONENTS[b]}" for a, b in VOIGT_3D]
    pre = ["E_" if a == b else "2E_" for a, b in VOIGT_3D]
    names = ([f"{pre[i]}{voigt[i]}" for i in range(6)] + [f"d{pre[i]}{voigt[i]}/dz" for i in i1]
             + [f"d2{pre[i]}{voigt[i]}/dz2/2" for i in i2])
    measures = coeff[0] + [coeff[1][i] for i in i1] + [coeff[2][i] for i in i2]
    derivs = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1)]
    if ans:  # E0's 2E_yz, 2E_xz go to the ANS term; D has no coupling of them to the rest (isotropic, EAS on zz)
        keep = [i for i in range(len(measures)) if i not in (3, 4)]
        assert all(Dbig[i, j] == 0 for i in (3, 4) for j in range(len(measures)) if j != i)
        Dbig, measures, names = Dbig.extract(keep, keep), [measures[i] for i in keep], [names[i] for i in keep]
    term = EnergyTerm(
        "elastic", derivs, measures, names, Dbig, "quadratic", order,
        {"measure": r"\mathbf E(z) = \mathbf E_0 + z\mathbf E_1 + z^2\mathbf E_2,\quad \mathbf E = \tfrac12"
                    r"(\mathbf F^T\mathbf F - \mathbf I),\quad \mathbf F = [\mathbf r_x + z\mathbf r_{xz},\ "
                    r"\mathbf r_y + z\mathbf r_{yz},\ \mathbf r_z]",
         "W": r"W = \tfrac12 \bar{\mathbf e}^T\mathbf D\,\bar{\mathbf e} + \tfrac{h^2}{24}\mathbf E_1^T"
              r"\tilde{\mathbf D}\,\mathbf E_1,\quad \bar{\mathbf e} = \mathbf E_0 + \tfrac{h^2}{12}\mathbf E_2,"
              r"\quad \tilde{\mathbf D} = \mathbf D - \frac{\mathbf D\mathbf g\mathbf g^T\mathbf D}"
              r"{\mathbf g^T\mathbf D\mathbf g}\ \text{(EAS: } E_{zz} + \alpha\zeta\text{ condensed)}"},
        section_points=1)
    if ans:
        return ContinuumEnergy(
            name="svk3d_eas_thickness_ans_shear" + ("_reissner" if kappa != 1 else ""),
            description="St. Venant–Kirchhoff continuum on a plate body with an enhanced assumed thickness strain "
                        "(EAS, condensed) and assumed natural transverse shear strains (ANS): the mid-surface 2E_xz, "
                        "2E_yz sampled at the corners and edge midpoints, interpolated quadratically along and "
                        "linearly across the edges" + (f", shear moduli × k = {kappa}" if kappa != 1 else ""),
            m=3, terms=[term, _ans_shear_term(E, nu, kappa)], material=[E, nu], density=rho, linear_stiffness={},
            notes="Strains relative to the stress-free reference (e − e0; e0 = 0 for the flat reference body). rho is "
                  "the mass per unit volume; the distributed load is per unit volume (gravity p = rho g). Term elastic: "
                  "the EAS energy without the mid-surface transverse shears; term shear: those shears at the tying "
                  "points, W_s = ½ k μ γᵀ M γ per unit volume.",
            shear_factor=kappa, thickness="eas", thickness_symbol=h, transverse_shear="ans")
    return ContinuumEnergy(
        name="svk3d_eas_thickness",
        description="St. Venant–Kirchhoff continuum on a plate body with an enhanced assumed thickness strain: "
                    "E_zz + αζ (one α per in-plane point, condensed in closed form), so the bending part sees the "
                    "plane-stress law; Green–Lagrange E(z) from F = [r_x + z r_xz, r_y + z r_yz, r_z] at the "
                    "2-point thickness rule",
        m=3, terms=[term], material=[E, nu], density=rho, linear_stiffness={},
        notes="Strains relative to the stress-free reference (e − e0; e0 = 0 for the flat reference body). rho is "
              "the mass per unit volume; the distributed load is per unit volume (gravity p = rho g). The measures "
              "are the coefficients E0, E1, E2 of E(z) = E0 + z E1 + z² E2 on the mid-surface.",
        thickness="eas", thickness_symbol=h)


def neo_hookean_energy(E: sp.Symbol | None = None, nu: sp.Symbol | None = None, rho: sp.Symbol | None = None,
                       order: int = 3) -> ContinuumEnergy:
    """Compressible neo-Hookean continuum (3-D): W = μ/2 (I1 − 3) − μ ln J + λ/2 (ln J)², I1 = tr(FᵀF), J = det F,
    F = [r_x, r_y, r_z], with λ = Eν/((1 + ν)(1 − 2ν)), μ = E/(2(1 + ν)) (Bonet & Wood's form).

    W, ∂W/∂F = μ(F − F⁻ᵀ) + λ ln J F⁻ᵀ and its Hessian vanish / are those of linear elasticity at F = I, so K(q0)
    is the same prototype stiffness as St. Venant–Kirchhoff's (the term's ``stiffness`` D is that
    linearisation, in the Voigt Green–Lagrange strains it reports as measures). Unlike svk_energy, W is not
    measured from e0: it is stress-free at the straight reference body only (a curved reference would need
    F J0⁻¹). ln J needs J > 0 (an inverted element gives NaN). No locking options (they are defined for the
    quadratic law); ``order`` as in svk_energy."""
    base = svk_energy(3, E, nu, rho, order)
    E, nu, rho = base.material[0], base.material[1], base.density
    t = base.terms[0]
    cols = [local_symbols(_unit(3, a), 3) for a in range(3)]
    F = sp.Matrix.hstack(*cols)
    J = F.det()
    I1 = sum(_dot(c, c) for c in cols)
    mu = E / (2 * (1 + nu))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    W = mu / 2 * (I1 - 3) - mu * sp.log(J) + lam / 2 * sp.log(J) ** 2
    term = EnergyTerm("elastic", t.derivatives, t.measures, t.measure_names, t.stiffness, "density", order,
                      {"measure": t.latex["measure"] + r",\quad J = \det\mathbf F,\quad I_1 = \operatorname{tr}"
                                                       r"(\mathbf F^T\mathbf F)",
                       "W": r"W = \tfrac{\mu}{2}(I_1 - 3) - \mu\ln J + \tfrac{\lambda}{2}(\ln J)^2",
                       "W_text": "μ/2 (I1 − 3) − μ ln J + λ/2 (ln J)², I1 = tr(FᵀF), J = det F"},
                      density=W)
    return ContinuumEnergy(
        name="neo_hookean3d",
        description="compressible neo-Hookean continuum: W = μ/2 (I1 − 3) − μ ln J + λ/2 (ln J)², F = [r_x, r_y, r_z], "
                    "I1 = tr(FᵀF), J = det F (λ, μ from E, ν)",
        m=3, terms=[term], material=[E, nu], density=rho, linear_stiffness={}, damping=True,
        notes="Stress-free at the straight reference body (W does not use e0). rho is the mass per unit volume; the "
              "distributed load is per unit volume (gravity p = rho g). The measures are the Green–Lagrange strains.")


# --------------------------------------------------------------------------- independent linear reference
def _lame(energy: ContinuumEnergy, subs: dict) -> tuple[sp.Expr, sp.Expr]:
    """(λ, μ) at the parameter values; plane stress uses λ* = 2λμ/(λ + 2μ) = Eν/(1 − ν²)."""
    E, nu = [sp.sympify(s).xreplace(subs) for s in energy.material[:2]]
    mu = E / (2 * (1 + nu))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    if energy.m == 2:
        lam = 2 * lam * mu / (lam + 2 * mu)
    return lam, mu


def small_strain_stiffness(proto, energy: ContinuumEnergy, subs: dict) -> np.ndarray:
    """The prototype's linear-elastic stiffness K_ij = ∫ a(u_i, u_j) dV of the vector fields u_i = s_j e_k
    (coordinate i = j·m + k, as the ANCF q), at the parameter values ``subs`` (exact numbers), with the
    bilinear form of linear elasticity written here in tensor form, ε(u) = ½(∇u + ∇uᵀ):

    a(u, v) = λ div u div v + 2μ ε(u):ε(v) (plane stress: λ* = Eν/(1 − ν²)), integrated exactly.

    With the energy's options: the transverse shears γ_xa = 2ε_xa (a = y, z) carry the factor k; a Poisson
    split uses a0(u, v) = E Σ_a ε_aa(u) ε_aa(v) + Σ_(a<b) k_ab μ γ_ab(u) γ_ab(v) over the volume plus
    (a − a0|_(k=1)) on the centre line times the section area; a transverse shear integrated with n axial
    points (``shear_order``) is integrated here with the n-point Gauss–Legendre rule along x (numpy's), the
    rest exactly.

    Every form is bilinear in the gradients, so K[(p, c), (q, d)] = Σ_ab C_cd[a, b] G[p, a, q, b] with the
    integrals G = ∫ ∂_a s_p ∂_b s_q of each region (volume, centre line, Gauss along x) and the form's
    coefficients C_cd, read off the form written in placeholder gradients."""
    dom = proto.domain
    m = energy.m
    coords = dom.coordinates
    s = [sp.expand(sp.sympify(f).xreplace(subs)) for f in proto.shape_functions]
    N = len(s)
    grads = [[sp.expand(sp.diff(f, c)) for c in coords] for f in s]  # ∂s_j/∂X_a
    lam, mu = _lame(energy, subs)
    E = sp.sympify(energy.material[0]).xreplace(subs)
    k = sp.sympify(energy.shear_factor).xreplace(subs)
    P = sp.symbols(f"P0:{m}")  # ∂_a s_p of the first field's shape function
    Q = sp.symbols(f"Q0:{m}")  # ∂_b s_q of the second field's
    tshear = [(0, b) for b in range(1, m)]  # transverse shears γ_xy (, γ_xz)
    other = [(a, b) for a in range(m) for b in range(a + 1, m) if a != 0]  # γ_yz (3-D)

    def eps(G, c):  # ε_ab of u = s e_c with ∇s = G
        return [[((G[a] if b == c else 0) + (G[b] if a == c else 0)) / sp.Integer(2) for b in range(m)] for a in range(m)]

    def forms(c: int, d: int) -> dict[str, sp.Expr]:
        eu, ev = eps(P, c), eps(Q, d)
        full = lam * P[c] * Q[d] + 2 * mu * sum(eu[a][b] * ev[a][b] for a in range(m) for b in range(m))
        ts = sum(4 * mu * eu[a][b] * ev[a][b] for a, b in tshear)
        normal0 = E * sum(eu[a][a] * ev[a][a] for a in range(m)) + sum(4 * mu * eu[a][b] * ev[a][b] for a, b in other)
        return {"full_no_ts": full - ts, "ts": ts, "a0_no_ts": normal0}

    split = energy.poisson == "split"
    sep = energy.shear_order is not None
    geo = {g: subs[g] for g in dom.geometry}
    if getattr(energy, "thickness", "full") == "eas":
        return _small_strain_eas(dom, energy, subs, grads, lam, mu, P, Q, eps, m, N)
    if (split or sep) and not hasattr(dom, "extents"):
        raise ValueError(f"the Poisson split and a separate shear rule are defined for beam bodies (BeamBody), "
                         f"not for {dom.canonical()}")
    pairs = [(p, a, q, b) for p in range(N) for a in range(m) for q in range(N) for b in range(m)
             if (p, a) <= (q, b)]

    def tensor(integrate) -> np.ndarray:
        G = np.zeros((N, m, N, m))
        for p, a, q, b in pairs:
            G[p, a, q, b] = G[q, b, p, a] = float(integrate(grads[p][a] * grads[q][b]))
        return G

    G_vol = tensor(lambda e: sp.sympify(dom.integrate(sp.expand(e))).xreplace(geo))
    regions = {"volume": G_vol}
    if split or sep:  # the centre line of a beam body: x ∈ [0, L], y = z = 0, section area b h
        area = sp.sympify(dom.section_area()).xreplace(geo)
        centre = {c: 0 for c in coords[1:]}
        L = sp.sympify(dom.L).xreplace(geo)
        x = coords[0]
        if split:
            regions["line"] = tensor(lambda e: area * sp.integrate(sp.expand(e).xreplace(centre), (x, 0, L)))
        if sep:
            pg, wg = np.polynomial.legendre.leggauss(energy.shear_order)

            def gauss_x(e):  # ∫_0^L ∫_A e with the reduced Gauss rule along x, exact over the section
                sec = sp.lambdify(x, _section_integral(dom, e, geo))
                return sum(wk * float(L) / 2 * float(sec(float(L) * (pk + 1) / 2)) for pk, wk in zip(pg, wg))
            regions["gauss"] = tensor(gauss_x)

    K = np.zeros((N, m, N, m))
    for c in range(m):
        for d in range(m):
            f = forms(c, d)
            ts_region = "gauss" if sep else "volume"
            parts = [("volume", f["a0_no_ts"] if split else f["full_no_ts"]), (ts_region, k * f["ts"])]
            if split:
                parts.append(("line", f["full_no_ts"] - f["a0_no_ts"]))
            for region, form in parts:
                form = sp.expand(form)
                C = np.array([[float(form.coeff(P[a]).coeff(Q[b])) for b in range(m)] for a in range(m)])
                K[:, c, :, d] += np.einsum("ab,paqb->pq", C, regions[region])
    return K.reshape(N * m, N * m)


def _small_strain_eas(dom, energy: ContinuumEnergy, subs: dict, grads, lam, mu, P, Q, eps, m: int, N: int) -> np.ndarray:
    """small_strain_stiffness of a plate body with the thickness EAS: the fields are linear in z, so
    ε(u) = ε0 + z ε1 (ε0 = ε at z = 0, ε1 = ∂ε/∂z, ε1_zz = 0) and the plain form is ∫_A [h a(ε0, ε0') +
    h³/12 a(ε1, ε1')] dA. The enhanced ζ-linear thickness strain, condensed, frees σ_zz of the z-linear part:
    its form is the plane-stress one, a_ps(ε1, ε1') = λ* (ε1_xx + ε1_yy)(ε1'_xx + ε1'_yy) + 2μ Σ_(ab ≠ zz) ε1_ab ε1'_ab,
    λ* = 2λμ/(λ + 2μ) = Eν/(1 − ν²). Exact integrals over the mid-surface."""
    zc = dom.coordinates[2]
    h = sp.sympify(energy.thickness_symbol).xreplace(subs)
    geo = {g: subs[g] for g in dom.geometry}
    if any(sp.degree(sp.expand(sp.diff(g, zc)), zc) > 0 for row in grads for g in row):
        raise ValueError("the thickness-EAS reference needs shape functions at most linear in z")
    g0 = [[g.xreplace({zc: 0}) for g in row] for row in grads]
    g1 = [[sp.diff(g, zc) for g in row] for row in grads]
    pairs = [(p, a, q, b) for p in range(N) for a in range(m) for q in range(N) for b in range(m) if (p, a) <= (q, b)]

    def tensor(G_of, factor) -> np.ndarray:
        G = np.zeros((N, m, N, m))
        for p, a, q, b in pairs:  # z-free integrand: dom.integrate gives h ∫_A
            v = factor * sp.sympify(dom.integrate(sp.expand(G_of[p][a] * G_of[q][b]))).xreplace(geo)
            G[p, a, q, b] = G[q, b, p, a] = float(v)
        return G

    G0, G1 = tensor(g0, 1), tensor(g1, h**2 / 12)
    ans = getattr(energy, "transverse_shear", "full") == "ans"
    lam_ps = 2 * lam * mu / (lam + 2 * mu)
    K = np.zeros((N, m, N, m))
    for c in range(m):
        for d in range(m):
            eu, ev = eps(P, c), eps(Q, d)
            full = lam * P[c] * Q[d] + 2 * mu * sum(eu[a][b] * ev[a][b] for a in range(m) for b in range(m))
            tr_u, tr_v = (P[c] if c < 2 else 0), (Q[d] if d < 2 else 0)
            ps = lam_ps * tr_u * tr_v + 2 * mu * sum(eu[a][b] * ev[a][b] for a in range(m) for b in range(m)
                                                     if (a, b) != (2, 2))
            if ans:  # the mid-surface transverse shears leave the plain form: the ANS fields replace them
                full -= 4 * mu * (eu[0][2] * ev[0][2] + eu[1][2] * ev[1][2])
            for form, G in ((full, G0), (ps, G1)):
                form = sp.expand(form)
                C = np.array([[float(form.coeff(P[a]).coeff(Q[b])) for b in range(m)] for a in range(m)])
                K[:, c, :, d] += np.einsum("ab,paqb->pq", C, G)
    K = K.reshape(N * m, N * m)
    if ans:
        K += _small_strain_ans_shear(dom, energy, subs, g0, mu, N)
    return K


def _small_strain_ans_shear(dom, energy: ContinuumEnergy, subs: dict, g0, mu, N: int) -> np.ndarray:
    """The ANS transverse-shear stiffness of a plate body, independent of the energy's term: the linear shears
    γ_xz = ∂_z u_x + ∂_x u_z, γ_yz = ∂_z u_y + ∂_y u_z of u = s_p e_c at the tying points (exact gradients of
    the shape functions at z = 0), interpolated with Lagrange polynomials (numpy) — quadratic at 0, ½, 1 along
    the edges that carry them, linear at 0, 1 across — and k μ ∫ γ γ' dV integrated by a 4 × 4 Gauss rule on
    the mid-surface (exact: the integrand has degree ≤ 4 per direction) times h."""
    xc, yc = dom.coordinates[:2]
    geo = {g: subs[g] for g in dom.geometry}
    a, b, h = (float(sp.sympify(v).xreplace(geo)) for v in (dom.a, dom.b, energy.thickness_symbol.xreplace(subs)))
    k = float(sp.sympify(energy.shear_factor).xreplace(subs))

    def rows(xi: float, eta: float, along: int) -> np.ndarray:  # γ_(along)z of the 3N fields u = s_p e_c
        pt = {xc: sp.Rational(xi) * dom.a, yc: sp.Rational(eta) * dom.b}  # binary fractions: exact
        g = [[float(sp.sympify(gr).xreplace(pt).xreplace(geo)) for gr in row] for row in g0]
        out = np.zeros((N, 3))
        for p in range(N):
            out[p, along] += g[p][2]
            out[p, 2] += g[p][along]
        return out.reshape(3 * N)

    def lagrange(nodes, t):
        return np.array([np.prod([(t - nodes[j]) / (nodes[i] - nodes[j]) for j in range(len(nodes)) if j != i])
                         for i in range(len(nodes))])
    edge, across = (0.0, 0.5, 1.0), (0.0, 1.0)
    tied_xz = [[rows(xi, eta, 0) for xi in edge] for eta in across]  # γ_xz at (ξ_i, η_j)
    tied_yz = [[rows(xi, eta, 1) for eta in edge] for xi in across]  # γ_yz at (ξ_j, η_i)
    pg, wg = np.polynomial.legendre.leggauss(4)
    pg, wg = (pg + 1) / 2, wg / 2
    K = np.zeros((3 * N, 3 * N))
    for xi, wx in zip(pg, wg):
        for eta, wy in zip(pg, wg):
            lx, ly = lagrange(edge, xi), lagrange(across, eta)
            gxz = sum(ly[j] * lx[i] * tied_xz[j][i] for j in range(2) for i in range(3))
            lx, ly = lagrange(across, xi), lagrange(edge, eta)
            gyz = sum(lx[j] * ly[i] * tied_yz[j][i] for j in range(2) for i in range(3))
            K += wx * wy * (np.outer(gxz, gxz) + np.outer(gyz, gyz))
    return k * float(mu) * a * b * h * K


def _section_integral(dom, expr, geo: dict):
    """∫_A expr dA (times the thickness in 2-D) as a function of x, exact, at the geometry values."""
    return sp.expand(sp.sympify(dom.integrate_section(expr)).xreplace(geo))
