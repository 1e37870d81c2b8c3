/* Tests for the gesture recogniser: scripted sequences, including strange input. */
#include "helpers.h"

#include <math.h>
#include <string.h>

#include "input/gesture.h"

/* Collects every gesture event of a script and checks the per-slot lifecycle
 * invariant: each TOUCH_DOWN is closed by exactly one RELEASE or CANCEL. */
typedef struct rec {
    gesture_t g;
    gesture_event_t ev[256];
    size_t n;
    int open[INPUT_MAX_SLOTS];
} rec_t;

static void rec_init(rec_t *r)
{
    memset(r, 0, sizeof *r);
    assert_int_equal(gesture_init(&r->g, NULL, NULL), 0);
}

static void check_lifecycle(rec_t *r, const gesture_event_t *e)
{
    assert_true(e->slot < INPUT_MAX_SLOTS);
    switch (e->type) {
    case GESTURE_TOUCH_DOWN:
        assert_int_equal(r->open[e->slot], 0);
        r->open[e->slot] = 1;
        break;
    case GESTURE_RELEASE:
    case GESTURE_CANCEL:
        assert_int_equal(r->open[e->slot], 1);
        r->open[e->slot] = 0;
        break;
    case GESTURE_DRAG:
    case GESTURE_DOUBLE_TAP:
        assert_int_equal(r->open[e->slot], 1);
        break;
    case GESTURE_TAP:
        assert_int_equal(r->open[e->slot], 0); /* sent right after RELEASE */
        break;
    }
}

static size_t feed(rec_t *r, input_event_type_t type, uint32_t slot, float x, float y, double t)
{
    input_event_t in = {type, slot, x, y, t};
    gesture_event_t out[GESTURE_MAX_EVENTS_PER_FEED];
    size_t n = 99;
    assert_int_equal(gesture_feed(&r->g, &in, out, GESTURE_MAX_EVENTS_PER_FEED, &n), 0);
    assert_true(n <= 3);
    for (size_t i = 0; i < n; i++) {
        check_lifecycle(r, &out[i]);
        assert_true(r->n < 256);
        r->ev[r->n++] = out[i];
    }
    return n;
}

static size_t count(const rec_t *r, gesture_type_t type)
{
    size_t c = 0;
    for (size_t i = 0; i < r->n; i++)
        c += r->ev[i].type == type;
    return c;
}

static void test_gesture_tap(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    assert_int_equal(feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0), 1);
    assert_int_equal(r.ev[0].type, GESTURE_TOUCH_DOWN); /* at once, not after the window */
    assert_int_equal(feed(&r, INPUT_FRAME, 0, 0, 0, 1.0), 0);
    /* Jitter inside the slop radius makes no drag. */
    assert_int_equal(feed(&r, INPUT_MOTION, 0, 0.505f, 0.5f, 1.05), 0);
    assert_int_equal(feed(&r, INPUT_UP, 0, 0, 0, 1.1), 2);
    assert_int_equal(r.ev[1].type, GESTURE_RELEASE);
    assert_int_equal(r.ev[2].type, GESTURE_TAP);
    assert_float_equal(r.ev[2].x, 0.505f, 1e-6); /* last known position, not the UP's */
    assert_float_equal(r.ev[2].down_x, 0.5f, 1e-6);
    assert_int_equal(gesture_active_count(&r.g), 0);
    assert_int_equal(r.g.ignored, 0);

    /* A long press is a release but no tap. */
    feed(&r, INPUT_DOWN, 0, 0.2f, 0.2f, 5.0);
    feed(&r, INPUT_UP, 0, 0, 0, 5.3);
    assert_int_equal(r.ev[r.n - 1].type, GESTURE_RELEASE);
    assert_int_equal(count(&r, GESTURE_TAP), 1);
}

