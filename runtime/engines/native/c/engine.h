/* ancfgen native engine: the static Newton loop and the generalized-α time loop in C.
 *
 * engine.h (this file: the data the loops share, the cffi cdef), assembly.c (element kernels,
 * gathers and scatters), band.c (band storage: M·x, LU, LDLᵀ, the frontal assembly, and the
 * dispatch to the sparse factorisation of runtime/linalg/cholmod.c), loops.c (statics, dynamics,
 * co-rotation); context.py compiles them as one translation unit, in that order.
 *
 * Hand-written (not generated). Built with runtime.kernels.compile.load_module from runtime/engines/native/context.py
 * (flags -O2 … -std=c99 -Wall -Werror, plus -O3 for this file). The Python versions in
 * runtime/solvers/ are the shared loops; this file implements the
 * same equations, predictor and convergence tests, with every per-iteration step (gather,
 * element kernels, scatter, band assembly, band factorisation, substitution, vector updates,
 * energies) done here. Status codes: ANC_OK, ANC_CHUNK (call again), ANC_NOCONV, ANC_SINGULAR
 * (S->bad: band columns of the tiny pivots), ANC_NONFINITE, ANC_INDEFINITE (sparse storage only).
 *
 * Element kernels are called through function pointers handed over as uintptr_t (from
 * ffi_el.addressof(lib_el, symbol)); each element set has its dof map, reference measures e0,
 * parameters, band positions and work buffers; kernels are called on S->block elements at a
 * time, so the element buffers stay in L1 whatever n is.
 *
 * Storage. The reduced (free-coordinate) matrix is assembled in LAPACK band storage for dgbtrf:
 * column-major, ldab = 2 kl + ku + 1 rows, entry A(i, j) at ab[kl + ku + i − j + j·ldab]; the
 * first kl rows hold the fill-in of the LU. Band row i is free coordinate bandg[i] (the
 * pattern's ordering). Element matrices are scattered with the pattern's precomputed positions
 * (one per entry; dropped entries point at the dummy slot ab[ldab·nf]). The mass matrix
 * (system.M_data, same storage) is also kept by its non-empty diagonals for the products M·x.
 *
 * Factorisation. The iteration matrices are symmetric (cK·K + cM·M, K a Hessian), so when
 * kl = ku (S->use_ldl) they are first factorised as L D Lᵀ without pivoting (ldl_step), into a
 * separate compact band lb of kl + 1 rows, ab left intact; that succeeds exactly when the
 * matrix is numerically positive definite (every d_j > 0 and above the pivot test below), the
 * normal case of a time step and of a stable equilibrium. Otherwise (an indefinite tangent
 * past a limit point, a singular model) the pivoted LU factorises ab:
 *
 * Banded LU (eliminate / factor_impl): right-looking Gaussian elimination with partial (row)
 * pivoting, the algorithm of LAPACK's unblocked dgbtf2. For column j the pivot is the entry of
 * largest magnitude among rows j … j + kl; rows are swapped across columns j … ju (ju = the last
 * column the U factor can reach so far, ≤ j + kl + ku); the multipliers overwrite the
 * sub-diagonal part of column j (L has unit diagonal and kl sub-diagonals) and the rank-1
 * update touches columns j + 1 … ju, rows j + 1 … j + kl (contiguous in memory). U gets
 * kl + ku super-diagonals. An exactly zero pivot column is skipped (as dgbtf2 does). Afterwards
 * every |U_jj| is compared with PIVOT_TOL · max |U_jj| (the test of runtime/linalg/linsolve.py) and
 * 1/U_jj is stored for the substitutions. solve_impl is dgbtrs without transposition: row swaps
 * with forward elimination by L, then column-oriented back substitution with U. Cost:
 * factorisation ≈ 2 nf kl (kl + ku) flops, substitution ≈ 2 nf (2 kl + ku); LDLᵀ ≈ nf kl² and
 * 4 nf kl, and its substitutions stream 8 numbers per column instead of 22 (planar beam). The
 * routines are instantiated with compile-time bandwidths for kl = ku = 7 (planar beam) and 11
 * (spatial cable) and generically otherwise.
 *
 * Sparse storage (2-D meshes, S->sparse). Patterns wider than a band (plates, triangle meshes)
 * are assembled into compressed columns with both triangles (runtime/linalg/linsolve.py; positions as
 * for the band, kl = ku = 0), and factorised and solved through two function pointers, CHOLMOD's
 * supernodal Cholesky with a symbolic analysis done once per pattern (runtime/linalg/cholmod.c). A
 * matrix it refuses (ANC_INDEFINITE: not positive definite; ANC_SINGULAR: a tiny pivot) stops a
 * static Newton solve (the solver continues it with the pivoted LU of runtime/linalg/linsolve.py) and
 * fails a time step's iteration (the step is reduced, which adds mass to the iteration matrix).
 *
 * In the Newton loops the assembly is interleaved with the factorisation (tangent_ldl_impl,
 * tangent_lu_impl, a frontal pass): element blocks are assembled in order of their first band
 * row just before the elimination reaches them, so the working set is a window of ~kl + ku
 * columns and the cost per element stays flat when the band outgrows the caches.
 *
 * Everything between BEGIN CDEF and END CDEF is also the cffi cdef (context.py extracts it), so
 * it may contain only typedefs and prototypes.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

/* BEGIN CDEF */
typedef struct {
    int nel, ndof, nmeas, npar;
    const int32_t *dof;   /* (nel, ndof): global coordinate of each local coordinate */
    const int32_t *pos;   /* (nel, ndof, ndof): band position of each element-matrix entry */
    int32_t *lpos;        /* (nel, ndof, ndof): position in lb of each entry on or below the diagonal
                             (band row ≥ band column), others at the dummy slot lb[ldl·nf] (anc_prepare) */
    const double *e0;     /* (nel, nmeas) reference measures */
    const double *par;    /* (nel, npar) parameters */
    double *qe, *fe;      /* (nel, ndof) work: gathered coordinates, element forces */
    double *Ke;           /* (block, ndof, ndof) work: element matrices of one block */
    double *We;           /* (nel) work: element energies */
    double *e0b, *parb;   /* (block, nmeas), (block, npar) work: rows of a permuted block */
    const int32_t *order; /* (nel) processing order (ascending emin), or NULL: 0, 1, 2, … */
    const int32_t *emin;  /* (nel) first band row of each element, processing order (−1: none) */
    const int32_t *emax;  /* (nel) last band row of each element, processing order (−1: none) */
    uintptr_t force, jacobian, energy;  /* kernel addresses */
    /* compressed columns only: elements in colour order (order), colour c = order[cstart[c] …
     * cstart[c + 1]); no two elements of a colour share a coordinate, so the blocks of one colour
     * are evaluated and scattered by S->nthr threads at once (anc_colour; ncol 0: serial) */
    int ncol;
    const int32_t *cstart;
    double *Wblk;         /* (nel / block + 1) work: block energies of a coloured pass */
    /* physical damping (runtime/system/damping.py; context.py: _damping), all 0 / NULL: not damped */
    uintptr_t damping, damping_jac;  /* Kelvin–Voigt kernel addresses (0: the set has no material damping) */
    int nterms;
    const double *alpha;  /* (nel, nterms) α per element and energy term */
    const double *Cr;     /* (nel, ndof, ndof) Rayleigh α_M M_e + β_K K_e(q0), or NULL */
    double *ve, *De, *Pe; /* (block, ndof), (block, ndof), (block) work: velocities, damping force, Ψ */
    double *Dqe, *Dve;    /* (block, ndof, ndof) work: ∂D/∂q, ∂D/∂v of a block */
    double *alphab;       /* (block, nterms) work: rows of α of a permuted block */
} anc_set;

