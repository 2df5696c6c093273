"""Kelvin–Voigt damping of the planar cable, ancfgen beside Exudyn's ObjectANCFCable2D.

    python benchmarks/compare_exudyn_damping.py [--n 8] [--t-end 1.0] [--h 1e-3]
    # Exudyn in another interpreter: its side writes JSON, this side reads it
    /path/to/exudyn-python benchmarks/compare_exudyn_damping.py --side exudyn --json exu.json
    python benchmarks/compare_exudyn_damping.py --exudyn-json exu.json

Exudyn's ANCFCable2D adds axialDamping·ε̇ to the axial force and bendingDamping·κ̇ to the bending moment
(CObjectANCFCable2D.cpp: ``EA (ε − ε0) + axialDamping ε̇``, ``EI (κ − κ0) + bendingDamping κ̇``, the virtual
work of both over its 5 axial and 3 bending Gauss points), with ε = |r'| − 1 and κ = e3·(r'×r'')/|r'|². That is
the dissipation potential of planar_beam_gi's Kelvin–Voigt kernel with α_axial = axialDamping/EA and
α_bending = bendingDamping/EI, on the same points. The case: the flexible pendulum of exudyn_cases.py
(L = 1.2 m, soft, pinned, released horizontal under gravity), generalized-α ρ∞ = 0.9, the same h, Newton
increment 1e-10 on both sides. The table: the tip at t_end and over the run, and each side's energy balance
(Exudyn's from exudyn_cases.cable_energy at t_end: E(t_end) − E(0), which for a damped run is −E_dissipated).
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import exudyn_cases as ec  # noqa: E402  (imports exudyn only when its side runs)

# damping coefficients as Exudyn takes them (N s and N m² s); α = coefficient / stiffness on the ancfgen side
P = ec.PEND
EA, EI, RHOA = P["E"] * P["A"], P["E"] * P["I"], P["rho"] * P["A"]
AXIAL_DAMPING, BENDING_DAMPING = 2e-3 * EA, 5e-2 * EI


def exudyn_side(n: int, t_end: float, h: float, rho_inf: float) -> dict:
    exu = ec._exu()
    import exudyn.beams as beams
    from exudyn.itemInterface import ObjectANCFCable2D, SensorNode
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    tmpl = ObjectANCFCable2D(massPerLength=RHOA, bendingStiffness=EI, axialStiffness=EA, useReducedOrderIntegration=0,
                             bendingDamping=BENDING_DAMPING, axialDamping=AXIAL_DAMPING)
    info = beams.GenerateBeamElementsAlongLine(mbs, [0.0, 0.0, 0.0], [P["L"], 0.0, 0.0], int(n), tmpl,
                                               gravity=[0.0, -ec.G, 0.0], groundConstraintsStart=list(ec.PIN))
    tip = mbs.AddSensor(SensorNode(nodeNumber=info["nodes"][-1], storeInternal=True, writeToFile=False,
                                   outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    s = ec._settings()
    s.solution.sensors.active = True
    ec.generalized_alpha(s, t_end, h, rho_inf, modified=False)
    solver = exu.MainSolverImplicitSecondOrder()
    t0 = time.perf_counter()
    if not solver.SolveSystem(mbs, s):
        raise RuntimeError("Exudyn dynamic solve failed")
    wall = time.perf_counter() - t0
    hist = np.asarray(mbs.GetSensorStoredData(tip))  # t, x, y, z
    sd = mbs.systemData
    q = np.asarray(sd.GetODE2Coordinates()) + np.asarray(sd.GetODE2Coordinates(configuration=exu.ConfigurationType.Reference))
    v = np.asarray(sd.GetODE2Coordinates_t())
    nodes = info["nodes"]
    idx = np.concatenate([np.arange(mbs.GetNodeODE2Index(nd), mbs.GetNodeODE2Index(nd) + 4) for nd in nodes])
    en = ec.cable_energy(q[idx], v[idx], n, P["L"], EA, EI, RHOA)
    return dict(version=exu.__version__, t=hist[:, 0].tolist(), x=hist[:, 1].tolist(), y=hist[:, 2].tolist(),
                energy_change=en["total"], wall=wall, **ec._iterations(solver))


def ancfgen_side(n: int, t_end: float, h: float, rho_inf: float) -> dict:
    from ancfgen.runtime.meshes.beams import add_beam_line
    from ancfgen.runtime.model import Model
    from ancfgen.runtime.solvers.dynamic import integrate
    m = Model(2)
    beam = add_beam_line(m, "planar_beam_gi", n, (0.0, 0.0), (P["L"], 0.0), EA=EA, EI=EI, rhoA=RHOA)
    m.pin(beam.first)
    m.add_gravity((0.0, -ec.G))
    m.add_material_damping(m.element_sets[0], {"axial": AXIAL_DAMPING / EA, "bending": BENDING_DAMPING / EI})
    s = m.build()
    out = [s.index(beam.last, "r", 0), s.index(beam.last, "r", 1)]
    t0 = time.perf_counter()
    r = integrate(s, t_end, h, rho_inf=rho_inf, newton="full", outputs=out)
    wall = time.perf_counter() - t0
    E = r.total_energy
    return dict(t=r.t.tolist(), x=r.outputs[:, 0].tolist(), y=r.outputs[:, 1].tolist(), energy_change=float(E[-1] - E[0]),
                dissipated=float(r.dissipated[-1]), balance=float(r.energy_drift()), wall=wall,
                newton_iterations=r.newton_iterations)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--rho-inf", type=float, default=0.9)
    ap.add_argument("--side", choices=("both", "exudyn", "ancfgen"), default="both")
    ap.add_argument("--json", help="write this side's result (with --side exudyn)")
    ap.add_argument("--exudyn-json", help="Exudyn's result, from --side exudyn --json in another interpreter")
    a = ap.parse_args(argv)
    args = (a.n, a.t_end, a.h, a.rho_inf)
    if a.side == "exudyn":
        res = exudyn_side(*args)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(res, fh)
        print(f"Exudyn {res['version']}: tip ({res['x'][-1]:.9f}, {res['y'][-1]:.9f}) at t = {res['t'][-1]:g}")
        return 0
    anc = ancfgen_side(*args)
    if a.exudyn_json:
        with open(a.exudyn_json) as fh:
            exu = json.load(fh)
    else:
        exu = exudyn_side(*args)
    te, xe, ye = (np.asarray(exu[k]) for k in ("t", "x", "y"))
    ta, xa, ya = (np.asarray(anc[k]) for k in ("t", "x", "y"))
    # Exudyn's sensor keeps every 0.01 s (its default write period): compare at those times, ancfgen's saved states
    k = np.searchsorted(ta, te - 1e-9 * a.t_end)
    ok = (k < ta.size) & np.isclose(ta[np.minimum(k, ta.size - 1)], te, rtol=0, atol=1e-9 * a.t_end)
    ka = k[ok]
    dev = float(np.max(np.hypot(xa[ka] - xe[ok], ya[ka] - ye[ok])))
    print(f"flexible pendulum, n = {a.n}, h = {a.h:g}, t_end = {a.t_end:g}, ρ∞ = {a.rho_inf:g}; axialDamping = "
          f"{AXIAL_DAMPING:.4g} N s, bendingDamping = {BENDING_DAMPING:.4g} N m² s (α = {AXIAL_DAMPING / EA:g}, "
          f"{BENDING_DAMPING / EI:g} s)")
    print("| | tip x (m) | tip y (m) | E(t_end) − E(0) (J) | dissipated (J) | balance (J) | Newton its | wall (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    print(f"| Exudyn {exu.get('version', '')} ANCFCable2D | {xe[-1]:.9f} | {ye[-1]:.9f} | {exu['energy_change']:.6g} | — | — | "
          f"{exu['newton_iterations']} | {exu['wall']:.2f} |")
    print(f"| ancfgen planar_beam_gi | {xa[-1]:.9f} | {ya[-1]:.9f} | {anc['energy_change']:.6g} | {anc['dissipated']:.6g} | "
          f"{anc['balance']:.2g} | {anc['newton_iterations']} | {anc['wall']:.2f} |")
    print(f"max tip distance over the run ({int(ok.sum())} common times): {dev:.3g} m ({dev / P['L']:.2g} L); at t_end: "
          f"{float(np.hypot(xa[-1] - xe[-1], ya[-1] - ye[-1])):.3g} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
