/* ECS core: world, generational ids, sparse-set components, queries, phases, deferred commands. */
#ifndef MT_ECS_ECS_H
#define MT_ECS_ECS_H

#include "core/error.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/*
 * Overview
 * ========
 * A world owns entities (ids), components (plain structs stored per type) and
 * systems (callbacks run once per frame in a fixed phase order). Nothing here
 * knows Vulkan, input devices or solvers; the world is a container the frame
 * loop owns.
 *
 * Threads: a world is NOT thread-safe. Every ecs_* function must be called from
 * the thread that owns the world (the frame loop). Work for other threads goes
 * through src/ecs/jobs.h, which hands copies of data to workers and results back
 * to the owning thread.
 *
 * Errors: functions that return int return 0 or a negative MT_ERR_* code.
 * Functions that return a pointer or a handle return NULL / a zero handle on
 * failure. Every call that can fail records its outcome in the world, readable
 * with ecs_last_error() and ecs_last_error_msg() (0 / "" when it succeeded), so
 * a NULL from ecs_get() can be told apart: "entity lacks the component" (0) from
 * "stale id" (MT_ERR_STALE). Caller mistakes never assert.
 *
 * Storage: sparse sets, one per component type
 * --------------------------------------------
 * Each component type has a dense array of values, a parallel dense array of
 * entity indices, and a sparse array (entity index -> dense slot). We chose
 * sparse sets over archetype tables because:
 *  - adding and removing one component is O(1) and touches only that
 *    component's storage; this app changes component sets often (a Handle comes
 *    and goes with every finger, a Roi is rebound on every grab), which in an
 *    archetype design moves the whole entity between tables;
 *  - systems here read 1-3 component types over few entities (meshes, handles,
 *    widgets), so archetype's cache advantage for wide queries buys little;
 *  - a component's values are contiguous and their address only changes on a
 *    structural change to that same type, which makes pointer lifetimes easy to
 *    state (below).
 * A query walks the dense array of its smallest "with" component and checks
 * the others through their sparse arrays (O(1) each).
 *
 * Pointer lifetime: a pointer returned by ecs_add()/ecs_get() (or found in an
 * iterator) stays valid until the next structural change to that component
 * type (an add or remove of it on any entity, or destroying an entity that has
 * it) or until the world is destroyed. During iteration, structural changes are
 * deferred (below), so pointers stay valid for the whole iteration.
 *
 * Deferred structural changes
 * ---------------------------
 * While any iterator is active (ecs_query_iter() .. end of ecs_iter_next() or
 * ecs_iter_fini()), or between ecs_defer_begin() and ecs_defer_end(), the world
 * is "deferred": ecs_destroy, ecs_add, ecs_set and ecs_remove are recorded in a
 * command buffer instead of being applied, and are applied in call order when
 * the outermost iteration/deferral ends ("flush"). ecs_progress() also checks
 * after every system that deferral ended and flushes, so each system sees the
 * structural changes made by the systems before it. While deferred:
 *  - ecs_create() is applied at once: it only reserves an id (no storage moves)
 *    and returns it, so components can be added to it (deferred). The new
 *    entity has no components until the flush, so an iteration in progress
 *    never visits it.
 *  - ecs_destroy()ed entities stay alive, with their components, until the
 *    flush; commands recorded for an entity that is dead by the time they are
 *    applied are dropped silently.
 *  - ecs_add() returns a pointer to a zeroed staging copy in the command buffer,
 *    not to the storage. Whatever is written through it before the flush is
 *    copied into the component at the flush; the staging pointer is invalid
 *    after the flush (use ecs_get() then). At the flush the staged value
 *    REPLACES the entity's value if it already had the component (unlike an
 *    immediate ecs_add, which keeps it), so write the whole value, or modify an
 *    existing component in place through ecs_get(), which is never deferred.
 *  - ecs_get() and ecs_has() see the storage as it was before the deferral:
 *    a deferred add is not visible, a deferred remove still is.
 * The command buffer keeps its memory between flushes, so a steady frame loop
 * does not allocate.
 */

