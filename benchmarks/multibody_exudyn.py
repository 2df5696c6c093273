"""The flexible slider-crank (ancfgen.examples.slider_crank) and the spin-up of Simo & Vu-Quoc
(ancfgen.examples.spin_up) side by side with Exudyn, one run.

For each number of elements: the largest difference of the output history (the rod's mid-span
deflection, the tip's deflection in the rotating frame), relative to its largest value, and the wall times of each side from scratch — model + build
(Exudyn: model + Assemble) and the solve — with their ratios (> 1: ancfgen faster). Both sides:
generalized-α ρ∞ = 0.9 (Arnold–Brüls, index 3), full Newton, increment criterion 1e-10, fixed
step h, one thread; each side from scratch (a fresh model every run), best of 3 (--quick) or 5 runs,
interleaved.

    python benchmarks/multibody_exudyn.py [--quick]
"""
from __future__ import annotations

import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from ancfgen.examples import slider_crank, spin_up  # noqa: E402


def _best(runs: list[dict]) -> dict:
    """The last run's outputs with each phase's best time over the runs."""
    out = dict(runs[-1])
    for k in ("build", "solve"):
        out[k] = min(r[k] for r in runs)
    return out


def _table(title: str, module, ns, h: float, t_end: float, repeat: int) -> None:
    print(f"{title}, h = {h:g}, t_end = {t_end:g} s ({int(round(t_end / h))} steps), best of {repeat} interleaved")
    print(f"{'n':>4} {'max |Δ|/max|out|':>17} {'ours build':>11} {'ours solve':>11} {'Exudyn build':>13} "
          f"{'Exudyn solve':>13} {'solve ratio':>12} {'end-to-end ratio':>17}")
    for n in ns:
        mine, yours = [], []
        try:
            for _ in range(repeat):  # interleaved, so that a change of the machine's load hits both sides
                mine.append(module.simulate(n, h, t_end))
                yours.append(module.simulate_exudyn(n, h, t_end))
        except ImportError:
            print(f"{n:>4} (Exudyn is not installed: pip install exudyn)")
            continue
        ours, theirs = _best(mine), _best(yours)
        d = np.abs(ours["deflection"] - theirs["deflection"]).max() / np.abs(theirs["deflection"]).max()
        e2e = (theirs["build"] + theirs["solve"]) / (ours["build"] + ours["solve"])
        print(f"{n:>4} {d:>17.2e} {ours['build']:>10.3f}s {ours['solve']:>10.3f}s {theirs['build']:>12.3f}s "
              f"{theirs['solve']:>12.3f}s {theirs['solve'] / ours['solve']:>12.3f} {e2e:>17.3f}")


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    ns, repeat = (4, 16, 64), 3 if quick else 5
    _table("flexible slider-crank", slider_crank, ns, 1e-4, 0.01 if quick else 0.04, repeat)
    _table("spin-up (Simo & Vu-Quoc)", spin_up, ns, 0.01, 1.0 if quick else 4.0, repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
