/* The frame's touch-event queue (src/input/event_queue.h): moves merged when full, never a down, up or cancel lost. */
#include "helpers.h"

#include "input/event_queue.h"

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#define CAP 256u

static input_event_t ev(input_event_type_t type, uint32_t slot, float x, double t)
{
    return (input_event_t){.type = type, .slot = slot, .x = x, .y = 0.5f, .time = t};
}

static void test_event_queue_appends_while_there_is_room(void **state)
{
    (void)state;
    input_event_t q[CAP];
    uint32_t n = 0;
    assert_int_equal(input_queue_push(q, &n, CAP, &(input_event_t){.type = INPUT_DOWN, .slot = 3, .x = 0.1f}),
                     INPUT_QUEUE_ADDED);
    for (int i = 0; i < 100; i++)
        assert_int_equal(input_queue_push(q, &n, CAP, &(input_event_t){.type = INPUT_MOTION, .slot = 3, .x = 0.2f}),
                         INPUT_QUEUE_ADDED);
    assert_int_equal(input_queue_push(q, &n, CAP, &(input_event_t){.type = INPUT_FRAME}), INPUT_QUEUE_ADDED);
    assert_int_equal(n, 102); /* nothing merged while there is room: the consumer sees every event */
    assert_int_equal(q[0].type, INPUT_DOWN);
    assert_int_equal(q[101].type, INPUT_FRAME);
    /* Misuse. */
    assert_int_equal(input_queue_push(q, &n, 16, &q[0]), INPUT_QUEUE_INVALID);
    assert_int_equal(input_queue_push(NULL, &n, CAP, &q[0]), INPUT_QUEUE_INVALID);
}

/* The case: a thousand moves in one frame, then the up. */
static void test_event_queue_thousand_moves_then_up(void **state)
{
    (void)state;
    input_event_t q[CAP];
    uint32_t n = 0;
    input_event_t e = ev(INPUT_DOWN, 0, 0.0f, 0.0);
    assert_int_equal(input_queue_push(q, &n, CAP, &e), INPUT_QUEUE_ADDED);
    for (int i = 1; i <= 1000; i++) {
        e = ev(INPUT_MOTION, 0, (float)i / 1000.0f, i * 1e-5);
        assert_true(input_queue_push(q, &n, CAP, &e) >= 0);
    }
    e = ev(INPUT_UP, 0, 0.0f, 0.02);
    assert_true(input_queue_push(q, &n, CAP, &e) >= 0);
    assert_true(n <= CAP);
    assert_int_equal(q[0].type, INPUT_DOWN);
    assert_int_equal(q[n - 1].type, INPUT_UP);
    /* The last move before the up carries the last position. */
    assert_int_equal(q[n - 2].type, INPUT_MOTION);
    assert_float_equal(q[n - 2].x, 1.0f, 0.0f);
}

/* A consumer's view of a stream: per slot, the changes in order and, before
 * each change (and at the end), the position of the run's last move. */
typedef struct view {
    uint32_t changes[INPUT_MAX_SLOTS][512];
    float last_x[INPUT_MAX_SLOTS][512];
    uint32_t count[INPUT_MAX_SLOTS];
    float run_x[INPUT_MAX_SLOTS];
    bool run_moved[INPUT_MAX_SLOTS];
} view_t;

static void view_of(const input_event_t *s, uint32_t n, view_t *v)
{
    memset(v, 0, sizeof *v);
    for (uint32_t i = 0; i < n; i++) {
        uint32_t slot = s[i].slot;
        if (s[i].type == INPUT_FRAME)
            continue;
        assert_true(slot < INPUT_MAX_SLOTS);
        if (s[i].type == INPUT_MOTION) {
            v->run_x[slot] = s[i].x;
            v->run_moved[slot] = true;
            continue;
        }
        uint32_t k = v->count[slot]++;
        assert_true(k < 512);
        v->changes[slot][k] = (uint32_t)s[i].type;
        v->last_x[slot][k] = v->run_moved[slot] ? v->run_x[slot] : -1.0f;
        v->run_moved[slot] = false;
    }
}

