/* roi_ball_build on hand-made grids: the geodesic ball around a vertex, its ring, its handles, bad input. */
#include "helpers.h"
#include "roi_fixtures.h"

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"
#include "solver/roi.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- geodesic balls ------------------------------------------------------------ */

/* A k×k-quad grid without parts (f->p stays empty). */
static void square(fixture_t *f, uint32_t k)
{
    memset(f, 0, sizeof *f);
    f->nx = f->ny = k;
    uint32_t w = k + 1;
    assert_int_equal(mesh_alloc(&f->m, w * w, 2 * k * k), 0);
    mt_test_grid(k, k, 1.0f, 1.0f, 0.0f, f->m.positions, f->m.faces, 0);
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
}

/* Geodesic distance on the diagonal-split unit grid from (ci,cj) to (i,j):
 * with the diagonal's direction, min(|di|,|dj|) diagonals and the rest
 * straight; against it, |di| + |dj|. */
static double grid_distance(int ci, int cj, int i, int j)
{
    int di = i - ci, dj = j - cj, ai = abs(di), aj = abs(dj);
    if ((di >= 0) != (dj >= 0) && di && dj)
        return ai + aj;
    int lo = ai < aj ? ai : aj;
    return lo * sqrt(2.0) + (ai + aj - 2 * lo);
}

/* Checks a single ROI through check_invariants by dressing it as a set. */
static void check_ball_invariants(const fixture_t *f, roi_t *r)
{
    uint32_t nw = f->t.welded_count, hc = r->handle_count;
    roi_set_t s = {.count = 1, .rois = r, .welded_count = nw, .handle_count = hc};
    s.roi_of = malloc(sizeof(uint32_t) * nw);
    s.local_of = malloc(sizeof(uint32_t) * nw);
    s.handle_roi = calloc(hc + 1, sizeof(uint32_t));
    s.handle_local = calloc(hc + 1, sizeof(uint32_t));
    s.handle_size = calloc(hc + 1, sizeof(uint32_t));
    assert_true(s.roi_of && s.local_of && s.handle_roi && s.handle_local && s.handle_size);
    for (uint32_t v = 0; v < nw; v++)
        s.roi_of[v] = s.local_of[v] = MESH_NONE;
    for (uint32_t i = 0; i < r->n; i++)
        if (r->role[i] != MT_SOLVER_BOUNDARY) {
            s.roi_of[r->welded[i]] = 0;
            s.local_of[r->welded[i]] = i;
            if (r->role[i] == MT_SOLVER_HANDLE)
                s.handle_size[r->handle_of[i]]++;
        }
    for (uint32_t h = 0; h < hc; h++)
        s.handle_local[h] = h;
    check_invariants(f, &s);
    free(s.roi_of);
    free(s.local_of);
    free(s.handle_roi);
    free(s.handle_local);
    free(s.handle_size);
}

/* max_vertices = 25 around the middle of a 12×12 grid: the 25 nearest
 * (closed-form distances, ties to the lower welded id), all FREE, their
 * ring fixed, the distances handed out. */
static void test_roi_ball_holds_the_nearest_vertices_and_their_ring(void **state)
{
    (void)state;
    fixture_t f;
    square(&f, 12);
    uint32_t nw = f.t.welded_count, centre = vid(&f, 6, 6);
    double *dist = malloc(sizeof(double) * nw), *want = malloc(sizeof(double) * nw);
    assert_true(dist && want);
    for (uint32_t v = 0; v < nw; v++)
        want[v] = grid_distance(6, 6, (int)(v % 13), (int)(v / 13));
    roi_ball_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .centre = centre,
                            .max_vertices = 25, .distance = dist};
    roi_t r;
    assert_int_equal(roi_ball_build(&desc, &r, NULL), 0);
    assert_int_equal(r.vertex_count, 25);
    assert_int_equal(r.handle_count, 0);
    assert_int_equal(r.free_count, 25);
    assert_true(r.bounded_by_radius);
    /* The 25th distance, and which of its tie made it: lower ids first. */
    double cut = 0.0;
    for (uint32_t i = 0; i < r.vertex_count; i++)
        cut = fmax(cut, want[r.vertices[i]]);
    assert_float_equal(r.bound_radius, cut, 1e-6);
    uint32_t nearer = 0, last_in = 0, first_out = UINT32_MAX;
    for (uint32_t v = 0; v < nw; v++) {
        bool in = contains(r.vertices, r.vertex_count, v);
        nearer += want[v] < cut - 1e-9;
        if (want[v] < cut - 1e-9)
            assert_true(in);
        if (want[v] > cut + 1e-9)
            assert_false(in);
        if (fabs(want[v] - cut) <= 1e-9 && in)
            last_in = v;
        if (fabs(want[v] - cut) <= 1e-9 && !in && first_out == UINT32_MAX)
            first_out = v;
        if (in)
            assert_float_equal(dist[v], want[v], 1e-12);
        else
            assert_true(dist[v] == INFINITY);
        /* The ring: exactly the neighbours of the ball outside it. */
        bool touches = false;
        for (uint32_t k = f.t.vv_offset[v]; k < f.t.vv_offset[v + 1]; k++)
            touches |= contains(r.vertices, r.vertex_count, f.t.vv[k]);
        assert_int_equal(contains(r.boundary, r.boundary_count, v), !in && touches);
    }
    /* 19 vertices lie nearer than 3 and 8 at exactly 3: 6 of those are in. */
    assert_int_equal(nearer, 19);
    assert_float_equal(cut, 3.0, 1e-12);
    assert_true(first_out != UINT32_MAX);
    assert_true(last_in < first_out);
    /* check_invariants wants a free vertex next to every handle: none yet. */
    check_ball_invariants(&f, &r);
    roi_free(&r);
    roi_free(&r); /* idempotent */
    roi_free(NULL);
    free(dist);
    free(want);
    fixture_free(&f);
}

