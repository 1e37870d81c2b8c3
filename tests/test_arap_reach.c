/* arap-reach: rest, hard limit = arap, prebinding, reach, strain limit, volume term, acceleration, bad input. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/generate.h"
#include "mesh/mesh.h"
#include "solver/arap.h"
#include "solver/arap_reach.h"
#include "solver/arap_reach_internal.h"
#include "solver/cotan.h"
#include "solver/roi.h"

#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- fixture: the +x arm of the generated figure as its own part ------------- */

/* The figure (mesh_generate_figure) is centred: its +x arm is the box
 * x ∈ [0.15, 0.55], y ∈ [0.2, 0.3], z ∈ [−0.05, 0.05] (rounded edges). The
 * part "arm" is every vertex with x >= ARM_CUT; roi_set_build makes it the
 * ROI of a handle at the arm's tip, with the ring just inside the shoulder,
 * exactly as the app does for a part of the segmentation. */
#define ARM_CUT 0.17f

typedef struct fixture {
    mesh_t m;
    mesh_topology_t t;
    uint32_t tips[MESH_FIGURE_LIMBS];
    partition_result_t parts;
    roi_set_t rs;
    const roi_t *roi;
    double diag;
    double ring_centre[3]; /* of the ROI's BOUNDARY vertices */
} fixture_t;

static void fixture_free(fixture_t *f)
{
    roi_set_free(&f->rs);
    free(f->parts.part_of_vertex);
    free(f->parts.adjacency);
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
    memset(f, 0, sizeof *f);
}

static const float *wpos(const fixture_t *f, uint32_t w)
{
    return f->m.positions + 3 * (size_t)f->t.welded_rep[w];
}

/* The arm with the handle at the top of the arm (largest y) where x is
 * `along` of the way from the cut to the tip (along < 0: the tip itself). */
static void fixture_arm_at(fixture_t *f, uint32_t vertices, double along);

static void fixture_arm(fixture_t *f, uint32_t vertices)
{
    fixture_arm_at(f, vertices, -1.0);
}

static void fixture_arm_at(fixture_t *f, uint32_t vertices, double along)
{
    memset(f, 0, sizeof *f);
    assert_int_equal(mesh_generate_figure(vertices, &f->m, f->tips), 0);
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
    f->diag = mesh_bbox_diagonal(f->m.positions, f->m.vertex_count);
    uint32_t nw = f->t.welded_count;
    f->parts.k = 2;
    f->parts.vertex_count = nw;
    f->parts.part_count = 2;
    f->parts.part_of_vertex = malloc(sizeof(uint32_t) * nw);
    f->parts.adjacency = malloc(sizeof(uint32_t) * 2);
    assert_true(f->parts.part_of_vertex && f->parts.adjacency);
    for (uint32_t w = 0; w < nw; w++)
        f->parts.part_of_vertex[w] = wpos(f, w)[0] >= ARM_CUT ? 1u : 0u;
    f->parts.adjacency_count = 1;
    f->parts.adjacency[0] = 0, f->parts.adjacency[1] = 1;
    roi_handle_t h = {.vertex = f->t.weld[f->tips[MESH_FIGURE_ARM_POS_X]]};
    if (along >= 0) {
        /* The arm spans x in [ARM_CUT, tip]: the top vertex nearest the station. */
        double x = ARM_CUT + along * (wpos(f, h.vertex)[0] - ARM_CUT), best = INFINITY;
        for (uint32_t w = 0; w < nw; w++) {
            const float *p = wpos(f, w);
            double score = fabs(p[0] - x) - 0.5 * p[1];
            if (p[0] >= ARM_CUT && score < best)
                best = score, h.vertex = w;
        }
    }
    roi_desc_t rd = {.topology = &f->t, .positions = f->m.positions, .parts = &f->parts, .handles = &h,
                     .handle_count = 1};
    mt_diag_t d = {{0}};
    if (roi_set_build(&rd, &f->rs, &d))
        fail_msg("roi_set_build: %s", d.msg);
    assert_int_equal(f->rs.count, 1);
    f->roi = &f->rs.rois[0];
    uint32_t rn = 0;
    for (uint32_t i = 0; i < f->roi->n; i++)
        if (f->roi->role[i] == MT_SOLVER_BOUNDARY) {
            for (int q = 0; q < 3; q++)
                f->ring_centre[q] += f->roi->rest[3 * i + q];
            rn++;
        }
    assert_true(rn > 0);
    for (int q = 0; q < 3; q++)
        f->ring_centre[q] /= rn;
}

/* ---- helpers ------------------------------------------------------------------------- */

static void *bind_ok(const mt_solver_roi_t *roi, const arap_reach_params_t *p)
{
    void *st = NULL;
    char err[256] = "";
    if (arap_reach_bind(roi, NULL, p, &st, err, sizeof err))
        fail_msg("bind: %s", err);
    return st;
}

static void solve_ok(void *st, const float *t, float *out)
{
    char err[256] = "";
    if (solver_arap_reach()->solve(st, t, out, err, sizeof err))
        fail_msg("solve: %s", err);
}

static double max_diff(const float *a, const float *b, uint32_t n)
{
    double m = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        double d2 = 0.0;
        for (int q = 0; q < 3; q++)
            d2 += ((double)a[3 * i + q] - b[3 * i + q]) * ((double)a[3 * i + q] - b[3 * i + q]);
        m = fmax(m, d2);
    }
    return sqrt(m);
}

/* A drag as a finger makes it: `steps` solves towards t, then solves with t
 * until the output moves less than tol × diag between two (at most
 * max_solves). Returns the solves that took. */
