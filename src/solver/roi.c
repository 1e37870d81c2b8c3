/* Regions of interest from handles and parts (thesis Algorithm 3.1 for several handles, DESIGN §3.1). */
#include "solver/roi.h"
#include "solver/roi_internal.h"

#include "core/sort.h"
#include "mesh/dijkstra.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- small containers ---------------------------------------------------- */

typedef struct vec {
    uint32_t *v;
    uint32_t n, cap;
} vec_t;

static int vec_push(vec_t *a, uint32_t x)
{
    if (a->n == a->cap) {
        uint32_t cap = a->cap ? 2 * a->cap : 64;
        uint32_t *p = realloc(a->v, sizeof(uint32_t) * cap);
        if (!p)
            return MT_ERR_NOMEM;
        a->v = p;
        a->cap = cap;
    }
    a->v[a->n++] = x;
    return 0;
}

static void vec_free(vec_t *a)
{
    free(a->v);
    *a = (vec_t){0};
}

static void *xcalloc(size_t count, size_t size)
{
    return calloc(count ? count : 1, size);
}

/* ---- workspace ----------------------------------------------------------- */

typedef struct work {
    const mesh_topology_t *t;
    const float *pos;
    uint32_t n; /* welded count */

    /* Bounded Dijkstras over the welded graph: the last ball's distances
     * and settled vertices (each run clears the previous one's only). */
    dijkstra_graph_t graph;
    dijkstra_t dj;

    /* Handles: nearest-handle owner of every vertex (MESH_NONE if none) and
     * CSR handle -> its vertices (ascending). */
    double *best;
    uint32_t *owner;
    uint32_t *hv_offset, *hv;

    /* Set membership by epoch stamps, so no set is ever cleared in O(n). */
    uint32_t *in_s, *in_b, *in_part;
    uint32_t epoch_s, epoch_b, epoch_p;

    /* Parts: CSR part -> vertices; sorted copy of the adjacency pairs. */
    uint32_t part_count;
    uint32_t *pv_offset, *pv;
    uint32_t *adj; /* 2×adj_count, sorted by (a, b) with a < b */
    uint32_t adj_count;
} work_t;

static void work_free(work_t *w)
{
    dijkstra_free(&w->dj);
    free(w->best);
    free(w->owner);
    free(w->hv_offset);
    free(w->hv);
    free(w->in_s);
    free(w->in_b);
    free(w->in_part);
    free(w->pv_offset);
    free(w->pv);
    free(w->adj);
}

/* ---- bounded multi-source Dijkstra ---------------------------------------- */

/* Settles every vertex within `radius` of the sources (distance 0) into
 * w->dj.settled, in settle order, their distances in w->dj.dist until the
 * next ball. Only the ball and its ring are visited: nothing beyond the
 * radius enters the queue, so the search dies out at the ball's edge instead
 * of sweeping the mesh (a full geodesic_dijkstra per handle would cost
 * O(n log n) each). *beyond says whether some vertex outside the ball was
 * reached, i.e. whether the ball leaves part of the sources' components out. */
static int ball(work_t *w, const uint32_t *src, uint32_t src_count, double radius, bool *beyond)
{
    dijkstra_bounds_t b = {.radius = radius};
    int err = dijkstra_run(&w->dj, &w->graph, src, src_count, &b);
    *beyond = !err && !dijkstra_covers_components(&w->dj, &w->graph);
    return err;
}

/* ---- handles --------------------------------------------------------------- */

static const float *pos_of(const roi_disc_t *c, uint32_t v)
{
    return c->positions + 3 * (size_t)c->topology->welded_rep[v];
}

static double dist2(const float *a, const float *b)
{
    double x = (double)a[0] - b[0], y = (double)a[1] - b[1], z = (double)a[2] - b[2];
    return x * x + y * y + z * z;
}

/* Whether the ball's vertices span a frame: the farthest one from the hit
 * vertex, a, sets the disc's length L; some vertex must lie at least
 * ROI_DISC_MIN_HEIGHT × L off the line hit–a (|(b − p)×(a − p)| >= h L²).
 * One vertex, two, or a row of them do not: a rigid motion that fixes them
 * may still turn about their line, so the handle holds no orientation and a
 * part grabbed there spins about it (docs/deformation.md, "The handle's disc"). */
static bool disc_spans(const roi_disc_t *c)
{
    const dijkstra_t *dj = c->dj;
    const float *p = pos_of(c, c->hit), *a = NULL;
    double l2 = 0.0;
    for (uint32_t i = 0; i < dj->settled_count; i++) {
        uint32_t v = dj->settled[i];
        double d2 = dist2(pos_of(c, v), p);
        if (dj->dist[v] <= c->radius && d2 > l2)
            l2 = d2, a = pos_of(c, v);
    }
    if (!a)
        return false;
    double e[3] = {(double)a[0] - p[0], (double)a[1] - p[1], (double)a[2] - p[2]};
    double need = ROI_DISC_MIN_HEIGHT * ROI_DISC_MIN_HEIGHT * l2 * l2;
    for (uint32_t i = 0; i < dj->settled_count; i++) {
        uint32_t v = dj->settled[i];
        if (!(dj->dist[v] <= c->radius))
            continue;
        const float *b = pos_of(c, v);
        double f[3] = {(double)b[0] - p[0], (double)b[1] - p[1], (double)b[2] - p[2]};
        double x = e[1] * f[2] - e[2] * f[1], y = e[2] * f[0] - e[0] * f[2], z = e[0] * f[1] - e[1] * f[0];
        if (x * x + y * y + z * z >= need)
            return true;
    }
    return false;
}

