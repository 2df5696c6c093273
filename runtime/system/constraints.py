"""The multibody part of a System: Φ(q, t), Φ_q, ∂(Φ_qᵀλ)/∂q, rigid-body masses, loads in time.

Markers are linear in q (w = C q + w0, runtime/multibody/bodies.py), so each constraint kind is one
batched kernel call on w = C q, and the chain rule is a product with the constant sparse C:
Φ_q = blockdiag(Φ_w) C and ∂(Φ_qᵀλ)/∂q = Cᵀ blockdiag(H_w(λ)) C. Multipliers are numbered kind by
kind, instance by instance, equation by equation (``labels``). Driven parameters are evaluated
from the user's f(t) in ``set_time``, once per time step, never from C.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import scipy.sparse as sps

from ..errors import ModelError
from ..kernels.constraint import load_constraint

FRAME = ("r_x", "r_y", "r_z")


class _Kind:
    """The instances of one constraint kind: their marker matrix C, offsets w0 and parameters."""

    def __init__(self, kind: str, instances: list, system, first_eq: int):
        self.k = load_constraint(kind)
        self.instances = instances
        self.n = len(instances)
        k, m = self.k, system.model.m
        rows, cols, vals = [], [], []
        self.w0 = np.zeros((self.n, k.n_w))
        for i, inst in enumerate(instances):
            for j, mk in enumerate(inst.markers):
                self.w0[i, j * m:(j + 1) * m] = mk.w0
                for node, vec, coef in mk.terms:
                    for c in range(m):
                        rows.append(i * k.n_w + j * m + c)
                        cols.append(system.slot_of[(node, vec, c)])
                        vals.append(coef)
        # C's entries sorted by (row, column), duplicates summed (a scipy matrix costs ~0.3 ms to make
        # per kind, a third of a small model's build): the chain rule as index arrays, made once: Φ_q
        # entries J[inst, e, j]·c over C's entries (row inst·n_w + j, column, c), and H_q entries
        # H[inst, j, l]·c_j·c_l over entry pairs of one instance
        key = np.asarray(rows, np.int64) * system.n + np.asarray(cols, np.int64)
        uniq, inv = np.unique(key, return_inverse=True)
        self.c_row, self.c_col = uniq // system.n, uniq % system.n
        self.c_val = np.bincount(inv.ravel(), np.asarray(vals, float), minlength=uniq.size)
        self.c_inst, self.c_j = self.c_row // k.n_w, self.c_row % k.n_w
        self._shape = (self.n * k.n_w, system.n)
        ne = k.n_eq
        self.g_rows = (first_eq + self.c_inst[:, None] * ne + np.arange(ne)[None, :]).ravel()
        self.g_cols = np.repeat(self.c_col, ne)
        if not k.linear:
            order = np.argsort(self.c_inst, kind="stable")
            pa, pb = [], []
            starts = np.searchsorted(self.c_inst[order], np.arange(self.n + 1))
            for i in range(self.n):
                ent = order[starts[i]:starts[i + 1]]
                pa.append(np.repeat(ent, ent.size))
                pb.append(np.tile(ent, ent.size))
            self.h_a = np.concatenate(pa) if pa else np.zeros(0, np.int64)
            self.h_b = np.concatenate(pb) if pb else np.zeros(0, np.int64)
        self.par = np.zeros((self.n, max(len(k.params), 1)))
        for i, inst in enumerate(instances):
            for p, v in inst.params.items():
                self.par[i, k.params.index(p)] = v
        self.driven = [(i, inst) for i, inst in enumerate(instances) if inst.drive is not None]
        self.drive_cols = [k.params.index(p) for p in k.drive]
        self.par_p, self.par_m = self.par.copy(), self.par.copy()  # the driven ones at t ± δ (set_time_pm)
        self.first = first_eq
        self.n_eq = self.n * k.n_eq

    def set_time(self, t: float, par: np.ndarray | None = None) -> None:
        """The driven parameters at t, into ``par`` (default: the parameters the kernels use)."""
        par = self.par if par is None else par
        for i, inst in self.driven:
            v = inst.drive(t)
            for col, p in zip(self.drive_cols, self.k.drive):
                x = float(v[p])
                if not math.isfinite(x):
                    raise ModelError(f"{inst.name}: the driver gave {p} = {x} at t = {t}")
                par[i, col] = x

    @functools.cached_property
    def C(self) -> sps.csr_matrix:
        """The marker matrix (w = C q + w0), for the Python paths that need it as a matrix."""
        return sps.csr_matrix((self.c_val, (self.c_row, self.c_col)), shape=self._shape)

    def w(self, q: np.ndarray) -> np.ndarray:
        # C q as one bincount over C's entries (a sparse product costs ~10× more at these sizes)
        return np.bincount(self.c_row, self.c_val * q[self.c_col], minlength=self.w0.size).reshape(self.w0.shape) + self.w0


class Multibody:
    """What a System holds when its model has rigid bodies, multiplier constraints or loads in time."""

    def __init__(self, system):
        model = system.model
        self.system = system
        self.m = model.m
        by_kind: dict[str, list] = {}
        for inst in model.constraints:
            by_kind.setdefault(inst.kind, []).append(inst)
        self.kinds: list[_Kind] = []
        n_eq = 0
        for kind in sorted(by_kind):  # a deterministic numbering of the multipliers
            kd = _Kind(kind, by_kind[kind], system, n_eq)
            self.kinds.append(kd)
            n_eq += kd.n_eq
        self.n_eq = n_eq
        self.labels = [f"{inst.name}: {eq}" for kd in self.kinds for inst in kd.instances for eq in kd.k.equations]
        self.bodies = list(model.rigid_bodies)
        self.loads = list(model.time_loads)
        self.t = 0.0
        self.load_factor = 1.0  # a static load step's factor on the torques (the other loads are in F_ext)
        self.set_time(0.0)

    # ------------------------------------------------------------------ constant parts
    def body_coordinates(self, body) -> np.ndarray:
        """(1 + m, m) global indices of the body's r, e_1, …, e_m."""
        so = self.system.slot_of
        return np.array([[so[(body.node, v, c)] for c in range(self.m)] for v in ("r",) + FRAME[:self.m]])

    def mass_triplets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M = diag(m I, E ⊗ I) of every rigid body (rows, cols, values over all coordinates)."""
        rows, cols, vals = [], [], []
        for b in self.bodies:
            idx = self.body_coordinates(b)
            blk = np.zeros((1 + self.m, 1 + self.m))
            blk[0, 0] = b.mass
            blk[1:, 1:] = b.E
            for i in range(1 + self.m):
                for j in range(1 + self.m):
                    if blk[i, j] != 0:
                        rows += list(idx[i])
                        cols += list(idx[j])
                        vals += [blk[i, j]] * self.m
        return np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64), np.array(vals)

    def gravity(self, g: np.ndarray | None) -> np.ndarray:
        Q = np.zeros(self.system.n)
        if g is not None:
            for b in self.bodies:
                Q[self.body_coordinates(b)[0]] += b.mass * g
        return Q

    def used(self) -> np.ndarray:
        """The coordinates the rigid bodies carry (with mass, so free ones need no element)."""
        return np.concatenate([self.body_coordinates(b).ravel() for b in self.bodies]) if self.bodies else \
            np.zeros(0, dtype=np.int64)

    # ------------------------------------------------------------------ time
    def set_time(self, t: float) -> None:
        """Evaluate the drivers at t (once per step)."""
        self.t = float(t)
        for kd in self.kinds:
            kd.set_time(self.t)

    def set_time_pm(self, dt: float) -> None:
        """The driven parameters at t ± dt into each driven kind's ``par_p`` / ``par_m`` (for Φ_t in C)."""
        for kd in self.kinds:
            if kd.driven:
                kd.set_time(self.t + dt, kd.par_p)
                kd.set_time(self.t - dt, kd.par_m)

    def _amplitude(self, ld, t: float | None) -> float:
        t = self.t if t is None else t
        a = float(ld.amplitude(t))
        if not math.isfinite(a):
            raise ModelError(f"{ld.name}: the amplitude is {a} at t = {t}")
        return a

    def dead_loads(self, t: float | None = None) -> np.ndarray:
        """Σ a_k(t) F_k of the nodal loads in time (they do not depend on q), over all coordinates."""
        F = np.zeros(self.system.n)
        so = self.system.slot_of
        for ld in self.loads:
            if ld.terms:
                a = self._amplitude(ld, t)
                for node, vec, f in ld.terms:
                    for c in range(self.m):
                        F[so[(node, vec, c)]] += a * f[c]
        return F

    @property
    def has_torques(self) -> bool:
        return any(ld.torque is not None for ld in self.loads)

    def _torques(self, q: np.ndarray, t: float | None):
        """(amplitude, coordinates of the body, τ in space, τ as given, body-fixed) of each torque."""
        for ld in self.loads:
            if ld.torque is None:
                continue
            body, tau, body_fixed = ld.torque
            idx = self.body_coordinates(body)
            tau_s = sum(tau[j] * q[idx[1 + j]] for j in range(3)) if self.m == 3 and body_fixed else tau
            yield self.load_factor * self._amplitude(ld, t), idx, tau_s, tau, body_fixed

    def torque_forces(self, q: np.ndarray, t: float | None = None) -> np.ndarray:
        """The generalised forces of the torques, Q_{e_i} = ½ λ a(t) τ × e_i (λ the static load factor, 1
        in dynamics; δW = τ·δθ with
        δθ = ½ Σ e_i × δe_i on an orthonormal frame), over all coordinates."""
        F = np.zeros(self.system.n)
        for a, idx, tau_s, _, _ in self._torques(q, t):
            for i in range(self.m):
                e = q[idx[1 + i]]
                F[idx[1 + i]] += 0.5 * a * (float(tau_s[0]) * np.array([-e[1], e[0]]) if self.m == 2
                                            else np.cross(tau_s, e))
        return F

    def external(self, q: np.ndarray, t: float | None = None) -> np.ndarray:
        """Σ a_k(t) Q_k(q) of every load in time (over all coordinates)."""
        return self.dead_loads(t) + self.torque_forces(q, t)

    def torque_tangent(self, q: np.ndarray, t: float | None = None) -> tuple | None:
        """∂Q/∂q of the torques (non-symmetric) as (rows, cols, values) over all coordinates, or None."""
        if not self.has_torques:
            return None
        rows, cols, vals = [], [], []
        m = self.m
        J2 = np.array([[0.0, -1.0], [1.0, 0.0]])

        def skew(v):
            return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])

        def block(ri, ci, D):
            rows.append(np.repeat(ri, m))
            cols.append(np.tile(ci, m))
            vals.append(D.ravel())

        for a, idx, tau_s, tau, body_fixed in self._torques(q, t):
            for i in range(m):
                ei = idx[1 + i]
                block(ei, ei, 0.5 * a * (float(tau[0]) * J2 if m == 2 else skew(tau_s)))
                if m == 3 and body_fixed:  # τ = Σ τ_j e_j: ∂(½ τ × e_i)/∂e_j = −½ τ_j S(e_i)
                    for j in range(3):
                        block(ei, idx[1 + j], -0.5 * a * tau[j] * skew(q[ei]))
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)

    # ------------------------------------------------------------------ constraints
    def phi(self, q: np.ndarray) -> np.ndarray:
        out = np.empty(self.n_eq)
        for kd in self.kinds:
            out[kd.first:kd.first + kd.n_eq] = kd.k.phi(kd.w(q), kd.par).ravel()
        return out

    def jacobian_triplets(self, q: np.ndarray) -> tuple[np.ndarray, tuple]:
        """Φ(q, t) and Φ_q as (rows, cols, values) over all coordinates (duplicates add)."""
        phi = np.empty(self.n_eq)
        rows, cols, vals = [], [], []
        for kd in self.kinds:
            p, J = kd.k.jacobian(kd.w(q), kd.par)
            phi[kd.first:kd.first + kd.n_eq] = p.ravel()
            rows.append(kd.g_rows)
            cols.append(kd.g_cols)
            vals.append((J[kd.c_inst, :, kd.c_j] * kd.c_val[:, None]).ravel())
        cat = (lambda a: np.concatenate(a)) if rows else (lambda a: np.zeros(0))
        return phi, (cat(rows).astype(np.int64), cat(cols).astype(np.int64), cat(vals))

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, sps.csr_matrix]:
        """Φ(q, t) and Φ_q (n_eq × n, sparse)."""
        phi, (r, c, v) = self.jacobian_triplets(q)
        return phi, sps.csr_matrix((v, (r, c)), shape=(self.n_eq, self.system.n))

    def hessian_triplets(self, q: np.ndarray, lam: np.ndarray) -> tuple | None:
        """∂(Φ_qᵀλ)/∂q = Σ_kinds Cᵀ blockdiag(H_w(λ)) C as (rows, cols, values), or None if every
        kind is linear."""
        rows, cols, vals = [], [], []
        for kd in self.kinds:
            if kd.k.linear:
                continue
            Hw = kd.k.hessian(kd.w(q), kd.par, lam[kd.first:kd.first + kd.n_eq])
            rows.append(kd.c_col[kd.h_a])
            cols.append(kd.c_col[kd.h_b])
            vals.append(Hw[kd.c_inst[kd.h_a], kd.c_j[kd.h_a], kd.c_j[kd.h_b]] * kd.c_val[kd.h_a] * kd.c_val[kd.h_b])
        if not rows:
            return None
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)

    def hessian(self, q: np.ndarray, lam: np.ndarray) -> sps.csr_matrix | None:
        t = self.hessian_triplets(q, lam)
        if t is None:
            return None
        return sps.csr_matrix((t[2], (t[0], t[1])), shape=(self.system.n, self.system.n))

    def time_derivatives(self, q: np.ndarray, t: float, dt: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
        """(Φ_t, Φ_tt) at (q, t) by central differences of the drivers (only driven kinds move)."""
        phi_t, phi_tt = np.zeros(self.n_eq), np.zeros(self.n_eq)
        for kd in self.kinds:
            if not kd.driven:
                continue
            vals = []
            for s in (-1, 0, 1):
                kd.set_time(t + s * dt)
                vals.append(kd.k.phi(kd.w(q), kd.par).ravel())
            kd.set_time(self.t)
            sl = slice(kd.first, kd.first + kd.n_eq)
            phi_t[sl] = (vals[2] - vals[0]) / (2 * dt)
            phi_tt[sl] = (vals[2] - 2 * vals[1] + vals[0]) / dt ** 2
        return phi_t, phi_tt

    def phi_qt(self, q: np.ndarray, v: np.ndarray, t: float, dt: float = 1e-5) -> np.ndarray:
        """Φ_qt v by central differences of Φ_q v in time."""
        out = np.zeros(self.n_eq)
        for kd in self.kinds:
            if not kd.driven:
                continue
            vals = []
            for s in (-1, 1):
                kd.set_time(t + s * dt)
                _, J = kd.k.jacobian(kd.w(q), kd.par)
                vals.append(np.einsum("nij,nj->ni", J, (kd.C @ v).reshape(kd.n, kd.k.n_w)).ravel())
            kd.set_time(self.t)
            out[kd.first:kd.first + kd.n_eq] = (vals[1] - vals[0]) / (2 * dt)
        return out

    def quadratic_velocity_term(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(Φ_q v)_q v: per equation i, (C v)ᵀ ∂²Φ_i/∂w² (C v) (zero for the linear kinds)."""
        out = np.zeros(self.n_eq)
        for kd in self.kinds:
            if kd.k.linear:
                continue
            w, cv = kd.w(q), (kd.C @ v).reshape(kd.n, kd.k.n_w)
            for e in range(kd.k.n_eq):
                lam = np.zeros((kd.n, kd.k.n_eq))
                lam[:, e] = 1.0
                H = kd.k.hessian(w, kd.par, lam)
                out[kd.first + e:kd.first + kd.n_eq:kd.k.n_eq] = np.einsum("ni,nij,nj->n", cv, H, cv)
        return out
