"""Plates in the runtime: meshes, edge conditions, loads, and the paper's Section 4.3 claims.

References: the conventional FEM plate on the same mesh (K_FEM,bend and M_FEM of the prototype,
assembled here independently of the ANCF runtime), π²(m² + n²) for the simply supported square,
Euler–Bernoulli and the elastica BVP for a ν = 0 strip, energy conservation for a plate pendulum.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import builders
from ancfgen.examples import references as ref
from ancfgen.generator.derive import derive
from ancfgen.generator.registry import builtin_specs
from ancfgen.generator.transform import transform
from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.eigen import natural_frequencies
from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_edge_load, add_plate_rectangle, support_edge
from ancfgen.runtime.static import solve_static

E, NU, H, RHO = 2.1e11, 0.3, 0.01, 7850.0
D = E * H**3 / (12 * (1 - NU**2))
PLATES = ["bfs_plate", "acm_plate", "clough_felippa_quad"]


def plate(element, n, edges="ssss", size=(1.0, 1.0), nu=NU, ny=None):
    return builders.plate(element, n, ny, size=size, edges=edges, E=E, nu=nu, h=H, rhoh=RHO * H)


def transverse_frequencies(system, modes, nodes=None):
    """Modes with out-of-plane motion: any z component, of r or of a slope (on a coarse grid a
    mode can vanish at every node and live in the slopes)."""
    zi = [g for g in range(system.n) if system.label(g).endswith(".z")]
    keep = [k for k in range(len(modes))
            if np.linalg.norm(modes.shapes[zi, k]) > 1e-6 * np.linalg.norm(modes.shapes[:, k])]
    return modes.omega[keep]


# ---------------------------------------------------------------- conventional FEM plate
def fem_plate_frequencies(element, mesh, system, n_modes):
    """The conventional plate (w-DOFs only) on the same mesh with the same transverse conditions:
    K_FEM,bend and M_FEM from the prototype's exact integrals, assembled here with numpy."""
    spec, _ = builtin_specs()[element]
    d = derive(transform(spec))
    a, b = mesh.width / mesh.nx, mesh.height / mesh.ny
    values = {"a": a, "b": b, "E": E, "nu": NU, "h": H, "rhoh": RHO * H}
    subs = {sym: values[sym.name] for sym in d.K_FEM["K_FEM"].free_symbols | d.M_FEM.free_symbols}
    K = np.array(d.K_FEM["K_FEM"].subs(subs).evalf(), dtype=float)
    M = np.array(d.M_FEM.subs(subs).evalf(), dtype=float)
    # FEM DOF numbering: (node, kind) → index; the ANCF transverse coordinate of the same DOF
    el = mesh.elements.element
    proto_dofs = el.manifest["prototype"]["dofs"]
    index, fem_of_ancf = {}, {}
    for e_nodes in mesh.elements.connectivity:
        for j, dd in enumerate(proto_dofs):
            key = (int(e_nodes[dd["node"]]), dd["ancf"])
            if key not in index:
                index[key] = len(index)
    n = len(index)
    Kg, Mg = np.zeros((n, n)), np.zeros((n, n))
    for e_nodes in mesh.elements.connectivity:
        idx = [index[(int(e_nodes[dd["node"]]), dd["ancf"])] for dd in proto_dofs]
        Kg[np.ix_(idx, idx)] += K
        Mg[np.ix_(idx, idx)] += M
    # the same constraints: a FEM DOF is fixed when the ANCF transverse (z) coordinate is fixed
    fixed = set(int(g) for g in system.fixed_idx)
    free = [i for (node, vec), i in sorted(index.items(), key=lambda kv: kv[1])
            if system.index(node, vec, 2) not in fixed]
    import scipy.linalg as sla
    w2 = sla.eigh(Kg[np.ix_(free, free)], Mg[np.ix_(free, free)], eigvals_only=True)
    return np.sqrt(w2[:n_modes])


@pytest.mark.parametrize("element", PLATES)
@pytest.mark.parametrize("edges", ["ssss", "cfff"])
def test_out_of_plane_frequencies_equal_the_fem_plate(element, edges):
    m, mesh = plate(element, 3, edges)
    s = m.build()
    nodes = [int(k) for k in mesh.grid.ravel()]
    ancf = transverse_frequencies(s, natural_frequencies(s, 40), nodes)[:6]
    fem = fem_plate_frequencies(element, mesh, s, 6)
    np.testing.assert_allclose(ancf, fem, rtol=1e-9)


def test_simply_supported_square_converges_to_pi2_m2_n2():
    """λ = ωa²√(ρh/D) → π²(m² + n²); BFS (conforming) converges from above at ≈ h⁴."""
    errs, ns = [], (2, 4, 8)
    for n in ns:
        m, mesh = plate("bfs_plate", n)
        s = m.build()
        w = transverse_frequencies(s, natural_frequencies(s, 6), [int(k) for k in mesh.grid.ravel()])
        lam = w[0] * math.sqrt(RHO * H / D)
        assert lam >= ref.ss_plate_lambda(1, 1) * (1 - 1e-12)  # conforming: an upper bound
        errs.append(lam / ref.ss_plate_lambda(1, 1) - 1)
        if n == 8:
            np.testing.assert_allclose(w[1:3] * math.sqrt(RHO * H / D), ref.ss_plate_lambda(1, 2), rtol=1e-3)
    rate = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert errs[-1] < 2e-5 and rate > 3.5