static bool in_part(const roi_disc_t *c, uint32_t home, uint32_t v)
{
    return c->parts->part_of_vertex[v] == home;
}

/* The hit vertex's largest incident face with every corner in its part
 * (ties: the first), MESH_NONE for none. */
static uint32_t widest_face(const roi_disc_t *c, uint32_t home)
{
    const mesh_topology_t *t = c->topology;
    uint32_t best = MESH_NONE;
    double best_a = 0.0;
    for (uint32_t e = t->vf_offset[c->hit]; e < t->vf_offset[c->hit + 1]; e++) {
        const uint32_t *f = t->faces + 3 * (size_t)t->vf[e];
        if (!in_part(c, home, f[0]) || !in_part(c, home, f[1]) || !in_part(c, home, f[2]))
            continue;
        const float *a = pos_of(c, f[0]), *b = pos_of(c, f[1]), *q = pos_of(c, f[2]);
        double u[3] = {(double)b[0] - a[0], (double)b[1] - a[1], (double)b[2] - a[2]};
        double w[3] = {(double)q[0] - a[0], (double)q[1] - a[1], (double)q[2] - a[2]};
        double x = u[1] * w[2] - u[2] * w[1], y = u[2] * w[0] - u[0] * w[2], z = u[0] * w[1] - u[1] * w[0];
        double area2 = x * x + y * y + z * z;
        if (area2 > best_a)
            best_a = area2, best = t->vf[e];
    }
    return best;
}

/* Whether face `f` leaves a vertex of the part beside it: otherwise (a part,
 * or a small component, that is little more than the face) the disc would
 * swallow what the handle pulls against. */
static bool face_leaves_free(const roi_disc_t *c, uint32_t home, uint32_t f)
{
    const mesh_topology_t *t = c->topology;
    const uint32_t *v = t->faces + 3 * (size_t)f;
    for (int k = 0; k < 3; k++)
        for (uint32_t j = t->vv_offset[v[k]]; j < t->vv_offset[v[k] + 1]; j++) {
            uint32_t u = t->vv[j];
            if (u != v[0] && u != v[1] && u != v[2] && in_part(c, home, u))
                return true;
        }
    return false;
}

int roi__disc_visit(const roi_disc_t *c, int (*visit)(void *ctx, uint32_t v, double distance), void *ctx)
{
    const dijkstra_t *dj = c->dj;
    int err = 0;
    for (uint32_t i = 0; i < dj->settled_count && !err; i++) {
        uint32_t v = dj->settled[i];
        if (dj->dist[v] <= c->radius)
            err = visit(ctx, v, dj->dist[v]);
    }
    if (err || !c->may_grow || disc_spans(c))
        return err;
    /* One face, not the whole one-ring: three points are held whole by the
     * pull's centroid and its two orientation directions (9 = 3 + 2 × 3
     * coordinates), where a one-ring's centre, off the plane of its ring,
     * is free to sink along the normal (the disc's cupping, which the
     * orientation term leaves to the energy; docs/deformation.md). */
    if (!c->parts)
        return 0;
    uint32_t home = c->parts->part_of_vertex[c->hit];
    bool touches = false;
    for (uint32_t k = 0; k < 2 * c->parts->adjacency_count && !touches; k++)
        touches = c->parts->adjacency[k] == home;
    uint32_t f = touches ? widest_face(c, home) : MESH_NONE;
    if (f == MESH_NONE || !face_leaves_free(c, home, f))
        return 0;
    for (int k = 0; k < 3 && !err; k++) {
        uint32_t v = c->topology->faces[3 * (size_t)f + k];
        if (v != c->hit && !(dj->dist[v] <= c->radius))
            err = visit(ctx, v, sqrt(dist2(pos_of(c, v), pos_of(c, c->hit))));
    }
    return err;
}

/* handles_build's visit: the nearer hit vertex takes a vertex. */
typedef struct claim {
    work_t *w;
    uint32_t h;
} claim_t;

static int claim(void *ctx, uint32_t v, double distance)
{
    claim_t *c = ctx;
    if (distance < c->w->best[v]) {
        c->w->best[v] = distance;
        c->w->owner[v] = c->h;
    }
    return 0;
}

/* Each handle's vertex set: a ball of its radius around the hit vertex,
 * with a face of the hit vertex where the ball spans no frame
 * (roi__disc_visit); a vertex in several discs goes to the nearest hit
 * vertex (ties: the lower handle index, since handles are visited in order
 * and only a strictly smaller distance takes a vertex over). */
