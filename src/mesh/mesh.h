/* Triangle mesh data (flat arrays) and its topology (CSR adjacency, edges, components). */
#ifndef MT_MESH_MESH_H
#define MT_MESH_MESH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Conventions (written once, here): right-handed coordinates; positions are
 * "n×3" flat float arrays (x0,y0,z0,x1,...); triangles are "m×3" uint32 vertex
 * indices, counter-clockwise seen from outside. Nothing in src/mesh knows the
 * ECS, Vulkan or any file format library: functions take arrays, return arrays. */

#define MESH_NONE UINT32_MAX

/* Hard limits that keep index arithmetic (3*n, CSR offsets) inside uint32 and
 * stop a corrupt header from asking for gigabytes. */
#define MESH_MAX_VERTICES (1u << 26) /* 67M */
#define MESH_MAX_FACES (1u << 27)    /* 134M */

/* A mesh as loaded: vertex order and count exactly as in the file (for formats
 * that index vertices), so a vertex index means the same thing everywhere. */
typedef struct mesh {
    uint32_t vertex_count;
    uint32_t face_count;
    float *positions; /* vertex_count×3, owned (malloc) */
    uint32_t *faces;  /* face_count×3, owned (malloc); every index < vertex_count */
} mesh_t;

/* Allocates positions and faces for the given counts (contents uninitialised).
 * Returns 0, MT_ERR_LIMIT or MT_ERR_NOMEM; on failure *m is left empty. */
int mesh_alloc(mesh_t *m, uint32_t vertex_count, uint32_t face_count);
/* Frees the arrays and zeroes *m; safe on a zeroed or already freed mesh. */
void mesh_free(mesh_t *m);
/* Deep copy. */
int mesh_copy(mesh_t *dst, const mesh_t *src);

/* Checks the invariants a loader must guarantee: counts within limits, every
 * index in range, every position finite. Returns 0 or MT_ERR_FORMAT with `why`
 * (may be NULL, else >= 128 bytes) saying which face or vertex is wrong. */
int mesh_validate(const mesh_t *m, char *why, size_t why_len);

/* Axis-aligned bounding box; an empty mesh gives min = max = 0. */
void mesh_bbox(const float *positions, uint32_t n, float min[3], float max[3]);
/* Length of the bounding-box diagonal. */
double mesh_bbox_diagonal(const float *positions, uint32_t n);

/* Signed enclosed volume (1/6) Σ v_i · (v_j × v_k) over all triangles, in
 * double precision. Meaningful for closed meshes; positive when outward-facing. */
double mesh_signed_volume(const float *positions, const uint32_t *faces, uint32_t face_count);

/* Topology of the welded mesh. Vertices with bit-identical positions are welded
 * into one topological vertex (so seams, UV splits and STL soups connect);
 * all adjacency below is over welded ids. Built once, read-only afterwards,
 * so it may be shared between threads. */
typedef struct mesh_topology {
    uint32_t vertex_count;     /* input vertex count */
    uint32_t welded_count;     /* topological vertices */
    uint32_t face_count;
    uint32_t *weld;            /* vertex_count: input vertex -> welded id */
    uint32_t *welded_rep;      /* welded_count: smallest input vertex of each welded id */
    uint32_t *faces;           /* face_count×3 in welded ids */

    /* CSR vertex -> neighbouring vertices (sorted, unique, no self). */
    uint32_t *vv_offset;       /* welded_count+1 */
    uint32_t *vv;              /* vv_offset[welded_count] */
    /* CSR vertex -> incident faces (ascending). */
    uint32_t *vf_offset;       /* welded_count+1 */
    uint32_t *vf;
    /* Face -> face across edge e (e = edge from corner e to corner e+1 mod 3);
     * MESH_NONE when the edge is a boundary or non-manifold edge. */
    uint32_t *ff;              /* face_count×3 */

    uint32_t edge_count;           /* unique undirected edges */
    uint32_t boundary_edge_count;  /* edges with exactly one incident face */
    uint32_t nonmanifold_edge_count; /* edges with three or more incident faces */
    uint32_t degenerate_face_count;  /* faces with a repeated welded vertex: kept in faces,
                                      * vf and component, but they add no edges (not to vv,
                                      * the edge counts or ff; their ff entries are MESH_NONE) */

    uint32_t component_count;  /* vertex-connected components of the faces (isolated vertices excluded) */
    uint32_t *component;       /* welded_count: component id, MESH_NONE for unreferenced vertices */
    uint32_t unreferenced_count; /* welded vertices used by no face */
} mesh_topology_t;

/* Builds the topology of `m` into `*t` (overwritten, not freed first). Returns 0,
 * MT_ERR_NOMEM, MT_ERR_LIMIT (counts over the limits) or MT_ERR_INVALID (NULL
 * argument or a face index out of range: run mesh_validate first); on failure
 * *t is left zeroed. O(n + m); thread-safe (no shared state). */
int mesh_topology_build(const mesh_t *m, mesh_topology_t *t);
/* Frees the arrays and zeroes *t; safe on NULL, a zeroed or an already freed topology. */
void mesh_topology_free(mesh_topology_t *t);

/* Closed: no boundary edges and no non-manifold edges. A topology without any
 * edge (no faces, or only degenerate ones) is not closed. */
bool mesh_topology_closed(const mesh_topology_t *t);

#endif
