/* Deform systems: the model's handles → ROIs bound on the job thread → solver evaluated → volume corrected (issue 4-5, DESIGN §3-4). */
#include "systems/deform.h"

#include "systems/deform_internal.h"
#include "systems/world.h"

#include "core/clock.h"
#include "core/log.h"
#include "ecs/jobs.h"
#include "mesh/mesh.h"
#include "solver/arap_reach.h"
#include "solver/drive.h"
#include "solver/registry.h"
#include "solver/roi.h"
#include "solver/volume.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* An iterative, warm-started solver (arap-reach, arap) answers each solve
 * with a frame's worth of iterations from where it stood, so after the
 * finger stops it is solved again every frame until its pose settles: a
 * solve that ran at most one iteration (it stopped at its tolerance at once)
 * is settled. A direct solver reports no iterations and is solved once. At
 * most this many frames after the last move (a solver that never reports
 * convergence stops costing CPU). */
#define SETTLE_MAX_FRAMES 120u

/* One frame's solve budget for all the ROIs of a binding together. The
 * solver picks its iterations per solve at bind from its ROI's size
 * (ARAP_REACH_FRAME_FLOPS), one ROI at a time: four fingers on four parts
 * ran four budgets a frame (measured at 20k vertices, four 2.8k-3.5k ROIs:
 * 32 ms of CPU a frame against 8.7 for one). So the deform system splits
 * the same budget over the ROIs it solves in a frame: each gets the same
 * number of iterations (so they converge alike), as many as fit, at least
 * one. ROIs whose fingers did not move and whose last solve had converged
 * are not solved at all, so the budget goes to the parts still moving. */
/* Frames over which the pose shown fades from the interim parts' to the
 * merged binding's when it takes over (bind_job_done). */
#define HANDOVER_FRAMES 4u

#define SOLVE_FRAME_FLOPS ARAP_REACH_FRAME_FLOPS
/* While the fingers hold still (settling), a frame answers no touch: its
 * solve may take twice the budget, so that the pose reaches where it goes
 * in half the frames (issue 13: within 10 frames of the finger stopping;
 * `bench frame` at 20k, one finger on an 11.3k-vertex ROI, one iteration a
 * frame: 18 frames, 9 with two). The cost is the settle's frames only, one
 * more iteration each (about 5 ms of CPU at ROI 10k on the shared 2-core
 * machine), and the cap SOLVE_MAX_ITERATIONS still holds. */
#define SETTLE_BUDGET_SHARE 2.0
#define SOLVE_MAX_ITERATIONS ARAP_REACH_MAX_AUTO

static bool solver_fallback(ecs_world_t *w, const scene_components_t *sc, deform_t *df,
                            const mt_solver_vtable_t *failed, const char *why);

void binding_free(deform_binding_t *b)
{
    if (!b)
        return;
    for (uint32_t r = 0; r < b->rois.count; r++) {
        if (b->states && b->states[r])
            b->vt->release(b->states[r]);
        if (b->solved)
            free(b->solved[r]);
        if (b->t_local)
            free(b->t_local[r]);
        if (b->previous)
            free(b->previous[r]);
        if (b->t_solved)
            free(b->t_solved[r]);
        if (b->taken)
            roi_set_free(&b->taken[r].rois);
    }
    free(b->taken);
    volume_set_destroy(&b->vset);
    for (uint32_t r = 0; r < b->rois.count; r++) {
        if (b->vstates)
            volume_state_destroy(&b->vstates[r]);
        if (b->corrected)
            free(b->corrected[r]);
    }
    free(b->vstates);
    free(b->corrected);
    free(b->states);
    free(b->solved);
    free(b->t_local);
    free(b->previous);
    free(b->t_solved);
    free(b->still);
    free(b->t_request);
    free(b->blend_from);
    free(b->handle_of);
    free(b->moves_seen);
    roi_set_free(&b->rois);
    free(b);
}

/* What the job thread gets: read-only views of the rest mesh, its topology
 * and the partition (heap arrays that live as long as the entity; the app
 * destroys the job pool before the meshes), plus copies of the handles. */
typedef struct bind_job {
    ecs_world_t *world;
    const scene_components_t *sc;
    ecs_entity_t entity;
    mesh_topology_t topology;
    const float *rest;
    const partition_result_t *parts;
    const mt_solver_vtable_t *vt;
    const volume_mesh_t *volume_mesh; /* non-NULL: attach volume preservation */
    uint32_t generation;
    uint32_t handle_count;
    roi_handle_t handles[HANDLE_MAX];
    ecs_entity_t entities[HANDLE_MAX];
    deform_binding_t *result;
    deform_binding_t *fast; /* taken from the prebound parts: only set_handles is left */
    bool solver_failed;     /* the failure was the solver's bind (solver_fallback) */
    mt_diag_t diag;
} bind_job_t;

