/* Salient parts: edge features, concavity-aware patches, the merge hierarchy and its levels (docs/segmentation.md). */
#include "mesh/partition_salient.h"

#include "core/clock.h"
#include "core/error.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

salient_params_t partition_salient_defaults(void)
{
    return (salient_params_t){
        .normal_scale = 0.01,
        .concave_weight = 2.46,
        .convex_weight = 1.07,
        .sdf_weight = 4.0,
        .sdf_thicker = 1.0,
        .sdf_gate = 0.133,
        .sdf_band = 0.05,
        .neck_weight = 0.83,
        .wide_weight = 2.5,
        .size_weight = 0.42,
        .bias = 0.3,
        .small_area = 0.01,
        .refine_band = 0.25,
        .refine_concavity = 4.0,
        .border_convex = 0.0,
        .refine_passes = 2,
        .bands = 32,
    };
}

/* ---- Reeb chains ----------------------------------------------------------- */

int sal_chains(const mesh_topology_t *t, const double *g_norm, uint32_t bands, uint32_t *patch_of, uint32_t *count)
{
    uint32_t n = t->welded_count;
    partition_graph_t gr;
    int err = partition_nodes(t, g_norm, bands, NULL, NULL, &gr);
    if (err)
        return err;
    uint32_t nn = gr.node_count;
    uint32_t *band = malloc(sizeof(uint32_t) * (nn ? nn : 1));
    uint32_t *order = malloc(sizeof(uint32_t) * (nn ? nn : 1));
    uint32_t *chain = malloc(sizeof(uint32_t) * (nn ? nn : 1));
    if (!band || !order || !chain) {
        free(band), free(order), free(chain);
        partition_graph_free(&gr);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < n; v++)
        if (gr.node_of_vertex[v] != MESH_NONE)
            band[gr.node_of_vertex[v]] = partition_interval(g_norm[v], bands);
    /* Counting sort by band, descending; ties by node id. */
    uint32_t *cnt = calloc(bands + 1, sizeof(uint32_t));
    if (!cnt) {
        free(band), free(order), free(chain);
        partition_graph_free(&gr);
        return MT_ERR_NOMEM;
    }
    for (uint32_t i = 0; i < nn; i++)
        cnt[bands - 1 - band[i] + 1]++;
    for (uint32_t b = 0; b < bands; b++)
        cnt[b + 1] += cnt[b];
    for (uint32_t i = 0; i < nn; i++)
        order[cnt[bands - 1 - band[i]]++] = i;
    free(cnt);
    /* Reeb-graph arcs: sweeping g downwards, a node continues the chain of its
     * one upper neighbour when that neighbour has no other lower neighbour;
     * a maximum (no upper neighbour), a join (several) or a split starts a
     * chain. A limb is one chain from its tip to the junction where its level
     * sets join the body's. */
    uint32_t chains = 0;
    for (uint32_t oi = 0; oi < nn; oi++) {
        uint32_t i = order[oi], ups = 0, up = MESH_NONE;
        for (uint32_t e = gr.adj_offset[i]; e < gr.adj_offset[i + 1]; e++)
            if (band[gr.adj[e]] > band[i])
                ups++, up = gr.adj[e];
        uint32_t downs_of_up = 0;
        if (ups == 1)
            for (uint32_t e = gr.adj_offset[up]; e < gr.adj_offset[up + 1]; e++)
                downs_of_up += band[gr.adj[e]] < band[up];
        chain[i] = ups == 1 && downs_of_up == 1 ? chain[up] : chains++;
    }
    for (uint32_t v = 0; v < n; v++)
        patch_of[v] = gr.node_of_vertex[v] == MESH_NONE ? MESH_NONE : chain[gr.node_of_vertex[v]];
    *count = chains;
    free(band), free(order), free(chain);
    partition_graph_free(&gr);
    return 0;
}

/* ---- levels and results -------------------------------------------------- */

