"""The Python engine for systems with Lagrange multipliers: rigid bodies, joints, drivers.

The unknowns are y = [x; λ] (free coordinates, then multipliers). The solvers' loops run unchanged
on y, with

    forces(y) = [f(q) − F_q(q, t) + Φ_qᵀλ ;  Φ(q, t)],   mass_times(y) = [M x; 0],
    A = [c_f (K + ∂(Φ_qᵀλ)/∂q − ∂F_q/∂q) + c_m M,  c_f Φ_qᵀ;  c_f Φ_q,  0],

(F_q: the loads that depend on q, the torques). In the time loop this is the generalized-α method
of Arnold & Brüls (2007) for index-3 constraints: with a constant M, their recurrence for the
algorithmic accelerations, (1 − α_m) a_{n+1} + α_m a_n = (1 − α_f) q̈_{n+1} + α_f q̈_n with
M q̈_k + f_k + Φ_qᵀλ_k = F_k at every step, is Chung–Hulbert's force-averaged balance that the
shared loop solves — provided the initial state satisfies the balance with its own λ_0, which
``start`` computes from the saddle-point problem [M Φ_qᵀ; Φ_q 0][q̈_0; λ_0] = [F − f; −γ]
(γ = (Φ_q v)_q v + 2 Φ_qt v + Φ_tt). The constraint rows are (1 − α_f) Φ(q_{n+1}) + α_f Φ(q_n),
so Φ(q_{n+1}) = 0 whenever Φ(q_n) = 0 (position level, index 3); the velocities satisfy
Φ_q v + Φ_t = 0 to O(h²) only (no velocity projection), which ``velocity_violation`` reports.

The saddle-point matrix is indefinite: it is factorised by SuperLU with partial pivoting after a
diagonal scaling of the multiplier rows and columns by s = c_m m̄ / c_f (λ = s μ) (m̄ the mean diagonal of M;
in statics s = the mean diagonal of K), the scaling of Bottasso, Bauchau & Cardona (2007) that
keeps its condition independent of h. The increment norm excludes the multipliers (as Exudyn's
residualMode 1 does); their convergence follows from the coordinates'.
"""
from __future__ import annotations

import logging
import math

import numpy as np
import scipy.sparse as sps

from ..errors import SettingsError, SingularModelError
from .base import NonFiniteMatrix, SerialEngine
from .saddle import DENSE_MAX, NativeSaddle

log = logging.getLogger("ancfgen")


NO_DAMPING = ("physical damping (material or Rayleigh) is not supported with rigid bodies, joints or loads in time "
              "yet; remove it, or use the numerical damping of rho_inf < 1")