/* Allocates the per-ROI buffers of a binding whose `rois` are built. */
int binding_alloc(deform_binding_t *b, const ecs_entity_t *handles)
{
    uint32_t nr = b->rois.count;
    b->states = calloc(nr ? nr : 1, sizeof *b->states);
    b->solved = calloc(nr ? nr : 1, sizeof *b->solved);
    b->t_local = calloc(nr ? nr : 1, sizeof *b->t_local);
    b->taken = calloc(nr ? nr : 1, sizeof *b->taken);
    b->previous = calloc(nr ? nr : 1, sizeof *b->previous);
    b->t_solved = calloc(nr ? nr : 1, sizeof *b->t_solved);
    b->still = calloc(nr ? nr : 1, 1);
    b->t_request = calloc(3 * (size_t)b->handle_count, sizeof *b->t_request);
    b->handle_of = malloc(sizeof(ecs_entity_t) * (b->handle_count ? b->handle_count : 1));
    b->moves_seen = calloc(b->handle_count ? b->handle_count : 1, sizeof(uint32_t));
    if (!b->states || !b->solved || !b->t_local || !b->taken || !b->previous || !b->t_solved || !b->still ||
        !b->t_request || !b->handle_of || !b->moves_seen)
        return MT_ERR_NOMEM;
    memcpy(b->handle_of, handles, sizeof(ecs_entity_t) * b->handle_count);
    b->unmoved = true; /* bound, or taken from the cache rewound (prebind_retire) */
    for (uint32_t r = 0; r < nr; r++) {
        const roi_t *roi = &b->rois.rois[r];
        /* + guard: solver_solve_checked; zeroed, so that the first solve of a
         * direct solver compares its answer with something defined (solve_settled) */
        b->solved[r] = calloc(solver_result_floats(roi->n), sizeof(float));
        b->t_local[r] = calloc(3 * (size_t)(roi->view.handle_count ? roi->view.handle_count : 1), sizeof(float));
        b->previous[r] = malloc(sizeof(float) * 3 * (size_t)(roi->n ? roi->n : 1));
        b->t_solved[r] = calloc(3 * (size_t)(roi->view.handle_count ? roi->view.handle_count : 1), sizeof(float));
        if (!b->solved[r] || !b->t_local[r] || !b->previous[r] || !b->t_solved[r])
            return MT_ERR_NOMEM;
    }
    return 0;
}

/* The volume correction of one ROI, each vertex labelled with its part
 * (volume.h weighs the parts apart); any thread. */
int roi_volume_bind(const volume_mesh_t *vm, const partition_result_t *parts, const roi_t *roi,
                    volume_state_t **out, mt_diag_t *d)
{
    uint32_t *part = malloc(sizeof(uint32_t) * (roi->n ? roi->n : 1));
    if (!part)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
    for (uint32_t i = 0; i < roi->n; i++)
        part[i] = parts ? parts->part_of_vertex[roi->welded[i]] : 0;
    int err = volume_bind(vm, &(volume_bind_desc_t){.roi = &roi->view, .welded = roi->welded, .part = part}, out, d);
    free(part);
    return err;
}

/* Volume states for every ROI of `b` (any thread: the volume mesh is read-only). */
int binding_attach_volume(deform_binding_t *b, const volume_mesh_t *vm, const partition_result_t *parts,
                                 mt_diag_t *d)
{
    uint32_t nr = b->rois.count;
    if (!b->vstates)
        b->vstates = calloc(nr ? nr : 1, sizeof *b->vstates);
    b->corrected = calloc(nr ? nr : 1, sizeof *b->corrected);
    if (!b->vstates || !b->corrected)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
    for (uint32_t r = 0; r < nr; r++) {
        const roi_t *roi = &b->rois.rois[r];
        if (b->vstates[r]) {
            /* Prebound with the part: only the geodesic weights from the
             * new handles are left (volume.h: O(n log n), no allocation). */
            b->corrected[r] = malloc(sizeof(float) * 3 * roi->n);
            if (!b->corrected[r])
                return mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
            int err = volume_state_set_handles(b->vstates[r], roi->handle_of, d);
            if (err)
                return err;
            continue;
        }
        b->corrected[r] = malloc(sizeof(float) * 3 * roi->n);
        if (!b->corrected[r])
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
        int err = roi_volume_bind(vm, parts, roi, &b->vstates[r], d);
        if (err)
            return err;
    }
    return volume_set_create(b->vstates, nr, &b->vset, d);
}

static int bind_job_run(void *user)
{
    bind_job_t *job = user;
    if (job->fast) {
        int e = prebound_set_handles(job->fast, &job->diag);
        if (!e && job->volume_mesh)
            e = binding_attach_volume(job->fast, job->volume_mesh, job->parts, &job->diag);
        if (e)
            return e;
        job->result = job->fast;
        job->fast = NULL;
        return 0;
    }
    deform_binding_t *b = calloc(1, sizeof *b);
    if (!b)
        return mt_diag_set(&job->diag, MT_ERR_NOMEM, "out of memory");
    b->generation = job->generation;
    b->vt = job->vt;
    b->handle_count = job->handle_count;
    roi_desc_t rd = {.topology = &job->topology, .positions = job->rest, .parts = job->parts,
                     .handles = job->handles, .handle_count = job->handle_count};
    int err = roi_set_build(&rd, &b->rois, &job->diag);
    if (err) {
        free(b);
        return err;
    }
    if (binding_alloc(b, job->entities)) {
        binding_free(b);
        return mt_diag_set(&job->diag, MT_ERR_NOMEM, "out of memory");
    }
    mt_solver_options_t opt = {0};
    for (uint32_t r = 0; r < b->rois.count; r++) {
        if ((err = solver_bind_checked(job->vt, &b->rois.rois[r].view, &opt, &b->states[r], &job->diag))) {
            binding_free(b);
            job->solver_failed = true;
            return err;
        }
    }
    if (job->volume_mesh && (err = binding_attach_volume(b, job->volume_mesh, job->parts, &job->diag))) {
        binding_free(b);
        return err;
    }
    job->result = b;
    return 0;
}

