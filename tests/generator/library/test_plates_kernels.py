"""Kirchhoff ANCF thin plates from the BFS (16 → 48 DOF) and Melosh/ACM (12 → 36 DOF) rectangles.

Prototype checks are symbolic (sympy): Kronecker property, the stated polynomial spaces. Kernel
checks use the committed generated/ folders and independent references computed here with numpy
Gauss quadrature (8 × 8 points, exact to degree 15 per direction) of the prototype's shape
functions: M_ANC = M_FEM ⊗ I, Q_ANC = Q_FEM ⊗ g, the linearisation identity at the flat
reference (z block = K_FEM,bend, in-plane blocks = membrane stiffness, no coupling), rigid
motions, central finite differences at large deformation, symmetry, and the constant bending
stiffness K_FEM,bend ⊗ I of the "linear" bending option.
"""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.spatial.transform import Rotation

from ancfgen.generator.domain import x, y
from ancfgen.generator.library import acm_plate, bfs_plate
from ancfgen.runtime.element import Element

ROOT = Path(__file__).resolve().parents[3]
PROTOTYPES = {"bfs_plate": bfs_plate.PROTOTYPE, "acm_plate": acm_plate.PROTOTYPE}
EXACT = ["bfs_plate", "acm_plate"]
LINEAR = {"bfs_plate_linear": "bfs_plate", "acm_plate_linear": "acm_plate"}
A, B = sp.Symbol("a", positive=True), sp.Symbol("b", positive=True)

# The stated polynomial spaces (docs/elements.md: BFS, ACM).
SPACES = {
    "bfs_plate": [x**i * y**j for i in range(4) for j in range(4)],  # bicubic
    "acm_plate": [sp.Integer(1), x, y, x**2, x * y, y**2, x**3, x**2 * y, x * y**2, y**3, x**3 * y, x * y**3],
}

_ELEMENTS: dict[str, Element] = {}


def element(name: str) -> Element:
    if name not in _ELEMENTS:
        _ELEMENTS[name] = Element(ROOT / "generated" / name)
    return _ELEMENTS[name]


def proto_of(name: str):
    return PROTOTYPES[LINEAR.get(name, name)]


# --------------------------------------------------------------------------- prototype (symbolic)
@pytest.mark.parametrize("name", EXACT)
def test_kronecker_property(name):
    P = proto_of(name).validate()  # symbolic φ_j(s_i) = δ_ij, raises otherwise
    assert P.domain.a == A and P.domain.b == B
    # Independent re-check: the DOF functionals applied by hand at the corners.
    ops = {"w": lambda f: f, "w_x": lambda f: sp.diff(f, x), "w_y": lambda f: sp.diff(f, y),
           "w_xy": lambda f: sp.diff(f, x, y)}
    corners = [(0, 0), (A, 0), (A, B), (0, B)]
    Phi = sp.Matrix(P.n, P.n, lambda j, i: sp.simplify(
        ops[P.dofs[j].kind](P.shape_functions[i]).subs({x: corners[P.dofs[j].node][0], y: corners[P.dofs[j].node][1]})))
    assert Phi == sp.eye(P.n)
    assert [{x: p[x], y: p[y]} for p in P.nodes] == [{x: cx, y: cy} for cx, cy in corners]


def _interpolant(P, f):
    """Σ_j φ_j(f) s_j: the prototype's interpolant of the scalar field f."""
    return sp.expand(sum(d.apply(f, P.domain, P.nodes[d.node]) * s for d, s in zip(P.dofs, P.shape_functions)))


