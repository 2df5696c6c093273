"""The checks of the compiled kernels at random large deformations: central finite differences
(energy → force → Jacobian, a symmetric Jacobian) and agreement with the pre-CSE formulas.

``check_reference`` is also how ``generate --check`` (``sync``) compares kernel sets made with
another sympy, so this module needs nothing above the framework.
"""
from __future__ import annotations

import numpy as np
import sympy as sp

from .check_framework import (AMPLITUDE, TOLERANCES, Check, Subject, characteristic_length, coordinate_scales, judge,
                              max_rel_diff)


def check_finite_differences(s: Subject, states) -> list[Check]:
    el = s.element
    sc = coordinate_scales(s)
    h = 1e-6 * sc
    n = el.ndof
    ef = ej = asym_k = asym_fd = 0.0
    for q, e0, _ in states:
        P = q + np.diag(h)
        Mn = q - np.diag(h)
        both = np.vstack([P, Mn])
        U = el.energy(both, e0, s.par)
        f_fd = (U[:n] - U[n:]) / (2 * h)
        f = el.force(q, e0, s.par)[0]
        ef = max(ef, max_rel_diff(f_fd, f))
        F = el.force(both, e0, s.par)
        K_fd = ((F[:n] - F[n:]) / (2 * h)[:, None]).T  # column c = ∂f/∂q_c
        _, K = el.force_jacobian(q, e0, s.par)
        K = K[0]
        ej = max(ej, max_rel_diff(K_fd, K))
        kmax = max(float(np.max(np.abs(K))), np.finfo(float).tiny)
        asym_k = max(asym_k, float(np.max(np.abs(K - K.T))) / kmax)
        asym_fd = max(asym_fd, float(np.max(np.abs(K_fd - K_fd.T))) / kmax)
    det = f"{len(states)} random states (rotated, deformation {AMPLITUDE:g} × element size; straight and curved references), h = 1e-6 × coordinate size"
    return [
        judge("fd_force", "central differences: energy → force", ef, TOLERANCES["fd_force"],
              "relative max difference", det),
        judge("fd_jacobian", "central differences: force → Jacobian", ej, TOLERANCES["fd_jacobian"],
              "relative max difference", det),
        judge("symmetry", "Jacobian symmetric", asym_k, TOLERANCES["symmetry"], "max |K − Kᵀ| / max|K|",
              f"finite-difference Jacobian: {asym_fd:.2g}"),
    ]


# ---- compiled vs pre-CSE reference
def check_reference(s: Subject, states, rng: np.random.Generator, ref=None) -> list[Check]:
    """The compiled kernels against the pre-CSE formulas (``ref``: a ReferenceElement of s.deriv,
    built here if not given; ``sync`` compares two kernel sets with one)."""
    from .reference import ReferenceElement
    ref = ref if ref is not None else ReferenceElement(s.deriv)
    el = s.element
    tol = TOLERANCES["reference"]
    errs = {"energy": 0.0, "force": 0.0, "jacobian": 0.0, "measures": 0.0}
    # Relative to max(|reference value|, the size that value has for the deformations tested), so
    # that the zero force and measures of the stress-free state compare round-off with round-off.
    Lc, kscale = characteristic_length(s), float(np.max(np.abs(s.K0)))
    floor = {"energy": AMPLITUDE ** 2 * kscale * Lc ** 2, "force": AMPLITUDE * kscale * Lc,
             "jacobian": kscale, "measures": AMPLITUDE * max(1.0, 1.0 / Lc)}

    def err(a, b, kind):
        b = np.asarray(b, float)
        return float(np.max(np.abs(np.asarray(a, float) - b))) / max(float(np.max(np.abs(b))), floor[kind])

    for q, e0, _ in [(s.q0, s.e0, "reference")] + list(states):
        f_ref, K_ref = ref.force_jacobian(q, e0, s.par)
        f2, K = el.force_jacobian(q, e0, s.par)
        errs["energy"] = max(errs["energy"], err(el.energy(q, e0, s.par)[0], ref.energy(q, e0, s.par), "energy"))
        errs["force"] = max(errs["force"], err(el.force(q, e0, s.par)[0], f_ref, "force"), err(f2[0], f_ref, "force"))
        errs["jacobian"] = max(errs["jacobian"], err(K[0], K_ref, "jacobian"))
        errs["measures"] = max(errs["measures"], err(el.measures(q, s.par)[0], ref.measures(q, s.par), "measures"))
    out = [judge(f"reference_{k}", f"compiled {k} kernel equals the pre-CSE formulas", v, tol,
                 "relative max difference", f"the reference and {len(states)} random states"
                 + ("; force and jacobian kernels" if k == "force" else ""))
           for k, v in errs.items()]
    g = rng.normal(size=s.m)
    e_mass = max(max_rel_diff(el.mass(s.par)[0], ref.mass(s.par)), max_rel_diff(el.distributed_load(s.par, g)[0], ref.distributed_load(s.par, g)))
    out.append(judge("reference_mass_load", "compiled mass and load kernels equal the pre-CSE formulas", e_mass, tol,
                     "relative max difference"))
    dom = s.proto.domain
    xi = rng.uniform(0, 1, size=(7, dom.dim))
    refsyms = sp.symbols(f"xi0:{dom.dim}")
    shape = [sp.sympify(f).subs(dom.to_material(refsyms)) for f in s.proto.shape_functions]
    fn = sp.lambdify([list(refsyms), list(s.deriv.params)], shape, "numpy")
    sv = np.array([np.asarray(fn(list(p), list(s.par)), dtype=float) for p in xi])
    out.append(judge("reference_shape", "compiled shape kernel equals the prototype's s(ξ)", max_rel_diff(el.shape(xi, s.par), sv),
                     tol, "relative max difference", "7 random points"))
    return out

