"""The optional symengine CSE backend gives kernels numerically equal to the pre-CSE formulas."""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.generator.derive import derive
from ancfgen.generator.pipeline import generate, write
from ancfgen.generator.reference import ReferenceElement
from ancfgen.generator.registry import builtin_specs
from ancfgen.generator.transform import transform
from ancfgen.runtime.element import Element


@pytest.mark.parametrize("name", ["planar_beam", "spatial_cable"])
def test_symengine_cse_matches_pre_cse_formulas(name, tmp_path):
    pytest.importorskip("symengine")
    spec, src = builtin_specs()[name]
    g = generate(spec, src, cse="symengine")
    assert g.rendered.manifest["cse_backend"] == "symengine"
    el = Element(write(g, tmp_path))
    ref = ReferenceElement(derive(transform(spec)))
    rng = np.random.default_rng(5)
    par = np.array([0.7, 1e3, 2.0, 1.0])
    for _ in range(4):
        q = rng.standard_normal(el.ndof)
        e0 = np.abs(0.1 * rng.standard_normal(el.n_measures))
        f, K = el.force_jacobian(q, e0, par)
        fr, Kr = ref.force_jacobian(q, e0, par)
        assert np.max(np.abs(f[0] - fr)) <= 1e-12 * np.max(np.abs(fr))
        assert np.max(np.abs(K[0] - Kr)) <= 1e-12 * np.max(np.abs(Kr))
        assert el.energy(q, e0, par)[0] == pytest.approx(ref.energy(q, e0, par), rel=1e-12)


def test_unknown_backend_is_refused():
    spec, src = builtin_specs()["planar_beam"]
    with pytest.raises(ValueError, match="CSE backend"):
        generate(spec, src, cse="maxima")


@pytest.mark.parametrize("name", ["spatial_cable_gi", "morley_triangle"])  # a magnitude term; a triangle's constants
def test_reference_evaluator_is_the_same_with_and_without_symengine(name, monkeypatch):
    """generator/reference.py builds its functions with symengine when installed, else with sympy's
    printer: both evaluate the same pre-CSE formulas, so they agree to round-off."""
    pytest.importorskip("symengine")
    import sys
    d = derive(transform(builtin_specs()[name][0]))
    with_se = ReferenceElement(d)
    monkeypatch.setitem(sys.modules, "symengine", None)  # import symengine → ImportError
    without = ReferenceElement(d)
    rng = np.random.default_rng(2)
    par = 1.0 + rng.uniform(0, 1, len(with_se.params))
    if name == "morley_triangle":  # a counter-clockwise triangle, edge signs ±1
        par[:9] = [0.2, 0.1, 1.3, 0.4, 0.2, 1.0, 1.0, -1.0, 1.0]
    for e0_zero in (True, False):
        q = rng.standard_normal(with_se.ndof)
        e0 = np.zeros(with_se.n_measures) if e0_zero else np.abs(0.1 * rng.standard_normal(with_se.n_measures))
        f1, K1 = with_se.force_jacobian(q, e0, par)
        f2, K2 = without.force_jacobian(q, e0, par)
        assert np.max(np.abs(f1 - f2)) <= 1e-12 * np.max(np.abs(f2)) and np.max(np.abs(f2)) > 0
        assert np.max(np.abs(K1 - K2)) <= 1e-12 * np.max(np.abs(K2))
        assert with_se.energy(q, e0, par) == pytest.approx(without.energy(q, e0, par), rel=1e-12)
        assert np.allclose(with_se.measures(q, par), without.measures(q, par), rtol=1e-12, atol=0)
    assert np.allclose(with_se.mass(par), without.mass(par), rtol=1e-13, atol=0)
    g = np.array([0.0, 0.0, -9.81])[-with_se.m:]
    assert np.allclose(with_se.distributed_load(par, g), without.distributed_load(par, g), rtol=1e-13, atol=0)
