/* Tests for the libinput touch backend against a scripted fake libinput (link-time --wrap). */
#include "helpers.h"

#include <errno.h>
#include <fcntl.h>
#include <libinput.h>
#include <libudev.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "input/libinput_touch.h"

/* ---- The fake libinput ---------------------------------------------------
 * tests/meson.build links this test with -Wl,--wrap=<f> for every libinput,
 * udev and open function the backend calls (mt_libinput_wraps), so the
 * backend's calls land in the __wrap_<f> below. libinput's types are opaque,
 * so the fake completes them with what a test scripts. Like the real library,
 * the fake opens devices through the interface's open_restricted, queues
 * DEVICE_ADDED for each device it opened, applies a calibration matrix set on
 * a device in get_x/y_transformed, and closes the devices at unref. */

struct udev {
    int refs;
};

struct libinput {
    const struct libinput_interface *iface;
    void *user;
    int is_udev;
    int refs;
    char seat[32];
};

struct libinput_device {
    const char *devnode, *name, *sysname;
    int touch;      /* touch capability */
    int has_matrix; /* supports a calibration matrix */
    enum libinput_config_status set_status;
    float matrix[6];
    int matrix_set; /* calls to set_matrix */
    int fd;         /* from open_restricted; -1: closed */
};

struct libinput_event_touch {
    struct libinput_event *ev;
};

struct libinput_event {
    enum libinput_event_type type;
    struct libinput_device *dev;
    int32_t slot;
    double x, y; /* device-normalised, before the device's matrix */
    uint64_t usec;
    struct libinput_event_touch touch;
    int destroyed;
};

#define MAX_DEVS 8
#define MAX_EVENTS 256
#define MAX_OUT 512

static struct fake {
    struct udev udev;
    struct libinput li;
    int li_created, udev_created;
    struct libinput_device devs[MAX_DEVS]; /* what exists (the seat, or paths) */
    int n_devs;
    struct libinput_event q[MAX_EVENTS];
    int q_len, q_next;
    int assign_rc, dispatch_rc;
    int set_handler, set_priority;
    /* What the backend delivered. */
    input_event_t out[MAX_OUT];
    int n_out;
} F;

int __real_open(const char *path, int flags, ...);
int __real_open64(const char *path, int flags, ...);

/* The __wrap_ functions are the fake's entry points, called only through the
 * linker's --wrap; prototypes would add nothing. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-prototypes"

/* Paths under /fake/ are scripted: an errno by name, otherwise a real fd
 * (on /dev/null) so that close_restricted has something to close. */
static int fake_open(const char *path)
{
    if (!strstr(path, "/fake/"))
        return -2;
    if (strstr(path, "eacces"))
        return errno = EACCES, -1;
    if (strstr(path, "eperm"))
        return errno = EPERM, -1;
    if (strstr(path, "enoent"))
        return errno = ENOENT, -1;
    return __real_open("/dev/null", O_RDONLY | O_CLOEXEC);
}

int __wrap_open(const char *path, int flags, ...)
{
    int fd = fake_open(path);
    return fd != -2 ? fd : __real_open(path, flags, 0);
}

int __wrap_open64(const char *path, int flags, ...)
{
    int fd = fake_open(path);
    return fd != -2 ? fd : __real_open64(path, flags, 0);
}

struct udev *__wrap_udev_new(void)
{
    F.udev.refs = 1;
    F.udev_created = 1;
    return &F.udev;
}

struct udev *__wrap_udev_unref(struct udev *u)
{
    assert_ptr_equal(u, &F.udev);
    u->refs--;
    return NULL;
}

static struct libinput *new_context(const struct libinput_interface *iface, void *user, int is_udev)
{
    F.li = (struct libinput){.iface = iface, .user = user, .is_udev = is_udev, .refs = 1};
    F.li_created = 1;
    return &F.li;
}

struct libinput *__wrap_libinput_udev_create_context(const struct libinput_interface *iface, void *user,
                                                     struct udev *u)
{
    assert_ptr_equal(u, &F.udev);
    return new_context(iface, user, 1);
}

struct libinput *__wrap_libinput_path_create_context(const struct libinput_interface *iface, void *user)
{
    return new_context(iface, user, 0);
}

static struct libinput_event *q_push(enum libinput_event_type type, struct libinput_device *dev)
{
    assert_true(F.q_len < MAX_EVENTS);
    struct libinput_event *e = &F.q[F.q_len++];
    *e = (struct libinput_event){.type = type, .dev = dev};
    e->touch.ev = e;
    return e;
}

