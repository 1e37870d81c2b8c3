/* The CHOLMOD wrapper: SPD solves vs a dense reference, refusals with messages, reuse, options. */
#include "helpers.h"

#include "core/error.h"
#include "solver/sparse.h"
#include "solver/sparse_numeric.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* 2D Poisson (5-point stencil) on a g×g grid plus `shift` on the diagonal:
 * SPD for shift > -λ_min. Lower triangle triplets; also fills the dense copy. */
static void poisson(uint32_t g, double shift, sparse_triplets_t *t, double *dense)
{
    uint32_t n = g * g;
    assert_int_equal(sparse_triplets_init(t, n, 0), 0);
    if (dense)
        memset(dense, 0, sizeof(double) * n * n);
    for (uint32_t j = 0; j < g; j++)
        for (uint32_t i = 0; i < g; i++) {
            uint32_t v = j * g + i;
            assert_int_equal(sparse_triplets_add(t, v, v, 4.0 + shift), 0);
            if (dense)
                dense[(size_t)v * n + v] += 4.0 + shift;
            if (i + 1 < g) {
                /* Upper-triangle input: mirrored to the lower triangle. */
                assert_int_equal(sparse_triplets_add(t, v, v + 1, -1.0), 0);
                if (dense)
                    dense[(size_t)v * n + v + 1] += -1.0, dense[(size_t)(v + 1) * n + v] += -1.0;
            }
            if (j + 1 < g) {
                assert_int_equal(sparse_triplets_add(t, v + g, v, -1.0), 0);
                if (dense)
                    dense[(size_t)v * n + v + g] += -1.0, dense[(size_t)(v + g) * n + v] += -1.0;
            }
        }
}

/* Dense Gaussian elimination with partial pivoting: the reference. */
static void dense_solve(const double *A_in, uint32_t n, const double *b, double *x)
{
    double *A = malloc(sizeof(double) * n * n);
    memcpy(A, A_in, sizeof(double) * n * n);
    memcpy(x, b, sizeof(double) * n);
    for (uint32_t k = 0; k < n; k++) {
        uint32_t p = k;
        for (uint32_t i = k + 1; i < n; i++)
            if (fabs(A[(size_t)i * n + k]) > fabs(A[(size_t)p * n + k]))
                p = i;
        if (p != k) {
            for (uint32_t j = 0; j < n; j++) {
                double s = A[(size_t)k * n + j];
                A[(size_t)k * n + j] = A[(size_t)p * n + j];
                A[(size_t)p * n + j] = s;
            }
            double s = x[k];
            x[k] = x[p];
            x[p] = s;
        }
        for (uint32_t i = k + 1; i < n; i++) {
            double f = A[(size_t)i * n + k] / A[(size_t)k * n + k];
            for (uint32_t j = k; j < n; j++)
                A[(size_t)i * n + j] -= f * A[(size_t)k * n + j];
            x[i] -= f * x[k];
        }
    }
    for (uint32_t k = n; k-- > 0;) {
        double s = x[k];
        for (uint32_t j = k + 1; j < n; j++)
            s -= A[(size_t)k * n + j] * x[j];
        x[k] = s / A[(size_t)k * n + k];
    }
    free(A);
}

static double max_abs_diff(const double *a, const double *b, size_t n)
{
    double m = 0.0;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(a[k] - b[k]));
    return m;
}

static void test_sparse_spd_matches_dense(void **state)
{
    (void)state;
    const uint32_t g = 12, n = g * g;
    sparse_triplets_t t;
    double *A = malloc(sizeof(double) * n * n);
    poisson(g, 0.0, &t, A);
    sparse_ctx_t *ctx = NULL;
    mt_diag_t d = {{0}};
    assert_int_equal(sparse_ctx_create(&ctx, &d), 0);
    sparse_factor_t *f = NULL;
    assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), 0);
    assert_int_equal(sparse_factor_size(f), n);
    assert_true(sparse_factor_nonzeros(f) >= n);
    double b[144], x[144], ref[144];
    for (uint32_t k = 0; k < n; k++)
        b[k] = sin(0.37 * k) + 0.1 * k;
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, &d), 0);
    dense_solve(A, n, b, ref);
    assert_true(max_abs_diff(x, ref, n) < 1e-11);
    /* b and x may alias. */
    memcpy(x, b, sizeof b);
    assert_int_equal(sparse_factor_solve(ctx, f, x, x, 1, &d), 0);
    assert_true(max_abs_diff(x, ref, n) < 1e-11);
    sparse_factor_info_t info;
    sparse_factor_get_info(f, &info);
    assert_int_equal(info.n, n);
    assert_true(info.rcond > 0.0 && info.rcond <= 1.0);
    assert_non_null(info.ordering);
    sparse_factor_destroy(ctx, &f);
    assert_null(f);
    sparse_factor_destroy(ctx, &f); /* NULL-safe */
    sparse_triplets_free(&t);
    sparse_ctx_destroy(&ctx);
    assert_null(ctx);
    sparse_ctx_destroy(&ctx);
    free(A);
}

