/* The "arap-reach" solver: ARAP iterations, soft reach-limited handles by Woodbury on one prebound factor. */
#include "solver/arap_reach.h"

#include "core/clock.h"
#include "solver/arap_reach_internal.h"
#include "solver/polar.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The math is in arap_reach.h and docs/deformation.md. Layout: vectors over
 * the n_u unknowns are column-major n_u×3 (the CHOLMOD solve's), rotations
 * column-major 3×3, one per cluster. */


static int fail(char *err, size_t err_len, int rc, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static int fail(char *err, size_t err_len, int rc, const char *fmt, ...)
{
    if (err && err_len) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, err_len, fmt, ap);
        va_end(ap);
    }
    return rc;
}

static void resolve_params(arap_reach_params_t *p)
{
    if (!p->cluster_size)
        p->cluster_size = ARAP_REACH_DEFAULT_CLUSTER_SIZE;
    if (!(p->stretch > 0))
        p->stretch = ARAP_REACH_DEFAULT_STRETCH;
    if (!(p->stiffness > 0))
        p->stiffness = ARAP_REACH_DEFAULT_STIFFNESS;
    if (p->max_strain == 0)
        p->max_strain = ARAP_REACH_DEFAULT_MAX_STRAIN;
    if (!(p->volume_band > 0))
        p->volume_band = ARAP_REACH_DEFAULT_VOLUME_BAND;
    if (!(p->reach_slack > 0))
        p->reach_slack = ARAP_REACH_DEFAULT_SLACK;
    if (p->tolerance == 0)
        p->tolerance = ARAP_REACH_DEFAULT_TOLERANCE;
}

/* ---- handles ------------------------------------------------------------------- */

static void free_handles(reach_state_t *st)
{
    free(st->hoff), free(st->hrow), free(st->hw), free(st->hrest), free(st->htarget), free(st->hpos);
    free(st->W), free(st->S), free(st->M), free(st->force), free(st->r0), free(st->reach), free(st->invw);
    free(st->hd), free(st->radius), free(st->hfinger);
    free(st->col_handle), free(st->coff), free(st->crow), free(st->cw), free(st->otarget), free(st->cval);
    st->col_handle = st->coff = st->crow = NULL;
    st->cw = st->otarget = st->cval = NULL;
    st->nc = 0;
    st->radius = st->hfinger = NULL;
    st->hoff = st->hrow = NULL;
    st->hw = st->hrest = st->htarget = st->hpos = st->W = st->S = st->M = NULL;
    st->force = st->r0 = st->reach = st->invw = st->hd = NULL;
    st->h = 0;
}

/* The orientation columns of C (docs/deformation.md, "The handle's
 * orientation"). For handle g with rest offsets q_i = p_i − c_g over its
 * disc and area shares a_i (hw), the covariance K = Σ a_i q_i q_iᵀ =
 * Σ λ_k v_k v_kᵀ; column (g, k) is d_k = a_i (q_i · v_k) / √λ_k with rest
 * value √λ_k v_k, so that Σ_k |Xᵀd_k − √λ_k v_k|² is Σ_i a_i |(A − I) q_i|²
 * along v_k for A the disc's least-squares linear map (Müller et al. 2005's
 * A_pq K⁻¹): the part of per-vertex soft constraints Σ a_i |x_i − p_i − τ|²
 * (τ the centroid's move) that sees the disc turn, translation-free
 * (Σ a_i q_i = 0). The two largest directions span the disc, which pins all
 * three of its rotations; the third (the normal) would only hold its
 * cupping. A disc that spans fewer directions (one vertex, or a row of them,
 * on a coarse mesh) has fewer modes, or none. Writes the modes' directions
 * and spreads (2 per handle, λ = 0 where there is none); returns how many. */
static uint32_t orientation_modes(const reach_state_t *st, double *dir, double *lam)
{
    const lap_system_t *s = &st->sys;
    uint32_t count = 0;
    for (uint32_t g = 0; g < st->h; g++) {
        const double *c = st->hrest + 3 * g;
        double k[9] = {0};
        for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++) {
            const double *p = s->rest + 3 * (size_t)s->free_vertex[st->hrow[e]];
            double q[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    k[3 * j + i] += st->hw[e] * q[i] * q[j];
        }
        double u[9], sv[3], v[9];
        lam[2 * g] = lam[2 * g + 1] = 0.0;
        if (st->par.no_orientation || polar3_svd(k, u, sv, v) < 0 || !(sv[0] > 0))
            continue;
        /* K is symmetric positive semi-definite: its singular vectors are
         * its eigenvectors, its singular values its eigenvalues. */
        for (int m = 0; m < 2; m++)
            if (sv[m] >= ARAP_REACH_ORIENT_MIN_SPREAD * sv[0]) {
                lam[2 * g + m] = sv[m];
                memcpy(dir + 3 * (2 * g + m), v + 3 * m, sizeof(double) * 3);
                count++;
            }
    }
    return count;
}

