/* Tests of the animation export: frame store, keyframe reduction, .glb writer (read back with tinygltf, the Khronos validator, Blender) and `morphtable export`. */
#include "helpers.h"

#include "anim/anim.h"
#include "export_gltf_reader.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/mesh.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#define FPS 60.0

/* ---------------------------------------------------------------------------
 * Synthetic recordings */

/* Fills positions (nv×3) and the model matrix of frame f of a motion. */
typedef void (*motion_fn)(const mesh_t *m, uint32_t f, float *pos, float model[16]);

static void identity(float m[16])
{
    memset(m, 0, sizeof(float) * 16);
    m[0] = m[5] = m[10] = m[15] = 1.0f;
}

/* The upper half (y > 0) moves by f/60 · (0.3, 0.1, 0): exactly linear. */
static void motion_linear(const mesh_t *m, uint32_t f, float *pos, float model[16])
{
    memcpy(pos, m->positions, sizeof(float) * 3 * m->vertex_count);
    double u = f / 60.0;
    for (uint32_t v = 0; v < m->vertex_count; v++)
        if (m->positions[3 * v + 1] > 0.0f) {
            pos[3 * v + 0] = (float)(m->positions[3 * v + 0] + 0.3 * u);
            pos[3 * v + 1] = (float)(m->positions[3 * v + 1] + 0.1 * u);
        }
    identity(model);
    model[12] = (float)(0.5 * u); /* a linear translation too */
}

/* The upper part swings with a sine (4 s period), weighted by height. */
static void motion_sine(const mesh_t *m, uint32_t f, float *pos, float model[16])
{
    memcpy(pos, m->positions, sizeof(float) * 3 * m->vertex_count);
    double a = 0.4 * sin(2.0 * 3.14159265358979 * f / 240.0);
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        double y = m->positions[3 * v + 1];
        if (y > 0.3)
            pos[3 * v + 0] = (float)(m->positions[3 * v + 0] + a * (y - 0.3) * (y - 0.3));
    }
    identity(model);
}

/* Two parts (top: sine swing; bottom: linear squash from frame 60 on), holds
 * at rest at both ends (frames < 10 and > 170), and a widget turning the model
 * about a tilted axis while scaling and translating it. 181 frames. */
static void motion_two_parts(const mesh_t *m, uint32_t f, float *pos, float model[16])
{
    memcpy(pos, m->positions, sizeof(float) * 3 * m->vertex_count);
    const double pi = 3.14159265358979;
    double top = f >= 10 && f <= 170 ? 0.35 * sin(pi * (f - 10) / 80.0) : 0.0;
    double bot = f >= 60 && f <= 120 ? 0.3 * (f - 60) / 60.0 : f > 120 && f <= 170 ? 0.3 * (170 - f) / 50.0 : 0.0;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        double y = m->positions[3 * v + 1];
        if (y > 0.5 && top != 0.0)
            pos[3 * v + 2] = (float)(m->positions[3 * v + 2] + top * (y - 0.5) * 2.0);
        if (y < -0.6 && bot != 0.0)
            pos[3 * v + 1] = (float)(m->positions[3 * v + 1] + bot * (-0.6 - y) * 2.5);
    }
    /* M = T · R(axis, angle) · s with a non-linear angle. */
    double ang = 1.2 * sin(pi * f / 360.0) + 0.1, s = 1.0 + 0.002 * f;
    double ax = 0.3, ay = 0.9, az = 0.3, n = sqrt(ax * ax + ay * ay + az * az);
    ax /= n, ay /= n, az /= n;
    double c = cos(ang), sn = sin(ang), t = 1.0 - c;
    double r[3][3] = {{t * ax * ax + c, t * ax * ay - sn * az, t * ax * az + sn * ay},
                      {t * ax * ay + sn * az, t * ay * ay + c, t * ay * az - sn * ax},
                      {t * ax * az - sn * ay, t * ay * az + sn * ax, t * az * az + c}};
    identity(model);
    for (int col = 0; col < 3; col++)
        for (int row = 0; row < 3; row++)
            model[col * 4 + row] = (float)(s * r[row][col]);
    model[12] = (float)(0.01 * f);
    model[13] = (float)(-0.2 + 0.001 * f);
    model[14] = 0.5f;
}

static void motion_rest(const mesh_t *m, uint32_t f, float *pos, float model[16])
{
    (void)f;
    memcpy(pos, m->positions, sizeof(float) * 3 * m->vertex_count);
    identity(model);
}

static anim_store_t *record(const mesh_t *m, motion_fn fn, uint32_t frames)
{
    anim_store_t *s = NULL;
    mt_diag_t d = {{0}};
    assert_int_equal(anim_store_create(m->positions, m->vertex_count, &s, &d), 0);
    float *pos = malloc(sizeof(float) * 3 * m->vertex_count);
    float model[16];
    assert_non_null(pos);
    for (uint32_t f = 0; f < frames; f++) {
        fn(m, f, pos, model);
        assert_int_equal(anim_store_push(s, pos, model, &d), 0);
    }
    free(pos);
    return s;
}

static mesh_t capsule(uint32_t rings, uint32_t segments)
{
    mesh_t m = {0};
    assert_int_equal(mesh_generate_capsule(rings, segments, &m), 0);
    return m;
}

/* Independent check of a key set: the blend of the keys' recorded poses at
 * every frame, against the recorded pose; returns the worst distance. */
