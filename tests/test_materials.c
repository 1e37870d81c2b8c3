/* Unit tests for the appearance of loaded meshes: OBJ+MTL, PLY and OFF colours and coordinates, glTF materials, images, the split vertices and smoothing groups. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "mesh/split.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "stb_image_write.h"

/* ---- helpers ------------------------------------------------------------- */

static void write_text(const char *dir, const char *name, const char *text)
{
    char path[8300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, strlen(text), f), strlen(text));
    assert_int_equal(fclose(f), 0);
}

/* A w×h PNG whose pixel (x, y) is (x*40, y*40, 200, 255). */
static void write_png(const char *dir, const char *name, int w, int h)
{
    uint8_t px[16 * 16 * 4];
    assert_true(w * h <= 256);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            uint8_t *p = px + 4 * (y * w + x);
            p[0] = (uint8_t)(x * 40), p[1] = (uint8_t)(y * 40), p[2] = 200, p[3] = 255;
        }
    char path[8300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    assert_true(stbi_write_png(path, w, h, 4, px, w * 4) != 0);
}

static int load(const char *dir, const char *name, mesh_t *m, mt_diag_t *d)
{
    char path[8300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    memset(d, 0, sizeof *d);
    return mesh_load(path, m, d);
}

/* The sRGB decoding (IEC 61966-2-1), written out independently of the loaders. */
static double srgb_linear(double c)
{
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

/* A cube's eight corners, six quads with one texture coordinate per quad
 * corner: the vertices stay eight, the coordinates are per corner. */
static const char *CUBE_OBJ =
    "mtllib cube.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "usemtl red\n"
    "f 1/1 4/4 3/3 2/2\n"
    "f 5/1 6/2 7/3 8/4\n"
    "usemtl textured\n"
    "f 1/1 2/2 6/3 5/4\n"
    "f 2/1 3/2 7/3 6/4\n"
    "f 3/1 4/2 8/3 7/4\n"
    "f 4/1 1/2 5/3 8/4\n";

/* ---- OBJ + MTL ------------------------------------------------------------ */

static void test_materials_obj_mtl_texture(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    write_text(dir, "cube.obj", CUBE_OBJ);
    write_text(dir, "cube.mtl",
               "newmtl red\nKd 0.8 0.1 0.1\n\n"
               "newmtl textured\nKd 1 1 1\nmap_Kd -s 1 1 1 -clamp on tex.png\n");
    write_png(dir, "tex.png", 4, 2);
    mesh_t m;
    mt_diag_t d;
    int r = load(dir, "cube.obj", &m, &d);
    if (r)
        fail_msg("%s", d.msg);
    /* The file's vertices, in its order: a UV seam does not split them. */
    assert_int_equal(m.vertex_count, 8);
    assert_int_equal(m.face_count, 12);
    const mesh_appearance_t *a = &m.look;
    assert_non_null(a->face_uv);
    assert_string_equal(a->warning, "");
    /* Face 0 is the fan (1, 4, 3) with coordinates 1, 4, 3: vt 0 1 is (0, 1)
     * in OBJ's bottom-left convention, (0, 0) from the top-left. */
    const float *uv = a->uv + 2 * a->face_uv[1];
    assert_float_equal(uv[0], 0.0f, 0.0f);
    assert_float_equal(uv[1], 0.0f, 0.0f);
    uv = a->uv + 2 * a->face_uv[0]; /* vt 0 0 -> (0, 1) */
    assert_float_equal(uv[1], 1.0f, 0.0f);
    assert_int_equal(a->material_count, 2);
    assert_string_equal(a->materials[0].name, "red");
    assert_float_equal(a->materials[0].base_color[0], 0.8f, 0.0f);
    assert_float_equal(a->materials[0].base_color[1], 0.1f, 0.0f);
    assert_int_equal(a->materials[0].image, -1);
    assert_string_equal(a->materials[1].name, "textured");
    assert_int_equal(a->materials[1].image, 0);
    assert_int_equal(a->materials[1].wrap_s, MESH_WRAP_CLAMP);
    /* Two quads (4 triangles) red, four textured. */
    for (uint32_t f = 0; f < 12; f++)
        assert_int_equal(a->face_material[f], f < 4 ? 0u : 1u);
    assert_int_equal(a->image_count, 1);
    assert_int_equal(a->images[0].width, 4);
    assert_int_equal(a->images[0].height, 2);
    /* Pixel (3, 1) as written. */
    const uint8_t *px = a->images[0].rgba + 4 * (1 * 4 + 3);
    assert_int_equal(px[0], 120);
    assert_int_equal(px[1], 40);
    assert_int_equal(px[2], 200);
    assert_string_equal(a->images[0].mime, "image/png");
    assert_true(mesh_has_appearance(&m));
    /* A deep copy keeps all of it. */
    mesh_t c;
    assert_int_equal(mesh_copy(&c, &m), 0);
    assert_int_equal(c.look.image_count, 1);
    assert_ptr_not_equal(c.look.images[0].rgba, a->images[0].rgba);
    assert_memory_equal(c.look.images[0].rgba, a->images[0].rgba, 4 * 4 * 2);
    assert_memory_equal(c.look.face_uv, a->face_uv, sizeof(uint32_t) * 36);
    mesh_free(&c);
    mesh_free(&m);
}

static void test_materials_obj_missing_files_warn(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    /* No cube.mtl at all: the model loads, white, and says why. */
    write_text(dir, "cube.obj", CUBE_OBJ);
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load(dir, "cube.obj", &m, &d), 0);
    assert_non_null(strstr(m.look.warning, "cube.mtl"));
    assert_int_equal(m.look.image_count, 0);
    assert_false(mesh_has_appearance(&m));
    mesh_free(&m);
    /* A library naming a texture that is not there. */
    write_text(dir, "cube.mtl", "newmtl textured\nmap_Kd missing.png\n");
    assert_int_equal(load(dir, "cube.obj", &m, &d), 0);
    assert_non_null(strstr(m.look.warning, "missing.png"));
    assert_int_equal(m.look.image_count, 0);
    mesh_free(&m);
}

static void test_materials_obj_texture_paths_stay_inside(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    char sub[4200];
    snprintf(sub, sizeof sub, "%s/model", dir);
    assert_int_equal(mkdir(sub, 0777), 0);
    write_png(dir, "outside.png", 2, 2);
    write_text(sub, "cube.obj", CUBE_OBJ);
    static const char *const bad[] = {"../outside.png", "/etc/passwd", "C:\\\\textures\\\\a.png", "http://x/a.png"};
    static const char *const why[] = {"leaves the model folder", "absolute path", "drive or a URI scheme",
                                      "drive or a URI scheme"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char mtl[512];
        snprintf(mtl, sizeof mtl, "newmtl textured\nmap_Kd %s\n", bad[i]);
        write_text(sub, "cube.mtl", mtl);
        mesh_t m;
        mt_diag_t d;
        assert_int_equal(load(sub, "cube.obj", &m, &d), 0);
        if (!strstr(m.look.warning, why[i]))
            fail_msg("%s: warning '%s' lacks '%s'", bad[i], m.look.warning, why[i]);
        assert_int_equal(m.look.image_count, 0);
        mesh_free(&m);
    }
    /* A symbolic link inside that points outside is refused too. */
    char link[8300];
    snprintf(link, sizeof link, "%s/link.png", sub);
    char target[8300];
    snprintf(target, sizeof target, "%s/outside.png", dir);
    assert_int_equal(symlink(target, link), 0);
    write_text(sub, "cube.mtl", "newmtl textured\nmap_Kd link.png\n");
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load(sub, "cube.obj", &m, &d), 0);
    assert_non_null(strstr(m.look.warning, "resolves outside"));
    mesh_free(&m);
}

