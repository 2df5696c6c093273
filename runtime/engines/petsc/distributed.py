"""A plate grid built by partitions: each MPI rank creates only its elements and their nodes.

``DistributedPlateGrid`` describes an nx × ny rectangle grid of plate elements the way a serial
script does with ``add_plate_rectangle``, ``clamp_edge``, ``support_edge``, ``add_gravity``,
``add_distributed_load`` and ``add_nodal_force``, but holds only that description (a few numbers).
``build()`` is collective, and

1. partitions the element graph before anything is expanded (runtime/engines/petsc/partition.py:
   PT-Scotch through PETSc's MatPartitioning, each rank holding a block of the description's
   element order while it does);
2. sends every element to its part; each rank makes its elements and their nodes (the halo: the
   nodes its elements share with other ranks' elements), their reference vectors, dof maps,
   fixed coordinates and loads, from the grid's formulas;
3. numbers the free coordinates in a PETSc-compatible global order: a node belongs to the lowest
   rank among its elements; rank r's nodes get the consecutive block after ranks < r (an exscan of
   the counts); a halo node's first number comes from its owner through one Vec over the grid's
   nodes, itself split in blocks, scattered at the rank's own nodes.

The result, a ``LocalSystem``, goes to ``solve_static(system, engine="petsc")`` like a built
System; the state it returns holds the rank's own coordinates (its nodes, halo included), and
``LocalSystem.gather(q)`` collects the whole grid on rank 0 only when asked. No rank holds the
global Model, its node dicts or a scatter table of the whole model: every array on a rank is of
the size of its partition, the halo, or of one element.

The boundary conditions and section data go through the serial helpers on a template grid of at
most 3 × 3 elements (corner, edge and interior nodes are all there): the same checks, the same
messages and the same fixed coordinates as the serial model, which the MPI tests compare against.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ...errors import ModelError
from .engine import PetscEngine, _Distributed, petsc
from .partition import Order, partition, redistribute, owners, stats


class DistributedPlateGrid:
    """The description of a plate grid, expanded rank by rank by ``build()`` (see the module)."""

    def __init__(self, element, nx: int, ny: int, width: float, height: float,
                 origin: Sequence[float] = (0.0, 0.0, 0.0), e1: Sequence[float] = (1.0, 0.0, 0.0),
                 e2: Sequence[float] = (0.0, 1.0, 0.0), partitioner: str = "ptscotch",
                 order_seed: int | None = None, **section):
        from ...meshes.base import element_counts
        from ...meshes.plates import add_plate_rectangle
        from ...model.model import Model
        element_counts(nx=nx, ny=ny)
        self.nx, self.ny, self.width, self.height = int(nx), int(ny), float(width), float(height)
        self.tx, self.ty = min(self.nx, 3), min(self.ny, 3)
        # the template: add_plate_rectangle's checks and parameters on elements of the same size
        self.template = Model(3)
        self.mesh = add_plate_rectangle(self.template, element, self.tx, self.ty, width * self.tx / nx,
                                        height * self.ty / ny, origin, e1, e2, **section)
        self.m = 3
        self.el = self.mesh.elements.element
        self.par = self.mesh.elements.par[0].copy()
        self.partitioner, self.order_seed = partitioner, order_seed
        self.gravity: np.ndarray | None = None
        self.pressure = np.zeros(3)
        self.point_loads: list[tuple[int, int, str, np.ndarray]] = []

    # ------------------------------------------------------------------ the serial API's names
    def clamp_edge(self, edge: str) -> None:
        """Clamp an edge (``meshes.plates.clamp_edge``)."""
        from ...meshes.plates import clamp_edge
        clamp_edge(self.template, self.mesh, edge)

    def support_edge(self, edge: str, components: Sequence[int] = (0, 1, 2)) -> None:
        """Simply support an edge (``meshes.plates.support_edge``)."""
        from ...meshes.plates import support_edge
        support_edge(self.template, self.mesh, edge, components)

    def add_gravity(self, g: Sequence[float]) -> None:
        """Gravity on every element (``Model.add_gravity``)."""
        self.template.add_gravity(g)
        self.gravity = self.template.gravity

    def add_distributed_load(self, p: Sequence[float]) -> None:
        """A dead load per unit reference area on every element (``Model.add_distributed_load``)."""
        self.template.add_distributed_load(self.mesh.elements, p)
        self.pressure = self.pressure + self.template.distributed[-1][1][0]

    def add_nodal_force(self, x: float, y: float, force: Sequence[float], vector: str = "r") -> None:
        """A dead force on the grid node at material coordinates (x, y) (``Model.add_nodal_force``)."""
        a, b = self.width / self.nx, self.height / self.ny
        i, j = x / a, y / b
        if abs(i - round(i)) > 1e-9 or abs(j - round(j)) > 1e-9 or not (0 <= round(i) <= self.nx and 0 <= round(j) <= self.ny):
            raise ModelError(f"({x}, {y}) is not a node of the {self.nx} × {self.ny} grid")
        self.template.add_nodal_force(0, force, vector)  # the serial checks of the force and vector
        self.point_loads.append((int(round(i)), int(round(j)), vector, self.template.nodal_forces.pop()[2]))

    def build(self, comm=None) -> "LocalSystem":
        """This rank's part of the system (collective over ``comm``, default PETSc.COMM_WORLD)."""
        return LocalSystem(self, comm or petsc().COMM_WORLD)


