"""A gondola sliding along a hanging ANCF cable: Exudyn's ``ANCFslidingJoint2D.py`` example.

The model is Exudyn's (main/pythonDev/Examples/ANCFslidingJoint2D.py): a 2 m steel wire of 1 mm ×
1 mm section (E = 207 GPa, ρ = 7800 kg/m³) in 3 ANCF cable elements under gravity, held at its left
end in position and in the y-component of its slope; a rigid gondola (0.12 kg, 0.2 m tall) whose
top point slides without friction along the wire, starting at the middle of the second element,
pushed by the load (0.1 m g, −m g) at its centre of mass (the only load on it). Here the wire is
``planar_beam_gi`` (the law of Exudyn's ANCFCable2D), the gondola a rigid body in natural
coordinates and the joint ``slide_along``, whose arc coordinate s is a massless unknown.

The joint runs along the whole wire: ancfgen picks the active element at every Newton iterate,
Exudyn switches its marker after a step and repeats it. Exudyn's wire whips after ~0.15 s, and the
run becomes sensitive (halving h moves s at t = 0.45 s by 5e-3 m in either code), so the side by
side runs it for 0.1 s; for a crossing, a 5 mm wire with the gondola starting at s0 = 1.25 m
crosses into the third element at t ≈ 0.263 s. ``simulate_exudyn`` builds Exudyn's model (ObjectJointSliding2D, classical formulation) with the
side-by-side settings of ``slider_crank.exudyn_settings``.

    python -m ancfgen.examples.sliding_joint [h] [t_end] [s0] [side]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from ancfgen.runtime.meshes.beams import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate

L, E, RHO, SIDE = 2.0, 2.07e11, 7800.0, 0.001  # Exudyn's data: a square section of side SIDE
G = 9.81
N_EL = 3
LE = L / N_EL
HALF = 0.1  # half the gondola's height: its top slides on the wire
MASS = 0.12
INERTIA = MASS / 12 * (2 * HALF) ** 2
S0 = 1.5 * LE  # the arc coordinate of the start along the whole wire (the middle of element 1)
RHO_INF = 0.6


def _section(side: float) -> tuple[float, float]:
    return side * side, side ** 4 / 12


def build(s0: float = S0, side: float = SIDE):
    """The model, the gondola and the sliding joint along the wire (s from its fixed end); ``s0``
    the start and ``side`` the wire's section (Exudyn's: 1.5 LE and 1 mm)."""
    A, I = _section(side)
    m = Model(2)
    wire = add_beam_line(m, "planar_beam_gi", N_EL, (0.0, 0.0), (L, 0.0), EA=E * A, EI=E * I, rhoA=RHO * A)
    m.add_gravity((0.0, -G))
    m.fix(wire.nodes[0], "r")
    m.fix(wire.nodes[0], "r_x", [1])
    body = bodies.add_rigid_body(m, MASS, INERTIA, r=(s0, -HALF), name="gondola")
    m.add_nodal_force(body.node, (0.1 * MASS * G, 0.0))  # gravity gives the −m g of Exudyn's load
    slide = joints.slide_along(m, wire, None, body, (s0, 0.0), name="slide")
    return m, body, slide


def simulate(h: float, t_end: float, rho_inf: float = RHO_INF, s0: float = S0, side: float = SIDE) -> dict:
    t0 = time.perf_counter()
    m, body, slide = build(s0, side)
    s = m.build()
    t1 = time.perf_counter()
    res = integrate(s, t_end, h, rho_inf=rho_inf, newton="full")
    t2 = time.perf_counter()
    return {"t": res.t, "s": res.multibody.slide_coordinate(slide), "body": res.multibody.body_position(body),
            "result": res, "build": t1 - t0, "solve": t2 - t1}


def simulate_exudyn(h: float, t_end: float, rho_inf: float = RHO_INF, s0: float = S0, side: float = SIDE) -> dict:
    """Exudyn's model (ANCFslidingJoint2D.py) with the side-by-side settings."""
    import exudyn as exu
    from exudyn.itemInterface import (CoordinateConstraint, Force, Gravity, MarkerBodyCable2DCoordinates,
                                      MarkerBodyMass, MarkerBodyPosition, MarkerNodeCoordinate, NodeGenericData,
                                      NodePoint2DSlope1, NodePointGround, NodeRigidBody2D, ObjectANCFCable2D,
                                      ObjectJointSliding2D, ObjectRigidBody2D, SensorNode, SensorObject)

    from ancfgen.examples.slider_crank import exudyn_settings
    t0 = time.perf_counter()
    A, I = _section(side)
    first = int(s0 // LE)  # the element the gondola starts on
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nG = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    mG = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nG, coordinate=0))
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[LE * i, 0, 1, 0])) for i in range(N_EL + 1)]
    cables = []
    for i in range(N_EL):
        el = mbs.AddObject(ObjectANCFCable2D(length=LE, massPerLength=RHO * A, bendingStiffness=E * I,
                                             axialStiffness=E * A, nodeNumbers=[nodes[i], nodes[i + 1]]))
        cables.append(el)
        mbs.AddLoad(Gravity(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=el)), loadVector=[0, -G, 0]))
    for c in (0, 1, 3):
        mbs.AddObject(CoordinateConstraint(markerNumbers=[mG, mbs.AddMarker(MarkerNodeCoordinate(
            nodeNumber=nodes[0], coordinate=c))]))
    nR = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[s0, -HALF, 0]))
    oR = mbs.AddObject(ObjectRigidBody2D(mass=MASS, inertia=INERTIA, nodeNumber=nR))
    top = mbs.AddMarker(MarkerBodyPosition(bodyNumber=oR, localPosition=[0.0, HALF, 0.0]))
    com = mbs.AddMarker(MarkerBodyPosition(bodyNumber=oR, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddLoad(Force(markerNumber=com, loadVector=[0.1 * MASS * G, -MASS * G, 0]))
    cm = [mbs.AddMarker(MarkerBodyCable2DCoordinates(bodyNumber=c)) for c in cables]
    nD = mbs.AddNode(NodeGenericData(initialCoordinates=[first, s0], numberOfDataCoordinates=2))
    sj = mbs.AddObject(ObjectJointSliding2D(markerNumbers=[top, cm[first]], slidingMarkerNumbers=cm,
                                            slidingMarkerOffsets=[LE * i for i in range(N_EL)], nodeNumber=nD))
    sS = mbs.AddSensor(SensorObject(objectNumber=sj, outputVariableType=exu.OutputVariableType.SlidingCoordinate,
                                    storeInternal=True))
    sP = mbs.AddSensor(SensorNode(nodeNumber=nR, outputVariableType=exu.OutputVariableType.Position,
                                  storeInternal=True))
    mbs.Assemble()
    ss = exudyn_settings(h, t_end, rho_inf)
    t1 = time.perf_counter()
    mbs.SolveDynamic(ss)
    t2 = time.perf_counter()
    d = mbs.GetSensorStoredData(sS)
    return {"t": d[:, 0], "s": d[:, 1], "body": mbs.GetSensorStoredData(sP)[:, 1:3], "build": t1 - t0, "solve": t2 - t1}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    h = float(argv[0]) if argv else 5e-4
    t_end = float(argv[1]) if len(argv) > 1 else 0.1
    s0 = float(argv[2]) if len(argv) > 2 else S0
    side = float(argv[3]) if len(argv) > 3 else SIDE
    r = simulate(h, t_end, s0=s0, side=side)
    print(r["result"])
    print(f"s: {r['s'][0]:.6f} → {r['s'][-1]:.6f} m along the wire, gondola at {np.round(r['body'][-1], 6).tolist()}, "
          f"max |Φ| {r['result'].multibody.violation:.2g}; build {r['build']:.3f} s, solve {r['solve']:.3f} s")
    try:
        x = simulate_exudyn(h, t_end, s0=s0, side=side)
    except ImportError:
        return 0
    print(f"Exudyn: s → {x['s'][-1]:.6f}, max |Δs| {np.abs(x['s'] - r['s']).max():.3g} m, "
          f"max |Δ gondola| {np.abs(x['body'] - r['body']).max():.3g} m; solve {x['solve']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