static uint32_t drag(void *st, const float *t, uint32_t steps, float *out, uint32_t n, double tol, double diag,
                     uint32_t max_solves)
{
    float ts[3];
    for (uint32_t s = 1; s <= steps; s++) {
        for (int q = 0; q < 3; q++)
            ts[q] = t[q] * (float)s / (float)steps;
        solve_ok(st, ts, out);
    }
    float *prev = malloc(sizeof(float) * 3 * n);
    assert_non_null(prev);
    uint32_t k = 0;
    for (; k < max_solves; k++) {
        memcpy(prev, out, sizeof(float) * 3 * n);
        solve_ok(st, t, out);
        if (max_diff(prev, out, n) <= tol * diag)
            break;
    }
    free(prev);
    return k + 1;
}

/* Area-agnostic centroid of the HANDLE vertices of `roi` in `pos`. */
static void handle_centroid(const roi_t *roi, const float *pos, double c[3])
{
    uint32_t k = 0;
    c[0] = c[1] = c[2] = 0.0;
    for (uint32_t i = 0; i < roi->n; i++)
        if (roi->role[i] == MT_SOLVER_HANDLE) {
            for (int q = 0; q < 3; q++)
                c[q] += pos[3 * i + q];
            k++;
        }
    for (int q = 0; q < 3; q++)
        c[q] /= k;
}

static double dist3(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* Largest |log(l'/l)| over the ROI edges with a moving end. */
static double max_strain(const roi_t *roi, const float *out)
{
    double m = 0.0;
    for (uint32_t i = 0; i < roi->n; i++)
        for (uint32_t k = roi->nbr_offset[i]; k < roi->nbr_offset[i + 1]; k++) {
            uint32_t j = roi->nbr[k];
            if (j < i || (roi->role[i] == MT_SOLVER_BOUNDARY && roi->role[j] == MT_SOLVER_BOUNDARY))
                continue;
            double l0 = 0, l1 = 0;
            for (int q = 0; q < 3; q++) {
                double a = roi->rest[3 * i + q] - roi->rest[3 * j + q], b = out[3 * i + q] - out[3 * j + q];
                l0 += a * a, l1 += b * b;
            }
            if (l0 > 0)
                m = fmax(m, fabs(0.5 * log(l1 / l0)));
        }
    return m;
}

/* ---- tests ------------------------------------------------------------------------------ */

/* No translation: the rest shape, whatever the clusters, and every BOUNDARY
 * vertex bit for bit. */
static void test_arap_reach_rest_is_a_fixed_point(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n), zero[3] = {0, 0, 0};
    assert_non_null(out);
    static const uint32_t sizes[] = {1, 4, 9};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        arap_reach_params_t p = {.cluster_size = sizes[s]};
        void *st = bind_ok(&f.roi->view, &p);
        for (int k = 0; k < 5; k++)
            solve_ok(st, zero, out);
        assert_true(max_diff(out, f.roi->rest, n) <= 1e-6 * f.diag);
        for (uint32_t i = 0; i < n; i++)
            if (f.roi->role[i] == MT_SOLVER_BOUNDARY)
                assert_memory_equal(out + 3 * i, f.roi->rest + 3 * i, sizeof(float) * 3);
        solver_arap_reach()->release(st);
    }
    free(out);
    fixture_free(&f);
}

/* With a one-vertex handle held exactly (hard), one rotation per vertex, no
 * reach limit, strain limit or volume term, the energy is the arap solver's
 * (Sorkine & Alexa 2007, same cotangent weights): both converge to the same
 * pose. The arap solver is an independent implementation (hard constraints
 * eliminated, its own local step). */
static void test_arap_reach_hard_limit_is_arap(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 1500);
    /* The hit vertex alone as the handle. */
    roi_handle_t h = {.vertex = f.t.weld[f.tips[MESH_FIGURE_ARM_POS_X]], .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_desc_t rd = {.topology = &f.t, .positions = f.m.positions, .parts = &f.parts, .handles = &h,
                     .handle_count = 1};
    roi_set_t rs = {0};
    assert_int_equal(roi_set_build(&rd, &rs, NULL), 0);
    const roi_t *roi = &rs.rois[0];
    assert_int_equal(roi->handle_vertex_count, 1);
    uint32_t n = roi->n;
    float *a = malloc(sizeof(float) * 3 * n), *b = malloc(sizeof(float) * 3 * n);
    assert_true(a && b);
    float t[3] = {-0.05f, 0.12f, 0.04f}; /* the tip up, in and forward: a bend at the shoulder */
    arap_reach_params_t p = {.cluster_size = 1, .hard = 1, .no_reach = 1, .no_volume = 1, .max_strain = -1};
    void *st = bind_ok(&roi->view, &p);
    drag(st, t, 10, a, n, 1e-8, f.diag, 20000);
    void *sa = NULL;
    char err[256];
    assert_int_equal(solver_arap()->bind(&roi->view, NULL, &sa, err, sizeof err), 0);
    arap_set_iterations(sa, 50, 0);
    float ts[3];
    for (int s = 1; s <= 10; s++) {
        for (int q = 0; q < 3; q++)
            ts[q] = t[q] * s / 10.0f;
        assert_int_equal(solver_arap()->solve(sa, ts, b, err, sizeof err), 0);
    }
    arap_set_iterations(sa, 20000, 1e-9);
    assert_int_equal(solver_arap()->solve(sa, t, b, err, sizeof err), 0);
    double diff = max_diff(a, b, n);
    print_message("  hard arap-reach vs arap: max difference %.2e of the diagonal\n", diff / f.diag);
    assert_true(diff <= 1e-4 * f.diag);
    solver_arap()->release(sa);
    solver_arap_reach()->release(st);
    free(a), free(b);
    roi_set_free(&rs);
    fixture_free(&f);
}

