/* BVH ray casts against brute force over every triangle: Spot, random soups, after refits, edge cases. */
#include "helpers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mesh/bvh.h"
#include "mesh/io.h"
#include "mesh/mesh.h"

#define SPOT "assets/spot.obj" /* in the repository, relative to the project root */
#define FELINE "assets/scale/feline.off" /* under ../shared */

/* xorshift64*: fixed seeds make every run cast the same rays. */
static uint64_t rng_state;
static void rng_seed(uint64_t s) { rng_state = s ? s : 0x9E3779B97F4A7C15ull; }
static double rng_unit(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}
static float rng_range(float lo, float hi) { return lo + (hi - lo) * (float)rng_unit(); }

/* Reference intersection, deliberately a different formulation from the
 * BVH's Möller–Trumbore: intersect the supporting plane, then test the point
 * against the three edges with signed areas, all in double precision. */
static bool ref_tri(const float *positions, const uint32_t *f, const float o[3], const float d[3],
                    double *t_out)
{
    double p[3][3];
    for (int c = 0; c < 3; c++)
        for (int a = 0; a < 3; a++)
            p[c][a] = positions[3 * (size_t)f[c] + a];
    double e1[3], e2[3], n[3];
    for (int a = 0; a < 3; a++) {
        e1[a] = p[1][a] - p[0][a];
        e2[a] = p[2][a] - p[0][a];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    double dd = (double)d[0] * d[0] + (double)d[1] * d[1] + (double)d[2] * d[2];
    double denom = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
    if (nn == 0.0 || denom * denom <= 1e-24 * nn * dd)
        return false;
    double t = (n[0] * (p[0][0] - o[0]) + n[1] * (p[0][1] - o[1]) + n[2] * (p[0][2] - o[2])) / denom;
    if (t < 0.0)
        return false;
    double x[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
    for (int c = 0; c < 3; c++) {
        const double *a = p[c], *b = p[(c + 1) % 3];
        double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double ax[3] = {x[0] - a[0], x[1] - a[1], x[2] - a[2]};
        double cr[3] = {ab[1] * ax[2] - ab[2] * ax[1], ab[2] * ax[0] - ab[0] * ax[2],
                        ab[0] * ax[1] - ab[1] * ax[0]};
        /* Signed area of (a, b, x) relative to the triangle's: the barycentric weight of the
         * opposite corner, with the same 1e-7 slack the BVH allows. */
        if ((cr[0] * n[0] + cr[1] * n[1] + cr[2] * n[2]) / nn < -1e-7)
            return false;
    }
    *t_out = t;
    return true;
}

static bool brute_force(const float *positions, const uint32_t *faces, uint32_t face_count,
                        const float o[3], const float d[3], float tmax, double *t_best,
                        uint32_t *f_best)
{
    bool any = false;
    *t_best = tmax;
    for (uint32_t f = 0; f < face_count; f++) {
        double t;
        if (ref_tri(positions, faces + 3 * (size_t)f, o, d, &t) && t <= *t_best) {
            *t_best = t;
            *f_best = f;
            any = true;
        }
    }
    return any;
}

static double tol_for(double t) { return 1e-5 * (t > 1.0 ? t : 1.0); }

/* Casts one ray both ways and fails with a precise message on disagreement.
 * Returns 1 for a hit, 0 for a miss. */
static int check_ray(const bvh_t *b, const float *positions, const uint32_t *faces,
                     uint32_t face_count, const float o[3], const float d[3], float tmax)
{
    double tref = 0.0;
    uint32_t fref = MESH_NONE;
    bool href = brute_force(positions, faces, face_count, o, d, tmax, &tref, &fref);
    bvh_hit_t h;
    memset(&h, 0xab, sizeof h);
    bool hb = bvh_raycast(b, positions, o, d, tmax, &h);
    if (href != hb)
        fail_msg("ray o=(%.9g %.9g %.9g) d=(%.9g %.9g %.9g): brute force %s (t=%.9g face %u), "
                 "bvh %s (t=%.9g face %u)",
                 o[0], o[1], o[2], d[0], d[1], d[2], href ? "hits" : "misses", tref, fref,
                 hb ? "hits" : "misses", hb ? h.t : 0.0, hb ? h.face : 0);
    if (!hb)
        return 0;
    if (fabs(h.t - tref) > tol_for(tref))
        fail_msg("ray o=(%.9g %.9g %.9g): bvh t=%.9g face %u, brute force t=%.9g face %u", o[0],
                 o[1], o[2], h.t, h.face, tref, fref);
    assert_true(h.face < face_count);
    if (h.face != fref) {
        /* An equally close face (a shared edge or vertex, coplanar overlap). */
        double t2;
        if (!ref_tri(positions, faces + 3 * (size_t)h.face, o, d, &t2) ||
            fabs(t2 - tref) > tol_for(tref))
            fail_msg("bvh face %u is not as close as brute-force face %u (t=%.9g)", h.face, fref,
                     tref);
    }
    /* Barycentrics: sum to one, reproduce the hit point, choose the grabbed vertex. */
    assert_true(h.bary[0] >= 0.0f && h.bary[1] >= 0.0f && h.bary[2] >= 0.0f);
    assert_true(fabsf(h.bary[0] + h.bary[1] + h.bary[2] - 1.0f) < 1e-5f);
    const uint32_t *f = faces + 3 * (size_t)h.face;
    for (int a = 0; a < 3; a++) {
        double x = 0.0;
        for (int c = 0; c < 3; c++)
            x += (double)h.bary[c] * positions[3 * (size_t)f[c] + a];
        double want = o[a] + (double)h.t * d[a];
        if (fabs(x - want) > 1e-4 * (1.0 + fabs(want)))
            fail_msg("barycentric point %.9g != ray point %.9g on axis %d", x, want, a);
    }
    assert_int_equal(h.vertex, bvh_hit_vertex(faces, h.face, h.bary));
    return 1;
}

/* Rays from a sphere around the box towards points inside it (mostly hits),
 * from inside the box in random directions, and in random directions from
 * outside (mostly misses). Returns the number of hits. */
static int cast_random_rays(const bvh_t *b, const float *positions, uint32_t n,
                            const uint32_t *faces, uint32_t m, int count, uint64_t seed)
{
    float lo[3], hi[3];
    mesh_bbox(positions, n, lo, hi);
    float c[3], r = 0.0f;
    for (int a = 0; a < 3; a++) {
        c[a] = 0.5f * (lo[a] + hi[a]);
        r += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    }
    r = sqrtf(r) + 1e-3f;
    rng_seed(seed);
    int hits = 0;
    for (int i = 0; i < count; i++) {
        float o[3], d[3], target[3];
        int kind = i % 4;
        for (int a = 0; a < 3; a++) {
            target[a] = rng_range(lo[a], hi[a]);
            d[a] = rng_range(-1.0f, 1.0f);
        }
        if (kind <= 1) {
            /* Outside, aimed at a point of the box. */
            for (int a = 0; a < 3; a++)
                o[a] = c[a] + 2.0f * r * d[a];
            for (int a = 0; a < 3; a++)
                d[a] = target[a] - o[a];
        } else if (kind == 2) {
            memcpy(o, target, sizeof o); /* inside the box, any direction */
        } else {
            for (int a = 0; a < 3; a++)
                o[a] = c[a] + rng_range(-2.0f, 2.0f) * r;
        }
        /* Some rays are cut short by tmax. */
        float tmax = (i % 7 == 0) ? rng_range(0.0f, 2.0f) : INFINITY;
        hits += check_ray(b, positions, faces, m, o, d, tmax);
    }
    return hits;
}

static void load_or_fail(const char *path, mesh_t *m)
{
    mt_diag_t d = {{0}};
    int rc = mesh_load(path, m, &d);
    if (rc != 0)
        fail_msg("mesh_load %s: %s", path, d.msg);
}

static bvh_t *build_or_fail(const float *p, uint32_t n, const uint32_t *f, uint32_t m)
{
    bvh_t *b = NULL;
    mt_diag_t d = {{0}};
    int rc = bvh_build(p, n, f, m, &b, &d);
    if (rc != 0)
        fail_msg("bvh_build: %s (%s)", d.msg, mt_err_name(rc));
    assert_non_null(b);
    return b;
}

static void test_bvh_spot_matches_brute_force(void **state)
{
    (void)state;
    mesh_t m = {0};
    load_or_fail(SPOT, &m);
    bvh_t *b = build_or_fail(m.positions, m.vertex_count, m.faces, m.face_count);
    assert_int_equal(bvh_face_count(b), m.face_count);
    assert_true(bvh_node_count(b) >= 1 && bvh_node_count(b) < 2 * m.face_count);
    assert_true(bvh_depth(b) < 64);
    int hits = cast_random_rays(b, m.positions, m.vertex_count, m.faces, m.face_count, 4000, 1);
    /* The ray mix must exercise both outcomes. */
    assert_true(hits > 1000 && hits < 3900);
    bvh_destroy(&b);
    assert_null(b);
    mesh_free(&m);
}

static void random_soup(uint32_t m, float size, float **pos, uint32_t **faces)
{
    *pos = malloc(9 * (size_t)m * sizeof **pos);
    *faces = malloc(3 * (size_t)m * sizeof **faces);
    assert_non_null(*pos);
    assert_non_null(*faces);
    for (uint32_t f = 0; f < m; f++) {
        float c[3] = {rng_range(-1, 1), rng_range(-1, 1), rng_range(-1, 1)};
        for (uint32_t k = 0; k < 3; k++) {
            for (int a = 0; a < 3; a++)
                (*pos)[9 * (size_t)f + 3 * k + a] = c[a] + rng_range(-size, size);
            (*faces)[3 * (size_t)f + k] = 3 * f + k;
        }
    }
}

static void test_bvh_soup_matches_brute_force(void **state)
{
    (void)state;
    const uint32_t sizes[] = {1, 2, 5, 17, 100, 1000, 3000};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        float *pos;
        uint32_t *faces;
        rng_seed(100 + s);
        uint32_t m = sizes[s];
        random_soup(m, m > 500 ? 0.1f : 0.5f, &pos, &faces);
        bvh_t *b = build_or_fail(pos, 3 * m, faces, m);
        int hits = cast_random_rays(b, pos, 3 * m, faces, m, m > 500 ? 1500 : 800, 7 + s);
        if (m >= 100)
            assert_true(hits > 0);
        bvh_destroy(&b);
        free(pos);
        free(faces);
    }
}

/* A travelling wave along y, amplitude a fraction of the size. */
static void wave(const float *rest, float *out, uint32_t n, float amp, float phase)
{
    for (uint32_t i = 0; i < n; i++) {
        const float *p = rest + 3 * (size_t)i;
        float *q = out + 3 * (size_t)i;
        q[0] = p[0] + amp * sinf(4.0f * p[1] + phase);
        q[1] = p[1] + 0.5f * amp * cosf(3.0f * p[0] + phase);
        q[2] = p[2] + amp * sinf(5.0f * p[0] + 2.0f * p[1] + phase);
    }
}

static void test_bvh_refit_after_wave_matches_brute_force(void **state)
{
    (void)state;
    mesh_t m = {0};
    load_or_fail(SPOT, &m);
    bvh_t *b = build_or_fail(m.positions, m.vertex_count, m.faces, m.face_count);
    float *moved = malloc(3 * (size_t)m.vertex_count * sizeof *moved);
    assert_non_null(moved);
    const float amps[] = {0.02f, 0.1f, 0.4f};
    for (int k = 0; k < 3; k++) {
        wave(m.positions, moved, m.vertex_count, amps[k], (float)k);
        bvh_refit(b, moved);
        cast_random_rays(b, moved, m.vertex_count, m.faces, m.face_count, 1500, 50 + k);
    }
    /* Back to rest: the refitted tree answers as a fresh one. */
    bvh_refit(b, m.positions);
    cast_random_rays(b, m.positions, m.vertex_count, m.faces, m.face_count, 500, 99);
    bvh_destroy(&b);
    free(moved);
    mesh_free(&m);
}

static void test_bvh_misses(void **state)
{
    (void)state;
    /* Unit square in z = 0, two triangles. */
    const float p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2, 0, 2, 3};
    bvh_t *b = build_or_fail(p, 4, f, 2);
    bvh_hit_t h = {0};
    const float down[3] = {0, 0, -1}, up[3] = {0, 0, 1};
    assert_true(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, down, INFINITY, &h));
    assert_true(fabsf(h.t - 2.0f) < 1e-6f);
    assert_int_equal(h.face, 1);
    /* Pointing away, beside the square, cut short by tmax, or NaN/zero input: no hit. */
    h.face = 12345;
    assert_false(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, up, INFINITY, &h));
    assert_int_equal(h.face, 12345); /* untouched on a miss */
    assert_false(bvh_raycast(b, p, (float[3]){1.5f, 0.5f, 2.0f}, down, INFINITY, &h));
    assert_false(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, down, 1.999f, &h));
    assert_true(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, down, 2.0f, &h));
    assert_false(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, (float[3]){0, 0, 0}, 10, &h));
    assert_false(bvh_raycast(b, p, (float[3]){NAN, 0.6f, 2.0f}, down, INFINITY, &h));
    assert_false(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, down, NAN, &h));
    assert_false(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, down, -1.0f, &h));
    /* Parallel to the plane, inside it: no hit (measure zero, and never NaN). */
    assert_false(bvh_raycast(b, p, (float[3]){-1.0f, 0.5f, 0.0f}, (float[3]){1, 0, 0}, 10, &h));
    /* Origin on the far side, hitting the back face: both sides count. */
    assert_true(bvh_raycast(b, p, (float[3]){0.7f, 0.2f, -3.0f}, up, INFINITY, &h));
    assert_true(fabsf(h.t - 3.0f) < 1e-6f);
    assert_int_equal(h.face, 0);
    /* A NULL hit pointer is allowed. */
    assert_true(bvh_raycast(b, p, (float[3]){0.3f, 0.6f, 2.0f}, down, INFINITY, NULL));
    bvh_destroy(&b);
}

