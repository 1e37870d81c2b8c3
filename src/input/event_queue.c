/* The bounded touch-event queue of one frame (event_queue.h): append, and when full merge moves and FRAMEs instead of dropping. */
#include "input/event_queue.h"

#include <stdbool.h>
#include <stddef.h>

_Static_assert(INPUT_QUEUE_MIN_CAPACITY <= 256u, "the app's queue (256) must hold the bound");

static bool is_change(input_event_type_t t)
{
    return t == INPUT_DOWN || t == INPUT_UP || t == INPUT_CANCEL;
}

/* Step 1 of the rules: FRAMEs and every move but the last of each run go
 * (a run: a slot's moves between two of its changes), in place and stable. */
static void merge_moves(input_event_t *q, uint32_t *count)
{
    bool kept[INPUT_MAX_SLOTS] = {false}; /* a later move of the slot's run is kept */
    /* Backwards: the first move met in a run is its last. Marked entries get
     * slot UINT32_MAX; events with a bad slot are dropped too (consumers
     * ignore them). */
    for (uint32_t i = *count; i-- > 0;) {
        input_event_t *e = &q[i];
        if (e->type == INPUT_FRAME || e->slot >= INPUT_MAX_SLOTS) {
            e->slot = UINT32_MAX;
        } else if (e->type == INPUT_MOTION) {
            if (kept[e->slot])
                e->slot = UINT32_MAX;
            else
                kept[e->slot] = true;
        } else if (is_change(e->type)) {
            kept[e->slot] = false; /* earlier moves belong to an earlier run */
        }
    }
    uint32_t k = 0;
    for (uint32_t i = 0; i < *count; i++)
        if (q[i].slot != UINT32_MAX)
            q[k++] = q[i];
    *count = k;
}

input_queue_result_t input_queue_push(input_event_t *events, uint32_t *count, uint32_t cap, const input_event_t *ev)
{
    if (!events || !count || !ev || cap < INPUT_QUEUE_MIN_CAPACITY || *count > cap)
        return INPUT_QUEUE_INVALID;
    if (ev->type == INPUT_DOWN) {
        uint32_t downs = 0;
        for (uint32_t i = 0; i < *count; i++)
            downs += events[i].type == INPUT_DOWN;
        if (downs >= INPUT_QUEUE_MAX_DOWNS)
            return INPUT_QUEUE_LEFT_OUT;
    }
    if (*count < cap) {
        events[(*count)++] = *ev;
        return INPUT_QUEUE_ADDED;
    }
    merge_moves(events, count);
    if (*count < cap) {
        if (ev->type != INPUT_FRAME) /* a FRAME now would only be merged away again */
            events[(*count)++] = *ev;
        return INPUT_QUEUE_MERGED;
    }
    /* Still full: the bound (event_queue.h) leaves room for every change of
     * touches that went down, so this is a move, or an event the bound does
     * not cover (an up of a slot that is not down). A move replaces its
     * slot's last queued move when that is the slot's last event. */
    for (uint32_t i = *count; i-- > 0;) {
        if (events[i].slot != ev->slot)
            continue;
        if (events[i].type == INPUT_MOTION && ev->type == INPUT_MOTION) {
            events[i] = *ev;
            return INPUT_QUEUE_MERGED;
        }
        break;
    }
    return INPUT_QUEUE_LEFT_OUT;
}