/* ------------------------------------------------------------------------ */
/* Handles                                                                  */
/* ------------------------------------------------------------------------ */

/* An entity id: low 32 bits index, high 32 bits generation (starting at 1, so
 * the id 0 is never valid). The generation is bumped when the entity is
 * destroyed, which makes every copy of the old id stale; 32 bits of generation
 * mean a slot would have to be reused 4 billion times before an id repeats, and
 * a slot that reaches the last generation is retired instead of wrapping. */
typedef struct ecs_entity {
    uint64_t id;
} ecs_entity_t;

#define ECS_ENTITY_NULL ((ecs_entity_t){0})

static inline uint32_t ecs_entity_index(ecs_entity_t e)
{
    return (uint32_t)(e.id & 0xffffffffu);
}
static inline uint32_t ecs_entity_generation(ecs_entity_t e)
{
    return (uint32_t)(e.id >> 32);
}
static inline bool ecs_entity_eq(ecs_entity_t a, ecs_entity_t b)
{
    return a.id == b.id;
}

/* A component type id: registration index + 1 (0 is invalid). Component ids are
 * per world and never reused while the world lives. */
typedef struct ecs_comp {
    uint32_t id;
} ecs_comp_t;

/* A system id: registration index + 1 (0 is invalid). */
typedef struct ecs_system {
    uint32_t id;
} ecs_system_t;

typedef struct ecs_world ecs_world_t;

/* ------------------------------------------------------------------------ */
/* World                                                                    */
/* ------------------------------------------------------------------------ */

#define ECS_NAME_MAX 32                   /* component/system names, including the NUL */
#define ECS_MAX_ENTITIES_LIMIT (1u << 24) /* hard cap for ecs_world_desc_t.max_entities */
#define ECS_MAX_COMPONENTS_LIMIT 1024u
#define ECS_MAX_SYSTEMS_LIMIT 1024u
#define ECS_COMPONENT_SIZE_LIMIT (1u << 20) /* bytes per value; store a pointer to bigger data */

/* Zero-initialise; every zero field means "default". All pools are sized here,
 * once: creating and destroying entities never allocates. Memory: 12 bytes per
 * entity slot, plus 4 bytes per entity slot for each registered component (its
 * sparse array), plus the component values themselves. */
typedef struct ecs_world_desc {
    uint32_t max_entities;   /* live entities at once; 0 = 4096; at most ECS_MAX_ENTITIES_LIMIT */
    uint32_t max_components; /* component types; 0 = 64; at most ECS_MAX_COMPONENTS_LIMIT */
    uint32_t max_systems;    /* systems; 0 = 64; at most ECS_MAX_SYSTEMS_LIMIT */
} ecs_world_desc_t;

/* Creates a world. `desc` may be NULL (all defaults). Returns 0, MT_ERR_RANGE
 * (a field too large; `diag` names it) or MT_ERR_NOMEM. *out is NULL on
 * failure. Thread-safe (touches no shared state). */
int ecs_world_create(const ecs_world_desc_t *desc, ecs_world_t **out, mt_diag_t *diag);

/* Destroys the world and everything in it (pending deferred commands are
 * dropped). NULL-safe for `w` and `*w`; sets *w = NULL. Must not be called
 * from inside a system or an iteration. */
void ecs_world_destroy(ecs_world_t **w);

/* Outcome of the most recent fallible call on this world: 0 or MT_ERR_*, and a
 * one-line message naming the object and the problem ("" after success). */
int ecs_last_error(const ecs_world_t *w);
const char *ecs_last_error_msg(const ecs_world_t *w);

/* Number of frames completed by ecs_progress(). */
uint64_t ecs_frame_count(const ecs_world_t *w);

/* ------------------------------------------------------------------------ */
/* Entities                                                                 */
/* ------------------------------------------------------------------------ */

/* Creates an entity with no components. Never deferred (see above). Returns
 * ECS_ENTITY_NULL with MT_ERR_LIMIT when max_entities are alive. Freed slots
 * are reused most-recently-freed first, with the next generation. */
ecs_entity_t ecs_create(ecs_world_t *w);