static void test_sparse_multiple_rhs(void **state)
{
    (void)state;
    const uint32_t g = 10, n = g * g, k = 5;
    sparse_triplets_t t;
    double *A = malloc(sizeof(double) * n * n);
    poisson(g, 0.5, &t, A);
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    sparse_factor_t *f = NULL;
    assert_int_equal(sparse_factor_create(ctx, &t, &f, NULL), 0);
    double *B = malloc(sizeof(double) * n * k), *X = malloc(sizeof(double) * n * k);
    double ref[100];
    for (uint32_t c = 0; c < k; c++)
        for (uint32_t r = 0; r < n; r++)
            B[c * n + r] = cos(0.1 * r * (c + 1)) + c;
    /* Repeated solves of the same width reuse the workspace; interleave widths. */
    for (int rep = 0; rep < 3; rep++) {
        assert_int_equal(sparse_factor_solve(ctx, f, B, X, k, NULL), 0);
        for (uint32_t c = 0; c < k; c++) {
            dense_solve(A, n, B + c * n, ref);
            assert_true(max_abs_diff(X + c * n, ref, n) < 1e-11);
        }
        assert_int_equal(sparse_factor_solve(ctx, f, B + n, X, 1, NULL), 0);
        dense_solve(A, n, B + n, ref);
        assert_true(max_abs_diff(X, ref, n) < 1e-11);
    }
    sparse_factor_destroy(ctx, &f);
    sparse_triplets_free(&t);
    sparse_ctx_destroy(&ctx);
    free(A);
    free(B);
    free(X);
}

/* The one-pass solve of 1 to 12 columns (sparse_factor_solve_rows: rows of
 * one, two or three 4-wide vectors, the padding included) against the dense
 * reference, on a simplicial factor (its own path) and a supernodal one
 * (CHOLMOD's solve), in place and not; on the simplicial path a column's
 * bits do not depend on how many columns share the pass (set_handles solves
 * twelve at once what it solved three at a time). */
static void test_sparse_rows_solve_matches_dense(void **state)
{
    (void)state;
    const uint32_t g = 11, n = g * g, cols = 13;
    for (int kind = 0; kind < 2; kind++) {
        sparse_triplets_t t;
        double *A = malloc(sizeof(double) * n * n);
        poisson(g, 0.25, &t, A);
        sparse_ctx_t *ctx = NULL;
        assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
        sparse_options_t o = {.kind = kind ? SPARSE_KIND_SUPERNODAL : SPARSE_KIND_SIMPLICIAL};
        assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
        sparse_factor_t *f = NULL;
        assert_int_equal(sparse_factor_create(ctx, &t, &f, NULL), 0);
        double *B = malloc(sizeof(double) * n * cols), *X = malloc(sizeof(double) * n * cols), ref[121];
        double *Y = malloc(sizeof(double) * n * cols);
        for (uint32_t c = 0; c < cols; c++)
            for (uint32_t r = 0; r < n; r++)
                B[c * n + r] = sin(0.21 * r * (c + 1)) + 0.3 * c;
        for (uint32_t k = 1; k <= SPARSE_ROWS_MAX; k++) {
            assert_int_equal(sparse_factor_solve_rows(ctx, f, B, X, k, NULL), 0);
            for (uint32_t c = 0; c < k; c++) {
                dense_solve(A, n, B + c * n, ref);
                assert_true(max_abs_diff(X + c * n, ref, n) < 1e-11);
            }
            memcpy(X, B, sizeof(double) * n * k);
            assert_int_equal(sparse_factor_solve_rows(ctx, f, X, X, k, NULL), 0);
            dense_solve(A, n, B + (k - 1) * n, ref);
            assert_true(max_abs_diff(X + (k - 1) * n, ref, n) < 1e-11);
        }
        if (kind == 0) {
            assert_int_equal(sparse_factor_solve_rows(ctx, f, B, X, 12, NULL), 0);
            for (uint32_t c = 0; c < 12; c += 3)
                assert_int_equal(sparse_factor_solve_rows(ctx, f, B + c * n, Y + c * n, 3, NULL), 0);
            assert_memory_equal(X, Y, sizeof(double) * n * 12);
        }
        /* A wider B goes to the general solve. */
        assert_int_equal(sparse_factor_solve_rows(ctx, f, B, X, cols, NULL), 0);
        dense_solve(A, n, B + (cols - 1) * n, ref);
        assert_true(max_abs_diff(X + (cols - 1) * n, ref, n) < 1e-11);
        free(Y);
        sparse_factor_destroy(ctx, &f);
        sparse_triplets_free(&t);
        sparse_ctx_destroy(&ctx);
        free(A), free(B), free(X);
    }
}

/* Random SPD matrices with random patterns (a few dense blocks, so that
 * the fill gives chains of columns with shared rows as well as lone
 * columns; and fully dense ones, one chain of n columns): the row solves'
 * grouped copy of L (1 to 12 columns, rows of one, two or three vectors)
 * against dense elimination, and against CHOLMOD's own solve of the same
 * factor (the path without the copy: wider B). A lost or misplaced entry of
 * a group (its triangle, its shared rows) moves the solution by O(1). */
static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

