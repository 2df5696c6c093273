"""A slider-crank with a flexible connecting rod: a rigid crank driven to 150 rad/s, a planar ANCF
rod (``planar_beam_gi``, the law of Exudyn's ANCFCable2D), a slider on a prismatic joint.

Geometry and speed are those of the classical flexible slider-crank (crank 0.152 m, rod 0.304 m,
150 rad/s: Song & Haug 1980; Escalona, Hussien & Shabana, J. Sound Vib. 214 (1998) 833–851); the
rod here is a 6 mm steel wire (E = 200 GPa, ρ = 7850 kg/m³) so that it bends visibly, the crank is
0.5 kg, the slider 0.1 kg, and the crank is spun up from rest by the C² ramp θ'(t) = ω(1 − cos 2πt/T)
for t < T = 0.05 s (an index-3 driver must start consistently from rest). ``simulate_exudyn`` builds
the same model in Exudyn (RigidBody2D, RevoluteJoint2D, ObjectANCFCable2D, CoordinateConstraint with
an offset user function) as the side-by-side check.

    python -m ancfgen.examples.slider_crank [n_elements] [h] [t_end]
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from ancfgen.runtime.meshes.beams import add_beam_line
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.model import Model
from ancfgen.runtime.solvers.dynamic import integrate

LC, LR = 0.152, 0.304  # crank, rod (m)
M_CRANK, M_SLIDER = 0.5, 0.1  # kg
J_SLIDER = M_SLIDER * 0.02 ** 2 / 6
E, D, RHO = 2.0e11, 0.006, 7850.0
A, I = math.pi * D ** 2 / 4, math.pi * D ** 4 / 64
OMEGA, T_RAMP = 150.0, 0.05


def theta(t: float) -> float:
    """The crank angle: a C² spin-up from rest to ω over T, then constant speed."""
    if t < T_RAMP:
        return OMEGA * (t - T_RAMP / (2 * math.pi) * math.sin(2 * math.pi * t / T_RAMP))
    return OMEGA * (t - T_RAMP / 2)


def build(n: int):
    """(model, rod mesh, crank, slider) for a rod of n elements."""
    m = Model(2)
    crank = bodies.add_rigid_body(m, M_CRANK, M_CRANK * LC ** 2 / 12, r=(LC / 2, 0.0), name="crank")
    joints.revolute(m, None, crank, (0.0, 0.0), name="crank pivot")
    joints.drive_angle(m, crank, theta, name="crank drive")
    rod = add_beam_line(m, "planar_beam_gi", n, (LC, 0.0), (LC + LR, 0.0), EA=E * A, EI=E * I, rhoA=RHO * A)
    slider = bodies.add_rigid_body(m, M_SLIDER, J_SLIDER, r=(LC + LR, 0.0), name="slider")
    joints.revolute(m, crank, rod.nodes[0], (LC, 0.0), name="crank pin")
    joints.revolute(m, rod.nodes[-1], slider, (LC + LR, 0.0), name="wrist pin")
    joints.prismatic(m, None, slider, (LC + LR, 0.0), (1.0, 0.0), name="slide")
    return m, rod, crank, slider


def deflection(p0: np.ndarray, pm: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """The mid-span deflection: the mid node's distance from the chord of the rod's end nodes."""
    ch = p1 - p0
    ch = ch / np.linalg.norm(ch, axis=1)[:, None]
    return np.einsum("ij,ij->i", pm - p0, np.stack([-ch[:, 1], ch[:, 0]], 1))


def simulate(n: int, h: float, t_end: float, rho_inf: float = 0.9, newton: str = "full") -> dict:
    """Our run: times, mid-span deflection, slider position and the wall times of each phase."""
    t0 = time.perf_counter()
    m, rod, crank, slider = build(n)
    s = m.build()
    t1 = time.perf_counter()
    res = integrate(s, t_end, h, rho_inf=rho_inf, newton=newton)
    t2 = time.perf_counter()
    q = res.multibody.q

    def pos(node):
        return np.stack([q[:, s.index(node, "r", c)] for c in range(2)], 1)

    p0, pm, p1 = pos(rod.nodes[0]), pos(rod.nodes[n // 2]), pos(rod.nodes[-1])
    return {"t": res.t, "deflection": deflection(p0, pm, p1), "slider": p1[:, 0], "result": res,
            "build": t1 - t0, "solve": t2 - t1}


def exudyn_settings(h: float, t_end: float, rho_inf: float, modified: bool = False):
    """Exudyn's simulation settings for a side-by-side run: generalized-α ρ∞ (index 3), full Newton
    (or with ``modified`` its modified Newton, the setting of its own examples) on the increment at
    1e-10 (``residualMode = 1``, as ours), a fixed step (no automatic or adaptive step: Exudyn would
    otherwise reduce and re-grow h), the sensors at every step, one thread, the sparse solver."""
    import exudyn as exu
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps, ti.endTime = int(round(t_end / h)), t_end
    ti.newton.useModifiedNewton = modified
    ti.newton.residualMode = 1
    ti.newton.relativeTolerance = ti.newton.absoluteTolerance = 1e-10
    ti.generalizedAlpha.spectralRadius = rho_inf
    ti.verboseMode = 0
    ti.automaticStepSize = False
    ti.adaptiveStep = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = h
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.parallel.numberOfThreads = 1
    return ss


def simulate_exudyn(n: int, h: float, t_end: float, rho_inf: float = 0.9, newton: str = "full") -> dict:
    """The same model in Exudyn (fixed step, full Newton, increment criterion 1e-10)."""
    import exudyn as exu
    from exudyn.beams import GenerateStraightLineANCFCable2D
    from exudyn.itemInterface import (CoordinateConstraint, MarkerBodyPosition, MarkerNodeCoordinate,
                                      MarkerNodePosition, NodePointGround, NodeRigidBody2D, ObjectANCFCable2D,
                                      ObjectGround, ObjectRigidBody2D, RevoluteJoint2D, SensorNode)
    t0 = time.perf_counter()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    oG = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    nG = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    nC = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[LC / 2, 0, 0]))
    oC = mbs.AddObject(ObjectRigidBody2D(mass=M_CRANK, inertia=M_CRANK * LC ** 2 / 12, nodeNumber=nC))
    mG0 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=oG, localPosition=[0, 0, 0]))
    mC0 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=oC, localPosition=[-LC / 2, 0, 0]))
    mC1 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=oC, localPosition=[LC / 2, 0, 0]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[mG0, mC0]))
    mcG = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nG, coordinate=0))
    mCphi = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nC, coordinate=2))
    mbs.AddObject(CoordinateConstraint(markerNumbers=[mcG, mCphi], offset=0.0,
                                       offsetUserFunction=lambda mbs, t, item, offset: theta(t)))
    cable = ObjectANCFCable2D(physicsMassPerLength=RHO * A, physicsBendingStiffness=E * I,
                              physicsAxialStiffness=E * A, useReducedOrderIntegration=0)
    nodes = GenerateStraightLineANCFCable2D(mbs, [LC, 0, 0], [LC + LR, 0, 0], n, cable)[0]
    nS = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[LC + LR, 0, 0]))
    oS = mbs.AddObject(ObjectRigidBody2D(mass=M_SLIDER, inertia=J_SLIDER, nodeNumber=nS))
    mR0 = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[0]))
    mR1 = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[-1]))
    mS = mbs.AddMarker(MarkerBodyPosition(bodyNumber=oS, localPosition=[0, 0, 0]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[mC1, mR0]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[mR1, mS]))
    for c in (1, 2):  # the prismatic joint: the slider's y and rotation held
        mbs.AddObject(CoordinateConstraint(markerNumbers=[mcG, mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nS,
                                                                                                  coordinate=c))]))
    sens = [mbs.AddSensor(SensorNode(nodeNumber=nodes[k], outputVariableType=exu.OutputVariableType.Position,
                                     storeInternal=True)) for k in (0, n // 2, n)]
    mbs.Assemble()
    ss = exudyn_settings(h, t_end, rho_inf, modified=newton == "modified")
    t1 = time.perf_counter()
    mbs.SolveDynamic(ss)
    t2 = time.perf_counter()
    p0, pm, p1 = (mbs.GetSensorStoredData(s)[:, 1:3] for s in sens)
    return {"t": mbs.GetSensorStoredData(sens[0])[:, 0], "deflection": deflection(p0, pm, p1), "slider": p1[:, 0],
            "build": t1 - t0, "solve": t2 - t1}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 4
    h = float(argv[1]) if len(argv) > 1 else 1e-4
    t_end = float(argv[2]) if len(argv) > 2 else 0.04
    r = simulate(n, h, t_end)
    print(r["result"])
    print(f"n = {n}: max |mid-span deflection| {np.abs(r['deflection']).max():.6g} m, slider at {r['slider'][-1]:.6f} m, "
          f"max |Φ| {r['result'].multibody.violation:.2g}; build {r['build']:.3f} s, solve {r['solve']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
