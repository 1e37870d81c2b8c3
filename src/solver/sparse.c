/* Sparse SPD factorization over CHOLMOD: the only file that includes cholmod.h. */
#define _GNU_SOURCE /* RTLD_DEFAULT, to ask the dynamic linker which BLAS is loaded */

#include "solver/sparse.h"

#include "core/clock.h"
#include "solver/sparse_numeric.h"
#include "solver/sparse_rows.h"

#include <cholmod.h>
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* CHOLMOD's error handler has no user pointer, so the last message it reports
 * is kept per thread; a context is used by one thread at a time and the
 * handler runs synchronously inside the CHOLMOD call, so the message read
 * back right after a call is that call's. */
static _Thread_local int tl_status;
static _Thread_local char tl_message[160];

static void on_cholmod_error(int status, const char *file, int line, const char *message)
{
    (void)file;
    (void)line;
    tl_status = status;
    snprintf(tl_message, sizeof tl_message, "%s", message ? message : "");
}

/* Debian's CHOLMOD 3 (SuiteSparse 5.12) asks for num_threads(4) in the
 * OpenMP loops of its supernodal factorization and solves, whatever the
 * machine has (CHOLMOD_OMP_NUM_THREADS is a compile-time constant). On a
 * 2-core machine that oversubscribes the cores and the spinning/futex
 * wake-ups made a 30k×30k factorization about 3× slower (measured: 500 ms vs
 * 155 ms with the threads capped). libgomp's dynamic adjustment caps a team
 * at the free cores (online cores minus the load average), and it is a
 * per-thread setting (the dyn-var ICV of the calling thread), so it is set
 * before every CHOLMOD call that may fork: no global state is changed and
 * other OpenMP users keep their settings. Resolved with dlsym so that a
 * CHOLMOD built without OpenMP needs nothing. */
typedef void (*omp_set_dynamic_fn)(int);
static omp_set_dynamic_fn g_omp_set_dynamic;
static pthread_once_t g_omp_once = PTHREAD_ONCE_INIT;

static void omp_resolve(void)
{
    void *sym = dlsym(RTLD_DEFAULT, "omp_set_dynamic");
    if (sym)
        memcpy(&g_omp_set_dynamic, &sym, sizeof g_omp_set_dynamic);
}

static void omp_cap_threads(void)
{
    pthread_once(&g_omp_once, omp_resolve);
    if (g_omp_set_dynamic)
        g_omp_set_dynamic(1);
}

struct sparse_ctx {
    cholmod_common c;
    sparse_options_t opt;
};

/* One reusable set of cholmod_solve2 workspaces. Slot 0 serves one
 * right-hand side (the per-frame back substitution), slot 1 every wider
 * solve, so alternating between the two never reallocates. */
typedef struct solve_ws {
    cholmod_dense *X, *Y, *E;
} solve_ws_t;

struct sparse_factor {
    uint32_t n;
    int *pat_p, *pat_i; /* the analysed pattern (lower CSC), to check later updates */
    cholmod_factor *L;
    int factored; /* 0 after a failed numeric factorization: solves are refused */
    solve_ws_t ws[2];
    double *rows; /* n × SPARSE_ROWS_STRIDE, 64-byte aligned: sparse_factor_solve_rows's workspace (simplicial LLᵀ) */
    uint32_t *slot; /* n: the position of each row of A in the fill-reducing order (the inverse of L->Perm) */
    sparse_rows_l_t rl; /* the row solves' copy of a simplicial L (sparse_rows.h), refreshed at each factorization */
    sparse_factor_info_t info;
};

/* ---------------------------------------------------------------- triplets */

int sparse_triplets_init(sparse_triplets_t *t, uint32_t n, size_t capacity_hint)
{
    if (!t)
        return MT_ERR_INVALID;
    memset(t, 0, sizeof *t);
    t->n = n;
    size_t cap = capacity_hint ? capacity_hint : 16;
    if (cap > SIZE_MAX / sizeof(double))
        return MT_ERR_LIMIT;
    t->row = malloc(cap * sizeof *t->row);
    t->col = malloc(cap * sizeof *t->col);
    t->val = malloc(cap * sizeof *t->val);
    if (!t->row || !t->col || !t->val) {
        sparse_triplets_free(t);
        t->n = n;
        return MT_ERR_NOMEM;
    }
    t->capacity = cap;
    return 0;
}

static int triplets_grow(sparse_triplets_t *t)
{
    if (t->capacity > SIZE_MAX / 2 / sizeof(double))
        return MT_ERR_LIMIT;
    size_t cap = t->capacity ? t->capacity * 2 : 16;
    uint32_t *r = realloc(t->row, cap * sizeof *r);
    if (!r)
        return MT_ERR_NOMEM;
    t->row = r;
    uint32_t *c = realloc(t->col, cap * sizeof *c);
    if (!c)
        return MT_ERR_NOMEM;
    t->col = c;
    double *v = realloc(t->val, cap * sizeof *v);
    if (!v)
        return MT_ERR_NOMEM;
    t->val = v;
    t->capacity = cap;
    return 0;
}

int sparse_triplets_add(sparse_triplets_t *t, uint32_t i, uint32_t j, double v)
{
    if (i >= t->n || j >= t->n)
        return MT_ERR_RANGE;
    if (t->count == t->capacity) {
        int rc = triplets_grow(t);
        if (rc)
            return rc;
    }
    if (i < j) { /* keep the lower triangle */
        uint32_t s = i;
        i = j;
        j = s;
    }
    t->row[t->count] = i;
    t->col[t->count] = j;
    t->val[t->count] = v;
    t->count++;
    return 0;
}

void sparse_triplets_free(sparse_triplets_t *t)
{
    if (!t)
        return;
    free(t->row);
    free(t->col);
    free(t->val);
    memset(t, 0, sizeof *t);
}

/* ----------------------------------------------------------------- context */

