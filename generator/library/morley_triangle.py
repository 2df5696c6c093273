"""Morley triangle (6 DOF) → Kirchhoff ANCF thin triangle (18 DOF; Dmitrochenko & Mikkola 2008).

Prototype (Morley 1968; references in docs/elements.md): the complete quadratic on the ``Triangle`` domain, with
w at the three vertices (nodes 1–3) and the normal slope ∂w/∂n at the three edge midpoints
(nodes 4–6; node 3 + i lies on edge i, the edge opposite vertex i, between vertices j and k).
(i, j, k) cyclic, b_i = y_j − y_k, c_i = x_k − x_j, l_i = √(b_i² + c_i²), Δ = 2A, unit outward
normal n_i = −(b_i, c_i)/l_i, height h_i = Δ/l_i:

    φ_v,i = L_i² + Σ_{m≠i} (n_i·n_m)(l_i/l_m) L_m(L_m − 1),   (n_i·n_m)(l_i/l_m) = (b_i b_m + c_i c_m)/l_m²
          (l_m² is the constant lsq_m = b_m² + c_m²),
    φ_e,i = h_i L_i(L_i − 1) / σ_i.

Edge orientation. The mid-side DOF of edge i is the slope along σ_i n_i, where the kernel parameters
σ1, σ2, σ3 ∈ {+1, −1} (``Triangle(signs=...)``) make it the slope along a GLOBALLY oriented normal of
that edge: σ_i = +1 when the element's outward normal n_i agrees with the global normal of the edge,
−1 otherwise (the runtime, runtime/trimesh.py, takes the normal obtained by rotating the edge
direction from its lower- to its higher-numbered global vertex by −90°). Its shape function is
φ_e,i/σ_i (= σ_i φ_e,i for σ_i = ±1; written as a quotient so that the Kronecker property holds for
every σ_i ≠ 0). Two elements sharing an edge therefore share the same coordinate r_n = ∂r/∂n_global:
no sign flip in assembly. The mid-side nodes are nodes of their own and carry only r_n.

w (hence r) is continuous only at the vertices, with a non-zero mean jump along edges: the membrane
part of the ANCF element is non-conforming (tests/generator/library/test_triangles.py measures what this does);
curvature is constant per element. ANCF: q = [r1, r2, r3, r_n4, r_n5, r_n6] (18 coordinates); energy
``plate_energy``; quadrature: membrane degree 4 (6 points: the Green strains are quadratic, so the
membrane energy is integrated exactly), bending degree 2 (3 points; K_FEM,bend has a constant
integrand). Kernel parameters: x1, y1, x2, y2, x3, y3, sigma1, sigma2, sigma3, E, nu, h, rhoh.
"""
import sympy as sp

from ancfgen.generator.domain import L1, L2, L3, Triangle, x, y
from ancfgen.generator.energy import plate_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

SIGNS = sp.symbols("sigma1 sigma2 sigma3", real=True)
domain = Triangle(signs=SIGNS)
b, c, D, l, lsq = domain.b, domain.c, domain.D, domain.l, domain.lsq
L = (L1, L2, L3)
CYCLIC = ((0, 1, 2), (1, 2, 0), (2, 0, 1))

nodes, dofs, shapes = [], [], []
for i in range(3):
    xi, yi = domain.X[i]
    nodes.append({x: xi, y: yi})
    dofs.append(Dof(i, "w"))
    shapes.append(L[i] ** 2 + sum((b[i] * b[m] + c[i] * c[m]) / lsq[m] * L[m] * (L[m] - 1)
                                  for m in range(3) if m != i))
for i, j, k in CYCLIC:
    (xj, yj), (xk, yk) = domain.X[j], domain.X[k]
    nodes.append({x: (xj + xk) / 2, y: (yj + yk) / 2})
    length = domain.values[l[i]]  # √(b_i² + c_i²) in the vertex coordinates
    normal = (-SIGNS[i] * domain.values[b[i]] / length, -SIGNS[i] * domain.values[c[i]] / length)
    dofs.append(Dof(3 + i, "w_n", normal=normal))
    shapes.append(D / l[i] * L[i] * (L[i] - 1) / SIGNS[i])

PROTOTYPE = Prototype(
    name="morley_triangle",
    domain=domain,
    nodes=nodes,
    dofs=dofs,
    shape_functions=shapes,
    description="Morley 6-DOF triangle: w at the vertices, the normal slope along a globally oriented edge "
                "normal (σ_i n_i) at the edge midpoints",
    reference="Morley, Aeronaut. Q. 19 (1968) 149–169; ANCF triangle: Dmitrochenko & Mikkola, Proc. IMechE K 222 (2008)",
    completeness=2,
)

ELEMENTS = [
    ElementSpec("morley_triangle", PROTOTYPE, plate_energy(bending="exact", membrane_order=4, bending_order=2),
                description="Kirchhoff ANCF thin triangle from the Morley element (18 DOF), exact curvature n·r_ij"),
]