typedef struct {
    int n;                /* all coordinates */
    int nf;               /* free coordinates (band order) */
    int kl, ku, ldab;
    int nsets;
    int block;            /* elements per Jacobian kernel call (keeps Ke in cache) */
    int nthr;             /* threads for the coloured element passes; every set's work buffers
                             (qe, fe, Ke, We, e0b, parb) hold nthr blocks, one per thread */
    anc_set *sets;
    const int32_t *bandg; /* (nf) global coordinate of band row i (32-bit: half the index traffic) */
    const double *Mb;     /* mass matrix in band storage (system.M_data) */
    const double *F;      /* (n) external dead loads F_ext */
    const double *Qg;     /* (n) gravity loads Q_gravity */
    double *ab;           /* (ldab nf + 1) iteration matrix / its LU */
    int32_t *ipiv;        /* (nf) pivot rows */
    double *f;            /* (n) work: internal forces */
    double *rb, *yb;      /* (nf) work in band order */
    double *Mdia;         /* (kl + ku + 1, nf) M by diagonals (anc_prepare) */
    double *xpad;         /* (kl + nf + ku) zero-padded operand of anc_mass_matvec ... */
    double *xb;           /* ... = xpad + kl (set by anc_prepare) */
    double *dinv;         /* (nf) 1 / U_jj after anc_factor */
    double pivot_tol;
    int fact_valid;       /* ab (LU) or lb (LDLᵀ) holds the factors of the iteration matrix for step fact_h */
    double fact_h;
    int32_t *kpos;        /* (nsets) work of anc_tangent_factor */
    int n_bad;            /* after a singular factorisation: number of bad pivots */
    int32_t bad[8];       /* ... and the first of them (band columns) */
    /* co-rotated iteration matrix (policy 2; context.py builds the tables) */
    int rot_m;            /* 2 (planar) or 3 */
    int rot_nnode;        /* nodes that carry a rotation (those with an r_x) */
    int rot_npair;        /* nodal vectors (all m components free) rotated with their node */
    const int64_t *rot_src;   /* (rot_nnode, 2) planar: global coordinates of each node's r_x;
                                 (rot_nnode, 6) spatial: r_x, then r_y (−1: the node has none) */
    const int32_t *rot_pair;  /* (rot_npair, m): band rows of the vector's m components */
    const int32_t *rot_node;  /* (rot_npair): the node (row of rot_src) whose rotation applies */
    double *rot_ref;      /* (rot_nnode, 2 or 6) work: the slopes of each node at the factorisation */
    double *rot_cs;       /* work: planar (rot_nnode, 2) cos, sin; spatial (rot_nnode, 9) R by rows,
                             each node's rotation since the factorisation */
    /* symmetric positive definite iteration matrices: LDLᵀ (context.py sets use_ldl when kl = ku) */
    int use_ldl;          /* factorise by LDLᵀ (no pivoting) first, by the pivoted LU only if that fails */
    int fact_kind;        /* what the last successful factorisation left: 0 LU in ab, 1 LDLᵀ in lb */
    int ldl;              /* rows of lb: kl + 1 */
    double *lb;           /* (ldl nf + 1) LDLᵀ factor by columns: lb[j ldl] = 1/d_j, lb[r + j ldl] = L(j + r, j) */
    double *Ml;           /* (ldl nf) M in the layout of lb: Ml[r + j ldl] = M(j + r, j) (anc_prepare) */
    int64_t n_ldlt, n_lu; /* statistics: factorisations done by LDLᵀ, by the LU */
    int nmd;              /* diagonals of M that are not identically zero ... */
    int32_t *mdr;         /* ... (kl + ku + 1): their offsets r (M(i, i − kl + r)), Mdia rows 0 … nmd − 1 */
    int mrep;             /* Mdia stores one coefficient per mrep consecutive rows (1, 2 or 3: M = M_FEM ⊗ I) */
    double *pc, *ac, *rc; /* (nf) work of anc_dyn_run: the parts of the residual fixed within a step */
    /* compressed columns (2-D meshes: sparse ≠ 0, kl = ku = 0): ab holds the matrix by columns, both
     * triangles (runtime/linalg/linsolve.py), M likewise in Mb; factorised and solved through sp_factor /
     * sp_solve on the context sp_ctx (CHOLMOD: runtime/linalg/cholmod.c) */
    int sparse;
    int64_t size;         /* entries of ab before its dummy slot */
    const int32_t *colptr, *rowind;  /* (nf + 1), (size) */
    uintptr_t sp_ctx, sp_factor, sp_solve;
    /* physical damping: with vel (n velocities) set, the force passes add D(q, vel) to f and the tangent
     * passes add cK (∂D/∂q + cv ∂D/∂v) to the matrix (cv = γ/(βh) in a time step); NULL: no damping */
    const double *vel;
    double cv;
    int damped;           /* the system has damping (context.py); the time loop then sets vel */
    int want_power;       /* a serial force pass also sums vᵀD into power (the time loop, after a step) */
    double power;
} anc_sys;

