/* Volume preservation after a solve (von Funck et al. 2008, thesis §3.3.2, DESIGN §4): fields, cubic, λ. */
#include "solver/volume.h"

#include "core/sort.h"
#include "mesh/dijkstra.h"

#include <float.h>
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

/* ---- the mesh ------------------------------------------------------------ */

struct volume_mesh {
    uint32_t welded_count, face_count;
    uint32_t *faces;     /* face_count×3 welded */
    uint32_t *vf_offset; /* welded_count+1 */
    uint32_t *vf;
    float *positions;    /* welded_count×3 */
    double origin[3];    /* centre of the bounding box: every triple product is taken about it */
    double diagonal;
    double rest_volume;  /* V0 */
};

/* 6 × the signed volume of `faces` over n×3 double positions already
 * relative to the origin. */
static double faces_volume6_aos(const double *pd, const uint32_t *faces, uint32_t count)
{
    double sum = 0.0;
    for (uint32_t i = 0; i < count; i++) {
        const uint32_t *f = faces + 3 * (size_t)i;
        const double *a = pd + 3 * f[0], *b = pd + 3 * f[1], *c = pd + 3 * f[2];
        double x = b[1] * c[2] - b[2] * c[1];
        double y = b[2] * c[0] - b[0] * c[2];
        double z = b[0] * c[1] - b[1] * c[0];
        sum += a[0] * x + a[1] * y + a[2] * z;
    }
    return sum;
}

void volume_mesh_destroy(volume_mesh_t **pm)
{
    if (!pm || !*pm)
        return;
    volume_mesh_t *m = *pm;
    free(m->faces);
    free(m->vf_offset);
    free(m->vf);
    free(m->positions);
    free(m);
    *pm = NULL;
}

double volume_mesh_rest_volume(const volume_mesh_t *m) { return m ? m->rest_volume : 0.0; }

/* Edges whose two faces run along them in the same direction: the faces
 * are not consistently oriented, and eq. 3.27 then measures nothing. */
static uint32_t misoriented_edges(const mesh_topology_t *t)
{
    uint32_t bad = 0;
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *F = t->faces + 3 * f;
        for (int e = 0; e < 3; e++) {
            uint32_t g = t->ff[3 * f + e];
            if (g == MESH_NONE || g < f)
                continue; /* each interior edge once */
            uint32_t a = F[e], b = F[(e + 1) % 3];
            const uint32_t *G = t->faces + 3 * g;
            bool ok = false;
            for (int k = 0; k < 3; k++)
                if (G[k] == b && G[(k + 1) % 3] == a)
                    ok = true;
            bad += !ok;
        }
    }
    return bad;
}

