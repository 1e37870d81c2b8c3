/* `morphtable --headless --replay SCRIPT [--capture DIR] [--report FILE]`: the whole app driven by a replay script on a fixed time step. */
#include "app/app_internal.h"

#include "cli/cli.h"
#include "core/atomic_file.h"
#include "core/input_file.h"
#include "core/clock.h"
#include "core/json.h"
#include "core/log.h"
#include "ecs/jobs.h"
#include "solver/registry.h"
#include "systems/deform.h"
#include "systems/kiosk.h"
#include "systems/record.h"
#include "systems/scene.h"
#include "systems/touch.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define REPLAY_DT (1.0 / 60.0)
#define CAPTURES_PER_FRAME 16

typedef struct replay_ctx {
    app_replay_world_t *aw;
    const char *capture_dir;
    const char *captures[CAPTURES_PER_FRAME];
    uint32_t capture_count;
    const char *name; /* the script's file, for messages */
    bool progress, tty; /* a long replay says how far it is (long_replay_progress) */
    int last_pct;
    bool ended;
    int error;
    char msg[600];
} replay_ctx_t;

/* `ui NAME [on|off|VALUE]`: what a tap on the control does (also `widget`,
 * `widget-follow` and `layer-remove`): a control request, applied in the
 * next frame's CONTROLS phase. What it cannot do is said naming the line:
 * at once when the line asks for something no control takes, after the
 * frame when the world refused it (ui_script_answers). */
static void ui_script_line(replay_ctx_t *c, const replay_cmd_t *cmd)
{
    mt_diag_t d = {{0}};
    if (control_push_named(c->aw->world, c->aw->sc, cmd->name, cmd->value_kind, cmd->value, CONTROL_SOURCE_SCRIPT,
                           cmd->line, NULL, &d))
        cli_note("%s: line %u: ui %s: %s", c->name, cmd->line, cmd->name, d.msg);
}

/* The answers to the script's requests that the frame just applied. */
static void ui_script_answers(replay_ctx_t *c)
{
    const control_queue_t *q = world_resource(c->aw->world, c->aw->sc->controls);
    for (uint32_t i = 0; q && i < q->done_count; i++) {
        const control_request_t *rq = &q->done[i];
        if (rq->source == CONTROL_SOURCE_SCRIPT && rq->status)
            cli_note("%s: line %u: ui %s: %s", c->name, rq->line, control_name(rq->what), rq->msg);
    }
}

static int on_item(void *user, const input_event_t *ev, const replay_cmd_t *cmd)
{
    replay_ctx_t *c = user;
    if (ev) {
        /* The parser allows no more downs in a step than the queue keeps
         * (REPLAY_MAX_DOWNS_PER_STEP), so this holds for a replay. */
        if (ev->type != INPUT_FRAME && input_push(c->aw->world, c->aw->sc, ev) != 0)
            MT_WARN("replay", "%s: line %u: more than %u touches start in one frame: left out", c->name,
                    cmd ? cmd->line : 0, INPUT_QUEUE_MAX_DOWNS);
        return 0;
    }
    switch (cmd->kind) {
    case REPLAY_UI:
        ui_script_line(c, cmd);
        break;
    case REPLAY_CAPTURE:
        if (c->capture_count < CAPTURES_PER_FRAME)
            c->captures[c->capture_count++] = cmd->path;
        break;
    case REPLAY_SIZE:
        render_resize(c->aw->rr->renderer, cmd->width, cmd->height);
        break;
    case REPLAY_END:
        c->ended = true;
        return 1;
    default:
        break;
    }
    return 0;
}

/* DIR/REL may be written: its folder exists (captures create none,
 * docs/replay-format.md) and lies inside DIR by realpath, so a symbolic link
 * among the subfolders (or the file) cannot lead out; the file passes the
 * output rule (core/atomic_file.h). */
static int capture_check(const char *dir, const char *rel, char *path, size_t size, mt_diag_t *d)
{
    if (snprintf(path, size, "%s/%s", dir, rel) >= (int)size)
        return mt_diag_set(d, MT_ERR_RANGE, "capture %s: path too long", rel);
    return mt_path_within(dir, path, true, d);
}

static int capture(replay_ctx_t *c, const char *rel, mt_diag_t *d)
{
    char path[4200];
    int err = capture_check(c->capture_dir, rel, path, sizeof path, d);
    return err ? err : render_capture_png(c->aw->rr->renderer, path, d);
}

/* Every capture target before the first frame, so a missing subfolder is
 * found before a long replay rather than at its end. */
