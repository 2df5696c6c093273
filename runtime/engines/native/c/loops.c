/* ancfgen native engine, part 4 of 4 (see engine.h): the static Newton loop, the generalized-α
 * time loop, the co-rotated iteration matrix. */

/* ------------------------------------------------------------------ statics */

/* Newton iterations at one load factor (runtime/solvers/newton.py, the shared loop). q (all coordinates) is
 * updated in place. hist_inc / hist_res (max_iter) receive the scaled increment and the
 * residual norm of each iteration; *n_iter their number. criterion 0: increment only;
 * 1: also ‖R(q)‖ ≤ rtol_residual · max(‖λF‖, ‖f‖). theta ≤ 0: full Newton (a factorisation
 * per iteration); theta > 0: modified Newton, the factors of an earlier iteration (or load step:
 * S->fact_valid with fact_h = −1 marks static factors) are kept while the increments contract,
 * ‖Δq_k‖ ≤ theta ‖Δq_k−1‖, and refreshed at the next iteration otherwise. Returns ANC_OK
 * (converged), ANC_NOCONV (not converged, or a non-finite residual/increment), ANC_SINGULAR,
 * ANC_INDEFINITE (sparse storage). */
int anc_static_newton(anc_sys *S, double *q, double lam, double atol, double rtol, int max_iter,
                      int criterion, double rtol_residual, double *hist_inc, double *hist_res,
                      int *n_iter, double theta)
{
    const int nf = S->nf;
    const int32_t *restrict g = S->bandg;
    S->vel = NULL;  /* statics: no velocities, no damping force */
    double *restrict f = S->f, *restrict rb = S->rb;
    *n_iter = 0;
    const int modified = theta > 0.0;
    int refresh = !modified || !S->fact_valid || S->fact_h != -1.0;
    double inc_prev = 0.0;
    for (int it = 1; it <= max_iter; ++it) {
        int st = ANC_OK;
        if (refresh) st = anc_tangent_factor(S, q, f, 1.0, 0.0);
        else anc_eval_force(S, q, f, NULL);
        double r2 = 0.0;
        for (int i = 0; i < nf; ++i) {
            const double r = f[g[i]] - lam * S->F[g[i]];
            rb[i] = -r;
            r2 += r * r;
        }
        const double rnorm = sqrt(r2);
        *n_iter = it;
        hist_res[it - 1] = rnorm;
        if (!isfinite(rnorm)) { hist_inc[it - 1] = INFINITY; S->fact_valid = 0; return ANC_NOCONV; }
        if (st == ANC_SINGULAR || st == ANC_INDEFINITE) { *n_iter = it - 1; return st; }  /* as in Python: not in the history */
        if (st == ANC_NONFINITE) { hist_inc[it - 1] = INFINITY; return ANC_NOCONV; }
        if (refresh) { S->fact_valid = 1; S->fact_h = -1.0; }
        anc_solve(S, rb);
        double dx2 = 0.0, q2 = 0.0;
        for (int i = 0; i < nf; ++i) {
            const double x = q[g[i]] + rb[i];
            q[g[i]] = x;
            dx2 += rb[i] * rb[i];
            q2 += x * x;
        }
        const double inc = sqrt(dx2) / (atol + rtol * sqrt(q2));
        hist_inc[it - 1] = inc;
        if (!isfinite(inc)) { S->fact_valid = 0; return ANC_NOCONV; }
        /* modified Newton: refresh the factors when the last increment did not contract enough */
        refresh = !modified || (!refresh && it > 1 && inc > theta * inc_prev);
        inc_prev = inc;
        if (inc <= 1.0) {
            if (criterion == 0) return ANC_OK;
            double fl2 = 0.0, ff2 = 0.0, rr2 = 0.0;
            for (int i = 0; i < nf; ++i) {
                fl2 += (lam * S->F[g[i]]) * (lam * S->F[g[i]]);
                ff2 += f[g[i]] * f[g[i]];
            }
            double ref = sqrt(fl2 > ff2 ? fl2 : ff2);
            if (!(ref > 1e-300)) ref = 1e-300;
            anc_eval_force(S, q, f, NULL);
            for (int i = 0; i < nf; ++i) {
                const double r = f[g[i]] - lam * S->F[g[i]];
                rr2 += r * r;
            }
            if (sqrt(rr2) <= rtol_residual * ref) return ANC_OK;
        }
    }
    S->fact_valid = 0;  /* not converged: the next attempt (a smaller load step) starts afresh */
    return ANC_NOCONV;
}