int sparse_ctx_create(sparse_ctx_t **out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_ctx_create: NULL output pointer");
    *out = NULL;
    sparse_ctx_t *ctx = calloc(1, sizeof *ctx);
    if (!ctx)
        return mt_diag_set(d, MT_ERR_NOMEM, "sparse context: out of memory");
    if (!cholmod_start(&ctx->c)) {
        int st = ctx->c.status;
        free(ctx);
        return mt_diag_set(d, MT_ERR_NOMEM, "sparse context: cholmod_start failed (status %d)", st);
    }
    /* Our messages replace CHOLMOD's printing; the handler keeps its text. */
    ctx->c.print = 0;
    ctx->c.error_handler = on_cholmod_error;
    /* Deterministic: no GPU even when CHOLMOD_USE_GPU is set in the environment. */
    ctx->c.useGPU = 0;
    /* A matrix that is not positive definite stops the supernodal
     * factorization at the failing supernode; L->minor still names the column. */
    ctx->c.quick_return_if_not_posdef = 1;
    /* Simplicial factors as LLᵀ too: CHOLMOD's LDLᵀ accepts negative pivots
     * (it only stops at an exact zero), so an indefinite matrix would pass. */
    ctx->c.final_ll = 1;
    *out = ctx;
    return 0;
}

void sparse_ctx_destroy(sparse_ctx_t **ctx)
{
    if (!ctx || !*ctx)
        return;
    cholmod_finish(&(*ctx)->c);
    free(*ctx);
    *ctx = NULL;
}

static const char *ordering_name(int ordering)
{
    switch (ordering) {
    case CHOLMOD_NATURAL:
        return "natural";
    case CHOLMOD_GIVEN:
        return "given";
    case CHOLMOD_AMD:
        return "amd";
    case CHOLMOD_METIS:
        return "metis";
    case CHOLMOD_NESDIS:
        return "nesdis";
    case CHOLMOD_COLAMD:
        return "colamd";
    case CHOLMOD_POSTORDERED:
        return "postordered";
    default:
        return "unknown";
    }
}

int sparse_ctx_set_options(sparse_ctx_t *ctx, const sparse_options_t *opt, mt_diag_t *d)
{
    if (!ctx || !opt)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_ctx_set_options: NULL argument");
    if (opt->ordering >= SPARSE_ORDER_COUNT)
        return mt_diag_set(
            d, MT_ERR_INVALID,
            "sparse options: ordering %u out of range (expected 0..%d: default, amd, "
            "metis, nesdis)",
            opt->ordering, SPARSE_ORDER_COUNT - 1);
    if (opt->kind > SPARSE_KIND_SUPERNODAL)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse options: kind %u out of range (expected 0 auto, 1 simplicial, "
                           "2 supernodal)",
                           opt->kind);
    if (opt->numeric > SPARSE_NUMERIC_CHOLMOD)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse options: numeric %u out of range (expected 0 own, 1 cholmod)",
                           opt->numeric);
    if (opt->block > 64)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse options: block %u out of range (expected 0..64)", opt->block);
    cholmod_common *c = &ctx->c;
    switch (opt->ordering) {
    case SPARSE_ORDER_DEFAULT:
        c->nmethods = 0;
        break;
    case SPARSE_ORDER_AMD:
        c->nmethods = 1;
        c->method[0].ordering = CHOLMOD_AMD;
        break;
    case SPARSE_ORDER_METIS:
        c->nmethods = 1;
        c->method[0].ordering = CHOLMOD_METIS;
        break;
    case SPARSE_ORDER_NESDIS:
        c->nmethods = 1;
        c->method[0].ordering = CHOLMOD_NESDIS;
        break;
    }
    c->postorder = 1;
    c->supernodal = opt->kind == SPARSE_KIND_SIMPLICIAL   ? CHOLMOD_SIMPLICIAL
                    : opt->kind == SPARSE_KIND_SUPERNODAL ? CHOLMOD_SUPERNODAL
                                                          : CHOLMOD_AUTO;
    ctx->opt = *opt;
    return 0;
}

/* Turns a CHOLMOD status into our code and a sentence; `what` names the
 * operation ("analyze 3021×3021"). The original status and CHOLMOD's own text
 * are kept in the message (STYLE: the original value is logged). */
static int map_status(int status, const char *what, mt_diag_t *d)
{
    const char *text = tl_message[0] ? tl_message : "no detail";
    switch (status) {
    case CHOLMOD_OK:
        return 0;
    case CHOLMOD_NOT_INSTALLED:
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "%s: CHOLMOD method not installed (status %d: %s); hint: this "
                           "libcholmod was built without it, choose another ordering",
                           what, status, text);
    case CHOLMOD_OUT_OF_MEMORY:
        return mt_diag_set(d, MT_ERR_NOMEM,
                           "%s: CHOLMOD ran out of memory (status %d: %s); hint: use a smaller "
                           "region",
                           what, status, text);
    case CHOLMOD_TOO_LARGE:
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "%s: problem too large for CHOLMOD's 32-bit indices (status %d: %s)",
                           what, status, text);
    case CHOLMOD_INVALID:
        return mt_diag_set(d, MT_ERR_INVALID, "%s: CHOLMOD refused its input (status %d: %s)", what,
                           status, text);
    case CHOLMOD_GPU_PROBLEM:
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "%s: CHOLMOD GPU failure (status %d: %s); hint: unset CHOLMOD_USE_GPU",
                           what, status, text);
    case CHOLMOD_NOT_POSDEF:
        return mt_diag_set(d, MT_ERR_INVALID, "%s: matrix is not positive definite (status %d: %s)",
                           what, status, text);
    case CHOLMOD_DSMALL:
        return mt_diag_set(d, MT_ERR_RANGE,
                           "%s: a pivot of the factor is tiny (CHOLMOD status %d: %s): the matrix "
                           "is numerically singular",
                           what, status, text);
    default:
        return mt_diag_set(d, status < 0 ? MT_ERR_INVALID : MT_ERR_RANGE,
                           "%s: unexpected CHOLMOD status %d (%s)", what, status, text);
    }
}

