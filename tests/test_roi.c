/* roi_set_build / roi_set_apply on hand-made grids with hand-assigned parts: Algorithm 3.1 and its multi-handle, ill-posed cases. */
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

/* ---- Algorithm 3.1 ---------------------------------------------------------- */

static void test_roi_one_handle_is_its_part_and_ring(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_handle_t h = {.vertex = vid(&f, 1, 1), .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_set_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(build(&f, true, &h, 1, &s, &d), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 1);
    const roi_t *r = &s.rois[0];
    uint32_t want[40];
    uint32_t nw = columns(&f, 0, 2, want);
    assert_int_equal(r->vertex_count, nw);
    assert_memory_equal(r->vertices, want, sizeof(uint32_t) * nw);
    nw = columns(&f, 3, 3, want);
    assert_int_equal(r->boundary_count, nw);
    assert_memory_equal(r->boundary, want, sizeof(uint32_t) * nw);
    assert_int_equal(r->handle_count, 1);
    assert_int_equal(r->handle_vertex_count, 1);
    assert_int_equal(r->handle_vertices[0], vid(&f, 1, 1));
    assert_int_equal(r->role[roi_local_of(r, vid(&f, 1, 1))], MT_SOLVER_HANDLE);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 1, 1))], 0);
    assert_int_equal(r->free_count, 11);
    assert_int_equal(r->part_count, 1);
    assert_int_equal(r->parts[0], 0);
    assert_false(r->bounded_by_radius);
    assert_int_equal(r->grown_rings, 0);
    /* Columns 0..3 hold 3×3 quads = 18 triangles. */
    assert_int_equal(r->face_count, 18);
    /* A boundary vertex keeps only its local neighbours: (3,1) has (2,0)? no:
     * its neighbours are (2,1), (2,0), (4,1), (4,2), (3,0), (3,2); local are
     * (2,1), (2,0), (3,0), (3,2). */
    uint32_t b = roi_local_of(r, vid(&f, 3, 1));
    assert_int_equal(r->nbr_offset[b + 1] - r->nbr_offset[b], 4);
    roi_set_free(&s);
    fixture_free(&f);
}

static void test_roi_two_handles_on_parts_apart_give_two_rois(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    /* Handle 0 on part 2, handle 1 on part 0: ROI order follows the handles. */
    roi_handle_t h[2] = {{.vertex = vid(&f, 8, 2)}, {.vertex = vid(&f, 1, 1)}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 2);
    uint32_t want[40];
    uint32_t nw = columns(&f, 6, 9, want);
    assert_int_equal(s.rois[0].vertex_count, nw);
    assert_memory_equal(s.rois[0].vertices, want, sizeof(uint32_t) * nw);
    nw = columns(&f, 5, 5, want);
    assert_int_equal(s.rois[0].boundary_count, nw);
    assert_memory_equal(s.rois[0].boundary, want, sizeof(uint32_t) * nw);
    nw = columns(&f, 0, 2, want);
    assert_int_equal(s.rois[1].vertex_count, nw);
    assert_memory_equal(s.rois[1].vertices, want, sizeof(uint32_t) * nw);
    assert_int_equal(s.rois[0].handle_request[0], 0);
    assert_int_equal(s.rois[1].handle_request[0], 1);
    assert_int_equal(s.handle_roi[0], 0);
    assert_int_equal(s.handle_roi[1], 1);
    roi_set_free(&s);
    fixture_free(&f);
}

static void test_roi_handles_on_touching_parts_share_one_roi(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_handle_t h[2] = {{.vertex = vid(&f, 4, 2)}, {.vertex = vid(&f, 1, 1)}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 1);
    const roi_t *r = &s.rois[0];
    uint32_t want[40];
    uint32_t nw = columns(&f, 0, 5, want);
    assert_int_equal(r->vertex_count, nw);
    assert_memory_equal(r->vertices, want, sizeof(uint32_t) * nw);
    nw = columns(&f, 6, 6, want);
    assert_int_equal(r->boundary_count, nw);
    assert_memory_equal(r->boundary, want, sizeof(uint32_t) * nw);
    assert_int_equal(r->handle_count, 2);
    assert_int_equal(r->part_count, 2);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 4, 2))], 0);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 1, 1))], 1);
    roi_set_free(&s);
    fixture_free(&f);
}

