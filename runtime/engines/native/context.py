"""The native engine's C side: the sources (runtime/engines/native/c/), their build, and the
context of one system — cffi structs, pointers into numpy buffers and kernel addresses, created
once per system and reused by every later run (a run creates only its state and record buffers).

Banded patterns (beams) are assembled in LAPACK band storage and factorised by the engine's own
band LDLᵀ (c/band.c) when the matrix is positive definite (the normal case: the matrices are
symmetric), else by its banded LU with partial pivoting, with the assembly interleaved with the
elimination (a frontal pass whose working set stays in cache). Wider patterns (plates, triangle
meshes) are assembled in compressed columns and factorised by CHOLMOD (runtime/linalg/cholmod.py).
"""
from __future__ import annotations

import functools
import logging
import re
import threading
from pathlib import Path

import numpy as np

from ...errors import SingularModelError
from ...linalg import linsolve
from ...system import diagnose

log = logging.getLogger("ancfgen")

# The engine's C sources (runtime/engines/native/c/), compiled as one translation unit in this order.
_SOURCES = tuple(Path(__file__).with_name("c") / f for f in ("engine.h", "assembly.c", "band.c", "loops.c"))
# -O3 for this hand-written file only (the generated kernels keep the default flags): the band
# loops unroll and vectorise; at n = 64 the factorisation takes 7.2 µs instead of 13.9 µs and a
# substitution 2.4 µs instead of 3.5 µs. Part of the cache key, like every flag.
EXTRA_FLAGS: tuple[str, ...] = ("-O3",)
OPENMP_FLAGS: tuple[str, ...] = ("-fopenmp",)
OPENMP_LIBRARIES: tuple[str, ...] = ("gomp",)
BLOCK = 32  # elements per kernel call: the element matrices and vectors of a block stay in cache
# Steps per C call: with an output file or a progress bar (rows and the bar are updated between
# calls), and otherwise (a few ms of C at n = 1, so Ctrl-C is honoured; < 1 % overhead).
CHUNK_STEPS = 1000
CHUNK_STEPS_QUIET = 5000
MAX_RECORDS = 1 << 20  # record buffer rows per C call
REFRESH = {"reference": 0, "contraction": 1, "corotated": 2}
# Contraction refresh threshold: refresh the iteration matrix when ‖Δq_k‖/‖Δq_k−1‖ > THETA_MAX.
# Exudyn's modifiedNewtonContractivity rule uses 0.5; a refactorisation costs about four
# modified iterations here (beams, n = 16 … 1024), and on the flexible pendulum 0.05 minimises
# iterations + 4 × refactorisations (n = 16, 1 s: 5777 + 4·141 vs 6397 + 4·137 at 0.5).
THETA_MAX = 0.05
K_REFRESH = 8  # 'contraction': refresh from this Newton iteration of a step on
# 'corotated' (co-rotated iteration matrix, runtime/engines/native/c/loops.c: rot_save): refresh from iteration K_COROT
# on, as the reference rule, or after a contraction above THETA_COROT (a guard; it does not fire
# on the flexible pendulum); co-rotate from iteration ROT_FROM on, and from the 2nd once a plain
# 2nd iteration contracted by more than THETA_ROT2 (runtime/engines/native/c/loops.c, policy 2). Flexible pendulum, 0.2 s,
# iterations + 3.8 × refactorisations + 1 per step at n = 64 / 1024 / 4096: 5.73 / 5.72 / 5.75
# (reference rule 5.74 / 7.07 / 10.2); K_COROT 6 → 5.95 … 5.96, 4 → 8.5; always from the 2nd
# iteration → 6.18 / 7.01 / 8.91; ROT_FROM 4 → 5.73 / 6.14 / 6.95. A free steel strip spinning at
# 4 rad/s (tests/runtime/engines/test_corotated.py), n = 64 … 1024: 5.23 (reference 14.7; from the 3rd only: 13.7).
# THETA_ROT2 0.05 … 0.5 give the same counts on both.
THETA_COROT = 0.5
K_COROT = 5
ROT_FROM = 3
THETA_ROT2 = 0.1

OK, CHUNK, NOCONV, SINGULAR, NONFINITE, INDEFINITE = range(6)
_DTYPES = {"double": np.dtype(np.float64), "int64_t": np.dtype(np.int64), "int32_t": np.dtype(np.int32)}


