/* The ROI tests' fixtures: grids, parts, and the invariants every ROI keeps (roi_fixtures.h). */
#include "roi_fixtures.h"

#include "helpers.h"

#include "core/error.h"
#include "mesh/geodesic.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


uint32_t vid(const fixture_t *f, uint32_t i, uint32_t j) { return j * (f->nx + 1) + i; }

/* Parts given per welded vertex; adjacency computed from the mesh edges, as
 * partition_merge defines it (two parts touch when an edge joins them). */
void set_parts(fixture_t *f, const uint32_t *part_of_welded, uint32_t part_count)
{
    partition_result_t *p = &f->p;
    uint32_t n = f->t.welded_count;
    p->vertex_count = n;
    p->part_count = part_count;
    p->part_of_vertex = malloc(sizeof(uint32_t) * n);
    assert_non_null(p->part_of_vertex);
    memcpy(p->part_of_vertex, part_of_welded, sizeof(uint32_t) * n);
    bool *touch = calloc((size_t)part_count * part_count, 1);
    assert_non_null(touch);
    for (uint32_t v = 0; v < n; v++)
        for (uint32_t k = f->t.vv_offset[v]; k < f->t.vv_offset[v + 1]; k++) {
            uint32_t a = part_of_welded[v], b = part_of_welded[f->t.vv[k]];
            if (a != b && a != MESH_NONE && b != MESH_NONE)
                touch[a * part_count + b] = true;
        }
    p->adjacency = malloc(sizeof(uint32_t) * 2 * part_count * part_count + 8);
    assert_non_null(p->adjacency);
    for (uint32_t a = 0; a < part_count; a++)
        for (uint32_t b = a + 1; b < part_count; b++)
            if (touch[a * part_count + b]) {
                p->adjacency[2 * p->adjacency_count] = a;
                p->adjacency[2 * p->adjacency_count + 1] = b;
                p->adjacency_count++;
            }
    free(touch);
}

/* A 9×3 grid (10×4 vertices, rows `sy` apart) split into three parts in a
 * row by column: part 0 = columns 0..2, part 1 = columns 3..5, part 2 =
 * columns 6..9. strip3: the unit grid. */
void strip3_spaced(fixture_t *f, float sy)
{
    memset(f, 0, sizeof *f);
    f->nx = 9, f->ny = 3;
    assert_int_equal(mesh_alloc(&f->m, 40, 54), 0);
    mt_test_grid(9, 3, 1.0f, sy, 0.0f, f->m.positions, f->m.faces, 0);
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
    uint32_t part[40];
    for (uint32_t j = 0; j <= 3; j++)
        for (uint32_t i = 0; i <= 9; i++)
            part[vid(f, i, j)] = i <= 2 ? 0 : i <= 5 ? 1 : 2;
    set_parts(f, part, 3);
}

void strip3(fixture_t *f) { strip3_spaced(f, 1.0f); }

void fixture_free(fixture_t *f)
{
    partition_result_free(&f->p);
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
}

int build(const fixture_t *f, bool with_parts, const roi_handle_t *h, uint32_t hc,
                 roi_set_t *s, mt_diag_t *d)
{
    roi_desc_t desc = {
        .topology = &f->t,
        .positions = f->m.positions,
        .parts = with_parts ? &f->p : NULL,
        .handles = h,
        .handle_count = hc,
    };
    return roi_set_build(&desc, s, d);
}

bool contains(const uint32_t *a, uint32_t n, uint32_t x)
{
    for (uint32_t i = 0; i < n; i++)
        if (a[i] == x)
            return true;
    return false;
}