static void test_gesture_double_tap(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0);
    feed(&r, INPUT_UP, 0, 0, 0, 1.08);
    /* A second down, another slot id, 0.2 s after the first down, 0.01 away. */
    assert_int_equal(feed(&r, INPUT_DOWN, 1, 0.51f, 0.5f, 1.2), 2);
    assert_int_equal(r.ev[3].type, GESTURE_TOUCH_DOWN);
    assert_int_equal(r.ev[4].type, GESTURE_DOUBLE_TAP);
    assert_int_equal(r.ev[4].slot, 1);
    assert_int_equal(r.ev[4].first_slot, 0);
    assert_float_equal(r.ev[4].first_x, 0.5f, 1e-6);
    assert_float_equal(r.ev[4].first_y, 0.5f, 1e-6);
    /* The second touch is consumed: its motion makes no drag and its UP no tap. */
    assert_int_equal(feed(&r, INPUT_MOTION, 1, 0.7f, 0.5f, 1.25), 0);
    assert_int_equal(feed(&r, INPUT_UP, 1, 0, 0, 1.28), 1);
    assert_int_equal(r.ev[5].type, GESTURE_RELEASE);
    /* The first tap was used up: a third tap right after is a plain tap. */
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.35);
    assert_int_equal(r.ev[r.n - 1].type, GESTURE_TOUCH_DOWN);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), 1);

    /* Too far away: no double tap. */
    rec_init(&r);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0);
    feed(&r, INPUT_UP, 0, 0, 0, 1.08);
    feed(&r, INPUT_DOWN, 0, 0.6f, 0.5f, 1.2);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), 0);
}

static void test_gesture_double_tap_first_moved(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0);
    /* The first touch leaves the slop circle (0.03 > 0.012) and comes back. */
    assert_int_equal(feed(&r, INPUT_MOTION, 0, 0.53f, 0.5f, 1.03), 1);
    assert_int_equal(r.ev[1].type, GESTURE_DRAG);
    assert_float_equal(r.ev[1].x, 0.53f, 1e-6);
    assert_int_equal(feed(&r, INPUT_MOTION, 0, 0.5f, 0.5f, 1.06), 1); /* drags keep coming */
    feed(&r, INPUT_UP, 0, 0, 0, 1.09);
    assert_int_equal(count(&r, GESTURE_TAP), 0);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.2);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), 0);
    assert_int_equal(r.ev[r.n - 1].type, GESTURE_TOUCH_DOWN);
}

static void test_gesture_slow_second_tap(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0);
    feed(&r, INPUT_UP, 0, 0, 0, 1.1);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.31); /* 0.31 s after the first down */
    feed(&r, INPUT_UP, 0, 0, 0, 1.4);
    assert_int_equal(count(&r, GESTURE_TAP), 2);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), 0);

    /* A custom window: the same timing is a double tap with 0.4 s. */
    gesture_desc_t d = {.double_tap_time = 0.4};
    memset(&r, 0, sizeof r);
    assert_int_equal(gesture_init(&r.g, &d, NULL), 0);
    assert_float_equal(r.g.desc.tap_time, 0.25, 1e-12); /* other fields defaulted */
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0);
    feed(&r, INPUT_UP, 0, 0, 0, 1.1);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.31);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), 1);
}

static void test_gesture_ten_slots_drag(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    for (uint32_t s = 0; s < 10; s++)
        feed(&r, INPUT_DOWN, s, 0.05f + 0.09f * (float)s, 0.5f, 1.0);
    feed(&r, INPUT_FRAME, 0, 0, 0, 1.0);
    assert_int_equal(gesture_active_count(&r.g), 10);
    assert_int_equal(count(&r, GESTURE_TOUCH_DOWN), 10);
    for (int step = 1; step <= 5; step++) {
        for (uint32_t s = 0; s < 10; s++)
            feed(&r, INPUT_MOTION, s, 0.05f + 0.09f * (float)s, 0.5f + 0.02f * (float)step,
                 1.0 + 0.016 * step);
        feed(&r, INPUT_FRAME, 0, 0, 0, 1.0 + 0.016 * step);
    }
    assert_int_equal(count(&r, GESTURE_DRAG), 50);
    /* Each drag carries its own slot's current position. */
    for (size_t i = 0; i < r.n; i++)
        if (r.ev[i].type == GESTURE_DRAG)
            assert_float_equal(r.ev[i].x, 0.05f + 0.09f * (float)r.ev[i].slot, 1e-6);
    for (uint32_t s = 0; s < 10; s++)
        feed(&r, INPUT_UP, s, 0, 0, 2.0);
    assert_int_equal(count(&r, GESTURE_RELEASE), 10);
    assert_int_equal(count(&r, GESTURE_TAP), 0);
    assert_int_equal(gesture_active_count(&r.g), 0);
    assert_int_equal(r.g.ignored, 0);
}

