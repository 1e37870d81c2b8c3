/* Solver mods end to end: the example plugin built out of the tree as docs/solver-mods.md says, loaded in a headless replay; installed plugins; the fallback from a failing plugin; the command-line errors. */
#include "helpers.h"

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

/* A finger on Spot's front leg (its own part: 48 of its 829 vertices, hoof
 * to belly crease) in Animation mode, dragged forward and up, still down at
 * the end. */
static const char leg_drag[] = "morphtable-replay 1\n"
                               "0    size 640 400\n"
                               "0    ui animation on\n"
                               "100  down 0 0.48 0.54\n"
                               "116  move 0 0.475 0.535\n"
                               "200  move 0 0.465 0.525\n"
                               "300  move 0 0.455 0.515\n"
                               "316  wait\n";
#define SPOT_VERTICES 829

static const char *env_or_skip(const char *name)
{
    const char *v = getenv(name);
    if (!v || !*v) {
        fprintf(stderr, "SKIP: %s is not set (run through meson test)\n", name);
        skip();
    }
    return v;
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Runs a shell command line, returns its exit status (-1 for a signal). */
static int sh(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int sh(const char *fmt, ...)
{
    char cmd[32768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    int s = system(cmd);
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

static double json_number(const char *json, const char *key)
{
    const char *p = strstr(json, key);
    if (!p)
        fail_msg("report lacks %s", key);
    return strtod(p + strlen(key), NULL);
}

/* "x":[a,b,c] -> v */
static void json_vec3(const char *at, const char *key, double v[3])
{
    const char *p = strstr(at, key);
    if (!p)
        fail_msg("report lacks %s", key);
    p += strlen(key);
    for (int i = 0; i < 3; i++) {
        char *end;
        v[i] = strtod(p, &end);
        p = end + 1;
    }
}

/* Rest position of vertex `v` of an OBJ file (its 'v' lines in order). */
static void obj_vertex(const char *path, uint32_t v, double out[3])
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[512];
    uint32_t i = 0;
    while (fgets(line, sizeof line, f))
        if (line[0] == 'v' && line[1] == ' ' && i++ == v) {
            assert_int_equal(sscanf(line + 2, "%lf %lf %lf", &out[0], &out[1], &out[2]), 3);
            fclose(f);
            return;
        }
    fclose(f);
    fail_msg("%s has no vertex %u", path, v);
}

/* The fenced block of docs/solver-mods.md that starts with "```lang": its
 * first line starting with `prefix` (prefix NULL: the whole block). */
static char *doc_snippet(const char *lang, const char *prefix)
{
    size_t len;
    char *doc = mt_test_read_file("docs/solver-mods.md", &len);
    assert_non_null(doc);
    char fence[32];
    snprintf(fence, sizeof fence, "\n```%s\n", lang);
    const char *start = strstr(doc, fence);
    if (!start)
        fail_msg("docs/solver-mods.md has no ```%s block", lang);
    start += strlen(fence);
    const char *end = strstr(start, "\n```");
    assert_non_null(end);
    char *out = NULL;
    if (!prefix) {
        out = strndup(start, (size_t)(end - start) + 1);
    } else {
        for (const char *l = start; l < end && !out; l = strchr(l, '\n') + 1)
            if (!strncmp(l, prefix, strlen(prefix)))
                out = strndup(l, (size_t)(strchr(l, '\n') - l));
        if (!out)
            fail_msg("the ```%s block of docs/solver-mods.md has no line starting '%s'", lang, prefix);
    }
    free(doc);
    return out;
}

/* Installs the ABI header and the .pc file into DIR/root with meson (the
 * `devel` install tag: headers and pkg-config files only) and returns the
 * environment that makes pkg-config find them there. */
static void install_devel(const char *dir, char *env, size_t env_len)
{
    const char *build = env_or_skip("MORPHTABLE_BUILD_ROOT");
    const char *meson = env_or_skip("MORPHTABLE_MESON");
    const char *pcdir = env_or_skip("MORPHTABLE_PKGCONFIG_DIR");
    assert_int_equal(sh("'%s' install -C '%s' --destdir '%s/root' --tags devel --no-rebuild --quiet >'%s/install.txt' 2>&1",
                        meson, build, dir, dir),
                     0);
    /* pkg-config prefixes its -I paths with the sysroot: the tree as if installed. */
    snprintf(env, env_len, "PKG_CONFIG_PATH='%s/root%s' PKG_CONFIG_SYSROOT_DIR='%s/root'", dir, pcdir, dir);
    assert_int_equal(sh("%s pkg-config --exists morphtable-solver", env), 0);
}

/* Copies the example's one source file, alone, into DIR/src. */
static void copy_example(const char *dir)
{
    assert_int_equal(sh("mkdir -p '%s/src' && cp src/solver/plugin/biharmonic.c '%s/src/'", dir, dir), 0);
}

/* The grabbed leg bends: the handle is on its target (the default: nearer
 * to it than to rest), away from rest; vertices
 * of the ROI moved, none outside it; the solver in use is `solver`. */
static void check_leg_bent(const char *report_path, const char *solver)
{
    size_t len;
    char *json = mt_test_read_file(report_path, &len);
    assert_non_null(json);
    char want[128];
    snprintf(want, sizeof want, "\"solver\":\"%s\"", solver);
    if (!strstr(json, want))
        fail_msg("report: %s", json);
    const char *h = strstr(json, "\"handles\":[{");
    assert_non_null(h);
    uint32_t vertex = (uint32_t)json_number(h, "\"vertex\":");
    double target[3], position[3], rest[3];
    json_vec3(h, "\"target\":[", target);
    json_vec3(h, "\"position\":[", position);
    obj_vertex("assets/spot.obj", vertex, rest);
    double moved = 0.0, off = 0.0, drag = 0.0;
    for (int i = 0; i < 3; i++) {
        moved += (position[i] - rest[i]) * (position[i] - rest[i]);
        off += (position[i] - target[i]) * (position[i] - target[i]);
        drag += (target[i] - rest[i]) * (target[i] - rest[i]);
    }
    double diag = json_number(json, "\"rest_diagonal\":");
    assert_true(sqrt(moved) > 0.02 * diag); /* the handle moved ... */
    if (strcmp(solver, "arap-reach"))
        assert_true(sqrt(off) < 1e-4 * diag); /* ... to where the finger took it (hard constraints) */
    else
        assert_true(sqrt(off) < 0.5 * sqrt(drag)); /* ... towards the finger (the default's soft, reach-limited handle) */
    double roi = json_number(json, "\"roi_vertices\":"), n = json_number(json, "\"moved_vertices\":");
    assert_true(roi >= 10 && roi < SPOT_VERTICES / 4); /* a part, not the whole cow */
    assert_true(n >= 0.9 * roi);                       /* the part bends, not only the handle */
    assert_true(json_number(json, "\"moved_outside_rois\":") == 0.0); /* the rest stays put */
    free(json);
}

static void test_solver_mods_out_of_tree_build_bends_part(void **state)
{
    const char *dir = strdup(mt_test_tmpdir());
    char env[16384];
    install_devel(dir, env, sizeof env);
    /* Only the header is installed for plugins, and it needs nothing else. */
    char hdr[8192];
    snprintf(hdr, sizeof hdr, "%s/src/solver_abi_only.c", dir);
    copy_example(dir);
    write_file(hdr, "#include <solver_abi.h>\nint solver_abi_only(void);\nint solver_abi_only(void) { return "
                    "(int)MT_SOLVER_ABI_VERSION; }\n");
    assert_int_equal(sh("cd '%s/src' && %s sh -c 'cc -std=c11 -Wall -Werror -c $(pkg-config --cflags "
                        "morphtable-solver) solver_abi_only.c'",
                        dir, env),
                     0);
    /* Exactly the documented line, in a folder holding nothing but the example. */
    char *line = doc_snippet("sh", "cc -shared");
    print_message("docs' build line: %s\n", line);
    assert_int_equal(sh("cd '%s/src' && %s sh -c '%s' >cc.txt 2>&1", dir, env, line), 0);
    free(line);
    char plugin[8192], script[8192], report[8192];
    snprintf(plugin, sizeof plugin, "%s/src/biharmonic.so", dir);
    snprintf(script, sizeof script, "%s/leg.replay", dir);
    snprintf(report, sizeof report, "%s/r.json", dir);
    write_file(script, leg_drag);
    assert_int_equal(sh("'%s' assets/spot.obj --headless --replay '%s' --capture '%s/shots' --report '%s' "
                        "--solver-plugin '%s' >'%s/out.txt' 2>'%s/err.txt'",
                        mt_test_bin(), script, dir, report, plugin, dir, dir),
                     0);
    check_leg_bent(report, "biharmonic");
    /* The kiosk config takes it too. */
    char ini[8192], out[8192];
    snprintf(ini, sizeof ini, "%s/kiosk.ini", dir);
    snprintf(out, sizeof out, "%s/check.txt", dir);
    write_file(ini, "[kiosk]\nsolver_plugin = src/biharmonic.so\n");
    assert_int_equal(sh("XDG_CONFIG_HOME='%s' '%s' --kiosk --config '%s' --check >'%s' 2>&1", dir, mt_test_bin(),
                        ini, out),
                     0);
    size_t len;
    char *text = mt_test_read_file(out, &len);
    char want[16384];
    snprintf(want, sizeof want, "solver: biharmonic (plugin %s, solver ABI 1)\n", plugin);
    if (!strstr(text, want))
        fail_msg("--check printed: %s", text);
    free(text);
    sh("rm -rf '%s'", dir);
    free((void *)dir);
}

/* The ten-line meson.build of the docs builds the same plugin. */
static void test_solver_mods_meson_file_builds_plugin(void **state)
{
    const char *dir = strdup(mt_test_tmpdir());
    char env[16384];
    install_devel(dir, env, sizeof env);
    copy_example(dir);
    char *file = doc_snippet("meson", NULL);
    int lines = mt_test_count_lines(file);
    assert_true(lines <= 10);
    char p[8192];
    snprintf(p, sizeof p, "%s/src/meson.build", dir);
    write_file(p, file);
    free(file);
    const char *meson = env_or_skip("MORPHTABLE_MESON");
    assert_int_equal(sh("cd '%s/src' && %s '%s' setup b >setup.txt 2>&1 && ninja -C b >ninja.txt 2>&1", dir, env,
                        meson),
                     0);
    mt_test_run_t r;
    char args[8192];
    snprintf(args, sizeof args, "solvers --json --solver-plugin '%s/src/b/biharmonic.so'", dir);
    r = mt_test_run(args);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "{\"name\":\"biharmonic\",\"kind\":\"plugin\",\"source\":\"command line\","));
    assert_non_null(strstr(r.out, "\"abi_version\":1,\"loaded\":true,\"available\":true"));
    mt_test_run_free(&r);
    sh("rm -rf '%s'", dir);
    free((void *)dir);
}

/* Installed in $XDG_DATA_HOME/morphtable/solvers: listed (with a broken
 * neighbour and a crashing one), and found by name by --solver. */
static void test_solver_mods_installed_plugins_listed_and_found(void **state)
{
    const char *example = env_or_skip("MORPHTABLE_SOLVER_PLUGIN_BIHARMONIC");
    const char *no_entry = env_or_skip("MORPHTABLE_TEST_PLUGIN_NO_ENTRY");
    const char *crash = env_or_skip("MORPHTABLE_TEST_PLUGIN_CRASH_ON_LOAD");
    const char *data = strdup(mt_test_tmpdir());
    char solvers[4400];
    snprintf(solvers, sizeof solvers, "%.4096s/morphtable/solvers", data);
    assert_int_equal(sh("mkdir -p '%s' && cp '%s' '%s/biharmonic.so' && cp '%s' '%s/stray.so' && cp '%s' "
                        "'%s/crashy.so'",
                        solvers, example, solvers, no_entry, solvers, crash, solvers),
                     0);
    setenv("XDG_DATA_HOME", data, 1);
    mt_test_run_t r = mt_test_run("solvers --json");
    assert_int_equal(r.status, 0);
    char want[16384 + 1024];
    snprintf(want, sizeof want,
             "{\"name\":\"biharmonic\",\"kind\":\"plugin\",\"source\":\"user\",\"path\":\"%s/biharmonic.so\","
             "\"abi_version\":1,\"loaded\":true,\"available\":true,\"default\":false,\"description\":\"biharmonic",
             solvers);
    if (!strstr(r.out, want))
        fail_msg("solvers --json: %s", r.out);
    snprintf(want, sizeof want,
             "{\"name\":null,\"kind\":\"plugin\",\"source\":\"user\",\"path\":\"%s/stray.so\",\"abi_version\":null,"
             "\"loaded\":false,\"available\":false,\"default\":false,\"description\":null,\"error\":\"solver plugin "
             "%s/stray.so: does not export morphtable_solver_entry()",
             solvers, solvers);
    assert_non_null(strstr(r.out, want));
    snprintf(want, sizeof want, "\"error\":\"solver plugin %s/crashy.so: crashed while loading (signal 6", solvers);
    assert_non_null(strstr(r.out, want));
    assert_non_null(strstr(r.out, "{\"name\":\"arap-reach\",\"kind\":\"built-in\",\"source\":\"built-in\",\"path\":null,"
                                  "\"abi_version\":1,\"loaded\":true,\"available\":true,\"default\":true,"));
    assert_non_null(strstr(r.out, "{\"name\":\"laplacian\",\"kind\":\"built-in\",\"source\":\"built-in\",\"path\":null,"
                                  "\"abi_version\":1,\"loaded\":true,\"available\":true,\"default\":false,"));
    snprintf(want, sizeof want, "\"search_path\":[{\"path\":\"%s\",\"source\":\"user\",\"exists\":true,", solvers);
    assert_non_null(strstr(r.out, want));
    mt_test_run_free(&r);
    /* The text listing says the same, one line each. */
    r = mt_test_run("solvers");
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "  biharmonic      user plugin"));
    assert_non_null(strstr(r.out, "user plugin, broken    solver plugin "));
    mt_test_run_free(&r);

    /* --solver NAME loads the installed file; the leg bends with it. */
    const char *dir = strdup(mt_test_tmpdir());
    char script[8192], report[8192];
    snprintf(script, sizeof script, "%s/leg.replay", dir);
    snprintf(report, sizeof report, "%s/r.json", dir);
    write_file(script, leg_drag);
    assert_int_equal(sh("'%s' assets/spot.obj --headless --replay '%s' --capture '%s/shots' --report '%s' --solver "
                        "biharmonic >'%s/out.txt' 2>'%s/err.txt'",
                        mt_test_bin(), script, dir, report, dir, dir),
                     0);
    check_leg_bent(report, "biharmonic");
    /* A stray file is never loaded unless named: the default replay does not care. */
    assert_int_equal(sh("'%s' assets/spot.obj --headless --replay '%s' --capture '%s/shots' --report '%s' "
                        ">'%s/out.txt' 2>'%s/err.txt'",
                        mt_test_bin(), script, dir, report, dir, dir),
                     0);
    check_leg_bent(report, "arap-reach");
    /* Named, it is refused in one line (bad input: status 1). */
    snprintf(want, sizeof want, "--headless --replay '%s' --solver stray", script);
    r = mt_test_run(want);
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "stray.so: does not export morphtable_solver_entry()"));
    mt_test_run_free(&r);
    unsetenv("XDG_DATA_HOME");
    sh("rm -rf '%s' '%s'", dir, data);
    free((void *)dir);
    free((void *)data);
}

