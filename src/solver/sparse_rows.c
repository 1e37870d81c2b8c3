/* The two triangular passes of sparse_factor_solve_rows over a simplicial L, on rows of interleaved columns. */
#include "solver/sparse_rows.h"

#include "solver/lanes4.h"

#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* The two triangular solves of a simplicial L Lᵀ = A(P, P) on up to 12
 * columns interleaved row by row: one pass over L per triangle for all
 * columns, where cholmod_solve2 goes over L once per 4 columns and
 * transposes its input and output on the way; over the passes' own copy
 * of L (sparse_rows.h), built from CHOLMOD's at each factorization.
 *
 * A row is one, two or three 4-wide vectors (GCC's vector extension): 3
 * columns padded to 4, 6 to 8, 12 as three, so that a row is 32, 64 or 96
 * bytes, aligned, and each update of a row is one to three vector
 * multiply-subtracts. Every column
 * sees the same operations in the same order as a scalar loop (no
 * contraction in C11 mode), so the bits do not depend on the vector width;
 * with target_clones the same source runs as AVX2 where the CPU has it and
 * as SSE2 pairs elsewhere (the build stays baseline x86-64). (Written as a
 * loop over a small array of scalars, GCC -O2 had mixed 2-wide and scalar
 * stores to the same rows and run at half the named scalars' speed.)
 * Measured at ROI 10k (165,757 entries in L, six columns, callgrind):
 * 7.9 million instructions a solve as named scalars through L->Perm, 5.5
 * million over CHOLMOD's L (4.5 the two passes, 1.0 the reordering in and
 * out); the passes over the grouped copy: 4.13 -> 3.33 million a frame
 * (docs/deformation.md "What a frame's iteration costs"). */
typedef double rows_vec_t __attribute__((vector_size(32)));

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define SPARSE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SPARSE_CLONES
#endif

/* Column groups (see sparse_rows.h): a group of K consecutive columns
 * j..j+K-1 in which column j+t's entries below the diagonal are
 * j+t+1..j+K-1 and then the group's shared rows S, in CHOLMOD's order.
 * The forward pass takes the K columns' triangle in order, then each row
 * of S once: one index, one load and one store of the row for K
 * multiply-subtracts, where column by column it was K of each. A row of S
 * sees the K columns' updates in column order with no other column between
 * them, so every row gets the same operations in the same order as column
 * by column, and the bits are the same. The backward pass cannot take the
 * group's columns together: column j+t's sum takes its triangle (the later
 * columns' final values) before its S, in CHOLMOD's order, and keeping
 * that order keeps the bits; it reads the shared index list and the
 * packed values (32-bit indices, no nz indirection, the reciprocal of the
 * diagonal stored: the same division, done once at the factorization). */
__attribute__((always_inline)) static inline void group_forward(const sparse_rows_l_t *L, uint32_t g,
                                                                rows_vec_t *restrict y, const int W, const int K)
{
    uint32_t j = L->first[g];
    const double *v = L->val + L->vp[g];
    rows_vec_t a[SPARSE_ROWS_GROUP_MAX][3];
#pragma GCC unroll 8
    for (int t = 0; t < K; t++) {
        double inv = *v++;
#pragma GCC unroll 3
        for (int w = 0; w < W; w++)
            y[(size_t)W * (j + t) + w] = a[t][w] = y[(size_t)W * (j + t) + w] * inv;
#pragma GCC unroll 8
        for (int u = t + 1; u < K; u++) {
            double l = *v++;
#pragma GCC unroll 3
            for (int w = 0; w < W; w++)
                y[(size_t)W * (j + u) + w] -= l * a[t][w];
        }
    }
    const uint32_t *s = L->idx + L->ip[g], m = L->ip[g + 1] - L->ip[g];
    for (uint32_t r = 0; r < m; r++, v += K) {
        rows_vec_t *yi = (rows_vec_t *)((char *)y + (size_t)W * s[r]);
        rows_vec_t acc[3];
#pragma GCC unroll 3
        for (int w = 0; w < W; w++)
            acc[w] = yi[w];
#pragma GCC unroll 8
        for (int t = 0; t < K; t++) {
            double l = v[t];
#pragma GCC unroll 3
            for (int w = 0; w < W; w++)
                acc[w] -= l * a[t][w];
        }
#pragma GCC unroll 3
        for (int w = 0; w < W; w++)
            yi[w] = acc[w];
    }
}

__attribute__((always_inline)) static inline void group_backward(const sparse_rows_l_t *L, uint32_t g,
                                                                 rows_vec_t *restrict y, const int W, const int K)
{
    uint32_t j = L->first[g];
    const double *v0 = L->val + L->vp[g], *sv = v0 + K + K * (K - 1) / 2;
    const uint32_t *s = L->idx + L->ip[g], m = L->ip[g + 1] - L->ip[g];
#pragma GCC unroll 8
    for (int t = K - 1; t >= 0; t--) {
        const double *vt = v0 + t * K - t * (t - 1) / 2;
        rows_vec_t a[3];
#pragma GCC unroll 3
        for (int w = 0; w < W; w++)
            a[w] = y[(size_t)W * (j + t) + w];
#pragma GCC unroll 8
        for (int u = t + 1; u < K; u++) {
            double l = vt[u - t];
#pragma GCC unroll 3
            for (int w = 0; w < W; w++)
                a[w] -= l * y[(size_t)W * (j + u) + w];
        }
#pragma GCC unroll 2
        for (uint32_t r = 0; r < m; r++) {
            const rows_vec_t *yi = (const rows_vec_t *)((const char *)y + (size_t)W * s[r]);
            double l = sv[(size_t)r * K + t];
#pragma GCC unroll 3
            for (int w = 0; w < W; w++)
                a[w] -= l * yi[w];
        }
        double inv = vt[0];
#pragma GCC unroll 3
        for (int w = 0; w < W; w++)
            y[(size_t)W * (j + t) + w] = a[w] * inv;
    }
}

/* Both passes for rows of W vectors, each group by its width (a constant
 * in each branch, so that the group's columns stay in registers). */
__attribute__((always_inline)) static inline void groups_solve(const sparse_rows_l_t *L, rows_vec_t *restrict y,
                                                               const int W)
{
    uint32_t ng = L->ngroups;
    for (uint32_t g = 0; g < ng; g++)
        switch (L->first[g + 1] - L->first[g]) {
        case 1: group_forward(L, g, y, W, 1); break;
        case 2: group_forward(L, g, y, W, 2); break;
        case 3: group_forward(L, g, y, W, 3); break;
        case 4: group_forward(L, g, y, W, 4); break;
        case 5: group_forward(L, g, y, W, 5); break;
        case 6: group_forward(L, g, y, W, 6); break;
        case 7: group_forward(L, g, y, W, 7); break;
        default: group_forward(L, g, y, W, 8); break;
        }
    for (uint32_t g = ng; g-- > 0;)
        switch (L->first[g + 1] - L->first[g]) {
        case 1: group_backward(L, g, y, W, 1); break;
        case 2: group_backward(L, g, y, W, 2); break;
        case 3: group_backward(L, g, y, W, 3); break;
        case 4: group_backward(L, g, y, W, 4); break;
        case 5: group_backward(L, g, y, W, 5); break;
        case 6: group_backward(L, g, y, W, 6); break;
        case 7: group_backward(L, g, y, W, 7); break;
        default: group_backward(L, g, y, W, 8); break;
        }
}

SPARSE_CLONES static void rows_solve1(const sparse_rows_l_t *L, rows_vec_t *restrict y)
{
    groups_solve(L, y, 1);
}

SPARSE_CLONES static void rows_solve2(const sparse_rows_l_t *L, rows_vec_t *restrict y)
{
    groups_solve(L, y, 2);
}

/* Rows of three vectors (up to 12 columns): arap-reach's set_handles
 * solves four handles' centroid and orientation columns in one pass over L
 * instead of four. */
SPARSE_CLONES static void rows_solve3(const sparse_rows_l_t *L, rows_vec_t *restrict y)
{
    groups_solve(L, y, 3);
}

/* Column c-1 and c in one group: c-1's entries below the diagonal are c
 * and then exactly c's (a fundamental supernode's chain). */
static int chains(const sparse_rows_csc_t *L, uint32_t c)
{
    int p0 = L->p[c - 1], p1 = L->p[c], n0 = L->nz[c - 1], n1 = L->nz[c];
    return n0 == n1 + 1 && L->i[p0 + 1] == (int)c &&
           memcmp(L->i + p0 + 2, L->i + p1 + 1, sizeof(int) * (size_t)(n1 - 1)) == 0;
}

void sparse_rows_free(sparse_rows_l_t *R)
{
    free(R->first), free(R->ip), free(R->idx), free(R->vp), free(R->val);
    memset(R, 0, sizeof *R);
}

int sparse_rows_build(const sparse_rows_csc_t *L, sparse_rows_l_t *R)
{
    sparse_rows_free(R);
    uint32_t n = L->n, ng = 0;
    size_t nidx = 0, nval = 0;
    for (uint32_t j = 0; j < n; ng++) {
        uint32_t k = 1;
        while (k < SPARSE_ROWS_GROUP_MAX && j + k < n && chains(L, j + k))
            k++;
        size_t m = (size_t)L->nz[j + k - 1] - 1;
        nidx += m, nval += k + k * (k - 1) / 2 + k * m;
        j += k;
    }
    R->first = malloc(sizeof(uint32_t) * (ng + 1));
    R->ip = malloc(sizeof(uint32_t) * (ng + 1));
    R->vp = malloc(sizeof(uint32_t) * (ng + 1));
    R->idx = malloc(sizeof(uint32_t) * (nidx ? nidx : 1));
    R->val = malloc(sizeof(double) * (nval ? nval : 1));
    if (!R->first || !R->ip || !R->vp || !R->idx || !R->val || nval > UINT32_MAX ||
        (size_t)n * sizeof(rows_vec_t) > UINT32_MAX) {
        sparse_rows_free(R);
        return -1;
    }
    R->n = n, R->ngroups = ng;
    uint32_t g = 0, ni = 0, nv = 0;
    for (uint32_t j = 0; j < n; g++) {
        uint32_t k = 1;
        while (k < SPARSE_ROWS_GROUP_MAX && j + k < n && chains(L, j + k))
            k++;
        R->first[g] = j, R->ip[g] = ni, R->vp[g] = nv;
        for (uint32_t t = 0; t < k; t++) {
            const double *x = L->x + L->p[j + t];
            R->val[nv++] = 1.0 / x[0];
            for (uint32_t u = t + 1; u < k; u++)
                R->val[nv++] = x[u - t];
        }
        /* S: the last column's rows below its diagonal; column t's entry
         * for S's row r follows its triangle (k - 1 - t entries). */
        int last = L->p[j + k - 1], m = L->nz[j + k - 1] - 1;
        for (int r = 0; r < m; r++) {
            R->idx[ni++] = (uint32_t)L->i[last + 1 + r] * (uint32_t)sizeof(rows_vec_t);
            for (uint32_t t = 0; t < k; t++)
                R->val[nv++] = L->x[L->p[j + t] + 1 + (int)(k - 1 - t) + r];
        }
        j += k;
    }
    R->first[g] = n, R->ip[g] = ni, R->vp[g] = nv;
    return 0;
}

/* y = B(P, :) interleaved, the padding zero: by rows of B in order, each
 * to its row of y (the columns of B read in sequence, each row of y one
 * cache line; by rows of y through L->Perm the six scattered columns cost
 * 0.5 ms of the 2 ms six-column solve at ROI 10k). Four rows at a time:
 * four columns of each as vectors, a transpose, four aligned row stores
 * (one double at a time took 1.0 million instructions of the six-column
 * solve at ROI 10k, in and out). */
SPARSE_CLONES static void rows_in(const double *b, uint32_t n, uint32_t nrhs, uint32_t stride, const uint32_t *slot,
                                  double *y)
{
    uint32_t r = 0;
    for (; r + LANES4 <= n; r += LANES4)
        for (uint32_t c0 = 0; c0 < stride; c0 += LANES4) {
            v4d_t in[LANES4], t[LANES4];
            const v4d_t zero = {0.0, 0.0, 0.0, 0.0};
            /* Columns past nrhs are the padding: zero, never read. */
#pragma GCC unroll 4
            for (uint32_t l = 0; l < LANES4; l++) {
                in[l] = zero;
                if (c0 + l < nrhs)
                    load4(in + l, b + (size_t)(c0 + l) * n + r);
            }
            transpose4(in, t);
#pragma GCC unroll 4
            for (uint32_t l = 0; l < LANES4; l++)
                *(v4d_t *)(y + (size_t)stride * slot[r + l] + c0) = t[l];
        }
    for (; r < n; r++) {
        double *yk = y + (size_t)stride * slot[r];
        for (uint32_t c = 0; c < nrhs; c++)
            yk[c] = b[(size_t)c * n + r];
        for (uint32_t c = nrhs; c < stride; c++)
            yk[c] = 0.0;
    }
}

/* X(P, :) = y, the other way. */
SPARSE_CLONES static void rows_out(const double *y, uint32_t n, uint32_t nrhs, uint32_t stride, const uint32_t *slot,
                                   double *x)
{
    uint32_t r = 0;
    for (; r + LANES4 <= n; r += LANES4)
        for (uint32_t c0 = 0; c0 < nrhs; c0 += LANES4) {
            v4d_t in[LANES4], t[LANES4];
#pragma GCC unroll 4
            for (uint32_t l = 0; l < LANES4; l++)
                in[l] = *(const v4d_t *)(y + (size_t)stride * slot[r + l] + c0);
            transpose4(in, t);
#pragma GCC unroll 4
            for (uint32_t l = 0; l < LANES4; l++)
                if (c0 + l < nrhs)
                    store4(x + (size_t)(c0 + l) * n + r, t + l);
        }
    for (; r < n; r++) {
        const double *yk = y + (size_t)stride * slot[r];
        for (uint32_t c = 0; c < nrhs; c++)
            x[(size_t)c * n + r] = yk[c];
    }
}

void sparse_rows_solve(const sparse_rows_l_t *L, const uint32_t *slot, double *rows, const double *b, double *x,
                       uint32_t nrhs)
{
    uint32_t n = L->n, w = (nrhs + 3) / 4, stride = 4 * w;
    rows_in(b, n, nrhs, stride, slot, rows);
    if (w == 3)
        rows_solve3(L, (rows_vec_t *)rows);
    else if (w == 2)
        rows_solve2(L, (rows_vec_t *)rows);
    else
        rows_solve1(L, (rows_vec_t *)rows);
    rows_out(rows, n, nrhs, stride, slot, x);
}
