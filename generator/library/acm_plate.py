"""Melosh / ACM 12-term rectangle → Kirchhoff ANCF thin plate (36 DOF; Dufva & Shabana 2005).

Prototype: polynomial space {1, x, y, x², xy, y², x³, x²y, xy², y³, x³y, xy³}; per corner (w, w_x, w_y)
in slope form. The textbook functions use natural coordinates ξ̃, η̃ ∈ [−1, 1] and HALF side lengths
(here a/2, b/2 of the full sides a, b of the Rectangle domain): corner i at (ξ_i, η_i), ξ0 = ξ̃ξ_i,
η0 = η̃η_i,
    N_w,i  = (1/8)(1 + ξ0)(1 + η0)(2 + ξ0 + η0 − ξ̃² − η̃²),
    N_wx,i = (a/2)/8 · ξ_i (1 + ξ0)²(ξ0 − 1)(1 + η0),
    N_wy,i = (b/2)/8 · η_i (1 + η0)²(η0 − 1)(1 + ξ0),
with ξ̃ = 2x/a − 1, η̃ = 2y/b − 1 (so ∂/∂x = (2/a)∂/∂ξ̃ and the slope functions carry a/2, b/2).
C⁰-conforming, normal slope non-conforming, passes the patch test on rectangles.

ANCF: per node [r, r_x, r_y] (9 coordinates), q node-major; energy ``plate_energy`` with 3 × 3
bending points (exact for K_FEM,bend of this space, see plate_energy). Elements: ``acm_plate``
(exact curvature) and ``acm_plate_linear`` (constant K_FEM,bend ⊗ I). Parameters: a, b, E, nu, h, rhoh.
"""
from ancfgen.generator.domain import Rectangle, x, y
from ancfgen.generator.energy import plate_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

domain = Rectangle()
a, b = domain.a, domain.b
xin, etan = 2 * x / a - 1, 2 * y / b - 1  # natural coordinates in [−1, 1]
ha, hb = a / 2, b / 2  # half side lengths
CORNERS = [(-1, -1), (1, -1), (1, 1), (-1, 1)]  # (ξ_i, η_i) of nodes 1..4: (0,0), (a,0), (a,b), (0,b)

nodes, dofs, shapes = [], [], []
for k, (xi_i, eta_i) in enumerate(CORNERS):
    nodes.append({x: a * (1 + xi_i) / 2, y: b * (1 + eta_i) / 2})
    x0, y0 = xin * xi_i, etan * eta_i
    shapes += [
        (1 + x0) * (1 + y0) * (2 + x0 + y0 - xin**2 - etan**2) / 8,
        ha / 8 * xi_i * (1 + x0)**2 * (x0 - 1) * (1 + y0),
        hb / 8 * eta_i * (1 + y0)**2 * (y0 - 1) * (1 + x0),
    ]
    dofs += [Dof(k, "w"), Dof(k, "w_x"), Dof(k, "w_y")]

PROTOTYPE = Prototype(
    name="acm_rectangle",
    domain=domain,
    nodes=nodes,
    dofs=dofs,
    shape_functions=shapes,
    description="Melosh / Adini–Clough–Melosh 12-term rectangle: (w, w_x, w_y) at the four corners",
    reference="Melosh (1963), J. Aerospace Sci. 30; Adini & Clough (1961); "
              "ANCF plate: Dufva & Shabana, Proc. IMechE K 219 (2005) 345–355",
)

ELEMENTS = [
    ElementSpec("acm_plate", PROTOTYPE, plate_energy(bending="exact", bending_order=3),
                description="Kirchhoff ANCF thin plate from the ACM rectangle (36 DOF), exact curvature n·r_ij"),
    ElementSpec("acm_plate_linear", PROTOTYPE, plate_energy(bending="linear", bending_order=3),
                description="Kirchhoff ANCF thin plate from the ACM rectangle (36 DOF), linearised bending "
                            "(constant K_FEM,bend ⊗ I)"),
]
