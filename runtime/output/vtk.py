"""VTK output for ParaView through meshio (optional dependency: ``pip install ancfgen[vtk]``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import AncfgenError
from . import paths
from .fields import mesh_fields
from .sampling import sample_mesh


def _meshio():
    try:
        import meshio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise AncfgenError("VTK output needs meshio: pip install 'ancfgen[vtk]'") from exc
    return meshio


def write_vtu(system, q: np.ndarray, path: str | Path, points: int = 9, fields: bool = False) -> Path:
    """The deformed structure as a .vtu file, with the displacement from the reference as point data:
    beams as polylines, rectangular plates as quad grids, triangles as subdivided triangles, and the
    fully parameterised body elements as hexahedra (a 2-D beam body: quads) per
    element (``post.reference_points`` / ``post.reference_cells``: ``points`` samples per element
    edge). Each element has its own points, so element edges are duplicated, not merged.

    ``fields=True`` adds the strains and stresses of ``fields.stress_fields`` (section forces of beams,
    membrane forces and moments of plates, Green–Lagrange strain and second Piola–Kirchhoff stress of body
    elements) as point data at the same points, and their mean over each cell's points as cell data; a
    field that one set lacks is NaN on its points."""
    path = paths.target(path, "write_vtu", {".vtu", ".vtk"})
    mesh = _mesh(system, q, points, [slice(None)] * len(system.sets), fields)
    with paths.writing(path, "write_vtu"):
        mesh.write(path)
    return path


def _mesh(system, q: np.ndarray, points: int, parts: list[slice], fields: bool = False):
    """The meshio Mesh of the ``parts[k]`` elements of every set k (with the stress fields: ``write_vtu``)."""
    meshio = _meshio()
    pts, disp, cells, data = [], [], [], []
    offset = 0
    m = system.model.m
    # padded to 3 components: VTK points are 3D
    pad = (lambda a: np.concatenate([a, np.zeros(a.shape[:-1] + (3 - m,))], axis=-1)) if m < 3 else (lambda a: a)
    for k, part in enumerate(parts):
        r, kind, conn = sample_mesh(system, q, points, k, part)
        if not len(r):
            continue
        r0 = sample_mesh(system, system.q0, points, k, part)[0]
        pts.append(pad(r))
        disp.append(pad(r - r0))
        cells.append((kind, offset + conn))
        if fields:
            data.append((mesh_fields(system, q, points, k, part), conn))
        offset += len(r)
    mb = getattr(system, "multibody", None)
    if mb is not None and mb.bodies:  # each rigid body as a frame glyph: lines from r along its axes
        r, r0 = _frames(system, q), _frames(system, system.q0)
        pts.append(pad(r))
        disp.append(pad(r - r0))
        glyph = np.array([[0, i + 1] for i in range(m)])
        conn = (np.arange(len(mb.bodies))[:, None, None] * (m + 1) + glyph[None]).reshape(-1, 2)
        cells.append(("line", offset + conn))
        if fields:
            data.append(({"_points": np.zeros(len(r))}, conn))  # no fields on a rigid body: NaN there
        offset += len(r)
    point_data = {"displacement": np.concatenate(disp)}
    cell_data = {}
    if fields:
        names = list(dict.fromkeys(nm for f, _ in data for nm in f if nm != "_points"))
        for nm in names:
            point_data[nm] = np.concatenate([f.get(nm, np.full(len(next(iter(f.values()))), np.nan)) for f, _ in data])
            cell_data[nm] = [(f[nm][conn].mean(axis=1) if nm in f else np.full(len(conn), np.nan)) for f, conn in data]
    return meshio.Mesh(np.concatenate(pts), cells, point_data=point_data, cell_data=cell_data or None)


def _frames(system, q: np.ndarray) -> np.ndarray:
    """(n_bodies · (m + 1), m) points r, r + ℓ_i e_i of every rigid body; ℓ_i = 2 √(E_ii / m), twice the
    radius of gyration along the axis (the half-extent of a uniform box is √3 of it)."""
    mb = system.multibody
    out = []
    for b in mb.bodies:
        idx = mb.body_coordinates(b)
        out.append(q[idx[0]])
        for i in range(system.model.m):
            out.append(q[idx[0]] + 2 * np.sqrt(b.E[i, i] / b.mass) * q[idx[1 + i]])
    return np.array(out)


def write_pvtu(system, q: np.ndarray, path: str | Path, points: int = 9) -> Path:
    """A parallel .pvtu under MPI (``mpiexec -n N``, the PETSc engine's ranks; collective): each
    rank samples the elements it owns in the PETSc engine (a contiguous share of every set) and
    writes them as ``<stem>_<rank>.vtu`` next to ``path``; rank 0 writes ``path``, the .pvtu that
    lists the pieces, which ParaView opens as one mesh. ``q`` is the whole state, as every rank
    holds it after ``solve_static``/``integrate(engine="petsc")``, or, for a system built by
    partitions (``DistributedPlateGrid``), the rank's local state. On one rank: one piece."""
    from xml.sax.saxutils import quoteattr

    from ..errors import ModelError
    from ..engines.petsc.engine import petsc
    path = Path(path)
    if path.suffix != ".pvtu":
        raise ModelError(f"write_pvtu: {path} must end in .pvtu (the pieces are written as .vtu next to it)")
    comm = petsc().COMM_WORLD
    rank, size = comm.getRank(), comm.getSize()

    def share(n: int, r: int) -> slice:  # the engine's element partition (petsc_engine._Distributed)
        if getattr(system, "distributed", False):  # a LocalSystem: the rank's elements, q its local state
            return slice(None)
        return slice(n * r // size, n * (r + 1) // size)

    mine = any(len(range(st.n)[share(st.n, rank)]) for st in system.sets)
    has = comm.tompi4py().allgather(mine) if size > 1 else [mine]
    path.parent.mkdir(parents=True, exist_ok=True)
    piece = lambda r: f"{path.stem}_{r}.vtu"  # noqa: E731
    error = None
    if has[rank]:
        try:
            _mesh(system, q, points, [share(st.n, rank) for st in system.sets]).write(path.parent / piece(rank))
        except Exception as exc:  # every rank reaches the collective check below
            error = exc
    failed = comm.tompi4py().allgather(None if error is None else f"rank {rank}: {error}") if size > 1 \
        else [None if error is None else str(error)]
    bad = [f for f in failed if f is not None]
    if bad:
        raise ModelError(f"write_pvtu: a piece could not be written ({'; '.join(bad)})")
    if rank == 0:
        rows = "\n".join(f"    <Piece Source={quoteattr(piece(r))}/>" for r in range(size) if has[r])
        path.write_text(
            '<?xml version="1.0"?>\n'
            '<VTKFile type="PUnstructuredGrid" version="0.1" byte_order="LittleEndian">\n'
            '  <PUnstructuredGrid GhostLevel="0">\n'
            '    <PPointData>\n'
            '      <PDataArray type="Float64" Name="displacement" NumberOfComponents="3"/>\n'
            '    </PPointData>\n'
            '    <PPoints>\n'
            '      <PDataArray type="Float64" Name="Points" NumberOfComponents="3"/>\n'
            '    </PPoints>\n'
            f'{rows}\n'
            '  </PUnstructuredGrid>\n'
            '</VTKFile>\n', encoding="utf-8")
    if size > 1:
        comm.tompi4py().barrier()  # the .pvtu exists on return, on every rank
    return path


def write_pvd(system, result, folder: str | Path, name: str = "motion", every: int = 1, points: int = 9,
              fields: bool = False) -> Path:
    """A ParaView time series of a DynamicResult: ``folder/name.pvd`` and one ``name_NNNN.vtu`` per
    saved state (every ``every``-th), each with the displacement as point data. The result must
    have recorded every coordinate: ``integrate(..., outputs=range(system.n))`` (``post.states``).
    ``fields=True``: the strains and stresses as point and cell data too (``write_vtu``)."""
    from xml.sax.saxutils import quoteattr

    from ..errors import ModelError
    from .sampling import states
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ModelError(f"write_pvd: every = {every!r}; give a positive integer (1: every saved state)")
    paths.plain_name(name, "write_pvd")  # before: name="../../x" wrote outside the folder
    qs = states(system, result)
    folder = paths.folder(folder, "write_pvd")
    rows = []
    for k in range(0, len(qs), int(every)):
        fn = f"{name}_{k:04d}.vtu"
        write_vtu(system, qs[k], folder / fn, points, fields)
        # 15 digits: t = 0.01 after steps of 5 ms, not its sum's 0.010000000000000005 (distinct saved times stay distinct)
        rows.append(f'    <DataSet timestep="{float(result.t[k]):.15g}" group="" part="0" file={quoteattr(fn)}/>')
    pvd = folder / f"{name}.pvd"
    with paths.writing(pvd, "write_pvd"):
        pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                       + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n", encoding="utf-8")
    return pvd