int volume_mesh_create(const volume_mesh_desc_t *desc, volume_mesh_t **out, mt_diag_t *d)
{
    if (out)
        *out = NULL;
    if (!desc || !out)
        return mt_diag_set(d, MT_ERR_INVALID, "volume mesh: NULL %s", desc ? "out" : "desc");
    const mesh_topology_t *t = desc->topology;
    if (!t || !desc->positions)
        return mt_diag_set(d, MT_ERR_INVALID, "volume mesh: desc.%s is NULL",
                           t ? "positions" : "topology");
    if (!t->faces || !t->vf_offset || !t->vf || !t->welded_rep || !t->ff)
        return mt_diag_set(d, MT_ERR_INVALID, "volume mesh: desc.topology is not built");
    double min_rel = desc->min_relative_volume;
    if (!(min_rel >= 0.0) || !isfinite(min_rel))
        return mt_diag_set(d, MT_ERR_INVALID,
                           "volume mesh: desc.min_relative_volume = %g: expected a finite value >= 0",
                           min_rel);
    if (min_rel == 0.0)
        min_rel = VOLUME_DEFAULT_MIN_RELATIVE_VOLUME;
    if (t->boundary_edge_count > 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh is open (%u boundary edge%s): volume preservation needs a closed mesh",
                           t->boundary_edge_count, t->boundary_edge_count == 1 ? "" : "s");
    if (t->nonmanifold_edge_count > 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh has %u non-manifold edge%s: volume preservation needs a closed "
                           "manifold mesh",
                           t->nonmanifold_edge_count, t->nonmanifold_edge_count == 1 ? "" : "s");
    if (t->edge_count == 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh has no edges: volume preservation needs a closed mesh");
    uint32_t bad = misoriented_edges(t);
    if (bad > 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh's faces are not consistently oriented (%u edge%s joins faces "
                           "running the same way): its enclosed volume is undefined",
                           bad, bad == 1 ? "" : "s");

    volume_mesh_t *m = calloc(1, sizeof *m);
    if (!m)
        return mt_diag_set(d, MT_ERR_NOMEM, "volume mesh: out of memory");
    uint32_t nw = t->welded_count, nf = t->face_count, nvf = t->vf_offset[nw];
    m->welded_count = nw;
    m->face_count = nf;
    m->faces = malloc(sizeof(uint32_t) * 3 * (size_t)(nf ? nf : 1));
    m->vf_offset = malloc(sizeof(uint32_t) * ((size_t)nw + 1));
    m->vf = malloc(sizeof(uint32_t) * (size_t)(nvf ? nvf : 1));
    m->positions = malloc(sizeof(float) * 3 * (size_t)(nw ? nw : 1));
    double *pd = malloc(sizeof(double) * 3 * (size_t)(nw ? nw : 1));
    if (!m->faces || !m->vf_offset || !m->vf || !m->positions || !pd) {
        free(pd);
        volume_mesh_destroy(&m);
        return mt_diag_set(d, MT_ERR_NOMEM, "volume mesh: out of memory (%u vertices, %u faces)", nw,
                           nf);
    }
    memcpy(m->faces, t->faces, sizeof(uint32_t) * 3 * (size_t)nf);
    memcpy(m->vf_offset, t->vf_offset, sizeof(uint32_t) * ((size_t)nw + 1));
    memcpy(m->vf, t->vf, sizeof(uint32_t) * (size_t)nvf);
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t w = 0; w < nw; w++) {
        const float *p = desc->positions + 3 * (size_t)t->welded_rep[w];
        for (int k = 0; k < 3; k++) {
            if (!isfinite(p[k])) {
                free(pd);
                volume_mesh_destroy(&m);
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "volume mesh: welded vertex %u has a non-finite coordinate", w);
            }
            m->positions[3 * w + k] = p[k];
            /* Only vertices that a face uses shape the volume (and its box). */
            if (t->vf_offset[w + 1] > t->vf_offset[w]) {
                lo[k] = fminf(lo[k], p[k]);
                hi[k] = fmaxf(hi[k], p[k]);
            }
        }
    }
    double diag2 = 0.0;
    for (int k = 0; k < 3; k++) {
        m->origin[k] = 0.5 * ((double)lo[k] + (double)hi[k]);
        diag2 += ((double)hi[k] - lo[k]) * ((double)hi[k] - lo[k]);
    }
    m->diagonal = sqrt(diag2);
    for (uint32_t w = 0; w < nw; w++)
        for (int k = 0; k < 3; k++)
            pd[3 * w + k] = (double)m->positions[3 * w + k] - m->origin[k];
    m->rest_volume = faces_volume6_aos(pd, m->faces, nf) / 6.0;
    free(pd);
    double scale = m->diagonal * m->diagonal * m->diagonal;
    if (!(fabs(m->rest_volume) > min_rel * scale)) {
        double v = m->rest_volume, diag = m->diagonal;
        volume_mesh_destroy(&m);
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh encloses almost no volume (%.3g, %.2g of its bounding-box "
                           "diagonal %.3g cubed): volume preservation would be meaningless",
                           v, scale > 0.0 ? fabs(v) / scale : 0.0, diag);
    }
    *out = m;
    return 0;
}

/* ---- one ROI ------------------------------------------------------------- */

#define VOLUME_LANES 8u /* one AVX register of floats */

struct volume_state {
    const volume_mesh_t *mesh;
    uint32_t n;
    uint32_t *welded;     /* n */
    uint8_t *moving;      /* n: FREE or HANDLE */

    /* Moving vertices, "active" order a = 0..moving_count-1. */
    uint32_t moving_count;
    uint32_t *active;     /* local id of active a */
    uint32_t *ring_off;   /* moving_count+1 into ring_idx / ring_p (bind only) */
    uint32_t *ring_idx;   /* neighbours' local ids (bind only) */
    float *ring_p;        /* 3 per entry: rest neighbour - rest ring centroid (bind only) */
    float *unit;          /* 12 per active: d/Σ|p|² (3), then -[d]×K⁺ (9, row-major) */
    uint32_t degenerate_rings;

    /* The same rings packed for the frame loop, VOLUME_LANES moving vertices
     * per block (ELLPACK: each block's rings padded to its longest with the
     * vertex itself and p = 0, which adds nothing), structure-of-arrays so
     * that a block is one SIMD pass with gathers. */
    uint32_t block_count;
    uint32_t *blk_off;    /* block_count+1: first slot of each block */
    int32_t *ell_idx;     /* slots × lanes: 3 × neighbour local id */
    float *ell_p;         /* slots × 3 × lanes: p */
    int32_t *blk_self;    /* block_count × lanes: 3 × the vertex's local id */
    float *blk_u;         /* block_count × 12 × lanes: unit */
    float *blk_w;         /* block_count × lanes: w (0 for padding lanes) */
    float *blk_f;         /* (block_count + 1) × 3 × lanes: the frame's field; the last
                           * block stays zero (the field of every non-moving vertex) */
    int32_t *fidx;        /* n: where f_i's x is in blk_f (y, z: + lanes, + 2 lanes) */
    bool use_avx2;

    /* Weights (n floats) and what computes them. */
    float *w;
    float *d;             /* n×3 rest displacements to the box surface (0 on boundary) */
    uint32_t boxes;
    uint32_t *nbr_offset; /* copy of the ROI's CSR (n+1 / nnz) */
    uint32_t *nbr;
    double *edge_len;     /* nnz */
    uint32_t *sources;    /* n: the handle vertices of the last weights */
    dijkstra_graph_t graph; /* the ROI's edges with edge_len */
    dijkstra_t dj;        /* reserved at bind: weights never allocate */
    uint32_t handle_vertices;
    double max_distance;
    bool field_zero;      /* every w_i u_i is zero */

