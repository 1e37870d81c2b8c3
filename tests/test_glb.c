/* Tests of the .glb writer's appearance: texture coordinates across a UV seam, colours, materials and embedded images survive a round trip (tinygltf, the Khronos validator, Blender). */
#include "helpers.h"

#include "anim/anim.h"
#include "core/error.h"
#include "export_gltf_reader.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "mesh/split.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "stb_image.h"
#include "stb_image_write.h"

static const char *tmp_path(const char *name)
{
    static char buf[8300];
    snprintf(buf, sizeof buf, "%s/%s", mt_test_tmpdir(), name);
    return buf;
}

/* A capsule with a cylindrical texture mapping: u = angle / 2π, v from the
 * height. The faces that close the ring use u = 1 where their neighbours use
 * u = 0 at the same vertices: a UV seam, face-varying as OBJ writes it. Each
 * vertex gets a colour from its height; the upper half of the faces is one
 * textured material, the lower half a translucent unlit one. */
static mesh_t textured_capsule(void)
{
    mesh_t m = {0};
    assert_int_equal(mesh_generate_capsule(12, 10, &m), 0);
    mesh_appearance_t *a = &m.look;
    uint32_t nf = m.face_count;
    a->uv = malloc(sizeof(float) * 2 * 3 * nf);
    a->face_uv = malloc(sizeof(uint32_t) * 3 * nf);
    a->color = malloc(sizeof(float) * 4 * m.vertex_count);
    a->face_material = malloc(sizeof(uint32_t) * nf);
    assert_true(a->uv && a->face_uv && a->color && a->face_material);
    const float pi = 3.14159265f;
    for (uint32_t f = 0; f < nf; f++) {
        float u[3], cy = 0.0f;
        for (int c = 0; c < 3; c++) {
            const float *p = m.positions + 3 * m.faces[3 * f + c];
            u[c] = (atan2f(p[2], p[0]) + pi) / (2.0f * pi);
            cy += p[1] / 3.0f;
        }
        /* A face spanning the cut: its small-u corners go to 1 + u. */
        for (int c = 0; c < 3; c++)
            if (fmaxf(fmaxf(u[0], u[1]), u[2]) - u[c] > 0.5f)
                u[c] += 1.0f;
        for (int c = 0; c < 3; c++) {
            uint32_t k = 3 * f + (uint32_t)c;
            const float *p = m.positions + 3 * m.faces[k];
            a->uv[2 * k] = u[c];
            a->uv[2 * k + 1] = 0.5f - p[1];
            a->face_uv[k] = k;
        }
        a->face_material[f] = cy > 0.0f ? 0 : 1;
    }
    a->uv_count = 3 * nf;
    for (uint32_t v = 0; v < m.vertex_count; v++) {
        float y = m.positions[3 * v + 1];
        float *c = a->color + 4 * v;
        c[0] = 0.5f + 0.4f * y, c[1] = 0.3f, c[2] = 0.8f, c[3] = 1.0f;
        c[0] = c[0] < 0.0f ? 0.0f : c[0] > 1.0f ? 1.0f : c[0];
    }
    a->material_count = 2;
    a->materials = malloc(sizeof(mesh_material_t) * 2);
    a->materials[0] = mesh_material_default();
    snprintf(a->materials[0].name, sizeof a->materials[0].name, "painted");
    a->materials[0].image = 0;
    a->materials[0].wrap_s = MESH_WRAP_REPEAT;
    a->materials[0].wrap_t = MESH_WRAP_CLAMP;
    a->materials[1] = mesh_material_default();
    snprintf(a->materials[1].name, sizeof a->materials[1].name, "glass");
    float glass[4] = {0.2f, 0.5f, 0.9f, 0.5f};
    memcpy(a->materials[1].base_color, glass, sizeof glass);
    a->materials[1].alpha_mode = MESH_ALPHA_BLEND;
    a->materials[1].unlit = true;
    /* A 4×2 PNG through the real decoder, so `encoded` holds a file's bytes. */
    uint8_t px[4 * 2 * 4];
    for (int i = 0; i < 8; i++)
        px[4 * i] = (uint8_t)(30 * i), px[4 * i + 1] = 200, px[4 * i + 2] = (uint8_t)(255 - 30 * i), px[4 * i + 3] = 255;
    const char *png = tmp_path("tex.png");
    assert_true(stbi_write_png(png, 4, 2, 4, px, 16) != 0);
    size_t len;
    char *bytes = mt_test_read_file(png, &len);
    assert_non_null(bytes);
    a->images = calloc(1, sizeof(mesh_image_t));
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_image_decode(bytes, len, "tex.png", &a->images[0], &d), 0);
    a->image_count = 1;
    free(bytes);
    assert_int_equal(mesh_validate(&m, NULL, 0), 0);
    return m;
}

