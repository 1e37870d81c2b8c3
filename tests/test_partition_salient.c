/* Tests of the salient partition: a dumbbell is cut at its concave neck, the refinement snaps a misplaced border there, levels nest, components and winding. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/curvature.h"
#include "mesh/generate.h"
#include "mesh/geodesic.h"
#include "mesh/partition_salient.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The test shape (tests/helpers.h): two spheres joined by a thin neck that
 * meets each in a concave crease at |y| = MT_TEST_DUMBBELL_Y0. */
#define Y0 MT_TEST_DUMBBELL_Y0
#define dumbbell mt_test_dumbbell

typedef struct shape {
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    double *g;
} shape_t;

static void shape_init(shape_t *s)
{
    assert_int_equal(mesh_topology_build(&s->m, &s->t), 0);
    assert_int_equal(curvature_taubin(&s->t, s->m.positions, &s->c), 0);
    s->g = malloc(sizeof(double) * s->t.welded_count);
    assert_non_null(s->g);
    assert_int_equal(geodesic_sums(&s->t, s->m.positions, NULL, s->g, NULL), 0);
}

static void shape_free(shape_t *s)
{
    free(s->g);
    curvature_free(&s->c);
    mesh_topology_free(&s->t);
    mesh_free(&s->m);
}

static void results_free(partition_result_t r[PARTITION_K_COUNT], partition_result_t *a)
{
    for (int i = 0; i < PARTITION_K_COUNT; i++)
        partition_result_free(&r[i]);
    partition_result_free(a);
}

/* y of welded vertex v. */
static double vy(const shape_t *s, uint32_t v) { return s->m.positions[3 * s->t.welded_rep[v] + 1]; }

/* Every vertex beyond the neck's ends (by `margin`) is in the part of its
 * bulb's pole, and the two poles are in different parts. */
static void assert_cut_at_neck(const shape_t *s, const uint32_t *part, double margin)
{
    uint32_t n = s->t.welded_count, lo = MESH_NONE, hi = MESH_NONE;
    double ylo = INFINITY, yhi = -INFINITY;
    for (uint32_t v = 0; v < n; v++) {
        if (vy(s, v) < ylo)
            ylo = vy(s, v), lo = v;
        if (vy(s, v) > yhi)
            yhi = vy(s, v), hi = v;
    }
    assert_int_not_equal(part[lo], part[hi]);
    for (uint32_t v = 0; v < n; v++) {
        double y = vy(s, v);
        if (y > Y0 + margin && part[v] != part[hi])
            fail_msg("vertex %u at y=%.3f is not in the upper bulb's part", v, y);
        if (y < -Y0 - margin && part[v] != part[lo])
            fail_msg("vertex %u at y=%.3f is not in the lower bulb's part", v, y);
    }
}

static void test_partition_salient_dumbbell_cut_at_neck(void **state)
{
    (void)state;
    shape_t s = {0};
    dumbbell(90, 32, 0.0, 0, &s.m);
    shape_init(&s);
    assert_true(mesh_signed_volume(s.m.positions, s.m.faces, s.m.face_count) > 0.0);
    partition_result_t r[PARTITION_K_COUNT], a;
    salient_info_t info;
    assert_int_equal(partition_salient(&s.t, s.m.positions, &s.c, s.g, NULL, NULL, r, &a, &info), 0);
    /* The automatic level sees two bulbs (and perhaps the neck on its own),
     * never a bulb cut in two: the crease is the only salient border. */
    assert_true(a.part_count >= 2 && a.part_count <= 3);
    assert_int_equal(a.k, PARTITION_K_AUTO);
    assert_int_equal(info.auto_parts, a.part_count);
    /* Ring spacing is 4.6/91 ≈ 0.05; the cut may sit a ring or two off the crease. */
    assert_cut_at_neck(&s, a.part_of_vertex, 0.12);
    results_free(r, &a);
    shape_free(&s);
}