static void test_sparse_rows_solve_random_patterns(void **state)
{
    (void)state;
    uint32_t seed = 12345;
    for (int trial = 0; trial < 24; trial++) {
        uint32_t n = 1 + lcg(&seed) % 60, cols = SPARSE_ROWS_MAX + 1;
        int dense_all = trial % 6 == 5;
        double *A = calloc((size_t)n * n, sizeof(double));
        for (uint32_t k = 0; k < (dense_all ? 0 : n); k++) {
            /* A random entry, and now and then a dense block. */
            uint32_t i = lcg(&seed) % n, j = lcg(&seed) % n, b = lcg(&seed) % 8 == 0 ? 1 + lcg(&seed) % 6 : 1;
            for (uint32_t u = i; u < i + b && u < n; u++)
                for (uint32_t v = j; v < j + b && v < n; v++)
                    if (u != v)
                        A[(size_t)u * n + v] = A[(size_t)v * n + u] = -(double)(1 + lcg(&seed) % 100) / 100.0;
        }
        for (uint32_t u = 0; u < n && dense_all; u++)
            for (uint32_t v = 0; v < u; v++)
                A[(size_t)u * n + v] = A[(size_t)v * n + u] = (double)(lcg(&seed) % 200) / 100.0 - 1.0;
        sparse_triplets_t t;
        assert_int_equal(sparse_triplets_init(&t, n, 0), 0);
        for (uint32_t u = 0; u < n; u++) {
            double row = 0.0;
            for (uint32_t v = 0; v < n; v++)
                row += u != v ? fabs(A[(size_t)u * n + v]) : 0.0;
            A[(size_t)u * n + u] = row + 0.5 + (double)(lcg(&seed) % 100) / 100.0; /* diagonally dominant: SPD */
            for (uint32_t v = 0; v <= u; v++)
                if (A[(size_t)u * n + v] != 0.0)
                    assert_int_equal(sparse_triplets_add(&t, u, v, A[(size_t)u * n + v]), 0);
        }
        sparse_ctx_t *ctx = NULL;
        assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
        sparse_options_t o = {.kind = SPARSE_KIND_SIMPLICIAL, .ordering = trial % 2 ? SPARSE_ORDER_AMD : 0};
        assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
        sparse_factor_t *f = NULL;
        assert_int_equal(sparse_factor_create(ctx, &t, &f, NULL), 0);
        double *B = malloc(sizeof(double) * n * cols), *X = malloc(sizeof(double) * n * cols);
        double *Y = malloc(sizeof(double) * n * cols), *ref = malloc(sizeof(double) * n);
        for (uint32_t r = 0; r < n * cols; r++)
            B[r] = (double)(lcg(&seed) % 2001) / 1000.0 - 1.0;
        /* Without the copy: CHOLMOD's solve of the same factor, all 13 columns. */
        assert_int_equal(sparse_factor_solve_rows(ctx, f, B, Y, cols, NULL), 0);
        for (uint32_t k = 1; k <= SPARSE_ROWS_MAX; k++) {
            assert_int_equal(sparse_factor_solve_rows(ctx, f, B, X, k, NULL), 0);
            for (uint32_t c = 0; c < k; c++) {
                dense_solve(A, n, B + c * n, ref);
                assert_true(max_abs_diff(X + c * n, ref, n) < 1e-12);
                assert_true(max_abs_diff(X + c * n, Y + c * n, n) < 1e-12);
            }
        }
        free(B), free(X), free(Y), free(ref), free(A);
        sparse_factor_destroy(ctx, &f);
        sparse_triplets_free(&t);
        sparse_ctx_destroy(&ctx);
    }
}

static void test_sparse_not_spd_names_column(void **state)
{
    (void)state;
    /* Diagonal with a negative entry at column 3: CHOLMOD fails there. */
    sparse_triplets_t t;
    assert_int_equal(sparse_triplets_init(&t, 6, 6), 0);
    for (uint32_t v = 0; v < 6; v++)
        assert_int_equal(sparse_triplets_add(&t, v, v, v == 3 ? -2.0 : 1.0 + v), 0);
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    sparse_factor_t *f = NULL;
    mt_diag_t d = {{0}};
    assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), MT_ERR_INVALID);
    assert_null(f);
    fprintf(stderr, "message: %s\n", d.msg);
    assert_non_null(strstr(d.msg, "not positive definite"));
    assert_non_null(strstr(d.msg, "column 3 "));
    sparse_triplets_free(&t);

    /* An indefinite Poisson shift, supernodal forced: still refused, a column named. */
    sparse_options_t o = {.ordering = SPARSE_ORDER_AMD, .kind = SPARSE_KIND_SUPERNODAL};
    assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
    poisson(20, -4.5, &t, NULL);
    memset(&d, 0, sizeof d);
    assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), MT_ERR_INVALID);
    assert_null(f);
    assert_non_null(strstr(d.msg, "column "));
    sparse_triplets_free(&t);
    sparse_ctx_destroy(&ctx);
}

static void test_sparse_solve_before_factor(void **state)
{
    (void)state;
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    double b[2] = {1, 2}, x[2];
    mt_diag_t d = {{0}};
    assert_int_equal(sparse_factor_solve(ctx, NULL, b, x, 1, &d), MT_ERR_USAGE);
    assert_non_null(strstr(d.msg, "factor"));
    /* A failed re-factorization leaves the factor unusable until a good one. */
    sparse_triplets_t t;
    assert_int_equal(sparse_triplets_init(&t, 2, 0), 0);
    assert_int_equal(sparse_triplets_add(&t, 0, 0, 2.0), 0);
    assert_int_equal(sparse_triplets_add(&t, 1, 1, 3.0), 0);
    assert_int_equal(sparse_triplets_add(&t, 1, 0, 1.0), 0);
    sparse_factor_t *f = NULL;
    assert_int_equal(sparse_factor_create(ctx, &t, &f, NULL), 0);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0);
    /* [2 1; 1 3] x = [1; 2] -> x = (0.2, 0.6) */
    assert_true(fabs(x[0] - 0.2) < 1e-14 && fabs(x[1] - 0.6) < 1e-14);
    t.val[1] = -3.0;
    memset(&d, 0, sizeof d);
    assert_int_equal(sparse_factor_update_values(ctx, f, &t, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "column 1 "));
    memset(&d, 0, sizeof d);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, &d), MT_ERR_USAGE);
    t.val[1] = 3.0;
    t.val[0] = 4.0;
    assert_int_equal(sparse_factor_update_values(ctx, f, &t, NULL), 0);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0);
    /* [4 1; 1 3] x = [1; 2] -> x = (1/11, 7/11) */
    assert_true(fabs(x[0] - 1.0 / 11) < 1e-14 && fabs(x[1] - 7.0 / 11) < 1e-14);
    /* A different pattern is refused. */
    sparse_triplets_t t2;
    assert_int_equal(sparse_triplets_init(&t2, 2, 0), 0);
    assert_int_equal(sparse_triplets_add(&t2, 0, 0, 2.0), 0);
    assert_int_equal(sparse_triplets_add(&t2, 1, 1, 3.0), 0);
    memset(&d, 0, sizeof d);
    assert_int_equal(sparse_factor_update_values(ctx, f, &t2, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "pattern"));
    /* ... and the factor stays usable. */
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0);
    sparse_triplets_free(&t2);
    sparse_triplets_free(&t);
    sparse_factor_destroy(ctx, &f);
    sparse_ctx_destroy(&ctx);
}