/* Axis-parallel rays on a flat grid: every box is flat in z and two direction
 * components are zero; rays through shared edges and vertices must still hit. */
static void test_bvh_flat_grid_axis_rays_watertight(void **state)
{
    (void)state;
    enum { K = 16 };
    float p[3 * (K + 1) * (K + 1)];
    uint32_t f[6 * K * K], nf = 0;
    for (uint32_t j = 0; j <= K; j++)
        for (uint32_t i = 0; i <= K; i++) {
            float *q = p + 3 * (j * (K + 1) + i);
            q[0] = (float)i / K;
            q[1] = (float)j / K;
            q[2] = 0.0f;
        }
    for (uint32_t j = 0; j < K; j++)
        for (uint32_t i = 0; i < K; i++) {
            uint32_t a = j * (K + 1) + i, b = a + 1, c = a + K + 2, d = a + K + 1;
            uint32_t tri[6] = {a, b, c, a, c, d};
            memcpy(f + 3 * nf, tri, sizeof tri);
            nf += 2;
        }
    bvh_t *b = build_or_fail(p, (K + 1) * (K + 1), f, nf);
    int count = 0;
    /* Rays exactly through grid vertices, edge midpoints and diagonals. */
    for (uint32_t j = 0; j <= 2 * K; j++)
        for (uint32_t i = 0; i <= 2 * K; i++) {
            float o[3] = {(float)i / (2 * K), (float)j / (2 * K), 1.0f};
            bvh_hit_t h;
            if (!bvh_raycast(b, p, o, (float[3]){0, 0, -1}, INFINITY, &h))
                fail_msg("axis ray at (%g, %g) fell through the grid", o[0], o[1]);
            assert_true(fabsf(h.t - 1.0f) < 1e-6f);
            count++;
        }
    assert_int_equal(count, (2 * K + 1) * (2 * K + 1));
    rng_seed(5);
    cast_random_rays(b, p, (K + 1) * (K + 1), f, nf, 1000, 6);
    bvh_destroy(&b);
}

