/* Tests of the glTF 2.0 readers: shared samples, synthetic edge cases, truncations and byte flips.
 */
#include "helpers.h"

#include "mesh/io.h"
#include "mesh/mesh.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ------------------------------------------------------------------------ */
/* Helpers */

static int ends_with(const char *s, const char *suf)
{
    size_t n = strlen(s), m = strlen(suf);
    return n >= m && strcmp(s + n - m, suf) == 0;
}

/* Loads ../shared/assets/gltf/<rel> with its folder as base_dir. */
static int load_sample(const char *rel, mesh_t *m, mt_diag_t *d)
{
    char path[1024], dir[1024];
    snprintf(path, sizeof path, "../shared/assets/gltf/%s", rel);
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    *slash = 0;
    size_t len = 0;
    char *data = mt_test_read_file(path, &len);
    if (!data)
        fail_msg("cannot read %s", path);
    memset(d, 0, sizeof *d);
    int err = ends_with(rel, ".glb") ? mesh_read_glb(data, len, dir, m, d)
                                     : mesh_read_gltf(data, len, dir, m, d);
    free(data);
    return err;
}

static void assert_one_line(const mt_diag_t *d)
{
    assert_true(d->msg[0] != 0);
    assert_null(strchr(d->msg, '\n'));
    assert_null(strchr(d->msg, '\r'));
}

static void assert_valid(const mesh_t *m)
{
    char why[256];
    if (mesh_validate(m, why, sizeof why) != 0)
        fail_msg("mesh invalid: %s", why);
}

static void assert_vec3(const float *p, double x, double y, double z)
{
    if (fabs(p[0] - x) > 1e-5 || fabs(p[1] - y) > 1e-5 || fabs(p[2] - z) > 1e-5)
        fail_msg("got (%g %g %g), expected (%g %g %g)", p[0], p[1], p[2], x, y, z);
}

/* z of the normal of triangle t (unnormalised). */
static double tri_normal_z(const mesh_t *m, uint32_t t)
{
    const float *a = m->positions + 3 * m->faces[3 * t],
                *b = m->positions + 3 * m->faces[3 * t + 1],
                *c = m->positions + 3 * m->faces[3 * t + 2];
    double ux = b[0] - a[0], uy = b[1] - a[1], vx = c[0] - a[0], vy = c[1] - a[1];
    return ux * vy - uy * vx;
}

static void b64(const unsigned char *in, size_t n, char *out)
{
    static const char tab[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)in[i] << 16 | (i + 1 < n ? (uint32_t)in[i + 1] << 8 : 0) |
                     (i + 2 < n ? in[i + 2] : 0);
        out[o++] = tab[(v >> 18) & 63];
        out[o++] = tab[(v >> 12) & 63];
        out[o++] = i + 1 < n ? tab[(v >> 6) & 63] : '=';
        out[o++] = i + 2 < n ? tab[v & 63] : '=';
    }
    out[o] = 0;
}

/* A .gltf document: asset, one data-URI buffer holding `bin`, then `rest`
 * (the other top-level members, comma-separated, without braces). */
static char *doc(const void *bin, size_t binlen, const char *rest)
{
    size_t cap = 4 * binlen / 3 + strlen(rest) + 256;
    char *enc = malloc(4 * binlen / 3 + 8);
    char *s = malloc(cap);
    assert_non_null(enc);
    assert_non_null(s);
    b64(bin, binlen, enc);
    snprintf(s, cap,
             "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":%zu,"
             "\"uri\":\"data:application/octet-stream;base64,%s\"}],%s}",
             binlen, enc, rest);
    free(enc);
    return s;
}

static int load_doc(const char *json, const char *base, mesh_t *m, mt_diag_t *d)
{
    memset(d, 0, sizeof *d);
    return mesh_read_gltf(json, strlen(json), base, m, d);
}

/* Loads `rest` over `bin`; expects failure with code `code` and `needle` in the message. */
static void expect_fail(const void *bin, size_t binlen, const char *rest, int code,
                        const char *needle)
{
    char *s = doc(bin, binlen, rest);
    mesh_t m;
    mt_diag_t d;
    int err = load_doc(s, NULL, &m, &d);
    if (err != code || !strstr(d.msg, needle))
        fail_msg("expected %s containing '%s', got %s: '%s'", mt_err_name(code), needle,
                 mt_err_name(err), d.msg);
    assert_one_line(&d);
    assert_null(m.positions);
    free(s);
}

static mesh_t expect_load(const void *bin, size_t binlen, const char *rest)
{
    char *s = doc(bin, binlen, rest);
    mesh_t m;
    mt_diag_t d;
    int err = load_doc(s, NULL, &m, &d);
    if (err)
        fail_msg("load failed: %s: %s", mt_err_name(err), d.msg);
    assert_valid(&m);
    free(s);
    return m;
}

/* A unit quad in z=0: 4 float positions (48 bytes) then u16 indices 0 1 2 0 2 3 (12 bytes). */
struct quad {
    float p[12];
    uint16_t i[6];
};
static const struct quad QUAD = {{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 1, 2, 0, 2, 3}};

#define QUAD_VIEWS                                                                                 \
    "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":48},"                          \
    "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12}],"
#define QUAD_ACCESSORS                                                                             \
    "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"      \
    "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}],"
#define QUAD_MESH "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}]"

/* ------------------------------------------------------------------------ */
/* Shared samples */

struct sample {
    const char *rel;
    uint32_t vertices, triangles;
};

