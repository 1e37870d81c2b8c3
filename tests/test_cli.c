/* End-to-end tests of the command-line contract: exit statuses, one-line errors, info output, headless capture. */
#include "helpers.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *bin(void)
{
    const char *b = getenv("MORPHTABLE_BIN");
    assert_non_null(b);
    return b;
}

/* Runs `morphtable ARGS` through the shell, stdout and stderr into files of a
 * fresh temp dir; returns the exit status (or -1 for a signal). */
typedef struct run_result {
    int status;
    char *out, *err;
    size_t out_len, err_len;
    char dir[4096];
} run_result_t;

static run_result_t run(const char *args)
{
    run_result_t r = {0};
    snprintf(r.dir, sizeof r.dir, "%s", mt_test_tmpdir());
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s >out.txt 2>err.txt", r.dir, bin(), args);
    int s = system(cmd);
    r.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
    char p[4200];
    snprintf(p, sizeof p, "%s/out.txt", r.dir);
    r.out = mt_test_read_file(p, &r.out_len);
    snprintf(p, sizeof p, "%s/err.txt", r.dir);
    r.err = mt_test_read_file(p, &r.err_len);
    assert_non_null(r.out);
    assert_non_null(r.err);
    return r;
}

static void run_free(run_result_t *r)
{
    free(r->out);
    free(r->err);
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", r->dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", r->dir);
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

static void test_cli_unknown_flag_is_usage_error(void **state)
{
    (void)state;
    run_result_t r = run("--no-such-flag");
    assert_int_equal(r.status, 2);
    assert_int_equal(count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "--no-such-flag"));
    run_free(&r);
}

static void test_cli_bad_size_is_usage_error(void **state)
{
    (void)state;
    run_result_t r = run("--headless --size 12by4");
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--size"));
    run_free(&r);
}

static void test_cli_info_missing_file_fails_in_one_line(void **state)
{
    (void)state;
    run_result_t r = run("info does-not-exist.obj");
    assert_int_equal(r.status, 1);
    assert_int_equal(count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "does-not-exist.obj"));
    assert_int_equal(r.out_len, 0);
    run_free(&r);
}

static void test_cli_info_json_of_repo_model(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    assert_non_null(root);
    char args[4200];
    snprintf(args, sizeof args, "info '%s/assets/spot.obj' --json", root);
    run_result_t r = run(args);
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
    run_free(&r);
}

static void test_cli_info_open_mesh_is_not_closed(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/hand_lowres.obj");
    char args[4200];
    snprintf(args, sizeof args, "info '%s/../shared/assets/organic/hand_lowres.obj' --json",
             getenv("MORPHTABLE_SOURCE_ROOT"));
    run_result_t r = run(args);
    assert_int_equal(r.status, 0);
    /* MANIFEST.md: 810 vertices, 1602 faces, 16 boundary edges. */
    assert_non_null(strstr(r.out, "\"vertices\":810,"));
    assert_non_null(strstr(r.out, "\"faces\":1602,"));
    assert_non_null(strstr(r.out, "\"boundary_edges\":16,"));
    assert_non_null(strstr(r.out, "\"closed\":false"));
    run_free(&r);
}

static void test_cli_headless_turntable_writes_pngs(void **state)
{
    (void)state;
    run_result_t r = run("--headless --size 160x100 --frames 3 --capture shots");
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
    run_free(&r);
}

static void test_cli_headless_bad_model_fails_without_output(void **state)
{
    (void)state;
    run_result_t r = run("--headless --capture shots missing-model.obj");
    assert_int_equal(r.status, 1);
    assert_int_equal(count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "missing-model.obj"));
    char p[4300];
    snprintf(p, sizeof p, "%s/shots", r.dir);
    struct stat st;
    assert_int_not_equal(stat(p, &st), 0); /* nothing created for a model that failed */
    run_free(&r);
}

static void test_cli_unknown_device_fails_cleanly(void **state)
{
    (void)state;
    run_result_t r = run("--headless --frames 1 --device no-such-gpu-xyz");
    assert_int_equal(r.status, 1);
    assert_int_equal(count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "no-such-gpu-xyz"));
    run_free(&r);
}

static void test_cli_partition_json_and_png(void **state)
{
    (void)state;
    char args[4200];
    snprintf(args, sizeof args,
             "partition '%s/assets/spot.obj' --all --json p.json --png p.png --size 160x120 --no-cache",
             getenv("MORPHTABLE_SOURCE_ROOT"));
    run_result_t r = run(args);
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
    run_free(&r);
}

static void test_cli_partition_bad_input(void **state)
{
    (void)state;
    run_result_t r = run("partition missing.obj --all");
    assert_int_equal(r.status, 1);
    assert_int_equal(count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "missing.obj"));
    run_free(&r);
    char args[4200];
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --k 4", getenv("MORPHTABLE_SOURCE_ROOT"));
    r = run(args);
    assert_int_equal(r.status, 2);
    run_free(&r);
    /* An output folder that does not exist: exit 1, nothing written. */
    snprintf(args, sizeof args, "partition '%s/assets/spot.obj' --json no/such/dir/p.json",
             getenv("MORPHTABLE_SOURCE_ROOT"));
    r = run(args);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "no/such/dir/p.json"));
    run_free(&r);
    r = run("bench no-such-benchmark");
    assert_int_equal(r.status, 2);
    run_free(&r);
}

static void test_cli_headless_part_view(void **state)
{
    (void)state;
    /* The part view waits for the job thread and colours the model: the
     * frame differs from the plain white one. */
    char args[8300];
    snprintf(args, sizeof args,
             "--headless --size 120x90 --frames 1 --capture plain && '%s' --headless --size 120x90 "
             "--frames 1 --capture parts --parts 7", bin());
    run_result_t r = run(args);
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
    run_free(&r);
    r = run("--headless --parts 12");
    assert_int_equal(r.status, 2);
    run_free(&r);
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
             ">out.txt 2>err.txt", dir, bin());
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
        cmocka_unit_test(test_cli_headless_part_view),
        cmocka_unit_test(test_cli_window_under_xvfb),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
