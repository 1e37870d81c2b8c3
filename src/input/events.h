/* The one touch event stream every input backend (libinput, GLFW mouse, replay script) produces. */
#ifndef MT_INPUT_EVENTS_H
#define MT_INPUT_EVENTS_H

#include <stdint.h>

/* Number of touch slots (simultaneous fingers) the event stream carries;
 * slot ids are 0 .. INPUT_MAX_SLOTS-1. DESIGN §5 asks for at least 10. */
#define INPUT_MAX_SLOTS 16

/* The libinput touch model (DESIGN §5): a finger is a slot that goes
 * DOWN, then MOTION any number of times, then UP (lifted) or CANCEL (the
 * touch was taken away, e.g. the device vanished: drop it without acting on
 * it). FRAME ends a batch of slot changes that happened at the same time;
 * consumers commit the new touch state on FRAME. A FRAME may also come with
 * no change before it (the replay player sends one every time step). */
typedef enum input_event_type {
    INPUT_DOWN,
    INPUT_MOTION,
    INPUT_UP,
    INPUT_CANCEL,
    INPUT_FRAME,
} input_event_type_t;

typedef struct input_event {
    input_event_type_t type;
    uint32_t slot; /* < INPUT_MAX_SLOTS; 0 and meaningless for FRAME */
    float x, y;    /* DOWN/MOTION: position in [0,1]², from the top-left of the view; else 0 */
    double time;   /* seconds, non-decreasing along the stream (the backend's clock) */
} input_event_t;

#endif
