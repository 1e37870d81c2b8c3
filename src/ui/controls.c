/* The novice's controls: names, the bottom bar layout, hit testing, the parts slider and drawing.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ui/ui_internal.h"

/* Layout units: pixels at a view height of 800 (UI_LAYOUT_REF_HEIGHT). */
#define REF_HEIGHT 800.0f
#define BTN_H 60.0f      /* >= 56 px at 800 (about 9 mm on a table-sized screen) */
#define MIN_BTN_PX 44.0f /* never below this many pixels on small views */
#define PAD 8.0f         /* bar edge to controls */
#define GAP 6.0f         /* between controls of a group */
#define GROUP_GAP 16.0f  /* between groups */
#define STATUS_H 24.0f   /* the status line under the controls */
#define BOTTOM 4.0f
#define CORNER 10.0f
#define LABEL_PX 19.0f
#define STATUS_PX 15.0f
#define MIN_PX 9.0f
#define MIN_BTN_W 88.0f
#define TEXT_PAD 14.0f
#define LAMP 12.0f /* the on/off lamp of a toggle */
#define LAMP_GAP 8.0f
#define SLIDER_W 296.0f
#define EDGE 1.5f
#define SHRINK_ONE_ROW 0.85f /* below this a single row is too cramped: two rows */

#define K_MIN 5u
#define K_MAX 9u
#define K_DEFAULT 7u

static const char *const names[UI_CONTROL_COUNT] = {
    "animation", "volume", "parts", "plain", "reset-parts", "reset", "pin", "record", "play", "export", "next-model",
};
static const char *const labels[UI_CONTROL_COUNT] = {
    "Animation", "Volume", "Parts", "Plain", "Reset parts", "Reset", "Pin", "Record", "Play", "Export", "Next model",
};
/* Visual groups: modes | view (parts, plain, reset parts) | pose | performance | model. */
static const int group_of[UI_CONTROL_COUNT] = {0, 0, 1, 1, 1, 2, 2, 3, 3, 3, 4};
/* The controls that show an on/off lamp. */
static const bool is_toggle[UI_CONTROL_COUNT] = {
    [UI_CONTROL_ANIMATION] = true, [UI_CONTROL_VOLUME] = true, [UI_CONTROL_PLAIN] = true,
    [UI_CONTROL_PIN] = true,       [UI_CONTROL_RECORD] = true, [UI_CONTROL_PLAY] = true,
};
/* Where a second row starts when one row does not fit. */
#define SECOND_ROW_FIRST UI_CONTROL_RESET

const char *ui_control_name(ui_control_t c)
{
    return (unsigned)c < UI_CONTROL_COUNT ? names[c] : "unknown";
}

int ui_control_from_name(const char *name)
{
    if (!name)
        return -1;
    for (int i = 0; i < UI_CONTROL_COUNT; i++)
        if (strcmp(names[i], name) == 0)
            return i;
    return -1;
}

/* ---- layout ---------------------------------------------------------------- */

static float natural_width(int c, float s)
{
    if (c == UI_CONTROL_PARTS)
        return SLIDER_W * s;
    float w = ui_text_width(LABEL_PX * s, labels[c]) + 2.0f * TEXT_PAD * s;
    if (is_toggle[c])
        w += (LAMP + LAMP_GAP) * s;
    return fmaxf(w, MIN_BTN_W * s);
}

/* Total width of controls [first, last) with the given gap between groups. */
static float row_width(const float *w, int first, int last, float s, float group_gap)
{
    float t = 0.0f;
    for (int c = first; c < last; c++) {
        t += w[c];
        if (c > first)
            t += (group_of[c] != group_of[c - 1] ? group_gap : GAP) * s;
    }
    return t;
}

/* Shrink factor for the widths so that the row fits `avail` (1 = fits as is);
 * group gaps fall back to plain gaps first. */
static float row_fit(const float *w, int first, int last, float s, float avail, float *group_gap)
{
    *group_gap = GROUP_GAP;
    if (row_width(w, first, last, s, GROUP_GAP) <= avail)
        return 1.0f;
    *group_gap = GAP;
    float total = row_width(w, first, last, s, GAP);
    if (total <= avail)
        return 1.0f;
    float sum = 0.0f;
    for (int c = first; c < last; c++)
        sum += w[c];
    float gaps = total - sum;
    return avail > gaps ? (avail - gaps) / sum : 0.0f;
}

