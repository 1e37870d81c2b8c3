/* Tests of the segmentation pipeline glue: cache round trip, corrupt and stale caches, determinism, part colours, the generated capsule. */
#include "helpers.h"

#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/partition_cache.h"
#include "mesh/segment.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct fixture {
    mesh_t mesh;
    mesh_topology_t topo;
    char dir[4096];
} fixture_t;

static int setup(void **state)
{
    /* The repository's default model (Spot): parts for horns, hooves, ...;
     * small enough for exact geodesics in milliseconds. */
    fixture_t *f = calloc(1, sizeof *f);
    if (!f || mesh_load("assets/spot.obj", &f->mesh, NULL) || mesh_topology_build(&f->mesh, &f->topo))
        return -1;
    snprintf(f->dir, sizeof f->dir, "%s", mt_test_tmpdir());
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture_t *f = *state;
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", f->dir);
    if (system(cmd) != 0)
        return -1;
    mesh_topology_free(&f->topo);
    mesh_free(&f->mesh);
    free(f);
    return 0;
}

static void assert_same_parts(const segmentation_t *a, const segmentation_t *b)
{
    assert_int_equal(a->welded_count, b->welded_count);
    for (int i = 0; i < PARTITION_K_COUNT; i++) {
        const partition_result_t *x = &a->results[i], *y = &b->results[i];
        assert_int_equal(x->k, PARTITION_K_MIN + i);
        assert_int_equal(x->k, y->k);
        assert_int_equal(x->part_count, y->part_count);
        assert_int_equal(x->adjacency_count, y->adjacency_count);
        assert_memory_equal(x->part_of_vertex, y->part_of_vertex, sizeof(uint32_t) * a->welded_count);
        assert_memory_equal(x->adjacency, y->adjacency, sizeof(uint32_t) * 2 * x->adjacency_count);
    }
}

static void test_segment_generated_capsule_is_closed_and_outward(void **state)
{
    (void)state;
    mesh_t m = {0};
    mesh_topology_t t = {0};
    assert_int_equal(mesh_generate_capsule(40, 25, &m), 0);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_int_equal(m.vertex_count, 40 * 25 + 2);
    assert_int_equal(m.face_count, 2 * 40 * 25);
    assert_true(mesh_topology_closed(&t));
    assert_int_equal(t.component_count, 1);
    assert_true(mesh_signed_volume(m.positions, m.faces, m.face_count) > 0.0);
    assert_int_equal(mesh_validate(&m, NULL, 0), 0);
    mesh_topology_free(&t);
    mesh_free(&m);
    assert_int_equal(mesh_generate_capsule(1, 25, &m), MT_ERR_RANGE);
}

static void test_segment_two_runs_identical(void **state)
{
    fixture_t *f = *state;
    segment_desc_t desc = {.no_cache = true};
    segmentation_t a, b;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &a, NULL), 0);
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &b, NULL), 0);
    assert_false(a.from_cache);
    assert_false(b.from_cache);
    assert_same_parts(&a, &b);
    /* Spot has salient parts (horns, hooves) at every k. */
    for (int i = 0; i < PARTITION_K_COUNT; i++)
        assert_true(a.results[i].part_count > 1);
    segmentation_free(&a);
    segmentation_free(&b);
}

static void test_segment_cache_round_trip(void **state)
{
    fixture_t *f = *state;
    segment_desc_t desc = {.cache_dir = f->dir};
    segmentation_t fresh, cached;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &fresh, NULL), 0);
    assert_false(fresh.from_cache);
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &cached, NULL), 0);
    assert_true(cached.from_cache);
    assert_string_equal(cached.cache_note, "");
    assert_same_parts(&fresh, &cached);
    segmentation_free(&fresh);
    segmentation_free(&cached);
}

