/* The world's shared components and the helpers every system may call (this file registers no system and calls none). */
#include "systems/world.h"

#include "anim/recording.h"
#include "core/log.h"
#include "input/arcball.h"
#include "input/event_queue.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define WORLD_HOOKS_MAX 32u

/* The remove hooks (world_on_remove), in registration order. */
typedef struct world_hooks {
    struct {
        ecs_comp_t comp;
        world_remove_fn fn;
    } hook[WORLD_HOOKS_MAX];
    uint32_t count;
} world_hooks_t;

/* ---- registration and release ------------------------------------------------------------ */

static void free_mesh(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    mesh_component_t *mc = value;
    mesh_topology_free(&mc->topology);
    free(mc->current);
    mc->current = NULL;
    mesh_free(&mc->rest);
}

static void free_parts(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    parts_t *p = value;
    segmentation_free(p->seg);
    free(p->seg);
    p->seg = NULL;
}

int world_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    *sc = (scene_components_t){0};
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(world_hooks_t), &sc->hooks)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(transform_t), &sc->transform)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(mesh_component_t), &sc->mesh)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(parts_t), &sc->parts)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(turntable_t), &sc->turntable)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(handle_t), &sc->handle)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(render_resource_t), &sc->render)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(jobs_resource_t), &sc->jobs)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(input_queue_t), &sc->input)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(notice_t), &sc->notice)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(ui_resource_t), &sc->ui)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(control_queue_t), &sc->controls)))
        return mt_diag_set(d, err, "cannot register the world's components: %s", ecs_last_error_msg(w));
    ui_resource_t *ui = ecs_singleton_add(w, sc->ui);
    control_queue_t *q = ecs_singleton_add(w, sc->controls);
    if (!ecs_singleton_add(w, sc->hooks) || !ecs_singleton_add(w, sc->input) || !ecs_singleton_add(w, sc->notice) ||
        !ui || !q)
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the world's resources");
    for (int c = 0; c < UI_CONTROL_COUNT; c++)
        ui->enabled[c] = true;
    ui->allowed = (1u << UI_CONTROL_COUNT) - 1u;
    ui->enabled[UI_CONTROL_RECORD] = ui->enabled[UI_CONTROL_PLAY] = ui->enabled[UI_CONTROL_EXPORT] = false;
    ui->model_count = 1;
    q->next_id = 1;
    if ((err = world_on_remove(w, sc, sc->mesh, free_mesh)) || (err = world_on_remove(w, sc, sc->parts, free_parts)))
        return mt_diag_set(d, err, "cannot register the world's remove hooks");
    return 0;
}

int world_on_remove(ecs_world_t *w, const scene_components_t *sc, ecs_comp_t c, world_remove_fn fn)
{
    world_hooks_t *h = world_resource(w, sc->hooks);
    if (!h || !c.id || !fn)
        return MT_ERR_INVALID;
    if (h->count == WORLD_HOOKS_MAX)
        return MT_ERR_LIMIT;
    h->hook[h->count].comp = c;
    h->hook[h->count++].fn = fn;
    return 0;
}

void world_release(ecs_world_t *w, const scene_components_t *sc)
{
    world_hooks_t *h = world_resource(w, sc->hooks);
    if (!h)
        return;
    for (uint32_t i = h->count; i-- > 0;) {
        ecs_iter_t it;
        ecs_query_iter(w, &(ecs_query_desc_t){.with = {h->hook[i].comp}}, &it);
        while (ecs_iter_next(&it))
            h->hook[i].fn(w, sc, it.entity, it.fields[0]);
    }
    h->count = 0;
}

/* ---- the model ---------------------------------------------------------------------------- */

transform_t transform_identity(void)
{
    return (transform_t){.model = m4_identity(), .rotation = {0.0f, 0.0f, 0.0f, 1.0f}, .scale = 1.0f};
}

void transform_compose(transform_t *t, const mesh_component_t *mc)
{
    const float *bmin = mc->bmin, *bmax = mc->bmax;
    vec3_t c = v3(0.5f * (bmin[0] + bmax[0]), 0.5f * (bmin[1] + bmax[1]), 0.5f * (bmin[2] + bmax[2]));
    float s = t->scale > 0.0f && isfinite(t->scale) ? t->scale : 1.0f;
    /* The user's rotation after the upright one: the turntable and the
     * orbit turn the model about the world's vertical, the file's up axis. */
    quat_t q = arcball_quat_mul(arcball_quat_normalize(t->rotation), mc->upright);
    mat4_t r = arcball_quat_to_mat4(arcball_quat_normalize(q));
    t->model = m4_mul(m4_translate(v3_add(t->translation, c)),
                      m4_mul(r, m4_mul(m4_scale(s), m4_translate(v3_scale(c, -1)))));
}

