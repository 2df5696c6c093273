"""Multibody modelling: rigid bodies in natural coordinates, markers, joints, drivers, loads in time.

A rigid body is a node carrying its centre of mass r and its body frame e_1 … e_m as the vectors
r_x, r_y (, r_z) — a fully parameterised ANCF node whose Green strain is held at zero by the
generated ``rigid_frame_{m}d`` constraint. Every point of the body, p = r + Σ ξ_i e_i, is linear in
these coordinates, so the mass matrix is constant,

    M = diag(m I, E ⊗ I),   E_ij = ∫ ρ ξ_i ξ_j dV = ½ tr(J) δ_ij − J_ij   (J the inertia tensor),

there are no gyroscopic or centrifugal terms, and joints between rigid bodies and ANCF nodes are
polynomials of low degree in q (most are linear). A *marker* is such a linear map w = C q + w0: a
body point or axis, an ANCF node's vector, a material point of an element, or a point in space.
A constraint (runtime/kernels/constraint.py, generated like an element) acts on markers
(runtime/multibody/joints.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ..errors import ModelError
from ..model.model import _floats
from ..system.validate import show

if TYPE_CHECKING:
    from ..model.model import Model

FRAME = ("r_x", "r_y", "r_z")


@dataclass(eq=False)
class RigidBody:
    """A rigid body: its node (r = centre of mass, r_x, r_y[, r_z] = body axes), mass and the
    second-moment (Euler) tensor E about the centre of mass in body axes."""

    node: int
    mass: float
    E: np.ndarray
    r0: np.ndarray
    frame0: np.ndarray  # columns: the body axes at the reference
    name: str = ""

    @property
    def m(self) -> int:
        return self.r0.size

    def local(self, point) -> np.ndarray:
        """Body coordinates ξ of a point given in space at the reference configuration."""
        return self.frame0.T @ (np.asarray(point, float) - self.r0)


@dataclass(eq=False)
class Marker:
    """w = Σ_k coef_k · q[node_k, vector_k] + w0 (m components each)."""

    terms: list[tuple[int, str, float]]
    w0: np.ndarray
    kind: str = "point"
    what: str = ""

    def reference(self, node_vectors) -> np.ndarray:
        return self.w0 + sum((c * node_vectors[n][v] for n, v, c in self.terms), np.zeros_like(self.w0))


@dataclass(eq=False)
class ConstraintInstance:
    """One joint or driver: a generated constraint kind on markers, its parameters and drives."""

    kind: str
    markers: list[Marker]
    params: dict[str, float]
    drive: Callable[[float], dict[str, float]] | None
    name: str
    slide: "Slide | None" = None  # a sliding joint's arc coordinate (joints.slide_along)


@dataclass(eq=False)
class Slide:
    """The arc coordinate s of a sliding joint: the first component of ``node``'s r (the others
    fixed at 0), massless, along a chain of elements; element k spans s ∈ [d_k, d_k + L_k] between
    its nodes ``nodes[k]``, and the joint starts on element ``start`` (runtime/multibody/joints.py)."""

    node: int
    element_set: int
    elements: list[int]
    nodes: list[tuple[int, int]]
    L: list[float]
    d: list[float]
    start: int

    @property
    def element(self) -> int:
        """The element the joint starts on."""
        return self.elements[self.start]


@dataclass(eq=False)
class TimeLoad:
    """A load F(q, t) = a(t) Q(q): a dead nodal vector (``vector`` over the coordinates) or a torque
    on a rigid body (space- or body-fixed); ``amplitude`` is a callable of time (or of the load
    factor in statics) or a table (t_k, a_k) interpolated linearly."""

    amplitude: Callable[[float], float]
    terms: list[tuple[int, str, np.ndarray]] = field(default_factory=list)  # dead: (node, vector, force)
    torque: tuple[RigidBody, np.ndarray, bool] | None = None  # (body, τ, body_fixed)
    name: str = ""


def amplitude_function(a) -> Callable[[float], float]:
    """A callable of t from a callable, a constant or a table ((t_0, a_0), (t_1, a_1), …)."""
    if a is None:
        return lambda t: 1.0
    if callable(a):
        return a
    try:
        tab = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"amplitude {show(a)} must be a callable of t, a number or a table of (t, a) rows") from None
    if tab.ndim == 0:
        v = float(tab)
        return lambda t: v
    if tab.ndim != 2 or tab.shape[1] != 2 or tab.shape[0] < 2 or not np.all(np.diff(tab[:, 0]) > 0):
        raise ModelError(f"amplitude table {show(a)} must be ≥ 2 rows (t, a) with increasing t")
    if not np.all(np.isfinite(tab)):
        raise ModelError(f"amplitude table {show(a)} is not finite")
    ts, vs = tab[:, 0].copy(), tab[:, 1].copy()
    return lambda t: float(np.interp(t, ts, vs))


def euler_tensor(m: int, inertia) -> np.ndarray:
    """E = ½ tr(J) 1 − J from the inertia J about the centre of mass (3-D: a 3 × 3 tensor or its
    principal values; 2-D: the polar moment J, split E = diag(J/2, J/2): on the orthonormal frame
    only E_xx + E_yy = J enters the kinetic energy)."""
    J = np.asarray(inertia, dtype=float)
    if m == 2:
        if J.size != 1 or not math.isfinite(float(J)) or float(J) <= 0:
            raise ModelError(f"a planar rigid body's inertia {show(inertia)} must be one positive number "
                             "(the polar moment about the centre of mass, kg m²)")
        return np.eye(2) * float(J) / 2
    if J.shape == (3,):
        J = np.diag(J)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise ModelError(f"a rigid body's inertia {show(inertia)} must be a 3 × 3 tensor or 3 principal moments")
    if not np.allclose(J, J.T, rtol=1e-12, atol=1e-14 * np.abs(J).max()):
        raise ModelError(f"the inertia tensor {show(J.tolist())} is not symmetric")
    E = 0.5 * np.trace(J) * np.eye(3) - J
    ev = np.linalg.eigvalsh(E)
    if ev.min() <= 1e-14 * max(ev.max(), 1e-300):
        pj = np.linalg.eigvalsh(J)
        raise ModelError(f"the inertia tensor (principal moments {show(pj.tolist())}) is not that of a body: the "
                         "moments must be positive and each at most the sum of the other two (J1 + J2 ≥ J3); the "
                         "mass matrix would not be positive definite")
    return E


def _frame(m: int, frame) -> np.ndarray:
    F = np.eye(m) if frame is None else np.asarray(frame, dtype=float)
    if m == 2 and F.shape == ():
        c, s = math.cos(float(F)), math.sin(float(F))
        F = np.array([[c, -s], [s, c]])
    if F.shape != (m, m) or not np.all(np.isfinite(F)):
        raise ModelError(f"body frame {show(frame)} must be an angle (planar) or an {m} × {m} matrix whose columns "
                         "are the body axes")
    if not np.allclose(F.T @ F, np.eye(m), atol=1e-12) or np.linalg.det(F) < 0:
        raise ModelError(f"body frame {show(F.tolist())} must be a rotation (orthonormal columns, det +1)")
    return F


def add_rigid_body(model, mass: float, inertia, r: Sequence[float], frame=None, name: str = "") -> RigidBody:
    """A rigid body with its centre of mass at ``r`` (reference), ``inertia`` about it (planar: the
    polar moment; spatial: a 3 × 3 tensor in body axes or its principal moments) and its body axes
    ``frame`` (an angle in the plane or a rotation matrix; default: the global axes). Its
    coordinates are natural coordinates: r and the axes as the node vectors r_x, r_y(, r_z), kept
    orthonormal by a generated ``rigid_frame`` constraint."""
    if isinstance(mass, bool) or not isinstance(mass, (int, float, np.floating)) or not (math.isfinite(mass) and mass > 0):
        raise ModelError(f"rigid body mass {show(mass)} must be a positive number")
    E = euler_tensor(model.m, inertia)
    F = _frame(model.m, frame)
    node = model.add_node(r=r, **{FRAME[i]: F[:, i] for i in range(model.m)})
    body = RigidBody(node, float(mass), E, model.node_vectors[node]["r"].copy(), F,
                     name or f"body {len(model.rigid_bodies)}")
    model.rigid_bodies.append(body)
    add_constraint(model, f"rigid_frame_{model.m}d",
        [Marker([(node, FRAME[i], 1.0)], np.zeros(model.m), "direction") for i in range(model.m)],
        name=f"{body.name} frame")
    return body


def add_time_load(model, node: int, force: Sequence[float], amplitude=None, vector: str = "r", name: str = "") -> TimeLoad:
    """A load a(t)·F on a node's vector (a rigid body's centre of mass: ``body.node``); ``amplitude``
    is a callable of time (of the load factor in statics), a number or a table of (t, a) rows,
    evaluated once per time step, in Python."""
    node = model._check_node(node, vector)
    f = _floats("load", force)
    if f.shape != (model.m,) or not np.all(np.isfinite(f)):
        raise ModelError(f"load {show(force)} must be {model.m} finite components")
    load = TimeLoad(amplitude_function(amplitude), [(node, vector, f)], name=name or f"load {len(model.time_loads)}")
    model.time_loads.append(load)
    return load


def add_body_torque(model, body: RigidBody, torque, amplitude=None, body_fixed: bool = False, name: str = "") -> TimeLoad:
    """A torque a(t)·τ on a rigid body (planar: a number; spatial: 3 components in space, or in body
    axes with ``body_fixed``): the generalised forces Q_{e_i} = ½ τ × e_i, exact on the orthonormal
    frame, with their tangent."""
    if not isinstance(body, RigidBody) or all(b is not body for b in model.rigid_bodies):
        raise ModelError("add_body_torque takes a rigid body of this model")
    tau = _floats("torque", torque)
    if not ((model.m == 2 and tau.size == 1) or (model.m == 3 and tau.shape == (3,))) or not np.all(np.isfinite(tau)):
        raise ModelError(f"torque {show(torque)} must be {'one number' if model.m == 2 else '3 components'}")
    load = TimeLoad(amplitude_function(amplitude), torque=(body, tau.reshape(-1), bool(body_fixed)),
                    name=name or f"torque {len(model.time_loads)}")
    model.time_loads.append(load)
    return load


def add_constraint(model: "Model", kind: str, markers: Sequence[Marker], params: dict | None = None,
        drive: Callable[[float], dict] | None = None, name: str = "") -> ConstraintInstance:
    """Add a constraint of a generated kind on markers; the kind's manifest says what it takes."""
    from ..kernels.constraint import load_constraint
    k = load_constraint(kind)
    if k.m != model.m:
        raise ModelError(f"constraint {kind} is for m = {k.m}, the model has m = {model.m}")
    if len(markers) != len(k.markers) or not all(isinstance(mk, Marker) for mk in markers):
        raise ModelError(f"constraint {kind} takes {len(k.markers)} markers ({', '.join(x['name'] for x in k.markers)}), "
                         f"got {len(markers)}")
    params = dict(params or {})
    fixed = [p for p in k.params if p not in k.drive]
    missing = [p for p in fixed if p not in params]
    unknown = sorted(set(params) - set(k.params))
    if missing or unknown:
        raise ModelError(f"constraint {kind}: parameters {fixed} expected, got {sorted(params)}")
    for p, v in params.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ModelError(f"constraint {kind}: parameter {p} = {show(v)} must be a finite number")
    if k.drive and drive is None:
        raise ModelError(f"constraint {kind} is driven ({', '.join(k.drive)}): give drive=f(t)")
    inst = ConstraintInstance(kind, list(markers), {p: float(v) for p, v in params.items()}, drive,
                              name or f"{kind} {len(model.constraints)}")
    if drive is not None:
        _check_drive(inst, k.drive)
    model.constraints.append(inst)
    return inst


def _check_drive(inst: ConstraintInstance, names) -> None:
    """The driver is evaluated at a few times: it must return the driven parameters, finite, and be
    smooth enough for an index-3 integrator (no jump between nearby times)."""
    for t in (0.0, 1e-3, 0.5, 1.0):
        try:
            v = inst.drive(t)
        except Exception as exc:
            raise ModelError(f"{inst.name}: the driver raised {type(exc).__name__} at t = {t}: {exc}") from None
        if not isinstance(v, dict) or set(v) != set(names) or not all(math.isfinite(float(v[n])) for n in names):
            raise ModelError(f"{inst.name}: the driver must return {{{', '.join(names)}}} as finite numbers, "
                             f"got {show(v)} at t = {t}")
