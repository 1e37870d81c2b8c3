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

#endif
