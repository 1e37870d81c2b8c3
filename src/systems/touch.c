/* Touch system: input events → gestures → picking → handle grabs and drags (issue 6, DESIGN §5). */
#include "systems/components.h"

#include "core/log.h"
#include "mesh/bvh.h"
#include "mesh/pick.h"

#include <math.h>
#include <string.h>

int touch_push(ecs_world_t *w, const scene_components_t *sc, const input_event_t *ev)
{
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    if (!tr || tr->count >= TOUCH_QUEUE_MAX)
        return MT_ERR_LIMIT;
    tr->queue[tr->count++] = *ev;
    return 0;
}

/* The model entity and its pieces (one model in the scene). */
typedef struct model_view {
    ecs_entity_t e;
    mesh_component_t *mc;
    const transform_t *tr;
} model_view_t;

static bool find_model(ecs_world_t *w, const scene_components_t *sc, model_view_t *mv)
{
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->mesh, sc->transform}}, &it);
    bool found = ecs_iter_next(&it);
    if (found)
        *mv = (model_view_t){it.entity, it.fields[0], it.fields[1]};
    ecs_iter_fini(&it);
    return found;
}

/* A touch on the model: ray from the camera through the touch point, into
 * model space, against the BVH of the positions shown now. */
static bool pick_vertex(touch_resource_t *tr, const render_resource_t *rr, const model_view_t *mv, float x,
                        float y, uint32_t *vertex)
{
    pick_ray_t world, model;
    if (!rr->have_view || pick_ray_from_touch(&rr->view.view, &rr->view.proj, x, y, &world) ||
        pick_ray_to_model(&mv->tr->model, &world, &model))
        return false;
    bvh_hit_t hit;
    float o[3] = {model.origin.x, model.origin.y, model.origin.z}, dir[3] = {model.dir.x, model.dir.y, model.dir.z};
    if (!bvh_raycast(tr->bvh, mv->mc->current, o, dir, INFINITY, &hit))
        return false;
    *vertex = hit.vertex;
    return true;
}

static void grab(ecs_world_t *w, const scene_components_t *sc, touch_resource_t *tr, const render_resource_t *rr,
                 const model_view_t *mv, uint32_t slot, float x, float y)
{
    uint32_t v;
    if (slot >= INPUT_MAX_SLOTS || !pick_vertex(tr, rr, mv, x, y, &v))
        return;
    if (deform_grab(w, sc, mv->e, slot, v) != 0)
        return;
    const float *p = mv->mc->current + 3 * v;
    tr->slots[slot] = (touch_slot_t){.grabbed = true, .vertex = v, .target = v3(p[0], p[1], p[2])};
    /* The handle starts where the vertex is shown now. */
    const float *r = mv->mc->rest.positions + 3 * v;
    deform_move(w, sc, mv->e, slot, (float[3]){p[0] - r[0], p[1] - r[1], p[2] - r[2]});
}

static void drag(ecs_world_t *w, const scene_components_t *sc, touch_resource_t *tr, const render_resource_t *rr,
                 const model_view_t *mv, uint32_t slot, float x, float y)
{
    if (slot >= INPUT_MAX_SLOTS || !tr->slots[slot].grabbed || !rr->have_view)
        return;
    touch_slot_t *ts = &tr->slots[slot];
    vec3_t next;
    if (pick_drag_model(&mv->tr->model, &rr->view.view, &rr->view.proj, ts->target, x, y, &next) != 0)
        return; /* the ray missed the plane: keep the old target */
    ts->target = next;
    const float *r = mv->mc->rest.positions + 3 * ts->vertex;
    deform_move(w, sc, mv->e, slot, (float[3]){next.x - r[0], next.y - r[1], next.z - r[2]});
    if (!ts->pending_since)
        ts->pending_since = tr->frame;
}

static void release(ecs_world_t *w, const scene_components_t *sc, touch_resource_t *tr, const model_view_t *mv,
                    uint32_t slot)
{
    if (slot >= INPUT_MAX_SLOTS || !tr->slots[slot].grabbed)
        return;
    deform_release(w, sc, mv->e, slot);
    tr->slots[slot] = (touch_slot_t){0};
}