/* C's columns: the centroids (the handles' own weights), then each handle's
 * orientation modes over its disc, with their rest values. Returns 0 or
 * MT_ERR_NOMEM. */
static int build_columns(reach_state_t *st)
{
    const lap_system_t *s = &st->sys;
    uint32_t hc = st->h;
    size_t h1 = hc ? hc : 1;
    double *dir = malloc(sizeof(double) * 6 * h1), *lam = malloc(sizeof(double) * 2 * h1);
    if (!dir || !lam) {
        free(dir), free(lam);
        return MT_ERR_NOMEM;
    }
    uint32_t nc = hc + orientation_modes(st, dir, lam);
    size_t entries = 0;
    for (uint32_t g = 0; g < hc; g++)
        entries += (size_t)(st->hoff[g + 1] - st->hoff[g]) * (1u + (lam[2 * g] > 0) + (lam[2 * g + 1] > 0));
    size_t c1 = nc ? nc : 1;
    st->nc = nc;
    st->col_handle = malloc(sizeof(uint32_t) * c1);
    st->coff = malloc(sizeof(uint32_t) * (c1 + 1));
    st->crow = malloc(sizeof(uint32_t) * (entries ? entries : 1));
    st->cw = malloc(sizeof(double) * (entries ? entries : 1));
    st->otarget = calloc(3 * c1, sizeof(double));
    st->cval = calloc(3 * c1, sizeof(double));
    if (!st->col_handle || !st->coff || !st->crow || !st->cw || !st->otarget || !st->cval) {
        free(dir), free(lam);
        return MT_ERR_NOMEM;
    }
    uint32_t j = 0, at = 0;
    for (uint32_t g = 0; g < hc; g++, j++) {
        st->col_handle[j] = g;
        st->coff[j] = at;
        for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++, at++)
            st->crow[at] = st->hrow[e], st->cw[at] = st->hw[e];
    }
    for (uint32_t g = 0; g < hc; g++)
        for (int m = 0; m < 2; m++) {
            double l = lam[2 * g + m];
            if (!(l > 0))
                continue;
            const double *v = dir + 3 * (2 * g + m), *c = st->hrest + 3 * g;
            double sl = sqrt(l);
            st->col_handle[j] = g;
            st->coff[j] = at;
            for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++, at++) {
                const double *p = s->rest + 3 * (size_t)s->free_vertex[st->hrow[e]];
                double qv = (p[0] - c[0]) * v[0] + (p[1] - c[1]) * v[1] + (p[2] - c[2]) * v[2];
                st->crow[at] = st->hrow[e];
                st->cw[at] = st->hw[e] * qv / sl;
            }
            for (int q = 0; q < 3; q++)
                st->otarget[3 * j + q] = sl * v[q];
            j++;
        }
    st->coff[nc] = at;
    free(dir), free(lam);
    return 0;
}

/* The new handle set: centroid weights, C's columns (build_columns), W = L⁻¹ C
 * (up to 12 columns per pass over the factor, through the iterations' own
 * workspace, so CHOLMOD's is never made), S = CᵀW and each pull's scales.
 * Keeps the warm start. */
