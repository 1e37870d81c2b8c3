/* Record system: Record / Play / Export (DESIGN §6): the resource, its two systems, the requests it takes from the
 * control queue, and the pass (play, record over the layers, seek, export) as a state machine. */
#include "systems/record_internal.h"

#include "core/log.h"
#include "ecs/jobs.h"
#include "systems/deform.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

record_resource_t *record__res(ecs_world_t *w, const scene_components_t *sc)
{
    record_resource_t *r = world_resource(w, sc->record);
    return r && r->st ? r : NULL;
}

void record__request(record_state_t *st, int what, int value_kind)
{
    if (st->request_count < REQUEST_MAX)
        st->requests[st->request_count++] = (request_t){.what = what, .value_kind = value_kind};
    else
        MT_WARN("record", "too many Record/Play taps in one frame: one dropped");
}

/* ---- the pass ------------------------------------------------------------------------------ */

static void rebuild_stream(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    recording_stream_free(&st->stream);
    mt_diag_t d = {{0}};
    if (recording_merge(&r->rec, UINT32_MAX, &st->stream, &d))
        record__notice_fail(w, sc, "cannot prepare the recording", &d);
    st->next = 0;
}

/* Back to live: the pass (if any) ends where it is. */
void record__go_idle(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (st->pass_running || r->mode != RECORD_IDLE)
        st->cancel_injected = true;
    st->pass_running = st->settling = st->take_pending = false;
    if (r->mode == RECORD_PLAYING)
        r->playhead_ms = r->clock_ms;
    r->mode = RECORD_IDLE;
    r->exporting = false;
    record__unfreeze(w, sc, st);
}

/* Starts a pass: the start state now, the settle, then frames up to `target`. */
static void seek_begin(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, double target)
{
    record_state_t *st = r->st;
    record__cancel_injected(w, sc, st);
    record__unfreeze(w, sc, st);
    if (st->first_take)
        record__apply_cmd(w, sc, st, control_name(UI_CONTROL_RESET), REPLAY_VALUE_NONE, 0.0);
    else
        record__apply_preamble(w, sc, r);
    r->mode = RECORD_SEEKING;
    st->settling = true;
    st->pass_running = false;
    r->target_ms = r->playhead_ms = target;
    r->clock_ms = RECORDING_LEAD_MS;
    st->next = 0;
}

static void take_stop(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    r->taking = false;
    if (!st->take_open) { /* it never began (still seeking) */
        st->take_pending = false;
        if (st->first_take)
            st->first_take = false;
        record__go_idle(w, sc, r);
        return;
    }
    st->take_open = false;
    mt_diag_t d = {{0}};
    recording_layer_t *take = &st->take;
    int err = recording_layer_close(take, r->clock_ms, &d);
    /* Older fingers that had to move during this pass keep the slot they had. */
    for (uint32_t i = 0; i < st->remap_count && !err; i++) {
        const remap_t *m = &st->remaps[i];
        if (m->layer >= r->rec.layer_count)
            continue;
        recording_layer_t *l = &r->rec.layers[m->layer];
        uint32_t old = l->cmds[m->index].slot;
        for (size_t j = m->index; j < l->count; j++) {
            replay_cmd_t *c = &l->cmds[j];
            if (c->kind == REPLAY_UI || c->slot != old)
                continue;
            c->slot = m->slot;
            if (j > m->index && (c->kind == REPLAY_UP || c->kind == REPLAY_CANCEL))
                break;
        }
    }
    st->remap_count = 0;
    if (!err)
        err = recording_add_layer(&r->rec, take, &d);
    if (err) {
        record__notice_fail(w, sc, "the take is lost", &d);
        recording_layer_free(take);
    } else {
        uint32_t n = r->rec.layer_count;
        double len = record__seconds(r->rec.layers[n - 1].end_ms) - record__seconds(r->rec.layers[n - 1].start_ms);
        record__save(w, sc, r);
        if (r->path[0])
            notice_post(w, sc, "Layer %u recorded (%.1f s), saved to %s", n, len, r->path);
        else
            notice_post(w, sc, "Layer %u recorded (%.1f s)", n, len);
    }
    st->first_take = false;
    rebuild_stream(w, sc, r);
    record__go_idle(w, sc, r);
}

static double clamp_target(const record_resource_t *r)
{
    double end = recording_end_ms(&r->rec);
    double t = r->playhead_ms;
    return t > RECORDING_LEAD_MS + EPS_MS && t < end - EPS_MS ? t : RECORDING_LEAD_MS;
}

