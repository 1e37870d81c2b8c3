/* End-to-end tests of the command-line contract: exit statuses, one-line errors, info output, headless capture. */
#include "helpers.h"

#include <stdbool.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static void test_cli_unknown_flag_is_usage_error(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("--no-such-flag");
    assert_int_equal(r.status, 2);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "--no-such-flag"));
    mt_test_run_free(&r);
}

static void test_cli_bad_size_is_usage_error(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("--headless --size 12by4");
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--size"));
    mt_test_run_free(&r);
}

static void test_cli_info_missing_file_fails_in_one_line(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("info does-not-exist.obj");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "does-not-exist.obj"));
    assert_int_equal(r.out_len, 0);
    mt_test_run_free(&r);
}

static void test_cli_info_json_of_repo_model(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    assert_non_null(root);
    char args[4200];
    snprintf(args, sizeof args, "info '%s/assets/spot.obj' --json", root);
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    /* Spot (low resolution): 829 vertices, 1654 triangles, closed, one component
     * (assets/README.md and ../shared/assets/MANIFEST.md). */
    assert_non_null(strstr(r.out, "\"vertices\":829,"));
    assert_non_null(strstr(r.out, "\"welded_vertices\":829,"));
    assert_non_null(strstr(r.out, "\"faces\":1654,"));
    assert_non_null(strstr(r.out, "\"components\":1,"));
    assert_non_null(strstr(r.out, "\"boundary_edges\":0,"));
    assert_non_null(strstr(r.out, "\"nonmanifold_edges\":0,"));
    assert_non_null(strstr(r.out, "\"closed\":true"));
    assert_non_null(strstr(r.out, "\"bbox\":[["));
    assert_non_null(strstr(r.out, "\"load_seconds\":"));
    /* A closed, outward-facing mesh has positive volume. */
    const char *v = strstr(r.out, "\"volume\":");
    assert_non_null(v);
    assert_true(strtod(v + 9, NULL) > 0.0);
    mt_test_run_free(&r);
}

static void test_cli_info_open_mesh_is_not_closed(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/hand_lowres.obj");
    char args[4200];
    snprintf(args, sizeof args, "info '%s/../shared/assets/organic/hand_lowres.obj' --json",
             getenv("MORPHTABLE_SOURCE_ROOT"));
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    /* MANIFEST.md: 810 vertices, 1602 faces, 16 boundary edges. */
    assert_non_null(strstr(r.out, "\"vertices\":810,"));
    assert_non_null(strstr(r.out, "\"faces\":1602,"));
    assert_non_null(strstr(r.out, "\"boundary_edges\":16,"));
    assert_non_null(strstr(r.out, "\"closed\":false"));
    mt_test_run_free(&r);
}

static void test_cli_headless_turntable_writes_pngs(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("--headless --size 160x100 --frames 3 --capture shots");
    assert_int_equal(r.status, 0);
    for (int i = 0; i < 3; i++) {
        char p[4300];
        snprintf(p, sizeof p, "%s/shots/frame_%04d.png", r.dir, i);
        size_t len = 0;
        char *png = mt_test_read_file(p, &len);
        assert_non_null(png);
        assert_true(len > 8);
        assert_memory_equal(png, "\x89PNG\r\n\x1a\n", 8);
        free(png);
    }
    char p[4300];
    snprintf(p, sizeof p, "%s/shots/frame_0003.png", r.dir);
    struct stat st;
    assert_int_not_equal(stat(p, &st), 0);
    /* It says where the frames are. */
    assert_non_null(strstr(r.out, "shots/frame_0000.png"));
    mt_test_run_free(&r);
}

static void test_cli_headless_bad_model_fails_without_output(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("--headless --capture shots missing-model.obj");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "missing-model.obj"));
    char p[4300];
    snprintf(p, sizeof p, "%s/shots", r.dir);
    struct stat st;
    assert_int_not_equal(stat(p, &st), 0); /* nothing created for a model that failed */
    mt_test_run_free(&r);
}

static void test_cli_unknown_device_fails_cleanly(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("--headless --frames 1 --device no-such-gpu-xyz");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "no-such-gpu-xyz"));
    mt_test_run_free(&r);
}