static int handles_build(work_t *w, const roi_desc_t *desc, double default_radius)
{
    uint32_t n = w->n, hc = desc->handle_count;
    for (uint32_t v = 0; v < n; v++) {
        w->best[v] = INFINITY;
        w->owner[v] = MESH_NONE;
    }
    for (uint32_t h = 0; h < hc; h++) {
        const roi_handle_t *rh = &desc->handles[h];
        double r = rh->radius > 0.0f ? (double)rh->radius : rh->radius < 0.0f ? 0.0 : default_radius;
        bool beyond;
        int err = ball(w, &rh->vertex, 1, r, &beyond);
        if (err)
            return err;
        bool may_grow = rh->radius >= 0.0f;
        if (!beyond && w->dj.settled_count > 1) {
            /* The radius swallows the whole component (a small separate piece,
             * e.g. an eye): nothing would be left to deform. Keep the half of
             * it nearest to the hit vertex, as for the fallback ball. */
            double dmax = 0.0;
            for (uint32_t i = 0; i < w->dj.settled_count; i++)
                dmax = fmax(dmax, w->dj.dist[w->dj.settled[i]]);
            r = 0.5 * dmax;
            may_grow = false;
        }
        roi_disc_t disc = {.topology = w->t, .positions = w->pos, .parts = desc->parts,
                           .dj = &w->dj, .hit = rh->vertex, .radius = r, .may_grow = may_grow};
        roi__disc_visit(&disc, claim, &(claim_t){.w = w, .h = h});
    }
    w->hv_offset = xcalloc((size_t)hc + 1, sizeof(uint32_t));
    if (!w->hv_offset)
        return MT_ERR_NOMEM;
    for (uint32_t v = 0; v < n; v++)
        if (w->owner[v] != MESH_NONE)
            w->hv_offset[w->owner[v] + 1]++;
    for (uint32_t h = 0; h < hc; h++)
        w->hv_offset[h + 1] += w->hv_offset[h];
    w->hv = xcalloc(w->hv_offset[hc], sizeof(uint32_t));
    uint32_t *fill = xcalloc(hc, sizeof(uint32_t));
    if (!w->hv || !fill) {
        free(fill);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < n; v++)
        if (w->owner[v] != MESH_NONE) {
            uint32_t h = w->owner[v];
            w->hv[w->hv_offset[h] + fill[h]++] = v;
        }
    free(fill);
    return 0;
}

/* ---- parts ------------------------------------------------------------------ */

static int cmp_pair(const void *a, const void *b)
{
    const uint32_t *x = a, *y = b;
    if (x[0] != y[0])
        return (x[0] > y[0]) - (x[0] < y[0]);
    return (x[1] > y[1]) - (x[1] < y[1]);
}

static int parts_build(work_t *w, const partition_result_t *p, mt_diag_t *d)
{
    if (p->vertex_count != w->n || !p->part_of_vertex || (p->adjacency_count && !p->adjacency))
        return mt_diag_set(d, MT_ERR_INVALID,
                           "roi: the partition has %u vertices and the mesh %u welded vertices",
                           p->vertex_count, w->n);
    w->part_count = p->part_count;
    w->pv_offset = xcalloc((size_t)p->part_count + 1, sizeof(uint32_t));
    w->pv = xcalloc(w->n, sizeof(uint32_t));
    w->in_part = xcalloc(p->part_count, sizeof(uint32_t));
    w->adj = xcalloc(2 * (size_t)p->adjacency_count, sizeof(uint32_t));
    if (!w->pv_offset || !w->pv || !w->in_part || !w->adj)
        return MT_ERR_NOMEM;
    for (uint32_t v = 0; v < w->n; v++) {
        uint32_t q = p->part_of_vertex[v];
        if (q == MESH_NONE)
            continue;
        if (q >= p->part_count)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "roi: the partition puts vertex %u in part %u of %u", v, q,
                               p->part_count);
        w->pv_offset[q + 1]++;
    }
    for (uint32_t q = 0; q < p->part_count; q++)
        w->pv_offset[q + 1] += w->pv_offset[q];
    for (uint32_t v = 0; v < w->n; v++) {
        uint32_t q = p->part_of_vertex[v];
        if (q != MESH_NONE)
            w->pv[w->pv_offset[q] + w->in_part[q]++] = v;
    }
    memset(w->in_part, 0, sizeof(uint32_t) * (p->part_count ? p->part_count : 1));
    for (uint32_t a = 0; a < p->adjacency_count; a++) {
        uint32_t x = p->adjacency[2 * a], y = p->adjacency[2 * a + 1];
        if (x >= p->part_count || y >= p->part_count)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "roi: partition adjacency pair %u (%u, %u) names a part >= %u", a, x,
                               y, p->part_count);
        w->adj[2 * a] = x < y ? x : y;
        w->adj[2 * a + 1] = x < y ? y : x;
    }
    w->adj_count = p->adjacency_count;
    qsort(w->adj, w->adj_count, 2 * sizeof(uint32_t), cmp_pair);
    return 0;
}

static bool parts_touch(const work_t *w, uint32_t a, uint32_t b)
{
    if (a == b)
        return true;
    uint32_t key[2] = {a < b ? a : b, a < b ? b : a};
    return bsearch(key, w->adj, w->adj_count, 2 * sizeof(uint32_t), cmp_pair) != NULL;
}

/* ---- groups: the ROIs under construction --------------------------------- */

typedef struct group {
    vec_t members; /* handle indices, ascending */
    vec_t s, b;    /* ROI vertices (FREE + HANDLE) and boundary, welded ids */
    bool bounded;
    double bound_radius;
    uint32_t grown;
    int err;
    char why[sizeof(((mt_diag_t *)0)->msg)];
} group_t;

static void group_free(group_t *g)
{
    vec_free(&g->members);
    vec_free(&g->s);
    vec_free(&g->b);
}

static bool in_s(const work_t *w, uint32_t v) { return w->in_s[v] == w->epoch_s; }

static int s_add(work_t *w, group_t *g, uint32_t v)
{
    if (in_s(w, v))
        return 0;
    w->in_s[v] = w->epoch_s;
    return vec_push(&g->s, v);
}

