/* UI system: what the controls do (taps, keys and replay `ui` lines share
 * it) and the overlay of every frame: the control bar, the Arcball widget
 * and the handle circles (issue 6 §5, §7, §8). */
#include "systems/components.h"

#include "core/log.h"
#include "input/replay.h"
#include "mesh/pick.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define NOTICE_SECONDS 4.0

void ui_notice(ecs_world_t *w, const scene_components_t *sc, const char *fmt, ...)
{
    ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    if (!ui)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(ui->notice, sizeof ui->notice, fmt, ap);
    va_end(ap);
    ui->notice_left = NOTICE_SECONDS;
    MT_INFO("ui", "%s", ui->notice);
}

static ecs_entity_t model_of(ecs_world_t *w, const scene_components_t *sc)
{
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    return scene_find_model(w, sc, &e, &mc, &tf) ? e : ECS_ENTITY_NULL;
}

static bool toggle(int kind, bool now) { return kind == REPLAY_VALUE_NONE ? !now : kind == REPLAY_VALUE_ON; }

static int apply(ecs_world_t *w, const scene_components_t *sc, touch_resource_t *tr, ui_resource_t *ui, ecs_entity_t e,
                 ui_control_t c, int kind, double value, mt_diag_t *d);

int ui_activate(ecs_world_t *w, const scene_components_t *sc, ui_control_t c, int kind, double value,
                mt_diag_t *d)
{
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    ecs_entity_t e = model_of(w, sc);
    mt_diag_t local = {{0}};
    if (!d)
        d = &local;
    if (!tr || !ui || !ecs_is_alive(w, e))
        return mt_diag_set(d, MT_ERR_INVALID, "no model");
    if (kind == REPLAY_VALUE_NUMBER && c != UI_CONTROL_PARTS)
        return mt_diag_set(d, MT_ERR_RANGE, "control '%s' takes on or off, not a number", ui_control_name(c));
    if (c == UI_CONTROL_RECORD || c == UI_CONTROL_PLAY || c == UI_CONTROL_EXPORT) {
        int err = record_transport(w, sc, c, kind, d);
        if (err)
            ui_notice(w, sc, "%s", d->msg);
        return err;
    }
    if ((unsigned)c >= UI_CONTROL_COUNT)
        return mt_diag_set(d, MT_ERR_INVALID, "unknown control %d", (int)c);
    /* A setting changed while a layer records goes into the layer; while the
     * recording plays, the user takes the model back. */
    record_control_used(w, sc);
    int err = apply(w, sc, tr, ui, e, c, kind, value, d);
    if (!err)
        record_note_ui(w, sc, ui_control_name(c), kind, value);
    return err;
}

static int apply(ecs_world_t *w, const scene_components_t *sc, touch_resource_t *tr, ui_resource_t *ui, ecs_entity_t e,
                 ui_control_t c, int kind, double value, mt_diag_t *d)
{
    switch (c) {
    case UI_CONTROL_ANIMATION:
        tr->animation = toggle(kind, tr->animation);
        if (!tr->animation)
            touch_release_all(w, sc, true);
        return 0;
    case UI_CONTROL_VOLUME: {
        const deform_t *df = ecs_get(w, e, sc->deform);
        int err = deform_set_volume(w, sc, e, toggle(kind, df && df->volume_on), d);
        if (err)
            ui_notice(w, sc, "volume preservation unavailable: %s", d->msg);
        return err;
    }
    case UI_CONTROL_PARTS: {
        parts_t *p = ecs_get(w, e, sc->parts);
        if (!p)
            return mt_diag_set(d, MT_ERR_UNSUPPORTED, "the model has no parts");
        if (kind == REPLAY_VALUE_NUMBER) {
            if (!(value >= PARTITION_K_MIN && value <= PARTITION_K_MAX) || value != floor(value))
                return mt_diag_set(d, MT_ERR_RANGE, "parts %g: expected a whole number %d..%d", value,
                                   PARTITION_K_MIN, PARTITION_K_MAX);
            p->k = (uint32_t)value;
            p->show = true;
        } else {
            p->show = toggle(kind, p->show);
        }
        if (p->show && !p->seg)
            ui_notice(w, sc, "the parts are still being prepared");
        return 0;
    }
    case UI_CONTROL_RESET:
        touch_reset(w, sc);
        return 0;
    case UI_CONTROL_PIN:
        touch_set_pin(w, sc, toggle(kind, tr->pin));
        return 0;
    case UI_CONTROL_NEXT:
        if (ui->model_count < 2)
            return mt_diag_set(d, MT_ERR_UNSUPPORTED, "there is no other model to switch to");
        ui->next_model_requested = true;
        return 0;
    default:
        return mt_diag_set(d, MT_ERR_INVALID, "unknown control %d", (int)c);
    }
}