class LocalSystem:
    """One rank's share of a ``DistributedPlateGrid``: its elements, their nodes (owned and halo),
    the local coordinates (node by node, a node's vectors in the System's order) and their global
    free numbers ``red`` (−1: fixed). The solvers see the attributes of a System on the local
    coordinates: q0, fixed_idx, fixed_val, sets, F_ext (this rank's element loads)."""

    distributed = True
    multibody = None
    n_multipliers = 0
    slot_of = None

    def __init__(self, d: DistributedPlateGrid, comm):
        from ...model.model import ElementSet
        from ...system.assembly import _SetData
        PETSc = petsc()
        self.description, self.model, self.comm = d, d, comm
        self.engines: dict[str, object] = {}
        rank, size = comm.getRank(), comm.getSize()
        nx, ny, el, m = d.nx, d.ny, d.el, d.m
        order = Order(nx, ny, d.order_seed)
        # 1–2. partition the element graph, then every element to its part
        k, part = partition(comm, order, d.partitioner)
        self.partition = stats(comm, order, k, part)
        mine = redistribute(comm, k, part)
        empty = comm.tompi4py().allgather(int(mine.size == 0)) if size > 1 else [int(mine.size == 0)]
        if any(empty):  # on every rank: an empty rank would leave the others waiting in a collective call
            raise ModelError(f"DistributedPlateGrid: rank {empty.index(1)} of {size} got no elements of the "
                             f"{nx} × {ny} grid; use fewer ranks or a finer grid")
        g = order.grid_index(mine)
        ei, ej = g % nx, g // nx
        corners = [(int(round(xi)), int(round(eta))) for xi, eta in el.node_reference]
        conn = np.stack([(ej + dj) * (nx + 1) + ei + di for di, dj in corners], axis=1)
        self.nodes = nodes = np.unique(conn)  # natural node ids j·(nx + 1) + i, sorted
        ni, nj = nodes % (nx + 1), nodes // (nx + 1)
        # a node belongs to the lowest rank among the (≤ 4) elements around it
        around = [(ni + di, nj + dj) for di in (-1, 0) for dj in (-1, 0)]
        touch = np.full((nodes.size, 4), -1, dtype=np.int64)
        for c, (ii, jj) in enumerate(around):
            ok = (ii >= 0) & (ii < nx) & (jj >= 0) & (jj < ny)
            touch[ok, c] = order.element(jj[ok] * nx + ii[ok])
        ring = np.unique(touch[touch >= 0])
        ring_rank = owners(comm, order, k, part, ring)
        del k, part
        trank = np.where(touch >= 0, ring_rank[np.searchsorted(ring, np.maximum(touch, 0))], size)
        self.owned = trank.min(axis=1) == rank
        del touch, ring, ring_rank, trank
        # local coordinates: node by node, the vectors in the System's (length, name) order
        vecs = sorted({v for nd in el.node_dofs for v in nd}, key=lambda t: (len(t), t))
        self.vectors, self.dpn = vecs, len(vecs) * m
        a, b = d.width / nx, d.height / ny
        mesh = d.mesh
        q0 = np.zeros((nodes.size, len(vecs), m))
        for v, name in enumerate(vecs):
            if name == "r":
                q0[:, v] = mesh.origin + (ni * a)[:, None] * mesh.e1 + (nj * b)[:, None] * mesh.e2
            elif name in ("r_x", "r_y"):
                q0[:, v] = mesh.e1 if name == "r_x" else mesh.e2
        self.q0 = q0.reshape(-1)
        nloc = self.q0.size
        # fixed coordinates: those of the template node of the same kind (corner, edge, interior)
        tmask, tval = self._template_conditions(d, vecs)
        ti = np.where(ni == 0, 0, np.where(ni == nx, d.tx, 1))
        tj = np.where(nj == 0, 0, np.where(nj == ny, d.ty, 1))
        tnode = mesh.grid[tj, ti]
        fixed = tmask[tnode].reshape(-1)
        value = tval[tnode].reshape(-1)
        self.fixed_idx = np.flatnonzero(fixed)
        self.fixed_val = np.where(np.isnan(value), self.q0, value)[self.fixed_idx]
        # 3. global free numbers: owned nodes in blocks by rank, halo numbers from their owners
        nfree = (~fixed.reshape(nodes.size, self.dpn)).sum(axis=1)
        counts = np.where(self.owned, nfree, 0)
        mpi = comm.tompi4py()
        self.n_own = int(counts.sum())
        offset = int(mpi.exscan(self.n_own) or 0) if size > 1 else 0
        self.n_free = int(mpi.allreduce(self.n_own)) if size > 1 else self.n_own
        first = offset + np.cumsum(counts) - counts
        nn = (nx + 1) * (ny + 1)
        V = PETSc.Vec().createMPI((PETSc.DECIDE, nn), comm=comm)
        V.setValues(nodes[self.owned].astype(PETSc.IntType), first[self.owned].astype(float))
        V.assemblyBegin()
        V.assemblyEnd()
        idx = PETSc.IS().createGeneral(nodes.astype(PETSc.IntType), comm=PETSc.COMM_SELF)
        loc = PETSc.Vec().createSeq(nodes.size, comm=PETSc.COMM_SELF)
        sc = PETSc.Scatter().create(V, idx, loc, None)
        sc.scatter(V, loc, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
        first = np.rint(loc.getArray(readonly=True)).astype(np.int64)
        for o in (sc, loc, idx, V):
            o.destroy()
        free = ~fixed.reshape(nodes.size, self.dpn)
        rank_in_node = np.cumsum(free, axis=1) - 1
        self.red = np.where(free, first[:, None] + rank_in_node, -1).reshape(-1)
        own_coord = np.repeat(self.owned, self.dpn) & (self.red >= 0)
        self.own_local = np.flatnonzero(own_coord)[np.argsort(self.red[own_coord], kind="stable")]
        # elements: local connectivity and dof maps, one set with the template's parameters
        lconn = np.searchsorted(nodes, conn)
        vpos = {v: j for j, v in enumerate(vecs)}
        dm = np.empty((mine.size, el.ndof), dtype=np.int64)
        for (ln, vec, comp), li in el.local_index.items():
            dm[:, li] = lconn[:, ln] * self.dpn + vpos[vec] * m + comp
        es = ElementSet(el, lconn, np.repeat(d.par[None, :], mine.size, axis=0), el.name)
        self.sets = [_SetData(es, dm, self.q0)]
        self.elements = mine  # description numbers of this rank's elements
        # loads of this rank's elements (halo coordinates too: the engine adds them over ranks)
        flat = dm.ravel()
        self.Q_gravity = np.zeros(nloc)
        if d.gravity is not None:
            rho = d.par[el.params.index(el.manifest["density"])]
            Qe = el.distributed_load(d.par[None, :], rho * d.gravity[None, :])[0]
            self.Q_gravity = np.bincount(flat, np.tile(Qe, mine.size), minlength=nloc)
        Pe = el.distributed_load(d.par[None, :], d.pressure[None, :])[0]
        self.F_ext = self.Q_gravity + np.bincount(flat, np.tile(Pe, mine.size), minlength=nloc)
        for i, j, vec, f in d.point_loads:  # on the owner only
            at = np.searchsorted(nodes, j * (nx + 1) + i)
            if at < nodes.size and nodes[at] == j * (nx + 1) + i and self.owned[at]:
                self.F_ext[at * self.dpn + vpos[vec] * m + np.arange(m)] += f
        # −q·Q_g over the fixed coordinates: this rank's elements' share (the engine sums it)
        self.qg_fixed = float(self.fixed_val @ self.Q_gravity[self.fixed_idx])

    @staticmethod
    def _template_conditions(d: DistributedPlateGrid, vecs: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """Per template node: which local coordinates are fixed, and their value (NaN: the reference)."""
        nt = len(d.template.node_vectors)
        mask = np.zeros((nt, len(vecs), d.m), bool)
        val = np.full((nt, len(vecs), d.m), np.nan)
        for (node, vec, c), v in d.template.fixed.items():
            mask[node, vecs.index(vec), c] = True
            if v is not None:
                val[node, vecs.index(vec), c] = float(v)
        return mask.reshape(nt, -1), val.reshape(nt, -1)

    @property
    def n(self) -> int:
        return self.q0.size

    def coordinate(self, vector: str = "r", component: int = 0) -> int:
        """The position of a node's (vector, component) among its coordinates (``gather``'s last axis)."""
        if vector not in self.vectors or not 0 <= component < self.description.m:
            raise ModelError(f"coordinate {vector}.{component}: the nodes have {self.vectors}, components 0–2")
        return self.vectors.index(vector) * self.description.m + component

    def gather(self, q: np.ndarray, root: int = 0) -> np.ndarray | None:
        """The whole grid's coordinates on ``root`` ((ny + 1, nx + 1, coordinates per node), in the
        order of ``coordinate``); None on the other ranks (collective)."""
        d = self.description
        mine = (self.nodes[self.owned], np.asarray(q).reshape(self.nodes.size, self.dpn)[self.owned])
        got = self.comm.tompi4py().gather(mine, root=root)
        if got is None:
            return None
        out = np.empty(((d.nx + 1) * (d.ny + 1), self.dpn))
        for ids, vals in got:
            out[ids] = vals
        return out.reshape(d.ny + 1, d.nx + 1, self.dpn)

    @property
    def petsc_engine(self) -> type:
        """The engine class ``PetscEngine.make`` gives this system."""
        return DistributedPetscEngine


class _LocalContext(_Distributed):
    """The engine's PETSc objects for a ``LocalSystem``: its partition's elements and numbering."""

    def _ownership(self, system) -> tuple[int, int]:
        return system.n_own, system.n_free

    def _elements(self, system) -> list[tuple]:
        st = system.sets[0]
        return [(st, 0, st.n, st.dof_map, system.red[st.dof_map])]

    def _rigid_basis(self) -> np.ndarray:
        s = self.system
        m = s.description.m
        own = s.own_local
        comp = own % m
        vec = np.array(s.vectors)[(own % s.dpn) // m]
        node_vec = s.q0.reshape(-1, m)[own // m]  # the reference vector each coordinate belongs to
        B = np.zeros((own.size, m + 3))
        B[np.arange(own.size)[vec == "r"], comp[vec == "r"]] = 1.0
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            B[:, m + k] = np.cross(e, node_vec)[np.arange(own.size), comp]
        return B


class DistributedPetscEngine(PetscEngine):
    """The PETSc engine on a ``LocalSystem``: the same primitives, on the local coordinates."""

    def __init__(self, system):
        super(PetscEngine, self).__init__(system)
        d = self.ctx = _LocalContext(system)
        self.PETSc = d.PETSc
        s = system
        self.q = s.q0.copy()
        self.q[s.fixed_idx] = s.fixed_val
        self._F = self._Qg = self._M = self._kspM = None
        self._A_ready = False
        self._out_scatters: dict[tuple, tuple] = {}
        # the local coordinate of every global free number this rank touches (ctx.need)
        loc = np.flatnonzero(s.red >= 0)
        loc = loc[np.argsort(s.red[loc], kind="stable")]
        self.need_local = loc[np.searchsorted(s.red[loc], d.need)]
        self.qg_fixed = self.allsum(s.qg_fixed)

    def _own(self, a: np.ndarray):
        X = self.ctx.x.duplicate()
        X.setArray(np.asarray(a, float)[self.system.own_local])
        return X

    def _summed(self, a: np.ndarray):
        """A Vec of this rank's local loads summed over the ranks."""
        F = self.ctx.x.duplicate()
        F.set(0.0)
        F.setValues(self.ctx.need, a[self.need_local], addv=self.PETSc.InsertMode.ADD_VALUES)
        F.assemblyBegin()
        F.assemblyEnd()
        return F

    def full(self, x, fixed: bool = True) -> np.ndarray:
        """The local coordinates (own and halo) from x; the fixed ones prescribed, or zero."""
        d, s = self.ctx, self.system
        d.scatter.scatter(x, d.xloc, addv=self.PETSc.InsertMode.INSERT_VALUES, mode=self.PETSc.ScatterMode.FORWARD)
        out = np.zeros(s.n)
        out[self.need_local] = d.xloc.getArray(readonly=True)
        if fixed:
            out[s.fixed_idx] = s.fixed_val
        return out

    def _state(self, X) -> np.ndarray:
        d = self.ctx
        d.scatter.scatter(X, d.xloc, addv=self.PETSc.InsertMode.INSERT_VALUES, mode=self.PETSc.ScatterMode.FORWARD)
        self.q[self.need_local] = d.xloc.getArray(readonly=True)
        return self.q

    def values(self, x, idx: list[int]) -> np.ndarray:
        raise ModelError("outputs by coordinate index are not available on a DistributedPlateGrid yet: "
                         "gather the state with system.gather(result.q) instead")

    def external(self):
        if self._F is None:
            self._F = self._summed(self.system.F_ext)
        return self._F

    def gravity_potential(self, x) -> float:
        if self._Qg is None:
            self._Qg = self._summed(self.system.Q_gravity)
        return -(float(x.dot(self._Qg)) + self.qg_fixed)
