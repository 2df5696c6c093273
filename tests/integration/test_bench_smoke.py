"""Smoke test of benchmarks/compare_exudyn.py: the smallest case of each kind, one run, no timing checks.

The ancfgen side always runs (CI does not install the ``bench`` extra); with Exudyn importable the
like-with-like rows (planar_beam_gi vs ObjectANCFCable2D, acm_plate vs ObjectANCFThinPlate) must
agree to the tolerances below — the two codes discretise the same energy with the same shape
functions and quadrature (plates: 5 × 5 Exudyn points against 4 × 4 / 3 × 3 here) and both stop
on a 1e-10 Newton increment.
"""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks"


def _have_exudyn() -> bool:
    if importlib.util.find_spec("exudyn") is None:
        return False
    try:
        import exudyn  # noqa: F401
    except ImportError:
        return False
    return True


HAVE_EXUDYN = _have_exudyn()
KINDS = {"static_gravity", "elastica_k10", "pendulum_modified", "pendulum_full", "eigen", "plate_clamped"}
# like-with-like agreement (ancfgen vs Exudyn), per case: (absolute or relative, tolerance)
TOLERANCE = {
    "static_gravity": ("abs", 1e-9),  # m, tip of a 1 m cantilever (deflection 5.5 mm)
    "elastica_k10": ("abs", 1e-9),  # m, tip (deflection 0.81 m)
    "pendulum_modified": ("abs", 1e-8),  # m, tip after 1000 generalized-α steps
    "pendulum_full": ("abs", 1e-8),
    "eigen": ("rel", 1e-8),  # Exudyn's dense eigh loses ~6e-10 of f1 to round-off
    "plate_clamped": ("rel", 1e-6),  # centre deflection; the quadratures differ slightly
}


@pytest.fixture(scope="module")
def compare():
    sys.path.insert(0, str(BENCH))
    try:
        import compare_exudyn
        yield compare_exudyn
    finally:
        sys.path.remove(str(BENCH))


@pytest.fixture(scope="module")
def ancfgen_only(compare):
    return compare.run(reps=1, smoke=True, with_exudyn=False, skip=("scaling", "profile"), log=lambda *a: None)


def _check_structure(out: dict, with_exudyn: bool) -> None:
    assert {"meta", "rows", "kernels", "targets_check"} <= set(out)
    assert out["meta"]["criterion"].startswith("increment 1e-10")
    rows = out["rows"]
    assert {r["case"] for r in rows} == KINDS
    for r in rows:
        assert {"case", "n", "element", "criterion", "quantity", "ancfgen", "like_with_like", "reference"} <= set(r)
        t = r["ancfgen"]["time"]
        assert 0 < t["min"] <= t["median"] <= t["max"]
        assert all(isinstance(v, float) for v in r["ancfgen"]["value"])
        if with_exudyn:
            assert {"exudyn", "speedup", "difference"} <= set(r)
            assert r["speedup"] > 0
        else:
            assert "exudyn" not in r and "speedup" not in r
    assert {r["element"] for r in rows if r["like_with_like"]} == {"planar_beam_gi", "acm_plate"}
    assert {k["element"] for k in out["kernels"]} >= {"planar_beam", "planar_beam_gi"}
    for k in out["kernels"]:
        assert k["force_us"] > 0 and k["force_jacobian_us"] > 0
    json.loads(json.dumps(out, default=float))  # the --json content is serialisable


def test_ancfgen_side_structure(ancfgen_only):
    _check_structure(ancfgen_only, with_exudyn=False)


def test_ancfgen_results_are_physical(ancfgen_only, compare):
    """The like-with-like element against the independent references (no Exudyn needed)."""
    rows = {(r["case"], r["element"], r.get("variant", "")): r for r in ancfgen_only["rows"]}
    el = rows[("elastica_k10", "planar_beam_gi", "")]
    assert el["reference"]["continuum model"]["ancfgen"] < 1e-4  # n = 16 against Reissner's elastica
    eig = rows[("eigen", "planar_beam_gi", "")]
    assert eig["reference"]["Hermite FEM, same mesh"]["ancfgen"] < 1e-9
    grav = rows[("static_gravity", "planar_beam_gi", "")]
    assert grav["ancfgen"]["value"][1] == pytest.approx(-5.5006e-3, rel=1e-3)
    pend_gi = rows[("pendulum_modified", "planar_beam_gi", "")]["ancfgen"]["value"]
    pend_paper = rows[("pendulum_modified", "planar_beam", "")]["ancfgen"]["value"]
    full_gi = rows[("pendulum_full", "planar_beam_gi", "")]["ancfgen"]["value"]
    assert pend_gi == pytest.approx(full_gi, abs=1e-8)  # modified and full Newton: same solution
    assert abs(pend_gi[1] - pend_paper[1]) > 0.05  # the formulations differ at ~10 % strain (README)


