/* mesh_vertex_normals vs analytic normals: planes, a sphere, a weighted corner, rigid motion. */
#include "helpers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mesh/normals.h"

static float angle_between(const float *a, const float *b)
{
    float d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    float la = sqrtf(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    float lb = sqrtf(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    float c = d / (la * lb);
    c = c > 1.0f ? 1.0f : (c < -1.0f ? -1.0f : c);
    return acosf(c);
}

static void assert_unit(const float *n)
{
    float l = sqrtf(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (fabsf(l - 1.0f) > 1e-5f)
        fail_msg("normal (%g, %g, %g) has length %g", n[0], n[1], n[2], l);
}

/* (k+1)×(k+1) grid on z = 0, triangles counter-clockwise seen from +z. */
static void grid(uint32_t k, float *pos, uint32_t *faces)
{
    for (uint32_t j = 0; j <= k; j++)
        for (uint32_t i = 0; i <= k; i++) {
            float *p = pos + 3 * (j * (k + 1) + i);
            /* Uneven spacing so the triangles have different areas. */
            p[0] = (float)i + 0.3f * (float)(i * i) / (float)k;
            p[1] = (float)j * 0.7f;
            p[2] = 0.0f;
        }
    uint32_t f = 0;
    for (uint32_t j = 0; j < k; j++)
        for (uint32_t i = 0; i < k; i++) {
            uint32_t a = j * (k + 1) + i, b = a + 1, c = a + k + 1, d = c + 1;
            faces[3 * f + 0] = a, faces[3 * f + 1] = b, faces[3 * f + 2] = d, f++;
            faces[3 * f + 0] = a, faces[3 * f + 1] = d, faces[3 * f + 2] = c, f++;
        }
}

static void test_normals_plane_is_up(void **state)
{
    (void)state;
    enum { K = 6, NV = (K + 1) * (K + 1), NF = 2 * K * K };
    float pos[3 * NV], n[3 * NV];
    uint32_t faces[3 * NF];
    grid(K, pos, faces);
    assert_int_equal(mesh_vertex_normals(pos, NV, faces, NF, n), 0);
    for (int v = 0; v < NV; v++) {
        assert_float_equal(n[3 * v + 0], 0.0f, 1e-6f);
        assert_float_equal(n[3 * v + 1], 0.0f, 1e-6f);
        assert_float_equal(n[3 * v + 2], 1.0f, 1e-6f);
    }
}

/* A rigid motion of the mesh rotates the normals and ignores the translation. */
static void test_normals_rigid_motion(void **state)
{
    (void)state;
    enum { K = 5, NV = (K + 1) * (K + 1), NF = 2 * K * K };
    float pos[3 * NV], n[3 * NV];
    uint32_t faces[3 * NF];
    grid(K, pos, faces);
    /* Rotation by 50° about the unit axis (1,2,2)/3, then translation. */
    float ax = 1.0f / 3, ay = 2.0f / 3, az = 2.0f / 3, t = 50.0f * 3.14159265f / 180.0f;
    float c = cosf(t), s = sinf(t), C = 1 - c;
    float R[9] = {c + ax * ax * C,      ax * ay * C - az * s, ax * az * C + ay * s,
                  ay * ax * C + az * s, c + ay * ay * C,      ay * az * C - ax * s,
                  az * ax * C - ay * s, az * ay * C + ax * s, c + az * az * C};
    for (int v = 0; v < NV; v++) {
        float *p = pos + 3 * v, q[3];
        for (int r = 0; r < 3; r++)
            q[r] = R[3 * r] * p[0] + R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2];
        p[0] = q[0] + 10.0f, p[1] = q[1] - 3.0f, p[2] = q[2] + 0.5f;
    }
    mesh_vertex_normals(pos, NV, faces, NF, n);
    const float want[3] = {R[2], R[5], R[8]}; /* R · (0,0,1) */
    for (int v = 0; v < NV; v++) {
        assert_unit(n + 3 * v);
        if (angle_between(n + 3 * v, want) > 1e-5f)
            fail_msg("vertex %d: normal off by %g rad", v, angle_between(n + 3 * v, want));
    }
}

/* Two triangles at a corner: one in the xy plane (normal +z, area 2), one in
 * the xz plane (normal −y, area 0.5). Area weighting gives (0,−0.5,2)/|…|;
 * an unweighted average would give (0,−1,1)/√2. */
static void test_normals_area_weighted_corner(void **state)
{
    (void)state;
    const float pos[] = {
        0, 0, 0, /* 0: shared corner */
        2, 0, 0, /* 1 */
        0, 2, 0, /* 2 */
        1, 0, 0, /* 3 */
        0, 0, 1, /* 4 */
    };
    const uint32_t faces[] = {0, 1, 2, 0, 3, 4}; /* (1,0,0)×(0,0,1) = (0,−1,0) */
    float n[15];
    assert_int_equal(mesh_vertex_normals(pos, 5, faces, 2, n), 0);
    float l = sqrtf(0.25f + 4.0f);
    assert_float_equal(n[0], 0.0f, 1e-6f);
    assert_float_equal(n[1], -0.5f / l, 1e-6f);
    assert_float_equal(n[2], 2.0f / l, 1e-6f);
    /* Vertex 2 only touches the first triangle. */
    assert_float_equal(n[6], 0.0f, 1e-6f);
    assert_float_equal(n[7], 0.0f, 1e-6f);
    assert_float_equal(n[8], 1.0f, 1e-6f);
    /* Vertex 4 only touches the second. */
    assert_float_equal(n[13], -1.0f, 1e-6f);
}

/* Icosphere: area-weighted normals converge to the radial direction. */
static uint32_t midpoint(float *pos, uint32_t *nv, uint32_t *cache, uint32_t cap, uint32_t a,
                         uint32_t b)
{
    uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
    for (uint32_t i = 0; i < cap; i += 3)
        if (cache[i] == lo + 1 && cache[i + 1] == hi)
            return cache[i + 2];
        else if (cache[i] == 0) {
            float *p = pos + 3 * *nv, *pa = pos + 3 * a, *pb = pos + 3 * b;
            for (int k = 0; k < 3; k++)
                p[k] = 0.5f * (pa[k] + pb[k]);
            float l = sqrtf(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
            for (int k = 0; k < 3; k++)
                p[k] /= l;
            cache[i] = lo + 1, cache[i + 1] = hi, cache[i + 2] = *nv;
            return (*nv)++;
        }
    fail_msg("midpoint cache full");
    return 0;
}

/* Worst angle (rad) between the computed normal and the radial direction
 * on an icosphere subdivided `levels` times. */
static float icosphere_worst(int levels, uint32_t expect_nv)
{
    enum { MAXV = 2600, MAXF = 20 * 256 };
    float *pos = calloc(3 * MAXV, sizeof(float)), *n = calloc(3 * MAXV, sizeof(float));
    uint32_t *faces = calloc(3 * MAXF, sizeof(uint32_t));
    uint32_t *next = calloc(3 * MAXF, sizeof(uint32_t));
    const uint32_t cache_cap = 3 * 8000;
    uint32_t *cache = calloc(cache_cap, sizeof(uint32_t));
    assert_non_null(pos);
    assert_non_null(n);
    assert_non_null(faces);
    assert_non_null(next);
    assert_non_null(cache);
    const float t = (1.0f + sqrtf(5.0f)) / 2.0f;
    const float ico[12][3] = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0},
                              {0, -1, t}, {0, 1, t},  {0, -1, -t}, {0, 1, -t},
                              {t, 0, -1}, {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
    const uint32_t ifaces[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    uint32_t nv = 12, nf = 20;
    for (uint32_t i = 0; i < 12; i++) {
        float l = sqrtf(ico[i][0] * ico[i][0] + ico[i][1] * ico[i][1] + ico[i][2] * ico[i][2]);
        for (int k = 0; k < 3; k++)
            pos[3 * i + k] = ico[i][k] / l;
    }
    memcpy(faces, ifaces, sizeof ifaces);
    for (int level = 0; level < levels; level++) {
        memset(cache, 0, cache_cap * sizeof(uint32_t));
        uint32_t m = 0;
        for (uint32_t f = 0; f < nf; f++) {
            uint32_t a = faces[3 * f], b = faces[3 * f + 1], c = faces[3 * f + 2];
            uint32_t ab = midpoint(pos, &nv, cache, cache_cap, a, b);
            uint32_t bc = midpoint(pos, &nv, cache, cache_cap, b, c);
            uint32_t ca = midpoint(pos, &nv, cache, cache_cap, c, a);
            const uint32_t tri[4][3] = {{a, ab, ca}, {b, bc, ab}, {c, ca, bc}, {ab, bc, ca}};
            memcpy(next + 3 * m, tri, sizeof tri);
            m += 4;
        }
        nf = m;
        memcpy(faces, next, (size_t)nf * 3 * sizeof(uint32_t));
    }
    assert_int_equal(nv, expect_nv);
    assert_int_equal(mesh_vertex_normals(pos, nv, faces, nf, n), 0);
    float worst = 0.0f;
    for (uint32_t v = 0; v < nv; v++) {
        assert_unit(n + 3 * v);
        float a = angle_between(n + 3 * v, pos + 3 * v); /* outward radial */
        worst = a > worst ? a : worst;
    }
    free(pos), free(n), free(faces), free(next), free(cache);
    return worst;
}

/* Icosphere: the normals point outwards, are exactly radial at the 12
 * symmetric vertices of level 0, and converge to the radial direction as
 * the mesh is refined (the error falls by about half per level: O(h)). */
static void test_normals_sphere_radial(void **state)
{
    (void)state;
    float e0 = icosphere_worst(0, 12);
    float e2 = icosphere_worst(2, 162);
    float e3 = icosphere_worst(3, 642);
    float e4 = icosphere_worst(4, 2562);
    printf("icosphere worst error: level0 %g, level2 %g, level3 %g, level4 %g rad\n", e0, e2, e3,
           e4);
    assert_true(e0 < 1e-5f);
    assert_true(e2 < 0.05f);
    assert_true(e3 < 0.65f * e2);
    assert_true(e4 < 0.65f * e3);
}

/* Unused vertices and degenerate triangles give (0,0,0) and are counted;
 * out-of-range faces are skipped. */
static void test_normals_degenerate_and_unused(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5, 2, 2, 2};
    const uint32_t faces[] = {
        0, 1, 2,  /* good */
        3, 3, 3,  /* degenerate: vertex 3 only here */
        0, 1, 99, /* out of range: skipped */
    };
    float n[15];
    memset(n, 0x7f, sizeof n);
    assert_int_equal(mesh_vertex_normals(pos, 5, faces, 3, n), 2);
    assert_float_equal(n[2], 1.0f, 1e-6f);
    for (int k = 9; k < 15; k++)
        assert_float_equal(n[k], 0.0f, 0.0f);
}

/* Tiny and huge meshes: the normalisation neither underflows nor overflows. */
static void test_normals_extreme_scales(void **state)
{
    (void)state;
    const float scales[] = {1e-18f, 1e-6f, 1e6f, 1e17f};
    for (size_t s = 0; s < sizeof scales / sizeof scales[0]; s++) {
        float k = scales[s];
        const float pos[] = {0, 0, 0, k, 0, 0, 0, k, 0};
        const uint32_t faces[] = {0, 1, 2};
        float n[9];
        assert_int_equal(mesh_vertex_normals(pos, 3, faces, 1, n), 0);
        for (int v = 0; v < 3; v++) {
            assert_float_equal(n[3 * v + 2], 1.0f, 1e-6f);
            assert_unit(n + 3 * v);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_normals_plane_is_up),
        cmocka_unit_test(test_normals_rigid_motion),
        cmocka_unit_test(test_normals_area_weighted_corner),
        cmocka_unit_test(test_normals_sphere_radial),
        cmocka_unit_test(test_normals_degenerate_and_unused),
        cmocka_unit_test(test_normals_extreme_scales),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