typedef struct {
    /* time and step control */
    double t, t_end, h, hh, min_step;
    double am, af, gamma, beta, atol, rtol;
    int max_iter, full, save_every, policy;
    double theta_max;     /* policies 1, 2: refresh when the contraction ‖Δq_k‖/‖Δq_k−1‖ exceeds it */
    int k_refresh;        /* policies 1, 2: refresh from this iteration of a step on */
    int rot_from;         /* policy 2: co-rotate from this iteration of a step on, ... */
    double theta_rot2;    /* ... and from the 2nd once a plain 2nd iteration contracted by more than this */
    int rot2;             /* policy 2 state: co-rotate from the 2nd iteration (0 at the start of a run) */
    /* cumulative statistics */
    int64_t step_no, iters, facts, reductions;
    /* stop this call after max_steps steps (chunking for output files and progress) */
    int64_t max_steps;
    /* state (n): q, v, a and f(q); work (n): qk, fk */
    double *q, *v, *a, *fq, *qk, *fk;
    /* recording */
    int n_out;
    const int64_t *out_idx;
    int rec_cap, n_rec;
    double *rec_t, *rec_o, *rec_T, *rec_U, *rec_V;
    /* on failure: the step that failed */
    double fail_t, fail_h;
    /* physical damping (S->damped): v_k of the iteration (n), the dissipated energy ∫ vᵀD dt so far,
     * the power vᵀD at the last accepted state, and its record per saved state */
    double *vk;
    double e_diss, p_diss;
    double *rec_Wd;
} anc_dyn;

