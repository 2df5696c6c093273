"""Plots with matplotlib (an optional dependency: ``pip install ancfgen[plot]``).

Every function writes ``path`` and returns it, or, with ``path=None``, returns the figure (a
notebook shows it).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import AncfgenError, ModelError
from . import paths
from .animate import animate  # noqa: F401  (plot.animate: runtime/output/animate.py)
from .figure import _plt, nice_scale  # noqa: F401  (plot.nice_scale: part of the module's interface)
from .sampling import beam_polyline, structural_dim


def deformed_shapes(system, states: Sequence[np.ndarray], labels: Sequence[str], path: str | Path | None,
                    title: str = "", reference: bool = True, axes=(0, 1)):
    """Centre lines of the beam sets for several states (projected on two axes for 3D); plate sets
    are left out (``plate_surface`` or ``vtk.write_vtu`` show them)."""
    beams = [k for k, s in enumerate(system.sets) if structural_dim(s.el) == 1]
    if not beams:
        raise ModelError("deformed_shapes draws beam centre lines and the system has no beam set; "
                         "use plot.plate_surface or vtk.write_vtu for plates")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if reference:
        for k in beams:
            r = beam_polyline(system, system.q0, set_index=k)
            # "undeformed", not "reference": in the demo table a reference is the independent solution
            ax.plot(r[:, axes[0]], r[:, axes[1]], "k--", lw=0.8, label="undeformed" if k == beams[0] else None)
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


def time_history(t: np.ndarray, series: dict[str, np.ndarray], path: str | Path | None, title: str = "",
                 ylabel: str = ""):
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


def energy_series(result) -> dict[str, np.ndarray]:
    """The curves of a DynamicResult's energy balance, by label: kinetic, strain, the potentials of
    gravity and of the other dead loads (each where it is not zero throughout), the total
    (``result.total_energy``: what the scheme conserves) and, with non-conservative forces, their
    work and the total less it."""
    out = {"kinetic": result.kinetic, "strain": result.strain}
    if np.any(result.gravity != result.gravity[:1]):
        out["gravity potential"] = result.gravity
    if result.loads is not None and np.any(result.loads != result.loads[:1]):
        out["dead-load potential −q·F"] = result.loads
    out["total (conserved)" if result.work is None else "total"] = result.total_energy
    if result.work is not None:
        out["non-conservative work"] = result.work
        out["total − work (conserved)"] = result.total_energy - result.work
    return out


def energies(result, path: str | Path | None, title: str = "energies"):
    """The energy balance of a DynamicResult (``energy_series``)."""
    return time_history(result.t, energy_series(result), path, title, "energy [J]")


def mode_shapes(system, modes, path: str | Path | None, n: int = 4, component: int = 1, title: str = "mode shapes"):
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


def xy(xs: np.ndarray, ys: dict[str, np.ndarray], path: str | Path | None, xlabel: str, ylabel: str, title: str = "",
       loglog: bool = False, markers: bool = True, slopes: Sequence[float] = ()):
    """Curves y(x). ``loglog``: logarithmic axes with the data's x values as the x tick labels
    (matplotlib's minor labels run together on axes spanning less than a decade), and for each
    order p in ``slopes`` a dashed guide ∝ x^p through the first curve's last point, drawn behind
    the data so it hides nothing."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for lab, y in ys.items():
        ax.plot(xs, y, "o-" if markers else "-", label=lab, zorder=3)
    if loglog:
        from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator
        ax.set_xscale("log")
        ax.set_yscale("log")
        xs_arr = np.asarray(xs, dtype=float)
        ax.xaxis.set_major_locator(FixedLocator(xs_arr))
        ax.xaxis.set_major_formatter(plt.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_minor_formatter(NullFormatter())
        if slopes and ys:
            y0 = np.asarray(next(iter(ys.values())), dtype=float)
            for p in slopes:
                # offset below the data (× 0.5): parallel when the rate is p, and never on top of it
                guide = 0.5 * y0[-1] * (xs_arr / xs_arr[-1]) ** p
                ax.plot(xs_arr, guide, ls=(0, (4, 3)), color="0.55", lw=0.9, zorder=1, label=f"slope {p:g}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def load_displacement(result, displacements: dict[str, np.ndarray], path: str | Path | None, load: float = 1.0,
                      reference: tuple[np.ndarray, np.ndarray] | None = None, xlabel: str = "displacement",
                      ylabel: str = "load", title: str = ""):
    """The load–displacement path of an arc-length solve (``solve_continuation``): load·λ against each
    displacement series (one per label, one value per path point), its limit points marked, and an optional
    ``reference`` curve (u, P) — a closed form, a published path — drawn behind as a line."""
    lam = np.asarray(result.load_factors, float) * load
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    if reference is not None:
        ax.plot(reference[0], reference[1], "-", color="0.6", lw=2.0, label="reference", zorder=1)
    turns = list(getattr(result, "limit_points", []))
    for lab, u in displacements.items():
        u = np.asarray(u, float)
        if u.shape != lam.shape:
            raise ModelError(f"load_displacement: {lab!r} has {u.size} values, the path {lam.size} points")
        ax.plot(u, lam, "o-", ms=2.5, lw=1.0, label=lab, zorder=3)
        if turns:
            ax.plot(u[turns], lam[turns], "kx", ms=7, zorder=4)
    ax.axhline(0.0, color="0.3", lw=0.5)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title or ("limit points marked ×" if turns else ""))
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def reactions(t: np.ndarray, series: dict[str, dict[str, np.ndarray]], path: str | Path | None):
    """One panel per joint, its multipliers λ against time (``MultibodyOutput.plot_reactions``)."""
    plt = _plt()
    fig, axes = plt.subplots(max(len(series), 1), 1, figsize=(7, 1.8 * max(len(series), 1) + 0.6), sharex=True,
                             squeeze=False)
    for ax, (name, curves) in zip(axes[:, 0], series.items()):
        for label, y in curves.items():
            ax.plot(t, y, label=label)
        ax.set_ylabel("λ")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("t (s)")
    return _save(fig, path)


def _save(fig, path):
    """Write the figure and close it; with ``path=None`` return the figure (Jupyter shows it)."""
    if path is None:
        fig.tight_layout()
        return fig
    import matplotlib.pyplot as plt
    try:
        path = paths.target(path, "plot", {f".{k}" for k in fig.canvas.get_supported_filetypes()})
        fig.tight_layout()
        with paths.writing(path, "plot"):
            fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)
    return path


