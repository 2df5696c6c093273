"""Joints, drivers and rigid attachments: markers on bodies and the generated constraints on them.

A *body* here is a RigidBody, an ANCF node index (its r and slopes move with it) or ``None`` for
the ground. Every helper places its markers from points and axes given in space at the
reference configuration and adds one ConstraintInstance (runtime/multibody/bodies.py); the
constraint kinds are the generated ones (``ancfgen show revolute_3d``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ..errors import ModelError
from ..system.validate import show
from .bodies import FRAME, ConstraintInstance, Marker, RigidBody, add_constraint

if TYPE_CHECKING:
    from ..model.model import Model



def _vec(model: "Model", what: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float) if not isinstance(v, (str, dict)) else None
    if a is None or a.shape != (model.m,) or not np.all(np.isfinite(a)):
        raise ModelError(f"{what} {show(v)} must be {model.m} finite numbers")
    return a


def _check_body(model: "Model", body) -> None:
    if body is None:
        return
    if isinstance(body, RigidBody):
        if all(b is not body for b in model.rigid_bodies):
            raise ModelError("that rigid body does not belong to this model")
        return
    model._check_node(body)


def point(model: "Model", body, where) -> Marker:
    """The marker of the body's material point that is at ``where`` (in space) at the reference."""
    _check_body(model, body)
    x = _vec(model, "point", where)
    if body is None:
        return Marker([], x.copy(), "point", f"ground point {show(x.tolist())}")
    if isinstance(body, RigidBody):
        xi = body.local(x)
        terms = [(body.node, "r", 1.0)] + [(body.node, FRAME[i], float(xi[i])) for i in range(model.m)
                                           if abs(xi[i]) > 0]
        return Marker(terms, np.zeros(model.m), "point", f"{body.name or 'body'} point {show(x.tolist())}")
    r = model.node_vectors[int(body)]["r"]
    if not np.allclose(r, x, rtol=0, atol=1e-12 * (1 + np.abs(x).max())):
        raise ModelError(f"node {body} is at {show(r.tolist())}, not at {show(x.tolist())}: a joint on an ANCF node "
                         "acts at the node (use element_point for a point inside an element)")
    return Marker([(int(body), "r", 1.0)], np.zeros(model.m), "point", f"node {body}")


def axis(model: "Model", body, direction) -> Marker:
    """The marker of a body-fixed unit direction (given in space at the reference): Σ d_i e_i on a
    rigid body, the (normalised) slope on an ANCF node along which it lies, constant on the ground."""
    _check_body(model, body)
    d = _vec(model, "direction", direction)
    n = float(np.linalg.norm(d))
    if n == 0:
        raise ModelError("a joint axis must be a non-zero direction")
    d = d / n
    if body is None:
        return Marker([], d, "direction", f"ground axis {show(d.tolist())}")
    if isinstance(body, RigidBody):
        c = body.frame0.T @ d
        return Marker([(body.node, FRAME[i], float(c[i])) for i in range(model.m) if abs(c[i]) > 0],
                      np.zeros(model.m), "direction", f"{body.name or 'body'} axis {show(d.tolist())}")
    node = int(body)
    vecs = model.node_vectors[node]
    for v in ("r_x", "r_y", "r_z", "d", "r_n"):
        if v in vecs:
            s = vecs[v]
            ns = float(np.linalg.norm(s))
            if ns > 0 and np.allclose(s / ns, d, atol=1e-12):
                return Marker([(node, v, 1.0 / ns)], np.zeros(model.m), "direction", f"node {node} {v}")
    raise ModelError(f"node {node} has no slope along {show(d.tolist())} (it has {sorted(vecs)}); an axis on an ANCF "
                     "node is one of its slope vectors")


