/* The components of the world (data only) and the world-level resources the systems share. */
#ifndef MT_SYSTEMS_COMPONENTS_H
#define MT_SYSTEMS_COMPONENTS_H

#include "anim/recording.h"
#include "core/vmath.h"
#include "ecs/ecs.h"
#include "mesh/mesh.h"
#include "mesh/segment.h"
#include "input/events.h"
#include "input/arcball.h"
#include "input/gesture.h"
#include "render/render.h"
#include "ui/ui.h"

#include <stdbool.h>
#include <stdint.h>

typedef struct render render_t;
typedef struct jobs jobs_t;

/* Model placement: model -> world. The global transform a user makes (the
 * widget, orbit, pan, pinch, twist) is kept as parts and composed into
 * `model` = T(translation) · T(c) · R(rotation) · S(scale) · T(−c), with c
 * the rest box centre, by transform_compose. */
typedef struct transform {
    mat4_t model;
    quat_t rotation;    /* world-space orientation about c */
    vec3_t translation; /* world */
    float scale;        /* uniform, about c */
} transform_t;

/* The identity placement. */
transform_t transform_identity(void);
/* Recomputes t->model from its parts (box of the rest mesh). */
void transform_compose(transform_t *t, const float bmin[3], const float bmax[3]);

/* A deformable model. `rest` is the mesh as loaded (never modified);
 * `current` (rest.vertex_count×3) is what is shown; `topology` is the welded
 * topology of `rest`. The component owns all three (see scene_mesh_release). */
typedef struct mesh_component {
    mesh_t rest;
    float *current;
    mesh_topology_t topology;
    float bmin[3], bmax[3]; /* rest bounding box */
    bool positions_dirty;   /* `current` changed since the renderer last saw it */
    uint64_t positions_version; /* bumps whenever `current` changes (consumers other than the renderer) */
    bool uploaded;          /* the renderer holds this mesh's topology */
} mesh_component_t;

/* The salient parts of a model (issue 3). `seg` is NULL until the job thread
 * has finished partitioning; the frame loop never waits for it. */
typedef struct parts {
    segmentation_t *seg;     /* owned; NULL while pending */
    uint32_t k;              /* shown k, PARTITION_K_MIN..PARTITION_K_MAX */
    bool show;               /* part-colour view */
    bool pending;            /* a partition job is running */
    int error;               /* the job's failure, if it failed (negative MT_ERR_*) */
} parts_t;

/* Handles and regions of interest of a model (issue 4). Handles are set by
 * deform_grab / deform_move / deform_release (the touch system calls them);
 * binding a new set of ROIs runs on the job thread while the frame keeps
 * showing the last result; every frame the bound solvers are evaluated. */
#define DEFORM_MAX_HANDLES 16u

typedef struct deform_handle {
    bool active;
    uint32_t slot;       /* touch slot (or any caller id) */
    uint32_t welded;     /* grabbed welded vertex */
    float t[3];          /* translation from rest, model space */
} deform_handle_t;

typedef struct deform_binding deform_binding_t; /* systems/deform.c */
typedef struct prebind_cache prebind_cache_t;   /* systems/deform.c */

typedef struct deform {
    const void *solver;           /* mt_solver_vtable_t of the solver in use */
    deform_handle_t handles[DEFORM_MAX_HANDLES];
    uint32_t generation;          /* bumps whenever the set of handles changes */
    deform_binding_t *bound;      /* ROIs + solver states for `bound->generation`, or NULL */
    bool bind_pending;            /* a bind job is running */
    int error;                    /* last bind failure (negative MT_ERR_*), 0 if none */
    char error_msg[600];
    double last_bind_wait;        /* seconds from the handle change to the bound result */
    double change_time;           /* when the handle set last changed */
    bool dirty;                   /* targets moved since the last solve */
    prebind_cache_t *prebind;     /* single parts factored in the background (owned) */
    bool last_bind_prebound;      /* the last bind took the prebound fast path */
    uint32_t applied_generation;  /* bound generation whose ROIs `current` holds (0: rest) */

    /* Volume preservation (issue 5, DESIGN §4): after every solve, one λ per
     * ROI restores the whole closed mesh's volume. The solvers never see the
     * corrected positions (thesis fig. 3.12): they are written to the shown
     * mesh only, so switching off shows the uncorrected shape at once. */
    bool volume_on;
    void *volume_mesh;            /* volume_mesh_t (owned), made when first switched on */
    double volume_rest;           /* V0 */
    double volume_shown;          /* volume of what is shown now */
    uint32_t volume_status;       /* volume_status_t of the last correction */
} deform_t;

