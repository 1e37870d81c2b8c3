/* Segmentation pipeline: one geodesic pass, Taubin curvature, all five k, and the partition cache. */
#include "mesh/segment.h"

#include "core/clock.h"
#include "mesh/curvature.h"
#include "mesh/partition_cache.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const method_names[SEGMENT_METHOD_COUNT] = {"salient", "thesis"};

const char *segment_method_name(segment_method_t m)
{
    return (unsigned)m < SEGMENT_METHOD_COUNT ? method_names[m] : NULL;
}

int segment_method_parse(const char *name, segment_method_t *out)
{
    for (int i = 0; name && i < SEGMENT_METHOD_COUNT; i++)
        if (!strcmp(name, method_names[i])) {
            *out = (segment_method_t)i;
            return 0;
        }
    return MT_ERR_INVALID;
}

void segmentation_free(segmentation_t *s)
{
    if (!s)
        return;
    for (int i = 0; i < PARTITION_K_COUNT; i++)
        partition_result_free(&s->results[i]);
    partition_result_free(&s->auto_result);
    for (int i = 0; i < PARTITION_CACHE_RESULTS; i++)
        partition_result_free(&s->edited[i]);
    partition_edits_free(&s->edits);
    partition_editor_destroy(&s->editor);
    memset(s, 0, sizeof *s);
}

const partition_result_t *segment_base_result(const segmentation_t *s, uint32_t k)
{
    if (k == PARTITION_K_AUTO)
        return &s->auto_result;
    if (k < PARTITION_K_MIN || k > PARTITION_K_MAX)
        return NULL;
    return &s->results[k - PARTITION_K_MIN];
}

const partition_result_t *segment_result(const segmentation_t *s, uint32_t k)
{
    int slot = k == PARTITION_K_AUTO ? PARTITION_K_COUNT
                                     : (k >= PARTITION_K_MIN && k <= PARTITION_K_MAX ? (int)(k - PARTITION_K_MIN) : -1);
    if (slot >= 0 && s->edited[slot].part_of_vertex)
        return &s->edited[slot];
    return segment_base_result(s, k);
}

static uint32_t method_version(segment_method_t m)
{
    return m == SEGMENT_THESIS ? PARTITION_ALGORITHM_VERSION : PARTITION_SALIENT_VERSION;
}

static int apply_edits(const mesh_t *m, const mesh_topology_t *t, segmentation_t *s);
static int save(const segmentation_t *s, mt_diag_t *d);

/* Deep copy of a result. */
/* What the result depends on besides the mesh: the requested geodesic method
 * and its parameters (approximate parts differ from exact ones). Resolving
 * AUTO is a pure function of the mesh and these, so hashing them suffices; a
 * change of the defaults behind the zeros bumps PARTITION_ALGORITHM_VERSION. */
static uint64_t cache_params(const geodesic_desc_t *g)
{
    return ((uint64_t)g->method << 56) ^ ((uint64_t)g->auto_exact_max << 24) ^ (uint64_t)g->sources;
}

/* Progress of the whole pipeline: the geodesic sums take [0, split), the rest [split, 1]. */
typedef struct progress_map {
    const segment_desc_t *desc;
    double split;
} progress_map_t;

static void geodesic_progress(void *user, double fraction)
{
    const progress_map_t *pm = user;
    pm->desc->progress(pm->desc->user, "geodesic sums", fraction * pm->split);
}

static void salient_progress(void *user, const char *stage, double fraction)
{
    const progress_map_t *pm = user;
    pm->desc->progress(pm->desc->user, stage, pm->split + (1.0 - pm->split) * fraction);
}

/* The geodesic sums with the pipeline's progress. */
static int sums(const mesh_t *m, const mesh_topology_t *t, const segment_desc_t *desc, double split, double *g,
                geodesic_info_t *info)
{
    geodesic_desc_t gd = desc->geodesic;
    progress_map_t pm = {desc, split};
    if (desc->progress) {
        gd.progress = geodesic_progress;
        gd.user = &pm;
    }
    return geodesic_sums(t, m->positions, &gd, g, info);
}

/* The thesis' pipeline: geodesic sums, Taubin curvature, merge rules per k. */
static int compute_thesis(const mesh_t *m, const mesh_topology_t *t, const segment_desc_t *desc,
                          segmentation_t *out, mt_diag_t *d)
{
    double *g = malloc(sizeof(double) * (t->welded_count ? t->welded_count : 1));
    if (!g)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for geodesic sums");
    double t1 = mt_now();
    int err = sums(m, t, desc, 0.95, g, &out->geodesic);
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
    if (!err)
        err = partition_result_copy(&out->auto_result, &out->results[PARTITION_K_DEFAULT - PARTITION_K_MIN]);
    if (err) {
        segmentation_free(out);
        return mt_diag_set(d, err, "merging parts failed: %s", mt_strerror(err));
    }
    out->auto_result.k = PARTITION_K_AUTO;
    out->seconds_geodesic = t2 - t1;
    out->seconds_curvature = t3 - t2;
    out->seconds_merge = t4 - t3;
    return 0;
}