static void place_row(ui_layout_t *l, const float *w, int first, int last, float s, float width,
                      float y, float h)
{
    float avail = width - 2.0f * PAD * s, group_gap;
    float f = row_fit(w, first, last, s, avail, &group_gap);
    float total = 0.0f;
    for (int c = first; c < last; c++) {
        total += w[c] * f;
        if (c > first)
            total += (group_of[c] != group_of[c - 1] ? group_gap : GAP) * s;
    }
    float x = 0.5f * (width - total);
    /* Whole-pixel edges: crisp outlines; the gaps (>= 4 px) keep rounded
     * neighbours apart. */
    float y0 = roundf(y), y1 = y0 + roundf(h);
    for (int c = first; c < last; c++) {
        if (c > first)
            x += (group_of[c] != group_of[c - 1] ? group_gap : GAP) * s;
        float x0 = roundf(x), x1 = roundf(x + w[c] * f);
        l->control[c] = (ui_rect_t){x0, y0, x1 - x0, y1 - y0};
        x += w[c] * f;
    }
}

static float bar_units(int rows)
{
    return PAD + (float)rows * BTN_H + (float)(rows - 1) * GAP + STATUS_H + BOTTOM;
}

void ui_layout_compute(ui_layout_t *l, uint32_t width, uint32_t height)
{
    if (!l)
        return;
    *l = (ui_layout_t){0};
    if (width == 0 || height == 0)
        return;
    float W = (float)width, H = (float)height;
    /* Scale with the view's shorter side (the height, on a landscape table),
     * keep small views tappable, and never let the bar take more than half
     * the view. */
    float s = fmaxf(fminf(W, H) / REF_HEIGHT, MIN_BTN_PX / BTN_H);
    float w[UI_CONTROL_COUNT], group_gap;
    for (int c = 0; c < UI_CONTROL_COUNT; c++)
        w[c] = natural_width(c, s);
    int rows = row_fit(w, 0, UI_CONTROL_COUNT, s, W - 2.0f * PAD * s, &group_gap) >= SHRINK_ONE_ROW
                   ? 1
                   : 2;
    float s_fit = 0.5f * H / bar_units(rows);
    if (s > s_fit) {
        s = s_fit;
        for (int c = 0; c < UI_CONTROL_COUNT; c++)
            w[c] = natural_width(c, s);
    }
    l->scale = s;
    float bar_h = roundf(bar_units(rows) * s);
    l->bar = (ui_rect_t){0.0f, H - bar_h, W, bar_h};
    float y = l->bar.y + PAD * s, h = BTN_H * s;
    if (rows == 1) {
        place_row(l, w, 0, UI_CONTROL_COUNT, s, W, y, h);
    } else {
        place_row(l, w, 0, SECOND_ROW_FIRST, s, W, y, h);
        place_row(l, w, SECOND_ROW_FIRST, UI_CONTROL_COUNT, s, W, y + h + GAP * s, h);
    }
}

int ui_layout_hit(const ui_layout_t *l, float x, float y)
{
    if (!l || !isfinite(x) || !isfinite(y))
        return -1;
    for (int c = 0; c < UI_CONTROL_COUNT; c++) {
        ui_rect_t r = l->control[c];
        if (x >= r.x && x < r.x + r.w && y >= r.y && y < r.y + r.h)
            return c;
    }
    return -1;
}

int ui_controls_hit(const ui_layout_t *l, const ui_controls_state_t *s, float x, float y)
{
    int c = ui_layout_hit(l, x, y);
    return c >= 0 && s && !s->enabled[c] ? -1 : c;
}

/* One label size for every control, so that a squeezed row does not mix
 * sizes: the largest at which every label fits its control. */
