/* The record system's private interface between record.c, record_input.c, record_store.c, record_files.c and record_timeline.c. */
#ifndef MT_SYSTEMS_RECORD_INTERNAL_H
#define MT_SYSTEMS_RECORD_INTERNAL_H

#include "anim/anim.h"
#include "systems/record.h"
#include "systems/world.h"

/* How it works (see record.h):
 *
 * The pass. Playing, recording over the layers and seeking are one thing: a
 * pass re-simulates the recording from its start. It begins by putting the
 * app in the recording's start state (the preamble: `ui reset` and the
 * settings), waits until the job thread is idle (the parts are prepared and
 * prebound, as they were when the first take began; in a freshly started
 * headless replay of the saved file the lead-in gives the same), and then
 * runs its frames: frame j of the pass has the clock RECORDING_LEAD_MS +
 * j × step (headless; the window sums its dt) and gets the stream's
 * commands up to that time: touches go into the input queue (after the live
 * ones, as in the take), `ui` commands into the control queue, which the
 * controls system applies before the frame's touches, as a replay's are.
 * Frames before the target of a seek run without drawing (the app runs them
 * back to back).
 *
 * Requests. The controls of the frame reach the recorder through the control
 * queue (record__take_requests, first thing in its input system): Record,
 * Play and Export are handled after the pass clock moved, in the order they
 * came; layer-remove and load-play at once; every other request (a setting)
 * stops a playback it interrupts and, while a take records, goes into the
 * take stamped with this frame's clock. A tap on the bar reaches the queue in
 * the frame after the finger lifted, as the recording plays it back.
 *
 * Slots. The touch system keys fingers by slot. Live fingers and injected
 * ones share the 16 slots: each keeps its own slot when it is free at its
 * down, else takes the lowest free one (as recording_merge does). A take
 * records its live fingers with the slots the touch system saw; an older
 * layer's finger that had to move during the take is rewritten to the slot
 * it had, so that the merged recording gives the touch system exactly the
 * events of the take.
 *
 * Times. Every queued event is stamped with the frame's simulated time
 * (frames × step headless), so that a tap or a double tap is judged on the
 * same durations live, in playback and in the saved script's replay.
 *
 * What is exact. Headless, a playback gives bit-identical positions and
 * model matrices to the take, and the saved script replayed with --replay
 * gives the same again. In the window the frame times differ from the take's,
 * so playback is as close as the frame rate allows. */

#define EPS_MS 1e-6
#define AUTOSAVE_MS 1000.0
#define PENDING_MAX 64u
#define REMAP_MAX 256u
#define REQUEST_MAX 8u
#define AUTOSAVE_NAME "autosave.replay"

enum { OWN_FREE, OWN_LIVE, OWN_INJECTED };
enum { LIVE_NONE, LIVE_MODEL, LIVE_CONTROL, LIVE_TIMELINE, LIVE_DROPPED };

/* Record / Play / Export, as the pass handles them. */
typedef struct request {
    int what;       /* UI_CONTROL_RECORD, _PLAY, _EXPORT */
    int value_kind; /* REPLAY_VALUE_NONE (toggle), _ON, _OFF */
} request_t;

typedef struct remap {
    uint32_t layer, index, slot; /* the finger whose down is cmds[index] of `layer` moved to `slot` */
} remap_t;

struct record_state {
    ecs_entity_t model;
    recording_stream_t stream;
    size_t next;                /* next stream command to inject */
    recording_layer_t take;
    bool take_open;             /* the take records this frame's live events */
    bool take_pending;          /* it starts at the next pass frame */
    bool first_take;            /* the preamble is captured when the settle ends */
    bool settling;
    bool pass_running;          /* the clock runs and the stream is injected */
    bool pass_first;            /* the next frame is the pass's first */
    uint64_t pass_frames;

