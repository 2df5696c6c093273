"""The native engine's C loops (its declared fast paths) take the same iterations as the shared loops
of runtime/solvers/ run over the same engine's primitives (``use_fast_paths = False``), and both
reach the analytic answer: an equivalence test of the two codings of one algorithm, with the
physics checked beside it (Euler–Bernoulli deflection, the pendulum's energy balance)."""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.mesh import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.static import solve_static

E, A, I, RHO = 2.1e11, 1e-4, 1e-4 ** 2 / 12, 7850.0


def _both(system, run):
    """run(system) with the native engine's fast path, then with the shared loop on its primitives."""
    fast = run(system)
    eng = system.engines["native"]
    eng.use_fast_paths = False
    try:
        shared = run(system)
    finally:
        eng.use_fast_paths = True
    return fast, shared


@pytest.mark.parametrize("newton", ["full", "modified"])
def test_static_fast_path_takes_the_shared_loops_iterations(newton):
    m = Model(2)
    L, P = 1.0, -5.0  # tip deflection ~1 % of L: the linear formula holds to ~1e-4
    beam = add_beam_line(m, "planar_beam", 8, (0, 0), (L, 0), E=E, A=A, I=I, rho=RHO)
    m.clamp(beam.first)
    m.add_nodal_force(beam.last, (0.0, P))
    s = m.build()
    fast, shared = _both(s, lambda s: solve_static(s, load_steps=3, engine="native", newton=newton))
    assert [(h.load_factor, h.iteration) for h in fast.history] == [(h.load_factor, h.iteration) for h in shared.history]
    np.testing.assert_allclose([h.increment for h in fast.history], [h.increment for h in shared.history],
                               rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(fast.q, shared.q, rtol=0, atol=1e-13)
    tip = fast.q[s.index(beam.last, "r", 1)]
    assert abs(tip - P * L ** 3 / (3 * E * I)) < 1e-3 * abs(P * L ** 3 / (3 * E * I))  # small-deflection beam


@pytest.mark.parametrize("newton, h, max_iter", [("full", 1e-3, 12), ("modified", 1e-3, 12), ("modified", 4e-3, 4)])
def test_dynamic_fast_path_takes_the_shared_loops_iterations(newton, h, max_iter):
    """A flexible pendulum released from rest; the last case fails steps on purpose (4 iterations at
    a large step), so the step reduction is compared too."""
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", 8, (0, 0), (1.2, 0), E=0.7e6, A=0.0018, I=1.215e-8, rho=5540.0)
    m.pin(beam.first)
    m.add_gravity((0, -9.81))
    s = m.build()
    out = [s.index(beam.last, "r", 1)]
    fast, shared = _both(s, lambda s: integrate(s, 0.2, h, newton=newton, max_iter=max_iter, outputs=out,
                                                engine="native", refresh="reference"))
    assert (fast.steps, fast.newton_iterations, fast.factorizations, fast.step_reductions) == \
        (shared.steps, shared.newton_iterations, shared.factorizations, shared.step_reductions)
    if max_iter == 4:
        assert fast.step_reductions > 0
    np.testing.assert_allclose(fast.final.q, shared.final.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.total_energy, shared.total_energy, rtol=0, atol=1e-9 * np.max(np.abs(fast.gravity)))
    # the physics: released from rest, kinetic + strain + gravity stays at its start (numerical damping
    # of ρ∞ = 0.9 takes a little)
    E0 = fast.total_energy[0]
    assert np.max(np.abs(fast.total_energy - E0)) < 5e-3 * np.max(np.abs(fast.gravity))
