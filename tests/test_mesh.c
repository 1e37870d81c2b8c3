/* Unit tests for src/mesh: mesh arrays (mesh.c) and welded topology (topology.c). */
#include "helpers.h"

#include "core/error.h"
#include "mesh/mesh.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- fixtures ------------------------------------------------------------ */

static mesh_t make_mesh(const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf)
{
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, nv, nf), 0);
    if (nv)
        memcpy(m.positions, pos, sizeof(float) * 3 * nv);
    if (nf)
        memcpy(m.faces, faces, sizeof(uint32_t) * 3 * nf);
    return m;
}

/* Unit corner tetrahedron, faces counter-clockwise seen from outside. */
static const float tet_pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
static const uint32_t tet_faces[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

/* Unit cube as 6 separate quads (24 vertices, 12 triangles), outward. */
static const float cube24_pos[] = {
    0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0, 0, /* -z */
    0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1, /* +z */
    0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, /* -y */
    0, 1, 0, 0, 1, 1, 1, 1, 1, 1, 1, 0, /* +y */
    0, 0, 0, 0, 0, 1, 0, 1, 1, 0, 1, 0, /* -x */
    1, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, /* +x */
};

static mesh_t make_cube24(void)
{
    uint32_t f[36];
    for (uint32_t q = 0; q < 6; q++) {
        uint32_t b = 4 * q;
        uint32_t tri[6] = {b, b + 1, b + 2, b, b + 2, b + 3};
        memcpy(f + 6 * q, tri, sizeof tri);
    }
    return make_mesh(cube24_pos, 24, f, 12);
}

/* Grid of n×n vertices in the z=0 plane, each quad split along the same
 * diagonal; with `wrap` the indices wrap around in both directions (a torus). */
static mesh_t make_grid(uint32_t n, bool wrap)
{
    uint32_t cells = wrap ? n : n - 1;
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, n * n, 2 * cells * cells), 0);
    for (uint32_t j = 0; j < n; j++)
        for (uint32_t i = 0; i < n; i++) {
            float *p = m.positions + 3 * (j * n + i);
            p[0] = (float)i;
            p[1] = (float)j;
            p[2] = 0.0f;
        }
    uint32_t *f = m.faces;
    for (uint32_t j = 0; j < cells; j++)
        for (uint32_t i = 0; i < cells; i++) {
            uint32_t i1 = (i + 1) % n, j1 = (j + 1) % n;
            uint32_t a = j * n + i, b = j * n + i1, c = j1 * n + i1, d = j1 * n + i;
            *f++ = a, *f++ = b, *f++ = c;
            *f++ = a, *f++ = c, *f++ = d;
        }
    return m;
}

static bool row_contains(const uint32_t *off, const uint32_t *val, uint32_t v, uint32_t x)
{
    uint32_t lo = off[v], hi = off[v + 1];
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (val[mid] == x)
            return true;
        if (val[mid] < x)
            lo = mid + 1;
        else
            hi = mid;
    }
    return false;
}

static uint32_t key_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u == 0x80000000u ? 0u : u;
}

static bool same_position(const float *p, uint32_t a, uint32_t b)
{
    for (int k = 0; k < 3; k++)
        if (key_bits(p[3 * a + k]) != key_bits(p[3 * b + k]))
            return false;
    return true;
}

/* Structural invariants every topology must satisfy, checked independently of
 * the build (so they catch a broken build even where no hand answer is given). */