static double keys_error(const anim_store_t *s, const anim_keys_t *k)
{
    uint32_t nv = anim_store_vertex_count(s);
    float *a = malloc(sizeof(float) * 3 * nv), *b = malloc(sizeof(float) * 3 * nv), *p = malloc(sizeof(float) * 3 * nv);
    assert_true(a && b && p);
    double worst = 0.0;
    for (uint32_t j = 0; j + 1 < k->count; j++) {
        uint32_t fa = k->frame[j], fb = k->frame[j + 1];
        anim_store_positions(s, fa, a);
        anim_store_positions(s, fb, b);
        for (uint32_t f = fa; f <= fb; f++) {
            anim_store_positions(s, f, p);
            double u = (double)(f - fa) / (double)(fb - fa);
            for (uint32_t v = 0; v < nv; v++) {
                double e2 = 0.0;
                for (int c = 0; c < 3; c++) {
                    /* a + u (b - a), the reducer's blend; a key itself is its own pose. */
                    double x = f == fb ? b[3 * v + c] : a[3 * v + c] + u * ((double)b[3 * v + c] - a[3 * v + c]);
                    double e = x - p[3 * v + c];
                    e2 += e * e;
                }
                worst = fmax(worst, sqrt(e2));
            }
        }
    }
    free(a);
    free(b);
    free(p);
    return worst;
}

/* ---------------------------------------------------------------------------
 * Frame store */

static void test_export_store_is_sparse_and_shares_holds(void **state)
{
    (void)state;
    mesh_t m = capsule(40, 30);
    anim_store_t *s = record(&m, motion_two_parts, 181);
    uint32_t nv = m.vertex_count;
    assert_int_equal(anim_store_frame_count(s), 181);
    /* Holds at rest: one pose id, no vertex listed. */
    assert_int_equal(anim_store_pose_id(s, 0), anim_store_pose_id(s, 9));
    assert_int_equal(anim_store_pose(s, anim_store_pose_id(s, 0)).count, 0);
    assert_int_equal(anim_store_pose_id(s, 175), anim_store_pose_id(s, 180));
    assert_int_not_equal(anim_store_pose_id(s, 10), anim_store_pose_id(s, 11));
    /* Lossless: positions come back bit-exact. */
    float *want = malloc(sizeof(float) * 3 * nv), *got = malloc(sizeof(float) * 3 * nv), model[16];
    for (uint32_t f = 0; f < 181; f += 7) {
        motion_two_parts(&m, f, want, model);
        anim_store_positions(s, f, got);
        assert_memory_equal(want, got, sizeof(float) * 3 * nv);
        assert_memory_equal(model, anim_store_model(s, f), sizeof model);
    }
    /* Compact: the moving parts are a fraction of the mesh, so the store is
     * far below 181 dense frames. */
    uint32_t moving = anim_store_moving_vertices(s);
    assert_true(moving > 0 && moving < nv / 2);
    size_t dense = (size_t)181 * nv * 12;
    assert_true(anim_store_bytes(s) < dense / 2);
    /* A non-finite frame is refused with the vertex named. */
    mt_diag_t d = {{0}};
    memcpy(want, m.positions, sizeof(float) * 3 * nv);
    want[3 * 5 + 1] = NAN;
    assert_int_equal(anim_store_push(s, want, model, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "vertex 5"));
    assert_int_equal(anim_store_frame_count(s), 181);
    free(want);
    free(got);
    anim_store_destroy(&s);
    assert_null(s);
    anim_store_destroy(&s);
    mesh_free(&m);
}

/* ---------------------------------------------------------------------------
 * Reduction */