/* ------------------------------------------------------------------ dynamics */

static void record(anc_sys *S, anc_dyn *D, double U)
{
    const int nf = S->nf, n = S->n, k = D->n_rec;
    const int32_t *restrict g = S->bandg;
    for (int i = 0; i < nf; ++i) S->xb[i] = D->v[g[i]];
    anc_mass_matvec(S, S->yb);
    double V = 0.0;
    for (int i = 0; i < n; ++i) V -= D->q[i] * S->Qg[i];
    D->rec_t[k] = D->t;
    for (int j = 0; j < D->n_out; ++j) D->rec_o[(long)k * D->n_out + j] = D->q[D->out_idx[j]];
    D->rec_T[k] = 0.5 * dot(nf, S->xb, S->yb);
    D->rec_U[k] = U;
    D->rec_V[k] = V;
    if (D->rec_Wd) D->rec_Wd[k] = D->e_diss;
    D->n_rec = k + 1;
}

/* f(q0), the consistent initial acceleration M a0 = F − f(q0) on the free coordinates (factors of
 * the band mass matrix), and (record ≠ 0) the record at t. */
int anc_dyn_init(anc_sys *S, anc_dyn *D, int record_now)
{
    const int nf = S->nf, n = S->n;
    const int32_t *restrict g = S->bandg;
    double U = 0.0;
    S->vel = S->damped ? D->v : NULL;  /* with damping: f(q0) + D(q0, v0), and its power */
    anc_eval_force(S, D->q, D->fq, record_now ? &U : NULL);
    D->p_diss = S->damped ? anc_damping_power(S, D->q, D->v) : 0.0;
    S->vel = NULL;
    memcpy(S->ab, S->Mb, sizeof(double) * (S->sparse ? (size_t)S->size : (size_t)S->ldab * (size_t)nf));
    const int st = anc_factor(S);
    S->fact_valid = 0;
    if (st != ANC_OK) return st;
    for (int i = 0; i < nf; ++i) S->rb[i] = S->F[g[i]] - D->fq[g[i]];
    anc_solve(S, S->rb);
    for (int i = 0; i < n; ++i) D->a[i] = 0.0;
    for (int i = 0; i < nf; ++i) D->a[g[i]] = S->rb[i];
    for (int i = 0; i < nf; ++i)
        if (!isfinite(S->rb[i])) return ANC_NONFINITE;
    if (record_now) record(S, D, U);
    return ANC_OK;
}

/* Policy 2 (co-rotated iteration matrix). The factors are kept from the factorisation state q_f; a
 * later iteration at q_k solves with it in the frame of each node rotated since then:
 * Δq_node = R_node · A_f⁻¹(R_nodeᵀ · residual)_node, R_node the rotation taking the node's
 * r_x at q_f to its r_x at q_k (planar), or its frame of a slope pair then to now (spatial: (r_x, r_y)
 * of a plate node, (r_y, r_z) of a fully parameterised beam node without r_x; a cable node's smallest
 * rotation of r_x, see rot_matrices), applied to every nodal vector of the node (r, r_x, …; a vector
 * with a fixed component is not rotated). Exact for a rigid
 * rotation of the whole system: the stale matrix is K_f, and the current one is R K_f Rᵀ. On
 * short elements the bending stiffness across the beam is ~30 (r_g/l)² times the stretch along
 * it, so the unrotated stale matrix leaks the stiff direction into the soft one and the modified
 * iteration contracts only by ≈ √30 (r_g/l) Δθ (∝ n Δθ); rotating removes the leading term. */
