/* The "arap" solver: local/global iterations over one per-coordinate Cholesky factor. */
#include "solver/arap.h"

#include "core/clock.h"
#include "solver/polar.h"
#include "solver/solver_common.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Costs (a one-off timing harness, 2-core reference machine, medians;
 * `morphtable bench deform --solver arap` reproduces the bind and
 * per-iteration figures, a Dijkstra ball on armadillo with ROI/100 handle
 * vertices): ROI 10k, 4.3 ms per iteration on one thread (local 2.8 ms:
 * covariances, polar3_rotation, right-hand side parts; global 1.6 ms: gather,
 * CHOLMOD solve with 3 columns, scatter) and 3.3 ms on two (local 1.7 ms);
 * CGAL 5.5's ARAP needs 10.8 ms per iteration on the same kind of ROI
 * (DESIGN §10). Bind (weights, assembly, analyze, factorize) is ~25 ms.
 *
 * The right-hand side b_i = ½ R_i dw_i + ½ Σ_j R_j w_ij e_ij is split so that
 * the local step of vertex j writes R_j w_ji e_ji into its own CSR entries
 * and the global step only gathers them through the reverse-edge index: the
 * parallel part is one phase per iteration (one fork-join), and no two
 * threads ever write the same memory. */

/* Tie-break for rank-deficient cells. A cell whose edges are collinear (a
 * ring vertex with one or two ROI neighbours) does not determine its
 * rotation about their line; polar3_rotation would pick one of the maximisers
 * arbitrarily, and at rest that could be a non-identity rotation. Adding
 * τ_i R_i^prev to the covariance, τ_i = ARAP_TIE_BREAK × Σ_j w_ij |p_i − p_j|²,
 * picks the maximiser nearest the previous rotation. It leaves every
 * non-degenerate fixed point exactly in place: if R = polar(M) then
 * M + τR = R(S + τI) has the same polar rotation. */
#define ARAP_TIE_BREAK 1e-7

typedef struct arap_state arap_state_t;

typedef struct arap_worker {
    arap_state_t *st;
    pthread_t thread;
    uint32_t begin, end; /* vertex range of the local step */
} arap_worker_t;

struct arap_state {
    lap_system_t sys;
    double *we;  /* 3 per CSR entry k = (i, j): w_ij (p_i − p_j) */
    double *dw;  /* 3 per vertex: Σ_j w_ij (p_i − p_j), the weighted rest Laplacian */
    double *tie; /* per vertex: τ_i (above) */
    double *x;   /* n×3: current positions */
    double *rot; /* 9 per vertex: R_i, column-major */
    double *c;   /* 3 per CSR entry k = (i, j) with j FREE: R_i w_ij (p_i − p_j) */
    double *h;   /* 3 per vertex: R_i dw_i */
    double *b;   /* n_free×3 column-major: right-hand side, then solution */
    uint32_t iterations;
    double tolerance;

    uint32_t nthreads;                       /* local-step threads, the caller included */
    arap_worker_t workers[ARAP_MAX_THREADS]; /* [0] is the caller's share */
    pthread_mutex_t mu;
    pthread_cond_t go, done;
    uint64_t generation;
    uint32_t pending;
    int quit, sync_ready;

    mt_solver_stats_t stats;
    arap_info_t info;
};

/* ---- local step ------------------------------------------------------------ */

/* Rotations of vertices [begin, end) from the current positions, and their
 * parts of the next right-hand side (h_i = R_i dw_i and the c entries that
 * the free neighbours gather). Reads x and the other vertices' nothing, writes
 * only its own vertices' rot, h and CSR entries: ranges run in parallel. */
static void local_range(arap_state_t *st, uint32_t begin, uint32_t end)
{
    const lap_system_t *s = &st->sys;
    const uint32_t *off = s->nbr_offset, *nbr = s->nbr;
    const uint8_t *role = s->role;
    for (uint32_t i = begin; i < end; i++) {
        double *r = st->rot + 9 * (size_t)i;
        const double *xi = st->x + 3 * (size_t)i;
        double m[9], tau = st->tie[i];
        for (int k = 0; k < 9; k++)
            m[k] = tau * r[k];
        /* M = Σ_j (x'_i − x'_j)(w_ij e_ij)ᵀ: column c gets e' × we[c]. */
        for (uint32_t k = off[i]; k < off[i + 1]; k++) {
            const double *xj = st->x + 3 * (size_t)nbr[k];
            const double *we = st->we + 3 * (size_t)k;
            double e0 = xi[0] - xj[0], e1 = xi[1] - xj[1], e2 = xi[2] - xj[2];
            for (int col = 0; col < 3; col++) {
                m[3 * col] += e0 * we[col];
                m[3 * col + 1] += e1 * we[col];
                m[3 * col + 2] += e2 * we[col];
            }
        }
        polar3_rotation(m, r, NULL);
        if (role[i] == MT_SOLVER_FREE) {
            const double *dw = st->dw + 3 * (size_t)i;
            double *h = st->h + 3 * (size_t)i;
            for (int k = 0; k < 3; k++)
                h[k] = r[k] * dw[0] + r[3 + k] * dw[1] + r[6 + k] * dw[2];
        }
        for (uint32_t k = off[i]; k < off[i + 1]; k++) {
            if (role[nbr[k]] != MT_SOLVER_FREE)
                continue; /* only free rows gather */
            const double *we = st->we + 3 * (size_t)k;
            double *c = st->c + 3 * (size_t)k;
            for (int q = 0; q < 3; q++)
                c[q] = r[q] * we[0] + r[3 + q] * we[1] + r[6 + q] * we[2];
        }
    }
}

