/* The world's shared data (data only): the model's components, handles, and the world resources every system may read. */
#ifndef MT_SYSTEMS_COMPONENTS_H
#define MT_SYSTEMS_COMPONENTS_H

#include "core/vmath.h"
#include "ecs/ecs.h"
#include "input/events.h"
#include "input/replay.h"
#include "mesh/mesh.h"
#include "mesh/segment.h"
#include "render/render.h"
#include "ui/ui.h"

#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

/*
 * What lives where (README "How the systems talk"):
 *  - here: the components of the model entity (transform, mesh, parts,
 *    turntable), the Handle component, and the world resources that several
 *    systems share (the frame's input events, the control requests, the
 *    notice, the control bar, the renderer, the job threads);
 *  - systems/<name>.h: one header per system with the data it publishes for
 *    the others (deform_t, touch_resource_t, record_resource_t,
 *    kiosk_resource_t) and its registration function for the app;
 *  - systems/world.h: the helpers that register no system (finding the
 *    model, spawning it, posting a notice or a request, making a handle).
 * A system never calls another system's functions: it reads the world, and
 * it asks for something by writing a request (control_queue_t) or a wanted
 * state into a component that the owning system acts on in its own phase.
 */

typedef struct render render_t;
typedef struct jobs jobs_t;

/* ---- the model entity ------------------------------------------------------ */

/* Model placement: model -> world. The global transform a user makes (the
 * widget, orbit, pan, pinch, twist) is kept as parts and composed into
 * `model` = T(translation) · T(c) · R(rotation) · U · S(scale) · T(−c), with c
 * the rest box centre and U the model's upright rotation (its up axis to +Y,
 * mesh_component_t.upright), by transform_compose (world.h). */
typedef struct transform {
    mat4_t model;
    quat_t rotation;    /* world-space orientation about c */
    vec3_t translation; /* world */
    float scale;        /* uniform, about c */
} transform_t;

/* A deformable model. `rest` is the mesh as loaded (never modified);
 * `current` (rest.vertex_count×3) is what is shown; `topology` is the welded
 * topology of `rest`. The component owns all three (freed when the model
 * entity goes, world_despawn_model). */
typedef struct mesh_component {
    mesh_t rest;
    float *current;
    mesh_topology_t topology;
    float bmin[3], bmax[3];     /* rest bounding box */
    quat_t upright;             /* the file's up axis to +Y (mesh_up_rotation), about the box centre */
    float view_bmin[3], view_bmax[3]; /* the rest box stood up (world, before the user's transform):
                                       * what the camera frames */
    bool front_pz;              /* the model's front faces +Z (glTF's convention; files stood up from Z):
                                 * the default view looks at it from there (else from -Z, Spot's front) */
    bool positions_dirty;       /* `current` changed since the renderer last saw it */
    uint64_t positions_version; /* bumps whenever `current` changes (consumers other than the renderer) */
    bool uploaded;              /* the renderer holds this mesh's topology */
} mesh_component_t;

/* The salient parts of a model (issue 3, systems/parts.h). `seg` is NULL
 * until the job thread has finished partitioning; the frame loop never
 * waits for it. The controls system writes `k` and `show`. */
/* A part edit asked for (issue 14): a split or merge of level edit.k
 * (partition_edit_t, welded vertices), or Reset parts (every level). */
#define PARTS_EDIT_RESET 0u /* kind of a Reset parts request (partition_edit_kind_t starts at 1) */
#define PARTS_EDIT_QUEUE 4u

typedef struct parts {
    segmentation_t *seg; /* owned; NULL while pending */
    uint32_t k;          /* the level grabs and the view use: PARTITION_K_AUTO (the default) or 5..9 */
    bool show;           /* part-colour view */
    bool pending;        /* a partition job is running */
    /* While pending: how far the job is, in thousandths (the job thread
     * writes it, the status line reads it; NULL when no job runs). */
    const atomic_uint *progress;
    int error;           /* the job's failure, if it failed (negative MT_ERR_*) */
    /* Edits by hand: the touch system and the controls system queue them
     * (`want`, kind PARTITION_EDIT_SPLIT/MERGE or PARTS_EDIT_RESET); the parts
     * system applies them, in order, once no job reads the parts
     * (systems/parts.h). `edit_generation` bumps whenever an edit or a reset
     * changed the parts: the tint and the prebound parts follow it. */
    partition_edit_t want[PARTS_EDIT_QUEUE];
    uint32_t want_count;
    uint32_t edit_generation;
} parts_t;

/* Spins the model about the vertical axis through its box centre (systems/scene.h). */
typedef struct turntable {
    float angle; /* radians, current */
    float speed; /* radians per second */
} turntable_t;

/* ---- handles --------------------------------------------------------------- */