/* Share of the salient pipeline's time in the geodesic sums (measured: about
 * two thirds on the benchmark meshes), for the progress fraction. */
#define SALIENT_GEODESIC_SHARE 0.65

/* The salient method only bands g into 32 intervals, so it needs far less
 * accuracy than the thesis' nodes: exact sums up to 2,000 vertices per
 * component, 64 farthest-point sources above (normalised error about 0.1%,
 * geodesic.h). Zero fields of the caller's geodesic_desc_t take these. */
#define SALIENT_EXACT_MAX 2000u
#define SALIENT_SOURCES 64u

/* The salient pipeline: geodesic sums, curvature (normals, areas), then partition_salient. */
static int compute_salient(const mesh_t *m, const mesh_topology_t *t, const segment_desc_t *desc_in,
                           segmentation_t *out, mt_diag_t *d)
{
    segment_desc_t resolved = *desc_in;
    if (!resolved.geodesic.auto_exact_max)
        resolved.geodesic.auto_exact_max = SALIENT_EXACT_MAX;
    if (!resolved.geodesic.sources)
        resolved.geodesic.sources = SALIENT_SOURCES;
    const segment_desc_t *desc = &resolved;
    double *g = malloc(sizeof(double) * (t->welded_count ? t->welded_count : 1));
    if (!g)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for geodesic sums");
    double t0 = mt_now();
    int err = sums(m, t, desc, SALIENT_GEODESIC_SHARE, g, &out->geodesic);
    double t1 = mt_now();
    if (err) {
        free(g);
        return mt_diag_set(d, err, "geodesic sums failed: %s", mt_strerror(err));
    }
    curvature_t curv = {0};
    err = curvature_taubin(t, m->positions, &curv);
    double t2 = mt_now();
    if (err) {
        free(g);
        return mt_diag_set(d, err, "curvature failed: %s", mt_strerror(err));
    }
    progress_map_t pm = {desc, SALIENT_GEODESIC_SHARE};
    salient_run_t run = {desc->progress ? salient_progress : NULL, &pm, desc->geodesic.cancel};
    err = partition_salient(t, m->positions, &curv, g, NULL, &run, out->results, &out->auto_result, &out->salient);
    double t3 = mt_now();
    free(g);
    curvature_free(&curv);
    out->seconds_geodesic = t1 - t0;
    if (err == MT_ERR_CANCELED)
        return mt_diag_set(d, err, "cancelled");
    if (err)
        return mt_diag_set(d, err, "salient partition failed: %s", mt_strerror(err));
    out->seconds_curvature = t2 - t1;
    out->seconds_merge = t3 - t2;
    return 0;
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

    out->method = desc->method;
    if ((unsigned)desc->method >= SEGMENT_METHOD_COUNT)
        return mt_diag_set(d, MT_ERR_INVALID, "segment_mesh: unknown method %d", (int)desc->method);
    bool no_cache = desc->no_cache;
    uint32_t method = (uint32_t)desc->method, version = method_version(desc->method);
    uint64_t key = partition_cache_key(m, method, version, cache_params(&desc->geodesic));
    out->cache_key = key;
    if (!no_cache) {
        mt_diag_t cd = {{0}};
        int err = partition_cache_path(out->cache_path, sizeof out->cache_path, desc->cache_dir, key);
        if (err) {
            out->cache_path[0] = 0;
            snprintf(out->cache_note, sizeof out->cache_note, "no cache folder: %s", mt_strerror(err));
        } else {
            partition_result_t r[PARTITION_CACHE_RESULTS];
            err = partition_cache_load(out->cache_path, key, method, version, t->welded_count, r, &out->edits, &cd);
            if (err == 0) {
                memcpy(out->results, r, sizeof out->results);
                out->auto_result = r[PARTITION_K_COUNT];
                out->from_cache = true;
                if (out->edits.count && (err = apply_edits(m, t, out))) {
                    segmentation_free(out);
                    return mt_diag_set(d, err, "replaying the part edits failed: %s", mt_strerror(err));
                }
                out->seconds_total = mt_now() - t0;
                return 0;
            }
            if (err != MT_ERR_NOENT) /* stale or corrupt: recompute, and say why */
                snprintf(out->cache_note, sizeof out->cache_note, "cache not used: %s", cd.msg);
        }
    }

    int err = desc->method == SEGMENT_SALIENT ? compute_salient(m, t, desc, out, d) : compute_thesis(m, t, desc, out, d);
    if (err)
        return err;

    if (out->cache_path[0]) {
        mt_diag_t cd = {{0}};
        if (save(out, &cd) != 0 && !out->cache_note[0])
            snprintf(out->cache_note, sizeof out->cache_note, "cache not written: %s", cd.msg);
    }
    out->seconds_total = mt_now() - t0;
    return 0;
}