static void test_export_reduce_linear_motion_gives_two_keys(void **state)
{
    (void)state;
    mesh_t m = capsule(20, 16);
    anim_store_t *s = record(&m, motion_linear, 61);
    double tol = anim_default_tolerance(s);
    assert_true(tol > 0.0);
    anim_keys_t k;
    assert_int_equal(anim_reduce_poses(s, tol, &k, NULL, NULL), 0);
    assert_int_equal(k.count, 2);
    assert_int_equal(k.frame[0], 0);
    assert_int_equal(k.frame[1], 60);
    assert_true(k.max_error <= tol);
    anim_keys_free(&k);
    assert_int_equal(anim_reduce_transform(s, tol, &k, NULL, NULL), 0);
    assert_int_equal(k.count, 2);
    anim_keys_free(&k);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static void test_export_reduce_sine_within_tolerance(void **state)
{
    (void)state;
    mesh_t m = capsule(20, 16);
    const uint32_t n = 481; /* two periods */
    anim_store_t *s = record(&m, motion_sine, n);
    double tol = anim_default_tolerance(s);
    anim_keys_t k;
    assert_int_equal(anim_reduce_poses(s, tol, &k, NULL, NULL), 0);
    assert_true(k.count >= 8);      /* a sine is not a line */
    assert_true(k.count < n / 8);   /* but far fewer keys than frames */
    assert_int_equal(k.frame[0], 0);
    assert_int_equal(k.frame[k.count - 1], n - 1);
    double err = keys_error(s, &k);
    assert_true(err <= tol);
    assert_true(k.max_error <= tol * (1.0 + 1e-6));
    print_message("sine: %u frames -> %u keys, max error %.3g (tolerance %.3g)\n", n, k.count, err, tol);
    /* A looser tolerance needs fewer keys. */
    anim_keys_t k2;
    assert_int_equal(anim_reduce_poses(s, 10.0 * tol, &k2, NULL, NULL), 0);
    assert_true(k2.count < k.count);
    assert_true(keys_error(s, &k2) <= 10.0 * tol);
    anim_keys_free(&k2);
    anim_keys_free(&k);
    /* Bad tolerances are caller errors. */
    assert_int_equal(anim_reduce_poses(s, -1.0, &k, NULL, NULL), MT_ERR_INVALID);
    assert_int_equal(anim_reduce_poses(s, NAN, &k, NULL, NULL), MT_ERR_INVALID);
    anim_store_destroy(&s);
    mesh_free(&m);
}

/* Sine with holds: frames 0..19 rest, 20..79 sine, 80..119 a hold of frame
 * 79's pose, 120..159 sine again. */
static void motion_sine_holds(const mesh_t *m, uint32_t f, float *pos, float model[16])
{
    uint32_t g = f < 20 ? 0 : f < 80 ? f : f < 120 ? 79 : f;
    motion_sine(m, g, pos, model);
}

static void test_export_reduce_tolerance_zero_keeps_every_distinct_frame(void **state)
{
    (void)state;
    mesh_t m = capsule(20, 16);
    const uint32_t n = 160;
    anim_store_t *s = record(&m, motion_sine_holds, n);
    anim_keys_t k;
    assert_int_equal(anim_reduce_poses(s, 0.0, &k, NULL, NULL), 0);
    /* Every frame that is not inside a hold is a key; the frames strictly
     * inside a hold are given exactly by its two ends. */
    uint32_t expect = 0;
    for (uint32_t f = 0; f < n; f++) {
        bool inside_hold = f > 0 && f + 1 < n && anim_store_pose_id(s, f - 1) == anim_store_pose_id(s, f) &&
                           anim_store_pose_id(s, f + 1) == anim_store_pose_id(s, f);
        expect += !inside_hold;
    }
    assert_int_equal(k.count, expect);
    assert_int_equal(expect, n - 18 - 39); /* inside the rest hold 0..19 and the hold 79..119 */
    assert_true(keys_error(s, &k) == 0.0);
    anim_keys_free(&k);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static void test_export_reduce_transform_slerp_and_tolerance(void **state)
{
    (void)state;
    mesh_t m = capsule(20, 16);
    anim_store_t *s = record(&m, motion_two_parts, 181);
    double tol = anim_default_tolerance(s);
    anim_keys_t k;
    assert_int_equal(anim_reduce_transform(s, tol, &k, NULL, NULL), 0);
    assert_true(k.count > 2 && k.count < 60);
    assert_true(k.max_error <= tol);
    anim_keys_free(&k);
    /* Tolerance 0 on a changing rotation keeps every frame. */
    assert_int_equal(anim_reduce_transform(s, 0.0, &k, NULL, NULL), 0);
    assert_int_equal(k.count, 181);
    anim_keys_free(&k);
    /* TRS round trip, a mirror included. */
    float mat[16], *scratch = malloc(sizeof(float) * 3 * m.vertex_count);
    assert_non_null(scratch);
    motion_two_parts(&m, 100, scratch, mat);
    free(scratch);
    for (int mirror = 0; mirror < 2; mirror++) {
        if (mirror)
            for (int i = 0; i < 12; i++)
                mat[i] = -mat[i];
        anim_trs_t t;
        double back[16];
        anim_trs_from_matrix(mat, &t);
        anim_trs_to_matrix(&t, back);
        for (int i = 0; i < 16; i++)
            assert_true(fabs(back[i] - mat[i]) < 1e-6);
        assert_true(mirror ? t.s < 0.0f : t.s > 0.0f);
    }
    anim_store_destroy(&s);
    mesh_free(&m);
}

/* ---------------------------------------------------------------------------
 * The .glb */

typedef struct progress_log {
    double last;
    int calls;
    bool monotone;
} progress_log_t;

static void on_progress(void *user, double f)
{
    progress_log_t *p = user;
    if (f < p->last || f < 0.0 || f > 1.0)
        p->monotone = false;
    p->last = f;
    p->calls++;
}

static int export_store(const mesh_t *m, const anim_store_t *s, double tol, const char *path,
                        anim_export_stats_t *st, progress_log_t *pl)
{
    anim_export_desc_t desc = {.rest = m->positions, .vertex_count = m->vertex_count, .faces = m->faces,
                               .face_count = m->face_count, .frames = s, .tolerance = tol,
                               .progress = pl ? on_progress : NULL, .progress_user = pl};
    mt_diag_t d = {{0}};
    int err = anim_export_glb(path, &desc, st, &d);
    if (err)
        print_message("export: %s\n", d.msg);
    return err;
}

static void mat_apply(const double m[16], const double p[3], double out[3])
{
    for (int r = 0; r < 3; r++)
        out[r] = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r];
}

/* Samples the loaded animation at every recorded frame: positions from the
 * weights (rest + Σ w·D) and the node TRS, against the store. Returns the
 * worst model-space vertex error; *world_err the worst world error divided
 * by the recorded scale. */
static double sample_error(const exp_gltf_t *g, const anim_store_t *s, double *world_err)
{
    uint32_t nv = g->vertex_count, nt = g->target_count, n = anim_store_frame_count(s);
    float *p = malloc(sizeof(float) * 3 * nv);
    double *w = malloc(sizeof(double) * (nt ? nt : 1));
    assert_true(p && w);
    double worst = 0.0, wworst = 0.0;
    for (uint32_t f = 0; f < n; f++) {
        double t = f / FPS;
        for (uint32_t i = 0; i < nt; i++)
            w[i] = 0.0;
        if (nt)
            exp_sampler_eval(&g->sampler[EXP_PATH_WEIGHTS], 0, t, w);
        double tr[3], rot[4], sc[3];
        exp_sampler_eval(&g->sampler[EXP_PATH_TRANSLATION], 0, t, tr);
        exp_sampler_eval(&g->sampler[EXP_PATH_ROTATION], 1, t, rot);
        exp_sampler_eval(&g->sampler[EXP_PATH_SCALE], 0, t, sc);
        anim_trs_t trs = {.t = {(float)tr[0], (float)tr[1], (float)tr[2]},
                          .r = {(float)rot[0], (float)rot[1], (float)rot[2], (float)rot[3]},
                          .s = (float)sc[0]};
        assert_true(fabs(sc[0] - sc[1]) < 1e-6 && fabs(sc[0] - sc[2]) < 1e-6);
        double M[16], R[16];
        anim_trs_to_matrix(&trs, M);
        const float *rm = anim_store_model(s, f);
        for (int i = 0; i < 16; i++)
            R[i] = rm[i];
        anim_store_positions(s, f, p);
        for (uint32_t v = 0; v < nv; v++) {
            double q[3], e2 = 0.0;
            for (int c = 0; c < 3; c++) {
                double x = g->rest[3 * v + c];
                for (uint32_t i = 0; i < nt; i++)
                    x += w[i] * g->targets[((size_t)i * nv + v) * 3 + c];
                q[c] = x;
                double e = x - p[3 * v + c];
                e2 += e * e;
            }
            worst = fmax(worst, sqrt(e2));
            double rec[3] = {p[3 * v], p[3 * v + 1], p[3 * v + 2]}, a[3], b[3];
            mat_apply(M, q, a);
            mat_apply(R, rec, b);
            double d2 = 0.0;
            for (int c = 0; c < 3; c++)
                d2 += (a[c] - b[c]) * (a[c] - b[c]);
            wworst = fmax(wworst, sqrt(d2) / fabs(sc[0]));
        }
    }
    free(p);
    free(w);
    *world_err = wworst;
    return worst;
}

static const char *tmp_path(const char *name)
{
    static char buf[4300];
    snprintf(buf, sizeof buf, "%s/%s", mt_test_tmpdir(), name);
    return buf;
}

static void test_export_glb_reloads_with_tinygltf_and_replays_frames(void **state)
{
    (void)state;
    mesh_t m = capsule(40, 30);
    const uint32_t n = 181;
    anim_store_t *s = record(&m, motion_two_parts, n);
    char path[4300];
    snprintf(path, sizeof path, "%s", tmp_path("two_parts.glb"));
    anim_export_stats_t st;
    progress_log_t pl = {.monotone = true};
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path, &st, &pl), 0);
    double tol = st.tolerance;
    assert_true(fabs(tol - anim_default_tolerance(s)) < 1e-12);
    assert_true(pl.monotone && pl.calls > 2 && pl.last == 1.0);
    assert_int_equal(st.frames, n);
    assert_int_equal(st.vertices, m.vertex_count);
    assert_true(st.keys > 2 && st.keys < n / 3);
    assert_true(st.targets >= 1 && st.targets <= st.keys);
    assert_int_equal(st.moving_vertices, anim_store_moving_vertices(s));
    assert_true(st.max_error <= tol * (1.0 + 1e-6));
    assert_true(st.dense_bytes > st.bytes);
    struct stat sb;
    assert_int_equal(stat(path, &sb), 0);
    assert_int_equal((uint64_t)sb.st_size, st.bytes);

    exp_gltf_t g;
    char err[512];
    int rc = exp_gltf_read(path, &g, err, sizeof err);
    if (rc)
        fail_msg("%s", err);
    assert_string_equal(g.generator, "morphtable");
    assert_int_equal(g.vertex_count, m.vertex_count);
    assert_int_equal(g.triangle_count, m.face_count);
    assert_memory_equal(g.rest, m.positions, sizeof(float) * 3 * m.vertex_count);
    assert_memory_equal(g.indices, m.faces, sizeof(uint32_t) * 3 * m.face_count);
    assert_non_null(g.normals);
    assert_int_equal(g.target_count, st.targets);
    assert_int_equal(g.target_name_count, st.targets);
    assert_int_equal(g.animation_count, 1);
    /* Weights: one key per kept pose, one-hot rows, LINEAR. */
    const exp_sampler_t *ws = &g.sampler[EXP_PATH_WEIGHTS];
    assert_true(ws->present);
    assert_string_equal(ws->interpolation, "LINEAR");
    assert_int_equal(ws->count, st.keys);
    assert_int_equal(ws->comps, st.targets);
    /* Sparse targets: no bufferView, and each holds exactly the vertices that
     * moved in its key pose. */
    bool seen[4096] = {0};
    for (uint32_t k = 0; k < ws->count; k++) {
        uint32_t frame = (uint32_t)lrint(ws->times[k] * FPS);
        anim_pose_t p = anim_store_pose(s, anim_store_pose_id(s, frame));
        int hot = -1, ones = 0;
        for (uint32_t t = 0; t < ws->comps; t++) {
            float v = ws->values[(size_t)k * ws->comps + t];
            assert_true(v == 0.0f || v == 1.0f);
            if (v == 1.0f)
                hot = (int)t, ones++;
        }
        if (p.count == 0) {
            assert_int_equal(ones, 0); /* the rest pose: all weights zero */
            continue;
        }
        assert_int_equal(ones, 1);
        assert_int_equal(g.sparse_count[hot], p.count);
        assert_int_equal(g.sparse_has_view[hot], 0);
        seen[hot] = true;
    }
    for (uint32_t t = 0; t < g.target_count; t++)
        assert_true(seen[t]);
    /* Frame 0 and the last frame are at rest: the recording starts and ends there. */
    for (uint32_t t = 0; t < ws->comps; t++) {
        assert_true(ws->values[t] == 0.0f);
        assert_true(ws->values[(size_t)(ws->count - 1) * ws->comps + t] == 0.0f);
    }
    assert_true(g.sampler[EXP_PATH_TRANSLATION].present && g.sampler[EXP_PATH_ROTATION].present &&
                g.sampler[EXP_PATH_SCALE].present);
    assert_int_equal(g.sampler[EXP_PATH_ROTATION].count, st.transform_keys);
    assert_true(st.transform_keys > 2 && st.transform_keys < n / 2);
    /* Sampling the animation gives back every recorded frame. Slack: float
     * key times and float displacements, ~1e-6 of the tolerance's size. */
    double werr, perr = sample_error(&g, s, &werr);
    print_message("two parts: %u frames -> %u keys (%u targets, %u transform keys); pose error %.3g, "
                  "world error %.3g (tolerance %.3g); %llu bytes (dense %llu)\n",
                  n, st.keys, st.targets, st.transform_keys, perr, werr, tol, (unsigned long long)st.bytes,
                  (unsigned long long)st.dense_bytes);
    assert_true(perr <= tol * 1.001);
    assert_true(werr <= 2.0 * tol * 1.001); /* pose error + transform error */
    exp_gltf_free(&g);

    /* Deterministic: the same recording gives the same bytes. */
    char path2[4300];
    snprintf(path2, sizeof path2, "%s", tmp_path("again.glb"));
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path2, NULL, NULL), 0);
    size_t l1, l2;
    char *b1 = mt_test_read_file(path, &l1), *b2 = mt_test_read_file(path2, &l2);
    assert_true(b1 && b2 && l1 == l2);
    assert_memory_equal(b1, b2, l1);
    free(b1);
    free(b2);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static uint32_t rd32(const unsigned char *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }

static void test_export_glb_container_is_aligned_and_padded(void **state)
{
    (void)state;
    mesh_t m = capsule(11, 7); /* odd counts: unaligned index and sparse sizes */
    anim_store_t *s = record(&m, motion_sine, 61);
    const char *path = tmp_path("layout.glb");
    anim_export_stats_t st;
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path, &st, NULL), 0);
    size_t len;
    unsigned char *b = (unsigned char *)mt_test_read_file(path, &len);
    assert_non_null(b);
    assert_true(len >= 28 && len % 4 == 0);
    assert_memory_equal(b, "glTF", 4);
    assert_int_equal(rd32(b + 4), 2);
    assert_int_equal(rd32(b + 8), len);
    uint32_t jl = rd32(b + 12);
    assert_int_equal(jl % 4, 0);
    assert_memory_equal(b + 16, "JSON", 4);
    const char *json = (const char *)b + 20;
    /* Padded with spaces after the closing brace. */
    uint32_t end = jl;
    while (end > 0 && json[end - 1] == ' ')
        end--;
    assert_true(end > 0 && json[end - 1] == '}');
    assert_true(jl - end < 4);
    size_t bin = 20 + jl;
    uint32_t bl = rd32(b + bin);
    assert_int_equal(bl % 4, 0);
    assert_memory_equal(b + bin + 4, "BIN\0", 4);
    assert_int_equal(bin + 8 + bl, len);
    char *js = strndup(json, end);
    assert_non_null(strstr(js, "\"generator\":\"morphtable\""));
    assert_non_null(strstr(js, "\"targetNames\":["));
    assert_non_null(strstr(js, "\"sparse\":{"));
    assert_non_null(strstr(js, "\"path\":\"weights\""));
    assert_non_null(strstr(js, "\"interpolation\":\"LINEAR\""));
    char want[64];
    snprintf(want, sizeof want, "\"byteLength\":%u}]", bl);
    assert_non_null(strstr(js, want)); /* buffers[0].byteLength = the BIN chunk */
    /* 11 × 7 + 2 = 79 vertices: 16-bit indices. */
    assert_non_null(strstr(js, "\"componentType\":5123"));
    free(js);
    free(b);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static void test_export_glb_rest_only_recording_has_no_targets(void **state)
{
    (void)state;
    mesh_t m = capsule(10, 8);
    anim_store_t *s = record(&m, motion_rest, 30);
    const char *path = tmp_path("rest.glb");
    anim_export_stats_t st;
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path, &st, NULL), 0);
    assert_int_equal(st.keys, 2);
    assert_int_equal(st.targets, 0);
    assert_int_equal(st.moving_vertices, 0);
    assert_int_equal(st.bytes, st.dense_bytes);
    exp_gltf_t g;
    char err[512];
    assert_int_equal(exp_gltf_read(path, &g, err, sizeof err), 0);
    assert_int_equal(g.target_count, 0);
    assert_false(g.sampler[EXP_PATH_WEIGHTS].present);
    assert_true(g.sampler[EXP_PATH_ROTATION].present);
    exp_gltf_free(&g);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static void test_export_glb_failures_leave_no_file(void **state)
{
    (void)state;
    mesh_t m = capsule(10, 8);
    anim_store_t *s = record(&m, motion_sine, 20);
    char dir[4096], path[4300];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    /* A missing folder. */
    snprintf(path, sizeof path, "%s/no/such/dir/x.glb", dir);
    assert_int_equal(export_store(&m, s, 0.01, path, NULL, NULL), MT_ERR_NOENT);
    /* Caller mistakes name the field; an existing file is left alone. */
    snprintf(path, sizeof path, "%s/keep.glb", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("old", f);
    fclose(f);
    m.faces[4] = m.vertex_count + 3;
    anim_export_desc_t desc = {.rest = m.positions, .vertex_count = m.vertex_count, .faces = m.faces,
                               .face_count = m.face_count, .frames = s, .tolerance = -1};
    mt_diag_t d = {{0}};
    assert_int_equal(anim_export_glb(path, &desc, NULL, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "faces[4]"));
    m.faces[4] = 0;
    desc.vertex_count--;
    assert_int_equal(anim_export_glb(path, &desc, NULL, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "vertex_count"));
    desc.vertex_count++;
    desc.fps = -5;
    assert_int_equal(anim_export_glb(path, &desc, NULL, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "fps"));
    size_t len;
    char *old = mt_test_read_file(path, &len);
    assert_non_null(old);
    assert_string_equal(old, "old");
    free(old);
    /* No temporary file left behind either. */
    char cmd[4400];
    snprintf(cmd, sizeof cmd, "test -z \"$(ls -A '%s' | grep -v '^keep.glb$')\"", dir);
    assert_int_equal(system(cmd), 0);
    anim_store_destroy(&s);
    mesh_free(&m);
}

/* ---------------------------------------------------------------------------
 * Khronos glTF Validator (npm gltf-validator), when installed */

static const char *validator_dir(void) { return mt_test_tools_dir(); }

static bool have_validator(void)
{
    char p[4300];
    snprintf(p, sizeof p, "%s/node_modules/gltf-validator/package.json", validator_dir());
    struct stat st;
    if (system("command -v node >/dev/null 2>&1") != 0) {
        fprintf(stderr, "SKIP: node is not installed: the Khronos glTF Validator test is skipped\n");
        return false;
    }
    if (stat(p, &st) != 0) {
        fprintf(stderr, "SKIP: the glTF validator is not installed in %s (scripts/install-test-tools.sh "
                        "installs it; it needs npm): the validator test is skipped\n", validator_dir());
        return false;
    }
    return true;
}

/* Runs the validator on `path`: returns its exit status (0: no errors) and
 * prints its report. */
static int validate(const char *path)
{
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char cmd[9000], out[4300];
    snprintf(out, sizeof out, "%s.validator.json", path);
    snprintf(cmd, sizeof cmd, "MORPHTABLE_GLTF_VALIDATOR_DIR='%s' node '%s/scripts/gltf_validate.js' '%s' > '%s'",
             validator_dir(), root ? root : ".", path, out);
    int s = system(cmd);
    size_t len;
    char *rep = mt_test_read_file(out, &len);
    print_message("validator: %s", rep ? rep : "(no report)\n");
    if (rep && !strstr(rep, "\"warnings\":0,"))
        print_message("validator: the report above lists warnings\n");
    free(rep);
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

static void test_export_glb_passes_khronos_validator(void **state)
{
    (void)state;
    if (!have_validator())
        skip();
    mesh_t m = capsule(40, 30);
    anim_store_t *s = record(&m, motion_two_parts, 181);
    const char *path = tmp_path("validate.glb");
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path, NULL, NULL), 0);
    assert_int_equal(validate(path), 0);
    anim_store_destroy(&s);
    /* No targets at all. */
    s = record(&m, motion_rest, 10);
    path = tmp_path("rest.glb");
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path, NULL, NULL), 0);
    assert_int_equal(validate(path), 0);
    anim_store_destroy(&s);
    mesh_free(&m);
    /* 32-bit indices (over 65,535 vertices), tolerance 0 (a key every frame). */
    m = capsule(300, 220);
    s = record(&m, motion_two_parts, 40);
    path = tmp_path("big.glb");
    anim_export_stats_t st;
    assert_int_equal(export_store(&m, s, 0.0, path, &st, NULL), 0);
    assert_int_equal(st.transform_keys, 40);
    assert_int_equal(validate(path), 0);
    anim_store_destroy(&s);
    mesh_free(&m);
}