/* Boundary = 1-ring of S outside S (thesis Algorithm 3.1's inner loop). */
static int ring(work_t *w, group_t *g)
{
    const uint32_t *off = w->t->vv_offset, *vv = w->t->vv;
    w->epoch_b++;
    g->b.n = 0;
    for (uint32_t i = 0; i < g->s.n; i++) {
        uint32_t v = g->s.v[i];
        for (uint32_t k = off[v]; k < off[v + 1]; k++) {
            uint32_t u = vv[k];
            if (in_s(w, u) || w->in_b[u] == w->epoch_b)
                continue;
            w->in_b[u] = w->epoch_b;
            int err = vec_push(&g->b, u);
            if (err)
                return err;
        }
    }
    return 0;
}

/* The handle vertices of the group's members. */
static int group_sources(const work_t *w, const group_t *g, bool partless_only,
                         const uint32_t *home, vec_t *src)
{
    src->n = 0;
    for (uint32_t i = 0; i < g->members.n; i++) {
        uint32_t h = g->members.v[i];
        if (partless_only && home[h] != MESH_NONE)
            continue;
        for (uint32_t k = w->hv_offset[h]; k < w->hv_offset[h + 1]; k++) {
            int err = vec_push(src, w->hv[k]);
            if (err)
                return err;
        }
    }
    return 0;
}

/* Replaces S by the geodesic ball of `radius` around `src` (restricted to S
 * when `restrict_to_s`, else added to S). When the ball covers the whole of
 * the sources' components no ring would be left, so it shrinks to half of
 * the largest distance reached: the farthest vertex then lies outside. */
static int apply_ball(work_t *w, group_t *g, const vec_t *src, double radius, bool restrict_to_s)
{
    bool beyond;
    int err = ball(w, src->v, src->n, radius, &beyond);
    if (err)
        return err;
    double r = radius;
    if (!beyond) {
        double dmax = 0.0;
        for (uint32_t i = 0; i < w->dj.settled_count; i++)
            if (w->dj.dist[w->dj.settled[i]] > dmax)
                dmax = w->dj.dist[w->dj.settled[i]];
        r = 0.5 * dmax;
    }
    if (restrict_to_s) {
        uint32_t old_epoch = w->epoch_s++;
        g->s.n = 0;
        for (uint32_t i = 0; i < w->dj.settled_count && !err; i++) {
            uint32_t v = w->dj.settled[i];
            if (w->in_s[v] == old_epoch && w->dj.dist[v] <= r)
                err = s_add(w, g, v);
        }
    } else {
        for (uint32_t i = 0; i < w->dj.settled_count && !err; i++)
            if (w->dj.dist[w->dj.settled[i]] <= r)
                err = s_add(w, g, w->dj.settled[i]);
    }
    g->bounded = true;
    g->bound_radius = r;
    return err;
}

/* The first member handle without a FREE vertex in the 1-ring of its
 * vertices, or MESH_NONE. FREE = in S and not a handle vertex. */
static uint32_t walled_in_handle(const work_t *w, const group_t *g)
{
    const uint32_t *off = w->t->vv_offset, *vv = w->t->vv;
    for (uint32_t i = 0; i < g->members.n; i++) {
        uint32_t h = g->members.v[i];
        bool ok = false;
        for (uint32_t k = w->hv_offset[h]; k < w->hv_offset[h + 1] && !ok; k++) {
            uint32_t v = w->hv[k];
            for (uint32_t e = off[v]; e < off[v + 1] && !ok; e++)
                ok = in_s(w, vv[e]) && w->owner[vv[e]] == MESH_NONE;
        }
        if (!ok)
            return h;
    }
    return MESH_NONE;
}

/* Builds S and B of one group. On a refusal, g->err and g->why are set and S
 * and B are left as they were (the caller still looks at them for overlaps:
 * merging with a neighbouring ROI may cure the problem). */
static int group_build(work_t *w, group_t *g, const roi_desc_t *desc, const uint32_t *home,
                       double fallback, vec_t *src)
{
    int err = 0;
    w->epoch_s++;
    w->epoch_p++;
    g->s.n = g->b.n = 0;
    g->bounded = false;
    g->bound_radius = 0.0;
    g->grown = 0;
    g->err = 0;
    g->why[0] = 0;
    bool partless = false;
    for (uint32_t i = 0; i < g->members.n && !err; i++) {
        uint32_t h = g->members.v[i];
        for (uint32_t k = w->hv_offset[h]; k < w->hv_offset[h + 1] && !err; k++)
            err = s_add(w, g, w->hv[k]);
        uint32_t q = home[h];
        if (q == MESH_NONE) {
            partless = true;
            continue;
        }
        if (w->in_part[q] == w->epoch_p)
            continue;
        w->in_part[q] = w->epoch_p;
        for (uint32_t k = w->pv_offset[q]; k < w->pv_offset[q + 1] && !err; k++)
            err = s_add(w, g, w->pv[k]);
    }
    /* A handle in no part (or no partition at all): a geodesic ball around it. */
    if (!err && partless && !(err = group_sources(w, g, true, home, src)))
        err = apply_ball(w, g, src, fallback, false);
    if (!err)
        err = ring(w, g);
    for (uint32_t round = 0; !err; round++) {
        if (g->b.n == 0) {
            /* The ROI is a whole component: nothing would hold it in place. */
            if (!(err = group_sources(w, g, false, home, src)) &&
                !(err = apply_ball(w, g, src, fallback, true)))
                err = ring(w, g);
            if (err)
                break;
        }
        uint32_t h = walled_in_handle(w, g);
        if (h == MESH_NONE && g->b.n == 0) {
            /* Cannot happen after apply_ball (its farthest vertex lies outside);
             * refuse rather than hand a solver a region held by nothing. */
            g->err = MT_ERR_EMPTY;
            snprintf(g->why, sizeof g->why,
                     "handle %u (welded vertex %u): its region of %u vertices has no boundary to "
                     "hold it in place", g->members.v[0], desc->handles[g->members.v[0]].vertex,
                     g->s.n);
            break;
        }
        if (h == MESH_NONE)
            break;
        if (round == ROI_MAX_GROW_RINGS || g->b.n == 0) {
            uint32_t size = w->hv_offset[h + 1] - w->hv_offset[h];
            g->err = MT_ERR_EMPTY;
            snprintf(g->why, sizeof g->why,
                     "handle %u (welded vertex %u, %u vertices): no free vertex around it even "
                     "after growing the region by %u rings (%u vertices, all held by handles or "
                     "walled in); use a smaller handle radius or fewer handles",
                     h, desc->handles[h].vertex, size, g->grown, g->s.n);
            break;
        }
        /* Grow by the ring (a tiny part swallowed by the handle radius). */
        for (uint32_t i = 0; i < g->b.n && !err; i++)
            err = s_add(w, g, g->b.v[i]);
        g->grown++;
        if (!err)
            err = ring(w, g);
    }
    return err;
}

