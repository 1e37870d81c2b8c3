/* curvature_taubin vs analytic answers: sphere, cylinder, plane, sign, rigid motion, degeneracy. */
#include "helpers.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/error.h"
#include "mesh/curvature.h"
#include "mesh/mesh.h"

#define PI 3.14159265358979323846

/* ---- mesh builders ------------------------------------------------------ */

/* Projects (x,y,z) onto the sphere of radius r, in double, so that the same
 * input always gives the same float bits. */
static void project(double x, double y, double z, double r, float *out)
{
    double s = r / sqrt(x * x + y * y + z * z);
    out[0] = (float)(x * s), out[1] = (float)(y * s), out[2] = (float)(z * s);
}

/* Icosphere of radius r after `levels` midpoint subdivisions, as a triangle
 * soup (3 input vertices per face, counter-clockwise seen from outside).
 * Shared midpoints are computed from the same two float points (a+b == b+a
 * bit for bit), so mesh_topology_build welds the soup into the closed
 * sphere with 10·4^levels + 2 vertices; that exercises welded_rep too. */
static void icosphere(unsigned levels, double r, mesh_t *m)
{
    const double p = (1.0 + sqrt(5.0)) / 2.0;
    const double iv[12][3] = {{-1, p, 0}, {1, p, 0},   {-1, -p, 0}, {1, -p, 0},
                              {0, -1, p}, {0, 1, p},   {0, -1, -p}, {0, 1, -p},
                              {p, 0, -1}, {p, 0, 1},   {-p, 0, -1}, {-p, 0, 1}};
    const uint32_t ifc[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    uint32_t nf = 20;
    for (unsigned l = 0; l < levels; l++)
        nf *= 4;
    float *tri = malloc(sizeof(float) * 9 * nf), *tmp = malloc(sizeof(float) * 9 * nf);
    assert_non_null(tri);
    assert_non_null(tmp);
    for (uint32_t f = 0; f < 20; f++)
        for (int c = 0; c < 3; c++) {
            const double *v = iv[ifc[f][c]];
            project(v[0], v[1], v[2], r, tri + 9 * f + 3 * c);
        }
    uint32_t cur = 20;
    for (unsigned l = 0; l < levels; l++) {
        for (uint32_t f = 0; f < cur; f++) {
            const float *a = tri + 9 * f, *b = a + 3, *c = a + 6;
            float ab[3], bc[3], ca[3];
            project((double)a[0] + b[0], (double)a[1] + b[1], (double)a[2] + b[2], r, ab);
            project((double)b[0] + c[0], (double)b[1] + c[1], (double)b[2] + c[2], r, bc);
            project((double)c[0] + a[0], (double)c[1] + a[1], (double)c[2] + a[2], r, ca);
            const float *out[4][3] = {{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}};
            for (int k = 0; k < 4; k++)
                for (int q = 0; q < 3; q++)
                    memcpy(tmp + 9 * (4 * f + k) + 3 * q, out[k][q], sizeof(float) * 3);
        }
        cur *= 4;
        float *sw = tri;
        tri = tmp;
        tmp = sw;
    }
    free(tmp);
    assert_int_equal(mesh_alloc(m, 3 * nf, nf), 0);
    memcpy(m->positions, tri, sizeof(float) * 9 * nf);
    for (uint32_t i = 0; i < 3 * nf; i++)
        m->faces[i] = i;
    free(tri);
}

/* Positive when face f faces outwards: its normal points away from the
 * origin (sphere) or from the z axis (cylinder != 0). */
static double face_outwardness(const float *pos, const uint32_t *f, int cylinder)
{
    const float *a = pos + 3 * f[0], *b = pos + 3 * f[1], *c = pos + 3 * f[2];
    double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                   e1[0] * e2[1] - e1[1] * e2[0]};
    double g[3] = {a[0] + b[0] + c[0], a[1] + b[1] + c[1], cylinder ? 0.0 : a[2] + b[2] + c[2]};
    return n[0] * g[0] + n[1] * g[1] + n[2] * g[2];
}

/* Open cylinder of radius r around the z axis: `rings` rings of `around`
 * vertices. staggered != 0 shifts every other ring by half a step and spaces
 * the rings by √3/2 of the chord, so every triangle is (nearly) equilateral
 * and every interior vertex has six evenly spread neighbours; staggered == 0
 * is the plain quad grid split along one diagonal (spacing = chord). */
