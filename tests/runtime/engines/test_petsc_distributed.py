"""The distributed build (``DistributedPlateGrid``: each rank builds only its partition) under
mpiexec -n 1, 2 and 3 (an uneven split) reproduces the serial runtime's Model + System (its own
reference: a different numbering, assembly and linear solver) to 1e-9 relative; its global
numbering is a bijection onto the free coordinates with one contiguous block per rank; no rank
holds an array of the whole model; PT-Scotch's partition of a randomly numbered grid cuts about
as few edges as strips of the grid, where contiguous blocks of that numbering cut half of them.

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

from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.static import solve_static


def _have(mod: str) -> bool:
    try:
        __import__(mod)
        return True
    except ImportError:
        return False


MPIEXEC = shutil.which("mpiexec")
pytestmark = pytest.mark.skipif(not (MPIEXEC and _have("petsc4py") and _have("mpi4py")),
                                reason="PETSc engine needs petsc4py, mpi4py and mpiexec (README set-up)")

NX, NY, W, H = 9, 7, 1.0, 0.8
SECTION = dict(E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)


def _loads(n: tuple) -> dict:
    """Gravity, a pressure and a point force at the grid node (n_x // 2, n_y // 2)."""
    return dict(gravity=(0, 0, -9.81 * 2000), pressure=(0, 0, -1e3),
                point=(W * (n[0] // 2) / n[0], H * (n[1] // 2) / n[1], (0, 0, -500.0)))

SCRIPT = textwrap.dedent('''
    import json, sys
    import numpy as np
    from mpi4py import MPI
    from ancfgen.runtime.engines.petsc.distributed import DistributedPlateGrid
    from ancfgen.runtime.static import solve_static
    nx, ny, w, h, section, loads, seed, out, what = json.loads(sys.argv[1])
    rank = MPI.COMM_WORLD.Get_rank()
    d = DistributedPlateGrid("bfs_plate", nx, ny, w, h, order_seed=seed, **section)
    d.clamp_edge("left"); d.support_edge("right"); d.clamp_edge("bottom"); d.support_edge("top", (2,))
    d.add_gravity(loads["gravity"]); d.add_distributed_load(loads["pressure"])
    x, y, f = loads["point"]
    d.add_nodal_force(x, y, f)
    s = d.build()
    res = dict(elements=s.elements.tolist(), n_own=s.n_own, n_free=s.n_free, partition=s.partition,
               own_numbers=sorted(s.red[s.own_local].tolist()), nodes=int(s.nodes.size),
               largest_array=max(v.size for v in vars(s).values() if isinstance(v, np.ndarray)))
    if what in ("static", "pvtu"):
        r = solve_static(s, engine="petsc", load_steps=2)
    if what == "pvtu":
        from ancfgen.runtime.vtk import write_pvtu
        res["pvtu"] = str(write_pvtu(s, r.q, out + ".pvtu", points=3))
    if what == "static":
        G = s.gather(r.q)
        Q0 = s.gather(s.q0)
        res.update(iterations=r.iterations)
        if rank == 0:
            res.update(q=G.tolist(), q0=Q0.tolist(), coordinate={f"{v}.{c}": s.coordinate(v, c)
                                                                  for v in s.vectors for c in range(3)})
    with open(f"{out}.{rank}.json", "w") as fh:
        json.dump(res, fh)
''')


def _run(tmp_path: Path, ranks: int, seed: int | None, what: str = "static", n: tuple = (NX, NY)) -> list[dict]:
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    out = tmp_path / "res"
    arg = json.dumps([n[0], n[1], W, H, SECTION, _loads(n), seed, str(out), what])
    p = subprocess.run([MPIEXEC, "-n", str(ranks), sys.executable, str(script), arg], env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return [json.loads(Path(f"{out}.{k}.json").read_text()) for k in range(ranks)]


def _serial(n: tuple = (NX, NY)):
    from ancfgen.runtime.model import Model
    from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge, support_edge
    m = Model(3)
    mesh = add_plate_rectangle(m, "bfs_plate", n[0], n[1], W, H, **SECTION)
    clamp_edge(m, mesh, "left")
    support_edge(m, mesh, "right")
    clamp_edge(m, mesh, "bottom")
    support_edge(m, mesh, "top", (2,))
    loads = _loads(n)
    m.add_gravity(loads["gravity"])
    m.add_distributed_load(mesh.elements, loads["pressure"])
    x, y, f = loads["point"]
    m.add_nodal_force(mesh.node_at(x, y), f)
    return m.build(), mesh


@pytest.mark.parametrize("ranks", [1, 2, 3])
@pytest.mark.parametrize("seed", [None, 7])
@pytest.mark.equivalence
def test_distributed_build_reproduces_the_serial_model(tmp_path, ranks, seed):
    """Equivalence: the partitioned build and the serial Model + System agree (statics, w ≈ 0.3 h and
    more: geometrically nonlinear), in the grid's element order and in a random one."""
    s, mesh = _serial()
    ref = solve_static(s, load_steps=2)
    res = _run(tmp_path, ranks, seed)
    r0 = res[0]
    G, Q0 = np.array(r0["q"]), np.array(r0["q0"])
    R = np.empty_like(G)
    P = np.empty_like(G)
    for j in range(NY + 1):
        for i in range(NX + 1):
            for key, k in r0["coordinate"].items():
                v, c = key.split(".")
                g = s.index(int(mesh.grid[j, i]), v, int(c))
                R[j, i, k], P[j, i, k] = ref.q[g], s.q0[g]
    np.testing.assert_array_equal(Q0, P)  # the same reference state
    du, dr = G - Q0, R - P
    scale = np.abs(dr).max()
    assert scale > 3e-3  # w of the plate ≥ 0.3 h
    np.testing.assert_allclose(du, dr, rtol=0, atol=1e-9 * scale)
    assert {r["iterations"] for r in res} == {ref.iterations}
    # the elements: each on exactly one rank; the free numbers: one contiguous block per rank, in
    # rank order, together every free coordinate of the serial System once
    elements = np.concatenate([r["elements"] for r in res])
    assert sorted(elements.tolist()) == list(range(NX * NY))
    assert all(r["n_free"] == s.free.size for r in res)
    lo = 0
    for r in res:
        assert r["own_numbers"] == list(range(lo, lo + r["n_own"]))
        lo += r["n_own"]
    assert lo == s.free.size


def test_no_rank_holds_the_whole_model(tmp_path):
    """On 3 ranks of a 24 × 24 grid every rank's nodes and largest array are about a third of the
    serial model's (its partition and a halo), not the whole."""
    n = (24, 24)
    s, _ = _serial(n)
    res = _run(tmp_path, 3, None, what="build", n=n)
    nodes = (n[0] + 1) * (n[1] + 1)
    for r in res:
        assert r["nodes"] <= 0.45 * nodes, (r["nodes"], nodes)
        assert r["largest_array"] <= 0.45 * s.n * 1.0, (r["largest_array"], s.n)
        assert r["partition"]["balance"] <= 1.05


@pytest.mark.parametrize("ranks", [2, 4])
def test_ptscotch_cuts_a_random_numbering_like_strips(tmp_path, ranks):
    """Reference: p strips of an n × n grid cut (p − 1)(3n − 2) node-sharing element pairs, the most a
    good partition should cut; contiguous blocks of a random numbering cut about (1 − 1/p) of all."""
    n = 24
    res = _run(tmp_path, ranks, 3, what="build", n=(n, n))
    st = res[0]["partition"]
    strips = (ranks - 1) * (3 * n - 2)
    assert st["cut"] <= 1.3 * strips, st
    assert st["balance"] <= 1.05, st
    edges = 2 * n * (n - 1) + 2 * (n - 1) ** 2  # sharing an edge, and sharing a corner only
    assert st["edges"] == edges


def test_description_errors_are_the_serial_ones():
    pytest.importorskip("petsc4py")
    from ancfgen.runtime.engines.petsc.distributed import DistributedPlateGrid
    with pytest.raises(ModelError, match="must be a positive integer"):
        DistributedPlateGrid("bfs_plate", 0, 4, 1.0, 1.0, **SECTION)
    with pytest.raises(ModelError, match="missing"):
        DistributedPlateGrid("bfs_plate", 4, 4, 1.0, 1.0, E=2.1e11, nu=0.3, h=0.01)
    d = DistributedPlateGrid("bfs_plate", 4, 4, 1.0, 1.0, **SECTION)
    with pytest.raises(ModelError, match="is not a node of the 4 × 4 grid"):
        d.add_nodal_force(0.3, 0.5, (0, 0, 1.0))
    with pytest.raises(ModelError, match="unknown plate edge"):
        d.clamp_edge("north")
    with pytest.raises(ModelError, match="use one of"):
        DistributedPlateGrid("bfs_plate", 4, 4, 1.0, 1.0, partitioner="metis", **SECTION).build()


@pytest.mark.parametrize("ranks", [1, 3])
@pytest.mark.equivalence
def test_distributed_pvtu_pieces_make_the_serial_vtu(tmp_path, ranks):
    """Equivalence: write_pvtu of the distributed state, one piece per rank with its own elements;
    all pieces' sample points and displacements are those of the serial write_vtu of the serial
    solution (matched by reference position: the pieces hold the elements in partition order)."""
    meshio = pytest.importorskip("meshio")
    from ancfgen.runtime.vtk import write_vtu
    s, _ = _serial()
    ref = meshio.read(write_vtu(s, solve_static(s, load_steps=2).q, tmp_path / "serial.vtu", points=3))
    res = _run(tmp_path, ranks, 5, what="pvtu")
    pvtu = Path(res[0]["pvtu"])
    pieces = [meshio.read(pvtu.parent / f"{pvtu.stem}_{k}.vtu") for k in range(ranks)]
    assert sum(len(p.cells[0].data) for p in pieces) == len(ref.cells[0].data)

    def rows(points, disp):
        ref_pos = np.round(points - disp, 9)
        order = np.lexsort(ref_pos.T[::-1])
        return ref_pos[order], disp[order]

    got = rows(np.concatenate([p.points for p in pieces]), np.concatenate([p.point_data["displacement"] for p in pieces]))
    want = rows(ref.points, ref.point_data["displacement"])
    np.testing.assert_array_equal(got[0], want[0])
    scale = np.abs(want[1]).max()
    np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-9 * scale)


def test_the_distributed_docs_example_runs_on_two_ranks(tmp_path):
    """docs/examples/parallel_grid.py under mpiexec -n 2: the clamped plate's centre deflection
    against the Kirchhoff series (printed by the script), and its .pvtu with one piece per rank."""
    import re
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    script = Path(__file__).resolve().parents[3] / "docs" / "examples" / "parallel_grid.py"
    p = subprocess.run([MPIEXEC, "-n", "2", sys.executable, str(script), "8", str(tmp_path / "grid.pvtu")], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    w, w_k = map(float, re.search(r"centre deflection (\S+) m \(Kirchhoff series (\S+) m\)", p.stdout).groups())
    assert abs(w / w_k - 1) < 5e-3, (w, w_k)
    assert len(re.findall(r"rank \d: \d+ elements", p.stdout)) == 2, p.stdout
    assert {f.name for f in tmp_path.iterdir()} == {"grid.pvtu", "grid_0.vtu", "grid_1.vtu"}


def test_a_rank_without_elements_is_an_error_on_every_rank(tmp_path):
    """A 2 × 1 grid on 3 ranks leaves a rank empty: a ModelError on every rank, not a hang."""
    script = tmp_path / "empty.py"
    script.write_text(textwrap.dedent(f'''
        import sys
        from mpi4py import MPI
        from ancfgen.runtime.engines.petsc.distributed import DistributedPlateGrid
        from ancfgen.runtime.errors import ModelError
        d = DistributedPlateGrid("bfs_plate", 2, 1, 1.0, 1.0, **{SECTION!r})
        try:
            d.build()
            msg = "built"
        except ModelError as exc:
            msg = str(exc)
        open(sys.argv[1] + f".{{MPI.COMM_WORLD.Get_rank()}}", "w").write(msg)
    '''))
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    out = tmp_path / "msg"
    p = subprocess.run([MPIEXEC, "-n", "3", sys.executable, str(script), str(out)], env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    msgs = [Path(f"{out}.{k}").read_text() for k in range(3)]
    assert len(set(msgs)) == 1 and "got no elements of the 2 × 1 grid; use fewer ranks" in msgs[0], msgs
