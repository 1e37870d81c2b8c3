/* Tests of the controls system in a world of its own: requests queued, applied in the CONTROLS phase in order by
 * writing data, answered; what has no system to act on it is refused, not crashed on. */
#include "helpers.h"

#include "mesh/generate.h"
#include "systems/controls.h"
#include "systems/touch.h"
#include "systems/world.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct fixture {
    ecs_world_t *w;
    scene_components_t sc;
    ecs_entity_t model;
} fixture_t;

/* The shared components, the controls system, and `touch` when asked for
 * (the touch system performs the actions the controls system hands it). */
static fixture_t *make(bool touch)
{
    fixture_t *f = calloc(1, sizeof *f);
    assert_non_null(f);
    assert_int_equal(ecs_world_create(NULL, &f->w, NULL), 0);
    assert_int_equal(world_register(f->w, &f->sc, NULL), 0);
    assert_int_equal(controls_register(f->w, &f->sc, NULL), 0);
    if (touch)
        assert_int_equal(touch_register(f->w, &f->sc, NULL), 0);
    mesh_t m = {0};
    assert_int_equal(mesh_generate_capsule(8, 12, &m), 0);
    f->model = world_spawn_model(f->w, &f->sc, &m, 0.0f, NULL);
    assert_true(ecs_is_alive(f->w, f->model));
    /* A render resource without a renderer: the touch system needs the view size. */
    render_resource_t *rr = ecs_singleton_add(f->w, f->sc.render);
    assert_non_null(rr);
    rr->width = 640;
    rr->height = 400;
    return f;
}

static void destroy(fixture_t *f)
{
    world_release(f->w, &f->sc);
    ecs_world_destroy(&f->w);
    free(f);
}

static uint32_t push(fixture_t *f, int what, replay_value_kind_t kind, double value)
{
    uint32_t id = 0;
    mt_diag_t d = {{0}};
    int err = control_push(f->w, &f->sc,
                           &(control_request_t){.what = what, .value_kind = kind, .value = value,
                                                .source = CONTROL_SOURCE_SCRIPT, .line = 7},
                           NULL, &id, &d);
    if (err)
        fail_msg("%s: %s", control_name(what), d.msg);
    assert_true(id != 0);
    return id;
}

static void frame(fixture_t *f) { assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0); }

static void test_controls_apply_in_their_phase_by_writing_data(void **state)
{
    (void)state;
    fixture_t *f = make(false);
    parts_t *p = ecs_add(f->w, f->model, f->sc.parts);
    assert_non_null(p);
    p->k = 7;
    uint32_t id = push(f, UI_CONTROL_PARTS, REPLAY_VALUE_NUMBER, 6);
    /* Queued, not applied: nothing happens outside the phase. */
    p = ecs_get(f->w, f->model, f->sc.parts);
    assert_int_equal(p->k, 7);
    assert_false(p->show);
    frame(f);
    p = ecs_get(f->w, f->model, f->sc.parts);
    assert_int_equal(p->k, 6);
    assert_true(p->show);
    const control_request_t *rq = control_done_find(f->w, &f->sc, id);
    assert_non_null(rq);
    assert_int_equal(rq->status, 0);
    assert_int_equal(rq->line, 7);
    /* The parts are not there yet (no partition job ran): the user is told. */
    const notice_t *n = ecs_singleton_get(f->w, f->sc.notice);
    assert_non_null(strstr(n->text, "still being prepared"));
    /* A toggle is relative to the state when it is applied: two in a frame cancel out. */
    push(f, UI_CONTROL_PARTS, REPLAY_VALUE_NONE, 0);
    push(f, UI_CONTROL_PARTS, REPLAY_VALUE_NONE, 0);
    frame(f);
    assert_true(((parts_t *)ecs_get(f->w, f->model, f->sc.parts))->show);
    /* The log holds the last frame's requests only. */
    assert_null(control_done_find(f->w, &f->sc, id));
    frame(f);
    const control_queue_t *q = ecs_singleton_get(f->w, f->sc.controls);
    assert_int_equal(q->done_count, 0);
    destroy(f);
}

/* Reset parts (issue 14): a wanted reset for the parts system, in the order
 * it came; while the parts are being prepared it is answered, not queued. */
