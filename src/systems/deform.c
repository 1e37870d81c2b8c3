/* Deform systems: the model's handles → ROIs bound on the job thread → solver evaluated → volume corrected (issue 4-5, DESIGN §3-4). */
#include "systems/deform.h"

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

/* A bound set of ROIs for one generation of the handle set. Built on the job
 * thread, installed and used on the frame thread only. */
struct deform_binding {
    uint32_t generation;
    const mt_solver_vtable_t *vt;
    roi_set_t rois;
    void **states;        /* rois.count solver states */
    float **solved;       /* rois.count arrays of n×3 */
    float **t_local;      /* rois.count arrays of handle_count×3 */
    float *t_request;     /* handle requests ×3, request order */
    ecs_entity_t *handle_of; /* handle request -> handle entity */
    uint32_t *moves_seen; /* handle request -> its handle_t.moves at the last solve */
    uint32_t handle_count;
    roi_set_t *prebound;  /* rois.count: the ROI a prebound state was made from (zeroed if none) */
    volume_state_t **vstates; /* rois.count, when bound with volume preservation */
    volume_set_t *vset;
    float **corrected;        /* rois.count arrays of n×3: v'' (never fed back to the solver) */
    bool fresh;               /* `solved` holds this frame's solve; the volume system shows it */
    uint32_t settle_left;     /* frames an iterative solver may still solve after the last move */
    bool scaled;              /* the states know the closed mesh's volume (solver_set_volume_scale) */
    float **previous;         /* rois.count arrays of n×3: the last solve, to tell a repeat (settling) */
    float **t_solved;         /* rois.count arrays of handle_count×3: the translations of the last solve */
    uint8_t *still;           /* rois.count: the last solve had nothing more to give for its translations */
    double seconds_handles;   /* prebound: what set_handles took (wall), for the log */
};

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
#define SOLVE_FRAME_FLOPS ARAP_REACH_FRAME_FLOPS
#define SOLVE_MAX_ITERATIONS ARAP_REACH_MAX_AUTO

/* Prebinding (DESIGN §3.3, issue 4 item 6): after load every part of the
 * current k is bound on the job thread with only its boundary ring fixed
 * (no handles), one part at a time, so that a grab on any single part only
 * adds its handle constraints (set_handles: a Schur complement, no
 * refactorization) and answers in the same frame. Memory is bounded by
 * PREBIND_MAX_ENTRIES and PREBIND_MAX_VERTICES; beyond, the least recently
 * used entry is evicted. A grabbed entry moves into the binding and its part
 * is prebound again after release. */
#define PREBIND_MAX_ENTRIES 32u
#define PREBIND_MAX_VERTICES 400000u
/* A grab on a prebound part adds its handles in the same frame when the
 * estimated cost of set_handles (prebound_cost) stays under this, about 4 ms
 * of CPU on this 2-core machine; beyond, on the job thread, so the frame never
 * stalls (the last result stays on screen for the frame or two it takes). */
#define PREBOUND_SYNC_BUDGET 3.0e6

typedef struct prebound {
    uint32_t part;
    roi_set_t rois;   /* one ROI: the part and its ring */
    void *state;      /* bound with no handles */
    volume_state_t *vstate; /* the volume correction's, bound with no handles (Volume on), else NULL */
    uint64_t used;    /* LRU clock */
} prebound_t;

struct prebind_cache {
    uint32_t k;
    uint32_t edit_generation; /* parts_t.edit_generation the entries and `attempted` are for */
    const mt_solver_vtable_t *vt;
    const volume_mesh_t *volume_mesh; /* the entries carry volume states for it (NULL: none) */
    prebound_t entries[PREBIND_MAX_ENTRIES];
    uint32_t count;
    uint64_t clock;
    uint64_t vertices;
    uint8_t *attempted;   /* part_count flags for this k */
    uint32_t part_count;
    bool pending;
};

static deform_binding_t *bind_from_prebound(deform_t *df, const roi_desc_t *rd, const ecs_entity_t *handles,
                                            const mt_solver_vtable_t *vt);
static int prebound_set_handles(deform_binding_t *b, mt_diag_t *d);
static double prebound_cost(const deform_binding_t *b);
static bool solver_fallback(ecs_world_t *w, const scene_components_t *sc, deform_t *df,
                            const mt_solver_vtable_t *failed, const char *why);

