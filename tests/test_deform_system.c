/* Tests of the deform systems in a world of their own (the job results and deform systems, nothing else): handle
 * entities made by the test → bind on the job thread → per-frame solve → volume → release. */
#include "helpers.h"

#include "ecs/jobs.h"
#include "solver/registry.h"
#include "solver/roi.h"
#include "mesh/io.h"
#include "systems/deform.h"
#include "systems/job_results.h"
#include "systems/parts.h"
#include "systems/world.h"

#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct fixture {
    ecs_world_t *w;
    scene_components_t sc;
    jobs_t *jobs;
    ecs_entity_t model;
} fixture_t;

static int setup(void **state)
{
    fixture_t *f = calloc(1, sizeof *f);
    mesh_t m = {0};
    /* Only what the deform system needs: the shared components, the job
     * threads' results (binds, prebinds, the partition) and deform itself. */
    if (!f || ecs_world_create(NULL, &f->w, NULL) || world_register(f->w, &f->sc, NULL) ||
        job_results_register(f->w, &f->sc, NULL) || deform_register(f->w, &f->sc, NULL) ||
        mesh_load("assets/spot.obj", &m, NULL))
        return -1;
    f->model = world_spawn_model(f->w, &f->sc, &m, 0.0f, NULL);
    jobs_resource_t *jr = ecs_singleton_add(f->w, f->sc.jobs);
    if (!ecs_is_alive(f->w, f->model) || !jr || jobs_create(&(jobs_desc_t){.n_workers = 1}, &f->jobs, NULL))
        return -1;
    jr->jobs = f->jobs;
    if (parts_request(f->w, &f->sc, f->model, 7, false))
        return -1;
    *state = f;
    return 0;
}

/* The same with the thesis' solver (laplacian): the tests of hard handle
 * constraints, of its Schur-complement prebinding and of a direct solver's
 * exact repeatability. */
static int setup_laplacian(void **state)
{
    if (setup(state))
        return -1;
    fixture_t *f = *state;
    deform_t *df = ecs_get(f->w, f->model, f->sc.deform);
    if (!df)
        return -1;
    snprintf(df->solver_want, sizeof df->solver_want, "%s", "laplacian");
    return 0;
}

static int teardown(void **state)
{
    fixture_t *f = *state;
    jobs_destroy(&f->jobs);
    world_release(f->w, &f->sc);
    ecs_world_destroy(&f->w);
    free(f);
    return 0;
}

/* Runs frames, letting the job thread finish between them, until nothing is pending. */
static void settle(fixture_t *f)
{
    for (int i = 0; i < 20; i++) {
        jobs_wait_idle(f->jobs);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        const deform_t *df = ecs_get(f->w, f->model, f->sc.deform);
        const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
        if ((!df || !df->bind_pending) && (!p || !p->pending) && jobs_outstanding(f->jobs) == 0)
            return;
    }
    fail_msg("jobs did not settle");
}

static const mesh_component_t *mesh_of(fixture_t *f) { return ecs_get(f->w, f->model, f->sc.mesh); }

static deform_t *deform_of(fixture_t *f) { return ecs_get(f->w, f->model, f->sc.deform); }

/* A handle as the touch system makes one: an entity, held by `slot`. */
static ecs_entity_t grab(fixture_t *f, uint32_t slot, uint32_t vertex)
{
    ecs_entity_t h = ECS_ENTITY_NULL;
    assert_int_equal(handle_grab(f->w, &f->sc, f->model, slot, vertex, &h), 0);
    assert_true(ecs_is_alive(f->w, h));
    return h;
}

static bool parts_touch(const partition_result_t *r, uint32_t pa, uint32_t pb)
{
    for (uint32_t k = 0; k < r->adjacency_count; k++)
        if ((r->adjacency[2 * k] == pa && r->adjacency[2 * k + 1] == pb) ||
            (r->adjacency[2 * k] == pb && r->adjacency[2 * k + 1] == pa))
            return true;
    return pa == pb;
}

/* The first input vertex of part `part` (k = 7), and the part's size. */
static uint32_t vertex_in_part(fixture_t *f, uint32_t part, uint32_t *size)
{
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const mesh_component_t *mc = mesh_of(f);
    uint32_t first = MESH_NONE, n = 0;
    for (uint32_t i = 0; i < mc->rest.vertex_count; i++)
        if (r->part_of_vertex[mc->topology.weld[i]] == part) {
            if (first == MESH_NONE)
                first = i;
            n++;
        }
    if (size)
        *size = n;
    return first;
}

static void test_deform_system_grab_drag_release(void **state)
{
    fixture_t *f = *state;
    settle(f);
    /* Grab the smallest part with some room (a horn or a hoof of Spot). */
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    assert_non_null(p);
    assert_non_null(p->seg);
    const partition_result_t *r = segment_result(p->seg, 7);
    uint32_t best = MESH_NONE, best_size = UINT32_MAX;
    for (uint32_t part = 0; part < r->part_count; part++) {
        uint32_t size;
        vertex_in_part(f, part, &size);
        if (size >= 10 && size < best_size)
            best = part, best_size = size;
    }
    assert_int_not_equal(best, MESH_NONE);
    uint32_t v = vertex_in_part(f, best, NULL);
    ecs_entity_t h = grab(f, 3, v);
    const float t[3] = {0.0f, 0.05f, 0.02f};
    assert_int_equal(handle_move(f->w, &f->sc, h, t), 0);
    settle(f);
    const deform_t *df = deform_of(f);
    assert_non_null(df);
    assert_int_equal(df->error, 0);
    assert_int_equal(df->roi_count, 1);
    const mesh_component_t *mc = mesh_of(f);
    /* The handle vertex sits on its target. */
    for (int c = 0; c < 3; c++)
        assert_true(fabsf(mc->current[3 * v + c] - (mc->rest.positions[3 * v + c] + t[c])) < 1e-5f);
    /* Something besides the handle moved, and only inside the grabbed part:
     * every other vertex is bit-identical to rest. */
    uint32_t moved = 0;
    for (uint32_t i = 0; i < mc->rest.vertex_count; i++) {
        bool same = memcmp(mc->current + 3 * i, mc->rest.positions + 3 * i, 12) == 0;
        moved += !same;
        if (!same)
            assert_int_equal(r->part_of_vertex[mc->topology.weld[i]], best);
    }
    assert_true(moved > 1);

    /* Release: back to the rest shape, bit for bit. */
    assert_int_equal(handle_release(f->w, &f->sc, h), 0);
    settle(f);
    mc = mesh_of(f);
    assert_memory_equal(mc->current, mc->rest.positions, sizeof(float) * 3 * mc->rest.vertex_count);
}

