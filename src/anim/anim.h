/* Recorded performances: the frame store, keyframe reduction, node-transform decomposition and the glTF (.glb) export (DESIGN §6). */
#ifndef MT_ANIM_ANIM_H
#define MT_ANIM_ANIM_H

#include "core/error.h"
#include "mesh/mesh.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Conventions: positions are "n×3" model-space floats (src/mesh/mesh.h);
 * matrices are column-major 4×4 floats (src/core/vmath.h); frame f of a
 * recording is shown at time f / fps seconds. Nothing here knows the ECS or
 * Vulkan: the app hands frames in through anim_store_push (its on_frame hook).
 * Thread-safety: every function is safe on distinct objects; one object is
 * used by one thread at a time. */

/* Progress of a long operation, fraction in [0, 1], non-decreasing. */
typedef void (*anim_progress_fn)(void *user, double fraction);

/* ---------------------------------------------------------------------------
 * Frame store
 *
 * What the app showed, frame by frame, stored losslessly but compactly:
 *  - each frame keeps its model matrix (64 bytes) and the id of its pose;
 *  - a pose is sparse against the rest mesh: the ascending list of vertices
 *    whose shown position differs from rest (float !=) and their positions,
 *    bit-exact (12 bytes a vertex);
 *  - a frame whose positions are bit-identical to the previous frame's gets
 *    the previous pose id (no new data: holds, and every frame of a pure
 *    widget rotation, cost nothing);
 *  - a pose whose moving-vertex list equals the previous pose's shares that
 *    list (a drag keeps its ROI, so only the 12 bytes of positions per moving
 *    vertex are new).
 * A 10 s, 60 Hz recording of a 20k-vertex mesh where a third of the vertices
 * move (`morphtable bench export`) holds 35 MB instead of 144 MB dense; the worst
 * case (every vertex moves every frame) is the dense size plus 4 B a vertex
 * for one shared index list. Growth is amortised (capacity doubling). */

typedef struct anim_store anim_store_t;

/* A read-only view of one pose: `count` vertices (ascending `index`) and
 * their shown positions `position` (count×3). Valid until the next push. */
typedef struct anim_pose {
    uint32_t count;
    const uint32_t *index;
    const float *position;
} anim_pose_t;

/* Creates an empty store over the rest positions (nv×3, copied). Returns 0,
 * MT_ERR_INVALID (NULL, nv == 0), MT_ERR_RANGE (a non-finite rest position)
 * or MT_ERR_NOMEM. */
int anim_store_create(const float *rest, uint32_t nv, anim_store_t **out, mt_diag_t *d);
/* NULL-safe; sets *s = NULL. */
void anim_store_destroy(anim_store_t **s);

/* Appends one frame: the shown positions (nv×3, model space) and the model
 * matrix. Returns 0, MT_ERR_RANGE (a non-finite value, `d` names the vertex),
 * MT_ERR_LIMIT (more than ANIM_MAX_FRAMES frames) or MT_ERR_NOMEM. */
#define ANIM_MAX_FRAMES (1u << 24)
int anim_store_push(anim_store_t *s, const float *positions, const float model[16], mt_diag_t *d);

uint32_t anim_store_frame_count(const anim_store_t *s);
uint32_t anim_store_vertex_count(const anim_store_t *s);
const float *anim_store_rest(const anim_store_t *s);
/* The pose id of frame f (< frame count); equal ids mean bit-identical
 * positions. Ids count up from 0 in recording order. */
uint32_t anim_store_pose_id(const anim_store_t *s, uint32_t frame);
anim_pose_t anim_store_pose(const anim_store_t *s, uint32_t pose_id);
const float *anim_store_model(const anim_store_t *s, uint32_t frame);
/* Writes the dense positions (nv×3) of frame f into `out`. */
void anim_store_positions(const anim_store_t *s, uint32_t frame, float *out);
/* Bounding box of every position ever stored (rest included). */
void anim_store_bbox(const anim_store_t *s, float min[3], float max[3]);
/* Bytes the store holds (all allocations), and the count of distinct
 * vertices that moved in any frame. */
size_t anim_store_bytes(const anim_store_t *s);
uint32_t anim_store_moving_vertices(const anim_store_t *s);

/* ---------------------------------------------------------------------------
 * Node transform: the model matrix is a similarity, M = T · R · s (rotation,
 * uniform scale, translation), which is exactly glTF's node TRS. */

typedef struct anim_trs {
    float t[3];
    float r[4]; /* unit quaternion x, y, z, w (glTF order) */
    float s;    /* uniform scale; negative when the matrix mirrors (det < 0) */
} anim_trs_t;

/* Decomposes M (column-major). Scale = cbrt(det) (sign kept), rotation = the
 * nearest rotation of A/s taken as a quaternion (Shepperd's method,
 * normalised). A matrix that is not a similarity (shear, non-uniform scale)
 * still gives the nearest TRS; the reduction's error check measures the gap. */
void anim_trs_from_matrix(const float m[16], anim_trs_t *out);
void anim_trs_to_matrix(const anim_trs_t *trs, double m[16]);
/* Interpolates as a glTF LINEAR sampler does: t and s linearly, r by slerp
 * along the shorter arc (glTF 2.0 §3.11.8.2). u in [0, 1]. */
void anim_trs_lerp(const anim_trs_t *a, const anim_trs_t *b, double u, anim_trs_t *out);