static int set_handles_impl(reach_state_t *st, const uint32_t *handle_of, uint32_t hc, char *err,
                            size_t err_len)
{
    double t0 = mt_now();
    const lap_system_t *s = &st->sys;
    uint32_t n = st->n, nu = st->nu;
    if (hc > ARAP_REACH_MAX_HANDLES)
        return fail(err, err_len, MT_ERR_LIMIT, "arap-reach: %u handles in one ROI, the most is %u", hc,
                    ARAP_REACH_MAX_HANDLES);
    if (hc && !handle_of)
        return fail(err, err_len, MT_ERR_INVALID, "arap-reach: handle_of is NULL with %u handles", hc);
    uint32_t *count = calloc(hc ? hc : 1, sizeof(uint32_t));
    if (!count)
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach: out of memory");
    for (uint32_t i = 0; hc && i < n; i++) {
        uint32_t g = handle_of[i];
        if (g == REACH_NONE)
            continue;
        if (g >= hc) {
            free(count);
            return fail(err, err_len, MT_ERR_INVALID,
                        "arap-reach: handle_of[%u] = %u is not a handle id (handle_count %u)", i, g, hc);
        }
        if (s->role[i] == MT_SOLVER_BOUNDARY) {
            free(count);
            return fail(err, err_len, MT_ERR_INVALID,
                        "arap-reach: vertex %u is BOUNDARY and cannot be in handle %u", i, g);
        }
        count[g]++;
    }
    for (uint32_t g = 0; g < hc; g++)
        if (!count[g]) {
            free(count);
            return fail(err, err_len, MT_ERR_INVALID, "arap-reach: handle %u has no vertex", g);
        }
    free_handles(st);
    st->h = hc;
    size_t hv = 0;
    for (uint32_t g = 0; g < hc; g++)
        hv += count[g];
    st->hoff = calloc((size_t)hc + 1, sizeof(uint32_t));
    st->hrow = malloc(sizeof(uint32_t) * (hv ? hv : 1));
    st->hw = malloc(sizeof(double) * (hv ? hv : 1));
    size_t h1 = hc ? hc : 1;
    st->hrest = calloc(3 * h1, sizeof(double));
    st->htarget = calloc(3 * h1, sizeof(double));
    st->hpos = calloc(3 * h1, sizeof(double));
    st->force = calloc(h1, sizeof(double));
    st->r0 = calloc(h1, sizeof(double));
    st->reach = calloc(h1, sizeof(double));
    st->invw = calloc(h1, sizeof(double));
    st->hfinger = calloc(3 * h1, sizeof(double));
    st->radius = calloc(h1, sizeof(double));
    if (!st->hfinger || !st->radius || !st->hoff || !st->hrow || !st->hw || !st->hrest || !st->htarget ||
        !st->hpos || !st->force || !st->r0 || !st->reach || !st->invw) {
        free(count);
        free_handles(st);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach: out of memory for %u handles", hc);
    }
    for (uint32_t g = 0; g < hc; g++)
        st->hoff[g + 1] = st->hoff[g] + count[g];
    memset(count, 0, sizeof(uint32_t) * (hc ? hc : 1));
    for (uint32_t i = 0; hc && i < n; i++) {
        uint32_t g = handle_of[i];
        if (g == REACH_NONE)
            continue;
        uint32_t e = st->hoff[g] + count[g]++;
        st->hrow[e] = s->free_index[i];
        st->hw[e] = st->mp.area[i];
    }
    free(count);
    for (uint32_t i = 0; i < n; i++)
        st->handle_of[i] = hc ? handle_of[i] : REACH_NONE;
    /* Area weights: the disc's centre of mass, independent of how finely it
     * is tessellated; a disc of zero area (no triangles) gets equal weights. */
    for (uint32_t g = 0; g < hc; g++) {
        double sum = 0.0;
        for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++)
            sum += st->hw[e];
        uint32_t cnt = st->hoff[g + 1] - st->hoff[g];
        for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++)
            st->hw[e] = sum > 0 ? st->hw[e] / sum : 1.0 / cnt;
        for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++) {
            uint32_t v = s->free_vertex[st->hrow[e]];
            for (int q = 0; q < 3; q++)
                st->hrest[3 * g + q] += st->hw[e] * s->rest[3 * (size_t)v + q];
        }
    }
    if (build_columns(st)) {
        free_handles(st);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach: out of memory for %u handles", hc);
    }
    uint32_t nc = st->nc;
    size_t c1 = nc ? nc : 1;
    st->hd = calloc(3 * c1, sizeof(double));
    st->W = malloc(sizeof(double) * (size_t)nu * c1);
    st->S = calloc(c1 * c1, sizeof(double));
    st->M = calloc(c1 * c1, sizeof(double));
    if (!st->hd || !st->W || !st->S || !st->M) {
        free_handles(st);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach: out of memory for %u handles", hc);
    }
    mt_diag_t d = {{0}};
    memset(st->W, 0, sizeof(double) * (size_t)nu * nc);
    for (uint32_t j = 0; j < nc; j++)
        for (uint32_t e = st->coff[j]; e < st->coff[j + 1]; e++)
            st->W[(size_t)j * nu + st->crow[e]] = st->cw[e];
    /* In place, SPARSE_ROWS_MAX columns a pass over L (four handles' centroids
     * and turns in one): the cost is streaming the factor, not the columns. */
    for (uint32_t j0 = 0; j0 < nc; j0 += SPARSE_ROWS_MAX) {
        uint32_t k = nc - j0 < SPARSE_ROWS_MAX ? nc - j0 : SPARSE_ROWS_MAX;
        double *wj = st->W + (size_t)j0 * nu;
        int rc = sparse_factor_solve_rows(st->sys.ctx, st->sys.factor, wj, wj, k, &d);
        if (rc) {
            free_handles(st);
            return fail(err, err_len, rc, "arap-reach: handle response: %s", d.msg);
        }
    }
    for (uint32_t j = 0; j < nc; j++)
        for (uint32_t k = 0; k < nc; k++) {
            double v = 0.0;
            for (uint32_t e = st->coff[j]; e < st->coff[j + 1]; e++)
                v += st->cw[e] * st->W[(size_t)k * nu + st->crow[e]];
            st->S[(size_t)k * nc + j] = v;
        }
    /* The pull's scales (arap_reach.h): ℓ the handle's distance to the ring
     * along the surface (at least a mean edge), a = S_gg its compliance. */
    for (uint32_t g = 0; g < hc; g++) {
        double l = 0.0;
        for (uint32_t e = st->hoff[g]; e < st->hoff[g + 1]; e++)
            l += st->hw[e] * st->mp.ring_dist[s->free_vertex[st->hrow[e]]];
        if (!(l >= st->mp.edge_mean))
            l = st->mp.edge_mean > 0 ? st->mp.edge_mean : 1.0;
        double a = st->S[(size_t)g * nc + g];
        st->reach[g] = l;
        st->force[g] = st->par.stretch * l / a;
        st->r0[g] = st->par.stretch * l / st->par.stiffness;
        memcpy(st->htarget + 3 * g, st->hrest + 3 * g, sizeof(double) * 3);
        memcpy(st->hfinger + 3 * g, st->hrest + 3 * g, sizeof(double) * 3);
        /* Reach radius: the larger of the straight distance from the loop's
         * centre and (a little less than) the distance along the surface,
         * which a bent or curled part may straighten out to; then the slack. */
        if (st->mp.loops == 1) {
            const double *p = st->mp.loop_centre, *c = st->hrest + 3 * g;
            double e = sqrt((c[0] - p[0]) * (c[0] - p[0]) + (c[1] - p[1]) * (c[1] - p[1]) +
                            (c[2] - p[2]) * (c[2] - p[2]));
            double r = fmax(e, isfinite(l) ? ARAP_REACH_GEODESIC_SHARE * l : 0.0);
            st->radius[g] = (1.0 + st->par.reach_slack) * r;
        }
    }
    reach_centroids(st, st->x, st->hpos);
    if (hc && reach_aa_alloc(st)) {
        free_handles(st);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach: out of memory for the acceleration of %u unknowns", nu);
    }
    reach_aa_reset(st);
    st->info.handles = hc;
    st->info.seconds_handles = mt_now() - t0;
    st->stats.seconds_response = st->info.seconds_handles;
    return 0;
}