static void test_partition_salient_refine_snaps_border_to_neck(void **state)
{
    (void)state;
    shape_t s = {0};
    dumbbell(90, 32, 0.0, 0, &s.m);
    shape_init(&s);
    salient_params_t p = partition_salient_defaults();
    sal_features_t f;
    assert_int_equal(sal_features_build(&s.t, s.m.positions, &s.c, p.normal_scale, &f), 0);
    /* A border misplaced inside the upper bulb, 0.5 above the crease: a band
     * of half-width 0.8 reaches the crease, where a cut is shortest (the neck
     * ring) and most concave. */
    uint32_t n = s.t.welded_count;
    uint32_t *label = malloc(sizeof(uint32_t) * n);
    assert_non_null(label);
    for (uint32_t v = 0; v < n; v++)
        label[v] = vy(&s, v) > Y0 + 0.5 ? 1u : 0u;
    uint32_t changed = 0;
    assert_int_equal(sal_refine_border(&f, &p, label, 0, 1, 0.8, &changed), 0);
    assert_true(changed > 0);
    /* Now the border lies on the neck: part 1 holds the upper bulb, part 0
     * the lower one, and no vertex more than a ring above the upper crease is
     * in part 0. */
    for (uint32_t v = 0; v < n; v++) {
        double y = vy(&s, v);
        if (y > Y0 + 0.08)
            assert_int_equal(label[v], 1);
        if (y < -Y0)
            assert_int_equal(label[v], 0);
    }
    free(label);
    sal_features_free(&f);
    shape_free(&s);
}

static void test_partition_salient_levels_nest_and_count(void **state)
{
    (void)state;
    /* The generated figure (head, two arms, two legs on a torso): more
     * candidate regions than any k. */
    shape_t s = {0};
    assert_int_equal(mesh_generate_figure(2500, &s.m, NULL), 0);
    shape_init(&s);
    partition_result_t r[PARTITION_K_COUNT], a;
    assert_int_equal(partition_salient(&s.t, s.m.positions, &s.c, s.g, NULL, NULL, r, &a, NULL), 0);
    uint32_t n = s.t.welded_count;
    for (int i = 0; i < PARTITION_K_COUNT; i++) {
        /* k parts: the hierarchy cut where k regions remain. */
        assert_int_equal(r[i].k, PARTITION_K_MIN + i);
        assert_true(r[i].node_count >= PARTITION_K_MAX);
        assert_int_equal(r[i].part_count, r[i].k);
        /* Levels come from one merge sequence: each part of level k+1 lies
         * inside one part of level k, up to where each level's borders were
         * cut again. The band of a cut is 0.25 × sqrt(area of the smaller
         * part) either side, so one border moves by a different amount at two
         * levels (an upper arm split off at k = 8 has a narrower shoulder
         * band than the whole arm at k = 7, which reached the shoulder
         * crease), and a sliver is all band: a part of at least 2% of the
         * area lies at least 80% in one part of the level above, and the
         * area outside its best parent is at most 3% of the mesh in all. */
        double total_area = 0.0;
        for (uint32_t v = 0; v < n; v++)
            total_area += s.c.area[v];
        if (i + 1 < PARTITION_K_COUNT) {
            uint32_t pa = r[i + 1].part_count, pb = r[i].part_count;
            double *overlap = calloc((size_t)pa * pb, sizeof(double));
            assert_non_null(overlap);
            for (uint32_t v = 0; v < n; v++)
                overlap[(size_t)r[i + 1].part_of_vertex[v] * pb + r[i].part_of_vertex[v]] += s.c.area[v];
            double astray = 0.0;
            for (uint32_t q = 0; q < pa; q++) {
                double best = 0.0, sum = 0.0;
                for (uint32_t b = 0; b < pb; b++) {
                    sum += overlap[(size_t)q * pb + b];
                    best = fmax(best, overlap[(size_t)q * pb + b]);
                }
                if (sum >= 0.02 * total_area)
                    assert_true(best >= 0.8 * sum);
                astray += sum - best;
            }
            assert_true(astray <= 0.03 * total_area);
            free(overlap);
        }
        /* Parts are numbered by their lowest vertex and are areas that add up. */
        uint32_t next = 0;
        double area = 0.0;
        for (uint32_t v = 0; v < n; v++) {
            assert_true(r[i].part_of_vertex[v] <= next);
            if (r[i].part_of_vertex[v] == next)
                next++;
        }
        for (uint32_t q = 0; q < r[i].part_count; q++)
            area += r[i].part_area[q];
        assert_true(fabs(area - total_area) < 1e-6 * total_area);
    }
    /* The same input gives the same parts. */
    partition_result_t r2[PARTITION_K_COUNT], a2;
    assert_int_equal(partition_salient(&s.t, s.m.positions, &s.c, s.g, NULL, NULL, r2, &a2, NULL), 0);
    for (int i = 0; i < PARTITION_K_COUNT; i++)
        assert_memory_equal(r[i].part_of_vertex, r2[i].part_of_vertex, sizeof(uint32_t) * n);
    assert_memory_equal(a.part_of_vertex, a2.part_of_vertex, sizeof(uint32_t) * n);
    results_free(r, &a);
    results_free(r2, &a2);
    shape_free(&s);
}

