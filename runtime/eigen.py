"""Natural frequencies: the generalized symmetric problem K(q) φ = ω² M φ on the free coordinates.

K is linearised at any state (the reference, or a deformed, prestressed equilibrium); fixed
coordinates are eliminated. Dense LAPACK for small systems, sparse shift-invert (ARPACK) for
large ones.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack
import scipy.sparse.linalg as spla

from .errors import SingularModelError

DENSE_LIMIT = 600


@dataclass
class Modes:
    frequencies_hz: np.ndarray
    omega: np.ndarray  # rad/s
    shapes: np.ndarray  # (n_coordinates, n_modes), full coordinate vectors (fixed entries zero)

    def __len__(self) -> int:
        return self.omega.size


def _dense_reduced(system, blocks: list[np.ndarray]) -> np.ndarray:
    """The free–free block as a dense array, scattered straight from element blocks."""
    n = system.free.size
    idx = getattr(system, "_dense_index", None)
    if idx is None:
        idx = []
        for s in system.sets:
            rm = system.reduced[s.dof_map]
            r = np.repeat(rm, rm.shape[1], axis=1).ravel()
            c = np.tile(rm, (1, rm.shape[1])).ravel()
            idx.append(np.where((r >= 0) & (c >= 0), r * n + c, n * n))
        system._dense_index = idx
    A = np.zeros(n * n + 1)
    for i, B in zip(idx, blocks):
        A += np.bincount(i, weights=B.reshape(-1), minlength=n * n + 1)
    return A[:n * n].reshape(n, n)


def _dense_modes(Kd: np.ndarray, Md: np.ndarray, n_modes: int):
    n = Kd.shape[0]
    # Inverted problem M φ = μ K φ, μ = 1/ω²: the low modes are the largest μ, so their round-off
    # is relative to μ_max instead of to the stiff (axial) ω²_max. LAPACK's dsygvx directly: the
    # scipy wrapper's checks cost more than the solve for small models.
    mu, V, _, _, info = lapack.dsygvx(Md, Kd, itype=1, jobz="V", range="I", il=n - n_modes + 1, iu=n,
                                      uplo="L", overwrite_a=0, overwrite_b=0)
    if info == 0:
        return 1.0 / mu[:n_modes][::-1], V[:, :n_modes][:, ::-1]
    # K not positive definite (a mechanism, a buckled state): the direct problem
    return sla.eigh(Kd, Md, subset_by_index=(0, n_modes - 1))


def _refine_at_stress_free_state(system, w2: np.ndarray, V: np.ndarray) -> np.ndarray:
    """ω² as the energy Rayleigh quotient 2U(q0 + εφ)/(ε² φᵀMφ) of each mode.

    At a stress-free state U(q0) = 0 and f(q0) = 0, so this is φᵀKφ/φᵀMφ up to O(ε²), but computed
    from the strains themselves: it avoids the round-off of assembling K, whose stiff axial entries
    (EA/L) limit the accuracy of the soft bending modes on fine meshes."""
    out = w2.copy()
    M = system.M
    for k in range(V.shape[1]):
        phi = np.zeros(system.n)
        phi[system.free] = V[:, k]
        eps = 1e-7 / max(float(np.max(np.abs(phi))), 1e-300)
        denom = eps * eps * float(phi @ (M @ phi))
        if denom > 0 and w2[k] > 0:
            out[k] = 2.0 * system.strain_energy(system.q0 + eps * phi) / denom
    return out


def natural_frequencies(system, n_modes: int = 6, q: np.ndarray | None = None, *, sigma: float = 0.0,
                        dense: bool | None = None, refine: bool | None = None) -> Modes:
    """The ``n_modes`` lowest natural frequencies about state ``q`` (default: the reference).

    ``refine``: at the stress-free reference, recompute each ω² from the strain energy of the mode
    (a Rayleigh quotient free of the assembly round-off of K). Default: on the sparse path, where
    that round-off shows (3.6e-5 on f₁ of a 1024-element cantilever, 7e-11 refined); the dense path
    solves the inverted problem, whose low modes are already accurate to round-off."""
    at_reference = q is None or np.array_equal(np.asarray(q, float), system.q0)
    q = system.q0 if q is None else np.asarray(q, float)
    n = system.free.size
    if n == 0:
        raise SingularModelError("every coordinate is fixed: there are no free coordinates to vibrate")
    n_modes = min(n_modes, n if (dense or n <= DENSE_LIMIT) else n - 2)
    use_dense = bool(dense or (dense is None and n <= DENSE_LIMIT))
    refine = (not use_dense) if refine is None else refine
    if use_dense:
        for s in system.sets:
            s.gather(q)
            s.force_jacobian()
        Kd = _dense_reduced(system, [s.Ke for s in system.sets])
        Md = getattr(system, "_dense_mass", None)
        if Md is None:
            Md = system._dense_mass = _dense_reduced(system, system._Me)
        w2, V = _dense_modes(Kd, Md, n_modes)
    else:
        K = system.reduce(system.stiffness_matrix(q))
        M = system.reduce(system.M)
        w2, V = spla.eigsh(K.tocsc(), k=n_modes, M=M.tocsc(), sigma=sigma, which="LM")
        order = np.argsort(w2)
        w2, V = w2[order], V[:, order]
    scale = max(1.0, float(np.max(np.abs(w2))))
    if np.any(w2 < -1e-8 * scale):
        raise SingularModelError(f"negative eigenvalue ω² = {w2.min():.4g}: the state is unstable (buckled) "
                                 "or not an equilibrium")
    if refine and at_reference and float(np.max(np.abs(system.internal_force(q)[system.free]), initial=0.0)) == 0.0:
        w2 = _refine_at_stress_free_state(system, w2, V)
    omega = np.sqrt(np.clip(w2, 0.0, None))
    shapes = np.zeros((system.n, n_modes))
    shapes[system.free] = V
    return Modes(omega / (2 * np.pi), omega, shapes)
