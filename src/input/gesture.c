/* Gesture recogniser: per-slot tap, double tap and drag state (thesis §3.4.2). */
#include "input/gesture.h"

#include <math.h>
#include <string.h>

#define DEFAULT_TAP_TIME 0.25
#define DEFAULT_DOUBLE_TAP_TIME 0.3
#define DEFAULT_SLOP_RADIUS 0.012f
#define DEFAULT_DOUBLE_TAP_RADIUS 0.04f
#define DEFAULT_ASPECT 1.0f

static int check_field(double v, const char *name, mt_diag_t *diag)
{
    if (!isfinite(v) || v < 0.0)
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "gesture_desc_t.%s is %g: expected a finite value >= 0 (0 = default)",
                           name, v);
    return 0;
}

int gesture_init(gesture_t *g, const gesture_desc_t *desc, mt_diag_t *diag)
{
    if (!g)
        return mt_diag_set(diag, MT_ERR_INVALID, "gesture_init: the recogniser pointer is NULL");
    gesture_desc_t d = {0};
    if (desc)
        d = *desc;
    int rc;
    if ((rc = check_field(d.tap_time, "tap_time", diag)) ||
        (rc = check_field(d.double_tap_time, "double_tap_time", diag)) ||
        (rc = check_field(d.slop_radius, "slop_radius", diag)) ||
        (rc = check_field(d.double_tap_radius, "double_tap_radius", diag)) ||
        (rc = check_field(d.aspect, "aspect", diag)))
        return rc;
    /* All defaults are resolved here and nowhere else. */
    if (d.tap_time == 0.0)
        d.tap_time = DEFAULT_TAP_TIME;
    if (d.double_tap_time == 0.0)
        d.double_tap_time = DEFAULT_DOUBLE_TAP_TIME;
    if (d.slop_radius == 0.0f)
        d.slop_radius = DEFAULT_SLOP_RADIUS;
    if (d.double_tap_radius == 0.0f)
        d.double_tap_radius = DEFAULT_DOUBLE_TAP_RADIUS;
    if (d.aspect == 0.0f)
        d.aspect = DEFAULT_ASPECT;
    memset(g, 0, sizeof *g);
    g->desc = d;
    return 0;
}

/* Isotropic distance in view heights (see gesture_desc_t). */
static float dist(const gesture_t *g, float x0, float y0, float x1, float y1)
{
    float dx = (x1 - x0) * g->desc.aspect, dy = y1 - y0;
    return sqrtf(dx * dx + dy * dy);
}

/* Clamps time to the latest seen so that durations are never negative. */
static double clamp_time(gesture_t *g, double t)
{
    if (!g->have_time) {
        if (!isfinite(t))
            t = 0.0;
        g->now = t;
        g->have_time = 1;
    } else if (isfinite(t) && t > g->now) {
        g->now = t;
    }
    return g->now;
}

static gesture_event_t *emit(gesture_event_t *out, size_t *n, gesture_type_t type, uint32_t slot,
                             const gesture__slot_t *s, double t)
{
    gesture_event_t *e = &out[(*n)++];
    memset(e, 0, sizeof *e);
    e->type = type;
    e->slot = slot;
    e->x = s->x;
    e->y = s->y;
    e->down_x = s->down_x;
    e->down_y = s->down_y;
    e->time = t;
    return e;
}

static void end_slot(gesture__slot_t *s) { memset(s, 0, sizeof *s); }

/* Remembers a tap as a double-tap candidate, replacing an expired entry or the oldest. */
static void remember_tap(gesture_t *g, uint32_t slot, const gesture__slot_t *s)
{
    size_t pick = 0;
    for (size_t i = 0; i < INPUT_MAX_SLOTS; i++) {
        if (!g->taps[i].valid) {
            pick = i;
            break;
        }
        if (g->taps[i].down_time < g->taps[pick].down_time)
            pick = i;
    }
    g->taps[pick] = (gesture__tap_t){1, slot, s->down_x, s->down_y, s->down_time};
}

/* The nearest tap whose DOWN is within double_tap_time and double_tap_radius of
 * this down; expired taps are dropped on the way so no state lingers. */
