/* The default solver on the app's regions of every closed organic mesh, against hard-constraint ARAP (issue 13). */
#include "helpers.h"

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "mesh/segment.h"
#include "solver/arap.h"
#include "solver/arap_reach.h"
#include "solver/drive.h"
#include "solver/registry.h"
#include "solver/roi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/*
 * Random drags (fixed seed) of 10%, 30% and 50% of the bounding-box diagonal
 * on every closed mesh of ../shared/assets/organic, each on the region the
 * app and `deform` use for it (the automatic salient part under a handle of
 * 2% of the diagonal: SEGMENT_GRAB_METHOD at PARTITION_K_AUTO, the app's and
 * `deform`'s default level; roi_set_build), driven as `deform` drives it (solver_drive: the
 * drag in 10 solves, then until the pose settles). The reference is the
 * `arap` solver (Sorkine & Alexa 2007, hard constraints: ring and handle
 * vertices fixed; an implementation independent of arap-reach) on the same
 * ROI, the drag in 10 steps of 20 iterations and then to a step of 1e-5 of
 * the diagonal. Conditions (issue 13, item 1, for every drag):
 *   - no vertex moves more than 2 × the drag + 2% of the diagonal;
 *   - the whole mesh's volume stays within 10% of rest;
 *   - the 95th percentile of |log(l'/l)| over the ROI edges with a moving end
 *     is at most 1.10 × ARAP's;
 *   - where the part can follow without much stretch (followable() below:
 *     decided from ARAP's pose and the ROI alone, not from the solver under
 *     test) the handle's centroid ends within 5% of the drag of the finger.
 * And item 2: over the 50% drags, the median of the distortion ratio to ARAP
 * is at most 0.8.
 *
 * Run with --all (the `slow` suite) for DRAGS_ALL drags per size and mesh;
 * the unit suite takes one per size and mesh, and under AddressSanitizer
 * only the meshes of at most ASAN_MAX_VERTICES (the big ones are covered by
 * the plain build). File names after the options keep the sweep to those
 * meshes (`test_posing --all horse.off camel.off`): each mesh draws its own
 * sequence, so its drags are the same as in the whole sweep; `--parts K`
 * (after --all) grabs with level K (5..9) instead of the app's automatic
 * one, to reproduce figures measured with it (the suite grabbed with k = 7
 * until 2026-12-20).
 */

static const char *const organic_closed[] = {
    "blub_fish_control_mesh.obj", "blub_fish_low_resolution.obj", "camel.off", "cow1.off",
    "elk.off", "horse.off", "koala_low_resolution.obj", "mannequin.off", "octopus.off",
    "penguin.obj", "pig.off", "plane.obj", "spot_low_resolution.obj", "venus.off",
};

#define DRAGS_ALL 4u
#define ASAN_MAX_VERTICES 4000u
/* "The part can follow without much stretch" (followable()), judged on
 * hard ARAP's pose, which puts the handle on the finger:
 *   - it changes the length of 95% of the region's edges by at most ~20%
 *     (|log l'/l| <= FOLLOW_P95: beyond that a part reads as stretched; it is
 *     twice what ARAP needs to move Spot's body by a 10% drag, 0.08);
 *   - it stretches no edge to more than e ≈ 2.7 times its length
 *     (FOLLOW_MAX_STRAIN): on a big region (a body) a tent pulled out under
 *     the finger is under 5% of the edges, and the p95 alone does not see it
 *     (Spot's body dragged by 50%: p95 0.13, one edge 20× its length);
 *   - for a part hanging from one joint (the ring is one loop), the finger
 *     is at most FOLLOW_LENGTH farther from the joint than the handle's rest
 *     distance: farther, following means lengthening the whole part by
 *     more than that, and the part should swing and keep its length (issue
 *     13's item 2 allows 15%; test_posing_long_drag_on_a_leg).
 * Decided from ARAP and the ROI alone, not from the solver under test. */
#define FOLLOW_P95 0.20
#define FOLLOW_MAX_STRAIN 1.0
#define FOLLOW_LENGTH 0.10
#define ARAP_REF_ITERATIONS 3000u
#define UNIT_MAX_ROI 1200u
#define UNIT_DRAWS 32u
/* The unit suite measures the pose after the ramp and this many more solves:
 * what the app shows once its settling frames after the finger stopped are
 * spent (SETTLE_MAX_FRAMES, src/systems/deform.c); --all drives to the
 * settled pose as `deform` does. */
#define UNIT_SETTLE_SOLVES 120u

static int run_all;
static char **only_meshes; /* argv's file names, NULL-terminated; NULL or empty: every mesh */
static uint32_t parts_level = PARTITION_K_AUTO; /* --parts K: another level than the app's */

static int mesh_selected(const char *name)
{
    if (!only_meshes || !only_meshes[0])
        return 1;
    for (char **p = only_meshes; *p; p++)
        if (!strcmp(*p, name))
            return 1;
    return 0;
}

typedef struct sweep {
    uint32_t drags, followable, fails;
    double ratio50[64 * DRAGS_ALL];
    uint32_t n50;
    double worst_ratio, worst_volume, worst_disp;
} sweep_t;

/* splitmix64: a fixed sequence on every platform. */
static uint64_t rng_state;
static double urand(void)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) / 9007199254740992.0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct metrics {
    double p95, max_strain, max_disp, volume, handle_error;
} metrics_t;