/* ---- union-find over handles ------------------------------------------------ */

static uint32_t uf_find(uint32_t *uf, uint32_t x)
{
    while (uf[x] != x) {
        uf[x] = uf[uf[x]];
        x = uf[x];
    }
    return x;
}

static void uf_union(uint32_t *uf, uint32_t a, uint32_t b)
{
    a = uf_find(uf, a);
    b = uf_find(uf, b);
    /* The lower index is the root, so a group is named by its lowest handle. */
    if (a < b)
        uf[b] = a;
    else if (b < a)
        uf[a] = b;
}

/* ---- output ----------------------------------------------------------------- */

void roi_free(roi_t *r)
{
    if (!r)
        return;
    free(r->welded);
    free(r->rest);
    free(r->nbr_offset);
    free(r->nbr);
    free(r->faces);
    free(r->role);
    free(r->handle_of);
    free(r->handle_request);
    free(r->vertices);
    free(r->boundary);
    free(r->handle_vertices);
    free(r->parts);
    *r = (roi_t){0};
}

static uint32_t *copy_sorted(const uint32_t *a, uint32_t n)
{
    uint32_t *p = xcalloc(n, sizeof(uint32_t));
    if (p && n) {
        memcpy(p, a, sizeof(uint32_t) * n);
        qsort(p, n, sizeof(uint32_t), sort_cmp_u32);
    }
    return p;
}

/* Whether local face (a, b, c) is kept, at its lowest corner i: all corners
 * local and distinct (degenerate faces are left out). */
static bool face_at(uint32_t i, uint32_t a, uint32_t b, uint32_t c)
{
    return a != MESH_NONE && b != MESH_NONE && c != MESH_NONE && a != b && b != c && a != c &&
           i == (a < b ? (a < c ? a : c) : (b < c ? b : c));
}

int roi__assemble(const mesh_topology_t *t, const float *positions, const roi_sets_t *sets,
                  uint32_t *lmap, roi_t *r)
{
    uint32_t n = sets->s_count + sets->b_count;
    r->n = n;
    r->vertex_count = sets->s_count;
    r->boundary_count = sets->b_count;
    r->handle_count = sets->member_count;
    r->welded = xcalloc(n, sizeof(uint32_t));
    r->rest = xcalloc(3 * (size_t)n, sizeof(float));
    r->nbr_offset = xcalloc((size_t)n + 1, sizeof(uint32_t));
    r->role = xcalloc(n, sizeof(uint8_t));
    r->handle_of = xcalloc(n, sizeof(uint32_t));
    r->handle_request = xcalloc(sets->member_count, sizeof(uint32_t));
    r->vertices = copy_sorted(sets->s, sets->s_count);
    r->boundary = copy_sorted(sets->b, sets->b_count);
    if (!r->welded || !r->rest || !r->nbr_offset || !r->role || !r->handle_of ||
        !r->handle_request || !r->vertices || !r->boundary)
        return MT_ERR_NOMEM;
    if (sets->member_count)
        memcpy(r->handle_request, sets->members, sizeof(uint32_t) * sets->member_count);

    /* Local order = ascending welded id over ROI ∪ boundary (a merge of the
     * two sorted lists), so neighbour rows come out sorted from vv. */
    for (uint32_t i = 0, a = 0, b = 0; i < n; i++) {
        bool take_s = b == sets->b_count || (a < sets->s_count && r->vertices[a] < r->boundary[b]);
        r->welded[i] = take_s ? r->vertices[a++] : r->boundary[b++];
        r->role[i] = take_s ? MT_SOLVER_FREE : MT_SOLVER_BOUNDARY;
        lmap[r->welded[i]] = i;
    }

    size_t arcs = 0, faces = 0, handle_vertices = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t v = r->welded[i];
        memcpy(r->rest + 3 * (size_t)i, positions + 3 * (size_t)t->welded_rep[v], sizeof(float) * 3);
        uint32_t h = r->role[i] == MT_SOLVER_BOUNDARY || !sets->owner ? MESH_NONE : sets->owner[v];
        r->handle_of[i] = UINT32_MAX;
        if (h != MESH_NONE) {
            /* Members are ascending, so the local handle id is a search. */
            const uint32_t *m = bsearch(&h, sets->members, sets->member_count, sizeof(uint32_t),
                                        sort_cmp_u32);
            if (!m)
                return MT_ERR_INVALID; /* internal: overlapping groups are merged before */
            r->role[i] = MT_SOLVER_HANDLE;
            r->handle_of[i] = (uint32_t)(m - sets->members);
            handle_vertices++;
        }
        for (uint32_t k = t->vv_offset[v]; k < t->vv_offset[v + 1]; k++)
            arcs += lmap[t->vv[k]] != MESH_NONE;
        for (uint32_t k = t->vf_offset[v]; k < t->vf_offset[v + 1]; k++) {
            const uint32_t *f = t->faces + 3 * (size_t)t->vf[k];
            faces += face_at(i, lmap[f[0]], lmap[f[1]], lmap[f[2]]); /* once, at its lowest corner */
        }
    }
    r->free_count = r->vertex_count - (uint32_t)handle_vertices;
    r->handle_vertex_count = (uint32_t)handle_vertices;
    r->nbr = xcalloc(arcs, sizeof(uint32_t));
    r->faces = xcalloc(3 * faces, sizeof(uint32_t));
    r->handle_vertices = xcalloc(handle_vertices, sizeof(uint32_t));
    if (!r->nbr || !r->faces || !r->handle_vertices)
        return MT_ERR_NOMEM;
    uint32_t na = 0, nf = 0, nh = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t v = r->welded[i];
        if (r->role[i] == MT_SOLVER_HANDLE)
            r->handle_vertices[nh++] = v;
        for (uint32_t k = t->vv_offset[v]; k < t->vv_offset[v + 1]; k++)
            if (lmap[t->vv[k]] != MESH_NONE)
                r->nbr[na++] = lmap[t->vv[k]];
        r->nbr_offset[i + 1] = na;
        for (uint32_t k = t->vf_offset[v]; k < t->vf_offset[v + 1]; k++) {
            const uint32_t *f = t->faces + 3 * (size_t)t->vf[k];
            uint32_t a = lmap[f[0]], b = lmap[f[1]], c = lmap[f[2]];
            if (face_at(i, a, b, c)) {
                r->faces[3 * nf] = a;
                r->faces[3 * nf + 1] = b;
                r->faces[3 * nf + 2] = c;
                nf++;
            }
        }
    }
    r->face_count = nf;
    for (uint32_t i = 0; i < n; i++)
        lmap[r->welded[i]] = MESH_NONE;
    roi__refresh_view(r);
    return 0;
}