static void clear_last_error(cholmod_common *c)
{
    tl_status = 0;
    tl_message[0] = '\0';
    c->status = CHOLMOD_OK;
}

/* A cholmod_triplet header over the caller's arrays (no copy): uint32 and
 * int have the same representation for indices below INT_MAX, checked here. */
static int to_sparse(sparse_ctx_t *ctx, const sparse_triplets_t *t, cholmod_sparse **out,
                     mt_diag_t *d)
{
    *out = NULL;
    if (!t || (t->count && (!t->row || !t->col || !t->val)))
        return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: NULL triplets");
    if (t->n == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: empty matrix (n = 0)");
    if (t->n > (uint32_t)INT_MAX || t->count > (size_t)INT_MAX)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "sparse factor: %u×%u matrix with %zu triplets exceeds 32-bit indices",
                           t->n, t->n, t->count);
    for (size_t k = 0; k < t->count; k++) {
        if (t->row[k] >= t->n || t->col[k] >= t->n)
            return mt_diag_set(d, MT_ERR_RANGE,
                               "sparse factor: triplet %zu at (%u, %u) is outside the %u×%u matrix",
                               k, t->row[k], t->col[k], t->n, t->n);
        if (t->row[k] < t->col[k])
            return mt_diag_set(d, MT_ERR_RANGE,
                               "sparse factor: triplet %zu at (%u, %u) is above the diagonal "
                               "(expected the lower triangle; use sparse_triplets_add)",
                               k, t->row[k], t->col[k]);
        if (!isfinite(t->val[k]))
            return mt_diag_set(d, MT_ERR_INVALID,
                               "sparse factor: triplet %zu at (%u, %u) is not finite", k, t->row[k],
                               t->col[k]);
    }
    cholmod_triplet T = {
        .nrow = t->n,
        .ncol = t->n,
        .nzmax = t->count ? t->count : 1,
        .nnz = t->count,
        .i = t->row,
        .j = t->col,
        .x = t->val,
        .z = NULL,
        .stype = -1,
        .itype = CHOLMOD_INT,
        .xtype = CHOLMOD_REAL,
        .dtype = CHOLMOD_DOUBLE,
    };
    uint32_t dummy_i = 0, dummy_j = 0;
    double dummy_x = 0.0;
    if (!t->count) { /* CHOLMOD wants non-NULL arrays even for an empty matrix */
        T.i = &dummy_i;
        T.j = &dummy_j;
        T.x = &dummy_x;
    }
    clear_last_error(&ctx->c);
    cholmod_sparse *A = cholmod_triplet_to_sparse(&T, 0, &ctx->c);
    if (!A || ctx->c.status != CHOLMOD_OK) {
        int st = ctx->c.status != CHOLMOD_OK ? ctx->c.status : CHOLMOD_INVALID;
        cholmod_free_sparse(&A, &ctx->c);
        char what[96];
        snprintf(what, sizeof what, "sparse assembly %u×%u", t->n, t->n);
        return map_status(st, what, d);
    }
    *out = A;
    return 0;
}

/* A cholmod_sparse header over a caller's lower CSC (no copy), after
 * checking what CHOLMOD would otherwise trust: monotone column pointers,
 * rows in range, on or below the diagonal, strictly ascending, finite values. */
static int csc_header(const sparse_csc_t *m, cholmod_sparse *A, mt_diag_t *d)
{
    if (!m || !m->colptr || (m->n && m->colptr[m->n] && (!m->rowidx || !m->val)))
        return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: NULL CSC matrix");
    if (m->n == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: empty matrix (n = 0)");
    if (m->n > (uint32_t)INT_MAX || m->colptr[m->n] > (uint32_t)INT_MAX)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "sparse factor: %u×%u matrix with %u entries exceeds 32-bit indices",
                           m->n, m->n, m->colptr[m->n]);
    if (m->colptr[0] != 0)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: colptr[0] = %u (expected 0)",
                           m->colptr[0]);
    for (uint32_t j = 0; j < m->n; j++) {
        if (m->colptr[j + 1] < m->colptr[j])
            return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: colptr decreases at column %u",
                               j);
        for (uint32_t k = m->colptr[j]; k < m->colptr[j + 1]; k++) {
            uint32_t i = m->rowidx[k];
            if (i >= m->n || i < j || (k > m->colptr[j] && i <= m->rowidx[k - 1]))
                return mt_diag_set(
                    d, MT_ERR_RANGE,
                    "sparse factor: column %u entry %u has row %u (expected ascending rows "
                    "from %u to %u: the lower triangle)",
                    j, k - m->colptr[j], i, j, m->n - 1);
            if (!isfinite(m->val[k]))
                return mt_diag_set(d, MT_ERR_INVALID, "sparse factor: entry (%u, %u) is not finite",
                                   i, j);
        }
    }
    static const int zero_i = 0;
    static const double zero_x = 0.0;
    *A = (cholmod_sparse){
        .nrow = m->n,
        .ncol = m->n,
        .nzmax = m->colptr[m->n] ? m->colptr[m->n] : 1,
        .p = (void *)m->colptr,
        .i = m->colptr[m->n] ? (void *)m->rowidx : (void *)&zero_i,
        .nz = NULL,
        .x = m->colptr[m->n] ? (void *)m->val : (void *)&zero_x,
        .z = NULL,
        .stype = -1,
        .itype = CHOLMOD_INT,
        .xtype = CHOLMOD_REAL,
        .dtype = CHOLMOD_DOUBLE,
        .sorted = 1,
        .packed = 1,
    };
    return 0;
}

