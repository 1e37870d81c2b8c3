/* Touch system: input events → gestures → picking → what each finger does:
 * a control, the Arcball widget, a handle on the model, or the global
 * transform (issue 6, DESIGN §5, thesis §3.4). */
#include "systems/touch.h"

#include "core/log.h"
#include "mesh/bvh.h"
#include "mesh/pick.h"
#include "systems/deform.h"
#include "systems/world.h"

#include <math.h>
#include <string.h>

/* The whole-screen arcball that one finger orbits with outside Animation
 * mode: centred, big enough (view heights) that every point of a 16:9 view
 * lies inside its circle, so a drag anywhere rotates. */
#define ORBIT_RADIUS 1.1f
#define SCALE_MIN 0.05f
#define SCALE_MAX 20.0f

/* Everything one frame of the touch system works with. */
typedef struct touch_ctx {
    ecs_world_t *w;
    const scene_components_t *sc;
    touch_resource_t *tr;
    const render_resource_t *rr;
    const ui_resource_t *ui;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    float aspect;          /* view width / height */
    bool transform_changed;
} touch_ctx_t;

/* ---- geometry helpers ---------------------------------------------------- */

/* Width / height of the view now (the renderer's target; 1 without one). */
static float view_aspect(const render_resource_t *rr)
{
    uint32_t vw = rr ? rr->width : 1, vh = rr ? rr->height : 1;
    if (rr && rr->renderer)
        render_size(rr->renderer, &vw, &vh);
    return vh ? (float)vw / (float)vh : 1.0f;
}

/* A view-space direction in world space: Rᵀ a with R the view rotation. */
static vec3_t view_to_world_dir(const mat4_t *view, vec3_t a)
{
    const float *m = view->m;
    return v3(a.x * m[0] + a.y * m[1] + a.z * m[2], a.x * m[4] + a.y * m[5] + a.z * m[6],
              a.x * m[8] + a.y * m[9] + a.z * m[10]);
}

/* A view-space rotation as the same rotation in world space. */
static quat_t view_to_world_quat(const mat4_t *view, quat_t q)
{
    vec3_t a = view_to_world_dir(view, v3(q.x, q.y, q.z));
    return (quat_t){a.x, a.y, a.z, q.w};
}

static vec3_t box_centre(const mesh_component_t *mc)
{
    return v3(0.5f * (mc->bmin[0] + mc->bmax[0]), 0.5f * (mc->bmin[1] + mc->bmax[1]),
              0.5f * (mc->bmin[2] + mc->bmax[2]));
}

/* Where the model's box centre is in the world now. */
static vec3_t centre_world(const touch_ctx_t *c) { return v3_add(box_centre(c->mc), c->tf->translation); }

static float model_size(const touch_ctx_t *c)
{
    float d = v3_len(v3(c->mc->bmax[0] - c->mc->bmin[0], c->mc->bmax[1] - c->mc->bmin[1],
                        c->mc->bmax[2] - c->mc->bmin[2]));
    return (d > 0.0f ? d : 1.0f) * (c->tf->scale > 0.0f ? c->tf->scale : 1.0f);
}

/* A touch on the model: ray from the camera through the touch point, into
 * model space, against the BVH of the positions shown now. */
static bool pick_vertex(const touch_ctx_t *c, float x, float y, uint32_t *vertex)
{
    pick_ray_t world, model;
    if (!c->tr->bvh || !c->rr->have_view || pick_ray_from_touch(&c->rr->view.view, &c->rr->view.proj, x, y, &world) ||
        pick_ray_to_model(&c->tf->model, &world, &model))
        return false;
    bvh_hit_t hit;
    float o[3] = {model.origin.x, model.origin.y, model.origin.z}, dir[3] = {model.dir.x, model.dir.y, model.dir.z};
    if (!bvh_raycast(c->tr->bvh, c->mc->current, o, dir, INFINITY, &hit))
        return false;
    *vertex = hit.vertex;
    return true;
}

/* ---- handles ------------------------------------------------------------- */

/* Handles are entities (components.h): an iteration over the handle store,
 * keeping the model's. */
static void handles_begin(const touch_ctx_t *c, ecs_iter_t *it)
{
    ecs_query_iter(c->w, &(ecs_query_desc_t){.with = {c->sc->handle}}, it);
}

static handle_t *handles_next(const touch_ctx_t *c, ecs_iter_t *it)
{
    while (ecs_iter_next(it)) {
        handle_t *h = it->fields[0];
        if (ecs_entity_eq(h->model, c->e))
            return h;
    }
    return NULL;
}

static bool loose(const handle_t *h) { return h && h->state != HANDLE_HELD; }

