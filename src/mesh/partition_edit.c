/* Part edits: the cross-boundary split (Zheng & Tai 2010) as a band cut, merges, edit lists and their replay. */
#include "mesh/partition_edit.h"

#include "mesh/dijkstra.h"
#include "mesh/maxflow.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Vertices whose distances to the stroke's two ends differ by less than this
 * share of the stroke's length are left to the cut: the middle half of the
 * stroke, where a person swiping across a border means it to be. */
#define SPLIT_FREE 0.5

struct partition_editor {
    sal_features_t f;
    salient_params_t p;
    float *mean; /* welded_count: mean curvature, for the parts' curvature */
    uint32_t n;
};

void partition_edits_free(partition_edits_t *l)
{
    if (!l)
        return;
    free(l->e);
    memset(l, 0, sizeof *l);
}

int partition_edits_push(partition_edits_t *l, const partition_edit_t *e)
{
    if (l->count >= PARTITION_EDIT_MAX_EDITS)
        return MT_ERR_LIMIT;
    if (l->count == l->cap) {
        uint32_t nc = l->cap ? 2 * l->cap : 8;
        partition_edit_t *ne = realloc(l->e, sizeof *ne * nc);
        if (!ne)
            return MT_ERR_NOMEM;
        l->e = ne;
        l->cap = nc;
    }
    l->e[l->count++] = *e;
    return 0;
}

void partition_edits_clear(partition_edits_t *l, uint32_t k)
{
    uint32_t w = 0;
    for (uint32_t i = 0; i < l->count; i++)
        if (k != PARTITION_EDIT_ALL_K && l->e[i].k != k)
            l->e[w++] = l->e[i];
    l->count = w;
}

int partition_edit_validate(const partition_edit_t *e, uint32_t welded_count, mt_diag_t *d)
{
    if (e->kind != PARTITION_EDIT_SPLIT && e->kind != PARTITION_EDIT_MERGE)
        return mt_diag_set(d, MT_ERR_FORMAT, "edit kind %u is neither split (1) nor merge (2)", e->kind);
    if (e->k != PARTITION_K_AUTO && (e->k < PARTITION_K_MIN || e->k > PARTITION_K_MAX))
        return mt_diag_set(d, MT_ERR_FORMAT, "edit level k=%u is not auto (0) or %d..%d", e->k, PARTITION_K_MIN,
                           PARTITION_K_MAX);
    if (e->count < 2 || e->count > PARTITION_EDIT_MAX_STROKE || (e->kind == PARTITION_EDIT_MERGE && e->count != 2))
        return mt_diag_set(d, MT_ERR_FORMAT, "edit has %u vertices (a split needs 2..%u, a merge 2)", e->count,
                           PARTITION_EDIT_MAX_STROKE);
    for (uint32_t i = 0; i < e->count; i++)
        if (e->v[i] >= welded_count)
            return mt_diag_set(d, MT_ERR_FORMAT, "edit vertex %u is %u, the mesh has %u", i, e->v[i], welded_count);
    return 0;
}

int partition_editor_create(const mesh_topology_t *t, const float *positions, const curvature_t *curv,
                            partition_editor_t **out)
{
    if (!out)
        return MT_ERR_INVALID;
    *out = NULL;
    if (!t || !positions || !curv || !t->vv_offset || !t->component || curv->count != t->welded_count ||
        !curv->normal || !curv->area || !curv->mean)
        return MT_ERR_INVALID;
    partition_editor_t *e = calloc(1, sizeof *e);
    if (!e)
        return MT_ERR_NOMEM;
    e->p = partition_salient_defaults();
    e->n = t->welded_count;
    int err = sal_features_build(t, positions, curv, e->p.normal_scale, &e->f);
    e->mean = malloc(sizeof(float) * (e->n ? e->n : 1));
    if (err || !e->mean) {
        partition_editor_destroy(&e);
        return err ? err : MT_ERR_NOMEM;
    }
    memcpy(e->mean, curv->mean, sizeof(float) * e->n);
    *out = e;
    return 0;
}

void partition_editor_destroy(partition_editor_t **e)
{
    if (!e || !*e)
        return;
    sal_features_free(&(*e)->f);
    free((*e)->mean);
    free(*e);
    *e = NULL;
}

/* Rebuilds *r from labels (keeping k and node_count); r is replaced only on success. */
static int rebuild(const partition_editor_t *e, partition_result_t *r, const uint32_t *label)
{
    curvature_t cv = {.mean = e->mean, .count = e->n};
    partition_result_t nr;
    int err = sal_result_from_labels(&e->f, &cv, label, r->k, &nr);
    if (err)
        return err;
    nr.node_count = r->node_count;
    memcpy(nr.rule_merges, r->rule_merges, sizeof nr.rule_merges);
    partition_result_free(r);
    *r = nr;
    return 0;
}

static bool result_fits(const partition_editor_t *e, const partition_result_t *r)
{
    return r && r->part_of_vertex && r->vertex_count == e->n;
}

