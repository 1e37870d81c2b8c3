/* arap and laplacian-rot (and cotan.c): rest, rigid motions, 30° rotations, bad input, timings. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "solver/arap.h"
#include "solver/cotan.h"
#include "solver/laplacian.h"
#include "solver/laplacian_rot.h"

#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SPOT "assets/organic/spot_low_resolution.obj"
#define NOT_IN_ROI 0xFFu

/* ---- ROI fixtures ---------------------------------------------------------- */

/* A ROI built the way the host builds one (local ids ascending in welded id,
 * 1-ring restricted to the local set, triangles with three local corners),
 * owning its arrays. */
typedef struct test_roi {
    mt_solver_roi_t roi;
    float *rest;
    uint32_t *off, *nbr, *faces, *handle_of, *welded;
    uint8_t *role;
    double diagonal; /* of the whole mesh: errors are quoted against it */
} test_roi_t;

static void test_roi_free(test_roi_t *r)
{
    free(r->rest), free(r->off), free(r->nbr), free(r->faces), free(r->handle_of), free(r->welded);
    free(r->role);
    memset(r, 0, sizeof *r);
}

/* role_w[w] per welded vertex (NOT_IN_ROI = outside); HANDLE vertices get
 * handle 0. wpos: welded×3 positions. */
static void test_roi_build(test_roi_t *r, const mesh_topology_t *t, const float *wpos,
                           const uint8_t *role_w)
{
    memset(r, 0, sizeof *r);
    uint32_t nw = t->welded_count, n = 0;
    uint32_t *local = malloc(sizeof(uint32_t) * nw);
    assert_non_null(local);
    for (uint32_t w = 0; w < nw; w++)
        local[w] = role_w[w] == NOT_IN_ROI ? UINT32_MAX : n++;
    r->welded = malloc(sizeof(uint32_t) * n);
    r->rest = malloc(sizeof(float) * 3 * n);
    r->off = calloc(n + 1, sizeof(uint32_t));
    r->role = malloc(n);
    r->handle_of = malloc(sizeof(uint32_t) * n);
    assert_true(r->welded && r->rest && r->off && r->role && r->handle_of);
    for (uint32_t w = 0; w < nw; w++) {
        uint32_t i = local[w];
        if (i == UINT32_MAX)
            continue;
        r->welded[i] = w;
        memcpy(r->rest + 3 * i, wpos + 3 * w, sizeof(float) * 3);
        r->role[i] = role_w[w];
        r->handle_of[i] = role_w[w] == MT_SOLVER_HANDLE ? 0 : UINT32_MAX;
        for (uint32_t k = t->vv_offset[w]; k < t->vv_offset[w + 1]; k++)
            if (local[t->vv[k]] != UINT32_MAX)
                r->off[i + 1]++;
    }
    for (uint32_t i = 0; i < n; i++)
        r->off[i + 1] += r->off[i];
    r->nbr = malloc(sizeof(uint32_t) * (r->off[n] ? r->off[n] : 1));
    assert_non_null(r->nbr);
    for (uint32_t i = 0; i < n; i++) {
        uint32_t w = r->welded[i], k2 = r->off[i];
        for (uint32_t k = t->vv_offset[w]; k < t->vv_offset[w + 1]; k++)
            if (local[t->vv[k]] != UINT32_MAX)
                r->nbr[k2++] = local[t->vv[k]]; /* vv is sorted, local ids keep the order */
    }
    uint32_t nf = 0;
    r->faces = malloc(sizeof(uint32_t) * 3 * (t->face_count ? t->face_count : 1));
    assert_non_null(r->faces);
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *c = t->faces + 3 * f;
        if (local[c[0]] == UINT32_MAX || local[c[1]] == UINT32_MAX || local[c[2]] == UINT32_MAX)
            continue;
        for (int k = 0; k < 3; k++)
            r->faces[3 * nf + k] = local[c[k]];
        nf++;
    }
    free(local);
    int any_handle = 0;
    for (uint32_t i = 0; i < n; i++)
        any_handle |= r->role[i] == MT_SOLVER_HANDLE;
    r->roi = (mt_solver_roi_t){.n = n,
                               .rest = r->rest,
                               .nbr_offset = r->off,
                               .nbr = r->nbr,
                               .face_count = nf,
                               .faces = r->faces,
                               .role = r->role,
                               .handle_of = r->handle_of,
                               .handle_count = any_handle ? 1u : 0u};
}

/* Every constrained vertex (BOUNDARY and HANDLE) becomes a handle of its
 * own, so that the translation-only handle ABI can move the constraints by
 * any rigid motion: t_h = R(p − c) + c − p. */
static uint32_t test_roi_constraints_as_handles(test_roi_t *r)
{
    uint32_t h = 0;
    for (uint32_t i = 0; i < r->roi.n; i++) {
        if (r->role[i] == MT_SOLVER_FREE) {
            r->handle_of[i] = UINT32_MAX;
            continue;
        }
        r->role[i] = MT_SOLVER_HANDLE;
        r->handle_of[i] = h++;
    }
    r->roi.handle_count = h;
    return h;
}

/* A mesh with its welded topology and welded positions. */
typedef struct test_mesh {
    mesh_t m;
    mesh_topology_t t;
    float *wpos;
} test_mesh_t;

static void test_mesh_finish(test_mesh_t *tm)
{
    assert_int_equal(mesh_topology_build(&tm->m, &tm->t), 0);
    tm->wpos = malloc(sizeof(float) * 3 * tm->t.welded_count);
    assert_non_null(tm->wpos);
    for (uint32_t w = 0; w < tm->t.welded_count; w++)
        memcpy(tm->wpos + 3 * w, tm->m.positions + 3 * tm->t.welded_rep[w], sizeof(float) * 3);
}

