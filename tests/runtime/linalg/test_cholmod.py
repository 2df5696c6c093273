"""The sparse path for 2-D meshes: the vectorised pattern, CHOLMOD's Cholesky and its fallbacks.

References: the assembled matrix against scipy's COO sum of the same element blocks; CHOLMOD's
solutions against scipy's spsolve of the same matrix; a plate solve against the SuperLU path.
"""
from __future__ import annotations

import logging

import numpy as np
import pytest
import scipy.sparse as sps
from scipy.sparse.linalg import spsolve

import builders
from ancfgen.runtime import linsolve, sparse
from ancfgen.runtime.errors import SingularModelError
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge, support_edge
from ancfgen.runtime.static import solve_static

needs_cholmod = pytest.mark.skipif(not sparse.available(), reason="CHOLMOD not installed (libsuitesparse-dev)")


def _plate(n=4, element="acm_plate", edges=("left", "right", "bottom", "top"), clamp=True):
    kind = "c" if clamp else "s"
    return builders.plate(element, n, edges="".join(kind if e in edges else "f" for e in builders.EDGES),
                          gravity=9.81, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)


def test_pattern_positions_assemble_the_coo_sum():
    """Random element blocks scattered through Pattern.index equal scipy's COO sum of the same blocks
    on the free coordinates (fixed ones dropped), for a mesh whose pattern is not banded."""
    m, _ = _plate(6, "bfs_plate", edges=("left", "bottom"))
    s = m.build()
    assert not s.pattern.banded
    rng = np.random.default_rng(1)
    blocks = [rng.standard_normal((st.n, st.el.ndof, st.el.ndof)) for st in s.sets]
    A = s.pattern.to_sparse(s.pattern.assemble(blocks)).toarray()
    rows, cols, vals = [], [], []
    for st, B in zip(s.sets, blocks):
        red = s.reduced[st.dof_map]
        nd = st.el.ndof
        r, c = np.repeat(red, nd, axis=1).ravel(), np.tile(red, (1, nd)).ravel()
        keep = (r >= 0) & (c >= 0)
        rows.append(r[keep]); cols.append(c[keep]); vals.append(B.reshape(-1)[keep])
    ref = sps.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=A.shape).toarray()
    np.testing.assert_allclose(A, ref, rtol=0, atol=1e-12)
    assert s.pattern.csc_indptr[-1] == s.pattern.nnz == np.count_nonzero(ref)


@needs_cholmod
@pytest.mark.equivalence
def test_cholmod_solves_as_spsolve_and_reuses_its_analysis():
    """Equivalence: checks that CHOLMOD and SuperLU (scipy's spsolve) agree, not that either is correct."""
    m, _ = _plate(5)
    s = m.build()
    p = s.pattern
    assert p.solver == "cholmod"
    chol = p.cholmod
    assert chol.lnz > p.nnz / 2 and chol.flops > 0
    rng = np.random.default_rng(2)
    _, K = s.force_and_tangent_data(s.q0)
    for scale in (1.0, 3.0):  # two numeric factorisations of one analysis
        data = K * scale + 1e3 * s.M_data
        b = rng.standard_normal(p.n)
        x = p.factor(data).solve(b)
        ref = spsolve(p.to_sparse(data).tocsc(), b)
        np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    assert p.cholmod is chol and chol.generation == 2


@needs_cholmod
def test_stale_cholmod_factor_is_refused():
    m, _ = _plate(5)
    s = m.build()
    _, K = s.force_and_tangent_data(s.q0)
    f1 = s.pattern.factor(K + s.M_data)
    assert f1.chol is not None
    s.pattern.factor(2 * K + s.M_data)
    with pytest.raises(RuntimeError, match="replaced"):
        f1.solve(np.ones(s.pattern.n))


@needs_cholmod
def test_indefinite_matrix_falls_back_to_the_pivoted_lu():
    """K − σM with σ between eigenvalues is indefinite: Cholesky refuses it, and the result is still
    the solution (checked against spsolve), by SuperLU."""
    m, _ = _plate(5)
    s = m.build()
    p = s.pattern
    _, K = s.force_and_tangent_data(s.q0)
    A = p.to_sparse(K).tocsc()
    Mr = p.to_sparse(s.M_data).tocsc()
    from scipy.sparse.linalg import eigsh
    w = eigsh(A, k=2, M=Mr, sigma=0, which="LM", return_eigenvectors=False)
    sigma = float(np.mean(np.sort(w)))
    data = K - sigma * s.M_data
    assert p.cholmod.factor(data) == sparse.INDEFINITE
    b = np.random.default_rng(3).standard_normal(p.n)
    fac = p.factor(data)
    assert fac.chol is None  # the LU did it
    np.testing.assert_allclose(fac.solve(b), spsolve(p.to_sparse(data).tocsc(), b), rtol=1e-8)


