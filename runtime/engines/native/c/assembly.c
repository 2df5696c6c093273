/* ancfgen native engine, part 2 of 4 (see engine.h): element sets — kernels on blocks of
 * elements, gathers, scatters into the iteration matrix. */

/* ------------------------------------------------------------------ element sets */

/* Threads available to the coloured passes (OMP_NUM_THREADS; 1 without OpenMP). */
int anc_max_threads(void)
{
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

/* Greedy colouring of one set's elements: no two elements of a colour share a coordinate (dof,
 * nel × ndof, coordinates < n). Writes the elements in colour order and the colour starts
 * (cstart, up to 65 entries); returns the number of colours, or −1 if more than 64 are needed
 * (then the set is evaluated serially). A structured quadrilateral mesh needs 4. */
int anc_colour(const int32_t *dof, int nel, int ndof, int n, int32_t *order, int32_t *cstart)
{
    uint64_t *used = calloc((size_t)n, sizeof(uint64_t));
    int8_t *col = malloc((size_t)(nel > 0 ? nel : 1));
    if (!used || !col) { free(used); free(col); return -1; }
    int ncol = 0, count[64] = {0};
    for (int e = 0; e < nel && ncol >= 0; ++e) {
        uint64_t taken = 0;
        for (int i = 0; i < ndof; ++i) taken |= used[dof[(long)e * ndof + i]];
        if (taken == ~(uint64_t)0) { ncol = -1; break; }
        int c = 0;
        while (taken >> c & 1) ++c;
        col[e] = (int8_t)c;
        count[c]++;
        if (c + 1 > ncol) ncol = c + 1;
        for (int i = 0; i < ndof; ++i) used[dof[(long)e * ndof + i]] |= (uint64_t)1 << c;
    }
    if (ncol >= 0) {
        cstart[0] = 0;
        for (int c = 0; c < ncol; ++c) cstart[c + 1] = cstart[c] + count[c];
        int pos[64];
        for (int c = 0; c < ncol; ++c) pos[c] = cstart[c];
        for (int e = 0; e < nel; ++e) order[pos[col[e]]++] = e;
    }
    free(used);
    free(col);
    return ncol;
}

/* Gather the coordinates (and, for a permuted order, the rows of e0 and par) of elements k0 … k1 − 1
 * (processing order) into thread tid's work buffers; the kernels' e0 and par pointers. */
static void gather_block(const anc_set *s, int k0, int k1, int tid, int block, const double *q, double **e0p,
                         double **parp)
{
    const int nd = s->ndof, nb = k1 - k0;
    double *restrict qe = s->qe + (long)tid * block * nd;
    const int32_t *order = s->order;
    if (order) {
        double *e0b = s->e0b + (long)tid * block * s->nmeas, *parb = s->parb + (long)tid * block * s->npar;
        for (int b = 0; b < nb; ++b) {
            const long e = order[k0 + b];
            for (int i = 0; i < nd; ++i) qe[(long)b * nd + i] = q[s->dof[e * nd + i]];
            memcpy(e0b + (long)b * s->nmeas, s->e0 + e * s->nmeas, sizeof(double) * (size_t)s->nmeas);
            memcpy(parb + (long)b * s->npar, s->par + e * s->npar, sizeof(double) * (size_t)s->npar);
        }
        *e0p = e0b;
        *parp = parb;
    } else {
        const int32_t *restrict dof = s->dof + (long)k0 * nd;
        for (long k = 0; k < (long)nb * nd; ++k) qe[k] = q[dof[k]];
        *e0p = (double *)(s->e0 + (long)k0 * s->nmeas);
        *parp = (double *)(s->par + (long)k0 * s->npar);
    }
}

/* Physical damping of elements k0 … k1 − 1 (processing order) of set s, whose coordinates qe and reference
 * rows e0p, parp are gathered: their velocities from S->vel, the Kelvin–Voigt kernel (if the set has one) and
 * the Rayleigh blocks Cr_e. fe += D_e; with Kw (the block's element matrices), also
 * Kw += ∂D/∂q + S->cv ∂D/∂v (∂D/∂v = the Kelvin–Voigt one + Cr_e). Returns Σ_e v_eᵀ D_e (the dissipated power). */
static double damping_block(anc_sys *S, const anc_set *s, int k0, int k1, int tid, const double *qe,
                            const double *e0p, const double *parp, double *fe, double *Kw)
{
    const int nd = s->ndof, nd2 = nd * nd, nb = k1 - k0, B = S->block;
    double *restrict ve = s->ve + (long)tid * B * nd, *restrict De = s->De + (long)tid * B * nd;
    const int32_t *order = s->order;
    const double *alp = s->alpha ? s->alpha + (long)k0 * s->nterms : NULL;
    for (int b = 0; b < nb; ++b) {
        const long e = order ? order[k0 + b] : k0 + b;
        const int32_t *restrict dof = s->dof + e * nd;
        for (int i = 0; i < nd; ++i) ve[(long)b * nd + i] = S->vel[dof[i]];
    }
    if (order && s->alpha) {  /* a permuted block: its rows of α */
        double *ab = s->alphab + (long)tid * B * s->nterms;
        for (int b = 0; b < nb; ++b)
            memcpy(ab + (long)b * s->nterms, s->alpha + (long)order[k0 + b] * s->nterms, sizeof(double) * (size_t)s->nterms);
        alp = ab;
    }
    if (s->damping) {
        if (Kw) {
            double *Dq = s->Dqe + (long)tid * B * nd2, *Dv = s->Dve + (long)tid * B * nd2;
            ((anc_damp_jac_fn)s->damping_jac)(nb, qe, ve, e0p, parp, alp, De, Dq, Dv);
            const double cv = S->cv;
            for (long k = 0; k < (long)nb * nd2; ++k) Kw[k] += Dq[k] + cv * Dv[k];
        } else {
            ((anc_damp_fn)s->damping)(nb, qe, ve, e0p, parp, alp, De, s->Pe + (long)tid * B);
        }
    } else {
        memset(De, 0, sizeof(double) * (size_t)nb * (size_t)nd);
    }
    if (s->Cr) {
        for (int b = 0; b < nb; ++b) {
            const long e = order ? order[k0 + b] : k0 + b;
            const double *restrict C = s->Cr + e * nd2, *restrict vb = ve + (long)b * nd;
            double *restrict db = De + (long)b * nd;
            for (int i = 0; i < nd; ++i) {
                double acc = 0.0;
                for (int j = 0; j < nd; ++j) acc += C[(long)i * nd + j] * vb[j];
                db[i] += acc;
            }
            if (Kw) {
                double *restrict Kb = Kw + (long)b * nd2;
                for (int k = 0; k < nd2; ++k) Kb[k] += S->cv * C[k];
            }
        }
    }
    double P = 0.0;
    for (long k = 0; k < (long)nb * nd; ++k) {
        fe[k] += De[k];
        P += ve[k] * De[k];
    }
    return P;
}

static int set_damped(const anc_sys *S, const anc_set *s) { return S->vel && (s->damping || s->Cr); }

/* Elements k0 … k1 − 1 of set s: f += their forces; returns their strain energy if U ≠ 0. */
static double force_block(anc_sys *S, const anc_set *s, int k0, int k1, int tid, const double *q, double *f, int U)
{
    const int nd = s->ndof, nb = k1 - k0;
    double *e0p, *parp;
    gather_block(s, k0, k1, tid, S->block, q, &e0p, &parp);
    double *qe = s->qe + (long)tid * S->block * nd, *restrict fe = s->fe + (long)tid * S->block * nd;
    ((anc_force_fn)s->force)(nb, qe, e0p, parp, fe);
    if (set_damped(S, s)) {
        const double P = damping_block(S, s, k0, k1, tid, qe, e0p, parp, fe, NULL);
        if (S->want_power) S->power += P;  /* serial passes only (the time loop checks) */
    }
    for (int b = 0; b < nb; ++b) {
        const long e = s->order ? s->order[k0 + b] : k0 + b;
        const int32_t *restrict dof = s->dof + e * nd;
        for (int i = 0; i < nd; ++i) f[dof[i]] += fe[(long)b * nd + i];
    }
    double W = 0.0;
    if (U) {
        double *We = s->We + (long)tid * S->block;
        ((anc_energy_fn)s->energy)(nb, qe, e0p, parp, We);
        for (int e = 0; e < nb; ++e) W += We[e];
    }
    return W;
}

/* Elements k0 … k1 − 1 (in the set's processing order) of set s at q: Jacobian kernel on the
 * block, f += element forces, ab += cK · element matrices (through the band positions pos), or
 * (lower ≠ 0) lb += cK · their entries on and below the diagonal (through lpos). */
static void jac_block(anc_sys *S, const anc_set *s, int k0, int k1, const double *q, double *f, double cK,
                      int lower, int tid)
{
    const int nd = s->ndof, nd2 = s->ndof * s->ndof, nb = k1 - k0;
    double *restrict ab = lower ? S->lb : S->ab;
    const int32_t *const positions = lower ? s->lpos : s->pos;
    double *e0p, *parp;
    gather_block(s, k0, k1, tid, S->block, q, &e0p, &parp);
    double *qe = s->qe + (long)tid * S->block * nd, *fe = s->fe + (long)tid * S->block * nd;
    double *Kw = s->Ke + (long)tid * S->block * nd2;
    ((anc_jac_fn)s->jacobian)(nb, qe, e0p, parp, fe, Kw);
    if (set_damped(S, s)) damping_block(S, s, k0, k1, tid, qe, e0p, parp, fe, Kw);
    const double *restrict Ke = Kw;
    const int32_t *order = s->order;
    for (int b = 0; b < nb; ++b) {
        const long e = order ? order[k0 + b] : k0 + b;
        const int32_t *restrict dof = s->dof + e * nd;
        const int32_t *restrict pos = positions + e * nd2;
        const double *restrict fb = fe + (long)b * nd, *restrict Kb = Ke + (long)b * nd2;
        for (int i = 0; i < nd; ++i) f[dof[i]] += fb[i];
        if (cK == 1.0)
            for (int k = 0; k < nd2; ++k) ab[pos[k]] += Kb[k];
        else
            for (int k = 0; k < nd2; ++k) ab[pos[k]] += cK * Kb[k];
    }
}

/* The element passes over one set: block by block, or (a coloured set) colour by colour with the
 * blocks of a colour shared among S->nthr threads (they touch disjoint coordinates, and the block
 * energies are summed in block order, so the result is the same whatever the number of threads). kind 0: forces (+ energy if U),
 * 1: forces and cK · element matrices into ab. Returns the energy. */
static double set_pass(anc_sys *S, const anc_set *s, int kind, const double *q, double *f, double cK, int U)
{
    const int B = S->block;
    double W = 0.0;
    if (s->ncol <= 0) {
        for (int k0 = 0; k0 < s->nel; k0 += B) {
            const int k1 = imin(s->nel, k0 + B);
            if (kind == 0) W += force_block(S, s, k0, k1, 0, q, f, U);
            else jac_block(S, s, k0, k1, q, f, cK, 0, 0);
        }
        return W;
    }
    for (int c = 0; c < s->ncol; ++c) {
        const int a = s->cstart[c], nblk = (s->cstart[c + 1] - a + B - 1) / B, end = s->cstart[c + 1];
        double *Wb = s->Wblk;  /* energies by block, summed in block order: the same bits for any thread count */
#ifdef _OPENMP
#pragma omp parallel for schedule(static) num_threads(S->nthr)
#endif
        for (int ib = 0; ib < nblk; ++ib) {
#ifdef _OPENMP
            const int tid = omp_get_thread_num();
#else
            const int tid = 0;
#endif
            const int k0 = a + ib * B, k1 = imin(end, k0 + B);
            if (kind == 0) Wb[ib] = force_block(S, s, k0, k1, tid, q, f, U);
            else jac_block(S, s, k0, k1, q, f, cK, 0, tid);
        }
        if (kind == 0 && U)
            for (int ib = 0; ib < nblk; ++ib) W += Wb[ib];
    }
    return W;
}

/* f = ∂U/∂q over all n coordinates; U (if not NULL) = strain energy. Returns 0. The elements go
 * through the kernels S->block at a time, gathered into and scattered from the first rows of
 * qe, fe, so those stay in L1 and the pass streams only q, f and the element tables. */
int anc_eval_force(anc_sys *S, const double *q, double *f, double *U)
{
    memset(f, 0, sizeof(double) * (size_t)S->n);
    double W = 0.0;
    for (int si = 0; si < S->nsets; ++si) W += set_pass(S, &S->sets[si], 0, q, f, 0.0, U != NULL);
    if (U) *U = W;
    return 0;
}

/* Columns c0 … c1 − 1 of ab ← cM · M, or (lower ≠ 0) of lb ← cM · M's lower band (cM = 0: zero). */
static void init_columns(anc_sys *S, int lower, int c0, int c1, double cM)
{
    if (c1 <= c0) return;
    const long ld = lower ? S->ldl : S->ldab, a = (long)c0 * ld, b = (long)c1 * ld;
    double *restrict dst = lower ? S->lb : S->ab;
    const double *restrict src = lower ? S->Ml : S->Mb;
    if (cM != 0.0)
        for (long k = a; k < b; ++k) dst[k] = cM * src[k];
    else
        memset(dst + a, 0, sizeof(double) * (size_t)(b - a));
}

/* f(q) and ab = cK·K(q) + cM·M (reduced, band storage), unfactorised (anc_tangent_factor does
 * the same interleaved with the factorisation). */
int anc_eval_tangent(anc_sys *S, const double *q, double *f, double cK, double cM)
{
    if (S->sparse) {
        for (int64_t k = 0; k < S->size; ++k) S->ab[k] = cM * S->Mb[k];
        S->ab[S->size] = 0.0;  /* dummy slot */
    } else {
        init_columns(S, 0, 0, S->nf, cM);
        S->ab[(long)S->ldab * S->nf] = 0.0;  /* dummy slot */
    }
    memset(f, 0, sizeof(double) * (size_t)S->n);
    for (int si = 0; si < S->nsets; ++si) set_pass(S, &S->sets[si], 1, q, f, cK, 0);
    S->fact_valid = 0;
    return 0;
}

/* Σ vᵀ D(q, v) over the damped sets (serially): the power the physical damping dissipates. */
double anc_damping_power(anc_sys *S, const double *q, const double *v)
{
    const double *saved = S->vel;
    S->vel = v;
    double P = 0.0;
    for (int si = 0; si < S->nsets; ++si) {
        const anc_set *s = &S->sets[si];
        if (!set_damped(S, s)) continue;
        for (int k0 = 0; k0 < s->nel; k0 += S->block) {
            const int k1 = imin(s->nel, k0 + S->block), nd = s->ndof;
            double *e0p, *parp;
            gather_block(s, k0, k1, 0, S->block, q, &e0p, &parp);
            double *fe = s->fe;
            memset(fe, 0, sizeof(double) * (size_t)(k1 - k0) * (size_t)nd);
            P += damping_block(S, s, k0, k1, 0, s->qe, e0p, parp, fe, NULL);
        }
    }
    S->vel = saved;
    return P;
}