/* Destroys an entity and its components (deferred while iterating). Returns 0,
 * MT_ERR_STALE (dead or never-issued id), MT_ERR_USAGE (the singleton entity)
 * or MT_ERR_NOMEM (deferred and the command buffer could not grow). */
int ecs_destroy(ecs_world_t *w, ecs_entity_t e);

/* True when `e` names a live entity (false for ECS_ENTITY_NULL, destroyed or
 * forged ids). A deferred destroy takes effect at the flush. */
bool ecs_is_alive(const ecs_world_t *w, ecs_entity_t e);

/* Number of live entities (including the singleton entity once it exists). */
uint32_t ecs_entity_count(const ecs_world_t *w);

/* ------------------------------------------------------------------------ */
/* Components                                                               */
/* ------------------------------------------------------------------------ */

typedef struct ecs_component_desc {
    const char *name;  /* required, unique in the world, < ECS_NAME_MAX bytes; copied */
    size_t size;       /* sizeof the struct; 0 makes a tag (presence only, no data) */
    uint32_t capacity; /* values to allocate up front; 0 = grow on demand (doubling) */
} ecs_component_desc_t;

/* Convenience: ECS_COMPONENT_DESC(transform_t) names the component after the type. */
#define ECS_COMPONENT_DESC(T) ((ecs_component_desc_t){.name = #T, .size = sizeof(T)})

/* Registers a component type; allowed at any time, also while iterating.
 * Returns 0, MT_ERR_INVALID (NULL/empty/too long/duplicate name, size larger
 * than ECS_COMPONENT_SIZE_LIMIT), MT_ERR_LIMIT (max_components registered) or
 * MT_ERR_NOMEM. */
int ecs_component_register(ecs_world_t *w, const ecs_component_desc_t *desc, ecs_comp_t *out);

/* Finds a component by name; returns {0} (and MT_ERR_NOENT) when unknown. */
ecs_comp_t ecs_component_lookup(ecs_world_t *w, const char *name);

/* Name and size of a registered component; NULL / 0 for an unknown id. */
const char *ecs_component_name(const ecs_world_t *w, ecs_comp_t c);
size_t ecs_component_size(const ecs_world_t *w, ecs_comp_t c);

/* Number of entities that have the component (as stored now, i.e. not counting
 * deferred commands); 0 for an unknown id. */
uint32_t ecs_component_count(const ecs_world_t *w, ecs_comp_t c);

/* Adds component `c` to `e` and returns a pointer to its value. A new value is
 * zeroed; if `e` already has `c` the existing value is returned unchanged.
 * While deferred: returns a zeroed staging copy (see "Deferred structural
 * changes"). For a tag (size 0) the pointer is non-NULL and must not be
 * dereferenced. Returns NULL with MT_ERR_STALE, MT_ERR_INVALID (unknown
 * component) or MT_ERR_NOMEM. */
void *ecs_add(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c);

/* ecs_add() followed by copying `size` bytes from `value` (which must be the
 * component's size; NULL `value` is allowed for tags). Always overwrites,
 * deferred or not. Returns 0, MT_ERR_STALE, MT_ERR_INVALID (unknown component,
 * size mismatch) or MT_ERR_NOMEM. */
int ecs_set(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c, const void *value, size_t size);

/* Value of component `c` of `e`, or NULL: with last error 0 when `e` simply
 * lacks it, MT_ERR_STALE or MT_ERR_INVALID otherwise. Never deferred. */
void *ecs_get(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c);

/* True when live `e` has `c` (false for stale ids and unknown components). */
bool ecs_has(const ecs_world_t *w, ecs_entity_t e, ecs_comp_t c);

/* Removes `c` from `e` (deferred while iterating). Removing a component the
 * entity does not have is a no-op returning 0. Returns 0, MT_ERR_STALE,
 * MT_ERR_INVALID or MT_ERR_NOMEM (deferred). */
int ecs_remove(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c);

