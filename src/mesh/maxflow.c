/* Dinic's max-flow / min-cut over an undirected edge list with many sources and sinks. */
#include "mesh/maxflow.h"

#include "core/error.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/*
 * Residual graph: every undirected edge e = (u, v) with capacity c becomes the
 * arc pair 2e: u→v and 2e+1: v→u, both with residual capacity c; pushing f along
 * one arc takes f from it and gives f to its twin (arc ^ 1), which is exactly an
 * undirected edge of capacity c. Sources and sinks are handled without super
 * nodes: the BFS starts from every source at level 0, and a DFS that reaches a
 * sink augments. A push from a source is unbounded (its tie to the super source
 * is infinite), so the bottleneck is the smallest residual on the path.
 */

/* Residuals below this (relative to the largest capacity) count as saturated,
 * so that rounding never leaves an arc with 1e-300 of "capacity" that the BFS
 * keeps finding. */
#define SATURATED_REL 1e-12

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

    size_t arcs = 2 * (size_t)edge_count;
    uint32_t *offset = calloc((size_t)node_count + 1, sizeof *offset);
    uint32_t *arc_of = malloc(sizeof *arc_of * (arcs ? arcs : 1)); /* CSR slot -> arc id */
    double *res = malloc(sizeof *res * (arcs ? arcs : 1));
    int32_t *level = malloc(sizeof *level * node_count);
    uint32_t *cur = malloc(sizeof *cur * node_count);
    uint32_t *queue = malloc(sizeof *queue * node_count);
    uint32_t *path = malloc(sizeof *path * (node_count + 1)); /* arc ids (CSR slots) on the DFS path */
    if (!offset || !arc_of || !res || !level || !cur || !queue || !path) {
        free(offset), free(arc_of), free(res), free(level), free(cur), free(queue), free(path);
        return MT_ERR_NOMEM;
    }
    for (uint32_t e = 0; e < edge_count; e++) {
        res[2 * e] = res[2 * e + 1] = cap[e];
        if (edges[2 * e] != edges[2 * e + 1]) {
            offset[edges[2 * e] + 1]++;
            offset[edges[2 * e + 1] + 1]++;
        }
    }
    for (uint32_t v = 0; v < node_count; v++)
        offset[v + 1] += offset[v];
    memcpy(cur, offset, sizeof *cur * node_count);
    for (uint32_t e = 0; e < edge_count; e++) {
        uint32_t a = edges[2 * e], b = edges[2 * e + 1];
        if (a == b)
            continue;
        arc_of[cur[a]++] = 2 * e;     /* a → b */
        arc_of[cur[b]++] = 2 * e + 1; /* b → a */
    }
    const double eps = cap_max * SATURATED_REL;
    /* Head of an arc: arc 2e goes to edges[2e+1], arc 2e+1 to edges[2e]. */
#define HEAD(arc) edges[(arc) ^ 1u]
    double total = 0.0;

    for (;;) {
        /* BFS levels from every source. */
        uint32_t qh = 0, qt = 0;
        bool sink_reached = false;
        for (uint32_t v = 0; v < node_count; v++) {
            level[v] = -1;
            if (terminal[v] == MAXFLOW_SOURCE) {
                level[v] = 0;
                queue[qt++] = v;
            }
        }
        while (qh < qt) {
            uint32_t u = queue[qh++];
            if (terminal[u] == MAXFLOW_SINK) {
                sink_reached = true;
                continue; /* flow ends at a sink; do not search through it */
            }
            for (uint32_t s = offset[u]; s < offset[u + 1]; s++) {
                uint32_t arc = arc_of[s], v = HEAD(arc);
                if (level[v] < 0 && res[arc] > eps) {
                    level[v] = level[u] + 1;
                    queue[qt++] = v;
                }
            }
        }
        if (!sink_reached)
            break;
        memcpy(cur, offset, sizeof *cur * node_count);

        /* Blocking flow: an iterative DFS from each source along level + 1 arcs. */
        for (uint32_t s0 = 0; s0 < node_count; s0++) {
            if (terminal[s0] != MAXFLOW_SOURCE)
                continue;
            uint32_t depth = 0, u = s0;
            for (;;) {
                if (terminal[u] == MAXFLOW_SINK) {
                    double f = INFINITY;
                    for (uint32_t i = 0; i < depth; i++)
                        if (res[path[i]] < f)
                            f = res[path[i]];
                    uint32_t back = depth;
                    for (uint32_t i = 0; i < depth; i++) {
                        res[path[i]] -= f;
                        res[path[i] ^ 1u] += f;
                        if (res[path[i]] <= eps && back == depth)
                            back = i;
                    }
                    total += f;
                    /* Retreat to the tail of the first saturated arc. */
                    depth = back;
                    u = depth ? HEAD(path[depth - 1]) : s0;
                    continue;
                }
                bool advanced = false;
                for (; cur[u] < offset[u + 1]; cur[u]++) {
                    uint32_t arc = arc_of[cur[u]], v = HEAD(arc);
                    if (res[arc] > eps && level[v] == level[u] + 1) {
                        path[depth++] = arc;
                        u = v;
                        advanced = true;
                        break;
                    }
                }
                if (advanced)
                    continue;
                /* Dead end: no admissible arc leaves u in this phase. */
                level[u] = -1;
                if (depth == 0)
                    break;
                depth--;
                u = depth ? HEAD(path[depth - 1]) : s0;
                cur[u]++;
            }
        }
    }

    /* Source side: reachable from a source through unsaturated arcs. */
    uint32_t qh = 0, qt = 0;
    for (uint32_t v = 0; v < node_count; v++) {
        side_out[v] = terminal[v] == MAXFLOW_SOURCE;
        if (side_out[v])
            queue[qt++] = v;
    }
    while (qh < qt) {
        uint32_t u = queue[qh++];
        for (uint32_t s = offset[u]; s < offset[u + 1]; s++) {
            uint32_t arc = arc_of[s], v = HEAD(arc);
            if (!side_out[v] && res[arc] > eps && terminal[v] != MAXFLOW_SINK) {
                side_out[v] = 1;
                queue[qt++] = v;
            }
        }
    }
#undef HEAD
    if (flow_out)
        *flow_out = total;
    free(offset), free(arc_of), free(res), free(level), free(cur), free(queue), free(path);
    return 0;
}