static void rot_save(anc_sys *S, const double *q)
{
    const int64_t *restrict src = S->rot_src;
    double *restrict ref = S->rot_ref;
    const int w = S->rot_m == 3 ? 6 : 2;
    for (int k = 0; k < w * S->rot_nnode; ++k) ref[k] = src[k] >= 0 ? q[src[k]] : 0.0;
}

/* An orthonormal frame (rows e1, e2, e3) from a slope pair by Gram–Schmidt: e1 ∥ a, e2 in the plane
 * of a and c. Returns 0 if a or c is degenerate. */
static int frame(const double *a, const double *c, double F[9])
{
    const double na = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(na > 1e-300) || !isfinite(na)) return 0;
    for (int i = 0; i < 3; ++i) F[i] = a[i] / na;
    const double d = c[0] * F[0] + c[1] * F[1] + c[2] * F[2];
    double u[3] = {c[0] - d * F[0], c[1] - d * F[1], c[2] - d * F[2]};
    const double nu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    if (!(nu > 1e-12 * na) || !isfinite(nu)) return 0;
    for (int i = 0; i < 3; ++i) F[3 + i] = u[i] / nu;
    F[6] = F[1] * F[5] - F[2] * F[4];
    F[7] = F[2] * F[3] - F[0] * F[5];
    F[8] = F[0] * F[4] - F[1] * F[3];
    return 1;
}

/* Spatial nodes: R taking the frame of a slope pair (a, c) at the factorisation to its frame now (exact
 * for any rigid rotation): (r_x, r_y) for plates and beams with r_x, (r_y, r_z) for a fully parameterised
 * beam node without r_x (context.py: rotation_tables; the frame does not depend on which pair, only on
 * using the same pair then and now). For a node with r_x only (a cable, no torsion), the smallest
 * rotation taking the direction of r_x then to r_x now, R = I + [v]× + [v]×² / (1 + c), v = â × b̂,
 * c = â · b̂. */
static void rot_matrices(anc_sys *S, const double *q)
{
    const int64_t *restrict src = S->rot_src;
    const double *restrict ref = S->rot_ref;
    for (int k = 0; k < S->rot_nnode; ++k) {
        const int64_t *sk = src + 6 * k;
        const double *a0 = ref + 6 * k;
        double *R = S->rot_cs + 9 * k;
        const double a1[3] = {q[sk[0]], q[sk[1]], q[sk[2]]};
        int ok = 0;
        if (sk[3] >= 0) {
            const double c1[3] = {q[sk[3]], q[sk[4]], q[sk[5]]};
            double F0[9], F1[9];
            if (frame(a0, a0 + 3, F0) && frame(a1, c1, F1)) {
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j)
                        R[3 * i + j] = F1[i] * F0[j] + F1[3 + i] * F0[3 + j] + F1[6 + i] * F0[6 + j];
                ok = 1;
            }
        } else {
            const double n0 = sqrt(a0[0] * a0[0] + a0[1] * a0[1] + a0[2] * a0[2]);
            const double n1 = sqrt(a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2]);
            if (n0 > 1e-300 && n1 > 1e-300 && isfinite(n0 * n1)) {
                double x[3], y[3];
                for (int i = 0; i < 3; ++i) { x[i] = a0[i] / n0; y[i] = a1[i] / n1; }
                const double c = x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
                if (c > -1.0 + 1e-9) {
                    const double v[3] = {x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]};
                    const double V[9] = {0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0};
                    const double f = 1.0 / (1.0 + c);
                    for (int i = 0; i < 3; ++i)
                        for (int j = 0; j < 3; ++j) {
                            double vv = 0.0;
                            for (int l = 0; l < 3; ++l) vv += V[3 * i + l] * V[3 * l + j];
                            R[3 * i + j] = (i == j) + V[3 * i + j] + f * vv;
                        }
                    ok = 1;
                }
            }
        }
        if (!ok)  /* a degenerate slope: no rotation (a non-finite iterate fails later anyway) */
            for (int i = 0; i < 9; ++i) R[i] = (i % 4 == 0);
    }
}