/* ---------------------------------------------------------------------------
 * `morphtable export` through the binary */

static const char *src_root(void)
{
    const char *r = getenv("MORPHTABLE_SOURCE_ROOT");
    return r ? r : ".";
}

/* Runs `morphtable export ARGS` in a fresh temp dir (cwd), stdout/stderr captured. */
static mt_test_run_t run_export(const char *args)
{
    char a[9000];
    snprintf(a, sizeof a, "export %s", args);
    return mt_test_run(a);
}

/* No .glb, and no temporary file, in the run's folder. */
static void assert_no_glb(const mt_test_run_t *r)
{
    char cmd[4300];
    snprintf(cmd, sizeof cmd, "test -z \"$(ls -A '%s' | grep -v -e '^out.txt$' -e '^err.txt$')\"", r->dir);
    assert_int_equal(system(cmd), 0);
}

static void test_export_cli_usage_errors(void **state)
{
    (void)state;
    const char *cases[] = {
        "",
        "rec.replay --out x.glb",
        "rec.replay --model m.obj",
        "rec.replay --model m.obj --out x.glb --tolerance abc",
        "rec.replay --model m.obj --out x.glb --tolerance -1",
        "rec.replay --model m.obj --out x.glb --frobnicate",
        "a.replay b.replay --model m.obj --out x.glb",
        "rec.replay --model",
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        mt_test_run_t r = run_export(cases[i]);
        if (r.status != 2 || mt_test_count_lines(r.err) != 1)
            fail_msg("'export %s': status %d, stderr '%s'", cases[i], r.status, r.err);
        assert_no_glb(&r);
        mt_test_run_free(&r);
    }
    mt_test_run_t r = run_export("--help");
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "--tolerance"));
    mt_test_run_free(&r);
}