static void grab(touch_ctx_t *c, uint32_t slot, float x, float y)
{
    touch_slot_t *ts = &c->tr->slots[slot];
    uint32_t v;
    if (!pick_vertex(c, x, y, &v))
        return;
    const uint32_t *weld = c->mc->topology.weld;
    /* A finger on a vertex that a loose handle (easing or pinned) holds takes it over. */
    ecs_entity_t he = ECS_ENTITY_NULL;
    ecs_iter_t it;
    handles_begin(c, &it);
    for (handle_t *h; (h = handles_next(c, &it));)
        if (loose(h) && weld[h->vertex] == weld[v]) {
            he = it.entity;
            v = h->vertex;
            h->state = HANDLE_HELD;
            h->slot = slot;
            ecs_iter_fini(&it);
            break;
        }
    if (!he.id) {
        int err = handle_grab(c->w, c->sc, c->e, slot, v, &he);
        if (err == MT_ERR_LIMIT)
            notice_post(c->w, c->sc, "at most %u handles at once: press Reset to let pinned parts go", HANDLE_MAX);
        if (err)
            return;
    }
    const float *p = c->mc->current + 3 * v;
    ts->role = TOUCH_ROLE_HANDLE;
    ts->grabbed = true;
    ts->handle = he;
    ts->vertex = v;
    ts->target = v3(p[0], p[1], p[2]);
    /* The handle starts where the vertex is shown now (a part still easing
     * back is caught where it is). */
    const float *r = c->mc->rest.positions + 3 * v;
    handle_move(c->w, c->sc, he, (float[3]){p[0] - r[0], p[1] - r[1], p[2] - r[2]});
}

static void drag_handle(touch_ctx_t *c, uint32_t slot, float x, float y)
{
    touch_slot_t *ts = &c->tr->slots[slot];
    if (!ts->grabbed || !c->rr->have_view)
        return;
    vec3_t next;
    if (pick_drag_model(&c->tf->model, &c->rr->view.view, &c->rr->view.proj, ts->target, x, y, &next) != 0)
        return; /* the ray missed the plane: keep the old target */
    ts->target = next;
    const float *r = c->mc->rest.positions + 3 * ts->vertex;
    handle_move(c->w, c->sc, ts->handle, (float[3]){next.x - r[0], next.y - r[1], next.z - r[2]});
    if (!ts->pending_since)
        ts->pending_since = c->tr->frame;
}

/* The finger lets go: the handle eases back to rest (or stays, pinned). */
/* The easing of `h` starts where its part is (handle_t.reached) when that
 * is short of t0 by more than rounding: a soft handle left behind the
 * finger. With hard constraints (reached = t0 up to float rounding) t0 is
 * kept bit for bit. */
static void ease_from_reached(handle_t *h)
{
    if (!h->have_reached)
        return;
    double d2 = 0, t2 = 0;
    for (int q = 0; q < 3; q++) {
        double e = (double)h->reached[q] - h->t0[q];
        d2 += e * e, t2 += (double)h->t0[q] * h->t0[q];
    }
    if (d2 > 1e-8 * (t2 + 1e-12))
        memcpy(h->t0, h->reached, sizeof h->t0);
}

static void let_go(touch_ctx_t *c, uint32_t slot, bool ease)
{
    touch_slot_t *ts = &c->tr->slots[slot];
    if (!ts->grabbed)
        return;
    ts->released = ts->handle;
    const float *r = c->mc->rest.positions + 3 * ts->vertex;
    handle_t *h = world_get(c->w, ts->handle, c->sc->handle);
    if (h && ease) {
        h->state = c->tr->pin ? HANDLE_PINNED : HANDLE_EASING;
        h->elapsed = 0.0;
        h->t0[0] = ts->target.x - r[0];
        h->t0[1] = ts->target.y - r[1];
        h->t0[2] = ts->target.z - r[2];
        /* A soft handle the part could not follow eases back from where the
         * part is, not from the finger: it starts moving at once. */
        if (h->state == HANDLE_EASING)
            ease_from_reached(h);
    } else {
        handle_release(c->w, c->sc, ts->handle);
    }
    ts->grabbed = false;
    ts->pending_since = 0;
}

/* Eases every loose, unpinned handle towards rest with a smoothstep over
 * TOUCH_EASE_SECONDS; at the end the handle goes and its part is at rest. */
static void ease(touch_ctx_t *c, double dt)
{
    ecs_iter_t it;
    handles_begin(c, &it);
    for (handle_t *h; (h = handles_next(c, &it));) {
        if (h->state != HANDLE_EASING)
            continue;
        h->elapsed += dt;
        double s = h->elapsed / TOUCH_EASE_SECONDS;
        if (s >= 1.0) {
            handle_release(c->w, c->sc, it.entity); /* at the end of the iteration */
            continue;
        }
        float f = (float)(1.0 - s * s * (3.0 - 2.0 * s));
        handle_move(c->w, c->sc, it.entity, (float[3]){f * h->t0[0], f * h->t0[1], f * h->t0[2]});
    }
}

/* ---- the widget and the global transform --------------------------------- */

