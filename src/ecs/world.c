/* ECS world: creation, entity ids, sparse-set component storage and the deferred command buffer. */
#include "ecs/ecs_private.h"

#include "core/log.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_MAX_ENTITIES 4096u
#define DEFAULT_MAX_COMPONENTS 64u
#define DEFAULT_MAX_SYSTEMS 64u
#define MIN_STORE_CAP 16u
#define MIN_CMD_CAP 64u
#define STAGE_BLOCK_BYTES (16u * 1024u)

int ecs__fail(ecs_world_t *w, int err, const char *fmt, ...)
{
    w->err = err;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(w->diag.msg, sizeof w->diag.msg, fmt, ap);
    va_end(ap);
    return err;
}

/* ------------------------------------------------------------------------ */
/* World                                                                    */
/* ------------------------------------------------------------------------ */

int ecs_world_create(const ecs_world_desc_t *desc, ecs_world_t **out, mt_diag_t *diag)
{
    if (!out)
        return mt_diag_set(diag, MT_ERR_INVALID, "ecs_world_create: `out` is NULL");
    *out = NULL;

    /* Defaults are resolved here, in one place. */
    ecs_world_desc_t d = desc ? *desc : (ecs_world_desc_t){0};
    if (!d.max_entities)
        d.max_entities = DEFAULT_MAX_ENTITIES;
    if (!d.max_components)
        d.max_components = DEFAULT_MAX_COMPONENTS;
    if (!d.max_systems)
        d.max_systems = DEFAULT_MAX_SYSTEMS;
    if (d.max_entities > ECS_MAX_ENTITIES_LIMIT)
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "ecs_world_desc_t.max_entities = %u exceeds ECS_MAX_ENTITIES_LIMIT (%u)",
                           d.max_entities, ECS_MAX_ENTITIES_LIMIT);
    if (d.max_components > ECS_MAX_COMPONENTS_LIMIT)
        return mt_diag_set(
            diag, MT_ERR_RANGE,
            "ecs_world_desc_t.max_components = %u exceeds ECS_MAX_COMPONENTS_LIMIT (%u)",
            d.max_components, ECS_MAX_COMPONENTS_LIMIT);
    if (d.max_systems > ECS_MAX_SYSTEMS_LIMIT)
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "ecs_world_desc_t.max_systems = %u exceeds ECS_MAX_SYSTEMS_LIMIT (%u)",
                           d.max_systems, ECS_MAX_SYSTEMS_LIMIT);

    ecs_world_t *w = calloc(1, sizeof *w);
    if (!w)
        goto fail_nomem;
    w->max_entities = d.max_entities;
    w->max_components = d.max_components;
    w->max_systems = d.max_systems;
    w->slots = calloc(d.max_entities, sizeof *w->slots);
    w->free_stack = malloc(sizeof *w->free_stack * d.max_entities);
    w->stores = calloc(d.max_components, sizeof *w->stores);
    w->systems = calloc(d.max_systems, sizeof *w->systems);
    if (!w->slots || !w->free_stack || !w->stores || !w->systems)
        goto fail_nomem;
    *out = w;
    return 0;

fail_nomem:
    /* ecs_world_destroy is safe on a half-built world. */
    ecs_world_destroy(&w);
    return mt_diag_set(diag, MT_ERR_NOMEM, "ecs_world_create: out of memory for %u entities",
                       d.max_entities);
}

void ecs_world_destroy(ecs_world_t **pw)
{
    if (!pw || !*pw)
        return;
    ecs_world_t *w = *pw;
    if (w->stores) {
        for (uint32_t i = 0; i < w->n_stores; i++) {
            free(w->stores[i].sparse);
            free(w->stores[i].dense);
            free(w->stores[i].data);
        }
    }
    for (ecs__block_t *b = w->blocks, *next; b; b = next) {
        next = b->next;
        free(b);
    }
    free(w->cmds);
    free(w->systems);
    free(w->stores);
    free(w->free_stack);
    free(w->slots);
    free(w);
    *pw = NULL;
}

int ecs_last_error(const ecs_world_t *w)
{
    return w ? w->err : MT_ERR_INVALID;
}

const char *ecs_last_error_msg(const ecs_world_t *w)
{
    return w ? w->diag.msg : "world is NULL";
}

uint64_t ecs_frame_count(const ecs_world_t *w)
{
    return w ? w->frame : 0;
}