static void test_roi_two_handles_in_one_part(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_handle_t h[2] = {{.vertex = vid(&f, 7, 0)}, {.vertex = vid(&f, 9, 3)}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 1);
    assert_int_equal(s.rois[0].handle_count, 2);
    assert_int_equal(s.rois[0].vertex_count, 16);
    assert_int_equal(s.rois[0].boundary_count, 4);
    roi_set_free(&s);
    fixture_free(&f);
}

/* Handle radii that spill over make ROIs of parts that do not touch overlap:
 * they are merged rather than left to fight over a vertex. */
static void test_roi_spilling_handles_merge_their_rois(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    /* Both reach (4,1) at distance 2: the tie goes to handle 0. */
    roi_handle_t h[2] = {{.vertex = vid(&f, 2, 1), .radius = 2.0f},
                         {.vertex = vid(&f, 6, 1), .radius = 2.0f}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 1);
    const roi_t *r = &s.rois[0];
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 4, 1))], 0);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 5, 1))], 1);
    roi_set_free(&s);
    fixture_free(&f);
}

/* A handle whose radius reaches into the next part extends its ROI there. */
static void test_roi_handle_outside_its_part_extends_the_roi(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_handle_t h = {.vertex = vid(&f, 2, 1), .radius = 1.0f};
    roi_set_t s;
    assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
    check_invariants(&f, &s);
    const roi_t *r = &s.rois[0];
    /* Within 1 of (2,1): itself, (1,1), (3,1), (2,0), (2,2). */
    assert_int_equal(r->handle_vertex_count, 5);
    assert_int_equal(s.handle_size[0], 5);
    uint32_t l = roi_local_of(r, vid(&f, 3, 1));
    assert_int_equal(r->role[l], MT_SOLVER_HANDLE);
    assert_int_equal(r->vertex_count, 13); /* part 0 + (3,1) */
    /* The ring now also holds (4,1) and (4,2), the neighbours of (3,1). */
    assert_int_not_equal(roi_local_of(r, vid(&f, 4, 1)), MESH_NONE);
    assert_int_not_equal(roi_local_of(r, vid(&f, 4, 2)), MESH_NONE);
    assert_int_equal(r->role[roi_local_of(r, vid(&f, 4, 2))], MT_SOLVER_BOUNDARY);
    roi_set_free(&s);
    fixture_free(&f);
}

/* ---- handle radius ------------------------------------------------------------ */

/* The handle of `r` is c and the two other corners of a face of the mesh
 * that uses c: three points not on one line, a frame. */
static void assert_disc_is_a_face(const fixture_t *f, const roi_t *r, uint32_t c)
{
    assert_int_equal(r->handle_vertex_count, 3);
    assert_true(contains(r->handle_vertices, 3, c));
    bool face = false;
    for (uint32_t k = 0; k < f->t.face_count && !face; k++) {
        const uint32_t *q = f->t.faces + 3 * k;
        face = contains(r->handle_vertices, 3, q[0]) && contains(r->handle_vertices, 3, q[1]) &&
               contains(r->handle_vertices, 3, q[2]);
    }
    assert_true(face);
    for (uint32_t k = 0; k < 3; k++)
        assert_int_equal(r->role[roi_local_of(r, r->handle_vertices[k])], MT_SOLVER_HANDLE);
}

/* A frame needs three points off one line: a radius that holds the hit
 * vertex alone, or a row of vertices (a grid three times taller than wide:
 * radius 1.2 holds c and its two neighbours along x), adds a face of c, inside
 * c's part (a radius that spans adds nothing:
 * test_roi_handle_radius_selects_the_geodesic_ball), and
 * ROI_HANDLE_VERTEX_ONLY stays one vertex. */
