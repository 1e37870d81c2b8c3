/* Overlay system: the control bar, the status line, the timeline, the Arcball widget and the handle circles of
 * every frame (issue 6 §5, §7, §8). What the controls do is the controls system's (controls.c). */
#include "systems/overlay.h"

#include "core/log.h"
#include "mesh/pick.h"
#include "systems/deform.h"
#include "systems/record.h"
#include "systems/touch.h"
#include "systems/world.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ---- the overlay ----------------------------------------------------------- */

static const char *status_line(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, char *buf, size_t n)
{
    const notice_t *no = world_resource(w, sc->notice);
    const touch_resource_t *tr = world_resource(w, sc->touch);
    const parts_t *p = world_get(w, e, sc->parts);
    const deform_t *df = world_get(w, e, sc->deform);
    if (no && no->seconds_left > 0.0 && no->text[0])
        return no->text;
    const record_resource_t *rec = world_resource(w, sc->record);
    if (rec && (rec->taking || rec->mode != RECORD_IDLE)) {
        double t = (rec->playhead_ms - RECORDING_LEAD_MS) / 1000.0;
        if (rec->taking && rec->mode == RECORD_PLAYING)
            snprintf(buf, n, "Recording layer %u: %.1f s. Perform now; tap Record to stop.", rec->rec.layer_count + 1, t);
        else if (rec->mode == RECORD_SEEKING && rec->exporting)
            snprintf(buf, n, "Exporting: playing the recording through... %.0f%%",
                     100.0 * fmax(0.0, rec->clock_ms - RECORDING_LEAD_MS) /
                         fmax(1.0, rec->target_ms - RECORDING_LEAD_MS));
        else if (rec->mode == RECORD_SEEKING)
            snprintf(buf, n, rec->taking ? "Get ready to record at %.1f s..." : "Going to %.1f s...", t);
        else if (rec->mode == RECORD_PLAYING)
            snprintf(buf, n, "Playing %.1f s. Tap Record to add a layer, Play to pause, drag the timeline to scrub.", t);
        else
            snprintf(buf, n, "Paused at %.1f s. Play goes on from here; Reset lets you pose freely.", t);
        return buf;
    }
    char vol[96] = "";
    if (df && df->volume_on && df->volume_rest != 0.0)
        snprintf(vol, sizeof vol, "  |  volume %+.2f%%%s", 100.0 * (df->volume_shown - df->volume_rest) / df->volume_rest,
                 df->volume_status == 3 /* VOLUME_NO_ROOT */ ? " (cannot restore this drag)" : "");
    const char *what;
    char preparing[64];
    if (p && p->pending && p->show) {
        /* With how far the job is (segment_desc_t.progress: stage by stage,
         * the geodesic sums by sources done). */
        unsigned permille = p->progress ? atomic_load_explicit(p->progress, memory_order_relaxed) : 0u;
        snprintf(preparing, sizeof preparing, "Preparing the parts... %u%%", permille / 10u);
        what = preparing;
    }
    else if (tr && tr->widget.open)
        what = "Widget: inner circle turns, ring moves, strip moves nearer/farther. Double tap to close.";
    else if (tr && tr->animation)
        what = "Animation: touch the model and drag. Double tap the model for the widget.";
    else if (p && p->show && p->seg)
        what = "Parts: swipe across a part to cut it, pinch two parts together to join them; "
               "drag beside the model to turn it.";
    else
        what = "Drag to turn the model, two fingers to move, pinch and twist. Tap Animation to pose it.";
    snprintf(buf, n, "%s%s", what, vol);
    return buf;
}