/* Damages the cache file of the fixture mesh: at `offset`, or truncates when len_keep != 0. */
static void damage(fixture_t *f, long offset, unsigned char xor_mask, long len_keep)
{
    char path[4200];
    uint64_t key = partition_cache_key(&f->mesh, SEGMENT_SALIENT, PARTITION_SALIENT_VERSION, 0);
    assert_int_equal(partition_cache_path(path, sizeof path, f->dir, key), 0);
    size_t len = 0;
    unsigned char *buf = (unsigned char *)mt_test_read_file(path, &len);
    assert_non_null(buf);
    if (len_keep)
        len = (size_t)len_keep;
    else {
        if (offset < 0) /* from the end */
            offset += (long)len;
        assert_true(offset >= 0 && (size_t)offset < len);
        buf[offset] ^= xor_mask;
    }
    FILE *out = fopen(path, "wb");
    assert_non_null(out);
    assert_int_equal(fwrite(buf, 1, len, out), len);
    fclose(out);
    free(buf);
}

static void expect_recomputed(fixture_t *f, const segmentation_t *ref, const char *why)
{
    segment_desc_t desc = {.cache_dir = f->dir};
    segmentation_t s;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    assert_false(s.from_cache);
    if (!strstr(s.cache_note, why))
        fail_msg("cache note '%s' does not mention '%s'", s.cache_note, why);
    assert_same_parts(ref, &s);
    segmentation_free(&s);
    /* The recomputation rewrote a good file. */
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    assert_true(s.from_cache);
    segmentation_free(&s);
}

static void test_segment_corrupt_cache_is_recomputed(void **state)
{
    fixture_t *f = *state;
    segment_desc_t desc = {.cache_dir = f->dir};
    segmentation_t ref;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &ref, NULL), 0);

    damage(f, 200, 0x01, 0); /* a part id deep in the data: caught by the range checks */
    expect_recomputed(f, &ref, "cache not used");
    damage(f, -13, 0x01, 0); /* a byte of the last part area (before the edit count and the checksum): only the checksum sees it */
    expect_recomputed(f, &ref, "checksum");
    damage(f, 0, 0xff, 0); /* magic */
    expect_recomputed(f, &ref, "magic");
    damage(f, 0, 0, 30); /* truncated */
    expect_recomputed(f, &ref, "truncated");
    damage(f, 8, 0x7f, 0); /* algorithm version */
    expect_recomputed(f, &ref, "algorithm");
    segmentation_free(&ref);
}

/* The parts a finger grabs with (SEGMENT_GRAB_METHOD, the automatic level)
 * give each of Spot's four short, thick legs a part of its own, from the hoof
 * up to the crease under the belly, and the head one apart from the body:
 * a finger on a leg moves the leg, not the cow. Found by geometry: the
 * hooves are the lowest vertex of each quadrant of the ground plan (x and z
 * either side of the box centre), the head holds the frontmost vertex
 * (Spot looks along −z), the body the vertex nearest the box centre. */