    /* Faces around the moving vertices, local corners, ascending face id. */
    uint32_t face_count;
    uint32_t *faces;
    double patch_rest6;   /* 6 × their volume at bind (mesh positions) */
    double max_displacement;

    /* The faces for the frame loop: 6 × face_count int32, the corners'
     * position indices (3 × local id) of all first, second, third corners,
     * then their field indices (fidx) likewise. */
    int32_t *corner;
    float *work;          /* n×3 positions with other ROIs' vertices patched in (sets) */
};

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

/* 6 × the signed volume of the state's faces `list[0..count-1]` with ROI
 * positions `pos` (n×3), about the mesh origin in double: the same
 * conversion as the face pass, so bind and frames agree bit for bit. */
static double listed_volume6(const volume_state_t *s, const float *pos, const uint32_t *list,
                             uint32_t count)
{
    const double *o = s->mesh->origin;
    double sum = 0.0;
    for (uint32_t i = 0; i < count; i++) {
        const uint32_t *f = s->faces + 3 * (size_t)list[i];
        double p[3][3];
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++)
                p[k][c] = (double)pos[3 * (size_t)f[k] + c] - o[c];
        double cx = p[1][1] * p[2][2] - p[1][2] * p[2][1];
        double cy = p[1][2] * p[2][0] - p[1][0] * p[2][2];
        double cz = p[1][0] * p[2][1] - p[1][1] * p[2][0];
        sum += p[0][0] * cx + p[0][1] * cy + p[0][2] * cz;
    }
    return sum;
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

static bool cpu_has_avx2(void)
{
#if defined(__x86_64__) && defined(__GNUC__)
    /* libgcc has initialised the CPU model by the time main runs, so this
     * only reads it (no __builtin_cpu_init: it writes, and binds may run on
     * several threads). */
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return false;
#endif
}

static void face_pass(const volume_state_t *s, const float *pos, double out[4]);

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
    s->use_avx2 = !(desc->flags & VOLUME_BIND_PORTABLE) && cpu_has_avx2();
    compute_weights(s, roi->role, NULL);

    /* The faces' volume at bind, from the MESH's positions, with the same
     * conversion and summation a frame uses. */
    for (uint32_t i = 0; i < n; i++)
        memcpy(bind_pos + 3 * i, mesh->positions + 3 * (size_t)desc->welded[i], sizeof(float) * 3);
    double sums[4];
    face_pass(s, bind_pos, sums); /* the field is still all zero */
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

/* ---- one frame ------------------------------------------------------------- */

/* The field of every block, portable C: per lane, S = Σ p·q and c = Σ p × q
 * over the ring with q = b_k - b_i, then f = w (u_s S + U c). Returns
 * max |f|², or NaN when a value is not finite. */
static double field_blocks_portable(const volume_state_t *s, const float *pos)
{
    float fmax2 = 0.0f;
    bool bad = false;
    const uint32_t L = VOLUME_LANES;
    for (uint32_t b = 0; b < s->block_count; b++) {
        const float *u = s->blk_u + (size_t)b * 12 * L;
        float *f = s->blk_f + (size_t)b * 3 * L;
        for (uint32_t l = 0; l < L; l++) {
            const float *bi = pos + s->blk_self[b * L + l];
            float S = 0.0f, cx = 0.0f, cy = 0.0f, cz = 0.0f;
            for (uint32_t slot = s->blk_off[b]; slot < s->blk_off[b + 1]; slot++) {
                const float *bk = pos + s->ell_idx[(size_t)slot * L + l];
                const float *p = s->ell_p + (size_t)slot * 3 * L + l;
                float px = p[0], py = p[L], pz = p[2 * L];
                float qx = bk[0] - bi[0], qy = bk[1] - bi[1], qz = bk[2] - bi[2];
                S += px * qx + py * qy + pz * qz;
                cx += py * qz - pz * qy;
                cy += pz * qx - px * qz;
                cz += px * qy - py * qx;
            }
            float w = s->blk_w[b * L + l];
            for (uint32_t c = 0; c < 3; c++)
                f[c * L + l] = w * (u[c * L + l] * S + u[(3 + 3 * c) * L + l] * cx +
                                    u[(4 + 3 * c) * L + l] * cy + u[(5 + 3 * c) * L + l] * cz);
            float m2 = f[l] * f[l] + f[L + l] * f[L + l] + f[2 * L + l] * f[2 * L + l];
            fmax2 = m2 > fmax2 ? m2 : fmax2;
            bad |= !(m2 < FLT_MAX);
        }
    }
    return bad ? NAN : fmax2;
}

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

/* The same with AVX2: one block = one register per quantity, the ring
 * neighbours fetched by gathers. Chosen at bind when the CPU has AVX2+FMA
 * (the build stays baseline x86-64). */