static void test_sparse_bad_input(void **state)
{
    (void)state;
    sparse_triplets_t t;
    assert_int_equal(sparse_triplets_init(&t, 3, 1), 0);
    assert_int_equal(sparse_triplets_add(&t, 3, 0, 1.0), MT_ERR_RANGE);
    assert_int_equal(sparse_triplets_add(&t, 0, 7, 1.0), MT_ERR_RANGE);
    for (int k = 0; k < 100; k++) /* grows past the hint */
        assert_int_equal(sparse_triplets_add(&t, (uint32_t)k % 3, (uint32_t)k % 3, 1.0), 0);
    assert_int_equal(t.count, 100);
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    sparse_factor_t *f = NULL;
    mt_diag_t d = {{0}};
    t.val[5] = NAN;
    assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "not finite"));
    t.val[5] = 1.0;
    t.row[7] = 0, t.col[7] = 2; /* hand-made upper entry */
    memset(&d, 0, sizeof d);
    assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "above the diagonal"));
    sparse_triplets_free(&t);
    assert_int_equal(sparse_triplets_init(&t, 0, 0), 0);
    assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), MT_ERR_INVALID);
    sparse_triplets_free(&t);
    sparse_options_t o = {.ordering = 99};
    memset(&d, 0, sizeof d);
    assert_int_equal(sparse_ctx_set_options(ctx, &o, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "ordering"));
    assert_int_equal(sparse_factor_create(ctx, NULL, &f, NULL), MT_ERR_INVALID);
    assert_int_equal(sparse_factor_create(NULL, NULL, &f, NULL), MT_ERR_INVALID);
    sparse_ctx_destroy(&ctx);
}

/* Every ordering gives the same solution (the METIS/NESDIS ones need METIS,
 * which Debian's CHOLMOD has). */
static void test_sparse_orderings_agree(void **state)
{
    (void)state;
    const uint32_t g = 30, n = g * g;
    sparse_triplets_t t;
    poisson(g, 0.01, &t, NULL);
    double *b = malloc(sizeof(double) * n), *x0 = malloc(sizeof(double) * n),
           *x = malloc(sizeof(double) * n);
    for (uint32_t k = 0; k < n; k++)
        b[k] = (double)(k % 7) - 3.0;
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    for (uint32_t ord = 0; ord < SPARSE_ORDER_COUNT; ord++)
        for (uint32_t kind = 0; kind <= SPARSE_KIND_SUPERNODAL; kind++) {
            sparse_options_t o = {.ordering = ord, .kind = kind};
            assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
            sparse_factor_t *f = NULL;
            mt_diag_t d = {{0}};
            int rc = sparse_factor_create(ctx, &t, &f, &d);
            if (rc == MT_ERR_UNSUPPORTED) {
                fprintf(stderr, "ordering %u not installed: %s\n", ord, d.msg);
                continue;
            }
            assert_int_equal(rc, 0);
            sparse_factor_info_t info;
            sparse_factor_get_info(f, &info);
            if (kind == SPARSE_KIND_SUPERNODAL)
                assert_int_equal(info.supernodal, 1);
            if (kind == SPARSE_KIND_SIMPLICIAL)
                assert_int_equal(info.supernodal, 0);
            assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0);
            if (ord == 0 && kind == 0)
                memcpy(x0, x, sizeof(double) * n);
            else
                assert_true(max_abs_diff(x, x0, n) < 1e-9);
            sparse_factor_destroy(ctx, &f);
        }
    fprintf(stderr, "BLAS: %s\n", sparse_blas_name());
    sparse_ctx_destroy(&ctx);
    sparse_triplets_free(&t);
    free(b);
    free(x0);
    free(x);
}

/* Poisson ⊗ [[2, 1], [1, 2]] (2×2 blocks per grid node) as a lower CSC. */
typedef struct csc_fix {
    uint32_t n;
    uint32_t *colptr, *rowidx;
    double *val;
} csc_fix_t;

static void block_poisson(uint32_t g, csc_fix_t *m)
{
    uint32_t nn = g * g, n = 2 * nn;
    m->n = n;
    m->colptr = malloc(sizeof(uint32_t) * (n + 1));
    m->rowidx = malloc(sizeof(uint32_t) * 12 * n);
    m->val = malloc(sizeof(double) * 12 * n);
    const double B[2][2] = {{2, 1}, {1, 2}};
    uint32_t at = 0;
    m->colptr[0] = 0;
    for (uint32_t v = 0; v < nn; v++) {
        uint32_t i = v % g, j = v / g;
        /* Node neighbours at or below v in the lower triangle: v, v+1, v+g. */
        uint32_t nb[3], k = 0;
        nb[k++] = v;
        if (i + 1 < g)
            nb[k++] = v + 1;
        if (j + 1 < g)
            nb[k++] = v + g;
        for (uint32_t c = 0; c < 2; c++) {
            for (uint32_t q = 0; q < k; q++)
                for (uint32_t r = (q == 0 ? c : 0); r < 2; r++) {
                    double s = q == 0 ? 4.1 : -1.0;
                    m->rowidx[at] = 2 * nb[q] + r;
                    m->val[at++] = s * B[r][c];
                }
            m->colptr[2 * v + c + 1] = at;
        }
    }
}