/* Geodesic distance (edge lengths) from `src` within the vertices of `part`
 * into dist (INFINITY elsewhere); mask: n doubles, INFINITY on the part. */
static int part_dijkstra(const sal_features_t *f, const double *mask, uint32_t src, dijkstra_t *ws, double *dist)
{
    const dijkstra_graph_t g = {f->n, f->off, f->adj, f->len, NULL, NULL};
    const dijkstra_bounds_t bounds = {.radius = INFINITY, .below = mask};
    int err = dijkstra_run(ws, &g, &src, 1, &bounds);
    if (!err)
        memcpy(dist, ws->dist, sizeof(double) * f->n);
    return err;
}

/*
 * The cut. A vertex much nearer the stroke's start than its end (d_t − d_s >
 * SPLIT_FREE · span, geodesic distances within the part, span = d_s(end)) is
 * tied to the start's side, one much nearer the end to the end's side; the
 * vertices in between, where the stroke crosses the border the person means,
 * are decided by the minimum cut with the refinement's concavity-aware
 * capacities (Katz & Tal 2003), so the border is the shortest, most concave
 * line across the stroke. Regions that are ambiguous by distance (the far side
 * of a bulb, nearly as close to either end through a neck) are free as well,
 * and the cut prefers the neck's short crease to a long way round them. Only
 * free vertices and the terminals next to them enter the flow graph.
 */
static int ambiguity_cut(const sal_features_t *f, const salient_params_t *p, uint32_t *label, uint32_t part,
                         uint32_t other, const double *ds, const double *dt, double span)
{
    uint32_t n = f->n;
    double free_band = SPLIT_FREE * span, avg = sal_mean_angle(f);
    uint32_t *local = malloc(sizeof(uint32_t) * (n ? n : 1)), *nodes = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint8_t *term = malloc(n ? n : 1), *side = malloc(n ? n : 1);
    uint32_t *edges = NULL;
    double *cap = NULL;
    uint32_t nn = 0, ne = 0, ecap = 0;
    int err = MT_ERR_NOMEM;
    if (!local || !nodes || !term || !side)
        goto out;
#define KIND(v) (dt[v] - ds[v] > free_band ? MAXFLOW_SOURCE : ds[v] - dt[v] > free_band ? MAXFLOW_SINK : MAXFLOW_FREE)
    for (uint32_t v = 0; v < n; v++) {
        local[v] = MESH_NONE;
        if (label[v] != part)
            continue;
        bool take = KIND(v) == MAXFLOW_FREE;
        for (uint32_t e = f->off[v]; !take && e < f->off[v + 1]; e++)
            take = label[f->adj[e]] == part && KIND(f->adj[e]) == MAXFLOW_FREE;
        if (take) {
            local[v] = nn;
            term[nn] = (uint8_t)KIND(v);
            nodes[nn++] = v;
        }
    }
    for (uint32_t i = 0; i < nn; i++) {
        uint32_t v = nodes[i];
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
            uint32_t j = local[f->adj[e]];
            if (j == MESH_NONE || j <= i)
                continue;
            if (ne == ecap) {
                ecap = ecap ? 2 * ecap : 4096;
                uint32_t *nedges = realloc(edges, sizeof(uint32_t) * 2 * ecap);
                if (nedges)
                    edges = nedges;
                double *ncap = realloc(cap, sizeof(double) * ecap);
                if (ncap)
                    cap = ncap;
                if (!nedges || !ncap)
                    goto out;
            }
            edges[2 * ne] = i;
            edges[2 * ne + 1] = j;
            cap[ne++] = sal_cut_capacity(f, p, e, avg);
        }
    }
    if ((err = maxflow_min_cut(nn, ne, edges, cap, term, side, NULL)))
        goto out;
    /* The end's side: sink terminals, and free vertices the source cannot reach. */
    for (uint32_t v = 0; v < n; v++) {
        if (label[v] != part)
            continue;
        int k = KIND(v);
        if (k == MAXFLOW_SINK || (local[v] != MESH_NONE && k == MAXFLOW_FREE && !side[local[v]]))
            label[v] = other;
    }
#undef KIND
    err = 0;
out:
    free(local), free(nodes), free(term), free(side), free(edges), free(cap);
    return err;
}