static void test_deform_system_bad_calls(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t h = ECS_ENTITY_NULL;
    assert_int_equal(handle_grab(f->w, &f->sc, f->model, 0, 829, &h), MT_ERR_RANGE);
    assert_int_equal(handle_grab(f->w, &f->sc, f->model, 0, 5, &h), 0);
    ecs_entity_t other = ECS_ENTITY_NULL;
    assert_int_equal(handle_grab(f->w, &f->sc, f->model, 0, 6, &other), MT_ERR_BUSY); /* slot held */
    assert_int_equal(handle_grab(f->w, &f->sc, f->model, 1, 5, &other), MT_ERR_BUSY); /* vertex held */
    assert_int_equal(handle_grab(f->w, &f->sc, f->model, 1, 829, &other), MT_ERR_RANGE);
    const float nan3[3] = {NAN, 0, 0};
    assert_int_equal(handle_move(f->w, &f->sc, h, nan3), MT_ERR_INVALID);
    assert_int_equal(handle_move(f->w, &f->sc, f->model, (float[3]){0, 0, 0}), MT_ERR_INVALID); /* not a handle */
    assert_int_equal(handle_release(f->w, &f->sc, f->model), MT_ERR_INVALID);
    assert_int_equal(handle_release(f->w, &f->sc, h), 0);
    assert_int_equal(handle_release(f->w, &f->sc, h), MT_ERR_INVALID); /* gone */
    /* A solver that does not exist is refused in the deform system's phase;
     * the one in use stays. */
    deform_t *df = deform_of(f);
    snprintf(df->solver_want, sizeof df->solver_want, "%s", "no-such-solver");
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    assert_int_equal(df->solver_error, MT_ERR_INVALID);
    assert_null(df->solver);
    const notice_t *n = ecs_singleton_get(f->w, f->sc.notice);
    assert_non_null(strstr(n->text, "no-such-solver"));
    settle(f);
}

static void test_deform_system_two_far_handles_every_solver(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    assert_non_null(p);
    assert_non_null(p->seg);
    const partition_result_t *r = segment_result(p->seg, 7);
    const mesh_component_t *mc = mesh_of(f);
    /* Two vertices in two parts that do not touch (two hooves of Spot). */
    uint32_t a = MESH_NONE, b = MESH_NONE;
    for (uint32_t pa = 0; pa < r->part_count && b == MESH_NONE; pa++)
        for (uint32_t pb = pa + 1; pb < r->part_count && b == MESH_NONE; pb++)
            if (!parts_touch(r, pa, pb)) {
                a = vertex_in_part(f, pa, NULL);
                b = vertex_in_part(f, pb, NULL);
            }
    assert_int_not_equal(b, MESH_NONE);
    /* The hard-constraint solvers (the default's handles are soft: see below). */
    const char *solvers[] = {"laplacian", "laplacian-rot", "arap"};
    for (int s = 0; s < 3; s++) {
        deform_t *want = deform_of(f);
        snprintf(want->solver_want, sizeof want->solver_want, "%s", solvers[s]);
        ecs_entity_t ha = grab(f, 0, a), hb = grab(f, 1, b);
        assert_int_equal(handle_move(f->w, &f->sc, ha, (float[3]){0.03f, 0, 0}), 0);
        assert_int_equal(handle_move(f->w, &f->sc, hb, (float[3]){0, -0.03f, 0}), 0);
        settle(f);
        const deform_t *df = deform_of(f);
        if (df->error)
            fail_msg("%s: %s", solvers[s], df->error_msg);
        assert_int_equal(df->solver_error, 0);
        assert_string_equal(((const mt_solver_vtable_t *)df->solver)->name, solvers[s]);
        assert_int_equal(df->roi_count, 2);
        mc = mesh_of(f);
        assert_true(fabsf(mc->current[3 * a] - (mc->rest.positions[3 * a] + 0.03f)) < 1e-4f);
        assert_true(fabsf(mc->current[3 * b + 1] - (mc->rest.positions[3 * b + 1] - 0.03f)) < 1e-4f);
        assert_int_equal(handle_release(f->w, &f->sc, ha), 0);
        assert_int_equal(handle_release(f->w, &f->sc, hb), 0);
        settle(f);
    }
}

/* Frames until the background prebinding covers every part of `r` (a part
 * may not be a plain ROI, so all but one may do). */
static const deform_t *prebind_all(fixture_t *f, const partition_result_t *r)
{
    const deform_t *df = NULL;
    for (int i = 0; i < 200; i++) {
        jobs_wait_idle(f->jobs);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        df = deform_of(f);
        if (df && df->prebound + 1 >= r->part_count)
            break;
    }
    return df;
}

