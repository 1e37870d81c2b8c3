/* The Record / Play timeline strip above the control bar: layout, hit testing and drawing (see ui.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ui/ui_internal.h"

/* Layout units: pixels at a view height of 800, times the bar's scale. */
#define PAD 8.0f
#define GAP 8.0f
#define ROW_OF_BUTTON 0.8f /* the row is this much of a bar button's height */
#define MIN_ROW_PX 44.0f
#define CORNER 10.0f
#define TEXT_PX 17.0f
#define MIN_PX 9.0f
#define LANE_GAP 2.0f
#define EDGE 1.5f

#define LABEL_SAMPLE "888.8 / 888.8 s"
#define REMOVE_SAMPLE "Remove layer 16"

static const ui_color_t lane_colors[] = {
    UI__RGBA(86, 196, 235, 255),  /* accent blue */
    UI__RGBA(255, 184, 77, 255),  /* orange */
    UI__RGBA(140, 214, 120, 255), /* green */
    UI__RGBA(200, 150, 255, 255), /* violet */
    UI__RGBA(240, 98, 160, 255),  /* pink */
    UI__RGBA(250, 230, 110, 255), /* yellow */
};
#define LANE_COLORS (sizeof lane_colors / sizeof lane_colors[0])

void ui_timeline_layout(ui_timeline_layout_t *t, const ui_layout_t *bar, uint32_t width, uint32_t height)
{
    if (!t)
        return;
    *t = (ui_timeline_layout_t){0};
    if (!bar || !(bar->bar.h > 0.0f) || width == 0 || height == 0)
        return;
    float s = bar->scale, W = (float)width;
    float btn_h = bar->control[0].h > 0.0f ? bar->control[0].h : 60.0f * s;
    float h = roundf(fmaxf(ROW_OF_BUTTON * btn_h, MIN_ROW_PX));
    float pad = roundf(PAD * s), gap = roundf(GAP * s);
    float strip_h = h + 2.0f * pad;
    t->scale = s;
    t->strip = (ui_rect_t){0.0f, bar->bar.y - strip_h, W, strip_h};
    float y = t->strip.y + pad, x = pad;
    float px = TEXT_PX * s;
    t->play = (ui_rect_t){x, y, roundf(1.5f * h), h};
    x += t->play.w + gap;
    float label_w = roundf(ui_text_width(px, LABEL_SAMPLE) + 8.0f * s);
    float remove_w = roundf(ui_text_width(px, REMOVE_SAMPLE) + 0.6f * h + 3.0f * gap);
    /* A narrow view squeezes the label and the button before the track goes below a third. */
    float avail = W - x - pad - 2.0f * gap;
    float fixed = label_w + remove_w;
    if (avail - fixed < avail / 3.0f) {
        float f = fmaxf(0.0f, (avail * 2.0f / 3.0f) / fixed);
        label_w = roundf(label_w * f);
        remove_w = roundf(remove_w * f);
    }
    t->label = (ui_rect_t){x, y, label_w, h};
    x += label_w + gap;
    float track_w = fmaxf(0.0f, W - pad - remove_w - gap - x);
    t->track = (ui_rect_t){x, y, roundf(track_w), h};
    x += t->track.w + gap;
    t->remove = (ui_rect_t){x, y, remove_w, h};
}

static bool inside(ui_rect_t r, float x, float y) { return x >= r.x && x < r.x + r.w && y >= r.y && y < r.y + r.h; }

int ui_timeline_hit(const ui_timeline_layout_t *t, float x, float y)
{
    if (!t || !(t->strip.h > 0.0f) || !isfinite(x) || !isfinite(y))
        return -1;
    if (inside(t->play, x, y))
        return UI_TIMELINE_PLAY;
    if (inside(t->track, x, y))
        return UI_TIMELINE_TRACK;
    if (inside(t->remove, x, y))
        return UI_TIMELINE_REMOVE;
    return inside(t->strip, x, y) ? UI_TIMELINE_STRIP : -1;
}