__attribute__((target("avx2,fma"))) static double field_blocks_avx2(const volume_state_t *s,
                                                                    const float *pos)
{
    const uint32_t L = VOLUME_LANES;
    const __m256 big = _mm256_set1_ps(FLT_MAX);
    __m256 vmax = _mm256_setzero_ps(), vbad = vmax;
    for (uint32_t b = 0; b < s->block_count; b++) {
        __m256i self = _mm256_loadu_si256((const __m256i *)(s->blk_self + b * L));
        __m256 bx = _mm256_i32gather_ps(pos, self, 4);
        __m256 by = _mm256_i32gather_ps(pos + 1, self, 4);
        __m256 bz = _mm256_i32gather_ps(pos + 2, self, 4);
        __m256 S = _mm256_setzero_ps(), cx = S, cy = S, cz = S;
        for (uint32_t slot = s->blk_off[b]; slot < s->blk_off[b + 1]; slot++) {
            __m256i k = _mm256_loadu_si256((const __m256i *)(s->ell_idx + (size_t)slot * L));
            const float *p = s->ell_p + (size_t)slot * 3 * L;
            __m256 px = _mm256_loadu_ps(p), py = _mm256_loadu_ps(p + L);
            __m256 pz = _mm256_loadu_ps(p + 2 * L);
            __m256 qx = _mm256_sub_ps(_mm256_i32gather_ps(pos, k, 4), bx);
            __m256 qy = _mm256_sub_ps(_mm256_i32gather_ps(pos + 1, k, 4), by);
            __m256 qz = _mm256_sub_ps(_mm256_i32gather_ps(pos + 2, k, 4), bz);
            S = _mm256_fmadd_ps(px, qx, _mm256_fmadd_ps(py, qy, _mm256_fmadd_ps(pz, qz, S)));
            cx = _mm256_fmadd_ps(py, qz, _mm256_fnmadd_ps(pz, qy, cx));
            cy = _mm256_fmadd_ps(pz, qx, _mm256_fnmadd_ps(px, qz, cy));
            cz = _mm256_fmadd_ps(px, qy, _mm256_fnmadd_ps(py, qx, cz));
        }
        const float *u = s->blk_u + (size_t)b * 12 * L;
        __m256 w = _mm256_loadu_ps(s->blk_w + b * L);
        float *f = s->blk_f + (size_t)b * 3 * L;
        __m256 m2 = _mm256_setzero_ps();
        for (int c = 0; c < 3; c++) {
            __m256 v = _mm256_mul_ps(_mm256_loadu_ps(u + c * L), S);
            v = _mm256_fmadd_ps(_mm256_loadu_ps(u + (3 + 3 * c) * L), cx, v);
            v = _mm256_fmadd_ps(_mm256_loadu_ps(u + (4 + 3 * c) * L), cy, v);
            v = _mm256_fmadd_ps(_mm256_loadu_ps(u + (5 + 3 * c) * L), cz, v);
            v = _mm256_mul_ps(w, v);
            _mm256_storeu_ps(f + c * L, v);
            m2 = _mm256_fmadd_ps(v, v, m2);
        }
        vmax = _mm256_max_ps(vmax, m2);
        vbad = _mm256_or_ps(vbad, _mm256_cmp_ps(m2, big, _CMP_NLT_UQ)); /* NaN or huge */
    }
    float mx[8];
    _mm256_storeu_ps(mx, vmax);
    float fmax2 = 0.0f;
    for (int l = 0; l < 8; l++)
        fmax2 = mx[l] > fmax2 ? mx[l] : fmax2;
    return _mm256_movemask_ps(vbad) ? NAN : fmax2;
}
#endif

/* f_i = w_i L_i d_i for every moving vertex (eq. 3.32 as corrected by
 * DESIGN §4), into s->blk_f. Returns max |f_i|² (NaN when an input is not
 * finite). */
static double field_pass(volume_state_t *s, const float *pos)
{
#if defined(__x86_64__) && defined(__GNUC__)
    if (s->use_avx2)
        return field_blocks_avx2(s, pos);
#endif
    return field_blocks_portable(s, pos);
}

/* Sums over the faces of the exact expansion of eq. 3.29, 6 × (thesis
 * eq. 3.30): (a + λfa)·((b + λfb) × (c + λfc)) =
 *   a·(b×c) + λ[fa·(b×c) + a·m] + λ²[a·(fb×fc) + fa·m] + λ³ fa·(fb×fc),
 * with m = b×fc + fb×c. out[0..3] = λ³, λ², λ, 1 coefficients; faces
 * [t0, t1). */