@functools.lru_cache(maxsize=None)
def _engine():
    """The compiled native engine (cffi module), built once per key by the kernel cache."""
    from ...kernels.compile import load_module
    # #line keeps the compiler's messages pointing at each file's own lines
    src = "".join(f'#line 1 "{f.name}"\n' + f.read_text(encoding="utf-8") for f in _SOURCES)
    m = re.search(r"/\* BEGIN CDEF \*/(.*?)/\* END CDEF \*/", src, re.S)
    if m is None:  # pragma: no cover - a broken source file
        raise RuntimeError(f"{_SOURCES[0]}: no BEGIN CDEF / END CDEF block")
    from ...kernels.compile import KernelBuildError
    try:  # OpenMP for the coloured element passes of sparse models; without it the same code runs serially
        return load_module("ancfgen_native", src, m.group(1), extra_flags=EXTRA_FLAGS + OPENMP_FLAGS,
                           libraries=OPENMP_LIBRARIES)
    except KernelBuildError as exc:
        log.warning("native engine: building with OpenMP failed (%s); building it without threads", exc)
        return load_module("ancfgen_native", src, m.group(1), extra_flags=EXTRA_FLAGS)


_build_failed: list[str] = []


def available() -> bool:
    """True when the native engine can be built/loaded (a failure is logged once)."""
    if _build_failed:
        return False
    try:
        _engine()
        return True
    except Exception as exc:  # KernelBuildError and friends: fall back to Python
        _build_failed.append(str(exc))
        log.warning("native engine unavailable, using the Python engine: %s", exc)
        return False


def _kernel_addresses(el) -> tuple[int, int, int]:
    """Addresses of an element's force, Jacobian and energy kernels (cached on the element)."""
    adr = el.__dict__.get("_ancfgen_native_kernels")
    if adr is None:
        eff = el.ffi
        adr = tuple(int(eff.cast("uintptr_t", eff.addressof(el.lib, el.manifest["kernels"][kind]["symbol"])))
                    for kind in ("force", "jacobian", "energy"))
        el.__dict__["_ancfgen_native_kernels"] = adr
    return adr


