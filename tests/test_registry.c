/* Solver registry and plugin ABI: built-ins by name, the example plugin against the built-in, every refusal. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/mesh.h"
#include "solver/registry.h"
#include "solver/solver_abi.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Plugin paths come from tests/meson.build (the modules are built for the
 * test); a run outside meson without them skips the plugin cases. */
static const char *plugin_path(const char *env)
{
    const char *p = getenv(env);
    if (!p || !*p) {
        fprintf(stderr, "SKIP: %s is not set (run through meson test)\n", env);
        return NULL;
    }
    return p;
}
#define REQUIRE_PLUGIN(var, env)                                                                   \
    const char *var = plugin_path(env);                                                            \
    if (!var)                                                                                      \
    skip()

static int unload(void **state)
{
    solver_unload_all();
    return 0;
}

/* ---- a tiny ROI ---------------------------------------------------------- */

/* An (N+1)×(N+1) grid, slightly bent so that it is not planar; the outer ring
 * is the fixed boundary, the centre vertex and its 1-ring are handle 0 and,
 * when two handles are asked for, the vertex (2,2) is handle 1. */
#define N 8
/* laplacian, laplacian-rot, arap (test_registry_builtins_found checks them). */
#define BUILTINS 3u
#define NV ((N + 1) * (N + 1))

typedef struct roi_fixture {
    mesh_t m;
    mesh_topology_t t;
    uint8_t role[NV];
    uint32_t handle_of[NV];
    mt_solver_roi_t roi;
} roi_fixture_t;

static void roi_fixture_build(roi_fixture_t *f, uint32_t handles)
{
    memset(f, 0, sizeof *f);
    assert_int_equal(mesh_alloc(&f->m, NV, 2 * N * N), 0);
    for (uint32_t j = 0; j <= N; j++)
        for (uint32_t i = 0; i <= N; i++) {
            float *p = f->m.positions + 3 * (j * (N + 1) + i);
            float x = (float)i / N, y = (float)j / N;
            p[0] = x, p[1] = y, p[2] = 0.2f * x * x - 0.1f * y;
        }
    uint32_t *q = f->m.faces;
    for (uint32_t j = 0; j < N; j++)
        for (uint32_t i = 0; i < N; i++) {
            uint32_t a = j * (N + 1) + i, b = a + 1, c = a + N + 1, d = c + 1;
            q[0] = a, q[1] = b, q[2] = d, q[3] = a, q[4] = d, q[5] = c;
            q += 6;
        }
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
    assert_int_equal(f->t.welded_count, NV);
    uint32_t centre = (N / 2) * (N + 1) + N / 2;
    for (uint32_t v = 0; v < NV; v++) {
        uint32_t i = v % (N + 1), j = v / (N + 1);
        f->role[v] = (i == 0 || j == 0 || i == N || j == N) ? MT_SOLVER_BOUNDARY : MT_SOLVER_FREE;
        f->handle_of[v] = UINT32_MAX;
    }
    f->role[centre] = MT_SOLVER_HANDLE, f->handle_of[centre] = 0;
    for (uint32_t k = f->t.vv_offset[centre]; k < f->t.vv_offset[centre + 1]; k++)
        f->role[f->t.vv[k]] = MT_SOLVER_HANDLE, f->handle_of[f->t.vv[k]] = 0;
    if (handles > 1) {
        uint32_t v = 2 * (N + 1) + 2;
        f->role[v] = MT_SOLVER_HANDLE, f->handle_of[v] = 1;
    }
    f->roi = (mt_solver_roi_t){
        .n = NV,
        .rest = f->m.positions,
        .nbr_offset = f->t.vv_offset,
        .nbr = f->t.vv,
        .face_count = f->t.face_count,
        .faces = f->t.faces,
        .role = f->role,
        .handle_of = f->handle_of,
        .handle_count = handles,
    };
}

static void roi_fixture_free(roi_fixture_t *f)
{
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
}

/* Binds `vt` to the fixture and solves for translations `t`. */
static void bind_and_solve(const mt_solver_vtable_t *vt, const roi_fixture_t *f, const float *t, float *out)
{
    char err[256] = "";
    void *state = NULL;
    mt_solver_options_t opt = {0};
    int rc = vt->bind(&f->roi, &opt, &state, err, sizeof err);
    if (rc)
        fail_msg("%s: bind failed (%d): %s", vt->name, rc, err);
    rc = vt->solve(state, t, out, err, sizeof err);
    if (rc)
        fail_msg("%s: solve failed (%d): %s", vt->name, rc, err);
    vt->release(state);
}

/* ---- built-ins ----------------------------------------------------------- */

