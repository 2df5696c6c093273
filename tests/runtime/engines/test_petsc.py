"""The PETSc engine under mpiexec -n 1 and -n 2 reproduces the serial runtime (its own reference,
a different assembly and linear solver: PETSc's parallel AIJ + MUMPS against ancfgen's band
LDLᵀ / CHOLMOD), to 1e-9 relative; a singular model and a diverging solve give the serial runtime's
errors on every rank, and no rank hangs.

Skipped when petsc4py, mpi4py or mpiexec are not installed (see the README's set-up)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ancfgen.runtime.errors import ConvergenceError, ModelError, SingularModelError  # noqa: F401
from ancfgen.runtime.static import solve_static


def _have(mod: str) -> bool:
    try:
        __import__(mod)
        return True
    except ImportError:
        return False


MPIEXEC = shutil.which("mpiexec")
SLEPC = _have("slepc4py")
pytestmark = pytest.mark.skipif(not (MPIEXEC and _have("petsc4py") and _have("mpi4py")),
                                reason="PETSc engine needs petsc4py, mpi4py and mpiexec (README set-up)")

MODELS = textwrap.dedent('''
    import numpy as np
    from ancfgen.runtime.model import Model
    from ancfgen.runtime.mesh import add_beam_line
    from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge
    from ancfgen.runtime.trimesh import add_triangle_mesh, clamp_edges, structured_triangulation

    def beam():
        m = Model(2)
        b = add_beam_line(m, "planar_beam", 24, (0, 0), (1.0, 0), E=2.1e11, A=1e-4, I=1e-4**2 / 12, rho=7850)
        m.clamp(b.first)
        m.add_nodal_force(b.last, (0.0, -30.0))   # PL²/EI ≈ 17: a large deflection
        return m, dict(load_steps=3)

    def plate():
        m = Model(3)
        mesh = add_plate_rectangle(m, "bfs_plate", 6, 5, 1.0, 0.8, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
        for e in ("left", "right", "bottom", "top"):
            clamp_edge(m, mesh, e)
        m.add_gravity((0, 0, -9.81 * 2000))  # w ≈ 0.3 h: geometrically nonlinear
        return m, dict(load_steps=2)

    def triangles():
        m = Model(3)
        pts, tri = structured_triangulation(6, 6, 1.0, 1.0, "crossed")
        mesh = add_triangle_mesh(m, "specht_triangle", pts, tri, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
        clamp_edges(m, mesh, mesh.boundary_edges())
        m.add_distributed_load(mesh.elements, (0.0, 0.0, -2e4))
        return m, {}

    def free_plate():   # no support: singular
        m = Model(3)
        add_plate_rectangle(m, "acm_plate", 4, 4, 1.0, 1.0, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
        m.add_gravity((0, 0, -9.81))
        return m, {}

    def plate_both():   # the residual criterion too, evaluated in parallel
        m, kw = plate()
        return m, dict(kw, criterion="both")

    def plate_gamg():   # the iterative option: CG + GAMG with the engine's rigid-body near-null space
        m, kw = plate()
        return m, dict(kw, petsc_options={"ksp_type": "cg", "pc_type": "gamg", "ksp_rtol": "1e-13",
                                          "ksp_norm_type": "unpreconditioned", "ksp_max_it": "5000"})

    def rigid_modes():   # the near-null space of an unsupported plate
        return free_plate()

    def pvtu_plate():   # statics, then the parallel VTK writer (one piece per rank)
        return plate()

    def nan_reference():   # the reference state edited after build(): non-finite reference measures
        return plate()

    def diverging():   # far past what one Newton step of 3 iterations can reach
        m, kw = beam()
        return m, dict(load_steps=1, max_iter=3, adaptive=False)

    def modes_plate():   # a clamped, non-square plate: six distinct bending frequencies
        return plate()

    def pendulum(newton="modified"):   # the flexible pendulum of the benchmarks, pinned, 0.2 s
        m = Model(2)
        b = add_beam_line(m, "planar_beam", 8, (0, 0), (1.2, 0), E=0.7e6, A=0.0018, I=1.215e-8, rho=5540.0)
        m.pin(b.first)
        m.add_gravity((0, -9.81))
        return m, dict(t_end=0.2, h=2e-3, newton=newton, atol=1e-12, rtol=1e-12, max_iter=25, rho_inf=0.8,
                       outputs=[4 * 8, 4 * 8 + 1])   # the tip's r (planar_beam: r, r_x per node)

    def pendulum_full():
        return pendulum("full")

    def pendulum_reduced():   # 6 iterations are too few for 40 ms steps: reductions to 20 ms and back
        m, kw = pendulum("modified")
        return m, dict(kw, h=0.04, max_iter=6)

    def pendulum_diverging():   # 2 iterations cannot converge a 50 ms step, and no reduction is allowed
        m, kw = pendulum("full")
        return m, dict(kw, h=0.05, max_iter=2, min_step=0.05)
''')

SCRIPT = MODELS + textwrap.dedent('''
    import json, sys
    from mpi4py import MPI
    from ancfgen.runtime.static import solve_static
    name, out = sys.argv[1], sys.argv[2]
    rank = MPI.COMM_WORLD.Get_rank()
    m, kw = globals()[name]()
    s = m.build()
    if name == "nan_reference":
        s.q0[s.index(0, "r", 0)] = float("nan")
    from ancfgen.runtime.petsc_engine import petsc
    for k, v in kw.pop("petsc_options", {}).items():
        petsc().Options().setValue(k, v)
    try:
        if name == "rigid_modes":
            from ancfgen.runtime.petsc_engine import _context
            ctx = _context(s)
            ctx.element_forces(s.q0, None, ctx.A)   # K at the stress-free reference
            vecs = ctx.near_null.getVecs()
            t = ctx.x.duplicate()
            res = dict(n=len(vecs), Kv=[], gram=[[a.dot(b) for b in vecs] for a in vecs],
                       norm=ctx.A.norm(ctx.PETSc.NormType.FROBENIUS))
            for v in vecs:
                ctx.A.mult(v, t)
                res["Kv"].append(t.norm())
        elif name.startswith("modes_"):
            from ancfgen.runtime.eigen import natural_frequencies
            r = natural_frequencies(s, 6, engine="petsc")
            res = dict(f=r.frequencies_hz.tolist(), shapes=r.shapes.tolist())
        elif name.startswith("pendulum"):
            from ancfgen.runtime.dynamic import integrate
            r = integrate(s, engine="petsc", **kw)
            res = dict(t=r.t.tolist(), outputs=r.outputs.tolist(), kinetic=r.kinetic.tolist(), strain=r.strain.tolist(),
                       gravity=r.gravity.tolist(), q=r.final.q.tolist(), v=r.final.v.tolist(),
                       iterations=r.newton_iterations, factorizations=r.factorizations,
                       reductions=r.step_reductions)
        else:
            r = solve_static(s, engine="petsc", **kw)
            res = dict(q=r.q.tolist(), iterations=r.iterations)
            if name == "pvtu_plate":
                from ancfgen.runtime.vtk import write_pvtu
                res["pvtu"] = str(write_pvtu(s, r.q, out + ".pvtu", points=3))
            if name.endswith("_gamg"):
                from ancfgen.runtime.petsc_engine import _context
                ksp = _context(s).ksp
                res.update(pc=ksp.getPC().getType(), ksp=ksp.getType(), krylov=ksp.getIterationNumber())
    except Exception as exc:
        res = dict(error=type(exc).__name__, message=str(exc))
    with open(f"{out}.{rank}.json", "w") as fh:
        json.dump(res, fh)
''')


def _serial(name: str):
    ns: dict = {}
    exec(MODELS, ns)
    m, kw = ns[name]()
    kw.pop("petsc_options", None)
    return m.build(), kw


def _mpirun(tmp_path: Path, name: str, ranks: int) -> list[dict]:
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    out = tmp_path / name
    p = subprocess.run([MPIEXEC, "-n", str(ranks), sys.executable, str(script), name, str(out)], env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return [json.loads(Path(f"{out}.{k}.json").read_text()) for k in range(ranks)]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("name", ["beam", "plate", "triangles", "plate_both", "plate_gamg"])
@pytest.mark.equivalence
def test_petsc_statics_reproduce_the_serial_runtime(tmp_path, name, ranks):
    """Equivalence: checks that the PETSc and the serial engines agree, not that either is correct."""
    s, kw = _serial(name)
    ref = solve_static(s, **kw)
    res = _mpirun(tmp_path, name, ranks)
    for r in res:
        assert "error" not in r, r
        q = np.array(r["q"])
        scale = np.abs(ref.q - s.q0).max()
        assert np.abs(q - ref.q).max() < 1e-9 * scale, (np.abs(q - ref.q).max(), scale)
    assert res[0]["q"] == res[-1]["q"]  # every rank holds the same result
    assert res[0]["iterations"] == ref.iterations
    if name.endswith("_gamg"):  # the options database reached the engine's KSP
        assert (res[0]["ksp"], res[0]["pc"]) == ("cg", "gamg") and res[0]["krylov"] > 1


@pytest.mark.parametrize("ranks", [1, 2])
def test_petsc_near_null_space_is_the_rigid_body_motions(tmp_path, ranks):
    """The near-null space the engine gives GAMG: six orthonormal vectors (3 translations, 3
    rotations of every nodal vector) that the stiffness of an unsupported plate at its stress-free
    reference maps to zero (a rigid motion strains nothing): ‖K v‖ at round-off of ‖K‖."""
    for r in _mpirun(tmp_path, "rigid_modes", ranks):
        assert "error" not in r, r
        assert r["n"] == 6
        np.testing.assert_allclose(r["gram"], np.eye(6), atol=1e-12)
        assert max(r["Kv"]) < 1e-12 * r["norm"], (r["Kv"], r["norm"])


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.equivalence
def test_parallel_vtk_pieces_make_the_serial_vtu(tmp_path, ranks):
    """Equivalence: checks that the parallel and the serial VTK writer agree, not that either is correct.
    write_pvtu under mpiexec: one .vtu piece per rank, listed by the .pvtu with the pieces' own
    array types; the pieces, concatenated in rank order, carry the points, cells and displacements
    of the serial write_vtu of the serial solution (to the engines' 1e-9 agreement)."""
    import xml.etree.ElementTree as ET
    meshio = pytest.importorskip("meshio")
    from ancfgen.runtime.vtk import write_vtu
    s, kw = _serial("pvtu_plate")
    ref = meshio.read(write_vtu(s, solve_static(s, **kw).q, tmp_path / "serial.vtu", points=3))
    res = _mpirun(tmp_path, "pvtu_plate", ranks)
    assert all("error" not in r for r in res), res
    pvtu = Path(res[0]["pvtu"])
    assert {r["pvtu"] for r in res} == {str(pvtu)}
    root = ET.parse(pvtu).getroot()
    assert root.get("type") == "PUnstructuredGrid"
    grid = root.find("PUnstructuredGrid")
    sources = [p.get("Source") for p in grid.findall("Piece")]
    assert sources == [f"{pvtu.stem}_{k}.vtu" for k in range(ranks)]
    declared = {(a.get("Name"), a.get("type"), a.get("NumberOfComponents"))
                for tag in ("PPoints", "PPointData") for a in grid.find(tag).findall("PDataArray")}
    pts, disp, cells, offset = [], [], [], 0
    for src in sources:
        piece = ET.parse(pvtu.parent / src).getroot().find("UnstructuredGrid/Piece")
        arrays = {(a.get("Name"), a.get("type"), a.get("NumberOfComponents"))
                  for tag in ("Points", "PointData") for a in piece.find(tag).findall("DataArray")}
        assert declared <= arrays, (declared, arrays)
        mesh = meshio.read(pvtu.parent / src)
        pts.append(mesh.points)
        disp.append(mesh.point_data["displacement"])
        cells.append(mesh.cells[0].data + offset)
        offset += len(mesh.points)
    scale = np.abs(ref.point_data["displacement"]).max()
    assert scale > 1e-3
    np.testing.assert_allclose(np.concatenate(pts), ref.points, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(np.concatenate(disp), ref.point_data["displacement"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_array_equal(np.concatenate(cells), ref.cells[0].data)


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.equivalence
def test_petsc_errors_are_the_serial_ones_on_every_rank(tmp_path, ranks):
    """Equivalence: checks that the PETSc and the serial engines' errors agree, not that either is correct."""
    s, kw = _serial("free_plate")
    with pytest.raises(SingularModelError) as serial:
        solve_static(s, engine="python", **kw)
    res = _mpirun(tmp_path, "free_plate", ranks)
    assert all(r.get("error") == "SingularModelError" for r in res), res
    assert all("under-constrained" in r["message"] for r in res)
    assert res[0]["message"].split(":")[0] == str(serial.value).split(":")[0]
    res = _mpirun(tmp_path, "diverging", ranks)
    assert all(r.get("error") == "ConvergenceError" for r in res), res
    assert len({r["message"] for r in res}) == 1
    # each rank checks the reference measures of its own elements: the serial message on all
    s, kw = _serial("nan_reference")
    s.q0[s.index(0, "r", 0)] = float("nan")
    with pytest.raises(ModelError) as serial:
        solve_static(s, **kw)
    assert "reference measures e0 of element 0" in str(serial.value)
    res = _mpirun(tmp_path, "nan_reference", ranks)
    assert {(r.get("error"), r.get("message")) for r in res} == {("ModelError", str(serial.value))}, res


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("name", ["pendulum", "pendulum_full", "pendulum_reduced"])
@pytest.mark.equivalence
def test_petsc_dynamics_reproduce_the_serial_runtime(tmp_path, name, ranks):
    """Equivalence: checks that the PETSc and the serial engines agree, not that either is correct.
    The shared generalized-α loop on PETSc (runtime/engines/petsc/engine.py) against the Python engine's loop
    (runtime/engines/python.py: a band LDLᵀ, its own assembly): outputs, energies and final state to 1e-9
    relative, and modified Newton's Jacobian lagging refreshes exactly where the serial rule does."""
    from ancfgen.runtime.dynamic import integrate
    s, kw = _serial(name)
    assert kw["outputs"] == [s.index(8, "r", 0), s.index(8, "r", 1)]  # the tip
    ref = integrate(s, engine="python", **kw)
    res = _mpirun(tmp_path, name, ranks)
    swing = np.abs(ref.outputs - ref.outputs[0]).max()
    assert swing > 0.1  # the tip falls tens of centimetres in 0.2 s: a nonlinear motion
    E = max(ref.kinetic.max(), ref.strain.max(), np.abs(ref.gravity).max())
    for r in res:
        assert "error" not in r, r
        assert np.allclose(r["t"], ref.t, rtol=0, atol=1e-15)
        assert np.abs(np.array(r["outputs"]) - ref.outputs).max() < 1e-9 * swing
        for k in ("kinetic", "strain", "gravity"):
            assert np.abs(np.array(r[k]) - getattr(ref, k)).max() < 1e-9 * E, k
        assert np.abs(np.array(r["q"]) - ref.final.q).max() < 1e-9 * swing
        assert (r["iterations"], r["factorizations"], r["reductions"]) == \
            (ref.newton_iterations, ref.factorizations, ref.step_reductions)
    assert res[0] == res[-1]  # every rank holds the same result


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.equivalence
def test_petsc_dynamics_diverging_gives_the_serial_error_on_every_rank(tmp_path, ranks):
    """Equivalence: checks that the PETSc and the serial engines' errors agree, not that either is correct."""
    from ancfgen.runtime.dynamic import integrate
    s, kw = _serial("pendulum_diverging")
    with pytest.raises(ConvergenceError) as serial:
        integrate(s, engine="python", **kw)
    res = _mpirun(tmp_path, "pendulum_diverging", ranks)
    assert all(r.get("error") == "ConvergenceError" for r in res), res
    assert {r["message"] for r in res} == {str(serial.value)}


@pytest.mark.skipif(not SLEPC, reason="plate eigenfrequencies on PETSc need slepc4py (docs/parallel.md: apt-get install "
                    "slepc-dev, then pip install slepc4py==3.18.2 against it)")
@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.equivalence
def test_slepc_eigenfrequencies_reproduce_the_serial_runtime(tmp_path, ranks):
    """Equivalence: checks that SLEPc and the serial eigen solver agree, not that either is correct.
    SLEPc's shift-and-invert Krylov–Schur on the distributed K, M against the serial dense path
    (LAPACK on the assembled matrices, block by block): the frequencies to 1e-9 relative, and the
    M-orthonormal shapes equal up to sign."""
    from ancfgen.runtime.eigen import natural_frequencies
    s, _ = _serial("modes_plate")
    ref = natural_frequencies(s, 6)
    assert np.all(np.diff(ref.frequencies_hz) > 1e-3 * ref.frequencies_hz[0])  # distinct: shapes comparable
    M = s.M
    for r in _mpirun(tmp_path, "modes_plate", ranks):
        assert "error" not in r, r
        f, V = np.array(r["f"]), np.array(r["shapes"])
        assert np.abs(f / ref.frequencies_hz - 1).max() < 1e-9, (f, ref.frequencies_hz)
        overlap = np.abs(np.einsum("ik,ik->k", V, M @ ref.shapes))
        assert np.abs(overlap - 1).max() < 1e-6, overlap


def test_the_parallel_docs_example_runs_on_two_ranks():
    """docs/examples/parallel_plate.py (the script of docs/parallel.md) under mpiexec -n 2: the
    clamped plate's centre deflection against the Kirchhoff series, its fundamental frequency
    against Leissa's λ² = 35.985 (both printed by the script itself), and the dynamics line."""
    import re
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    script = Path(__file__).resolve().parents[3] / "docs" / "examples" / "parallel_plate.py"
    p = subprocess.run([MPIEXEC, "-n", "2", sys.executable, str(script), "8"], env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    w, w_k = map(float, re.search(r"centre deflection (\S+) m \(Kirchhoff series (\S+) m\)", p.stdout).groups())
    assert abs(w / w_k - 1) < 5e-3, (w, w_k)
    if SLEPC:
        f = re.search(r"frequencies (\S+),.*Leissa f11 (\S+) Hz", p.stdout)
        assert abs(float(f.group(1)) / float(f.group(2)) - 1) < 5e-3, p.stdout
    else:
        assert "no eigenfrequencies: " in p.stdout and "slepc4py" in p.stdout
    assert re.search(r"free edge after 0.020 s: w = -\S+ m, 20 steps", p.stdout), p.stdout
