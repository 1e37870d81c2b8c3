/* Scene systems: the turntable and the render system (the model's tint, upload, draw, capture). */
#include "systems/scene.h"

#include "core/log.h"
#include "render/render.h"
#include "systems/deform.h"
#include "systems/touch.h"
#include "systems/world.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Turntable (phase PLACEMENT): spins the model about the vertical axis through
 * its box centre until someone touches the table. */
static void turntable_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    const touch_resource_t *touch = world_resource(w, sc->touch);
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->turntable, sc->transform, sc->mesh}}, &it);
    while (ecs_iter_next(&it)) {
        turntable_t *tt = it.fields[0];
        transform_t *tr = it.fields[1];
        const mesh_component_t *mc = it.fields[2];
        if (touch && touch->touched)
            continue;
        /* Absolute, from the angle, so that turning never drifts; the first
         * touch leaves the rotation where it is. */
        tt->angle = fmodf(tt->angle + tt->speed * (float)dt, 6.28318531f);
        float h = 0.5f * tt->angle;
        tr->rotation = (quat_t){0.0f, sinf(h), 0.0f, cosf(h)};
        transform_compose(tr, mc);
    }
}

static void render_fail(render_resource_t *rr, int err, const char *msg)
{
    if (rr->error)
        return;
    rr->error = err;
    snprintf(rr->error_msg, sizeof rr->error_msg, "%s", msg);
}

/* Colours of the bound ROIs (DESIGN §7 "ROI highlight"): the moving
 * vertices warm, the fixed ring cool, blended over the part colours. */
static const float ROI_MOVING_RGB[3] = {1.0f, 0.62f, 0.22f};
static const float ROI_RING_RGB[3] = {0.30f, 0.70f, 1.0f};
#define ROI_MOVING_MIX 0.45f
#define ROI_RING_MIX 0.65f

/* Over a texture or vertex colours, the part colours cover this much of the
 * surface: the parts read at a glance and the texture still shows through. */
#define PART_TINT_MIX 0.55f

/* Uploads the tint when the part view, k, the segmentation, the bound ROIs
 * or the plain view changed (an event, not every frame). A model without an
 * appearance (white clay) is tinted fully, as before there were materials;
 * a textured or coloured one is tinted partly, so the texture shows through. */
static int update_tint(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, const mesh_component_t *mc,
                       render_resource_t *rr)
{
    parts_t *p = world_get(w, e, sc->parts);
    const deform_t *df = world_get(w, e, sc->deform);
    uint32_t want_k = p && p->show && p->seg ? p->k + 1 : 0; /* k + 1: PARTITION_K_AUTO is 0 */
    uint32_t want_roi = df ? df->roi_generation : 0;
    uint32_t want_edits = p ? p->edit_generation : 0;
    if (want_k == rr->shown_k && want_roi == rr->shown_roi && rr->plain == rr->shown_plain &&
        (!want_k || want_edits == rr->shown_edits))
        return 0;
    render_set_plain(rr->renderer, rr->plain);
    uint32_t n = mc->rest.vertex_count;
    if (!want_k && !want_roi) {
        int err = render_set_tint(rr->renderer, NULL);
        if (!err) {
            rr->shown_k = rr->shown_roi = 0;
            rr->shown_plain = rr->plain;
        }
        return err;
    }
    if (!rr->rgba)
        rr->rgba = malloc(sizeof(float) * 4 * (n ? n : 1));
    if (!rr->rgba)
        return MT_ERR_NOMEM;
    bool look = !rr->plain && mesh_has_appearance(&mc->rest);
    if (want_k) {
        const partition_result_t *res = segment_result(p->seg, want_k - 1);
        float *part_rgb = malloc(sizeof(float) * 3 * (res->part_count ? res->part_count : 1));
        if (!part_rgb)
            return MT_ERR_NOMEM;
        segment_part_colors(res, part_rgb);
        for (uint32_t i = 0; i < n; i++) {
            uint32_t part = res->part_of_vertex[mc->topology.weld[i]];
            for (int c = 0; c < 3; c++)
                rr->rgba[4 * i + c] = part == MESH_NONE ? 0.5f : part_rgb[3 * part + c];
            rr->rgba[4 * i + 3] = look ? PART_TINT_MIX : 1.0f;
        }
        free(part_rgb);
    } else {
        /* No parts: white, which replaces nothing on clay and nothing on a texture (a = 0). */
        for (uint32_t i = 0; i < n; i++) {
            rr->rgba[4 * i] = rr->rgba[4 * i + 1] = rr->rgba[4 * i + 2] = 1.0f;
            rr->rgba[4 * i + 3] = look ? 0.0f : 1.0f;
        }
    }
    const uint8_t *mask = want_roi ? df->roi_mask : NULL; /* the deform system's, for its roi_generation */
    if (mask) {
        for (uint32_t i = 0; i < n; i++) {
            if (!mask[i])
                continue;
            const float *h = mask[i] == 1 ? ROI_MOVING_RGB : ROI_RING_RGB;
            float a = mask[i] == 1 ? ROI_MOVING_MIX : ROI_RING_MIX;
            float *t = rr->rgba + 4 * i;
            if (look && t[3] == 0.0f) {
                /* Over the texture itself: the highlight colour, partly. */
                memcpy(t, h, sizeof(float) * 3);
                t[3] = a;
                continue;
            }
            for (int c = 0; c < 3; c++)
                t[c] += a * (h[c] - t[c]);
            if (look)
                t[3] = t[3] > a ? t[3] : a;
        }
    }
    int err = render_set_tint(rr->renderer, rr->rgba);
    if (!err) {
        rr->shown_k = want_k;
        rr->shown_edits = want_edits;
        rr->shown_roi = want_roi;
        rr->shown_plain = rr->plain;
    }
    return err;
}