static void check_invariants(const mesh_t *m, const mesh_topology_t *t)
{
    uint32_t w = t->welded_count;
    assert_int_equal(t->vertex_count, m->vertex_count);
    assert_int_equal(t->face_count, m->face_count);

    /* Welding: maps into range, rep is the smallest member, reps ascend
     * (first-occurrence numbering), equal positions, distinct across ids. */
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        assert_true(t->weld[i] < w);
        assert_true(t->welded_rep[t->weld[i]] <= i);
        assert_true(same_position(m->positions, i, t->welded_rep[t->weld[i]]));
    }
    for (uint32_t id = 0; id < w; id++) {
        assert_int_equal(t->weld[t->welded_rep[id]], id);
        if (id > 0)
            assert_true(t->welded_rep[id - 1] < t->welded_rep[id]);
    }
    for (uint32_t k = 0; k < 3 * m->face_count; k++)
        assert_int_equal(t->faces[k], t->weld[m->faces[k]]);

    /* vv: sorted, unique, no self, symmetric, two entries per edge. */
    assert_int_equal(t->vv_offset[0], 0);
    for (uint32_t v = 0; v < w; v++) {
        assert_true(t->vv_offset[v] <= t->vv_offset[v + 1]);
        for (uint32_t k = t->vv_offset[v]; k < t->vv_offset[v + 1]; k++) {
            uint32_t u = t->vv[k];
            assert_true(u < w);
            assert_int_not_equal(u, v);
            if (k > t->vv_offset[v])
                assert_true(t->vv[k - 1] < u);
            assert_true(row_contains(t->vv_offset, t->vv, u, v));
        }
    }
    assert_int_equal(t->vv_offset[w], 2 * t->edge_count);

    /* vf: ascending, each listed face uses v, each face listed at each distinct corner. */
    assert_int_equal(t->vf_offset[0], 0);
    for (uint32_t v = 0; v < w; v++) {
        for (uint32_t k = t->vf_offset[v]; k < t->vf_offset[v + 1]; k++) {
            uint32_t f = t->vf[k];
            assert_true(f < t->face_count);
            if (k > t->vf_offset[v])
                assert_true(t->vf[k - 1] < f);
            const uint32_t *c = t->faces + 3 * f;
            assert_true(c[0] == v || c[1] == v || c[2] == v);
        }
    }
    for (uint32_t f = 0; f < t->face_count; f++)
        for (int k = 0; k < 3; k++)
            assert_true(row_contains(t->vf_offset, t->vf, t->faces[3 * f + k], f));

    /* ff: reciprocal across the same undirected edge; every face edge is a vv edge. */
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *c = t->faces + 3 * f;
        bool degenerate = c[0] == c[1] || c[1] == c[2] || c[0] == c[2];
        for (uint32_t e = 0; e < 3; e++) {
            uint32_t a = c[e], b = c[(e + 1) % 3], g = t->ff[3 * f + e];
            if (!degenerate)
                assert_true(row_contains(t->vv_offset, t->vv, a, b));
            if (g == MESH_NONE)
                continue;
            assert_false(degenerate);
            assert_true(g < t->face_count);
            assert_int_not_equal(g, f);
            bool back = false;
            for (uint32_t e2 = 0; e2 < 3; e2++) {
                uint32_t a2 = t->faces[3 * g + e2], b2 = t->faces[3 * g + (e2 + 1) % 3];
                if (((a2 == a && b2 == b) || (a2 == b && b2 == a)) && t->ff[3 * g + e2] == f)
                    back = true;
            }
            assert_true(back);
        }
    }

    /* Components: NONE exactly for unreferenced vertices, constant over faces,
     * numbered in order of the lowest vertex. */
    uint32_t next = 0, unref = 0;
    for (uint32_t v = 0; v < w; v++) {
        bool referenced = t->vf_offset[v + 1] > t->vf_offset[v];
        if (!referenced) {
            assert_int_equal(t->component[v], MESH_NONE);
            unref++;
            continue;
        }
        assert_true(t->component[v] <= next);
        if (t->component[v] == next)
            next++;
    }
    assert_int_equal(next, t->component_count);
    assert_int_equal(unref, t->unreferenced_count);
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *c = t->faces + 3 * f;
        assert_int_equal(t->component[c[0]], t->component[c[1]]);
        assert_int_equal(t->component[c[0]], t->component[c[2]]);
    }
    assert_true(t->boundary_edge_count + t->nonmanifold_edge_count <= t->edge_count);
    assert_int_equal(mesh_topology_closed(t), t->edge_count > 0 && t->boundary_edge_count == 0 &&
                                                  t->nonmanifold_edge_count == 0);
}

static void build_checked(const mesh_t *m, mesh_topology_t *t)
{
    assert_int_equal(mesh_topology_build(m, t), 0);
    check_invariants(m, t);
}

static void assert_row(const uint32_t *off, const uint32_t *val, uint32_t v, const uint32_t *want,
                       uint32_t n)
{
    assert_int_equal(off[v + 1] - off[v], n);
    for (uint32_t k = 0; k < n; k++)
        assert_int_equal(val[off[v] + k], want[k]);
}

/* ---- mesh.c -------------------------------------------------------------- */

static void test_mesh_alloc_limits_and_free(void **state)
{
    (void)state;
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, MESH_MAX_VERTICES + 1, 1), MT_ERR_LIMIT);
    assert_null(m.positions);
    assert_int_equal(m.vertex_count, 0);
    assert_int_equal(mesh_alloc(&m, 3, MESH_MAX_FACES + 1), MT_ERR_LIMIT);
    assert_null(m.faces);
    assert_int_equal(mesh_alloc(&m, 0, 0), 0);
    assert_non_null(m.positions);
    mesh_free(&m);
    mesh_free(&m); /* idempotent */
    mesh_free(NULL);
    assert_null(m.positions);
}

static void test_mesh_copy_is_deep(void **state)
{
    (void)state;
    mesh_t a = make_mesh(tet_pos, 4, tet_faces, 4), b;
    assert_int_equal(mesh_copy(&b, &a), 0);
    assert_ptr_not_equal(a.positions, b.positions);
    assert_ptr_not_equal(a.faces, b.faces);
    assert_memory_equal(a.positions, b.positions, sizeof tet_pos);
    assert_memory_equal(a.faces, b.faces, sizeof tet_faces);
    mesh_free(&a);
    mesh_free(&b);
}

