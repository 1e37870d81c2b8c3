/* Each file in ../shared/assets/malformed/{obj,off} loads validly or fails with one clear line. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/io.h"
#include "mesh/mesh.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* What each file should give, checked by reading it by hand (MANIFEST.md has
 * the counts of a lenient reader; where ours differs the reason is noted).
 * err == 0: loads with these counts; otherwise fails with this code and a
 * message containing `part`. */
typedef struct expectation {
    const char *file;
    int err;
    uint32_t vertices, triangles;
    const char *part;
} expectation_t;

static const expectation_t expected[] = {
    {"obj/cube_no_bottom.obj", 0, 25, 40, NULL},
    {"obj/draco_cube_quads.obj", 0, 8, 12, NULL},
    {"obj/draco_deg_faces.obj", 0, 6, 4, NULL}, /* degenerate "f 1 1 3" is kept for topology */
    {"obj/draco_degenerate_mesh.obj", 0, 3, 1, NULL},
    {"obj/draco_empty_name.obj", 0, 3, 1, NULL},
    {"obj/draco_eof_test.obj", 0, 3, 1, NULL}, /* no final line break */
    {"obj/draco_extra_vertex.obj", 0, 10, 3, NULL},
    {"obj/draco_inf_nan.obj", MT_ERR_FORMAT, 0, 0,
     "line 1: vertex coordinate 'inf' is not a finite float"},
    {"obj/draco_multiple_isolated_triangles.obj", 0, 15, 5, NULL},
    {"obj/draco_multiple_tetrahedrons.obj", 0, 20, 20, NULL},
    {"obj/draco_non_manifold_wrap.obj", 0, 10, 12, NULL},
    {"obj/draco_triangle_with_degenerate_tex_coords.obj", 0, 3, 1, NULL},
    {"obj/plane_holes.obj", 0, 8519, 16747, NULL},
    {"obj/tinyobj_catmark_torus_creases0.obj", 0, 32, 64, NULL},
    {"obj/tinyobj_cube-vertex-w-component.obj", 0, 8, 12, NULL},
    {"obj/tinyobj_invalid-face-definition.obj", MT_ERR_FORMAT, 0, 0,
     "line 15: face has 1 vertex, needs at least 3"},
    {"obj/tinyobj_invalid-face-definition.mtl", MT_ERR_UNSUPPORTED, 0, 0, "unknown mesh format"},
    {"obj/tinyobj_invalid-relative-texture-index.obj", MT_ERR_RANGE, 0, 0,
     "line 2: face refers to vertex 1 but only 0 are defined"},
    {"obj/tinyobj_invalid-relative-vertex-index.obj", MT_ERR_RANGE, 0, 0,
     "line 1: face refers to vertex -4 (relative) but only 0 are defined"},
    {"obj/tinyobj_issue-140-zero-face-idx.obj", MT_ERR_FORMAT, 0, 0,
     "line 16: vertex index 0 is invalid (OBJ indices start at 1)"},
    {"obj/tinyobj_issue-140-zero-face-idx.mtl", MT_ERR_UNSUPPORTED, 0, 0, "unknown mesh format"},
    {"obj/tinyobj_issue-161-inconsistent-f.obj", 0, 8, 12, NULL},
    {"obj/tinyobj_issue-295-trianguation-failure.obj", 0, 16, 28, NULL},
    {"obj/tinyobj_leading-decimal-dot-issue-201.obj", 0, 3, 1, NULL},
    {"obj/tinyobj_leading-decimal-dot-issue-201.mtl", MT_ERR_UNSUPPORTED, 0, 0,
     "unknown mesh format"},
    {"obj/tinyobj_leading-zero-in-exponent-notation-issue-210.obj", 0, 3, 1, NULL},
    {"obj/tinyobj_leading-zero-in-exponent-notation-issue-210.mtl", MT_ERR_UNSUPPORTED, 0, 0,
     "unknown mesh format"},
    {"obj/tinyobj_line-prim.obj", MT_ERR_EMPTY, 0, 0, "no triangles (8 vertices, no faces)"},
    {"obj/tinyobj_missing_material_file.obj", 0, 76, 36, NULL},
    {"obj/tinyobj_points-prim.obj", MT_ERR_EMPTY, 0, 0, "no triangles (8 vertices, no faces)"},
    {"obj/tinyobj_smoothing-group-two-squares.obj", 0, 6, 3, NULL},
    {"obj/tinyobj_test-nan.obj", MT_ERR_FORMAT, 0, 0,
     "line 12: vertex coordinate 'nan' is not a finite float"},
    {"obj/trimesh_empty.obj", MT_ERR_EMPTY, 0, 0, "no triangles (0 vertices, no faces)"},
    {"obj/trimesh_emptyIO_obj_empty.obj", MT_ERR_EMPTY, 0, 0, "no triangles (0 vertices"},
    {"obj/trimesh_emptyIO_obj_points.obj", MT_ERR_EMPTY, 0, 0, "no triangles (8 vertices"},
    {"obj/trimesh_emptyIO_obj_wireframe.obj", MT_ERR_EMPTY, 0, 0, "no triangles (8 vertices"},
    {"obj/trimesh_jacked.obj", 0, 8, 12, NULL}, /* "2/2/" corners, no final line break */
    {"obj/trimesh_joined_tetrahedra.obj", 0, 5, 8, NULL},
    {"obj/trimesh_nancolor.obj", 0, 8, 12, NULL}, /* nan in a vertex colour is ignored; CRLF */
    {"obj/trimesh_negative_indices.obj", 0, 8, 12, NULL},
    /* "f 1// 2//": a two-corner face is refused rather than silently dropped. */
    {"obj/trimesh_notenoughindices.obj", MT_ERR_FORMAT, 0, 0,
     "line 9: face has 2 vertices, needs at least 3"},
    {"obj/trimesh_obj_with_no_face_in_chunk.obj", 0, 3, 1, NULL},
    {"obj/trimesh_polygonfaces.obj", 0, 5, 3, NULL},
    {"obj/trimesh_singlevn.obj", 0, 4, 2, NULL},
    {"obj/trimesh_two_objects.obj", 0, 12, 16, NULL},
    /* MANIFEST counts 57 triangles because its reader ignored the '\' line
     * continuations; joined, the 13 polygons give 66 triangles. */
    {"obj/trimesh_wallhole.obj", 0, 92, 66, NULL},
    /* MANIFEST's strict reader failed on the per-face RGBA colours and on
     * "OFF8 6 12"; both are legal enough to read. */
    {"off/trimesh_comments.off", 0, 8, 12, NULL},
    {"off/trimesh_whitespace.off", 0, 8, 12, NULL},
};

