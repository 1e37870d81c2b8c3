/* Kiosk system (issue 8): the attract loop after an idle timeout, and the
 * first touch of a visitor bringing back a fresh model. */
#include "systems/components.h"

#include "core/log.h"
#include "input/replay.h"

#include <stdio.h>
#include <string.h>

static void start_attract(ecs_world_t *w, const scene_components_t *sc, kiosk_resource_t *k)
{
    mt_diag_t d = {{0}};
    touch_reset(w, sc);
    ui_activate(w, sc, UI_CONTROL_PIN, REPLAY_VALUE_OFF, 0, NULL);
    if (record_load(w, sc, k->attract_path, &d) ||
        record_transport(w, sc, UI_CONTROL_PLAY, REPLAY_VALUE_ON, &d)) {
        MT_WARN("kiosk", "cannot play the attract loop: %s", d.msg);
        k->idle = 0.0; /* try again after the next timeout, not every frame */
        return;
    }
    k->attract = true;
    k->loops++;
}

/* Kiosk (phase INPUT, before the recorder and the touch system): a live
 * touch this frame ends the attract loop and resets the model before the
 * touch system sees the touch, so the visitor starts on a fresh model. */
static void kiosk_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    kiosk_resource_t *k = ecs_singleton_get(w, sc->kiosk);
    const touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    if (!k || !k->on || !tr)
        return;
    bool live = tr->live_events != k->live_events;
    k->live_events = tr->live_events;
    if (live) {
        k->idle = 0.0;
        if (k->attract) {
            k->attract = false;
            record_transport(w, sc, UI_CONTROL_PLAY, REPLAY_VALUE_OFF, NULL);
            touch_reset(w, sc);
            ui_activate(w, sc, UI_CONTROL_ANIMATION, REPLAY_VALUE_OFF, 0, NULL);
            MT_INFO("kiosk", "a visitor: attract loop stopped, fresh model");
        }
        return;
    }
    k->idle += dt;
    if (k->attract) {
        if (!record_playing(w, sc))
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
    kiosk_resource_t *k = ecs_singleton_get(w, sc->kiosk);
    if (!k)
        return mt_diag_set(d, MT_ERR_INVALID, "no kiosk resource");
    if (!(idle_timeout > 0.0))
        return mt_diag_set(d, MT_ERR_RANGE, "idle timeout %g: must be > 0 seconds", idle_timeout);
    if (strlen(attract) >= sizeof k->attract_path)
        return mt_diag_set(d, MT_ERR_RANGE, "attract path too long");
    k->on = true;
    k->idle_timeout = idle_timeout;
    snprintf(k->attract_path, sizeof k->attract_path, "%s", attract);
    const touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    k->live_events = tr ? tr->live_events : 0;
    return 0;
}

int scene_register_kiosk(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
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