/* A radius bound: the vertices within it; no bound at all on a small grid
 * covers the component, so the ball keeps half its largest distance. */
static void test_roi_ball_radius_and_whole_component(void **state)
{
    (void)state;
    fixture_t f;
    square(&f, 12);
    uint32_t centre = vid(&f, 6, 6);
    roi_ball_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .centre = centre,
                            .radius = 2.5};
    roi_t r;
    assert_int_equal(roi_ball_build(&desc, &r, NULL), 0);
    uint32_t want = 0;
    for (uint32_t v = 0; v < f.t.welded_count; v++) {
        bool in = grid_distance(6, 6, (int)(v % 13), (int)(v / 13)) <= 2.5;
        want += in;
        assert_int_equal(contains(r.vertices, r.vertex_count, v), in);
    }
    assert_int_equal(r.vertex_count, want);
    check_ball_invariants(&f, &r);
    roi_free(&r);
    /* Both bounds: the tighter wins. */
    desc.max_vertices = 5;
    assert_int_equal(roi_ball_build(&desc, &r, NULL), 0);
    assert_int_equal(r.vertex_count, 5);
    roi_free(&r);
    /* From the corner (0,0) of a 4×4 grid the farthest vertex is (4,4) at
     * 4√2; the ball keeps what lies within 2√2. */
    fixture_free(&f);
    square(&f, 4);
    desc = (roi_ball_desc_t){.topology = &f.t, .positions = f.m.positions, .centre = 0};
    assert_int_equal(roi_ball_build(&desc, &r, NULL), 0);
    want = 0;
    for (uint32_t v = 0; v < f.t.welded_count; v++) {
        bool in = grid_distance(0, 0, (int)(v % 5), (int)(v / 5)) <= 2.0 * sqrt(2.0) + 1e-9;
        want += in;
        assert_int_equal(contains(r.vertices, r.vertex_count, v), in);
    }
    assert_int_equal(r.vertex_count, want);
    assert_true(r.boundary_count > 0);
    assert_float_equal(r.bound_radius, 2.0 * sqrt(2.0), 1e-6);
    check_ball_invariants(&f, &r);
    roi_free(&r);
    fixture_free(&f);
}

/* Handles take the nearest free vertices, in order, never twice; count 0
 * clears them; a bad vertex clears them too and says why. */
