/* Solver registry and plugin ABI: built-ins by name, the biharmonic example plugin, every refusal, installed plugins, probing, the checked calls. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/mesh.h"
#include "solver/registry.h"
#include "solver/solver_abi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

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
/* laplacian, laplacian-rot, arap, arap-reach (test_registry_builtins_found checks them). */
#define BUILTINS 4u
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
    static const char *const names[] = {"laplacian", "laplacian-rot", "arap", "arap-reach"};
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
    assert_string_equal(buf, "laplacian, laplacian-rot, arap, arap-reach");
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

/* ---- the example plugin: biharmonic --------------------------------------- */

static const mt_solver_vtable_t *load_biharmonic(void)
{
    const char *path = plugin_path("MORPHTABLE_SOLVER_PLUGIN_BIHARMONIC");
    if (!path)
        return NULL;
    const mt_solver_vtable_t *vt = NULL;
    mt_diag_t d = {{0}};
    if (solver_load_plugin(path, &vt, &d))
        fail_msg("%s", d.msg);
    return vt;
}

/* The bending energy the plugin minimises, computed here from its
 * definition (uniform weights): Σ over inner vertices of |d_i − mean of the
 * 1-ring|², d = out − rest. */
static double umbrella_energy(const roi_fixture_t *f, const float *out, const double *perturb, double eps)
{
    double e = 0.0;
    for (uint32_t i = 0; i < NV; i++) {
        if (f->role[i] == MT_SOLVER_BOUNDARY)
            continue;
        uint32_t a = f->t.vv_offset[i], b = f->t.vv_offset[i + 1];
        for (int c = 0; c < 3; c++) {
            double di = out[3 * i + c] - f->m.positions[3 * i + c] + (perturb ? eps * perturb[3 * i + c] : 0.0);
            double mean = 0.0;
            for (uint32_t k = a; k < b; k++) {
                uint32_t j = f->t.vv[k];
                mean += out[3 * j + c] - f->m.positions[3 * j + c] + (perturb ? eps * perturb[3 * j + c] : 0.0);
            }
            mean /= (double)(b - a);
            e += (di - mean) * (di - mean);
        }
    }
    return e;
}

static void test_registry_biharmonic_plugin_loads(void **state)
{
    const mt_solver_vtable_t *vt = load_biharmonic();
    if (!vt)
        skip();
    assert_string_equal(vt->name, "biharmonic");
    assert_ptr_equal(solver_find("biharmonic"), vt);
    assert_true(solver_is_plugin(vt));
    assert_string_equal(solver_plugin_path(vt), getenv("MORPHTABLE_SOLVER_PLUGIN_BIHARMONIC"));
    assert_null(solver_plugin_path(solver_find("laplacian")));
    assert_int_equal(solver_count(), BUILTINS + 1);
    assert_ptr_equal(solver_at(BUILTINS), vt);
    char list[256];
    solver_list(list, sizeof list);
    assert_string_equal(list, "laplacian, laplacian-rot, arap, arap-reach, biharmonic");
    /* Its own code: nothing of the built-ins (it links only libc and libm). */
    for (uint32_t i = 0; i < BUILTINS; i++)
        assert_ptr_not_equal(vt->bind, solver_at(i)->bind);
}

/* Handles on target, the ring at rest, and the free vertices pulled along t
 * by a weight that falls from the handle to the ring. */
