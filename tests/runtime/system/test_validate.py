"""The solver boundary (runtime/system/validate.py): wrong-length, non-finite or non-numeric state vectors
and degenerate models get a ModelError naming what is wrong, in every engine."""
from __future__ import annotations

import numpy as np
import pytest

import builders
from ancfgen.runtime.checks import show
from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.mesh import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.static import solve_static

SECTION = dict(E=2.1e11, A=1e-4, I=1e-4 ** 2 / 12, rho=7850)
ENGINES = ["python", "native"]


def cantilever(n: int = 2):
    return builders.cantilever(n, gravity=True, **SECTION)[0].build()


@pytest.mark.parametrize("delta", [-1, 1, -7])
def test_static_start_vector_of_wrong_length(engine, delta):
    # before: one entry short "converged" in C (read past the buffer), the Python engine IndexError
    s = cantilever()
    q = np.zeros(s.n + delta)
    with pytest.raises(ModelError, match=rf"q_start has shape \({s.n + delta},\), expected \({s.n},\)"):
        solve_static(s, q_start=q, engine=engine)


@pytest.mark.parametrize("which", ["q0", "v0"])
def test_dynamic_start_vectors_of_wrong_length(engine, which):
    s = cantilever()
    with pytest.raises(ModelError, match=rf"{which} has shape \({s.n - 1},\)"):
        integrate(s, 0.01, 0.001, engine=engine, **{which: np.zeros(s.n - 1)})


def test_non_finite_start_names_the_coordinates(engine):
    s = cantilever()
    q = s.q0.copy()
    k = s.index(2, "r", 1)
    q[k] = np.nan
    with pytest.raises(ModelError, match=r"q_start is not finite at 1 coordinate\(s\): node 2 r.y \(value nan"):
        solve_static(s, q_start=q, engine=engine)
    v = np.zeros(s.n)
    v[k] = np.inf
    with pytest.raises(ModelError, match=r"v0 is not finite .*node 2 r.y"):
        integrate(s, 0.01, 0.001, v0=v, engine=engine)


def test_non_finite_parameter_after_build_is_named(engine):
    s = cantilever()
    s.sets[0].par[1, s.sets[0].el.params.index("EI")] = np.nan
    with pytest.raises(ModelError, match=r"parameters EI of element 1 is nan"):
        solve_static(s, engine=engine)


@pytest.mark.parametrize("bad", [np.zeros(3, complex), np.array(["a"] * 3), [[0.0, 1.0], [2.0]]])
def test_non_numeric_start_vector(bad):
    s = cantilever()
    with pytest.raises(ModelError, match="q_start"):
        solve_static(s, q_start=bad, engine="python")


def test_non_contiguous_start_is_copied_not_misread(engine):
    # a strided view must not be passed to C as if it were contiguous
    s = cantilever()
    ref = solve_static(s, engine="python").q
    wide = np.zeros((s.n, 3))
    wide[:, 1] = s.q0
    res = solve_static(s, q_start=wide[:, 1], engine=engine)
    np.testing.assert_allclose(res.q, ref, rtol=1e-9, atol=1e-12)


def test_model_without_free_coordinates(engine):
    # before: IndexError in native.py; every node clamped → the reference is the answer
    m = Model(2)
    b = add_beam_line(m, "planar_beam", 1, (0, 0), (1.0, 0), **SECTION)
    m.clamp(b.first)
    m.clamp(b.last)
    m.add_gravity((0, -9.81))
    s = m.build()
    assert s.free.size == 0
    res = solve_static(s, engine=engine)
    np.testing.assert_array_equal(res.q, s.q0)
    dyn = integrate(s, 0.01, 0.001, engine=engine)
    np.testing.assert_array_equal(dyn.final.q, s.q0)
    assert dyn.energy_drift() == 0.0


def test_element_on_one_node_twice_is_refused():
    # before: accepted, and the native engine corrupted the heap (munmap_chunk(): invalid pointer)
    m = Model(2)
    a = m.add_node(r=(0, 0), r_x=(1, 0))
    with pytest.raises(ModelError, match=r"element 0 has the nodes \[0, 0\], with a node repeated"):
        m.add_elements("planar_beam", [(a, a)], EA=1.0, EI=1.0, rhoA=1.0, L=1.0)


def test_joint_of_a_node_with_itself_is_refused():
    m = Model(2)
    a = m.add_node(r=(0, 0), r_x=(1, 0))
    with pytest.raises(ModelError, match=r"joint\(0, 0\): a node cannot be joined to itself"):
        m.joint(a, a)


