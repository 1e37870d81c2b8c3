/* Record / Play / Export through the whole app (DESIGN §6): headless replays on lavapipe that record a
 * performance with the controls, play it back and compare every frame bit for bit with the take, replay the
 * saved file, layer, remove a layer, export, and do it all by touch alone. */
#include "helpers.h"

#include "anim/recording.h"
#include "app/app.h"
#include "stb_image.h"
#include "ui/ui.h"

#include <sys/stat.h>

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 640u
#define H 400u
#define MAX_FRAMES 4096

/* One frame as the app showed it: a hash of the positions (bit patterns),
 * the model matrix, and how far the mesh is from rest. */
typedef struct frame {
    uint64_t hash;
    float model[16];
    bool moved; /* positions or placement differ from rest */
} frame_t;

typedef struct run {
    frame_t frames[MAX_FRAMES];
    uint32_t count;
    float *rest;
    uint32_t nv;
    char *json; /* the report */
} run_t;

static bool identity(const float m[16])
{
    for (int i = 0; i < 16; i++)
        if (m[i] != ((i % 5) == 0 ? 1.0f : 0.0f))
            return false;
    return true;
}

static int on_frame(void *user, uint64_t frame, const float *pos, uint32_t nv, const float model[16])
{
    (void)frame;
    run_t *r = user;
    if (!r->rest) {
        r->rest = malloc(sizeof(float) * 3 * nv);
        memcpy(r->rest, pos, sizeof(float) * 3 * nv); /* the first frame is at rest in every script here */
        r->nv = nv;
    }
    if (r->count == MAX_FRAMES)
        return 0;
    frame_t *f = &r->frames[r->count++];
    f->hash = mt_test_hash(pos, sizeof(float) * 3 * nv, MT_TEST_HASH_SEED);
    memcpy(f->model, model, sizeof f->model);
    f->moved = memcmp(pos, r->rest, sizeof(float) * 3 * nv) != 0 || !identity(model);
    return 0;
}

static double num(const run_t *r, const char *key) { return strtod(mt_test_json_key(r->json, key), NULL); }

/* The string value of `key` (static buffer). */
static const char *str(const run_t *r, const char *key)
{
    static char buf[4200];
    const char *p = mt_test_json_key(r->json, key);
    assert_int_equal(*p, '"');
    const char *e = strchr(p + 1, '"');
    assert_non_null(e);
    snprintf(buf, sizeof buf, "%.*s", (int)(e - p - 1), p + 1);
    return buf;
}

/* The report's value of `key` as raw text up to the next key (for bit-exact comparisons). */
static char *raw(const run_t *r, const char *key)
{
    const char *p = mt_test_json_key(r->json, key);
    const char *e = strstr(p, ",\"");
    size_t n = e ? (size_t)(e - p) : strlen(p);
    char *s = malloc(n + 1);
    memcpy(s, p, n);
    s[n] = 0;
    return s;
}

static void run_free(run_t *r)
{
    free(r->rest);
    free(r->json);
    free(r);
}

/* Runs `script` (text) or the file `path` on the default model in `dir`
 * (captures and recordings go there). */
/* The solver run_app uses (NULL: the default). */
static const char *run_app_solver;

static run_t *run_app(const char *script, const char *path, const char *dir)
{
    char sp[4300], rp[4300];
    if (script) {
        snprintf(sp, sizeof sp, "%s/s.replay", dir);
        FILE *f = fopen(sp, "w");
        assert_non_null(f);
        fputs(script, f);
        fclose(f);
        path = sp;
    }
    snprintf(rp, sizeof rp, "%s/r.json", dir);
    run_t *r = calloc(1, sizeof *r);
    replay_script_t s;
    mt_diag_t d = {{0}};
    if (replay_read(path, &s, &d))
        fail_msg("%s", d.msg);
    app_options_t o = {.headless = true, .script = &s, .report_path = rp, .quiet = true, .capture_dir = dir,
                       .width = W, .height = H, .on_frame = on_frame, .hook_user = r, .solver = run_app_solver};
    assert_int_equal(app_run(&o), 0);
    replay_script_free(&s);
    size_t len;
    r->json = mt_test_read_file(rp, &len);
    assert_non_null(r->json);
    return r;
}

