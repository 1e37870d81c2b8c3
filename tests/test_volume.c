/* Volume preservation (von Funck et al. 2008, thesis §3.3.2): the cubic, exactness on closed meshes, sets of ROIs, refusals. */
#include "helpers.h"
#include "volume_fixtures.h"

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "solver/laplacian.h"
#include "solver/registry.h"
#include "solver/roi.h"
#include "solver/volume.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the cubic ----------------------------------------------------------- */

/* Coefficients (thesis order, c[0] leads) of a (λ - r0)(λ - r1)(λ - r2). */
static void from_roots(double a, double r0, double r1, double r2, double c[4])
{
    c[0] = a;
    c[1] = -a * (r0 + r1 + r2);
    c[2] = a * (r0 * r1 + r1 * r2 + r0 * r2);
    c[3] = -a * r0 * r1 * r2;
}

static double cubic_root_ok(const double c[4])
{
    double r = NAN;
    assert_int_equal(cubic_smallest_real_root(c, &r), 0);
    return r;
}

static void test_volume_cubic_hand_roots(void **state)
{
    (void)state;
    double c[4];
    /* Three distinct real roots: the smallest |λ| wins, whatever its sign. */
    from_roots(1.0, 1.0, -2.0, 3.0, c); /* λ³ - 2λ² - 5λ + 6 */
    assert_close(cubic_root_ok(c), 1.0, 1e-15, "roots 1, -2, 3");
    from_roots(2.0, 0.5, -0.25, 4.0, c);
    assert_close(cubic_root_ok(c), -0.25, 1e-15, "roots 0.5, -0.25, 4");
    from_roots(-3.0, -7.0, 5.0, 6.0, c);
    assert_close(cubic_root_ok(c), 5.0, 1e-14, "roots -7, 5, 6 (negative leading)");
    /* Written out by hand: λ³ - 6λ² + 11λ - 6 = (λ-1)(λ-2)(λ-3). */
    assert_close(cubic_root_ok((double[4]){1, -6, 11, -6}), 1.0, 1e-15, "1, 2, 3");
    /* One real root and a complex pair: (λ - 2)(λ² + 1) = λ³ - 2λ² + λ - 2. */
    assert_close(cubic_root_ok((double[4]){1, -2, 1, -2}), 2.0, 1e-15, "2 and ±i");
    /* (λ + 0.1)(λ² - 2λ + 5): roots -0.1 and 1 ± 2i. */
    assert_close(cubic_root_ok((double[4]){1, -1.9, 4.8, 0.5}), -0.1, 1e-14, "-0.1 and 1±2i");
    /* A double root beside a simple one: (λ - 1)²(λ + 3); and (λ + 3)²(λ - 1). */
    from_roots(1.0, 1.0, 1.0, -3.0, c);
    assert_close(cubic_root_ok(c), 1.0, 1e-7, "double root 1, simple -3");
    from_roots(1.0, -3.0, -3.0, 1.0, c);
    assert_close(cubic_root_ok(c), 1.0, 1e-14, "simple 1, double -3");
    /* A triple root: found to about eps^(1/3). */
    assert_close(cubic_root_ok((double[4]){1, -3, 3, -1}), 1.0, 1e-4, "triple root 1");
    assert_close(cubic_root_ok((double[4]){8, 12, 6, 1}), -0.5, 1e-4, "triple root -1/2");
    /* Two roots of equal |λ|: either is a right answer. */
    double r = cubic_root_ok((double[4]){1, -5, -1, 5}); /* (λ-5)(λ-1)(λ+1) */
    assert_close(fabs(r), 1.0, 1e-14, "roots ±1 and 5");
    /* The Spot prototype of DESIGN §4 had λ = -5.3: a large λ with a small
     * volume term must come out, not the nearest critical point. */
    from_roots(0.02, -5.3, 40.0, -90.0, c);
    assert_close(cubic_root_ok(c), -5.3, 1e-13, "-5.3 among -90, 40");
}

static void test_volume_cubic_degenerate(void **state)
{
    (void)state;
    double r = 42.0;
    /* c0 = 0: a quadratic, 2λ² - 3λ + 1 = (2λ - 1)(λ - 1). */
    assert_close(cubic_root_ok((double[4]){0, 2, -3, 1}), 0.5, 1e-15, "quadratic");
    /* A quadratic with a double root: λ² - 4λ + 4. */
    assert_close(cubic_root_ok((double[4]){0, 1, -4, 4}), 2.0, 1e-7, "quadratic double root");
    /* c0 = c1 = 0: linear, 4λ + 2 = 0. */
    assert_close(cubic_root_ok((double[4]){0, 0, 4, 2}), -0.5, 0.0, "linear");
    /* All zero: every λ is a root; the smallest is 0. */
    r = 42.0;
    assert_int_equal(cubic_smallest_real_root((double[4]){0, 0, 0, 0}, &r), 0);
    assert_true(r == 0.0);
    /* c3 = 0: λ = 0 exactly, whatever the rest. */
    r = 42.0;
    assert_int_equal(cubic_smallest_real_root((double[4]){1, -2, 3, 0}, &r), 0);
    assert_true(r == 0.0 && !signbit(r));
    /* No real root: a quadratic with complex roots, a nonzero constant. */
    r = 42.0;
    assert_int_equal(cubic_smallest_real_root((double[4]){0, 1, 0, 1}, &r), MT_ERR_RANGE);
    assert_true(r == 0.0);
    assert_int_equal(cubic_smallest_real_root((double[4]){0, 0, 0, 3}, &r), MT_ERR_RANGE);
    /* Bad input. */
    assert_int_equal(cubic_smallest_real_root((double[4]){NAN, 1, 1, 1}, &r), MT_ERR_INVALID);
    assert_int_equal(cubic_smallest_real_root((double[4]){1, INFINITY, 1, 1}, &r), MT_ERR_INVALID);
    assert_int_equal(cubic_smallest_real_root(NULL, &r), MT_ERR_INVALID);
    assert_int_equal(cubic_smallest_real_root((double[4]){1, 1, 1, 1}, NULL), MT_ERR_INVALID);
    /* A nearly vanishing leading coefficient: the quadratic's roots are
     * still the cubic's smallest ones (the third is near -c1/c0, huge). */
    assert_close(cubic_root_ok((double[4]){1e-20, 2, -3, 1}), 0.5, 1e-14, "tiny c0");
    assert_close(cubic_root_ok((double[4]){-1e-30, 0, 4, 2}), -0.5, 1e-14, "tiny c0, c1 = 0");
    /* ... and when the quadratic part has no real root, the cubic's only
     * real root is that huge one (the caller's guard decides). */
    double big = cubic_root_ok((double[4]){1e-12, 1, 0, 1});
    assert_close(big, -1e12, 1e-9, "tiny c0 with a complex quadratic part");
}

