"""Example 5 — a spatial ANCF cable: a pendulum swinging out of plane.

The cable (the pendulum's data) is pinned at the origin, released horizontal along x with an
initial out-of-plane velocity (z) proportional to the distance from the pin, under gravity −y.
Checks: (a) with zero out-of-plane velocity the 3D cable reproduces the planar beam (a different
element and kernel) to round-off; (b) with ρ∞ = 1 the total energy is conserved to O(h²).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ancfgen import integrate
from ancfgen.examples._report import Row, print_table, timed
from ancfgen.examples.pendulum import pendulum


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    n, h, T = 8, 1e-3, (0.3 if quick else 1.0)
    s2, tip2 = pendulum(n)
    s3, tip3 = pendulum(n, 3, "spatial_cable")
    r2 = integrate(s2, T, h, rho_inf=0.9)
    with timed() as t:
        r3 = integrate(s3, T, h, rho_inf=0.9)
    p2 = r2.final.q[[s2.index(tip2, "r", c) for c in range(2)]]
    p3 = r3.final.q[[s3.index(tip3, "r", c) for c in range(3)]]
    rows.append(Row(f"spatial cable in plane, n={n}, t={T:g} s: tip y vs planar beam", float(p3[1]), float(p2[1]),
                    t.elapsed, "m", f"|z| = {abs(p3[2]):.1e}", 1e-8))
    # out-of-plane swing
    x_nodes = np.array([s3.model.node_vectors[i]["r"][0] for i in range(len(s3.model.node_vectors))])
    v0 = np.zeros(s3.n)
    omega = 1.5  # rad/s about the y axis
    for i, x in enumerate(x_nodes):
        v0[s3.index(i, "r", 2)] = -omega * x
        v0[s3.index(i, "r_x", 2)] = -omega
    with timed() as t:
        r = integrate(s3, T, h, rho_inf=1.0, v0=v0, outputs=[s3.index(tip3, "r", c) for c in range(3)])
    E0 = r.total_energy[0]
    rows.append(Row(f"spatial cable swinging out of plane, n={n}, h={h:g}, ρ∞=1: relative energy drift",
                    r.energy_drift() / abs(E0), 0.0, t.elapsed, "", f"E0 = {E0:.4g} J, max |z_tip| = {np.max(np.abs(r.outputs[:, 2])):.3f} m",
                    None))
    if out is not None:
        from ancfgen import plot
        plot.time_history(r.t, {"tip x": r.outputs[:, 0], "tip y": r.outputs[:, 1], "tip z": r.outputs[:, 2]},
                          Path(out) / "spatial_cable_tip.png", "spatial cable pendulum: tip position",
                          "tip position [m]")
        plot.energies(r, Path(out) / "spatial_cable_energy.png", "spatial cable pendulum: energies")
        plot.deformed_shapes(s3, [r.final.q], [f"t = {T:g} s"], Path(out) / "spatial_cable_topview.png",
                             "spatial cable: top view (x–z)", axes=(0, 2))
    return rows


if __name__ == "__main__":
    print_table(run(Path("example-output")))
