"""Large-rotation 3-D dynamics of a free fully parameterised beam that spins, tumbles, twists and flops.

A free beam (L = 1, section 0.06 × 0.03, E = 2e5, ν = 0.3, ρ = 1000; 8 elements) starts from its straight
reference with the velocity field of a rigid rotation ω = (4π, 0, 2π) rad/s about its centre, plus a
twist rate 2Ω x/L about the axis (Ω = 8π rad/s) and a transverse velocity 2 (x/L)² e_z (a bending velocity).
In 1 s it spins through more than a half turn, its end sections turn by ≈ 98° against each other (twist
and bending) and 8.6 % of the energy goes into strain.

References (none from the code's output):
- no external forces: kinetic + strain energy is constant, and the angular momentum about the origin
  H = ∫ ρ r × ṙ dV = Σ_ab M̄_ab r_a × ṙ_b (M = M̄ ⊗ I) is constant;
- at t = 0, H of the rigid part equals J ω with J the inertia tensor of the b × h × L box;
- the scheme: generalized-α with ρ∞ = 1 is the trapezoidal rule, second order and without numerical
  damping; on a nonlinear system its energy and momentum errors are O(h²), so each halving of h divides
  them by ≈ 4. ρ∞ = 0.9 adds numerical damping (energy only lost, never gained), so its end energy is
  below the ρ∞ = 1 run's at the same h.
"""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.body_beam import add_body_beam_line
from ancfgen.runtime.dynamic import integrate
from ancfgen.runtime.model import Model

L, B, HT, E, NU, RHO = 1.0, 0.06, 0.03, 2e5, 0.3, 1000.0
OMEGA = np.array([4 * np.pi, 0.0, 2 * np.pi])
TWIST, FLOP = 8 * np.pi, 2.0
EPS = np.zeros((3, 3, 3))
EPS[0, 1, 2] = EPS[1, 2, 0] = EPS[2, 0, 1] = 1.0
EPS[0, 2, 1] = EPS[2, 1, 0] = EPS[1, 0, 2] = -1.0


def free_beam(name: str, n: int = 8, rigid_only: bool = False):
    m = Model(3)
    mesh = add_body_beam_line(m, name, n, (-L / 2, 0.0, 0.0), (L / 2, 0.0, 0.0), b=B, h=HT, E=E, nu=NU, rho=RHO)
    s = m.build()
    v0 = np.zeros(s.n)
    for nd, vecs in enumerate(m.node_vectors):
        x = vecs["r"][0]
        for v, vec in vecs.items():
            w = OMEGA if rigid_only else OMEGA + np.array([TWIST * 2 * x / L, 0.0, 0.0])
            vel = np.cross(w, vec)  # ṙ = ω × r for the position, ω × r_y etc. for the slopes
            if v == "r" and not rigid_only:
                vel = vel + np.array([0.0, 0.0, FLOP * (x / L) ** 2])
            for c in range(3):
                v0[s.index(nd, v, c)] = vel[c]
    return m, mesh, s, v0


