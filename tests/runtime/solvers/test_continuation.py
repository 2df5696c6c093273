"""Arc-length continuation (runtime/solvers/continuation.py) past limit points, against closed forms and a
published limit load (none taken from the code's output):

- the shallow two-bar (von Mises) truss, as its symmetric half: a bar from a hinge at (0, 0) to the apex
  (L, H), the apex on a vertical roller. With the Green strain of the planar beam's centre line
  (ε = ½(r'·r' − 1), generator/energy.py beam_energy) a straight bar of reference length L₀ whose apex has
  come down by w stores U = ½ EA ε² L₀ with ε = ((H − w)² − H²)/(2L₀²), so the vertical load in equilibrium
  is P(w) = dU/dw = EA (H² − u²) u / (2 L₀³), u = H − w: a limit point at u = H/√3, P_max = EA H³/(3√3 L₀³),
  the load negative for H < w < 2H (snap-through), zero again at the inverted position w = 2H;
- the same truss loaded through a soft vertical spring bar (joined to the apex by a revolute joint, so the
  multiplier engine runs): the load point's displacement v = w + shortening of the spring turns back
  (snap-back) when the spring is softer than the truss's steepest descent |dP/dw|max = EA H²/(2L₀³); on the
  path P = P(w) and P = EA_s ε_s λ_s (the spring's stretch λ_s = 1 − (v − w)/L_s) both hold;
- the hinged–clamped deep circular arch (R = 100, opening 215°, EI = 10⁶, EA = 10⁸, a point load at the
  crown): limit load P_cr = 8.97 EI/R² = 897 (DaDeppo & Schmidt, J. Appl. Mech. 42 (1975) 894; also
  Simo & Vu-Quoc, J. Appl. Mech. 53 (1986) 849, and Wriggers & Simo 1990: 897).
"""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen import (ModelError, Model, add_beam_arc, add_beam_line, revolute, solve_continuation)
from ancfgen.runtime.errors import SettingsError

L, H, EA = 1.0, 0.1, 1.0e6
L0 = np.hypot(L, H)
P_MAX = EA * H**3 / (3 * np.sqrt(3) * L0**3)


def truss_load(w):
    u = H - np.asarray(w)
    return EA * (H**2 - u**2) * u / (2 * L0**3)


def _truss(P: float, spring: float | None = None):
    m = Model(2)
    bar = add_beam_line(m, "planar_beam", 1, (0.0, 0.0), (L, H), EA=EA, EI=EA * 0.01**2 / 12, rhoA=1.0)
    m.fix(bar.first, "r")
    m.fix(bar.last, "r", [0])
    top, EAs, Ls = bar.last, None, None
    if spring is not None:  # a long bar (nearly linear in this range) of stiffness spring·|dP/dw|max
        Ls = 70.0
        EAs = spring * EA * H**2 / (2 * L0**3) * Ls
        s = add_beam_line(m, "planar_beam", 1, (L, H + Ls), (L, H), EA=EAs, EI=EAs * 0.01**2 / 12, rhoA=1.0)
        m.fix(s.first, "r", [0])
        revolute(m, bar.last, s.last, (L, H))
        top = s.first
    m.add_nodal_force(top, (0.0, -P))
    sys_ = m.build()
    return sys_, sys_.index(bar.last, "r", 1), sys_.index(top, "r", 1), EAs, Ls


def test_the_von_mises_truss_path_is_the_closed_form_through_the_limit_point():
    P = 100.0
    s, iw, _, _, _ = _truss(P)
    res = solve_continuation(s, first_step=0.2, lambda_max=50.0, until=lambda q, lam: H - q[iw] > 2.5 * H)
    w = H - res.coordinate(iw)
    assert res.finished and w[-1] > 2.5 * H
    np.testing.assert_allclose(res.load_factors * P, truss_load(w), rtol=0, atol=1e-9 * P_MAX)
    # it went over the limit point (λ max, then down through negative loads) and back up past w = 2H
    k = int(np.argmax(res.load_factors[w < 2 * H]))
    assert res.load_factors[k] * P <= P_MAX * (1 + 1e-12)
    assert np.min(res.load_factors) * P < -0.5 * P_MAX
    assert len(res.limit_points) == 2