/* The first frame at or after `from` that shows anything but rest. */
static uint32_t first_moved(const run_t *r, uint32_t from)
{
    for (uint32_t i = from; i < r->count; i++)
        if (r->frames[i].moved)
            return i;
    fail_msg("nothing moves after frame %u", from);
    return 0;
}

static uint32_t first_rest(const run_t *r, uint32_t from)
{
    for (uint32_t i = from; i < r->count; i++)
        if (!r->frames[i].moved)
            return i;
    fail_msg("no rest frame after %u", from);
    return 0;
}

/* Frames a[i..i+n) and b[j..j+n) are the same bits. */
static void assert_same_frames(const run_t *a, uint32_t i, const run_t *b, uint32_t j, uint32_t n)
{
    assert_true(i + n <= a->count && j + n <= b->count);
    for (uint32_t k = 0; k < n; k++) {
        const frame_t *x = &a->frames[i + k], *y = &b->frames[j + k];
        if (x->hash != y->hash || memcmp(x->model, y->model, sizeof x->model))
            fail_msg("frame %u of the take (%u) and of the playback (%u) differ", k, i + k, j + k);
    }
}

/* Points on Spot at 640x400 (the replay camera): the head and a front leg,
 * two parts that do not touch (the salient method's automatic level and
 * k = 6: head, body, four legs). */
#define HEAD "0.58 0.27"
#define HEAD_1 "0.60 0.25"
#define HEAD_2 "0.63 0.21"
#define LEG "0.48 0.53"
#define LEG_1 "0.46 0.55"
#define LEG_2 "0.43 0.58"

/* Layer 1: an orbit (outside Animation mode, the global transform), then
 * Animation on (a recorded setting), a drag of the head, released and pinned. */
static const char take1[] = "morphtable-replay 1\n0 size 640 400\n0 ui pin on\n"
                            "200 ui record\n"
                            "400 down 0 0.30 0.40\n450 move 0 0.33 0.39\n500 move 0 0.36 0.38\n550 up 0\n"
                            "600 ui animation on\n"
                            "700 down 1 " HEAD "\n750 move 1 " HEAD_1 "\n900 move 1 " HEAD_2 "\n1000 up 1\n"
                            "1300 ui record\n";

static void test_record_playback_is_bit_identical(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    char script[4096];
    snprintf(script, sizeof script, "%s1400 ui reset\n1500 ui play\n2900 wait\n", take1);
    run_t *r = run_app(script, NULL, dir);
    assert_int_equal((int)num(r, "layers"), 1);
    assert_string_equal(str(r, "mode"), "idle"); /* played to the end */
    /* The take: from the first frame that moves to the stop (1300 ms = frame 78). */
    uint32_t a = first_moved(r, 0);
    uint32_t rest = first_rest(r, a);       /* the Reset at 1400 */
    uint32_t b = first_moved(r, rest);      /* the playback */
    assert_true(a > 13 && a < 40 && rest >= 78);
    /* Record and Play take effect at the next frame (the settle runs without
     * frames of the script's): the playback is the take shifted by exactly
     * (1500 - 200) ms = 78 frames. */
    assert_int_equal(b, a + 78);
    uint32_t n = 78 - a;
    assert_same_frames(r, a, r, b, n);
    /* It did something: the orbit turned the model, the drag moved the head. */
    assert_false(identity(r->frames[a + 5].model));
    assert_true(r->frames[a + n - 1].hash != r->frames[a].hash);
    assert_true(num(r, "max_displacement") > 0.02);
    assert_int_equal((int)num(r, "pinned_handles"), 1);
    /* The take (1.1 s) was autosaved once, a second in: the recording so far,
     * the finger lifted there. */
    char autosave[4300];
    snprintf(autosave, sizeof autosave, "%s/autosave.replay", dir);
    recording_t as;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_read(autosave, &as, &d), 0);
    assert_int_equal(as.layer_count, 1);
    assert_true(fabs(as.layers[0].end_ms - (RECORDING_LEAD_MS + 1000.0)) < 1e-6);
    assert_true(as.layers[0].count >= 9); /* orbit 4, animation, head 4 */
    recording_free(&as);
    /* The file is the take: replayed headless (--replay, a fresh app), it
     * gives the same frames and the same end state. */
    char path[4200];
    snprintf(path, sizeof path, "%s", str(r, "path"));
    assert_non_null(strstr(path, "/recording-"));
    char d2[4200];
    snprintf(d2, sizeof d2, "%s/again", dir);
    assert_int_equal(mkdir(d2, 0777), 0);
    run_t *f = run_app(NULL, path, d2);
    /* The fresh app starts the performance at the lead-in (500 ms = frame 30);
     * the take began at frame 13. */
    uint32_t c = first_moved(f, 0);
    assert_int_equal(c, a + 30 - 13);
    assert_same_frames(r, a, f, c, n);
    char *m1 = raw(r, "model_matrix"), *m2 = raw(f, "model_matrix");
    char *v1 = raw(r, "volume"), *v2 = raw(f, "volume");
    assert_string_equal(m1, m2);
    assert_string_equal(v1, v2);
    assert_true(num(r, "max_displacement") == num(f, "max_displacement"));
    assert_true(r->frames[r->count - 1].hash == f->frames[f->count - 1].hash);
    free(m1);
    free(m2);
    free(v1);
    free(v2);
    run_free(f);
    run_free(r);
}

