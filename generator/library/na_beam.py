"""Narayanaswami–Adelman shear beam (4 DOF) → planar shear-deformable ANCF beam with a director (8 DOF).

Prototype (Narayanaswami & Adelman 1974): ξ = x/L, u = (w1, ψ1, w2, ψ2) with ψ the rotation of the
cross-section (not w'), Φ = 12 EI/(κGA L²), and two interpolated fields, w = Σ N_i u_i and
ψ = Σ M_i u_i:

    N1 = [1 − 3ξ² + 2ξ³ + Φ(1 − ξ)]/(1 + Φ)     M1 = 6(ξ² − ξ)/(L(1 + Φ))
    N2 = L[ξ − 2ξ² + ξ³ + (Φ/2)(ξ − ξ²)]/(1 + Φ) M2 = [1 − 4ξ + 3ξ² + Φ(1 − ξ)]/(1 + Φ)
    N3 = [3ξ² − 2ξ³ + Φξ]/(1 + Φ)                M3 = −M1
    N4 = L[−ξ² + ξ³ − (Φ/2)(ξ − ξ²)]/(1 + Φ)     M4 = [−2ξ + 3ξ² + Φξ]/(1 + Φ)

Interpolation conditions actually satisfied (checked symbolically by Prototype.validate and by
``ancfgen check``): N_j(node) = δ_ij at the w-DOFs and M_j(node) = δ_ij at the ψ-DOFs (N_j' at a node
is not δ: ψ is not w'). The shear strain w' − ψ is constant in the element; ∫ EI ψ'² + κGA (w' − ψ)²
gives the exact Timoshenko stiffness, Φ → 0 the Hermite (Euler–Bernoulli) element.

ANCF (after Mikkola, Dmitrochenko & Matikainen 2009): q = [r1, d1, r2, d2], r = (N ⊗ I) q,
d = (M ⊗ I) q, where the director d is the normal of the cross-section (d = (cos ψ, sin ψ) for a
cross-section rotated by ψ, the unit tangent r' when there is no shear), so δd_y = δψ at the straight
reference and the transform keeps "FEM DOF → same kind of vector": w → r, ψ → d. Energy:
``energy.shear_beam_energy`` (Reissner's strains ε = r'·d̂ − 1, γ = e3·(d̂ × r'), κ = e3·(d × d')/|d|²).

Φ is a generator parameter (Prototype.parameters), fixed in the generated kernels: each Φ is its own
element. The built-in ``na_beam`` has Φ = 1/2 (a thick element, L ≈ 2.5 h for a rectangular steel
section: Φ = 12EI/(κGAL²) = 3.12 (h/L)² with κ = 5/6, ν = 0.3). The kernels are exact for Timoshenko
beams when the section data satisfy Φ = 12 EI/(kGA L²) with the element length L; with other data
they are a consistent (convergent) shear-deformable element, exact only at that ratio. Another Φ
(``phi_for(EI, kGA, L)`` gives the Φ of a section and element length):

    from ancfgen.generator.library.na_beam import generate_element, phi_for
    from ancfgen.runtime.element import Element
    el = Element(generate_element(phi_for(EI, kGA, L), "my_elements"))   # → my_elements/na_beam_phi…

(≈ 1 s, then compiled through the kernel cache; ``ancfgen check my_elements/na_beam_phi…`` works on
it), or put ``ELEMENTS = [na_beam_spec(0.125)]`` in a definition file and run
``ancfgen generate that_file.py --out my_elements``. Φ = 0 gives d = r' identically: zero shear strain, and the element is the planar
Hermite beam with the material strains ε = |r'| − 1, κ = e3·(r'×r'')/|r'|² (same linearisation as
``planar_beam``).
"""
import sympy as sp

from ancfgen.generator.domain import Interval, x
from ancfgen.generator.energy import shear_beam_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

BUILTIN_PHI = 0.5

domain = Interval()
L = domain.L
xi = x / L
Phi = sp.Symbol("Phi")  # a generator parameter: plain Symbol, as Prototype.parameters names it

N = [(1 - 3 * xi**2 + 2 * xi**3 + Phi * (1 - xi)) / (1 + Phi),
     L * (xi - 2 * xi**2 + xi**3 + Phi / 2 * (xi - xi**2)) / (1 + Phi),
     (3 * xi**2 - 2 * xi**3 + Phi * xi) / (1 + Phi),
     L * (-xi**2 + xi**3 - Phi / 2 * (xi - xi**2)) / (1 + Phi)]