void record__pause_at(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (r->mode == RECORD_PLAYING) {
        record__freeze_current(w, sc, st);
        r->playhead_ms = r->clock_ms;
    } else if (r->mode == RECORD_SEEKING) { /* the picture of the target, if it was stored */
        record__freeze_current(w, sc, st);
        record__freeze_stored(st, r->playhead_ms);
    }
    st->pass_running = st->settling = false;
    st->cancel_injected = true;
    r->mode = RECORD_PAUSED;
    r->exporting = false;
}

static void record_start(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (r->rec.layer_count >= RECORDING_MAX_LAYERS) {
        notice_post(w, sc, "A recording holds %u layers: remove one before recording another", RECORDING_MAX_LAYERS);
        return;
    }
    r->taking = true;
    st->take_down = 0;
    if (r->rec.layer_count == 0) {
        /* A new recording: from the rest placement, with the settings as they are. */
        recording_free(&r->rec);
        r->path[0] = 0;
        st->first_take = true;
        rebuild_stream(w, sc, r);
        seek_begin(w, sc, r, RECORDING_LEAD_MS);
        notice_post(w, sc, "Recording layer 1: perform now; tap Record again to stop");
    } else if (r->mode == RECORD_PLAYING && st->pass_running && !r->exporting) {
        st->take_pending = true; /* over the layers as they play, from the next frame */
        notice_post(w, sc, "Recording layer %u over the others", r->rec.layer_count + 1);
    } else {
        seek_begin(w, sc, r, clamp_target(r));
        notice_post(w, sc, "Recording layer %u over the others", r->rec.layer_count + 1);
    }
}

static void play_start(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    if (r->rec.layer_count == 0) {
        notice_post(w, sc, "Nothing recorded yet: tap Record and perform");
        return;
    }
    seek_begin(w, sc, r, clamp_target(r));
}

static void export_start(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    if (r->taking)
        take_stop(w, sc, r);
    if (r->rec.layer_count == 0) {
        notice_post(w, sc, "Nothing to export yet: record something first");
        return;
    }
    if (r->export_busy) {
        notice_post(w, sc, "An export is still being written");
        return;
    }
    if (record__store_complete(r) && r->mode != RECORD_PLAYING && r->mode != RECORD_SEEKING) {
        record__export_submit(w, sc, r);
        return;
    }
    /* Re-simulate the whole recording without drawing, collecting its frames. */
    record__go_idle(w, sc, r);
    r->exporting = true;
    seek_begin(w, sc, r, recording_end_ms(&r->rec));
    notice_post(w, sc, "Exporting: playing the recording through ...");
}

static void handle_request(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, const request_t *q)
{
    bool toggle = q->value_kind == REPLAY_VALUE_NONE, on = q->value_kind == REPLAY_VALUE_ON;
    switch (q->what) {
    case UI_CONTROL_RECORD:
        if (r->taking && (toggle || !on))
            take_stop(w, sc, r);
        else if (!r->taking && (toggle || on))
            record_start(w, sc, r);
        break;
    case UI_CONTROL_PLAY: {
        bool playing = r->mode == RECORD_PLAYING || r->mode == RECORD_SEEKING;
        if (r->taking && (toggle || !on)) {
            take_stop(w, sc, r);
        } else if (playing && (toggle || !on)) {
            record__pause_at(w, sc, r);
        } else if (!playing && (toggle || on)) {
            play_start(w, sc, r);
        }
        break;
    }
    case UI_CONTROL_EXPORT:
        export_start(w, sc, r);
        break;
    default:
        break;
    }
}

/* ---- layers and loads ----------------------------------------------------------------------- */

/* Removes layer `index` (0-based; -1: the newest) and saves the recording;
 * the model goes back to the recording's start. MT_ERR_BUSY while
 * recording, MT_ERR_RANGE for no such layer (both also shown). */
