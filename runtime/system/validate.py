"""Checks at the solver boundary: what users pass in is checked once, here, before any kernel or
the native engine sees it.

Every array that crosses into C must have the length the system expects, be float64 and
C-contiguous, and be finite; a wrong-length start vector used to make the native engine read past
its buffer, and a NaN only showed up later as "residual nan". The solvers (static, dynamic, the
native engine's entry points) call ``state_vector`` at their very top.
"""
from __future__ import annotations

import math
import os
import warnings
from typing import Any

import numpy as np

from ..errors import EnergyBalanceWarning, ModelError

__all__ = ["ENERGY_TOL", "SOLVE_BYTES_PER_COORDINATE", "BUILD_BYTES_PER_COORDINATE", "built", "fits_in_memory", "model_fits_in_memory", "solve_bytes", "coordinate_indices", "energy_balance", "show", "state_vector", "system_data"]

#: A dynamic run warns (EnergyBalanceWarning) when its total energy, including the work of dead
#: loads, departs from the initial value by more than this fraction of the largest energy of the
#: run (kinetic, strain or gravity potential). Generalized-α dissipates by design, but a
#: well-resolved run stays far below 5 %: the README cantilever with ρ∞ = 0.9 drifts 0.1 % at
#: h = 5 ms and 5 % at h = 0.5 s; the flexible pendulum with ρ∞ = 0.5 loses 76 % at h = 0.5 s.
ENERGY_TOL = 0.05

_SHOWN = 6  # offending coordinates named in a message before "…"

#: A serial solve's peak memory per coordinate of a plate or shell model (sparse pattern, CHOLMOD):
#: benchmarks/build_memory.py measured 8.6 kB at 50 700 and 9.1 kB at 199 692 coordinates of the
#: clamped bfs_plate (peak RSS of the static solve, build included). Below both, so that a model
#: refused by it surely does not fit; the factor grows like n log n, so larger meshes need more.
SOLVE_BYTES_PER_COORDINATE = 8.0e3
#: ... and as a function of n: the factor's fill of a 2-D mesh grows like n log n, so per coordinate
#: a + c log2 n, fitted below both measurements (7.9 kB at 50 700, 8.4 kB at 199 692; 10.2 kB at the
#: 700 × 700 bfs_plate's 5.9 M coordinates, ~60 GB, where 12.5 GB ran out).
SOLVE_BYTES_A, SOLVE_BYTES_C = 4.0e3, 0.25e3
#: Building a Model into a System, per coordinate (issue 27's notes: 0.23 kB of RSS per coordinate for
#: the BFS plates; a lower bound, so a refused build surely does not fit).
BUILD_BYTES_PER_COORDINATE = 0.2e3


SMALL_MODEL_BYTES = 64 << 20  # below this solve estimate (~7 000 coordinates) Model.build does not check


def solve_bytes(n: int) -> float:
    """A lower bound of a serial sparse solve's peak memory (bytes) for n coordinates."""
    return n * (SOLVE_BYTES_A + SOLVE_BYTES_C * math.log2(max(n, 2)))


def show(value: Any) -> str:
    """A value for an error message in plain Python notation: numbers as ``0.5``, arrays as
    ``[1.0, 2.0]`` (never ``np.float64(0.5)`` or ``array([...])``), long arrays shortened."""
    if isinstance(value, np.ndarray):
        if value.size > 8:
            head = ", ".join(show(v) for v in value.ravel()[:6].tolist())
            return f"[{head}, …] (shape {tuple(value.shape)})"
        return repr(value.tolist())
    if isinstance(value, np.generic):
        return repr(value.item())
    if isinstance(value, (list, tuple)):
        inner = ", ".join(show(v) for v in value[:8]) + (", …" if len(value) > 8 else "")
        return f"[{inner}]" if isinstance(value, list) else f"({inner}{',' if len(value) == 1 else ''})"
    text = repr(value)
    return text if len(text) <= 200 else text[:200] + "…"


def _names(system, idx: np.ndarray) -> str:
    labels = [system.label(int(g)) for g in idx[:_SHOWN]]
    return ", ".join(labels) + (f" and {idx.size - _SHOWN} more" if idx.size > _SHOWN else "")


def built(system, what: str = "the solvers and plots") -> None:
    """A ModelError unless ``system`` is a built System: an unbuilt Model (or anything else) passed to
    a solver or a plot used to end in "AttributeError: 'Model' object has no attribute 'sets'"."""
    if hasattr(system, "slot_of") and hasattr(system, "sets") and hasattr(system, "q0"):
        return
    if hasattr(system, "build") and hasattr(system, "node_vectors"):
        raise ModelError(f"{what}: give the built system, not the Model: system = model.build(), then pass system")
    raise ModelError(f"{what}: give the built system (system = model.build()), not {type(system).__name__} "
                     f"{show(system)}")