static void test_cli_partition_json_and_png(void **state)
{
    (void)state;
    char args[4200];
    snprintf(args, sizeof args,
             "partition '%s/assets/spot.obj' --all --json p.json --png p.png --size 160x120 --no-cache",
             getenv("MORPHTABLE_SOURCE_ROOT"));
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    char p[4300];
    snprintf(p, sizeof p, "%s/p.json", r.dir);
    size_t len = 0;
    char *json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "\"vertices\":829,"));
    for (int k = 5; k <= 9; k++) {
        char key[32];
        snprintf(key, sizeof key, "{\"k\":%d,\"parts\":", k);
        assert_non_null(strstr(json, key));
    }
    /* part_of_vertex has one entry per vertex of the file: count the commas of the first. */
    const char *a = strstr(json, "\"part_of_vertex\":[");
    assert_non_null(a);
    a += strlen("\"part_of_vertex\":[");
    int entries = 1;
    for (; *a && *a != ']'; a++)
        entries += *a == ',';
    assert_int_equal(entries, 829);
    assert_non_null(strstr(json, "\"seconds\":{\"geodesic\":"));
    free(json);
    snprintf(p, sizeof p, "%s/p.png", r.dir);
    char *png = mt_test_read_file(p, &len);
    assert_non_null(png);
    assert_memory_equal(png, "\x89PNG", 4);
    free(png);
    mt_test_run_free(&r);
}

/* The first `"key":` value of an integer key after `from`. */
static long json_int_after(const char *from, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(from, pat);
    assert_non_null(p);
    return strtol(p + strlen(pat), NULL, 10);
}

static void test_cli_partition_auto_and_method(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char args[4200], p[4300];
    /* --k auto: one result, marked auto, whose k is the part count it chose. */
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --k auto --json p.json --no-cache", root);
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "k=auto:"));
    snprintf(p, sizeof p, "%s/p.json", r.dir);
    size_t len = 0;
    char *json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "\"method\":\"salient\""));
    const char *res = strstr(json, "\"results\":[");
    assert_non_null(res);
    long k = json_int_after(res, "k"), parts = json_int_after(res, "parts");
    assert_true(parts >= 2);
    assert_int_equal(k, parts);
    assert_int_equal(json_int_after(json, "auto_k"), parts);
    assert_non_null(strstr(res, "\"auto\":true"));
    int results = 0;
    for (const char *q = strstr(json, "{\"k\":"); q; q = strstr(q + 1, "{\"k\":"))
        results++;
    assert_int_equal(results, 1);
    free(json);
    mt_test_run_free(&r);
    /* --method thesis answers in the same shape. */
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --method thesis --k 7 --json p.json --no-cache", root);
    r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    snprintf(p, sizeof p, "%s/p.json", r.dir);
    json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "\"method\":\"thesis\""));
    assert_non_null(strstr(json, "{\"k\":7,\"parts\":7,"));
    free(json);
    mt_test_run_free(&r);
    /* Wrong usage: exit 2. */
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --method nope", root);
    r = mt_test_run(args);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--method"));
    mt_test_run_free(&r);
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --k auto --all", root);
    r = mt_test_run(args);
    assert_int_equal(r.status, 2);
    mt_test_run_free(&r);
}

static void test_cli_partition_bad_input(void **state)
{
    (void)state;
    mt_test_run_t r = mt_test_run("partition missing.obj --all");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "missing.obj"));
    mt_test_run_free(&r);
    char args[4200];
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --k 4", getenv("MORPHTABLE_SOURCE_ROOT"));
    r = mt_test_run(args);
    assert_int_equal(r.status, 2);
    mt_test_run_free(&r);
    /* An output folder that does not exist: exit 1, nothing written. */
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --json no/such/dir/p.json",
             getenv("MORPHTABLE_SOURCE_ROOT"));
    r = mt_test_run(args);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "no/such/dir/p.json"));
    mt_test_run_free(&r);
    r = mt_test_run("bench no-such-benchmark");
    assert_int_equal(r.status, 2);
    mt_test_run_free(&r);
}

