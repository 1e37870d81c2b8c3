/* One frame's touch events in a bounded queue that never loses a finger's state: moves of a slot are merged when it is full, never an up or a cancel. */
#ifndef MT_INPUT_EVENT_QUEUE_H
#define MT_INPUT_EVENT_QUEUE_H

#include "input/events.h"

#include <stdint.h>

/* The backends (libinput, the mouse, replay scripts, playback) queue a
 * frame's events between two frames of the touch system. Any number of them
 * may come (a replay step holding a thousand moves, a stalled frame with a
 * backlog of libinput frames); the queue has a fixed capacity (no allocation
 * in the frame path), so when it is full it makes room instead of dropping:
 *   1. FRAME events go (they only batch changes, which the touch system
 *      applies in order anyway), and of the moves of one slot between two of
 *      its downs/ups/cancels only the last stays, in the place of the last:
 *      the slot's final position in the frame, which is all a drag uses;
 *   2. a move that still finds no room is merged into the slot's last queued
 *      move.
 * So a DOWN, UP or CANCEL is never lost: at most INPUT_QUEUE_MAX_DOWNS
 * touches may start in one frame (a replay script with more downs within one
 * 60 Hz step is refused when parsed, REPLAY_MAX_DOWNS_PER_STEP); a DOWN beyond
 * them is left out with its touch (its later moves, up or cancel in the frame
 * are then for a slot the consumer never saw go down, which it ignores: no
 * finger stays stuck). With that bound a queue of INPUT_QUEUE_MIN_CAPACITY
 * always has room after step 1: at most 48 downs, 64 ups or cancels (the
 * downs' and the 16 touches already down), and one move per run between them
 * (112 + 16). */
#define INPUT_QUEUE_MAX_DOWNS 48u
#define INPUT_QUEUE_MIN_CAPACITY (2u * (INPUT_QUEUE_MAX_DOWNS + (INPUT_QUEUE_MAX_DOWNS + INPUT_MAX_SLOTS)) + INPUT_MAX_SLOTS)

typedef enum input_queue_result {
    INPUT_QUEUE_ADDED = 0,    /* appended as it came */
    INPUT_QUEUE_MERGED = 1,   /* queued after merging moves (or FRAMEs) to make room */
    INPUT_QUEUE_LEFT_OUT = 2, /* a DOWN past INPUT_QUEUE_MAX_DOWNS: that touch is left out */
    INPUT_QUEUE_INVALID = -1, /* NULL arguments or cap < INPUT_QUEUE_MIN_CAPACITY */
} input_queue_result_t;

/* Queues `ev` into events[0..*count) of capacity `cap` by the rules above.
 * O(1) while there is room; O(cap) when it is full. Events of a slot keep
 * their order. Not thread-safe (one queue, the frame loop). */
input_queue_result_t input_queue_push(input_event_t *events, uint32_t *count, uint32_t cap, const input_event_t *ev);

#endif