@pytest.mark.parametrize("name", EXACT)
def test_polynomial_space(name):
    P, space = proto_of(name), SPACES[name]
    assert len(space) == P.n
    # The shape functions span exactly the stated space: every s_i lies in it and they are independent.
    coeffs = []
    for s in P.shape_functions:
        poly = sp.Poly(sp.expand(s), x, y)
        monoms = {x**i * y**j for i, j in poly.monoms()}
        assert monoms <= set(space), f"{name}: shape function {s} leaves the stated space: {monoms - set(space)}"
        coeffs.append([poly.coeff_monomial(mono) for mono in space])
    assert sp.Matrix(coeffs).rank() == P.n
    # Reproduction: the interpolant of every polynomial of the space is the polynomial itself
    # (in particular every complete quadratic and cubic).
    for f in space:
        assert sp.expand(_interpolant(P, f) - f) == 0, f"{name} does not reproduce {f}"
    c = sp.symbols("c0:10")
    cubic = sum(ci * mono for ci, mono in zip(c, [1, x, y, x**2, x * y, y**2, x**3, x**2 * y, x * y**2, y**3]))
    assert sp.expand(_interpolant(P, cubic) - cubic) == 0
    if name == "acm_plate":  # the 12-term space is not bicubic
        assert sp.expand(_interpolant(P, x**2 * y**2) - x**2 * y**2) != 0


# --------------------------------------------------------------------------- numeric references
def gauss_rect(a, b, n=8):
    t, w = np.polynomial.legendre.leggauss(n)
    t, w = (t + 1) / 2, w / 2
    X, Y = np.meshgrid(a * t, b * t, indexing="ij")
    W = np.outer(w, w) * a * b
    return X.ravel(), Y.ravel(), W.ravel()


_LAMBDAS: dict = {}


def shape_tables(name, a, b, orders):
    """D^order s_i at the 8×8 Gauss points of the a×b rectangle: {order: array (npts, N)}."""
    P = proto_of(name)
    X, Y, W = gauss_rect(a, b)
    out = {}
    for o in orders:
        key = (LINEAR.get(name, name), o)
        if key not in _LAMBDAS:
            fs = [sp.diff(s, x, o[0], y, o[1]) if any(o) else s for s in P.shape_functions]
            _LAMBDAS[key] = sp.lambdify((x, y, A, B), fs, "numpy")
        vals = _LAMBDAS[key](X, Y, a, b)
        out[o] = np.array([np.broadcast_to(np.asarray(v, dtype=float), X.shape) for v in vals]).T
    return out, W


def C_matrix(nu):
    return np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])


def K_bending_fem(name, a, b, E, nu, h):
    """∫ Bᵀ D_κ B dA, B rows (w_xx, w_yy, 2 w_xy)."""
    T, W = shape_tables(name, a, b, [(2, 0), (0, 2), (1, 1)])
    Bm = np.stack([T[(2, 0)], T[(0, 2)], 2 * T[(1, 1)]], axis=1)  # (npts, 3, N)
    D = E * h**3 / (12 * (1 - nu**2)) * C_matrix(nu)
    return np.einsum("p,pai,ab,pbj->ij", W, Bm, D, Bm)


def K_membrane_fem(name, a, b, E, nu, h):
    """∫ Bᵀ D_ε B dA over (u_1..u_N, v_1..v_N), ε = (u_x, v_y, u_y + v_x)."""
    T, W = shape_tables(name, a, b, [(1, 0), (0, 1)])
    sx, sy = T[(1, 0)], T[(0, 1)]
    Z = np.zeros_like(sx)
    Bm = np.stack([np.concatenate([sx, Z], 1), np.concatenate([Z, sy], 1), np.concatenate([sy, sx], 1)], axis=1)
    D = E * h / (1 - nu**2) * C_matrix(nu)
    return np.einsum("p,pai,ab,pbj->ij", W, Bm, D, Bm)


def par_of(el, **kw):
    return np.array([kw[p] for p in el.params], dtype=float)


PAR = dict(a=0.4, b=0.25, E=7.0e4, nu=0.3, h=0.05, rhoh=2.7)
THICK = dict(a=0.4, b=0.25, E=1.0e3, nu=0.25, h=0.2, rhoh=1.0)  # bending and membrane of similar size


def field_state(el, phi, a, b):
    """q of the position field given by phi(x, y) → (r, r_x, r_y, r_xy) at the four corners."""
    vals = [phi(cx, cy) for cx, cy in [(0, 0), (a, 0), (a, b), (0, b)]]
    q = np.zeros(el.ndof)
    for c in el.manifest["coordinates"]:
        q[c["index"]] = vals[c["node"]][{"r": 0, "r_x": 1, "r_y": 2, "r_xy": 3}[c["vector"]]][c["component"]]
    return q


