"""The Python engine: the readable reference loops (static Newton at one load factor, the
generalized-α time loop). The drivers (runtime/solvers/static.py, runtime/solvers/dynamic.py) call them when the
native engine (runtime/engines/native/engine.py) does not apply; the tests compare the two.
"""
from __future__ import annotations

import csv
import logging
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import ConvergenceError, SingularModelError
from ..solvers.results import DynamicResult, Iteration, Progress, State
from ..solvers.schemes import THETA_MODIFIED, scheme_parameters

log = logging.getLogger("ancfgen")


def newton(system, q: np.ndarray, lam: float, *, atol: float, rtol: float, max_iter: int,
           criterion: str, rtol_residual: float, history: list, modified: bool = False,
           fresh: bool = False) -> tuple[np.ndarray, bool]:
    """Newton iterations at one load factor; returns (q, converged). ``modified``: keep the
    factorisation while the increments contract by THETA_MODIFIED (across load steps too, unless
    ``fresh``)."""
    free = system.free
    q = q.copy()
    fact = None if (fresh or not modified) else system.__dict__.get("_ancfgen_static_factor")
    refresh, inc_prev = fact is None, 0.0
    for it in range(1, max_iter + 1):
        if refresh:
            f, Kdata = system.force_and_tangent_data(q)
        else:
            f = system.internal_force(q)
        R = (f - lam * system.F_ext)[free]
        rnorm = float(np.linalg.norm(R))
        if not np.isfinite(rnorm):
            history.append(Iteration(lam, it, float("inf"), rnorm))
            system.__dict__.pop("_ancfgen_static_factor", None)
            return q, False
        if refresh:
            fact = system.pattern.factor(Kdata)
            if modified:
                system.__dict__["_ancfgen_static_factor"] = fact
        dx = fact.solve(-R)
        q[free] += dx
        scale = atol + rtol * float(np.linalg.norm(q[free]))
        inc = float(np.linalg.norm(dx)) / scale
        history.append(Iteration(lam, it, inc, rnorm))
        if not np.isfinite(inc):
            system.__dict__.pop("_ancfgen_static_factor", None)
            return q, False
        refresh = not modified or (not refresh and it > 1 and inc > THETA_MODIFIED * inc_prev)
        inc_prev = inc
        if inc <= 1.0:
            if criterion == "increment":
                return q, True
            ref = max(float(np.linalg.norm(lam * system.F_ext[free])), float(np.linalg.norm(f[free])), 1e-300)
            if float(np.linalg.norm(system.residual(q, lam))) <= rtol_residual * ref:
                return q, True
    system.__dict__.pop("_ancfgen_static_factor", None)
    return q, False