static void test_partition_salient_components_and_winding(void **state)
{
    (void)state;
    /* Two dumbbells side by side, the second wound inside out: each is cut at
     * its neck (the winding is detected per component from the signed volume,
     * so concave stays concave), and no part spans both. */
    shape_t s = {0};
    dumbbell(90, 32, 0.0, 0, &s.m);
    dumbbell(90, 32, 5.0, 1, &s.m);
    shape_init(&s);
    assert_int_equal(s.t.component_count, 2);
    partition_result_t r[PARTITION_K_COUNT], a;
    assert_int_equal(partition_salient(&s.t, s.m.positions, &s.c, s.g, NULL, NULL, r, &a, NULL), 0);
    uint32_t n = s.t.welded_count;
    for (uint32_t v = 0; v < n; v++)
        for (uint32_t w = v + 1; w < n; w += 97)
            if (s.t.component[v] != s.t.component[w])
                assert_int_not_equal(a.part_of_vertex[v], a.part_of_vertex[w]);
    /* Check each dumbbell's cut: a shape of one component at a time. */
    for (int side = 0; side < 2; side++) {
        shape_t one = {0};
        dumbbell(90, 32, 5.0 * side, side, &one.m);
        assert_int_equal(mesh_topology_build(&one.m, &one.t), 0);
        uint32_t *part = malloc(sizeof(uint32_t) * one.t.welded_count);
        assert_non_null(part);
        /* The first dumbbell's vertices come first in the welded numbering of
         * both meshes (same vertex order), the second's after them. */
        uint32_t off = side ? n - one.t.welded_count : 0;
        for (uint32_t v = 0; v < one.t.welded_count; v++)
            part[v] = a.part_of_vertex[off + v];
        assert_cut_at_neck(&one, part, 0.12);
        free(part);
        mesh_topology_free(&one.t);
        mesh_free(&one.m);
    }
    results_free(r, &a);
    shape_free(&s);
}

static void test_partition_salient_rejects_bad_input(void **state)
{
    (void)state;
    shape_t s = {0};
    dumbbell(20, 8, 0.0, 0, &s.m);
    shape_init(&s);
    partition_result_t r[PARTITION_K_COUNT], a;
    assert_int_equal(partition_salient(NULL, s.m.positions, &s.c, s.g, NULL, NULL, r, &a, NULL), MT_ERR_INVALID);
    assert_int_equal(partition_salient(&s.t, NULL, &s.c, s.g, NULL, NULL, r, &a, NULL), MT_ERR_INVALID);
    assert_int_equal(partition_salient(&s.t, s.m.positions, NULL, s.g, NULL, NULL, r, &a, NULL), MT_ERR_INVALID);
    curvature_t wrong = s.c;
    wrong.count = 3;
    assert_int_equal(partition_salient(&s.t, s.m.positions, &wrong, s.g, NULL, NULL, r, &a, NULL), MT_ERR_INVALID);
    /* A non-finite position is an error, never a NaN part. */
    s.m.positions[4] = NAN;
    assert_int_equal(partition_salient(&s.t, s.m.positions, &s.c, s.g, NULL, NULL, r, &a, NULL), MT_ERR_INVALID);
    shape_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_partition_salient_dumbbell_cut_at_neck),
        cmocka_unit_test(test_partition_salient_refine_snaps_border_to_neck),
        cmocka_unit_test(test_partition_salient_levels_nest_and_count),
        cmocka_unit_test(test_partition_salient_components_and_winding),
        cmocka_unit_test(test_partition_salient_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
