/* Tests for src/ui: control names, bar layout and hit testing, slider, text metrics, draw list
 * limits, widget geometry. */
#include "helpers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <stb/stb_image_write.h>

#include "ui/ui.h"

/* ---- helpers ------------------------------------------------------------- */

static ui_draw_t *new_draw(uint32_t cap)
{
    ui_draw_t *d = calloc(1, sizeof *d);
    assert_non_null(d);
    assert_int_equal(ui_draw_init(d, cap), 0);
    return d;
}

static void free_draw(ui_draw_t *d)
{
    ui_draw_free(d);
    free(d);
}

/* Every vertex finite, whole triangles, uv either "solid" or inside the atlas. */
static void assert_sane(const ui_draw_t *d)
{
    assert_true(d->count % 3 == 0);
    assert_true(d->count <= d->cap);
    for (uint32_t i = 0; i < d->count; i++) {
        const render_overlay_vertex_t *v = &d->v[i];
        assert_true(isfinite(v->x) && isfinite(v->y) && isfinite(v->u) && isfinite(v->v));
        if (v->u >= 0.0f) {
            assert_true(v->u <= 1.0f && v->v >= 0.0f && v->v <= 1.0f);
        }
    }
}

static ui_controls_state_t all_enabled(void)
{
    ui_controls_state_t s = {.parts_k = 7};
    for (int c = 0; c < UI_CONTROL_COUNT; c++)
        s.enabled[c] = true;
    return s;
}

/* ---- names ----------------------------------------------------------------- */

static void test_ui_control_names_round_trip(void **state)
{
    (void)state;
    static const char *const expect[UI_CONTROL_COUNT] = {
        "animation", "volume", "parts", "plain",  "reset-parts", "reset",
        "pin",       "record", "play",  "export", "next-model"};
    for (int c = 0; c < UI_CONTROL_COUNT; c++) {
        assert_string_equal(ui_control_name((ui_control_t)c), expect[c]);
        assert_int_equal(ui_control_from_name(expect[c]), c);
    }
    assert_int_equal(ui_control_from_name("bogus"), -1);
    assert_int_equal(ui_control_from_name(""), -1);
    assert_int_equal(ui_control_from_name("Animation"), -1); /* names are exact, lower case */
    assert_int_equal(ui_control_from_name("next model"), -1);
    assert_int_equal(ui_control_from_name(NULL), -1);
    assert_string_equal(ui_control_name(UI_CONTROL_COUNT), "unknown");
}

/* ---- layout ---------------------------------------------------------------- */

static bool overlap(ui_rect_t a, ui_rect_t b)
{
    return a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;
}

static void check_layout(uint32_t width, uint32_t height, float min_h)
{
    ui_layout_t l;
    ui_layout_compute(&l, width, height);
    float W = (float)width, H = (float)height;
    assert_true(l.scale > 0.0f);
    assert_true(l.bar.y >= 0.0f && l.bar.y + l.bar.h <= H + 1e-3f && l.bar.w <= W + 1e-3f);
    for (int c = 0; c < UI_CONTROL_COUNT; c++) {
        ui_rect_t r = l.control[c];
        if (r.h < min_h)
            fail_msg("%ux%u: %s is %g px high, want >= %g", width, height,
                     ui_control_name((ui_control_t)c), (double)r.h, (double)min_h);
        assert_true(r.w >= min_h * 0.9f); /* a target, not a sliver */
        assert_true(r.x >= 0.0f && r.y >= 0.0f && r.x + r.w <= W && r.y + r.h <= H);
        /* Inside the panel drawn behind them. */
        assert_true(r.x >= l.bar.x && r.y >= l.bar.y && r.y + r.h <= l.bar.y + l.bar.h);
        for (int o = 0; o < c; o++)
            if (overlap(r, l.control[o]))
                fail_msg("%ux%u: %s overlaps %s", width, height, ui_control_name((ui_control_t)c),
                         ui_control_name((ui_control_t)o));
        assert_int_equal(ui_layout_hit(&l, r.x + 0.5f * r.w, r.y + 0.5f * r.h), c);
        assert_int_equal(ui_layout_hit(&l, r.x + 1.0f, r.y + 1.0f), c);
        assert_int_equal(ui_layout_hit(&l, r.x + r.w - 1.0f, r.y + r.h - 1.0f), c);
    }
    assert_int_equal(ui_layout_hit(&l, 0.5f * W, 0.5f * H), -1);
    assert_int_equal(ui_layout_hit(&l, 0.5f * W, l.bar.y - 1.0f), -1);
    assert_int_equal(ui_layout_hit(&l, -5.0f, H - 20.0f), -1);
    assert_int_equal(ui_layout_hit(&l, W + 5.0f, H - 20.0f), -1);
    assert_int_equal(ui_layout_hit(&l, NAN, H - 20.0f), -1);
    assert_int_equal(ui_layout_hit(NULL, 0.0f, 0.0f), -1);
}