static void test_registry_biharmonic_bends_with_smooth_falloff(void **state)
{
    const mt_solver_vtable_t *vt = load_biharmonic();
    if (!vt)
        skip();
    roi_fixture_t f;
    roi_fixture_build(&f, 1);
    const float t[3] = {0.1f, -0.05f, 0.3f};
    float out[3 * NV];
    bind_and_solve(vt, &f, t, out);
    double tt = (double)t[0] * t[0] + (double)t[1] * t[1] + (double)t[2] * t[2];
    /* Mean weight g = d·t/|t|² by Chebyshev distance from the centre: 1 on
     * the handle (distance 0, 1), then falling, 0 on the ring (distance 4). */
    double g_sum[N / 2 + 1] = {0};
    uint32_t g_count[N / 2 + 1] = {0};
    for (uint32_t v = 0; v < NV; v++) {
        int i = (int)(v % (N + 1)) - N / 2, j = (int)(v / (N + 1)) - N / 2;
        int ring = abs(i) > abs(j) ? abs(i) : abs(j);
        double d[3], dt = 0.0;
        for (int c = 0; c < 3; c++) {
            d[c] = (double)out[3 * v + c] - f.m.positions[3 * v + c];
            dt += d[c] * t[c];
            assert_true(isfinite(out[3 * v + c]));
        }
        double g = dt / tt;
        /* d is parallel to t: one scalar field for x, y and z. */
        for (int c = 0; c < 3; c++)
            assert_true(fabs(d[c] - g * t[c]) < 1e-6);
        if (f.role[v] == MT_SOLVER_HANDLE)
            assert_true(fabs(g - 1.0) < 1e-6);
        if (f.role[v] == MT_SOLVER_BOUNDARY)
            assert_true(g == 0.0);
        if (f.role[v] == MT_SOLVER_FREE)
            assert_true(g > 0.0 && g < 1.0);
        g_sum[ring] += g, g_count[ring]++;
    }
    double g2 = g_sum[2] / g_count[2], g3 = g_sum[3] / g_count[3];
    print_message("biharmonic falloff: 1, %.3f, %.3f, 0\n", g2, g3);
    assert_true(1.0 > g2 && g2 > g3 && g3 > 0.0);
    roi_fixture_free(&f);
}

/* It is the minimiser of the bending energy (computed here independently):
 * any perturbation of the free vertices raises it, and the built-in
 * laplacian's answer under the same constraints bends more. */
static void test_registry_biharmonic_minimises_bending(void **state)
{
    const mt_solver_vtable_t *vt = load_biharmonic();
    if (!vt)
        skip();
    roi_fixture_t f;
    roi_fixture_build(&f, 2);
    const float t[6] = {0.05f, -0.02f, 0.3f, -0.1f, 0.0f, 0.1f};
    float out[3 * NV], lap[3 * NV];
    bind_and_solve(vt, &f, t, out);
    bind_and_solve(solver_find("laplacian"), &f, t, lap);
    double e0 = umbrella_energy(&f, out, NULL, 0.0);
    assert_true(e0 > 0.0);
    assert_true(e0 < umbrella_energy(&f, lap, NULL, 0.0));
    double perturb[3 * NV];
    srand(12);
    for (int trial = 0; trial < 20; trial++) {
        for (uint32_t v = 0; v < NV; v++)
            for (int c = 0; c < 3; c++)
                perturb[3 * v + c] = f.role[v] == MT_SOLVER_FREE ? rand() / (double)RAND_MAX - 0.5 : 0.0;
        for (int sign = -1; sign <= 1; sign += 2) {
            double e = umbrella_energy(&f, out, perturb, sign * 0.01);
            if (!(e > e0))
                fail_msg("trial %d: a perturbation lowers the energy %.9g to %.9g", trial, e0, e);
        }
    }
    roi_fixture_free(&f);
}

/* A closed torus with two handle bands and no fixed ring: when both handles
 * move by the same t, the constant field d = t has zero energy, so the whole
 * mesh translates rigidly -- with either weighting. */
