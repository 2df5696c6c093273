"""Rigid bodies, generated constraints with multipliers, drivers: against independent references
(finite differences, the exact equations of motion in one coordinate, analytic equilibria and
frequencies, Exudyn on the same model when it is installed)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ancfgen.runtime.errors import ModelError, SingularModelError
from ancfgen.runtime.kernels.constraint import load_constraint
from ancfgen.runtime.meshes.beams import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate
from ancfgen.runtime.solvers.eigen import natural_frequencies
from ancfgen.runtime.solvers.static import solve_static

G = 9.81


def _builtin_names():
    from ancfgen.generator.registry import builtin_constraints
    return sorted(builtin_constraints())


@pytest.mark.parametrize("name", _builtin_names())
def test_constraint_kernels_equal_finite_differences_of_phi(name):
    k = load_constraint(name)
    rng = np.random.default_rng(3)
    w = rng.uniform(-1, 1, (3, k.n_w))
    par = rng.uniform(0.5, 1.5, (3, len(k.params)))
    phi, J = k.jacobian(w, par)
    assert np.allclose(phi, k.phi(w, par), rtol=0, atol=1e-15)
    eps = 1e-6
    for j in range(k.n_w):
        d = np.zeros_like(w)
        d[:, j] = eps
        fd = (k.phi(w + d, par) - k.phi(w - d, par)) / (2 * eps)
        assert np.allclose(J[:, :, j], fd, rtol=1e-7, atol=1e-8), (name, j)
    lam = rng.uniform(-1, 1, (3, k.n_eq))
    H = k.hessian(w, par, lam)
    assert np.allclose(H, np.transpose(H, (0, 2, 1)))
    for j in range(k.n_w):  # H = ∂(Φ_wᵀλ)/∂w
        d = np.zeros_like(w)
        d[:, j] = eps
        gp = np.einsum("nij,ni->nj", k.jacobian(w + d, par)[1], lam)
        gm = np.einsum("nij,ni->nj", k.jacobian(w - d, par)[1], lam)
        assert np.allclose(H[:, :, j], (gp - gm) / (2 * eps), rtol=1e-6, atol=1e-7), (name, j)
    assert k.linear == (not np.any(H)), name


def test_regenerated_constraints_are_byte_identical():
    from pathlib import Path

    from ancfgen.generator.constraint import generate
    from ancfgen.generator.registry import builtin_constraints
    root = Path(__file__).resolve().parents[3] / "generated" / "constraints"
    for name, (spec, src) in sorted(builtin_constraints().items()):
        r = generate(spec, src)
        for fn, text in r.files.items():
            assert (root / name / fn).read_text(encoding="utf-8") == text, (name, fn)


def _pendulum(L=1.0, mass=2.0):
    m = Model(2)
    b = bodies.add_rigid_body(m, mass, mass * L ** 2 / 12, r=(L / 2, 0.0))
    m.add_gravity((0, -G))
    jt = joints.revolute(m, None, b, (0.0, 0.0), name="pivot")
    return m, b, jt


def _pendulum_reference(t, L=1.0, mass=2.0):
    from scipy.integrate import solve_ivp
    Io = mass * L ** 2 / 3
    sol = solve_ivp(lambda _, y: [y[1], -(mass * G * L / 2) * math.cos(y[0]) / Io], (0, t[-1]), [0, 0],
                    rtol=1e-12, atol=1e-12, dense_output=True)
    return sol.sol(t)[0]


def test_rigid_pendulum_follows_its_exact_equation_with_second_order_error():
    errs = []
    for h in (2e-3, 1e-3):
        m, b, jt = _pendulum()
        res = integrate(m.build(), 0.6, h, rho_inf=0.9, newton="full")
        th = res.multibody.body_angle(b)
        errs.append(np.abs(th - _pendulum_reference(res.t)).max())
        assert res.multibody.violation <= 1e-10
    assert errs[1] < 2e-4
    assert 3.0 < errs[0] / errs[1] < 5.0  # O(h²)


def test_energy_drift_of_the_conservative_pendulum_falls_as_h_squared():
    drifts = []
    for h in (4e-3, 2e-3):
        m, b, jt = _pendulum()
        res = integrate(m.build(), 0.6, h, rho_inf=1.0, newton="full")
        drifts.append(res.energy_drift())
    assert 3.0 < drifts[0] / drifts[1] < 5.0, drifts


def test_joint_reaction_balances_gravity_and_the_centripetal_force():
    # at the lowest point the pivot carries m g + m ω² d, ω² from the energy m g d = ½ I_O ω²
    L, mass = 1.0, 2.0
    m, b, jt = _pendulum(L, mass)
    res = integrate(m.build(), 0.55, 5e-4, rho_inf=0.9, newton="full")
    th = res.multibody.body_angle(b)
    k = int(np.argmin(np.abs(th + math.pi / 2)))
    lam = res.multibody.reaction(jt)[k]
    d, Io = L / 2, mass * L ** 2 / 3
    omega2 = 2 * mass * G * d * abs(math.sin(th[k])) / Io
    # the constraint force on the body is −Φ_qᵀλ: λ = −(pivot force on the body) for Φ = a − b, a the ground
    fy = mass * G + mass * omega2 * d * abs(math.sin(th[k]))
    assert abs(abs(lam[1]) - fy) < 2e-3 * fy


def _crank_model():
    """Exudyn's SliderCrank.py data (examples/multibody.py): crank 0.5 m / 2 kg, rod 1 m / 4 kg,
    slider 1 kg, a torque of 10 N m on the crank, no gravity."""
    from ancfgen.examples.multibody import rigid_slider_crank
    return rigid_slider_crank()


def _crank_reference(t_end):
    """The slider-crank's one equation in the crank angle (examples/multibody.py), by scipy."""
    from ancfgen.examples.multibody import rigid_slider_crank_reference
    return rigid_slider_crank_reference(t_end)


