/* Salient-part segmentation pipeline (Antini et al. 2005, thesis §3.2.2): geodesics → curvature → parts for every k, cached. */
#ifndef MT_MESH_SEGMENT_H
#define MT_MESH_SEGMENT_H

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"
#include "mesh/partition_cache.h"
#include "mesh/partition_edit.h"
#include "mesh/partition_salient.h"

#include <stdbool.h>

/* Which partitioner. The default goes beyond the thesis (docs/segmentation.md);
 * the thesis' own method (Antini et al. 2005, DESIGN §2) stays available and
 * reproduces its results bit for bit. */
typedef enum segment_method {
    SEGMENT_SALIENT = 0, /* concavity-aware patches, minima-rule merging, auto k, graph-cut borders */
    SEGMENT_THESIS,      /* geodesic-sum intervals + Taubin curvature merge rules (thesis §3.2.2) */
    SEGMENT_METHOD_COUNT
} segment_method_t;

/* The parts a finger grabs with, in the app (src/systems/parts.c) and in
 * `morphtable deform`, so that the command reproduces the app's ROIs: the
 * salient method, whose part borders keep short, thick protrusions (Spot's
 * legs, docs/segmentation.md "Why convex edges cost their length") apart from
 * the body; tests/test_segment.c checks Spot's legs and head, and
 * test_interaction.c, test_record.c, test_solver_mods.c and test_posing.c
 * grab them. The thesis method stays selectable (`partition --method`). */
#define SEGMENT_GRAB_METHOD SEGMENT_SALIENT

/* "salient" / "thesis"; NULL for a value out of range. */
const char *segment_method_name(segment_method_t m);
/* Parses a method name; returns 0 or MT_ERR_INVALID. */
int segment_method_parse(const char *name, segment_method_t *out);

/* Zero-initialise: every zero means "default". */
typedef struct segment_desc {
    segment_method_t method;
    geodesic_desc_t geodesic;  /* method, sources, threads, cancel (also stops the later stages);
                                * its progress is superseded by `progress` below when that is set */
    /* Optional: called from the calling thread with the stage running and the
     * fraction of the whole pipeline done (0..1, non-decreasing). */
    void (*progress)(void *user, const char *stage, double fraction);
    void *user;
    bool no_cache;             /* true: neither read nor write the cache */
    const char *cache_dir;     /* NULL: the XDG cache folder (partition_cache_path) */
} segment_desc_t;

/* The parts of one mesh for every k = PARTITION_K_MIN..PARTITION_K_MAX. Part ids
 * are per welded vertex in `results`; use segment_part_of_input_vertex for
 * the file's vertex order. */
typedef struct segmentation {
    segment_method_t method;
    uint32_t welded_count;
    partition_result_t results[PARTITION_K_COUNT];
    /* The automatic choice (salient method: its own level, any part count;
     * thesis method: a copy of k = PARTITION_K_DEFAULT). Its .k is PARTITION_K_AUTO. */
    partition_result_t auto_result;
    geodesic_info_t geodesic;      /* zero when read from the cache */
    salient_info_t salient;        /* salient method's stage timings; zero when read from the cache */
    double seconds_geodesic, seconds_curvature, seconds_merge, seconds_total;
    bool from_cache;
    char cache_note[640];          /* why the cache was not used, when it wasn't ("" otherwise) */
    /* Part edits (issue 14): the model's edit list, oldest first, saved with
     * its cache entry; per level with edits, base + edits (part_of_vertex NULL
     * otherwise; slots 0..4 = k 5..9, 5 = auto). */
    partition_edits_t edits;
    partition_result_t edited[PARTITION_CACHE_RESULTS];
    partition_editor_t *editor;    /* made at the first edit (or when a cache has edits) */
    uint64_t cache_key;
    char cache_path[4096];         /* "" when the cache is off or has no folder */
} segmentation_t;

/* Runs the pipeline on `m` with topology `t` (of m). Reads the cache first
 * (a missing, stale or corrupt file is recomputed, and the reason kept in
 * cache_note) and writes it afterwards (a failed write is a note, not an
 * error). Returns 0, MT_ERR_NOMEM, MT_ERR_CANCELED or MT_ERR_INVALID with `d`
 * set; on failure *out is zeroed. Thread-safe for distinct outputs (the job
 * thread runs it on an immutable mesh). */
int segment_mesh(const mesh_t *m, const mesh_topology_t *t, const segment_desc_t *desc,
                 segmentation_t *out, mt_diag_t *d);
void segmentation_free(segmentation_t *s);

/* The result for one k: PARTITION_K_AUTO or 5..9 (NULL otherwise), with the
 * model's edits of that level applied. */
const partition_result_t *segment_result(const segmentation_t *s, uint32_t k);
/* The same without the edits (what the method computed). */
const partition_result_t *segment_base_result(const segmentation_t *s, uint32_t k);

/* Applies one part edit (split or merge, for level e->k) to the current parts
 * of that level, records it and rewrites the cache file with it, so it
 * survives a restart. m, t: the mesh and topology the segmentation was made
 * from. Returns 0; MT_ERR_EMPTY when the edit changes nothing (d says why;
 * nothing recorded); MT_ERR_INVALID (bad edit, another mesh); MT_ERR_LIMIT;
 * MT_ERR_NOMEM. A failed save is a cache_note, not an error. Not thread-safe
 * for one segmentation. */
int segment_edit(segmentation_t *s, const mesh_t *m, const mesh_topology_t *t, const partition_edit_t *e,
                 mt_diag_t *d);
/* Makes the editor now (curvature, edge lengths, concavity: at 20k vertices
 * about as long as a split), so that the first segment_edit costs one cut:
 * the app calls it on the job thread after segment_mesh. m, t: as for
 * segment_edit. Returns 0, MT_ERR_INVALID or MT_ERR_NOMEM. Not thread-safe
 * for one segmentation. */
int segment_prepare_edits(segmentation_t *s, const mesh_t *m, const mesh_topology_t *t);
/* Drops the edits of level k (PARTITION_EDIT_ALL_K: all) and saves. Returns 0,
 * MT_ERR_INVALID or MT_ERR_IO (not saved; the edits are dropped in memory). */
int segment_reset_edits(segmentation_t *s, uint32_t k, mt_diag_t *d);

/* Maps the welded part ids of `r` to the input vertex order: out[i] =
 * r->part_of_vertex[t->weld[i]] for each of t->vertex_count vertices. */
void segment_part_of_input_vertex(const mesh_topology_t *t, const partition_result_t *r, uint32_t *out);

/* Colours for parts such that parts sharing an edge get different colours
 * where the palette allows: greedy colouring in part order over the part
 * adjacency, from a fixed palette of distinct, well-lit colours (sRGB in
 * [0,1]). rgb_out: 3×r->part_count floats. Deterministic. */
void segment_part_colors(const partition_result_t *r, float *rgb_out);

#endif