/* The input rules (core/input_file.h) for the files a model names: a FIFO
 * is refused at once (the load would hang on it otherwise), a folder is not
 * a texture, and an MTL named through a FIFO is skipped the same way. */
static void test_materials_obj_side_files_follow_the_input_rules(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    char path[4300];
    write_text(dir, "cube.obj", CUBE_OBJ);
    snprintf(path, sizeof path, "%s/fifo.png", dir);
    assert_int_equal(mkfifo(path, 0600), 0);
    snprintf(path, sizeof path, "%s/folder.png", dir);
    assert_int_equal(mkdir(path, 0777), 0);
    static const char *const names[] = {"fifo.png", "folder.png"};
    for (size_t i = 0; i < 2; i++) {
        char mtl[256];
        snprintf(mtl, sizeof mtl, "newmtl textured\nmap_Kd %s\n", names[i]);
        write_text(dir, "cube.mtl", mtl);
        mesh_t m;
        mt_diag_t d;
        assert_int_equal(load(dir, "cube.obj", &m, &d), 0);
        if (!strstr(m.look.warning, names[i]) || !strstr(m.look.warning, "not a regular file"))
            fail_msg("%s: warning '%s'", names[i], m.look.warning);
        assert_int_equal(m.look.image_count, 0);
        mesh_free(&m);
    }
    /* The library itself a FIFO: the model loads without it. */
    snprintf(path, sizeof path, "%s/cube.mtl", dir);
    assert_int_equal(unlink(path), 0);
    assert_int_equal(mkfifo(path, 0600), 0);
    mesh_t m;
    mt_diag_t d;
    assert_int_equal(load(dir, "cube.obj", &m, &d), 0);
    assert_non_null(strstr(m.look.warning, "not a regular file"));
    assert_int_equal(m.look.image_count, 0);
    mesh_free(&m);
}

