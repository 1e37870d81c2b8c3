/* polar3_svd / polar3_rotation: random, near-singular, reflected and non-finite matrices. */
#include "helpers.h"

#include "solver/polar.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- small helpers (column-major 3×3: (r, c) at [3c + r]) ----------------- */

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;

static double urand(void) /* [0, 1), splitmix64: deterministic across platforms */
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static double srand1(void)
{
    return 2.0 * urand() - 1.0;
}

static void mul(const double *a, const double *b, double *c) /* c = a b */
{
    double t[9];
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++)
            t[3 * j + i] = a[i] * b[3 * j] + a[3 + i] * b[3 * j + 1] + a[6 + i] * b[3 * j + 2];
    memcpy(c, t, sizeof t);
}

static void transpose(const double *a, double *t)
{
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++)
            t[3 * j + i] = a[3 * i + j];
}

static double det3(const double *a)
{
    return a[0] * (a[4] * a[8] - a[7] * a[5]) - a[3] * (a[1] * a[8] - a[7] * a[2]) +
           a[6] * (a[1] * a[5] - a[4] * a[2]);
}

static double fro(const double *a)
{
    double s = 0;
    for (int k = 0; k < 9; k++)
        s += a[k] * a[k];
    return sqrt(s);
}

static double diff(const double *a, const double *b)
{
    double d[9];
    for (int k = 0; k < 9; k++)
        d[k] = a[k] - b[k];
    return fro(d);
}

static double trace_atb(const double *a, const double *b) /* tr(Aᵀ B) */
{
    double s = 0;
    for (int k = 0; k < 9; k++)
        s += a[k] * b[k];
    return s;
}

/* Rotation from a quaternion (w, x, y, z), normalised here. */
static void quat_to_rot(double w, double x, double y, double z, double *r)
{
    double n = sqrt(w * w + x * x + y * y + z * z);
    w /= n, x /= n, y /= n, z /= n;
    r[0] = 1 - 2 * (y * y + z * z), r[3] = 2 * (x * y - w * z), r[6] = 2 * (x * z + w * y);
    r[1] = 2 * (x * y + w * z), r[4] = 1 - 2 * (x * x + z * z), r[7] = 2 * (y * z - w * x);
    r[2] = 2 * (x * z - w * y), r[5] = 2 * (y * z + w * x), r[8] = 1 - 2 * (x * x + y * y);
}

static void random_rotation(double *r)
{
    double q[4];
    do {
        for (int k = 0; k < 4; k++)
            q[k] = srand1();
    } while (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] < 1e-3);
    quat_to_rot(q[0], q[1], q[2], q[3], r);
}

/* M = Q1 diag(s) Q2ᵀ with random rotations Q1, Q2; *rot (may be NULL)
 * gets Q1 Q2ᵀ, M's polar rotation when every s >= 0. */
static void make_matrix_rot(const double s[3], double *m, double *rot)
{
    double q1[9], q2[9], q2t[9], d[9] = {0};
    random_rotation(q1);
    random_rotation(q2);
    transpose(q2, q2t);
    d[0] = s[0], d[4] = s[1], d[8] = s[2];
    mul(q1, d, m);
    mul(m, q2t, m);
    if (rot)
        mul(q1, q2t, rot);
}

static void make_matrix(const double s[3], double *m)
{
    make_matrix_rot(s, m, NULL);
}

static void assert_rotation(const double *r, double tol)
{
    double rt[9], rtr[9];
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    transpose(r, rt);
    mul(rt, r, rtr);
    if (diff(rtr, eye) > tol || fabs(det3(r) - 1.0) > tol) {
        fprintf(stderr, "not a rotation: |RᵀR - I| = %.3g, det = %.17g\n", diff(rtr, eye), det3(r));
        fail();
    }
}

/* Every principal minor of a symmetric S is >= -tol (scaled by |S|^k):
 * S is positive semi-definite (Sylvester's criterion for PSD needs all of them). */
static void assert_psd(const double *s, double tol)
{
    double n = fro(s) + DBL_MIN;
    double m1[3] = {s[0], s[4], s[8]};
    double m2[3] = {s[0] * s[4] - s[3] * s[1], s[0] * s[8] - s[6] * s[2],
                    s[4] * s[8] - s[7] * s[5]};
    for (int k = 0; k < 3; k++) {
        if (m1[k] < -tol * n || m2[k] < -tol * n * n) {
            fprintf(stderr, "S not PSD: minors %.3g %.3g\n", m1[k], m2[k]);
            fail();
        }
    }
    assert_true(det3(s) >= -tol * n * n * n);
}

/* Checks every promise of polar3_svd / polar3_rotation for M, with a
 * relative tolerance. */
