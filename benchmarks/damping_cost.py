"""The cost of a damped time step against the undamped one, same model, same run, interleaved.

    python benchmarks/damping_cost.py [--n 64] [--reps 5] [--t-end 0.2] [--h 1e-3]

The flexible pendulum of exudyn_cases.py (planar_beam_gi, n elements, released horizontal) for t_end with
generalized-α ρ∞ = 0.9 and modified Newton, on the native engine's C loop (``engine='auto'``: its default
co-rotated refresh) and on the Python engine:
undamped, with Rayleigh damping (α_M M + β_K K(q0): constant, symmetric), and with Kelvin–Voigt damping
of both terms (the generated kernels: ∂D/∂q is not symmetric, so the band LU replaces LDLᵀ). The runs
alternate the three variants; the table shows the median of ``--reps`` runs (after a warm-up) per step
and the ratio to the undamped run (the issue's target: ≤ 1.3).
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from ancfgen.runtime.meshes.beams import add_beam_line  # noqa: E402
from ancfgen.runtime.model import Model  # noqa: E402
from ancfgen.runtime.solvers.dynamic import integrate  # noqa: E402

PEND = dict(L=1.2, A=0.0018, I=1.215e-8, E=0.7e6, rho=5540.0)


def system(n: int, variant: str):
    m = Model(2)
    beam = add_beam_line(m, "planar_beam_gi", n, (0.0, 0.0), (PEND["L"], 0.0), E=PEND["E"], A=PEND["A"],
                         I=PEND["I"], rho=PEND["rho"])
    m.pin(beam.first)
    m.add_gravity((0.0, -9.81))
    if variant == "rayleigh":
        m.add_rayleigh_damping(0.3, 1e-4)
    elif variant == "kelvin-voigt":
        m.add_material_damping(m.element_sets[0], {"axial": 2e-3, "bending": 5e-2})
    return m.build()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=0.2)
    ap.add_argument("--h", type=float, default=1e-3)
    a = ap.parse_args(argv)
    variants = ("undamped", "rayleigh", "kelvin-voigt")
    print(f"flexible pendulum, planar_beam_gi, n = {a.n}, h = {a.h:g}, t_end = {a.t_end:g}, ρ∞ = 0.9, modified "
          f"Newton; median of {a.reps} runs (µs per step)")
    print("| engine | variant | µs / step | Newton its | factorisations | ratio to undamped |")
    print("|---|---|---:|---:|---:|---:|")
    for engine in ("auto", "python"):  # 'auto' runs the native engine's C loop where it is built
        systems = {v: system(a.n, v) for v in variants}
        times = {v: [] for v in variants}
        last = {}
        for rep in range(a.reps + 1):
            for v in variants:
                t0 = time.perf_counter()
                r = integrate(systems[v], a.t_end, a.h, rho_inf=0.9, engine=engine)
                if rep:  # the first round warms up (the native context, the kernels' cache)
                    times[v].append((time.perf_counter() - t0) / r.steps)
                last[v] = r
        base = statistics.median(times["undamped"])
        for v in variants:
            med = statistics.median(times[v])
            r = last[v]
            print(f"| {'native (auto)' if engine == 'auto' else engine} | {v} | {1e6 * med:.1f} | {r.newton_iterations} | {r.factorizations} | {med / base:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