static void test_materials_obj_corrupt_texture_is_an_error(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    write_text(dir, "cube.obj", CUBE_OBJ);
    write_text(dir, "cube.mtl", "newmtl textured\nmap_Kd tex.png\n");
    /* A PNG signature and a truncated IHDR. */
    write_text(dir, "tex.png", "\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0");
    mesh_t m;
    mt_diag_t d;
    int r = load(dir, "cube.obj", &m, &d);
    assert_int_equal(r, MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "tex.png"));
    assert_null(strchr(d.msg, '\n'));
    assert_null(m.positions);
}

static void test_materials_obj_vertex_colors(void **state)
{
    (void)state;
    static const char obj[] = "v 0 0 0 1 0.5 0\nv 1 0 0\nv 0 1 0 0.2 0.2 0.2\nv 0 0 1 0.3\nf 1 2 3\nf 1 2 4\n";
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_obj(obj, sizeof obj - 1, &m, &d), 0);
    const float *c = m.look.color;
    assert_non_null(c);
    assert_float_equal(c[0], 1.0f, 1e-6f);
    assert_float_equal(c[1], (float)srgb_linear(0.5), 1e-6f); /* 0.2140 */
    assert_float_equal(c[2], 0.0f, 1e-6f);
    assert_float_equal(c[3], 1.0f, 0.0f);
    /* No colour (xyz only, or xyz w): white. */
    for (int k = 0; k < 4; k++) {
        assert_float_equal(c[4 + k], 1.0f, 0.0f);
        assert_float_equal(c[12 + k], 1.0f, 0.0f);
    }
    assert_float_equal(c[8], (float)srgb_linear(0.2), 1e-6f);
    mesh_free(&m);
}

static void test_materials_mtl_statements(void **state)
{
    (void)state;
    static const char mtl[] = "# library\n"
                              "newmtl glass pane\n"
                              "Kd 0.2 0.4 0.6\n"
                              "d 0.25\n"
                              "map_Kd -o 0.5 -blendu off my texture.png\n"
                              "newmtl grey\n"
                              "Kd 0.5\n"
                              "Tr 0.5\n"
                              "newmtl leaf\n"
                              "map_Kd leaf.png\nmap_d leaf.png\n";
    mesh_mtl_t lib;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_mtl(mtl, sizeof mtl - 1, &lib, &d), 0);
    assert_int_equal(lib.count, 3);
    const mesh_material_t *g = &lib.entries[0].material;
    assert_string_equal(g->name, "glass pane");
    assert_float_equal(g->base_color[2], 0.6f, 0.0f);
    assert_float_equal(g->base_color[3], 0.25f, 0.0f);
    assert_int_equal(g->alpha_mode, MESH_ALPHA_BLEND);
    assert_string_equal(lib.entries[0].map_kd, "my texture.png");
    /* One value for Kd is grey; Tr is 1 - d. */
    assert_float_equal(lib.entries[1].material.base_color[1], 0.5f, 0.0f);
    assert_float_equal(lib.entries[1].material.base_color[3], 0.5f, 0.0f);
    assert_int_equal(lib.entries[2].material.alpha_mode, MESH_ALPHA_MASK);
    mesh_mtl_free(&lib);
    /* A broken value names its line. */
    static const char bad[] = "newmtl a\nKd 1 x 1\n";
    assert_int_equal(mesh_read_mtl(bad, sizeof bad - 1, &lib, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 2"));
    assert_null(lib.entries);
}

/* ---- PLY and OFF ----------------------------------------------------------- */

static void test_materials_ply_colors_ascii_and_binary(void **state)
{
    (void)state;
    static const char ascii[] = "ply\nformat ascii 1.0\n"
                                "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                                "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
                                "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                "0 0 0 255 128 0 255\n1 0 0 0 0 0 128\n0 1 0 10 20 30 255\n3 0 1 2\n";
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_ply(ascii, sizeof ascii - 1, &m, &d), 0);
    const float *c = m.look.color;
    assert_non_null(c);
    assert_float_equal(c[0], 1.0f, 1e-6f);
    assert_float_equal(c[1], (float)srgb_linear(128.0 / 255.0), 1e-6f);
    assert_float_equal(c[7], 128.0f / 255.0f, 1e-6f); /* alpha is not sRGB */
    assert_float_equal(c[10], (float)srgb_linear(30.0 / 255.0), 1e-6f);
    mesh_free(&m);
    /* The same as binary little endian, colours as float and a ushort alpha. */
    unsigned char bin[512];
    static const char head[] = "ply\nformat binary_little_endian 1.0\n"
                               "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                               "property float red\nproperty float green\nproperty float blue\nproperty ushort alpha\n"
                               "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    size_t n = strlen(head);
    memcpy(bin, head, n);
    float v[3][6] = {{0, 0, 0, 1.0f, 0.5f, 0.0f}, {1, 0, 0, 0, 0, 0}, {0, 1, 0, 0.25f, 0.25f, 0.25f}};
    for (int i = 0; i < 3; i++) {
        memcpy(bin + n, v[i], sizeof v[i]);
        n += sizeof v[i];
        uint16_t a = i == 1 ? 32768 : 65535;
        memcpy(bin + n, &a, 2);
        n += 2;
    }
    bin[n++] = 3;
    int idx[3] = {0, 1, 2};
    memcpy(bin + n, idx, sizeof idx);
    n += sizeof idx;
    assert_int_equal(mesh_read_ply((const char *)bin, n, &m, &d), 0);
    assert_float_equal(m.look.color[1], (float)srgb_linear(0.5), 1e-6f);
    assert_float_equal(m.look.color[7], 32768.0f / 65535.0f, 1e-6f);
    assert_float_equal(m.look.color[8], (float)srgb_linear(0.25), 1e-6f);
    mesh_free(&m);
}