static void prebound_free(const mt_solver_vtable_t *vt, prebound_t *e)
{
    if (e->state)
        vt->release(e->state);
    volume_state_destroy(&e->vstate);
    roi_set_free(&e->rois);
    memset(e, 0, sizeof *e);
}

static void prebind_flush(prebind_cache_t *c)
{
    for (uint32_t i = 0; i < c->count; i++)
        prebound_free(c->vt, &c->entries[i]);
    c->count = 0;
    c->vertices = 0;
    free(c->attempted);
    c->attempted = NULL;
    c->part_count = 0;
}

/* Removes entry i (swap with the last). */
static void prebind_take(prebind_cache_t *c, uint32_t i, prebound_t *out)
{
    *out = c->entries[i];
    c->vertices -= out->rois.rois[0].n;
    c->entries[i] = c->entries[--c->count];
    memset(&c->entries[c->count], 0, sizeof c->entries[0]);
}

/* The parts changed by a hand edit (parts_t.edit_generation, issue 14): the
 * entries of parts that are still exactly as they were stay (their ROI is the
 * same vertex set, so the same factor) under their new part id; those of the
 * parts the edit cut or joined go, and the changed parts are prebound again
 * from scratch on the job thread. Returns MT_ERR_NOMEM (the cache is then
 * flushed whole). */
static int prebind_follow_edit(prebind_cache_t *c, const partition_result_t *res)
{
    uint32_t *size = calloc(res->part_count ? res->part_count : 1, sizeof *size);
    uint8_t *attempted = calloc(res->part_count ? res->part_count : 1, 1);
    if (!size || !attempted) {
        free(size);
        free(attempted);
        prebind_flush(c);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < res->vertex_count; v++)
        if (res->part_of_vertex[v] < res->part_count)
            size[res->part_of_vertex[v]]++;
    for (uint32_t i = 0; i < c->count;) {
        const roi_t *r = &c->entries[i].rois.rois[0];
        uint32_t part = r->vertex_count ? res->part_of_vertex[r->vertices[0]] : MESH_NONE;
        bool same = part < res->part_count && size[part] == r->vertex_count;
        for (uint32_t j = 0; same && j < r->vertex_count; j++)
            same = res->part_of_vertex[r->vertices[j]] == part;
        if (same) {
            c->entries[i].part = part;
            attempted[part] = 1;
            i++;
            continue;
        }
        prebound_t old;
        prebind_take(c, i, &old);
        prebound_free(c->vt, &old);
    }
    free(size);
    free(c->attempted);
    c->attempted = attempted;
    c->part_count = res->part_count;
    return 0;
}

