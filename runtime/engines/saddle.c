/* The saddle-point primitives of a system with Lagrange multipliers, and its Newton step, in C.
 *
 * forces(y) = [f(q) + Φ_qᵀλ; Φ(q, t)] and, with a tangent, the iteration matrix
 *   A = [c_f (K + Σ Cᵀ H_w(λ) C) + c_m M,  s c_f Φ_qᵀ;  s c_f Φ_q,  0]   (N × N),
 * from the generated element kernels (force / force + Jacobian / energy) and the generated
 * constraint kernels (Φ and Φ_w, H_w(λ)), called through their addresses; markers w = C q + w0
 * with C's entries given per constraint kind (rows i·n_w + j, sorted by instance). Indices into the
 * free coordinates are precomputed (−1: a fixed coordinate). y = [x; λ] holds the free coordinates
 * and the multipliers.
 *
 * Storage. Entry (i, j) of A lives at A[off + perm[i]·rs + perm[j]·cs]: dense row-major (rs = N,
 * cs = 1, the Python path's numpy array), dense column-major for LAPACK's dgetrf, or LAPACK band
 * storage for dgbtrf (rs = 1, cs = ldab − 1, off = kl + ku, ldab = 2 kl + ku + 1) after a
 * reverse Cuthill–McKee permutation (saddle.py). Each storage holds A itself, not its transpose:
 * the torques on rigid bodies make it non-symmetric. LAPACK (dgetrf/dgetrs above LU_SMALL unknowns)
 * is called through the addresses of scipy.linalg.cython_lapack; smaller dense and all band
 * matrices are factorised by the unblocked loops below.
 *
 * saddle_step is one generalized-α step's Newton iteration of runtime/solvers/dynamic.py (the
 * shared loop) with runtime/solvers/newton.py's FromIteration rule: the same predictor, residual,
 * scaling, increment criterion and refresh rule, every iteration here. runtime/engines/saddle.py
 * sets it up; tests check it against the shared loop on the numpy path. */
#include <math.h>
#include <stdint.h>
#include <string.h>

/* BEGIN CDEF */
typedef struct {
    int n_el, ndof;
    uintptr_t force, jac, energy;  /* the element's kernels */
    const int64_t *dof;            /* n_el × ndof global coordinates */
    const int64_t *red;            /* n_el × ndof free index or −1 */
    const double *e0, *par;
    double *qe, *fe, *Ke;          /* buffers n_el × ndof, n_el × ndof, n_el × ndof² */
    double *We;                    /* buffer n_el: element energies */
} SaddleSet;

typedef struct {
    int n, n_eq, n_w, linear, first, nnz;
    uintptr_t jac, hess;           /* the constraint's Φ+Φ_w and H_w kernels */
    const int64_t *c_row, *c_col, *c_red, *inst_start;  /* C's entries (nnz), instance ranges (n + 1) */
    const double *c_val, *w0, *par;
    const double *par_p, *par_m;   /* a driven kind: its parameters at t ± δ (NULL: not driven) */
    double *w, *phi, *J, *H;       /* buffers n × n_w, n × n_eq, n × n_eq × n_w, n × n_w² */
} SaddleKind;

typedef struct {
    int n, m;                      /* torques on rigid bodies; 2 or 3 */
    const int64_t *idx;            /* n × (1 + m) × m: the coordinates of the body's r, e_1 … e_m */
    const int64_t *red;            /* the same as free indices (−1: fixed) */
    const double *tau;             /* n × 3: τ (planar: τ_z in tau[0]) */
    const int32_t *body_fixed;     /* n: τ = Σ τ_j e_j (3-D) */
    const double *amp;             /* n: the amplitude a(t) × load factor (written once per step) */
} SaddleTorques;

