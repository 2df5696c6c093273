"""Every example runs and every row with a tolerance is within it (each row compares with an
independent reference: Euler–Bernoulli, the elastica BVP, βL roots, the Hermite FEM mesh, the
planar element, or an h² rate); and the demo — the README's main command — runs end to end.

The demo runs every example (``--quick``) in its workers, so the examples run once, inside the
demo: each example's test reads that example's rows from the demo's results.json and looks for
its plots in the demo's folder (running them again here cost ~20 s CPU, issue 26)."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from ancfgen.examples._report import Row
from ancfgen.examples.demo import EXAMPLES

# The plots each example writes with quick=True (examples/*.py)
PLOTS = {"cantilever_gravity": ["cantilever_gravity.png"], "elastica": ["elastica.png", "elastica_convergence.png"],
         "pendulum": ["pendulum_energy.png", "pendulum_tip.png", "pendulum_drift.png"],
         "cantilever_frequencies": ["cantilever_modes.png"],
         "spatial_cable": ["spatial_cable_tip.png", "spatial_cable_energy.png", "spatial_cable_topview.png"],
         "plate": ["plate_convergence.png", "plate_pressure.png"], "timoshenko": ["timoshenko.png"],
         "multibody": ["slider_crank_reactions.png", "slider_crank_rod.png"]}


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """One ``ancfgen demo --quick`` for the module (its tests share one xdist worker: conftest.py)."""
    out = tmp_path_factory.mktemp("demo")
    p = subprocess.run([sys.executable, "-m", "ancfgen.generator.cli", "demo", "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=900)
    return out, p


def test_every_example_has_its_plots_listed():
    assert sorted(PLOTS) == sorted(EXAMPLES)


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_rows_within_tolerance(name, demo):
    out, p = demo
    assert (out / "results.json").is_file(), p.stdout[-3000:] + p.stderr[-3000:]
    rows = [Row(**r) for r in json.loads((out / "results.json").read_text(encoding="utf-8"))[f"example {name}"]]
    assert rows
    # Row.ok again from the numbers (not the demo's flag): the reference and the tolerance are the example's
    bad = [f"{r.case}: {r.result} vs {r.reference} (error {r.error:.2e} > {r.tolerance})" for r in rows
           if r.tolerance is not None and not (math.isfinite(r.error) and r.error <= r.tolerance)]
    assert not bad, bad
    pytest.importorskip("matplotlib")  # the demo draws no plots without it
    missing = [f for f in PLOTS[name] if not (out / f).is_file()]
    assert not missing, f"the example wrote no {missing}"


def test_demo_command_runs(demo):
    out, p = demo
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert "rows within tolerance" in p.stdout
    assert (out / "results.txt").is_file()