static void face_sums_portable(const volume_state_t *s, const float *pos, uint32_t t0, uint32_t t1,
                               double out[4])
{
    const size_t m = s->face_count, L = VOLUME_LANES;
    const int32_t *A = s->corner, *B = A + m, *C = B + m, *FA = C + m, *FB = FA + m, *FC = FB + m;
    const double ox = s->mesh->origin[0], oy = s->mesh->origin[1], oz = s->mesh->origin[2];
    const float *F = s->blk_f;
    double k0 = 0.0, k1 = 0.0, k2 = 0.0, k3 = 0.0;
    for (uint32_t t = t0; t < t1; t++) {
        const float *pa = pos + A[t], *pb = pos + B[t], *pc = pos + C[t];
        const float *ga = F + FA[t], *gb = F + FB[t], *gc = F + FC[t];
        double ax = pa[0] - ox, ay = pa[1] - oy, az = pa[2] - oz;
        double bx = pb[0] - ox, by = pb[1] - oy, bz = pb[2] - oz;
        double cx = pc[0] - ox, cy = pc[1] - oy, cz = pc[2] - oz;
        double fax = ga[0], fay = ga[L], faz = ga[2 * L];
        double fbx = gb[0], fby = gb[L], fbz = gb[2 * L];
        double fcx = gc[0], fcy = gc[L], fcz = gc[2 * L];
        double bcx = by * cz - bz * cy, bcy = bz * cx - bx * cz, bcz = bx * cy - by * cx;
        double ffx = fby * fcz - fbz * fcy, ffy = fbz * fcx - fbx * fcz;
        double ffz = fbx * fcy - fby * fcx;
        double mx = by * fcz - bz * fcy + fby * cz - fbz * cy;
        double my = bz * fcx - bx * fcz + fbz * cx - fbx * cz;
        double mz = bx * fcy - by * fcx + fbx * cy - fby * cx;
        k3 += ax * bcx + ay * bcy + az * bcz;
        k2 += fax * bcx + fay * bcy + faz * bcz + ax * mx + ay * my + az * mz;
        k1 += ax * ffx + ay * ffy + az * ffz + fax * mx + fay * my + faz * mz;
        k0 += fax * ffx + fay * ffy + faz * ffz;
    }
    out[0] = k0, out[1] = k1, out[2] = k2, out[3] = k3;
}

#if defined(__x86_64__) && defined(__GNUC__)
/* Gathers one coordinate of four corners (float) as doubles about `o`. */
__attribute__((target("avx2,fma"))) static inline __m256d gather4(const float *base, __m128i idx,
                                                                  __m256d o)
{
    return _mm256_sub_pd(_mm256_cvtps_pd(_mm_i32gather_ps(base, idx, 4)), o);
}

/* Four faces at a time: the corners' positions and fields come by gathers
 * and are widened to double (the same values as the portable loop), the
 * products in double with FMA. Returns the first face it did not do. */
__attribute__((target("avx2,fma"))) static uint32_t face_sums_avx2(const volume_state_t *s,
                                                                   const float *pos, double out[4])
{
    const size_t m = s->face_count, L = VOLUME_LANES;
    const int32_t *A = s->corner, *B = A + m, *C = B + m, *FA = C + m, *FB = FA + m, *FC = FB + m;
    const __m256d ox = _mm256_set1_pd(s->mesh->origin[0]), oy = _mm256_set1_pd(s->mesh->origin[1]),
                  oz = _mm256_set1_pd(s->mesh->origin[2]), zero = _mm256_setzero_pd();
    const float *F = s->blk_f;
    __m256d k0 = zero, k1 = zero, k2 = zero, k3 = zero;
    uint32_t t = 0;
    for (; t + 4 <= m; t += 4) {
        __m128i b = _mm_loadu_si128((const __m128i *)(B + t));
        __m128i c = _mm_loadu_si128((const __m128i *)(C + t));
        __m128i gb = _mm_loadu_si128((const __m128i *)(FB + t));
        __m128i gc = _mm_loadu_si128((const __m128i *)(FC + t));
        __m256d bx = gather4(pos, b, ox), by = gather4(pos + 1, b, oy);
        __m256d bz = gather4(pos + 2, b, oz), cx = gather4(pos, c, ox);
        __m256d cy = gather4(pos + 1, c, oy), cz = gather4(pos + 2, c, oz);
        __m256d fbx = gather4(F, gb, zero), fby = gather4(F + L, gb, zero),
                fbz = gather4(F + 2 * L, gb, zero);
        __m256d fcx = gather4(F, gc, zero), fcy = gather4(F + L, gc, zero),
                fcz = gather4(F + 2 * L, gc, zero);
        /* b×c, fb×fc, m = b×fc + fb×c */
        __m256d bcx = _mm256_fmsub_pd(by, cz, _mm256_mul_pd(bz, cy));
        __m256d bcy = _mm256_fmsub_pd(bz, cx, _mm256_mul_pd(bx, cz));
        __m256d bcz = _mm256_fmsub_pd(bx, cy, _mm256_mul_pd(by, cx));
        __m256d ffx = _mm256_fmsub_pd(fby, fcz, _mm256_mul_pd(fbz, fcy));
        __m256d ffy = _mm256_fmsub_pd(fbz, fcx, _mm256_mul_pd(fbx, fcz));
        __m256d ffz = _mm256_fmsub_pd(fbx, fcy, _mm256_mul_pd(fby, fcx));
        __m256d mx = _mm256_add_pd(_mm256_fmsub_pd(by, fcz, _mm256_mul_pd(bz, fcy)),
                                   _mm256_fmsub_pd(fby, cz, _mm256_mul_pd(fbz, cy)));
        __m256d my = _mm256_add_pd(_mm256_fmsub_pd(bz, fcx, _mm256_mul_pd(bx, fcz)),
                                   _mm256_fmsub_pd(fbz, cx, _mm256_mul_pd(fbx, cz)));
        __m256d mz = _mm256_add_pd(_mm256_fmsub_pd(bx, fcy, _mm256_mul_pd(by, fcx)),
                                   _mm256_fmsub_pd(fbx, cy, _mm256_mul_pd(fby, cx)));
        __m128i a = _mm_loadu_si128((const __m128i *)(A + t));
        __m128i ga = _mm_loadu_si128((const __m128i *)(FA + t));
        __m256d ax = gather4(pos, a, ox), ay = gather4(pos + 1, a, oy);
        __m256d az = gather4(pos + 2, a, oz);
        __m256d fax = gather4(F, ga, zero), fay = gather4(F + L, ga, zero),
                faz = gather4(F + 2 * L, ga, zero);
        k3 = _mm256_fmadd_pd(ax, bcx, _mm256_fmadd_pd(ay, bcy, _mm256_fmadd_pd(az, bcz, k3)));
        k2 = _mm256_fmadd_pd(fax, bcx, _mm256_fmadd_pd(fay, bcy, _mm256_fmadd_pd(faz, bcz, k2)));
        k2 = _mm256_fmadd_pd(ax, mx, _mm256_fmadd_pd(ay, my, _mm256_fmadd_pd(az, mz, k2)));
        k1 = _mm256_fmadd_pd(ax, ffx, _mm256_fmadd_pd(ay, ffy, _mm256_fmadd_pd(az, ffz, k1)));
        k1 = _mm256_fmadd_pd(fax, mx, _mm256_fmadd_pd(fay, my, _mm256_fmadd_pd(faz, mz, k1)));
        k0 = _mm256_fmadd_pd(fax, ffx, _mm256_fmadd_pd(fay, ffy, _mm256_fmadd_pd(faz, ffz, k0)));
    }
    double l[4][4];
    _mm256_storeu_pd(l[0], k0);
    _mm256_storeu_pd(l[1], k1);
    _mm256_storeu_pd(l[2], k2);
    _mm256_storeu_pd(l[3], k3);
    for (int j = 0; j < 4; j++)
        out[j] = (l[j][0] + l[j][1]) + (l[j][2] + l[j][3]);
    return t;
}
#endif

