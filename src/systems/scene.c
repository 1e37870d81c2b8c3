/* Scene systems: spawning the model entity, the turntable and the render system. */
#include "systems/components.h"

#include "core/log.h"
#include "render/render.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Turntable (phase WIDGET): model = T(c) · R_y(angle) · T(−c), c = box centre. */
static void turntable_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->turntable, sc->transform, sc->mesh}}, &it);
    while (ecs_iter_next(&it)) {
        turntable_t *tt = it.fields[0];
        transform_t *tr = it.fields[1];
        const mesh_component_t *mc = it.fields[2];
        tt->angle = fmodf(tt->angle + tt->speed * (float)dt, 6.28318531f);
        vec3_t c = v3(0.5f * (mc->bmin[0] + mc->bmax[0]), 0.5f * (mc->bmin[1] + mc->bmax[1]),
                      0.5f * (mc->bmin[2] + mc->bmax[2]));
        tr->model = m4_mul(m4_translate(c),
                           m4_mul(m4_rotate(v3(0, 1, 0), tt->angle), m4_translate(v3_scale(c, -1))));
    }
}

static void render_fail(render_resource_t *rr, int err, const char *msg)
{
    if (rr->error)
        return;
    rr->error = err;
    snprintf(rr->error_msg, sizeof rr->error_msg, "%s", msg);
}

/* Uploads part colours when the part view, k or the segmentation changed
 * (an event, not every frame). */
static int update_part_colors(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e,
                              const mesh_component_t *mc, render_t *r)
{
    parts_t *p = ecs_get(w, e, sc->parts);
    if (!p)
        return 0;
    uint32_t want = p->show && p->seg ? p->k : 0;
    if (want == p->shown_k)
        return 0;
    int err;
    if (want) {
        const partition_result_t *res = segment_result(p->seg, want);
        float *part_rgb = malloc(sizeof(float) * 3 * (res->part_count ? res->part_count : 1));
        if (!part_rgb)
            return MT_ERR_NOMEM;
        segment_part_colors(res, part_rgb);
        for (uint32_t i = 0; i < mc->rest.vertex_count; i++) {
            uint32_t part = res->part_of_vertex[mc->topology.weld[i]];
            for (int c = 0; c < 3; c++)
                p->rgb[3 * i + c] = part == MESH_NONE ? 0.5f : part_rgb[3 * part + c];
        }
        free(part_rgb);
        err = render_set_colors(r, p->rgb);
    } else {
        err = render_set_colors(r, NULL);
    }
    if (!err)
        p->shown_k = want;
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
            err = update_part_colors(w, sc, it.entity, mc, rr->renderer);
        if (err) {
            render_fail(rr, err, "cannot upload the mesh to the renderer");
            continue;
        }
        uint32_t width, height;
        render_size(rr->renderer, &width, &height);
        render_view_default(&view, mc->bmin, mc->bmax, width ? width : 1, height ? height : 1);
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

int scene_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err = scene_register_parts(w, sc, d);
    if (!err)
        err = scene_register_deform(w, sc, d);
    if (!err)
        err = scene_register_touch(w, sc, d);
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
    transform_t tr = {m4_identity()};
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

static void release_mesh(ecs_iter_t *it, void *user)
{
    (void)user;
    mesh_component_t *mc = it->fields[0];
    mesh_topology_free(&mc->topology);
    free(mc->current);
    mc->current = NULL;
    mesh_free(&mc->rest);
}

static void release_parts(ecs_iter_t *it, void *user)
{
    (void)user;
    parts_t *p = it->fields[0];
    segmentation_free(p->seg);
    free(p->seg);
    free(p->rgb);
    p->seg = NULL;
    p->rgb = NULL;
}

void scene_release(ecs_world_t *w, const scene_components_t *sc)
{
    scene_release_touch(w, sc);
    scene_release_deform(w, sc);
    ecs_query_each(w, &(ecs_query_desc_t){.with = {sc->parts}}, release_parts, NULL);
    ecs_query_each(w, &(ecs_query_desc_t){.with = {sc->mesh}}, release_mesh, NULL);
}