static void test_cli_headless_part_view(void **state)
{
    (void)state;
    /* The part view waits for the job thread and colours the model: the
     * frame differs from the plain white one. */
    char args[8300];
    snprintf(args, sizeof args,
             "--headless --size 120x90 --frames 1 --capture plain && '%s' --headless --size 120x90 "
             "--frames 1 --capture parts --parts 7", mt_test_bin());
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    char p[4300];
    size_t plain_len = 0, parts_len = 0;
    snprintf(p, sizeof p, "%s/plain/frame_0000.png", r.dir);
    char *plain = mt_test_read_file(p, &plain_len);
    snprintf(p, sizeof p, "%s/parts/frame_0000.png", r.dir);
    char *parts = mt_test_read_file(p, &parts_len);
    assert_non_null(plain);
    assert_non_null(parts);
    assert_true(plain_len != parts_len || memcmp(plain, parts, plain_len) != 0);
    free(plain);
    free(parts);
    mt_test_run_free(&r);
    r = mt_test_run("--headless --parts 12");
    assert_int_equal(r.status, 2);
    mt_test_run_free(&r);
}

static double json_number(const char *json, const char *key);

static void test_cli_replay_grab_drag_report(void **state)
{
    (void)state;
    /* A finger on the middle of the cow in Animation mode (framed above the
     * control bar, which takes half of this small view), dragged right and up. */
    /* The thesis' solver, whose hard constraints put the grabbed vertex on
     * the drag's target exactly: what this test checks is the drag math. */
    const char *args = "--headless --replay s.replay --capture shots --report r.json --solver laplacian";
    char script[] = "morphtable-replay 1\n0 size 320 240\n0 ui animation on\n100 down 0 0.5 0.28\n"
                    "116 move 0 0.53 0.28\n200 move 0 0.56 0.25\n300 capture pose1.png\n";
    const char *dir = mt_test_tmpdir();
    char p[4300];
    snprintf(p, sizeof p, "%s/s.replay", dir);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(script, f);
    fclose(f);
    char cmd[16400];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s >out.txt 2>err.txt", dir, mt_test_bin(), args);
    assert_int_equal(system(cmd), 0);
    size_t len = 0;
    snprintf(p, sizeof p, "%s/r.json", dir);
    char *json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "\"frames\":19,"));
    assert_non_null(strstr(json, "\"animation\":true"));
    assert_non_null(strstr(json, "\"widget\":{\"open\":false,"));
    assert_non_null(strstr(json, "\"input_to_frame_latency_frames\":{\"max\":"));
    /* One handle, on its target (the drag math put the target in the
     * screen-parallel plane; the solver put the vertex there). */
    const char *t = strstr(json, "\"target\":[");
    const char *q = strstr(json, "\"position\":[");
    assert_non_null(t);
    assert_non_null(q);
    double tx = strtod(t + 10, NULL), qx = strtod(q + 12, NULL);
    assert_true(fabs(tx - qx) < 1e-5);
    assert_true(json_number(json, "\"max_displacement\":") > 0.01);
    free(json);
    snprintf(p, sizeof p, "%s/shots/pose1.png", dir);
    char *png = mt_test_read_file(p, &len);
    assert_non_null(png);
    assert_memory_equal(png, "\x89PNG", 4);
    free(png);
    /* Deterministic: the same script gives the same report. */
    snprintf(cmd, sizeof cmd, "cd '%s' && cp r.json r1.json && '%s' %s >out.txt 2>err.txt && "
             "sed 's/\"frame_ms\":{[^}]*}//' r.json > a && sed 's/\"frame_ms\":{[^}]*}//' r1.json > b && cmp a b",
             dir, mt_test_bin(), args);
    assert_int_equal(system(cmd), 0);
}

static void test_cli_replay_bad_script(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    char cmd[8400];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && printf 'morphtable-replay 1\\n0 size 640 480\\n10 frobnicate\\n' > bad.replay && "
             "'%s' --headless --replay bad.replay --report r.json 2>err.txt; echo $? > rc.txt",
             dir, mt_test_bin());
    assert_int_equal(system(cmd), 0);
    char p[4300];
    size_t len;
    snprintf(p, sizeof p, "%s/rc.txt", dir);
    char *rc = mt_test_read_file(p, &len);
    assert_non_null(rc);
    assert_int_equal(atoi(rc), 1);
    free(rc);
    snprintf(p, sizeof p, "%s/err.txt", dir);
    char *err = mt_test_read_file(p, &len);
    assert_non_null(err);
    assert_non_null(strstr(err, "line 3"));
    assert_int_equal(mt_test_count_lines(err), 1);
    free(err);
    struct stat st;
    snprintf(p, sizeof p, "%s/r.json", dir);
    assert_int_not_equal(stat(p, &st), 0); /* nothing half-written */
    mt_test_run_t r = mt_test_run("--report r.json");
    assert_int_equal(r.status, 2);
    mt_test_run_free(&r);
}