static int check_captures(const replay_script_t *s, const char *dir, const char *name)
{
    for (size_t i = 0; i < s->count; i++) {
        char path[4200];
        mt_diag_t d = {{0}};
        if (s->cmds[i].kind == REPLAY_CAPTURE && capture_check(dir, s->cmds[i].path, path, sizeof path, &d))
            return cli_fail(MT_EXIT_INPUT, "%s: line %u: capture %s: %s", name, s->cmds[i].line, s->cmds[i].path,
                            d.msg);
    }
    return 0;
}

/* A replay is run frame by frame, every frame of every `wait` included (the
 * job thread, easing and recordings depend on it), so a script whose last
 * time is far away takes long: 10⁹ ms is 6·10⁷ frames, about a day. Such a
 * replay says so at the start and then shows how far it is, as the other long
 * work does: on a terminal one line redrawn at each percent, elsewhere (a log,
 * the journal, CI) one line at each tenth. */
#define LONG_REPLAY_FRAMES (10u * 60u * 60u) /* 10 minutes of script at 60 Hz */

static void long_replay_start(replay_ctx_t *c, uint64_t steps)
{
    c->progress = !c->aw->quiet && steps > LONG_REPLAY_FRAMES;
    c->tty = isatty(STDERR_FILENO) == 1;
    c->last_pct = -1;
    if (c->progress)
        cli_note("%s: the script runs to %.0f s, %llu frames at 60 Hz; this takes a while", c->name,
                 (double)(steps - 2) * REPLAY_DT, (unsigned long long)steps);
}

static void long_replay_progress(replay_ctx_t *c, uint64_t step, uint64_t steps)
{
    if (!c->progress)
        return;
    int pct = (int)(100.0 * (double)(step + 1) / (double)steps);
    bool same = c->tty ? pct == c->last_pct : c->last_pct >= 0 && pct / 10 == c->last_pct / 10;
    if (same)
        return;
    c->last_pct = pct;
    if (c->tty) {
        fprintf(stderr, "\rmorphtable: replay: frame %llu of %llu (%d%%)", (unsigned long long)step + 1,
                (unsigned long long)steps, pct);
        fflush(stderr);
    } else {
        cli_note("%s: replay: frame %llu of %llu (%d%%)", c->name, (unsigned long long)step + 1,
                 (unsigned long long)steps, pct);
    }
}

static void long_replay_end(replay_ctx_t *c)
{
    if (c->progress && c->tty && c->last_pct >= 0) {
        fprintf(stderr, "\r%*s\r", 60, "");
        fflush(stderr);
    }
}

static void json_vec3(json_writer_t *w, const float *p) { json_float_array(w, p, 3); }

