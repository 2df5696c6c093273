"""Quintic Hermite beam (C²: w, w', w'' at both ends) → 12-DOF planar / 18-DOF spatial ANCF beam.

A prototype definition file for ``ancfgen generate``, explained part by part in
docs/custom_prototype.md. It is plain Python that builds ``ELEMENTS``, a list of ElementSpec, the
same way the built-in definitions in ancfgen/generator/library/ do.
"""
from ancfgen.generator.domain import Interval, x
from ancfgen.generator.energy import beam_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

# 1. The reference domain 0 ≤ x ≤ L; its length L becomes the kernels' first parameter.
domain = Interval()
L = domain.L
t = x / L  # ξ ∈ [0, 1]

# 2. Shape functions in the material coordinate x: the quintic Hermite polynomials of ξ, the slope
#    and curvature functions scaled by L and L² so that they interpolate d/dx and d²/dx².
s = [
    1 - 10 * t**3 + 15 * t**4 - 6 * t**5,            # w   at node 1
    L * (t - 6 * t**3 + 8 * t**4 - 3 * t**5),        # w'  at node 1
    L**2 * (t**2 - 3 * t**3 + 3 * t**4 - t**5) / 2,  # w'' at node 1
    10 * t**3 - 15 * t**4 + 6 * t**5,                # w   at node 2
    L * (-4 * t**3 + 7 * t**4 - 3 * t**5),           # w'  at node 2
    L**2 * (t**3 - 2 * t**4 + t**5) / 2,             # w'' at node 2
]

# 3. The prototype: node positions, one DOF functional per shape function (same order), and the
#    complete polynomial degree of span(s) that `ancfgen check` should find.
PROTOTYPE = Prototype(
    name="quintic_hermite",
    domain=domain,
    nodes=[{x: 0}, {x: L}],
    dofs=[Dof(0, "w"), Dof(0, "w_x"), Dof(0, "w_xx"),
          Dof(1, "w"), Dof(1, "w_x"), Dof(1, "w_xx")],
    shape_functions=s,
    description="quintic Hermite C2 beam: (w, w', w'') at both ends",
    reference="Hermite interpolation, e.g. Zienkiewicz, Taylor & Zhu, The Finite Element Method, vol. 1",
    completeness=5,
)

# 4. Quadrature: w'' is cubic, so the linearised bending integrand w''² has degree 6 and needs 4
#    Gauss points (exact to degree 7); w'² has degree 8 and needs 5 (exact to degree 9).
QUADRATURE = {"axial": 5, "bending": 4}

# 5. The elements: the same prototype with the paper's beam energy in the plane (m = 2) and in
#    space (m = 3).
ELEMENTS = [
    ElementSpec("quintic_beam", PROTOTYPE, beam_energy(2), quadrature=QUADRATURE,
                description="planar ANCF beam from the quintic Hermite prototype (12 DOF, C2)"),
    ElementSpec("quintic_cable", PROTOTYPE, beam_energy(3), quadrature=QUADRATURE,
                description="spatial ANCF cable from the quintic Hermite prototype (18 DOF, C2, no torsion)"),
]