static void test_cli_replay_volume_on_open_mesh_says_why(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/hand_lowres.obj");
    const char *dir = mt_test_tmpdir();
    char cmd[16400];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && printf 'morphtable-replay 1\\n0 size 160 120\\n0 ui volume on\\n50 wait\\n' > v.replay && "
             "'%s' '%s/../shared/assets/organic/hand_lowres.obj' --headless --replay v.replay --report r.json "
             ">out.txt 2>err.txt",
             dir, mt_test_bin(), getenv("MORPHTABLE_SOURCE_ROOT"));
    /* The replay goes on (a control that cannot act is not a crash), and the
     * user is told why, naming the script line. */
    assert_int_equal(system(cmd), 0);
    char p[4300];
    size_t len;
    snprintf(p, sizeof p, "%s/err.txt", dir);
    char *err = mt_test_read_file(p, &len);
    assert_non_null(err);
    assert_non_null(strstr(err, "line 3"));
    assert_non_null(strstr(err, "open"));
    free(err);
    snprintf(p, sizeof p, "%s/r.json", dir);
    char *json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "\"preservation\":false"));
    free(json);
}

static void test_cli_window_under_xvfb(void **state)
{
    (void)state;
    if (system("command -v xvfb-run >/dev/null 2>&1") != 0) {
        fprintf(stderr, "SKIP: xvfb-run is not installed\n");
        skip();
    }
    /* A real window through GLFW + a Vulkan swapchain on lavapipe under Xvfb:
     * 20 frames, then a clean exit (and no headless fallback message). */
    char cmd[8192];
    const char *dir = mt_test_tmpdir();
    snprintf(cmd, sizeof cmd,
             "cd '%s' && xvfb-run -a -s '-screen 0 800x600x24' '%s' --frames 20 --size 320x200 "
             ">out.txt 2>err.txt", dir, mt_test_bin());
    int s = system(cmd);
    char p[4200];
    size_t len = 0;
    snprintf(p, sizeof p, "%s/err.txt", dir);
    char *err = mt_test_read_file(p, &len);
    assert_non_null(err);
    if (!WIFEXITED(s) || WEXITSTATUS(s) != 0)
        fail_msg("windowed run failed (status %d): %s", s, err);
    assert_null(strstr(err, "headless"));
    free(err);
}

/* ---- deform ---------------------------------------------------------------- */

/* The "v x y z" lines of an OBJ as floats (strtof, as the savers' "%.9g"
 * round-trips bit-exactly). Returns a malloc'd array and the vertex count. */
static float *obj_vertices(const char *path, uint32_t *count)
{
    size_t len = 0;
    char *text = mt_test_read_file(path, &len);
    assert_non_null(text);
    uint32_t n = 0, cap = 1024;
    float *v = malloc(sizeof(float) * 3 * cap);
    assert_non_null(v);
    for (char *line = text; line && *line;) {
        char *next = strchr(line, '\n');
        if (line[0] == 'v' && line[1] == ' ') {
            if (n == cap) {
                cap *= 2;
                v = realloc(v, sizeof(float) * 3 * cap);
                assert_non_null(v);
            }
            char *p = line + 2;
            for (int c = 0; c < 3; c++)
                v[3 * n + c] = strtof(p, &p);
            n++;
        }
        line = next ? next + 1 : NULL;
    }
    free(text);
    *count = n;
    return v;
}

/* Marks every id of every `"key":[...]` array in the JSON text (ids < n). */
static uint32_t json_mark_ids(const char *json, const char *key, bool *mark, uint32_t n)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":[", key);
    uint32_t total = 0;
    for (const char *a = strstr(json, pat); a; a = strstr(a, pat)) {
        a += strlen(pat);
        while (*a && *a != ']') {
            char *end;
            unsigned long id = strtoul(a, &end, 10);
            if (end == a)
                break;
            assert_true(id < n);
            mark[id] = true;
            total++;
            a = *end == ',' ? end + 1 : end;
        }
    }
    return total;
}

