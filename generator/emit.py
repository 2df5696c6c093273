"""Stage 5 — C emission through Jinja2 templates, plus the manifest and the formulas file.

Everything is rendered in memory first and published as a whole directory, so a failed
generation leaves ``generated/`` as it was. Output is deterministic: no dates, no absolute paths,
no dict-order or hash-seed dependence.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import jinja2
import sympy as sp
from sympy.printing.latex import LatexPrinter

from .body import term_domain
from .cprinter import ccode
from .derive import Derivation, Guard
from .energy import quantity_name, split_quantity
from .prototype import FIELDS
from .optimize import OptimizedAssign, OptimizedTerm

log = logging.getLogger("ancfgen")

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"
KERNEL_KINDS = ("energy", "force", "jacobian", "measures")


def _version() -> str:
    from ancfgen import __version__
    return __version__


def _environment() -> jinja2.Environment:
    try:
        loader: jinja2.BaseLoader = jinja2.PackageLoader("ancfgen.templates", ".")
    except (ImportError, ValueError):
        loader = jinja2.FileSystemLoader(str(TEMPLATE_DIR))
    return jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                              trim_blocks=True, lstrip_blocks=True, autoescape=False)


def param_cname(sym: sp.Symbol) -> str:
    return f"P_{sym.name}"


def signatures(cname: str) -> dict[str, str]:
    r = "const double *restrict"
    w = "double *restrict"
    return {
        "energy": f"int n, {r} q, {r} e0, {r} par, {w} W",
        "force": f"int n, {r} q, {r} e0, {r} par, {w} f",
        "jacobian": f"int n, {r} q, {r} e0, {r} par, {w} f, {w} K",
        "measures": f"int n, {r} q, {r} par, {w} meas",
        "mass": f"int n, {r} par, {w} M",
        "load": f"int n, {r} par, {r} p, {w} Q",
        "shape": f"int npts, {r} xi, {r} pe, {w} s",
        "stress": f"int n, int npts, {r} xi, {r} q, {r} q0, {r} par, {w} out",
    }


KERNEL_FUNCS = {"energy": "energy", "force": "force", "jacobian": "force_jacobian", "measures": "measures",
                "mass": "mass", "load": "distributed_load", "shape": "shape", "stress": "stress"}


def _block_ctx(blocks, subs) -> list[dict]:
    out = []
    for b in blocks:
        if isinstance(b, Guard):
            out.append({"guard": True, "doc": b.doc, "code": b.c_code})
        else:
            # Named outputs (E2, G0, Wqp) become const locals; array outputs (g[0], H[0][1]) are stores.
            out.append({"guard": False,
                        "temps": [(str(s), ccode(e.xreplace(subs))) for s, e in b.temps],
                        "outputs": [(("const double " if t.isidentifier() else "") + t, ccode(e.xreplace(subs)))
                                    for t, e in b.outputs]})
    return out


def _free_names(blocks) -> set[str]:
    names: set[str] = set()
    for b in blocks:
        if isinstance(b, OptimizedAssign):
            for _, e in b.temps + b.outputs:
                names |= {s.name for s in e.free_symbols}
        else:
            names |= set(b.c_code.replace("(", " ").replace(")", " ").replace(";", " ").split())
    return names


def _latex_symbol_names(deriv: Derivation) -> dict:
    dim = deriv.spec.prototype.domain.dim
    names = {}
    for t in deriv.terms:
        for key in t.term.derivatives:
            vec, d = split_quantity(key)  # vector field (r, or the director d) and derivative order
            for k in range(deriv.spec.m):
                sym = sp.Symbol(f"{quantity_name(key)}{k}", real=True)
                if dim == 1:
                    names[sym] = vec + "'" * d[0] + "_{" + "xyz"[k] + "}"
                else:
                    sub = "".join(c * n for c, n in zip("xyz", d))
                    names[sym] = vec + r"_{" + sub + r"," + "xyz"[k] + "}"
        for k, e in enumerate(t.e0):
            names[e] = t.term.measure_names[k].replace("²", "^2").replace("ε", r"\varepsilon").replace("κ", r"\kappa") + "_0"
    return names


@dataclass
class RenderedElement:
    name: str
    files: dict[str, str]  # file name → text
    manifest: dict


def render(deriv: Derivation, optimized: list[OptimizedTerm], source: str, cse: str = "sympy") -> RenderedElement:
    """Render the C source, header, manifest and formulas of one element (in memory)."""
    spec = deriv.spec
    el = deriv.element
    proto, energy = spec.prototype, spec.energy
    dom = proto.domain
    cname = spec.name
    N, m = proto.n, spec.m
    subs = {p: sp.Symbol(param_cname(p)) for p in deriv.params}
    params = [{"name": p.name, "cname": param_cname(p), "index": i} for i, p in enumerate(deriv.params)]
    # Named constants of the domain (Triangle: b_i, c_i, Δ, l_i, μ_i in the vertex coordinates), kept as
    # symbols in tables, weights, M and Q and evaluated once per element as C locals G_<name>; the
    # interval and the rectangle have none.
    constant_defs = list(getattr(dom, "constant_definitions", ()))
    subs.update({c: sp.Symbol(f"G_{c.name}") for c, _ in constant_defs})

    def names_in(exprs) -> set[str]:
        out: set[str] = set()
        for e in exprs:
            out |= {s.name for s in sp.sympify(e).free_symbols}
        return out

    def constants_for(exprs) -> tuple[list[tuple[str, str]], set[str]]:
        """(C definitions of the constants the expressions use, in dependency order; every name used)."""
        need = names_in(exprs)
        for c, d in reversed(constant_defs):
            if c.name in need:
                need |= names_in([d])
        return [(f"G_{c.name}", ccode(d.xreplace(subs))) for c, d in constant_defs if c.name in need], need

    terms_ctx = []
    offset = 0
    stress_offset = 0  # the stress kernel's output per point: per term, its strains then its stresses
    for t, ot in zip(deriv.terms, optimized):
        tables_c = [[[ccode(sp.sympify(v).xreplace(subs)) for v in qp_tab[d]] for d in t.term.derivatives]
                    for qp_tab in t.tables]
        weights_c = [ccode(sp.sympify(qp.weight).xreplace(subs)) for qp in t.quadrature]
        table_constants, table_params = constants_for(
            [v for qp_tab in t.tables for d in t.term.derivatives for v in qp_tab[d]] + [qp.weight for qp in t.quadrature])
        local_names = [s.name for s in t.u]
        e0_names = [s.name for s in t.e0]
        unused = {}
        for kind in KERNEL_KINDS:
            used = _free_names(ot.kernels[kind])
            cand = local_names + (e0_names if kind != "measures" else [])
            unused[kind] = [nm for nm in cand if nm not in used]
        # the stress kernel's scope of the current state evaluates the measures and (a density term) the stresses
        used_stress = _free_names(ot.kernels["measures"]) | _free_names(ot.kernels["stress"])
        unused["stress"] = [nm for nm in local_names if nm not in used_stress]
        terms_ctx.append({
            "name": t.term.name, "kind": t.term.kind, "order": t.order, "nqp": len(t.quadrature),
            "nd": len(t.term.derivatives), "nu": t.nu, "nmeas": t.nmeas, "offset": offset,
            "quad_desc": term_domain(dom, t.term).describe_quadrature(t.order),
            "deriv_names": [quantity_name(d) for d in t.term.derivatives],
            "tables": tables_c, "weights": weights_c, "table_params": table_params, "table_constants": table_constants,
            "local_names": local_names, "e0_names": e0_names, "unused": unused,
            "W_text": (f"W = {t.term.latex.get('W_text', 'W(u)')} (measures reported: "
                       f"{', '.join(t.term.measure_names)})" if t.term.kind == "density" else
                       f"W = ½ (e − e0)ᵀ D (e − e0), e = ({', '.join(t.term.measure_names)})"
                       + (" with e = √(κ²)" if t.term.kind == "magnitude" else "")),
            "blocks": {kind: _block_ctx(ot.kernels[kind], subs) for kind in KERNEL_KINDS + ("point", "stress")},
            "stress_offset": stress_offset, "strain_names": t.strain_names, "stress_names": t.stress_names,
        })
        offset += len(t.quadrature) * t.nmeas
        stress_offset += 2 * t.nmeas

    mass = [(i, j, ccode(deriv.M_FEM[i, j].xreplace(subs))) for i in range(N) for j in range(i, N)]
    mass_constants, mass_params = constants_for(deriv.M_FEM)
    load_constants, load_params = constants_for(deriv.load_shape)
    load = [ccode(v.xreplace(subs)) for v in deriv.load_shape]
    ref = sp.symbols(f"xi0:{dom.dim}")
    expand = getattr(dom, "expand", sp.expand)  # the domain's normal form (derive.py); sp.expand by default
    # A composite domain gives each shape function as a Piecewise over its pieces (a branch in C).
    shape_of = getattr(dom, "shape_expression", None)
    shape_exprs = [shape_of(s, ref) if shape_of else expand(sp.sympify(s).subs(dom.to_material(ref)))
                   for s in proto.shape_functions]
    shape = [ccode(e.xreplace(subs)) for e in shape_exprs]
    sigs = signatures(cname)

    coordinate_lines = []
    for j, dof in enumerate(proto.dofs):
        idx = [c.index for c in el.coordinates if c.dof == j]
        coordinate_lines.append(f"q[{idx[0]}..{idx[-1]}] = {dof.ancf_name} of node {dof.node + 1} (FEM DOF {dof.kind})")
    provenance = [
        f"Prototype: {proto.name} — {proto.description}",
        f"  reference: {proto.reference}" if proto.reference else "  reference: —",
        f"  {N} shape functions on {dom.canonical()}; ANCF transform S = s ⊗ I_{m}, {el.ndof} coordinates",
        *[f"  field {f}: ANCF vector {FIELDS[f][0]} = (M ⊗ I_{m}) q with M = ({', '.join(str(sp.factor(e)) for e in fs)})"
          for f, fs in sorted(proto.fields.items())],
        f"Energy: {energy.name} — {energy.description}",
    ]
    for tc in terms_ctx:
        provenance.append(f"  term {tc['name']}: {tc['W_text']}; quadrature: {tc['quad_desc']}")
    if proto.parameters:
        provenance.append("Generator parameters: " + ", ".join(f"{k} = {v!r}" for k, v in sorted(proto.parameters.items())))
    provenance.append(f"Defined in: {source}")

    pairs = [(c, k, l, k == l and N % 2 == 0)
             for c, (k, l) in enumerate((k, l) for k in range(m) for l in range(k, m))]
    # built-ins are regenerated by name; a user's element from its definition file
    regenerate = cname if source.startswith("ancfgen.") else f"{source} --out DIR"
    ctx = dict(name=cname, cname=cname, regenerate=regenerate, description=spec.description, version=_version(),
               pairs=pairs,
               sympy_version=sp.__version__, spec_hash=spec.hash(), provenance=provenance,
               coordinate_lines=coordinate_lines, N=N, m=m, ndof=el.ndof, dim=dom.dim, params=params,
               nmeas=deriv.n_measures, nstress=stress_offset, terms=terms_ctx, mass=mass, load=load, shape=shape,
               density=energy.density.name, measure_word=getattr(dom, "measure_word", "length" if dom.dim == 1 else "area"),
               mass_params=mass_params, load_params=load_params, mass_constants=mass_constants,
               load_constants=load_constants,
               shape_params=names_in(shape_exprs),
               sig_energy=sigs["energy"], sig_force=sigs["force"], sig_jacobian=sigs["jacobian"],
               sig_measures=sigs["measures"], sig_mass=sigs["mass"], sig_load=sigs["load"], sig_shape=sigs["shape"], sig_stress=sigs["stress"],
               kernels=[{"cname": f"{cname}_{KERNEL_FUNCS[k]}", "signature": sigs[k]} for k in KERNEL_FUNCS])
    env = _environment()
    c_src = env.get_template("element.c.j2").render(**ctx)
    header = env.get_template("element.h.j2").render(**ctx)

    ops = {}
    for ot in optimized:
        for kind in KERNEL_KINDS:
            b, a = ot.ops(kind)
            ops.setdefault(kind, {"before_cse": 0, "after_cse": 0, "per_term": {}})
            ops[kind]["before_cse"] += b
            ops[kind]["after_cse"] += a
            ops[kind]["per_term"][ot.name] = {"before_cse": b, "after_cse": a}
        # the stress kernel: its point tables and its stresses (the measures it reuses are counted above)
        (bp, ap), (bs, as_) = ot.ops("point"), ot.ops("stress")
        ops.setdefault("stress", {"before_cse": 0, "after_cse": 0, "per_term": {}})
        ops["stress"]["before_cse"] += bp + bs
        ops["stress"]["after_cse"] += ap + as_
        ops["stress"]["per_term"][ot.name] = {"before_cse": bp + bs, "after_cse": ap + as_}
    shapes = {
        "q": ["n", el.ndof], "e0": ["n", deriv.n_measures], "par": ["n", len(params)], "W": ["n"],
        "f": ["n", el.ndof], "K": ["n", el.ndof, el.ndof], "meas": ["n", deriv.n_measures],
        "M": ["n", el.ndof, el.ndof], "p": ["n", m], "Q": ["n", el.ndof], "xi": ["npts", dom.dim],
        "pe": [len(params)], "s": ["npts", N], "q0": ["n", el.ndof], "out": ["n", "npts", stress_offset],
    }
    manifest = {
        "name": cname, "format": 1, "generator_version": _version(), "sympy_version": sp.__version__,
        "spec_hash": spec.hash(), "description": spec.description, "defined_in": source,
        "prototype": {"name": proto.name, "description": proto.description, "reference": proto.reference,
                      "domain": dom.canonical(), "dim": dom.dim, "n_shape": N, "n_nodes": len(proto.nodes),
                      "dofs": [{"node": d.node, "kind": d.kind, "ancf": d.ancf_name} for d in proto.dofs],
                      "parameters": {k: v for k, v in sorted(proto.parameters.items())}},
        "m": m, "ndof": el.ndof,
        "node_dofs": [[d.ancf_name for d in proto.dofs_of_node(i)] for i in range(len(proto.nodes))],
        "coordinates": [{"index": c.index, "node": c.node, "vector": c.vector, "component": c.component,
                         "label": c.label} for c in el.coordinates],
        "params": [p["name"] for p in params],
        "geometry": [s.name for s in dom.geometry], "material": [s.name for s in energy.material],
        "density": energy.density.name,
        "energy": {"name": energy.name, "description": energy.description, "notes": energy.notes},
        "terms": [{"name": tc["name"], "kind": tc["kind"], "order": tc["order"], "nqp": tc["nqp"],
                   "nmeas": tc["nmeas"], "offset": tc["offset"], "quadrature": tc["quad_desc"],
                   "measures": t.term.measure_names, "locals": tc["local_names"]}
                  for tc, t in zip(terms_ctx, deriv.terms)],
        "n_measures": deriv.n_measures,
        "kernels": {k: {"symbol": f"{cname}_{KERNEL_FUNCS[k]}", "signature": sigs[k]} for k in KERNEL_FUNCS},
        "shapes": shapes,
        "op_counts": ops,
        # the stress kernel's output per point (out[el][point][k]): per term its strains e − e0 (a density
        # term: e) at offset, then the conjugate stresses ∂W/∂e at offset + nmeas
        "stress": {"n": stress_offset,
                   "terms": [{"name": tc["name"], "offset": tc["stress_offset"], "strains": tc["strain_names"],
                              "stresses": tc["stress_names"], "section_points": t.term.section_points}
                             for tc, t in zip(terms_ctx, deriv.terms)]},
    }
    if cse != "sympy":  # recorded only when not the default, so default output stays as it was
        manifest["cse_backend"] = cse
    # Domains other than the interval and the rectangle (whose layouts the runtime knows) record the
    # reference coordinates of their nodes and which geometry parameters may be negative.
    if hasattr(dom, "reference_of"):
        manifest["prototype"]["node_reference"] = [[float(v) for v in dom.reference_of(nd)] for nd in proto.nodes]
    if getattr(dom, "signed_geometry", ()):
        manifest["prototype"]["signed_parameters"] = [g.name for g in dom.signed_geometry]
    formulas = render_formulas(deriv, ctx, ops)
    files = {f"{cname}.c": c_src, f"{cname}.h": header, "formulas.md": formulas}
    manifest["files"] = {fn: hashlib.sha256(txt.encode()).hexdigest() for fn, txt in sorted(files.items())}
    files["manifest.json"] = json.dumps(manifest, indent=2, ensure_ascii=False) + "\n"
    return RenderedElement(cname, files, manifest)


class _MemoLatexPrinter(LatexPrinter):
    """sympy's LaTeX printer, printing each distinct sub-expression once.

    The formulas of an element repeat sub-expressions many times over: the entries of a symmetric
    K_FEM twice, a triangle's area and edge terms in every entry, the energy's gradient inside its
    Hessian. sympy prints each occurrence anew, and sorting the terms for printing dominated the
    generation of the triangles (the Specht triangle's formulas.md took ~2/3 of its generation).
    LatexPrinter keeps no state between sub-expressions, so a sub-expression prints the same
    wherever it occurs, and the output is byte-identical (tests/generator/test_determinism.py compares it).
    """

    def __init__(self, settings: dict) -> None:
        super().__init__(settings)
        self._memo: dict = {}

    def _print(self, expr, **kwargs) -> str:
        if kwargs:  # printed with extra context (e.g. an exponent): not the plain form
            return super()._print(expr, **kwargs)
        try:
            hit = self._memo.get(expr)
        except TypeError:  # unhashable (a mutable matrix)
            return super()._print(expr)
        if hit is None:
            hit = self._memo[expr] = super()._print(expr)
        return hit


# One printer per set of symbol names, kept across elements in one process:
# every plate element shares the plate energy's W, ∂W/∂u and ∂²W/∂u², whose printing (≈ 2.5 s per
# exact-curvature plate) dominated `ancfgen generate --all`.
_PRINTERS: dict = {}


def _printer(names: dict) -> _MemoLatexPrinter:
    key = tuple(sorted(((str(k), v) for k, v in names.items())))
    pr = _PRINTERS.get(key)
    if pr is None or len(pr._memo) > 200000:
        if len(_PRINTERS) > 64:
            _PRINTERS.clear()
        pr = _PRINTERS[key] = _MemoLatexPrinter({"symbol_names": names, "mat_delim": "["})
    return pr


def _latex_matrix(M: sp.Matrix, names) -> str:
    return _printer(names).doprint(sp.ImmutableMatrix(M))


def _latex(e, names: dict) -> str:
    if isinstance(e, sp.MatrixBase):
        e = sp.ImmutableMatrix(e)
    return _printer(names).doprint(e)


def render_formulas(deriv: Derivation, ctx: dict, ops: dict) -> str:
    spec = deriv.spec
    names = _latex_symbol_names(deriv)
    lat = lambda e: _latex(e, names)  # noqa: E731
    terms = []
    for t in deriv.terms:
        nu = t.nu
        terms.append({
            "name": t.term.name, "latex": t.term.latex, "quad": term_domain(spec.prototype.domain, t.term).describe_quadrature(t.order),
            "u": lat(t.u.T), "measures": [lat(e) for e in t.term.measures], "measure_names": t.term.measure_names,
            "D": t.term.latex.get("D") or lat(t.term.stiffness), "W": lat(t.W),
            "gradient": [lat(g) for g in t.gradient],
            "hessian": [(i, j, lat(t.hessian[i, j])) for i in range(nu) for j in range(i, nu)],
            "local": [lat(s) for s in t.u],
        })
    env = _environment()
    return env.get_template("formulas.md.j2").render(
        name=spec.name, description=spec.description, proto=spec.prototype, energy=spec.energy, m=spec.m,
        ndof=deriv.element.ndof, version=ctx["version"], sympy_version=ctx["sympy_version"], spec_hash=ctx["spec_hash"],
        # a composite domain prints each shape function piece by piece (cases), not as Σ χ_t p_t
        shape=[spec.prototype.domain.shape_latex(s, lambda e: lat(sp.factor(e)))
               if hasattr(spec.prototype.domain, "shape_latex") else lat(sp.factor(s))
               for s in spec.prototype.shape_functions],
        dofs=[(j + 1, d.node + 1, d.kind, d.ancf_name) for j, d in enumerate(spec.prototype.dofs)],
        q=[c.label for c in deriv.element.coordinates],
        M=_latex_matrix(deriv.M_FEM, names), Q=_latex_matrix(deriv.Q_FEM.T, names),
        K=[(k, _latex_matrix(v, names)) for k, v in deriv.K_FEM.items()], terms=terms, ops=ops,
        constants=[(lat(c), lat(d)) for c, d in getattr(spec.prototype.domain, "constant_definitions", ())])


def is_ancfgen_folder(path: Path, name: str | None = None) -> bool:
    """True if ``path`` is a real directory holding a manifest.json that ancfgen wrote for an
    element called ``name`` (default: the folder's name): the only kind of folder ``publish``
    replaces."""
    if path.is_symlink() or not path.is_dir():
        return False
    from ancfgen.runtime.errors import AncfgenError
    from ancfgen.runtime.kernels.element import read_manifest
    try:
        man = read_manifest(path / "manifest.json")
    except AncfgenError:
        return False
    return (isinstance(man, dict) and man.get("name") == (path.name if name is None else name)
            and "generator_version" in man and "spec_hash" in man)


# Hidden folders publish() creates next to <name>: ".<name>.new-XXXXXXXX" (being written) and
# ".<name>.old-XXXXXXXX" (the previous copy, without renameat2); and the names of earlier versions
# (".<name>.XXXXXXXX", ".<name>.old.XXXXXXXX/x"). mkdtemp's suffix is 8 of [a-z0-9_].
_LEFTOVER = re.compile(r"^\.([A-Za-z_][A-Za-z0-9_]*)\.(new-|old-|old\.|)([a-z0-9_]{8})$")


def recover(out_root: Path) -> list[str]:
    """Clean up after publications that were interrupted (killed) in ``out_root``: a missing
    ``<name>`` whose previous copy survives as a hidden ``.old`` folder is put back, every other
    leftover is removed. Returns what was done, one line each. Call with the folder lock held."""
    done = []
    try:
        names = sorted(os.listdir(out_root))
    except OSError:
        return done
    for fn in names:
        m = _LEFTOVER.match(fn)
        if not m:
            continue
        path = out_root / fn
        if path.is_symlink() or not path.is_dir():
            continue  # not something publish() made
        name, kind = m.group(1), m.group(2)
        final = out_root / name
        old = path / "x" if kind == "old." else path
        if not _only_ours(path, name):
            continue  # a folder of the user's that merely looks like ours: leave it alone
        if kind.startswith("old") and not os.path.lexists(final) and is_ancfgen_folder(old, name):
            os.replace(old, final)
            done.append(f"restored {final} from {path.name}, left by an interrupted publication")
        else:
            done.append(f"removed {path}, left by an interrupted publication")
        shutil.rmtree(path, ignore_errors=True)
    return done


def _only_ours(path: Path, name: str) -> bool:
    """Whether a hidden folder holds nothing but files publish() writes (or, in the older layout,
    one such folder "x"), so that removing it cannot delete anything of the user's."""
    ours = {f"{name}.c", f"{name}.h", "manifest.json", "formulas.md"}
    try:
        for entry in os.scandir(path):
            if entry.name == "x" and entry.is_dir(follow_symlinks=False):
                if not _only_ours(Path(entry.path), name):
                    return False
            elif entry.name not in ours or not entry.is_file(follow_symlinks=False):
                return False
    except OSError:
        return False
    return True


def _not_ours(final: Path, rendered: RenderedElement) -> list[str]:
    """The entries of an element folder that ancfgen did not write (sorted): anything but the files
    the folder's manifest lists, its manifest.json and the files about to be written, and anything
    that is not a regular file. Publishing replaces the whole folder, so these would be lost."""
    from ancfgen.runtime.errors import AncfgenError
    from ancfgen.runtime.kernels.element import read_manifest
    try:
        man = read_manifest(final / "manifest.json")
        listed = man.get("files") if isinstance(man, dict) else None
    except AncfgenError:
        listed = None
    ours = {"manifest.json", f"{rendered.name}.c", f"{rendered.name}.h", "formulas.md", *rendered.files}
    if isinstance(listed, dict):
        ours |= {k for k in listed if isinstance(k, str)}
    try:
        entries = list(os.scandir(final))
    except OSError:
        return []
    return sorted(e.name + ("/" if e.is_dir(follow_symlinks=False) else "") for e in entries
                  if e.name not in ours or not e.is_file(follow_symlinks=False))


@contextmanager
def _folder_lock(out_root: Path) -> Iterator[None]:
    """flock on the output folder itself (no lock file: generated/ must hold only elements), so
    that concurrent ``ancfgen generate`` runs never clean up each other's folders in progress."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    fd = os.open(out_root, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directories atomically (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    import ctypes
    import errno
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    AT_FDCWD, RENAME_EXCHANGE = -100, 2
    if fn(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def publish(rendered: RenderedElement, out_root: str | os.PathLike) -> Path:
    """Write the element's files as one directory ``out_root/<name>``, replacing an older one
    atomically: a reader sees the old folder or the new one, never none (renameat2 exchange;
    elsewhere a kill between two renames is repaired by the next run's ``recover``). Only a folder
    that ancfgen wrote is replaced; anything else at that path is an OutputError."""
    from ancfgen.runtime.errors import OutputError
    out_root = Path(out_root)
    try:
        out_root.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"output folder {out_root} exists and is not a directory; choose another --out") from None
    if not out_root.is_dir():
        raise OutputError(f"output folder {out_root} is not a directory; choose another --out")
    final = out_root / rendered.name
    with _folder_lock(out_root):
        for line in recover(out_root):
            log.warning("%s", line)
        if os.path.lexists(final) and not is_ancfgen_folder(final):
            raise OutputError(f"{final} exists and was not written by ancfgen (it holds no ancfgen manifest.json for "
                              f"{rendered.name}); it is left alone: move it away or choose another --out")
        foreign = _not_ours(final, rendered) if os.path.lexists(final) else []
        if foreign:
            shown = ", ".join(foreign[:8]) + (f" and {len(foreign) - 8} more" if len(foreign) > 8 else "")
            raise OutputError(f"{final} holds files ancfgen did not write ({shown}); replacing the folder would delete "
                              f"them, so it is left alone: move them out of {final} or choose another --out")
        tmp = Path(tempfile.mkdtemp(prefix=f".{rendered.name}.new-", dir=out_root))
        try:
            for fn, text in sorted(rendered.files.items()):
                with open(tmp / fn, "w", encoding="utf-8", newline="\n") as fh:
                    fh.write(text)
                    fh.flush()
                    os.fsync(fh.fileno())  # a crash after the rename must not publish empty files
            os.chmod(tmp, 0o755)
            _fsync_dir(tmp)
            if not os.path.lexists(final):
                os.replace(tmp, final)
            elif _exchange(tmp, final):
                shutil.rmtree(tmp, ignore_errors=True)  # tmp now holds the previous copy
            else:
                old = Path(tempfile.mkdtemp(prefix=f".{rendered.name}.old-", dir=out_root))
                os.rmdir(old)  # the name only: a kill after the next line is repaired by recover()
                os.replace(final, old)
                os.replace(tmp, final)
                shutil.rmtree(old, ignore_errors=True)
            _fsync_dir(out_root)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    from ancfgen.runtime.kernels import constraint, element
    element.forget_lookups()  # the new folder may shadow an element or constraint this process already looked up
    constraint.forget_lookups()
    return final
