/* The "laplacian-rot" solver: linearised solve, then rotation fix-ups with one n×n factor. */
#include "solver/laplacian_rot.h"

#include "core/clock.h"
#include "solver/laplacian.h"
#include "solver/polar.h"
#include "solver/solver_common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Same tie-break as arap.c: a multiple of the previous pass' rotation is
 * added to each covariance so that a rank-deficient ring (collinear edges)
 * keeps its previous rotation instead of an arbitrary one; it does not move a
 * well-determined rotation that has already converged. */
#define LROT_TIE_BREAK 1e-7

typedef struct lrot_state {
    lap_system_t sys;
    double *dw;  /* 3 per vertex: δ_i = Σ_j w_ij (p_i − p_j) */
    double *tie; /* per vertex: LROT_TIE_BREAK × Σ_j w_ij |p_i − p_j|² */
    double *x;   /* n×3 */
    double *rot; /* 9 per free row: R_i of the last pass, column-major */
    double *b;   /* n_free×3 column-major */
    uint32_t passes;
    void *lin;  /* the `laplacian` state giving pass 0 (NULL: the plain solve) */
    double *td; /* handle_count×3: t in double for laplacian_solve_d */
    mt_solver_stats_t stats;
    laplacian_rot_info_t info;
} lrot_state_t;

static void lrot_release(void *state)
{
    lrot_state_t *st = state;
    if (!st)
        return;
    if (st->lin)
        solver_laplacian()->release(st->lin);
    lap_system_free(&st->sys);
    free(st->td);
    free(st->dw);
    free(st->tie);
    free(st->x);
    free(st->rot);
    free(st->b);
    free(st);
}

