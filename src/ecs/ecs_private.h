/* ECS internals shared by world.c, query.c and system.c; not part of the public API. */
#ifndef MT_ECS_ECS_PRIVATE_H
#define MT_ECS_ECS_PRIVATE_H

#include "ecs/ecs.h"

#include <stddef.h>

/* One component type: a sparse set. `sparse[i]` is the dense slot of entity
 * index i; it is only meaningful when `sparse[i] < count && dense[sparse[i]] ==
 * i`, so the sparse array never needs clearing. */
typedef struct ecs__store {
    char name[ECS_NAME_MAX];
    size_t size;
    uint32_t count;
    uint32_t cap;
    uint32_t *sparse;    /* [max_entities] */
    uint32_t *dense;     /* [cap] entity indices */
    unsigned char *data; /* [cap * size]; NULL for tags */
} ecs__store_t;

typedef struct ecs__slot {
    uint32_t gen;   /* generation of the live entity, or the next one to issue */
    uint32_t alive; /* 1 while the entity lives */
} ecs__slot_t;

typedef enum ecs__cmd_kind {
    ECS__CMD_DESTROY = 1,
    ECS__CMD_ADD,
    ECS__CMD_REMOVE,
} ecs__cmd_kind_t;

typedef struct ecs__cmd {
    ecs__cmd_kind_t kind;
    uint32_t store; /* component store index (ADD, REMOVE) */
    ecs_entity_t e;
    void *data; /* staged value (ADD with size > 0) */
} ecs__cmd_t;

/* Staging memory for deferred adds: a chain of blocks that never move, so the
 * pointers handed out stay valid until the flush; blocks are kept for reuse. */
typedef struct ecs__block {
    struct ecs__block *next;
    size_t cap;
    size_t used;
    max_align_t data[]; /* bytes, aligned for any component */
} ecs__block_t;

typedef struct ecs__system {
    char name[ECS_NAME_MAX];
    ecs_phase_t phase;
    ecs_system_fn fn;
    void *user;
    bool enabled;
} ecs__system_t;

struct ecs_world {
    uint32_t max_entities;
    uint32_t max_components;
    uint32_t max_systems;

    ecs__slot_t *slots;   /* [max_entities] */
    uint32_t n_slots;     /* slots ever used (high-water mark) */
    uint32_t *free_stack; /* [max_entities] freed indices, LIFO */
    uint32_t n_free;
    uint32_t n_alive;
    ecs_entity_t singleton;

    ecs__store_t *stores; /* [max_components] */
    uint32_t n_stores;

    ecs__system_t *systems; /* [max_systems], registration order */
    uint32_t n_systems;
    bool progressing;
    uint64_t frame;

    uint32_t defer_depth;
    bool flushing;
    ecs__cmd_t *cmds;
    uint32_t n_cmds;
    uint32_t cap_cmds;
    ecs__block_t *blocks; /* chain head */
    ecs__block_t *cur;    /* block being filled; NULL = start from head */

    int err;
    mt_diag_t diag;
    max_align_t tag_value; /* what ecs_add returns for a tag */
};

/* Records a failure (sets err and the message) and returns `err`. */
int ecs__fail(ecs_world_t *w, int err, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* Records success. */
static inline void ecs__ok(ecs_world_t *w)
{
    w->err = 0;
    w->diag.msg[0] = '\0';
}

/* Store index of `c`, or -1 if it is not a registered component. */
static inline int64_t ecs__store_index(const ecs_world_t *w, ecs_comp_t c)
{
    return (c.id >= 1 && c.id <= w->n_stores) ? (int64_t)c.id - 1 : -1;
}

static inline bool ecs__store_has(const ecs__store_t *s, uint32_t index)
{
    uint32_t d = s->sparse[index];
    return d < s->count && s->dense[d] == index;
}

static inline void *ecs__store_at(ecs_world_t *w, ecs__store_t *s, uint32_t dense)
{
    return s->size ? (void *)(s->data + (size_t)dense * s->size) : (void *)&w->tag_value;
}

static inline ecs_entity_t ecs__entity_of(const ecs_world_t *w, uint32_t index)
{
    return (ecs_entity_t){((uint64_t)w->slots[index].gen << 32) | index};
}

/* Deferral depth control used by iterators; ecs__defer_pop flushes at depth 0
 * and returns the first flush error. */
void ecs__defer_push(ecs_world_t *w);
int ecs__defer_pop(ecs_world_t *w);
/* Applies every recorded command in order and resets the buffer. */
int ecs__flush(ecs_world_t *w);

#endif
