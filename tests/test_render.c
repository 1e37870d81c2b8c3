/* Renderer tests with the Khronos validation layer: golden image, updates, errors, window. */
#include "helpers.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "stb_image.h"
#include "stb_image_write.h"

#include "render/render.h"

#ifdef MT_HAVE_GLFW
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#endif

/* How to regenerate the golden image (after a deliberate change of the
 * shading, camera or default view; look at the new PNG before committing):
 *     MORPHTABLE_UPDATE_GOLDEN=1 meson test -C BUILD render
 * writes tests/golden/spot_256.png from the lavapipe rendering. */
#define GOLDEN_REL "tests/golden/spot_256.png"
#define GOLDEN_SIZE 256

/* ---- a tiny OBJ reader (v and f lines only), so this test does not depend
 * on the project's loaders ----------------------------------------------- */

typedef struct test_mesh {
    float *pos;
    uint32_t *faces;
    uint32_t nv, nf;
    float bmin[3], bmax[3];
} test_mesh_t;

static void load_spot(test_mesh_t *m)
{
    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char path[4096];
    snprintf(path, sizeof path, "%s/assets/spot.obj", root ? root : ".");
    size_t len = 0;
    char *text = mt_test_read_file(path, &len);
    if (!text)
        fail_msg("cannot read %s", path);
    uint32_t cv = 0, cf = 0;
    for (char *p = text; *p; p++)
        if (p == text || p[-1] == '\n') {
            cv += p[0] == 'v' && p[1] == ' ';
            cf += p[0] == 'f' && p[1] == ' ';
        }
    memset(m, 0, sizeof *m);
    m->pos = malloc((size_t)cv * 3 * sizeof(float));
    m->faces = malloc((size_t)cf * 2 * 3 * sizeof(uint32_t)); /* quads become 2 triangles */
    assert_non_null(m->pos);
    assert_non_null(m->faces);
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        if (line[0] == 'v' && line[1] == ' ') {
            float *p = m->pos + 3 * m->nv++;
            if (sscanf(line + 2, "%f %f %f", &p[0], &p[1], &p[2]) != 3)
                fail_msg("bad vertex line: %s", line);
        } else if (line[0] == 'f' && line[1] == ' ') {
            uint32_t idx[8], n = 0;
            char *s = line + 2;
            while (n < 8) {
                char *end;
                long v = strtol(s, &end, 10);
                if (end == s)
                    break;
                idx[n++] = (uint32_t)(v > 0 ? v - 1 : (long)m->nv + v);
                s = end;
                while (*s && *s != ' ')
                    s++; /* skip /vt/vn */
            }
            for (uint32_t k = 2; k < n && k < 4; k++) { /* fan */
                uint32_t *f = m->faces + 3 * m->nf++;
                f[0] = idx[0], f[1] = idx[k - 1], f[2] = idx[k];
            }
        }
    }
    free(text);
    for (int k = 0; k < 3; k++) {
        m->bmin[k] = INFINITY;
        m->bmax[k] = -INFINITY;
    }
    for (uint32_t v = 0; v < m->nv; v++)
        for (int k = 0; k < 3; k++) {
            m->bmin[k] = fminf(m->bmin[k], m->pos[3 * v + k]);
            m->bmax[k] = fmaxf(m->bmax[k], m->pos[3 * v + k]);
        }
}

static void free_mesh(test_mesh_t *m)
{
    free(m->pos);
    free(m->faces);
    memset(m, 0, sizeof *m);
}

/* ---- helpers ---------------------------------------------------------------- */

/* Headless renderer with validation on; `device` NULL = default choice.
 * Returns NULL (and the test is skipped) when the device does not exist. */
static render_t *make(uint32_t w, uint32_t h, uint32_t samples, const char *device)
{
    render_desc_t desc = {
        .width = w,
        .height = h,
        .headless = true,
        .samples = samples,
        .enable_validation = true,
        .device = device,
    };
    render_t *r = NULL;
    mt_diag_t d = {{0}};
    int err = render_create(&desc, &r, &d);
    if (err == MT_ERR_NODEVICE && device) {
        fprintf(stderr, "SKIP: no device '%s': %s\n", device, d.msg);
        return NULL;
    }
    if (err)
        fail_msg("render_create: %s (%s)", d.msg, mt_err_name(err));
    if (!render_validation_enabled(r))
        fail_msg("VK_LAYER_KHRONOS_validation is not active (install vulkan-validationlayers)");
    return r;
}

static uint8_t *capture(render_t *r)
{
    uint32_t w, h;
    render_size(r, &w, &h);
    uint8_t *px = malloc((size_t)w * h * 4);
    assert_non_null(px);
    mt_diag_t d = {{0}};
    int err = render_capture_rgba(r, px, 0, &d);
    if (err)
        fail_msg("render_capture_rgba: %s", d.msg);
    return px;
}

typedef struct diff_stats {
    size_t over;   /* pixels with some channel differing by more than `tol` */
    int max;       /* largest channel difference */
    double mean;   /* mean absolute channel difference */
} diff_stats_t;

static diff_stats_t compare(const uint8_t *a, const uint8_t *b, size_t npx, int tol,
                            uint8_t *diff_rgb)
{
    diff_stats_t s = {0, 0, 0.0};
    for (size_t i = 0; i < npx; i++) {
        int worst = 0;
        for (int c = 0; c < 3; c++) {
            int dd = abs((int)a[4 * i + c] - (int)b[4 * i + c]);
            worst = dd > worst ? dd : worst;
            s.mean += dd;
        }
        s.over += worst > tol;
        s.max = worst > s.max ? worst : s.max;
        if (diff_rgb) {
            /* Amplified difference in red over a dimmed copy of the expected image. */
            int v = worst * 8 > 255 ? 255 : worst * 8;
            diff_rgb[3 * i + 0] = (uint8_t)(worst ? v : b[4 * i] / 4);
            diff_rgb[3 * i + 1] = (uint8_t)(worst ? 0 : b[4 * i + 1] / 4);
            diff_rgb[3 * i + 2] = (uint8_t)(worst ? 0 : b[4 * i + 2] / 4);
        }
    }
    s.mean /= (double)npx * 3.0;
    return s;
}

/* Pixels that differ from the background (the top-left corner pixel). */
static size_t count_foreground(const uint8_t *px, uint32_t w, uint32_t h, uint32_t box[4])
{
    size_t n = 0;
    box[0] = w, box[1] = h, box[2] = 0, box[3] = 0; /* x0, y0, x1, y1 */
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            const uint8_t *p = px + 4 * ((size_t)y * w + x);
            if (abs(p[0] - px[0]) + abs(p[1] - px[1]) + abs(p[2] - px[2]) > 6) {
                n++;
                box[0] = x < box[0] ? x : box[0];
                box[1] = y < box[1] ? y : box[1];
                box[2] = x > box[2] ? x : box[2];
                box[3] = y > box[3] ? y : box[3];
            }
        }
    return n;
}

