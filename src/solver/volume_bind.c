/* Volume preservation, one ROI at bind: the faces around its moving vertices, the geodesic weights, the part boxes, the 1-ring fits, the packed blocks. */
#include "solver/volume_internal.h"

#include "core/sort.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- small 3×3 helpers --------------------------------------------------- */

/* Pseudo-inverse of a symmetric positive semi-definite 3×3 (row-major) by
 * cyclic Jacobi; eigenvalues below rel × the largest count as zero. */
static void sym3_pinv(const double a_in[9], double rel, double out[9])
{
    double a[9], v[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(a, a_in, sizeof a);
    for (int sweep = 0; sweep < 32; sweep++) {
        double off = a[1] * a[1] + a[2] * a[2] + a[5] * a[5];
        if (off <= 1e-30 * (a[0] * a[0] + a[4] * a[4] + a[8] * a[8]) || off == 0.0)
            break;
        for (int pq = 0; pq < 3; pq++) {
            int p = pq == 2 ? 1 : 0, q = pq == 0 ? 1 : 2;
            double apq = a[3 * p + q];
            if (apq == 0.0)
                continue;
            double theta = (a[3 * q + q] - a[3 * p + p]) / (2.0 * apq);
            double t = copysign(1.0, theta) / (fabs(theta) + sqrt(theta * theta + 1.0));
            double cs = 1.0 / sqrt(t * t + 1.0), sn = t * cs;
            /* A <- Jᵀ A J on rows/columns p, q; V <- V J. */
            for (int r = 0; r < 3; r++) {
                double arp = a[3 * r + p], arq = a[3 * r + q];
                a[3 * r + p] = cs * arp - sn * arq;
                a[3 * r + q] = sn * arp + cs * arq;
            }
            for (int r = 0; r < 3; r++) {
                double apr = a[3 * p + r], aqr = a[3 * q + r];
                a[3 * p + r] = cs * apr - sn * aqr;
                a[3 * q + r] = sn * apr + cs * aqr;
            }
            for (int r = 0; r < 3; r++) {
                double vrp = v[3 * r + p], vrq = v[3 * r + q];
                v[3 * r + p] = cs * vrp - sn * vrq;
                v[3 * r + q] = sn * vrp + cs * vrq;
            }
        }
    }
    double ev[3] = {a[0], a[4], a[8]};
    double emax = fmax(fabs(ev[0]), fmax(fabs(ev[1]), fabs(ev[2])));
    memset(out, 0, sizeof(double) * 9);
    for (int e = 0; e < 3; e++) {
        if (!(ev[e] > rel * emax))
            continue;
        double inv = 1.0 / ev[e];
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 3; s++)
                out[3 * r + s] += inv * v[3 * r + e] * v[3 * s + e];
    }
}

/* Inverse of a symmetric 3×3 (row-major) by cofactors; false when it is
 * badly conditioned (det below 1e-9 of (trace/3)³). */
static bool sym3_inv(const double a[9], double out[9])
{
    double c00 = a[4] * a[8] - a[5] * a[7], c01 = a[5] * a[6] - a[3] * a[8],
           c02 = a[3] * a[7] - a[4] * a[6];
    double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
    double tr = (a[0] + a[4] + a[8]) / 3.0;
    if (!(tr > 0.0) || !(det > 1e-9 * tr * tr * tr))
        return false;
    double id = 1.0 / det;
    out[0] = c00 * id;
    out[1] = c01 * id;
    out[2] = c02 * id;
    out[3] = out[1];
    out[4] = (a[0] * a[8] - a[2] * a[6]) * id;
    out[5] = (a[2] * a[3] - a[0] * a[5]) * id;
    out[6] = out[2];
    out[7] = out[5];
    out[8] = (a[0] * a[4] - a[1] * a[3]) * id;
    return true;
}

/* ---- one ROI ------------------------------------------------------------- */

