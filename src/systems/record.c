/* Record system: Record / Play / Export (DESIGN §6): takes into layers, playback by re-simulation, seeking,
 * the timeline's fingers, saving, autosave and the .glb export. */
#include "systems/components.h"

#include "anim/anim.h"
#include "core/atomic_file.h"
#include "core/log.h"
#include "ecs/jobs.h"
#include "input/replay.h"
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* How it works (see record_resource_t in components.h):
 *
 * The pass. Playing, recording over the layers and seeking are one thing: a
 * pass re-simulates the recording from its start. It begins by putting the
 * app in the recording's start state (the preamble: `ui reset` and the
 * settings), waits until the job thread is idle (the parts are prepared and
 * prebound, as they were when the first take began; in a freshly started
 * headless replay of the saved file the lead-in gives the same), and then
 * runs its frames: frame j of the pass has the clock RECORDING_LEAD_MS +
 * j × step (headless; the window sums its dt) and gets the stream's
 * commands up to that time: touches go into the touch queue (after the live
 * ones, as in the take), `ui` commands are applied before the frame's
 * touches, as a replay applies them. Frames before the target of a seek run
 * without drawing (record_seeking: the app runs them back to back).
 *
 * Slots. The touch system keys fingers by slot. Live fingers and injected
 * ones share the 16 slots: each keeps its own slot when it is free at its
 * down, else takes the lowest free one (as recording_merge does). A take
 * records its live fingers with the slots the touch system saw; an older
 * layer's finger that had to move during the take is rewritten to the slot
 * it had, so that the merged recording gives the touch system exactly the
 * events of the take.
 *
 * Times. Every queued event is stamped with the frame's simulated time
 * (frames × step headless), so that a tap or a double tap is judged on the
 * same durations live, in playback and in the saved script's replay.
 *
 * What is exact. Headless, a playback gives bit-identical positions and
 * model matrices to the take, and the saved script replayed with --replay
 * gives the same again. In the window the frame times differ from the take's,
 * so playback is as close as the frame rate allows. */

#define EPS_MS 1e-6
#define SEEK_DT (1.0 / 60.0)
#define AUTOSAVE_MS 1000.0
#define PENDING_MAX 64u
#define REMAP_MAX 256u
#define REQUEST_MAX 8u
#define AUTOSAVE_NAME "autosave.replay"

enum { OWN_FREE, OWN_LIVE, OWN_INJECTED };
enum { LIVE_NONE, LIVE_MODEL, LIVE_CONTROL, LIVE_TIMELINE, LIVE_DROPPED };
enum { REQ_RECORD, REQ_PLAY, REQ_EXPORT };

typedef struct request {
    int what;
    int value_kind; /* REPLAY_VALUE_NONE (toggle), _ON, _OFF */
} request_t;

typedef struct remap {
    uint32_t layer, index, slot; /* the finger whose down is cmds[index] of `layer` moved to `slot` */
} remap_t;

struct record_state {
    ecs_entity_t model;
    recording_stream_t stream;
    size_t next;                /* next stream command to inject */
    recording_layer_t take;
    bool take_open;             /* the take records this frame's live events */
    bool take_pending;          /* it starts at the next pass frame */
    bool first_take;            /* the preamble is captured when the settle ends */
    bool settling;
    bool pass_running;          /* the clock runs and the stream is injected */
    bool pass_first;            /* the next frame is the pass's first */
    uint64_t pass_frames;
    bool in_frame, injecting;
    double seek_dt;             /* the dt the app gives seek frames */

    /* Slots (index: live slot / stream slot / physical slot). */
    int8_t live_phys[INPUT_MAX_SLOTS];
    uint8_t live_kind[INPUT_MAX_SLOTS];
    int8_t live_part[INPUT_MAX_SLOTS]; /* timeline part at the down */
    float live_x[INPUT_MAX_SLOTS], live_y[INPUT_MAX_SLOTS]; /* last position */
    int8_t inj_phys[INPUT_MAX_SLOTS];  /* -1 up, -2 dropped */
    uint8_t owner[INPUT_MAX_SLOTS];
    uint32_t take_down;                /* physical slots pressed in the take */
    remap_t remaps[REMAP_MAX];         /* injected fingers moved to another slot in this pass */
    uint32_t remap_count;
    bool cancel_injected;

    input_event_t live_in[TOUCH_QUEUE_MAX]; /* this frame's live events, being sorted */
    replay_cmd_t pending[PENDING_MAX]; /* ui commands noted between frames */
    uint32_t pending_count;
    request_t requests[REQUEST_MAX];
    uint32_t request_count;

    uint64_t sim_frames;
    double sim_now;                    /* s, the stamp of this frame's events */

    /* The frozen picture (PAUSED). */
    bool frozen, frozen_uploaded;
    float *frozen_pos;                 /* nv×3 */
    float frozen_model[16];
    uint32_t nv;

    /* The frames of the current pass (from its start), for scrubbing and Export. */
    anim_store_t *store;
    double *store_t;
    uint32_t store_cap;
    bool store_ok;                     /* every frame of the pass is in it */
    bool store_uniform;                /* every frame had the fixed step */
    uint32_t store_gen;

