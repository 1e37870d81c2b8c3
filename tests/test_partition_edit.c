/* Tests of part edits: a stroke across the neck splits a dumbbell there, merges, edit lists, replay, refusals, the 100 ms budget's work. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/curvature.h"
#include "mesh/partition_edit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct fixture {
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    partition_editor_t *ed;
    partition_result_t one; /* the whole dumbbell as one part */
    uint32_t lo, hi;        /* the poles (lowest and highest y) */
} fixture_t;

static double vy(const fixture_t *f, uint32_t v) { return f->m.positions[3 * f->t.welded_rep[v] + 1]; }

static int setup(void **state)
{
    fixture_t *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    mt_test_dumbbell(90, 32, 0.0, 0, &f->m);
    if (mesh_topology_build(&f->m, &f->t) || curvature_taubin(&f->t, f->m.positions, &f->c) ||
        partition_editor_create(&f->t, f->m.positions, &f->c, &f->ed))
        return -1;
    uint32_t n = f->t.welded_count;
    f->one = (partition_result_t){.k = 7, .vertex_count = n, .part_count = 1};
    f->one.part_of_vertex = calloc(n, sizeof(uint32_t));
    f->one.adjacency = malloc(sizeof(uint32_t) * 2);
    f->one.part_curvature = calloc(1, sizeof(double));
    f->one.part_area = calloc(1, sizeof(double));
    if (!f->one.part_of_vertex || !f->one.adjacency || !f->one.part_curvature || !f->one.part_area)
        return -1;
    f->lo = f->hi = 0;
    for (uint32_t v = 0; v < n; v++) {
        if (vy(f, v) < vy(f, f->lo))
            f->lo = v;
        if (vy(f, v) > vy(f, f->hi))
            f->hi = v;
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture_t *f = *state;
    partition_result_free(&f->one);
    partition_editor_destroy(&f->ed);
    curvature_free(&f->c);
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
    free(f);
    return 0;
}

/* A copy of r (the editor works in place). */
static partition_result_t copy(const partition_result_t *r)
{
    partition_result_t c = *r;
    c.part_of_vertex = malloc(sizeof(uint32_t) * r->vertex_count);
    c.adjacency = malloc(sizeof(uint32_t) * 2 * (r->adjacency_count + 1));
    c.part_curvature = malloc(sizeof(double) * (r->part_count + 1));
    c.part_area = malloc(sizeof(double) * (r->part_count + 1));
    assert_true(c.part_of_vertex && c.adjacency && c.part_curvature && c.part_area);
    memcpy(c.part_of_vertex, r->part_of_vertex, sizeof(uint32_t) * r->vertex_count);
    memcpy(c.adjacency, r->adjacency, sizeof(uint32_t) * 2 * r->adjacency_count);
    memcpy(c.part_curvature, r->part_curvature, sizeof(double) * r->part_count);
    memcpy(c.part_area, r->part_area, sizeof(double) * r->part_count);
    return c;
}

/* The welded vertex nearest to (0, y, -z·r) on the surface: the ring at y. */
static uint32_t vertex_at(const fixture_t *f, double y, double z)
{
    uint32_t best = 0;
    double bd = INFINITY;
    for (uint32_t v = 0; v < f->t.welded_count; v++) {
        const float *p = f->m.positions + 3 * f->t.welded_rep[v];
        double d = (p[1] - y) * (p[1] - y) + (p[2] - z) * (p[2] - z) + p[0] * p[0] * 0.01;
        if (d < bd)
            bd = d, best = v;
    }
    return best;
}

/* A stroke across the neck, from the upper bulb to the lower one, offset
 * from the middle so that the geodesic bisector is not itself the crease. */
static void neck_stroke(const fixture_t *f, uint32_t *s, uint32_t *n)
{
    s[0] = vertex_at(f, 0.75, -0.9);
    s[1] = vertex_at(f, 0.2, -0.3);
    s[2] = vertex_at(f, -0.3, -0.3);
    *n = 3;
}

static void test_partition_edit_split_across_neck_cuts_at_crease(void **state)
{
    fixture_t *f = *state;
    partition_result_t r = copy(&f->one);
    uint32_t stroke[3], n;
    neck_stroke(f, stroke, &n);
    assert_int_equal(partition_editor_split(f->ed, &r, stroke, n, NULL), 0);
    assert_int_equal(r.part_count, 2);
    assert_int_equal(r.adjacency_count, 1);
    assert_int_equal(r.k, 7);
    /* The cut runs around the neck: the bulbs are whole, each on its side,
     * and the border is within a ring or two of a crease (|y| = Y0) or on the
     * neck between them. */
    assert_int_not_equal(r.part_of_vertex[f->lo], r.part_of_vertex[f->hi]);
    for (uint32_t v = 0; v < f->t.welded_count; v++) {
        double y = vy(f, v);
        if (y > MT_TEST_DUMBBELL_Y0 + 0.12)
            assert_int_equal(r.part_of_vertex[v], r.part_of_vertex[f->hi]);
        if (y < -MT_TEST_DUMBBELL_Y0 - 0.12)
            assert_int_equal(r.part_of_vertex[v], r.part_of_vertex[f->lo]);
    }
    /* Areas add up to the whole. */
    double total = 0.0;
    for (uint32_t v = 0; v < f->t.welded_count; v++)
        total += f->c.area[v];
    assert_true(fabs(r.part_area[0] + r.part_area[1] - total) < 1e-6 * total);
    partition_result_free(&r);
}

static void test_partition_edit_merge_joins_and_refuses_same_part(void **state)
{
    fixture_t *f = *state;
    partition_result_t r = copy(&f->one);
    uint32_t stroke[3], n;
    neck_stroke(f, stroke, &n);
    assert_int_equal(partition_editor_split(f->ed, &r, stroke, n, NULL), 0);
    assert_int_equal(r.part_count, 2);
    mt_diag_t d = {{0}};
    assert_int_equal(partition_editor_merge(f->ed, &r, f->lo, f->lo, &d), MT_ERR_EMPTY);
    assert_non_null(strstr(d.msg, "same part"));
    assert_int_equal(r.part_count, 2);
    assert_int_equal(partition_editor_merge(f->ed, &r, f->lo, f->hi, NULL), 0);
    assert_int_equal(r.part_count, 1);
    assert_int_equal(r.adjacency_count, 0);
    for (uint32_t v = 0; v < f->t.welded_count; v++)
        assert_int_equal(r.part_of_vertex[v], 0);
    assert_int_equal(partition_editor_merge(f->ed, &r, f->lo, f->t.welded_count, NULL), MT_ERR_INVALID);
    partition_result_free(&r);
}

static void test_partition_edit_split_refusals_leave_parts_unchanged(void **state)
{
    fixture_t *f = *state;
    partition_result_t r = copy(&f->one);
    uint32_t stroke[3], n;
    neck_stroke(f, stroke, &n);
    assert_int_equal(partition_editor_split(f->ed, &r, stroke, n, NULL), 0);
    partition_result_t before = copy(&r);
    mt_diag_t d = {{0}};
    /* Ends in different parts. */
    uint32_t cross[2] = {f->hi, f->lo};
    assert_int_equal(partition_editor_split(f->ed, &r, cross, 2, &d), MT_ERR_EMPTY);
    assert_non_null(strstr(d.msg, "same part"));
    /* Ends on one vertex. */
    uint32_t still[2] = {f->hi, f->hi};
    assert_int_equal(partition_editor_split(f->ed, &r, still, 2, NULL), MT_ERR_EMPTY);
    /* A vertex that does not exist, a one-point stroke. */
    uint32_t bad[2] = {f->hi, f->t.welded_count + 5};
    assert_int_equal(partition_editor_split(f->ed, &r, bad, 2, NULL), MT_ERR_INVALID);
    assert_int_equal(partition_editor_split(f->ed, &r, still, 1, NULL), MT_ERR_INVALID);
    assert_int_equal(r.part_count, before.part_count);
    assert_memory_equal(r.part_of_vertex, before.part_of_vertex, sizeof(uint32_t) * f->t.welded_count);
    partition_result_free(&before);
    partition_result_free(&r);
}

static void test_partition_edit_list_validate_push_clear(void **state)
{
    (void)state;
    partition_edit_t e = {.kind = PARTITION_EDIT_SPLIT, .k = 7, .count = 3, .v = {1, 2, 3}};
    mt_diag_t d = {{0}};
    assert_int_equal(partition_edit_validate(&e, 10, &d), 0);
    partition_edit_t bad = e;
    bad.kind = 3;
    assert_int_equal(partition_edit_validate(&bad, 10, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "kind"));
    bad = e, bad.k = 4;
    assert_int_equal(partition_edit_validate(&bad, 10, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "level"));
    bad = e, bad.k = PARTITION_K_AUTO;
    assert_int_equal(partition_edit_validate(&bad, 10, NULL), 0);
    bad = e, bad.count = 1;
    assert_int_equal(partition_edit_validate(&bad, 10, NULL), MT_ERR_FORMAT);
    bad = e, bad.count = PARTITION_EDIT_MAX_STROKE + 1;
    assert_int_equal(partition_edit_validate(&bad, 10, NULL), MT_ERR_FORMAT);
    bad = e, bad.kind = PARTITION_EDIT_MERGE;
    assert_int_equal(partition_edit_validate(&bad, 10, NULL), MT_ERR_FORMAT); /* a merge has 2 */
    bad = e, bad.v[2] = 10;
    assert_int_equal(partition_edit_validate(&bad, 10, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "vertex"));

    partition_edits_t l = {0};
    for (uint32_t i = 0; i < 5; i++) {
        partition_edit_t x = e;
        x.k = i % 2 ? PARTITION_K_AUTO : 7;
        assert_int_equal(partition_edits_push(&l, &x), 0);
    }
    assert_int_equal(l.count, 5);
    partition_edits_clear(&l, 7);
    assert_int_equal(l.count, 2);
    for (uint32_t i = 0; i < l.count; i++)
        assert_int_equal(l.e[i].k, PARTITION_K_AUTO);
    partition_edits_clear(&l, PARTITION_EDIT_ALL_K);
    assert_int_equal(l.count, 0);
    for (uint32_t i = 0; i < PARTITION_EDIT_MAX_EDITS; i++)
        assert_int_equal(partition_edits_push(&l, &e), 0);
    assert_int_equal(partition_edits_push(&l, &e), MT_ERR_LIMIT);
    partition_edits_free(&l);
    assert_int_equal(l.count, 0);
}

static void test_partition_edit_replay_matches_direct_edits(void **state)
{
    fixture_t *f = *state;
    /* Split, merge back, split again: applied directly and replayed from the
     * list they make, the parts are identical; edits of another level are
     * ignored. */
    partition_result_t direct = copy(&f->one);
    uint32_t stroke[3], n;
    neck_stroke(f, stroke, &n);
    partition_edits_t l = {0};
    partition_edit_t s = {.kind = PARTITION_EDIT_SPLIT, .k = 7, .count = n};
    memcpy(s.v, stroke, sizeof(uint32_t) * n);
    partition_edit_t m = {.kind = PARTITION_EDIT_MERGE, .k = 7, .count = 2, .v = {f->lo, f->hi}};
    partition_edit_t other = {.kind = PARTITION_EDIT_MERGE, .k = 9, .count = 2, .v = {f->lo, f->hi}};
    assert_int_equal(partition_editor_split(f->ed, &direct, stroke, n, NULL), 0);
    assert_int_equal(partition_editor_merge(f->ed, &direct, f->lo, f->hi, NULL), 0);
    assert_int_equal(partition_editor_split(f->ed, &direct, stroke, n, NULL), 0);
    assert_int_equal(partition_edits_push(&l, &s), 0);
    assert_int_equal(partition_edits_push(&l, &m), 0);
    assert_int_equal(partition_edits_push(&l, &other), 0);
    assert_int_equal(partition_edits_push(&l, &s), 0);
    partition_result_t replayed;
    uint32_t applied = 0;
    assert_int_equal(partition_editor_apply(f->ed, &f->one, &l, 7, &replayed, &applied), 0);
    assert_int_equal(applied, 3);
    assert_int_equal(replayed.part_count, direct.part_count);
    assert_memory_equal(replayed.part_of_vertex, direct.part_of_vertex, sizeof(uint32_t) * f->t.welded_count);
    assert_int_equal(replayed.adjacency_count, direct.adjacency_count);
    /* The base is untouched. */
    assert_int_equal(f->one.part_count, 1);
    partition_result_free(&replayed);
    partition_result_free(&direct);
    partition_edits_free(&l);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_partition_edit_split_across_neck_cuts_at_crease, setup, teardown),
        cmocka_unit_test_setup_teardown(test_partition_edit_merge_joins_and_refuses_same_part, setup, teardown),
        cmocka_unit_test_setup_teardown(test_partition_edit_split_refusals_leave_parts_unchanged, setup, teardown),
        cmocka_unit_test(test_partition_edit_list_validate_push_clear),
        cmocka_unit_test_setup_teardown(test_partition_edit_replay_matches_direct_edits, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