static void test_segment_grab_parts_separate_spots_legs_and_head(void **state)
{
    fixture_t *f = *state;
    const segment_desc_t desc = {.method = SEGMENT_GRAB_METHOD, .no_cache = true};
    segmentation_t s;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    const partition_result_t *r = segment_result(&s, PARTITION_K_AUTO);
    const mesh_t *m = &f->mesh;
    float lo[3], hi[3], c[3];
    for (int a = 0; a < 3; a++)
        lo[a] = INFINITY, hi[a] = -INFINITY;
    for (uint32_t i = 0; i < m->vertex_count; i++)
        for (int a = 0; a < 3; a++) {
            lo[a] = fminf(lo[a], m->positions[3 * i + a]);
            hi[a] = fmaxf(hi[a], m->positions[3 * i + a]);
        }
    for (int a = 0; a < 3; a++)
        c[a] = 0.5f * (lo[a] + hi[a]);
    uint32_t hoof[4] = {MESH_NONE, MESH_NONE, MESH_NONE, MESH_NONE}, front = 0, middle = 0;
    float best_mid = INFINITY;
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        const float *p = m->positions + 3 * i;
        int q = (p[0] >= c[0]) + 2 * (p[2] >= c[2]);
        if (hoof[q] == MESH_NONE || p[1] < m->positions[3 * hoof[q] + 1])
            hoof[q] = i;
        if (p[2] < m->positions[3 * front + 2])
            front = i;
        float d = (p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) + (p[2] - c[2]) * (p[2] - c[2]);
        if (d < best_mid)
            best_mid = d, middle = i;
    }
    uint32_t part_of[4], head = r->part_of_vertex[f->topo.weld[front]], body = r->part_of_vertex[f->topo.weld[middle]];
    assert_int_not_equal(head, body);
    for (int q = 0; q < 4; q++) {
        assert_int_not_equal(hoof[q], MESH_NONE);
        part_of[q] = r->part_of_vertex[f->topo.weld[hoof[q]]];
        assert_int_not_equal(part_of[q], body);
        assert_int_not_equal(part_of[q], head);
        for (int o = 0; o < q; o++)
            assert_int_not_equal(part_of[q], part_of[o]); /* one part per leg */
        /* The leg, not its hoof tip (the cut used to slide down onto the
         * rounded tip) and not the body: its part reaches at least a quarter
         * of the way from the floor to the box centre, and stays below it. */
        float top = -INFINITY;
        uint32_t count = 0;
        for (uint32_t i = 0; i < m->vertex_count; i++)
            if (r->part_of_vertex[f->topo.weld[i]] == part_of[q]) {
                top = fmaxf(top, m->positions[3 * i + 1]);
                count++;
            }
        assert_true(top >= lo[1] + 0.25f * (c[1] - lo[1]));
        assert_true(top < c[1]);
        assert_true(count < m->vertex_count / 10);
    }
    segmentation_free(&s);
}

/* The progress the app's status line shows while the parts are prepared
 * (systems/parts.c): fractions in [0, 1], never going back, from the
 * geodesic sums through every stage of the salient method to 1 at the end. */
typedef struct progress_log {
    double fraction[256];
    uint32_t count;
    bool went_back;
} progress_log_t;

static void log_progress(void *user, const char *stage, double fraction)
{
    progress_log_t *l = user;
    assert_non_null(stage);
    if (l->count && fraction < l->fraction[l->count - 1])
        l->went_back = true;
    if (l->count < sizeof l->fraction / sizeof l->fraction[0])
        l->fraction[l->count++] = fraction;
}

static void test_segment_progress_goes_from_zero_to_one(void **state)
{
    fixture_t *f = *state;
    progress_log_t log = {0};
    const segment_desc_t desc = {.no_cache = true, .progress = log_progress, .user = &log};
    segmentation_t s;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    assert_true(log.count >= 8); /* the geodesic sums, features, regions, thickness, hierarchy, the levels */
    assert_false(log.went_back);
    assert_true(log.fraction[0] >= 0.0 && log.fraction[0] < 0.1);
    assert_true(log.fraction[log.count - 1] == 1.0);
    for (uint32_t i = 0; i < log.count; i++)
        assert_true(log.fraction[i] >= 0.0 && log.fraction[i] <= 1.0);
    segmentation_free(&s);
}

static void test_segment_part_colors_differ_between_neighbours(void **state)
{
    fixture_t *f = *state;
    segmentation_t s;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &(segment_desc_t){.no_cache = true}, &s, NULL), 0);
    for (int i = 0; i < PARTITION_K_COUNT; i++) {
        const partition_result_t *r = &s.results[i];
        float *rgb = malloc(sizeof(float) * 3 * r->part_count);
        assert_non_null(rgb);
        segment_part_colors(r, rgb);
        for (uint32_t a = 0; a < r->adjacency_count; a++) {
            const float *x = rgb + 3 * r->adjacency[2 * a], *y = rgb + 3 * r->adjacency[2 * a + 1];
            assert_true(x[0] != y[0] || x[1] != y[1] || x[2] != y[2]);
        }
        free(rgb);
    }
    segmentation_free(&s);
}