/* Opens a device the way libinput does: through the caller's interface. */
static int fake_open_device(struct libinput *li, struct libinput_device *dev)
{
    int fd = li->iface->open_restricted(dev->devnode, O_RDWR | O_NONBLOCK, li->user);
    if (fd < 0)
        return fd;
    dev->fd = fd;
    q_push(LIBINPUT_EVENT_DEVICE_ADDED, dev);
    return 0;
}

int __wrap_libinput_udev_assign_seat(struct libinput *li, const char *seat)
{
    assert_true(li->is_udev);
    snprintf(li->seat, sizeof li->seat, "%s", seat);
    if (F.assign_rc)
        return F.assign_rc;
    for (int i = 0; i < F.n_devs; i++)
        fake_open_device(li, &F.devs[i]); /* a device that fails to open is skipped */
    return 0;
}

struct libinput_device *__wrap_libinput_path_add_device(struct libinput *li, const char *path)
{
    assert_false(li->is_udev);
    for (int i = 0; i < F.n_devs; i++)
        if (!strcmp(F.devs[i].devnode, path))
            return fake_open_device(li, &F.devs[i]) < 0 ? NULL : &F.devs[i];
    /* Like libinput: a path that does not exist is refused before any open;
     * one that is no evdev device is opened, found wanting and closed. */
    struct stat st;
    if (!strstr(path, "/fake/") && stat(path, &st) != 0)
        return NULL;
    int fd = li->iface->open_restricted(path, O_RDWR | O_NONBLOCK, li->user);
    if (fd >= 0)
        li->iface->close_restricted(fd, li->user);
    return NULL;
}

struct libinput *__wrap_libinput_unref(struct libinput *li)
{
    assert_ptr_equal(li, &F.li);
    for (int i = 0; i < F.n_devs; i++) {
        if (F.devs[i].fd >= 0) {
            int fd = F.devs[i].fd;
            li->iface->close_restricted(fd, li->user);
            assert_int_equal(fcntl(fd, F_GETFD), -1); /* close_restricted really closed it */
            F.devs[i].fd = -1;
        }
    }
    li->refs--;
    return NULL;
}

void __wrap_libinput_log_set_handler(struct libinput *li, libinput_log_handler h)
{
    assert_non_null(h);
    F.set_handler++;
}

void __wrap_libinput_log_set_priority(struct libinput *li, enum libinput_log_priority p) { F.set_priority++; }

int __wrap_libinput_get_fd(struct libinput *li) { return 42; }

int __wrap_libinput_dispatch(struct libinput *li) { return F.dispatch_rc; }

struct libinput_event *__wrap_libinput_get_event(struct libinput *li)
{
    return F.q_next < F.q_len ? &F.q[F.q_next++] : NULL;
}

void __wrap_libinput_event_destroy(struct libinput_event *e)
{
    assert_false(e->destroyed);
    e->destroyed = 1;
}

enum libinput_event_type __wrap_libinput_event_get_type(struct libinput_event *e) { return e->type; }

struct libinput_device *__wrap_libinput_event_get_device(struct libinput_event *e) { return e->dev; }

struct libinput_event_touch *__wrap_libinput_event_get_touch_event(struct libinput_event *e)
{
    switch (e->type) {
    case LIBINPUT_EVENT_TOUCH_DOWN:
    case LIBINPUT_EVENT_TOUCH_MOTION:
    case LIBINPUT_EVENT_TOUCH_UP:
    case LIBINPUT_EVENT_TOUCH_CANCEL:
    case LIBINPUT_EVENT_TOUCH_FRAME:
        return &e->touch;
    default:
        return NULL;
    }
}

int32_t __wrap_libinput_event_touch_get_seat_slot(struct libinput_event_touch *t) { return t->ev->slot; }

uint64_t __wrap_libinput_event_touch_get_time_usec(struct libinput_event_touch *t) { return t->ev->usec; }

double __wrap_libinput_event_touch_get_x_transformed(struct libinput_event_touch *t, uint32_t width)
{
    const struct libinput_event *e = t->ev;
    const float *m = e->dev->matrix;
    double x = e->dev->matrix_set ? m[0] * e->x + m[1] * e->y + m[2] : e->x;
    return x * width;
}