/* Counts from MANIFEST.md (POSITION count, triangles). "Vertices" here means:
 * per node instance, the POSITION elements of its triangle primitives. That
 * equals the manifest's POSITION count whenever each mesh is placed once;
 * CesiumMilkTruck places its wheel mesh (586 vertices, 768 triangles) with
 * two nodes, so it gives 2978 + 586 vertices and 2856 + 768 triangles. */
static const struct sample SAMPLES[] = {
    {"AnimatedMorphCube/AnimatedMorphCube.gltf", 24, 12},
    {"Box/Box.gltf", 24, 12},
    {"Box/Box.glb", 24, 12},
    {"BoxInterleaved.glb", 24, 12},
    {"CesiumMilkTruck.glb", 2978 + 586, 2856 + 768},
    {"Cube/Cube.gltf", 36, 12},
    {"Fox/Fox.glb", 1728, 576},
    {"Mesh_PrimitiveMode_04.gltf", 4, 2}, /* manifest: 0 mode-4 triangles; one strip of 4 → 2 */
    {"SimpleSparseAccessor/SimpleSparseAccessor.gltf", 14, 12},
    {"Triangle/Triangle.gltf", 3, 1},
    {"box01.glb", 32, 12},
    {"no_indices_3storybuilding.glb", 216, 72},
    {"singleBlendshapeCube_sparse.glb", 24, 12},
};

static void test_gltf_samples_match_manifest_counts(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    for (size_t i = 0; i < sizeof SAMPLES / sizeof SAMPLES[0]; i++) {
        mesh_t m;
        mt_diag_t d;
        int err = load_sample(SAMPLES[i].rel, &m, &d);
        if (err)
            fail_msg("%s: %s: %s", SAMPLES[i].rel, mt_err_name(err), d.msg);
        assert_valid(&m);
        if (m.vertex_count != SAMPLES[i].vertices || m.face_count != SAMPLES[i].triangles)
            fail_msg("%s: %u vertices / %u triangles, expected %u / %u", SAMPLES[i].rel,
                     m.vertex_count, m.face_count, SAMPLES[i].vertices, SAMPLES[i].triangles);
        mesh_free(&m);
    }
}

static void test_gltf_draco_refused(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    const char *files[] = {"Box/Box_Draco.glb", "BoxMetaDraco/BoxMetaDraco.gltf"};
    for (size_t i = 0; i < 2; i++) {
        mesh_t m;
        mt_diag_t d;
        assert_int_equal(load_sample(files[i], &m, &d), MT_ERR_UNSUPPORTED);
        assert_non_null(strstr(d.msg, "uses Draco compression (KHR_draco_mesh_compression), "
                                      "which morphtable does not support"));
        assert_one_line(&d);
        assert_null(m.positions);
    }
}

static void test_gltf_box_node_matrix_applied(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_sample("Box/Box.gltf", &m, &d), 0);
    /* Node 0's matrix is a translation by (0, 0, 2) (column-major, last column
     * 0 0 2 1); node 1 holds the mesh, so its world transform is that. The
     * first stored vertices are (-0.5,-0.5,0.5), (0.5,-0.5,0.5), (-0.5,0.5,0.5). */
    assert_vec3(m.positions + 0, -0.5, -0.5, 2.5);
    assert_vec3(m.positions + 3, 0.5, -0.5, 2.5);
    assert_vec3(m.positions + 6, -0.5, 0.5, 2.5);
    float lo[3], hi[3];
    mesh_bbox(m.positions, m.vertex_count, lo, hi);
    assert_vec3(lo, -0.5, -0.5, 1.5);
    assert_vec3(hi, 0.5, 0.5, 2.5);
    /* A closed box with outward CCW faces has volume +1. */
    assert_true(fabs(mesh_signed_volume(m.positions, m.faces, m.face_count) - 1.0) < 1e-5);

    mesh_t g;
    assert_int_equal(load_sample("Box/Box.glb", &g, &d), 0);
    assert_int_equal(g.vertex_count, m.vertex_count);
    assert_int_equal(g.face_count, m.face_count);
    float glo[3], ghi[3];
    mesh_bbox(g.positions, g.vertex_count, glo, ghi);
    assert_true(fabs(mesh_signed_volume(g.positions, g.faces, g.face_count) - 1.0) < 1e-5);
    mesh_free(&g);
    mesh_free(&m);
}

static void test_gltf_interleaved_glb(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_sample("BoxInterleaved.glb", &m, &d), 0);
    /* POSITION is accessor 2: offset 12 in a 24-byte stride (NORMAL first).
     * Node matrix: rotation of -90° about x, (x, y, z) -> (x, z, -y). Stored
     * vertices 0 and 2 are (-0.5,-0.5,0.5) and (-0.5,0.5,0.5). */
    assert_vec3(m.positions + 0, -0.5, 0.5, 0.5);
    assert_vec3(m.positions + 6, -0.5, 0.5, -0.5);
    assert_true(fabs(mesh_signed_volume(m.positions, m.faces, m.face_count) - 1.0) < 1e-5);
    mesh_free(&m);
}

static void test_gltf_strip_mode_5_sample(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_sample("Mesh_PrimitiveMode_04.gltf", &m, &d), 0);
    assert_int_equal(m.face_count, 2);
    /* Strip 0 1 2 3 → (0 1 2), (1 3 2): both face +z. */
    assert_int_equal(m.faces[0], 0);
    assert_int_equal(m.faces[1], 1);
    assert_int_equal(m.faces[2], 2);
    assert_int_equal(m.faces[3], 1);
    assert_int_equal(m.faces[4], 3);
    assert_int_equal(m.faces[5], 2);
    assert_true(tri_normal_z(&m, 0) > 0);
    assert_true(tri_normal_z(&m, 1) > 0);
    mesh_free(&m);
}

