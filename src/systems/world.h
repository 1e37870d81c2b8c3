/* The world's helpers that register no system: the shared components, the model, notices, control requests, handles. */
#ifndef MT_SYSTEMS_WORLD_H
#define MT_SYSTEMS_WORLD_H

#include "systems/components.h"

/*
 * Every system may call these (they are not systems: world.c registers no
 * system and calls none, tests/test_systems.c checks it on the built
 * objects). All run on the frame thread that owns the world.
 */

/* A resource of the world, or NULL when its component is not registered
 * (a system left out) or the singleton does not exist. */
static inline void *world_resource(ecs_world_t *w, ecs_comp_t c)
{
    return c.id ? ecs_singleton_get(w, c) : NULL;
}

/* A component of `e`, or NULL when `e` is dead, lacks it, or the component
 * is not registered. */
static inline void *world_get(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c)
{
    return c.id && ecs_is_alive(w, e) ? ecs_get(w, e, c) : NULL;
}

/* Registers the shared components of components.h and makes the shared
 * resources (input queue, notice, control queue, control bar). Call first,
 * before any system's registration. Returns 0 or a negative MT_ERR_*. */
int world_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

/* Remove hooks: `fn` is called with a component's value when it goes with
 * its entity (world_despawn_model) and for every value left at
 * world_release, so that what a component owns is freed by the code that
 * made it. Hooks run in the reverse order of their registration (a system's
 * hook before the world's own, which frees the mesh). Returns 0 or
 * MT_ERR_LIMIT. */
typedef void (*world_remove_fn)(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value);
int world_on_remove(ecs_world_t *w, const scene_components_t *sc, ecs_comp_t c, world_remove_fn fn);

/* Frees everything the components and resources own (every remove hook);
 * call after the job threads are gone and before ecs_world_destroy. */
void world_release(ecs_world_t *w, const scene_components_t *sc);

/* ---- the model ------------------------------------------------------------------------ */

/* The identity placement; t->model recomposed from its parts, the model's
 * rest box and its upright rotation. */
transform_t transform_identity(void);
void transform_compose(transform_t *t, const mesh_component_t *mc);

/* Creates the model entity from a loaded mesh (ownership moves into the
 * component; *m is zeroed): transform, mesh, a turntable when speed != 0,
 * and the deform component when the deform system is registered. Returns
 * the entity or ECS_ENTITY_NULL (then `d` says why and *m is freed). */
ecs_entity_t world_spawn_model(ecs_world_t *w, const scene_components_t *sc, mesh_t *m, float turntable_speed,
                               mt_diag_t *d);

/* Which axis of the model's file points up (--up, the kiosk playlist's
 * up=): the turntable, the orbit and the framing then use it. A glTF model
 * is +Y up by its specification: `up` is ignored for it (returns
 * MT_ERR_UNSUPPORTED when it asked for another axis, after logging it).
 * Returns 0 or MT_ERR_INVALID (no such model). The model is +Y up until
 * this is called. */
int world_model_set_up(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, mesh_up_t up);

/* Removes the model entity: its handles, and everything its components own
 * (remove hooks). The job threads must be idle (they read the mesh). */
void world_despawn_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e);

/* The model of the scene (one model at a time) and its mesh and placement;
 * false when there is none. */
bool world_find_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t *e, mesh_component_t **mc,
                      transform_t **tf);

/* ---- notices, input --------------------------------------------------------------------- */