@needs_cholmod
def test_singular_model_never_passes_the_cholesky():
    """A free-floating plate (no support) is singular: CHOLMOD must not return a factor, and the error
    names free coordinates."""
    m, _ = _plate(5, edges=())
    s = m.build()
    _, K = s.force_and_tangent_data(s.q0)
    assert s.pattern.cholmod.factor(K) in (sparse.SINGULAR, sparse.INDEFINITE)
    with pytest.raises(SingularModelError, match="under-constrained.*node"):
        s.pattern.factor(K)


@needs_cholmod
def test_non_finite_matrix_is_reported():
    m, _ = _plate(5)
    s = m.build()
    _, K = s.force_and_tangent_data(s.q0)
    data = K + s.M_data
    j = s.pattern.csc_indptr[3] + np.searchsorted(s.pattern.csc_indices[s.pattern.csc_indptr[3]:], 3)
    data[j] = np.nan  # the diagonal entry of column 3
    assert s.pattern.cholmod.factor(data) == sparse.NONFINITE
    with pytest.raises(SingularModelError, match="non-finite"):
        s.pattern.factor(data)


@pytest.mark.equivalence
def test_plate_statics_cholmod_equals_superlu(monkeypatch):
    """Equivalence: checks that CHOLMOD and SuperLU agree, not that either is correct."""
    m, mesh = _plate(6, "bfs_plate")
    s = m.build()
    r1 = solve_static(s, engine="python")
    monkeypatch.setenv("ANCFGEN_SPARSE", "superlu")
    s2 = m.build()
    assert s2.pattern.solver == "superlu"
    r2 = solve_static(s2, engine="python")
    np.testing.assert_allclose(r1.q, r2.q, rtol=1e-10, atol=1e-14)


def test_missing_cholmod_is_said_once(monkeypatch, caplog):
    monkeypatch.setattr(sparse, "_missing", [])
    monkeypatch.delenv("ANCFGEN_SPARSE", raising=False)

    def fail():
        raise sparse.SparseUnavailable("cholmod.h not found")
    monkeypatch.setattr(sparse, "_module", fail)
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        assert not sparse.available() and not sparse.available()
    msgs = [r.getMessage() for r in caplog.records if "CHOLMOD" in r.getMessage()]
    assert len(msgs) == 1 and "libsuitesparse-dev" in msgs[0]
    m, _ = _plate(5)
    assert m.build().pattern.solver == "superlu"


@needs_cholmod
def test_factor_too_large_for_memory_is_refused_before_factorising(monkeypatch):
    monkeypatch.setattr(sparse, "memory_available", lambda: 1000)
    m, _ = _plate(5)
    s = m.build(check_memory=False)  # past the estimate of Model.build: the factor's own refusal is tested here
    with pytest.raises(Exception, match="needs about .* GiB"):
        s.pattern.cholmod


# ------------------------------------------------------------------ the native engine on sparse patterns

@needs_cholmod
@pytest.mark.parametrize("element", ["bfs_plate", "acm_plate"])
@pytest.mark.equivalence
def test_native_statics_on_a_plate_equals_the_python_loop(element):
    """Equivalence: checks that the native and the Python engine agree, not that either is correct.
    Large deflection (10⁴ × gravity on a thin plate): several Newton iterations, C loop vs Python."""
    m, mesh = _plate(6, element)
    m.gravity = m.gravity * 1e4
    s = m.build()
    r_py = solve_static(s, engine="python", load_steps=2)
    r_c = solve_static(s, engine="native", load_steps=2)
    assert r_c.iterations == r_py.iterations > 4
    np.testing.assert_allclose(r_c.q, r_py.q, rtol=1e-9, atol=1e-12)