/* The invariants every ROI must keep, whatever the case (solver_abi.h). */
void check_invariants(const fixture_t *f, const roi_set_t *s)
{
    const mesh_topology_t *t = &f->t;
    assert_true(s->count >= 1);
    uint32_t *seen = calloc(t->welded_count, sizeof(uint32_t));
    assert_non_null(seen);
    for (uint32_t r = 0; r < s->count; r++) {
        const roi_t *roi = &s->rois[r];
        assert_int_equal(roi->n, roi->vertex_count + roi->boundary_count);
        assert_true(roi->boundary_count > 0);
        assert_true(roi->free_count > 0);
        assert_int_equal(roi->vertex_count, roi->free_count + roi->handle_vertex_count);
        assert_int_equal(roi->view.n, roi->n);
        assert_ptr_equal(roi->view.rest, roi->rest);
        assert_int_equal(roi->view.handle_count, roi->handle_count);
        for (uint32_t i = 0; i + 1 < roi->n; i++)
            assert_true(roi->welded[i] < roi->welded[i + 1]);
        for (uint32_t i = 0; i + 1 < roi->vertex_count; i++)
            assert_true(roi->vertices[i] < roi->vertices[i + 1]);
        for (uint32_t i = 0; i + 1 < roi->boundary_count; i++)
            assert_true(roi->boundary[i] < roi->boundary[i + 1]);
        uint32_t handles = 0;
        bool *has_free_nbr = calloc(roi->handle_count, 1);
        assert_non_null(has_free_nbr);
        for (uint32_t i = 0; i < roi->n; i++) {
            uint32_t w = roi->welded[i];
            assert_int_equal(roi_local_of(roi, w), i);
            assert_memory_equal(roi->rest + 3 * i, f->m.positions + 3 * t->welded_rep[w],
                                sizeof(float) * 3);
            bool is_b = contains(roi->boundary, roi->boundary_count, w);
            bool is_v = contains(roi->vertices, roi->vertex_count, w);
            assert_true(is_b != is_v);
            if (is_b) {
                assert_int_equal(roi->role[i], MT_SOLVER_BOUNDARY);
                assert_int_equal(roi->handle_of[i], UINT32_MAX);
                assert_int_equal(s->roi_of[w], MESH_NONE);
                /* A ring vertex: it touches the ROI. */
                bool touches = false;
                for (uint32_t k = roi->nbr_offset[i]; k < roi->nbr_offset[i + 1]; k++)
                    touches |= roi->role[roi->nbr[k]] != MT_SOLVER_BOUNDARY;
                assert_true(touches);
            } else {
                assert_int_equal(s->roi_of[w], r);
                assert_int_equal(s->local_of[w], i);
                assert_int_equal(seen[w], 0);
                seen[w] = 1;
                /* The whole 1-ring is local and the row is the mapped vv row. */
                uint32_t deg = t->vv_offset[w + 1] - t->vv_offset[w];
                assert_int_equal(roi->nbr_offset[i + 1] - roi->nbr_offset[i], deg);
                for (uint32_t k = 0; k < deg; k++)
                    assert_int_equal(roi->welded[roi->nbr[roi->nbr_offset[i] + k]],
                                     t->vv[t->vv_offset[w] + k]);
                if (roi->role[i] == MT_SOLVER_HANDLE) {
                    assert_true(roi->handle_of[i] < roi->handle_count);
                    assert_true(contains(roi->handle_vertices, roi->handle_vertex_count, w));
                    handles++;
                    for (uint32_t k = roi->nbr_offset[i]; k < roi->nbr_offset[i + 1]; k++)
                        if (roi->role[roi->nbr[k]] == MT_SOLVER_FREE)
                            has_free_nbr[roi->handle_of[i]] = true;
                } else {
                    assert_int_equal(roi->role[i], MT_SOLVER_FREE);
                    assert_int_equal(roi->handle_of[i], UINT32_MAX);
                }
            }
            for (uint32_t k = roi->nbr_offset[i]; k + 1 < roi->nbr_offset[i + 1]; k++)
                assert_true(roi->nbr[k] < roi->nbr[k + 1]);
        }
        assert_int_equal(handles, roi->handle_vertex_count);
        for (uint32_t h = 0; h < roi->handle_count; h++) {
            assert_true(has_free_nbr[h]);
            uint32_t req = roi->handle_request[h];
            assert_int_equal(s->handle_roi[req], r);
            assert_int_equal(s->handle_local[req], h);
            if (h)
                assert_true(roi->handle_request[h - 1] < req);
        }
        free(has_free_nbr);
        /* Faces: exactly the topology's non-degenerate faces with three local corners. */
        uint32_t want = 0;
        for (uint32_t fc = 0; fc < t->face_count; fc++) {
            const uint32_t *q = t->faces + 3 * fc;
            if (q[0] == q[1] || q[1] == q[2] || q[0] == q[2])
                continue;
            want += roi_local_of(roi, q[0]) != MESH_NONE && roi_local_of(roi, q[1]) != MESH_NONE &&
                    roi_local_of(roi, q[2]) != MESH_NONE;
        }
        assert_int_equal(roi->face_count, want);
        for (uint32_t fc = 0; fc < roi->face_count; fc++)
            for (int c = 0; c < 3; c++)
                assert_true(roi->faces[3 * fc + c] < roi->n);
    }
    for (uint32_t h = 0; h < s->handle_count; h++)
        assert_true(s->handle_size[h] >= 1);
    free(seen);
}

/* Welded ids of the columns i0..i1 of the grid, ascending. */
uint32_t columns(const fixture_t *f, uint32_t i0, uint32_t i1, uint32_t *out)
{
    uint32_t n = 0;
    for (uint32_t j = 0; j <= f->ny; j++)
        for (uint32_t i = i0; i <= i1; i++)
            out[n++] = vid(f, i, j);
    return n;
}