static void test_volume_cubic_scales(void **state)
{
    (void)state;
    double c[4], s[4];
    from_roots(1.0, 0.3, -1.7, 2.9, c);
    /* Coefficient scale does not matter. */
    const double scales[] = {1e300, 1e-300, 3.0e150, 7.0e-200, -1e250};
    for (size_t i = 0; i < sizeof scales / sizeof scales[0]; i++) {
        for (int j = 0; j < 4; j++)
            s[j] = c[j] * scales[i];
        char what[64];
        snprintf(what, sizeof what, "coefficients × %g", scales[i]);
        assert_close(cubic_root_ok(s), 0.3, 1e-14, what);
    }
    /* Root scale does not matter either. */
    from_roots(1.0, 1e-100, 2e-100, -3e-100, c);
    assert_close(cubic_root_ok(c), 1e-100, 1e-13, "roots near 1e-100");
    from_roots(1.0, 3e90, -2e90, 5e90, c);
    assert_close(cubic_root_ok(c), -2e90, 1e-13, "roots near 1e90");
    /* Roots of very different size. */
    from_roots(1.0, 1e-8, 1.0, 1e8, c);
    assert_close(cubic_root_ok(c), 1e-8, 1e-12, "roots 1e-8, 1, 1e8");
    from_roots(1.0, -1e8, 1e-9, 1e3, c);
    assert_close(cubic_root_ok(c), 1e-9, 1e-10, "roots -1e8, 1e-9, 1e3");
}

/* ---- exactness ---------------------------------------------------------------- */

static void test_volume_unmoved_is_bit_identical(void **state)
{
    (void)state;
    fixture_t f;
    fixture_sphere(&f, 24, 32);
    test_roi_t r;
    roi_ball(&r, &f, 0, 1.2, 0.2);
    volume_state_t *s = bind_ok(&f, &r, NULL);
    float *out = malloc(sizeof(float) * 3 * r.n);
    assert_non_null(out);
    memset(out, 0xa5, sizeof(float) * 3 * r.n);
    volume_report_t rep;
    /* No handle movement: the solver gives back the rest positions. */
    assert_int_equal(volume_correct(s, r.rest, out, &rep), 0);
    assert_int_equal(rep.status, VOLUME_UNCHANGED);
    assert_true(rep.lambda == 0.0);
    assert_true(rep.coef[3] == 0.0);
    assert_memory_equal(out, r.rest, sizeof(float) * 3 * r.n);
    assert_true(rep.before == rep.rest && rep.after == rep.rest);
    /* In place, too. */
    float *copy = malloc(sizeof(float) * 3 * r.n);
    assert_non_null(copy);
    memcpy(copy, r.rest, sizeof(float) * 3 * r.n);
    assert_int_equal(volume_correct(s, copy, copy, &rep), 0);
    assert_memory_equal(copy, r.rest, sizeof(float) * 3 * r.n);
    free(copy);
    free(out);
    volume_state_destroy(&s);
    test_roi_free(&r);
    fixture_free(&f);
}

static void test_volume_zero_field_leaves_positions(void **state)
{
    (void)state;
    fixture_t f;
    fixture_sphere(&f, 24, 32);
    test_roi_t r;
    roi_ball(&r, &f, 0, 1.2, 0.2);
    /* No handle: w ≡ 0, so f ≡ 0 and nothing may move, however big the drag. */
    uint32_t *none = malloc(sizeof(uint32_t) * r.n);
    assert_non_null(none);
    for (uint32_t i = 0; i < r.n; i++)
        none[i] = UINT32_MAX;
    volume_state_t *s = bind_ok(&f, &r, NULL);
    assert_int_equal(volume_state_set_handles(s, none, NULL), 0);
    const float *seed = welded_pos(&f, 0);
    float *vp = deform(&r, seed, (const float[3]){0.3f, 0.0f, 0.2f}, -0.4f);
    float *out = malloc(sizeof(float) * 3 * r.n);
    assert_non_null(out);
    volume_report_t rep;
    assert_int_equal(volume_correct(s, vp, out, &rep), 0);
    assert_int_equal(rep.status, VOLUME_NO_FIELD);
    assert_true(rep.lambda == 0.0);
    assert_true(rep.max_field == 0.0);
    assert_true(rep.before != rep.rest);
    assert_memory_equal(out, vp, sizeof(float) * 3 * r.n);
    for (uint32_t i = 0; i < r.n; i++)
        assert_true(volume_state_weights(s)[i] == 0.0f);
    /* The handles come back: the field is on again. */
    assert_int_equal(volume_state_set_handles(s, r.handle_of, NULL), 0);
    assert_int_equal(volume_correct(s, vp, out, &rep), 0);
    assert_int_equal(rep.status, VOLUME_CORRECTED);
    /* Every d_i = 0 (a vertex set whose box is flat is not possible on a
     * sphere, so use the guard instead): max_displacement tiny -> NO_ROOT. */
    volume_bind_desc_t bd = {.roi = &r.view, .welded = r.welded, .max_displacement = 1e-9};
    volume_state_t *g = NULL;
    assert_int_equal(volume_bind(f.vm, &bd, &g, NULL), 0);
    assert_int_equal(volume_correct(g, vp, out, &rep), 0);
    assert_int_equal(rep.status, VOLUME_NO_ROOT);
    assert_memory_equal(out, vp, sizeof(float) * 3 * r.n);
    volume_state_destroy(&g);
    free(none);
    free(vp);
    free(out);
    volume_state_destroy(&s);
    test_roi_free(&r);
    fixture_free(&f);
}

static void test_volume_sphere_restored(void **state)
{
    (void)state;
    fixture_t f;
    fixture_sphere(&f, 40, 64);
    /* The volume mesh's V0 is the polyhedron's volume (a bit below 4π/3). */
    double v0 = volume_mesh_rest_volume(f.vm);
    assert_close(v0, mesh_signed_volume(f.m.positions, f.m.faces, f.m.face_count), 1e-12, "V0");
    assert_true(v0 < 4.0 * 3.14159265358979 / 3.0 && v0 > 0.99 * 4.0 * 3.14159265358979 / 3.0);
    test_roi_t r;
    roi_ball(&r, &f, 0, 1.3, 0.15);
    const float *seed = welded_pos(&f, 0);
    float *shrink = deform(&r, seed, (const float[3]){0.4f, 0.1f, -0.2f}, -0.45f);
    float *inflate = deform(&r, seed, (const float[3]){0.1f, 0.0f, 0.1f}, 0.06f);
    check_correction(&f, &r, NULL, shrink, 0.02, "sphere cap, drag + shrink");
    check_correction(&f, &r, NULL, inflate, 0.02, "sphere cap, pull + inflate");
    /* The limit of the thesis' field: the cap blown up by 1.5 at the pole,
     * where the box vectors vanish. Moving along -f first lowers the volume,
     * then folds the surface (c1 > 0): the cubic's only real root is λ ≈ -66,
     * which would throw vertices 9 radii away. It is refused, not applied. */
    float *blown = deform(&r, seed, (const float[3]){0.0f, 0.0f, 0.3f}, 0.5f);
    volume_state_t *s = bind_ok(&f, &r, NULL);
    float *out = malloc(sizeof(float) * 3 * r.n);
    assert_non_null(out);
    volume_report_t rep;
    assert_int_equal(volume_correct(s, blown, out, &rep), 0);
    assert_int_equal(rep.status, VOLUME_NO_ROOT);
    assert_true(rep.lambda == 0.0 && rep.after == rep.before && rep.before > 1.1 * v0);
    assert_memory_equal(out, blown, sizeof(float) * 3 * r.n);
    double root = 0.0;
    assert_int_equal(cubic_smallest_real_root(rep.coef, &root), 0);
    assert_true(fabs(root) * rep.max_field > 5.0);
    volume_state_destroy(&s);
    free(out);
    free(blown);
    free(shrink);
    free(inflate);
    test_roi_free(&r);
    fixture_free(&f);
}

