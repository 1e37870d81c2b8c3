/* Drawing of the Arcball widget (inner circle, dead ring, ring, z strip, velocity arrow) and of the
 * handles. */
#include <math.h>

#include "ui/ui_internal.h"

/* The widget's zones in pixels, from arcball_t's own geometry: a point
 * (x, y) in [0,1]² is the pixel (x W, y H), and arcball_classify measures
 * dx in view heights as (x - cx) * aspect, so one view height is H pixels
 * vertically and W / aspect pixels horizontally (the same when aspect = W/H;
 * otherwise the zones really are ellipses on screen, and so is the drawing). */
typedef struct widget_px {
    float cx, cy;                   /* centre */
    float kx, ky;                   /* pixels per view height, horizontally and vertically */
    float r_inner, r_dead, r_outer; /* view heights */
    float sx0, sx1, sy0, sy1;       /* the z strip, pixels */
    float strip_dead;               /* view heights */
    float u;                        /* stroke unit: 1 px at a view height of 800 */
} widget_px_t;

static bool widget_geometry(const arcball_t *w, uint32_t width, uint32_t height, widget_px_t *g)
{
    const arcball_desc_t *d = &w->desc;
    float W = (float)width, H = (float)height;
    if (width == 0 || height == 0 || !(d->aspect > 0.0f) || !isfinite(w->cx) || !isfinite(w->cy))
        return false;
    g->cx = w->cx * W;
    g->cy = w->cy * H;
    g->kx = W / d->aspect;
    g->ky = H;
    g->r_inner = d->inner_radius;
    g->r_dead = d->inner_radius + d->dead_width;
    g->r_outer = g->r_dead + d->ring_width;
    float s0 = g->r_outer + d->strip_gap, s1 = s0 + d->strip_width;
    g->sx0 = g->cx + s0 * g->kx;
    g->sx1 = g->cx + s1 * g->kx;
    g->sy0 = g->cy - g->r_outer * g->ky;
    g->sy1 = g->cy + g->r_outer * g->ky;
    g->strip_dead = d->strip_dead;
    g->u = fmaxf(H / 800.0f, 0.75f);
    return isfinite(g->sx1) && isfinite(g->sy1) && g->r_inner > 0.0f;
}

/* The annulus between radii a < b (view heights) of the widget. */
static void zone_ring(ui_draw_t *d, const widget_px_t *g, float a, float b, ui_color_t c)
{
    ui__ellipse_ring(d, g->cx, g->cy, a * g->kx, a * g->ky, b * g->kx, b * g->ky, c);
}

/* A stroke of `px` pixels centred on the circle of radius r (view heights). */
static void stroke(ui_draw_t *d, const widget_px_t *g, float r, float px, ui_color_t c)
{
    float hx = 0.5f * px / g->kx, hy = 0.5f * px / g->ky;
    ui__ellipse_ring(d, g->cx, g->cy, (r - hx) * g->kx, (r - hy) * g->ky, (r + hx) * g->kx,
                     (r + hy) * g->ky, c);
}

