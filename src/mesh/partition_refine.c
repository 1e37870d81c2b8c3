/* Graph-cut refinement of part borders (Katz & Tal 2003's fuzzy-region cut on a band) and one connected piece per part. */
#include "core/error.h"
#include "mesh/dijkstra.h"
#include "mesh/maxflow.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/*
 * Katz & Tal 2003 ("Hierarchical mesh decomposition using fuzzy clustering and
 * cuts", §4) find the exact border between two parts as the minimum cut of the
 * "fuzzy region" between them, with capacities 1 / (1 + Ang / avg(Ang)) on the
 * dual graph so that the cut prefers concave edges (Ang = 1 − cos of the
 * dihedral angle, times η < 1 for convex ones). Here the graph is the vertex
 * graph, the fuzzy region is a band of geodesic half-width h around the current
 * border (h from the smaller part's size, and at most half of that part's depth
 * so that both sides keep a core), the band's outer rims are the terminals, and
 * a cut edge costs its dual length (so the cut is short) divided by
 * 1 + refine_concavity · ang / avg(ang), with ang the concave bend (or a share
 * η of the convex bend).
 *
 * η is Katz & Tal's 0.2 for the Reeb chains' cuts, and 0 for the borders of
 * parts (the levels, border_convex): the minima rule (Hoffman & Richards 1984)
 * makes a concave crease a part border, not a convex rim, and with η > 0 a
 * convex rim is cheaper to cut than a flat loop of the same length. A short,
 * thick limb ends in a rounded, convex tip where every loop is short, so its
 * border slid down onto the tip in each pass (Spot's legs: 0.24 → 0.06 → 0.006
 * of area over the two passes, leaving the hoof as a part of 1–8 vertices).
 */


/* A border: the two labels, lower first (sorted with sal_cmp_pair). */
typedef struct pair_key {
    uint32_t a, b;
} pair_key_t;

double sal_cut_capacity_share(const sal_features_t *f, const salient_params_t *p, uint32_t e, double avg_ang,
                              double convex_share)
{
    double b = f->kappa[e];
    double ang = b < 0.0 ? -b : convex_share * b;
    return f->dual[e] / (1.0 + p->refine_concavity * ang / avg_ang);
}

double sal_cut_capacity(const sal_features_t *f, const salient_params_t *p, uint32_t e, double avg_ang)
{
    return sal_cut_capacity_share(f, p, e, avg_ang, SAL_CONVEX_SHARE);
}

typedef struct refine_ws {
    dijkstra_t dj;     /* the band search */
    double *mask;      /* n: INFINITY on the two labels of the pair being refined, 0 elsewhere */
    uint32_t *sources; /* n: the pair's border vertices */
    uint32_t *local;   /* n, local node id or MESH_NONE */
    uint32_t *nodes;   /* band vertices in settle order, then the frontier */
    uint32_t *edges;   /* local edge list */
    double *cap;
    uint8_t *term, *side;
    uint32_t edge_cap;
    double *area; /* n: area per label */
} refine_ws_t;

static int refine_pair(const sal_features_t *f, const salient_params_t *p, uint32_t *label, uint32_t a,
                       uint32_t b, double h, double avg_ang, double convex_share, refine_ws_t *ws, uint32_t *changed)
{
    uint32_t n = f->n, nn = 0, ns = 0;
    /* Multi-source Dijkstra from the border vertices of both sides, over a ∪ b
     * (the mask keeps it there), settling up to h. */
    for (uint32_t v = 0; v < n; v++) {
        if (label[v] != a && label[v] != b)
            continue;
        ws->mask[v] = INFINITY;
        uint32_t other = label[v] == a ? b : a;
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++)
            if (label[f->adj[e]] == other) {
                ws->sources[ns++] = v;
                break;
            }
    }
    const dijkstra_graph_t g = {n, f->off, f->adj, f->len, NULL, NULL};
    const dijkstra_bounds_t bounds = {.radius = h, .below = ws->mask};
    int err = dijkstra_run(&ws->dj, &g, ws->sources, ns, &bounds);
    if (err)
        goto reset;
    double max_a = 0.0, max_b = 0.0;
    for (uint32_t i = 0; i < ws->dj.settled_count; i++) {
        uint32_t u = ws->dj.settled[i];
        double d = ws->dj.dist[u];
        ws->local[u] = nn;
        ws->nodes[nn++] = u;
        if (label[u] == a && d > max_a)
            max_a = d;
        if (label[u] == b && d > max_b)
            max_b = d;
    }
    /* The frontier just beyond h: terminals, on their own side. */
    uint32_t settled = nn;
    bool beyond_a = false, beyond_b = false;
    for (uint32_t i = 0; i < settled; i++) {
        uint32_t u = ws->nodes[i];
        for (uint32_t k = f->off[u]; k < f->off[u + 1]; k++) {
            uint32_t v = f->adj[k];
            if (ws->mask[v] != INFINITY || ws->local[v] != MESH_NONE)
                continue;
            ws->local[v] = nn;
            ws->nodes[nn++] = v;
            beyond_a |= label[v] == a;
            beyond_b |= label[v] == b;
        }
    }
    /* A side that ends inside the band keeps its far half as its core. */
    double ha = beyond_a ? h : 0.5 * max_a, hb = beyond_b ? h : 0.5 * max_b;
    uint32_t ne = 0;
    for (uint32_t i = 0; i < nn; i++) {
        uint32_t u = ws->nodes[i];
        bool far = i >= settled || ws->dj.dist[u] > (label[u] == a ? ha : hb);
        ws->term[i] = !far ? MAXFLOW_FREE : label[u] == a ? MAXFLOW_SOURCE : MAXFLOW_SINK;
        for (uint32_t k = f->off[u]; k < f->off[u + 1]; k++) {
            uint32_t v = f->adj[k], lv = ws->local[v];
            if (lv == MESH_NONE || lv <= i)
                continue;
            if (ne == ws->edge_cap) {
                uint32_t nc = ws->edge_cap ? 2 * ws->edge_cap : 4096;
                uint32_t *ned = realloc(ws->edges, sizeof(uint32_t) * 2 * nc);
                if (ned)
                    ws->edges = ned;
                double *nca = realloc(ws->cap, sizeof(double) * nc);
                if (nca)
                    ws->cap = nca;
                if (!ned || !nca) {
                    err = MT_ERR_NOMEM;
                    goto reset;
                }
                ws->edge_cap = nc;
            }
            ws->edges[2 * ne] = i;
            ws->edges[2 * ne + 1] = lv;
            ws->cap[ne] = sal_cut_capacity_share(f, p, k, avg_ang, convex_share);
            ne++;
        }
    }
    if ((err = maxflow_min_cut(nn, ne, ws->edges, ws->cap, ws->term, ws->side, NULL)))
        goto reset;
    for (uint32_t i = 0; i < nn; i++) {
        uint32_t u = ws->nodes[i], want = ws->side[i] ? a : b;
        if (ws->term[i] == MAXFLOW_FREE && label[u] != want) {
            ws->area[label[u]] -= f->area[u];
            ws->area[want] += f->area[u];
            label[u] = want;
            (*changed)++;
        }
    }
reset:
    for (uint32_t i = 0; i < nn; i++)
        ws->local[ws->nodes[i]] = MESH_NONE;
    for (uint32_t v = 0; v < n; v++)
        if (label[v] == a || label[v] == b)
            ws->mask[v] = 0.0;
    return err;
}

