"""An engine on PETSc (petsc4py, MPI): the solvers' primitives on a model distributed over ranks.

Run a script under ``mpiexec -n N python script.py`` and call ``solve_static(system,
engine="petsc")`` or ``integrate(..., engine="petsc")``: every rank builds the same Model and
System — the numbering, constraint elimination and loads, about 0.1 kB per coordinate; the
reference measures e0 are computed (and checked finite) for the rank's own elements only, and the
serial engines' sparsity pattern and mass matrix are built only on first use, which this engine
never makes; a plate grid built by partitions, runtime/engines/petsc/distributed.py, gives each
rank only its part — and every rank runs the solvers' loops (load stepping, Newton, the generalized-α
step, recording: runtime/solvers/) on this engine's primitives (``PetscEngine``):

- rank r owns a contiguous block of the free coordinates (PETSc's default row layout) and a
  contiguous block of every element set; it evaluates its elements with the same generated
  kernels and kernel cache as the serial runtime, ``CHUNK`` elements per call;
- the tangent is a parallel AIJ matrix. Each rank sums its elements' matrices into compressed
  rows over the coordinates they touch (owned and ghost), through positions computed once from
  the node adjacency of its own elements only, and adds those rows to the matrix (off-rank rows
  travel with PETSc's assembly); the preallocation is the ranks' row counts summed. No rank holds
  anything the size of the whole model's matrix. The residual is a parallel vector; each rank's
  ghost coordinates come through a VecScatter;
- the linear solve is a KSP (default: a direct Cholesky by MUMPS, ``-ksp_type preonly -pc_type
  cholesky -pc_factor_mat_solver_type mumps``; any PETSc options database entry overrides it,
  e.g. ``-ksp_type cg -pc_type gamg``). The tangent carries the rigid-body motions of the
  reference as its near-null space (translations, and rotations applied to every nodal vector),
  which GAMG uses to build its coarse spaces (benchmarks/petsc_solvers.py: several times fewer
  iterations on a thin plate);
- constraints are eliminated exactly as in the serial runtime (the unknowns are the free
  coordinates), and the result returns on every rank as the usual StaticResult or DynamicResult;
- the time loop's iteration matrix (1 − α_f) K + c_m M goes into the same matrix (M, assembled
  once in parallel, added on its subset pattern), and the energies and outputs are computed in
  parallel (each rank its elements' strain energy, summed; the outputs scattered alone), so no rank
  gathers the whole state during a run. PETSc's TS alpha2 is not used: it interpolates the state
  where this scheme interpolates the forces, and starts from an estimated acceleration
  (benchmarks/petsc_alpha2_check.py).

A singular or indefinite tangent gives the serial runtime's SingularModelError on every rank (the
factorisation's failure is collective in PETSc), so no rank is left waiting.

Needs petsc4py (and mpi4py for more than one rank): see the README's set-up. Without them the
rest of ancfgen works as before and ``engine="petsc"`` says in one line what to install.
"""
from __future__ import annotations

import numpy as np

from ...errors import ConvergenceError, ModelError, SingularModelError
from ..base import Engine

INSTALL_HINT = ("apt-get install petsc-dev, then PETSC_DIR=$(pkg-config --variable=prefix PETSc) "
                "pip install --no-build-isolation petsc4py==3.18.5 mpi4py (see the README's set-up)")
# MUMPS's null-pivot detection (ICNTL(24) = 1) makes a singular tangent visible: INFOG(28) counts
# the null pivots, and a solve with any is refused like the serial runtime's zero pivots
DEFAULT_OPTIONS = {"ksp_type": "preonly", "pc_type": "cholesky", "pc_factor_mat_solver_type": "mumps",
                   "mat_mumps_icntl_24": "1"}
LINEAR_RESIDUAL_TOL = 1e-6  # ‖A Δx + r‖ ≤ this · ‖r‖, else the solve failed (an iterative KSP, a singular A)


def petsc():
    """The initialised petsc4py.PETSc module, or a ModelError naming what to install."""
    try:
        import petsc4py
    except ImportError as exc:
        raise ModelError(f"engine='petsc' needs petsc4py ({exc}): {INSTALL_HINT}") from None
    import sys
    petsc4py.init(sys.argv)
    from petsc4py import PETSc
    return PETSc