/* The numeric LLᵀ of A on a simplicial analysis by sparse_numeric.c
 * instead of cholmod_factorize: the same up-looking arithmetic on the
 * same structure (L->Perm, the column counts), into the layout CHOLMOD's
 * own factorisation leaves (packed, the diagonal first, rows ascending), so
 * that the solves, cholmod_rcond and later refactorisations read it as
 * theirs; the order of the entries of A(P, P)ᵀ is cholmod_ptranspose's, so
 * the factor is CHOLMOD's to the bit. Why: without CHOLMOD's generality
 * (LDLᵀ, A·Aᵀ, beta, complex types: a macro per entry) and with each
 * column's room from the analysis' counts (CHOLMOD's rowfac grows the
 * columns one reallocation at a time and packs them after), the numeric
 * factorisation of an arap-reach bind (with its copies) is 45.4 -> 37.8
 * million instructions at ROI 10k (docs/deformation.md "What the bind costs").
 * 1 when done, 0 to leave it to CHOLMOD (a supernodal or LDLᵀ factor, a
 * pivot that is not positive: CHOLMOD's factorisation then reports it as
 * before), negative on an error. */
static int factorize_own(sparse_ctx_t *ctx, sparse_factor_t *f, cholmod_sparse *A, mt_diag_t *d)
{
    cholmod_factor *L = f->L;
    if (ctx->opt.numeric != SPARSE_NUMERIC_OWN || L->is_super || A->stype >= 0 || !A->packed || A->xtype != CHOLMOD_REAL ||
        A->itype != CHOLMOD_INT || !L->Perm || !L->ColCount)
        return 0;
    int n = (int)f->n;
    const int *cc = L->ColCount, *perm = L->Perm, *Ap = A->p;
    if (L->xtype == CHOLMOD_PATTERN) {
        /* CHOLMOD's conversion leaves one entry a column (its rowfac then
         * grows the columns one reallocation at a time); the columns get
         * their final room here, from the analysis' counts. */
        size_t lnz = 0;
        for (int j = 0; j < n; j++)
            lnz += (size_t)cc[j];
        clear_last_error(&ctx->c);
        if (!cholmod_change_factor(CHOLMOD_REAL, 1, 0, 1, 1, L, &ctx->c) ||
            !cholmod_reallocate_factor(lnz, L, &ctx->c) || ctx->c.status != CHOLMOD_OK) {
            char what[96];
            snprintf(what, sizeof what, "sparse factorization %u×%u", f->n, f->n);
            return map_status(ctx->c.status != CHOLMOD_OK ? ctx->c.status : CHOLMOD_INVALID,
                              what, d);
        }
        int *lp = L->p;
        lp[0] = 0;
        for (int j = 0; j < n; j++)
            lp[j + 1] = lp[j] + cc[j];
    }
    if (L->xtype != CHOLMOD_REAL || !L->is_ll || L->is_super)
        return 0;
    const int *Lp = L->p;
    size_t nnz = (size_t)Ap[n];
    size_t ints = (size_t)n + 1 + nnz + 5 * (size_t)n;
    int *iw = malloc(ints * sizeof(int));
    double *xw = malloc((nnz + (size_t)n + 1) * sizeof(double));
    if (!iw || !xw) {
        free(iw), free(xw);
        return mt_diag_set(d, MT_ERR_NOMEM, "sparse factorization %u×%u: out of memory", f->n,
                           f->n);
    }
    int *Cp = iw, *Ci = Cp + n + 1, *work = Ci + nnz, *pinv = work + n, *parent = pinv + n,
        *flag = parent + n, *stack = flag + n;
    double *Cx = xw, *x = Cx + nnz;
    memset(x, 0, (size_t)n * sizeof *x);
    for (int k = 0; k < n; k++)
        pinv[perm[k]] = k;
    sparse_numeric_permute_upper(n, Ap, A->i, A->x, perm, pinv, Cp, Ci, Cx, work);
    sparse_numeric_etree(n, Cp, Ci, parent, work);
    int k = sparse_numeric_factor(n, Cp, Ci, Cx, parent, Lp, L->i, L->x, L->nz, x, flag, stack);
    free(iw), free(xw);
    if (k < n)
        return 0;
    L->minor = (size_t)n;
    return 1;
}

/* Numeric factorization of A with the analysis already in f->L. */
static int factorize(sparse_ctx_t *ctx, sparse_factor_t *f, cholmod_sparse *A, mt_diag_t *d)
{
    double t0 = mt_now();
    omp_cap_threads();
    clear_last_error(&ctx->c);
    int ok = factorize_own(ctx, f, A, d);
    if (ok < 0)
        return ok;
    if (!ok)
        ok = cholmod_factorize(A, f->L, &ctx->c);
    f->info.seconds_factorize = mt_now() - t0;
    int st = ctx->c.status;
    f->factored = 0;
    f->info.rcond = 0.0;
    if (st == CHOLMOD_NOT_POSDEF || (ok && f->L->minor < f->L->n)) {
        size_t k = f->L->minor;
        const int *perm = f->L->Perm;
        long col = (perm && k < f->L->n) ? (long)perm[k] : (long)k;
        return mt_diag_set(
            d, MT_ERR_INVALID,
            "sparse factorization %u×%u: matrix is not positive definite: the pivot "
            "of column %ld (position %zu of the fill-reducing order) is not positive "
            "(CHOLMOD status %d: %s); hint: the system is singular or indefinite "
            "there, e.g. an unconstrained region",
            f->n, f->n, col, k, st, tl_message[0] ? tl_message : "not positive definite");
    }
    if (!ok || st != CHOLMOD_OK) {
        char what[96];
        snprintf(what, sizeof what, "sparse factorization %u×%u", f->n, f->n);
        return map_status(st != CHOLMOD_OK ? st : CHOLMOD_INVALID, what, d);
    }
    f->info.supernodal = f->L->is_super ? 1 : 0;
    f->info.rcond = cholmod_rcond(f->L, &ctx->c);
    if (!f->L->is_super && f->L->is_ll && !f->rows) {
        /* At factorization, so that the per-frame solves allocate nothing. */
        /* aligned_alloc wants a multiple of the alignment: 96-byte rows, rounded up. */
        size_t bytes = sizeof(double) * SPARSE_ROWS_STRIDE * (f->n ? f->n : 1);
        f->rows = aligned_alloc(64, (bytes + 63) / 64 * 64);
        f->slot = malloc(sizeof(uint32_t) * (f->n ? f->n : 1));
        if (!f->rows || !f->slot) {
            free(f->rows), free(f->slot);
            f->rows = NULL, f->slot = NULL;
            return mt_diag_set(d, MT_ERR_NOMEM, "sparse factorization %u×%u: out of memory for the solve workspace",
                               f->n, f->n);
        }
        /* The order is the analysis' and stays with L (update_values refactors on it). */
        const int *perm = f->L->Perm;
        for (uint32_t k = 0; k < f->n; k++)
            f->slot[perm ? (uint32_t)perm[k] : k] = k;
    }
    if (!f->L->is_super && f->L->is_ll) {
        const cholmod_factor *L = f->L;
        sparse_rows_csc_t csc = {.p = L->p, .i = L->i, .nz = L->nz, .x = L->x, .n = f->n};
        if (sparse_rows_build(&csc, &f->rl))
            return mt_diag_set(d, MT_ERR_NOMEM, "sparse factorization %u×%u: out of memory for the row solves' factor",
                               f->n, f->n);
    }
    f->factored = 1;
    return 0;
}