static void face_pass(const volume_state_t *s, const float *pos, double out[4])
{
#if defined(__x86_64__) && defined(__GNUC__)
    if (s->use_avx2) {
        double tail[4];
        uint32_t t = face_sums_avx2(s, pos, out);
        face_sums_portable(s, pos, t, s->face_count, tail);
        for (int j = 0; j < 4; j++)
            out[j] += tail[j];
        return;
    }
#endif
    face_sums_portable(s, pos, 0, s->face_count, out);
}

/* v'' = v' + λ f on the moving vertices with a field; a straight copy
 * elsewhere (and everywhere when λ = 0), so untouched vertices keep their
 * bits. `in` and `out` may be the same array. */
static void apply_field(const volume_state_t *s, const float *in, float *out, double lambda)
{
    if (out != in)
        memcpy(out, in, sizeof(float) * 3 * s->n);
    if (lambda == 0.0)
        return;
    for (uint32_t a = 0; a < s->moving_count; a++) {
        uint32_t i = s->active[a];
        if (s->w[i] == 0.0f)
            continue;
        const float *f = s->blk_f + s->fidx[i];
        for (int k = 0; k < 3; k++)
            out[3 * i + k] = (float)((double)in[3 * i + k] + lambda * f[k * VOLUME_LANES]);
    }
}

/* One ROI's step: the cubic (c0..c2 from the face sums, the constant term
 * c3 = the volume to give back), its λ, and the volume change Δ = P(λ) - P(0)
 * that λ makes. */
typedef struct step {
    double coef[4];
    double lambda, delta, fmax;
    uint32_t status;
} step_t;

static void solve_step(const volume_state_t *s, double c3, double fmax2, step_t *st)
{
    st->coef[3] = c3;
    st->lambda = 0.0;
    st->delta = 0.0;
    st->fmax = sqrt(fmax2);
    if (c3 == 0.0) {
        st->status = VOLUME_UNCHANGED;
        return;
    }
    if (s->field_zero || fmax2 == 0.0) {
        st->status = VOLUME_NO_FIELD;
        return;
    }
    double lambda;
    if (cubic_smallest_real_root(st->coef, &lambda) != 0 ||
        fabs(lambda) * st->fmax > s->max_displacement) {
        st->status = VOLUME_NO_ROOT;
        return;
    }
    st->lambda = lambda;
    st->delta = ((st->coef[0] * lambda + st->coef[1]) * lambda + st->coef[2]) * lambda;
    st->status = VOLUME_CORRECTED;
}

static void fill_report(volume_report_t *r, double v0, double before, const step_t *st)
{
    if (!r)
        return;
    r->rest = v0;
    r->before = before;
    r->after = before + st->delta;
    r->lambda = st->lambda;
    memcpy(r->coef, st->coef, sizeof r->coef);
    r->max_field = st->fmax;
    r->status = st->status;
}