class _Context:
    """cffi structs, buffers and kernel addresses of one system, created once."""

    def __init__(self, system):
        mod = _engine()
        self.ffi, self.lib = ffi, lib = mod.ffi, mod.lib
        self.lock = threading.Lock()
        self.system = system
        p = system.pattern
        self.ident = self._identity(system)
        keep = self._keep = []

        def ptr(a: np.ndarray, ctype: str = "double"):
            assert a.flags.c_contiguous and a.dtype == _DTYPES[ctype]
            c = ffi.from_buffer(f"{ctype}[]", a)
            keep.append((a, c))
            return c

        self.ptr = ptr
        if system.n >= 2**31 - 1:
            raise ValueError(f"native engine: {system.n} coordinates exceed its 32-bit indices")
        if p.size >= 2**31 - 1:
            raise ValueError("band storage too large for 32-bit positions")
        nf, nsets = p.n, len(system.sets)
        # threads of the coloured element passes (compressed columns only; OMP_NUM_THREADS), each
        # with its own block of work buffers
        nthr = max(1, int(lib.anc_max_threads())) if not p.banded else 1
        kl, ku = (p.kl, p.ku) if p.banded else (0, 0)  # sparse: compressed columns, no band
        ldl = kl + 1
        # Every work array of the context is a slice of one float64 and one int32 buffer: on a
        # small system the set-up (part of every solve on a freshly built system) is otherwise
        # mostly numpy allocations and cffi buffers. Layout: (name, entries) in order.
        flay = [("ab", p.size + 1), ("f", system.n)] + [(k, max(nf, 1)) for k in ("rb", "yb", "dinv", "pc", "ac", "rc")]
        flay += [("Mdia", max(nf, 1) * (kl + ku + 1)), ("Ml", max(nf, 1) * ldl), ("xpad", max(nf, 1) + kl + ku),
                 ("lb", max(nf, 1) * ldl + 1 + 8)]  # lb: + the dummy slot, + room to align it to 64 bytes
        ilay = [("bandg", max(nf, 1)), ("ipiv", max(nf, 1)), ("mdr", kl + ku + 1), ("kpos", max(nsets, 1))]
        own_pos: list[bool] = []
        for k, st in enumerate(system.sets):
            nd, ne = st.el.ndof, max(st.n, 1)
            tb = nthr * BLOCK
            flay += [(f"qe{k}", tb * nd), (f"fe{k}", tb * nd), (f"Ke{k}", tb * nd * nd), (f"We{k}", tb),
                     (f"e0b{k}", tb * max(st.e0.shape[1], 1)), (f"parb{k}", tb * max(st.par.shape[1], 1)),
                     (f"Wblk{k}", ne // BLOCK + 1)]
            # the pattern's int32 positions are read in place (the largest index array: no copy)
            own_pos.append(not (p.index[k].dtype == np.int32 and p.index[k].flags.c_contiguous))
            ilay += [(f"dof{k}", ne * nd), (f"pos{k}", ne * nd * nd if own_pos[k] else 1),
                     (f"lpos{k}", ne * nd * nd if p.banded else 1),
                     (f"order{k}", ne), (f"emin{k}", ne), (f"emax{k}", ne), (f"cstart{k}", 65)]
        foff, fsize = self._offsets(flay)
        ioff, isize = self._offsets(ilay)
        fbuf, ibuf = np.zeros(fsize), np.zeros(isize, np.int32)
        fptr, iptr = ptr(fbuf), ptr(ibuf, "int32_t")

        def iv(name):
            o, m = ioff[name]
            return ibuf[o:o + m]

        def fp(name, shift=0):
            return fptr + (foff[name][0] + shift)

        def ip(name):
            return iptr + ioff[name][0]

        self.sets = ffi.new("anc_set[]", nsets)
        for k, st in enumerate(system.sets):
            el, sc = st.el, self.sets[k]
            sc.nel, sc.ndof = st.n, el.ndof
            sc.nmeas, sc.npar = st.e0.shape[1], st.par.shape[1]
            iv(f"dof{k}")[:st.dof_map.size] = st.dof_map.ravel()
            if own_pos[k]:
                iv(f"pos{k}")[:p.index[k].size] = p.index[k]  # lpos: filled by anc_prepare from pos
                sc.pos = ip(f"pos{k}")
            else:
                sc.pos = ptr(p.index[k], "int32_t")
            sc.dof, sc.lpos = ip(f"dof{k}"), ip(f"lpos{k}")
            sc.e0 = ptr(self._f64(st.e0))
            sc.par = ptr(self._f64(st.par))
            sc.qe, sc.fe, sc.Ke, sc.We = fp(f"qe{k}"), fp(f"fe{k}"), fp(f"Ke{k}"), fp(f"We{k}")
            sc.e0b, sc.parb = fp(f"e0b{k}"), fp(f"parb{k}")
            # band rows of each element (−1 for fixed coordinates): processing order by first row
            red = system.reduced[st.dof_map]
            band = np.where(red >= 0, p.inv[np.maximum(red, 0)], -1)
            if st.n:
                free_any = (band >= 0).any(axis=1)
                emin = np.where(free_any, np.where(band >= 0, band, np.iinfo(np.int64).max).min(axis=1), -1)
                emax = band.max(axis=1)
                order = np.argsort(emin, kind="stable")
                if np.array_equal(order, np.arange(st.n)):
                    sc.order = ffi.NULL
                else:
                    iv(f"order{k}")[:] = order
                    sc.order = ip(f"order{k}")
                    emin, emax = emin[order], emax[order]
                iv(f"emin{k}")[:] = emin
                iv(f"emax{k}")[:] = emax
            else:
                sc.order = ffi.NULL
            sc.emin, sc.emax = ip(f"emin{k}"), ip(f"emax{k}")
            sc.force, sc.jacobian, sc.energy = _kernel_addresses(el)
            sc.ncol, sc.cstart, sc.Wblk = 0, ip(f"cstart{k}"), fp(f"Wblk{k}")
            if not p.banded and st.n:  # no frontal order: colour the elements for the threaded passes
                sc.ncol = lib.anc_colour(ip(f"dof{k}"), st.n, el.ndof, system.n, ip(f"order{k}"), sc.cstart)
                sc.order = ip(f"order{k}") if sc.ncol > 0 else ffi.NULL
        S = self.S = ffi.new("anc_sys *")
        S.n, S.nf, S.kl, S.ku, S.ldab = system.n, nf, kl, ku, p.ldab if p.banded else 1
        S.sparse, S.size = int(not p.banded), p.size
        if not p.banded:
            self.cholmod = p.cholmod  # kept alive with the context
            S.colptr = ptr(p.csc_indptr, "int32_t")
            S.rowind = ptr(p.csc_indices, "int32_t")
            S.sp_ctx, S.sp_factor, S.sp_solve = self.cholmod.function_addresses
        S.nsets, S.block, S.sets, S.nthr = nsets, BLOCK, self.sets, nthr
        self.bandg = np.ascontiguousarray(system.free[p.perm], dtype=np.int64)
        iv("bandg")[:nf] = self.bandg
        S.bandg, S.ipiv, S.mdr, S.kpos = ip("bandg"), ip("ipiv"), ip("mdr"), ip("kpos")
        S.Mb = ptr(self._f64(system.M_data))
        S.F = ptr(self._f64(system.F_ext))
        S.Qg = ptr(self._f64(system.Q_gravity))
        self.ab = fbuf[:p.size + 1]
        S.ab, S.f, S.rb, S.yb, S.dinv = fp("ab"), fp("f"), fp("rb"), fp("yb"), fp("dinv")
        S.pc, S.ac, S.rc, S.Mdia, S.Ml, S.xpad = fp("pc"), fp("ac"), fp("rc"), fp("Mdia"), fp("Ml"), fp("xpad")
        # LDLᵀ for the symmetric iteration matrices (kl = ku): columns of kl + 1 numbers, aligned
        # to 64 bytes so that a planar-beam column (8 numbers) is one cache line
        S.use_ldl, S.ldl, S.fact_kind = int(p.banded and kl == ku), ldl, 0
        S.lb = fp("lb", (-(fbuf.ctypes.data + 8 * foff["lb"][0]) % 64) // 8)
        S.pivot_tol = linsolve.PIVOT_TOL
        self._damping(system, nthr)
        lib.anc_prepare(S)
        S.fact_valid = 0
        self.hist_inc = self.hist_res = None
        self.n_iter = ffi.new("int *")
        self.rot_ready = False

    def _damping(self, system, nthr: int) -> None:
        """The physical damping of the sets (runtime/system/damping.py): Kelvin–Voigt kernel addresses and α,
        the Rayleigh blocks α_M M_e + β_K K_e(q0), their work buffers. A Kelvin–Voigt ∂D/∂q is not symmetric,
        so the band matrix is then factorised by the pivoted LU only (no LDLᵀ)."""
        from ...system import damping
        d = damping.of(system)
        self.S.damped = int(d is not None)
        if d is None:
            return
        ffi, ptr = self.ffi, self.ptr
        kv = {id(k.s): k for k in d.kv}
        Cr = d.element_rayleigh() if (d.alpha_m or d.beta_k) else None
        tb = nthr * BLOCK
        for k, st in enumerate(system.sets):
            sc, nd = self.sets[k], st.el.ndof
            kset = kv.get(id(st))
            if kset is None and Cr is None:
                continue
            if kset is not None:
                eff = st.el.ffi
                sc.damping, sc.damping_jac = (int(eff.cast("uintptr_t", eff.addressof(
                    st.el.lib, st.el.manifest["kernels"][kind]["symbol"]))) for kind in ("damping", "damping_jacobian"))
                sc.nterms, sc.alpha = kset.alpha.shape[1], ptr(kset.alpha)
                sc.alphab = ptr(np.zeros(tb * kset.alpha.shape[1]))
            if Cr is not None:
                blocks = Cr[k] + (d.alpha_m * st.el.mass(st.par) if d.alpha_m else 0.0)
                sc.Cr = ptr(np.ascontiguousarray(blocks, dtype=float))
            sc.ve, sc.De, sc.Pe = ptr(np.zeros(tb * nd)), ptr(np.zeros(tb * nd)), ptr(np.zeros(tb))
            sc.Dqe, sc.Dve = ptr(np.zeros(tb * nd * nd)), ptr(np.zeros(tb * nd * nd))
        if not d.symmetric:
            self.S.use_ldl = 0
        self.S.vel = ffi.NULL

    def rotation_tables(self) -> None:
        """The tables of the co-rotated iteration matrix (refresh='corotated'), built on first use:
        for every node with a frame, the global coordinates of the slopes its rotation comes from
        (planar: r_x; spatial: r_x and r_y, r_x alone for a cable node, or r_y and r_z for a fully
        parameterised beam node without r_x, as in fp_beam3d_18 and _27: Gram–Schmidt of (r_y, r_z),
        whose third axis r_y × r_z is the beam axis), and for every nodal vector with all m
        components free, its band rows and the node whose rotation it follows (a coordinate vector
        shared by a joint follows the first node). Nodes with neither r_x nor (in space) r_y and
        r_z are not rotated."""
        if self.rot_ready:
            return
        system, S = self.system, self.S
        m = system.model.m
        band_of = np.full(system.n, -1, dtype=np.int64)
        band_of[self.bandg] = np.arange(self.bandg.size)
        slot = system.slot_of
        src, pairs, owner, seen = [], [], [], set()
        for node, vecs in enumerate(system.model.node_vectors):
            if "r_x" in vecs:
                first, second = "r_x", ("r_y" if m == 3 and "r_y" in vecs else None)
            elif m == 3 and "r_y" in vecs and "r_z" in vecs:
                # the section slopes span the frame; rot_matrices only needs two independent vectors
                first, second = "r_y", "r_z"
            else:
                continue
            k = len(src)
            row = [slot[(node, first, c)] for c in range(m)]
            if m == 3:
                row += [slot[(node, second, c)] for c in range(m)] if second else [-1, -1, -1]
            src.append(row)
            for v in sorted(vecs, key=lambda x: (len(x), x)):
                gv = tuple(slot[(node, v, c)] for c in range(m))
                if gv in seen:
                    continue
                seen.add(gv)
                b = band_of[list(gv)]
                if b.min() < 0:
                    continue
                pairs.append(b.tolist())
                owner.append(k)
        nn, npair = len(src), len(pairs)
        w = 2 if m == 2 else 6
        ptr = self.ptr
        S.rot_m = m
        S.rot_src = ptr(np.array(src if nn else [[0] * w], dtype=np.int64).reshape(-1), "int64_t")
        S.rot_pair = ptr(np.array(pairs if npair else [[0] * m], dtype=np.int32).reshape(-1), "int32_t")
        S.rot_node = ptr(np.array(owner if npair else [0], dtype=np.int32), "int32_t")
        S.rot_ref = ptr(np.zeros(w * max(nn, 1)))
        S.rot_cs = ptr(np.zeros((2 if m == 2 else 9) * max(nn, 1)))
        S.rot_nnode, S.rot_npair = nn, npair
        self.rot_ready = True

    @staticmethod
    def _offsets(layout: list[tuple[str, int]]) -> tuple[dict[str, tuple[int, int]], int]:
        """(name → (offset, entries), total) of arrays laid out one after another."""
        out, o = {}, 0
        for name, m in layout:
            out[name] = (o, m)
            o += m
        return out, o

    @staticmethod
    def _f64(a: np.ndarray) -> np.ndarray:
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous):
            raise TypeError("native engine: system arrays must be C-contiguous float64")
        return a

    @staticmethod
    def _identity(system) -> tuple:
        """The objects the context points into (it is rebuilt when any of them is replaced)."""
        objs = [system.pattern, system.M_data, system.F_ext, system.Q_gravity, system.free]
        for s in system.sets:
            objs += [s.e0, s.par, s.dof_map]
        return tuple(objs)

    def matches(self, system) -> bool:
        now = self._identity(system)
        return len(now) == len(self.ident) and all(a is b for a, b in zip(now, self.ident))

    def history_buffers(self, max_iter: int):
        if self.hist_inc is None or self.hist_inc.size < max_iter:
            self.hist_inc, self.hist_res = np.zeros(max(max_iter, 1)), np.zeros(max(max_iter, 1))
            self.p_inc = self.ffi.from_buffer("double[]", self.hist_inc)
            self.p_res = self.ffi.from_buffer("double[]", self.hist_res)
        return self.p_inc, self.p_res

    def singular_error(self, what: str = "tangent", data: np.ndarray | None = None) -> SingularModelError:
        """The error of a singular factorisation. Sparse storage: CHOLMOD names no pivots, so the
        matrix ``data`` (the pattern's storage) goes through the pivoted LU, which names them."""
        if not self.system.pattern.banded and data is not None:
            try:
                self.system.pattern.factor(data)
            except SingularModelError as exc:
                return exc
        S = self.S
        bad = [int(S.bad[i]) for i in range(min(int(S.n_bad), 8))]
        cols = sorted({int(self.bandg[j]) for j in bad})
        names = ", ".join(self.system.label(c) for c in cols)
        return SingularModelError(
            f"the model is under-constrained: the {what} is singular, with zero pivots at {len(cols)}"
            f"{'+' if S.n_bad > 8 else ''} free coordinate(s) {names}. Fix or connect these coordinates "
            "(a rigid-body motion or an unloaded mechanism is free)" + diagnose.suffix(self.system))