static void test_registry_builtins_found(void **state)
{
    static const char *const names[] = {"laplacian", "laplacian-rot", "arap"};
    assert_int_equal(solver_count(), BUILTINS);
    for (uint32_t i = 0; i < BUILTINS; i++) {
        const mt_solver_vtable_t *vt = solver_find(names[i]);
        assert_non_null(vt);
        assert_ptr_equal(vt, solver_at(i));
        assert_string_equal(vt->name, names[i]);
        assert_false(solver_is_plugin(vt));
        mt_diag_t d = {{0}};
        assert_int_equal(solver_vtable_check(vt, "built-in solver", &d), 0);
        assert_non_null(vt->description);
    }
    assert_non_null(solver_find(SOLVER_DEFAULT_NAME));
}

static void test_registry_unknown_name(void **state)
{
    assert_null(solver_find("no-such-solver"));
    assert_null(solver_find("Laplacian")); /* exact, case-sensitive */
    assert_null(solver_find("laplacian "));
    assert_null(solver_find(""));
    assert_null(solver_find(NULL));
    assert_null(solver_at(BUILTINS));
    assert_null(solver_at(UINT32_MAX));
}

static void test_registry_list_names_every_solver(void **state)
{
    char buf[256];
    size_t n = solver_list(buf, sizeof buf);
    assert_string_equal(buf, "laplacian, laplacian-rot, arap");
    assert_int_equal(n, strlen(buf));
    /* Too small: cut and marked, still terminated, full length reported. */
    char small[12];
    assert_int_equal(solver_list(small, sizeof small), n);
    assert_int_equal(strlen(small), sizeof small - 1);
    assert_string_equal(small + sizeof small - 4, "...");
    assert_int_equal(solver_list(NULL, 0), n);
}

static void test_registry_vtable_check_names_the_problem(void **state)
{
    mt_solver_vtable_t vt = *solver_find("laplacian");
    mt_diag_t d = {{0}};
    vt.abi_version = 7;
    assert_int_equal(solver_vtable_check(&vt, "solver x", &d), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "solver x was built for solver ABI 7, this morphtable speaks 1"));
    vt = *solver_find("laplacian");
    vt.name = "two words";
    assert_int_equal(solver_vtable_check(&vt, "solver x", &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "'two words'"));
    vt.name = NULL;
    assert_int_equal(solver_vtable_check(&vt, "solver x", &d), MT_ERR_FORMAT);
    vt = *solver_find("laplacian");
    vt.release = NULL;
    assert_int_equal(solver_vtable_check(&vt, "solver x", &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "no release function"));
    assert_int_equal(solver_vtable_check(NULL, "solver x", &d), MT_ERR_FORMAT);
}

/* ---- the example plugin -------------------------------------------------- */

static void test_registry_example_plugin_matches_builtin(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_SOLVER_PLUGIN_LAPLACIAN");
    const mt_solver_vtable_t *vt = NULL;
    mt_diag_t d = {{0}};
    int rc = solver_load_plugin(path, &vt, &d);
    if (rc)
        fail_msg("%s", d.msg);
    assert_non_null(vt);
    assert_string_equal(vt->name, "laplacian-plugin");
    assert_ptr_equal(solver_find("laplacian-plugin"), vt);
    assert_true(solver_is_plugin(vt));
    assert_int_equal(solver_count(), BUILTINS + 1);
    assert_ptr_equal(solver_at(BUILTINS), vt);
    char list[256];
    solver_list(list, sizeof list);
    assert_non_null(strstr(list, ", laplacian-plugin"));
    assert_string_equal(strstr(list, ", laplacian-plugin"), ", laplacian-plugin");

    const mt_solver_vtable_t *builtin = solver_find("laplacian");
    /* The plugin's code is its own copy, not the host's functions. */
    assert_ptr_not_equal(vt->bind, builtin->bind);
    for (uint32_t handles = 1; handles <= 2; handles++) {
        roi_fixture_t f;
        roi_fixture_build(&f, handles);
        const float t[6] = {0.05f, -0.02f, 0.3f, -0.1f, 0.0f, 0.1f};
        float a[3 * NV], b[3 * NV];
        bind_and_solve(builtin, &f, t, a);
        bind_and_solve(vt, &f, t, b);
        /* Same source, same flags, same CHOLMOD: bit-identical. */
        assert_memory_equal(a, b, sizeof a);
        /* And a sane answer: handles on target, boundary at rest, a bump. */
        for (uint32_t v = 0; v < NV; v++)
            for (int c = 0; c < 3; c++) {
                float want = f.m.positions[3 * v + c];
                if (f.role[v] == MT_SOLVER_HANDLE)
                    want += t[3 * f.handle_of[v] + c];
                if (f.role[v] != MT_SOLVER_FREE)
                    assert_float_equal(b[3 * v + c], want, 1e-5f);
                assert_true(b[3 * v + c] == b[3 * v + c]); /* no NaN */
            }
        roi_fixture_free(&f);
    }
}

