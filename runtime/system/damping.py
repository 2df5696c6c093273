"""Rayleigh damping of a built system: C = α_M M + β_K K(q_ref), and what it does to each mode.

``Model.add_rayleigh_damping(alpha_m, beta_k)`` records the two coefficients; this module forms the
damping matrix from the system's constant mass matrix and its tangent stiffness at a reference state
(default: the stress-free reference q0, where K is the linear stiffness), over the full coordinates like
``system.M`` (``system.reduce`` gives the free block). C is constant, so the damping force C q̇ is linear
and its Jacobian with respect to q̇ is C itself. Since M and K(q_ref) are both diagonalised by the
undamped modes about q_ref, a mode of circular frequency ω keeps its shape and gets the damping ratio
ζ = (α_M/ω + β_K ω)/2 (``modal_damping_ratios``); ``rayleigh_coefficients`` inverts that for two target
ratios at two frequencies (Chopra, Dynamics of Structures, §11.4).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from ..errors import ModelError
from .validate import show


def rayleigh(system) -> tuple[float, float]:
    """(α_M, β_K) of the system's model; (0, 0) if it has no Rayleigh damping."""
    return getattr(system.model, "rayleigh", None) or (0.0, 0.0)


def damping_matrix(system, q_ref: np.ndarray | None = None) -> sps.csr_matrix:
    """C = α_M M + β_K K(q_ref) over the system's full coordinates (q_ref default: the reference q0)."""
    alpha, beta = rayleigh(system)
    C = alpha * system.M if alpha else sps.csr_matrix((system.n, system.n))
    if beta:
        q = system.q0 if q_ref is None else np.asarray(q_ref, dtype=float)
        if q.shape != (system.n,) or not np.all(np.isfinite(q)):
            raise ModelError(f"q_ref must be a finite state vector of shape ({system.n},), got shape {q.shape}")
        C = C + beta * system.stiffness_matrix(q)
    return sps.csr_matrix(C)


def modal_damping_ratios(system, omega) -> np.ndarray:
    """ζ = (α_M/ω + β_K ω)/2 of modes with circular frequencies ``omega`` (rad/s, > 0)."""
    w = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ModelError(f"omega = {show(omega)} must be finite circular frequencies > 0 (rad/s)")
    alpha, beta = rayleigh(system)
    return (alpha / w + beta * w) / 2


def rayleigh_coefficients(zeta1: float, omega1: float, zeta2: float, omega2: float) -> tuple[float, float]:
    """(α_M, β_K) that give damping ratio ζ1 at ω1 and ζ2 at ω2 (rad/s): the 2 × 2 system
    ζ_i = α_M/(2ω_i) + β_K ω_i/2. Refused when it has no non-negative solution."""
    vals = [float(v) for v in (zeta1, omega1, zeta2, omega2)]
    if not all(np.isfinite(vals)) or vals[1] <= 0 or vals[3] <= 0 or vals[0] < 0 or vals[2] < 0:
        raise ModelError(f"rayleigh_coefficients: ζ = {show(zeta1)}, {show(zeta2)} must be ≥ 0 and ω = {show(omega1)}, "
                         f"{show(omega2)} > 0, all finite")
    z1, w1, z2, w2 = vals
    if w1 == w2:
        raise ModelError(f"rayleigh_coefficients: the two frequencies must differ (both {w1!r}); one ratio at one "
                         "frequency is met by mass damping α_M = 2ζω or stiffness damping β_K = 2ζ/ω alone")
    alpha, beta = np.linalg.solve([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]], [z1, z2])
    if alpha < -1e-15 * abs(beta) * w1 * w2 or beta < -1e-15 * abs(alpha) / (w1 * w2):
        raise ModelError(f"rayleigh_coefficients: ζ = {z1!r} at ω = {w1!r} and ζ = {z2!r} at ω = {w2!r} need a negative "
                         f"coefficient (α_M = {alpha:.3g}, β_K = {beta:.3g}); Rayleigh damping cannot fall faster than "
                         "1/ω or rise faster than ω")
    return max(float(alpha), 0.0), max(float(beta), 0.0)