static void test_controls_reset_parts_asks_the_parts_system(void **state)
{
    (void)state;
    fixture_t *f = make(false);
    uint32_t none = push(f, UI_CONTROL_RESET_PARTS, REPLAY_VALUE_NONE, 0);
    frame(f);
    assert_int_equal(control_done_find(f->w, &f->sc, none)->status, MT_ERR_UNSUPPORTED);
    parts_t *p = ecs_add(f->w, f->model, f->sc.parts);
    assert_non_null(p);
    p->pending = true;
    uint32_t early = push(f, UI_CONTROL_RESET_PARTS, REPLAY_VALUE_NONE, 0);
    frame(f);
    const control_request_t *rq = control_done_find(f->w, &f->sc, early);
    assert_int_equal(rq->status, MT_ERR_BUSY);
    assert_non_null(strstr(rq->msg, "still being prepared"));
    p = ecs_get(f->w, f->model, f->sc.parts);
    assert_int_equal(p->want_count, 0);
    /* Ready parts: the request is queued after an edit already waiting. */
    segmentation_t seg = {0};
    p->pending = false;
    p->seg = &seg;
    p->want[p->want_count++] = (partition_edit_t){.kind = PARTITION_EDIT_MERGE, .count = 2};
    uint32_t ok = push(f, UI_CONTROL_RESET_PARTS, REPLAY_VALUE_NONE, 0);
    frame(f);
    assert_int_equal(control_done_find(f->w, &f->sc, ok)->status, 0);
    p = ecs_get(f->w, f->model, f->sc.parts);
    assert_int_equal(p->want_count, 2);
    assert_int_equal(p->want[1].kind, PARTS_EDIT_RESET);
    p->seg = NULL; /* not the world's to free */
    p->want_count = 0;
    destroy(f);
}

static void test_controls_next_model_needs_another_model(void **state)
{
    (void)state;
    fixture_t *f = make(false);
    uint32_t id = push(f, UI_CONTROL_NEXT, REPLAY_VALUE_NONE, 0);
    frame(f);
    const control_request_t *rq = control_done_find(f->w, &f->sc, id);
    assert_int_equal(rq->status, MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(rq->msg, "no other model"));
    ui_resource_t *ui = ecs_singleton_get(f->w, f->sc.ui);
    assert_false(ui->next_model_requested);
    ui->model_count = 2;
    id = push(f, UI_CONTROL_NEXT, REPLAY_VALUE_NONE, 0);
    frame(f);
    assert_int_equal(control_done_find(f->w, &f->sc, id)->status, 0);
    assert_true(((ui_resource_t *)ecs_singleton_get(f->w, f->sc.ui))->next_model_requested);
    destroy(f);
}

/* Left out: no recorder, no touch system, no deform system. Each request
 * that needs one is answered (and Record is said on the status line). */
static void test_controls_without_their_systems_answer_unavailable(void **state)
{
    (void)state;
    fixture_t *f = make(false);
    uint32_t rec = push(f, UI_CONTROL_RECORD, REPLAY_VALUE_NONE, 0);
    uint32_t play = push(f, UI_CONTROL_PLAY, REPLAY_VALUE_ON, 0);
    uint32_t rm = push(f, CONTROL_LAYER_REMOVE, REPLAY_VALUE_NONE, 0);
    uint32_t anim = push(f, UI_CONTROL_ANIMATION, REPLAY_VALUE_ON, 0);
    uint32_t vol = push(f, UI_CONTROL_VOLUME, REPLAY_VALUE_ON, 0);
    uint32_t parts = push(f, UI_CONTROL_PARTS, REPLAY_VALUE_NONE, 0);
    frame(f);
    const struct {
        uint32_t id;
        const char *says;
    } want[] = {{rec, "record is not available here"}, {play, "play is not available here"},
                {rm, "layer-remove is not available here"}, {anim, "animation is not available here"},
                {vol, "volume is not available here"}, {parts, "the model has no parts"}};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        const control_request_t *rq = control_done_find(f->w, &f->sc, want[i].id);
        assert_non_null(rq);
        assert_int_equal(rq->status, MT_ERR_UNSUPPORTED);
        assert_string_equal(rq->msg, want[i].says);
    }
    const notice_t *n = ecs_singleton_get(f->w, f->sc.notice);
    assert_string_equal(n->text, "play is not available here"); /* the last of Record / Play */
    destroy(f);
}