static void test_registry_biharmonic_reproduces_translation(void **state)
{
    const mt_solver_vtable_t *vt = load_biharmonic();
    if (!vt)
        skip();
    enum { U = 12, V = 8, TV = U * V };
    mesh_t m;
    mesh_topology_t top;
    assert_int_equal(mesh_alloc(&m, TV, 2 * TV), 0);
    for (uint32_t a = 0; a < U; a++)
        for (uint32_t b = 0; b < V; b++) {
            double th = 2 * M_PI * a / U, ph = 2 * M_PI * b / V;
            float *p = m.positions + 3 * (a * V + b);
            p[0] = (float)((1.0 + 0.4 * cos(ph)) * cos(th));
            p[1] = (float)((1.0 + 0.4 * cos(ph)) * sin(th));
            p[2] = (float)(0.4 * sin(ph));
            uint32_t i0 = a * V + b, i1 = ((a + 1) % U) * V + b, i2 = ((a + 1) % U) * V + (b + 1) % V,
                     i3 = a * V + (b + 1) % V;
            uint32_t *q = m.faces + 6 * (a * V + b);
            q[0] = i0, q[1] = i1, q[2] = i2, q[3] = i0, q[4] = i2, q[5] = i3;
        }
    assert_int_equal(mesh_topology_build(&m, &top), 0);
    uint8_t role[TV];
    uint32_t handle_of[TV];
    for (uint32_t v = 0; v < TV; v++) {
        uint32_t a = v / V;
        role[v] = a == 0 || a == U / 2 ? MT_SOLVER_HANDLE : MT_SOLVER_FREE;
        handle_of[v] = a == 0 ? 0 : a == U / 2 ? 1 : UINT32_MAX;
    }
    mt_solver_roi_t roi = {.n = TV, .rest = m.positions, .nbr_offset = top.vv_offset, .nbr = top.vv,
                           .face_count = top.face_count, .faces = top.faces, .role = role,
                           .handle_of = handle_of, .handle_count = 2};
    const float t[6] = {0.2f, -0.1f, 0.05f, 0.2f, -0.1f, 0.05f};
    for (uint32_t weights = MT_SOLVER_WEIGHTS_UNIFORM; weights <= MT_SOLVER_WEIGHTS_COTAN; weights++) {
        mt_solver_options_t opt = {.weights = weights};
        void *st = NULL;
        char err[256] = "";
        if (vt->bind(&roi, &opt, &st, err, sizeof err))
            fail_msg("bind (weights %u): %s", weights, err);
        float out[3 * TV];
        assert_int_equal(vt->solve(st, t, out, err, sizeof err), 0);
        for (uint32_t v = 0; v < TV; v++)
            for (int c = 0; c < 3; c++)
                if (fabsf(out[3 * v + c] - (m.positions[3 * v + c] + t[c])) > 1e-5f)
                    fail_msg("weights %u, vertex %u: %g, expected %g", weights, v, out[3 * v + c],
                             m.positions[3 * v + c] + t[c]);
        mt_solver_stats_t stats;
        vt->stats(st, &stats);
        assert_true(stats.seconds_response > 0.0);
        assert_int_equal(stats.iterations_run, 0); /* solve is a sum, not an iteration */
        vt->release(st);
    }
    mesh_topology_free(&top);
    mesh_free(&m);
}