/* Touch (phase PICK): consumes the frame's events. Handles are grabbed at
 * touch-down (no waiting for the double-tap window); a recognised double
 * tap undoes the grab of its second touch. Drags follow the raw motion so
 * that what is under the finger moves with it in the same frame. */
static void touch_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    const render_resource_t *rr = ecs_singleton_get(w, sc->render);
    if (!tr)
        return;
    tr->frame++;
    model_view_t mv;
    if (!rr || !find_model(w, sc, &mv)) {
        tr->count = 0;
        return;
    }
    if (!tr->bvh) {
        if (bvh_build(mv.mc->current, mv.mc->rest.vertex_count, mv.mc->rest.faces, mv.mc->rest.face_count,
                      (bvh_t **)&tr->bvh, NULL) != 0)
            tr->bvh = NULL;
        tr->bvh_version = mv.mc->positions_version;
    }
    /* The mesh deformed since the last fit: the boxes follow (1.5 ms at 50k
     * vertices, so only when something moved and only when a touch needs it). */
    if (tr->bvh && tr->count && tr->bvh_version != mv.mc->positions_version) {
        bvh_refit(tr->bvh, mv.mc->current);
        tr->bvh_version = mv.mc->positions_version;
    }
    for (uint32_t i = 0; i < tr->count; i++) {
        const input_event_t *ev = &tr->queue[i];
        gesture_event_t ge[GESTURE_MAX_EVENTS_PER_FEED];
        size_t n = 0;
        gesture_feed(&tr->gesture, ev, ge, GESTURE_MAX_EVENTS_PER_FEED, &n);
        for (size_t k = 0; k < n; k++) {
            switch (ge[k].type) {
            case GESTURE_TOUCH_DOWN:
                if (tr->animation && tr->bvh)
                    grab(w, sc, tr, rr, &mv, ge[k].slot, ge[k].x, ge[k].y);
                break;
            case GESTURE_DOUBLE_TAP:
                /* The widget (thesis §3.4.2) is not built yet; the grab of the
                 * second touch is undone as DESIGN §5 requires. */
                release(w, sc, tr, &mv, ge[k].slot);
                break;
            case GESTURE_RELEASE:
            case GESTURE_CANCEL:
                release(w, sc, tr, &mv, ge[k].slot);
                break;
            default:
                break;
            }
        }
        if (ev->type == INPUT_MOTION)
            drag(w, sc, tr, rr, &mv, ev->slot, ev->x, ev->y);
    }
    tr->count = 0;
}

/* Latency (phase RENDER, before drawing): a drag is shown in this frame when
 * the deform system has a current binding. */
static void latency_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    model_view_t mv;
    if (!tr || !find_model(w, sc, &mv))
        return;
    const deform_t *df = ecs_get(w, mv.e, sc->deform);
    bool shown = df && deform_bound_roi_count(df) > 0 && !df->dirty;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        touch_slot_t *ts = &tr->slots[s];
        if (!ts->pending_since || !shown)
            continue;
        uint32_t lat = (uint32_t)(tr->frame - ts->pending_since);
        if (lat > tr->latency_max)
            tr->latency_max = lat;
        ts->pending_since = 0;
    }
}

void scene_release_touch(ecs_world_t *w, const scene_components_t *sc)
{
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    if (tr)
        bvh_destroy((bvh_t **)&tr->bvh);
}

int scene_register_touch(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(touch_resource_t), &sc->touch)))
        return mt_diag_set(d, err, "cannot register the touch resource: %s", ecs_last_error_msg(w));
    touch_resource_t *tr = ecs_singleton_add(w, sc->touch);
    if (!tr || gesture_init(&tr->gesture, NULL, d))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the touch resource");
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "touch", .phase = ECS_PHASE_PICK,
                                                           .fn = touch_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "latency", .phase = ECS_PHASE_RENDER,
                                                           .fn = latency_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the touch systems: %s", ecs_last_error_msg(w));
    return 0;
}
