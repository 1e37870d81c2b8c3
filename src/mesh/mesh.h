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

/* ---- appearance ------------------------------------------------------------
 * How a mesh looks as authored: texture coordinates, vertex colours,
 * materials and their images. All of it is optional (NULL / 0 when the file
 * has none) and only the loaders, the renderer and the exporter read it: the
 * geometry code (topology, partitioning, the solvers) never looks here. */

/* Limits that keep a hostile file from asking for unbounded memory; the
 * loaders refuse more with one clean error. */
#define MESH_MAX_MATERIALS 4096u
#define MESH_MAX_IMAGES 1024u
#define MESH_IMAGE_MAX_SIDE 16384u             /* pixels per side */
#define MESH_IMAGE_MAX_PIXELS (1u << 26)       /* one image: 64 Mpx (8192×8192) */
#define MESH_IMAGES_MAX_PIXELS (1ull << 28)    /* all images of a mesh: 256 Mpx (1 GiB of RGBA) */

typedef enum mesh_alpha_mode {
    MESH_ALPHA_OPAQUE = 0, /* alpha ignored (glTF OPAQUE) */
    MESH_ALPHA_MASK,       /* alpha < alpha_cutoff is cut away, the rest opaque */
    MESH_ALPHA_BLEND,      /* alpha blended "over" what is behind */
} mesh_alpha_mode_t;

typedef enum mesh_wrap {
    MESH_WRAP_REPEAT = 0,
    MESH_WRAP_CLAMP,
    MESH_WRAP_MIRROR,
} mesh_wrap_t;

/* One material: the base colour of glTF's metallic-roughness model (the
 * factor × the texture × the vertex colour), which is what morphtable draws.
 * Zero-initialised fields are not the defaults: use mesh_material_default. */
typedef struct mesh_material {
    char name[64];
    float base_color[4];  /* linear RGBA factor (glTF baseColorFactor; OBJ Kd and d) */
    int32_t image;        /* base colour texture: index into images, -1 for none */
    uint8_t wrap_s, wrap_t; /* mesh_wrap_t of the texture's sampler */
    bool nearest;         /* magnification without filtering (glTF magFilter NEAREST) */
    bool no_mipmaps;      /* minification from the full image only (glTF minFilter NEAREST/LINEAR) */
    uint8_t alpha_mode;   /* mesh_alpha_mode_t */
    float alpha_cutoff;   /* MASK: fragments with alpha below it are discarded (glTF: 0.5) */
    bool unlit;           /* KHR_materials_unlit: the base colour as it is, no lighting */
    bool double_sided;    /* false: back faces are not drawn (glTF doubleSided false) */
    float metallic, roughness; /* not drawn (morphtable lights every surface alike), kept for export */
} mesh_material_t;

/* A decoded image. `rgba` is what is drawn; `encoded` (the file's PNG or JPEG
 * bytes, NULL for an image made in memory) is kept so that an export carries
 * the image exactly as authored. */
typedef struct mesh_image {
    char name[64];
    uint32_t width, height;
    uint8_t *rgba;        /* width×height×4: sRGB-encoded colour, straight alpha, rows top to bottom (owned) */
    uint8_t *encoded;     /* owned, may be NULL */
    size_t encoded_size;
    char mime[16];        /* "image/png" or "image/jpeg" (with `encoded`) */
} mesh_image_t;

typedef struct mesh_appearance {
    /* Texture coordinates, face-varying so that UV seams stay seams without
     * splitting the mesh's vertices: corner c of face f uses
     * uv[2 * face_uv[3f + c]]. u grows to the right, v downwards: (0,0) is the
     * top-left of the image (glTF's convention; OBJ and PLY are flipped on load). */
    float *uv;               /* uv_count×2 (owned) */
    uint32_t uv_count;
    uint32_t *face_uv;       /* face_count×3 indices < uv_count, NULL without texture coordinates */
    float *color;            /* vertex_count×4 linear RGBA in [0,1] (owned), NULL: white */
    float *normal;           /* vertex_count×3 authored unit normals (owned), NULL: none. Used
                              * only to tell a smooth UV seam from a hard edge (mesh_split_build) */
    uint32_t *face_material; /* face_count indices < material_count, NULL: all faces use material 0 */
    mesh_material_t *materials; /* owned; 0 materials: the default (white, opaque) */
    uint32_t material_count;
    mesh_image_t *images;    /* owned */
    uint32_t image_count;
    char warning[256];       /* the first non-fatal problem (e.g. a texture file that is missing), "" if none */
} mesh_appearance_t;