static void test_mesh_free(test_mesh_t *tm)
{
    mesh_topology_free(&tm->t);
    mesh_free(&tm->m);
    free(tm->wpos);
    memset(tm, 0, sizeof *tm);
}

/* (g+1)² vertices of the unit sphere over the cube face z = 1, u, v in
 * [-span, span]: a curved open patch. Border = BOUNDARY, the 3×3 block in the
 * middle = HANDLE. */
static void sphere_cap(uint32_t g, float span, test_mesh_t *tm, test_roi_t *r)
{
    memset(tm, 0, sizeof *tm);
    uint32_t nv = (g + 1) * (g + 1), nf = 2 * g * g;
    assert_int_equal(mesh_alloc(&tm->m, nv, nf), 0);
    for (uint32_t j = 0; j <= g; j++)
        for (uint32_t i = 0; i <= g; i++) {
            double u = span * (2.0 * i / g - 1.0), v = span * (2.0 * j / g - 1.0),
                   l = sqrt(u * u + v * v + 1);
            float *p = tm->m.positions + 3 * (j * (g + 1) + i);
            p[0] = (float)(u / l), p[1] = (float)(v / l), p[2] = (float)(1.0 / l);
        }
    uint32_t f = 0;
    for (uint32_t j = 0; j < g; j++)
        for (uint32_t i = 0; i < g; i++) {
            uint32_t a = j * (g + 1) + i, b = a + 1, c = a + g + 1, d = c + 1;
            uint32_t *q = tm->m.faces + 6 * f++;
            q[0] = a, q[1] = b, q[2] = d, q[3] = a, q[4] = d, q[5] = c;
        }
    test_mesh_finish(tm);
    uint8_t *role = malloc(nv);
    assert_non_null(role);
    for (uint32_t j = 0; j <= g; j++)
        for (uint32_t i = 0; i <= g; i++) {
            uint32_t w = tm->t.weld[j * (g + 1) + i];
            uint32_t di = i > g / 2 ? i - g / 2 : g / 2 - i, dj = j > g / 2 ? j - g / 2 : g / 2 - j;
            role[w] = (i == 0 || j == 0 || i == g || j == g) ? MT_SOLVER_BOUNDARY
                      : (di <= 1 && dj <= 1)                 ? MT_SOLVER_HANDLE
                                                             : MT_SOLVER_FREE;
        }
    test_roi_build(r, &tm->t, tm->wpos, role);
    free(role);
    r->diagonal = mesh_bbox_diagonal(tm->m.positions, nv);
}

typedef struct dist_idx {
    double d;
    uint32_t w;
} dist_idx_t;

static int cmp_dist(const void *a, const void *b)
{
    const dist_idx_t *x = a, *y = b;
    return x->d < y->d ? -1 : x->d > y->d ? 1 : (x->w > y->w) - (x->w < y->w);
}

/* A geodesic ball: the `ball` welded vertices nearest `source` (Dijkstra
 * along edges) are the ROI's FREE vertices, the nearest `handles` of them
 * HANDLE, and their outer 1-ring BOUNDARY. */
static void geodesic_ball(const test_mesh_t *tm, uint32_t source, uint32_t ball, uint32_t handles,
                          test_roi_t *r)
{
    uint32_t nw = tm->t.welded_count;
    double *dist = malloc(sizeof(double) * nw);
    dist_idx_t *order = malloc(sizeof(dist_idx_t) * nw);
    uint8_t *role = malloc(nw);
    assert_true(dist && order && role);
    assert_int_equal(geodesic_dijkstra(&tm->t, tm->m.positions, source, dist), 0);
    for (uint32_t w = 0; w < nw; w++)
        order[w] = (dist_idx_t){dist[w], w};
    qsort(order, nw, sizeof *order, cmp_dist);
    memset(role, NOT_IN_ROI, nw);
    for (uint32_t k = 0; k < ball && k < nw && isfinite(order[k].d); k++)
        role[order[k].w] = k < handles ? MT_SOLVER_HANDLE : MT_SOLVER_FREE;
    for (uint32_t w = 0; w < nw; w++) {
        if (role[w] == NOT_IN_ROI || role[w] == MT_SOLVER_BOUNDARY)
            continue;
        for (uint32_t k = tm->t.vv_offset[w]; k < tm->t.vv_offset[w + 1]; k++)
            if (role[tm->t.vv[k]] == NOT_IN_ROI)
                role[tm->t.vv[k]] = MT_SOLVER_BOUNDARY;
    }
    test_roi_build(r, &tm->t, tm->wpos, role);
    r->diagonal = mesh_bbox_diagonal(tm->m.positions, tm->m.vertex_count);
    free(dist), free(order), free(role);
}

static int load_mesh(const char *rel, test_mesh_t *tm)
{
    memset(tm, 0, sizeof *tm);
    mt_diag_t d = {{0}};
    int rc = mesh_load(mt_test_shared(rel), &tm->m, &d);
    if (rc) {
        fprintf(stderr, "mesh_load %s: %s\n", rel, d.msg);
        return rc;
    }
    test_mesh_finish(tm);
    return 0;
}

/* ---- helpers ------------------------------------------------------------------ */