static void bind_job_done(void *user, int status)
{
    bind_job_t *job = user;
    deform_t *df = ecs_is_alive(job->world, job->entity) ? ecs_get(job->world, job->entity, job->sc->deform) : NULL;
    if (df) {
        df->bind_pending = false;
        if (status == 0 && job->result->generation == df->generation) {
            if (df->interim_count && df->interim[0]->generation == df->generation) {
                /* The hand-over: the merged binding goes on from the
                 * interim parts' pose shown, so nothing jumps. */
                const mesh_component_t *mc = ecs_get(job->world, job->entity, job->sc->mesh);
                if (mc)
                if (mc) {
                    warm_from_shown(job->result, mc);
                    /* Its seams were held at rest by both interim rings and
                     * are free now: the merged solve moves them by up to
                     * about the drag at once (two fingers on Spot, 0.02 of a
                     * 0.032 drag), so the pose shown fades from the interim's
                     * to the merged binding's over HANDOVER_FRAMES. */
                    size_t n3 = 3 * (size_t)mc->rest.vertex_count;
                    job->result->blend_from = malloc(sizeof(float) * (n3 ? n3 : 1));
                    if (job->result->blend_from) {
                        memcpy(job->result->blend_from, mc->current, sizeof(float) * n3);
                        job->result->blend_left = HANDOVER_FRAMES;
                    }
                }
                interim_retire(df);
            }
            prebind_retire(df, df->bound);
            df->bound = job->result;
            job->result = NULL;
            df->error = 0;
            df->dirty = true;
            df->last_bind_wait = mt_now() - df->change_time;
            MT_INFO("deform", "bound %u %sROI(s) for %u handle(s) in %.1f ms (set_handles %.1f ms, on the job thread)",
                    df->bound->rois.count, df->last_bind_prebound ? "prebound " : "", df->bound->handle_count,
                    1e3 * df->last_bind_wait, 1e3 * df->bound->seconds_handles);
        } else if (status != 0 && job->solver_failed && solver_fallback(job->world, job->sc, df, job->vt,
                                                                         job->diag.msg)) {
            /* The default solver binds at the next frame. */
        } else if (status != 0) {
            df->error = status;
            snprintf(df->error_msg, sizeof df->error_msg, "%s",
                     status == JOBS_CANCELLED ? "cancelled" : job->diag.msg);
            MT_WARN("deform", "cannot bind the handles: %s", df->error_msg);
        }
        /* A stale result (the handles changed meanwhile) is dropped; the
         * bind system starts the next job. */
    }
    if (df) {
        prebind_retire(df, job->result); /* stale */
        prebind_drop(df, job->fast);     /* its set_handles failed */
    } else {
        binding_free(job->result);
        binding_free(job->fast);
    }
    free(job);
}

static void handles_changed(deform_t *df)
{
    df->generation++;
    df->error = 0;
    df->dirty = true;
    df->change_time = mt_now();
}

/* The wanted state others wrote (deform.h): the solver by name, volume
 * preservation on or off. */
static void apply_wants(ecs_world_t *w, const scene_components_t *sc, deform_t *df, const mesh_component_t *mc)
{
    if (df->solver_want[0]) {
        const mt_solver_vtable_t *vt = solver_find(df->solver_want);
        const mt_solver_vtable_t *now = df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME);
        df->solver_error = vt ? 0 : MT_ERR_INVALID;
        if (!vt)
            notice_post(w, sc, "there is no solver named '%s': %s stays", df->solver_want, now ? now->name : "none");
        else if (df->solver != vt) {
            df->solver = vt;
            handles_changed(df);
        }
        df->solver_want[0] = 0;
    }
    if (df->volume_want == df->volume_on)
        return;
    if (df->volume_want && !df->volume_mesh) {
        volume_mesh_t *vm = NULL;
        mt_diag_t d = {{0}};
        int err = volume_mesh_create(&(volume_mesh_desc_t){.topology = &mc->topology, .positions = mc->rest.positions},
                                     &vm, &d);
        if (err) {
            df->volume_want = false;
            df->volume_error = err;
            snprintf(df->volume_error_msg, sizeof df->volume_error_msg, "%s", d.msg);
            notice_post(w, sc, "volume preservation unavailable: %s", d.msg);
            control_request_t *rq = control_done_find(w, sc, df->volume_request);
            if (rq)
                control_answer(rq, err, "%s", d.msg);
            return;
        }
        df->volume_mesh = vm;
        df->volume_rest = volume_mesh_rest_volume(vm);
        df->volume_shown = df->volume_rest;
    }
    df->volume_on = df->volume_want;
    df->volume_error = 0;
    df->dirty = true;
    /* On: the binding needs volume states, so bind again (the prebound path
     * makes that immediate). Off: the next solve shows v' at once. */
    if (df->volume_on && df->bound && !df->bound->vset)
        handles_changed(df);
}

/* The model's handles in index order (handle_t.index): entities and
 * grabbed input vertices. */