/* The usable span of the track: inset so that the playhead's knob stays inside. */
static void track_span(const ui_timeline_layout_t *t, float *x0, float *x1)
{
    float inset = 0.25f * t->track.h;
    *x0 = t->track.x + inset;
    *x1 = t->track.x + t->track.w - inset;
    if (*x1 < *x0)
        *x1 = *x0;
}

double ui_timeline_time_at(const ui_timeline_layout_t *t, float x, double length_s)
{
    if (!t || !isfinite(x) || !(length_s > 0.0))
        return 0.0;
    float x0, x1;
    track_span(t, &x0, &x1);
    if (!(x1 > x0))
        return 0.0;
    double f = ((double)x - x0) / (double)(x1 - x0);
    return length_s * (f < 0.0 ? 0.0 : f > 1.0 ? 1.0 : f);
}

static float time_x(const ui_timeline_layout_t *t, double time_s, double length_s)
{
    float x0, x1;
    track_span(t, &x0, &x1);
    double f = length_s > 0.0 ? time_s / length_s : 0.0;
    f = f < 0.0 ? 0.0 : f > 1.0 ? 1.0 : f;
    return x0 + (float)f * (x1 - x0);
}

static void draw_play(ui_draw_t *d, const ui_timeline_layout_t *t, const ui_timeline_state_t *st)
{
    ui_rect_t r = t->play;
    float s = t->scale;
    bool lit = st->playing || st->recording;
    ui_color_t fill = st->recording ? UI__RECORD : st->playing ? UI__ACCENT : UI__BTN;
    ui_color_t ink = st->playing && !st->recording ? UI__ACCENT_TEXT : UI__BTN_TEXT;
    ui_round_rect_fill(d, r, CORNER * s, fill);
    ui_round_rect_outline(d, r, CORNER * s, EDGE * s, lit ? fill : UI__BTN_EDGE);
    float cx = r.x + 0.5f * r.w, cy = r.y + 0.5f * r.h, a = 0.22f * r.h;
    if (lit) { /* pause: two bars */
        float bw = 0.3f * a;
        ui_rect_fill(d, (ui_rect_t){cx - 0.9f * a, cy - a, 2.0f * bw, 2.0f * a}, ink);
        ui_rect_fill(d, (ui_rect_t){cx + 0.9f * a - 2.0f * bw, cy - a, 2.0f * bw, 2.0f * a}, ink);
    } else { /* play: a triangle pointing right */
        ui__triangle(d, cx - 0.75f * a, cy - a, cx - 0.75f * a, cy + a, cx + a, cy, ink);
    }
}

static void draw_track(ui_draw_t *d, const ui_timeline_layout_t *t, const ui_timeline_state_t *st)
{
    ui_rect_t r = t->track;
    float s = t->scale;
    if (!(r.w > 0.0f))
        return;
    ui_round_rect_fill(d, r, CORNER * s, UI__RGBA(34, 37, 43, 235));
    ui_round_rect_outline(d, r, CORNER * s, EDGE * s, UI__BTN_EDGE);
    float x0, x1;
    track_span(t, &x0, &x1);
    /* Second ticks along the bottom (every 5 s when they would crowd). */
    double len = st->length_s > 0.0 ? st->length_s : 0.0;
    double every = len / 1.0 > (double)(x1 - x0) / (10.0 * s) ? 5.0 : 1.0;
    for (double sec = every; sec < len; sec += every) {
        float x = time_x(t, sec, len);
        ui_line(d, x, r.y + r.h - 7.0f * s, x, r.y + r.h - 2.0f * s, fmaxf(1.0f, 1.2f * s), UI__TRACK);
    }
    /* One lane per layer, oldest at the top. */
    uint32_t n = st->lane_count > UI_TIMELINE_MAX_LANES ? UI_TIMELINE_MAX_LANES : st->lane_count;
    if (n) {
        float top = r.y + 0.2f * r.h, bottom = r.y + r.h - 0.28f * r.h;
        float lane_h = fminf(8.0f * s, ((bottom - top) - (float)(n - 1) * LANE_GAP * s) / (float)n);
        lane_h = fmaxf(lane_h, 1.5f);
        float total = (float)n * lane_h + (float)(n - 1) * LANE_GAP * s;
        float y = top + 0.5f * ((bottom - top) - total);
        for (uint32_t i = 0; i < n; i++) {
            bool take = st->recording && i == n - 1;
            ui_color_t c = take ? UI__RECORD : lane_colors[i % LANE_COLORS];
            float a = time_x(t, st->lane_start_s[i], len), b = time_x(t, st->lane_end_s[i], len);
            if (b - a < lane_h)
                b = a + lane_h;
            ui_round_rect_fill(d, (ui_rect_t){a, y, b - a, lane_h}, 0.5f * lane_h, c);
            y += lane_h + LANE_GAP * s;
        }
    }
    /* The playhead: a line across the track and a knob on top. */
    float px = time_x(t, st->time_s, len);
    float lw = fmaxf(2.0f, 2.5f * s);
    ui_line(d, px, r.y + 3.0f * s, px, r.y + r.h - 3.0f * s, lw + 2.0f * s, UI__HALO);
    ui_line(d, px, r.y + 3.0f * s, px, r.y + r.h - 3.0f * s, lw, UI__BTN_TEXT);
    ui_disc(d, px, r.y + 0.12f * r.h, 0.12f * r.h + 1.5f * s, UI__HALO);
    ui_disc(d, px, r.y + 0.12f * r.h, 0.12f * r.h, st->recording ? UI__RECORD : UI__BTN_TEXT);
}