static void test_cli_deform_keeps_order_and_outside(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char args[4200];
    snprintf(args, sizeof args,
             "deform '%s/assets/spot.obj' --handle 100:0,0.05,0 --out d.obj --json d.json "
             "--no-cache", root);
    mt_test_run_t r = mt_test_run(args);
    if (r.status != 0)
        fail_msg("deform failed (status %d): %s", r.status, r.err);
    char p[4300];
    snprintf(p, sizeof p, "%s/assets/spot.obj", root);
    uint32_t nin = 0, nout = 0;
    float *in = obj_vertices(p, &nin);
    snprintf(p, sizeof p, "%s/d.obj", r.dir);
    float *out = obj_vertices(p, &nout);
    assert_int_equal(nin, 829);
    assert_int_equal(nout, nin);
    snprintf(p, sizeof p, "%s/d.json", r.dir);
    size_t len = 0;
    char *json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "{\"solver\":\"arap-reach\",")); /* the default (issue 13) */
    assert_non_null(strstr(json, "\"rois\":[{\"vertices\":["));
    assert_non_null(strstr(json, "\"boundary\":["));
    assert_non_null(strstr(json, "\"handles\":["));
    assert_non_null(strstr(json, "\"seconds\":{\"bind\":"));
    assert_non_null(strstr(json, "\"solve\":"));
    const char *e = strstr(json, "\"max_handle_error\":");
    assert_non_null(e);
    /* The default's handles are soft: on a drag the part follows without
     * stretch, the handle ends within 5% of the drag of its target. */
    assert_true(strtod(e + strlen("\"max_handle_error\":"), NULL) < 0.05 * 0.05);
    bool *moved = calloc(nin, 1), *fixed = calloc(nin, 1), *handle = calloc(nin, 1);
    assert_non_null(moved);
    assert_non_null(fixed);
    assert_non_null(handle);
    assert_true(json_mark_ids(json, "vertices", moved, nin) > 0);
    assert_true(json_mark_ids(json, "boundary", fixed, nin) > 0);
    assert_true(json_mark_ids(json, "handles", handle, nin) >= 1);
    assert_true(handle[100]);
    assert_true(moved[100]);
    /* The handle moved by its displacement (within 5% of it: soft handles). */
    assert_float_equal(out[3 * 100 + 1], in[3 * 100 + 1] + 0.05f, 0.05f * 0.05f);
    assert_float_equal(out[3 * 100], in[3 * 100], 0.05f * 0.05f);
    for (uint32_t i = 0; i < nin; i++) {
        assert_false(moved[i] && fixed[i]);
        assert_true(!handle[i] || moved[i]);
        /* Outside the ROIs (the ring included): bit-identical to the file. */
        if (!moved[i])
            assert_memory_equal(out + 3 * i, in + 3 * i, sizeof(float) * 3);
    }
    free(moved);
    free(fixed);
    free(handle);
    free(json);
    free(in);
    free(out);
    mt_test_run_free(&r);
}

static void test_cli_deform_bad_input(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char args[4200];
    /* A vertex the file does not have: exit 1, a one-line message, no output file. */
    snprintf(args, sizeof args,
             "deform '%s/assets/spot.obj' --handle 829:0,0,0 --out x.obj --json x.json --no-cache",
             root);
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "829"));
    char p[4300];
    struct stat st;
    snprintf(p, sizeof p, "%s/x.obj", r.dir);
    assert_int_not_equal(stat(p, &st), 0);
    snprintf(p, sizeof p, "%s/x.json", r.dir);
    assert_int_not_equal(stat(p, &st), 0);
    mt_test_run_free(&r);
    /* Malformed --handle values, usage mistakes: exit 2, no output file. */
    static const char *const bad[] = {
        "--handle 12:0,0",
        "--handle x:0,0,0",
        "--handle 12:0,0,0,0",
        "--handle '12;0,0,0'",
        "--handle 12:0,,0",
        "--handle 12:nan,0,0",
        "--handle -1:0,0,0",
        "--handle :0,0,0",
        "--handle 12:0,0,1e999",
        "--handle 1:0,0,0 --handle 1:0,1,0",
        "--handle 1:0,0,0 --k 4",
        "--handle 1:0,0,0 --out x.txt",
        "--handle 1:0,0,0 --solver no-such-solver",
        "",         /* no --handle */
        "--handle", /* (its value would be the next flag) */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(args, sizeof args, "deform '%s/assets/spot.obj' %s --no-cache --out y.obj",
                 root, bad[i]);
        r = mt_test_run(args);
        if (r.status != 2)
            fail_msg("'%s': exit %d, expected 2 (%s)", bad[i], r.status, r.err);
        assert_int_equal(mt_test_count_lines(r.err), 1);
        snprintf(p, sizeof p, "%s/y.obj", r.dir);
        assert_int_not_equal(stat(p, &st), 0);
        if (strstr(bad[i], "no-such-solver"))
            assert_non_null(strstr(r.err, "laplacian"));
        mt_test_run_free(&r);
    }
    /* A model that does not exist: exit 1 naming it. */
    r = mt_test_run("deform missing-model.obj --handle 0:0,0,0");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "missing-model.obj"));
    mt_test_run_free(&r);
}