def test_cli_writes_json(tmp_path, compare):
    out = tmp_path / "table.json"
    assert compare.main(["--smoke", "--no-exudyn", "--skip", "kernels", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert {r["case"] for r in data["rows"]} == KINDS


@pytest.mark.skipif(not HAVE_EXUDYN, reason="exudyn is not installed (pip install '.[bench]')")
def test_like_with_like_agrees_with_exudyn(compare):
    out = compare.run(reps=1, smoke=True, with_exudyn=True, skip=("scaling", "profile", "kernels"), log=lambda *a: None)
    _check_structure(dict(out, kernels=[{"element": e, "force_us": 1.0, "force_jacobian_us": 1.0}
                                        for e in ("planar_beam", "planar_beam_gi")]), with_exudyn=True)
    for r in out["rows"]:
        if not r["like_with_like"]:
            continue
        kind, tol = TOLERANCE[r["case"]]
        a, e = r["ancfgen"]["value"], r["exudyn"]["value"]
        if kind == "abs":
            assert r["difference"] == pytest.approx(0, abs=tol), (r["case"], a, e)
        else:
            assert a == pytest.approx(e, rel=tol), (r["case"], a, e)


def test_plates_at_scale_children_run(tmp_path):
    """benchmarks/plates_at_scale.py's measurements at the smallest size: the clamped plate's centre
    deflection against the Kirchhoff series w = α q a⁴ / D (Timoshenko & Woinowsky-Krieger, Table 35:
    α = 0.00126532), and the dynamics child on a 4 × 4 plate."""
    sys.path.insert(0, str(BENCH))
    import plates_at_scale as pas
    r = pas.child_static("bfs_plate", 8)
    p = pas.PLATE
    D = p["E"] * p["h"] ** 3 / (12 * (1 - p["nu"] ** 2))
    w_ref = -0.00126532 * p["rho"] * p["h"] * pas.G * p["a"] ** 4 / D
    assert abs(r["w"] / w_ref - 1) < 1e-3 and r["iterations"] >= 2
    d = pas.child_dynamic("acm_plate", 4, 0.005)
    assert d["steps"] == 5 and d["w"] < 0
    assert pas.fit([1, 2, 4], [3, 6, 12]) == pytest.approx(1.0)


def _beam3d():
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    import compare_exudyn_beam3d
    return compare_exudyn_beam3d


def test_beam3d_ancfgen_side_against_the_elastica():
    """benchmarks/compare_exudyn_beam3d.py, ancfgen side (runs without Exudyn): the static case on 16
    elements is within 1e-3 L of the elastica (measured 7.0e-4 L), and the pendulum fell (tip z < −1 m)."""
    cb = _beam3d()
    from ancfgen.examples.references import elastica_tip_load
    r = cb.anc_static(16)
    assert cb.rel_error(r["tip"], elastica_tip_load(1.0), 1.0) < 1e-3
    cb_p = cb.anc_pendulum(4)
    assert cb_p["tip"][1] < -1.0


@pytest.mark.skipif(not HAVE_EXUDYN, reason="Exudyn not installed (the [bench] extra)")
def test_beam3d_exudyn_side_and_its_singular_mass_matrix():
    """The Exudyn side of the same script: ObjectANCFBeam's static tip on 16 elements within 1e-3 L of the
    elastica (measured 4.2e-4 L); and its mass matrix is singular as the script's docstring says — rank 18 of
    27 coordinates on two elements (the section-deformation coordinates carry no mass), where ancfgen's
    ∫ ρ SᵀS dV is positive definite."""
    import numpy as np
    cb = _beam3d()
    from ancfgen.examples.references import elastica_tip_load
    r = cb.exu_static(16, 1e-8)
    assert cb.rel_error(r["tip"], elastica_tip_load(1.0), 1.0) < 1e-3
    exu, mbs, _ = cb.exu_model(2, cb.PEND, True)
    M = np.asarray(exu.solver.ComputeLinearizedSystem(mbs, cb._exu_settings(1e-10))[0])
    assert M.shape == (27, 27) and np.linalg.matrix_rank(M) == 18
    s, _ = cb.anc_model(2, cb.PEND, True)
    assert np.linalg.eigvalsh(s.M.toarray()).min() > 0
    rows = [dict(case="x", n=2, exudyn="Exudyn 1e-8", exu_ms=1.0, anc_ms=0.5, ratio=2.0, exu_err=1e-3, anc_err=2e-3,
                 exu_iter=3, anc_iter=4)]
    assert "2.0x" in cb.table(rows)
