"""Example 6 — Kirchhoff ANCF plates (BFS 48 DOF, ACM 36 DOF, Clough–Felippa 36 DOF) on a simply
supported square.

λ = ωa²√(ρh/D) → π²(m² + n²) under refinement (BFS is conforming: from above, at ≈ h⁴; ACM is
non-conforming in the normal slope: from below, ≈ h²; Clough–Felippa is C¹-conforming but complete
only to degree 2: from above, ≈ h²), and the centre deflection under a uniform
pressure against the Navier series. At the flat reference the ANCF Jacobian's out-of-plane block
is the conventional K_FEM,bend, so these are the FEM plate's numbers (the paper's Section 4.3).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ancfgen import Model, add_plate_rectangle, natural_frequencies, solve_static, support_edge
from ancfgen.examples import references as ref
from ancfgen.examples._report import Row, print_table, timed

E, NU, H, RHO, A = 2.1e11, 0.3, 0.01, 7850.0, 1.0
D = E * H**3 / (12 * (1 - NU**2))


def ss_square(element: str, n: int):
    m = Model(3)
    mesh = add_plate_rectangle(m, element, n, n, A, A, E=E, nu=NU, h=H, rhoh=RHO * H)
    for edge in ("left", "right", "bottom", "top"):
        support_edge(m, mesh, edge)
    return m, mesh


def first_lambda(system) -> float:
    modes = natural_frequencies(system, 8)
    z = [g for g in range(system.n) if system.label(g).endswith(".z")]
    k = next(k for k in range(len(modes)) if np.linalg.norm(modes.shapes[z, k]) > 1e-6 * np.linalg.norm(modes.shapes[:, k]))
    return float(modes.omega[k] * A**2 * math.sqrt(RHO * H / D))


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    ns = (2, 4) if quick else (2, 4, 8)
    curves = {}
    tol = {"bfs_plate": {2: 3e-3, 4: 2e-4, 8: 2e-5}, "acm_plate": {2: 1e-1, 4: 4e-2, 8: 1.2e-2},
           "clough_felippa_quad": {2: 1e-1, 4: 3e-2, 8: 8e-3}}
    for element in tol:
        errs = []
        for n in ns:
            m, mesh = ss_square(element, n)
            s = m.build()
            with timed() as t:
                lam = first_lambda(s)
            errs.append(abs(lam / ref.ss_plate_lambda(1, 1) - 1))
            rows.append(Row(f"{element} simply supported square {n}×{n}: λ₁₁ = ωa²√(ρh/D)", lam,
                            ref.ss_plate_lambda(1, 1), t.elapsed, "", "π²(1² + 1²)",
                            tol[element][n]))
        rate = float(-np.polyfit(np.log(ns), np.log(errs), 1)[0])
        rows.append(Row(f"{element}: convergence rate of λ₁₁ (n = {ns[0]}…{ns[-1]})", rate, 4.0 if element == "bfs_plate" else 2.0,
                        0.0, "", "errors " + ", ".join(f"{e:.1e}" for e in errs)))
        curves[element] = errs
    n = 4 if quick else 8
    m, mesh = ss_square("bfs_plate", n)
    m.add_distributed_load(mesh.elements, (0.0, 0.0, -1e3))
    s = m.build()
    with timed() as t:
        r = solve_static(s)
    w = -r.q[s.index(mesh.node_at(A / 2, A / 2), "r", 2)]
    rows.append(Row(f"bfs_plate {n}×{n}, uniform pressure 1 kPa: centre deflection", w,
                    ref.ss_plate_center_deflection_uniform(1e3, A, D), t.elapsed, "m", "Navier series", 1e-3))
    if out is not None:
        from ancfgen import plot
        plot.xy(np.array(ns), {k: np.array(v) for k, v in curves.items()}, Path(out) / "plate_convergence.png",
                "elements per side", "|λ₁₁/2π² − 1|", "simply supported square: first frequency", loglog=True,
                slopes=(-4, -2))
        plot.plate_surface(s, r.q, Path(out) / "plate_pressure.png", "BFS plate under uniform pressure",
                           scale=0.2 * A / max(w, 1e-30))
        # the first bending mode in motion: q0 + a sin(ωt) φ over one period (largest w = 10 % of a)
        m4, _ = ss_square("bfs_plate", 4)
        s4 = m4.build()
        modes = natural_frequencies(s4, 8)
        z = [g for g in range(s4.n) if s4.label(g).endswith(".z")]
        k = next(k for k in range(len(modes)) if np.linalg.norm(modes.shapes[z, k]) > 1e-6 * np.linalg.norm(modes.shapes[:, k]))
        w_pos = [g for g in z if s4.label(g).endswith(" r.z")]  # positions, not the slopes r_x.z, …
        phi = modes.shapes[:, k] * (0.1 * A / np.max(np.abs(modes.shapes[w_pos, k])))
        period = 1.0 / modes.frequencies_hz[k]
        ts = np.linspace(0.0, period, 25)
        plot.animate(s4, [s4.q0 + math.sin(2 * math.pi * t / period) * phi for t in ts], ts, Path(out) / "plate_mode.gif",
                     f"BFS plate, mode 1 ({modes.frequencies_hz[k]:.3g} Hz)", fps=12)
    return rows


if __name__ == "__main__":
    print_table(run(Path("example-output")))