int ui_command(ecs_world_t *w, const scene_components_t *sc, const char *name, int kind, double value, mt_diag_t *d)
{
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    mt_diag_t local = {{0}};
    if (!d)
        d = &local;
    if (!name)
        return mt_diag_set(d, MT_ERR_INVALID, "no control name");
    if (!strcmp(name, "layer-remove")) {
        if (kind == REPLAY_VALUE_NUMBER && !(value >= 1 && value <= RECORDING_MAX_LAYERS && value == floor(value)))
            return mt_diag_set(d, MT_ERR_RANGE, "layer-remove %g: expected a layer number 1..%u", value,
                               RECORDING_MAX_LAYERS);
        if (kind == REPLAY_VALUE_ON || kind == REPLAY_VALUE_OFF)
            return mt_diag_set(d, MT_ERR_RANGE, "layer-remove takes a layer number or nothing (the newest)");
        return record_layer_remove(w, sc, kind == REPLAY_VALUE_NUMBER ? (int)value - 1 : -1, d);
    }
    /* Two settings without a button: the widget (as a double tap on the
     * model opens and closes it) and whether it follows the model. */
    if (!strcmp(name, "widget") || !strcmp(name, "widget-follow")) {
        if (!tr)
            return mt_diag_set(d, MT_ERR_INVALID, "no model");
        if (kind == REPLAY_VALUE_NUMBER)
            return mt_diag_set(d, MT_ERR_RANGE, "%s takes on or off, not a number", name);
        record_control_used(w, sc);
        bool on = kind != REPLAY_VALUE_OFF;
        if (!strcmp(name, "widget"))
            touch_set_widget(w, sc, kind == REPLAY_VALUE_NONE ? !tr->widget.open : on, 0.5f, 0.5f);
        else
            tr->widget.follows = kind == REPLAY_VALUE_NONE ? !tr->widget.follows : on;
        record_note_ui(w, sc, name, kind, value);
        return 0;
    }
    int c = ui_control_from_name(name);
    if (c < 0)
        return mt_diag_set(d, MT_ERR_INVALID, "no control named '%s'", name);
    return ui_activate(w, sc, (ui_control_t)c, kind, value, d);
}

/* ---- the overlay ----------------------------------------------------------- */

