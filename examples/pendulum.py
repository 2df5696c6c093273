"""Example 3 — flexible pendulum (L = 1.2 m, A = 0.0018 m², I = 1.215e-8 m⁴, E = 0.7 MPa, ρ = 5540 kg/m³).

Pinned at one end, released horizontal under gravity, 1 s. With ρ∞ = 1 generalized-α is the
trapezoidal rule: the total energy drift shrinks like h². The tip trajectory converges under
refinement of mesh and step (differences between successive refinements shrink).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ancfgen import Model, add_beam_line, integrate
from ancfgen.examples._report import Row, print_table, timed

L, A, I, E, RHO = 1.2, 0.0018, 1.215e-8, 0.7e6, 5540.0


def pendulum(n: int, m_dim: int = 2, element: str = "planar_beam"):
    m = Model(m_dim)
    end = (L, 0.0) if m_dim == 2 else (L, 0.0, 0.0)
    beam = add_beam_line(m, element, n, (0.0,) * m_dim, end, E=E, A=A, I=I, rho=RHO)
    m.pin(beam.first)
    m.add_gravity((0.0, -9.81) if m_dim == 2 else (0.0, -9.81, 0.0))
    return m.build(), beam.last


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    n = 8
    hs = (2e-3, 1e-3) if quick else (2e-3, 1e-3, 5e-4)
    drifts, results = [], []
    for h in hs:
        s, tip = pendulum(n)
        with timed() as t:
            r = integrate(s, 1.0, h, rho_inf=1.0, outputs=[s.index(tip, "r", 0), s.index(tip, "r", 1)])
        drifts.append(r.energy_drift())
        results.append((s, r))
        rows.append(Row(f"pendulum n={n}, h={h:g}, ρ∞=1: max |E(t) − E(0)|", drifts[-1], 0.0, t.elapsed, "J",
                        f"{r.steps} steps, {r.newton_iterations} Newton iterations"))
    rate = float(np.polyfit(np.log(hs), np.log(drifts), 1)[0])
    rows.append(Row("pendulum: energy drift order in h", rate, 2.0, 0.0, "", "expected 2 (trapezoidal rule)", 0.1))
    # convergence of the tip position at t = 1 s under joint refinement of mesh and step
    tips = []
    refinements = [(4, 2e-3), (8, 1e-3), (16, 5e-4)] if not quick else [(4, 2e-3), (8, 1e-3)]
    for n_el, h in refinements:
        s, tip = pendulum(n_el)
        r = integrate(s, 1.0, h, rho_inf=0.9)
        tips.append(r.final.q[[s.index(tip, "r", 0), s.index(tip, "r", 1)]])
    diffs = [float(np.linalg.norm(tips[k + 1] - tips[k])) for k in range(len(tips) - 1)]
    rows.append(Row(f"pendulum tip at t = 1 s, n={refinements[-1][0]}, h={refinements[-1][1]:g} (x)", float(tips[-1][0]),
                    float(tips[-2][0]), 0.0, "m", "reference: the previous refinement; change "
                    + " → ".join(f"{d:.1e}" for d in diffs)))
    if out is not None:
        from ancfgen import plot
        s, r = results[-1]
        plot.energies(r, Path(out) / "pendulum_energy.png", f"flexible pendulum n = {n}, h = {hs[-1]:g}, ρ∞ = 1")
        plot.time_history(r.t, {"tip x": r.outputs[:, 0], "tip y": r.outputs[:, 1]}, Path(out) / "pendulum_tip.png",
                          "flexible pendulum: tip position", "tip position [m]")
        plot.xy(np.array(hs), {"energy drift": np.array(drifts)}, Path(out) / "pendulum_drift.png", "h [s]",
                "max |E − E0| [J]", "energy drift vs time step", loglog=True, slopes=(2,))
        # the motion itself: every coordinate every 20 ms, as a GIF and as a ParaView time series
        s, _ = pendulum(n)
        r = integrate(s, 1.0, 2e-3, rho_inf=1.0, outputs=range(s.n), save_every=10)
        from ancfgen import states
        plot.animate(s, states(s, r), r.t, Path(out) / "pendulum.gif", f"flexible pendulum n = {n}", fps=15)
        try:
            from ancfgen import vtk
            vtk.write_pvd(s, r, Path(out) / "pendulum_paraview", "pendulum")
        except ImportError:
            pass  # meshio ([vtk] extra) not installed: no ParaView files
    return rows


if __name__ == "__main__":
    print_table(run(Path("example-output")))
