"""ancfgen's fp_beam3d_18_ecm against Exudyn's ObjectANCFBeam: the same 18-DOF kinematics, side by side.

    python benchmarks/compare_exudyn_beam3d.py [--reps 5] [--quick] [--ns 16 64 256] [--json out.json]

Both elements interpolate r(x, y, z) = Σ_k N_k(x) (r_k + y r_y,k + z r_z,k) with N linear along the axis:
two nodes × (r, r_y, r_z). The energies differ, and no setting makes them equal:

- ancfgen ``fp_beam3d_18_ecm``: St. Venant–Kirchhoff continuum over the b × h section (Green–Lagrange
  strain of F = [r_x, r_y, r_z]), with the Poisson split (Poisson terms on the centre line), Cowper's k
  on the transverse shear moduli and the transverse shear at one axial point; 2 × 2 × 2 points for the
  rest. Exact force and Jacobian kernels from sympy.
- Exudyn ``ObjectANCFBeam``: a structural energy, ½ Σ k_i κ_i² (twist and curvatures from the section
  frame, one Gauss point) + ½ Σ K_i γ_i² (axial and shear strains t_i·r_x − δ_i1, one point) + a penalty
  on the section deformation ½ (r_y·r_y − 1), ½ (r_z·r_z − 1), ½ r_y·r_z (Lobatto end points), with the
  section data below; its Jacobian by finite differences (CObjectANCFBeam.cpp, Exudyn 1.11 source; the
  1.13.6 documentation describes the same element and says it "requires further development and tests").
  Section data chosen to match ours in the small-strain limit: diag(EA, kGA, kGA, kGJ_p, EI_y, EI_z),
  J_p = I_y + I_z (our linear section field twists with k G J_p, see docs/fully_parameterised.md),
  mass ρA per length, rotary inertia ρ diag(J_p, I_y, I_z) (ours: the exact ∫ ρ SᵀS dV). Exudyn's mass
  matrix is singular: it gives the slopes inertia only through the section's angular velocity, so the
  three section-deformation coordinates of each node have no mass (rank 18 of 27 on two elements,
  measured with exudyn.solver.ComputeLinearizedSystem). Its dynamic solver then reports "System Jacobian
  seems to be singular / not invertible! … using zero initial accelerations", and its pendulum converges
  slowly to ours: tip x at 0.5 s = 0.0103 m (n = 16, h = 1e-3) and 0.0628 m (n = 64, h = 2.5e-4)
  against ours 0.0807 m and 0.0812 m (tip z within 0.7 %). So in dynamics the accuracy columns differ
  by more than the energies' difference; the ratio is at equal n and h, not at equal accuracy, which
  favours Exudyn.

So the accuracy column compares each side with an independent reference: the inextensible elastica
(ancfgen.examples.references.elastica_tip_load, agreeing with Mattiasson's table) for the static case;
for the dynamic one, a converged reference computed with ancfgen (the same element at 4n elements and h/4;
its own difference from the next coarser reference is printed), so the dynamic "error" of Exudyn is its
distance from our converged solution, which includes the difference of the energies at that mesh.

Cases (same settings on both sides as in benchmarks/exudyn_cases.py: sparse solver, one thread, no output
files, Newton increment criterion ‖Δq‖ ≤ 1e-10 (+ 1e-10 ‖q‖ on our side; Exudyn residualMode = 1 with
absolute = relative = 1e-10)):

- static: steel cantilever L = 1 m, 10 × 10 mm (L/h = 100), E = 2.1e11, ν = 0.3, clamped (r, r_y, r_z of
  node 0 fixed; Exudyn: the same 9 coordinates by CoordinateConstraints), a dead tip force P = EI/L² along
  z, one load step. Exudyn's finite-difference Jacobian does not reach 1e-10 on the increment at n ≥ 64
  (it converges linearly and cuts the load step, 291 iterations at n = 64), so its row is also given at
  1e-8, the tolerance it reaches (a criterion looser than ours, in its favour).
- dynamic: a pendulum L = 1.2 m, 20 × 20 mm, E = 1e8, ν = 0.3, ρ = 5540, pinned at x = 0 (r of node 0
  fixed), released horizontally under gravity −z; generalized-α ρ∞ = 0.9, h = 1e-3, 0.5 s, modified
  Newton on both sides (Exudyn's default; ours with its default co-rotated refresh); Exudyn at 1e-10
  and, for the same reason as above, 1e-8.

Only the solve is timed (ancfgen: solve_static / integrate on a freshly built system; Exudyn:
SolveSystem after Assemble); runs alternate Exudyn, ancfgen, Exudyn, …; the table shows medians over
``--reps`` runs after a warm-up and the ratio Exudyn / ancfgen (target ≥ 5).

The development machine is shared (load 4–8 on 2 cores): run this on a quiet machine for the figures;
``--quick`` (n = 16, 2 reps) is a smoke run.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from ancfgen.runtime.body_beam import add_body_beam_line  # noqa: E402
from ancfgen.runtime.dynamic import integrate  # noqa: E402
from ancfgen.runtime.model import Model  # noqa: E402
from ancfgen.runtime.static import solve_static  # noqa: E402

ELEMENT = "fp_beam3d_18_ecm"
NU = 0.3
KAPPA = 10 * (1 + NU) / (12 + 11 * NU)  # Cowper, rectangle: the k of the _ecm element
STATIC = dict(L=1.0, b=0.01, h=0.01, E=2.1e11, rho=7850.0)
PEND = dict(L=1.2, b=0.02, h=0.02, E=1e8, rho=5540.0)
G_ACC, H_STEP, T_END, RHO_INF = 9.81, 1e-3, 0.5, 0.9


def _ei(d: dict) -> float:
    return d["E"] * d["b"] * d["h"] ** 3 / 12


# ----------------------------------------------------------------------------------------------- ancfgen
def anc_model(n: int, d: dict, pinned: bool):
    m = Model(3)
    mesh = add_body_beam_line(m, ELEMENT, n, (0.0, 0.0, 0.0), (d["L"], 0.0, 0.0), b=d["b"], h=d["h"], E=d["E"],
                              nu=NU, rho=d["rho"])
    if pinned:
        m.fix(mesh.first, "r")
        m.add_gravity((0.0, 0.0, -G_ACC))
    else:
        m.clamp(mesh.first)
        m.add_nodal_force(mesh.last, (0.0, 0.0, _ei(d) / d["L"] ** 2))
    s = m.build()
    return s, [s.index(mesh.last, "r", c) for c in (0, 2)]


def anc_static(n: int) -> dict:
    s, tip = anc_model(n, STATIC, False)
    t0 = time.perf_counter()
    r = solve_static(s)
    t = time.perf_counter() - t0
    return dict(time_s=t, tip=[float(r.q[i]) for i in tip], iterations=r.iterations)


def anc_pendulum(n: int, h: float = H_STEP) -> dict:
    s, tip = anc_model(n, PEND, True)
    t0 = time.perf_counter()
    r = integrate(s, T_END, h, rho_inf=RHO_INF, newton="modified", outputs=tip)
    t = time.perf_counter() - t0
    return dict(time_s=t, tip=[float(r.final.q[i]) for i in tip], iterations=r.newton_iterations,
                factorizations=r.factorizations)


# ------------------------------------------------------------------------------------------------ Exudyn
def exu_model(n: int, d: dict, pinned: bool):
    import exudyn as exu
    from exudyn.itemInterface import (CoordinateConstraint, Force, LoadMassProportional, MarkerBodyMass,
                                      MarkerNodeCoordinate, MarkerNodePosition, NodePointGround, NodePointSlope23,
                                      ObjectANCFBeam)
    L, b, h, E, rho = d["L"], d["b"], d["h"], d["E"], d["rho"]
    G, A = E / (2 * (1 + NU)), b * h
    Iy, Iz = b * h**3 / 12, h * b**3 / 12  # about the section's y (width b) and z axes
    Jp = Iy + Iz
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    sec = exu.BeamSection()
    # [EA, GA_y, GA_z, GJ, EI_y, EI_z]: bending about y (deflection along z) has EI_y = E b h³/12
    sec.stiffnessMatrix = np.diag([E * A, KAPPA * G * A, KAPPA * G * A, KAPPA * G * Jp, E * Iy, E * Iz])
    sec.massPerLength = rho * A
    sec.inertia = rho * np.diag([Jp, Iy, Iz])
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    nodes = [mbs.AddNode(NodePointSlope23(referenceCoordinates=[L * k / n, 0, 0, 0, 1, 0, 0, 0, 1]))
             for k in range(n + 1)]
    bodies = [mbs.AddObject(ObjectANCFBeam(nodeNumbers=[nodes[k], nodes[k + 1]], length=L / n, sectionData=sec))
              for k in range(n)]
    for i in range(3 if pinned else 9):  # pin: r; clamp: r, r_y, r_z
        mk = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=i))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[mg, mk]))
    if pinned:
        for bd in bodies:
            mbs.AddLoad(LoadMassProportional(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=bd)),
                                             loadVector=[0.0, 0.0, -G_ACC]))
    else:
        mt = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[-1]))
        mbs.AddLoad(Force(markerNumber=mt, loadVector=[0.0, 0.0, _ei(d) / L**2]))
    mbs.Assemble()
    return exu, mbs, nodes


def _exu_settings(tol: float):
    import exudyn_cases as ec
    s = ec._settings()
    for newton in (s.staticSolver.newton, s.timeIntegration.newton):
        newton.absoluteTolerance = newton.relativeTolerance = tol
    return s


def _exu_tip(exu, mbs, node) -> list[float]:
    p = mbs.GetNodeOutput(node, exu.OutputVariableType.Position)
    return [float(p[0]), float(p[2])]


def exu_static(n: int, tol: float = 1e-10) -> dict:
    exu, mbs, nodes = exu_model(n, STATIC, False)
    s = _exu_settings(tol)
    solver = exu.MainSolverStatic()
    t0 = time.perf_counter()
    ok = solver.SolveSystem(mbs, s)
    t = time.perf_counter() - t0
    if not ok:
        raise RuntimeError("Exudyn static solve failed")
    return dict(time_s=t, tip=_exu_tip(exu, mbs, nodes[-1]), iterations=int(solver.it.newtonStepsCount),
                load_steps=int(solver.it.currentStepIndex) - 1)


def exu_pendulum(n: int, tol: float = 1e-10) -> dict:
    exu, mbs, nodes = exu_model(n, PEND, True)
    s = _exu_settings(tol)
    import exudyn_cases as ec
    ec.generalized_alpha(s, T_END, H_STEP, RHO_INF)
    solver = exu.MainSolverImplicitSecondOrder()
    t0 = time.perf_counter()
    ok = solver.SolveSystem(mbs, s)
    t = time.perf_counter() - t0
    if not ok:
        raise RuntimeError("Exudyn dynamic solve failed")
    return dict(time_s=t, tip=_exu_tip(exu, mbs, nodes[-1]), iterations=int(solver.it.newtonStepsCount),
                jacobians=int(solver.it.newtonJacobiCount))


# ------------------------------------------------------------------------------------------------- runs
def interleaved(runs: dict, reps: int, log) -> dict:
    """runs: label → zero-argument callable returning a dict with time_s. One warm-up each, then reps rounds
    in turn; the median time and the last result."""
    out = {k: dict(times=[], result=None) for k in runs}
    for k, fn in runs.items():
        out[k]["result"] = fn()
    for _ in range(reps):
        for k, fn in runs.items():
            r = fn()
            out[k]["times"].append(r["time_s"])
            out[k]["result"] = r
    for k in out:
        out[k]["median_s"] = statistics.median(out[k]["times"])
        log(f"  {k}: {out[k]['median_s'] * 1e3:.2f} ms")
    return out


def rel_error(tip, ref, L: float) -> float:
    """‖tip − ref‖ / L: the distance of the tip (x, z) from the reference, relative to the beam length."""
    return float(np.hypot(tip[0] - ref[0], tip[1] - ref[1]) / L)


def _label(tol: float) -> str:
    return "Exudyn " + f"{tol:g}".replace("e-0", "e-")  # "Exudyn 1e-8", as in the tables above


def run(ns, reps: int, log=print, exudyn_tols=(1e-10, 1e-8)) -> dict:
    from ancfgen.examples.references import elastica_tip_load
    ref_static = elastica_tip_load(1.0)  # (x/L, δ/L) for PL²/EI = 1; L = 1
    rows = []
    for n in ns:
        log(f"static n = {n}")
        runs = {_label(t): (lambda t=t: exu_static(n, t)) for t in exudyn_tols}
        runs["ancfgen"] = lambda: anc_static(n)
        res = interleaved(runs, reps, log)
        for k in (_label(t) for t in exudyn_tols):
            rows.append(dict(case="static elastica PL²/EI = 1", n=n, exudyn=k, exu_ms=res[k]["median_s"] * 1e3,
                             anc_ms=res["ancfgen"]["median_s"] * 1e3,
                             ratio=res[k]["median_s"] / res["ancfgen"]["median_s"],
                             exu_err=rel_error(res[k]["result"]["tip"], ref_static, 1.0),
                             anc_err=rel_error(res["ancfgen"]["result"]["tip"], ref_static, 1.0),
                             exu_iter=res[k]["result"]["iterations"], anc_iter=res["ancfgen"]["result"]["iterations"]))
    for n in ns:
        if n > 64:
            continue  # the dynamic reference at 4n elements and h/4 grows too long
        log(f"pendulum n = {n}: converged reference (ancfgen, {4 * n} elements, h = {H_STEP / 4:g}) …")
        ref = anc_pendulum(4 * n, H_STEP / 4)["tip"]
        ref2 = anc_pendulum(2 * n, H_STEP / 2)["tip"]
        runs = {_label(t): (lambda t=t: exu_pendulum(n, t)) for t in exudyn_tols}
        runs["ancfgen"] = lambda: anc_pendulum(n)
        res = interleaved(runs, reps, log)
        for k in (_label(t) for t in exudyn_tols):
            rows.append(dict(case=f"pendulum {T_END:g} s, h = {H_STEP:g}", n=n, exudyn=k, exu_ms=res[k]["median_s"] * 1e3,
                             anc_ms=res["ancfgen"]["median_s"] * 1e3,
                             ratio=res[k]["median_s"] / res["ancfgen"]["median_s"],
                             exu_err=rel_error(res[k]["result"]["tip"], ref, PEND["L"]),
                             anc_err=rel_error(res["ancfgen"]["result"]["tip"], ref, PEND["L"]),
                             exu_iter=res[k]["result"]["iterations"], anc_iter=res["ancfgen"]["result"]["iterations"],
                             ref_err=rel_error(ref2, ref, PEND["L"])))
    return dict(rows=rows)


def table(rows) -> str:
    head = (f"{'case':34s} {'n':>4s} {'Exudyn':>13s} {'Exudyn ms':>10s} {'ancfgen ms':>10s} {'ratio':>7s} "
            f"{'Exudyn err':>10s} {'ancfgen err':>11s} {'iters E/a':>10s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['case']:34s} {r['n']:4d} {r['exudyn']:>13s} {r['exu_ms']:10.2f} {r['anc_ms']:10.2f} "
                     f"{r['ratio']:6.1f}x {r['exu_err']:10.2e} {r['anc_err']:11.2e} {r['exu_iter']:>5d}/{r['anc_iter']:<4d}")
    refs = [r for r in rows if "ref_err" in r]
    if refs:
        lines.append("dynamic reference: ancfgen at 4n elements, h/4; its distance from the run at 2n, h/2: "
                     + ", ".join(f"n = {r['n']}: {r['ref_err']:.1e}" for r in refs[::2]))
    lines.append("err: distance of the tip (x, z) from the reference / L (static: the elastica)")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--ns", type=int, nargs="+", default=[16, 64, 256])
    p.add_argument("--quick", action="store_true", help="n = 16, 2 repetitions")
    p.add_argument("--exudyn-tols", type=float, nargs="+", default=[1e-10, 1e-8],
                   help="Exudyn's Newton tolerances to run (at n = 256 its static case at 1e-10 runs for "
                        "more than 10 minutes; 1e-8 alone gives the row)")
    p.add_argument("--json")
    a = p.parse_args(argv)
    ns, reps = ([16], 2) if a.quick else (a.ns, a.reps)
    if reps < 1 or any(n < 1 for n in ns):
        p.error("--reps and every n must be ≥ 1")
    try:
        import exudyn  # noqa: F401
    except ImportError:
        print("Exudyn is not installed: pip install exudyn==1.13.6 (the [bench] extra)", file=sys.stderr)
        return 2
    out = run(ns, reps, log=lambda s: print(s, file=sys.stderr), exudyn_tols=a.exudyn_tols)
    print(table(out["rows"]))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