static void render_default(render_t *r, const test_mesh_t *m, render_view_t *view)
{
    uint32_t w, h;
    render_size(r, &w, &h);
    render_view_default(view, m->bmin, m->bmax, w, h);
    assert_int_equal(render_frame(r, view), 0);
}

static void assert_no_validation_messages(render_t *r)
{
    uint32_t n = render_validation_message_count(r);
    if (n)
        fail_msg("%u validation message(s) (see the log above)", n);
}

static const char *out_dir(void)
{
    static char buf[4096];
    const char *b = getenv("MORPHTABLE_BUILD_ROOT");
    snprintf(buf, sizeof buf, "%s/test-output", b ? b : ".");
    mkdir(buf, 0755);
    return buf;
}

/* ---- tests ------------------------------------------------------------------ */

/* (1) A headless renderer with validation on runs the whole API surface
 * (frames, mesh, colours, capture, resize, recapture) without a message. */
static void test_render_validation_clean(void **state)
{
    (void)state;
    test_mesh_t m;
    load_spot(&m);
    render_t *r = make(256, 192, 0, NULL);
    printf("device: %s, %u samples\n", render_device_name(r), render_samples(r));
    render_view_t view;
    render_view_default(&view, m.bmin, m.bmax, 256, 192);
    assert_int_equal(render_frame(r, &view), 0); /* no mesh yet: clears only */
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    for (int i = 0; i < 4; i++)
        assert_int_equal(render_frame(r, &view), 0);
    free(capture(r));

    float *colors = malloc((size_t)m.nv * 3 * sizeof(float));
    for (uint32_t v = 0; v < m.nv; v++) {
        colors[3 * v] = m.pos[3 * v + 1] > 0.5f ? 1.0f : 0.4f;
        colors[3 * v + 1] = 0.6f;
        colors[3 * v + 2] = 0.3f;
    }
    assert_int_equal(render_set_colors(r, colors), 0);
    assert_int_equal(render_update_positions(r, m.pos), 0);
    assert_int_equal(render_frame(r, &view), 0);
    assert_int_equal(render_set_colors(r, NULL), 0);
    assert_int_equal(render_frame(r, &view), 0);

    assert_int_equal(render_resize(r, 320, 200), 0);
    uint32_t w, h;
    render_size(r, &w, &h);
    assert_int_equal(w, 320);
    assert_int_equal(h, 200);
    render_view_default(&view, m.bmin, m.bmax, 320, 200);
    assert_int_equal(render_frame(r, &view), 0);
    char path[4200];
    snprintf(path, sizeof path, "%s/capture.png", mt_test_tmpdir());
    mt_diag_t d = {{0}};
    assert_int_equal(render_capture_png(r, path, &d), 0);
    int pw = 0, ph = 0, pc = 0;
    uint8_t *png = stbi_load(path, &pw, &ph, &pc, 3);
    assert_non_null(png);
    assert_int_equal(pw, 320);
    assert_int_equal(ph, 200);
    stbi_image_free(png);
    unlink(path);

    /* Replacing the mesh and clearing it are fine too. */
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    assert_int_equal(render_frame(r, &view), 0);
    assert_int_equal(render_set_mesh(r, NULL, NULL, 0, 0), 0);
    assert_int_equal(render_frame(r, &view), 0);
    assert_true(render_frame_count(r) >= 10);
    assert_no_validation_messages(r);
    free(colors);
    render_destroy(&r);
    assert_null(r);
    render_destroy(&r); /* NULL-safe */
    free_mesh(&m);
}

/* (2) Golden image of Spot on lavapipe. Tolerance: lavapipe is bit-exact
 * run to run, but another Mesa/LLVM build may contract or reorder float
 * operations (±1 LSB after sRGB encoding of smooth shading) and move an
 * edge sample: one of 4 MSAA samples flipping at the silhouette changes
 * a pixel by a quarter of the cow/background contrast, ≤ ~45 levels. So:
 * ≥ 99.5% of pixels within ±2 per channel, and no pixel off by more than 64
 * (a hole, a missing triangle, a wrong depth order or a swapped channel
 * changes pixels by far more, over far more than 0.5% of the image). */
static void test_render_golden_spot(void **state)
{
    (void)state;
    test_mesh_t m;
    load_spot(&m);
    render_t *r = make(GOLDEN_SIZE, GOLDEN_SIZE, 4, "llvmpipe");
    if (!r) {
        free_mesh(&m);
        skip();
    }
    assert_int_equal(render_samples(r), 4);
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    render_view_t view;
    render_default(r, &m, &view);
    uint8_t *px = capture(r);
    const size_t npx = (size_t)GOLDEN_SIZE * GOLDEN_SIZE;

    /* Device-independent sanity: the model is framed (inside the image with
     * a margin) and covers a plausible share of it. */
    uint32_t box[4];
    size_t fg = count_foreground(px, GOLDEN_SIZE, GOLDEN_SIZE, box);
    printf("foreground %.1f%%, box x %u..%u y %u..%u\n", 100.0 * (double)fg / (double)npx,
           box[0], box[2], box[1], box[3]);
    assert_true(fg > npx / 10 && fg < npx * 3 / 4);
    assert_true(box[0] > 2 && box[1] > 2 && box[2] < GOLDEN_SIZE - 3 && box[3] < GOLDEN_SIZE - 3);

    const char *root = getenv("MORPHTABLE_SOURCE_ROOT");
    char golden[4096];
    snprintf(golden, sizeof golden, "%s/%s", root ? root : ".", GOLDEN_REL);
    const char *update = getenv("MORPHTABLE_UPDATE_GOLDEN");
    if (update && strcmp(update, "1") == 0) {
        mt_diag_t d = {{0}};
        if (render_capture_png(r, golden, &d) != 0)
            fail_msg("writing the golden: %s", d.msg);
        printf("wrote %s: look at it before committing\n", golden);
    } else {
        int gw = 0, gh = 0, gc = 0;
        uint8_t *gold = stbi_load(golden, &gw, &gh, &gc, 4);
        if (!gold)
            fail_msg("cannot read %s (%s); regenerate with MORPHTABLE_UPDATE_GOLDEN=1", golden,
                     stbi_failure_reason());
        assert_int_equal(gw, GOLDEN_SIZE);
        assert_int_equal(gh, GOLDEN_SIZE);
        uint8_t *diff = malloc(npx * 3);
        diff_stats_t s = compare(px, gold, npx, 2, diff);
        printf("golden: %zu pixels beyond ±2 (%.3f%%), max %d, mean %.4f\n", s.over,
               100.0 * (double)s.over / (double)npx, s.max, s.mean);
        if (s.over * 200 > npx || s.max > 64) {
            char a[4300], b[4300];
            snprintf(a, sizeof a, "%s/spot_256.actual.png", out_dir());
            snprintf(b, sizeof b, "%s/spot_256.diff.png", out_dir());
            mt_diag_t d = {{0}};
            render_capture_png(r, a, &d);
            stbi_write_png(b, GOLDEN_SIZE, GOLDEN_SIZE, 3, diff, GOLDEN_SIZE * 3);
            fail_msg("image differs from %s: %zu pixels beyond ±2, max %d; wrote %s and %s",
                     golden, s.over, s.max, a, b);
        }
        free(diff);
        stbi_image_free(gold);
    }
    assert_no_validation_messages(r);
    free(px);
    render_destroy(&r);
    free_mesh(&m);
}