static void test_export_cli_bad_recording_names_the_line(void **state)
{
    (void)state;
    struct {
        const char *file;
        const char *line;
    } cases[] = {
        {"export_truncated.replay", "line 6"}, /* cut off in the middle of a move */
        {"export_invalid.replay", "line 5"},   /* a position outside [0,1] */
        {"export_no_header.replay", "line 1"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[4400];
        snprintf(args, sizeof args, "'%s/tests/data/%s' --model '%s/assets/spot.obj' --out out.glb", src_root(),
                 cases[i].file, src_root());
        mt_test_run_t r = run_export(args);
        if (r.status != 1 || mt_test_count_lines(r.err) != 1 || !strstr(r.err, cases[i].line) || !strstr(r.err, cases[i].file))
            fail_msg("%s: status %d, stderr '%s' (want '%s')", cases[i].file, r.status, r.err, cases[i].line);
        assert_no_glb(&r);
        mt_test_run_free(&r);
    }
    mt_test_run_t r = run_export("no-such.replay --model m.obj --out out.glb");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "no-such.replay"));
    assert_no_glb(&r);
    mt_test_run_free(&r);
}

static void test_export_cli_missing_model(void **state)
{
    (void)state;
    char args[4400];
    snprintf(args, sizeof args, "'%s/tests/data/export_drag.replay' --model no-such-model.obj --out out.glb", src_root());
    mt_test_run_t r = run_export(args);
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "no-such-model.obj"));
    assert_no_glb(&r);
    mt_test_run_free(&r);
    /* An output folder that does not exist: refused before the replay. */
    snprintf(args, sizeof args, "'%s/tests/data/export_drag.replay' --model '%s/assets/spot.obj' --out nodir/out.glb",
             src_root(), src_root());
    r = run_export(args);
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "nodir"));
    assert_no_glb(&r);
    mt_test_run_free(&r);
}