static int cmp_int(const void *a, const void *b)
{
    int x = *(const int *)a, y = *(const int *)b;
    return (x > y) - (x < y);
}

/* Fill-reducing ordering of the compressed node graph (block×block blocks),
 * expanded to the scalar permutation `perm` (n entries). */
static int block_ordering(sparse_ctx_t *ctx, cholmod_sparse *A, uint32_t b, int *perm, mt_diag_t *d)
{
    cholmod_common *c = &ctx->c;
    const size_t n = A->nrow, nb = n / b;
    const int *Ap = A->p, *Ai = A->i;
    int *mark = malloc(nb * sizeof *mark);
    int *cp = malloc((nb + 1) * sizeof *cp);
    int *ci = NULL, *cperm = NULL, *cparent = NULL, *cmember = NULL;
    cholmod_sparse *C = NULL;
    int rc = 0;
    if (!mark || !cp) {
        rc = mt_diag_set(d, MT_ERR_NOMEM, "sparse analysis: out of memory");
        goto done;
    }
    /* Count, then fill, the distinct row nodes of each column node. */
    for (size_t k = 0; k < nb; k++)
        mark[k] = -1;
    cp[0] = 0;
    for (size_t J = 0; J < nb; J++) {
        int cnt = 0;
        for (size_t j = J * b; j < (J + 1) * b; j++)
            for (int k = Ap[j]; k < Ap[j + 1]; k++) {
                int I = Ai[k] / (int)b;
                if (mark[I] != (int)J) {
                    mark[I] = (int)J;
                    cnt++;
                }
            }
        cp[J + 1] = cp[J] + cnt;
    }
    ci = malloc(((size_t)cp[nb] ? (size_t)cp[nb] : 1) * sizeof *ci);
    cperm = malloc(nb * sizeof *cperm);
    if (!ci || !cperm) {
        rc = mt_diag_set(d, MT_ERR_NOMEM, "sparse analysis: out of memory");
        goto done;
    }
    for (size_t k = 0; k < nb; k++)
        mark[k] = -1;
    for (size_t J = 0; J < nb; J++) {
        int at = cp[J];
        for (size_t j = J * b; j < (J + 1) * b; j++)
            for (int k = Ap[j]; k < Ap[j + 1]; k++) {
                int I = Ai[k] / (int)b;
                if (mark[I] != (int)J) {
                    mark[I] = (int)J;
                    ci[at++] = I;
                }
            }
        qsort(ci + cp[J], (size_t)(cp[J + 1] - cp[J]), sizeof *ci, cmp_int);
    }
    cholmod_sparse Ch = {
        .nrow = nb,
        .ncol = nb,
        .nzmax = cp[nb] ? (size_t)cp[nb] : 1,
        .p = cp,
        .i = ci,
        .nz = NULL,
        .x = NULL,
        .z = NULL,
        .stype = -1,
        .itype = CHOLMOD_INT,
        .xtype = CHOLMOD_PATTERN,
        .dtype = CHOLMOD_DOUBLE,
        .sorted = 1,
        .packed = 1,
    };
    C = &Ch;
    clear_last_error(c);
    int ok;
    switch (ctx->opt.ordering) {
    case SPARSE_ORDER_METIS:
        ok = cholmod_metis(C, NULL, 0, 1, cperm, c);
        break;
    case SPARSE_ORDER_NESDIS:
        cparent = malloc(nb * sizeof *cparent);
        cmember = malloc(nb * sizeof *cmember);
        ok = cparent && cmember &&
             cholmod_nested_dissection(C, NULL, 0, cperm, cparent, cmember, c) >= 0;
        break;
    default:
        ok = cholmod_amd(C, NULL, 0, cperm, c);
        break;
    }
    if (!ok || c->status != CHOLMOD_OK) {
        char what[96];
        snprintf(what, sizeof what, "sparse ordering of the %zu-node block graph", nb);
        rc = map_status(c->status != CHOLMOD_OK ? c->status : CHOLMOD_OUT_OF_MEMORY, what, d);
        goto done;
    }
    for (size_t k = 0; k < nb; k++)
        for (size_t r = 0; r < b; r++)
            perm[k * b + r] = cperm[k] * (int)b + (int)r;
done:
    free(mark);
    free(cp);
    free(ci);
    free(cperm);
    free(cparent);
    free(cmember);
    return rc;
}

/* ------------------------------------------------- symbolic analysis cache */