/* (3) Moving the vertices changes the image; and positions rotated on the
 * CPU render like the rest pose under the same rotation as a model matrix,
 * which holds only if the normals are recomputed from the new positions. */
static void test_render_update_positions(void **state)
{
    (void)state;
    test_mesh_t m;
    load_spot(&m);
    render_t *r = make(192, 192, 4, NULL);
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    render_view_t view;
    render_view_default(&view, m.bmin, m.bmax, 192, 192);
    assert_int_equal(render_frame(r, &view), 0);
    uint8_t *rest = capture(r);

    /* Translate by a tenth of the size: many pixels change. */
    size_t n3 = (size_t)m.nv * 3;
    float *moved = malloc(n3 * sizeof(float));
    for (uint32_t v = 0; v < m.nv; v++) {
        moved[3 * v] = m.pos[3 * v] + 0.15f;
        moved[3 * v + 1] = m.pos[3 * v + 1];
        moved[3 * v + 2] = m.pos[3 * v + 2];
    }
    assert_int_equal(render_update_positions(r, moved), 0);
    /* Both frames in flight must pick the new data up. */
    for (int i = 0; i < 3; i++)
        assert_int_equal(render_frame(r, &view), 0);
    uint8_t *shifted = capture(r);
    diff_stats_t s = compare(shifted, rest, 192 * 192, 8, NULL);
    printf("translated: %zu pixels changed\n", s.over);
    assert_true(s.over > 192 * 192 / 50);

    /* Rotate by 40° about y around the bbox centre, on the CPU ... */
    vec3_t c = v3(0.5f * (m.bmin[0] + m.bmax[0]), 0.5f * (m.bmin[1] + m.bmax[1]),
                  0.5f * (m.bmin[2] + m.bmax[2]));
    mat4_t rot = m4_mul(m4_translate(c),
                        m4_mul(m4_rotate(v3(0, 1, 0), 0.7f), m4_translate(v3_scale(c, -1.0f))));
    for (uint32_t v = 0; v < m.nv; v++) {
        vec3_t p = m4_transform_point(rot, v3(m.pos[3 * v], m.pos[3 * v + 1], m.pos[3 * v + 2]));
        moved[3 * v] = p.x, moved[3 * v + 1] = p.y, moved[3 * v + 2] = p.z;
    }
    assert_int_equal(render_update_positions(r, moved), 0);
    assert_int_equal(render_frame(r, &view), 0);
    uint8_t *cpu = capture(r);
    /* ... and as a model matrix on the rest positions. */
    assert_int_equal(render_update_positions(r, m.pos), 0);
    render_view_t view2 = view;
    view2.model = rot;
    assert_int_equal(render_frame(r, &view2), 0);
    uint8_t *gpu = capture(r);
    s = compare(cpu, gpu, 192 * 192, 3, NULL);
    printf("cpu vs model-matrix rotation: %zu pixels beyond ±3, max %d\n", s.over, s.max);
    assert_true(s.over * 500 < 192 * 192); /* < 0.2% (edge samples only) */
    diff_stats_t moved_vs_rest = compare(cpu, rest, 192 * 192, 8, NULL);
    assert_true(moved_vs_rest.over > 192 * 192 / 50);

    assert_no_validation_messages(r);
    free(rest), free(shifted), free(cpu), free(gpu), free(moved);
    render_destroy(&r);
    free_mesh(&m);
}

/* (4) A device name that matches nothing: MT_ERR_NODEVICE, nothing created,
 * and a message that lists what exists. */
static void test_render_unknown_device(void **state)
{
    (void)state;
    render_desc_t desc = {.headless = true, .device = "no-such-gpu-xyz"};
    render_t *r = (render_t *)&desc; /* must be overwritten with NULL */
    mt_diag_t d = {{0}};
    assert_int_equal(render_create(&desc, &r, &d), MT_ERR_NODEVICE);
    assert_null(r);
    printf("message: %s\n", d.msg);
    assert_non_null(strstr(d.msg, "no-such-gpu-xyz"));
    assert_non_null(strstr(d.msg, "available: 0: "));

    /* An index past the end is the same error. */
    desc.device = "99";
    assert_int_equal(render_create(&desc, &r, &d), MT_ERR_NODEVICE);
    assert_null(r);

    /* The environment variable is honoured when the descriptor says nothing. */
    desc.device = NULL;
    setenv("MORPHTABLE_DEVICE", "still-no-such-gpu", 1);
    assert_int_equal(render_create(&desc, &r, &d), MT_ERR_NODEVICE);
    assert_non_null(strstr(d.msg, "MORPHTABLE_DEVICE"));
    unsetenv("MORPHTABLE_DEVICE");
}

/* Caller mistakes get an error code, never a crash. */
static void test_render_misuse(void **state)
{
    (void)state;
    render_t *r = NULL;
    mt_diag_t d = {{0}};
    render_desc_t windowed = {.headless = false, .window = NULL};
    assert_int_equal(render_create(&windowed, &r, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "window"));
    assert_int_equal(render_create(NULL, NULL, &d), MT_ERR_INVALID);

    r = make(64, 64, 1, NULL);
    assert_int_equal(render_samples(r), 1);
    uint8_t px[64 * 64 * 4];
    assert_int_equal(render_capture_rgba(r, px, 0, &d), MT_ERR_USAGE); /* no frame yet */
    assert_int_equal(render_capture_rgba(r, px, 16, &d), MT_ERR_INVALID);
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t bad[3] = {0, 1, 3};
    const uint32_t good[3] = {0, 1, 2};
    assert_int_equal(render_update_positions(r, pos), MT_ERR_USAGE); /* no mesh */
    assert_int_equal(render_set_colors(r, NULL), MT_ERR_USAGE);
    assert_int_equal(render_set_mesh(r, pos, bad, 3, 1), MT_ERR_INVALID);
    assert_int_equal(render_set_mesh(r, NULL, good, 3, 1), MT_ERR_INVALID);
    assert_int_equal(render_set_mesh(r, pos, good, 3, 1), 0);
    assert_int_equal(render_frame(r, NULL), MT_ERR_INVALID);
    assert_int_equal(render_resize(r, 0, 10), MT_ERR_RANGE);
    assert_int_equal(render_resize(r, 1u << 30, 10), MT_ERR_RANGE);

    /* Non-MSAA path draws too. */
    render_view_t view;
    const float bmin[3] = {0, 0, 0}, bmax[3] = {1, 1, 0};
    render_view_frame_bbox(&view, bmin, bmax, 64, 64, 0.0f, 0.0f, 0.0f);
    assert_int_equal(render_frame(r, &view), 0);
    assert_int_equal(render_capture_rgba(r, px, 0, &d), 0);
    uint32_t box[4];
    assert_true(count_foreground(px, 64, 64, box) > 64 * 64 / 10);

    /* A capture into a folder that does not exist fails cleanly. */
    assert_int_equal(render_capture_png(r, "/nonexistent-dir/x.png", &d), MT_ERR_IO);
    assert_non_null(strstr(d.msg, "/nonexistent-dir/x.png"));
    assert_no_validation_messages(r);
    render_destroy(&r);

    /* An absurd MSAA wish is clamped to what the device has. */
    r = make(32, 32, 1000, NULL);
    uint32_t s = render_samples(r);
    assert_true(s >= 1 && s <= 64 && (s & (s - 1)) == 0);
    render_destroy(&r);
}