def available() -> bool:
    try:
        import petsc4py  # noqa: F401
        return True
    except ImportError:
        return False


def status() -> str:
    """'available', or what is missing and how to install it (a line a user can act on)."""
    return "available" if available() else f"missing petsc4py: {INSTALL_HINT}"


CHUNK = 512  # elements per kernel call of the parallel assembly: bounded buffers (~chunk·ndof² numbers)
SERIAL_MESSAGE_LIMIT = 200_000  # free coordinates up to which a singular tangent is re-factorised serially
# (on every rank) to name the free coordinates, as the serial runtime's message does


class _LocalPattern:
    """This rank's elements summed into compressed rows over the coordinates they touch (owned and
    ghost: ``need``, sorted global free numbers), with every element entry's storage position
    precomputed per chunk of ``CHUNK`` elements relative to the chunk's range of positions: the
    assembly is one kernel call and one short ``np.bincount`` per chunk, and nothing of the size
    of the whole model is built on any rank."""

    def __init__(self, lred_maps: list[np.ndarray], nl: int, m: int | None):
        from ...linalg.linsolve import _VectorBlocks, _sorted_unique
        self.chunk = CHUNK
        blocks = _VectorBlocks.of(nl, lred_maps, m) if nl and m else None
        if blocks is not None:
            # the pattern on the graph of nodal vectors (m² fewer pairs than entries); its storage is
            # compressed columns, the same as compressed rows for this symmetric pattern
            indptr, indices, positions = blocks.compressed_columns()
        else:  # coordinates not in vectors of m consecutive numbers: entry by entry
            keys = _sorted_unique(np.concatenate([self._keys(rm, nl) for rm in lred_maps]))
            cols = keys // max(nl, 1)
            indices = (keys - cols * nl).astype(np.int32)
            indptr = np.zeros(nl + 1, dtype=np.int64)
            np.cumsum(np.bincount(cols, minlength=nl), out=indptr[1:])
            positions = []
            for rm in lred_maps:
                nd = rm.shape[1]
                r, c = np.repeat(rm, nd, axis=1).ravel(), np.tile(rm, (1, nd)).ravel()
                pos = np.full(r.size, keys.size, dtype=np.int64)
                ok = (r >= 0) & (c >= 0)
                pos[ok] = np.searchsorted(keys, c[ok] * nl + r[ok])
                positions.append(pos)
            del keys, cols
        self.nl, self.indptr, self.indices = nl, indptr, indices
        self.nnz = int(indptr[-1])
        # compressed columns → rows: entry (a, b) of an element block lies at the CSC position of (b, a)
        self.chunks: list[list[tuple]] = []  # per set: (first element, p0, p1, rel, c0, c1, lrel)
        for rm, pos in zip(lred_maps, positions):
            ne, nd = rm.shape
            pos = pos.reshape(ne, nd, nd)
            out = []
            for e0 in range(0, ne, self.chunk):
                pc = np.ascontiguousarray(pos[e0:e0 + self.chunk].transpose(0, 2, 1)).reshape(-1)
                real = pc[pc < self.nnz]
                p0, p1 = (int(real.min()), int(real.max()) + 1) if real.size else (0, 0)
                rel = np.where(pc < self.nnz, pc - p0, p1 - p0).astype(np.int32)
                lc = rm[e0:e0 + self.chunk].reshape(-1)
                lreal = lc[lc >= 0]
                c0, c1 = (int(lreal.min()), int(lreal.max()) + 1) if lreal.size else (0, 0)
                lrel = np.where(lc >= 0, lc - c0, c1 - c0).astype(np.int32)
                out.append((e0, p0, p1, rel, c0, c1, lrel))
            self.chunks.append(out)

    @staticmethod
    def _keys(rm: np.ndarray, nl: int) -> np.ndarray:
        nd = rm.shape[1]
        r, c = np.repeat(rm, nd, axis=1).ravel(), np.tile(rm, (1, nd)).ravel()
        ok = (r >= 0) & (c >= 0)
        return c[ok] * nl + r[ok]

    def assemble(self, block) -> np.ndarray:
        """The local rows' storage from ``block(k, e0, e1)``: set k's blocks of its elements e0:e1."""
        data = np.zeros(self.nnz)
        for k, chunks in enumerate(self.chunks):
            for e0, p0, p1, rel, *_ in chunks:
                self.add(data, p0, p1, rel, block(k, e0, e0 + self.chunk))
        return data

    @staticmethod
    def add(out: np.ndarray, lo: int, hi: int, rel: np.ndarray, values: np.ndarray) -> None:
        """out[lo:hi] += the values summed by their chunk-relative positions (hi − lo: dropped)."""
        if hi - lo > 4 * rel.size:  # a chunk touching far-apart columns (a partition's halo): no
            keep = rel < hi - lo     # transient of the whole range (+0.3 GB at 256² on 2 ranks)
            np.add.at(out, lo + rel[keep], values.reshape(-1)[keep])
        elif hi > lo:
            out[lo:hi] += np.bincount(rel, weights=values.reshape(-1), minlength=hi - lo + 1)[:hi - lo]


