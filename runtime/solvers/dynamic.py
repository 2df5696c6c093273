"""Implicit time integration: generalized-α (Chung & Hulbert 1993), Newmark as a special case.

Equation of motion M q̈ + f(q) = F (M constant, F dead loads). With the spectral radius at
infinite frequency ρ∞: α_m = (2ρ∞ − 1)/(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1), γ = ½ − α_m + α_f,
β = ¼(1 − α_m + α_f)²; the balance is taken at the intermediate points
  M [(1 − α_m) a_{n+1} + α_m a_n] + (1 − α_f) f(q_{n+1}) + α_f f(q_n) = F,
with Newmark's q_{n+1} = q_n + h v_n + h²[(½ − β) a_n + β a_{n+1}],
v_{n+1} = v_n + h[(1 − γ) a_n + γ a_{n+1}]. ``scheme='newmark'`` sets α_m = α_f = 0 (γ = ½, β = ¼:
the trapezoidal rule). The iteration matrix is (1 − α_m)/(βh²) M + (1 − α_f) K.

Newton: 'full' refactors every iteration; 'modified' keeps the factorisation across iterations
and steps and refreshes it when convergence slows. A step whose Newton fails is retried with
h/2 (down to ``min_step``); then a ConvergenceError keeps the last good state.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

import numpy as np

from ..system import validate
from ..engines.native import engine as native
from ..engines import python as reference
from .results import DynamicResult, State  # noqa: F401  (re-exported: the result types live in results.py)
from .schemes import generalized_alpha, scheme_parameters  # noqa: F401

log = logging.getLogger("ancfgen")


def integrate(system, t_end: float, h: float, *, rho_inf: float = 0.9, scheme: str = "generalized-alpha",
              newton: str = "modified", atol: float = 1e-10, rtol: float = 1e-10, max_iter: int = 12,
              min_step: float | None = None, outputs: Sequence[int] = (), save_every: int = 1,
              v0: np.ndarray | None = None, q0: np.ndarray | None = None, output_file: str | Path | None = None,
              progress: bool | None = None, engine: str = "auto", refresh: str | None = None) -> DynamicResult:
    """Integrate from the reference (or ``q0``) at rest (or ``v0``) to ``t_end`` with step ``h``.

    ``outputs``: global coordinate indices to record (``system.index(node, 'r', 1)``); the energies
    are always recorded. ``output_file``: a CSV written as the run goes (an interrupted run keeps
    its rows). Convergence: ‖Δq‖ ≤ atol + rtol‖q‖ on the free coordinates.

    ``engine``: 'python' (the readable loop of runtime/engines/python.py), 'native' (the same loop in C,
    runtime/engines/native/engine.py: a banded pattern, or a sparse one with CHOLMOD), 'auto' (native when it
    can, else Python) or 'petsc' (each step a distributed SNES Newton solve under ``mpiexec -n N``,
    runtime/engines/petsc/dynamic.py: the same scheme, step control and errors; the result on every rank).
    ``refresh`` (native only): the modified-Newton refresh policy, 'reference' (the rule below),
    'contraction' (keep the matrix across steps, refresh it when ‖Δq_k‖/‖Δq_k−1‖ exceeds
    native.THETA_MAX, see runtime/engines/native/c/loops.c) or 'corotated' (the rule below, with the stale iteration
    matrix applied in each node's frame rotated since the factorisation, from r_x in the plane and
    from a slope pair in space ((r_x, r_y), or (r_y, r_z) for a beam node without r_x; r_x alone
    for a cable), see runtime/engines/native/c/loops.c;
    the cost per step stays flat in n on short elements, where the other rules refactorise more
    and more often). Default (None): 'corotated' for modified Newton with ``engine='auto'``
    when the native engine runs, else 'reference' (so ``engine='native'`` runs the
    Python engine's rule).

    A run whose energy balance is violated by more than ``validate.ENERGY_TOL`` of its largest energy
    ends with an EnergyBalanceWarning (the step is probably too large, even if Newton converged).
    """
    outputs = validate.coordinate_indices(system, outputs, "outputs")
    q0 = None if q0 is None else validate.state_vector(system, q0, "q0")
    v0 = None if v0 is None else validate.state_vector(system, v0, "v0")
    validate.system_data(system, e0=engine != "petsc")  # the PETSc engine checks its own elements'
    if refresh is None:
        refresh = "reference"
        auto_corot = engine == "auto" and newton == "modified"
    else:
        auto_corot = False
    if engine == "petsc":  # distributed over MPI ranks (runtime/engines/petsc/dynamic.py)
        if refresh not in (None, "reference"):
            raise ValueError(f"refresh {refresh!r}: the PETSc engine has only the 'reference' policy")
        from ..engines.petsc.dynamic import integrate_petsc
        res = integrate_petsc(system, t_end, h, rho_inf=rho_inf, scheme=scheme, newton=newton, atol=atol,
                              rtol=rtol, max_iter=max_iter, min_step=min_step, outputs=outputs,
                              save_every=save_every, v0=v0, q0=q0, output_file=output_file, progress=progress)
    elif engine != "python" and native.use_native(system, engine):
        res = native.integrate_native(system, t_end, h, rho_inf=rho_inf, scheme=scheme, newton=newton, atol=atol,
                                      rtol=rtol, max_iter=max_iter, min_step=min_step, outputs=outputs,
                                      save_every=save_every, v0=v0, q0=q0, output_file=output_file,
                                      progress=progress, refresh="corotated" if auto_corot else refresh)
    else:
        res = reference.integrate(system, t_end, h, rho_inf=rho_inf, scheme=scheme, newton=newton, atol=atol,
                                  rtol=rtol, max_iter=max_iter, min_step=min_step, outputs=outputs,
                                  save_every=save_every, v0=v0, q0=q0, output_file=output_file,
                                  progress=progress, refresh=refresh)
    validate.energy_balance(system, res, q0, h)
    return res
