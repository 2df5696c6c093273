"""The assembled system: coordinate numbering, constraint elimination, batched kernel calls.

Global coordinates are numbered node by node (joints identify coordinates, so joined nodes share
unknowns); fixed coordinates are eliminated. One kernel call per element set evaluates all its
elements; results are scattered with ``np.bincount`` through index arrays computed once.
"""
from __future__ import annotations

import functools
import operator
from collections.abc import Mapping

import numpy as np
import scipy.sparse as sps

from typing import TYPE_CHECKING

from ..errors import ModelError
from ..linalg.linsolve import Pattern
from . import diagnose

if TYPE_CHECKING:  # the model is above the system: no import at run time
    from ..model.model import Model

COMPONENTS = "xyz"

# A reference curvature below this (× element length) is round-off of a straight reference; the
# magnitude-type bending term needs an exact zero there (see generator/energy.py).
STRAIGHT_TOL = 1e-9


class _SetData:
    """Reference data of one element set, and its buffers and cffi pointers for the Python-side
    evaluation (allocated on first use: the native and PETSc engines have their own)."""

    def __init__(self, es, dof_map: np.ndarray, q0: np.ndarray):
        el = es.element
        self.es, self.el, self.n = es, el, es.n
        self.dof_map = dof_map
        self.flat = dof_map.ravel()
        self.par = np.ascontiguousarray(es.par)
        self._q0 = q0  # the system's reference state (shared, not copied): e0 on first use
        self._e0 = None
        self._force = el.kernel("force")
        self._jac = el.kernel("jacobian")
        self._energy = el.kernel("energy")
        self._args = None
        self._Ke = None  # n_el × ndof² numbers: allocated by the first Python-side tangent only

    @property
    def e0(self) -> np.ndarray:
        """The reference measures of every element (n_el, n_measures), computed on first use."""
        if self._e0 is None:
            self._e0 = self.reference_measures(slice(None))
        return self._e0

    def reference_measures(self, elements: slice) -> np.ndarray:
        """e0 of the ``elements`` slice (a distributed engine's own elements), without computing the
        others'. A magnitude-type term's reference curvature below STRAIGHT_TOL is an exact zero."""
        if self._e0 is not None:
            return self._e0[elements]
        el, par = self.el, self.par[elements]
        e0 = el.measures(np.ascontiguousarray(self._q0[self.dof_map[elements]]), par)
        for t in el.terms:
            if t.kind == "magnitude":
                sl = e0[:, t.offset:t.offset + t.nqp * t.nmeas]
                scale = par[:, el.params.index(el.manifest["geometry"][0])][:, None]
                sl[np.abs(sl) * scale < STRAIGHT_TOL] = 0.0
        return np.ascontiguousarray(e0)

    def _buffers(self) -> None:
        """qe, fe, We (n_el × ndof numbers each) and the kernels' argument pointers."""
        if self._args is None:
            el, p = self.el, self.el.ptr
            self.qe = np.empty((self.n, el.ndof))
            self.fe = np.empty((self.n, el.ndof))
            self.We = np.empty(self.n)
            self._args = (self.n, p(self.qe), p(self.e0), p(self.par))
            self._pf, self._pW = p(self.fe, True), p(self.We, True)

    @property
    def Ke(self) -> np.ndarray:
        """The element tangents of the last ``force_jacobian`` (n_el, ndof, ndof)."""
        if self._Ke is None:
            nd = self.el.ndof
            self._Ke = np.empty((self.n, nd, nd))
            self._pK = self.el.ptr(self._Ke, True)
        return self._Ke

    def gather(self, q: np.ndarray) -> None:
        self._buffers()
        np.take(q, self.dof_map, out=self.qe)

    def force(self) -> None:
        self._buffers()
        self._force(*self._args, self._pf)

    def force_jacobian(self) -> None:
        self._buffers()
        self.Ke  # noqa: B018 - the buffer, on first use
        self._jac(*self._args, self._pf, self._pK)

    def energy(self) -> float:
        self._buffers()
        self._energy(*self._args, self._pW)
        return float(self.We.sum())


