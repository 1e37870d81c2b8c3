/* Segmentation pipeline: one geodesic pass, Taubin curvature, all five k, and the partition cache. */
#include "mesh/segment.h"

#include "core/clock.h"
#include "mesh/curvature.h"
#include "mesh/partition_cache.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void segmentation_free(segmentation_t *s)
{
    if (!s)
        return;
    for (int i = 0; i < PARTITION_K_COUNT; i++)
        partition_result_free(&s->results[i]);
    memset(s, 0, sizeof *s);
}

const partition_result_t *segment_result(const segmentation_t *s, uint32_t k)
{
    if (k < PARTITION_K_MIN || k > PARTITION_K_MAX)
        return NULL;
    return &s->results[k - PARTITION_K_MIN];
}

/* What the result depends on besides the mesh: the requested geodesic method
 * and its parameters (approximate parts differ from exact ones). Resolving
 * AUTO is a pure function of the mesh and these, so hashing them suffices; a
 * change of the defaults behind the zeros bumps PARTITION_ALGORITHM_VERSION. */
static uint64_t cache_params(const geodesic_desc_t *g)
{
    return ((uint64_t)g->method << 56) ^ ((uint64_t)g->auto_exact_max << 24) ^ (uint64_t)g->sources;
}

int segment_mesh(const mesh_t *m, const mesh_topology_t *t, const segment_desc_t *desc,
                 segmentation_t *out, mt_diag_t *d)
{
    segment_desc_t defaults = {0};
    if (!desc)
        desc = &defaults;
    memset(out, 0, sizeof *out);
    if (!m || !t || t->vertex_count != m->vertex_count)
        return mt_diag_set(d, MT_ERR_INVALID, "segment_mesh: topology does not belong to the mesh");
    out->welded_count = t->welded_count;
    double t0 = mt_now();

    char path[4096] = "";
    uint64_t key = partition_cache_key(m, cache_params(&desc->geodesic));
    if (!desc->no_cache) {
        mt_diag_t cd = {{0}};
        int err = partition_cache_path(path, sizeof path, desc->cache_dir, key);
        if (err) {
            path[0] = 0;
            snprintf(out->cache_note, sizeof out->cache_note, "no cache folder: %s", mt_strerror(err));
        } else {
            err = partition_cache_load(path, key, t->welded_count, out->results, &cd);
            if (err == 0) {
                out->from_cache = true;
                out->seconds_total = mt_now() - t0;
                return 0;
            }
            if (err != MT_ERR_NOENT) /* stale or corrupt: recompute, and say why */
                snprintf(out->cache_note, sizeof out->cache_note, "cache not used: %s", cd.msg);
        }
    }

    double *g = malloc(sizeof(double) * (t->welded_count ? t->welded_count : 1));
    if (!g)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for geodesic sums");
    double t1 = mt_now();
    int err = geodesic_sums(t, m->positions, &desc->geodesic, g, &out->geodesic);
    double t2 = mt_now();
    if (err) {
        free(g);
        return mt_diag_set(d, err, "geodesic sums failed: %s", mt_strerror(err));
    }
    curvature_t curv = {0};
    err = curvature_taubin(t, m->positions, &curv);
    double t3 = mt_now();
    if (err) {
        free(g);
        return mt_diag_set(d, err, "curvature failed: %s", mt_strerror(err));
    }
    err = partition_compute_all(t, g, curv.mean, curv.area, out->results);
    double t4 = mt_now();
    free(g);
    curvature_free(&curv);
    if (err) {
        memset(out, 0, sizeof *out);
        return mt_diag_set(d, err, "merging parts failed: %s", mt_strerror(err));
    }
    out->seconds_geodesic = t2 - t1;
    out->seconds_curvature = t3 - t2;
    out->seconds_merge = t4 - t3;

    if (!desc->no_cache && path[0]) {
        mt_diag_t cd = {{0}};
        if (partition_cache_save(path, key, t->welded_count, out->results, &cd) != 0 &&
            !out->cache_note[0])
            snprintf(out->cache_note, sizeof out->cache_note, "cache not written: %s", cd.msg);
    }
    out->seconds_total = mt_now() - t0;
    return 0;
}

void segment_part_of_input_vertex(const mesh_topology_t *t, const partition_result_t *r, uint32_t *out)
{
    for (uint32_t i = 0; i < t->vertex_count; i++)
        out[i] = r->part_of_vertex[t->weld[i]];
}

void segment_part_colors(const partition_result_t *r, float *rgb_out)
{
    /* Twelve hues that stay apart under shading (a qualitative palette). */
    static const float palette[][3] = {
        {0.90f, 0.33f, 0.27f}, {0.27f, 0.60f, 0.90f}, {0.96f, 0.77f, 0.25f},
        {0.40f, 0.78f, 0.42f}, {0.68f, 0.45f, 0.85f}, {0.98f, 0.58f, 0.20f},
        {0.30f, 0.80f, 0.80f}, {0.92f, 0.50f, 0.70f}, {0.62f, 0.75f, 0.25f},
        {0.55f, 0.40f, 0.30f}, {0.45f, 0.50f, 0.90f}, {0.80f, 0.80f, 0.78f},
    };
    enum { N = sizeof palette / sizeof palette[0] };
    uint32_t *color = malloc(sizeof(uint32_t) * (r->part_count ? r->part_count : 1));
    if (!color) {
        for (uint32_t p = 0; p < r->part_count; p++)
            memcpy(rgb_out + 3 * p, palette[p % N], sizeof palette[0]);
        return;
    }
    /* Greedy over the lower-numbered neighbours (adjacency pairs are sorted
     * with a < b): a part keeps its own colour p mod N when no neighbour has
     * it, so up to N parts all look different, else takes the first free one. */
    for (uint32_t p = 0; p < r->part_count; p++) {
        bool used[N] = {false};
        for (uint32_t a = 0; a < r->adjacency_count; a++) {
            uint32_t x = r->adjacency[2 * a], y = r->adjacency[2 * a + 1];
            if (y == p && x < p)
                used[color[x]] = true;
            else if (x == p && y < p)
                used[color[y]] = true;
        }
        uint32_t c = p % N;
        if (used[c])
            for (c = 0; c < N && used[c]; c++)
                ;
        color[p] = c < N ? c : p % N;
        memcpy(rgb_out + 3 * p, palette[color[p]], sizeof palette[0]);
    }
    free(color);
}
