/* The overlay draw list: fixed-capacity triangles for solid shapes (rects, round rects, discs,
 * rings, lines, arrows). */
#include <math.h>
#include <stdlib.h>

#include "ui/ui_internal.h"

#define PI_F 3.14159265358979f
#define MAX_CORNER_SEGMENTS 16u
#define MIN_CIRCLE_SEGMENTS 12u
#define MAX_CIRCLE_SEGMENTS 160u

int ui_draw_init(ui_draw_t *d, uint32_t cap)
{
    if (!d)
        return MT_ERR_INVALID;
    *d = (ui_draw_t){0};
    if (cap == 0)
        cap = RENDER_OVERLAY_MAX_VERTICES;
    cap -= cap % 3; /* whole triangles only */
    if (cap == 0)
        return MT_ERR_INVALID;
    d->v = malloc((size_t)cap * sizeof *d->v);
    if (!d->v)
        return MT_ERR_NOMEM;
    d->cap = cap;
    return 0;
}

void ui_draw_free(ui_draw_t *d)
{
    if (!d)
        return;
    free(d->v);
    *d = (ui_draw_t){0};
}

void ui_draw_clear(ui_draw_t *d)
{
    if (!d)
        return;
    d->count = 0;
    d->overflow = false;
}

/* Room for `n` more vertices (a whole shape)? Otherwise the shape is dropped
 * and the overflow is remembered for the frame. */
static bool reserve(ui_draw_t *d, uint32_t n)
{
    if (!d || !d->v)
        return false;
    if (n > d->cap - d->count) {
        d->overflow = true;
        return false;
    }
    return true;
}

static inline void put(ui_draw_t *d, float x, float y, ui_color_t c)
{
    d->v[d->count++] = (render_overlay_vertex_t){
        .x = x, .y = y, .u = -1.0f, .v = 0.0f, .rgba = {c.r, c.g, c.b, c.a}};
}

static inline void tri(ui_draw_t *d, float x0, float y0, float x1, float y1, float x2, float y2,
                       ui_color_t c)
{
    put(d, x0, y0, c);
    put(d, x1, y1, c);
    put(d, x2, y2, c);
}

static bool fin4(float a, float b, float c, float e)
{
    return isfinite(a) && isfinite(b) && isfinite(c) && isfinite(e);
}

uint32_t ui__circle_segments(float radius)
{
    if (!(radius > 0.0f))
        return MIN_CIRCLE_SEGMENTS;
    /* r (1 - cos(pi/n)) ~ r pi^2 / (2 n^2) <= 0.2 px  =>  n >= pi sqrt(2.5 r). */
    float n = ceilf(PI_F * sqrtf(2.5f * fminf(radius, 1e6f)));
    if (n < (float)MIN_CIRCLE_SEGMENTS)
        return MIN_CIRCLE_SEGMENTS;
    if (n > (float)MAX_CIRCLE_SEGMENTS)
        return MAX_CIRCLE_SEGMENTS;
    return (uint32_t)n;
}

void ui__triangle(ui_draw_t *d, float x0, float y0, float x1, float y1, float x2, float y2,
                  ui_color_t c)
{
    if (!fin4(x0, y0, x1, y1) || !isfinite(x2) || !isfinite(y2) || !reserve(d, 3))
        return;
    tri(d, x0, y0, x1, y1, x2, y2, c);
}

void ui_rect_fill(ui_draw_t *d, ui_rect_t r, ui_color_t c)
{
    if (!fin4(r.x, r.y, r.w, r.h) || !(r.w > 0.0f) || !(r.h > 0.0f) || !reserve(d, 6))
        return;
    float x1 = r.x + r.w, y1 = r.y + r.h;
    tri(d, r.x, r.y, x1, r.y, x1, y1, c);
    tri(d, r.x, r.y, x1, y1, r.x, y1, c);
}

void ui__ellipse_fill(ui_draw_t *d, float cx, float cy, float rx, float ry, ui_color_t c)
{
    if (!fin4(cx, cy, rx, ry) || !(rx > 0.0f) || !(ry > 0.0f))
        return;
    uint32_t n = ui__circle_segments(fmaxf(rx, ry));
    if (!reserve(d, 3 * n))
        return;
    float px = cx + rx, py = cy;
    for (uint32_t i = 1; i <= n; i++) {
        float a = 2.0f * PI_F * (float)(i % n) / (float)n;
        float x = cx + rx * cosf(a), y = cy + ry * sinf(a);
        tri(d, cx, cy, px, py, x, y, c);
        px = x;
        py = y;
    }
}