def flat(X, Y):
    return np.array([X, Y, 0.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.zeros(3)


def shell(X, Y, R=0.7, stretch=1.1, twist=0.6):
    """A doubly curved, stretched, twisted surface: a large deformation of the flat plate."""
    r = np.array([stretch * R * np.sin(X / R), Y + twist * X * Y, R * (1 - np.cos(X / R)) + 0.3 * Y**2])
    rx = np.array([stretch * np.cos(X / R), twist * Y, np.sin(X / R)])
    ry = np.array([0.0, 1 + twist * X, 0.6 * Y])
    rxy = np.array([0.0, twist, 0.0])
    return r, rx, ry, rxy


def prepared(name, **par):
    el = element(name)
    return el, par_of(el, **par), (lambda phi: field_state(el, phi, par["a"], par["b"]))


def rigid(el, q, R, t):
    Q = q.copy()
    for j, d in enumerate(el.manifest["prototype"]["dofs"]):
        sl = slice(3 * j, 3 * j + 3)
        Q[sl] = R @ q[sl] + (t if d["ancf"] == "r" else 0.0)
    return Q


def relerr(a, b):
    d = np.max(np.abs(np.asarray(a) - np.asarray(b)))
    return 0.0 if d == 0 else d / np.max(np.abs(b))


ALL = EXACT + list(LINEAR)


# --------------------------------------------------------------------------- constant blocks
@pytest.mark.parametrize("name", ALL)
def test_manifest_layout(name):
    el = element(name)
    assert el.params == ["a", "b", "E", "nu", "h", "rhoh"]
    assert el.m == 3 and el.ndof == 3 * proto_of(name).n
    assert [t.name for t in el.terms] == ["membrane", "bending"]
    assert {t.name: t.order for t in el.terms} == {"membrane": 4, "bending": 4 if "bfs" in name else 3}


@pytest.mark.parametrize("name", ALL)
def test_mass_is_fem_mass_kron_identity(name):
    el, par, _ = prepared(name, **PAR)
    T, W = shape_tables(name, PAR["a"], PAR["b"], [(0, 0)])
    S = T[(0, 0)]
    M_fem = PAR["rhoh"] * np.einsum("p,pi,pj->ij", W, S, S)
    M = el.mass(par)[0]
    assert relerr(M, np.kron(M_fem, np.eye(3))) < 1e-13
    # and the compiled shape kernel agrees with the prototype
    X, Y, _ = gauss_rect(PAR["a"], PAR["b"])
    xi = np.stack([X / PAR["a"], Y / PAR["b"]], 1)
    assert relerr(el.shape(xi, par), S) < 1e-13


@pytest.mark.parametrize("name", ALL)
def test_gravity_load_is_fem_load_kron_g(name):
    el, par, _ = prepared(name, **PAR)
    T, W = shape_tables(name, PAR["a"], PAR["b"], [(0, 0)])
    Q_fem = PAR["rhoh"] * W @ T[(0, 0)]
    g = np.array([0.3, -1.2, -9.81])
    Q = el.distributed_load(par, PAR["rhoh"] * g)[0]
    assert relerr(Q, np.kron(Q_fem, g)) < 1e-13


# --------------------------------------------------------------------------- linearisation identity
@pytest.mark.parametrize("name", ALL)
def test_linearisation_at_flat_reference(name):
    el, par, state = prepared(name, **PAR)
    q0 = state(flat)
    e0 = el.measures(q0, par)
    assert np.max(np.abs(e0)) < 1e-14  # flat reference: ε0 = κ0 = 0
    f, K = el.force_jacobian(q0, e0, par)
    f, K = f[0], K[0]
    N = el.n_shape
    ix, iy, iz = (np.arange(N) * 3 + k for k in range(3))
    Kb = K_bending_fem(name, PAR["a"], PAR["b"], PAR["E"], PAR["nu"], PAR["h"])
    Km = K_membrane_fem(name, PAR["a"], PAR["b"], PAR["E"], PAR["nu"], PAR["h"])
    scale = np.max(np.abs(K))
    assert np.max(np.abs(f)) < 1e-10 * scale * max(PAR["a"], PAR["b"])
    assert relerr(K[np.ix_(iz, iz)], Kb) < 1e-11
    inplane = np.concatenate([ix, iy])
    if name in LINEAR:  # the linearised bending acts on every component: + K_FEM,bend on u and on v
        Km = Km + np.kron(np.eye(2), Kb)
    assert relerr(K[np.ix_(inplane, inplane)], Km) < 1e-11
    assert np.max(np.abs(K[np.ix_(inplane, iz)])) < 1e-12 * scale


def test_bfs_bending_needs_four_points():
    """Why the BFS default is 4 × 4 bending points: w_xx² has degree 6 in y (H''(ξ)·H(η) squared)."""
    a, b, E, nu, h = 0.4, 0.25, 1.0, 0.3, 1.0
    exact = K_bending_fem("bfs_plate", a, b, E, nu, h)

    def with_rule(n):
        P = proto_of("bfs_plate")
        t, w = np.polynomial.legendre.leggauss(n)
        t, w = (t + 1) / 2, w / 2
        X, Y = (v.ravel() for v in np.meshgrid(a * t, b * t, indexing="ij"))
        W = np.outer(w, w).ravel() * a * b
        fs = [sp.lambdify((x, y), sp.diff(s, *o).subs({A: a, B: b}), "numpy") for o in ((x, 2), (y, 2), (x, y))
              for s in P.shape_functions]
        vals = np.array([np.broadcast_to(np.asarray(f(X, Y), float), X.shape) for f in fs]).reshape(3, 16, -1)
        Bm = np.transpose(vals, (2, 0, 1)) * np.array([1, 1, 2])[None, :, None]
        return np.einsum("p,pai,ab,pbj->ij", W, Bm, E * h**3 / (12 * (1 - nu**2)) * C_matrix(nu), Bm)

    assert relerr(with_rule(4), exact) < 1e-13
    assert relerr(with_rule(3), exact) > 1e-4


# --------------------------------------------------------------------------- rigid motions
@pytest.mark.parametrize("name", EXACT)
def test_rigid_motion_invariance(name):
    rng = np.random.default_rng(7)
    el, par, state = prepared(name, **THICK)
    q = state(shell) + 0.03 * rng.standard_normal(el.ndof)
    e_ref = el.measures(state(flat), par)  # a flat stress-free reference: q is strained
    meas = el.measures(q, par)
    f, K = (v[0] for v in el.force_jacobian(q, e_ref, par))
    U = el.energy(q, e_ref, par)[0]
    for _ in range(4):
        R, t = Rotation.random(random_state=rng).as_matrix(), rng.uniform(-2, 2, 3)
        qr = rigid(el, q, R, t)
        assert relerr(el.measures(qr, par), meas) < 1e-12
        # q as its own stress-free reference: no force in any rigid position
        assert np.max(np.abs(el.force(qr, meas, par))) < 1e-9 * np.max(np.abs(f))
        # objectivity of energy, force and tangent: f(Rq + t) = (I ⊗ R) f, K(Rq + t) = (I ⊗ R) K (I ⊗ R)ᵀ
        Rb = np.kron(np.eye(el.n_shape), R)
        fr, Kr = (v[0] for v in el.force_jacobian(qr, e_ref, par))
        assert abs(el.energy(qr, e_ref, par)[0] - U) < 1e-12 * abs(U)
        assert relerr(fr, Rb @ f) < 1e-12
        assert relerr(Kr, Rb @ K @ Rb.T) < 1e-12


# --------------------------------------------------------------------------- finite differences
def fd_force(el, q, e0, par, step):
    Q = np.concatenate([q + step * np.eye(el.ndof), q - step * np.eye(el.ndof)])
    W = el.energy(Q, np.repeat(np.atleast_2d(e0), len(Q), 0), par)
    return (W[:el.ndof] - W[el.ndof:]) / (2 * step)


def fd_jacobian(el, q, e0, par, step):
    Q = np.concatenate([q + step * np.eye(el.ndof), q - step * np.eye(el.ndof)])
    F = el.force(Q, np.repeat(np.atleast_2d(e0), len(Q), 0), par)
    return ((F[:el.ndof] - F[el.ndof:]) / (2 * step)).T


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("pars", [PAR, THICK], ids=["thin", "thick"])
def test_finite_differences_large_deformation(name, pars):
    rng = np.random.default_rng(11)
    el, par, state = prepared(name, **pars)
    e0 = el.measures(state(flat), par)
    for trial in range(2):
        q = state(shell) + 0.1 * rng.standard_normal(el.ndof)
        f, K = (v[0] for v in el.force_jacobian(q, e0, par))
        assert relerr(el.force(q, e0, par)[0], f) < 1e-14
        assert relerr(fd_force(el, q, e0, par, 1e-5), f) < 1e-6
        assert relerr(fd_jacobian(el, q, e0, par, 1e-6), K) < 1e-6
        assert np.max(np.abs(K - K.T)) <= 1e-14 * np.max(np.abs(K))
    # a curved stress-free reference (e0 ≠ 0) as well
    e0c = el.measures(state(shell), par)
    q = state(shell) + 0.1 * rng.standard_normal(el.ndof)
    f, K = (v[0] for v in el.force_jacobian(q, e0c, par))
    assert relerr(fd_force(el, q, e0c, par, 1e-5), f) < 1e-6
    assert relerr(fd_jacobian(el, q, e0c, par, 1e-6), K) < 1e-6


# --------------------------------------------------------------------------- linear bending option
@pytest.mark.parametrize("name", list(LINEAR))
def test_linear_bending_is_constant_kfem_kron_identity(name):
    """Membrane ∝ h, bending ∝ h³: two thicknesses separate the bending Jacobian, which must be the
    constant K_FEM,bend ⊗ I at any state (large deformation included)."""
    rng = np.random.default_rng(5)
    el = element(name)
    base = dict(THICK, h=1.0)
    p1, p2 = par_of(el, **base), par_of(el, **dict(base, h=2.0))
    state = lambda phi: field_state(el, phi, base["a"], base["b"])  # noqa: E731
    e0 = el.measures(state(flat), p1)
    assert relerr(el.measures(state(flat), p2), e0) == 0.0  # measures do not depend on h
    Kb_fem = K_bending_fem(name, base["a"], base["b"], base["E"], base["nu"], 1.0)
    for _ in range(3):
        q = state(shell) + 0.2 * rng.standard_normal(el.ndof)
        K1 = el.force_jacobian(q, e0, p1)[1][0]
        K2 = el.force_jacobian(q, e0, p2)[1][0]
        Kbend = (K2 / 2.0 - K1) / 3.0  # (h2³/h2 − h1³/h1)·K_b/h³-unit = 3·K_b(h = 1)
        assert relerr(Kbend, np.kron(Kb_fem, np.eye(3))) < 1e-10
    # At the flat reference its out-of-plane block is the exact element's; in plane it differs by
    # exactly K_FEM,bend per component (the linearised model's known extra in-plane stiffness).
    exact = element(LINEAR[name])
    q0 = state(flat)
    Kl = el.force_jacobian(q0, e0, p1)[1][0]
    Ke = exact.force_jacobian(q0, exact.measures(q0, p1), p1)[1][0]
    iz = np.arange(el.n_shape) * 3 + 2
    assert relerr(Kl[np.ix_(iz, iz)], Ke[np.ix_(iz, iz)]) < 1e-12
    assert relerr(Kl - Ke, np.kron(Kb_fem, np.diag([1.0, 1.0, 0.0]))) < 1e-10


# --------------------------------------------------------------------------- generator-side blocks
def test_rectangle_integrate_matches_sympy():
    dom = bfs_plate.PROTOTYPE.domain
    nu = sp.Symbol("nu", real=True)
    s = bfs_plate.PROTOTYPE.shape_functions
    cases = [s[1] * s[6], sp.diff(s[3], x, 2) * (1 - nu) / 2 * sp.diff(s[9], x, y) / A**2 + nu * x**3 * y,
             sp.Integer(0), sp.Rational(3, 7), x**2 * y / B]
    for e in cases:
        ref = sp.integrate(sp.expand(e), (x, 0, A), (y, 0, B))
        assert sp.simplify(dom.integrate(e) - ref) == 0
    # non-polynomial integrands fall back to sympy
    assert sp.simplify(dom.integrate(x * sp.sqrt(nu) + sp.exp(y)) - (A**2 * B * sp.sqrt(nu) / 2 + A * (sp.exp(B) - 1))) == 0
    assert dom.integrate(0.5 * x) == sp.integrate(0.5 * x, (x, 0, A), (y, 0, B))


@pytest.mark.parametrize("name", EXACT)
def test_linear_stiffness_blocks(name):
    """The energy's conventional matrices (K_FEM bending; K_uu, K_uv, K_vv membrane) as derive.py
    integrates them, against the numpy references used above."""
    spec = next(s for s in (bfs_plate.ELEMENTS + acm_plate.ELEMENTS) if s.name == name)
    P, energy = spec.prototype, spec.energy
    vals = dict(a=0.4, b=0.25, E=7.0e4, nu=0.3, h=0.05)
    subs = {sym: vals[sym.name] for sym in (A, B, *energy.material)}
    N = P.n
    K = {}
    for key, (factor, rows, C) in energy.linear_stiffness.items():
        R = [[sum(coef * P.domain.derivative(si, order) for coef, order in row) for si in P.shape_functions] for row in rows]
        K[key] = np.array([[float((factor * P.domain.integrate(
            sum(R[p][i] * C[p, q] * R[q][j] for p in range(len(rows)) for q in range(len(rows))))).subs(subs))
            for j in range(N)] for i in range(N)])
    args = (vals["a"], vals["b"], vals["E"], vals["nu"], vals["h"])
    assert relerr(K["K_FEM"], K_bending_fem(name, *args)) < 1e-13
    Km = K_membrane_fem(name, *args)
    assert relerr(np.block([[K["K_uu"], K["K_uv"]], [K["K_uv"].T, K["K_vv"]]]), Km) < 1e-13


QUARTIC = '''
import sympy as sp
from ancfgen.generator.domain import Interval, x
from ancfgen.generator.energy import beam_energy
from ancfgen.generator.prototype import Dof, Prototype
from ancfgen.generator.transform import ElementSpec
domain = Interval(); L = domain.L
c = sp.symbols("c0:5")
p = sum(ci * x**i for i, ci in enumerate(c))
conds = [p.subs(x, 0), sp.diff(p, x).subs(x, 0), p.subs(x, L), sp.diff(p, x).subs(x, L), p.subs(x, L / 2)]
shapes = [sp.expand(p.subs(sp.solve([cd - int(j == k) for j, cd in enumerate(conds)], c))) for k in range(5)]
PROTO = Prototype("quartic_beam", domain, [{x: 0}, {x: L}, {x: L / 2}],
                  [Dof(0, "w"), Dof(0, "w_x"), Dof(1, "w"), Dof(1, "w_x"), Dof(2, "w")], shapes)
ELEMENTS = [ElementSpec("quartic_planar", PROTO, beam_energy(2)), ElementSpec("quartic_cable", PROTO, beam_energy(3))]
'''


def test_blocked_contraction_with_odd_N_matches_the_pre_cse_reference(tmp_path):
    """The tangent contraction (per component pair, 2×2-block symmetry for even N) on an odd number
    of shape functions (N = 5) and m = 2, 3, against the numpy evaluation of the pre-CSE formulas."""
    from ancfgen.generator.derive import derive
    from ancfgen.generator.pipeline import generate, write
    from ancfgen.generator.reference import ReferenceElement
    from ancfgen.generator.registry import load_file
    from ancfgen.generator.transform import transform

    (tmp_path / "quartic.py").write_text(QUARTIC)
    rng = np.random.default_rng(3)
    par = np.array([1.3, 2.0, 0.7, 1.0])
    for spec in load_file(tmp_path / "quartic.py"):
        el = Element(write(generate(spec, "test"), tmp_path))
        ref = ReferenceElement(derive(transform(spec)))
        for _ in range(3):
            q = rng.standard_normal(el.ndof)
            e0 = 0.1 * rng.standard_normal(el.n_measures)
            f, K = el.force_jacobian(q, e0, par)
            fr, Kr = ref.force_jacobian(q, e0, par)
            assert relerr(f[0], fr) < 1e-12 and relerr(K[0], Kr) < 1e-12