static void *worker_main(void *arg)
{
    arap_worker_t *w = arg;
    arap_state_t *st = w->st;
    uint64_t seen = 0;
    pthread_mutex_lock(&st->mu);
    for (;;) {
        while (st->generation == seen && !st->quit)
            pthread_cond_wait(&st->go, &st->mu);
        if (st->quit)
            break;
        seen = st->generation;
        pthread_mutex_unlock(&st->mu);
        local_range(st, w->begin, w->end);
        pthread_mutex_lock(&st->mu);
        if (--st->pending == 0)
            pthread_cond_signal(&st->done);
    }
    pthread_mutex_unlock(&st->mu);
    return NULL;
}

/* Fork-join over the persistent workers: no thread creation, no allocation. */
static void local_step(arap_state_t *st)
{
    if (st->nthreads <= 1) {
        local_range(st, 0, st->sys.n);
        return;
    }
    pthread_mutex_lock(&st->mu);
    st->pending = st->nthreads - 1;
    st->generation++;
    pthread_cond_broadcast(&st->go);
    pthread_mutex_unlock(&st->mu);
    local_range(st, st->workers[0].begin, st->workers[0].end);
    pthread_mutex_lock(&st->mu);
    while (st->pending > 0)
        pthread_cond_wait(&st->done, &st->mu);
    pthread_mutex_unlock(&st->mu);
}

/* ---- global step ----------------------------------------------------------- */

/* b_i = Σ_j w_ij/2 (R_i + R_j) e_ij = ½ R_i dw_i + ½ Σ_j R_j w_ij e_ij, where
 * R_j w_ij e_ij = −c at j's entry for i (rev), plus the constraint terms. */
static int global_step(arap_state_t *st, double *max_step, mt_diag_t *d)
{
    lap_system_t *s = &st->sys;
    uint32_t nf = s->n_free;
    for (uint32_t r = 0; r < nf; r++) {
        uint32_t i = s->free_vertex[r];
        const double *h = st->h + 3 * (size_t)i;
        double bx = h[0], by = h[1], bz = h[2];
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            const double *c = st->c + 3 * (size_t)s->rev[k];
            bx -= c[0], by -= c[1], bz -= c[2];
        }
        st->b[r] = 0.5 * bx, st->b[nf + r] = 0.5 * by, st->b[2 * (size_t)nf + r] = 0.5 * bz;
    }
    lap_system_add_constraint_terms(s, st->x, st->b);
    return lap_system_solve(s, st->b, st->x, max_step, d);
}

/* ---- state ----------------------------------------------------------------- */

void arap_reset(void *state)
{
    arap_state_t *st = state;
    if (!st)
        return;
    const lap_system_t *s = &st->sys;
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (uint32_t i = 0; i < s->n; i++) {
        memcpy(st->rot + 9 * (size_t)i, eye, sizeof eye);
        memcpy(st->x + 3 * (size_t)i, s->rest + 3 * (size_t)i, 3 * sizeof(double));
        memcpy(st->h + 3 * (size_t)i, st->dw + 3 * (size_t)i, 3 * sizeof(double));
    }
    uint32_t m = s->nbr_offset[s->n];
    memcpy(st->c, st->we, 3 * sizeof(double) * m);
}

static void arap_release(void *state)
{
    arap_state_t *st = state;
    if (!st)
        return;
    if (st->sync_ready) {
        pthread_mutex_lock(&st->mu);
        st->quit = 1;
        pthread_cond_broadcast(&st->go);
        pthread_mutex_unlock(&st->mu);
        for (uint32_t t = 1; t < st->nthreads; t++)
            pthread_join(st->workers[t].thread, NULL);
        pthread_cond_destroy(&st->go);
        pthread_cond_destroy(&st->done);
        pthread_mutex_destroy(&st->mu);
    }
    lap_system_free(&st->sys);
    free(st->we);
    free(st->dw);
    free(st->tie);
    free(st->x);
    free(st->rot);
    free(st->c);
    free(st->h);
    free(st->b);
    free(st);
}