static void binding_free(deform_binding_t *b)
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
        if (b->prebound)
            roi_set_free(&b->prebound[r]);
    }
    free(b->prebound);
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
static int binding_alloc(deform_binding_t *b, const ecs_entity_t *handles)
{
    uint32_t nr = b->rois.count;
    b->states = calloc(nr ? nr : 1, sizeof *b->states);
    b->solved = calloc(nr ? nr : 1, sizeof *b->solved);
    b->t_local = calloc(nr ? nr : 1, sizeof *b->t_local);
    b->prebound = calloc(nr ? nr : 1, sizeof *b->prebound);
    b->previous = calloc(nr ? nr : 1, sizeof *b->previous);
    b->t_solved = calloc(nr ? nr : 1, sizeof *b->t_solved);
    b->still = calloc(nr ? nr : 1, 1);
    b->t_request = calloc(3 * (size_t)b->handle_count, sizeof *b->t_request);
    b->handle_of = malloc(sizeof(ecs_entity_t) * (b->handle_count ? b->handle_count : 1));
    b->moves_seen = calloc(b->handle_count ? b->handle_count : 1, sizeof(uint32_t));
    if (!b->states || !b->solved || !b->t_local || !b->prebound || !b->previous || !b->t_solved || !b->still ||
        !b->t_request || !b->handle_of || !b->moves_seen)
        return MT_ERR_NOMEM;
    memcpy(b->handle_of, handles, sizeof(ecs_entity_t) * b->handle_count);
    for (uint32_t r = 0; r < nr; r++) {
        const roi_t *roi = &b->rois.rois[r];
        b->solved[r] = malloc(sizeof(float) * solver_result_floats(roi->n)); /* + guard: solver_solve_checked */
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
static int roi_volume_bind(const volume_mesh_t *vm, const partition_result_t *parts, const roi_t *roi,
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
static int binding_attach_volume(deform_binding_t *b, const volume_mesh_t *vm, const partition_result_t *parts,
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
            binding_free(df->bound);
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
    binding_free(job->result);
    binding_free(job->fast);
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
        if (n == 0) {
            if (df->bound) {
                binding_free(df->bound);
                df->bound = NULL;
                df->dirty = true;
            }
            continue;
        }
        if (df->bind_pending || (df->bound && df->bound->generation == df->generation) ||
            df->error || !jr || !jr->jobs)
            continue;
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
        deform_binding_t *fast = job->vt ? bind_from_prebound(df, &rd, job->entities, job->vt) : NULL;
        if (fast && prebound_cost(fast) > PREBOUND_SYNC_BUDGET) {
            /* Too much for one frame (a big part, a dense mesh): the handles
             * are added on the job thread; the frame goes on meanwhile. */
            job->fast = fast;
            df->last_bind_prebound = true;
            if (jobs_submit(jr->jobs, bind_job_run, bind_job_done, job, NULL) != 0) {
                binding_free(fast);
                free(job);
                continue;
            }
            df->bind_pending = true;
            continue;
        }
        mt_diag_t fd = {{0}};
        if (fast && prebound_set_handles(fast, &fd)) {
            MT_WARN("deform", "%s", fd.msg);
            binding_free(fast);
            fast = NULL;
        }
        if (fast && job->volume_mesh && binding_attach_volume(fast, job->volume_mesh, job->parts, &fd)) {
            MT_WARN("deform", "%s", fd.msg);
            binding_free(fast);
            fast = NULL;
        }
        if (fast) {
            binding_free(df->bound);
            df->bound = fast;
            df->dirty = true;
            df->error = 0;
            df->last_bind_prebound = true;
            df->last_bind_wait = mt_now() - df->change_time;
            MT_INFO("deform", "bound %u prebound ROI(s) for %u handle(s) in %.2f ms (set_handles %.2f ms)",
                    fast->rois.count, fast->handle_count, 1e3 * df->last_bind_wait, 1e3 * fast->seconds_handles);
            free(job);
            continue;
        }
        df->last_bind_prebound = false;
        if (!job->vt || jobs_submit(jr->jobs, bind_job_run, bind_job_done, job, NULL) != 0) {
            free(job);
            continue;
        }
        df->bind_pending = true;
    }
}

/* ---- prebinding ---------------------------------------------------------- */

typedef struct prebind_job {
    ecs_world_t *world;
    const scene_components_t *sc;
    ecs_entity_t entity;
    mesh_topology_t topology;
    const float *rest;
    const partition_result_t *parts;
    const mt_solver_vtable_t *vt;
    const volume_mesh_t *volume_mesh; /* non-NULL: prebind the volume correction too */
    uint32_t k, part, vertex;
    prebound_t result;
    mt_diag_t diag;
} prebind_job_t;

static int prebind_job_run(void *user)
{
    prebind_job_t *job = user;
    roi_handle_t h = {.vertex = job->vertex, .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_desc_t rd = {.topology = &job->topology, .positions = job->rest, .parts = job->parts,
                     .handles = &h, .handle_count = 1};
    int err = roi_set_build(&rd, &job->result.rois, &job->diag);
    if (err)
        return err;
    roi_t *r = &job->result.rois.rois[0];
    /* Only a plain part + ring can be matched by a later grab. */
    if (job->result.rois.count != 1 || r->bounded_by_radius || r->grown_rings || r->part_count != 1)
        return mt_diag_set(&job->diag, MT_ERR_UNSUPPORTED, "part %u is not a plain ROI", job->part);
    for (uint32_t i = 0; i < r->n; i++) {
        if (r->role[i] == MT_SOLVER_HANDLE)
            r->role[i] = MT_SOLVER_FREE;
        r->handle_of[i] = UINT32_MAX;
    }
    r->view.handle_count = 0;
    mt_solver_options_t opt = {0};
    if ((err = solver_bind_checked(job->vt, &r->view, &opt, &job->result.state, &job->diag))) {
        mt_diag_prefix(&job->diag, "prebinding");
        return err;
    }
    if (job->volume_mesh) {
        /* With Volume on, a grab would otherwise bind the correction on
         * the frame thread (measured at 20k: 22 ms of CPU for four parts). */
        err = roi_volume_bind(job->volume_mesh, job->parts, r, &job->result.vstate, &job->diag);
        if (err) {
            mt_diag_prefix(&job->diag, "prebinding the volume correction");
            return err;
        }
    }
    job->result.part = job->part;
    return 0;
}

static void prebind_job_done(void *user, int status)
{
    prebind_job_t *job = user;
    deform_t *df = ecs_is_alive(job->world, job->entity) ? ecs_get(job->world, job->entity, job->sc->deform) : NULL;
    prebind_cache_t *c = df ? df->prebind : NULL;
    if (c)
        c->pending = false;
    if (c && status == 0 && c->k == job->k && c->vt == job->vt && c->volume_mesh == job->volume_mesh) {
        uint32_t n = job->result.rois.rois[0].n;
        /* Least recently used out until the new entry fits. */
        while (c->count && (c->count == PREBIND_MAX_ENTRIES || c->vertices + n > PREBIND_MAX_VERTICES)) {
            uint32_t lru = 0;
            for (uint32_t i = 1; i < c->count; i++)
                if (c->entries[i].used < c->entries[lru].used)
                    lru = i;
            prebound_t old;
            prebind_take(c, lru, &old);
            prebound_free(c->vt, &old);
        }
        job->result.used = ++c->clock;
        c->entries[c->count++] = job->result;
        c->vertices += n;
        memset(&job->result, 0, sizeof job->result);
    } else if (status != 0 && status != MT_ERR_UNSUPPORTED) {
        MT_DEBUG("deform", "prebinding skipped: %s (%s)", job->diag.msg, mt_strerror(status));
    }
    if (job->result.state)
        job->vt->release(job->result.state);
    volume_state_destroy(&job->result.vstate);
    roi_set_free(&job->result.rois);
    free(job);
}

/* Prebind (phase ROI_BIND, after bind): one part at a time while the job
 * thread has nothing better to do. */
static void prebind_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    if (!jr || !jr->jobs)
        return;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->deform, sc->mesh, sc->parts}}, &it);
    while (ecs_iter_next(&it)) {
        deform_t *df = it.fields[0];
        const mesh_component_t *mc = it.fields[1];
        const parts_t *p = it.fields[2];
        const mt_solver_vtable_t *vt = df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME);
        if (!p->seg || !vt || !vt->set_handles || df->bind_pending)
            continue;
        if (!df->prebind && !(df->prebind = calloc(1, sizeof *df->prebind)))
            continue;
        prebind_cache_t *c = df->prebind;
        if (c->pending)
            continue;
        const partition_result_t *res = segment_result(p->seg, p->k);
        if (c->k == p->k && c->vt == vt && c->attempted && c->edit_generation != p->edit_generation) {
            c->edit_generation = p->edit_generation;
            if (prebind_follow_edit(c, res))
                continue;
        }
        /* Volume switched on: the parts are prebound again with their
         * corrections (the grabs meanwhile bind on the job thread). */
        const volume_mesh_t *vm = df->volume_on ? df->volume_mesh : NULL;
        if (c->k != p->k || c->vt != vt || !c->attempted || (vm && c->volume_mesh != vm)) {
            prebind_flush(c);
            c->edit_generation = p->edit_generation;
            c->k = p->k;
            c->vt = vt;
            c->volume_mesh = vm;
            c->part_count = res->part_count;
            c->attempted = calloc(res->part_count ? res->part_count : 1, 1);
            if (!c->attempted)
                continue;
        }
        uint32_t part = 0;
        while (part < c->part_count && c->attempted[part])
            part++;
        if (part == c->part_count)
            continue;
        c->attempted[part] = 1;
        uint32_t vertex = MESH_NONE;
        for (uint32_t v = 0; v < res->vertex_count && vertex == MESH_NONE; v++)
            if (res->part_of_vertex[v] == part && mc->topology.vf_offset[v + 1] > mc->topology.vf_offset[v])
                vertex = v;
        if (vertex == MESH_NONE)
            continue;
        prebind_job_t *job = calloc(1, sizeof *job);
        if (!job)
            continue;
        *job = (prebind_job_t){.world = w, .sc = sc, .entity = it.entity, .topology = mc->topology,
                               .rest = mc->rest.positions, .parts = res, .vt = vt, .volume_mesh = c->volume_mesh,
                               .k = p->k, .part = part, .vertex = vertex};
        if (jobs_submit(jr->jobs, prebind_job_run, prebind_job_done, job, NULL) != 0) {
            free(job);
            continue;
        }
        c->pending = true;
    }
}

