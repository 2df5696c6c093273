"""Linear solvers for the reduced (free-coordinate) system, with the sparsity pattern fixed once.

Two storages share one interface: LAPACK band storage (beams and other chain-like meshes, after a
reverse Cuthill–McKee ordering when it narrows the band) and compressed columns for everything
else, factorised by CHOLMOD's supernodal Cholesky when the matrix is positive definite (the symbolic
analysis done once per pattern, runtime/linalg/cholmod.py) and by SuperLU's pivoted LU otherwise, or when
CHOLMOD is not installed.
Element matrices are scattered with precomputed indices and one ``np.bincount`` per element set,
so assembly has no Python loop over elements.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sps
from scipy.linalg import lapack
from scipy.sparse.csgraph import reverse_cuthill_mckee
from scipy.sparse.linalg import splu

from . import cholmod
from ..errors import SingularModelError

BAND_LIMIT = 48  # half-bandwidth above which SuperLU is used
PIVOT_TOL = 1e-14  # |pivot| / max |pivot| below which the matrix is declared singular (round-off level)


def _sorted_unique(keys: np.ndarray) -> np.ndarray:
    """np.unique by one sort (numpy ≥ 2.3's hash-based unique is ~50× slower on these keys)."""
    if keys.size == 0:
        return keys
    keys = np.sort(keys)
    keep = np.empty(keys.size, bool)
    keep[0] = True
    np.not_equal(keys[1:], keys[:-1], out=keep[1:])
    return keys[keep]


class _VectorBlocks:
    """The pattern on the graph of nodal vectors: an element couples every free coordinate of its
    vectors, so the coordinate pattern is the vector pattern with each block (V_i, V_j) expanded to
    the free components of V_i × those of V_j. One sort of the element's vector pairs (m² fewer
    than its entries) gives everything; the entries' positions are then sums of offsets."""

    def __init__(self, n: int, m: int, vec_maps: list[np.ndarray], red_vec: np.ndarray):
        self.n, self.m, self.vec_maps, self.red_vec = n, m, vec_maps, red_vec
        self.nv = red_vec.shape[0]
        free = red_vec >= 0
        self.nfree = free.sum(axis=1)
        self.rank = np.cumsum(free, axis=1) - 1  # rank of a free component among its vector's free ones
        big = np.iinfo(np.int64).max
        self.rmin = np.where(free, red_vec, big).min(axis=1)
        self.rmax = red_vec.max(axis=1)
        keys = []
        for V in vec_maps:
            nvl = V.shape[1]
            vi = np.repeat(V, nvl, axis=1).ravel()
            vj = np.tile(V, (1, nvl)).ravel()
            keep = (self.nfree[vi] > 0) & (self.nfree[vj] > 0)
            keys.append(vj[keep] * self.nv + vi[keep])
        self.keys = _sorted_unique(np.concatenate(keys)) if keys else np.zeros(0, np.int64)
        self.bj = self.keys // self.nv
        self.bi = self.keys - self.bj * self.nv

    @classmethod
    def of(cls, n: int, red_maps: list[np.ndarray], m: int) -> "_VectorBlocks | None":
        """The vector blocks of these reduced maps, or None if their coordinates do not come in
        vectors of m consecutive numbers (free ones consecutive, fixed ones −1) in local order."""
        bases, rows = [], []
        for rm in red_maps:
            ne, nd = rm.shape
            if nd % m:
                return None
            r3 = rm.reshape(ne, nd // m, m)
            # a vector's identity: its first free number less that component's rank (−1: all fixed)
            free = r3 >= 0
            rank = np.cumsum(free, axis=2) - 1
            base = np.where(free, r3 - rank, np.iinfo(np.int64).max).min(axis=2)
            base[~free.any(axis=2)] = -1
            if np.any(free & (r3 != base[..., None] + rank)):
                return None
            bases.append(base)
            rows.append(r3.reshape(-1, m))
        if not bases:
            return None
        allb = np.concatenate([b.ravel() for b in bases])
        allr = np.concatenate(rows)
        order = np.argsort(allb, kind="stable")
        sb, sr = allb[order], allr[order]
        first = np.ones(sb.size, bool)
        first[1:] = sb[1:] != sb[:-1]
        ids = sb[first]
        group = np.cumsum(first) - 1
        red_vec = sr[first]
        if np.any(sr != red_vec[group]):  # one vector, one set of numbers
            return None
        if int((red_vec >= 0).sum()) != n:  # a free coordinate no element uses
            return None
        vec_maps = [np.searchsorted(ids, b) for b in bases]
        return cls(n, m, vec_maps, red_vec)

    def bandwidth(self) -> tuple[int, np.ndarray | None]:
        """max |i − j| over the pattern (natural order), and a vector-level RCM ordering of the
        coordinates when that is what narrows the band."""
        if self.keys.size == 0:
            return 0, None
        bi, bj = self.bi, self.bj
        bw = int(np.max(np.maximum(self.rmax[bi] - self.rmin[bj], self.rmax[bj] - self.rmin[bi])))
        if bw <= BAND_LIMIT // 2:
            return bw, None
        g = sps.csr_matrix((np.ones(bi.size, np.int8), (bi, bj)), shape=(self.nv, self.nv))
        pv = reverse_cuthill_mckee(g, symmetric_mode=True).astype(np.int64)
        # coordinates in the order of their vectors, components in order
        start = np.zeros(self.nv, dtype=np.int64)
        start[pv] = np.concatenate([[0], np.cumsum(self.nfree[pv])[:-1]])
        bw_p = int(np.max(np.maximum(start[bi] + self.nfree[bi] - 1 - start[bj],
                                     start[bj] + self.nfree[bj] - 1 - start[bi])))
        if bw_p >= bw:
            return bw, None
        rv = self.red_vec[pv]
        perm = rv[rv >= 0]
        return bw_p, perm

    def compressed_columns(self) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """(indptr, indices, positions per set) of the compressed columns, both triangles."""
        m, nv, nfree = self.m, self.nv, self.nfree
        bi, bj = self.bi, self.bj
        # rows of each vector-column segment: the blocks of column vector V_j, sorted by V_i
        seg_len = np.bincount(bj, weights=nfree[bi], minlength=nv).astype(np.int64)  # rows per column of V_j
        seg_start = np.concatenate([[0], np.cumsum(seg_len)[:-1]])
        blk_first = np.searchsorted(bj, np.arange(nv))  # first block of each vector column
        nf_bi = nfree[bi]
        cum = np.cumsum(nf_bi) - nf_bi  # rows before each block, over all segments
        blk_off = cum - cum[blk_first[bj]]  # ... within its own segment
        # the free rows of each vector, in component order
        big = np.iinfo(np.int64).max
        rows_of = np.sort(np.where(self.red_vec >= 0, self.red_vec, big), axis=1)
        take = np.arange(m)[None, :] < nf_bi[:, None]
        # columns: the free coordinates in order, each with its vector's segment
        red = self.red_vec
        cvec, ccomp = np.nonzero(red >= 0)
        order = np.argsort(red[cvec, ccomp], kind="stable")
        cvec = cvec[order]
        col_len = seg_len[cvec]
        indptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(col_len, out=indptr[1:])
        total = int(indptr[-1])
        # the nnz-long temporaries in 32 bits when they fit (they are the pattern's largest)
        itype = np.int32 if total + 1 < 2**31 else np.int64
        seg_rows = rows_of.astype(itype)[bi][take]  # all segments concatenated
        idx = np.arange(total, dtype=itype)
        idx -= np.repeat((indptr[:-1] - seg_start[cvec]).astype(itype), col_len)
        indices = seg_rows[idx].astype(np.int32, copy=False)
        del seg_rows, idx
        positions = []
        last = max(self.keys.size - 1, 0)
        chunk = 512  # elements per pass: the temporaries below are ~5 × chunk · ndof² numbers
        for V in self.vec_maps:
            ne, nvl = V.shape
            pos = np.empty((ne, nvl, m, nvl, m), dtype=itype)
            for e0 in range(0, ne, chunk):  # bounded temporaries
                Vb = V[e0:e0 + chunk]
                vi = np.repeat(Vb, nvl, axis=1)  # block (a, b) at a·nvl + b
                vj = np.tile(Vb, (1, nvl))
                t = np.minimum(np.searchsorted(self.keys, vj * nv + vi), last).reshape(-1, nvl, nvl)
                rv = red[Vb]  # (e, vector, component)
                colbase = np.where(rv >= 0, indptr[np.maximum(rv, 0)], -1)[:, None, None, :, :]
                rk = np.where(rv >= 0, self.rank[Vb], -1)[:, :, :, None, None]
                p = blk_off[t][:, :, None, :, None] + colbase + rk
                pos[e0:e0 + chunk] = np.where((rk < 0) | (colbase < 0), total, p)
            positions.append(pos.reshape(-1))
        return indptr.astype(np.int32 if total < 2**31 else np.int64), indices, positions


# Pattern: up to this many local coordinates in all (elements × DOF per element) the entry
# pattern is built directly when the band allows it (Pattern.__init__)
SMALL_MAPS = 4096


def _element_bandwidth(red_maps: list[np.ndarray]) -> int:
    """max |i − j| over the free coordinates i, j of one element: the band's half-width in the
    natural order."""
    bw = 0
    for rm in red_maps:
        free = rm >= 0
        if rm.size and free.any():
            hi = np.where(free, rm, -1).max(axis=1)
            lo = np.where(free, rm, np.iinfo(np.int64).max).min(axis=1)
            bw = max(bw, int(np.max(np.where(hi >= 0, hi - lo, 0))))
    return bw


class Pattern:
    """Where every entry of every element block lands in the reduced matrix's storage.

    ``index[s]`` has one storage position per entry of set s's (n_el, ndof, ndof) element
    matrices (int32 when the storage allows it); entries of fixed coordinates point at a dummy
    slot past the end. ``banded``: LAPACK band storage, else compressed columns (both triangles,
    sorted rows) factorised by CHOLMOD or SuperLU (runtime/linalg/cholmod.py). Everything is computed with
    whole-array operations: the build is linear in the number of element-matrix entries (one
    sort of their keys).
    """

    def __init__(self, n: int, red_maps: list[np.ndarray], labels: Callable[[int], str], m: int | None = None,
                 diagnosis: Callable[[], str] | None = None):
        """``red_maps[s]``: reduced index (−1 for fixed) of each local coordinate of set s's elements.
        With ``m``, coordinates come in nodal vectors of m consecutive reduced numbers (global
        numbering node by node, vector by vector), which lets the pattern be found on the vector
        graph, m² times smaller; without it (or when that does not hold), entry by entry."""
        self.n = n
        self.labels = labels
        # what a singular-matrix message appends: the model's free motion (the system above says it)
        self.diagnosis = diagnosis or (lambda: "")
        self._cholmod = None
        if m and sum(rm.size for rm in red_maps) <= SMALL_MAPS and _element_bandwidth(red_maps) <= BAND_LIMIT // 2:
            # A small model whose band needs no reordering: the vector graph (there to make large
            # patterns cheap) would cost more than it saves (0.4 of 0.7 ms at 16 beam elements, issue
            # 25). The same pattern: with that bandwidth neither path reorders.
            self._entry_pattern(red_maps, None)
            return
        blocks = _VectorBlocks.of(n, red_maps, m) if m else None
        bw, perm = (blocks.bandwidth() if blocks is not None else (None, None))
        if blocks is not None and bw > BAND_LIMIT:
            self.banded, self.perm, self.kl = False, np.arange(n), bw
            self.csc_indptr, self.csc_indices, self.index = blocks.compressed_columns()
            self.size = self.nnz = int(self.csc_indptr[-1])
            self.ku = self.kl
            self.inv = self.perm
            return
        self._entry_pattern(red_maps, perm)

    def _entry_pattern(self, red_maps: list[np.ndarray], perm: np.ndarray | None) -> None:
        """Band storage (or compressed columns) from the element entries one by one."""
        n = self.n
        rc = [self._entries(rm) for rm in red_maps]
        r = np.concatenate([a for a, _ in rc]) if rc else np.zeros(0, np.int64)
        c = np.concatenate([b for _, b in rc]) if rc else np.zeros(0, np.int64)
        bw = int(np.max(np.abs(r - c))) if r.size else 0
        self.perm = np.arange(n)
        graph = None
        if bw > BAND_LIMIT // 2 and n > 0:
            if perm is None:
                graph = sps.csr_matrix((np.ones(r.size, np.int8), (r, c)), shape=(n, n))
                perm = reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64)
            inv = np.empty(n, dtype=np.int64)
            inv[perm] = np.arange(n)
            bw_p = int(np.max(np.abs(inv[r] - inv[c]))) if r.size else 0
            if bw_p < bw:
                self.perm, bw = perm, bw_p
        self.banded = bw <= BAND_LIMIT
        if not self.banded:  # compressed columns stay in coordinate order (CHOLMOD orders for itself)
            self.perm = np.arange(n)
        self.inv = np.empty(n, dtype=np.int64)
        self.inv[self.perm] = np.arange(n)
        self.kl = self.ku = bw
        if self.banded:
            self.ldab = 2 * self.kl + self.ku + 1
            self.size = self.ldab * n
            self.nnz = int(_sorted_unique(r * n + c).size)
        else:
            keys = _sorted_unique(c * n + r)  # column-major: sorted by column, then row
            self._keys = keys
            cols = keys // n
            self.csc_indices = (keys - cols * n).astype(np.int32)
            self.csc_indptr = np.zeros(n + 1, dtype=np.int32)
            np.cumsum(np.bincount(cols, minlength=n), out=self.csc_indptr[1:])
            self.size = self.nnz = int(keys.size)
        del r, c, graph
        itype = np.int32 if self.size + 1 < 2**31 else np.int64
        self.index = [self._positions(rm, itype) for rm in red_maps]
        self._keys = None

    @staticmethod
    def _entries(rm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reduced (row, column) of every element-matrix entry between free coordinates."""
        ndof = rm.shape[1]
        r = np.repeat(rm, ndof, axis=1).ravel()
        c = np.tile(rm, (1, ndof)).ravel()
        keep = (r >= 0) & (c >= 0)
        return r[keep], c[keep]

    def _positions(self, rm: np.ndarray, itype) -> np.ndarray:
        ndof = rm.shape[1]
        r = np.repeat(rm, ndof, axis=1).ravel()
        c = np.tile(rm, (1, ndof)).ravel()
        keep = (r >= 0) & (c >= 0)
        pos = np.full(r.shape, self.size, dtype=itype)  # dummy slot
        if self.banded:
            i, j = self.inv[r[keep]], self.inv[c[keep]]
            pos[keep] = (self.kl + self.ku + i - j) + j * self.ldab  # Fortran order of ab
        else:
            pos[keep] = np.searchsorted(self._keys, c[keep] * self.n + r[keep])
        return pos

    @property
    def solver(self) -> str:
        """The factorisation used for this pattern: 'band', 'cholmod' or 'superlu'."""
        if self.banded:
            return "band"
        return "cholmod" if self.cholmod is not None else "superlu"

    @property
    def cholmod(self):
        """CHOLMOD's symbolic analysis of this pattern (done once, on first use), or None when CHOLMOD
        is not available (runtime/linalg/cholmod.py)."""
        if self.banded or self.n == 0:
            return None
        if self._cholmod is None:
            from . import cholmod
            self._cholmod = cholmod.Cholmod(self.n, self.csc_indptr, self.csc_indices, pivot_tol=PIVOT_TOL) \
                if cholmod.available() else False
        return self._cholmod or None

    def assemble(self, blocks: list[np.ndarray], scale: float = 1.0) -> np.ndarray:
        """Storage data from element blocks (one bincount per set)."""
        data = np.zeros(self.size + 1)
        for idx, B in zip(self.index, blocks):
            data += np.bincount(idx, weights=B.reshape(-1), minlength=self.size + 1)
        if scale != 1.0:
            data *= scale
        return data

    def to_sparse(self, data: np.ndarray) -> sps.csr_matrix:
        """The reduced matrix in scipy sparse form (original coordinate order)."""
        if self.banded:
            ab = data[:self.size].reshape((self.ldab, self.n), order="F")
            rows, cols, vals = [], [], []
            for d in range(-self.kl, self.ku + 1):  # d = j − i
                j = np.arange(max(d, 0), min(self.n, self.n + d))
                i = j - d
                v = ab[self.kl + self.ku + i - j, j]
                rows.append(self.perm[i]); cols.append(self.perm[j]); vals.append(v)
            A = sps.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                               shape=(self.n, self.n)).tocsr()
            A.eliminate_zeros()
            return A
        return sps.csc_matrix((data[:self.size], self.csc_indices, self.csc_indptr), shape=(self.n, self.n)).tocsr()

    def factor(self, data: np.ndarray, symmetric: bool = True) -> "Factorization":
        """The factors of the matrix in ``data``; ``symmetric=False`` (a damped iteration matrix with the
        non-symmetric ∂D/∂q) skips CHOLMOD, which would read one triangle only."""
        return Factorization(self, data, symmetric)


class Factorization:
    """LU of the reduced matrix; ``solve(b)`` in the original coordinate order."""

    def __init__(self, pattern: Pattern, data: np.ndarray, symmetric: bool = True):
        self.p = pattern
        n = pattern.n
        if n == 0:
            return
        if pattern.banded:
            ab = data[:pattern.size].reshape((pattern.ldab, n), order="F")
            lu, piv, info = lapack.dgbtrf(ab, pattern.kl, pattern.ku, overwrite_ab=1)
            diag = np.abs(lu[pattern.kl + pattern.ku, :])
            self._check(info, diag, pattern.perm)
            self.lu, self.piv = lu, piv
        else:
            self.chol = None
            chol = pattern.cholmod if symmetric else None
            if chol is not None:
                st = chol.factor(data)
                if st == cholmod.OK:
                    self.chol, self.generation = chol, chol.generation
                    return
                if st == cholmod.NONFINITE:
                    self._check(0, np.array([np.nan]), np.zeros(1, np.int64))
                if st == cholmod.ERROR:
                    raise MemoryError(f"CHOLMOD ran out of memory factorising a matrix of {n} rows")
                # not positive definite, or singular: the pivoted LU handles the first and names the
                # free coordinates of the second
            A = sps.csc_matrix((data[:pattern.size], pattern.csc_indices, pattern.csc_indptr), shape=(n, n))
            try:
                self.lu = splu(A)
            except RuntimeError as exc:
                raise SingularModelError(f"tangent matrix is singular ({exc}): the model is under-constrained "
                                         "or an element is degenerate; fix more coordinates or check the mesh") from exc
            diag = np.abs(self.lu.U.diagonal())
            self._check(0, diag, self.lu.perm_c)

    def _check(self, info: int, diag: np.ndarray, perm: np.ndarray) -> None:
        dmax = float(diag.max()) if diag.size else 0.0
        if not np.isfinite(dmax):
            raise SingularModelError("the iteration matrix contains non-finite values (NaN/inf): an element is "
                                     "degenerate (zero length, |r'| = 0) or the state has diverged")
        bad = np.nonzero(diag <= PIVOT_TOL * max(dmax, 1e-300))[0]
        if info > 0 or bad.size:
            cols = sorted({int(perm[j]) for j in (list(bad[:8]) + ([info - 1] if info > 0 else []))})
            names = ", ".join(self.p.labels(c) for c in cols[:8])
            raise SingularModelError(
                f"the model is under-constrained: the tangent is singular, with zero pivots at {len(cols)}"
                f"{'+' if bad.size > 8 else ''} free coordinate(s) {names}. Fix or connect these coordinates "
                "(a rigid-body motion or an unloaded mechanism is free)" + self.p.diagnosis())

    def solve(self, b: np.ndarray) -> np.ndarray:
        p = self.p
        if p.n == 0:
            return np.zeros(0)
        if p.banded:
            x, info = lapack.dgbtrs(self.lu, p.kl, p.ku, b[p.perm], self.piv)
            out = np.empty_like(x)
            out[p.perm] = x
            return out
        if self.chol is not None:
            if self.chol.generation != self.generation:  # the pattern keeps one numeric factor
                raise RuntimeError("this factorisation was replaced by a later one of the same pattern")
            return self.chol.solve(b)
        return self.lu.solve(b)