static void test_mesh_bbox(void **state)
{
    (void)state;
    const float p[] = {1, -2, 3, -4, 5, 0.5f, 2, 0, -6};
    float lo[3], hi[3];
    mesh_bbox(p, 3, lo, hi);
    assert_float_equal(lo[0], -4, 0);
    assert_float_equal(lo[1], -2, 0);
    assert_float_equal(lo[2], -6, 0);
    assert_float_equal(hi[0], 2, 0);
    assert_float_equal(hi[1], 5, 0);
    assert_float_equal(hi[2], 3, 0);
    /* Diagonal of the box (6, 7, 9). */
    assert_float_equal(mesh_bbox_diagonal(p, 3), sqrt(36.0 + 49.0 + 81.0), 1e-12);

    /* One point: a degenerate box at the point. */
    mesh_bbox(p + 3, 1, lo, hi);
    assert_float_equal(lo[0], -4, 0);
    assert_float_equal(hi[0], -4, 0);
    assert_float_equal(mesh_bbox_diagonal(p + 3, 1), 0.0, 0);

    mesh_bbox(NULL, 0, lo, hi);
    for (int k = 0; k < 3; k++) {
        assert_float_equal(lo[k], 0, 0);
        assert_float_equal(hi[k], 0, 0);
    }
    assert_float_equal(mesh_bbox_diagonal(cube24_pos, 24), sqrt(3.0), 1e-12);
}

static void test_mesh_signed_volume_tetrahedron(void **state)
{
    (void)state;
    assert_float_equal(mesh_signed_volume(tet_pos, tet_faces, 4), 1.0 / 6.0, 1e-15);
    /* Reversed orientation flips the sign. */
    uint32_t rev[12];
    for (int f = 0; f < 4; f++) {
        rev[3 * f] = tet_faces[3 * f];
        rev[3 * f + 1] = tet_faces[3 * f + 2];
        rev[3 * f + 2] = tet_faces[3 * f + 1];
    }
    assert_float_equal(mesh_signed_volume(tet_pos, rev, 4), -1.0 / 6.0, 1e-15);
    assert_float_equal(mesh_signed_volume(tet_pos, tet_faces, 0), 0.0, 0);
}

static void test_mesh_signed_volume_unit_cube(void **state)
{
    (void)state;
    mesh_t m = make_cube24();
    assert_float_equal(mesh_signed_volume(m.positions, m.faces, m.face_count), 1.0, 1e-12);
    /* Independent of where the origin is (a cube far from it, scaled by 2: 8). */
    for (uint32_t i = 0; i < 24; i++) {
        m.positions[3 * i] = 2 * m.positions[3 * i] + 1000.0f;
        m.positions[3 * i + 1] = 2 * m.positions[3 * i + 1] - 2000.0f;
        m.positions[3 * i + 2] = 2 * m.positions[3 * i + 2] + 500.0f;
    }
    assert_float_equal(mesh_signed_volume(m.positions, m.faces, m.face_count), 8.0, 1e-6);
    mesh_free(&m);
}

static void test_mesh_validate_accepts_good_mesh(void **state)
{
    (void)state;
    mesh_t m = make_mesh(tet_pos, 4, tet_faces, 4);
    char why[128] = "";
    assert_int_equal(mesh_validate(&m, why, sizeof why), 0);
    assert_int_equal(mesh_validate(&m, NULL, 0), 0);
    mesh_free(&m);
}

static void test_mesh_validate_rejects_index_out_of_range(void **state)
{
    (void)state;
    mesh_t m = make_mesh(tet_pos, 4, tet_faces, 4);
    m.faces[5] = 4; /* face 1, corner 2: one past the last vertex */
    char why[128] = "";
    assert_int_equal(mesh_validate(&m, why, sizeof why), MT_ERR_FORMAT);
    assert_non_null(strstr(why, "face 1"));
    assert_non_null(strstr(why, "vertex 4"));
    m.faces[5] = UINT32_MAX;
    assert_int_equal(mesh_validate(&m, NULL, 0), MT_ERR_FORMAT);
    mesh_free(&m);
}

static void test_mesh_validate_rejects_nan_and_inf(void **state)
{
    (void)state;
    mesh_t m = make_mesh(tet_pos, 4, tet_faces, 4);
    char why[128] = "";
    m.positions[3 * 2 + 1] = NAN;
    assert_int_equal(mesh_validate(&m, why, sizeof why), MT_ERR_FORMAT);
    assert_non_null(strstr(why, "vertex 2"));
    m.positions[3 * 2 + 1] = 0.0f;
    m.positions[3 * 3 + 2] = -INFINITY;
    assert_int_equal(mesh_validate(&m, why, sizeof why), MT_ERR_FORMAT);
    assert_non_null(strstr(why, "vertex 3"));
    mesh_free(&m);
}

/* ---- topology ------------------------------------------------------------ */

