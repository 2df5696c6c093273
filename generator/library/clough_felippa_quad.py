"""Clough–Felippa quadrilateral (12 DOF) → Kirchhoff ANCF thin quadrilateral (36 DOF; Schwab,
Gerstmayr & Meijaard 2007).

Prototype (Clough & Felippa 1968; references in docs/elements.md), built by the composite pipeline
(generator/composite.py) on the rectangle 0 ≤ x ≤ a, 0 ≤ y ≤ b:
- four cubic sub-triangles meeting at the interior point, here the intersection of the diagonals
  (the centre): w = Σ_t χ_t p_t(x, y), p_t a complete cubic (4 × 10 = 40 coefficients);
- C⁰ and C¹ continuity across the four interior edges and a linear normal slope along each outer
  edge, imposed as linear constraints on the coefficients (rank 28);
- DOFs (w, w_x, w_y) at the four corners, in the corner order of the other rectangles.

Elimination of the interior coordinates. With the interior point at the diagonal intersection the
constraints leave exactly twelve parameters, so the interior coordinates (the centre's w, w_x, w_y and
the slopes across the interior edges of the assembled sub-triangles) are eliminated by the C¹
constraints themselves: T is unique, purely kinematic, and independent of ν and of the side lengths
(the basis in ξ = x/a, η = y/b is the same for every rectangle; the slope functions carry a, b). No
static condensation is needed, and so none of its pitfalls for ANCF (a T that depends on ν and the
aspect ratio and acts as a kinematic constraint on large motions). ``c1_basis`` would condense
∫(Δw)² dA — ν-independent — if a split left interior parameters (e.g. an off-centre interior point
with Clough–Tocher sub-triangles), and says so in ``ELIMINATION``.

The result is C¹ across element edges (w cubic and ∂w/∂n linear along each edge, both fixed by the
edge's two corners), complete to degree 2 (x²y and xy² have quadratic normal slopes on some edge and
are excluded). On rectangles this is the space of the reduced Fraeijs de Veubeke quadrilateral (C¹
cubics on the diagonal split with linear normal slopes); it is not compared here with a published
stiffness matrix — tests/generator/library/test_clough_felippa.py checks the defining properties directly.

ANCF: per corner [r, r_x, r_y] (9 coordinates, as acm_plate), q node-major; energy ``plate_energy``
(Green membrane strains, exact curvature n·r_ij). Quadrature per sub-triangle: membrane degree 4
(6 points each, 24 points: the linearised membrane stiffness has a degree-4 integrand and is exact;
the full Green-strain term is reduced-integrated), bending degree 2 (3 points each, 12 points: w_,ij
is linear on each piece, so K_FEM,bend is exact). Kernel parameters: a, b, E, nu, h, rhoh.
"""
from ancfgen.generator.composite import CORNERS, CompositeRectangle, c1_basis
from ancfgen.generator.domain import x, y
from ancfgen.generator.energy import plate_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

domain = CompositeRectangle()
a, b = domain.a, domain.b
BASIS = c1_basis(domain, degree=3, normal_slope_degree=1)
ELIMINATION = BASIS.elimination

PROTOTYPE = Prototype(
    name="clough_felippa_quad",
    domain=domain,
    nodes=[{x: a * cx, y: b * cy} for cx, cy in CORNERS],
    dofs=[Dof(c, kind) for c, kind in BASIS.dofs],
    shape_functions=BASIS.shape_functions,
    description="Clough–Felippa quadrilateral: four C¹-joined cubic sub-triangles (diagonal split), linear normal "
                "slope on the outer edges, (w, w_x, w_y) at the four corners",
    reference="Clough & Felippa, Proc. 2nd Conf. Matrix Methods in Struct. Mech., AFFDL-TR-68-150 (1968); "
              "ANCF: Schwab, Gerstmayr & Meijaard, DETC2007-34754",
    completeness=2,
)

ELEMENTS = [
    ElementSpec("clough_felippa_quad", PROTOTYPE, plate_energy(bending="exact", membrane_order=4, bending_order=2),
                description="Kirchhoff ANCF thin quadrilateral from the Clough–Felippa composite element (36 DOF), "
                            "exact curvature n·r_ij"),
]