/* The windowed path: a swapchain comes up, frames present, a resize is
 * followed. Needs a display (xvfb-run -a meson test ...). */
static void test_render_window(void **state)
{
    (void)state;
#ifndef MT_HAVE_GLFW
    fprintf(stderr, "SKIP: built without GLFW\n");
    skip();
#else
    if (!getenv("DISPLAY") && !getenv("WAYLAND_DISPLAY")) {
        fprintf(stderr, "SKIP: no DISPLAY (run under xvfb-run -a)\n");
        skip();
    }
    if (!glfwInit()) {
        fprintf(stderr, "SKIP: glfwInit failed\n");
        skip();
    }
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    GLFWwindow *win = glfwCreateWindow(320, 240, "morphtable test", NULL, NULL);
    assert_non_null(win);
    test_mesh_t m;
    load_spot(&m);
    render_desc_t desc = {.window = win, .enable_validation = true};
    render_t *r = NULL;
    mt_diag_t d = {{0}};
    int err = render_create(&desc, &r, &d);
    if (err)
        fail_msg("render_create (windowed): %s", d.msg);
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    uint32_t w, h;
    render_size(r, &w, &h);
    printf("window: %s, swapchain %ux%u\n", render_device_name(r), w, h);
    assert_int_equal(w, 320);
    assert_int_equal(h, 240);
    /* The overlay goes through the swapchain's framebuffers too. */
    const uint8_t ov_alpha[4] = {255, 0, 0, 255};
    assert_int_equal(render_set_overlay_atlas(r, ov_alpha, 2, 2, &d), 0);
    const render_overlay_vertex_t ov[6] = {
        {10, 10, -1, -1, {255, 255, 0, 200}}, {90, 10, -1, -1, {255, 255, 0, 200}},
        {90, 50, -1, -1, {255, 255, 0, 200}}, {10, 60, 0, 0, {255, 255, 255, 255}},
        {90, 60, 1, 0, {255, 255, 255, 255}}, {90, 100, 1, 1, {255, 255, 255, 255}},
    };
    assert_int_equal(render_set_overlay(r, ov, 6), 0);
    render_view_t view;
    for (int i = 0; i < 10; i++) {
        glfwPollEvents();
        render_view_default(&view, m.bmin, m.bmax, w, h);
        assert_int_equal(render_frame(r, &view), 0);
    }
    glfwSetWindowSize(win, 400, 300);
    for (int i = 0; i < 50; i++) {
        glfwPollEvents();
        int fw, fh;
        glfwGetFramebufferSize(win, &fw, &fh);
        if (i == 0)
            assert_int_equal(render_resize(r, (uint32_t)fw, (uint32_t)fh), 0);
        render_size(r, &w, &h);
        render_view_default(&view, m.bmin, m.bmax, w, h);
        assert_int_equal(render_frame(r, &view), 0);
        struct timespec ts = {0, 5 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    render_size(r, &w, &h);
    printf("after resize: swapchain %ux%u, %llu frames\n", w, h,
           (unsigned long long)render_frame_count(r));
    assert_int_equal(w, 400);
    assert_int_equal(h, 300);

    /* A second resize without render_resize: the frame loop must notice on
     * its own (VK_ERROR_OUT_OF_DATE_KHR / VK_SUBOPTIMAL_KHR or the surface's
     * new current extent) and rebuild the swapchain. */
    glfwSetWindowSize(win, 480, 360);
    for (int i = 0; i < 50 && (w != 480 || h != 360); i++) {
        glfwPollEvents();
        render_view_default(&view, m.bmin, m.bmax, w, h);
        assert_int_equal(render_frame(r, &view), 0);
        render_size(r, &w, &h);
        struct timespec ts = {0, 5 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    printf("after unannounced resize: swapchain %ux%u\n", w, h);
    assert_int_equal(w, 480);
    assert_int_equal(h, 360);
    uint8_t *px = malloc((size_t)w * h * 4);
    assert_int_equal(render_capture_rgba(r, px, 0, &d), MT_ERR_USAGE); /* headless only */
    free(px);
    assert_no_validation_messages(r);
    render_destroy(&r);
    glfwDestroyWindow(win);
    glfwTerminate();
    free_mesh(&m);
#endif
}

/* Not a pass/fail check: time per headless frame at 1280×800 for Spot,
 * without validation (what the app sees), printed for the report. */
static void test_render_frame_time(void **state)
{
    (void)state;
    test_mesh_t m;
    load_spot(&m);
    render_desc_t desc = {.width = 1280, .height = 800, .headless = true};
    render_t *r = NULL;
    mt_diag_t d = {{0}};
    if (render_create(&desc, &r, &d) != 0)
        fail_msg("render_create: %s", d.msg);
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    render_view_t view;
    render_view_default(&view, m.bmin, m.bmax, 1280, 800);
    uint8_t *px = malloc(1280 * 800 * 4);
    for (int i = 0; i < 3; i++) /* warm-up: shader compilation in lavapipe */
        assert_int_equal(render_frame(r, &view), 0);
    assert_int_equal(render_capture_rgba(r, px, 0, &d), 0);
    enum { N = 40 };
    struct timespec t0, t1, t2;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int i = 0; i < N; i++) {
        /* The per-frame path as the app drives it: new positions, normals, frame. */
        assert_int_equal(render_update_positions(r, m.pos), 0);
        assert_int_equal(render_frame(r, &view), 0);
    }
    assert_int_equal(render_capture_rgba(r, px, 0, &d), 0); /* waits for the last frame */
    clock_gettime(CLOCK_MONOTONIC, &t1);
    assert_int_equal(render_capture_rgba(r, px, 0, &d), 0);
    clock_gettime(CLOCK_MONOTONIC, &t2);
    double total = (double)(t1.tv_sec - t0.tv_sec) * 1e3 + (double)(t1.tv_nsec - t0.tv_nsec) / 1e6;
    double cap = (double)(t2.tv_sec - t1.tv_sec) * 1e3 + (double)(t2.tv_nsec - t1.tv_nsec) / 1e6;
    printf("frame time 1280x800, %u samples, %u vertices on %s: %.2f ms/frame (capture %.2f "
           "ms)\n",
           render_samples(r), m.nv, render_device_name(r), (total - cap) / N, cap);
    free(px);
    render_destroy(&r);
    free_mesh(&m);
}

/* ---- the 2D overlay ------------------------------------------------------------ */

static double srgb_to_lin(double c)
{
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static double lin_to_srgb(double l)
{
    return l <= 0.0031308 ? l * 12.92 : 1.055 * pow(l, 1.0 / 2.4) - 0.055;
}

/* Two triangles covering [x0,x1)×[y0,y1) in pixels; u < 0 makes them solid. */
static render_overlay_vertex_t *overlay_quad(render_overlay_vertex_t *v, float x0, float y0,
                                             float x1, float y1, float u0, float v0, float u1,
                                             float v1, const uint8_t rgba[4])
{
    const float c[6][4] = {{x0, y0, u0, v0}, {x1, y0, u1, v0}, {x1, y1, u1, v1},
                           {x0, y0, u0, v0}, {x1, y1, u1, v1}, {x0, y1, u0, v1}};
    for (int i = 0; i < 6; i++) {
        v[i] = (render_overlay_vertex_t){c[i][0], c[i][1], c[i][2], c[i][3],
                                         {rgba[0], rgba[1], rgba[2], rgba[3]}};
    }
    return v + 6;
}

static render_overlay_vertex_t *solid_quad(render_overlay_vertex_t *v, float x0, float y0,
                                           float x1, float y1, const uint8_t rgba[4])
{
    return overlay_quad(v, x0, y0, x1, y1, -1.0f, -1.0f, -1.0f, -1.0f, rgba);
}

/* A view with no mesh in it: only the clear colour (sRGB) shows. */
static render_view_t plain_view(uint32_t w, uint32_t h, float r, float g, float b)
{
    render_view_t view;
    const float bmin[3] = {0, 0, 0}, bmax[3] = {1, 1, 1};
    render_view_frame_bbox(&view, bmin, bmax, w, h, 0.0f, 0.0f, 0.0f);
    view.clear_rgb[0] = r, view.clear_rgb[1] = g, view.clear_rgb[2] = b;
    return view;
}

/* The byte a clear colour (sRGB float) ends up as. */
static void clear_bytes(const render_view_t *v, int out[3])
{
    for (int c = 0; c < 3; c++)
        out[c] = (int)lround(255.0 * v->clear_rgb[c]);
}

/* Every pixel in [x0,x1)×[y0,y1) is `in` (±tol); with `out` non-NULL every
 * other pixel is `out` (±tol). Fails naming the first wrong pixel. */
static void check_rect(const uint8_t *px, uint32_t w, uint32_t h, uint32_t x0, uint32_t y0,
                       uint32_t x1, uint32_t y1, const int in[3], const int *out, int tol,
                       const char *what)
{
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            bool inside = x >= x0 && x < x1 && y >= y0 && y < y1;
            const int *want = inside ? in : out;
            if (!want)
                continue;
            const uint8_t *p = px + 4 * ((size_t)y * w + x);
            for (int c = 0; c < 3; c++)
                if (abs((int)p[c] - want[c]) > tol)
                    fail_msg("%s: pixel (%u,%u) %s the rect [%u,%u)x[%u,%u) is %u,%u,%u, "
                             "expected %d,%d,%d (±%d)",
                             what, x, y, inside ? "inside" : "outside", x0, x1, y0, y1, p[0],
                             p[1], p[2], want[0], want[1], want[2], tol);
        }
}

/* Every pixel of the rects (x0, y0, x1, y1; a later one wins) has its
 * colour (±1), every other pixel is `bg`. */
static void check_rects(const uint8_t *px, uint32_t w, uint32_t h, int n,
                        const uint32_t rects[][4], const int cols[][3], const int bg[3],
                        const char *what)
{
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            const int *want = bg;
            for (int i = 0; i < n; i++)
                if (x >= rects[i][0] && x < rects[i][2] && y >= rects[i][1] && y < rects[i][3])
                    want = cols[i];
            const uint8_t *p = px + 4 * ((size_t)y * w + x);
            for (int c = 0; c < 3; c++)
                if (abs((int)p[c] - want[c]) > 1)
                    fail_msg("%s (%ux%u): pixel (%u,%u) is %u,%u,%u, expected %d,%d,%d (±1)",
                             what, w, h, x, y, p[0], p[1], p[2], want[0], want[1], want[2]);
        }
}

/* Renders two frames (both slots in flight must show the same overlay) and
 * checks each capture. */
static void frame_check_rect(render_t *r, const render_view_t *view, uint32_t x0, uint32_t y0,
                             uint32_t x1, uint32_t y1, const int in[3], const int *out,
                             const char *what)
{
    uint32_t w, h;
    render_size(r, &w, &h);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(render_frame(r, view), 0);
        uint8_t *px = capture(r);
        check_rect(px, w, h, x0, y0, x1, y1, in, out, 1, what);
        free(px);
    }
}

/* An opaque solid quad with pixel-aligned edges shows its exact sRGB colour
 * inside and leaves every other pixel at the background, with and without
 * MSAA; count 0 clears it again. */
static void test_render_overlay_solid(void **state)
{
    (void)state;
    const uint32_t sample_counts[2] = {1, 4};
    for (int k = 0; k < 2; k++) {
        render_t *r = make(128, 96, sample_counts[k], NULL);
        printf("overlay solid: %u samples\n", render_samples(r));
        render_view_t view = plain_view(128, 96, 0.2f, 0.3f, 0.4f);
        int bg[3];
        clear_bytes(&view, bg);
        assert_int_equal(render_frame(r, &view), 0);
        uint8_t *px = capture(r);
        check_rect(px, 128, 96, 0, 0, 128, 96, bg, NULL, 1, "background");
        free(px);

        const uint8_t col[4] = {200, 40, 90, 255};
        const int want[3] = {200, 40, 90};
        render_overlay_vertex_t v[6];
        solid_quad(v, 16, 16, 80, 64, col);
        assert_int_equal(render_set_overlay(r, v, 6), 0);
        memset(v, 0, sizeof v); /* copied: the caller may reuse its array */
        frame_check_rect(r, &view, 16, 16, 80, 64, want, bg, "solid quad");

        assert_int_equal(render_set_overlay(r, NULL, 0), 0);
        frame_check_rect(r, &view, 0, 0, 128, 96, bg, NULL, "cleared overlay");
        assert_no_validation_messages(r);
        render_destroy(&r);
    }
}

/* Straight alpha blended in linear light: the pixel is the sRGB encoding of
 * a*lin(fg) + (1-a)*lin(bg), which differs widely from a blend of the
 * encoded bytes. */
static void test_render_overlay_alpha_blend(void **state)
{
    (void)state;
    render_t *r = make(64, 64, 4, NULL);
    render_view_t view = plain_view(64, 64, 0.1f, 0.6f, 0.9f);
    const uint8_t fg[2][4] = {{250, 20, 128, 128}, {255, 255, 20, 64}};
    render_overlay_vertex_t v[12], *e = v;
    e = solid_quad(e, 8, 8, 28, 56, fg[0]);
    e = solid_quad(e, 36, 8, 56, 56, fg[1]);
    assert_int_equal(render_set_overlay(r, v, (uint32_t)(e - v)), 0);
    assert_int_equal(render_frame(r, &view), 0);
    uint8_t *px = capture(r);
    const uint8_t *bgp = px; /* (0,0): background, as the GPU blends with it */
    int bg[3];
    clear_bytes(&view, bg);
    for (int c = 0; c < 3; c++)
        assert_true(abs(bgp[c] - bg[c]) <= 1);

    for (int q = 0; q < 2; q++) {
        double a = fg[q][3] / 255.0;
        int want[3], naive_off = 0;
        for (int c = 0; c < 3; c++) {
            double lin =
                a * srgb_to_lin(fg[q][c] / 255.0) + (1.0 - a) * srgb_to_lin(bgp[c] / 255.0);
            want[c] = (int)lround(255.0 * lin_to_srgb(lin));
            int naive = (int)lround(a * fg[q][c] + (1.0 - a) * bgp[c]);
            naive_off = abs(naive - want[c]) > naive_off ? abs(naive - want[c]) : naive_off;
        }
        printf("alpha %u: expected %d,%d,%d (a blend of sRGB bytes is up to %d off)\n", fg[q][3],
               want[0], want[1], want[2], naive_off);
        assert_true(naive_off > 10); /* the test tells the two blends apart */
        uint32_t x0 = q ? 36 : 8;
        check_rect(px, 64, 64, x0, 8, x0 + 20, 56, want, NULL, 2, "alpha quad");
    }
    /* Outside both quads the background is untouched. */
    check_rect(px, 64, 64, 28, 0, 36, 64, bg, NULL, 1, "between the quads");
    check_rect(px, 64, 64, 0, 56, 64, 64, bg, NULL, 1, "below the quads");
    free(px);
    assert_no_validation_messages(r);
    render_destroy(&r);
}

/* Textured vertices: coverage 1 without an atlas, the atlas' red channel
 * once one is set (rows top to bottom, replaced by a second call), and
 * solid vertices ignore it. Bad atlases are rejected and change nothing. */
static void test_render_overlay_atlas(void **state)
{
    (void)state;
    render_t *r = make(128, 64, 4, NULL);
    render_view_t view = plain_view(128, 64, 0.05f, 0.05f, 0.05f);
    int bg[3];
    clear_bytes(&view, bg);
    const uint8_t white[4] = {255, 255, 255, 255};
    const int w3[3] = {255, 255, 255};
    /* 96×48 pixels over an 8×4 atlas: 12×12 pixels a texel. */
    render_overlay_vertex_t v[12];
    overlay_quad(v, 16, 8, 112, 56, 0.0f, 0.0f, 1.0f, 1.0f, white);
    assert_int_equal(render_set_overlay(r, v, 6), 0);
    frame_check_rect(r, &view, 16, 8, 112, 56, w3, bg, "textured quad without an atlas");

    /* Top-left quadrant (x < 4, y < 2) covered. Linear filtering blends
     * between texel centres, so coverage is 1 left of x = 16 + 3.5*12 = 58
     * and above y = 8 + 1.5*12 = 26, and 0 right of 70 or below 38. */
    uint8_t atlas[4][8], inverse[4][8];
    for (int y = 0; y < 4; y++)
        for (int x = 0; x < 8; x++) {
            atlas[y][x] = (x < 4 && y < 2) ? 255 : 0;
            inverse[y][x] = (uint8_t)(255 - atlas[y][x]);
        }
    mt_diag_t d = {{0}};
    assert_int_equal(render_set_overlay_atlas(r, &atlas[0][0], 8, 4, &d), 0);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(render_frame(r, &view), 0);
        uint8_t *px = capture(r);
        check_rect(px, 128, 64, 16, 8, 56, 24, w3, NULL, 1, "covered quadrant");
        check_rect(px, 128, 64, 72, 8, 112, 56, bg, NULL, 1, "uncovered right half");
        check_rect(px, 128, 64, 16, 40, 112, 56, bg, NULL, 1, "uncovered bottom half");
        check_rect(px, 128, 64, 16, 8, 112, 56, NULL, bg, 1, "outside the quad");
        free(px);
    }

    /* A second atlas replaces the first. */
    assert_int_equal(render_set_overlay_atlas(r, &inverse[0][0], 8, 4, &d), 0);
    assert_int_equal(render_frame(r, &view), 0);
    uint8_t *px = capture(r);
    check_rect(px, 128, 64, 16, 8, 56, 24, bg, NULL, 1, "inverse: quadrant");
    check_rect(px, 128, 64, 72, 8, 112, 56, w3, NULL, 1, "inverse: right half");
    check_rect(px, 128, 64, 16, 40, 112, 56, w3, NULL, 1, "inverse: bottom half");
    free(px);

    /* Rejected atlases keep the current one. */
    assert_int_equal(render_set_overlay_atlas(r, NULL, 8, 4, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "NULL"));
    assert_int_equal(render_set_overlay_atlas(r, &atlas[0][0], 0, 4, &d), MT_ERR_INVALID);
    assert_int_equal(render_set_overlay_atlas(r, &atlas[0][0], 8, 0, &d), MT_ERR_INVALID);
    assert_int_equal(render_set_overlay_atlas(r, &atlas[0][0], 1u << 30, 1, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "maxImageDimension2D"));
    assert_int_equal(render_set_overlay_atlas(NULL, &atlas[0][0], 8, 4, &d), MT_ERR_INVALID);

    /* Solid vertices (u < 0) are not masked by the atlas; the textured quad
     * still shows the inverse. */
    solid_quad(v + 6, 0, 0, 8, 8, white);
    assert_int_equal(render_set_overlay(r, v, 12), 0);
    assert_int_equal(render_frame(r, &view), 0);
    px = capture(r);
    check_rect(px, 128, 64, 0, 0, 8, 8, w3, NULL, 1, "solid quad with an atlas");
    check_rect(px, 128, 64, 16, 8, 56, 24, bg, NULL, 1, "inverse kept: quadrant");
    check_rect(px, 128, 64, 72, 8, 112, 56, w3, NULL, 1, "inverse kept: right half");
    free(px);
    assert_no_validation_messages(r);
    render_destroy(&r);
}