static void set_rotation(touch_ctx_t *c, quat_t q)
{
    c->tf->rotation = arcball_quat_normalize(q);
    c->transform_changed = true;
}

/* The widget's centre when it follows the model: where the box centre shows. */
static bool model_on_screen(const touch_ctx_t *c, float *x, float *y)
{
    return c->rr->have_view && pick_project(&c->rr->view.view, &c->rr->view.proj, centre_world(c), x, y) == 0;
}

static void widget_place(touch_ctx_t *c, float x, float y)
{
    widget_t *wd = &c->tr->widget;
    arcball_init(&wd->ab, &(arcball_desc_t){.aspect = c->aspect}, x, y, NULL);
}

static bool widget_in_use(const touch_resource_t *tr)
{
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        if (tr->slots[s].role == TOUCH_ROLE_WIDGET)
            return true;
    return false;
}

/* The arcball of the orbit (outside Animation mode). */
static arcball_t orbit_ball(const touch_ctx_t *c)
{
    arcball_t ab;
    arcball_init(&ab, &(arcball_desc_t){.aspect = c->aspect, .inner_radius = ORBIT_RADIUS}, 0.5f, 0.5f, NULL);
    return ab;
}

static void drag_begin(touch_ctx_t *c, touch_slot_t *ts, const arcball_t *ab, float x, float y)
{
    arcball_drag_begin(ab, &ts->drag, x, y, arcball_quat_identity());
    ts->rotation0 = c->tf->rotation;
    ts->drag_open = true;
    ts->velocity = v3(0, 0, 0);
}

/* An arcball drag: the arc's view-space rotation, in world space, times
 * the rotation when the drag began; the ring's and strip's velocity kept
 * for the per-frame translation. */
static void drag_update(touch_ctx_t *c, touch_slot_t *ts, const arcball_t *ab, float x, float y)
{
    if (!ts->drag_open || !c->rr->have_view)
        return;
    arcball_output_t out;
    arcball_drag_update(ab, &ts->drag, x, y, &out);
    set_rotation(c, arcball_quat_mul(view_to_world_quat(&c->rr->view.view, out.orientation), ts->rotation0));
    ts->velocity = out.velocity;
}

/* The two global fingers, lowest slots first; returns how many are down. */
static uint32_t global_fingers(const touch_resource_t *tr, uint32_t out[2])
{
    uint32_t n = 0;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        if (tr->slots[s].role == TOUCH_ROLE_GLOBAL) {
            if (n < 2)
                out[n] = s;
            n++;
        }
    return n;
}

/* One finger of two moved from (x0, y0) to (x1, y1) while the other stays
 * at (ox, oy): pan by the midpoint, pinch by the distance, twist by the
 * angle (about the view axis through the model's centre). */
static void two_finger(touch_ctx_t *c, float x0, float y0, float x1, float y1, float ox, float oy)
{
    const mat4_t *view = &c->rr->view.view, *proj = &c->rr->view.proj;
    vec3_t cw = centre_world(c), p0, p1;
    if (pick_drag_world(view, proj, cw, 0.5f * (x0 + ox), 0.5f * (y0 + oy), &p0) == 0 &&
        pick_drag_world(view, proj, cw, 0.5f * (x1 + ox), 0.5f * (y1 + oy), &p1) == 0)
        c->tf->translation = v3_add(c->tf->translation, v3_sub(p1, p0));
    /* Isotropic screen vectors (y down) from the other finger. */
    float ax = (x0 - ox) * c->aspect, ay = y0 - oy, bx = (x1 - ox) * c->aspect, by = y1 - oy;
    float la = sqrtf(ax * ax + ay * ay), lb = sqrtf(bx * bx + by * by);
    if (la > 1e-3f && lb > 1e-3f) {
        float s = c->tf->scale * lb / la;
        c->tf->scale = s < SCALE_MIN ? SCALE_MIN : s > SCALE_MAX ? SCALE_MAX : s;
        /* A turn the user sees as counter-clockwise (screen y down) is a
         * positive rotation about the view's +z (towards the viewer). */
        float dtheta = -(atan2f(by, bx) - atan2f(ay, ax));
        vec3_t axis = v3_norm(view_to_world_dir(view, v3(0, 0, 1)));
        float h = 0.5f * dtheta;
        quat_t q = {axis.x * sinf(h), axis.y * sinf(h), axis.z * sinf(h), cosf(h)};
        set_rotation(c, arcball_quat_mul(q, c->tf->rotation));
    }
    c->transform_changed = true;
}

/* The remaining global finger (if exactly one) starts a fresh orbit where it is. */
static void orbit_restart(touch_ctx_t *c)
{
    uint32_t g[2];
    arcball_t ab = orbit_ball(c);
    uint32_t n = global_fingers(c->tr, g);
    for (uint32_t i = 0; i < (n < 2 ? n : 2); i++)
        c->tr->slots[g[i]].drag_open = false;
    if (n == 1)
        drag_begin(c, &c->tr->slots[g[0]], &ab, c->tr->slots[g[0]].x, c->tr->slots[g[0]].y);
}