static void test_deform_system_prebound_grab_answers_in_the_same_frame(void **state)
{
    fixture_t *f = *state;
    settle(f);
    /* Let the background prebinding cover every part of k = 7. */
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    assert_non_null(p->seg);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    assert_non_null(df);
    assert_true(df->prebound + 1 >= r->part_count);
    uint32_t before = df->prebound;

    /* The smallest part again; one frame, no waiting for the job thread. */
    uint32_t best = MESH_NONE, best_size = UINT32_MAX;
    for (uint32_t part = 0; part < r->part_count; part++) {
        uint32_t size;
        vertex_in_part(f, part, &size);
        if (size >= 10 && size < best_size)
            best = part, best_size = size;
    }
    uint32_t v = vertex_in_part(f, best, NULL);
    const float t[3] = {0.02f, 0.04f, -0.01f};
    ecs_entity_t held = grab(f, 7, v);
    assert_int_equal(handle_move(f->w, &f->sc, held, t), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    assert_true(df->last_bind_prebound);
    assert_int_equal(df->roi_count, 1);
    assert_int_equal(df->prebound, before - 1);
    const mesh_component_t *mc = mesh_of(f);
    for (int c = 0; c < 3; c++)
        assert_true(fabsf(mc->current[3 * v + c] - (mc->rest.positions[3 * v + c] + t[c])) < 1e-5f);

    /* The same handle bound directly (elimination, not the Schur path) gives the same shape. */
    const mt_solver_vtable_t *vt = solver_find("laplacian");
    roi_handle_t h = {.vertex = mc->topology.weld[v]};
    roi_set_t rs;
    assert_int_equal(roi_set_build(&(roi_desc_t){.topology = &mc->topology, .positions = mc->rest.positions,
                                                 .parts = r, .handles = &h, .handle_count = 1}, &rs, NULL), 0);
    assert_int_equal(rs.count, 1);
    void *st = NULL;
    char msg[256];
    assert_int_equal(vt->bind(&rs.rois[0].view, &(mt_solver_options_t){0}, &st, msg, sizeof msg), 0);
    float *out = malloc(sizeof(float) * 3 * rs.rois[0].n);
    float *pos = malloc(sizeof(float) * 3 * mc->rest.vertex_count);
    assert_non_null(out);
    assert_non_null(pos);
    assert_int_equal(vt->solve(st, t, out, msg, sizeof msg), 0);
    memcpy(pos, mc->rest.positions, sizeof(float) * 3 * mc->rest.vertex_count);
    const float *solved[1] = {out};
    assert_int_equal(roi_set_apply(&rs, &mc->topology, solved, pos), 0);
    double diag = mesh_bbox_diagonal(mc->rest.positions, mc->rest.vertex_count), worst = 0;
    for (uint32_t i = 0; i < 3 * mc->rest.vertex_count; i++)
        worst = fmax(worst, fabs((double)pos[i] - mc->current[i]));
    assert_true(worst <= 1e-5 * diag);
    vt->release(st);
    roi_set_free(&rs);
    free(out);
    free(pos);
    assert_int_equal(handle_release(f->w, &f->sc, held), 0);
    settle(f);
}

/* Ten fingers spread over the largest part (of at least 300 vertices). */
static void grab_ten_on_largest(fixture_t *f, const partition_result_t *r, uint32_t grabbed[10], ecs_entity_t held[10])
{
    uint32_t best = MESH_NONE, best_size = 0;
    for (uint32_t part = 0; part < r->part_count; part++) {
        uint32_t size;
        vertex_in_part(f, part, &size);
        if (size > best_size)
            best = part, best_size = size;
    }
    assert_true(best_size >= 300);
    const mesh_component_t *mc = mesh_of(f);
    uint32_t n = 0, seen = 0;
    for (uint32_t i = 0; i < mc->rest.vertex_count && n < 10; i++)
        if (r->part_of_vertex[mc->topology.weld[i]] == best && seen++ % (best_size / 10) == 0) {
            held[n] = grab(f, n, i);
            grabbed[n++] = i;
        }
    assert_int_equal(n, 10);
}

/* Ten fingers on the largest part: adding them to the prebound factor costs
 * tens of milliseconds (3 solves per handle vertex with an 800-vertex part's
 * coupled factor), so it goes to the job thread and the frame does not
 * stall; the old estimate (handles x part vertices, 10 x ~800 < 12000) kept
 * it on the frame thread, the soak's worst frames (issue 16, item 10). */
static void test_deform_system_big_prebound_grab_goes_to_the_job_thread(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    const mesh_component_t *mc = mesh_of(f);
    uint32_t grabbed[10], n = 10;
    ecs_entity_t held[10];
    grab_ten_on_largest(f, r, grabbed, held);
    const float t[3] = {0.0f, 0.03f, 0.0f};
    for (uint32_t k = 0; k < n; k++)
        assert_int_equal(handle_move(f->w, &f->sc, held[k], t), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    assert_true(df->last_bind_prebound); /* the prebound states, not a fresh bind... */
    assert_true(df->bind_pending);       /* ...but their handles added off the frame thread */
    settle(f);
    df = deform_of(f);
    assert_int_equal(df->roi_count, 1);
    for (uint32_t k = 0; k < n; k++)
        for (int c = 0; c < 3; c++)
            assert_true(fabsf(mc->current[3 * grabbed[k] + c] - (mc->rest.positions[3 * grabbed[k] + c] + t[c])) <
                        1e-5f);
    for (uint32_t k = 0; k < n; k++)
        assert_int_equal(handle_release(f->w, &f->sc, held[k]), 0);
    settle(f);
}

/* The default (arap-reach, soft handles, warm-started): a grab on a prebound
 * part bends it in the frame that consumed the touch, and once the finger
 * stops the frames that follow bring the pose to rest (nothing shown changes
 * any more) with the grabbed vertex on the finger: a small drag that the
 * part follows without stretch. */
static void test_deform_system_default_grab_settles_on_the_finger(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    /* The largest part (the body): a small drag it follows without stretch. */
    uint32_t best = MESH_NONE, best_size = 0;
    for (uint32_t part = 0; part < r->part_count; part++) {
        uint32_t size;
        vertex_in_part(f, part, &size);
        if (size > best_size)
            best = part, best_size = size;
    }
    uint32_t v = vertex_in_part(f, best, NULL);
    const float t[3] = {0.0f, 0.02f, 0.01f};
    ecs_entity_t h = grab(f, 4, v);
    assert_int_equal(handle_move(f->w, &f->sc, h, t), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    const mt_solver_vtable_t *in_use = df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME);
    assert_string_equal(in_use->name, "arap-reach");
    assert_true(df->last_bind_prebound);
    const mesh_component_t *mc = mesh_of(f);
    assert_memory_not_equal(mc->current + 3 * v, mc->rest.positions + 3 * v, 12); /* the same frame */
    uint32_t frames = 0, version = mc->positions_version;
    for (; frames < 200; frames++) {
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        mc = mesh_of(f);
        if (mc->positions_version == version)
            break;
        version = mc->positions_version;
    }
    assert_true(frames < 200); /* it comes to rest (SETTLE_MAX_FRAMES bounds it) */
    double e2 = 0, t2 = 0;
    for (int c = 0; c < 3; c++) {
        double e = mc->current[3 * v + c] - (mc->rest.positions[3 * v + c] + t[c]);
        e2 += e * e, t2 += (double)t[c] * t[c];
    }
    print_message("  settled %u frames after the finger stopped; the grabbed vertex %.1f%% of the drag off\n",
                  frames, 100.0 * sqrt(e2 / t2));
    assert_true(sqrt(e2) <= 0.10 * sqrt(t2));
}

/* Ten fingers on the largest part with the default: one pull per finger on
 * its per-coordinate factor (ten back substitutions), cheap enough for the
 * frame that consumed the touches (the thesis' solver sends the same grab
 * to the job thread: the test above). */
static void test_deform_system_default_ten_fingers_in_the_same_frame(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    const mesh_component_t *mc = mesh_of(f);
    uint32_t grabbed[10], n = 10;
    ecs_entity_t held[10];
    grab_ten_on_largest(f, r, grabbed, held);
    for (uint32_t k = 0; k < n; k++)
        assert_int_equal(handle_move(f->w, &f->sc, held[k], (float[3]){0.0f, 0.03f, 0.0f}), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    assert_true(df->last_bind_prebound);
    assert_false(df->bind_pending);
    assert_int_equal(df->roi_count, 1);
    mc = mesh_of(f);
    uint32_t moved = 0;
    for (uint32_t k = 0; k < n; k++)
        moved += memcmp(mc->current + 3 * grabbed[k], mc->rest.positions + 3 * grabbed[k], 12) != 0;
    assert_int_equal(moved, n); /* bent in this frame */
}

/* Up to `want` parts of at least 10 vertices, no two touching (each its own
 * ROI): the parts with the fewest neighbours first (limbs before the body
 * they hang from), the larger first among those; returns how many. */
static uint32_t separate_parts(fixture_t *f, const partition_result_t *r, uint32_t want, uint32_t *out)
{
    uint32_t n = 0;
    uint8_t used[64] = {0};
    while (n < want) {
        uint32_t best = MESH_NONE, best_size = 0, best_degree = UINT32_MAX;
        for (uint32_t part = 0; part < r->part_count && part < 64; part++) {
            uint32_t size, degree = 0;
            vertex_in_part(f, part, &size);
            for (uint32_t k = 0; k < r->adjacency_count; k++)
                degree += r->adjacency[2 * k] == part || r->adjacency[2 * k + 1] == part;
            bool free_part = !used[part] && size >= 10;
            for (uint32_t k = 0; k < n && free_part; k++)
                free_part = !parts_touch(r, part, out[k]);
            if (free_part && (degree < best_degree || (degree == best_degree && size > best_size)))
                best = part, best_size = size, best_degree = degree;
        }
        if (best == MESH_NONE)
            break;
        used[best] = 1;
        out[n++] = best;
    }
    return n;
}

/* Four fingers on four prebound parts that do not touch (four ROIs) with the
 * default: the prebound factors take the pulls (set_handles, no new
 * factorization: the four prebound states are used up and no bind job is
 * started), and every part is bent in the frame that consumed the touches. */
static void test_deform_system_default_four_parts_in_the_same_frame(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    uint32_t parts[4];
    assert_int_equal(separate_parts(f, r, 4, parts), 4); /* Spot at k = 7: legs, head and tail off the body */
    uint32_t before = df->prebound, grabbed[4];
    ecs_entity_t held[4];
    for (uint32_t k = 0; k < 4; k++) {
        grabbed[k] = vertex_in_part(f, parts[k], NULL);
        held[k] = grab(f, k, grabbed[k]);
        assert_int_equal(handle_move(f->w, &f->sc, held[k], (float[3]){0.0f, 0.02f, 0.01f}), 0);
    }
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    assert_true(df->last_bind_prebound);
    assert_false(df->bind_pending);
    assert_int_equal(df->roi_count, 4);
    assert_int_equal(df->prebound, before - 4);
    assert_int_equal(df->last_solves, 4);
    const mesh_component_t *mc = mesh_of(f);
    for (uint32_t k = 0; k < 4; k++)
        assert_memory_not_equal(mc->current + 3 * grabbed[k], mc->rest.positions + 3 * grabbed[k], 12);
    for (uint32_t k = 0; k < 4; k++)
        assert_int_equal(handle_release(f->w, &f->sc, held[k]), 0);
    settle(f);
}

/* Two fingers on two parts that do not touch; one stops, the other drags on.
 * The still part's ROI is solved until its pose has converged, then no more
 * (the frame's budget goes to the moving part): its vertices stay bit for
 * bit while the other part follows its finger every frame. */
static void test_deform_system_default_still_part_is_not_solved_again(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    prebind_all(f, r);
    uint32_t parts[2];
    assert_int_equal(separate_parts(f, r, 2, parts), 2);
    uint32_t va = vertex_in_part(f, parts[0], NULL), vb = vertex_in_part(f, parts[1], NULL);
    ecs_entity_t ha = grab(f, 0, va), hb = grab(f, 1, vb);
    assert_int_equal(handle_move(f->w, &f->sc, hb, (float[3]){0.01f, 0.0f, 0.0f}), 0);
    const mesh_component_t *mc = mesh_of(f);
    uint32_t n = mc->rest.vertex_count;
    float *last = malloc(sizeof(float) * 3 * n);
    assert_non_null(last);
    bool still = false;
    uint32_t frame = 0;
    for (; frame < 150 && !still; frame++) {
        /* Finger a circles; finger b stays where it went. */
        float a = 0.2f * (float)frame;
        assert_int_equal(handle_move(f->w, &f->sc, ha, (float[3]){0.02f * cosf(a), 0.02f * sinf(a), 0.0f}), 0);
        jobs_wait_idle(f->jobs);
        memcpy(last, mesh_of(f)->current, sizeof(float) * 3 * n);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        mc = mesh_of(f);
        assert_memory_not_equal(mc->current + 3 * va, last + 3 * va, 12); /* a follows every frame */
        still = deform_of(f)->last_solves == 1;
    }
    assert_true(still); /* b's ROI converged and is left alone (SETTLE_MAX_FRAMES bounds it) */
    assert_memory_not_equal(mc->current + 3 * vb, mc->rest.positions + 3 * vb, 12);
    for (uint32_t k = 0; k < 10; k++) {
        float a = 0.2f * (float)(frame + k);
        memcpy(last, mc->current, sizeof(float) * 3 * n);
        assert_int_equal(handle_move(f->w, &f->sc, ha, (float[3]){0.02f * cosf(a), 0.02f * sinf(a), 0.0f}), 0);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        mc = mesh_of(f);
        assert_int_equal(deform_of(f)->last_solves, 1);
        assert_memory_not_equal(mc->current + 3 * va, last + 3 * va, 12);
        for (uint32_t i = 0; i < n; i++)
            if (r->part_of_vertex[mc->topology.weld[i]] == parts[1])
                assert_memory_equal(mc->current + 3 * i, last + 3 * i, 12);
    }
    free(last);
    assert_int_equal(handle_release(f->w, &f->sc, ha), 0);
    assert_int_equal(handle_release(f->w, &f->sc, hb), 0);
    settle(f);
}

static double volume_of(const mesh_component_t *mc)
{
    return mesh_signed_volume(mc->current, mc->rest.faces, mc->rest.face_count);
}

/* With Volume on, the parts are prebound with their volume corrections too:
 * four fingers on four parts are bound in the frame of the touch (no bind
 * job) and that frame already shows the mesh at its rest volume. */
static void test_deform_system_default_four_parts_with_volume_in_the_same_frame(void **state)
{
    fixture_t *f = *state;
    settle(f);
    deform_of(f)->volume_want = true;
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    assert_true(deform_of(f)->volume_on);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    assert_true(df->prebound + 1 >= r->part_count);
    for (uint32_t same = 0, last = df->prebound, i = 0; same < 5 && i < 200; i++) {
        jobs_wait_idle(f->jobs); /* the last parts too: all that can be prebound */
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        same = deform_of(f)->prebound == last ? same + 1 : 0;
        last = deform_of(f)->prebound;
    }
    uint32_t parts[4], grabbed[4];
    ecs_entity_t held[4];
    assert_int_equal(separate_parts(f, r, 4, parts), 4);
    for (uint32_t k = 0; k < 4; k++) {
        grabbed[k] = vertex_in_part(f, parts[k], NULL);
        held[k] = grab(f, k, grabbed[k]);
        assert_int_equal(handle_move(f->w, &f->sc, held[k], (float[3]){0.0f, 0.05f, 0.02f}), 0);
    }
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    assert_true(df->last_bind_prebound);
    assert_false(df->bind_pending);
    assert_int_equal(df->roi_count, 4);
    const mesh_component_t *mc = mesh_of(f);
    double v0 = mesh_signed_volume(mc->rest.positions, mc->rest.faces, mc->rest.face_count);
    assert_int_equal(df->volume_status, 0 /* VOLUME_CORRECTED */);
    assert_true(fabs(volume_of(mc) - v0) / v0 <= 1e-6);
    /* A few frames of drag: still corrected, every frame. */
    for (uint32_t i = 1; i <= 5; i++) {
        for (uint32_t k = 0; k < 4; k++)
            assert_int_equal(handle_move(f->w, &f->sc, held[k], (float[3]){0.0f, 0.05f + 0.01f * i, 0.02f}), 0);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        mc = mesh_of(f);
        assert_true(fabs(volume_of(mc) - v0) / v0 <= 1e-6);
    }
    for (uint32_t k = 0; k < 4; k++)
        assert_int_equal(handle_release(f->w, &f->sc, held[k]), 0);
    settle(f);
}


static void test_deform_system_volume_toggle(void **state)
{
    fixture_t *f = *state;
    settle(f);
    deform_of(f)->volume_want = true; /* as the controls system writes it */
    const mesh_component_t *mc = mesh_of(f);
    double v0 = mesh_signed_volume(mc->rest.positions, mc->rest.faces, mc->rest.face_count);
    /* A big drag of a small part: a leg (the part of the lowest vertex, a
     * hoof: Spot stands on them). It used to be the smallest part of at
     * least 10 vertices, a horn or a hoof tip of the thesis' parts; with the
     * salient parts that is an ear of 17 vertices, too small for the
     * correction to restore this drag's volume change (VOLUME_NO_ROOT). */
    const mesh_component_t *m0 = mesh_of(f);
    uint32_t low = 0;
    for (uint32_t i = 1; i < m0->rest.vertex_count; i++)
        if (m0->rest.positions[3 * i + 1] < m0->rest.positions[3 * low + 1])
            low = i;
    uint32_t v = low;
    ecs_entity_t h = grab(f, 2, v);
    assert_int_equal(handle_move(f->w, &f->sc, h, (float[3]){0.0f, 0.1f, 0.04f}), 0);
    settle(f);
    mc = mesh_of(f);
    const deform_t *df = deform_of(f);
    assert_true(df->volume_on);
    assert_int_equal(df->volume_status, 0 /* VOLUME_CORRECTED */);
    double corrected = volume_of(mc);
    assert_true(fabs(corrected - v0) / v0 <= 1e-6);
    assert_true(fabs(df->volume_shown - v0) / v0 <= 1e-6);

    /* Off: the very next frame shows the uncorrected shape, whose volume differs. */
    deform_of(f)->volume_want = false;
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    mc = mesh_of(f);
    double plain = volume_of(mc);
    assert_true(fabs(plain - v0) / v0 > 1e-4);
    /* On again: corrected again, and the solver never started from v'' (the
     * uncorrected shape is reproduced exactly after switching off once more). */
    float *first_plain = malloc(sizeof(float) * 3 * mc->rest.vertex_count);
    assert_non_null(first_plain);
    memcpy(first_plain, mc->current, sizeof(float) * 3 * mc->rest.vertex_count);
    deform_of(f)->volume_want = true;
    settle(f);
    mc = mesh_of(f);
    assert_true(fabs(volume_of(mc) - v0) / v0 <= 1e-6);
    deform_of(f)->volume_want = false;
    assert_int_equal(handle_move(f->w, &f->sc, h, (float[3]){0.0f, 0.1f, 0.04f}), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    mc = mesh_of(f);
    assert_memory_equal(mc->current, first_plain, sizeof(float) * 3 * mc->rest.vertex_count);
    free(first_plain);
}

static void test_deform_system_volume_refused_on_open_mesh(void **state)
{
    (void)state;
    ecs_world_t *w = NULL;
    scene_components_t sc;
    assert_int_equal(ecs_world_create(NULL, &w, NULL), 0);
    assert_int_equal(world_register(w, &sc, NULL), 0);
    assert_int_equal(deform_register(w, &sc, NULL), 0);
    /* An open square of two triangles. */
    mesh_t m = {0};
    assert_int_equal(mesh_alloc(&m, 4, 2), 0);
    const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t tri[6] = {0, 1, 2, 0, 2, 3};
    memcpy(m.positions, pos, sizeof pos);
    memcpy(m.faces, tri, sizeof tri);
    ecs_entity_t e = world_spawn_model(w, &sc, &m, 0.0f, NULL);
    deform_t *df = ecs_get(w, e, sc.deform);
    df->volume_want = true;
    assert_int_equal(ecs_progress(w, 1.0 / 60.0), 0);
    df = ecs_get(w, e, sc.deform);
    assert_int_equal(df->volume_error, MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(df->volume_error_msg, "open"));
    assert_false(df->volume_on);
    assert_false(df->volume_want); /* refused: the wanted state follows */
    const notice_t *n = ecs_singleton_get(w, sc.notice);
    assert_non_null(strstr(n->text, "open")); /* and the user is told */
    world_release(w, &sc);
    ecs_world_destroy(&w);
}

static void assert_roi_sets_equal(const roi_set_t *a, const roi_set_t *b)
{
    assert_int_equal(a->count, b->count);
    assert_int_equal(a->welded_count, b->welded_count);
    assert_int_equal(a->handle_count, b->handle_count);
    assert_memory_equal(a->roi_of, b->roi_of, sizeof(uint32_t) * a->welded_count);
    assert_memory_equal(a->local_of, b->local_of, sizeof(uint32_t) * a->welded_count);
    assert_memory_equal(a->handle_roi, b->handle_roi, sizeof(uint32_t) * a->handle_count);
    assert_memory_equal(a->handle_local, b->handle_local, sizeof(uint32_t) * a->handle_count);
    assert_memory_equal(a->handle_size, b->handle_size, sizeof(uint32_t) * a->handle_count);
    for (uint32_t k = 0; k < a->count; k++) {
        const roi_t *x = &a->rois[k], *y = &b->rois[k];
        assert_int_equal(x->n, y->n);
        assert_int_equal(x->face_count, y->face_count);
        assert_int_equal(x->handle_count, y->handle_count);
        assert_int_equal(x->vertex_count, y->vertex_count);
        assert_int_equal(x->boundary_count, y->boundary_count);
        assert_int_equal(x->handle_vertex_count, y->handle_vertex_count);
        assert_int_equal(x->free_count, y->free_count);
        assert_int_equal(x->part_count, y->part_count);
        assert_memory_equal(x->welded, y->welded, sizeof(uint32_t) * x->n);
        assert_memory_equal(x->rest, y->rest, sizeof(float) * 3 * x->n);
        assert_memory_equal(x->nbr_offset, y->nbr_offset, sizeof(uint32_t) * (x->n + 1));
        assert_memory_equal(x->nbr, y->nbr, sizeof(uint32_t) * x->nbr_offset[x->n]);
        assert_memory_equal(x->faces, y->faces, sizeof(uint32_t) * 3 * x->face_count);
        assert_memory_equal(x->role, y->role, x->n);
        assert_memory_equal(x->handle_of, y->handle_of, sizeof(uint32_t) * x->n);
        assert_memory_equal(x->handle_request, y->handle_request, sizeof(uint32_t) * x->handle_count);
        assert_memory_equal(x->vertices, y->vertices, sizeof(uint32_t) * x->vertex_count);
        assert_memory_equal(x->boundary, y->boundary, sizeof(uint32_t) * x->boundary_count);
        assert_memory_equal(x->handle_vertices, y->handle_vertices, sizeof(uint32_t) * x->handle_vertex_count);
        assert_memory_equal(x->parts, y->parts, sizeof(uint32_t) * x->part_count);
        assert_int_equal(x->view.n, y->view.n);
        assert_int_equal(x->view.handle_count, y->view.handle_count);
        assert_ptr_equal(x->view.role, x->role);
        assert_ptr_equal(x->view.handle_of, x->handle_of);
    }
}

/* roi_set_rehandle, the grab's ROI on a prebound part: on every part of Spot
 * (k = 7), one and two fingers at every 23rd vertex and one wide disc, the part's own set (built
 * and unhandled as the prebinding does) with the handles put on it is what
 * roi_set_build gives for them, field for field; where it declines, roi_set_build
 * gives another ROI (the disc reaches the ring or past the part). */
static void test_deform_system_rehandled_part_is_what_roi_set_build_gives(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const mesh_component_t *mc = mesh_of(f);
    uint32_t taken = 0, declined = 0;
    for (uint32_t part = 0; part < r->part_count; part++) {
        uint32_t list[4096], count = 0;
        for (uint32_t v = 0; v < mc->topology.welded_count && count < 4096; v++)
            if (r->part_of_vertex[v] == part && mc->topology.vf_offset[v + 1] > mc->topology.vf_offset[v])
                list[count++] = v;
        if (!count)
            continue;
        roi_handle_t one = {.vertex = list[0], .radius = ROI_HANDLE_VERTEX_ONLY};
        roi_desc_t pd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = r, .handles = &one,
                         .handle_count = 1};
        for (uint32_t i = 0; i < count; i += 23) {
            roi_handle_t h[2] = {{.vertex = list[i]}, {.vertex = list[(i + count / 2) % count]}};
            for (uint32_t hc = 1; hc <= 3 && !(hc == 2 && h[0].vertex == h[1].vertex); hc++) {
                if (hc == 3) /* one wide disc: it reaches past most parts */
                    h[0].radius = 0.15f * (float)mesh_bbox_diagonal(mc->rest.positions, mc->rest.vertex_count);
                roi_set_t pre, built;
                assert_int_equal(roi_set_build(&pd, &pre, NULL), 0);
                roi_set_unhandle(&pre);
                roi_desc_t gd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = r,
                                 .handles = h, .handle_count = hc == 3 ? 1 : hc};
                int rc = roi_set_rehandle(&gd, &pre);
                assert_int_equal(roi_set_build(&gd, &built, NULL), 0);
                if (rc == 0) {
                    assert_roi_sets_equal(&pre, &built);
                    taken++;
                } else {
                    assert_int_equal(rc, MT_ERR_UNSUPPORTED);
                    assert_true(built.count != 1 || built.rois[0].n != pre.rois[0].n ||
                                built.rois[0].boundary_count != pre.rois[0].boundary_count ||
                                built.rois[0].grown_rings > 0);
                    declined++;
                }
                roi_set_free(&pre);
                roi_set_free(&built);
            }
        }
    }
    print_message("  %u grabs took the part's own ROI, %u were built\n", taken, declined);
    assert_true(taken > 20);
    assert_true(declined > 0);
}

/* A grabbed part's prebound state is used, not bound again: while the finger
 * holds it no prebinding job binds the same part (it competed with the grab
 * frame's rendering), and on release the state goes back to the cache at
 * once, its warm start rewound, so a second grab with the same drag shows the
 * first grab's poses bit for bit. */
static void test_deform_system_grabbed_part_goes_back_on_release(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    for (int i = 0; i < 20; i++) { /* every part that can be */
        jobs_wait_idle(f->jobs);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    }
    df = deform_of(f);
    uint32_t before = df->prebound;
    uint32_t best = MESH_NONE, best_size = 0;
    for (uint32_t part = 0; part < r->part_count; part++) {
        uint32_t size;
        vertex_in_part(f, part, &size);
        if (size > best_size)
            best = part, best_size = size;
    }
    uint32_t v = vertex_in_part(f, best, NULL);
    const mesh_component_t *mc = mesh_of(f);
    size_t n3 = 3 * (size_t)mc->rest.vertex_count;
    float *first = malloc(sizeof(float) * n3);
    assert_non_null(first);
    const float t[3] = {0.0f, 0.03f, 0.01f};
    for (int round = 0; round < 2; round++) {
        ecs_entity_t h = grab(f, 4, v);
        assert_int_equal(handle_move(f->w, &f->sc, h, t), 0);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        df = deform_of(f);
        assert_true(df->last_bind_prebound);
        assert_true(df->last_bind_rehandled); /* the part's own ROI: none built at the grab */
        assert_int_equal(df->prebound, before - 1);
        for (int i = 0; i < 10; i++) { /* the job thread has all the time it wants */
            jobs_wait_idle(f->jobs);
            assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
            assert_int_equal(deform_of(f)->prebound, before - 1);
        }
        mc = mesh_of(f);
        if (round == 0)
            memcpy(first, mc->current, sizeof(float) * n3);
        else
            assert_memory_equal(first, mc->current, sizeof(float) * n3);
        assert_int_equal(handle_release(f->w, &f->sc, h), 0);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        assert_int_equal(deform_of(f)->prebound, before); /* back in the release frame, no job */
        assert_int_equal(jobs_outstanding(f->jobs), 0);
    }
    free(first);
}

/* A welded vertex of `part` whose default disc lies inside the part (its own
 * ROI takes it: roi_set_rehandle), as an input vertex; MESH_NONE if none. */
static uint32_t inner_vertex(fixture_t *f, const partition_result_t *r, uint32_t part)
{
    const mesh_component_t *mc = mesh_of(f);
    uint32_t found = MESH_NONE, first = MESH_NONE;
    for (uint32_t v = 0; v < mc->topology.welded_count && first == MESH_NONE; v++)
        if (r->part_of_vertex[v] == part && mc->topology.vf_offset[v + 1] > mc->topology.vf_offset[v])
            first = v;
    if (first == MESH_NONE)
        return MESH_NONE;
    roi_handle_t one = {.vertex = first, .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_desc_t pd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = r, .handles = &one,
                     .handle_count = 1};
    roi_set_t pre;
    if (roi_set_build(&pd, &pre, NULL))
        return MESH_NONE;
    roi_set_unhandle(&pre);
    for (uint32_t v = 0; v < mc->topology.welded_count && found == MESH_NONE; v += 7) {
        if (r->part_of_vertex[v] != part || mc->topology.vf_offset[v + 1] == mc->topology.vf_offset[v])
            continue;
        roi_handle_t h = {.vertex = v};
        roi_desc_t gd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = r, .handles = &h,
                         .handle_count = 1};
        if (roi_set_rehandle(&gd, &pre) == 0)
            found = mc->topology.welded_rep[v];
        roi_set_unhandle(&pre);
    }
    roi_set_free(&pre);
    return found;
}

/* Two input vertices, one inside each of two parts that touch, whose discs
 * lie inside their parts but whose ROIs Algorithm 3.1 merges into one. */
static void touching_pair(fixture_t *f, const partition_result_t *r, uint32_t v[2])
{
    const mesh_component_t *mc = mesh_of(f);
    v[0] = v[1] = MESH_NONE;
    for (uint32_t k = 0; k < r->adjacency_count && v[1] == MESH_NONE; k++) {
        uint32_t a = inner_vertex(f, r, r->adjacency[2 * k]), b = inner_vertex(f, r, r->adjacency[2 * k + 1]);
        if (a == MESH_NONE || b == MESH_NONE)
            continue;
        roi_handle_t h[2] = {{.vertex = mc->topology.weld[a]}, {.vertex = mc->topology.weld[b]}};
        roi_desc_t rd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = r, .handles = h,
                         .handle_count = 2};
        roi_set_t s;
        assert_int_equal(roi_set_build(&rd, &s, NULL), 0);
        if (s.count == 1)
            v[0] = a, v[1] = b;
        roi_set_free(&s);
    }
}