/* The rest box stood up about its centre: exact for the signed permutations of mesh_up_rotation. */
static void upright_box(mesh_component_t *mc, mesh_up_t up)
{
    float r[9], q[4];
    mesh_up_rotation(up, r, q);
    mc->upright = (quat_t){q[0], q[1], q[2], q[3]};
    for (int i = 0; i < 3; i++) {
        float c = 0.5f * (mc->bmin[i] + mc->bmax[i]), h = 0.0f;
        /* Row i of r applied to the half extents, in absolute value. */
        for (int k = 0; k < 3; k++)
            h += fabsf(r[k * 3 + i]) * 0.5f * (mc->bmax[k] - mc->bmin[k]);
        mc->view_bmin[i] = c - h;
        mc->view_bmax[i] = c + h;
    }
}

int world_model_set_up(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, mesh_up_t up)
{
    mesh_component_t *mc = world_get(w, e, sc->mesh);
    transform_t *tf = world_get(w, e, sc->transform);
    if (!mc || !tf || (unsigned)up >= MESH_UP_COUNT)
        return MT_ERR_INVALID;
    int err = 0;
    if (mc->rest.y_up_by_format && up != MESH_UP_POS_Y) {
        MT_WARN("scene", "the model is glTF, +Y up by its specification: --up %s does not apply", mesh_up_name(up));
        up = MESH_UP_POS_Y;
        err = MT_ERR_UNSUPPORTED;
    }
    upright_box(mc, up);
    mc->front_pz = mc->rest.y_up_by_format || up != MESH_UP_POS_Y;
    transform_compose(tf, mc);
    return err;
}

bool world_find_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t *e, mesh_component_t **mc,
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

ecs_entity_t world_spawn_model(ecs_world_t *w, const scene_components_t *sc, mesh_t *m, float turntable_speed,
                               mt_diag_t *d)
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
    upright_box(&mc, MESH_UP_POS_Y);
    mc.front_pz = m->y_up_by_format; /* glTF 2.0 §3.4: the front faces +Z */
    mc.rest = *m;
    memset(m, 0, sizeof *m);

    ecs_entity_t e = ecs_create(w);
    transform_t tr = transform_identity();
    turntable_t tt = {0.0f, turntable_speed};
    if (!ecs_is_alive(w, e) || ecs_set(w, e, sc->transform, &tr, sizeof tr) ||
        ecs_set(w, e, sc->mesh, &mc, sizeof mc) ||
        (turntable_speed != 0.0f && ecs_set(w, e, sc->turntable, &tt, sizeof tt)) ||
        (sc->deform.id && !ecs_add(w, e, sc->deform))) {
        mt_diag_set(d, MT_ERR_NOMEM, "cannot create the model entity: %s", ecs_last_error_msg(w));
        free_mesh(w, sc, e, &mc);
        if (ecs_is_alive(w, e)) {
            ecs_remove(w, e, sc->mesh);
            ecs_destroy(w, e);
        }
        return ECS_ENTITY_NULL;
    }
    return e;
}

void world_despawn_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e)
{
    if (!ecs_is_alive(w, e))
        return;
    /* Its handles first (they hold nothing of their own). */
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->handle}}, &it);
    while (ecs_iter_next(&it))
        if (ecs_entity_eq(((const handle_t *)it.fields[0])->model, e))
            ecs_destroy(w, it.entity); /* deferred until the iteration ends */
    world_hooks_t *h = world_resource(w, sc->hooks);
    for (uint32_t i = h ? h->count : 0; i-- > 0;) {
        void *value = ecs_get(w, e, h->hook[i].comp);
        if (value)
            h->hook[i].fn(w, sc, e, value);
    }
    ecs_destroy(w, e);
}

/* ---- notices, input --------------------------------------------------------------------- */

void notice_post(ecs_world_t *w, const scene_components_t *sc, const char *fmt, ...)
{
    notice_t *n = world_resource(w, sc->notice);
    if (!n)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(n->text, sizeof n->text, fmt, ap);
    va_end(ap);
    n->seconds_left = NOTICE_SECONDS;
    n->serial++;
    MT_INFO("ui", "%s", n->text);
}