static void test_volume_capsule_parts(void **state)
{
    (void)state;
    fixture_t f = {0};
    assert_int_equal(mesh_generate_capsule(60, 40, &f.m), 0);
    fixture_from_mesh(&f);
    /* The moving set: rings 30..59 and the top pole, as two "parts" (rings
     * 30..44, 45..59 + pole), the handle around the pole. */
    uint32_t nw = f.t.welded_count, top = 60 * 40 + 1;
    uint8_t *mv = calloc(nw, 1), *hd = calloc(nw, 1);
    assert_true(mv && hd);
    for (uint32_t w = 30 * 40; w < nw; w++)
        mv[w] = w != 60 * 40; /* not the bottom pole */
    hd[top] = 1;
    for (uint32_t w = 59 * 40; w < 60 * 40; w++)
        hd[w] = 1;
    test_roi_t r;
    roi_from_flags(&r, &f, mv, hd);
    r.part = malloc(sizeof(uint32_t) * r.n);
    assert_non_null(r.part);
    for (uint32_t i = 0; i < r.n; i++)
        r.part[i] = r.welded[i] >= 45 * 40 ? 7u : 3u;
    float *vp = deform(&r, welded_pos(&f, top), (const float[3]){0.5f, -0.3f, 0.1f}, -0.5f);
    check_correction(&f, &r, r.part, vp, 0.02, "capsule, two parts");
    check_correction(&f, &r, NULL, vp, 0.02, "capsule, one box");
    /* Weights: 1 on the handle, 0 on the boundary, in [0, 1]; boxes: v + d
     * is on the surface of its part's box. */
    volume_state_t *s = bind_ok(&f, &r, r.part);
    volume_state_info_t info;
    volume_state_get_info(s, &info);
    assert_int_equal(info.boxes, 2);
    assert_int_equal(info.handles, 41);
    assert_int_equal(info.moving, nw - 30 * 40 - 1);
    const float *w = volume_state_weights(s), *dv = volume_state_box_vectors(s);
    for (int part = 3; part <= 7; part += 4) {
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t i = 0; i < r.n; i++)
            if (r.role[i] != MT_SOLVER_BOUNDARY && r.part[i] == (uint32_t)part)
                for (int c = 0; c < 3; c++)
                    lo[c] = fminf(lo[c], r.rest[3 * i + c]),
                    hi[c] = fmaxf(hi[c], r.rest[3 * i + c]);
        for (uint32_t i = 0; i < r.n; i++) {
            if (r.role[i] == MT_SOLVER_BOUNDARY || r.part[i] != (uint32_t)part)
                continue;
            const float *p = r.rest + 3 * i, *dd = dv + 3 * i;
            /* The nearest face of the box, and d points straight to it. */
            float best = INFINITY;
            for (int c = 0; c < 3; c++)
                best = fminf(best, fminf(p[c] - lo[c], hi[c] - p[c]));
            float len = fabsf(dd[0]) + fabsf(dd[1]) + fabsf(dd[2]);
            assert_true(fabsf(len - best) <= 1e-6f);
            int nonzero = (dd[0] != 0.0f) + (dd[1] != 0.0f) + (dd[2] != 0.0f);
            assert_true(nonzero <= 1);
        }
    }
    for (uint32_t i = 0; i < r.n; i++) {
        assert_true(w[i] >= 0.0f && w[i] <= 1.0f);
        if (r.role[i] == MT_SOLVER_HANDLE)
            assert_true(w[i] == 1.0f);
        if (r.role[i] == MT_SOLVER_BOUNDARY)
            assert_true(w[i] == 0.0f && dv[3 * i] == 0.0f && dv[3 * i + 1] == 0.0f &&
                        dv[3 * i + 2] == 0.0f);
    }
    volume_state_destroy(&s);
    free(vp);
    free(mv);
    free(hd);
    test_roi_free(&r);
    fixture_free(&f);
}

/* Far from the origin the triple products cancel: the module works about the
 * mesh's centre, so the result is as good as at the origin. */
static void test_volume_far_from_origin(void **state)
{
    (void)state;
    fixture_t f;
    memset(&f, 0, sizeof f);
    assert_int_equal(mesh_alloc(&f.m, uv_vertices(30, 48), uv_faces(30, 48)), 0);
    uv_sphere(&f.m, 0, 0, 30, 48, 1.0f, (const float[3]){200.0f, -150.0f, 120.0f});
    fixture_from_mesh(&f);
    test_roi_t r;
    roi_ball(&r, &f, 0, 1.3, 0.15);
    float *vp = deform(&r, welded_pos(&f, 0), (const float[3]){0.3f, 0.2f, 0.0f}, -0.4f);
    /* Float positions at 250 units carry ~1e-5 of the radius of rounding, so
     * the mesh volume itself is only known to ~1e-6 here: check against the
     * report, which is exact in double, and against the measured volume
     * within what float positions can represent. */
    volume_state_t *s = bind_ok(&f, &r, NULL);
    float *out = malloc(sizeof(float) * 3 * r.n);
    assert_non_null(out);
    volume_report_t rep;
    assert_int_equal(volume_correct(s, vp, out, &rep), 0);
    assert_int_equal(rep.status, VOLUME_CORRECTED);
    double v0 = rep.rest;
    assert_true(fabs(rep.before - v0) / v0 > 0.02);
    assert_true(fabs(rep.after - v0) / v0 <= 1e-12);
    double measured = one_volume(&f, &r, out);
    assert_true(fabs(measured - v0) / v0 <= 2e-5);
    free(out);
    free(vp);
    volume_state_destroy(&s);
    test_roi_free(&r);
    fixture_free(&f);
}

/* f_i against the dense 7×7 normal equations of DESIGN §3.2 solved here
 * from scratch: (s, h, t) = (AᵀA)⁻¹Aᵀb, f = w (s d + h × d). */
static void solve7(double A[7][8])
{
    for (int c = 0; c < 7; c++) {
        int piv = c;
        for (int r = c + 1; r < 7; r++)
            if (fabs(A[r][c]) > fabs(A[piv][c]))
                piv = r;
        for (int k = 0; k < 8; k++) {
            double tmp = A[c][k];
            A[c][k] = A[piv][k];
            A[piv][k] = tmp;
        }
        for (int r = 0; r < 7; r++) {
            if (r == c)
                continue;
            double m = A[r][c] / A[c][c];
            for (int k = c; k < 8; k++)
                A[r][k] -= m * A[c][k];
        }
    }
    for (int r = 0; r < 7; r++)
        A[r][7] /= A[r][r];
}

