"""The spatial four-bar (ancfgen.examples.four_bar, Exudyn's fourBarMechanism3D.py): the loop closes
as its closure equation says, the rigid swing follows its one equation, the stiff fully
parameterised coupler tends to the rigid one, and (with Exudyn) both codes agree."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ancfgen.examples import four_bar as fb
from ancfgen.runtime.errors import SingularModelError
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate


def _bar(m: Model, p0, p1, name: str):
    """A rigid 0.05 × 0.05 bar from p0 to p1 (its body x along the bar)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = float(np.linalg.norm(d))
    a = math.atan2(d[1], d[0])
    mass = 2.0 * length
    J = (mass * 2 * 0.05 ** 2 / 12, mass * (length ** 2 + 0.05 ** 2) / 12, mass * (length ** 2 + 0.05 ** 2) / 12)
    return bodies.add_rigid_body(m, mass, J, r=tuple((p0 + p1) / 2), frame=fb._rot_z(a), name=name)


def test_a_driven_four_bar_closes_its_loop_as_the_closure_equation_says():
    # a non-parallelogram crank-rocker (ground a = 1.2, crank b = 0.4, coupler c = 1.0, rocker d = 0.8) on the
    # example's joint set R–R–S–U, its crank tip driven along x as b cos φ(t) from φ = 90° to 40°: the rocker's
    # angle ψ from the closure |B(ψ) − A(φ)| = c (two circles' intersection, in closed form)
    a, b, c, d = 1.2, 0.4, 1.0, 0.8

    def rocker_tip(phi: float) -> np.ndarray:
        A, O2 = b * np.array([math.cos(phi), math.sin(phi)]), np.array([a, 0.0])
        e = O2 - A
        r = float(np.linalg.norm(e))
        x = (c * c - d * d + r * r) / (2 * r)
        yv = math.sqrt(c * c - x * x)
        n = np.array([-e[1], e[0]]) / r
        return A + x * e / r + yv * n * (1 if n[1] > 0 else -1)  # the branch with the rocker tip above ground

    phi = lambda t: math.pi / 2 - (math.pi * 5 / 18) * (t - math.sin(2 * math.pi * t) / (2 * math.pi))  # C¹, 90° → 40°
    B0 = rocker_tip(math.pi / 2)
    m = Model(3)
    crank, coupler = _bar(m, (0, 0, 0), (0, b, 0), "crank"), _bar(m, (0, b, 0), (*B0, 0), "coupler")
    rocker = _bar(m, (a, 0, 0), (*B0, 0), "rocker")
    joints.revolute(m, None, crank, (0, 0, 0))
    joints.revolute(m, coupler, crank, (0, b, 0))
    joints.spherical(m, coupler, rocker, (*B0, 0))
    n_in = np.cross([0, 0, 1.0], np.r_[B0 - (a, 0), 0])
    joints.add_constraint(m, "universal_3d", [joints.point(m, rocker, (a, 0, 0)), joints.point(m, None, (a, 0, 0)),
                                              joints.axis(m, rocker, n_in), joints.axis(m, None, (0, 0, 1.0))])
    joints.drive_position(m, crank, (0, b, 0), (1.0, 0, 0), lambda t: b * math.cos(phi(t)))
    res = integrate(m.build(), 1.0, 1e-2, newton="full")
    tip = res.multibody.body_position(rocker) + float(np.linalg.norm(B0 - (a, 0))) / 2 * res.multibody.body_frame(rocker)[:, :, 0]
    want = np.array([rocker_tip(phi(t)) for t in res.t])
    assert np.abs(tip[:, :2] - want).max() < 1e-10
    assert np.abs(tip[:, 2]).max() < 1e-12
    assert res.multibody.violation <= 1e-10


def test_four_revolute_joints_on_the_loop_are_named_redundant():
    # the classical all-revolute spatial four-bar has 20 equations of rank 17 (Exudyn's case 0 fails on it too)
    m, crank, coupler, rocker = fb.build(0)
    del m.constraints[-2:]  # the spherical and the universal joint
    joints.revolute(m, coupler, rocker, (fb.L, fb.L, 0.0), name="third revolute")
    joints.revolute(m, rocker, None, (fb.L, 0.0, 0.0), name="fourth revolute")
    with pytest.raises(SingularModelError, match=r"rank Φ_q = 35 < 38 equations \(3 dependent\).*fourth revolute"):
        integrate(m.build(), 0.01, 1e-3)


def test_the_rigid_four_bar_swings_as_its_one_equation_with_an_error_of_order_h2():
    t_end = 1.0
    ref = fb.reference_angle(t_end)
    err = []
    for h in (4e-3, 2e-3):
        r = fb.simulate(0, h, t_end)
        err.append(np.abs(r["phi"] - ref(r["t"])).max())
        assert r["result"].multibody.violation <= 1e-10
    assert err[1] < 2e-5
    assert 3.0 < err[0] / err[1] < 5.0


def test_a_stiff_fully_parameterised_coupler_moves_as_the_rigid_one():
    # fp_beam3d_24 coupler, E from 2e11 to 2e13: its mid-span deflection falls as 1/E and the crank angle
    # tends to the rigid linkage's at the same h, about as 1/E too (measured: 5.1e-9 → 6.0e-11 rad)
    h, t_end = 4e-3, 0.6
    rigid = fb.simulate(0, h, t_end)["phi"]
    out = [fb.simulate(4, h, t_end, E=E) for E in (2e11, 2e13)]
    d = [np.abs(o["deflection"]).max() for o in out]
    assert 90 < d[0] / d[1] < 110
    gaps = [np.abs(o["phi"] - rigid).max() for o in out]
    assert gaps[1] < gaps[0] / 30 and gaps[1] < 1e-9


def test_the_four_bar_against_exudyn():
    pytest.importorskip("exudyn")
    h, t_end = 2e-3, 0.6
    # the cable coupler (spatial_cable_gi, the law of ObjectANCFCable) on the same joints: equal to round-off
    # up to the rigid cranks' rotation coordinates (natural coordinates here, Euler parameters in Exudyn)
    ours, theirs = fb.simulate(4, h, t_end, E=2e9, element="spatial_cable_gi"), fb.simulate_exudyn(4, h, t_end, E=2e9)
    dmax = np.abs(theirs["deflection"]).max()
    assert dmax > 1e-4
    assert np.abs(ours["deflection"] - theirs["deflection"]).max() < 1e-6 * dmax
    # rigid: both converge to the one-equation reference (3.2e-7 rad here) and differ by O(h²) of another
    # kind, much less (measured 3.1e-11 rad over these 0.6 s; 8.4e-6 over 2 s as the swing speeds up)
    ref = fb.reference_angle(t_end)
    a, b = fb.simulate(0, h, t_end), fb.simulate_exudyn(0, h, t_end)
    gap, err = np.abs(a["phi"] - b["phi"]).max(), np.abs(b["phi"] - ref(b["t"])).max()
    assert gap < 1e-9 and gap < 1e-2 * err