/* A ROI bound with no handle (prebound) and given its handles by
 * set_handles solves exactly as one bound with them: same factor, same
 * Woodbury columns. */
static void test_arap_reach_prebound_set_handles_equals_bind(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    uint8_t *role = malloc(n);
    uint32_t *none = malloc(sizeof(uint32_t) * n);
    float *a = malloc(sizeof(float) * 3 * n), *b = malloc(sizeof(float) * 3 * n);
    assert_true(role && none && a && b);
    for (uint32_t i = 0; i < n; i++) {
        role[i] = f.roi->role[i] == MT_SOLVER_BOUNDARY ? MT_SOLVER_BOUNDARY : MT_SOLVER_FREE;
        none[i] = UINT32_MAX;
    }
    mt_solver_roi_t pre = f.roi->view;
    pre.role = role, pre.handle_of = none, pre.handle_count = 0;
    void *sa = bind_ok(&f.roi->view, NULL), *sb = bind_ok(&pre, NULL);
    char err[256];
    assert_int_equal(solver_arap_reach()->set_handles(sb, f.roi->handle_of, 1, err, sizeof err), 0);
    for (int k = 1; k <= 8; k++) {
        float t[3] = {0.01f * k, 0.02f * k, -0.005f * k};
        solve_ok(sa, t, a);
        solve_ok(sb, t, b);
        assert_memory_equal(a, b, sizeof(float) * 3 * n);
    }
    solver_arap_reach()->release(sa);
    solver_arap_reach()->release(sb);
    free(role), free(none), free(a), free(b);
    fixture_free(&f);
}

/* Within reach (the tip raised by a quarter of the arm's length: a bend at
 * the shoulder that keeps the arm's length), the handle ends on the finger. */
static void test_arap_reach_follows_within_reach(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n);
    assert_non_null(out);
    double c0[3], c1[3];
    handle_centroid(f.roi, f.roi->rest, c0);
    double len = dist3(c0, f.ring_centre);
    /* Up by 0.25 of the length and back towards the shoulder so the distance
     * from the ring stays the rest length: a pure swing of about 14°. */
    double up = 0.25 * len, back = len - sqrt(len * len - up * up);
    float t[3] = {(float)-back, (float)up, 0.0f};
    void *st = bind_ok(&f.roi->view, NULL);
    drag(st, t, 10, out, n, 1e-6, f.diag, 400);
    handle_centroid(f.roi, out, c1);
    double want[3] = {c0[0] + t[0], c0[1] + t[1], c0[2] + t[2]};
    double err = dist3(c1, want), drag_len = sqrt(up * up + back * back);
    print_message("  swing of %.0f°: handle %.1f%% of the drag off the finger, max strain %.3f\n",
                  atan2(up, len - back) * 180 / M_PI, 100 * err / drag_len, max_strain(f.roi, out));
    assert_true(err <= 0.05 * drag_len);
    solver_arap_reach()->release(st);
    free(out);
    fixture_free(&f);
}

static double angle3(const double *a, const double *b)
{
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    return acos(fmax(-1.0, fmin(1.0, d / (la * lb))));
}

static double max_move(const roi_t *roi, const float *out)
{
    return max_diff(roi->rest, out, roi->n);
}

/* The pendulum: the arm grabbed near its shoulder and dragged sideways by
 * less than its reach. Pulling only the disc's centroid, the soft handle let
 * the whole arm turn about the shoulder to put the centroid there, the hand
 * moving more than the drag (on a horse's lower leg 2.8x, where issue 13's
 * first condition allows 2x + 2% of the diagonal); holding the disc's
 * orientation as a hard handle does, the arm bends at the finger and the
 * hand moves less. The handle still ends on the finger. */
static void test_arap_reach_handle_keeps_its_orientation(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm_at(&f, 3000, 0.3);
    uint32_t n = f.roi->n, hv = 0;
    for (uint32_t i = 0; i < n; i++)
        hv += f.roi->role[i] == MT_SOLVER_HANDLE;
    assert_true(hv >= 3); /* a disc with an orientation */
    float *out = malloc(sizeof(float) * 3 * n), *free_turn = malloc(sizeof(float) * 3 * n);
    assert_true(out && free_turn);
    double c0[3], c1[3];
    handle_centroid(f.roi, f.roi->rest, c0);
    /* Sideways by a fifth of the handle's distance from the shoulder: within its reach. */
    double drag_len = 0.2 * dist3(c0, f.ring_centre);
    float t[3] = {0.0f, 0.0f, (float)drag_len};
    arap_reach_params_t centroid_only = {.no_orientation = 1};
    void *st = bind_ok(&f.roi->view, NULL), *sc = bind_ok(&f.roi->view, &centroid_only);
    drag(st, t, 10, out, n, 1e-6, f.diag, 600);
    drag(sc, t, 10, free_turn, n, 1e-6, f.diag, 600);
    handle_centroid(f.roi, out, c1);
    double want[3] = {c0[0], c0[1], c0[2] + t[2]};
    double moved = max_move(f.roi, out) / drag_len, turned = max_move(f.roi, free_turn) / drag_len;
    print_message("  arm grabbed near the shoulder, dragged sideways: the farthest vertex moves %.2f x the drag "
                  "(%.2f x with the centroid pull alone); handle %.1f%% of the drag off\n",
                  moved, turned, 100 * dist3(c1, want) / drag_len);
    assert_true(moved <= 2.0);
    /* The box arm is stiff at its shoulder, so its pendulum is milder than a
     * leg's (the horse's 2.8x): the turn the orientation holds back is what
     * is checked. */
    assert_true(moved <= 0.85 * turned);
    assert_true(dist3(c1, want) <= 0.05 * drag_len);
    solver_arap_reach()->release(st);
    solver_arap_reach()->release(sc);
    free(out), free(free_turn);
    fixture_free(&f);
}