static void test_volume_field_is_similarity_fit(void **state)
{
    (void)state;
    fixture_t f;
    fixture_sphere(&f, 12, 16);
    test_roi_t r;
    roi_ball(&r, &f, 0, 1.5, 0.3);
    volume_state_t *s = bind_ok(&f, &r, NULL);
    /* A random-ish smooth motion: a rotation by 0.3 rad about z, a scale of
     * 1.1, a translation, and a little noise. */
    float *vp = malloc(sizeof(float) * 3 * r.n), *out = malloc(sizeof(float) * 3 * r.n);
    assert_true(vp && out);
    uint64_t x = 12345;
    for (uint32_t i = 0; i < r.n; i++) {
        const float *p = r.rest + 3 * i;
        if (r.role[i] == MT_SOLVER_BOUNDARY) {
            memcpy(vp + 3 * i, p, sizeof(float) * 3);
            continue;
        }
        double cs = cos(0.3), sn = sin(0.3), noise[3];
        for (int c = 0; c < 3; c++) {
            x ^= x << 13, x ^= x >> 7, x ^= x << 17;
            noise[c] = ((double)(x % 1000) / 1000.0 - 0.5) * 0.02;
        }
        vp[3 * i] = (float)(1.1 * (cs * p[0] - sn * p[1]) + 0.2 + noise[0]);
        vp[3 * i + 1] = (float)(1.1 * (sn * p[0] + cs * p[1]) - 0.1 + noise[1]);
        vp[3 * i + 2] = (float)(1.1 * p[2] + 0.05 + noise[2]);
    }
    volume_report_t rep;
    assert_int_equal(volume_correct(s, vp, out, &rep), 0);
    const float *w = volume_state_weights(s), *dv = volume_state_box_vectors(s);
    uint32_t checked = 0;
    for (uint32_t i = 0; i < r.n; i++) {
        double fd[3];
        volume_state_field(s, i, fd);
        if (r.role[i] == MT_SOLVER_BOUNDARY) {
            assert_true(fd[0] == 0.0 && fd[1] == 0.0 && fd[2] == 0.0);
            continue;
        }
        double N[7][8] = {{0}};
        for (uint32_t j = r.off[i]; j <= r.off[i + 1]; j++) {
            uint32_t k = j < r.off[i + 1] ? r.nbr[j] : i;
            const float *v = r.rest + 3 * k, *b = vp + 3 * k;
            /* Rows [P(v) | I3] of thesis eq. 3.18 plus the translation. */
            double P[3][7] = {{v[0], 0, v[2], -v[1], 1, 0, 0},
                              {v[1], -v[2], 0, v[0], 0, 1, 0},
                              {v[2], v[1], -v[0], 0, 0, 0, 1}};
            for (int row = 0; row < 3; row++)
                for (int a = 0; a < 7; a++) {
                    for (int c = 0; c < 7; c++)
                        N[a][c] += P[row][a] * P[row][c];
                    N[a][7] += P[row][a] * b[row];
                }
        }
        solve7(N);
        double sc = N[0][7], h[3] = {N[1][7], N[2][7], N[3][7]};
        /* ... which is the laplacian solver's own T_i (laplacian_ring_fit:
         * the first four rows of (AᵢᵀAᵢ)⁻¹Aᵢᵀ, the vertex first). */
        uint32_t m = r.off[i + 1] - r.off[i] + 1;
        double pts[3 * 64], bb[3 * 64], q[4 * 3 * 64];
        assert_true(m <= 64);
        for (uint32_t j = 0; j < m; j++) {
            uint32_t k = j == 0 ? i : r.nbr[r.off[i] + j - 1];
            for (int c = 0; c < 3; c++)
                pts[3 * j + c] = r.rest[3 * k + c], bb[3 * j + c] = vp[3 * k + c];
        }
        assert_int_equal(laplacian_ring_fit(pts, m, q), 0);
        for (int row = 0; row < 4; row++) {
            double v = 0.0;
            for (uint32_t c = 0; c < 3 * m; c++)
                v += q[row * 3 * m + c] * bb[c];
            double want_v = row == 0 ? sc : h[row - 1];
            if (!(fabs(v - want_v) <= 1e-9 * (1.0 + fabs(want_v))))
                fail_msg("vertex %u: laplacian_ring_fit row %d gives %.12g, normal equations %.12g",
                         i, row, v, want_v);
        }
        const float *d = dv + 3 * i;
        double want[3] = {sc * d[0] + h[1] * d[2] - h[2] * d[1],
                          sc * d[1] + h[2] * d[0] - h[0] * d[2],
                          sc * d[2] + h[0] * d[1] - h[1] * d[0]};
        double dn = sqrt((double)d[0] * d[0] + (double)d[1] * d[1] + (double)d[2] * d[2]);
        for (int c = 0; c < 3; c++) {
            double expect = w[i] * want[c];
            if (!(fabs(fd[c] - expect) <= 1e-4 * dn + 1e-7))
                fail_msg("vertex %u coord %d: field %.9g, normal equations %.9g", i, c, fd[c],
                         expect);
        }
        checked++;
    }
    assert_true(checked > 20);
    free(vp);
    free(out);
    volume_state_destroy(&s);
    test_roi_free(&r);
    fixture_free(&f);
}

/* The SIMD and portable loops: the same field to float rounding, both exact. */
static void test_volume_portable_and_simd_agree(void **state)
{
    (void)state;
    fixture_t f = {0};
    assert_int_equal(mesh_generate_capsule(90, 50, &f.m), 0);
    fixture_from_mesh(&f);
    uint32_t top = 90 * 50 + 1;
    test_roi_t r;
    roi_ball(&r, &f, top, 0.9, 0.1);
    float *vp = deform(&r, welded_pos(&f, top), (const float[3]){0.3f, -0.1f, 0.2f}, -0.3f);
    volume_state_t *fast = bind_ok(&f, &r, NULL), *slow = NULL;
    volume_bind_desc_t bd = {.roi = &r.view, .welded = r.welded, .flags = VOLUME_BIND_PORTABLE};
    assert_int_equal(volume_bind(f.vm, &bd, &slow, NULL), 0);
    float *o1 = malloc(sizeof(float) * 3 * r.n), *o2 = malloc(sizeof(float) * 3 * r.n);
    assert_true(o1 && o2);
    volume_report_t r1, r2;
    assert_int_equal(volume_correct(fast, vp, o1, &r1), 0);
    assert_int_equal(volume_correct(slow, vp, o2, &r2), 0);
    assert_int_equal(r1.status, VOLUME_CORRECTED);
    assert_int_equal(r2.status, VOLUME_CORRECTED);
    double fmax = r2.max_field;
    for (uint32_t i = 0; i < r.n; i++) {
        double a[3], b[3];
        volume_state_field(fast, i, a);
        volume_state_field(slow, i, b);
        for (int c = 0; c < 3; c++)
            if (!(fabs(a[c] - b[c]) <= 1e-5 * fmax))
                fail_msg("vertex %u: field %.9g vs %.9g", i, a[c], b[c]);
    }
    assert_close(r1.lambda, r2.lambda, 1e-4, "λ of the two paths");
    assert_close(r1.before, r2.before, 1e-12, "V' of the two paths");
    double v0 = r1.rest;
    assert_true(fabs(one_volume(&f, &r, o1) - v0) / v0 <= VOLUME_TOL);
    assert_true(fabs(one_volume(&f, &r, o2) - v0) / v0 <= VOLUME_TOL);
    /* Unmoved: both bit for bit. */
    assert_int_equal(volume_correct(slow, r.rest, o2, &r2), 0);
    assert_int_equal(r2.status, VOLUME_UNCHANGED);
    assert_memory_equal(o2, r.rest, sizeof(float) * 3 * r.n);
    free(o1);
    free(o2);
    free(vp);
    volume_state_destroy(&fast);
    volume_state_destroy(&slow);
    test_roi_free(&r);
    fixture_free(&f);
}

/* ---- meshes with several components, real meshes ------------------------------ */

