/* Sparse symmetric positive definite systems: the only module that touches CHOLMOD (SuiteSparse). */
#ifndef MT_SOLVER_SPARSE_H
#define MT_SOLVER_SPARSE_H

#include "core/error.h"

#include <stddef.h>
#include <stdint.h>

/* Ownership and threads: a sparse_ctx_t wraps one cholmod_common and is used
 * by one thread at a time (each ROI solver owns its own context, so ROIs can
 * be bound and solved in parallel). Factors belong to the context that made
 * them. Nothing here allocates after the first solve of a given width: the
 * workspaces of cholmod_solve2 are kept in the factor (STYLE: CHOLMOD demos). */

typedef struct sparse_ctx sparse_ctx_t;
typedef struct sparse_factor sparse_factor_t;

/* A symmetric matrix given by the triplets of its LOWER triangle (row >= col);
 * duplicates are summed. Grows by doubling; the caller owns the arrays. */
typedef struct sparse_triplets {
    uint32_t n; /* matrix is n×n */
    size_t count, capacity;
    uint32_t *row, *col;
    double *val;
} sparse_triplets_t;

int sparse_triplets_init(sparse_triplets_t *t, uint32_t n, size_t capacity_hint);
/* Adds value v at (i, j); entries with i < j are mirrored to (j, i). Returns 0,
 * MT_ERR_RANGE (index >= n) or MT_ERR_NOMEM. */
int sparse_triplets_add(sparse_triplets_t *t, uint32_t i, uint32_t j, double v);
void sparse_triplets_free(sparse_triplets_t *t);

int sparse_ctx_create(sparse_ctx_t **out, mt_diag_t *d);
void sparse_ctx_destroy(sparse_ctx_t **ctx);

/* Analyze (fill-reducing ordering, supernodal when CHOLMOD chooses it) and
 * factorize A = L Lᵀ. Returns 0, MT_ERR_RANGE / MT_ERR_INVALID (not positive
 * definite: `d` names the column where it failed), MT_ERR_NOMEM, or another
 * code with every CHOLMOD status mapped to a message. */
int sparse_factor_create(sparse_ctx_t *ctx, const sparse_triplets_t *lower, sparse_factor_t **out,
                         mt_diag_t *d);
/* Re-factorizes with new values on the same pattern (no new analysis). */
int sparse_factor_update_values(sparse_ctx_t *ctx, sparse_factor_t *f,
                                const sparse_triplets_t *lower, mt_diag_t *d);
/* Solves A X = B for `nrhs` right-hand sides stored column-major (n×nrhs).
 * b and x may alias. Returns 0, MT_ERR_USAGE (no factor) or a mapped CHOLMOD error. */
int sparse_factor_solve(sparse_ctx_t *ctx, sparse_factor_t *f, const double *b, double *x,
                        uint32_t nrhs, mt_diag_t *d);
/* The same for 1 to SPARSE_ROWS_MAX columns (column-major in and out) with
 * both triangular solves in one pass over L for all columns (rows padded to
 * 4, 8 or 12); a simplicial LLᵀ factor only (else, or for a wider B, it is
 * sparse_factor_solve). Results equal sparse_factor_solve's to rounding.
 * No allocation. */
#define SPARSE_ROWS_MAX 12
int sparse_factor_solve_rows(sparse_ctx_t *ctx, sparse_factor_t *f, const double *b, double *x, uint32_t nrhs,
                             mt_diag_t *d);
uint32_t sparse_factor_size(const sparse_factor_t *f);   /* n */
size_t sparse_factor_nonzeros(const sparse_factor_t *f); /* nonzeros of L, for benchmarks */
void sparse_factor_destroy(sparse_ctx_t *ctx, sparse_factor_t **f);

/* --- Additions (issue 4): ordering control and factor statistics --- */

/* Fill-reducing ordering and factorization kind for the next analyses of
 * this context; zero = defaults (CHOLMOD's own choice: AMD, and METIS too
 * when AMD's fill is poor; supernodal when CHOLMOD judges it worth it). */
