/* libinput touch backend: drains libinput touch events into the app's input_event_t stream. */
#include "input/libinput_touch.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"

#define COMP "touch"

/* The one hint for a permission failure, whichever backend hit it (wlroots and
 * libinput's own tools say the same: evdev nodes belong to group 'input'). */
#define PERM_HINT                                                                                  \
    "permission denied: add the user to the 'input' group (sudo usermod -aG input $USER) or run "   \
    "with access to /dev/input"

/* Descriptor checks shared by the real backend and the stubs, so a caller
 * mistake gets the same error code in both builds. */
static int check_desc(const libinput_touch_desc_t *desc, libinput_touch_t **out, mt_diag_t *d)
{
    if (!desc || !out)
        return mt_diag_set(d, MT_ERR_INVALID, "libinput_touch_open: %s is NULL", !desc ? "desc" : "out");
    if (!desc->sink)
        return mt_diag_set(d, MT_ERR_INVALID, "libinput_touch_desc_t.sink is NULL: the touch events need a receiver");
    if (desc->device_path && !desc->device_path[0])
        return mt_diag_set(d, MT_ERR_INVALID,
                           "libinput_touch_desc_t.device_path is empty: give a /dev/input/eventN path, or NULL for the udev seat");
    for (int i = 0; i < 6; i++)
        if (!isfinite(desc->calibration[i]))
            return mt_diag_set(d, MT_ERR_RANGE, "libinput_touch_desc_t.calibration[%d] is %g: expected a finite number", i,
                               (double)desc->calibration[i]);
    uint32_t r = desc->rotation;
    if (r != 0 && r != 90 && r != 180 && r != 270)
        return mt_diag_set(d, MT_ERR_RANGE, "libinput_touch_desc_t.rotation is %u: expected 0, 90, 180 or 270", r);
    return 0;
}

#ifdef MT_HAVE_LIBINPUT
#include <errno.h>
#include <fcntl.h>
#include <libinput.h>
#include <libudev.h>
#include <stdarg.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#define SEAT "seat0"

/* A touch device seen in DEVICE_ADDED: whether libinput took our matrix. */
typedef struct touch_device {
    struct libinput_device *dev; /* NULL: free entry */
    int hw_calibrated;
} touch_device_t;

struct libinput_touch {
    struct libinput *li;
    struct udev *udev; /* udev seat only */
    libinput_touch_sink_fn sink;
    void *user;
    float cal[6];
    int have_cal; /* a calibration was given (not all zero) */
    uint32_t rotation;
    /* The device holding each slot down (NULL: idle), so that a vanished
     * device cancels exactly its own touches. Pointer identity is safe: the
     * entries of a device are cleared at its DEVICE_REMOVED, before libinput
     * may free it. */
    struct libinput_device *owner[INPUT_MAX_SLOTS];
    touch_device_t devices[LIBINPUT_TOUCH_MAX_DEVICES];
    uint32_t devices_seen; /* DEVICE_ADDED of any kind */
    libinput_touch_stats_t stats;
    double last_time;
    int dispatch_failing; /* log a read failure once, not every frame */
    /* The first failure of open_restricted (a permission error wins), for the
     * one-line diagnostic: libinput only says "NULL" or skips the device. */
    int open_errno;
    char open_path[256];
};

static int is_perm(int e) { return e == EACCES || e == EPERM; }

static int open_restricted(const char *path, int flags, void *user)
{
    libinput_touch_t *lt = user;
    int fd = open(path, flags | O_CLOEXEC);
    if (fd >= 0)
        return fd;
    int err = errno;
    if (lt && (!lt->open_errno || (is_perm(err) && !is_perm(lt->open_errno)))) {
        lt->open_errno = err;
        snprintf(lt->open_path, sizeof lt->open_path, "%s", path);
    }
    MT_DEBUG(COMP, "cannot open '%s': %s (errno %d)", path, strerror(err), err);
    return -err;
}

static void close_restricted(int fd, void *user) { close(fd); }