int record__layer_remove(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, int index, mt_diag_t *d)
{
    if (r->taking) {
        mt_diag_set(d, MT_ERR_BUSY, "recording: tap Record to stop before removing a layer");
        notice_post(w, sc, "%s", d->msg);
        return MT_ERR_BUSY;
    }
    uint32_t n = r->rec.layer_count;
    uint32_t i = index < 0 ? n - 1 : (uint32_t)index;
    if (n == 0 || i >= n) {
        if (n)
            mt_diag_set(d, MT_ERR_RANGE, "there is no layer %d (the recording has %u)", index + 1, n);
        else
            mt_diag_set(d, MT_ERR_RANGE, "there is no layer to remove");
        notice_post(w, sc, "%s", d->msg);
        return MT_ERR_RANGE;
    }
    record__go_idle(w, sc, r);
    recording_remove_layer(&r->rec, i, d);
    record__store_drop(r->st);
    rebuild_stream(w, sc, r);
    /* The model goes back to the start; Play shows what is left. */
    record__apply_preamble(w, sc, r);
    r->playhead_ms = RECORDING_LEAD_MS;
    if (r->rec.layer_count) {
        record__save(w, sc, r);
        notice_post(w, sc, "Layer %u removed; %u left (saved). Tap Play to see them", i + 1, r->rec.layer_count);
    } else {
        notice_post(w, sc, "Layer %u removed: the recording is empty", i + 1);
        r->path[0] = 0;
    }
    return 0;
}

/* Loads the recording at `path` (a saved recording or any replay script) in
 * place of the current one, without saving it anywhere. Returns 0 or the
 * reader's error (line number in `d`). */
static int load(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, const char *path, mt_diag_t *d)
{
    recording_t rec;
    int err = recording_read(path, &rec, d);
    if (err)
        return err;
    record__go_idle(w, sc, r);
    recording_free(&r->rec);
    r->rec = rec;
    r->taking = false;
    r->st->first_take = false;
    recording_layer_free(&r->st->take);
    record__store_drop(r->st);
    rebuild_stream(w, sc, r);
    r->playhead_ms = RECORDING_LEAD_MS;
    r->path[0] = 0; /* not saved: it is someone else's file */
    return 0;
}

/* ---- the requests of the frame ------------------------------------------------------------------ */

/* A setting changed by a control or a command: while the recording plays
 * (not recording) the playback stops first (the model is the user's
 * again); a take that is still getting ready is cancelled. */
static void control_used(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (r->taking) {
        /* While the first take settles its settings are still being chosen
         * (they are captured when it starts); a later take restored them
         * already, so a change now would not be in the recording. */
        if (st->take_open || (st->first_take && r->mode == RECORD_SEEKING))
            return;
        r->taking = false;
        st->take_pending = st->first_take = false;
        notice_post(w, sc, "Recording cancelled: a control was used while it was getting ready");
    }
    if (r->mode != RECORD_IDLE)
        record__go_idle(w, sc, r);
}

/* A setting that goes into the take (once it is open), stamped with the
 * clock of this frame. */
static void note(record_resource_t *r, const control_request_t *rq)
{
    record_state_t *st = r->st;
    int what = rq->what;
    if (!r->taking || what == UI_CONTROL_NEXT || st->pending_count == PENDING_MAX)
        return;
    st->pending_dedupe[st->pending_count] = rq->source == CONTROL_SOURCE_TOUCH && rq->value_kind != REPLAY_VALUE_NONE;
    st->pending[st->pending_count++] = (replay_cmd_t){.kind = REPLAY_UI, .name = control_name(what),
                                                      .value_kind = rq->value_kind, .value = rq->value};
}

/* The requests queued since the last frame (taps of the last frame, keys,
 * script lines, the kiosk's), in the order they came: Record / Play /
 * Export for later in this frame, layer-remove and load-play now, the rest
 * (settings) for the take. The recording's own requests (PLAYBACK) are
 * not the user's. */
static void take_requests(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    control_queue_t *q = world_resource(w, sc->controls);
    record_state_t *st = r->st;
    for (uint32_t i = 0; q && i < q->count; i++) {
        control_request_t *rq = &q->pending[i];
        if (rq->source == CONTROL_SOURCE_PLAYBACK || rq->taken)
            continue;
        mt_diag_t d = {{0}};
        switch (rq->what) {
        case UI_CONTROL_RECORD:
        case UI_CONTROL_PLAY:
        case UI_CONTROL_EXPORT:
            rq->taken = true;
            record__request(st, rq->what, rq->value_kind);
            break;
        case CONTROL_LAYER_REMOVE: {
            rq->taken = true;
            st->insert_at = (int)i; /* its preamble comes next in the queue's order */
            int err = record__layer_remove(w, sc, r, rq->value_kind == REPLAY_VALUE_NUMBER ? (int)rq->value - 1 : -1,
                                           &d);
            i = (uint32_t)st->insert_at;
            st->insert_at = -1;
            if (err)
                control_answer(rq, err, "%s", d.msg);
            break;
        }
        case CONTROL_LOAD_PLAY: {
            rq->taken = true;
            int err = load(w, sc, r, control_path(q, rq), &d);
            if (err)
                control_answer(rq, err, "%s", d.msg);
            else
                record__request(st, UI_CONTROL_PLAY, REPLAY_VALUE_ON);
            break;
        }
        default: {
            /* As the controls system will judge it: without a model nothing
             * happens; a control that cannot act still was the user's. */
            int err = control_available(w, sc, rq, &d);
            if (err == MT_ERR_INVALID)
                break;
            control_used(w, sc, r);
            if (!err)
                note(r, rq);
            break;
        }
        }
    }
}