def no_such_coordinate(system, node: Any, vector: Any, component: Any) -> ModelError:
    """What is wrong with ``system.index(node, vector, component)``: the node, its vector (with the
    vectors it has, and the nearest name) or the component."""
    import difflib
    nodes = system.model.node_vectors
    if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < len(nodes):
        return ModelError(f"index: node {show(node)} is not a node of the model (nodes 0 … {len(nodes) - 1})")
    has = list(nodes[int(node)])
    if vector not in has:
        near = difflib.get_close_matches(str(vector), has, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        return ModelError(f"index: node {int(node)} has no vector {show(vector)}{hint}; it has "
                          f"{', '.join(map(repr, has))}")
    if isinstance(component, bool) or not isinstance(component, (int, np.integer)) or not 0 <= component < system.model.m:
        return ModelError(f"index: component {show(component)} of node {int(node)} {vector} must be an integer in "
                          f"0 … {system.model.m - 1} (x, y{', z' if system.model.m == 3 else ''})")
    return ModelError(f"index: node {int(node)} {vector}.{'xyz'[int(component)]} is not a coordinate of the built "
                      "system (was the model changed after build()?)")


def state_vector(system, x: Any, name: str) -> np.ndarray:
    """``x`` as a fresh C-contiguous float64 copy of length ``system.n``, or a ModelError naming
    what is wrong: its length, its type, or which coordinates (by ``system.label``) are not finite."""
    built(system)
    try:
        arr = np.asarray(x)
    except Exception as exc:  # ragged lists and the like
        raise ModelError(f"{name} cannot be read as an array of {system.n} numbers: {exc}") from None
    if arr.dtype.kind not in "fiub":
        raise ModelError(f"{name} must be real numbers (dtype float64), got dtype {arr.dtype}")
    if arr.dtype.kind == "b":
        raise ModelError(f"{name} must be real numbers (dtype float64), got booleans")
    if arr.ndim != 1 or arr.shape[0] != system.n:
        raise ModelError(f"{name} has shape {tuple(arr.shape)}, expected ({system.n},): one entry per coordinate "
                         "of the built system (all coordinates, fixed ones included; start from system.q0)")
    out = np.array(arr, dtype=np.float64, order="C", copy=True)
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        raise ModelError(f"{name} is not finite at {bad.size} coordinate(s): {_names(system, bad)} "
                         f"(value {show(out[bad[0]])} at {system.label(int(bad[0]))})")
    return out


def coordinate_indices(system, idx: Any, name: str) -> list[int]:
    """Global coordinate indices (e.g. ``integrate(outputs=...)``) as ints in [0, system.n), or a
    ModelError naming the first bad one."""
    built(system)
    try:
        items = list(idx)
    except TypeError:
        raise ModelError(f"{name} = {show(idx)} must be a list of coordinate indices "
                         "(e.g. [system.index(node, 'r', 1)])") from None
    out = []
    for k in items:
        if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)) or not 0 <= k < system.n:
            raise ModelError(f"{name}: {show(k)} is not a coordinate index in [0, {system.n}); "
                             "use system.index(node, vector, component)")
        out.append(int(k))
    return out


def system_data(system, e0: bool = True) -> None:
    """The built system's element parameters, reference measures and loads are finite (they may have
    been edited after ``build()``); a ModelError names the element set and entry if not. With
    ``e0=False`` the reference measures are checked only where already computed (a distributed
    engine computes and checks its own elements', runtime/engines/petsc/engine.py)."""
    built(system)
    if e0:  # a serial engine: the whole model in this process
        fits_in_memory(system)
    for k, s in enumerate(system.sets):
        arrays = [("parameters", s.par)]
        if e0 or s._e0 is not None:
            arrays.append(("reference measures e0", s.e0))
        for what, a in arrays:
            element_data(k, s, what, a)
    bad = np.flatnonzero(~np.isfinite(system.F_ext))
    if bad.size:
        raise ModelError(f"external loads are not finite at {_names(system, bad)}; check the model's loads")


def _sparse(el) -> bool:
    """Plates, shells and triangles: a sparse pattern (CHOLMOD or SuperLU); beams: a band."""
    domain = str(el.manifest["prototype"].get("domain", "")).strip().lower()
    return not (domain.startswith(("interval", "beambody")) or (not domain and el.dim == 1))


def fits_in_memory(system) -> None:
    """A ModelError before any pattern or factor is made when a serial solve of a plate or shell model
    surely needs more memory than is available (``SOLVE_BYTES_PER_COORDINATE``), saying what fits. A
    700 × 700 bfs_plate under ``ulimit -v 18G`` used to run for 173 s and 12.5 GB before CHOLMOD's
    analysis failed."""
    if not any(_sparse(s.el) for s in system.sets):
        return
    from ..linalg.cholmod import memory_available
    message = solve_memory_message(system.n, memory_available())
    if message:
        raise ModelError(message)