double __wrap_libinput_event_touch_get_y_transformed(struct libinput_event_touch *t, uint32_t height)
{
    const struct libinput_event *e = t->ev;
    const float *m = e->dev->matrix;
    double y = e->dev->matrix_set ? m[3] * e->x + m[4] * e->y + m[5] : e->y;
    return y * height;
}

const char *__wrap_libinput_device_get_name(struct libinput_device *d) { return d->name; }

const char *__wrap_libinput_device_get_sysname(struct libinput_device *d) { return d->sysname; }

int __wrap_libinput_device_has_capability(struct libinput_device *d, enum libinput_device_capability cap)
{
    return cap == LIBINPUT_DEVICE_CAP_TOUCH ? d->touch : 0;
}

int __wrap_libinput_device_config_calibration_has_matrix(struct libinput_device *d) { return d->has_matrix; }

enum libinput_config_status __wrap_libinput_device_config_calibration_set_matrix(struct libinput_device *d,
                                                                                 const float m[6])
{
    d->matrix_set++;
    if (d->set_status != LIBINPUT_CONFIG_STATUS_SUCCESS || !d->has_matrix) {
        d->matrix_set = 0;
        return d->has_matrix ? d->set_status : LIBINPUT_CONFIG_STATUS_UNSUPPORTED;
    }
    memcpy(d->matrix, m, sizeof d->matrix);
    return LIBINPUT_CONFIG_STATUS_SUCCESS;
}

const char *__wrap_libinput_config_status_to_str(enum libinput_config_status st) { return "refused"; }

#pragma GCC diagnostic pop

/* ---- Scripting helpers ---------------------------------------------------- */

static struct libinput_device *fake_device(const char *devnode, const char *name, int touch, int has_matrix)
{
    assert_true(F.n_devs < MAX_DEVS);
    struct libinput_device *d = &F.devs[F.n_devs++];
    *d = (struct libinput_device){.devnode = devnode, .name = name, .sysname = strrchr(devnode, '/') + 1,
                                  .touch = touch, .has_matrix = has_matrix, .fd = -1};
    return d;
}

static void q_touch(enum libinput_event_type type, struct libinput_device *dev, int32_t slot, double x, double y,
                    uint64_t usec)
{
    struct libinput_event *e = q_push(type, dev);
    e->slot = slot;
    e->x = x;
    e->y = y;
    e->usec = usec;
}

static void q_frame(struct libinput_device *dev, uint64_t usec) { q_touch(LIBINPUT_EVENT_TOUCH_FRAME, dev, 0, 0, 0, usec); }

static void sink(void *user, const input_event_t *ev)
{
    assert_ptr_equal(user, &F);
    assert_true(F.n_out < MAX_OUT);
    F.out[F.n_out++] = *ev;
}

static libinput_touch_desc_t desc_for(const char *path)
{
    return (libinput_touch_desc_t){.device_path = path, .sink = sink, .user = &F};
}

static libinput_touch_t *open_ok(const libinput_touch_desc_t *desc)
{
    libinput_touch_t *lt = NULL;
    mt_diag_t d = {{0}};
    int rc = libinput_touch_open(desc, &lt, &d);
    if (rc)
        print_error("open failed: %s\n", d.msg);
    assert_int_equal(rc, 0);
    assert_non_null(lt);
    return lt;
}

/* Dispatches and checks that every queued event was destroyed. */
static void dispatch(libinput_touch_t *lt)
{
    assert_int_equal(libinput_touch_dispatch(lt), 0);
    for (int i = 0; i < F.q_len; i++)
        assert_true(F.q[i].destroyed);
}

static void expect(int i, input_event_type_t type, uint32_t slot, float x, float y, double t)
{
    assert_true(i < F.n_out);
    const input_event_t *e = &F.out[i];
    assert_int_equal(e->type, type);
    assert_int_equal(e->slot, slot);
    assert_float_equal(e->x, x, 1e-6f);
    assert_float_equal(e->y, y, 1e-6f);
    assert_float_equal((float)(e->time - t), 0.0f, 1e-9f);
}

/* After open: the fake's context is released and every device closed. */
static void assert_released(void)
{
    if (F.li_created)
        assert_int_equal(F.li.refs, 0);
    if (F.udev_created)
        assert_int_equal(F.udev.refs, 0);
    for (int i = 0; i < F.n_devs; i++)
        assert_int_equal(F.devs[i].fd, -1);
}

static int setup(void **state)
{
    memset(&F, 0, sizeof F);
    return 0;
}

