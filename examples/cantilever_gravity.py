"""Example 1 — cantilever under gravity (planar ANCF beam).

Small load: the tip deflection matches Euler–Bernoulli qL⁴/(8EI) (Hermite elements are nodally
exact for a uniform load, and the nonlinearity is O((w/L)²)). Large load: the nonlinear solution
departs from the linear one; the reference is the inextensible elastica under a uniform dead load,
solved independently as a boundary-value problem.
"""
from __future__ import annotations

from pathlib import Path


from ancfgen import Model, add_beam_line, solve_static
from ancfgen.examples import references as ref
from ancfgen.examples._report import Row, print_table, timed

# L = 1 m steel strip, 10 × 10 mm
L, E, RHO, B, H = 1.0, 2.1e11, 7850.0, 0.01, 0.01
A, I = B * H, B * H**3 / 12


def cantilever(n: int, g: float, h: float = H):
    """Clamped at x = 0, gravity g in −y; returns (system, tip node)."""
    a, i = B * h, B * h**3 / 12
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", n, (0.0, 0.0), (L, 0.0), E=E, A=a, I=i, rho=RHO)
    m.clamp(beam.first)
    m.add_gravity((0.0, -g))
    return m.build(), beam.last


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    q = RHO * A * 9.81e-3  # 1/1000 g: tip ≈ 5.5 µm, w/L ≈ 5e-6
    w_eb = ref.eb_cantilever_uniform_tip(q, L, E * I)
    for n in (8, 16):
        with timed() as t:
            s, tip = cantilever(n, 9.81e-3)
            r = solve_static(s)
        rows.append(Row(f"gravity cantilever, small load, n={n}: tip deflection", -r.q[s.index(tip, "r", 1)], w_eb,
                        t.elapsed, "m", "vs qL⁴/(8EI)", 1e-6))
    # Large load: a thin strip (h = 1 mm) under 1 g has qL³/EI ≈ 1.1; 20 load levels of it.
    h = 0.001
    a, i = B * h, B * h**3 / 12
    qk = RHO * a * 9.81 * L**3 / (E * i)
    states, labels = [], []
    n = 16
    for factor in ((5.0,) if quick else (1.0, 5.0)):
        s, tip = cantilever(n, 9.81 * factor, h)
        with timed() as t:
            r = solve_static(s, load_steps=5)
        x_ref, y_ref = ref.elastica_uniform_load(qk * factor)
        y = -r.q[s.index(tip, "r", 1)]
        lin = ref.eb_cantilever_uniform_tip(RHO * a * 9.81 * factor, L, E * i)
        rows.append(Row(f"gravity cantilever, qL³/EI = {qk * factor:.2f}, n={n}: tip deflection / L", y / L, y_ref,
                        t.elapsed, "", f"linear theory {lin / L:.4f} ({100 * (lin / L - y_ref) / y_ref:+.0f}%)", 2e-3))
        rows.append(Row(f"gravity cantilever, qL³/EI = {qk * factor:.2f}, n={n}: tip x / L",
                        r.q[s.index(tip, "r", 0)] / L, x_ref, 0.0, "", "shortening from the nonlinear theory", 2e-3))
        states.append(r.q)
        labels.append(f"qL³/EI = {qk * factor:.2f}")
    if out is not None:
        from ancfgen import plot
        plot.deformed_shapes(s, states, labels, Path(out) / "cantilever_gravity.png",
                             "cantilever under gravity (h = 1 mm steel strip)")
    return rows


if __name__ == "__main__":
    print_table(run(Path("example-output")))