/* S->rot_cs ← each node's rotation from rot_ref to its slopes in q (planar: cos, sin). */
static void rot_angles(anc_sys *S, const double *q)
{
    if (S->rot_m == 3) { rot_matrices(S, q); return; }
    const int64_t *restrict src = S->rot_src;
    const double *restrict ref = S->rot_ref;
    double *restrict cs = S->rot_cs;
    for (int k = 0; k < S->rot_nnode; ++k) {
        const double a0 = ref[2 * k], a1 = ref[2 * k + 1], b0 = q[src[2 * k]], b1 = q[src[2 * k + 1]];
        const double nrm = sqrt((a0 * a0 + a1 * a1) * (b0 * b0 + b1 * b1));
        if (nrm > 1e-300 && isfinite(nrm)) {
            const double inv = 1.0 / nrm;
            cs[2 * k] = (a0 * b0 + a1 * b1) * inv;
            cs[2 * k + 1] = (a0 * b1 - a1 * b0) * inv;
        } else {  /* a degenerate slope: no rotation (a non-finite iterate fails later anyway) */
            cs[2 * k] = 1.0;
            cs[2 * k + 1] = 0.0;
        }
    }
}

/* b (band order) ← R b per nodal vector (sign = +1), or Rᵀ b (sign = −1). */
static void rot_apply(anc_sys *S, double *b, double sign)
{
    const int32_t *restrict pair = S->rot_pair, *restrict node = S->rot_node;
    const double *restrict cs = S->rot_cs;
    if (S->rot_m == 3) {
        for (int p = 0; p < S->rot_npair; ++p) {
            const double *R = cs + 9 * node[p];
            const int32_t *r = pair + 3 * p;
            const double x[3] = {b[r[0]], b[r[1]], b[r[2]]};
            for (int i = 0; i < 3; ++i)
                b[r[i]] = sign > 0 ? R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2]
                                   : R[i] * x[0] + R[3 + i] * x[1] + R[6 + i] * x[2];
        }
        return;
    }
    for (int p = 0; p < S->rot_npair; ++p) {
        const int k = node[p], i = pair[2 * p], j = pair[2 * p + 1];
        const double c = cs[2 * k], s = sign * cs[2 * k + 1], x = b[i], y = b[j];
        b[i] = c * x - s * y;
        b[j] = s * x + c * y;
    }
}

/* The time loop of runtime/solvers/dynamic.py (the shared loop). Runs until t_end (ANC_OK), or for
 * max_steps steps / until rec_cap records are written (ANC_CHUNK: call again), or a failure:
 * ANC_NOCONV / ANC_NONFINITE (Newton failed even at min_step; D->q, v, a, t stay the last
 * good state, fail_t / fail_h the failed step) or ANC_SINGULAR (S->bad).
 *
 * Newton refresh policies for modified Newton (full Newton refactors every iteration):
 *   0 (reference, as runtime/solvers/newton.py: FromIteration): refresh the iteration matrix when there is none, the
 *     step size changed, or from the 5th iteration of a step on;
 *   1 (contraction): keep the matrix across steps; refresh it at the next iteration when the
 *     contraction ‖Δq_k‖/‖Δq_k−1‖ of the current step exceeds theta_max (the rule of Exudyn's
 *     modifiedNewtonContractivity; engine.py sets theta_max), also when none exists or the step
 *     size changed, and from iteration k_refresh (context.py: 8) on;
 *   2 (corotated): the refresh rule of policy 1 (context.py: theta_max 0.5, k_refresh 5, i.e. the
 *     reference rule with a divergence guard), and the co-rotated iteration matrix (rot_save …
 *     rot_apply above) from iteration rot_from (context.py: 3) of a step on. The first iteration
 *     uses the plain matrix: it carries the step's large motion, and rotating each node
 *     separately breaks exact translation invariance. The second one too, as long as that works:
 *     on the flexible pendulum a co-rotated 2nd iteration leaves an error that the later ones
 *     reduce only ~1/100 per iteration instead of ~1/1000 (2–5 times more refactorisations);
 *     but where the plain matrix hardly contracts (a stiff beam spinning: ≈ 1 per iteration), the
 *     2nd iteration must be co-rotated too. So once the co-rotated 3rd increment of a step is
 *     more than theta_rot2 (context.py: 0.1) times the plain 2nd one (both with a matrix from
 *     before the step), D->rot2 is set and the rest of the run co-rotates from the 2nd
 *     iteration on (the pendulum: ~1e-3, never set; the spinning strip: set in the first steps). */
