/* ECS queries: iterate the entities that have a set of components, driven by the smallest set. */
#include "ecs/ecs_private.h"

#include <string.h>

int ecs_query_iter(ecs_world_t *w, const ecs_query_desc_t *desc, ecs_iter_t *it)
{
    if (!it)
        return w ? ecs__fail(w, MT_ERR_INVALID, "ecs_query_iter: `it` is NULL") : MT_ERR_INVALID;
    memset(it, 0, sizeof *it);
    it->world = w;
    if (!w)
        return it->err = MT_ERR_INVALID;
    if (!desc)
        return it->err = ecs__fail(w, MT_ERR_INVALID, "ecs_query_iter: `desc` is NULL");

    uint32_t n = 0;
    for (; n < ECS_QUERY_MAX_TERMS && desc->with[n].id; n++) {
        int64_t si = ecs__store_index(w, desc->with[n]);
        if (si < 0)
            return it->err = ecs__fail(
                       w, MT_ERR_INVALID,
                       "ecs_query_iter: ecs_query_desc_t.with[%u] = %u is not a registered"
                       " component (%u are)",
                       n, desc->with[n].id, w->n_stores);
        it->priv_with[n] = (uint32_t)si;
    }
    if (n == 0)
        return it->err = ecs__fail(
                   w, MT_ERR_INVALID,
                   "ecs_query_iter: ecs_query_desc_t.with[0] is 0; a query needs at least one"
                   " `with` component");
    uint32_t m = 0;
    for (; m < ECS_QUERY_MAX_TERMS && desc->without[m].id; m++) {
        int64_t si = ecs__store_index(w, desc->without[m]);
        if (si < 0)
            return it->err = ecs__fail(
                       w, MT_ERR_INVALID,
                       "ecs_query_iter: ecs_query_desc_t.without[%u] = %u is not a registered"
                       " component (%u are)",
                       m, desc->without[m].id, w->n_stores);
        it->priv_without[m] = (uint32_t)si;
    }
    it->n_fields = n;
    it->priv_n_without = m;

    /* Drive from the smallest set: every other term is an O(1) sparse lookup,
     * so the cost is the size of the rarest component. */
    uint32_t best = 0;
    for (uint32_t i = 1; i < n; i++)
        if (w->stores[it->priv_with[i]].count < w->stores[it->priv_with[best]].count)
            best = i;
    it->priv_driver = best;
    /* Structural changes are deferred from here on, so the driver's count and
     * every store's addresses stay fixed until the iteration ends. */
    it->priv_end = w->stores[it->priv_with[best]].count;
    it->priv_active = true;
    ecs__defer_push(w);
    ecs__ok(w);
    return 0;
}

void ecs_iter_fini(ecs_iter_t *it)
{
    if (!it || !it->priv_active)
        return;
    it->priv_active = false;
    it->entity = ECS_ENTITY_NULL;
    memset(it->fields, 0, sizeof it->fields);
    int err = ecs__defer_pop(it->world);
    if (err)
        it->err = err;
}

static bool matches(ecs_world_t *w, const ecs_iter_t *it, uint32_t idx)
{
    for (uint32_t i = 0; i < it->n_fields; i++)
        if (i != it->priv_driver && !ecs__store_has(&w->stores[it->priv_with[i]], idx))
            return false;
    for (uint32_t i = 0; i < it->priv_n_without; i++)
        if (ecs__store_has(&w->stores[it->priv_without[i]], idx))
            return false;
    return true;
}

bool ecs_iter_next(ecs_iter_t *it)
{
    if (!it || !it->priv_active)
        return false;
    ecs_world_t *w = it->world;
    const ecs__store_t *driver = &w->stores[it->priv_with[it->priv_driver]];
    while (it->priv_pos < it->priv_end) {
        uint32_t idx = driver->dense[it->priv_pos++];
        if (!matches(w, it, idx))
            continue;
        it->entity = ecs__entity_of(w, idx);
        for (uint32_t i = 0; i < it->n_fields; i++) {
            ecs__store_t *s = &w->stores[it->priv_with[i]];
            it->fields[i] = ecs__store_at(w, s, s->sparse[idx]);
        }
        return true;
    }
    ecs_iter_fini(it);
    return false;
}

int ecs_query_each(ecs_world_t *w, const ecs_query_desc_t *desc, ecs_each_fn fn, void *user)
{
    if (w && !fn)
        return ecs__fail(w, MT_ERR_INVALID, "ecs_query_each: `fn` is NULL");
    ecs_iter_t it;
    int err = ecs_query_iter(w, desc, &it);
    if (err)
        return err;
    while (ecs_iter_next(&it))
        fn(&it, user);
    return it.err;
}

uint32_t ecs_query_count(ecs_world_t *w, const ecs_query_desc_t *desc)
{
    ecs_iter_t it;
    if (ecs_query_iter(w, desc, &it))
        return 0;
    uint32_t n = 0;
    while (ecs_iter_next(&it))
        n++;
    return n;
}
