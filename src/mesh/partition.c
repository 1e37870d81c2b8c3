/* Partition pre-processing (normalised g, intervals, nodes, node graph) and the per-k driver. */
#include "mesh/partition.h"

#include "core/error.h"
#include "core/sort.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* malloc of `count` elements, never malloc(0) (which may legally return NULL). */
static void *alloc_n(size_t count, size_t size)
{
    return malloc((count ? count : 1) * size);
}

void partition_graph_free(partition_graph_t *g)
{
    if (!g)
        return;
    free(g->node_of_vertex);
    free(g->adj_offset);
    free(g->adj);
    free(g->curvature);
    free(g->area);
    memset(g, 0, sizeof *g);
}

void partition_result_free(partition_result_t *r)
{
    if (!r)
        return;
    free(r->part_of_vertex);
    free(r->adjacency);
    free(r->part_curvature);
    free(r->part_area);
    memset(r, 0, sizeof *r);
}

int partition_result_copy(partition_result_t *dst, const partition_result_t *src)
{
    *dst = *src;
    dst->part_of_vertex = malloc(sizeof(uint32_t) * (src->vertex_count ? src->vertex_count : 1));
    dst->adjacency = malloc(sizeof(uint32_t) * 2 * (src->adjacency_count ? src->adjacency_count : 1));
    dst->part_curvature = malloc(sizeof(double) * (src->part_count ? src->part_count : 1));
    dst->part_area = malloc(sizeof(double) * (src->part_count ? src->part_count : 1));
    if (!dst->part_of_vertex || !dst->adjacency || !dst->part_curvature || !dst->part_area) {
        partition_result_free(dst);
        return MT_ERR_NOMEM;
    }
    memcpy(dst->part_of_vertex, src->part_of_vertex, sizeof(uint32_t) * src->vertex_count);
    memcpy(dst->adjacency, src->adjacency, sizeof(uint32_t) * 2 * src->adjacency_count);
    memcpy(dst->part_curvature, src->part_curvature, sizeof(double) * src->part_count);
    memcpy(dst->part_area, src->part_area, sizeof(double) * src->part_count);
    return 0;
}

/* A topology is usable when the arrays the partition reads exist for its counts. */
static int topology_ok(const mesh_topology_t *t)
{
    if (!t)
        return 0;
    if (t->welded_count == 0)
        return 1;
    return t->vv_offset && t->component && (t->vv || t->vv_offset[t->welded_count] == 0);
}

int partition_normalize(const mesh_topology_t *t, const double *g, double *g_norm)
{
    if (!topology_ok(t) || !g || !g_norm)
        return MT_ERR_INVALID;
    uint32_t n = t->welded_count;
    /* Components are edge-connected ones, as geodesic_sums sums over: a vertex tied
     * to a component only through a degenerate face has no finite distance to it
     * and its own g (0), which must not become the component's g_min. */
    uint32_t *label = alloc_n(n, sizeof *label), *stack = alloc_n(n, sizeof *stack);
    double *lo = NULL, *hi = NULL;
    uint32_t nc = 0;
    if (!label || !stack)
        goto nomem;
    for (uint32_t v = 0; v < n; v++)
        label[v] = MESH_NONE;
    for (uint32_t s0 = 0; s0 < n; s0++) {
        if (label[s0] != MESH_NONE || t->component[s0] == MESH_NONE)
            continue;
        uint32_t top = 0;
        label[s0] = nc;
        stack[top++] = s0;
        while (top) {
            uint32_t u = stack[--top];
            for (uint32_t e = t->vv_offset[u]; e < t->vv_offset[u + 1]; e++)
                if (label[t->vv[e]] == MESH_NONE) {
                    label[t->vv[e]] = nc;
                    stack[top++] = t->vv[e];
                }
        }
        nc++;
    }
    lo = alloc_n(nc, sizeof *lo);
    hi = alloc_n(nc, sizeof *hi);
    if (!lo || !hi)
        goto nomem;
    for (uint32_t c = 0; c < nc; c++)
        lo[c] = INFINITY, hi[c] = -INFINITY;
    for (uint32_t v = 0; v < n; v++) {
        uint32_t c = label[v];
        if (c == MESH_NONE || !isfinite(g[v]))
            continue;
        if (g[v] < lo[c])
            lo[c] = g[v];
        if (g[v] > hi[c])
            hi[c] = g[v];
    }
    for (uint32_t v = 0; v < n; v++) {
        uint32_t c = label[v];
        double x = g[v], r = 0.0;
        /* Thesis eq. 3.2: 0 when g_min == g_max. A range that overflows to inf also
         * gives 0 rather than NaN. */
        if (c != MESH_NONE && isfinite(x) && hi[c] > lo[c]) {
            double span = hi[c] - lo[c];
            r = isfinite(span) ? (x - lo[c]) / span : 0.0;
            r = r < 0.0 ? 0.0 : (r > 1.0 ? 1.0 : r);
        }
        g_norm[v] = r;
    }
    free(label);
    free(stack);
    free(lo);
    free(hi);
    return 0;

nomem:
    free(label);
    free(stack);
    free(lo);
    free(hi);
    return MT_ERR_NOMEM;
}

