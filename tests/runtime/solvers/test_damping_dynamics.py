"""Physical damping in the time loops: Kelvin–Voigt (generated kernels) and Rayleigh.

References, independent of the damping code:
- a cantilever started in its first undamped mode (a dense generalized eigenproblem of K(q0), M here) decays
  with the logarithmic decrement δ = 2πζ/√(1 − ζ²) of the damping law: Rayleigh ζ = (α_M/ω + β_K ω)/2
  (Chopra §11.4), Kelvin–Voigt on the bending term ζ = α ω/2 (its ∂D/∂v at the straight reference is α K);
  δ is measured from the modal coordinate's successive maxima (parabolic interpolation), trapezoidal rule
  with 200 steps per period (no numerical damping, period error O((ωh)²));
- the energy balance of a large-motion run: kinetic + strain + potential + the dissipated energy is constant;
- the three ways to run a step (Python engine, the native engine's C loop, the shared loop over the native
  primitives) take the same iterations and give the same states.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from ancfgen.runtime.engines.base import instance
from ancfgen.runtime.engines.native.engine import NativeEngine, available
from ancfgen.runtime.errors import ModelError, SettingsError
from ancfgen.runtime.meshes.body_beams import add_body_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate
from ancfgen.runtime.system import damping

import builders

ENGINES = ["python"] + (["native"] if available() else [])


def _first_mode(s):
    M, K = s.reduce(s.M).toarray(), s.reduce(s.stiffness_matrix()).toarray()
    w2, X = sla.eigh(K, M)
    return math.sqrt(w2[0]), X[:, 0], M


def _decrement(s, omega, phi, M, engine, periods=4, steps=200):
    """ζ from the decay of the first mode's modal coordinate over ``periods`` periods."""
    T = 2 * math.pi / omega
    q0 = s.q0.copy()
    q0[s.free] += 1e-4 * phi / np.abs(phi).max()  # a small amplitude: the linear regime
    res = integrate(s, periods * T, T / steps, q0=q0, outputs=list(s.free), scheme="newmark", rho_inf=1.0,
                    newton="full", engine=engine)
    eta = (res.outputs - s.q0[s.free]) @ (M @ phi)
    k = np.flatnonzero((eta[1:-1] > eta[:-2]) & (eta[1:-1] >= eta[2:])) + 1
    peaks = []
    for i in k:  # the vertex of the parabola through three samples
        a, b, c = eta[i - 1], eta[i], eta[i + 1]
        peaks.append(b - (a - c) ** 2 / (8 * (a - 2 * b + c)))
    peaks = [eta[0]] + peaks
    delta = math.log(peaks[0] / peaks[-1]) / (len(peaks) - 1)
    return delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)


@pytest.mark.parametrize("engine", ENGINES)
def test_rayleigh_decrement_of_the_first_mode(engine):
    alpha, beta = 0.5, 2e-4
    m, _ = builders.cantilever(8, element="planar_beam_gi")
    m.add_rayleigh_damping(alpha, beta)
    s = m.build()
    omega, phi, M = _first_mode(s)
    zeta = (alpha / omega + beta * omega) / 2
    assert 0.005 < zeta < 0.05
    assert _decrement(s, omega, phi, M, engine) == pytest.approx(zeta, rel=1e-3)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("element", ["planar_beam_gi", "planar_beam"])
def test_kelvin_voigt_decrement_of_the_first_mode(engine, element):
    m, _ = builders.cantilever(8, element=element)
    s0 = m.build()
    omega, phi, M = _first_mode(s0)
    a = 2 * 0.015 / omega  # ζ = 1.5 % on the bending term alone
    m.add_material_damping(m.element_sets[0], {"bending": a})
    s = m.build()
    assert _decrement(s, omega, phi, M, engine) == pytest.approx(a * omega / 2, rel=1e-3)


def test_kelvin_voigt_damping_matrix_at_the_reference_is_alpha_times_the_stiffness():
    """Chrono's single α (every term): ∂D/∂v at the stress-free state is α K(q0), and ∂D/∂q vanishes at rest."""
    m = Model(3)
    beam = add_body_beam_line(m, "fp_beam3d_24", 4, (0, 0, 0), (1.0, 0, 0), b=0.01, h=0.02, E=2.1e11, nu=0.3,
                              rho=7850.0)
    m.clamp(beam.first)
    a = 3e-4
    m.add_material_damping(m.element_sets[0], a)
    s = m.build()
    Dq, Dv = damping.of(s).jacobian_matrices(s.q0, np.zeros(s.n))
    K = s.stiffness_matrix()
    assert abs(Dv - a * K).max() <= 1e-12 * abs(a * K).max()
    assert abs(Dq).max() == 0.0