/* The overlay covers the mesh (no depth test) and later triangles cover
 * earlier ones; elsewhere the mesh image is untouched. */
static void test_render_overlay_over_mesh(void **state)
{
    (void)state;
    test_mesh_t m;
    load_spot(&m);
    render_t *r = make(192, 192, 4, NULL);
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    render_view_t view;
    render_default(r, &m, &view);
    uint8_t *mesh = capture(r);
    uint32_t box[4];
    assert_true(count_foreground(mesh, 192, 192, box) > 192 * 192 / 10);
    uint32_t cx = (box[0] + box[2]) / 2, cy = (box[1] + box[3]) / 2;
    /* The 40×40 square around the centre is mostly mesh, not background. */
    int bg[3];
    clear_bytes(&view, bg);
    size_t mesh_px = 0;
    for (uint32_t y = cy - 20; y < cy + 20; y++)
        for (uint32_t x = cx - 20; x < cx + 20; x++) {
            const uint8_t *p = mesh + 4 * ((size_t)y * 192 + x);
            mesh_px += abs(p[0] - bg[0]) + abs(p[1] - bg[1]) + abs(p[2] - bg[2]) > 6;
        }
    printf("overlay over mesh: centre (%u,%u), %zu of 1600 pixels under the quad are mesh\n", cx,
           cy, mesh_px);
    assert_true(mesh_px > 1600 * 9 / 10);

    const uint8_t red[4] = {230, 30, 30, 255}, green[4] = {30, 200, 60, 255};
    const int red3[3] = {230, 30, 30}, green3[3] = {30, 200, 60};
    render_overlay_vertex_t v[12], *e = v;
    e = solid_quad(e, (float)cx - 20, (float)cy - 20, (float)cx + 20, (float)cy + 20, red);
    e = solid_quad(e, (float)cx - 8, (float)cy - 8, (float)cx + 8, (float)cy + 8, green);
    assert_int_equal(render_set_overlay(r, v, (uint32_t)(e - v)), 0);
    assert_int_equal(render_frame(r, &view), 0);
    uint8_t *px = capture(r);
    check_rect(px, 192, 192, cx - 8, cy - 8, cx + 8, cy + 8, green3, NULL, 1, "inner quad");
    check_rect(px, 192, 192, cx - 20, cy - 20, cx + 20, cy - 8, red3, NULL, 1, "outer quad top");
    check_rect(px, 192, 192, cx - 20, cy + 8, cx + 20, cy + 20, red3, NULL, 1,
               "outer quad bottom");
    check_rect(px, 192, 192, cx - 20, cy - 8, cx - 8, cy + 8, red3, NULL, 1, "outer quad left");
    check_rect(px, 192, 192, cx + 8, cy - 8, cx + 20, cy + 8, red3, NULL, 1, "outer quad right");
    /* Outside the 40×40 square, the same image as without the overlay. */
    for (uint32_t y = 0; y < 192; y++)
        for (uint32_t x = 0; x < 192; x++) {
            if (x >= cx - 20 && x < cx + 20 && y >= cy - 20 && y < cy + 20)
                continue;
            size_t i = 4 * ((size_t)y * 192 + x);
            if (memcmp(px + i, mesh + i, 3) != 0)
                fail_msg("pixel (%u,%u) outside the overlay changed", x, y);
        }
    free(px);
    free(mesh);
    assert_no_validation_messages(r);
    render_destroy(&r);
    free_mesh(&m);
}