# ---------------------------------------------------------------------------- the damping forces of a system
class _KelvinVoigtSet:
    """One element set's Kelvin–Voigt damping: α per element and term, buffers for the kernels."""

    def __init__(self, s, alpha: np.ndarray):
        self.s, self.el = s, s.el
        self.alpha = np.ascontiguousarray(alpha, dtype=float)
        nd, n = s.el.ndof, s.n
        self.qe, self.ve = np.empty((n, nd)), np.empty((n, nd))
        self.D, self.P = np.empty((n, nd)), np.empty(n)
        self._Dq = self._Dv = None

    def args(self, q: np.ndarray, v: np.ndarray) -> tuple:
        np.take(q, self.s.dof_map, out=self.qe)
        np.take(v, self.s.dof_map, out=self.ve)
        p = self.el.ptr
        return (self.s.n, p(self.qe), p(self.ve), p(self.s.e0), p(self.s.par), p(self.alpha))

    def force(self, q, v) -> None:
        p = self.el.ptr
        self.el.kernel("damping")(*self.args(q, v), p(self.D, True), p(self.P, True))

    def jacobians(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        if self._Dq is None:
            nd = self.el.ndof
            self._Dq, self._Dv = np.empty((self.s.n, nd, nd)), np.empty((self.s.n, nd, nd))
        p = self.el.ptr
        self.el.kernel("damping_jacobian")(*self.args(q, v), p(self.D, True), p(self._Dq, True), p(self._Dv, True))
        return self._Dq, self._Dv


class SystemDamping:
    """The physical damping of a built system, for any engine: the damping force D(q, v) over all
    coordinates — Kelvin–Voigt from the generated kernels of each damped element set
    (``Model.add_material_damping``) plus Rayleigh C v with C = α_M M + β_K K(q0) — and its Jacobians
    ∂D/∂q (Kelvin–Voigt only; not symmetric) and ∂D/∂v, on the free coordinates in the pattern's
    storage. A generalized-α iteration matrix takes c_f (∂D/∂q + γ/(βh) ∂D/∂v); vᵀD is the
    dissipated power (2Ψ for Kelvin–Voigt, vᵀCv for Rayleigh)."""

    def __init__(self, system):
        self.system = system
        self.kv = [_KelvinVoigtSet(system.sets[i], a) for i, a in getattr(system.model, "material_damping", [])
                   if np.any(a)]
        self.alpha_m, self.beta_k = rayleigh(system)
        self._C = self._C_data = None

    @property
    def active(self) -> bool:
        return bool(self.kv) or self.alpha_m > 0 or self.beta_k > 0

    @property
    def symmetric(self) -> bool:
        """Whether ∂D/∂q vanishes (Rayleigh only): the damped iteration matrix stays symmetric."""
        return not self.kv

    @property
    def C(self) -> sps.csr_matrix:
        """The Rayleigh matrix over all coordinates (built on first use)."""
        if self._C is None:
            self._C = damping_matrix(self.system)
        return self._C

    @property
    def C_data(self) -> np.ndarray:
        """The Rayleigh matrix on the free coordinates, in the pattern's storage."""
        if self._C_data is None:
            s = self.system
            data = np.zeros(s.pattern.size + 1)
            if self.alpha_m:
                data += self.alpha_m * s.M_data
            if self.beta_k:
                data += self.beta_k * s.force_and_tangent_data(s.q0)[1]
            self._C_data = data
        return self._C_data

    def element_rayleigh(self) -> list[np.ndarray]:
        """β_K K_e(q0) per set (n_el, ndof, ndof): the stiffness part of C element by element (the native
        engine's C loop adds it to its element matrices)."""
        s = self.system
        out = []
        for st in s.sets:
            st.gather(s.q0)
            st.force_jacobian()
            out.append(self.beta_k * st.Ke.copy())
        return out

    def force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """D(q, v) over all coordinates (v zero on the fixed ones)."""
        n = self.system.n
        D = np.zeros(n)
        for k in self.kv:
            k.force(q, v)
            D += np.bincount(k.s.flat, k.D.reshape(-1), minlength=n)
        if self.alpha_m or self.beta_k:
            D += self.C @ v
        return D

    def force_and_jacobians(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D over all coordinates, ∂D/∂q and ∂D/∂v on the free coordinates in the pattern's storage)."""
        s = self.system
        D = np.zeros(s.n)
        Dq, Dv = [], []
        for k in self.kv:
            a, b = k.jacobians(q, v)
            D += np.bincount(k.s.flat, k.D.reshape(-1), minlength=s.n)
            Dq.append(a)
            Dv.append(b)
        blocks = {id(k.s): (a, b) for k, a, b in zip(self.kv, Dq, Dv)}
        p = s.pattern
        dq = np.zeros(p.size + 1)
        dv = np.zeros(p.size + 1)
        for idx, st in zip(p.index, s.sets):
            if id(st) in blocks:
                a, b = blocks[id(st)]
                dq += np.bincount(idx, weights=a.reshape(-1), minlength=p.size + 1)
                dv += np.bincount(idx, weights=b.reshape(-1), minlength=p.size + 1)
        if self.alpha_m or self.beta_k:
            D += self.C @ v
            dv += self.C_data
        return D, dq, dv

    def power(self, q: np.ndarray, v: np.ndarray) -> float:
        """vᵀ D(q, v): the power the damping dissipates (≥ 0)."""
        return float(v @ self.force(q, v))

    def potential(self, q: np.ndarray, v: np.ndarray) -> float:
        """The Kelvin–Voigt dissipation potential Ψ(q, v) = Σ_e Ψ_e (Rayleigh adds ½ vᵀCv)."""
        P = 0.0
        for k in self.kv:
            k.force(q, v)
            P += float(k.P.sum())
        if self.alpha_m or self.beta_k:
            P += 0.5 * float(v @ (self.C @ v))
        return P

    def jacobian_matrices(self, q: np.ndarray, v: np.ndarray) -> tuple[sps.csr_matrix, sps.csr_matrix]:
        """(∂D/∂q, ∂D/∂v) over all coordinates (scipy sparse; tests, linearised analyses)."""
        s = self.system
        Dq, Dv = [], []
        kv = {id(k.s): k for k in self.kv}
        for st in s.sets:
            k = kv.get(id(st))
            if k is None:
                nd = st.el.ndof
                Dq.append(np.zeros((st.n, nd, nd)))
                Dv.append(np.zeros((st.n, nd, nd)))
            else:
                a, b = k.jacobians(q, v)
                Dq.append(a.copy())
                Dv.append(b.copy())
        A, B = s._global_matrix(Dq), s._global_matrix(Dv)
        if self.alpha_m or self.beta_k:
            B = B + self.C
        return sps.csr_matrix(A), sps.csr_matrix(B)


def of(system) -> SystemDamping | None:
    """The system's damping (made once per system), or None when it has none."""
    d = system.__dict__.get("_damping")
    if d is None:
        d = system.__dict__["_damping"] = SystemDamping(system)
    return d if d.active else None