typedef struct {
    int N, nx, n;                  /* unknowns [x; λ], free coordinates, all coordinates */
    int n_sets, n_kinds;
    SaddleSet *sets;
    SaddleKind *kinds;
    const int64_t *free;           /* (nx) the coordinate of each free unknown */
    double *q;                     /* (n) all coordinates (the fixed ones hold their values) */
    int nM;                        /* M on the free coordinates as triplets */
    const int64_t *Mr, *Mc;
    const double *Mv;
    int storage;                   /* 0 dense row-major (no factorisation here), 1 dense LAPACK, 2 band LAPACK */
    int kl, ku, ldab;
    int64_t off, rs, cs, size;     /* entry (i, j) at A[off + perm[i] rs + perm[j] cs]; size entries */
    const int32_t *perm;           /* (N) */
    double *A;
    int *ipiv;                     /* (N) */
    uintptr_t getrf, getrs;        /* LAPACK's dgetrf/dgetrs (dense, above LU_SMALL unknowns) */
    double mbar;                   /* mean |diag M| (the multiplier scaling) */
    double scale;                  /* s of the last factorisation */
    double pivot_tol;
    int fact_valid;
    double fact_h;
    double *w1, *w2, *w3, *w4, *w5, *w6, *w7;  /* (N) work */
    const double *Qg;              /* (n) gravity loads (the recorded potential −q·Q_g) */
    SaddleTorques *tq;             /* torques (q-dependent loads) or NULL */
} SaddleCtx;

void saddle_forces(SaddleCtx *C, const double *y, int tangent, double c_f, double c_m, double s, double *out);
int saddle_factor(SaddleCtx *C);
int saddle_solve(SaddleCtx *C, double *b);
int saddle_step(SaddleCtx *C, double hs, double am, double af, double gamma, double beta, double *x, double *v,
                double *a, double *f, const double *F, const double *F1, double atol, double rtol, int max_iter,
                int full, int64_t *stats);
double saddle_strain_energy(SaddleCtx *C, const double *y);
double saddle_kinetic_energy(SaddleCtx *C, const double *v);
void saddle_phi_t(SaddleCtx *C, const double *y, double inv2dt, double *out);
void saddle_record(SaddleCtx *C, const double *y, const double *v, const double *f, int driven, double inv2dt,
                   int n_out, const int64_t *out_idx, double *o, double *lam, double *q, double *scalars);
/* END CDEF */

enum { SADDLE_OK = 0, SADDLE_NOCONV = 2, SADDLE_SINGULAR = 3, SADDLE_NONFINITE = 4 };

typedef void (*el_force_fn)(int, const double *, const double *, const double *, double *);
typedef void (*el_jac_fn)(int, const double *, const double *, const double *, double *, double *);
typedef void (*c_jac_fn)(int, const double *, const double *, double *, double *);
typedef void (*c_hess_fn)(int, const double *, const double *, const double *, double *);
/* scipy.linalg.cython_lapack's Fortran-style entry points */
typedef void (*getrf_fn)(int *, int *, double *, int *, int *, int *);
typedef void (*getrs_fn)(char *, int *, int *, double *, int *, int *, double *, int *, int *);

#define AT(C, i, j) ((C)->A[(C)->off + (int64_t)(C)->perm[i] * (C)->rs + (int64_t)(C)->perm[j] * (C)->cs])

static void gather_q(SaddleCtx *C, const double *y)
{
    for (int i = 0; i < C->nx; ++i)
        C->q[C->free[i]] = y[i];
}

/* The torques' generalised forces Q_{e_i} = ½ a τ_s × e_i (δW = τ·δθ with δθ = ½ Σ e_i × δe_i on an
 * orthonormal frame; planar: ½ a τ J e_i), τ_s = τ or Σ τ_j e_j (body-fixed), subtracted from out
 * (forces are f − Q), and with a tangent −c_f ∂Q/∂q: ∂Q_i/∂e_i = ½ a [τ_s]×, and body-fixed
 * ∂Q_i/∂e_j = −½ a τ_j [e_i]× (not symmetric). With v (power): returns Σ Q·v instead. */