uint32_t partition_interval(double g_norm, uint32_t k)
{
    if (k == 0 || !(g_norm > 0.0)) /* also catches NaN */
        return 0;
    if (g_norm >= 1.0)
        return k - 1;
    double kd = (double)k;
    double f = floor(g_norm * kd);
    uint32_t m = f < 0.0 ? 0 : (f >= kd ? k - 1 : (uint32_t)f);
    /* g*k rounds, so fix the interval against the bounds as a caller writes them,
     * m/k: a value exactly m/k belongs to m, a value just below it to m-1. */
    while (m + 1 < k && g_norm >= (double)(m + 1) / kd)
        m++;
    while (m > 0 && g_norm < (double)m / kd)
        m--;
    return m;
}

/* Per-vertex weights after sanitising the curvature module's outputs. */
static void vertex_weight(const float *mean, const float *area, uint32_t v, double *a, double *h)
{
    double hv = mean ? (double)mean[v] : 0.0;
    double av = area ? (double)area[v] : 1.0;
    if (!isfinite(hv) || !isfinite(av) || av < 0.0)
        hv = 0.0, av = 0.0;
    *a = av;
    *h = hv;
}

int partition_nodes(const mesh_topology_t *t, const double *g_norm, uint32_t k,
                    const float *mean, const float *area, partition_graph_t *out)
{
    if (out)
        memset(out, 0, sizeof *out);
    if (!topology_ok(t) || !g_norm || !out)
        return MT_ERR_INVALID;
    if (k == 0 || k > PARTITION_K_LIMIT)
        return MT_ERR_RANGE;

    uint32_t n = t->welded_count;
    int err = MT_ERR_NOMEM;
    uint32_t *node = alloc_n(n, sizeof *node);
    uint32_t *iv = alloc_n(n, sizeof *iv);
    uint32_t *stack = alloc_n(n, sizeof *stack);
    uint32_t *member_offset = NULL, *member = NULL, *stamp = NULL;
    uint32_t *adj_offset = NULL, *adj = NULL;
    double *curv = NULL, *narea = NULL;
    uint32_t nn = 0;
    if (!node || !iv || !stack)
        goto fail;

    for (uint32_t v = 0; v < n; v++) {
        node[v] = MESH_NONE;
        iv[v] = partition_interval(g_norm[v], k);
    }

    /* Flood fill in ascending vertex order: node ids come out ordered by their
     * lowest welded vertex, and every vertex of a node gets its id. */
    for (uint32_t s = 0; s < n; s++) {
        if (node[s] != MESH_NONE || t->component[s] == MESH_NONE)
            continue;
        uint32_t top = 0;
        node[s] = nn;
        stack[top++] = s;
        while (top) {
            uint32_t u = stack[--top];
            for (uint32_t e = t->vv_offset[u]; e < t->vv_offset[u + 1]; e++) {
                uint32_t w = t->vv[e];
                if (node[w] == MESH_NONE && iv[w] == iv[u]) {
                    node[w] = nn;
                    stack[top++] = w;
                }
            }
        }
        nn++;
    }

    /* Members of each node (CSR, ascending vertices) and the node attributes. */
    member_offset = calloc((size_t)nn + 1, sizeof *member_offset);
    member = alloc_n(n, sizeof *member);
    curv = alloc_n(nn, sizeof *curv);
    narea = alloc_n(nn, sizeof *narea);
    stamp = alloc_n(nn, sizeof *stamp);
    adj_offset = calloc((size_t)nn + 1, sizeof *adj_offset);
    if (!member_offset || !member || !curv || !narea || !stamp || !adj_offset)
        goto fail;
    for (uint32_t v = 0; v < n; v++)
        if (node[v] != MESH_NONE)
            member_offset[node[v] + 1]++;
    for (uint32_t i = 0; i < nn; i++)
        member_offset[i + 1] += member_offset[i];
    memcpy(stack, member_offset, sizeof(uint32_t) * nn); /* reused as fill cursors */
    for (uint32_t v = 0; v < n; v++)
        if (node[v] != MESH_NONE)
            member[stack[node[v]]++] = v;

    for (uint32_t i = 0; i < nn; i++) {
        double sa = 0.0, sah = 0.0, sh = 0.0;
        uint32_t cnt = member_offset[i + 1] - member_offset[i];
        for (uint32_t p = member_offset[i]; p < member_offset[i + 1]; p++) {
            double a, h;
            vertex_weight(mean, area, member[p], &a, &h);
            sa += a;
            sah += a * h;
            sh += h;
        }
        narea[i] = sa;
        /* DESIGN §2.4: area-weighted average; a node without area (degenerate
         * faces only) falls back to the plain average so it still has a sign. */
        curv[i] = sa > 0.0 ? sah / sa : (cnt ? sh / (double)cnt : 0.0);
    }

    /* Node graph: two passes over the members' mesh edges, a stamp per node
     * dedupes neighbours; rows are then sorted. */
    for (int pass = 0; pass < 2; pass++) {
        for (uint32_t i = 0; i < nn; i++)
            stamp[i] = MESH_NONE;
        for (uint32_t i = 0; i < nn; i++) {
            uint32_t fill = pass ? adj_offset[i] : 0;
            for (uint32_t p = member_offset[i]; p < member_offset[i + 1]; p++) {
                uint32_t v = member[p];
                for (uint32_t e = t->vv_offset[v]; e < t->vv_offset[v + 1]; e++) {
                    uint32_t j = node[t->vv[e]];
                    if (j == i || j == MESH_NONE || stamp[j] == i)
                        continue;
                    stamp[j] = i;
                    if (pass)
                        adj[fill++] = j;
                    else
                        adj_offset[i + 1]++;
                }
            }
            if (pass)
                qsort(adj + adj_offset[i], adj_offset[i + 1] - adj_offset[i], sizeof *adj,
                      sort_cmp_u32);
        }
        if (!pass) {
            for (uint32_t i = 0; i < nn; i++)
                adj_offset[i + 1] += adj_offset[i];
            adj = alloc_n(adj_offset[nn], sizeof *adj);
            if (!adj)
                goto fail;
        }
    }

    free(iv);
    free(stack);
    free(member_offset);
    free(member);
    free(stamp);
    out->node_count = nn;
    out->vertex_count = n;
    out->node_of_vertex = node;
    out->adj_offset = adj_offset;
    out->adj = adj;
    out->curvature = curv;
    out->area = narea;
    return 0;

fail:
    free(node);
    free(iv);
    free(stack);
    free(member_offset);
    free(member);
    free(stamp);
    free(adj_offset);
    free(adj);
    free(curv);
    free(narea);
    return err;
}

