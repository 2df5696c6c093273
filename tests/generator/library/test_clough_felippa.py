"""Clough–Felippa composite quadrilateral (generator/composite.py, library/clough_felippa_quad.py).

References: the defining properties of the macro-element, checked directly on the final shape
functions (piecewise cubics, C¹ across the interior edges, linear normal slope and Hermite traces on
the outer edges); the dimension count from an independent numeric construction (SVD of sampled jump
conditions, numpy only); the paper's invariants (``ancfgen check``); the conventional FEM plate on
the same mesh (tests/runtime/meshes/test_plates.py runs its frequency and strip tests on this element too);
π²(m² + n²) and the Navier series for the simply supported square; for the condensation path of
``c1_basis``, the linear Kirchhoff bending energy at several ν.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from ancfgen.examples import references as ref
from ancfgen.generator.composite import CORNERS, DIAGONAL_SPLIT, CompositeRectangle, c1_basis
from ancfgen.generator.domain import x, y
from ancfgen.generator.library import clough_felippa_quad as cf
from ancfgen.runtime.eigen import natural_frequencies
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_plate_rectangle, support_edge
from ancfgen.runtime.static import solve_static

a, b = cf.a, cf.b
s_ = sp.Symbol("s")
E, NU, H, RHO = 2.1e11, 0.3, 0.01, 7850.0
D = E * H**3 / (12 * (1 - NU**2))


def _segment(P, Q):
    """x, y along the reference segment P → Q (ξ, η coordinates), parameter s ∈ [0, 1]."""
    return {x: a * (P[0] + s_ * (Q[0] - P[0])), y: b * (P[1] + s_ * (Q[1] - P[1]))}


def _edges(pieces):
    out = {}
    for t, tri in enumerate(pieces):
        for k in range(3):
            out.setdefault(frozenset((tri[k], tri[(k + 1) % 3])), []).append(t)
    return out


def assert_c1_piecewise_cubic(dom, f, degree=3):
    pieces = [dom.piece(f, t) for t in range(len(dom.pieces))]
    for p in pieces:
        assert sp.Poly(sp.expand(p), x, y).total_degree() <= degree
    for edge, owners in _edges(dom.pieces).items():
        if len(owners) == 2:
            P, Q = sorted(edge)
            d = pieces[owners[0]] - pieces[owners[1]]
            for e in (d, sp.diff(d, x), sp.diff(d, y)):
                assert sp.simplify(sp.expand(e.xreplace(_segment(P, Q)))) == 0, (edge, e)


# ---------------------------------------------------------------- the macro-element itself
@pytest.mark.parametrize("j", range(12))
def test_shape_functions_are_c1_joined_cubics(j):
    assert_c1_piecewise_cubic(cf.domain, cf.PROTOTYPE.shape_functions[j])


def test_outer_edges_carry_hermite_traces_of_their_two_corners_only():
    """Along each outer edge, w is the cubic Hermite interpolant of the two corners' w and tangential
    slope, and ∂w/∂n the linear interpolant of their normal slopes; the other corners' functions vanish
    there with their normal slope. This is what makes a mesh of these elements C¹."""
    h00, h01 = 1 - 3 * s_**2 + 2 * s_**3, s_ - 2 * s_**2 + s_**3  # Hermite cubics on [0, 1]
    h10, h11 = 3 * s_**2 - 2 * s_**3, -s_**2 + s_**3
    shapes = cf.PROTOTYPE.shape_functions
    dofs = cf.BASIS.dofs
    for c in range(4):
        P, Q = CORNERS[c], CORNERS[(c + 1) % 4]
        horizontal = P[1] == Q[1]
        t_kind, n_kind = ("w_x", "w_y") if horizontal else ("w_y", "w_x")
        length = a if horizontal else b
        sign = 1 if (Q[0] - P[0]) + (Q[1] - P[1]) > 0 else -1  # orientation of s along the axis
        n_dir = y if horizontal else x
        seg = _segment(P, Q)
        piece = cf.domain.piece_of((P[0] + Q[0]) / 2, (P[1] + Q[1]) / 2)
        for j, (node, kind) in enumerate(dofs):
            f = cf.domain.piece(shapes[j], piece)
            value = sp.expand(f.xreplace(seg))
            normal = sp.expand(sp.diff(f, n_dir).xreplace(seg))
            if node == c:
                want_v = {"w": h00, t_kind: sign * length * h01, n_kind: 0}[kind]
                want_n = {"w": 0, t_kind: 0, n_kind: 1 - s_}[kind]
            elif node == (c + 1) % 4:
                want_v = {"w": h10, t_kind: sign * length * h11, n_kind: 0}[kind]
                want_n = {"w": 0, t_kind: 0, n_kind: s_}[kind]
            else:
                want_v = want_n = 0
            assert sp.expand(value - want_v) == 0, (c, j, value, want_v)
            assert sp.expand(normal - want_n) == 0, (c, j, normal, want_n)


def _numeric_nullity(with_outer: bool, with_corners: bool, centre=(0.5, 0.5), seed=0) -> int:
    """Dimension of the constrained cubic-piece space, built independently with numpy: coefficients of
    four cubics on the triangles of the split at ``centre``; value and gradient jumps sampled at 5
    points of each interior edge; outer normal slope linear ⇔ its second difference at 3 points of the
    edge vanishes; optionally the 12 corner DOFs set to zero."""
    rng = np.random.default_rng(seed)
    C = np.array(centre)
    V = [np.array(v, float) for v in CORNERS]
    exps = [(i, j) for i in range(4) for j in range(4 - i)]

    def row(t, pt, d):  # d-th derivative (0: value, 1: ∂ξ, 2: ∂η) of piece t's monomials at pt
        r = np.zeros(40)
        for k, (i, j) in enumerate(exps):
            if d == 0:
                v = pt[0] ** i * pt[1] ** j
            elif d == 1:
                v = i * pt[0] ** max(i - 1, 0) * pt[1] ** j if i else 0.0
            else:
                v = j * pt[0] ** i * pt[1] ** max(j - 1, 0) if j else 0.0
            r[10 * t + k] = v
        return r
    rows = []
    for t in range(4):  # interior edge centre → corner t, shared by pieces t and t − 1
        for s in rng.uniform(0.05, 0.95, 5):
            pt = C + s * (V[t] - C)
            rows += [row(t, pt, d) - row((t - 1) % 4, pt, d) for d in range(3)]
    if with_outer:
        for t in range(4):
            P, Q = V[t], V[(t + 1) % 4]
            d = 2 if P[1] == Q[1] else 1
            pts = [P + s * (Q - P) for s in (0.2, 0.5, 0.8)]
            rows.append(row(t, pts[0], d) - 2 * row(t, pts[1], d) + row(t, pts[2], d))
    if with_corners:
        for c in range(4):
            rows += [row(c, V[c], d) for d in range(3)]
    A = np.array(rows)
    sv = np.linalg.svd(A, compute_uv=False)
    return 40 - int(np.sum(sv > 1e-9 * sv[0]))


def test_dimension_count_of_the_diagonal_split():
    """C¹ cubics on the four triangles: 16 (the Fraeijs de Veubeke space); linear outer normal slopes
    leave 12, which the corner DOFs fix: the interior coordinates are eliminated by the constraints."""
    assert _numeric_nullity(False, False) == 16
    assert _numeric_nullity(True, False) == 12
    assert _numeric_nullity(True, True) == 0
    assert cf.BASIS.n_coefficients == 40 and cf.BASIS.n_constraints == 28 and cf.BASIS.n_interior == 0
    assert "none left" in cf.ELIMINATION


def test_an_off_centre_interior_point_is_refused_with_the_reason():
    """With the four cubics meeting elsewhere than at the diagonal intersection, the C¹ space loses its
    extra smoothness at the centre (15 dimensions, 11 with linear outer slopes): no 12-DOF element."""
    assert _numeric_nullity(True, False, centre=(0.4, 0.55)) == 11
    off = tuple((p, q, ("2/5", "11/20")) for p, q, _ in DIAGONAL_SPLIT)
    with pytest.raises(ValueError, match="corner DOFs are not independent"):
        c1_basis(CompositeRectangle(off))


@pytest.mark.parametrize("pieces, match", [
    ((((0, 0), ("1/2", "1/2"), (1, 0)),) + DIAGONAL_SPLIT[1:], "clockwise"),
    (DIAGONAL_SPLIT[:3], "tile the unit square"),
    ((((0, 0), (2, 0), (0, 1)),), "leaves the unit square"),
])
def test_malformed_splits_are_refused(pieces, match):
    with pytest.raises(ValueError, match=match):
        CompositeRectangle(pieces)


def test_composite_integrals_and_quadrature_are_exact():
    dom = cf.domain
    chi = dom.chi
    # ∫ over the bottom triangle of x²y = a³b² ∫ ξ²η dξdη over (0,0),(1,0),(½,½) (by hand: η from 0
    # to min(ξ, 1 − ξ))
    xi, eta = sp.symbols("xi eta")
    by_hand = (sp.integrate(xi**2 * eta, (eta, 0, xi), (xi, 0, sp.Rational(1, 2)))
               + sp.integrate(xi**2 * eta, (eta, 0, 1 - xi), (xi, sp.Rational(1, 2), 1)))
    assert dom.integrate(chi[0] * x**2 * y) == a**3 * b**2 * by_hand
    assert dom.integrate(x**3 * y**2) == a**4 * b**3 / 12  # χ-free: the whole rectangle
    assert dom.integrate(chi[0] * chi[1] * x) == 0
    for deg in (2, 4):
        f = chi[1] * x**deg + chi[3] * x * y ** (deg - 1)
        qsum = sum(qp.weight * dom.evaluate(f, qp.point) for qp in dom.quadrature(deg))
        assert abs(float((qsum - dom.integrate(f)).subs({a: 1.3, b: 0.7}))) < 1e-14


def test_paper_invariants_pass(tmp_path):
    """``ancfgen check`` on the committed element: Kronecker, completeness 2, M and Q, rigid motions,
    linearisation identity, frequencies vs the FEM mesh, finite differences, pre-CSE formulas."""
    from ancfgen.generator.check import subjects, run_checks
    [subject] = subjects("clough_felippa_quad", None, None, tmp_path)
    checks = run_checks(subject, seed=3)
    failed = [c for c in checks if not c.passed]
    assert len(checks) == 22 and not failed, failed
    assert next(c for c in checks if c.id == "completeness").value == 2


# ---------------------------------------------------------------- the condensation path
def test_condensation_of_a_clough_tocher_split_is_the_bending_condensation_for_every_nu():
    """Each diagonal triangle split again at its centroid (Clough–Tocher, 12 cubic pieces): the
    constraints leave 7 interior parameters; ``c1_basis`` eliminates them by minimising ∫(Δw)². The
    linear Kirchhoff bending form B_ν(w, v) must then have B_ν(N_e, N_i) = 0 for every ν (the
    Gaussian-curvature part is a boundary term fixed by the corner DOFs), and for the aspect ratio
    the basis was built for (a control with the wrong aspect ratio must fail)."""
    ct = []
    for tri in DIAGONAL_SPLIT:
        P = [tuple(sp.Rational(c) for c in p) for p in tri]
        g = tuple(sum(p[k] for p in P) / 3 for k in range(2))
        ct += [(P[k], P[(k + 1) % 3], g) for k in range(3)]
    dom = CompositeRectangle(ct)
    vals = {a: sp.Integer(2), b: sp.Integer(1)}

    from ancfgen.generator.composite import _moment

    def second_derivatives(f):  # per piece: (w_xx, w_yy, w_xy) as polynomials with rational coefficients
        out = []
        for t in range(len(dom.pieces)):
            p = sp.Poly(dom.piece(f, t).xreplace(vals), x, y)
            out.append([p.diff(x).diff(x), p.diff(y).diff(y), p.diff(x).diff(y)])
        return out

    def integral(poly, t):
        return sum((c * vals[a] ** (i + 1) * vals[b] ** (j + 1) * _moment(dom.pieces[t], i, j)
                    for (i, j), c in poly.terms()), sp.Integer(0))

    def coupling(basis):
        """(B_0, B_1) with B_ν(N_e, N_i) = B_0 + ν B_1: B_0 = ∫ w_xx v_xx + w_yy v_yy + 2 w_xy v_xy,
        B_1 = ∫ w_xx v_yy + w_yy v_xx − 2 w_xy v_xy."""
        de = [second_derivatives(f) for f in basis.shape_functions]
        di = [second_derivatives(f) for f in basis.interior_functions]
        B0, B1 = sp.zeros(len(de), len(di)), sp.zeros(len(de), len(di))
        for i, w in enumerate(de):
            for j, v in enumerate(di):
                for t in range(len(dom.pieces)):
                    (wxx, wyy, wxy), (vxx, vyy, vxy) = w[t], v[t]
                    B0[i, j] += integral(wxx * vxx + wyy * vyy + 2 * wxy * vxy, t)
                    B1[i, j] += integral(wxx * vyy + wyy * vxx - 2 * wxy * vxy, t)
        return B0, B1
    basis = c1_basis(dom, aspect=2)
    assert basis.n_interior == 7 and "static condensation" in basis.elimination
    for f in basis.shape_functions[:3]:
        assert_c1_piecewise_cubic(dom, f)
    B0, B1 = coupling(basis)
    assert B0 == sp.zeros(12, 7) and B1 == sp.zeros(12, 7)  # zero for every ν
    B0, B1 = coupling(c1_basis(dom, aspect=1))
    assert B0 != sp.zeros(12, 7)
    # the condensed basis keeps the Kronecker property
    for j, (c, kind) in enumerate(basis.dofs):
        node = {x: a * CORNERS[c][0], y: b * CORNERS[c][1]}
        for i, (c2, kind2) in enumerate(basis.dofs):
            f = basis.shape_functions[i]
            d = {"w": f, "w_x": sp.diff(f, x), "w_y": sp.diff(f, y)}[kind]
            assert sp.simplify(dom.evaluate(d, node) - (1 if i == j else 0)) == 0


# ---------------------------------------------------------------- simply supported square
def _ss_square(n, pressure=None):
    m = Model(3)
    mesh = add_plate_rectangle(m, "clough_felippa_quad", n, n, 1.0, 1.0, E=E, nu=NU, h=H, rhoh=RHO * H)
    for e in ("left", "right", "bottom", "top"):
        support_edge(m, mesh, e)
    if pressure:
        m.add_distributed_load(mesh.elements, (0.0, 0.0, -pressure))
    return m, mesh


def test_simply_supported_square_converges_from_above_at_rate_two():
    """Conforming (C¹) with complete quadratics: λ₁₁ an upper bound, error ∝ h²; the centre deflection
    under uniform pressure a lower bound (the discrete plate is stiffer), also ∝ h²."""
    lam_err, w_err, ns = [], [], (4, 8)
    for n in ns:
        m, mesh = _ss_square(n)
        s = m.build()
        modes = natural_frequencies(s, 8)
        z = [g for g in range(s.n) if s.label(g).endswith(".z")]
        k = next(k for k in range(len(modes)) if np.linalg.norm(modes.shapes[z, k]) > 1e-6 * np.linalg.norm(modes.shapes[:, k]))
        lam = modes.omega[k] * math.sqrt(RHO * H / D)
        assert lam > ref.ss_plate_lambda(1, 1)
        lam_err.append(lam / ref.ss_plate_lambda(1, 1) - 1)
        m, mesh = _ss_square(n, pressure=1.0)
        s = m.build()
        wc = -solve_static(s).q[s.index(mesh.node_at(0.5, 0.5), "r", 2)]
        exact = ref.ss_plate_center_deflection_uniform(1.0, 1.0, D)
        assert wc < exact
        w_err.append(1 - wc / exact)
    assert 1.8 < math.log2(lam_err[0] / lam_err[1]) < 2.3 and lam_err[1] < 8e-3
    assert 1.8 < math.log2(w_err[0] / w_err[1]) < 2.3 and w_err[1] < 2e-2


def test_overlaps_mid_side_vertices_and_non_polynomials_are_refused():
    with pytest.raises(ValueError, match="overlap|conformingly"):
        CompositeRectangle((((0, 0), (1, 0), (1, 1)), ((0, 0), (1, 0), (1, 1))))
    # corners, side midpoints and the centre: a fine domain, but c1_basis's outer conditions per
    # segment would let interior functions keep a trace on the sides
    c, mids = ("1/2", "1/2"), [("1/2", 0), (1, "1/2"), ("1/2", 1), (0, "1/2")]
    eight = []
    for k in range(4):
        P, Q, Mk = CORNERS[k], CORNERS[(k + 1) % 4], mids[k]
        eight += [(P, Mk, c), (Mk, Q, c)]
    dom = CompositeRectangle(eight)
    with pytest.raises(ValueError, match="inside a side of the square"):
        c1_basis(dom)
    with pytest.raises(ValueError, match="divides by a piece indicator"):
        cf.domain.integrate(x / cf.domain.chi[0])
    with pytest.raises(ValueError, match="two coordinates"):
        CompositeRectangle((((0, 0, 0), (1, 0), (1, 1)),))


def test_evaluation_with_numeric_geometry_and_points_a_round_off_outside():
    f = cf.PROTOTYPE.shape_functions[0]
    exact = cf.domain.evaluate(f, {x: sp.Rational(1, 2) * a, y: sp.Rational(1, 5) * b})
    num = cf.domain.evaluate(f, {x: 0.65, y: 0.14, a: 1.3, b: 0.7})
    assert abs(float(num) - float(exact)) < 1e-14
    # the compiled shape kernel: a point 1e-17 below the bottom side uses the bottom piece
    from ancfgen.runtime.element import load_element
    el = load_element("clough_felippa_quad")
    pe = np.array([1.3, 0.7, 1.0, 0.3, 0.01, 1.0])
    on, below = el.shape(np.array([[0.5, 0.0]]), pe), el.shape(np.array([[0.5, -1e-17]]), pe)
    np.testing.assert_allclose(below, on, atol=1e-12)


def test_post_processing_samples_each_piece_with_its_own_polynomial():
    """Random nodal vectors on a 3 × 2 mesh: the sampled positions (the compiled piecewise shape
    kernel) equal Σ s_i q_i evaluated with sympy in the piece that contains each sample point (a
    wrong branch would show: random data is not reproduced by the neighbouring piece's polynomial);
    plus an affine motion r = F X + c, reproduced exactly."""
    from ancfgen.runtime.post import reference_points, sample_positions
    m = Model(3)
    mesh = add_plate_rectangle(m, "clough_felippa_quad", 3, 2, 1.5, 0.8, E=E, nu=NU, h=H, rhoh=RHO * H)
    s = m.build()
    el = mesh.elements.element
    xi = reference_points(el, 7)
    q = s.q0 + np.random.default_rng(1).normal(scale=0.1, size=s.n)
    r = sample_positions(s, q, points=7)
    a_el, b_el = 1.5 / 3, 0.8 / 2
    vals = {a: sp.Rational(1, 2), b: sp.Rational(2, 5)}
    shapes = [f.xreplace(vals) for f in cf.PROTOTYPE.shape_functions]
    S = np.array([[float(cf.domain.evaluate(f, {x: sp.Rational(int(round(6 * p0)), 6) * vals[a],
                                                y: sp.Rational(int(round(6 * p1)), 6) * vals[b], **vals}))
                   for f in shapes] for p0, p1 in xi])  # (points, 12), exact piece per point
    e = int(mesh.element_grid[1, 2])
    qe = q[s.sets[0].dof_map[e]].reshape(12, 3)
    np.testing.assert_allclose(r[e], S @ qe, atol=1e-13)
    # an affine motion
    F = np.array([[1.1, 0.2, 0.0], [-0.3, 0.9, 0.1], [0.25, -0.4, 1.0]])
    c = np.array([0.3, -0.2, 0.5])
    q = s.q0.copy()
    for node in range(mesh.grid.size):
        X = np.array([q[s.index(node, "r", k)] for k in range(3)])
        for vec, val in (("r", F @ X + c), ("r_x", F[:, 0]), ("r_y", F[:, 1])):
            for k in range(3):
                q[s.index(node, vec, k)] = val[k]
    r = sample_positions(s, q, points=7)
    for e_row, e_col in np.ndindex(mesh.element_grid.shape):
        e = mesh.element_grid[e_row, e_col]
        X = np.column_stack([(e_col + xi[:, 0]) * a_el, (e_row + xi[:, 1]) * b_el, np.zeros(len(xi))])
        np.testing.assert_allclose(r[e], X @ F.T + c, atol=1e-13)