/* The same part is often bound again with the same mesh connectivity: the
 * prebinding's re-bind of a part after a grab, the deformed pose taken as
 * the new rest shape, a solver switched. The ordering and the symbolic
 * factorization depend only on the pattern and the options (AMD: about a
 * fifth of an arap-reach bind, 27.5 of 140 M instructions at ROI 10k, 2.7 of
 * 11.5 at 1k), so the last few symbolic factors are kept, process-wide
 * (prebind jobs run on worker threads), keyed by the exact lower pattern and
 * the options. A hit copies the symbolic factor: the numeric factorization
 * that follows is the same arithmetic on the same structure, so the factor
 * is the same bits as a fresh analysis would give. Bounded in entries and
 * bytes, oldest out first. */
/* More entries than a figure has parts: re-prebinding every part in turn
 * (the volume correction switched on) must not push each out before its turn. */
enum { ANALYSIS_CACHE_ENTRIES = 32 };
#define ANALYSIS_CACHE_BYTES ((size_t)32 << 20)

typedef struct analysis_entry {
    uint32_t n;
    sparse_options_t opt;
    int *pat_p, *pat_i; /* n+1 and pat_p[n] */
    cholmod_factor *L;  /* symbolic (xtype pattern), allocated with g_cache_c */
    size_t nonzeros, bytes;
    double flops;
    const char *ordering;
    uint64_t used; /* g_cache_clock at the last hit or insert */
} analysis_entry_t;

static pthread_mutex_t g_cache_lock = PTHREAD_MUTEX_INITIALIZER;
static analysis_entry_t g_cache[ANALYSIS_CACHE_ENTRIES];
static size_t g_cache_bytes;
static uint64_t g_cache_clock;
static cholmod_common g_cache_c; /* only for the entries' own copies, under g_cache_lock */
static int g_cache_started;      /* 1 started, -1 cholmod_start failed: no cache */

static void entry_free(analysis_entry_t *e)
{
    if (e->L)
        cholmod_free_factor(&e->L, &g_cache_c);
    free(e->pat_p);
    free(e->pat_i);
    g_cache_bytes -= e->bytes;
    memset(e, 0, sizeof *e);
}

void sparse_analysis_cache_clear(void)
{
    pthread_mutex_lock(&g_cache_lock);
    for (int k = 0; k < ANALYSIS_CACHE_ENTRIES; k++)
        if (g_cache[k].L)
            entry_free(&g_cache[k]);
    pthread_mutex_unlock(&g_cache_lock);
}

static int same_key(const analysis_entry_t *e, const sparse_factor_t *f, const sparse_options_t *opt)
{
    return e->L && e->n == f->n && e->opt.ordering == opt->ordering && e->opt.kind == opt->kind &&
           e->opt.block == opt->block && e->pat_p[f->n] == f->pat_p[f->n] &&
           memcmp(e->pat_p, f->pat_p, ((size_t)f->n + 1) * sizeof(int)) == 0 &&
           memcmp(e->pat_i, f->pat_i, (size_t)f->pat_p[f->n] * sizeof(int)) == 0;
}

/* On a hit, f->L becomes a copy of the cached symbolic factor (1); 0 on a
 * miss or when the copy fails (the caller then analyses). */
static int cache_lookup(sparse_ctx_t *ctx, sparse_factor_t *f)
{
    int hit = 0;
    pthread_mutex_lock(&g_cache_lock);
    for (int k = 0; k < ANALYSIS_CACHE_ENTRIES && !hit; k++) {
        analysis_entry_t *e = &g_cache[k];
        if (!same_key(e, f, &ctx->opt))
            continue;
        f->L = cholmod_copy_factor(e->L, &ctx->c);
        if (f->L) {
            e->used = ++g_cache_clock;
            f->info.nonzeros = e->nonzeros;
            f->info.flops = e->flops;
            f->info.ordering = e->ordering;
            hit = 1;
        }
    }
    pthread_mutex_unlock(&g_cache_lock);
    if (!hit)
        clear_last_error(&ctx->c); /* a failed copy is not this analysis' error */
    return hit;
}

/* Keeps a copy of f's fresh symbolic factor (simplicial only: a
 * supernodal symbolic factor is not worth the risk of a partial copy). A
 * failure to keep it is not an error. */
static void cache_insert(const sparse_ctx_t *ctx, const sparse_factor_t *f)
{
    if (f->L->is_super || f->L->xtype != CHOLMOD_PATTERN)
        return;
    size_t nnz = (size_t)f->pat_p[f->n];
    size_t bytes = ((size_t)f->n + 1 + nnz) * sizeof(int) + (size_t)f->n * 4 * sizeof(int);
    if (bytes > ANALYSIS_CACHE_BYTES)
        return;
    pthread_mutex_lock(&g_cache_lock);
    if (!g_cache_started) {
        g_cache_started = cholmod_start(&g_cache_c) ? 1 : -1;
        g_cache_c.print = 0;
        g_cache_c.error_handler = on_cholmod_error;
    }
    if (g_cache_started < 0)
        goto out;
    for (int k = 0; k < ANALYSIS_CACHE_ENTRIES; k++)
        if (same_key(&g_cache[k], f, &ctx->opt)) /* another thread's, meanwhile */
            goto out;
    for (;;) { /* evict the least recently used until one slot and the bytes are free */
        int oldest = -1, empty = -1;
        for (int k = 0; k < ANALYSIS_CACHE_ENTRIES; k++) {
            if (!g_cache[k].L)
                empty = empty < 0 ? k : empty;
            else if (oldest < 0 || g_cache[k].used < g_cache[oldest].used)
                oldest = k;
        }
        if (empty >= 0 && g_cache_bytes + bytes <= ANALYSIS_CACHE_BYTES) {
            analysis_entry_t *e = &g_cache[empty];
            e->pat_p = malloc(((size_t)f->n + 1) * sizeof(int));
            e->pat_i = malloc((nnz ? nnz : 1) * sizeof(int));
            e->L = cholmod_copy_factor(f->L, &g_cache_c);
            if (!e->pat_p || !e->pat_i || !e->L) {
                entry_free(e);
                goto out;
            }
            memcpy(e->pat_p, f->pat_p, ((size_t)f->n + 1) * sizeof(int));
            memcpy(e->pat_i, f->pat_i, nnz * sizeof(int));
            e->n = f->n;
            e->opt = ctx->opt;
            e->nonzeros = f->info.nonzeros;
            e->flops = f->info.flops;
            e->ordering = f->info.ordering;
            e->bytes = bytes;
            e->used = ++g_cache_clock;
            g_cache_bytes += bytes;
            goto out;
        }
        entry_free(&g_cache[oldest]);
    }
out:
    pthread_mutex_unlock(&g_cache_lock);
}