/* ---- the touch system's own actions (from the controls system) ------------ */

/* Lets every handle go: fingers' and loose ones; `ease` false drops them at once. */
static void release_all(touch_ctx_t *c, bool ease_back)
{
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        touch_slot_t *ts = &c->tr->slots[s];
        if (ts->role == TOUCH_ROLE_HANDLE) {
            let_go(c, s, ease_back);
            ts->role = TOUCH_ROLE_NONE;
        }
    }
    if (ease_back)
        return;
    ecs_iter_t it;
    handles_begin(c, &it);
    for (handle_t *h; (h = handles_next(c, &it));)
        if (loose(h))
            handle_release(c->w, c->sc, it.entity); /* at the end of the iteration */
}

/* Pin on/off: off lets the pinned handles ease back to rest. */
static void set_pin(touch_ctx_t *c, bool on)
{
    c->tr->pin = on;
    if (on)
        return;
    ecs_iter_t it;
    handles_begin(c, &it);
    for (handle_t *h; (h = handles_next(c, &it));)
        if (h->state == HANDLE_PINNED) {
            h->state = HANDLE_EASING;
            h->elapsed = 0.0;
            ease_from_reached(h);
        }
}

/* Opens (centred on the model, or at (x, y) when it stays put) or closes the widget. */
static void set_widget(touch_ctx_t *c, bool open, float x, float y)
{
    widget_t *wd = &c->tr->widget;
    if (open && (!wd->open || !widget_in_use(c->tr))) {
        float mx, my;
        if (wd->follows && model_on_screen(c, &mx, &my))
            widget_place(c, mx, my);
        else
            widget_place(c, x, y);
    }
    if (!open)
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
            if (c->tr->slots[s].role == TOUCH_ROLE_WIDGET)
                c->tr->slots[s] = (touch_slot_t){.role = TOUCH_ROLE_NONE, .control = -1};
    wd->open = open;
}

/* Reset: every handle dropped, the widget closed, the model back at its rest placement. */
static void reset(touch_ctx_t *c)
{
    release_all(c, false);
    set_widget(c, false, 0, 0);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        if (c->tr->slots[s].role != TOUCH_ROLE_CONTROL)
            c->tr->slots[s].role = TOUCH_ROLE_NONE;
    *c->tf = transform_identity();
    transform_compose(c->tf, c->mc);
    c->tr->touched = true; /* the turntable does not come back */
}

static bool toggle(replay_value_kind_t kind, bool now)
{
    return kind == REPLAY_VALUE_NONE ? !now : kind == REPLAY_VALUE_ON;
}

/* The actions the controls system handed over, in the order they came. */
static void perform_actions(touch_ctx_t *c)
{
    touch_resource_t *tr = c->tr;
    for (uint32_t i = 0; i < tr->action_count; i++) {
        const touch_action_t *a = &tr->actions[i];
        switch (a->what) {
        case UI_CONTROL_ANIMATION:
            tr->animation = toggle(a->value_kind, tr->animation);
            if (!tr->animation)
                release_all(c, true);
            break;
        case UI_CONTROL_PIN:
            set_pin(c, toggle(a->value_kind, tr->pin));
            break;
        case UI_CONTROL_RESET:
            reset(c);
            break;
        case CONTROL_WIDGET:
            /* As a double tap on the model opens and closes it; centred when it stays put. */
            set_widget(c, toggle(a->value_kind, tr->widget.open), 0.5f, 0.5f);
            break;
        case CONTROL_WIDGET_FOLLOW:
            tr->widget.follows = toggle(a->value_kind, tr->widget.follows);
            break;
        default:
            break;
        }
    }
    tr->action_count = 0;
}

/* A tap on a control (or a slider position): a request for the controls system. */
static void tap_control(touch_ctx_t *c, ui_control_t control, replay_value_kind_t kind, double value)
{
    mt_diag_t d = {{0}};
    if (control_push(c->w, c->sc,
                     &(control_request_t){.what = (int)control, .value_kind = kind, .value = value,
                                          .source = CONTROL_SOURCE_TOUCH},
                     NULL, NULL, &d))
        MT_DEBUG("touch", "%s: %s", ui_control_name(control), d.msg);
}

/* ---- editing the parts (touch.h) ------------------------------------------- */

/* The parts when the fingers on the model edit them: the part colours shown,
 * Animation off, the parts ready. NULL otherwise. */
static parts_t *part_view(const touch_ctx_t *c)
{
    parts_t *p = world_get(c->w, c->e, c->sc->parts);
    return p && p->show && p->seg && !c->tr->animation ? p : NULL;
}

/* Appends (x, y) to the finger's path; a full path keeps every other point,
 * so a long swipe stays whole at half the density (no allocation). */