void roi__refresh_view(roi_t *r)
{
    r->view = (mt_solver_roi_t){
        .n = r->n,
        .rest = r->rest,
        .nbr_offset = r->nbr_offset,
        .nbr = r->nbr,
        .face_count = r->face_count,
        .faces = r->faces,
        .role = r->role,
        .handle_of = r->handle_of,
        .handle_count = r->handle_count,
    };
}

/* Turns a finished group into an roi_t. `lmap` (welded_count, all MESH_NONE)
 * is used as the welded -> local map and left all MESH_NONE again. */
static int roi_make(work_t *w, group_t *g, const uint32_t *home, uint32_t index, roi_set_t *set,
                    uint32_t *lmap, roi_t *r)
{
    roi_sets_t sets = {.s = g->s.v,
                       .s_count = g->s.n,
                       .b = g->b.v,
                       .b_count = g->b.n,
                       .owner = w->owner,
                       .members = g->members.v,
                       .member_count = g->members.n};
    int err = roi__assemble(w->t, w->pos, &sets, lmap, r);
    if (err)
        return err;
    r->parts = xcalloc(g->members.n, sizeof(uint32_t));
    if (!r->parts)
        return MT_ERR_NOMEM;
    for (uint32_t h = 0; h < g->members.n; h++) {
        uint32_t q = home[g->members.v[h]];
        if (q != MESH_NONE)
            r->parts[r->part_count++] = q;
        set->handle_roi[g->members.v[h]] = index;
        set->handle_local[g->members.v[h]] = h;
    }
    r->part_count = sort_unique_u32(r->parts, r->part_count);
    for (uint32_t i = 0; i < r->n; i++)
        if (r->role[i] != MT_SOLVER_BOUNDARY) {
            set->roi_of[r->welded[i]] = index;
            set->local_of[r->welded[i]] = i;
        }
    r->bounded_by_radius = g->bounded;
    r->bound_radius = (float)g->bound_radius;
    r->grown_rings = g->grown;
    return 0;
}

/* ---- the driver --------------------------------------------------------------- */

static int check_desc(const roi_desc_t *desc, mt_diag_t *d)
{
    if (!desc || !desc->topology || !desc->positions)
        return mt_diag_set(d, MT_ERR_INVALID, "roi: no mesh given (NULL topology or positions)");
    const mesh_topology_t *t = desc->topology;
    if (t->welded_count && (!t->weld || !t->welded_rep || !t->vv_offset || !t->vv ||
                            !t->vf_offset || !t->component))
        return mt_diag_set(d, MT_ERR_INVALID, "roi: the topology has no adjacency arrays");
    if (!desc->handle_count)
        return mt_diag_set(d, MT_ERR_EMPTY, "roi: no handles");
    if (!desc->handles)
        return mt_diag_set(d, MT_ERR_INVALID, "roi: handle_count %u but no handle array",
                           desc->handle_count);
    if (!isfinite(desc->handle_radius) || desc->handle_radius < 0.0f)
        return mt_diag_set(d, MT_ERR_INVALID, "roi: handle_radius %g: expected a finite value >= 0",
                           (double)desc->handle_radius);
    if (!isfinite(desc->fallback_radius) || desc->fallback_radius < 0.0f)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "roi: fallback_radius %g: expected a finite value >= 0",
                           (double)desc->fallback_radius);
    for (uint32_t h = 0; h < desc->handle_count; h++) {
        const roi_handle_t *rh = &desc->handles[h];
        if (rh->vertex >= t->welded_count)
            return mt_diag_set(d, MT_ERR_RANGE,
                               "handle %u: vertex %u out of range (the mesh has %u welded vertices)",
                               h, rh->vertex, t->welded_count);
        if (t->component[rh->vertex] == MESH_NONE)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "handle %u: welded vertex %u is used by no face, nothing to deform",
                               h, rh->vertex);
        if (isnan(rh->radius) || isinf(rh->radius))
            return mt_diag_set(d, MT_ERR_INVALID, "handle %u: radius %g is not finite", h,
                               (double)rh->radius);
        for (uint32_t g = 0; g < h; g++)
            if (desc->handles[g].vertex == rh->vertex)
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "handles %u and %u grab the same welded vertex %u", g, h,
                                   rh->vertex);
    }
    return 0;
}