static void test_materials_ply_texcoords_and_texture_file(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    /* MeshLab's layout: a face list of u v per corner and the texture named in a comment. */
    write_text(dir, "quad.ply",
               "ply\nformat ascii 1.0\ncomment TextureFile quad tex.png\n"
               "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
               "element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n"
               "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 8 0 0 1 0 1 1 0 1\n");
    write_png(dir, "quad tex.png", 2, 2);
    mesh_t m;
    mt_diag_t d;
    int r = load(dir, "quad.ply", &m, &d);
    if (r)
        fail_msg("%s", d.msg);
    assert_int_equal(m.vertex_count, 4);
    assert_int_equal(m.face_count, 2);
    const mesh_appearance_t *a = &m.look;
    assert_non_null(a->face_uv);
    /* Triangle 1 is the fan (0, 2, 3): corner 3 has (0, 1) -> (0, 0) from the top. */
    const float *uv = a->uv + 2 * a->face_uv[5];
    assert_float_equal(uv[0], 0.0f, 0.0f);
    assert_float_equal(uv[1], 0.0f, 0.0f);
    uv = a->uv + 2 * a->face_uv[1]; /* corner 1: (1, 0) -> (1, 1) */
    assert_float_equal(uv[0], 1.0f, 0.0f);
    assert_float_equal(uv[1], 1.0f, 0.0f);
    assert_int_equal(a->material_count, 1);
    assert_int_equal(a->materials[0].image, 0);
    assert_int_equal(a->images[0].width, 2);
    mesh_free(&m);
    /* Per-vertex s t, no texture file. */
    static const char st[] = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                             "property float z\nproperty float s\nproperty float t\n"
                             "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                             "0 0 0 0.25 0.75\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n";
    assert_int_equal(mesh_read_ply(st, sizeof st - 1, &m, &d), 0);
    assert_int_equal(m.look.uv_count, 3);
    assert_float_equal(m.look.uv[0], 0.25f, 0.0f);
    assert_float_equal(m.look.uv[1], 0.25f, 1e-7f);
    assert_memory_equal(m.look.face_uv, m.faces, sizeof(uint32_t) * 3);
    mesh_free(&m);
}

static void test_materials_off_colors_bytes_and_floats(void **state)
{
    (void)state;
    static const char bytes[] = "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 128 0 255\n0 1 0 0 0 255 128\n3 0 1 2\n";
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_off(bytes, sizeof bytes - 1, &m, &d), 0);
    assert_non_null(m.look.color);
    assert_float_equal(m.look.color[0], 1.0f, 1e-6f);
    assert_float_equal(m.look.color[5], (float)srgb_linear(128.0 / 255.0), 1e-6f);
    assert_float_equal(m.look.color[11], 128.0f / 255.0f, 1e-6f);
    mesh_free(&m);
    /* Floats in [0,1], no alpha: opaque. */
    static const char floats[] = "COFF\n3 1 0\n0 0 0 1 0.5 0\n1 0 0 0 0 1\n0 1 0 0.5 0.5 0.5\n3 0 1 2\n";
    assert_int_equal(mesh_read_off(floats, sizeof floats - 1, &m, &d), 0);
    assert_float_equal(m.look.color[1], (float)srgb_linear(0.5), 1e-6f);
    assert_float_equal(m.look.color[3], 1.0f, 0.0f);
    mesh_free(&m);
    /* Plain OFF: the numbers after x y z are not a colour. */
    static const char plain[] = "OFF\n3 1 0\n0 0 0 1 1 1\n1 0 0\n0 1 0\n3 0 1 2\n";
    assert_int_equal(mesh_read_off(plain, sizeof plain - 1, &m, &d), 0);
    assert_null(m.look.color);
    mesh_free(&m);
}