/* Past reach with a short drag: the arm grabbed near its shoulder and
 * pulled up (by 0.8 of the handle's distance from it), out of the short
 * reach of a handle so close to its joint. Pointing the arm at the finger
 * would turn it by 28°, a chord of 2.3× the drag at the hand; the swing
 * limit turns the target back to what moves the farthest vertex by 1.5× the
 * drag (checked on the target, arap_reach_get_handle), and the arm still
 * turns towards the finger with no vertex moving more than twice the drag. */
static void test_arap_reach_short_drag_past_reach_keeps_the_hand_near(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm_at(&f, 3000, 0.2);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n);
    assert_non_null(out);
    double c0[3], c1[3];
    handle_centroid(f.roi, f.roi->rest, c0);
    double len = dist3(c0, f.ring_centre);
    float t[3] = {0.0f, (float)(0.8 * len), 0.0f};
    void *st = bind_ok(&f.roi->view, NULL);
    drag(st, t, 10, out, n, 1e-6, f.diag, 600);
    handle_centroid(f.roi, out, c1);
    /* The limited target's turn about the joint: its chord at the farthest
     * vertex is 1.5x the drag, where pointing at the finger would be more. */
    arap_reach_handle_info_t hi;
    assert_int_equal(arap_reach_get_handle(st, 0, &hi), 0);
    double rmax = 0.0, u0[3], u[3], uf[3];
    for (uint32_t i = 0; i < n; i++) {
        double p[3] = {f.roi->rest[3 * i], f.roi->rest[3 * i + 1], f.roi->rest[3 * i + 2]};
        rmax = fmax(rmax, dist3(p, f.ring_centre));
    }
    for (int q = 0; q < 3; q++) {
        u0[q] = c0[q] - f.ring_centre[q];
        u[q] = hi.limited[q] - f.ring_centre[q];
        uf[q] = hi.target[q] - f.ring_centre[q];
    }
    double turn = angle3(u0, u), point = angle3(u0, uf);
    double chord = 2 * rmax * sin(turn / 2) / t[1], chord_point = 2 * rmax * sin(point / 2) / t[1];
    double moved = max_move(f.roi, out) / t[1], rise = (c1[1] - c0[1]) / t[1];
    print_message("  short drag past reach: turn %.0f° (pointing at the finger: %.0f°), chord at the farthest vertex "
                  "%.2f x the drag (%.2f); the farthest vertex moves %.2f x the drag, the handle rises %.2f of it\n",
                  turn * 180 / M_PI, point * 180 / M_PI, chord, chord_point, moved, rise);
    assert_true(chord_point > 2.0); /* the fixture needs the limit */
    assert_true(chord <= ARAP_REACH_SWING_SHARE * (1 + 1e-6));
    assert_true(turn > 0.5 * point * (ARAP_REACH_SWING_SHARE / chord_point)); /* it still turns towards the finger */
    assert_true(moved <= 2.0);
    assert_true(rise > 0.1);
    solver_arap_reach()->release(st);
    free(out);
    fixture_free(&f);
}

/* Past reach (the finger twice the arm's length above its tip), the arm
 * swings up towards the finger and keeps its length (within 15%), where
 * hard-constraint ARAP pulls it into a string more than twice as long. */
static void test_arap_reach_long_drag_swings_and_keeps_length(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n), *hard = malloc(sizeof(float) * 3 * n);
    assert_true(out && hard);
    double c0[3], c1[3], c2[3];
    handle_centroid(f.roi, f.roi->rest, c0);
    double len = dist3(c0, f.ring_centre);
    float t[3] = {0.0f, (float)(2.0 * len), 0.0f};
    double finger[3] = {c0[0], c0[1] + t[1], c0[2]};
    void *st = bind_ok(&f.roi->view, NULL);
    drag(st, t, 30, out, n, 1e-6, f.diag, 600);
    handle_centroid(f.roi, out, c1);
    double now = dist3(c1, f.ring_centre), cosang = 0.0, lf = dist3(finger, f.ring_centre);
    for (int q = 0; q < 3; q++)
        cosang += (c1[q] - f.ring_centre[q]) * (finger[q] - f.ring_centre[q]) / (now * lf);
    double angle = acos(fmin(1.0, cosang)) * 180 / M_PI;
    arap_reach_params_t hp = {.hard = 1, .no_reach = 1, .max_strain = -1, .no_volume = 1};
    void *sh = bind_ok(&f.roi->view, &hp);
    drag(sh, t, 30, hard, n, 1e-6, f.diag, 600);
    handle_centroid(f.roi, hard, c2);
    double hard_len = dist3(c2, f.ring_centre);
    print_message("  long drag: length %.3f -> %.3f (hard ARAP %.3f), %.1f° off the finger\n", len, now,
                  hard_len, angle);
    assert_true(fabs(now / len - 1.0) <= 0.15);
    assert_true(angle <= 20.0);
    assert_true(hard_len >= 2.0 * len);
    solver_arap_reach()->release(st);
    solver_arap_reach()->release(sh);
    free(out), free(hard);
    fixture_free(&f);
}