static void test_bvh_degenerate_triangles(void **state)
{
    (void)state;
    /* Face 0: repeated corner; face 1: collinear corners; face 2: a point;
     * face 3: a real triangle behind them all, at z = -1. */
    const float p[] = {
        0, 0, 0,  1, 0, 0,  0, 1, 0,  /* 0..2 */
        0, 0, 0.5f, 1, 1, 0.5f, 2, 2, 0.5f, /* 3..5: collinear */
        -2, -2, -1, 3, -2, -1, 0, 3, -1, /* 6..8 */
    };
    const uint32_t f[] = {0, 1, 1, 3, 4, 5, 2, 2, 2, 6, 7, 8};
    bvh_t *b = build_or_fail(p, 9, f, 4);
    bvh_hit_t h;
    /* Straight through the collinear segment and the repeated-corner face. */
    assert_true(bvh_raycast(b, p, (float[3]){0.5f, 0.5f, 2}, (float[3]){0, 0, -1}, INFINITY, &h));
    assert_int_equal(h.face, 3);
    assert_true(fabsf(h.t - 3.0f) < 1e-6f);
    assert_true(bvh_raycast(b, p, (float[3]){0.5f, 0.0f, 2}, (float[3]){0, 0, -1}, INFINITY, &h));
    assert_int_equal(h.face, 3);
    /* A mesh of degenerate faces only: builds, never hits. */
    bvh_t *b2 = build_or_fail(p, 9, f, 3);
    assert_false(bvh_raycast(b2, p, (float[3]){0.5f, 0.5f, 2}, (float[3]){0, 0, -1}, INFINITY, &h));
    assert_false(bvh_raycast(b2, p, (float[3]){0, 0, 2}, (float[3]){0, 0, -1}, INFINITY, &h));
    bvh_destroy(&b2);
    bvh_destroy(&b);
}