static void draw_strip(ui_draw_t *d, const widget_px_t *g, const ui_widget_look_t *look)
{
    float u = g->u;
    bool act = look->active == ARCBALL_ZONE_ZSTRIP;
    ui_rect_t r = {g->sx0, g->sy0, g->sx1 - g->sx0, g->sy1 - g->sy0};
    if (!(r.w > 0.0f) || !(r.h > 0.0f))
        return;
    float corner = fminf(6.0f * u, 0.3f * r.w);
    /* A dark translucent base so the light marks read over a white mesh too. */
    ui_round_rect_fill(d, r, corner, UI__PANEL);
    if (act)
        ui_round_rect_fill(d, r, corner, ui__alpha(UI__BTN_TEXT, 70));
    /* The band around the middle that arcball_strip_velocity ignores, and
     * the middle itself (z velocity 0). */
    float dead = g->strip_dead * g->ky;
    if (dead > 0.5f)
        ui_rect_fill(d, (ui_rect_t){r.x, g->cy - dead, r.w, 2.0f * dead},
                     ui__alpha(UI__BTN_TEXT, 40));
    ui_line(d, r.x, g->cy, r.x + r.w, g->cy, 2.0f * u, ui__alpha(UI__BTN_TEXT, 230));
    /* Outline with a halo: light edges must read over a white mesh too. */
    ui_rect_t halo = {r.x - 1.5f * u, r.y - 1.5f * u, r.w + 3.0f * u, r.h + 3.0f * u};
    ui_round_rect_outline(d, halo, corner + 1.5f * u, 3.0f * u, UI__HALO);
    ui_round_rect_outline(d, r, corner, 1.5f * u, ui__alpha(UI__BTN_TEXT, act ? 240 : 190));

    /* Up/down hints: finger up pushes the model away, down pulls it nearer. */
    float mx = r.x + 0.5f * r.w, hw = 0.28f * r.w, hh = fminf(0.6f * hw, 0.08f * r.h);
    float top = r.y + 0.1f * r.h, bot = r.y + 0.9f * r.h;
    ui_color_t hint = ui__alpha(UI__BTN_TEXT, act ? 240 : 200);
    ui__triangle(d, mx, top - hh, mx + hw, top + hh, mx - hw, top + hh, hint);
    ui__triangle(d, mx, bot + hh, mx - hw, bot - hh, mx + hw, bot - hh, hint);

    if (look->strip_marker && isfinite(look->fy)) {
        float y = look->fy * g->ky;
        y = y < r.y ? r.y : (y > r.y + r.h ? r.y + r.h : y);
        float t = 6.0f * u;
        ui_rect_t m = {r.x + 1.0f * u, y - 0.5f * t, r.w - 2.0f * u, t};
        ui_rect_fill(d, (ui_rect_t){m.x - u, m.y - u, m.w + 2.0f * u, m.h + 2.0f * u}, UI__HALO);
        ui_rect_fill(d, m, UI__MOVE);
    }
}

void ui_widget_draw(ui_draw_t *d, const arcball_t *w, uint32_t width, uint32_t height,
                    const ui_widget_look_t *look)
{
    static const ui_widget_look_t none = {.active = ARCBALL_ZONE_OUTSIDE};
    widget_px_t g;
    if (!d || !w || !widget_geometry(w, width, height, &g))
        return;
    if (!look)
        look = &none;
    float u = g.u;
    arcball_zone_t act = look->active;

    /* Zone fills, translucent so the mesh stays visible under the widget. */
    zone_ring(d, &g, g.r_dead, g.r_outer, ui__alpha(UI__MOVE, act == ARCBALL_ZONE_RING ? 72 : 34));
    zone_ring(d, &g, g.r_inner, g.r_dead,
              act == ARCBALL_ZONE_DEAD ? UI__RGBA(255, 255, 255, 80) : UI__RGBA(0, 0, 0, 90));
    ui__ellipse_fill(d, g.cx, g.cy, g.r_inner * g.kx, g.r_inner * g.ky,
                     ui__alpha(UI__ACCENT, act == ARCBALL_ZONE_INNER ? 78 : 30));

    /* Borders, centred on the radii arcball_classify uses, over dark halos. */
    stroke(d, &g, g.r_inner, 5.0f * u, UI__HALO);
    stroke(d, &g, g.r_outer, 5.0f * u, UI__HALO);
    stroke(d, &g, g.r_inner, 2.0f * u,
           ui__alpha(UI__ACCENT, act == ARCBALL_ZONE_INNER ? 255 : 220));
    stroke(d, &g, g.r_dead, 1.0f * u, UI__RGBA(255, 255, 255, 110));
    stroke(d, &g, g.r_outer, 2.0f * u, ui__alpha(UI__MOVE, act == ARCBALL_ZONE_RING ? 255 : 215));
    ui_disc(d, g.cx, g.cy, 3.5f * u, UI__HALO);
    ui_disc(d, g.cx, g.cy, 2.0f * u, ui__alpha(UI__ACCENT, 230));

    draw_strip(d, &g, look);

    if (look->arrow && isfinite(look->ax) && isfinite(look->ay) && isfinite(look->fx) &&
        isfinite(look->fy)) {
        float x0 = look->ax * (float)width, y0 = look->ay * (float)height;
        float x1 = look->fx * (float)width, y1 = look->fy * (float)height;
        ui_disc(d, x0, y0, 6.0f * u, UI__HALO);
        ui_disc(d, x0, y0, 4.0f * u, UI__MOVE);
        ui_arrow(d, x0, y0, x1, y1, 7.0f * u, 20.0f * u, UI__HALO);
        ui_arrow(d, x0, y0, x1, y1, 4.0f * u, 16.0f * u, UI__MOVE);
    }
}