/* The strain limit: however far the arm is pulled along itself, no edge
 * ends up stretched by more than max_strain (log l'/l, plus what the last
 * iterations leave); without the limit (and without the reach limit) it
 * would be. */
static void test_arap_reach_strain_limit(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n);
    assert_non_null(out);
    /* Along the arm: no swing helps, only stretch. */
    float t[3] = {0.6f, 0.0f, 0.0f};
    arap_reach_params_t lim = {.no_reach = 1, .max_strain = 0.3}, off = {.no_reach = 1, .max_strain = -1};
    void *a = bind_ok(&f.roi->view, &lim), *b = bind_ok(&f.roi->view, &off);
    drag(a, t, 20, out, n, 1e-6, f.diag, 600);
    double sa = max_strain(f.roi, out);
    arap_reach_info_t info;
    arap_reach_get_info(a, &info);
    drag(b, t, 20, out, n, 1e-6, f.diag, 600);
    double sb = max_strain(f.roi, out);
    print_message("  pulled along the arm: max strain %.3f with the limit (pull scale %.3f), %.3f without\n", sa,
                  info.pull_scale, sb);
    assert_true(sa <= 0.3 * 1.1);
    assert_true(sb > 0.5);
    assert_true(info.pull_scale < 1.0);
    solver_arap_reach()->release(a);
    solver_arap_reach()->release(b);
    free(out);
    fixture_free(&f);
}

/* The strain limit's controller acts on the iterations, not on how the host
 * splits them into solves: the same jump of the target past the limit,
 * solved 800 times with one iteration (ROI 10k in the app: one a frame) or
 * 100 times with eight, ends in the same pose, bit for bit, at the same
 * pull scale. It used to act at the start of every solve: with one
 * iteration a solve it cut at every iteration, before the strain had
 * answered the last cut, and wound the pull down further than eight
 * iterations a solve did. */
static void test_arap_reach_strain_limit_ignores_how_iterations_split_into_solves(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *a_out = malloc(sizeof(float) * 3 * n), *b_out = malloc(sizeof(float) * 3 * n);
    assert_non_null(a_out);
    assert_non_null(b_out);
    float t[3] = {0.6f, 0.0f, 0.0f};
    arap_reach_params_t one = {.no_reach = 1, .max_strain = 0.3, .iterations = 1, .tolerance = -1},
                        eight = {.no_reach = 1, .max_strain = 0.3, .iterations = 8, .tolerance = -1};
    void *a = bind_ok(&f.roi->view, &one), *b = bind_ok(&f.roi->view, &eight);
    for (int k = 0; k < 800; k++)
        solve_ok(a, t, a_out);
    for (int k = 0; k < 100; k++)
        solve_ok(b, t, b_out);
    arap_reach_info_t ia, ib;
    arap_reach_get_info(a, &ia);
    arap_reach_get_info(b, &ib);
    print_message("  one iteration a solve: pull scale %.4f, strain %.4f; eight: %.4f, %.4f; largest difference %.3g\n",
                  ia.pull_scale, ia.strain, ib.pull_scale, ib.strain, max_diff(a_out, b_out, n));
    assert_true(ib.pull_scale < 1.0); /* the limit acted */
    assert_true(ia.pull_scale == ib.pull_scale);
    assert_memory_equal(a_out, b_out, sizeof(float) * 3 * n);
    solver_arap_reach()->release(a);
    solver_arap_reach()->release(b);
    free(a_out);
    free(b_out);
    fixture_free(&f);
}

/* The volume term keeps the arm's volume inside its band: with a band of
 * 0.1% the whole mesh's volume after a strong bend is V0 within 0.1% of the
 * arm's volume; with no term it is not. An open patch gets no term. */
static void test_arap_reach_volume_band(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n), *pos = malloc(sizeof(float) * 3 * f.m.vertex_count);
    assert_true(out && pos);
    double v0 = mesh_signed_volume(f.m.positions, f.m.faces, f.m.face_count);
    /* The arm's volume: 0.4 × 0.1 × 0.1 (less the rounding). */
    double arm = 0.004;
    float t[3] = {-0.2f, 0.25f, 0.1f};
    double change[2];
    for (int k = 0; k < 2; k++) {
        arap_reach_params_t p = {.volume_band = 1e-3, .no_volume = k};
        void *st = bind_ok(&f.roi->view, &p);
        drag(st, t, 10, out, n, 1e-7, f.diag, 600);
        arap_reach_info_t info;
        arap_reach_get_info(st, &info);
        assert_int_equal(info.volume, !k);
        memcpy(pos, f.m.positions, sizeof(float) * 3 * f.m.vertex_count);
        const float *solved[1] = {out};
        assert_int_equal(roi_set_apply(&f.rs, &f.t, solved, pos), 0);
        change[k] = (mesh_signed_volume(pos, f.m.faces, f.m.face_count) - v0) / arm;
        solver_arap_reach()->release(st);
    }
    print_message("  bent arm: volume change %.2e of the arm with the term, %.2e without\n", change[0], change[1]);
    assert_true(fabs(change[0]) <= 1.2e-3);
    assert_true(fabs(change[1]) > 5e-3);
    free(out), free(pos);
    fixture_free(&f);
}

/* Plain local/global iterations never raise the energy (block coordinate
 * descent; the volume projection and the strain limit change the problem
 * and are off here); Anderson acceleration reaches the converged pose in
 * fewer iterations. */