def element_point(model: "Model", element_set, e: int, xi: Sequence[float]) -> Marker:
    """The material point ξ (reference coordinates of the element, e.g. ξ ∈ [0, 1] along a beam)
    of element ``e``: p = S(ξ) q_e, linear in the element's coordinates."""
    idx = model._set_index(element_set, "element_point")
    es = model.element_sets[idx]
    if not 0 <= int(e) < es.n:
        raise ModelError(f"element {e} does not exist (the set has {es.n})")
    el = es.element
    x = np.atleast_2d(np.asarray(xi, dtype=float))
    if x.shape != (1, el.dim):
        raise ModelError(f"{el.name}: a material point has {el.dim} reference coordinate(s), got {show(xi)}")
    s = el.shape(x, es.par[int(e)]).reshape(-1)  # one value per scalar shape function
    terms = []
    conn = es.connectivity[int(e)]
    k = 0
    for ln, vecs in enumerate(el.node_dofs):
        for v in vecs:
            if abs(s[k]) > 0:
                terms.append((int(conn[ln]), v, float(s[k])))
            k += 1
    return Marker(terms, np.zeros(model.m), "point", f"{el.name} element {e} at ξ = {show(x.ravel().tolist())}")


def _angle_drive(theta: Callable[[float], float]) -> Callable[[float], dict]:
    def drive(t: float) -> dict:
        th = theta(t)
        return {"c": math.cos(th), "s": math.sin(th)}

    return drive


def _check_smooth(f: Callable[[float], float], what: str, t_probe=(0.0, 0.25, 0.5, 1.0, 2.0)) -> None:
    """A driver must be differentiable: at each probe time the jump between the forward and the
    backward difference quotient must shrink with the step (as f''·h does), not stay (a kink)."""
    for t in t_probe:
        jumps = []
        for h in (1e-4, 1e-5):
            try:
                a, b, c = (float(f(t + k * h)) for k in (-1, 0, 1))
            except Exception as exc:
                raise ModelError(f"{what}: f(t) raised {type(exc).__name__} near t = {t}: {exc}") from None
            if not all(map(math.isfinite, (a, b, c))):
                raise ModelError(f"{what}: f(t) is not finite near t = {t}")
            jumps.append((abs((c - b) / h - (b - a) / h), (c - a) / (2 * h)))
        (j1, d1), (j2, _) = jumps
        if j2 > 0.5 * j1 and j2 > 1e-6 * (1 + abs(d1)):
            raise ModelError(f"{what}: f(t) is not differentiable near t = {t} (its slope jumps by {j2:.3g}); an "
                             "index-3 driver needs a smooth f, e.g. a ramp such as a smoothstep")


# ---------------------------------------------------------------------- the joint library
def revolute(model: "Model", a, b, where, axis_dir=(0.0, 0.0, 1.0), name: str = "") -> ConstraintInstance:
    """A revolute joint at ``where`` between bodies a and b (a rigid body, an ANCF node or None for
    the ground). In the plane: the points coincide. In space: the points coincide and the axis
    fixed in ``a`` stays normal to two directions of ``b`` normal to it."""
    if model.m == 2:
        return add_constraint(model, "coincide_2d", [point(model, a, where), point(model, b, where)], name=name or "revolute")
    z = _vec(model, "axis", axis_dir)
    z = z / np.linalg.norm(z)
    b1 = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(z, b1)
    return add_constraint(model, "revolute_3d", [point(model, a, where), point(model, b, where), axis(model, a, z),
                                      axis(model, b, b1), axis(model, b, b2)], name=name or "revolute")


def spherical(model: "Model", a, b, where, name: str = "") -> ConstraintInstance:
    """A spherical (ball) joint at ``where`` (in the plane: a revolute joint)."""
    return add_constraint(model, f"coincide_{model.m}d", [point(model, a, where), point(model, b, where)], name=name or "spherical")


def prismatic(model: "Model", a, b, where, direction, name: str = "") -> ConstraintInstance:
    """A prismatic joint: body b slides along ``direction`` (fixed in a) through ``where``; no
    relative rotation."""
    d = _vec(model, "direction", direction)
    d = d / np.linalg.norm(d)
    if model.m == 2:
        return add_constraint(model, "prismatic_2d", [point(model, a, where), axis(model, a, d), point(model, b, where),
                                           axis(model, b, d)], name=name or "prismatic")
    n1 = np.cross(d, [1.0, 0, 0] if abs(d[0]) < 0.9 else [0, 1.0, 0])
    n1 /= np.linalg.norm(n1)
    n2 = np.cross(d, n1)
    return add_constraint(model, "prismatic_3d", [point(model, a, where), axis(model, a, d), axis(model, a, n1), axis(model, a, n2),
                                       point(model, b, where), axis(model, b, n1), axis(model, b, n2)],
               name=name or "prismatic")