/* A plugin that fails -- an error, a NaN, a result too short or too long --
 * is dropped with a warning and the built-in default bends the leg instead. */
static void test_solver_mods_failing_plugin_falls_back_to_default(void **state)
{
    static const char *const variants[] = {"BIND_ERROR", "SOLVE_ERROR", "SOLVE_NAN", "SOLVE_SHORT", "SOLVE_LONG"};
    const char *dir = strdup(mt_test_tmpdir());
    char script[8192], report[8192], err_path[8192];
    snprintf(script, sizeof script, "%s/leg.replay", dir);
    snprintf(report, sizeof report, "%s/r.json", dir);
    snprintf(err_path, sizeof err_path, "%s/err.txt", dir);
    write_file(script, leg_drag);
    for (size_t i = 0; i < sizeof variants / sizeof variants[0]; i++) {
        char var[64];
        snprintf(var, sizeof var, "MORPHTABLE_TEST_PLUGIN_%s", variants[i]);
        const char *plugin = env_or_skip(var);
        unlink(report);
        int rc = sh("'%s' assets/spot.obj --headless --replay '%s' --capture '%s/shots' --report '%s' "
                    "--solver-plugin '%s' >'%s/out.txt' 2>'%s'",
                    mt_test_bin(), script, dir, report, plugin, dir, err_path);
        size_t len;
        char *err = mt_test_read_file(err_path, &len);
        if (rc != 0 || !strstr(err, "dropping solver 'test-translate' for this session, 'arap-reach' takes over"))
            fail_msg("%s: status %d, stderr: %s", variants[i], rc, err);
        free(err);
        check_leg_bent(report, "arap-reach");
    }
    sh("rm -rf '%s'", dir);
    free((void *)dir);
}