/* Many triangles with one centroid (stacked copies) cannot be split by SAH:
 * the build falls back to median splits and the depth stays logarithmic. */
static void test_bvh_identical_centroids(void **state)
{
    (void)state;
    enum { M = 1000 };
    float p[9] = {-1, -1, 0, 1, -1, 0, 0, 1, 0};
    uint32_t *f = malloc(3 * M * sizeof *f);
    assert_non_null(f);
    for (uint32_t i = 0; i < 3 * M; i++)
        f[i] = i % 3;
    bvh_t *b = build_or_fail(p, 3, f, M);
    assert_true(bvh_depth(b) <= 12);
    bvh_hit_t h;
    assert_true(bvh_raycast(b, p, (float[3]){0, 0, 1}, (float[3]){0, 0, -1}, INFINITY, &h));
    assert_true(h.face < M);
    assert_true(fabsf(h.t - 1.0f) < 1e-6f);
    bvh_destroy(&b);
    free(f);
}

static void test_bvh_empty_mesh(void **state)
{
    (void)state;
    bvh_t *b = NULL;
    assert_int_equal(bvh_build(NULL, 0, NULL, 0, &b, NULL), 0);
    assert_non_null(b);
    assert_int_equal(bvh_node_count(b), 0);
    bvh_refit(b, NULL);
    bvh_hit_t h;
    assert_false(bvh_raycast(b, (float[3]){0}, (float[3]){0, 0, 1}, (float[3]){0, 0, -1},
                             INFINITY, &h));
    bvh_destroy(&b);
    assert_null(b);
    bvh_destroy(&b); /* NULL-safe */
    bvh_destroy(NULL);
    assert_false(bvh_raycast(NULL, (float[3]){0}, (float[3]){0, 0, 1}, (float[3]){0, 0, -1},
                             INFINITY, &h));
    assert_int_equal(bvh_node_count(NULL), 0);
}