static void ws_free(refine_ws_t *ws)
{
    dijkstra_free(&ws->dj);
    free(ws->mask), free(ws->sources), free(ws->local), free(ws->nodes), free(ws->term), free(ws->side);
    free(ws->area), free(ws->edges), free(ws->cap);
    memset(ws, 0, sizeof *ws);
}

static int ws_alloc(const sal_features_t *f, refine_ws_t *ws)
{
    uint32_t n = f->n, arcs = f->off[n];
    memset(ws, 0, sizeof *ws);
    ws->mask = calloc(n ? n : 1, sizeof(double));
    ws->sources = malloc(sizeof(uint32_t) * (n ? n : 1));
    ws->local = malloc(sizeof(uint32_t) * (n ? n : 1));
    ws->nodes = malloc(sizeof(uint32_t) * (n ? n : 1));
    ws->term = malloc(n ? n : 1);
    ws->side = malloc(n ? n : 1);
    ws->area = calloc(n ? n : 1, sizeof(double));
    if (!ws->mask || !ws->sources || !ws->local || !ws->nodes || !ws->term || !ws->side || !ws->area ||
        dijkstra_reserve(&ws->dj, n, (size_t)arcs + n)) {
        ws_free(ws);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < n; v++)
        ws->local[v] = MESH_NONE;
    return 0;
}

