/* The touch system (issue 6, DESIGN §5): what each finger does, the widget, and the actions the controls system hands it. */
#ifndef MT_SYSTEMS_TOUCH_H
#define MT_SYSTEMS_TOUCH_H

#include "input/arcball.h"
#include "input/gesture.h"
#include "systems/components.h"

/*
 * Phase TOUCH: the frame's input events (input_queue_t) go through the
 * gesture recogniser, picking and the roles of the fingers in one pass, in
 * event order (a down's grab, a double tap's undo and a drag of the same
 * frame depend on each other's order, so gesture / pick / handle are not
 * phases of their own). Handles are entities (components.h): this system
 * makes, moves, eases and removes them; the deform system reads them.
 *
 * A tap on a control of the bar is not applied here: it becomes a control
 * request (control_push, source TOUCH) that the controls system applies in
 * the next frame's CONTROLS phase, so that a tap takes effect exactly as a
 * recorded or scripted `ui` command does (one frame after the finger lifts,
 * before that frame's touches) and a recording plays it back on the same
 * frame it was performed. The controls system hands this system what is its
 * own (Animation, Pin, Reset, the widget) as `actions`, which it performs at
 * the start of its phase, in order.
 */

/* How long a released part takes to ease back to rest (thesis §3.4.3). */
#define TOUCH_EASE_SECONDS 0.5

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
    TOUCH_ROLE_STROKE, /* the part view: one finger on the model, a swipe that splits its part */
    TOUCH_ROLE_PINCH,  /* the part view: two fingers on the model, a pinch that joins their parts */
} touch_role_t;

/*
 * Editing the parts (issue 14). In the part view (the part colours shown,
 * Animation off) a finger that lands ON the model edits the parts and one
 * that lands beside it moves the view as everywhere else:
 *  - a swipe (a path at least TOUCH_SWIPE_MIN long) splits the part it
 *    starts on along the most concave cut across the middle of the swipe
 *    (partition_edit.h: start inside the piece to cut off, end in the rest);
 *    a shorter touch is a tap and does nothing (two are a double tap: the
 *    widget, as everywhere);
 *  - a second finger on the model while the first is still down makes a
 *    pinch: when the first of the two lifts, if they came closer than
 *    TOUCH_PINCH_RATIO of their distance at the start, the parts under
 *    their starting points are joined.
 * The model does not turn under an editing finger, so the stroke stays over
 * what it crosses. The edit itself is the parts system's (systems/parts.h),
 * in the same frame.
 */
#define TOUCH_SWIPE_MIN 0.06f   /* view heights of path: shorter is a tap */
#define TOUCH_PINCH_RATIO 0.6f  /* end / start distance of the two fingers at most */
#define TOUCH_PATH_MAX 64u      /* path points kept per finger (halved when full) */

/* touch_slot_t.control for a finger on the Record/Play timeline: the
 * recorder handles it (it sees the live events first). */
#define TOUCH_CONTROL_TIMELINE UI_CONTROL_COUNT

typedef struct touch_slot {
    touch_role_t role;
    bool grabbed;           /* role HANDLE with a live handle */
    ecs_entity_t handle;    /* that handle */
    uint32_t vertex;        /* grabbed input vertex */
    vec3_t target;          /* model-space target of the handle */
    uint64_t pending_since; /* frame of a drag not yet shown (latency), 0 = none */
    int control;            /* role CONTROL: ui_control_t */
    arcball_drag_t drag;    /* role WIDGET / GLOBAL (orbit) */
    quat_t rotation0;       /* the model's rotation when the current arc began */
    bool drag_open;         /* `drag` is running (orbit restarts when the finger count changes) */
    vec3_t velocity;        /* role WIDGET: view-space translation velocity now */
    float x, y;             /* last position */
    ecs_entity_t released;  /* the handle this slot let go last (a double tap drops it) */
    /* role STROKE / PINCH: the finger's path in touch coordinates (at least
     * TOUCH_PATH_MAX / 2 points apart once it filled up), and for a pinch
     * the other finger's slot and the welded vertex under the first point. */
    float path[TOUCH_PATH_MAX][2];
    uint32_t path_count;
    uint32_t partner;
    uint32_t start_vertex;
} touch_slot_t;

/* The extended Arcball widget (thesis §3.4.2, DESIGN §5). */
typedef struct widget {
    bool open;
    bool follows; /* setting: the widget follows the model (true) or stays where it opened */
    arcball_t ab;
} widget_t;

/* An action the controls system hands over: `what` is UI_CONTROL_ANIMATION,
 * _PIN, _RESET, CONTROL_WIDGET or CONTROL_WIDGET_FOLLOW; `value_kind` NONE
 * toggles, ON / OFF set. */
typedef struct touch_action {
    int what;
    replay_value_kind_t value_kind;
} touch_action_t;

/* The touch system's resource. */
typedef struct touch_resource {
    gesture_t gesture;
    bool animation;          /* Animation mode: touches on the model grab handles */
    bool pin;                /* Pin: released handles keep the pose */
    touch_slot_t slots[INPUT_MAX_SLOTS];
    widget_t widget;
    touch_action_t actions[CONTROL_QUEUE_MAX]; /* from the controls system, performed at the phase's start */
    uint32_t action_count;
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
} touch_resource_t;

/* Registers the touch resource and the systems touch (phase TOUCH) and
 * latency (phase RENDER, before drawing). Returns 0 or a negative MT_ERR_*. */
int touch_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