class _Distributed:
    """A system's PETSc objects and this rank's share of the elements, created once."""

    def __init__(self, system):
        PETSc = self.PETSc = petsc()
        self.comm = PETSc.COMM_WORLD
        self.rank, self.size = self.comm.getRank(), self.comm.getSize()
        self.system = system
        own, self.n = self._ownership(system)
        self.x = PETSc.Vec().createMPI((own, self.n), comm=self.comm)
        self.lo, self.hi = self.x.getOwnershipRange()
        self.ranges = np.asarray(self.x.getOwnershipRanges(), dtype=np.int64)
        from ...linalg.linsolve import _sorted_unique
        self.parts = self._elements(system)
        need = [red[red >= 0] for *_, red in self.parts]
        need = _sorted_unique(np.concatenate(need)) if need else np.zeros(0, np.int64)
        self.need = need.astype(PETSc.IntType)
        # the reference measures of this rank's elements only (the System computes none of them for
        # this engine), checked finite here: the same error on every rank
        self.e0s = [st.reference_measures(slice(a, b)) for st, a, b, dm, red in self.parts]
        self._collective(self._check_e0)
        self.xloc = PETSc.Vec().createSeq(len(self.need), comm=PETSc.COMM_SELF)
        is_need = PETSc.IS().createGeneral(self.need, comm=PETSc.COMM_SELF)
        self.scatter = PETSc.Scatter().create(self.x, is_need, self.xloc, None)
        # local numbering: position in need (−1: fixed); the local pattern and its global columns
        lred = [np.where(red >= 0, np.searchsorted(need, np.maximum(red, 0)), -1) for *_, red in self.parts]
        self.local = loc = _LocalPattern(lred, int(need.size), system.model.m)
        del lred
        self.rowptr = loc.indptr.astype(PETSc.IntType)
        self.cols = self.need[loc.indices]  # global column of every local entry
        self.nnz = self._preallocation()
        loc.indptr = loc.indices = None  # rowptr and cols replace them
        self.A = self.new_matrix()
        self.near_null = self._rigid_modes()
        self.A.setNearNullSpace(self.near_null)
        self.ksp = PETSc.KSP().create(comm=self.comm)
        opts = PETSc.Options()
        for k, v in DEFAULT_OPTIONS.items():
            if not opts.hasName(k):
                opts.setValue(k, v)
        if opts.getString("pc_type", "") == "gamg" and not opts.hasName("pc_gamg_reuse_interpolation"):
            # a Newton tangent changes between iterations: GAMG's kept interpolation (and its smoothers'
            # eigenvalue estimates) then make the preconditioner indefinite (CG fails with
            # DIVERGED_INDEFINITE_PC at the second iteration of the nonlinear test plate)
            opts.setValue("pc_gamg_reuse_interpolation", "0")
        self.ksp.setOperators(self.A)
        self.ksp.setFromOptions()

    def _ownership(self, system) -> tuple[int, int]:
        """(owned free coordinates or PETSc.DECIDE, all free coordinates): PETSc's default blocks."""
        return self.PETSc.DECIDE, int(system.free.size)

    def _elements(self, system) -> list[tuple]:
        """This rank's elements, per set (set, first, end, dof map, free numbers): a contiguous share
        of every set, in the mesh's order (runtime/engines/petsc/distributed.py: a partition)."""
        parts = []
        for st in system.sets:
            a, b = st.n * self.rank // self.size, st.n * (self.rank + 1) // self.size
            dm = st.dof_map[a:b]
            parts.append((st, a, b, dm, system.reduced[dm]))
        return parts

    def _check_e0(self) -> None:
        from ...system.validate import element_data
        for k, ((st, a, b, dm, red), e0) in enumerate(zip(self.parts, self.e0s)):
            element_data(k, st, "reference measures e0", e0, first=a)

    def _collective(self, check) -> None:
        """Run ``check`` on every rank; if it raises a ModelError on any, raise the first rank's
        message on all (no rank continues into a collective call alone)."""
        try:
            check()
            msg = None
        except ModelError as exc:
            msg = str(exc)
        msgs = self.comm.tompi4py().allgather(msg) if self.size > 1 else [msg]
        bad = [m for m in msgs if m is not None]
        if bad:
            raise ModelError(bad[0])

    def _preallocation(self) -> tuple[np.ndarray, np.ndarray]:
        """(d_nnz, o_nnz) of the owned rows: every rank's local row lengths (split by the row
        owner's column block) summed over ranks: exact where one rank's elements cover a row, an
        upper bound on rows shared by several ranks (PETSc frees the unused room at assembly)."""
        PETSc, loc = self.PETSc, self.local
        counts = np.diff(loc.indptr)
        owner = np.searchsorted(self.ranges, self.need, side="right") - 1
        lo_e = np.repeat(self.ranges[owner].astype(np.int32), counts)
        hi_e = np.repeat(self.ranges[owner + 1].astype(np.int32), counts)
        diag = (self.cols >= lo_e) & (self.cols < hi_e)
        del lo_e, hi_e
        d = np.add.reduceat(diag, loc.indptr[:-1].astype(np.int64)) if loc.nnz else np.zeros(loc.nl, np.int64)
        d = np.where(counts > 0, d, 0)
        out = []
        for v in (d, counts - d):
            V = self.x.duplicate()
            V.set(0.0)
            V.setValues(self.need, v.astype(float), addv=PETSc.InsertMode.ADD_VALUES)
            V.assemblyBegin()
            V.assemblyEnd()
            out.append(np.rint(V.getArray(readonly=True)).astype(np.int64))
            V.destroy()
        m, n = self.hi - self.lo, self.n
        return (np.minimum(out[0], m).astype(PETSc.IntType), np.minimum(out[1], n - m).astype(PETSc.IntType))

    def _rigid_modes(self):
        """The near-null space for an algebraic multigrid (GAMG): the plate's (or beam's) rigid-body
        motions on the owned free coordinates, orthonormalised: m translations of the positions,
        and the infinitesimal rotations e_k × v applied to every nodal vector v (position and
        slopes) of the reference, which leave every strain of the stress-free state unchanged."""
        B = self._rigid_basis()
        vecs = []
        for k in range(B.shape[1]):
            v = self.x.duplicate()
            v.setArray(B[:, k])
            for w in vecs:  # Gram–Schmidt, twice for round-off (MatNullSpaceCreate needs orthonormal)
                v.axpy(-v.dot(w), w)
            for w in vecs:
                v.axpy(-v.dot(w), w)
            nv = v.norm()
            if nv > 1e-10 * max(1.0, np.sqrt(B.shape[0])):
                v.scale(1.0 / nv)
                vecs.append(v)
        return self.PETSc.NullSpace().create(vectors=vecs, comm=self.comm)

    def _rigid_basis(self) -> np.ndarray:
        """The rigid-body motions on the owned free coordinates (rows), not yet orthonormal."""
        s = self.system
        m = s.model.m
        own = s.free[self.lo:self.hi]
        where = np.full(s.n, -1, dtype=np.int64)
        where[own] = np.arange(own.size)
        axes = (2,) if m == 2 else (0, 1, 2)  # in-plane rotation only for m = 2
        B = np.zeros((own.size, m + len(axes)))
        for vec, table in s._vector_table.items():
            ok = (table >= 0).all(axis=1)
            t = table[ok]
            val = s.q0[t]  # (nodes, m): the reference vector
            for c in range(m):
                w = where[t[:, c]]
                sel = w >= 0
                if vec == "r":
                    B[w[sel], c] = 1.0
                for j, k in enumerate(axes):
                    # (e_k × v)_c
                    if m == 3:
                        e = np.zeros(3)
                        e[k] = 1.0
                        rot = np.cross(e, val)[:, c]
                    else:
                        rot = (-val[:, 1], val[:, 0])[c]
                    B[w[sel], m + j] = rot[sel]
        return B

    def new_matrix(self):
        """A parallel AIJ matrix preallocated with the pattern of the reduced tangent."""
        PETSc, n, m = self.PETSc, self.n, self.hi - self.lo
        A = PETSc.Mat().createAIJ(((m, n), (m, n)), nnz=self.nnz, comm=self.comm)
        A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        return A

    @staticmethod
    def default_options() -> dict:
        return dict(DEFAULT_OPTIONS)

    def _add_matrix(self, A, data: np.ndarray) -> None:
        """A ← the local rows' sums, added over ranks (off-rank rows travel with PETSc's assembly)."""
        PETSc = self.PETSc
        A.zeroEntries()
        A.setValuesIJV(self.rowptr, self.cols, data[:self.local.nnz], addv=PETSc.InsertMode.ADD_VALUES,
                       rowmap=self.need)
        A.assemble()

    def element_forces(self, q: np.ndarray, f, A, scale: float = 1.0) -> None:
        """f ← the internal force of this rank's elements at q, summed over ranks (when f is a
        Vec) and A ← scale · K(q) (when A is a Mat), on the free coordinates."""
        PETSc, loc = self.PETSc, self.local
        floc = np.zeros(loc.nl) if f is not None else None
        data = np.zeros(loc.nnz) if A is not None else None
        for (st, a, b, dm, red), e0s, chunks in zip(self.parts, self.e0s, loc.chunks):
            for e0, p0, p1, rel, c0, c1, lrel in chunks:
                e1 = min(e0 + loc.chunk, b - a)
                qe = np.ascontiguousarray(q[dm[e0:e1]])
                e0_, par = e0s[e0:e1], st.par[a + e0:a + e1]
                if A is not None:
                    fe, Ke = st.el.force_jacobian(qe, e0_, par)
                    loc.add(data, p0, p1, rel, Ke)
                else:
                    fe = st.el.force(qe, e0_, par)
                if floc is not None:
                    loc.add(floc, c0, c1, lrel, fe)
        if f is not None:
            f.set(0.0)
            f.setValues(self.need, floc, addv=PETSc.InsertMode.ADD_VALUES)
            f.assemblyBegin()
            f.assemblyEnd()
        if A is not None:
            if scale != 1.0:
                data *= scale
            self._add_matrix(A, data)

    def mass_matrix(self):
        """The constant mass matrix on the free coordinates, assembled in parallel like K."""
        def block(k, e0, e1):
            st, a, b = self.parts[k][:3]
            return st.el.mass(st.par[a + e0:a + min(e1, b - a)])
        data = self.local.assemble(block)
        M = self.new_matrix()
        self._add_matrix(M, data)
        return M

    def null_pivots(self) -> int:
        """Null pivots MUMPS found in the last factorisation (0 for another solver)."""
        try:
            F = self.ksp.getPC().getFactorMatrix()
            return int(F.getMumpsInfog(28))
        except Exception:  # not MUMPS, or no factorisation (an iterative KSP)
            return 0

    def solved(self, dx, b) -> bool:
        """‖A Δx − b‖ ≤ LINEAR_RESIDUAL_TOL ‖b‖ (collective)."""
        t = b.duplicate()
        self.A.mult(dx, t)
        t.axpy(-1.0, b)
        return bool(t.norm() <= LINEAR_RESIDUAL_TOL * max(b.norm(), 1e-300))

    def full(self, v) -> np.ndarray:
        """A distributed vector as a numpy array on every rank."""
        scat, seq = self.PETSc.Scatter.toAll(v)
        scat.scatter(v, seq, addv=self.PETSc.InsertMode.INSERT_VALUES, mode=self.PETSc.ScatterMode.FORWARD)
        return seq.getArray(readonly=True).copy()