static void path_add(touch_slot_t *ts, float x, float y)
{
    if (ts->path_count == TOUCH_PATH_MAX) {
        for (uint32_t i = 1; i < TOUCH_PATH_MAX / 2; i++) {
            ts->path[i][0] = ts->path[2 * i][0];
            ts->path[i][1] = ts->path[2 * i][1];
        }
        ts->path_count = TOUCH_PATH_MAX / 2;
    }
    ts->path[ts->path_count][0] = x;
    ts->path[ts->path_count][1] = y;
    ts->path_count++;
}

/* Screen distance in view heights (touch x scaled by the aspect). */
static float screen_dist(const touch_ctx_t *c, float x0, float y0, float x1, float y1)
{
    float dx = (x1 - x0) * c->aspect, dy = y1 - y0;
    return sqrtf(dx * dx + dy * dy);
}

static float path_length(const touch_ctx_t *c, const touch_slot_t *ts)
{
    float len = 0.0f;
    for (uint32_t i = 1; i < ts->path_count; i++)
        len += screen_dist(c, ts->path[i - 1][0], ts->path[i - 1][1], ts->path[i][0], ts->path[i][1]);
    return len;
}

/* The point at arc length s along the path (clamped to its ends). */
static void path_at(const touch_ctx_t *c, const touch_slot_t *ts, float s, float *x, float *y)
{
    *x = ts->path[ts->path_count - 1][0];
    *y = ts->path[ts->path_count - 1][1];
    for (uint32_t i = 1; i < ts->path_count; i++) {
        float l = screen_dist(c, ts->path[i - 1][0], ts->path[i - 1][1], ts->path[i][0], ts->path[i][1]);
        if (s <= l && l > 0.0f) {
            float f = s / l;
            *x = ts->path[i - 1][0] + f * (ts->path[i][0] - ts->path[i - 1][0]);
            *y = ts->path[i - 1][1] + f * (ts->path[i][1] - ts->path[i - 1][1]);
            return;
        }
        s -= l;
    }
}

/* Points of a swipe picked on the model (evenly along the path). */
#define SWIPE_SAMPLES 48u
_Static_assert(SWIPE_SAMPLES <= PARTITION_EDIT_MAX_STROKE, "a swipe's vertices fit one edit");

/* A swipe lifted: the split of the part it started on, with the stroke's
 * vertices in that part, start to end (where the finger ran off the part or
 * off the model, the last point still on it is the end). */
static void swipe_end(touch_ctx_t *c, const touch_slot_t *ts)
{
    parts_t *p = part_view(c);
    float len = path_length(c, ts);
    if (!p || ts->path_count < 2 || len < TOUCH_SWIPE_MIN)
        return; /* a tap */
    const partition_result_t *res = segment_result(p->seg, p->k);
    const uint32_t *weld = c->mc->topology.weld;
    partition_edit_t e = {.kind = PARTITION_EDIT_SPLIT, .k = p->k};
    uint32_t part = MESH_NONE;
    for (uint32_t i = 0; i < SWIPE_SAMPLES; i++) {
        float x, y;
        uint32_t v;
        path_at(c, ts, len * (float)i / (float)(SWIPE_SAMPLES - 1), &x, &y);
        if (!pick_vertex(c, x, y, &v))
            continue;
        uint32_t wv = weld[v];
        if (part == MESH_NONE)
            part = res->part_of_vertex[wv];
        if (res->part_of_vertex[wv] != part || (e.count && e.v[e.count - 1] == wv))
            continue;
        e.v[e.count++] = wv;
    }
    if (e.count < 2)
        notice_post(c->w, c->sc, "Swipe across the part you want to cut, from the piece to cut off into the rest.");
    else if (parts_edit_want(p, &e))
        notice_post(c->w, c->sc, "Too many part edits at once: wait a moment.");
}

/* The first of a pinch's two fingers lifted: the join of their parts when
 * they came together. The partner is spent (its lift does nothing). */
static void pinch_end(touch_ctx_t *c, touch_slot_t *ts)
{
    touch_slot_t *o = ts->partner < INPUT_MAX_SLOTS ? &c->tr->slots[ts->partner] : NULL;
    if (!o || o->role != TOUCH_ROLE_PINCH || o->partner != (uint32_t)(ts - c->tr->slots))
        return;
    o->role = TOUCH_ROLE_NONE;
    parts_t *p = part_view(c);
    float d0 = screen_dist(c, ts->path[0][0], ts->path[0][1], o->path[0][0], o->path[0][1]);
    float d1 = screen_dist(c, ts->x, ts->y, o->x, o->y);
    if (!p || !(d1 <= TOUCH_PINCH_RATIO * d0))
        return;
    partition_edit_t e = {.kind = PARTITION_EDIT_MERGE, .k = p->k, .count = 2,
                          .v = {ts->start_vertex, o->start_vertex}};
    if (parts_edit_want(p, &e))
        notice_post(c->w, c->sc, "Too many part edits at once: wait a moment.");
}