/* Spins the model about the vertical axis through its box centre. */
typedef struct turntable {
    float angle;         /* radians, current */
    float speed;         /* radians per second */
} turntable_t;

/* World resource: what the render system draws with and where captures go. */
typedef struct render_resource {
    render_t *renderer;
    uint32_t width, height;
    const char *capture_dir;   /* headless: write one PNG per frame here; NULL: none */
    uint32_t captured;         /* frames written so far */
    int error;                 /* first render/capture error (negative MT_ERR_*), 0 if none */
    char error_msg[512];
    render_view_t view;        /* the camera of the last frame drawn (picking uses it) */
    bool have_view;
    render_desc_t desc;        /* how `renderer` was made (scene_render_recover makes it again) */
    uint32_t recoveries;       /* renderers made again after a failure */
    /* Colours shown: part colours (or white) with the bound ROIs highlighted. */
    float *rgb;                /* vertex_count×3 (owned) */
    uint8_t *roi_mask;         /* vertex_count (owned) */
    uint32_t shown_k;          /* part colours shown (0: white) */
    uint32_t shown_roi;        /* ROI generation highlighted (0: none) */
} render_resource_t;

/* World resource: the on-screen controls and the overlay (systems/ui.c). */
typedef struct ui_resource {
    ui_layout_t layout;
    uint32_t width, height;       /* the view size the layout was made for */
    bool hidden;                  /* no bar (clean captures) */
    bool enabled[UI_CONTROL_COUNT];
    uint32_t allowed;             /* controls that may be enabled at all, bit (1u << ui_control_t) (kiosk config) */
    ui_draw_t draw;
    bool atlas_uploaded;
    char notice[256];             /* a message for the user, shown in the status line */
    double notice_left;           /* seconds it stays */
    bool next_model_requested;    /* the app loads the next model between frames */
    uint32_t model_count;         /* models the app can switch between (Next needs two) */
} ui_resource_t;

/* World resource: the touch events of this frame (filled by the input
 * backend before the frame, consumed by the touch system) and what the
 * fingers hold. Issue 6: gestures, picking and handle drags. */
#define TOUCH_QUEUE_MAX 256u

/* What a finger does, decided where it went down (DESIGN §5): a control of
 * the bar, the widget, a handle on the model (Animation mode), or the global
 * transform (outside Animation mode: one finger orbits, two pan, pinch and
 * twist). */
typedef enum touch_role {
    TOUCH_ROLE_NONE,
    TOUCH_ROLE_CONTROL,
    TOUCH_ROLE_WIDGET,
    TOUCH_ROLE_HANDLE,
    TOUCH_ROLE_GLOBAL,
} touch_role_t;

typedef struct touch_slot {
    touch_role_t role;
    bool grabbed;           /* role HANDLE with a live handle */
    uint32_t handle;        /* the deform handle id (unique, not the slot) */
    uint32_t vertex;        /* grabbed input vertex */
    vec3_t target;          /* model-space target of the handle */
    uint64_t pending_since; /* frame of a drag not yet shown (latency), 0 = none */
    int control;            /* role CONTROL: ui_control_t */
    arcball_drag_t drag;    /* role WIDGET / GLOBAL (orbit) */
    quat_t rotation0;       /* the model's rotation when the current arc began */
    bool drag_open;         /* `drag` is running (orbit restarts when the finger count changes) */
    vec3_t velocity;        /* role WIDGET: view-space translation velocity now */
    float x, y;             /* last position */
    uint32_t released;      /* handle id this slot released last (a double tap drops it) */
} touch_slot_t;

/* A handle no finger holds: easing back to rest after its release, or
 * pinned (it keeps the pose until Reset or Pin goes off). */
typedef struct touch_loose {
    bool active;
    bool pinned;
    uint32_t handle;        /* deform handle id */
    uint32_t vertex;        /* input vertex */
    float t0[3];            /* translation when the easing began */
    double elapsed;         /* seconds of easing so far */
} touch_loose_t;

/* How long a released part takes to ease back to rest (thesis §3.4.3). */
#define TOUCH_EASE_SECONDS 0.5

