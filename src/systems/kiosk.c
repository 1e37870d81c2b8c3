/* Kiosk system (issue 8): the attract loop after an idle timeout, and the
 * first touch of a visitor bringing back a fresh model (kiosk.h). */
#include "systems/kiosk.h"

#include "core/log.h"
#include "systems/record.h"
#include "systems/world.h"

#include <stdio.h>
#include <string.h>

static void ask(ecs_world_t *w, const scene_components_t *sc, int what, replay_value_kind_t kind, const char *path,
                uint32_t *id)
{
    mt_diag_t d = {{0}};
    if (control_push(w, sc, &(control_request_t){.what = what, .value_kind = kind, .source = CONTROL_SOURCE_KIOSK},
                     path, id, &d))
        MT_WARN("kiosk", "%s: %s", control_name(what), d.msg);
}

static void start_attract(ecs_world_t *w, const scene_components_t *sc, kiosk_resource_t *k)
{
    if (!world_resource(w, sc->record)) {
        if (!k->told_no_recorder)
            MT_WARN("kiosk", "no recorder: the attract loop cannot play");
        k->told_no_recorder = true;
        k->idle = 0.0;
        return;
    }
    ask(w, sc, UI_CONTROL_RESET, REPLAY_VALUE_NONE, NULL, NULL);
    ask(w, sc, UI_CONTROL_PIN, REPLAY_VALUE_OFF, NULL, NULL);
    /* A visitor's part edits are saved with the model (issue 14): the next
     * visitor finds the automatic parts. */
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    const parts_t *p = world_find_model(w, sc, &e, &mc, &tf) ? world_get(w, e, sc->parts) : NULL;
    if (p && p->seg && p->seg->edits.count)
        ask(w, sc, UI_CONTROL_RESET_PARTS, REPLAY_VALUE_NONE, NULL, NULL);
    ask(w, sc, CONTROL_LOAD_PLAY, REPLAY_VALUE_NONE, k->attract_path, &k->load_request);
    k->attract = true;
    k->loops++;
}

/* Kiosk (phase INPUT, before the recorder and the controls system): a live
 * touch this frame ends the attract loop and resets the model before the
 * touch system sees the touch. */
static void kiosk_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    kiosk_resource_t *k = world_resource(w, sc->kiosk);
    const input_queue_t *in = world_resource(w, sc->input);
    if (!k || !k->on || !in)
        return;
    /* The recorder answered the load of the last frame (it runs after us). */
    const control_request_t *rq = k->load_request ? control_done_find(w, sc, k->load_request) : NULL;
    if (rq) {
        k->load_request = 0;
        if (rq->status) {
            MT_WARN("kiosk", "cannot play the attract loop: %s", rq->msg);
            k->attract = false;
            k->loops--;
            k->idle = 0.0; /* try again after the next timeout, not every frame */
        }
    }
    bool live = in->live != k->live_events;
    k->live_events = in->live;
    const record_resource_t *rec = world_resource(w, sc->record);
    if (live) {
        k->idle = 0.0;
        if (k->attract) {
            k->attract = false;
            ask(w, sc, UI_CONTROL_PLAY, REPLAY_VALUE_OFF, NULL, NULL);
            ask(w, sc, UI_CONTROL_RESET, REPLAY_VALUE_NONE, NULL, NULL);
            ask(w, sc, UI_CONTROL_ANIMATION, REPLAY_VALUE_OFF, NULL, NULL);
            /* The attract loop shows the parts; with Animation off a drag on
             * the model would cut them (the part view, touch.h): a visitor
             * starts with the plain view, where a drag turns the model. */
            ask(w, sc, UI_CONTROL_PARTS, REPLAY_VALUE_OFF, NULL, NULL);
            MT_INFO("kiosk", "a visitor: attract loop stopped, fresh model");
        }
        return;
    }
    k->idle += dt;
    if (k->attract) {
        if (!k->load_request && !record_is_playing(rec))
            start_attract(w, sc, k); /* the loop ended: again */
        return;
    }
    if (k->idle >= k->idle_timeout) {
        MT_INFO("kiosk", "idle for %.0f s: attract loop", k->idle);
        start_attract(w, sc, k);
    }
}

int kiosk_enable(ecs_world_t *w, const scene_components_t *sc, double idle_timeout, const char *attract,
                 mt_diag_t *d)
{
    kiosk_resource_t *k = world_resource(w, sc->kiosk);
    if (!k)
        return mt_diag_set(d, MT_ERR_INVALID, "no kiosk system");
    if (!(idle_timeout > 0.0))
        return mt_diag_set(d, MT_ERR_RANGE, "idle timeout %g: must be > 0 seconds", idle_timeout);
    if (strlen(attract) >= sizeof k->attract_path)
        return mt_diag_set(d, MT_ERR_RANGE, "attract path too long");
    k->on = true;
    k->idle_timeout = idle_timeout;
    snprintf(k->attract_path, sizeof k->attract_path, "%s", attract);
    const input_queue_t *in = world_resource(w, sc->input);
    k->live_events = in ? in->live : 0;
    return 0;
}

int kiosk_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(kiosk_resource_t), &sc->kiosk)))
        return mt_diag_set(d, err, "cannot register the kiosk resource: %s", ecs_last_error_msg(w));
    if (!ecs_singleton_add(w, sc->kiosk))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the kiosk resource");
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "kiosk", .phase = ECS_PHASE_INPUT,
                                                           .fn = kiosk_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the kiosk system: %s", ecs_last_error_msg(w));
    return 0;
}