static bool finite4(const double c[4])
{
    return isfinite(c[0]) && isfinite(c[1]) && isfinite(c[2]) && isfinite(c[3]);
}

int volume_correct(volume_state_t *s, const float *roi_positions, float *corrected,
                   volume_report_t *r)
{
    if (r)
        memset(r, 0, sizeof *r);
    if (!s || !roi_positions || !corrected)
        return MT_ERR_INVALID;
    double fmax2 = field_pass(s, roi_positions), k[4];
    face_pass(s, roi_positions, k);
    if (!isfinite(fmax2) || !finite4(k)) {
        apply_field(s, roi_positions, corrected, 0.0);
        return MT_ERR_INVALID;
    }
    step_t st;
    for (int j = 0; j < 3; j++)
        st.coef[j] = k[j] / 6.0;
    double c3 = (k[3] - s->patch_rest6) / 6.0; /* V(v') - V0 */
    solve_step(s, c3, fmax2, &st);
    apply_field(s, roi_positions, corrected, st.lambda);
    fill_report(r, s->mesh->rest_volume, s->mesh->rest_volume + c3, &st);
    return 0;
}

/* ---- several ROIs ------------------------------------------------------------ */

typedef struct foreign {
    uint32_t local; /* in this ROI (a boundary vertex here) */
    uint32_t roi;   /* the ROI that moves it */
    uint32_t other; /* its local id there */
} foreign_t;

typedef struct set_roi {
    volume_state_t *s;
    foreign_t *foreign;
    uint32_t foreign_count;
    uint32_t *not_owned; /* indices into s->faces of faces an earlier ROI moves too */
    uint32_t not_owned_count;
    double owned_rest6;  /* 6 × the bind volume of the faces this ROI owns */
} set_roi_t;

struct volume_set {
    uint32_t count;
    set_roi_t *rois;
    step_t *steps;
    double *excess; /* E_k */
};

void volume_set_destroy(volume_set_t **pset)
{
    if (!pset || !*pset)
        return;
    volume_set_t *set = *pset;
    for (uint32_t k = 0; set->rois && k < set->count; k++) {
        free(set->rois[k].foreign);
        free(set->rois[k].not_owned);
    }
    free(set->rois);
    free(set->steps);
    free(set->excess);
    free(set);
    *pset = NULL;
}

int volume_set_create(volume_state_t *const *states, uint32_t count, volume_set_t **out,
                      mt_diag_t *d)
{
    if (out)
        *out = NULL;
    if (!states || !out || count == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "volume set: %s",
                           !out ? "NULL out" : count == 0 ? "no states" : "NULL states");
    for (uint32_t k = 0; k < count; k++) {
        if (!states[k])
            return mt_diag_set(d, MT_ERR_INVALID, "volume set: state %u is NULL", k);
        if (states[k]->mesh != states[0]->mesh)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "volume set: state %u is bound to another volume mesh than state 0", k);
        for (uint32_t j = 0; j < k; j++)
            if (states[j] == states[k])
                return mt_diag_set(d, MT_ERR_INVALID, "volume set: states %u and %u are the same", j, k);
    }
    const volume_mesh_t *mesh = states[0]->mesh;
    volume_set_t *set = calloc(1, sizeof *set);
    uint32_t *owner = malloc(sizeof(uint32_t) * mesh->welded_count);
    uint32_t *owner_local = malloc(sizeof(uint32_t) * mesh->welded_count);
    int err = 0;
    if (!set || !owner || !owner_local)
        goto nomem;
    set->count = count;
    set->rois = calloc(count, sizeof *set->rois);
    set->steps = calloc(count, sizeof *set->steps);
    set->excess = calloc(count, sizeof *set->excess);
    if (!set->rois || !set->steps || !set->excess)
        goto nomem;
    for (uint32_t w = 0; w < mesh->welded_count; w++)
        owner[w] = UINT32_MAX;
    for (uint32_t k = 0; k < count; k++) {
        const volume_state_t *s = states[k];
        for (uint32_t i = 0; i < s->n; i++) {
            if (!s->moving[i])
                continue;
            uint32_t w = s->welded[i];
            if (owner[w] != UINT32_MAX) {
                err = mt_diag_set(d, MT_ERR_INVALID,
                                  "volume set: welded vertex %u is moved by ROI %u and ROI %u: separate "
                                  "ROIs must not share a free or handle vertex",
                                  w, owner[w], k);
                goto fail;
            }
            owner[w] = k;
            owner_local[w] = i;
        }
    }
    for (uint32_t k = 0; k < count; k++) {
        volume_state_t *s = states[k];
        set_roi_t *sr = &set->rois[k];
        sr->s = s;
        uint32_t nf = 0, no = 0;
        for (uint32_t i = 0; i < s->n; i++) {
            uint32_t o = owner[s->welded[i]];
            nf += o != UINT32_MAX && o != k;
        }
        for (uint32_t t = 0; t < s->face_count; t++) {
            bool earlier = false;
            for (int c = 0; c < 3; c++) {
                uint32_t o = owner[s->welded[s->faces[3 * t + c]]];
                earlier |= o != UINT32_MAX && o < k;
            }
            no += earlier;
        }
        sr->foreign = malloc(sizeof(foreign_t) * (nf ? nf : 1));
        sr->not_owned = malloc(sizeof(uint32_t) * (no ? no : 1));
        if (!sr->foreign || !sr->not_owned)
            goto nomem;
        for (uint32_t i = 0; i < s->n; i++) {
            uint32_t o = owner[s->welded[i]];
            if (o != UINT32_MAX && o != k)
                sr->foreign[sr->foreign_count++] =
                    (foreign_t){.local = i, .roi = o, .other = owner_local[s->welded[i]]};
        }
        for (uint32_t t = 0; t < s->face_count; t++) {
            bool earlier = false;
            for (int c = 0; c < 3; c++) {
                uint32_t o = owner[s->welded[s->faces[3 * t + c]]];
                earlier |= o != UINT32_MAX && o < k;
            }
            if (earlier)
                sr->not_owned[sr->not_owned_count++] = t;
        }
        /* The owned faces' bind volume, summed as a frame will sum it. */
        for (uint32_t i = 0; i < s->n; i++)
            memcpy(s->work + 3 * i, mesh->positions + 3 * (size_t)s->welded[i], sizeof(float) * 3);
        double not_owned6 = listed_volume6(s, s->work, sr->not_owned, sr->not_owned_count);
        sr->owned_rest6 = s->patch_rest6 - not_owned6;
    }
    free(owner);
    free(owner_local);
    *out = set;
    return 0;