static int reach_set_handles(void *state, const uint32_t *handle_of, uint32_t handle_count, char *err,
                             size_t err_len)
{
    if (!state)
        return fail(err, err_len, MT_ERR_INVALID, "arap-reach set_handles: state is NULL");
    return set_handles_impl(state, handle_of, handle_count, err, err_len);
}

/* ---- state ----------------------------------------------------------------------- */

void arap_reach_reset(void *state)
{
    reach_state_t *st = state;
    if (!st)
        return;
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    static const double one[4] = {1, 0, 0, 0};
    for (uint32_t c = 0; c < st->mp.m; c++) {
        memcpy(st->rot + 9 * (size_t)c, eye, sizeof eye);
        memcpy(st->quat + 4 * (size_t)c, one, sizeof one);
    }
    reach_aa_reset(st);
    for (uint32_t r = 0; r < st->nu; r++) {
        uint32_t v = st->sys.free_vertex[r];
        for (int q = 0; q < 3; q++)
            st->x[(size_t)q * st->nu + r] = st->sys.rest[3 * (size_t)v + q];
    }
    if (st->h)
        reach_centroids(st, st->x, st->hpos);
}

/* The warm start put at a pose the host shows (a hand-over from other
 * states, systems/deform.c): the free vertices at `positions` (n×3, the
 * ROI's order), the rotations left for the next local step to fit. */
void arap_reach_warm(void *state, const float *positions)
{
    reach_state_t *st = state;
    if (!st || !positions)
        return;
    reach_aa_reset(st);
    for (uint32_t r = 0; r < st->nu; r++) {
        uint32_t v = st->sys.free_vertex[r];
        for (int q = 0; q < 3; q++)
            st->x[(size_t)q * st->nu + r] = positions[3 * (size_t)v + q];
    }
    if (st->h)
        reach_centroids(st, st->x, st->hpos);
}

static void reach_release(void *state)
{
    reach_state_t *st = state;
    if (!st)
        return;
    free_handles(st);
    reach_maps_free(&st->mp);
    lap_system_free(&st->sys);
    reach_aa_free(st);
    reach_volume_free(st);
    free(st->x), free(st->xi), free(st->b), free(st->rot), free(st->quat), free(st->handle_of);
    free(st->edge_end), free(st->edge_w), free(st->edge_il);
    free(st);
}

/* The ring's rows of xi (its rest positions, never moved) and the list of
 * edges with an unknown end, each once, for the energy and strain pass: a
 * tight loop over contiguous data instead of the CSR with its row lookups.
 * 1/|e|² is kept for every edge long enough to judge the strain by (a
 * sliver's tiny edge would set the limit off on its own). */