/* ---- images ------------------------------------------------------------------ */

static void test_materials_image_decode_checks_sizes_first(void **state)
{
    (void)state;
    mesh_image_t im;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_image_decode("GIF89a", 6, "a.gif", &im, &d), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "a.gif"));
    assert_int_equal(mesh_image_decode(NULL, 0, "none", &im, &d), MT_ERR_FORMAT);
    /* A well-formed header declaring 20000×20000 pixels: refused from the
     * header, before stb allocates 1.6 GB. */
    unsigned char png[33] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R',
                             0, 0, 0x4e, 0x20, 0, 0, 0x4e, 0x20, 8, 6, 0, 0, 0};
    int r = mesh_image_decode(png, sizeof png, "huge.png", &im, &d);
    assert_true(r == MT_ERR_LIMIT || r == MT_ERR_FORMAT);
    assert_null(im.rgba);
    /* A JPEG whose Huffman table counts 16 × 255 codes (stb would write past
     * its 256-entry tables): refused before stb sees it. */
    unsigned char jpg[64] = {0xff, 0xd8, 0xff, 0xc4, 0x00, 0x13, 0x00};
    for (int i = 0; i < 16; i++)
        jpg[7 + i] = 255;
    jpg[23] = 0xff, jpg[24] = 0xd9;
    assert_int_equal(mesh_image_decode(jpg, sizeof jpg, "bad.jpg", &im, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "Huffman"));
    assert_null(im.rgba);
    /* A real 3×2 PNG decodes to the bytes written. */
    const char *dir = mt_test_tmpdir();
    write_png(dir, "small.png", 3, 2);
    char path[8300];
    snprintf(path, sizeof path, "%s/small.png", dir);
    size_t len;
    char *data = mt_test_read_file(path, &len);
    assert_non_null(data);
    assert_int_equal(mesh_image_decode(data, len, "small.png", &im, &d), 0);
    assert_int_equal(im.width, 3);
    assert_int_equal(im.height, 2);
    assert_int_equal(im.rgba[4 * (1 * 3 + 2)], 80);
    assert_int_equal(im.encoded_size, len);
    assert_memory_equal(im.encoded, data, len);
    /* Every truncation of it is a clean error, never a crash. */
    for (size_t cut = 0; cut + 1 < len; cut += 3) {
        mesh_image_t t;
        memset(&d, 0, sizeof d);
        int e = mesh_image_decode(data, cut, "cut.png", &t, &d);
        if (e == 0) {
            free(t.rgba);
            free(t.encoded);
            continue; /* stb tolerates a missing IEND */
        }
        assert_true(e < 0);
        assert_true(d.msg[0] != 0);
        assert_null(t.rgba);
    }
    free(im.rgba);
    free(im.encoded);
    free(data);
}

/* ---- glTF ---------------------------------------------------------------------- */

static void base64(const unsigned char *in, size_t n, char *out)
{
    static const char tab[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)in[i] << 16 | (i + 1 < n ? (uint32_t)in[i + 1] << 8 : 0) | (i + 2 < n ? in[i + 2] : 0);
        out[o++] = tab[(v >> 18) & 63];
        out[o++] = tab[(v >> 12) & 63];
        out[o++] = i + 1 < n ? tab[(v >> 6) & 63] : '=';
        out[o++] = i + 2 < n ? tab[v & 63] : '=';
    }
    out[o] = 0;
}

/* A quad (two triangles, 4 vertices) with TEXCOORD_0 and COLOR_0 in one
 * data: URI buffer, and the material JSON given. */
static char *quad_gltf(const char *material, const char *extensions)
{
    float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    float uv[8] = {0, 1, 1, 1, 1, 0, 0, 0};
    float col[16] = {1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 1, 0.5f};
    uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
    unsigned char buf[48 + 32 + 64 + 12];
    memcpy(buf, pos, 48);
    memcpy(buf + 48, uv, 32);
    memcpy(buf + 80, col, 64);
    memcpy(buf + 144, idx, 12);
    char b64[256];
    base64(buf, sizeof buf, b64);
    char *json = malloc(8192);
    snprintf(json, 8192,
             "{\"asset\":{\"version\":\"2.0\"},%s\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":1,\"COLOR_0\":2},"
             "\"indices\":3,\"material\":0}]}],\"materials\":[%s],"
             "\"buffers\":[{\"byteLength\":156,\"uri\":\"data:application/octet-stream;base64,%s\"}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":48},"
             "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":32},{\"buffer\":0,\"byteOffset\":80,\"byteLength\":64},"
             "{\"buffer\":0,\"byteOffset\":144,\"byteLength\":12}],"
             "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\","
             "\"min\":[0,0,0],\"max\":[1,1,0]},{\"bufferView\":1,\"componentType\":5126,\"count\":4,\"type\":\"VEC2\"},"
             "{\"bufferView\":2,\"componentType\":5126,\"count\":4,\"type\":\"VEC4\"},"
             "{\"bufferView\":3,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}]}",
             extensions, material, b64);
    return json;
}