/* Nodes + merge for one k from an already normalised g. */
static int compute_normalized(const mesh_topology_t *t, const double *g_norm, const float *mean,
                              const float *area, uint32_t k, partition_result_t *out)
{
    partition_graph_t nodes, parts;
    memset(out, 0, sizeof *out);
    int err = partition_nodes(t, g_norm, k, mean, area, &nodes);
    if (err)
        return err;
    err = partition_merge(&nodes, &parts, NULL, out->rule_merges);
    if (err) {
        partition_graph_free(&nodes);
        return err;
    }

    uint32_t np = parts.node_count, pairs = 0;
    for (uint32_t a = 0; a < np; a++)
        for (uint32_t e = parts.adj_offset[a]; e < parts.adj_offset[a + 1]; e++)
            pairs += parts.adj[e] > a;
    uint32_t *adjacency = alloc_n((size_t)2 * pairs, sizeof *adjacency);
    if (!adjacency) {
        partition_graph_free(&nodes);
        partition_graph_free(&parts);
        memset(out, 0, sizeof *out);
        return MT_ERR_NOMEM;
    }
    /* CSR rows are sorted, so scanning a ascending gives pairs sorted by (a, b). */
    uint32_t q = 0;
    for (uint32_t a = 0; a < np; a++)
        for (uint32_t e = parts.adj_offset[a]; e < parts.adj_offset[a + 1]; e++)
            if (parts.adj[e] > a) {
                adjacency[q++] = a;
                adjacency[q++] = parts.adj[e];
            }

    out->k = k;
    out->vertex_count = t->welded_count;
    out->node_count = nodes.node_count;
    out->part_count = np;
    out->part_of_vertex = parts.node_of_vertex;
    out->adjacency_count = pairs;
    out->adjacency = adjacency;
    out->part_curvature = parts.curvature;
    out->part_area = parts.area;
    /* The result took node_of_vertex, curvature and area; free the rest. */
    parts.node_of_vertex = NULL;
    parts.curvature = NULL;
    parts.area = NULL;
    partition_graph_free(&parts);
    partition_graph_free(&nodes);
    return 0;
}

