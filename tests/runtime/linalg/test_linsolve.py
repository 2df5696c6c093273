"""The sparse factorisations of runtime/linalg (CHOLMOD's Cholesky, SuperLU's LU) each against the
Navier series: the simply supported square plate under uniform pressure, solved on each path."""
from __future__ import annotations

import pytest

import builders
from ancfgen.examples import references as ref
from ancfgen.runtime import sparse
from ancfgen.runtime.static import solve_static

E, NU, H = 2.1e11, 0.3, 0.01
D = E * H**3 / (12 * (1 - NU**2))


@pytest.mark.parametrize("solver", ["cholmod", "superlu"])
def test_each_sparse_factorisation_gives_the_navier_centre_deflection(solver, monkeypatch):
    if solver == "cholmod" and not sparse.available():
        pytest.skip("CHOLMOD not installed (libsuitesparse-dev)")
    monkeypatch.setenv("ANCFGEN_SPARSE", solver)
    m, mesh = builders.plate("bfs_plate", 8, edges="ssss", E=E, nu=NU, h=H, rhoh=7850.0 * H)
    m.add_distributed_load(mesh.elements, (0.0, 0.0, -1.0))
    s = m.build()
    assert s.pattern.solver == solver
    r = solve_static(s, engine="python")
    w = -r.q[s.index(mesh.node_at(0.5, 0.5), "r", 2)]
    assert w == pytest.approx(ref.ss_plate_center_deflection_uniform(1.0, 1.0, D), rel=1e-4)