static void rotation_about(const double axis_in[3], double degrees, double r[9])
{
    double l = sqrt(axis_in[0] * axis_in[0] + axis_in[1] * axis_in[1] + axis_in[2] * axis_in[2]);
    double x = axis_in[0] / l, y = axis_in[1] / l, z = axis_in[2] / l;
    double a = degrees * M_PI / 180.0, c = cos(a), s = sin(a), C = 1 - c;
    r[0] = c + x * x * C, r[3] = x * y * C - z * s, r[6] = x * z * C + y * s;
    r[1] = y * x * C + z * s, r[4] = c + y * y * C, r[7] = y * z * C - x * s;
    r[2] = z * x * C - y * s, r[5] = z * y * C + x * s, r[8] = c + z * z * C;
}

/* target = R (rest − c) + c for every vertex; t = target − rest per handle
 * (test_roi_constraints_as_handles numbering). */
static void rigid_targets(const test_roi_t *r, const double rot[9], double *target, float *t)
{
    double c[3] = {0, 0, 0};
    for (uint32_t i = 0; i < r->roi.n; i++)
        for (int k = 0; k < 3; k++)
            c[k] += r->rest[3 * i + k] / r->roi.n;
    for (uint32_t i = 0; i < r->roi.n; i++) {
        double p[3] = {r->rest[3 * i] - c[0], r->rest[3 * i + 1] - c[1], r->rest[3 * i + 2] - c[2]};
        for (int k = 0; k < 3; k++)
            target[3 * i + k] = rot[k] * p[0] + rot[3 + k] * p[1] + rot[6 + k] * p[2] + c[k];
        if (r->role[i] == MT_SOLVER_HANDLE)
            for (int k = 0; k < 3; k++)
                t[3 * r->handle_of[i] + k] = (float)(target[3 * i + k] - r->rest[3 * i + k]);
    }
}

/* Largest |out − target| over the ROI (target NULL: the rest positions),
 * relative to r->diagonal. Non-finite output gives +inf. */
static double max_error(const test_roi_t *r, const float *out, const double *target)
{
    double e = 0.0;
    for (uint32_t i = 0; i < r->roi.n; i++) {
        double q = 0.0;
        for (int k = 0; k < 3; k++) {
            double ref = target ? target[3 * i + k] : r->rest[3 * i + k];
            double dv = out[3 * i + k] - ref;
            q += dv * dv;
        }
        if (!isfinite(q))
            return INFINITY;
        e = fmax(e, sqrt(q));
    }
    return e / r->diagonal;
}

static void *bind_ok(const mt_solver_vtable_t *vt, const test_roi_t *r,
                     const mt_solver_options_t *opt)
{
    void *st = NULL;
    char err[256] = "";
    int rc = vt->bind(&r->roi, opt, &st, err, sizeof err);
    if (rc)
        fail_msg("%s bind: %d %s", vt->name, rc, err);
    assert_non_null(st);
    return st;
}

static void solve_ok(const mt_solver_vtable_t *vt, void *st, const float *t, float *out)
{
    char err[256] = "";
    int rc = vt->solve(st, t, out, err, sizeof err);
    if (rc)
        fail_msg("%s solve: %d %s", vt->name, rc, err);
}

/* ---- cotan.c ------------------------------------------------------------------ */

/* Two unit equilateral triangles sharing edge 0-1; vertex 0 free, the rest its ring. */
static void equilateral_pair(test_mesh_t *tm, test_roi_t *r)
{
    float pos[] = {0, 0, 0, 1, 0, 0, 0.5f, (float)(sqrt(3) / 2), 0, 0.5f, (float)(-sqrt(3) / 2), 0};
    uint32_t faces[] = {0, 1, 2, 1, 0, 3};
    *tm = (test_mesh_t){0};
    assert_int_equal(mesh_alloc(&tm->m, 4, 2), 0);
    memcpy(tm->m.positions, pos, sizeof pos);
    memcpy(tm->m.faces, faces, sizeof faces);
    test_mesh_finish(tm);
    uint8_t role[4] = {MT_SOLVER_FREE, MT_SOLVER_BOUNDARY, MT_SOLVER_BOUNDARY, MT_SOLVER_BOUNDARY};
    test_roi_build(r, &tm->t, tm->wpos, role);
}

static void test_arap_cotan_weights(void **st)
{
    (void)st;
    /* Equilateral triangle pair: every cotangent is 1/√3. The shared edge
     * has two faces (w = 1/√3), the outer edges one (w = 1/(2√3)). */
    test_mesh_t tm;
    test_roi_t r;
    equilateral_pair(&tm, &r);
    double w[16];
    cotan_weight_info_t info;
    assert_int_equal(cotan_weights(&r.roi, MT_SOLVER_WEIGHTS_COTAN, w, &info), 0);
    for (uint32_t i = 0; i < 4; i++)
        for (uint32_t k = r.off[i]; k < r.off[i + 1]; k++) {
            uint32_t j = r.nbr[k];
            int shared = (i == 0 && j == 1) || (i == 1 && j == 0);
            double expect = shared ? 1.0 / sqrt(3.0) : 0.5 / sqrt(3.0);
            assert_true(fabs(w[k] - expect) < 1e-6);
        }
    /* Edge 2-3 is not an edge of the mesh, so every CSR entry is matched. */
    assert_int_equal(info.degenerate_faces, 0);
    assert_int_equal(info.unmatched_face_edges, 0);
    assert_int_equal(info.clamped_low, 0);
    assert_int_equal(cotan_weights(&r.roi, MT_SOLVER_WEIGHTS_UNIFORM, w, NULL), 0);
    assert_true(w[0] == 1.0);
    assert_int_equal(cotan_weights(&r.roi, 7, w, NULL), MT_ERR_INVALID);

    /* A very obtuse triangle (apex 0.01 above the base): the base edge gets a
     * negative cotangent and is clamped to COTAN_WEIGHT_MIN; collapsing the
     * apex onto the base makes the face degenerate (no contribution, no NaN). */
    r.rest[3 * 2 + 1] = 0.01f;
    r.rest[3 * 3 + 1] = -0.01f;
    assert_int_equal(cotan_weights(&r.roi, MT_SOLVER_WEIGHTS_COTAN, w, &info), 0);
    assert_true(info.clamped_low >= 1);
    r.rest[3 * 2 + 1] = 0.0f;
    r.rest[3 * 3 + 1] = 0.0f;
    assert_int_equal(cotan_weights(&r.roi, MT_SOLVER_WEIGHTS_COTAN, w, &info), 0);
    assert_int_equal(info.degenerate_faces, 2);
    for (uint32_t k = 0; k < r.off[4]; k++)
        assert_true(w[k] == COTAN_WEIGHT_MIN);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* The per-face data a cotangent bind keeps for the bind's later passes:
 * each face's directed edges found in the CSR, and twice its area (for the
 * unit equilateral triangle √3/2). */
