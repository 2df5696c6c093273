"""Plots with matplotlib (an optional dependency: ``pip install ancfgen[plot]``)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import AncfgenError, ModelError
from .post import beam_polyline


def _plt():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise AncfgenError("plots need matplotlib: pip install 'ancfgen[plot]'") from exc
    return plt


def deformed_shapes(system, states: Sequence[np.ndarray], labels: Sequence[str], path: str | Path,
                    title: str = "", reference: bool = True, axes=(0, 1)) -> Path:
    """Centre lines of the beam sets for several states (projected on two axes for 3D); plate sets
    are left out (``plate_surface`` or ``vtk.write_vtu`` show them)."""
    beams = [k for k, s in enumerate(system.sets) if s.el.dim == 1]
    if not beams:
        raise ModelError("deformed_shapes draws beam centre lines and the system has no beam set; "
                         "use plot.plate_surface or vtk.write_vtu for plates")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if reference:
        for k in beams:
            r = beam_polyline(system, system.q0, set_index=k)
            ax.plot(r[:, axes[0]], r[:, axes[1]], "k--", lw=0.8, label="reference" if k == beams[0] else None)
    for q, lab in zip(states, labels):
        for k in beams:
            r = beam_polyline(system, q, set_index=k)
            ax.plot(r[:, axes[0]], r[:, axes[1]], lw=1.5, label=lab if k == beams[0] else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("xyz"[axes[0]] + " [m]")
    ax.set_ylabel("xyz"[axes[1]] + " [m]")
    ax.set_title(title)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def time_history(t: np.ndarray, series: dict[str, np.ndarray], path: str | Path, title: str = "",
                 ylabel: str = "") -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for lab, y in series.items():
        ax.plot(t, y, label=lab)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def energies(result, path: str | Path, title: str = "energies") -> Path:
    """Kinetic, strain, gravity and total energy of a DynamicResult."""
    return time_history(result.t, {"kinetic": result.kinetic, "strain": result.strain,
                                   "gravity": result.gravity, "total": result.total_energy},
                        path, title, "energy [J]")


def mode_shapes(system, modes, path: str | Path, n: int = 4, component: int = 1, title: str = "mode shapes") -> Path:
    """The first ``n`` mode shapes of a beam set (displacement component vs. x), normalised."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    x0 = beam_polyline(system, system.q0)[:, 0]
    for k in range(min(n, len(modes))):
        d = beam_polyline(system, system.q0 + modes.shapes[:, k])[:, component] - beam_polyline(system, system.q0)[:, component]
        d = d / (np.max(np.abs(d)) or 1.0)
        ax.plot(x0, d, label=f"mode {k + 1}: {modes.frequencies_hz[k]:.4g} Hz")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("normalised deflection")
    ax.set_title(title)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def xy(xs: np.ndarray, ys: dict[str, np.ndarray], path: str | Path, xlabel: str, ylabel: str, title: str = "",
       loglog: bool = False, markers: bool = True) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for lab, y in ys.items():
        ax.plot(xs, y, "o-" if markers else "-", label=lab)
    if loglog:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def plate_surface(system, q: np.ndarray, path: str | Path, title: str = "", set_index: int = 0,
                  points: int = 5, scale: float = 1.0) -> Path:
    """The deformed mid-surface of a plate set in 3D (displacements × ``scale``), coloured by w.
    Rectangles are drawn as a ``points`` × ``points`` grid per element, triangles as their
    subdivided reference triangle (``post.reference_cells``)."""
    from .post import _set, reference_cells, reference_domain, sample_positions
    el = _set(system, q, set_index)[0].el
    if el.dim != 2:
        raise ModelError(f"set {set_index} ({el.name}) is not a plate set; plot beams with deformed_shapes")
    plt = _plt()
    r = sample_positions(system, q, points, set_index)
    r0 = sample_positions(system, system.q0, points, set_index)
    r = r0 + scale * (r - r0)
    fig = plt.figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot(projection="3d")
    w = r[..., 2]
    norm = plt.Normalize(float(w.min()), float(w.max()) if w.max() > w.min() else float(w.min()) + 1.0)
    if reference_domain(el) == "rectangle":
        for e in range(r.shape[0]):
            g = r[e].reshape(points, points, 3)
            ax.plot_surface(g[..., 0], g[..., 1], g[..., 2], facecolors=plt.cm.viridis(norm(g[..., 2])),
                            linewidth=0, antialiased=False, shade=False)
    else:
        # the lattice is not a grid, so plot_surface does not apply: one polygon per sub-triangle,
        # coloured by its mean w, as plot_surface colours the grid's cells
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        local = reference_cells(el, points)[1]
        tris = r[:, local].reshape(-1, 3, 3)  # (n_el · n_cells, 3 vertices, xyz)
        ax.add_collection3d(Poly3DCollection(tris, facecolors=plt.cm.viridis(norm(tris[..., 2].mean(axis=1))),
                                             linewidths=0, antialiased=False))
        pts = r.reshape(-1, 3)
        ax.auto_scale_xyz(pts[:, 0], pts[:, 1], pts[:, 2])  # a collection does not rescale the axes
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title + (f" (displacements × {scale:g})" if scale != 1.0 else ""))
    return _save(fig, path)