void ui_handle_draw(ui_draw_t *d, float x, float y, float radius, bool pinned)
{
    if (!d || !isfinite(x) || !isfinite(y) || !isfinite(radius) || !(radius > 0.0f))
        return;
    float t = fmaxf(0.18f * radius, 2.0f); /* stroke */
    if (!pinned) {
        /* A free handle: a ring with a dot, the finger's "grip". */
        ui_disc(d, x, y, radius - t, ui__alpha(UI__HANDLE, 44));
        ui_ring(d, x, y, radius - t - 1.5f, radius + 1.5f, UI__HALO);
        ui_ring(d, x, y, radius - t, radius, UI__HANDLE);
        ui_disc(d, x, y, 0.5f * t + 1.5f, UI__HALO);
        ui_disc(d, x, y, 0.5f * t, UI__HANDLE);
        return;
    }
    /* A pinned handle: a rounded square in another colour with a square
     * centre, so it reads as "held" even for colour-blind users. */
    float h = 0.9f * radius;
    ui_rect_t r = {x - h, y - h, 2.0f * h, 2.0f * h};
    ui_rect_t o = {r.x - 1.5f, r.y - 1.5f, r.w + 3.0f, r.h + 3.0f};
    ui_round_rect_fill(d, r, 0.3f * h, ui__alpha(UI__PINNED, 44));
    ui_round_rect_outline(d, o, 0.3f * h + 1.5f, t + 3.0f, UI__HALO);
    ui_round_rect_outline(d, r, 0.3f * h, t, UI__PINNED);
    float c = 0.5f * t + 1.0f;
    ui_rect_fill(d, (ui_rect_t){x - c - 1.5f, y - c - 1.5f, 2.0f * c + 3.0f, 2.0f * c + 3.0f},
                 UI__HALO);
    ui_rect_fill(d, (ui_rect_t){x - c, y - c, 2.0f * c, 2.0f * c}, UI__PINNED);
}

void ui_handle_pull_draw(ui_draw_t *d, float fx, float fy, float px, float py, float radius)
{
    if (!d || !isfinite(fx) || !isfinite(fy) || !isfinite(px) || !isfinite(py) || !isfinite(radius) ||
        !(radius > 0.0f))
        return;
    float dx = px - fx, dy = py - fy, l = sqrtf(dx * dx + dy * dy);
    if (l > radius) {
        /* From the ring's edge to the part: the pull the finger makes. */
        float sx = fx + dx * (radius / l), sy = fy + dy * (radius / l);
        float t = fmaxf(0.06f * radius, 1.5f);
        ui_line(d, sx, sy, px, py, t + 2.0f, UI__HALO);
        ui_line(d, sx, sy, px, py, t, ui__alpha(UI__HANDLE, 200));
        ui_disc(d, px, py, 1.5f * t + 1.5f, UI__HALO);
        ui_disc(d, px, py, 1.5f * t, UI__HANDLE);
    }
    ui_handle_draw(d, fx, fy, radius, false);
}
