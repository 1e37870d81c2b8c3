/* The two triangular passes of sparse_factor_solve_rows over a simplicial L, on rows of interleaved columns. */
#include "solver/sparse_rows.h"

#include "solver/lanes4.h"

#include <stddef.h>

/* The two triangular solves of a simplicial L Lᵀ = A(P, P) on up to 12
 * columns interleaved row by row: one pass over L per triangle for all
 * columns, where cholmod_solve2 goes over L once per 4 columns and
 * transposes its input and output on the way. Column j of L: its diagonal
 * first, then the entries below it (CHOLMOD's simplicial layout).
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
 * million now (4.5 the two passes, 1.0 the reordering in and out). */
typedef double rows_vec_t __attribute__((vector_size(32)));

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define SPARSE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SPARSE_CLONES
#endif

/* y: n rows of `w` vectors (w = 1 or 2). */
SPARSE_CLONES static void rows_solve(const sparse_rows_csc_t *L, rows_vec_t *restrict y, int w)
{
    const int *lp = L->p, *li = L->i, *lnz = L->nz;
    const double *lx = L->x;
    int n = (int)L->n;
    if (w == 1) {
        for (int j = 0; j < n; j++) {
            int p = lp[j], e = p + lnz[j];
            rows_vec_t a = y[j] * (1.0 / lx[p]);
            y[j] = a;
            for (p++; p < e; p++)
                y[li[p]] -= lx[p] * a;
        }
        for (int j = n - 1; j >= 0; j--) {
            int p = lp[j], e = p + lnz[j];
            rows_vec_t a = y[j];
            double inv = 1.0 / lx[p];
            for (int q = p + 1; q < e; q++)
                a -= lx[q] * y[li[q]];
            y[j] = a * inv;
        }
        return;
    }
    for (int j = 0; j < n; j++) {
        int p = lp[j], e = p + lnz[j];
        double inv = 1.0 / lx[p];
        rows_vec_t a = y[2 * j] * inv, b = y[2 * j + 1] * inv;
        y[2 * j] = a, y[2 * j + 1] = b;
#pragma GCC unroll 2
        for (p++; p < e; p++) {
            rows_vec_t *yi = y + 2 * (size_t)li[p];
            double l = lx[p];
            yi[0] -= l * a, yi[1] -= l * b;
        }
    }
    for (int j = n - 1; j >= 0; j--) {
        int p = lp[j], e = p + lnz[j];
        rows_vec_t a = y[2 * j], b = y[2 * j + 1];
        double inv = 1.0 / lx[p];
#pragma GCC unroll 2
        for (int q = p + 1; q < e; q++) {
            const rows_vec_t *yi = y + 2 * (size_t)li[q];
            double l = lx[q];
            a -= l * yi[0], b -= l * yi[1];
        }
        y[2 * j] = a * inv, y[2 * j + 1] = b * inv;
    }
}

/* The same for rows of three vectors (up to 12 columns): arap-reach's
 * set_handles solves four handles' centroid and orientation columns in one
 * pass over L instead of four. */
SPARSE_CLONES static void rows_solve3(const sparse_rows_csc_t *L, rows_vec_t *restrict y)
{
    const int *lp = L->p, *li = L->i, *lnz = L->nz;
    const double *lx = L->x;
    int n = (int)L->n;
    for (int j = 0; j < n; j++) {
        int p = lp[j], e = p + lnz[j];
        double inv = 1.0 / lx[p];
        rows_vec_t a = y[3 * j] * inv, b = y[3 * j + 1] * inv, c = y[3 * j + 2] * inv;
        y[3 * j] = a, y[3 * j + 1] = b, y[3 * j + 2] = c;
        for (p++; p < e; p++) {
            rows_vec_t *yi = y + 3 * (size_t)li[p];
            double l = lx[p];
            yi[0] -= l * a, yi[1] -= l * b, yi[2] -= l * c;
        }
    }
    for (int j = n - 1; j >= 0; j--) {
        int p = lp[j], e = p + lnz[j];
        rows_vec_t a = y[3 * j], b = y[3 * j + 1], c = y[3 * j + 2];
        double inv = 1.0 / lx[p];
        for (int q = p + 1; q < e; q++) {
            const rows_vec_t *yi = y + 3 * (size_t)li[q];
            double l = lx[q];
            a -= l * yi[0], b -= l * yi[1], c -= l * yi[2];
        }
        y[3 * j] = a * inv, y[3 * j + 1] = b * inv, y[3 * j + 2] = c * inv;
    }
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

void sparse_rows_solve(const sparse_rows_csc_t *L, const uint32_t *slot, double *rows, const double *b, double *x,
                       uint32_t nrhs)
{
    uint32_t n = L->n, w = (nrhs + 3) / 4, stride = 4 * w;
    rows_in(b, n, nrhs, stride, slot, rows);
    if (w == 3)
        rows_solve3(L, (rows_vec_t *)rows);
    else
        rows_solve(L, (rows_vec_t *)rows, (int)w);
    rows_out(rows, n, nrhs, stride, slot, x);
}
