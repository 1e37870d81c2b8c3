/* Tests of the segmentation pipeline glue: cache round trip, corrupt and stale caches, determinism, part colours, the generated capsule. */
#include "helpers.h"

#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/partition_cache.h"
#include "mesh/segment.h"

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
    uint64_t key = partition_cache_key(&f->mesh, 0);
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
    damage(f, -12, 0x01, 0); /* a byte of a part area: only the checksum sees it */
    expect_recomputed(f, &ref, "checksum");
    damage(f, 0, 0xff, 0); /* magic */
    expect_recomputed(f, &ref, "magic");
    damage(f, 0, 0, 30); /* truncated */
    expect_recomputed(f, &ref, "truncated");
    damage(f, 8, 0x7f, 0); /* algorithm version */
    expect_recomputed(f, &ref, "algorithm");
    segmentation_free(&ref);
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
        cmocka_unit_test(test_segment_parts_in_input_vertex_order),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