static void check_all(const double *m, double tol)
{
    double u[9], v[9], sv[3], r[9], s[9], rs[9], d[9] = {0}, back[9], vt[9];
    double nm = fro(m) + DBL_MIN;
    int sweeps = polar3_svd(m, u, sv, v);
    assert_true(sweeps >= 1 && sweeps <= POLAR3_MAX_SWEEPS);
    assert_rotation(u, tol);
    assert_rotation(v, tol);
    assert_true(sv[0] >= sv[1] - tol * nm);
    assert_true(sv[1] >= fabs(sv[2]) - tol * nm);
    assert_true(sv[1] >= 0.0);
    d[0] = sv[0], d[4] = sv[1], d[8] = sv[2];
    transpose(v, vt);
    mul(u, d, back);
    mul(back, vt, back);
    if (diff(back, m) > tol * nm) {
        fprintf(stderr, "U S Vᵀ != M: %.3g (|M| %.3g)\n", diff(back, m), nm);
        fail();
    }
    double dm = det3(m);
    if (fabs(dm) > tol * nm * nm * nm)
        assert_true((sv[2] < 0) == (dm < 0));

    assert_true(polar3_rotation(m, r, s) >= 1);
    assert_rotation(r, tol);
    mul(r, s, rs);
    assert_true(diff(rs, m) <= tol * nm);
    /* Rᵀ M itself (not the symmetrised S) is symmetric: R is a stationary
     * point of tr(Rᵀ M), i.e. the polar rotation. */
    double rt[9], rtm[9], rtmt[9];
    transpose(r, rt);
    mul(rt, m, rtm);
    transpose(rtm, rtmt);
    if (diff(rtm, rtmt) > tol * nm) {
        fprintf(stderr, "RᵀM not symmetric: %.3g (|M| %.3g)\n", diff(rtm, rtmt), nm);
        fail();
    }
    if (dm >= 0)
        assert_psd(s, tol);
}

/* ---- tests ---------------------------------------------------------------- */

static void test_polar_rotation_is_exact(void **st)
{
    (void)st;
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int it = 0; it < 1000; it++) {
        double q[9], r[9], s[9];
        random_rotation(q);
        assert_true(polar3_rotation(q, r, s) >= 1);
        assert_true(diff(r, q) < 1e-14);
        assert_true(diff(s, eye) < 1e-14);
    }
    /* The identity and a symmetric positive definite matrix give R = I. */
    double r[9], s[9], spd[9] = {4, 1, 0.5, 1, 3, 0.2, 0.5, 0.2, 2};
    assert_true(polar3_rotation(eye, r, s) >= 1);
    assert_true(diff(r, eye) == 0.0);
    polar3_rotation(spd, r, s);
    assert_true(diff(r, eye) < 1e-15);
    assert_true(diff(s, spd) < 1e-14);
}

static void test_polar_random_matrices(void **st)
{
    (void)st;
    for (int it = 0; it < 20000; it++) {
        double m[9];
        for (int k = 0; k < 9; k++)
            m[k] = srand1();
        check_all(m, 1e-13);
    }
    /* Random with prescribed positive singular values (det > 0 by construction). */
    for (int it = 0; it < 5000; it++) {
        double m[9], s[3] = {1.0 + 3 * urand(), 0, 0};
        s[1] = s[0] * urand();
        s[2] = s[1] * urand();
        make_matrix(s, m);
        check_all(m, 1e-13);
    }
}

static void test_polar_near_singular(void **st)
{
    (void)st;
    static const double spectra[][3] = {
        {1, 1e-3, 1e-9}, {1, 1e-8, 1e-8}, {1, 1, 1e-12}, {1, 1e-12, 0},     {1, 0, 0},
        {1, 1, 0},       {1, 1, 1},       {2, 2, 1},     {1, 1e-15, 1e-16}, {1e-9, 1e-9, 1e-9},
    };
    for (size_t k = 0; k < sizeof spectra / sizeof spectra[0]; k++)
        for (int it = 0; it < 500; it++) {
            double m[9];
            make_matrix(spectra[k], m);
            check_all(m, 1e-12);
        }
    /* Exactly rank 1 and rank 2 without rounding: outer products, a planar set. */
    for (int it = 0; it < 2000; it++) {
        double a[3], b[3], c[3], m[9];
        for (int k = 0; k < 3; k++)
            a[k] = srand1(), b[k] = srand1(), c[k] = srand1();
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 3; i++)
                m[3 * j + i] = a[i] * b[j];
        check_all(m, 1e-12);
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 3; i++)
                m[3 * j + i] += c[i] * a[j];
        check_all(m, 1e-12);
    }
    /* Zero matrix: the identity, no NaN. */
    double z[9] = {0}, r[9], s[9];
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    assert_int_equal(polar3_rotation(z, r, s), 1);
    assert_true(diff(r, eye) == 0.0);
    assert_true(fro(s) == 0.0);
    /* Huge and tiny scales behave like scale 1. */
    for (int it = 0; it < 200; it++) {
        double m[9], big[9], tiny[9], r1[9], r2[9], r3[9];
        for (int k = 0; k < 9; k++)
            m[k] = srand1(), big[k] = m[k] * 1e150, tiny[k] = m[k] * 1e-150;
        polar3_rotation(m, r1, NULL);
        polar3_rotation(big, r2, NULL);
        polar3_rotation(tiny, r3, NULL);
        assert_true(diff(r1, r2) < 1e-12 && diff(r1, r3) < 1e-12);
    }
}

