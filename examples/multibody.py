"""The demo's multibody rows: rigid bodies, joints and drivers against independent references.

- A rigid slider-crank (the data of Exudyn's SliderCrank.py: crank 0.5 m / 2 kg, rod 1 m / 4 kg,
  slider 1 kg, a torque of 10 N m on the crank) against its one equation in the crank angle,
  m(φ) φ̈ + ½ m'(φ) φ̇² = τ, integrated by scipy (an independent formulation).
- The flexible slider-crank (examples/slider_crank.py) against Exudyn on the same model, when
  Exudyn is installed.
- The spin-up of Simo & Vu-Quoc (examples/spin_up.py): the work of the hub's driver balances the
  energy, with an error of order h².
- The spatial four-bar of Exudyn's fourBarMechanism3D.py (examples/four_bar.py): the rigid linkage
  against its one equation in the crank angle (scipy), the coupler of fully parameterised beams
  (fp_beam3d_24, stiff) against the same, and a cable coupler against Exudyn when installed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ancfgen.examples._report import Row, timed
from ancfgen.runtime.model import Model
from ancfgen.runtime.multibody import bodies, joints
from ancfgen.runtime.solvers.dynamic import integrate

A0, A1, TORQUE = 0.25, 0.5, 10.0
MASSES = {"crank": (2.0, 2.0 / 12 * (2 * A0) ** 2), "rod": (4.0, 4.0 / 12 * (2 * A1) ** 2), "slider": (1.0, 1e-4)}


def rigid_slider_crank():
    """(model, crank, slider): three rigid bodies, three revolute joints and a prismatic one."""
    m = Model(2)
    crank = bodies.add_rigid_body(m, *MASSES["crank"], r=(A0, 0.0), name="crank")
    rod = bodies.add_rigid_body(m, *MASSES["rod"], r=(2 * A0 + A1, 0.0), name="rod")
    slider = bodies.add_rigid_body(m, *MASSES["slider"], r=(2 * A0 + 2 * A1, 0.0), name="slider")
    joints.revolute(m, None, crank, (0.0, 0.0), name="pivot")
    joints.revolute(m, crank, rod, (2 * A0, 0.0), name="crank pin")
    joints.revolute(m, rod, slider, (2 * A0 + 2 * A1, 0.0), name="wrist pin")
    joints.prismatic(m, None, slider, (2 * A0 + 2 * A1, 0.0), (1.0, 0.0), name="slide")
    bodies.add_body_torque(m, crank, TORQUE)
    return m, crank, slider


def rigid_slider_crank_reference(t_end: float):
    """x_slider(t) from the mechanism's one equation in φ, with m(φ) from the exact kinematics
    (complex-step derivatives) and solve_ivp at 1e-12."""
    from scipy.integrate import solve_ivp
    (mc, Jc), (mr, Jr), (ms, _) = MASSES["crank"], MASSES["rod"], MASSES["slider"]

    def coords(phi):
        c, s = np.cos(phi), np.sin(phi)
        psi = np.arcsin(-2 * A0 * s / (2 * A1))
        P = 2 * A0 * np.array([c, s])
        rod = P + A1 * np.array([np.cos(psi), np.sin(psi)])
        return np.array([A0 * c, A0 * s, phi, rod[0], rod[1], psi, 2 * A0 * c + 2 * A1 * np.cos(psi)])

    def mass(phi):
        d = np.imag(coords(phi + 1e-30j)) / 1e-30
        return mc * (d[0] ** 2 + d[1] ** 2) + Jc * d[2] ** 2 + mr * (d[3] ** 2 + d[4] ** 2) + Jr * d[5] ** 2 + ms * d[6] ** 2

    def rhs(_, y):
        e = 1e-5
        dm = (mass(y[0] + e) - mass(y[0] - e)) / (2 * e)
        return [y[1], (TORQUE - 0.5 * dm * y[1] ** 2) / mass(y[0])]

    sol = solve_ivp(rhs, (0, t_end), [0.0, 0.0], rtol=1e-12, atol=1e-12, dense_output=True)
    return lambda t: np.real(coords(sol.sol(t)[0])[6])


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    t_end, h = (0.5, 1e-3) if quick else (1.0, 5e-4)
    m, crank, slider = rigid_slider_crank()
    with timed() as t:
        res = integrate(m.build(), t_end, h, rho_inf=0.9, newton="full")
    xs = res.multibody.body_position(slider)[:, 0]
    ref = rigid_slider_crank_reference(t_end)(res.t)
    rows.append(Row(f"rigid slider-crank: slider x at t = {t_end:g} s (h = {h:g})", float(xs[-1]), float(ref[-1]),
                    t.elapsed, "m", "reference: its one equation in the crank angle (scipy)", 1e-4))
    rows.append(Row("rigid slider-crank: max |Φ| after the converged steps", res.multibody.violation, 0.0, 0.0, "m",
                    "index 3: the position constraints hold to round-off", 1e-10))

    from ancfgen.examples import slider_crank, spin_up
    n, tf = 4, (0.01 if quick else 0.04)
    with timed() as t:
        ours = slider_crank.simulate(n, 1e-4, tf)
    try:
        theirs = slider_crank.simulate_exudyn(n, 1e-4, tf)
        d = float(np.abs(ours["deflection"] - theirs["deflection"]).max() / np.abs(theirs["deflection"]).max())
        rows.append(Row(f"flexible slider-crank n={n}: mid-span deflection vs Exudyn (max rel. difference)", d, 0.0,
                        t.elapsed, "", f"Exudyn solve {theirs['solve']:.3f} s, ours {ours['solve']:.3f} s", 1e-6))
    except ImportError:
        rows.append(Row(f"flexible slider-crank n={n}: max |mid-span deflection|",
                        float(np.abs(ours["deflection"]).max()), 0.0, t.elapsed, "m",
                        "Exudyn is not installed (pip install exudyn) for the side-by-side check"))

    gaps = []
    hs = (0.04, 0.02)
    with timed() as t:
        for hh in hs:
            r = spin_up.simulate(4, hh, 2.0, rho_inf=1.0)["result"]
            E, W = r.total_energy, r.multibody.work
            gaps.append(float(np.abs(E - E[0] - W).max() / np.abs(E).max()))
    rows.append(Row("spin-up (Simo & Vu-Quoc): order in h of |E − E0 − W_driver|", float(np.log2(gaps[0] / gaps[1])),
                    2.0, t.elapsed, "", f"relative gaps {gaps[0]:.2g}, {gaps[1]:.2g} at h = {hs[0]:g}, {hs[1]:g}", 0.1))
    rows += four_bar_rows(quick)
    if out is not None:
        res.multibody.plot_reactions(res.t, Path(out) / "slider_crank_reactions.png")
        from ancfgen import plot
        plot.time_history(ours["t"], {"mid-span deflection": ours["deflection"]}, Path(out) / "slider_crank_rod.png",
                          "flexible slider-crank: the rod's mid-span deflection", "deflection [m]")
    return rows


def four_bar_rows(quick: bool) -> list[Row]:
    """The spatial four-bar (examples/four_bar.py): rigid and with a stiff fp_beam3d_24 coupler
    against the rigid linkage's one equation; a cable coupler against Exudyn when installed."""
    from ancfgen.examples import four_bar
    rows = []
    h, t_end = 2e-3, (1.0 if quick else 2.0)
    ref = four_bar.reference_angle(t_end)
    with timed() as t:
        r = four_bar.simulate(0, h, t_end)
    rows.append(Row(f"spatial four-bar (Exudyn's fourBarMechanism3D), rigid: crank angle at t = {t_end:g} s (h = {h:g})",
                    float(r["phi"][-1]), float(ref(t_end)), t.elapsed, "rad",
                    f"reference: its one equation (scipy); max |Φ| {r['result'].multibody.violation:.1e}", 1e-4))
    with timed() as t:
        f = four_bar.simulate(4, h, t_end)
    rows.append(Row(f"spatial four-bar, coupler of 4 fp_beam3d_24 (E = {four_bar.E_COUPLER:g}): crank angle at t = "
                    f"{t_end:g} s", float(f["phi"][-1]), float(ref(t_end)), t.elapsed, "rad",
                    f"reference: the rigid linkage's equation; mid-span deflection ≤ {np.abs(f['deflection']).max():.2g} m",
                    1e-4))
    tc = 0.6 if quick else 1.0
    with timed() as t:
        ours = four_bar.simulate(4, h, tc, E=2e9, element="spatial_cable_gi")
    try:
        theirs = four_bar.simulate_exudyn(4, h, tc, E=2e9)
        d = float(np.abs(ours["deflection"] - theirs["deflection"]).max() / np.abs(theirs["deflection"]).max())
        rows.append(Row("spatial four-bar, cable coupler n=4: mid-span deflection vs Exudyn (max rel. difference)", d, 0.0,
                        t.elapsed, "", f"ObjectANCFCable; Exudyn solve {theirs['solve']:.3f} s, ours {ours['solve']:.3f} s",
                        1e-6))
    except ImportError:
        rows.append(Row("spatial four-bar, cable coupler n=4: max |mid-span deflection|",
                        float(np.abs(ours["deflection"]).max()), 0.0, t.elapsed, "m",
                        "Exudyn is not installed (pip install exudyn) for the side-by-side check"))
    return rows