static int build_edges(reach_state_t *st)
{
    const lap_system_t *s = &st->sys;
    uint32_t n = s->n, nu = st->nu, nnz = s->nbr_offset[n];
    uint32_t *slot = malloc(sizeof(uint32_t) * (n ? n : 1));
    st->edge_end = malloc(sizeof(uint32_t) * (nnz ? nnz : 1));
    st->edge_w = malloc(sizeof(double) * (nnz ? nnz / 2 + 1 : 1));
    st->edge_il = malloc(sizeof(double) * (nnz ? nnz / 2 + 1 : 1));
    if (!slot || !st->edge_end || !st->edge_w || !st->edge_il) {
        free(slot);
        return MT_ERR_NOMEM;
    }
    uint32_t ring = nu;
    for (uint32_t i = 0; i < n; i++) {
        slot[i] = s->free_index[i] != UINT32_MAX ? s->free_index[i] : ring++;
        if (slot[i] >= nu)
            memcpy(st->xi + 3 * (size_t)slot[i], s->rest + 3 * (size_t)i, sizeof(double) * 3);
    }
    double cut = ARAP_REACH_STRAIN_MIN_EDGE * st->mp.edge_mean;
    uint32_t e = 0;
    for (uint32_t r = 0; r < nu; r++) {
        uint32_t i = s->free_vertex[r];
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            if (s->free_index[j] != UINT32_MAX && j < i)
                continue; /* listed from j */
            const double *pi = s->rest + 3 * (size_t)i, *pj = s->rest + 3 * (size_t)j;
            double d0 = pi[0] - pj[0], d1 = pi[1] - pj[1], d2 = pi[2] - pj[2], l2 = d0 * d0 + d1 * d1 + d2 * d2;
            st->edge_end[2 * e] = r;
            st->edge_end[2 * e + 1] = slot[j];
            st->edge_w[e] = s->w[k];
            st->edge_il[e] = l2 > cut * cut ? 1.0 / l2 : 0.0;
            e++;
        }
    }
    st->edges = e;
    free(slot);
    return 0;
}

/* Work of one iteration in flops, for the automatic iteration count: the
 * 3-column back substitution (2 × 2 flops per factor entry and column), the
 * two sparse maps (9 multiply-adds per entry) and the polar decompositions
 * (a few hundred flops each, polar.h), with one handle. */
static double iteration_flops(const reach_state_t *st)
{
    const reach_maps_t *mp = &st->mp;
    return 12.0 * (double)st->sys.factor_nonzeros + 18.0 * ((double)mp->cov_off[mp->m] + mp->rhs_off[st->nu]) +
           300.0 * mp->m + 12.0 * st->nu;
}

