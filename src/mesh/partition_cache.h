/* On-disk cache of partitions (thesis §4.1: "stored in a file"): keyed by mesh content + algorithm version, atomic, validated. */
#ifndef MT_MESH_PARTITION_CACHE_H
#define MT_MESH_PARTITION_CACHE_H

#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"

#include <stddef.h>
#include <stdint.h>

/* Bump whenever anything that changes the parts changes: geodesics, curvature,
 * normalisation, node building, merge rules, the cache layout. A file written
 * by another version is stale and recomputed. */
#define PARTITION_ALGORITHM_VERSION 1u

/* 64-bit content key of a mesh for the cache: FNV-1a over the counts, the
 * position bytes, the face indices, PARTITION_ALGORITHM_VERSION and `params`
 * (anything else the result depends on, e.g. the geodesic method). Pure. */
uint64_t partition_cache_key(const mesh_t *m, uint64_t params);

/* The cache file for `key`: $XDG_CACHE_HOME/morphtable/partition-<key>.bin, or
 * $HOME/.cache/morphtable/... when XDG_CACHE_HOME is unset or not absolute
 * (XDG Base Directory spec). `dir` overrides the folder when not NULL. Returns
 * 0 or MT_ERR_RANGE (path too long) / MT_ERR_NOENT (no usable home). */
int partition_cache_path(char *buf, size_t len, const char *dir, uint64_t key);

/* Reads all five k. The file must have the right magic, format and algorithm
 * versions, key and welded vertex count, consistent sizes, part ids in range,
 * and an intact checksum; anything else is MT_ERR_FORMAT (corrupt) or
 * MT_ERR_STALE (another key or version) with `d` saying which, and the caller
 * recomputes. Missing file: MT_ERR_NOENT. On failure out[] is zeroed. */
int partition_cache_load(const char *path, uint64_t key, uint32_t welded_count,
                         partition_result_t out[PARTITION_K_COUNT], mt_diag_t *d);

/* Writes all five k atomically (temp file in the same folder, fsync, rename),
 * creating the folder if needed. A failure leaves no partial file. */
int partition_cache_save(const char *path, uint64_t key, uint32_t welded_count,
                         const partition_result_t r[PARTITION_K_COUNT], mt_diag_t *d);

#endif