static const struct libinput_interface iface = {
    .open_restricted = open_restricted,
    .close_restricted = close_restricted,
};

/* libinput's messages go through the project log, one line each. */
__attribute__((format(printf, 3, 0))) static void log_handler(struct libinput *li, enum libinput_log_priority p,
                                                              const char *fmt, va_list ap)
{
    char buf[512];
    vsnprintf(buf, sizeof buf, fmt, ap);
    size_t n = strlen(buf);
    while (n && buf[n - 1] == '\n')
        buf[--n] = '\0';
    mt_log_level_t level = p >= LIBINPUT_LOG_PRIORITY_ERROR  ? MT_LOG_WARN
                           : p >= LIBINPUT_LOG_PRIORITY_INFO ? MT_LOG_INFO
                                                             : MT_LOG_DEBUG;
    mt_log(level, "libinput", "%s", buf);
}

static void setup_log(libinput_touch_t *lt)
{
    mt_log_level_t l = mt_log_get_level();
    libinput_log_set_handler(lt->li, log_handler);
    libinput_log_set_priority(lt->li, l >= MT_LOG_DEBUG  ? LIBINPUT_LOG_PRIORITY_DEBUG
                                      : l >= MT_LOG_INFO ? LIBINPUT_LOG_PRIORITY_INFO
                                                         : LIBINPUT_LOG_PRIORITY_ERROR);
}

static void emit(libinput_touch_t *lt, input_event_type_t type, uint32_t slot, float x, float y, double t)
{
    /* Two devices' events may come a little out of order; the stream promises
     * a non-decreasing time (events.h). `!(>=)` also catches NaN. */
    if (!(t >= lt->last_time))
        t = lt->last_time;
    lt->last_time = t;
    input_event_t ev = {.type = type, .slot = slot, .x = x, .y = y, .time = t};
    lt->stats.events++;
    lt->sink(lt->user, &ev);
}

static touch_device_t *find_device(libinput_touch_t *lt, const struct libinput_device *dev)
{
    for (int i = 0; i < LIBINPUT_TOUCH_MAX_DEVICES; i++)
        if (lt->devices[i].dev == dev)
            return &lt->devices[i];
    return NULL;
}

static void on_device_added(libinput_touch_t *lt, struct libinput_device *dev)
{
    const char *name = libinput_device_get_name(dev);
    const char *sys = libinput_device_get_sysname(dev);
    lt->devices_seen++;
    if (!libinput_device_has_capability(dev, LIBINPUT_DEVICE_CAP_TOUCH)) {
        MT_DEBUG(COMP, "input device added: %s '%s' (no touch capability, ignored)", sys, name);
        return;
    }
    lt->stats.touch_devices++;
    const char *how = lt->have_cal ? "calibrated in software" : "device calibration";
    touch_device_t *td = find_device(lt, NULL);
    if (!td) {
        MT_WARN(COMP, "more than %d touch devices: %s '%s' is calibrated in software", LIBINPUT_TOUCH_MAX_DEVICES, sys,
                name);
    } else {
        *td = (touch_device_t){.dev = dev};
        if (lt->have_cal && libinput_device_config_calibration_has_matrix(dev)) {
            enum libinput_config_status st = libinput_device_config_calibration_set_matrix(dev, lt->cal);
            if (st == LIBINPUT_CONFIG_STATUS_SUCCESS) {
                td->hw_calibrated = 1;
                how = "calibrated by libinput";
            } else {
                MT_WARN(COMP, "%s '%s' refused the calibration matrix (%s): calibrated in software", sys, name,
                        libinput_config_status_to_str(st));
            }
        }
    }
    MT_INFO(COMP, "touch device added: %s '%s' (%s, rotation %u)", sys, name, how, lt->rotation);
}