void volume_state_destroy(volume_state_t **ps)
{
    if (!ps || !*ps)
        return;
    volume_state_t *s = *ps;
    free(s->welded);
    free(s->moving);
    free(s->active);
    free(s->ring_off);
    free(s->ring_idx);
    free(s->ring_p);
    free(s->unit);
    free(s->blk_off);
    free(s->ell_idx);
    free(s->ell_p);
    free(s->blk_self);
    free(s->blk_u);
    free(s->blk_w);
    free(s->blk_f);
    free(s->w);
    free(s->d);
    free(s->nbr_offset);
    free(s->nbr);
    free(s->edge_len);
    free(s->sources);
    dijkstra_free(&s->dj);
    free(s->faces);
    free(s->fidx);
    free(s->corner);
    free(s->work);
    free(s);
    *ps = NULL;
}

/* Eq. 3.31 from a multi-source Dijkstra over the ROI's edges: w = 1 on the
 * handles, falling linearly with the distance to the nearest one, 0 at the
 * largest distance reached and on the boundary ring (DESIGN §4). Vertices no
 * handle reaches get 0. `is_handle(i)` comes from roles or a handle_of array. */
static void compute_weights(volume_state_t *s, const uint8_t *role, const uint32_t *handle_of)
{
    uint32_t n = s->n, count = 0;
    for (uint32_t i = 0; i < n; i++)
        if (handle_of ? handle_of[i] != UINT32_MAX : role[i] == MT_SOLVER_HANDLE)
            s->sources[count++] = i;
    s->handle_vertices = count;
    /* Reserved at bind for n vertices and nnz + n entries: cannot fail. */
    (void)dijkstra_run(&s->dj, &s->graph, s->sources, count, NULL);
    const double *dist = s->dj.dist;
    double maxd = 0.0;
    for (uint32_t i = 0; i < n; i++)
        if (isfinite(dist[i]) && dist[i] > maxd)
            maxd = dist[i];
    s->max_distance = maxd;
    bool zero = true;
    for (uint32_t i = 0; i < n; i++) {
        float w = 0.0f;
        if (s->moving[i] && isfinite(dist[i]))
            w = maxd > 0.0 ? (float)fmax(0.0, 1.0 - dist[i] / maxd) : 1.0f;
        s->w[i] = w;
    }
    for (uint32_t a = 0; a < s->moving_count && zero; a++) {
        if (s->w[s->active[a]] == 0.0f)
            continue;
        for (int k = 0; k < 12; k++)
            if (s->unit[12 * a + k] != 0.0f)
                zero = false;
    }
    s->field_zero = zero;
    for (uint32_t b = 0; b < s->block_count; b++)
        for (uint32_t l = 0; l < VOLUME_LANES; l++) {
            uint32_t a = b * VOLUME_LANES + l;
            s->blk_w[b * VOLUME_LANES + l] = a < s->moving_count ? s->w[s->active[a]] : 0.0f;
        }
}

/* The per-part boxes and d_i: the vector from v_i to the closest point on the
 * SURFACE of its part's box. Every vertex is inside (or on) its own box, so
 * that point lies on the nearest of the six faces; ties take the first of
 * -x, +x, -y, +y, -z, +z. A box that is flat along an axis gives d = 0 for
 * all its vertices (they all lie on that face). */
