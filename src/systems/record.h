/* The record system (DESIGN §6): Record / Play / Export by re-simulation; what it publishes for the others and the app. */
#ifndef MT_SYSTEMS_RECORD_H
#define MT_SYSTEMS_RECORD_H

#include "anim/recording.h"
#include "systems/components.h"

/*
 * A recording is layers of input (anim/recording.h). Playing it is a
 * deterministic re-simulation: the app goes back to the recording's start
 * state (the preamble: Reset and the settings as they were), waits until the
 * job thread has nothing left to do (the parts are prepared, as they were
 * when the take began), then the record system puts each layer's touches
 * into the frame's input queue and its `ui` commands into the control queue
 * on the frame they were recorded in. Seeking (resuming after a pause or a
 * scrub, recording from the playhead, Export) re-simulates from the start in
 * frames the app runs without drawing (record_is_seeking).
 *
 * How it talks to the others (README "How the systems talk"):
 *  - Record, Play, Export, layer-remove and load-play reach it as control
 *    requests, which it takes out of the control queue itself at the start
 *    of its input system (phase INPUT): it must act on them before it feeds
 *    the frame the recording's touches and requests, which the controls and
 *    touch systems then apply in their phases of the same frame. It reads the
 *    other requests of the queue to record them into the take (and to stop a
 *    playback that a control interrupts); it never calls another system.
 *  - It rewrites the frame's input queue (components.h): the live fingers'
 *    slots, the recording's fingers, the timeline's fingers (its own).
 *  - It writes the timeline's layout into ui_resource_t.timeline, where the
 *    touch system hit-tests it.
 * It can be left out: then the controls system answers its requests with
 * "record is not available here" and the overlay greys its buttons.
 *
 * Files: record.c (the resource, its two systems, the requests, the pass
 * and transport state machine), record_input.c (the live fingers and the
 * recording's, injected), record_store.c (the frames of a pass and the
 * frozen picture), record_files.c (saving, autosave and export jobs),
 * record_timeline.c (the timeline's fingers); record_internal.h joins them.
 */

typedef enum record_mode {
    RECORD_IDLE,    /* live: the model is the user's (a recording may exist) */
    RECORD_SEEKING, /* back at the start: settling, then re-simulating up to target_ms */
    RECORD_PLAYING, /* the layers play; with `taking`, a new layer records too */
    RECORD_PAUSED,  /* the frame at the playhead is shown frozen; nothing plays */
} record_mode_t;

typedef struct record_state record_state_t; /* record_internal.h */

/* The record resource. */
typedef struct record_resource {
    recording_t rec;          /* the layers (owned) */
    record_mode_t mode;
    bool taking;              /* a new layer is recorded (PLAYING), or will be once SEEKING ends */
    bool exporting;           /* this pass collects the frames for Export */
    double clock_ms;          /* the pass clock: recording time of this frame */
    double playhead_ms;       /* what the timeline shows (recording time) */
    double target_ms;         /* SEEKING: the time the re-simulation runs to */
    double take_start_ms;     /* where the take in progress began */
    /* Set by the app. */
    double step;              /* s: the fixed step of headless replays (the clock counts
                                 frames × step, exactly); 0: the window (the clock sums dt) */
    char dir[4096];           /* recordings folder; "": recordings are not saved */
    /* Results, for the status line and the report. */
    char path[4096];          /* the saved file of this recording; "" until saved */
    char export_path[4096];   /* the last .glb written; "" if none */
    uint32_t export_targets;  /* its morph targets */
    uint32_t frames;          /* frames of the last pass kept (scrubbing and Export show them) */
    bool export_busy;         /* the .glb is being written (job thread) */
    record_state_t *st;       /* owned */
} record_resource_t;

/* The fixed step of seek frames when the app has none (the window). */
#define RECORD_SEEK_DT (1.0 / 60.0)

/* The app runs the next frame now, without drawing, with dt =
 * record_seek_dt (a seek re-simulates; the job threads are waited for
 * after each frame). NULL-safe (no recorder: never). */
static inline bool record_is_seeking(const record_resource_t *r)
{
    return r && r->mode == RECORD_SEEKING;
}
static inline double record_seek_dt(const record_resource_t *r)
{
    return r && r->step > 0.0 ? r->step : RECORD_SEEK_DT;
}
/* Whether a recording is playing (or seeking towards playing) now. */
static inline bool record_is_playing(const record_resource_t *r)
{
    return r && (r->mode == RECORD_PLAYING || r->mode == RECORD_SEEKING);
}

/* Registers the record resource and its systems: record_input (phase
 * INPUT, after the job results and the kiosk) and record_frame (phase
 * ANIMATION). Returns 0 or a negative MT_ERR_*. */
int record_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