static void test_gesture_cancel(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    feed(&r, INPUT_DOWN, 3, 0.5f, 0.5f, 1.0);
    assert_int_equal(feed(&r, INPUT_CANCEL, 3, 0, 0, 1.05), 1);
    assert_int_equal(r.ev[1].type, GESTURE_CANCEL);
    assert_int_equal(count(&r, GESTURE_TAP), 0); /* a cancelled touch is no tap */
    /* ...and no double-tap candidate either. */
    feed(&r, INPUT_DOWN, 3, 0.5f, 0.5f, 1.1);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), 0);

    /* The device vanishes mid-drag: every slot is cancelled, pending taps too. */
    feed(&r, INPUT_DOWN, 5, 0.2f, 0.2f, 1.1);
    feed(&r, INPUT_MOTION, 5, 0.3f, 0.2f, 1.12);
    feed(&r, INPUT_DOWN, 9, 0.8f, 0.8f, 1.12);
    feed(&r, INPUT_UP, 9, 0, 0, 1.14); /* a tap that must not survive the device */
    gesture_event_t out[GESTURE_MAX_EVENTS_PER_FEED];
    size_t n = 0;
    assert_int_equal(gesture_cancel_all(&r.g, 1.2, out, GESTURE_MAX_EVENTS_PER_FEED, &n), 0);
    assert_int_equal(n, 2);
    assert_int_equal(out[0].type, GESTURE_CANCEL);
    assert_int_equal(out[0].slot, 3);
    assert_int_equal(out[1].slot, 5);
    assert_float_equal(out[1].x, 0.3f, 1e-6);
    for (size_t i = 0; i < n; i++)
        check_lifecycle(&r, &out[i]);
    assert_int_equal(gesture_active_count(&r.g), 0);
    size_t before = count(&r, GESTURE_DOUBLE_TAP);
    feed(&r, INPUT_DOWN, 0, 0.8f, 0.8f, 1.25);
    assert_int_equal(count(&r, GESTURE_DOUBLE_TAP), before);

    /* Too small an output buffer is a caller error and changes nothing. */
    input_event_t up = {INPUT_UP, 0, 0, 0, 1.3};
    assert_int_equal(gesture_feed(&r.g, &up, out, 2, &n), MT_ERR_LIMIT);
    assert_int_equal(n, 0);
    assert_int_equal(gesture_active_count(&r.g), 1);
    assert_int_equal(gesture_feed(NULL, &up, out, GESTURE_MAX_EVENTS_PER_FEED, &n),
                     MT_ERR_INVALID);
    assert_int_equal(gesture_cancel_all(&r.g, 1.3, out, 1, &n), MT_ERR_LIMIT);
}

static void test_gesture_up_without_down(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    assert_int_equal(feed(&r, INPUT_UP, 2, 0, 0, 1.0), 0);
    assert_int_equal(feed(&r, INPUT_MOTION, 2, 0.5f, 0.5f, 1.0), 0);
    assert_int_equal(feed(&r, INPUT_CANCEL, 2, 0, 0, 1.0), 0);
    assert_int_equal(feed(&r, INPUT_DOWN, INPUT_MAX_SLOTS, 0.5f, 0.5f, 1.0), 0);
    assert_int_equal(feed(&r, INPUT_DOWN, UINT32_MAX, 0.5f, 0.5f, 1.0), 0);
    assert_int_equal(feed(&r, INPUT_DOWN, 1, NAN, 0.5f, 1.0), 0);
    assert_int_equal(feed(&r, (input_event_type_t)42, 1, 0.5f, 0.5f, 1.0), 0);
    assert_int_equal(r.g.ignored, 7);
    assert_int_equal(gesture_active_count(&r.g), 0);
    /* Then a normal tap still works, and the slot released twice is ignored. */
    feed(&r, INPUT_DOWN, 2, 0.5f, 0.5f, 1.1);
    feed(&r, INPUT_UP, 2, 0, 0, 1.2);
    assert_int_equal(feed(&r, INPUT_UP, 2, 0, 0, 1.21), 0);
    assert_int_equal(count(&r, GESTURE_TAP), 1);
    assert_int_equal(r.g.ignored, 8);
}