static void test_arap_reach_energy_and_acceleration(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n), *ref = malloc(sizeof(float) * 3 * n);
    assert_true(out && ref);
    float t[3] = {-0.1f, 0.2f, 0.05f};
    arap_reach_params_t plain = {.no_acceleration = 1, .iterations = 1, .tolerance = -1, .no_volume = 1,
                                 .max_strain = -1},
                        accel = {.iterations = 1, .tolerance = -1, .no_volume = 1, .max_strain = -1};
    void *sp = bind_ok(&f.roi->view, &plain);
    double e_prev = INFINITY;
    for (int k = 0; k < 60; k++) {
        solve_ok(sp, t, out);
        double e = arap_reach_energy(sp);
        assert_true(e <= e_prev * (1 + 1e-9) + 1e-15);
        e_prev = e;
    }
    arap_reach_set_iterations(sp, 20000, 1e-10);
    solve_ok(sp, t, ref);
    uint32_t its[2];
    void *sts[2] = {bind_ok(&f.roi->view, &plain), bind_ok(&f.roi->view, &accel)};
    for (int s = 0; s < 2; s++) {
        its[s] = 0;
        do {
            solve_ok(sts[s], t, out);
            its[s]++;
        } while (max_diff(out, ref, n) > 1e-4 * f.diag && its[s] < 5000);
        solver_arap_reach()->release(sts[s]);
    }
    print_message("  iterations to 1e-4 of the diagonal: %u plain, %u accelerated\n", its[0], its[1]);
    assert_true(its[1] < its[0]);
    solver_arap_reach()->release(sp);
    free(out), free(ref);
    fixture_free(&f);
}

/* Clusters cover the ROI, each is connected, and their mean size is near
 * the one asked for. */
/* The bind's maps against the sums they stand for, at the rest shape (x = p,
 * every R = I): cluster c's covariance M_c = cov0_c + Σ x_row q ᵀ must be
 * Σ_{i∈c} Σ_j w_ij e_ij e_ijᵀ (e_ij = p_i − p_j), its tie-break 1e-7 tr M_c,
 * and row k's right-hand side b0_k + Σ u must be Σ_j w_kj e_kj + Σ_{j∈B} w_kj p_j
 * (L_FF p_F, the rest a fixed point). One rotation per vertex (the default,
 * its own two-pass build) and clusters of 8 (the general build) alike. */
static void test_arap_reach_maps_reproduce_the_rest_sums(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 2000);
    mt_solver_roi_t view = f.roi->view;
    uint32_t n = view.n;
    uint8_t *role = malloc(n);
    uint32_t *none = malloc(sizeof(uint32_t) * n);
    assert_true(role && none);
    for (uint32_t i = 0; i < n; i++) {
        role[i] = view.role[i] == MT_SOLVER_BOUNDARY ? MT_SOLVER_BOUNDARY : MT_SOLVER_FREE;
        none[i] = UINT32_MAX;
    }
    view.role = role, view.handle_of = none, view.handle_count = 0;
    lap_system_t s;
    mt_diag_t d = {{0}};
    const sparse_options_t simplicial = {.kind = SPARSE_KIND_SIMPLICIAL};
    if (lap_system_bind_with(&s, &view, MT_SOLVER_WEIGHTS_COTAN, &simplicial, 1, &d))
        fail_msg("lap_system_bind_with: %s", d.msg);
    const uint32_t sizes[2] = {1, 8};
    for (int z = 0; z < 2; z++) {
        reach_maps_t mp;
        if (reach_maps_build(&mp, &s, &view, sizes[z], &d))
            fail_msg("reach_maps_build: %s", d.msg);
        assert_true(sizes[z] == 1 ? mp.m == n : mp.m < n / 4);
        double *want = calloc(9 * (size_t)mp.m, sizeof(double)), scale = 0.0;
        assert_non_null(want);
        for (uint32_t i = 0; i < n; i++)
            for (uint32_t k = s.nbr_offset[i]; k < s.nbr_offset[i + 1]; k++) {
                const double *pi = s.rest + 3 * (size_t)i, *pj = s.rest + 3 * (size_t)s.nbr[k];
                double e[3] = {pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]};
                for (int col = 0; col < 3; col++)
                    for (int r = 0; r < 3; r++)
                        want[9 * (size_t)mp.cluster_of[i] + 3 * col + r] += s.w[k] * e[r] * e[col];
            }
        for (size_t k = 0; k < 9 * (size_t)mp.m; k++)
            scale = fmax(scale, fabs(want[k]));
        for (uint32_t c = 0; c < mp.m; c++) {
            double got[9], *w9 = want + 9 * (size_t)c;
            memcpy(got, mp.cov0 + 9 * (size_t)c, sizeof got);
            for (uint32_t e = mp.cov_off[c]; e < mp.cov_off[c + 1]; e++) {
                const double *x = s.rest + 3 * (size_t)s.free_vertex[mp.cov_row[e]], *q = mp.cov_q + 3 * (size_t)e;
                for (int col = 0; col < 3; col++)
                    for (int r = 0; r < 3; r++)
                        got[3 * col + r] += x[r] * q[col];
            }
            for (int k = 0; k < 9; k++)
                assert_true(fabs(got[k] - w9[k]) <= 1e-12 * scale);
            assert_true(fabs(mp.tie[c] - 1e-7 * (w9[0] + w9[4] + w9[8])) <= 1e-12 * (mp.tie[c] + 1e-300));
        }
        uint32_t nu = s.n_free;
        for (uint32_t r = 0; r < nu; r++) {
            uint32_t k = s.free_vertex[r];
            const double *pk = s.rest + 3 * (size_t)k;
            double got[3] = {mp.b0[r], mp.b0[nu + r], mp.b0[2 * (size_t)nu + r]}, ref[3] = {0, 0, 0};
            assert_int_equal(mp.rhs_cl[mp.rhs_off[r]], mp.cluster_of[k]); /* own cluster first */
            for (uint32_t e = mp.rhs_off[r]; e < mp.rhs_off[r + 1]; e++) {
                for (uint32_t e2 = mp.rhs_off[r]; e2 < e; e2++)
                    assert_true(mp.rhs_cl[e2] != mp.rhs_cl[e]); /* one entry per cluster */
                /* u_{k,c} = ½ Σ_{j: c(j) = c} w e_kj, plus ½ Σ_j w e_kj for k's own c. */
                double u[3] = {0, 0, 0};
                for (uint32_t a = s.nbr_offset[k]; a < s.nbr_offset[k + 1]; a++) {
                    const double *pj = s.rest + 3 * (size_t)s.nbr[a];
                    double own = mp.rhs_cl[e] == mp.cluster_of[k], other = mp.rhs_cl[e] == mp.cluster_of[s.nbr[a]];
                    for (int q = 0; q < 3; q++)
                        u[q] += 0.5 * (own + other) * s.w[a] * (pk[q] - pj[q]);
                }
                for (int q = 0; q < 3; q++) {
                    assert_true(fabs(mp.rhs_u[3 * (size_t)e + q] - u[q]) <= 1e-12 * (fabs(u[q]) + 1e-3 * f.diag));
                    got[q] += mp.rhs_u[3 * (size_t)e + q];
                }
            }
            for (uint32_t e = s.nbr_offset[k]; e < s.nbr_offset[k + 1]; e++) {
                uint32_t j = s.nbr[e];
                const double *pj = s.rest + 3 * (size_t)j;
                for (int q = 0; q < 3; q++)
                    ref[q] += s.w[e] * (pk[q] - pj[q]) + (s.role[j] == MT_SOLVER_BOUNDARY ? s.w[e] * pj[q] : 0.0);
            }
            for (int q = 0; q < 3; q++)
                assert_true(fabs(got[q] - ref[q]) <= 1e-12 * (fabs(ref[q]) + 1e-3 * f.diag));
        }
        free(want);
        reach_maps_free(&mp);
    }
    lap_system_free(&s);
    free(role), free(none);
    fixture_free(&f);
}