int arap_reach_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, const arap_reach_params_t *params,
                    void **state, char *err, size_t err_len)
{
    if (!state)
        return fail(err, err_len, MT_ERR_INVALID, "arap-reach bind: state is NULL");
    *state = NULL;
    if (!roi)
        return fail(err, err_len, MT_ERR_INVALID, "arap-reach bind: roi is NULL");
    if (!roi->role || !roi->handle_of || !roi->rest)
        return fail(err, err_len, MT_ERR_INVALID, "arap-reach bind: roi.%s is NULL",
                    !roi->role ? "role" : !roi->handle_of ? "handle_of" : "rest");
    mt_solver_options_t o = {0};
    if (opt)
        o = *opt;
    arap_reach_params_t par = {0};
    if (params)
        par = *params;
    if (!(par.stretch >= 0) || !(par.stiffness >= 0) || !isfinite(par.stretch) || !isfinite(par.stiffness) ||
        !isfinite(par.tolerance))
        return fail(err, err_len, MT_ERR_RANGE, "arap-reach bind: stretch, stiffness and tolerance must be finite "
                                                "and not negative");
    resolve_params(&par);
    uint32_t iterations = par.iterations ? par.iterations : o.iterations;
    if (iterations > ARAP_REACH_MAX_ITERATIONS)
        return fail(err, err_len, MT_ERR_RANGE, "arap-reach bind: %u iterations per solve is over the limit of %u",
                    iterations, ARAP_REACH_MAX_ITERATIONS);
    uint32_t n = roi->n, boundary = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (roi->role[i] > MT_SOLVER_HANDLE)
            return fail(err, err_len, MT_ERR_INVALID, "arap-reach bind: roi.role[%u] = %u is not a role", i,
                        roi->role[i]);
        boundary += roi->role[i] == MT_SOLVER_BOUNDARY;
        if ((roi->role[i] == MT_SOLVER_HANDLE) != (roi->handle_of[i] != REACH_NONE))
            return fail(err, err_len, MT_ERR_INVALID,
                        "arap-reach bind: vertex %u has role %u but handle_of %u (HANDLE vertices, and only "
                        "they, name a handle)", i, roi->role[i], roi->handle_of[i]);
    }
    if (n && !boundary)
        return fail(err, err_len, MT_ERR_INVALID,
                    "arap-reach bind: the ROI has no BOUNDARY vertex (its handles are soft: a fixed ring must "
                    "hold the part)");
    reach_state_t *st = calloc(1, sizeof *st);
    uint8_t *role = n ? malloc(n) : NULL;
    uint32_t *none = n ? malloc(sizeof(uint32_t) * n) : NULL;
    if (!st || (n && (!role || !none))) {
        free(st), free(role), free(none);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach bind: out of memory");
    }
    /* L over every non-boundary vertex: handles are added by Woodbury, so the
     * factor never depends on them. */
    for (uint32_t i = 0; i < n; i++) {
        role[i] = roi->role[i] == MT_SOLVER_BOUNDARY ? MT_SOLVER_BOUNDARY : MT_SOLVER_FREE;
        none[i] = REACH_NONE;
    }
    mt_solver_roi_t view = *roi;
    view.role = role;
    view.handle_of = none;
    view.handle_count = 0;
    mt_diag_t d = {{0}};
    /* Simplicial: the supernodal solve spends most of a 3-column back
     * substitution in per-supernode BLAS calls (measured on this 2-core
     * machine at 10k unknowns: 2.1-2.5 ms simplicial, 6.0-6.6 ms supernodal,
     * CPU time under load; at 40k the simplicial factorization is faster too,
     * 204 vs 308 ms), and this factor is solved every iteration. */
    static const sparse_options_t simplicial = {.kind = SPARSE_KIND_SIMPLICIAL};
    int rc = lap_system_bind_with(&st->sys, &view, MT_SOLVER_WEIGHTS_COTAN, &simplicial, 1, &d);
    free(role), free(none);
    if (rc) {
        free(st);
        return fail(err, err_len, rc, "arap-reach bind: %s", d.msg);
    }
    st->par = par;
    st->n = n;
    st->nu = st->sys.n_free;
    double t0 = mt_now();
    if ((rc = reach_maps_build(&st->mp, &st->sys, roi, par.cluster_size, &d))) {
        reach_release(st);
        return fail(err, err_len, rc, "arap-reach bind: %s", d.msg);
    }
    /* The farthest vertex from the joint, for the swing limit (limit_reach). */
    for (uint32_t i = 0; st->mp.loops == 1 && i < n; i++) {
        const double *p = st->sys.rest + 3 * (size_t)i, *c = st->mp.loop_centre;
        double r2 = (p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) + (p[2] - c[2]) * (p[2] - c[2]);
        st->swing_rmax = fmax(st->swing_rmax, sqrt(r2));
    }
    size_t nu1 = st->nu ? st->nu : 1;
    st->x = malloc(sizeof(double) * 3 * nu1);
    st->xi = calloc(3 * (size_t)n + 1, sizeof(double)); /* a double past the last row: 4-wide row loads */
    st->b = malloc(sizeof(double) * 6 * nu1); /* 3 columns, and 3 for the volume direction (reach_iterate) */
    st->rot = malloc(sizeof(double) * 9 * (st->mp.m ? st->mp.m : 1));
    st->quat = malloc(sizeof(double) * 4 * (st->mp.m ? st->mp.m : 1));
    st->handle_of = malloc(sizeof(uint32_t) * (n ? n : 1));
    if (!st->x || !st->xi || !st->b || !st->rot || !st->quat || !st->handle_of) {
        reach_release(st);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach bind: out of memory for a ROI of %u vertices", n);
    }
    for (uint32_t i = 0; i < n; i++)
        st->handle_of[i] = REACH_NONE;
    st->rest_energy = st->mp.rest_energy; /* summed with the covariance map (reach_maps_build) */
    st->fixed_energy = st->mp.fixed_energy;
    if (build_edges(st)) {
        reach_release(st);
        return fail(err, err_len, MT_ERR_NOMEM, "arap-reach bind: out of memory for a ROI of %u vertices", n);
    }
    st->pull_scale = 1.0;
    arap_reach_reset(st);
    if ((rc = reach_volume_bind(st, roi, &d))) {
        reach_release(st);
        return fail(err, err_len, rc, "arap-reach bind: %s", d.msg);
    }
    lap_system_free_faces(&st->sys); /* the passes over the faces are done */
    st->info.volume = st->vol.active;
    st->info.seconds_clusters = mt_now() - t0;
    if ((rc = set_handles_impl(st, roi->handle_of, roi->handle_count, err, err_len))) {
        reach_release(st);
        return rc;
    }
    st->info.flops_per_iteration = iteration_flops(st);
    if (!iterations) {
        double k = floor(ARAP_REACH_FRAME_FLOPS / st->info.flops_per_iteration);
        iterations = k < 1 ? 1u : k > ARAP_REACH_MAX_AUTO ? ARAP_REACH_MAX_AUTO : (uint32_t)k;
    }
    st->iterations = iterations;
    st->tolerance = par.tolerance;
    st->stats.seconds_assemble = st->sys.seconds_assemble + st->info.seconds_clusters;
    st->stats.seconds_analyze = st->sys.seconds_analyze;
    st->stats.seconds_factorize = st->sys.seconds_factorize;
    st->stats.factor_nonzeros = st->sys.factor_nonzeros;
    st->info.n = n;
    st->info.unknowns = st->nu;
    st->info.clusters = st->mp.m;
    st->info.iterations = iterations;
    st->info.diagonal = st->sys.diagonal;
    st->info.weights = st->sys.weight_info;
    *state = st;
    return 0;
}

