/* The 2D user interface, pure: a draw list of overlay triangles (shapes and
 * text in a font baked at build time), the on-screen controls (layout, hit
 * testing, drawing) and the drawing of the Arcball widget and the handles.
 * No Vulkan, no ECS: systems/ui.c hands the list to the renderer. */
#ifndef MT_UI_UI_H
#define MT_UI_UI_H

#include <stdbool.h>
#include <stdint.h>

#include "core/error.h"
#include "input/arcball.h"
#include "render/render.h" /* render_overlay_vertex_t only: the GPU's vertex format */

/* ---- draw list ------------------------------------------------------------
 * Pixels from the top-left, y down. Colours are sRGB display bytes with
 * straight alpha. The list never reallocates after ui_draw_init: a shape that
 * does not fit is dropped whole and `overflow` is set (the frame still draws). */
typedef struct ui_draw {
    render_overlay_vertex_t *v;
    uint32_t count, cap;
    bool overflow;
} ui_draw_t;

typedef struct ui_color {
    uint8_t r, g, b, a;
} ui_color_t;

typedef struct ui_rect {
    float x, y, w, h;
} ui_rect_t;

/* cap = 0: RENDER_OVERLAY_MAX_VERTICES. Returns 0 or MT_ERR_NOMEM. */
int ui_draw_init(ui_draw_t *d, uint32_t cap);
void ui_draw_free(ui_draw_t *d);
void ui_draw_clear(ui_draw_t *d);

void ui_rect_fill(ui_draw_t *d, ui_rect_t r, ui_color_t c);
void ui_round_rect_fill(ui_draw_t *d, ui_rect_t r, float radius, ui_color_t c);
void ui_round_rect_outline(ui_draw_t *d, ui_rect_t r, float radius, float width, ui_color_t c);
void ui_disc(ui_draw_t *d, float cx, float cy, float radius, ui_color_t c);
/* Annulus between r_inner and r_outer. */
void ui_ring(ui_draw_t *d, float cx, float cy, float r_inner, float r_outer, ui_color_t c);
void ui_line(ui_draw_t *d, float x0, float y0, float x1, float y1, float width, ui_color_t c);
/* Shaft from (x0, y0) to (x1, y1) with a head of length `head` at (x1, y1). */
void ui_arrow(ui_draw_t *d, float x0, float y0, float x1, float y1, float width, float head, ui_color_t c);

/* ---- text -----------------------------------------------------------------
 * One font (DejaVu Sans from Debian's fonts-dejavu-core, baked by
 * scripts/bake_font.c at build time into a 32 px-per-em coverage atlas,
 * plain coverage, not an SDF). Strings are UTF-8: printable ASCII and U+2026
 * '…' are in the font, any other code point (or malformed byte) draws as one
 * '?'. No kerning: a width is the sum of the glyph advances. `px` is the
 * font size in pixels (the em height). A string is one shape: drawn whole or
 * dropped (overflow), and its width is returned either way. */
typedef struct ui_font_atlas {
    const uint8_t *alpha;
    uint32_t width, height;
} ui_font_atlas_t;

ui_font_atlas_t ui_font_atlas(void);
/* Draws `s` with its baseline at y; returns the advance width in pixels. */
float ui_text(ui_draw_t *d, float x, float baseline, float px, const char *s, ui_color_t c);
float ui_text_width(float px, const char *s);
/* Centred in `r` horizontally and vertically (by cap height). */
void ui_text_centered(ui_draw_t *d, ui_rect_t r, float px, const char *s, ui_color_t c);

/* ---- controls -------------------------------------------------------------
 * The novice's controls (DESIGN §5, issue 6 §8): large touch targets with
 * text labels. Replay scripts and taps use the same names. */
typedef enum ui_control {
    UI_CONTROL_ANIMATION,
    UI_CONTROL_VOLUME,
    UI_CONTROL_PARTS, /* slider, k = 5..9 */
    UI_CONTROL_PLAIN, /* the plain model: no textures, colours or materials */
    UI_CONTROL_RESET_PARTS, /* drops the model's part edits (issue 14): the automatic parts again */
    UI_CONTROL_RESET,
    UI_CONTROL_PIN,
    UI_CONTROL_RECORD,
    UI_CONTROL_PLAY,
    UI_CONTROL_EXPORT,
    UI_CONTROL_NEXT,  /* next model */
    UI_CONTROL_COUNT,
} ui_control_t;

/* "animation", "volume", "parts", "plain", "reset-parts", "reset", "pin", "record", "play",
 * "export", "next-model" (the replay script names);
 * "unknown" for a value out of range. */
const char *ui_control_name(ui_control_t c);
/* Exact (lower-case) names; -1 for an unknown name or NULL. */
int ui_control_from_name(const char *name);

/* What the controls show. Note that a zeroed struct shows everything
 * disabled: set `enabled` for the controls that work now. */
typedef struct ui_controls_state {
    bool on[UI_CONTROL_COUNT];      /* toggles lit (animation, volume, plain, pin, record, play) */
    bool enabled[UI_CONTROL_COUNT]; /* false: drawn greyed, taps ignored */
    uint32_t parts_k;               /* 5..9 */
    bool parts_pending;             /* the parts are still being prepared */
    const char *status;             /* one line under the controls (may be NULL; NULL while
                                       parts_pending shows "Preparing parts…") */
} ui_controls_state_t;