static void test_polar_reflection(void **st)
{
    (void)st;
    /* det < 0: R is still a rotation and the sign sits on the smallest
     * singular value. diag(3, 2, -1): among all rotations I maximises
     * tr(Rᵀ M) (= 4; diag(1,-1,-1) gives 2, diag(-1,1,-1) gives 0). */
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double m[9] = {3, 0, 0, 0, 2, 0, 0, 0, -1}, u[9], v[9], sv[3], r[9], s[9];
    polar3_svd(m, u, sv, v);
    assert_true(fabs(sv[0] - 3) < 1e-15 && fabs(sv[1] - 2) < 1e-15 && fabs(sv[2] + 1) < 1e-15);
    polar3_rotation(m, r, s);
    assert_true(diff(r, eye) < 1e-15);
    double neg[9] = {-1, 0, 0, 0, -1, 0, 0, 0, -1};
    polar3_rotation(neg, r, s);
    assert_rotation(r, 1e-14);
    assert_true(fabs(trace_atb(r, neg) - 1.0) < 1e-14); /* best: a half turn (tr R = -1) */
    for (int it = 0; it < 5000; it++) {
        double mm[9], spec[3] = {1.0 + urand(), 0, 0};
        spec[1] = spec[0] * urand();
        spec[2] = -spec[1] * urand();
        make_matrix(spec, mm);
        assert_true(det3(mm) < 0);
        check_all(mm, 1e-12);
        polar3_svd(mm, u, sv, v);
        assert_true(sv[2] < 0);
        assert_true(fabs(sv[2] - spec[2]) < 1e-12);
    }
}

/* R maximises tr(Rᵀ M) over rotations: no small perturbation and no random
 * rotation does better (random matrices, det of either sign). */
static void test_polar_is_optimal(void **st)
{
    (void)st;
    for (int it = 0; it < 2000; it++) {
        double m[9], r[9], best;
        for (int k = 0; k < 9; k++)
            m[k] = srand1();
        polar3_rotation(m, r, NULL);
        best = trace_atb(r, m);
        for (int t = 0; t < 20; t++) {
            double d[9], rd[9], q[9];
            double e = 1e-4;
            quat_to_rot(1.0, e * srand1(), e * srand1(), e * srand1(), d);
            mul(r, d, rd);
            assert_true(trace_atb(rd, m) <= best + 1e-14);
            random_rotation(q);
            assert_true(trace_atb(q, m) <= best + 1e-14);
        }
    }
}

static void test_polar_non_finite(void **st)
{
    (void)st;
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, r[9], s[9], u[9], v[9], sv[3];
    m[4] = NAN;
    assert_int_equal(polar3_rotation(m, r, s), -1);
    assert_true(diff(r, eye) == 0.0 && fro(s) == 0.0);
    m[4] = INFINITY;
    assert_int_equal(polar3_svd(m, u, sv, v), -1);
    assert_true(sv[0] == 0.0 && diff(u, eye) == 0.0 && diff(v, eye) == 0.0);
    m[4] = 1.0, m[0] = INFINITY, m[8] = -INFINITY;
    assert_int_equal(polar3_rotation(m, r, NULL), -1);
}

/* Median ns per polar3_rotation over `n` matrices (25 repetitions). */
/* The ARAP hot path's work, without a clock: on ARAP-like covariances (a
 * rotation times a stretch, nearly flat on a surface -- the edges of a
 * 1-ring lie close to the tangent plane -- or exactly flat) the scaled
 * Newton iteration from M + cof(M)/|M|_F converges quadratically from a
 * start whose singular values are within ~0.5 of each other, so double
 * precision takes at most 5 steps (error ~0.3^(2^5) < 1e-16) and the
 * rotation is the one the matrix was made from. The SVD, the fallback, uses
 * at most half of its sweep budget on the flat ones. */
static void test_polar_arap_cells_converge_in_few_steps(void **st)
{
    (void)st;
    enum { N = 4096 };
    static const double s3_max[] = {0.25, 1e-3, 0.0}; /* curved, nearly flat, flat */
    for (size_t f = 0; f < sizeof s3_max / sizeof s3_max[0]; f++) {
        for (int i = 0; i < N; i++) {
            double s[3] = {1.0 + 0.3 * urand(), 0.8 + 0.3 * urand(), s3_max[f] * urand()};
            double m[9], want[9], r[9];
            make_matrix_rot(s, m, want);
            int it = polar3_rotation(m, r, NULL);
            assert_true(it >= 1 && it <= 5);
            assert_true(diff(r, want) < 1e-14);
            if (s3_max[f] == 0.0) {
                double u[9], v[9], sv[3];
                int sweeps = polar3_svd(m, u, sv, v);
                assert_true(sweeps >= 1 && sweeps <= POLAR3_MAX_SWEEPS / 2);
            }
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_polar_rotation_is_exact),
        cmocka_unit_test(test_polar_random_matrices),
        cmocka_unit_test(test_polar_near_singular),
        cmocka_unit_test(test_polar_reflection),
        cmocka_unit_test(test_polar_is_optimal),
        cmocka_unit_test(test_polar_non_finite),
        cmocka_unit_test(test_polar_arap_cells_converge_in_few_steps),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
