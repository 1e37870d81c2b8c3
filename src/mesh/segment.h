/* Salient-part segmentation pipeline (Antini et al. 2005, thesis §3.2.2): geodesics → curvature → parts for every k, cached. */
#ifndef MT_MESH_SEGMENT_H
#define MT_MESH_SEGMENT_H

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"

#include <stdbool.h>

/* Zero-initialise: every zero means "default". */
typedef struct segment_desc {
    geodesic_desc_t geodesic;  /* method, sources, threads, progress, cancel */
    bool no_cache;             /* true: neither read nor write the cache */
    const char *cache_dir;     /* NULL: the XDG cache folder (partition_cache_path) */
} segment_desc_t;

/* The parts of one mesh for every k = PARTITION_K_MIN..PARTITION_K_MAX. Part ids
 * are per welded vertex in `results`; use segment_part_of_input_vertex for
 * the file's vertex order. */
typedef struct segmentation {
    uint32_t welded_count;
    partition_result_t results[PARTITION_K_COUNT];
    geodesic_info_t geodesic;      /* zero when read from the cache */
    double seconds_geodesic, seconds_curvature, seconds_merge, seconds_total;
    bool from_cache;
    char cache_note[640];          /* why the cache was not used, when it wasn't ("" otherwise) */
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

/* The result for one k (NULL when k is outside 5..9). */
const partition_result_t *segment_result(const segmentation_t *s, uint32_t k);

/* Maps the welded part ids of `r` to the input vertex order: out[i] =
 * r->part_of_vertex[t->weld[i]] for each of t->vertex_count vertices. */
void segment_part_of_input_vertex(const mesh_topology_t *t, const partition_result_t *r, uint32_t *out);

/* Colours for parts such that parts sharing an edge get different colours
 * where the palette allows: greedy colouring in part order over the part
 * adjacency, from a fixed palette of distinct, well-lit colours (sRGB in
 * [0,1]). rgb_out: 3×r->part_count floats. Deterministic. */
void segment_part_colors(const partition_result_t *r, float *rgb_out);

#endif