static void on_device_removed(libinput_touch_t *lt, struct libinput_device *dev)
{
    /* A device that vanishes mid-drag must not leave its fingers down: cancel
     * exactly its slots (the other devices' touches go on) and commit. */
    unsigned n = 0;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        if (lt->owner[s] != dev)
            continue;
        lt->owner[s] = NULL;
        emit(lt, INPUT_CANCEL, s, 0.0f, 0.0f, lt->last_time);
        n++;
    }
    if (n)
        emit(lt, INPUT_FRAME, 0, 0.0f, 0.0f, lt->last_time);
    if (!libinput_device_has_capability(dev, LIBINPUT_DEVICE_CAP_TOUCH))
        return;
    touch_device_t *td = find_device(lt, dev);
    if (td)
        *td = (touch_device_t){0};
    if (lt->stats.touch_devices)
        lt->stats.touch_devices--;
    MT_INFO(COMP, "touch device removed: %s '%s' (%u touches cancelled, %u touch devices left)",
            libinput_device_get_sysname(dev), libinput_device_get_name(dev), n, lt->stats.touch_devices);
}

/* Normalised device position -> view position: calibration (unless libinput
 * applied it), then the screen rotation (see libinput_touch.h). */
static void position(libinput_touch_t *lt, struct libinput_device *dev, struct libinput_event_touch *te, float *ox,
                     float *oy)
{
    double x = libinput_event_touch_get_x_transformed(te, 1);
    double y = libinput_event_touch_get_y_transformed(te, 1);
    if (lt->have_cal) {
        const touch_device_t *td = find_device(lt, dev);
        if (!td || !td->hw_calibrated) {
            const float *c = lt->cal;
            double cx = c[0] * x + c[1] * y + c[2];
            double cy = c[3] * x + c[4] * y + c[5];
            x = cx;
            y = cy;
        }
    }
    double rx = x, ry = y;
    switch (lt->rotation) {
    case 90:
        rx = y;
        ry = 1.0 - x;
        break;
    case 180:
        rx = 1.0 - x;
        ry = 1.0 - y;
        break;
    case 270:
        rx = 1.0 - y;
        ry = x;
        break;
    default:
        break;
    }
    *ox = (float)rx;
    *oy = (float)ry;
}

static void on_touch(libinput_touch_t *lt, struct libinput_event *ev, enum libinput_event_type type)
{
    struct libinput_event_touch *te = libinput_event_get_touch_event(ev);
    if (!te)
        return;
    double t = (double)libinput_event_touch_get_time_usec(te) / 1e6;
    if (type == LIBINPUT_EVENT_TOUCH_FRAME) {
        emit(lt, INPUT_FRAME, 0, 0.0f, 0.0f, t);
        return;
    }
    int32_t seat_slot = libinput_event_touch_get_seat_slot(te);
    if (seat_slot < 0 || seat_slot >= INPUT_MAX_SLOTS) {
        uint64_t n = ++lt->stats.ignored_slots;
        if ((n & (n - 1)) == 0) /* 1st, 2nd, 4th, ...: visible, but no flood */
            MT_WARN(COMP, "touch on seat slot %d ignored: only %d slots are carried (%llu such events so far)",
                    (int)seat_slot, INPUT_MAX_SLOTS, (unsigned long long)n);
        return;
    }
    uint32_t s = (uint32_t)seat_slot;
    struct libinput_device *dev = libinput_event_get_device(ev);
    float x, y;
    switch (type) {
    case LIBINPUT_EVENT_TOUCH_DOWN:
        lt->owner[s] = dev;
        position(lt, dev, te, &x, &y);
        emit(lt, INPUT_DOWN, s, x, y, t);
        break;
    case LIBINPUT_EVENT_TOUCH_MOTION:
        position(lt, dev, te, &x, &y);
        emit(lt, INPUT_MOTION, s, x, y, t);
        break;
    case LIBINPUT_EVENT_TOUCH_UP:
        lt->owner[s] = NULL;
        emit(lt, INPUT_UP, s, 0.0f, 0.0f, t);
        break;
    case LIBINPUT_EVENT_TOUCH_CANCEL:
        lt->owner[s] = NULL;
        emit(lt, INPUT_CANCEL, s, 0.0f, 0.0f, t);
        break;
    default:
        break;
    }
}