def test_acm_converges_too():
    errs = []
    for n in (4, 8):
        m, mesh = plate("acm_plate", n)
        s = m.build()
        w = transverse_frequencies(s, natural_frequencies(s, 4), [int(k) for k in mesh.grid.ravel()])
        errs.append(abs(w[0] * math.sqrt(RHO * H / D) / ref.ss_plate_lambda(1, 1) - 1))
    assert errs[1] < errs[0] / 3 and errs[1] < 2e-2


def test_uniform_pressure_centre_deflection_matches_navier():
    m, mesh = plate("bfs_plate", 8)
    q = 1.0
    m.add_distributed_load(mesh.elements, (0.0, 0.0, -q))
    s = m.build()
    r = solve_static(s)
    w = -r.q[s.index(mesh.node_at(0.5, 0.5), "r", 2)]
    assert w == pytest.approx(ref.ss_plate_center_deflection_uniform(q, 1.0, D), rel=1e-4)


# ---------------------------------------------------------------- plate strip = beam (ν = 0)
@pytest.mark.parametrize("element", PLATES)
def test_strip_with_nu_zero_reproduces_the_beam_small_deflection(element):
    L, b, P = 1.0, 0.1, 1e-3
    m, mesh = plate(element, 8, "cfff", size=(L, b), nu=0.0, ny=1)
    add_edge_load(m, mesh, "right", (0.0, 0.0, -P / b))
    s = m.build()
    r = solve_static(s)
    EI = E * H**3 / 12 * b
    for node in mesh.edge("right"):
        assert -r.q[s.index(node, "r", 2)] == pytest.approx(ref.eb_cantilever_tip_load(P, L, EI), rel=1e-6)


@pytest.mark.parametrize("element", ["bfs_plate", "clough_felippa_quad"])
def test_strip_with_nu_zero_large_deflection_matches_the_elastica(element):
    """PL²/EI = 2 tip load on a ν = 0 strip of C¹ plates vs the extensible elastica of the same strip.
    The plate's curvature n·r_xx is λ² times the beam's |r'×r''|/|r'|³ (λ = |r_x|), an O(P/EA) effect."""
    L, b, k = 1.0, 0.1, 2.0
    EI = E * H**3 / 12 * b
    P = k * EI / L**2
    m, mesh = plate(element, 16, "cfff", size=(L, b), nu=0.0, ny=1)
    add_edge_load(m, mesh, "right", (0.0, 0.0, -P / b))
    s = m.build()
    r = solve_static(s, load_steps=4)
    x, z = ref.elastica_tip_load_extensible(k, E * H * b * L**2 / EI)
    tip = mesh.edge("right")[0]
    assert -r.q[s.index(tip, "r", 2)] / L == pytest.approx(z, rel=2e-4)
    assert r.q[s.index(tip, "r", 0)] / L == pytest.approx(x, rel=2e-4)


# ---------------------------------------------------------------- dynamics
def test_plate_pendulum_from_a_corner_conserves_energy_to_second_order():
    """A square plate hinged at one corner, released flat under gravity (−z), 0.2 s."""
    drifts = []
    for h in (4e-3, 2e-3):
        m = Model(3)
        mesh = add_plate_rectangle(m, "acm_plate", 2, 2, 0.3, 0.3, E=2e8, nu=0.3, h=0.005, rhoh=1000 * 0.005)
        m.pin(int(mesh.grid[0, 0]))
        m.add_gravity((0.0, 0.0, -9.81))
        s = m.build()
        r = integrate(s, 0.2, h, rho_inf=1.0, newton="full")
        assert r.kinetic[-1] > 0.1 * abs(r.gravity[-1])  # it really swings
        drifts.append(r.energy_drift() / max(r.kinetic.max(), 1e-30))
    assert drifts[1] < drifts[0] / 3


# ---------------------------------------------------------------- bad input
def test_plate_bad_input():
    with pytest.raises(ModelError, match="zero area"):
        plate("bfs_plate", 2, size=(1.0, 0.0))
    with pytest.raises(ModelError, match="not a plate element"):
        add_plate_rectangle(Model(3), "spatial_cable", 2, 2, 1.0, 1.0, EA=1.0, EI=1.0, rhoA=1.0)
    m, mesh = plate("bfs_plate", 2, "ffff")
    with pytest.raises(ModelError, match="unknown plate edge"):
        support_edge(m, mesh, "diagonal")
    with pytest.raises(ModelError, match="Poisson"):
        add_plate_rectangle(Model(3), "bfs_plate", 1, 1, 1.0, 1.0, E=E, nu=0.5, h=H, rhoh=1.0)
    # inconsistent edge conditions: a prescribed deflection on a clamped edge
    m, mesh = plate("bfs_plate", 2, "cfff")
    with pytest.raises(ModelError, match="prescribed twice"):
        m.fix(mesh.edge("left")[0], "r", [2], value=0.01)
        m.build()


def test_non_rectangular_element_is_refused():
    m = Model(3)
    vec = dict(r_x=(1.0, 0.0, 0.0), r_y=(0.0, 1.0, 0.0), r_xy=(0.0, 0.0, 0.0))
    corners = [(0, 0), (1, 0), (1.2, 1), (0.2, 1)]  # a parallelogram
    nodes = [m.add_node(r=(x, y, 0.0), **vec) for x, y in corners]
    with pytest.raises(ModelError, match="not a rectangle"):
        m.add_elements("bfs_plate", [nodes], E=E, nu=NU, h=H, rhoh=1.0)
    with pytest.raises(ModelError, match="sides"):
        m2 = Model(3)
        nodes = [m2.add_node(r=(x, y, 0.0), **vec) for x, y in [(0, 0), (1, 0), (1, 1), (0, 1)]]
        m2.add_elements("bfs_plate", [nodes], a=2.0, E=E, nu=NU, h=H, rhoh=1.0)