static void csc_free(csc_fix_t *m)
{
    free(m->colptr);
    free(m->rowidx);
    free(m->val);
}

static void test_sparse_csc_and_block_ordering(void **state)
{
    (void)state;
    csc_fix_t m;
    block_poisson(16, &m);
    const uint32_t n = m.n;
    sparse_triplets_t t;
    assert_int_equal(sparse_triplets_init(&t, n, 0), 0);
    for (uint32_t c = 0; c < n; c++)
        for (uint32_t k = m.colptr[c]; k < m.colptr[c + 1]; k++)
            assert_int_equal(sparse_triplets_add(&t, m.rowidx[k], c, m.val[k]), 0);
    double *b = malloc(sizeof(double) * n), *x0 = malloc(sizeof(double) * n),
           *x = malloc(sizeof(double) * n);
    for (uint32_t k = 0; k < n; k++)
        b[k] = sin(0.3 * k);
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    sparse_factor_t *f = NULL;
    assert_int_equal(sparse_factor_create(ctx, &t, &f, NULL), 0);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x0, 1, NULL), 0);
    sparse_factor_destroy(ctx, &f);
    sparse_csc_t A = {.n = n, .colptr = m.colptr, .rowidx = m.rowidx, .val = m.val};
    for (uint32_t ord = 0; ord < SPARSE_ORDER_COUNT; ord++)
        for (uint32_t block = 0; block <= 2; block += 2) {
            sparse_options_t o = {.ordering = ord, .block = block};
            assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
            mt_diag_t d = {{0}};
            if (sparse_factor_create_csc(ctx, &A, &f, &d))
                fail_msg("%s", d.msg);
            sparse_factor_info_t info;
            sparse_factor_get_info(f, &info);
            if (block == 2)
                assert_non_null(strstr(info.ordering, "node graph"));
            assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0);
            assert_true(max_abs_diff(x, x0, n) < 1e-10);
            sparse_factor_destroy(ctx, &f);
        }
    /* Same pattern, new values: refactor without analysis. */
    assert_int_equal(sparse_factor_create_csc(ctx, &A, &f, NULL), 0);
    for (uint32_t k = 0; k < m.colptr[n]; k++)
        m.val[k] *= 2.0;
    assert_int_equal(sparse_factor_update_csc(ctx, f, &A, NULL), 0);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0);
    for (uint32_t k = 0; k < n; k++)
        assert_true(fabs(2.0 * x[k] - x0[k]) < 1e-10);
    /* Bad CSC input is refused with a message. */
    mt_diag_t d = {{0}};
    uint32_t keep = m.rowidx[1];
    m.rowidx[1] = 0; /* column 0 lists row 0 twice: not strictly ascending */
    assert_int_equal(sparse_factor_update_csc(ctx, f, &A, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "ascending"));
    m.rowidx[1] = keep;
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), 0); /* still usable */
    sparse_factor_destroy(ctx, &f);
    m.val[3] = INFINITY;
    assert_int_equal(sparse_factor_create_csc(ctx, &A, &f, &d), MT_ERR_INVALID);
    assert_null(f);
    assert_non_null(strstr(d.msg, "not finite"));
    sparse_options_t o = {.block = 999};
    assert_int_equal(sparse_ctx_set_options(ctx, &o, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "block"));
    sparse_ctx_destroy(&ctx);
    sparse_triplets_free(&t);
    csc_free(&m);
    free(b);
    free(x0);
    free(x);
}

static int create_reused(sparse_ctx_t *ctx, uint32_t g, double shift, sparse_factor_t **f)
{
    sparse_triplets_t t;
    poisson(g, shift, &t, NULL);
    mt_diag_t d = {{0}};
    if (sparse_factor_create(ctx, &t, f, &d))
        fail_msg("%s", d.msg);
    sparse_triplets_free(&t);
    sparse_factor_info_t info;
    sparse_factor_get_info(*f, &info);
    return info.analysis_reused;
}

/* A second factor of the same pattern and options reuses the kept symbolic
 * analysis and is the same bits as a cold one; another pattern, other
 * options, or a pattern pushed out by 32 newer ones are analysed afresh. */