/* Symbolic analysis: CHOLMOD's own ordering, or the block ordering given. */
static int analyze(sparse_ctx_t *ctx, sparse_factor_t *f, cholmod_sparse *A, mt_diag_t *d)
{
    cholmod_common *c = &ctx->c;
    uint32_t b = ctx->opt.block;
    int *perm = NULL;
    const char *perm_label = NULL;
    double t0 = mt_now();
    if (cache_lookup(ctx, f)) {
        f->info.analysis_reused = 1;
        f->info.seconds_analyze = mt_now() - t0;
        return 0;
    }
    if (b > 1 && f->n % b == 0) {
        perm_label = ctx->opt.ordering == SPARSE_ORDER_METIS    ? "metis (node graph)"
                     : ctx->opt.ordering == SPARSE_ORDER_NESDIS ? "nesdis (node graph)"
                                                                : "amd (node graph)";
        perm = malloc((size_t)f->n * sizeof *perm);
        if (!perm)
            return mt_diag_set(d, MT_ERR_NOMEM, "sparse analysis: out of memory");
        int rc = block_ordering(ctx, A, b, perm, d);
        if (rc) {
            free(perm);
            return rc;
        }
    }
    int nm = c->nmethods, ord = c->method[0].ordering;
    if (perm) {
        c->nmethods = 1;
        c->method[0].ordering = CHOLMOD_GIVEN;
    }
    clear_last_error(c);
    f->L = cholmod_analyze_p(A, perm, NULL, 0, c);
    c->nmethods = nm;
    c->method[0].ordering = ord;
    free(perm);
    f->info.seconds_analyze = mt_now() - t0;
    if (!f->L || c->status != CHOLMOD_OK) {
        char what[96];
        snprintf(what, sizeof what, "sparse analysis %u×%u", f->n, f->n);
        return map_status(c->status != CHOLMOD_OK ? c->status : CHOLMOD_INVALID, what, d);
    }
    f->info.nonzeros = (size_t)c->lnz;
    f->info.flops = c->fl;
    f->info.ordering = perm_label ? perm_label : ordering_name(f->L->ordering);
    f->info.analysis_reused = 0;
    cache_insert(ctx, f);
    return 0;
}

/* Analyze + factorize A (a header or CHOLMOD's own matrix, not kept). */
static int create_from(sparse_ctx_t *ctx, cholmod_sparse *A, double seconds_convert,
                       sparse_factor_t **out, mt_diag_t *d)
{
    sparse_factor_t *f = calloc(1, sizeof *f);
    if (!f)
        return mt_diag_set(d, MT_ERR_NOMEM, "sparse factor: out of memory");
    f->n = (uint32_t)A->nrow;
    f->info.n = f->n;
    f->info.seconds_convert = seconds_convert;
    const int *Ap = A->p;
    size_t nnz = (size_t)Ap[f->n];
    f->pat_p = malloc(((size_t)f->n + 1) * sizeof *f->pat_p);
    f->pat_i = malloc((nnz ? nnz : 1) * sizeof *f->pat_i);
    if (!f->pat_p || !f->pat_i) {
        sparse_factor_destroy(ctx, &f);
        return mt_diag_set(d, MT_ERR_NOMEM, "sparse factor: out of memory");
    }
    memcpy(f->pat_p, A->p, ((size_t)f->n + 1) * sizeof *f->pat_p);
    memcpy(f->pat_i, A->i, nnz * sizeof *f->pat_i);
    int rc = analyze(ctx, f, A, d);
    if (!rc)
        rc = factorize(ctx, f, A, d);
    if (rc) {
        sparse_factor_destroy(ctx, &f);
        return rc;
    }
    *out = f;
    return 0;
}

static int update_from(sparse_ctx_t *ctx, sparse_factor_t *f, cholmod_sparse *A, mt_diag_t *d)
{
    const int *p1 = A->p, *i1 = A->i;
    int same = A->nrow == f->n && p1[f->n] == f->pat_p[f->n] &&
               memcmp(f->pat_p, p1, ((size_t)f->n + 1) * sizeof(int)) == 0 &&
               memcmp(f->pat_i, i1, (size_t)p1[f->n] * sizeof(int)) == 0;
    if (!same)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse_factor_update_values: the nonzero pattern differs from the "
                           "analysed one (%d vs %d entries); create a new factor instead",
                           p1[f->n], f->pat_p[f->n]);
    return factorize(ctx, f, A, d);
}

int sparse_factor_create(sparse_ctx_t *ctx, const sparse_triplets_t *lower, sparse_factor_t **out,
                         mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_factor_create: NULL output pointer");
    *out = NULL;
    if (!ctx)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_factor_create: NULL context");
    double t0 = mt_now();
    cholmod_sparse *A = NULL;
    int rc = to_sparse(ctx, lower, &A, d);
    if (rc)
        return rc;
    rc = create_from(ctx, A, mt_now() - t0, out, d);
    cholmod_free_sparse(&A, &ctx->c);
    return rc;
}

int sparse_factor_create_csc(sparse_ctx_t *ctx, const sparse_csc_t *lower, sparse_factor_t **out,
                             mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_factor_create_csc: NULL output pointer");
    *out = NULL;
    if (!ctx)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_factor_create_csc: NULL context");
    double t0 = mt_now();
    cholmod_sparse A;
    int rc = csc_header(lower, &A, d);
    if (rc)
        return rc;
    return create_from(ctx, &A, mt_now() - t0, out, d);
}