static int dyn_run(anc_sys *S, anc_dyn *D);

/* The time loop (dyn_run below); S->vel is the loop's own while it runs. */
int anc_dyn_run(anc_sys *S, anc_dyn *D)
{
    const int st = dyn_run(S, D);
    S->vel = NULL;
    return st;
}

static int dyn_run(anc_sys *S, anc_dyn *D)
{
    const int nf = S->nf, n = S->n;
    const int32_t *restrict g = S->bandg;
    const double am = D->am, af = D->af, gamma = D->gamma, beta = D->beta;
    const double t_end = D->t_end, t_stop = D->t_end - 1e-12 * D->t_end;
    double *restrict q = D->q, *restrict v = D->v, *restrict a = D->a;
    double *restrict qk = D->qk;
    double *restrict rb = S->rb, *restrict xb = S->xb;
    int64_t steps = 0;
    int last_nonfinite = 0;
    const int corot = D->policy == 2 && !D->full && S->rot_nnode > 0;
    while (D->t < t_stop) {
        if (steps >= D->max_steps || D->n_rec >= D->rec_cap) return ANC_CHUNK;
        const double t = D->t;
        const double hs = D->hh < t_end - t ? D->hh : t_end - t;
        const double ib = 1.0 / (beta * hs * hs);
        const double ca = (0.5 - beta) / beta;
        const double c_m = (1.0 - am) * ib;
        const int damped = S->damped;
        if (damped) {  /* v_k = v_n + h[(1 − γ) a_n + γ a_k], ∂v_k/∂q_k = γ/(βh) */
            S->vel = D->vk;
            S->cv = gamma / (beta * hs);
        }
        memcpy(qk, q, sizeof(double) * (size_t)n);
        /* fixed within the step: a_k = (q_k − pc) / (β h²) − ca · a_n, pc = q_n + h v_n; the inertia
         * operand xb = (1 − α_m) a_k + α_m a_n = (1 − α_m)(q_k − pc) / (β h²) + ac; rc = α_f f_n − F */
        {
            const double cac = am - (1.0 - am) * ca;
            double *restrict pc = S->pc, *restrict ac = S->ac, *restrict rc = S->rc;
            for (int i = 0; i < nf; ++i) {
                const int gi = g[i];
                pc[i] = q[gi] + hs * v[gi];
                ac[i] = cac * a[gi];
                rc[i] = af * D->fq[gi] - S->F[gi];
            }
        }
        int converged = 0, nonfinite = 0, refresh = 0, fact_it = 0;
        double inc_prev = 0.0;
        for (int it = 1; it <= D->max_iter; ++it) {
            int need_K;
            if (D->full || !S->fact_valid || S->fact_h != hs) need_K = 1;
            else if (D->policy == 0) need_K = it > 4;
            else need_K = refresh || it >= D->k_refresh;
            double *fk = D->fk;
            int st_fact = ANC_OK;
            if (damped)
                for (int i = 0; i < n; ++i)
                    D->vk[i] = v[i] + hs * ((1.0 - gamma) * a[i] + gamma * ((qk[i] - q[i] - hs * v[i]) * ib - ca * a[i]));
            if (need_K) {
                st_fact = anc_tangent_factor(S, qk, fk, 1.0 - af, c_m);
            } else if (it == 1 && !damped) {
                fk = D->fq;  /* the predictor is q_n: f(q_k) = f(q_n), already known (damped: v_k ≠ v_n) */
            } else {
                anc_eval_force(S, qk, fk, NULL);
            }
            /* R = M[(1 − α_m) a_k + α_m a_n] + (1 − α_f) f_k + α_f f_n − F on the free coordinates;
             * a_k, a_n vanish on fixed coordinates, so the free–free M suffices */
            {
                const double *restrict pc = S->pc, *restrict ac = S->ac;
                for (int i = 0; i < nf; ++i) xb[i] = c_m * (qk[g[i]] - pc[i]) + ac[i];
            }
            dyn_residual(S, fk, 1.0 - af, S->rc, rb);
            if (need_K) {
                const int st = st_fact;
                /* A singular matrix at the first iterate is the model's (under-constrained); later it
                 * is a diverging iterate: fail the iteration so that the step is reduced. */
                if (st == ANC_SINGULAR && it == 1) { D->fail_t = t; D->fail_h = hs; return ANC_SINGULAR; }
                /* not positive definite (sparse Cholesky): a smaller step adds mass, so reduce it too */
                if (st == ANC_SINGULAR || st == ANC_NONFINITE || st == ANC_INDEFINITE) { nonfinite = 1; break; }
                S->fact_valid = 1;
                S->fact_h = hs;
                D->facts++;
                refresh = 0;
                fact_it = it;
                if (corot) rot_save(S, qk);
            }
            if (corot && !need_K && (it >= D->rot_from || (it == 2 && D->rot2))) {
                rot_angles(S, qk);
                rot_apply(S, rb, -1.0);
                anc_solve(S, rb);
                rot_apply(S, rb, 1.0);
            } else {
                anc_solve(S, rb);
            }
            double dx2 = 0.0, q2 = 0.0;
            for (int i = 0; i < nf; ++i) {
                const int gi = g[i];
                const double x = qk[gi] + rb[i];
                qk[gi] = x;
                dx2 += rb[i] * rb[i];
                q2 += x * x;
            }
            D->iters++;
            const double inc = sqrt(dx2);
            if (!isfinite(inc)) { nonfinite = 1; break; }
            if (inc <= D->atol + D->rtol * sqrt(q2)) { converged = 1; break; }
            if (D->policy != 0 && !need_K && it > 1 && inc > D->theta_max * inc_prev) refresh = 1;
            if (corot && !D->rot2 && it == 3 && D->rot_from == 3 && fact_it == 0 && inc > D->theta_rot2 * inc_prev)
                D->rot2 = 1;  /* the plain 2nd iteration contracted poorly: co-rotate it from now on */
            inc_prev = inc;
        }
        if (!converged) {
            S->fact_valid = 0;
            last_nonfinite = nonfinite;
            if (hs / 2 < D->min_step) {
                D->fail_t = t;
                D->fail_h = hs;
                return last_nonfinite ? ANC_NONFINITE : ANC_NOCONV;
            }
            D->hh = hs / 2;
            D->reductions++;
            steps++;  /* a failed try counts towards the chunk too: Python (and Ctrl-C) gets control back */
            continue;
        }
        for (int i = 0; i < n; ++i) {
            const double anew = (qk[i] - q[i] - hs * v[i]) * ib - ca * a[i];
            v[i] += hs * ((1.0 - gamma) * a[i] + gamma * anew);
            a[i] = anew;
        }
        memcpy(q, qk, sizeof(double) * (size_t)n);
        D->t = t + hs;
        D->step_no++;
        steps++;
        if (D->hh < D->h) D->hh = D->h < 2 * D->hh ? D->h : 2 * D->hh;
        const int rec = (D->step_no % D->save_every == 0) || D->t >= t_stop;
        double U = 0.0;
        /* f_n + D(q_n, v_n) for the next step, and with damping ∫ vᵀD dt by the trapezoidal rule: vᵀD summed
         * by the same pass when it is serial (band storage, or one thread), else by a pass of its own */
        const int fold = damped && (!S->sparse || S->nthr == 1);
        if (damped) S->vel = v;
        S->want_power = fold;
        S->power = 0.0;
        anc_eval_force(S, q, D->fq, rec ? &U : NULL);
        S->want_power = 0;
        if (damped) {
            const double p1 = fold ? S->power : anc_damping_power(S, q, v);
            D->e_diss += 0.5 * hs * (D->p_diss + p1);
            D->p_diss = p1;
            S->vel = D->vk;
        }
        if (rec) record(S, D, U);
    }
    return ANC_OK;
}
