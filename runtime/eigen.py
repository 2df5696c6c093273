"""Natural frequencies: the generalized symmetric problem K(q) φ = ω² M φ on the free coordinates.

K is linearised at any state (the reference, or a deformed, prestressed equilibrium); fixed
coordinates are eliminated. Dense LAPACK for small systems, sparse shift-invert (ARPACK) for
large ones.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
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


def natural_frequencies(system, n_modes: int = 6, q: np.ndarray | None = None, *, sigma: float = 0.0,
                        dense: bool | None = None) -> Modes:
    """The ``n_modes`` lowest natural frequencies about state ``q`` (default: the reference)."""
    q = system.q0 if q is None else np.asarray(q, float)
    K = system.reduce(system.stiffness_matrix(q))
    M = system.reduce(system.M)
    n = K.shape[0]
    if n == 0:
        raise SingularModelError("every coordinate is fixed: there are no free coordinates to vibrate")
    n_modes = min(n_modes, n if (dense or n <= DENSE_LIMIT) else n - 2)
    if dense or (dense is None and n <= DENSE_LIMIT):
        Kd, Md = K.toarray(), M.toarray()
        try:
            # Inverted problem M φ = μ K φ, μ = 1/ω²: the low modes are the largest μ, so their
            # round-off is relative to μ_max instead of to the stiff (axial) ω²_max.
            mu, V = sla.eigh(Md, Kd, subset_by_index=(n - n_modes, n - 1))
            w2, V = 1.0 / mu[::-1], V[:, ::-1]
        except sla.LinAlgError:  # K not positive definite (mechanism, buckled state)
            w2, V = sla.eigh(Kd, Md, subset_by_index=(0, n_modes - 1))
    else:
        w2, V = spla.eigsh(K.tocsc(), k=n_modes, M=M.tocsc(), sigma=sigma, which="LM")
        order = np.argsort(w2)
        w2, V = w2[order], V[:, order]
    scale = max(1.0, float(np.max(np.abs(w2))))
    if np.any(w2 < -1e-8 * scale):
        raise SingularModelError(f"negative eigenvalue ω² = {w2.min():.4g}: the state is unstable (buckled) "
                                 "or not an equilibrium")
    omega = np.sqrt(np.clip(w2, 0.0, None))
    shapes = np.zeros((system.n, n_modes))
    shapes[system.free] = V
    return Modes(omega / (2 * np.pi), omega, shapes)
