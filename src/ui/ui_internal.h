/* Private to src/ui: the shared palette, text fitting and the ellipse primitives the widget needs.
 */
#ifndef MT_UI_UI_INTERNAL_H
#define MT_UI_UI_INTERNAL_H

#include "ui/ui.h"

/* The palette: calm, high contrast over the dark grey background (about
 * #2b2d31) and over a white or part-coloured mesh. Light strokes on the mesh
 * get a dark halo underneath (UI__HALO) so they read on both. sRGB bytes,
 * straight alpha. */
#define UI__RGBA(r, g, b, a) ((ui_color_t){(r), (g), (b), (a)})
#define UI__BAR UI__RGBA(20, 22, 26, 218)
#define UI__BTN UI__RGBA(50, 55, 64, 245)
#define UI__BTN_EDGE UI__RGBA(96, 104, 118, 255)
#define UI__BTN_TEXT UI__RGBA(238, 241, 245, 255)
#define UI__OFF_FILL UI__RGBA(35, 38, 44, 215)
#define UI__OFF_EDGE UI__RGBA(60, 64, 72, 255)
#define UI__OFF_TEXT UI__RGBA(112, 118, 128, 255)
#define UI__ACCENT UI__RGBA(86, 196, 235, 255) /* lit toggles, the widget's rotation */
#define UI__ACCENT_TEXT UI__RGBA(10, 24, 33, 255)
#define UI__RECORD UI__RGBA(226, 68, 72, 255) /* the record toggle when lit */
#define UI__MOVE UI__RGBA(255, 184, 77, 255)  /* translation: ring, arrow */
#define UI__TRACK UI__RGBA(110, 118, 132, 255)
#define UI__STATUS_TEXT UI__RGBA(204, 210, 218, 255)
/* Blending is in linear light, where a translucent black darkens a white
 * surface far less than the alpha suggests: halos need a high alpha. */
#define UI__HALO UI__RGBA(0, 0, 0, 190)
#define UI__PANEL UI__RGBA(24, 26, 30, 150) /* translucent dark base of the z strip */
#define UI__HANDLE UI__RGBA(255, 208, 64, 240)
#define UI__PINNED UI__RGBA(240, 98, 160, 245)

static inline ui_color_t ui__alpha(ui_color_t c, uint8_t a)
{
    c.a = a;
    return c;
}

/* Segments for a full circle of `radius` pixels so that the polygon is off
 * the true circle by at most ~0.2 px (sagitta r(1 - cos(pi/n))). */
uint32_t ui__circle_segments(float radius);

/* The annulus between the ellipses (rx_in, ry_in) and (rx_out, ry_out)
 * centred at (cx, cy); the widget uses it so that a view whose aspect differs
 * from arcball_t's still matches arcball_classify. rx_in or ry_in <= 0 fills. */
void ui__ellipse_ring(ui_draw_t *d, float cx, float cy, float rx_in, float ry_in, float rx_out,
                      float ry_out, ui_color_t c);
void ui__ellipse_fill(ui_draw_t *d, float cx, float cy, float rx, float ry, ui_color_t c);
/* One triangle (a shape of its own). */
void ui__triangle(ui_draw_t *d, float x0, float y0, float x1, float y1, float x2, float y2,
                  ui_color_t c);

/* The largest size <= px at which `s` fits in max_w pixels (>= min_px). */
float ui__text_fit_px(const char *s, float px, float max_w, float min_px);
/* Font-wide metrics at `px`: the cap height, used to centre labels. */
float ui__cap_height(float px);

#endif
