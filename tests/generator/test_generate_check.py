"""``ancfgen generate --check``: re-generate and compare with the element folders, byte for byte
under the sympy and CSE backend the files came from, numerically otherwise (generator.sync, the
comparison the demo's generate rows use)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from ancfgen.generator.pipeline import generate
from ancfgen.generator.registry import builtin_specs
from ancfgen.generator.sync import compare_generated
from ancfgen.runtime.element import _package_generated

from test_cli import ancfgen


def test_in_sync_byte_for_byte():
    r = ancfgen("generate", "planar_beam", "--check", "--quiet", "--jobs", "1")
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "planar_beam: in sync — 4/4 files identical; byte for byte" in r.stdout
    assert r.stdout.splitlines()[-1] == "all 1 in sync"
    assert str(_package_generated()) in r.stdout  # says what it compared with


def test_a_changed_file_is_out_of_sync_and_named(tmp_path):
    shutil.copytree(_package_generated() / "planar_beam", tmp_path / "planar_beam")
    f = tmp_path / "planar_beam" / "formulas.md"
    f.write_text(f.read_text(encoding="utf-8") + "\n", encoding="utf-8")
    r = ancfgen("generate", "planar_beam", "--check", "--quiet", "--jobs", "1", "--out", str(tmp_path))
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "planar_beam: OUT OF SYNC — 3/4 files identical" in r.stdout and "formulas.md" in r.stdout
    assert "ancfgen generate planar_beam --out DIR" in r.stdout.splitlines()[-1]
    assert f.read_text(encoding="utf-8").endswith("\n\n")  # --check writes nothing


def test_other_cse_text_is_compared_numerically():
    # symengine's CSE orders the temporaries differently, as another sympy release may: the text
    # differs, the kernels compute the same numbers
    r = ancfgen("generate", "planar_beam", "--check", "--quiet", "--jobs", "1", "--cse", "symengine")
    assert r.returncode == 0, (r.stdout, r.stderr)
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("planar_beam:"))
    assert line.startswith("planar_beam: in sync — max relative difference") and "planar_beam.c" in line
    value = float(line.split("max relative difference ")[1].split()[0])
    assert value <= 1e-11


def test_numeric_comparison_fails_for_different_kernels():
    # planar_beam's formulas (Green strain) against planar_beam_gi's kernels (|r'| − 1): same DOFs,
    # different energy; the texts differ, so the comparison is numeric and must fail
    spec, src = builtin_specs()["planar_beam"]
    g = generate(spec, src, cse="symengine")
    r = compare_generated(g, _package_generated() / "planar_beam_gi", cse="symengine")
    assert r.mode == "numeric" and not r.ok and r.value > 1e-6, r
    assert "shipped kernels differ" in r.note


def test_user_prototype_against_an_empty_folder(tmp_path):
    proto = Path(__file__).resolve().parents[2] / "docs" / "examples" / "quintic_hermite.py"
    r = ancfgen("generate", str(proto), "--check", "--quiet", "--jobs", "1", "--out", str(tmp_path))
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "OUT OF SYNC" in r.stdout and "holds no generated element" in r.stdout
    assert list(tmp_path.iterdir()) == []


def test_user_prototype_needs_out():
    proto = Path(__file__).resolve().parents[2] / "docs" / "examples" / "quintic_hermite.py"
    r = ancfgen("generate", str(proto), "--check")
    assert r.returncode != 0 and "--check compares with the folders in DIR" in r.stderr


def test_the_manifest_records_what_the_comparison_needs():
    man = json.loads((_package_generated() / "planar_beam" / "manifest.json").read_text(encoding="utf-8"))
    assert "sympy_version" in man and "cse_backend" not in man  # generated/ is made with sympy's CSE