static void test_registry_biharmonic_refuses_a_broken_roi(void **state)
{
    const mt_solver_vtable_t *vt = load_biharmonic();
    if (!vt)
        skip();
    roi_fixture_t f;
    roi_fixture_build(&f, 1);
    mt_diag_t d = {{0}};
    void *st = (void *)&d;
    /* A handle vertex of a handle the ROI does not have. */
    f.roi.handle_count = 0;
    assert_int_equal(solver_bind_checked(vt, &f.roi, NULL, &st, &d), MT_ERR_INVALID);
    assert_null(st);
    assert_non_null(strstr(d.msg, "solver 'biharmonic' cannot bind an ROI of 81 vertices (0 handles): "
                                  "biharmonic: vertex"));
    f.roi.handle_count = 1;
    f.m.positions[7] = NAN;
    assert_int_equal(solver_bind_checked(vt, &f.roi, NULL, &st, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "rest position of vertex 2 is not finite"));
    roi_fixture_free(&f);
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
    REQUIRE_PLUGIN(example, "MORPHTABLE_SOLVER_PLUGIN_BIHARMONIC");
    char eq[4096];
    snprintf(eq, sizeof eq, "--solver-plugin=%s", example);
    char *argv[] = {"deform", "model.obj", "--solver", "test-translate", "--solver-plugin", (char *)good, eq, "--k", "7"};
    mt_diag_t d = {{0}};
    assert_int_equal(solver_load_plugins_from_args(9, argv, 1, &d), 2);
    assert_non_null(solver_find("test-translate"));
    assert_non_null(solver_find("biharmonic"));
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

/* ---- the checked calls ------------------------------------------------------ */

/* Each misbehaving test plugin is caught by the checked calls with its own
 * message; the good one and a built-in pass. */
static void test_registry_checked_calls_catch_bad_plugins(void **state)
{
    static const struct {
        const char *env;
        int bind_err, solve_err;
        const char *words;
    } cases[] = {
        {"MORPHTABLE_TEST_PLUGIN_GOOD", 0, 0, NULL},
        {"MORPHTABLE_TEST_PLUGIN_BIND_ERROR", MT_ERR_INVALID, 0,
         "solver 'test-translate' cannot bind an ROI of 81 vertices (1 handles): test plugin: this bind always fails"},
        {"MORPHTABLE_TEST_PLUGIN_SOLVE_ERROR", 0, MT_ERR_INVALID,
         "solver 'test-translate' failed to solve an ROI of 81 vertices: test plugin: this solve always fails"},
        {"MORPHTABLE_TEST_PLUGIN_SOLVE_NAN", 0, MT_ERR_INVALID,
         "solver 'test-translate' returned a non-finite position for vertex 40 of 81 (nan)"},
        {"MORPHTABLE_TEST_PLUGIN_SOLVE_SHORT", 0, MT_ERR_RANGE,
         "solver 'test-translate' left vertex 40 of 81 unwritten (its result is shorter than 81×3 floats)"},
        {"MORPHTABLE_TEST_PLUGIN_SOLVE_LONG", 0, MT_ERR_RANGE,
         "solver 'test-translate' wrote past the end of its result: more than 81×3 floats"},
    };
    roi_fixture_t f;
    roi_fixture_build(&f, 1);
    const float t[3] = {0.0f, 0.1f, 0.0f};
    float *out = malloc(sizeof(float) * solver_result_floats(NV));
    assert_non_null(out);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        REQUIRE_PLUGIN(path, cases[i].env);
        const mt_solver_vtable_t *vt = NULL;
        mt_diag_t d = {{0}};
        assert_int_equal(solver_load_plugin(path, &vt, &d), 0);
        void *st = (void *)&d; /* must be reset */
        int rc = solver_bind_checked(vt, &f.roi, NULL, &st, &d);
        if (rc != cases[i].bind_err)
            fail_msg("%s: bind gave %s (%s)", cases[i].env, mt_err_name(rc), d.msg);
        if (rc) {
            assert_null(st);
        } else {
            rc = solver_solve_checked(vt, st, NV, t, out, &d);
            vt->release(st);
            if (rc != cases[i].solve_err)
                fail_msg("%s: solve gave %s (%s)", cases[i].env, mt_err_name(rc), d.msg);
        }
        if (cases[i].words && !strstr(d.msg, cases[i].words))
            fail_msg("%s: message '%s' lacks '%s'", cases[i].env, d.msg, cases[i].words);
        if (!cases[i].words) /* the good one: a plain answer */
            assert_float_equal(out[3 * 40 + 1], f.m.positions[3 * 40 + 1] + 0.1f, 1e-6f);
        solver_unload_all();
    }
    /* A built-in through the same calls. */
    void *st = NULL;
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *lap = solver_find("laplacian");
    assert_int_equal(solver_bind_checked(lap, &f.roi, NULL, &st, &d), 0);
    assert_int_equal(solver_solve_checked(lap, st, NV, t, out, &d), 0);
    lap->release(st);
    free(out);
    roi_fixture_free(&f);
}

/* ---- installed plugins -------------------------------------------------------- */

/* Points XDG_DATA_HOME at a fresh folder and returns its solvers folder (made). */
static const char *fresh_data_home(char *solvers, size_t len)
{
    const char *home = mt_test_tmpdir();
    setenv("XDG_DATA_HOME", home, 1);
    snprintf(solvers, len, "%s/morphtable", home);
    assert_int_equal(mkdir(solvers, 0755), 0);
    snprintf(solvers, len, "%s/morphtable/solvers", home);
    assert_int_equal(mkdir(solvers, 0755), 0);
    return solvers;
}

static void install_as(const char *plugin, const char *dir, const char *file)
{
    char p[8192];
    snprintf(p, sizeof p, "%s/%s", dir, file);
    assert_int_equal(symlink(plugin, p), 0);
}