int roi_set_build(const roi_desc_t *desc, roi_set_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "roi: NULL output");
    *out = (roi_set_t){0};
    int err = check_desc(desc, d);
    if (err)
        return err;
    const mesh_topology_t *t = desc->topology;
    uint32_t n = t->welded_count, hc = desc->handle_count;
    double diag = mesh_bbox_diagonal(desc->positions, t->vertex_count);
    double handle_r = desc->handle_radius > 0.0f ? (double)desc->handle_radius
                                                 : ROI_DEFAULT_HANDLE_RADIUS * diag;
    double fallback = desc->fallback_radius > 0.0f ? (double)desc->fallback_radius
                                                   : ROI_DEFAULT_FALLBACK_RADIUS * diag;

    work_t w = {.t = t, .pos = desc->positions, .n = n};
    group_t *groups = NULL;
    uint32_t group_count = 0;
    uint32_t *uf = xcalloc(hc, sizeof(uint32_t));
    uint32_t *home = xcalloc(hc, sizeof(uint32_t));
    uint32_t *group_of_root = xcalloc(hc, sizeof(uint32_t));
    uint32_t *gowner = xcalloc(n, sizeof(uint32_t));
    uint32_t *lmap = xcalloc(n, sizeof(uint32_t));
    vec_t src = {0};
    w.best = xcalloc(n, sizeof(double));
    w.owner = xcalloc(n, sizeof(uint32_t));
    w.in_s = xcalloc(n, sizeof(uint32_t));
    w.in_b = xcalloc(n, sizeof(uint32_t));
    out->roi_of = xcalloc(n, sizeof(uint32_t));
    out->local_of = xcalloc(n, sizeof(uint32_t));
    out->handle_roi = xcalloc(hc, sizeof(uint32_t));
    out->handle_local = xcalloc(hc, sizeof(uint32_t));
    out->handle_size = xcalloc(hc, sizeof(uint32_t));
    if (!uf || !home || !group_of_root || !gowner || !lmap || !w.best || !w.owner || !w.in_s ||
        !w.in_b || !out->roi_of || !out->local_of || !out->handle_roi || !out->handle_local ||
        !out->handle_size) {
        err = MT_ERR_NOMEM;
        goto fail;
    }
    out->welded_count = n;
    out->handle_count = hc;
    out->handle_radius = (float)handle_r;
    out->fallback_radius = (float)fallback;
    w.graph = (dijkstra_graph_t){.n = n,
                                 .offset = t->vv_offset,
                                 .adj = t->vv,
                                 .positions = desc->positions,
                                 .rep = t->welded_rep};
    if (dijkstra_reserve(&w.dj, n, 0)) {
        err = MT_ERR_NOMEM;
        goto fail;
    }
    for (uint32_t v = 0; v < n; v++) {
        gowner[v] = lmap[v] = out->roi_of[v] = out->local_of[v] = MESH_NONE;
    }

    if (desc->parts && (err = parts_build(&w, desc->parts, d)))
        goto fail;
    if (!desc->parts && !(w.in_part = xcalloc(1, sizeof(uint32_t)))) {
        err = MT_ERR_NOMEM;
        goto fail;
    }
    if ((err = handles_build(&w, desc, handle_r)))
        goto fail;
    for (uint32_t h = 0; h < hc; h++) {
        out->handle_size[h] = w.hv_offset[h + 1] - w.hv_offset[h];
        home[h] = desc->parts ? desc->parts->part_of_vertex[desc->handles[h].vertex] : MESH_NONE;
        uf[h] = h;
    }
    /* Algorithm 3.1 for several handles: handles on equal or touching parts
     * share one ROI. A handle in no part joins no one here. */
    for (uint32_t h = 0; h < hc; h++)
        for (uint32_t g = 0; g < h; g++)
            if (home[h] != MESH_NONE && home[g] != MESH_NONE && parts_touch(&w, home[g], home[h]))
                uf_union(uf, g, h);

    /* Build the groups; merge any two whose vertices overlap or whose ROI
     * lies in the other's ring (extensions can make that happen), and build
     * again. Every pass that merges lowers the group count, so this ends. */
    for (;;) {
        for (uint32_t i = 0; i < group_count; i++)
            group_free(&groups[i]);
        free(groups);
        group_count = 0;
        groups = xcalloc(hc, sizeof(group_t));
        if (!groups) {
            err = MT_ERR_NOMEM;
            goto fail;
        }
        /* Group order: by lowest handle (the union-find root). */
        for (uint32_t h = 0; h < hc; h++)
            group_of_root[h] = MESH_NONE;
        for (uint32_t h = 0; h < hc && !err; h++) {
            uint32_t root = uf_find(uf, h);
            if (group_of_root[root] == MESH_NONE)
                group_of_root[root] = group_count++;
            err = vec_push(&groups[group_of_root[root]].members, h);
        }
        if (err)
            goto fail;
        for (uint32_t i = 0; i < group_count; i++)
            if ((err = group_build(&w, &groups[i], desc, home, fallback, &src)))
                goto fail;
        bool merged = false;
        for (uint32_t i = 0; i < group_count; i++)
            for (uint32_t k = 0; k < groups[i].s.n; k++) {
                uint32_t v = groups[i].s.v[k];
                if (gowner[v] != MESH_NONE && gowner[v] != i) {
                    uf_union(uf, groups[gowner[v]].members.v[0], groups[i].members.v[0]);
                    merged = true;
                }
                gowner[v] = i;
            }
        for (uint32_t i = 0; i < group_count; i++)
            for (uint32_t k = 0; k < groups[i].b.n; k++) {
                uint32_t v = groups[i].b.v[k];
                if (gowner[v] != MESH_NONE && gowner[v] != i) {
                    uf_union(uf, groups[gowner[v]].members.v[0], groups[i].members.v[0]);
                    merged = true;
                }
            }
        for (uint32_t i = 0; i < group_count; i++)
            for (uint32_t k = 0; k < groups[i].s.n; k++)
                gowner[groups[i].s.v[k]] = MESH_NONE;
        if (!merged)
            break;
    }
    for (uint32_t i = 0; i < group_count; i++)
        if (groups[i].err) {
            err = mt_diag_set(d, groups[i].err, "%s", groups[i].why);
            goto fail;
        }

    out->rois = xcalloc(group_count, sizeof(roi_t));
    if (!out->rois) {
        err = MT_ERR_NOMEM;
        goto fail;
    }
    out->count = group_count;
    for (uint32_t i = 0; i < group_count; i++) {
        /* roi_make reads S membership from the stamps: rebuild them for this group. */
        w.epoch_s++;
        for (uint32_t k = 0; k < groups[i].s.n; k++)
            w.in_s[groups[i].s.v[k]] = w.epoch_s;
        if ((err = roi_make(&w, &groups[i], home, i, out, lmap, &out->rois[i])))
            goto fail;
    }
    goto done;

