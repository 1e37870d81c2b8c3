/* libinput touch backend: a udev seat or one device path in, the touch event stream out (DESIGN §5). */
#ifndef MT_INPUT_LIBINPUT_TOUCH_H
#define MT_INPUT_LIBINPUT_TOUCH_H

#include <stdint.h>

#include "core/error.h"
#include "input/events.h"

/* Where the backend delivers its events (the app's touch queue); the same
 * shape as glfw_mouse_sink_fn, so one sink serves both backends. */
typedef void (*libinput_touch_sink_fn)(void *user, const input_event_t *ev);

/* Most touch devices whose calibration is tracked at once. A touch device
 * beyond this still works; the backend calibrates it in software. */
#define LIBINPUT_TOUCH_MAX_DEVICES 8

/* Descriptor; every zero field means "the default", resolved in
 * libinput_touch_open.
 *
 * Coordinates. libinput gives each touch in the device's normalised range
 * (get_x_transformed(ev, 1): [0,1] from the panel's top-left). Then:
 *
 *  1. calibration (row-major 2×3, libinput's own convention):
 *         x' = c[0]·x + c[1]·y + c[2]
 *         y' = c[3]·x + c[4]·y + c[5]
 *     applied by libinput (libinput_device_config_calibration_set_matrix,
 *     which replaces the udev LIBINPUT_CALIBRATION_MATRIX default) on every
 *     touch device that has a calibration matrix, and by the backend itself on
 *     a device that has none or refuses the matrix. All zeros (the default)
 *     means "not given": the device keeps its own default matrix.
 *  2. rotation: the clockwise angle by which the picture is turned on the
 *     panel, as `xrandr --rotate right` (90), `inverted` (180), `left` (270).
 *     Touch positions are turned with it, so they stay in view coordinates:
 *         0:   (x, y)          90: (y, 1 - x)
 *         180: (1 - x, 1 - y)  270: (1 - y, x)
 *     e.g. with 90 the panel's top-right corner is the view's top-left (0,0).
 *     Always applied by the backend, after the calibration.
 *
 * Time is libinput's, CLOCK_MONOTONIC in seconds (the clock of mt_now()),
 * clamped so that it never decreases along the stream. */
typedef struct libinput_touch_desc {
    const char *device_path; /* e.g. "/dev/input/event5": the path backend, this device only;
                                NULL: the udev seat "seat0" (every touch device, hotplug) */
    float calibration[6];    /* see above; all zero: not given (identity / device default) */
    uint32_t rotation;       /* 0, 90, 180 or 270 (see above) */
    libinput_touch_sink_fn sink; /* required; called from libinput_touch_dispatch (and open) */
    void *user;              /* passed to sink */
} libinput_touch_desc_t;

/* Counters, for diagnostics and tests. */
typedef struct libinput_touch_stats {
    uint64_t events;        /* input events delivered to the sink */
    uint64_t ignored_slots; /* touch events on a seat slot >= INPUT_MAX_SLOTS (dropped) */
    uint32_t touch_devices; /* touch devices present now */
} libinput_touch_stats_t;

typedef struct libinput_touch libinput_touch_t;

/* Opens the backend and sets *out (owned by the caller, freed by
 * libinput_touch_close). Devices already present are reported to the sink at
 * once (DEVICE_ADDED is handled here), so calibration is in place before the
 * first touch. On failure *out is NULL and `d` has one line naming the device:
 *   MT_ERR_INVALID      desc, out or desc->sink is NULL;
 *   MT_ERR_RANGE        a calibration value is not finite, or rotation is not
 *                       0/90/180/270 (the field is named);
 *   MT_ERR_IO           permission denied on the device (with the hint to join
 *                       the 'input' group), or udev / the seat cannot be set up;
 *   MT_ERR_NOENT        device_path does not exist;
 *   MT_ERR_NODEVICE     device_path is not a touch device, or the udev seat has
 *                       no touch device;
 *   MT_ERR_NOMEM        out of memory;
 *   MT_ERR_UNSUPPORTED  built without libinput.
 * None of these is fatal for the app: it logs d->msg and keeps the mouse.
 * Not thread-safe (one thread owns a libinput_touch_t). */
int libinput_touch_open(const libinput_touch_desc_t *desc, libinput_touch_t **out, mt_diag_t *d);

/* libinput's file descriptor, readable when events wait (for poll/epoll);
 * -1 for NULL. A frame loop can skip it and call dispatch every frame. */
int libinput_touch_fd(const libinput_touch_t *lt);

/* Non-blocking: reads what the devices have sent and delivers it to the sink,
 * in order: DOWN / MOTION / UP / CANCEL / FRAME with the libinput seat slot as
 * slot (unique across the devices of a seat). Events of non-touch devices are
 * dropped. A touch device that vanishes (DEVICE_REMOVED) gets a CANCEL for
 * each of its slots still down, then a FRAME; the other devices' touches go
 * on. A slot >= INPUT_MAX_SLOTS is dropped and counted (a warning is logged
 * on the 1st, 2nd, 4th, 8th, ... one). Returns 0, or MT_ERR_IO when libinput
 * failed to read (logged with its errno; the events read so far are
 * delivered and a later call may succeed). NULL: a no-op returning 0, so a
 * frame loop needs no branch when touch is off. Allocates nothing. */
int libinput_touch_dispatch(libinput_touch_t *lt);

/* Fills *st (zeros for NULL lt). */
void libinput_touch_stats(const libinput_touch_t *lt, libinput_touch_stats_t *st);

/* Closes the devices and frees the backend; NULL-safe, sets *lt = NULL.
 * Touches still down get no event: the caller owns what it does with them. */
void libinput_touch_close(libinput_touch_t **lt);

#endif
