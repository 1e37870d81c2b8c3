/* The kiosk system (issue 8): the attract loop after an idle timeout, and a fresh model for the next visitor. */
#ifndef MT_SYSTEMS_KIOSK_H
#define MT_SYSTEMS_KIOSK_H

#include "systems/components.h"

/* Phase INPUT, before the recorder: after `idle_timeout` seconds without a
 * live touch it asks (control requests, source KIOSK) for Reset, Pin off
 * and load-play of the attract recording, and again whenever the loop
 * ended; the first live touch asks for Play off, Reset and Animation off
 * before the touch system sees the touch, so the visitor starts on a fresh
 * model. It reads the recorder's mode and the answer to its load request;
 * without a recorder there is no attract loop (said once in the log). */
typedef struct kiosk_resource {
    bool on;
    double idle_timeout;   /* s */
    double idle;           /* s since the last live touch */
    bool attract;          /* the attract loop is running */
    char attract_path[4096];
    uint32_t loops;        /* times the attract recording started */
    uint64_t live_events;  /* input_queue_t.live seen at the last frame */
    uint32_t load_request; /* the load-play request waiting for its answer (0: none) */
    bool told_no_recorder;
} kiosk_resource_t;

/* Registers the kiosk resource and system. Returns 0 or a negative MT_ERR_*. */
int kiosk_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

/* Switches kiosk mode on (after the registration). `attract`: a replay
 * script. Returns 0, MT_ERR_INVALID (no kiosk system) or MT_ERR_RANGE. */
int kiosk_enable(ecs_world_t *w, const scene_components_t *sc, double idle_timeout, const char *attract,
                 mt_diag_t *d);

#endif