static uint32_t uf_find(uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

/* Renumbers labels to 0..count-1 in the order of their lowest vertex; returns
 * count. `map` is n entries of scratch. */
static uint32_t compact_labels(uint32_t *label, uint32_t n, uint32_t *map)
{
    uint32_t count = 0;
    for (uint32_t v = 0; v < n; v++)
        map[v] = MESH_NONE;
    for (uint32_t v = 0; v < n; v++) {
        if (label[v] == MESH_NONE)
            continue;
        if (map[label[v]] == MESH_NONE)
            map[label[v]] = count++;
        label[v] = map[label[v]];
    }
    return count;
}

/* Vertex labels of the hierarchy after its first `merges` merges. */
static void level_labels(const sal_hierarchy_t *hy, const uint32_t *patch_of, uint32_t n, uint32_t count,
                         uint32_t merges, uint32_t *parent, uint32_t *label)
{
    for (uint32_t i = 0; i < count; i++)
        parent[i] = i;
    for (uint32_t m = 0; m < merges && m < hy->count; m++)
        parent[uf_find(parent, hy->gone[m])] = uf_find(parent, hy->keep[m]);
    for (uint32_t v = 0; v < n; v++)
        label[v] = patch_of[v] == MESH_NONE ? MESH_NONE : uf_find(parent, patch_of[v]);
}

/* Fills a partition_result_t from per-vertex labels (any ids < n, MESH_NONE
 * for no part): parts renumbered in the order of their lowest vertex, the
 * adjacency, the area-weighted curvature. */
int sal_result_from_labels(const sal_features_t *f, const curvature_t *curv, const uint32_t *label, uint32_t k,
                           partition_result_t *out)
{
    uint32_t n = f->n;
    memset(out, 0, sizeof *out);
    uint32_t *map = malloc(sizeof(uint32_t) * (n ? n : 1));
    out->part_of_vertex = malloc(sizeof(uint32_t) * (n ? n : 1));
    if (!map || !out->part_of_vertex) {
        free(map);
        partition_result_free(out);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < n; v++)
        map[v] = MESH_NONE;
    uint32_t parts = 0;
    for (uint32_t v = 0; v < n; v++) {
        uint32_t l = label[v];
        if (l == MESH_NONE) {
            out->part_of_vertex[v] = MESH_NONE;
            continue;
        }
        if (map[l] == MESH_NONE)
            map[l] = parts++;
        out->part_of_vertex[v] = map[l];
    }
    free(map);
    out->k = k;
    out->vertex_count = n;
    out->part_count = parts;
    out->part_curvature = calloc(parts ? parts : 1, sizeof(double));
    out->part_area = calloc(parts ? parts : 1, sizeof(double));
    /* Part pairs: mark in a sorted list built from edges. */
    uint32_t pairs_cap = 64, pairs = 0;
    uint32_t *adjacency = malloc(sizeof(uint32_t) * 2 * pairs_cap);
    if (!out->part_curvature || !out->part_area || !adjacency) {
        free(adjacency);
        partition_result_free(out);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < n; v++) {
        uint32_t a = out->part_of_vertex[v];
        if (a == MESH_NONE)
            continue;
        double ar = f->area[v], hv = curv->mean[v];
        if (isfinite(hv)) {
            out->part_curvature[a] += ar * hv;
            out->part_area[a] += ar;
        }
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
            uint32_t b = out->part_of_vertex[f->adj[e]];
            if (b == MESH_NONE || b <= a)
                continue;
            if (pairs == pairs_cap) {
                pairs_cap *= 2;
                uint32_t *na = realloc(adjacency, sizeof(uint32_t) * 2 * pairs_cap);
                if (!na) {
                    free(adjacency);
                    partition_result_free(out);
                    return MT_ERR_NOMEM;
                }
                adjacency = na;
            }
            adjacency[2 * pairs] = a;
            adjacency[2 * pairs + 1] = b;
            pairs++;
        }
    }
    for (uint32_t q = 0; q < parts; q++)
        out->part_curvature[q] = out->part_area[q] > 0.0 ? out->part_curvature[q] / out->part_area[q] : 0.0;
    /* Sort and dedupe the pairs (a, b). */
    qsort(adjacency, pairs, 2 * sizeof(uint32_t), sal_cmp_pair);
    uint32_t u = 0;
    for (uint32_t i = 0; i < pairs; i++)
        if (u == 0 || adjacency[2 * i] != adjacency[2 * (u - 1)] || adjacency[2 * i + 1] != adjacency[2 * (u - 1) + 1]) {
            adjacency[2 * u] = adjacency[2 * i];
            adjacency[2 * u + 1] = adjacency[2 * i + 1];
            u++;
        }
    out->adjacency_count = u;
    out->adjacency = adjacency;
    return 0;
}

int sal_cmp_pair(const void *x, const void *y)
{
    const uint32_t *a = x, *b = y;
    if (a[0] != b[0])
        return (a[0] > b[0]) - (a[0] < b[0]);
    return (a[1] > b[1]) - (a[1] < b[1]);
}

/* Stage hooks: progress and cancellation between stages. */
static bool stage(const salient_run_t *run, const char *name, double fraction)
{
    if (run && run->progress)
        run->progress(run->user, name, fraction);
    return run && run->cancel && *run->cancel;
}