static void test_gltf_sparse_accessor_sample(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_sample("SimpleSparseAccessor/SimpleSparseAccessor.gltf", &m, &d), 0);
    /* Base grid: vertex i = (i % 7, i / 7, 0); sparse indices 8, 10, 12 are
     * replaced by (1,2,0), (3,3,0), (5,4,0). */
    for (uint32_t i = 0; i < 14; i++) {
        const float *p = m.positions + 3 * i;
        if (i == 8)
            assert_vec3(p, 1, 2, 0);
        else if (i == 10)
            assert_vec3(p, 3, 3, 0);
        else if (i == 12)
            assert_vec3(p, 5, 4, 0);
        else
            assert_vec3(p, i % 7, i / 7, 0);
    }
    mesh_free(&m);
}

static void test_gltf_instanced_mesh_copied_per_node(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_sample("CesiumMilkTruck.glb", &m, &d), 0);
    /* The two wheel copies are the last 2 × 586 vertices, at different places. */
    const float *w1 = m.positions + 3 * (m.vertex_count - 2 * 586);
    const float *w2 = m.positions + 3 * (m.vertex_count - 586);
    float lo1[3], hi1[3], lo2[3], hi2[3];
    mesh_bbox(w1, 586, lo1, hi1);
    mesh_bbox(w2, 586, lo2, hi2);
    assert_true(fabs((hi1[0] - lo1[0]) - (hi2[0] - lo2[0])) < 1e-4);         /* same shape */
    assert_true(fabs(lo1[0] - lo2[0]) > 0.5 || fabs(lo1[2] - lo2[2]) > 0.5); /* moved */
    mesh_free(&m);
}

/* ------------------------------------------------------------------------ */
/* Synthetic documents */

static void test_gltf_indexed_quad_u8_u16_u32(void **state)
{
    (void)state;
    /* Same quad, indices as u8 (5121), u16 (5123) and u32 (5125). */
    struct {
        float p[12];
        uint8_t i8[8]; /* 6 used, padded */
        uint16_t i16[6];
        uint32_t i32[6];
    } b = {{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0},
           {0, 1, 2, 0, 2, 3},
           {0, 1, 2, 0, 2, 3},
           {0, 1, 2, 0, 2, 3}};
    const char *rest =
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48},{\"buffer\":0,\"byteOffset\":48,"
        "\"byteLength\":6},"
        "{\"buffer\":0,\"byteOffset\":56,\"byteLength\":12},{\"buffer\":0,\"byteOffset\":68,"
        "\"byteLength\":24}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5121,\"count\":6,\"type\":\"SCALAR\"},"
        "{\"bufferView\":2,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"},"
        "{\"bufferView\":3,\"componentType\":5125,\"count\":6,\"type\":\"SCALAR\"}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1},"
        "{\"attributes\":{\"POSITION\":0},\"indices\":2},{\"attributes\":{\"POSITION\":0},"
        "\"indices\":3}]}]";
    mesh_t m = expect_load(&b, sizeof b, rest);
    /* One POSITION accessor shared by three primitives of one mesh: copied once. */
    assert_int_equal(m.vertex_count, 4);
    assert_int_equal(m.face_count, 6);
    for (uint32_t t = 0; t < 6; t++)
        assert_true(tri_normal_z(&m, t) > 0);
    assert_int_equal(m.faces[15], 0);
    assert_int_equal(m.faces[17], 3);
    mesh_free(&m);
}

static void test_gltf_non_indexed_triangles_and_fan(void **state)
{
    (void)state;
    /* Five vertices of a convex pentagon-ish fan around vertex 0. */
    float p[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 1, 0};
    const char *rest =
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":60}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":5,\"type\":\"VEC3\"}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":6},"
        "{\"attributes\":{\"POSITION\":0},\"mode\":4}]}]";
    mesh_t m = expect_load(p, sizeof p, rest);
    /* Fan of 5 → 3 triangles (v1 v2 v0), (v2 v3 v0), (v3 v4 v0); triangles of 5 →
     * 1 (the 2 trailing vertices are ignored). */
    assert_int_equal(m.face_count, 4);
    assert_int_equal(m.faces[0], 1);
    assert_int_equal(m.faces[1], 2);
    assert_int_equal(m.faces[2], 0);
    assert_int_equal(m.faces[6], 3);
    assert_int_equal(m.faces[7], 4);
    assert_int_equal(m.faces[8], 0);
    for (uint32_t t = 0; t < 4; t++)
        assert_true(tri_normal_z(&m, t) > 0);
    mesh_free(&m);
}

static void test_gltf_strip_drops_degenerate_joins(void **state)
{
    (void)state;
    /* Strip 0 1 2 3 3 4 4 5 6 7: two quads joined by degenerate triangles. */
    struct {
        float p[24];
        uint16_t i[10];
    } b = {{0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 3, 0, 0, 4, 0, 0, 3, 1, 0, 4, 1, 0},
           {0, 1, 2, 3, 3, 4, 4, 5, 6, 7}};
    const char *rest =
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":96},{\"buffer\":0,\"byteOffset\":96,"
        "\"byteLength\":20}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":8,\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5123,\"count\":10,\"type\":\"SCALAR\"}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"mode\":5}]}"
        "]";
    mesh_t m = expect_load(&b, sizeof b, rest);
    /* 8 strip triangles, 4 of them degenerate (they repeat index 3 or 4). */
    assert_int_equal(m.face_count, 4);
    for (uint32_t t = 0; t < m.face_count; t++) {
        assert_true(tri_normal_z(&m, t) > 0);
        assert_true(m.faces[3 * t] != m.faces[3 * t + 1] &&
                    m.faces[3 * t + 1] != m.faces[3 * t + 2]);
    }
    mesh_free(&m);
}