/* Caller mistakes: the exact error code, and the overlay is cleared (nothing
 * drawn) rather than left stale. The full RENDER_OVERLAY_MAX_VERTICES fits. */
static void test_render_overlay_errors(void **state)
{
    (void)state;
    render_t *r = make(64, 64, 1, NULL);
    render_view_t view = plain_view(64, 64, 0.3f, 0.3f, 0.3f);
    int bg[3];
    clear_bytes(&view, bg);
    const uint8_t col[4] = {10, 220, 120, 255};
    const int col3[3] = {10, 220, 120};
    render_overlay_vertex_t v[6];
    solid_quad(v, 16, 16, 48, 48, col);

    struct {
        const render_overlay_vertex_t *v;
        uint32_t count;
        int err;
    } bad[] = {
        {v, 4, MT_ERR_INVALID},    /* not whole triangles */
        {v, 5, MT_ERR_INVALID},
        {NULL, 3, MT_ERR_INVALID}, /* NULL with count > 0 */
        {v, RENDER_OVERLAY_MAX_VERTICES + 3, MT_ERR_LIMIT}, /* rejected before reading v */
        {v, UINT32_MAX, MT_ERR_LIMIT},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(render_set_overlay(r, v, 6), 0);
        frame_check_rect(r, &view, 16, 16, 48, 48, col3, bg, "valid overlay");
        assert_int_equal(render_set_overlay(r, bad[i].v, bad[i].count), bad[i].err);
        frame_check_rect(r, &view, 0, 0, 64, 64, bg, NULL, "after a rejected overlay");
    }
    assert_int_equal(render_set_overlay(NULL, v, 6), MT_ERR_INVALID);

    /* Exactly the maximum: degenerate triangles and the quad at the very end,
     * so the whole buffer must be copied and drawn. */
    render_overlay_vertex_t *big = calloc(RENDER_OVERLAY_MAX_VERTICES, sizeof *big);
    assert_non_null(big);
    solid_quad(big + RENDER_OVERLAY_MAX_VERTICES - 6, 16, 16, 48, 48, col);
    assert_int_equal(render_set_overlay(r, big, RENDER_OVERLAY_MAX_VERTICES), 0);
    free(big);
    frame_check_rect(r, &view, 16, 16, 48, 48, col3, bg, "RENDER_OVERLAY_MAX_VERTICES");

    /* count 0 clears (v is not read). */
    assert_int_equal(render_set_overlay(r, v, 0), 0);
    frame_check_rect(r, &view, 0, 0, 64, 64, bg, NULL, "count 0");
    assert_no_validation_messages(r);
    render_destroy(&r);
}