int partition_salient(const mesh_topology_t *t, const float *positions, const curvature_t *curv,
                      const double *g, const salient_params_t *params, const salient_run_t *run,
                      partition_result_t out[PARTITION_K_COUNT], partition_result_t *auto_out, salient_info_t *info)
{
    if (out)
        memset(out, 0, sizeof(partition_result_t) * PARTITION_K_COUNT);
    if (auto_out)
        memset(auto_out, 0, sizeof *auto_out);
    if (info)
        memset(info, 0, sizeof *info);
    if (!t || !positions || !curv || !g || !out || !auto_out || !t->vv_offset || !t->component ||
        curv->count != t->welded_count || !curv->normal || !curv->area || !curv->mean)
        return MT_ERR_INVALID;
    const salient_params_t p = params ? *params : partition_salient_defaults();
    salient_info_t inf = {0};
    uint32_t n = t->welded_count;

    double t0 = mt_now();
    if (stage(run, "features", 0.0))
        return MT_ERR_CANCELED;
    sal_features_t f;
    int err = sal_features_build(t, positions, curv, p.normal_scale, &f);
    if (err)
        return err;
    double t1 = mt_now();
    uint32_t *patch_of = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *label = malloc(sizeof(uint32_t) * (n ? n : 1));
    double *g_norm = malloc(sizeof(double) * (n ? n : 1));
    uint32_t *parent = NULL;
    double *log_sdf = NULL;
    sal_hierarchy_t hy = {0};
    uint32_t count = 0;
    err = MT_ERR_NOMEM;
    if (!patch_of || !label || !g_norm)
        goto fail;
    err = MT_ERR_CANCELED;
    if (stage(run, "regions", 0.1))
        goto fail;
    if ((err = partition_normalize(t, g, g_norm)) || (err = sal_chains(t, g_norm, p.bands, patch_of, &count)))
        goto fail;
    uint32_t refined0 = 0;
    if ((err = sal_refine(&f, &p, SAL_CONVEX_SHARE, patch_of, &refined0)))
        goto fail;
    count = compact_labels(patch_of, n, label);
    double t2 = mt_now();
    err = MT_ERR_CANCELED;
    if (stage(run, "thickness", 0.3))
        goto fail;
    err = MT_ERR_NOMEM;
    bool use_sdf = p.sdf_weight > 0.0;
    log_sdf = malloc(sizeof(double) * (n ? n : 1));
    parent = malloc(sizeof(uint32_t) * (count ? count : 1));
    if (!log_sdf || !parent)
        goto fail;
    if (use_sdf && (err = sal_vertex_sdf(&f, t, log_sdf)))
        goto fail;
    err = MT_ERR_CANCELED;
    if (stage(run, "hierarchy", 0.5))
        goto fail;
    if ((err = sal_hierarchy(&f, &p, patch_of, count, use_sdf ? log_sdf : NULL, &hy)))
        goto fail;
    double t3 = mt_now();
    inf.patch_count = count;

    /* The automatic level: every merge across a border less likely a part
     * border than not (salience < 0). */
    uint32_t auto_merges = 0;
    while (auto_merges < hy.count && hy.cost[auto_merges] < 0.0)
        auto_merges++;
    uint32_t level_merges[PARTITION_K_COUNT + 1];
    for (int i = 0; i <= PARTITION_K_COUNT; i++) {
        bool is_auto = i == PARTITION_K_COUNT;
        uint32_t k = is_auto ? PARTITION_K_AUTO : (uint32_t)(PARTITION_K_MIN + i);
        uint32_t merges = is_auto ? auto_merges : (count > k ? count - k : 0);
        if (merges > hy.count)
            merges = hy.count;
        level_merges[i] = merges;
        partition_result_t *res = is_auto ? auto_out : &out[i];
        err = MT_ERR_CANCELED;
        if (stage(run, "borders", 0.6 + 0.4 * i / (PARTITION_K_COUNT + 1)))
            goto fail;
        /* Two levels with the same merges are the same parts: copy. */
        int same = -1;
        for (int j = 0; j < i && same < 0; j++)
            if (level_merges[j] == merges)
                same = j;
        if (same >= 0) {
            if ((err = partition_result_copy(res, &out[same])))
                goto fail;
            res->k = k;
            continue;
        }
        level_labels(&hy, patch_of, n, count, merges, parent, label);
        uint32_t refined = refined0;
        /* A border between two merged regions may lie off the crease: cut
         * again, this time with convex edges at their full length (the
         * minima rule: a part border is a concave crease, and a convex rim is
         * no cue; cheap convex edges let a part's cut slide onto its rounded
         * tip, docs/segmentation.md §4). */
        if ((err = sal_refine(&f, &p, p.border_convex, label, &refined)))
            goto fail;
        if ((err = sal_result_from_labels(&f, curv, label, k, res)))
            goto fail;
        res->node_count = count;
        res->rule_merges[0] = merges;
        res->rule_merges[1] = refined;
    }
    stage(run, "done", 1.0);
    double t4 = mt_now();
    inf.auto_parts = auto_out->part_count;
    inf.seconds_features = t1 - t0;
    inf.seconds_patches = t2 - t1;
    inf.seconds_hierarchy = t3 - t2;
    inf.seconds_refine = t4 - t3;
    if (info)
        *info = inf;
    free(patch_of);
    free(label);
    free(g_norm);
    free(parent);
    free(log_sdf);
    sal_hierarchy_free(&hy);
    sal_features_free(&f);
    return 0;

fail:
    free(patch_of);
    free(label);
    free(g_norm);
    free(parent);
    free(log_sdf);
    sal_hierarchy_free(&hy);
    sal_features_free(&f);
    for (int i = 0; i < PARTITION_K_COUNT; i++)
        partition_result_free(&out[i]);
    partition_result_free(auto_out);
    return err;
}