/* The Next model control keeps the chosen solver (a kiosk's playlist). */
static void test_solver_mods_next_model_keeps_the_solver(void **state)
{
    const char *root = env_or_skip("MORPHTABLE_SOURCE_ROOT");
    const char *dir = strdup(mt_test_tmpdir());
    char script[8192], report[8192];
    snprintf(script, sizeof script, "%s/next.replay", dir);
    snprintf(report, sizeof report, "%s/r.json", dir);
    write_file(script, "morphtable-replay 1\n0 size 320 200\n50 ui next-model\n100 wait\n");
    assert_int_equal(sh("'%s' '%s/assets/spot.obj' '%s/assets/spot.obj' --headless --replay '%s' --capture '%s/shots' "
                        "--report '%s' --solver arap >'%s/out.txt' 2>&1",
                        mt_test_bin(), root, root, script, dir, report, dir),
                     0);
    size_t len;
    char *json = mt_test_read_file(report, &len);
    assert_non_null(json);
    if (!strstr(json, "\"solver\":\"arap\""))
        fail_msg("report: %s", json);
    free(json);
    sh("rm -rf '%s'", dir);
    free((void *)dir);
}

/* `args` with "MODEL" replaced by the quoted full path of assets/spot.obj
 * (mt_test_run works in a temp folder). */