static void test_volume_multi_component(void **state)
{
    (void)state;
    fixture_t f;
    memset(&f, 0, sizeof f);
    uint32_t R = 20, S = 32, nv = uv_vertices(R, S), nf = uv_faces(R, S);
    assert_int_equal(mesh_alloc(&f.m, 3 * nv, 3 * nf), 0);
    uv_sphere(&f.m, 0, 0, R, S, 1.0f, (const float[3]){0, 0, 0});
    uv_sphere(&f.m, nv, nf, R, S, 0.5f, (const float[3]){3, 0, 0});
    uv_sphere(&f.m, 2 * nv, 2 * nf, R, S, 0.8f, (const float[3]){0, 3, 1});
    for (uint32_t i = nf; i < 2 * nf; i++)
        for (int c = 0; c < 3; c++)
            assert_true(f.m.faces[3 * i + c] >= nv);
    fixture_from_mesh(&f);
    assert_int_equal(f.t.component_count, 3);
    double want = 0.0;
    for (int k = 0; k < 3; k++)
        want += mesh_signed_volume(f.m.positions, f.m.faces + 3 * k * nf, nf);
    assert_close(volume_mesh_rest_volume(f.vm), want, 1e-12, "V0 of three spheres");
    /* An ROI on the small sphere: the whole mesh's volume is kept. */
    test_roi_t r;
    roi_ball(&r, &f, nv, 0.6, 0.1);
    for (uint32_t i = 0; i < r.n; i++)
        assert_true(r.welded[i] >= nv && r.welded[i] < 2 * nv);
    float *vp = deform(&r, welded_pos(&f, nv), (const float[3]){0.2f, 0.1f, 0.0f}, -0.5f);
    check_correction(&f, &r, NULL, vp, 0.002, "three spheres, ROI on one");
    free(vp);
    test_roi_free(&r);
    fixture_free(&f);
}

static const char *const organic_closed[] = {
    "blub_fish_control_mesh.obj", "blub_fish_low_resolution.obj", "camel.off", "cow1.off",
    "elk.off", "horse.off", "koala_low_resolution.obj", "mannequin.off", "octopus.off",
    "penguin.obj", "pig.off", "plane.obj", "spot_low_resolution.obj", "venus.off",
};

static void test_volume_organic_meshes(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic");
    for (size_t k = 0; k < sizeof organic_closed / sizeof organic_closed[0]; k++) {
        char rel[128];
        snprintf(rel, sizeof rel, "assets/organic/%s", organic_closed[k]);
        if (!mt_test_have_shared(rel))
            continue;
        fixture_t f;
        memset(&f, 0, sizeof f);
        mt_diag_t d = {{0}};
        if (mesh_load(mt_test_shared(rel), &f.m, &d))
            fail_msg("%s", d.msg);
        fixture_from_mesh(&f);
        double diag = mesh_bbox_diagonal(f.m.positions, f.m.vertex_count);
        /* Two drags per mesh: at the vertex of largest x and of largest y
         * (ears, tails, limbs), a geodesic ball of a sixth of the vertices
         * (of its component) with the nearest 2% as the handle. */
        for (int axis = 0; axis < 2; axis++) {
            uint32_t seed = 0;
            for (uint32_t w = 0; w < f.t.welded_count; w++)
                if (f.t.component[w] != MESH_NONE &&
                    welded_pos(&f, w)[axis] > welded_pos(&f, seed)[axis])
                    seed = w;
            double radius, hradius;
            ball_radii(&f, seed, 1.0 / 6.0, 0.02, &radius, &hradius);
            test_roi_t r;
            roi_ball(&r, &f, seed, radius, hradius);
            float t[3] = {0.0f, 0.0f, 0.0f};
            t[axis] = (float)(0.02 * diag);
            t[(axis + 1) % 3] = (float)(0.03 * diag);
            float *vp = deform(&r, welded_pos(&f, seed), t, -0.35f);
            char what[96];
            snprintf(what, sizeof what, "%s, drag at max %c", organic_closed[k], "xy"[axis]);
            check_correction(&f, &r, NULL, vp, 1e-4, what);
            free(vp);
            test_roi_free(&r);
        }
        fixture_free(&f);
    }
}

/* ---- several ROIs ------------------------------------------------------------ */

static void test_volume_two_rois(void **state)
{
    (void)state;
    fixture_t f = {0};
    assert_int_equal(mesh_generate_capsule(80, 40, &f.m), 0);
    fixture_from_mesh(&f);
    uint32_t bottom = 80 * 40, top = bottom + 1;
    test_roi_t a, b;
    roi_ball(&a, &f, bottom, 0.6, 0.1);
    roi_ball(&b, &f, top, 0.6, 0.1);
    float *va = deform(&a, welded_pos(&f, bottom), (const float[3]){0.3f, 0.0f, 0.1f}, -0.4f);
    float *vb = deform(&b, welded_pos(&f, top), (const float[3]){-0.2f, 0.0f, 0.3f}, 0.3f);
    volume_state_t *sa = bind_ok(&f, &a, NULL), *sb = bind_ok(&f, &b, NULL);
    /* Alone, each ROI restores the mesh with the other at rest. */
    float *oa = malloc(sizeof(float) * 3 * a.n), *ob = malloc(sizeof(float) * 3 * b.n);
    assert_true(oa && ob);
    volume_report_t ra, rb;
    assert_int_equal(volume_correct(sa, va, oa, &ra), 0);
    assert_int_equal(volume_correct(sb, vb, ob, &rb), 0);
    double v0 = ra.rest;
    const test_roi_t *both[2] = {&a, &b};
    double before = assembled_volume(&f, both, (const float *const[]){va, vb}, 2);
    print_message("  capsule, two ROIs: one shrinks %+.2f%%, one grows %+.2f%%, together %+.2f%%\n",
                  100.0 * (ra.before - v0) / v0, 100.0 * (rb.before - v0) / v0,
                  100.0 * (before - v0) / v0);
    assert_true(ra.before < v0 * 0.99 && rb.before > v0 * 1.01);
    /* As a set, in either order: the same λ as alone (the ROIs share no
     * face, so each gives back exactly its own change), and the whole mesh
     * at V0. */
    for (int order = 0; order < 2; order++) {
        volume_state_t *states[2] = {order ? sb : sa, order ? sa : sb};
        const float *in[2] = {order ? vb : va, order ? va : vb};
        float *out[2] = {order ? ob : oa, order ? oa : ob};
        volume_set_t *set = NULL;
        assert_int_equal(volume_set_create(states, 2, &set, NULL), 0);
        volume_report_t rep[2], total;
        assert_int_equal(volume_set_correct(set, in, out, rep, &total), 0);
        double la = rep[order ? 1 : 0].lambda, lb = rep[order ? 0 : 1].lambda;
        assert_close(la, ra.lambda, 1e-9, "λ of ROI a in the set");
        assert_close(lb, rb.lambda, 1e-9, "λ of ROI b in the set");
        assert_int_equal(total.status, VOLUME_CORRECTED);
        assert_close(total.before, before, 1e-7, "total.before");
        assert_true(fabs(total.after - v0) / v0 <= 1e-12);
        double after = assembled_volume(&f, both, (const float *const[]){oa, ob}, 2);
        if (!(fabs(after - v0) / v0 <= VOLUME_TOL))
            fail_msg("two ROIs, order %d: |V''-V0|/V0 = %.3g", order, fabs(after - v0) / v0);
        /* Each ROI has its own volume back: the mesh with only one of them
         * corrected (the other at rest) is at V0 too. */
        assert_true(fabs(one_volume(&f, &a, oa) - v0) / v0 <= VOLUME_TOL);
        assert_true(fabs(one_volume(&f, &b, ob) - v0) / v0 <= VOLUME_TOL);
        volume_set_destroy(&set);
    }
    /* The alternative "first ROI restores the whole mesh" would have
     * inflated ROI a to pay for b: with the set, a's volume is its own. */
    free(oa);
    free(ob);
    free(va);
    free(vb);
    volume_state_destroy(&sa);
    volume_state_destroy(&sb);
    test_roi_free(&a);
    test_roi_free(&b);
    fixture_free(&f);
}