static void test_roi_disc_always_spans_a_frame(void **state)
{
    (void)state;
    fixture_t f;
    strip3_spaced(&f, 3.0f);
    const uint32_t *part = f.p.part_of_vertex;
    uint32_t c = vid(&f, 4, 1);
    roi_set_t s;
    const float radii[] = {0.5f, 1.2f};
    for (size_t k = 0; k < 2; k++) {
        roi_handle_t h = {.vertex = c, .radius = radii[k]};
        assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
        check_invariants(&f, &s);
        const roi_t *r = &s.rois[0];
        if (k == 0) {
            assert_disc_is_a_face(&f, r, c);
        } else {
            /* The row (3,1) c (5,1) and the corners of a face of c off it. */
            uint32_t n = r->handle_vertex_count;
            assert_true(n == 4 || n == 5);
            assert_true(contains(r->handle_vertices, n, vid(&f, 3, 1)));
            assert_true(contains(r->handle_vertices, n, vid(&f, 5, 1)));
            uint32_t off = 0;
            for (uint32_t q = 0; q < n; q++)
                off += r->handle_vertices[q] / (f.nx + 1) != 1;
            assert_int_equal(off, n - 3);
        }
        for (uint32_t q = 0; q < r->handle_vertex_count; q++)
            assert_int_equal(part[r->handle_vertices[q]], part[c]);
        roi_set_free(&s);
    }
    /* (3,1) is at its part's edge: the face stays inside part 1. */
    roi_handle_t e = {.vertex = vid(&f, 3, 1), .radius = 0.5f};
    assert_int_equal(build(&f, true, &e, 1, &s, NULL), 0);
    assert_int_equal(s.rois[0].handle_vertex_count, 3);
    for (uint32_t q = 0; q < 3; q++)
        assert_int_equal(part[s.rois[0].handle_vertices[q]], 1);
    roi_set_free(&s);
    roi_handle_t one = {.vertex = c, .radius = ROI_HANDLE_VERTEX_ONLY};
    assert_int_equal(build(&f, true, &one, 1, &s, NULL), 0);
    assert_int_equal(s.rois[0].handle_vertex_count, 1);
    roi_set_free(&s);
    fixture_free(&f);
}

static void test_roi_handle_radius_selects_the_geodesic_ball(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    double *dist = malloc(sizeof(double) * f.t.welded_count);
    assert_non_null(dist);
    uint32_t c = vid(&f, 4, 1);
    assert_int_equal(geodesic_dijkstra(&f.t, f.m.positions, c, dist), 0);
    const float radii[] = {0.5f, 1.0f, 1.5f, 2.2f, 3.1f};
    for (size_t k = 0; k < sizeof radii / sizeof radii[0]; k++) {
        roi_handle_t h = {.vertex = c, .radius = radii[k]};
        roi_set_t s;
        assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
        check_invariants(&f, &s);
        const roi_t *r = &s.rois[0];
        /* A radius that holds c alone spans no frame: the disc is c and the
         * other corners of one of its faces (checked below). */
        uint32_t alone = 0;
        for (uint32_t v = 0; v < f.t.welded_count; v++)
            alone += dist[v] <= (double)radii[k];
        if (alone == 1) {
            assert_disc_is_a_face(&f, r, c);
            roi_set_free(&s);
            continue;
        }
        uint32_t want = 0;
        for (uint32_t v = 0; v < f.t.welded_count; v++) {
            bool in = dist[v] <= (double)radii[k];
            want += in;
            uint32_t l = roi_local_of(r, v);
            assert_int_equal(in, l != MESH_NONE && r->role[l] == MT_SOLVER_HANDLE);
        }
        assert_int_equal(r->handle_vertex_count, want);
        assert_int_equal(s.handle_size[0], want);
        roi_set_free(&s);
    }
    /* Radius 1.5 on the unit grid: 4 axis neighbours + the 2 diagonal ones (√2). */
    roi_handle_t h = {.vertex = c, .radius = 1.5f};
    roi_set_t s;
    assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
    assert_int_equal(s.handle_size[0], 7);
    roi_set_free(&s);
    /* The default, 2% of the diagonal (√90 · 0.02 ≈ 0.19), holds the vertex
     * alone, which spans no frame: the disc takes one of its faces;
     * ROI_HANDLE_VERTEX_ONLY keeps the vertex alone. */
    h.radius = 0.0f;
    assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
    assert_int_equal(s.handle_size[0], 3);
    assert_disc_is_a_face(&f, &s.rois[0], c);
    assert_float_equal(s.handle_radius, 0.02f * sqrtf(90.0f), 1e-6f);
    roi_set_free(&s);
    h.radius = ROI_HANDLE_VERTEX_ONLY;
    assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
    assert_int_equal(s.handle_size[0], 1);
    roi_set_free(&s);
    /* A default from the descriptor. */
    h.radius = 0.0f;
    roi_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .parts = &f.p,
                       .handles = &h, .handle_count = 1, .handle_radius = 1.2f};
    assert_int_equal(roi_set_build(&desc, &s, NULL), 0);
    assert_int_equal(s.handle_size[0], 5);
    roi_set_free(&s);
    free(dist);
    fixture_free(&f);
}