static void test_materials_gltf_material_colors_and_transform(void **state)
{
    (void)state;
    char *json = quad_gltf(
        "{\"name\":\"m\",\"alphaMode\":\"MASK\",\"alphaCutoff\":0.3,\"doubleSided\":true,"
        "\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.5,0.25,1,1]},"
        "\"extensions\":{\"KHR_materials_unlit\":{}}}",
        "\"extensionsUsed\":[\"KHR_materials_unlit\"],");
    mesh_t m;
    mt_diag_t d = {{0}};
    int r = mesh_read_gltf(json, strlen(json), NULL, &m, &d);
    if (r)
        fail_msg("%s", d.msg);
    assert_true(m.y_up_by_format);
    const mesh_appearance_t *a = &m.look;
    assert_int_equal(a->material_count, 1);
    const mesh_material_t *mt = &a->materials[0];
    assert_float_equal(mt->base_color[1], 0.25f, 0.0f);
    assert_int_equal(mt->alpha_mode, MESH_ALPHA_MASK);
    assert_float_equal(mt->alpha_cutoff, 0.3f, 1e-7f);
    assert_true(mt->unlit);
    assert_true(mt->double_sided);
    /* COLOR_0 is linear already: taken as it is. */
    assert_non_null(a->color);
    assert_float_equal(a->color[4 * 3 + 3], 0.5f, 0.0f);
    assert_float_equal(a->color[4 * 1 + 1], 1.0f, 0.0f);
    /* TEXCOORD_0 without a texture is kept (exports carry it), per vertex. */
    assert_non_null(a->face_uv);
    assert_memory_equal(a->face_uv, m.faces, sizeof(uint32_t) * 6);
    assert_float_equal(a->uv[2 * 2], 1.0f, 0.0f);
    assert_float_equal(a->uv[2 * 2 + 1], 0.0f, 0.0f);
    mesh_free(&m);
    free(json);

    /* A texture with KHR_texture_transform: offset (0.5, 0), rotation 0,
     * scale (0.5, 2) baked into the coordinates: u' = 0.5 u + 0.5, v' = 2 v. */
    const char *dir = mt_test_tmpdir();
    write_png(dir, "t.png", 2, 2);
    json = quad_gltf("{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0,"
                     "\"extensions\":{\"KHR_texture_transform\":{\"offset\":[0.5,0],\"scale\":[0.5,2]}}}}}",
                     "\"extensionsUsed\":[\"KHR_texture_transform\"],\"textures\":[{\"source\":0,\"sampler\":0}],"
                     "\"samplers\":[{\"wrapS\":33071,\"wrapT\":33648,\"magFilter\":9728}],"
                     "\"images\":[{\"uri\":\"t.png\"}],");
    char path[8300];
    snprintf(path, sizeof path, "%s/quad.gltf", dir);
    write_text(dir, "quad.gltf", json);
    free(json);
    memset(&d, 0, sizeof d);
    r = mesh_load(path, &m, &d);
    if (r)
        fail_msg("%s", d.msg);
    a = &m.look;
    assert_int_equal(a->image_count, 1);
    assert_int_equal(a->materials[0].image, 0);
    assert_int_equal(a->materials[0].wrap_s, MESH_WRAP_CLAMP);
    assert_int_equal(a->materials[0].wrap_t, MESH_WRAP_MIRROR);
    assert_true(a->materials[0].nearest);
    /* Vertex 1: uv (1, 1) -> (1.0, 2.0); vertex 3: (0, 0) -> (0.5, 0). */
    assert_float_equal(a->uv[2], 1.0f, 1e-6f);
    assert_float_equal(a->uv[3], 2.0f, 1e-6f);
    assert_float_equal(a->uv[6], 0.5f, 1e-6f);
    assert_float_equal(a->uv[7], 0.0f, 1e-6f);
    mesh_free(&m);
}