int input_push(ecs_world_t *w, const scene_components_t *sc, const input_event_t *ev)
{
    input_queue_t *q = world_resource(w, sc->input);
    if (!q)
        return MT_ERR_INVALID;
    /* Never drops a down, up or cancel: moves merge when the queue is full (input/event_queue.h). */
    input_queue_result_t r = input_queue_push(q->events, &q->count, INPUT_QUEUE_MAX, ev);
    if (r < 0)
        return MT_ERR_INVALID;
    q->live++;
    return r == INPUT_QUEUE_LEFT_OUT ? MT_ERR_LIMIT : 0;
}

/* ---- control requests --------------------------------------------------------------------- */

static const char *replay_name(const char *name)
{
    for (size_t i = 0; replay_ui_names[i]; i++)
        if (!strcmp(replay_ui_names[i], name))
            return replay_ui_names[i];
    return NULL;
}

const char *control_name(int what)
{
    static const char *const commands[] = {"widget", "widget-follow", "layer-remove", "load-play"};
    const char *n = what >= 0 && what < UI_CONTROL_COUNT ? ui_control_name((ui_control_t)what)
                    : what >= UI_CONTROL_COUNT && what < CONTROL_COUNT ? commands[what - UI_CONTROL_COUNT]
                                                                       : "unknown";
    const char *r = replay_name(n);
    return r ? r : n;
}

int control_from_name(const char *name)
{
    if (!name)
        return -1;
    int c = ui_control_from_name(name);
    if (c >= 0)
        return c;
    for (int what = CONTROL_WIDGET; what < CONTROL_LOAD_PLAY; what++)
        if (!strcmp(control_name(what), name))
            return what;
    return -1;
}

static bool whole_in(double v, double lo, double hi) { return v >= lo && v <= hi && v == floor(v); }

/* What can be refused without looking at the world. */
static int check(const control_request_t *rq, const char *path, mt_diag_t *d)
{
    int what = rq->what;
    const char *name = control_name(what);
    if (what < 0 || what >= CONTROL_COUNT)
        return mt_diag_set(d, MT_ERR_INVALID, "unknown control %d", what);
    if (what == CONTROL_LAYER_REMOVE) {
        if (rq->value_kind == REPLAY_VALUE_NUMBER && !whole_in(rq->value, 1, RECORDING_MAX_LAYERS))
            return mt_diag_set(d, MT_ERR_RANGE, "layer-remove %g: expected a layer number 1..%u", rq->value,
                               RECORDING_MAX_LAYERS);
        if (rq->value_kind == REPLAY_VALUE_ON || rq->value_kind == REPLAY_VALUE_OFF)
            return mt_diag_set(d, MT_ERR_RANGE, "layer-remove takes a layer number or nothing (the newest)");
        return 0;
    }
    if (what == CONTROL_LOAD_PLAY) {
        if (!path || !*path)
            return mt_diag_set(d, MT_ERR_INVALID, "load-play needs the path of a recording");
        if (strlen(path) >= CONTROL_PATH_MAX)
            return mt_diag_set(d, MT_ERR_RANGE, "load-play: the path is too long");
        return 0;
    }
    if (what == UI_CONTROL_RESET_PARTS && rq->value_kind != REPLAY_VALUE_NONE)
        return mt_diag_set(d, MT_ERR_RANGE, "reset-parts takes no value (it is a button, not a toggle)");
    if (rq->value_kind != REPLAY_VALUE_NUMBER)
        return 0;
    if (what == UI_CONTROL_PARTS)
        return rq->value == PARTITION_K_AUTO || whole_in(rq->value, PARTITION_K_MIN, PARTITION_K_MAX)
                   ? 0
                   : mt_diag_set(d, MT_ERR_RANGE, "parts %g: expected 0 (auto) or a whole number %d..%d",
                                 rq->value, PARTITION_K_MIN, PARTITION_K_MAX);
    if (what < UI_CONTROL_COUNT)
        return mt_diag_set(d, MT_ERR_RANGE, "control '%s' takes on or off, not a number", name);
    return mt_diag_set(d, MT_ERR_RANGE, "%s takes on or off, not a number", name);
}