/* The settings of this frame into the open take. A slider drag repeats its
 * value: only changes are kept (set, not toggle). */
static void take_settings(record_resource_t *r)
{
    record_state_t *st = r->st;
    for (uint32_t i = 0; i < st->pending_count; i++) {
        replay_cmd_t *c = &st->pending[i];
        c->time_ms = r->clock_ms;
        if (!r->taking || !st->take_open)
            continue;
        bool repeat = false;
        for (size_t j = st->take.count; st->pending_dedupe[i] && j-- > 0;) {
            const replay_cmd_t *o = &st->take.cmds[j];
            if (o->kind != REPLAY_UI || o->name != c->name)
                continue;
            repeat = o->value_kind == c->value_kind && o->value == c->value;
            break;
        }
        if (!repeat && recording_layer_append(&st->take, c, NULL))
            MT_WARN("record", "ui %s is not recorded", c->name);
    }
    st->pending_count = 0;
}

/* A new model (Next model) or none: the recording belonged to the old one. */
static void check_model(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    ecs_entity_t now = world_find_model(w, sc, &e, &mc, &tf) ? e : ECS_ENTITY_NULL;
    if (now.id == st->model.id)
        return;
    bool had = st->model.id != 0 && (r->rec.layer_count > 0 || r->taking);
    st->model = now;
    r->taking = st->take_open = st->take_pending = st->first_take = false;
    recording_layer_free(&st->take);
    r->mode = RECORD_IDLE;
    st->pass_running = st->settling = false;
    st->frozen = false;
    recording_free(&r->rec);
    rebuild_stream(w, sc, r);
    record__store_drop(st);
    memset(st->owner, 0, sizeof st->owner);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        st->live_kind[s] = LIVE_NONE;
        st->inj_phys[s] = -1;
    }
    if (had)
        notice_post(w, sc, "The recording belonged to the previous model%s%s", r->path[0] ? "; it is saved in " : "",
                  r->path);
    r->path[0] = 0;
}

/* ---- the systems ------------------------------------------------------------------------------- */

/* Input (phase INPUT, after the job results and the kiosk, before the
 * controls and touch systems): the requests, the pass clock, the live
 * events and the recording's. */
static void record_input_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    record_resource_t *r = record__res(w, sc);
    input_queue_t *in = world_resource(w, sc->input);
    if (!r || !in)
        return;
    record_state_t *st = r->st;
    st->sim_frames++;
    st->sim_now = r->step > 0.0 ? (double)st->sim_frames * r->step : st->sim_now + dt;
    take_requests(w, sc, r);
    check_model(w, sc, r);
    record__timeline_layout(w, sc, r);
    /* The queue is rebuilt: the cancels of injected fingers first (a live
     * finger may take their slot in this frame), then the live events, then
     * the recording's (a take saw its own fingers first). */
    uint32_t n_live = in->count;
    memcpy(st->live_in, in->events, sizeof in->events[0] * n_live);
    in->count = 0;
    /* The pass clock. */
    if (st->pass_running) {
        if (st->pass_first) {
            st->pass_first = false;
            st->pass_frames = 0;
            r->clock_ms = RECORDING_LEAD_MS;
        } else {
            st->pass_frames++;
            r->clock_ms = r->step > 0.0 ? RECORDING_LEAD_MS + 1000.0 * ((double)st->pass_frames * r->step)
                                        : r->clock_ms + 1000.0 * dt;
        }
        if (r->mode != RECORD_SEEKING)
            r->playhead_ms = r->clock_ms;
        if (st->take_pending) {
            st->take_pending = false;
            recording_layer_free(&st->take);
            recording_layer_init(&st->take, r->clock_ms);
            r->take_start_ms = r->clock_ms;
            st->take_open = true;
            st->take_down = 0;
            st->autosave_next = r->clock_ms + AUTOSAVE_MS;
        }
    }
    take_settings(r);
    /* Record / Play / Export, in the order they came. */
    for (uint32_t i = 0; i < st->request_count; i++) {
        request_t q = st->requests[i];
        handle_request(w, sc, r, &q);
    }
    st->request_count = 0;
    if (st->cancel_injected)
        record__cancel_injected(w, sc, st);
    record__live_events(w, sc, r, in, st->live_in, n_live);
    if (st->pass_running)
        record__inject(w, sc, r, in);
}