static void test_ui_layout_1280x800(void **state)
{
    (void)state;
    check_layout(1280, 800, 56.0f);
    /* The table's native size holds all the controls in one row. */
    ui_layout_t l;
    ui_layout_compute(&l, 1280, 800);
    for (int c = 1; c < UI_CONTROL_COUNT; c++)
        assert_float_equal(l.control[c].y, l.control[0].y, 1e-3f);
    /* Left to right in the order of the enum. */
    for (int c = 1; c < UI_CONTROL_COUNT; c++)
        assert_true(l.control[c].x > l.control[c - 1].x);
}

static void test_ui_layout_other_sizes(void **state)
{
    (void)state;
    check_layout(1920, 1080, 56.0f * 1080.0f / 800.0f - 1.0f); /* scales with the height */
    check_layout(640, 480, 44.0f);                             /* small views stay tappable */
    check_layout(800, 1280, 56.0f);                            /* portrait: two rows */
    check_layout(1024, 768, 53.0f);
    /* Degenerate views give an empty layout, not garbage. */
    ui_layout_t l;
    ui_layout_compute(&l, 0, 0);
    assert_int_equal(ui_layout_hit(&l, 0.0f, 0.0f), -1);
}

static void test_ui_controls_hit_ignores_disabled(void **state)
{
    (void)state;
    ui_layout_t l;
    ui_layout_compute(&l, 1280, 800);
    ui_controls_state_t s = all_enabled();
    s.enabled[UI_CONTROL_EXPORT] = false;
    ui_rect_t e = l.control[UI_CONTROL_EXPORT], p = l.control[UI_CONTROL_PLAY];
    assert_int_equal(ui_controls_hit(&l, &s, e.x + 2.0f, e.y + 2.0f), -1);
    assert_int_equal(ui_controls_hit(&l, &s, p.x + 2.0f, p.y + 2.0f), UI_CONTROL_PLAY);
    assert_int_equal(ui_controls_hit(&l, NULL, e.x + 2.0f, e.y + 2.0f), UI_CONTROL_EXPORT);
}

/* ---- slider ---------------------------------------------------------------- */

static void check_slider(uint32_t width, uint32_t height)
{
    ui_layout_t l;
    ui_layout_compute(&l, width, height);
    ui_rect_t r = l.control[UI_CONTROL_PARTS];
    assert_int_equal(ui_parts_slider_value(&l, r.x), 5);
    assert_int_equal(ui_parts_slider_value(&l, r.x - 100.0f), 5);
    assert_int_equal(ui_parts_slider_value(&l, r.x + r.w - 1.0f), 9);
    assert_int_equal(ui_parts_slider_value(&l, r.x + r.w + 100.0f), 9);
    uint32_t prev = 5;
    bool seen[10] = {false};
    for (float x = r.x; x < r.x + r.w; x += 0.5f) {
        uint32_t k = ui_parts_slider_value(&l, x);
        assert_true(k >= prev && k >= 5 && k <= 9);
        seen[k] = true;
        prev = k;
    }
    for (int k = 5; k <= 9; k++)
        assert_true(seen[k]);
}

static void test_ui_slider_value(void **state)
{
    (void)state;
    check_slider(1280, 800);
    check_slider(640, 480);
    check_slider(1920, 1080);
    ui_layout_t l;
    ui_layout_compute(&l, 1280, 800);
    assert_int_equal(ui_parts_slider_value(&l, NAN), 7);
    assert_int_equal(ui_parts_slider_value(NULL, 10.0f), 7);
}

/* ---- text ------------------------------------------------------------------ */