static uint32_t gather_handles(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t model,
                               ecs_entity_t out[HANDLE_MAX], uint32_t vertex[HANDLE_MAX])
{
    ecs_entity_t by_index[HANDLE_MAX] = {{0}};
    uint32_t v[HANDLE_MAX] = {0};
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->handle}}, &it);
    while (ecs_iter_next(&it)) {
        const handle_t *h = it.fields[0];
        if (ecs_entity_eq(h->model, model) && h->index < HANDLE_MAX) {
            by_index[h->index] = it.entity;
            v[h->index] = h->vertex;
        }
    }
    uint32_t n = 0;
    for (uint32_t i = 0; i < HANDLE_MAX; i++)
        if (by_index[i].id) {
            out[n] = by_index[i];
            vertex[n++] = v[i];
        }
    return n;
}

/* A warm-started solver's states put at the pose shown (mc->current, the
 * ROIs' vertices through their welded representatives), so that a binding
 * taking over from others goes on from what the user sees. */
void warm_from_shown(deform_binding_t *b, const mesh_component_t *mc)
{
    if (b->vt != solver_arap_reach())
        return;
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        for (uint32_t i = 0; i < roi->n; i++)
            memcpy(b->previous[r] + 3 * (size_t)i, mc->current + 3 * (size_t)mc->topology.welded_rep[roi->welded[i]],
                   sizeof(float) * 3);
        arap_reach_warm(b->states[r], b->previous[r]);
        if (b->unmoved && memcmp(b->previous[r], roi->rest, sizeof(float) * 3 * (size_t)roi->n))
            b->unmoved = false;
    }
}

/* Bind (phase ROI_BIND): applies the wanted state, notices a changed set of
 * handles, and when no job is running starts a bind job for it; the last
 * result stays on screen meanwhile. */
static void bind_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->deform, sc->mesh}}, &it);
    while (ecs_iter_next(&it)) {
        deform_t *df = it.fields[0];
        const mesh_component_t *mc = it.fields[1];
        apply_wants(w, sc, df, mc);
        ecs_entity_t set[HANDLE_MAX];
        uint32_t vertex[HANDLE_MAX];
        uint32_t n = gather_handles(w, sc, it.entity, set, vertex);
        if (n != df->handle_count || memcmp(set, df->set, sizeof set[0] * n)) {
            memcpy(df->set, set, sizeof set[0] * n);
            df->handle_count = n;
            handles_changed(df);
        }
        if (df->interim_count && df->interim[0]->generation != df->generation)
            interim_retire(df); /* a finger came or went: bound anew below */
        if (n == 0) {
            if (df->bound) {
                prebind_retire(df, df->bound); /* released: its parts wait for the next grab */
                df->bound = NULL;
                df->dirty = true;
            }
            continue;
        }
        if (df->bind_pending && df->interim_generation != df->generation) {
            /* The job binds a handle set that changed meanwhile (a finger
             * lifted or came): the parts under the fingers bend now, not
             * when the stale job is done. */
            const parts_t *p = world_get(w, it.entity, sc->parts);
            roi_handle_t hs[HANDLE_MAX];
            for (uint32_t i = 0; i < n; i++)
                hs[i] = (roi_handle_t){.vertex = mc->topology.weld[vertex[i] < mc->rest.vertex_count ? vertex[i] : 0]};
            if (p && !p->pending && p->seg)
                interim_start(w, sc, df, it.entity, mc, segment_result(p->seg, p->k),
                              df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME),
                              df->volume_on ? df->volume_mesh : NULL, hs, set, n);
        }
        if (df->bind_pending || (df->bound && df->bound->generation == df->generation) ||
            df->error || !jr || !jr->jobs)
            continue;
        if (df->interim_count == 1 && df->interim[0]->generation == df->generation &&
            df->interim[0]->handle_count == n) {
            if (df->interim[0]->handles_pending)
                continue; /* its handles are still being added: it stays when they are */
            /* The interim part is all the handle set needs (the fingers on
             * other parts lifted): it stays, as the binding. */
            prebind_retire(df, df->bound);
            df->bound = df->interim[0];
            df->interim_count = 0;
            df->last_bind_prebound = df->last_bind_rehandled = true;
            continue;
        }
        /* Parts first: a grab during partitioning waits (the model shows that
         * its parts are still being prepared) rather than binding twice. */
        const parts_t *p = world_get(w, it.entity, sc->parts);
        if (p && p->pending)
            continue;
        bind_job_t *job = calloc(1, sizeof *job);
        if (!job)
            continue;
        job->world = w;
        job->sc = sc;
        job->entity = it.entity;
        job->topology = mc->topology;
        job->rest = mc->rest.positions;
        job->parts = p && p->seg ? segment_result(p->seg, p->k) : NULL;
        job->vt = df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME);
        job->volume_mesh = df->volume_on ? df->volume_mesh : NULL;
        job->generation = df->generation;
        for (uint32_t i = 0; i < n; i++) {
            uint32_t v = vertex[i] < mc->rest.vertex_count ? vertex[i] : 0;
            job->handles[job->handle_count] = (roi_handle_t){.vertex = mc->topology.weld[v]};
            job->entities[job->handle_count++] = set[i];
        }
        roi_desc_t rd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = job->parts,
                         .handles = job->handles, .handle_count = job->handle_count};
        if (df->bound && df->bound->generation != df->generation) {
            /* Stale (never solved again; its last pose stays on screen until
             * the new binding shows): its prebound parts go back now, so a
             * finger added beside a held one can take them again. */
            prebind_retire(df, df->bound);
            df->bound = NULL;
        }
        double cpu0 = mt_thread_cpu_now();
        deform_binding_t *fast = job->vt ? bind_from_prebound(df, &rd, job->entities, job->vt) : NULL;
        double cpu_match = mt_thread_cpu_now() - cpu0;
        df->last_bind_rehandled = fast && fast->rehandled;
        if (fast && !prebound_fits_frame(fast)) {
            /* Too much for one frame (a big part, a dense mesh): the handles
             * are added on the job thread; the frame goes on meanwhile. */
            job->fast = fast;
            df->last_bind_prebound = true;
            if (jobs_submit(jr->jobs, bind_job_run, bind_job_done, job, NULL) != 0) {
                prebind_retire(df, fast);
                free(job);
                continue;
            }
            df->bind_pending = true;
            continue;
        }
        mt_diag_t fd = {{0}};
        if (fast && prebound_set_handles(fast, &fd)) {
            MT_WARN("deform", "%s", fd.msg);
            prebind_drop(df, fast);
            fast = NULL;
        }
        if (fast && job->volume_mesh && binding_attach_volume(fast, job->volume_mesh, job->parts, &fd)) {
            MT_WARN("deform", "%s", fd.msg);
            prebind_drop(df, fast);
            fast = NULL;
        }
        if (fast) {
            df->bound = fast;
            df->dirty = true;
            df->error = 0;
            df->last_bind_prebound = true;
            df->last_bind_wait = mt_now() - df->change_time;
            /* The frame thread's CPU apart from its wall time: on a busy
             * machine the wall is what the scheduler gave, the CPU what the
             * grab costs (ROI and match, then set_handles and volume). */
            MT_INFO("deform", "bound %u prebound ROI(s) for %u handle(s) in %.2f ms (set_handles %.2f ms; frame "
                    "thread CPU: ROI %.2f ms, handles %.2f ms)", fast->rois.count, fast->handle_count,
                    1e3 * df->last_bind_wait, 1e3 * fast->seconds_handles, 1e3 * cpu_match,
                    1e3 * (mt_thread_cpu_now() - cpu0 - cpu_match));
            free(job);
            continue;
        }
        df->last_bind_prebound = false;
        if (!job->vt) {
            free(job);
            continue;
        }
        /* The interim parts first: the handles they leave to the job thread
         * go ahead of the merged bind (interim_start). */
        if (df->interim_generation != df->generation)
            interim_start(w, sc, df, it.entity, mc, job->parts, job->vt, job->volume_mesh, job->handles,
                          job->entities, job->handle_count);
        if (jobs_submit(jr->jobs, bind_job_run, bind_job_done, job, NULL) != 0) {
            free(job);
            continue;
        }
        df->bind_pending = true;
    }
}

