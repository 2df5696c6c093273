"""Natural frequencies of fully parameterised beams against the Timoshenko frequency equation.

Reference (independent of the code): a simply supported Timoshenko beam, w = W sin(kπx/L),
φ = Φ cos(kπx/L), satisfies

    (ρA ω² − κGA β²)(ρI ω² − EI β² − κGA) − (κGA β)² = 0,   β = kπ/L,

a quadratic in ω²; its lower root is the k-th bending frequency (the upper one the shear branch).
κ = 10(1 + ν)/(12 + 11ν) is Cowper's coefficient of a rectangle, the one the `_ecm` elements carry.

Set-up: hinged ends (the centre-line position r fixed at both end nodes, slopes free: w = 0 and M = 0).
The bending modes in the x–z plane are isolated by symmetry, not by sorting modes: under the
reflections y → −y and z → −z they keep u_z even in y and z, u_x even in y and odd in z, u_y odd
in y. Of the nodal vectors of r = Σ s_a(x)(r_a + y r_y,a + z r_z,a) only r.z, r_x.z, r_z.x (the
section rotation) and r_y.y (the width change) have that symmetry; the small-vibration problem is
block diagonal in the two symmetry classes, so fixing every other coordinate removes the other
modes (y-bending, torsion, axial, section modes) exactly, without changing these frequencies.

The elements with the locking remedy (Poisson split and Cowper's k; for the 18-DOF element also the
transverse shear at one axial point) converge to Timoshenko at every slenderness; the plain elements
are 15–17 % (3-D) too high in frequency whatever the mesh (Poisson locking, E* = 1.346 E), which is shown
once below.
"""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.body_beam import add_body_beam_line
from ancfgen.runtime.eigen import natural_frequencies
from ancfgen.runtime.element import load_element
from ancfgen.runtime.model import Model

# the coordinate of each nodal vector that belongs to x–z bending (module docstring)
BENDING = {3: {"r": 2, "r_x": 2, "r_y": 1, "r_z": 0}, 2: {"r": 1, "r_x": 1, "r_y": 0}}
E, NU, RHO, H = 1.0, 0.3, 1.0, 1.0


def cowper(nu: float) -> float:
    return 10 * (1 + nu) / (12 + 11 * nu)


def timoshenko_ss(k: int, L: float, b: float, h: float, kappa: float, E: float = E, nu: float = NU,
                  rho: float = RHO, G: float | None = None) -> float:
    """ω_k of a simply supported Timoshenko beam (lower root of the frequency equation above); G defaults to
    E/(2(1 + ν))."""
    G = E / (2 * (1 + nu)) if G is None else G
    A, I, beta = b * h, b * h**3 / 12, k * np.pi / L
    kGA = kappa * G * A
    a2 = rho * A * rho * I
    a1 = -(rho * A * (E * I * beta**2 + kGA) + kGA * beta**2 * rho * I)
    a0 = kGA * beta**2 * (E * I * beta**2 + kGA) - (kGA * beta) ** 2
    return float(np.sqrt(2 * a0 / (-a1 + np.sqrt(a1 * a1 - 4 * a2 * a0))))  # the lower root, without cancellation


def hinged_bending(name: str, n: int, L: float, n_modes: int = 4, nu: float = NU) -> np.ndarray:
    """The n_modes lowest x–z bending ω of a hinged beam of n elements (section b × h = 0.5 × 1 in 3-D,
    so y-bending is lower and separate; thickness 1 in 2-D)."""
    el = load_element(name)
    b = 0.5 if el.m == 3 else 1.0
    m = Model(el.m)
    mesh = add_body_beam_line(m, el, n, (0.0,) * el.m, (L, 0.0, 0.0)[:el.m], b=b, h=H, E=E, nu=nu, rho=RHO)
    keep = BENDING[el.m]
    for nd, vecs in enumerate(m.node_vectors):
        for v in vecs:
            m.fix(nd, v, [c for c in range(el.m) if c != keep[v]])
    for nd in (mesh.first, mesh.last):
        m.fix(nd, "r")
    return natural_frequencies(m.build(), n_modes).omega


