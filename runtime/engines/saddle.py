"""The C side of the multiplier engine: runtime/engines/saddle.c's structs, buffers and storage.

Two contexts share the element and constraint tables: ``dense`` assembles the iteration matrix as a
row-major numpy array for the Python path (runtime/engines/multipliers.py factorises it with
scipy's LAPACK), ``fast`` runs a whole Newton step in C (``saddle_step``) with the matrix in LAPACK
band storage after a reverse Cuthill–McKee ordering of the saddle-point pattern (a chain of beams
and joints has a narrow band), or dense column-major when the band is not narrow, factorised by
LAPACK through scipy.linalg.cython_lapack's function addresses.
"""
from __future__ import annotations

import ctypes
import logging
import os
from pathlib import Path

import numpy as np
import scipy.sparse as sps

from ..errors import SingularModelError

log = logging.getLogger("ancfgen")

DENSE, LAPACK_DENSE, LAPACK_BAND = 0, 1, 2
PIVOT_TOL = 1e-13  # |U_jj| ≤ PIVOT_TOL · max |U_jj|: singular (the Python path's test)
# stored entries of the band (ldab·N) against N² above which the dense LU is used instead
BAND_FRACTION = 0.5
DENSE_MAX = 600  # unknowns up to which the Python path's matrix is dense (LAPACK getrf), and the fast path may be
SMALL = 64  # unknowns up to which the fast path's matrix is dense without looking for a band


def lapack_addresses() -> dict[str, int]:
    """Addresses of LAPACK's dgetrf/dgetrs from scipy.linalg.cython_lapack (the band LU is saddle.c's own)."""
    from scipy.linalg import cython_lapack
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    get_ptr = ctypes.pythonapi.PyCapsule_GetPointer
    get_ptr.restype, get_ptr.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    out = {}
    for fn in ("dgetrf", "dgetrs"):
        cap = cython_lapack.__pyx_capi__[fn]
        out[fn] = int(get_ptr(cap, get_name(cap)))
    return out


_MODULES: dict = {}  # the compiled saddle.c, once per process and cache folder (a lookup costs ~1 ms)


def _module():
    from ..kernels.cache import resolve_cache_dir
    from ..kernels.compile import load_module
    key = (str(resolve_cache_dir(None)), os.environ.get("ANCFGEN_PORTABLE", ""))
    if key not in _MODULES:
        src = Path(__file__).with_name("saddle.c").read_text(encoding="utf-8")
        cdef = src.split("/* BEGIN CDEF */", 1)[1].split("/* END CDEF */", 1)[0]
        _MODULES[key] = load_module("ancfgen_saddle", src, cdef, host=True)
    return _MODULES[key]


