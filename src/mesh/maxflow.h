/* Minimum s-t cuts of undirected graphs (Boykov–Kolmogorov max-flow), for graph-cut boundary refinement. */
#ifndef MT_MESH_MAXFLOW_H
#define MT_MESH_MAXFLOW_H

#include <stdint.h>

/* Terminal marks of the nodes. */
enum {
    MAXFLOW_FREE = 0,   /* decided by the cut */
    MAXFLOW_SOURCE = 1, /* tied to the source with infinite capacity */
    MAXFLOW_SINK = 2,   /* tied to the sink with infinite capacity */
};

/* The minimum cut separating every SOURCE node from every SINK node in an
 * undirected graph of `node_count` nodes and `edge_count` edges (edges: 2×edge_count
 * node ids; cap: edge_count capacities >= 0, each usable in both directions).
 * Boykov & Kolmogorov 2004: two search trees kept between augmentations; no
 * polynomial bound better than O(V E² |C|) is known, but on the near-planar
 * band graphs of a mesh it is several times faster than Dinic's BFS phases.
 *
 * side_out (node_count) receives 1 for the nodes on the source side of the
 * minimum cut (those still reachable from a source in the residual graph) and 0
 * for the others; flow_out (may be NULL) the value of the cut. Without a SOURCE
 * node every node is 0; without a SINK node every node that a source reaches is 1.
 * Self-loops are ignored. Deterministic. Returns 0, MT_ERR_INVALID (NULL array,
 * a node id out of range, a negative or non-finite capacity, a terminal mark
 * other than the three above) or MT_ERR_NOMEM. Thread-safe (no shared state). */
int maxflow_min_cut(uint32_t node_count, uint32_t edge_count, const uint32_t *edges, const double *cap,
                    const uint8_t *terminal, uint8_t *side_out, double *flow_out);

#endif