/* ------------------------------------------------------------------------ */
/* Entities                                                                 */
/* ------------------------------------------------------------------------ */

bool ecs_is_alive(const ecs_world_t *w, ecs_entity_t e)
{
    if (!w)
        return false;
    uint32_t idx = ecs_entity_index(e), gen = ecs_entity_generation(e);
    return gen != 0 && idx < w->n_slots && w->slots[idx].alive && w->slots[idx].gen == gen;
}

uint32_t ecs_entity_count(const ecs_world_t *w)
{
    return w ? w->n_alive : 0;
}

/* Common check for functions that take an entity: records MT_ERR_STALE. */
static int check_alive(ecs_world_t *w, ecs_entity_t e, const char *fn)
{
    if (ecs_is_alive(w, e))
        return 0;
    return ecs__fail(w, MT_ERR_STALE, "%s: entity %u (generation %u) is not alive", fn,
                     ecs_entity_index(e), ecs_entity_generation(e));
}

static int check_comp(ecs_world_t *w, ecs_comp_t c, const char *fn, ecs__store_t **out)
{
    int64_t si = ecs__store_index(w, c);
    if (si < 0)
        return ecs__fail(w, MT_ERR_INVALID, "%s: component id %u is not registered (%u are)", fn,
                         c.id, w->n_stores);
    *out = &w->stores[si];
    return 0;
}

ecs_entity_t ecs_create(ecs_world_t *w)
{
    if (!w)
        return ECS_ENTITY_NULL;
    uint32_t idx;
    if (w->n_free) {
        idx = w->free_stack[--w->n_free];
    } else if (w->n_slots < w->max_entities) {
        idx = w->n_slots++;
        w->slots[idx].gen = 1;
    } else {
        ecs__fail(
            w, MT_ERR_LIMIT,
            "ecs_create: all %u entity slots are in use (raise ecs_world_desc_t.max_entities)",
            w->max_entities);
        return ECS_ENTITY_NULL;
    }
    w->slots[idx].alive = 1;
    w->n_alive++;
    ecs__ok(w);
    return ecs__entity_of(w, idx);
}

static void store_remove(ecs__store_t *s, uint32_t index)
{
    uint32_t d = s->sparse[index];
    uint32_t last = s->count - 1;
    if (d != last) {
        /* Swap-remove: the last value fills the hole, so the dense array stays packed. */
        uint32_t moved = s->dense[last];
        s->dense[d] = moved;
        s->sparse[moved] = d;
        if (s->size)
            memcpy(s->data + (size_t)d * s->size, s->data + (size_t)last * s->size, s->size);
    }
    s->count = last;
}

static void destroy_now(ecs_world_t *w, uint32_t idx)
{
    for (uint32_t i = 0; i < w->n_stores; i++) {
        ecs__store_t *s = &w->stores[i];
        if (ecs__store_has(s, idx))
            store_remove(s, idx);
    }
    ecs__slot_t *slot = &w->slots[idx];
    slot->alive = 0;
    w->n_alive--;
    /* A slot whose generation cannot grow any more is retired rather than
     * wrapped, so an old id can never come back to life. */
    if (slot->gen == UINT32_MAX)
        return;
    slot->gen++;
    w->free_stack[w->n_free++] = idx;
}

static int push_cmd(ecs_world_t *w, ecs__cmd_t cmd, const char *fn)
{
    if (w->n_cmds == w->cap_cmds) {
        uint32_t cap = w->cap_cmds ? w->cap_cmds * 2 : MIN_CMD_CAP;
        ecs__cmd_t *cmds = realloc(w->cmds, sizeof *cmds * cap);
        if (!cmds)
            return ecs__fail(w, MT_ERR_NOMEM, "%s: out of memory for %u deferred commands", fn,
                             cap);
        w->cmds = cmds;
        w->cap_cmds = cap;
    }
    w->cmds[w->n_cmds++] = cmd;
    return 0;
}