/* The extended Arcball widget (thesis §3.4.2, DESIGN §5). */
typedef struct widget {
    bool open;
    bool follows;           /* setting: the widget follows the model (true) or stays where it opened */
    arcball_t ab;
} widget_t;

typedef struct touch_resource {
    input_event_t queue[TOUCH_QUEUE_MAX];
    uint32_t count;
    gesture_t gesture;
    bool animation;          /* Animation mode: touches on the model grab handles */
    bool pin;                /* Pin: released handles keep the pose */
    touch_slot_t slots[INPUT_MAX_SLOTS];
    touch_loose_t loose[DEFORM_MAX_HANDLES];
    uint32_t next_handle;    /* next deform handle id */
    widget_t widget;
    void *bvh;               /* bvh_t of the model (owned) */
    uint64_t bvh_version;    /* positions_version the BVH boxes were fitted to */
    uint64_t frame;
    uint32_t latency_max;    /* frames between a drag and the frame that shows it */
    bool touched;            /* any touch so far (stops the turntable) */
    /* Undoing a double tap's first touch: the placement at each slot's last
     * down, and at its last tap. */
    transform_t down_transform[INPUT_MAX_SLOTS];
    transform_t tap_transform[INPUT_MAX_SLOTS];
    bool tap_valid[INPUT_MAX_SLOTS];
    uint64_t live_events;    /* events queued by touch_push (backends and scripts; not playback) */
} touch_resource_t;

/* A finger on the Record/Play timeline (touch_slot_t.control for role
 * CONTROL): the record system handles it (systems/record.c). */
#define TOUCH_CONTROL_TIMELINE UI_CONTROL_COUNT

/* World resource: Record, Play and Export (DESIGN §6, systems/record.c).
 *
 * A recording is layers of input (anim/recording.h). Playing it is a
 * deterministic re-simulation: the app goes back to the recording's start
 * state (the preamble: Reset and the settings as they were), waits until the
 * job thread has nothing left to do (the parts are prepared, as they were
 * when the take began), then the record system puts each layer's touches
 * into the frame's touch queue and applies its `ui` commands on the frame
 * they were recorded in. Seeking (resuming after a pause or a scrub,
 * recording from the playhead, Export) re-simulates from the start in
 * frames the app runs without drawing (record_seeking). */
typedef enum record_mode {
    RECORD_IDLE,    /* live: the model is the user's (a recording may exist) */
    RECORD_SEEKING, /* back at the start: settling, then re-simulating up to target_ms */
    RECORD_PLAYING, /* the layers play; with `taking`, a new layer records too */
    RECORD_PAUSED,  /* the frame at the playhead is shown frozen; nothing plays */
} record_mode_t;

typedef struct record_state record_state_t; /* systems/record.c */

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
    ui_timeline_layout_t timeline; /* geometry of this frame (empty: not shown) */
    record_state_t *st;       /* owned */
} record_resource_t;

/* World resource: the job threads (long work off the frame loop). */
typedef struct jobs_resource {
    jobs_t *jobs;
} jobs_resource_t;

/* Component ids of one world, registered by scene_register. */
typedef struct scene_components {
    ecs_comp_t transform;
    ecs_comp_t mesh;
    ecs_comp_t turntable;
    ecs_comp_t parts;
    ecs_comp_t deform;
    ecs_comp_t render;
    ecs_comp_t jobs;
    ecs_comp_t touch;
    ecs_comp_t ui;
    ecs_comp_t record;
    ecs_comp_t kiosk;
} scene_components_t;

/* Registers the components above and the systems of this module: turntable
 * (phase WIDGET) and render (phase RENDER). `sc` must outlive the world.
 * Returns 0 or a negative MT_ERR_*. */
int scene_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
/* The parts module's share of scene_register (parts_t, jobs_resource_t, the jobs system). */
int scene_register_parts(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

/* Creates the model entity from a loaded mesh (ownership moves into the
 * component; *m is zeroed). Returns the entity or ECS_ENTITY_NULL (then `d`
 * says why and *m is freed). */
ecs_entity_t scene_spawn_model(ecs_world_t *w, const scene_components_t *sc, mesh_t *m,
                               float turntable_speed, mt_diag_t *d);

/* The model of the scene (one model at a time) and its mesh and placement;
 * false when there is none. */
bool scene_find_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t *e, mesh_component_t **mc,
                      transform_t **tf);