static void test_roi_overlapping_handles_split_by_nearest(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_handle_t h[2] = {{.vertex = vid(&f, 3, 1), .radius = 3.0f},
                         {.vertex = vid(&f, 5, 1), .radius = 3.0f}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    const roi_t *r = &s.rois[0];
    /* (4,1) is at 1 from both: the lower handle takes it; (5,2) is nearer to 1. */
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 4, 1))], 0);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 5, 2))], 1);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 3, 1))], 0);
    assert_int_equal(r->handle_of[roi_local_of(r, vid(&f, 5, 1))], 1);
    roi_set_free(&s);
    fixture_free(&f);
}

/* ---- ill-posed cases ------------------------------------------------------------ */

static void check_ball(const fixture_t *f, const roi_t *r, const uint32_t *src, uint32_t ns,
                       double radius)
{
    /* ROI vertices = every vertex within `radius` of the nearest source. */
    double *dist = malloc(sizeof(double) * f->t.welded_count);
    double *best = malloc(sizeof(double) * f->t.welded_count);
    assert_non_null(dist);
    assert_non_null(best);
    for (uint32_t v = 0; v < f->t.welded_count; v++)
        best[v] = INFINITY;
    for (uint32_t k = 0; k < ns; k++) {
        assert_int_equal(geodesic_dijkstra(&f->t, f->m.positions, src[k], dist), 0);
        for (uint32_t v = 0; v < f->t.welded_count; v++)
            best[v] = fmin(best[v], dist[v]);
    }
    for (uint32_t v = 0; v < f->t.welded_count; v++)
        assert_int_equal(best[v] <= radius + 1e-9,
                         contains(r->vertices, r->vertex_count, v));
    free(dist);
    free(best);
}

static void test_roi_whole_mesh_part_is_bounded_by_a_radius(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    partition_result_free(&f.p);
    uint32_t part[40] = {0};
    set_parts(&f, part, 1);
    uint32_t c = vid(&f, 4, 1);
    /* The vertex alone, so that the ball is around c (a default disc would be
     * c and a face's corners, and the ball around them). */
    roi_handle_t h = {.vertex = c, .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_set_t s;
    assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 1);
    const roi_t *r = &s.rois[0];
    assert_true(r->bounded_by_radius);
    assert_true(r->boundary_count > 0);
    /* The default fallback: 25% of the diagonal, ≈ 2.37. */
    assert_float_equal(r->bound_radius, 0.25f * sqrtf(90.0f), 1e-5f);
    check_ball(&f, r, &c, 1, r->bound_radius);
    roi_set_free(&s);
    /* A fallback larger than the mesh: half the farthest distance, still a ring. */
    roi_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .parts = &f.p,
                       .handles = &h, .handle_count = 1, .fallback_radius = 100.0f};
    assert_int_equal(roi_set_build(&desc, &s, NULL), 0);
    check_invariants(&f, &s);
    r = &s.rois[0];
    assert_true(r->bounded_by_radius);
    double *dist = malloc(sizeof(double) * f.t.welded_count);
    assert_non_null(dist);
    assert_int_equal(geodesic_dijkstra(&f.t, f.m.positions, c, dist), 0);
    double dmax = 0;
    for (uint32_t v = 0; v < f.t.welded_count; v++)
        dmax = fmax(dmax, dist[v]);
    assert_float_equal(r->bound_radius, 0.5 * dmax, 1e-5);
    check_ball(&f, r, &c, 1, 0.5 * dmax);
    free(dist);
    roi_set_free(&s);
    fixture_free(&f);
}

static void test_roi_without_parts_is_a_geodesic_ball(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    uint32_t c[2] = {vid(&f, 1, 1), vid(&f, 8, 2)};
    roi_handle_t h[2] = {{.vertex = c[0], .radius = ROI_HANDLE_VERTEX_ONLY},
                         {.vertex = c[1], .radius = ROI_HANDLE_VERTEX_ONLY}};
    roi_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .handles = h,
                       .handle_count = 2, .fallback_radius = 2.0f};
    roi_set_t s;
    assert_int_equal(roi_set_build(&desc, &s, NULL), 0);
    check_invariants(&f, &s);
    /* Two balls of radius 2 seven columns apart: separate. */
    assert_int_equal(s.count, 2);
    for (uint32_t k = 0; k < 2; k++) {
        assert_true(s.rois[k].bounded_by_radius);
        assert_int_equal(s.rois[k].part_count, 0);
        check_ball(&f, &s.rois[k], &c[k], 1, 2.0);
    }
    roi_set_free(&s);
    /* Balls that meet become one ROI. */
    desc.fallback_radius = 4.0f;
    assert_int_equal(roi_set_build(&desc, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 1);
    assert_int_equal(s.rois[0].handle_count, 2);
    roi_set_free(&s);
    fixture_free(&f);
}