typedef struct ui_layout {
    ui_rect_t control[UI_CONTROL_COUNT];
    ui_rect_t bar;    /* the panel behind the controls */
    float scale;      /* pixels per layout unit (label size follows it) */
} ui_layout_t;

/* A bar along the bottom edge for a view of width×height pixels; every
 * touch target is at least ~9 mm on a 1280×800 table-sized screen (60 px
 * high there) and scales with the view's shorter side (the height when
 * landscape), never below 44 px, the bar never over half the view. One row
 * when it fits (1280 wide does), else two rows (640×480, portrait); labels
 * shrink together to fit squeezed controls. A zero size gives an empty layout. */
void ui_layout_compute(ui_layout_t *l, uint32_t width, uint32_t height);
/* The control under pixel (x, y), or -1. */
int ui_layout_hit(const ui_layout_t *l, float x, float y);
/* As ui_layout_hit, but -1 also for a control that `s` shows disabled
 * (s may be NULL: all enabled). */
int ui_controls_hit(const ui_layout_t *l, const ui_controls_state_t *s, float x, float y);
/* The slider's k (5..9) at pixel x: the nearest stop, clamped (left of the
 * track 5, right of it 9); 7 for a non-finite x. */
uint32_t ui_parts_slider_value(const ui_layout_t *l, float x);
void ui_controls_draw(ui_draw_t *d, const ui_layout_t *l, const ui_controls_state_t *s);

/* ---- the timeline ------------------------------------------------------------
 * The strip of Record / Play (DESIGN §6) just above the control bar, shown
 * while a recording exists: [Play/Pause] [time] [track: one lane per layer,
 * the playhead] [Remove layer N]. Every target is as tall as the bar's
 * buttons (>= 44 px); a finger on the track scrubs. It lies over the 3D view
 * (the camera does not move when it appears, so recorded touches keep their
 * meaning). */
#define UI_TIMELINE_MAX_LANES 16u

typedef enum ui_timeline_part {
    UI_TIMELINE_PLAY,   /* play / pause */
    UI_TIMELINE_TRACK,  /* scrub */
    UI_TIMELINE_REMOVE, /* remove the newest layer */
    UI_TIMELINE_STRIP,  /* the panel around them (absorbs the touch) */
} ui_timeline_part_t;

typedef struct ui_timeline_layout {
    ui_rect_t strip, play, label, track, remove;
    float scale;
} ui_timeline_layout_t;

typedef struct ui_timeline_state {
    double time_s, length_s;   /* the playhead and the recording's length, seconds from its start */
    bool playing, recording;   /* Play lit / the newest lane is the take in progress */
    uint32_t lane_count;       /* layers (the take included while recording) */
    double lane_start_s[UI_TIMELINE_MAX_LANES], lane_end_s[UI_TIMELINE_MAX_LANES];
    bool can_remove;           /* the Remove button works now */
    uint32_t remove_layer;     /* the layer number it names (the newest) */
} ui_timeline_state_t;

/* The strip above `bar` (ui_layout_compute's) in a width×height view; an
 * empty bar gives an empty layout. */
void ui_timeline_layout(ui_timeline_layout_t *t, const ui_layout_t *bar, uint32_t width, uint32_t height);
/* The part under pixel (x, y), or -1 outside the strip. */
int ui_timeline_hit(const ui_timeline_layout_t *t, float x, float y);
/* The time (s, 0 .. length_s) under pixel column x of the track (clamped). */
double ui_timeline_time_at(const ui_timeline_layout_t *t, float x, double length_s);
void ui_timeline_draw(ui_draw_t *d, const ui_timeline_layout_t *t, const ui_timeline_state_t *s);

/* ---- widget and handles ----------------------------------------------------
 * The Arcball widget of input/arcball.h drawn at its centre in a view of
 * width×height pixels: inner circle, dead ring, translation ring, z strip;
 * `active` lights the zone a finger is using; when `arrow` is set, an arrow
 * from the anchor (ax, ay) to the finger (fx, fy) shows the translation
 * velocity (touch coordinates [0,1]²). */
typedef struct ui_widget_look {
    arcball_zone_t active;
    bool arrow;
    float ax, ay, fx, fy;
    bool strip_marker; /* a marker at fy on the z strip */
} ui_widget_look_t;

void ui_widget_draw(ui_draw_t *d, const arcball_t *w, uint32_t width, uint32_t height,
                    const ui_widget_look_t *look);
/* A handle: a ring of `radius` pixels with a centre dot at pixel (x, y);
 * pinned handles are a rounded square in another colour. */
void ui_handle_draw(ui_draw_t *d, float x, float y, float radius, bool pinned);
/* A held handle whose part lags its finger (a soft handle past reach): the
 * ring at the finger (fx, fy) and, when the part's grabbed point (px, py) is
 * outside it, a thin line from the ring to a dot there, so the visitor sees
 * the pull (issue 13). Pixels. */
void ui_handle_pull_draw(ui_draw_t *d, float fx, float fy, float px, float py, float radius);

#endif