static const char *status_line(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, char *buf, size_t n)
{
    const ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    const touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    const parts_t *p = ecs_get(w, e, sc->parts);
    const deform_t *df = ecs_get(w, e, sc->deform);
    if (ui->notice_left > 0.0 && ui->notice[0])
        return ui->notice;
    const record_resource_t *rec = ecs_singleton_get(w, sc->record);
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
    if (p && p->pending && p->show)
        what = "Preparing the parts...";
    else if (tr->widget.open)
        what = "Widget: inner circle turns, ring moves, strip moves nearer/farther. Double tap to close.";
    else if (tr->animation)
        what = "Animation: touch the model and drag. Double tap the model for the widget.";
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
static void ui_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    render_resource_t *rr = ecs_singleton_get(w, sc->render);
    const touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    if (!ui || !tr)
        return;
    if (ui->notice_left > 0.0)
        ui->notice_left -= dt;
    uint32_t width = rr ? rr->width : 0, height = rr ? rr->height : 0;
    if (rr && rr->renderer)
        render_size(rr->renderer, &width, &height);
    if (width && height && (width != ui->width || height != ui->height)) {
        ui_layout_compute(&ui->layout, width, height);
        ui->width = width;
        ui->height = height;
    }
    ecs_entity_t e = model_of(w, sc);
    const parts_t *p = ecs_is_alive(w, e) ? ecs_get(w, e, sc->parts) : NULL;
    const deform_t *df = ecs_is_alive(w, e) ? ecs_get(w, e, sc->deform) : NULL;
    const record_resource_t *rec = ecs_singleton_get(w, sc->record);
    bool have_rec = rec && (rec->rec.layer_count > 0 || rec->taking);
    ui->enabled[UI_CONTROL_PARTS] = p != NULL;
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
    const mesh_component_t *mc = ecs_get(w, e, sc->mesh);
    const transform_t *tf = ecs_get(w, e, sc->transform);
    /* Paused, the picture is a frozen frame: the live handles are not in it. */
    if (rr->have_view && mc && tf && !(rec && rec->mode == RECORD_PAUSED)) {
        for (uint32_t i = 0; i < DEFORM_MAX_HANDLES; i++)
            if (tr->loose[i].active && tr->loose[i].pinned)
                draw_handle(&ui->draw, rr, mc, tf, tr->loose[i].vertex, true, width, height);
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
            if (tr->slots[s].grabbed)
                draw_handle(&ui->draw, rr, mc, tf, tr->slots[s].vertex, false, width, height);
    }
    if (tr->widget.open)
        draw_widget(&ui->draw, tr, width, height);
    if (!ui->hidden) {
        char buf[256];
        ui_controls_state_t st = {.parts_k = p ? p->k : 7, .parts_pending = p && p->pending,
                                  .status = status_line(w, sc, e, buf, sizeof buf)};
        memcpy(st.enabled, ui->enabled, sizeof st.enabled);
        st.on[UI_CONTROL_ANIMATION] = tr->animation;
        st.on[UI_CONTROL_VOLUME] = df && df->volume_on;
        st.on[UI_CONTROL_PIN] = tr->pin;
        st.on[UI_CONTROL_PARTS] = p && p->show;
        st.on[UI_CONTROL_RECORD] = rec && rec->taking;
        st.on[UI_CONTROL_PLAY] = rec && rec->rec.layer_count > 0 &&
                                 (rec->mode == RECORD_PLAYING || rec->mode == RECORD_SEEKING);
        ui_controls_draw(&ui->draw, &ui->layout, &st);
        if (have_rec)
            draw_timeline(&ui->draw, rec, &ui->layout, width, height);
    }
    render_set_overlay(rr->renderer, ui->draw.v, ui->draw.count);
}

static void release_ui(ecs_world_t *w, const scene_components_t *sc)
{
    ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    if (ui)
        ui_draw_free(&ui->draw);
}

void scene_release_ui(ecs_world_t *w, const scene_components_t *sc) { release_ui(w, sc); }

int scene_register_ui(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(ui_resource_t), &sc->ui)))
        return mt_diag_set(d, err, "cannot register the ui resource: %s", ecs_last_error_msg(w));
    ui_resource_t *ui = ecs_singleton_add(w, sc->ui);
    if (!ui || ui_draw_init(&ui->draw, 0))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the ui resource");
    for (int c = 0; c < UI_CONTROL_COUNT; c++)
        ui->enabled[c] = true;
    ui->allowed = (1u << UI_CONTROL_COUNT) - 1u;
    ui->enabled[UI_CONTROL_RECORD] = ui->enabled[UI_CONTROL_PLAY] = ui->enabled[UI_CONTROL_EXPORT] = false;
    ui->model_count = 1;
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "ui", .phase = ECS_PHASE_RENDER,
                                                           .fn = ui_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the ui system: %s", ecs_last_error_msg(w));
    return 0;
}
