/* Text in the build-time baked font: UTF-8 decoding, glyph quads into the draw list, widths. */
#include <math.h>

#include "ui/font_data.h"
#include "ui/ui_internal.h"

#define FIRST_ASCII 32
#define LAST_ASCII 126
#define N_ASCII (LAST_ASCII - FIRST_ASCII + 1)
#define ELLIPSIS 0x2026

ui_font_atlas_t ui_font_atlas(void)
{
    return (ui_font_atlas_t){ui__font_atlas, ui__font_atlas_w, ui__font_atlas_h};
}

/* The next code point of a UTF-8 string; a malformed byte counts as one code
 * point of its own (it draws as '?'), so any byte string is safe to draw. */
static uint32_t next_codepoint(const unsigned char **p)
{
    const unsigned char *s = *p;
    uint32_t c = s[0];
    int n = c < 0x80             ? 0
            : (c & 0xE0) == 0xC0 ? 1
            : (c & 0xF0) == 0xE0 ? 2
            : (c & 0xF8) == 0xF0 ? 3
                                 : -1;
    if (n <= 0) {
        *p = s + 1;
        return n == 0 ? c : 0xFFFD;
    }
    uint32_t cp = c & (0x3Fu >> n);
    for (int i = 1; i <= n; i++) {
        if ((s[i] & 0xC0) != 0x80) {
            *p = s + 1;
            return 0xFFFD;
        }
        cp = (cp << 6) | (s[i] & 0x3Fu);
    }
    *p = s + n + 1;
    return cp;
}

static const ui__glyph_t *glyph_of(uint32_t cp)
{
    if (cp >= FIRST_ASCII && cp <= LAST_ASCII)
        return &ui__font_glyphs[cp - FIRST_ASCII];
    for (uint32_t i = N_ASCII; i < ui__font_glyph_count; i++)
        if ((uint32_t)ui__font_glyphs[i].codepoint == cp)
            return &ui__font_glyphs[i];
    return &ui__font_glyphs['?' - FIRST_ASCII];
}

static bool px_ok(float px)
{
    return isfinite(px) && px > 0.0f && px < 1e5f;
}

float ui_text_width(float px, const char *s)
{
    if (!s || !px_ok(px))
        return 0.0f;
    /* Advances are summed at the bake size and scaled once, so the width is
     * exactly the pen travel of ui_text. */
    float w = 0.0f;
    for (const unsigned char *p = (const unsigned char *)s; *p;)
        w += glyph_of(next_codepoint(&p))->advance;
    return w * (px / ui__font_bake_px);
}

float ui__cap_height(float px)
{
    return px_ok(px) ? ui__font_cap_height * px / ui__font_bake_px : 0.0f;
}

float ui_text(ui_draw_t *d, float x, float baseline, float px, const char *s, ui_color_t c)
{
    if (!s || !px_ok(px) || !isfinite(x) || !isfinite(baseline))
        return 0.0f;
    float width = ui_text_width(px, s);
    /* The whole string is one shape: it is drawn whole or not at all. */
    uint32_t quads = 0;
    for (const unsigned char *p = (const unsigned char *)s; *p;) {
        const ui__glyph_t *g = glyph_of(next_codepoint(&p));
        quads += g->qx1 > g->qx0;
    }
    if (quads == 0 || !d || !d->v)
        return width;
    if (6u * quads > d->cap - d->count) {
        d->overflow = true;
        return width;
    }
    /* A whole-pixel baseline keeps horizontal stems crisp under linear filtering. */
    baseline = floorf(baseline + 0.5f);
    float k = px / ui__font_bake_px, pen = 0.0f;
    float iu = 1.0f / (float)ui__font_atlas_w, iv = 1.0f / (float)ui__font_atlas_h;
    for (const unsigned char *p = (const unsigned char *)s; *p;) {
        const ui__glyph_t *g = glyph_of(next_codepoint(&p));
        if (g->qx1 > g->qx0) {
            float gx = x + pen * k;
            float x0 = gx + (float)g->qx0 * k, x1 = gx + (float)g->qx1 * k;
            float y0 = baseline + (float)g->qy0 * k, y1 = baseline + (float)g->qy1 * k;
            float u0 = (float)g->tx0 * iu, u1 = (float)g->tx1 * iu;
            float v0 = (float)g->ty0 * iv, v1 = (float)g->ty1 * iv;
            render_overlay_vertex_t q[4] = {
                {x0, y0, u0, v0, {c.r, c.g, c.b, c.a}},
                {x1, y0, u1, v0, {c.r, c.g, c.b, c.a}},
                {x1, y1, u1, v1, {c.r, c.g, c.b, c.a}},
                {x0, y1, u0, v1, {c.r, c.g, c.b, c.a}},
            };
            render_overlay_vertex_t *v = d->v + d->count;
            v[0] = q[0], v[1] = q[1], v[2] = q[2];
            v[3] = q[0], v[4] = q[2], v[5] = q[3];
            d->count += 6;
        }
        pen += g->advance;
    }
    return width;
}

void ui_text_centered(ui_draw_t *d, ui_rect_t r, float px, const char *s, ui_color_t c)
{
    if (!s || !px_ok(px))
        return;
    float w = ui_text_width(px, s);
    ui_text(d, r.x + 0.5f * (r.w - w), r.y + 0.5f * (r.h + ui__cap_height(px)), px, s, c);
}

float ui__text_fit_px(const char *s, float px, float max_w, float min_px)
{
    float w = ui_text_width(px, s);
    if (w <= max_w)
        return px;
    if (!(max_w > 0.0f))
        return min_px;
    float fit = px * max_w / w; /* widths are linear in px */
    return fit < min_px ? min_px : fit;
}