/* The upper half bends sideways over 60 frames, the node turns a little. */
static anim_store_t *record_bend(const mesh_t *m, uint32_t frames)
{
    anim_store_t *s = NULL;
    mt_diag_t d = {{0}};
    assert_int_equal(anim_store_create(m->positions, m->vertex_count, &s, &d), 0);
    float *pos = malloc(sizeof(float) * 3 * m->vertex_count);
    for (uint32_t f = 0; f < frames; f++) {
        memcpy(pos, m->positions, sizeof(float) * 3 * m->vertex_count);
        float a = 0.3f * sinf(3.14159265f * (float)f / (float)(frames - 1));
        for (uint32_t v = 0; v < m->vertex_count; v++) {
            float y = m->positions[3 * v + 1];
            if (y > 0.1f)
                pos[3 * v] += a * (y - 0.1f);
        }
        float model[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.01f * (float)f, 0, 0, 1};
        assert_int_equal(anim_store_push(s, pos, model, &d), 0);
    }
    free(pos);
    return s;
}

static void export_mesh(const mesh_t *m, const anim_store_t *s, const char *path, anim_export_stats_t *st)
{
    anim_export_desc_t desc = {.rest = m->positions, .vertex_count = m->vertex_count, .faces = m->faces,
                               .face_count = m->face_count, .frames = s, .tolerance = ANIM_TOLERANCE_DEFAULT,
                               .look = &m->look};
    mt_diag_t d = {{0}};
    int r = anim_export_glb(path, &desc, st, &d);
    if (r)
        fail_msg("export: %s", d.msg);
}

/* Exports and reads the file back with tinygltf. */
static void export_read(const mesh_t *m, const anim_store_t *s, const char *path, exp_gltf_t *g)
{
    anim_export_stats_t st;
    export_mesh(m, s, path, &st);
    char err[512];
    if (exp_gltf_read(path, g, err, sizeof err))
        fail_msg("%s", err);
}