static void handle(libinput_touch_t *lt, struct libinput_event *ev)
{
    enum libinput_event_type type = libinput_event_get_type(ev);
    switch (type) {
    case LIBINPUT_EVENT_DEVICE_ADDED:
        on_device_added(lt, libinput_event_get_device(ev));
        break;
    case LIBINPUT_EVENT_DEVICE_REMOVED:
        on_device_removed(lt, libinput_event_get_device(ev));
        break;
    case LIBINPUT_EVENT_TOUCH_DOWN:
    case LIBINPUT_EVENT_TOUCH_MOTION:
    case LIBINPUT_EVENT_TOUCH_UP:
    case LIBINPUT_EVENT_TOUCH_CANCEL:
    case LIBINPUT_EVENT_TOUCH_FRAME:
        on_touch(lt, ev, type);
        break;
    default: /* keyboards, pointers, tablets, switches: not ours */
        break;
    }
}

static int drain(libinput_touch_t *lt)
{
    int ret = 0;
    int rc = libinput_dispatch(lt->li);
    if (rc < 0) {
        if (!lt->dispatch_failing)
            MT_WARN(COMP, "reading the touch devices failed: %s (errno %d)", strerror(-rc), -rc);
        lt->dispatch_failing = 1;
        ret = MT_ERR_IO;
    } else {
        lt->dispatch_failing = 0;
    }
    /* Drain even after a failure: what was queued is still valid. */
    struct libinput_event *ev;
    while ((ev = libinput_get_event(lt->li)) != NULL) {
        handle(lt, ev);
        libinput_event_destroy(ev);
    }
    return ret;
}

/* libinput_path_add_device returned NULL: say why, from what open saw. */
static int path_failure(const libinput_touch_t *lt, const char *path, mt_diag_t *d)
{
    int e = lt->open_errno;
    struct stat st;
    /* libinput looks the node up in udev before it opens it, and gives up
     * silently ("Invalid path") on a path that does not exist. */
    if (!e && stat(path, &st) != 0)
        e = errno;
    if (is_perm(e))
        return mt_diag_set(d, MT_ERR_IO, "touch device '%s': " PERM_HINT, path);
    if (e == ENOENT)
        return mt_diag_set(d, MT_ERR_NOENT,
                           "touch device '%s': no such file (`libinput list-devices` shows the touchscreen's /dev/input/eventN)",
                           path);
    if (e)
        return mt_diag_set(d, MT_ERR_IO, "touch device '%s': cannot open it: %s (errno %d)", path, strerror(e), e);
    return mt_diag_set(d, MT_ERR_NODEVICE, "touch device '%s': libinput does not recognise it as an input device", path);
}

static int open_path(libinput_touch_t *lt, const char *path, mt_diag_t *d)
{
    lt->li = libinput_path_create_context(&iface, lt);
    if (!lt->li)
        return mt_diag_set(d, MT_ERR_NOMEM, "touch device '%s': cannot create a libinput context", path);
    setup_log(lt);
    struct libinput_device *dev = libinput_path_add_device(lt->li, path);
    if (!dev)
        return path_failure(lt, path, d);
    if (!libinput_device_has_capability(dev, LIBINPUT_DEVICE_CAP_TOUCH))
        return mt_diag_set(d, MT_ERR_NODEVICE,
                           "touch device '%s' ('%s'): not a touch device (no touch capability; `libinput list-devices` "
                           "shows which node is the touchscreen)",
                           path, libinput_device_get_name(dev));
    drain(lt); /* DEVICE_ADDED: calibration */
    return 0;
}