static int teardown(void **state)
{
    libinput_touch_t **lt = (libinput_touch_t **)state;
    libinput_touch_close(lt);
    assert_null(*lt);
    assert_released();
    return 0;
}

#define TOUCH "/fake/input/event7"

/* ---- Tests ----------------------------------------------------------------- */

static void test_libinput_down_motion_up(void **state)
{
    struct libinput_device *dev = fake_device(TOUCH, "Fake Touch", 1, 1);
    libinput_touch_desc_t desc = desc_for(TOUCH);
    libinput_touch_t *lt = *state = open_ok(&desc);
    assert_false(F.li.is_udev);
    assert_true(F.set_handler && F.set_priority); /* libinput's log goes through mt_log */
    assert_int_equal(libinput_touch_fd(lt), 42);
    assert_int_equal(dev->matrix_set, 0); /* no calibration given: the device keeps its own */
    assert_int_equal(F.n_out, 0);         /* DEVICE_ADDED is no touch event */

    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 3, 0.25, 0.5, 1500000);
    q_frame(dev, 1500000);
    q_touch(LIBINPUT_EVENT_TOUCH_MOTION, dev, 3, 0.375, 0.625, 1516000);
    q_frame(dev, 1516000);
    q_touch(LIBINPUT_EVENT_TOUCH_UP, dev, 3, 0, 0, 1532000);
    q_frame(dev, 1532000);
    dispatch(lt);
    assert_int_equal(F.n_out, 6);
    expect(0, INPUT_DOWN, 3, 0.25f, 0.5f, 1.5);
    expect(1, INPUT_FRAME, 0, 0, 0, 1.5);
    expect(2, INPUT_MOTION, 3, 0.375f, 0.625f, 1.516);
    expect(3, INPUT_FRAME, 0, 0, 0, 1.516);
    expect(4, INPUT_UP, 3, 0, 0, 1.532);
    expect(5, INPUT_FRAME, 0, 0, 0, 1.532);

    /* A libinput CANCEL is passed on for its slot. */
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 1, 0.5, 0.5, 2000000);
    q_touch(LIBINPUT_EVENT_TOUCH_CANCEL, dev, 1, 0, 0, 2001000);
    q_frame(dev, 2001000);
    dispatch(lt);
    assert_int_equal(F.n_out, 9);
    expect(7, INPUT_CANCEL, 1, 0, 0, 2.001);

    libinput_touch_stats_t st;
    libinput_touch_stats(lt, &st);
    assert_int_equal(st.events, 9);
    assert_int_equal(st.touch_devices, 1);
    assert_int_equal(st.ignored_slots, 0);
}

static void test_libinput_time_never_decreases(void **state)
{
    struct libinput_device *a = fake_device("/fake/input/event1", "A", 1, 1);
    struct libinput_device *b = fake_device("/fake/input/event2", "B", 1, 1);
    libinput_touch_t *lt = *state = open_ok(&(libinput_touch_desc_t){.sink = sink, .user = &F});
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, a, 0, 0.1, 0.1, 5000000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, b, 1, 0.2, 0.2, 4999000); /* read a little late */
    dispatch(lt);
    assert_int_equal(F.n_out, 2);
    expect(1, INPUT_DOWN, 1, 0.2f, 0.2f, 5.0);
}

static const float CAL[6] = {0.5f, 0.0f, 0.25f, 0.0f, -1.0f, 1.0f}; /* x/2 + 1/4, 1 - y */

/* The device takes the matrix: libinput applies it, the backend must not again. */
static void test_libinput_calibration_by_libinput(void **state)
{
    struct libinput_device *dev = fake_device(TOUCH, "Fake Touch", 1, 1);
    libinput_touch_desc_t desc = desc_for(TOUCH);
    memcpy(desc.calibration, CAL, sizeof CAL);
    libinput_touch_t *lt = *state = open_ok(&desc);
    assert_int_equal(dev->matrix_set, 1);
    assert_memory_equal(dev->matrix, CAL, sizeof CAL);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 0, 0.5, 0.25, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_MOTION, dev, 0, 1.0, 0.0, 2000);
    dispatch(lt);
    expect(0, INPUT_DOWN, 0, 0.5f, 0.75f, 0.001);
    expect(1, INPUT_MOTION, 0, 0.75f, 1.0f, 0.002);
}