static void test_sparse_analysis_reused_same_bits(void **state)
{
    (void)state;
    const uint32_t g = 20, n = g * g;
    sparse_analysis_cache_clear();
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    static const sparse_options_t simplicial = {.kind = SPARSE_KIND_SIMPLICIAL};
    assert_int_equal(sparse_ctx_set_options(ctx, &simplicial, NULL), 0);
    sparse_factor_t *f1 = NULL, *f2 = NULL, *f3 = NULL;
    assert_int_equal(create_reused(ctx, g, 0.0, &f1), 0);
    assert_int_equal(create_reused(ctx, g, 0.5, &f2), 1); /* same pattern, other values */
    sparse_analysis_cache_clear();
    assert_int_equal(create_reused(ctx, g, 0.5, &f3), 0);
    double *b = malloc(sizeof(double) * n), *x2 = malloc(sizeof(double) * n),
           *x3 = malloc(sizeof(double) * n), *ref = malloc(sizeof(double) * n);
    double *A = malloc(sizeof(double) * n * n);
    for (uint32_t k = 0; k < n; k++)
        b[k] = cos(0.21 * k) - 0.01 * k;
    assert_int_equal(sparse_factor_solve(ctx, f2, b, x2, 1, NULL), 0);
    assert_int_equal(sparse_factor_solve(ctx, f3, b, x3, 1, NULL), 0);
    assert_memory_equal(x2, x3, sizeof(double) * n);
    sparse_triplets_t t;
    poisson(g, 0.5, &t, A);
    sparse_triplets_free(&t);
    dense_solve(A, n, b, ref);
    assert_true(max_abs_diff(x2, ref, n) < 1e-11);
    sparse_factor_info_t i2, i3;
    sparse_factor_get_info(f2, &i2);
    sparse_factor_get_info(f3, &i3);
    assert_int_equal(i2.nonzeros, i3.nonzeros);
    assert_string_equal(i2.ordering, i3.ordering);
    sparse_factor_destroy(ctx, &f1);
    sparse_factor_destroy(ctx, &f2);
    sparse_factor_destroy(ctx, &f3);
    /* Another pattern; the same pattern under other options. */
    assert_int_equal(create_reused(ctx, g + 1, 0.5, &f1), 0);
    sparse_factor_destroy(ctx, &f1);
    sparse_options_t amd = {.ordering = SPARSE_ORDER_AMD, .kind = SPARSE_KIND_SIMPLICIAL};
    assert_int_equal(sparse_ctx_set_options(ctx, &amd, NULL), 0);
    assert_int_equal(create_reused(ctx, g, 0.5, &f1), 0);
    sparse_factor_destroy(ctx, &f1);
    /* Bounded: 32 newer patterns push the first out, the newest stays. */
    for (uint32_t k = g + 2; k < g + 34; k++) { /* none of them g or g + 1 */
        assert_int_equal(create_reused(ctx, k, 0.0, &f1), 0);
        sparse_factor_destroy(ctx, &f1);
    }
    assert_int_equal(create_reused(ctx, g + 33, 0.3, &f1), 1);
    sparse_factor_destroy(ctx, &f1);
    assert_int_equal(create_reused(ctx, g, 0.5, &f1), 0);
    sparse_factor_destroy(ctx, &f1);
    sparse_analysis_cache_clear();
    sparse_ctx_destroy(&ctx);
    free(b), free(x2), free(x3), free(ref), free(A);
}

/* ------------------------------------------- the factorisation of our own */

/* A lower CSC of a symmetric matrix from its dense copy (entries != 0). */
static void dense_to_csc(const double *A, uint32_t n, csc_fix_t *m)
{
    size_t nz = 0;
    for (uint32_t j = 0; j < n; j++)
        for (uint32_t i = j; i < n; i++)
            nz += A[(size_t)i * n + j] != 0.0;
    m->n = n;
    m->colptr = malloc(sizeof(uint32_t) * (n + 1));
    m->rowidx = malloc(sizeof(uint32_t) * (nz ? nz : 1));
    m->val = malloc(sizeof(double) * (nz ? nz : 1));
    uint32_t at = 0;
    m->colptr[0] = 0;
    for (uint32_t j = 0; j < n; j++) {
        for (uint32_t i = j; i < n; i++)
            if (A[(size_t)i * n + j] != 0.0) {
                m->rowidx[at] = i;
                m->val[at++] = A[(size_t)i * n + j];
            }
        m->colptr[j + 1] = at;
    }
}

/* The test matrices, dense (row-major, symmetric): 0 a 1×1, 1 a path
 * (tridiagonal), 2 a 9×9 grid's Poisson, 3 a dense SPD block, 4 a random
 * sparse pattern made SPD by diagonal dominance, 5 two dense blocks joined
 * by a path (a top separator above sparse parts). Each one's values are
 * scaled by `scale` off the diagonal (a second set of values for updates). */
static uint32_t spd_case(int which, double scale, double **out)
{
    static const uint32_t sizes[] = {1, 40, 81, 24, 150, 60};
    uint32_t n = sizes[which];
    double *A = calloc((size_t)n * n, sizeof *A);
    uint32_t seed = 12345u + (uint32_t)which;
#define AT(i, j) A[(size_t)(i) * n + (j)]
#define SYM(i, j, v) (AT(i, j) = (v), AT(j, i) = AT(i, j)) /* v once: it may draw */
    switch (which) {
    case 0:
        AT(0, 0) = 2.5;
        break;
    case 1:
        for (uint32_t i = 0; i + 1 < n; i++)
            SYM(i + 1, i, -1.0 * scale - 0.01 * i);
        break;
    case 2:
        for (uint32_t v = 0; v < n; v++) {
            if (v % 9 + 1 < 9)
                SYM(v + 1, v, -1.0 * scale);
            if (v + 9 < n)
                SYM(v + 9, v, -1.0 * scale);
        }
        break;
    case 3:
        for (uint32_t j = 0; j < n; j++)
            for (uint32_t i = j + 1; i < n; i++)
                SYM(i, j, scale * (0.5 * (double)(lcg(&seed) % 1000) / 1000.0 - 0.25));
        break;
    case 4:
        for (uint32_t k = 0; k < 3 * n; k++) {
            uint32_t i = (uint32_t)(lcg(&seed) % n), j = (uint32_t)(lcg(&seed) % n);
            if (i != j)
                SYM(i, j, scale * ((double)(lcg(&seed) % 1000) / 1000.0 - 0.5));
        }
        break;
    case 5:
        for (uint32_t j = 0; j < n; j++)
            for (uint32_t i = j + 1; i < n; i++)
                if ((j < 15 && i < 15) || (j >= 45 && i >= 45) || i == j + 1)
                    SYM(i, j, scale * (0.3 * (double)(lcg(&seed) % 1000) / 1000.0 - 0.2));
        break;
    }
    for (uint32_t i = 0; i < n; i++) { /* strictly diagonally dominant: SPD */
        double r = 0.0;
        for (uint32_t j = 0; j < n; j++)
            r += j == i ? 0.0 : fabs(AT(i, j));
        AT(i, i) = r + 1.0 + 0.1 * (double)(i % 7);
    }
#undef SYM
#undef AT
    *out = A;
    return n;
}