    /* Slots (index: live slot / stream slot / physical slot). */
    int8_t live_phys[INPUT_MAX_SLOTS];
    uint8_t live_kind[INPUT_MAX_SLOTS];
    int8_t live_part[INPUT_MAX_SLOTS]; /* timeline part at the down */
    float live_x[INPUT_MAX_SLOTS], live_y[INPUT_MAX_SLOTS]; /* last position */
    int8_t inj_phys[INPUT_MAX_SLOTS];  /* -1 up, -2 dropped */
    uint8_t owner[INPUT_MAX_SLOTS];
    uint32_t take_down;                /* physical slots pressed in the take */
    remap_t remaps[REMAP_MAX];         /* injected fingers moved to another slot in this pass */
    uint32_t remap_count;
    bool cancel_injected;

    input_event_t live_in[INPUT_QUEUE_MAX]; /* this frame's live events, being sorted */
    replay_cmd_t pending[PENDING_MAX]; /* settings of this frame, for the take (stamped with its clock) */
    bool pending_dedupe[PENDING_MAX];  /* a slider's repeat: kept only when it changes the value */
    uint32_t pending_count;
    request_t requests[REQUEST_MAX];   /* Record / Play / Export of this frame, in order */
    uint32_t request_count;
    int insert_at;                     /* >= 0: the preamble goes into the control queue after this request */

    uint64_t sim_frames;
    double sim_now;                    /* s, the stamp of this frame's events */

    /* The frozen picture (PAUSED). */
    bool frozen, frozen_uploaded;
    float *frozen_pos;                 /* nv×3 */
    float frozen_model[16];
    uint32_t nv;

    /* The frames of the current pass (from its start), for scrubbing and Export. */
    anim_store_t *store;
    double *store_t;
    uint32_t store_cap;
    bool store_ok;                     /* every frame of the pass is in it */
    bool store_uniform;                /* every frame had the fixed step */
    uint32_t store_gen;

    double autosave_next;
    bool autosave_busy;
    bool notified_no_dir;
};

/* The resource, or NULL without a recorder. */
record_resource_t *record__res(ecs_world_t *w, const scene_components_t *sc);
static inline double record__seconds(double ms) { return (ms - RECORDING_LEAD_MS) / 1000.0; }

/* record.c: the transport. */
void record__go_idle(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);
void record__pause_at(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);
int record__layer_remove(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, int index, mt_diag_t *d);
void record__request(record_state_t *st, int what, int value_kind);

/* record_input.c: the pass's fingers and commands. */
void record__live_events(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, input_queue_t *in,
                         const input_event_t *live, uint32_t n);
void record__inject(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, input_queue_t *in);
void record__cancel_injected(ecs_world_t *w, const scene_components_t *sc, record_state_t *st);
void record__apply_cmd(ecs_world_t *w, const scene_components_t *sc, record_state_t *st, const char *name,
                       replay_value_kind_t kind, double value);
void record__apply_preamble(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);
void record__capture_preamble(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);

/* record_store.c: the frames of the pass, the frozen picture. */
void record__store_drop(record_state_t *st);
void record__store_begin(record_state_t *st, const mesh_component_t *mc);
void record__store_push(record_state_t *st, const mesh_component_t *mc, const transform_t *tf, double clock,
                        bool uniform);
bool record__store_complete(const record_resource_t *r);
void record__freeze_current(ecs_world_t *w, const scene_components_t *sc, record_state_t *st);
void record__freeze_stored(record_state_t *st, double clock);
void record__unfreeze(ecs_world_t *w, const scene_components_t *sc, record_state_t *st);
void record__show_frozen(ecs_world_t *w, const scene_components_t *sc, record_state_t *st, mesh_component_t *mc,
                         transform_t *tf);

/* record_files.c: saving, autosave and export (jobs). */
void record__notice_fail(ecs_world_t *w, const scene_components_t *sc, const char *what, const mt_diag_t *d);
void record__save(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);
void record__autosave(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);
void record__export_submit(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r);

/* record_timeline.c: the timeline's layout and fingers. */
void record__timeline_layout(ecs_world_t *w, const scene_components_t *sc, const record_resource_t *r);
void record__scrub(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, float px);
void record__timeline_tap(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, int part);

#endif