/* No matrix support (or refused): the backend applies it itself. */
static void test_libinput_calibration_in_software(void **state)
{
    struct libinput_device *plain = fake_device(TOUCH, "No Matrix", 1, 0);
    struct libinput_device *refuses = fake_device("/fake/input/event8", "Refuses", 1, 1);
    refuses->set_status = LIBINPUT_CONFIG_STATUS_INVALID;
    libinput_touch_desc_t desc = {.sink = sink, .user = &F};
    memcpy(desc.calibration, CAL, sizeof CAL);
    libinput_touch_t *lt = *state = open_ok(&desc);
    assert_true(F.li.is_udev);
    assert_int_equal(plain->matrix_set, 0);
    assert_int_equal(refuses->matrix_set, 0);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, plain, 0, 0.5, 0.25, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, refuses, 1, 1.0, 0.0, 1000);
    dispatch(lt);
    expect(0, INPUT_DOWN, 0, 0.5f, 0.75f, 0.001);
    expect(1, INPUT_DOWN, 1, 0.75f, 1.0f, 0.001);
}

/* Rotation r maps the panel corner that shows the view's top-left to (0,0),
 * and a point off every symmetry axis where the formula says. */
static void test_libinput_rotation(void **state)
{
    static const struct {
        uint32_t rot;
        double corner_x, corner_y; /* panel position of the view's top-left */
        float px, py;              /* where panel (0.25, 0.125) lands */
    } cases[] = {
        {0, 0.0, 0.0, 0.25f, 0.125f},
        {90, 1.0, 0.0, 0.125f, 0.75f},   /* (y, 1-x) */
        {180, 1.0, 1.0, 0.75f, 0.875f},  /* (1-x, 1-y) */
        {270, 0.0, 1.0, 0.875f, 0.25f},  /* (1-y, x) */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        setup(NULL);
        struct libinput_device *dev = fake_device(TOUCH, "Fake Touch", 1, 1);
        libinput_touch_desc_t desc = desc_for(TOUCH);
        desc.rotation = cases[i].rot;
        libinput_touch_t *lt = *state = open_ok(&desc);
        q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 0, cases[i].corner_x, cases[i].corner_y, 1000);
        q_touch(LIBINPUT_EVENT_TOUCH_MOTION, dev, 0, 0.25, 0.125, 2000);
        dispatch(lt);
        print_message("rotation %u\n", cases[i].rot);
        expect(0, INPUT_DOWN, 0, 0.0f, 0.0f, 0.001);
        expect(1, INPUT_MOTION, 0, cases[i].px, cases[i].py, 0.002);
        libinput_touch_close(&lt);
        *state = NULL;
        assert_released();
    }
}

/* Calibration first (device space), then rotation (view space). */
static void test_libinput_calibration_then_rotation(void **state)
{
    struct libinput_device *dev = fake_device(TOUCH, "No Matrix", 1, 0);
    libinput_touch_desc_t desc = desc_for(TOUCH);
    memcpy(desc.calibration, CAL, sizeof CAL);
    desc.rotation = 90;
    libinput_touch_t *lt = *state = open_ok(&desc);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 0, 0.5, 0.25, 1000); /* calibrated (0.5, 0.75) */
    dispatch(lt);
    expect(0, INPUT_DOWN, 0, 0.75f, 0.5f, 0.001);
}

static void test_libinput_ten_slots(void **state)
{
    struct libinput_device *dev = fake_device(TOUCH, "Fake Touch", 1, 1);
    libinput_touch_desc_t desc = desc_for(TOUCH);
    libinput_touch_t *lt = *state = open_ok(&desc);
    for (int s = 0; s < 10; s++)
        q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, s, 0.05 + 0.1 * s, 0.5, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, INPUT_MAX_SLOTS - 1, 0.9, 0.9, 1000);
    q_frame(dev, 1000);
    for (int s = 0; s < 10; s++)
        q_touch(LIBINPUT_EVENT_TOUCH_MOTION, dev, s, 0.05 + 0.1 * s, 0.25, 2000);
    q_frame(dev, 2000);
    dispatch(lt);
    assert_int_equal(F.n_out, 23);
    for (int s = 0; s < 10; s++) {
        expect(s, INPUT_DOWN, (uint32_t)s, (float)(0.05 + 0.1 * s), 0.5f, 0.001);
        expect(12 + s, INPUT_MOTION, (uint32_t)s, (float)(0.05 + 0.1 * s), 0.25f, 0.002);
    }
    expect(10, INPUT_DOWN, INPUT_MAX_SLOTS - 1, 0.9f, 0.9f, 0.001);
    expect(11, INPUT_FRAME, 0, 0, 0, 0.001);
    expect(22, INPUT_FRAME, 0, 0, 0, 0.002);
}

