/* Bounding volume hierarchy over a triangle mesh: build once, refit as it deforms, closest-hit ray casts. */
#ifndef MT_MESH_BVH_H
#define MT_MESH_BVH_H

#include <stdbool.h>
#include <stdint.h>

#include "core/error.h"

/* Shapes as in mesh/mesh.h: positions "n×3" floats, faces "m×3" uint32.
 *
 * The tree is built once per topology (binned SAH, deterministic: the same
 * input always gives the same tree) and keeps its own copy of the face
 * indices, in leaf order, so that bvh_refit() can recompute every box from new
 * positions alone. Deformation moves vertices but never changes the
 * triangles, so refitting keeps the tree valid (though its quality slowly
 * drops for large deformations; rebuild when the rest pose changes).
 *
 * Threads: bvh_build and bvh_destroy touch only their arguments. bvh_refit
 * writes the tree and must not run concurrently with anything else on the
 * same bvh_t. bvh_raycast only reads the tree and the positions, so any
 * number of threads may cast rays at once between refits. */

typedef struct bvh bvh_t;

/* Closest hit of a ray. */
typedef struct bvh_hit {
    float t;         /* ray parameter: the hit point is origin + t·dir */
    uint32_t face;   /* index of the face in the faces array given to bvh_build */
    float bary[3];   /* barycentric weights of the face's corners 0, 1, 2 (sum 1) */
    uint32_t vertex; /* the corner with the largest weight (bvh_hit_vertex) */
} bvh_hit_t;

/* Builds the tree over `face_count` triangles `faces` (m×3) whose indices are
 * < `vertex_count`, with the current `positions` (n×3). An empty mesh
 * (face_count 0) gives a valid tree that every ray misses. Degenerate
 * triangles (repeated or collinear corners) are kept; rays never hit them.
 * Returns 0, MT_ERR_INVALID (NULL pointer, index out of range: `d` names the
 * face), MT_ERR_LIMIT (counts over MESH_MAX_*) or MT_ERR_NOMEM; on failure
 * *out is NULL. */
int bvh_build(const float *positions, uint32_t vertex_count, const uint32_t *faces,
              uint32_t face_count, bvh_t **out, mt_diag_t *d);

/* Frees the tree; NULL-safe, sets *b = NULL. */
void bvh_destroy(bvh_t **b);

/* Recomputes every box from `positions` (n×3, the same vertex count as at
 * build time) bottom-up. O(nodes), allocates nothing: meant to be called every
 * frame the mesh deforms. */
void bvh_refit(bvh_t *b, const float *positions);

/* Closest hit with t in [0, tmax] of the ray origin + t·dir (dir need not be
 * unit; t is in units of |dir|; tmax may be INFINITY) against the triangles
 * with `positions` (n×3, those of the last build or refit). Both sides of a
 * triangle are hit. Möller–Trumbore 1997 in double precision, with a 1e-7
 * barycentric tolerance so that a ray through a shared edge or vertex hits at
 * least one of its triangles. Stack-based traversal, near child first;
 * allocates nothing. Returns true and fills *hit (may be NULL) on a hit;
 * false (and *hit untouched) on a miss, a zero (|dir| components all
 * <= 1e-30) direction, a negative or NaN tmax, or a non-finite input. */
bool bvh_raycast(const bvh_t *b, const float *positions, const float origin[3],
                 const float dir[3], float tmax, bvh_hit_t *hit);

/* The corner of `face` (faces m×3) with the largest barycentric weight: the
 * vertex a touch "grabs". Ties go to the lower corner number. */
uint32_t bvh_hit_vertex(const uint32_t *faces, uint32_t face, const float bary[3]);

/* Statistics for logs and tests. */
uint32_t bvh_node_count(const bvh_t *b);
uint32_t bvh_leaf_count(const bvh_t *b);
uint32_t bvh_depth(const bvh_t *b);
uint32_t bvh_face_count(const bvh_t *b);
/* The tree's surface-area-heuristic cost at its current boxes: the expected
 * number of traversal steps plus triangle tests of a ray that hits the root
 * box, a step priced like a test (MacDonald & Booth 1990; the build's own
 * measure). A single leaf over all faces costs face_count; 0 for NULL. */
double bvh_sah_cost(const bvh_t *b);

#endif