/* Record waits until the job thread is idle (the parts the Reset let go are
 * prebound again) before the take begins, as a fresh replay of the file is
 * after its lead-in: a grab in the take's very first frame binds the same way
 * in both. */
static void test_record_starts_when_the_parts_are_ready(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    /* The head and a leg are pinned, then the parts change to k = 7 (from
     * the automatic level's 6: an ear comes off the head) and
     * Record's Reset lets the handles go: the job thread prebinds the new
     * parts, one a frame. The take starts at frame 37 (616.7 ms) at the
     * earliest and grabs and drags both at once. */
    run_t *r = run_app("morphtable-replay 1\n0 size 640 400\n0 ui animation on\n0 ui pin on\n"
                       "300 down 0 " HEAD "\n300 down 2 " LEG "\n350 move 0 " HEAD_1 "\n350 move 2 " LEG_1
                       "\n400 up 0\n400 up 2\n"
                       "600 ui parts 7\n600 ui record\n"
                       "616 down 1 " HEAD "\n616 down 3 " LEG "\n616 move 1 " HEAD_1 "\n616 move 3 " LEG_1
                       "\n800 move 1 " HEAD_2 "\n900 up 1\n900 up 3\n"
                       "1000 ui record\n",
                       NULL, dir);
    assert_int_equal((int)num(r, "layers"), 1);
    char d2[4200];
    snprintf(d2, sizeof d2, "%s/again", dir);
    assert_int_equal(mkdir(d2, 0777), 0);
    run_t *f = run_app(NULL, str(r, "path"), d2);
    /* Pass frame 0: frame 37 of the take, frame 30 of the file's replay. */
    assert_false(r->frames[36].moved); /* the Reset */
    assert_true(r->frames[37].moved);  /* grabbed and moved at once */
    assert_same_frames(r, 37, f, 30, 60 - 37);
    run_free(f);
    run_free(r);
}