static void draw_remove(ui_draw_t *d, const ui_timeline_layout_t *t, const ui_timeline_state_t *st, float px)
{
    ui_rect_t r = t->remove;
    float s = t->scale;
    if (!(r.w > 0.0f))
        return;
    bool en = st->can_remove;
    ui_round_rect_fill(d, r, CORNER * s, en ? UI__BTN : UI__OFF_FILL);
    ui_round_rect_outline(d, r, CORNER * s, EDGE * s, en ? UI__BTN_EDGE : UI__OFF_EDGE);
    char label[32];
    if (st->remove_layer)
        snprintf(label, sizeof label, "Remove layer %u", (unsigned)st->remove_layer);
    else
        snprintf(label, sizeof label, "Remove layer");
    ui_color_t ink = en ? UI__BTN_TEXT : UI__OFF_TEXT;
    /* An X, then the label, centred together. */
    float xs = 0.24f * r.h, gap = 0.5f * xs;
    float tpx = ui__text_fit_px(label, px, r.w - xs - gap - 12.0f * s, MIN_PX);
    float tw = ui_text_width(tpx, label);
    float x = r.x + 0.5f * (r.w - xs - gap - tw), cy = r.y + 0.5f * r.h;
    float lw = fmaxf(1.5f, 2.2f * s);
    ui_line(d, x, cy - 0.5f * xs, x + xs, cy + 0.5f * xs, lw, en ? UI__RECORD : ink);
    ui_line(d, x, cy + 0.5f * xs, x + xs, cy - 0.5f * xs, lw, en ? UI__RECORD : ink);
    ui_text(d, x + xs + gap, cy + 0.5f * ui__cap_height(tpx), tpx, label, ink);
}

void ui_timeline_draw(ui_draw_t *d, const ui_timeline_layout_t *t, const ui_timeline_state_t *st)
{
    if (!d || !t || !st || !(t->strip.h > 0.0f))
        return;
    float s = t->scale;
    ui_rect_fill(d, t->strip, UI__RGBA(20, 22, 26, 190));
    draw_play(d, t, st);
    float px = TEXT_PX * s;
    char label[48];
    if (st->recording)
        snprintf(label, sizeof label, "REC %.1f s", st->time_s);
    else
        snprintf(label, sizeof label, "%.1f / %.1f s", st->time_s, st->length_s);
    if (t->label.w > 0.0f) {
        float lpx = ui__text_fit_px(label, px, t->label.w, MIN_PX);
        ui_text(d, t->label.x, t->label.y + 0.5f * (t->label.h + ui__cap_height(lpx)), lpx, label,
                st->recording ? UI__RECORD : UI__STATUS_TEXT);
    }
    draw_track(d, t, st);
    draw_remove(d, t, st, px);
}