static void test_ui_text_width(void **state)
{
    (void)state;
    float a = ui_text_width(20.0f, "a"), ab = ui_text_width(20.0f, "ab");
    assert_true(a > 0.0f);
    assert_true(ab > a);
    assert_true(ui_text_width(20.0f, "Animation") > ui_text_width(20.0f, "Animatio"));
    assert_true(ui_text_width(30.0f, "Animation") > ui_text_width(20.0f, "Animation"));
    /* Widths are sums of advances, linear in px. */
    assert_float_equal(ab, a + ui_text_width(20.0f, "b"), 1e-4f);
    assert_float_equal(ui_text_width(20.0f, "aaaa"), 4.0f * a, 1e-4f);
    assert_float_equal(ui_text_width(40.0f, "Reset"), 2.0f * ui_text_width(20.0f, "Reset"), 1e-4f);
    /* A sane size: DejaVu Sans averages a bit over half an em per letter. */
    float w = ui_text_width(20.0f, "Animation");
    assert_true(w > 9 * 20.0f * 0.4f && w < 9 * 20.0f * 0.8f);
    assert_float_equal(ui_text_width(20.0f, ""), 0.0f, 0.0f);
    assert_float_equal(ui_text_width(20.0f, NULL), 0.0f, 0.0f);
    assert_float_equal(ui_text_width(NAN, "x"), 0.0f, 0.0f);
    assert_float_equal(ui_text_width(-3.0f, "x"), 0.0f, 0.0f);
    /* Bytes outside the font are '?', one per code point; the ellipsis is baked. */
    assert_float_equal(ui_text_width(20.0f, "\x01"), ui_text_width(20.0f, "?"), 1e-5f);
    assert_float_equal(ui_text_width(20.0f, "\xC3\xA9"), ui_text_width(20.0f, "?"), 1e-5f);
    assert_float_equal(ui_text_width(20.0f, "\xFF\xFE"), ui_text_width(20.0f, "??"), 1e-5f);
    float ell = ui_text_width(20.0f, "\xE2\x80\xA6");
    assert_true(ell > 0.0f && fabsf(ell - ui_text_width(20.0f, "?")) > 1e-3f);
}

static void test_ui_text_draw_matches_width(void **state)
{
    (void)state;
    ui_draw_t *d = new_draw(0);
    float px = 23.0f;
    float adv = ui_text(d, 10.0f, 50.0f, px, "ab c", (ui_color_t){255, 255, 255, 255});
    assert_float_equal(adv, ui_text_width(px, "ab c"), 1e-4f);
    assert_int_equal(d->count, 3 * 6); /* the space has no quad */
    assert_sane(d);
    for (uint32_t i = 0; i < d->count; i++)
        assert_true(d->v[i].u >= 0.0f); /* text samples the atlas */
    /* The last glyph sits exactly where the pen is after the advances before it. */
    render_overlay_vertex_t last[6];
    memcpy(last, d->v + 12, sizeof last);
    ui_draw_clear(d);
    ui_text(d, 10.0f + ui_text_width(px, "ab "), 50.0f, px, "c", (ui_color_t){255, 255, 255, 255});
    assert_int_equal(d->count, 6);
    for (int i = 0; i < 6; i++) {
        assert_float_equal(d->v[i].x, last[i].x, 1e-3f);
        assert_float_equal(d->v[i].y, last[i].y, 1e-3f);
        assert_float_equal(d->v[i].u, last[i].u, 1e-6f);
    }
    /* Glyphs sit on the baseline: 'c' has no descender, so its quad ends near it. */
    float ymax = 0.0f, ymin = 1e9f;
    for (int i = 0; i < 6; i++) {
        ymax = fmaxf(ymax, d->v[i].y);
        ymin = fminf(ymin, d->v[i].y);
    }
    assert_true(ymax <= 50.0f + 2.0f && ymax >= 49.0f);
    assert_true(ymin < 50.0f - 0.4f * px);
    free_draw(d);
}

static void test_ui_font_atlas(void **state)
{
    (void)state;
    ui_font_atlas_t a = ui_font_atlas();
    assert_non_null(a.alpha);
    assert_true(a.width >= 64 && a.height >= 64);
    assert_true((a.height & (a.height - 1)) == 0);
    uint32_t lit = 0;
    for (uint32_t i = 0; i < a.width * a.height; i++)
        lit += a.alpha[i] > 128;
    assert_true(lit > 1000); /* ~95 glyphs at 32 px */
    /* Each glyph's quad has an empty border: filtering never bleeds a neighbour. */
    ui_draw_t *d = new_draw(0);
    ui_text(d, 0.0f, 40.0f, 32.0f, "@", (ui_color_t){255, 255, 255, 255});
    assert_int_equal(d->count, 6);
    uint32_t x0 = (uint32_t)lroundf(d->v[0].u * (float)a.width);
    uint32_t y0 = (uint32_t)lroundf(d->v[0].v * (float)a.height);
    uint32_t x1 = (uint32_t)lroundf(d->v[2].u * (float)a.width);
    for (uint32_t x = x0; x < x1; x++)
        assert_int_equal(a.alpha[y0 * a.width + x], 0);
    free_draw(d);
}

/* ---- draw list ------------------------------------------------------------- */