/* The same-frame path: when every ROI of the new handle set is a prebound
 * part, take those states and add the handles (set_handles) right here. */
static deform_binding_t *bind_from_prebound(deform_t *df, const roi_desc_t *rd, const ecs_entity_t *handles,
                                            const mt_solver_vtable_t *vt)
{
    prebind_cache_t *c = df->prebind;
    if (!c || c->vt != vt || !vt->set_handles || c->count == 0)
        return NULL;
    deform_binding_t *b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    b->generation = df->generation;
    b->vt = vt;
    b->handle_count = rd->handle_count;
    if (roi_set_build(rd, &b->rois, NULL) != 0) {
        free(b);
        return NULL;
    }
    uint32_t match[HANDLE_MAX];
    bool all = b->rois.count <= HANDLE_MAX;
    for (uint32_t r = 0; r < b->rois.count && all; r++) {
        const roi_t *roi = &b->rois.rois[r];
        match[r] = UINT32_MAX;
        for (uint32_t i = 0; i < c->count && match[r] == UINT32_MAX; i++) {
            const roi_t *pre = &c->entries[i].rois.rois[0];
            /* The same vertices AND the same fixed ring: a grab whose disc
             * reaches past the part can give the same vertex set with a
             * ring vertex of the part moving, which the prebound factor
             * holds fixed (its set_handles would refuse that handle). */
            if (pre->n == roi->n && pre->boundary_count == roi->boundary_count &&
                !memcmp(pre->welded, roi->welded, sizeof(uint32_t) * roi->n) &&
                !memcmp(pre->boundary, roi->boundary, sizeof(uint32_t) * roi->boundary_count))
                match[r] = i;
        }
        all = match[r] != UINT32_MAX;
    }
    if (!all || binding_alloc(b, handles) != 0 ||
        !(b->vstates = calloc(b->rois.count ? b->rois.count : 1, sizeof *b->vstates))) {
        binding_free(b);
        return NULL;
    }
    /* Take the entries out (highest index first, so swaps don't move the others we need). */
    for (uint32_t pass = 0; pass < b->rois.count; pass++) {
        uint32_t best = UINT32_MAX, best_r = 0;
        for (uint32_t r = 0; r < b->rois.count; r++)
            if (!b->states[r] && (best == UINT32_MAX || match[r] > best))
                best = match[r], best_r = r;
        prebound_t e;
        uint32_t moved_from = c->count - 1;
        prebind_take(c, best, &e);
        for (uint32_t r = 0; r < b->rois.count; r++)
            if (!b->states[r] && match[r] == moved_from)
                match[r] = best;
        b->states[best_r] = e.state;
        b->vstates[best_r] = e.vstate;
        b->prebound[best_r] = e.rois;
        if (c->attempted && e.part < c->part_count)
            c->attempted[e.part] = 0; /* prebound again after release */
    }
    return b;
}

