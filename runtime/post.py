"""Post-processing: positions sampled inside elements with the element's own shape functions."""
from __future__ import annotations

import numpy as np


def _ref_grid(dim: int, k: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, k)
    if dim == 1:
        return t[:, None]
    X, Y = np.meshgrid(t, t, indexing="xy")
    return np.column_stack([X.ravel(), Y.ravel()])


def sample_positions(system, q: np.ndarray, points: int = 9, set_index: int = 0) -> np.ndarray:
    """r at ``points`` reference points per direction of every element of a set.

    Returns (n_el, points, m) for beams and (n_el, points², m) for plates: r(ξ) = Σ_i s_i(ξ) q_i.
    """
    s = system.sets[set_index]
    el, m = s.el, system.model.m
    xi = _ref_grid(el.dim, points)
    qe = q[s.dof_map].reshape(s.n, el.n_shape, m)
    out = np.empty((s.n, xi.shape[0], m))
    # elements with identical parameters share one table (uniform meshes: a single evaluation)
    uniq, inv = np.unique(s.par, axis=0, return_inverse=True)
    for u, pe in enumerate(uniq):
        S = el.shape(xi, pe)  # (npts, N)
        sel = np.nonzero(inv.ravel() == u)[0]
        out[sel] = np.einsum("pi,eim->epm", S, qe[sel])
    return out


def beam_polyline(system, q: np.ndarray, points: int = 9, set_index: int = 0) -> np.ndarray:
    """The deformed centre line of a beam set as one (n_points, m) polyline (shared nodes once)."""
    r = sample_positions(system, q, points, set_index)
    return np.concatenate([r[0]] + [ri[1:] for ri in r[1:]], axis=0)
