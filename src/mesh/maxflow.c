/* Boykov–Kolmogorov max-flow / min-cut over an undirected edge list with many sources and sinks. */
#include "mesh/maxflow.h"

#include "core/error.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/*
 * Boykov & Kolmogorov 2004, "An experimental comparison of min-cut/max-flow
 * algorithms for energy minimization in vision" (§3): two search trees, S
 * grown from the sources and T from the sinks, are kept between augmentations
 * instead of being rebuilt for every path as in Dinic or Edmonds–Karp. On
 * near-planar band graphs of a mesh this is several times faster than Dinic,
 * whose number of BFS phases grows with the band's width in edges.
 *
 * Residual graph: every undirected edge e = (u, v) with capacity c becomes the
 * arc pair 2e: u→v and 2e+1: v→u, both with residual capacity c; pushing f along
 * one arc takes f from it and gives f to its twin (arc ^ 1). tail(a) =
 * edges[a], head(a) = edges[a ^ 1]. Terminal nodes are the tree roots; their
 * ties to the super terminals are infinite, so they are never orphaned.
 *
 * parent[p] holds, for p in S, the arc parent→p, and for p in T the arc
 * p→parent: the arc whose residual keeps p in its tree. Origins are checked
 * with the paper's timestamp/distance marks so that adoption does not walk
 * the same path again and again.
 */

#define FREE_NODE 0
#define TREE_S 1
#define TREE_T 2
#define ARC_NONE UINT32_MAX     /* orphan or free */
#define ARC_ROOT (UINT32_MAX - 1) /* a terminal */

/* Residuals below this (relative to the largest capacity) count as saturated,
 * so that rounding never leaves an arc with 1e-300 of "capacity". */
#define SATURATED_REL 1e-12

typedef struct bk {
    uint32_t n;
    const uint32_t *edges;
    const uint32_t *offset, *arc_of;
    double *res, eps;
    uint8_t *tree;
    uint32_t *parent, *ts, *dist;
    uint32_t *active; /* FIFO ring of nodes, with in_active flags */
    uint8_t *in_active;
    uint32_t a_head, a_count;
    uint32_t *orphan;
    uint32_t o_head, o_count;
    uint32_t time;
    double total;
} bk_t;

static inline uint32_t tail_of(const bk_t *b, uint32_t a) { return b->edges[a]; }
static inline uint32_t head_of(const bk_t *b, uint32_t a) { return b->edges[a ^ 1u]; }

static void activate(bk_t *b, uint32_t v)
{
    if (b->in_active[v])
        return;
    b->in_active[v] = 1;
    b->active[(b->a_head + b->a_count++) % b->n] = v;
}

static void add_orphan(bk_t *b, uint32_t v)
{
    b->parent[v] = ARC_NONE;
    b->orphan[(b->o_head + b->o_count++) % b->n] = v;
}

/* The node above v in its tree. */
static inline uint32_t parent_node(const bk_t *b, uint32_t v)
{
    return b->tree[v] == TREE_S ? tail_of(b, b->parent[v]) : head_of(b, b->parent[v]);
}

/* Pushes the bottleneck along source root → … → u → v → … → sink root
 * (`bridge` = u→v, u in S, v in T) and orphans the nodes below saturated arcs. */
static void augment(bk_t *b, uint32_t bridge)
{
    double f = b->res[bridge];
    for (uint32_t x = tail_of(b, bridge); b->parent[x] != ARC_ROOT; x = tail_of(b, b->parent[x]))
        if (b->res[b->parent[x]] < f)
            f = b->res[b->parent[x]];
    for (uint32_t y = head_of(b, bridge); b->parent[y] != ARC_ROOT; y = head_of(b, b->parent[y]))
        if (b->res[b->parent[y]] < f)
            f = b->res[b->parent[y]];
    b->res[bridge] -= f;
    b->res[bridge ^ 1u] += f;
    for (uint32_t x = tail_of(b, bridge); b->parent[x] != ARC_ROOT;) {
        uint32_t a = b->parent[x], up = tail_of(b, a);
        b->res[a] -= f;
        b->res[a ^ 1u] += f;
        if (b->res[a] <= b->eps)
            add_orphan(b, x);
        x = up;
    }
    for (uint32_t y = head_of(b, bridge); b->parent[y] != ARC_ROOT;) {
        uint32_t a = b->parent[y], up = head_of(b, a);
        b->res[a] -= f;
        b->res[a ^ 1u] += f;
        if (b->res[a] <= b->eps)
            add_orphan(b, y);
        y = up;
    }
    b->total += f;
}