/* Slot of level k in the edited[] / cache arrays: 5..9 -> 0..4, auto -> 5. */
static int slot_of(uint32_t k)
{
    if (k == PARTITION_K_AUTO)
        return PARTITION_K_COUNT;
    if (k < PARTITION_K_MIN || k > PARTITION_K_MAX)
        return -1;
    return (int)(k - PARTITION_K_MIN);
}

static int ensure_editor(const mesh_t *m, const mesh_topology_t *t, segmentation_t *s)
{
    if (s->editor)
        return 0;
    curvature_t curv = {0};
    int err = curvature_taubin(t, m->positions, &curv);
    if (!err)
        err = partition_editor_create(t, m->positions, &curv, &s->editor);
    curvature_free(&curv);
    return err;
}

/* edited[slot] = base + the edits of that level, for every level with edits. */
static int apply_edits(const mesh_t *m, const mesh_topology_t *t, segmentation_t *s)
{
    int err = ensure_editor(m, t, s);
    for (int i = 0; !err && i < PARTITION_CACHE_RESULTS; i++) {
        uint32_t k = i < PARTITION_K_COUNT ? (uint32_t)(PARTITION_K_MIN + i) : PARTITION_K_AUTO;
        partition_result_free(&s->edited[i]);
        bool any = false;
        for (uint32_t j = 0; j < s->edits.count; j++)
            any |= s->edits.e[j].k == k;
        if (any)
            err = partition_editor_apply(s->editor, segment_base_result(s, k), &s->edits, k, &s->edited[i], NULL);
    }
    return err;
}

static int save(const segmentation_t *s, mt_diag_t *d)
{
    partition_result_t r[PARTITION_CACHE_RESULTS];
    memcpy(r, s->results, sizeof s->results);
    r[PARTITION_K_COUNT] = s->auto_result;
    return partition_cache_save(s->cache_path, s->cache_key, (uint32_t)s->method, method_version(s->method),
                                s->welded_count, r, &s->edits, d);
}

int segment_prepare_edits(segmentation_t *s, const mesh_t *m, const mesh_topology_t *t)
{
    if (!s || !m || !t || t->welded_count != s->welded_count)
        return MT_ERR_INVALID;
    return ensure_editor(m, t, s);
}

int segment_edit(segmentation_t *s, const mesh_t *m, const mesh_topology_t *t, const partition_edit_t *e,
                 mt_diag_t *d)
{
    if (!s || !m || !t || !e || t->welded_count != s->welded_count)
        return mt_diag_set(d, MT_ERR_INVALID, "segment_edit: the segmentation does not belong to this mesh");
    int err = partition_edit_validate(e, s->welded_count, d);
    if (err)
        return mt_diag_set(d, MT_ERR_INVALID, "segment_edit: %s", d ? d->msg : "bad edit");
    int slot = slot_of(e->k);
    if ((err = ensure_editor(m, t, s)))
        return mt_diag_set(d, err, "segment_edit: %s", mt_strerror(err));
    partition_result_t *cur = &s->edited[slot];
    bool fresh = !cur->part_of_vertex;
    if (fresh && (err = partition_editor_apply(s->editor, segment_base_result(s, e->k), NULL, e->k, cur, NULL)))
        return mt_diag_set(d, err, "segment_edit: %s", mt_strerror(err));
    err = e->kind == PARTITION_EDIT_SPLIT ? partition_editor_split(s->editor, cur, e->v, e->count, d)
                                          : partition_editor_merge(s->editor, cur, e->v[0], e->v[1], d);
    if (err) {
        if (fresh)
            partition_result_free(cur);
        return err;
    }
    if ((err = partition_edits_push(&s->edits, e)))
        return mt_diag_set(d, err, "segment_edit: cannot record the edit: %s", mt_strerror(err));
    if (s->cache_path[0]) {
        mt_diag_t cd = {{0}};
        if (save(s, &cd))
            snprintf(s->cache_note, sizeof s->cache_note, "edits not saved: %s", cd.msg);
    }
    return 0;
}

int segment_reset_edits(segmentation_t *s, uint32_t k, mt_diag_t *d)
{
    if (!s)
        return mt_diag_set(d, MT_ERR_INVALID, "segment_reset_edits: no segmentation");
    partition_edits_clear(&s->edits, k);
    for (int i = 0; i < PARTITION_CACHE_RESULTS; i++) {
        uint32_t ki = i < PARTITION_K_COUNT ? (uint32_t)(PARTITION_K_MIN + i) : PARTITION_K_AUTO;
        if (k == PARTITION_EDIT_ALL_K || k == ki)
            partition_result_free(&s->edited[i]);
    }
    if (s->cache_path[0]) {
        mt_diag_t cd = {{0}};
        if (save(s, &cd))
            return mt_diag_set(d, MT_ERR_IO, "parts reset, but not saved: %s", cd.msg);
    }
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