void ui__ellipse_ring(ui_draw_t *d, float cx, float cy, float rx_in, float ry_in, float rx_out,
                      float ry_out, ui_color_t c)
{
    if (!fin4(cx, cy, rx_in, ry_in) || !isfinite(rx_out) || !isfinite(ry_out))
        return;
    if (!(rx_in > 0.0f) || !(ry_in > 0.0f)) {
        ui__ellipse_fill(d, cx, cy, rx_out, ry_out, c);
        return;
    }
    if (!(rx_out > rx_in) || !(ry_out > ry_in))
        return;
    uint32_t n = ui__circle_segments(fmaxf(rx_out, ry_out));
    if (!reserve(d, 6 * n))
        return;
    float ix = cx + rx_in, iy = cy, ox = cx + rx_out, oy = cy;
    for (uint32_t i = 1; i <= n; i++) {
        float a = 2.0f * PI_F * (float)(i % n) / (float)n;
        float ca = cosf(a), sa = sinf(a);
        float jx = cx + rx_in * ca, jy = cy + ry_in * sa;
        float px = cx + rx_out * ca, py = cy + ry_out * sa;
        tri(d, ix, iy, ox, oy, px, py, c);
        tri(d, ix, iy, px, py, jx, jy, c);
        ix = jx;
        iy = jy;
        ox = px;
        oy = py;
    }
}

void ui_disc(ui_draw_t *d, float cx, float cy, float radius, ui_color_t c)
{
    ui__ellipse_fill(d, cx, cy, radius, radius, c);
}

void ui_ring(ui_draw_t *d, float cx, float cy, float r_inner, float r_outer, ui_color_t c)
{
    ui__ellipse_ring(d, cx, cy, r_inner, r_inner, r_outer, r_outer, c);
}

/* The outline of a rounded rectangle as a closed loop, clockwise on screen
 * from the top-right corner: 4 corners of m + 1 points each. A zero radius
 * repeats each corner point, so two loops of the same m always pair up. */
static uint32_t round_rect_loop(ui_rect_t r, float radius, uint32_t m, float *xs, float *ys)
{
    static const float corner_cx[4] = {1, 1, 0, 0}, corner_cy[4] = {0, 1, 1, 0};
    uint32_t k = 0;
    for (uint32_t q = 0; q < 4; q++) {
        /* Corner centres inset by the radius; angles from -90° (top) on. */
        float ccx = corner_cx[q] ? r.x + r.w - radius : r.x + radius;
        float ccy = corner_cy[q] ? r.y + r.h - radius : r.y + radius;
        float a0 = -0.5f * PI_F + 0.5f * PI_F * (float)q;
        for (uint32_t i = 0; i <= m; i++) {
            float a = a0 + 0.5f * PI_F * (float)i / (float)m;
            xs[k] = ccx + radius * cosf(a);
            ys[k] = ccy + radius * sinf(a);
            k++;
        }
    }
    return k;
}

static uint32_t corner_segments(float radius)
{
    uint32_t m = (ui__circle_segments(radius) + 3) / 4;
    return m > MAX_CORNER_SEGMENTS ? MAX_CORNER_SEGMENTS : (m < 2 ? 2 : m);
}

static float clamp_radius(ui_rect_t r, float radius)
{
    float lim = 0.5f * fminf(r.w, r.h);
    return radius < 0.0f || !isfinite(radius) ? 0.0f : (radius > lim ? lim : radius);
}

void ui_round_rect_fill(ui_draw_t *d, ui_rect_t r, float radius, ui_color_t c)
{
    if (!fin4(r.x, r.y, r.w, r.h) || !(r.w > 0.0f) || !(r.h > 0.0f))
        return;
    radius = clamp_radius(r, radius);
    if (radius < 0.5f) {
        ui_rect_fill(d, r, c);
        return;
    }
    float xs[4 * (MAX_CORNER_SEGMENTS + 1)], ys[4 * (MAX_CORNER_SEGMENTS + 1)];
    uint32_t n = round_rect_loop(r, radius, corner_segments(radius), xs, ys);
    if (!reserve(d, 3 * n))
        return;
    /* A rounded rectangle is convex: a fan from its centre. */
    float cx = r.x + 0.5f * r.w, cy = r.y + 0.5f * r.h;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t j = (i + 1) % n;
        tri(d, cx, cy, xs[i], ys[i], xs[j], ys[j], c);
    }
}