def integrate(system, t_end: float, h: float, *, rho_inf: float = 0.9, scheme: str = "generalized-alpha",
              newton: str = "modified", atol: float = 1e-10, rtol: float = 1e-10, max_iter: int = 12,
              min_step: float | None = None, outputs: Sequence[int] = (), save_every: int = 1,
              v0: np.ndarray | None = None, q0: np.ndarray | None = None, output_file: str | Path | None = None,
              progress: bool | None = None, refresh: str = "reference") -> DynamicResult:
    """The generalized-α loop of runtime/solvers/dynamic.py in Python: the readable reference engine."""
    if refresh != "reference":
        raise ValueError(f"refresh {refresh!r}: the Python engine has only the 'reference' policy")
    am, af, gamma, beta = scheme_parameters(t_end, h, scheme, rho_inf, newton)
    min_step = h / 64 if min_step is None else min_step
    free, F = system.free, system.F_ext
    M = system.M
    Mf = system.reduce(M)
    q = (system.q0 if q0 is None else np.asarray(q0, float)).copy()
    q[system.fixed_idx] = system.fixed_val
    v = np.zeros(system.n) if v0 is None else np.asarray(v0, float).copy()
    v[system.fixed_idx] = 0.0
    f = system.internal_force(q)
    # consistent initial acceleration: M a0 = F − f(q0)
    from scipy.sparse.linalg import splu
    a = np.zeros(system.n)
    a[free] = splu(Mf.tocsc()).solve((F - f)[free])
    outputs = [int(i) for i in outputs]
    labels = [system.label(i) for i in outputs]
    Qg = system.Q_gravity

    rec_t, rec_o, rec_T, rec_U, rec_V = [], [], [], [], []
    writer = fh = None
    if output_file is not None:
        fh = open(output_file, "w", newline="")
        writer = csv.writer(fh)
        writer.writerow(["t"] + labels + ["kinetic", "strain", "gravity"])

    def record(t: float) -> None:
        T = 0.5 * float(v @ (M @ v))
        U = system.strain_energy(q)
        V = -float(q @ Qg)
        rec_t.append(t); rec_o.append(q[outputs].copy()); rec_T.append(T); rec_U.append(U); rec_V.append(V)
        if writer is not None:
            writer.writerow([repr(t)] + [repr(float(x)) for x in q[outputs]] + [repr(T), repr(U), repr(V)])

    progress = (t_end / h > 20000) if progress is None else progress
    bar = Progress(t_end, progress)
    t, step_no, iters, facts, reductions = 0.0, 0, 0, 0, 0
    fact = None
    fact_h = None
    wall0 = time.perf_counter()
    record(t)
    try:
        hh = h
        while t < t_end - 1e-12 * t_end:
            hs = min(hh, t_end - t)
            c_m = (1 - am) / (beta * hs * hs)
            # predictor: q_{n+1} = q_n (so a_{n+1} follows from Newmark)
            qn, vn, an, fn = q, v, a, f
            qk = qn.copy()
            converged = False
            for it in range(1, max_iter + 1):
                ak = (qk - qn - hs * vn) / (beta * hs * hs) - (0.5 - beta) / beta * an
                need_K = newton == "full" or fact is None or fact_h != hs or it > 4
                if need_K:
                    fk, Kdata = system.force_and_tangent_data(qk)
                else:
                    fk = system.internal_force(qk)
                R = (M @ ((1 - am) * ak + am * an) + (1 - af) * fk + af * fn - F)[free]
                if need_K:
                    data = Kdata * (1 - af)
                    data += c_m * system.M_data
                    try:
                        fact = system.pattern.factor(data)
                    except SingularModelError:
                        if it == 1:  # singular at the predictor: the model itself is under-constrained
                            raise
                        fact = None  # a diverging iterate: fail the iteration, the step is reduced
                        break
                    fact_h = hs
                    facts += 1
                dx = fact.solve(-R)
                qk = qk.copy()
                qk[free] += dx
                iters += 1
                inc = float(np.linalg.norm(dx))
                if not np.isfinite(inc):
                    break
                if inc <= atol + rtol * float(np.linalg.norm(qk[free])):
                    converged = True
                    break
            if not converged:
                fact = None
                if hs / 2 < min_step:
                    raise ConvergenceError(
                        f"time step t = {t:.6g} → {t + hs:.6g} did not converge even at h = {hs:.3g} "
                        f"(min_step {min_step:.3g}); the last good state at t = {t:.6g} is kept in .state. "
                        "Try a smaller h, full Newton, or more damping (smaller rho_inf)",
                        state=State(t, qn, vn, an))
                hh = hs / 2
                reductions += 1
                log.info("Newton failed at t = %.6g; reducing the step to %.3g", t, hh)
                continue
            a_new = (qk - qn - hs * vn) / (beta * hs * hs) - (0.5 - beta) / beta * an
            v = vn + hs * ((1 - gamma) * an + gamma * a_new)
            a, q = a_new, qk
            f = system.internal_force(q)
            t += hs
            step_no += 1
            if hh < h:  # grow back towards the requested step after a reduction
                hh = min(h, 2 * hh)
            if step_no % save_every == 0 or t >= t_end - 1e-12 * t_end:
                record(t)
                if fh is not None and step_no % (50 * save_every) == 0:
                    fh.flush()
            bar.update(t)
    finally:
        if fh is not None:
            fh.close()
    return DynamicResult(np.array(rec_t), np.array(rec_o).reshape(len(rec_t), len(outputs)), labels,
                         np.array(rec_T), np.array(rec_U), np.array(rec_V), State(t, q, v, a), step_no, iters,
                         facts, reductions, time.perf_counter() - wall0)
