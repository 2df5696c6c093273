"""Hermite cubic beam (4 DOF) → planar ANCF beam (8 DOF) and spatial ANCF cable (12 DOF).

Prototype: ξ = x/L, u = (w1, w1', w2, w2') with ' = d/dx (slopes, not angles);
s1 = 1 − 3ξ² + 2ξ³, s2 = L(ξ − 2ξ² + ξ³), s3 = 3ξ² − 2ξ³, s4 = L(ξ³ − ξ²).
ANCF: q = [r1, r1', r2, r2'] (the paper's eq. 10), energy of eq. 31–33.
"""

from ancfgen.generator.domain import Interval, x
from ancfgen.generator.energy import beam_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec

domain = Interval()
L = domain.L
xi = x / L

PROTOTYPE = Prototype(
    name="hermite_beam",
    domain=domain,
    nodes=[{x: 0}, {x: L}],
    dofs=[Dof(0, "w"), Dof(0, "w_x"), Dof(1, "w"), Dof(1, "w_x")],
    shape_functions=[1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, L * (xi**3 - xi**2)],
    description="Hermite cubic Euler–Bernoulli beam: (w, w') at both ends",
    reference="Przemieniecki, Theory of Matrix Structural Analysis (1968); the paper's eq. (9)–(10)",
)

ELEMENTS = [
    ElementSpec("planar_beam", PROTOTYPE, beam_energy(2),
                description="planar ANCF beam (Gerstmayr–Shabana cable element, 8 DOF)"),
    ElementSpec("spatial_cable", PROTOTYPE, beam_energy(3),
                description="spatial ANCF cable (12 DOF), no torsion"),
]
