"""The eigen solver's paths (runtime/solvers/eigen.py) each against the Hermite beam FEM and the
cantilever's βL roots: the dense whole problem (blocks=False), the block split, the sparse
shift-invert (the block path and shift-invert are also in test_runtime and test_eigen_blocks)."""
from __future__ import annotations

import numpy as np
import pytest

import builders
from ancfgen.examples import references as ref
from ancfgen.runtime.eigen import natural_frequencies

EI = builders.STRIP["E"] * builders.STRIP["I"]
RHOA = builders.STRIP["rho"] * builders.STRIP["A"]


@pytest.mark.parametrize("kw", [dict(dense=True, blocks=False), dict(dense=True, blocks=True),
                                dict(dense=False, blocks=False)])
def test_every_eigen_path_gives_the_hermite_fem_and_beta_L_frequencies(kw):
    n = 10
    m, _ = builders.cantilever(n)
    f = natural_frequencies(m.build(), 4, **kw).frequencies_hz
    np.testing.assert_allclose(f, ref.hermite_fem_frequencies_hz(n, 1.0, EI, RHOA, 4), rtol=1e-9)
    np.testing.assert_allclose(f[:2], ref.cantilever_frequencies_hz(2, 1.0, EI, RHOA), rtol=1e-4)