static metrics_t measure(const roi_set_t *rs, const roi_t *roi, const mesh_t *m, const mesh_topology_t *t,
                         double v0, const float *out, const float *tr)
{
    metrics_t r = {0};
    uint32_t n = roi->n;
    double *s = malloc(sizeof(double) * (roi->nbr_offset[n] + 1));
    float *pos = malloc(sizeof(float) * 3 * m->vertex_count);
    assert_true(s && pos);
    uint32_t ns = 0;
    for (uint32_t i = 0; i < n; i++)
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
                s[ns++] = fabs(0.5 * log(l1 / l0));
        }
    qsort(s, ns, sizeof *s, cmp_double);
    r.p95 = ns ? s[(size_t)floor(0.95 * (ns - 1))] : 0.0;
    r.max_strain = ns ? s[ns - 1] : 0.0;
    double c[3] = {0, 0, 0}, c0[3] = {0, 0, 0};
    uint32_t hv = 0;
    for (uint32_t i = 0; i < n; i++) {
        double d2 = 0;
        for (int q = 0; q < 3; q++)
            d2 += (out[3 * i + q] - roi->rest[3 * i + q]) * (out[3 * i + q] - roi->rest[3 * i + q]);
        r.max_disp = fmax(r.max_disp, sqrt(d2));
        if (roi->role[i] == MT_SOLVER_HANDLE) {
            for (int q = 0; q < 3; q++)
                c[q] += out[3 * i + q], c0[q] += roi->rest[3 * i + q];
            hv++;
        }
    }
    double e2 = 0;
    for (int q = 0; q < 3; q++) {
        double e = c[q] / hv - (c0[q] / hv + tr[q]);
        e2 += e * e;
    }
    r.handle_error = sqrt(e2);
    memcpy(pos, m->positions, sizeof(float) * 3 * m->vertex_count);
    const float *solved[1] = {out};
    assert_int_equal(roi_set_apply(rs, t, solved, pos), 0);
    r.volume = mesh_signed_volume(pos, m->faces, m->face_count) / v0 - 1.0;
    free(s), free(pos);
    return r;
}

/* The reference: hard-constraint ARAP to convergence. */
static void arap_reference(const roi_t *roi, const float *t, float *out)
{
    void *st = NULL;
    char err[256] = "";
    if (solver_arap()->bind(&roi->view, NULL, &st, err, sizeof err))
        fail_msg("arap bind: %s", err);
    arap_set_iterations(st, 20, 0);
    for (int s = 1; s <= 10; s++) {
        float ts[3] = {t[0] * s / 10.0f, t[1] * s / 10.0f, t[2] * s / 10.0f};
        assert_int_equal(solver_arap()->solve(st, ts, out, err, sizeof err), 0);
    }
    arap_set_iterations(st, ARAP_REF_ITERATIONS, 1e-5);
    assert_int_equal(solver_arap()->solve(st, t, out, err, sizeof err), 0);
    solver_arap()->release(st);
}