/* What others read of the bound ROIs (deform.h): how many, their
 * generation, and which vertices move (1) or are the fixed ring (2). The
 * mask is made when the ROIs change (an event), into buffers allocated once
 * per model. */
static void publish(deform_t *df, const mesh_component_t *mc)
{
    bool current = df->bound && df->bound->generation == df->generation;
    deform_binding_t *const *list = &df->bound;
    uint32_t count = current ? 1 : 0;
    if (!current && df->interim_count && df->interim[0]->generation == df->generation)
        list = df->interim, count = df->interim_count; /* the parts that stand in for it */
    df->roi_count = 0;
    for (uint32_t i = 0; i < count; i++)
        df->roi_count += list[i]->rois.count;
    df->prebound = prebind_count(df->prebind);
    /* The interim parts are other ROIs for the same generation: the top bit
     * tells them apart (2^31 handle changes are not a session's). */
    uint32_t g = count && df->handle_count > 0 ? list[0]->generation | (current ? 0u : 0x80000000u) : 0;
    if (g == df->roi_generation)
        return;
    df->roi_generation = g;
    uint32_t n = mc->rest.vertex_count, nw = mc->topology.welded_count;
    if (!g)
        return;
    if (!df->roi_mask)
        df->roi_mask = malloc(n ? n : 1);
    if (!df->welded_mark)
        df->welded_mark = malloc(nw ? nw : 1);
    if (!df->roi_mask || !df->welded_mark)
        return;
    /* Welded marks first, then per input vertex (duplicates share a mark). */
    uint8_t *wm = df->welded_mark;
    memset(wm, 0, nw);
    for (uint32_t k = 0; k < count; k++)
        for (uint32_t r = 0; r < list[k]->rois.count; r++) {
            const roi_t *roi = &list[k]->rois.rois[r];
            for (uint32_t i = 0; i < roi->vertex_count; i++)
                wm[roi->vertices[i]] = 1;
        }
    for (uint32_t k = 0; k < count; k++)
        for (uint32_t r = 0; r < list[k]->rois.count; r++) {
            const roi_t *roi = &list[k]->rois.rois[r];
            for (uint32_t i = 0; i < roi->boundary_count; i++)
                if (!wm[roi->boundary[i]])
                    wm[roi->boundary[i]] = 2;
        }
    for (uint32_t i = 0; i < n; i++)
        df->roi_mask[i] = wm[mc->topology.weld[i]];
}

/* Writes the shown positions of binding `b`: the ROIs' `shown` arrays over
 * rest. Vertices outside the ROIs stay at rest: they are reset only when the
 * ROIs changed (a released part's vertices go back), not every frame. */
