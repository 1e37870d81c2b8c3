/* On-disk cache of partitions (thesis §4.1: "stored in a file"): keyed by mesh content + algorithm version, atomic, validated. */
#ifndef MT_MESH_PARTITION_CACHE_H
#define MT_MESH_PARTITION_CACHE_H

#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"
#include "mesh/partition_edit.h"

#include <stddef.h>
#include <stdint.h>

/* Bump whenever anything that changes the parts of a method changes: for the
 * thesis method geodesics, curvature, normalisation, node building, merge
 * rules; for the salient method any of its stages or defaults. A file written
 * by another version is stale and recomputed. */
#define PARTITION_ALGORITHM_VERSION 1u /* the thesis method (segment_method_t 1) */
#define PARTITION_SALIENT_VERSION 3u   /* the salient method (segment_method_t 0) */

/* Results per file: k = 5..9, then the automatic level. */
#define PARTITION_CACHE_RESULTS (PARTITION_K_COUNT + 1)

/* 64-bit content key of a mesh for the cache: FNV-1a over the counts, the
 * method and its algorithm version, `params` (anything else the result depends
 * on, e.g. the geodesic method), the position bytes and the face indices, so a
 * file of one method or version is never taken for another's. Pure. */
uint64_t partition_cache_key(const mesh_t *m, uint32_t method, uint32_t version, uint64_t params);

/* The cache file for `key`: $XDG_CACHE_HOME/morphtable/partition-<key>.bin, or
 * $HOME/.cache/morphtable/... when XDG_CACHE_HOME is unset or not absolute
 * (XDG Base Directory spec). `dir` overrides the folder when not NULL. Returns
 * 0 or MT_ERR_RANGE (path too long) / MT_ERR_NOENT (no usable home). */
int partition_cache_path(char *buf, size_t len, const char *dir, uint64_t key);

/* Reads the results (k = 5..9 in out[0..4], the automatic level in out[5]) and
 * the model's part edits. The file must have the right magic, format, method
 * and algorithm version, key and welded vertex count, consistent sizes, part
 * ids in range, valid edits (partition_edit_validate) and an intact checksum;
 * anything else is MT_ERR_FORMAT (corrupt) or MT_ERR_STALE (another key,
 * method or version) with `d` saying which, and the caller recomputes. Missing
 * file: MT_ERR_NOENT. On failure out[] and *edits are zeroed. edits may be NULL
 * (they are then checked and dropped). */
int partition_cache_load(const char *path, uint64_t key, uint32_t method, uint32_t version, uint32_t welded_count,
                         partition_result_t out[PARTITION_CACHE_RESULTS], partition_edits_t *edits, mt_diag_t *d);

/* Writes the results and the edits (NULL: none) atomically (temp file in the
 * same folder, fsync, rename), creating the folder if needed. A failure leaves
 * no partial file and the old one in place. */
int partition_cache_save(const char *path, uint64_t key, uint32_t method, uint32_t version, uint32_t welded_count,
                         const partition_result_t r[PARTITION_CACHE_RESULTS], const partition_edits_t *edits,
                         mt_diag_t *d);

#endif