static double torques(SaddleCtx *C, double *out, int tangent, double c_f, const double *v)
{
    const SaddleTorques *T = C->tq;
    const double *q = C->q;
    double P = 0.0;
    for (int k = 0; k < T->n; ++k) {
        const int m = T->m;
        const int64_t *ix = T->idx + (int64_t)k * (1 + m) * m, *rd = T->red + (int64_t)k * (1 + m) * m;
        const double a = 0.5 * T->amp[k], *tau = T->tau + 3 * k;
        double ts[3] = {tau[0], tau[1], tau[2]};
        if (m == 3 && T->body_fixed[k])
            for (int c = 0; c < 3; ++c)
                ts[c] = tau[0] * q[ix[3 + c]] + tau[1] * q[ix[6 + c]] + tau[2] * q[ix[9 + c]];
        for (int i = 0; i < m; ++i) {
            const int64_t *ei = ix + (1 + i) * m, *ri = rd + (1 + i) * m;
            double Q[3];
            if (m == 2) {
                Q[0] = -a * ts[0] * q[ei[1]];
                Q[1] = a * ts[0] * q[ei[0]];
            } else {
                const double e[3] = {q[ei[0]], q[ei[1]], q[ei[2]]};
                Q[0] = a * (ts[1] * e[2] - ts[2] * e[1]);
                Q[1] = a * (ts[2] * e[0] - ts[0] * e[2]);
                Q[2] = a * (ts[0] * e[1] - ts[1] * e[0]);
            }
            for (int c = 0; c < m; ++c) {
                if (v != NULL) {
                    P += Q[c] * v[ei[c]];
                    continue;
                }
                if (ri[c] >= 0)
                    out[ri[c]] -= Q[c];
            }
            if (v != NULL || !tangent)
                continue;
            /* D = ∂Q_i/∂e_i: planar ½ a τ J (J = [0 −1; 1 0]), spatial ½ a [τ_s]× */
            double D[9] = {0};
            if (m == 2) {
                D[1] = -a * ts[0];
                D[2] = a * ts[0];
            } else {
                D[1] = -a * ts[2]; D[2] = a * ts[1];
                D[3] = a * ts[2];  D[5] = -a * ts[0];
                D[6] = -a * ts[1]; D[7] = a * ts[0];
            }
            for (int r = 0; r < m; ++r)
                for (int c = 0; c < m; ++c)
                    if (ri[r] >= 0 && ri[c] >= 0 && D[r * m + c] != 0.0)
                        AT(C, ri[r], ri[c]) -= c_f * D[r * m + c];
            if (m == 3 && T->body_fixed[k]) {
                const double e[3] = {q[ei[0]], q[ei[1]], q[ei[2]]};
                const double S[9] = {0, -e[2], e[1], e[2], 0, -e[0], -e[1], e[0], 0};
                for (int j = 0; j < 3; ++j) {
                    const int64_t *rj = rd + (1 + j) * m;
                    for (int r = 0; r < 3; ++r)
                        for (int c = 0; c < 3; ++c)
                            if (ri[r] >= 0 && rj[c] >= 0)
                                AT(C, ri[r], rj[c]) -= c_f * (-a * tau[j] * S[r * 3 + c]);
                }
            }
        }
    }
    return P;
}

