"""A spatial four-bar linkage: the model of Exudyn's fourBarMechanism3D.py (three rigid links, a
square loop of side L = 1 m, 0.1 × 0.1 m sections, ρ = 5000 kg/m³, gravity (0.1, −9.81, 0) m/s² —
the small x component tips the upright linkage over), and the same linkage with the coupler made of
fully parameterised beams (fp_beam3d_24).

Joints. Four revolute joints about z would give 4 × 5 = 20 equations for 3 × 6 = 18 coordinates of a
mechanism with one degree of freedom: three are redundant, Φ_q has rank 17, and ancfgen refuses the
set (a SingularModelError naming the dependent equations), as Exudyn's example shows in its cases
0 and 1. Exudyn's case 2 keeps three revolute joints and only the two in-plane translations of the
last one ([1,1,0,0,0,0]: a point on a line). Here the loop is closed with the generated joints

    ground –R– crank –R– coupler –S– rocker –U– ground    (5 + 5 + 3 + 4 = 17 equations),

a spherical joint at the coupler–rocker pin and a universal joint (ground fork z, rocker fork its
in-plane normal) at the rocker's pivot: 17 independent equations, one degree of freedom. The
motion is the same (a planar motion satisfies every set; only the split of the reactions
between the joints differs).

The rigid linkage is a parallelogram: the coupler translates and both cranks turn through the same
angle φ, so its motion is one equation, I φ̈ = 2 m L (g_y cos φ − g_x sin φ) with
I = 2 (J + m L²/4) + m L² (``reference_angle``, scipy at 1e-12). Started upright at rest it swings
through the two flat (change-point) positions φ = 0 and φ = −π, where Φ_q loses rank for an
instant; both codes step through them on the parallelogram branch.

The flexible coupler: no Exudyn element has the law of fp_beam3d_24 (a St. Venant–Kirchhoff
continuum on the 24-coordinate Hermite body; ObjectANCFBeam is an 18-coordinate structural beam
with a singular mass matrix, ObjectANCFCable has no section). So the flexible linkage is checked
against the rigid one in the stiff limit (its difference from the rigid motion falls as 1/E).
Exudyn's flexible model (``simulate_exudyn(n > 0)``) is a coupler of ObjectANCFCable elements on
spherical pins; ``element="spatial_cable_gi"`` builds the same here (the same law and joints: equal
to round-off up to the rigid cranks' rotation coordinates). The fp coupler against that cable is a
cost at equal n and h, not an equal model.

    python -m ancfgen.examples.four_bar [n_elements (0: rigid)] [h] [t_end] [element] [E] [--exudyn]
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate

L, W, RHO = 1.0, 0.1, 5000.0
GRAVITY = (0.1, -9.81, 0.0)
MASS = RHO * L * W * W  # 50 kg
INERTIA = (MASS * 2 * W * W / 12, MASS * (L * L + W * W) / 12, MASS * (L * L + W * W) / 12)  # cuboid, bar along x
E_COUPLER, NU = 2.0e11, 0.3
CABLES = ("spatial_cable_gi", "spatial_cable")  # coupler elements without a section: spherical pins


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def build(n: int = 0, E: float = E_COUPLER, element: str = "fp_beam3d_24"):
    """(model, crank, coupler, rocker): the coupler a rigid body (n = 0) or a BeamMesh of n
    fully parameterised elements from (0, L, 0) to (L, L, 0)."""
    m = Model(3)
    m.add_gravity(GRAVITY)
    crank = bodies.add_rigid_body(m, MASS, INERTIA, r=(0.0, L / 2, 0.0), frame=_rot_z(math.pi / 2), name="crank")
    rocker = bodies.add_rigid_body(m, MASS, INERTIA, r=(L, L / 2, 0.0), frame=_rot_z(-math.pi / 2), name="rocker")
    if n == 0:
        coupler = bodies.add_rigid_body(m, MASS, INERTIA, r=(L / 2, L, 0.0), name="coupler")
        c0 = c1 = coupler
    elif element in CABLES:
        return _build_cable(m, n, E, element, crank, rocker)
    else:
        from ancfgen.runtime.meshes.body_beams import add_body_beam_line
        coupler = add_body_beam_line(m, element, n, (0.0, L, 0.0), (L, L, 0.0), b=W, h=W, E=E, nu=NU, rho=RHO)
        c0, c1 = coupler.nodes[0], coupler.nodes[-1]
    joints.revolute(m, None, crank, (0.0, 0.0, 0.0), name="crank pivot")
    # the axis from the coupler's side: on a beam node it is the section slope r_z
    joints.revolute(m, c0, crank, (0.0, L, 0.0), name="crank pin")
    joints.spherical(m, c1, rocker, (L, L, 0.0), name="rocker pin")
    joints.add_constraint(m, "universal_3d", [joints.point(m, rocker, (L, 0.0, 0.0)), joints.point(m, None, (L, 0.0, 0.0)),
                                              joints.axis(m, rocker, (1.0, 0.0, 0.0)), joints.axis(m, None, (0.0, 0.0, 1.0))],
                          name="rocker pivot")
    return m, crank, coupler, rocker


def _build_cable(m: Model, n: int, E: float, element: str, crank, rocker):
    """A cable coupler (r, r_x per node: no section to turn) on spherical joints, both cranks on
    revolute joints: Exudyn's flexible counterpart, joint for joint (5 + 3 + 3 + 5 equations)."""
    from ancfgen.runtime.meshes.beams import add_beam_line
    coupler = add_beam_line(m, element, n, (0.0, L, 0.0), (L, L, 0.0), EA=E * W * W, EI=E * W ** 4 / 12,
                            rhoA=RHO * W * W)
    joints.revolute(m, None, crank, (0.0, 0.0, 0.0), name="crank pivot")
    joints.spherical(m, coupler.nodes[0], crank, (0.0, L, 0.0), name="crank pin")
    joints.spherical(m, coupler.nodes[-1], rocker, (L, L, 0.0), name="rocker pin")
    joints.revolute(m, None, rocker, (L, 0.0, 0.0), name="rocker pivot")
    return m, crank, coupler, rocker