int laplacian_rot_bind_init(const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                            uint32_t initial, void **state, char *err, size_t err_len)
{
    mt_diag_t d = {{0}};
    mt_solver_options_t o;
    int rc = solver_bind_begin("laplacian-rot", state, opt, &o, err, err_len);
    if (rc)
        return rc;
    if (initial != LAPLACIAN_ROT_INIT_IMPLICIT && initial != LAPLACIAN_ROT_INIT_PLAIN)
        return solver_fail(err, err_len, MT_ERR_INVALID,
                           "laplacian-rot bind: initial guess %u is neither implicit (0) nor plain (1)",
                           initial);
    if (o.passes > LAPLACIAN_ROT_MAX_PASSES)
        return solver_fail(err, err_len, MT_ERR_RANGE,
                           "laplacian-rot bind: options.passes = %u is over the limit of %u",
                           o.passes, LAPLACIAN_ROT_MAX_PASSES);
    lrot_state_t *st = calloc(1, sizeof *st);
    if (!st)
        return solver_fail(err, err_len, MT_ERR_NOMEM, "laplacian-rot bind: out of memory");
    rc = lap_system_bind(&st->sys, roi, o.weights, &d);
    if (rc) {
        mt_diag_prefix(&d, "laplacian-rot bind");
        free(st);
        return solver_error(err, err_len, &d, rc);
    }
    double t0 = mt_now();
    lap_system_t *s = &st->sys;
    uint32_t n = s->n, nf = s->n_free;
    st->dw = malloc(sizeof(double) * 3 * n);
    st->tie = malloc(sizeof(double) * n);
    st->x = malloc(sizeof(double) * 3 * n);
    st->rot = malloc(sizeof(double) * 9 * (nf ? nf : 1));
    st->b = malloc(sizeof(double) * 3 * (nf ? nf : 1));
    st->td = malloc(sizeof(double) * 3 * (s->handle_count ? s->handle_count : 1));
    if (!st->dw || !st->tie || !st->x || !st->rot || !st->b || !st->td) {
        lrot_release(st);
        return solver_fail(err, err_len, MT_ERR_NOMEM,
                           "laplacian-rot bind: out of memory for a ROI of %u vertices", n);
    }
    for (uint32_t i = 0; i < n; i++) {
        const double *pi = s->rest + 3 * (size_t)i;
        double dw[3] = {0, 0, 0}, e2 = 0.0;
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            const double *pj = s->rest + 3 * (size_t)s->nbr[k];
            for (int q = 0; q < 3; q++) {
                double e = pi[q] - pj[q];
                dw[q] += s->w[k] * e;
                e2 += s->w[k] * e * e;
            }
        }
        memcpy(st->dw + 3 * (size_t)i, dw, sizeof dw);
        st->tie[i] = LROT_TIE_BREAK * e2;
    }
    memcpy(st->x, s->rest, sizeof(double) * 3 * n);
    st->info.initial = LAPLACIAN_ROT_INIT_PLAIN;
    if (initial == LAPLACIAN_ROT_INIT_IMPLICIT && nf > 0) {
        /* Pass 0 from the implicit-transform solver on the same ROI, hard
         * constraints and the same weights (DESIGN §3.4: fix-ups start from
         * the linearised solution). If it cannot bind this ROI the plain
         * Laplacian serves instead, and the note says why. */
        mt_solver_options_t lo = {.weights = o.weights};
        char lerr[200] = "";
        if (solver_laplacian()->bind(roi, &lo, &st->lin, lerr, sizeof lerr) == 0) {
            st->info.initial = LAPLACIAN_ROT_INIT_IMPLICIT;
        } else {
            st->lin = NULL;
            snprintf(st->info.note, sizeof st->info.note,
                     "laplacian bind failed, pass 0 is the plain solve: %s", lerr);
        }
    }
    st->passes = o.passes ? o.passes : LAPLACIAN_ROT_DEFAULT_PASSES;
    lap_system_stats(s, &st->stats);
    /* The implicit solver's own set-up counts as "response": it is the
     * per-frame shortcut for pass 0. */
    st->stats.seconds_response = mt_now() - t0;
    if (st->lin) {
        mt_solver_stats_t ls;
        solver_laplacian()->stats(st->lin, &ls);
        st->stats.factor_nonzeros += ls.factor_nonzeros;
    }
    st->info.n = n;
    st->info.n_free = nf;
    st->info.passes = st->passes;
    st->info.weights = s->weight_info;
    *state = st;
    return 0;
}

/* R_i for every free row from the current x, then b_i = R_i δ_i. */
static void rotate_deltas(lrot_state_t *st)
{
    const lap_system_t *s = &st->sys;
    uint32_t nf = s->n_free;
    for (uint32_t r = 0; r < nf; r++) {
        uint32_t i = s->free_vertex[r];
        const double *xi = st->x + 3 * (size_t)i, *pi = s->rest + 3 * (size_t)i;
        double *rot = st->rot + 9 * (size_t)r, m[9];
        for (int k = 0; k < 9; k++)
            m[k] = st->tie[i] * rot[k];
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            const double *xj = st->x + 3 * (size_t)j, *pj = s->rest + 3 * (size_t)j;
            double w = s->w[k];
            double e0 = xi[0] - xj[0], e1 = xi[1] - xj[1], e2 = xi[2] - xj[2];
            for (int col = 0; col < 3; col++) {
                double we = w * (pi[col] - pj[col]);
                m[3 * col] += e0 * we;
                m[3 * col + 1] += e1 * we;
                m[3 * col + 2] += e2 * we;
            }
        }
        polar3_rotation(m, rot, NULL);
        const double *dw = st->dw + 3 * (size_t)i;
        for (int q = 0; q < 3; q++)
            st->b[(size_t)q * nf + r] = rot[q] * dw[0] + rot[3 + q] * dw[1] + rot[6 + q] * dw[2];
    }
}