static void show(deform_t *df, mesh_component_t *mc, deform_binding_t *b, const float *const *shown)
{
    if (df->applied_generation != b->generation) {
        memcpy(mc->current, mc->rest.positions, sizeof(float) * 3 * mc->rest.vertex_count);
        df->applied_generation = b->generation;
    }
    roi_set_apply(&b->rois, &mc->topology, shown, mc->current);
    if (b->blend_left) {
        /* The hand-over from the interim parts (bind_job_done): the k-th
         * frame shows k/HANDOVER_FRAMES of the way from the interim's last
         * pose to this solve. */
        float a = (float)(HANDOVER_FRAMES + 1 - b->blend_left) / (float)HANDOVER_FRAMES;
        for (size_t i = 0; i < 3 * (size_t)mc->rest.vertex_count; i++)
            mc->current[i] = b->blend_from[i] + a * (mc->current[i] - b->blend_from[i]);
        if (--b->blend_left)
            df->dirty = true; /* solved and shown again next frame, moved or not */
    }
    mc->positions_dirty = true;
    mc->positions_version++;
}

/* Writes each handle's `reached` (components.h): its grabbed vertex in the
 * solver's pose (before any volume correction) less rest. */
static void publish_reached(ecs_world_t *w, const scene_components_t *sc, const deform_binding_t *b,
                            const mesh_component_t *mc)
{
    for (uint32_t h = 0; h < b->handle_count; h++) {
        handle_t *hh = world_get(w, b->handle_of[h], sc->handle);
        if (!hh || hh->vertex >= mc->rest.vertex_count)
            continue;
        uint32_t wv = mc->topology.weld[hh->vertex];
        for (uint32_t r = 0; r < b->rois.count; r++) {
            const roi_t *roi = &b->rois.rois[r];
            uint32_t lo = 0, hi = roi->n;
            while (lo < hi) { /* welded ids are ascending */
                uint32_t mid = lo + (hi - lo) / 2;
                if (roi->welded[mid] < wv)
                    lo = mid + 1;
                else
                    hi = mid;
            }
            if (lo < roi->n && roi->welded[lo] == wv) {
                for (int c = 0; c < 3; c++)
                    hh->reached[c] = b->solved[r][3 * (size_t)lo + c] - roi->rest[3 * (size_t)lo + c];
                hh->have_reached = true;
                break;
            }
        }
    }
}

/* Did the solve of ROI r just give all it has for its translations? An
 * iterative, warm-started solver that reports its steps (arap-reach): its
 * last global step moved no vertex more than its tolerance. One that
 * reports only iterations: it stopped after at most one (at its tolerance
 * at once), or it repeated the last pose bit for bit (a direct solver with
 * fix-up passes). A direct solver reports no iterations: one solve. */
static bool solve_settled(const deform_binding_t *b, uint32_t r)
{
    if (b->vt == solver_arap_reach()) {
        arap_reach_info_t ai;
        arap_reach_get_info(b->states[r], &ai);
        return ai.iterations_run < ai.iterations || ai.last_step <= ARAP_REACH_DEFAULT_TOLERANCE * ai.diagonal;
    }
    if (!b->vt->stats)
        return true;
    mt_solver_stats_t st = {0};
    b->vt->stats(b->states[r], &st);
    return st.iterations_run <= 1 ||
           !memcmp(b->previous[r], b->solved[r], sizeof(float) * 3 * (size_t)b->rois.rois[r].n);
}

/* Whether binding b has something to solve this frame: a handle of its
 * moved, or its last solve was still settling. */
static bool binding_moved(ecs_world_t *w, const scene_components_t *sc, const deform_binding_t *b)
{
    for (uint32_t h = 0; h < b->handle_count; h++) {
        const handle_t *hh = world_get(w, b->handle_of[h], sc->handle);
        if ((hh ? hh->moves : 0) != b->moves_seen[h])
            return true;
    }
    return false;
}

/* Whether a ROI's handles ask for no translation at all (each exactly 0). */
static bool at_rest_request(const float *t, uint32_t handle_count)
{
    for (uint32_t i = 0; i < 3 * handle_count; i++)
        if (t[i] != 0.0f)
            return false;
    return true;
}

/* Solves binding b for its handles' translations (every ROI when `all`,
 * else those whose translations changed or that are settling) and shows
 * the result, unless the volume system corrects it first. */