def plate_surface(system, q: np.ndarray, path: str | Path | None, title: str = "", set_index: int = 0,
                  points: int = 5, scale: float = 1.0, field: str | None = None):
    """The deformed mid-surface of a plate set in 3D (displacements × ``scale``, rounded by
    ``nice_scale`` and stated in the title), coloured by the true (unscaled) deflection w with a
    colour bar. Rectangles (and the shells' plate bodies, drawn by their mid-surface z = 0) are drawn as a
    ``points`` × ``points`` grid per element, triangles as their subdivided reference triangle
    (``post.reference_cells``). ``field``: colour by a strain or stress field instead (a name of
    ``fields.stress_fields``, e.g. "M_xx", "N_xy", "S_xx"), evaluated at the same points."""
    from .sampling import _set, centre_positions, centre_reference_points, reference_cells, reference_domain
    el = _set(system, q, set_index)[0].el
    if structural_dim(el) != 2:
        raise ModelError(f"set {set_index} ({el.name}) is not a plate set; plot beams with deformed_shapes")
    plt = _plt()
    scale = nice_scale(scale) if scale != 1.0 else 1.0
    r = centre_positions(system, q, points, set_index)
    r0 = centre_positions(system, system.q0, points, set_index)
    w_true = r[..., 2] - r0[..., 2]  # the colours show the true deflection, the shape the scaled one
    label = "deflection w [m] (true size)"
    if field is not None:
        from .fields import stress_fields
        values = stress_fields(system, q, centre_reference_points(el, points), set_index)
        if field not in values:
            raise ModelError(f"plate_surface: {el.name} has no field {field!r}; it has {', '.join(values)}")
        w_true, label = values[field], field
    r = r0 + scale * (r - r0)
    fig = plt.figure(figsize=(7.2, 4.8))
    ax = fig.add_subplot(projection="3d")
    wmin, wmax = float(w_true.min()), float(w_true.max())
    norm_w = plt.Normalize(wmin, wmax if wmax > wmin else wmin + 1e-30)

    if reference_domain(el) in ("rectangle", "platebody"):
        for e in range(r.shape[0]):
            g = r[e].reshape(points, points, 3)
            ax.plot_surface(g[..., 0], g[..., 1], g[..., 2], facecolors=plt.cm.viridis(norm_w(w_true[e].reshape(points, points))),
                            linewidth=0, antialiased=False, shade=False)
    else:
        # the lattice is not a grid, so plot_surface does not apply: one polygon per sub-triangle,
        # coloured by its mean w, as plot_surface colours the grid's cells
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        local = reference_cells(el, points)[1]
        tris = r[:, local].reshape(-1, 3, 3)  # (n_el · n_cells, 3 vertices, xyz)
        ax.add_collection3d(Poly3DCollection(tris, facecolors=plt.cm.viridis(norm_w(w_true[:, local].reshape(-1, 3).mean(axis=1))),
                                             linewidths=0, antialiased=False))
        pts = r.reshape(-1, 3)
        ax.auto_scale_xyz(pts[:, 0], pts[:, 1], pts[:, 2])  # a collection does not rescale the axes
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]" + (f" (w drawn × {scale:g})" if scale != 1.0 else ""), labelpad=12)
    ax.tick_params(axis="z", pad=6)
    sm = plt.cm.ScalarMappable(norm=norm_w, cmap=plt.cm.viridis)
    cb = fig.colorbar(sm, ax=ax, shrink=0.7, pad=0.12, label=label)
    cb.formatter.set_powerlimits((-2, 3))  # 1e-4 as "×10⁻⁴" once, not six zeros per tick
    cb.update_ticks()
    ax.set_title(title + (f"\n(displacements drawn × {scale:g})" if scale != 1.0 else ""))
    return _save(fig, path)