@needs_cholmod
@pytest.mark.equivalence
def test_native_dynamics_on_a_plate_equals_the_python_loop():
    """Equivalence: checks that the native and the Python engine agree, not that either is correct."""
    from ancfgen.runtime.dynamic import integrate
    m, mesh = _plate(5, "acm_plate", edges=("left",))
    s = m.build()
    tip = s.index(mesh.node_at(1.0, 1.0), "r", 2)
    kw = dict(rho_inf=0.9, outputs=[tip], newton="modified")
    r_py = integrate(s, 0.02, 1e-3, engine="python", **kw)
    r_c = integrate(s, 0.02, 1e-3, engine="native", **kw)
    assert r_c.steps == r_py.steps == 20
    assert abs(r_c.outputs[-1, 0] - s.q0[tip]) > 1e-4  # it moved
    np.testing.assert_allclose(r_c.outputs, r_py.outputs, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(r_c.total_energy, r_py.total_energy, rtol=1e-8, atol=1e-9)


@needs_cholmod
def test_native_statics_continue_past_an_indefinite_tangent():
    """A plate strip clamped at x = 0 and pushed in its plane at x = L by 4× its Euler load
    π²D/(4L²) per width stays flat (no transverse load), but its tangent there is indefinite:
    CHOLMOD refuses it and the pivoted LU finishes the load step. Reference: the Python loop, which
    uses SuperLU's pivoted LU throughout."""
    from ancfgen.runtime.plate import add_edge_load
    m = Model(3)
    E, nu, h = 2.1e11, 0.3, 0.01
    mesh = add_plate_rectangle(m, "acm_plate", 8, 6, 1.0, 0.6, E=E, nu=nu, h=h, rhoh=78.5)
    clamp_edge(m, mesh, "left")
    D = E * h**3 / (12 * (1 - nu**2))
    add_edge_load(m, mesh, "right", (-4 * np.pi**2 * D / 4, 0, 0))
    s = m.build()
    assert s.pattern.solver == "cholmod"
    ref = solve_static(s, engine="python")
    r = solve_static(s, engine="native")  # CHOLMOD refuses the tangent: the pivoted LU continues
    q = r.q
    assert r.converged
    np.testing.assert_allclose(q, ref.q, rtol=1e-10, atol=1e-14)
    # the state is compressed and flat, and its tangent is not positive definite
    assert np.all(np.abs(q[2::3] - s.q0[2::3]) < 1e-12)
    _, K = s.force_and_tangent_data(q)
    assert s.pattern.cholmod.factor(K) == sparse.INDEFINITE


@needs_cholmod
def test_native_engine_names_the_free_coordinates_of_a_singular_plate():
    m, _ = _plate(6, "acm_plate", edges=())
    s = m.build()
    with pytest.raises(SingularModelError, match="under-constrained.*node"):
        solve_static(s, engine="native")


@needs_cholmod
@pytest.mark.parametrize("element", ["morley_triangle", "specht_triangle"])
@pytest.mark.equivalence
def test_native_statics_on_a_triangle_mesh_equals_the_python_loop(element):
    """Equivalence: checks that the native and the Python engine agree, not that either is correct.
    Triangle meshes number their coordinates so that a bandwidth-reducing ordering would move
    them; the compressed columns must stay in coordinate order for the native engine."""
    from ancfgen.runtime.trimesh import add_triangle_mesh, clamp_edges, structured_triangulation
    pts, tri = structured_triangulation(10, 10, 1.0, 1.0, "crossed")
    m = Model(3)
    mesh = add_triangle_mesh(m, element, pts, tri, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
    clamp_edges(m, mesh, mesh.boundary_edges())
    m.add_distributed_load(mesh.elements, (0.0, 0.0, -5e5))
    s = m.build()
    assert s.pattern.solver == "cholmod"
    r_py = solve_static(s, engine="python")
    r_c = solve_static(s, engine="native")
    assert r_c.iterations == r_py.iterations
    np.testing.assert_allclose(r_c.q, r_py.q, rtol=1e-9, atol=1e-12)


def _models_with_every_kind_of_constraint():
    """Plates with clamped edges (whole vectors fixed), rollers (single components fixed), a joint
    (shared coordinates), and a triangle mesh with mid-side vectors."""
    from ancfgen.runtime.trimesh import add_triangle_mesh, structured_triangulation, support_edges
    m1, _ = _plate(7, "bfs_plate", edges=("left", "bottom"))
    m2 = Model(3)
    mesh = add_plate_rectangle(m2, "acm_plate", 7, 6, 1.0, 0.8, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
    support_edge(m2, mesh, "left", components=(2,))
    support_edge(m2, mesh, "right", components=(0, 2))
    m2.fix(mesh.node_at(0.0, 0.0), "r")
    m3 = Model(3)
    a = add_plate_rectangle(m3, "acm_plate", 6, 6, 1.0, 1.0, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
    b = add_plate_rectangle(m3, "acm_plate", 6, 6, 1.0, 1.0, origin=(1.0, 0.0, 0.0), E=2.1e11, nu=0.3, h=0.01,
                            rhoh=78.5)
    for y in np.linspace(0, 1, 7):
        m3.joint(a.node_at(1.0, y), b.node_at(0.0, y), "pin")
    clamp_edge(m3, a, "left")
    m4 = Model(3)
    pts, tri = structured_triangulation(8, 8, 1.0, 1.0, "crossed")
    tmesh = add_triangle_mesh(m4, "morley_triangle", pts, tri, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
    support_edges(m4, tmesh, tmesh.boundary_edges())
    return [m1, m2, m3, m4]


@pytest.mark.parametrize("k", range(4))
def test_vector_block_pattern_equals_the_entry_pattern(k):
    """The pattern found on the nodal-vector graph (the build's fast path) against the one found
    entry by entry: the same compressed columns and the same assembled matrix."""
    model = _models_with_every_kind_of_constraint()[k]
    s = model.build()
    p = s.pattern
    assert not p.banded
    red_maps = [s.reduced[st.dof_map] for st in s.sets]
    assert linsolve._VectorBlocks.of(p.n, red_maps, 3) is not None  # the fast path applies
    q = linsolve.Pattern(p.n, red_maps, p.labels)  # entry by entry
    assert not q.banded
    np.testing.assert_array_equal(p.csc_indptr, q.csc_indptr)
    np.testing.assert_array_equal(p.csc_indices, q.csc_indices)
    rng = np.random.default_rng(k)
    blocks = [rng.standard_normal((st.n, st.el.ndof, st.el.ndof)) for st in s.sets]
    np.testing.assert_array_equal(p.assemble(blocks), q.assemble(blocks))


@needs_cholmod
@pytest.mark.parametrize("engine", ["python", "native"])
@pytest.mark.equivalence
def test_modified_newton_statics_reach_the_full_newton_state(engine):
    """Equivalence: checks that modified and full Newton agree, not that either is correct.
    newton='modified' keeps the factors while the increments contract: the same equilibrium as
    full Newton (to the increment tolerance), across two load steps, on a large deflection; the
    C loop and the Python loop take the same iterations."""
    m, mesh = _plate(6, "bfs_plate")
    m.gravity = m.gravity * 300  # w ≈ 0.4 h: geometrically nonlinear
    s = m.build()
    full = solve_static(s, engine=engine, load_steps=2)
    mod = solve_static(s, engine=engine, load_steps=2, newton="modified")
    iz = s.index(mesh.node_at(0.5, 0.5), "r", 2)
    assert abs(full.q[iz] - s.q0[iz]) > 0.3 * 0.01
    np.testing.assert_allclose(mod.q, full.q, rtol=1e-8, atol=1e-12)
    other = solve_static(s, engine="python" if engine == "native" else "native", load_steps=2, newton="modified")
    assert [h.iteration for h in other.history] == [h.iteration for h in mod.history]
    with pytest.raises(ValueError, match="newton 'exact'"):
        solve_static(s, newton="exact")


_THREADS_SCRIPT = r"""
import numpy as np
from ancfgen.runtime import native
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge
m = Model(3)
mesh = add_plate_rectangle(m, "bfs_plate", 9, 7, 1.0, 0.8, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
clamp_edge(m, mesh, "left")
s = m.build()
rng = np.random.default_rng(5)
q = np.ascontiguousarray(s.q0 + 1e-3 * rng.standard_normal(s.n))
f_py, K_py = s.force_and_tangent_data(q)
out = {}
with native._Lease(s) as ctx:
    ffi, lib = ctx.ffi, ctx.lib
    assert ctx.S.nthr == 2, ctx.S.nthr
    assert ctx.sets[0].ncol == 4, ctx.sets[0].ncol  # a structured quadrilateral mesh: 4 colours
    for nthr in (2, 1):
        ctx.S.nthr = nthr
        f = np.zeros(s.n)
        lib.anc_eval_tangent(ctx.S, ffi.from_buffer("double[]", q), ffi.from_buffer("double[]", f), 1.0, 0.0)
        g = np.zeros(s.n)
        U = ffi.new("double *")
        lib.anc_eval_force(ctx.S, ffi.from_buffer("double[]", q), ffi.from_buffer("double[]", g), U)
        out[nthr] = (f.copy(), ctx.ab[:-1].copy(), g, U[0])
a, b = out[2], out[1]
print(all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3])) and a[3] == b[3],
      float(np.abs(a[1] - K_py[:-1]).max() / np.abs(K_py).max()), float(np.abs(a[0] - f_py).max() / np.abs(f_py).max()),
      float(abs(a[3] - s.strain_energy(q)) / s.strain_energy(q)))
"""


@needs_cholmod
@pytest.mark.equivalence
def test_threaded_element_passes_are_deterministic_and_equal_the_python_assembly():
    """Equivalence: checks that threaded native and Python assembly agree, not that either is correct.
    Two threads on the coloured element passes (compressed columns) give bitwise the result of one
    thread, and the Python (bincount) assembly to round-off: forces, matrix and energy."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, OMP_NUM_THREADS="2")
    p = subprocess.run([sys.executable, "-c", _THREADS_SCRIPT], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    same, dK, df, dU = p.stdout.split()
    assert same == "True"
    assert float(dK) < 1e-13 and float(df) < 1e-12 and float(dU) < 1e-12


@pytest.mark.parametrize("k", range(4))
@pytest.mark.parametrize("vector_blocks", [True, False])
def test_petsc_local_patterns_of_two_ranks_sum_to_the_coo_matrix(k, vector_blocks, monkeypatch):
    """The PETSc engine's per-rank pattern (runtime/engines/petsc/engine.py: each rank only its elements,
    numbered over the coordinates they touch): random, unsymmetric element blocks of two element
    halves, assembled in chunks of 7 elements and mapped to global rows and columns, sum to
    scipy's COO matrix of all blocks on the free coordinates; by the nodal-vector graph and entry
    by entry. Needs no PETSc (the pattern is numpy)."""
    from ancfgen.runtime import petsc_engine
    monkeypatch.setattr(petsc_engine, "CHUNK", 7)
    s = _models_with_every_kind_of_constraint()[k].build()
    nf = s.free.size
    rng = np.random.default_rng(10 + k)
    blocks = [rng.standard_normal((st.n, st.el.ndof, st.el.ndof)) for st in s.sets]
    total = sps.csr_matrix((nf, nf))
    for rank in range(2):
        parts = [(st.n * rank // 2, st.n * (rank + 1) // 2) for st in s.sets]
        reds = [s.reduced[st.dof_map[a:b]] for st, (a, b) in zip(s.sets, parts)]
        need = np.unique(np.concatenate([r[r >= 0] for r in reds]))
        lred = [np.where(r >= 0, np.searchsorted(need, np.maximum(r, 0)), -1) for r in reds]
        loc = petsc_engine._LocalPattern(lred, need.size, 3 if vector_blocks else None)
        assert sum(len(c) for c in loc.chunks) == sum(-(-(b - a) // 7) for a, b in parts)
        data = loc.assemble(lambda j, e0, e1: blocks[j][parts[j][0] + e0:min(parts[j][0] + e1, parts[j][1])])
        rows = np.repeat(need, np.diff(loc.indptr))
        total = total + sps.csr_matrix((data, (rows, need[loc.indices])), shape=(nf, nf))
    rows, cols, vals = [], [], []
    for st, B in zip(s.sets, blocks):
        red = s.reduced[st.dof_map]
        nd = st.el.ndof
        r, c = np.repeat(red, nd, axis=1).ravel(), np.tile(red, (1, nd)).ravel()
        keep = (r >= 0) & (c >= 0)
        rows.append(r[keep]); cols.append(c[keep]); vals.append(B.reshape(-1)[keep])
    ref = sps.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nf, nf))
    np.testing.assert_allclose(total.toarray(), ref.toarray(), rtol=0, atol=1e-12)
