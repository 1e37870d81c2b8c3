/* Triangle order for a vertex cache (Tipsify): fewer vertex shader runs for the same triangles. */
#ifndef MT_MESH_VCACHE_H
#define MT_MESH_VCACHE_H

#include <stdint.h>

/* A drawing order of the nf triangles `faces` (nf×3, indices < nv) for a
 * post-transform vertex cache of about `cache_size` vertices: Tipsify
 * (Sander, Nehab & Barczak, "Fast Triangle Reordering for Vertex Locality
 * and Reduced Overdraw", SIGGRAPH 2007), which fans around one vertex at a
 * time and moves on to the neighbour whose triangles are still in the
 * cache. A GPU or lavapipe shades a vertex again whenever it fell out of the
 * cache since its last use; scanned meshes come in orders that make each
 * vertex run 4–5 times (armadillo), this order about 1.3 times.
 *
 * Writes `order` (nf face indices, each once). Linear time; allocates its
 * scratch. Returns 0, MT_ERR_INVALID (an index >= nv, NULL arrays or a zero
 * cache) or MT_ERR_NOMEM (order untouched). Thread-safe. */
int mesh_vcache_order(const uint32_t *faces, uint32_t nf, uint32_t nv, uint32_t cache_size, uint32_t *order);

/* Misses of a FIFO cache of `cache_size` vertices drawing `faces` in order,
 * per triangle (0.5 is the best a large regular mesh can reach, 3 the
 * worst): how good an order is. */
double mesh_vcache_miss_ratio(const uint32_t *faces, uint32_t nf, uint32_t nv, uint32_t cache_size);

#endif