static void test_record_second_layer_and_remove(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    /* Layer 1 pulls the head; layer 2, recorded while layer 1 plays from the
     * start, pulls a leg. */
    const char *layers = "morphtable-replay 1\n0 size 640 400\n0 ui animation on\n0 ui pin on\n"
                         "200 ui record\n"
                         "400 down 0 " HEAD "\n450 move 0 " HEAD_1 "\n600 move 0 " HEAD_2 "\n700 up 0\n"
                         "900 ui record\n"
                         "1000 ui record\n"
                         "1200 down 0 " LEG "\n1250 move 0 " LEG_1 "\n1400 move 0 " LEG_2 "\n1500 up 0\n"
                         "1900 ui record\n";
    char script[4096];
    snprintf(script, sizeof script, "%s2000 ui play\n3200 wait\n", layers);
    run_t *both = run_app(script, NULL, dir);
    assert_int_equal((int)num(both, "layers"), 2);
    assert_int_equal((int)num(both, "pinned_handles"), 2); /* the head and the leg */
    /* Take 2 (from 1000 ms: frame 60) against the playback of both (from 2000 ms). */
    uint32_t t2 = first_moved(both, first_rest(both, first_moved(both, 0)));
    uint32_t p = first_moved(both, first_rest(both, t2));
    assert_true(t2 > 61 && t2 < 80);
    assert_int_equal(p, t2 + 60); /* Record at 1000 ms, Play at 2000 ms */
    assert_same_frames(both, t2, both, p, 114 - t2);

    /* Layer 1 alone, played back. */
    snprintf(script, sizeof script, "%s1000 ui play\n2200 wait\n",
             "morphtable-replay 1\n0 size 640 400\n0 ui animation on\n0 ui pin on\n"
             "200 ui record\n"
             "400 down 0 " HEAD "\n450 move 0 " HEAD_1 "\n600 move 0 " HEAD_2 "\n700 up 0\n"
             "900 ui record\n");
    run_t *one = run_app(script, NULL, dir);
    assert_int_equal((int)num(one, "pinned_handles"), 1);
    assert_true(num(one, "max_displacement") > 0.02);
    /* Both layers, then the newest removed and the rest played: layer 1's result. */
    snprintf(script, sizeof script, "%s2000 ui layer-remove\n2100 ui play\n3300 wait\n", layers);
    run_t *removed = run_app(script, NULL, dir);
    assert_int_equal((int)num(removed, "layers"), 1);
    assert_int_equal((int)num(removed, "pinned_handles"), 1);
    assert_true(removed->frames[removed->count - 1].hash == one->frames[one->count - 1].hash);
    assert_true(both->frames[both->count - 1].hash != one->frames[one->count - 1].hash);
    char *m1 = raw(one, "model_matrix"), *m2 = raw(removed, "model_matrix");
    assert_string_equal(m1, m2);
    assert_true(num(one, "max_displacement") == num(removed, "max_displacement"));
    free(m1);
    free(m2);
    /* The saved file follows: one layer left. */
    recording_t rec;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_read(str(removed, "path"), &rec, &d), 0);
    assert_int_equal(rec.layer_count, 1);
    recording_free(&rec);
    run_free(removed);
    run_free(one);
    run_free(both);
}

/* Record while the recording plays: the new layer starts there, over the
 * old one, and playing both gives the frames of that pass again. */
static void test_record_layer_over_the_playing_one(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    run_t *r = run_app("morphtable-replay 1\n0 size 640 400\n0 ui animation on\n0 ui pin on\n"
                       "200 ui record\n"
                       "400 down 0 " HEAD "\n450 move 0 " HEAD_1 "\n600 move 0 " HEAD_2 "\n700 up 0\n"
                       "900 ui record\n"
                       /* Play (the pass from frame 61), Record at 1200 ms while it plays. */
                       "1000 ui play\n1200 ui record\n"
                       "1300 down 0 " LEG "\n1350 move 0 " LEG_1 "\n1450 move 0 " LEG_2 "\n1500 up 0\n"
                       /* Stop at frame 114; Play both from the top (frame 121). */
                       "1900 ui record\n2000 ui play\n3100 wait\n",
                       NULL, dir);
    assert_int_equal((int)num(r, "layers"), 2);
    assert_int_equal((int)num(r, "pinned_handles"), 2);
    assert_same_frames(r, 61, r, 121, 114 - 61);
    /* Layer 2 starts where Record was pressed (frame 73 of the app, 12 frames into the pass). */
    recording_t rec;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_read(str(r, "path"), &rec, &d), 0);
    assert_int_equal(rec.layer_count, 2);
    assert_true(fabs(rec.layers[1].start_ms - (RECORDING_LEAD_MS + 12 * 1000.0 / 60.0)) < 1e-6);
    assert_true(rec.layers[0].start_ms == RECORDING_LEAD_MS);
    recording_free(&rec);
    run_free(r);
}

/* A live finger takes the slot a playing layer's finger needs: the older
 * finger moves to another slot for the take, and the file keeps that, so
 * that playing both gives the take's frames. */