static int open_seat(libinput_touch_t *lt, mt_diag_t *d)
{
    lt->udev = udev_new();
    if (!lt->udev)
        return mt_diag_set(d, MT_ERR_IO, "udev seat '" SEAT "': cannot connect to udev (udev_new failed); "
                                         "name the device with --touch-device /dev/input/eventN");
    lt->li = libinput_udev_create_context(&iface, lt, lt->udev);
    if (!lt->li)
        return mt_diag_set(d, MT_ERR_NOMEM, "udev seat '" SEAT "': cannot create a libinput context");
    setup_log(lt);
    if (libinput_udev_assign_seat(lt->li, SEAT) != 0)
        return mt_diag_set(d, MT_ERR_IO, "udev seat '" SEAT "': cannot assign the seat (is udev running?); "
                                         "name the device with --touch-device /dev/input/eventN");
    /* assign_seat queued a DEVICE_ADDED per device it could open. */
    drain(lt);
    if (lt->stats.touch_devices)
        return 0;
    /* libinput skips a device it cannot open, so a permission problem shows
     * up here as "no touch device": report the cause instead. */
    if (is_perm(lt->open_errno))
        return mt_diag_set(d, MT_ERR_IO, "udev seat '" SEAT "': no touch device could be opened; '%s': " PERM_HINT,
                           lt->open_path);
    return mt_diag_set(d, MT_ERR_NODEVICE,
                       "udev seat '" SEAT "': no touch device (%u input devices, none with touch capability); "
                       "touch input is off, the mouse still works",
                       lt->devices_seen);
}

int libinput_touch_open(const libinput_touch_desc_t *desc, libinput_touch_t **out, mt_diag_t *d)
{
    int rc = check_desc(desc, out, d);
    if (out)
        *out = NULL;
    if (rc)
        return rc;
    libinput_touch_t *lt = calloc(1, sizeof *lt);
    if (!lt)
        return mt_diag_set(d, MT_ERR_NOMEM, "touch: out of memory");
    lt->sink = desc->sink;
    lt->user = desc->user;
    lt->rotation = desc->rotation;
    for (int i = 0; i < 6; i++) {
        lt->cal[i] = desc->calibration[i];
        if (desc->calibration[i] != 0.0f)
            lt->have_cal = 1;
    }
    rc = desc->device_path ? open_path(lt, desc->device_path, d) : open_seat(lt, d);
    if (rc < 0) {
        libinput_touch_close(&lt);
        return rc;
    }
    *out = lt;
    return 0;
}

int libinput_touch_fd(const libinput_touch_t *lt) { return lt ? libinput_get_fd(lt->li) : -1; }

int libinput_touch_dispatch(libinput_touch_t *lt) { return lt ? drain(lt) : 0; }

void libinput_touch_stats(const libinput_touch_t *lt, libinput_touch_stats_t *st)
{
    if (st)
        *st = lt ? lt->stats : (libinput_touch_stats_t){0};
}

void libinput_touch_close(libinput_touch_t **p)
{
    if (!p || !*p)
        return;
    libinput_touch_t *lt = *p;
    /* libinput first: it closes its devices (close_restricted) and drops its
     * own reference to udev. */
    if (lt->li)
        libinput_unref(lt->li);
    if (lt->udev)
        udev_unref(lt->udev);
    free(lt);
    *p = NULL;
}

#else /* !MT_HAVE_LIBINPUT: stubs, so the app builds and keeps the mouse. */

int libinput_touch_open(const libinput_touch_desc_t *desc, libinput_touch_t **out, mt_diag_t *d)
{
    int rc = check_desc(desc, out, d);
    if (out)
        *out = NULL;
    if (rc)
        return rc;
    return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                       "touch: built without libinput (install libinput-dev and libudev-dev, then reconfigure); "
                       "touch input is off, the mouse still works");
}

int libinput_touch_fd(const libinput_touch_t *lt) { return -1; }

int libinput_touch_dispatch(libinput_touch_t *lt) { return 0; }

void libinput_touch_stats(const libinput_touch_t *lt, libinput_touch_stats_t *st)
{
    if (st)
        *st = (libinput_touch_stats_t){0};
}

void libinput_touch_close(libinput_touch_t **p)
{
    if (p)
        *p = NULL;
}

#endif