class MultiplierEngine(SerialEngine):
    """The Python engine's variant for systems with multipliers (``PythonEngine.make`` picks it)."""

    name = "python"
    title = "Python"
    features = frozenset({"static", "dynamic", "eigen", "refresh:reference", "multipliers"})
    use_native = True  # the C assembly of runtime/engines/saddle.c for dense systems (False: numpy only)

    def __init__(self, system):
        super().__init__(system)
        self._A = None
        self.mb = system.multibody
        self.nx = system.free.size
        self.nl = self.mb.n_eq
        self._lu = None
        self._D = None
        self._Kdiag = None
        self._Adense = None
        self._pairs = None  # per element set: its free–free tangent entries (_element_pairs)
        # a sliding joint: its range check and its switch between elements are in Python (system/constraints.py)
        self._native = NativeSaddle.make(self) if self.use_native and not self.mb.slides else None
        self._dense_native = self._native is not None and self.nx + self.nl <= self.DENSE_MAX

    # ------------------------------------------------------------------ vectors
    def vector(self, q: np.ndarray):
        return np.concatenate([np.asarray(q, float)[self.system.free], np.zeros(self.nl)])

    def full(self, x, fixed: bool = True) -> np.ndarray:
        s = self.system
        return s.full(x[:self.nx], None if fixed else np.zeros(s.fixed_idx.size))

    def norm(self, x) -> float:
        xs = x[:self.nx]
        v = math.sqrt(float(xs @ xs))
        return v if math.isfinite(float(x[self.nx:].sum())) else float("inf")

    def dot(self, x, y) -> float:
        return float(x[:self.nx] @ y[:self.nx])

    def multipliers(self, x) -> np.ndarray:
        return np.array(x[self.nx:])

    # ------------------------------------------------------------------ time
    loads_vary = True

    def at_time(self, t: float, load_factor: float = 1.0) -> None:
        self.mb.set_time(t)
        self.mb.load_factor = load_factor

    def external(self):
        s = self.system
        F = s.F_ext + self.mb.dead_loads() if self.mb.loads else s.F_ext
        return np.concatenate([F[s.free], np.zeros(self.nl)])

    def _follower(self, q) -> np.ndarray | None:
        """The loads that depend on q (torques), with their amplitudes at the current time."""
        return self.mb.torque_forces(q) if self.mb.has_torques else None

    # ------------------------------------------------------------------ operators
    DENSE_MAX = DENSE_MAX  # unknowns (coordinates + multipliers) up to which A is dense (LAPACK getrf)

    def _element_pairs(self):
        """Per element set, the flat (row, col) positions of its free–free tangent entries."""
        if self._pairs is None:
            s = self.system
            self._pairs = []
            for sd in s.sets:
                rr = s.reduced[sd.dof_map]  # (n_el, nd)
                nd = rr.shape[1]
                R = np.repeat(rr, nd, axis=1).ravel()
                C = np.tile(rr, (1, nd)).ravel()
                keep = (R >= 0) & (C >= 0)
                self._pairs.append((np.flatnonzero(keep), R[keep], C[keep]))
            self._M = s.M_free_triplets
        return self._pairs

    def _native_forces(self, x, q, tangent: bool, c_f: float, c_m: float):
        """forces() through the C assembly (runtime/engines/saddle.c): the dense path in one call."""
        nat = self._native
        scale = self._scale(c_f, c_m) if tangent else 1.0
        out = nat.forces(x, tangent, c_f, c_m, scale)
        Fq = self._follower(q)
        if Fq is not None:
            out[:self.nx] -= Fq[self.system.free]
        if tangent:
            A = nat.A
            trip = self._load_triplets(q)
            if trip is not None:
                r, c = self.system.reduced[trip[0]], self.system.reduced[trip[1]]
                k = (r >= 0) & (c >= 0)
                np.add.at(A, (r[k], c[k]), -c_f * trip[2][k])
            self._A = None
            self._Adense = A
            self._D = scale
            self._q_last = q
        return out

    def forces(self, x, tangent: bool, c_f: float = 1.0, c_m: float = 0.0, v=None, c_v: float = 0.0):
        if v is not None:  # physical damping (runtime/system/damping.py: SystemDamping) is not in this engine yet
            raise SettingsError(NO_DAMPING)
        s, mb = self.system, self.mb
        q = self.full(x)
        lam = x[self.nx:]
        if self._dense_native and (not tangent or self._Kdiag is not None or c_m != 0.0):
            return self._native_forces(x, q, tangent, c_f, c_m)
        f = np.zeros(s.n)
        for sd in s.sets:
            sd.gather(q)
            sd.force_jacobian() if tangent else sd.force()
            f += np.bincount(sd.flat, sd.fe.reshape(-1), minlength=s.n)
        Fq = self._follower(q)
        if Fq is not None:
            f = f - Fq
        phi, (gr, gc, gv) = mb.jacobian_triplets(q)
        red = s.reduced[gc]
        keep = red >= 0
        gr, gc, gv = gr[keep], red[keep], gv[keep]
        fx = f[s.free] + np.bincount(gc, gv * lam[gr], minlength=self.nx)
        out = np.concatenate([fx, phi])
        if tangent:
            rows, cols, vals = [], [], []
            for sd, (sel, R, C) in zip(s.sets, self._element_pairs()):
                rows.append(R)
                cols.append(C)
                vals.append(c_f * sd.Ke.reshape(-1)[sel])
            for trip, sign in ((mb.hessian_triplets(q, lam), 1.0), (self._load_triplets(q), -1.0)):
                if trip is not None:
                    r, c = s.reduced[trip[0]], s.reduced[trip[1]]
                    k = (r >= 0) & (c >= 0)
                    rows.append(r[k])
                    cols.append(c[k])
                    vals.append(sign * c_f * trip[2][k])
            if self._Kdiag is None:
                n = self.nx
                d = np.zeros(n)
                for r, c, v in zip(rows, cols, vals):
                    np.add.at(d, r[r == c], np.abs(v[r == c]) / max(c_f, 1e-300))
                self._Kdiag = float(d.mean()) if n and d.mean() > 0 else 1.0
            if c_m != 0.0:
                Mr, Mc, Mv = self._M
                rows.append(Mr)
                cols.append(Mc)
                vals.append(c_m * Mv)
            sc = c_f * self._scale(c_f, c_m)  # λ = s μ, the constraint rows × s (Bottasso et al.)
            rows += [gr + self.nx, gc]
            cols += [gc, gr + self.nx]
            vals += [sc * gv, sc * gv]
            self._A = (np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))
            self._Adense = None
            self._D = self._scale(c_f, c_m)
            self._Gf = (gr, gc, gv)
        return out

    @property
    def fast_paths(self) -> frozenset:  # type: ignore[override]
        """The time loop with each step's Newton iteration in C (runtime/engines/saddle.py), where the C
        assembly exists."""
        return frozenset({"dynamic"}) if self._native is not None and self._native.fast_ok() else frozenset()

    def run_dynamic(self, q, v, dissipated=None, **kw) -> dict:
        if dissipated is not None:  # the solver asks for the dissipated energy: the model has physical damping
            raise SettingsError(NO_DAMPING)
        from .saddle import run_dynamic
        return run_dynamic(self, q, v, **kw)

    def kinetic_energy(self, v) -> float:
        if self._native is not None:
            return self._native.kinetic_energy(v)
        return SerialEngine.kinetic_energy(self, v)

    def strain_energy(self, x) -> float:
        if self._native is not None:
            return self._native.strain_energy(x)
        return SerialEngine.strain_energy(self, x)

    def _load_triplets(self, q):
        return self.mb.torque_tangent(q)

    def _scale(self, c_f: float, c_m: float) -> float:
        if c_m != 0.0:
            if getattr(self, "_mbar", None) is None:
                self._mbar = self._mean_mass_diagonal()
            return c_m * self._mbar / max(c_f, 1e-300)
        return self._Kdiag or 1.0

    def _Gsparse(self) -> sps.csr_matrix:
        if self._Adense is not None:  # the C path keeps no triplets: Φ_q at the last state
            return self._Gsparse_at(self._q_last)
        gr, gc, gv = self._Gf
        return sps.csr_matrix((gv, (gr, gc)), shape=(self.nl, self.nx))

    def factorise(self) -> None:
        N = self.nx + self.nl
        self._lu = None
        if self._Adense is not None:
            A = self._Adense
            if not np.all(np.isfinite(A)):
                raise NonFiniteMatrix("the iteration matrix holds NaN or inf")
        else:
            r, c, v = self._A
            if not np.all(np.isfinite(v)):
                raise NonFiniteMatrix("the iteration matrix holds NaN or inf")
        if N <= self.DENSE_MAX:
            from scipy.linalg import lapack
            if self._Adense is None:
                A = np.bincount(r * N + c, v, minlength=N * N).reshape(N, N)
            # LAPACK's getrf directly: scipy.linalg.lu_factor's checks cost ~30 µs a call, as much as the
            # factorisation of a small mechanism
            lu, piv, info = lapack.dgetrf(A)
            d = np.abs(np.diag(lu))
            if d.min(initial=np.inf) <= 1e-13 * max(d.max(initial=0.0), 1e-300):
                raise SingularModelError(self._singular_message(self._Gsparse()))
            self._lu = ("dense", lu, piv)
        else:
            from scipy.sparse.linalg import splu
            A = sps.csc_matrix((v, (r, c)), shape=(N, N))
            try:
                self._lu = ("sparse", splu(A), None)
            except RuntimeError:
                raise SingularModelError(self._singular_message(self._Gsparse())) from None

    def _singular_message(self, Gf) -> str:
        return constraint_diagnosis(self.mb.labels, Gf)

    def solve(self, b):
        s = self._D
        bb = np.concatenate([b[:self.nx], b[self.nx:] * s])
        kind, lu, piv = self._lu
        if kind == "dense":
            from scipy.linalg import lapack
            y = lapack.dgetrs(lu, piv, bb)[0]
        else:
            y = lu.solve(bb)
        if not np.all(np.isfinite(y)):
            raise SingularModelError(self._singular_message(self._Gsparse()))
        y[self.nx:] *= s
        return y

    def mass_times(self, x):
        M = self.Mf
        out = np.zeros(self.nx + self.nl)
        out[:self.nx] = M @ x[:self.nx]
        return out

    def _saddle(self, Gf, rhs_x, rhs_l) -> np.ndarray:
        """[M Gᵀ; G 0]⁻¹ [rhs_x; rhs_l], scaled as in ``factorise``."""
        from scipy.sparse.linalg import splu
        mbar = self._mean_mass_diagonal()
        N = self.nx + self.nl
        b = np.concatenate([rhs_x, mbar * rhs_l])
        if N <= self.DENSE_MAX:  # a small mechanism: dense LU (the sparse set-up costs ~10× more here)
            A = np.zeros((N, N))
            Mr, Mc, Mv = self.system.M_free_triplets
            A[Mr, Mc] = Mv
            Gd = mbar * (Gf.toarray() if sps.issparse(Gf) else np.asarray(Gf))
            A[self.nx:, :self.nx] = Gd
            A[:self.nx, self.nx:] = Gd.T
            from scipy.linalg import lapack
            lu, piv, info = lapack.dgetrf(A)
            d = np.abs(np.diag(lu))
            if info != 0 or d.min(initial=np.inf) <= 1e-13 * max(d.max(initial=0.0), 1e-300):
                raise SingularModelError(self._singular_message(Gf))
            y = lapack.dgetrs(lu, piv, b)[0]
        else:
            A = sps.bmat([[self.Mf, mbar * Gf.T], [mbar * Gf, None]], format="csc")
            try:
                lu = splu(A)
            except RuntimeError:
                raise SingularModelError(self._singular_message(Gf)) from None
            y = lu.solve(b)
        if not np.all(np.isfinite(y)):
            raise SingularModelError(self._singular_message(Gf))
        y[self.nx:] *= mbar
        return y

    @property
    def Mf(self):
        """M on the free coordinates (scipy sparse), from the system's triplets on first use."""
        if self._Mf is None:
            Mr, Mc, Mv = self.system.M_free_triplets
            self._Mf = sps.csr_matrix((Mv, (Mr, Mc)), shape=(self.nx, self.nx))
        return self._Mf

    def _mean_mass_diagonal(self) -> float:
        """m̄ = mean |diag M_f| (the multiplier scaling)."""
        Mr, Mc, Mv = self.system.M_free_triplets
        d = np.zeros(self.nx)
        np.add.at(d, Mr[Mr == Mc], np.abs(Mv[Mr == Mc]))
        return float(d.mean()) if self.nx else 1.0

    def solve_mass(self, b):
        """M⁻¹ b on the coordinate rows (the protocol's meaning; the constrained accelerations of a
        time integration's start come from ``start``)."""
        out = np.zeros(self.nx + self.nl)
        out[:self.nx] = SerialEngine.solve_mass(self, b[:self.nx])
        return out

    def start(self, x, vx, F):
        """The consistent start of a time integration: velocities projected onto Φ_q v + Φ_t = 0
        (M-orthogonally, when they violate it), then accelerations and multipliers from the
        saddle-point problem. Returns (y with λ_0, a)."""
        s, mb = self.system, self.mb
        if self._native is not None:
            self._native.drop_factors()  # a run starts with a fresh iteration matrix, as the Python path
        q, v = self.full(x), self.full(vx, fixed=False)
        Gf = self._G_free(q)
        phi_t, phi_tt = mb.time_derivatives(q, mb.t)
        viol = Gf @ vx[:self.nx] + phi_t
        vscale = max(float(np.abs(vx[:self.nx]).max()) if self.nx else 0.0, float(np.abs(phi_t).max(initial=0.0)), 1e-300)
        if np.abs(viol).max(initial=0.0) > 1e-12 * vscale:
            y = self._saddle(Gf, self.Mf @ vx[:self.nx], -phi_t)
            log.info("initial velocities violated the constraints by %.3g; projected onto Φ_q v + Φ_t = 0",
                     float(np.abs(viol).max()))
            vx[:self.nx] = y[:self.nx]
            v = self.full(vx, fixed=False)
        gamma = mb.quadratic_velocity_term(q, v) + 2 * mb.phi_qt(q, v, mb.t) + phi_tt
        x0 = x.copy()
        x0[self.nx:] = 0.0
        f = self.forces(x0, False)
        y = self._saddle(Gf, F[:self.nx] - f[:self.nx], -gamma)
        x = x0
        x[self.nx:] = y[self.nx:]
        return x, np.concatenate([y[:self.nx], np.zeros(self.nl)])

    def power(self, x, vx) -> float:
        """The power put in by the drivers and the loads in time at the current state."""
        return _power(self, x, vx)

    def static_start(self, x, lamF):
        """λ for a static Newton's first iteration: the least-squares balance Φ_qᵀλ = λF − f (a
        mechanism's stiffness is its multipliers' geometric stiffness: at λ = 0 it has none)."""
        y = x.copy()
        y[self.nx:] = 0.0
        r = lamF[:self.nx] - self.forces(y, False)[:self.nx]
        G = self._Gsparse_at(self.full(y))
        y[self.nx:] = np.linalg.lstsq(G.T.toarray(), r, rcond=None)[0] if self.nx * self.nl <= 4e6 else 0.0
        return y

    def _G_free(self, q):
        """Φ_q on the free coordinates: dense for a small mechanism (no scipy set-up), else sparse."""
        _, (gr, gc, gv) = self.mb.jacobian_triplets(q)
        red = self.system.reduced[gc]
        k = red >= 0
        if self.nx + self.nl <= self.DENSE_MAX:
            G = np.zeros((self.nl, self.nx))
            np.add.at(G, (gr[k], red[k]), gv[k])
            return G
        return sps.csr_matrix((gv[k], (gr[k], red[k])), shape=(self.nl, self.nx))

    def _Gsparse_at(self, q) -> sps.csr_matrix:
        _, G = self.mb.jacobian(q)
        return G[:, self.system.free]

    def violation(self, x) -> float:
        """max |Φ(q, t)| (the position-level violation, in the constraints' units)."""
        return float(np.abs(self.mb.phi(self.full(x))).max(initial=0.0))

    def velocity_violation(self, x, vx) -> float:
        q = self.full(x)
        _, G = self.mb.jacobian(q)
        phi_t, _ = self.mb.time_derivatives(q, self.mb.t)
        return float(np.abs(G[:, self.system.free] @ vx[:self.nx] + phi_t).max(initial=0.0))