static void test_record_slot_taken_by_a_live_finger(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    run_t *r = run_app("morphtable-replay 1\n0 size 640 400\n0 ui animation on\n0 ui pin on\n"
                       "200 ui record\n"
                       "400 down 0 " HEAD "\n450 move 0 " HEAD_1 "\n600 move 0 " HEAD_2 "\n700 up 0\n"
                       "900 ui record\n"
                       /* Take 2 from the top (pass frame 0 at frame 61): the live finger on
                        * slot 0 goes down at frame 66, layer 1's finger (slot 0) at frame 72. */
                       "1000 ui record\n"
                       "1100 down 0 " LEG "\n1250 move 0 " LEG_1 "\n1450 move 0 " LEG_2 "\n1500 up 0\n"
                       "1900 ui record\n2000 ui play\n3100 wait\n",
                       NULL, dir);
    assert_int_equal((int)num(r, "pinned_handles"), 2);
    assert_same_frames(r, 61, r, 121, 114 - 61);
    recording_t rec;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_read(str(r, "path"), &rec, &d), 0);
    assert_int_equal(rec.layer_count, 2);
    /* Layer 1's finger now has slot 1, layer 2's the live finger's slot 0. */
    for (size_t i = 0; i < rec.layers[0].count; i++)
        if (rec.layers[0].cmds[i].kind != REPLAY_UI)
            assert_int_equal(rec.layers[0].cmds[i].slot, 1);
    assert_int_equal(rec.layers[1].cmds[0].kind, REPLAY_DOWN);
    assert_int_equal(rec.layers[1].cmds[0].slot, 0);
    recording_free(&rec);
    run_free(r);
}

/* GLB: 12-byte header "glTF", version 2, length; then the JSON chunk. */
static void check_glb(const char *path, uint32_t *targets)
{
    size_t len;
    char *b = mt_test_read_file(path, &len);
    if (!b)
        fail_msg("no %s", path);
    assert_true(len > 20);
    assert_memory_equal(b, "glTF", 4);
    uint32_t chunk;
    memcpy(&chunk, b + 12, 4);
    assert_true(20 + chunk <= len);
    char *json = malloc(chunk + 1);
    memcpy(json, b + 20, chunk);
    json[chunk] = 0;
    const char *t = strstr(json, "\"targets\":[");
    assert_non_null(t);
    /* Count the objects of the first mesh primitive's targets array. */
    uint32_t n = 0;
    int depth = 0;
    for (const char *c = t + 10; *c; c++) {
        if (*c == '[' || *c == '{')
            depth++;
        else if (*c == ']' || *c == '}')
            depth--;
        if (*c == '{' && depth == 2)
            n++;
        if (depth == 0)
            break;
    }
    *targets = n;
    free(json);
    free(b);
}

static void test_record_export_control_writes_glb(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    char script[4096];
    /* Right after the take: its frames end a frame before the layer does, so
     * Export re-simulates the recording (without drawing) to collect them. */
    snprintf(script, sizeof script, "%s1400 ui export\n1500 wait\n", take1);
    run_t *r = run_app(script, NULL, dir);
    const char *glb = str(r, "export");
    assert_non_null(strstr(glb, ".glb"));
    char rec_path[4200];
    snprintf(rec_path, sizeof rec_path, "%s", str(r, "path"));
    /* Next to the recording, same name. */
    size_t n = strlen(rec_path) - strlen(".replay");
    assert_memory_equal(glb, rec_path, n);
    uint32_t targets = 0;
    check_glb(str(r, "export"), &targets);
    assert_true(targets > 0);
    assert_int_equal((int)num(r, "export_targets"), (int)targets);
    run_free(r);
}

/* The silhouette of the model in the 3D view above the timeline (rows 0 ..
 * `rows`): pixels that differ from the background. It does not depend on
 * the colours (the ROI tint follows the live state, not the frozen frame). */
static uint8_t *silhouette(const char *path, int rows)
{
    int w, h, c;
    uint8_t *p = stbi_load(path, &w, &h, &c, 3);
    if (!p)
        fail_msg("cannot read %s", path);
    assert_int_equal(w, (int)W);
    assert_true(rows <= h);
    uint8_t *m = malloc((size_t)rows * W);
    for (size_t i = 0; i < (size_t)rows * W; i++) {
        int d = 0;
        for (int k = 0; k < 3; k++)
            d = abs((int)p[3 * i + k] - (int)p[k]) > d ? abs((int)p[3 * i + k] - (int)p[k]) : d;
        m[i] = d > 24;
    }
    stbi_image_free(p);
    return m;
}

static size_t mask_diff(const uint8_t *a, const uint8_t *b, size_t n)
{
    size_t d = 0;
    for (size_t i = 0; i < n; i++)
        d += a[i] != b[i];
    return d;
}

/* A finger on the timeline shows the stored frame of that time: the very
 * picture the playback showed then. */