static void cylinder(uint32_t around, uint32_t rings, double r, int staggered, mesh_t *m)
{
    uint32_t nv = around * rings, nf = 2 * around * (rings - 1);
    assert_int_equal(mesh_alloc(m, nv, nf), 0);
    double chord = 2.0 * r * sin(PI / around);
    double h = staggered ? chord * sqrt(3.0) / 2.0 : chord;
    for (uint32_t j = 0; j < rings; j++)
        for (uint32_t i = 0; i < around; i++) {
            double a = 2.0 * PI * (i + (staggered && (j & 1) ? 0.5 : 0.0)) / around;
            float *p = m->positions + 3 * (j * around + i);
            p[0] = (float)(r * cos(a)), p[1] = (float)(r * sin(a)), p[2] = (float)(j * h);
        }
    uint32_t f = 0;
    for (uint32_t j = 0; j + 1 < rings; j++)
        for (uint32_t i = 0; i < around; i++) {
            uint32_t i1 = (i + 1) % around;
            uint32_t a = j * around + i, b = j * around + i1;
            uint32_t c = (j + 1) * around + i, d = (j + 1) * around + i1;
            uint32_t t[6];
            if (!staggered || !(j & 1)) { /* upper ring shifted forward (or not at all) */
                uint32_t s[6] = {a, b, c, c, b, d};
                if (!staggered)
                    s[3] = b, s[4] = d, s[5] = c;
                memcpy(t, s, sizeof t);
            } else { /* lower ring shifted forward */
                uint32_t s[6] = {a, b, d, c, a, d};
                memcpy(t, s, sizeof t);
            }
            memcpy(m->faces + 3 * f, t, sizeof(uint32_t) * 6);
            f += 2;
        }
    for (uint32_t k = 0; k < nf; k++)
        assert_true(face_outwardness(m->positions, m->faces + 3 * k, 1) > 0.0);
}

/* (k+1)×(k+1) grid on z = 0 with uneven spacing, counter-clockwise from +z. */
static void grid(uint32_t k, mesh_t *m)
{
    assert_int_equal(mesh_alloc(m, (k + 1) * (k + 1), 2 * k * k), 0);
    for (uint32_t j = 0; j <= k; j++)
        for (uint32_t i = 0; i <= k; i++) {
            float *p = m->positions + 3 * (j * (k + 1) + i);
            p[0] = (float)i + 0.3f * (float)(i * i) / (float)k + 0.2f * (float)(j % 3);
            p[1] = (float)j * 0.7f + 0.1f * (float)(i % 2);
            p[2] = 0.0f;
        }
    uint32_t f = 0;
    for (uint32_t j = 0; j < k; j++)
        for (uint32_t i = 0; i < k; i++) {
            uint32_t a = j * (k + 1) + i, b = a + 1, c = a + k + 1, d = c + 1;
            uint32_t *F = m->faces + 3 * f;
            F[0] = a, F[1] = b, F[2] = d, F[3] = a, F[4] = d, F[5] = c;
            f += 2;
        }
}

/* Rotation by `deg` about the unit axis (1,2,2)/3, then translation by tr. */
static void rigid_motion(float *pos, uint32_t n, double deg, const double tr[3], double R[9])
{
    double ax = 1.0 / 3, ay = 2.0 / 3, az = 2.0 / 3, t = deg * PI / 180.0;
    double c = cos(t), s = sin(t), C = 1 - c;
    double Q[9] = {c + ax * ax * C,      ax * ay * C - az * s, ax * az * C + ay * s,
                   ay * ax * C + az * s, c + ay * ay * C,      ay * az * C - ax * s,
                   az * ax * C - ay * s, az * ay * C + ax * s, c + az * az * C};
    memcpy(R, Q, sizeof Q);
    for (uint32_t v = 0; v < n; v++) {
        float *p = pos + 3 * v;
        double q[3];
        for (int r = 0; r < 3; r++)
            q[r] = R[3 * r] * p[0] + R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2] + tr[r];
        p[0] = (float)q[0], p[1] = (float)q[1], p[2] = (float)q[2];
    }
}

/* ---- checks ------------------------------------------------------------- */

static const float *wpos(const mesh_topology_t *t, const mesh_t *m, uint32_t w)
{
    return m->positions + 3 * (size_t)t->welded_rep[w];
}

static double len3(const float *v)
{
    return sqrt((double)v[0] * v[0] + (double)v[1] * v[1] + (double)v[2] * v[2]);
}

static double dotf(const float *a, const float *b)
{
    return (double)a[0] * b[0] + (double)a[1] * b[1] + (double)a[2] * b[2];
}