M1 = 6 * (xi**2 - xi) / (L * (1 + Phi))
M = [M1,
     (1 - 4 * xi + 3 * xi**2 + Phi * (1 - xi)) / (1 + Phi),
     -M1,
     (-2 * xi + 3 * xi**2 + Phi * xi) / (1 + Phi)]


def phi_for(EI: float, kGA: float, L: float) -> float:
    """Φ = 12 EI/(κGA L²) of a section and element length: the value the element must be generated with."""
    return 12.0 * EI / (kGA * L**2)


def prototype(phi: float) -> Prototype:
    """The Narayanaswami–Adelman prototype with shear parameter Φ = ``phi`` (a generator parameter)."""
    return Prototype(
        name="na_beam",
        domain=domain,
        nodes=[{x: 0}, {x: L}],
        dofs=[Dof(0, "w"), Dof(0, "psi"), Dof(1, "w"), Dof(1, "psi")],
        shape_functions=list(N),
        fields={"psi": list(M)},
        description="Narayanaswami–Adelman shear (Timoshenko) beam: (w, ψ) at both ends, w = N u, ψ = M u, "
                    "Φ = 12EI/(κGAL²)",
        reference="Narayanaswami & Adelman, AIAA J. 12(11) 1974; ANCF: Mikkola, Dmitrochenko & Matikainen, "
                  "J. Comput. Nonlinear Dyn. 4(1) 011004, 2009",
        parameters={"Phi": phi},
        completeness=2,  # quadratic shear-free states (ψ = w') exactly; a cubic w comes with shear
    )


def element_name(phi: float) -> str:
    """``na_beam`` for the built-in Φ, else e.g. ``na_beam_phi0p125`` (Φ = 0.125)."""
    if float(phi) == BUILTIN_PHI:
        return "na_beam"
    text = repr(float(phi))
    text = text[:-2] if text.endswith(".0") else text
    return "na_beam_phi" + text.replace(".", "p").replace("-", "m").replace("+", "")


def na_beam_spec(phi: float, name: str | None = None, **energy_options) -> ElementSpec:
    """The 8-DOF planar ANCF shear beam generated with Φ = ``phi`` (``energy_options``: quadrature
    orders of ``shear_beam_energy``)."""
    if isinstance(phi, bool) or not isinstance(phi, (int, float)) or not phi >= 0 or phi == float("inf"):
        raise ValueError(f"Φ = {phi!r} must be a finite number ≥ 0")
    return ElementSpec(name or element_name(phi), prototype(phi), shear_beam_energy(2, **energy_options),
                       description=f"planar ANCF shear beam with a cross-section director (8 DOF), "
                                   f"Narayanaswami–Adelman Φ = {float(phi)!r}")


ELEMENTS = [na_beam_spec(BUILTIN_PHI)]


def generate_element(phi: float, out_root, name: str | None = None, **energy_options):
    """Generate the element for Φ = ``phi`` into ``out_root`` (unless a folder with the same spec hash
    is already there) and return its folder; load it with ``ancfgen.runtime.element.Element(folder)``.

    Besides the element folder, a two-line definition file ``<name>.py`` is written into ``out_root``
    and named in the manifest, so ``ancfgen check <folder>`` (and ``ancfgen generate <name>.py``) find
    the definition next to the folder, as for any user element."""
    import json
    from pathlib import Path

    from ancfgen.generator.pipeline import generate, write
    from ancfgen.generator.transform import transform

    spec = na_beam_spec(phi, name, **energy_options)
    out_root = Path(out_root)
    folder = out_root / spec.name
    try:
        same = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))["spec_hash"] == transform(spec).spec.hash()
    except (OSError, ValueError, KeyError):
        same = False
    if not same:
        if spec.name == "na_beam":  # the built-in itself
            source = __name__
        else:
            source = f"{spec.name}.py"
            out_root.mkdir(parents=True, exist_ok=True)
            opts = "".join(f", {k}={v!r}" for k, v in sorted(energy_options.items()))
            (out_root / source).write_text(
                f'"""Definition of {spec.name}: the Narayanaswami–Adelman ANCF beam with Φ = {float(phi)!r} '
                f'(written by na_beam.generate_element)."""\n'
                "from ancfgen.generator.library.na_beam import na_beam_spec\n\n"
                f"ELEMENTS = [na_beam_spec({float(phi)!r}, name={spec.name!r}{opts})]\n", encoding="utf-8")
        folder = write(generate(spec, source), out_root)
    return folder