def solve_memory_message(n: int, have: int) -> str:
    """Why a serial sparse solve of n coordinates cannot fit in ``have`` bytes, and what fits ('' if it
    may fit or ``have`` is unknown)."""
    need = solve_bytes(n)
    if not have or need <= have:
        return ""
    lo, hi = 1, n  # the largest mesh whose estimate fits
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if solve_bytes(mid) <= have else (lo, mid - 1)
    return (f"this model has {n} coordinates: a serial solve of a plate or shell model needs at least about "
            f"{need / 2**30:.2f} GiB ({need / n / 1e3:.1f} kB per coordinate, growing like log n: "
            f"validate.solve_bytes) and {have / 2**30:.2f} GiB are available (free memory, ulimit -v, cgroup). "
            f"What fits: a mesh of at most about {lo} coordinates ({np.sqrt(lo / n):.2f} × the elements per side), "
            "or the PETSc engine with its ranks on several machines, each holding its share (engine='petsc' under "
            "mpiexec, docs/parallel.md); modified Newton keeps a factor too, so it fits no more")


def model_fits_in_memory(model, n: int) -> None:
    """Before ``Model.build``: a ModelError when building n coordinates surely needs more memory than
    is available, or (a single process) when the serial solve of a plate or shell model surely would,
    so that neither the build nor the solve runs for minutes first (a 700 × 700 bfs_plate built for
    41 s, then ran 173 s into an out-of-memory failure)."""
    if solve_bytes(n) <= SMALL_MODEL_BYTES:  # a small model: not worth the ~0.1 ms of asking the system
        return
    from ..linalg.cholmod import memory_available
    have = memory_available()
    if not have:
        return
    need = BUILD_BYTES_PER_COORDINATE * n
    if need > have:
        raise ModelError(
            f"this model has about {n} coordinates: building it needs at least about {need / 2**30:.2f} GiB "
            f"({BUILD_BYTES_PER_COORDINATE / 1e3:g} kB per coordinate) and {have / 2**30:.2f} GiB are available; "
            f"use a mesh of at most about {int(have / BUILD_BYTES_PER_COORDINATE)} coordinates")
    ranks = max(int(os.environ.get(k, "1") or 1) for k in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"))
    if ranks == 1 and any(_sparse(s.element) for s in model.element_sets):
        message = solve_memory_message(n, have)
        if message:
            raise ModelError(message + "; Model.build(check_memory=False) builds it anyway")


def element_data(k: int, s, what: str, a: np.ndarray, first: int = 0) -> None:
    """A ModelError naming the first non-finite entry of set k's per-element array ``a`` (its
    elements numbered from ``first``), if any."""
    finite = np.isfinite(a)
    if finite.all():  # the usual case, in two ufunc calls (part of every solve on a small model)
        return
    bad = np.argwhere(~finite)
    if bad.size:
        e, j = (int(v) for v in bad[0][:2]) if a.ndim == 2 else (int(bad[0][0]), 0)
        col = f" {s.el.params[j]}" if what == "parameters" and j < len(s.el.params) else ""
        raise ModelError(f"element set {k} ({s.el.name}): {what}{col} of element {first + e} is "
                         f"{show(a[e, j] if a.ndim == 2 else a[e])}, not finite; rebuild the model")


def _round_off_energy(system, result, q0, h: float) -> float:
    """The smallest energy a run's states resolve: coordinates of size |q| move by no less than
    ε|q| (ε = 64 machine epsilons), which costs ½ n max|K| (ε|q|)² of strain energy and, over a
    step h, ½ n max|M| (ε|q|/h)² of kinetic energy. Below it the energies are round-off (5e-60 J
    once drew the warning, with advice to reduce h); computed only when the warning would fire."""
    start = system.q0 if q0 is None else q0
    qs = float(max(np.max(np.abs(start)), np.max(np.abs(result.final.q)), 1e-300))
    try:
        k = float(abs(system.stiffness_matrix(start)).max())
        m = float(abs(system.M).max())
    except Exception:  # noqa: BLE001 — a diagnostic: without the matrices, warn as before
        return 0.0
    d = 64 * np.finfo(float).eps * qs
    return 0.5 * system.n * d * d * (k + m / (h * h))


def energy_balance(system, result, q0: np.ndarray | None, h: float, tol: float = ENERGY_TOL) -> None:
    """Warn (EnergyBalanceWarning) when a finished dynamic run violates the energy balance by more
    than ``tol`` of its largest energy; a sign of a far too large step, which Newton may still
    'converge' (``newton='full'`` with h = 0.5 on the README beam). The balance is the result's own,
    ``result.energy_balance()``: kinetic + strain + the potential of every dead load, less the
    work of non-conservative forces, the one the result's summary and plot show."""
    if result.total_energy.size < 2:
        return
    drift, scale = result.energy_drift(), result.energy_scale()
    if scale > 0.0 and drift > tol * scale and drift > _round_off_energy(system, result, q0, h):
        warnings.warn(EnergyBalanceWarning(
            f"the energy balance is violated by {drift:.3g} J, {100 * drift / scale:.3g} % of the run's largest energy "
            f"{scale:.3g} J (tolerance {100 * tol:g} %, validate.ENERGY_TOL): the time step h = {h:.3g} is probably too "
            "large for the motion; reduce h (and compare), or use rho_inf closer to 1 for less numerical damping"),
            stacklevel=3)
