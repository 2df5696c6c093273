"""The native engine's C loops against the shared loops of runtime/solvers/ over the same engine's
C primitives: whether each fast path earns its place (the rule: keep a C loop only where the
shared loop costs more than 5 % more).

    python benchmarks/fast_paths.py [--reps 5]

Prints one row per case: the best of ``--reps`` runs of each side on the same built system
(kernels compiled, engine context built before timing), their ratio, and the iteration counts
(equal by tests/runtime/engines/test_fast_paths.py).
"""
from __future__ import annotations

import argparse
import time

from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.mesh import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge
from ancfgen.runtime.static import solve_static


def cantilever(n: int):
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", n, (0, 0), (1.0, 0), E=2.1e11, A=1e-4, I=1e-4 ** 2 / 12, rho=7850)
    m.clamp(beam.first)
    m.add_gravity((0, -9.81))
    return m.build()


def pendulum(n: int):
    m = Model(2)
    beam = add_beam_line(m, "planar_beam", n, (0, 0), (1.2, 0), E=0.7e6, A=0.0018, I=1.215e-8, rho=5540.0)
    m.pin(beam.first)
    m.add_gravity((0, -9.81))
    return m.build()


def plate(n: int):
    m = Model(3)
    mesh = add_plate_rectangle(m, "acm_plate", n, n, 1.0, 1.0, E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
    clamp_edge(m, mesh, "left")
    m.add_gravity((0, 0, -9.81))
    return m.build()


CASES = [
    ("static cantilever n=16, 2 load steps", lambda: cantilever(16), lambda s: solve_static(s, load_steps=2, engine="native")),
    ("static cantilever n=256, modified", lambda: cantilever(256),
     lambda s: solve_static(s, load_steps=2, engine="native", newton="modified")),
    ("static ACM plate 16x16 (CHOLMOD)", lambda: plate(16), lambda s: solve_static(s, engine="native")),
    ("dynamic pendulum n=16, 0.5 s, h=1e-3", lambda: pendulum(16),
     lambda s: integrate(s, 0.5, 1e-3, engine="native", refresh="reference")),
    ("dynamic pendulum n=256, 0.1 s, h=1e-3", lambda: pendulum(256),
     lambda s: integrate(s, 0.1, 1e-3, engine="native", refresh="reference")),
    ("dynamic ACM plate 8x8, 0.02 s, h=1e-3", lambda: plate(8),
     lambda s: integrate(s, 0.02, 1e-3, engine="native", refresh="reference")),
]


def best(run, s, reps: int) -> tuple[float, object]:
    out, ts = None, []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = run(s)
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def iterations(r) -> int:
    return r.newton_iterations if hasattr(r, "newton_iterations") else r.iterations


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    print(f"| case | C loop ms | shared loop ms | shared / C | iterations (C, shared) |")
    print("|---|---:|---:|---:|---|")
    for label, build, run in CASES:
        s = build()
        run(s)  # compile, build the context
        tc, rc = best(run, s, args.reps)
        s.engines["native"].use_fast_paths = False
        ts, rs = best(run, s, args.reps)
        print(f"| {label} | {1e3 * tc:.2f} | {1e3 * ts:.2f} | {ts / tc:.2f} | {iterations(rc)}, {iterations(rs)} |",
              flush=True)


if __name__ == "__main__":
    main()