static void test_registry_search_path_follows_xdg(void **state)
{
    /* Where meson installs plugins (tests/meson.build). */
    REQUIRE_PLUGIN(system_dir, "MORPHTABLE_SOLVER_SYSTEM_DIR");
    solver_dir_t dirs[SOLVER_SEARCH_DIRS];
    setenv("XDG_DATA_HOME", "/srv/data", 1);
    assert_int_equal(solver_search_path(dirs), 2);
    assert_string_equal(dirs[0].path, "/srv/data/morphtable/solvers");
    assert_int_equal(dirs[0].source, SOLVER_SOURCE_USER);
    assert_string_equal(dirs[1].path, system_dir);
    assert_int_equal(dirs[1].source, SOLVER_SOURCE_SYSTEM);
    /* A relative XDG_DATA_HOME is ignored (the XDG spec): HOME's default. */
    const char *home = getenv("HOME");
    char *saved = home ? strdup(home) : NULL;
    setenv("XDG_DATA_HOME", "relative/data", 1);
    setenv("HOME", "/home/table", 1);
    assert_int_equal(solver_search_path(dirs), 2);
    assert_string_equal(dirs[0].path, "/home/table/.local/share/morphtable/solvers");
    /* Neither: only the system folder. */
    unsetenv("XDG_DATA_HOME");
    unsetenv("HOME");
    assert_int_equal(solver_search_path(dirs), 1);
    assert_string_equal(dirs[0].path, system_dir);
    if (saved)
        setenv("HOME", saved, 1);
    free(saved);
}

static void test_registry_resolve_finds_installed_plugin_by_name(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    char dir[4096];
    fresh_data_home(dir, sizeof dir);
    install_as(good, dir, "test-translate.so");
    /* Not loaded by being there. */
    assert_null(solver_find("test-translate"));
    assert_int_equal(solver_count(), BUILTINS);
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *vt = NULL;
    /* An unknown name lists the built-ins and what is installed. */
    assert_int_equal(solver_resolve("tests-translate", &vt, &d), MT_ERR_NOENT);
    assert_null(vt);
    assert_non_null(strstr(d.msg, "unknown solver 'tests-translate' (available: laplacian, laplacian-rot, arap, arap-reach; "
                                  "installed: test-translate; a plugin is installed as tests-translate.so in "));
    assert_non_null(strstr(d.msg, dir));
    assert_int_equal(solver_resolve("../test-translate", &vt, &d), MT_ERR_USAGE);
    /* Named: loaded now, from the folder. */
    assert_int_equal(solver_resolve("test-translate", &vt, &d), 0);
    assert_non_null(vt);
    assert_ptr_equal(solver_find("test-translate"), vt);
    char want[8192];
    snprintf(want, sizeof want, "%s/test-translate.so", dir);
    assert_string_equal(solver_plugin_path(vt), want);
    /* Again: the loaded one, not a second load. */
    const mt_solver_vtable_t *again = NULL;
    assert_int_equal(solver_resolve("test-translate", &again, &d), 0);
    assert_ptr_equal(again, vt);
    assert_int_equal(solver_count(), BUILTINS + 1);
    /* NULL is the default. */
    assert_int_equal(solver_resolve(NULL, &again, &d), 0);
    assert_ptr_equal(again, solver_find(SOLVER_DEFAULT_NAME));
    unsetenv("XDG_DATA_HOME");
}

static void test_registry_resolve_refuses_misnamed_or_broken_file(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    REQUIRE_PLUGIN(no_entry, "MORPHTABLE_TEST_PLUGIN_NO_ENTRY");
    char dir[4096];
    fresh_data_home(dir, sizeof dir);
    install_as(good, dir, "other.so");
    install_as(no_entry, dir, "stray.so");
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *vt = NULL;
    assert_int_equal(solver_resolve("other", &vt, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "other.so: its solver is called 'test-translate', not 'other'"));
    assert_int_equal(solver_resolve("stray", &vt, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "stray.so: does not export morphtable_solver_entry()"));
    assert_null(vt);
    assert_int_equal(solver_count(), BUILTINS);
    unsetenv("XDG_DATA_HOME");
}