static int compute_boxes(volume_state_t *s, const mt_solver_roi_t *roi, const uint32_t *part,
                         mt_diag_t *d)
{
    uint32_t n = s->n, m = s->moving_count;
    uint32_t *ids = malloc(sizeof(uint32_t) * (m ? m : 1));
    float *box = NULL;
    if (!ids)
        return mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory (boxes)");
    uint32_t nb = 0;
    if (part) {
        for (uint32_t a = 0; a < m; a++)
            ids[a] = part[s->active[a]];
        nb = sort_unique_u32(ids, m);
    } else {
        ids[0] = 0;
        nb = m ? 1 : 0;
    }
    box = malloc(sizeof(float) * 6 * (nb ? nb : 1));
    if (!box) {
        free(ids);
        return mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory (boxes)");
    }
    for (uint32_t b = 0; b < nb; b++)
        for (int k = 0; k < 3; k++)
            box[6 * b + k] = INFINITY, box[6 * b + 3 + k] = -INFINITY;
    for (uint32_t a = 0; a < m; a++) {
        uint32_t i = s->active[a], b = 0;
        if (part) {
            const uint32_t *hit = bsearch(&part[i], ids, nb, sizeof *ids, sort_cmp_u32);
            b = (uint32_t)(hit - ids);
        }
        for (int k = 0; k < 3; k++) {
            box[6 * b + k] = fminf(box[6 * b + k], roi->rest[3 * i + k]);
            box[6 * b + 3 + k] = fmaxf(box[6 * b + 3 + k], roi->rest[3 * i + k]);
        }
    }
    memset(s->d, 0, sizeof(float) * 3 * n);
    for (uint32_t a = 0; a < m; a++) {
        uint32_t i = s->active[a], b = 0;
        if (part) {
            const uint32_t *hit = bsearch(&part[i], ids, nb, sizeof *ids, sort_cmp_u32);
            b = (uint32_t)(hit - ids);
        }
        const float *v = roi->rest + 3 * i, *lo = box + 6 * b, *hi = lo + 3;
        float best = INFINITY, move = 0.0f;
        int axis = 0;
        for (int k = 0; k < 3; k++) {
            float dl = v[k] - lo[k], dh = hi[k] - v[k];
            if (dl < best)
                best = dl, move = lo[k] - v[k], axis = k;
            if (dh < best)
                best = dh, move = hi[k] - v[k], axis = k;
        }
        s->d[3 * i + axis] = move;
    }
    s->boxes = nb;
    free(box);
    free(ids);
    return 0;
}

/* The similarity fit of one moving vertex (DESIGN §3.2), in its separated
 * form: with the ring {i} ∪ N(i) centred on its rest centroid (p_k), the fit
 * to new points b_k has s = Σ p·b / Σ|p|² and h = K⁻¹ Σ p × b, K = Σ(|p|²I -
 * p pᵀ); the translation only absorbs the centroids. Since Σ p_k = 0, b_k
 * may be replaced by b_k - b_i, which drops the vertex's own term and keeps
 * the float sums of a frame well-conditioned far from the origin. Stores p_k
 * of the neighbours and u = (d/Σ|p|², -[d]×K⁺), so f_i = w_i (u_s S + U c). */
static bool fit_vertex(volume_state_t *s, const mt_solver_roi_t *roi, uint32_t a)
{
    uint32_t i = s->active[a], b0 = roi->nbr_offset[i], b1 = roi->nbr_offset[i + 1];
    const float *rest = roi->rest;
    double cen[3] = {rest[3 * i], rest[3 * i + 1], rest[3 * i + 2]};
    for (uint32_t j = b0; j < b1; j++)
        for (int k = 0; k < 3; k++)
            cen[k] += rest[3 * roi->nbr[j] + k];
    double cnt = (double)(b1 - b0 + 1);
    for (int k = 0; k < 3; k++)
        cen[k] /= cnt;
    double pp = 0.0, K[9] = {0};
    uint32_t e = s->ring_off[a];
    for (uint32_t j = b0; j <= b1; j++) {
        uint32_t v = j < b1 ? roi->nbr[j] : i; /* the neighbours, then the vertex itself */
        double p[3] = {rest[3 * v] - cen[0], rest[3 * v + 1] - cen[1], rest[3 * v + 2] - cen[2]};
        double p2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        pp += p2;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                K[3 * r + c] += (r == c ? p2 : 0.0) - p[r] * p[c];
        if (j < b1) {
            s->ring_idx[e] = v;
            for (int k = 0; k < 3; k++)
                s->ring_p[3 * e + k] = (float)p[k];
            e++;
        }
    }
    float *u = s->unit + 12 * a;
    memset(u, 0, sizeof(float) * 12);
    if (!(pp > 0.0))
        return true; /* collapsed ring: L = 0 */
    double Kinv[9];
    bool degenerate = false;
    if (!sym3_inv(K, Kinv)) {
        sym3_pinv(K, 1e-9, Kinv);
        degenerate = true;
    }
    const float *dv = s->d + 3 * i;
    double dx = dv[0], dy = dv[1], dz = dv[2];
    u[0] = (float)(dx / pp);
    u[1] = (float)(dy / pp);
    u[2] = (float)(dz / pp);
    /* h × d = -[d]× h, [d]× = [[0,-dz,dy],[dz,0,-dx],[-dy,dx,0]]. */
    double D[9] = {0, -dz, dy, dz, 0, -dx, -dy, dx, 0};
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double v = 0.0;
            for (int k = 0; k < 3; k++)
                v += D[3 * r + k] * Kinv[3 * k + c];
            u[3 + 3 * r + c] = (float)-v;
        }
    return !degenerate;
}

