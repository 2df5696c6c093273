"""Example 4 — natural frequencies of a cantilever.

Against the Euler–Bernoulli roots βL of 1 + cos βL cosh βL = 0 (1.875104, 4.694091, 7.854757,
10.995541), and, to round-off, against the conventional Hermite FEM beam on the same mesh: at the
straight reference the transverse block of the ANCF Jacobian is K_FEM (the paper's Section 4.2).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ancfgen import Model, add_beam_line, natural_frequencies
from ancfgen.examples import references as ref
from ancfgen.examples._report import Row, print_table, timed

L, E, RHO, B, H = 1.0, 2.1e11, 7850.0, 0.01, 0.01
A, I = B * H, B * H**3 / 12


def transverse(system, modes, component: int = 1) -> np.ndarray:
    """Frequencies of the modes that move transversely (not the axial ones)."""
    idx = [system.index(i, "r", component) for i in range(len(system.model.node_vectors))]
    keep = [k for k in range(len(modes)) if np.linalg.norm(modes.shapes[idx, k]) > 1e-6 * np.linalg.norm(modes.shapes[:, k])]
    return modes.frequencies_hz[keep]


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    n = 16
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", n, (0.0, 0.0), (L, 0.0), E=E, A=A, I=I, rho=RHO)
    m.clamp(beam.first)
    s = m.build()
    with timed() as t:
        modes = natural_frequencies(s, 8)
    f = transverse(s, modes)[:4]
    exact = ref.cantilever_frequencies_hz(4, L, E * I, RHO * A)
    fem = ref.hermite_fem_frequencies_hz(n, L, E * I, RHO * A, 4)
    for k in range(4):
        rows.append(Row(f"cantilever n={n}: mode {k + 1} frequency vs βL = {ref.cantilever_beta_L(k + 1):.6f}",
                        f[k], exact[k], t.elapsed if k == 0 else 0.0, "Hz", "discretisation error of 16 cubics (∝ h⁴)", 2e-4))
    for k in range(4):
        rows.append(Row(f"cantilever n={n}: mode {k + 1} vs Hermite FEM on the same mesh", f[k], fem[k], 0.0, "Hz",
                        "linearisation identity", 1e-9))
    if out is not None:
        from ancfgen import plot
        plot.mode_shapes(s, modes, Path(out) / "cantilever_modes.png", 4, title=f"cantilever modes (n = {n})")
    return rows


if __name__ == "__main__":
    print_table(run(Path("example-output")))