void saddle_forces(SaddleCtx *C, const double *y, int tangent, double c_f, double c_m, double s, double *out)
{
    const int nx = C->nx;
    const double *q = C->q, *lam = y + nx;
    gather_q(C, y);
    memset(out, 0, sizeof(double) * (size_t)C->N);
    if (tangent) {
        memset(C->A, 0, sizeof(double) * (size_t)C->size);
        for (int k = 0; k < C->nM; ++k)
            AT(C, C->Mr[k], C->Mc[k]) += c_m * C->Mv[k];
    }
    for (int k = 0; k < C->n_sets; ++k) {  /* elements: f and c_f K */
        SaddleSet *st = &C->sets[k];
        const int nd = st->ndof;
        const int64_t tot = (int64_t)st->n_el * nd;
        for (int64_t a = 0; a < tot; ++a)
            st->qe[a] = q[st->dof[a]];
        if (tangent)
            ((el_jac_fn)st->jac)(st->n_el, st->qe, st->e0, st->par, st->fe, st->Ke);
        else
            ((el_force_fn)st->force)(st->n_el, st->qe, st->e0, st->par, st->fe);
        for (int e = 0; e < st->n_el; ++e) {
            const int64_t *r = st->red + (int64_t)e * nd;
            const double *fe = st->fe + (int64_t)e * nd;
            for (int a = 0; a < nd; ++a)
                if (r[a] >= 0)
                    out[r[a]] += fe[a];
            if (!tangent)
                continue;
            const double *Ke = st->Ke + (int64_t)e * nd * nd;
            for (int a = 0; a < nd; ++a) {
                if (r[a] < 0)
                    continue;
                for (int b = 0; b < nd; ++b)
                    if (r[b] >= 0)
                        AT(C, r[a], r[b]) += c_f * Ke[a * nd + b];
            }
        }
    }
    if (C->tq != NULL)
        torques(C, out, tangent, c_f, NULL);
    for (int k = 0; k < C->n_kinds; ++k) {  /* constraints: Φ, Φ_qᵀλ, s c_f Φ_q, c_f Cᵀ H_w C */
        SaddleKind *cs = &C->kinds[k];
        const int nw = cs->n_w, ne = cs->n_eq;
        memcpy(cs->w, cs->w0, sizeof(double) * (size_t)cs->n * nw);
        for (int a = 0; a < cs->nnz; ++a)
            cs->w[cs->c_row[a]] += cs->c_val[a] * q[cs->c_col[a]];
        ((c_jac_fn)cs->jac)(cs->n, cs->w, cs->par, cs->phi, cs->J);
        const double *lk = lam + cs->first;
        for (int a = 0; a < cs->n * ne; ++a)
            out[nx + cs->first + a] = cs->phi[a];
        for (int a = 0; a < cs->nnz; ++a) {
            const int64_t red = cs->c_red[a];
            if (red < 0)
                continue;
            const int i = (int)(cs->c_row[a] / nw), j = (int)(cs->c_row[a] % nw);
            const double cv = cs->c_val[a];
            for (int e = 0; e < ne; ++e) {
                const double g = cs->J[((int64_t)i * ne + e) * nw + j] * cv;
                out[red] += g * lk[i * ne + e];
                if (tangent) {
                    const int64_t rl = nx + cs->first + (int64_t)i * ne + e;
                    AT(C, rl, red) += s * c_f * g;
                    AT(C, red, rl) += s * c_f * g;
                }
            }
        }
        if (!tangent || cs->linear)
            continue;
        ((c_hess_fn)cs->hess)(cs->n, cs->w, cs->par, lk, cs->H);
        for (int i = 0; i < cs->n; ++i) {
            const double *H = cs->H + (int64_t)i * nw * nw;
            for (int64_t a = cs->inst_start[i]; a < cs->inst_start[i + 1]; ++a) {
                const int64_t ra = cs->c_red[a];
                if (ra < 0)
                    continue;
                const int ja = (int)(cs->c_row[a] % nw);
                for (int64_t b = cs->inst_start[i]; b < cs->inst_start[i + 1]; ++b) {
                    const int64_t rb = cs->c_red[b];
                    if (rb < 0)
                        continue;
                    AT(C, ra, rb) += c_f * H[ja * nw + (int)(cs->c_row[b] % nw)] * cs->c_val[a] * cs->c_val[b];
                }
            }
        }
    }
}

/* Dense column-major LU with partial pivoting, unblocked (LAPACK's dgetf2 order): for the small
 * systems of a mechanism (N ≲ 100) it is ~3× faster than a call of OpenBLAS's dgetrf, whose
 * set-up dominates there. ipiv is 1-based, as LAPACK's, so dgetrs solves with either. */