fail:
    if (err == MT_ERR_NOMEM)
        mt_diag_set(d, err, "roi: out of memory");
    else if (err == MT_ERR_INVALID && d && !d->msg[0])
        mt_diag_set(d, err, "roi: internal inconsistency while building the regions");
    roi_set_free(out);
done:
    for (uint32_t i = 0; i < group_count; i++)
        group_free(&groups[i]);
    free(groups);
    free(uf);
    free(home);
    free(group_of_root);
    free(gowner);
    free(lmap);
    vec_free(&src);
    work_free(&w);
    return err;
}

void roi_set_free(roi_set_t *s)
{
    if (!s)
        return;
    for (uint32_t i = 0; i < s->count && s->rois; i++)
        roi_free(&s->rois[i]);
    free(s->rois);
    free(s->roi_of);
    free(s->local_of);
    free(s->handle_roi);
    free(s->handle_local);
    free(s->handle_size);
    *s = (roi_set_t){0};
}

uint32_t roi_local_of(const roi_t *r, uint32_t w)
{
    if (!r || !r->welded)
        return MESH_NONE;
    const uint32_t *p = bsearch(&w, r->welded, r->n, sizeof(uint32_t), sort_cmp_u32);
    return p ? (uint32_t)(p - r->welded) : MESH_NONE;
}

void roi_gather_translations(const roi_t *r, const float *t_request, float *t_local)
{
    for (uint32_t h = 0; h < r->handle_count; h++)
        memcpy(t_local + 3 * (size_t)h, t_request + 3 * (size_t)r->handle_request[h],
               sizeof(float) * 3);
}

double roi_handle_error(const roi_t *r, const float *t_local, const float *solved)
{
    double worst = 0.0;
    for (uint32_t i = 0; i < r->n; i++) {
        if (r->role[i] != MT_SOLVER_HANDLE)
            continue;
        const float *tr = t_local + 3 * (size_t)r->handle_of[i];
        double e2 = 0.0;
        for (int c = 0; c < 3; c++) {
            double target = (double)r->rest[3 * (size_t)i + c] + (double)tr[c];
            double diff = (double)solved[3 * (size_t)i + c] - target;
            e2 += diff * diff;
        }
        double e = sqrt(e2);
        if (isnan(e))
            return NAN;
        if (e > worst)
            worst = e;
    }
    return worst;
}

int roi_set_apply(const roi_set_t *s, const mesh_topology_t *t, const float *const *solved,
                  float *positions)
{
    if (!s || !t || !positions || (s->count && !solved) || t->welded_count != s->welded_count ||
        (t->vertex_count && !t->weld))
        return MT_ERR_INVALID;
    for (uint32_t r = 0; r < s->count; r++)
        if (!solved[r])
            return MT_ERR_INVALID;
    for (uint32_t i = 0; i < t->vertex_count; i++) {
        uint32_t w = t->weld[i];
        uint32_t r = s->roi_of[w];
        if (r == MESH_NONE)
            continue;
        memcpy(positions + 3 * (size_t)i, solved[r] + 3 * (size_t)s->local_of[w], sizeof(float) * 3);
    }
    return 0;
}