/* Singletons ("resources"): world-wide values stored as components of one
 * entity that the world creates on first use and that cannot be destroyed.
 * It is an ordinary entity otherwise, so a query over a component that is
 * used as a singleton visits it. ecs_singleton_entity() returns NULL only when
 * max_entities are already alive (MT_ERR_LIMIT). */
ecs_entity_t ecs_singleton_entity(ecs_world_t *w);
void *ecs_singleton_add(ecs_world_t *w, ecs_comp_t c); /* = ecs_add(w, singleton, c) */
void *ecs_singleton_get(ecs_world_t *w, ecs_comp_t c); /* = ecs_get(w, singleton, c) */

/* ------------------------------------------------------------------------ */
/* Deferral                                                                 */
/* ------------------------------------------------------------------------ */

/* Explicit deferral, for batching structural changes outside an iteration.
 * Nests with iterations; the command buffer is flushed when the outermost
 * level ends. ecs_defer_end() returns 0, MT_ERR_USAGE (no matching begin) or
 * the first error met while applying commands (MT_ERR_NOMEM; the command is
 * dropped and logged). */
void ecs_defer_begin(ecs_world_t *w);
int ecs_defer_end(ecs_world_t *w);
bool ecs_is_deferred(const ecs_world_t *w);

/* ------------------------------------------------------------------------ */
/* Queries                                                                  */
/* ------------------------------------------------------------------------ */

#define ECS_QUERY_MAX_TERMS 8

/* Terms end at the first zero id (or after ECS_QUERY_MAX_TERMS). An entity
 * matches when it has every `with` component and none of the `without` ones.
 * At least one `with` term is required. */
typedef struct ecs_query_desc {
    ecs_comp_t with[ECS_QUERY_MAX_TERMS];
    ecs_comp_t without[ECS_QUERY_MAX_TERMS];
} ecs_query_desc_t;

/* Iterator over the matching entities. Fields before "private" may be read by
 * the caller after ecs_iter_next() returned true. */
typedef struct ecs_iter {
    ecs_world_t *world;
    ecs_entity_t entity;               /* current entity */
    void *fields[ECS_QUERY_MAX_TERMS]; /* its `with` values, in desc.with order */
    uint32_t n_fields;                 /* number of `with` terms */
    int err;                           /* 0, or why ecs_query_iter() failed */
    /* private */
    uint32_t priv_with[ECS_QUERY_MAX_TERMS]; /* store indices */
    uint32_t priv_without[ECS_QUERY_MAX_TERMS];
    uint32_t priv_n_without;
    uint32_t priv_driver; /* index into priv_with of the smallest store */
    uint32_t priv_pos, priv_end;
    bool priv_active; /* holds one deferral level */
} ecs_iter_t;

/* Starts an iteration: validates `desc`, picks the smallest `with` component to
 * drive it, and defers structural changes until the iteration ends. Returns
 * 0 or MT_ERR_INVALID (unknown component in desc.with[i]/without[i], no `with`
 * term; also stored in it->err). A failed iterator yields nothing and holds no
 * deferral, so `while (ecs_iter_next(&it))` is safe either way.
 *
 *     ecs_iter_t it;
 *     ecs_query_iter(w, &(ecs_query_desc_t){.with = {pos, vel}}, &it);
 *     while (ecs_iter_next(&it)) {
 *         pos_t *p = it.fields[0];
 *         const vel_t *v = it.fields[1];
 *         ...
 *     }
 *
 * Order: the dense order of the driving component (insertion order, until
 * removals swap the last value into the hole). Each matching entity that
 * existed when the iteration started is visited exactly once. */
int ecs_query_iter(ecs_world_t *w, const ecs_query_desc_t *desc, ecs_iter_t *it);

/* Advances to the next match; returns false at the end, at which point the
 * iterator releases its deferral (flushing if it was the outermost level). */
bool ecs_iter_next(ecs_iter_t *it);

/* Ends an iteration early (after `break`); idempotent, and a no-op on a
 * finished iterator. An iteration left unfinished inside a system is reported
 * by ecs_progress() as MT_ERR_USAGE. */
void ecs_iter_fini(ecs_iter_t *it);