/* Distance of q to its root, or UINT32_MAX when its chain of parents meets
 * an orphan. Marks the chain with the current time on success. */
static uint32_t origin_distance(bk_t *b, uint32_t q)
{
    uint32_t d = 0, x = q;
    for (;;) {
        if (b->ts[x] == b->time) {
            d += b->dist[x];
            break;
        }
        uint32_t a = b->parent[x];
        if (a == ARC_NONE)
            return UINT32_MAX;
        d++;
        if (a == ARC_ROOT) {
            b->ts[x] = b->time;
            b->dist[x] = 1;
            break;
        }
        x = parent_node(b, x);
    }
    /* Mark the chain so later checks stop early. */
    for (uint32_t y = q; b->ts[y] != b->time; y = parent_node(b, y)) {
        b->ts[y] = b->time;
        b->dist[y] = d--;
    }
    return b->dist[q];
}

static void adopt(bk_t *b, uint32_t p)
{
    uint8_t t = b->tree[p];
    uint32_t best_arc = ARC_NONE, best_d = UINT32_MAX;
    for (uint32_t s = b->offset[p]; s < b->offset[p + 1]; s++) {
        uint32_t a = b->arc_of[s], q = head_of(b, a); /* a: p→q */
        if (b->tree[q] != t)
            continue;
        /* S: the arc q→p must have room; T: the arc p→q. */
        uint32_t keep = t == TREE_S ? (a ^ 1u) : a;
        if (b->res[keep] <= b->eps)
            continue;
        uint32_t d = origin_distance(b, q);
        if (d < best_d)
            best_d = d, best_arc = keep;
    }
    if (best_arc != ARC_NONE) {
        b->parent[p] = best_arc;
        b->ts[p] = b->time;
        b->dist[p] = best_d + 1;
        return;
    }
    /* No valid parent: p leaves its tree; neighbours that could reach it
     * become active again, its children become orphans. */
    for (uint32_t s = b->offset[p]; s < b->offset[p + 1]; s++) {
        uint32_t a = b->arc_of[s], q = head_of(b, a);
        if (b->tree[q] != t)
            continue;
        uint32_t toward = t == TREE_S ? (a ^ 1u) : a;
        if (b->res[toward] > b->eps)
            activate(b, q);
        if (b->parent[q] != ARC_NONE && b->parent[q] != ARC_ROOT && parent_node(b, q) == p)
            add_orphan(b, q);
    }
    b->tree[p] = FREE_NODE;
}

