"""The co-rotated modified-Newton iteration matrix of the native engine (refresh='corotated',
runtime/engines/native/c/loops.c: rot_save … rot_apply; runtime/engines/native/engine.py: _Context.rotation_tables).

The converged answer does not depend on the iteration matrix, only the convergence speed does:
every policy must give the trajectory of full Newton (and of the Python engine) to the solver
tolerance, and on a rigidly rotating beam of short elements the co-rotated matrix must need
fewer iterations than the plain stale one.
"""
from __future__ import annotations

import numpy as np
import pytest

import builders
from ancfgen.runtime import native
from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.mesh import add_beam_line
from ancfgen.runtime.model import Model

PEND = dict(E=0.7e6, A=0.0018, I=1.215e-8, rho=5540.0)  # the flexible pendulum of the benchmarks
STRIP = dict(E=2.1e11, A=1e-4, I=1e-4 / 12 * 1e-4, rho=7850.0)  # steel strip 10 × 10 mm
L = 1.2

pytestmark = pytest.mark.skipif(not native.available(), reason="native engine unavailable")


def pendulum(n: int, element: str = "planar_beam"):
    m, beam = builders.pendulum(n, L=L, element=element, **PEND)
    s = m.build()
    return s, [s.index(beam.last, "r", 0), s.index(beam.last, "r", 1)]


def spinning_beam(n: int, omega: float):
    """A free steel strip (no supports, no gravity) spinning about its centre at ω: v = ω × (r − c)
    for the positions and v = ω × r_x for the slopes (a rigid rotation, up to a centrifugal
    stretch of ~1e-7)."""
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", n, (0, 0), (L, 0), **STRIP)
    s = m.build()
    v0 = np.zeros(s.n)
    for node in beam.nodes:
        x, y = (s.q0[s.index(node, "r", c)] for c in (0, 1))
        v0[s.index(node, "r", 0)], v0[s.index(node, "r", 1)] = -omega * y, omega * (x - L / 2)
        tx, ty = (s.q0[s.index(node, "r_x", c)] for c in (0, 1))
        v0[s.index(node, "r_x", 0)], v0[s.index(node, "r_x", 1)] = -omega * ty, omega * tx
    return s, v0, [s.index(beam.last, "r", 0), s.index(beam.last, "r", 1)]


