/* Mesh partitioning by Antini et al. 2005 (thesis §3.2.2): intervals of the normalised
 * geodesic sum, nodes, the node graph, and the merge rules that turn nodes into parts. */
#ifndef MT_MESH_PARTITION_H
#define MT_MESH_PARTITION_H

#include <stdint.h>

#include "mesh/mesh.h"

/*
 * The pipeline for one k (DESIGN §2, items 2, 3, 5, 6):
 *
 *   g (geodesic sums, computed once)  --partition_normalize-->  g_norm in [0,1] per component
 *   g_norm, k                         --partition_nodes----->  nodes + node graph
 *   nodes                             --partition_merge----->  parts + part graph
 *
 * partition_compute / partition_compute_all chain the three and return, per k,
 * the part of every welded vertex and the part adjacency. g does not depend on k,
 * so all of k = 5..9 cost milliseconds once g exists.
 *
 * Everything here is a pure function over arrays: no globals, no hidden state, so
 * every function is thread-safe for distinct outputs. Outputs are malloc'd and
 * owned by the caller (free with partition_graph_free / partition_result_free).
 * Results are deterministic and do not depend on how the input graph numbers its
 * nodes when it maps vertices to nodes (see partition_merge).
 */

#define PARTITION_K_MIN 5     /* the slider's range (thesis §3.2.2.1) */
#define PARTITION_K_MAX 9
#define PARTITION_K_DEFAULT 7 /* Antini et al.'s recommendation */
#define PARTITION_K_COUNT (PARTITION_K_MAX - PARTITION_K_MIN + 1)
/* The building blocks accept any k in 1..PARTITION_K_LIMIT (tests use small k). */
#define PARTITION_K_LIMIT 1024u
/* "Choose k from the shape" (the salient method's automatic level; the thesis
 * method has none and answers with PARTITION_K_DEFAULT). Never a valid k. */
#define PARTITION_K_AUTO 0u

/* A graph of nodes (before merging) or of parts (after merging). */
typedef struct partition_graph {
    uint32_t node_count;
    uint32_t vertex_count;    /* length of node_of_vertex (the welded count); 0 when it is NULL */
    uint32_t *node_of_vertex; /* vertex_count: node id, MESH_NONE for vertices in no node.
                               * May be NULL in a hand-built graph given to partition_merge. */
    uint32_t *adj_offset;     /* node_count+1: CSR node -> neighbour nodes */
    uint32_t *adj;            /* adj_offset[node_count]; rows sorted, unique, no self */
    double *curvature;        /* node_count: area-weighted mean curvature Σ aH / Σ a */
    double *area;             /* node_count: total vertex area Σ a */
} partition_graph_t;

/* Frees the arrays and zeroes *g; safe on NULL, a zeroed or an already freed graph. */
void partition_graph_free(partition_graph_t *g);

/* Normalises g to [0,1] per connected component (thesis eq. 3.2, DESIGN §2.2):
 * (g - min) / (max - min) over the component's vertices, all 0 when min == max.
 * Components are edge-connected (through vv), as geodesic_sums defines them: equal
 * to mesh_topology_t.component except that a vertex joined only through degenerate
 * faces is a component of its own. Unreferenced vertices and non-finite g values
 * get 0 and do not take part in min/max. g, g_norm: welded_count doubles (may
 * alias). Returns 0, MT_ERR_INVALID (NULL argument) or MT_ERR_NOMEM. */
int partition_normalize(const mesh_topology_t *t, const double *g, double *g_norm);

/* Interval of a normalised value for k intervals, 0-based: interval m holds
 * [m/k, (m+1)/k) with the bounds computed as (double)m / k, so a value exactly
 * m/k is in interval m; 1 (and anything above) is in k-1; values below 0 and NaN
 * are in 0. k == 0 returns 0. (DESIGN §2.2 numbers the same intervals from 1.) */
uint32_t partition_interval(double g_norm, uint32_t k);

/* Pre-partitioning (thesis §3.2.2.1, DESIGN §2.3). A node is a maximal set of welded
 * vertices in one interval connected through mesh edges (vv); vertices of different
 * components never share a node. Two nodes are neighbours when a mesh edge joins
 * them. Node ids are ordered by the lowest welded vertex of each node. Unreferenced
 * vertices are in no node (MESH_NONE). A referenced vertex without edges (only in
 * degenerate faces) is a node of its own.
 *
 * mean, area: welded_count floats (the curvature module's Taubin mean curvature and
 * vertex area); mean NULL means all zero, area NULL means every vertex weighs 1. A
 * vertex whose mean or area is not finite, or whose area is negative, weighs 0. A
 * node's curvature is Σ aH / Σ a over its vertices (DESIGN §2.4), or the plain mean
 * of H when Σ a == 0.
 *
 * *out is overwritten (not freed first). Returns 0, MT_ERR_INVALID (NULL t, g_norm
 * or out, or a topology without its arrays), MT_ERR_RANGE (k not in
 * 1..PARTITION_K_LIMIT) or MT_ERR_NOMEM; on failure *out is zeroed. O(n + e). */