/* The number after `key` in `json`, or NAN. */
static double json_number(const char *json, const char *key)
{
    const char *p = strstr(json, key);
    return p ? strtod(p + strlen(key), NULL) : NAN;
}

static void test_cli_deform_volume(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    const char *solvers[] = {"laplacian", "laplacian-rot", "arap"};
    for (int i = 0; i < 3; i++) {
        /* A large drag of a horn, with and without the correction. */
        char args[4400];
        snprintf(args, sizeof args,
                 "deform '%s/assets/spot.obj' --handle 36:0,0.25,0.1 --solver %s --no-cache --volume "
                 "--json v.json && '%s' deform '%s/assets/spot.obj' --handle 36:0,0.25,0.1 --solver %s "
                 "--no-cache --json plain.json",
                 root, solvers[i], mt_test_bin(), root, solvers[i]);
        mt_test_run_t r = mt_test_run(args);
        if (r.status != 0)
            fail_msg("%s: %s", solvers[i], r.err);
        char p[4300];
        size_t len;
        snprintf(p, sizeof p, "%s/v.json", r.dir);
        char *json = mt_test_read_file(p, &len);
        assert_non_null(json);
        double rest = json_number(json, "\"rest\":"), before = json_number(json, "\"before\":"),
               after = json_number(json, "\"after\":");
        assert_true(rest > 0.0);
        /* The drag changed the volume measurably; the correction restored it. */
        assert_true(fabs(before - rest) / rest > 1e-4);
        assert_true(fabs(after - rest) / rest <= 1e-6);
        assert_non_null(strstr(json, "\"status\":\"corrected\""));
        free(json);
        snprintf(p, sizeof p, "%s/plain.json", r.dir);
        json = mt_test_read_file(p, &len);
        assert_non_null(json);
        assert_null(strstr(json, "\"volume\""));
        free(json);
        mt_test_run_free(&r);
    }
}

static void test_cli_deform_volume_refuses_open_mesh(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/hand_lowres.obj");
    char args[4400];
    snprintf(args, sizeof args,
             "deform '%s/../shared/assets/organic/hand_lowres.obj' --handle 10:0,0.1,0 --volume --out o.obj "
             "--json o.json", getenv("MORPHTABLE_SOURCE_ROOT"));
    mt_test_run_t r = mt_test_run(args);
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "open"));
    char p[4300];
    struct stat st;
    snprintf(p, sizeof p, "%s/o.obj", r.dir);
    assert_int_not_equal(stat(p, &st), 0);
    snprintf(p, sizeof p, "%s/o.json", r.dir);
    assert_int_not_equal(stat(p, &st), 0);
    mt_test_run_free(&r);
}