static void test_gltf_points_and_lines_skipped(void **state)
{
    (void)state;
    const char *rest = QUAD_VIEWS QUAD_ACCESSORS
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":0},"
        "{\"attributes\":{\"POSITION\":0},\"indices\":1,\"mode\":1},"
        "{\"attributes\":{\"POSITION\":0},\"indices\":1}]}]";
    mesh_t m = expect_load(&QUAD, sizeof QUAD, rest);
    assert_int_equal(m.face_count, 2);
    mesh_free(&m);
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS
                "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":0},"
                "{\"attributes\":{\"POSITION\":0},\"indices\":1,\"mode\":3}]}]",
                MT_ERR_EMPTY, "no triangles");
    expect_fail(&QUAD, sizeof QUAD, QUAD_VIEWS QUAD_ACCESSORS "\"meshes\":[]", MT_ERR_EMPTY,
                "no meshes");
}

static void test_gltf_trs_hierarchy(void **state)
{
    (void)state;
    /* Parent: translation (10,0,0). Child: rotation 90° about z
     * (quaternion (0,0,sin45,cos45)) and scale 2. World = T * R * S:
     * (x, y, z) -> (10 - 2y, 2x, 2z). */
    const char *rest = QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
        ",\"nodes\":[{\"translation\":[10,0,0],\"children\":[1]},"
        "{\"rotation\":[0,0,0.70710678,0.70710678],\"scale\":[2,2,2],\"mesh\":0}],"
        "\"scenes\":[{\"nodes\":[0]}],\"scene\":0";
    mesh_t m = expect_load(&QUAD, sizeof QUAD, rest);
    assert_vec3(m.positions + 0, 10, 0, 0);
    assert_vec3(m.positions + 3, 10, 2, 0);
    assert_vec3(m.positions + 6, 8, 2, 0);
    assert_vec3(m.positions + 9, 8, 0, 0);
    assert_true(tri_normal_z(&m, 0) > 0);
    mesh_free(&m);
}

static void test_gltf_mirror_transform_keeps_ccw(void **state)
{
    (void)state;
    /* scale (-1,1,1) mirrors the quad; the winding is flipped back so the
     * normal still points to +z (glTF: negative determinant = clockwise). */
    const char *rest = QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
        ",\"nodes\":[{\"scale\":[-1,1,1],\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}]";
    mesh_t m = expect_load(&QUAD, sizeof QUAD, rest);
    assert_vec3(m.positions + 3, -1, 0, 0);
    assert_true(tri_normal_z(&m, 0) > 0);
    assert_true(tri_normal_z(&m, 1) > 0);
    mesh_free(&m);
}

static void test_gltf_scene_selection(void **state)
{
    (void)state;
    /* Two scenes; "scene": 1 picks the second, whose node moves the quad by z=5. */
    const char *rest = QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
        ",\"nodes\":[{\"mesh\":0},{\"mesh\":0,\"translation\":[0,0,5]}],"
        "\"scenes\":[{\"nodes\":[0]},{\"nodes\":[1]}],\"scene\":1";
    mesh_t m = expect_load(&QUAD, sizeof QUAD, rest);
    assert_int_equal(m.vertex_count, 4);
    assert_vec3(m.positions, 0, 0, 5);
    mesh_free(&m);
    /* No scenes at all: every mesh once, untransformed. */
    m = expect_load(&QUAD, sizeof QUAD,
                    QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                    ",\"nodes\":[{\"mesh\":0,\"translation\":[0,0,5]}]");
    assert_vec3(m.positions, 0, 0, 0);
    mesh_free(&m);
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH ",\"nodes\":[{\"mesh\":0}],"
                                                    "\"scenes\":[{\"nodes\":[0]}],\"scene\":3",
                MT_ERR_FORMAT, "default scene 3 does not exist");
}

static void test_gltf_node_graph_must_be_a_tree(void **state)
{
    (void)state;
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH ",\"nodes\":[{\"children\":[1]},{\"children\":["
                                                    "0],\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "reached twice");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"nodes\":[{\"children\":[0],\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "reached twice");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"nodes\":[{\"children\":[7]}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "node 0 has child 7");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"nodes\":[{\"mesh\":4}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "refers to mesh 4");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"nodes\":[{\"mesh\":0,\"matrix\":[1,0,0]}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "matrix of 3 numbers");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"nodes\":[{\"mesh\":0,\"rotation\":[0,0,0,0]}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "quaternion of length 0");
}

