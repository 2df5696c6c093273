"""Bogner–Fox–Schmit rectangle (16 DOF) → Kirchhoff ANCF thin plate (48 DOF; Dmitrochenko & Pogorelov 2003).

Prototype: rectangle 0 ≤ x ≤ a, 0 ≤ y ≤ b, ξ = x/a, η = y/b; nodes (0,0), (a,0), (a,b), (0,b), each
with (w, w_x, w_y, w_xy) in slope form. 1D Hermite cubics of length h in t ∈ [0, 1]:
H0 = 1 − 3t² + 2t³, H1 = h(t − 2t² + t³), H2 = 3t² − 2t³, H3 = h(t³ − t²); a node uses (H0, H1) where
its coordinate is 0 and (H2, H3) where it is 1, and its four functions are Hv(ξ)Hv(η) → w,
Hs(ξ)Hv(η) → w_x, Hv(ξ)Hs(η) → w_y, Hs(ξ)Hs(η) → w_xy. The space is the full bicubic one
{x^i y^j : 0 ≤ i, j ≤ 3}; C¹-conforming on rectangular meshes.

ANCF: per node [r, r_x, r_y, r_xy] (12 coordinates), q node-major; energy ``plate_energy``.
Elements: ``bfs_plate`` (exact curvature n·r_ij) and ``bfs_plate_linear`` (the paper's
K_ANC,lin: bending linearised to constant K_FEM,bend ⊗ I). Kernel parameters: a, b, E, nu, h, rhoh.
"""
from ancfgen.generator.domain import Rectangle, x, y
from ancfgen.generator.energy import plate_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

domain = Rectangle()
a, b = domain.a, domain.b


def hermite(t, length):
    """(value at 0, slope at 0, value at 1, slope at 1) cubics in t ∈ [0, 1], slopes per unit length."""
    return (1 - 3 * t**2 + 2 * t**3, length * (t - 2 * t**2 + t**3), 3 * t**2 - 2 * t**3, length * (t**3 - t**2))


Hx, Hy = hermite(x / a, a), hermite(y / b, b)
CORNERS = [(0, 0), (1, 0), (1, 1), (0, 1)]  # (ξ, η) of nodes 1..4, counter-clockwise

nodes, dofs, shapes = [], [], []
for k, (i, j) in enumerate(CORNERS):
    nodes.append({x: a * i, y: b * j})
    vx, sx = Hx[2 * i], Hx[2 * i + 1]  # value / slope functions in x for this node
    vy, sy = Hy[2 * j], Hy[2 * j + 1]
    for kind, f in (("w", vx * vy), ("w_x", sx * vy), ("w_y", vx * sy), ("w_xy", sx * sy)):
        dofs.append(Dof(k, kind))
        shapes.append(f)

PROTOTYPE = Prototype(
    name="bfs_rectangle",
    domain=domain,
    nodes=nodes,
    dofs=dofs,
    shape_functions=shapes,
    description="Bogner–Fox–Schmit bicubic Hermite rectangle: (w, w_x, w_y, w_xy) at the four corners",
    reference="Bogner, Fox, Schmit (1965), Proc. Conf. Matrix Methods in Structural Mechanics; "
              "ANCF plate: Dmitrochenko & Pogorelov, Multibody System Dynamics 10 (2003) 17–43",
)

ELEMENTS = [
    ElementSpec("bfs_plate", PROTOTYPE, plate_energy(bending="exact"),
                description="Kirchhoff ANCF thin plate from the BFS rectangle (48 DOF), exact curvature n·r_ij"),
    ElementSpec("bfs_plate_linear", PROTOTYPE, plate_energy(bending="linear"),
                description="Kirchhoff ANCF thin plate from the BFS rectangle (48 DOF), linearised bending "
                            "(constant K_FEM,bend ⊗ I, the paper's K_ANC,lin)"),
]
