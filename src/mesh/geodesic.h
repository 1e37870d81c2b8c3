/* Graph geodesics along mesh edges: single-source Dijkstra and per-component geodesic sums. */
#ifndef MT_MESH_GEODESIC_H
#define MT_MESH_GEODESIC_H

#include <stdint.h>

#include "mesh/mesh.h"

/* Distances here are shortest paths through the welded edge graph (the vv
 * adjacency of mesh_topology_t) with Euclidean edge lengths computed in double
 * from the float positions -- the "geodesic distance" of Antini et al. 2005 and
 * thesis §3.2.2.1, eq. 3.1. `positions` is the mesh's vertex_count×3 array; a
 * welded vertex w sits at positions[3 * t->welded_rep[w]].
 *
 * "Component" below means an edge-connected component of that graph. It equals
 * mesh_topology_t.component except where vertices are joined only through
 * degenerate faces (which add no edges): those have no finite distance between
 * them, so they are summed separately. */

typedef enum geodesic_method {
    GEODESIC_AUTO = 0, /* exact when the largest component has <= auto_exact_max vertices */
    GEODESIC_EXACT,    /* one Dijkstra per vertex: O(n² log n) */
    GEODESIC_APPROX,   /* farthest-point sources, Voronoi-weighted: O(m n log n) */
} geodesic_method_t;

/* Zero-initialise; every zero field means "default". */
typedef struct geodesic_desc {
    geodesic_method_t method;
    /* AUTO threshold on the largest component; 0 = GEODESIC_DEFAULT_EXACT_MAX. */
    uint32_t auto_exact_max;
    /* APPROX: sources per component; 0 = GEODESIC_DEFAULT_SOURCES. A component
     * with no more vertices than this is summed exactly. */
    uint32_t sources;
    /* Worker threads including the caller; 0 = all online cores. */
    uint32_t threads;
    /* Optional; called from the calling thread only, in steps of about 1%,
     * with a non-decreasing fraction in [0,1] (1 on success). */
    void (*progress)(void *user, double fraction);
    void *user;
    /* Optional: when *cancel becomes non-zero the call stops within about one
     * Dijkstra per thread and returns MT_ERR_CANCELED. */
    const volatile int *cancel;
} geodesic_desc_t;

/* Defaults, measured on the 2-core reference machine (2 threads, medians):
 * EXACT takes 0.10 s at 1,843 vertices, 0.87 s at 5,194 and 3.1 s at 9,770;
 * APPROX with 128 sources takes 0.05 s at 9,770 and 0.32 s at 49,864, with a
 * min-max normalised error against EXACT of at most 0.13% mean and 0.55% max
 * on camel, horse and feline (256 sources: 0.05% / 0.18%, twice the time). */
#define GEODESIC_DEFAULT_EXACT_MAX 5000u
#define GEODESIC_DEFAULT_SOURCES 128u

typedef struct geodesic_info {
    geodesic_method_t used; /* EXACT or APPROX (never AUTO) */
    uint32_t sources_used;  /* Dijkstra sources that contributed to the sums, all components */
    double seconds;         /* wall time of the call */
} geodesic_info_t;

/* g_out[w] = Σ_u d(w,u) over the vertices u of w's component, for every welded
 * vertex w (welded_count doubles). Unreferenced welded vertices (component
 * MESH_NONE) and components of one vertex get 0. The result is bit-identical
 * for any thread count. `desc` and `info` may be NULL.
 *
 * Returns 0; MT_ERR_INVALID (NULL t/positions/g_out, a method out of range, or
 * a non-finite edge length); MT_ERR_NOMEM; MT_ERR_CANCELED when cancelled. On
 * failure g_out is all zeros. Thread-safe: reads `t` and `positions` only, and
 * allocates its own workspaces (once per call, never per source). */
int geodesic_sums(const mesh_topology_t *t, const float *positions, const geodesic_desc_t *desc,
                  double *g_out, geodesic_info_t *info);

/* Single-source Dijkstra over the welded graph: dist_out (welded_count doubles)
 * receives d(source, w), INFINITY where unreachable (other components and
 * unreferenced vertices), 0 at the source. Returns 0, MT_ERR_INVALID (NULL
 * argument or a non-finite edge length), MT_ERR_RANGE (source >= welded_count)
 * or MT_ERR_NOMEM. Thread-safe. */
int geodesic_dijkstra(const mesh_topology_t *t, const float *positions, uint32_t source,
                      double *dist_out);

#endif