    double autosave_next;
    bool autosave_busy;
    bool notified_no_dir;
};

static record_resource_t *res_of(ecs_world_t *w, const scene_components_t *sc)
{
    record_resource_t *r = sc->record.id ? ecs_singleton_get(w, sc->record) : NULL;
    return r && r->st ? r : NULL;
}


static const char *ui_name(const char *name)
{
    for (size_t i = 0; replay_ui_names[i]; i++)
        if (!strcmp(replay_ui_names[i], name))
            return replay_ui_names[i];
    return NULL;
}

static double seconds(double ms) { return (ms - RECORDING_LEAD_MS) / 1000.0; }

/* ---- the stored frames ------------------------------------------------------- */

static void store_drop(record_state_t *st)
{
    anim_store_destroy(&st->store);
    st->store_ok = false;
    st->store_gen++;
}

static void store_begin(record_state_t *st, const mesh_component_t *mc)
{
    store_drop(st);
    if (anim_store_create(mc->rest.positions, mc->rest.vertex_count, &st->store, NULL) == 0) {
        st->store_ok = true;
        st->store_uniform = true;
    }
}

static void store_push(record_state_t *st, const mesh_component_t *mc, const transform_t *tf, double clock,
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

static bool store_complete(const record_resource_t *r)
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

static void freeze_current(ecs_world_t *w, const scene_components_t *sc, record_state_t *st)
{
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!scene_find_model(w, sc, &e, &mc, &tf) || !frozen_buffer(st, mc->rest.vertex_count))
        return;
    memcpy(st->frozen_pos, mc->current, sizeof(float) * 3 * mc->rest.vertex_count);
    memcpy(st->frozen_model, tf->model.m, sizeof st->frozen_model);
    st->frozen = true;
    st->frozen_uploaded = false;
}

/* Shows the stored frame at `clock` (if any is stored). */
static void freeze_stored(ecs_world_t *w, const scene_components_t *sc, record_state_t *st, double clock)
{
    int64_t f = store_frame_at(st, clock);
    if (f < 0 || !frozen_buffer(st, anim_store_vertex_count(st->store)))
        return;
    anim_store_positions(st->store, (uint32_t)f, st->frozen_pos);
    memcpy(st->frozen_model, anim_store_model(st->store, (uint32_t)f), sizeof st->frozen_model);
    st->frozen = true;
    st->frozen_uploaded = false;
    (void)w;
    (void)sc;
}

/* Back to the simulation's own picture. */
static void unfreeze(ecs_world_t *w, const scene_components_t *sc, record_state_t *st)
{
    if (!st->frozen)
        return;
    st->frozen = false;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (scene_find_model(w, sc, &e, &mc, &tf)) {
        transform_compose(tf, mc->bmin, mc->bmax);
        mc->positions_dirty = true;
    }
}

/* ---- notices and files ----------------------------------------------------------- */

static void notice_fail(ecs_world_t *w, const scene_components_t *sc, const char *what, const mt_diag_t *d)
{
    MT_WARN("record", "%s: %s", what, d->msg);
    ui_notice(w, sc, "%s: %s", what, d->msg);
}

/* A new file name in the recordings folder: recording-YYYYMMDD-HHMMSS[-N].replay. */
static int new_path(record_resource_t *r, mt_diag_t *d)
{
    if (!r->dir[0])
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "no recordings folder");
    int err = mt_make_dirs(r->dir, 0777, d);
    if (err)
        return err;
    time_t now = time(NULL);
    struct tm tm;
    localtime_r(&now, &tm);
    char stamp[32];
    strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
    for (int n = 1; n < 1000; n++) {
        char suffix[16] = "";
        if (n > 1)
            snprintf(suffix, sizeof suffix, "-%d", n);
        int len = snprintf(r->path, sizeof r->path, "%s/recording-%s%s.replay", r->dir, stamp, suffix);
        if (len < 0 || (size_t)len >= sizeof r->path)
            return mt_diag_set(d, MT_ERR_RANGE, "the recordings folder path is too long");
        FILE *f = fopen(r->path, "r");
        if (!f)
            return 0;
        fclose(f);
    }
    r->path[0] = 0;
    return mt_diag_set(d, MT_ERR_IO, "%s: cannot find a free recording name", r->dir);
}

static void save(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    mt_diag_t d = {{0}};
    if (!r->path[0] && new_path(r, &d)) {
        if (!r->st->notified_no_dir)
            notice_fail(w, sc, "the recording is not saved", &d);
        r->st->notified_no_dir = true;
        return;
    }
    if (recording_write(r->path, &r->rec, &d)) {
        notice_fail(w, sc, "cannot save the recording", &d);
        return;
    }
    MT_INFO("record", "saved %u layer(s) to %s", r->rec.layer_count, r->path);
}

/* A deep copy of the recording with the take in progress as its newest layer
 * (closed at `clock`), for the autosave job. */