static void test_ui_draw_overflow_drops_whole_shapes(void **state)
{
    (void)state;
    ui_draw_t *d = new_draw(100);
    assert_int_equal(d->cap, 99); /* whole triangles only */
    ui_color_t c = {200, 100, 50, 255};
    ui_rect_fill(d, (ui_rect_t){0, 0, 10, 10}, c);
    assert_int_equal(d->count, 6);
    assert_false(d->overflow);
    uint32_t before = d->count;
    ui_disc(d, 50, 50, 400.0f, c); /* far more than 93 vertices: dropped whole */
    assert_int_equal(d->count, before);
    assert_true(d->overflow);
    /* Smaller shapes still go in after an overflow, and each stays whole. */
    for (int i = 0; i < 40; i++) {
        uint32_t n0 = d->count;
        ui_line(d, 0, 0, 10, (float)i, 2.0f, c);
        assert_true(d->count == n0 || d->count == n0 + 6);
        assert_true(d->count % 3 == 0);
    }
    assert_true(d->count > 90 && d->count <= 99);
    /* Text is one shape too. */
    uint32_t n0 = d->count;
    float w = ui_text(d, 0, 20, 20, "Export", c);
    assert_int_equal(d->count, n0);
    assert_float_equal(w, ui_text_width(20, "Export"), 1e-4f); /* still measured */
    assert_sane(d);
    ui_draw_clear(d);
    assert_int_equal(d->count, 0);
    assert_false(d->overflow);
    assert_int_equal(d->cap, 99);
    ui_disc(d, 50, 50, 10.0f, c);
    assert_true(d->count > 0 && !d->overflow);
    free_draw(d);

    ui_draw_t z;
    assert_int_equal(ui_draw_init(&z, 0), 0);
    assert_int_equal(z.cap, RENDER_OVERLAY_MAX_VERTICES);
    ui_draw_free(&z);
    assert_null(z.v);
    ui_draw_free(&z); /* twice is harmless */
    assert_int_equal(ui_draw_init(&z, 2), MT_ERR_INVALID);
    assert_int_equal(ui_draw_init(NULL, 10), MT_ERR_INVALID);
}

static void test_ui_shapes_round_and_finite(void **state)
{
    (void)state;
    ui_draw_t *d = new_draw(0);
    ui_color_t c = {255, 255, 255, 255};
    /* A big disc: its rim vertices lie on the circle, and the polygon is
     * close to it between them (sagitta < 0.25 px). */
    ui_disc(d, 300, 200, 150, c);
    uint32_t n = d->count / 3;
    assert_true(n >= 48);
    float step = 2.0f * 3.14159265f / (float)n;
    assert_true(150.0f * (1.0f - cosf(0.5f * step)) < 0.25f);
    for (uint32_t i = 0; i < d->count; i++) {
        float r = hypotf(d->v[i].x - 300.0f, d->v[i].y - 200.0f);
        assert_true(r < 1e-3f || fabsf(r - 150.0f) < 1e-2f);
    }
    ui_draw_clear(d);
    /* Every primitive, including degenerate and non-finite arguments. */
    ui_rect_fill(d, (ui_rect_t){1, 2, 30, 40}, c);
    ui_rect_fill(d, (ui_rect_t){1, 2, -30, 40}, c);
    ui_round_rect_fill(d, (ui_rect_t){10, 10, 100, 40}, 12, c);
    ui_round_rect_fill(d, (ui_rect_t){10, 10, 100, 40}, 500, c);
    ui_round_rect_outline(d, (ui_rect_t){10, 10, 100, 40}, 12, 2, c);
    ui_round_rect_outline(d, (ui_rect_t){10, 10, 100, 40}, 0, 2, c);
    ui_round_rect_outline(d, (ui_rect_t){10, 10, 100, 40}, 12, 50, c);
    ui_ring(d, 50, 50, 20, 25, c);
    ui_ring(d, 50, 50, 0, 25, c);
    ui_ring(d, 50, 50, 30, 25, c);
    ui_line(d, 0, 0, 100, 50, 3, c);
    ui_line(d, 5, 5, 5, 5, 3, c);
    ui_arrow(d, 0, 0, 100, 50, 3, 12, c);
    ui_arrow(d, 0, 0, 4, 2, 3, 12, c);
    ui_arrow(d, 0, 0, 0, 0, 3, 12, c);
    uint32_t good = d->count;
    ui_disc(d, NAN, 0, 10, c);
    ui_disc(d, 0, 0, INFINITY, c);
    ui_ring(d, 0, 0, 1, NAN, c);
    ui_line(d, 0, 0, INFINITY, 1, 2, c);
    ui_round_rect_fill(d, (ui_rect_t){NAN, 0, 10, 10}, 3, c);
    ui_text(d, NAN, 10, 20, "x", c);
    ui_handle_draw(d, NAN, 3, 20, false);
    assert_int_equal(d->count, good);
    assert_false(d->overflow);
    assert_sane(d);
    /* NULL lists are ignored. */
    ui_disc(NULL, 0, 0, 10, c);
    ui_text(NULL, 0, 0, 10, "x", c);
    free_draw(d);
}

/* ---- widget ---------------------------------------------------------------- */

/* The isotropic radius (view heights) arcball_classify measures for pixel (x, y). */
static float iso_radius(const arcball_t *w, float W, float H, float x, float y, float *dx,
                        float *dy)
{
    *dx = (x / W - w->cx) * w->desc.aspect;
    *dy = y / H - w->cy;
    return sqrtf(*dx * *dx + *dy * *dy);
}

