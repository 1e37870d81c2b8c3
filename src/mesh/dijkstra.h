/* Shortest paths along mesh edges: one bounded multi-source Dijkstra (4-ary heap, reusable workspace) for geodesics, ROIs and weights. */
#ifndef MT_MESH_DIJKSTRA_H
#define MT_MESH_DIJKSTRA_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/*
 * Every graph distance in morphtable is this one: shortest paths through a
 * CSR adjacency with Euclidean edge lengths computed in double from float
 * positions (Antini et al. 2005, thesis §3.2.2.1 eq. 3.1: the geodesic sums;
 * DESIGN §3.1: handle and fallback balls; DESIGN §4 / thesis eq. 3.31: the
 * volume weights; the benchmarks' geodesic-ball ROIs).
 *
 * The result does not depend on how the queue breaks ties. Distances are the
 * minimum, over paths, of the lengths added left to right from a source;
 * rounding is monotone, so that minimum is well defined and every correct
 * Dijkstra returns it bit for bit. Vertices are settled in order of
 * distance, so the sequence of settled distances is the sorted multiset of
 * the distances: a sum over it in settle order is bit-identical for any
 * queue. Ties go to the lower id (the queue orders by distance, then id;
 * only an edge too short to change a distance in double can settle a
 * higher id first), so a search stopped after k vertices keeps the k
 * nearest, ties to the lower id.
 *
 * The queue is a lazy-deletion 4-ary min-heap with Floyd's bottom-up pop: a
 * vertex whose distance drops is pushed again and the stale entry is skipped
 * when popped. Measured on pig.off (1,843 vertices, one Dijkstra per vertex,
 * one thread): 0.18 s against 0.25 s for a plain binary heap, 0.20 s for a
 * binary heap with bottom-up pop, 0.19 s for an indexed (decrease-key) 4-ary
 * heap, 0.26 s for 8-ary and 0.22 s for a radix heap on the double bits. Only
 * ~30% of the pushes go stale on meshes, so lazy deletion wins. Every push
 * follows a strict improvement through one arc, so a search needs at most
 * (arcs out of the vertices it settles) + (sources) entries.
 *
 * Threads: a workspace is used by one thread at a time; distinct workspaces
 * are independent. dijkstra_run reads the graph only.
 */

/* The graph: CSR rows of `n` vertices. Edge lengths come from `len` (one
 * per CSR entry, indexed like `adj`) or, when it is NULL, from the
 * positions: vertex v sits at positions + 3 * (rep ? rep[v] : v), so a
 * welded mesh graph is {welded_count, vv_offset, vv, NULL, positions,
 * welded_rep}. `offset` may point into a larger CSR (a component's rows):
 * only offset[0..n] are read, and adj/len are indexed by their values. */
typedef struct dijkstra_graph {
    uint32_t n;
    const uint32_t *offset; /* n + 1 */
    const uint32_t *adj;    /* neighbour ids < n */
    const double *len;      /* optional: per CSR entry */
    const float *positions; /* with len == NULL: n×3 (or indexed through rep) */
    const uint32_t *rep;    /* optional: vertex -> row of positions */
} dijkstra_graph_t;

/* Bounds of one search; a NULL pointer means none. Not zero-default on
 * purpose: radius 0 is a real bound (the sources alone). */
typedef struct dijkstra_bounds {
    double radius;        /* settle only vertices at distance <= radius; INFINITY: none */
    uint32_t max_settled; /* stop after settling this many vertices; 0: none */
    /* Optional, n entries: v is reached only at a distance strictly below
     * below[v] (sources too, at 0). Prunes a search to where it improves on
     * earlier ones (farthest-point sampling) or masks vertices out (0). */
    const double *below;
} dijkstra_bounds_t;

#define DIJKSTRA_UNBOUNDED ((dijkstra_bounds_t){.radius = INFINITY})

typedef struct dijkstra_entry {
    double key;
    uint32_t id;
} dijkstra_entry_t;

/* Workspace and result of the last search. Zero-initialise (or
 * dijkstra_reserve) before the first run; dijkstra_free when done. The
 * fields above the line are the result and read-only for callers. */
typedef struct dijkstra {
    /* dist[v]: the distance of every settled vertex, INFINITY for all others
     * (capacity entries, so it can be indexed by any vertex of the graph). */
    double *dist;
    /* The settled vertices in settle order (non-decreasing distance). */
    uint32_t *settled;
    uint32_t settled_count;
    /* ---- */
    uint32_t capacity; /* vertices dist and settled hold */
    dijkstra_entry_t *heap;
    size_t heap_cap;
} dijkstra_t;

/* Makes room for graphs of `vertices` vertices and `heap_entries` queue
 * entries (enough: the arcs a search may relax plus its sources), so that
 * runs within those sizes never allocate. Keeps the last result valid.
 * Returns 0 or MT_ERR_NOMEM (the workspace stays usable as it was). */
int dijkstra_reserve(dijkstra_t *ws, uint32_t vertices, size_t heap_entries);

/* NULL-safe; zeroes *ws. */
void dijkstra_free(dijkstra_t *ws);

/* Dijkstra from `sources` (distance 0 each; duplicates are fine) within
 * `bounds` (NULL: unbounded). Clears the previous result first, O(its
 * settled count), so a workspace serves many small searches on a large
 * graph without O(n) work each. Grows the workspace when the graph or the
 * queue needs it. A NaN edge length is never traversed; infinite ones
 * reach nothing.
 * Returns 0, MT_ERR_INVALID (NULL workspace or graph arrays, sources NULL
 * with source_count > 0, a negative or NaN radius), MT_ERR_RANGE (a source
 * >= n) or MT_ERR_NOMEM; on failure the result is empty (settled_count 0,
 * dist all INFINITY). */
int dijkstra_run(dijkstra_t *ws, const dijkstra_graph_t *g, const uint32_t *sources,
                 uint32_t source_count, const dijkstra_bounds_t *bounds);

/* After a run on `g`: true when every neighbour of a settled vertex is
 * settled, i.e. the search covered the whole of its sources' connected
 * components (a radius or count bound left nothing outside). O(arcs of the
 * settled vertices). */
bool dijkstra_covers_components(const dijkstra_t *ws, const dijkstra_graph_t *g);

/* |a - b| in double for two float points: the edge length every caller
 * uses, so precomputed and on-the-fly lengths agree bit for bit. */
static inline double dijkstra_length(const float *a, const float *b)
{
    double dx = (double)a[0] - b[0], dy = (double)a[1] - b[1], dz = (double)a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

#endif
