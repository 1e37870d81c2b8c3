/* Record system: the pass's input: the live fingers (slots, the take, the timeline's), the recording's fingers and
 * commands injected, the preamble that puts the app at a recording's start. */
#include "systems/record_internal.h"

#include "input/event_queue.h"

#include "core/log.h"
#include "systems/deform.h"
#include "systems/touch.h"

#include <string.h>

/* A recorded `ui` command: a request for the controls system (source
 * PLAYBACK: neither recorded again nor taken as the user's). While a
 * layer-remove is being taken (st->insert_at >= 0) its preamble takes the
 * request's place in the queue's order, as it did when it was applied at
 * once; otherwise it goes at the end. */
void record__apply_cmd(ecs_world_t *w, const scene_components_t *sc, record_state_t *st, const char *name,
                       replay_value_kind_t kind, double value)
{
    mt_diag_t d = {{0}};
    int err;
    if (st->insert_at >= 0) {
        err = control_insert(w, sc, (uint32_t)st->insert_at, name, kind, value, &d);
        if (!err)
            st->insert_at++;
    } else {
        err = control_push_named(w, sc, name, kind, value, CONTROL_SOURCE_PLAYBACK, 0, NULL, &d);
    }
    if (err)
        MT_WARN("record", "recorded ui %s: %s", name, d.msg);
}

void record__apply_preamble(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    for (uint32_t i = 0; i < r->rec.preamble_count; i++) {
        const replay_cmd_t *c = &r->rec.preamble[i];
        if (c->kind == REPLAY_UI)
            record__apply_cmd(w, sc, r->st, c->name, c->value_kind, c->value);
    }
}

/* The settings a fresh app needs to be where the first take begins. */
void record__capture_preamble(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    recording_t *rec = &r->rec;
    rec->preamble_count = 0;
    const render_resource_t *rr = world_resource(w, sc->render);
    const touch_resource_t *tr = world_resource(w, sc->touch);
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!world_find_model(w, sc, &e, &mc, &tf))
        return;
    uint32_t vw = rr ? rr->width : 0, vh = rr ? rr->height : 0;
    if (rr && rr->renderer)
        render_size(rr->renderer, &vw, &vh);
    if (vw && vh)
        recording_preamble_add(rec, &(replay_cmd_t){.kind = REPLAY_SIZE, .width = vw, .height = vh}, NULL);
    const parts_t *p = world_get(w, e, sc->parts);
    const deform_t *df = world_get(w, e, sc->deform);
    /* Without a touch system its settings are at their defaults. */
    bool follows = tr ? tr->widget.follows : true, animation = tr && tr->animation, pin = tr && tr->pin;
#define ON_OFF(b) ((b) ? REPLAY_VALUE_ON : REPLAY_VALUE_OFF)
    struct {
        const char *name;
        replay_value_kind_t kind;
        double value;
    } set[] = {
        {"reset", REPLAY_VALUE_NONE, 0},
        {"widget-follow", ON_OFF(follows), 0},
        {"animation", ON_OFF(animation), 0},
        {"volume", ON_OFF(df && df->volume_on), 0},
        {"pin", ON_OFF(pin), 0},
        {"parts", REPLAY_VALUE_NUMBER, p ? p->k : PARTITION_K_DEFAULT},
        {"parts", ON_OFF(p && p->show), 0},
    };
#undef ON_OFF
    for (size_t i = 0; i < sizeof set / sizeof set[0]; i++)
        recording_preamble_add(rec,
                               &(replay_cmd_t){.kind = REPLAY_UI, .name = control_name(control_from_name(set[i].name)),
                                               .value_kind = set[i].kind, .value = set[i].value},
                               NULL);
}

/* Into the frame's queue by its rules (input/event_queue.h: moves merge when
 * it is full; a down, up or cancel is never dropped). */
static void push_event(input_queue_t *in, input_event_type_t type, uint32_t slot, float x, float y, double t)
{
    input_event_t ev = {.type = type, .slot = slot, .x = x, .y = y, .time = t};
    if (input_queue_push(in->events, &in->count, INPUT_QUEUE_MAX, &ev) == INPUT_QUEUE_LEFT_OUT)
        MT_WARN("record", "more than %u touches start in one frame: one left out", INPUT_QUEUE_MAX_DOWNS);
}