static int lu_small(int N, double *A, int *ipiv)
{
    int info = 0;
    for (int j = 0; j < N; ++j) {
        double *cj = A + (int64_t)j * N;
        int p = j;
        double big = fabs(cj[j]);
        for (int i = j + 1; i < N; ++i)
            if (fabs(cj[i]) > big) { big = fabs(cj[i]); p = i; }
        ipiv[j] = p + 1;
        if (big == 0.0) { if (!info) info = j + 1; continue; }
        if (p != j)
            for (int c = 0; c < N; ++c) {
                double *col = A + (int64_t)c * N;
                const double t = col[j]; col[j] = col[p]; col[p] = t;
            }
        const double inv = 1.0 / cj[j];
        for (int i = j + 1; i < N; ++i)
            cj[i] *= inv;
        for (int c = j + 1; c < N; ++c) {
            double *restrict col = A + (int64_t)c * N;
            const double u = col[j];
            if (u == 0.0)
                continue;
            for (int i = j + 1; i < N; ++i)
                col[i] -= cj[i] * u;
        }
    }
    return info;
}

/* Band LU with partial pivoting in LAPACK's band storage (dgbtf2's algorithm, unblocked): entry
 * (i, j) at ab[kv + i − j + j·ldab], kv = kl + ku, the first kl rows for the fill-in of U (zero on
 * entry: the assembly clears ab). A mechanism's band is narrow (kl ≈ 10–15), where OpenBLAS's
 * blocked dgbtrf costs ~10× this loop. ipiv 1-based. Returns 0 or the first zero pivot (1-based). */
static int lu_band(int n, int kl, int ku, double *ab, int ldab, int *ipiv)
{
    const int kv = kl + ku;
    int info = 0, ju = 0;
    for (int j = 0; j < n; ++j) {
        double *cj = ab + (int64_t)j * ldab + kv;  /* cj[i] = A(j + i, j) */
        const int km = kl < n - 1 - j ? kl : n - 1 - j;
        int p = 0;
        double big = fabs(cj[0]);
        for (int i = 1; i <= km; ++i)
            if (fabs(cj[i]) > big) { big = fabs(cj[i]); p = i; }
        ipiv[j] = j + p + 1;
        if (big == 0.0) { if (!info) info = j + 1; continue; }
        const int last = j + ku + p < n - 1 ? j + ku + p : n - 1;
        ju = last > ju ? last : ju;
        if (p != 0)
            for (int c = j; c <= ju; ++c) {  /* rows j and j + p, columns j … ju */
                double *a = ab + kv + j - c + (int64_t)c * ldab, *b = a + p;
                const double t = *a; *a = *b; *b = t;
            }
        if (km == 0)
            continue;
        const double inv = 1.0 / cj[0];
        for (int i = 1; i <= km; ++i)
            cj[i] *= inv;
        for (int c = j + 1; c <= ju; ++c) {
            double *restrict col = ab + kv + j - c + (int64_t)c * ldab;  /* col[i] = A(j + i, c) */
            const double u = col[0];
            if (u == 0.0)
                continue;
            for (int i = 1; i <= km; ++i)
                col[i] -= cj[i] * u;
        }
    }
    return info;
}

/* b ← A⁻¹ b with lu_band's factors (dgbtrs without transposition). */
static void solve_band(int n, int kl, int ku, const double *ab, int ldab, const int *ipiv, double *b)
{
    const int kv = kl + ku;
    for (int j = 0; j < n - 1; ++j) {
        const int lm = kl < n - 1 - j ? kl : n - 1 - j;
        const int p = ipiv[j] - 1;
        if (p != j) { const double t = b[j]; b[j] = b[p]; b[p] = t; }
        const double bj = b[j];
        const double *l = ab + (int64_t)j * ldab + kv;
        for (int i = 1; i <= lm; ++i)
            b[j + i] -= l[i] * bj;
    }
    for (int j = n - 1; j >= 0; --j) {
        const double *u = ab + (int64_t)j * ldab + kv - j;  /* u[i] = A(i, j) */
        b[j] /= u[j];
        const double bj = b[j];
        const int i0 = j - kv > 0 ? j - kv : 0;
        for (int i = i0; i < j; ++i)
            b[i] -= u[i] * bj;
    }
}