static void solve_binding(ecs_world_t *w, const scene_components_t *sc, deform_t *df, mesh_component_t *mc,
                          deform_binding_t *b, bool all, bool moved, bool settling, double flops_elsewhere)
{
    for (uint32_t h = 0; h < b->handle_count; h++) {
        const handle_t *hh = world_get(w, b->handle_of[h], sc->handle);
        for (int c = 0; c < 3; c++)
            b->t_request[3 * h + c] = hh ? hh->t[c] : 0.0f;
        b->moves_seen[h] = hh ? hh->moves : 0;
    }
    if (!b->scaled) {
        /* A solver that keeps volume itself (arap-reach) bounds the whole
         * closed mesh's change: it needs the mesh's volume, once per model. */
        if (!df->closed_volume_known) {
            df->closed_volume = mesh_topology_closed(&mc->topology)
                                    ? fabs(mesh_signed_volume(mc->rest.positions, mc->rest.faces,
                                                              mc->rest.face_count))
                                    : 0.0;
            df->closed_volume_known = true;
        }
        for (uint32_t r = 0; r < b->rois.count && df->closed_volume > 0; r++)
            solver_set_volume_scale(b->vt, b->states[r], df->closed_volume);
        b->scaled = true;
    }
    /* Which ROIs to solve: those whose translations changed, and those
     * whose last solve still moved (settling); with their share of the
     * frame's budget (SOLVE_FRAME_FLOPS). */
    bool reach = b->vt == solver_arap_reach();
    double flops = 0.0;
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        roi_gather_translations(roi, b->t_request, b->t_local[r]);
        size_t t3 = 3 * (size_t)roi->view.handle_count;
        if (all || memcmp(b->t_local[r], b->t_solved[r], sizeof(float) * t3))
            b->still[r] = 0;
        if (reach && !b->still[r]) {
            arap_reach_info_t ai;
            arap_reach_get_info(b->states[r], &ai);
            flops += ai.flops_per_iteration;
        }
    }
    if (reach && flops > 0) {
        double budget = SOLVE_FRAME_FLOPS * (!moved && settling ? SETTLE_BUDGET_SHARE : 1.0);
        double k = floor(budget / (flops + flops_elsewhere));
        uint32_t iters = k < 1 ? 1u : k > SOLVE_MAX_ITERATIONS ? SOLVE_MAX_ITERATIONS : (uint32_t)k;
        for (uint32_t r = 0; r < b->rois.count; r++)
            if (!b->still[r])
                arap_reach_set_iterations(b->states[r], iters, ARAP_REACH_DEFAULT_TOLERANCE);
    }
    bool ok = true, more = false;
    double cpu0 = all ? mt_thread_cpu_now() : 0.0;
    for (uint32_t r = 0; r < b->rois.count && ok; r++) {
        if (b->still[r])
            continue; /* its pose stays what it was: nothing changed for it */
        const roi_t *roi = &b->rois.rois[r];
        if (reach && b->unmoved && at_rest_request(b->t_local[r], roi->view.handle_count)) {
            /* The touch's own frame: the fingers are down where they
             * touched and the state is at rest. Rest is then the solve's
             * answer (the ARAP energy, the pulls and the volume term are
             * all zero there), so it is shown without solving: one
             * iteration of every part under a finger cost that frame 14 ms
             * of the frame thread's CPU at 20k (four fingers) and 107 ms at
             * 160k. The state is left as it was; the first move solves. */
            memcpy(b->solved[r], roi->rest, sizeof(float) * 3 * (size_t)roi->n);
            memset(b->t_solved[r], 0, sizeof(float) * 3 * (size_t)roi->view.handle_count);
            b->still[r] = 1;
            continue;
        }
        df->last_solves++;
        mt_diag_t sd = {{0}};
        size_t n3 = 3 * (size_t)roi->n;
        memcpy(b->previous[r], b->solved[r], sizeof(float) * n3);
        memcpy(b->t_solved[r], b->t_local[r], sizeof(float) * 3 * (size_t)roi->view.handle_count);
        if (solver_solve_checked(b->vt, b->states[r], roi->n, b->t_local[r], b->solved[r], &sd)) {
            if (!solver_fallback(w, sc, df, b->vt, sd.msg))
                MT_WARN("deform", "ROI %u: %s", r, sd.msg);
            ok = false; /* the last result stays on screen */
            continue;
        }
        b->still[r] = solve_settled(b, r);
        more = more || !b->still[r];
        b->unmoved = false;
    }
    if (!ok) {
        b->settle_left = 0;
        memset(b->still, 0, b->rois.count);
        return;
    }
    if (all)
        MT_DEBUG("deform", "first solve of %u ROI(s): %.2f ms of the frame thread's CPU", df->last_solves,
                 1e3 * (mt_thread_cpu_now() - cpu0));
    publish_reached(w, sc, b, mc);
    b->settle_left = !more ? 0 : moved || !settling ? SETTLE_MAX_FRAMES : b->settle_left - 1;
    if (!b->settle_left)
        for (uint32_t r = 0; r < b->rois.count; r++)
            b->still[r] = !memcmp(b->t_local[r], b->t_solved[r],
                                  sizeof(float) * 3 * (size_t)b->rois.rois[r].view.handle_count);
    if (df->volume_on && b->vset)
        b->fresh = true; /* the volume system corrects and shows it */
    else
        show(df, mc, b, (const float *const *)b->solved);
}

/* Solve (phase SOLVE): evaluates the bound solvers when a handle moved (or
 * the binding is new) and shows the result, unless the volume system
 * corrects it first; while a merged ROI binds, the interim parts under the
 * fingers instead (deform.h `interim`). Per frame: no allocation (the
 * bindings hold every buffer). */