/* FNV-1a 64 over bytes (as in the partition cache). */
static uint64_t fnv1a(const void *data, size_t len)
{
    const unsigned char *p = data;
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < len; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

typedef struct thesis_ref {
    uint32_t parts, nodes;
    uint64_t part_hash, adjacency_hash;
} thesis_ref_t;

static void assert_thesis_matches(const mesh_t *m, const thesis_ref_t ref[PARTITION_K_COUNT])
{
    mesh_topology_t t = {0};
    assert_int_equal(mesh_topology_build(m, &t), 0);
    segmentation_t s;
    segment_desc_t desc = {.method = SEGMENT_THESIS, .no_cache = true};
    assert_int_equal(segment_mesh(m, &t, &desc, &s, NULL), 0);
    assert_int_equal(s.method, SEGMENT_THESIS);
    for (int i = 0; i < PARTITION_K_COUNT; i++) {
        const partition_result_t *r = &s.results[i];
        assert_int_equal(r->part_count, ref[i].parts);
        assert_int_equal(r->node_count, ref[i].nodes);
        assert_int_equal(fnv1a(r->part_of_vertex, sizeof(uint32_t) * t.welded_count), ref[i].part_hash);
        assert_int_equal(fnv1a(r->adjacency, sizeof(uint32_t) * 2 * r->adjacency_count), ref[i].adjacency_hash);
    }
    /* The thesis method has no automatic level: auto is its default k. */
    const partition_result_t *a = segment_result(&s, PARTITION_K_AUTO);
    assert_int_equal(a->part_count, ref[PARTITION_K_DEFAULT - PARTITION_K_MIN].parts);
    segmentation_free(&s);
    mesh_topology_free(&t);
}

static void test_segment_thesis_method_reproduces_the_old_parts(void **state)
{
    (void)state;
    /* `--method thesis` must give what the partitioner gave before the salient
     * method existed. The references below were produced by the binary of
     * main at 2e13bcc (the last commit with only the thesis method): a small
     * program linked against its libmt ran segment_mesh (no cache) and hashed
     * part_of_vertex (welded order) and the adjacency pairs of every k with
     * this FNV-1a. Spot is small enough for exact geodesic sums; the figure
     * (7,042 welded vertices) takes the approximate path (128 sources). */
    static const thesis_ref_t spot[PARTITION_K_COUNT] = {
        {9, 17, 0x66edc472908252d6ull, 0x552b0c6b40d043adull},
        {7, 18, 0x6c56e0d0414c6fa7ull, 0xb7395b6991b7e092ull},
        {7, 22, 0x9a249e5f90aa9617ull, 0xb7395b6991b7e092ull},
        {10, 30, 0x83902514c6738d9aull, 0x1ddd0f6d77081a34ull},
        {11, 34, 0x053a27f90beb6492ull, 0xd80723428c43c65eull},
    };
    static const thesis_ref_t figure[PARTITION_K_COUNT] = {
        {6, 19, 0x5ac9858e90044d57ull, 0x6e9bc0f4c2637334ull},
        {6, 24, 0x1a63ec6ad6178617ull, 0x6e9bc0f4c2637334ull},
        {6, 27, 0xba54870c739482a4ull, 0x6e9bc0f4c2637334ull},
        {6, 31, 0x175531363d6f67f5ull, 0x6e9bc0f4c2637334ull},
        {6, 33, 0x60239b44a93939f1ull, 0x6e9bc0f4c2637334ull},
    };
    mesh_t m = {0};
    assert_int_equal(mesh_load("assets/spot.obj", &m, NULL), 0);
    assert_thesis_matches(&m, spot);
    mesh_free(&m);
    assert_int_equal(mesh_generate_figure(6000, &m, NULL), 0);
    assert_thesis_matches(&m, figure);
    mesh_free(&m);
}

/* A stroke across the largest part of `r`: from its vertex farthest (in edges)
 * from its lowest vertex to the vertex farthest from that one. */
static void stroke_across_largest(const mesh_topology_t *t, const partition_result_t *r, uint32_t stroke[2])
{
    uint32_t big = 0, n = t->welded_count;
    for (uint32_t q = 1; q < r->part_count; q++)
        if (r->part_area[q] > r->part_area[big])
            big = q;
    uint32_t *queue = malloc(sizeof(uint32_t) * n), *seen = calloc(n, sizeof(uint32_t));
    assert_true(queue && seen);
    uint32_t from = 0;
    while (r->part_of_vertex[from] != big)
        from++;
    for (int pass = 0; pass < 2; pass++) {
        uint32_t qh = 0, qt = 0, last = from;
        memset(seen, 0, sizeof(uint32_t) * n);
        seen[from] = 1;
        queue[qt++] = from;
        while (qh < qt) {
            uint32_t u = queue[qh++];
            last = u;
            for (uint32_t e = t->vv_offset[u]; e < t->vv_offset[u + 1]; e++) {
                uint32_t v = t->vv[e];
                if (!seen[v] && r->part_of_vertex[v] == big)
                    seen[v] = 1, queue[qt++] = v;
            }
        }
        stroke[pass] = last;
        from = last;
    }
    free(queue);
    free(seen);
}

static void test_segment_edits_persist_and_reset(void **state)
{
    fixture_t *f = *state;
    segment_desc_t desc = {.cache_dir = f->dir};
    segmentation_t s;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    const partition_result_t *base = segment_result(&s, PARTITION_K_AUTO);
    uint32_t parts0 = base->part_count, n = f->topo.welded_count;
    partition_edit_t e = {.kind = PARTITION_EDIT_SPLIT, .k = PARTITION_K_AUTO, .count = 2};
    stroke_across_largest(&f->topo, base, e.v);
    mt_diag_t d = {{0}};
    assert_int_equal(segment_edit(&s, &f->mesh, &f->topo, &e, &d), 0);
    const partition_result_t *edited = segment_result(&s, PARTITION_K_AUTO);
    assert_int_equal(edited->part_count, parts0 + 1);
    assert_int_equal(segment_base_result(&s, PARTITION_K_AUTO)->part_count, parts0);
    uint32_t *want = malloc(sizeof(uint32_t) * n);
    assert_non_null(want);
    memcpy(want, edited->part_of_vertex, sizeof(uint32_t) * n);
    /* Other levels keep their parts. */
    assert_ptr_equal(segment_result(&s, 7), segment_base_result(&s, 7));
    segmentation_free(&s);

    /* A restart: the file has the edit, and replaying it gives the same parts. */
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    assert_true(s.from_cache);
    assert_int_equal(s.edits.count, 1);
    assert_int_equal(s.edits.e[0].kind, PARTITION_EDIT_SPLIT);
    assert_memory_equal(segment_result(&s, PARTITION_K_AUTO)->part_of_vertex, want, sizeof(uint32_t) * n);
    /* A merge of the two pieces, then Reset parts: back to the computed parts,
     * also after another restart. */
    partition_edit_t m = {.kind = PARTITION_EDIT_MERGE, .k = PARTITION_K_AUTO, .count = 2, .v = {e.v[0], e.v[1]}};
    assert_int_equal(segment_edit(&s, &f->mesh, &f->topo, &m, NULL), 0);
    assert_int_equal(segment_result(&s, PARTITION_K_AUTO)->part_count, parts0);
    assert_int_equal(s.edits.count, 2);
    assert_int_equal(segment_reset_edits(&s, PARTITION_EDIT_ALL_K, NULL), 0);
    assert_int_equal(s.edits.count, 0);
    assert_ptr_equal(segment_result(&s, PARTITION_K_AUTO), segment_base_result(&s, PARTITION_K_AUTO));
    segmentation_free(&s);
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    assert_true(s.from_cache);
    assert_int_equal(s.edits.count, 0);
    assert_int_equal(segment_result(&s, PARTITION_K_AUTO)->part_count, parts0);
    /* An edit that does nothing is refused and not recorded. */
    partition_edit_t same = {.kind = PARTITION_EDIT_MERGE, .k = 7, .count = 2, .v = {e.v[0], e.v[0]}};
    assert_int_equal(segment_edit(&s, &f->mesh, &f->topo, &same, NULL), MT_ERR_EMPTY);
    assert_int_equal(s.edits.count, 0);
    partition_edit_t bad = same;
    bad.v[1] = n;
    assert_int_equal(segment_edit(&s, &f->mesh, &f->topo, &bad, NULL), MT_ERR_INVALID);
    segmentation_free(&s);
    free(want);
}

static void test_segment_invalid_edit_in_cache_is_recomputed(void **state)
{
    fixture_t *f = *state;
    segment_desc_t desc = {.cache_dir = f->dir};
    segmentation_t s;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, &s, NULL), 0);
    /* Rewrite the file with an edit naming a vertex the mesh does not have
     * (its checksum is right: only the validation can catch it). */
    partition_edits_t l = {0};
    partition_edit_t e = {.kind = PARTITION_EDIT_MERGE, .k = 7, .count = 2, .v = {0, f->topo.welded_count}};
    assert_int_equal(partition_edits_push(&l, &e), 0);
    partition_result_t r[PARTITION_CACHE_RESULTS];
    memcpy(r, s.results, sizeof s.results);
    r[PARTITION_K_COUNT] = s.auto_result;
    assert_int_equal(partition_cache_save(s.cache_path, s.cache_key, SEGMENT_SALIENT, PARTITION_SALIENT_VERSION,
                                          s.welded_count, r, &l, NULL),
                     0);
    partition_edits_free(&l);
    expect_recomputed(f, &s, "edit 0");
    segmentation_free(&s);
}

