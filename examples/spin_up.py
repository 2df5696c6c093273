"""The spin-up of a flexible beam by a driven hub (Simo & Vu-Quoc, J. Appl. Mech. 53 (1986) 849–863,
the spin-up manoeuvre): a beam of L = 10 m, EA = 2.8e7 N, EI = 1.4e4 N m², ρA = 1.2 kg/m, clamped to
a hub whose angle is prescribed,

    θ(t) = (ω/T) [t²/2 + (T/2π)² (cos(2πt/T) − 1)]  for t < T,   θ(t) = ω (t − T/2) after,

with T = 15 s and ω = 4 rad/s. The root node is clamped to the hub (its position and the direction
of its slope, ``joints.clamp_to``); the output is the tip's transverse deflection in the rotating
frame. ``simulate_exudyn`` builds the same model in Exudyn (ANCFCable2D, a hub RigidBody2D with a
RevoluteJoint2D, GenericJoint on the root node, CoordinateConstraint with the prescribed angle).

    python -m ancfgen.examples.spin_up [n_elements] [h] [t_end]
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from ancfgen.runtime.meshes.beams import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate

L, EA, EI, RHOA = 10.0, 2.8e7, 1.4e4, 1.2
OMEGA, T_SPIN = 4.0, 15.0
M_HUB, J_HUB = 1.0, 1.0


def theta(t: float) -> float:
    if t < T_SPIN:
        return OMEGA / T_SPIN * (t * t / 2 + (T_SPIN / (2 * math.pi)) ** 2 * (math.cos(2 * math.pi * t / T_SPIN) - 1))
    return OMEGA * (t - T_SPIN / 2)


def build(n: int):
    m = Model(2)
    hub = bodies.add_rigid_body(m, M_HUB, J_HUB, r=(0.0, 0.0), name="hub")
    joints.revolute(m, None, hub, (0.0, 0.0), name="hub bearing")
    joints.drive_angle(m, hub, theta, name="hub drive")
    beam = add_beam_line(m, "planar_beam_gi", n, (0.0, 0.0), (L, 0.0), EA=EA, EI=EI, rhoA=RHOA)
    joints.clamp_to(m, beam.nodes[0], hub, name="root")
    return m, beam, hub


def tip_deflection(t: np.ndarray, tip: np.ndarray) -> np.ndarray:
    """The tip's displacement normal to the hub's axis (the rotating frame)."""
    th = np.array([theta(float(x)) for x in t])
    return -np.sin(th) * tip[:, 0] + np.cos(th) * tip[:, 1]


def simulate(n: int, h: float, t_end: float, rho_inf: float = 0.9, newton: str = "full") -> dict:
    t0 = time.perf_counter()
    m, beam, hub = build(n)
    s = m.build()
    t1 = time.perf_counter()
    res = integrate(s, t_end, h, rho_inf=rho_inf, newton=newton)
    t2 = time.perf_counter()
    q = res.multibody.q
    tip = np.stack([q[:, s.index(beam.nodes[-1], "r", c)] for c in range(2)], 1)
    return {"t": res.t, "deflection": tip_deflection(res.t, tip), "result": res, "build": t1 - t0, "solve": t2 - t1}


def simulate_exudyn(n: int, h: float, t_end: float, rho_inf: float = 0.9, newton: str = "full") -> dict:
    import exudyn as exu
    from exudyn.beams import GenerateStraightLineANCFCable2D

    from ancfgen.examples.slider_crank import exudyn_settings
    from exudyn.itemInterface import (CoordinateConstraint, GenericJoint, MarkerBodyPosition, MarkerBodyRigid,
                                      MarkerNodeCoordinate, MarkerNodeRigid, NodePointGround, NodeRigidBody2D,
                                      ObjectANCFCable2D, ObjectGround, ObjectRigidBody2D, RevoluteJoint2D,
                                      SensorNode)
    t0 = time.perf_counter()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    oG = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    nG = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    nH = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0, 0, 0]))
    oH = mbs.AddObject(ObjectRigidBody2D(mass=M_HUB, inertia=J_HUB, nodeNumber=nH))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[mbs.AddMarker(MarkerBodyPosition(bodyNumber=oG, localPosition=[0, 0, 0])),
                                                 mbs.AddMarker(MarkerBodyPosition(bodyNumber=oH, localPosition=[0, 0, 0]))]))
    mbs.AddObject(CoordinateConstraint(markerNumbers=[mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nG, coordinate=0)),
                                                      mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nH, coordinate=2))],
                                       offset=0.0, offsetUserFunction=lambda mbs, t, item, off: theta(t)))
    cable = ObjectANCFCable2D(physicsMassPerLength=RHOA, physicsBendingStiffness=EI, physicsAxialStiffness=EA,
                              useReducedOrderIntegration=0)
    nodes = GenerateStraightLineANCFCable2D(mbs, [0, 0, 0], [L, 0, 0], n, cable)[0]
    mbs.AddObject(GenericJoint(markerNumbers=[mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[0])),
                                              mbs.AddMarker(MarkerBodyRigid(bodyNumber=oH, localPosition=[0, 0, 0]))],
                               constrainedAxes=[1, 1, 0, 0, 0, 1]))
    sens = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], outputVariableType=exu.OutputVariableType.Position,
                                    storeInternal=True))
    mbs.Assemble()
    ss = exudyn_settings(h, t_end, rho_inf, modified=newton == "modified")
    t1 = time.perf_counter()
    mbs.SolveDynamic(ss)
    t2 = time.perf_counter()
    d = mbs.GetSensorStoredData(sens)
    return {"t": d[:, 0], "deflection": tip_deflection(d[:, 0], d[:, 1:3]), "build": t1 - t0, "solve": t2 - t1}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 8
    h = float(argv[1]) if len(argv) > 1 else 0.01
    t_end = float(argv[2]) if len(argv) > 2 else 20.0
    r = simulate(n, h, t_end)
    print(r["result"])
    print(f"n = {n}: max |tip deflection| in the rotating frame {np.abs(r['deflection']).max():.6g} m "
          f"(at t = {r['t'][np.argmax(np.abs(r['deflection']))]:.3g} s); build {r['build']:.3f} s, solve {r['solve']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