/* Shows a message in the status line for NOTICE_SECONDS (and logs it). */
void notice_post(ecs_world_t *w, const scene_components_t *sc, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Queues one input event for the next frame (backends and scripts) by the
 * queue's rules (input/event_queue.h): when the frame's queue is full, a
 * finger's moves merge (its last position stays); a down, up or cancel is
 * never dropped. Returns 0, or MT_ERR_LIMIT when more than
 * INPUT_QUEUE_MAX_DOWNS touches start in one frame (that touch is left out).
 * Not thread-safe (the frame loop). */
int input_push(ecs_world_t *w, const scene_components_t *sc, const input_event_t *ev);

/* ---- control requests --------------------------------------------------------------------- */

/* The replay name of a request's `what` ("animation", ..., "widget",
 * "widget-follow", "layer-remove", "load-play"), as static storage (the
 * replay_ui_names entry where there is one); "unknown" out of range. */
const char *control_name(int what);
/* `what` for a replay name; -1 for an unknown one. */
int control_from_name(const char *name);

/* Queues a request (rq->what, value_kind, value, source, line; path: NULL
 * or a path for CONTROL_LOAD_PLAY). Checks what can be checked without
 * the world: MT_ERR_INVALID (unknown control), MT_ERR_RANGE (a value the
 * control does not take: a number for a switch, parts outside 5..9, a layer
 * number out of range) with the reason in `d`; MT_ERR_LIMIT when the queue
 * is full. *id (optional) gets the request's id. */
int control_push(ecs_world_t *w, const scene_components_t *sc, const control_request_t *rq, const char *path,
                 uint32_t *id, mt_diag_t *d);
/* The same by replay name (scripts, recordings). */
int control_push_named(ecs_world_t *w, const scene_components_t *sc, const char *name, replay_value_kind_t kind,
                       double value, control_source_t source, uint32_t line, uint32_t *id, mt_diag_t *d);
/* Puts a request (source PLAYBACK) right after pending request `at` instead
 * of at the end: what a request expands into takes its place in the order. */
int control_insert(ecs_world_t *w, const scene_components_t *sc, uint32_t at, const char *name,
                   replay_value_kind_t kind, double value, mt_diag_t *d);
/* The path of a request (NULL: none). */
const char *control_path(const control_queue_t *q, const control_request_t *rq);
/* The request `id` among the last applied ones (NULL: not there). */
control_request_t *control_done_find(ecs_world_t *w, const scene_components_t *sc, uint32_t id);
/* Writes a request's answer. */
void control_answer(control_request_t *rq, int status, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* Whether a request can act now, as the controls system will judge it: the
 * model and the system it needs are there. 0, or MT_ERR_INVALID ("no
 * model") / MT_ERR_UNSUPPORTED (the reason in `d`). The recorder uses it
 * to record only what takes effect. */
int control_available(ecs_world_t *w, const scene_components_t *sc, const control_request_t *rq, mt_diag_t *d);

/* ---- part edits --------------------------------------------------------------------- */

/* Queues a part edit for the parts system (systems/parts.h): kind
 * PARTITION_EDIT_SPLIT/MERGE with level e->k, or PARTS_EDIT_RESET. Returns 0,
 * MT_ERR_BUSY (PARTS_EDIT_QUEUE already waiting) or MT_ERR_INVALID. */
int parts_edit_want(parts_t *p, const partition_edit_t *e);

/* ---- handles ------------------------------------------------------------------------- */

/* Grabs input vertex `vertex` of model `e` for touch slot `slot`: a new
 * handle entity, HELD, at rest (t = 0). Returns 0 (and *out), MT_ERR_INVALID
 * (no such model), MT_ERR_RANGE (vertex out of range), MT_ERR_BUSY (the slot
 * holds a handle of this model already, or a handle holds the same welded
 * vertex: the first keeps it) or MT_ERR_LIMIT (HANDLE_MAX on the model). */
int handle_grab(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t slot, uint32_t vertex,
                ecs_entity_t *out);
/* Sets a handle's translation from rest (model space). MT_ERR_INVALID for
 * anything but a live handle or a non-finite t. */
int handle_move(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t h, const float t[3]);
/* Removes a handle; MT_ERR_INVALID for anything but a live handle. */
int handle_release(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t h);
/* Handles of model `e` in `state` (-1: any state). */
uint32_t handle_count(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, int state);

#endif