static void test_controls_hand_the_touch_system_its_actions_in_order(void **state)
{
    (void)state;
    fixture_t *f = make(true);
    push(f, UI_CONTROL_ANIMATION, REPLAY_VALUE_ON, 0);
    push(f, UI_CONTROL_PIN, REPLAY_VALUE_NONE, 0);
    push(f, CONTROL_WIDGET_FOLLOW, REPLAY_VALUE_OFF, 0);
    push(f, CONTROL_WIDGET, REPLAY_VALUE_ON, 0);
    push(f, UI_CONTROL_RESET, REPLAY_VALUE_NONE, 0); /* after the widget: closes it again */
    push(f, UI_CONTROL_ANIMATION, REPLAY_VALUE_NONE, 0);
    push(f, UI_CONTROL_ANIMATION, REPLAY_VALUE_NONE, 0);
    frame(f);
    const touch_resource_t *tr = ecs_singleton_get(f->w, f->sc.touch);
    assert_true(tr->animation); /* on, then toggled twice */
    assert_true(tr->pin);
    assert_false(tr->widget.follows);
    assert_false(tr->widget.open);
    assert_int_equal(tr->action_count, 0);
    /* The other order leaves the widget open, where it was put (centred: it does not follow). */
    push(f, UI_CONTROL_RESET, REPLAY_VALUE_NONE, 0);
    push(f, CONTROL_WIDGET, REPLAY_VALUE_ON, 0);
    frame(f);
    tr = ecs_singleton_get(f->w, f->sc.touch);
    assert_true(tr->widget.open);
    assert_true(tr->widget.ab.cx == 0.5f && tr->widget.ab.cy == 0.5f);
    destroy(f);
}

static void test_controls_push_refuses_what_no_control_takes(void **state)
{
    (void)state;
    fixture_t *f = make(false);
    mt_diag_t d = {{0}};
    const control_request_t number = {.what = UI_CONTROL_ANIMATION, .value_kind = REPLAY_VALUE_NUMBER, .value = 3};
    assert_int_equal(control_push(f->w, &f->sc, &number, NULL, NULL, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "takes on or off"));
    const control_request_t k10 = {.what = UI_CONTROL_PARTS, .value_kind = REPLAY_VALUE_NUMBER, .value = 10};
    assert_int_equal(control_push(f->w, &f->sc, &k10, NULL, NULL, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "parts 10"));
    const control_request_t half = {.what = UI_CONTROL_PARTS, .value_kind = REPLAY_VALUE_NUMBER, .value = 6.5};
    assert_int_equal(control_push(f->w, &f->sc, &half, NULL, NULL, &d), MT_ERR_RANGE);
    const control_request_t reset_on = {.what = UI_CONTROL_RESET_PARTS, .value_kind = REPLAY_VALUE_ON};
    assert_int_equal(control_push(f->w, &f->sc, &reset_on, NULL, NULL, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "reset-parts takes no value"));
    const control_request_t rm_on = {.what = CONTROL_LAYER_REMOVE, .value_kind = REPLAY_VALUE_ON};
    assert_int_equal(control_push(f->w, &f->sc, &rm_on, NULL, NULL, &d), MT_ERR_RANGE);
    const control_request_t load = {.what = CONTROL_LOAD_PLAY};
    assert_int_equal(control_push(f->w, &f->sc, &load, NULL, NULL, &d), MT_ERR_INVALID);
    const control_request_t bad = {.what = CONTROL_COUNT};
    assert_int_equal(control_push(f->w, &f->sc, &bad, NULL, NULL, &d), MT_ERR_INVALID);
    assert_int_equal(control_push_named(f->w, &f->sc, "frobnicate", REPLAY_VALUE_NONE, 0, CONTROL_SOURCE_SCRIPT, 1,
                                        NULL, &d),
                     MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "frobnicate"));
    /* The names are the replay script's, both ways. */
    for (int what = 0; what < CONTROL_LOAD_PLAY; what++)
        assert_int_equal(control_from_name(control_name(what)), what);
    /* Fixed capacity: the request past it is refused, nothing is allocated. */
    const control_request_t pin = {.what = UI_CONTROL_PIN};
    for (uint32_t i = 0; i < CONTROL_QUEUE_MAX; i++)
        assert_int_equal(control_push(f->w, &f->sc, &pin, NULL, NULL, &d), 0);
    assert_int_equal(control_push(f->w, &f->sc, &pin, NULL, NULL, &d), MT_ERR_LIMIT);
    frame(f); /* drained (no touch system: each answered) */
    const control_queue_t *q = ecs_singleton_get(f->w, f->sc.controls);
    assert_int_equal(q->count, 0);
    assert_int_equal(q->done_count, CONTROL_QUEUE_MAX);
    assert_int_equal(control_push(f->w, &f->sc, &pin, NULL, NULL, &d), 0);
    destroy(f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_controls_apply_in_their_phase_by_writing_data),
        cmocka_unit_test(test_controls_reset_parts_asks_the_parts_system),
        cmocka_unit_test(test_controls_next_model_needs_another_model),
        cmocka_unit_test(test_controls_without_their_systems_answer_unavailable),
        cmocka_unit_test(test_controls_hand_the_touch_system_its_actions_in_order),
        cmocka_unit_test(test_controls_push_refuses_what_no_control_takes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