static void test_registry_dir_scan_lists_so_files_sorted(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    char dir[4096], p[8192];
    fresh_data_home(dir, sizeof dir);
    install_as(good, dir, "b.so");
    install_as(good, dir, "a.so");
    install_as(good, dir, ".hidden.so");
    install_as("/nonexistent/x.so", dir, "dangling.so");
    install_as(good, dir, "notes.txt");
    snprintf(p, sizeof p, "%s/folder.so", dir);
    assert_int_equal(mkdir(p, 0755), 0);
    char **paths = NULL;
    uint32_t count = 0;
    assert_int_equal(solver_dir_scan(dir, &paths, &count, NULL), 0);
    assert_int_equal(count, 2);
    snprintf(p, sizeof p, "%s/a.so", dir);
    assert_string_equal(paths[0], p);
    snprintf(p, sizeof p, "%s/b.so", dir);
    assert_string_equal(paths[1], p);
    solver_paths_free(paths, count);
    /* A folder that is not there: nothing installed. */
    assert_int_equal(solver_dir_scan("/nonexistent/morphtable/solvers", &paths, &count, NULL), 0);
    assert_int_equal(count, 0);
    assert_null(paths);
    unsetenv("XDG_DATA_HOME");
}

/* The probe loads in a child: it reports what the parent would get, and a
 * plugin that kills its process kills only the child. */
static void test_registry_probe_survives_a_crashing_plugin(void **state)
{
    REQUIRE_PLUGIN(good, "MORPHTABLE_TEST_PLUGIN_GOOD");
    REQUIRE_PLUGIN(crash, "MORPHTABLE_TEST_PLUGIN_CRASH_ON_LOAD");
    REQUIRE_PLUGIN(bad_abi, "MORPHTABLE_TEST_PLUGIN_BAD_ABI");
    REQUIRE_PLUGIN(no_entry, "MORPHTABLE_TEST_PLUGIN_NO_ENTRY");
    solver_probe_t p;
    assert_int_equal(solver_probe(good, NULL, &p), 0);
    assert_string_equal(p.name, "test-translate");
    assert_int_equal(p.abi_version, MT_SOLVER_ABI_VERSION);
    assert_non_null(strstr(p.description, "handle vertices follow their handle"));
    assert_int_equal(solver_probe(good, "something-else", &p), MT_ERR_FORMAT);
    assert_non_null(strstr(p.message, "its solver is called 'test-translate', not 'something-else'"));
    assert_int_equal(solver_probe(crash, NULL, &p), MT_ERR_IO);
    assert_non_null(strstr(p.message, "test-plugin-crash_on_load.so: crashed while loading (signal 6"));
    assert_int_equal(solver_probe(bad_abi, NULL, &p), MT_ERR_UNSUPPORTED);
    assert_int_equal(p.abi_version, 2);
    assert_non_null(strstr(p.message, "was built for solver ABI 2"));
    assert_int_equal(solver_probe(no_entry, NULL, &p), MT_ERR_FORMAT);
    assert_int_equal(p.abi_version, 0);
    assert_int_equal(solver_probe("/nonexistent/x.so", NULL, &p), MT_ERR_NOENT);
    /* Nothing was loaded here. */
    assert_int_equal(solver_count(), BUILTINS);
    assert_null(solver_find("test-translate"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_registry_builtins_found, unload),
        cmocka_unit_test_teardown(test_registry_unknown_name, unload),
        cmocka_unit_test_teardown(test_registry_list_names_every_solver, unload),
        cmocka_unit_test_teardown(test_registry_vtable_check_names_the_problem, unload),
        cmocka_unit_test_teardown(test_registry_biharmonic_plugin_loads, unload),
        cmocka_unit_test_teardown(test_registry_biharmonic_bends_with_smooth_falloff, unload),
        cmocka_unit_test_teardown(test_registry_biharmonic_minimises_bending, unload),
        cmocka_unit_test_teardown(test_registry_biharmonic_reproduces_translation, unload),
        cmocka_unit_test_teardown(test_registry_biharmonic_refuses_a_broken_roi, unload),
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
        cmocka_unit_test_teardown(test_registry_checked_calls_catch_bad_plugins, unload),
        cmocka_unit_test_teardown(test_registry_search_path_follows_xdg, unload),
        cmocka_unit_test_teardown(test_registry_resolve_finds_installed_plugin_by_name, unload),
        cmocka_unit_test_teardown(test_registry_resolve_refuses_misnamed_or_broken_file, unload),
        cmocka_unit_test_teardown(test_registry_dir_scan_lists_so_files_sorted, unload),
        cmocka_unit_test_teardown(test_registry_probe_survives_a_crashing_plugin, unload),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