def test_the_truss_through_a_soft_spring_snaps_back():
    P = 10.0
    s, iw, iv, EAs, Ls = _truss(P, spring=0.3)
    res = solve_continuation(s, first_step=1.0, lambda_max=1e9, until=lambda q, lam: H - q[iw] > 2.5 * H)
    w, v = H - res.coordinate(iw), H + Ls - res.coordinate(iv)
    load = res.load_factors * P
    np.testing.assert_allclose(load, truss_load(w), rtol=0, atol=1e-9 * P_MAX)
    stretch = 1 - (v - w) / Ls
    np.testing.assert_allclose(load, -EAs * (stretch**2 - 1) / 2 * stretch, rtol=0, atol=1e-9 * P_MAX)
    back = np.maximum.accumulate(v) - v
    assert np.max(back) > H  # the load point went back by more than the truss's rise: a snap-back, followed
    assert len(res.limit_points) == 2 and res.multipliers[-1] is not None


@pytest.mark.parametrize("n, tol", [(40, 0.006), (80, 0.002)])
def test_deep_arch_limit_load_is_dadeppo_schmidt(n, tol):
    R, EI = 100.0, 1.0e6
    half = np.radians(107.5)
    m = Model(2)
    arc = add_beam_arc(m, "planar_beam", n, (0.0, 0.0), R, np.pi / 2 - half, np.pi / 2 + half, EA=1.0e8, EI=EI,
                       rhoA=1.0)
    m.fix(arc.first, "r")  # the hinged end
    m.clamp(arc.last)
    crown = arc.nodes[n // 2]
    m.add_nodal_force(crown, (0.0, -100.0))
    s = m.build()
    iy = s.index(crown, "r", 1)
    res = solve_continuation(s, first_step=1.0, lambda_max=20.0, max_steps=2000, until=lambda q, lam: R - q[iy] > 125)
    lam = res.load_factors
    k = int(np.argmax(lam))
    assert 0 < k < len(lam) - 1 and res.limit_points  # passed the maximum and came down
    assert abs(lam[k] * 100 / (8.97 * EI / R**2) - 1) < tol


def test_engines_give_the_same_path():
    out = []
    for engine in ("python", "native"):
        s, iw, _, _, _ = _truss(100.0)
        out.append(solve_continuation(s, first_step=0.2, max_steps=8, lambda_max=50, engine=engine))
    np.testing.assert_allclose(out[0].load_factors, out[1].load_factors, rtol=1e-10, atol=1e-12)


def test_bad_settings_and_models_are_refused():
    s = _truss(100.0)[0]
    with pytest.raises(SettingsError, match="arc_length"):
        solve_continuation(s, arc_length=-1.0)
    with pytest.raises(SettingsError, match="engine"):
        solve_continuation(s, engine="petsc")
    with pytest.raises(SettingsError, match="criterion"):
        solve_continuation(s, criterion="residual")
    m = Model(2)
    bar = add_beam_line(m, "planar_beam", 2, (0.0, 0.0), (1.0, 0.0), EA=1.0, EI=1.0, rhoA=1.0)
    m.clamp(bar.first)
    with pytest.raises(ModelError, match="no .*external load"):
        solve_continuation(m.build())


def test_criterion_both_and_the_plot(tmp_path):
    pytest.importorskip("matplotlib")
    from ancfgen.runtime.output import plot
    s, iw, _, _, _ = _truss(100.0)
    res = solve_continuation(s, first_step=0.2, lambda_max=50, criterion="both",
                             until=lambda q, lam: H - q[iw] > 2.2 * H)
    w = H - res.coordinate(iw)
    np.testing.assert_allclose(res.load_factors * 100, truss_load(w), rtol=0, atol=1e-9 * P_MAX)
    u = np.linspace(0, 2.2 * H, 100)
    out = plot.load_displacement(res, {"apex": w}, tmp_path / "path.png", load=100.0, reference=(u, truss_load(u)),
                                 xlabel="w (m)", ylabel="P (N)")
    assert out.stat().st_size > 1000
    with pytest.raises(ModelError, match="values"):
        plot.load_displacement(res, {"apex": w[:-1]}, None)