/* The drawing has a ring of vertices exactly at radius r (view heights), all
 * around, and arcball_classify switches from `in` to `out` right there. */
static void check_border(const ui_draw_t *d, const arcball_t *w, float W, float H, float r,
                         arcball_zone_t in, arcball_zone_t out)
{
    float tol = 0.02f / H; /* 0.02 px */
    uint32_t found = 0;
    bool sector[36] = {false};
    for (uint32_t i = 0; i < d->count; i++) {
        float dx, dy, ri = iso_radius(w, W, H, d->v[i].x, d->v[i].y, &dx, &dy);
        if (fabsf(ri - r) > tol)
            continue;
        found++;
        float a = atan2f(dy, dx) + 3.14159265f;
        sector[(int)(a / (2.0f * 3.14159265f) * 36.0f) % 36] = true;
        /* Step 0.5 px inwards and outwards along the radius, in touch coordinates. */
        float x = d->v[i].x / W, y = d->v[i].y / H;
        float ux = (x - w->cx) / (ri / r), uy = (y - w->cy) / (ri / r); /* exactly on r */
        float e = 0.5f / H / r;
        assert_int_equal(arcball_classify(w, w->cx + ux * (1.0f - e), w->cy + uy * (1.0f - e)), in);
        assert_int_equal(arcball_classify(w, w->cx + ux * (1.0f + e), w->cy + uy * (1.0f + e)),
                         out);
    }
    assert_true(found >= 24);
    for (int s = 0; s < 36; s++)
        assert_true(sector[s]); /* all around the circle */
}

static void check_widget(uint32_t width, uint32_t height, float aspect)
{
    float W = (float)width, H = (float)height;
    arcball_t w;
    arcball_desc_t desc = {.aspect = aspect};
    assert_int_equal(arcball_init(&w, &desc, 0.4f, 0.45f, NULL), 0);
    ui_draw_t *d = new_draw(0);
    ui_widget_look_t look = {.active = ARCBALL_ZONE_OUTSIDE};
    ui_widget_draw(d, &w, width, height, &look);
    assert_true(d->count > 0);
    assert_false(d->overflow);
    assert_sane(d);
    const arcball_desc_t *g = &w.desc;
    float r_in = g->inner_radius, r_dead = r_in + g->dead_width, r_out = r_dead + g->ring_width;
    check_border(d, &w, W, H, r_in, ARCBALL_ZONE_INNER, ARCBALL_ZONE_DEAD);
    check_border(d, &w, W, H, r_dead, ARCBALL_ZONE_DEAD, ARCBALL_ZONE_RING);
    check_border(d, &w, W, H, r_out, ARCBALL_ZONE_RING, ARCBALL_ZONE_OUTSIDE);

    /* The z strip: everything beyond the outer circle (plus the strokes'
     * halo) is the strip, to the right, and spans the strip's rectangle. */
    float s0 = r_out + g->strip_gap, s1 = s0 + g->strip_width, halo = 4.0f / H;
    float xmin = 1e9f, xmax = -1e9f, ymin = 1e9f, ymax = -1e9f;
    for (uint32_t i = 0; i < d->count; i++) {
        float dx, dy, r = iso_radius(&w, W, H, d->v[i].x, d->v[i].y, &dx, &dy);
        if (r <= r_out + halo)
            continue;
        assert_true(dx >= s0 - halo && dx <= s1 + halo);
        assert_true(fabsf(dy) <= r_out + halo);
        xmin = fminf(xmin, dx), xmax = fmaxf(xmax, dx);
        ymin = fminf(ymin, dy), ymax = fmaxf(ymax, dy);
    }
    assert_true(xmin <= s0 + 1e-4f && xmax >= s1 - 1e-4f);
    assert_true(ymin <= -r_out + 1e-4f && ymax >= r_out - 1e-4f);
    float mid = 0.5f * (s0 + s1);
    assert_int_equal(arcball_classify(&w, w.cx + mid / g->aspect, w.cy), ARCBALL_ZONE_ZSTRIP);

    /* Every look, with the arrow and the strip marker. */
    for (int z = ARCBALL_ZONE_OUTSIDE; z <= ARCBALL_ZONE_ZSTRIP; z++) {
        ui_draw_clear(d);
        look = (ui_widget_look_t){.active = (arcball_zone_t)z,
                                  .arrow = true,
                                  .ax = 0.5f,
                                  .ay = 0.45f,
                                  .fx = 0.6f,
                                  .fy = 0.3f,
                                  .strip_marker = true};
        ui_widget_draw(d, &w, width, height, &look);
        assert_true(d->count > 0);
        assert_sane(d);
    }
    ui_draw_clear(d);
    ui_widget_draw(d, &w, width, height, NULL);
    assert_true(d->count > 0);
    ui_draw_clear(d);
    ui_widget_draw(d, &w, 0, 0, NULL);
    assert_int_equal(d->count, 0);
    free_draw(d);
}