/* Random frames obeying the touch model (a slot goes down, moves, goes up or
 * is cancelled), up to 4000 events and INPUT_QUEUE_MAX_DOWNS downs each: the
 * queue gives every slot the same changes, and before each the same last
 * position, as the full stream. */
static void test_event_queue_random_frames_lose_no_change(void **state)
{
    (void)state;
    uint64_t rng = 12345;
    static input_event_t full[8192];
    static view_t want, got;
    for (int frame = 0; frame < 300; frame++) {
        bool down[INPUT_MAX_SLOTS] = {false};
        uint32_t already = (uint32_t)(frame % 7); /* touches down before this frame */
        for (uint32_t s = 0; s < already; s++)
            down[s] = true;
        uint32_t n_full = 0, downs = 0, len = 50 + (uint32_t)(frame * 13 % 4000);
        while (n_full < len) {
            rng = rng * 6364136223846793005ull + 1442695040888963407ull;
            uint32_t r = (uint32_t)(rng >> 33), s = r % INPUT_MAX_SLOTS, what = (r >> 8) % 100;
            float x = (float)((r >> 12) % 1000) / 1000.0f;
            input_event_t e;
            if (!down[s] && downs < INPUT_QUEUE_MAX_DOWNS && what < 10) {
                e = ev(INPUT_DOWN, s, x, 0);
                down[s] = true;
                downs++;
            } else if (down[s] && what < 8) {
                e = ev(what < 6 ? INPUT_UP : INPUT_CANCEL, s, 0, 0);
                down[s] = false;
            } else if (down[s]) {
                e = ev(INPUT_MOTION, s, x, 0);
            } else if (what > 97) {
                e = ev(INPUT_FRAME, 0, 0, 0);
            } else {
                continue;
            }
            full[n_full++] = e;
        }
        input_event_t q[CAP];
        uint32_t n = 0;
        for (uint32_t i = 0; i < n_full; i++) {
            input_queue_result_t res = input_queue_push(q, &n, CAP, &full[i]);
            if (res == INPUT_QUEUE_LEFT_OUT || res == INPUT_QUEUE_INVALID)
                fail_msg("frame %d: event %u of %u (type %d) was not queued", frame, i, n_full, full[i].type);
            assert_true(n <= CAP);
        }
        view_of(full, n_full, &want);
        view_of(q, n, &got);
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
            assert_int_equal(got.count[s], want.count[s]);
            for (uint32_t k = 0; k < want.count[s]; k++) {
                assert_int_equal(got.changes[s][k], want.changes[s][k]);
                assert_float_equal(got.last_x[s][k], want.last_x[s][k], 0.0f);
            }
            /* The final position of a touch still down. */
            assert_int_equal(got.run_moved[s], want.run_moved[s]);
            if (want.run_moved[s])
                assert_float_equal(got.run_x[s], want.run_x[s], 0.0f);
        }
    }
}

/* Past INPUT_QUEUE_MAX_DOWNS downs in one frame a new touch is left out,
 * whatever the room, so the ups of the others always fit. */
static void test_event_queue_leaves_out_downs_past_the_bound(void **state)
{
    (void)state;
    input_event_t q[CAP];
    uint32_t n = 0;
    for (uint32_t i = 0; i < INPUT_QUEUE_MAX_DOWNS; i++) {
        input_event_t d = ev(INPUT_DOWN, i % INPUT_MAX_SLOTS, 0.5f, 0), u = ev(INPUT_UP, i % INPUT_MAX_SLOTS, 0, 0);
        assert_int_equal(input_queue_push(q, &n, CAP, &d), INPUT_QUEUE_ADDED);
        assert_int_equal(input_queue_push(q, &n, CAP, &u), INPUT_QUEUE_ADDED);
    }
    input_event_t d = ev(INPUT_DOWN, 0, 0.5f, 0);
    assert_int_equal(input_queue_push(q, &n, CAP, &d), INPUT_QUEUE_LEFT_OUT);
    assert_int_equal(n, 2 * INPUT_QUEUE_MAX_DOWNS);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_event_queue_appends_while_there_is_room),
        cmocka_unit_test(test_event_queue_thousand_moves_then_up),
        cmocka_unit_test(test_event_queue_random_frames_lose_no_change),
        cmocka_unit_test(test_event_queue_leaves_out_downs_past_the_bound),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