/* Handles a model may have at once (held by fingers, easing back or pinned). */
#define HANDLE_MAX 16u

typedef enum handle_state {
    HANDLE_HELD,   /* a finger holds it (touch slot `slot`) */
    HANDLE_EASING, /* let go: easing back to rest (thesis §3.4.3) */
    HANDLE_PINNED, /* let go with Pin on: keeps the pose until Reset or Pin off */
} handle_state_t;

/* A grabbed point of a model: an entity of its own, so that a handle comes
 * and goes with a finger as ecs.h's sparse sets intend. The touch system
 * makes, moves and removes them (through world.h's handle_* helpers, which
 * keep the rules in one place); the deform system reads them every frame and
 * notices by itself when the set changed. */
typedef struct handle {
    ecs_entity_t model;  /* the model entity it deforms */
    uint32_t index;      /* 0..HANDLE_MAX-1: the lowest index free among the model's handles when it was
                            made; the deform system orders a set by it, so that a set's order never
                            depends on how the component storage happens to be ordered */
    uint32_t vertex;     /* grabbed input vertex */
    float t[3];          /* translation from rest, model space: what the solver gets */
    uint32_t moves;      /* bumped by every write of `t` (handle_move): the deform system solves again */
    handle_state_t state;
    uint32_t slot;       /* HELD: the touch slot holding it */
    float t0[3];         /* EASING: where the easing began (`reached` when known, else `t`) */
    float reached[3];    /* the grabbed vertex's displacement in the solver's last pose (written by the deform
                            system's solve): `t` with hard constraints, short of it where a soft handle
                            could not follow (the default solver past reach) */
    bool have_reached;   /* `reached` was written since the grab */
    double elapsed;      /* EASING: seconds of easing so far */
} handle_t;

/* ---- world resources ------------------------------------------------------- */

/* The renderer, what it draws with and where captures go (systems/scene.h). */
typedef struct render_resource {
    render_t *renderer;
    uint32_t width, height;
    const char *capture_dir; /* headless: write one PNG per frame here; NULL: none */
    uint32_t captured;       /* frames written so far */
    int error;               /* first render/capture error (negative MT_ERR_*), 0 if none */
    char error_msg[512];
    render_view_t view;      /* the camera of the last frame drawn (picking uses it) */
    bool have_view;
    render_desc_t desc;      /* how `renderer` was made (scene_render_recover makes it again) */
    uint32_t recoveries;     /* renderers made again after a failure */
    /* The tint over the model: part colours with the bound ROIs highlighted,
     * replacing the surface of a plain model and mixed over a textured or
     * coloured one so that its texture stays readable (render_set_tint). */
    float *rgba;             /* vertex_count×4 (owned by the render system) */
    uint32_t shown_k;        /* part colours shown: their k + 1 (0: none) */
    uint32_t shown_edits;    /* parts_t.edit_generation of the part colours shown */
    uint32_t shown_roi;      /* ROI generation highlighted (0: none) */
    bool plain;              /* show the plain model: no textures, colours or materials (the Plain
                              * control; the controls system writes it) */
    bool shown_plain;        /* `plain` as the tint was made for */
} render_resource_t;

/* The job threads (long work off the frame loop). */
typedef struct jobs_resource {
    jobs_t *jobs;
} jobs_resource_t;

/* The touch events of this frame: queued by the input backends and scripts
 * between frames (input_push), rewritten by the recorder (its slots, the
 * recording's fingers), consumed by the touch system. Always through
 * input_queue_push (input/event_queue.h), which merges moves when it is full
 * and never drops a down, up or cancel. */
#define INPUT_QUEUE_MAX 256u
_Static_assert(INPUT_QUEUE_MAX >= INPUT_QUEUE_MIN_CAPACITY, "the queue holds every change of a frame");

typedef struct input_queue {
    input_event_t events[INPUT_QUEUE_MAX];
    uint32_t count;
    uint64_t live; /* events queued by input_push so far (backends and scripts, not playback) */
} input_queue_t;

/* The message for the user in the status line (notice_post, world.h). */
#define NOTICE_SECONDS 4.0

typedef struct notice {
    char text[256];
    double seconds_left; /* the overlay shows it while > 0 */
    uint32_t serial;     /* bumps with every notice */
} notice_t;

/* The control bar: where its controls and the timeline are, what is enabled
 * (the overlay system lays it out and draws it; the touch system hit-tests it). */