class NativeSaddle:
    """The structs and buffers of runtime/engines/saddle.c for one system (``make`` gives None when
    they cannot be built: the numpy path runs)."""

    DENSE_MAX = DENSE_MAX
    @classmethod
    def make(cls, eng) -> "NativeSaddle | None":
        try:
            return cls(eng)
        except Exception as exc:  # a missing compiler, a kernel without a symbol: the numpy path is exact too
            log.info("multiplier engine: the C assembly is unavailable (%s); using numpy", exc)
            return None

    def __init__(self, eng):
        mod = _module()
        ffi = self.ffi = mod.ffi
        self.lib = mod.lib
        s, mb = eng.system, eng.mb
        self._keep: list = []
        self.N, self.nx = N, nx = eng.nx + eng.nl, eng.nx
        self.n_sets, self.n_kinds = len(s.sets), len(mb.kinds)
        # the arrays have at least one (unused) entry; the counts passed to C are the real ones
        self.sets = ffi.new("SaddleSet[]", max(self.n_sets, 1))
        for k, sd in enumerate(s.sets):
            el, st = sd.el, self.sets[k]
            st.n_el, st.ndof = sd.n, el.ndof
            st.force, st.jac, st.energy = (self._address(el.lib, el.ffi, el.manifest["kernels"][kind]["symbol"])
                                           for kind in ("force", "jacobian", "energy"))
            st.dof = self._p(self._arr(sd.dof_map, np.int64), "int64_t")
            st.red = self._p(self._arr(s.reduced[sd.dof_map], np.int64), "int64_t")
            st.e0, st.par = self._p(self._arr(sd.e0)), self._p(self._arr(sd.par))
            st.qe = self._p(self._arr(np.zeros((sd.n, el.ndof))))
            st.fe = self._p(self._arr(np.zeros((sd.n, el.ndof))))
            st.Ke = self._p(self._arr(np.zeros((sd.n, el.ndof, el.ndof))))
            st.We = self._p(self._arr(np.zeros(max(sd.n, 1))))
        self.kinds = ffi.new("SaddleKind[]", max(self.n_kinds, 1))
        for k, kd in enumerate(mb.kinds):
            ck, c = self.kinds[k], kd.k
            ck.n, ck.n_eq, ck.n_w, ck.linear, ck.first = kd.n, c.n_eq, c.n_w, int(c.linear), kd.first
            ck.nnz = int(kd.c_row.size)
            ck.jac = self._address(c.module.lib, c.module.ffi, f"{c.name}_jacobian")
            ck.hess = self._address(c.module.lib, c.module.ffi, f"{c.name}_hessian")
            ck.c_row = self._p(self._arr(kd.c_row, np.int64), "int64_t")
            ck.c_col = self._p(self._arr(kd.c_col, np.int64), "int64_t")
            ck.c_red = self._p(self._arr(s.reduced[kd.c_col], np.int64), "int64_t")
            ck.inst_start = self._p(self._arr(np.searchsorted(kd.c_inst, np.arange(kd.n + 1)), np.int64), "int64_t")
            ck.c_val, ck.w0 = self._p(self._arr(kd.c_val)), self._p(self._arr(kd.w0))
            if not kd.par.flags.c_contiguous:
                raise ValueError("constraint parameters are not contiguous")
            ck.par = self._p(kd.par)  # the drivers write into this array in place (set_time)
            if kd.driven:  # and into these at t ± δ (set_time_pm)
                ck.par_p, ck.par_m = self._p(kd.par_p), self._p(kd.par_m)
            ck.w = self._p(self._arr(np.zeros((kd.n, c.n_w))))
            ck.phi = self._p(self._arr(np.zeros((kd.n, c.n_eq))))
            ck.J = self._p(self._arr(np.zeros((kd.n, c.n_eq, c.n_w))))
            ck.H = self._p(self._arr(np.zeros((kd.n, c.n_w, c.n_w))))
        Mr, Mcol, Mv = s.M_free_triplets
        self.M = (self._arr(Mr, np.int64), self._arr(Mcol, np.int64), self._arr(Mv))
        self.q = self._arr(s.full(np.zeros(nx)))  # the fixed coordinates keep their values
        self.y = self._arr(np.zeros(N))
        self.out = self._arr(np.zeros(N))
        self.py, self.pout = self._p(self.y), self._p(self.out)
        diag = np.zeros(nx)
        np.add.at(diag, Mr[Mr == Mcol], np.abs(Mv[Mr == Mcol]))
        self.mbar = float(diag.mean()) if nx else 1.0  # = mean |diag M_f|
        self._Qg = self._arr(s.Q_gravity)
        self._tq, self.torque_amp = self._torques(mb, s)
        self._eng = eng
        self._dense = self._fast = self._plain = self._lay = self.A = None
        # the fast path's state buffers: x, v, a, f, F_n, F_n+1 (unknowns [x; λ])
        self.state = [self._arr(np.zeros(N)) for _ in range(6)]
        self.pstate = [self._p(b) for b in self.state]
        self.stats = self.ffi.new("int64_t[2]")

    def _torques(self, mb, s):
        """The C table of the torques on rigid bodies (None without torques) and their amplitudes."""
        idx, tau, fixed = mb.torque_table()
        if not idx.shape[0]:
            return None, None
        T = self.ffi.new("SaddleTorques *")
        T.n, T.m = idx.shape[0], mb.m
        T.idx = self._p(self._arr(idx, np.int64), "int64_t")
        T.red = self._p(self._arr(s.reduced[idx], np.int64), "int64_t")
        T.tau = self._p(self._arr(tau))
        T.body_fixed = self._p(self._arr(fixed, np.int32), "int32_t")
        amp = self._arr(np.zeros(idx.shape[0]))
        T.amp = self._p(amp)
        self._keep.append(T)
        return T, amp

    # ------------------------------------------------------------------ helpers
    def _arr(self, a, dtype=np.float64) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=dtype)
        self._keep.append(a)
        return a

    def _p(self, a: np.ndarray, ctype: str = "double"):
        c = self.ffi.from_buffer(f"{ctype}[]", a)
        self._keep.append(c)
        return c

    @staticmethod
    def _address(lib, ffi, name: str) -> int:
        return int(ffi.cast("uintptr_t", ffi.addressof(lib, name)))

    def _context(self, storage: int, perm: np.ndarray, kl: int, A: np.ndarray | None):
        C = self.ffi.new("SaddleCtx *")
        N, nx = self.N, self.nx
        C.N, C.nx, C.n = N, nx, self.q.size
        C.n_sets, C.n_kinds, C.sets, C.kinds = self.n_sets, self.n_kinds, self.sets, self.kinds
        C.free = self._p(self._arr(self._eng.system.free, np.int64), "int64_t")
        C.q = self._p(self.q)
        C.nM = self.M[0].size
        C.Mr, C.Mc, C.Mv = (self._p(self.M[0], "int64_t"), self._p(self.M[1], "int64_t"), self._p(self.M[2]))
        C.storage, C.kl, C.ku = storage, kl, kl
        if storage == DENSE:
            C.off, C.rs, C.cs, C.size = 0, N, 1, N * N
        elif storage == LAPACK_DENSE:
            C.off, C.rs, C.cs, C.size = 0, 1, N, N * N
        else:
            C.ldab = ldab = 2 * kl + kl + 1
            C.off, C.rs, C.cs, C.size = 2 * kl, 1, ldab - 1, ldab * N
        if A is None:
            A = self._arr(np.zeros(max(int(C.size), 1)))
        C.A = self._p(A)
        C.perm = self._p(self._arr(perm, np.int32), "int32_t")
        C.ipiv = self._p(self._arr(np.zeros(max(N, 1)), np.int32), "int")
        if storage != DENSE:
            adr = lapack_addresses()
            C.getrf, C.getrs = adr["dgetrf"], adr["dgetrs"]
        C.mbar, C.pivot_tol, C.fact_valid = self.mbar, PIVOT_TOL, 0
        C.Qg = self._p(self._Qg)
        C.tq = self.ffi.NULL if storage == DENSE or self._tq is None else self._tq  # the dense path adds its own
        for w in ("w1", "w2", "w3", "w4", "w5", "w6", "w7"):  # w5 also holds v over all n coordinates
            setattr(C, w, self._p(self._arr(np.zeros(max(N, self.q.size, 1)))))
        return C

    # ------------------------------------------------------------------ the Python path
    @property
    def dense(self):
        """The Python path's context: the matrix as a row-major N × N array ``self.A``."""
        if self._dense is None:
            self.A = self._arr(np.zeros((self.N, self.N)))
            self._dense = self._context(DENSE, np.arange(self.N, dtype=np.int32), 0, self.A)
        return self._dense

    @property
    def plain(self):
        """A context for what needs no matrix (energies, Φ_t): dense layout, no matrix buffer."""
        if self._plain is None:
            self._plain = self._context(DENSE, np.arange(self.N, dtype=np.int32), 0, self._arr(np.zeros(1)))
            self._plain.size = 0  # no matrix: a tangent call would write nothing
        return self._plain

    def forces(self, x: np.ndarray, tangent: bool, c_f: float, c_m: float, scale: float) -> np.ndarray:
        """[f + Φ_qᵀλ; Φ] at y = x, and with ``tangent`` the row-major matrix in ``self.A``."""
        self.y[:] = x
        self.lib.saddle_forces(self.dense, self.py, 1 if tangent else 0, c_f, c_m, scale, self.pout)
        return self.out.copy()

    def strain_energy(self, x: np.ndarray) -> float:
        self.y[:] = x
        return float(self.lib.saddle_strain_energy(self.plain, self.py))

    def phi_t(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Φ_t at y = x with the driven parameters at t ± dt (Multibody.set_time_pm)."""
        self.y[:] = x
        out = np.zeros(self.N - self.nx)
        self.lib.saddle_phi_t(self.plain, self.py, 0.5 / dt,
                              self.ffi.from_buffer("double[]", out))
        return out

    def kinetic_energy(self, v: np.ndarray) -> float:
        self.state[1][:] = v
        return float(self.lib.saddle_kinetic_energy(self.plain, self.pstate[1]))

    def drop_factors(self) -> None:
        if self._fast is not None:
            self._fast.fact_valid = 0

    # ------------------------------------------------------------------ the fast path
    def fast_ok(self) -> bool:
        """Whether the C loop's storage suits the system: dense up to DENSE_MAX unknowns, else a
        narrow band (a wide pattern of many unknowns runs the shared loop with SuperLU instead)."""
        return self.N <= self.DENSE_MAX or self._layout()[0] == LAPACK_BAND

    def _layout(self) -> tuple[int, np.ndarray, int]:
        """(storage, permutation, bandwidth) of the fast path's matrix, decided once: band storage
        after RCM when the band is narrow, else dense; small systems dense without an ordering (its
        cost is below a band's set-up)."""
        if self._lay is None:
            N = self.N
            perm, kl = self.ordering() if N > SMALL else (np.arange(N, dtype=np.int32), N)
            if (3 * kl + 1) * N <= BAND_FRACTION * N * N:
                self._lay = (LAPACK_BAND, perm, kl)
            else:
                self._lay = (LAPACK_DENSE, np.arange(N, dtype=np.int32), 0)
        return self._lay

    @property
    def fast(self):
        """The context of ``saddle_step`` (storage from ``_layout``)."""
        if self._fast is None:
            storage, perm, kl = self._layout()
            self._fast = self._context(storage, perm, kl, None)
            log.debug("multiplier engine: %s storage, N = %d, bandwidth %d",
                      "band" if storage == LAPACK_BAND else "dense", self.N, kl)
        return self._fast

    def pattern(self) -> sps.coo_matrix:
        """The structural pattern of the iteration matrix (unknowns [x; λ])."""
        eng, N, nx = self._eng, self.N, self.nx
        s, mb = eng.system, eng.mb
        rows, cols = [self.M[0]], [self.M[1]]
        for _, R, Cc in eng._element_pairs():
            rows.append(R)
            cols.append(Cc)
        for kd in mb.kinds:
            red = s.reduced[kd.c_col]
            ne = kd.k.n_eq
            lrow = nx + kd.first + kd.c_inst[:, None] * ne + np.arange(ne)[None, :]
            col = np.repeat(red[:, None], ne, axis=1)
            k = col >= 0
            rows += [lrow[k], col[k]]
            cols += [col[k], lrow[k]]
            if not kd.k.linear:
                a, b = red[kd.h_a], red[kd.h_b]
                k = (a >= 0) & (b >= 0)
                rows.append(a[k])
                cols.append(b[k])
        r, c = np.concatenate(rows), np.concatenate(cols)
        return sps.coo_matrix((np.ones(r.size), (r, c)), shape=(N, N))

    def ordering(self) -> tuple[np.ndarray, int]:
        """(perm, bandwidth): the reverse Cuthill–McKee position of each unknown, and max |perm_i − perm_j|."""
        from scipy.sparse.csgraph import reverse_cuthill_mckee
        P = self.pattern().tocsr()
        P = (P + P.T).tocsr()
        order = reverse_cuthill_mckee(P, symmetric_mode=True)
        perm = np.empty(self.N, dtype=np.int32)
        perm[order] = np.arange(self.N, dtype=np.int32)
        Pc = P.tocoo()
        kl = int(np.abs(perm[Pc.row] - perm[Pc.col]).max(initial=0))
        return perm, kl


CHUNK = 256  # saved states per hand-over to the recorder (and per progress update)


def run_dynamic(eng, q: np.ndarray, v: np.ndarray, *, t_end: float, h: float, min_step: float, params, atol: float,
                rtol: float, max_iter: int, full: bool, save_every: int, outputs, record, progress, log_reductions,
                **_) -> dict:
    """The shared time loop of runtime/solvers/dynamic.py for a system with multipliers, with each
    step's Newton iteration in C (saddle_step) and the saved states recorded in C (saddle_record):
    the same start, step control (halving on failure, growing back), drivers once per step and
    recorded quantities. ``q``, ``v`` (all coordinates) receive the final state. Returns the
    counters, the final accelerations and the multibody records (multipliers, coordinates,
    power of the drivers and loads in time, largest violation)."""
    nat, mb, s = eng._native, eng.mb, eng.system
    N, nx = nat.N, nat.nx
    x, vx = eng.vector(q), eng.vector(v)
    eng.at_time(0.0)
    F = eng.external()
    x, a = eng.start(x, vx, F)
    f = eng.forces(x, False)
    X, V, A, Fv, F0, F1 = nat.state
    X[:], V[:], A[:], Fv[:], F0[:], F1[:] = x, vx, a, f, F, F
    P = nat.pstate
    C, lib, stats = nat.fast, nat.lib, nat.stats
    am, af, gamma, beta = params
    out_idx = np.asarray(outputs, np.int64)
    p_idx = nat.ffi.from_buffer("int64_t[]", out_idx) if out_idx.size else nat.ffi.NULL
    driven = any(kd.driven for kd in mb.kinds)
    dead_in_time = any(ld.torque is None and ld.terms for ld in mb.loads)
    rows = _Rows(nat, out_idx.size, N - nx, s.n)
    lam_all, q_all, power, viol = [], [], [], 0.0

    def save(t: float) -> None:
        if driven:
            mb.set_time_pm(DT_POWER)
        r = rows.next()
        lib.saddle_record(C, P[0], P[1], P[3], 1 if driven else 0, 0.5 / DT_POWER, out_idx.size, p_idx,
                          rows.po[r], rows.pl[r], rows.pq[r], rows.psc[r])
        rows.t[r] = t
        if dead_in_time:
            rows.sc[r, 4] += float(mb.dead_loads() @ s.full(V[:nx], np.zeros(s.fixed_idx.size)))
        if rows.full:
            flush()

    def flush() -> None:
        nonlocal viol
        k = rows.used
        if k:
            record(rows.t[:k].copy(), rows.o[:k].copy(), rows.sc[:k, 0].copy(), rows.sc[:k, 1].copy(),
                   rows.sc[:k, 2].copy())
            lam_all.append(rows.lam[:k].copy())
            q_all.append(rows.q[:k].copy())
            power.append(rows.sc[:k, 4].copy())
            viol = max(viol, float(rows.sc[:k, 3].max()))
            progress(float(rows.t[k - 1]))
        rows.used = 0

    if nat.torque_amp is not None:
        mb.torque_amplitudes(nat.torque_amp)
    save(0.0)
    t, step_no, iters, facts, reductions, failed = 0.0, 0, 0, 0, 0, 0
    hh, t_stop = h, t_end - 1e-12 * t_end
    status = "ok"
    while t < t_stop:
        hs = min(hh, t_end - t)
        eng.at_time(t + hs)  # the drivers at t_{n+1}, written into the kernels' parameters
        if nat.torque_amp is not None:
            mb.torque_amplitudes(nat.torque_amp)
        if dead_in_time:
            F1[:] = eng.external()
        stats[0] = stats[1] = 0
        st = lib.saddle_step(C, hs, am, af, gamma, beta, P[0], P[1], P[2], P[3], P[4], P[5], atol, rtol,
                             max_iter, 1 if full else 0, stats)
        iters += int(stats[0])
        facts += int(stats[1])
        if st == 3:  # singular at a step's first iteration: the model's; named as the Python path does
            flush()
            raise SingularModelError(eng._singular_message(eng._Gsparse_at(eng.full(X.copy()))))
        if st != 0:
            eng.at_time(t)
            if hs / 2 < min_step:
                status = "nonfinite" if st == 4 else "noconv"
                break
            hh = hs / 2
            reductions += 1
            failed += 1
            continue
        if dead_in_time:
            F0[:] = F1
        t += hs
        step_no += 1
        if hh < h:
            hh = min(h, 2 * hh)
        if step_no % save_every == 0 or t >= t_stop:
            save(t)
    flush()
    if reductions:
        log_reductions(reductions, t)
    q[:] = eng.full(X)
    v[:] = eng.full(V, fixed=False)
    cat = (lambda L, w: np.concatenate(L) if L else np.zeros((0, w)))
    return {"status": status, "t": t, "h": hs if status != "ok" else h, "steps": step_no, "iters": iters,
            "facts": facts, "reductions": reductions, "a": eng.full(A, fixed=False),
            "multibody": (cat(lam_all, N - nx), cat(q_all, s.n), np.concatenate(power) if power else np.zeros(0),
                          viol)}


DT_POWER = 1e-5  # the drivers' central difference for Φ_t


class _Rows:
    """CHUNK rows of recorded values, with C pointers to each row."""

    def __init__(self, nat: NativeSaddle, n_out: int, n_lam: int, n: int):
        ffi = nat.ffi
        self.t = np.zeros(CHUNK)
        self.o, self.lam, self.q = np.zeros((CHUNK, n_out)), np.zeros((CHUNK, n_lam)), np.zeros((CHUNK, n))
        self.sc = np.zeros((CHUNK, 5))
        self._keep = [self.o, self.lam, self.q, self.sc]

        def rows(a):
            base = ffi.from_buffer("double[]", a) if a.size else ffi.NULL
            self._keep.append(base)
            w = a.shape[1]
            return [base + r * w if a.size else ffi.NULL for r in range(CHUNK)]

        self.po, self.pl, self.pq, self.psc = rows(self.o), rows(self.lam), rows(self.q), rows(self.sc)
        self.used = 0

    def next(self) -> int:
        r = self.used
        self.used += 1
        return r

    @property
    def full(self) -> bool:
        return self.used == CHUNK