class _SlotMap(Mapping):
    """(node, vector, component) → global coordinate, read from the system's per-vector tables
    (joined slots share a coordinate); iterates in slot order (node by node)."""

    def __init__(self, system: "System"):
        self._s = system

    def __getitem__(self, key) -> int:
        try:
            node, v, c = key
            if isinstance(node, float) and node.is_integer():
                node = int(node)
            node, c = operator.index(node), operator.index(c)
            t = self._s._vector_table[v]
        except (TypeError, ValueError, KeyError):
            raise KeyError(key) from None
        if not (0 <= node < t.shape[0] and 0 <= c < t.shape[1]) or t[node, c] < 0:
            raise KeyError(key)
        return int(t[node, c])

    def __iter__(self):
        s = self._s
        for k in range(s._slot_node.size):
            yield int(s._slot_node[k]), s._names[s._slot_vec[k]], int(s._slot_comp[k])

    def __len__(self) -> int:
        return int(self._s._slot_node.size)


class System:
    """A built model: q = [free; fixed] bookkeeping, constant M and loads, f(q), K(q)."""

    def __init__(self, model: Model):
        self.model = model
        # engine name → the engine's state for this system (factors, buffers, PETSc objects):
        # runtime/engines/base.py makes them on first use
        self.engines: dict[str, object] = {}
        m = model.m
        # 1. slots (node, vector, component) → coordinate, with joints identified (union–find).
        # Slots are numbered node by node, a node's vectors in (length, name) order, then
        # components; whole-array tables per vector name, no per-coordinate Python objects
        nodes = model.node_vectors
        nn = len(nodes)
        names = sorted({v for vecs in nodes for v in vecs}, key=lambda t: (len(t), t))
        has = np.zeros((nn, len(names)), bool)
        for j, v in enumerate(names):
            has[:, j] = np.fromiter((v in vecs for vecs in nodes), bool, nn)
        rank = np.cumsum(has, axis=1) - 1
        count = has.sum(axis=1) * m
        first = np.zeros(nn + 1, dtype=np.int64)
        np.cumsum(count, out=first[1:])
        total = int(first[-1])
        values = np.empty(total)
        slot_table: dict[str, np.ndarray] = {}
        self._slot_node = np.repeat(np.arange(nn, dtype=np.int64), count)
        self._slot_vec = np.empty(total, dtype=np.int16)
        self._slot_comp = np.tile(np.arange(m, dtype=np.int8), total // m)
        self._names = names
        for j, v in enumerate(names):
            t = np.where(has[:, j, None], first[:-1, None] + rank[:, j, None] * m + np.arange(m), -1)
            slot_table[v] = t
            sel = t[has[:, j]]
            values[sel] = np.array([vecs[v] for vecs in nodes if v in vecs]).reshape(sel.shape)
            self._slot_vec[sel] = j
        parent: dict[int, int] = {}  # union–find on the slots of joints only

        def root(k: int) -> int:
            while parent.get(k, k) != k:
                parent[k] = parent.get(parent[k], parent[k])
                k = parent[k]
            return k

        for a, b, vecs in model.joints:
            for v in vecs:
                for c in range(m):
                    ra, rb = root(int(slot_table[v][a, c])), root(int(slot_table[v][b, c]))
                    if ra != rb:
                        parent[max(ra, rb)] = min(ra, rb)
        roots = np.arange(total, dtype=np.int64)
        for k in list(parent):
            roots[k] = root(k)
        uniq = np.flatnonzero(roots == np.arange(roots.size))  # a class's root is its smallest slot
        number = np.full(roots.size, -1, dtype=np.int64)
        number[uniq] = np.arange(uniq.size)
        gslot = number[roots]
        self._root_slot = uniq  # labels name a class by its root
        self.n = int(uniq.size)
        self.q0 = values[uniq]
        # (node, component) → coordinate, per vector name (−1: the node has no such vector)
        self._vector_table: dict[str, np.ndarray] = {
            v: np.where(t >= 0, gslot[np.maximum(t, 0)], -1) for v, t in slot_table.items()}
        del slot_table, values, roots, number
        self.slot_of = _SlotMap(self)

        # 2. prescribed coordinates
        self.q_fixed = {}
        for key, val in model.fixed.items():
            g = self.slot_of[key]
            v = self.q0[g] if val is None else float(val)
            if g in self.q_fixed and abs(self.q_fixed[g] - v) > 1e-14 * (1 + abs(v)):
                raise ModelError(f"{self.label(g)} is prescribed twice with different values ({self.q_fixed[g]} and {v})")
            self.q_fixed[g] = v
        self.fixed_idx = np.array(sorted(self.q_fixed), dtype=np.int64)
        self.fixed_val = np.array([self.q_fixed[g] for g in self.fixed_idx])
        is_free = np.ones(self.n, bool)
        is_free[self.fixed_idx] = False
        self.free = np.nonzero(is_free)[0]
        self.reduced = np.full(self.n, -1, dtype=np.int64)
        self.reduced[self.free] = np.arange(self.free.size)

        # multibody: rigid bodies, constraints kept by multipliers, loads in time (system/constraints.py)
        mb = bool(getattr(model, "rigid_bodies", None) or getattr(model, "constraints", None)
                  or getattr(model, "time_loads", None))
        self.multibody = None
        if mb:
            from .constraints import Multibody
            self.multibody = Multibody(self)

        # 3. element sets: dof maps, reference measures, buffers
        if not model.element_sets and not getattr(model, "rigid_bodies", None):
            raise ModelError("the model has no elements")
        self.sets: list[_SetData] = []
        used = np.zeros(self.n, bool)
        if self.multibody is not None:
            used[self.multibody.used()] = True
        for es in model.element_sets:
            el = es.element
            dm = np.empty((es.n, el.ndof), dtype=np.int64)
            for (ln, vec, comp), li in el.local_index.items():
                dm[:, li] = self._vector_table[vec][es.connectivity[:, ln], comp]
            used[dm.ravel()] = True
            self.sets.append(_SetData(es, dm, self.q0))
        unused = [self.label(g) for g in self.free if not used[g]]
        if unused:
            raise ModelError(f"free coordinates not used by any element: {', '.join(unused[:6])}"
                             f"{' …' if len(unused) > 6 else ''}; fix them or remove those node vectors")

        # 4. constant loads: gravity, external forces. The sparsity pattern of the reduced matrices
        # and the mass matrix (each ~n_el·ndof² numbers) are built on first use: a distributed
        # engine (runtime/engines/petsc/engine.py) never needs the serial ones
        self.F_ext = np.zeros(self.n)
        self.Q_gravity = np.zeros(self.n)
        for s in self.sets:
            if model.gravity is not None:
                rho = s.par[:, s.el.params.index(s.el.manifest["density"])]
                Q = s.el.distributed_load(s.par, rho[:, None] * model.gravity[None, :])
                self.Q_gravity += np.bincount(s.flat, Q.ravel(), minlength=self.n)
        if self.multibody is not None:
            self.Q_gravity += self.multibody.gravity(model.gravity)
        self.F_ext += self.Q_gravity
        for node, vec, f in model.nodal_forces:
            for c in range(m):
                self.F_ext[self.slot_of[(node, vec, c)]] += f[c]
        for si, p in model.distributed:
            s = self.sets[si]
            Q = s.el.distributed_load(s.par, p)
            self.F_ext += np.bincount(s.flat, Q.ravel(), minlength=self.n)
        for si, Q in model.element_forces:
            self.F_ext += np.bincount(self.sets[si].flat, Q.ravel(), minlength=self.n)

    @functools.cached_property
    def pattern(self) -> Pattern:
        """Where the element blocks land in the reduced matrices' storage (built on first use)."""
        return Pattern(self.free.size, [self.reduced[s.dof_map] for s in self.sets], self.reduced_label,
                       self.model.m, diagnosis=lambda: diagnose.suffix(self))

    @property
    def _Me(self) -> list[np.ndarray]:
        """The constant element mass matrices, per set (n_el, ndof, ndof); computed on each use (a
        cheap kernel, n_el·ndof² numbers not worth keeping)."""
        return [s.el.mass(s.par) for s in self.sets]

    @functools.cached_property
    def M_data(self) -> np.ndarray:
        """The constant mass matrix on the free coordinates, in the pattern's storage."""
        p = self.pattern
        data = np.zeros(p.size + 1)
        for s, idx in zip(self.sets, p.index):
            nd2 = s.el.ndof ** 2
            # element chunks of at least the storage's size: bounded temporaries, and the bincount's
            # output (size + 1 numbers) amortised over as many entries
            step = max(1, min(s.n, max(p.size + 1, 1 << 20) // nd2))
            for e0 in range(0, s.n, step):
                Me = s.el.mass(s.par[e0:e0 + step])
                data += np.bincount(idx[e0 * nd2:(e0 + step) * nd2], weights=Me.reshape(-1), minlength=p.size + 1)
        return data

    @functools.cached_property
    def M(self) -> sps.csr_matrix:
        """The constant mass matrix over all coordinates (scipy sparse; built on first use)."""
        M = self._global_matrix(self._Me)
        if self.multibody is not None and self.multibody.bodies:
            r, c, v = self.multibody.mass_triplets()
            M = (M + sps.csr_matrix((v, (r, c)), shape=(self.n, self.n))).tocsr()
        return M

    @property
    def n_multipliers(self) -> int:
        """The number of constraint equations kept by Lagrange multipliers (joints, drivers, frames)."""
        return 0 if self.multibody is None else self.multibody.n_eq

    def _global_matrix(self, blocks: list[np.ndarray]) -> sps.csr_matrix:
        """Σ_e of the element blocks over all coordinates, in compressed rows."""
        if not self.sets:
            return sps.csr_matrix((self.n, self.n))
        rows, cols, vals = [], [], []
        for s, B in zip(self.sets, blocks):
            nd = s.el.ndof
            rows.append(np.repeat(s.dof_map, nd, axis=1).ravel())
            cols.append(np.tile(s.dof_map, (1, nd)).ravel())
            vals.append(B.ravel())
        return sps.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(self.n, self.n)).tocsr()

    # ------------------------------------------------------------------ bookkeeping
    def label(self, g: int) -> str:
        g = int(g)
        if not 0 <= g < self.n:
            return f"coordinate {g}"
        k = self._root_slot[g]
        return f"node {int(self._slot_node[k])} {self._names[self._slot_vec[k]]}.{COMPONENTS[self._slot_comp[k]]}"

    def reduced_label(self, i: int) -> str:
        return self.label(self.free[i])

    def index(self, node: int, vector: str = "r", component: int = 0) -> int:
        """Global coordinate index of a node's vector component."""
        try:
            return self.slot_of[(node, vector, component)]
        except (KeyError, TypeError):
            from .validate import no_such_coordinate
            raise no_such_coordinate(self, node, vector, component) from None

    def full(self, x_free: np.ndarray, fixed: np.ndarray | None = None) -> np.ndarray:
        q = np.empty(self.n)
        q[self.free] = x_free
        q[self.fixed_idx] = self.fixed_val if fixed is None else fixed
        return q

    def node_positions(self, q: np.ndarray) -> np.ndarray:
        return np.array([q[[self.slot_of[(i, "r", c)] for c in range(self.model.m)]]
                         for i in range(len(self.model.node_vectors))])

    # ------------------------------------------------------------------ evaluation
    def internal_force(self, q: np.ndarray) -> np.ndarray:
        """f(q) = ∂U/∂q over all coordinates."""
        f = np.zeros(self.n)
        for s in self.sets:
            s.gather(q)
            s.force()
            f += np.bincount(s.flat, s.fe.reshape(-1), minlength=self.n)
        return f

    def force_and_tangent_data(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f(q) (all coordinates) and K(q) restricted to free coordinates, in the pattern's storage."""
        f = np.zeros(self.n)
        for s in self.sets:
            s.gather(q)
            s.force_jacobian()
            f += np.bincount(s.flat, s.fe.reshape(-1), minlength=self.n)
        return f, self.pattern.assemble([s.Ke for s in self.sets])

    def strain_energy(self, q: np.ndarray) -> float:
        total = 0.0
        for s in self.sets:
            s.gather(q)
            total += s.energy()
        return total

    def stiffness_matrix(self, q: np.ndarray | None = None) -> sps.csr_matrix:
        """K(q) = ∂f/∂q over all coordinates (scipy sparse)."""
        q = self.q0 if q is None else q
        for s in self.sets:
            s.gather(q)
            s.force_jacobian()
        return self._global_matrix([s.Ke for s in self.sets])

    def residual(self, q: np.ndarray, load_factor: float = 1.0) -> np.ndarray:
        """R = f(q) − λ F_ext on the free coordinates."""
        return (self.internal_force(q) - load_factor * self.F_ext)[self.free]

    def reduce(self, A: sps.spmatrix) -> sps.csr_matrix:
        """The free–free block of a full matrix."""
        A = sps.coo_matrix(A)  # by the reduced index of each entry (fancy indexing costs ~3× more)
        r, c = self.reduced[A.row], self.reduced[A.col]
        k = (r >= 0) & (c >= 0)
        nf = self.free.size
        return sps.csr_matrix((A.data[k], (r[k], c[k])), shape=(nf, nf))
