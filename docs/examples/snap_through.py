"""The hinged–clamped deep circular arch through its limit point by arc-length continuation (docs/continuation.md).

R = 100, opening 215°, EI = 10⁶, EA = 10⁸, planar ANCF beams (add_beam_arc), one end hinged, the other clamped, a
point load at the crown. Published limit load P_cr = 8.97 EI/R² = 897 (DaDeppo & Schmidt 1975; Simo & Vu-Quoc
1986). Prints P_max per mesh and writes the load–displacement plot of the finest mesh:

    python docs/examples/snap_through.py [plot.png]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from ancfgen import Model, add_beam_arc, solve_continuation

R, EI, EA, P = 100.0, 1.0e6, 1.0e8, 100.0
P_CR = 8.97 * EI / R**2


def arch(n: int):
    half = np.radians(107.5)
    m = Model(2)
    arc = add_beam_arc(m, "planar_beam", n, (0.0, 0.0), R, np.pi / 2 - half, np.pi / 2 + half, EA=EA, EI=EI, rhoA=1.0)
    m.fix(arc.first, "r")  # hinged
    m.clamp(arc.last)
    crown = arc.nodes[n // 2]
    m.add_nodal_force(crown, (0.0, -P))
    s = m.build()
    iy, ix = s.index(crown, "r", 1), s.index(crown, "r", 0)
    t0 = time.perf_counter()
    res = solve_continuation(s, first_step=1.0, lambda_max=20.0, max_steps=3000, until=lambda q, lam: R - q[iy] > 150)
    return res, R - res.coordinate(iy), -res.coordinate(ix), time.perf_counter() - t0


def main(plot_path: str | None = None) -> None:
    print("| elements | P_max | P_max / 897 − 1 | crown deflection at P_max | points | time |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in (20, 40, 80):
        res, v, u, dt = arch(n)
        k = int(np.argmax(res.load_factors))
        print(f"| {n} | {res.load_factors[k] * P:.1f} | {res.load_factors[k] * P / P_CR - 1:+.2%} | {v[k]:.1f} | "
              f"{len(res.load_factors)} | {dt:.2f} s |")
    if plot_path:
        from ancfgen.runtime.output import plot
        plot.load_displacement(res, {"crown, down": v, "crown, sideways": u}, plot_path, load=P,
                               xlabel="crown displacement", ylabel="P",
                               title=f"deep arch, {n} planar_beam elements (limit points ×)")
        print("wrote", plot_path)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