static void test_mesh_topology_tetrahedron(void **state)
{
    (void)state;
    mesh_t m = make_mesh(tet_pos, 4, tet_faces, 4);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.welded_count, 4);
    assert_int_equal(t.edge_count, 6);
    assert_int_equal(t.boundary_edge_count, 0);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_int_equal(t.degenerate_face_count, 0);
    assert_int_equal(t.component_count, 1);
    assert_int_equal(t.unreferenced_count, 0);
    assert_true(mesh_topology_closed(&t));
    /* Faces: 0=(0,2,1) 1=(0,1,3) 2=(0,3,2) 3=(1,2,3). */
    const uint32_t ff[12] = {2, 3, 1, 0, 3, 2, 1, 3, 0, 0, 2, 1};
    assert_memory_equal(t.ff, ff, sizeof ff);
    for (uint32_t v = 0; v < 4; v++) {
        uint32_t nb[3], k = 0;
        for (uint32_t u = 0; u < 4; u++)
            if (u != v)
                nb[k++] = u;
        assert_row(t.vv_offset, t.vv, v, nb, 3);
    }
    const uint32_t vf0[] = {0, 1, 2}, vf3[] = {1, 2, 3};
    assert_row(t.vf_offset, t.vf, 0, vf0, 3);
    assert_row(t.vf_offset, t.vf, 3, vf3, 3);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_single_triangle(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2};
    mesh_t m = make_mesh(p, 3, f, 1);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.edge_count, 3);
    assert_int_equal(t.boundary_edge_count, 3);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_int_equal(t.component_count, 1);
    assert_false(mesh_topology_closed(&t));
    for (int e = 0; e < 3; e++)
        assert_int_equal(t.ff[e], MESH_NONE);
    const uint32_t nb0[] = {1, 2}, nb1[] = {0, 2}, nb2[] = {0, 1};
    assert_row(t.vv_offset, t.vv, 0, nb0, 2);
    assert_row(t.vv_offset, t.vv, 1, nb1, 2);
    assert_row(t.vv_offset, t.vv, 2, nb2, 2);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_two_disjoint_triangles(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0};
    /* The face using the higher vertices comes first: component ids must
     * still follow the lowest welded vertex, not the face order. */
    const uint32_t f[] = {3, 4, 5, 0, 1, 2};
    mesh_t m = make_mesh(p, 6, f, 2);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.component_count, 2);
    assert_int_equal(t.edge_count, 6);
    assert_int_equal(t.boundary_edge_count, 6);
    const uint32_t comp[] = {0, 0, 0, 1, 1, 1};
    assert_memory_equal(t.component, comp, sizeof comp);
    const uint32_t vf0[] = {1}, vf3[] = {0};
    assert_row(t.vf_offset, t.vf, 0, vf0, 1);
    assert_row(t.vf_offset, t.vf, 3, vf3, 1);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_quad_face_adjacency(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2, 0, 2, 3};
    mesh_t m = make_mesh(p, 4, f, 2);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.edge_count, 5);
    assert_int_equal(t.boundary_edge_count, 4);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_false(mesh_topology_closed(&t));
    /* Face 0 edge 2 is (2,0); face 1 edge 0 is (0,2): each sees the other. */
    const uint32_t ff[6] = {MESH_NONE, MESH_NONE, 1, 0, MESH_NONE, MESH_NONE};
    assert_memory_equal(t.ff, ff, sizeof ff);
    const uint32_t vv0[] = {1, 2, 3}, vv1[] = {0, 2}, vv2[] = {0, 1, 3}, vv3[] = {0, 2};
    assert_row(t.vv_offset, t.vv, 0, vv0, 3);
    assert_row(t.vv_offset, t.vv, 1, vv1, 2);
    assert_row(t.vv_offset, t.vv, 2, vv2, 3);
    assert_row(t.vv_offset, t.vv, 3, vv3, 2);
    const uint32_t vf0[] = {0, 1}, vf1[] = {0}, vf2[] = {0, 1}, vf3[] = {1};
    assert_row(t.vf_offset, t.vf, 0, vf0, 2);
    assert_row(t.vf_offset, t.vf, 1, vf1, 1);
    assert_row(t.vf_offset, t.vf, 2, vf2, 2);
    assert_row(t.vf_offset, t.vf, 3, vf3, 1);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_nonmanifold_edge(void **state)
{
    (void)state;
    /* Three fins around the edge 0-1. */
    const float p[] = {0, 0, 0, 1, 0, 0, 0.5f, 1, 0, 0.5f, -1, 0, 0.5f, 0, 1};
    const uint32_t f[] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    mesh_t m = make_mesh(p, 5, f, 3);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.edge_count, 7);
    assert_int_equal(t.nonmanifold_edge_count, 1);
    assert_int_equal(t.boundary_edge_count, 6);
    assert_int_equal(t.component_count, 1);
    assert_false(mesh_topology_closed(&t));
    for (int k = 0; k < 9; k++)
        assert_int_equal(t.ff[k], MESH_NONE);
    const uint32_t vv0[] = {1, 2, 3, 4};
    assert_row(t.vv_offset, t.vv, 0, vv0, 4);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_no_boundary_but_nonmanifold_is_not_closed(void **state)
{
    (void)state;
    /* The tetrahedron plus a reversed copy of face 3: its three edges get three faces. */
    uint32_t f[15];
    memcpy(f, tet_faces, sizeof tet_faces);
    f[12] = 1, f[13] = 3, f[14] = 2;
    mesh_t m = make_mesh(tet_pos, 4, f, 5);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.edge_count, 6);
    assert_int_equal(t.boundary_edge_count, 0);
    assert_int_equal(t.nonmanifold_edge_count, 3);
    assert_false(mesh_topology_closed(&t));
    /* Edges 0-1, 0-2, 0-3 keep their pairs; the three fin edges lose theirs. */
    const uint32_t ff[15] = {2,         MESH_NONE, 1, 0, MESH_NONE, 2,         1,        MESH_NONE,
                             0,         MESH_NONE, MESH_NONE, MESH_NONE, MESH_NONE, MESH_NONE,
                             MESH_NONE};
    assert_memory_equal(t.ff, ff, sizeof ff);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_welds_cube_of_separate_quads(void **state)
{
    (void)state;
    mesh_t m = make_cube24();
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.vertex_count, 24);
    assert_int_equal(t.welded_count, 8);
    /* First-occurrence numbering, by hand from cube24_pos. */
    const uint32_t weld[24] = {0, 1, 2, 3, 4, 5, 6, 7, 0, 3, 5, 4,
                               1, 7, 6, 2, 0, 4, 7, 1, 3, 2, 6, 5};
    assert_memory_equal(t.weld, weld, sizeof weld);
    const uint32_t rep[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    assert_memory_equal(t.welded_rep, rep, sizeof rep);
    assert_int_equal(t.edge_count, 18);
    assert_int_equal(t.boundary_edge_count, 0);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_int_equal(t.component_count, 1);
    assert_true(mesh_topology_closed(&t));
    for (uint32_t k = 0; k < 36; k++)
        assert_int_not_equal(t.ff[k], MESH_NONE);
    /* Welded faces keep the closed volume. */
    assert_float_equal(mesh_signed_volume(m.positions, m.faces, 12), 1.0, 1e-12);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_weld_order_and_signed_zero(void **state)
{
    (void)state;
    /* A, B, A, C, B', D where B' = B with -0.0 for +0.0, D = A nudged by one ulp. */
    const float a1 = nextafterf(1.0f, 2.0f);
    const float p[] = {1, 2, 3, 0, 5, 0, 1, 2, 3, 7, 8, 9, -0.0f, 5, -0.0f, a1, 2, 3};
    const uint32_t f[] = {0, 1, 3, 2, 4, 5};
    mesh_t m = make_mesh(p, 6, f, 2);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.welded_count, 4);
    const uint32_t weld[6] = {0, 1, 0, 2, 1, 3};
    assert_memory_equal(t.weld, weld, sizeof weld);
    const uint32_t rep[4] = {0, 1, 3, 5};
    assert_memory_equal(t.welded_rep, rep, sizeof rep);
    const uint32_t faces[6] = {0, 1, 2, 0, 1, 3};
    assert_memory_equal(t.faces, faces, sizeof faces);
    /* After welding the two triangles share the edge 0-1. */
    assert_int_equal(t.edge_count, 5);
    assert_int_equal(t.boundary_edge_count, 4);
    assert_int_equal(t.ff[0], 1);
    assert_int_equal(t.ff[3], 0);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_unreferenced_vertex(void **state)
{
    (void)state;
    /* Vertex 1 is used by no face; vertex 4 is unused too but sits on vertex 0,
     * so it welds into a referenced vertex and is not unreferenced. */
    const float p[] = {0, 0, 0, 9, 9, 9, 1, 0, 0, 0, 1, 0, 0, 0, 0};
    const uint32_t f[] = {0, 2, 3};
    mesh_t m = make_mesh(p, 5, f, 1);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.welded_count, 4);
    assert_int_equal(t.weld[4], 0);
    assert_int_equal(t.unreferenced_count, 1);
    assert_int_equal(t.component_count, 1);
    const uint32_t comp[4] = {0, MESH_NONE, 0, 0};
    assert_memory_equal(t.component, comp, sizeof comp);
    assert_int_equal(t.vv_offset[2] - t.vv_offset[1], 0);
    assert_int_equal(t.vf_offset[2] - t.vf_offset[1], 0);
    assert_int_equal(t.edge_count, 3);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_mesh_topology_degenerate_faces(void **state)
{
    (void)state;
    /* Tetrahedron + vertex 4 (a copy of vertex 0) + an isolated vertex 5.
     * Face 4 = (4,0,1) is degenerate only after welding; face 5 = (5,5,5) is a point. */
    float p[18];
    memcpy(p, tet_pos, sizeof tet_pos);
    p[12] = p[13] = p[14] = 0.0f;
    p[15] = p[16] = p[17] = 5.0f;
    uint32_t f[18];
    memcpy(f, tet_faces, sizeof tet_faces);
    f[12] = 4, f[13] = 0, f[14] = 1;
    f[15] = f[16] = f[17] = 5;
    mesh_t m = make_mesh(p, 6, f, 6);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.welded_count, 5);
    assert_int_equal(t.degenerate_face_count, 2);
    /* Degenerate faces add no edges: the tetrahedron stays closed and manifold. */
    assert_int_equal(t.edge_count, 6);
    assert_int_equal(t.boundary_edge_count, 0);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_true(mesh_topology_closed(&t));
    const uint32_t ff[18] = {2,         3,         1,         0,         3,         2,
                             1,         3,         0,         0,         2,         1,
                             MESH_NONE, MESH_NONE, MESH_NONE, MESH_NONE, MESH_NONE, MESH_NONE};
    assert_memory_equal(t.ff, ff, sizeof ff);
    /* They are incident faces (listed once) and they reference their vertices. */
    const uint32_t vf0[] = {0, 1, 2, 4}, vf1[] = {0, 1, 3, 4}, vf4[] = {5};
    assert_row(t.vf_offset, t.vf, 0, vf0, 4);
    assert_row(t.vf_offset, t.vf, 1, vf1, 4);
    assert_row(t.vf_offset, t.vf, 4, vf4, 1);
    assert_int_equal(t.vv_offset[5] - t.vv_offset[4], 0);
    assert_int_equal(t.unreferenced_count, 0);
    assert_int_equal(t.component_count, 2);
    const uint32_t comp[5] = {0, 0, 0, 0, 1};
    assert_memory_equal(t.component, comp, sizeof comp);
    mesh_topology_free(&t);

    /* Only degenerate faces: no edges, so not closed. */
    const uint32_t g[] = {0, 0, 1};
    mesh_t d = make_mesh(tet_pos, 4, g, 1);
    build_checked(&d, &t);
    assert_int_equal(t.degenerate_face_count, 1);
    assert_int_equal(t.edge_count, 0);
    assert_false(mesh_topology_closed(&t));
    assert_int_equal(t.component_count, 1);
    assert_int_equal(t.unreferenced_count, 2);
    mesh_topology_free(&t);
    mesh_free(&d);
    mesh_free(&m);
}

