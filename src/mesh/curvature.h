/* Per-vertex curvature of a triangle mesh from Taubin's tensor (Taubin 1995, thesis §3.2.2.2). */
#ifndef MT_MESH_CURVATURE_H
#define MT_MESH_CURVATURE_H

#include <stdint.h>

#include "mesh/mesh.h"

/*
 * Per welded vertex, every array has welded_count entries (×3 for vectors).
 *
 * Sign convention: curvatures are positive where the surface bends away from
 * its normal, so a sphere whose triangles are counter-clockwise seen from
 * outside (outward normals) has k1 = k2 = mean = +1/r; reversing the winding
 * flips the normals and every sign. (Thesis eq. 3.6 / Taubin's κ_ij has the
 * opposite sign; see curvature.c.)
 *
 * Vertex area is the barycentric area: one third of the areas of the
 * non-degenerate triangles incident to the vertex (not the mixed Voronoi
 * area). Summed over all vertices it is exactly the surface area, which is
 * what an area-weighted node average needs.
 *
 * A vertex without a usable normal (unreferenced, only degenerate or
 * zero-area triangles, or a non-manifold fan whose face normals cancel) gets
 * the fallback normal (0,0,1), zero curvatures and a tangent frame of that
 * normal; a vertex with a normal but no usable edge gets zero curvatures.
 * Nothing is ever NaN or infinite.
 *
 * (dir1, dir2, normal) is a right-handed orthonormal frame. At an umbilic
 * point (k1 == k2, e.g. a sphere) the directions are an arbitrary tangent
 * frame.
 */
typedef struct curvature {
    float *normal;      /* ×3, unit: area-weighted face normals of the welded 1-ring (eq. 3.3) */
    float *k1, *k2;     /* principal curvatures, k1 >= k2 */
    float *dir1, *dir2; /* ×3 principal directions of k1 and k2 (unit, tangent) */
    float *mean;        /* (k1+k2)/2 = trace of the tangent 2×2 block; > 0 on an outward sphere */
    float *area;        /* barycentric vertex area (one third of the incident triangle areas) */
    /* Additive extensions. */
    uint32_t count;          /* entries per array (= welded_count) */
    uint32_t fallback_count; /* vertices that got the fallback normal and zero curvature */
} curvature_t;

/* Computes the curvature of every welded vertex of `t`. `positions` is the
 * vertex_count×3 array of INPUT vertices (the rest positions the topology was
 * built from, or current positions of the same mesh); welded vertex w is read
 * at positions[3*t->welded_rep[w]]. `*out` is overwritten (not freed first)
 * and owns malloc'd arrays afterwards; free them with curvature_free.
 *
 * Returns 0, MT_ERR_NOMEM, or MT_ERR_INVALID (NULL argument, a topology whose
 * arrays are inconsistent or out of range, or a non-finite position); on
 * failure *out is left zeroed. O(n + m) time, no global state: thread-safe,
 * and `t`/`positions` may be shared read-only between threads. */
int curvature_taubin(const mesh_topology_t *t, const float *positions, curvature_t *out);

/* Frees the arrays and zeroes *c; safe on NULL, a zeroed or an already freed value. */
void curvature_free(curvature_t *c);

/* Area-weighted mean of `mean` over a vertex set (welded ids): Σ a_i H_i / Σ a_i
 * (0 when the area is 0). Ids >= c->count are ignored; a repeated id counts
 * each time. Returns 0 when c, its arrays or verts (with n > 0) are NULL.
 * Thread-safe (reads only). */
double curvature_area_weighted_mean(const curvature_t *c, const uint32_t *verts, uint32_t n);

#endif
