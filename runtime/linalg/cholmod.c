/* ancfgen sparse factorisation: a thin interface to CHOLMOD (SuiteSparse) for the symmetric
 * positive definite iteration matrices of 2-D meshes (plates, triangle meshes).
 *
 * Hand-written (not generated). Built by runtime/linalg/cholmod.py through runtime.compile.load_module,
 * linked against the system's libcholmod (Debian: libsuitesparse-dev), and only when that is
 * present; without it the runtime uses SuperLU.
 *
 * One anc_chol per sparsity pattern: anc_chol_analyze does the symbolic analysis once (CHOLMOD's
 * choice among AMD and METIS/nested-dissection orderings, the elimination tree, the supernodes);
 * anc_chol_factor then factorises any matrix with that pattern (supernodal L Lᵀ, dense blocks by
 * the BLAS), reusing the analysis; anc_chol_solve solves with the last factors, reusing its
 * workspace. The matrix is given in compressed-column form with both triangles stored (the
 * runtime's pattern); CHOLMOD reads only the lower triangle (stype = −1).
 *
 * A matrix with a non-finite entry is refused before factorising (CHOLMOD would carry a NaN
 * through without failing a pivot). A factorisation is accepted only if the matrix is numerically
 * positive definite: CHOLMOD
 * reports a non-positive pivot as CHOLMOD_NOT_POSDEF, and a positive but tiny one (a singular,
 * under-constrained model in round-off) is caught by the pivot test of the band solvers,
 * min d_j ≤ pivot_tol · max d_j with d_j = L_jj² (CHOLMOD's rcond estimate is exactly
 * min L_jj² / max L_jj²). Either way the caller falls back to the pivoted LU, which handles
 * indefinite matrices and names the free coordinates of a singular model.
 *
 * anc_chol_factor_fn / anc_chol_solve_fn give the addresses of the same two functions, so the
 * native engine (runtime/engines/native/c/band.c) can call them from its Newton and time loops.
 *
 * Everything between BEGIN CDEF and END CDEF is also the cffi cdef.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cholmod.h>

/* BEGIN CDEF */
typedef struct {
    int n;                    /* rows = columns */
    const int32_t *colptr;    /* (n + 1) compressed columns, both triangles */
    const int32_t *rowind;    /* (nnz) row indices, sorted within each column */
    int ordering;             /* 0: CHOLMOD's default choice (AMD, METIS if AMD fills much); 1: AMD; 2: METIS */
    double pivot_tol;         /* min d_j ≤ pivot_tol · max d_j: singular */
    /* after anc_chol_analyze */
    double lnz, flops;        /* nonzeros of L and flops of one factorisation (CHOLMOD's estimate) */
    int ordering_used;        /* CHOLMOD_NATURAL 0, AMD 2, METIS 3, NESDIS 4, ... */
    /* after anc_chol_factor */
    double rcond;             /* min L_jj² / max L_jj² */
    int minor;                /* a failed factorisation: the column (original order) where it stopped */
    int64_t n_factor;         /* statistics */
    void *priv;
} anc_chol;

int anc_chol_analyze(anc_chol *C);
int anc_chol_factor(void *C, const double *values);
int anc_chol_solve(void *C, double *b);
void anc_chol_free(anc_chol *C);
uintptr_t anc_chol_factor_fn(void);
uintptr_t anc_chol_solve_fn(void);
/* END CDEF */

/* Status codes shared with runtime/engines/native/c/engine.h: 0 ok, 3 singular, 4 non-finite, 5 not positive definite,
 * 6 out of memory / CHOLMOD error. */
enum { CH_OK = 0, CH_SINGULAR = 3, CH_NONFINITE = 4, CH_INDEFINITE = 5, CH_ERROR = 6 };

typedef struct {
    cholmod_common c;
    cholmod_sparse A;         /* a header over the caller's arrays */
    cholmod_factor *L;
    cholmod_dense B, *X, *Y, *E;
} chol_priv;

static void quiet(int status, const char *file, int line, const char *msg)
{
    (void)status; (void)file; (void)line; (void)msg;  /* reported through the status codes */
}