class PetscEngine(Engine):
    """The solvers' primitives on PETSc: vectors are parallel Vecs over the owned free coordinates,
    the iteration matrix A = c_f K + c_m M a parallel AIJ matrix, its factors the KSP's (MUMPS
    Cholesky unless the options database says otherwise). Every rank runs the shared loops;
    the norms and dot products are PETSc's (collective), so every rank takes the same branch."""

    name = "petsc"
    title = "PETSc"
    features = frozenset({"static", "dynamic", "eigen", "refresh:reference"})

    @classmethod
    def usable(cls, system, explicit: bool) -> bool:
        petsc()  # a ModelError naming what to install
        return True

    @classmethod
    def make(cls, system) -> "PetscEngine":
        """A system built by partitions (runtime/engines/petsc/distributed.py) names its variant."""
        variant = getattr(system, "petsc_engine", None)
        return variant(system) if variant is not None else cls(system)

    def __init__(self, system):
        super().__init__(system)
        d = self.ctx = _Distributed(system)
        self.PETSc = d.PETSc
        s = system
        self.q = s.q0.copy()  # the all-coordinate template of the ghost gathers
        self.q[s.fixed_idx] = s.fixed_val
        self._F = self._Qg = self._M = self._kspM = None
        self._A_ready = False
        self._out_scatters: dict[tuple, tuple] = {}
        # −q·Q_g of the fixed coordinates (constant): the gravity potential adds it to the free part
        self.qg_fixed = float(self.q[s.fixed_idx] @ s.Q_gravity[s.fixed_idx]) if s.fixed_idx.size else 0.0

    # ------------------------------------------------------------------ vectors
    def _own(self, a: np.ndarray):
        X = self.ctx.x.duplicate()
        X.setArray(a[self.system.free[self.ctx.lo:self.ctx.hi]])
        return X

    def vector(self, q: np.ndarray):
        return self._own(np.asarray(q, float))

    def full(self, x, fixed: bool = True) -> np.ndarray:
        s = self.system
        out = np.zeros(s.n)
        out[s.free] = self.ctx.full(x)
        if fixed:
            out[s.fixed_idx] = s.fixed_val
        return out

    def values(self, x, idx: list[int]) -> np.ndarray:
        """q at ``idx`` on every rank: the free ones scattered from x (not the whole state)."""
        PETSc, s = self.PETSc, self.system
        key = tuple(idx)
        if key not in self._out_scatters:
            red = s.reduced[list(idx)] if idx else np.zeros(0, np.int64)
            iset = PETSc.IS().createGeneral(red[red >= 0].astype(PETSc.IntType), comm=PETSc.COMM_SELF)
            loc = PETSc.Vec().createSeq(int(np.sum(red >= 0)), comm=PETSc.COMM_SELF)
            self._out_scatters[key] = (red, loc, PETSc.Scatter().create(x, iset, loc, None))
        red, loc, scat = self._out_scatters[key]
        scat.scatter(x, loc, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
        o = self.q[list(idx)].copy()
        o[red >= 0] = loc.getArray(readonly=True)
        return o

    def norm(self, x) -> float:
        return float(x.norm())

    def dot(self, x, y) -> float:
        return float(x.dot(y))

    def on_root(self) -> bool:
        return self.ctx.rank == 0

    def _state(self, X) -> np.ndarray:
        """The all-coordinate q with this rank's coordinates (own and ghost) from X."""
        d = self.ctx
        d.scatter.scatter(X, d.xloc, addv=self.PETSc.InsertMode.INSERT_VALUES, mode=self.PETSc.ScatterMode.FORWARD)
        self.q[self.system.free[d.need]] = d.xloc.getArray(readonly=True)
        return self.q

    # ------------------------------------------------------------------ operators
    @property
    def M(self):
        """The constant mass matrix on the free coordinates, assembled in parallel (first use)."""
        if self._M is None:
            self._M = self.ctx.mass_matrix()
        return self._M

    def external(self):
        if self._F is None:
            self._F = self._own(self.system.F_ext)
        return self._F

    def forces(self, x, tangent: bool, c_f: float = 1.0, c_m: float = 0.0):
        d = self.ctx
        self._x = x
        f = d.x.duplicate()
        d.element_forces(self._state(x), f, d.A if tangent else None, scale=c_f)
        if tangent and c_m != 0.0:
            d.A.axpy(c_m, self.M, structure=self.PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        return f

    def factorise(self) -> None:
        d, PETSc = self.ctx, self.PETSc
        d.ksp.setOperators(d.A)
        try:
            d.ksp.setUp()
        except PETSc.Error as exc:
            raise _singular(self.system, self.full(self._x)) from exc
        if d.null_pivots() > 0:
            raise _singular(self.system, self.full(self._x))

    def solve(self, b):
        d = self.ctx
        dx = d.x.duplicate()
        d.ksp.solve(b, dx)
        reason = d.ksp.getConvergedReason()
        ok = reason >= 0 and d.solved(dx, b)
        if not ok and d.ksp.getType() != "preonly":
            raise _iterative_failure(d, reason)
        if not ok:
            raise _singular(self.system, self.full(self._x))
        return dx

    def mass_times(self, x):
        y = x.duplicate()
        self.M.mult(x, y)
        return y

    def solve_mass(self, b):
        """M a = b by the same direct solver (MUMPS's Cholesky of M, factorised once)."""
        PETSc = self.PETSc
        if self._kspM is None:
            k = self._kspM = PETSc.KSP().create(comm=self.ctx.comm)
            k.setType("preonly")
            k.getPC().setType("cholesky")
            k.getPC().setFactorSolverType("mumps")
            k.setOperators(self.M)
        a = b.duplicate()
        self._kspM.solve(b, a)
        if self._kspM.getConvergedReason() < 0:
            raise SingularModelError("the mass matrix on the free coordinates is singular: every free coordinate "
                                     "needs mass (check the density of every element set)")
        return a

    def allsum(self, x: float) -> float:
        return x if self.ctx.size == 1 else float(self.ctx.comm.tompi4py().allreduce(x))

    def strain_energy(self, x) -> float:
        """U summed over the ranks' own elements (no rank gathers the whole state)."""
        q = self._state(x)
        return self.allsum(sum(float(np.sum(st.el.energy(np.ascontiguousarray(q[dm]), e0, st.par[a:b])))
                               for (st, a, b, dm, red), e0 in zip(self.ctx.parts, self.ctx.e0s) if b > a))

    def gravity_potential(self, x) -> float:
        if self._Qg is None:
            self._Qg = self._own(self.system.Q_gravity)
        return -(float(x.dot(self._Qg)) + self.qg_fixed)


def _context(system) -> _Distributed:
    """The system's distributed data (tests and benchmarks reach the PETSc objects through it)."""
    from ..base import instance
    return instance(system, PetscEngine).ctx


def _iterative_failure(ctx, reason: int) -> ConvergenceError:
    """An iterative KSP that did not reach its tolerance (the same reason on every rank)."""
    names = {v: k for k, v in vars(ctx.PETSc.KSP.ConvergedReason).items() if isinstance(v, int)}
    ksp = ctx.ksp
    why = names.get(reason, str(reason)) if reason < 0 else f"a residual above {LINEAR_RESIDUAL_TOL:g} of the right-hand side"
    return ConvergenceError(f"PETSc's iterative linear solve (KSP {ksp.getType()}, PC {ksp.getPC().getType()}) "
                            f"failed after {ksp.getIterationNumber()} iterations: {why}. Raise -ksp_max_it, loosen -ksp_rtol, "
                            "or use the default direct solver (MUMPS: no -ksp_type/-pc_type options)")


def _singular(system, q: np.ndarray) -> SingularModelError:
    """The serial runtime's message (it names the free coordinates), computed on every rank when
    the model is small enough for a serial factorisation on each."""
    if not getattr(system, "distributed", False) and system.free.size <= SERIAL_MESSAGE_LIMIT:
        _, K = system.force_and_tangent_data(q)
        try:
            system.pattern.factor(K)
        except SingularModelError as exc:
            return exc
    return SingularModelError("PETSc's factorisation of the tangent failed (singular or indefinite): the model "
                              "may be under-constrained; fix more coordinates or check the mesh")
