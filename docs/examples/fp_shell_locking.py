"""Thickness locking of the 3443 shell, measured: the Markdown tables of docs/fully_parameterised.md.

Run: python docs/examples/fp_shell_locking.py  (about a minute once the elements are compiled).

Two plates with closed-form plate solutions (linear solution K(q0)⁻¹F, ν = 0.3, E = h = 1):

- **cylindrical bending**: a cantilever strip (length L, width W = 1, one element across) with u_y = 0
  everywhere (the y-components of r, r_x, r_y − e_y, r_z fixed at every node), a line load P on the edge
  x = L. This is a plane-strain beam: δ = PL³/(3 D W) + PL/(κ G h W), D = E h³/(12(1 − ν²)).
- **simply supported square plate** (side a, hard support: w, the tangential slope and the tangential
  director component fixed on the edges) under a uniform load q (a body load q/h per unit volume), centre
  deflection: Navier's series (Kirchhoff) plus Mindlin's shear term 𝓜/(κ G h), 𝓜 = (M_xx + M_yy)/(1 + ν)
  of the Kirchhoff solution (exact for simply supported polygonal Mindlin plates, Wang, Reddy & Lee 2000).

κ = 5/6 in both references; the element has a uniform transverse shear through the thickness (κ = 1), which
differs from the reference by ≤ 0.04 % at a slenderness of 20 and less beyond.
"""
from __future__ import annotations

import argparse

import numpy as np
import scipy.sparse.linalg as spla

from ancfgen import Model, add_body_plate_grid

KAPPA = 5 / 6


def linear_solve(system) -> np.ndarray:
    K = system.reduce(system.stiffness_matrix(system.q0)).tocsc()
    dq = np.zeros(system.n)
    dq[system.free] = spla.spsolve(K, system.F_ext[system.free])
    return dq


def cylindrical_reference(P: float, L: float, W: float, h: float, E: float, nu: float) -> float:
    D = E * h**3 / (12 * (1 - nu**2))
    return P * L**3 / (3 * D * W) + P * L / (KAPPA * E / (2 * (1 + nu)) * h * W)


def cylindrical_tip(name: str, n: int, slenderness: float, nu: float, E: float = 1.0, h: float = 1.0) -> float:
    """Tip deflection of the strip in cylindrical bending (u_y = 0), n elements along, one across."""
    L, W, P = slenderness * h, 1.0, 1e-6
    m = Model(3)
    g = add_body_plate_grid(m, name, n, 1, L, W, h=h, E=E, nu=nu, rho=1.0)
    for node in g.nodes.ravel():
        for vec in ("r", "r_x", "r_y", "r_z"):
            m.fix(int(node), vec, [1])
    for j in range(2):
        m.clamp(int(g.nodes[j, 0]))
        m.add_nodal_force(int(g.nodes[j, -1]), (0.0, 0.0, P / 2))
    s = m.build()
    dq = linear_solve(s)
    return float(np.mean([dq[s.index(int(g.nodes[j, -1]), "r", 2)] for j in range(2)])), P, L, W


def cylindrical_error(name: str, n: int, slenderness: float, nu: float) -> float:
    w, P, L, W = cylindrical_tip(name, n, slenderness, nu)
    return w / cylindrical_reference(P, L, W, 1.0, 1.0, nu) - 1


def navier_centre(q: float, a: float, h: float, E: float, nu: float, terms: int = 401) -> float:
    """Centre deflection of the simply supported square plate under q: Kirchhoff (Navier) + Mindlin's 𝓜/(κGh)."""
    D = E * h**3 / (12 * (1 - nu**2))
    k = np.arange(1, terms + 1, 2)
    M, N = np.meshgrid(k, k, indexing="ij")
    sign = np.sin(M * np.pi / 2) * np.sin(N * np.pi / 2)
    lam2 = (M * np.pi / a) ** 2 + (N * np.pi / a) ** 2
    qmn = 16 * q / (np.pi**2 * M * N)
    wK = float(np.sum(sign * qmn / (D * lam2**2)))
    moment_sum = float(np.sum(sign * qmn / lam2))  # 𝓜 = −D ∇²w_K, ∇²𝓜 = −q, 𝓜 = 0 on the edges
    return wK + moment_sum / (KAPPA * E / (2 * (1 + nu)) * h)


def ss_plate_centre(name: str, n: int, slenderness: float, nu: float, E: float = 1.0, h: float = 1.0):
    """Centre deflection of the simply supported square plate (n × n elements) under a uniform load q."""
    a, q = slenderness * h, 1e-6
    m = Model(3)
    g = add_body_plate_grid(m, name, n, n, a, a, h=h, E=E, nu=nu, rho=1.0)
    ids = g.nodes
    for j in range(n + 1):
        for i in range(n + 1):
            node = int(ids[j, i])
            if i in (0, n):  # edge x = const: w, ∂w/∂y and the director's y-component
                m.fix(node, "r", [0, 1, 2])
                m.fix(node, "r_y", [2])
                m.fix(node, "r_z", [1])
            if j in (0, n):
                m.fix(node, "r", [0, 1, 2])
                m.fix(node, "r_x", [2])
                m.fix(node, "r_z", [0])
    m.add_distributed_load(g.elements, (0.0, 0.0, q / h))
    s = m.build()
    dq = linear_solve(s)
    return float(dq[s.index(int(ids[n // 2, n // 2]), "r", 2)]), q, a


def ss_plate_error(name: str, n: int, slenderness: float, nu: float) -> float:
    w, q, a = ss_plate_centre(name, n, slenderness, nu)
    return w / navier_centre(q, a, 1.0, 1.0, nu) - 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", type=int, nargs="+", default=[4, 8, 16])
    args = ap.parse_args()
    head = "| element | ν | slenderness | " + " | ".join(f"n = {n}" for n in args.ns) + " |"
    sep = "|---|---|---|" + "---|" * len(args.ns)
    for title, fn, cases in (("cylindrical bending (u_y = 0), tip deflection, L/h", cylindrical_error, (20, 100)),
                             ("simply supported square plate, centre deflection, a/h", ss_plate_error, (20, 100))):
        print(f"\n{title}\n\n{head}\n{sep}")
        for name, nus in (("fp_shell_48", (0.0, 0.3)), ("fp_shell_48_eas", (0.0, 0.3))):
            for nu in nus:
                for sl in cases:
                    errs = [fn(name, n, sl, nu) for n in args.ns]
                    print(f"| {name} | {nu:g} | {sl} | " + " | ".join(f"{100 * e:+.2f} %" for e in errs) + " |")


if __name__ == "__main__":
    main()