static void solve_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->deform, sc->mesh}}, &it);
    while (ecs_iter_next(&it)) {
        deform_t *df = it.fields[0];
        mesh_component_t *mc = it.fields[1];
        publish(df, mc);
        deform_binding_t *b = df->bound;
        bool bound = b && b->generation == df->generation;
        deform_binding_t **list = &df->bound;
        uint32_t count = bound ? 1 : 0;
        if (!bound && df->interim_count && df->interim[0]->generation == df->generation)
            list = df->interim, count = df->interim_count;
        bool all = df->dirty; /* a new binding, or what is shown changed: every ROI */
        bool any = all;
        for (uint32_t i = 0; i < count && !any; i++)
            any = list[i]->settle_left > 0 || binding_moved(w, sc, list[i]);
        if (!any)
            continue;
        df->dirty = false;
        if (!count) {
            /* No handles: the rest shape. A re-bind in flight: keep the last result. */
            if (!b && df->handle_count == 0) {
                memcpy(mc->current, mc->rest.positions, sizeof(float) * 3 * mc->rest.vertex_count);
                df->applied_generation = 0;
                mc->positions_dirty = true;
                mc->positions_version++;
                df->volume_shown = df->volume_rest;
            }
            continue;
        }
        /* The interim parts share one frame's budget, as the ROIs of one
         * binding do (SOLVE_FRAME_FLOPS): each solved binding's iterations
         * count the others' ROIs too. */
        bool go[HANDLE_MAX] = {0}, moved[HANDLE_MAX] = {0};
        double flops[HANDLE_MAX] = {0}, total = 0.0;
        for (uint32_t i = 0; i < count; i++) {
            moved[i] = binding_moved(w, sc, list[i]);
            /* An interim part whose handles the job thread adds waits. */
            go[i] = !list[i]->handles_pending && (all || moved[i] || list[i]->settle_left > 0);
            for (uint32_t r = 0; go[i] && list[i]->vt == solver_arap_reach() && r < list[i]->rois.count; r++) {
                arap_reach_info_t ai;
                arap_reach_get_info(list[i]->states[r], &ai);
                flops[i] += ai.flops_per_iteration;
            }
            total += flops[i];
        }
        df->last_solves = 0;
        for (uint32_t i = 0; i < count; i++)
            if (go[i])
                solve_binding(w, sc, df, mc, list[i], all, moved[i], list[i]->settle_left > 0, total - flops[i]);
    }
}

/* Volume (phase VOLUME, after the solve): one λ per ROI restores the closed
 * mesh's volume (von Funck 2008, DESIGN §4); the corrected positions are
 * shown, the solver keeps its own (thesis fig. 3.12). */
static void volume_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->deform, sc->mesh}}, &it);
    while (ecs_iter_next(&it)) {
        deform_t *df = it.fields[0];
        mesh_component_t *mc = it.fields[1];
        for (uint32_t i = 0; i <= df->interim_count; i++) {
            deform_binding_t *b = i ? df->interim[i - 1] : df->bound;
            if (!b || !b->fresh)
                continue;
            b->fresh = false;
            const float *const *shown = (const float *const *)b->solved;
            volume_report_t total;
            /* Interim parts: each restores its own share (its λ); the
             * volume shown is the last part's report. */
            if (volume_set_correct(b->vset, (const float *const *)b->solved, b->corrected, NULL, &total) == 0) {
                shown = (const float *const *)b->corrected;
                df->volume_shown = total.status == VOLUME_NO_ROOT ? total.before : total.after;
                df->volume_status = total.status;
            }
            show(df, mc, b, shown);
        }
    }
}

/* A plugin that fails -- an error from bind or solve, a non-finite or
 * wrong-sized result (solver_solve_checked) -- is dropped for the rest of the
 * session with a notice, and the built-in default takes over at the next
 * bind (issue 12). Built-in solvers keep their error handling. Returns false
 * when there is nothing to fall back from (`failed` is no plugin, or no
 * longer the model's solver). */
static bool solver_fallback(ecs_world_t *w, const scene_components_t *sc, deform_t *df,
                            const mt_solver_vtable_t *failed, const char *why)
{
    const mt_solver_vtable_t *def = solver_find(SOLVER_DEFAULT_NAME);
    if (!solver_is_plugin(failed) || df->solver != failed || !def)
        return false;
    MT_WARN("deform", "%s: dropping solver '%s' for this session, '%s' takes over", why, failed->name, def->name);
    notice_post(w, sc, "Solver %s failed and was switched off: using %s", failed->name, def->name);
    df->solver = def;
    handles_changed(df);
    return true;
}

/* Frees what one deform component owns (bindings, prebound parts, volume mesh, masks). */
static void deform_remove(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, void *value)
{
    (void)w;
    (void)sc;
    (void)e;
    deform_t *df = value;
    binding_free(df->bound);
    df->bound = NULL;
    for (uint32_t i = 0; i < df->interim_count; i++)
        if (!df->interim[i]->handles_pending) /* else the job's done frees it */
            binding_free(df->interim[i]);
    df->interim_count = 0;
    prebind_destroy(&df->prebind);
    volume_mesh_t *vm = df->volume_mesh;
    volume_mesh_destroy(&vm);
    df->volume_mesh = NULL;
    free(df->roi_mask);
    free(df->welded_mark);
    df->roi_mask = df->welded_mark = NULL;
}

int deform_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(deform_t), &sc->deform)) ||
        (err = world_on_remove(w, sc, sc->deform, deform_remove)))
        return mt_diag_set(d, err, "cannot register the deform component: %s", ecs_last_error_msg(w));
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "roi_bind", .phase = ECS_PHASE_ROI_BIND,
                                                           .fn = bind_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "prebind", .phase = ECS_PHASE_ROI_BIND,
                                                           .fn = prebind_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "solve", .phase = ECS_PHASE_SOLVE,
                                                           .fn = solve_system, .user = sc}, NULL)) ||
        (err = ecs_system_register(w, &(ecs_system_desc_t){.name = "volume", .phase = ECS_PHASE_VOLUME,
                                                           .fn = volume_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the deform systems: %s", ecs_last_error_msg(w));
    return 0;
}