int maxflow_min_cut(uint32_t node_count, uint32_t edge_count, const uint32_t *edges, const double *cap,
                    const uint8_t *terminal, uint8_t *side_out, double *flow_out)
{
    if ((edge_count && (!edges || !cap)) || (node_count && (!terminal || !side_out)))
        return MT_ERR_INVALID;
    double cap_max = 0.0;
    for (uint32_t e = 0; e < edge_count; e++) {
        if (edges[2 * e] >= node_count || edges[2 * e + 1] >= node_count || !(cap[e] >= 0.0) || !isfinite(cap[e]))
            return MT_ERR_INVALID;
        if (cap[e] > cap_max)
            cap_max = cap[e];
    }
    for (uint32_t v = 0; v < node_count; v++)
        if (terminal[v] > MAXFLOW_SINK)
            return MT_ERR_INVALID;
    if (flow_out)
        *flow_out = 0.0;
    if (node_count == 0)
        return 0;

    uint32_t n = node_count;
    size_t arcs = 2 * (size_t)edge_count;
    bk_t b = {.n = n, .edges = edges, .eps = cap_max * SATURATED_REL, .time = 1};
    uint32_t *offset = calloc((size_t)n + 1, sizeof *offset);
    uint32_t *arc_of = malloc(sizeof *arc_of * (arcs ? arcs : 1));
    uint32_t *fill = malloc(sizeof *fill * n);
    b.res = malloc(sizeof *b.res * (arcs ? arcs : 1));
    b.tree = calloc(n, 1);
    b.parent = malloc(sizeof *b.parent * n);
    b.ts = calloc(n, sizeof *b.ts);
    b.dist = calloc(n, sizeof *b.dist);
    b.active = malloc(sizeof *b.active * n);
    b.in_active = calloc(n, 1);
    b.orphan = malloc(sizeof *b.orphan * n);
    int err = MT_ERR_NOMEM;
    if (!offset || !arc_of || !fill || !b.res || !b.tree || !b.parent || !b.ts || !b.dist || !b.active ||
        !b.in_active || !b.orphan)
        goto out;
    for (uint32_t e = 0; e < edge_count; e++) {
        b.res[2 * e] = b.res[2 * e + 1] = cap[e];
        if (edges[2 * e] != edges[2 * e + 1]) {
            offset[edges[2 * e] + 1]++;
            offset[edges[2 * e + 1] + 1]++;
        }
    }
    for (uint32_t v = 0; v < n; v++)
        offset[v + 1] += offset[v];
    memcpy(fill, offset, sizeof *fill * n);
    for (uint32_t e = 0; e < edge_count; e++) {
        uint32_t x = edges[2 * e], y = edges[2 * e + 1];
        if (x == y)
            continue;
        arc_of[fill[x]++] = 2 * e;     /* x → y */
        arc_of[fill[y]++] = 2 * e + 1; /* y → x */
    }
    b.offset = offset;
    b.arc_of = arc_of;
    for (uint32_t v = 0; v < n; v++) {
        b.parent[v] = ARC_NONE;
        if (terminal[v] != MAXFLOW_FREE) {
            b.tree[v] = terminal[v] == MAXFLOW_SOURCE ? TREE_S : TREE_T;
            b.parent[v] = ARC_ROOT;
            b.ts[v] = b.time;
            b.dist[v] = 1;
            activate(&b, v);
        }
    }

    while (b.a_count) {
        uint32_t p = b.active[b.a_head];
        if (b.tree[p] == FREE_NODE) { /* left its tree since it was queued */
            b.in_active[p] = 0;
            b.a_head = (b.a_head + 1) % n, b.a_count--;
            continue;
        }
        /* Growth: the first free neighbour joins p's tree; a neighbour in the
         * other tree closes a path. */
        uint32_t bridge = ARC_NONE;
        uint8_t t = b.tree[p];
        for (uint32_t s = offset[p]; s < offset[p + 1] && bridge == ARC_NONE; s++) {
            uint32_t a = arc_of[s], q = head_of(&b, a); /* a: p→q */
            uint32_t grow = t == TREE_S ? a : (a ^ 1u);  /* the arc that must have room */
            if (b.res[grow] <= b.eps)
                continue;
            if (b.tree[q] == FREE_NODE) {
                b.tree[q] = t;
                b.parent[q] = grow;
                b.ts[q] = b.ts[p];
                b.dist[q] = b.dist[p] + 1;
                activate(&b, q);
            } else if (b.tree[q] != t) {
                bridge = grow; /* S→T: p→q when p is in S, q→p when p is in T */
            }
        }
        if (bridge == ARC_NONE) {
            b.in_active[p] = 0;
            b.a_head = (b.a_head + 1) % n, b.a_count--;
            continue;
        }
        b.time++;
        augment(&b, bridge);
        while (b.o_count) {
            uint32_t o = b.orphan[b.o_head];
            b.o_head = (b.o_head + 1) % n, b.o_count--;
            adopt(&b, o);
        }
        /* p stays at the head of the queue: it may close more paths. */
    }

    /* Source side: the S tree, which at the end is every node a source
     * reaches through unsaturated arcs. */
    for (uint32_t v = 0; v < n; v++)
        side_out[v] = b.tree[v] == TREE_S;
    if (flow_out)
        *flow_out = b.total;
    err = 0;
out:
    free(offset), free(arc_of), free(fill), free(b.res), free(b.tree), free(b.parent), free(b.ts), free(b.dist);
    free(b.active), free(b.in_active), free(b.orphan);
    return err;
}