typedef struct ui_resource {
    ui_layout_t layout;
    uint32_t width, height;        /* the view size the layout was made for */
    bool hidden;                   /* no bar (clean captures) */
    bool enabled[UI_CONTROL_COUNT];
    uint32_t allowed;              /* controls that may be enabled at all, bit (1u << ui_control_t) (kiosk config) */
    ui_timeline_layout_t timeline; /* the recorder's timeline this frame (empty: not shown) */
    ui_draw_t draw;                /* the overlay system's draw list */
    bool atlas_uploaded;
    bool next_model_requested;     /* the app loads the next model between frames */
    uint32_t model_count;          /* models the app can switch between (Next needs two) */
} ui_resource_t;

/* ---- control requests ------------------------------------------------------ */

/* Everything that asks the app to do something a control of the bar does:
 * a tap on the bar, a key, a replay script's `ui` line, the recording being
 * played back, the kiosk. They queue a request (control_push, world.h); ONE
 * system, controls (phase CONTROLS), applies them in the order they came by
 * writing data: the touch system's action list, the deform component's
 * wanted volume state, the parts' k, the bar's Next flag. Record, Play,
 * Export, layer-remove and load-play are the recorder's: it takes them out
 * of the queue itself in its input system (phase INPUT, before the controls
 * system), because it must act on them before it feeds the frame the
 * recording's own requests; the recorder reads the other requests too, to
 * record them. Without a recorder, the controls system answers them with
 * "... is not available here". */
#define CONTROL_QUEUE_MAX 128u
#define CONTROL_PATHS 2u
#define CONTROL_PATH_MAX 4096u
#define CONTROL_MSG_MAX 512u

typedef enum control_source {
    CONTROL_SOURCE_TOUCH,    /* a tap on the bar (takes effect in the next frame's CONTROLS phase) */
    CONTROL_SOURCE_KEY,      /* a keyboard shortcut */
    CONTROL_SOURCE_SCRIPT,   /* a replay script's `ui` line */
    CONTROL_SOURCE_PLAYBACK, /* the recording being played (never recorded again) */
    CONTROL_SOURCE_KIOSK,    /* the kiosk's attract loop */
} control_source_t;

/* What a request asks for: a control of the bar (ui_control_t) or one of these. */
typedef enum control_command {
    CONTROL_WIDGET = UI_CONTROL_COUNT, /* the widget open/closed, centred (as a double tap on the model) */
    CONTROL_WIDGET_FOLLOW,             /* whether the widget follows the model */
    CONTROL_LAYER_REMOVE,              /* value: layer 1..; no value: the newest */
    CONTROL_LOAD_PLAY,                 /* path: a recording or replay script, loaded in place of the
                                          recording (not saved anywhere) and played */
    CONTROL_COUNT
} control_command_t;

typedef struct control_request {
    uint32_t id;                    /* 1, 2, ... in the order they came (0: none) */
    int what;                       /* ui_control_t or control_command_t */
    replay_value_kind_t value_kind; /* NONE toggles (a tap), ON, OFF, NUMBER (`value`) */
    double value;
    control_source_t source;
    uint32_t line;                  /* SCRIPT: the script line (messages name it) */
    int path;                       /* index into control_queue_t.paths, -1: none */
    /* The answer, written by the system that acts on it. */
    bool taken;                     /* the recorder took it out (its own requests) */
    int status;                     /* 0, or why it could not act (negative MT_ERR_*) */
    char msg[CONTROL_MSG_MAX];      /* with status: one line naming the problem */
} control_request_t;

typedef struct control_queue {
    control_request_t pending[CONTROL_QUEUE_MAX]; /* not applied yet, in the order they came */
    uint32_t count;
    /* The requests the controls system applied last (this frame's, once its
     * phase ran), with their answers: readable until its next run. A system
     * that acts later in the frame on a request it was handed (the deform
     * system's volume) writes its answer here (control_done_find). */
    control_request_t done[CONTROL_QUEUE_MAX];
    uint32_t done_count;
    char paths[CONTROL_PATHS][CONTROL_PATH_MAX];
    bool path_used[CONTROL_PATHS];
    uint32_t next_id;
} control_queue_t;

/* ---- component ids ----------------------------------------------------------- */

/* Component ids of one world. world_register fills the shared ones; each
 * system's registration fills its own (0 while that system is left out, so
 * that a read of its data finds nothing). Must outlive the world. */
typedef struct scene_components {
    /* shared (world_register) */
    ecs_comp_t transform;
    ecs_comp_t mesh;
    ecs_comp_t parts;
    ecs_comp_t turntable;
    ecs_comp_t handle;
    ecs_comp_t render;
    ecs_comp_t jobs;
    ecs_comp_t input;
    ecs_comp_t notice;
    ecs_comp_t ui;
    ecs_comp_t controls;
    ecs_comp_t hooks; /* world.c's remove hooks */
    /* the systems' own (their *_register) */
    ecs_comp_t deform;
    ecs_comp_t touch;
    ecs_comp_t record;
    ecs_comp_t kiosk;
} scene_components_t;

#endif