int anc_eval_force(anc_sys *S, const double *q, double *f, double *U);
int anc_eval_tangent(anc_sys *S, const double *q, double *f, double cK, double cM);
int anc_factor(anc_sys *S);
int anc_tangent_factor(anc_sys *S, const double *q, double *f, double cK, double cM);
void anc_solve(anc_sys *S, double *b);
void anc_prepare(anc_sys *S);
void anc_mass_matvec(const anc_sys *S, double *y);
int anc_static_newton(anc_sys *S, double *q, double lam, double atol, double rtol, int max_iter,
                      int criterion, double rtol_residual, double *hist_inc, double *hist_res,
                      int *n_iter, double theta);
int anc_dyn_init(anc_sys *S, anc_dyn *D, int record);
int anc_dyn_run(anc_sys *S, anc_dyn *D);
double anc_damping_power(anc_sys *S, const double *q, const double *v);
int anc_colour(const int32_t *dof, int nel, int ndof, int n, int32_t *order, int32_t *cstart);
int anc_max_threads(void);
/* END CDEF */

enum { ANC_OK = 0, ANC_CHUNK = 1, ANC_NOCONV = 2, ANC_SINGULAR = 3, ANC_NONFINITE = 4, ANC_INDEFINITE = 5 };

typedef int (*anc_sp_factor_fn)(void *, const double *);
typedef int (*anc_sp_solve_fn)(void *, double *);

typedef void (*anc_force_fn)(int, const double *, const double *, const double *, double *);
typedef void (*anc_jac_fn)(int, const double *, const double *, const double *, double *, double *);
typedef void (*anc_energy_fn)(int, const double *, const double *, const double *, double *);
typedef void (*anc_damp_fn)(int, const double *, const double *, const double *, const double *, const double *,
                            double *, double *);
typedef void (*anc_damp_jac_fn)(int, const double *, const double *, const double *, const double *, const double *,
                                double *, double *, double *);

static int imin(int a, int b) { return a < b ? a : b; }
static int imax(int a, int b) { return a > b ? a : b; }

#if defined(__GNUC__)
#define ANC_INLINE static inline __attribute__((always_inline))
#else
#define ANC_INLINE static inline
#endif