int partition_editor_split(const partition_editor_t *e, partition_result_t *r, const uint32_t *stroke, uint32_t n,
                           mt_diag_t *d)
{
    if (!e || !result_fits(e, r) || !stroke || n < 2)
        return mt_diag_set(d, MT_ERR_INVALID, "split: needs an editor, its partition and a stroke of 2+ points");
    for (uint32_t i = 0; i < n; i++)
        if (stroke[i] >= e->n)
            return mt_diag_set(d, MT_ERR_INVALID, "split: stroke point %u is vertex %u of %u", i, stroke[i], e->n);
    uint32_t s = stroke[0], t = stroke[n - 1], part = r->part_of_vertex[s];
    if (part == MESH_NONE || r->part_of_vertex[t] != part)
        return mt_diag_set(d, MT_ERR_EMPTY, "split: the stroke must start and end in the same part");
    const sal_features_t *f = &e->f;
    uint32_t nv = e->n, arcs = f->off[nv];
    uint32_t *label = malloc(sizeof(uint32_t) * (nv ? nv : 1));
    double *ds = malloc(sizeof(double) * (nv ? nv : 1)), *dt = malloc(sizeof(double) * (nv ? nv : 1));
    double *mask = malloc(sizeof(double) * (nv ? nv : 1));
    dijkstra_t dj = {0};
    int err = MT_ERR_NOMEM;
    if (!label || !ds || !dt || !mask || dijkstra_reserve(&dj, nv, (size_t)arcs + 1))
        goto out;
    memcpy(label, r->part_of_vertex, sizeof(uint32_t) * nv);
    for (uint32_t v = 0; v < nv; v++)
        mask[v] = label[v] == part ? INFINITY : 0.0;
    if ((err = part_dijkstra(f, mask, s, &dj, ds)) || (err = part_dijkstra(f, mask, t, &dj, dt)))
        goto out;
    double span = ds[t];
    if (!(span > 0.0) || !isfinite(span)) {
        err = mt_diag_set(d, MT_ERR_EMPTY, "split: the stroke's ends are not apart within the part");
        goto out;
    }
    /* The end side takes a free id: the part has 2+ vertices, so ids < n remain. */
    uint32_t other = r->part_count;
    if ((err = ambiguity_cut(f, &e->p, label, part, other, ds, dt, span)))
        goto out;
    /* Stray pieces of either side join their neighbour, then a side that came
     * out empty means there was nothing to cut. */
    if ((err = sal_connect(f, label)))
        goto out;
    bool has_part = false, has_other = false;
    for (uint32_t v = 0; v < nv; v++) {
        has_part |= label[v] == part;
        has_other |= label[v] == other;
    }
    if (!has_part || !has_other) {
        err = mt_diag_set(d, MT_ERR_EMPTY, "split: no cut divides the part across this stroke");
        goto out;
    }
    err = rebuild(e, r, label);
out:
    free(label);
    free(ds);
    free(dt);
    free(mask);
    dijkstra_free(&dj);
    return err;
}

int partition_editor_merge(const partition_editor_t *e, partition_result_t *r, uint32_t a, uint32_t b, mt_diag_t *d)
{
    if (!e || !result_fits(e, r) || a >= e->n || b >= e->n)
        return mt_diag_set(d, MT_ERR_INVALID, "merge: needs an editor, its partition and two vertices of the mesh");
    uint32_t pa = r->part_of_vertex[a], pb = r->part_of_vertex[b];
    if (pa == MESH_NONE || pb == MESH_NONE || pa == pb)
        return mt_diag_set(d, MT_ERR_EMPTY, "merge: the two points are in the same part");
    uint32_t *label = malloc(sizeof(uint32_t) * (e->n ? e->n : 1));
    if (!label)
        return MT_ERR_NOMEM;
    for (uint32_t v = 0; v < e->n; v++)
        label[v] = r->part_of_vertex[v] == pb ? pa : r->part_of_vertex[v];
    int err = rebuild(e, r, label);
    free(label);
    return err;
}

int partition_editor_apply(const partition_editor_t *e, const partition_result_t *base,
                           const partition_edits_t *edits, uint32_t k, partition_result_t *out, uint32_t *applied)
{
    if (out)
        memset(out, 0, sizeof *out);
    if (applied)
        *applied = 0;
    if (!e || !result_fits(e, base) || !out)
        return MT_ERR_INVALID;
    uint32_t *label = malloc(sizeof(uint32_t) * (e->n ? e->n : 1));
    if (!label)
        return MT_ERR_NOMEM;
    memcpy(label, base->part_of_vertex, sizeof(uint32_t) * e->n);
    partition_result_t r = *base; /* counts only: rebuild() makes every array anew */
    r.part_of_vertex = NULL;
    r.adjacency = NULL;
    r.part_curvature = NULL;
    r.part_area = NULL;
    int err = rebuild(e, &r, label);
    free(label);
    if (err)
        return err;
    for (uint32_t i = 0; edits && i < edits->count; i++) {
        const partition_edit_t *x = &edits->e[i];
        if (x->k != k || partition_edit_validate(x, e->n, NULL))
            continue;
        err = x->kind == PARTITION_EDIT_SPLIT ? partition_editor_split(e, &r, x->v, x->count, NULL)
                                              : partition_editor_merge(e, &r, x->v[0], x->v[1], NULL);
        if (err == MT_ERR_EMPTY)
            continue;
        if (err) {
            partition_result_free(&r);
            return err;
        }
        if (applied)
            (*applied)++;
    }
    *out = r;
    return 0;
}