static void test_arap_bind_face_data(void **st)
{
    (void)st;
    test_mesh_t tm;
    test_roi_t r;
    equilateral_pair(&tm, &r);
    lap_system_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(lap_system_bind(&s, &r.roi, MT_SOLVER_WEIGHTS_COTAN, &d), 0);
    assert_int_equal(s.face_count, r.roi.face_count);
    assert_non_null(s.face_slot);
    assert_non_null(s.face_area2);
    for (uint32_t f = 0; f < r.roi.face_count; f++) {
        const uint32_t *c = r.roi.faces + 3 * f;
        for (int k = 0; k < 3; k++) {
            uint32_t e = s.face_slot[3 * f + k];
            assert_true(e >= r.off[c[k]] && e < r.off[c[k] + 1]); /* in the row of c[k] */
            assert_int_equal(r.nbr[e], c[(k + 1) % 3]);          /* pointing at c[k+1] */
        }
        assert_true(fabs(s.face_area2[f] - sqrt(3.0) / 2) < 1e-6);
    }
    lap_system_free_faces(&s);
    assert_null(s.face_slot);
    assert_null(s.face_area2);
    lap_system_free(&s);
    /* Uniform weights keep none. */
    assert_int_equal(lap_system_bind(&s, &r.roi, MT_SOLVER_WEIGHTS_UNIFORM, &d), 0);
    assert_null(s.face_slot);
    assert_null(s.face_area2);
    lap_system_free(&s);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* ---- rest and rigid motions ------------------------------------------------ */

static void check_rest_and_translation(const mt_solver_vtable_t *vt, test_roi_t *r)
{
    float *out = malloc(sizeof(float) * 3 * r->roi.n);
    assert_non_null(out);
    float t0[3] = {0, 0, 0};
    void *st = bind_ok(vt, r, NULL);
    for (int rep = 0; rep < 3; rep++) { /* the warm start must keep it there */
        solve_ok(vt, st, t0, out);
        double e = max_error(r, out, NULL);
        if (e > 1e-6)
            fail_msg("%s: zero translation moved the ROI by %.3g of the diagonal", vt->name, e);
    }
    for (uint32_t i = 0; i < r->roi.n; i++)
        if (r->role[i] == MT_SOLVER_BOUNDARY)
            assert_memory_equal(out + 3 * i, r->rest + 3 * i, sizeof(float) * 3);
    vt->release(st);

    /* One handle holding every constraint, translated by t: the ROI moves by t. */
    uint8_t *saved = malloc(r->roi.n);
    assert_non_null(saved);
    memcpy(saved, r->role, r->roi.n);
    for (uint32_t i = 0; i < r->roi.n; i++)
        if (r->role[i] != MT_SOLVER_FREE)
            r->role[i] = MT_SOLVER_HANDLE, r->handle_of[i] = 0;
    uint32_t saved_count = r->roi.handle_count;
    r->roi.handle_count = 1;
    float t[3] = {(float)(0.1 * r->diagonal), (float)(-0.2 * r->diagonal),
                  (float)(0.05 * r->diagonal)};
    double *target = malloc(sizeof(double) * 3 * r->roi.n);
    assert_non_null(target);
    for (uint32_t i = 0; i < r->roi.n; i++)
        for (int k = 0; k < 3; k++)
            target[3 * i + k] = (double)r->rest[3 * i + k] + t[k];
    st = bind_ok(vt, r, NULL);
    solve_ok(vt, st, t, out);
    double e = max_error(r, out, target);
    if (e > 1e-6)
        fail_msg("%s: translating every constraint left an error of %.3g of the diagonal", vt->name,
                 e);
    vt->release(st);
    memcpy(r->role, saved, r->roi.n);
    for (uint32_t i = 0; i < r->roi.n; i++)
        r->handle_of[i] = r->role[i] == MT_SOLVER_HANDLE ? 0 : UINT32_MAX;
    r->roi.handle_count = saved_count;
    free(saved), free(target), free(out);
}

static void test_arap_rest_and_translation(void **state)
{
    (void)state;
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(24, 0.6f, &tm, &r);
    check_rest_and_translation(solver_arap(), &r);
    check_rest_and_translation(solver_laplacian_rot(), &r);
    test_roi_free(&r);
    test_mesh_free(&tm);

    MT_REQUIRE_SHARED(SPOT);
    assert_int_equal(load_mesh(SPOT, &tm), 0);
    geodesic_ball(&tm, 0, 134, 5, &r);
    check_rest_and_translation(solver_arap(), &r);
    check_rest_and_translation(solver_laplacian_rot(), &r);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* Boundary vertices come back bit for bit, handles on rest + t, in a real drag. */
static void test_arap_constraints_exact(void **state)
{
    (void)state;
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(20, 0.7f, &tm, &r);
    float t[3] = {0.05f, -0.1f, 0.2f};
    float *out = malloc(sizeof(float) * 3 * r.roi.n);
    assert_non_null(out);
    const mt_solver_vtable_t *vts[2] = {solver_arap(), solver_laplacian_rot()};
    for (int v = 0; v < 2; v++) {
        void *st = bind_ok(vts[v], &r, NULL);
        solve_ok(vts[v], st, t, out);
        for (uint32_t i = 0; i < r.roi.n; i++) {
            if (r.role[i] == MT_SOLVER_BOUNDARY)
                assert_memory_equal(out + 3 * i, r.rest + 3 * i, sizeof(float) * 3);
            if (r.role[i] == MT_SOLVER_HANDLE)
                for (int k = 0; k < 3; k++)
                    assert_true(out[3 * i + k] == r.rest[3 * i + k] + t[k]);
            for (int k = 0; k < 3; k++)
                assert_true(isfinite(out[3 * i + k]));
        }
        mt_solver_stats_t stats;
        vts[v]->stats(st, &stats);
        assert_true(stats.factor_nonzeros > 0);
        assert_true(stats.iterations_run ==
                    (v == 0 ? ARAP_DEFAULT_ITERATIONS : LAPLACIAN_ROT_DEFAULT_PASSES));
        assert_null(vts[v]->set_handles);
        vts[v]->release(st);
    }
    free(out);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* ---- large rotations --------------------------------------------------------- */

/* Runs arap one iteration per solve from bind until the error against the
 * rigidly rotated ROI is below `tol` of the diagonal; returns the count
 * (or max_it + 1). Checks that the energy never rises. */
static uint32_t arap_iterations_to(test_roi_t *r, const double rot[9], double tol, uint32_t max_it,
                                   int verbose, const char *label)
{
    const mt_solver_vtable_t *vt = solver_arap();
    uint32_t h = test_roi_constraints_as_handles(r);
    float *t = malloc(sizeof(float) * 3 * h), *out = malloc(sizeof(float) * 3 * r->roi.n);
    double *target = malloc(sizeof(double) * 3 * r->roi.n);
    assert_true(t && out && target);
    rigid_targets(r, rot, target, t);
    void *st = bind_ok(vt, r, NULL);
    arap_set_iterations(st, 1, 0.0);
    double energy = INFINITY;
    uint32_t it = 1;
    if (verbose)
        printf("%s: arap error (max, of the diagonal) per iteration:", label);
    for (; it <= max_it; it++) {
        solve_ok(vt, st, t, out);
        double e = max_error(r, out, target), en = arap_energy(st);
        if (verbose && (it <= 10 || it % 10 == 0))
            printf(" %u:%.2e", it, e);
        assert_true(en <= energy * (1 + 1e-9) + 1e-18);
        energy = en;
        if (e < tol)
            break;
    }
    if (verbose)
        printf(" -> %u iterations to %.0e\n", it, tol);
    vt->release(st);
    free(t), free(out), free(target);
    return it;
}

static void test_arap_rotation_30_converges(void **state)
{
    (void)state;
    static const double axis[3] = {0.3, 1.0, 0.2};
    double rot[9];
    rotation_about(axis, 30.0, rot);
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(16, 0.6f, &tm, &r);
    uint32_t it = arap_iterations_to(&r, rot, 1e-3, 500, 1, "sphere cap 289 vertices, 30°");
    assert_true(it <= 500);
    test_roi_free(&r);
    test_mesh_free(&tm);

    MT_REQUIRE_SHARED(SPOT);
    assert_int_equal(load_mesh(SPOT, &tm), 0);
    geodesic_ball(&tm, 0, 134, 5, &r);
    printf("spot ball: %u ROI vertices (134 inside + %u ring), %u faces\n", r.roi.n, r.roi.n - 134,
           r.roi.face_count);
    it = arap_iterations_to(&r, rot, 1e-3, 500, 1, "spot 134-vertex ball, 30°");
    assert_true(it <= 500);
    /* Convergence mode: one solve with a tolerance on the step size. */
    uint32_t h = r.roi.handle_count;
    float *t = malloc(sizeof(float) * 3 * h), *out = malloc(sizeof(float) * 3 * r.roi.n);
    double *target = malloc(sizeof(double) * 3 * r.roi.n);
    assert_true(t && out && target);
    rigid_targets(&r, rot, target, t);
    void *st = bind_ok(solver_arap(), &r, NULL);
    arap_set_iterations(st, 1000, 1e-7);
    solve_ok(solver_arap(), st, t, out);
    arap_info_t info;
    arap_get_info(st, &info);
    double e = max_error(&r, out, target);
    printf(
        "spot: run to convergence (step <= 1e-7 of the ROI diagonal): %u iterations, error %.2e\n",
        info.iterations_run, e);
    assert_true(info.iterations_run < 1000);
    assert_true(e < 1e-4);
    solver_arap()->release(st);
    free(t), free(out), free(target);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* laplacian-rot: error against the rigid rotation for 0..passes passes. */
static void laplacian_rot_errors(test_roi_t *r, const double rot[9], uint32_t weights,
                                 uint32_t initial, uint32_t passes, double *errs)
{
    const mt_solver_vtable_t *vt = solver_laplacian_rot();
    uint32_t h = r->roi.handle_count;
    float *t = malloc(sizeof(float) * 3 * h), *out = malloc(sizeof(float) * 3 * r->roi.n);
    double *target = malloc(sizeof(double) * 3 * r->roi.n);
    assert_true(t && out && target);
    rigid_targets(r, rot, target, t);
    mt_solver_options_t opt = {.weights = weights};
    void *st = NULL;
    char err[256] = "";
    if (laplacian_rot_bind_init(&r->roi, &opt, initial, &st, err, sizeof err))
        fail_msg("laplacian-rot bind: %s", err);
    laplacian_rot_info_t info;
    laplacian_rot_get_info(st, &info);
    assert_int_equal(info.initial, initial);
    for (uint32_t p = 0; p <= passes; p++) {
        laplacian_rot_set_passes(st, p);
        solve_ok(vt, st, t, out);
        errs[p] = max_error(r, out, target);
    }
    vt->release(st);
    free(t), free(out), free(target);
}

static double laplacian_error(test_roi_t *r, const double rot[9])
{
    const mt_solver_vtable_t *vt = solver_laplacian();
    uint32_t h = r->roi.handle_count;
    float *t = malloc(sizeof(float) * 3 * h), *out = malloc(sizeof(float) * 3 * r->roi.n);
    double *target = malloc(sizeof(double) * 3 * r->roi.n);
    assert_true(t && out && target);
    rigid_targets(r, rot, target, t);
    void *st = NULL;
    char err[256] = "";
    double e = NAN;
    if (vt->bind(&r->roi, NULL, &st, err, sizeof err) == 0) {
        if (vt->solve(st, t, out, err, sizeof err) == 0)
            e = max_error(r, out, target);
        vt->release(st);
    }
    if (isnan(e))
        printf("laplacian solver unavailable on this ROI: %s\n", err);
    free(t), free(out), free(target);
    return e;
}

static void print_passes(const char *label, const double *errs, int passes)
{
    printf("%s:", label);
    for (int p = 0; p <= passes; p++)
        printf(" %d:%.2e", p, errs[p]);
    printf("\n");
}

static void test_laplacian_rot_passes_reduce_error(void **state)
{
    (void)state;
    static const double axis[3] = {0.3, 1.0, 0.2};
    double rot[9], errs[9];
    rotation_about(axis, 30.0, rot);
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(16, 0.6f, &tm, &r);
    test_roi_constraints_as_handles(&r);
    for (uint32_t init = 0; init < 2; init++) {
        laplacian_rot_errors(&r, rot, MT_SOLVER_WEIGHTS_UNIFORM, init, 8, errs);
        print_passes(init ? "sphere cap, 30°, plain pass 0: laplacian-rot error per pass"
                          : "sphere cap, 30°, implicit pass 0: laplacian-rot error per pass",
                     errs, 8);
        /* Falls with every pass until it reaches the float rounding of the output. */
        for (int p = 1; p <= 8; p++)
            assert_true(errs[p] < errs[p - 1] || errs[p] < 1e-6);
    }
    test_roi_free(&r);
    test_mesh_free(&tm);

    MT_REQUIRE_SHARED(SPOT);
    assert_int_equal(load_mesh(SPOT, &tm), 0);
    geodesic_ball(&tm, 0, 134, 5, &r);
    test_roi_constraints_as_handles(&r);
    double lap = laplacian_error(&r, rot);
    printf("spot 134-vertex ball, 30°: laplacian (implicit transforms) error %.2e; "
           "DESIGN §3.4 prototype: 1.4e-2 -> 8.6e-3, 7.2e-3, 5.5e-3\n",
           lap);
    assert_false(isnan(lap));
    static const char *labels[2][2] = {
        {"  uniform weights, implicit pass 0", "  uniform weights, plain pass 0   "},
        {"  cotan weights, implicit pass 0  ", "  cotan weights, plain pass 0     "}};
    for (uint32_t kind = 0; kind < 2; kind++)
        for (uint32_t init = 0; init < 2; init++) {
            laplacian_rot_errors(&r, rot, kind, init, 8, errs);
            print_passes(labels[kind][init], errs, 8);
            for (int p = 1; p <= 8; p++)
                assert_true(errs[p] < errs[p - 1] || errs[p] < 1e-6);
            /* The solver as shipped (implicit pass 0, uniform weights like
             * `laplacian`) starts at laplacian's error and stays below it. */
            if (init == LAPLACIAN_ROT_INIT_IMPLICIT && kind == MT_SOLVER_WEIGHTS_UNIFORM) {
                assert_true(fabs(errs[0] - lap) < 1e-6);
                for (int p = 1; p <= 8; p++)
                    assert_true(errs[p] < lap);
            }
        }
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* ---- degenerate geometry and bad input ----------------------------------------- */

static void test_arap_degenerate_triangles(void **state)
{
    (void)state;
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(12, 0.5f, &tm, &r);
    /* Collapse some free vertices onto their neighbours (zero-area faces),
     * and squash one onto the segment of two others (a needle). */
    uint32_t moved = 0;
    for (uint32_t i = 0; i < r.roi.n && moved < 6; i++) {
        if (r.role[i] != MT_SOLVER_FREE || i % 7)
            continue;
        uint32_t j = r.nbr[r.off[i]];
        memcpy(r.rest + 3 * i, r.rest + 3 * j, sizeof(float) * 3);
        moved++;
    }
    for (uint32_t i = 0; i < r.roi.n; i++)
        if (r.role[i] == MT_SOLVER_FREE && i % 7 == 3) {
            uint32_t a = r.nbr[r.off[i]], b = r.nbr[r.off[i] + 1];
            for (int k = 0; k < 3; k++)
                r.rest[3 * i + k] = 0.5f * (r.rest[3 * a + k] + r.rest[3 * b + k]);
            break;
        }
    float t[3] = {0.1f, 0.2f, -0.1f};
    float *out = malloc(sizeof(float) * 3 * r.roi.n);
    assert_non_null(out);
    const mt_solver_vtable_t *vts[2] = {solver_arap(), solver_laplacian_rot()};
    for (int v = 0; v < 2; v++) {
        mt_solver_options_t opt = {.weights = MT_SOLVER_WEIGHTS_COTAN};
        void *st = bind_ok(vts[v], &r, &opt);
        solve_ok(vts[v], st, t, out);
        for (uint32_t k = 0; k < 3 * r.roi.n; k++)
            assert_true(isfinite(out[k]));
        if (v == 0) {
            arap_info_t info;
            arap_get_info(st, &info);
            assert_true(info.weights.degenerate_faces > 0);
        }
        vts[v]->release(st);
    }
    /* No faces at all: every edge weight is the floor, i.e. uniform. */
    r.roi.face_count = 0;
    void *st = bind_ok(solver_arap(), &r, NULL);
    solve_ok(solver_arap(), st, t, out);
    for (uint32_t k = 0; k < 3 * r.roi.n; k++)
        assert_true(isfinite(out[k]));
    solver_arap()->release(st);
    free(out);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

static void expect_bind_error(const mt_solver_roi_t *roi, int code, const char *needle)
{
    const mt_solver_vtable_t *vts[2] = {solver_arap(), solver_laplacian_rot()};
    for (int v = 0; v < 2; v++) {
        void *st = (void *)1;
        char err[512] = "";
        int rc = vts[v]->bind(roi, NULL, &st, err, sizeof err);
        if (rc != code || !strstr(err, needle))
            fail_msg("%s bind: expected %d with \"%s\", got %d \"%s\"", vts[v]->name, code, needle,
                     rc, err);
        assert_null(st);
    }
}

static void test_arap_invalid_input(void **state)
{
    (void)state;
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(6, 0.5f, &tm, &r);
    mt_solver_roi_t bad;
    expect_bind_error(NULL, MT_ERR_INVALID, "roi is NULL");
    bad = r.roi, bad.n = 0;
    expect_bind_error(&bad, MT_ERR_INVALID, "roi.n is 0");
    bad = r.roi, bad.rest = NULL;
    expect_bind_error(&bad, MT_ERR_INVALID, "roi.rest is NULL");
    bad = r.roi, bad.handle_of = NULL;
    expect_bind_error(&bad, MT_ERR_INVALID, "roi.handle_of is NULL");

    uint32_t saved = r.nbr[3];
    r.nbr[3] = r.roi.n + 5;
    expect_bind_error(&r.roi, MT_ERR_RANGE, "out of range");
    r.nbr[3] = saved;
    /* Vertex 10's row: swap two entries (unsorted). */
    uint32_t k0 = r.off[10];
    saved = r.nbr[k0];
    r.nbr[k0] = r.nbr[k0 + 1], r.nbr[k0 + 1] = saved;
    expect_bind_error(&r.roi, MT_ERR_INVALID, "not sorted");
    r.nbr[k0 + 1] = r.nbr[k0], r.nbr[k0] = saved;
    /* Self-loop. */
    saved = r.nbr[k0];
    r.nbr[k0] = 10;
    expect_bind_error(&r.roi, MT_ERR_INVALID, "lists itself");
    r.nbr[k0] = saved;
    r.role[10] = 7;
    expect_bind_error(&r.roi, MT_ERR_INVALID, "roi.role[10]");
    r.role[10] = MT_SOLVER_HANDLE;
    r.handle_of[10] = 3;
    expect_bind_error(&r.roi, MT_ERR_RANGE, "roi.handle_of[10] = 3");
    r.role[10] = MT_SOLVER_FREE, r.handle_of[10] = UINT32_MAX;
    float old = r.rest[30];
    r.rest[30] = NAN;
    expect_bind_error(&r.roi, MT_ERR_INVALID, "non-finite");
    r.rest[30] = old;
    /* Asymmetric CSR: drop the last neighbour of the last vertex. */
    bad = r.roi;
    uint32_t *off2 = malloc(sizeof(uint32_t) * (r.roi.n + 1));
    assert_non_null(off2);
    memcpy(off2, r.off, sizeof(uint32_t) * (r.roi.n + 1));
    off2[r.roi.n]--;
    bad.nbr_offset = off2;
    expect_bind_error(&bad, MT_ERR_INVALID, "not symmetric");
    free(off2);
    /* Nothing constrained: a floating ROI is singular. */
    uint8_t *role2 = calloc(r.roi.n, 1);
    assert_non_null(role2);
    bad = r.roi, bad.role = role2, bad.handle_count = 0;
    expect_bind_error(&bad, MT_ERR_INVALID, "not connected to any BOUNDARY or HANDLE");
    free(role2);
    /* Option limits, named in the message. */
    mt_solver_options_t many = {.iterations = ARAP_MAX_ITERATIONS + 1,
                                .passes = LAPLACIAN_ROT_MAX_PASSES + 1};
    void *st0 = NULL;
    char e0[256] = "";
    assert_int_equal(solver_arap()->bind(&r.roi, &many, &st0, e0, sizeof e0), MT_ERR_RANGE);
    assert_non_null(strstr(e0, "options.iterations"));
    assert_int_equal(solver_laplacian_rot()->bind(&r.roi, &many, &st0, e0, sizeof e0),
                     MT_ERR_RANGE);
    assert_non_null(strstr(e0, "options.passes"));
    assert_null(st0);
    /* laplacian-rot refuses an unknown weight kind. */
    mt_solver_options_t opt = {.weights = 9};
    void *st = NULL;
    char err[256] = "";
    assert_int_equal(solver_laplacian_rot()->bind(&r.roi, &opt, &st, err, sizeof err),
                     MT_ERR_INVALID);
    assert_non_null(strstr(err, "options.weights = 9"));

    /* Solve-time errors: a non-finite translation, NULL output. */
    const mt_solver_vtable_t *vts[2] = {solver_arap(), solver_laplacian_rot()};
    float *out = malloc(sizeof(float) * 3 * r.roi.n);
    assert_non_null(out);
    for (int v = 0; v < 2; v++) {
        st = bind_ok(vts[v], &r, NULL);
        float t[3] = {0, INFINITY, 0};
        assert_int_equal(vts[v]->solve(st, t, out, err, sizeof err), MT_ERR_INVALID);
        assert_non_null(strstr(err, "not finite"));
        assert_int_equal(vts[v]->solve(st, t, NULL, err, sizeof err), MT_ERR_INVALID);
        assert_int_equal(vts[v]->solve(st, NULL, out, err, sizeof err), MT_ERR_INVALID);
        vts[v]->release(st);
        vts[v]->release(NULL);
    }
    free(out);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* Everything constrained (no free vertex): no factor, the constraints come back. */
static void test_arap_all_constrained(void **state)
{
    (void)state;
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(4, 0.5f, &tm, &r);
    uint32_t h = test_roi_constraints_as_handles(&r);
    for (uint32_t i = 0; i < r.roi.n; i++)
        if (r.role[i] == MT_SOLVER_FREE)
            r.role[i] = MT_SOLVER_HANDLE, r.handle_of[i] = h++;
    r.roi.handle_count = h;
    float *t = calloc(3 * h, sizeof(float)), *out = malloc(sizeof(float) * 3 * r.roi.n);
    assert_true(t && out);
    t[0] = 1.0f;
    const mt_solver_vtable_t *vts[2] = {solver_arap(), solver_laplacian_rot()};
    for (int v = 0; v < 2; v++) {
        void *st = bind_ok(vts[v], &r, NULL);
        solve_ok(vts[v], st, t, out);
        for (uint32_t i = 0; i < r.roi.n; i++)
            for (int k = 0; k < 3; k++)
                assert_true(out[3 * i + k] == r.rest[3 * i + k] + t[3 * r.handle_of[i] + k]);
        vts[v]->release(st);
    }
    free(t), free(out);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

/* Two threads give bit-identical results (the local step's split does not
 * change any arithmetic), and solve() allocates nothing. */
static void test_arap_threads_and_no_allocation(void **state)
{
    (void)state;
    test_mesh_t tm;
    test_roi_t r;
    sphere_cap(80, 0.7f, &tm, &r); /* 6561 vertices: enough for two threads */
    float t[3] = {0.1f, 0.3f, 0.2f};
    float *o1 = malloc(sizeof(float) * 3 * r.roi.n), *o2 = malloc(sizeof(float) * 3 * r.roi.n);
    assert_true(o1 && o2);
    mt_solver_options_t one = {.iterations = 5, .threads = 1},
                        two = {.iterations = 5, .threads = 2};
    void *s1 = bind_ok(solver_arap(), &r, &one), *s2 = bind_ok(solver_arap(), &r, &two);
    arap_info_t i1, i2;
    arap_get_info(s1, &i1);
    arap_get_info(s2, &i2);
    assert_int_equal(i1.threads, 1);
    assert_int_equal(i2.threads, 2);
    for (int rep = 0; rep < 3; rep++) {
        solve_ok(solver_arap(), s1, t, o1);
        solve_ok(solver_arap(), s2, t, o2);
        assert_memory_equal(o1, o2, sizeof(float) * 3 * r.roi.n);
    }
#if !defined(__SANITIZE_ADDRESS__)
    /* The heap in use does not change across a solve (warm: workspaces exist). */
    void *s3 = bind_ok(solver_laplacian_rot(), &r, NULL);
    solve_ok(solver_laplacian_rot(), s3, t, o1);
    struct mallinfo2 before = mallinfo2();
    solve_ok(solver_arap(), s2, t, o2);
    solve_ok(solver_arap(), s1, t, o2);
    solve_ok(solver_laplacian_rot(), s3, t, o1);
    struct mallinfo2 after = mallinfo2();
    assert_true(before.uordblks == after.uordblks);
    assert_true(before.hblkhd == after.hblkhd);
    solver_laplacian_rot()->release(s3);
#endif
    solver_arap()->release(s1);
    solver_arap()->release(s2);
    free(o1), free(o2);
    test_roi_free(&r);
    test_mesh_free(&tm);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_arap_cotan_weights),
        cmocka_unit_test(test_arap_bind_face_data),
        cmocka_unit_test(test_arap_rest_and_translation),
        cmocka_unit_test(test_arap_constraints_exact),
        cmocka_unit_test(test_arap_rotation_30_converges),
        cmocka_unit_test(test_laplacian_rot_passes_reduce_error),
        cmocka_unit_test(test_arap_degenerate_triangles),
        cmocka_unit_test(test_arap_invalid_input),
        cmocka_unit_test(test_arap_all_constrained),
        cmocka_unit_test(test_arap_threads_and_no_allocation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