static int reach_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state, char *err,
                      size_t err_len)
{
    return arap_reach_bind(roi, opt, NULL, state, err, err_len);
}

/* The reach limit: the target of handle g moved into the ball around the
 * ring loop's centre (radially, along the line from the centre: the part
 * points at the finger). A target inside is left alone, bit for bit. */
static void limit_reach(const reach_state_t *st, uint32_t g, const double *want, double *out)
{
    memcpy(out, want, sizeof(double) * 3);
    /* Only a part held by one joint swings about it; a part held at several
     * (a body between its limbs) is limited by the strain limit alone. */
    if (st->par.no_reach || st->mp.loops != 1)
        return;
    const double *p = st->mp.loop_centre, *c = st->hrest + 3 * g;
    double r = st->radius[g], d[3] = {want[0] - p[0], want[1] - p[1], want[2] - p[2]};
    double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(l > r))
        return;
    for (int q = 0; q < 3; q++)
        out[q] = p[q] + d[q] * (r / l);
    /* The swing limit: past reach the part turns about the joint to point
     * at the finger, and its farthest vertex (swing_rmax from the joint)
     * moves by the chord 2 r_max sin(θ/2). A handle near the joint dragged
     * past its short reach would turn the whole part by up to a half turn
     * -- a tip far beyond the handle moving many times the drag (issue 13's
     * first condition: no vertex more than twice the drag). So the turn is
     * kept to the angle whose chord at r_max is ARAP_REACH_SWING_SHARE × the
     * drag |t|: the target is turned back towards the handle's rest
     * direction, on the same sphere. A long drag (Spot's leg pulled by twice
     * its length) allows a half turn and is not limited. */
    double t2 = 0.0, u0[3], u[3], e0 = 0.0;
    for (int q = 0; q < 3; q++) {
        t2 += (want[q] - c[q]) * (want[q] - c[q]);
        u0[q] = c[q] - p[q];
        e0 += u0[q] * u0[q];
        u[q] = d[q] / l;
    }
    e0 = sqrt(e0);
    double chord = ARAP_REACH_SWING_SHARE * sqrt(t2);
    if (!(e0 > 0) || !(st->swing_rmax > 0) || chord >= 2.0 * st->swing_rmax)
        return;
    double cosang = 0.0;
    for (int q = 0; q < 3; q++)
        cosang += (u0[q] /= e0) * u[q];
    double ang = acos(fmax(-1.0, fmin(1.0, cosang))), amax = 2.0 * asin(chord / (2.0 * st->swing_rmax));
    if (!(ang > amax))
        return;
    /* slerp from u0 to u by amax; u's component orthogonal to u0 (a half
     * turn exactly has none: any orthogonal direction would do, and the
     * finger's own offset is taken). */
    double w[3], wl = 0.0;
    for (int q = 0; q < 3; q++) {
        w[q] = u[q] - cosang * u0[q];
        wl += w[q] * w[q];
    }
    wl = sqrt(wl);
    if (!(wl > 1e-12))
        return;
    for (int q = 0; q < 3; q++)
        out[q] = p[q] + r * (cos(amax) * u0[q] + sin(amax) * w[q] / wl);
}