/* sparse_numeric's factor of C = A(P, P) against a dense Cholesky of the
 * same C (an independent elimination: column by column, right-looking),
 * under a reversal and a scrambled order. */
static void test_sparse_own_factor_matches_dense_cholesky(void **state)
{
    (void)state;
    for (int which = 0; which < 6; which++)
        for (int order = 0; order < 2; order++) {
            double *A;
            uint32_t n = spd_case(which, 1.0, &A);
            int *perm = malloc(sizeof(int) * n), *pinv = malloc(sizeof(int) * n);
            for (uint32_t k = 0; k < n; k++)
                perm[k] = order == 0 ? (int)(n - 1 - k) : (int)((k * 7u + 3u) % n);
            if (order == 1 && n % 7 == 0) /* 7k+3 is a permutation only when 7 ∤ n */
                for (uint32_t k = 0; k < n; k++)
                    perm[k] = (int)k;
            for (uint32_t k = 0; k < n; k++)
                pinv[perm[k]] = (int)k;
            csc_fix_t m;
            dense_to_csc(A, n, &m);
            int nnz = (int)m.colptr[n];
            int *Cp = malloc(sizeof(int) * (n + 1)), *Ci = malloc(sizeof(int) * nnz);
            double *Cx = malloc(sizeof(double) * nnz);
            int *work = malloc(sizeof(int) * n), *parent = malloc(sizeof(int) * n);
            sparse_numeric_permute_upper((int)n, (const int *)m.colptr, (const int *)m.rowidx,
                                         m.val, perm, pinv, Cp, Ci, Cx, work);
            sparse_numeric_etree((int)n, Cp, Ci, parent, work);
            /* Room: every column may hold all rows below it. */
            int *Lp = malloc(sizeof(int) * (n + 1)), *Lnz = malloc(sizeof(int) * n);
            int *Li = malloc(sizeof(int) * n * (n + 1) / 2);
            double *Lx = malloc(sizeof(double) * n * (n + 1) / 2);
            Lp[0] = 0;
            for (uint32_t j = 0; j < n; j++)
                Lp[j + 1] = Lp[j] + (int)(n - j);
            double *x = calloc(n, sizeof *x);
            int *flag = malloc(sizeof(int) * n), *stack = malloc(sizeof(int) * n);
            assert_int_equal(sparse_numeric_factor((int)n, Cp, Ci, Cx, parent, Lp, Li, Lx, Lnz,
                                                   x, flag, stack),
                             (int)n);
            for (uint32_t k = 0; k < n; k++)
                assert_true(x[k] == 0.0); /* the accumulator is left clear */
            /* Dense C and its Cholesky. */
            double *G = malloc(sizeof(double) * n * n);
            for (uint32_t i = 0; i < n; i++)
                for (uint32_t j = 0; j < n; j++)
                    G[(size_t)i * n + j] = A[(size_t)perm[i] * n + perm[j]];
            for (uint32_t j = 0; j < n; j++) {
                G[(size_t)j * n + j] = sqrt(G[(size_t)j * n + j]);
                for (uint32_t i = j + 1; i < n; i++)
                    G[(size_t)i * n + j] /= G[(size_t)j * n + j];
                for (uint32_t c = j + 1; c < n; c++)
                    for (uint32_t i = c; i < n; i++)
                        G[(size_t)i * n + c] -= G[(size_t)i * n + j] * G[(size_t)c * n + j];
            }
            double big = 0.0, worst = 0.0;
            for (uint32_t j = 0; j < n; j++)
                for (uint32_t i = j; i < n; i++)
                    big = fmax(big, fabs(G[(size_t)i * n + j]));
            for (uint32_t j = 0; j < n; j++) {
                /* The diagonal first, then rows strictly ascending. */
                assert_true(Lnz[j] >= 1);
                assert_int_equal(Li[Lp[j]], (int)j);
                double *col = calloc(n, sizeof *col);
                for (int p = Lp[j]; p < Lp[j] + Lnz[j]; p++) {
                    if (p > Lp[j])
                        assert_true(Li[p] > Li[p - 1]);
                    col[Li[p]] = Lx[p];
                }
                for (uint32_t i = j; i < n; i++)
                    worst = fmax(worst, fabs(col[i] - G[(size_t)i * n + j]));
                free(col);
            }
            assert_true(worst <= 1e-12 * big);
            free(G), free(x), free(flag), free(stack), free(Lp), free(Lnz), free(Li), free(Lx);
            free(Cp), free(Ci), free(Cx), free(work), free(parent), free(perm), free(pinv);
            csc_free(&m);
            free(A);
        }
}

/* One factor per numeric path; solves through both solve paths. */
static void solve_with(int numeric, const csc_fix_t *m, const csc_fix_t *m2, const double *b,
                       double *x, double *x2, double *xr)
{
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    sparse_options_t o = {.kind = SPARSE_KIND_SIMPLICIAL, .numeric = (uint32_t)numeric};
    assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
    sparse_csc_t c = {m->n, m->colptr, m->rowidx, m->val};
    sparse_factor_t *f = NULL;
    mt_diag_t d = {{0}};
    sparse_analysis_cache_clear(); /* each path analyses afresh */
    assert_int_equal(sparse_factor_create_csc(ctx, &c, &f, &d), 0);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x, 3, &d), 0);
    assert_int_equal(sparse_factor_solve_rows(ctx, f, b, xr, 3, &d), 0);
    /* New values on the same pattern: refactored in place. */
    sparse_csc_t c2 = {m2->n, m2->colptr, m2->rowidx, m2->val};
    assert_int_equal(sparse_factor_update_csc(ctx, f, &c2, &d), 0);
    assert_int_equal(sparse_factor_solve(ctx, f, b, x2, 3, &d), 0);
    sparse_factor_destroy(ctx, &f);
    sparse_ctx_destroy(&ctx);
}