static float label_px(const ui_layout_t *l)
{
    float s = l->scale, px = LABEL_PX * s;
    for (int c = 0; c < UI_CONTROL_COUNT; c++) {
        ui_rect_t r = l->control[c];
        if (c == UI_CONTROL_PARTS) {
            float pad = fminf(TEXT_PAD * s, 0.06f * r.w);
            /* The label takes at most 40% of the slider so the track stays usable. */
            px = fminf(px, ui__text_fit_px("Parts 9", LABEL_PX * s, 0.4f * r.w - pad, MIN_PX));
        } else {
            float lamp_w = is_toggle[c] ? (LAMP + LAMP_GAP) * s : 0.0f;
            px = fminf(px, ui__text_fit_px(labels[c], LABEL_PX * s,
                                           r.w - 0.8f * TEXT_PAD * s - lamp_w, MIN_PX));
        }
    }
    return px;
}

/* ---- the parts slider -------------------------------------------------------
 * [ Parts 7 |  o---o---O---o---o  ]: the label on the left, then the track
 * with one stop per k; the digits of the stops under it. */
typedef struct slider_geom {
    float label_x, label_px;
    float t0, t1; /* x of the k = 5 and k = 9 stops */
    float ty;     /* the track's y */
    float knob;   /* knob radius */
    float digit_px, digit_baseline;
} slider_geom_t;

static void slider_geom(const ui_layout_t *l, slider_geom_t *g)
{
    ui_rect_t r = l->control[UI_CONTROL_PARTS];
    float s = l->scale;
    g->knob = 0.2f * r.h;
    float pad = fminf(TEXT_PAD * s, 0.06f * r.w);
    g->label_x = r.x + pad;
    g->label_px = label_px(l);
    float lw = ui_text_width(g->label_px, "Parts 9");
    g->t0 = g->label_x + lw + pad + g->knob;
    g->t1 = r.x + r.w - pad - g->knob;
    if (g->t1 < g->t0)
        g->t1 = g->t0;
    g->ty = r.y + 0.42f * r.h;
    g->digit_px = fmaxf(0.22f * r.h, MIN_PX);
    g->digit_baseline = r.y + 0.88f * r.h;
}

uint32_t ui_parts_slider_value(const ui_layout_t *l, float x)
{
    if (!l || !isfinite(x))
        return K_DEFAULT;
    slider_geom_t g;
    slider_geom(l, &g);
    if (!(g.t1 > g.t0))
        return K_DEFAULT;
    float t = (x - g.t0) / (g.t1 - g.t0) * (float)(K_MAX - K_MIN);
    if (t <= 0.0f)
        return K_MIN;
    if (t >= (float)(K_MAX - K_MIN))
        return K_MAX;
    return K_MIN + (uint32_t)floorf(t + 0.5f);
}

static float stop_x(const slider_geom_t *g, uint32_t k)
{
    return g->t0 + (g->t1 - g->t0) * (float)(k - K_MIN) / (float)(K_MAX - K_MIN);
}

static void draw_slider(ui_draw_t *d, const ui_layout_t *l, const ui_controls_state_t *st)
{
    ui_rect_t r = l->control[UI_CONTROL_PARTS];
    float s = l->scale;
    bool en = st->enabled[UI_CONTROL_PARTS];
    uint32_t k = st->parts_k < K_MIN ? K_MIN : st->parts_k > K_MAX ? K_MAX : st->parts_k;
    slider_geom_t g;
    slider_geom(l, &g);
    ui_color_t text = en ? UI__BTN_TEXT : UI__OFF_TEXT;
    ui_color_t track = en ? UI__TRACK : UI__OFF_EDGE;
    ui_color_t lit = en ? UI__ACCENT : UI__OFF_TEXT;
    ui_round_rect_fill(d, r, CORNER * s, en ? UI__BTN : UI__OFF_FILL);
    ui_round_rect_outline(d, r, CORNER * s, EDGE * s, en ? UI__BTN_EDGE : UI__OFF_EDGE);

    char label[16];
    snprintf(label, sizeof label, "Parts %u", (unsigned)k);
    ui_text(d, g.label_x, r.y + 0.5f * (r.h + ui__cap_height(g.label_px)), g.label_px, label, text);

    float kx = stop_x(&g, k), tw = fmaxf(4.0f * s, 2.0f);
    ui_line(d, g.t0, g.ty, g.t1, g.ty, tw, track);
    if (kx > g.t0)
        ui_line(d, g.t0, g.ty, kx, g.ty, tw, lit);
    for (uint32_t i = K_MIN; i <= K_MAX; i++) {
        float x = stop_x(&g, i);
        ui_disc(d, x, g.ty, 0.3f * g.knob, i <= k ? lit : track);
        char digit[2] = {(char)('0' + i), 0};
        float dw = ui_text_width(g.digit_px, digit);
        ui_text(d, x - 0.5f * dw, g.digit_baseline, g.digit_px, digit,
                i == k ? text : (en ? UI__TRACK : UI__OFF_EDGE));
    }
    /* While the parts are being prepared the knob is hollow: k is chosen but
     * not shown yet. */
    ui_disc(d, kx, g.ty, g.knob + 1.5f * s, UI__HALO);
    if (st->parts_pending) {
        ui_ring(d, kx, g.ty, g.knob - 3.0f * s, g.knob, lit);
    } else {
        ui_disc(d, kx, g.ty, g.knob, lit);
        ui_disc(d, kx, g.ty, 0.35f * g.knob, en ? UI__ACCENT_TEXT : UI__OFF_FILL);
    }
}