static void test_glb_appearance_round_trip(void **state)
{
    (void)state;
    mesh_t m = textured_capsule();
    anim_store_t *s = record_bend(&m, 61);
    exp_gltf_t g;
    export_read(&m, s, tmp_path("look.glb"), &g);
    mesh_split_t split;
    assert_int_equal(mesh_split_build(&m, &split), 0);
    /* A vertex per texture coordinate: the seam's vertices twice. */
    assert_true(split.count > m.vertex_count);
    assert_int_equal(g.vertex_count, split.count);
    assert_int_equal(g.triangle_count, m.face_count);
    assert_non_null(g.uv);
    assert_non_null(g.colors);
    /* One primitive per material, and every exported triangle is a mesh
     * face: the same positions and, corner by corner, the same coordinates. */
    assert_int_equal(g.primitive_count, 2);
    assert_int_equal(g.prim_material[0], 0);
    assert_int_equal(g.prim_material[1], 1);
    uint32_t t = 0;
    for (uint32_t p = 0; p < 2; p++)
        for (uint32_t f = 0; f < m.face_count; f++) {
            if (m.look.face_material[f] != p)
                continue;
            for (int c = 0; c < 3; c++) {
                uint32_t e = g.indices[3 * t + (uint32_t)c], k = 3 * f + (uint32_t)c;
                assert_memory_equal(g.rest + 3 * e, m.positions + 3 * m.faces[k], sizeof(float) * 3);
                assert_memory_equal(g.uv + 2 * e, m.look.uv + 2 * m.look.face_uv[k], sizeof(float) * 2);
                assert_memory_equal(g.colors + 4 * e, m.look.color + 4 * m.faces[k], sizeof(float) * 4);
            }
            t++;
        }
    /* Materials as authored. */
    assert_int_equal(g.material_count, 2);
    assert_int_equal(g.materials[0].image, 0);
    assert_int_equal(g.materials[0].wrap_s, 10497);
    assert_int_equal(g.materials[0].wrap_t, 33071);
    assert_float_equal(g.materials[0].metallic, 0.0f, 0.0f);
    assert_int_equal(g.materials[1].image, -1);
    assert_string_equal(g.materials[1].alpha_mode, "BLEND");
    assert_float_equal(g.materials[1].base_color[3], 0.5f, 0.0f);
    assert_true(g.materials[1].unlit);
    assert_non_null(strstr(g.extensions_used, "KHR_materials_unlit"));
    /* The image: the file's own bytes, which decode to the pixels written. */
    assert_int_equal(g.image_count, 1);
    assert_string_equal(g.images[0].mime, "image/png");
    assert_int_equal(g.images[0].size, m.look.images[0].encoded_size);
    assert_memory_equal(g.images[0].data, m.look.images[0].encoded, g.images[0].size);
    int w, h, ch;
    uint8_t *px = stbi_load_from_memory(g.images[0].data, (int)g.images[0].size, &w, &h, &ch, 4);
    assert_non_null(px);
    assert_int_equal(w, 4);
    assert_memory_equal(px, m.look.images[0].rgba, 4 * 2 * 4);
    stbi_image_free(px);
    /* The morph targets move every copy of a vertex as the vertex itself: a
     * seam cannot open in any key pose. */
    assert_true(g.target_count >= 1);
    for (uint32_t k = 0; k < g.target_count; k++)
        for (uint32_t e = 0; e < g.vertex_count; e++) {
            uint32_t src = split.source[e];
            assert_memory_equal(g.targets + 3 * ((size_t)k * g.vertex_count + e),
                                g.targets + 3 * ((size_t)k * g.vertex_count + src), sizeof(float) * 3);
        }
    /* And somewhere on the bent half, a seam copy did move. */
    bool moved_copy = false;
    for (uint32_t k = 0; k < g.target_count; k++)
        for (uint32_t e = m.vertex_count; e < g.vertex_count; e++)
            moved_copy = moved_copy || g.targets[3 * ((size_t)k * g.vertex_count + e)] != 0.0f;
    assert_true(moved_copy);
    mesh_split_free(&split);
    exp_gltf_free(&g);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static void test_glb_plain_mesh_is_unchanged(void **state)
{
    /* Without an appearance: the mesh's own vertices, one primitive, no material. */
    (void)state;
    mesh_t m = {0};
    assert_int_equal(mesh_generate_capsule(12, 10, &m), 0);
    anim_store_t *s = record_bend(&m, 30);
    exp_gltf_t g;
    export_read(&m, s, tmp_path("plain.glb"), &g);
    assert_int_equal(g.vertex_count, m.vertex_count);
    assert_int_equal(g.primitive_count, 1);
    assert_int_equal(g.prim_material[0], -1);
    assert_int_equal(g.material_count, 0);
    assert_null(g.uv);
    assert_memory_equal(g.indices, m.faces, sizeof(uint32_t) * 3 * m.face_count);
    exp_gltf_free(&g);
    anim_store_destroy(&s);
    mesh_free(&m);
}

/* ---- the Khronos validator and Blender, when installed ---- */

static const char *validator_dir(void) { return mt_test_tools_dir(); }

static void test_glb_appearance_passes_khronos_validator(void **state)
{
    (void)state;
    char p[4300];
    snprintf(p, sizeof p, "%s/node_modules/gltf-validator/package.json", validator_dir());
    if (system("command -v node >/dev/null 2>&1") != 0 || access(p, R_OK) != 0) {
        fprintf(stderr, "SKIP: the Khronos glTF Validator is not installed (scripts/install-test-tools.sh)\n");
        skip();
    }
    mesh_t m = textured_capsule();
    anim_store_t *s = record_bend(&m, 61);
    const char *path = tmp_path("validate_look.glb");
    anim_export_stats_t st;
    export_mesh(&m, s, path, &st);
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char cmd[40000], out[8400];
    snprintf(out, sizeof out, "%s.json", path);
    snprintf(cmd, sizeof cmd, "MORPHTABLE_GLTF_VALIDATOR_DIR='%s' node '%s/scripts/gltf_validate.js' '%s' > '%s'",
             validator_dir(), root ? root : ".", path, out);
    int rc = system(cmd);
    size_t len;
    char *rep = mt_test_read_file(out, &len);
    assert_non_null(rep);
    print_message("validator: %s", rep);
    /* Zero errors and zero warnings: a viewer has nothing to complain about. */
    assert_int_equal(WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, 0);
    assert_non_null(strstr(rep, "\"errors\":0,"));
    assert_non_null(strstr(rep, "\"warnings\":0,"));
    free(rep);
    anim_store_destroy(&s);
    mesh_free(&m);
}

static void test_glb_blender_shows_the_texture(void **state)
{
    (void)state;
    if (system("command -v blender >/dev/null 2>&1") != 0) {
        fprintf(stderr, "SKIP: blender is not installed: the Blender import test is skipped\n");
        skip();
    }
    mesh_t m = textured_capsule();
    anim_store_t *s = record_bend(&m, 61);
    const char *path = tmp_path("blender_look.glb");
    exp_gltf_t g;
    export_read(&m, s, path, &g);
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char cmd[40000], log[8400];
    snprintf(log, sizeof log, "%s.blender.log", path);
    /* Shape keys: the basis and one per target; vertices as exported; "textured": a UV map, a
     * colour attribute and an image texture on the materials. */
    snprintf(cmd, sizeof cmd,
             "blender -b --factory-startup --python-exit-code 3 --python '%s/tests/blender_import.py' -- '%s' %u %u "
             "textured > '%s' 2>&1",
             root ? root : ".", path, g.target_count + 1, g.vertex_count, log);
    int rc = system(cmd);
    size_t len;
    char *outp = mt_test_read_file(log, &len);
    const char *res = outp ? strstr(outp, "blender_import:") : NULL;
    print_message("%s\n", res ? res : "(no result line)");
    if (rc != 0)
        fail_msg("blender exited with %d; log %s", WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, log);
    assert_non_null(res);
    assert_non_null(strstr(res, "blender_import: ok"));
    free(outp);
    exp_gltf_free(&g);
    anim_store_destroy(&s);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_glb_appearance_round_trip),
        cmocka_unit_test(test_glb_plain_mesh_is_unchanged),
        cmocka_unit_test(test_glb_appearance_passes_khronos_validator),
        cmocka_unit_test(test_glb_blender_shows_the_texture),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