/* A finger lands on the model in the part view: a swipe, or with the one
 * swiping finger already down, the two fingers of a pinch (a third finger
 * does nothing). Returns false when (x, y) is not on the model. */
static bool edit_down(touch_ctx_t *c, uint32_t slot, float x, float y)
{
    uint32_t v;
    if (!part_view(c) || !pick_vertex(c, x, y, &v))
        return false;
    touch_slot_t *ts = &c->tr->slots[slot];
    ts->start_vertex = c->mc->topology.weld[v];
    path_add(ts, x, y);
    uint32_t strokes = 0, pinches = 0, other = 0;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        if (s == slot)
            continue;
        strokes += c->tr->slots[s].role == TOUCH_ROLE_STROKE;
        pinches += c->tr->slots[s].role == TOUCH_ROLE_PINCH;
        if (c->tr->slots[s].role == TOUCH_ROLE_STROKE)
            other = s;
    }
    if (pinches || strokes > 1) {
        ts->role = TOUCH_ROLE_NONE;
    } else if (strokes == 1) {
        ts->role = c->tr->slots[other].role = TOUCH_ROLE_PINCH;
        ts->partner = other;
        c->tr->slots[other].partner = slot;
    } else {
        ts->role = TOUCH_ROLE_STROKE;
    }
    return true;
}

/* ---- per touch ------------------------------------------------------------ */

static void touch_down(touch_ctx_t *c, uint32_t slot, float x, float y)
{
    touch_resource_t *tr = c->tr;
    touch_slot_t *ts = &tr->slots[slot];
    ecs_entity_t released = ts->released;
    *ts = (touch_slot_t){.x = x, .y = y, .released = released, .control = -1};
    tr->touched = true;
    float px = x * (float)c->ui->width, py = y * (float)c->ui->height;
    const ui_timeline_layout_t *tl = &c->ui->timeline;
    if (tl->strip.h > 0.0f && ui_timeline_hit(tl, px, py) >= 0) { /* the recorder handles it */
        ts->role = TOUCH_ROLE_CONTROL;
        ts->control = TOUCH_CONTROL_TIMELINE;
        return;
    }
    int ctl = c->ui->hidden ? -1 : ui_layout_hit(&c->ui->layout, px, py);
    if (ctl >= 0) {
        ts->role = TOUCH_ROLE_CONTROL;
        ts->control = ctl;
        if (ctl == UI_CONTROL_PARTS && c->ui->enabled[ctl])
            tap_control(c, UI_CONTROL_PARTS, REPLAY_VALUE_NUMBER, ui_parts_slider_value(&c->ui->layout, px));
        return;
    }
    if (tr->widget.open && arcball_classify(&tr->widget.ab, x, y) != ARCBALL_ZONE_OUTSIDE) {
        ts->role = TOUCH_ROLE_WIDGET;
        drag_begin(c, ts, &tr->widget.ab, x, y);
        drag_update(c, ts, &tr->widget.ab, x, y); /* a finger that lands in the ring moves at once */
        return;
    }
    if (tr->animation) {
        grab(c, slot, x, y);
        return;
    }
    if (edit_down(c, slot, x, y))
        return;
    ts->role = TOUCH_ROLE_GLOBAL;
    orbit_restart(c);
}

static void touch_motion(touch_ctx_t *c, uint32_t slot, float x, float y)
{
    touch_resource_t *tr = c->tr;
    touch_slot_t *ts = &tr->slots[slot];
    float x0 = ts->x, y0 = ts->y;
    ts->x = x;
    ts->y = y;
    switch (ts->role) {
    case TOUCH_ROLE_HANDLE:
        drag_handle(c, slot, x, y);
        break;
    case TOUCH_ROLE_WIDGET:
        drag_update(c, ts, &tr->widget.ab, x, y);
        break;
    case TOUCH_ROLE_CONTROL:
        if (ts->control == UI_CONTROL_PARTS && c->ui->enabled[UI_CONTROL_PARTS])
            tap_control(c, UI_CONTROL_PARTS, REPLAY_VALUE_NUMBER,
                        ui_parts_slider_value(&c->ui->layout, x * (float)c->ui->width));
        break;
    case TOUCH_ROLE_STROKE:
    case TOUCH_ROLE_PINCH:
        if (ts->path_count &&
            screen_dist(c, ts->path[ts->path_count - 1][0], ts->path[ts->path_count - 1][1], x, y) > 0.004f)
            path_add(ts, x, y);
        break;
    case TOUCH_ROLE_GLOBAL: {
        uint32_t g[2];
        uint32_t n = global_fingers(tr, g);
        if (n == 1) {
            arcball_t ab = orbit_ball(c);
            drag_update(c, ts, &ab, x, y);
        } else if (c->rr->have_view && (slot == g[0] || slot == g[1])) {
            const touch_slot_t *o = &tr->slots[slot == g[0] ? g[1] : g[0]];
            two_finger(c, x0, y0, x, y, o->x, o->y);
        }
        break;
    }
    default:
        break;
    }
}