static double json_number(const char *json, const char *key)
{
    char k[64];
    snprintf(k, sizeof k, "\"%s\":", key);
    const char *p = strstr(json, k);
    if (!p)
        fail_msg("no %s in %s", key, json);
    return strtod(p + strlen(k), NULL);
}

/* A drag on Spot, the finger still down at the end: the .glb's last frame
 * must put the grabbed vertex where the app's report has it. */
static void test_export_cli_spot_end_to_end(void **state)
{
    (void)state;
    char args[4400];
    snprintf(args, sizeof args, "'%s/tests/data/export_drag.replay' --model '%s/assets/spot.obj' --out spot.glb --json",
             src_root(), src_root());
    mt_test_run_t r = run_export(args);
    if (r.status != 0)
        fail_msg("export: status %d, stderr '%s'", r.status, r.err);
    print_message("export: %s", r.out);
    assert_int_equal(mt_test_count_lines(r.out), 1);
    const char *keys[] = {"frames", "keys", "targets", "moving_vertices", "vertices", "bytes", "dense_bytes",
                          "max_error", "tolerance", "seconds"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        (void)json_number(r.out, keys[i]);
    uint32_t frames = (uint32_t)json_number(r.out, "frames");
    uint32_t targets = (uint32_t)json_number(r.out, "targets");
    double tol = json_number(r.out, "tolerance");
    assert_int_equal((uint32_t)json_number(r.out, "vertices"), 829);
    assert_int_equal(frames, 61); /* the script's last line is at 1000 ms: frames 0..60 */
    assert_true(targets >= 1);
    assert_true(json_number(r.out, "moving_vertices") >= 1 && json_number(r.out, "moving_vertices") < 829);
    assert_true(json_number(r.out, "keys") < frames);
    assert_true(json_number(r.out, "max_error") <= tol * (1.0 + 1e-6));
    assert_true(json_number(r.out, "dense_bytes") > json_number(r.out, "bytes"));

    char glb[4300];
    snprintf(glb, sizeof glb, "%s/spot.glb", r.dir);
    exp_gltf_t g;
    char err[512];
    if (exp_gltf_read(glb, &g, err, sizeof err))
        fail_msg("%s", err);
    assert_int_equal(g.vertex_count, 829);
    assert_int_equal(g.target_count, targets);
    for (uint32_t t = 0; t < g.target_count; t++) {
        assert_true(g.sparse_count[t] >= 1 && g.sparse_count[t] < 829);
        assert_int_equal(g.sparse_has_view[t], 0);
    }

    /* The same script through the plain replay: its report has the grabbed
     * vertex and where it is at the end. */
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' '%s/assets/spot.obj' --headless --replay '%s/tests/data/export_drag.replay' "
             "--report r.json >/dev/null 2>&1", r.dir, mt_test_bin(), src_root(), src_root());
    assert_int_equal(system(cmd), 0);
    char rp[4300];
    size_t len;
    snprintf(rp, sizeof rp, "%s/r.json", r.dir);
    char *rep = mt_test_read_file(rp, &len);
    assert_non_null(rep);
    uint32_t vtx = (uint32_t)json_number(rep, "vertex");
    const char *pos = strstr(rep, "\"position\":[");
    assert_non_null(pos);
    double want[3];
    char *e;
    want[0] = strtod(pos + 12, &e);
    want[1] = strtod(e + 1, &e);
    want[2] = strtod(e + 1, &e);
    free(rep);
    assert_true(vtx < 829);
    double w[64] = {0};
    assert_true(g.target_count <= 64);
    exp_sampler_eval(&g.sampler[EXP_PATH_WEIGHTS], 0, (frames - 1) / FPS, w);
    double e2 = 0.0;
    for (int c = 0; c < 3; c++) {
        double x = g.rest[3 * vtx + c];
        for (uint32_t t = 0; t < g.target_count; t++)
            x += w[t] * g.targets[((size_t)t * 829 + vtx) * 3 + c];
        e2 += (x - want[c]) * (x - want[c]);
    }
    print_message("grabbed vertex %u: exported end position off by %.3g (tolerance %.3g)\n", vtx, sqrt(e2), tol);
    assert_true(sqrt(e2) <= tol * 1.001);
    double rd = 0.0;
    for (int c = 0; c < 3; c++)
        rd += (want[c] - g.rest[3 * vtx + c]) * (want[c] - g.rest[3 * vtx + c]);
    assert_true(sqrt(rd) > 10.0 * tol); /* it did move */
    exp_gltf_free(&g);

    if (have_validator())
        assert_int_equal(validate(glb), 0);
    mt_test_run_free(&r);
}