static void test_gesture_down_twice(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    feed(&r, INPUT_DOWN, 4, 0.3f, 0.3f, 1.0);
    /* The device lost the UP: the old touch is cancelled, the new one starts. */
    assert_int_equal(feed(&r, INPUT_DOWN, 4, 0.7f, 0.7f, 1.5), 2);
    assert_int_equal(r.ev[1].type, GESTURE_CANCEL);
    assert_float_equal(r.ev[1].x, 0.3f, 1e-6);
    assert_int_equal(r.ev[2].type, GESTURE_TOUCH_DOWN);
    assert_float_equal(r.ev[2].x, 0.7f, 1e-6);
    assert_int_equal(r.g.ignored, 1);
    assert_int_equal(gesture_active_count(&r.g), 1);
    feed(&r, INPUT_UP, 4, 0, 0, 1.6);
    assert_int_equal(count(&r, GESTURE_TAP), 1); /* timed from the second down */
    assert_int_equal(gesture_active_count(&r.g), 0);
}

static void test_gesture_time_backwards(void **state)
{
    (void)state;
    rec_t r;
    rec_init(&r);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 10.0);
    /* An UP stamped before its DOWN is clamped to 10.0: duration 0, a tap. */
    feed(&r, INPUT_UP, 0, 0, 0, 9.0);
    assert_int_equal(r.ev[2].type, GESTURE_TAP);
    assert_true(r.ev[2].time == 10.0);
    feed(&r, INPUT_DOWN, 1, 0.5f, 0.5f, INFINITY);
    assert_true(r.ev[3].time == 10.0);
    assert_int_equal(r.ev[4].type, GESTURE_DOUBLE_TAP);
}

static void test_gesture_desc_invalid(void **state)
{
    (void)state;
    gesture_t g;
    mt_diag_t diag = {{0}};
    gesture_desc_t d = {.slop_radius = -1.0f};
    assert_int_equal(gesture_init(&g, &d, &diag), MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "slop_radius"));
    d = (gesture_desc_t){.tap_time = NAN};
    assert_int_equal(gesture_init(&g, &d, &diag), MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "tap_time"));
    assert_int_equal(gesture_init(NULL, NULL, &diag), MT_ERR_INVALID);
}

static void test_gesture_aspect_slop(void **state)
{
    (void)state;
    /* On a 16:10 view a horizontal 0.01 is 0.016 view heights: past the slop. */
    rec_t r;
    memset(&r, 0, sizeof r);
    gesture_desc_t d = {.aspect = 1.6f};
    assert_int_equal(gesture_init(&r.g, &d, NULL), 0);
    feed(&r, INPUT_DOWN, 0, 0.5f, 0.5f, 1.0);
    assert_int_equal(feed(&r, INPUT_MOTION, 0, 0.5f, 0.51f, 1.01), 0);
    assert_int_equal(feed(&r, INPUT_MOTION, 0, 0.51f, 0.5f, 1.02), 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gesture_tap),
        cmocka_unit_test(test_gesture_double_tap),
        cmocka_unit_test(test_gesture_double_tap_first_moved),
        cmocka_unit_test(test_gesture_slow_second_tap),
        cmocka_unit_test(test_gesture_ten_slots_drag),
        cmocka_unit_test(test_gesture_cancel),
        cmocka_unit_test(test_gesture_up_without_down),
        cmocka_unit_test(test_gesture_down_twice),
        cmocka_unit_test(test_gesture_time_backwards),
        cmocka_unit_test(test_gesture_desc_invalid),
        cmocka_unit_test(test_gesture_aspect_slop),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