/* Two ROIs that share faces (each one's boundary ring is the other's moving
 * ring, as geodesic-radius ROIs can be): the whole mesh still ends at V0. */
static void test_volume_two_rois_sharing_faces(void **state)
{
    (void)state;
    fixture_t f = {0};
    assert_int_equal(mesh_generate_capsule(60, 40, &f.m), 0);
    fixture_from_mesh(&f);
    uint32_t nw = f.t.welded_count;
    uint8_t *ma = calloc(nw, 1), *mb = calloc(nw, 1), *ha = calloc(nw, 1), *hb = calloc(nw, 1);
    assert_true(ma && mb && ha && hb);
    for (uint32_t w = 0; w < 60 * 40; w++) {
        uint32_t ring = w / 40;
        ma[w] = ring >= 10 && ring < 30;
        mb[w] = ring >= 30 && ring < 50;
        ha[w] = ring == 20 && w % 40 < 8;
        hb[w] = ring == 40 && w % 40 < 8;
    }
    test_roi_t a, b;
    roi_from_flags(&a, &f, ma, ha);
    roi_from_flags(&b, &f, mb, hb);
    float *va = deform(&a, welded_pos(&f, 20 * 40 + 4), (const float[3]){0.2f, 0.0f, 0.2f}, -0.5f);
    float *vb = deform(&b, welded_pos(&f, 40 * 40 + 4), (const float[3]){-0.2f, 0.1f, 0.0f}, -0.4f);
    /* Where a's boundary is b's moving ring, the solver output of a keeps it
     * at rest: the set takes b's values for it. */
    volume_state_t *states[2] = {bind_ok(&f, &a, NULL), bind_ok(&f, &b, NULL)};
    volume_set_t *set = NULL;
    assert_int_equal(volume_set_create(states, 2, &set, NULL), 0);
    float *oa = malloc(sizeof(float) * 3 * a.n), *ob = malloc(sizeof(float) * 3 * b.n);
    assert_true(oa && ob);
    volume_report_t rep[2], total;
    assert_int_equal(volume_set_correct(set, (const float *const[]){va, vb},
                                        (float *const[]){oa, ob}, rep, &total),
                     0);
    const test_roi_t *both[2] = {&a, &b};
    double v0 = total.rest;
    double before = assembled_volume(&f, both, (const float *const[]){va, vb}, 2);
    double after = assembled_volume(&f, both, (const float *const[]){oa, ob}, 2);
    print_message("  capsule, two ROIs sharing faces: %+.2f%% -> %.2e (λ %.3g, %.3g)\n",
                  100.0 * (before - v0) / v0, fabs(after - v0) / v0, rep[0].lambda, rep[1].lambda);
    assert_true(fabs(before - v0) / v0 > 0.01);
    assert_close(total.before, before, 1e-7, "total.before");
    assert_int_equal(rep[0].status, VOLUME_CORRECTED);
    assert_int_equal(rep[1].status, VOLUME_CORRECTED);
    if (!(fabs(after - v0) / v0 <= VOLUME_TOL))
        fail_msg("sharing ROIs: |V''-V0|/V0 = %.3g", fabs(after - v0) / v0);
    /* Unmoved: bit for bit. */
    assert_int_equal(volume_set_correct(set, (const float *const[]){a.rest, b.rest},
                                        (float *const[]){oa, ob}, rep, &total),
                     0);
    assert_memory_equal(oa, a.rest, sizeof(float) * 3 * a.n);
    assert_memory_equal(ob, b.rest, sizeof(float) * 3 * b.n);
    assert_int_equal(rep[0].status, VOLUME_UNCHANGED);
    assert_int_equal(rep[1].status, VOLUME_UNCHANGED);
    /* An ROI that cannot correct (no handle) leaves its debt to the next. */
    uint32_t *none = malloc(sizeof(uint32_t) * a.n);
    assert_non_null(none);
    for (uint32_t i = 0; i < a.n; i++)
        none[i] = UINT32_MAX;
    assert_int_equal(volume_state_set_handles(states[0], none, NULL), 0);
    assert_int_equal(volume_set_correct(set, (const float *const[]){va, vb},
                                        (float *const[]){oa, ob}, rep, &total),
                     0);
    assert_int_equal(rep[0].status, VOLUME_NO_FIELD);
    assert_int_equal(rep[1].status, VOLUME_CORRECTED);
    after = assembled_volume(&f, both, (const float *const[]){oa, ob}, 2);
    assert_true(fabs(after - v0) / v0 <= VOLUME_TOL);
    /* A vertex moved by two ROIs is refused. */
    volume_state_t *dup[2] = {states[0], NULL};
    test_roi_t c;
    roi_from_flags(&c, &f, ma, ha);
    dup[1] = bind_ok(&f, &c, NULL);
    mt_diag_t d = {{0}};
    volume_set_t *bad = NULL;
    assert_int_equal(volume_set_create(dup, 2, &bad, &d), MT_ERR_INVALID);
    assert_null(bad);
    assert_non_null(strstr(d.msg, "moved by ROI 0 and ROI 1"));
    volume_state_destroy(&dup[1]);
    test_roi_free(&c);
    free(none);
    volume_set_destroy(&set);
    volume_state_destroy(&states[0]);
    volume_state_destroy(&states[1]);
    free(oa);
    free(ob);
    free(va);
    free(vb);
    free(ma);
    free(mb);
    free(ha);
    free(hb);
    test_roi_free(&a);
    test_roi_free(&b);
    fixture_free(&f);
}

/* ---- refusals and bad input ---------------------------------------------------- */

static const float cube_pos[8 * 3] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,
                                      0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1};
static const uint32_t cube_faces[12 * 3] = {
    0, 2, 1, 0, 3, 2, /* z = 0, facing -z */
    4, 5, 6, 4, 6, 7, /* z = 1 */
    0, 1, 5, 0, 5, 4, /* y = 0 */
    2, 3, 7, 2, 7, 6, /* y = 1 */
    1, 2, 6, 1, 6, 5, /* x = 1 */
    0, 4, 7, 0, 7, 3, /* x = 0 */
};

static int try_mesh(const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf,
                    mt_diag_t *d, double *v0)
{
    mesh_t m = {0};
    mesh_topology_t t = {0};
    assert_int_equal(mesh_alloc(&m, nv, nf), 0);
    memcpy(m.positions, pos, sizeof(float) * 3 * nv);
    memcpy(m.faces, faces, sizeof(uint32_t) * 3 * nf);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    volume_mesh_t *vm = NULL;
    volume_mesh_desc_t vd = {.topology = &t, .positions = m.positions};
    int err = volume_mesh_create(&vd, &vm, d);
    if (!err) {
        assert_non_null(vm);
        if (v0)
            *v0 = volume_mesh_rest_volume(vm);
    } else {
        assert_null(vm);
    }
    volume_mesh_destroy(&vm);
    volume_mesh_destroy(&vm); /* NULL-safe */
    mesh_topology_free(&t);
    mesh_free(&m);
    return err;
}