/* Render (phase RENDER): uploads changed positions, draws the model, and in
 * headless capture mode writes the frame as DIR/frame_NNNN.png. */
static void render_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    render_resource_t *rr = world_resource(w, sc->render);
    if (!rr || !rr->renderer || rr->error)
        return;
    render_view_t view;
    bool have_view = false;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->mesh, sc->transform}}, &it);
    while (ecs_iter_next(&it)) {
        mesh_component_t *mc = it.fields[0];
        const transform_t *tr = it.fields[1];
        int err = 0;
        if (!mc->uploaded) {
            /* As authored: split vertices at UV seams, smoothing groups,
             * materials and textures; back faces culled on closed meshes. */
            mt_diag_t d = {{0}};
            err = render_set_model(rr->renderer, &mc->rest, &mc->topology, mc->current, &d);
            if (err)
                MT_ERROR("render", "%s", d.msg);
            mc->uploaded = err == 0;
            mc->positions_dirty = false;
            rr->shown_k = rr->shown_roi = 0;
            rr->shown_plain = !rr->plain; /* a fresh mesh has no tint: make it */
        } else if (mc->positions_dirty) {
            err = render_update_positions(rr->renderer, mc->current);
            mc->positions_dirty = false;
        }
        if (!err)
            err = update_tint(w, sc, it.entity, mc, rr);
        if (err) {
            render_fail(rr, err, "cannot upload the mesh to the renderer");
            continue;
        }
        uint32_t width, height;
        render_size(rr->renderer, &width, &height);
        render_view_default_facing(&view, mc->view_bmin, mc->view_bmax, width ? width : 1, height ? height : 1,
                                   mc->front_pz);
        /* The model is framed in the space above the control bar. */
        const ui_resource_t *ui = world_resource(w, sc->ui);
        if (ui && !ui->hidden && ui->height == height && ui->layout.bar.h > 0.0f)
            render_view_inset(&view, height, 0.0f, (float)height - ui->layout.bar.y);
        view.model = tr->model;
        have_view = true;
        rr->view = view;
        rr->have_view = true;
    }
    if (!have_view)
        return;
    int err = render_frame(rr->renderer, &view);
    if (err) {
        render_fail(rr, err, "rendering a frame failed (see the log above)");
        return;
    }
    if (rr->capture_dir) {
        char path[4096];
        snprintf(path, sizeof path, "%s/frame_%04u.png", rr->capture_dir, rr->captured);
        mt_diag_t d = {{0}};
        err = render_capture_png(rr->renderer, path, &d);
        if (err)
            render_fail(rr, err, d.msg);
        else
            rr->captured++;
    }
}

static void mark_not_uploaded(ecs_iter_t *it, void *user)
{
    (void)user;
    mesh_component_t *mc = it->fields[0];
    mc->uploaded = false;
}

int scene_render_recover(ecs_world_t *w, const scene_components_t *sc, mt_diag_t *d)
{
    render_resource_t *rr = world_resource(w, sc->render);
    if (!rr)
        return mt_diag_set(d, MT_ERR_INVALID, "no renderer to recover");
    render_destroy(&rr->renderer);
    int err = render_create(&rr->desc, &rr->renderer, d);
    if (err)
        return err;
    render_resize(rr->renderer, rr->width, rr->height);
    ecs_query_each(w, &(ecs_query_desc_t){.with = {sc->mesh}}, mark_not_uploaded, NULL);
    rr->shown_k = rr->shown_roi = 0;
    rr->error = 0;
    rr->error_msg[0] = 0;
    rr->recoveries++;
    ui_resource_t *ui = world_resource(w, sc->ui);
    if (ui)
        ui->atlas_uploaded = false;
    MT_WARN("render", "the renderer was made again after a failure (%u so far)", rr->recoveries);
    return 0;
}

/* The model goes: its tint and the camera that framed it go too. */
static void forget_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)e;
    (void)value;
    render_resource_t *rr = world_resource(w, sc->render);
    if (!rr)
        return;
    free(rr->rgba);
    rr->rgba = NULL;
    rr->shown_k = rr->shown_roi = 0;
    rr->have_view = false;
}

static void release_render(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    render_resource_t *rr = value;
    free(rr->rgba);
    rr->rgba = NULL;
}

int scene_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = world_on_remove(w, sc, sc->mesh, forget_model)) ||
        (err = world_on_remove(w, sc, sc->render, release_render)))
        return mt_diag_set(d, err, "cannot register the scene's hooks");
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "turntable", .phase = ECS_PHASE_PLACEMENT,
                                                           .fn = turntable_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "render", .phase = ECS_PHASE_RENDER,
                                                           .fn = render_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the scene systems: %s", ecs_last_error_msg(w));
    return 0;
}