double sal_mean_angle_share(const sal_features_t *f, double convex_share)
{
    uint32_t arcs = f->off[f->n];
    double ang_sum = 0.0;
    for (uint32_t e = 0; e < arcs; e++)
        ang_sum += f->kappa[e] < 0.0 ? -f->kappa[e] : convex_share * f->kappa[e];
    return arcs && ang_sum > 0.0 ? ang_sum / arcs : 1.0;
}

double sal_mean_angle(const sal_features_t *f)
{
    return sal_mean_angle_share(f, SAL_CONVEX_SHARE);
}

int sal_refine_border(const sal_features_t *f, const salient_params_t *p, uint32_t *label, uint32_t a, uint32_t b,
                      double h, uint32_t *changed)
{
    refine_ws_t ws;
    int err = ws_alloc(f, &ws);
    if (err)
        return err;
    for (uint32_t v = 0; v < f->n; v++)
        if (label[v] == a || label[v] == b)
            ws.area[label[v]] += f->area[v];
    err = refine_pair(f, p, label, a, b, h, sal_mean_angle(f), SAL_CONVEX_SHARE, &ws, changed);
    ws_free(&ws);
    return err;
}

int sal_refine(const sal_features_t *f, const salient_params_t *p, double convex_share, uint32_t *label,
               uint32_t *changed)
{
    uint32_t n = f->n;
    *changed = 0;
    refine_ws_t ws;
    pair_key_t *pairs = NULL;
    int err = ws_alloc(f, &ws);
    if (err)
        return err;
    err = MT_ERR_NOMEM;
    double avg_ang = sal_mean_angle_share(f, convex_share);

    for (uint32_t pass = 0; pass < p->refine_passes; pass++) {
        memset(ws.area, 0, sizeof(double) * n);
        for (uint32_t v = 0; v < n; v++)
            if (label[v] != MESH_NONE)
                ws.area[label[v]] += f->area[v];
        /* The borders: distinct label pairs joined by an edge. */
        uint32_t np = 0, pcap = 0;
        for (uint32_t v = 0; v < n; v++) {
            if (label[v] == MESH_NONE)
                continue;
            for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
                uint32_t lu = label[f->adj[e]];
                if (lu == MESH_NONE || lu <= label[v])
                    continue;
                if (np == pcap) {
                    pcap = pcap ? 2 * pcap : 256;
                    pair_key_t *npk = realloc(pairs, sizeof *npk * pcap);
                    if (!npk)
                        goto out;
                    pairs = npk;
                }
                pairs[np++] = (pair_key_t){label[v], lu};
            }
        }
        if (np) /* one part: no borders, and qsort must not see a NULL array */
            qsort(pairs, np, sizeof *pairs, sal_cmp_pair);
        uint32_t u = 0;
        for (uint32_t i = 0; i < np; i++)
            if (!u || sal_cmp_pair(&pairs[i], &pairs[u - 1]))
                pairs[u++] = pairs[i];
        for (uint32_t i = 0; i < u; i++) {
            uint32_t a = pairs[i].a, b = pairs[i].b;
            double amin = ws.area[a] < ws.area[b] ? ws.area[a] : ws.area[b];
            if ((err = refine_pair(f, p, label, a, b, p->refine_band * sqrt(amin), avg_ang, convex_share, &ws,
                                   changed)))
                goto out;
        }
        err = MT_ERR_NOMEM;
    }
    err = sal_connect(f, label);
out:
    ws_free(&ws);
    free(pairs);
    return err;
}

