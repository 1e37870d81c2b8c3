/* Scene systems: spawning the model entity, the turntable and the render system. */
#include "systems/components.h"

#include "core/log.h"
#include "mesh/bvh.h"
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

bool scene_find_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t *e, mesh_component_t **mc,
                      transform_t **tf)
{
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->mesh, sc->transform}}, &it);
    bool found = ecs_iter_next(&it);
    if (found) {
        *e = it.entity;
        *mc = it.fields[0];
        *tf = it.fields[1];
    }
    ecs_iter_fini(&it);
    return found;
}

transform_t transform_identity(void)
{
    return (transform_t){.model = m4_identity(), .rotation = {0.0f, 0.0f, 0.0f, 1.0f}, .scale = 1.0f};
}

void transform_compose(transform_t *t, const float bmin[3], const float bmax[3])
{
    vec3_t c = v3(0.5f * (bmin[0] + bmax[0]), 0.5f * (bmin[1] + bmax[1]), 0.5f * (bmin[2] + bmax[2]));
    float s = t->scale > 0.0f && isfinite(t->scale) ? t->scale : 1.0f;
    mat4_t r = arcball_quat_to_mat4(arcball_quat_normalize(t->rotation));
    t->model = m4_mul(m4_translate(v3_add(t->translation, c)),
                      m4_mul(r, m4_mul(m4_scale(s), m4_translate(v3_scale(c, -1)))));
}

/* Turntable (phase WIDGET): spins the model about the vertical axis through
 * its box centre until someone touches the table. */
static void turntable_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    const touch_resource_t *touch = ecs_singleton_get(w, sc->touch);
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
        transform_compose(tr, mc->bmin, mc->bmax);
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

/* Uploads colours when the part view, k, the segmentation or the bound ROIs
 * changed (an event, not every frame). */
static int update_colors(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, const mesh_component_t *mc,
                         render_resource_t *rr)
{
    parts_t *p = ecs_get(w, e, sc->parts);
    const deform_t *df = ecs_get(w, e, sc->deform);
    uint32_t want_k = p && p->show && p->seg ? p->k : 0;
    uint32_t want_roi = df ? deform_bound_generation(df) : 0;
    if (want_k == rr->shown_k && want_roi == rr->shown_roi)
        return 0;
    uint32_t n = mc->rest.vertex_count;
    if (!want_k && !want_roi) {
        int err = render_set_colors(rr->renderer, NULL);
        if (!err)
            rr->shown_k = rr->shown_roi = 0;
        return err;
    }
    if (!rr->rgb)
        rr->rgb = malloc(sizeof(float) * 3 * (n ? n : 1));
    if (!rr->roi_mask)
        rr->roi_mask = malloc(n ? n : 1);
    if (!rr->rgb || !rr->roi_mask)
        return MT_ERR_NOMEM;
    if (want_k) {
        const partition_result_t *res = segment_result(p->seg, want_k);
        float *part_rgb = malloc(sizeof(float) * 3 * (res->part_count ? res->part_count : 1));
        if (!part_rgb)
            return MT_ERR_NOMEM;
        segment_part_colors(res, part_rgb);
        for (uint32_t i = 0; i < n; i++) {
            uint32_t part = res->part_of_vertex[mc->topology.weld[i]];
            for (int c = 0; c < 3; c++)
                rr->rgb[3 * i + c] = part == MESH_NONE ? 0.5f : part_rgb[3 * part + c];
        }
        free(part_rgb);
    } else {
        for (uint32_t i = 0; i < 3 * n; i++)
            rr->rgb[i] = 1.0f;
    }
    if (want_roi && deform_roi_mask(df, mc, rr->roi_mask)) {
        for (uint32_t i = 0; i < n; i++) {
            if (!rr->roi_mask[i])
                continue;
            const float *h = rr->roi_mask[i] == 1 ? ROI_MOVING_RGB : ROI_RING_RGB;
            float a = rr->roi_mask[i] == 1 ? ROI_MOVING_MIX : ROI_RING_MIX;
            for (int c = 0; c < 3; c++)
                rr->rgb[3 * i + c] += a * (h[c] - rr->rgb[3 * i + c]);
        }
    }
    int err = render_set_colors(rr->renderer, rr->rgb);
    if (!err) {
        rr->shown_k = want_k;
        rr->shown_roi = want_roi;
    }
    return err;
}

/* Render (phase RENDER): uploads changed positions, draws the model, and in
 * headless capture mode writes the frame as DIR/frame_NNNN.png. */
static void render_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    render_resource_t *rr = ecs_singleton_get(w, sc->render);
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
            err = render_set_mesh(rr->renderer, mc->current, mc->rest.faces, mc->rest.vertex_count,
                                  mc->rest.face_count);
            mc->uploaded = err == 0;
            mc->positions_dirty = false;
        } else if (mc->positions_dirty) {
            err = render_update_positions(rr->renderer, mc->current);
            mc->positions_dirty = false;
        }
        if (!err)
            err = update_colors(w, sc, it.entity, mc, rr);
        if (err) {
            render_fail(rr, err, "cannot upload the mesh to the renderer");
            continue;
        }
        uint32_t width, height;
        render_size(rr->renderer, &width, &height);
        render_view_default(&view, mc->bmin, mc->bmax, width ? width : 1, height ? height : 1);
        /* The model is framed in the space above the control bar. */
        const ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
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
    render_resource_t *rr = ecs_singleton_get(w, sc->render);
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
    ui_resource_t *ui = ecs_singleton_get(w, sc->ui);
    if (ui)
        ui->atlas_uploaded = false;
    MT_WARN("render", "the renderer was made again after a failure (%u so far)", rr->recoveries);
    return 0;
}

