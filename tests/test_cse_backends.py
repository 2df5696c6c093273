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
