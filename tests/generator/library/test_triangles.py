"""ANCF triangles from the Specht (9 → 27 DOF) and Morley (6 → 18 DOF) prototypes, and triangle meshes.

Independent references, computed here without the generator's Triangle domain (its derivatives,
quadrature-point values and exact integrals): the prototype's shape functions are lambdified in the
area coordinates and the named constants, the constants are recomputed from the vertices with numpy
(b_i = y_j − y_k, c_i = x_k − x_j, Δ = 2A, l_i² = b_i² + c_i², μ_i = (l_k² − l_j²)/l_i²), slopes and
curvatures use the symmetric chain rule ∂/∂x = Σ_i b_i/Δ ∂/∂L_i, and integrals use a collapsed
(Duffy) 8 × 8 Gauss rule, exact to degree 14. The conventional plate (w only) is assembled from
these matrices. Closed-form references: λ = ωa²√(ρh/D) = 2π² and the Navier centre deflection of
the simply supported square (ancfgen.examples.references).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
import sympy as sp

from ancfgen.examples import references as ref
from ancfgen.generator.domain import TRIANGLE_RULES, Triangle, triangle_rule
from ancfgen.generator.library import morley_triangle, specht_triangle
from ancfgen.runtime.eigen import natural_frequencies
from ancfgen.runtime.element import load_element
from ancfgen.runtime.errors import ModelError
from ancfgen.runtime.model import Model
from ancfgen.runtime.static import solve_static
from ancfgen.runtime.trimesh import (add_triangle_mesh, clamp_edges, read_mesh, structured_triangulation,
                                     support_edges)

E, NU, H, RHO = 2.1e11, 0.3, 0.01, 7850.0
D = E * H**3 / (12 * (1 - NU**2))
PROTOS = {"specht_triangle": specht_triangle.PROTOTYPE, "morley_triangle": morley_triangle.PROTOTYPE}
NAMES = list(PROTOS)
CYC = ((0, 1, 2), (1, 2, 0), (2, 0, 1))
V0 = np.array([[0.13, 0.07], [1.21, 0.31], [0.42, 0.93]])  # a general counter-clockwise triangle


# --------------------------------------------------------------------------- independent numerics
class NumericShapes:
    """s, ∂s/∂L_i, ∂²s/∂L_i∂L_j of a prototype, lambdified in (L1, L2, L3, constants, signs)."""

    def __init__(self, proto):
        dom = proto.domain
        self.proto, self.Ls = proto, dom.local_coordinates
        self.consts = [c for c, _ in dom.constant_definitions]
        self.signs = list(dom.signs)
        args = list(self.Ls) + self.consts + self.signs
        s = [sp.sympify(f) for f in proto.shape_functions]
        self.N = len(s)
        lam = lambda exprs: sp.lambdify(args, exprs, "numpy")  # noqa: E731
        self.f0 = lam(s)
        self.f1 = [lam([sp.diff(f, L) for f in s]) for L in self.Ls]
        self.f2 = {(i, j): lam([sp.diff(f, self.Ls[i], self.Ls[j]) for f in s]) for i in range(3) for j in range(i, 3)}

    @staticmethod
    def geometry(V):
        b = np.array([V[j, 1] - V[k, 1] for i, j, k in CYC])
        c = np.array([V[k, 0] - V[j, 0] for i, j, k in CYC])
        D2 = (V[1, 0] - V[0, 0]) * (V[2, 1] - V[0, 1]) - (V[2, 0] - V[0, 0]) * (V[1, 1] - V[0, 1])
        lsq = b**2 + c**2
        mu = np.array([(lsq[k] - lsq[j]) / lsq[i] for i, j, k in CYC])
        return b, c, D2, lsq, mu

    def _args(self, L, V, sig):
        b, c, D2, lsq, mu = self.geometry(V)
        vals = {"b": b, "c": c, "lsq": lsq, "l": np.sqrt(lsq), "mu": mu}
        out = []
        for s in self.consts:
            out.append(D2 if s.name == "Delta" else vals[s.name.split("_")[0]][int(s.name.split("_")[1]) - 1])
        return [L[:, 0], L[:, 1], L[:, 2]] + out + list(sig[:len(self.signs)])

    def _ev(self, f, L, a):
        return np.column_stack([np.broadcast_to(np.asarray(v, float), (L.shape[0],)) for v in f(*a)])

    def values(self, L, V, sig=(1, 1, 1)):
        """dict of (npts, N) arrays: s, s_x, s_y, s_xx, s_yy, s_xy at area-coordinate points L."""
        L = np.atleast_2d(L)
        a = self._args(L, V, sig)
        b, c, D2, _, _ = self.geometry(V)
        d1 = [self._ev(f, L, a) for f in self.f1]
        d2 = {k: self._ev(f, L, a) for k, f in self.f2.items()}
        H = lambda i, j: d2[(min(i, j), max(i, j))]  # noqa: E731
        out = {"s": self._ev(self.f0, L, a),
               "s_x": sum(b[i] / D2 * d1[i] for i in range(3)), "s_y": sum(c[i] / D2 * d1[i] for i in range(3))}
        out["s_xx"] = sum(b[i] * b[j] / D2**2 * H(i, j) for i in range(3) for j in range(3))
        out["s_yy"] = sum(c[i] * c[j] / D2**2 * H(i, j) for i in range(3) for j in range(3))
        out["s_xy"] = sum(b[i] * c[j] / D2**2 * H(i, j) for i in range(3) for j in range(3))
        return out


_NUMERIC: dict[str, NumericShapes] = {}


def numeric(name) -> NumericShapes:
    if name not in _NUMERIC:
        _NUMERIC[name] = NumericShapes(PROTOS[name])
    return _NUMERIC[name]


def duffy(n=8):
    """Collapsed Gauss rule on the unit triangle: area coordinates (npts, 3), weights summing to 1/2."""
    t, w = np.polynomial.legendre.leggauss(n)
    t, w = (t + 1) / 2, w / 2
    U, W = np.meshgrid(t, t, indexing="ij")
    xi, eta = U.ravel(), (W * (1 - U)).ravel()
    wt = (np.outer(w, w) * (1 - U)).ravel()
    return np.column_stack([1 - xi - eta, xi, eta]), wt


def fem_matrices(name, V, sig=(1, 1, 1), E=E, nu=NU, h=H, rhoh=RHO * H):
    """Conventional element: M, ∫s, K_bend (w), K_membrane (u block, then v block)."""
    L, wt = duffy()
    num = numeric(name)
    v = num.values(L, V, sig)
    D2 = num.geometry(V)[2]
    wA = wt * D2  # dA = Δ dξ dη
    C = np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    B = np.stack([v["s_xx"], v["s_yy"], 2 * v["s_xy"]], axis=1)  # (p, 3, N)
    Kb = E * h**3 / (12 * (1 - nu**2)) * np.einsum("p,pai,ab,pbj->ij", wA, B, C, B)
    Z = np.zeros_like(v["s_x"])
    Bm = np.stack([np.hstack([v["s_x"], Z]), np.hstack([Z, v["s_y"]]), np.hstack([v["s_y"], v["s_x"]])], axis=1)
    Km = E * h / (1 - nu**2) * np.einsum("p,pai,ab,pbj->ij", wA, Bm, C, Bm)
    M = rhoh * np.einsum("p,pi,pj->ij", wA, v["s"], v["s"])
    return M, wA @ v["s"], Kb, Km


def params(el, V, sig=(1, 1, 1), E=E, nu=NU, h=H, rhoh=RHO * H):
    vals = {"x1": V[0, 0], "y1": V[0, 1], "x2": V[1, 0], "y2": V[1, 1], "x3": V[2, 0], "y3": V[2, 1],
            "sigma1": sig[0], "sigma2": sig[1], "sigma3": sig[2], "E": E, "nu": nu, "h": h, "rhoh": rhoh}
    return np.array([vals[p] for p in el.params])


def nodes_of(V):
    """Vertices, then edge midpoints (edge i opposite vertex i) and outward unit normals."""
    mids = np.array([(V[j] + V[k]) / 2 for i, j, k in CYC])
    b, c, _, lsq, _ = NumericShapes.geometry(V)
    normals = -np.column_stack([b, c]) / np.sqrt(lsq)[:, None]
    return mids, normals


def dof_values(name, V, sig, w, grad):
    """FEM DOF values of a scalar field w (callables w(x, y), grad(x, y) → (2,)) on one element."""
    mids, normals = nodes_of(V)
    out = []
    for d in PROTOS[name].dofs:
        if d.node < 3:
            p = V[d.node]
            out.append({"w": w(*p), "w_x": grad(*p)[0], "w_y": grad(*p)[1]}[d.kind])
        else:
            i = d.node - 3
            out.append(sig[i] * normals[i] @ grad(*mids[i]))
    return np.array(out)


def reference_q(name, V, sig=(1, 1, 1)):
    """ANCF coordinates of the flat reference r = (x, y, 0): each DOF applied to each component."""
    comps = [(lambda x, y: x, lambda x, y: np.array([1.0, 0.0])), (lambda x, y: y, lambda x, y: np.array([0.0, 1.0])),
             (lambda x, y: 0.0, lambda x, y: np.zeros(2))]
    return np.column_stack([dof_values(name, V, sig, f, g) for f, g in comps]).ravel()


def random_triangle(rng):
    return V0 + 0.08 * rng.uniform(-1, 1, (3, 2))


def signs_for(name, rng):
    return tuple(rng.choice([-1.0, 1.0], 3)) if name == "morley_triangle" else (1.0, 1.0, 1.0)


def rotation(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    return Q if np.linalg.det(Q) > 0 else -Q


# --------------------------------------------------------------------------- quadrature and the domain
@pytest.mark.parametrize("degree", sorted(TRIANGLE_RULES))
def test_symmetric_rules_integrate_every_monomial_up_to_their_degree(degree):
    rule = triangle_rule(degree)
    assert all(w > 0 and min(p) > 0 for p, w in rule)  # interior points, positive weights
    worst, beyond = 0, 0
    for n in range(degree + 2):
        for a in range(n + 1):
            for b in range(n - a + 1):
                c = n - a - b
                exact = sp.Rational(2 * math.factorial(a) * math.factorial(b) * math.factorial(c), math.factorial(n + 2))
                err = abs(sum(w * p[0]**a * p[1]**b * p[2]**c for p, w in rule) - exact)
                if n <= degree:
                    worst = max(worst, err)
                else:
                    beyond = max(beyond, err)
    assert worst < 1e-28  # tabulated to 30+ digits
    assert beyond > 1e-8  # and not exact one degree higher: the stated degree is the rule's degree


def test_triangle_integrate_and_derivative_are_exact():
    dom = Triangle()
    L1, L2, L3 = dom.local_coordinates
    from ancfgen.generator.domain import x, y
    vals = dict(zip(dom.vertices, [sp.Rational(1, 7), sp.Rational(1, 9), sp.Rational(13, 10), sp.Rational(2, 5),
                                   sp.Rational(3, 10), sp.Rational(11, 10)]))
    D2 = dom.resolve(dom.D).subs(vals)
    for a, b, c in [(0, 0, 0), (2, 1, 0), (1, 1, 1), (3, 0, 2), (0, 4, 1)]:
        got = dom.resolve(dom.integrate(L1**a * L2**b * L3**c)).subs(vals)
        assert got == D2 * sp.factorial(a) * sp.factorial(b) * sp.factorial(c) / sp.factorial(a + b + c + 2)
    # x, y are material coordinates: ∫x dA = A x_centroid, ∂x/∂x = 1, ∂(x y)/∂y = x
    cx = sum(vals[v] for v in dom.vertices[0::2]) / 3
    assert sp.simplify(dom.resolve(dom.integrate(x)).subs(vals) - D2 / 2 * cx) == 0
    assert sp.simplify(dom.resolve(dom.derivative(x, (1, 0))).subs(vals)) == 1
    assert dom.reduce(dom.derivative(x * y, (0, 1)) - x) == 0  # exact identity in L2, L3 and the vertices
    assert dom.reduce(dom.derivative(x * y, (1, 1)) - 1) == 0
    assert dom.reduce(dom.derivative(x * x, (0, 1))) == 0 and dom.reduce(dom.derivative(x * x, (1, 0))) != 0


# --------------------------------------------------------------------------- prototypes
@pytest.mark.parametrize("name", NAMES)
def test_kronecker_property_and_signs(name):
    PROTOS[name].validate()  # symbolic φ_j(s_i) = δ_ij (Specht: fixes the rotation → slope signs)
    rng = np.random.default_rng(1)
    num = numeric(name)
    for _ in range(3):
        V, sig = random_triangle(rng), signs_for(name, rng)
        mids, normals = nodes_of(V)
        Lv, Lm = np.eye(3), np.array([[0, .5, .5], [.5, 0, .5], [.5, .5, 0]])
        at_v, at_m = num.values(Lv, V, sig), num.values(Lm, V, sig)
        Phi = np.zeros((num.N, num.N))
        for j, d in enumerate(PROTOS[name].dofs):
            if d.node < 3:
                Phi[j] = {"w": at_v["s"], "w_x": at_v["s_x"], "w_y": at_v["s_y"]}[d.kind][d.node]
            else:
                i = d.node - 3
                n = sig[i] * normals[i]
                Phi[j] = n[0] * at_m["s_x"][i] + n[1] * at_m["s_y"][i]
        np.testing.assert_allclose(Phi, np.eye(num.N), atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_every_quadratic_is_reproduced_and_not_every_cubic(name):
    rng = np.random.default_rng(2)
    V, sig = random_triangle(rng), signs_for(name, rng)
    num = numeric(name)
    L = rng.dirichlet([1, 1, 1], 12)
    P = L @ V
    s = num.values(L, V, sig)["s"]
    for (i, j) in [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]:
        w = lambda x, y: x**i * y**j  # noqa: E731
        g = lambda x, y: np.array([i * x**max(i - 1, 0) * y**j, j * x**i * y**max(j - 1, 0)])  # noqa: E731
        u = dof_values(name, V, sig, w, g)
        np.testing.assert_allclose(s @ u, w(P[:, 0], P[:, 1]), atol=1e-12)
    u = dof_values(name, V, sig, lambda x, y: x**2 * y, lambda x, y: np.array([2 * x * y, x**2]))
    assert np.max(np.abs(s @ u - P[:, 0]**2 * P[:, 1])) > 1e-4


# --------------------------------------------------------------------------- kernels, one element
@pytest.mark.parametrize("name", NAMES)
def test_mass_and_load_are_the_fem_blocks_times_identity(name):
    rng = np.random.default_rng(3)
    el = load_element(name)
    V, sig = random_triangle(rng), signs_for(name, rng)
    par = params(el, V, sig)
    M, ints, _, _ = fem_matrices(name, V, sig)
    np.testing.assert_allclose(el.mass(par)[0], np.kron(M, np.eye(3)), rtol=1e-13, atol=1e-13 * np.abs(M).max())
    g = np.array([0.3, -0.5, -9.81])
    Q = el.distributed_load(par, RHO * H * g)[0]
    np.testing.assert_allclose(Q, np.kron(RHO * H * ints, g), rtol=1e-13, atol=1e-13 * np.abs(Q).max())


@pytest.mark.parametrize("name", NAMES)
def test_linearisation_at_the_flat_reference(name):
    """z block of the exact Jacobian = K_FEM,bend; in-plane block = membrane stiffness; no coupling."""
    rng = np.random.default_rng(4)
    el = load_element(name)
    for _ in range(2):
        V, sig = random_triangle(rng), signs_for(name, rng)
        par = params(el, V, sig)
        q0 = reference_q(name, V, sig)
        e0 = el.measures(q0, par)[0]
        f, K = el.force_jacobian(q0, e0, par)
        K = K[0]
        _, _, Kb, Km = fem_matrices(name, V, sig)
        N = Kb.shape[0]
        blk = lambda k, l: K[k::3, l::3]  # noqa: E731
        assert np.abs(f).max() < 1e-12 * np.abs(K).max()
        np.testing.assert_allclose(blk(2, 2), Kb, rtol=1e-10, atol=1e-10 * np.abs(Kb).max())
        Kin = np.block([[blk(0, 0), blk(0, 1)], [blk(1, 0), blk(1, 1)]])
        np.testing.assert_allclose(Kin, Km, rtol=1e-10, atol=1e-10 * np.abs(Km).max())
        for k, l in [(0, 2), (1, 2), (2, 0), (2, 1)]:
            assert np.abs(blk(k, l)).max() < 1e-10 * np.abs(K).max()
        assert N == len(PROTOS[name].dofs)


@pytest.mark.parametrize("name", NAMES)
def test_rigid_motions_leave_energy_and_force_zero(name):
    rng = np.random.default_rng(5)
    el = load_element(name)
    V, sig = random_triangle(rng), signs_for(name, rng)
    par = params(el, V, sig)
    q0 = reference_q(name, V, sig)
    e0 = el.measures(q0, par)[0]
    kinds = np.array([d.kind == "w" for d in PROTOS[name].dofs])
    qs = []
    for _ in range(6):
        R, c = rotation(rng), rng.uniform(-2, 2, 3)
        Q = q0.reshape(-1, 3) @ R.T
        Q[kinds] += c
        qs.append(Q.ravel())
    qs = np.array(qs)
    K0 = el.force_jacobian(q0, e0, par)[1][0]
    scale = np.abs(K0).max()
    assert np.abs(el.energy(qs, e0, par)).max() < 1e-11 * scale
    assert np.abs(el.force(qs, e0, par)).max() < 1e-11 * scale
    np.testing.assert_allclose(el.measures(qs, par), np.repeat(e0[None], len(qs), axis=0), atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_central_differences_at_large_deformation(name):
    rng = np.random.default_rng(6)
    el = load_element(name)
    V, sig = random_triangle(rng), signs_for(name, rng)
    par = params(el, V, sig, E=2.0, h=0.05, rhoh=1.0)
    q0 = reference_q(name, V, sig)
    e0_flat = el.measures(q0, par)[0]
    n = el.ndof
    for k in range(3):
        R = rotation(rng)
        q = (q0 + 0.3 * rng.uniform(-1, 1, n)).reshape(-1, 3) @ R.T
        q = q.ravel()
        e0 = e0_flat if k == 0 else el.measures(q0 + 0.15 * rng.uniform(-1, 1, n), par)[0]  # flat, then curved references
        hstep = 1e-6
        P, Mn = q + hstep * np.eye(n), q - hstep * np.eye(n)
        U = el.energy(np.vstack([P, Mn]), e0, par)
        f = el.force(q, e0, par)[0]
        np.testing.assert_allclose((U[:n] - U[n:]) / (2 * hstep), f, rtol=0, atol=1e-7 * np.abs(f).max())
        F = el.force(np.vstack([P, Mn]), e0, par)
        Kfd = ((F[:n] - F[n:]) / (2 * hstep)).T
        f2, K = el.force_jacobian(q, e0, par)
        np.testing.assert_allclose(f2[0], f, rtol=1e-13, atol=1e-14 * np.abs(f).max())
        np.testing.assert_allclose(K[0], Kfd, rtol=0, atol=1e-6 * np.abs(K).max())
        assert np.abs(K[0] - K[0].T).max() <= 1e-12 * np.abs(K).max()


# --------------------------------------------------------------------------- meshes
def irregular_mesh(n, rng, amount=0.25, pattern="right"):
    """A structured triangulation of the unit square with interior points moved by ±amount·h."""
    pts, tri = structured_triangulation(n, n, 1.0, 1.0, pattern)
    inner = (pts[:, 0] > 1e-12) & (pts[:, 0] < 1 - 1e-12) & (pts[:, 1] > 1e-12) & (pts[:, 1] < 1 - 1e-12)
    pts = pts.copy()
    pts[inner] += amount / n * rng.uniform(-1, 1, (int(inner.sum()), 2))
    return pts, tri


def plate_model(name, pts, tri, support="s"):
    m = Model(3)
    mesh = add_triangle_mesh(m, name, pts, tri, E=E, nu=NU, h=H, rhoh=RHO * H)
    assert not mesh.reoriented  # the perturbed meshes stay untangled
    edges = mesh.boundary_edges()
    (support_edges if support == "s" else clamp_edges)(m, mesh, edges)
    return m, mesh


def transverse(system, modes):
    zi = [g for g in range(system.n) if system.label(g).endswith(".z")]
    keep = [k for k in range(len(modes)) if np.linalg.norm(modes.shapes[zi, k]) > 1e-6 * np.linalg.norm(modes.shapes[:, k])]
    return modes.omega[keep]


def fem_mesh_frequencies(name, mesh, system, n_modes):
    el = mesh.elements.element
    dofs = el.manifest["prototype"]["dofs"]
    index = {}
    for row in mesh.elements.connectivity:
        for dd in dofs:
            index.setdefault((int(row[dd["node"]]), dd["ancf"]), len(index))
    nf = len(index)
    KG, MG = np.zeros((nf, nf)), np.zeros((nf, nf))
    for e, row in enumerate(mesh.elements.connectivity):
        M, _, Kb, _ = fem_matrices(name, mesh.points[mesh.triangles[e]], mesh.signs[e])
        idx = [index[(int(row[dd["node"]]), dd["ancf"])] for dd in dofs]
        KG[np.ix_(idx, idx)] += Kb
        MG[np.ix_(idx, idx)] += M
    fixed = set(int(g) for g in system.fixed_idx)
    free = [i for (node, vec), i in sorted(index.items(), key=lambda kv: kv[1]) if system.index(node, vec, 2) not in fixed]
    return np.sqrt(sla.eigh(KG[np.ix_(free, free)], MG[np.ix_(free, free)], eigvals_only=True)[:n_modes])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("support", ["s", "c"])
def test_transverse_frequencies_equal_the_conventional_mesh(name, support):
    pts, tri = irregular_mesh(3, np.random.default_rng(7))
    m, mesh = plate_model(name, pts, tri, support)
    s = m.build()
    ancf = transverse(s, natural_frequencies(s, 60))[:8]
    fem = fem_mesh_frequencies(name, mesh, s, 8)
    np.testing.assert_allclose(ancf, fem, rtol=1e-8)


@pytest.mark.parametrize("name", NAMES)
def test_bending_patch_test_on_an_irregular_mesh(name):
    """A quadratic w (constant curvature) imposed on the boundary DOFs is reproduced inside, by the
    linearised ANCF plate (z block of K at the flat reference): the Specht functions with the right μ_i
    and the Morley signs σ_i pass; Specht's patch test fails for wrong μ (and Morley's for wrong σ)."""
    pts, tri = irregular_mesh(4, np.random.default_rng(8), amount=0.3)
    m = Model(3)
    mesh = add_triangle_mesh(m, name, pts, tri, E=E, nu=NU, h=H, rhoh=RHO * H)
    s = m.build()
    a = np.array([0.7, -0.4, 0.25, 0.1, -0.3, 0.05])
    w = lambda x, y: a[0] * x * x + a[1] * x * y + a[2] * y * y + a[3] * x + a[4] * y + a[5]  # noqa: E731
    grad = lambda x, y: np.array([2 * a[0] * x + a[1] * y + a[3], a[1] * x + 2 * a[2] * y + a[4]])  # noqa: E731
    exact = np.zeros(s.n)
    zs = []
    bpts = set(mesh.edge_points(mesh.boundary_edges()))
    bedges = set(mesh.boundary_edges())
    boundary = []
    for k, node in enumerate(mesh.vertex_nodes):
        x, y = mesh.points[k]
        for vec, val in (("r", w(x, y)), ("r_x", grad(x, y)[0]), ("r_y", grad(x, y)[1])):
            if vec in m.node_vectors[int(node)]:
                g = s.index(int(node), vec, 2)
                exact[g] = val
                zs.append(g)
                if k in bpts:
                    boundary.append(g)
    for e, node in enumerate(mesh.edge_nodes):
        if node >= 0:
            g = s.index(int(node), "r_n", 2)
            exact[g] = mesh.edge_normal(e) @ grad(*(mesh.points[mesh.edges[e]].mean(axis=0)))
            zs.append(g)
            if e in bedges:
                boundary.append(g)
    K = s.stiffness_matrix().toarray()
    inner = [g for g in zs if g not in set(boundary)]
    u = np.linalg.solve(K[np.ix_(inner, inner)], -K[np.ix_(inner, boundary)] @ exact[boundary])
    np.testing.assert_allclose(u, exact[inner], atol=1e-9 * np.abs(exact).max())


def test_morley_shared_edge_has_one_global_normal_slope():
    """Two triangles sharing the diagonal (0, 3), one with σ = −1 on it, one with +1: for a quadratic w
    whose global normal slope at the midpoint is r_n, both elements interpolate w exactly, so their
    normal derivatives there agree with r_n from both sides; flipping one σ breaks it."""
    pts = np.array([[0.0, 0.0], [1.0, 0.1], [-0.1, 0.9], [1.1, 1.2]])
    tri = np.array([[0, 1, 3], [0, 3, 2]])
    m = Model(3)
    mesh = add_triangle_mesh(m, "morley_triangle", pts, tri, E=E, nu=NU, h=H, rhoh=RHO * H)
    shared = int(np.flatnonzero((mesh.edges == [0, 3]).all(axis=1))[0])
    loc = [int(np.flatnonzero(mesh.element_edges[e] == shared)[0]) for e in range(2)]
    assert sorted(mesh.signs[e, loc[e]] for e in range(2)) == [-1.0, 1.0]
    s = m.build()
    a = np.array([0.3, 0.8, -0.5, 0.2, 0.1])
    w = lambda x, y: a[0] * x * x + a[1] * x * y + a[2] * y * y + a[3] * x + a[4] * y  # noqa: E731
    grad = lambda x, y: np.array([2 * a[0] * x + a[1] * y + a[3], a[1] * x + 2 * a[2] * y + a[4]])  # noqa: E731
    q = s.q0.copy()
    for k, node in enumerate(mesh.vertex_nodes):
        q[s.index(int(node), "r", 2)] = w(*mesh.points[k])
    for e, node in enumerate(mesh.edge_nodes):
        q[s.index(int(node), "r_n", 2)] = mesh.edge_normal(e) @ grad(*mesh.points[mesh.edges[e]].mean(axis=0))
    el = mesh.elements.element
    n_g = mesh.edge_normal(shared)
    mid = pts[[0, 3]].mean(axis=0)
    exact = n_g @ grad(*mid)
    assert abs(q[s.index(int(mesh.edge_nodes[shared]), "r_n", 2)] - exact) < 1e-15

    # gather the element's z coordinates in its coordinate order
    zmap = []
    for e in range(2):
        row = mesh.elements.connectivity[e]
        idx = [s.index(int(row[c["node"]]), c["vector"], 2) for c in el.manifest["coordinates"] if c["component"] == 2]
        zmap.append(idx)

    def normal_slope(e, par):
        V = pts[mesh.triangles[e]]
        A = np.column_stack([V[1] - V[0], V[2] - V[0]])
        hstep = 1e-5
        xi = np.array([np.linalg.solve(A, p - V[0]) for p in (mid + hstep * n_g, mid - hstep * n_g)])
        z = el.shape(xi, par) @ q[zmap[e]]
        return (z[0] - z[1]) / (2 * hstep)

    pars = [mesh.elements.par[e].copy() for e in range(2)]
    for e in range(2):
        assert normal_slope(e, pars[e]) == pytest.approx(exact, rel=1e-8)
    flipped = pars[0].copy()
    flipped[el.params.index(f"sigma{loc[0] + 1}")] *= -1
    assert abs(normal_slope(0, flipped) - exact) > 1e-2 * abs(exact)


def test_mesh_edges_signs_and_orientation():
    pts, tri = structured_triangulation(3, 2, 1.5, 1.0, "crossed")
    assert len(pts) == 4 * 3 + 3 * 2 and len(tri) == 4 * 3 * 2
    m = Model(3)
    mesh = add_triangle_mesh(m, "morley_triangle", pts, tri[:, [0, 2, 1]], E=E, nu=NU, h=H, rhoh=RHO * H)
    assert len(mesh.reoriented) == len(tri)  # every triangle was given clockwise: re-ordered
    count = np.bincount(mesh.element_edges.ravel())
    for e in np.flatnonzero(count == 2):  # interior edges: the two outward normals are opposite
        els, locs = np.nonzero(mesh.element_edges == e)
        assert sorted(mesh.signs[els, locs]) == [-1.0, 1.0]
    assert len(mesh.boundary_edges()) == 2 * (3 + 2)
    assert len(mesh.boundary_edges(lambda x, y: np.isclose(x, 0.0))) == 2
    assert mesh.node_at(1.5, 1.0) == mesh.vertex_nodes[11]
    with pytest.raises(ModelError, match="clockwise"):
        add_triangle_mesh(Model(3), "specht_triangle", pts, tri[:, [0, 2, 1]], reorient=False, E=E, nu=NU, h=H, rhoh=1.0)
    with pytest.raises(ModelError, match="zero area"):
        add_triangle_mesh(Model(3), "specht_triangle", [[0, 0], [1, 1], [2, 2]], [[0, 1, 2]], E=E, nu=NU, h=H, rhoh=1.0)
    with pytest.raises(ModelError, match="repeats a point"):
        add_triangle_mesh(Model(3), "specht_triangle", [[0, 0], [1, 0], [0, 1]], [[0, 1, 1]], E=E, nu=NU, h=H, rhoh=1.0)
    with pytest.raises(ModelError, match="computed from the mesh"):
        add_triangle_mesh(Model(3), "specht_triangle", [[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], x1=0.0, E=E, nu=NU, h=H,
                          rhoh=1.0)
    with pytest.raises(ModelError, match="not a triangle element"):
        add_triangle_mesh(Model(3), "bfs_plate", [[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], E=E, nu=NU, h=H, rhoh=1.0)
    with pytest.raises(ModelError, match="pattern"):
        structured_triangulation(2, 2, 1.0, 1.0, "diagonal")
    m = Model(3)
    mesh = add_triangle_mesh(m, "specht_triangle", [[0, 0], [1, 0], [0.2, 1]], [[0, 1, 2]], E=E, nu=NU, h=H, rhoh=1.0)
    with pytest.raises(ModelError, match="neither parallel"):
        support_edges(m, mesh, mesh.boundary_edges())


def test_read_mesh_through_meshio(tmp_path, monkeypatch):
    meshio = pytest.importorskip("meshio")
    pts, tri = structured_triangulation(2, 1, 2.0, 1.0, "left")
    path = tmp_path / "plate.vtu"
    meshio.write_points_cells(str(path), np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)])
    p2, t2 = read_mesh(path)
    np.testing.assert_allclose(p2, pts)
    np.testing.assert_array_equal(t2, tri)
    import sys
    monkeypatch.setitem(sys.modules, "meshio", None)
    with pytest.raises(ModelError, match="needs meshio"):
        read_mesh(path)


# --------------------------------------------------------------------------- convergence
def ss_square(name, n, pattern, load=None):
    pts, tri = structured_triangulation(n, n, 1.0, 1.0, pattern)
    m, mesh = plate_model(name, pts, tri, "s")
    if load is not None:
        m.add_distributed_load(mesh.elements, (0.0, 0.0, -load))
    return m, mesh


def rate(ns, errs):
    return -np.polyfit(np.log(ns), np.log(np.abs(errs)), 1)[0]


@pytest.mark.parametrize("name", NAMES)
def test_simply_supported_square_converges(name):
    """λ1 = ωa²√(ρh/D) → 2π² and the centre deflection under uniform load → Navier, under refinement of
    the 'crossed' triangulation; the measured rates are printed (both ≈ h² for these elements)."""
    ns, lam_err, w_err = (4, 8, 16), [], []
    q = 1.0
    for n in ns:
        m, mesh = ss_square(name, n, "crossed")
        s = m.build()
        lam = transverse(s, natural_frequencies(s, 6))[0] * math.sqrt(RHO * H / D)
        lam_err.append(lam / ref.ss_plate_lambda(1, 1) - 1)
        m, mesh = ss_square(name, n, "crossed", load=q)
        s = m.build()
        r = solve_static(s)
        wc = -r.q[s.index(mesh.node_at(0.5, 0.5), "r", 2)]
        w_err.append(wc / ref.ss_plate_center_deflection_uniform(q, 1.0, D) - 1)
    print(f"\n{name}: λ1 relative errors {['%.3e' % e for e in lam_err]} (rate {rate(ns, lam_err):.2f}), "
          f"centre deflection {['%.3e' % e for e in w_err]} (rate {rate(ns, w_err):.2f})")
    assert abs(lam_err[-1]) < 1e-2 and abs(w_err[-1]) < 2e-2
    assert rate(ns, lam_err) > 1.6 and rate(ns, w_err) > 1.6


# --------------------------------------------------------------------------- Morley's membrane non-conformity
def membrane_patch_error(name, n, rng):
    """Impose a homogeneous in-plane deformation r = (I + G)X on the boundary (vertex r and slopes,
    Morley's boundary r_n), solve the nonlinear static problem, and return the largest deviation of the
    interior vertex positions from (I + G)X relative to |G|·size."""
    pts, tri = irregular_mesh(n, rng, amount=0.3)
    m = Model(3)
    mesh = add_triangle_mesh(m, name, pts, tri, E=E, nu=NU, h=H, rhoh=RHO * H)
    G = 1e-3 * np.array([[0.8, -0.3], [0.5, -0.6]])
    F = np.eye(2) + G
    bpts = set(mesh.edge_points(mesh.boundary_edges()))
    for k in bpts:
        node = int(mesh.vertex_nodes[k])
        m.fix(node, "r", value=np.append(F @ mesh.points[k], 0.0))
        for vec, col in (("r_x", 0), ("r_y", 1)):
            if vec in m.node_vectors[node]:
                m.fix(node, vec, value=np.append(F[:, col], 0.0))
    for e in mesh.boundary_edges():
        if mesh.edge_nodes[e] >= 0:
            m.fix(int(mesh.edge_nodes[e]), "r_n", value=np.append(F @ mesh.edge_normal(e), 0.0))
    s = m.build()
    r = solve_static(s)
    inner = [k for k in range(len(pts)) if k not in bpts]
    err = max(np.linalg.norm(r.q[[s.index(int(mesh.vertex_nodes[k]), "r", c) for c in range(2)]] - F @ pts[k])
              for k in inner)
    return err / (np.abs(G).max() * 1.0)


def test_membrane_patch_test_specht_passes_morley_does_not():
    """Specht's r is C⁰ across edges (conforming membrane): the homogeneous state is reproduced to
    round-off. Morley's r is continuous only at the vertices, with a non-zero mean jump along edges:
    the patch test fails, and the error does not vanish under refinement (measured and printed)."""
    rng = np.random.default_rng(9)
    assert membrane_patch_error("specht_triangle", 4, rng) < 1e-8
    errs = [membrane_patch_error("morley_triangle", n, np.random.default_rng(10)) for n in (2, 4, 8)]
    print(f"\nmorley_triangle membrane patch test on irregular meshes n = 2, 4, 8: interior position error / "
          f"(|G| size) = {['%.3e' % e for e in errs]}")
    assert min(errs) > 1e-4  # a real consistency error, far above round-off


def _fem_bending_patch_error(proto_name, shapes_override=None):
    """The bending patch test with the conventional plate only (numpy matrices of the prototype, or of a
    variant with other shape functions): relative error of the interior DOFs."""
    pts, tri = irregular_mesh(4, np.random.default_rng(8), amount=0.3)
    m = Model(3)
    mesh = add_triangle_mesh(m, proto_name, pts, tri, E=E, nu=NU, h=H, rhoh=RHO * H)
    name = proto_name if shapes_override is None else shapes_override
    a = np.array([0.7, -0.4, 0.25, 0.1, -0.3, 0.05])
    w = lambda x, y: a[0] * x * x + a[1] * x * y + a[2] * y * y + a[3] * x + a[4] * y + a[5]  # noqa: E731
    grad = lambda x, y: np.array([2 * a[0] * x + a[1] * y + a[3], a[1] * x + 2 * a[2] * y + a[4]])  # noqa: E731
    index, exact = {}, []
    KG = None
    for e, row in enumerate(mesh.elements.connectivity):
        V, sig = mesh.points[mesh.triangles[e]], mesh.signs[e]
        _, _, Kb, _ = fem_matrices(name, V, sig)
        vals = dof_values(name, V, sig, w, grad)
        idx = []
        for d, val in zip(PROTOS[name].dofs, vals):
            key = (int(row[d.node]), d.kind)
            if key not in index:
                index[key] = len(index)
                exact.append(val)
            idx.append(index[key])
        if KG is None:
            KG = np.zeros((9 * len(pts) + 3 * len(mesh.edges),) * 2)
        KG[np.ix_(idx, idx)] += Kb
    n = len(index)
    KG, exact = KG[:n, :n], np.array(exact)
    bnodes = {int(mesh.vertex_nodes[k]) for k in mesh.edge_points(mesh.boundary_edges())}
    bnodes |= {int(mesh.edge_nodes[e]) for e in mesh.boundary_edges() if mesh.edge_nodes[e] >= 0}
    bnd = [i for (node, _), i in index.items() if node in bnodes]
    inn = [i for (node, _), i in index.items() if node not in bnodes]
    u = np.linalg.solve(KG[np.ix_(inn, inn)], -KG[np.ix_(inn, bnd)] @ exact[bnd])
    return np.abs(u - exact[inn]).max() / np.abs(exact).max()


def test_specht_patch_test_needs_its_mu():
    """Negative control for the bending patch test: the same element with μ_i in place of μ_k in
    P_{i+6} (still Kronecker, still complete to degree 2) fails it on the irregular mesh."""
    assert _fem_bending_patch_error("specht_triangle") < 1e-9
    from ancfgen.generator.domain import L1, L2, L3
    from ancfgen.generator.prototype import Prototype
    dom = specht_triangle.domain
    Lc, mu, b, c = (L1, L2, L3), dom.mu, dom.b, dom.c
    P = list(Lc) + [Lc[i] * Lc[j] for i, j, k in CYC]
    P += [Lc[i]**2 * Lc[j] + L1 * L2 * L3 / 2 * (3 * (1 - mu[i]) * Lc[i] - (1 + 3 * mu[i]) * Lc[j] + (1 + 3 * mu[i]) * Lc[k])
          for i, j, k in CYC]
    shapes = []
    for i, j, k in CYC:
        shapes += [P[i] - P[i + 3] + P[k + 3] + 2 * (P[i + 6] - P[k + 6]),
                   c[j] * (P[k + 6] - P[k + 3]) + c[k] * P[i + 6], -b[j] * (P[k + 6] - P[k + 3]) - b[k] * P[i + 6]]
    wrong = Prototype("specht_wrong_mu", dom, specht_triangle.PROTOTYPE.nodes, specht_triangle.PROTOTYPE.dofs, shapes)
    wrong.validate()
    PROTOS["specht_wrong_mu"] = wrong
    try:
        assert _fem_bending_patch_error("specht_triangle", "specht_wrong_mu") > 1e-4
    finally:
        del PROTOS["specht_wrong_mu"]
        _NUMERIC.pop("specht_wrong_mu", None)


def test_morley_membrane_nonconformity_in_stretching_and_large_deflection():
    """What the membrane non-conformity does (measured, printed): (1) a square stretched by uniform
    edge tractions (three point supports, so no edge constraint is involved): Specht reproduces the
    homogeneous state (the −7e-4 offset is the Green-strain/dead-load nonlinearity, mesh independent),
    Morley's elongation is off by O(1) and does not converge; (2) the simply supported square (immovable
    edges) under a load giving w/h = 2 in linear theory: the membrane stiffening is missed by Morley,
    which converges to a larger, wrong deflection than Specht."""
    def stretch(name, pts, tri, p=1e6):
        m = Model(3)
        mesh = add_triangle_mesh(m, name, pts, tri, E=E, nu=NU, h=H, rhoh=RHO * H)
        m.fix(mesh.node_at(0, 0), "r", [0, 1])
        m.fix(mesh.node_at(0, 1), "r", [0])
        for node in list(mesh.vertex_nodes) + [k for k in mesh.edge_nodes if k >= 0]:
            for v in m.node_vectors[int(node)]:
                m.fix(int(node), v, [2])  # in-plane problem
        es, el = mesh.elements, mesh.elements.element
        Q = np.zeros((es.n, el.ndof))
        t, wts = np.polynomial.legendre.leggauss(4)
        t, wts = (t + 1) / 2, wts / 2
        for xedge, sign in ((0.0, -1.0), (1.0, 1.0)):
            for edge in mesh.boundary_edges(lambda x, y: np.isclose(x, xedge)):
                els, locs = np.nonzero(mesh.element_edges == edge)
                e, i = int(els[0]), int(locs[0])
                V = mesh.points[mesh.triangles[e]]
                j, k = [(1, 2), (2, 0), (0, 1)][i]
                A = np.column_stack([V[1] - V[0], V[2] - V[0]])
                xi = np.array([np.linalg.solve(A, V[j] + tt * (V[k] - V[j]) - V[0]) for tt in t])
                S = el.shape(xi, es.par[e])
                Q[e] += np.kron((wts[:, None] * S).sum(0) * np.linalg.norm(V[k] - V[j]), [sign * p, 0, 0])
        m.add_element_forces(es, Q)
        s = m.build()
        r = solve_static(s)
        ux = lambda xe: np.mean([r.q[s.index(int(mesh.vertex_nodes[k]), "r", 0)] - pts[k][0]  # noqa: E731
                                 for k in mesh.edge_points(mesh.boundary_edges(lambda x, y: np.isclose(x, xe)))])
        return (ux(1.0) - ux(0.0)) / (p / (E * H)) - 1

    rows = {}
    for n in (2, 4, 8):
        pts, tri = irregular_mesh(n, np.random.default_rng(11), amount=0.3)
        rows[n] = (stretch("specht_triangle", pts, tri), stretch("morley_triangle", pts, tri))
    print("\nstretching, relative elongation error (specht, morley): "
          + ", ".join(f"n={n}: ({a:+.2e}, {b:+.2e})" for n, (a, b) in rows.items()))
    assert all(abs(a + 7.13e-4) < 1e-5 for a, _ in rows.values())
    assert all(abs(b) > 0.5 for _, b in rows.values())

    q = 2 * H * D / 0.00406235  # linear centre deflection 2h
    wh = {}
    for name in NAMES:
        for n in (4, 8):
            m, mesh = ss_square(name, n, "crossed", load=q)
            s = m.build()
            r = solve_static(s, load_steps=4)
            wh[name, n] = -r.q[s.index(mesh.node_at(0.5, 0.5), "r", 2)] / H
    print("large deflection w/h (linear theory 2.0): " + ", ".join(f"{k[0][:6]} n={k[1]}: {v:.4f}" for k, v in wh.items()))
    assert abs(wh["specht_triangle", 8] - wh["specht_triangle", 4]) < 0.01
    assert wh["morley_triangle", 8] > 1.2 * wh["specht_triangle", 8]


# --------------------------------------------------------------------------- kernel benchmark set-up
def test_bench_kernels_times_every_plate_from_a_stress_free_reference():
    """benchmarks/bench_kernels.py finds every plate element (triangles included) and builds valid
    states for it: the flat reference it constructs (counter-clockwise triangle, edge signs ±1,
    Morley's r_n = σ_i × outward normal) must be stress-free — a wrong normal sign or vertex order
    would give forces of ~1e8 there. Tiny batches; no timing is checked."""
    import sys
    from pathlib import Path
    bench = Path(__file__).resolve().parents[3] / "benchmarks"
    sys.path.insert(0, str(bench))
    try:
        import bench_kernels
    finally:
        sys.path.remove(str(bench))
    names = bench_kernels.plate_elements()
    assert {"bfs_plate", "acm_plate", "specht_triangle", "morley_triangle"} <= set(names)
    assert all(load_element(n).dim == 2 for n in names)
    for name in names:
        row = bench_kernels.time_kernels(name, 3, 1)
        assert row["reference_check"] < 1e-12, name
        assert row["force"] > 0 and row["force+jacobian"] > 0 and row["ops_force"] > 0
    el = load_element("morley_triangle")
    geo = dict(bench_kernels.PLATE_GEOMETRY)
    V = np.array([[geo["x1"], geo["y1"]], [geo["x2"], geo["y2"]], [geo["x3"], geo["y3"]]])
    d1, d2 = V[1] - V[0], V[2] - V[0]
    assert d1[0] * d2[1] - d1[1] * d2[0] > 0  # counter-clockwise, as the kernels require
    assert {geo[f"sigma{i}"] for i in (1, 2, 3)} == {1.0, -1.0}  # both edge orientations exercised
    wrong = bench_kernels._plate_reference(el, dict(geo, sigma2=-geo["sigma2"]))  # r_n of edge 2 flipped
    par = np.array([{**geo, **bench_kernels.PLATE_MATERIAL}[p] for p in el.params])
    e0 = el.measures(bench_kernels._plate_reference(el, geo), par)
    assert np.linalg.norm(el.force(wrong, e0, par)) > 1e3  # the check above does detect a wrong normal