/* Two separate grids, one part each (a part = a whole component). */
static void test_roi_handles_on_two_components(void **state)
{
    (void)state;
    fixture_t f;
    memset(&f, 0, sizeof f);
    f.nx = 4, f.ny = 4;
    assert_int_equal(mesh_alloc(&f.m, 50, 64), 0);
    mt_test_grid(4, 4, 1.0f, 1.0f, 0.0f, f.m.positions, f.m.faces, 0);
    mt_test_grid(4, 4, 1.0f, 1.0f, 10.0f, f.m.positions + 3 * 25, f.m.faces + 3 * 32, 25);
    assert_int_equal(mesh_topology_build(&f.m, &f.t), 0);
    assert_int_equal(f.t.component_count, 2);
    uint32_t part[50];
    for (uint32_t v = 0; v < 50; v++)
        part[v] = v < 25 ? 0 : 1;
    set_parts(&f, part, 2);
    assert_int_equal(f.p.adjacency_count, 0);
    uint32_t c[2] = {12, 25 + 12};
    roi_handle_t h[2] = {{.vertex = c[0], .radius = ROI_HANDLE_VERTEX_ONLY},
                         {.vertex = c[1], .radius = ROI_HANDLE_VERTEX_ONLY}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 2);
    for (uint32_t k = 0; k < 2; k++) {
        const roi_t *r = &s.rois[k];
        assert_true(r->bounded_by_radius);
        for (uint32_t i = 0; i < r->n; i++)
            assert_int_equal(f.t.component[r->welded[i]], f.t.component[c[k]]);
        check_ball(&f, r, &c[k], 1, r->bound_radius);
    }
    roi_set_free(&s);
    /* A handle radius that covers a whole component is halved: (2,2) is the
     * centre of a 4×4 grid, the farthest corners are 4 away, so the handle
     * keeps the vertices within 2. */
    roi_handle_t big = {.vertex = c[0], .radius = 100.0f};
    assert_int_equal(build(&f, true, &big, 1, &s, NULL), 0);
    check_invariants(&f, &s);
    uint32_t within2 = 0;
    double *dist = malloc(sizeof(double) * f.t.welded_count);
    assert_non_null(dist);
    assert_int_equal(geodesic_dijkstra(&f.t, f.m.positions, c[0], dist), 0);
    for (uint32_t v = 0; v < f.t.welded_count; v++)
        within2 += dist[v] <= 2.0;
    free(dist);
    assert_int_equal(s.handle_size[0], within2);
    assert_true(within2 < 25);
    roi_set_free(&s);
    /* Same without a partition. */
    assert_int_equal(build(&f, false, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    assert_int_equal(s.count, 2);
    roi_set_free(&s);
    fixture_free(&f);
}

/* A tiny part swallowed by the handle radius: the ROI grows by a ring. */
static void test_roi_handle_without_free_vertices_grows(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    partition_result_free(&f.p);
    uint32_t part[40];
    for (uint32_t v = 0; v < 40; v++)
        part[v] = 0;
    part[vid(&f, 4, 1)] = 1; /* a one-vertex part */
    set_parts(&f, part, 2);
    roi_handle_t h = {.vertex = vid(&f, 4, 1)};
    roi_set_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(build(&f, true, &h, 1, &s, &d), 0);
    check_invariants(&f, &s);
    const roi_t *r = &s.rois[0];
    assert_int_equal(r->grown_rings, 1);
    assert_int_equal(r->vertex_count, 7); /* the vertex and its 6 neighbours */
    assert_int_equal(r->free_count, 6);
    roi_set_free(&s);
    fixture_free(&f);
}

/* A handle walled in by other handles can never get a free vertex. */
static void test_roi_walled_in_handle_is_refused(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    uint32_t c = vid(&f, 4, 1);
    roi_handle_t h[7];
    h[0] = (roi_handle_t){.vertex = c, .radius = ROI_HANDLE_VERTEX_ONLY};
    for (uint32_t k = 0; k < 6; k++)
        h[k + 1] = (roi_handle_t){.vertex = f.t.vv[f.t.vv_offset[c] + k],
                                  .radius = ROI_HANDLE_VERTEX_ONLY};
    assert_int_equal(f.t.vv_offset[c + 1] - f.t.vv_offset[c], 6);
    roi_set_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(build(&f, true, h, 7, &s, &d), MT_ERR_EMPTY);
    assert_non_null(strstr(d.msg, "handle 0"));
    assert_non_null(strstr(d.msg, "no free vertex"));
    assert_int_equal(s.count, 0);
    assert_null(s.rois);
    /* A single triangle held entirely by one handle. */
    fixture_t g;
    memset(&g, 0, sizeof g);
    assert_int_equal(mesh_alloc(&g.m, 3, 1), 0);
    const float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    memcpy(g.m.positions, tri, sizeof tri);
    g.m.faces[0] = 0, g.m.faces[1] = 1, g.m.faces[2] = 2;
    assert_int_equal(mesh_topology_build(&g.m, &g.t), 0);
    roi_handle_t one = {.vertex = 0, .radius = 5.0f};
    memset(&d, 0, sizeof d);
    assert_int_equal(build(&g, false, &one, 1, &s, &d), MT_ERR_EMPTY);
    assert_non_null(strstr(d.msg, "handle 0"));
    fixture_free(&g);
    fixture_free(&f);
}

static void test_roi_rejects_bad_input(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_set_t s;
    mt_diag_t d = {{0}};
    roi_handle_t h = {.vertex = 40};
    assert_int_equal(build(&f, true, &h, 1, &s, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "out of range"));
    assert_int_equal(build(&f, true, &h, 0, &s, &d), MT_ERR_EMPTY);
    roi_handle_t two[2] = {{.vertex = 3}, {.vertex = 3}};
    assert_int_equal(build(&f, true, two, 2, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "same"));
    h.vertex = 3;
    h.radius = NAN;
    assert_int_equal(build(&f, true, &h, 1, &s, &d), MT_ERR_INVALID);
    h.radius = 0.0f;
    roi_desc_t desc = {.topology = &f.t, .positions = f.m.positions, .handles = &h,
                       .handle_count = 1, .handle_radius = -1.0f};
    assert_int_equal(roi_set_build(&desc, &s, &d), MT_ERR_INVALID);
    assert_int_equal(roi_set_build(NULL, &s, &d), MT_ERR_INVALID);
    assert_int_equal(roi_set_build(&desc, NULL, &d), MT_ERR_INVALID);
    desc.handle_radius = 0.0f;
    desc.topology = NULL;
    assert_int_equal(roi_set_build(&desc, &s, &d), MT_ERR_INVALID);
    /* A partition of another mesh. */
    f.p.vertex_count = 39;
    assert_int_equal(build(&f, true, &h, 1, &s, &d), MT_ERR_INVALID);
    f.p.vertex_count = 40;
    f.p.part_of_vertex[7] = 99;
    assert_int_equal(build(&f, true, &h, 1, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "part 99"));
    f.p.part_of_vertex[7] = 0;
    f.p.adjacency[0] = 17;
    assert_int_equal(build(&f, true, &h, 1, &s, &d), MT_ERR_INVALID);
    fixture_free(&f);
    /* A vertex no face uses. */
    fixture_t g;
    memset(&g, 0, sizeof g);
    assert_int_equal(mesh_alloc(&g.m, 4, 1), 0);
    const float p[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5};
    memcpy(g.m.positions, p, sizeof p);
    g.m.faces[0] = 0, g.m.faces[1] = 1, g.m.faces[2] = 2;
    assert_int_equal(mesh_topology_build(&g.m, &g.t), 0);
    h.vertex = g.t.weld[3];
    assert_int_equal(build(&g, false, &h, 1, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "no face"));
    fixture_free(&g);
    /* Free is NULL-safe and idempotent. */
    roi_set_free(NULL);
    roi_set_t z = {0};
    roi_set_free(&z);
    roi_set_free(&z);
}

/* ---- results back to the mesh ------------------------------------------------- */

static void test_roi_apply_keeps_outside_bit_identical(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    /* Positions with bits that a careless round trip would change. */
    for (uint32_t i = 0; i < 40; i++)
        f.m.positions[3 * i + 2] = 0.1f * (float)i + 1e-7f;
    mesh_topology_free(&f.t);
    assert_int_equal(mesh_topology_build(&f.m, &f.t), 0);
    roi_handle_t h[2] = {{.vertex = vid(&f, 8, 2)}, {.vertex = vid(&f, 1, 1)}};
    roi_set_t s;
    assert_int_equal(build(&f, true, h, 2, &s, NULL), 0);
    check_invariants(&f, &s);
    float *solved[2];
    for (uint32_t r = 0; r < s.count; r++) {
        solved[r] = malloc(sizeof(float) * 3 * s.rois[r].n);
        assert_non_null(solved[r]);
        for (uint32_t i = 0; i < 3 * s.rois[r].n; i++)
            solved[r][i] = s.rois[r].rest[i] + 5.0f;
    }
    float *pos = malloc(sizeof(float) * 120);
    assert_non_null(pos);
    memcpy(pos, f.m.positions, sizeof(float) * 120);
    assert_int_equal(roi_set_apply(&s, &f.t, (const float *const *)solved, pos), 0);
    for (uint32_t j = 0; j <= 3; j++)
        for (uint32_t i = 0; i <= 9; i++) {
            uint32_t v = vid(&f, i, j);
            bool moved = i <= 2 || i >= 6;
            if (moved) {
                for (int c = 0; c < 3; c++)
                    assert_true(pos[3 * v + c] == f.m.positions[3 * v + c] + 5.0f);
            } else {
                /* Part 1 and the rings (columns 3 and 5): untouched, bit for bit. */
                assert_memory_equal(pos + 3 * v, f.m.positions + 3 * v, sizeof(float) * 3);
            }
        }
    assert_int_equal(roi_set_apply(&s, &f.t, NULL, pos), MT_ERR_INVALID);
    assert_int_equal(roi_set_apply(NULL, &f.t, (const float *const *)solved, pos), MT_ERR_INVALID);
    /* Handle error: zero at the targets, the offset when the solution is off. */
    float t[6] = {5, 5, 5, 5, 5, 5}, tl[3];
    roi_gather_translations(&s.rois[1], t, tl);
    assert_float_equal(roi_handle_error(&s.rois[1], tl, solved[1]), 0.0, 1e-6);
    tl[0] = 4.0f;
    assert_float_equal(roi_handle_error(&s.rois[1], tl, solved[1]), 1.0, 1e-6);
    for (uint32_t r = 0; r < s.count; r++)
        free(solved[r]);
    free(pos);
    roi_set_free(&s);
    fixture_free(&f);
}

/* Duplicated positions (a seam) weld into one vertex: they are one ROI
 * vertex, and apply moves every copy the same way. */
static void test_roi_welded_duplicates_move_together(void **state)
{
    (void)state;
    /* Two 3×3-quad grids side by side, the second's first column duplicating
     * the first's last column (same positions, other indices). */
    fixture_t f;
    memset(&f, 0, sizeof f);
    f.nx = 3, f.ny = 3;
    assert_int_equal(mesh_alloc(&f.m, 32, 36), 0);
    mt_test_grid(3, 3, 1.0f, 1.0f, 0.0f, f.m.positions, f.m.faces, 0);
    mt_test_grid(3, 3, 1.0f, 1.0f, 3.0f, f.m.positions + 3 * 16, f.m.faces + 3 * 18, 16);
    assert_int_equal(mesh_topology_build(&f.m, &f.t), 0);
    assert_int_equal(f.t.welded_count, 28);
    assert_int_equal(f.t.component_count, 1);
    /* Parts by x: x < 3 part 0, else part 1 (per welded vertex). */
    uint32_t part[28];
    for (uint32_t w = 0; w < 28; w++)
        part[w] = f.m.positions[3 * f.t.welded_rep[w]] < 2.5f ? 0 : 1;
    set_parts(&f, part, 2);
    /* Grab input vertex 16 + 4 = (0,1) of the second grid, a duplicate of (3,1). */
    uint32_t dup = 16 + 4, orig = 1 * 4 + 3;
    assert_int_equal(f.t.weld[dup], f.t.weld[orig]);
    roi_handle_t h = {.vertex = f.t.weld[dup], .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_set_t s;
    assert_int_equal(build(&f, true, &h, 1, &s, NULL), 0);
    check_invariants(&f, &s);
    const roi_t *r = &s.rois[0];
    /* Part 1 = x in {3,4,5,6}: 16 welded vertices; ring = x == 2. */
    assert_int_equal(r->vertex_count, 16);
    assert_int_equal(r->boundary_count, 4);
    float *solved = malloc(sizeof(float) * 3 * r->n);
    assert_non_null(solved);
    for (uint32_t i = 0; i < r->n; i++)
        for (int c = 0; c < 3; c++)
            solved[3 * i + c] = r->rest[3 * i + c] + (float)(i + 1) * 0.25f;
    float pos[96];
    memcpy(pos, f.m.positions, sizeof pos);
    const float *const sv[1] = {solved};
    assert_int_equal(roi_set_apply(&s, &f.t, sv, pos), 0);
    for (uint32_t i = 0; i < 32; i++) {
        for (uint32_t k = 0; k < 32; k++)
            if (f.t.weld[i] == f.t.weld[k])
                assert_memory_equal(pos + 3 * i, pos + 3 * k, sizeof(float) * 3);
        bool moved = s.roi_of[f.t.weld[i]] != MESH_NONE;
        assert_int_equal(moved, f.m.positions[3 * i] > 2.5f);
        if (!moved)
            assert_memory_equal(pos + 3 * i, f.m.positions + 3 * i, sizeof(float) * 3);
    }
    assert_true(pos[3 * dup] != f.m.positions[3 * dup]);
    free(solved);
    roi_set_free(&s);
    fixture_free(&f);
}

static void test_roi_is_deterministic(void **state)
{
    (void)state;
    fixture_t f;
    strip3(&f);
    roi_handle_t h[3] = {{.vertex = vid(&f, 8, 2), .radius = 1.3f},
                         {.vertex = vid(&f, 1, 1)},
                         {.vertex = vid(&f, 4, 0), .radius = 1.0f}};
    roi_set_t a, b;
    assert_int_equal(build(&f, true, h, 3, &a, NULL), 0);
    assert_int_equal(build(&f, true, h, 3, &b, NULL), 0);
    check_invariants(&f, &a);
    assert_int_equal(a.count, b.count);
    for (uint32_t r = 0; r < a.count; r++) {
        const roi_t *x = &a.rois[r], *y = &b.rois[r];
        assert_int_equal(x->n, y->n);
        assert_memory_equal(x->welded, y->welded, sizeof(uint32_t) * x->n);
        assert_memory_equal(x->role, y->role, x->n);
        assert_memory_equal(x->handle_of, y->handle_of, sizeof(uint32_t) * x->n);
        assert_int_equal(x->face_count, y->face_count);
        assert_memory_equal(x->faces, y->faces, sizeof(uint32_t) * 3 * x->face_count);
        assert_memory_equal(x->nbr, y->nbr, sizeof(uint32_t) * x->nbr_offset[x->n]);
    }
    roi_set_free(&a);
    roi_set_free(&b);
    fixture_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roi_one_handle_is_its_part_and_ring),
        cmocka_unit_test(test_roi_two_handles_on_parts_apart_give_two_rois),
        cmocka_unit_test(test_roi_handles_on_touching_parts_share_one_roi),
        cmocka_unit_test(test_roi_two_handles_in_one_part),
        cmocka_unit_test(test_roi_spilling_handles_merge_their_rois),
        cmocka_unit_test(test_roi_handle_outside_its_part_extends_the_roi),
        cmocka_unit_test(test_roi_handle_radius_selects_the_geodesic_ball),
        cmocka_unit_test(test_roi_disc_always_spans_a_frame),
        cmocka_unit_test(test_roi_overlapping_handles_split_by_nearest),
        cmocka_unit_test(test_roi_whole_mesh_part_is_bounded_by_a_radius),
        cmocka_unit_test(test_roi_without_parts_is_a_geodesic_ball),
        cmocka_unit_test(test_roi_handles_on_two_components),
        cmocka_unit_test(test_roi_handle_without_free_vertices_grows),
        cmocka_unit_test(test_roi_walled_in_handle_is_refused),
        cmocka_unit_test(test_roi_rejects_bad_input),
        cmocka_unit_test(test_roi_apply_keeps_outside_bit_identical),
        cmocka_unit_test(test_roi_welded_duplicates_move_together),
        cmocka_unit_test(test_roi_is_deterministic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
