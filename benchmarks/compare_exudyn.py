"""ancfgen and Exudyn side by side: the same problems, interleaved runs, one table.

    python benchmarks/compare_exudyn.py [--reps 5] [--quick] [--json out.json] [--plot out.png]
                                        [--no-exudyn] [--skip scaling profile ...]

Every case is built on both sides outside the timer; only the solve call is timed
(``solve_static`` / ``integrate`` / ``natural_frequencies`` on a freshly built ancfgen system —
so the per-system set-up of the native engine is inside the timer, as Exudyn's solver
initialisation is inside ``SolveSystem`` — and Exudyn's ``SolveSystem`` /
``ComputeODE2Eigenvalues``, see exudyn_cases.py). The runs alternate Exudyn, ancfgen (like with
like), ancfgen (paper formulation), Exudyn, … so that a change of the machine's load hits both
sides; the table shows the median and the min–max of ``--reps`` runs (after one warm-up) and the
speed-up = Exudyn median / ancfgen median (the issue-7 target is ≥ 2).

Like with like. Exudyn's ``ObjectANCFCable2D`` uses ε = |r'| − 1 and the material curvature
κ = e3·(r'×r'')/|r'|² (Gerstmayr–Irschik 2008), 5 Gauss points for the axial and 3 for the
bending term (``useReducedOrderIntegration = 0``: "Gauss order 9 / order 5", checked in its
CObjectANCFCable2D source). ``planar_beam_gi`` is that energy with the same shape functions and
points, so its results must equal Exudyn's to solver tolerance; ``planar_beam`` (the paper's
Green strain and κ = e3·(r'×r'')/|r'|³) is shown beside it with the expected difference. Plates:
``acm_plate`` (36 DOF, Kirchhoff, exact curvature n·r_ij; 4 × 4 membrane, 3 × 3 bending points)
against ``ObjectANCFThinPlate`` (36 DOF, the same 12-term ACM interpolation; 5 × 5 points).

Convergence (both sides, stated in the table): Newton increment criterion with 1e-10 —
ancfgen ‖Δq‖ ≤ 1e-10 + 1e-10‖q‖ on the free coordinates; Exudyn ``newton.residualMode = 1``,
absolute = relative = 1e-10 (‖Δq‖ ≤ 1e-10, or ≤ 1e-10‖Δq₁‖); sparse solver (EigenSparse), one
thread, no output files (exudyn_cases.py has the details and the pitfalls).

Sections: the side-by-side table; kernel throughput per element (ancfgen's batched kernels;
Exudyn exposes no element kernels, so its figures are per element per Newton iteration from its
own solver timers, which include its assembly); scaling of the cost per static iteration and per
dynamic step with n (n = 64 … 4096, fitted log–log exponent); a profile of where the time goes
on both sides. ``--json`` writes everything, ``--plot`` draws time against n for both codes.
``--smoke`` (used by tests/integration/test_bench_smoke.py) runs the smallest case of each kind once.
"""
from __future__ import annotations

import os

# One BLAS thread (the eigenvalue solvers call LAPACK/ARPACK), like Exudyn's single solver thread;
# effective only if numpy is not imported yet, i.e. when run as a script.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from typing import Any, Callable  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import bench_kernels  # noqa: E402
import bench_runtime  # noqa: E402
import exudyn_cases as ec  # noqa: E402  (imports exudyn only when a case runs)

from ancfgen.runtime.dynamic import integrate  # noqa: E402
from ancfgen.runtime.eigen import natural_frequencies  # noqa: E402
from ancfgen.runtime.static import solve_static  # noqa: E402

GI, PAPER = "planar_beam_gi", "planar_beam"
# clamp of the cantilevers on both sides: Exudyn's convention (x, y and the y-slope of node 0 fixed,
# the x-slope free); the fully clamped r_x = (1, 0) of Model.clamp also fixes the stretch at the root,
# which changes the tip-loaded elastica by ~1e-5 m at n = 16
CLAMP = "exudyn"
CRITERION = "increment 1e-10 (abs = rel)"
H, T_END, RHO_INF = 1e-3, 1.0, 0.9
# clamped square steel plate under its weight (a uniform dead load q = ρ h g normal to the plate)
PLATE = dict(a=1.0, E=2.1e11, nu=0.3, h=0.01, rho=7850.0)
# w_max = α q a⁴ / D of the clamped square Kirchhoff plate (Timoshenko & Woinowsky-Krieger, Table 35)
CLAMPED_PLATE_ALPHA = 0.00126532
# Exudyn's per-element figures measured earlier on this machine type (its solver timers), for the record
EXUDYN_NOTES = {"jacobian_us_per_element": (2.2, 3.0), "residual_us_per_element": 0.4,
                "newton_iteration_us_per_element": 6.0}
TARGETS = {"speedup_min": 2.0, "kernel_force_us": 0.15, "kernel_force_jacobian_us": 0.8, "exponent_max": 1.05}
# scaling: |exponent of the medians − exponent of the minima| above which the run is flagged as
# disturbed by other load (rerun it on a quiet machine)
NOISY_EXPONENT_GAP = 0.03
SCALING_ROUNDS_MIN = 7  # rounds of the scaling series (at least; --reps if larger)


def _has_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ImportError:
        return False