static int snapshot(const record_resource_t *r, double clock, recording_t *out)
{
    recording_init(out);
    memcpy(out->preamble, r->rec.preamble, sizeof out->preamble);
    out->preamble_count = r->rec.preamble_count;
    uint32_t n = r->rec.layer_count;
    for (uint32_t i = 0; i <= n && i < RECORDING_MAX_LAYERS; i++) {
        const recording_layer_t *src = i < n ? &r->rec.layers[i] : &r->st->take;
        recording_layer_t *dst = &out->layers[out->layer_count++];
        *dst = *src;
        dst->cap = src->count;
        dst->cmds = malloc(sizeof *dst->cmds * (src->count ? src->count : 1));
        if (!dst->cmds) {
            dst->count = 0;
            recording_free(out);
            return MT_ERR_NOMEM;
        }
        if (src->count)
            memcpy(dst->cmds, src->cmds, sizeof *dst->cmds * src->count);
        if (i == n && recording_layer_close(dst, clock, NULL)) {
            recording_free(out);
            return MT_ERR_NOMEM;
        }
    }
    return 0;
}

typedef struct autosave_job {
    ecs_world_t *w;
    const scene_components_t *sc;
    recording_t rec;
    char path[4200];
    mt_diag_t d;
} autosave_job_t;

static int autosave_run(void *user)
{
    autosave_job_t *job = user;
    return recording_write(job->path, &job->rec, &job->d);
}

static void autosave_done(void *user, int status)
{
    autosave_job_t *job = user;
    record_resource_t *r = res_of(job->w, job->sc);
    if (r) {
        r->st->autosave_busy = false;
        if (status && status != JOBS_CANCELLED)
            MT_WARN("record", "autosave failed: %s", job->d.msg);
    }
    recording_free(&job->rec);
    free(job);
}

static void autosave(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (!r->dir[0] || st->autosave_busy || mt_make_dirs(r->dir, 0777, NULL))
        return;
    autosave_job_t *job = calloc(1, sizeof *job);
    if (!job)
        return;
    *job = (autosave_job_t){.w = w, .sc = sc};
    snprintf(job->path, sizeof job->path, "%s/%s", r->dir, AUTOSAVE_NAME);
    if (snapshot(r, r->clock_ms, &job->rec)) {
        free(job);
        return;
    }
    jobs_resource_t *jr = ecs_singleton_get(w, sc->jobs);
    if (jr && jr->jobs && jobs_submit(jr->jobs, autosave_run, autosave_done, job, NULL) == 0) {
        st->autosave_busy = true;
        return;
    }
    autosave_done(job, autosave_run(job)); /* no job thread: write it here */
}

/* ---- export ------------------------------------------------------------------------ */

typedef struct export_job {
    ecs_world_t *w;
    const scene_components_t *sc;
    anim_store_t *store;
    double *times;
    uint32_t gen;
    const float *rest;
    const uint32_t *faces;
    uint32_t nv, nf;
    double fps;
    char path[4096];
    anim_export_stats_t stats;
    mt_diag_t d;
} export_job_t;

static int export_run(void *user)
{
    export_job_t *job = user;
    anim_export_desc_t desc = {.rest = job->rest, .vertex_count = job->nv, .faces = job->faces,
                               .face_count = job->nf, .frames = job->store, .tolerance = ANIM_TOLERANCE_DEFAULT,
                               .fps = job->fps, .name = "model"};
    return anim_export_glb(job->path, &desc, &job->stats, &job->d);
}

static void export_done(void *user, int status)
{
    export_job_t *job = user;
    record_resource_t *r = res_of(job->w, job->sc);
    if (r) {
        r->export_busy = false;
        if (status == 0) {
            snprintf(r->export_path, sizeof r->export_path, "%s", job->path);
            r->export_targets = job->stats.targets;
            ui_notice(job->w, job->sc, "Exported %u frames (%u morph targets) to %s", job->stats.frames,
                      job->stats.targets, job->path);
        } else {
            mt_diag_t d = job->d;
            if (status == JOBS_CANCELLED)
                mt_diag_set(&d, status, "cancelled");
            notice_fail(job->w, job->sc, "export failed", &d);
        }
        /* The frames come back unless a new pass has begun meanwhile. */
        if (!r->st->store && r->st->store_gen == job->gen) {
            r->st->store = job->store;
            r->st->store_t = job->times;
            job->store = NULL;
            job->times = NULL;
        }
    }
    anim_store_destroy(&job->store);
    free(job->times);
    free(job);
}

static void export_submit(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    mt_diag_t d = {{0}};
    r->exporting = false;
    if (!store_complete(r) || !scene_find_model(w, sc, &e, &mc, &tf)) {
        ui_notice(w, sc, "export failed: the frames of the recording are not complete");
        return;
    }
    if (!r->path[0] && new_path(r, &d)) {
        notice_fail(w, sc, "cannot export", &d);
        return;
    }
    export_job_t *job = calloc(1, sizeof *job);
    if (!job)
        return;
    *job = (export_job_t){.w = w, .sc = sc, .store = st->store, .times = st->store_t, .gen = st->store_gen,
                          .rest = mc->rest.positions, .faces = mc->rest.faces, .nv = mc->rest.vertex_count,
                          .nf = mc->rest.face_count, .fps = 1.0 / (r->step > 0.0 ? r->step : SEEK_DT)};
    size_t n = strlen(r->path);
    const char *ext = ".replay";
    size_t el = strlen(ext);
    if (n > el && !strcmp(r->path + n - el, ext))
        n -= el;
    if (n + 5 > sizeof job->path) {
        free(job);
        ui_notice(w, sc, "cannot export: the recording's path is too long");
        return;
    }
    memcpy(job->path, r->path, n);
    memcpy(job->path + n, ".glb", 5);
    st->store = NULL;
    st->store_t = NULL;
    st->store_cap = 0;
    r->export_busy = true;
    ui_notice(w, sc, "Exporting %u frames to %s ...", anim_store_frame_count(job->store), job->path);
    jobs_resource_t *jr = ecs_singleton_get(w, sc->jobs);
    if (jr && jr->jobs && jobs_submit(jr->jobs, export_run, export_done, job, NULL) == 0)
        return;
    export_done(job, export_run(job)); /* no job thread: here */
}