def test_messages_have_no_numpy_reprs():
    m = Model(2)
    with pytest.raises(ModelError) as err:
        m.add_node(r=np.array([0.0, np.nan]))
    assert "array(" not in str(err.value) and "[0.0, nan]" in str(err.value)
    a = m.add_node(r=(0, 0), r_x=(1, 0))
    b = m.add_node(r=(1, 0), r_x=(1, 0))
    with pytest.raises(ModelError) as err:
        m.add_elements("planar_beam", [(a, b)], EA=np.float64(0.0), EI=1.0, rhoA=1.0)
    assert "np.float64" not in str(err.value) and "EA = 0.0" in str(err.value)
    with pytest.raises(ModelError) as err:
        m.add_gravity(np.array([0.0, np.inf]))
    assert str(err.value).startswith("gravity [0.0, inf]")


def test_show():
    assert show(np.float64(0.5)) == "0.5"
    assert show(np.arange(3.0)) == "[0.0, 1.0, 2.0]"
    assert show((np.int64(1), 2)) == "(1, 2)"
    assert "shape (20,)" in show(np.zeros(20)) and "array" not in show(np.zeros(20))


def pendulum():
    return builders.pendulum(16, L=1.0, **SECTION)[0].build()


def test_energy_balance_warning_for_a_far_too_large_step(engine):
    import warnings
    from ancfgen.runtime.errors import EnergyBalanceWarning
    s = pendulum()
    # before: "succeeds" silently while losing most of the energy (2.9 J of 3.9 J)
    with pytest.warns(EnergyBalanceWarning, match=r"energy balance is violated by 2.9\d* J, 7\d.\d* %.*h = 0.5"):
        integrate(s, 5.0, 0.5, rho_inf=0.5, newton="full", engine=engine)
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnergyBalanceWarning)
        r = integrate(s, 5.0, 0.005, rho_inf=0.5, newton="full", engine=engine)  # 0.05 %: no warning
    assert r.energy_drift() < 0.01 * np.max(np.abs(r.gravity))


def test_energy_balance_counts_the_work_of_dead_loads(engine):
    # a tip force does work the recorded energies do not contain: without it the balance "fails"
    import warnings
    from ancfgen.runtime.errors import EnergyBalanceWarning
    m = Model(2)
    b = add_beam_line(m, "planar_beam", 8, (0, 0), (1.0, 0), **SECTION)
    m.clamp(b.first)
    m.add_nodal_force(b.last, (0.0, -50.0))
    s = m.build()
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnergyBalanceWarning)
        r = integrate(s, 0.2, 0.0005, engine=engine, newton="full")
    # kinetic + strain alone swing by the force's work; with its potential −q·F they balance, and the
    # result's own balance (its summary and plot) is the warning's
    assert np.ptp(r.kinetic + r.strain + r.gravity) > 0.1
    assert r.energy_drift() < 1e-3 * r.energy_scale()
    assert r.loads[-1] == pytest.approx(-50.0 * -r.final.q[s.index(b.last, "r", 1)], rel=1e-12)


def test_eigen_state_is_checked():
    from ancfgen.runtime.eigen import natural_frequencies
    s = cantilever()
    with pytest.raises(ModelError, match=rf"q has shape \({s.n - 1},\), expected \({s.n},\)"):
        natural_frequencies(s, 2, q=s.q0[:-1])
    q = s.q0.copy()
    q[s.index(1, "r_x", 0)] = np.inf
    with pytest.raises(ModelError, match=r"q is not finite .*node 1 r_x.x"):
        natural_frequencies(s, 2, q=q)
    f = natural_frequencies(s, 2, q=list(s.q0)).frequencies_hz  # a list is fine
    np.testing.assert_allclose(f, natural_frequencies(s, 2).frequencies_hz, rtol=1e-12)


@pytest.mark.parametrize("bad", [[-1], [10**6], [1.5], ["0"], [True], 3])
def test_output_indices_are_checked(engine, bad):
    # before: IndexError (Python engine) or a plain ValueError (native), TypeError for non-lists
    s = cantilever()
    with pytest.raises(ModelError, match="outputs"):
        integrate(s, 0.01, 0.001, outputs=bad, engine=engine)