def distance(model: "Model", a, pa, b, pb, name: str = "") -> ConstraintInstance:
    """A massless rod: |p_a − p_b| stays at its reference value."""
    ma, mb = point(model, a, pa), point(model, b, pb)
    d = float(np.linalg.norm(_vec(model, "point", pa) - _vec(model, "point", pb)))
    if d == 0:
        raise ModelError("a distance constraint needs two different points")
    return add_constraint(model, f"distance_{model.m}d", [ma, mb], {"d": d}, name=name or "distance")


def weld(model: "Model", node: int, body, name: str = "") -> list[ConstraintInstance]:
    """Attach an ANCF node rigidly to a body: its r to the body point there, and each of its slopes
    to the body-fixed vector it equals at the reference (so the slope keeps its length and turns with
    the body)."""
    node = model._check_node(node)
    vecs = model.node_vectors[node]
    out = [add_constraint(model, f"coincide_{model.m}d", [Marker([(node, "r", 1.0)], np.zeros(model.m)), point(model, body, vecs["r"])],
               name=name or f"weld node {node}")]
    for v in sorted(vecs):
        if v == "r":
            continue
        s = vecs[v]
        n = float(np.linalg.norm(s))
        if n == 0:
            continue
        am = axis(model, body, s)
        am.terms = [(nd, vv, c * n) for nd, vv, c in am.terms]
        am.w0 = am.w0 * n
        out.append(add_constraint(model, f"coincide_{model.m}d", [Marker([(node, v, 1.0)], np.zeros(model.m), "direction"), am],
                       name=f"{name or f'weld node {node}'} {v}"))
    return out


def clamp_to(model: "Model", node: int, body, name: str = "") -> list[ConstraintInstance]:
    """Clamp a planar ANCF node to a body: its r to the body point there and its slope r_x parallel
    to the body-fixed direction it has at the reference (free to stretch: the node turns with the
    body, as Exudyn's GenericJoint on a cable node does; ``weld`` also holds the slope's length)."""
    if model.m != 2:
        raise ModelError("clamp_to is planar; in space use weld")
    node = model._check_node(node, "r_x")
    vecs = model.node_vectors[node]
    nm = name or f"clamp node {node}"
    return [add_constraint(model, "coincide_2d", [Marker([(node, "r", 1.0)], np.zeros(2)), point(model, body, vecs["r"])],
                           name=nm),
            add_constraint(model, "parallel_2d", [Marker([(node, "r_x", 1.0)], np.zeros(2), "direction"),
                                                  axis(model, body, vecs["r_x"])], name=f"{nm} slope")]


def drive_angle(model: "Model", body: RigidBody, theta: Callable[[float], float], name: str = "") -> ConstraintInstance:
    """Prescribe a planar body's rotation θ(t) from its reference orientation (radians)."""
    if model.m != 2 or not isinstance(body, RigidBody):
        raise ModelError("drive_angle prescribes the rotation of a planar rigid body")
    if not callable(theta):
        raise ModelError(f"the driven angle {show(theta)} must be a callable θ(t)")
    _check_smooth(theta, name or "drive_angle")
    th0 = math.atan2(body.frame0[1, 0], body.frame0[0, 0])
    e = Marker([(body.node, "r_x", 1.0)], np.zeros(2), "direction", f"{body.name or 'body'} axis e1")
    return add_constraint(model, "angle_driver_2d", [e], drive=_angle_drive(lambda t: th0 + float(theta(t))),
               name=name or "drive angle")


def drive_position(model: "Model", body, where, direction, s: Callable[[float], float], name: str = "") -> ConstraintInstance:
    """Prescribe the displacement s(t) of a body point along a fixed direction from its reference."""
    d = _vec(model, "direction", direction)
    d = d / np.linalg.norm(d)
    if not callable(s):
        raise ModelError(f"the driven position {show(s)} must be a callable s(t)")
    _check_smooth(s, name or "drive_position")
    mk = point(model, body, where)
    s0 = float(d @ _vec(model, "point", where))
    names = [f"n{c}" for c in "xyz"[:model.m]]
    return add_constraint(model, f"position_driver_{model.m}d", [mk], dict(zip(names, map(float, d))),
               drive=lambda t: {"s": s0 + float(s(t))}, name=name or "drive position")