/* Two fingers on two prebound parts that touch: Algorithm 3.1 makes one ROI
 * of them, which no prebound part is, so it binds on the job thread. In the
 * frame of the touch each part still bends under its finger (its prebound
 * state on its own ROI); when the merged binding is ready it goes on from
 * the pose shown (no vertex jumps by more than a small share of the drag in
 * that frame), and the parts' states go back to the cache. */
static void touching_parts_bend_in_the_touch_frame(fixture_t *f, bool volume)
{
    settle(f);
    if (volume) {
        deform_of(f)->volume_want = true;
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        assert_true(deform_of(f)->volume_on);
    }
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    for (int i = 0; i < 20; i++) { /* every part that can be */
        jobs_wait_idle(f->jobs);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    }
    const mesh_component_t *mc = mesh_of(f);
    uint32_t v[2];
    touching_pair(f, r, v);
    assert_true(v[1] != MESH_NONE); /* Spot at k = 7: a leg and the body */
    df = deform_of(f);
    uint32_t before = df->prebound;
    const float t[2][3] = {{0.0f, 0.03f, 0.01f}, {0.02f, 0.0f, -0.01f}};
    ecs_entity_t held[2];
    for (int k = 0; k < 2; k++) {
        held[k] = grab(f, (uint32_t)k, v[k]);
        assert_int_equal(handle_move(f->w, &f->sc, held[k], t[k]), 0);
    }
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    df = deform_of(f);
    mc = mesh_of(f);
    assert_true(df->bind_pending); /* the merged ROI binds on the job thread */
    assert_int_equal(df->last_interim, 2);
    assert_int_equal(df->roi_count, 2); /* the parts' own ROIs, shown as the ROIs (the tint, the latency) */
    assert_int_equal(df->prebound, before - 2);
    for (int k = 0; k < 2; k++) /* bent in the touch's frame, towards its finger */
        for (int c = 0; c < 3; c++)
            if (t[k][c] != 0.0f)
                assert_true((mc->current[3 * v[k] + c] - mc->rest.positions[3 * v[k] + c]) * t[k][c] > 0.0f);
    /* The fingers move on (the job done meanwhile); the hand-over frame and
     * those after it. A merged binding that replaced the pose at once would
     * move the seam between the parts by the whole difference between its
     * pose and theirs in one frame (0.02 for a 0.032 drag: the interim
     * parts hold the seam at rest); spread over the fade, every frame moves
     * less than a quarter of the drag. */
    size_t n3 = 3 * (size_t)mc->rest.vertex_count;
    float *shown = malloc(sizeof(float) * n3);
    assert_non_null(shown);
    for (int k = 0; k < 2; k++)
        assert_int_equal(handle_move(f->w, &f->sc, held[k], (float[3]){1.1f * t[k][0], 1.1f * t[k][1],
                                                                      1.1f * t[k][2]}), 0);
    jobs_wait_idle(f->jobs);
    double worst = 0.0;
    for (int frame = 0; frame < 8; frame++) {
        memcpy(shown, mesh_of(f)->current, sizeof(float) * n3);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
        double jump = 0.0;
        for (size_t i = 0; i < n3; i++)
            jump = fmax(jump, fabs((double)mesh_of(f)->current[i] - shown[i]));
        worst = fmax(worst, jump);
    }
    print_message("  hand-over: at most %.5f a frame (drag 0.032)\n", worst);
    assert_true(worst < 0.008);
    df = deform_of(f);
    assert_false(df->bind_pending);
    assert_int_equal(df->roi_count, 1);
    assert_int_equal(df->interim_count, 0);
    assert_int_equal(df->prebound, before); /* the interim parts' states are back */
    for (int k = 0; k < 2; k++) /* the merged pose follows the fingers */
        for (int c = 0; c < 3; c++)
            if (t[k][c] != 0.0f)
                assert_true((mesh_of(f)->current[3 * v[k] + c] - mc->rest.positions[3 * v[k] + c]) * t[k][c] > 0.0f);
    for (int k = 0; k < 2; k++)
        assert_int_equal(handle_release(f->w, &f->sc, held[k]), 0);
    settle(f);
    assert_int_equal(deform_of(f)->prebound, before);
    free(shown);
}