static void test_materials_gltf_bad_references_fail_cleanly(void **state)
{
    (void)state;
    static const struct {
        const char *material, *extra, *expect;
    } cases[] = {
        {"{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":3}}}", "", "texture 3"},
        {"{\"alphaMode\":\"MASK\",\"alphaCutoff\":-1}", "", "alphaCutoff"},
        {"{\"alphaMode\":\"GLASS\"}", "", "alphaMode"},
        {"{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}", "\"textures\":[{\"source\":4}],",
         "image 4"},
        {"{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}",
         "\"textures\":[{\"source\":0,\"sampler\":2}],\"images\":[{\"uri\":\"x.png\"}],", "sampler 2"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *json = quad_gltf(cases[i].material, cases[i].extra);
        mesh_t m;
        mt_diag_t d = {{0}};
        int r = mesh_read_gltf(json, strlen(json), NULL, &m, &d);
        free(json);
        if (r >= 0 || !strstr(d.msg, cases[i].expect))
            fail_msg("case %zu: '%s' lacks '%s'", i, d.msg, cases[i].expect);
        assert_null(m.positions);
    }
    /* An embedded image that is not an image: one clean error naming it. */
    char *json = quad_gltf("{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}",
                           "\"textures\":[{\"source\":0}],\"images\":[{\"name\":\"junk\",\"uri\":"
                           "\"data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAA\"}],");
    mesh_t m;
    mt_diag_t d = {{0}};
    int r = mesh_read_gltf(json, strlen(json), NULL, &m, &d);
    free(json);
    assert_true(r == MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "junk"));
}

static void test_materials_gltf_multi_material_truck(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf/CesiumMilkTruck.glb");
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_load(mt_test_shared("assets/gltf/CesiumMilkTruck.glb"), &m, &d), 0);
    const mesh_appearance_t *a = &m.look;
    /* truck, glass, window trim, wheels: two textured with the one atlas. */
    assert_int_equal(a->material_count, 4);
    assert_int_equal(a->image_count, 1);
    assert_int_equal(a->images[0].width, 2048);
    assert_int_equal(a->materials[0].image, 0);
    assert_int_equal(a->materials[3].image, 0);
    assert_int_equal(a->materials[1].image, -1);
    bool used[4] = {false};
    for (uint32_t f = 0; f < m.face_count; f++) {
        assert_true(a->face_material[f] < 4);
        used[a->face_material[f]] = true;
    }
    for (int k = 0; k < 4; k++)
        assert_true(used[k]);
    mesh_free(&m);
}

/* ---- split vertices and smoothing groups ----------------------------------------- */

static void test_materials_split_keeps_seams_as_copies(void **state)
{
    (void)state;
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_obj(CUBE_OBJ, strlen(CUBE_OBJ), &m, &d), 0);
    mesh_split_t s;
    assert_int_equal(mesh_split_build(&m, &s), 0);
    /* Every cube corner is used with three different coordinates (one per
     * face around it, the quads' corners 1..4 rotate), so split count > 8. */
    assert_true(s.count > m.vertex_count);
    /* The first eight are the file's vertices; every copy names its source;
     * every split face's corners are the mesh face's vertices with the
     * corner's own coordinate. */
    for (uint32_t i = 0; i < m.vertex_count; i++)
        assert_int_equal(s.source[i], i);
    for (uint32_t c = 0; c < 3 * m.face_count; c++) {
        uint32_t v = s.faces[c];
        assert_int_equal(s.source[v], m.faces[c]);
        const float *want = m.look.uv + 2 * m.look.face_uv[c];
        assert_memory_equal(s.uv + 2 * v, want, sizeof(float) * 2);
    }
    /* No two split vertices share both source and coordinate. */
    for (uint32_t i = 0; i < s.count; i++)
        for (uint32_t j = i + 1; j < s.count; j++)
            assert_false(s.source[i] == s.source[j] && s.uv[2 * i] == s.uv[2 * j] &&
                         s.uv[2 * i + 1] == s.uv[2 * j + 1]);
    mesh_split_free(&s);
    mesh_free(&m);
}