#define LU_SMALL 128  /* up to this N the unblocked LU above, above it LAPACK's blocked dgetrf */

/* LU with partial pivoting (LAPACK), then the pivot test of the Python path: every |U_jj| above
 * pivot_tol · max |U_jj|. */
int saddle_factor(SaddleCtx *C)
{
    int N = C->N, info = 0;
    for (int64_t k = 0; k < C->size; ++k)
        if (!isfinite(C->A[k]))
            return SADDLE_NONFINITE;
    double *A = C->A;
    int64_t dstep;
    const double *d0;
    if (C->storage == 2) {
        int kl = C->kl, ku = C->ku, ldab = C->ldab;
        info = lu_band(N, kl, ku, A, ldab, C->ipiv);
        d0 = A + kl + ku;
        dstep = ldab;
    } else if (N <= LU_SMALL) {
        info = lu_small(N, A, C->ipiv);
        d0 = A;
        dstep = (int64_t)N + 1;
    } else {
        ((getrf_fn)C->getrf)(&N, &N, A, &N, C->ipiv, &info);
        d0 = A;
        dstep = (int64_t)N + 1;
    }
    double dmax = 0.0, dmin = INFINITY;
    for (int j = 0; j < N; ++j) {
        const double d = fabs(d0[j * dstep]);
        dmax = d > dmax ? d : dmax;
        dmin = d < dmin ? d : dmin;
    }
    if (info < 0)
        return SADDLE_NONFINITE;
    if (info > 0 || N == 0 || dmin <= C->pivot_tol * (dmax > 1e-300 ? dmax : 1e-300))
        return SADDLE_SINGULAR;
    return SADDLE_OK;
}

/* b ← A⁻¹ b with the last factors (b in the natural order; the permutation is applied here). */
int saddle_solve(SaddleCtx *C, double *b)
{
    int N = C->N, one = 1, info = 0;
    char tr = 'N';
    double *y = C->w4;
    for (int i = 0; i < N; ++i)
        y[C->perm[i]] = b[i];
    if (C->storage == 2) {
        solve_band(N, C->kl, C->ku, C->A, C->ldab, C->ipiv, y);
    } else {
        ((getrs_fn)C->getrs)(&tr, &N, &one, C->A, &N, C->ipiv, y, &N, &info);
    }
    for (int i = 0; i < N; ++i) {
        b[i] = y[C->perm[i]];
        if (!isfinite(b[i]))
            return SADDLE_SINGULAR;
    }
    return info == 0 ? SADDLE_OK : SADDLE_SINGULAR;
}

static void mass_times(const SaddleCtx *C, const double *x, double *out)
{
    memset(out, 0, sizeof(double) * (size_t)C->N);
    for (int k = 0; k < C->nM; ++k)
        out[C->Mr[k]] += C->Mv[k] * x[C->Mc[k]];
}

/* ‖x‖ over the coordinates (the multipliers excluded, as the Python engine's norm), inf if a
 * multiplier is not finite. */
static double coord_norm(const SaddleCtx *C, const double *x)
{
    double s = 0.0, l = 0.0;
    for (int i = 0; i < C->nx; ++i)
        s += x[i] * x[i];
    for (int i = C->nx; i < C->N; ++i)
        l += x[i];
    return isfinite(l) ? sqrt(s) : INFINITY;
}