static void test_arap_reach_clusters(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    arap_reach_params_t p = {.cluster_size = 8};
    void *st = bind_ok(&f.roi->view, &p);
    arap_reach_info_t info;
    arap_reach_get_info(st, &info);
    const uint32_t *cl = arap_reach_clusters(st);
    double mean = (double)n / info.clusters;
    assert_true(mean >= 4.0 && mean <= 16.0);
    /* Connectivity: flood each cluster from its first vertex. */
    uint8_t *seen = calloc(n, 1);
    uint32_t *queue = malloc(sizeof(uint32_t) * n), *first = malloc(sizeof(uint32_t) * info.clusters);
    uint32_t *size = calloc(info.clusters, sizeof(uint32_t));
    assert_true(seen && queue && first && size);
    for (uint32_t c = 0; c < info.clusters; c++)
        first[c] = UINT32_MAX;
    for (uint32_t i = 0; i < n; i++) {
        assert_true(cl[i] < info.clusters);
        size[cl[i]]++;
        if (first[cl[i]] == UINT32_MAX)
            first[cl[i]] = i;
    }
    for (uint32_t c = 0; c < info.clusters; c++) {
        assert_true(first[c] != UINT32_MAX);
        uint32_t head = 0, tail = 0, reached = 1;
        queue[tail++] = first[c];
        seen[first[c]] = 1;
        while (head < tail) {
            uint32_t i = queue[head++];
            for (uint32_t k = f.roi->nbr_offset[i]; k < f.roi->nbr_offset[i + 1]; k++) {
                uint32_t j = f.roi->nbr[k];
                if (cl[j] == c && !seen[j]) {
                    seen[j] = 1, queue[tail++] = j, reached++;
                }
            }
        }
        assert_int_equal(reached, size[c]);
    }
    free(seen), free(queue), free(first), free(size);
    solver_arap_reach()->release(st);
    fixture_free(&f);
}

/* Automatic iterations: at least one, more on smaller ROIs, never above the cap. */
static void test_arap_reach_automatic_iterations(void **state)
{
    (void)state;
    fixture_t small, big;
    fixture_arm(&small, 1500);
    fixture_arm(&big, 60000);
    void *a = bind_ok(&small.roi->view, NULL), *b = bind_ok(&big.roi->view, NULL);
    arap_reach_info_t ia, ib;
    arap_reach_get_info(a, &ia);
    arap_reach_get_info(b, &ib);
    print_message("  ROI %u: %u iterations per solve; ROI %u: %u\n", ia.n, ia.iterations, ib.n, ib.iterations);
    assert_true(ia.iterations >= ib.iterations);
    assert_true(ib.iterations >= 1 && ia.iterations <= ARAP_REACH_MAX_AUTO);
    solver_arap_reach()->release(a);
    solver_arap_reach()->release(b);
    fixture_free(&small);
    fixture_free(&big);
}

/* A solve allocates nothing (warm: every workspace exists after bind). */
static void test_arap_reach_solve_allocates_nothing(void **state)
{
    (void)state;
#if defined(__SANITIZE_ADDRESS__)
    skip();
#else
    fixture_t f;
    fixture_arm(&f, 3000);
    uint32_t n = f.roi->n;
    float *out = malloc(sizeof(float) * 3 * n);
    assert_non_null(out);
    void *st = bind_ok(&f.roi->view, NULL);
    float t[3] = {0.05f, 0.1f, 0.0f};
    solve_ok(st, t, out);
    struct mallinfo2 before = mallinfo2();
    for (int k = 0; k < 5; k++) {
        t[0] += 0.01f;
        solve_ok(st, t, out);
    }
    struct mallinfo2 after = mallinfo2();
    assert_true(before.uordblks == after.uordblks);
    assert_true(before.hblkhd == after.hblkhd);
    solver_arap_reach()->release(st);
    free(out);
    fixture_free(&f);
#endif
}

