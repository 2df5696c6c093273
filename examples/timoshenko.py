"""Example — thick cantilevers with the Narayanaswami–Adelman shear beam (na_beam, 8 DOF).

The element interpolates the centre line r and a cross-section director d (q = [r1, d1, r2, d2]);
its shear parameter Φ = 12EI/(κGA L²) is fixed at generation, so a mesh of a given beam needs the
element generated for its element length. The built-in ``na_beam`` has Φ = 1/2; other values are
generated here on the fly (``na_beam.generate_element``, ~1 s each, compiled through the cache).

- Small load, any mesh: the tip deflection is FL³/(3EI) + FL/(κGA) and the tip rotation FL²/(2EI)
  exactly (the NA element is exact for Timoshenko beams under point loads).
- Φ → 0: the Φ = 0 element has d ≡ r' (no shear) and equals the Hermite ``planar_beam`` on the same
  mesh at small motion (deflection, frequencies).
- Large deflection, PL²/EI = 2 on the thick beam: the reference is Reissner's geometrically exact
  shear beam (the continuum of the element's energy), solved here as a BVP with scipy's solve_bvp;
  the shear-rigid elastica is shown beside it.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from scipy.integrate import solve_bvp

from ancfgen import Element, Model, load_element, natural_frequencies, solve_static
from ancfgen.examples import references as ref
from ancfgen.examples._report import Row, print_table, timed

# Steel, rectangular section b × h with κ = 5/6: Φ_beam = 12EI/(κGA L²) = 2(1 + ν)/κ (h/L)² = 1/8 for a
# 1 m cantilever with h = 0.2002 m (L/h ≈ 5), so 2 elements need Φ = 4 · 1/8 = 1/2, the built-in.
L, E, NU, KAPPA, B = 1.0, 2.1e11, 0.3, 5.0 / 6.0, 0.05
PHI_BEAM = 0.125
H = L * np.sqrt(PHI_BEAM * KAPPA / (2 * (1 + NU)))
G = E / (2 * (1 + NU))
EA, EI, KGA, RHOA = E * B * H, E * B * H**3 / 12, KAPPA * G * B * H, 7850.0 * B * H


def reissner_tip_load(P: float, L: float, EA: float, EI: float, kGA: float, steps: int = 10):
    """Tip (x, y, θ) and the shape of Reissner's shear beam, clamped at s = 0, dead tip force (0, −P).

    θ is the rotation of the cross-section (director d̂ = (cos θ, sin θ), â = (−sin θ, cos θ)), the
    internal force is n = (0, −P) everywhere: N = n·d̂ = EA ε, V = n·â = κGA γ, r' = (1 + ε) d̂ + γ â,
    M = EI θ', M' = Nγ − V(1 + ε); x = y = θ = 0 at s = 0 and M = 0 at the tip (E. Reissner, ZAMP 23
    (1972) 795–804). Continuation in the load."""
    def rhs(_, z, p):
        c, sn = np.cos(z[2]), np.sin(z[2])
        N, V = -p * sn, -p * c
        e, g = N / EA, V / kGA
        return np.vstack([(1 + e) * c - g * sn, (1 + e) * sn + g * c, z[3] / EI, N * g - V * (1 + e)])

    s = np.linspace(0.0, L, 101)
    z = np.vstack([s, np.zeros((3, s.size))])
    for lam in np.linspace(1.0 / steps, 1.0, steps):
        sol = solve_bvp(lambda t, y: rhs(t, y, lam * P), lambda za, zb: np.array([za[0], za[1], za[2], zb[3]]),
                        s, z, tol=1e-10, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"Reissner beam BVP failed at load factor {lam:.3g}: {sol.message}")
        s, z = sol.x, sol.y
    return z[:3, -1], z[:2]


def cantilever(element, n: int, F, **section):
    """n equal elements on [0, L], clamped at x = 0 (r and d fixed), a dead force F at the tip."""
    m = Model(2)
    director = "d" if "d" in element.node_dofs[0] else "r_x"  # na_beam nodes: r and the director d = e1
    nodes = [m.add_node(r=(L * k / n, 0.0), **{director: (1.0, 0.0)}) for k in range(n + 1)]
    m.add_elements(element, [(nodes[k], nodes[k + 1]) for k in range(n)], **section)
    m.clamp(nodes[0])
    m.add_nodal_force(nodes[-1], F)
    return m.build(), nodes[-1]


def na_element(n: int, folder: Path) -> Element:
    """The na_beam element for n elements of this beam: Φ = 12EI/(κGA (L/n)²) = n² Φ_beam."""
    phi = PHI_BEAM * n * n
    if phi == 0.5:
        return load_element("na_beam")
    from ancfgen.generator.library.na_beam import generate_element
    return Element(generate_element(phi, folder))


def run(out: Path | None = None, quick: bool = False) -> list[Row]:
    rows = []
    section = dict(EA=EA, EI=EI, kGA=KGA, rhoA=RHOA)
    with tempfile.TemporaryDirectory(prefix="ancfgen-na-") as tmp:
        folder = Path(tmp)
        # 1. small load, several meshes: exact Timoshenko tip deflection and rotation
        F = 100.0
        w_ref = ref.timoshenko_cantilever_tip(F, L, EI, KGA)
        w_eb = ref.eb_cantilever_tip_load(F, L, EI)
        for n in ((2, 4) if quick else (1, 2, 4)):
            with timed() as t:
                el = na_element(n, folder)
                s, tip = cantilever(el, n, (0.0, -F), **section)
                r = solve_static(s)
            w = -r.q[s.index(tip, "r", 1)]
            psi = -np.arctan2(r.q[s.index(tip, "d", 1)], r.q[s.index(tip, "d", 0)])
            phi = PHI_BEAM * n * n
            rows.append(Row(f"Timoshenko cantilever, L/h = {L / H:.1f}, n={n} (Φ = {phi:g}): tip deflection", w, w_ref,
                            t.elapsed, "m", f"vs FL³/3EI + FL/κGA; Euler–Bernoulli {w_eb:.4e} "
                                            f"({100 * (w_ref - w_eb) / w_ref:.0f}% shear)", 1e-8))
            rows.append(Row(f"Timoshenko cantilever, n={n}: tip rotation of the cross-section", psi,
                            F * L**2 / (2 * EI), 0.0, "rad", "vs FL²/2EI (d at the tip)", 1e-8))

        # 2. Φ → 0: the Φ = 0 element against planar_beam on the same (slender) mesh
        from ancfgen.generator.library.na_beam import generate_element
        el0 = Element(generate_element(0.0, folder))
        n, h = 8, 0.01
        slender = dict(EA=E * B * h, EI=E * B * h**3 / 12, rhoA=7850.0 * B * h)
        with timed() as t:
            s0, tip0 = cantilever(el0, n, (0.0, -0.01), kGA=KAPPA * G * B * h, **slender)
            sh, tiph = cantilever(load_element("planar_beam"), n, (0.0, -0.01), **slender)
            w0, wh = (-solve_static(sy).q[sy.index(tp, "r", 1)] for sy, tp in ((s0, tip0), (sh, tiph)))
            f0 = natural_frequencies(s0, 3).frequencies_hz
            fh = natural_frequencies(sh, 3).frequencies_hz
        rows.append(Row(f"Φ = 0 vs planar_beam, n={n}, L/h = {L / h:.0f}: tip deflection under 0.01 N", w0, wh,
                        t.elapsed, "m", f"Euler–Bernoulli PL³/3EI = {ref.eb_cantilever_tip_load(0.01, L, slender['EI']):.6e}",
                        1e-9))
        for k in range(3):
            rows.append(Row(f"Φ = 0 vs planar_beam, n={n}: frequency {k + 1}", f0[k], fh[k], 0.0, "Hz", "", 1e-9))

        # 3. large deflection of the thick beam, PL²/EI = 2
        P = 2.0 * EI / L**2
        (xt, yt, tht), shape = reissner_tip_load(P, L, EA, EI, KGA)
        (_, y_rigid, _), _ = reissner_tip_load(P, L, EA, EI, 1e6 * KGA)
        n = 4 if quick else 8
        with timed() as t:
            el = na_element(n, folder)
            s, tip = cantilever(el, n, (0.0, -P), **section)
            r = solve_static(s, load_steps=4)
        y, x = -r.q[s.index(tip, "r", 1)], r.q[s.index(tip, "r", 0)]
        tol = 1e-2 if quick else 2e-3
        rows.append(Row(f"thick cantilever PL²/EI = 2, n={n}: tip deflection / L", y / L, -yt / L, t.elapsed, "",
                        f"vs Reissner's shear beam (BVP); shear-rigid {-y_rigid / L:.4f} "
                        f"({100 * (yt - y_rigid) / yt:+.1f}%)", tol))
        rows.append(Row(f"thick cantilever PL²/EI = 2, n={n}: tip x / L", x / L, xt / L, 0.0, "", "vs the BVP", tol))
        th = np.arctan2(r.q[s.index(tip, "d", 1)], r.q[s.index(tip, "d", 0)])
        rows.append(Row(f"thick cantilever PL²/EI = 2, n={n}: tip cross-section rotation", th, tht, 0.0, "rad",
                        "director angle vs the BVP θ(L)", tol))
        if out is not None:
            _plot(Path(out) / "timoshenko.png", s, r.q, shape, P, section, n)
    return rows


def _plot(path: Path, system, q, shape, P, section, n) -> None:
    """Deformed centre lines at PL²/EI = 2: na_beam (with shear), planar_beam (no shear), Reissner BVP."""
    from ancfgen import beam_polyline, plot
    plt = plot._plt()
    s_eb, _ = cantilever(load_element("planar_beam"), n, (0.0, -P), **{k: v for k, v in section.items() if k != "kGA"})
    q_eb = solve_static(s_eb, load_steps=4).q
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    r0 = beam_polyline(system, system.q0)
    ax.plot(r0[:, 0], r0[:, 1], "k--", lw=0.8, label="reference")
    r = beam_polyline(system, q)
    ax.plot(r[:, 0], r[:, 1], lw=1.8, label=f"na_beam, n = {n} (shear)")
    # the cross-sections at the nodes (height h, along e3 × d̂): not normal to the centre line under shear
    for node in range(len(system.model.node_vectors)):
        rn = np.array([q[system.index(node, "r", c)] for c in (0, 1)])
        dn = np.array([q[system.index(node, "d", c)] for c in (0, 1)])
        a = np.array([-dn[1], dn[0]]) / np.linalg.norm(dn) * H / 2
        ax.plot([rn[0] - a[0], rn[0] + a[0]], [rn[1] - a[1], rn[1] + a[1]], "C0-", lw=0.8)
    reb = beam_polyline(s_eb, q_eb)
    ax.plot(reb[:, 0], reb[:, 1], lw=1.2, label=f"planar_beam, n = {n} (no shear)")
    pick = np.linspace(0, shape.shape[1] - 1, 25).astype(int)
    ax.plot(shape[0][pick], shape[1][pick], "o", ms=4, mfc="none", label="Reissner shear beam (BVP)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"thick cantilever (L/h = {L / H:.1f}), PL²/EI = 2")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    plot._save(fig, path)


if __name__ == "__main__":
    print_table(run(Path("example-output")))