int ecs_destroy(ecs_world_t *w, ecs_entity_t e)
{
    if (!w)
        return MT_ERR_INVALID;
    int err = check_alive(w, e, "ecs_destroy");
    if (err)
        return err;
    if (ecs_entity_eq(e, w->singleton))
        return ecs__fail(w, MT_ERR_USAGE,
                         "ecs_destroy: the singleton entity lives as long as the world");
    if (w->defer_depth) {
        err = push_cmd(w, (ecs__cmd_t){.kind = ECS__CMD_DESTROY, .e = e}, "ecs_destroy");
        if (err)
            return err;
    } else {
        destroy_now(w, ecs_entity_index(e));
    }
    ecs__ok(w);
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Components                                                               */
/* ------------------------------------------------------------------------ */

static int store_reserve(ecs_world_t *w, ecs__store_t *s, uint32_t need)
{
    if (need > w->max_entities)
        need = w->max_entities; /* one value per entity at most */
    if (need <= s->cap)
        return 0;
    uint32_t cap = s->cap ? s->cap : MIN_STORE_CAP;
    while (cap < need)
        cap = cap > w->max_entities / 2 ? w->max_entities : cap * 2;
    if (cap > w->max_entities)
        cap = w->max_entities;
    uint32_t *dense = realloc(s->dense, sizeof *dense * cap);
    if (!dense)
        return MT_ERR_NOMEM;
    s->dense = dense;
    if (s->size) {
        unsigned char *data = realloc(s->data, s->size * cap);
        if (!data)
            return MT_ERR_NOMEM; /* dense grew, cap did not: still consistent */
        s->data = data;
    }
    s->cap = cap;
    return 0;
}

int ecs_component_register(ecs_world_t *w, const ecs_component_desc_t *desc, ecs_comp_t *out)
{
    if (!w)
        return MT_ERR_INVALID;
    if (out)
        *out = (ecs_comp_t){0};
    if (!desc || !out)
        return ecs__fail(w, MT_ERR_INVALID, "ecs_component_register: `desc` or `out` is NULL");
    if (!desc->name || !desc->name[0])
        return ecs__fail(w, MT_ERR_INVALID,
                         "ecs_component_register: ecs_component_desc_t.name is empty");
    if (strlen(desc->name) >= ECS_NAME_MAX)
        return ecs__fail(w, MT_ERR_INVALID,
                         "ecs_component_register: ecs_component_desc_t.name \"%.40s...\" is longer "
                         "than %u bytes",
                         desc->name, ECS_NAME_MAX - 1);
    if (desc->size > ECS_COMPONENT_SIZE_LIMIT)
        return ecs__fail(
            w, MT_ERR_INVALID,
            "ecs_component_register: ecs_component_desc_t.size = %zu of \"%s\" exceeds %u bytes"
            " (store a pointer to large data instead)",
            desc->size, desc->name, ECS_COMPONENT_SIZE_LIMIT);
    for (uint32_t i = 0; i < w->n_stores; i++)
        if (strcmp(w->stores[i].name, desc->name) == 0)
            return ecs__fail(w, MT_ERR_INVALID,
                             "ecs_component_register: component \"%s\" is already registered",
                             desc->name);
    if (w->n_stores == w->max_components)
        return ecs__fail(w, MT_ERR_LIMIT,
                         "ecs_component_register: \"%s\": all %u component ids are in use"
                         " (raise ecs_world_desc_t.max_components)",
                         desc->name, w->max_components);

    ecs__store_t *s = &w->stores[w->n_stores];
    memset(s, 0, sizeof *s);
    snprintf(s->name, sizeof s->name, "%s", desc->name);
    s->size = desc->size;
    s->sparse = calloc(w->max_entities, sizeof *s->sparse);
    if (!s->sparse || store_reserve(w, s, desc->capacity)) {
        free(s->sparse);
        free(s->dense);
        free(s->data);
        memset(s, 0, sizeof *s);
        return ecs__fail(w, MT_ERR_NOMEM, "ecs_component_register: out of memory for \"%s\"",
                         desc->name);
    }
    w->n_stores++;
    *out = (ecs_comp_t){w->n_stores};
    ecs__ok(w);
    return 0;
}

ecs_comp_t ecs_component_lookup(ecs_world_t *w, const char *name)
{
    if (!w)
        return (ecs_comp_t){0};
    for (uint32_t i = 0; name && i < w->n_stores; i++) {
        if (strcmp(w->stores[i].name, name) == 0) {
            ecs__ok(w);
            return (ecs_comp_t){i + 1};
        }
    }
    ecs__fail(w, MT_ERR_NOENT, "ecs_component_lookup: no component named \"%s\"",
              name ? name : "(null)");
    return (ecs_comp_t){0};
}

const char *ecs_component_name(const ecs_world_t *w, ecs_comp_t c)
{
    int64_t si = w ? ecs__store_index(w, c) : -1;
    return si < 0 ? NULL : w->stores[si].name;
}

size_t ecs_component_size(const ecs_world_t *w, ecs_comp_t c)
{
    int64_t si = w ? ecs__store_index(w, c) : -1;
    return si < 0 ? 0 : w->stores[si].size;
}

uint32_t ecs_component_count(const ecs_world_t *w, ecs_comp_t c)
{
    int64_t si = w ? ecs__store_index(w, c) : -1;
    return si < 0 ? 0 : w->stores[si].count;
}

/* Immediate add: the value of `index` in `s`, zeroed when new; NULL on NOMEM. */
static void *store_add(ecs_world_t *w, ecs__store_t *s, uint32_t index)
{
    if (ecs__store_has(s, index))
        return ecs__store_at(w, s, s->sparse[index]);
    if (store_reserve(w, s, s->count + 1))
        return NULL;
    uint32_t d = s->count++;
    s->dense[d] = index;
    s->sparse[index] = d;
    void *p = ecs__store_at(w, s, d);
    if (s->size)
        memset(p, 0, s->size);
    return p;
}

/* Zeroed staging memory for a deferred add; stays put until the flush. */
static void *stage_alloc(ecs_world_t *w, size_t size)
{
    size_t a = sizeof(max_align_t);
    size = (size + a - 1) / a * a;
    ecs__block_t *b = w->cur;
    while (b && b->cap - b->used < size)
        b = b->next;
    if (!b) {
        size_t cap = size > STAGE_BLOCK_BYTES ? size : STAGE_BLOCK_BYTES;
        b = malloc(sizeof *b + cap);
        if (!b)
            return NULL;
        b->cap = cap;
        b->used = 0;
        /* Insert after the current block; blocks behind it are unused this round. */
        if (w->cur) {
            b->next = w->cur->next;
            w->cur->next = b;
        } else {
            b->next = w->blocks;
            w->blocks = b;
        }
    }
    w->cur = b;
    void *p = (unsigned char *)b->data + b->used;
    b->used += size;
    memset(p, 0, size);
    return p;
}

void *ecs_add(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c)
{
    if (!w)
        return NULL;
    ecs__store_t *s = NULL;
    if (check_alive(w, e, "ecs_add") || check_comp(w, c, "ecs_add", &s))
        return NULL;
    void *p;
    if (w->defer_depth) {
        p = s->size ? stage_alloc(w, s->size) : (void *)&w->tag_value;
        if (!p) {
            ecs__fail(w, MT_ERR_NOMEM, "ecs_add: out of memory staging \"%s\" (%zu bytes)", s->name,
                      s->size);
            return NULL;
        }
        ecs__cmd_t cmd = {.kind = ECS__CMD_ADD,
                          .store = (uint32_t)(s - w->stores),
                          .e = e,
                          .data = s->size ? p : NULL};
        if (push_cmd(w, cmd, "ecs_add"))
            return NULL;
    } else {
        p = store_add(w, s, ecs_entity_index(e));
        if (!p) {
            ecs__fail(w, MT_ERR_NOMEM, "ecs_add: out of memory growing \"%s\" past %u values",
                      s->name, s->cap);
            return NULL;
        }
    }
    ecs__ok(w);
    return p;
}

int ecs_set(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c, const void *value, size_t size)
{
    if (!w)
        return MT_ERR_INVALID;
    ecs__store_t *s = NULL;
    int err = check_alive(w, e, "ecs_set");
    if (!err)
        err = check_comp(w, c, "ecs_set", &s);
    if (err)
        return err;
    if (size != s->size || (size && !value))
        return ecs__fail(w, MT_ERR_INVALID, "ecs_set: \"%s\" has %zu bytes, got %zu bytes%s",
                         s->name, s->size, size, size && !value ? " from NULL" : "");
    void *p = ecs_add(w, e, c);
    if (!p)
        return w->err;
    if (size)
        memcpy(p, value, size);
    return 0;
}

void *ecs_get(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c)
{
    if (!w)
        return NULL;
    ecs__store_t *s = NULL;
    if (check_alive(w, e, "ecs_get") || check_comp(w, c, "ecs_get", &s))
        return NULL;
    ecs__ok(w);
    uint32_t idx = ecs_entity_index(e);
    return ecs__store_has(s, idx) ? ecs__store_at(w, s, s->sparse[idx]) : NULL;
}

bool ecs_has(const ecs_world_t *w, ecs_entity_t e, ecs_comp_t c)
{
    if (!ecs_is_alive(w, e))
        return false;
    int64_t si = ecs__store_index(w, c);
    return si >= 0 && ecs__store_has(&w->stores[si], ecs_entity_index(e));
}

int ecs_remove(ecs_world_t *w, ecs_entity_t e, ecs_comp_t c)
{
    if (!w)
        return MT_ERR_INVALID;
    ecs__store_t *s = NULL;
    int err = check_alive(w, e, "ecs_remove");
    if (!err)
        err = check_comp(w, c, "ecs_remove", &s);
    if (err)
        return err;
    if (w->defer_depth) {
        err = push_cmd(
            w, (ecs__cmd_t){.kind = ECS__CMD_REMOVE, .store = (uint32_t)(s - w->stores), .e = e},
            "ecs_remove");
        if (err)
            return err;
    } else if (ecs__store_has(s, ecs_entity_index(e))) {
        store_remove(s, ecs_entity_index(e));
    }
    ecs__ok(w);
    return 0;
}

ecs_entity_t ecs_singleton_entity(ecs_world_t *w)
{
    if (!w)
        return ECS_ENTITY_NULL;
    if (!ecs_is_alive(w, w->singleton))
        w->singleton = ecs_create(w);
    return w->singleton;
}

void *ecs_singleton_add(ecs_world_t *w, ecs_comp_t c)
{
    ecs_entity_t e = ecs_singleton_entity(w);
    return e.id ? ecs_add(w, e, c) : NULL;
}

void *ecs_singleton_get(ecs_world_t *w, ecs_comp_t c)
{
    ecs_entity_t e = ecs_singleton_entity(w);
    return e.id ? ecs_get(w, e, c) : NULL;
}

/* ------------------------------------------------------------------------ */
/* Deferral and the command buffer                                          */
/* ------------------------------------------------------------------------ */

int ecs__flush(ecs_world_t *w)
{
    if (w->flushing)
        return 0;
    /* Nothing called from here can record commands (depth is 0 and there are
     * no observers), so the command array does not change under the loop. */
    w->flushing = true;
    int first = 0;
    for (uint32_t i = 0; i < w->n_cmds; i++) {
        const ecs__cmd_t *cmd = &w->cmds[i];
        if (!ecs_is_alive(w, cmd->e))
            continue; /* destroyed by an earlier command */
        uint32_t idx = ecs_entity_index(cmd->e);
        ecs__store_t *s = &w->stores[cmd->store];
        switch (cmd->kind) {
        case ECS__CMD_DESTROY:
            destroy_now(w, idx);
            break;
        case ECS__CMD_ADD: {
            void *p = store_add(w, s, idx);
            if (!p) {
                MT_ERROR("ecs", "deferred add of \"%s\" to entity %u dropped: out of memory",
                         s->name, idx);
                if (!first)
                    first =
                        ecs__fail(w, MT_ERR_NOMEM,
                                  "flush: out of memory adding \"%s\" to entity %u", s->name, idx);
            } else if (cmd->data) {
                memcpy(p, cmd->data, s->size);
            }
            break;
        }
        case ECS__CMD_REMOVE:
            if (ecs__store_has(s, idx))
                store_remove(s, idx);
            break;
        }
    }
    w->n_cmds = 0;
    for (ecs__block_t *b = w->blocks; b; b = b->next)
        b->used = 0;
    w->cur = w->blocks;
    w->flushing = false;
    return first;
}

void ecs__defer_push(ecs_world_t *w)
{
    w->defer_depth++;
}

int ecs__defer_pop(ecs_world_t *w)
{
    if (w->defer_depth == 0)
        return MT_ERR_USAGE;
    if (--w->defer_depth)
        return 0;
    return ecs__flush(w);
}

void ecs_defer_begin(ecs_world_t *w)
{
    if (w)
        ecs__defer_push(w);
}

int ecs_defer_end(ecs_world_t *w)
{
    if (!w)
        return MT_ERR_INVALID;
    if (w->defer_depth == 0)
        return ecs__fail(w, MT_ERR_USAGE, "ecs_defer_end: no matching ecs_defer_begin");
    int err = ecs__defer_pop(w);
    if (!err)
        ecs__ok(w);
    return err;
}

bool ecs_is_deferred(const ecs_world_t *w)
{
    return w && w->defer_depth > 0;
}
