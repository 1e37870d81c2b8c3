/* The model as authored, through the whole app on lavapipe: golden images of textured, unlit, vertex-coloured and OBJ+MTL models, a textured drag without seam cracks, the part view over a texture, the plain model, and --up. */
#include "helpers.h"

#include "app/app.h"
#include "core/error.h"
#include "mesh/generate.h"
#include "mesh/mesh.h"
#include "render/render.h"
#include "ui/ui.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "stb_image.h"
#include "stb_image_write.h"

#define W 640
#define H 400
/* The app's clear colour, sRGB 0.17 0.18 0.21 (render_view_frame_bbox) as PNG bytes. */
static const int BG[3] = {43, 46, 54};

/* ---- fixtures ---------------------------------------------------------------- */

static void write_file(const char *dir, const char *name, const char *text)
{
    char path[8300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    assert_int_equal(fclose(f), 0);
}

/* The benchmark's gingerbread figure (mesh_generate_figure) as OBJ: texture
 * coordinates box-projected per vertex and axis (so the cube edges of the
 * limbs are UV seams), the legs (centroid y < -0.15) in a plain red-brown Kd
 * material and the rest in a checker map_Kd. Without `mtl`: geometry only. */
static void write_figure(const char *dir, const char *name, bool mtl, uint32_t tips[MESH_FIGURE_LIMBS],
                         mesh_t *out)
{
    mesh_t m;
    assert_int_equal(mesh_generate_figure(2500, &m, tips), 0);
    char path[8300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    if (mtl)
        fprintf(f, "mtllib figure.mtl\n");
    for (uint32_t v = 0; v < m.vertex_count; v++)
        fprintf(f, "v %.9g %.9g %.9g\n", m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
    for (uint32_t v = 0; mtl && v < m.vertex_count; v++) {
        const float *p = m.positions + 3 * v;
        fprintf(f, "vt %.6g %.6g\nvt %.6g %.6g\nvt %.6g %.6g\n", 4 * p[2], 4 * p[1], 4 * p[0], 4 * p[2], 4 * p[0],
                4 * p[1]);
    }
    for (int pass = 0; pass < 2; pass++) {
        if (mtl)
            fprintf(f, "usemtl %s\n", pass ? "skin" : "checker");
        for (uint32_t t = 0; t < m.face_count; t++) {
            const uint32_t *c = m.faces + 3 * t;
            const float *a = m.positions + 3 * c[0], *b = m.positions + 3 * c[1], *d = m.positions + 3 * c[2];
            int leg = (a[1] + b[1] + d[1]) / 3.0f < -0.15f;
            if ((mtl && leg != pass) || (!mtl && pass))
                continue;
            float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
            float n[3] = {fabsf(e1[1] * e2[2] - e1[2] * e2[1]), fabsf(e1[2] * e2[0] - e1[0] * e2[2]),
                          fabsf(e1[0] * e2[1] - e1[1] * e2[0])};
            uint32_t axis = n[0] >= n[1] && n[0] >= n[2] ? 0 : n[1] >= n[2] ? 1 : 2;
            if (mtl)
                fprintf(f, "f %u/%u %u/%u %u/%u\n", c[0] + 1, 3 * c[0] + axis + 1, c[1] + 1, 3 * c[1] + axis + 1,
                        c[2] + 1, 3 * c[2] + axis + 1);
            else
                fprintf(f, "f %u %u %u\n", c[0] + 1, c[1] + 1, c[2] + 1);
        }
    }
    assert_int_equal(fclose(f), 0);
    if (mtl) {
        write_file(dir, "figure.mtl",
                   "newmtl checker\nKd 1 1 1\nmap_Kd checker.png\n\nnewmtl skin\nKd 0.62 0.28 0.18\n");
        uint8_t px[64 * 64 * 4];
        for (int y = 0; y < 64; y++)
            for (int x = 0; x < 64; x++) {
                uint8_t *q = px + 4 * (y * 64 + x);
                bool dark = ((x / 8) + (y / 8)) & 1;
                q[0] = dark ? 40 : 235, q[1] = dark ? 90 : 220, q[2] = dark ? 160 : 180, q[3] = 255;
            }
        snprintf(path, sizeof path, "%s/checker.png", dir);
        assert_true(stbi_write_png(path, 64, 64, 4, px, 64 * 4) != 0);
    }
    if (out)
        *out = m;
    else
        mesh_free(&m);
}

/* A UV sphere with sRGB vertex colours from its position (red to the right,
 * green up, blue to the front), as ASCII PLY with uchar red green blue. */
static void write_colored_ply(const char *dir, const char *name)
{
    const uint32_t rings = 16, segs = 24, nv = (rings - 1) * segs + 2, nf = 2 * segs * (rings - 1);
    char path[8300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "ply\nformat ascii 1.0\nelement vertex %u\nproperty float x\nproperty float y\nproperty float z\n"
               "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face %u\n"
               "property list uchar int vertex_indices\nend_header\n",
            nv, nf);
    const double pi = 3.14159265358979;
    for (uint32_t i = 0; i < nv; i++) {
        double x, y, z;
        if (i == 0 || i == nv - 1) {
            x = z = 0.0;
            y = i == 0 ? 1.0 : -1.0;
        } else {
            uint32_t r = (i - 1) / segs + 1, s = (i - 1) % segs;
            double th = pi * r / rings, ph = 2.0 * pi * s / segs;
            x = sin(th) * cos(ph), y = cos(th), z = sin(th) * sin(ph);
        }
        fprintf(f, "%.6f %.6f %.6f %d %d %d\n", x, y, z, (int)(127.5 + 127.5 * x), (int)(127.5 + 127.5 * y),
                (int)(127.5 - 127.5 * z));
    }
    for (uint32_t s = 0; s < segs; s++) /* caps, then the bands; outward (counter-clockwise seen from outside) */
        fprintf(f, "3 0 %u %u\n", 1 + (s + 1) % segs, 1 + s);
    for (uint32_t r = 0; r + 2 < rings; r++)
        for (uint32_t s = 0; s < segs; s++) {
            uint32_t a = 1 + r * segs + s, b = 1 + r * segs + (s + 1) % segs, c = a + segs, d = b + segs;
            fprintf(f, "3 %u %u %u\n3 %u %u %u\n", a, b, d, a, d, c);
        }
    for (uint32_t s = 0; s < segs; s++) {
        uint32_t base = 1 + (rings - 2) * segs;
        fprintf(f, "3 %u %u %u\n", nv - 1, base + s, base + (s + 1) % segs);
    }
    assert_int_equal(fclose(f), 0);
}

/* ---- the app ---------------------------------------------------------------- */

/* Runs the app headless on `model` with the replay `script` (a `size` line is
 * added); captures land in `shots`. */
static void replay(const char *model, mesh_up_t up, const char *script, const char *shots)
{
    const char *dir = mt_test_tmpdir();
    char sp[4300];
    snprintf(sp, sizeof sp, "%s/s.replay", dir);
    char text[8192];
    snprintf(text, sizeof text, "morphtable-replay 1\n0 size %d %d\n%s", W, H, script);
    write_file(dir, "s.replay", text);
    mkdir(shots, 0777);
    app_options_t o = {.headless = true, .replay_path = sp, .quiet = true, .capture_dir = shots, .width = W,
                       .height = H, .model_path = model, .up = up};
    assert_int_equal(app_run(&o), 0);
}

static uint8_t *load_rgb(const char *path)
{
    int w, h, c;
    uint8_t *p = stbi_load(path, &w, &h, &c, 3);
    if (!p)
        fail_msg("cannot read %s", path);
    assert_int_equal(w, W);
    assert_int_equal(h, H);
    return p;
}

/* The rows above the control bar (the model's share of the picture). */
static int model_rows(void)
{
    ui_layout_t l;
    ui_layout_compute(&l, W, H);
    return (int)l.bar.y;
}

static bool is_bg(const uint8_t *p)
{
    return abs(p[0] - BG[0]) <= 3 && abs(p[1] - BG[1]) <= 3 && abs(p[2] - BG[2]) <= 3;
}

/* Compares with tests/golden/NAME (or writes it with MORPHTABLE_UPDATE_GOLDEN=1):
 * as test_render.c's golden, at least 99.5% of the pixels within ±2 per
 * channel and none beyond 64. */
static void golden(const char *actual, const char *name)
{
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char gp[8300];
    snprintf(gp, sizeof gp, "%s/tests/golden/%s", root ? root : ".", name);
    const char *update = getenv("MORPHTABLE_UPDATE_GOLDEN");
    if (update && !strcmp(update, "1")) {
        char cmd[17000];
        snprintf(cmd, sizeof cmd, "cp '%s' '%s'", actual, gp);
        assert_int_equal(system(cmd), 0);
        printf("wrote %s: look at it before committing\n", gp);
        return;
    }
    uint8_t *a = load_rgb(actual);
    int gw, gh, gc;
    uint8_t *g = stbi_load(gp, &gw, &gh, &gc, 3);
    if (!g)
        fail_msg("cannot read %s; regenerate with MORPHTABLE_UPDATE_GOLDEN=1", gp);
    assert_int_equal(gw, W);
    assert_int_equal(gh, H);
    size_t npx = (size_t)W * H, over = 0;
    int worst_all = 0;
    for (size_t i = 0; i < npx; i++) {
        int worst = 0;
        for (int ch = 0; ch < 3; ch++) {
            int d = abs((int)a[3 * i + ch] - (int)g[3 * i + ch]);
            worst = d > worst ? d : worst;
        }
        over += worst > 2;
        worst_all = worst > worst_all ? worst : worst_all;
    }
    printf("%s: %zu pixels beyond ±2, max %d\n", name, over, worst_all);
    if (over * 200 > npx || worst_all > 64)
        fail_msg("%s differs from %s: %zu pixels beyond ±2, max %d", actual, gp, over, worst_all);
    stbi_image_free(a);
    stbi_image_free(g);
}

/* Mean colour of the model's pixels (not background) above the bar. */
static void model_mean(const uint8_t *px, double mean[3], size_t *count)
{
    int rows = model_rows();
    size_t n = 0;
    double s[3] = {0, 0, 0};
    for (int y = 0; y < rows; y++)
        for (int x = 0; x < W; x++) {
            const uint8_t *p = px + 3 * ((size_t)y * W + x);
            if (is_bg(p))
                continue;
            n++;
            for (int c = 0; c < 3; c++)
                s[c] += p[c];
        }
    for (int c = 0; c < 3; c++)
        mean[c] = n ? s[c] / (double)n : 0.0;
    *count = n;
}

/* ---- tests ------------------------------------------------------------------- */

static void test_appearance_golden_gltf_textured_and_unlit(void **state)
{
    (void)state;
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char model[4300], shots[4300], actual[8400];
    snprintf(shots, sizeof shots, "%s/shots", mt_test_tmpdir());
    snprintf(model, sizeof model, "%s/tests/data/checker_box.gltf", root ? root : ".");
    replay(model, MESH_UP_POS_Y, "30 capture box.png\n", shots);
    snprintf(actual, sizeof actual, "%s/box.png", shots);
    golden(actual, "look_gltf_textured_640x400.png");
    /* The checker's cream and teal both show, and its red corner. */
    uint8_t *px = load_rgb(actual);
    size_t red = 0, teal = 0;
    for (int y = 0; y < model_rows(); y++)
        for (int x = 0; x < W; x++) {
            const uint8_t *p = px + 3 * ((size_t)y * W + x);
            red += p[0] > 120 && p[1] < 60 && p[2] < 60;
            teal += p[2] > p[0] + 30 && p[1] > p[0] + 30;
        }
    assert_true(red > 200 && teal > 2000);
    stbi_image_free(px);

    snprintf(model, sizeof model, "%s/tests/data/unlit_box.gltf", root ? root : ".");
    replay(model, MESH_UP_POS_Y, "30 capture unlit.png\n", shots);
    snprintf(actual, sizeof actual, "%s/unlit.png", shots);
    golden(actual, "look_gltf_unlit_640x400.png");
}

static void test_appearance_golden_truck(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/gltf/CesiumMilkTruck.glb");
    char shots[4300], actual[8400];
    snprintf(shots, sizeof shots, "%s/shots", mt_test_tmpdir());
    /* Four materials, two of them sharing the texture atlas. */
    replay(mt_test_shared("assets/gltf/CesiumMilkTruck.glb"), MESH_UP_POS_Y, "30 capture truck.png\n", shots);
    snprintf(actual, sizeof actual, "%s/truck.png", shots);
    golden(actual, "look_truck_640x400.png");
}

static void test_appearance_golden_ply_vertex_colors(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    write_colored_ply(dir, "ball.ply");
    char model[4300], shots[4300], actual[8400];
    snprintf(model, sizeof model, "%s/ball.ply", dir);
    snprintf(shots, sizeof shots, "%s/shots", dir);
    replay(model, MESH_UP_POS_Y, "30 capture ball.png\n", shots);
    snprintf(actual, sizeof actual, "%s/ball.png", shots);
    golden(actual, "look_ply_colors_640x400.png");
    /* The top is green, the right red: the colours reached the screen. */
    uint8_t *px = load_rgb(actual);
    double mean[3];
    size_t n;
    model_mean(px, mean, &n);
    assert_true(n > 10000);
    assert_true(fabs(mean[0] - mean[1]) > 5 || fabs(mean[1] - mean[2]) > 5); /* not grey */
    stbi_image_free(px);
}

/* The figure's left arm end (its tip vertex) on the screen, as the app's
 * camera shows the figure at W×H. */
static void arm_point(const mesh_t *m, uint32_t tip, float *sx, float *sy)
{
    float bmin[3], bmax[3];
    mesh_bbox(m->positions, m->vertex_count, bmin, bmax);
    render_view_t v;
    render_view_default(&v, bmin, bmax, W, H);
    render_view_inset(&v, H, 0.0f, (float)H - (float)model_rows());
    mat4_t pv = m4_mul(v.proj, v.view);
    const float *p = m->positions + 3 * tip;
    float c[4];
    for (int k = 0; k < 4; k++)
        c[k] = pv.m[k] * p[0] + pv.m[4 + k] * p[1] + pv.m[8 + k] * p[2] + pv.m[12 + k];
    *sx = 0.5f * (c[0] / c[3] + 1.0f);
    *sy = 0.5f * (c[1] / c[3] + 1.0f);
}

/* Background pixels that the model encloses (not reachable from the
 * picture's edges through background): a crack in the surface shows as one. */
static size_t enclosed_background(const uint8_t *px)
{
    int rows = model_rows();
    uint8_t *seen = calloc((size_t)W * rows, 1);
    int *stack = malloc(sizeof(int) * (size_t)W * rows);
    assert_true(seen && stack);
    size_t top = 0;
    for (int y = 0; y < rows; y++)
        for (int x = 0; x < W; x++)
            if ((x == 0 || y == 0 || x == W - 1 || y == rows - 1) && is_bg(px + 3 * ((size_t)y * W + x))) {
                seen[(size_t)y * W + x] = 1;
                stack[top++] = y * W + x;
            }
    while (top) {
        int i = stack[--top], x = i % W, y = i / W;
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (int k = 0; k < 4; k++) {
            int nx = x + nb[k][0], ny = y + nb[k][1];
            if (nx < 0 || ny < 0 || nx >= W || ny >= rows || seen[(size_t)ny * W + nx])
                continue;
            if (!is_bg(px + 3 * ((size_t)ny * W + nx)))
                continue;
            seen[(size_t)ny * W + nx] = 1;
            stack[top++] = ny * W + nx;
        }
    }
    size_t enclosed = 0;
    for (int y = 0; y < rows; y++)
        for (int x = 0; x < W; x++)
            enclosed += is_bg(px + 3 * ((size_t)y * W + x)) && !seen[(size_t)y * W + x];
    free(seen);
    free(stack);
    return enclosed;
}

static void test_appearance_golden_obj_mtl_drag_and_parts(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    uint32_t tips[MESH_FIGURE_LIMBS];
    mesh_t m;
    write_figure(dir, "figure.obj", true, tips, &m);
    char model[4300], shots[4300], actual[8400], script[2048];
    snprintf(model, sizeof model, "%s/figure.obj", dir);
    snprintf(shots, sizeof shots, "%s/shots", dir);
    /* As loaded: the checker body, the plain arms. */
    replay(model, MESH_UP_POS_Y, "30 capture still.png\n", shots);
    snprintf(actual, sizeof actual, "%s/still.png", shots);
    golden(actual, "look_obj_mtl_640x400.png");

    /* Mid-drag: a finger pulls the textured arm up; the arm's cube edges are
     * UV seams (the split vertices must move together, the checker must run
     * on across them). */
    float x, y;
    arm_point(&m, tips[MESH_FIGURE_ARM_POS_X], &x, &y);
    snprintf(script, sizeof script,
             "0 ui animation on\n100 down 0 %.4f %.4f\n150 move 0 %.4f %.4f\n200 move 0 %.4f %.4f\n"
             "260 move 0 %.4f %.4f\n300 capture drag.png\n",
             x, y, x, y - 0.04f, x - 0.02f, y - 0.10f, x - 0.03f, y - 0.16f);
    replay(model, MESH_UP_POS_Y, script, shots);
    snprintf(actual, sizeof actual, "%s/drag.png", shots);
    uint8_t *px = load_rgb(actual);
    size_t holes = enclosed_background(px);
    printf("drag: %zu background pixels enclosed by the model\n", holes);
    assert_int_equal(holes, 0);
    stbi_image_free(px);
    golden(actual, "look_drag_seams_640x400.png");

    /* The part view over the texture: tinted, the checker still visible. */
    replay(model, MESH_UP_POS_Y, "0 ui parts 7\n60 capture parts.png\n", shots);
    snprintf(actual, sizeof actual, "%s/parts.png", shots);
    golden(actual, "look_parts_texture_640x400.png");
    /* Both checker tones still show through the torso's tint: a wide spread of brightness. */
    px = load_rgb(actual);
    int lo = 255, hi = 0;
    int cx = W / 2, rows = model_rows();
    for (int yy = rows / 3; yy < 2 * rows / 3; yy++)
        for (int xx = cx - 20; xx < cx + 20; xx++) {
            const uint8_t *p = px + 3 * ((size_t)yy * W + xx);
            if (is_bg(p))
                continue;
            int l = (p[0] + p[1] + p[2]) / 3;
            lo = l < lo ? l : lo;
            hi = l > hi ? l : hi;
        }
    printf("parts over texture: brightness %d..%d in the torso\n", lo, hi);
    assert_true(hi - lo > 40);
    stbi_image_free(px);

    /* Plain: the clay figure, as the same geometry without any material draws. */
    replay(model, MESH_UP_POS_Y, "0 ui plain on\n30 capture plain.png\n", shots);
    write_figure(dir, "clay.obj", false, tips, NULL);
    snprintf(model, sizeof model, "%s/clay.obj", dir);
    replay(model, MESH_UP_POS_Y, "30 capture clay.png\n", shots);
    char a[8400], b[8400];
    snprintf(a, sizeof a, "%s/plain.png", shots);
    snprintf(b, sizeof b, "%s/clay.png", shots);
    uint8_t *pa = load_rgb(a), *pb = load_rgb(b);
    size_t over = 0, npx = (size_t)W * model_rows();
    for (size_t i = 0; i < 3 * npx; i++)
        over += abs(pa[i] - pb[i]) > 2;
    printf("plain vs clay: %zu channel values beyond ±2\n", over);
    assert_true(over * 200 < npx);
    stbi_image_free(pa);
    stbi_image_free(pb);
    mesh_free(&m);
}

/* --up z stands a Z-up box upright: its silhouette is taller than wide; +y
 * (the default) leaves it lying. */
static void test_appearance_up_z_stands_upright(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    /* 0.2 × 0.3 × 1.0, long along +z, outward faces. */
    write_file(dir, "tall.obj",
               "v 0 0 0\nv 0 0 1\nv 0 0.3 0\nv 0 0.3 1\nv 0.2 0 0\nv 0.2 0 1\nv 0.2 0.3 0\nv 0.2 0.3 1\n"
               "f 1 3 7 5\nf 2 6 8 4\nf 1 5 6 2\nf 3 4 8 7\nf 1 2 4 3\nf 5 7 8 6\n");
    char model[4300], shots[4300], actual[8400];
    snprintf(model, sizeof model, "%s/tall.obj", dir);
    snprintf(shots, sizeof shots, "%s/shots", dir);
    for (int up = 0; up < 2; up++) {
        replay(model, up ? MESH_UP_POS_Z : MESH_UP_POS_Y, "30 capture tall.png\n", shots);
        snprintf(actual, sizeof actual, "%s/tall.png", shots);
        uint8_t *px = load_rgb(actual);
        int x0 = W, x1 = -1, y0 = H, y1 = -1;
        for (int y = 0; y < model_rows(); y++)
            for (int x = 0; x < W; x++)
                if (!is_bg(px + 3 * ((size_t)y * W + x))) {
                    x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1;
                    y0 = y < y0 ? y : y0, y1 = y > y1 ? y : y1;
                }
        int w = x1 - x0 + 1, h = y1 - y0 + 1;
        printf("--up %s: silhouette %dx%d\n", up ? "z" : "y", w, h);
        assert_true(w > 0 && h > 0);
        if (up)
            assert_true(h > 2 * w); /* 1.0 tall against a 0.2..0.36 wide footprint */
        else
            assert_true(w > h);
        stbi_image_free(px);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_appearance_golden_gltf_textured_and_unlit),
        cmocka_unit_test(test_appearance_golden_truck),
        cmocka_unit_test(test_appearance_golden_ply_vertex_colors),
        cmocka_unit_test(test_appearance_golden_obj_mtl_drag_and_parts),
        cmocka_unit_test(test_appearance_up_z_stands_upright),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