/* Splits the vertices into `nt` ranges of about equal work (a vertex costs a
 * polar decomposition plus its CSR entries) and starts nt−1 workers; a thread
 * that cannot be created just leaves fewer of them. */
static void start_threads(arap_state_t *st, uint32_t nt)
{
    const lap_system_t *s = &st->sys;
    st->nthreads = 1;
    st->workers[0] = (arap_worker_t){.st = st, .begin = 0, .end = s->n};
    if (nt <= 1)
        return;
    if (pthread_mutex_init(&st->mu, NULL) != 0)
        return;
    if (pthread_cond_init(&st->go, NULL) != 0) {
        pthread_mutex_destroy(&st->mu);
        return;
    }
    if (pthread_cond_init(&st->done, NULL) != 0) {
        pthread_cond_destroy(&st->go);
        pthread_mutex_destroy(&st->mu);
        return;
    }
    st->sync_ready = 1;
    /* Work of vertex i ~ 8 + its neighbour count (a polar costs about as much
     * as eight covariance terms). */
    double total = 8.0 * s->n + s->nbr_offset[s->n], acc = 0.0;
    uint32_t bounds[ARAP_MAX_THREADS + 1], t = 1;
    bounds[0] = 0;
    for (uint32_t i = 0; i < s->n && t < nt; i++) {
        acc += 8.0 + (s->nbr_offset[i + 1] - s->nbr_offset[i]);
        if (acc >= total * t / nt)
            bounds[t++] = i + 1;
    }
    while (t <= nt)
        bounds[t++] = s->n;
    st->workers[0].end = bounds[1];
    for (uint32_t k = 1; k < nt; k++) {
        arap_worker_t *w = &st->workers[st->nthreads];
        *w = (arap_worker_t){.st = st, .begin = bounds[k], .end = bounds[k + 1]};
        if (pthread_create(&w->thread, NULL, worker_main, w) != 0) {
            /* Give this range (and the rest) to the caller's share. */
            w->begin = w->end = 0;
            st->workers[st->nthreads - 1].end = s->n;
            break;
        }
        st->nthreads++;
    }
    if (st->nthreads == 1)
        st->workers[0].end = s->n;
}

static int arap_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state,
                     char *err, size_t err_len)
{
    mt_diag_t d = {{0}};
    mt_solver_options_t o;
    int rc = solver_bind_begin("arap", state, opt, &o, err, err_len);
    if (rc)
        return rc;
    if (o.iterations > ARAP_MAX_ITERATIONS)
        return solver_fail(err, err_len, MT_ERR_RANGE,
                           "arap bind: options.iterations = %u is over the limit of %u per solve",
                           o.iterations, ARAP_MAX_ITERATIONS);
    arap_state_t *st = calloc(1, sizeof *st);
    if (!st)
        return solver_fail(err, err_len, MT_ERR_NOMEM, "arap bind: out of memory");
    rc = lap_system_bind(&st->sys, roi, MT_SOLVER_WEIGHTS_COTAN, &d);
    if (rc) {
        mt_diag_prefix(&d, "arap bind");
        free(st);
        return solver_error(err, err_len, &d, rc);
    }
    double t0 = mt_now();
    lap_system_t *s = &st->sys;
    uint32_t n = s->n, m = s->nbr_offset[n];
    st->we = malloc(sizeof(double) * 3 * (m ? m : 1));
    st->c = malloc(sizeof(double) * 3 * (m ? m : 1));
    st->dw = malloc(sizeof(double) * 3 * n);
    st->tie = malloc(sizeof(double) * n);
    st->x = malloc(sizeof(double) * 3 * n);
    st->rot = malloc(sizeof(double) * 9 * n);
    st->h = malloc(sizeof(double) * 3 * n);
    st->b = malloc(sizeof(double) * 3 * (s->n_free ? s->n_free : 1));
    if (!st->we || !st->c || !st->dw || !st->tie || !st->x || !st->rot || !st->h || !st->b) {
        arap_release(st);
        return solver_fail(err, err_len, MT_ERR_NOMEM,
                           "arap bind: out of memory for a ROI of %u vertices", n);
    }
    for (uint32_t i = 0; i < n; i++) {
        const double *pi = s->rest + 3 * (size_t)i;
        double dw[3] = {0, 0, 0}, e2 = 0.0;
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            const double *pj = s->rest + 3 * (size_t)s->nbr[k];
            double w = s->w[k];
            for (int q = 0; q < 3; q++) {
                double e = pi[q] - pj[q];
                st->we[3 * (size_t)k + q] = w * e;
                dw[q] += w * e;
                e2 += w * e * e;
            }
        }
        memcpy(st->dw + 3 * (size_t)i, dw, sizeof dw);
        st->tie[i] = ARAP_TIE_BREAK * e2;
    }
    arap_reset(st);
    st->iterations = o.iterations ? o.iterations : ARAP_DEFAULT_ITERATIONS;
    st->tolerance = 0.0;
    uint32_t nt = o.threads ? o.threads : 1;
    if (nt > ARAP_MAX_THREADS)
        nt = ARAP_MAX_THREADS;
    while (nt > 1 && n / nt < ARAP_MIN_VERTICES_PER_THREAD)
        nt--;
    start_threads(st, nt);

    lap_system_stats(s, &st->stats);
    st->stats.seconds_assemble += mt_now() - t0;
    st->info.n = n;
    st->info.n_free = s->n_free;
    st->info.threads = st->nthreads;
    st->info.weights = s->weight_info;
    *state = st;
    return 0;
}