static int lrot_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    lrot_state_t *st = state;
    mt_diag_t d = {{0}};
    int rc = solver_check_solve("laplacian-rot", st, st ? st->sys.handle_count : 0, t, out, err,
                                err_len);
    if (rc)
        return rc;
    lap_system_t *s = &st->sys;
    uint32_t nf = s->n_free;
    if (lap_system_set_constraints(s, t, st->x))
        return solver_fail(err, err_len, MT_ERR_INVALID,
                           "laplacian-rot solve: a handle translation is not finite");
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (uint32_t r = 0; r < nf; r++) {
        uint32_t i = s->free_vertex[r];
        memcpy(st->rot + 9 * (size_t)r, eye, sizeof eye);
        for (int q = 0; q < 3; q++)
            st->b[(size_t)q * nf + r] = st->dw[3 * (size_t)i + q];
    }
    double t_rot = 0.0, t_solve = 0.0;
    uint32_t first = 0;
    if (st->lin) {
        /* Pass 0 = the implicit-transform solution (response path: a small
         * dense update, no allocation). Its constrained rows are replaced by
         * ours, which are rest + t in float exactly. */
        double t0 = mt_now();
        for (uint32_t k = 0; k < 3 * s->handle_count; k++)
            st->td[k] = t[k];
        rc = laplacian_solve_d(st->lin, st->td, st->x, LAPLACIAN_PATH_RESPONSE, &d);
        if (rc) {
            mt_diag_prefix(&d, "laplacian-rot solve, pass 0");
            return solver_error(err, err_len, &d, rc);
        }
        lap_system_set_constraints(s, t, st->x);
        t_solve += mt_now() - t0;
        first = 1;
    }
    for (uint32_t pass = first; pass <= st->passes; pass++) {
        double t0 = mt_now();
        if (pass > 0)
            rotate_deltas(st);
        double t1 = mt_now();
        lap_system_add_constraint_terms(s, st->x, st->b);
        rc = lap_system_solve(s, st->b, st->x, NULL, &d);
        t_rot += t1 - t0;
        t_solve += mt_now() - t1;
        if (rc) {
            mt_diag_prefix(&d, "laplacian-rot solve");
            return solver_error(err, err_len, &d, rc);
        }
    }
    st->info.seconds_rotations = t_rot;
    st->info.seconds_solves = t_solve;
    st->stats.iterations_run = st->passes;
    if (lap_system_write(s, st->x, t, out))
        return solver_fail(err, err_len, MT_ERR_RANGE,
                           "laplacian-rot solve: a solved position is not finite (internal error)");
    return 0;
}

static void lrot_stats(const void *state, mt_solver_stats_t *out)
{
    const lrot_state_t *st = state;
    solver_copy_out(out, st ? &st->stats : NULL, sizeof *out);
}

void laplacian_rot_set_passes(void *state, uint32_t passes)
{
    lrot_state_t *st = state;
    if (!st)
        return;
    st->passes = passes > LAPLACIAN_ROT_MAX_PASSES ? LAPLACIAN_ROT_MAX_PASSES : passes;
    st->info.passes = st->passes;
}

void laplacian_rot_get_info(const void *state, laplacian_rot_info_t *out)
{
    const lrot_state_t *st = state;
    solver_copy_out(out, st ? &st->info : NULL, sizeof *out);
}

static int lrot_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state,
                     char *err, size_t err_len)
{
    return laplacian_rot_bind_init(roi, opt, LAPLACIAN_ROT_INIT_IMPLICIT, state, err, err_len);
}

static const mt_solver_vtable_t lrot_vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION,
    .name = "laplacian-rot",
    .description = "per-coordinate Laplacian with rotation fix-up passes (1-ring Procrustes fits, "
                   "one factor, 3 right-hand sides)",
    .bind = lrot_bind,
    .solve = lrot_solve,
    .set_handles = NULL,
    .stats = lrot_stats,
    .release = lrot_release,
};

const mt_solver_vtable_t *solver_laplacian_rot(void)
{
    return &lrot_vtable;
}