static void test_libinput_slot_out_of_range_ignored(void **state)
{
    struct libinput_device *dev = fake_device(TOUCH, "Fake Touch", 1, 1);
    libinput_touch_desc_t desc = desc_for(TOUCH);
    libinput_touch_t *lt = *state = open_ok(&desc);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, INPUT_MAX_SLOTS, 0.5, 0.5, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 2, 0.25, 0.25, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 40, 0.5, 0.5, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, -1, 0.5, 0.5, 1000);
    q_frame(dev, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_UP, dev, INPUT_MAX_SLOTS, 0, 0, 2000);
    q_frame(dev, 2000);
    dispatch(lt);
    assert_int_equal(F.n_out, 3);
    expect(0, INPUT_DOWN, 2, 0.25f, 0.25f, 0.001);
    expect(1, INPUT_FRAME, 0, 0, 0, 0.001);
    expect(2, INPUT_FRAME, 0, 0, 0, 0.002);
    libinput_touch_stats_t st;
    libinput_touch_stats(lt, &st);
    assert_int_equal(st.ignored_slots, 4);
}

/* Device A vanishes with slots 0 and 2 down (slot 4 it lifted already);
 * device B keeps slot 1 down and goes on. */
static void test_libinput_device_removed_cancels_its_slots(void **state)
{
    struct libinput_device *a = fake_device("/fake/input/event1", "A", 1, 1);
    struct libinput_device *b = fake_device("/fake/input/event2", "B", 1, 1);
    libinput_touch_t *lt = *state = open_ok(&(libinput_touch_desc_t){.sink = sink, .user = &F});
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, a, 0, 0.1, 0.1, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, b, 1, 0.2, 0.2, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, a, 2, 0.3, 0.3, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, a, 4, 0.4, 0.4, 1000);
    q_frame(a, 1000);
    q_touch(LIBINPUT_EVENT_TOUCH_UP, a, 4, 0, 0, 2000);
    q_touch(LIBINPUT_EVENT_TOUCH_MOTION, a, 0, 0.15, 0.1, 2000);
    q_frame(a, 2000);
    dispatch(lt);
    assert_int_equal(F.n_out, 8);

    F.n_out = 0;
    q_push(LIBINPUT_EVENT_DEVICE_REMOVED, a);
    q_touch(LIBINPUT_EVENT_TOUCH_MOTION, b, 1, 0.25, 0.2, 3000);
    q_frame(b, 3000);
    dispatch(lt);
    assert_int_equal(F.n_out, 5);
    expect(0, INPUT_CANCEL, 0, 0, 0, 0.002); /* at the last time seen */
    expect(1, INPUT_CANCEL, 2, 0, 0, 0.002);
    expect(2, INPUT_FRAME, 0, 0, 0, 0.002);
    expect(3, INPUT_MOTION, 1, 0.25f, 0.2f, 0.003);
    expect(4, INPUT_FRAME, 0, 0, 0, 0.003);
    libinput_touch_stats_t st;
    libinput_touch_stats(lt, &st);
    assert_int_equal(st.touch_devices, 1);

    /* B vanishing with nothing down sends nothing; the app goes on. */
    F.n_out = 0;
    q_touch(LIBINPUT_EVENT_TOUCH_UP, b, 1, 0, 0, 4000);
    q_push(LIBINPUT_EVENT_DEVICE_REMOVED, b);
    dispatch(lt);
    assert_int_equal(F.n_out, 1);
    expect(0, INPUT_UP, 1, 0, 0, 0.004);
    libinput_touch_stats(lt, &st);
    assert_int_equal(st.touch_devices, 0);
}