static void test_cli_deform_solver_plugins(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    const char *good = getenv("MORPHTABLE_TEST_PLUGIN_GOOD");
    const char *bad_abi = getenv("MORPHTABLE_TEST_PLUGIN_BAD_ABI");
    if (!good || !bad_abi) {
        fprintf(stderr, "SKIP: the test plugins are not built\n");
        skip();
    }
    char args[8400];
    /* Without --solver, the loaded plugin is the solver. */
    snprintf(args, sizeof args,
             "deform '%s/assets/spot.obj' --handle 100:0,0.05,0 --solver-plugin '%s' --json d.json "
             "--no-cache", root, good);
    mt_test_run_t r = mt_test_run(args);
    if (r.status != 0)
        fail_msg("deform with a plugin failed (status %d): %s", r.status, r.err);
    char p[4300];
    snprintf(p, sizeof p, "%s/d.json", r.dir);
    size_t len = 0;
    char *json = mt_test_read_file(p, &len);
    assert_non_null(json);
    assert_non_null(strstr(json, "{\"solver\":\"test-translate\","));
    free(json);
    mt_test_run_free(&r);
    /* A plugin of another ABI: refused in one line, exit 1, nothing written. */
    snprintf(args, sizeof args,
             "deform '%s/assets/spot.obj' --handle 100:0,0.05,0 --solver-plugin '%s' --out d.obj "
             "--no-cache", root, bad_abi);
    r = mt_test_run(args);
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "ABI"));
    snprintf(p, sizeof p, "%s/d.obj", r.dir);
    struct stat st;
    assert_int_not_equal(stat(p, &st), 0);
    mt_test_run_free(&r);
}

static int count_substr(const char *s, const char *what)
{
    int n = 0;
    for (const char *p = strstr(s, what); p; p = strstr(p + 1, what))
        n++;
    return n;
}

static void test_cli_bench_frame_json(void **state)
{
    (void)state;
    /* A tiny figure, one run, a few frames: the JSON shape, the six cases,
     * every finger's drag shown in the frame that consumed it. */
    mt_test_run_t r = mt_test_run("bench frame --json --runs 1 --sizes 1000 --frames 3 --size 320x240");
    if (r.status != 0)
        fail_msg("bench frame failed (status %d): %s", r.status, r.err);
    assert_non_null(strstr(r.out, "\"size\":[320,240],\"device\":\""));
    assert_int_equal(count_substr(r.out, "\"frame_ms\":{\"median\":"), 6);
    assert_int_equal(count_substr(r.out, "\"latency_frames\":0,"), 4);
    assert_int_equal(count_substr(r.out, "\"volume\":true"), 3);
    assert_non_null(strstr(r.out, "\"target\":{\"vertices\":20000,\"handles\":4,\"median_ms_max\":16."));
    assert_non_null(strstr(r.out, "\"met\":null,"));
    /* The floor (issue 15): the bare mesh per size, its breakdown, the ratio (null without 20000). */
    assert_int_equal(count_substr(r.out, "\"bare_ms\":{\"median\":"), 1);
    assert_non_null(strstr(r.out, "\"breakdown\":{\"bare\":{\"frame_ms\":"));
    assert_non_null(strstr(r.out, "\"ratio\":null,"));
    assert_non_null(strstr(r.out, "\"ratio_max\":1.25,"));
    mt_test_run_free(&r);
    /* Bad sizes: a usage error in one line. */
    r = mt_test_run("bench frame --sizes 5000,12");
    assert_int_equal(r.status, 2);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "--sizes"));
    mt_test_run_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cli_unknown_flag_is_usage_error),
        cmocka_unit_test(test_cli_bad_size_is_usage_error),
        cmocka_unit_test(test_cli_info_missing_file_fails_in_one_line),
        cmocka_unit_test(test_cli_info_json_of_repo_model),
        cmocka_unit_test(test_cli_info_open_mesh_is_not_closed),
        cmocka_unit_test(test_cli_headless_turntable_writes_pngs),
        cmocka_unit_test(test_cli_headless_bad_model_fails_without_output),
        cmocka_unit_test(test_cli_unknown_device_fails_cleanly),
        cmocka_unit_test(test_cli_partition_json_and_png),
        cmocka_unit_test(test_cli_partition_bad_input),
        cmocka_unit_test(test_cli_partition_auto_and_method),
        cmocka_unit_test(test_cli_headless_part_view),
        cmocka_unit_test(test_cli_deform_keeps_order_and_outside),
        cmocka_unit_test(test_cli_deform_bad_input),
        cmocka_unit_test(test_cli_deform_solver_plugins),
        cmocka_unit_test(test_cli_deform_volume),
        cmocka_unit_test(test_cli_deform_volume_refuses_open_mesh),
        cmocka_unit_test(test_cli_replay_grab_drag_report),
        cmocka_unit_test(test_cli_replay_bad_script),
        cmocka_unit_test(test_cli_replay_volume_on_open_mesh_says_why),
        cmocka_unit_test(test_cli_window_under_xvfb),
        cmocka_unit_test(test_cli_bench_frame_json),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