int sparse_factor_update_values(sparse_ctx_t *ctx, sparse_factor_t *f,
                                const sparse_triplets_t *lower, mt_diag_t *d)
{
    if (!ctx || !f || !f->L)
        return mt_diag_set(d, MT_ERR_USAGE, "sparse_factor_update_values: no factor to update");
    if (!lower || lower->n != f->n)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse_factor_update_values: matrix is %u×%u, the factor is %u×%u",
                           lower ? lower->n : 0, lower ? lower->n : 0, f->n, f->n);
    cholmod_sparse *A = NULL;
    int rc = to_sparse(ctx, lower, &A, d);
    if (rc)
        return rc;
    rc = update_from(ctx, f, A, d);
    cholmod_free_sparse(&A, &ctx->c);
    return rc;
}

int sparse_factor_update_csc(sparse_ctx_t *ctx, sparse_factor_t *f, const sparse_csc_t *lower,
                             mt_diag_t *d)
{
    if (!ctx || !f || !f->L)
        return mt_diag_set(d, MT_ERR_USAGE, "sparse_factor_update_csc: no factor to update");
    if (!lower || lower->n != f->n)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse_factor_update_csc: matrix is %u×%u, the factor is %u×%u",
                           lower ? lower->n : 0, lower ? lower->n : 0, f->n, f->n);
    cholmod_sparse A;
    int rc = csc_header(lower, &A, d);
    if (rc)
        return rc;
    return update_from(ctx, f, &A, d);
}

int sparse_factor_solve(sparse_ctx_t *ctx, sparse_factor_t *f, const double *b, double *x,
                        uint32_t nrhs, mt_diag_t *d)
{
    if (!ctx || !f || !f->L || !f->factored)
        return mt_diag_set(d, MT_ERR_USAGE,
                           "sparse_factor_solve: no valid factorization (solve before a successful "
                           "factorization)");
    if (!b || !x || nrhs == 0)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "sparse_factor_solve: NULL vector or zero right-hand sides");
    if ((size_t)nrhs > SIZE_MAX / f->n / sizeof(double))
        return mt_diag_set(d, MT_ERR_LIMIT, "sparse_factor_solve: %u right-hand sides is too many",
                           nrhs);
    size_t len = (size_t)f->n * nrhs;
    /* A header over the caller's b: CHOLMOD reads B and writes X, its own. */
    cholmod_dense B = {
        .nrow = f->n,
        .ncol = nrhs,
        .nzmax = len,
        .d = f->n,
        .x = (void *)b,
        .z = NULL,
        .xtype = CHOLMOD_REAL,
        .dtype = CHOLMOD_DOUBLE,
    };
    solve_ws_t *ws = &f->ws[nrhs == 1 ? 0 : 1];
    omp_cap_threads();
    clear_last_error(&ctx->c);
    int ok = cholmod_solve2(CHOLMOD_A, f->L, &B, NULL, &ws->X, NULL, &ws->Y, &ws->E, &ctx->c);
    if (!ok || ctx->c.status != CHOLMOD_OK || !ws->X) {
        char what[96];
        snprintf(what, sizeof what, "sparse solve %u×%u with %u right-hand sides", f->n, f->n,
                 nrhs);
        return map_status(ctx->c.status != CHOLMOD_OK ? ctx->c.status : CHOLMOD_INVALID, what, d);
    }
    memcpy(x, ws->X->x, len * sizeof(double));
    return 0;
}

int sparse_factor_solve_rows(sparse_ctx_t *ctx, sparse_factor_t *f, const double *b, double *x, uint32_t nrhs,
                             mt_diag_t *d)
{
    if (!f || !f->L || !f->factored || !f->rows || !f->slot || !f->rl.val || nrhs == 0 || nrhs > SPARSE_ROWS_MAX)
        return sparse_factor_solve(ctx, f, b, x, nrhs, d);
    if (!b || !x)
        return mt_diag_set(d, MT_ERR_INVALID, "sparse_factor_solve_rows: NULL vector");
    sparse_rows_solve(&f->rl, f->slot, f->rows, b, x, nrhs);
    return 0;
}

uint32_t sparse_factor_size(const sparse_factor_t *f)
{
    return f ? f->n : 0;
}

size_t sparse_factor_nonzeros(const sparse_factor_t *f)
{
    return f ? f->info.nonzeros : 0;
}

void sparse_factor_get_info(const sparse_factor_t *f, sparse_factor_info_t *out)
{
    if (!out)
        return;
    if (!f) {
        memset(out, 0, sizeof *out);
        out->ordering = "none";
        return;
    }
    *out = f->info;
    if (!out->ordering)
        out->ordering = "none";
}

void sparse_factor_destroy(sparse_ctx_t *ctx, sparse_factor_t **f)
{
    if (!f || !*f)
        return;
    sparse_factor_t *p = *f;
    if (ctx) {
        for (int k = 0; k < 2; k++) {
            cholmod_free_dense(&p->ws[k].X, &ctx->c);
            cholmod_free_dense(&p->ws[k].Y, &ctx->c);
            cholmod_free_dense(&p->ws[k].E, &ctx->c);
        }
        cholmod_free_factor(&p->L, &ctx->c);
    }
    free(p->pat_p);
    free(p->pat_i);
    free(p->rows);
    free(p->slot);
    sparse_rows_free(&p->rl);
    free(p);
    *f = NULL;
}

const char *sparse_blas_name(void)
{
    /* OpenBLAS exports openblas_get_config; the reference BLAS does not. */
    typedef char *(*config_fn)(void);
    void *sym = dlsym(RTLD_DEFAULT, "openblas_get_config");
    if (sym) {
        static _Thread_local char name[160];
        config_fn fn;
        memcpy(&fn, &sym, sizeof fn);
        snprintf(name, sizeof name, "openblas (%s)", fn());
        return name;
    }
    if (dlsym(RTLD_DEFAULT, "dgemm_"))
        return "reference (or another BLAS without openblas_get_config)";
    return "unknown";
}
