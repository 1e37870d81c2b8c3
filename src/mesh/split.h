/* Vertices as a GPU or glTF wants them (one texture coordinate each) and smoothing groups for their normals. */
#ifndef MT_MESH_SPLIT_H
#define MT_MESH_SPLIT_H

#include "mesh/mesh.h"

/* Split vertices: a mesh vertex whose corners use several texture
 * coordinates (an OBJ or PLY UV seam: mesh_appearance_t.face_uv is
 * face-varying) becomes one split vertex per coordinate, all with its
 * position. Split vertex i < vertex_count is mesh vertex i (with the
 * coordinate of its first corner), the extra copies follow in order of first
 * use; without texture coordinates the split is the identity. Positions,
 * colours and normals of a split vertex are those of its source, so a
 * deformed seam can neither crack nor stretch. */
typedef struct mesh_split {
    uint32_t count;   /* split vertices (>= the mesh's vertex_count) */
    uint32_t *source; /* count: the mesh vertex each one is */
    uint32_t *faces;  /* face_count×3 in split vertices, the mesh's face order */
    float *uv;        /* count×2, NULL when the mesh has no texture coordinates */
} mesh_split_t;

/* Returns 0, MT_ERR_LIMIT (more than MESH_MAX_VERTICES split vertices) or
 * MT_ERR_NOMEM; on failure *out is zeroed. Thread-safe. */
int mesh_split_build(const mesh_t *m, mesh_split_t *out);
void mesh_split_free(mesh_split_t *s);

/* Smoothing groups: the vertices whose normals are one. A vertex is its own
 * group, except that vertices on one welded position whose authored normals
 * agree (a glTF UV seam on a smooth surface, cos ≥ MESH_NORMAL_GROUP_COS)
 * share one, so the seam shades smoothly, while a hard edge (normals that
 * differ) stays hard. Without authored normals every vertex is its own group
 * (group id = vertex id). */
#define MESH_NORMAL_GROUP_COS 0.999f

typedef struct mesh_normal_groups {
    uint32_t vertex_count;
    uint32_t count;        /* groups */
    uint32_t *of_vertex;   /* vertex_count: the group of each mesh vertex */
    uint32_t *face_offset; /* count+1: CSR group -> incident faces */
    uint32_t *faces;       /* the faces using a vertex of each group, ascending, each once */
} mesh_normal_groups_t;

/* `t` is m's topology (mesh_topology_build). Returns 0 or MT_ERR_NOMEM. */
int mesh_normal_groups_build(const mesh_t *m, const mesh_topology_t *t, mesh_normal_groups_t *out);
/* The same from given groups: of_vertex (nv entries < count; NULL: each
 * vertex its own) over the faces (nf×3, < nv). Returns 0, MT_ERR_INVALID (an
 * entry out of range) or MT_ERR_NOMEM. */
int mesh_normal_groups_from(const uint32_t *of_vertex, uint32_t nv, uint32_t count, const uint32_t *faces, uint32_t nf,
                            mesh_normal_groups_t *out);
void mesh_normal_groups_free(mesh_normal_groups_t *g);

/* Area-weighted normals (as mesh_vertex_normals, the same sums in the same
 * order) of the groups listed in `which` (n of them; NULL: all count groups)
 * into normals (count×3, the other groups untouched), from positions nv×3
 * and the mesh's faces. A group no non-degenerate face touches gets (0,0,0).
 * No allocation; thread-safe. */
void mesh_normal_groups_eval(const mesh_normal_groups_t *g, const float *positions, const uint32_t *faces,
                             const uint32_t *which, uint32_t n, float *normals);

/* Normals of a deforming mesh, kept up to date from the vertices that moved
 * (the renderer's per-frame update): each face's cross product is cached,
 * and a moved vertex recomputes only its faces and the groups of their
 * corners. The sums are mesh_normal_groups_eval's, term by term in the same
 * order, so the normals are bit-identical to a full evaluation at the same
 * positions. Owns its arrays; `g` and `faces` are the caller's and must
 * outlive it. */
typedef struct mesh_normal_cache {
    uint32_t vertex_count, face_count, group_count;
    uint32_t *vf_offset, *vf;   /* CSR vertex -> incident faces */
    uint32_t *gf_offset, *gf;   /* CSR group -> its faces, one entry per corner in the group */
    float *cross;               /* face_count×3: (b−a)×(c−a) at the positions last seen */
    uint8_t *face_mark, *group_mark; /* scratch, zero between calls */
    uint32_t *face_list, *group_list;
} mesh_normal_cache_t;

/* Builds the cache over g (from `faces`, nf×3 < g->vertex_count) at `pos`
 * and writes every group's normal into normals (g->count×3). Returns 0 or
 * MT_ERR_NOMEM (*c zeroed). */
int mesh_normal_cache_build(const mesh_normal_groups_t *g, const uint32_t *faces, uint32_t nf, const float *pos,
                            mesh_normal_cache_t *c, float *normals);
/* The vertices in `moved` (n, distinct, < vertex_count) are at new `pos`:
 * recomputes the normals of every group they change (the moved vertices'
 * own groups and the groups of every face around them) into normals.
 * Returns how many, with *changed (if not NULL) listing them (valid until the
 * next call). No allocation; O(the moved vertices' neighbourhood). */
uint32_t mesh_normal_cache_update(mesh_normal_cache_t *c, const mesh_normal_groups_t *g, const uint32_t *faces,
                                  const float *pos, const uint32_t *moved, uint32_t n, float *normals,
                                  const uint32_t **changed);
void mesh_normal_cache_free(mesh_normal_cache_t *c);

#endif
