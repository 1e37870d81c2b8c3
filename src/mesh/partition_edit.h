/* Editing parts by hand: split a part along the most concave cut across a stroke, merge two parts, an edit list. */
#ifndef MT_MESH_PARTITION_EDIT_H
#define MT_MESH_PARTITION_EDIT_H

#include "core/error.h"
#include "mesh/curvature.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"

#include <stdint.h>

/*
 * A split is the cross-boundary brush of Zheng & Tai 2010: the user strokes
 * ACROSS the border they want, from inside the piece to cut off to inside the
 * piece to keep. Vertices of the part clearly nearer (geodesically) the
 * stroke's start go to one side, those clearly nearer its end to the other,
 * and the ones in between are decided by a minimum cut with the same
 * concavity-aware capacities as the automatic refinement (docs/segmentation.md),
 * so the border is the shortest, most concave line across the middle of the
 * stroke. A merge joins the
 * parts of two vertices. Edits name welded vertices, not part ids, so an edit
 * list replays on the same mesh whatever the numbering, and a cache file can
 * check it against the mesh it belongs to.
 */

#define PARTITION_EDIT_MAX_STROKE 64u   /* stroke points kept per split (resampled) */
#define PARTITION_EDIT_MAX_EDITS 1024u  /* per model: a cache file with more is corrupt */

typedef enum partition_edit_kind {
    PARTITION_EDIT_SPLIT = 1, /* v[0..count) = the stroke, start to end */
    PARTITION_EDIT_MERGE = 2, /* v[0], v[1]: a vertex in each of the two parts */
} partition_edit_kind_t;

typedef struct partition_edit {
    uint32_t kind;  /* partition_edit_kind_t */
    uint32_t k;     /* the level edited: PARTITION_K_AUTO or PARTITION_K_MIN..MAX */
    uint32_t count; /* vertices in v: 2..PARTITION_EDIT_MAX_STROKE (a merge: 2) */
    uint32_t v[PARTITION_EDIT_MAX_STROKE]; /* welded vertex ids */
} partition_edit_t;

/* A model's edits in the order they were made. Zero-initialise; free with
 * partition_edits_free. */
typedef struct partition_edits {
    uint32_t count, cap;
    partition_edit_t *e;
} partition_edits_t;

void partition_edits_free(partition_edits_t *l);
/* Appends a copy of *e. Returns 0, MT_ERR_LIMIT (PARTITION_EDIT_MAX_EDITS
 * reached) or MT_ERR_NOMEM. */
int partition_edits_push(partition_edits_t *l, const partition_edit_t *e);
/* Drops the edits of level k (PARTITION_EDIT_ALL_K: every level). */
#define PARTITION_EDIT_ALL_K UINT32_MAX
void partition_edits_clear(partition_edits_t *l, uint32_t k);
/* Checks one edit against a mesh of `welded_count` vertices: a known kind, a
 * level in range, a count in range (2 for a merge) and every vertex < welded_count.
 * Returns 0 or MT_ERR_FORMAT with `d` naming the field. */
int partition_edit_validate(const partition_edit_t *e, uint32_t welded_count, mt_diag_t *d);

/* What an editor needs of a mesh, prepared once (edge lengths, dual lengths,
 * concavity): then every edit costs one band cut. Immutable after creation, so
 * it may be shared between threads. */
typedef struct partition_editor partition_editor_t;

/* curv: the curvature of `positions` (normals and vertex areas). Returns 0,
 * MT_ERR_INVALID or MT_ERR_NOMEM; *out is NULL on failure. */
int partition_editor_create(const mesh_topology_t *t, const float *positions, const curvature_t *curv,
                            partition_editor_t **out);
void partition_editor_destroy(partition_editor_t **e);

/* Splits the part under the stroke (welded vertices, start to end, n >= 2; the
 * part of the first vertex) in place: r keeps its layout (parts renumbered by
 * lowest vertex, adjacency, curvature, area). A stroke whose ends lie in
 * different parts, or that cannot divide the part (ends too close, one side
 * empty), leaves r unchanged and returns MT_ERR_EMPTY with `d` saying why.
 * Returns 0, MT_ERR_INVALID (bad vertex id, r of another mesh), MT_ERR_EMPTY or
 * MT_ERR_NOMEM (r unchanged). */
int partition_editor_split(const partition_editor_t *e, partition_result_t *r, const uint32_t *stroke, uint32_t n,
                           mt_diag_t *d);

/* Merges the parts of welded vertices a and b in place. Same part, or a vertex
 * in no part: MT_ERR_EMPTY, r unchanged. Parts need not touch (a person may want
 * two ears to move together). Returns 0, MT_ERR_INVALID, MT_ERR_EMPTY or MT_ERR_NOMEM. */
int partition_editor_merge(const partition_editor_t *e, partition_result_t *r, uint32_t a, uint32_t b,
                           mt_diag_t *d);

/* Applies, in order, the edits of `edits` whose level is `k` to a copy of
 * `base`: *out = base + edits. An edit that does nothing (MT_ERR_EMPTY) is
 * skipped; `applied` (may be NULL) counts the others. Returns 0,
 * MT_ERR_INVALID or MT_ERR_NOMEM (*out zeroed). */
int partition_editor_apply(const partition_editor_t *e, const partition_result_t *base,
                           const partition_edits_t *edits, uint32_t k, partition_result_t *out, uint32_t *applied);

#endif
