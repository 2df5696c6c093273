"""Plots with matplotlib (an optional dependency: ``pip install ancfgen[plot]``)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import AncfgenError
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
    """Centre lines of beam sets for several states (projected on two axes for 3D)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if reference:
        for k in range(len(system.sets)):
            r = beam_polyline(system, system.q0, set_index=k)
            ax.plot(r[:, axes[0]], r[:, axes[1]], "k--", lw=0.8, label="reference" if k == 0 else None)
    for q, lab in zip(states, labels):
        for k in range(len(system.sets)):
            r = beam_polyline(system, q, set_index=k)
            ax.plot(r[:, axes[0]], r[:, axes[1]], lw=1.5, label=lab if k == 0 else None)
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