/* Packs the CSR rings and fits into the blocks of the frame loop. */
static int pack_blocks(volume_state_t *s)
{
    const uint32_t L = VOLUME_LANES, m = s->moving_count;
    uint32_t nb = (m + L - 1) / L, slots = 0;
    s->block_count = nb;
    s->blk_off = malloc(sizeof(uint32_t) * ((size_t)nb + 1));
    if (!s->blk_off)
        return MT_ERR_NOMEM;
    s->blk_off[0] = 0;
    for (uint32_t b = 0; b < nb; b++) {
        uint32_t len = 0;
        for (uint32_t a = b * L; a < m && a < (b + 1) * L; a++)
            if (s->ring_off[a + 1] - s->ring_off[a] > len)
                len = s->ring_off[a + 1] - s->ring_off[a];
        slots += len;
        s->blk_off[b + 1] = slots;
    }
    size_t ns = slots ? slots : 1, nbl = nb ? nb : 1;
    s->ell_idx = malloc(sizeof(int32_t) * ns * L);
    s->ell_p = malloc(sizeof(float) * ns * 3 * L);
    s->blk_self = malloc(sizeof(int32_t) * nbl * L);
    s->blk_u = malloc(sizeof(float) * nbl * 12 * L);
    s->blk_w = calloc(nbl * L, sizeof(float));
    s->blk_f = calloc(((size_t)nb + 1) * 3 * L, sizeof(float));
    s->fidx = malloc(sizeof(int32_t) * s->n);
    if (!s->ell_idx || !s->ell_p || !s->blk_self || !s->blk_u || !s->blk_w || !s->blk_f || !s->fidx)
        return MT_ERR_NOMEM;
    for (uint32_t i = 0; i < s->n; i++)
        s->fidx[i] = (int32_t)((size_t)nb * 3 * L);
    for (uint32_t a = 0; a < m; a++)
        s->fidx[s->active[a]] = (int32_t)((size_t)(a / L) * 3 * L + a % L);
    for (uint32_t b = 0; b < nb; b++)
        for (uint32_t l = 0; l < L; l++) {
            uint32_t a = b * L + l;
            bool real = a < m;
            /* A padding lane repeats the block's first vertex with u = 0. */
            uint32_t i = s->active[real ? a : b * L];
            s->blk_self[b * L + l] = (int32_t)(3 * i);
            for (int j = 0; j < 12; j++)
                s->blk_u[((size_t)b * 12 + j) * L + l] = real ? s->unit[12 * (size_t)a + j] : 0.0f;
            uint32_t e0 = real ? s->ring_off[a] : 0, len = real ? s->ring_off[a + 1] - e0 : 0;
            for (uint32_t k = 0; k < s->blk_off[b + 1] - s->blk_off[b]; k++) {
                size_t slot = s->blk_off[b] + k;
                bool have = k < len;
                s->ell_idx[slot * L + l] = (int32_t)(3 * (have ? s->ring_idx[e0 + k] : i));
                for (int c = 0; c < 3; c++)
                    s->ell_p[(slot * 3 + c) * L + l] = have ? s->ring_p[3 * (e0 + k) + c] : 0.0f;
            }
        }
    return 0;
}