static void test_registry_toy_plugin_solves(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_TEST_PLUGIN_GOOD");
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *vt = NULL;
    assert_int_equal(solver_load_plugin(path, &vt, &d), 0);
    assert_ptr_equal(solver_find("test-translate"), vt);
    roi_fixture_t f;
    roi_fixture_build(&f, 1);
    const float t[3] = {0.0f, 0.0f, 1.0f};
    float out[3 * NV];
    bind_and_solve(vt, &f, t, out);
    uint32_t centre = (N / 2) * (N + 1) + N / 2;
    assert_float_equal(out[3 * centre + 2], f.m.positions[3 * centre + 2] + 1.0f, 0.0f);
    assert_float_equal(out[2], f.m.positions[2], 0.0f);
    roi_fixture_free(&f);
}

/* ---- refusals ------------------------------------------------------------ */

/* Loads `path`, expects `code` and `needle` in the message, and nothing registered. */
static void expect_refusal(const char *path, int code, const char *needle)
{
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *vt = (const mt_solver_vtable_t *)&d; /* must be reset to NULL */
    int rc = solver_load_plugin(path, &vt, &d);
    if (rc != code)
        fail_msg("%s: expected %s, got %s (%s)", path ? path : "(null)", mt_err_name(code), mt_err_name(rc),
                 d.msg);
    assert_null(vt);
    if (!strstr(d.msg, needle))
        fail_msg("message '%s' lacks '%s'", d.msg, needle);
    assert_null(strchr(d.msg, '\n'));
    assert_int_equal(solver_count(), BUILTINS);
    print_message("refused as expected: %s\n", d.msg);
}

static void test_registry_wrong_abi_refused(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_TEST_PLUGIN_BAD_ABI");
    char want[512];
    snprintf(want, sizeof want, "solver plugin %s was built for solver ABI 2, this morphtable speaks 1", path);
    expect_refusal(path, MT_ERR_UNSUPPORTED, want);
    assert_null(solver_find("test-bad-abi"));
}

static void test_registry_missing_file_refused(void **state)
{
    expect_refusal("tests/no-such-plugin.so", MT_ERR_NOENT,
                   "solver plugin tests/no-such-plugin.so: No such file or directory");
    expect_refusal("/nonexistent/dir/x.so", MT_ERR_NOENT, "/nonexistent/dir/x.so");
    expect_refusal("", MT_ERR_INVALID, "no path");
    expect_refusal(NULL, MT_ERR_INVALID, "no path");
}

static void test_registry_bare_name_is_not_searched(void **state)
{
    /* "libm.so.6" is on the library path, but a bare name means ./libm.so.6. */
    expect_refusal("libm.so.6", MT_ERR_NOENT, "solver plugin libm.so.6: No such file");
}

static void test_registry_not_a_shared_object_refused(void **state)
{
    /* Tests run in the source root: a text file and a folder. */
    expect_refusal("tests/meson.build", MT_ERR_FORMAT, "cannot be loaded as a shared object: ");
    expect_refusal("tests", MT_ERR_FORMAT, "not a regular file");
}

static void test_registry_missing_symbol_refused(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_TEST_PLUGIN_NO_ENTRY");
    expect_refusal(path, MT_ERR_FORMAT, "does not export morphtable_solver_entry()");
}

static void test_registry_null_vtable_refused(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_TEST_PLUGIN_NULL_VTABLE");
    expect_refusal(path, MT_ERR_UNSUPPORTED, "returned no solver");
}

static void test_registry_missing_function_refused(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_TEST_PLUGIN_NO_SOLVE");
    expect_refusal(path, MT_ERR_FORMAT, "solver 'test-translate' has no solve function");
    assert_null(solver_find("test-translate"));
}

static void test_registry_builtin_name_refused(void **state)
{
    REQUIRE_PLUGIN(path, "MORPHTABLE_TEST_PLUGIN_BUILTIN_NAME");
    const mt_solver_vtable_t *builtin = solver_find("laplacian");
    expect_refusal(path, MT_ERR_INVALID, "solver name 'laplacian' is taken by a built-in solver");
    assert_ptr_equal(solver_find("laplacian"), builtin);
}

