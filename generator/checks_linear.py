"""The checks at the stress-free reference: zero energy and force under finite rigid motions, the
linearisation K(q0) against the conventional stiffness K_FEM (and the axial/membrane one), and the
natural frequencies of a small mesh against the conventional FEM mesh.

A continuum element has no transverse/in-plane split; its variants are in ``checks_continuum``.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .check_framework import (N_RIGID, TOLERANCES, Check, Subject, characteristic_length, judge, max_rel_diff,
                              numeric, random_rotation, rigid_motion)


def check_rigid(s: Subject, rng: np.random.Generator) -> list[Check]:
    Lc = characteristic_length(s)
    kscale = float(np.max(np.abs(s.K0)))
    qs = [rigid_motion(s, s.q0, np.eye(s.m), rng.uniform(-2, 2, s.m) * Lc)]
    qs += [rigid_motion(s, s.q0, random_rotation(s.m, rng), rng.uniform(-2, 2, s.m) * Lc) for _ in range(N_RIGID)]
    qs = np.array(qs)
    U = s.element.energy(qs, s.e0, s.par)
    f = s.element.force(qs, s.e0, s.par)
    fj, _ = s.element.force_jacobian(qs, s.e0, s.par)
    det = f"{len(qs)} motions (one pure translation), stiffness scale max|K(q0)| = {kscale:.3g}, length {Lc:g}"
    return [
        judge("rigid_energy", "zero strain energy under finite rigid motions", float(np.max(np.abs(U))) / (kscale * Lc**2),
              TOLERANCES["rigid_energy"], "max |U| / (max|K0| Lc²)", det),
        judge("rigid_force", "zero elastic force under finite rigid motions",
              max(float(np.max(np.abs(f))), float(np.max(np.abs(fj)))) / (kscale * Lc), TOLERANCES["rigid_force"],
              "max |f| / (max|K0| Lc)", "force and jacobian kernels"),
    ]


def exact_points_needed(s: Subject, kname: str) -> list[int]:
    """The quadrature order that integrates the conventional stiffness ``kname`` exactly: Gauss points
    per direction (intervals, rectangles), or, for domains with rules by polynomial degree (triangles,
    sub-triangles: ``polynomial_degree``), the degree of the product of two of its functions."""
    dom = s.proto.domain
    _, rows, _ = s.spec.energy.linear_stiffness[kname]
    from .derive import quantity_functions
    orders = {o for row in rows for _, o in row}
    if hasattr(dom, "polynomial_degree"):
        return [2 * max(dom.polynomial_degree(f) for o in orders for f in quantity_functions(s.proto, o))]
    need = []
    for c in dom.coordinates:
        deg = 0
        for o in orders:
            degs = [sp.Poly(sp.expand(f), *dom.coordinates).degree(c) for f in quantity_functions(s.proto, o)]
            deg = max(deg, max(max(degs), 0))
        need.append(math.ceil((2 * deg + 1) / 2))
    return need


def _quadrature_hint(s: Subject, kname: str) -> str:
    """Why a linearisation identity may fail: the energy term that carries ``kname`` (the one with the
    fewest derivatives among those containing all of kname's) integrates it inexactly."""
    need = max(exact_points_needed(s, kname))
    _, rows, _ = s.spec.energy.linear_stiffness[kname]
    orders = {o for row in rows for _, o in row}
    terms = sorted((t for t in s.spec.energy.terms if orders <= set(t.derivatives)), key=lambda t: len(t.derivatives))
    if not terms or s.spec.order(terms[0].name) >= need:
        return ""
    t = terms[0]
    what = "a rule of degree" if hasattr(s.proto.domain, "polynomial_degree") else "Gauss points per direction"
    return (f"; term {t.name} uses {what} {s.spec.order(t.name)}, {kname} needs ≥ {need} to be "
            f"integrated exactly: ElementSpec(quadrature={{'{t.name}': {need}}})")


def bending_acts_in_plane(s: Subject) -> bool:
    """Whether, at the stress-free reference, some strain measure varies to first order with an
    in-plane component of a derivative that K_FEM uses (r''_x of a beam, r_xx,x of a plate) — true
    for linearised bending (κ_k = r_xx,k), false for the exact curvature (∂κ/∂r'' = normal)."""
    from .energy import quantity_symbols, split_quantity
    _, rows, _ = s.spec.energy.linear_stiffness["K_FEM"]
    orders = {o for row in rows for _, o in row}
    # Quantities that the in-plane (axial/membrane) stiffness uses too are not bending-only: the shear
    # beam's K_FEM has r' (shear γ = w' − ψ), whose in-plane component is the axial strain.
    orders -= {o for k, (_, rws, _) in s.spec.energy.linear_stiffness.items() if k != "K_FEM" for row in rws for _, o in row}
    for t in s.spec.energy.terms:
        u0 = {}
        for key in t.derivatives:
            vec, d = split_quantity(key)
            if vec != "r":  # the director's reference value is r_x of the straight reference (e1)
                d = tuple(a + (1 if c == 0 else 0) for c, a in enumerate(d))
            for k, sym in enumerate(quantity_symbols(key, s.m)):
                u0[sym] = 1 if (k < s.dim and sum(d) == 1 and d[k] == 1) else 0
        for d in t.derivatives:
            if d not in orders:
                continue
            for k, sym in enumerate(quantity_symbols(d, s.m)):
                if k < s.dim and any(sp.simplify(sp.diff(e, sym).subs(u0)) != 0 for e in t.measures):
                    return True
    return False


def check_linear(s: Subject) -> list[Check]:
    if getattr(s.spec.energy, "continuum", False):  # body prototypes (generator/continuum.py)
        from .checks_continuum import check_linear_continuum
        return check_linear_continuum(s)
    m, dim = s.m, s.dim
    K = s.K0
    Kf = s.deriv.K_FEM
    out = []
    blk = lambda k, l: K[k::m, l::m]  # noqa: E731  (N×N block of components k, l)
    transverse = list(range(dim, m))
    inplane = list(range(dim))
    cross = max(float(np.max(np.abs(blk(k, l)))) for k in range(m) for l in range(m)
                if k != l and (k in transverse or l in transverse))
    cross_rel = cross / max(float(np.max(np.abs(K))), np.finfo(float).tiny)
    if "K_FEM" in Kf:
        Kn = numeric(s, Kf["K_FEM"])
        err = max(max_rel_diff(blk(k, k), Kn) for k in transverse)
        val = max(err, cross_rel)
        names = "xyz"
        det = (f"components {', '.join(names[k] for k in transverse)} vs K_FEM (relative {err:.2g}); "
               f"cross blocks {cross_rel:.2g}")
        if val > TOLERANCES["linear_transverse"]:
            det += _quadrature_hint(s, "K_FEM")
        out.append(judge("linear_transverse", "transverse block of K(q0) equals K_FEM ⊗ (transverse unit vector)",
                         val, TOLERANCES["linear_transverse"], "relative max difference", det))
    else:
        out.append(Check("linear_transverse", "transverse block of K(q0) equals K_FEM ⊗ (transverse unit vector)",
                         "skip", detail="the energy model gives no conventional K_FEM"))
    ref = None
    if dim == 1 and "K_axial" in Kf:
        ref, what = numeric(s, Kf["K_axial"]), "K_axial"
    elif dim == 2 and all(k in Kf for k in ("K_uu", "K_vv", "K_uv")):
        Kuv = numeric(s, Kf["K_uv"])
        ref = np.block([[numeric(s, Kf["K_uu"]), Kuv], [Kuv.T, numeric(s, Kf["K_vv"])]])
        what = "K_membrane = [[K_uu, K_uv], [K_uvᵀ, K_vv]]"
    if ref is None:
        out.append(Check("linear_inplane", "in-plane block of K(q0) equals the axial/membrane stiffness", "skip",
                         detail="the energy model gives no conventional in-plane stiffness"))
    else:
        Kin = np.block([[blk(k, l) for l in inplane] for k in inplane])
        val = max_rel_diff(Kin, ref)
        det = f"vs {what}"
        if "K_FEM" in Kf and bending_acts_in_plane(s):
            # A linearised-bending model (the paper's K_ANC,lin = K_FEM ⊗ I_m + membrane) puts the
            # bending stiffness on the in-plane components too.
            val = max_rel_diff(Kin, ref + np.kron(np.eye(dim), numeric(s, Kf["K_FEM"])))
            det = f"vs {what} + K_FEM ⊗ I_{dim} (the energy's bending measures act on every component)"
        if val > TOLERANCES["linear_inplane"]:
            det += _quadrature_hint(s, "K_axial" if dim == 1 else "K_uu")
        out.append(judge("linear_inplane", "in-plane block of K(q0) equals the axial/membrane stiffness", val,
                         TOLERANCES["linear_inplane"], "relative max difference", det))
    return out


# ---- natural frequencies
def _mesh_layout(s: Subject):
    """(element offsets, description, use the runtime Model?)."""
    from .domain import Interval, Rectangle
    dom = s.proto.domain
    has_normal = any(d.kind == "w_n" for d in s.proto.dofs)
    every_node_has_w = all(any(d.kind == "w" for d in s.proto.dofs_of_node(i)) for i in range(len(s.proto.nodes)))
    if isinstance(dom, Interval) and not has_normal and every_node_has_w:
        Lv = float(s.subs[dom.L])
        return [(e * Lv,) for e in range(3)], "3-element cantilever (runtime Model) vs FEM mesh of K_FEM, M_FEM", True
    if isinstance(dom, Rectangle) and not has_normal and every_node_has_w:
        av = float(s.subs[dom.a])
        return ([(0.0, 0.0), (av, 0.0)], "2×1 plate patch clamped along x = 0 (runtime Model) vs FEM mesh of "
                                          "K_FEM, M_FEM", True)
    return [tuple([0.0] * dom.dim)], ("element level: one element, nodes at x = x_min clamped (kernels "
                                      "directly) vs the FEM element"), False


def _node_points(s: Subject) -> list[tuple[float, ...]]:
    return [tuple(float(sp.sympify(node[c]).subs(s.subs)) for c in s.proto.domain.coordinates) for node in s.proto.nodes]


def frequency_pair(s: Subject) -> tuple[np.ndarray, np.ndarray, str]:
    """(ANCF transverse ω², FEM ω², description) of the same small mesh with the same constraints."""
    import scipy.linalg as sla
    m, dim, proto = s.m, s.dim, s.proto
    offsets, desc, use_model = _mesh_layout(s)
    pts = _node_points(s)
    # Global nodes by position; the straight/flat reference is one linear map, so every element
    # sees the same nodal vectors at a shared node.
    gnodes: dict[tuple, int] = {}
    conn = []
    for off in offsets:
        row = []
        for i, p in enumerate(pts):
            key = tuple(round(a + b, 10) for a, b in zip(p, off))
            row.append(gnodes.setdefault(key, len(gnodes)))
        conn.append(row)
    xmin = min(k[0] for k in gnodes)
    clamped = {g for k, g in gnodes.items() if abs(k[0] - xmin) < 1e-12}
    free_kinds = {"w_xx"}  # a clamp fixes value and slopes; the curvature at the support stays free

    # FEM mesh: DOFs (global node, kind)
    fem_index: dict[tuple[int, str], int] = {}
    for row in conn:
        for d in proto.dofs:
            fem_index.setdefault((row[d.node], d.kind), len(fem_index))
    nf = len(fem_index)
    Kfem, Mfem = numeric(s, s.deriv.K_FEM["K_FEM"]), numeric(s, s.deriv.M_FEM)
    KG, MG = np.zeros((nf, nf)), np.zeros((nf, nf))
    for row in conn:
        idx = [fem_index[(row[d.node], d.kind)] for d in proto.dofs]
        KG[np.ix_(idx, idx)] += Kfem
        MG[np.ix_(idx, idx)] += Mfem
    fixed_fem = {i for (g, kind), i in fem_index.items() if g in clamped and kind not in free_kinds}
    keep = [i for i in range(nf) if i not in fixed_fem]
    w2_fem = sla.eigh(KG[np.ix_(keep, keep)], MG[np.ix_(keep, keep)], eigvals_only=True)

    el = s.element
    if use_model:
        from ancfgen.runtime.eigen import natural_frequencies
        from ancfgen.runtime.model import Model
        model = Model(m)
        vectors: dict[int, dict[str, np.ndarray]] = {}
        for off, row in zip(offsets, conn):
            for j, d in enumerate(proto.dofs):
                v = s.q0[j * m:(j + 1) * m].copy()
                if d.kind == "w":
                    v[:dim] += off
                vectors.setdefault(row[d.node], {})[d.ancf_name] = v
        for g in range(len(gnodes)):
            assert model.add_node(**{k: tuple(v) for k, v in vectors[g].items()}) == g
        model.add_elements(el, conn, **{p.name: float(v) for p, v in zip(s.deriv.params, s.par)})
        kind_of = {d.ancf_name: d.kind for d in proto.dofs}
        for g in sorted(clamped):
            for vec in sorted(vectors[g]):
                if kind_of[vec] not in free_kinds:
                    model.fix(g, vec)
        system = model.build()
        modes = natural_frequencies(system, n_modes=len(system.free), dense=True)
        comp = np.zeros(system.n, int)
        for (node, vec, c), gi in system.slot_of.items():
            comp[gi] = c
        sh = modes.shapes
        frac = np.sum(sh[comp >= dim] ** 2, axis=0) / np.maximum(np.sum(sh ** 2, axis=0), 1e-300)
        w2_ancf = np.sort(modes.omega[frac > 0.5] ** 2)
    else:
        M = el.mass(s.par)[0]
        fixed = {j * m + k for j, d in enumerate(proto.dofs) if conn[0][d.node] in clamped and d.kind not in free_kinds
                 for k in range(m)}
        keep = [c for c in range(el.ndof) if c not in fixed]
        w2, V = sla.eigh(s.K0[np.ix_(keep, keep)], M[np.ix_(keep, keep)])
        comp = np.array([c % m for c in keep])
        frac = np.sum(V[comp >= dim] ** 2, axis=0) / np.sum(V ** 2, axis=0)
        w2_ancf = np.sort(w2[frac > 0.5])
    return w2_ancf, np.sort(w2_fem), desc


def check_frequencies(s: Subject) -> list[Check]:
    if getattr(s.spec.energy, "continuum", False):
        from .checks_continuum import check_frequencies_continuum
        return check_frequencies_continuum(s)
    if "K_FEM" not in s.deriv.K_FEM:
        return [Check("frequencies", "natural frequencies: ANCF mesh equals conventional FEM mesh", "skip",
                      detail="the energy model gives no conventional K_FEM")]
    w2_ancf, w2_fem, desc = frequency_pair(s)
    copies = s.m - s.dim
    expected = np.repeat(np.sqrt(np.clip(w2_fem, 0, None)), copies)
    got = np.sqrt(np.clip(w2_ancf, 0, None))
    if got.size != expected.size:
        return [Check("frequencies", "natural frequencies: ANCF mesh equals conventional FEM mesh", "fail", float("inf"),
                      "≤", TOLERANCES["frequencies"], "max relative difference",
                      f"{desc}: {got.size} transverse ANCF modes but {expected.size} FEM modes (×{copies})")]
    rel = float(np.max(np.abs(got - expected) / expected))
    low = ", ".join(f"{w:.6g}" for w in expected[::copies][:4])
    det = f"{desc}; all {expected.size // copies} FEM modes (×{copies} transverse directions), lowest ω = {low}"
    if not rel <= TOLERANCES["frequencies"]:
        det += _quadrature_hint(s, "K_FEM")
    return [judge("frequencies", "natural frequencies: ANCF mesh equals conventional FEM mesh", rel,
                  TOLERANCES["frequencies"], "max relative difference", det)]