/* Angle between two vectors by atan2(|a×b|, a·b): unlike acos it does not
 * turn a float rounding of 1e-8 into 1e-4 rad. */
static double angle(const double a[3], const double b[3])
{
    double x[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    return atan2(sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]),
                 a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}

static double angle_f(const float *a, const double b[3])
{
    double ad[3] = {a[0], a[1], a[2]};
    return angle(ad, b);
}

/* Every output finite, normals and directions unit, directions tangent and
 * forming a right-handed frame with the normal, k1 >= k2, mean = (k1+k2)/2. */
static void assert_well_formed(const curvature_t *c)
{
    for (uint32_t v = 0; v < c->count; v++) {
        const float *n = c->normal + 3 * v, *d1 = c->dir1 + 3 * v, *d2 = c->dir2 + 3 * v;
        for (int k = 0; k < 3; k++)
            if (!isfinite(n[k]) || !isfinite(d1[k]) || !isfinite(d2[k]))
                fail_msg("vertex %u: non-finite normal or direction", v);
        if (!isfinite(c->k1[v]) || !isfinite(c->k2[v]) || !isfinite(c->mean[v]) ||
            !isfinite(c->area[v]))
            fail_msg("vertex %u: non-finite curvature (%g, %g, %g) or area %g", v, c->k1[v],
                     c->k2[v], c->mean[v], c->area[v]);
        if (fabs(len3(n) - 1) > 1e-5 || fabs(len3(d1) - 1) > 1e-5 || fabs(len3(d2) - 1) > 1e-5)
            fail_msg("vertex %u: frame not unit (%g %g %g)", v, len3(n), len3(d1), len3(d2));
        if (fabs(dotf(n, d1)) > 1e-5 || fabs(dotf(n, d2)) > 1e-5 || fabs(dotf(d1, d2)) > 1e-5)
            fail_msg("vertex %u: frame not orthogonal", v);
        float x[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2],
                      d1[0] * d2[1] - d1[1] * d2[0]};
        if (dotf(x, n) < 0.99)
            fail_msg("vertex %u: (dir1, dir2, normal) not right-handed", v);
        if (c->k1[v] < c->k2[v])
            fail_msg("vertex %u: k1 %g < k2 %g", v, c->k1[v], c->k2[v]);
        double h = 0.5 * ((double)c->k1[v] + c->k2[v]);
        if (fabs(h - c->mean[v]) > 1e-5 * (1.0 + fabs(h)))
            fail_msg("vertex %u: mean %g != (k1+k2)/2 = %g", v, c->mean[v], h);
    }
}

static void build(const mesh_t *m, mesh_topology_t *t, curvature_t *c)
{
    assert_int_equal(mesh_topology_build(m, t), 0);
    assert_int_equal(curvature_taubin(t, m->positions, c), 0);
    assert_int_equal(c->count, t->welded_count);
    assert_well_formed(c);
}