/* ---- buttons ------------------------------------------------------------------ */

static void draw_button(ui_draw_t *d, const ui_layout_t *l, const ui_controls_state_t *st, int c,
                        float px)
{
    ui_rect_t r = l->control[c];
    float s = l->scale;
    bool en = st->enabled[c], on = st->on[c];
    ui_color_t fill = UI__BTN, edge = UI__BTN_EDGE, text = UI__BTN_TEXT, lamp = UI__BTN_TEXT;
    if (c == UI_CONTROL_RECORD)
        lamp = UI__RECORD;
    if (on) {
        fill = c == UI_CONTROL_RECORD ? UI__RECORD : UI__ACCENT;
        edge = fill;
        text = c == UI_CONTROL_RECORD ? UI__BTN_TEXT : UI__ACCENT_TEXT;
        lamp = text;
    }
    if (!en) {
        fill = UI__OFF_FILL;
        edge = UI__OFF_EDGE;
        text = lamp = UI__OFF_TEXT;
    }
    ui_round_rect_fill(d, r, CORNER * s, fill);
    ui_round_rect_outline(d, r, CORNER * s, EDGE * s, edge);

    /* Lamp + label, centred together. */
    float lamp_w = is_toggle[c] ? (LAMP + LAMP_GAP) * s : 0.0f;
    float tw = ui_text_width(px, labels[c]);
    float x = r.x + 0.5f * (r.w - tw - lamp_w), cy = r.y + 0.5f * r.h;
    if (is_toggle[c]) {
        float lr = 0.5f * LAMP * s;
        if (on)
            ui_disc(d, x + lr, cy, lr, lamp);
        else
            ui_ring(d, x + lr, cy, lr - fmaxf(2.0f * s, 1.5f), lr, lamp);
        x += lamp_w;
    }
    ui_text(d, x, cy + 0.5f * ui__cap_height(px), px, labels[c], text);
}

void ui_controls_draw(ui_draw_t *d, const ui_layout_t *l, const ui_controls_state_t *s)
{
    if (!d || !l || !s || !(l->bar.w > 0.0f))
        return;
    float k = l->scale;
    ui_rect_fill(d, l->bar, UI__BAR);
    float px = label_px(l);
    for (int c = 0; c < UI_CONTROL_COUNT; c++) {
        if (c == UI_CONTROL_PARTS)
            draw_slider(d, l, s);
        else
            draw_button(d, l, s, c, px);
    }
    const char *status = s->status;
    if ((!status || !*status) && s->parts_pending)
        status = "Preparing parts\xE2\x80\xA6";
    if (status && *status) {
        /* Aligned with the leftmost control, vertically centred in the strip
         * under the controls. */
        float x = l->bar.w;
        for (int c = 0; c < UI_CONTROL_COUNT; c++)
            x = fminf(x, l->control[c].x);
        float spx = ui__text_fit_px(status, STATUS_PX * k, l->bar.w - x - PAD * k, MIN_PX);
        float band = l->bar.y + l->bar.h - (STATUS_H + BOTTOM) * k;
        float baseline = band + 0.5f * (STATUS_H * k + ui__cap_height(spx));
        ui_text(d, x, baseline, spx, status, UI__STATUS_TEXT);
    }
}
