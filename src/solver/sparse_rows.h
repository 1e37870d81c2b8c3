/* The numeric row solves of a simplicial L Lᵀ on up to 12 interleaved columns: internal to sparse.c and sparse_rows.c. */
#ifndef MT_SOLVER_SPARSE_ROWS_H
#define MT_SOLVER_SPARSE_ROWS_H

#include <stdint.h>

/* Doubles per row of sparse_factor_solve_rows's workspace: SPARSE_ROWS_MAX (12) columns, three 4-wide vectors. */
#define SPARSE_ROWS_STRIDE 12

/* A simplicial L as CHOLMOD keeps it (column j: p[j], nz[j] entries, its
 * diagonal first, then the rows below), seen through plain arrays so that
 * only sparse.c includes cholmod.h. */
typedef struct sparse_rows_csc {
    const int *p, *i, *nz;
    const double *x;
    uint32_t n;
} sparse_rows_csc_t;

/* The passes' own copy of L, built once per factorization: columns in
 * groups of up to SPARSE_ROWS_GROUP_MAX consecutive ones that share their
 * rows below the group (a fundamental supernode's chain), one index list
 * per group. Per group g (columns first[g]..first[g+1]-1, K of them), at
 * val + vp[g]: for each column t, the reciprocal of its diagonal and its
 * entries for the group's later columns; then, for each shared row
 * idx[ip[g] + r], the K columns' entries side by side. The shared rows
 * are kept as byte offsets of a one-vector row (row × 32), so that a row
 * of W vectors is at W × idx: one scaled address, no shift per entry
 * (2 of the backward pass's 9.5 instructions an entry). */
#define SPARSE_ROWS_GROUP_MAX 8
typedef struct sparse_rows_l {
    uint32_t n, ngroups;
    uint32_t *first, *ip, *vp, *idx;
    double *val;
} sparse_rows_l_t;

/* Builds R from L (freeing what R held): 0, or -1 out of memory (R empty). */
int sparse_rows_build(const sparse_rows_csc_t *L, sparse_rows_l_t *R);
void sparse_rows_free(sparse_rows_l_t *R);

/* X = A⁻¹ B for 1 to SPARSE_ROWS_MAX columns, column-major in and out:
 * B into `rows` (n × SPARSE_ROWS_STRIDE doubles, 64-byte aligned) in the
 * fill-reducing order (slot: each row of A's position), the two triangular
 * passes, back out to x. */
void sparse_rows_solve(const sparse_rows_l_t *L, const uint32_t *slot, double *rows, const double *b, double *x,
                       uint32_t nrhs);

#endif
