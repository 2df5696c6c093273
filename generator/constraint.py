"""Constraints Φ(w, p) = 0, defined symbolically and emitted as C kernels like elements.

A constraint acts on *markers*: points and direction vectors of m components that are linear in
the system's coordinates, w = C q + w0. Every marker the runtime offers is linear in q — a
rigid body in natural coordinates (p = r + ξ r_x + η r_y [+ ζ r_z]), an ANCF node's r or slope,
a material point of an element (p = S(ξ) q), a point fixed in space (C = 0) — so one kernel per
joint type serves every pair of bodies, and the chain rule to q is the constant matrix C:

    Φ_q = Φ_w C,    ∂(Φ_qᵀλ)/∂q = Cᵀ H_w(λ) C,    H_w(λ) = Σ_i λ_i ∂²Φ_i/∂w².

The definition gives Φ as sympy expressions in the marker components and the parameters; this
module derives Φ_w and H_w(λ) exactly, optimises them (CSE) and renders the C source, header,
manifest and formulas of ``generated/constraints/<name>/`` through the same publication, cache
and provenance as the elements. Parameters listed in ``drive`` change in time: the runtime
evaluates them from the user's f(t) once per time step (never from C).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Callable, Sequence

import sympy as sp

from .cprinter import ccode
from .emit import RenderedElement, _environment, _version
from .prototype import PrototypeError

FORMAT = 1
# "coordinate": a scalar unknown of the system in the first component (the others unused), e.g.
# the arc coordinate s of a sliding joint, carried by its own node (runtime/multibody/joints.py)
MARKER_KINDS = ("point", "direction", "coordinate")


@dataclass(frozen=True)
class Marker:
    """One input of a constraint: a point or a direction vector (m components)."""

    name: str
    kind: str = "point"
    doc: str = ""


@dataclass
class ConstraintSpec:
    """A constraint type: Φ(markers, params) as a function returning a list of sympy expressions.

    ``phi(w, p)`` receives ``w[name]`` (an m × 1 sympy Matrix per marker) and ``p[name]`` (a
    symbol per parameter) and returns the equations Φ_i, each with the units of length (so that
    the position-level violation is measured in metres). ``drive`` names the parameters that the
    runtime sets from functions of time; ``ground`` is the value of w for a marker fixed in space.
    """

    name: str
    m: int
    markers: Sequence[Marker]
    phi: Callable[[dict, dict], Sequence[sp.Expr]]
    params: Sequence[str] = ()
    drive: Sequence[str] = ()
    description: str = ""
    reference: str = ""
    equation_names: Sequence[str] = ()
    defaults: dict = field(default_factory=dict)

    def validate(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier() or not self.name.isascii():
            raise PrototypeError(f"constraint name {self.name!r} must be a C identifier")
        if self.m not in (2, 3):
            raise PrototypeError(f"constraint {self.name}: m = {self.m!r} must be 2 or 3")
        names = [mk.name for mk in self.markers] + list(self.params)
        if not self.markers:
            raise PrototypeError(f"constraint {self.name}: needs at least one marker")
        for mk in self.markers:
            if not isinstance(mk, Marker) or mk.kind not in MARKER_KINDS:
                raise PrototypeError(f"constraint {self.name}: marker {mk!r} must be Marker(name, 'point' | 'direction' | 'coordinate')")
        for n in names:
            if not isinstance(n, str) or not n.isidentifier() or not n.isascii():
                raise PrototypeError(f"constraint {self.name}: name {n!r} must be an identifier")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise PrototypeError(f"constraint {self.name}: names used twice: {dup}")
        bad = sorted(set(self.drive) - set(self.params))
        if bad:
            raise PrototypeError(f"constraint {self.name}: drive parameters {bad} are not among params {list(self.params)}")


@dataclass
class DerivedConstraint:
    spec: ConstraintSpec
    w: list[sp.Symbol]  # marker components, marker-major
    p: list[sp.Symbol]
    lam: list[sp.Symbol]
    phi: list[sp.Expr]
    jac: sp.Matrix  # n_c × n_w
    hess: sp.Matrix  # n_w × n_w, Σ λ_i ∂²Φ_i/∂w²

    @property
    def n_eq(self) -> int:
        return len(self.phi)

    @property
    def n_w(self) -> int:
        return len(self.w)


def derive(spec: ConstraintSpec) -> DerivedConstraint:
    """Φ, Φ_w and H_w(λ) of a constraint, exactly (sympy differentiation)."""
    spec.validate()
    m = spec.m
    w_syms, w = [], {}
    for mk in spec.markers:
        comps = [sp.Symbol(f"{mk.name}_{'xyz'[k]}", real=True) for k in range(m)]
        w_syms += comps
        w[mk.name] = sp.Matrix(comps)
    p = {n: sp.Symbol(n, real=True) for n in spec.params}
    try:
        phi = list(spec.phi(w, p))
    except Exception as exc:  # the user's function: say which constraint
        raise PrototypeError(f"constraint {spec.name}: phi(w, p) raised {type(exc).__name__}: {exc}") from exc
    if not phi:
        raise PrototypeError(f"constraint {spec.name}: phi returned no equations")
    allowed = set(w_syms) | set(p.values())
    for i, e in enumerate(phi):
        e = sp.sympify(e)
        if not isinstance(e, sp.Expr):
            raise PrototypeError(f"constraint {spec.name}: equation {i} is not an expression ({e!r})")
        extra = sorted(str(s) for s in e.free_symbols - allowed)
        if extra:
            raise PrototypeError(f"constraint {spec.name}: equation {i} uses unknown symbols {extra}; use the markers "
                                 f"{[mk.name for mk in spec.markers]} and the params {list(spec.params)}")
        phi[i] = e
    if spec.equation_names and len(spec.equation_names) != len(phi):
        raise PrototypeError(f"constraint {spec.name}: {len(spec.equation_names)} equation names for {len(phi)} equations")
    jac = sp.Matrix([[sp.diff(e, s) for s in w_syms] for e in phi])
    lam = [sp.Symbol(f"lam{i}", real=True) for i in range(len(phi))]
    hess = sp.zeros(len(w_syms), len(w_syms))
    for i, e in enumerate(phi):
        for a, sa in enumerate(w_syms):
            da = jac[i, a]
            if da.free_symbols & set(w_syms):
                for b in range(a, len(w_syms)):
                    v = sp.diff(da, w_syms[b])
                    if v != 0:
                        hess[a, b] += lam[i] * v
    for a in range(len(w_syms)):
        for b in range(a):
            hess[a, b] = hess[b, a]
    return DerivedConstraint(spec, w_syms, list(p.values()), lam, phi, jac, hess)


def _cse(outputs: list[tuple[str, sp.Expr]], prefix: str) -> tuple[list[tuple[str, str]], list[tuple[str, str]], int]:
    """CSE of (target, expression) pairs → C temporaries, C stores and the operation count."""
    exprs = [e for _, e in outputs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), order="none")
    n_ops = int(sum(sp.count_ops(e) for _, e in temps) + sum(sp.count_ops(e) for e in reduced))
    return ([(str(s), ccode(e)) for s, e in temps],
            [(t, ccode(e)) for (t, _), e in zip(outputs, reduced)], n_ops)


def _loads(d: DerivedConstraint) -> dict:
    """C locals that read w, par (and λ) of instance k."""
    return {"w": [(str(s), f"w[{i}]") for i, s in enumerate(d.w)],
            "p": [(str(s), f"par[{i}]") for i, s in enumerate(d.p)],
            "lam": [(str(s), f"lam[{i}]") for i, s in enumerate(d.lam)]}


def render(d: DerivedConstraint, source: str) -> RenderedElement:
    """The C source, header, manifest and formulas of one constraint (in memory)."""
    spec = d.spec
    nc, nw = d.n_eq, d.n_w
    phi_out = [(f"phi[{i}]", e) for i, e in enumerate(d.phi)]
    jac_out = phi_out + [(f"J[{i * nw + a}]", d.jac[i, a]) for i in range(nc) for a in range(nw) if d.jac[i, a] != 0]
    hess_out = [(f"H[{a * nw + b}]", d.hess[a, b]) for a in range(nw) for b in range(nw) if d.hess[a, b] != 0]
    blocks = {}
    ops = {}
    for kind, outs in (("phi", phi_out), ("jacobian", jac_out), ("hessian", hess_out)):
        temps, stores, n_ops = _cse(outs, "t") if outs else ([], [], 0)
        used = {str(s) for _, e in outs for s in sp.sympify(e).free_symbols}
        loads = _loads(d)
        blocks[kind] = {"temps": temps, "stores": stores,
                        "loads": [x for grp in ("w", "p", "lam") for x in loads[grp] if x[0] in used]}
        ops[kind] = n_ops
    linear = all(e == 0 for e in d.hess)
    markers = [{"name": mk.name, "kind": mk.kind, "doc": mk.doc} for mk in spec.markers]
    hash_src = json.dumps({"name": spec.name, "m": spec.m, "markers": markers, "params": list(spec.params),
                           "drive": list(spec.drive), "phi": [sp.srepr(e) for e in d.phi], "format": FORMAT},
                          sort_keys=True)
    spec_hash = hashlib.sha256(hash_src.encode()).hexdigest()
    eq_names = list(spec.equation_names) or [f"Φ{i}" for i in range(nc)]
    ctx = dict(name=spec.name, description=spec.description, reference=spec.reference, version=_version(),
               sympy_version=sp.__version__, source=source, m=spec.m, nc=nc, nw=nw, npar=len(d.p),
               markers=markers, params=list(spec.params), drive=list(spec.drive), blocks=blocks, ops=ops,
               spec_hash=spec_hash, linear=linear, eq_names=eq_names,
               phi_text=[str(e) for e in d.phi])
    env = _environment()
    files = {f"{spec.name}.c": env.get_template("constraint.c.j2").render(**ctx),
             f"{spec.name}.h": env.get_template("constraint.h.j2").render(**ctx),
             "formulas.md": _formulas(d, eq_names)}
    manifest = {
        "name": spec.name, "kind": "constraint", "format": FORMAT, "generator_version": _version(),
        "sympy_version": sp.__version__, "spec_hash": spec_hash, "description": spec.description,
        "reference": spec.reference, "defined_in": source, "m": spec.m, "n_equations": nc, "n_w": nw,
        "markers": markers, "params": list(spec.params), "drive": list(spec.drive), "equations": eq_names,
        "linear": linear, "defaults": {k: float(v) for k, v in sorted(spec.defaults.items())},
        "ops": ops,
    }
    manifest["files"] = {fn: hashlib.sha256(txt.encode()).hexdigest() for fn, txt in sorted(files.items())}
    files["manifest.json"] = json.dumps(manifest, indent=2, ensure_ascii=False) + "\n"
    return RenderedElement(spec.name, files, manifest)


def _formulas(d: DerivedConstraint, eq_names: list[str]) -> str:
    spec = d.spec
    lines = [f"# {spec.name}: {spec.description}", ""]
    if spec.reference:
        lines += [f"Reference: {spec.reference}", ""]
    lines += [f"Markers (m = {spec.m} components each, linear in q: w = C q + w0): "
              + ", ".join(f"`{mk.name}` ({mk.kind}{', ' + mk.doc if mk.doc else ''})" for mk in spec.markers), ""]
    if spec.params:
        lines += ["Parameters: " + ", ".join(f"`{p}`" + (" (driven: set from f(t) once per step)" if p in spec.drive
                                                          else "") for p in spec.params), ""]
    lines += ["## Φ(w, p) = 0", ""]
    for name, e in zip(eq_names, d.phi):
        lines += [f"- {name}: $${sp.latex(e)} = 0$$"]
    nz = sum(1 for x in d.jac if x != 0)
    nh = sum(1 for x in d.hess if x != 0)
    lines += ["", f"Φ_w: {d.n_eq} × {d.n_w}, {nz} non-zeros; H_w(λ) = Σ λ_i ∂²Φ_i/∂w²: {nh} non-zeros"
              + (" (the constraint is linear in w: no tangent term)" if nh == 0 else ""), ""]
    return "\n".join(lines)


def generate(spec: ConstraintSpec, source: str):
    """Derive and render one constraint (nothing is written)."""
    return render(derive(spec), source)