static void test_mesh_topology_empty_mesh(void **state)
{
    (void)state;
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, 0, 0), 0);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.welded_count, 0);
    assert_int_equal(t.edge_count, 0);
    assert_int_equal(t.component_count, 0);
    assert_false(mesh_topology_closed(&t));
    assert_false(mesh_topology_closed(NULL));
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void assert_zeroed(const mesh_topology_t *t)
{
    mesh_topology_t zero;
    memset(&zero, 0, sizeof zero);
    assert_memory_equal(t, &zero, sizeof zero);
}

static void test_mesh_topology_rejects_bad_input(void **state)
{
    (void)state;
    mesh_topology_t t;
    assert_int_equal(mesh_topology_build(NULL, NULL), MT_ERR_INVALID);
    memset(&t, 0xAB, sizeof t);
    assert_int_equal(mesh_topology_build(NULL, &t), MT_ERR_INVALID);
    assert_zeroed(&t);

    mesh_t m = make_mesh(tet_pos, 4, tet_faces, 4);
    m.faces[7] = 4;
    memset(&t, 0xAB, sizeof t);
    assert_int_equal(mesh_topology_build(&m, &t), MT_ERR_INVALID);
    assert_zeroed(&t);
    m.faces[7] = 3;

    /* Counts over the limits are refused before any array is read. */
    mesh_t big = m;
    big.vertex_count = MESH_MAX_VERTICES + 1;
    memset(&t, 0xAB, sizeof t);
    assert_int_equal(mesh_topology_build(&big, &t), MT_ERR_LIMIT);
    assert_zeroed(&t);
    big = m;
    big.face_count = MESH_MAX_FACES + 1;
    assert_int_equal(mesh_topology_build(&big, &t), MT_ERR_LIMIT);
    assert_zeroed(&t);
    mesh_free(&m);
}

