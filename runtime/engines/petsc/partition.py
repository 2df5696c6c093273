"""Partitioning a rectangle grid's elements over MPI ranks before the mesh is expanded.

The element graph (two elements adjacent when they share a node: the couplings of the tangent)
is built in parallel, each rank holding a contiguous block of the description's element order,
and split by PETSc's ``MatPartitioning``. The Debian PETSc 3.18 has PT-Scotch (``ptscotch``, the
default here); ParMETIS, Chaco and Party are not built in, and 'average' and 'square' ignore the
graph. ``stats`` reports the edge cut (graph edges between ranks) and the load balance (the
largest part over the mean), which benchmarks/parallel_partition.py compares with today's
contiguous blocks on a randomly permuted element order.

The description's element order is a bijection of the grid's (i, j) order: ``Order`` with
``seed=None`` is the grid's row-major order, with a seed a pseudo-random permutation
k ↦ (a k + b) mod N (a odd and coprime to N), computed element by element, so no rank stores
a table of the whole mesh.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import ModelError

PARTITIONERS = ("ptscotch", "parmetis", "chaco", "party", "average", "square", "contiguous")


class Order:
    """The description's element numbering k ∈ [0, N) of an nx × ny grid: k ↦ (i, j) and back."""

    def __init__(self, nx: int, ny: int, seed: int | None = None):
        self.nx, self.ny, self.N = nx, ny, nx * ny
        if seed is None:
            self.a, self.b = 1, 0
        else:
            rng = np.random.default_rng(seed)
            a = int(rng.integers(self.N // 3, max(self.N // 3 + 1, self.N))) | 1
            while math.gcd(a, self.N) != 1:
                a += 2
            self.a, self.b = a % self.N or 1, int(rng.integers(0, self.N))
        self.a_inv = pow(self.a, -1, self.N) if self.N > 1 else 1

    def grid_index(self, k: np.ndarray) -> np.ndarray:
        """The row-major grid index j·nx + i of description element k."""
        return (np.asarray(k, np.int64) * self.a + self.b) % self.N

    def element(self, g: np.ndarray) -> np.ndarray:
        """The description number k of the element at row-major grid index g."""
        return ((np.asarray(g, np.int64) - self.b) * self.a_inv) % self.N


def block(n: int, rank: int, size: int) -> tuple[int, int]:
    """PETSc's default contiguous share [lo, hi) of n items on ``rank`` of ``size``."""
    base, extra = divmod(n, size)
    lo = rank * base + min(rank, extra)
    return lo, lo + base + (1 if rank < extra else 0)


def neighbours(order: Order, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols): the element-graph edges of elements k (sharing a node: up to 8 neighbours)."""
    g = order.grid_index(k)
    i, j = g % order.nx, g // order.nx
    rows, cols = [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            ii, jj = i + di, j + dj
            ok = (ii >= 0) & (ii < order.nx) & (jj >= 0) & (jj < order.ny)
            rows.append(np.flatnonzero(ok))
            cols.append(order.element(jj[ok] * order.nx + ii[ok]))
    return np.concatenate(rows), np.concatenate(cols)


def partition(comm, order: Order, method: str = "ptscotch") -> tuple[np.ndarray, np.ndarray]:
    """(k, part): this rank's block of description elements and the rank each goes to."""
    from .engine import petsc
    PETSc = petsc()
    if method not in PARTITIONERS:
        raise ModelError(f"partitioner {method!r}: use one of {', '.join(PARTITIONERS)}")
    size, rank = comm.getSize(), comm.getRank()
    lo, hi = block(order.N, rank, size)
    k = np.arange(lo, hi, dtype=np.int64)
    if method == "contiguous" or size == 1:  # today's split: blocks of the description's order
        return k, np.full(k.size, rank, dtype=np.int64)
    r, c = neighbours(order, k)
    indptr = np.zeros(k.size + 1, dtype=PETSc.IntType)
    np.cumsum(np.bincount(r, minlength=k.size), out=indptr[1:])
    srt = np.argsort(r, kind="stable")
    cols = c[srt].astype(PETSc.IntType)
    A = PETSc.Mat().createAIJ(((k.size, order.N), (k.size, order.N)), csr=(indptr, cols, np.ones(cols.size)),
                              comm=comm)
    mp = PETSc.MatPartitioning().create(comm)
    mp.setAdjacency(A)
    try:
        mp.setType(method)
    except PETSc.Error:
        raise ModelError(f"partitioner {method!r} is not in this PETSc build (Debian's has ptscotch, "
                         "average and square)") from None
    mp.setFromOptions()
    parts = PETSc.IS()
    mp.apply(parts)
    out = parts.getIndices().astype(np.int64)
    for o in (parts, mp, A):
        o.destroy()
    return k, out


def redistribute(comm, k: np.ndarray, part: np.ndarray) -> np.ndarray:
    """The description elements each rank receives (sorted), from (k, part) of every rank."""
    mpi = comm.tompi4py()
    size = comm.getSize()
    if size == 1:
        return np.sort(k)
    srt = np.argsort(part, kind="stable")
    send = np.ascontiguousarray(k[srt])
    scount = np.bincount(part, minlength=size).astype(np.int64)
    rcount = np.empty(size, dtype=np.int64)
    mpi.Alltoall(scount, rcount)
    recv = np.empty(int(rcount.sum()), dtype=np.int64)
    from mpi4py import MPI
    mpi.Alltoallv([send, (scount, None), MPI.INT64_T], [recv, (rcount, None), MPI.INT64_T])
    return np.sort(recv)


def owners(comm, order: Order, k: np.ndarray, part: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """The rank that holds each description element of ``wanted`` (from the distributed (k, part)):
    one Vec over the description's order, scattered at the wanted elements only."""
    from .engine import petsc
    PETSc = petsc()
    v = PETSc.Vec().createMPI((k.size, order.N), comm=comm)
    v.setArray(part.astype(float))
    idx = PETSc.IS().createGeneral(np.asarray(wanted, PETSc.IntType), comm=PETSc.COMM_SELF)
    loc = PETSc.Vec().createSeq(len(wanted), comm=PETSc.COMM_SELF)
    sc = PETSc.Scatter().create(v, idx, loc, None)
    sc.scatter(v, loc, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
    out = np.rint(loc.getArray(readonly=True)).astype(np.int64)
    for o in (sc, loc, idx, v):
        o.destroy()
    return out


def stats(comm, order: Order, k: np.ndarray, part: np.ndarray) -> dict:
    """The partition's quality: edge cut (element-graph edges whose elements are on different
    ranks), load balance (largest part / mean part), and the largest rank's interface elements."""
    mpi = comm.tompi4py()
    size = comm.getSize()
    r, c = neighbours(order, k)
    pc = owners(comm, order, k, part, c)
    cut_local = int(np.sum(part[r] != pc))
    edges = int(mpi.allreduce(r.size)) // 2
    cut = int(mpi.allreduce(cut_local)) // 2
    counts = np.zeros(size, dtype=np.int64)
    np.add.at(counts, part, 1)
    counts = np.asarray(mpi.allreduce(counts))
    mine = np.zeros(size, dtype=np.int64)
    np.add.at(mine, part[np.unique(r[part[r] != pc])], 1)
    iface = np.asarray(mpi.allreduce(mine))
    return dict(edges=edges, cut=cut, cut_fraction=cut / max(edges, 1),
                balance=float(counts.max() / (order.N / size)), counts=counts.tolist(),
                interface_max=int(iface.max()))