nomem:
    err = mt_diag_set(d, MT_ERR_NOMEM, "volume set: out of memory");
fail:
    free(owner);
    free(owner_local);
    volume_set_destroy(&set);
    return err;
}

int volume_set_correct(volume_set_t *set, const float *const *roi_positions,
                       float *const *corrected, volume_report_t *reports, volume_report_t *total)
{
    if (reports && set)
        memset(reports, 0, sizeof *reports * set->count);
    if (total)
        memset(total, 0, sizeof *total);
    if (!set || !roi_positions || !corrected)
        return MT_ERR_INVALID;
    for (uint32_t k = 0; k < set->count; k++)
        if (!roi_positions[k] || !corrected[k])
            return MT_ERR_INVALID;
    /* In turn (see the header): E_k = what ROI k's owned faces gained since
     * bind; ROI k's cubic gives back E_k plus the debt `carry` that earlier
     * ROIs could not pay, so after the last ROI the whole mesh is at V0. */
    double carry = 0.0;
    int ret = 0;
    for (uint32_t k = 0; k < set->count; k++) {
        set_roi_t *sr = &set->rois[k];
        volume_state_t *s = sr->s;
        const float *pos = roi_positions[k];
        if (sr->foreign_count) {
            memcpy(s->work, pos, sizeof(float) * 3 * s->n);
            for (uint32_t j = 0; j < sr->foreign_count; j++) {
                const foreign_t *fr = &sr->foreign[j];
                const float *src = fr->roi < k ? corrected[fr->roi] : roi_positions[fr->roi];
                memcpy(s->work + 3 * fr->local, src + 3 * fr->other, sizeof(float) * 3);
            }
            pos = s->work;
        }
        double fmax2 = field_pass(s, pos), kk[4];
        face_pass(s, pos, kk);
        double owned6 = kk[3] - listed_volume6(s, pos, sr->not_owned, sr->not_owned_count);
        step_t *st = &set->steps[k];
        if (!isfinite(fmax2) || !finite4(kk) || !isfinite(owned6)) {
            apply_field(s, roi_positions[k], corrected[k], 0.0);
            memset(st, 0, sizeof *st);
            st->status = VOLUME_NO_ROOT;
            set->excess[k] = 0.0;
            ret = MT_ERR_INVALID;
            continue;
        }
        set->excess[k] = (owned6 - sr->owned_rest6) / 6.0;
        for (int j = 0; j < 3; j++)
            st->coef[j] = kk[j] / 6.0;
        solve_step(s, set->excess[k] + carry, fmax2, st);
        apply_field(s, roi_positions[k], corrected[k], st->lambda);
        carry += set->excess[k] + st->delta;
    }
    /* Reports: V(all v') = V0 + Σ E_k, and each step changes the whole
     * mesh's volume by its Δ_k. */
    double v0 = set->rois[0].s->mesh->rest_volume, vol = v0;
    for (uint32_t k = 0; k < set->count; k++)
        vol += set->excess[k];
    if (total) {
        total->rest = v0;
        total->before = vol;
    }
    uint32_t worst = 0;
    for (uint32_t k = 0; k < set->count; k++) {
        const step_t *st = &set->steps[k];
        fill_report(reports ? &reports[k] : NULL, v0, vol, st);
        vol += st->delta;
        if (st->status > worst)
            worst = st->status;
    }
    if (total) {
        total->after = vol;
        total->status = worst;
    }
    return ret;
}
