"""Locking of the fully parameterised beams, measured: the Markdown tables of docs/fully_parameterised.md.

Run: python docs/examples/fp_beam_locking.py  (about 10 s once the elements are compiled).

Cantilever under a small tip force (linear solution K(q0)⁻¹F), relative error of the tip deflection against
Timoshenko's δ = PL³/(3EI) + PL/(κGA) with Cowper's κ = 10(1 + ν)/(12 + 11ν); and the twist under a tip
torque against Saint-Venant's TL/(GJ).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ancfgen import Model, add_body_beam_line, add_tip_torque, load_element

ELEMENTS = ["fp_beam3d_24", "fp_beam3d_24_ecm", "fp_beam3d_18", "fp_beam3d_18_ecm", "fp_beam3d_27", "fp_beam3d_27_ecm",
            "fp_beam2d_12", "fp_beam2d_12_ecm"]


def linear_solve(system) -> np.ndarray:
    K = system.reduce(system.stiffness_matrix(system.q0)).tocsc()
    dq = np.zeros(system.n)
    dq[system.free] = spla.spsolve(K, system.F_ext[system.free])
    return dq


def tip_error(name: str, n: int, slenderness: float, nu: float) -> float:
    el = load_element(name)
    b = h = E = 1.0
    L, P = slenderness * h, 1e-6
    m = Model(el.m)
    mesh = add_body_beam_line(m, el, n, (0.0,) * el.m, (L, 0.0, 0.0)[:el.m], b=b, h=h, E=E, nu=nu, rho=1.0)
    m.clamp(mesh.first)
    F = np.zeros(el.m)
    F[-1] = P
    m.add_nodal_force(mesh.last, F)
    s = m.build()
    w = linear_solve(s)[s.index(mesh.last, "r", el.m - 1)]
    G, kappa = E / (2 * (1 + nu)), 10 * (1 + nu) / (12 + 11 * nu)
    return w / (P * L**3 / (3 * E * b * h**3 / 12) + P * L / (kappa * G * b * h)) - 1


def saint_venant_J(b: float, h: float) -> float:
    a, c = max(b, h), min(b, h)
    k = np.arange(1, 400, 2)
    return a * c**3 / 3 * (1 - 192 / np.pi**5 * c / a * np.sum(np.tanh(k * np.pi * a / (2 * c)) / k**5))


def twist_error(name: str, b: float, h: float, nu: float = 0.3) -> float:
    el = load_element(name)
    E, L, T = 1.0, 10.0, 1e-6
    m = Model(3)
    mesh = add_body_beam_line(m, el, 4, (0.0, 0.0, 0.0), (L, 0.0, 0.0), b=b, h=h, E=E, nu=nu, rho=1.0)
    m.clamp(mesh.first)
    add_tip_torque(m, mesh.last, T, b, h)
    s = m.build()
    twist = linear_solve(s)[s.index(mesh.last, "r_y", 2)]
    return twist / (T * L / (E / (2 * (1 + nu)) * saint_venant_J(b, h))) - 1


def main() -> None:
    for nu in (0.3, 0.0):
        print(f"\nTip deflection, ν = {nu}: relative error against Timoshenko (Cowper's κ)\n")
        print("| element | L/h | n = 4 | n = 16 | n = 64 |")
        print("|---|---|---|---|---|")
        for name in ELEMENTS:
            for slenderness in (5, 20, 100):
                errs = [tip_error(name, n, slenderness, nu) for n in (4, 16, 64)]
                print(f"| {name} | {slenderness} | " + " | ".join(f"{100 * e:+.2f} %" for e in errs) + " |")
    print("\nTwist under a tip torque (ν = 0.3, 4 elements): relative error against Saint-Venant TL/(GJ)\n")
    print("| element | square | 2:1 rectangle |")
    print("|---|---|---|")
    for name in [e for e in ELEMENTS if e.startswith("fp_beam3d")]:
        print(f"| {name} | {100 * twist_error(name, 1.0, 1.0):+.2f} % | {100 * twist_error(name, 1.0, 0.5):+.2f} % |")


if __name__ == "__main__":
    main()