/* Whether the part can follow the finger without much stretch (FOLLOW_*),
 * from ARAP's pose (`ref_p95`, `ref_max`: its edges' |log l'/l|) and the ROI: its ring's loops
 * (edge-connected BOUNDARY vertices) and, for one loop, the finger's
 * distance from the loop's centre against the handle's rest distance. */
static int followable(const roi_t *roi, const float *tr, double ref_p95, double ref_max)
{
    if (ref_p95 > FOLLOW_P95 || ref_max > FOLLOW_MAX_STRAIN)
        return 0;
    uint32_t n = roi->n, *parent = malloc(sizeof(uint32_t) * n);
    assert_non_null(parent);
    for (uint32_t i = 0; i < n; i++)
        parent[i] = i;
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t k = roi->nbr_offset[i]; k < roi->nbr_offset[i + 1]; k++) {
            uint32_t a = i, b = roi->nbr[k];
            if (roi->role[a] != MT_SOLVER_BOUNDARY || roi->role[b] != MT_SOLVER_BOUNDARY)
                continue;
            while (parent[a] != a)
                a = parent[a];
            while (parent[b] != b)
                b = parent[b];
            parent[a > b ? a : b] = a > b ? b : a;
        }
    uint32_t loops = 0;
    double ring[3] = {0, 0, 0}, c0[3] = {0, 0, 0};
    uint32_t rn = 0, hv = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (roi->role[i] == MT_SOLVER_BOUNDARY) {
            loops += parent[i] == i;
            for (int q = 0; q < 3; q++)
                ring[q] += roi->rest[3 * i + q];
            rn++;
        } else if (roi->role[i] == MT_SOLVER_HANDLE) {
            for (int q = 0; q < 3; q++)
                c0[q] += roi->rest[3 * i + q];
            hv++;
        }
    }
    free(parent);
    if (loops != 1)
        return 1;
    double rest = 0, finger = 0;
    for (int q = 0; q < 3; q++) {
        double c = c0[q] / hv, p = ring[q] / rn;
        rest += (c - p) * (c - p);
        finger += (c + tr[q] - p) * (c + tr[q] - p);
    }
    return sqrt(finger) <= (1.0 + FOLLOW_LENGTH) * sqrt(rest);
}