static int write_report(const char *path, app_replay_world_t *aw, uint64_t frames, double *frame_ms, uint32_t nms,
                        mt_diag_t *d)
{
    const mesh_component_t *mc = world_get(aw->world, aw->model, aw->sc->mesh);
    const transform_t *tf = world_get(aw->world, aw->model, aw->sc->transform);
    const touch_resource_t *tr = world_resource(aw->world, aw->sc->touch);
    const parts_t *p = world_get(aw->world, aw->model, aw->sc->parts);
    const deform_t *df = world_get(aw->world, aw->model, aw->sc->deform);
    /* Without a touch system its part of the report says what a fresh one would. */
    touch_resource_t none = {.widget.follows = true};
    if (!tr)
        tr = &none;
    if (!mc || !tf)
        return mt_diag_set(d, MT_ERR_INVALID, "%s: no model to report on", path);
    atomic_file_t af;
    int err = atomic_file_open(&af, path, d);
    if (err)
        return err;
    json_writer_t w;
    json_init(&w, af.f);
    json_begin_object(&w);
    json_key(&w, "frames");
    json_int(&w, (int64_t)frames);
    json_key(&w, "model_matrix");
    json_float_array(&w, tf->model.m, 16);
    if (aw->rr->have_view) {
        json_key(&w, "camera");
        json_begin_object(&w);
        json_key(&w, "view");
        json_float_array(&w, aw->rr->view.view.m, 16);
        json_key(&w, "proj");
        json_float_array(&w, aw->rr->view.proj.m, 16);
        json_end_object(&w);
    }
    json_key(&w, "widget");
    json_begin_object(&w);
    json_key(&w, "open");
    json_bool(&w, tr->widget.open);
    json_key(&w, "follows");
    json_bool(&w, tr->widget.follows);
    if (tr->widget.open) {
        json_key(&w, "centre");
        json_float_array(&w, (float[2]){tr->widget.ab.cx, tr->widget.ab.cy}, 2);
    }
    json_end_object(&w);
    json_key(&w, "pin");
    json_bool(&w, tr->pin);
    uint32_t easing = handle_count(aw->world, aw->sc, aw->model, HANDLE_EASING);
    uint32_t pinned = handle_count(aw->world, aw->sc, aw->model, HANDLE_PINNED);
    json_key(&w, "easing_handles");
    json_int(&w, easing);
    json_key(&w, "pinned_handles");
    json_int(&w, pinned);
    json_key(&w, "animation");
    json_bool(&w, tr->animation);
    json_key(&w, "parts_k");
    json_int(&w, p ? p->k : 0);
    /* The parts grabs use now (edits by hand included, issue 14). */
    const partition_result_t *pr = p && p->seg ? segment_result(p->seg, p->k) : NULL;
    json_key(&w, "parts");
    json_begin_object(&w);
    json_key(&w, "count");
    json_int(&w, pr ? pr->part_count : 0);
    json_key(&w, "edits");
    json_int(&w, p && p->seg ? p->seg->edits.count : 0);
    json_key(&w, "prebound"); /* parts factored in the background, waiting for a grab */
    json_int(&w, df ? df->prebound : 0);
    json_end_object(&w);
    json_key(&w, "handles");
    json_begin_array(&w);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        const touch_slot_t *ts = &tr->slots[s];
        if (!ts->grabbed)
            continue;
        float target[3] = {ts->target.x, ts->target.y, ts->target.z};
        json_begin_object(&w);
        json_key(&w, "slot");
        json_int(&w, s);
        json_key(&w, "vertex");
        json_int(&w, ts->vertex);
        json_key(&w, "target");
        json_vec3(&w, target);
        json_key(&w, "position");
        json_vec3(&w, mc->current + 3 * ts->vertex);
        json_end_object(&w);
    }
    json_end_array(&w);
    const kiosk_resource_t *kr = world_resource(aw->world, aw->sc->kiosk);
    if (kr && kr->on) {
        json_key(&w, "kiosk");
        json_begin_object(&w);
        json_key(&w, "attract");
        json_bool(&w, kr->attract);
        json_key(&w, "loops");
        json_int(&w, kr->loops);
        json_end_object(&w);
    }
    json_key(&w, "renderer_recoveries");
    json_int(&w, aw->rr->recoveries);
    json_key(&w, "rois");
    json_int(&w, df ? df->roi_count : 0);
    json_key(&w, "volume");
    json_begin_object(&w);
    json_key(&w, "rest");
    json_double(&w, mesh_signed_volume(mc->rest.positions, mc->rest.faces, mc->rest.face_count));
    json_key(&w, "current");
    json_double(&w, mesh_signed_volume(mc->current, mc->rest.faces, mc->rest.face_count));
    json_key(&w, "preservation");
    json_bool(&w, df && df->volume_on);
    json_end_object(&w);
    double maxd = 0.0;
    for (uint32_t i = 0; i < mc->rest.vertex_count; i++) {
        double dx = (double)mc->current[3 * i] - mc->rest.positions[3 * i];
        double dy = (double)mc->current[3 * i + 1] - mc->rest.positions[3 * i + 1];
        double dz = (double)mc->current[3 * i + 2] - mc->rest.positions[3 * i + 2];
        maxd = fmax(maxd, sqrt(dx * dx + dy * dy + dz * dz));
    }
    json_key(&w, "max_displacement");
    json_double(&w, maxd);
    /* Which solver deformed the model at the end (after any fallback from a
     * failing plugin, issue 12) and where: vertices moved from rest inside
     * the bound ROIs and outside them (which must be none). */
    const mt_solver_vtable_t *solver = df && df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME);
    json_key(&w, "solver");
    json_string(&w, solver ? solver->name : SOLVER_DEFAULT_NAME);
    const uint8_t *mask = df && df->roi_generation ? df->roi_mask : NULL; /* the deform system's */
    uint32_t moved = 0, moved_outside = 0, in_roi = 0;
    for (uint32_t i = 0; i < mc->rest.vertex_count; i++) {
        bool roi = mask && mask[i] == 1;
        bool m = memcmp(mc->current + 3 * i, mc->rest.positions + 3 * i, 3 * sizeof(float)) != 0;
        in_roi += roi;
        moved += m;
        moved_outside += m && !roi;
    }
    json_key(&w, "deformation");
    json_begin_object(&w);
    json_key(&w, "moved_vertices");
    json_int(&w, moved);
    json_key(&w, "roi_vertices");
    json_int(&w, in_roi);
    json_key(&w, "moved_outside_rois");
    json_int(&w, moved_outside);
    json_end_object(&w);
    json_key(&w, "rest_diagonal");
    json_double(&w, mesh_bbox_diagonal(mc->rest.positions, mc->rest.vertex_count));
    json_key(&w, "frame_ms");
    json_begin_object(&w);
    double p99 = 0.0;
    if (nms) {
        double med = cli_median(frame_ms, nms); /* sorts */
        p99 = frame_ms[(uint32_t)floor(0.99 * (nms - 1))];
        json_key(&w, "median");
        json_double(&w, med);
    } else {
        json_key(&w, "median");
        json_double(&w, 0.0);
    }
    json_key(&w, "p99");
    json_double(&w, p99);
    json_end_object(&w);
    const record_resource_t *rec = world_resource(aw->world, aw->sc->record);
    if (rec) {
        static const char *const modes[] = {"idle", "seeking", "playing", "paused"};
        json_key(&w, "recording");
        json_begin_object(&w);
        json_key(&w, "layers");
        json_int(&w, rec->rec.layer_count);
        json_key(&w, "mode");
        json_string(&w, modes[rec->mode]);
        json_key(&w, "playing");
        json_bool(&w, rec->mode == RECORD_PLAYING || rec->mode == RECORD_SEEKING);
        json_key(&w, "recording");
        json_bool(&w, rec->taking);
        json_key(&w, "commands");
        json_int(&w, (int64_t)recording_command_count(&rec->rec));
        json_key(&w, "frames");
        json_int(&w, rec->frames);
        json_key(&w, "time_s");
        json_double(&w, (rec->playhead_ms - RECORDING_LEAD_MS) / 1000.0);
        json_key(&w, "length_s");
        json_double(&w, (recording_end_ms(&rec->rec) - RECORDING_LEAD_MS) / 1000.0);
        json_key(&w, "path");
        json_string(&w, rec->path);
        json_key(&w, "export");
        json_string(&w, rec->export_path);
        json_key(&w, "export_targets");
        json_int(&w, rec->export_targets);
        json_end_object(&w);
    }
    json_key(&w, "input_to_frame_latency_frames");
    json_begin_object(&w);
    json_key(&w, "max");
    json_int(&w, tr->latency_max);
    json_end_object(&w);
    json_end_object(&w);
    fputc('\n', af.f);
    return atomic_file_commit(&af, d);
}

