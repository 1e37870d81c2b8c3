/* Record system: the frames of the current pass (scrubbing and Export show them) and the frozen picture of a pause. */
#include "systems/record_internal.h"

#include "render/render.h"

#include <stdlib.h>
#include <string.h>

/* ---- the stored frames ------------------------------------------------------- */

void record__store_drop(record_state_t *st)
{
    anim_store_destroy(&st->store);
    st->store_ok = false;
    st->store_gen++;
}

void record__store_begin(record_state_t *st, const mesh_component_t *mc)
{
    record__store_drop(st);
    if (anim_store_create(mc->rest.positions, mc->rest.vertex_count, &st->store, NULL) == 0) {
        st->store_ok = true;
        st->store_uniform = true;
    }
}

void record__store_push(record_state_t *st, const mesh_component_t *mc, const transform_t *tf, double clock,
                        bool uniform)
{
    if (!st->store || !st->store_ok)
        return;
    uint32_t n = anim_store_frame_count(st->store);
    if (n == st->store_cap) {
        uint32_t cap = st->store_cap ? 2 * st->store_cap : 1024;
        double *t = realloc(st->store_t, sizeof *t * cap);
        if (!t) {
            st->store_ok = false;
            return;
        }
        st->store_t = t;
        st->store_cap = cap;
    }
    if (anim_store_push(st->store, mc->current, tf->model.m, NULL) != 0) {
        st->store_ok = false;
        return;
    }
    st->store_t[n] = clock;
    st->store_uniform &= uniform;
}

/* The last stored frame at or before `clock`, or -1. */
static int64_t store_frame_at(const record_state_t *st, double clock)
{
    if (!st->store)
        return -1;
    uint32_t n = anim_store_frame_count(st->store);
    if (n == 0 || st->store_t[0] > clock + EPS_MS)
        return -1;
    uint32_t lo = 0, hi = n - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo + 1) / 2;
        if (st->store_t[mid] <= clock + EPS_MS)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

bool record__store_complete(const record_resource_t *r)
{
    const record_state_t *st = r->st;
    if (!st->store || !st->store_ok || !st->store_uniform)
        return false;
    uint32_t n = anim_store_frame_count(st->store);
    return n > 0 && st->store_t[n - 1] >= recording_end_ms(&r->rec) - EPS_MS;
}

/* ---- the frozen picture ------------------------------------------------------- */

static bool frozen_buffer(record_state_t *st, uint32_t nv)
{
    if (st->frozen_pos && st->nv == nv)
        return true;
    free(st->frozen_pos);
    st->frozen_pos = malloc(sizeof(float) * 3 * (nv ? nv : 1));
    st->nv = st->frozen_pos ? nv : 0;
    return st->frozen_pos != NULL;
}

void record__freeze_current(ecs_world_t *w, const scene_components_t *sc, record_state_t *st)
{
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!world_find_model(w, sc, &e, &mc, &tf) || !frozen_buffer(st, mc->rest.vertex_count))
        return;
    memcpy(st->frozen_pos, mc->current, sizeof(float) * 3 * mc->rest.vertex_count);
    memcpy(st->frozen_model, tf->model.m, sizeof st->frozen_model);
    st->frozen = true;
    st->frozen_uploaded = false;
}

/* Shows the stored frame at `clock` (if any is stored). */
void record__freeze_stored(record_state_t *st, double clock)
{
    int64_t f = store_frame_at(st, clock);
    if (f < 0 || !frozen_buffer(st, anim_store_vertex_count(st->store)))
        return;
    anim_store_positions(st->store, (uint32_t)f, st->frozen_pos);
    memcpy(st->frozen_model, anim_store_model(st->store, (uint32_t)f), sizeof st->frozen_model);
    st->frozen = true;
    st->frozen_uploaded = false;
}

/* Back to the simulation's own picture. */
void record__unfreeze(ecs_world_t *w, const scene_components_t *sc, record_state_t *st)
{
    if (!st->frozen)
        return;
    st->frozen = false;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (world_find_model(w, sc, &e, &mc, &tf)) {
        transform_compose(tf, mc);
        mc->positions_dirty = true;
    }
}

/* The frozen picture replaces the simulation's on screen (only there: the
 * shown positions are also what a grab starts from). */
void record__show_frozen(ecs_world_t *w, const scene_components_t *sc, record_state_t *st, mesh_component_t *mc,
                         transform_t *tf)
{
    if (!st->frozen)
        return;
    render_resource_t *rr = world_resource(w, sc->render);
    if (rr && rr->renderer && mc->uploaded && st->nv == mc->rest.vertex_count &&
        (!st->frozen_uploaded || mc->positions_dirty)) {
        if (render_update_positions(rr->renderer, st->frozen_pos) == 0) {
            st->frozen_uploaded = true;
            mc->positions_dirty = false;
        }
    }
    memcpy(tf->model.m, st->frozen_model, sizeof st->frozen_model);
}