static void test_gltf_out_of_range_data_refused(void **state)
{
    (void)state;
    struct quad bad = QUAD;
    bad.i[4] = 4; /* 4 vertices: index 4 is out of range */
    expect_fail(
        &bad, sizeof bad, QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH, MT_ERR_FORMAT,
        "accessor 1 (indices of mesh 0 primitive 0): index 4 at position 4 is out of range");
    /* POSITION count 5 needs 60 bytes of a 48-byte bufferView. */
    expect_fail(
        &QUAD, sizeof QUAD,
        QUAD_VIEWS
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":5,\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}]," QUAD_MESH,
        MT_ERR_FORMAT,
        "accessor 0 (POSITION of mesh 0 primitive 0) reads past the end of bufferView 0");
    /* Accessor byteOffset beyond the view. */
    expect_fail(
        &QUAD, sizeof QUAD,
        QUAD_VIEWS
        "\"accessors\":[{\"bufferView\":0,\"byteOffset\":4000000000,\"componentType\":5126,"
        "\"count\":4,\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}]," QUAD_MESH,
        MT_ERR_FORMAT, "reads past the end of bufferView 0");
    /* bufferView reaching past its 60-byte buffer. */
    expect_fail(&QUAD, sizeof QUAD,
                "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":20,\"byteLength\":48},"
                "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12}]," QUAD_ACCESSORS QUAD_MESH,
                MT_ERR_FORMAT,
                "bufferView 0 (offset 20, length 48) reaches past the end of buffer 0");
    /* Dangling references. */
    expect_fail(&QUAD, sizeof QUAD,
                "\"bufferViews\":[{\"buffer\":3,\"byteLength\":48},{\"buffer\":0,\"byteOffset\":48,"
                "\"byteLength\":12}]," QUAD_ACCESSORS QUAD_MESH,
                MT_ERR_FORMAT, "bufferView 0 refers to buffer 3");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS
                "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":9},\"indices\":1}]}]",
                MT_ERR_FORMAT, "POSITION refers to accessor 9");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS
                "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":5}]}]",
                MT_ERR_FORMAT, "indices");
    /* Stride smaller than the element. tinygltf itself refuses strides that
     * are not multiples of 4, so use 8 < 12. */
    expect_fail(&QUAD, sizeof QUAD,
                "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48,\"byteStride\":8},"
                "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12}]," QUAD_ACCESSORS QUAD_MESH,
                MT_ERR_FORMAT, "byteStride 8 is smaller than its 12-byte elements");
    /* Index data with a stride. */
    expect_fail(
        &QUAD, sizeof QUAD,
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48},"
        "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12,\"byteStride\":4}]," QUAD_ACCESSORS
            QUAD_MESH,
        MT_ERR_FORMAT, "index data must be tightly packed");
    /* Wrong types. */
    expect_fail(
        &QUAD, sizeof QUAD,
        QUAD_VIEWS
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC4\"},"
        "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}]," QUAD_MESH,
        MT_ERR_FORMAT, "POSITION must be VEC3");
    expect_fail(
        &QUAD, sizeof QUAD,
        QUAD_VIEWS
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5122,\"count\":6,\"type\":\"SCALAR\"}]," QUAD_MESH,
        MT_ERR_FORMAT, "indices must be SCALAR");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS "\"meshes\":[{\"primitives\":[{\"attributes\":{"
                                          "\"POSITION\":0},\"indices\":1,\"mode\":9}]}]",
                MT_ERR_FORMAT, "invalid mode 9");
}

static void test_gltf_primitive_restart_value_refused(void **state)
{
    (void)state;
    /* 65535 is the restart value of u16 indices; glTF forbids it. */
    const char *rest =
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":8}],"
        "\"accessors\":[{\"componentType\":5126,\"count\":65536,\"type\":\"VEC3\"},"
        "{\"bufferView\":0,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]," QUAD_MESH;
    uint16_t idx[4] = {0, 1, 65535, 0};
    expect_fail(idx, sizeof idx, rest, MT_ERR_FORMAT, "primitive-restart value");
}

static void test_gltf_non_finite_positions_refused(void **state)
{
    (void)state;
    struct quad bad = QUAD;
    bad.p[4] = NAN;
    expect_fail(&bad, sizeof bad, QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH, MT_ERR_FORMAT,
                "element 1 has a non-finite coordinate");
    bad = QUAD;
    bad.p[3] = 1e30f;
    expect_fail(&bad, sizeof bad,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"nodes\":[{\"mesh\":0,\"scale\":[1e30,1,1]}],\"scenes\":[{\"nodes\":[0]}]",
                MT_ERR_FORMAT, "not finite after the node transform");
}

static void test_gltf_sparse_accessors(void **state)
{
    (void)state;
    /* Sparse over zeros (no bufferView): 4 zero vertices, 3 of them replaced. */
    struct {
        uint16_t si[4]; /* sparse indices 1 2 3 (+pad) */
        float sv[9];    /* their values */
        uint16_t i[6];
    } b = {{1, 2, 3, 0}, {1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 1, 2, 0, 2, 3}};
    const char *rest_fmt =
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":8},{\"buffer\":0,\"byteOffset\":8,"
        "\"byteLength\":36},"
        "{\"buffer\":0,\"byteOffset\":44,\"byteLength\":12}],"
        "\"accessors\":[{\"componentType\":5126,\"count\":4,\"type\":\"VEC3\",\"sparse\":{"
        "\"count\":%d,"
        "\"indices\":{\"bufferView\":0,\"componentType\":5123},\"values\":{\"bufferView\":1}}},"
        "{\"bufferView\":2,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}]," QUAD_MESH;
    char rest[2048];
    snprintf(rest, sizeof rest, rest_fmt, 3);
    mesh_t m = expect_load(&b, sizeof b, rest);
    assert_vec3(m.positions + 0, 0, 0, 0);
    assert_vec3(m.positions + 3, 1, 0, 0);
    assert_vec3(m.positions + 6, 1, 1, 0);
    assert_vec3(m.positions + 9, 0, 1, 0);
    mesh_free(&m);

    snprintf(rest, sizeof rest, rest_fmt, 5);
    expect_fail(&b, sizeof b, rest, MT_ERR_FORMAT, "sparse count 5, expected 1..4");
    snprintf(rest, sizeof rest, rest_fmt,
             4); /* needs 8 bytes of indices (ok) and 48 of values (36) */
    expect_fail(&b, sizeof b, rest, MT_ERR_FORMAT, "sparse values");

    b.si[1] = 1; /* 1 1 3: not strictly increasing */
    snprintf(rest, sizeof rest, rest_fmt, 3);
    expect_fail(&b, sizeof b, rest, MT_ERR_FORMAT, "does not increase strictly");
    b.si[1] = 2;
    b.si[2] = 9; /* 9 >= count 4 */
    expect_fail(&b, sizeof b, rest, MT_ERR_FORMAT, "sparse index 9 (entry 2) is out of range");
}