static void test_bvh_build_rejects_bad_input(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2, 0, 3, 2};
    bvh_t *b = (bvh_t *)(uintptr_t)1;
    mt_diag_t d = {{0}};
    assert_int_equal(bvh_build(p, 3, f, 2, &b, &d), MT_ERR_INVALID);
    assert_null(b);
    assert_non_null(strstr(d.msg, "face 1 corner 1 is vertex 3"));
    assert_int_equal(bvh_build(NULL, 3, f, 1, &b, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "positions"));
    assert_int_equal(bvh_build(p, 3, NULL, 1, &b, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "faces"));
    assert_int_equal(bvh_build(p, 3, f, 1, NULL, &d), MT_ERR_INVALID);
    assert_int_equal(bvh_build(p, MESH_MAX_VERTICES + 1, f, 1, &b, &d), MT_ERR_LIMIT);
    assert_int_equal(bvh_build(p, 3, f, MESH_MAX_FACES + 1, &b, NULL), MT_ERR_LIMIT);
}

static void test_bvh_hit_vertex_is_largest_weight(void **state)
{
    (void)state;
    const uint32_t f[] = {7, 8, 9, 4, 5, 6};
    assert_int_equal(bvh_hit_vertex(f, 1, (float[3]){0.5f, 0.3f, 0.2f}), 4);
    assert_int_equal(bvh_hit_vertex(f, 1, (float[3]){0.1f, 0.6f, 0.3f}), 5);
    assert_int_equal(bvh_hit_vertex(f, 0, (float[3]){0.1f, 0.2f, 0.7f}), 9);
    assert_int_equal(bvh_hit_vertex(f, 0, (float[3]){0.4f, 0.4f, 0.2f}), 7); /* tie: lower corner */
    assert_int_equal(bvh_hit_vertex(NULL, 0, (float[3]){1, 0, 0}), MESH_NONE);
}