def test_rigid_slider_crank_follows_its_one_coordinate_equation():
    m, crank, slider = _crank_model()
    res = integrate(m.build(), 0.8, 1e-3, rho_inf=0.9, newton="full")
    xs = res.multibody.body_position(slider)[:, 0]
    ref = _crank_reference(0.8)(res.t)
    assert np.abs(xs - ref).max() < 1e-4
    assert res.multibody.violation <= 1e-10
    # the torque's work balances the energy (no warning was raised; say it numerically too)
    E = res.total_energy
    assert np.abs(E - E[0] - res.multibody.work).max() < 1e-3 * np.abs(E).max()


def test_static_equilibrium_with_multipliers_matches_the_analytic_angle():
    # a bar hanging from a pivot, a horizontal force F at its centre of mass: tan α = F/(m g)
    L, mass, F = 1.0, 2.0, 5.0
    m = Model(2)
    b = bodies.add_rigid_body(m, mass, mass * L ** 2 / 12, r=(0.0, -L / 2), frame=-math.pi / 2)
    m.add_gravity((0, -G))
    jt = joints.revolute(m, None, b, (0.0, 0.0))
    bodies.add_time_load(m, b.node, (F, 0.0))
    s = m.build()
    res = solve_static(s, load_steps=4)
    x, y = res.q[s.index(b.node, "r", 0)], res.q[s.index(b.node, "r", 1)]
    assert abs(math.atan2(x, -y) - math.atan2(F, mass * G)) < 1e-9
    lam = res.multipliers[:2]  # the pivot's two equations carry the load
    assert np.allclose(np.abs(lam), [F, mass * G], rtol=1e-9)


def test_hanging_pendulum_frequency_from_the_constrained_eigenproblem():
    L, mass = 1.0, 2.0
    m = Model(2)
    b = bodies.add_rigid_body(m, mass, mass * L ** 2 / 12, r=(0.0, -L / 2), frame=-math.pi / 2)
    m.add_gravity((0, -G))
    joints.revolute(m, None, b, (0.0, 0.0))
    s = m.build()
    st = solve_static(s)
    modes = natural_frequencies(s, 1, q=st.q, multipliers=st.multipliers)
    assert abs(modes.omega[0] - math.sqrt(mass * G * L / 2 / (mass * L ** 2 / 3))) < 1e-9