static void test_gltf_huge_zero_accessor_refused(void **state)
{
    (void)state;
    /* 60M vertices from a few hundred bytes (no bufferView = zeros). */
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS
                "\"accessors\":[{\"componentType\":5126,\"count\":60000000,\"type\":\"VEC3\"}],"
                "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}]",
                MT_ERR_LIMIT, "would expand to");
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS
                "\"accessors\":[{\"componentType\":5126,\"count\":100000000,\"type\":\"VEC3\"}],"
                "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}]",
                MT_ERR_LIMIT, "more than the");
}

static void test_gltf_extensions(void **state)
{
    (void)state;
    expect_fail(&QUAD, sizeof QUAD,
                QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                ",\"extensionsUsed\":[\"EXT_meshopt_compression\"],\"extensionsRequired\":[\"EXT_"
                "meshopt_compression\"]",
                MT_ERR_UNSUPPORTED, "requires glTF extension EXT_meshopt_compression");
    expect_fail(
        &QUAD, sizeof QUAD,
        QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
        ",\"extensionsUsed\":[\"KHR_draco_mesh_compression\"],\"extensionsRequired\":[\"KHR_draco_"
        "mesh_compression\"]",
        MT_ERR_UNSUPPORTED,
        "uses Draco compression (KHR_draco_mesh_compression), which morphtable does not support");
    /* Appearance-only extensions cannot change geometry: accepted. */
    mesh_t m = expect_load(&QUAD, sizeof QUAD,
                           QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH
                           ",\"extensionsUsed\":[\"KHR_materials_unlit\"],\"extensionsRequired\":["
                           "\"KHR_materials_unlit\"]");
    assert_int_equal(m.face_count, 2);
    mesh_free(&m);
}

static void test_gltf_mesh_quantization(void **state)
{
    (void)state;
    /* Normalised u16 positions (0 or 65535 → 0 or 1); stride 8 (6 bytes + pad). */
    struct {
        uint16_t p[16];
        uint16_t i[6];
    } b = {{0, 0, 0, 0, 65535, 0, 0, 0, 65535, 65535, 0, 0, 0, 65535, 0, 0}, {0, 1, 2, 0, 2, 3}};
    const char *fmt =
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":32,\"byteStride\":8},{\"buffer\":0,"
        "\"byteOffset\":32,\"byteLength\":12}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5123,\"normalized\":true,\"count\":4,"
        "\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}]," QUAD_MESH
        "%s";
    char rest[2048];
    snprintf(rest, sizeof rest, fmt,
             ",\"extensionsUsed\":[\"KHR_mesh_quantization\"],\"extensionsRequired\":[\"KHR_mesh_"
             "quantization\"]");
    mesh_t m = expect_load(&b, sizeof b, rest);
    assert_vec3(m.positions + 3, 1, 0, 0);
    assert_vec3(m.positions + 6, 1, 1, 0);
    mesh_free(&m);
    snprintf(rest, sizeof rest, fmt, "");
    expect_fail(&b, sizeof b, rest, MT_ERR_FORMAT, "POSITION must be FLOAT");
}

static void test_gltf_images_never_decoded(void **state)
{
    (void)state;
    /* A garbage PNG data URI and an image whose bufferView offset lies far
     * outside its buffer: images are never decoded, so the mesh loads. */
    mesh_t m = expect_load(
        &QUAD, sizeof QUAD,
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48},"
        "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12},"
        "{\"buffer\":0,\"byteOffset\":4000000000,\"byteLength\":64}]," QUAD_ACCESSORS QUAD_MESH
        ",\"images\":[{\"uri\":\"data:image/png;base64,AAAAAAAA\"},"
        "{\"bufferView\":2,\"mimeType\":\"image/png\"}],"
        "\"textures\":[{\"source\":0},{\"source\":1}]");
    assert_int_equal(m.face_count, 2);
    mesh_free(&m);
}

static void write_file(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    fclose(f);
}