def close(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


@pytest.mark.equivalence
def test_spinning_free_beam_converges_faster_and_follows_full_newton():
    """Equivalence: checks that the refresh policies and full Newton agree, not that either is correct."""
    s, v0, out = spinning_beam(256, omega=4.0)
    kw = dict(outputs=out, v0=v0, engine="native")
    full = integrate(s, 0.1, 1e-3, newton="full", **kw)
    ref = integrate(s, 0.1, 1e-3, refresh="reference", **kw)
    rot = integrate(s, 0.1, 1e-3, refresh="corotated", **kw)
    assert full.steps == ref.steps == rot.steps == 100
    # the beam did turn (0.4 rad) and stayed nearly rigid: tip on the circle of radius L/2
    tip = full.final.q[out] - np.array([L / 2, 0.0])
    assert abs(np.arctan2(tip[1], tip[0]) - 0.4) < 1e-4 and abs(np.hypot(*tip) - L / 2) < 1e-6
    # the plain stale matrix stalls on the rotation (≈ 6 iterations and a refactorisation every step),
    # the co-rotated one is exact for it (≈ 4 iterations; refactorisations only in the first steps,
    # until the engine has seen that the plain 2nd iteration stalls too and co-rotates it as well)
    assert ref.newton_iterations >= 5 * ref.steps and ref.factorizations >= ref.steps
    assert rot.newton_iterations <= 4.2 * rot.steps and rot.factorizations <= 10
    assert rot.newton_iterations < 0.75 * ref.newton_iterations
    # the same trajectory to the solver tolerance (‖Δq‖ ≤ 1e-10 + 1e-10‖q‖)
    for r in (ref, rot):
        assert close(r.outputs, full.outputs) < 1e-8
        assert close(r.final.q, full.final.q) < 1e-8
        assert close(r.total_energy, full.total_energy) < 1e-9 * max(1.0, float(np.max(np.abs(full.kinetic))))


@pytest.mark.equivalence
def test_spinning_free_beam_corotated_equals_the_python_engine():
    """Equivalence: checks that the native (co-rotated) and the Python engine agree, not that either is correct."""
    s, v0, out = spinning_beam(24, omega=4.0)
    kw = dict(outputs=out, v0=v0)
    py = integrate(s, 0.05, 1e-3, engine="python", **kw)
    rot = integrate(s, 0.05, 1e-3, engine="native", refresh="corotated", **kw)
    assert rot.steps == py.steps == 50
    assert close(rot.outputs, py.outputs) < 1e-8
    assert close(rot.final.q, py.final.q) < 1e-8
    assert close(rot.final.v, py.final.v) < 1e-5
    assert close(rot.total_energy, py.total_energy) < 1e-9 * float(np.max(np.abs(py.kinetic)))


@pytest.mark.parametrize("element", ["planar_beam", "planar_beam_gi"])
@pytest.mark.equivalence
def test_pendulum_corotated_equals_reference(element):
    """Equivalence: checks that the co-rotated and the reference refresh policy agree, not that either is correct."""
    s, out = pendulum(32, element)
    ref = integrate(s, 0.2, 1e-3, outputs=out, engine="native", refresh="reference")
    rot = integrate(s, 0.2, 1e-3, outputs=out, engine="native", refresh="corotated")
    assert rot.steps == ref.steps == 200 and rot.step_reductions == 0
    assert close(rot.outputs, ref.outputs) < 1e-8
    assert close(rot.final.q, ref.final.q) < 1e-8
    scale = float(np.max(np.abs(ref.gravity)))
    assert close(rot.total_energy, ref.total_energy) < 1e-8 * scale
    # full Newton does not use the rotation tables: identical to the plain full-Newton run
    f1 = integrate(s, 0.02, 1e-3, outputs=out, engine="native", newton="full")
    f2 = integrate(s, 0.02, 1e-3, outputs=out, engine="native", newton="full", refresh="corotated")
    assert np.array_equal(f1.final.q, f2.final.q)


def test_rotation_tables_of_a_pinned_beam():
    s, _ = pendulum(3)
    with native._Lease(s) as ctx:
        ctx.rotation_tables()
        S = ctx.S
        # 4 nodes with r_x; node 0's r is pinned (not rotated): 3 position pairs + 4 slope pairs
        assert S.rot_nnode == 4 and S.rot_npair == 7
        band_of = {int(g): i for i, g in enumerate(ctx.bandg)}
        pairs = {(int(S.rot_pair[2 * p]), int(S.rot_pair[2 * p + 1])) for p in range(S.rot_npair)}
        assert (band_of[s.index(0, "r_x", 0)], band_of[s.index(0, "r_x", 1)]) in pairs
        assert s.index(0, "r", 0) not in band_of


def test_bad_refresh_values_are_refused():
    s, out = pendulum(4)
    with pytest.raises(ValueError, match="refresh 'corotate'.*'corotated'"):
        integrate(s, 0.01, 1e-3, refresh="corotate", engine="native")
    with pytest.raises(ValueError, match="Python engine has only the 'reference' policy"):
        integrate(s, 0.01, 1e-3, refresh="corotated", engine="python")


def test_default_policy():
    """engine='auto', modified Newton, planar and spatial: 'corotated'; engine='native' keeps the
    reference rule; full Newton ignores the policy."""
    s, out = pendulum(16)
    auto = integrate(s, 0.05, 1e-3, outputs=out)
    rot = integrate(s, 0.05, 1e-3, outputs=out, engine="native", refresh="corotated")
    nat = integrate(s, 0.05, 1e-3, outputs=out, engine="native")
    ref = integrate(s, 0.05, 1e-3, outputs=out, engine="native", refresh="reference")
    assert np.array_equal(auto.final.q, rot.final.q) and auto.newton_iterations == rot.newton_iterations
    assert np.array_equal(nat.final.q, ref.final.q) and nat.newton_iterations == ref.newton_iterations
    m = Model(3)
    beam = add_beam_line(m, "spatial_cable", 4, (0, 0, 0), (1.0, 0, 0), **PEND)
    m.pin(beam.first)
    m.add_gravity((0, -9.81, 0))
    s3 = m.build()
    a3 = integrate(s3, 0.02, 1e-3)
    r3 = integrate(s3, 0.02, 1e-3, engine="native", refresh="corotated")
    assert np.array_equal(a3.final.q, r3.final.q) and a3.newton_iterations == r3.newton_iterations


@pytest.mark.parametrize("kind, fix_slope", [("pin", False), ("rigid", False), ("pin", True)])
@pytest.mark.equivalence
def test_jointed_double_pendulum_matches_full_newton(kind, fix_slope):
    """Equivalence: checks that the co-rotated policy and full Newton agree, not that either is correct.
    Two beams joined by a pin or a rigid joint (identified coordinates), optionally with one
    slope component fixed (a vector the rotation tables must leave alone): the co-rotated modified
    Newton converges to the same trajectory as full Newton (the reference, a different iteration)."""
    sec = dict(E=0.7e6, A=0.0018, I=1.215e-8, rho=5540.0)
    m = Model(2)
    b1 = add_beam_line(m, "planar_beam", 8, (0, 0), (0.6, 0), **sec)
    b2 = add_beam_line(m, "planar_beam", 8, (0.6, 0), (1.2, 0), **sec)
    m.joint(b1.last, b2.first, kind)
    m.pin(b1.first)
    if fix_slope:
        m.fix(b2.last, "r_x", (1,))
    m.add_gravity((0, -9.81))
    s = m.build()
    full = integrate(s, 0.3, 1e-3, newton="full", engine="native")
    rot = integrate(s, 0.3, 1e-3, engine="native", refresh="corotated")
    assert np.max(np.abs(rot.final.q - full.final.q)) < 1e-7
    assert rot.factorizations < full.factorizations / 3  # it really is modified Newton


# ------------------------------------------------------------------ spatial models (m = 3)

def _spin(s, model, omega: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """v of a rigid rotation: ω × (r − c) for positions, ω × (slope) for every slope vector."""
    v0 = np.zeros(s.n)
    for node, vecs in enumerate(model.node_vectors):
        for vec in vecs:
            g = [s.index(node, vec, c) for c in range(3)]
            x = s.q0[g] - (centre if vec == "r" else 0.0)
            v0[g] = np.cross(omega, x)
    return v0


@pytest.mark.parametrize("case", ["cable", "plate"])
@pytest.mark.equivalence
def test_spatial_corotated_follows_full_newton_with_fewer_iterations(case):
    """Equivalence: checks that the co-rotated policy and full Newton agree, not that either is correct.
    A free spatial cable and a free BFS plate (compressed columns, CHOLMOD) spinning rigidly about
    a skew axis: the co-rotated stale matrix (frames from r_x, r_y; a cable's smallest rotation of
    r_x) must give full Newton's trajectory and need fewer iterations than the plain stale one."""
    from ancfgen.runtime import sparse
    omega = 3.0 * np.array([1.0, 2.0, 2.0]) / 3.0
    if case == "cable":
        m = Model(3)
        beam = add_beam_line(m, "spatial_cable", 64, (0, 0, 0), (L, 0, 0), **STRIP)
        centre, out_node = np.array([L / 2, 0, 0]), beam.last
    else:
        if not sparse.available():
            pytest.skip("CHOLMOD not installed")
        from ancfgen.runtime.plate import add_plate_rectangle
        m = Model(3)
        mesh = add_plate_rectangle(m, "bfs_plate", 8, 8, 1.0, 1.0, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
        centre, out_node = np.array([0.5, 0.5, 0]), mesh.node_at(1.0, 1.0)
    s = m.build()
    if case == "plate":
        assert s.pattern.solver == "cholmod"
    v0 = _spin(s, m, omega, centre)
    out = [s.index(out_node, "r", c) for c in range(3)]
    kw = dict(outputs=out, v0=v0, engine="native")
    full = integrate(s, 0.05, 1e-3, newton="full", **kw)
    ref = integrate(s, 0.05, 1e-3, refresh="reference", **kw)
    rot = integrate(s, 0.05, 1e-3, refresh="corotated", **kw)
    assert full.steps == ref.steps == rot.steps == 50
    # the body did turn as a rigid body: a line turns about the fixed ω⊥ (its axial spin moves
    # nothing, and it has no axial inertia); the plate's ω precesses (Euler's equations), so there
    # only its distance from the centre is checked
    r0 = s.q0[out] - centre
    r1 = full.final.q[out] - centre
    assert np.linalg.norm(r1 - r0) > 0.1 * np.linalg.norm(r0)
    assert abs(np.linalg.norm(r1) / np.linalg.norm(r0) - 1) < 1e-6
    if case == "cable":
        from scipy.spatial.transform import Rotation
        w_perp = omega - (omega @ r0) * r0 / (r0 @ r0)
        assert np.linalg.norm(r1 - Rotation.from_rotvec(w_perp * 0.05).as_matrix() @ r0) < 1e-6 * np.linalg.norm(r0)
    assert rot.newton_iterations < ref.newton_iterations
    for r in (ref, rot):
        assert close(r.outputs, full.outputs) < 1e-8
        assert close(r.final.q, full.final.q) < 1e-8


@pytest.mark.equivalence
def test_spatial_cable_corotated_equals_the_python_engine():
    """Equivalence: checks that the native (co-rotated) and the Python engine agree, not that either is correct.
    The default (auto → co-rotated) run of a spatial cable pendulum swinging out of plane against
    the Python engine's reference rule: the same trajectory to the solver tolerance."""
    m = Model(3)
    beam = add_beam_line(m, "spatial_cable", 12, (0, 0, 0), (L, 0, 0), **PEND)
    m.pin(beam.first)
    m.add_gravity((0, -9.81, 0))
    s = m.build()
    v0 = np.zeros(s.n)
    for node in beam.nodes:
        v0[s.index(node, "r", 2)] = 2.0 * s.q0[s.index(node, "r", 0)] / L  # out of plane
    out = [s.index(beam.last, "r", c) for c in range(3)]
    a = integrate(s, 0.2, 1e-3, outputs=out, v0=v0)
    b = integrate(s, 0.2, 1e-3, outputs=out, v0=v0, engine="python")
    assert abs(a.final.q[out[2]]) > 0.05  # it swung out of plane
    assert close(a.outputs, b.outputs) < 1e-8


@pytest.mark.parametrize("name, n", [("fp_beam3d_18", 32), ("fp_beam3d_27", 16)])
@pytest.mark.equivalence
def test_fully_parameterised_nodes_without_r_x_corotate_from_their_section(name, n):
    """Equivalence: checks that the co-rotated policy and full Newton agree, not that either is correct.
    Nodes of (r, r_y, r_z) (the 18- and 27-DOF beams have no r_x) take their frame from (r_y, r_z) by
    Gram–Schmidt: every node gets a rotation and every free nodal vector follows it. A free soft beam
    (E = 1e7, 10 × 10 mm, 1.2 m) spinning rigidly about a skew axis: the co-rotated stale matrix gives full
    Newton's trajectory and is then nearly exact for the rotation — measured 203 iterations and 5
    factorisations in 50 steps (full Newton: 150 and 150), against 250 and 52 for the plain stale
    matrix, which is what 'corotated' gave for these nodes before they had a frame."""
    from ancfgen.runtime.body_beam import add_body_beam_line
    m = Model(3)
    beam = add_body_beam_line(m, name, n, (0, 0, 0), (L, 0, 0), b=0.01, h=0.01, E=1e7, nu=0.3, rho=7850.0)
    s = m.build()
    assert all("r_x" not in v for v in m.node_vectors)
    with native._Lease(s) as ctx:
        ctx.rotation_tables()
        assert ctx.S.rot_nnode == len(m.node_vectors) and ctx.S.rot_npair == 3 * len(m.node_vectors)
    omega = 3.0 * np.array([1.0, 2.0, 2.0]) / 3.0
    centre = np.array([L / 2, 0, 0])
    v0 = _spin(s, m, omega, centre)
    out = [s.index(beam.last, "r", c) for c in range(3)]
    kw = dict(outputs=out, v0=v0, engine="native")
    full = integrate(s, 0.05, 1e-3, newton="full", **kw)
    ref = integrate(s, 0.05, 1e-3, refresh="reference", **kw)
    rot = integrate(s, 0.05, 1e-3, refresh="corotated", **kw)
    assert full.steps == ref.steps == rot.steps == 50
    # a turn about the skew axis: the tip moved, at the same distance from the centre up to the centrifugal
    # stretch of the soft beam (below ρ|ω|²L²/E = 1.0e-2; measured 7.7e-4)
    r0, r1 = s.q0[out] - centre, full.final.q[out] - centre
    assert np.linalg.norm(r1 - r0) > 0.1 * np.linalg.norm(r0)
    assert abs(np.linalg.norm(r1) / np.linalg.norm(r0) - 1) < 7850.0 * 9.0 * L**2 / 1e7
    assert rot.newton_iterations < 0.9 * ref.newton_iterations and rot.factorizations < 0.25 * ref.factorizations
    for r in (ref, rot):
        assert close(r.outputs, full.outputs) < 1e-8
        assert close(r.final.q, full.final.q) < 1e-8