def test_redundant_joints_are_named():
    m, b, jt = _pendulum()
    joints.revolute(m, None, b, (0.0, 0.0), name="second pivot")
    with pytest.raises(SingularModelError, match="redundant or conflicting.*pivot"):
        integrate(m.build(), 0.01, 1e-3)


def test_bad_multibody_input_is_refused_clearly():
    m = Model(3)
    with pytest.raises(ModelError, match="not that of a body"):
        bodies.add_rigid_body(m, 1.0, [1.0, 1.0, 3.0], r=(0, 0, 0))
    m2 = Model(2)
    b = bodies.add_rigid_body(m2, 1.0, 0.1, r=(0.5, 0))
    with pytest.raises(ModelError, match="not differentiable"):
        joints.drive_angle(m2, b, lambda t: abs(t - 0.5))
    with pytest.raises(ModelError, match="positive"):
        bodies.add_rigid_body(m2, -1.0, 0.1, r=(0, 0))
    joints.revolute(m2, None, b, (0, 0))
    with pytest.raises(ValueError, match="multipliers"):
        integrate(m2.build(), 0.01, 1e-3, engine="native")


def _flexible_crank(n):
    """A crank driven from rest to 150 rad/s (C² ramp over 0.05 s), a flexible planar_beam_gi rod, a
    slider on a prismatic joint: benchmarks/multibody_exudyn.py's model."""
    from ancfgen.examples.slider_crank import build
    return build(n)


def test_flexible_slider_crank_mid_span_deflection_matches_exudyn():
    pytest.importorskip("exudyn")
    from ancfgen.examples import slider_crank
    ours = slider_crank.simulate(4, 1e-4, 0.02)
    theirs = slider_crank.simulate_exudyn(4, 1e-4, 0.02)
    assert np.abs(ours["deflection"] - theirs["deflection"]).max() <= 1e-6 * np.abs(theirs["deflection"]).max()


def _top_reference(t, I_O, mass, d, w0, q0):
    """A rigid body about a fixed point under gravity −z (Euler's equations in body axes and the
    attitude quaternion, solve_ivp at 1e-12): the body's centre of mass at R(t) d."""
    from scipy.integrate import solve_ivp
    Iinv = np.linalg.inv(I_O)

    def R(qt):
        w, x, y, z = qt / np.linalg.norm(qt)
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    def rhs(_, y):
        qt, w = y[:4], y[4:]
        Rm = R(qt)
        tau = Rm.T @ np.cross(Rm @ d, [0, 0, -mass * G])  # gravity's moment about the pivot, in body axes
        dw = Iinv @ (tau - np.cross(w, I_O @ w))
        a, b, c, e = qt
        dq = 0.5 * np.array([-b * w[0] - c * w[1] - e * w[2], a * w[0] + c * w[2] - e * w[1],
                             a * w[1] - b * w[2] + e * w[0], a * w[2] + b * w[1] - c * w[0]])
        return np.concatenate([dq, dw])

    sol = solve_ivp(rhs, (0, t[-1]), np.concatenate([q0, w0]), rtol=1e-12, atol=1e-12, dense_output=True)
    return np.array([R(sol.sol(tk)[:4]) @ d for tk in t])


def test_spatial_rigid_body_on_a_spherical_joint_follows_euler_equations():
    # a box 0.1 × 0.2 × 0.6 m, hung at one end from a spherical joint, spinning about its axis and
    # swinging: natural coordinates against Euler's equations about the fixed point
    mass, a, b, c = 3.0, 0.1, 0.2, 0.6
    Jc = mass / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    d = np.array([0.0, 0.0, -c / 2])  # pivot → centre of mass, body axes = global at the reference
    tilt = 0.4
    Rx = np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]])
    m = Model(3)
    body = bodies.add_rigid_body(m, mass, Jc, r=Rx @ d, frame=Rx)
    m.add_gravity((0, 0, -G))
    joints.spherical(m, None, body, (0.0, 0.0, 0.0))
    s = m.build()
    w0 = np.array([0.5, 0.0, 4.0])  # body-axis angular velocity at t = 0
    v0 = np.zeros(s.n)
    idx = s.multibody.body_coordinates(body)
    omega = Rx @ w0  # in space
    v0[idx[0]] = np.cross(omega, Rx @ d)
    for i in range(3):
        v0[idx[1 + i]] = np.cross(omega, Rx[:, i])
    res = integrate(s, 0.5, 5e-4, rho_inf=1.0, newton="full", v0=v0)
    I_O = Jc + mass * (d @ d * np.eye(3) - np.outer(d, d))
    ref = _top_reference(res.t, I_O, mass, d, w0, [math.cos(tilt / 2), math.sin(tilt / 2), 0, 0])
    got = res.multibody.body_position(body)
    assert np.abs(got - ref).max() < 2e-4 * c
    assert res.multibody.violation <= 1e-10
    E = res.total_energy
    assert np.abs(E - E[0]).max() < 1e-4 * np.abs(res.kinetic).max()