def exudyn_available() -> bool:
    """True when ``import exudyn`` works (a broken or absent install means: ancfgen side only)."""
    if importlib.util.find_spec("exudyn") is None:
        return False
    try:
        import exudyn  # noqa: F401
    except ImportError:
        return False
    return True


# ------------------------------------------------------------------------------------------ sides
def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    r = fn()
    return time.perf_counter() - t0, r


def anc_static(n: int, element: str, tip_load: float | None = None):
    """Static cantilever (steel strip of bench_runtime): gravity, or a dead tip force P (no gravity)."""
    def run():
        s, iy = bench_runtime.cantilever(n, element, CLAMP, None if tip_load is None else (0.0, -tip_load))
        ix = iy - 1
        t, r = _timed(lambda: solve_static(s))
        return t, dict(value=[float(r.q[ix]), float(r.q[iy])], iterations=r.iterations)
    return run


def anc_static_warm(n: int, element: str):
    """Repeated solves on one built system (the engine's per-system set-up done once): the cost of
    the Newton iterations alone, for the per-iteration scaling and the profile."""
    s, iy = bench_runtime.cantilever(n, element, CLAMP)
    solve_static(s)

    def run():
        t, r = _timed(lambda: solve_static(s))
        return t, dict(value=[float(r.q[iy - 1]), float(r.q[iy])], iterations=r.iterations)
    return run


def anc_pendulum(n: int, element: str, newton: str, refresh: str | None = None):
    """refresh None: the runtime's default (modified Newton: the co-rotated iteration matrix)."""
    def run():
        s, out = bench_runtime.pendulum(n, element)
        t, r = _timed(lambda: integrate(s, T_END, H, rho_inf=RHO_INF, newton=newton, outputs=out, refresh=refresh))
        return t, dict(value=[float(r.final.q[out[0]]), float(r.final.q[out[1]])], iterations=r.newton_iterations,
                       factorizations=r.factorizations, steps=r.steps, energy_drift_max_J=r.energy_drift())
    return run


def anc_eigen(n: int, element: str):
    def run():
        s, _ = bench_runtime.cantilever(n, element, CLAMP)
        t, md = _timed(lambda: natural_frequencies(s, 4))
        return t, dict(value=[float(f) for f in md.frequencies_hz])
    return run


def plate_system(n: int, element: str = "acm_plate"):
    from ancfgen.runtime.model import Model
    from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge
    p = PLATE
    m = Model(3)
    pm = add_plate_rectangle(m, element, n, n, p["a"], p["a"], E=p["E"], nu=p["nu"], h=p["h"], rhoh=p["rho"] * p["h"])
    for edge in ("left", "right", "bottom", "top"):
        clamp_edge(m, pm, edge)
    m.add_gravity((0.0, 0.0, -ec.G))
    s = m.build()
    return s, s.index(pm.node_at(p["a"] / 2, p["a"] / 2), "r", 2)


def anc_plate(n: int, element: str = "acm_plate"):
    def run():
        s, iz = plate_system(n, element)
        t, r = _timed(lambda: solve_static(s))
        return t, dict(value=[float(r.q[iz] - s.q0[iz])], iterations=r.iterations)
    return run


def exu_static(n: int, tip_k: float | None = None):
    def run():
        r = ec.static_gravity_cantilever(n) if tip_k is None else ec.tip_loaded_elastica(n, tip_k)
        return r["time_s"], dict(value=list(r["tip"]), iterations=r["newton_iterations"])
    return run


def exu_pendulum(n: int, newton: str):
    def run():
        r = ec.flexible_pendulum(n, newton, h=H, t_end=T_END, rho_inf=RHO_INF)
        return r["time_s"], dict(value=list(r["tip"]), iterations=r["newton_iterations"], jacobians=r["jacobians"],
                                 energy_drift_end_J=r["energy_drift_J"])
    return run


def exu_eigen(n: int, sparse: bool):
    def run():
        r = ec.cantilever_eigenfrequencies(n, 4, sparse=sparse)
        return r["time_s"], dict(value=list(r["frequencies_hz"]))
    return run