/* Lifts every injected finger (CANCEL: the touch system drops it without acting). */
void record__cancel_injected(ecs_world_t *w, const scene_components_t *sc, record_state_t *st)
{
    input_queue_t *in = world_resource(w, sc->input);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        if (st->owner[s] == OWN_INJECTED) {
            if (in)
                push_event(in, INPUT_CANCEL, s, 0.0f, 0.0f, st->sim_now);
            st->owner[s] = OWN_FREE;
        }
        st->inj_phys[s] = -1;
    }
    st->cancel_injected = false;
}

/* The live events of this frame (`in`, taken out of the queue): slots
 * mapped, fingers the recording owns dropped, the timeline's handled, the
 * take's recorded; what is kept goes back into the queue. */
static void keep(input_queue_t *in, const input_event_t *ev)
{
    if (input_queue_push(in->events, &in->count, INPUT_QUEUE_MAX, ev) == INPUT_QUEUE_LEFT_OUT)
        MT_WARN("record", "more than %u touches start in one frame: one left out", INPUT_QUEUE_MAX_DOWNS);
}

void record__live_events(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, input_queue_t *q,
                         const input_event_t *in, uint32_t n)
{
    record_state_t *st = r->st;
    const ui_resource_t *ui = world_resource(w, sc->ui);
    for (uint32_t i = 0; i < n; i++) {
        input_event_t ev = in[i];
        ev.time = st->sim_now;
        if (ev.type == INPUT_FRAME) {
            keep(q, &ev);
            continue;
        }
        uint32_t ls = ev.slot;
        if (ls >= INPUT_MAX_SLOTS)
            continue;
        bool lift = ev.type == INPUT_UP || ev.type == INPUT_CANCEL;
        if (ev.type == INPUT_DOWN) {
            if (st->live_kind[ls] != LIVE_NONE && st->live_kind[ls] != LIVE_DROPPED && st->live_phys[ls] >= 0)
                st->owner[st->live_phys[ls]] = OWN_FREE; /* a down without an up: the old finger is gone */
            float px = ev.x * (float)(ui ? ui->width : 0), py = ev.y * (float)(ui ? ui->height : 0);
            int part = ui && ui->timeline.strip.h > 0.0f ? ui_timeline_hit(&ui->timeline, px, py) : -1;
            bool control = ui && !ui->hidden && ui_layout_hit(&ui->layout, px, py) >= 0;
            uint8_t kind = part >= 0 ? LIVE_TIMELINE : control ? LIVE_CONTROL : LIVE_MODEL;
            /* The model belongs to the recording while it plays, seeks or is paused. */
            if (kind == LIVE_MODEL && r->mode != RECORD_IDLE && !(r->taking && st->take_open)) {
                st->live_kind[ls] = LIVE_DROPPED;
                if (r->mode == RECORD_PAUSED || (r->mode == RECORD_PLAYING && !r->taking))
                    notice_post(w, sc, "The recording is %s: tap Record to add a layer, or Reset to pose freely",
                              r->mode == RECORD_PAUSED ? "paused" : "playing");
                continue;
            }
            int p = st->owner[ls] == OWN_FREE ? (int)ls : -1;
            for (uint32_t s = 0; p < 0 && s < INPUT_MAX_SLOTS; s++)
                if (st->owner[s] == OWN_FREE)
                    p = (int)s;
            if (p < 0) {
                st->live_kind[ls] = LIVE_DROPPED;
                continue;
            }
            st->owner[p] = OWN_LIVE;
            st->live_phys[ls] = (int8_t)p;
            st->live_kind[ls] = kind;
            st->live_part[ls] = (int8_t)part;
            st->live_x[ls] = ev.x;
            st->live_y[ls] = ev.y;
            if (kind == LIVE_TIMELINE && part == UI_TIMELINE_TRACK)
                record__scrub(w, sc, r, px);
        } else if (st->live_kind[ls] == LIVE_NONE || st->live_kind[ls] == LIVE_DROPPED) {
            if (lift)
                st->live_kind[ls] = LIVE_NONE;
            continue;
        }
        uint32_t p = (uint32_t)st->live_phys[ls];
        ev.slot = p;
        if (ev.type == INPUT_MOTION) {
            st->live_x[ls] = ev.x;
            st->live_y[ls] = ev.y;
        }
        if (st->live_kind[ls] == LIVE_TIMELINE && !lift && ev.type == INPUT_MOTION &&
            st->live_part[ls] == UI_TIMELINE_TRACK)
            record__scrub(w, sc, r, ev.x * (float)(ui ? ui->width : 0));
        if (st->live_kind[ls] == LIVE_TIMELINE && ev.type == INPUT_UP && st->live_part[ls] != UI_TIMELINE_TRACK) {
            /* An up carries no position: the finger's last one. */
            float px = st->live_x[ls] * (float)(ui ? ui->width : 0), py = st->live_y[ls] * (float)(ui ? ui->height : 0);
            if (ui && ui_timeline_hit(&ui->timeline, px, py) == st->live_part[ls])
                record__timeline_tap(w, sc, r, st->live_part[ls]);
        }
        /* The take records the model's fingers that went down in it. */
        if (r->taking && st->take_open && st->live_kind[ls] == LIVE_MODEL) {
            if (ev.type == INPUT_DOWN)
                st->take_down |= 1u << p;
            if (st->take_down & (1u << p)) {
                static const replay_kind_t kinds[] = {REPLAY_DOWN, REPLAY_MOVE, REPLAY_UP, REPLAY_CANCEL};
                replay_cmd_t c = {.time_ms = r->clock_ms, .kind = kinds[ev.type], .slot = p, .x = ev.x, .y = ev.y};
                if (ev.type == INPUT_UP || ev.type == INPUT_CANCEL)
                    c.x = c.y = 0.0f;
                mt_diag_t d = {{0}};
                if (recording_layer_append(&st->take, &c, &d))
                    MT_WARN("record", "a touch is not recorded: %s", d.msg);
                if (lift)
                    st->take_down &= ~(1u << p);
            }
        }
        if (lift) {
            st->owner[p] = OWN_FREE;
            st->live_kind[ls] = LIVE_NONE;
        }
        keep(q, &ev);
    }
}