@pytest.mark.parametrize("engine", ENGINES)
def test_energy_balance_closes_with_the_dissipated_energy(engine):
    m, beam = builders.pendulum(8, element="planar_beam_gi")
    m.add_material_damping(m.element_sets[0], {"axial": 2e-3, "bending": 5e-2})
    m.add_rayleigh_damping(0.3, 0.0)
    s = m.build()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no EnergyBalanceWarning
        res = integrate(s, 1.0, 1e-3, rho_inf=1.0, scheme="newmark", engine=engine)
    Ed = res.dissipated
    assert np.all(np.diff(Ed) >= -1e-15) and Ed[-1] > 0.05 * res.energy_scale()
    E = res.total_energy
    # without the dissipated energy the balance is off by E_d; with it, closed to the time-step error
    assert abs(E[-1] - E[0]) > 0.9 * Ed[-1]
    assert res.energy_drift() < 2e-3 * Ed[-1]


def test_engines_take_the_same_iterations_with_damping():
    if not available():
        pytest.skip("native engine not built")
    m, beam = builders.cantilever(8, element="planar_beam_gi", gravity=True)
    m.add_material_damping(m.element_sets[0], {"axial": 1e-4, "bending": 2e-3})
    m.add_rayleigh_damping(0.5, 1e-5)
    s = m.build()
    tip = s.index(beam.last, "r", 1)
    runs = [integrate(s, 0.05, 2e-4, outputs=[tip], engine=e, rho_inf=0.8) for e in ("python", "native")]
    eng = instance(s, NativeEngine)
    eng.use_fast_paths = False
    try:
        runs.append(integrate(s, 0.05, 2e-4, outputs=[tip], engine="native", rho_inf=0.8))
    finally:
        eng.use_fast_paths = True
    ref = runs[0]
    for r in runs[1:]:
        assert (r.steps, r.newton_iterations, r.factorizations) == (ref.steps, ref.newton_iterations, ref.factorizations)
        np.testing.assert_allclose(r.outputs, ref.outputs, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(r.dissipated, ref.dissipated, rtol=1e-8, atol=1e-15)
        np.testing.assert_allclose(r.final.v, ref.final.v, rtol=1e-8, atol=1e-9 * np.abs(ref.final.v).max())


def test_damping_force_is_the_velocity_gradient_of_the_dissipation_potential():
    m, _ = builders.cantilever(3, element="spatial_cable_gi", m=3)
    m.add_material_damping(m.element_sets[0], {"axial": 1e-3, "bending": 4e-3})
    m.add_rayleigh_damping(0.2, 1e-5)
    s = m.build()
    d = damping.of(s)
    rng = np.random.default_rng(0)
    q = s.q0 + 0.05 * rng.normal(size=s.n)
    v = rng.normal(size=s.n)
    v[s.fixed_idx] = 0.0
    D = d.force(q, v)
    h = 1e-6
    for i in s.free[::3]:
        e = np.zeros(s.n)
        e[i] = h
        assert (d.potential(q, v + e) - d.potential(q, v - e)) / (2 * h) == pytest.approx(D[i], rel=1e-6, abs=1e-9)
    assert d.power(q, v) == pytest.approx(2 * d.potential(q, v), rel=1e-12)


def test_bad_damping_input_is_refused():
    m, _ = builders.cantilever(2, element="planar_beam_gi")
    es = m.element_sets[0]
    for bad in (-1e-3, float("nan"), float("inf"), "x"):
        with pytest.raises(ModelError, match="material damping α of term"):
            m.add_material_damping(es, bad)
    with pytest.raises(ModelError, match="has no energy term 'shear'"):
        m.add_material_damping(es, {"shear": 1e-3})
    p, _ = builders.plate("bfs_plate", 2)
    with pytest.raises(ModelError, match="no Kelvin–Voigt damping kernels.*add_rayleigh_damping"):
        p.add_material_damping(p.element_sets[0], 1e-3)


def test_multiplier_systems_refuse_damping_clearly():
    m = Model(2)
    b = bodies.add_rigid_body(m, 1.0, 0.1, r=(0.0, -0.5), frame=-math.pi / 2)
    m.add_gravity((0, -9.81))
    joints.revolute(m, None, b, (0.0, 0.0))
    m.add_rayleigh_damping(0.1, 0.0)
    with pytest.raises(SettingsError, match="physical damping .* not supported with rigid bodies"):
        integrate(m.build(), 0.01, 1e-3)


def test_petsc_engine_refuses_damping():
    pytest.importorskip("petsc4py")
    m, _ = builders.cantilever(2, element="planar_beam_gi")
    m.add_rayleigh_damping(0.1, 0.0)
    with pytest.raises(SettingsError, match="no damping"):
        integrate(m.build(), 0.01, 1e-3, engine="petsc")


def test_kelvin_voigt_cable_matches_exudyn_ancfcable2d_with_damping():
    """Exudyn's ANCFCable2D with axialDamping and bendingDamping (the same strains, points and scheme:
    benchmarks/compare_exudyn_damping.py) against planar_beam_gi with α = coefficient / stiffness."""
    pytest.importorskip("exudyn")
    import os
    import sys
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "benchmarks"))
    import compare_exudyn_damping as cmp
    exu, anc = cmp.exudyn_side(4, 0.3, 1e-3, 0.9), cmp.ancfgen_side(4, 0.3, 1e-3, 0.9)
    assert math.hypot(exu["x"][-1] - anc["x"][-1], exu["y"][-1] - anc["y"][-1]) < 1e-9
    assert anc["energy_change"] == pytest.approx(exu["energy_change"], rel=1e-8)