/* The frames of a seek, back to back and not drawn (the render and overlay
 * systems skip a world whose renderer is out of reach meanwhile; the view
 * size stays readable in rr->width/height), each waiting for the job thread
 * as a replay step does. */
#define SEEK_MAX_FRAMES 100000000u

static int seek(app_replay_world_t *aw, jobs_resource_t *jr)
{
    const record_resource_t *rec = world_resource(aw->world, aw->sc->record);
    if (!record_is_seeking(rec))
        return 0;
    render_t *renderer = aw->rr->renderer;
    uint32_t width = aw->rr->width, height = aw->rr->height;
    if (renderer)
        render_size(renderer, &aw->rr->width, &aw->rr->height);
    int err = 0;
    for (uint32_t i = 0; i < SEEK_MAX_FRAMES && !err && record_is_seeking(rec); i++) {
        aw->rr->renderer = NULL;
        err = ecs_progress(aw->world, record_seek_dt(rec));
        aw->rr->renderer = renderer;
        if (jr && jr->jobs)
            jobs_wait_idle(jr->jobs);
    }
    aw->rr->width = width;
    aw->rr->height = height;
    return err;
}

int app_replay_run(app_replay_world_t *aw, const replay_script_t *script, const char *capture_dir,
                   const char *report_path)
{
    replay_player_t pl;
    mt_diag_t d = {{0}};
    if (replay_player_init(&pl, script->cmds, script->count, REPLAY_DT, &d))
        return cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    double t_last = script->count ? script->cmds[script->count - 1].time_ms / 1000.0 : 0.0;
    uint64_t steps = (uint64_t)ceil(t_last / REPLAY_DT) + 2;
    double *frame_ms = malloc(sizeof(double) * (size_t)(steps ? steps : 1));
    if (!frame_ms)
        return cli_fail(MT_EXIT_INPUT, "out of memory");
    replay_ctx_t c = {.aw = aw, .capture_dir = capture_dir, .name = aw->script_name ? aw->script_name : "script"};
    if (script->count && check_captures(script, capture_dir ? capture_dir : ".", c.name)) {
        free(frame_ms);
        return MT_EXIT_INPUT;
    }
    /* Recordings: timed on this fixed step, saved next to the captures. */
    record_resource_t *rec = world_resource(aw->world, aw->sc->record);
    if (rec) {
        rec->step = REPLAY_DT;
        snprintf(rec->dir, sizeof rec->dir, "%s", capture_dir ? capture_dir : ".");
    }
    uint64_t frames = 0;
    int status = MT_EXIT_OK;
    long_replay_start(&c, steps);
    for (uint64_t step = 0; step < steps && !c.ended; step++) {
        long_replay_progress(&c, step, steps);
        c.capture_count = 0;
        replay_events_until(&pl, step * REPLAY_DT, on_item, &c);
        double t0 = mt_now();
        if (ecs_progress(aw->world, REPLAY_DT)) {
            status = cli_fail(MT_EXIT_INPUT, "frame %llu: %s", (unsigned long long)step,
                              ecs_last_error_msg(aw->world));
            break;
        }
        frame_ms[frames++] = 1e3 * (mt_now() - t0);
        ui_script_answers(&c);
        if (aw->on_frame) {
            const mesh_component_t *mc = world_get(aw->world, aw->model, aw->sc->mesh);
            const transform_t *tf = world_get(aw->world, aw->model, aw->sc->transform);
            if (mc && tf && aw->on_frame(aw->hook_user, frames - 1, mc->current, mc->rest.vertex_count, tf->model.m)) {
                status = MT_EXIT_INPUT;
                break;
            }
        }
        /* Deterministic: the job thread's work of this frame (partition,
         * bind, prebind) is finished before the next step, as if each job
         * took less than a frame; results arrive at the next frame's poll. */
        jobs_resource_t *jr = world_resource(aw->world, aw->sc->jobs);
        if (jr && jr->jobs)
            jobs_wait_idle(jr->jobs);
        /* A seek of the recording (Play after a pause, Record over the
         * layers, Export) re-simulates from its start in frames of their
         * own, not drawn, before the script goes on. */
        if (seek(aw, jr) != 0) {
            status = cli_fail(MT_EXIT_INPUT, "frame %llu: %s", (unsigned long long)step, ecs_last_error_msg(aw->world));
            break;
        }
        const kiosk_resource_t *kr = world_resource(aw->world, aw->sc->kiosk);
        if (aw->rr->error && kr && kr->on && aw->rr->recoveries < 5) {
            /* Kiosk: the device was lost; everything is made again. */
            MT_WARN("kiosk", "frame %llu: %s: making the renderer again", (unsigned long long)step,
                    aw->rr->error_msg);
            if (scene_render_recover(aw->world, aw->sc, &d) == 0)
                continue;
        }
        if (aw->rr->error) {
            status = cli_fail(MT_EXIT_INPUT, "frame %llu: %s", (unsigned long long)step, aw->rr->error_msg);
            break;
        }
        ui_resource_t *ui = world_resource(aw->world, aw->sc->ui);
        if (ui && ui->next_model_requested) {
            ui->next_model_requested = false;
            if (aw->next_model)
                aw->model = aw->next_model(aw->next_user);
        }
        for (uint32_t i = 0; i < c.capture_count; i++)
            if (capture(&c, c.captures[i], &d)) {
                status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
                break;
            }
        if (status != MT_EXIT_OK || (replay_player_done(&pl) && step * REPLAY_DT >= t_last))
            break;
    }
    long_replay_end(&c);
    if (aw->stats) {
        const touch_resource_t *tr = world_resource(aw->world, aw->sc->touch);
        app_replay_stats_t *st = aw->stats;
        *st = (app_replay_stats_t){.frames = frames, .latency_max_frames = tr ? tr->latency_max : 0};
        if (frames) {
            double *sorted = malloc(sizeof(double) * (size_t)frames);
            if (sorted) {
                memcpy(sorted, frame_ms, sizeof(double) * (size_t)frames);
                st->frame_ms_median = cli_median(sorted, (uint32_t)frames); /* sorts */
                st->frame_ms_p99 = sorted[(uint32_t)floor(0.99 * (double)(frames - 1))];
                st->frame_ms_max = sorted[frames - 1];
                free(sorted);
            }
        }
    }
    if (status == MT_EXIT_OK && report_path && write_report(report_path, aw, frames, frame_ms, (uint32_t)frames, &d))
        status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    if (status == MT_EXIT_OK && !aw->quiet)
        printf("replayed %llu frames%s%s\n", (unsigned long long)frames, report_path ? "; report: " : "",
               report_path ? report_path : "");
    free(frame_ms);
    return status;
}