int sal_connect(const sal_features_t *f, uint32_t *label)
{
    uint32_t n = f->n;
    uint32_t *piece = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *stack = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *best = malloc(sizeof(uint32_t) * (n ? n : 1)); /* per label: its largest piece */
    double *parea = malloc(sizeof(double) * (n ? n : 1));
    uint32_t *plabel = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *pfirst = malloc(sizeof(uint32_t) * (n ? n : 1));
    double *shared = calloc(n ? n : 1, sizeof(double)); /* per label, for one stray piece */
    uint32_t *seen = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *walk = malloc(sizeof(uint32_t) * (n ? n : 1));
    int err = MT_ERR_NOMEM;
    if (!piece || !stack || !best || !parea || !plabel || !pfirst || !shared || !seen || !walk)
        goto out;
    /* A stray piece that joins a neighbour can make another piece stray only by
     * enclosing it, so a few rounds settle every case met in practice; the loop
     * stops as soon as a round finds nothing. */
    for (int round = 0; round < 8; round++) {
        uint32_t np = 0;
        for (uint32_t v = 0; v < n; v++)
            piece[v] = MESH_NONE, best[v] = MESH_NONE;
        for (uint32_t s = 0; s < n; s++) {
            if (label[s] == MESH_NONE || piece[s] != MESH_NONE)
                continue;
            uint32_t top = 0;
            double ar = 0.0;
            piece[s] = np;
            stack[top++] = s;
            while (top) {
                uint32_t u = stack[--top];
                ar += f->area[u];
                for (uint32_t e = f->off[u]; e < f->off[u + 1]; e++) {
                    uint32_t v = f->adj[e];
                    if (piece[v] == MESH_NONE && label[v] == label[s]) {
                        piece[v] = np;
                        stack[top++] = v;
                    }
                }
            }
            parea[np] = ar;
            plabel[np] = label[s];
            pfirst[np] = s;
            uint32_t l = label[s];
            if (best[l] == MESH_NONE || ar > parea[best[l]])
                best[l] = np;
            np++;
        }
        bool any = false;
        for (uint32_t q = 0; q < np; q++) {
            if (best[plabel[q]] == q)
                continue;
            /* The neighbour label sharing the longest border with piece q. */
            uint32_t nseen = 0, top = 0, nwalk = 0;
            uint32_t own = plabel[q];
            /* Walk the piece (its vertices still carry piece id q). */
            piece[pfirst[q]] = MESH_NONE - 1; /* visited */
            stack[top++] = pfirst[q];
            while (top) {
                uint32_t u = stack[--top];
                walk[nwalk++] = u;
                for (uint32_t e = f->off[u]; e < f->off[u + 1]; e++) {
                    uint32_t v = f->adj[e];
                    if (piece[v] == q) {
                        piece[v] = MESH_NONE - 1;
                        stack[top++] = v;
                    } else if (piece[v] != MESH_NONE - 1 && label[v] != own && label[v] != MESH_NONE) {
                        if (shared[label[v]] == 0.0)
                            seen[nseen++] = label[v];
                        shared[label[v]] += f->dual[e] > 0.0 ? f->dual[e] : 1e-30;
                    }
                }
            }
            uint32_t to = MESH_NONE;
            for (uint32_t i = 0; i < nseen; i++) {
                uint32_t l = seen[i];
                if (to == MESH_NONE || shared[l] > shared[to] || (shared[l] == shared[to] && l < to))
                    to = l;
            }
            for (uint32_t i = 0; i < nseen; i++)
                shared[seen[i]] = 0.0;
            for (uint32_t i = 0; i < nwalk; i++) {
                piece[walk[i]] = MESH_NONE - 2; /* done */
                if (to != MESH_NONE)
                    label[walk[i]] = to;
            }
            /* No neighbour: an island (its own component) keeps its label. */
            any |= to != MESH_NONE;
        }
        if (!any)
            break;
    }
    err = 0;
out:
    free(piece), free(stack), free(best), free(parea), free(plabel), free(pfirst), free(shared), free(seen), free(walk);
    return err;
}