static void draw_widget(ui_draw_t *dl, const touch_resource_t *tr, uint32_t width, uint32_t height)
{
    ui_widget_look_t look = {.active = ARCBALL_ZONE_OUTSIDE};
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        const touch_slot_t *ts = &tr->slots[s];
        if (ts->role != TOUCH_ROLE_WIDGET || !ts->drag_open)
            continue;
        look.active = ts->drag.start_zone == ARCBALL_ZONE_ZSTRIP ? ARCBALL_ZONE_ZSTRIP : ts->drag.zone;
        if (look.active == ARCBALL_ZONE_RING && v3_len(ts->velocity) > 0.0f) {
            look.arrow = true;
            if (ts->drag.has_anchor) {
                look.ax = ts->drag.ax;
                look.ay = ts->drag.ay;
            } else {
                arcball_radial_anchor(&tr->widget.ab, ts->x, ts->y, &look.ax, &look.ay);
            }
            look.fx = ts->x;
            look.fy = ts->y;
        }
        if (look.active == ARCBALL_ZONE_ZSTRIP) {
            look.strip_marker = true;
            look.fx = ts->x;
            look.fy = ts->y;
        }
        break;
    }
    ui_widget_draw(dl, &tr->widget.ab, width, height, &look);
}

static void draw_handle(ui_draw_t *dl, const render_resource_t *rr, const mesh_component_t *mc, const transform_t *tf,
                        uint32_t vertex, bool pinned, uint32_t width, uint32_t height)
{
    const float *p = mc->current + 3 * vertex;
    float x, y;
    if (pick_project(&rr->view.view, &rr->view.proj, m4_transform_point(tf->model, v3(p[0], p[1], p[2])), &x, &y))
        return;
    ui_handle_draw(dl, x * (float)width, y * (float)height, 0.028f * (float)height, pinned);
}

/* A held handle: the ring at the finger's target and a line to where the
 * part's grabbed vertex is (they coincide with hard constraints). */
static void draw_held(ui_draw_t *dl, const render_resource_t *rr, const mesh_component_t *mc, const transform_t *tf,
                      const touch_slot_t *ts, uint32_t width, uint32_t height)
{
    const float *p = mc->current + 3 * ts->vertex;
    float x, y, fx, fy;
    if (pick_project(&rr->view.view, &rr->view.proj, m4_transform_point(tf->model, v3(p[0], p[1], p[2])), &x, &y))
        return;
    if (pick_project(&rr->view.view, &rr->view.proj, m4_transform_point(tf->model, ts->target), &fx, &fy))
        fx = x, fy = y;
    ui_handle_pull_draw(dl, fx * (float)width, fy * (float)height, x * (float)width, y * (float)height,
                        0.028f * (float)height);
}

/* The part edit under way (touch.h): a swipe's path, the two fingers of a
 * pinch joined by a line, so the user sees what the lift will do. */
static void draw_edit(ui_draw_t *dl, const touch_resource_t *tr, uint32_t width, uint32_t height)
{
    const ui_color_t ink = {255, 255, 255, 216};
    float w = (float)width, h = (float)height, lw = fmaxf(2.0f, 0.006f * h);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        const touch_slot_t *ts = &tr->slots[s];
        if (ts->role == TOUCH_ROLE_STROKE) {
            for (uint32_t i = 1; i < ts->path_count; i++)
                ui_line(dl, ts->path[i - 1][0] * w, ts->path[i - 1][1] * h, ts->path[i][0] * w, ts->path[i][1] * h,
                        lw, ink);
            if (ts->path_count)
                ui_line(dl, ts->path[ts->path_count - 1][0] * w, ts->path[ts->path_count - 1][1] * h, ts->x * w,
                        ts->y * h, lw, ink);
        } else if (ts->role == TOUCH_ROLE_PINCH && ts->partner > s && ts->partner < INPUT_MAX_SLOTS) {
            const touch_slot_t *o = &tr->slots[ts->partner];
            ui_line(dl, ts->x * w, ts->y * h, o->x * w, o->y * h, lw, ink);
            ui_disc(dl, ts->x * w, ts->y * h, 2.5f * lw, ink);
            ui_disc(dl, o->x * w, o->y * h, 2.5f * lw, ink);
        }
    }
}