static void test_record_scrub_shows_the_played_frame(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    const char *take = "morphtable-replay 1\n0 size 640 400\n0 ui animation on\n"
                       "200 ui record\n"
                       "400 down 1 " HEAD "\n450 move 1 " HEAD_1 "\n600 move 1 " HEAD_2 "\n800 up 1\n"
                       "1000 ui record\n";
    ui_layout_t l;
    ui_layout_compute(&l, W, H);
    ui_timeline_layout_t t;
    ui_timeline_layout(&t, &l, W, H);
    /* The take runs from frame 13 to the stop at frame 60: 47 frames. Pass
     * frame 40 is easing back after the release (no handle circle). */
    double len = 47.0 / 60.0, at = 40.5 / 60.0;
    float x0 = t.track.x + 0.25f * t.track.h, x1 = t.track.x + t.track.w - 0.25f * t.track.h;
    float x = x0 + (x1 - x0) * (float)(at / len);
    float y = t.track.y + 0.5f * t.track.h;
    assert_true(fabs(ui_timeline_time_at(&t, x, len) - at) < 0.25 / 60.0);
    /* Play at 1100 ms: the playback's frame 0 is frame 67, its frame 40 is 107. */
    char script[4096];
    snprintf(script, sizeof script,
             "%s1100 ui play\n%.3f capture played.png\n2400 capture end.png\n2500 down 3 %.5f %.5f\n2550 up 3\n"
             "2600 capture scrubbed.png\n",
             take, 107 * 1000.0 / 60.0 - 1.0, x / (float)W, y / (float)H);
    /* The thesis' solver: it stretches the grabbed muzzle well out of the
     * head's silhouette, so the played frame is told apart from the end by
     * silhouettes alone (the default keeps the muzzle's length: hardly a
     * pixel of silhouette changes). What is tested is the recorder. */
    run_app_solver = "laplacian";
    run_t *r = run_app(script, NULL, dir);
    run_app_solver = NULL;
    assert_string_equal(str(r, "mode"), "paused");
    assert_true(fabs(num(r, "length_s") - len) < 1e-9);
    assert_true(fabs(num(r, "time_s") - at) < 0.25 / 60.0);
    char a[4300], b[4300], c[4300];
    snprintf(a, sizeof a, "%s/played.png", dir);
    snprintf(b, sizeof b, "%s/scrubbed.png", dir);
    snprintf(c, sizeof c, "%s/end.png", dir);
    int rows = (int)t.strip.y;
    uint8_t *ma = silhouette(a, rows), *mb = silhouette(b, rows), *mc = silhouette(c, rows);
    size_t n = (size_t)rows * W, model = 0;
    for (size_t i = 0; i < n; i++)
        model += ma[i];
    /* The same shape (a few antialiased edge pixels may differ with the
     * tint, whose border now runs across the silhouette at the head's neck
     * ring, where the whole cow used to be one ROI: 16 of 15,527 pixels
     * with the salient parts, 0.2% allowed), unlike the pose the model has
     * now (the end of the playback: 3,730). */
    size_t same = mask_diff(ma, mb, n), other = mask_diff(mc, mb, n);
    printf("silhouette: %zu model pixels, %zu differ from the played frame, %zu from the end\n", model, same, other);
    assert_true(model > 2000);
    assert_true(same * 500 < model);
    assert_true(other > 20 * (same + 1));
    assert_true(r->frames[107].moved);
    free(ma);
    free(mb);
    free(mc);
    run_free(r);
}

/* Pause in the middle of a drag and Play again: the playback goes on from
 * the paused frame exactly (resuming re-simulates up to it, without drawing),
 * although the pause lifted the recording's finger. */
static void test_record_pause_and_resume_mid_drag(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    /* The take: frames 13 .. 71 (the stop at 1200 ms). */
    run_t *r = run_app("morphtable-replay 1\n0 size 640 400\n0 ui animation on\n"
                       "200 ui record\n"
                       "400 down 1 " HEAD "\n500 move 1 " HEAD_1 "\n700 move 1 " HEAD_2 "\n900 move 1 0.66 0.17\n"
                       "1000 up 1\n1200 ui record\n"
                       /* Play: pass frame 0 at frame 79; pause at its frame 20 (frame 99). */
                       "1300 ui play\n1650 ui play\n1700 capture paused.png\n"
                       /* Play again at frame 120: the pass goes on with its frame 20 at frame 121. */
                       "2000 ui play\n2800 wait\n",
                       NULL, dir);
    assert_string_equal(str(r, "mode"), "idle");
    assert_same_frames(r, 13, r, 79, 20);
    /* Paused: the frames the hook sees are the simulation's, not the picture. */
    assert_same_frames(r, 13 + 20, r, 121, 58 - 20);
    assert_true(r->frames[13 + 25].moved && r->frames[13 + 25].hash != r->frames[13 + 45].hash);
    run_free(r);
}