/* Fills slot `i` of the pending requests from `rq`. */
static int fill(control_queue_t *q, uint32_t i, const control_request_t *rq, const char *path, mt_diag_t *d)
{
    int slot = -1;
    if (path) {
        for (uint32_t p = 0; p < CONTROL_PATHS && slot < 0; p++)
            if (!q->path_used[p])
                slot = (int)p;
        if (slot < 0)
            return mt_diag_set(d, MT_ERR_LIMIT, "too many recordings asked for in one frame");
        q->path_used[slot] = true;
        snprintf(q->paths[slot], sizeof q->paths[slot], "%s", path);
    }
    control_request_t *p = &q->pending[i];
    *p = (control_request_t){.id = q->next_id++, .what = rq->what, .value_kind = rq->value_kind,
                             .value = rq->value, .source = rq->source, .line = rq->line, .path = slot};
    if (!q->next_id)
        q->next_id = 1;
    return 0;
}

int control_push(ecs_world_t *w, const scene_components_t *sc, const control_request_t *rq, const char *path,
                 uint32_t *id, mt_diag_t *d)
{
    control_queue_t *q = world_resource(w, sc->controls);
    mt_diag_t local = {{0}};
    if (!d)
        d = &local;
    if (!q)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "no control queue");
    int err = check(rq, path, d);
    if (err)
        return err;
    if (q->count == CONTROL_QUEUE_MAX)
        return mt_diag_set(d, MT_ERR_LIMIT, "more than %u control requests in one frame: %s dropped",
                           CONTROL_QUEUE_MAX, control_name(rq->what));
    if ((err = fill(q, q->count, rq, path, d)))
        return err;
    if (id)
        *id = q->pending[q->count].id;
    q->count++;
    return 0;
}

int control_push_named(ecs_world_t *w, const scene_components_t *sc, const char *name, replay_value_kind_t kind,
                       double value, control_source_t source, uint32_t line, uint32_t *id, mt_diag_t *d)
{
    int what = control_from_name(name);
    if (what < 0)
        return mt_diag_set(d, MT_ERR_INVALID, "no control named '%s'", name ? name : "");
    return control_push(w, sc,
                        &(control_request_t){.what = what, .value_kind = kind, .value = value, .source = source,
                                             .line = line},
                        NULL, id, d);
}

int control_insert(ecs_world_t *w, const scene_components_t *sc, uint32_t at, const char *name,
                   replay_value_kind_t kind, double value, mt_diag_t *d)
{
    control_queue_t *q = world_resource(w, sc->controls);
    int what = control_from_name(name);
    control_request_t rq = {.what = what, .value_kind = kind, .value = value, .source = CONTROL_SOURCE_PLAYBACK};
    if (!q || at >= q->count)
        return mt_diag_set(d, MT_ERR_INVALID, "no request %u to insert after", at);
    if (what < 0)
        return mt_diag_set(d, MT_ERR_INVALID, "no control named '%s'", name ? name : "");
    int err = check(&rq, NULL, d);
    if (err)
        return err;
    if (q->count == CONTROL_QUEUE_MAX)
        return mt_diag_set(d, MT_ERR_LIMIT, "more than %u control requests in one frame: %s dropped",
                           CONTROL_QUEUE_MAX, control_name(what));
    memmove(&q->pending[at + 2], &q->pending[at + 1], sizeof q->pending[0] * (q->count - at - 1));
    q->count++;
    return fill(q, at + 1, &rq, NULL, d);
}

const char *control_path(const control_queue_t *q, const control_request_t *rq)
{
    return rq->path >= 0 && (uint32_t)rq->path < CONTROL_PATHS ? q->paths[rq->path] : NULL;
}

control_request_t *control_done_find(ecs_world_t *w, const scene_components_t *sc, uint32_t id)
{
    control_queue_t *q = world_resource(w, sc->controls);
    for (uint32_t i = 0; q && id && i < q->done_count; i++)
        if (q->done[i].id == id)
            return &q->done[i];
    return NULL;
}

void control_answer(control_request_t *rq, int status, const char *fmt, ...)
{
    rq->status = status;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(rq->msg, sizeof rq->msg, fmt, ap);
    va_end(ap);
}

