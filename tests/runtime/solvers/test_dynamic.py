"""The time loop (runtime/solvers/dynamic.py, runtime/engines/python.py and native/) against physics,
for each serial engine: a run whose steps are reduced (Newton fails at the requested h) still swings
with the period of the rigid pendulum, the recorded energies are the pendulum's, and the CSV written
during a run holds exactly the recorded rows."""
from __future__ import annotations

import csv
import math
import warnings

import numpy as np
import pytest
from scipy.special import ellipk

import builders
from ancfgen.runtime.dynamic import integrate

G = 9.81


def test_step_reduction_keeps_the_rigid_pendulum_period_and_energies(engine):
    """A stiff 1 m steel strip pinned at one end, released horizontal: a physical pendulum of
    quarter period (T₀/4)(2/π)K(sin²45°), T₀ = 2π√(2L/3g). With h = 50 ms and 6 Newton iterations
    steps fail and are halved; the tip still crosses the vertical at the quarter period, where the
    centre of mass has fallen L/2: ΔV = −mgL/2 and T ≈ mgL/2."""
    m, beam = builders.pendulum(8, L=1.0, **builders.STRIP)
    s = m.build()
    x_tip = s.index(beam.last, "r", 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ρ∞ = 0.5 damps the strip's vibrations on purpose
        r = integrate(s, 0.55, 0.05, rho_inf=0.5, max_iter=6, newton="full", outputs=[x_tip], engine=engine)
    assert r.step_reductions > 0
    x = r.outputs[:, 0]
    k = int(np.argmax(x < 0))
    t_quarter = r.t[k - 1] + (r.t[k] - r.t[k - 1]) * x[k - 1] / (x[k - 1] - x[k])
    T0 = 2 * math.pi * math.sqrt(2 * 1.0 / (3 * G))
    assert t_quarter == pytest.approx(T0 / 4 * 2 / math.pi * ellipk(0.5), rel=5e-3)
    mgL2 = builders.STRIP["rho"] * builders.STRIP["A"] * 1.0 * G * 1.0 / 2
    j = k if abs(x[k]) < abs(x[k - 1]) else k - 1  # the saved state nearest the vertical
    assert r.gravity[j] - r.gravity[0] == pytest.approx(-mgL2, rel=1e-2)
    assert r.kinetic[j] == pytest.approx(mgL2, rel=2e-2) and r.kinetic[0] == 0.0


def test_csv_written_during_a_run_has_exactly_the_recorded_rows(engine, tmp_path):
    m, beam = builders.pendulum(4)
    s = m.build()
    out = [s.index(beam.last, "r", 0), s.index(beam.last, "r", 1)]
    path = tmp_path / "run.csv"
    r = integrate(s, 0.1, 5e-3, rho_inf=1.0, outputs=out, save_every=3, output_file=path, engine=engine)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t"] + r.output_labels + ["kinetic", "strain", "gravity"]
    table = np.array(rows[1:], dtype=float)
    recorded = np.column_stack([r.t, r.outputs, r.kinetic, r.strain, r.gravity])
    assert table.shape == recorded.shape == (1 + math.ceil(20 / 3), 6)  # t = 0, every 3rd step, the last
    np.testing.assert_array_equal(table, recorded)
