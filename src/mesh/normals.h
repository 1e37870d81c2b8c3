/* Per-vertex normals of a triangle mesh (pure function over flat arrays). */
#ifndef MT_MESH_NORMALS_H
#define MT_MESH_NORMALS_H

#include <stdint.h>

/* Area-weighted vertex normals: each vertex gets the normalised sum of the
 * cross products (b−a)×(c−a) of its incident triangles, which is twice the
 * triangle area times its unit normal, so big triangles weigh more and
 * degenerate ones contribute nothing.
 *
 * `pos` is nv×3, `faces` nf×3 (counter-clockwise seen from outside, so the
 * normals point outwards), `normals_out` nv×3 (may not alias `pos`). A vertex
 * that no non-degenerate triangle touches gets (0,0,0). Faces with an index
 * >= nv are skipped rather than read out of bounds. Returns the number of
 * such zero-normal vertices. No allocation; thread-safe (no shared state). */
uint32_t mesh_vertex_normals(const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf,
                             float *normals_out);

#endif