static void draw_timeline(ui_draw_t *dl, const record_resource_t *rec, const ui_layout_t *bar, uint32_t width,
                          uint32_t height)
{
    ui_timeline_layout_t tl;
    ui_timeline_layout(&tl, bar, width, height);
    ui_timeline_state_t ts = {.time_s = (rec->playhead_ms - RECORDING_LEAD_MS) / 1000.0,
                              .playing = rec->rec.layer_count > 0 &&
                                         (rec->mode == RECORD_PLAYING || rec->mode == RECORD_SEEKING),
                              .recording = rec->taking,
                              .can_remove = !rec->taking && rec->rec.layer_count > 0,
                              .remove_layer = rec->rec.layer_count};
    double end = recording_end_ms(&rec->rec);
    if (rec->taking && rec->mode == RECORD_PLAYING && rec->clock_ms > end)
        end = rec->clock_ms;
    ts.length_s = (end - RECORDING_LEAD_MS) / 1000.0;
    for (uint32_t i = 0; i < rec->rec.layer_count && ts.lane_count < UI_TIMELINE_MAX_LANES; i++) {
        ts.lane_start_s[ts.lane_count] = (rec->rec.layers[i].start_ms - RECORDING_LEAD_MS) / 1000.0;
        ts.lane_end_s[ts.lane_count++] = (rec->rec.layers[i].end_ms - RECORDING_LEAD_MS) / 1000.0;
    }
    if (rec->taking && ts.lane_count < UI_TIMELINE_MAX_LANES) {
        bool open = rec->mode == RECORD_PLAYING;
        ts.lane_start_s[ts.lane_count] = open ? (rec->take_start_ms - RECORDING_LEAD_MS) / 1000.0 : ts.time_s;
        ts.lane_end_s[ts.lane_count++] = ts.time_s;
    }
    ui_timeline_draw(dl, &tl, &ts);
}

/* Overlay (phase RENDER, before the render system): builds this frame's
 * draw list and hands it to the renderer. */