static void test_gltf_external_uris_stay_inside_base_dir(void **state)
{
    (void)state;
    const char *tmp = mt_test_tmpdir();
    char dir[1024], sub[1100], path[1200], outside[1200];
    snprintf(dir, sizeof dir, "%s", tmp);
    snprintf(sub, sizeof sub, "%s/model", dir);
    assert_int_equal(mkdir(sub, 0700), 0);
    snprintf(path, sizeof path, "%s/quad.bin", sub);
    write_file(path, &QUAD, sizeof QUAD);
    snprintf(outside, sizeof outside, "%s/secret.bin", dir);
    write_file(outside, &QUAD, sizeof QUAD);
    snprintf(path, sizeof path, "%s/link.bin", sub);
    assert_int_equal(symlink(outside, path), 0);

    const char *fmt = "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":60,\"uri\":\"%"
                      "s\"}]," QUAD_VIEWS QUAD_ACCESSORS QUAD_MESH "}";
    struct {
        const char *uri;
        int code; /* 0: loads */
        const char *needle;
    } cases[] = {
        {"quad.bin", 0, NULL},
        {"./quad.bin", 0, NULL},
        {"q%75ad.bin", 0, NULL}, /* percent-decoded to quad.bin */
        {"../secret.bin", MT_ERR_UNSUPPORTED, "leaves the model folder"},
        {"..%2Fsecret.bin", MT_ERR_UNSUPPORTED, "leaves the model folder"},
        {"/etc/hostname", MT_ERR_UNSUPPORTED, "absolute path"},
        {"http://example.com/quad.bin", MT_ERR_UNSUPPORTED, "URI scheme"},
        {"file:quad.bin", MT_ERR_UNSUPPORTED, "URI scheme"},
        {"link.bin", MT_ERR_UNSUPPORTED, "resolves outside the model folder"},
        {"missing.bin", MT_ERR_IO, "missing.bin"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char json[4096];
        snprintf(json, sizeof json, fmt, cases[i].uri);
        mesh_t m;
        mt_diag_t d;
        int err = load_doc(json, sub, &m, &d);
        if (err != cases[i].code || (cases[i].needle && !strstr(d.msg, cases[i].needle)))
            fail_msg("uri '%s': got %s '%s', expected %s '%s'", cases[i].uri, mt_err_name(err),
                     d.msg, mt_err_name(cases[i].code), cases[i].needle ? cases[i].needle : "");
        if (err == 0) {
            assert_int_equal(m.face_count, 2);
            mesh_free(&m);
        } else {
            assert_one_line(&d);
        }
    }
    /* Without a base_dir no external file is read at all. */
    char json[4096];
    snprintf(json, sizeof json, fmt, "quad.bin");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_doc(json, NULL, &m, &d), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "no model folder"));

    unlink(path);
    snprintf(path, sizeof path, "%s/quad.bin", sub);
    unlink(path);
    unlink(outside);
    rmdir(sub);
    rmdir(dir);
}

/* A GLB of the quad: JSON chunk + BIN chunk. Returns its length. */
static size_t make_glb(unsigned char *out, size_t cap)
{
    char json[1024];
    int n =
        snprintf(json, sizeof json,
                 "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":60}]," QUAD_VIEWS
                     QUAD_ACCESSORS QUAD_MESH "}");
    while (n % 4)
        json[n++] = ' ';
    size_t total = 12 + 8 + (size_t)n + 8 + 60;
    assert_true(total <= cap);
    uint32_t h[5] = {0x46546C67u, 2, (uint32_t)total, (uint32_t)n, 0x4E4F534Au};
    memcpy(out, h, 20);
    memcpy(out + 20, json, (size_t)n);
    uint32_t c[2] = {60, 0x004E4942u};
    memcpy(out + 20 + n, c, 8);
    memcpy(out + 28 + n, &QUAD, 60);
    return total;
}

static void test_gltf_glb_container_checked(void **state)
{
    (void)state;
    unsigned char g[2048], t[2048];
    size_t n = make_glb(g, sizeof g);
    mesh_t m;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    assert_int_equal(mesh_read_glb((char *)g, n, NULL, &m, &d), 0);
    assert_int_equal(m.face_count, 2);
    mesh_free(&m);

    /* Trailing bytes after the declared length are ignored (validator: warning). */
    memcpy(t, g, n);
    memset(t + n, 0xAB, 7);
    assert_int_equal(mesh_read_glb((char *)t, n + 7, NULL, &m, &d), 0);
    mesh_free(&m);

    struct {
        size_t at;
        uint32_t value;
        const char *needle;
    } edits[] = {
        {0, 0x12345678u, "bad GLB magic"},
        {4, 1, "GLB version 1"},
        {8, 5000, "truncated"},
        {12, 4000, "declares 4000 bytes"},
        {12, 6, "not a multiple of 4"},
        {16, 0x004E4942u, "first GLB chunk has type"},
    };
    for (size_t i = 0; i < sizeof edits / sizeof edits[0]; i++) {
        memcpy(t, g, n);
        memcpy(t + edits[i].at, &edits[i].value, 4);
        int err = mesh_read_glb((char *)t, n, NULL, &m, &d);
        if (err != MT_ERR_FORMAT || !strstr(d.msg, edits[i].needle))
            fail_msg("edit %zu: got %s '%s'", i, mt_err_name(err), d.msg);
    }
    /* BIN chunk length past the end: tinygltf 2.7 would read past the buffer. */
    memcpy(t, g, n);
    uint32_t json_len;
    memcpy(&json_len, g + 12, 4);
    uint32_t big = 68;
    memcpy(t + 20 + json_len, &big, 4);
    assert_int_equal(mesh_read_glb((char *)t, n, NULL, &m, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "declares 68 bytes"));
    /* Shorter than the header. */
    assert_int_equal(mesh_read_glb((char *)g, 11, NULL, &m, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "too short"));
}

static void test_gltf_deep_json_refused(void **state)
{
    (void)state;
    size_t depth = 100000;
    char *s = malloc(2 * depth + 256);
    assert_non_null(s);
    const char *head = "{\"asset\":{\"version\":\"2.0\"},\"extras\":";
    size_t n = strlen(head);
    memcpy(s, head, n);
    for (size_t i = 0; i < depth; i++) {
        s[n + i] = '[';
        s[n + depth + i] = ']';
    }
    memcpy(s + n + 2 * depth, "}", 2);
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load_doc(s, NULL, &m, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "nested deeper"));
    free(s);
}