def reference_angle(t_end: float):
    """φ(t) of the rigid parallelogram (the cranks' angle from x) from its one equation, scipy at 1e-12."""
    from scipy.integrate import solve_ivp
    gx, gy = GRAVITY[0], GRAVITY[1]
    inertia = 2 * (INERTIA[2] + MASS * L * L / 4) + MASS * L * L
    sol = solve_ivp(lambda _, y: [y[1], 2 * MASS * L * (gy * math.cos(y[0]) - gx * math.sin(y[0])) / inertia],
                    (0.0, t_end), [math.pi / 2, 0.0], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    return lambda t: sol.sol(t)[0]


def crank_angle(tip: np.ndarray) -> np.ndarray:
    """The crank's angle φ from x, continuous in time, from the position of its tip (x, y)."""
    return np.unwrap(np.arctan2(tip[:, 1], tip[:, 0]))


def simulate(n: int, h: float, t_end: float, rho_inf: float = 0.9, E: float = E_COUPLER,
             element: str = "fp_beam3d_24") -> dict:
    """Our run: times, the crank angle φ, the coupler's mid-point (its deflection from the chord for a
    flexible coupler) and the wall times of each phase."""
    t0 = time.perf_counter()
    m, crank, coupler, rocker = build(n, E, element)
    s = m.build()
    t1 = time.perf_counter()
    res = integrate(s, t_end, h, rho_inf=rho_inf, newton="full")
    t2 = time.perf_counter()
    mb = res.multibody
    tip = mb.body_position(crank) + L / 2 * mb.body_frame(crank)[:, :, 0]
    out = {"t": res.t, "phi": crank_angle(tip), "result": res, "build": t1 - t0, "solve": t2 - t1}
    if n:
        q = mb.q

        def pos(node):
            return np.stack([q[:, s.index(node, "r", c)] for c in range(3)], 1)

        p0, pm, p1 = pos(coupler.nodes[0]), pos(coupler.nodes[n // 2]), pos(coupler.nodes[-1])
        out["deflection"] = deflection(p0, pm, p1)
    return out


def deflection(p0: np.ndarray, pm: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """The coupler's mid node's distance from the chord of its end nodes, in the plane (signed)."""
    ch = p1 - p0
    ch = ch / np.linalg.norm(ch, axis=1)[:, None]
    d = pm - p0
    return d[:, 1] * ch[:, 0] - d[:, 0] * ch[:, 1]


def simulate_exudyn(n: int, h: float, t_end: float, rho_inf: float = 0.9, E: float = E_COUPLER) -> dict:
    """Exudyn's fourBarMechanism3D.py, case 2 (three GenericJoint revolutes, the last joint
    [1,1,0,0,0,0]), with the settings of ``slider_crank.exudyn_settings``; for n > 0 the coupler is n
    ObjectANCFCable elements (EA, EI of the 0.1 × 0.1 section, ρA) on spherical joints."""
    import exudyn as exu
    from exudyn.itemInterface import (GenericJoint, MarkerBodyRigid, MarkerNodePosition, ObjectANCFCable,
                                      ObjectGround, SensorBody, SensorNode, SphericalJoint)
    from exudyn.utilities import InertiaCuboid, RotationMatrixZ

    from ancfgen.examples.slider_crank import exudyn_settings
    t0 = time.perf_counter()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    oG = mbs.AddObject(ObjectGround())
    iC = InertiaCuboid(density=RHO, sideLengths=[L, W, W])

    def body(p, a):
        return mbs.CreateRigidBody(inertia=iC, referencePosition=p, referenceRotationMatrix=RotationMatrixZ(a),
                                   gravity=list(GRAVITY))

    def mk(b, x):
        return mbs.AddMarker(MarkerBodyRigid(bodyNumber=b, localPosition=[x, 0, 0]))

    def joint(a, b, axes):
        mbs.AddObject(GenericJoint(markerNumbers=[a, b], constrainedAxes=axes))

    b0 = body([0, L / 2, 0], 0.5 * math.pi)
    b2 = body([L, L / 2, 0], -0.5 * math.pi)
    joint(mbs.AddMarker(MarkerBodyRigid(bodyNumber=oG, localPosition=[0, 0, 0])), mk(b0, -L / 2), [1, 1, 1, 1, 1, 0])
    # the last joint keeps only its in-plane translations in the rigid loop (Exudyn's case 2); with a
    # cable coupler on spherical joints nothing else holds the rocker's spin, so it is a revolute there
    joint(mk(b2, L / 2), mbs.AddMarker(MarkerBodyRigid(bodyNumber=oG, localPosition=[L, 0, 0])),
          [1, 1, 0, 0, 0, 0] if n == 0 else [1, 1, 1, 1, 1, 0])
    sens = [mbs.AddSensor(SensorBody(bodyNumber=b0, localPosition=[L / 2, 0, 0], storeInternal=True,
                                     outputVariableType=exu.OutputVariableType.Position))]
    if n == 0:
        b1 = body([L / 2, L, 0], 0.0)
        joint(mk(b0, L / 2), mk(b1, -L / 2), [1, 1, 1, 1, 1, 0])
        joint(mk(b1, L / 2), mk(b2, -L / 2), [1, 1, 1, 1, 1, 0])
    else:
        import exudyn.beams as beams
        E_I = E * W ** 4 / 12
        cable = ObjectANCFCable(massPerLength=RHO * W * W, bendingStiffness=E_I, axialStiffness=E * W * W,
                                useReducedOrderIntegration=0)
        nodes = beams.GenerateBeamElementsAlongLine(mbs, [0, L, 0], [L, L, 0], n, cable, gravity=list(GRAVITY))["nodes"]
        mbs.AddObject(SphericalJoint(markerNumbers=[mk(b0, L / 2), mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[0]))]))
        mbs.AddObject(SphericalJoint(markerNumbers=[mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[-1])), mk(b2, -L / 2)]))
        sens += [mbs.AddSensor(SensorNode(nodeNumber=nodes[k], outputVariableType=exu.OutputVariableType.Position,
                                          storeInternal=True)) for k in (0, n // 2, n)]
    mbs.Assemble()
    ss = exudyn_settings(h, t_end, rho_inf)
    t1 = time.perf_counter()
    mbs.SolveDynamic(ss)
    t2 = time.perf_counter()
    d = mbs.GetSensorStoredData(sens[0])
    out = {"t": d[:, 0], "phi": crank_angle(d[:, 1:3]), "build": t1 - t0, "solve": t2 - t1}
    if n:
        p0, pm, p1 = (mbs.GetSensorStoredData(s_)[:, 1:4] for s_ in sens[1:])
        out["deflection"] = deflection(p0, pm, p1)
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    exudyn = "--exudyn" in argv
    argv = [a for a in argv if not a.startswith("--")]
    n = int(argv[0]) if argv else 0
    h = float(argv[1]) if len(argv) > 1 else 2e-3
    t_end = float(argv[2]) if len(argv) > 2 else 2.0
    element = argv[3] if len(argv) > 3 else "fp_beam3d_24"
    E = float(argv[4]) if len(argv) > 4 else E_COUPLER
    r = simulate(n, h, t_end, E=E, element=element)
    ref = reference_angle(t_end)(r["t"])
    print(r["result"])
    print(f"n = {n}: crank angle at t = {t_end:g} s {math.degrees(r['phi'][-1]):.6f}°, rigid reference "
          f"{math.degrees(ref[-1]):.6f}°, max |Δφ| {np.abs(r['phi'] - ref).max():.3g} rad, max |Φ| "
          f"{r['result'].multibody.violation:.2g}; build {r['build']:.3f} s, solve {r['solve']:.3f} s")
    if exudyn:  # --exudyn: the same model in Exudyn (for n > 0 its cable coupler)
        x = simulate_exudyn(n, h, t_end, E=E)
        msg = f"Exudyn: max |Δφ| from the reference {np.abs(x['phi'] - ref).max():.3g} rad, from ours " \
              f"{np.abs(x['phi'] - r['phi']).max():.3g} rad"
        if n:
            msg += f", coupler deflection {np.abs(x['deflection'] - r['deflection']).max() / np.abs(x['deflection']).max():.3g} " \
                   "relative"
        print(msg + f"; solve {x['solve']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
