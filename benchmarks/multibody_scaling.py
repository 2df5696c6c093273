"""Per-step cost of a constrained chain against its length: a flexible pendulum (planar_beam_gi,
n elements) hung from a revolute joint kept by a multiplier, 20 steps of generalized-α, full
Newton. Prints the time per step of the time loop (the engine's set-up excluded: it is made once
per system) and the exponent between consecutive sizes (the issue's target: ≤ 1.05 from 16 to 1024
elements).

    python benchmarks/multibody_scaling.py [--quick]
"""
from __future__ import annotations

import math
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ancfgen.runtime.meshes.beams import add_beam_line  # noqa: E402
from ancfgen.runtime.model import Model  # noqa: E402
from ancfgen.runtime.multibody import joints  # noqa: E402
from ancfgen.runtime.solvers.dynamic import integrate  # noqa: E402


def per_step(n: int, steps: int = 20, h: float = 1e-3) -> tuple[float, float]:
    m = Model(2)
    beam = add_beam_line(m, "planar_beam_gi", n, (0.0, 0.0), (1.2, 0.0), E=0.7e6, A=0.0018, I=1.215e-8, rho=5540)
    m.add_gravity((0.0, -9.81))
    joints.revolute(m, None, beam.nodes[0], (0.0, 0.0))
    s = m.build()
    integrate(s, h, h, rho_inf=0.9, newton="full")  # the engine's set-up (C structs, band ordering) once
    best = math.inf
    for _ in range(3):  # the time loop itself (res.wall_time), best of three on a shared machine
        res = integrate(s, steps * h, h, rho_inf=0.9, newton="full")
        best = min(best, res.wall_time)
    return best / steps, res.newton_iterations / steps


def main(argv: list[str]) -> int:
    ns = (16, 64, 256) if "--quick" in argv else (16, 64, 256, 1024)
    print(f"{'n':>6} {'ms/step':>9} {'iterations/step':>16} {'exponent':>9}")
    prev = None
    for n in ns:
        t, it = per_step(n)
        e = "" if prev is None else f"{math.log(t / prev[1]) / math.log(n / prev[0]):.3f}"
        print(f"{n:>6} {1e3 * t:>9.3f} {it:>16.2f} {e:>9}")
        prev = (n, t)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
