"""Example 2 — large-deflection cantilever with a tip force, PL²/EI = 1 … 10.

Reference: the elastica of the same continuum (Green axial strain with finite EA and the paper's
curvature), solved independently as a boundary-value problem (scipy solve_bvp) in
``references.elastica_tip_load_extensible``; the inextensible elastica (Bisshopp–Drucker) is shown
beside it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ancfgen import Model, add_beam_line, solve_static
from ancfgen.examples import references as ref
from ancfgen.examples._report import Row, print_table, timed

L, E, B, H = 1.0, 2.1e11, 0.01, 0.01
A, I = B * H, B * H**3 / 12
SLENDERNESS = A * L**2 / I  # EA L²/EI = 12 L²/h²


def tip_loaded(n: int, k: float):
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", n, (0.0, 0.0), (L, 0.0), E=E, A=A, I=I, rho=7850.0)
    m.clamp(beam.first)
    m.add_nodal_force(beam.last, (0.0, -k * E * I / L**2))
    return m.build(), beam.last


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    ks = (1.0, 10.0) if quick else (1.0, 2.0, 5.0, 10.0)
    n = 32
    states, labels = [], []
    for k in ks:
        s, tip = tip_loaded(n, k)
        with timed() as t:
            r = solve_static(s, load_steps=max(1, int(k)))
        x, y = r.q[s.index(tip, "r", 0)] / L, -r.q[s.index(tip, "r", 1)] / L
        xr, yr = ref.elastica_tip_load_extensible(k, SLENDERNESS)
        xi, yi = ref.elastica_tip_load(k)
        rows.append(Row(f"elastica PL²/EI = {k:g}, n={n}: tip deflection / L", y, yr, t.elapsed, "",
                        f"inextensible {yi:.6f}; {r.iterations} Newton iterations", 1e-5))
        rows.append(Row(f"elastica PL²/EI = {k:g}, n={n}: tip x / L", x, xr, 0.0, "", f"inextensible {xi:.6f}", 1e-5))
        states.append(r.q)
        labels.append(f"PL²/EI = {k:g}")
    # mesh convergence at k = 10
    ns = (4, 8, 16) if quick else (4, 8, 16, 32, 64)
    errs = []
    xr, yr = ref.elastica_tip_load_extensible(10.0, SLENDERNESS)
    for n in ns:
        s10, tip = tip_loaded(n, 10.0)
        r = solve_static(s10, load_steps=10)
        errs.append(abs(-r.q[s10.index(tip, "r", 1)] / L - yr))
    rate = float(np.polyfit(np.log(ns), np.log(errs), 1)[0])
    rows.append(Row(f"elastica PL²/EI = 10: convergence rate of the tip deflection (n = {ns[0]}…{ns[-1]})", -rate, 4.0,
                    0.0, "", "errors " + ", ".join(f"{e:.1e}" for e in errs)))
    if out is not None:
        from ancfgen import plot
        plot.deformed_shapes(s, states, labels, Path(out) / "elastica.png", "tip-loaded cantilever (n = 32)")
        plot.xy(np.array(ns), {"|δ − δ_ref| / L": np.array(errs)}, Path(out) / "elastica_convergence.png",
                "elements n", "tip deflection error", "elastica PL²/EI = 10: mesh convergence", loglog=True,
                slopes=(4,))
    return rows


if __name__ == "__main__":
    print_table(run(Path("example-output")))