/* The default material: white, opaque, lit, no texture, double-sided. */
mesh_material_t mesh_material_default(void);
/* Whether the mesh carries anything beyond positions (texture, colours, a non-white material). */

/* A mesh as loaded: vertex order and count exactly as in the file (for formats
 * that index vertices), so a vertex index means the same thing everywhere. */
typedef struct mesh {
    uint32_t vertex_count;
    uint32_t face_count;
    float *positions; /* vertex_count×3, owned (malloc) */
    uint32_t *faces;  /* face_count×3, owned (malloc); every index < vertex_count */
    mesh_appearance_t look; /* optional appearance, owned (see above) */
    bool y_up_by_format;    /* the format fixes +Y as up (glTF): an --up choice does not apply */
} mesh_t;

/* Whether the mesh carries anything beyond positions: texture coordinates
 * with a textured material, vertex colours, or a material that is not plain
 * white and opaque. */
bool mesh_has_appearance(const mesh_t *m);

/* Which axis of a file points up. morphtable's world is +Y up (glTF's
 * convention, and the turntable's axis); a Z-up scan or CAD file is stood
 * up by the rotation mesh_up_rotation gives. */
typedef enum mesh_up {
    MESH_UP_POS_Y = 0, /* the default */
    MESH_UP_NEG_Y,
    MESH_UP_POS_X,
    MESH_UP_NEG_X,
    MESH_UP_POS_Z,
    MESH_UP_NEG_Z,
    MESH_UP_COUNT
} mesh_up_t;

/* "x", "+x", "-x", "y", ... "-z" (case-insensitive). Returns 0 or MT_ERR_INVALID. */
int mesh_up_parse(const char *s, mesh_up_t *out);
/* "+y", "-y", "+x", "-x", "+z", "-z"; "?" out of range. */
const char *mesh_up_name(mesh_up_t up);
/* The proper rotation (column-major 3×3, a signed permutation) that turns
 * `up` into +Y. +Z goes up by (x, y, z) -> (x, z, -y), the conversion
 * Blender's glTF exporter makes, so a Z-up file's front (-Y) faces +Z,
 * glTF's front; ±X by a quarter turn about Z, -Y by a half turn about X.
 * The quaternion (x, y, z, w) of the same rotation in q. */
void mesh_up_rotation(mesh_up_t up, float r[9], float q[4]);

/* Allocates positions and faces for the given counts (contents uninitialised).
 * Returns 0, MT_ERR_LIMIT or MT_ERR_NOMEM; on failure *m is left empty. */
int mesh_alloc(mesh_t *m, uint32_t vertex_count, uint32_t face_count);
/* Frees the arrays (the appearance too) and zeroes *m; safe on a zeroed or already freed mesh. */
void mesh_free(mesh_t *m);
/* Frees the appearance only and zeroes m->look. */
void mesh_appearance_free(mesh_appearance_t *a);
/* Deep copy, appearance included. Returns 0 or MT_ERR_NOMEM (*dst left empty). */
int mesh_copy(mesh_t *dst, const mesh_t *src);

/* Checks the invariants a loader must guarantee: counts within limits, every
 * index in range, every position finite; for the appearance: uv indices in
 * range and finite, colours in [0,1], material and image indices in range,
 * image sizes within the limits. Returns 0 or MT_ERR_FORMAT with `why`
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

/* Closed, every edge's two faces consistently oriented (they run along it in
 * opposite directions) and a positive enclosed volume for `positions` (the
 * faces point outwards): no back face can then be seen from outside, so a
 * renderer may cull them. */
bool mesh_topology_outward_closed(const mesh_topology_t *t, const float *positions);

#endif