static void test_roi_ball_handles_take_the_nearest_free_vertices(void **state)
{
    (void)state;
    fixture_t f;
    square(&f, 12);
    roi_ball_desc_t desc = {.topology = &f.t, .positions = f.m.positions,
                            .centre = vid(&f, 6, 6), .max_vertices = 60};
    roi_t r;
    assert_int_equal(roi_ball_build(&desc, &r, NULL), 0);
    /* Handle 0 at (6,6): the centre and its 4 nearest (the axis neighbours
     * at 1; the diagonal ones are at √2). Handle 1 at (7,6) is taken. */
    roi_ball_handle_t h[2] = {{.vertex = vid(&f, 6, 6), .size = 5}, {.vertex = vid(&f, 8, 8), .size = 3}};
    mt_diag_t d = {{0}};
    assert_int_equal(roi_ball_set_handles(&r, h, 2, &d), 0);
    assert_int_equal(r.handle_count, 2);
    assert_int_equal(r.handle_vertex_count, 8);
    assert_int_equal(r.free_count, r.vertex_count - 8);
    assert_int_equal(r.view.handle_count, 2);
    const uint32_t h0[5] = {vid(&f, 6, 5), vid(&f, 5, 6), vid(&f, 6, 6), vid(&f, 7, 6),
                            vid(&f, 6, 7)};
    for (int k = 0; k < 5; k++) {
        uint32_t l = roi_local_of(&r, h0[k]);
        assert_int_equal(r.role[l], MT_SOLVER_HANDLE);
        assert_int_equal(r.handle_of[l], 0);
    }
    /* (8,8)'s two nearest are (8,7) and (7,8), both at 1 (ties: lower id first). */
    const uint32_t h1[3] = {vid(&f, 8, 7), vid(&f, 7, 8), vid(&f, 8, 8)};
    for (int k = 0; k < 3; k++)
        assert_int_equal(r.handle_of[roi_local_of(&r, h1[k])], 1);
    for (uint32_t k = 0; k < 2; k++)
        assert_int_equal(r.handle_request[k], k);
    check_ball_invariants(&f, &r);
    /* A second handle on the first one's vertex, or on the ring. */
    h[1].vertex = vid(&f, 7, 6);
    assert_int_equal(roi_ball_set_handles(&r, h, 2, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "already belongs to handle 0"));
    assert_int_equal(r.handle_count, 0);
    assert_int_equal(r.handle_vertex_count, 0);
    h[1].vertex = r.boundary[0];
    assert_int_equal(roi_ball_set_handles(&r, h, 2, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "not a free vertex"));
    /* Sizes: 0 means 1; none clears. */
    h[0].size = 0;
    assert_int_equal(roi_ball_set_handles(&r, h, 1, NULL), 0);
    assert_int_equal(r.handle_vertex_count, 1);
    assert_int_equal(roi_ball_set_handles(&r, NULL, 0, NULL), 0);
    assert_int_equal(r.handle_count, 0);
    for (uint32_t i = 0; i < r.n; i++)
        assert_int_not_equal(r.role[i], MT_SOLVER_HANDLE);
    roi_free(&r);
    fixture_free(&f);
}

static void test_roi_ball_rejects_bad_input(void **state)
{
    (void)state;
    fixture_t f;
    square(&f, 4);
    roi_t r;
    mt_diag_t d = {{0}};
    roi_ball_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .centre = 25};
    assert_int_equal(roi_ball_build(&desc, &r, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "out of range"));
    assert_null(r.welded);
    desc.centre = 3;
    desc.radius = NAN;
    assert_int_equal(roi_ball_build(&desc, &r, &d), MT_ERR_INVALID);
    desc.radius = -1.0;
    assert_int_equal(roi_ball_build(&desc, &r, &d), MT_ERR_INVALID);
    assert_int_equal(roi_ball_build(NULL, &r, &d), MT_ERR_INVALID);
    assert_int_equal(roi_ball_build(&desc, NULL, &d), MT_ERR_INVALID);
    assert_int_equal(roi_ball_set_handles(NULL, NULL, 0, &d), MT_ERR_INVALID);
    fixture_free(&f);
    /* A vertex no face uses, and a component that is one vertex (its only
     * face is degenerate: no edge leaves it). */
    fixture_t g;
    memset(&g, 0, sizeof g);
    assert_int_equal(mesh_alloc(&g.m, 5, 2), 0);
    const float p[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5, 9, 9, 9};
    memcpy(g.m.positions, p, sizeof p);
    const uint32_t fc[6] = {0, 1, 2, 4, 4, 4};
    memcpy(g.m.faces, fc, sizeof fc);
    assert_int_equal(mesh_topology_build(&g.m, &g.t), 0);
    desc = (roi_ball_desc_t){.topology = &g.t, .positions = g.m.positions, .centre = g.t.weld[3]};
    assert_int_equal(roi_ball_build(&desc, &r, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "no face"));
    desc.centre = g.t.weld[4];
    assert_int_equal(roi_ball_build(&desc, &r, &d), MT_ERR_EMPTY);
    assert_non_null(strstr(d.msg, "alone"));
    fixture_free(&g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roi_ball_holds_the_nearest_vertices_and_their_ring),
        cmocka_unit_test(test_roi_ball_radius_and_whole_component),
        cmocka_unit_test(test_roi_ball_handles_take_the_nearest_free_vertices),
        cmocka_unit_test(test_roi_ball_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
