"""Every check on one element, in order, each group guarded: a kernel that crashes or returns NaN
fails its own checks and the run goes on, so one report always covers every invariant."""
from __future__ import annotations

from typing import Callable

import numpy as np

from .check_framework import Check, Subject, prepare, random_states
from .checks_definition import check_completeness, check_definition, check_kronecker, check_load, check_mass
from .checks_kernels import check_finite_differences, check_reference
from .checks_linear import check_frequencies, check_linear, check_rigid

# (label, check ids) of each group, in the order run_checks runs them: for progress reports
STAGES = [("definition and source", ["definition", "source"]), ("Kronecker property", ["kronecker"]),
          ("completeness", ["completeness"]), ("mass", ["mass_symbolic", "mass_kernel"]),
          ("load", ["load_symbolic", "load_kernel"]), ("rigid motions", ["rigid_energy", "rigid_force"]),
          ("K_FEM at the reference", ["linear_transverse", "linear_inplane"]), ("frequencies", ["frequencies"]),
          ("finite differences", ["fd_force", "fd_jacobian", "symmetry"]),
          ("kernels vs pre-CSE formulas",
           [f"reference_{k}" for k in ("energy", "force", "jacobian", "measures", "mass_load", "shape")])]


def run_checks(s: Subject, seed: int, on_check: Callable[[Check], None] | None = None,
               on_stage: Callable[[int, int, str], None] | None = None) -> list[Check]:
    """Every check on one element. ``on_check(check)`` is called as each result is known and
    ``on_stage(k, n, label)`` before each of the n groups starts (progress reports)."""
    rng = np.random.default_rng(seed)
    results: list[Check] = []
    stage = iter(enumerate(STAGES, 1))

    def emit(checks: list[Check]) -> None:
        results.extend(checks)
        for c in checks:
            if on_check is not None:
                on_check(c)

    def guarded(fn: Callable[[], list[Check]], ids: list[str]) -> None:
        k, (label, _) = next(stage)
        if on_stage is not None:
            on_stage(k, len(STAGES), label)
        try:
            checks = fn()
        except Exception as exc:  # a broken kernel (NaN, crash in a solver) fails its checks, not the report
            msg = f"raised {type(exc).__name__}: {exc}".splitlines()[0]
            checks = [Check(i, i, "fail", float("nan"), "≤", None, "", msg) for i in ids]
        emit(checks)

    guarded(lambda: check_definition(s), STAGES[0][1])
    try:
        prepare(s)
    except Exception as exc:
        emit([Check("prepare", "evaluate the kernels at the reference state", "fail", None, detail=
                    f"raised {type(exc).__name__}: {exc}".splitlines()[0])])
        return results
    states = random_states(s, rng)
    guarded(lambda: check_kronecker(s), STAGES[1][1])
    guarded(lambda: check_completeness(s), STAGES[2][1])
    guarded(lambda: check_mass(s), STAGES[3][1])
    guarded(lambda: check_load(s, rng), STAGES[4][1])
    guarded(lambda: check_rigid(s, rng), STAGES[5][1])
    guarded(lambda: check_linear(s), STAGES[6][1])
    guarded(lambda: check_frequencies(s), STAGES[7][1])
    guarded(lambda: check_finite_differences(s, states), STAGES[8][1])
    guarded(lambda: check_reference(s, states, rng), STAGES[9][1])
    return results