/* One generalized-α step from (x, v, a, f) at t_n to t_n + hs: Newton on
 *   R(x_k) = M[(1 − α_m) a_k + α_m a_n] + (1 − α_f) f_k + α_f (f_n − F_n) − (1 − α_f) F_{n+1},
 *   a_k = (x_k − x_n − hs v_n)/(β hs²) − (½ − β)/β a_n,
 * from the predictor x_k = x_n, with FromIteration's refresh rule (full: every iteration; else a
 * fresh matrix at the first iteration unless the kept one is for hs, and from the 5th on). On
 * success x, v, a, f hold the new state (f = forces(x)); on failure they are unchanged and the
 * factors are dropped. stats: iterations, factorisations (added to). */
int saddle_step(SaddleCtx *C, double hs, double am, double af, double gamma, double beta, double *x, double *v,
                double *a, double *f, const double *F, const double *F1, double atol, double rtol, int max_iter,
                int full, int64_t *stats)
{
    const int N = C->N;
    const double ib = 1.0 / (beta * hs * hs), ca = (0.5 - beta) / beta, c_m = (1.0 - am) * ib, c_f = 1.0 - af;
    double *xk = C->w1, *fk = C->w2, *R = C->w3, *mx = C->w5, *rc = C->w6, *pn = C->w7;
    for (int i = 0; i < N; ++i) {
        pn[i] = x[i] + hs * v[i];
        rc[i] = af * (f[i] - F[i]) - (1.0 - af) * F1[i];
        xk[i] = x[i];
    }
    int refresh = full || !(C->fact_valid && C->fact_h == hs);
    int converged = 0;
    for (int it = 1; it <= max_iter; ++it) {
        const double s = c_m * C->mbar / c_f;  /* λ = s μ (Bottasso, Bauchau & Cardona) */
        saddle_forces(C, xk, refresh, c_f, c_m, s, fk);
        for (int i = 0; i < N; ++i)
            mx[i] = (1.0 - am) * ((xk[i] - pn[i]) * ib - ca * a[i]) + am * a[i];
        mass_times(C, mx, R);
        for (int i = 0; i < N; ++i)
            R[i] += c_f * fk[i] + rc[i];
        if (!isfinite(coord_norm(C, R))) {
            stats[0]++;
            break;
        }
        if (refresh) {
            C->fact_valid = 0;
            const int st = saddle_factor(C);
            if (st == SADDLE_NONFINITE)
                break;
            if (st == SADDLE_SINGULAR) {
                if (it > 1)
                    break;  /* a diverging iterate: the step is reduced */
                return SADDLE_SINGULAR;
            }
            C->fact_valid = 1;
            C->fact_h = hs;
            C->scale = s;
            stats[1]++;
        }
        for (int i = 0; i < N; ++i)
            R[i] = i < C->nx ? -R[i] : -R[i] * C->scale;
        if (saddle_solve(C, R) != SADDLE_OK) {
            if (it > 1)
                break;
            return SADDLE_SINGULAR;
        }
        for (int i = C->nx; i < N; ++i)
            R[i] *= C->scale;
        for (int i = 0; i < N; ++i)
            xk[i] += R[i];
        stats[0]++;
        const double inc = coord_norm(C, R) / (atol + rtol * coord_norm(C, xk));
        if (!isfinite(inc))
            break;
        if (inc <= 1.0) {
            converged = 1;
            break;
        }
        refresh = full || it + 1 >= 5;
    }
    if (!converged) {
        C->fact_valid = 0;
        return SADDLE_NOCONV;
    }
    for (int i = 0; i < N; ++i) {
        const double an = (xk[i] - pn[i]) * ib - ca * a[i];
        v[i] += hs * ((1.0 - gamma) * a[i] + gamma * an);
        a[i] = an;
        x[i] = xk[i];
    }
    saddle_forces(C, x, 0, 1.0, 0.0, 1.0, f);
    return SADDLE_OK;
}

double saddle_strain_energy(SaddleCtx *C, const double *y)
{
    gather_q(C, y);
    double U = 0.0;
    for (int k = 0; k < C->n_sets; ++k) {
        SaddleSet *st = &C->sets[k];
        const int64_t tot = (int64_t)st->n_el * st->ndof;
        for (int64_t a = 0; a < tot; ++a)
            st->qe[a] = C->q[st->dof[a]];
        ((el_force_fn)st->energy)(st->n_el, st->qe, st->e0, st->par, st->We);
        for (int e = 0; e < st->n_el; ++e)
            U += st->We[e];
    }
    return U;
}