def test_spin_up_tip_deflection_matches_exudyn():
    pytest.importorskip("exudyn")
    from ancfgen.examples import spin_up
    ours = spin_up.simulate(4, 0.02, 1.0)
    theirs = spin_up.simulate_exudyn(4, 0.02, 1.0)
    assert np.abs(ours["deflection"] - theirs["deflection"]).max() <= 1e-6 * np.abs(theirs["deflection"]).max()


def test_driver_work_balances_the_energy_of_the_spin_up():
    # the hub's driver puts in ∫ λᵀΦ_t dt; with ρ∞ = 1 the balance closes to O(h²)
    from ancfgen.examples import spin_up
    gaps = []
    for h in (0.04, 0.02):
        res = spin_up.simulate(4, h, 2.0, rho_inf=1.0)["result"]
        E, W = res.total_energy, res.multibody.work
        gaps.append(np.abs(E - E[0] - W).max() / np.abs(E).max())
    assert gaps[1] < 2e-3
    assert gaps[0] / gaps[1] > 2.5  # falls with h (trapezoidal work and the scheme, both O(h²))


def test_vtk_series_and_reaction_plot_include_the_rigid_bodies(tmp_path):
    pytest.importorskip("meshio")
    import meshio

    from ancfgen.runtime.output import vtk
    m, b, jt = _pendulum()
    s = m.build()
    res = integrate(s, 0.01, 1e-3)
    pvd = vtk.write_pvd(s, res, tmp_path, every=5)
    mesh = meshio.read(tmp_path / "motion_0010.vtu")
    # the body's frame glyph: r and r + ℓ e_i, ℓ = 2 √(E_ii / m) = 2 √(J/2 / m) for the planar bar
    q = res.multibody.q[10]
    idx = s.multibody.body_coordinates(b)
    ell = 2 * math.sqrt(b.E[0, 0] / b.mass)
    assert np.allclose(mesh.points[0, :2], q[idx[0]]) and np.allclose(mesh.points[1, :2], q[idx[0]] + ell * q[idx[1]])
    assert pvd.is_file() and res.multibody.plot_reactions(res.t, tmp_path / "r.png").is_file()