static void test_deform_system_default_touching_parts_bend_in_the_touch_frame(void **state)
{
    touching_parts_bend_in_the_touch_frame(*state, false);
}

/* The same with Volume on: the parts come with their volume states. */
static void test_deform_system_default_touching_parts_with_volume_bend_in_the_touch_frame(void **state)
{
    touching_parts_bend_in_the_touch_frame(*state, true);
}

/* A finger down where it touched (no move yet) on a prebound part: rest is
 * the solve's answer, so the touch's frame shows rest and solves nothing;
 * the first move solves and bends the part. */
static void test_deform_system_default_unmoved_finger_is_not_solved(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    prebind_all(f, r);
    uint32_t part;
    assert_int_equal(separate_parts(f, r, 1, &part), 1);
    uint32_t v = vertex_in_part(f, part, NULL);
    ecs_entity_t held = grab(f, 0, v);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    const mesh_component_t *mc = mesh_of(f);
    assert_true(deform_of(f)->last_bind_prebound);
    assert_int_equal(deform_of(f)->roi_count, 1);
    assert_int_equal(deform_of(f)->last_solves, 0);
    assert_memory_equal(mc->current, mc->rest.positions, sizeof(float) * 3 * mc->rest.vertex_count);
    assert_int_equal(handle_move(f->w, &f->sc, held, (float[3]){0.0f, 0.02f, 0.01f}), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    mc = mesh_of(f);
    assert_int_equal(deform_of(f)->last_solves, 1);
    assert_true(mc->current[3 * v + 1] - mc->rest.positions[3 * v + 1] > 0.0f);
    assert_int_equal(handle_release(f->w, &f->sc, held), 0);
    settle(f);
}

/* Holds the only worker until cleared, so that a test sees jobs queued. */
static atomic_int g_hold_worker;

static int hold_worker(void *user)
{
    (void)user;
    while (atomic_load(&g_hold_worker))
        nanosleep(&(struct timespec){.tv_nsec = 1000000}, NULL);
    return 0;
}

/* Two fingers down on two parts that touch, not moved yet: the interim
 * parts' handles are added on the job thread (ahead of the merged bind), the
 * touch's frame shows rest; while that job waits they are not solved; one
 * finger lifts meanwhile and the other moves: when the jobs are done every
 * state is back in the cache or in use, and the held part bends. */
static void test_deform_system_default_unmoved_touching_parts_get_handles_on_the_job_thread(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    prebind_all(f, r);
    uint32_t v[2];
    touching_pair(f, r, v);
    assert_true(v[1] != MESH_NONE);
    uint32_t before = deform_of(f)->prebound;
    atomic_store(&g_hold_worker, 1);
    assert_int_equal(jobs_submit(f->jobs, hold_worker, NULL, NULL, NULL), 0);
    ecs_entity_t held[2] = {grab(f, 0, v[0]), grab(f, 1, v[1])};
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    const mesh_component_t *mc = mesh_of(f);
    size_t bytes = sizeof(float) * 3 * mc->rest.vertex_count;
    assert_true(deform_of(f)->bind_pending);
    assert_int_equal(deform_of(f)->last_interim, 2);
    assert_int_equal(deform_of(f)->last_interim_deferred, 2);
    assert_int_equal(deform_of(f)->last_solves, 0);
    assert_memory_equal(mc->current, mc->rest.positions, bytes);
    assert_int_equal(handle_move(f->w, &f->sc, held[0], (float[3]){0.0f, 0.02f, 0.01f}), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    assert_memory_equal(mesh_of(f)->current, mesh_of(f)->rest.positions, bytes); /* its handles are not there yet */
    assert_int_equal(handle_release(f->w, &f->sc, held[1]), 0);
    assert_int_equal(handle_move(f->w, &f->sc, held[0], (float[3]){0.0f, 0.03f, 0.01f}), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    atomic_store(&g_hold_worker, 0);
    settle(f);
    mc = mesh_of(f);
    assert_int_equal(deform_of(f)->interim_count, 0);
    assert_int_equal(deform_of(f)->roi_count, 1);
    assert_int_equal(deform_of(f)->prebound, before - 1); /* the held part's state alone is in use */
    assert_true(mc->current[3 * v[0] + 1] - mc->rest.positions[3 * v[0] + 1] > 0.0f);
    assert_int_equal(handle_release(f->w, &f->sc, held[0]), 0);
    settle(f);
    assert_int_equal(deform_of(f)->prebound, before);
}

/* One of the two fingers lifts before the merged binding is ready: the
 * other's part bends on in the next frame (its own ROI again, not waiting
 * for the stale job), and every state goes back when it lifts too. */
static void test_deform_system_default_finger_lifts_before_the_merged_bind(void **state)
{
    fixture_t *f = *state;
    settle(f);
    const parts_t *p = ecs_get(f->w, f->model, f->sc.parts);
    const partition_result_t *r = segment_result(p->seg, 7);
    const deform_t *df = prebind_all(f, r);
    for (int i = 0; i < 20; i++) {
        jobs_wait_idle(f->jobs);
        assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    }
    uint32_t v[2];
    touching_pair(f, r, v);
    assert_true(v[1] != MESH_NONE);
    uint32_t before = deform_of(f)->prebound;
    const float t[3] = {0.0f, 0.03f, 0.01f};
    ecs_entity_t held[2];
    for (int k = 0; k < 2; k++) {
        held[k] = grab(f, (uint32_t)k, v[k]);
        assert_int_equal(handle_move(f->w, &f->sc, held[k], t), 0);
    }
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    assert_int_equal(deform_of(f)->last_interim, 2);
    assert_int_equal(handle_release(f->w, &f->sc, held[0]), 0);
    assert_int_equal(handle_move(f->w, &f->sc, held[1], (float[3]){0.0f, 0.04f, 0.01f}), 0);
    assert_int_equal(ecs_progress(f->w, 1.0 / 60.0), 0);
    const mesh_component_t *mc = mesh_of(f);
    assert_true(mc->current[3 * v[1] + 1] - mc->rest.positions[3 * v[1] + 1] > 0.0f);
    settle(f);
    df = deform_of(f);
    assert_int_equal(df->interim_count, 0);
    assert_int_equal(df->roi_count, 1);
    assert_int_equal(df->prebound, before - 1); /* the held part's state alone is in use */
    assert_int_equal(handle_release(f->w, &f->sc, held[1]), 0);
    settle(f);
    assert_int_equal(deform_of(f)->prebound, before);
    assert_memory_equal(mesh_of(f)->current, mesh_of(f)->rest.positions,
                        sizeof(float) * 3 * mesh_of(f)->rest.vertex_count);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_deform_system_grab_drag_release, setup_laplacian, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_bad_calls, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_two_far_handles_every_solver, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_prebound_grab_answers_in_the_same_frame, setup_laplacian,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_big_prebound_grab_goes_to_the_job_thread, setup_laplacian,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_grab_settles_on_the_finger, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_ten_fingers_in_the_same_frame, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_four_parts_in_the_same_frame, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_still_part_is_not_solved_again, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_four_parts_with_volume_in_the_same_frame, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_rehandled_part_is_what_roi_set_build_gives, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_grabbed_part_goes_back_on_release, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_touching_parts_bend_in_the_touch_frame, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_touching_parts_with_volume_bend_in_the_touch_frame,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_finger_lifts_before_the_merged_bind, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_unmoved_finger_is_not_solved, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_default_unmoved_touching_parts_get_handles_on_the_job_thread,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_deform_system_volume_toggle, setup_laplacian, teardown),
        cmocka_unit_test(test_deform_system_volume_refused_on_open_mesh),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
