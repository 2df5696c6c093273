"""Hermite cubic beam → ANCF beam and cable with Exudyn's formulation (Gerstmayr–Irschik 2008).

Same prototype, transform and quadrature as ``hermite_beam`` (5 Gauss points for the axial
term, 3 for bending: the rule of Exudyn's ``ObjectANCFCable2D``/``ObjectANCFCable`` with
``useReducedOrderIntegration = 0``, "Gauss order 9 / order 5"), but the energy of those elements:

- axial strain ε = |r'| − 1 (instead of the Green strain ½(r'·r' − 1));
- material curvature κ = e3·(r'×r'')/|r'|² in the plane (instead of /|r'|³), and
  κ = |r'×r''|/|r'|² in space, a magnitude-type term like the paper's cable (Exudyn's
  ANCFCable uses the vector (r'×r'')/|r'|², which gives the same energy for a straight
  reference).

So ``planar_beam_gi`` and Exudyn's ANCFCable2D discretise the same continuum energy with the
same shape functions and points: equal meshes give equal equilibria (to solver tolerance).
At the straight reference the Jacobian equals ``planar_beam``'s (K_FEM, K_axial): small
deflections and frequencies are the same; finite strains differ by O(ε).
"""
from ancfgen.generator.energy import beam_energy
from ancfgen.generator.library.hermite_beam import PROTOTYPE
from ancfgen.generator.transform import ElementSpec

ELEMENTS = [
    ElementSpec("planar_beam_gi", PROTOTYPE, beam_energy(2, strain="stretch", curvature="material"),
                description="planar ANCF beam with Exudyn's ANCFCable2D energy: ε = |r'| − 1, "
                            "κ = e3·(r'×r'')/|r'|² (Gerstmayr–Irschik 2008), 8 DOF"),
    ElementSpec("spatial_cable_gi", PROTOTYPE, beam_energy(3, strain="stretch", curvature="material"),
                description="spatial ANCF cable with ε = |r'| − 1 and κ = |r'×r''|/|r'|² (as Exudyn's ANCFCable "
                            "for straight references), 12 DOF, no torsion"),
]