/* Starts partitioning the model `e` on the job thread (see parts_t). Returns
 * 0, MT_ERR_BUSY (already pending or the pool is full) or MT_ERR_INVALID. */
int scene_request_parts(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t k, bool show);

/* The deform module's share of scene_register (deform_t, the bind and solve systems). */
int scene_register_deform(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
/* The touch module's share of scene_register (touch_resource_t and the touch system). */
int scene_register_touch(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
/* Queues one input event for the next frame (the input backends call it).
 * Returns 0 or MT_ERR_LIMIT when the frame's queue is full (the event is dropped). */
int touch_push(ecs_world_t *w, const scene_components_t *sc, const input_event_t *ev);
void scene_release_touch(ecs_world_t *w, const scene_components_t *sc);

/* The touch system's actions that controls and scripts share (systems/touch.c). */
/* Lets every handle go: fingers' and loose ones; `ease` false drops them at once. */
void touch_release_all(ecs_world_t *w, const scene_components_t *sc, bool ease);
/* Pin on/off: off lets the pinned handles ease back to rest. */
void touch_set_pin(ecs_world_t *w, const scene_components_t *sc, bool on);
/* Opens (centred on the model, or at (x, y) when it stays put) or closes the widget. */
void touch_set_widget(ecs_world_t *w, const scene_components_t *sc, bool open, float x, float y);
/* Reset: every handle dropped, the widget closed, the model back at its rest placement. */
void touch_reset(ecs_world_t *w, const scene_components_t *sc);
/* Handles held by fingers plus loose ones (easing or pinned). */
uint32_t touch_handle_count(const touch_resource_t *tr);

/* Marks the vertices of the bound ROIs per input vertex: 1 moves, 2 fixed
 * ring, 0 elsewhere (mask has rest.vertex_count bytes). Returns the bound
 * generation (0: nothing bound), which changes whenever the ROIs do. */
uint32_t deform_roi_mask(const deform_t *df, const mesh_component_t *mc, uint8_t *mask);

/* Generation of the bound ROIs while handles are bound (0: none). */
uint32_t deform_bound_generation(const deform_t *df);

/* The ui module's share of scene_register (ui_resource_t and the overlay system, phase RENDER). */
int scene_register_ui(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
/* What a tap on control `c` does (replay `ui NAME [on|off|VALUE]`, keys,
 * taps on the bar): `value_kind` is REPLAY_VALUE_NONE (a tap: toggles), _ON,
 * _OFF or _NUMBER (`value`, the parts slider). Returns 0, or MT_ERR_UNSUPPORTED /
 * MT_ERR_RANGE with the reason in `d` (also shown to the user). */
int ui_activate(ecs_world_t *w, const scene_components_t *sc, ui_control_t c, int value_kind, double value,
                mt_diag_t *d);
void scene_release_ui(ecs_world_t *w, const scene_components_t *sc);
/* Shows `msg` in the status line for a few seconds. */
void ui_notice(ecs_world_t *w, const scene_components_t *sc, const char *fmt, ...);

/* The same for a command by its replay name (replay_ui_names): the controls,
 * plus `widget` (open/close as a double tap on the model), `widget-follow`
 * and `layer-remove` [N] (the newest layer, or layer N). Replay `ui` lines
 * and recorded commands go through here. */
int ui_command(ecs_world_t *w, const scene_components_t *sc, const char *name, int value_kind, double value,
               mt_diag_t *d);

/* The record module's share of scene_register (record_resource_t and its
 * systems: input (phase INPUT, after the jobs poll, before the touch
 * system) and frame (phase ANIMATION)). */
int scene_register_record(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
void scene_release_record(ecs_world_t *w, const scene_components_t *sc);
/* Record / Play / Export (ui_activate's share; `value_kind` as there: NONE
 * toggles, ON/OFF set). Takes effect at the start of the next frame. Returns
 * 0, or MT_ERR_UNSUPPORTED / MT_ERR_BUSY with the reason in `d` (also shown). */
int record_transport(ecs_world_t *w, const scene_components_t *sc, ui_control_t c, int value_kind, mt_diag_t *d);
/* Removes layer `index` (0-based; -1: the newest) and saves the recording.
 * MT_ERR_BUSY while recording, MT_ERR_RANGE for no such layer. */
int record_layer_remove(ecs_world_t *w, const scene_components_t *sc, int index, mt_diag_t *d);
/* A setting changed by a control or a command (replay name, see ui_command):
 * while a layer records, it goes into the layer; while the recording plays
 * (not recording), the playback stops first (the change is the user's). */
void record_control_used(ecs_world_t *w, const scene_components_t *sc);
void record_note_ui(ecs_world_t *w, const scene_components_t *sc, const char *name, int value_kind, double value);
/* The timeline is under pixel (x, y) (touch_down gives the finger role CONTROL). */
bool record_timeline_hit(ecs_world_t *w, const scene_components_t *sc, float x, float y);
/* The app runs the next frame now, without drawing, with dt = record_seek_dt
 * (a seek re-simulates; the job threads are waited for after each frame). */
bool record_seeking(ecs_world_t *w, const scene_components_t *sc);
double record_seek_dt(ecs_world_t *w, const scene_components_t *sc);

/* Loads the recording at `path` (a saved recording or any replay script) in
 * place of the current one, without saving it anywhere; Play plays it.
 * Returns 0 or the reader's error (line number in `d`). */
int record_load(ecs_world_t *w, const scene_components_t *sc, const char *path, mt_diag_t *d);
/* Whether a recording is playing (or seeking towards playing) now. */
bool record_playing(ecs_world_t *w, const scene_components_t *sc);

/* Kiosk (issue 8, systems/kiosk.c): after `idle_timeout` seconds without a
 * live touch, Reset and play the attract recording in a loop; the first
 * live touch stops it and resets to a fresh model. */
typedef struct kiosk_resource {
    bool on;
    double idle_timeout;   /* s */
    double idle;           /* s since the last live touch */
    bool attract;          /* the attract loop is running */
    char attract_path[4096];
    uint32_t loops;        /* times the attract recording started */
    uint64_t live_events;  /* touch_push count seen at the last frame */
} kiosk_resource_t;

int scene_register_kiosk(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
/* Switches kiosk mode on (after scene_register). `attract`: a replay script. */
int kiosk_enable(ecs_world_t *w, const scene_components_t *sc, double idle_timeout, const char *attract,
                 mt_diag_t *d);

/* The renderer failed (e.g. the Vulkan device was lost): destroys it and
 * makes everything again from rr->desc — device, pipelines, the mesh, its
 * colours, the font atlas. Returns 0 (rr->error cleared) or the error. */
int scene_render_recover(ecs_world_t *w, const scene_components_t *sc, mt_diag_t *d);

/* Frees what one deform component owns (bindings, prebound parts, volume mesh). */
void deform_free(deform_t *df);
/* Removes the model entity and frees everything it and the touch/render
 * resources hold for it (handles, widget, BVH, colours). The job threads
 * must be idle (they read the mesh). */
void scene_despawn_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e);

/* Frees the deform bindings (solver states); part of scene_release. */
void scene_release_deform(ecs_world_t *w, const scene_components_t *sc);

/* Grabs input vertex `vertex` of model `e` with caller id `slot` (a touch
 * slot): the handle starts at rest (translation 0). Returns 0, MT_ERR_RANGE
 * (vertex out of range), MT_ERR_LIMIT (DEFORM_MAX_HANDLES held), MT_ERR_BUSY
 * (slot already holds a handle) or MT_ERR_INVALID (no such model). */
int deform_grab(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t slot, uint32_t vertex);
/* Sets the handle's translation from rest (model space). MT_ERR_INVALID for an unknown slot. */
int deform_move(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t slot, const float t[3]);
/* Releases the handle of `slot`; the remaining handles are re-bound. */
int deform_release(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t slot);
/* Parts currently prebound (factored with their boundary fixed, waiting for a grab). */
uint32_t deform_prebound_count(const deform_t *df);
/* Switches volume preservation on or off. On needs a closed mesh: an open one
 * gives MT_ERR_UNSUPPORTED with the reason in `d` (shown to the user). */
int deform_set_volume(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, bool on, mt_diag_t *d);
/* ROIs of the bound handle set (0 while nothing is bound or a bind is stale). */
uint32_t deform_bound_roi_count(const deform_t *df);
/* Chooses the solver by name (registry); takes effect at the next bind. */
int deform_set_solver(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, const char *name);

/* Frees what the mesh components own; call before destroying the world
 * and after the job threads are gone. */
void scene_release(ecs_world_t *w, const scene_components_t *sc);

#endif