int volume_bind(const volume_mesh_t *mesh, const volume_bind_desc_t *desc, volume_state_t **out,
                mt_diag_t *d)
{
    if (out)
        *out = NULL;
    if (!mesh || !desc || !out)
        return mt_diag_set(d, MT_ERR_INVALID, "volume bind: NULL %s",
                           !mesh ? "mesh" : !desc ? "desc" : "out");
    const mt_solver_roi_t *roi = desc->roi;
    if (!roi)
        return mt_diag_set(d, MT_ERR_INVALID, "volume bind: desc.roi is NULL");
    if (!desc->welded)
        return mt_diag_set(d, MT_ERR_INVALID, "volume bind: desc.welded is NULL");
    if (roi->n == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "volume bind: the ROI has no vertices (roi.n = 0)");
    if (!roi->rest || !roi->nbr_offset || !roi->role || (!roi->nbr && roi->nbr_offset[roi->n] > 0))
        return mt_diag_set(d, MT_ERR_INVALID, "volume bind: roi.%s is NULL",
                           !roi->rest         ? "rest"
                           : !roi->nbr_offset ? "nbr_offset"
                           : !roi->role       ? "role"
                                              : "nbr");
    if (!(desc->max_displacement >= 0.0) || !isfinite(desc->max_displacement))
        return mt_diag_set(d, MT_ERR_INVALID,
                           "volume bind: desc.max_displacement = %g: expected a finite value >= 0",
                           desc->max_displacement);
    uint32_t n = roi->n, nnz = roi->nbr_offset[n];
    if (roi->nbr_offset[0] != 0)
        return mt_diag_set(d, MT_ERR_INVALID, "volume bind: roi.nbr_offset[0] = %u, expected 0",
                           roi->nbr_offset[0]);
    for (uint32_t i = 0; i < n; i++) {
        if (roi->nbr_offset[i + 1] < roi->nbr_offset[i])
            return mt_diag_set(d, MT_ERR_INVALID, "volume bind: roi.nbr_offset decreases at %u", i);
        if (roi->role[i] > MT_SOLVER_HANDLE)
            return mt_diag_set(d, MT_ERR_INVALID, "volume bind: roi.role[%u] = %u is not a role", i,
                               roi->role[i]);
        if (desc->welded[i] >= mesh->welded_count)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "volume bind: desc.welded[%u] = %u, but the mesh has %u welded vertices",
                               i, desc->welded[i], mesh->welded_count);
        for (int k = 0; k < 3; k++)
            if (!isfinite(roi->rest[3 * i + k]))
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "volume bind: ROI vertex %u has a non-finite rest position", i);
    }
    for (uint32_t j = 0; j < nnz; j++)
        if (roi->nbr[j] >= n)
            return mt_diag_set(d, MT_ERR_INVALID, "volume bind: roi.nbr[%u] = %u is not below n = %u",
                               j, roi->nbr[j], n);

    volume_state_t *s = calloc(1, sizeof *s);
    uint32_t *local_of = malloc(sizeof(uint32_t) * mesh->welded_count);
    if (!s || !local_of) {
        free(s);
        free(local_of);
        return mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory");
    }
    s->mesh = mesh;
    s->n = n;
    int err = 0;
    uint32_t *flist = NULL;
    float *bind_pos = NULL;
    for (uint32_t w = 0; w < mesh->welded_count; w++)
        local_of[w] = UINT32_MAX;
    for (uint32_t i = 0; i < n; i++) {
        if (local_of[desc->welded[i]] != UINT32_MAX) {
            err = mt_diag_set(d, MT_ERR_INVALID,
                              "volume bind: welded vertex %u is ROI vertex %u and %u", desc->welded[i],
                              local_of[desc->welded[i]], i);
            goto fail;
        }
        local_of[desc->welded[i]] = i;
    }

    uint32_t m = 0, ring_total = 0, vf_total = 0;
    for (uint32_t i = 0; i < n; i++)
        if (roi->role[i] != MT_SOLVER_BOUNDARY) {
            m++;
            ring_total += roi->nbr_offset[i + 1] - roi->nbr_offset[i];
            uint32_t w = desc->welded[i];
            vf_total += mesh->vf_offset[w + 1] - mesh->vf_offset[w];
        }
    s->moving_count = m;
    size_t n3 = 3 * (size_t)n;
    s->welded = malloc(sizeof(uint32_t) * n);
    s->moving = malloc(n);
    s->active = malloc(sizeof(uint32_t) * (m ? m : 1));
    s->ring_off = malloc(sizeof(uint32_t) * ((size_t)m + 1));
    s->ring_idx = malloc(sizeof(uint32_t) * (ring_total ? ring_total : 1));
    s->ring_p = malloc(sizeof(float) * 3 * (ring_total ? ring_total : 1));
    s->unit = malloc(sizeof(float) * 12 * (m ? m : 1));
    s->w = malloc(sizeof(float) * n);
    s->d = malloc(sizeof(float) * n3);
    s->nbr_offset = malloc(sizeof(uint32_t) * ((size_t)n + 1));
    s->nbr = malloc(sizeof(uint32_t) * (nnz ? nnz : 1));
    s->edge_len = malloc(sizeof(double) * (nnz ? nnz : 1));
    s->sources = malloc(sizeof(uint32_t) * n);
    int reserve_err = dijkstra_reserve(&s->dj, n, (size_t)nnz + n);
    s->work = malloc(sizeof(float) * n3);
    flist = malloc(sizeof(uint32_t) * (vf_total ? vf_total : 1));
    bind_pos = malloc(sizeof(float) * n3);
    if (!s->welded || !s->moving || !s->active || !s->ring_off || !s->ring_idx || !s->ring_p ||
        !s->unit || !s->w || !s->d || !s->nbr_offset || !s->nbr || !s->edge_len || !s->sources ||
        reserve_err || !s->work || !flist || !bind_pos) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory (%u ROI vertices)", n);
        goto fail;
    }
    memcpy(s->welded, desc->welded, sizeof(uint32_t) * n);
    memcpy(s->nbr_offset, roi->nbr_offset, sizeof(uint32_t) * ((size_t)n + 1));
    if (nnz)
        memcpy(s->nbr, roi->nbr, sizeof(uint32_t) * nnz);
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = roi->nbr_offset[i]; j < roi->nbr_offset[i + 1]; j++)
            s->edge_len[j] = dijkstra_length(roi->rest + 3 * i, roi->rest + 3 * roi->nbr[j]);
    s->graph = (dijkstra_graph_t){
        .n = n, .offset = s->nbr_offset, .adj = s->nbr, .len = s->edge_len};

    /* Moving vertices, their rings and the faces around them. */
    uint32_t a = 0, nfl = 0;
    s->ring_off[0] = 0;
    for (uint32_t i = 0; i < n; i++) {
        s->moving[i] = roi->role[i] != MT_SOLVER_BOUNDARY;
        if (!s->moving[i])
            continue;
        s->active[a] = i;
        s->ring_off[a + 1] = s->ring_off[a] + roi->nbr_offset[i + 1] - roi->nbr_offset[i];
        a++;
        uint32_t w = desc->welded[i];
        for (uint32_t j = mesh->vf_offset[w]; j < mesh->vf_offset[w + 1]; j++)
            flist[nfl++] = mesh->vf[j];
    }
    uint32_t nu = sort_unique_u32(flist, nfl);
    s->face_count = nu;
    s->faces = malloc(sizeof(uint32_t) * 3 * (nu ? nu : 1));
    if (!s->faces) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory (%u faces)", nu);
        goto fail;
    }
    s->corner = malloc(sizeof(int32_t) * 6 * (nu ? nu : 1));
    if (!s->corner) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory (%u faces)", nu);
        goto fail;
    }
    for (uint32_t j = 0; j < nu; j++) {
        const uint32_t *F = mesh->faces + 3 * (size_t)flist[j];
        for (int k = 0; k < 3; k++) {
            uint32_t l = local_of[F[k]];
            if (l == UINT32_MAX) {
                uint32_t mv = UINT32_MAX;
                for (int q = 0; q < 3; q++)
                    if (local_of[F[q]] != UINT32_MAX && s->moving[local_of[F[q]]])
                        mv = local_of[F[q]];
                err = mt_diag_set(d, MT_ERR_INVALID,
                                  "volume bind: face %u around moving ROI vertex %u (welded %u) has "
                                  "corner %u outside the ROI: the 1-ring of every free or handle "
                                  "vertex must lie inside the ROI",
                                  flist[j], mv, mv == UINT32_MAX ? 0u : desc->welded[mv], F[k]);
                goto fail;
            }
            s->faces[3 * j + k] = l;
            s->corner[(size_t)k * nu + j] = (int32_t)(3 * l);
        }
    }

    if ((err = compute_boxes(s, roi, desc->part, d)))
        goto fail;
    for (a = 0; a < m; a++)
        if (!fit_vertex(s, roi, a))
            s->degenerate_rings++;
    if (pack_blocks(s)) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "volume bind: out of memory (%u moving vertices)", m);
        goto fail;
    }
    for (uint32_t j = 0; j < nu; j++)
        for (int k = 0; k < 3; k++)
            s->corner[(size_t)(3 + k) * nu + j] = s->fidx[s->faces[3 * j + k]];
    /* The packed blocks are all a frame reads. */
    free(s->ring_off);
    free(s->ring_idx);
    free(s->ring_p);
    s->ring_off = s->ring_idx = NULL;
    s->ring_p = NULL;
    s->use_avx2 = !(desc->flags & VOLUME_BIND_PORTABLE) && volume__cpu_has_avx2();
    compute_weights(s, roi->role, NULL);

    /* The faces' volume at bind, from the MESH's positions, with the same
     * conversion and summation a frame uses. */
    for (uint32_t i = 0; i < n; i++)
        memcpy(bind_pos + 3 * i, mesh->positions + 3 * (size_t)desc->welded[i], sizeof(float) * 3);
    double sums[4];
    volume__face_pass(s, bind_pos, sums); /* the field is still all zero */
    s->patch_rest6 = sums[3];

    s->max_displacement = desc->max_displacement;
    if (s->max_displacement == 0.0) {
        float lo[3], hi[3];
        mesh_bbox(roi->rest, n, lo, hi);
        double dg = 0.0;
        for (int k = 0; k < 3; k++)
            dg += ((double)hi[k] - lo[k]) * ((double)hi[k] - lo[k]);
        s->max_displacement = sqrt(dg);
    }
    free(flist);
    free(bind_pos);
    free(local_of);
    *out = s;
    return 0;