static int arap_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    arap_state_t *st = state;
    mt_diag_t d = {{0}};
    int rc = solver_check_solve("arap", st, st ? st->sys.handle_count : 0, t, out, err, err_len);
    if (rc)
        return rc;
    lap_system_t *s = &st->sys;
    if (lap_system_set_constraints(s, t, st->x))
        return solver_fail(err, err_len, MT_ERR_INVALID,
                           "arap solve: a handle translation is not finite");
    double t_local = 0.0, t_global = 0.0, step = 0.0;
    uint32_t it = 0;
    while (it < st->iterations) {
        double t0 = mt_now();
        rc = global_step(st, &step, &d);
        double t1 = mt_now();
        if (rc) {
            mt_diag_prefix(&d, "arap solve");
            return solver_error(err, err_len, &d, rc);
        }
        local_step(st);
        t_global += t1 - t0;
        t_local += mt_now() - t1;
        it++;
        if (st->tolerance > 0.0 && step <= st->tolerance * s->diagonal)
            break;
    }
    st->info.iterations_run = it;
    st->info.last_step = step;
    st->info.seconds_local = t_local;
    st->info.seconds_global = t_global;
    st->stats.iterations_run = it;
    if (lap_system_write(s, st->x, t, out))
        return solver_fail(err, err_len, MT_ERR_RANGE,
                           "arap solve: a solved position is not finite (internal error)");
    return 0;
}

static void arap_stats(const void *state, mt_solver_stats_t *out)
{
    const arap_state_t *st = state;
    solver_copy_out(out, st ? &st->stats : NULL, sizeof *out);
}

void arap_set_iterations(void *state, uint32_t max_iterations, double tolerance)
{
    arap_state_t *st = state;
    if (!st)
        return;
    if (max_iterations)
        st->iterations =
            max_iterations > ARAP_MAX_ITERATIONS ? ARAP_MAX_ITERATIONS : max_iterations;
    st->tolerance = tolerance > 0.0 ? tolerance : 0.0;
}

double arap_energy(const void *state)
{
    const arap_state_t *st = state;
    if (!st)
        return 0.0;
    const lap_system_t *s = &st->sys;
    double e = 0.0;
    for (uint32_t i = 0; i < s->n; i++) {
        const double *r = st->rot + 9 * (size_t)i, *xi = st->x + 3 * (size_t)i,
                     *pi = s->rest + 3 * (size_t)i;
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            const double *xj = st->x + 3 * (size_t)s->nbr[k], *pj = s->rest + 3 * (size_t)s->nbr[k];
            double p[3] = {pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]}, q = 0.0;
            for (int a = 0; a < 3; a++) {
                double rp = r[a] * p[0] + r[3 + a] * p[1] + r[6 + a] * p[2];
                double dv = (xi[a] - xj[a]) - rp;
                q += dv * dv;
            }
            e += s->w[k] * q;
        }
    }
    return e;
}

void arap_get_info(const void *state, arap_info_t *out)
{
    const arap_state_t *st = state;
    solver_copy_out(out, st ? &st->info : NULL, sizeof *out);
}

static const mt_solver_vtable_t arap_vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION,
    .name = "arap",
    .description =
        "as-rigid-as-possible (Sorkine & Alexa 2007): local rotations + global cotangent Laplacian "
        "solve, warm-started",
    .bind = arap_bind,
    .solve = arap_solve,
    .set_handles = NULL,
    .stats = arap_stats,
    .release = arap_release,
};

const mt_solver_vtable_t *solver_arap(void)
{
    return &arap_vtable;
}