def test_frequency_equation_itself():
    """The closed form is the Timoshenko equation: its root satisfies the determinant; for L/h = 1000 it is
    Euler–Bernoulli's (kπ/L)² √(EI/ρA) with Rayleigh's and Timoshenko's first-order correction
    1 − ½ β² (I/A)(1 + E/(κG)) to 1e-8 (the next term is O(1e-9)); at L/h = 5 shear and rotary inertia
    lower mode 4 by > 30 %
    (so the comparison below can tell Timoshenko from Euler–Bernoulli)."""
    b, h, kappa = 0.5, 1.0, cowper(NU)
    G, A, I = E / (2 * (1 + NU)), b * h, b * h**3 / 12
    for L in (5.0, 1000.0):
        for k in (1, 4):
            w = timoshenko_ss(k, L, b, h, kappa)
            beta = k * np.pi / L
            det = (RHO * A * w**2 - kappa * G * A * beta**2) * (RHO * I * w**2 - E * I * beta**2 - kappa * G * A) \
                - (kappa * G * A * beta) ** 2
            assert abs(det) < 1e-10 * (kappa * G * A) ** 2
            eb = beta**2 * np.sqrt(E * I / (RHO * A))
            if L == 1000.0:
                assert abs(w / eb - (1 - beta**2 * I / A * (1 + E / (kappa * G)) / 2)) < 1e-8
            elif k == 4:
                assert w / eb < 0.7


# C: the measured error is ≈ c (k/n)² with c = 0.41 (Hermite elements), ≤ 0.37 (three-node), 1.25 (linear);
# the bounds leave ~10 % room. The error is positive: the mesh is a Rayleigh–Ritz subspace of the continuum,
# whose limit is the Timoshenko beam (the static tests converge to it to 0.01 %).
# The linear 18-DOF element is asymptotic from 16 elements on (mode 4 on 8 elements is 2 % above c (k/n)²).
@pytest.mark.parametrize("name, C, meshes", [("fp_beam3d_24_ecm", 0.45, (8, 16)), ("fp_beam3d_27_ecm", 0.45, (8, 16)),
                                             ("fp_beam3d_18_ecm", 1.4, (16, 32)), ("fp_beam2d_12_ecm", 0.45, (8, 16))])
def test_hinged_frequencies_against_timoshenko(name, C, meshes):
    """The first four x–z bending frequencies at L/h = 5, 10, 20, 100 on n and 2n elements: error in
    (−1e-9, C (k/n)²] and falling ≥ 3.5× from n to 2n (second order; measured 4.0…5.1 on mode 1, 16 on
    the three-node element at L/h = 5, where its shear is resolved)."""
    k = np.arange(1, 5)
    for Lh in (5, 10, 20, 100):
        L = Lh * H
        b = 0.5 if load_element(name).m == 3 else 1.0
        want = np.array([timoshenko_ss(int(j), L, b, H, cowper(NU)) for j in k])
        errs = {}
        for n in meshes:
            errs[n] = hinged_bending(name, n, L) / want - 1
            assert np.all(errs[n] > -1e-9) and np.all(errs[n] <= C * (k / n) ** 2), (Lh, n, errs[n])
        assert errs[meshes[0]][0] / errs[meshes[1]][0] > 3.5, (Lh, errs)


def test_plain_element_frequencies_are_poisson_locked():
    """Without the remedy (fp_beam3d_24, ν = 0.3, L/h = 5 and 100, 16 elements) the frequencies are those of
    the locked beam: Timoshenko with E* = E(1 − ν)/((1 + ν)(1 − 2ν)) = 1.346 E in bending, G in shear and
    κ = 1, within the mesh's bound 0.45 (k/n)², and 14.5–16.8 % above Cowper's Timoshenko beam (measured);
    with ν = 0 the same holds with E."""
    Estar = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
    k = np.arange(1, 3)
    for L in (5.0, 100.0):
        for nu, Eb in ((NU, Estar), (0.0, E)):
            got = hinged_bending("fp_beam3d_24", 16, L, 2, nu=nu)
            locked = np.array([timoshenko_ss(int(j), L, 0.5, H, 1.0, E=Eb, G=E / (2 * (1 + nu))) for j in k])
            err = got / locked - 1
            assert np.all(err > -1e-9) and np.all(err <= 0.45 * (k / 16) ** 2), (L, nu, err)
            if nu == NU:
                cowper_beam = np.array([timoshenko_ss(int(j), L, 0.5, H, cowper(NU)) for j in k])
                assert np.all(got / cowper_beam > 1.14), got / cowper_beam