static void test_ui_widget_matches_classify(void **state)
{
    (void)state;
    check_widget(1280, 800, 1280.0f / 800.0f);
    check_widget(1920, 1080, 1920.0f / 1080.0f);
    /* A widget whose aspect is not the view's: its zones are ellipses on
     * screen, and the drawing follows them. */
    check_widget(1280, 800, 1.0f);
}

static void test_ui_handles_and_controls_finite(void **state)
{
    (void)state;
    ui_draw_t *d = new_draw(0);
    ui_handle_draw(d, 100, 100, 24, false);
    uint32_t free_count = d->count;
    assert_true(free_count > 0);
    ui_handle_draw(d, 200, 100, 24, true);
    assert_true(d->count > free_count);
    assert_sane(d);
    /* Pinned handles look different: other colours. */
    assert_memory_not_equal(d->v[free_count + 3].rgba, d->v[3].rgba, 4);

    uint32_t sizes[][2] = {{1280, 800}, {640, 480}, {1920, 1080}, {320, 200}, {800, 1280}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        ui_layout_t l;
        ui_layout_compute(&l, sizes[i][0], sizes[i][1]);
        for (int variant = 0; variant < 3; variant++) {
            ui_controls_state_t s = all_enabled();
            s.parts_k = variant == 0 ? 5 : variant == 1 ? 9 : 42; /* clamped */
            s.parts_pending = variant == 2;
            s.on[UI_CONTROL_RECORD] = variant == 1;
            s.on[UI_CONTROL_ANIMATION] = variant != 0;
            s.enabled[UI_CONTROL_EXPORT] = variant == 0;
            s.status = variant == 1 ? "Recording \xE2\x80\xA6 frame 120" : NULL;
            ui_draw_clear(d);
            ui_controls_draw(d, &l, &s);
            assert_true(d->count > 0);
            assert_false(d->overflow);
            assert_sane(d);
        }
    }
    free_draw(d);
}

/* ---- a CPU rasteriser: what the GPU would show ------------------------------
 * Linear-light "over" blending of straight-alpha sRGB vertices (as the overlay
 * pipeline does into its sRGB target), 4 samples per pixel (like the default
 * MSAA), bilinear atlas lookups. Enough to look at the UI and to test it. */
typedef struct canvas {
    uint32_t w, h;
    float *rgb; /* linear, 2w × 2h samples */
} canvas_t;

static float to_lin(float c)
{
    return c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
}
static float to_srgb(float c)
{
    c = c < 0.0f ? 0.0f : c > 1.0f ? 1.0f : c;
    return c <= 0.0031308f ? c * 12.92f : 1.055f * powf(c, 1.0f / 2.4f) - 0.055f;
}

static float atlas_sample(const ui_font_atlas_t *a, float u, float v)
{
    float x = u * (float)a->width - 0.5f, y = v * (float)a->height - 0.5f;
    int x0 = (int)floorf(x), y0 = (int)floorf(y);
    float fx = x - (float)x0, fy = y - (float)y0, s = 0.0f;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            int xi = x0 + i, yi = y0 + j;
            xi = xi < 0 ? 0 : xi >= (int)a->width ? (int)a->width - 1 : xi;
            yi = yi < 0 ? 0 : yi >= (int)a->height ? (int)a->height - 1 : yi;
            float wgt = (i ? fx : 1.0f - fx) * (j ? fy : 1.0f - fy);
            s += wgt * (float)a->alpha[(size_t)yi * a->width + (size_t)xi] / 255.0f;
        }
    return s;
}

static void canvas_disc(canvas_t *cv, float cx, float cy, float r, const float srgb[3])
{
    for (uint32_t y = 0; y < 2 * cv->h; y++)
        for (uint32_t x = 0; x < 2 * cv->w; x++) {
            float px = ((float)x + 0.5f) * 0.5f, py = ((float)y + 0.5f) * 0.5f;
            if (hypotf(px - cx, py - cy) <= r)
                for (int k = 0; k < 3; k++)
                    cv->rgb[((size_t)y * 2 * cv->w + x) * 3 + (size_t)k] = to_lin(srgb[k]);
        }
}