/* Positions are pixels of the current size: after render_resize the same
 * overlay lands on the same pixels (the target size is not baked in). */
static void test_render_overlay_resize(void **state)
{
    (void)state;
    render_t *r = make(128, 96, 4, NULL);
    render_view_t view = plain_view(128, 96, 0.15f, 0.1f, 0.2f);
    int bg[3];
    clear_bytes(&view, bg);
    const uint8_t a[4] = {240, 200, 20, 255}, b[4] = {20, 120, 240, 255};
    const int cols[2][3] = {{240, 200, 20}, {20, 120, 240}};
    /* A near the top-left; B in the bottom-right corner of 128×96. */
    const uint32_t rects[2][4] = {{10, 10, 30, 30}, {104, 80, 128, 96}};
    render_overlay_vertex_t v[12], *e = v;
    e = solid_quad(e, 10, 10, 30, 30, a);
    e = solid_quad(e, 104, 80, 128, 96, b);
    assert_int_equal(render_set_overlay(r, v, 12), 0);
    assert_int_equal(render_frame(r, &view), 0);
    uint8_t *px = capture(r);
    check_rects(px, 128, 96, 2, rects, cols, bg, "before resize");
    free(px);

    /* Larger: both where they were. Smaller: A in place, B clipped away. */
    const uint32_t sizes[2][2] = {{200, 150}, {64, 48}};
    for (int k = 0; k < 2; k++) {
        uint32_t w = sizes[k][0], h = sizes[k][1];
        assert_int_equal(render_resize(r, w, h), 0);
        view = plain_view(w, h, 0.15f, 0.1f, 0.2f);
        for (int i = 0; i < 2; i++) {
            assert_int_equal(render_frame(r, &view), 0);
            px = capture(r);
            check_rects(px, w, h, w > 128 ? 2 : 1, rects, cols, bg, "after render_resize");
            free(px);
        }
    }
    assert_no_validation_messages(r);
    render_destroy(&r);
}