#define N_EXPECTED (sizeof expected / sizeof expected[0])

/* Generic contract: a valid mesh with triangles, or a negative code and one
 * line "<path>: <problem>" and an empty mesh. Returns the code. */
static int load_checked(const char *path, mesh_t *m, mt_diag_t *d)
{
    memset(d, 0, sizeof *d);
    int r = mesh_load(path, m, d);
    if (r == 0) {
        char why[256];
        if (mesh_validate(m, why, sizeof why) != 0)
            fail_msg("%s: loaded an invalid mesh: %s", path, why);
        if (m->face_count == 0)
            fail_msg("%s: loaded a mesh without triangles", path);
        return 0;
    }
    if (r >= 0)
        fail_msg("%s: positive return %d", path, r);
    size_t n = strlen(path);
    if (strncmp(d->msg, path, n) != 0 || strncmp(d->msg + n, ": ", 2) != 0 ||
        strlen(d->msg) < n + 8)
        fail_msg("%s: message \"%s\" does not name the file and the problem", path, d->msg);
    if (strchr(d->msg, '\n') || strchr(d->msg, '\r'))
        fail_msg("%s: message is not one line", path);
    if (m->positions || m->faces || m->vertex_count || m->face_count)
        fail_msg("%s: failed but left a mesh behind", path);
    return r;
}