/* A keyboard on the seat: its DEVICE_ADDED, keys and pointer events give nothing. */
static void test_libinput_non_touch_ignored(void **state)
{
    struct libinput_device *touch = fake_device(TOUCH, "Fake Touch", 1, 1);
    struct libinput_device *kbd = fake_device("/fake/input/event0", "Keyboard", 0, 0);
    libinput_touch_t *lt = *state = open_ok(&(libinput_touch_desc_t){.sink = sink, .user = &F});
    q_push(LIBINPUT_EVENT_KEYBOARD_KEY, kbd);
    q_push(LIBINPUT_EVENT_POINTER_MOTION, kbd);
    q_push(LIBINPUT_EVENT_POINTER_BUTTON, kbd);
    q_push(LIBINPUT_EVENT_TABLET_TOOL_AXIS, kbd);
    q_push(LIBINPUT_EVENT_DEVICE_REMOVED, kbd);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, touch, 0, 0.5, 0.5, 1000);
    dispatch(lt);
    assert_int_equal(F.n_out, 1);
    expect(0, INPUT_DOWN, 0, 0.5f, 0.5f, 0.001);
    libinput_touch_stats_t st;
    libinput_touch_stats(lt, &st);
    assert_int_equal(st.touch_devices, 1);
}

#define HINT                                                                                       \
    "permission denied: add the user to the 'input' group (sudo usermod -aG input $USER) or run "   \
    "with access to /dev/input"

static void expect_open_fails(const libinput_touch_desc_t *desc, int code, const char *a, const char *b)
{
    libinput_touch_t *lt = (libinput_touch_t *)&F; /* must be reset to NULL */
    mt_diag_t d = {{0}};
    assert_int_equal(libinput_touch_open(desc, &lt, &d), code);
    assert_null(lt);
    print_message("diag: %s\n", d.msg);
    assert_non_null(strstr(d.msg, a));
    if (b)
        assert_non_null(strstr(d.msg, b));
    assert_null(strchr(d.msg, '\n'));
    assert_released();
    assert_int_equal(F.n_out, 0);
}

static void test_libinput_open_eacces_hint(void **state)
{
    fake_device("/fake/input/event9-eacces", "Locked", 1, 1);
    fake_device("/fake/input/event10-eperm", "Locked too", 1, 1);
    libinput_touch_desc_t desc = desc_for("/fake/input/event9-eacces");
    expect_open_fails(&desc, MT_ERR_IO, "'/fake/input/event9-eacces'", HINT);
    desc.device_path = "/fake/input/event10-eperm";
    expect_open_fails(&desc, MT_ERR_IO, "'/fake/input/event10-eperm'", HINT);
}

static void test_libinput_open_other_failures(void **state)
{
    fake_device("/fake/input/keyboard", "Keyboard", 0, 0);
    libinput_touch_desc_t desc = desc_for("/fake/input/event3-enoent");
    expect_open_fails(&desc, MT_ERR_NOENT, "'/fake/input/event3-enoent'", "no such file");
    desc.device_path = "/fake/input/keyboard";
    expect_open_fails(&desc, MT_ERR_NODEVICE, "'/fake/input/keyboard'", "not a touch device");
    desc.device_path = "/nonexistent-dir/event3"; /* libinput refuses it without opening */
    expect_open_fails(&desc, MT_ERR_NOENT, "'/nonexistent-dir/event3'", "no such file");
    desc.device_path = "/dev/null"; /* opens, but is no input device */
    expect_open_fails(&desc, MT_ERR_NODEVICE, "'/dev/null'", "does not recognise");
}

static void test_libinput_udev_no_touch_device(void **state)
{
    libinput_touch_desc_t desc = {.sink = sink, .user = &F};
    expect_open_fails(&desc, MT_ERR_NODEVICE, "no touch device", "'seat0'");
    assert_true(F.li.is_udev);
    assert_string_equal(F.li.seat, "seat0");
    /* A seat with only a keyboard and a mouse: the same. */
    setup(NULL);
    fake_device("/fake/input/event0", "Keyboard", 0, 0);
    fake_device("/fake/input/event1", "Mouse", 0, 0);
    expect_open_fails(&desc, MT_ERR_NODEVICE, "no touch device", "2 input devices");
}

/* udev: libinput skips devices it cannot open; the cause must be reported. */
static void test_libinput_udev_eacces_hint(void **state)
{
    fake_device("/fake/input/event0", "Keyboard", 0, 0);
    fake_device("/fake/input/event4-eacces", "Touch", 1, 1);
    libinput_touch_desc_t desc = {.sink = sink, .user = &F};
    expect_open_fails(&desc, MT_ERR_IO, "'/fake/input/event4-eacces'", HINT);
}

static void test_libinput_udev_setup_failure(void **state)
{
    F.assign_rc = -1;
    libinput_touch_desc_t desc = {.sink = sink, .user = &F};
    expect_open_fails(&desc, MT_ERR_IO, "cannot assign the seat", "--touch-device");
}