enum {
    SPARSE_ORDER_DEFAULT = 0,
    SPARSE_ORDER_AMD = 1,
    SPARSE_ORDER_METIS = 2,
    SPARSE_ORDER_NESDIS = 3, /* CHOLMOD's nested dissection (METIS + CAMD) */
    SPARSE_ORDER_COUNT
};
enum { SPARSE_KIND_AUTO = 0, SPARSE_KIND_SIMPLICIAL = 1, SPARSE_KIND_SUPERNODAL = 2 };
typedef struct sparse_options {
    uint32_t ordering; /* SPARSE_ORDER_* */
    uint32_t kind;     /* SPARSE_KIND_* */
    /* > 1: the matrix is made of block×block blocks (rows and columns
     * block*k .. block*k+block-1 belong to node k, e.g. the 3 coordinates of
     * a vertex) and n is a multiple of block: the fill-reducing ordering is
     * computed on the compressed node graph (about block² times less work)
     * and expanded. 0 or 1: the scalar graph. Default ordering with a block:
     * AMD on the node graph. */
    uint32_t block;
    /* Who computes a simplicial factor's values: SPARSE_NUMERIC_OWN (the
     * default: sparse_numeric.c, CHOLMOD's arithmetic to the bit without its
     * generality) or SPARSE_NUMERIC_CHOLMOD (cholmod_factorize), for tests
     * and benchmarks. A supernodal factor is always CHOLMOD's. */
    uint32_t numeric;
} sparse_options_t;
enum { SPARSE_NUMERIC_OWN = 0, SPARSE_NUMERIC_CHOLMOD = 1 };
/* Returns 0 or MT_ERR_INVALID (a field out of range, named in d). */
int sparse_ctx_set_options(sparse_ctx_t *ctx, const sparse_options_t *opt, mt_diag_t *d);

/* The lower triangle of a symmetric matrix in compressed sparse columns:
 * column j holds rows rowidx[colptr[j] .. colptr[j+1]-1], each >= j and
 * strictly ascending. The fast path for callers that assemble by columns
 * (no triplet sort); the caller keeps ownership, nothing is kept after the
 * call except a copy of the pattern. */
typedef struct sparse_csc {
    uint32_t n;
    const uint32_t *colptr; /* n+1 */
    const uint32_t *rowidx; /* colptr[n] */
    const double *val;      /* colptr[n] */
} sparse_csc_t;
/* As sparse_factor_create / sparse_factor_update_values, from a CSC. */
int sparse_factor_create_csc(sparse_ctx_t *ctx, const sparse_csc_t *lower, sparse_factor_t **out,
                             mt_diag_t *d);
int sparse_factor_update_csc(sparse_ctx_t *ctx, sparse_factor_t *f, const sparse_csc_t *lower,
                             mt_diag_t *d);

/* What the last analysis / factorization of `f` did, for benchmarks and for
 * callers that refuse near-singular systems. */
typedef struct sparse_factor_info {
    uint32_t n;
    size_t nonzeros;          /* nnz(L) as analysed (CHOLMOD's lnz) */
    double flops;             /* flop count of one factorization (CHOLMOD's fl) */
    int supernodal;           /* 1 supernodal LLᵀ, 0 simplicial */
    const char *ordering;     /* "amd", "metis", "nesdis", "given", "natural", ... */
    double rcond;             /* CHOLMOD's cheap estimate (min/max pivot of L); 0 if not factored */
    double seconds_convert;   /* input checks and conversion to CHOLMOD's matrix */
    double seconds_analyze;   /* last analysis (ordering + symbolic factorization) */
    double seconds_factorize; /* last numeric factorization */
    int analysis_reused;      /* 1: the symbolic analysis was a cached one (same pattern and options) */
} sparse_factor_info_t;
void sparse_factor_get_info(const sparse_factor_t *f, sparse_factor_info_t *out);

/* Factors created from a lower pattern already analysed with the same
 * options reuse the kept symbolic analysis (the last 32 patterns, 32 MB at
 * most, process-wide and thread-safe); the factor is the same bits. Clearing
 * makes the next analyses cold again (benchmarks that compare a bind with
 * another library's preprocess, tests). */
void sparse_analysis_cache_clear(void);

/* The BLAS that CHOLMOD's supernodal kernels call, as the dynamic linker
 * resolved it ("openblas", "reference", or "unknown"), for benchmark output. */
const char *sparse_blas_name(void);

#endif