static void sweep_mesh(const char *name, uint32_t drags, sweep_t *sw)
{
    char rel[160];
    snprintf(rel, sizeof rel, "assets/organic/%s", name);
    if (!mt_test_have_shared(rel))
        return;
    mesh_t m = {0};
    mesh_topology_t t = {0};
    segmentation_t seg = {0};
    mt_diag_t d = {{0}};
    if (mesh_load(mt_test_shared(rel), &m, &d))
        fail_msg("%s", d.msg);
#if defined(__SANITIZE_ADDRESS__)
    if (!run_all && m.vertex_count > ASAN_MAX_VERTICES) {
        print_message("  %-28s skipped under AddressSanitizer (%u vertices; the plain build covers it)\n", name,
                      m.vertex_count);
        mesh_free(&m);
        return;
    }
#endif
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_true(mesh_topology_closed(&t));
    /* The parts the app grabs with. */
    segment_desc_t sd = {.cache_dir = mt_test_tmpdir(), .method = SEGMENT_GRAB_METHOD};
    if (segment_mesh(&m, &t, &sd, &seg, &d))
        fail_msg("%s: %s", name, d.msg);
    double diag = mesh_bbox_diagonal(m.positions, m.vertex_count);
    double v0 = mesh_signed_volume(m.positions, m.faces, m.face_count);
    const mt_solver_vtable_t *vt = solver_find(SOLVER_DEFAULT_NAME);
    assert_non_null(vt);
    /* One sequence per mesh, from its name: adding a mesh changes no other's drags. */
    rng_state = 1469598103934665603ull;
    for (const char *p = name; *p; p++)
        rng_state = (rng_state ^ (unsigned char)*p) * 1099511628211ull;
    static const double sizes[3] = {0.1, 0.3, 0.5};
    for (int si = 0; si < 3; si++)
        for (uint32_t k = 0; k < drags; k++) {
            /* The unit suite keeps to parts of at most UNIT_MAX_ROI vertices
             * (another vertex is drawn, at most UNIT_DRAWS times): the CI's
             * time; --all takes every part. */
            uint32_t v = 0, best_v = 0, best_n = 0;
            roi_set_t rs = {0};
            for (uint32_t draw = 0; draw < UNIT_DRAWS; draw++) {
                do
                    v = (uint32_t)(urand() * t.welded_count);
                while (t.component[v] == MESH_NONE);
                roi_handle_t h = {.vertex = v};
                roi_desc_t rd = {.topology = &t, .positions = m.positions,
                                 .parts = segment_result(&seg, parts_level), .handles = &h, .handle_count = 1};
                roi_set_free(&rs);
                if (roi_set_build(&rd, &rs, &d))
                    fail_msg("%s: vertex %u: %s", name, v, d.msg);
                if (run_all || rs.rois[0].n <= UNIT_MAX_ROI)
                    break;
                if (!best_n || rs.rois[0].n < best_n)
                    best_n = rs.rois[0].n, best_v = v;
                if (draw + 1 == UNIT_DRAWS) {
                    /* every part drawn is big (a body): the smallest of them */
                    v = best_v;
                    h.vertex = v;
                    roi_set_free(&rs);
                    if (roi_set_build(&rd, &rs, &d))
                        fail_msg("%s: vertex %u: %s", name, v, d.msg);
                }
            }
            double dir[3], l2;
            do {
                l2 = 0;
                for (int q = 0; q < 3; q++) {
                    dir[q] = 2 * urand() - 1;
                    l2 += dir[q] * dir[q];
                }
            } while (l2 > 1 || l2 < 1e-3);
            double drag = sizes[si] * diag;
            float tr[3];
            for (int q = 0; q < 3; q++)
                tr[q] = (float)(drag * dir[q] / sqrt(l2));
            const roi_t *roi = &rs.rois[0];
            float *ours = malloc(sizeof(float) * 3 * roi->n), *ref = malloc(sizeof(float) * 3 * roi->n);
            assert_true(ours && ref);
            void *st = NULL;
            char err[256] = "";
            if (vt->bind(&roi->view, NULL, &st, err, sizeof err))
                fail_msg("%s: %s bind: %s", name, vt->name, err);
            assert_int_equal(solver_set_volume_scale(vt, st, fabs(v0)), 0);
            uint32_t solves = 0;
            solver_drive_desc_t dd = {.max_solves = run_all ? 0 : UNIT_SETTLE_SOLVES};
            if (solver_drive(vt, st, &roi->view, tr, &dd, ours, &solves, NULL, &d))
                fail_msg("%s: %s: %s", name, vt->name, d.msg);
            vt->release(st);
            arap_reference(roi, tr, ref);
            metrics_t a = measure(&rs, roi, &m, &t, v0, ours, tr), b = measure(&rs, roi, &m, &t, v0, ref, tr);
            double ratio = (a.p95 + 1e-4) / (b.p95 + 1e-4);
            int follow = followable(roi, tr, b.p95, b.max_strain);
            const char *why = NULL;
            if (a.max_disp > 2 * drag + 0.02 * diag)
                why = "a vertex moved more than 2x the drag + 2% of the diagonal";
            else if (fabs(a.volume) > 0.10)
                why = "the volume changed by more than 10%";
            else if (ratio > 1.10)
                why = "distortion above 1.10x ARAP's";
            else if (follow && a.handle_error > 0.05 * drag)
                why = "the handle is off the finger by more than 5% of the drag where ARAP follows";
            print_message("  %-28s %.1f v%-6u ROI %5u | ARAP p95 %.4f max %.3f | p95 %.4f (x%.2f) volume %+6.3f "
                          "move %.2f handle %.3f (ARAP volume %+6.3f move %.2f)%s%s%s\n",
                          name, sizes[si], v, roi->n, b.p95, b.max_strain, a.p95, ratio, a.volume,
                          a.max_disp / drag, a.handle_error / drag, b.volume, b.max_disp / drag,
                          follow ? " (followable)" : "",
                          why ? "  FAIL: " : "", why ? why : "");
            sw->drags++;
            sw->followable += follow;
            sw->fails += why != NULL;
            sw->worst_ratio = fmax(sw->worst_ratio, ratio);
            sw->worst_volume = fmax(sw->worst_volume, fabs(a.volume));
            sw->worst_disp = fmax(sw->worst_disp, (a.max_disp - 0.02 * diag) / drag);
            if (si == 2 && sw->n50 < sizeof sw->ratio50 / sizeof sw->ratio50[0])
                sw->ratio50[sw->n50++] = ratio;
            free(ours), free(ref);
            roi_set_free(&rs);
        }
    segmentation_free(&seg);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* Issue 13, items 1 and 2, on every closed organic mesh. */
static void test_posing_organic_drags(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic");
    sweep_t sw = {0};
    for (size_t k = 0; k < sizeof organic_closed / sizeof organic_closed[0]; k++)
        if (mesh_selected(organic_closed[k]))
            sweep_mesh(organic_closed[k], run_all ? DRAGS_ALL : 1, &sw);
    assert_true(sw.drags > 0);
    qsort(sw.ratio50, sw.n50, sizeof(double), cmp_double);
    double median50 = sw.n50 ? sw.ratio50[sw.n50 / 2] : 0.0;
    print_message("  %u drags (%u followable), %u failed; worst: distortion x%.2f, volume %.3f, move %.2f x the "
                  "drag; 50%% drags: median distortion x%.2f of ARAP's\n",
                  sw.drags, sw.followable, sw.fails, sw.worst_ratio, sw.worst_volume, sw.worst_disp, median50);
    assert_int_equal(sw.fails, 0);
    /* The fourth condition was tested: over --all (the slow suite). The unit
     * suite's one drag per size and mesh has had none since the app grabs
     * with the salient parts (2026-12-20): a 10% drag of the diagonal on a
     * leg, a head or a fin stretches even ARAP's pose past FOLLOW_P95, where
     * the thesis' k = 7 had parts of most of a model (Spot's: 775 of 829). */
    if (!only_meshes[0]) { /* the whole sweep, not a few meshes picked on the command line */
        if (run_all)
            assert_true(sw.followable > 0);
        assert_true(median50 <= 0.8);
    }
}

/* Issue 13, item 2, on a real limb: Spot's lowest vertex (a hoof) pulled
 * sideways by twice its leg's length. The leg swings to point at the finger
 * and keeps its length within 15%, where hard-constraint ARAP stretches it
 * into a string. Length and direction are measured from the centre of the
 * leg's ring (the joint it hangs from). */
static void test_posing_long_drag_on_a_leg(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/spot_low_resolution.obj");
    mesh_t m = {0};
    mesh_topology_t t = {0};
    segmentation_t seg = {0};
    mt_diag_t d = {{0}};
    if (mesh_load(mt_test_shared("assets/organic/spot_low_resolution.obj"), &m, &d))
        fail_msg("%s", d.msg);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    segment_desc_t sd = {.cache_dir = mt_test_tmpdir(), .method = SEGMENT_GRAB_METHOD};
    assert_int_equal(segment_mesh(&m, &t, &sd, &seg, &d), 0);
    uint32_t low = 0;
    for (uint32_t w = 0; w < t.welded_count; w++)
        if (m.positions[3 * t.welded_rep[w] + 1] < m.positions[3 * t.welded_rep[low] + 1])
            low = w;
    roi_handle_t h = {.vertex = low};
    roi_desc_t rd = {.topology = &t, .positions = m.positions, .parts = segment_result(&seg, PARTITION_K_AUTO),
                     .handles = &h, .handle_count = 1};
    roi_set_t rs = {0};
    assert_int_equal(roi_set_build(&rd, &rs, &d), 0);
    const roi_t *roi = &rs.rois[0];
    double ring[3] = {0, 0, 0}, c0[3] = {0, 0, 0};
    uint32_t rn = 0, hv = 0;
    for (uint32_t i = 0; i < roi->n; i++) {
        double *acc = roi->role[i] == MT_SOLVER_BOUNDARY ? ring : roi->role[i] == MT_SOLVER_HANDLE ? c0 : NULL;
        if (!acc)
            continue;
        for (int q = 0; q < 3; q++)
            acc[q] += roi->rest[3 * i + q];
        rn += acc == ring;
        hv += acc == c0;
    }
    for (int q = 0; q < 3; q++)
        ring[q] /= rn, c0[q] /= hv;
    double len = 0;
    for (int q = 0; q < 3; q++)
        len += (c0[q] - ring[q]) * (c0[q] - ring[q]);
    len = sqrt(len);
    /* Sideways (along x) and a little forward: far past what the leg reaches. */
    float tr[3] = {(float)(2.0 * len), 0.0f, (float)(0.5 * len)};
    double finger[3] = {c0[0] + tr[0], c0[1] + tr[1], c0[2] + tr[2]};
    const mt_solver_vtable_t *vt = solver_find(SOLVER_DEFAULT_NAME);
    float *out = malloc(sizeof(float) * 3 * roi->n), *ref = malloc(sizeof(float) * 3 * roi->n);
    assert_true(out && ref);
    void *st = NULL;
    char err[256];
    assert_int_equal(vt->bind(&roi->view, NULL, &st, err, sizeof err), 0);
    solver_drive_desc_t dd = {.steps = 30};
    assert_int_equal(solver_drive(vt, st, &roi->view, tr, &dd, out, NULL, NULL, &d), 0);
    vt->release(st);
    arap_reference(roi, tr, ref);
    double lengths[2], angle = 0;
    for (int which = 0; which < 2; which++) {
        const float *p = which ? ref : out;
        double c[3] = {0, 0, 0};
        for (uint32_t i = 0; i < roi->n; i++)
            if (roi->role[i] == MT_SOLVER_HANDLE)
                for (int q = 0; q < 3; q++)
                    c[q] += p[3 * i + q] / hv;
        double l = 0, lf = 0, dotp = 0;
        for (int q = 0; q < 3; q++) {
            l += (c[q] - ring[q]) * (c[q] - ring[q]);
            lf += (finger[q] - ring[q]) * (finger[q] - ring[q]);
            dotp += (c[q] - ring[q]) * (finger[q] - ring[q]);
        }
        lengths[which] = sqrt(l);
        if (!which)
            angle = acos(fmin(1.0, dotp / sqrt(l * lf))) * 180.0 / M_PI;
    }
    print_message("  Spot's leg (ROI %u, %u ring vertices): length %.3f -> %.3f (hard ARAP %.3f), %.1f° off the "
                  "finger\n",
                  roi->n, rn, len, lengths[0], lengths[1], angle);
    assert_true(fabs(lengths[0] / len - 1.0) <= 0.15);
    assert_true(angle <= 20.0);
    assert_true(lengths[1] >= 1.5 * len);
    free(out), free(ref);
    roi_set_free(&rs);
    segmentation_free(&seg);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* Issue 13, item 1, where a handle's radius holds one vertex: Blub's control
 * mesh (a few hundred vertices, edges longer than 2% of the diagonal). A
 * vertex alone holds no orientation, and a fin grabbed there swung about it,
 * 5.3× a 10% drag (hard ARAP with that vertex alone 5.6×). Every such
 * handle's disc spans a frame (three vertices off one line), and the slow
 * suite's drags of this mesh (test_posing_organic_drags' sequence, every
 * condition) pass, none moving a vertex more than 2× the drag + 2% of the
 * diagonal. */
static void test_posing_coarse_disc_holds_the_fin(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/blub_fish_control_mesh.obj");
    mesh_t m = {0};
    mesh_topology_t t = {0};
    segmentation_t seg = {0};
    mt_diag_t d = {{0}};
    if (mesh_load(mt_test_shared("assets/organic/blub_fish_control_mesh.obj"), &m, &d))
        fail_msg("%s", d.msg);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    segment_desc_t sd = {.cache_dir = mt_test_tmpdir(), .method = SEGMENT_GRAB_METHOD};
    assert_int_equal(segment_mesh(&m, &t, &sd, &seg, &d), 0);
    const partition_result_t *parts = segment_result(&seg, PARTITION_K_AUTO);
    double diag = mesh_bbox_diagonal(m.positions, m.vertex_count), radius = ROI_DEFAULT_HANDLE_RADIUS * diag;
    double *dist = malloc(sizeof(double) * t.welded_count);
    assert_non_null(dist);
    uint32_t alone = 0;
    for (uint32_t w = 0; w < t.welded_count; w++) {
        assert_int_equal(geodesic_dijkstra(&t, m.positions, w, dist), 0);
        uint32_t in = 0;
        for (uint32_t u = 0; u < t.welded_count; u++)
            in += dist[u] <= radius;
        if (in != 1)
            continue;
        alone++;
        roi_handle_t h = {.vertex = w};
        roi_set_t rs = {0};
        assert_int_equal(roi_set_build(&(roi_desc_t){.topology = &t, .positions = m.positions, .parts = parts,
                                                     .handles = &h, .handle_count = 1},
                                       &rs, &d),
                         0);
        const roi_t *r = &rs.rois[0];
        /* Some two of the disc's offsets from the hit vertex are not parallel. */
        const float *p = m.positions + 3 * t.welded_rep[w];
        double best = 0, scale = 0;
        for (uint32_t i = 0; i < r->handle_vertex_count; i++)
            for (uint32_t j = 0; j < r->handle_vertex_count; j++) {
                const float *a = m.positions + 3 * t.welded_rep[r->handle_vertices[i]];
                const float *b = m.positions + 3 * t.welded_rep[r->handle_vertices[j]];
                double e[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, f[3] = {b[0] - p[0], b[1] - p[1], b[2] - p[2]};
                double x = e[1] * f[2] - e[2] * f[1], y = e[2] * f[0] - e[0] * f[2], z = e[0] * f[1] - e[1] * f[0];
                best = fmax(best, sqrt(x * x + y * y + z * z));
                scale = fmax(scale, e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            }
        if (!(r->handle_vertex_count >= 3 && best > 0.05 * scale))
            fail_msg("vertex %u: its disc of %u vertices spans no frame", w, r->handle_vertex_count);
        roi_set_free(&rs);
    }
    assert_true(alone > 0); /* the mesh is as coarse as this test needs */
    /* The slow suite's drags of this mesh (the fin's v97 at 10% swung 5.3×). */
    sweep_t sw = {0};
    sweep_mesh("blub_fish_control_mesh.obj", DRAGS_ALL, &sw);
    print_message("  %u one-vertex radii, each a disc with a frame; %u drags, worst move %.2f x the drag past 2%% "
                  "of the diagonal\n",
                  alone, sw.drags, sw.worst_disp);
    assert_int_equal(sw.drags, 3 * DRAGS_ALL);
    assert_true(sw.worst_disp <= 2.0);
    free(dist);
    segmentation_free(&seg);
    mesh_topology_free(&t);
    mesh_free(&m);
}

/* The default is not the thesis' linearised solver again (issue 13: it
 * balloons parts on long drags), and it is the one these tests measure. */
static void test_posing_default_is_arap_reach(void **state)
{
    (void)state;
    assert_string_equal(SOLVER_DEFAULT_NAME, "arap-reach");
    assert_ptr_equal(solver_find(SOLVER_DEFAULT_NAME), solver_arap_reach());
    assert_true(strcmp(SOLVER_DEFAULT_NAME, "laplacian") != 0);
}

int main(int argc, char **argv)
{
    int a = 1;
    run_all = a < argc && !strcmp(argv[a], "--all");
    a += run_all;
    if (a + 1 < argc && !strcmp(argv[a], "--parts")) {
        parts_level = (uint32_t)strtoul(argv[a + 1], NULL, 10);
        a += 2;
    }
    only_meshes = argv + a;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_posing_default_is_arap_reach),
        cmocka_unit_test(test_posing_long_drag_on_a_leg),
        cmocka_unit_test(test_posing_coarse_disc_holds_the_fin),
        cmocka_unit_test(test_posing_organic_drags),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