static void expect_bind_error(const mt_solver_roi_t *roi, const arap_reach_params_t *p, int code, const char *needle)
{
    void *st = (void *)1;
    char err[256] = "";
    int rc = arap_reach_bind(roi, NULL, p, &st, err, sizeof err);
    if (rc != code || !strstr(err, needle))
        fail_msg("expected %d '%s', got %d '%s'", code, needle, rc, err);
    assert_null(st);
}

static void test_arap_reach_rejects_bad_input(void **state)
{
    (void)state;
    fixture_t f;
    fixture_arm(&f, 1500);
    uint32_t n = f.roi->n;
    char err[256];
    expect_bind_error(NULL, NULL, MT_ERR_INVALID, "roi is NULL");
    assert_int_equal(arap_reach_bind(&f.roi->view, NULL, NULL, NULL, err, sizeof err), MT_ERR_INVALID);
    arap_reach_params_t bad = {.stretch = -1};
    expect_bind_error(&f.roi->view, &bad, MT_ERR_RANGE, "must be finite");
    bad = (arap_reach_params_t){.iterations = ARAP_REACH_MAX_ITERATIONS + 1};
    expect_bind_error(&f.roi->view, &bad, MT_ERR_RANGE, "over the limit");
    /* No ring: nothing holds the part. */
    uint8_t *role = malloc(n);
    uint32_t *hof = malloc(sizeof(uint32_t) * n);
    assert_true(role && hof);
    memcpy(hof, f.roi->handle_of, sizeof(uint32_t) * n);
    for (uint32_t i = 0; i < n; i++)
        role[i] = f.roi->role[i] == MT_SOLVER_BOUNDARY ? MT_SOLVER_FREE : f.roi->role[i];
    mt_solver_roi_t v = f.roi->view;
    v.role = role;
    expect_bind_error(&v, NULL, MT_ERR_INVALID, "no BOUNDARY vertex");
    /* A HANDLE vertex without a handle id, an id out of range, a role out of range. */
    memcpy(role, f.roi->role, n);
    uint32_t h0 = UINT32_MAX;
    for (uint32_t i = 0; i < n && h0 == UINT32_MAX; i++)
        if (role[i] == MT_SOLVER_HANDLE)
            h0 = i;
    hof[h0] = UINT32_MAX;
    v.handle_of = hof;
    expect_bind_error(&v, NULL, MT_ERR_INVALID, "HANDLE vertices, and only");
    hof[h0] = 7;
    expect_bind_error(&v, NULL, MT_ERR_INVALID, "is not a handle id");
    hof[h0] = 0;
    role[h0] = 9;
    expect_bind_error(&v, NULL, MT_ERR_INVALID, "is not a role");
    /* set_handles: a handle on the ring, an empty handle; solve: a non-finite t. */
    void *st = bind_ok(&f.roi->view, NULL);
    memcpy(hof, f.roi->handle_of, sizeof(uint32_t) * n);
    for (uint32_t i = 0; i < n; i++)
        if (f.roi->role[i] == MT_SOLVER_BOUNDARY) {
            hof[i] = 0;
            break;
        }
    assert_int_equal(solver_arap_reach()->set_handles(st, hof, 1, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "is BOUNDARY"));
    assert_int_equal(solver_arap_reach()->set_handles(st, f.roi->handle_of, 2, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "handle 1 has no vertex"));
    float *out = malloc(sizeof(float) * 3 * n), tn[3] = {NAN, 0, 0};
    assert_non_null(out);
    assert_int_equal(solver_arap_reach()->set_handles(st, f.roi->handle_of, 1, err, sizeof err), 0);
    assert_int_equal(solver_arap_reach()->solve(st, tn, out, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "not finite"));
    assert_int_equal(solver_arap_reach()->solve(st, NULL, out, err, sizeof err), MT_ERR_INVALID);
    solver_arap_reach()->release(st);
    solver_arap_reach()->release(NULL);
    free(role), free(hof), free(out);
    fixture_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_arap_reach_rest_is_a_fixed_point),
        cmocka_unit_test(test_arap_reach_hard_limit_is_arap),
        cmocka_unit_test(test_arap_reach_prebound_set_handles_equals_bind),
        cmocka_unit_test(test_arap_reach_follows_within_reach),
        cmocka_unit_test(test_arap_reach_long_drag_swings_and_keeps_length),
        cmocka_unit_test(test_arap_reach_handle_keeps_its_orientation),
        cmocka_unit_test(test_arap_reach_short_drag_past_reach_keeps_the_hand_near),
        cmocka_unit_test(test_arap_reach_strain_limit),
        cmocka_unit_test(test_arap_reach_strain_limit_ignores_how_iterations_split_into_solves),
        cmocka_unit_test(test_arap_reach_volume_band),
        cmocka_unit_test(test_arap_reach_energy_and_acceleration),
        cmocka_unit_test(test_arap_reach_maps_reproduce_the_rest_sums),
        cmocka_unit_test(test_arap_reach_clusters),
        cmocka_unit_test(test_arap_reach_automatic_iterations),
        cmocka_unit_test(test_arap_reach_solve_allocates_nothing),
        cmocka_unit_test(test_arap_reach_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