def constraint_diagnosis(labels: list[str], Gf) -> str:
    """Why a saddle-point matrix is singular: Φ_q without full row rank (redundant or conflicting
    constraints, or a mechanism at a singular configuration), named by the equations involved."""
    G = Gf.toarray() if sps.issparse(Gf) else np.asarray(Gf)
    n_eq = G.shape[0]
    if n_eq == 0:
        return "the iteration matrix is singular (no constraints: see the free coordinates)"
    if G.shape[0] * G.shape[1] > 4e7:
        return (f"the saddle-point matrix is singular ({n_eq} constraint equations); too large to find the dependent "
                "ones here: check for joints that constrain the same motion twice")
    U, sv, _ = np.linalg.svd(G, full_matrices=True)
    tol = 1e-10 * max(sv.max(initial=0.0), 1e-300)
    rank = int((sv > tol).sum())
    if rank == n_eq:
        return (f"the saddle-point matrix is singular although the {n_eq} constraint equations are independent "
                f"(rank Φ_q = {n_eq}): a free motion has no mass or stiffness (a massless node?), or the model "
                "is under-constrained")
    dep = U[:, rank:]
    weight = np.abs(dep).max(axis=1)
    involved = [labels[i] for i in np.argsort(-weight) if weight[i] > 1e-8][:8]
    return (f"the constraints are redundant or conflicting: rank Φ_q = {rank} < {n_eq} equations ({n_eq - rank} "
            f"dependent), or the mechanism is at a singular (locking) configuration; the dependent equations involve "
            f"{'; '.join(involved)}. Remove a joint that constrains a motion already constrained (e.g. a revolute "
            "joint closing a planar loop needs no extra rotation lock), or start away from the singular position")


def _power(eng: MultiplierEngine, x, vx, dt: float = 1e-5) -> float:
    """The power of the drivers and of the loads in time: λᵀΦ_t + F_t(q, t)·v (Φ_t by central
    differences of the drivers over ±dt)."""
    mb = eng.mb
    if eng._native is not None:  # Φ_t in C: the drivers evaluated at t ± dt here, the kernels there
        mb.set_time_pm(dt)
        P = float(x[eng.nx:] @ eng._native.phi_t(x, dt)) if any(kd.driven for kd in mb.kinds) else 0.0
    else:
        phi_t, _ = mb.time_derivatives(eng.full(x), mb.t, dt)
        P = float(eng.multipliers(x) @ phi_t)
    if mb.loads:
        P += float(mb.external(eng.full(x)) @ eng.full(vx, fixed=False))
    return P