/* The default (own) factorisation gives CHOLMOD's factor to the bit: the
 * solves of both, on every pattern, before and after an update of the
 * values, are the same bits, and match dense elimination. */
static void test_sparse_own_factor_same_bits_as_cholmod(void **state)
{
    (void)state;
    for (int which = 0; which < 6; which++) {
        double *A, *A2;
        uint32_t n = spd_case(which, 1.0, &A);
        spd_case(which, 0.7, &A2);
        csc_fix_t m, m2;
        dense_to_csc(A, n, &m);
        dense_to_csc(A2, n, &m2);
        assert_int_equal(m.colptr[n], m2.colptr[n]);
        size_t len = (size_t)n * 3;
        double *b = malloc(sizeof(double) * len), *ref = malloc(sizeof(double) * len);
        double *x[2], *x2[2], *xr[2];
        for (size_t k = 0; k < len; k++)
            b[k] = sin(0.31 * (double)k) + 0.05 * (double)(k % 11);
        for (int v = 0; v < 2; v++) {
            x[v] = malloc(sizeof(double) * len);
            x2[v] = malloc(sizeof(double) * len);
            xr[v] = malloc(sizeof(double) * len);
            solve_with(v == 0 ? SPARSE_NUMERIC_OWN : SPARSE_NUMERIC_CHOLMOD, &m, &m2, b, x[v],
                       x2[v], xr[v]);
        }
        assert_memory_equal(x[0], x[1], len * sizeof(double));
        assert_memory_equal(x2[0], x2[1], len * sizeof(double));
        assert_memory_equal(xr[0], xr[1], len * sizeof(double));
        for (int col = 0; col < 3; col++) {
            dense_solve(A, n, b + (size_t)col * n, ref);
            assert_true(max_abs_diff(x[0] + (size_t)col * n, ref, n) < 1e-10);
            dense_solve(A2, n, b + (size_t)col * n, ref);
            assert_true(max_abs_diff(x2[0] + (size_t)col * n, ref, n) < 1e-10);
        }
        for (int v = 0; v < 2; v++)
            free(x[v]), free(x2[v]), free(xr[v]);
        free(b), free(ref), free(A), free(A2);
        csc_free(&m), csc_free(&m2);
    }
}

/* A matrix that is not positive definite: refused with the same code and
 * message whichever factorisation ran (the own one hands such a matrix to
 * CHOLMOD's), at creation and at an update of the values. */
static void test_sparse_own_factor_refuses_not_spd_as_cholmod(void **state)
{
    (void)state;
    char msg[2][2][sizeof(((mt_diag_t *)0)->msg)];
    for (int v = 0; v < 2; v++) {
        sparse_ctx_t *ctx = NULL;
        assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
        sparse_options_t o = {.kind = SPARSE_KIND_SIMPLICIAL,
                              .numeric = v ? SPARSE_NUMERIC_CHOLMOD : SPARSE_NUMERIC_OWN};
        assert_int_equal(sparse_ctx_set_options(ctx, &o, NULL), 0);
        sparse_triplets_t t;
        poisson(10, -4.5, &t, NULL); /* indefinite */
        sparse_factor_t *f = NULL;
        mt_diag_t d = {{0}};
        assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), MT_ERR_INVALID);
        assert_null(f);
        snprintf(msg[v][0], sizeof msg[v][0], "%s", d.msg);
        sparse_triplets_free(&t);
        /* An SPD factor whose update makes it indefinite: refused, solves refused. */
        poisson(10, 0.0, &t, NULL);
        assert_int_equal(sparse_factor_create(ctx, &t, &f, &d), 0);
        sparse_triplets_free(&t);
        poisson(10, -4.5, &t, NULL);
        memset(&d, 0, sizeof d);
        assert_int_equal(sparse_factor_update_values(ctx, f, &t, &d), MT_ERR_INVALID);
        snprintf(msg[v][1], sizeof msg[v][1], "%s", d.msg);
        double b[100] = {1.0}, x[100];
        assert_int_equal(sparse_factor_solve(ctx, f, b, x, 1, NULL), MT_ERR_USAGE);
        sparse_triplets_free(&t);
        sparse_factor_destroy(ctx, &f);
        sparse_ctx_destroy(&ctx);
    }
    assert_non_null(strstr(msg[0][0], "not positive definite"));
    assert_string_equal(msg[0][0], msg[1][0]);
    assert_string_equal(msg[0][1], msg[1][1]);
    sparse_options_t bad = {.numeric = 2};
    sparse_ctx_t *ctx = NULL;
    assert_int_equal(sparse_ctx_create(&ctx, NULL), 0);
    assert_int_equal(sparse_ctx_set_options(ctx, &bad, NULL), MT_ERR_INVALID);
    sparse_ctx_destroy(&ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sparse_spd_matches_dense),
        cmocka_unit_test(test_sparse_multiple_rhs),
        cmocka_unit_test(test_sparse_rows_solve_matches_dense),
        cmocka_unit_test(test_sparse_rows_solve_random_patterns),
        cmocka_unit_test(test_sparse_not_spd_names_column),
        cmocka_unit_test(test_sparse_solve_before_factor),
        cmocka_unit_test(test_sparse_bad_input),
        cmocka_unit_test(test_sparse_orderings_agree),
        cmocka_unit_test(test_sparse_csc_and_block_ordering),
        cmocka_unit_test(test_sparse_analysis_reused_same_bits),
        cmocka_unit_test(test_sparse_own_factor_matches_dense_cholesky),
        cmocka_unit_test(test_sparse_own_factor_same_bits_as_cholmod),
        cmocka_unit_test(test_sparse_own_factor_refuses_not_spd_as_cholmod),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