/* ---- the pass ----------------------------------------------------------------------- */

static void apply_cmd(ecs_world_t *w, const scene_components_t *sc, record_state_t *st, const replay_cmd_t *c)
{
    mt_diag_t d = {{0}};
    st->injecting = true;
    if (ui_command(w, sc, c->name, (int)c->value_kind, c->value, &d))
        MT_WARN("record", "recorded ui %s: %s", c->name, d.msg);
    st->injecting = false;
}

static void apply_preamble(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    for (uint32_t i = 0; i < r->rec.preamble_count; i++)
        if (r->rec.preamble[i].kind == REPLAY_UI)
            apply_cmd(w, sc, r->st, &r->rec.preamble[i]);
}

/* The settings a fresh app needs to be where the first take begins. */
static void capture_preamble(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    recording_t *rec = &r->rec;
    rec->preamble_count = 0;
    const render_resource_t *rr = ecs_singleton_get(w, sc->render);
    const touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!tr || !scene_find_model(w, sc, &e, &mc, &tf))
        return;
    uint32_t vw = rr ? rr->width : 0, vh = rr ? rr->height : 0;
    if (rr && rr->renderer)
        render_size(rr->renderer, &vw, &vh);
    if (vw && vh)
        recording_preamble_add(rec, &(replay_cmd_t){.kind = REPLAY_SIZE, .width = vw, .height = vh}, NULL);
    const parts_t *p = ecs_get(w, e, sc->parts);
    const deform_t *df = ecs_get(w, e, sc->deform);
#define ON_OFF(b) ((b) ? REPLAY_VALUE_ON : REPLAY_VALUE_OFF)
    struct {
        const char *name;
        replay_value_kind_t kind;
        double value;
    } set[] = {
        {"reset", REPLAY_VALUE_NONE, 0},
        {"widget-follow", ON_OFF(tr->widget.follows), 0},
        {"animation", ON_OFF(tr->animation), 0},
        {"volume", ON_OFF(df && df->volume_on), 0},
        {"pin", ON_OFF(tr->pin), 0},
        {"parts", REPLAY_VALUE_NUMBER, p ? p->k : PARTITION_K_DEFAULT},
        {"parts", ON_OFF(p && p->show), 0},
    };
#undef ON_OFF
    for (size_t i = 0; i < sizeof set / sizeof set[0]; i++)
        recording_preamble_add(rec, &(replay_cmd_t){.kind = REPLAY_UI, .name = ui_name(set[i].name),
                                                    .value_kind = set[i].kind, .value = set[i].value},
                               NULL);
}

static void push_event(touch_resource_t *tr, input_event_type_t type, uint32_t slot, float x, float y, double t)
{
    if (tr->count >= TOUCH_QUEUE_MAX) {
        MT_WARN("record", "more than %u touch events in one frame: one dropped", TOUCH_QUEUE_MAX);
        return;
    }
    tr->queue[tr->count++] = (input_event_t){.type = type, .slot = slot, .x = x, .y = y, .time = t};
}

/* Lifts every injected finger (CANCEL: the touch system drops it without acting). */
static void cancel_injected(ecs_world_t *w, const scene_components_t *sc, record_state_t *st)
{
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        if (st->owner[s] == OWN_INJECTED) {
            if (tr)
                push_event(tr, INPUT_CANCEL, s, 0.0f, 0.0f, st->sim_now);
            st->owner[s] = OWN_FREE;
        }
        st->inj_phys[s] = -1;
    }
    st->cancel_injected = false;
}

static void rebuild_stream(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    recording_stream_free(&st->stream);
    mt_diag_t d = {{0}};
    if (recording_merge(&r->rec, UINT32_MAX, &st->stream, &d))
        notice_fail(w, sc, "cannot prepare the recording", &d);
    st->next = 0;
}

/* Back to live: the pass (if any) ends where it is. */
static void go_idle(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (st->pass_running || r->mode != RECORD_IDLE)
        st->cancel_injected = true;
    st->pass_running = st->settling = st->take_pending = false;
    if (r->mode == RECORD_PLAYING)
        r->playhead_ms = r->clock_ms;
    r->mode = RECORD_IDLE;
    r->exporting = false;
    unfreeze(w, sc, st);
}