static bool jobs_idle(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e)
{
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    const parts_t *p = world_get(w, e, sc->parts);
    const deform_t *df = world_get(w, e, sc->deform);
    if (p && p->pending)
        return false;
    if (df && df->bind_pending)
        return false;
    /* The count cannot tell the world's jobs from our autosave and export:
     * a pass waits for those too. */
    return !jr || !jr->jobs || jobs_outstanding(jr->jobs) == 0;
}

/* Frame (phase ANIMATION, after the solve and the volume correction). */
static void record_frame_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    record_resource_t *r = record__res(w, sc);
    if (!r)
        return;
    record_state_t *st = r->st;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!world_find_model(w, sc, &e, &mc, &tf))
        return;
    double step_ms = 1000.0 * record_seek_dt(r);
    if (r->mode == RECORD_SEEKING && st->settling) {
        if (jobs_idle(w, sc, e)) {
            st->settling = false;
            if (st->first_take)
                record__capture_preamble(w, sc, r);
            st->pass_running = st->pass_first = true;
            st->next = 0;
            st->remap_count = 0;
            for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
                st->inj_phys[s] = -1;
            record__store_begin(st, mc);
            if (r->target_ms <= RECORDING_LEAD_MS + EPS_MS) {
                r->mode = RECORD_PLAYING;
                st->take_pending = r->taking;
            }
        }
        return;
    }
    if (!st->pass_running)
        goto show;
    /* Seek frames have the fixed step; so do all frames headless. */
    record__store_push(st, mc, tf, r->clock_ms, r->mode == RECORD_SEEKING || r->step > 0.0);
    double end = recording_end_ms(&r->rec);
    bool at_end = st->next >= st->stream.count && r->clock_ms >= end - EPS_MS;
    if (at_end && !r->taking && (r->exporting || r->mode == RECORD_PLAYING)) {
        /* The end: the model stays as the recording leaves it. */
        st->pass_running = false;
        r->mode = RECORD_IDLE;
        r->playhead_ms = end;
        if (r->exporting)
            record__export_submit(w, sc, r);
    } else if (r->mode == RECORD_SEEKING && !r->exporting && r->clock_ms + step_ms >= r->target_ms - EPS_MS) {
        r->mode = RECORD_PLAYING; /* the next frame is drawn */
        st->take_pending = r->taking;
    }
    if (r->taking && st->take_open && r->clock_ms >= st->autosave_next) {
        st->autosave_next = r->clock_ms + AUTOSAVE_MS;
        record__autosave(w, sc, r);
    }
show:
    r->frames = st->store ? anim_store_frame_count(st->store) : 0;
    record__show_frozen(w, sc, st, mc, tf);
}


static void release_record(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    record_resource_t *r = value;
    record_state_t *st = r->st;
    if (!st)
        return;
    recording_free(&r->rec);
    recording_layer_free(&st->take);
    recording_stream_free(&st->stream);
    anim_store_destroy(&st->store);
    free(st->store_t);
    free(st->frozen_pos);
    free(st);
    r->st = NULL;
}

int record_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(record_resource_t), &sc->record)) ||
        (err = world_on_remove(w, sc, sc->record, release_record)))
        return mt_diag_set(d, err, "cannot register the record resource: %s", ecs_last_error_msg(w));
    record_resource_t *r = ecs_singleton_add(w, sc->record);
    if (!r || !(r->st = calloc(1, sizeof *r->st)))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the record resource");
    recording_init(&r->rec);
    r->playhead_ms = r->clock_ms = RECORDING_LEAD_MS;
    r->st->insert_at = -1;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        r->st->inj_phys[s] = -1;
        r->st->live_phys[s] = -1;
    }
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "record_input", .phase = ECS_PHASE_INPUT,
                                                           .fn = record_input_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "record_frame", .phase = ECS_PHASE_ANIMATION,
                                                           .fn = record_frame_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the record systems: %s", ecs_last_error_msg(w));
    return 0;
}