static void test_materials_normal_groups_join_smooth_seams_only(void **state)
{
    (void)state;
    /* Two unit squares in the plane z = 0 sharing the edge x = 1, but with
     * their own vertices (a glTF UV seam): authored normals all +z, so the
     * seam vertices join; a third square folded up at x = 2 (normals +x
     * there) stays apart: a hard edge. */
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, 12, 6), 0);
    const float p[36] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 1, 0, 0, 2, 0, 0,
                         2, 1, 0, 1, 1, 0, 2, 0, 0, 2, 0, 1, 2, 1, 1, 2, 1, 0};
    const uint32_t f[18] = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7, 8, 9, 10, 8, 10, 11};
    memcpy(m.positions, p, sizeof p);
    memcpy(m.faces, f, sizeof f);
    m.look.normal = malloc(sizeof(float) * 36);
    for (int i = 0; i < 12; i++) {
        float *n = m.look.normal + 3 * i;
        n[0] = i >= 8 ? -1.0f : 0.0f;
        n[1] = 0.0f;
        n[2] = i >= 8 ? 0.0f : 1.0f;
    }
    mesh_topology_t t;
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    mesh_normal_groups_t g;
    assert_int_equal(mesh_normal_groups_build(&m, &t, &g), 0);
    /* (1,0,0) is vertices 1 and 4: joined; (2,0,0) is 5 and 8: apart. */
    assert_int_equal(g.of_vertex[1], g.of_vertex[4]);
    assert_int_equal(g.of_vertex[2], g.of_vertex[7]);
    assert_int_not_equal(g.of_vertex[5], g.of_vertex[8]);
    assert_int_equal(g.count, 12 - 2);
    float *n = malloc(sizeof(float) * 3 * g.count);
    mesh_normal_groups_eval(&g, m.positions, m.faces, NULL, 0, n);
    /* The joined seam is flat: exactly +z; the folded square's -x... its
     * winding makes (0,-1,0)x... whatever the fold gives, it is not +z. */
    const float *ns = n + 3 * g.of_vertex[1];
    assert_float_equal(ns[2], 1.0f, 1e-6f);
    const float *nf = n + 3 * g.of_vertex[8];
    assert_float_equal(nf[2], 0.0f, 1e-6f);
    /* Evaluating only some groups gives the same numbers as all of them. */
    float *n2 = calloc(3 * g.count, sizeof(float));
    uint32_t which[2] = {g.of_vertex[1], g.of_vertex[8]};
    mesh_normal_groups_eval(&g, m.positions, m.faces, which, 2, n2);
    assert_memory_equal(n2 + 3 * which[0], n + 3 * which[0], sizeof(float) * 3);
    assert_memory_equal(n2 + 3 * which[1], n + 3 * which[1], sizeof(float) * 3);
    free(n);
    free(n2);
    mesh_normal_groups_free(&g);
    /* Without authored normals every vertex is its own group. */
    free(m.look.normal);
    m.look.normal = NULL;
    assert_int_equal(mesh_normal_groups_build(&m, &t, &g), 0);
    assert_int_equal(g.count, 12);
    for (uint32_t i = 0; i < 12; i++)
        assert_int_equal(g.of_vertex[i], i);
    mesh_normal_groups_free(&g);
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_materials_outward_closed(void **state)
{
    (void)state;
    /* A tetrahedron, outward; then one face flipped; then all faces flipped. */
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, 4, 4), 0);
    const float p[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t out[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    memcpy(m.positions, p, sizeof p);
    memcpy(m.faces, out, sizeof out);
    mesh_topology_t t;
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_true(mesh_topology_outward_closed(&t, m.positions));
    mesh_topology_free(&t);
    m.faces[1] = 1, m.faces[2] = 2; /* face 0 flipped: inconsistent */
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_false(mesh_topology_outward_closed(&t, m.positions));
    mesh_topology_free(&t);
    for (int f = 0; f < 4; f++) { /* all flipped: consistent but inward */
        uint32_t x = out[3 * f + 1];
        m.faces[3 * f] = out[3 * f];
        m.faces[3 * f + 1] = out[3 * f + 2];
        m.faces[3 * f + 2] = x;
    }
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_false(mesh_topology_outward_closed(&t, m.positions));
    mesh_topology_free(&t);
    mesh_free(&m);
}

static void test_materials_validate_rejects_bad_appearance(void **state)
{
    (void)state;
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_obj(CUBE_OBJ, strlen(CUBE_OBJ), &m, &d), 0);
    char why[256];
    assert_int_equal(mesh_validate(&m, why, sizeof why), 0);
    m.look.face_uv[5] = m.look.uv_count;
    assert_int_equal(mesh_validate(&m, why, sizeof why), MT_ERR_FORMAT);
    assert_non_null(strstr(why, "face 1"));
    m.look.face_uv[5] = 0;
    m.look.uv[0] = NAN;
    assert_int_equal(mesh_validate(&m, why, sizeof why), MT_ERR_FORMAT);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_materials_obj_mtl_texture),
        cmocka_unit_test(test_materials_obj_missing_files_warn),
        cmocka_unit_test(test_materials_obj_texture_paths_stay_inside),
        cmocka_unit_test(test_materials_obj_side_files_follow_the_input_rules),
        cmocka_unit_test(test_materials_obj_corrupt_texture_is_an_error),
        cmocka_unit_test(test_materials_obj_vertex_colors),
        cmocka_unit_test(test_materials_mtl_statements),
        cmocka_unit_test(test_materials_ply_colors_ascii_and_binary),
        cmocka_unit_test(test_materials_ply_texcoords_and_texture_file),
        cmocka_unit_test(test_materials_off_colors_bytes_and_floats),
        cmocka_unit_test(test_materials_image_decode_checks_sizes_first),
        cmocka_unit_test(test_materials_gltf_material_colors_and_transform),
        cmocka_unit_test(test_materials_gltf_bad_references_fail_cleanly),
        cmocka_unit_test(test_materials_gltf_multi_material_truck),
        cmocka_unit_test(test_materials_split_keeps_seams_as_copies),
        cmocka_unit_test(test_materials_normal_groups_join_smooth_seams_only),
        cmocka_unit_test(test_materials_outward_closed),
        cmocka_unit_test(test_materials_validate_rejects_bad_appearance),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