static void test_mesh_topology_free_is_idempotent(void **state)
{
    (void)state;
    mesh_t m = make_mesh(tet_pos, 4, tet_faces, 4);
    mesh_topology_t t;
    build_checked(&m, &t);
    mesh_topology_free(&t);
    assert_zeroed(&t);
    mesh_topology_free(&t);
    mesh_topology_free(NULL);
    assert_false(mesh_topology_closed(&t));
    mesh_free(&m);
}

static void test_mesh_topology_grid_edge_counts(void **state)
{
    (void)state;
    const uint32_t n = 100, c = n - 1;
    mesh_t m = make_grid(n, false);
    mesh_topology_t t;
    build_checked(&m, &t);
    assert_int_equal(t.welded_count, n * n);
    assert_int_equal(t.face_count, 2 * c * c);
    /* n(n-1) horizontal + n(n-1) vertical + (n-1)² diagonal edges; the rim has 4(n-1). */
    assert_int_equal(t.edge_count, 2 * n * c + c * c);
    assert_int_equal(t.boundary_edge_count, 4 * c);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_int_equal(t.component_count, 1);
    assert_false(mesh_topology_closed(&t));
    /* Euler characteristic of a disc. */
    assert_int_equal((int64_t)t.welded_count - t.edge_count + t.face_count, 1);
    /* Valences: interior 6; corners on the diagonal 3, the other two 2. */
    for (uint32_t j = 1; j < c; j++)
        for (uint32_t i = 1; i < c; i++) {
            uint32_t v = j * n + i;
            assert_int_equal(t.vv_offset[v + 1] - t.vv_offset[v], 6);
            assert_int_equal(t.vf_offset[v + 1] - t.vf_offset[v], 6);
        }
    uint32_t corner[4] = {0, c, c * n, c * n + c}, deg[4] = {3, 2, 2, 3};
    for (int k = 0; k < 4; k++)
        assert_int_equal(t.vv_offset[corner[k] + 1] - t.vv_offset[corner[k]], deg[k]);
    /* Interior edges pair up; rim edges do not. */
    uint32_t paired = 0;
    for (uint32_t k = 0; k < 3 * t.face_count; k++)
        paired += t.ff[k] != MESH_NONE;
    assert_int_equal(paired, 2 * (t.edge_count - t.boundary_edge_count));
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* Deterministic permutation (LCG-driven Fisher-Yates). */
static void shuffle(uint32_t *a, uint32_t n, uint32_t seed)
{
    for (uint32_t i = 0; i < n; i++)
        a[i] = i;
    uint64_t s = seed;
    for (uint32_t i = n - 1; i > 0; i--) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        uint32_t j = (uint32_t)((s >> 33) % (i + 1));
        uint32_t tmp = a[i];
        a[i] = a[j];
        a[j] = tmp;
    }
}