static void touch_up(touch_ctx_t *c, uint32_t slot, bool cancel)
{
    touch_slot_t *ts = &c->tr->slots[slot];
    touch_role_t role = ts->role;
    if (role == TOUCH_ROLE_HANDLE)
        let_go(c, slot, true);
    if (role == TOUCH_ROLE_STROKE && !cancel)
        swipe_end(c, ts);
    if (role == TOUCH_ROLE_PINCH && !cancel)
        pinch_end(c, ts);
    if (role == TOUCH_ROLE_CONTROL && !cancel && ts->control != UI_CONTROL_PARTS &&
        ts->control != TOUCH_CONTROL_TIMELINE &&
        ui_layout_hit(&c->ui->layout, ts->x * (float)c->ui->width, ts->y * (float)c->ui->height) == ts->control &&
        c->ui->enabled[ts->control])
        tap_control(c, (ui_control_t)ts->control, REPLAY_VALUE_NONE, 0.0);
    ts->role = TOUCH_ROLE_NONE;
    ts->drag_open = false;
    ts->velocity = v3(0, 0, 0);
    if (role == TOUCH_ROLE_GLOBAL)
        orbit_restart(c);
}

/* DESIGN §5: the two downs of a double tap are one "double click": undo what
 * both touches did (the second's grab, the first's released handle or its
 * tiny rotation), then toggle the widget when the tap was on the model or
 * on the open widget. */
static void double_tap(touch_ctx_t *c, const gesture_event_t *ge)
{
    touch_resource_t *tr = c->tr;
    touch_slot_t *ts = &tr->slots[ge->slot];
    if (ts->role == TOUCH_ROLE_CONTROL)
        return; /* two quick taps on a button are two taps */
    if (ts->grabbed) {
        handle_release(c->w, c->sc, ts->handle);
        ts->grabbed = false;
    }
    touch_slot_t *first = &tr->slots[ge->first_slot];
    if (first->released.id && loose(world_get(c->w, first->released, c->sc->handle)))
        handle_release(c->w, c->sc, first->released);
    first->released = ECS_ENTITY_NULL;
    if (tr->tap_valid[ge->first_slot]) {
        *c->tf = tr->tap_transform[ge->first_slot];
        c->transform_changed = true;
        tr->tap_valid[ge->first_slot] = false;
    }
    bool on_widget = tr->widget.open && arcball_classify(&tr->widget.ab, ge->x, ge->y) != ARCBALL_ZONE_OUTSIDE;
    uint32_t v;
    if (tr->widget.open && (on_widget || pick_vertex(c, ge->x, ge->y, &v)))
        set_widget(c, false, 0, 0);
    else if (!tr->widget.open && pick_vertex(c, ge->x, ge->y, &v))
        set_widget(c, true, ge->x, ge->y);
    ts->role = TOUCH_ROLE_NONE;
    ts->drag_open = false;
    orbit_restart(c);
}

/* Touch (phase TOUCH): performs the controls system's actions, consumes the
 * frame's events, then advances what goes on without events (the ring's
 * translation by velocity, easing). Handles are grabbed at touch-down (no
 * waiting for the double-tap window); drags follow the raw motion so that
 * what is under the finger moves with it in the same frame. */