int partition_compute(const mesh_topology_t *t, const double *g, const float *mean,
                      const float *area, uint32_t k, partition_result_t *out)
{
    if (out)
        memset(out, 0, sizeof *out);
    if (!topology_ok(t) || !g || !out)
        return MT_ERR_INVALID;
    if (k == 0 || k > PARTITION_K_LIMIT)
        return MT_ERR_RANGE;
    double *g_norm = alloc_n(t->welded_count, sizeof *g_norm);
    if (!g_norm)
        return MT_ERR_NOMEM;
    int err = partition_normalize(t, g, g_norm);
    if (!err)
        err = compute_normalized(t, g_norm, mean, area, k, out);
    free(g_norm);
    return err;
}

int partition_compute_all(const mesh_topology_t *t, const double *g, const float *mean,
                          const float *area, partition_result_t out[PARTITION_K_COUNT])
{
    if (out)
        memset(out, 0, sizeof(partition_result_t) * PARTITION_K_COUNT);
    if (!topology_ok(t) || !g || !out)
        return MT_ERR_INVALID;
    double *g_norm = alloc_n(t->welded_count, sizeof *g_norm);
    if (!g_norm)
        return MT_ERR_NOMEM;
    int err = partition_normalize(t, g, g_norm);
    for (uint32_t k = PARTITION_K_MIN; !err && k <= PARTITION_K_MAX; k++)
        err = compute_normalized(t, g_norm, mean, area, k, &out[k - PARTITION_K_MIN]);
    free(g_norm);
    if (err)
        for (uint32_t i = 0; i < PARTITION_K_COUNT; i++)
            partition_result_free(&out[i]);
    return err;
}