def exudyn_plate(n: int, timers: bool = False) -> dict[str, Any]:
    """Clamped square plate (every coordinate of the edge nodes fixed, as ancfgen's clamp_edge) under
    its weight, ``ObjectANCFThinPlate`` elements from ``exudyn.shells.ShellMesh`` (default 5 × 5 Gauss
    points), one load step; returns the time of ``SolveSystem`` and the centre deflection."""
    exu = ec._exu()
    import exudyn.itemInterface as eii
    from exudyn.shells import AddClampToGround, ShellMesh
    p = PLATE
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    a = p["a"]
    sm = ShellMesh(vertices=[[0, 0, 0], [a, 0, 0], [a, a, 0], [0, a, 0]], numberOfElementsX=n, numberOfElementsY=n,
                   youngsModulus=p["E"], poissonsRatio=p["nu"], density=p["rho"], thickness=p["h"])
    sm.CreateANCFThinPlateElements(mbs)
    for e in sm.elementNumbers:
        mk = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=e))
        mbs.AddLoad(eii.LoadMassProportional(markerNumber=mk, loadVector=[0.0, 0.0, -ec.G]))
    for nd in sm.boundaryNodeNumbers["all"]:
        AddClampToGround(mbs, nd)
    mbs.Assemble()
    s = ec._settings()
    s.show.computationTime = timers
    solver = exu.MainSolverStatic()
    t, ok = _timed(lambda: solver.SolveSystem(mbs, s))
    if not ok:
        raise RuntimeError("Exudyn plate solve failed")
    centre = sm.nodeNumbers[(n // 2) + (n // 2) * (n + 1)]
    w = float(mbs.GetNodeOutput(centre, exu.OutputVariableType.Displacement)[2])
    out = dict(time_s=t, w=w, **ec._iterations(solver))
    if timers:
        out["timer"] = _timer_dict(solver)
    return out


def exu_plate(n: int):
    def run():
        r = exudyn_plate(n)
        return r["time_s"], dict(value=[r["w"]], iterations=r["newton_iterations"])
    return run


def _timer_dict(solver) -> dict[str, float]:
    t = solver.timer
    keys = ("total", "jacobianODE2", "factorization", "ODE2RHS", "newtonIncrement", "AERHS", "jacobianAE",
            "massMatrix", "integrationFormula", "postNewton")
    return {k: float(getattr(t, k)) for k in keys if hasattr(t, k)}


# ------------------------------------------------------------------------------------------ cases
@dataclass
class Case:
    case: str  # kind: static_gravity, elastica_k10, pendulum_modified, ...
    n: int
    quantity: str  # what "result" is
    sides: dict[str, Callable[[], tuple[float, dict]]]  # label → run(); labels: exudyn[:variant], planar_beam_gi, …
    reference: dict[str, Any] = field(default_factory=dict)  # independent reference values per formulation
    reps: int | None = None  # override for expensive cases
    note: str = ""


def _refs():
    from ancfgen.examples import references as ref
    return ref


def build_cases(quick: bool, smoke: bool, with_exudyn: bool) -> list[Case]:
    ref = _refs()
    EI, EA, rhoA, L = ec.STRIP_EI, ec.STRIP_EA, ec.STRIP_RHOA, ec.STRIP["L"]
    S = EA * L**2 / EI
    k = 10.0
    P = k * EI / L**2
    if smoke:
        ns_static, ns_elastica, ns_pend, ns_eigen, ns_plate = (16,), (16,), (16,), (16,), (2,)
    elif quick:
        ns_static, ns_elastica, ns_pend, ns_eigen, ns_plate = (16, 64, 256, 1024), (16, 64), (16, 64), (16, 1024), (4, 8)
    else:
        ns_static = (16, 32, 64, 128, 256, 512, 1024)
        ns_elastica, ns_pend, ns_eigen, ns_plate = (16, 64, 256), (16, 64, 256), (16, 1024), (4, 8, 16)
    cases: list[Case] = []

    def sides(exu: dict, anc: dict) -> dict:
        return {**(exu if with_exudyn else {}), **anc}

    w_lin = -ref.eb_cantilever_uniform_tip(rhoA * ec.G, L, EI)
    for n in ns_static:
        cases.append(Case("static_gravity", n, "tip (x, y) [m]",
                          sides({"exudyn": exu_static(n)}, {GI: anc_static(n, GI), PAPER: anc_static(n, PAPER)}),
                          {"linear EB tip y": w_lin}))
    el_reissner = ref.elastica_tip_load_extensible(k, S, model="reissner")
    el_green = ref.elastica_tip_load_extensible(k, S, model="green")
    for n in ns_elastica:
        cases.append(Case("elastica_k10", n, "tip (x, y) [m]",
                          sides({"exudyn": exu_static(n, k)}, {GI: anc_static(n, GI, P), PAPER: anc_static(n, PAPER, P)}),
                          {"exudyn": [el_reissner[0] * L, -el_reissner[1] * L],
                           GI: [el_reissner[0] * L, -el_reissner[1] * L],
                           PAPER: [el_green[0] * L, -el_green[1] * L]},
                          note="references: Reissner extensible elastica (ε = λ − 1, M = EIθ') for Exudyn and "
                               "planar_beam_gi; the Green-strain law (M = EIκ/λ) for planar_beam"))
    for n in ns_pend:
        heavy = n >= 256
        for newton in ("modified", "full"):
            anc = {GI: anc_pendulum(n, GI, newton), PAPER: anc_pendulum(n, PAPER, newton)}
            if newton == "modified":  # the default is 'corotated'; the older rules for comparison
                anc[GI + "+reference"] = anc_pendulum(n, GI, newton, "reference")
                anc[GI + "+contraction"] = anc_pendulum(n, GI, newton, "contraction")
            cases.append(Case(f"pendulum_{newton}", n, "tip (x, y) at t = 1 s [m]",
                              sides({"exudyn": exu_pendulum(n, newton)}, anc), reps=3 if heavy else None,
                              note="generalized-α ρ∞ = 0.9, h = 1e-3, 1 s"))
    eb = [float(f) for f in ref.cantilever_frequencies_hz(4, L, EI, rhoA)]
    for n in ns_eigen:
        refs = {"Euler–Bernoulli": eb}
        if n <= 256:
            refs["Hermite FEM, same mesh"] = [float(f) for f in ref.hermite_fem_frequencies_hz(n, L, EI, rhoA, 4)]
        exu = {"exudyn:sparse": exu_eigen(n, True)}
        if n <= 64:
            exu = {"exudyn:dense": exu_eigen(n, False), **exu}
        cases.append(Case("eigen", n, "f1…f4 [Hz]", sides(exu, {GI: anc_eigen(n, GI), PAPER: anc_eigen(n, PAPER)}),
                          refs, note="4 lowest frequencies about the straight state"))
    p = PLATE
    D = p["E"] * p["h"] ** 3 / (12 * (1 - p["nu"] ** 2))
    w_ref = -CLAMPED_PLATE_ALPHA * p["rho"] * p["h"] * ec.G * p["a"] ** 4 / D
    plate_exu = with_exudyn and _has_module("exudyn.shells")  # ShellMesh, ObjectANCFThinPlate(thickness=): 1.13
    for n in ns_plate:
        cases.append(Case("plate_clamped", n, "centre w [m]",
                          {**({"exudyn": exu_plate(n)} if plate_exu else {}), "acm_plate": anc_plate(n)},
                          {"Kirchhoff series (continuum)": [w_ref]}, reps=3 if n >= 16 else None,
                          note=f"{n} × {n} elements, clamped edges, q = ρhg"))
    return cases


def _stats(ts: list[float]) -> dict[str, float]:
    return dict(median=statistics.median(ts), min=min(ts), max=max(ts))


def _diff(a: list[float], b: list[float], relative: bool) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if relative:
        return float(np.max(np.abs(a / b - 1.0)))
    return float(np.max(np.abs(a - b)))


def run_case(c: Case, reps: int, log=print) -> list[dict]:
    """Warm-up, then ``reps`` interleaved rounds (every side once per round); one row per ancfgen side."""
    labels = list(c.sides)
    reps = min(reps, c.reps) if c.reps else reps
    for lab in labels:  # warm-up: compilation/cache loads, first-call allocations
        c.sides[lab]()
    times: dict[str, list[float]] = {lab: [] for lab in labels}
    results: dict[str, dict] = {}
    for _ in range(reps):
        for lab in labels:
            t, r = c.sides[lab]()
            times[lab].append(t)
            results[lab] = r
    exus = [lab for lab in labels if lab.startswith("exudyn")]
    ancs = [lab for lab in labels if not lab.startswith("exudyn")]
    relative = c.case == "eigen"
    rows = []
    for a in ancs:
        for e in exus or [None]:
            row: dict[str, Any] = dict(case=c.case, n=c.n, element=a.split("+")[0], variant=_variant(c.case, a, e),
                                       criterion=CRITERION, quantity=c.quantity, reps=reps,
                                       ancfgen=dict(time=_stats(times[a]), **results[a]))
            like = a.startswith(GI) or a == "acm_plate"
            row["like_with_like"] = like
            if e is not None:
                row["exudyn"] = dict(time=_stats(times[e]), **results[e])
                row["speedup"] = row["exudyn"]["time"]["median"] / row["ancfgen"]["time"]["median"]
                row["difference"] = _diff(results[a]["value"], results[e]["value"], relative)
                row["difference_kind"] = "max relative" if relative else "max abs"
            row["reference"] = _ref_errors(c, a, results, relative, e)
            if c.note:
                row["note"] = c.note
            rows.append(row)
            log(format_row(row))
    return rows


def _variant(case: str, anc_label: str, exu_label: str | None) -> str:
    parts = []
    if "+" in anc_label:
        parts.append("ancfgen refresh=" + anc_label.split("+")[1])
    if exu_label and ":" in exu_label:
        parts.append("Exudyn " + exu_label.split(":")[1])
    return ", ".join(parts)


def _ref_errors(c: Case, a: str, results: dict, relative: bool, e: str | None) -> dict:
    """Error of each side against the case's independent reference(s)."""
    out = {}
    for name, val in c.reference.items():
        if name in (GI, PAPER, "exudyn"):
            continue
        if isinstance(val, (int, float)):
            continue
        out[name] = {"ancfgen": _diff(results[a]["value"], val, True)}
        if e is not None:
            out[name]["exudyn"] = _diff(results[e]["value"], val, True)
    if a.split("+")[0] in c.reference:  # per-formulation continuum reference (elastica)
        key = a.split("+")[0]
        out["continuum model"] = {"ancfgen": _diff(results[a]["value"], c.reference[key], False)}
        if e is not None:
            out["continuum model"]["exudyn"] = _diff(results[e]["value"], c.reference["exudyn"], False)
    return out


# ------------------------------------------------------------------------------------------ table
def _t(x: float) -> str:
    if x < 1e-3:
        return f"{x * 1e6:.0f} µs"
    if x < 1.0:
        return f"{x * 1e3:.3g} ms"
    return f"{x:.3g} s"


def _span(st: dict) -> str:
    return f"{_t(st['median'])} [{_t(st['min'])}–{_t(st['max'])}]"


def _val(v: list[float], case: str) -> str:
    if case == "eigen":
        return ", ".join(f"{x:.9g}" for x in v)
    return ", ".join(f"{x:.10g}" for x in v)


HEADER = (f"{'case':<18} {'n':>5} {'element':<15} {'ancfgen median [min–max]':<29} {'Exudyn median [min–max]':<29} "
          f"{'speed-up':>8}  {'difference':>10}  results (ancfgen | Exudyn)")


def format_row(r: dict) -> str:
    ex = r.get("exudyn")
    ext = _span(ex["time"]) if ex else "—"
    sp = f"{r['speedup']:.2f}×" if ex else ""
    d = f"{r['difference']:.2e}" if ex else ""
    res = _val(r["ancfgen"]["value"], r["case"]) + (" | " + _val(ex["value"], r["case"]) if ex else "")
    var = f" ({r['variant']})" if r.get("variant") else ""
    return (f"{r['case']:<18} {r['n']:>5} {r['element']:<15} {_span(r['ancfgen']['time']):<29} {ext:<29} "
            f"{sp:>8}  {d:>10}  {res}{var}")


def accuracy_lines(rows: list[dict]) -> list[str]:
    out = []
    for r in rows:
        if not r.get("reference") or r.get("variant", "").startswith("ancfgen refresh"):
            continue
        parts = []
        for name, v in r["reference"].items():
            e = v.get("exudyn")
            kind = "abs [m]" if name == "continuum model" else "rel"
            parts.append(f"{name} ({kind}) {v['ancfgen']:.1e}" + (f" | {e:.1e}" if e is not None else ""))
        var = f" ({r['variant']})" if r.get("variant") else ""
        out.append(f"{r['case']:<15} n = {r['n']:>4} {r['element']:<15}{var}: " + "; ".join(parts))
    return out


# ------------------------------------------------------------------------------------------ kernels
def kernel_rows(n: int, repeat: int, elements=("planar_beam", "planar_beam_gi", "spatial_cable", "spatial_cable_gi",
                                                "acm_plate")) -> list[dict]:
    rows = []
    for e in elements:
        m = n if "plate" not in e else max(n // 10, 10)
        r = bench_kernels.time_kernels(e, m, repeat)
        rows.append(dict(element=e, ndof=r["ndof"], batch=m, force_us=r["force"], force_jacobian_us=r["force+jacobian"],
                         ops_force=r["ops_force"], ops_jacobian=r["ops_jacobian"]))
    return rows


def kernel_best_of(n: int, repeat: int, rounds: int, elements) -> list[dict]:
    """Kernel timings, best median of ``rounds`` rounds (the machine is shared)."""
    best: dict[str, dict] = {}
    for _ in range(rounds):
        for r in kernel_rows(n, repeat, elements):
            b = best.setdefault(r["element"], dict(r, force_us_all=[], force_jacobian_us_all=[]))
            b["force_us_all"].append(r["force_us"])
            b["force_jacobian_us_all"].append(r["force_jacobian_us"])
    for b in best.values():
        b["force_us"] = statistics.median(b["force_us_all"])
        b["force_jacobian_us"] = statistics.median(b["force_jacobian_us_all"])
    return list(best.values())


def exudyn_per_element(ns=(64, 256, 1024), plate_n: int = 8) -> list[dict]:
    """Exudyn's own solver timers (``show.computationTime``), per element: Jacobian per evaluation,
    residual and factorisation per Newton iteration (static cantilever; one plate solve)."""
    exu = ec._exu()
    out = []
    for n in ns:
        SC, mbs, info = ec._build_cable(n, ec.STRIP["L"], ec.STRIP_EA, ec.STRIP_EI, ec.STRIP_RHOA, ec.CLAMP,
                                        (0.0, -ec.G, 0.0))
        mbs.Assemble()
        s = ec._settings()
        s.show.computationTime = True
        solver = exu.MainSolverStatic()
        _silence(lambda: solver.SolveSystem(mbs, s))
        tm, it = _timer_dict(solver), ec._iterations(solver)
        out.append(_per_element("ObjectANCFCable2D static", n, n, tm, it))
    r = _silence(lambda: exudyn_plate(plate_n, timers=True))
    out.append(_per_element("ObjectANCFThinPlate static", plate_n, plate_n**2, r["timer"], r))
    return out


def _per_element(what: str, n: int, nel: int, tm: dict, it: dict) -> dict:
    its, jac = max(it["newton_iterations"], 1), max(it["jacobians"], 1)
    return dict(what=what, n=n, elements=nel, newton_iterations=its, jacobians=jac,
                jacobian_us_per_element=tm.get("jacobianODE2", 0) / jac / nel * 1e6,
                factorization_us_per_element=tm.get("factorization", 0) / jac / nel * 1e6,
                residual_us_per_element_iteration=tm.get("ODE2RHS", 0) / its / nel * 1e6,
                total_us_per_element_iteration=tm.get("total", 0) / its / nel * 1e6, timer=tm)


def _silence(fn):
    """Run fn with the C-level stdout redirected (Exudyn's timer printout)."""
    sys.stdout.flush()
    fd = os.dup(1)
    try:
        with open(os.devnull, "w") as dn:
            os.dup2(dn.fileno(), 1)
            return fn()
    finally:
        sys.stdout.flush()
        os.dup2(fd, 1)
        os.close(fd)


# ------------------------------------------------------------------------------------------ scaling
def scaling(reps: int, ns=(64, 256, 1024, 4096), t_dyn: float = 0.2, with_exudyn: bool = True,
            exu_ns=(64, 256, 1024), log=print) -> dict:
    """Cost per static Newton iteration and per dynamic step against n, fitted exponents.

    Static: the gravity cantilever, repeated solves on one system (anc_static_warm). Dynamic: the pendulum over the first ``t_dyn`` seconds (the same
    window for every n). ancfgen: ``reps`` rounds, each running every n once (order alternating;
    a batch of max(n)/n runs, the same wall time for every n), a freshly built system per dynamic run; the median per n, the exponent of the medians (judged),
    of the minima, and of each round. Exudyn once per n."""
    out: dict[str, Any] = dict(ns=list(ns), t_dyn=t_dyn, series={})

    def series(name, xs, ys, ys_min=None, extra=None):
        fit = bench_runtime.fit_exponent(xs, ys) if len(xs) >= 2 else float("nan")
        fit_min = bench_runtime.fit_exponent(xs, ys_min) if ys_min and len(xs) >= 2 else None
        out["series"][name] = dict(n=list(xs), per_unit_s=list(ys), exponent=fit, exponent_min=fit_min, **(extra or {}))
        rf = (extra or {}).get("exponent_rounds")
        log(f"  {name:<44} exponent {fit:.3f}" + (f" (from minima {fit_min:.3f})" if fit_min is not None else "")
            + (f" (rounds: median {statistics.median(rf):.3f}, {min(rf):.3f}–{max(rf):.3f})" if rf else "")
            + "; " + ", ".join(f"{x}: {y * 1e6:.1f} µs ({y / x * 1e9:.0f} ns/el)" for x, y in zip(xs, ys)))

    def interleaved(runs: dict) -> tuple[dict, list[float]]:
        """``reps`` rounds, each timing every n once (order alternating), so that a slow spell of
        the machine falls on all sizes alike instead of on one; a sample of n is the mean of a
        batch of max(n)/n runs, so that every sample spans about the same wall time. Per n the
        samples, and the exponent of each round."""
        for fn in runs.values():
            fn()  # warm-up: build, compile, the native context
        ts = {n: [] for n in runs}
        round_fit = []
        nmax = max(runs)
        for i in range(reps):
            order = list(runs) if i % 2 == 0 else list(runs)[::-1]
            this = {}
            for n in order:
                # a batch of nmax/n runs: every sample spans about the same wall time
                k = max(1, nmax // n)
                batch = [runs[n]() for _ in range(k)]
                t, r = sum(b[0] for b in batch) / k, batch[-1][1]
                ts[n].append((t, r))
                this[n] = t / _units(r)
            round_fit.append(bench_runtime.fit_exponent(list(runs), [this[n] for n in runs]))
        return ts, round_fit

    def _units(r) -> int:
        return r["iterations"] if isinstance(r, dict) else r.steps

    for element in (GI, PAPER):
        ts, rf = interleaved({n: anc_static_warm(n, element) for n in ns})
        med = [statistics.median(t / _units(r) for t, r in ts[n]) for n in ns]
        mn = [min(t / _units(r) for t, r in ts[n]) for n in ns]
        series(f"ancfgen {element} static per iteration", ns, med, mn,
               dict(iterations=[_units(ts[n][-1][1]) for n in ns], exponent_rounds=rf))
    # (Newton, refresh rule, elements): the runtime's defaults (modified: co-rotated; full) on both
    # elements, the older modified-Newton rules on planar_beam_gi for comparison
    variants = [("modified", "corotated", (GI, PAPER)), ("modified", "reference", (GI,)),
                ("modified", "contraction", (GI,)), ("full", "reference", (GI, PAPER))]

    def pendulum_run(n, element, newton, refresh):
        def run():  # a freshly built system each time, as in the side-by-side rows
            s, o = bench_runtime.pendulum(n, element)
            return _timed(lambda: integrate(s, t_dyn, H, rho_inf=RHO_INF, newton=newton, outputs=o, refresh=refresh))
        return run

    for newton, refresh, elements in variants:
        for element in elements:
            ts, rf = interleaved({n: pendulum_run(n, element, newton, refresh) for n in ns})
            last = [ts[n][-1][1] for n in ns]
            med = [statistics.median(t for t, _ in ts[n]) / r.steps for n, r in zip(ns, last)]
            mn = [min(t for t, _ in ts[n]) / r.steps for n, r in zip(ns, last)]
            series(f"ancfgen {element} dynamic {newton} ({refresh}) per step", ns, med, mn,
                   dict(iterations_per_step=[r.newton_iterations / r.steps for r in last],
                        factorizations_per_step=[r.factorizations / r.steps for r in last], exponent_rounds=rf))
    if with_exudyn:
        per_it = []
        for n in ns:
            ec.static_gravity_cantilever(n)
            r = [ec.static_gravity_cantilever(n) for _ in range(max(1, reps // 2))]
            per_it.append(statistics.median(x["time_s"] for x in r) / r[0]["newton_iterations"])
        series("Exudyn static per iteration", ns, per_it)
        for newton in ("modified", "full"):
            per_step, its, jacs = [], [], []
            for n in exu_ns:
                r = ec.flexible_pendulum(n, newton, h=H, t_end=t_dyn, rho_inf=RHO_INF)
                steps = max(r["steps"], 1)
                per_step.append(r["time_s"] / steps)
                its.append(r["newton_iterations"] / steps)
                jacs.append(r["jacobians"] / steps)
            series(f"Exudyn dynamic {newton} per step", exu_ns, per_step, None,
                   dict(iterations_per_step=its, jacobians_per_step=jacs))
    return out


# ------------------------------------------------------------------------------------------ profile
def profile_static(ns=(16, 64, 1024, 4096), element: str = GI) -> list[dict]:
    """µs per call of the native engine's pieces (bench_runtime.profile) and what one static Newton
    iteration of the gravity cantilever costs."""
    out = []
    for n in ns:
        s, _ = bench_runtime.pendulum(n, element)  # same element and band as the cantilever
        p = bench_runtime.profile(s)
        run = anc_static_warm(n, element)
        ts = [run() for _ in range(7)]
        per_it = statistics.median(t for t, _ in ts) / ts[0][1]["iterations"] * 1e6
        out.append(dict(n=n, per_iteration_us=per_it, **p))
    return out


# ------------------------------------------------------------------------------------------ plot
def plot(rows: list[dict], scal: dict | None, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kinds = [k for k in dict.fromkeys(r["case"] for r in rows)]
    ncol = 3
    nrow = math.ceil((len(kinds) + (1 if scal else 0)) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.8 * nrow), squeeze=False)
    for ax, kind in zip(axes.flat, kinds):
        sel = [r for r in rows if r["case"] == kind]
        series: dict[str, dict[int, float]] = {}
        for r in sel:
            lab = f"ancfgen {r['element']}" + (f" ({r['variant']})" if r.get("variant") and "refresh" in r["variant"] else "")
            series.setdefault(lab, {})[r["n"]] = r["ancfgen"]["time"]["median"]
            if "exudyn" in r:
                el = "Exudyn" + (f" ({r['variant'].split('Exudyn ')[-1]})" if "Exudyn" in r.get("variant", "") else "")
                series.setdefault(el, {})[r["n"]] = r["exudyn"]["time"]["median"]
        for lab, d in series.items():
            xs = sorted(d)
            ax.loglog(xs, [d[x] for x in xs], "o-" if lab.startswith("Exudyn") else "s--", label=lab)
        ax.set_title(kind)
        ax.set_xlabel("n (elements per side for plates)")
        ax.set_ylabel("time [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    if scal:
        ax = axes.flat[len(kinds)]
        for name, s in scal["series"].items():
            if "per step" in name or "per iteration" in name:
                ax.loglog(s["n"], s["per_unit_s"], "o-" if name.startswith("Exudyn") else "s--",
                          label=f"{name.replace(' per ', ' /')} (p = {s['exponent']:.2f})")
        ax.set_title(f"scaling: per static iteration / per dynamic step (first {scal['t_dyn']} s)")
        ax.set_xlabel("n")
        ax.set_ylabel("time [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(kinds) + (1 if scal else 0):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------------------ main
def run(reps: int = 5, quick: bool = False, smoke: bool = False, with_exudyn: bool | None = None,
        skip: tuple[str, ...] = (), log=print) -> dict:
    """Everything the command prints, as a dict (the JSON file's content)."""
    if with_exudyn is None:
        with_exudyn = exudyn_available()
    exu_version = None
    if with_exudyn:
        exu_version = ec._exu().__version__
    load0 = os.getloadavg()
    out: dict[str, Any] = dict(
        meta=dict(python=platform.python_version(), machine=platform.machine(), cpus=os.cpu_count(),
                  exudyn=exu_version, load_start=load0, reps=reps, quick=quick, smoke=smoke,
                  blas_threads=os.environ.get("OPENBLAS_NUM_THREADS"), criterion=CRITERION,
                  timing="median [min–max] of reps after one warm-up; ancfgen: solve on a freshly built system; "
                         "speed-up = Exudyn / ancfgen",
                  targets=TARGETS, exudyn_notes=EXUDYN_NOTES))
    log(f"python {platform.python_version()}, exudyn {exu_version or 'not installed'}, load average "
        f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, reps {reps}, OPENBLAS_NUM_THREADS="
        f"{os.environ.get('OPENBLAS_NUM_THREADS')}")
    log(f"convergence on both sides: {CRITERION} (ancfgen ‖Δq‖ ≤ 1e-10 + 1e-10‖q‖; Exudyn residualMode = 1, "
        "‖Δq‖ ≤ 1e-10 or ≤ 1e-10‖Δq₁‖); like with like: planar_beam_gi / acm_plate")
    log("")
    log(HEADER)
    rows: list[dict] = []
    for c in build_cases(quick, smoke, with_exudyn):
        rows.extend(run_case(c, 1 if smoke else reps, log))
    out["rows"] = rows
    acc = accuracy_lines(rows)
    if acc:
        log("\naccuracy against independent references (relative error; ancfgen | Exudyn):")
        for line in acc:
            log("  " + line)

    if "kernels" not in skip:
        log("\nkernel throughput (ancfgen batched kernels, µs per element, median of the rounds' medians):")
        els = ("planar_beam", "planar_beam_gi") if smoke else (
            "planar_beam", "planar_beam_gi", "spatial_cable", "spatial_cable_gi", "acm_plate")
        kr = kernel_best_of(1000 if smoke else 10000, 3 if smoke else 50, 1 if smoke else 3, els)
        for r in kr:
            log(f"  {r['element']:<17} {r['ndof']:>3} DOF  force {r['force_us']:.3f} µs  force+Jacobian "
                f"{r['force_jacobian_us']:.3f} µs   (rounds: {', '.join(f'{x:.3f}' for x in r['force_us_all'])} / "
                f"{', '.join(f'{x:.3f}' for x in r['force_jacobian_us_all'])})")
        out["kernels"] = kr
        if with_exudyn and not smoke:
            log("  Exudyn exposes no element kernels; its solver timers (show.computationTime), per element:")
            pe = exudyn_per_element()
            for r in pe:
                log(f"  {r['what']:<27} n = {r['n']:>4}: Jacobian {r['jacobian_us_per_element']:.2f} µs per evaluation, "
                    f"factorisation {r['factorization_us_per_element']:.2f} µs, residual "
                    f"{r['residual_us_per_element_iteration']:.2f} µs per iteration, total "
                    f"{r['total_us_per_element_iteration']:.2f} µs per Newton iteration")
            out["exudyn_per_element"] = pe
            log(f"  (peer notes: Jacobian {EXUDYN_NOTES['jacobian_us_per_element'][0]}–"
                f"{EXUDYN_NOTES['jacobian_us_per_element'][1]} µs, residual ≈ {EXUDYN_NOTES['residual_us_per_element']} µs, "
                f"≈ {EXUDYN_NOTES['newton_iteration_us_per_element']} µs per element per static Newton iteration)")
    if "scaling" not in skip and not smoke:
        log("\nscaling (cost per static Newton iteration / per dynamic step; log–log fit, n = 64 … 4096):")
        out["scaling"] = scaling(max(reps, SCALING_ROUNDS_MIN), with_exudyn=with_exudyn, log=log)
    if "profile" not in skip and not smoke:
        log("\nprofile of a static Newton iteration (native engine, planar_beam_gi, µs per call):")
        prof = profile_static()
        for p in prof:
            rest = p["per_iteration_us"] - p["tangent_factor"] - p["solve"]
            log(f"  n = {p['n']:>4}: {p['per_iteration_us']:.1f} µs/iteration = Jacobian kernel {p['kernel_jacobian']:.1f}"
                f" + assembly & band LDLᵀ {p['tangent_factor'] - p['kernel_jacobian']:.1f} + substitution {p['solve']:.1f}"
                f" + residual/update/Python {rest:.1f}")
        out["profile"] = prof
    out["targets_check"] = check_targets(out)
    load1 = os.getloadavg()
    out["meta"]["load_end"] = load1
    log(f"\nload average at the end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    return out


def check_targets(out: dict) -> dict:
    """The issue-7 targets against this run: True/False with the measured figure."""
    t: dict[str, Any] = {}
    sp = [r for r in out.get("rows", []) if "speedup" in r and r["like_with_like"]]
    if sp:
        worst = min(sp, key=lambda r: r["speedup"])
        t["speedup"] = dict(min=worst["speedup"], where=f"{worst['case']} n={worst['n']} {worst.get('variant', '')}",
                            met=worst["speedup"] >= TARGETS["speedup_min"],
                            failing=[f"{r['case']} n={r['n']} {r.get('variant', '')}: {r['speedup']:.2f}×"
                                     for r in sp if r["speedup"] < TARGETS["speedup_min"]])
    for r in out.get("kernels", []):
        if r["element"] in ("planar_beam", "planar_beam_gi"):
            t[f"kernel {r['element']}"] = dict(force_us=r["force_us"], force_jacobian_us=r["force_jacobian_us"],
                                               met=r["force_us"] <= TARGETS["kernel_force_us"]
                                               and r["force_jacobian_us"] <= TARGETS["kernel_force_jacobian_us"])
    for name, s in out.get("scaling", {}).get("series", {}).items():
        # the target is on the runtime's defaults; the older refresh rules are shown, not judged
        if name.startswith("ancfgen") and "(contraction)" not in name and "modified (reference)" not in name:
            # judged on the minima of the equal-length batches: the machine's interference only
            # adds time (the timeit doctrine), and the minimum of each n is its least disturbed
            # sample; the medians are reported beside it, and a large gap flags a busy machine
            e, em = s["exponent"], s.get("exponent_min")
            judged = em if em is not None else e
            t[f"exponent {name}"] = dict(exponent_min=em, exponent_median=e, met=judged <= TARGETS["exponent_max"],
                                         noisy=em is not None and abs(e - em) > NOISY_EXPONENT_GAP)
    return t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5, help="timed runs per side and case (median, min–max)")
    ap.add_argument("--quick", action="store_true", help="fewer sizes")
    ap.add_argument("--smoke", action="store_true", help="smallest case of each kind, one run (the test)")
    ap.add_argument("--no-exudyn", action="store_true", help="ancfgen side only")
    ap.add_argument("--skip", nargs="*", default=[], choices=["kernels", "scaling", "profile"])
    ap.add_argument("--json", metavar="PATH", help="write the table and every section as JSON")
    ap.add_argument("--plot", metavar="PATH", help="plot of time against n for both codes (matplotlib)")
    args = ap.parse_args(argv)
    with_exudyn = False if args.no_exudyn else exudyn_available()
    if not with_exudyn and not args.no_exudyn:
        print("exudyn is not installed (pip install '.[bench]'): ancfgen side only")
    out = run(args.reps, args.quick, args.smoke, with_exudyn, tuple(args.skip))
    print("\ntargets (issue 7):")
    for k, v in out["targets_check"].items():
        print(f"  {'MET ' if v.get('met') else 'MISS'} {k}: " + ", ".join(f"{a} = {b:.3g}" if isinstance(b, float) else f"{a} = {b}"
                                                        for a, b in v.items() if a not in ("met", "noisy")))
        if v.get("noisy"):
            print(f"       (disturbed: the medians' exponent is more than {NOISY_EXPONENT_GAP} from the minima's; "
                  "other load on the machine, rerun it alone)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1, default=float)
        print(f"wrote {args.json}")
    if args.plot:
        plot(out["rows"], out.get("scaling"), args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