static void with_model(char *out, size_t len, const char *args, const char *root)
{
    const char *m = strstr(args, "MODEL");
    if (m)
        snprintf(out, len, "%.*s'%s/assets/spot.obj'%s", (int)(m - args), args, root, m + strlen("MODEL"));
    else
        snprintf(out, len, "%s", args);
}

/* The command-line contract: a wrong name is usage (2), a broken file is bad input (1). */
static void test_solver_mods_command_line_errors(void **state)
{
    static const struct {
        const char *args;
        int status;
        const char *words;
    } cases[] = {
        {"--headless --solver cholesky", 2,
         "morphtable: unknown solver 'cholesky' (available: laplacian, laplacian-rot, arap"},
        {"--solver ../x", 2, "solver name '../x'"},
        {"--headless --solver", 2, "option '--solver' needs a value"},
        {"--headless --solver-plugin gone.so", 1, "morphtable: solver plugin gone.so: No such file or directory"},
        {"--headless --solver-plugin", 2, "option '--solver-plugin' needs a value"},
        {"--headless --solver-plugin=", 2, "--solver-plugin needs a PATH"},
        {"--headless --solver-plugin /etc/hostname", 1, "cannot be loaded as a shared object"},
        {"deform MODEL --handle 1:0,0,0.1 --solver cholesky", 2, "deform: unknown solver 'cholesky'"},
        {"deform MODEL --handle 1:0,0,0.1 --solver-plugin gone.so", 1, "deform: solver plugin gone.so"},
        {"solvers --solver-plugin gone.so", 1, "solvers: solver plugin gone.so: No such file or directory"},
        {"solvers --frob", 2, "solvers: unknown option or argument '--frob'"},
    };
    const char *root = env_or_skip("MORPHTABLE_SOURCE_ROOT");
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[8192];
        with_model(args, sizeof args, cases[i].args, root);
        mt_test_run_t r = mt_test_run(args);
        if (r.status != cases[i].status || mt_test_count_lines(r.err) != 1 || !strstr(r.err, cases[i].words))
            fail_msg("'%s': status %d, stderr '%s' (expected %d with '%s')", args, r.status, r.err,
                     cases[i].status, cases[i].words);
        mt_test_run_free(&r);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_solver_mods_out_of_tree_build_bends_part),
        cmocka_unit_test(test_solver_mods_meson_file_builds_plugin),
        cmocka_unit_test(test_solver_mods_installed_plugins_listed_and_found),
        cmocka_unit_test(test_solver_mods_failing_plugin_falls_back_to_default),
        cmocka_unit_test(test_solver_mods_next_model_keeps_the_solver),
        cmocka_unit_test(test_solver_mods_command_line_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