static void canvas_draw(canvas_t *cv, const ui_draw_t *d)
{
    ui_font_atlas_t a = ui_font_atlas();
    uint32_t sw = 2 * cv->w, sh = 2 * cv->h;
    for (uint32_t t = 0; t + 2 < d->count; t += 3) {
        const render_overlay_vertex_t *p[3] = {&d->v[t], &d->v[t + 1], &d->v[t + 2]};
        float X[3], Y[3];
        for (int k = 0; k < 3; k++)
            X[k] = p[k]->x * 2.0f, Y[k] = p[k]->y * 2.0f;
        float area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]);
        if (fabsf(area) < 1e-9f)
            continue;
        int x0 = (int)floorf(fminf(X[0], fminf(X[1], X[2]))),
            x1 = (int)ceilf(fmaxf(X[0], fmaxf(X[1], X[2])));
        int y0 = (int)floorf(fminf(Y[0], fminf(Y[1], Y[2]))),
            y1 = (int)ceilf(fmaxf(Y[0], fmaxf(Y[1], Y[2])));
        x0 = x0 < 0 ? 0 : x0, y0 = y0 < 0 ? 0 : y0;
        x1 = x1 > (int)sw ? (int)sw : x1, y1 = y1 > (int)sh ? (int)sh : y1;
        for (int y = y0; y < y1; y++)
            for (int x = x0; x < x1; x++) {
                float sx = (float)x + 0.5f, sy = (float)y + 0.5f, b[3];
                for (int k = 0; k < 3; k++) {
                    int i = (k + 1) % 3, j = (k + 2) % 3;
                    b[k] = ((X[j] - X[i]) * (sy - Y[i]) - (sx - X[i]) * (Y[j] - Y[i])) / area;
                }
                if (b[0] < 0.0f || b[1] < 0.0f || b[2] < 0.0f)
                    continue;
                float u = b[0] * p[0]->u + b[1] * p[1]->u + b[2] * p[2]->u;
                float v = b[0] * p[0]->v + b[1] * p[1]->v + b[2] * p[2]->v;
                float cov = p[0]->u < 0.0f ? 1.0f : atlas_sample(&a, u, v);
                float al = 0.0f, col[3] = {0, 0, 0};
                for (int k = 0; k < 3; k++) {
                    al += b[k] * (float)p[k]->rgba[3] / 255.0f;
                    for (int c = 0; c < 3; c++)
                        col[c] += b[k] * to_lin((float)p[k]->rgba[c] / 255.0f);
                }
                al *= cov;
                float *dst = &cv->rgb[((size_t)y * sw + (size_t)x) * 3];
                for (int c = 0; c < 3; c++)
                    dst[c] = col[c] * al + dst[c] * (1.0f - al);
            }
    }
}

/* The sRGB byte of channel c at pixel (x, y), the 4 samples resolved. */
static uint8_t canvas_pixel(const canvas_t *cv, uint32_t x, uint32_t y, int c)
{
    float s = 0.0f;
    for (uint32_t j = 0; j < 2; j++)
        for (uint32_t i = 0; i < 2; i++)
            s += cv->rgb[((size_t)(2 * y + j) * 2 * cv->w + (2 * x + i)) * 3 + (size_t)c];
    return (uint8_t)lroundf(to_srgb(0.25f * s) * 255.0f);
}

static void canvas_png(const canvas_t *cv, const char *path)
{
    uint8_t *img = malloc((size_t)cv->w * cv->h * 3);
    assert_non_null(img);
    for (uint32_t y = 0; y < cv->h; y++)
        for (uint32_t x = 0; x < cv->w; x++)
            for (int c = 0; c < 3; c++)
                img[((size_t)y * cv->w + x) * 3 + (size_t)c] = canvas_pixel(cv, x, y, c);
    assert_true(stbi_write_png(path, (int)cv->w, (int)cv->h, 3, img, (int)cv->w * 3) != 0);
    free(img);
    printf("wrote %s\n", path);
}

/* A frame as the app shows it: dark grey background, a white mesh with a
 * coloured part, the widget, two handles, the bar. */
