/* Controls system: the control requests of the frame applied, in order, by writing the owners' data (controls.h). */
#include "systems/controls.h"

#include "core/log.h"
#include "systems/deform.h"
#include "systems/touch.h"
#include "systems/world.h"

#include <stdio.h>
#include <string.h>

static bool toggle(replay_value_kind_t kind, bool now)
{
    return kind == REPLAY_VALUE_NONE ? !now : kind == REPLAY_VALUE_ON;
}

/* One request: its answer in rq->status / rq->msg. */
static void apply(ecs_world_t *w, const scene_components_t *sc, control_request_t *rq)
{
    if (rq->taken)
        return; /* the recorder's, answered there */
    mt_diag_t d = {{0}};
    int err = control_available(w, sc, rq, &d);
    if (err) {
        control_answer(rq, err, "%s", d.msg);
        /* Record, Play and Export without a recorder: the user is told (a
         * greyed button cannot be tapped, but a script, a key or the kiosk
         * can ask). */
        if (rq->what == UI_CONTROL_RECORD || rq->what == UI_CONTROL_PLAY || rq->what == UI_CONTROL_EXPORT)
            notice_post(w, sc, "%s", d.msg);
        return;
    }
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    world_find_model(w, sc, &e, &mc, &tf);
    switch (rq->what) {
    case UI_CONTROL_ANIMATION:
    case UI_CONTROL_PIN:
    case UI_CONTROL_RESET:
    case CONTROL_WIDGET:
    case CONTROL_WIDGET_FOLLOW: {
        touch_resource_t *tr = world_resource(w, sc->touch);
        if (tr->action_count < CONTROL_QUEUE_MAX)
            tr->actions[tr->action_count++] = (touch_action_t){.what = rq->what, .value_kind = rq->value_kind};
        break;
    }
    case UI_CONTROL_VOLUME: {
        deform_t *df = world_get(w, e, sc->deform);
        df->volume_want = toggle(rq->value_kind, df->volume_want);
        df->volume_request = rq->id;
        break;
    }
    case UI_CONTROL_PARTS: {
        parts_t *p = world_get(w, e, sc->parts);
        if (rq->value_kind == REPLAY_VALUE_NUMBER) {
            p->k = (uint32_t)rq->value;
            p->show = true;
        } else {
            p->show = toggle(rq->value_kind, p->show);
        }
        if (p->show && !p->seg)
            notice_post(w, sc, "the parts are still being prepared");
        break;
    }
    case UI_CONTROL_RESET_PARTS: {
        /* The parts system drops the edits when no job reads the parts. */
        parts_t *p = world_get(w, e, sc->parts);
        if (!p->seg)
            control_answer(rq, MT_ERR_BUSY, "the parts are still being prepared");
        else if (parts_edit_want(p, &(partition_edit_t){.kind = PARTS_EDIT_RESET}))
            control_answer(rq, MT_ERR_BUSY, "too many part edits at once");
        break;
    }
    case UI_CONTROL_PLAIN: {
        /* The plain model: clay, so that the shape (and the parts) read
         * without the texture; the materials come back when it goes off. */
        render_resource_t *rr = world_resource(w, sc->render);
        rr->plain = toggle(rq->value_kind, rr->plain);
        break;
    }
    case UI_CONTROL_NEXT: {
        ui_resource_t *ui = world_resource(w, sc->ui);
        ui->next_model_requested = true;
        break;
    }
    default:
        control_answer(rq, MT_ERR_INVALID, "%s is not a control this system applies", control_name(rq->what));
        break;
    }
}

/* Controls (phase CONTROLS): the queue, in order, into `done`. */
static void controls_system(ecs_world_t *w, void *user, double dt)
{
    (void)dt;
    const scene_components_t *sc = user;
    control_queue_t *q = world_resource(w, sc->controls);
    if (!q)
        return;
    q->done_count = 0;
    for (uint32_t i = 0; i < q->count; i++) {
        control_request_t *rq = &q->pending[i];
        apply(w, sc, rq);
        if (rq->status && rq->source == CONTROL_SOURCE_PLAYBACK)
            MT_WARN("record", "recorded ui %s: %s", control_name(rq->what), rq->msg);
        q->done[q->done_count++] = *rq;
    }
    q->count = 0;
    memset(q->path_used, 0, sizeof q->path_used);
}

int controls_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err = ecs_system_register(w, &(ecs_system_desc_t){.name = "controls", .phase = ECS_PHASE_CONTROLS,
                                                           .fn = controls_system, .user = sc}, NULL);
    if (err)
        return mt_diag_set(d, err, "cannot register the controls system: %s", ecs_last_error_msg(w));
    return 0;
}