def test_memory_available_honours_the_address_space_limit():
    """Under ``ulimit -v`` (RLIMIT_AS) the memory a process can still get is at most the limit, whatever
    the machine has free (issue 26: the factor check read MemAvailable only)."""
    import subprocess
    import sys
    code = ("import resource; soft, hard = resource.getrlimit(resource.RLIMIT_AS); "
            "resource.setrlimit(resource.RLIMIT_AS, (3 << 30, hard)); "
            "from ancfgen.runtime.linalg.cholmod import memory_available; print(memory_available())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert 0 < int(out) < 3 << 30


def test_a_plate_model_too_big_for_memory_is_refused_before_any_factor(monkeypatch):
    from ancfgen.runtime.linalg import cholmod
    from ancfgen.runtime.static import solve_static
    from ancfgen.runtime.system.validate import solve_bytes
    m, _ = builders.plate("bfs_plate", 8, edges="cccc", gravity=9.81)
    s = m.build()
    have = 0.5 * solve_bytes(s.n)  # half of what the solve needs
    fit = max(k for k in range(1, s.n) if solve_bytes(k) <= have)  # the largest mesh whose estimate fits
    monkeypatch.setattr(cholmod, "memory_available", lambda: int(have))
    with pytest.raises(ModelError, match=rf"this model has {s.n} coordinates: .* needs at least about .* What fits: "
                                         rf"a mesh of at most about {fit} coordinates \(0.7\d × the elements"):
        solve_static(s)
    assert "_pattern" not in vars(s) and "pattern" not in vars(s)  # refused before the pattern was made
    beam = builders.cantilever(8, tip_force=(0.0, -1.0))[0].build()
    assert solve_static(beam).converged  # a band-stored beam model is not estimated


def test_a_model_whose_build_or_serial_solve_cannot_fit_is_refused_before_it_is_built(monkeypatch):
    """Model.build estimates first (before: a 700 × 700 bfs_plate built for 41 s, then ran out of memory)."""
    from ancfgen.runtime.linalg import cholmod
    from ancfgen.runtime.system import validate
    from ancfgen.runtime.system.validate import BUILD_BYTES_PER_COORDINATE, solve_bytes
    m, _ = builders.plate("bfs_plate", 8, edges="cccc", gravity=9.81)
    n = sum(len(v) for v in m.node_vectors) * m.m
    monkeypatch.setattr(cholmod, "memory_available", lambda: int(0.5 * solve_bytes(n)))
    assert m.build().n == n  # a small model is not estimated (SMALL_MODEL_BYTES): the solvers still check
    monkeypatch.setattr(validate, "SMALL_MODEL_BYTES", 0)  # this one stands for a large one
    with pytest.raises(ModelError, match=rf"this model has {n} coordinates: a serial solve .* What fits: .* "
                                         r"Model.build\(check_memory=False\) builds it anyway"):
        m.build()
    assert m.build(check_memory=False).n == n  # built anyway when asked (a PETSc run on several machines)
    monkeypatch.setattr(cholmod, "memory_available", lambda: int(0.5 * BUILD_BYTES_PER_COORDINATE * n))
    with pytest.raises(ModelError, match=rf"about {n} coordinates: building it needs at least about .* use a mesh "
                                         rf"of at most about {n // 2} coordinates"):
        m.build()
    beam = builders.cantilever(8)[0]  # a beam model: no solve estimate (its band needs little)
    nb = sum(len(v) for v in beam.node_vectors) * beam.m
    monkeypatch.setattr(cholmod, "memory_available", lambda: int(2 * BUILD_BYTES_PER_COORDINATE * nb))
    assert beam.build().n == nb


@pytest.mark.parametrize("args, message", [((99, "r", 0), r"node 99 is not a node of the model \(nodes 0 … 2\)"),
                                           ((0, "q", 0), r"node 0 has no vector 'q'; it has 'r', 'r_x'"),
                                           ((0, "r", 5), r"component 5 of node 0 r must be an integer in 0 … 1 \(x, y\)"),
                                           (("a", "r", 0), r"node 'a' is not a node")])
def test_index_of_a_coordinate_that_does_not_exist_names_what_is_wrong(args, message):
    """(before: a bare KeyError)"""
    m = Model(2)
    a = m.add_node(r=(0, 0), r_x=(1, 0))
    b = m.add_node(r=(1, 0), r_x=(1, 0))
    c = m.add_node(r=(2, 0), r_x=(1, 0))
    m.add_elements("planar_beam", [(a, b), (b, c)], EA=1.0, EI=1.0, rhoA=1.0)
    s = m.build()
    assert s.index(2, "r", 1) == s.slot_of[(2, "r", 1)]
    with pytest.raises(ModelError, match=message):
        s.index(*args)


@pytest.mark.parametrize("v", [1e-30, 1e-20, 1e-14])
def test_energy_balance_stays_quiet_on_round_off_energies(engine, v):
    """An axial tip velocity v on a beam whose coordinates are ~1: each step moves the tip by
    h v < ε|q|, so the positions do not change and the energies (~1e-62 … 1e-30 J) are round-off.
    (before: a warning that the balance was violated by 99.9 %, advising to reduce h)"""
    import warnings
    from ancfgen.runtime.dynamic import integrate
    from ancfgen.runtime.errors import EnergyBalanceWarning
    m, b = builders.cantilever(4)
    s = m.build()
    v0 = np.zeros(s.n)
    v0[s.index(b.nodes[-1], "r", 0)] = v
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnergyBalanceWarning)
        r = integrate(s, 0.05, 0.001, v0=v0, engine=engine)
    assert 0 < r.kinetic[0] < 1e-28