double saddle_kinetic_energy(SaddleCtx *C, const double *v)
{
    double T = 0.0;
    for (int k = 0; k < C->nM; ++k)
        T += v[C->Mr[k]] * C->Mv[k] * v[C->Mc[k]];
    return 0.5 * T;
}

/* Φ_t of the driven kinds by central differences, (Φ(q, p(t + δ)) − Φ(q, p(t − δ))) / 2δ (out: n_eq,
 * zero for the kinds without a driver). */
void saddle_phi_t(SaddleCtx *C, const double *y, double inv2dt, double *out)
{
    gather_q(C, y);
    memset(out, 0, sizeof(double) * (size_t)(C->N - C->nx));
    for (int k = 0; k < C->n_kinds; ++k) {
        SaddleKind *cs = &C->kinds[k];
        if (cs->par_p == NULL)
            continue;
        const int nw = cs->n_w, m = cs->n * cs->n_eq;
        memcpy(cs->w, cs->w0, sizeof(double) * (size_t)cs->n * nw);
        for (int a = 0; a < cs->nnz; ++a)
            cs->w[cs->c_row[a]] += cs->c_val[a] * C->q[cs->c_col[a]];
        double *o = out + cs->first;
        ((c_jac_fn)cs->jac)(cs->n, cs->w, cs->par_p, cs->phi, cs->J);
        for (int a = 0; a < m; ++a)
            o[a] = cs->phi[a];
        ((c_jac_fn)cs->jac)(cs->n, cs->w, cs->par_m, cs->phi, cs->J);
        for (int a = 0; a < m; ++a)
            o[a] = (o[a] - cs->phi[a]) * inv2dt;
    }
}

/* v over all coordinates (zero on the fixed ones), in the work buffer w5 (N ≥ n is not given: w5 has
 * room for n, see saddle.py). */
static const double *v_all(SaddleCtx *C, const double *v)
{
    double *va = C->w5;
    memset(va, 0, sizeof(double) * (size_t)C->n);
    for (int i = 0; i < C->nx; ++i)
        va[C->free[i]] = v[i];
    return va;
}

/* What a saved state records: the outputs q[out_idx] into o, the multipliers into lam, every
 * coordinate into q, and scalars = [T, U, −q·Q_g, max |Φ| (from f's constraint rows, Φ at y), λᵀΦ_t
 * (driven: the parameters at t ± δ are set)]. */
void saddle_record(SaddleCtx *C, const double *y, const double *v, const double *f, int driven, double inv2dt,
                   int n_out, const int64_t *out_idx, double *o, double *lam, double *q, double *scalars)
{
    const int nl = C->N - C->nx;
    scalars[0] = saddle_kinetic_energy(C, v);
    scalars[1] = saddle_strain_energy(C, y);  /* gathers q */
    double V = 0.0, viol = 0.0, P = 0.0;
    for (int i = 0; i < C->n; ++i) {
        V -= C->q[i] * C->Qg[i];
        q[i] = C->q[i];
    }
    for (int k = 0; k < n_out; ++k)
        o[k] = C->q[out_idx[k]];
    for (int i = 0; i < nl; ++i) {
        lam[i] = y[C->nx + i];
        viol = fabs(f[C->nx + i]) > viol ? fabs(f[C->nx + i]) : viol;
    }
    if (driven) {
        double *pt = C->w4;
        saddle_phi_t(C, y, inv2dt, pt);
        for (int i = 0; i < nl; ++i)
            P += lam[i] * pt[i];
    }
    if (C->tq != NULL)
        P += torques(C, NULL, 0, 0.0, v_all(C, v));
    scalars[2] = V;
    scalars[3] = viol;
    scalars[4] = P;
}