def angular_momentum(m, s, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """H = Σ_ab M̄_ab r_a × ṙ_b with M̄ the scalar mass matrix (M = M̄ ⊗ I, checked here)."""
    keys = [(nd, vn) for nd, vecs in enumerate(m.node_vectors) for vn in vecs]
    idx = [np.array([s.index(nd, vn, c) for nd, vn in keys]) for c in range(3)]
    M = s.M.tocsr()
    Mbar = M[idx[0]][:, idx[0]].toarray()
    for c in (1, 2):
        np.testing.assert_allclose(M[idx[c]][:, idx[c]].toarray(), Mbar, atol=1e-14 * abs(Mbar).max())
    X = np.stack([q[i] for i in idx], 1)
    V = np.stack([v[i] for i in idx], 1)
    return np.einsum("ab,aj,bk,ijk->i", Mbar, X, V, EPS)


def section_frame(s, res, node: int, i: int) -> np.ndarray:
    """The orthonormal frame of a node's section at saved state i: Gram–Schmidt of (r_y, r_z)."""
    ry, rz = (res.outputs[i, [s.index(node, v, c) for c in range(3)]] for v in ("r_y", "r_z"))
    e2 = ry / np.linalg.norm(ry)
    e3 = rz - e2 * (e2 @ rz)
    e3 /= np.linalg.norm(e3)
    return np.stack([np.cross(e2, e3), e2, e3], 1)


def angle(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def test_angular_momentum_of_the_rigid_start_is_the_box_inertia():
    """H(t = 0) of the rigid rotation = J ω, J = m diag(b² + h², L² + h², L² + b²)/12 of the box, to 1e-12: the
    mass matrix carries the rotary inertia of the section exactly (S linear in y, z)."""
    for name in ("fp_beam3d_24_ecm", "fp_beam3d_27_ecm", "fp_beam3d_18"):
        m, _, s, v0 = free_beam(name, 4, rigid_only=True)
        mass = RHO * L * B * HT
        J = mass / 12 * np.diag([B**2 + HT**2, L**2 + HT**2, L**2 + B**2])
        np.testing.assert_allclose(angular_momentum(m, s, s.q0, v0), J @ OMEGA, rtol=1e-12, atol=1e-15)


def run(name: str, h: float, rho_inf: float):
    m, mesh, s, v0 = free_beam(name)
    res = integrate(s, 1.0, h, rho_inf=rho_inf, v0=v0, outputs=list(range(s.n)))
    E0 = res.total_energy[0]
    H0 = angular_momentum(m, s, s.q0, v0)
    H1 = angular_momentum(m, s, res.final.q, res.final.v)
    return dict(dE=float(np.max(np.abs(res.total_energy - E0)) / E0), end=float((res.total_energy[-1] - E0) / E0),
                dH=float(np.linalg.norm(H1 - H0) / np.linalg.norm(H0)), U=float(res.strain.max() / E0),
                rel=max(angle(section_frame(s, res, mesh.first, i).T @ section_frame(s, res, mesh.last, i))
                        for i in range(res.t.size)),
                spin=max(angle(section_frame(s, res, mesh.last, i)) for i in range(res.t.size)))


def test_free_beam_energy_and_momentum_converge_at_second_order():
    """fp_beam3d_24_ecm, h = 4, 2, 1 ms, ρ∞ = 1 and 0.9. Measured (ρ∞ = 1): max |E − E0|/E0 = 9.6e-4, 2.5e-4,
    5.7e-5 and |ΔH|/|H| at t = 1 s = 3.0e-4, 7.3e-5, 1.8e-5. Asserted: the motion is large (end sections
    > 90° apart, > 170° of rotation, strain > 5 % of the energy); the errors are below 70 h² (energy)
    and 20 h² (momentum) (h in s) and fall by 3.5 … 4.6 per halving; with ρ∞ = 0.9 the same order, and
    the end energy below the ρ∞ = 1 run's (numerical damping)."""
    hs = (4e-3, 2e-3, 1e-3)
    res = {(rho, h): run("fp_beam3d_24_ecm", h, rho) for rho in (1.0, 0.9) for h in hs}
    r = res[(1.0, 1e-3)]
    assert r["rel"] > 90 and r["spin"] > 170 and r["U"] > 0.05, r
    for rho in (1.0, 0.9):
        for h in hs:
            assert res[(rho, h)]["dE"] < 70 * h**2 and res[(rho, h)]["dH"] < 20 * h**2, (rho, h, res[(rho, h)])
        for h1, h2 in zip(hs, hs[1:]):
            for key in ("dE", "dH"):
                ratio = res[(rho, h1)][key] / res[(rho, h2)][key]
                assert 3.5 < ratio < 4.6, (rho, key, h1, ratio)
    for h in hs:
        assert res[(0.9, h)]["end"] < res[(1.0, h)]["end"], h


@pytest.mark.parametrize("name", ["fp_beam3d_27_ecm", "fp_beam3d_18_ecm"])
def test_free_beam_other_elements(name):
    """The three-node and the linear element on the same motion (ρ∞ = 1): energy and momentum errors below
    70 h² and 20 h², second order (ratio 3.5 … 4.6 from h = 2 to 1 ms)."""
    a, b = run(name, 2e-3, 1.0), run(name, 1e-3, 1.0)
    assert b["rel"] > 60 and b["spin"] > 170, b
    for key, c in (("dE", 70), ("dH", 20)):
        assert a[key] < c * 4e-6 and b[key] < c * 1e-6, (key, a, b)
        assert 3.5 < a[key] / b[key] < 4.6, (key, a[key] / b[key])
