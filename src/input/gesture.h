/* Gesture recogniser: touch events in, touch-down/drag/tap/double tap/release/cancel out. */
#ifndef MT_INPUT_GESTURE_H
#define MT_INPUT_GESTURE_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "input/events.h"

/* What the recogniser reports. Every touch has one lifecycle per slot:
 *
 *   GESTURE_TOUCH_DOWN  (at the DOWN, at once: the app grabs its handle now,
 *                        DESIGN §5 "do not delay handles by the double-tap window")
 *   GESTURE_DRAG *      (after the finger left the slop circle around its down
 *                        point: once at that MOTION and at every MOTION after it;
 *                        motion inside the slop circle is swallowed, and the first
 *                        DRAG carries the current position, so nothing is lost)
 *   GESTURE_RELEASE     (at the UP)   -- or --   GESTURE_CANCEL (at a CANCEL)
 *
 * Exactly one RELEASE or CANCEL follows every TOUCH_DOWN of a slot, whatever the
 * device sends. On top of that:
 *
 *   GESTURE_TAP         at the UP, right after RELEASE, when the touch lasted at
 *                       most tap_time and never left the slop circle. It is sent
 *                       at once (not held back for the double-tap window); a
 *                       later DOUBLE_TAP supersedes it.
 *   GESTURE_DOUBLE_TAP  at the second DOWN, right after that touch's TOUCH_DOWN,
 *                       in the same batch, when the second down comes at most
 *                       double_tap_time after the DOWN of a TAP and within
 *                       double_tap_radius of it (thesis §3.4.2, fig. 3.13).
 *
 * What the app must undo on GESTURE_DOUBLE_TAP (thesis: the two downs are one
 * "double click", not two touches):
 *   1. the grab made at the TOUCH_DOWN just before it, same slot (`slot`): drop
 *      that handle without moving anything;
 *   2. whatever it did on the first touch (slot `first_slot`, at `first_x`,
 *      `first_y`): that touch is over (it got RELEASE and TAP already); a handle
 *      made and released by it must be dropped without easing, and anything done
 *      on its TAP reverted. Because the first touch never left the slop circle,
 *      it moved nothing further than the slop radius.
 * Afterwards the second touch is "consumed": it gets no DRAG and no TAP, only
 * its closing RELEASE or CANCEL. A tap takes part in at most one double tap.
 *
 * Strange input (DESIGN §5, issue 6 "Bad input") never fails and never leaves
 * state behind; each such event is ignored and counted in `ignored`:
 *   - a slot id >= INPUT_MAX_SLOTS, an unknown event type;
 *   - UP, CANCEL or MOTION on an idle slot (up without down, motion on an idle slot);
 *   - a DOWN or MOTION with a non-finite position (positions outside [0,1]² are used
 *     as they are: a backend may report a finger just past the edge).
 * A DOWN on a slot that is already down ("down twice") first closes the old touch
 * with GESTURE_CANCEL (the device lost its UP; the app must not act on it as a
 * release) and then starts the new touch; it is counted in `ignored` too.
 * Time going backwards (or a non-finite time) is clamped: the recogniser uses the
 * latest time it has seen, so durations are never negative; the event itself is
 * processed normally. UP and CANCEL positions are not used (libinput has none):
 * events report the slot's last known position. */
typedef enum gesture_type {
    GESTURE_TOUCH_DOWN,
    GESTURE_DRAG,
    GESTURE_TAP,
    GESTURE_DOUBLE_TAP,
    GESTURE_RELEASE,
    GESTURE_CANCEL,
} gesture_type_t;

typedef struct gesture_event {
    gesture_type_t type;
    uint32_t slot;
    float x, y;       /* current position, [0,1]² from the top-left */
    float down_x, down_y; /* where this touch went down */
    double time;      /* seconds (after clamping, see above) */
    /* GESTURE_DOUBLE_TAP only: the slot and down position of the first tap. */
    uint32_t first_slot;
    float first_x, first_y;
} gesture_event_t;

/* One feed produces at most this many gesture events (gesture_cancel_all: one
 * per active slot; a single-slot event: at most 3, CANCEL + TOUCH_DOWN + DOUBLE_TAP). */
#define GESTURE_MAX_EVENTS_PER_FEED INPUT_MAX_SLOTS

/* Parameters; every zero field means "the default", resolved in gesture_init.
 * Distances are in units of the view height, measured isotropically: a
 * horizontal offset dx in [0,1] coordinates counts as dx * aspect. */
typedef struct gesture_desc {
    double tap_time;         /* s, longest touch that is a tap; default 0.25 */
    double double_tap_time;  /* s, longest DOWN-to-DOWN time of a double tap; default 0.3 */
    float slop_radius;       /* view heights a finger may wander and still tap; default 0.012 */
    float double_tap_radius; /* view heights between the two downs; default 0.04 */
    float aspect;            /* view width / height; default 1 */
} gesture_desc_t;

/* Per-slot state; internal, in the header so that gesture_t can live on the
 * stack or inside a component without allocation. */
typedef struct gesture__slot {
    uint8_t active;   /* between DOWN and UP/CANCEL */
    uint8_t moved;    /* left the slop circle */
    uint8_t consumed; /* second touch of a double tap */
    float x, y, down_x, down_y;
    double down_time;
} gesture__slot_t;

typedef struct gesture__tap {
    uint8_t valid;
    uint32_t slot;
    float x, y;
    double down_time;
} gesture__tap_t;

/* The recogniser. Caller-owned (no allocation anywhere); initialise with
 * gesture_init. Not thread-safe: one thread feeds it. */
typedef struct gesture {
    gesture_desc_t desc; /* resolved */
    gesture__slot_t slots[INPUT_MAX_SLOTS];
    gesture__tap_t taps[INPUT_MAX_SLOTS]; /* recent taps, candidates for a double tap */
    double now;
    int have_time;
    uint64_t ignored; /* strange events ignored so far (see above) */
} gesture_t;

/* Resolves the defaults of `desc` (may be NULL: all defaults) and resets `g`.
 * Returns MT_ERR_RANGE, naming the field in `diag`, for a negative or non-finite
 * field; MT_ERR_INVALID when `g` is NULL. */
int gesture_init(gesture_t *g, const gesture_desc_t *desc, mt_diag_t *diag);

/* Feeds one input event. Writes the resulting gesture events, in order, to
 * `out` and their count to `*n_out` (0 for FRAME and ignored events).
 * `cap` must be at least GESTURE_MAX_EVENTS_PER_FEED: otherwise MT_ERR_LIMIT and
 * nothing changes. MT_ERR_INVALID for a NULL argument. Strange events are not
 * errors (see above). */
int gesture_feed(gesture_t *g, const input_event_t *ev, gesture_event_t *out, size_t cap,
                 size_t *n_out);

/* The device vanished (libinput DEVICE_REMOVED): cancels every active slot,
 * one GESTURE_CANCEL each in slot order, and forgets pending taps. Same
 * contract for `out`/`cap`/`n_out` as gesture_feed. */
int gesture_cancel_all(gesture_t *g, double time, gesture_event_t *out, size_t cap,
                       size_t *n_out);

/* Number of slots currently down. */
unsigned gesture_active_count(const gesture_t *g);

#endif