static void overlay_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    ui_resource_t *ui = world_resource(w, sc->ui);
    render_resource_t *rr = world_resource(w, sc->render);
    const touch_resource_t *tr = world_resource(w, sc->touch);
    notice_t *no = world_resource(w, sc->notice);
    if (!ui)
        return;
    if (no && no->seconds_left > 0.0)
        no->seconds_left -= dt;
    uint32_t width = rr ? rr->width : 0, height = rr ? rr->height : 0;
    if (rr && rr->renderer)
        render_size(rr->renderer, &width, &height);
    if (width && height && (width != ui->width || height != ui->height)) {
        ui_layout_compute(&ui->layout, width, height);
        ui->width = width;
        ui->height = height;
    }
    ecs_entity_t e;
    mesh_component_t *mc = NULL;
    transform_t *tf = NULL;
    if (!world_find_model(w, sc, &e, &mc, &tf))
        e = ECS_ENTITY_NULL;
    const parts_t *p = world_get(w, e, sc->parts);
    const deform_t *df = world_get(w, e, sc->deform);
    const record_resource_t *rec = world_resource(w, sc->record);
    bool have_rec = rec && (rec->rec.layer_count > 0 || rec->taking);
    ui->enabled[UI_CONTROL_PARTS] = p != NULL;
    /* Reset parts: only when there are edits to drop. */
    ui->enabled[UI_CONTROL_RESET_PARTS] = p && p->seg && p->seg->edits.count > 0;
    /* Plain shows the clay model: only a model with an appearance has another look. */
    ui->enabled[UI_CONTROL_PLAIN] = mc && mesh_has_appearance(&mc->rest);
    ui->enabled[UI_CONTROL_NEXT] = ui->model_count > 1;
    ui->enabled[UI_CONTROL_RECORD] = rec != NULL;
    ui->enabled[UI_CONTROL_PLAY] = have_rec;
    ui->enabled[UI_CONTROL_EXPORT] = have_rec && !rec->export_busy;
    for (int c = 0; c < UI_CONTROL_COUNT; c++)
        if (!(ui->allowed & (1u << c)))
            ui->enabled[c] = false;
    if (!rr || !rr->renderer || rr->error || !width || !height || !ecs_is_alive(w, e))
        return;
    if (!ui->atlas_uploaded) {
        ui_font_atlas_t fa = ui_font_atlas();
        mt_diag_t d = {{0}};
        if (render_set_overlay_atlas(rr->renderer, fa.alpha, fa.width, fa.height, &d))
            MT_WARN("ui", "cannot upload the font atlas: %s", d.msg);
        ui->atlas_uploaded = true;
    }
    ui_draw_clear(&ui->draw);
    /* Paused, the picture is a frozen frame: the live handles are not in it. */
    if (rr->have_view && tr && !(rec && rec->mode == RECORD_PAUSED)) {
        ecs_iter_t it;
        ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->handle}}, &it);
        while (ecs_iter_next(&it)) {
            const handle_t *h = it.fields[0];
            if (ecs_entity_eq(h->model, e) && h->state == HANDLE_PINNED)
                draw_handle(&ui->draw, rr, mc, tf, h->vertex, true, width, height);
        }
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
            if (tr->slots[s].grabbed)
                draw_held(&ui->draw, rr, mc, tf, &tr->slots[s], width, height);
    }
    if (tr && tr->widget.open)
        draw_widget(&ui->draw, tr, width, height);
    if (tr)
        draw_edit(&ui->draw, tr, width, height);
    uint32_t layer_first = ui->draw.count;
    if (!ui->hidden) {
        char buf[256];
        /* The slider shows 5..9; at auto its knob sits at the shape's own count (clamped by the bar). */
        uint32_t slider_k = p ? p->k : PARTITION_K_DEFAULT;
        if (slider_k == PARTITION_K_AUTO) {
            const partition_result_t *ar = p->seg ? segment_result(p->seg, PARTITION_K_AUTO) : NULL;
            slider_k = ar ? ar->part_count : PARTITION_K_DEFAULT;
        }
        ui_controls_state_t st = {.parts_k = slider_k, .parts_pending = p && p->pending,
                                  .status = status_line(w, sc, e, buf, sizeof buf)};
        memcpy(st.enabled, ui->enabled, sizeof st.enabled);
        st.on[UI_CONTROL_ANIMATION] = tr && tr->animation;
        st.on[UI_CONTROL_VOLUME] = df && df->volume_on;
        st.on[UI_CONTROL_PIN] = tr && tr->pin;
        st.on[UI_CONTROL_PARTS] = p && p->show;
        st.on[UI_CONTROL_PLAIN] = rr->plain;
        st.on[UI_CONTROL_RECORD] = rec && rec->taking;
        st.on[UI_CONTROL_PLAY] = rec && rec->rec.layer_count > 0 &&
                                 (rec->mode == RECORD_PLAYING || rec->mode == RECORD_SEEKING);
        /* The timeline (its playhead moves every frame) before the bar,
         * which it does not overlap: the bar then goes last, as the
         * renderer's cached layer, baked only when it changes. */
        if (have_rec)
            draw_timeline(&ui->draw, rec, &ui->layout, width, height);
        layer_first = ui->draw.count;
        ui_controls_draw(&ui->draw, &ui->layout, &st);
    }
    render_set_overlay_split(rr->renderer, ui->draw.v, ui->draw.count, layer_first);
}

static void release_overlay(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    ui_resource_t *ui = value;
    ui_draw_free(&ui->draw);
}

int overlay_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    ui_resource_t *ui = world_resource(w, sc->ui);
    if (!ui || ui_draw_init(&ui->draw, 0))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot make the overlay's draw list");
    if ((err = world_on_remove(w, sc, sc->ui, release_overlay)))
        return mt_diag_set(d, err, "cannot register the overlay's hook");
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "ui", .phase = ECS_PHASE_RENDER,
                                                           .fn = overlay_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the overlay system: %s", ecs_last_error_msg(w));
    return 0;
}