int anc_chol_analyze(anc_chol *C)
{
    chol_priv *P = calloc(1, sizeof(chol_priv));
    if (!P) return CH_ERROR;
    C->priv = P;
    cholmod_start(&P->c);
    P->c.print = 0;
    P->c.error_handler = quiet;
    P->c.supernodal = CHOLMOD_AUTO;
    P->c.final_ll = 1;  /* keep L Lᵀ: the supernodal factor is that anyway, no conversion per solve */
    if (C->ordering == 1) {
        P->c.nmethods = 1;
        P->c.method[0].ordering = CHOLMOD_AMD;
    } else if (C->ordering == 2) {
        P->c.nmethods = 1;
        P->c.method[0].ordering = CHOLMOD_METIS;
    }
    cholmod_sparse *A = &P->A;
    const int n = C->n;
    A->nrow = A->ncol = (size_t)n;
    A->nzmax = (size_t)C->colptr[n];
    A->p = (void *)C->colptr;
    A->i = (void *)C->rowind;
    A->nz = NULL;
    A->x = NULL;
    A->z = NULL;
    A->stype = -1;
    A->itype = CHOLMOD_INT;
    A->xtype = CHOLMOD_PATTERN;
    A->dtype = CHOLMOD_DOUBLE;
    A->sorted = 1;
    A->packed = 1;
    P->L = cholmod_analyze(A, &P->c);
    if (!P->L || P->c.status < 0) return CH_ERROR;
    C->lnz = P->c.lnz;
    C->flops = P->c.fl;
    C->ordering_used = P->L->ordering;
    A->xtype = CHOLMOD_REAL;
    return CH_OK;
}

int anc_chol_factor(void *Cv, const double *values)
{
    anc_chol *C = Cv;
    chol_priv *P = C->priv;
    /* CHOLMOD propagates a NaN silently (no pivot test fails on it): check first, O(nnz(A)) */
    for (long i = 0; i < (long)C->colptr[C->n]; ++i)
        if (!(values[i] - values[i] == 0.0)) return CH_NONFINITE;
    P->A.x = (void *)values;
    C->minor = -1;
    cholmod_factorize(&P->A, P->L, &P->c);
    C->n_factor++;
    if (P->c.status == CHOLMOD_OUT_OF_MEMORY || P->c.status < 0) return CH_ERROR;
    int st = CH_OK;
    if (P->c.status == CHOLMOD_NOT_POSDEF || P->L->minor < P->L->n) {
        const int k = (int)P->L->minor;
        const int *perm = P->L->Perm;
        C->minor = (perm && k < C->n) ? perm[k] : k;
        st = CH_INDEFINITE;
    } else {
        C->rcond = cholmod_rcond(P->L, &P->c);
        if (!(C->rcond > C->pivot_tol)) st = CH_SINGULAR;  /* also a NaN rcond */
    }
    return st;
}

int anc_chol_solve(void *Cv, double *b)
{
    anc_chol *C = Cv;
    chol_priv *P = C->priv;
    cholmod_dense *B = &P->B;
    B->nrow = (size_t)C->n;
    B->ncol = 1;
    B->nzmax = (size_t)C->n;
    B->d = (size_t)C->n;
    B->x = b;
    B->z = NULL;
    B->xtype = CHOLMOD_REAL;
    B->dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, P->L, B, NULL, &P->X, NULL, &P->Y, &P->E, &P->c)) return CH_ERROR;
    memcpy(b, P->X->x, sizeof(double) * (size_t)C->n);
    return CH_OK;
}

void anc_chol_free(anc_chol *C)
{
    chol_priv *P = C->priv;
    if (!P) return;
    cholmod_free_factor(&P->L, &P->c);
    cholmod_free_dense(&P->X, &P->c);
    cholmod_free_dense(&P->Y, &P->c);
    cholmod_free_dense(&P->E, &P->c);
    cholmod_finish(&P->c);
    free(P);
    C->priv = NULL;
}

uintptr_t anc_chol_factor_fn(void) { return (uintptr_t)&anc_chol_factor; }
uintptr_t anc_chol_solve_fn(void) { return (uintptr_t)&anc_chol_solve; }
