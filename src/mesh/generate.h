/* Procedural meshes for benchmarks and demos: sizes on demand without files. */
#ifndef MT_MESH_GENERATE_H
#define MT_MESH_GENERATE_H

#include "mesh/mesh.h"

/* A closed "wavy capsule": a tube of `rings` rings × `segments` vertices along
 * +y whose radius swells and narrows (r = 0.35 + 0.1 sin(5πt) + 0.05t: the waists are saddles), closed by a
 * pole vertex at each end. rings*segments + 2 vertices, 2*segments*rings
 * triangles, outward-facing. Not symmetric end to end (a bulge nearer one
 * end), so geodesic sums vary along it. Returns 0, MT_ERR_RANGE (rings < 2 or
 * segments < 3) or MT_ERR_NOMEM. */
int mesh_generate_capsule(uint32_t rings, uint32_t segments, mesh_t *out);

/* A closed, manifold "gingerbread figure" for frame benchmarks: a flat torso
 * with a head (+y), two arms (along -x and +x) and two legs (down, -y, with a
 * gap between them), so that several fingers land on several parts that do
 * not touch each other. Built as the boundary of a union of unit cubes (every
 * limb has a 1×1 cross-section; the figure is 11 × 10 × 1 units, scaled by
 * 0.1 and centred on the origin, front facing -z), each cube face split into
 * s × s quads (2 triangles each, outward-facing) with the smallest s whose
 * vertex count, A·s² + 2 for the figure's A = 110 unit faces, reaches
 * `target_vertices` (5000 → 5,392; 20000 → 21,562; 50000 → 53,242); then
 * Taubin λ|μ smoothing (Taubin 1995, λ = 0.5, μ = −0.53; s²/5 passes, so the
 * same shape at any resolution) slightly rounds the cube edges while keeping
 * the volume. Deterministic. `tips` (may be NULL) receives, per
 * mesh_figure_limb_t, the vertex at the centre of that limb's end face.
 * Returns 0, MT_ERR_RANGE (target_vertices outside 250 .. 2,000,000) or
 * MT_ERR_NOMEM; on failure *out is empty. */
typedef enum mesh_figure_limb {
    MESH_FIGURE_HEAD,
    MESH_FIGURE_ARM_NEG_X,
    MESH_FIGURE_ARM_POS_X,
    MESH_FIGURE_LEG_NEG_X,
    MESH_FIGURE_LEG_POS_X,
    MESH_FIGURE_LIMBS
} mesh_figure_limb_t;

#define MESH_FIGURE_MIN_VERTICES 250u
#define MESH_FIGURE_MAX_VERTICES 2000000u

int mesh_generate_figure(uint32_t target_vertices, mesh_t *out, uint32_t tips[MESH_FIGURE_LIMBS]);

/* One 1-to-4 midpoint subdivision of `in` (each triangle split at its edge
 * midpoints, the shape unchanged): the input's vertices first, in order,
 * then one vertex per edge; a closed manifold stays closed and consistently
 * oriented. For benchmarks at sizes no shared file has (a 43k-vertex
 * armadillo becomes 173k). Returns 0, MT_ERR_INVALID (NULL), MT_ERR_LIMIT
 * or MT_ERR_NOMEM; on failure *out is empty. */
int mesh_subdivide_midpoint(const mesh_t *in, mesh_t *out);

#endif