/* ---- by touch alone --------------------------------------------------------- */

static void centre(const ui_rect_t *rc, float *x, float *y)
{
    *x = (rc->x + 0.5f * rc->w) / (float)W;
    *y = (rc->y + 0.5f * rc->h) / (float)H;
}

static void test_record_by_touch_alone(void **state)
{
    (void)state;
    ui_layout_t l;
    ui_layout_compute(&l, W, H);
    ui_timeline_layout_t t;
    ui_timeline_layout(&t, &l, W, H);
    float rx, ry, px, py, ax, ay, ex, ey, tx, ty;
    centre(&l.control[UI_CONTROL_RECORD], &rx, &ry);
    centre(&l.control[UI_CONTROL_PLAY], &px, &py);
    centre(&l.control[UI_CONTROL_ANIMATION], &ax, &ay);
    centre(&l.control[UI_CONTROL_EXPORT], &ex, &ey);
    /* The middle of the timeline's track. */
    tx = (t.track.x + 0.5f * t.track.w) / (float)W;
    ty = (t.track.y + 0.5f * t.track.h) / (float)H;
    char script[4096];
    snprintf(script, sizeof script,
             "morphtable-replay 1\n0 size 640 400\n"
             "100 down 0 %.5f %.5f\n150 up 0\n"             /* Animation */
             "300 down 0 %.5f %.5f\n350 up 0\n"             /* Record */
             "500 down 1 " HEAD "\n550 move 1 " HEAD_1 "\n700 move 1 " HEAD_2 "\n"
             "1000 down 0 %.5f %.5f\n1050 up 0\n"           /* Record: stop (the head still held) */
             "1100 up 1\n"
             "1800 down 0 %.5f %.5f\n1850 up 0\n"           /* Play */
             "3000 down 2 %.5f %.5f\n3050 move 2 %.5f %.5f\n3100 up 2\n" /* scrub to the middle */
             "3200 capture scrub.png\n"
             "3300 down 0 %.5f %.5f\n3350 up 0\n"           /* Export */
             "3600 wait\n",
             ax, ay, rx, ry, rx, ry, px, py, tx, ty, tx, ty, ex, ey);
    const char *dir = mt_test_tmpdir();
    run_t *r = run_app(script, NULL, dir);
    assert_int_equal((int)num(r, "layers"), 1);
    /* The layer holds the head's drag, not the taps on the controls. */
    recording_t rec;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_read(str(r, "path"), &rec, &d), 0);
    assert_int_equal(rec.layer_count, 1);
    uint32_t downs = 0;
    for (size_t i = 0; i < rec.layers[0].count; i++)
        downs += rec.layers[0].cmds[i].kind == REPLAY_DOWN;
    assert_int_equal(downs, 1);
    assert_int_equal(rec.layers[0].cmds[0].slot, 1);
    /* The head was still down at the stop: the layer lifts it there. */
    assert_int_equal(rec.layers[0].cmds[rec.layers[0].count - 1].kind, REPLAY_UP);
    recording_free(&rec);
    /* Scrubbed to the middle and paused there; the export came from the controls. */
    assert_string_equal(str(r, "mode"), "paused");
    double len = num(r, "length_s"), at = num(r, "time_s");
    assert_true(len > 0.5 && fabs(at - 0.5 * len) < 0.05 * len);
    uint32_t targets = 0;
    check_glb(str(r, "export"), &targets);
    assert_true(targets > 0);
    run_free(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_record_playback_is_bit_identical),
        cmocka_unit_test(test_record_starts_when_the_parts_are_ready),
        cmocka_unit_test(test_record_second_layer_and_remove),
        cmocka_unit_test(test_record_layer_over_the_playing_one),
        cmocka_unit_test(test_record_slot_taken_by_a_live_finger),
        cmocka_unit_test(test_record_export_control_writes_glb),
        cmocka_unit_test(test_record_scrub_shows_the_played_frame),
        cmocka_unit_test(test_record_pause_and_resume_mid_drag),
        cmocka_unit_test(test_record_by_touch_alone),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