static void test_segment_methods_do_not_share_caches(void **state)
{
    fixture_t *f = *state;
    segment_desc_t thesis = {.method = SEGMENT_THESIS, .cache_dir = f->dir}, salient = {.cache_dir = f->dir};
    segmentation_t a, b, c;
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &thesis, &a, NULL), 0);
    assert_false(a.from_cache);
    /* The salient method does not take the thesis' file for its own ... */
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &salient, &b, NULL), 0);
    assert_false(b.from_cache);
    assert_int_equal(b.method, SEGMENT_SALIENT);
    /* ... and both files now answer their own method. */
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &thesis, &c, NULL), 0);
    assert_true(c.from_cache);
    assert_int_equal(c.method, SEGMENT_THESIS);
    assert_same_parts(&a, &c);
    segmentation_free(&c);
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &salient, &c, NULL), 0);
    assert_true(c.from_cache);
    assert_same_parts(&b, &c);
    segmentation_free(&a);
    segmentation_free(&b);
    segmentation_free(&c);
}

static void test_segment_parts_in_input_vertex_order(void **state)
{
    (void)state;
    /* Two triangles sharing an edge through duplicated positions: 6 input
     * vertices weld to 4; the input order must follow the weld map. */
    mesh_t m = {0};
    assert_int_equal(mesh_alloc(&m, 6, 2), 0);
    const float p[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t fc[6] = {0, 1, 2, 3, 4, 5};
    memcpy(m.positions, p, sizeof p);
    memcpy(m.faces, fc, sizeof fc);
    mesh_topology_t t = {0};
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_int_equal(t.welded_count, 4);
    uint32_t welded_parts[4] = {10, 11, 12, 13};
    partition_result_t r = {.k = 5, .vertex_count = 4, .part_count = 14, .part_of_vertex = welded_parts};
    uint32_t out[6];
    segment_part_of_input_vertex(&t, &r, out);
    for (int i = 0; i < 6; i++)
        assert_int_equal(out[i], welded_parts[t.weld[i]]);
    assert_int_equal(out[1], out[3]); /* the same position */
    assert_int_equal(out[2], out[5]);
    mesh_topology_free(&t);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_segment_generated_capsule_is_closed_and_outward),
        cmocka_unit_test_setup_teardown(test_segment_two_runs_identical, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_cache_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_corrupt_cache_is_recomputed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_part_colors_differ_between_neighbours, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_grab_parts_separate_spots_legs_and_head, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_progress_goes_from_zero_to_one, setup, teardown),
        cmocka_unit_test(test_segment_parts_in_input_vertex_order),
        cmocka_unit_test(test_segment_thesis_method_reproduces_the_old_parts),
        cmocka_unit_test_setup_teardown(test_segment_edits_persist_and_reset, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_invalid_edit_in_cache_is_recomputed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_segment_methods_do_not_share_caches, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