int partition_nodes(const mesh_topology_t *t, const double *g_norm, uint32_t k,
                    const float *mean, const float *area, partition_graph_t *out);

/* Merging (thesis §3.2.2.3, DESIGN §2.5): rules 1, 2, 3 in this order, each
 * repeated until it no longer applies, over the node graph alone. See merge.c for
 * the exact reading of the rules; in short, with deg = number of distinct
 * neighbours and sign(c) in {-1, 0, +1} (zero is a sign of its own):
 *   rule 1: deg(i) == 1, its neighbour j has deg(j) <= 2, sign(i) == sign(j);
 *   rule 2: deg(i) == 2, a neighbour j with deg(j) <= 2, sign(i) == sign(j);
 *   rule 3: deg(i) >= 2, a neighbour j with deg(j) >= 2, sign(i) == sign(j);
 * then i and j become one node whose neighbours are the union of theirs and whose
 * curvature is Σ aH / Σ a of the union. Ties: nodes are visited in the order of
 * their lowest vertex (their id when node_of_vertex is NULL), and so are neighbours:
 * rules 1 and 2 take the lowest qualifying neighbour, rule 3 examines the
 * neighbours in that order (then those a merge brings in) and merges every one
 * that qualifies.
 *
 * nodes: any graph in the layout above. Edges may be listed in one direction or
 * both, duplicates and self-loops are ignored; curvature is required and must be
 * finite; area may be NULL (every node weighs 1), else finite and >= 0.
 * parts: overwritten with the part graph (node_of_vertex mapped through the merge,
 * NULL when nodes has none); parts are numbered in the order of their lowest vertex
 * (lowest node id without node_of_vertex), so equal inputs give equal numbers.
 * part_of_node (node_count, may be NULL) receives each node's part.
 * rule_merges (3, may be NULL) receives how many merges each rule made.
 *
 * Returns 0, MT_ERR_INVALID (NULL nodes or parts, missing arrays, an adjacency or
 * node_of_vertex entry out of range, a non-monotone adj_offset, a non-finite
 * curvature, a negative or non-finite area) or MT_ERR_NOMEM; on failure *parts is
 * zeroed. O((n + e) log e); no quadratic case. */
int partition_merge(const partition_graph_t *nodes, partition_graph_t *parts,
                    uint32_t *part_of_node, uint32_t rule_merges[3]);

/* Everything for one k, per welded vertex. */
typedef struct partition_result {
    uint32_t k;
    uint32_t vertex_count;    /* welded_count */
    uint32_t node_count;      /* nodes before merging */
    uint32_t part_count;
    uint32_t *part_of_vertex; /* vertex_count: part id, MESH_NONE for unreferenced vertices */
    uint32_t adjacency_count; /* part pairs joined by a mesh edge */
    uint32_t *adjacency;      /* 2×adjacency_count: pairs (a, b), a < b, sorted by (a, b) */
    double *part_curvature;   /* part_count: Σ aH / Σ a */
    double *part_area;        /* part_count: Σ a */
    uint32_t rule_merges[3];  /* merges made by rules 1, 2, 3 */
} partition_result_t;

/* Frees the arrays and zeroes *r; safe on NULL, a zeroed or an already freed result. */
void partition_result_free(partition_result_t *r);

/* *dst = a deep copy of *src. Returns 0 or MT_ERR_NOMEM (*dst zeroed). */
int partition_result_copy(partition_result_t *dst, const partition_result_t *src);

/* Normalise + nodes + merge for one k. g: welded_count geodesic sums; mean, area as
 * in partition_nodes. *out is overwritten. Returns 0, MT_ERR_INVALID (NULL t, g or
 * out), MT_ERR_RANGE (k) or MT_ERR_NOMEM; on failure *out is zeroed. */
int partition_compute(const mesh_topology_t *t, const double *g, const float *mean,
                      const float *area, uint32_t k, partition_result_t *out);

/* The same for every k = PARTITION_K_MIN..PARTITION_K_MAX (out[k - PARTITION_K_MIN]),
 * normalising once. On failure all of out[] is zeroed. */
int partition_compute_all(const mesh_topology_t *t, const double *g, const float *mean,
                          const float *area, partition_result_t out[PARTITION_K_COUNT]);

#endif