static void test_gltf_garbage_refused_with_message(void **state)
{
    (void)state;
    const char *inputs[] = {"",
                            "{",
                            "[]",
                            "null",
                            "{\"asset\":{}}",
                            "{\"asset\":{\"version\":\"2.0\"}}",
                            "\xef\xbb\xbf{}",
                            "{\"asset\":{\"version\":\"2.0\"},\"meshes\":{}}"};
    for (size_t i = 0; i < sizeof inputs / sizeof inputs[0]; i++) {
        mesh_t m;
        mt_diag_t d;
        memset(&d, 0, sizeof d);
        int err = mesh_read_gltf(inputs[i], strlen(inputs[i]), NULL, &m, &d);
        assert_true(err < 0);
        assert_one_line(&d);
        err = mesh_read_glb(inputs[i], strlen(inputs[i]), NULL, &m, &d);
        assert_true(err < 0);
        assert_one_line(&d);
    }
}

/* ------------------------------------------------------------------------ */
/* Truncations and byte flips */

static uint32_t rng_next(uint32_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

static void check_mutant(const char *name, const char *data, size_t len, int binary,
                         const char *dir)
{
    mesh_t m;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    int err =
        binary ? mesh_read_glb(data, len, dir, &m, &d) : mesh_read_gltf(data, len, dir, &m, &d);
    if (err == 0) {
        char why[256];
        if (mesh_validate(&m, why, sizeof why) != 0)
            fail_msg("%s (len %zu): loaded an invalid mesh: %s", name, len, why);
        mesh_free(&m);
    } else {
        if (!d.msg[0] || strchr(d.msg, '\n'))
            fail_msg("%s (len %zu): failure without a one-line message", name, len);
        assert_null(m.positions);
    }
}

static void test_gltf_truncations_and_byte_flips(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf");
    const char *files[] = {"Box/Box.glb",         "BoxInterleaved.glb",
                           "Box/Box.gltf",        "SimpleSparseAccessor/SimpleSparseAccessor.gltf",
                           "CesiumMilkTruck.glb", "Mesh_PrimitiveMode_04.gltf"};
    for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
        char path[512], dir[512];
        snprintf(path, sizeof path, "../shared/assets/gltf/%s", files[f]);
        snprintf(dir, sizeof dir, "%s", path);
        *strrchr(dir, '/') = 0;
        size_t len;
        char *orig = mt_test_read_file(path, &len);
        assert_non_null(orig);
        int binary = ends_with(files[f], ".glb");
        char *buf = malloc(len + 1);
        assert_non_null(buf);
        /* Truncations: every length for small files, ~400 spread ones for big files. */
        size_t step = len > 4000 ? len / 400 : 1;
        for (size_t l = 0; l < len; l += step) {
            memcpy(buf, orig, l);
            check_mutant(files[f], buf, l, binary, dir);
        }
        /* Byte flips: 600 mutants of 1-4 random bytes each. */
        uint32_t seed = 0x9e3779b9u ^ (uint32_t)f;
        for (int k = 0; k < 600; k++) {
            memcpy(buf, orig, len);
            int flips = 1 + (int)(rng_next(&seed) % 4);
            for (int j = 0; j < flips; j++) {
                /* Half of the flips target the first 4 KiB (headers, JSON). */
                size_t span = (rng_next(&seed) & 1) && len > 4096 ? 4096 : len;
                size_t at = rng_next(&seed) % span;
                buf[at] = (char)(rng_next(&seed) & 0xff);
            }
            check_mutant(files[f], buf, len, binary, dir);
        }
        free(buf);
        free(orig);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gltf_samples_match_manifest_counts),
        cmocka_unit_test(test_gltf_draco_refused),
        cmocka_unit_test(test_gltf_box_node_matrix_applied),
        cmocka_unit_test(test_gltf_interleaved_glb),
        cmocka_unit_test(test_gltf_strip_mode_5_sample),
        cmocka_unit_test(test_gltf_sparse_accessor_sample),
        cmocka_unit_test(test_gltf_instanced_mesh_copied_per_node),
        cmocka_unit_test(test_gltf_indexed_quad_u8_u16_u32),
        cmocka_unit_test(test_gltf_non_indexed_triangles_and_fan),
        cmocka_unit_test(test_gltf_strip_drops_degenerate_joins),
        cmocka_unit_test(test_gltf_points_and_lines_skipped),
        cmocka_unit_test(test_gltf_trs_hierarchy),
        cmocka_unit_test(test_gltf_mirror_transform_keeps_ccw),
        cmocka_unit_test(test_gltf_scene_selection),
        cmocka_unit_test(test_gltf_node_graph_must_be_a_tree),
        cmocka_unit_test(test_gltf_out_of_range_data_refused),
        cmocka_unit_test(test_gltf_primitive_restart_value_refused),
        cmocka_unit_test(test_gltf_non_finite_positions_refused),
        cmocka_unit_test(test_gltf_sparse_accessors),
        cmocka_unit_test(test_gltf_huge_zero_accessor_refused),
        cmocka_unit_test(test_gltf_extensions),
        cmocka_unit_test(test_gltf_mesh_quantization),
        cmocka_unit_test(test_gltf_images_never_decoded),
        cmocka_unit_test(test_gltf_external_uris_stay_inside_base_dir),
        cmocka_unit_test(test_gltf_glb_container_checked),
        cmocka_unit_test(test_gltf_deep_json_refused),
        cmocka_unit_test(test_gltf_garbage_refused_with_message),
        cmocka_unit_test(test_gltf_truncations_and_byte_flips),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