/* Starts a pass: the start state now, the settle, then frames up to `target`. */
static void seek_begin(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, double target)
{
    record_state_t *st = r->st;
    cancel_injected(w, sc, st);
    unfreeze(w, sc, st);
    if (st->first_take)
        touch_reset(w, sc);
    else
        apply_preamble(w, sc, r);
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
        go_idle(w, sc, r);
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
        notice_fail(w, sc, "the take is lost", &d);
        recording_layer_free(take);
    } else {
        uint32_t n = r->rec.layer_count;
        double len = seconds(r->rec.layers[n - 1].end_ms) - seconds(r->rec.layers[n - 1].start_ms);
        save(w, sc, r);
        if (r->path[0])
            ui_notice(w, sc, "Layer %u recorded (%.1f s), saved to %s", n, len, r->path);
        else
            ui_notice(w, sc, "Layer %u recorded (%.1f s)", n, len);
    }
    st->first_take = false;
    rebuild_stream(w, sc, r);
    go_idle(w, sc, r);
}

static double clamp_target(const record_resource_t *r)
{
    double end = recording_end_ms(&r->rec);
    double t = r->playhead_ms;
    return t > RECORDING_LEAD_MS + EPS_MS && t < end - EPS_MS ? t : RECORDING_LEAD_MS;
}

static void pause_at(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (r->mode == RECORD_PLAYING) {
        freeze_current(w, sc, st);
        r->playhead_ms = r->clock_ms;
    } else if (r->mode == RECORD_SEEKING) { /* the picture of the target, if it was stored */
        freeze_current(w, sc, st);
        freeze_stored(w, sc, st, r->playhead_ms);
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
        ui_notice(w, sc, "A recording holds %u layers: remove one before recording another", RECORDING_MAX_LAYERS);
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
        ui_notice(w, sc, "Recording layer 1: perform now; tap Record again to stop");
    } else if (r->mode == RECORD_PLAYING && st->pass_running && !r->exporting) {
        st->take_pending = true; /* over the layers as they play, from the next frame */
        ui_notice(w, sc, "Recording layer %u over the others", r->rec.layer_count + 1);
    } else {
        seek_begin(w, sc, r, clamp_target(r));
        ui_notice(w, sc, "Recording layer %u over the others", r->rec.layer_count + 1);
    }
}

static void play_start(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    if (r->rec.layer_count == 0) {
        ui_notice(w, sc, "Nothing recorded yet: tap Record and perform");
        return;
    }
    seek_begin(w, sc, r, clamp_target(r));
}

static void export_start(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    if (r->taking)
        take_stop(w, sc, r);
    if (r->rec.layer_count == 0) {
        ui_notice(w, sc, "Nothing to export yet: record something first");
        return;
    }
    if (r->export_busy) {
        ui_notice(w, sc, "An export is still being written");
        return;
    }
    if (store_complete(r) && r->mode != RECORD_PLAYING && r->mode != RECORD_SEEKING) {
        export_submit(w, sc, r);
        return;
    }
    /* Re-simulate the whole recording without drawing, collecting its frames. */
    go_idle(w, sc, r);
    r->exporting = true;
    seek_begin(w, sc, r, recording_end_ms(&r->rec));
    ui_notice(w, sc, "Exporting: playing the recording through ...");
}

static void handle_request(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, const request_t *q)
{
    bool toggle = q->value_kind == REPLAY_VALUE_NONE, on = q->value_kind == REPLAY_VALUE_ON;
    switch (q->what) {
    case REQ_RECORD:
        if (r->taking && (toggle || !on))
            take_stop(w, sc, r);
        else if (!r->taking && (toggle || on))
            record_start(w, sc, r);
        break;
    case REQ_PLAY: {
        bool playing = r->mode == RECORD_PLAYING || r->mode == RECORD_SEEKING;
        if (r->taking && (toggle || !on)) {
            take_stop(w, sc, r);
        } else if (playing && (toggle || !on)) {
            pause_at(w, sc, r);
        } else if (!playing && (toggle || on)) {
            play_start(w, sc, r);
        }
        break;
    }
    case REQ_EXPORT:
        export_start(w, sc, r);
        break;
    default:
        break;
    }
}

/* ---- the timeline's fingers ------------------------------------------------------ */

static void scrub(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, float px)
{
    record_state_t *st = r->st;
    if (r->taking) {
        ui_notice(w, sc, "Recording: tap Record to stop before scrubbing");
        return;
    }
    if (r->rec.layer_count == 0)
        return;
    if (r->mode == RECORD_PLAYING || r->mode == RECORD_SEEKING)
        pause_at(w, sc, r);
    else if (r->mode == RECORD_IDLE) {
        freeze_current(w, sc, st);
        st->cancel_injected = true;
        r->mode = RECORD_PAUSED;
    }
    double len = recording_end_ms(&r->rec) - RECORDING_LEAD_MS;
    r->playhead_ms = RECORDING_LEAD_MS + 1000.0 * ui_timeline_time_at(&r->timeline, px, len / 1000.0);
    freeze_stored(w, sc, st, r->playhead_ms);
}

static void timeline_tap(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, int part)
{
    record_state_t *st = r->st;
    if (part == UI_TIMELINE_PLAY && st->request_count < REQUEST_MAX)
        st->requests[st->request_count++] = (request_t){.what = REQ_PLAY, .value_kind = REPLAY_VALUE_NONE};
    else if (part == UI_TIMELINE_REMOVE) {
        mt_diag_t d = {{0}};
        record_layer_remove(w, sc, -1, &d);
    }
}