void ui_round_rect_outline(ui_draw_t *d, ui_rect_t r, float radius, float width, ui_color_t c)
{
    if (!fin4(r.x, r.y, r.w, r.h) || !isfinite(width) || !(r.w > 0.0f) || !(r.h > 0.0f) ||
        !(width > 0.0f))
        return;
    /* The stroke lies inside r, so a rect and its outline share the same edge. */
    if (2.0f * width >= fminf(r.w, r.h)) {
        ui_round_rect_fill(d, r, radius, c);
        return;
    }
    radius = clamp_radius(r, radius);
    ui_rect_t in = {r.x + width, r.y + width, r.w - 2.0f * width, r.h - 2.0f * width};
    float rin = radius > width ? radius - width : 0.0f;
    uint32_t m = corner_segments(radius);
    float ox[4 * (MAX_CORNER_SEGMENTS + 1)], oy[4 * (MAX_CORNER_SEGMENTS + 1)];
    float ix[4 * (MAX_CORNER_SEGMENTS + 1)], iy[4 * (MAX_CORNER_SEGMENTS + 1)];
    uint32_t n = round_rect_loop(r, radius, m, ox, oy);
    round_rect_loop(in, rin, m, ix, iy);
    if (!reserve(d, 6 * n))
        return;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t j = (i + 1) % n;
        tri(d, ix[i], iy[i], ox[i], oy[i], ox[j], oy[j], c);
        tri(d, ix[i], iy[i], ox[j], oy[j], ix[j], iy[j], c);
    }
}

/* The quad of a segment `width` wide; false for a zero-length segment. */
static bool segment_quad(float x0, float y0, float x1, float y1, float width, float q[8])
{
    float dx = x1 - x0, dy = y1 - y0, len = sqrtf(dx * dx + dy * dy);
    if (!(len > 1e-6f) || !isfinite(len))
        return false;
    float nx = -dy / len * 0.5f * width, ny = dx / len * 0.5f * width;
    q[0] = x0 + nx, q[1] = y0 + ny;
    q[2] = x1 + nx, q[3] = y1 + ny;
    q[4] = x1 - nx, q[5] = y1 - ny;
    q[6] = x0 - nx, q[7] = y0 - ny;
    return true;
}

void ui_line(ui_draw_t *d, float x0, float y0, float x1, float y1, float width, ui_color_t c)
{
    float q[8];
    if (!fin4(x0, y0, x1, y1) || !isfinite(width) || !(width > 0.0f) ||
        !segment_quad(x0, y0, x1, y1, width, q) || !reserve(d, 6))
        return;
    tri(d, q[0], q[1], q[2], q[3], q[4], q[5], c);
    tri(d, q[0], q[1], q[4], q[5], q[6], q[7], c);
}

void ui_arrow(ui_draw_t *d, float x0, float y0, float x1, float y1, float width, float head,
              ui_color_t c)
{
    if (!fin4(x0, y0, x1, y1) || !isfinite(width) || !isfinite(head) || !(width > 0.0f))
        return;
    float dx = x1 - x0, dy = y1 - y0, len = sqrtf(dx * dx + dy * dy);
    if (!(len > 1e-6f) || !isfinite(len))
        return;
    float ux = dx / len, uy = dy / len;
    if (!(head > 0.0f))
        head = 3.0f * width;
    /* A short arrow is all head (scaled down), never a head pointing back. */
    float h = head < len ? head : len;
    float bx = x1 - ux * h, by = y1 - uy * h; /* where the head's base is */
    float hw = 0.45f * head * (h / head);     /* half the head's base width */
    if (hw < 0.5f * width)
        hw = 0.5f * width;
    float q[8];
    bool shaft = len - h > 1e-3f && segment_quad(x0, y0, bx, by, width, q);
    if (!reserve(d, shaft ? 9 : 3))
        return;
    if (shaft) {
        tri(d, q[0], q[1], q[2], q[3], q[4], q[5], c);
        tri(d, q[0], q[1], q[4], q[5], q[6], q[7], c);
    }
    tri(d, x1, y1, bx - uy * hw, by + ux * hw, bx + uy * hw, by - ux * hw, c);
}