/* Field i of the current entity (NULL when i >= n_fields). */
static inline void *ecs_iter_field(const ecs_iter_t *it, uint32_t i)
{
    return i < it->n_fields ? it->fields[i] : NULL;
}

/* Callback form: calls fn(it, user) once per match; the iteration is always
 * closed properly. Returns the ecs_query_iter() result. */
typedef void (*ecs_each_fn)(ecs_iter_t *it, void *user);
int ecs_query_each(ecs_world_t *w, const ecs_query_desc_t *desc, ecs_each_fn fn, void *user);

/* Number of matching entities (a full iteration; the world is not left
 * deferred). Returns 0 on an invalid desc, with ecs_last_error() set. */
uint32_t ecs_query_count(ecs_world_t *w, const ecs_query_desc_t *desc);

/* ------------------------------------------------------------------------ */
/* Systems and phases                                                       */
/* ------------------------------------------------------------------------ */

/* Phases in the frame order of DESIGN.md §1. Systems run phase by phase,
 * and inside a phase in registration order. Every phase has a system in the
 * app (src/app.c lists them); DESIGN's gesture, pick and handle steps are one
 * phase, TOUCH, because a down's gesture, its pick and its grab depend on the
 * order of the frame's events, and its solve submit / collect are one,
 * SOLVE, because the per-frame solve is synchronous (only binding runs on
 * the job thread). CONTROLS, where taps, keys, scripts and playback take
 * effect, sits between the input and the touches. */
typedef enum ecs_phase {
    ECS_PHASE_INPUT = 0, /* the job threads' results, the kiosk, the recorder's input (live and recorded) */
    ECS_PHASE_CONTROLS,  /* control requests applied (taps, keys, scripts, playback, kiosk) */
    ECS_PHASE_TOUCH,     /* touch events -> gestures, picks, handles, the widget, the global transform */
    ECS_PHASE_PLACEMENT, /* the model's placement where no finger sets it (turntable) */
    ECS_PHASE_ROI_BIND,  /* (re)bind regions of interest, start bind jobs */
    ECS_PHASE_SOLVE,     /* per-ROI solves */
    ECS_PHASE_VOLUME,    /* volume correction */
    ECS_PHASE_ANIMATION, /* animation record / playback */
    ECS_PHASE_RENDER,    /* draw */
    ECS_PHASE_COUNT
} ecs_phase_t;

/* "input", "controls", ...; "?" for an out-of-range value. */
const char *ecs_phase_name(ecs_phase_t phase);

typedef void (*ecs_system_fn)(ecs_world_t *w, void *user, double dt);

typedef struct ecs_system_desc {
    const char *name;  /* required, unique, < ECS_NAME_MAX bytes; copied */
    ecs_phase_t phase; /* 0 = ECS_PHASE_INPUT */
    ecs_system_fn fn;  /* required */
    void *user;        /* passed to fn; owned by the caller */
} ecs_system_desc_t;

/* Registers a system. A system registered from inside ecs_progress() runs from
 * the next frame on. Returns 0, MT_ERR_INVALID (missing/duplicate name, NULL
 * fn, phase out of range) or MT_ERR_LIMIT (max_systems). */
int ecs_system_register(ecs_world_t *w, const ecs_system_desc_t *desc, ecs_system_t *out);

/* Enables or disables a system (systems start enabled). Returns 0 or
 * MT_ERR_INVALID (unknown id). */
int ecs_system_set_enabled(ecs_world_t *w, ecs_system_t s, bool enabled);

/* Runs one frame: every enabled system, phase by phase in ecs_phase_t order,
 * inside a phase in registration order, each called as fn(w, user, dt). After
 * each system the world must not be deferred; then pending commands are
 * flushed. Returns 0, MT_ERR_BUSY (called from inside a system or while
 * deferred; nothing runs), MT_ERR_USAGE (a system returned with an iteration or
 * ecs_defer_begin() still open: the deferral is closed and flushed, the frame
 * continues, the system is named in ecs_last_error_msg()) or the first flush
 * error. */
int ecs_progress(ecs_world_t *w, double dt);

#endif
