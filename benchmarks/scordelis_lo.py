"""The Scordelis–Lo roof with the 3443 shells on a cylindrical patch (add_body_shell_cylinder), mesh convergence.

Run: python benchmarks/scordelis_lo.py  (about a minute once the kernels are compiled; ``--ns 4 8 16 32``).

The problem (Scordelis & Lo 1964; the shell obstacle course of Belytschko et al., CMAME 51 (1985) 221): R = 25, L = 50, half-angle 40°, h = 0.25,
E = 4.32e8, ν = 0, self-weight 90 per unit area; rigid diaphragms at the curved ends (u_y = u_z = 0 there, with the
slope along the edge and the director's y, z components: the diaphragm is rigid in its plane), straight edges free.
The reference value of the vertical deflection at the midpoint of a free edge is 0.3024 (MacNeal & Harder 1985
give 0.3086 from deep-shell theory). A quarter (n × n elements)
is modelled with its two symmetry planes (tests/integration/test_fp_shell_cylinder.py has the same boundary
conditions). The reference is stress-free through e0 = e(q0) (the only curved reference of the EAS/ANS shells).
Prints a Markdown table: w / 0.3024 per element and mesh, and the wall time of building and solving the model
(linear, K(q0)⁻¹F with scipy's spsolve) for the largest mesh.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "integration"))
from test_fp_shell_cylinder import W_REF, roof  # noqa: E402  (the boundary conditions, written once)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", type=int, nargs="+", default=[4, 8, 16, 32])
    ap.add_argument("--elements", nargs="+", default=["fp_shell_48", "fp_shell_48_eas", "fp_shell_48_ans_eas"])
    args = ap.parse_args()
    roof(args.elements[0], 2)  # compile / load the kernels before timing
    print("| element | " + " | ".join(f"n = {n}" for n in args.ns) + f" | time at n = {args.ns[-1]} |")
    print("|---|" + "---:|" * (len(args.ns) + 1))
    for el in args.elements:
        roof(el, 2)
        cells = []
        for n in args.ns:
            t0 = time.perf_counter()
            w = roof(el, n)
            dt = time.perf_counter() - t0
            cells.append(f"{w / W_REF:.4f}")
        print(f"| {el} | " + " | ".join(cells) + f" | {dt:.2f} s |", flush=True)


if __name__ == "__main__":
    main()