static void test_mesh_topology_vv_sorted_symmetric_shuffled(void **state)
{
    (void)state;
    /* The same 20×20 grid with vertices renumbered and faces reversed: the
     * adjacency must be the renumbered one, rows still sorted. */
    const uint32_t n = 20;
    mesh_t g = make_grid(n, false);
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, g.vertex_count, g.face_count), 0);
    uint32_t *perm = malloc(sizeof(uint32_t) * g.vertex_count);
    assert_non_null(perm);
    shuffle(perm, g.vertex_count, 12345);
    for (uint32_t v = 0; v < g.vertex_count; v++)
        memcpy(m.positions + 3 * perm[v], g.positions + 3 * v, sizeof(float) * 3);
    for (uint32_t f = 0; f < g.face_count; f++)
        for (int k = 0; k < 3; k++)
            m.faces[3 * (g.face_count - 1 - f) + k] = perm[g.faces[3 * f + k]];

    mesh_topology_t tg, tm;
    build_checked(&g, &tg);
    build_checked(&m, &tm);
    assert_int_equal(tm.edge_count, tg.edge_count);
    assert_int_equal(tm.boundary_edge_count, tg.boundary_edge_count);
    /* No duplicate positions, so welding is the identity. */
    for (uint32_t v = 0; v < m.vertex_count; v++)
        assert_int_equal(tm.weld[v], v);
    for (uint32_t v = 0; v < g.vertex_count; v++) {
        uint32_t pv = perm[v];
        assert_int_equal(tm.vv_offset[pv + 1] - tm.vv_offset[pv],
                         tg.vv_offset[v + 1] - tg.vv_offset[v]);
        for (uint32_t k = tg.vv_offset[v]; k < tg.vv_offset[v + 1]; k++)
            assert_true(row_contains(tm.vv_offset, tm.vv, pv, perm[tg.vv[k]]));
    }
    mesh_topology_free(&tg);
    mesh_topology_free(&tm);
    free(perm);
    mesh_free(&g);
    mesh_free(&m);
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static void test_mesh_topology_large_torus_closed_and_deterministic(void **state)
{
    (void)state;
    /* 448² = 200,704 vertices, 401,408 faces: a closed torus grid. */
    const uint32_t n = 448;
    mesh_t m = make_grid(n, true);
    mesh_topology_t t, u;
    double best = 1e30;
    for (int run = 0; run < 3; run++) {
        double t0 = now_ms();
        assert_int_equal(mesh_topology_build(&m, &t), 0);
        double dt = now_ms() - t0;
        best = dt < best ? dt : best;
        if (run < 2)
            mesh_topology_free(&t);
    }
    print_message("mesh_topology_build: %u vertices, %u faces: best of 3 %.1f ms\n",
                  m.vertex_count, m.face_count, best);
    check_invariants(&m, &t);
    assert_int_equal(t.edge_count, 3 * n * n);
    assert_int_equal(t.boundary_edge_count, 0);
    assert_int_equal(t.nonmanifold_edge_count, 0);
    assert_int_equal(t.component_count, 1);
    assert_true(mesh_topology_closed(&t));
    for (uint32_t v = 0; v < t.welded_count; v++)
        assert_int_equal(t.vv_offset[v + 1] - t.vv_offset[v], 6);

    /* A second build gives byte-identical arrays. */
    assert_int_equal(mesh_topology_build(&m, &u), 0);
    size_t w = t.welded_count, f3 = 3 * (size_t)t.face_count;
    assert_memory_equal(t.weld, u.weld, sizeof(uint32_t) * t.vertex_count);
    assert_memory_equal(t.welded_rep, u.welded_rep, sizeof(uint32_t) * w);
    assert_memory_equal(t.faces, u.faces, sizeof(uint32_t) * f3);
    assert_memory_equal(t.vv_offset, u.vv_offset, sizeof(uint32_t) * (w + 1));
    assert_memory_equal(t.vv, u.vv, sizeof(uint32_t) * t.vv_offset[w]);
    assert_memory_equal(t.vf_offset, u.vf_offset, sizeof(uint32_t) * (w + 1));
    assert_memory_equal(t.vf, u.vf, sizeof(uint32_t) * t.vf_offset[w]);
    assert_memory_equal(t.ff, u.ff, sizeof(uint32_t) * f3);
    assert_memory_equal(t.component, u.component, sizeof(uint32_t) * w);
    mesh_topology_free(&t);
    mesh_topology_free(&u);
    mesh_free(&m);
}