/* The handle constraints added to prebound states (a Schur complement per
 * ROI: cost grows with handle vertices × ROI size). Safe on the job thread:
 * it touches only `b`. */
static int prebound_set_handles(deform_binding_t *b, mt_diag_t *d)
{
    double t0 = mt_now();
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        char msg[256] = "";
        if (b->vt->set_handles(b->states[r], roi->handle_of, roi->view.handle_count, msg, sizeof msg) != 0)
            return mt_diag_set(d, MT_ERR_INVALID, "adding handles to a prebound part failed: %s", msg);
    }
    b->seconds_handles = mt_now() - t0;
    return 0;
}

/* Estimated cost of prebound_set_handles, in the units of PREBOUND_SYNC_BUDGET:
 * the Schur path's own count (src/solver/laplacian.c, DESIGN §3.3), 3 solves
 * per handle vertex m and per handle h, each ≈ 4 nnz(L), plus the (3m)³/3
 * dense Cholesky. nnz(L) is the prebound factor's (the solver's stats); a
 * solver that reports none gets 1.3 n^1.9, what the coupled 3n×3n factors of
 * Spot's parts measure (n = 43..828: nnz(L) = 1.8k..339k). Measured, thread
 * CPU on this busy 2-core machine: 0.3–1.2 ns per unit (Spot, n = 43..828,
 * m = 1..10: 0.03–22 ms). The old estimate, handles × n, missed the
 * superlinear factor: a grab of 10 fingers on Spot's 828-vertex body part
 * counted 8280 < 12000 and ran 22–90 ms on the frame thread, which a busy
 * machine stretched to the soak's 448–505 ms worst frames. */