/* Build quality without a clock (the machine varies; timings belong in
 * `morphtable bench`): the shape of the tree follows from the build's rules,
 * and its SAH cost -- the expected steps + triangle tests of a ray that
 * hits the mesh's box -- grows like log n for a useful tree, where one leaf
 * of everything would cost n. Refitting after a small deformation keeps
 * that cost. */
static void check_tree_quality(const mesh_t *m)
{
    bvh_t *b = build_or_fail(m->positions, m->vertex_count, m->faces, m->face_count);
    uint32_t nodes = bvh_node_count(b), leaves = bvh_leaf_count(b), faces = m->face_count;
    double log2n = log2((double)faces);
    /* A binary tree; leaves hold 1..4 triangles (LEAF_MAX in bvh.c). */
    assert_int_equal(bvh_face_count(b), faces);
    assert_int_equal(nodes, 2 * leaves - 1);
    assert_true(leaves >= (faces + 3) / 4);
    assert_true(leaves <= faces);
    /* Balanced enough: the longest path within twice a balanced tree's. */
    assert_true(bvh_depth(b) <= 2.0 * log2((double)leaves) + 1.0);
    double cost = bvh_sah_cost(b);
    assert_true(cost >= 1.0);            /* the root's step at least */
    assert_true(cost <= 3.0 * log2n);    /* spot: 21.6 at log2 n = 10.7 */
    assert_true(cost < 0.05 * faces);    /* far below testing every triangle */
    float *moved = malloc(3 * (size_t)m->vertex_count * sizeof *moved);
    assert_non_null(moved);
    wave(m->positions, moved, m->vertex_count, 0.01f, 0.0f);
    bvh_refit(b, moved);
    assert_true(bvh_sah_cost(b) <= 1.1 * cost);
    bvh_refit(b, m->positions);
    assert_true(bvh_sah_cost(b) == cost); /* the same boxes again, bit for bit */
    bvh_destroy(&b);
    free(moved);
    /* The reference point of the measure: one leaf over a few triangles. */
    const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t f[] = {0, 1, 2, 0, 1, 3};
    b = build_or_fail(p, 4, f, 2);
    assert_int_equal(bvh_leaf_count(b), 1);
    assert_true(bvh_sah_cost(b) == 2.0);
    bvh_destroy(&b);
    assert_true(bvh_sah_cost(NULL) == 0.0);
}

static void test_bvh_spot_tree_quality(void **state)
{
    (void)state;
    mesh_t m = {0};
    load_or_fail(SPOT, &m);
    check_tree_quality(&m);
    mesh_free(&m);
}

static void test_bvh_feline_tree_quality(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED(FELINE);
    mesh_t m = {0};
    load_or_fail(mt_test_shared(FELINE), &m);
    check_tree_quality(&m);
    /* A ~50k mesh also checks correctness at scale, on fewer rays. */
    bvh_t *b = build_or_fail(m.positions, m.vertex_count, m.faces, m.face_count);
    cast_random_rays(b, m.positions, m.vertex_count, m.faces, m.face_count, 300, 3);
    bvh_destroy(&b);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bvh_spot_matches_brute_force),
        cmocka_unit_test(test_bvh_soup_matches_brute_force),
        cmocka_unit_test(test_bvh_refit_after_wave_matches_brute_force),
        cmocka_unit_test(test_bvh_misses),
        cmocka_unit_test(test_bvh_flat_grid_axis_rays_watertight),
        cmocka_unit_test(test_bvh_degenerate_triangles),
        cmocka_unit_test(test_bvh_identical_centroids),
        cmocka_unit_test(test_bvh_empty_mesh),
        cmocka_unit_test(test_bvh_build_rejects_bad_input),
        cmocka_unit_test(test_bvh_hit_vertex_is_largest_weight),
        cmocka_unit_test(test_bvh_spot_tree_quality),
        cmocka_unit_test(test_bvh_feline_tree_quality),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