/* Export as authored through the binary (issue 15): a textured glTF dragged
 * and exported keeps, corner by corner, its positions and texture
 * coordinates, its material and the image's own bytes. */
static void test_export_cli_textured_model_keeps_its_look(void **state)
{
    (void)state;
    char model[4300], args[8800];
    snprintf(model, sizeof model, "%s/tests/data/checker_box.gltf", src_root());
    snprintf(args, sizeof args, "'%s/tests/data/export_drag.replay' --model '%s' --out box.glb --json", src_root(),
             model);
    mt_test_run_t r = run_export(args);
    if (r.status != 0)
        fail_msg("export: status %d, stderr '%s'", r.status, r.err);
    mesh_t m;
    mt_diag_t d = {{0}};
    if (mesh_load(model, &m, &d))
        fail_msg("%s", d.msg);
    assert_non_null(m.look.uv);
    char glb[4300], err[512];
    snprintf(glb, sizeof glb, "%s/box.glb", r.dir);
    exp_gltf_t g;
    if (exp_gltf_read(glb, &g, err, sizeof err))
        fail_msg("%s", err);
    assert_non_null(g.uv);
    assert_int_equal(g.primitive_count, 1);
    assert_int_equal(g.triangle_count, m.face_count);
    for (uint32_t t = 0; t < g.triangle_count; t++)
        for (uint32_t c = 0; c < 3; c++) {
            uint32_t e = g.indices[3 * t + c], k = 3 * t + c;
            assert_memory_equal(g.rest + 3 * e, m.positions + 3 * m.faces[k], sizeof(float) * 3);
            assert_memory_equal(g.uv + 2 * e, m.look.uv + 2 * m.look.face_uv[k], sizeof(float) * 2);
        }
    assert_int_equal(g.material_count, 1);
    assert_int_equal(g.materials[0].image, 0);
    assert_int_equal(g.image_count, 1);
    assert_int_equal(g.images[0].size, m.look.images[0].encoded_size);
    assert_memory_equal(g.images[0].data, m.look.images[0].encoded, g.images[0].size);
    assert_true(g.target_count >= 1); /* the drag moved the box */
    exp_gltf_free(&g);
    mesh_free(&m);
    if (have_validator())
        assert_int_equal(validate(glb), 0);
    mt_test_run_free(&r);
}

/* Blender's glTF importer (Debian's blender; skipped when absent). */
static void test_export_blender_imports_shape_keys(void **state)
{
    (void)state;
    if (system("command -v blender >/dev/null 2>&1") != 0) {
        fprintf(stderr, "SKIP: blender is not installed: the Blender import test is skipped\n");
        skip();
    }
    mesh_t m = capsule(40, 30);
    anim_store_t *s = record(&m, motion_two_parts, 181);
    char path[4300];
    snprintf(path, sizeof path, "%s", tmp_path("blender.glb"));
    anim_export_stats_t st;
    assert_int_equal(export_store(&m, s, ANIM_TOLERANCE_DEFAULT, path, &st, NULL), 0);
    char cmd[9000], log[4400];
    snprintf(log, sizeof log, "%s.blender.log", path);
    /* Shape keys = the targets + Blender's Basis. */
    snprintf(cmd, sizeof cmd,
             "blender -b --factory-startup --python-exit-code 3 --python '%s/tests/blender_import.py' -- '%s' %u %u "
             "> '%s' 2>&1", src_root(), path, st.targets + 1, m.vertex_count, log);
    int rc = system(cmd);
    size_t len;
    char *out = mt_test_read_file(log, &len);
    const char *res = out ? strstr(out, "blender_import:") : NULL;
    print_message("%s\n", res ? res : "(no result line)");
    if (!WIFEXITED(rc) || WEXITSTATUS(rc) != 0)
        fail_msg("blender exited with %d; log %s", WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, log);
    assert_non_null(res);
    assert_non_null(strstr(res, "ok"));
    free(out);
    anim_store_destroy(&s);
    mesh_free(&m);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest unit[] = {
        cmocka_unit_test(test_export_store_is_sparse_and_shares_holds),
        cmocka_unit_test(test_export_reduce_linear_motion_gives_two_keys),
        cmocka_unit_test(test_export_reduce_sine_within_tolerance),
        cmocka_unit_test(test_export_reduce_tolerance_zero_keeps_every_distinct_frame),
        cmocka_unit_test(test_export_reduce_transform_slerp_and_tolerance),
        cmocka_unit_test(test_export_glb_reloads_with_tinygltf_and_replays_frames),
        cmocka_unit_test(test_export_glb_container_is_aligned_and_padded),
        cmocka_unit_test(test_export_glb_rest_only_recording_has_no_targets),
        cmocka_unit_test(test_export_glb_failures_leave_no_file),
        cmocka_unit_test(test_export_glb_passes_khronos_validator),
    };
    /* --cli: through the built binary (it replays through the renderer). */
    const struct CMUnitTest cli[] = {
        cmocka_unit_test(test_export_cli_usage_errors),
        cmocka_unit_test(test_export_cli_bad_recording_names_the_line),
        cmocka_unit_test(test_export_cli_missing_model),
        cmocka_unit_test(test_export_cli_spot_end_to_end),
        cmocka_unit_test(test_export_cli_textured_model_keeps_its_look),
        cmocka_unit_test(test_export_blender_imports_shape_keys),
    };
    if (argc > 1 && !strcmp(argv[1], "--cli"))
        return cmocka_run_group_tests_name("export_cli", cli, NULL, NULL);
    return cmocka_run_group_tests_name("export", unit, NULL, NULL);
}