/* A touch device plugged in later gets the calibration too. */
static void test_libinput_udev_hotplug(void **state)
{
    fake_device("/fake/input/event0", "Keyboard", 0, 0);
    fake_device(TOUCH, "Fake Touch", 1, 1);
    libinput_touch_desc_t desc = {.sink = sink, .user = &F};
    memcpy(desc.calibration, CAL, sizeof CAL);
    libinput_touch_t *lt = *state = open_ok(&desc);
    struct libinput_device *late = fake_device("/fake/input/event11", "Late Touch", 1, 1);
    late->fd = -1;
    q_push(LIBINPUT_EVENT_DEVICE_ADDED, late);
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, late, 5, 0.5, 0.25, 1000);
    dispatch(lt);
    assert_int_equal(late->matrix_set, 1);
    expect(0, INPUT_DOWN, 5, 0.5f, 0.75f, 0.001);
    libinput_touch_stats_t st;
    libinput_touch_stats(lt, &st);
    assert_int_equal(st.touch_devices, 2);
}

static void test_libinput_bad_desc(void **state)
{
    libinput_touch_t *lt = NULL;
    mt_diag_t d = {{0}};
    libinput_touch_desc_t desc = desc_for(TOUCH);
    assert_int_equal(libinput_touch_open(NULL, &lt, &d), MT_ERR_INVALID);
    assert_int_equal(libinput_touch_open(&desc, NULL, &d), MT_ERR_INVALID);
    desc.sink = NULL;
    assert_int_equal(libinput_touch_open(&desc, &lt, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "sink"));
    desc = desc_for(TOUCH);
    desc.rotation = 45;
    assert_int_equal(libinput_touch_open(&desc, &lt, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "rotation is 45"));
    desc.rotation = 0;
    desc.calibration[2] = NAN;
    assert_int_equal(libinput_touch_open(&desc, &lt, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "calibration[2]"));
    desc.calibration[2] = INFINITY;
    assert_int_equal(libinput_touch_open(&desc, &lt, &d), MT_ERR_RANGE);
    desc = desc_for("");
    assert_int_equal(libinput_touch_open(&desc, &lt, &d), MT_ERR_INVALID);
    assert_null(lt);
    assert_int_equal(F.li_created + F.udev_created, 0); /* nothing opened */
}

static void test_libinput_null_safe(void **state)
{
    libinput_touch_t *lt = NULL;
    assert_int_equal(libinput_touch_dispatch(NULL), 0);
    assert_int_equal(libinput_touch_fd(NULL), -1);
    libinput_touch_stats_t st = {.events = 7};
    libinput_touch_stats(NULL, &st);
    assert_int_equal(st.events, 0);
    libinput_touch_close(&lt);
    libinput_touch_close(NULL);
    assert_null(lt);
}

static void test_libinput_dispatch_failure(void **state)
{
    struct libinput_device *dev = fake_device(TOUCH, "Fake Touch", 1, 1);
    libinput_touch_desc_t desc = desc_for(TOUCH);
    libinput_touch_t *lt = *state = open_ok(&desc);
    F.dispatch_rc = -ENODEV;
    q_touch(LIBINPUT_EVENT_TOUCH_DOWN, dev, 0, 0.5, 0.5, 1000); /* queued before the failure */
    assert_int_equal(libinput_touch_dispatch(lt), MT_ERR_IO);
    assert_int_equal(F.n_out, 1);
    F.dispatch_rc = 0;
    assert_int_equal(libinput_touch_dispatch(lt), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
#define T(f) cmocka_unit_test_setup_teardown(f, setup, teardown)
        T(test_libinput_down_motion_up),
        T(test_libinput_time_never_decreases),
        T(test_libinput_calibration_by_libinput),
        T(test_libinput_calibration_in_software),
        T(test_libinput_rotation),
        T(test_libinput_calibration_then_rotation),
        T(test_libinput_ten_slots),
        T(test_libinput_slot_out_of_range_ignored),
        T(test_libinput_device_removed_cancels_its_slots),
        T(test_libinput_non_touch_ignored),
        T(test_libinput_open_eacces_hint),
        T(test_libinput_open_other_failures),
        T(test_libinput_udev_no_touch_device),
        T(test_libinput_udev_eacces_hint),
        T(test_libinput_udev_setup_failure),
        T(test_libinput_udev_hotplug),
        T(test_libinput_bad_desc),
        T(test_libinput_null_safe),
        T(test_libinput_dispatch_failure),
#undef T
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