static void test_volume_refuses_open_and_flat_meshes(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    double v0 = 0.0;
    /* The closed unit cube works: V0 = 1 exactly. */
    assert_int_equal(try_mesh(cube_pos, 8, cube_faces, 12, &d, &v0), 0);
    assert_true(v0 == 1.0);
    /* Without its top: 4 boundary edges. */
    uint32_t open_faces[10 * 3];
    memcpy(open_faces, cube_faces, sizeof(uint32_t) * 6);
    memcpy(open_faces + 6, cube_faces + 12, sizeof(uint32_t) * 24);
    assert_int_equal(try_mesh(cube_pos, 8, open_faces, 10, &d, NULL), MT_ERR_UNSUPPORTED);
    assert_string_equal(d.msg,
                        "the mesh is open (4 boundary edges): volume preservation needs a closed mesh");
    /* One face turned over. */
    uint32_t flipped[12 * 3];
    memcpy(flipped, cube_faces, sizeof flipped);
    flipped[1] = 1, flipped[2] = 2;
    assert_int_equal(try_mesh(cube_pos, 8, flipped, 12, &d, NULL), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "not consistently oriented (3 edges"));
    /* A closed sheet: a triangle and its back face enclose nothing. */
    const uint32_t sheet[6] = {0, 1, 2, 0, 2, 1};
    assert_int_equal(try_mesh(cube_pos, 3, sheet, 2, &d, NULL), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "encloses almost no volume"));
    /* Two cubes glued along an edge: non-manifold. */
    float two[16 * 3];
    memcpy(two, cube_pos, sizeof cube_pos);
    for (int i = 0; i < 8; i++) {
        two[24 + 3 * i] = cube_pos[3 * i] + 1.0f;
        two[24 + 3 * i + 1] = cube_pos[3 * i + 1] + 1.0f;
        two[24 + 3 * i + 2] = cube_pos[3 * i + 2];
    }
    uint32_t twof[24 * 3];
    for (int i = 0; i < 36; i++)
        twof[i] = cube_faces[i], twof[36 + i] = cube_faces[i] + 8;
    assert_int_equal(try_mesh(two, 16, twof, 24, &d, NULL), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "non-manifold edge"));
    /* The shared assets' open hand. */
    if (mt_test_have_shared("assets/organic/hand_lowres.obj")) {
        mesh_t m = {0};
        mesh_topology_t t = {0};
        assert_int_equal(mesh_load(mt_test_shared("assets/organic/hand_lowres.obj"), &m, &d), 0);
        assert_int_equal(mesh_topology_build(&m, &t), 0);
        volume_mesh_t *vm = NULL;
        volume_mesh_desc_t vd = {.topology = &t, .positions = m.positions};
        assert_int_equal(volume_mesh_create(&vd, &vm, &d), MT_ERR_UNSUPPORTED);
        assert_null(vm);
        assert_string_equal(
            d.msg, "the mesh is open (16 boundary edges): volume preservation needs a closed mesh");
        mesh_topology_free(&t);
        mesh_free(&m);
    }
}

static void test_volume_rejects_bad_input(void **state)
{
    (void)state;
    fixture_t f;
    fixture_sphere(&f, 10, 12);
    mt_diag_t d = {{0}};
    volume_mesh_t *vm = NULL;
    volume_mesh_desc_t vd = {.topology = &f.t};
    assert_int_equal(volume_mesh_create(&vd, &vm, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "desc.positions"));
    vd.positions = f.m.positions;
    vd.min_relative_volume = -1.0;
    assert_int_equal(volume_mesh_create(&vd, &vm, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "min_relative_volume"));
    vd.min_relative_volume = 0.5; /* a sphere has 4.19 / 2³√… ≈ 0.08 */
    assert_int_equal(volume_mesh_create(&vd, &vm, &d), MT_ERR_UNSUPPORTED);
    assert_int_equal(volume_mesh_create(NULL, &vm, &d), MT_ERR_INVALID);

    test_roi_t r;
    roi_ball(&r, &f, 0, 1.0, 0.3);
    volume_state_t *s = NULL;
    volume_bind_desc_t bd = {.roi = &r.view, .welded = r.welded};
    assert_int_equal(volume_bind(NULL, &bd, &s, &d), MT_ERR_INVALID);
    assert_int_equal(volume_bind(f.vm, NULL, &s, &d), MT_ERR_INVALID);
    bd.welded = NULL;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "desc.welded"));
    bd.welded = r.welded;
    bd.max_displacement = -1.0;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "max_displacement"));
    bd.max_displacement = 0.0;
    /* A role out of range. */
    r.role[1] = 9;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "roi.role[1] = 9"));
    r.role[1] = MT_SOLVER_FREE;
    /* A welded id out of range, and one used twice. */
    uint32_t keep = r.welded[2];
    r.welded[2] = 100000;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "desc.welded[2] = 100000"));
    r.welded[2] = r.welded[1];
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "is ROI vertex 1 and 2"));
    r.welded[2] = keep;
    /* A moving vertex whose faces leave the ROI: make a boundary vertex FREE. */
    uint32_t bnd = UINT32_MAX;
    for (uint32_t i = 0; i < r.n && bnd == UINT32_MAX; i++)
        if (r.role[i] == MT_SOLVER_BOUNDARY)
            bnd = i;
    assert_true(bnd != UINT32_MAX);
    r.role[bnd] = MT_SOLVER_FREE;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "outside the ROI"));
    r.role[bnd] = MT_SOLVER_BOUNDARY;
    /* Non-finite rest, a neighbour out of range. */
    float keepf = r.rest[0];
    r.rest[0] = NAN;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    r.rest[0] = keepf;
    uint32_t keepn = r.nbr[0];
    r.nbr[0] = r.n;
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), MT_ERR_INVALID);
    r.nbr[0] = keepn;
    assert_null(s);
    /* Good again; a handle on the boundary ring is refused. */
    assert_int_equal(volume_bind(f.vm, &bd, &s, &d), 0);
    uint32_t *h = malloc(sizeof(uint32_t) * r.n);
    assert_non_null(h);
    memcpy(h, r.handle_of, sizeof(uint32_t) * r.n);
    h[bnd] = 0;
    assert_int_equal(volume_state_set_handles(s, h, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "boundary ring"));
    free(h);
    /* Non-finite positions in a frame. */
    float *vp = malloc(sizeof(float) * 3 * r.n), *out = malloc(sizeof(float) * 3 * r.n);
    assert_true(vp && out);
    memcpy(vp, r.rest, sizeof(float) * 3 * r.n);
    for (uint32_t i = 0; i < r.n; i++)
        if (r.role[i] == MT_SOLVER_FREE) {
            vp[3 * i] = NAN;
            break;
        }
    volume_report_t rep;
    assert_int_equal(volume_correct(s, vp, out, &rep), MT_ERR_INVALID);
    assert_int_equal(volume_correct(s, NULL, out, &rep), MT_ERR_INVALID);
    assert_int_equal(volume_correct(NULL, vp, out, &rep), MT_ERR_INVALID);
    /* Sets: empty, NULL, states of different meshes, the same state twice. */
    volume_set_t *set = NULL;
    assert_int_equal(volume_set_create(&s, 0, &set, &d), MT_ERR_INVALID);
    assert_int_equal(volume_set_create(NULL, 1, &set, &d), MT_ERR_INVALID);
    volume_state_t *twice[2] = {s, s};
    assert_int_equal(volume_set_create(twice, 2, &set, &d), MT_ERR_INVALID);
    fixture_t g;
    fixture_sphere(&g, 10, 12);
    volume_state_t *other = bind_ok(&g, &r, NULL);
    volume_state_t *mixed[2] = {s, other};
    assert_int_equal(volume_set_create(mixed, 2, &set, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "another volume mesh"));
    assert_null(set);
    volume_set_destroy(&set);
    volume_state_destroy(&other);
    fixture_free(&g);
    free(vp);
    free(out);
    volume_state_destroy(&s);
    volume_state_destroy(&s);
    test_roi_free(&r);
    fixture_free(&f);
}