fail:
    free(flist);
    free(bind_pos);
    free(local_of);
    volume_state_destroy(&s);
    return err;
}

int volume_state_set_handles(volume_state_t *s, const uint32_t *handle_of, mt_diag_t *d)
{
    if (!s || !handle_of)
        return mt_diag_set(d, MT_ERR_INVALID, "volume set_handles: NULL %s", s ? "handle_of" : "state");
    for (uint32_t i = 0; i < s->n; i++)
        if (handle_of[i] != UINT32_MAX && !s->moving[i])
            return mt_diag_set(d, MT_ERR_INVALID,
                               "volume set_handles: ROI vertex %u is on the boundary ring and cannot "
                               "be a handle",
                               i);
    compute_weights(s, NULL, handle_of);
    return 0;
}

void volume_state_get_info(const volume_state_t *s, volume_state_info_t *out)
{
    if (!out)
        return;
    memset(out, 0, sizeof *out);
    if (!s)
        return;
    out->n = s->n;
    out->moving = s->moving_count;
    out->faces = s->face_count;
    out->handles = s->handle_vertices;
    out->degenerate_rings = s->degenerate_rings;
    out->boxes = s->boxes;
    out->max_distance = s->max_distance;
    out->max_displacement = s->max_displacement;
}

const float *volume_state_weights(const volume_state_t *s) { return s ? s->w : NULL; }
const float *volume_state_box_vectors(const volume_state_t *s) { return s ? s->d : NULL; }
void volume_state_field(const volume_state_t *s, uint32_t i, double f[3])
{
    f[0] = f[1] = f[2] = 0.0;
    if (s && i < s->n) {
        const float *v = s->blk_f + s->fidx[i];
        f[0] = v[0], f[1] = v[VOLUME_LANES], f[2] = v[2 * VOLUME_LANES];
    }
}
