"""The built-in constraints: joints, drivers and the rigid frame, each Φ(w, p) = 0 on markers.

Markers are points and directions linear in the coordinates (generator/constraint.py), so each
joint is written once for every pair of bodies: rigid bodies in natural coordinates, ANCF nodes,
material points of elements, or the ground. Translational equations are in metres; rotational
ones (products of unit directions) are dimensionless.
"""
from __future__ import annotations

import sympy as sp

from ancfgen.generator.constraint import ConstraintSpec, Marker

P, D, S = "point", "direction", "coordinate"


def _cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _dot(a, b):
    return (a.T * b)[0, 0]


def _coincide(m: int) -> ConstraintSpec:
    return ConstraintSpec(
        f"coincide_{m}d", m, [Marker("a", P, "on body A"), Marker("b", P, "on body B")],
        lambda w, p: list(w["a"] - w["b"]),
        description=f"two markers coincide (a − b = 0): {'revolute joint in the plane' if m == 2 else 'spherical joint'}, "
                    "a point held in space, or a node's vector tied to a rigid body",
        reference="Garcia de Jalon & Bayo, Kinematic and Dynamic Simulation of Multibody Systems (1994), ch. 2 "
                  "(natural coordinates)",
        equation_names=[f"a_{c} − b_{c}" for c in "xyz"[:m]])


def _frame(m: int) -> ConstraintSpec:
    names = [f"e{i + 1}" for i in range(m)]
    pairs = [(i, j) for i in range(m) for j in range(i, m)]

    def phi(w, p):
        # the Green strain of the frame held at zero: ½(e_i·e_j − δ_ij)
        return [(_dot(w[names[i]], w[names[j]]) - (1 if i == j else 0)) / (2 if i == j else 1) for i, j in pairs]

    return ConstraintSpec(
        f"rigid_frame_{m}d", m, [Marker(n, D, f"body axis {n}") for n in names], phi,
        description="orthonormal body frame of a rigid body in natural coordinates (its Green strain held at zero)",
        reference="Garcia de Jalon & Bayo (1994), ch. 2; the fully parameterised ANCF node with zero strain",
        equation_names=[f"½(e{i + 1}·e{j + 1} − 1)" if i == j else f"e{i + 1}·e{j + 1}" for i, j in pairs])


def _distance(m: int) -> ConstraintSpec:
    return ConstraintSpec(
        f"distance_{m}d", m, [Marker("a", P), Marker("b", P)],
        lambda w, p: [(_dot(w["a"] - w["b"], w["a"] - w["b"]) - p["d"] ** 2) / (2 * p["d"])],
        params=("d",), description="distance constraint |a − b| = d (written (|a − b|² − d²)/(2d), in metres)",
        reference="Garcia de Jalon & Bayo (1994), ch. 2", equation_names=["(|a − b|² − d²)/(2d)"])


def _position_driver(m: int) -> ConstraintSpec:
    ns = [f"n{c}" for c in "xyz"[:m]]
    return ConstraintSpec(
        f"position_driver_{m}d", m, [Marker("a", P)],
        lambda w, p: [sum((p[n] * w["a"][k] for k, n in enumerate(ns)), sp.S.Zero) - p["s"]],
        params=(*ns, "s"), drive=("s",),
        description="a prescribed position along a fixed unit direction n: n·a = s(t)",
        equation_names=["n·a − s(t)"])


ANGLE_DRIVER_2D = ConstraintSpec(
    "angle_driver_2d", 2, [Marker("e", D, "a unit direction of the body")],
    lambda w, p: [w["e"][1] * p["c"] - w["e"][0] * p["s"]],
    params=("c", "s"), drive=("c", "s"),
    description="a prescribed angle θ(t) of a body direction e: e × (cos θ, sin θ) = sin(θ_e − θ) = 0 "
                "(c = cos θ(t), s = sin θ(t); no wrap-around over many turns)",
    equation_names=["e_y cos θ − e_x sin θ"])

PRISMATIC_2D = ConstraintSpec(
    "prismatic_2d", 2, [Marker("a", P, "on body A"), Marker("t", D, "slide axis, fixed in A"),
                        Marker("b", P, "on body B"), Marker("u", D, "a direction of B, parallel to t")],
    lambda w, p: [_cross2(w["t"], w["b"] - w["a"]), _cross2(w["t"], w["u"])],
    description="prismatic joint in the plane: b slides along the axis t of body A, no relative rotation",
    reference="Garcia de Jalon & Bayo (1994), ch. 2",
    equation_names=["t × (b − a)", "t × u"])

PARALLEL_2D = ConstraintSpec(
    "parallel_2d", 2, [Marker("t", D, "a direction of A"), Marker("u", D, "a direction of B")],
    lambda w, p: [_cross2(w["t"], w["u"])],
    description="two directions stay parallel in the plane (t × u = 0): a slope that turns with a body but may "
                "stretch (an ANCF node clamped to a rigid body as Exudyn's GenericJoint does)",
    reference="Garcia de Jalon & Bayo (1994), ch. 2", equation_names=["t × u"])