def static_result(system, result, path: str | Path | None = None, title: str = "", scale: float | None = None):
    """A StaticResult's state: beam centre lines with the undeformed shape, or the first plate set's
    surface (displacements magnified so the largest is 20 % of the plate's size, unless ``scale``)."""
    if any(structural_dim(s.el) == 1 for s in system.sets):
        return deformed_shapes(system, [result.q], [f"load factor {result.load_factor:g}"], path, title)
    from .sampling import centre_positions
    r = centre_positions(system, result.q, 3, 0)
    r0 = centre_positions(system, system.q0, 3, 0)
    size = float(np.ptp(r0.reshape(-1, 3)[:, :2], axis=0).max())
    umax = float(np.max(np.abs(r - r0)))
    if scale is None:
        scale = 0.2 * size / umax if umax > 0 else 1.0
    return plate_surface(system, result.q, path, title, scale=scale)


MAX_CURVES = 6  # outputs drawn by DynamicResult.plot() unless chosen


def chosen_outputs(result, outputs=None) -> list[int]:
    """Columns of ``result.outputs`` to draw: ``outputs`` as indices into ``output_labels`` or as
    labels, default the first ``MAX_CURVES``."""
    labels = result.output_labels
    if outputs is None:
        return list(range(min(MAX_CURVES, len(labels))))
    items = [outputs] if isinstance(outputs, (str, int, np.integer)) else list(outputs)
    cols = []
    for k in items:
        if isinstance(k, str):
            if k not in labels:
                raise ModelError(f"plot: no output labelled {k!r}; the recorded outputs are "
                                 f"{', '.join(labels[:8])}{' …' if len(labels) > 8 else ''}")
            cols.append(labels.index(k))
        elif isinstance(k, (int, np.integer)) and not isinstance(k, bool) and -len(labels) <= k < len(labels):
            cols.append(int(k) % len(labels))
        else:
            raise ModelError(f"plot: outputs={k!r} is not one of the {len(labels)} recorded outputs; give indices "
                             "into result.output_labels (0 … n − 1) or the labels themselves")
    return cols


def dynamic_result(result, path: str | Path | None = None, title: str = "", outputs=None):
    """A DynamicResult: the requested outputs (left; ``outputs`` chooses which, by index into
    ``output_labels`` or by label, default the first ``MAX_CURVES``, the panel's title says how many
    are left out) and the energy balance (right, ``energy_series``) against time."""
    cols = chosen_outputs(result, outputs)
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.0, 3.8))
    for k in cols:
        a1.plot(result.t, result.outputs[:, k], label=result.output_labels[k])
    a1.set_xlabel("t [s]")
    a1.set_ylabel("output (coordinate units: m for positions)")
    n = len(result.output_labels)
    if not n:
        a1.set_title("no outputs requested")
    elif len(cols) < n:
        a1.set_title(f"outputs: {len(cols)} of {n} shown ({n - len(cols)} left out; plot(outputs=[...]) chooses)",
                     fontsize=9)
    else:
        a1.set_title("outputs")
    if cols:
        a1.legend(fontsize=8)
    for lab, y in energy_series(result).items():
        a2.plot(result.t, y, label=lab, lw=2.0 if lab.endswith("(conserved)") else 1.2)
    a2.set_xlabel("t [s]")
    a2.set_ylabel("energy [J]")
    a2.set_title(f"energies (drift {result.energy_drift():.2g} J)" if result.t.size else "energies")
    a2.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(True, lw=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)