/* ---- systems ----------------------------------------------------------------------- */

static bool timeline_shown(const record_resource_t *r, const ui_resource_t *ui)
{
    return ui && !ui->hidden && (r->rec.layer_count > 0 || r->taking);
}

/* The live events of this frame (`in`, taken out of the queue): slots
 * mapped, fingers the recording owns dropped, the timeline's handled, the
 * take's recorded; what is kept goes back into the queue. */
static void keep(touch_resource_t *tr, const input_event_t *ev)
{
    if (tr->count < TOUCH_QUEUE_MAX)
        tr->queue[tr->count++] = *ev;
}

static void live_events(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, touch_resource_t *tr,
                        const input_event_t *in, uint32_t n)
{
    record_state_t *st = r->st;
    const ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    for (uint32_t i = 0; i < n; i++) {
        input_event_t ev = in[i];
        ev.time = st->sim_now;
        if (ev.type == INPUT_FRAME) {
            keep(tr, &ev);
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
            int part = r->timeline.strip.h > 0.0f ? ui_timeline_hit(&r->timeline, px, py) : -1;
            bool control = ui && !ui->hidden && ui_layout_hit(&ui->layout, px, py) >= 0;
            uint8_t kind = part >= 0 ? LIVE_TIMELINE : control ? LIVE_CONTROL : LIVE_MODEL;
            /* The model belongs to the recording while it plays, seeks or is paused. */
            if (kind == LIVE_MODEL && r->mode != RECORD_IDLE && !(r->taking && st->take_open)) {
                st->live_kind[ls] = LIVE_DROPPED;
                if (r->mode == RECORD_PAUSED || (r->mode == RECORD_PLAYING && !r->taking))
                    ui_notice(w, sc, "The recording is %s: tap Record to add a layer, or Reset to pose freely",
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
                scrub(w, sc, r, px);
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
            scrub(w, sc, r, ev.x * (float)(ui ? ui->width : 0));
        if (st->live_kind[ls] == LIVE_TIMELINE && ev.type == INPUT_UP && st->live_part[ls] != UI_TIMELINE_TRACK) {
            /* An up carries no position: the finger's last one. */
            float px = st->live_x[ls] * (float)(ui ? ui->width : 0), py = st->live_y[ls] * (float)(ui ? ui->height : 0);
            if (ui_timeline_hit(&r->timeline, px, py) == st->live_part[ls])
                timeline_tap(w, sc, r, st->live_part[ls]);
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
        keep(tr, &ev);
    }
}

/* The stream's commands due by this frame's clock. */
static void inject(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, touch_resource_t *tr)
{
    record_state_t *st = r->st;
    const recording_stream_t *s = &st->stream;
    while (st->next < s->count && s->cmds[st->next].time_ms <= r->clock_ms + EPS_MS) {
        size_t i = st->next++;
        const replay_cmd_t *c = &s->cmds[i];
        if (c->kind == REPLAY_UI) {
            apply_cmd(w, sc, st, c);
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
        push_event(tr, types[c->kind], (uint32_t)p, c->x, c->y, st->sim_now);
        if (c->kind == REPLAY_UP || c->kind == REPLAY_CANCEL) {
            st->owner[p] = OWN_FREE;
            st->inj_phys[ss] = -1;
        }
    }
}

/* A new model (Next model) or none: the recording belonged to the old one. */
static void check_model(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    ecs_entity_t now = scene_find_model(w, sc, &e, &mc, &tf) ? e : ECS_ENTITY_NULL;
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
    store_drop(st);
    memset(st->owner, 0, sizeof st->owner);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        st->live_kind[s] = LIVE_NONE;
        st->inj_phys[s] = -1;
    }
    if (had)
        ui_notice(w, sc, "The recording belonged to the previous model%s%s", r->path[0] ? "; it is saved in " : "",
                  r->path);
    r->path[0] = 0;
}

/* Input (phase INPUT, after the jobs poll, before the touch system). */
static void record_input_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    record_resource_t *r = res_of(w, sc);
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    if (!r || !tr)
        return;
    record_state_t *st = r->st;
    st->sim_frames++;
    st->sim_now = r->step > 0.0 ? (double)st->sim_frames * r->step : st->sim_now + dt;
    check_model(w, sc, r);
    /* The timeline's geometry for every hit test of this frame. */
    const ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    if (timeline_shown(r, ui))
        ui_timeline_layout(&r->timeline, &ui->layout, ui->width, ui->height);
    else
        r->timeline = (ui_timeline_layout_t){0};
    /* The queue is rebuilt: the cancels of injected fingers first (a live
     * finger may take their slot in this frame), then the live events, then
     * the recording's (a take saw its own fingers first). */
    uint32_t n_live = tr->count;
    memcpy(st->live_in, tr->queue, sizeof tr->queue[0] * n_live);
    tr->count = 0;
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
    /* ui commands that came between frames belong to this one. */
    st->in_frame = true;
    for (uint32_t i = 0; i < st->pending_count; i++) {
        st->pending[i].time_ms = r->clock_ms;
        if (r->taking && st->take_open && recording_layer_append(&st->take, &st->pending[i], NULL))
            MT_WARN("record", "a ui command is not recorded");
    }
    st->pending_count = 0;
    /* Record / Play / Export, in the order they came. */
    for (uint32_t i = 0; i < st->request_count; i++) {
        request_t q = st->requests[i];
        handle_request(w, sc, r, &q);
    }
    st->request_count = 0;
    if (st->cancel_injected)
        cancel_injected(w, sc, st);
    live_events(w, sc, r, tr, st->live_in, n_live);
    if (st->pass_running)
        inject(w, sc, r, tr);
}

static bool jobs_idle(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e)
{
    jobs_resource_t *jr = ecs_singleton_get(w, sc->jobs);
    const parts_t *p = ecs_get(w, e, sc->parts);
    const deform_t *df = ecs_get(w, e, sc->deform);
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
    record_resource_t *r = res_of(w, sc);
    if (!r)
        return;
    record_state_t *st = r->st;
    st->in_frame = false;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!scene_find_model(w, sc, &e, &mc, &tf))
        return;
    double step_ms = 1000.0 * (r->step > 0.0 ? r->step : SEEK_DT);
    if (r->mode == RECORD_SEEKING && st->settling) {
        if (jobs_idle(w, sc, e)) {
            st->settling = false;
            if (st->first_take)
                capture_preamble(w, sc, r);
            st->pass_running = st->pass_first = true;
            st->next = 0;
            st->remap_count = 0;
            for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
                st->inj_phys[s] = -1;
            store_begin(st, mc);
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
    store_push(st, mc, tf, r->clock_ms, r->mode == RECORD_SEEKING || r->step > 0.0);
    double end = recording_end_ms(&r->rec);
    bool at_end = st->next >= st->stream.count && r->clock_ms >= end - EPS_MS;
    if (at_end && !r->taking && (r->exporting || r->mode == RECORD_PLAYING)) {
        /* The end: the model stays as the recording leaves it. */
        st->pass_running = false;
        r->mode = RECORD_IDLE;
        r->playhead_ms = end;
        if (r->exporting)
            export_submit(w, sc, r);
    } else if (r->mode == RECORD_SEEKING && !r->exporting && r->clock_ms + step_ms >= r->target_ms - EPS_MS) {
        r->mode = RECORD_PLAYING; /* the next frame is drawn */
        st->take_pending = r->taking;
    }
    if (r->taking && st->take_open && r->clock_ms >= st->autosave_next) {
        st->autosave_next = r->clock_ms + AUTOSAVE_MS;
        autosave(w, sc, r);
    }
show:
    r->frames = st->store ? anim_store_frame_count(st->store) : 0;
    /* The frozen picture replaces the simulation's on screen (only there:
     * the shown positions are also what a grab starts from). */
    if (st->frozen) {
        render_resource_t *rr = ecs_singleton_get(w, sc->render);
        if (rr && rr->renderer && mc->uploaded && st->nv == mc->rest.vertex_count &&
            (!st->frozen_uploaded || mc->positions_dirty)) {
            if (render_update_positions(rr->renderer, st->frozen_pos) == 0) {
                st->frozen_uploaded = true;
                mc->positions_dirty = false;
            }
        }
        memcpy(tf->model.m, st->frozen_model, sizeof st->frozen_model);
    }
}

/* ---- the API -------------------------------------------------------------------------- */

int record_transport(ecs_world_t *w, const scene_components_t *sc, ui_control_t c, int value_kind, mt_diag_t *d)
{
    record_resource_t *r = res_of(w, sc);
    if (!r)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "%s is not available here", ui_control_name(c));
    record_state_t *st = r->st;
    if (st->request_count >= REQUEST_MAX)
        return mt_diag_set(d, MT_ERR_BUSY, "too many Record/Play taps in one frame");
    int what = c == UI_CONTROL_RECORD ? REQ_RECORD : c == UI_CONTROL_PLAY ? REQ_PLAY : REQ_EXPORT;
    st->requests[st->request_count++] = (request_t){.what = what, .value_kind = value_kind};
    return 0;
}

int record_layer_remove(ecs_world_t *w, const scene_components_t *sc, int index, mt_diag_t *d)
{
    record_resource_t *r = res_of(w, sc);
    if (!r)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "there is no recording here");
    if (r->taking) {
        mt_diag_set(d, MT_ERR_BUSY, "recording: tap Record to stop before removing a layer");
        ui_notice(w, sc, "%s", d->msg);
        return MT_ERR_BUSY;
    }
    uint32_t n = r->rec.layer_count;
    uint32_t i = index < 0 ? n - 1 : (uint32_t)index;
    if (n == 0 || i >= n) {
        if (n)
            mt_diag_set(d, MT_ERR_RANGE, "there is no layer %d (the recording has %u)", index + 1, n);
        else
            mt_diag_set(d, MT_ERR_RANGE, "there is no layer to remove");
        ui_notice(w, sc, "%s", d->msg);
        return MT_ERR_RANGE;
    }
    go_idle(w, sc, r);
    recording_remove_layer(&r->rec, i, d);
    store_drop(r->st);
    rebuild_stream(w, sc, r);
    /* The model goes back to the start; Play shows what is left. */
    apply_preamble(w, sc, r);
    r->playhead_ms = RECORDING_LEAD_MS;
    if (r->rec.layer_count) {
        save(w, sc, r);
        ui_notice(w, sc, "Layer %u removed; %u left (saved). Tap Play to see them", i + 1, r->rec.layer_count);
    } else {
        ui_notice(w, sc, "Layer %u removed: the recording is empty", i + 1);
        r->path[0] = 0;
    }
    return 0;
}

void record_control_used(ecs_world_t *w, const scene_components_t *sc)
{
    record_resource_t *r = res_of(w, sc);
    if (!r || r->st->injecting)
        return;
    record_state_t *st = r->st;
    if (r->taking) {
        /* While the first take settles its settings are still being chosen
         * (they are captured when it starts); a later take restored them
         * already, so a change now would not be in the recording. */
        if (st->take_open || (st->first_take && r->mode == RECORD_SEEKING))
            return;
        r->taking = false;
        st->take_pending = st->first_take = false;
        ui_notice(w, sc, "Recording cancelled: a control was used while it was getting ready");
    }
    if (r->mode != RECORD_IDLE)
        go_idle(w, sc, r);
}

void record_note_ui(ecs_world_t *w, const scene_components_t *sc, const char *name, int value_kind, double value)
{
    record_resource_t *r = res_of(w, sc);
    if (!r || r->st->injecting || !r->taking)
        return;
    record_state_t *st = r->st;
    const char *n = name ? ui_name(name) : NULL;
    if (!n || !strcmp(n, "record") || !strcmp(n, "play") || !strcmp(n, "export") || !strcmp(n, "layer-remove") ||
        !strcmp(n, "next-model"))
        return;
    replay_cmd_t c = {.time_ms = r->clock_ms, .kind = REPLAY_UI, .name = n,
                      .value_kind = (replay_value_kind_t)value_kind, .value = value};
    if (!st->in_frame) {
        if (st->pending_count < PENDING_MAX)
            st->pending[st->pending_count++] = c;
        return;
    }
    if (!st->take_open)
        return;
    /* A slider drag repeats its value: only changes are kept (set, not toggle). */
    if (value_kind != REPLAY_VALUE_NONE)
        for (size_t i = st->take.count; i-- > 0;) {
            const replay_cmd_t *o = &st->take.cmds[i];
            if (o->kind != REPLAY_UI || o->name != n)
                continue;
            if (o->value_kind == c.value_kind && o->value == c.value)
                return;
            break;
        }
    if (recording_layer_append(&st->take, &c, NULL))
        MT_WARN("record", "ui %s is not recorded", n);
}

bool record_timeline_hit(ecs_world_t *w, const scene_components_t *sc, float x, float y)
{
    record_resource_t *r = res_of(w, sc);
    return r && r->timeline.strip.h > 0.0f && ui_timeline_hit(&r->timeline, x, y) >= 0;
}

bool record_seeking(ecs_world_t *w, const scene_components_t *sc)
{
    record_resource_t *r = res_of(w, sc);
    return r && r->mode == RECORD_SEEKING;
}

double record_seek_dt(ecs_world_t *w, const scene_components_t *sc)
{
    record_resource_t *r = res_of(w, sc);
    return r && r->step > 0.0 ? r->step : SEEK_DT;
}

void scene_release_record(ecs_world_t *w, const scene_components_t *sc)
{
    record_resource_t *r = sc->record.id ? ecs_singleton_get(w, sc->record) : NULL;
    if (!r || !r->st)
        return;
    record_state_t *st = r->st;
    recording_free(&r->rec);
    recording_layer_free(&st->take);
    recording_stream_free(&st->stream);
    anim_store_destroy(&st->store);
    free(st->store_t);
    free(st->frozen_pos);
    free(st);
    r->st = NULL;
}

int scene_register_record(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(record_resource_t), &sc->record)))
        return mt_diag_set(d, err, "cannot register the record resource: %s", ecs_last_error_msg(w));
    record_resource_t *r = ecs_singleton_add(w, sc->record);
    if (!r || !(r->st = calloc(1, sizeof *r->st)))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the record resource");
    recording_init(&r->rec);
    r->playhead_ms = r->clock_ms = RECORDING_LEAD_MS;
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

int record_load(ecs_world_t *w, const scene_components_t *sc, const char *path, mt_diag_t *d)
{
    record_resource_t *r = res_of(w, sc);
    if (!r)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "there is no recorder here");
    recording_t rec;
    int err = recording_read(path, &rec, d);
    if (err)
        return err;
    go_idle(w, sc, r);
    recording_free(&r->rec);
    r->rec = rec;
    r->taking = false;
    r->st->first_take = false;
    recording_layer_free(&r->st->take);
    store_drop(r->st);
    rebuild_stream(w, sc, r);
    r->playhead_ms = RECORDING_LEAD_MS;
    r->path[0] = 0; /* not saved: it is someone else's file */
    return 0;
}

bool record_playing(ecs_world_t *w, const scene_components_t *sc)
{
    const record_resource_t *r = res_of(w, sc);
    return r && (r->mode == RECORD_PLAYING || r->mode == RECORD_SEEKING);
}