static gesture__tap_t *find_tap(gesture_t *g, float x, float y, double t)
{
    gesture__tap_t *best = NULL;
    float best_d = 0.0f;
    for (size_t i = 0; i < INPUT_MAX_SLOTS; i++) {
        gesture__tap_t *tp = &g->taps[i];
        if (!tp->valid)
            continue;
        if (t - tp->down_time > g->desc.double_tap_time) {
            tp->valid = 0;
            continue;
        }
        float d = dist(g, tp->x, tp->y, x, y);
        if (d <= g->desc.double_tap_radius && (!best || d < best_d)) {
            best = tp;
            best_d = d;
        }
    }
    return best;
}

int gesture_feed(gesture_t *g, const input_event_t *ev, gesture_event_t *out, size_t cap,
                 size_t *n_out)
{
    if (!g || !ev || !out || !n_out)
        return MT_ERR_INVALID;
    *n_out = 0;
    if (cap < GESTURE_MAX_EVENTS_PER_FEED)
        return MT_ERR_LIMIT;
    double t = clamp_time(g, ev->time);
    if (ev->type == INPUT_FRAME)
        return 0;
    if (ev->slot >= INPUT_MAX_SLOTS) {
        g->ignored++;
        return 0;
    }
    uint32_t slot = ev->slot;
    gesture__slot_t *s = &g->slots[slot];
    size_t n = 0;

    switch (ev->type) {
    case INPUT_DOWN: {
        if (!isfinite(ev->x) || !isfinite(ev->y)) {
            g->ignored++;
            break;
        }
        if (s->active) {
            /* Down twice: the device lost the UP. Close the old touch as cancelled
             * so the app keeps its one-RELEASE-or-CANCEL-per-touch invariant. */
            g->ignored++;
            emit(out, &n, GESTURE_CANCEL, slot, s, t);
            end_slot(s);
        }
        s->active = 1;
        s->x = s->down_x = ev->x;
        s->y = s->down_y = ev->y;
        s->down_time = t;
        emit(out, &n, GESTURE_TOUCH_DOWN, slot, s, t);
        gesture__tap_t *tp = find_tap(g, ev->x, ev->y, t);
        if (tp) {
            gesture_event_t *e = emit(out, &n, GESTURE_DOUBLE_TAP, slot, s, t);
            e->first_slot = tp->slot;
            e->first_x = tp->x;
            e->first_y = tp->y;
            tp->valid = 0; /* a tap takes part in one double tap at most */
            s->consumed = 1;
        }
        break;
    }
    case INPUT_MOTION:
        if (!s->active || !isfinite(ev->x) || !isfinite(ev->y)) {
            g->ignored++;
            break;
        }
        s->x = ev->x;
        s->y = ev->y;
        if (!s->moved && dist(g, s->down_x, s->down_y, s->x, s->y) > g->desc.slop_radius)
            s->moved = 1;
        if (s->moved && !s->consumed)
            emit(out, &n, GESTURE_DRAG, slot, s, t);
        break;
    case INPUT_UP:
        if (!s->active) {
            g->ignored++;
            break;
        }
        emit(out, &n, GESTURE_RELEASE, slot, s, t);
        if (!s->moved && !s->consumed && t - s->down_time <= g->desc.tap_time) {
            emit(out, &n, GESTURE_TAP, slot, s, t);
            remember_tap(g, slot, s);
        }
        end_slot(s);
        break;
    case INPUT_CANCEL:
        if (!s->active) {
            g->ignored++;
            break;
        }
        emit(out, &n, GESTURE_CANCEL, slot, s, t);
        end_slot(s);
        break;
    default:
        g->ignored++;
        break;
    }
    *n_out = n;
    return 0;
}

int gesture_cancel_all(gesture_t *g, double time, gesture_event_t *out, size_t cap,
                       size_t *n_out)
{
    if (!g || !out || !n_out)
        return MT_ERR_INVALID;
    *n_out = 0;
    if (cap < GESTURE_MAX_EVENTS_PER_FEED)
        return MT_ERR_LIMIT;
    double t = clamp_time(g, time);
    size_t n = 0;
    for (uint32_t i = 0; i < INPUT_MAX_SLOTS; i++) {
        if (g->slots[i].active) {
            emit(out, &n, GESTURE_CANCEL, i, &g->slots[i], t);
            end_slot(&g->slots[i]);
        }
    }
    /* A tap on a vanished device must not pair with a touch on the next one. */
    memset(g->taps, 0, sizeof g->taps);
    *n_out = n;
    return 0;
}

unsigned gesture_active_count(const gesture_t *g)
{
    unsigned c = 0;
    if (g)
        for (size_t i = 0; i < INPUT_MAX_SLOTS; i++)
            c += g->slots[i].active;
    return c;
}