/* --up: each axis (and its names) turns into +Y by a proper rotation whose
 * quaternion is the same rotation; +Z goes up as Blender's glTF exporter
 * does it, (x, y, z) -> (x, z, -y). */
static void test_mesh_up_axes_rotate_to_y(void **state)
{
    (void)state;
    static const struct {
        const char *name;
        float axis[3];
    } cases[] = {{"y", {0, 1, 0}}, {"-y", {0, -1, 0}}, {"x", {1, 0, 0}}, {"+X", {1, 0, 0}},
                 {"-x", {-1, 0, 0}}, {"z", {0, 0, 1}}, {"-Z", {0, 0, -1}}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        mesh_up_t up;
        assert_int_equal(mesh_up_parse(cases[i].name, &up), 0);
        float r[9], q[4];
        mesh_up_rotation(up, r, q);
        const float *a = cases[i].axis;
        float y[3];
        for (int k = 0; k < 3; k++)
            y[k] = r[k] * a[0] + r[3 + k] * a[1] + r[6 + k] * a[2];
        assert_float_equal(y[0], 0.0f, 1e-6f);
        assert_float_equal(y[1], 1.0f, 1e-6f);
        assert_float_equal(y[2], 0.0f, 1e-6f);
        /* det = +1 (a rotation, not a mirror) */
        float det = r[0] * (r[4] * r[8] - r[7] * r[5]) - r[3] * (r[1] * r[8] - r[7] * r[2]) +
                    r[6] * (r[1] * r[5] - r[4] * r[2]);
        assert_float_equal(det, 1.0f, 1e-6f);
        /* The quaternion's matrix (Shoemake) is r. */
        float x = q[0], yy = q[1], z = q[2], w = q[3];
        float m[9] = {1 - 2 * (yy * yy + z * z), 2 * (x * yy + w * z),     2 * (x * z - w * yy),
                      2 * (x * yy - w * z),     1 - 2 * (x * x + z * z), 2 * (yy * z + w * x),
                      2 * (x * z + w * yy),     2 * (yy * z - w * x),     1 - 2 * (x * x + yy * yy)};
        for (int k = 0; k < 9; k++)
            assert_float_equal(m[k], r[k], 1e-6f);
    }
    float r[9];
    mesh_up_t up;
    assert_int_equal(mesh_up_parse("z", &up), 0);
    mesh_up_rotation(up, r, NULL);
    /* (x, y, z) = (0, 1, 0), the Z-up file's back, goes to (0, 0, -1); its front -y to +z. */
    assert_float_equal(r[3 + 2], -1.0f, 0.0f);
    static const char *const bad[] = {"", "w", "xy", "--x", "+", NULL};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_int_equal(mesh_up_parse(bad[i], &up), MT_ERR_INVALID);
    assert_string_equal(mesh_up_name(MESH_UP_NEG_Z), "-z");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mesh_alloc_limits_and_free),
        cmocka_unit_test(test_mesh_copy_is_deep),
        cmocka_unit_test(test_mesh_bbox),
        cmocka_unit_test(test_mesh_signed_volume_tetrahedron),
        cmocka_unit_test(test_mesh_signed_volume_unit_cube),
        cmocka_unit_test(test_mesh_validate_accepts_good_mesh),
        cmocka_unit_test(test_mesh_validate_rejects_index_out_of_range),
        cmocka_unit_test(test_mesh_validate_rejects_nan_and_inf),
        cmocka_unit_test(test_mesh_topology_tetrahedron),
        cmocka_unit_test(test_mesh_topology_single_triangle),
        cmocka_unit_test(test_mesh_topology_two_disjoint_triangles),
        cmocka_unit_test(test_mesh_topology_quad_face_adjacency),
        cmocka_unit_test(test_mesh_topology_nonmanifold_edge),
        cmocka_unit_test(test_mesh_topology_no_boundary_but_nonmanifold_is_not_closed),
        cmocka_unit_test(test_mesh_topology_welds_cube_of_separate_quads),
        cmocka_unit_test(test_mesh_topology_weld_order_and_signed_zero),
        cmocka_unit_test(test_mesh_topology_unreferenced_vertex),
        cmocka_unit_test(test_mesh_topology_degenerate_faces),
        cmocka_unit_test(test_mesh_topology_empty_mesh),
        cmocka_unit_test(test_mesh_topology_rejects_bad_input),
        cmocka_unit_test(test_mesh_topology_free_is_idempotent),
        cmocka_unit_test(test_mesh_topology_grid_edge_counts),
        cmocka_unit_test(test_mesh_topology_vv_sorted_symmetric_shuffled),
        cmocka_unit_test(test_mesh_topology_large_torus_closed_and_deterministic),
        cmocka_unit_test(test_mesh_up_axes_rotate_to_y),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