static void touch_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    touch_resource_t *tr = world_resource(w, sc->touch);
    const render_resource_t *rr = world_resource(w, sc->render);
    const ui_resource_t *ui = world_resource(w, sc->ui);
    input_queue_t *in = world_resource(w, sc->input);
    if (!tr || !in)
        return;
    tr->frame++;
    touch_ctx_t c = {.w = w, .sc = sc, .tr = tr, .rr = rr, .ui = ui};
    if (!rr || !ui || !world_find_model(w, sc, &c.e, &c.mc, &c.tf)) {
        in->count = 0;
        tr->action_count = 0;
        return;
    }
    c.aspect = view_aspect(rr);
    perform_actions(&c);
    if (!tr->bvh) {
        if (bvh_build(c.mc->current, c.mc->rest.vertex_count, c.mc->rest.faces, c.mc->rest.face_count,
                      (bvh_t **)&tr->bvh, NULL) != 0)
            tr->bvh = NULL;
        tr->bvh_version = c.mc->positions_version;
    }
    /* The mesh deformed since the last fit: the boxes follow (1.5 ms at 50k
     * vertices, so only when something moved and only when a touch needs
     * it: picking happens at a DOWN; drags and taps do not cast rays). */
    bool downs = false;
    for (uint32_t i = 0; i < in->count && !downs; i++)
        downs = in->events[i].type == INPUT_DOWN;
    if (tr->bvh && downs && tr->bvh_version != c.mc->positions_version) {
        bvh_refit(tr->bvh, c.mc->current);
        tr->bvh_version = c.mc->positions_version;
    }
    /* The widget follows the model unless a finger is using it (its
     * geometry stays still under the finger). */
    float mx, my;
    if (tr->widget.open) {
        if (tr->widget.follows && !widget_in_use(tr) && model_on_screen(&c, &mx, &my))
            widget_place(&c, mx, my);
        else
            tr->widget.ab.desc.aspect = c.aspect;
    }
    for (uint32_t i = 0; i < in->count; i++) {
        const input_event_t *ev = &in->events[i];
        gesture_event_t ge[GESTURE_MAX_EVENTS_PER_FEED];
        size_t n = 0;
        tr->gesture.desc.aspect = c.aspect;
        gesture_feed(&tr->gesture, ev, ge, GESTURE_MAX_EVENTS_PER_FEED, &n);
        for (size_t k = 0; k < n; k++) {
            if (ge[k].slot >= INPUT_MAX_SLOTS)
                continue;
            switch (ge[k].type) {
            case GESTURE_TOUCH_DOWN:
                tr->down_transform[ge[k].slot] = *c.tf;
                touch_down(&c, ge[k].slot, ge[k].x, ge[k].y);
                break;
            case GESTURE_TAP:
                tr->tap_transform[ge[k].slot] = tr->down_transform[ge[k].slot];
                tr->tap_valid[ge[k].slot] = true;
                break;
            case GESTURE_DOUBLE_TAP:
                double_tap(&c, &ge[k]);
                break;
            case GESTURE_RELEASE:
            case GESTURE_CANCEL:
                touch_up(&c, ge[k].slot, ge[k].type == GESTURE_CANCEL);
                break;
            default:
                break;
            }
        }
        if (ev->type == INPUT_MOTION && ev->slot < INPUT_MAX_SLOTS && tr->gesture.slots[ev->slot].active &&
            isfinite(ev->x) && isfinite(ev->y))
            touch_motion(&c, ev->slot, ev->x, ev->y);
    }
    in->count = 0;
    /* The ring and the z strip translate by velocity, every frame the finger
     * stays (thesis fig. 3.16), scaled to the model so that any model moves
     * at the same apparent speed. */
    if (rr->have_view)
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
            const touch_slot_t *ts = &tr->slots[s];
            if (ts->role != TOUCH_ROLE_WIDGET || v3_len(ts->velocity) == 0.0f)
                continue;
            vec3_t v = view_to_world_dir(&rr->view.view, ts->velocity);
            c.tf->translation = v3_add(c.tf->translation, v3_scale(v, (float)dt * 0.5f * model_size(&c)));
            c.transform_changed = true;
        }
    ease(&c, dt);
    if (c.transform_changed)
        transform_compose(c.tf, c.mc);
}

/* Latency (phase RENDER, before drawing): a drag is shown in this frame when
 * the deform system has a current binding and has solved. */
static void latency_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    touch_resource_t *tr = world_resource(w, sc->touch);
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!tr || !world_find_model(w, sc, &e, &mc, &tf))
        return;
    const deform_t *df = world_get(w, e, sc->deform);
    bool shown = df && df->roi_count > 0 && !df->dirty;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        touch_slot_t *ts = &tr->slots[s];
        if (!ts->pending_since || !shown)
            continue;
        uint32_t lat = (uint32_t)(tr->frame - ts->pending_since);
        if (lat > tr->latency_max)
            tr->latency_max = lat;
        ts->pending_since = 0;
    }
}

/* The model goes: what the fingers held of it goes too (its handles go with
 * it, world_despawn_model), and the BVH was of its mesh. */
static void forget_model(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)e;
    (void)value;
    touch_resource_t *tr = world_resource(w, sc->touch);
    if (!tr)
        return;
    bvh_destroy((bvh_t **)&tr->bvh);
    memset(tr->slots, 0, sizeof tr->slots);
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        tr->slots[s].control = -1;
    tr->widget.open = false;
}

static void release_touch(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    touch_resource_t *tr = value;
    bvh_destroy((bvh_t **)&tr->bvh);
}

int touch_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(touch_resource_t), &sc->touch)))
        return mt_diag_set(d, err, "cannot register the touch resource: %s", ecs_last_error_msg(w));
    touch_resource_t *tr = ecs_singleton_add(w, sc->touch);
    if (!tr || gesture_init(&tr->gesture, NULL, d))
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot create the touch resource");
    tr->widget.follows = true;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        tr->slots[s].control = -1;
    if ((err = world_on_remove(w, sc, sc->mesh, forget_model)) ||
        (err = world_on_remove(w, sc, sc->touch, release_touch)))
        return mt_diag_set(d, err, "cannot register the touch resource's hooks");
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "touch", .phase = ECS_PHASE_TOUCH,
                                                           .fn = touch_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "latency", .phase = ECS_PHASE_RENDER,
                                                           .fn = latency_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the touch systems: %s", ecs_last_error_msg(w));
    return 0;
}