static double ms_since(const struct timespec *t0)
{
    struct timespec t1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    return (double)(t1.tv_sec - t0->tv_sec) * 1e3 + (double)(t1.tv_nsec - t0->tv_nsec) / 1e6;
}

/* Not a pass/fail check: frame time at 1280×800 with Spot and no overlay,
 * with ~20,000 overlay vertices (glyph-sized textured quads over the upper
 * part of the screen, alpha blended) set once, and re-set every frame as a
 * UI would. Without validation; printed for the report. */
static void test_render_overlay_frame_time(void **state)
{
    (void)state;
    test_mesh_t m;
    load_spot(&m);
    render_desc_t desc = {.width = 1280, .height = 800, .headless = true};
    render_t *r = NULL;
    mt_diag_t d = {{0}};
    if (render_create(&desc, &r, &d) != 0)
        fail_msg("render_create: %s", d.msg);
    assert_int_equal(render_set_mesh(r, m.pos, m.faces, m.nv, m.nf), 0);
    render_view_t view;
    render_view_default(&view, m.bmin, m.bmax, 1280, 800);

    enum { ATLAS = 256, QUADS = 3334, N = 20, ROUNDS = 4 };
    uint8_t *atlas = malloc(ATLAS * ATLAS);
    for (int i = 0; i < ATLAS * ATLAS; i++)
        atlas[i] = (uint8_t)((i * 37 + (i / ATLAS) * 11) & 0xff);
    assert_int_equal(render_set_overlay_atlas(r, atlas, ATLAS, ATLAS, &d), 0);
    free(atlas);
    render_overlay_vertex_t *v = malloc(QUADS * 6 * sizeof *v), *e = v;
    const uint8_t col[4] = {235, 235, 225, 200};
    for (int q = 0; q < QUADS; q++) {
        float x = (float)(q % 106) * 12.0f, y = (float)(q / 106) * 16.0f;
        float u = (float)(q % 16) / 16.0f, t = (float)((q / 16) % 16) / 16.0f;
        e = overlay_quad(e, x, y, x + 10, y + 14, u, t, u + 1.0f / 16, t + 1.0f / 16, col);
    }
    uint32_t nvert = (uint32_t)(e - v);

    /* The modes interleaved over several rounds and the best round kept per
     * mode, so other load on the machine biases no mode in particular. */
    uint8_t *px = malloc(1280 * 800 * 4);
    double best[3] = {INFINITY, INFINITY, INFINITY};
    for (int round = 0; round < ROUNDS; round++)
        for (int mode = 0; mode < 3; mode++) {
            assert_int_equal(render_set_overlay(r, v, mode == 0 ? 0 : nvert), 0);
            for (int i = 0; i < 3; i++) /* warm-up (shader compilation in lavapipe) */
                assert_int_equal(render_frame(r, &view), 0);
            assert_int_equal(render_capture_rgba(r, px, 0, &d), 0);
            struct timespec t0;
            clock_gettime(CLOCK_MONOTONIC, &t0);
            for (int i = 0; i < N; i++) {
                assert_int_equal(render_update_positions(r, m.pos), 0);
                if (mode == 2)
                    assert_int_equal(render_set_overlay(r, v, nvert), 0);
                assert_int_equal(render_frame(r, &view), 0);
            }
            assert_int_equal(render_capture_rgba(r, px, 0, &d), 0); /* waits for the last */
            double total = ms_since(&t0);
            clock_gettime(CLOCK_MONOTONIC, &t0);
            assert_int_equal(render_capture_rgba(r, px, 0, &d), 0);
            double ms = (total - ms_since(&t0)) / N;
            best[mode] = ms < best[mode] ? ms : best[mode];
        }
    printf("overlay frame time 1280x800, %u samples, Spot on %s (best of %d rounds of %d "
           "frames): no overlay %.2f ms/frame, %u overlay vertices %.2f ms/frame, the same "
           "re-set every frame %.2f ms/frame\n",
           render_samples(r), render_device_name(r), ROUNDS, N, best[0], nvert, best[1],
           best[2]);
    free(px);
    free(v);
    render_destroy(&r);
    free_mesh(&m);
}


int main(void)
{
    /* Quiet loader chatter about ICDs for absent hardware, and keep
     * runtime files in a writable place. */
    if (!getenv("XDG_RUNTIME_DIR")) {
        static char dir[64];
        snprintf(dir, sizeof dir, "/tmp/morphtable-xdg-%ld", (long)getuid());
        mkdir(dir, 0700);
        setenv("XDG_RUNTIME_DIR", dir, 0);
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_render_validation_clean),
        cmocka_unit_test(test_render_golden_spot),
        cmocka_unit_test(test_render_update_positions),
        cmocka_unit_test(test_render_unknown_device),
        cmocka_unit_test(test_render_misuse),
        cmocka_unit_test(test_render_window),
        cmocka_unit_test(test_render_frame_time),
        cmocka_unit_test(test_render_overlay_solid),
        cmocka_unit_test(test_render_overlay_alpha_blend),
        cmocka_unit_test(test_render_overlay_atlas),
        cmocka_unit_test(test_render_overlay_over_mesh),
        cmocka_unit_test(test_render_overlay_errors),
        cmocka_unit_test(test_render_overlay_resize),
        cmocka_unit_test(test_render_overlay_frame_time),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