static int reach_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    reach_state_t *st = state;
    if (!st || !out || (!t && st->h))
        return fail(err, err_len, MT_ERR_INVALID, "arap-reach solve: %s is NULL", !st ? "state" : !out ? "out" : "t");
    int moved = 0;
    for (uint32_t g = 0; g < st->h; g++) {
        const float *tg = t + 3 * (size_t)g;
        if (!isfinite(tg[0]) || !isfinite(tg[1]) || !isfinite(tg[2]))
            return fail(err, err_len, MT_ERR_INVALID, "arap-reach solve: the translation of handle %u is not finite",
                        g);
        double want[3], lim[3];
        for (int q = 0; q < 3; q++)
            want[q] = st->hrest[3 * g + q] + (double)tg[q];
        limit_reach(st, g, want, lim);
        for (int q = 0; q < 3; q++) {
            moved |= lim[q] != st->htarget[3 * g + q];
            st->htarget[3 * g + q] = lim[q];
            st->hfinger[3 * g + q] = want[q];
        }
    }
    /* New targets are a new fixed-point map: the acceleration's history
     * (and its energy baseline) belongs to the old one. */
    if (moved)
        reach_aa_reset(st);
    double t_local = 0.0, t_global = 0.0, step = 0.0;
    uint32_t it = 0;
    mt_diag_t d = {{0}};
    const double *shown = st->x;
    /* The strain limit's controller acts at the first iteration after the
     * targets moved and otherwise every REACH_STRAIN_PERIOD iterations,
     * counted across solves, not at the start of every solve: with one
     * iteration a solve (ROI 10k) it used to act at every iteration, before
     * the strain had answered its last cut, and wound the pulls down past
     * what the limit needs (bench deform's far pull with four handles: the
     * scale 1 → 0.30 in 15 iterations, the strain then 1.04 against the
     * limit 1.2, in the controller's dead band for good; 303 solves to that
     * pose). Counted across solves it settles at the limit (scale 0.39,
     * strain 1.200) in 211; with eight iterations a solve it acts where it
     * did (docs/deformation.md, "Fewer solves to the converged pose"). */
    while (st->nu && it < st->iterations) {
        int rc = reach_iterate(st, it == 0 && moved, &step, &t_local, &t_global, &d);
        if (rc)
            return fail(err, err_len, rc, "arap-reach solve: %s", d.msg);
        shown = st->b; /* G of the last iterate: a global solution, not an extrapolation */
        it++;
        if (st->tolerance >= 0 && step <= st->tolerance * st->sys.diagonal)
            break;
    }
    if (st->h)
        reach_centroids(st, shown, st->hpos);
    st->info.iterations_run = it;
    st->info.last_step = step;
    st->info.seconds_local = t_local;
    st->info.seconds_global = t_global;
    st->info.polar_fallbacks = st->polar_fallbacks;
    st->info.aa_rejected = st->aa_rejected;
    st->info.volume_skipped = st->vol.skipped;
    st->info.pull_scale = st->pull_scale;
    st->info.strain = st->strain;
    st->info.pull_limited = st->pull_limited;
    st->stats.iterations_run = it;
    const lap_system_t *s = &st->sys;
    for (uint32_t i = 0; i < st->n; i++) {
        float *o = out + 3 * (size_t)i;
        uint32_t r = s->free_index[i];
        if (r == UINT32_MAX) {
            memcpy(o, s->rest_f + 3 * (size_t)i, sizeof(float) * 3);
            continue;
        }
        for (int q = 0; q < 3; q++) {
            double v = shown[(size_t)q * st->nu + r];
            if (!isfinite(v))
                return fail(err, err_len, MT_ERR_RANGE, "arap-reach solve: vertex %u is not finite (internal error)",
                            i);
            o[q] = (float)v;
        }
    }
    return 0;
}

static void reach_stats(const void *state, mt_solver_stats_t *out)
{
    const reach_state_t *st = state;
    if (!out)
        return;
    if (!st) {
        memset(out, 0, sizeof *out);
        return;
    }
    *out = st->stats;
}

void arap_reach_set_iterations(void *state, uint32_t iterations, double tolerance)
{
    reach_state_t *st = state;
    if (!st)
        return;
    if (iterations)
        st->iterations = iterations > ARAP_REACH_MAX_ITERATIONS ? ARAP_REACH_MAX_ITERATIONS : iterations;
    st->tolerance = isfinite(tolerance) ? tolerance : -1.0;
    st->info.iterations = st->iterations;
}

int arap_reach_set_volume_scale(void *state, double volume)
{
    reach_state_t *st = state;
    if (!st || !(volume >= 0) || !isfinite(volume))
        return MT_ERR_INVALID;
    st->vol.scale = volume > 0 ? volume : st->vol.part;
    return 0;
}

double arap_reach_energy(const void *state)
{
    /* reach_energy only writes scratch (the centroids): safe on a shared read. */
    return state ? reach_energy((reach_state_t *)state) : 0.0;
}

void arap_reach_get_info(const void *state, arap_reach_info_t *out)
{
    const reach_state_t *st = state;
    if (!out)
        return;
    if (!st) {
        memset(out, 0, sizeof *out);
        return;
    }
    *out = st->info;
}

int arap_reach_get_handle(const void *state, uint32_t h, arap_reach_handle_info_t *out)
{
    const reach_state_t *st = state;
    if (!st || !out || h >= st->h)
        return MT_ERR_RANGE;
    memcpy(out->centroid, st->hpos + 3 * h, sizeof out->centroid);
    memcpy(out->target, st->hfinger + 3 * h, sizeof out->target);
    memcpy(out->limited, st->htarget + 3 * h, sizeof out->limited);
    out->reach_length = st->reach[h];
    out->force = st->force[h];
    out->compliance = st->S[(size_t)h * st->nc + h];
    return 0;
}

const uint32_t *arap_reach_clusters(const void *state)
{
    const reach_state_t *st = state;
    return st ? st->mp.cluster_of : NULL;
}

static const mt_solver_vtable_t arap_reach_vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION,
    .name = "arap-reach",
    .description = "as-rigid-as-possible with rotation clusters and soft, reach-limited handles, warm-started "
                   "(the default)",
    .bind = reach_bind,
    .solve = reach_solve,
    .set_handles = reach_set_handles,
    .stats = reach_stats,
    .release = reach_release,
};

const mt_solver_vtable_t *solver_arap_reach(void)
{
    return &arap_reach_vtable;
}
