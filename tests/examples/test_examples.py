"""Every example runs and every row with a tolerance is within it (each row compares with an
independent reference: Euler–Bernoulli, the elastica BVP, βL roots, the Hermite FEM mesh, the
planar element, or an h² rate); and the demo — the README's main command — runs end to end."""
from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from ancfgen.examples.demo import EXAMPLES


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_rows_within_tolerance(name, tmp_path):
    pytest.importorskip("matplotlib")
    mod = importlib.import_module(f"ancfgen.examples.{name}")
    rows = mod.run(tmp_path, quick=True)
    assert rows
    bad = [f"{r.case}: {r.result} vs {r.reference} (error {r.error:.2e} > {r.tolerance})" for r in rows if not r.ok]
    assert not bad, bad
    assert list(tmp_path.glob("*.png")), "the example wrote no plot"


def test_demo_command_runs(tmp_path):
    out = tmp_path / "demo"
    p = subprocess.run([sys.executable, "-m", "ancfgen.generator.cli", "demo", "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert "rows within tolerance" in p.stdout
    assert (out / "results.txt").is_file()