int scene_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err = scene_register_parts(w, sc, d);
    if (!err)
        err = scene_register_deform(w, sc, d);
    if (!err)
        err = scene_register_touch(w, sc, d);
    if (!err)
        err = scene_register_ui(w, sc, d);
    if (!err)
        err = scene_register_kiosk(w, sc, d); /* before the recorder: it drives Play */
    if (!err)
        err = scene_register_record(w, sc, d);
    if (err)
        return err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(transform_t), &sc->transform)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(mesh_component_t), &sc->mesh)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(turntable_t), &sc->turntable)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(render_resource_t), &sc->render)))
        return mt_diag_set(d, err, "cannot register the scene components: %s", ecs_last_error_msg(w));
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "turntable", .phase = ECS_PHASE_WIDGET,
                                                           .fn = turntable_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "render", .phase = ECS_PHASE_RENDER,
                                                           .fn = render_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the scene systems: %s", ecs_last_error_msg(w));
    return 0;
}

ecs_entity_t scene_spawn_model(ecs_world_t *w, const scene_components_t *sc, mesh_t *m,
                               float turntable_speed, mt_diag_t *d)
{
    mesh_component_t mc = {0};
    int err = mesh_topology_build(m, &mc.topology);
    mc.current = err ? NULL : malloc(sizeof(float) * 3 * (m->vertex_count ? m->vertex_count : 1));
    if (err || !mc.current) {
        mesh_topology_free(&mc.topology);
        free(mc.current);
        mesh_free(m);
        mt_diag_set(d, err ? err : MT_ERR_NOMEM, "cannot prepare the model: %s",
                    mt_strerror(err ? err : MT_ERR_NOMEM));
        return ECS_ENTITY_NULL;
    }
    memcpy(mc.current, m->positions, sizeof(float) * 3 * m->vertex_count);
    mesh_bbox(m->positions, m->vertex_count, mc.bmin, mc.bmax);
    mc.rest = *m;
    memset(m, 0, sizeof *m);

    ecs_entity_t e = ecs_create(w);
    transform_t tr = transform_identity();
    turntable_t tt = {0.0f, turntable_speed};
    if (!ecs_is_alive(w, e) || ecs_set(w, e, sc->transform, &tr, sizeof tr) ||
        ecs_set(w, e, sc->mesh, &mc, sizeof mc) ||
        (turntable_speed != 0.0f && ecs_set(w, e, sc->turntable, &tt, sizeof tt)) ||
        !ecs_add(w, e, sc->deform)) {
        mt_diag_set(d, MT_ERR_NOMEM, "cannot create the model entity: %s", ecs_last_error_msg(w));
        mesh_topology_free(&mc.topology);
        free(mc.current);
        mesh_free(&mc.rest);
        if (ecs_is_alive(w, e)) {
            ecs_remove(w, e, sc->mesh);
            ecs_destroy(w, e);
        }
        return ECS_ENTITY_NULL;
    }
    return e;
}

static void free_mesh_component(mesh_component_t *mc)
{
    mesh_topology_free(&mc->topology);
    free(mc->current);
    mc->current = NULL;
    mesh_free(&mc->rest);
}

static void free_parts(parts_t *p)
{
    segmentation_free(p->seg);
    free(p->seg);
    p->seg = NULL;
}

void scene_despawn_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e)
{
    if (!ecs_is_alive(w, e))
        return;
    touch_resource_t *tr = ecs_singleton_get(w, sc->touch);
    if (tr) {
        bvh_destroy((bvh_t **)&tr->bvh);
        memset(tr->slots, 0, sizeof tr->slots);
        memset(tr->loose, 0, sizeof tr->loose);
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
            tr->slots[s].control = -1;
        tr->widget.open = false;
    }
    render_resource_t *rr = ecs_singleton_get(w, sc->render);
    if (rr) {
        free(rr->rgb);
        free(rr->roi_mask);
        rr->rgb = NULL;
        rr->roi_mask = NULL;
        rr->shown_k = rr->shown_roi = 0;
        rr->have_view = false;
    }
    deform_t *df = ecs_get(w, e, sc->deform);
    if (df)
        deform_free(df);
    parts_t *p = ecs_get(w, e, sc->parts);
    if (p)
        free_parts(p);
    mesh_component_t *mc = ecs_get(w, e, sc->mesh);
    if (mc)
        free_mesh_component(mc);
    ecs_destroy(w, e);
}

static void release_mesh(ecs_iter_t *it, void *user)
{
    (void)user;
    free_mesh_component(it->fields[0]);
}

static void release_parts(ecs_iter_t *it, void *user)
{
    (void)user;
    free_parts(it->fields[0]);
}

void scene_release(ecs_world_t *w, const scene_components_t *sc)
{
    render_resource_t *rr = ecs_singleton_get(w, sc->render);
    if (rr) {
        free(rr->rgb);
        free(rr->roi_mask);
        rr->rgb = NULL;
        rr->roi_mask = NULL;
    }
    scene_release_record(w, sc);
    scene_release_ui(w, sc);
    scene_release_touch(w, sc);
    scene_release_deform(w, sc);
    ecs_query_each(w, &(ecs_query_desc_t){.with = {sc->parts}}, release_parts, NULL);
    ecs_query_each(w, &(ecs_query_desc_t){.with = {sc->mesh}}, release_mesh, NULL);
}
