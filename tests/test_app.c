/* The app with systems left out (app_options_t.without): without the recorder it runs headless on lavapipe, grabs,
 * eases, pins, opens the widget and obeys its controls exactly as with it (frame for frame), and Record says it is
 * not available. */
#include "helpers.h"

#include "app/app.h"
#include "ui/ui.h"

#include <fcntl.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define W 640u
#define H 400u
#define MAX_FRAMES 2048

typedef struct run {
    uint64_t hash[MAX_FRAMES];
    uint32_t count;
    char *json; /* the report */
    char *err;  /* what it wrote on stderr */
} run_t;

static int on_frame(void *user, uint64_t frame, const float *pos, uint32_t nv, const float model[16])
{
    (void)frame;
    run_t *r = user;
    if (r->count < MAX_FRAMES)
        r->hash[r->count++] = mt_test_hash(model, 16 * sizeof(float), mt_test_hash(pos, sizeof(float) * 3 * nv, MT_TEST_HASH_SEED));
    return 0;
}

/* Runs `script` on the default model with the systems in `without` left out. */
static run_t *run_app(const char *script, const char *without)
{
    const char *dir = mt_test_tmpdir();
    char rp[4300], ep[4300];
    snprintf(rp, sizeof rp, "%s/r.json", dir);
    snprintf(ep, sizeof ep, "%s/err.txt", dir);
    replay_script_t s;
    mt_diag_t d = {{0}};
    if (replay_parse(script, strlen(script), &s, &d))
        fail_msg("%s", d.msg);
    run_t *r = calloc(1, sizeof *r);
    assert_non_null(r);
    app_options_t o = {.headless = true, .script = &s, .report_path = rp, .quiet = true, .capture_dir = dir,
                       .width = W, .height = H, .on_frame = on_frame, .hook_user = r, .without = without};
    /* stderr into a file for the run (the replay names a `ui` line that cannot act there). */
    fflush(stderr);
    int saved = dup(2), fd = open(ep, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    assert_true(saved >= 0 && fd >= 0);
    dup2(fd, 2);
    close(fd);
    int status = app_run(&o);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    replay_script_free(&s);
    assert_int_equal(status, 0);
    size_t len;
    r->json = mt_test_read_file(rp, &len);
    r->err = mt_test_read_file(ep, &len);
    assert_non_null(r->json);
    assert_non_null(r->err);
    return r;
}

static void run_free(run_t *r)
{
    free(r->json);
    free(r->err);
    free(r);
}

/* The report without its timing and its "recording" object. */
static char *report_core(const char *json)
{
    char *s = strdup(json);
    assert_non_null(s);
    const char *cut[] = {"\"frame_ms\":{", "\"recording\":{"};
    for (size_t i = 0; i < 2; i++) {
        char *p = strstr(s, cut[i]);
        if (!p)
            continue;
        char *e = strchr(p, '}');
        assert_non_null(e);
        memmove(p, e + 2, strlen(e + 2) + 1); /* the object and its comma */
    }
    return s;
}

static void assert_same_run(const run_t *a, const run_t *b)
{
    assert_int_equal(a->count, b->count);
    for (uint32_t i = 0; i < a->count; i++)
        if (a->hash[i] != b->hash[i])
            fail_msg("frame %u differs with and without the recorder", i);
    char *x = report_core(a->json), *y = report_core(b->json);
    assert_string_equal(x, y);
    free(x);
    free(y);
}

static void centre(const ui_layout_t *l, ui_control_t c, float *x, float *y)
{
    const ui_rect_t *rc = &l->control[c];
    *x = (rc->x + 0.5f * rc->w) / (float)W;
    *y = (rc->y + 0.5f * rc->h) / (float)H;
}

static double num(const char *json, const char *key)
{
    char k[128];
    snprintf(k, sizeof k, "\"%s\":", key);
    const char *p = strstr(json, k);
    if (!p)
        fail_msg("no \"%s\" in the report", key);
    return strtod(p + strlen(k), NULL);
}

/* Grabbing, easing back, pinning, two fingers, the widget (double tap and
 * its ring), Reset and the controls by script: the same frames and the same
 * report (but the recording's part) with the recorder left out. */
static void test_app_runs_the_same_without_the_recorder(void **state)
{
    (void)state;
    const char *script = "morphtable-replay 1\n0 size 640 400\n0 ui animation on\n"
                         "100 down 0 0.58 0.27\n116 move 0 0.60 0.25\n300 move 0 0.63 0.21\n500 up 0\n"
                         "600 ui pin on\n700 down 1 0.48 0.53\n716 move 1 0.46 0.55\n900 move 1 0.43 0.58\n"
                         "900 down 2 0.58 0.27\n1000 move 2 0.60 0.24\n1100 up 1\n1100 up 2\n"
                         "1300 down 0 0.5 0.45\n1360 up 0\n1500 down 0 0.502 0.45\n1560 up 0\n"
                         "1700 down 3 0.62 0.45\n2100 up 3\n"
                         "2200 ui parts 6\n2300 ui volume on\n2400 down 0 0.48 0.53\n2500 move 0 0.45 0.56\n"
                         "2700 ui reset\n2800 wait\n";
    run_t *with = run_app(script, NULL), *without = run_app(script, "record");
    assert_same_run(with, without);
    /* It did what the script says, and there is no recorder in the report. */
    assert_non_null(strstr(with->json, "\"recording\":{"));
    assert_null(strstr(without->json, "\"recording\""));
    assert_true(num(without->json, "parts_k") == 6);
    assert_non_null(strstr(without->json, "\"preservation\":true"));
    assert_true(num(without->json, "max_displacement") < 1e-6); /* the Reset */
    run_free(with);
    run_free(without);
    /* Stopped before the Reset: posed by the fingers, pinned, the widget open. */
    const char *posed = "morphtable-replay 1\n0 size 640 400\n0 ui animation on\n0 ui pin on\n"
                        "100 down 0 0.58 0.27\n116 move 0 0.60 0.25\n300 move 0 0.63 0.21\n500 up 0\n"
                        "700 down 1 0.48 0.53\n900 move 1 0.45 0.56\n"
                        "1300 down 2 0.5 0.45\n1360 up 2\n1500 down 2 0.502 0.45\n1560 up 2\n1700 wait\n";
    with = run_app(posed, NULL);
    without = run_app(posed, "record");
    assert_same_run(with, without);
    assert_true(num(without->json, "max_displacement") > 0.02);
    assert_int_equal((int)num(without->json, "pinned_handles"), 1);
    assert_non_null(strstr(without->json, "\"slot\":1"));
    assert_non_null(strstr(without->json, "\"open\":true"));
    run_free(with);
    run_free(without);
}

/* Record, Play and Export without a recorder: a script's `ui record` is
 * answered naming its line, the greyed buttons ignore taps, and everything
 * else goes on. */
static void test_app_says_record_is_unavailable_without_the_recorder(void **state)
{
    (void)state;
    ui_layout_t l;
    ui_layout_compute(&l, W, H);
    float rx, ry, px, py, ax, ay;
    centre(&l, UI_CONTROL_RECORD, &rx, &ry);
    centre(&l, UI_CONTROL_PLAY, &px, &py);
    centre(&l, UI_CONTROL_ANIMATION, &ax, &ay);
    char tapped[2048], plain[2048];
    /* By touch: Animation on, then taps on Record and Play, then a drag. */
    const char *fmt = "morphtable-replay 1\n0 size 640 400\n"
                      "100 down 0 %.5f %.5f\n150 up 0\n%s"
                      "500 down 1 0.58 0.27\n550 move 1 0.60 0.25\n700 move 1 0.63 0.21\n800 wait\n";
    char taps[512];
    snprintf(taps, sizeof taps, "300 down 0 %.5f %.5f\n350 up 0\n400 down 0 %.5f %.5f\n450 up 0\n", rx, ry, px, py);
    snprintf(tapped, sizeof tapped, fmt, ax, ay, taps);
    snprintf(plain, sizeof plain, fmt, ax, ay, "");
    run_t *a = run_app(tapped, "record"), *b = run_app(plain, "record");
    assert_same_run(a, b); /* the taps did nothing */
    assert_true(num(a->json, "max_displacement") > 0.02); /* the tap on Animation worked */
    assert_string_equal(a->err, "");
    run_free(a);
    run_free(b);
    /* By script: answered, naming the line; the replay goes on. */
    run_t *r = run_app("morphtable-replay 1\n0 size 640 400\n100 ui record\n200 ui animation on\n"
                       "300 down 0 0.58 0.27\n400 move 0 0.62 0.23\n500 ui export\n600 wait\n",
                       "record");
    assert_non_null(strstr(r->err, "line 3: ui record: record is not available here"));
    assert_non_null(strstr(r->err, "line 7: ui export: export is not available here"));
    assert_true(num(r->json, "max_displacement") > 0.02);
    run_free(r);
}

/* The app grabs with the shape's own parts (PARTITION_K_AUTO, reported as
 * parts_k 0) unless told a k; `ui parts 0` goes back to them. */
static void test_app_uses_the_automatic_parts_by_default(void **state)
{
    (void)state;
    run_t *r = run_app("morphtable-replay 1\n0 size 640 400\n100 wait\n", NULL);
    assert_true(num(r->json, "parts_k") == 0);
    run_free(r);
    r = run_app("morphtable-replay 1\n0 size 640 400\n0 ui parts 8\n100 ui parts 0\n200 wait\n", NULL);
    assert_true(num(r->json, "parts_k") == 0);
    run_free(r);
    r = run_app("morphtable-replay 1\n0 size 640 400\n0 ui parts 8\n100 wait\n", NULL);
    assert_true(num(r->json, "parts_k") == 8);
    run_free(r);
}

static void test_app_refuses_to_leave_out_an_unknown_system(void **state)
{
    (void)state;
    replay_script_t s;
    mt_diag_t d = {{0}};
    const char *script = "morphtable-replay 1\n0 wait\n";
    assert_int_equal(replay_parse(script, strlen(script), &s, &d), 0);
    app_options_t o = {.headless = true, .script = &s, .quiet = true, .capture_dir = mt_test_tmpdir(),
                       .width = 64, .height = 48, .without = "record,frobnicator"};
    assert_int_not_equal(app_run(&o), 0);
    replay_script_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_app_runs_the_same_without_the_recorder),
        cmocka_unit_test(test_app_says_record_is_unavailable_without_the_recorder),
        cmocka_unit_test(test_app_uses_the_automatic_parts_by_default),
        cmocka_unit_test(test_app_refuses_to_leave_out_an_unknown_system),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