static void check_folder(const char *sub, bool seen[N_EXPECTED])
{
    char rel[256];
    snprintf(rel, sizeof rel, "assets/malformed/%s", sub);
    char dir[1024];
    snprintf(dir, sizeof dir, "%s", mt_test_shared(rel));
    DIR *dp = opendir(dir);
    if (!dp)
        fail_msg("cannot list %s", dir);
    int files = 0;
    struct dirent *e;
    while ((e = readdir(dp))) {
        if (e->d_name[0] == '.')
            continue;
        char path[2048], key[512];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        snprintf(key, sizeof key, "%s/%s", sub, e->d_name);
        mesh_t m;
        mt_diag_t d;
        int r = load_checked(path, &m, &d);
        files++;
        printf("# %-62s %s\n", key, r == 0 ? "loads" : d.msg + strlen(path) + 2);
        for (size_t i = 0; i < N_EXPECTED; i++) {
            if (strcmp(expected[i].file, key) != 0)
                continue;
            seen[i] = true;
            const expectation_t *x = &expected[i];
            if (x->err == 0) {
                if (r != 0)
                    fail_msg("%s: expected to load, got %s", key, d.msg);
                if (m.vertex_count != x->vertices || m.face_count != x->triangles)
                    fail_msg("%s: %u vertices / %u triangles, expected %u / %u", key,
                             m.vertex_count, m.face_count, x->vertices, x->triangles);
            } else {
                if (r != x->err)
                    fail_msg("%s: expected %s, got %s (%s)", key, mt_err_name(x->err),
                             mt_err_name(r), d.msg);
                if (!strstr(d.msg, x->part))
                    fail_msg("%s: message \"%s\" lacks \"%s\"", key, d.msg, x->part);
            }
        }
        mesh_free(&m);
    }
    closedir(dp);
    assert_true(files > 0);
}

static void test_malformed_every_file_loads_or_fails_cleanly(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/malformed/obj");
    bool seen[N_EXPECTED] = {false};
    check_folder("obj", seen);
    check_folder("off", seen);
    for (size_t i = 0; i < N_EXPECTED; i++)
        if (!seen[i])
            fail_msg("%s is listed here but missing from ../shared/assets/malformed",
                     expected[i].file);
}

static mesh_t load_ok(const char *rel)
{
    mesh_t m;
    mt_diag_t d = {{0}};
    int r = mesh_load(mt_test_shared(rel), &m, &d);
    if (r)
        fail_msg("%s", d.msg);
    return m;
}

static void test_malformed_number_spellings(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/malformed/obj");
    /* ".8e-1" and ".8e-001" are the same float as strtof gives. */
    mesh_t a = load_ok("assets/malformed/obj/tinyobj_leading-decimal-dot-issue-201.obj");
    mesh_t b =
        load_ok("assets/malformed/obj/tinyobj_leading-zero-in-exponent-notation-issue-210.obj");
    const float first[3] = {0.08f, -70.0f, -5.532511f};
    assert_memory_equal(a.positions, first, sizeof first);
    assert_memory_equal(a.positions, b.positions, sizeof(float) * 9);
    mesh_free(&a);
    mesh_free(&b);
}

static void test_malformed_negative_indices_match_positive(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/malformed/obj");
    /* The cube written with relative indices gives the same quads as absolute
     * ones: first face "-8 -4 -2 -6" of 8 vertices is 1 5 7 3. */
    mesh_t m = load_ok("assets/malformed/obj/trimesh_negative_indices.obj");
    const uint32_t first[6] = {0, 4, 6, 0, 6, 2};
    assert_memory_equal(m.faces, first, sizeof first);
    mesh_free(&m);
}

static void test_malformed_off_comments_and_face_colours(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/malformed/off");
    mesh_t a = load_ok("assets/malformed/off/trimesh_comments.off");
    mesh_t b = load_ok("assets/malformed/off/trimesh_whitespace.off");
    /* Same cube; the comment after vertex 1 and the RGBA face colours are ignored. */
    const float v1[3] = {0.0f, 1.632993f, 1.154701f};
    assert_memory_equal(a.positions + 3, v1, sizeof v1);
    assert_memory_equal(a.positions, b.positions, sizeof(float) * 3 * 8);
    const uint32_t f0[6] = {0, 1, 2, 0, 2, 3};
    assert_memory_equal(a.faces, f0, sizeof f0);
    assert_memory_equal(a.faces, b.faces, sizeof(uint32_t) * 3 * 12);
    mesh_free(&a);
    mesh_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_malformed_every_file_loads_or_fails_cleanly),
        cmocka_unit_test(test_malformed_number_spellings),
        cmocka_unit_test(test_malformed_negative_indices_match_positive),
        cmocka_unit_test(test_malformed_off_comments_and_face_colours),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