def test_a_users_constraint_file_is_generated_and_used(tmp_path, monkeypatch):
    # a point held on a circle of radius R about the origin, defined by a user in a file: the
    # body's centre of mass swings as a point-mass pendulum of length R
    import subprocess
    import sys
    src = tmp_path / "circle.py"
    src.write_text(
        "from ancfgen.generator.constraint import ConstraintSpec, Marker\n"
        "CONSTRAINTS = [ConstraintSpec('on_circle_2d', 2, [Marker('a', 'point')],\n"
        "    lambda w, p: [((w['a'].T * w['a'])[0, 0] - p['R'] ** 2) / (2 * p['R'])], params=('R',),\n"
        "    description='a point on a circle about the origin')]\n", encoding="utf-8")
    out = tmp_path / "mine"
    r = subprocess.run([sys.executable, "-m", "ancfgen.generator.cli", "generate", str(src), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (out / "on_circle_2d" / "on_circle_2d.c").is_file()
    monkeypatch.setenv("ANCFGEN_ELEMENT_PATH", str(out))
    R, mass = 0.8, 1.5
    m = Model(2)
    b = bodies.add_rigid_body(m, mass, 0.01, r=(R, 0.0))
    m.add_gravity((0, -G))
    bodies.add_constraint(m, "on_circle_2d", [joints.point(m, b, (R, 0.0))], {"R": R})
    res = integrate(m.build(), 0.5, 5e-4, rho_inf=0.9, newton="full")
    xy = res.multibody.body_position(b)
    from scipy.integrate import solve_ivp
    sol = solve_ivp(lambda _, y: [y[1], -G / R * math.cos(y[0])], (0, 0.5), [0, 0], rtol=1e-12, atol=1e-12,
                    dense_output=True)
    th = sol.sol(res.t)[0]
    assert np.abs(xy - R * np.stack([np.cos(th), np.sin(th)], 1)).max() < 1e-4


def test_a_load_ramp_in_time_moves_a_slider_as_f0_t3_over_6m():
    # a block on a prismatic slide pushed by F(t) = F0 t (an amplitude table): x = F0 t³ / (6 m)
    mass, F0 = 2.0, 3.0
    m = Model(2)
    b = bodies.add_rigid_body(m, mass, 0.05, r=(0.0, 0.0))
    joints.prismatic(m, None, b, (0.0, 0.0), (1.0, 0.0))
    bodies.add_time_load(m, b.node, (F0, 0.0), amplitude=[(0.0, 0.0), (10.0, 10.0)])
    res = integrate(m.build(), 1.0, 1e-3, rho_inf=1.0, newton="full")
    x = res.multibody.body_position(b)[:, 0]
    assert np.abs(x - F0 * res.t ** 3 / (6 * mass)).max() < 1e-6 * F0 / (6 * mass)
    W = res.multibody.work  # the load's work ∫ F v dt = the kinetic energy
    assert abs(W[-1] - res.kinetic[-1]) < 1e-5 * res.kinetic[-1]


def test_a_constant_load_in_time_equals_the_same_dead_load():
    # the multiplier engine (no joints: an empty Φ) against the eliminated path on one cantilever
    from ancfgen.runtime.meshes.beams import add_beam_line as line

    def cantilever(timed_load: bool):
        m = Model(2)
        beam = line(m, "planar_beam_gi", 4, (0.0, 0.0), (1.0, 0.0), E=2.1e11, A=1e-4, I=1e-4 ** 2 / 12, rho=7850)
        m.clamp(beam.nodes[0])
        if timed_load:
            bodies.add_time_load(m, beam.nodes[-1], (0.0, -5.0))
        else:
            m.add_nodal_force(beam.nodes[-1], (0.0, -5.0))
        s = m.build()
        return s, s.index(beam.nodes[-1], "r", 1)

    (s1, i1), (s2, i2) = cantilever(True), cantilever(False)
    r1 = integrate(s1, 0.02, 1e-4, newton="full", outputs=[i1])
    r2 = integrate(s2, 0.02, 1e-4, newton="full", outputs=[i2], engine="python")
    assert np.abs(r1.outputs - r2.outputs).max() < 1e-9 * np.abs(r2.outputs).max()
    st1, st2 = solve_static(s1), solve_static(s2)
    assert abs(st1.q[i1] - st2.q[i2]) < 1e-12 * abs(st2.q[i2])


@pytest.mark.parametrize("case", ["slider_crank", "top", "torque", "torque_3d"])
@pytest.mark.equivalence
def test_the_c_assembly_takes_the_numpy_paths_iterations_and_results(case, monkeypatch):
    """Equivalence: the C loop and assembly against the numpy path (its own assembly and LAPACK/SuperLU),
    not that either is correct (the Exudyn, analytic and energy tests are)."""
    from ancfgen.runtime.engines.multipliers import MultiplierEngine

    def run():
        if case == "slider_crank":
            from ancfgen.examples import slider_crank
            r = slider_crank.simulate(4, 1e-4, 0.003)["result"]
        elif case == "torque":
            m, crank, slider = _crank_model()
            r = integrate(m.build(), 0.05, 1e-3, newton="full")
        elif case == "torque_3d":  # a body-fixed and a space-fixed torque in time on a box hung from a point
            m = Model(3)
            b = bodies.add_rigid_body(m, 2.0, [0.1, 0.2, 0.25], r=(0.0, 0.0, -0.3))
            m.add_gravity((0, 0, -G))
            joints.spherical(m, None, b, (0.0, 0.0, 0.0))
            bodies.add_body_torque(m, b, (0.3, -0.2, 0.5), amplitude=lambda t: math.sin(20 * t), body_fixed=True)
            bodies.add_body_torque(m, b, (0.0, 0.4, 0.1), amplitude=lambda t: 1.0 + t)
            r = integrate(m.build(), 0.05, 1e-3, newton="full")
        else:
            m = Model(3)
            b = bodies.add_rigid_body(m, 2.0, [0.1, 0.2, 0.25], r=(0.0, 0.0, -0.3))
            m.add_gravity((0, 0, -G))
            joints.spherical(m, None, b, (0.0, 0.0, 0.0))
            s = m.build()
            v0 = np.zeros(s.n)
            v0[s.multibody.body_coordinates(b)[0]] = (1.0, 0.5, 0.0)
            r = integrate(s, 0.05, 1e-3, newton="modified", v0=v0)
        return r

    monkeypatch.setattr(MultiplierEngine, "use_native", False)
    a = run()
    monkeypatch.setattr(MultiplierEngine, "use_native", True)
    b = run()  # the C loop (runtime/engines/saddle.py) where no torque acts, else the C assembly
    assert (a.newton_iterations, a.factorizations) == (b.newton_iterations, b.factorizations)
    assert np.allclose(a.multibody.q, b.multibody.q, rtol=0, atol=1e-12)
    # the multipliers converge only through the coordinates (the increment criterion excludes them), so
    # two LU implementations leave them apart by about cond(A)·ε: here ~2e-8 of their largest value
    scale = np.abs(a.multibody.multipliers).max()
    assert np.abs(a.multibody.multipliers - b.multibody.multipliers).max() <= 1e-7 * scale
    # the work of the drivers and torques (C: Φ_t and Q·v at each saved state; Python: its own sums)
    assert np.abs(a.multibody.work - b.multibody.work).max() <= 1e-7 * max(np.abs(a.multibody.work).max(), 1e-12)


@pytest.mark.parametrize("n", [4, 16])  # 4: a dense LU; 16: the band LU after reverse Cuthill–McKee
@pytest.mark.equivalence
def test_the_c_time_loop_takes_the_shared_loops_iterations_and_results(n, monkeypatch):
    """Equivalence: the C time loop against runtime/solvers/dynamic.py's loop on the same primitives."""
    from ancfgen.examples import slider_crank
    from ancfgen.runtime.engines.multipliers import MultiplierEngine
    from ancfgen.runtime.engines.saddle import LAPACK_BAND, LAPACK_DENSE

    monkeypatch.setattr(MultiplierEngine, "use_fast_paths", False)  # the shared loop on the C primitives
    a = slider_crank.simulate(n, 1e-4, 0.003)["result"]
    monkeypatch.setattr(MultiplierEngine, "use_fast_paths", True)
    r = slider_crank.simulate(n, 1e-4, 0.003)
    b = r["result"]
    eng = r["result"].multibody._system.engines["python"]
    assert eng._native.fast.storage == (LAPACK_DENSE if n == 4 else LAPACK_BAND)
    assert (a.newton_iterations, a.factorizations, a.steps) == (b.newton_iterations, b.factorizations, b.steps)
    assert np.abs(a.multibody.q - b.multibody.q).max() <= 1e-12
    assert np.abs(a.multibody.multipliers - b.multibody.multipliers).max() <= 1e-9 * np.abs(a.multibody.multipliers).max()
    for x, y in ((a.kinetic, b.kinetic), (a.strain, b.strain), (a.multibody.work, b.multibody.work)):
        assert np.abs(x - y).max() <= 1e-12 * max(np.abs(x).max(), 1e-300)
    assert b.multibody.violation <= 1e-12 and a.multibody.violation == pytest.approx(b.multibody.violation, abs=1e-15)


def test_stiff_spatial_pendulum_of_body_beams_with_a_welded_tip_body_swings_as_the_rigid_one():
    # fully parameterised beam elements (fp_beam3d_24) hung from a spherical joint, a rigid box welded
    # to the free end (its r and three slopes), released at 0.3 rad: with a stiff beam the swing is that of
    # the rigid composite pendulum, θ'' = −(m_b L/2 + M L) g sin θ / I_O (scipy)
    from ancfgen.runtime.meshes.body_beams import add_body_beam_line
    from scipy.integrate import solve_ivp
    L, b, hh, rho, E = 0.6, 0.02, 0.02, 2000.0, 5e9
    M, a0 = 0.5, 0.3
    d = np.array([math.sin(a0), 0.0, -math.cos(a0)])
    m = Model(3)
    beam = add_body_beam_line(m, "fp_beam3d_24", 4, (0.0, 0.0, 0.0), tuple(L * d), b=b, h=hh, E=E, nu=0.3, rho=rho)
    tip = bodies.add_rigid_body(m, M, [1e-4, 1e-4, 1e-4], r=tuple(L * d))
    m.add_gravity((0, 0, -G))
    joints.spherical(m, None, beam.nodes[0], (0.0, 0.0, 0.0))
    joints.weld(m, beam.nodes[-1], tip)
    s = m.build()
    res = integrate(s, 0.4, 1e-3, rho_inf=1.0, newton="full")
    p = res.multibody.body_position(tip)
    theta = np.arctan2(p[:, 0], -p[:, 2])
    mb = rho * b * hh * L
    Io = mb * L ** 2 / 3 + mb * hh ** 2 / 12 + M * L ** 2 + 1e-4  # the rod, its section's rotary inertia, the box
    sol = solve_ivp(lambda _, y: [y[1], -(mb * L / 2 + M * L) * G * math.sin(y[0]) / Io], (0, 0.4), [a0, 0.0],
                    rtol=1e-12, atol=1e-12, dense_output=True)
    assert np.abs(theta - sol.sol(res.t)[0]).max() < 2e-3 * a0
    assert np.abs(p[:, 1]).max() < 1e-9  # it stays in its plane
    assert res.multibody.violation <= 1e-10
    assert res.energy_drift() < 1e-3 * np.abs(res.kinetic).max()


def test_static_equilibrium_under_a_load_in_time_and_a_torque_matches_the_moment_balance():
    # a bar hanging from a pivot, a horizontal load F at its centre of mass (a load in time) and a torque τ:
    # τ + F d cos α − m g d sin α = 0 (brentq)
    from scipy.optimize import brentq
    L, mass, F, tau = 1.0, 2.0, 3.0, 2.5
    d = L / 2
    m = Model(2)
    b = bodies.add_rigid_body(m, mass, mass * L ** 2 / 12, r=(0.0, -d), frame=-math.pi / 2)
    m.add_gravity((0, -G))
    joints.revolute(m, None, b, (0.0, 0.0))
    bodies.add_time_load(m, b.node, (F, 0.0), amplitude=lambda t: 1.0)
    bodies.add_body_torque(m, b, tau)
    s = m.build()
    res = solve_static(s, load_steps=4)
    x, y = res.q[s.index(b.node, "r", 0)], res.q[s.index(b.node, "r", 1)]
    alpha = brentq(lambda a: tau + F * d * math.cos(a) - mass * G * d * math.sin(a), 0.0, math.pi / 2)
    assert abs(math.atan2(x, -y) - alpha) < 1e-9


def test_the_free_mass_triplets_equal_the_reduced_mass_matrix():
    """M on the free coordinates made with numpy (the C loop's and the start's) against scipy's reduction."""
    from ancfgen.examples import slider_crank
    s = slider_crank.build(4)[0].build()
    r, c, v = s.M_free_triplets
    nf = s.free.size
    A = np.zeros((nf, nf))
    A[r, c] = v
    assert np.array_equal(A, s.reduce(s.M).toarray())
    assert len(set(zip(r.tolist(), c.tolist()))) == r.size  # no duplicates