/* ---- with the real solvers --------------------------------------------------- */

/* Every built-in solver drags a handle on every closed organic mesh (a
 * fixed set: at the vertex of largest x and of largest y, by 0.1 of the
 * diagonal, the ROI a geodesic ball of 0.2 diagonal as roi_set_build makes
 * it without parts); the correction restores the volume the solve changed. */
static void test_volume_real_solvers(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic");
    uint32_t runs = 0, corrected = 0;
    for (size_t k = 0; k < sizeof organic_closed / sizeof organic_closed[0]; k++) {
        char rel[128];
        snprintf(rel, sizeof rel, "assets/organic/%s", organic_closed[k]);
        if (!mt_test_have_shared(rel))
            continue;
        fixture_t f;
        memset(&f, 0, sizeof f);
        mt_diag_t d = {{0}};
        if (mesh_load(mt_test_shared(rel), &f.m, &d))
            fail_msg("%s", d.msg);
        fixture_from_mesh(&f);
        double diag = mesh_bbox_diagonal(f.m.positions, f.m.vertex_count);
        double v0 = volume_mesh_rest_volume(f.vm);
        for (int axis = 0; axis < 2; axis++) {
            uint32_t seed = 0;
            for (uint32_t w = 0; w < f.t.welded_count; w++)
                if (f.t.component[w] != MESH_NONE &&
                    welded_pos(&f, w)[axis] > welded_pos(&f, seed)[axis])
                    seed = w;
            roi_handle_t handle = {.vertex = seed};
            roi_desc_t rd = {.topology = &f.t,
                             .positions = f.m.positions,
                             .handles = &handle,
                             .handle_count = 1,
                             .fallback_radius = (float)(0.2 * diag)};
            roi_set_t rs = {0};
            if (roi_set_build(&rd, &rs, &d))
                fail_msg("%s: roi_set_build: %s", organic_closed[k], d.msg);
            const roi_t *roi = &rs.rois[0];
            volume_bind_desc_t bd = {.roi = &roi->view, .welded = roi->welded};
            volume_state_t *vs = NULL;
            if (volume_bind(f.vm, &bd, &vs, &d))
                fail_msg("%s: volume_bind: %s", organic_closed[k], d.msg);
            float t[3] = {(float)(0.06 * diag), (float)(0.06 * diag), (float)(0.05 * diag)};
            float *vp = malloc(sizeof(float) * 3 * roi->n),
                  *out = malloc(sizeof(float) * 3 * roi->n);
            assert_true(vp && out);
            test_roi_t view = {.n = roi->n, .welded = roi->welded, .role = roi->role};
            for (uint32_t sv = 0; sv < solver_count(); sv++) {
                const mt_solver_vtable_t *vt = solver_at(sv);
                mt_solver_options_t opt = {0};
                void *st = NULL;
                char err[256] = "";
                if (vt->bind(&roi->view, &opt, &st, err, sizeof err))
                    fail_msg("%s: %s bind: %s", organic_closed[k], vt->name, err);
                if (vt->solve(st, t, vp, err, sizeof err))
                    fail_msg("%s: %s solve: %s", organic_closed[k], vt->name, err);
                vt->release(st);
                volume_report_t rep;
                assert_int_equal(volume_correct(vs, vp, out, &rep), 0);
                double before = one_volume(&f, &view, vp), after = one_volume(&f, &view, out);
                double change = fabs(before - v0) / fabs(v0), error = fabs(after - v0) / fabs(v0);
                if (!(change >= 1e-4))
                    fail_msg("%s, %s: the drag changed the volume by only %.3g", organic_closed[k],
                             vt->name, change);
                const char *note = "";
                if (rep.status == VOLUME_CORRECTED) {
                    if (!(error <= VOLUME_TOL))
                        fail_msg("%s, %s: |V''-V0|/V0 = %.3g", organic_closed[k], vt->name, error);
                    corrected++;
                } else {
                    /* An honest refusal: nothing moved, and the reason holds. */
                    assert_memory_equal(out, vp, sizeof(float) * 3 * roi->n);
                    volume_state_info_t info;
                    volume_state_get_info(vs, &info);
                    double root = 0.0;
                    if (rep.status == VOLUME_NO_FIELD) {
                        assert_true(rep.max_field == 0.0);
                        /* E.g. a tiny ROI whose few moving vertices all lie on their box. */
                        note = "  (refused: no field)";
                    } else {
                        assert_int_equal(rep.status, VOLUME_NO_ROOT);
                        if (cubic_smallest_real_root(rep.coef, &root) == 0)
                            assert_true(fabs(root) * rep.max_field > info.max_displacement);
                        note = "  (refused: no admissible root)";
                    }
                }
                print_message("  %-28s max %c %-14s ROI %5u  change %+8.3f%% -> %.2e  λ=%-8.4g%s\n",
                              organic_closed[k], "xy"[axis], vt->name, roi->n,
                              100.0 * (before - v0) / v0, error, rep.lambda, note);
                runs++;
            }
            free(vp);
            free(out);
            volume_state_destroy(&vs);
            roi_set_free(&rs);
        }
        fixture_free(&f);
    }
    /* The thesis' field cannot always give back a large GAIN of volume
     * (moving inward along f, the tapered field dents the part before the
     * volume is back: c1 > 0 and no root within reach); losses always can be
     * restored. Most drags must be corrected. */
    print_message("  %u drags, %u corrected exactly, %u refused\n", runs, corrected,
                  runs - corrected);
    assert_true(corrected * 10 >= runs * 9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_volume_cubic_hand_roots),
        cmocka_unit_test(test_volume_cubic_degenerate),
        cmocka_unit_test(test_volume_cubic_scales),
        cmocka_unit_test(test_volume_unmoved_is_bit_identical),
        cmocka_unit_test(test_volume_zero_field_leaves_positions),
        cmocka_unit_test(test_volume_sphere_restored),
        cmocka_unit_test(test_volume_capsule_parts),
        cmocka_unit_test(test_volume_far_from_origin),
        cmocka_unit_test(test_volume_field_is_similarity_fit),
        cmocka_unit_test(test_volume_portable_and_simd_agree),
        cmocka_unit_test(test_volume_multi_component),
        cmocka_unit_test(test_volume_organic_meshes),
        cmocka_unit_test(test_volume_two_rois),
        cmocka_unit_test(test_volume_two_rois_sharing_faces),
        cmocka_unit_test(test_volume_refuses_open_and_flat_meshes),
        cmocka_unit_test(test_volume_rejects_bad_input),
        cmocka_unit_test(test_volume_real_solvers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