static void test_registry_duplicate_plugin_refused(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    REQUIRE_PLUGIN(twin, "MORPHTABLE_TEST_PLUGIN_GOOD_TWIN");
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *vt = NULL;
    assert_int_equal(solver_load_plugin(good, &vt, &d), 0);
    char want[512];
    snprintf(want, sizeof want, "solver name 'test-translate' is taken by the plugin loaded from %s", good);
    /* Another file with the same solver name, and the same file again. */
    mt_diag_t d2 = {{0}};
    assert_int_equal(solver_load_plugin(twin, NULL, &d2), MT_ERR_INVALID);
    assert_non_null(strstr(d2.msg, want));
    assert_int_equal(solver_load_plugin(good, NULL, &d2), MT_ERR_INVALID);
    assert_non_null(strstr(d2.msg, want));
    assert_int_equal(solver_count(), BUILTINS + 1);
    /* The first stays usable after the refusals closed their references. */
    assert_ptr_equal(solver_find("test-translate"), vt);
    roi_fixture_t f;
    roi_fixture_build(&f, 1);
    const float t[3] = {1.0f, 0.0f, 0.0f};
    float out[3 * NV];
    bind_and_solve(vt, &f, t, out);
    roi_fixture_free(&f);
}

static void test_registry_unload_all_forgets_plugins(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    mt_diag_t d = {{0}};
    assert_int_equal(solver_load_plugin(good, NULL, &d), 0);
    assert_int_equal(solver_count(), BUILTINS + 1);
    solver_unload_all();
    assert_int_equal(solver_count(), BUILTINS);
    assert_null(solver_find("test-translate"));
    assert_non_null(solver_find("arap"));
    solver_unload_all(); /* twice is fine */
    /* And it loads again afterwards. */
    assert_int_equal(solver_load_plugin(good, NULL, &d), 0);
    assert_non_null(solver_find("test-translate"));
}

static void test_registry_plugins_from_args(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    REQUIRE_PLUGIN(example, "MORPHTABLE_SOLVER_PLUGIN_LAPLACIAN");
    char eq[4096];
    snprintf(eq, sizeof eq, "--solver-plugin=%s", example);
    char *argv[] = {"deform", "model.obj", "--solver", "test-translate", "--solver-plugin", (char *)good, eq, "--k", "7"};
    mt_diag_t d = {{0}};
    assert_int_equal(solver_load_plugins_from_args(9, argv, 1, &d), 2);
    assert_non_null(solver_find("test-translate"));
    assert_non_null(solver_find("laplacian-plugin"));
    solver_unload_all();

    char *none[] = {"deform", "model.obj", "--k", "7"};
    assert_int_equal(solver_load_plugins_from_args(4, none, 1, &d), 0);

    char *missing[] = {"deform", "model.obj", "--solver-plugin"};
    assert_int_equal(solver_load_plugins_from_args(3, missing, 1, &d), MT_ERR_USAGE);
    assert_non_null(strstr(d.msg, "--solver-plugin needs a PATH"));
    char *empty[] = {"deform", "--solver-plugin="};
    assert_int_equal(solver_load_plugins_from_args(2, empty, 1, &d), MT_ERR_USAGE);

    /* The first refusal stops the scan and is reported as is. */
    char *bad[] = {"deform", "--solver-plugin", "tests/no-such-plugin.so", "--solver-plugin", (char *)good};
    assert_int_equal(solver_load_plugins_from_args(5, bad, 1, &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, "tests/no-such-plugin.so"));
    assert_null(solver_find("test-translate"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_registry_builtins_found, unload),
        cmocka_unit_test_teardown(test_registry_unknown_name, unload),
        cmocka_unit_test_teardown(test_registry_list_names_every_solver, unload),
        cmocka_unit_test_teardown(test_registry_vtable_check_names_the_problem, unload),
        cmocka_unit_test_teardown(test_registry_example_plugin_matches_builtin, unload),
        cmocka_unit_test_teardown(test_registry_toy_plugin_solves, unload),
        cmocka_unit_test_teardown(test_registry_wrong_abi_refused, unload),
        cmocka_unit_test_teardown(test_registry_missing_file_refused, unload),
        cmocka_unit_test_teardown(test_registry_bare_name_is_not_searched, unload),
        cmocka_unit_test_teardown(test_registry_not_a_shared_object_refused, unload),
        cmocka_unit_test_teardown(test_registry_missing_symbol_refused, unload),
        cmocka_unit_test_teardown(test_registry_null_vtable_refused, unload),
        cmocka_unit_test_teardown(test_registry_missing_function_refused, unload),
        cmocka_unit_test_teardown(test_registry_builtin_name_refused, unload),
        cmocka_unit_test_teardown(test_registry_duplicate_plugin_refused, unload),
        cmocka_unit_test_teardown(test_registry_unload_all_forgets_plugins, unload),
        cmocka_unit_test_teardown(test_registry_plugins_from_args, unload),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
