/* Record system: the timeline above the bar (its layout for the frame's hit tests, scrubbing, its buttons). */
#include "systems/record_internal.h"

/* The timeline's geometry for every hit test of this frame (the touch
 * system's too: a finger that lands on it is the recorder's). */
void record__timeline_layout(ecs_world_t *w, const scene_components_t *sc, const record_resource_t *r)
{
    ui_resource_t *ui = world_resource(w, sc->ui);
    if (!ui)
        return;
    if (!ui->hidden && (r->rec.layer_count > 0 || r->taking))
        ui_timeline_layout(&ui->timeline, &ui->layout, ui->width, ui->height);
    else
        ui->timeline = (ui_timeline_layout_t){0};
}

/* A finger on the track at pixel column `px`: pause there and show the
 * stored frame of that time. */
void record__scrub(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, float px)
{
    record_state_t *st = r->st;
    const ui_resource_t *ui = world_resource(w, sc->ui);
    if (r->taking) {
        notice_post(w, sc, "Recording: tap Record to stop before scrubbing");
        return;
    }
    if (r->rec.layer_count == 0 || !ui)
        return;
    if (r->mode == RECORD_PLAYING || r->mode == RECORD_SEEKING)
        record__pause_at(w, sc, r);
    else if (r->mode == RECORD_IDLE) {
        record__freeze_current(w, sc, st);
        st->cancel_injected = true;
        r->mode = RECORD_PAUSED;
    }
    double len = recording_end_ms(&r->rec) - RECORDING_LEAD_MS;
    r->playhead_ms = RECORDING_LEAD_MS + 1000.0 * ui_timeline_time_at(&ui->timeline, px, len / 1000.0);
    record__freeze_stored(st, r->playhead_ms);
}

/* A tap on the timeline's Play (the next frame, as a tap on the bar's) or
 * its remove-the-newest-layer button (at once). */
void record__timeline_tap(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r, int part)
{
    if (part == UI_TIMELINE_PLAY)
        record__request(r->st, UI_CONTROL_PLAY, REPLAY_VALUE_NONE);
    else if (part == UI_TIMELINE_REMOVE) {
        mt_diag_t d = {{0}};
        record__layer_remove(w, sc, r, -1, &d);
    }
}