int control_available(ecs_world_t *w, const scene_components_t *sc, const control_request_t *rq, mt_diag_t *d)
{
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!world_find_model(w, sc, &e, &mc, &tf))
        return mt_diag_set(d, MT_ERR_INVALID, "no model");
    const ui_resource_t *ui = world_resource(w, sc->ui);
    const char *name = control_name(rq->what);
    switch (rq->what) {
    case UI_CONTROL_ANIMATION:
    case UI_CONTROL_PIN:
    case UI_CONTROL_RESET:
    case CONTROL_WIDGET:
    case CONTROL_WIDGET_FOLLOW:
        return world_resource(w, sc->touch) ? 0 : mt_diag_set(d, MT_ERR_UNSUPPORTED, "%s is not available here", name);
    case UI_CONTROL_VOLUME:
        return world_get(w, e, sc->deform) ? 0
                                           : mt_diag_set(d, MT_ERR_UNSUPPORTED, "%s is not available here", name);
    case UI_CONTROL_PARTS:
    case UI_CONTROL_RESET_PARTS:
        return world_get(w, e, sc->parts) ? 0 : mt_diag_set(d, MT_ERR_UNSUPPORTED, "the model has no parts");
    case UI_CONTROL_PLAIN:
        return world_resource(w, sc->render) ? 0 : mt_diag_set(d, MT_ERR_UNSUPPORTED, "nothing is drawn");
    case UI_CONTROL_NEXT:
        return ui && ui->model_count >= 2
                   ? 0
                   : mt_diag_set(d, MT_ERR_UNSUPPORTED, "there is no other model to switch to");
    case UI_CONTROL_RECORD:
    case UI_CONTROL_PLAY:
    case UI_CONTROL_EXPORT:
    case CONTROL_LAYER_REMOVE:
    case CONTROL_LOAD_PLAY:
        return world_resource(w, sc->record) ? 0
                                             : mt_diag_set(d, MT_ERR_UNSUPPORTED, "%s is not available here", name);
    default:
        return mt_diag_set(d, MT_ERR_INVALID, "unknown control %d", rq->what);
    }
}

/* ---- part edits --------------------------------------------------------------------- */

int parts_edit_want(parts_t *p, const partition_edit_t *e)
{
    if (!p || !e)
        return MT_ERR_INVALID;
    if (p->want_count == PARTS_EDIT_QUEUE)
        return MT_ERR_BUSY;
    p->want[p->want_count++] = *e;
    return 0;
}

/* ---- handles --------------------------------------------------------------------------- */

int handle_grab(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t slot, uint32_t vertex,
                ecs_entity_t *out)
{
    const mesh_component_t *mc = world_get(w, e, sc->mesh);
    if (!mc || !sc->handle.id)
        return MT_ERR_INVALID;
    if (vertex >= mc->rest.vertex_count)
        return MT_ERR_RANGE;
    const uint32_t *weld = mc->topology.weld;
    uint32_t used = 0, n = 0;
    bool busy = false;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->handle}}, &it);
    while (ecs_iter_next(&it)) {
        const handle_t *h = it.fields[0];
        if (!ecs_entity_eq(h->model, e))
            continue;
        n++;
        if (h->index < HANDLE_MAX)
            used |= 1u << h->index;
        /* The slot already holds one, or two fingers on one vertex: the first keeps it. */
        busy |= (h->state == HANDLE_HELD && h->slot == slot) || weld[h->vertex] == weld[vertex];
    }
    if (busy)
        return MT_ERR_BUSY;
    if (n >= HANDLE_MAX)
        return MT_ERR_LIMIT;
    uint32_t index = 0;
    while (used & (1u << index))
        index++;
    handle_t h = {.model = e, .index = index, .vertex = vertex, .state = HANDLE_HELD, .slot = slot};
    ecs_entity_t he = ecs_create(w);
    if (!ecs_is_alive(w, he))
        return MT_ERR_LIMIT;
    if (ecs_set(w, he, sc->handle, &h, sizeof h)) {
        ecs_destroy(w, he);
        return MT_ERR_NOMEM;
    }
    if (out)
        *out = he;
    return 0;
}

int handle_move(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t he, const float t[3])
{
    handle_t *h = world_get(w, he, sc->handle);
    if (!h || !isfinite(t[0]) || !isfinite(t[1]) || !isfinite(t[2]))
        return MT_ERR_INVALID;
    memcpy(h->t, t, sizeof h->t);
    h->moves++;
    return 0;
}

int handle_release(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t he)
{
    if (!world_get(w, he, sc->handle))
        return MT_ERR_INVALID;
    return ecs_destroy(w, he);
}

uint32_t handle_count(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, int state)
{
    uint32_t n = 0;
    ecs_iter_t it;
    if (!sc->handle.id)
        return 0;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->handle}}, &it);
    while (ecs_iter_next(&it)) {
        const handle_t *h = it.fields[0];
        n += ecs_entity_eq(h->model, e) && (state < 0 || (int)h->state == state);
    }
    return n;
}