static void render_scene(canvas_t *cv, ui_draw_t *d, ui_layout_t *l)
{
    float W = (float)cv->w, H = (float)cv->h;
    static const float bg[3] = {43 / 255.0f, 45 / 255.0f, 49 / 255.0f};
    for (size_t i = 0; i < (size_t)cv->w * cv->h * 4; i++)
        for (int k = 0; k < 3; k++)
            cv->rgb[i * 3 + (size_t)k] = to_lin(bg[k]);
    static const float white[3] = {0.92f, 0.92f, 0.92f}, part[3] = {0.55f, 0.75f, 0.45f};
    canvas_disc(cv, 0.62f * W, 0.42f * H, 0.26f * H, white);
    canvas_disc(cv, 0.72f * W, 0.30f * H, 0.09f * H, part);

    ui_draw_clear(d);
    arcball_t w;
    arcball_desc_t desc = {.aspect = W / H};
    assert_int_equal(arcball_init(&w, &desc, 0.3f, 0.42f, NULL), 0);
    ui_widget_look_t look = {.active = ARCBALL_ZONE_RING,
                             .arrow = true,
                             .ax = 0.3f + 0.15f / desc.aspect * 0.8f,
                             .ay = 0.42f - 0.15f * 0.6f,
                             .fx = 0.3f + 0.2f / desc.aspect,
                             .fy = 0.42f - 0.2f,
                             .strip_marker = false};
    ui_widget_draw(d, &w, cv->w, cv->h, &look);
    ui_handle_draw(d, 0.66f * W, 0.36f * H, 0.03f * H, false);
    ui_handle_draw(d, 0.72f * W, 0.30f * H, 0.03f * H, true);
    ui_handle_draw(d, 0.9f * W, 0.2f * H, 0.03f * H, false); /* over the background */

    ui_layout_compute(l, cv->w, cv->h);
    ui_controls_state_t s = all_enabled();
    s.on[UI_CONTROL_ANIMATION] = true;
    s.on[UI_CONTROL_VOLUME] = true;
    s.on[UI_CONTROL_RECORD] = true;
    s.enabled[UI_CONTROL_PLAY] = false;
    s.enabled[UI_CONTROL_EXPORT] = false;
    s.parts_k = 7;
    s.parts_pending = true;
    s.status = "Recording \xE2\x80\xA6 preparing parts for k = 7 (the Spot cow, 2,930 vertices)";
    ui_controls_draw(d, l, &s);
    assert_false(d->overflow);
    assert_sane(d);
    canvas_draw(cv, d);
}

static void check_preview(uint32_t width, uint32_t height)
{
    canvas_t cv = {width, height, malloc((size_t)width * height * 4 * 3 * sizeof(float))};
    assert_non_null(cv.rgb);
    ui_draw_t *d = new_draw(0);
    ui_layout_t l;
    render_scene(&cv, d, &l);
    /* The preview first, so that a failing check can be looked at. */
    const char *dir = getenv("MORPHTABLE_UI_PNG");
    if (dir && *dir) {
        char path[512];
        snprintf(path, sizeof path, "%s/ui_%ux%u.png", dir, width, height);
        canvas_png(&cv, path);
    }

    /* The lit Animation button is accent-coloured (a pixel just inside its
     * left edge, before the lamp); the disabled Export is dim grey. */
    ui_rect_t a = l.control[UI_CONTROL_ANIMATION], e = l.control[UI_CONTROL_EXPORT];
    uint32_t ax = (uint32_t)(a.x + 4.0f), ay = (uint32_t)(a.y + 0.5f * a.h);
    assert_true(canvas_pixel(&cv, ax, ay, 2) > 200 && canvas_pixel(&cv, ax, ay, 0) < 120);
    uint32_t ex = (uint32_t)(e.x + 6.0f), ey = (uint32_t)(e.y + 0.5f * e.h);
    assert_true(canvas_pixel(&cv, ex, ey, 0) < 60);
    /* The Reset label is light text on a dark button: its box holds both. */
    ui_rect_t r = l.control[UI_CONTROL_RESET];
    int bright = 0, dark = 0;
    for (uint32_t y = (uint32_t)r.y + 4; y < (uint32_t)(r.y + r.h) - 4; y++)
        for (uint32_t x = (uint32_t)r.x + 4; x < (uint32_t)(r.x + r.w) - 4; x++) {
            uint8_t g = canvas_pixel(&cv, x, y, 1);
            bright += g > 200;
            dark += g < 80;
        }
    assert_true(bright > 30 && dark > 200);

    free_draw(d);
    free(cv.rgb);
}

/* Set MORPHTABLE_UI_PNG=DIR to also write the frames as PNGs to look at. */
static void test_ui_preview_raster(void **state)
{
    (void)state;
    check_preview(1280, 800);
    check_preview(640, 480);
    const char *dir = getenv("MORPHTABLE_UI_PNG");
    if (dir && *dir) { /* slower sizes only when someone looks */
        check_preview(1920, 1080);
        check_preview(800, 1280); /* portrait: two rows */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ui_control_names_round_trip),
        cmocka_unit_test(test_ui_layout_1280x800),
        cmocka_unit_test(test_ui_layout_other_sizes),
        cmocka_unit_test(test_ui_controls_hit_ignores_disabled),
        cmocka_unit_test(test_ui_slider_value),
        cmocka_unit_test(test_ui_text_width),
        cmocka_unit_test(test_ui_text_draw_matches_width),
        cmocka_unit_test(test_ui_font_atlas),
        cmocka_unit_test(test_ui_draw_overflow_drops_whole_shapes),
        cmocka_unit_test(test_ui_shapes_round_and_finite),
        cmocka_unit_test(test_ui_widget_matches_classify),
        cmocka_unit_test(test_ui_handles_and_controls_finite),
        cmocka_unit_test(test_ui_preview_raster),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