REVOLUTE_3D = ConstraintSpec(
    "revolute_3d", 3, [Marker("a", P, "on body A"), Marker("b", P, "on body B"), Marker("z", D, "axis, fixed in A"),
                       Marker("b1", D, "in B, normal to the axis"), Marker("b2", D, "in B, normal to the axis and b1")],
    lambda w, p: [*list(w["a"] - w["b"]), _dot(w["z"], w["b1"]), _dot(w["z"], w["b2"])],
    description="revolute joint in space: a = b, the axis z of A stays normal to b1 and b2 of B",
    reference="Garcia de Jalon & Bayo (1994), ch. 2",
    equation_names=["a_x − b_x", "a_y − b_y", "a_z − b_z", "z·b1", "z·b2"])

UNIVERSAL_3D = ConstraintSpec(
    "universal_3d", 3, [Marker("a", P), Marker("b", P), Marker("u", D, "fork axis in A"),
                        Marker("v", D, "fork axis in B, normal to u")],
    lambda w, p: [*list(w["a"] - w["b"]), _dot(w["u"], w["v"])],
    description="universal (Cardan) joint: a = b, the fork axes u of A and v of B stay normal",
    reference="Garcia de Jalon & Bayo (1994), ch. 2",
    equation_names=["a_x − b_x", "a_y − b_y", "a_z − b_z", "u·v"])


def _slider_3d(name: str, lock: bool) -> ConstraintSpec:
    markers = [Marker("a", P, "on body A"), Marker("z", D, "axis of A"), Marker("n1", D, "in A, normal to z"),
               Marker("n2", D, "in A, normal to z and n1"), Marker("b", P, "on body B"),
               Marker("b1", D, "in B, normal to z"), Marker("b2", D, "in B, normal to z and b1")]

    def phi(w, p):
        d = w["b"] - w["a"]
        out = [_dot(w["n1"], d), _dot(w["n2"], d), _dot(w["z"], w["b1"]), _dot(w["z"], w["b2"])]
        return out + ([_dot(w["n1"], w["b2"])] if lock else [])

    return ConstraintSpec(
        name, 3, markers, phi,
        description=("prismatic" if lock else "cylindrical") + " joint in space: b stays on the axis (a, z) of A, "
                    "B's axis parallel to z" + (", no rotation about it" if lock else ", free to turn about it"),
        reference="Garcia de Jalon & Bayo (1994), ch. 2",
        equation_names=["n1·(b − a)", "n2·(b − a)", "z·b1", "z·b2"] + (["n1·b2"] if lock else []))


def _slide(m: int) -> ConstraintSpec:
    """A point b on the Hermite centreline of an ANCF cable or beam element at its arc coordinate s,
    an unknown of the system: Φ = b − r(s), r(s) = N1 r0 + N2 L r0' + N3 r1 + N4 L r1' with
    ξ = (s − d)/L. Φ is linear in the nodal vectors and cubic in s, so Φ_w has the column
    ∂Φ/∂s = −r'(s) and H_w(λ) the entries s–r_k, s–r_k' (−λ·N_k'(s)) and s–s (−λ·r''(s)): with s
    massless, the s row of the equations of motion is λ·r'(s) = 0, no force along the cable."""

    def phi(w, p):
        xi = (w["s"][0] - p["d"]) / p["L"]
        n1, n2 = 1 - 3 * xi ** 2 + 2 * xi ** 3, p["L"] * (xi - 2 * xi ** 2 + xi ** 3)
        n3, n4 = 3 * xi ** 2 - 2 * xi ** 3, p["L"] * (xi ** 3 - xi ** 2)
        r = n1 * w["r0"] + n2 * w["t0"] + n3 * w["r1"] + n4 * w["t1"]
        return list(w["b"] - r)

    return ConstraintSpec(
        f"slide_{m}d", m, [Marker("b", P, "the sliding point (a body point or a point in space)"),
                           Marker("r0", P, "the element's first node r"), Marker("t0", D, "its slope r_x"),
                           Marker("r1", P, "the second node r"), Marker("t1", D, "its slope r_x"),
                           Marker("s", S, "the arc coordinate, an unknown of the system")],
        phi, params=("L", "d"),
        description="sliding joint: a point b on the Hermite centreline of an ANCF cable or beam element at its "
                    "arc coordinate s (an unknown coordinate, massless; ξ = (s − d)/L on the element of reference "
                    "length L starting at arc coordinate d); frictionless: the reaction is normal to the centreline",
        reference="Exudyn's ObjectJointSliding2D, classicalFormulation (docs/RST/items/ObjectJointSliding2D.rst): "
                  "the same two position equations and the s row λ·r'(s) = 0",
        equation_names=[f"b_{c} − r_{c}(s)" for c in "xyz"[:m]])


CONSTRAINTS = [
    _coincide(2), _coincide(3), _frame(2), _frame(3), _distance(2), _distance(3),
    _position_driver(2), _position_driver(3), ANGLE_DRIVER_2D, PRISMATIC_2D, PARALLEL_2D, REVOLUTE_3D, UNIVERSAL_3D,
    _slider_3d("cylindrical_3d", False), _slider_3d("prismatic_3d", True), _slide(2), _slide(3),
]