static double prebound_cost(const deform_binding_t *b)
{
    double c = 0.0;
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        mt_solver_stats_t st = {0};
        if (b->vt->stats && b->states[r])
            b->vt->stats(b->states[r], &st);
        double nnz = st.factor_nonzeros ? (double)st.factor_nonzeros : 1.3 * pow((double)roi->n, 1.9);
        double m = roi->handle_vertex_count, h = roi->view.handle_count;
        if (b->vt == solver_arap_reach())
            /* One pull per handle (its disc's centroid) on a per-coordinate
             * factor: a back substitution per handle (W = L⁻¹C) and the h×h
             * Woodbury matrix (arap_reach.h). */
            c += 4.0 * h * nnz + 2.0 * h * h * roi->n;
        else
            c += 12.0 * (m + h) * nnz + 9.0 * m * m * m;
    }
    return c;
}

/* What others read of the bound ROIs (deform.h): how many, their
 * generation, and which vertices move (1) or are the fixed ring (2). The
 * mask is made when the ROIs change (an event), into buffers allocated once
 * per model. */
static void publish(deform_t *df, const mesh_component_t *mc)
{
    const deform_binding_t *b = df->bound;
    bool current = b && b->generation == df->generation;
    df->roi_count = current ? b->rois.count : 0;
    df->prebound = df->prebind ? df->prebind->count : 0;
    uint32_t g = current && df->handle_count > 0 ? b->generation : 0;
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
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        for (uint32_t i = 0; i < roi->vertex_count; i++)
            wm[roi->vertices[i]] = 1;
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
static void show(deform_t *df, mesh_component_t *mc, const deform_binding_t *b, const float *const *shown)
{
    if (df->applied_generation != b->generation) {
        memcpy(mc->current, mc->rest.positions, sizeof(float) * 3 * mc->rest.vertex_count);
        df->applied_generation = b->generation;
    }
    roi_set_apply(&b->rois, &mc->topology, shown, mc->current);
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

/* Solve (phase SOLVE): evaluates the bound solvers when a handle moved (or
 * the binding is new) and shows the result, unless the volume system
 * corrects it first. Per frame: no allocation (the binding holds every
 * buffer). */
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
        bool moved = false;
        for (uint32_t h = 0; bound && h < b->handle_count && !moved; h++) {
            const handle_t *hh = world_get(w, b->handle_of[h], sc->handle);
            moved = (hh ? hh->moves : 0) != b->moves_seen[h];
        }
        bool settling = bound && b->settle_left > 0;
        if (!df->dirty && !moved && !settling)
            continue;
        bool all = df->dirty; /* a new binding, or what is shown changed: every ROI */
        df->dirty = false;
        if (!bound) {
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
            double k = floor(SOLVE_FRAME_FLOPS / flops);
            uint32_t iters = k < 1 ? 1u : k > SOLVE_MAX_ITERATIONS ? SOLVE_MAX_ITERATIONS : (uint32_t)k;
            for (uint32_t r = 0; r < b->rois.count; r++)
                if (!b->still[r])
                    arap_reach_set_iterations(b->states[r], iters, ARAP_REACH_DEFAULT_TOLERANCE);
        }
        bool ok = true, more = false;
        df->last_solves = 0;
        for (uint32_t r = 0; r < b->rois.count && ok; r++) {
            if (b->still[r])
                continue; /* its pose stays what it was: nothing changed for it */
            df->last_solves++;
            mt_diag_t sd = {{0}};
            const roi_t *roi = &b->rois.rois[r];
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
        }
        if (!ok) {
            b->settle_left = 0;
            memset(b->still, 0, b->rois.count);
            continue;
        }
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
        deform_binding_t *b = df->bound;
        if (!b || !b->fresh)
            continue;
        b->fresh = false;
        const float *const *shown = (const float *const *)b->solved;
        volume_report_t total;
        if (volume_set_correct(b->vset, (const float *const *)b->solved, b->corrected, NULL, &total) == 0) {
            shown = (const float *const *)b->corrected;
            df->volume_shown = total.status == VOLUME_NO_ROOT ? total.before : total.after;
            df->volume_status = total.status;
        }
        show(df, mc, b, shown);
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
    if (df->prebind) {
        prebind_flush(df->prebind);
        free(df->prebind);
        df->prebind = NULL;
    }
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