/* ---------------------------------------------------------------------------
 * Keyframe reduction
 *
 * Picks key frames (always the first and the last) so that blending
 * consecutive keys linearly in time reproduces every recorded frame within
 * `tolerance`:
 *  - poses: the largest distance of any vertex from its recorded position,
 *    model units;
 *  - node transform: the largest distance, over the corners of the stored
 *    bounding box, between the recorded matrix and the interpolated TRS
 *    (t, s linear, r slerp) applied to that corner, divided by the recorded
 *    scale (so it is in model units too; the error is affine, so the corners
 *    bound it over every vertex).
 * Greedy (Lowe-style) segment growth: from a key a, the next key is the
 * farthest frame b found by doubling the span (a+2, a+4, a+8, ...) until a
 * span fails, then bisecting between the last span that held and the first
 * that failed. A span [a, b] holds when every frame strictly inside is within
 * tolerance, so the result always meets the tolerance; it is not always the
 * fewest keys (the test "span holds" is not monotone in b in general), but
 * it costs O(F log F) span checks of O(moving vertices) each instead of
 * O(F²). Tolerance 0 keeps every frame that interpolation does not give
 * bit-exactly (in double precision: holds and exactly-linear runs collapse). */

typedef struct anim_keys {
    uint32_t *frame; /* key frames, ascending; frame[0] = 0, frame[count-1] = last */
    uint32_t count;
    double max_error; /* over every frame, in model units */
} anim_keys_t;

/* Returns 0, MT_ERR_EMPTY (no frames), MT_ERR_INVALID (tolerance < 0 or not
 * finite) or MT_ERR_NOMEM. `progress` may be NULL. */
int anim_reduce_poses(const anim_store_t *s, double tolerance, anim_keys_t *out, anim_progress_fn progress,
                      void *user);
int anim_reduce_transform(const anim_store_t *s, double tolerance, anim_keys_t *out, anim_progress_fn progress,
                          void *user);
void anim_keys_free(anim_keys_t *k);

/* The default tolerance: 1e-3 × the rest bounding-box diagonal. */
double anim_default_tolerance(const anim_store_t *s);

/* ---------------------------------------------------------------------------
 * glTF 2.0 binary export
 *
 * One node with one mesh: the rest positions, area-weighted normals, the
 * appearance (desc.look: texture coordinates, colours, one primitive per
 * material with its texture) and the triangles; one morph target per kept key
 * pose that is not the rest pose,
 * as a SPARSE accessor over the vertices that moved in it (displacement from
 * rest; no bufferView, so every other vertex is zero); an animation with a
 * LINEAR `weights` channel (at key i the weights are the one-hot of key i's
 * target, all zero for a rest key, so between keys the blend is exactly the
 * linear interpolation of the two key poses) and LINEAR translation /
 * rotation / scale channels on the node from their own reduction. Key poses
 * that share a pose id share a target. extras.targetNames names each target
 * after its first key frame. 4-byte alignment throughout, the JSON chunk
 * padded with spaces and BIN with zeros. The file is written atomically (no
 * partial .glb on any failure). */

typedef struct anim_export_desc {
    const float *rest;      /* nv×3: must equal the store's rest */
    uint32_t vertex_count;
    const uint32_t *faces;  /* face_count×3, indices < vertex_count */
    uint32_t face_count;
    const anim_store_t *frames;
    double tolerance;       /* model units; < 0: anim_default_tolerance (use ANIM_TOLERANCE_DEFAULT) */
    double fps;             /* 0: 60, the replay's fixed step */
    const char *generator;  /* asset.generator; NULL: "morphtable" */
    const char *name;       /* node and mesh name; NULL: "model" */
    /* The mesh's appearance (may be NULL): texture coordinates (TEXCOORD_0;
     * a vertex on a UV seam is written once per coordinate, and every copy
     * moves with it in the morph targets), vertex colours (COLOR_0), the
     * materials (one primitive each) and their images, embedded as they were
     * read (PNG or JPEG). Normals are those the app draws: smooth across a
     * seam whose authored normals agree. */
    const mesh_appearance_t *look;
    anim_progress_fn progress; /* may be NULL */
    void *progress_user;
} anim_export_desc_t;

#define ANIM_TOLERANCE_DEFAULT (-1.0)

typedef struct anim_export_stats {
    uint32_t frames;
    uint32_t keys;            /* pose keys (weights sampler input count) */
    uint32_t targets;         /* morph targets (keys less rest keys and shared poses) */
    uint32_t moving_vertices; /* distinct vertices displaced in any target */
    uint32_t sparse_entries;  /* sum of the sparse counts over the targets */
    uint32_t vertices;
    uint32_t transform_keys;
    uint64_t bytes;           /* the .glb */
    uint64_t dense_bytes;     /* the same file with dense targets (nv×12 B each) */
    double max_error;         /* pose error of the exported data, model units */
    double transform_max_error;
    double tolerance;         /* the one used */
    size_t store_bytes;       /* memory of the frame store */
} anim_export_stats_t;

/* Reduces and writes `path`. Returns 0, or MT_ERR_INVALID (bad desc, `d` names
 * the field), MT_ERR_EMPTY (no frames), MT_ERR_LIMIT (the file would pass
 * glb's 4 GiB: raise the tolerance), MT_ERR_NOMEM, MT_ERR_NOENT / MT_ERR_IO
 * (writing). `stats` may be NULL. */
int anim_export_glb(const char *path, const anim_export_desc_t *desc, anim_export_stats_t *stats,
                    mt_diag_t *d);

#endif