/* The stream's commands due by this frame's clock. */
void record__inject(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, input_queue_t *in)
{
    record_state_t *st = r->st;
    const recording_stream_t *s = &st->stream;
    while (st->next < s->count && s->cmds[st->next].time_ms <= r->clock_ms + EPS_MS) {
        size_t i = st->next++;
        const replay_cmd_t *c = &s->cmds[i];
        if (c->kind == REPLAY_UI) {
            record__apply_cmd(w, sc, st, c->name, c->value_kind, c->value);
            continue;
        }
        if (c->kind != REPLAY_DOWN && c->kind != REPLAY_MOVE && c->kind != REPLAY_UP && c->kind != REPLAY_CANCEL)
            continue;
        uint32_t ss = c->slot;
        if (c->kind == REPLAY_DOWN) {
            int p = st->owner[ss] == OWN_FREE ? (int)ss : -1;
            for (uint32_t t = 0; p < 0 && t < INPUT_MAX_SLOTS; t++)
                if (st->owner[t] == OWN_FREE)
                    p = (int)t;
            if (p < 0) {
                st->inj_phys[ss] = -2;
                continue;
            }
            if ((uint32_t)p != ss && st->remap_count < REMAP_MAX && s->index[i] < RECORDING_MARK_END)
                st->remaps[st->remap_count++] =
                    (remap_t){.layer = s->layer[i], .index = s->index[i], .slot = (uint32_t)p};
            st->owner[p] = OWN_INJECTED;
            st->inj_phys[ss] = (int8_t)p;
        }
        int p = st->inj_phys[ss];
        if (p < 0) {
            if (c->kind == REPLAY_UP || c->kind == REPLAY_CANCEL)
                st->inj_phys[ss] = -1;
            continue;
        }
        static const input_event_type_t types[] = {[REPLAY_DOWN] = INPUT_DOWN, [REPLAY_MOVE] = INPUT_MOTION,
                                                   [REPLAY_UP] = INPUT_UP, [REPLAY_CANCEL] = INPUT_CANCEL};
        push_event(in, types[c->kind], (uint32_t)p, c->x, c->y, st->sim_now);
        if (c->kind == REPLAY_UP || c->kind == REPLAY_CANCEL) {
            st->owner[p] = OWN_FREE;
            st->inj_phys[ss] = -1;
        }
    }
}