#define assert_double_near(a, b, eps)                                                           \
    do {                                                                                       \
        double a_ = (a), b_ = (b);                                                             \
        if (!(fabs(a_ - b_) <= (eps)))                                                         \
            fail_msg("%s = %.17g, expected %.17g", #a, a_, b_);                                \
    } while (0)

/* ---- tests -------------------------------------------------------------- */

static void test_curvature_sphere_matches_radius(void **state)
{
    (void)state;
    const double r = 2.5;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    icosphere(5, r, &m);
    build(&m, &t, &c);
    assert_int_equal(t.welded_count, 10 * 1024 + 2);
    assert_true(mesh_topology_closed(&t));
    assert_int_equal(c.fallback_count, 0);

    double max_h = 0, max_k = 0, max_k5 = 0, max_ang = 0, area = 0;
    for (uint32_t v = 0; v < t.welded_count; v++) {
        const float *p = wpos(&t, &m, v);
        double pd[3] = {p[0], p[1], p[2]};
        max_ang = fmax(max_ang, angle_f(c.normal + 3 * v, pd));
        max_h = fmax(max_h, fabs(c.mean[v] * r - 1.0));
        double dk = fmax(fabs(c.k1[v] * r - 1.0), fabs(c.k2[v] * r - 1.0));
        max_k = fmax(max_k, dk);
        if (t.vv_offset[v + 1] - t.vv_offset[v] == 5)
            max_k5 = fmax(max_k5, dk);
        area += c.area[v];
    }
    uint32_t *all = malloc(sizeof(uint32_t) * t.welded_count);
    assert_non_null(all);
    for (uint32_t v = 0; v < t.welded_count; v++)
        all[v] = v;
    double node = curvature_area_weighted_mean(&c, all, t.welded_count);
    free(all);
    print_message("sphere r=%.2f, %u vertices: max |H r - 1| = %.3e, max |k r - 1| = %.3e, "
                  "(valence 5: %.3e), area-weighted |H r - 1| = %.3e, max normal angle = %.3e rad, "
                  "area/(4 pi r^2) - 1 = %.3e\n",
                  r, t.welded_count, max_h, max_k, max_k5, fabs(node * r - 1), max_ang,
                  area / (4 * PI * r * r) - 1);
    assert_true(max_h < 0.02);
    assert_true(fabs(node * r - 1.0) < 0.002);
    /* k1 and k2 rest on Taubin's 3:1 relation, which assumes evenly spread
     * edge directions: the midpoint icosphere's hexagons are sheared by up to
     * ~6° and 17 % in length, and k1 − k2 = 4(m1 − m2) amplifies that to up to
     * 25 % (it does not shrink with refinement). Where the 1-ring is
     * symmetric (the twelve valence-5 vertices) they are exact. The mean, a
     * trace, does not depend on the spread. */
    assert_true(max_k < 0.3);
    assert_true(max_k5 < 1e-3);
    assert_true(max_ang < 0.01);
    assert_true(fabs(area / (4 * PI * r * r) - 1) < 0.01);

    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* Reversed winding: normals point inwards and every curvature flips sign. */
static void test_curvature_sphere_inward_flips_sign(void **state)
{
    (void)state;
    const double r = 2.5;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    icosphere(4, r, &m);
    for (uint32_t f = 0; f < m.face_count; f++) {
        uint32_t s = m.faces[3 * f + 1];
        m.faces[3 * f + 1] = m.faces[3 * f + 2];
        m.faces[3 * f + 2] = s;
    }
    build(&m, &t, &c);
    for (uint32_t v = 0; v < t.welded_count; v++) {
        const float *p = wpos(&t, &m, v);
        assert_true(dotf(c.normal + 3 * v, p) / len3(p) < -0.999);
        assert_true(fabs(c.mean[v] * r + 1.0) < 0.02);
        assert_true(fabs(c.k1[v] * r + 1.0) < 0.3); /* see the previous test */
        assert_true(fabs(c.k2[v] * r + 1.0) < 0.3);
        assert_true(c.k1[v] < 0.0f);
    }
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* A rotation plus translation rotates the normals and leaves curvatures and
 * areas unchanged (up to float rounding of the moved positions). */
static void test_curvature_sphere_rigid_motion_invariant(void **state)
{
    (void)state;
    const double r = 2.5, tr[3] = {1.25, -2.0, 0.75};
    double R[9];
    mesh_t m, moved;
    mesh_topology_t t, tm;
    curvature_t c, cm;
    icosphere(4, r, &m);
    build(&m, &t, &c);
    assert_int_equal(mesh_copy(&moved, &m), 0);
    rigid_motion(moved.positions, moved.vertex_count, 37.0, tr, R);
    build(&moved, &tm, &cm);
    /* Welding is by bit pattern, so the rotated soup may weld differently only
     * if rounding made two distinct points equal: it must not here. */
    assert_int_equal(tm.welded_count, t.welded_count);
    double max_dk = 0, max_dn = 0, max_da = 0;
    for (uint32_t v = 0; v < t.welded_count; v++) {
        uint32_t w = tm.weld[t.welded_rep[v]];
        const float *n = c.normal + 3 * v;
        double rn[3];
        for (int k = 0; k < 3; k++)
            rn[k] = R[3 * k] * n[0] + R[3 * k + 1] * n[1] + R[3 * k + 2] * n[2];
        const float *nm = cm.normal + 3 * w;
        double dn = fabs(rn[0] - nm[0]) + fabs(rn[1] - nm[1]) + fabs(rn[2] - nm[2]);
        max_dn = fmax(max_dn, dn);
        max_dk = fmax(max_dk, fabs(c.mean[v] - cm.mean[w]) * r);
        max_dk = fmax(max_dk, fabs(c.k1[v] - cm.k1[w]) * r);
        max_dk = fmax(max_dk, fabs(c.k2[v] - cm.k2[w]) * r);
        max_da = fmax(max_da, fabs(c.area[v] - cm.area[w]) / c.area[v]);
    }
    print_message("rigid motion: max |dk| r = %.3e, max |dn| = %.3e, max rel |da| = %.3e\n",
                  max_dk, max_dn, max_da);
    assert_true(max_dk < 5e-3);
    assert_true(max_dn < 1e-4);
    assert_true(max_da < 1e-4);
    curvature_free(&c);
    curvature_free(&cm);
    mesh_topology_free(&t);
    mesh_topology_free(&tm);
    mesh_free(&m);
    mesh_free(&moved);
}

/* Interior vertices of a cylinder: H = 1/(2r), k1 = 1/r along the circle,
 * k2 = 0 along the axis, normals radial. */
static void check_cylinder(int staggered, double tol_h, double tol_k1, double tol_k2,
                           double min_axis)
{
    const double r = 1.5;
    const uint32_t around = 64, rings = 80, margin = 4;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    cylinder(around, rings, r, staggered, &m);
    build(&m, &t, &c);
    assert_int_equal(t.welded_count, around * rings);
    double max_h = 0, max_k1 = 0, max_k2 = 0, min_ax = 1, max_ang = 0;
    for (uint32_t j = margin; j + margin < rings; j++)
        for (uint32_t i = 0; i < around; i++) {
            uint32_t v = t.weld[j * around + i];
            const float *p = wpos(&t, &m, v);
            double radial[3] = {p[0], p[1], 0.0};
            max_ang = fmax(max_ang, angle_f(c.normal + 3 * v, radial));
            max_h = fmax(max_h, fabs(c.mean[v] * 2 * r - 1.0));
            max_k1 = fmax(max_k1, fabs(c.k1[v] * r - 1.0));
            max_k2 = fmax(max_k2, fabs(c.k2[v] * r));
            min_ax = fmin(min_ax, fabs(c.dir2[3 * v + 2]));
        }
    print_message("cylinder (%s) r=%.2f, %ux%u: max |2 H r - 1| = %.3e, max |k1 r - 1| = %.3e, "
                  "max |k2 r| = %.3e, min |dir2 . axis| = %.6f, max normal angle = %.3e rad\n",
                  staggered ? "equilateral" : "quad grid", r, around, rings, max_h, max_k1,
                  max_k2, min_ax, max_ang);
    assert_true(max_h < tol_h);
    assert_true(max_k1 < tol_k1);
    assert_true(max_k2 < tol_k2);
    assert_true(min_ax > min_axis);
    assert_true(max_ang < 1e-5);
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_curvature_cylinder_equilateral(void **state)
{
    (void)state;
    check_cylinder(1, 0.05, 0.05, 0.05, 0.999);
}

/* The plain split quad grid has edge directions 0°, 45°, 90°, 180°, 225°,
 * 270° (one diagonal only): far from evenly spread, so Taubin's 3:1 relation
 * misses k1 and k2 by about 25 % and tilts dir2 by ~13°, while the trace
 * (the mean) stays exact. */
static void test_curvature_cylinder_quad_grid(void **state)
{
    (void)state;
    check_cylinder(0, 0.05, 0.3, 0.3, 0.95);
}

static void test_curvature_plane_is_flat(void **state)
{
    (void)state;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    grid(9, &m);
    build(&m, &t, &c);
    assert_int_equal(c.fallback_count, 0);
    for (uint32_t v = 0; v < t.welded_count; v++) {
        assert_float_equal(c.normal[3 * v + 2], 1.0f, 1e-6f);
        assert_float_equal(c.k1[v], 0.0f, 1e-6f);
        assert_float_equal(c.k2[v], 0.0f, 1e-6f);
        assert_float_equal(c.mean[v], 0.0f, 1e-6f);
    }
    curvature_free(&c);
    mesh_topology_free(&t);

    /* Tilted and moved, the plane stays flat up to float rounding. */
    double R[9], tr[3] = {3.0, -1.0, 2.0};
    rigid_motion(m.positions, m.vertex_count, 63.0, tr, R);
    build(&m, &t, &c);
    for (uint32_t v = 0; v < t.welded_count; v++) {
        assert_true(fabs(c.k1[v]) < 1e-4 && fabs(c.k2[v]) < 1e-4 && fabs(c.mean[v]) < 1e-4);
        double up[3] = {R[2], R[5], R[8]}; /* the rotated +z */
        assert_true(angle_f(c.normal + 3 * v, up) < 1e-5);
    }
    /* Total vertex area = plane area (sum of triangle areas). */
    double tri = 0, vert = 0;
    for (uint32_t f = 0; f < m.face_count; f++) {
        const uint32_t *F = m.faces + 3 * f;
        const float *a = m.positions + 3 * F[0], *b = m.positions + 3 * F[1],
                    *d = m.positions + 3 * F[2];
        float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        float e2[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
        float x[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                      e1[0] * e2[1] - e1[1] * e2[0]};
        tri += 0.5 * len3(x);
    }
    for (uint32_t v = 0; v < t.welded_count; v++)
        vert += c.area[v];
    assert_true(fabs(vert - tri) < 1e-5 * tri);
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* Every degenerate configuration at once; nothing may be NaN or infinite. */
static void test_curvature_degenerate_inputs_are_finite(void **state)
{
    (void)state;
    /* 0..2: a lone triangle (boundary everywhere). 3: unreferenced.
     * 4..6: collinear (zero-area) triangle. 7, 8 (= copy of 7), 9: a face
     * that welds into a repeated corner. 10..13 and 19: a non-manifold fan of
     * three triangles on edge 10-11. 14..16 twice with opposite winding: the
     * normals cancel. 17, 18: only a degenerate face (17,17,18) by index. */
    const float P[20][3] = {
        {0, 0, 0},   {1, 0, 0},     {0, 1, 0},    {5, 5, 5},  {2, 0, 0},    {3, 0, 0},
        {4, 0, 0},   {0, 0, 3},     {0, 0, 3},    {1, 0, 3},  {10, 0, 0},   {10, 1, 0},
        {11, 0, 0},  {9, 0, 1},     {20, 0, 0},   {21, 0, 0}, {20, 1, 0},   {30, 0, 0},
        {31, 0, 0},  {9, 0, -1}};
    const uint32_t F[][3] = {{0, 1, 2},    {4, 5, 6},    {7, 8, 9},    {10, 11, 12},
                             {11, 10, 13}, {10, 11, 19}, {14, 15, 16}, {14, 16, 15},
                             {17, 17, 18}};
    const uint32_t nf = sizeof F / sizeof F[0];
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    assert_int_equal(mesh_alloc(&m, 20, nf), 0);
    memcpy(m.positions, P, sizeof P);
    memcpy(m.faces, F, sizeof F);
    build(&m, &t, &c);
    assert_true(t.nonmanifold_edge_count > 0);
    /* Fallbacks: the unreferenced vertex, the collinear triangle's three,
     * the welded degenerate face's two, the cancelling pair's three, and 17, 18. */
    assert_int_equal(c.fallback_count, 1 + 3 + 2 + 3 + 2);
    const uint32_t flat[] = {3, 4, 5, 6, 7, 9, 14, 15, 16, 17, 18};
    for (size_t i = 0; i < sizeof flat / sizeof flat[0]; i++) {
        uint32_t w = t.weld[flat[i]];
        assert_float_equal(c.normal[3 * w + 2], 1.0f, 0.0f);
        assert_float_equal(c.k1[w], 0.0f, 0.0f);
        assert_float_equal(c.k2[w], 0.0f, 0.0f);
        assert_float_equal(c.mean[w], 0.0f, 0.0f);
    }
    assert_float_equal(c.area[t.weld[3]], 0.0f, 0.0f);
    assert_float_equal(c.area[t.weld[0]], 0.5f / 3.0f, 1e-7f);
    /* A flat lone triangle has zero curvature and the right normal. */
    assert_float_equal(c.mean[t.weld[0]], 0.0f, 0.0f);
    assert_float_equal(c.normal[3 * t.weld[0] + 2], 1.0f, 1e-7f);
    curvature_free(&c);

    /* The same topology with moved positions. Moving 1 onto 2 gives the lone
     * triangle a zero-length edge and zero area: a triangle with two usable
     * edges at a corner always has area, so "a vertex with a single
     * neighbour" reduces to this case, and its corners fall back. Moving 11
     * onto 10 does the same to the whole non-manifold fan (10..13, 19). */
    float *q = malloc(sizeof P);
    assert_non_null(q);
    memcpy(q, P, sizeof P);
    memcpy(q + 3, P[2], sizeof P[2]);
    memcpy(q + 3 * 11, P[10], sizeof P[10]);
    assert_int_equal(curvature_taubin(&t, q, &c), 0);
    assert_well_formed(&c);
    assert_int_equal(c.fallback_count, 11 + 3 + 5);
    curvature_free(&c);
    /* Everything collapsed onto one point leaves nothing usable at all. */
    for (uint32_t v = 0; v < 20; v++)
        memcpy(q + 3 * v, P[0], sizeof P[0]);
    assert_int_equal(curvature_taubin(&t, q, &c), 0);
    assert_well_formed(&c);
    assert_int_equal(c.fallback_count, t.welded_count);
    curvature_free(&c);
    /* Subnormal coordinates: tiny edges and areas, still finite. */
    memcpy(q, P, sizeof P);
    q[3 * 2 + 0] = 1e-38f, q[3 * 2 + 1] = 1e-38f, q[3 * 2 + 2] = 1e-38f;
    q[3 * 1 + 0] = 1.4e-45f;
    assert_int_equal(curvature_taubin(&t, q, &c), 0);
    assert_well_formed(&c);
    curvature_free(&c);
    free(q);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* A zero-area sliver inside a good mesh carries no weight: collapsing one
 * interior vertex of a curved grid onto its neighbour (positions differ from
 * the welded ones) leaves the curvature around it sane and nothing
 * non-finite. */
static void test_curvature_collapsed_vertex_in_mesh(void **state)
{
    (void)state;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    grid(6, &m);
    for (uint32_t v = 0; v < m.vertex_count; v++) /* bend it into a bowl */
        m.positions[3 * v + 2] = 0.05f * (m.positions[3 * v] * m.positions[3 * v] +
                                          m.positions[3 * v + 1] * m.positions[3 * v + 1]);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    uint32_t v = 3 * 7 + 3, u = v + 1; /* interior vertex and its right neighbour */
    memcpy(m.positions + 3 * v, m.positions + 3 * u, sizeof(float) * 3);
    assert_int_equal(curvature_taubin(&t, m.positions, &c), 0);
    assert_well_formed(&c);
    assert_int_equal(c.fallback_count, 0);
    /* The normal (+z) points into the bowl, so it curves towards the normal:
     * negative, like a sphere seen from inside. Checked at interior vertices
     * (boundary 1-rings are one-sided and biased) other than the moved one. */
    for (uint32_t j = 1; j < 6; j++)
        for (uint32_t i = 1; i < 6; i++) {
            uint32_t w = t.weld[j * 7 + i];
            if (j * 7 + i != v && !(c.mean[w] < 0.0f))
                fail_msg("vertex %u: mean %g, expected < 0", j * 7 + i, c.mean[w]);
        }
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* Tiny and huge spheres: curvature scales as 1/r, and what does not fit a
 * float is clamped to ±FLT_MAX instead of becoming infinite. */
static void test_curvature_extreme_scales_stay_finite(void **state)
{
    (void)state;
    const double radii[] = {1e-30, 1e30, 1e-40};
    for (size_t i = 0; i < sizeof radii / sizeof radii[0]; i++) {
        mesh_t m;
        mesh_topology_t t;
        curvature_t c;
        icosphere(2, radii[i], &m);
        build(&m, &t, &c);
        for (uint32_t v = 0; v < c.count; v++) {
            if (radii[i] >= 1e-30)
                assert_true(fabs(c.mean[v] * radii[i] - 1.0) < 0.05);
            else
                assert_true(c.mean[v] == FLT_MAX); /* 1e40 does not fit */
        }
        curvature_free(&c);
        mesh_topology_free(&t);
        mesh_free(&m);
    }
}

/* An empty mesh and a mesh of only unreferenced vertices succeed. */
static void test_curvature_empty_and_isolated(void **state)
{
    (void)state;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    assert_int_equal(mesh_alloc(&m, 0, 0), 0);
    build(&m, &t, &c);
    assert_int_equal(c.count, 0);
    assert_double_near(curvature_area_weighted_mean(&c, NULL, 0), 0.0, 0.0);
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);

    assert_int_equal(mesh_alloc(&m, 2, 0), 0);
    memset(m.positions, 0, sizeof(float) * 6);
    m.positions[0] = 1.0f;
    build(&m, &t, &c);
    assert_int_equal(c.count, 2);
    assert_int_equal(c.fallback_count, 2);
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_curvature_invalid_arguments(void **state)
{
    (void)state;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    grid(2, &m);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    memset(&c, 0x5A, sizeof c);
    assert_int_equal(curvature_taubin(NULL, m.positions, &c), MT_ERR_INVALID);
    assert_null(c.normal); /* zeroed on failure */
    assert_int_equal(curvature_taubin(&t, NULL, &c), MT_ERR_INVALID);
    assert_int_equal(curvature_taubin(&t, m.positions, NULL), MT_ERR_INVALID);

    /* A non-finite position. */
    m.positions[4] = NAN;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    m.positions[4] = INFINITY;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    m.positions[4] = 0.0f;

    /* Corrupt topology: a face index, a vf entry, a welded_rep out of range. */
    uint32_t save = t.faces[5];
    t.faces[5] = t.welded_count;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    t.faces[5] = save;
    save = t.vf[0];
    t.vf[0] = t.face_count;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    t.vf[0] = save;
    save = t.vf[0];
    t.vf[0] = t.face_count - 1; /* a face that does not contain vertex 0 */
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    t.vf[0] = save;
    save = t.welded_rep[1];
    t.welded_rep[1] = t.vertex_count;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    t.welded_rep[1] = save;
    assert_null(c.mean);
    /* Faces without any welded vertex to index. */
    uint32_t wc = t.welded_count;
    t.welded_count = 0;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    t.welded_count = wc;
    /* More welded than input vertices. */
    uint32_t vc = t.vertex_count;
    t.vertex_count = wc - 1;
    assert_int_equal(curvature_taubin(&t, m.positions, &c), MT_ERR_INVALID);
    t.vertex_count = vc;

    assert_int_equal(curvature_taubin(&t, m.positions, &c), 0);
    curvature_free(&c);
    curvature_free(&c); /* twice is safe */
    curvature_free(NULL);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_curvature_area_weighted_mean_by_hand(void **state)
{
    (void)state;
    float mean[4] = {1.0f, -2.0f, 4.0f, 8.0f}, area[4] = {1.0f, 3.0f, 0.0f, 2.0f};
    curvature_t c = {.mean = mean, .area = area, .count = 4};
    uint32_t all[] = {0, 1, 2, 3};
    /* (1·1 + 3·(−2) + 0·4 + 2·8) / 6 = 11/6 */
    assert_double_near(curvature_area_weighted_mean(&c, all, 4), 11.0 / 6.0, 1e-12);
    uint32_t pair[] = {0, 1};
    assert_double_near(curvature_area_weighted_mean(&c, pair, 2), -5.0 / 4.0, 1e-12);
    uint32_t zero[] = {2};
    assert_double_near(curvature_area_weighted_mean(&c, zero, 1), 0.0, 0.0);
    uint32_t rep[] = {3, 3, 0}; /* a repeated id counts twice: (16+16+1)/5 */
    assert_double_near(curvature_area_weighted_mean(&c, rep, 3), 33.0 / 5.0, 1e-12);
    uint32_t bad[] = {1, 4, MESH_NONE}; /* out of range ids are ignored */
    assert_double_near(curvature_area_weighted_mean(&c, bad, 3), -2.0, 1e-12);
    assert_double_near(curvature_area_weighted_mean(&c, all, 0), 0.0, 0.0);
    assert_double_near(curvature_area_weighted_mean(&c, NULL, 3), 0.0, 0.0);
    assert_double_near(curvature_area_weighted_mean(NULL, all, 4), 0.0, 0.0);
}

/* Prints the time for about 50k vertices (no timed assertion). */
static void test_curvature_timing_50k(void **state)
{
    (void)state;
    mesh_t m;
    mesh_topology_t t;
    curvature_t c;
    cylinder(256, 196, 1.0, 1, &m);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    double best = 1e30;
    for (int rep = 0; rep < 5; rep++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        assert_int_equal(curvature_taubin(&t, m.positions, &c), 0);
        clock_gettime(CLOCK_MONOTONIC, &b);
        double ms = (b.tv_sec - a.tv_sec) * 1e3 + (b.tv_nsec - a.tv_nsec) * 1e-6;
        best = fmin(best, ms);
        if (rep < 4)
            curvature_free(&c);
    }
    assert_well_formed(&c);
    print_message("curvature_taubin: %u vertices, %u faces: best of 5 = %.2f ms\n",
                  t.welded_count, t.face_count, best);
    curvature_free(&c);
    mesh_topology_free(&t);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_curvature_sphere_matches_radius),
        cmocka_unit_test(test_curvature_sphere_inward_flips_sign),
        cmocka_unit_test(test_curvature_sphere_rigid_motion_invariant),
        cmocka_unit_test(test_curvature_cylinder_equilateral),
        cmocka_unit_test(test_curvature_cylinder_quad_grid),
        cmocka_unit_test(test_curvature_plane_is_flat),
        cmocka_unit_test(test_curvature_degenerate_inputs_are_finite),
        cmocka_unit_test(test_curvature_collapsed_vertex_in_mesh),
        cmocka_unit_test(test_curvature_extreme_scales_stay_finite),
        cmocka_unit_test(test_curvature_empty_and_isolated),
        cmocka_unit_test(test_curvature_invalid_arguments),
        cmocka_unit_test(test_curvature_area_weighted_mean_by_hand),
        cmocka_unit_test(test_curvature_timing_50k),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
