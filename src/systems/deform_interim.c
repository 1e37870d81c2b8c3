/* Interim parts: while a merged ROI binds, each prebound part under fingers bends on its own ROI (deform_internal.h). */
#include "systems/deform_internal.h"

#include "systems/world.h"

#include "core/clock.h"
#include "core/log.h"
#include "ecs/jobs.h"
#include "solver/arap_reach.h"

#include <stdlib.h>
#include <string.h>

/* The interim parts whose handles the job thread adds (interim_start). It
 * owns them from submission to `done`: the frame thread neither solves nor
 * frees them meanwhile (handles_pending). */
typedef struct interim_job {
    ecs_world_t *world;
    const scene_components_t *sc;
    ecs_entity_t entity;
    const volume_mesh_t *volume_mesh; /* non-NULL: the volume states' handles too */
    const partition_result_t *parts;
    deform_binding_t *b[HANDLE_MAX];
    int status[HANDLE_MAX];
    uint32_t count;
    mt_diag_t diag[HANDLE_MAX];
} interim_job_t;

static int interim_job_run(void *user)
{
    interim_job_t *job = user;
    for (uint32_t i = 0; i < job->count; i++) {
        job->status[i] = prebound_set_handles(job->b[i], &job->diag[i]);
        if (!job->status[i] && job->volume_mesh)
            job->status[i] = binding_attach_volume(job->b[i], job->volume_mesh, job->parts, &job->diag[i]);
    }
    return 0;
}

/* Removes b from the model's interim parts (keeping their order). */
static void interim_remove(deform_t *df, const deform_binding_t *b)
{
    uint32_t k = 0;
    for (uint32_t i = 0; i < df->interim_count; i++)
        if (df->interim[i] != b)
            df->interim[k++] = df->interim[i];
    df->interim_count = k;
}

static void interim_job_done(void *user, int status)
{
    interim_job_t *job = user;
    deform_t *df = ecs_is_alive(job->world, job->entity) ? ecs_get(job->world, job->entity, job->sc->deform) : NULL;
    bool returned = false;
    for (uint32_t i = 0; i < job->count; i++) {
        deform_binding_t *b = job->b[i];
        b->handles_pending = false;
        bool failed = status != 0 || job->status[i] != 0;
        if (!df) {
            binding_free(b); /* the model is gone (deform_remove left it to us) */
        } else if (b->retire_when_done) {
            /* Retired meanwhile (a finger came or went, the merged binding took over). */
            if (failed)
                prebind_drop(df, b);
            else
                prebind_retire(df, b);
            returned = true;
        } else if (failed) {
            MT_WARN("deform", "%s", status ? "adding the handles was cancelled" : job->diag[i].msg);
            interim_remove(df, b);
            prebind_drop(df, b);
        } else {
            df->dirty = true; /* solved (or shown at rest) in this frame */
        }
    }
    /* A part given back now may be one that the fingers' new set wanted in
     * the frame it changed (a finger lifted while the job ran): the bind
     * system tries the interim parts again in this frame, so that part does
     * not wait for the stale merged bind. */
    if (df && returned && df->interim_generation == df->generation)
        df->interim_generation = df->generation - 1;
    free(job);
}

void interim_retire(deform_t *df)
{
    for (uint32_t i = 0; i < df->interim_count; i++) {
        if (df->interim[i]->handles_pending)
            df->interim[i]->retire_when_done = true; /* the job's done gives it back */
        else
            prebind_retire(df, df->interim[i]);
    }
    df->interim_count = 0;
}

/* Whether every finger of `ent` is still where it touched (its handle asks
 * for no translation): the part's first solve then gives rest (solve_binding),
 * so nothing needs its handles before the fingers move. */
static bool fingers_unmoved(ecs_world_t *w, const scene_components_t *sc, const ecs_entity_t *ent, uint32_t m)
{
    for (uint32_t i = 0; i < m; i++) {
        const handle_t *h = world_get(w, ent[i], sc->handle);
        if (!h || h->t[0] != 0.0f || h->t[1] != 0.0f || h->t[2] != 0.0f)
            return false;
    }
    return true;
}

/* Fingers on parts that touch make one ROI (Algorithm 3.1), which no
 * prebound part is, so it binds on the job thread (at 20k, four fingers on
 * the four parts of bench frame's figure: the fallback ball over the whole
 * figure, 0.6-0.8 s under load). Meanwhile each prebound part under fingers
 * takes its own fingers on its own ROI (bind_prebound_part: its ring held),
 * in this frame, warm-started from the pose shown; the solve system shows
 * them until the merged binding is ready. Their moving vertices are their
 * parts' and so disjoint: each vertex has one writer, and a seam between two
 * of them is held by both rings (it bends at the merged binding).
 *
 * A part whose fingers are still where they touched and whose pose is rest
 * (the touch-down frame) needs no handles in this frame: its first solve
 * would give rest. Its set_handles runs on the job thread instead, ahead of
 * the merged bind (one worker: in order), and the part is solved from the
 * frame after that job is done (a 4-12 ms job at 160k per 28k-vertex part,
 * 50 ms for the 112k-vertex body: done before the next frame begins). At
 * 160k the three parts' set_handles were 64 ms of the touch frame's thread
 * CPU (the body's 49), at 20k four parts' 4.9. A finger that moved before
 * the frame (the touch and a move in one frame) gets its part's handles in
 * this frame as before, and is solved in it. With no job thread, or a job
 * in flight (a part's prebinding, the stale merged bind of a handle set that
 * changed: the handles would wait behind it), they are added in this frame. */
void interim_start(ecs_world_t *w, const scene_components_t *sc, deform_t *df, ecs_entity_t entity,
                   const mesh_component_t *mc, const partition_result_t *parts, const mt_solver_vtable_t *vt,
                   const volume_mesh_t *vm, const roi_handle_t *handles, const ecs_entity_t *entities, uint32_t n)
{
    df->interim_generation = df->generation;
    df->last_interim = 0;
    df->last_interim_deferred = 0;
    if (!parts || !vt || !df->prebind)
        return;
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    interim_job_t *job = jr && jr->jobs && vt == solver_arap_reach() && !df->bind_pending &&
                                 !prebind_busy(df->prebind)
                             ? calloc(1, sizeof *job)
                             : NULL;
    if (job)
        *job = (interim_job_t){.world = w, .sc = sc, .entity = entity, .volume_mesh = vm, .parts = parts};
    double cpu0 = mt_thread_cpu_now();
    uint8_t done[HANDLE_MAX] = {0};
    for (uint32_t i = 0; i < n && df->interim_count < HANDLE_MAX; i++) {
        if (done[i] || handles[i].vertex >= parts->vertex_count)
            continue;
        uint32_t part = parts->part_of_vertex[handles[i].vertex];
        roi_handle_t sub[HANDLE_MAX];
        ecs_entity_t ent[HANDLE_MAX];
        uint32_t m = 0;
        for (uint32_t j = i; j < n; j++)
            if (!done[j] && handles[j].vertex < parts->vertex_count && parts->part_of_vertex[handles[j].vertex] == part) {
                sub[m] = handles[j];
                ent[m++] = entities[j];
                done[j] = 1;
            }
        roi_desc_t rd = {.topology = &mc->topology, .positions = mc->rest.positions, .parts = parts,
                         .handles = sub, .handle_count = m};
        deform_binding_t *b = bind_prebound_part(df, &rd, ent, vt);
        if (!b)
            continue;
        if (!prebound_fits_frame(b)) {
            prebind_retire(df, b);
            continue;
        }
        /* Warm-started first: set_handles keeps the warm start. */
        warm_from_shown(b, mc);
        if (job && b->unmoved && fingers_unmoved(w, sc, ent, m)) {
            b->handles_pending = true;
            job->b[job->count++] = b;
            df->interim[df->interim_count++] = b;
            continue;
        }
        mt_diag_t d = {{0}};
        if (prebound_set_handles(b, &d) || (vm && binding_attach_volume(b, vm, parts, &d))) {
            MT_WARN("deform", "%s", d.msg);
            prebind_drop(df, b);
            continue;
        }
        df->interim[df->interim_count++] = b;
    }
    df->last_interim = df->interim_count;
    if (job && job->count) {
        df->last_interim_deferred = job->count;
        if (jobs_submit(jr->jobs, interim_job_run, interim_job_done, job, NULL) != 0) {
            /* No job slot: the handles are added here after all. */
            for (uint32_t i = 0; i < job->count; i++) {
                deform_binding_t *b = job->b[i];
                mt_diag_t d = {{0}};
                b->handles_pending = false;
                if (prebound_set_handles(b, &d) || (vm && binding_attach_volume(b, vm, parts, &d))) {
                    MT_WARN("deform", "%s", d.msg);
                    interim_remove(df, b);
                    prebind_drop(df, b);
                }
            }
            df->last_interim = df->interim_count;
            df->last_interim_deferred = 0;
            free(job);
        }
        job = NULL;
    }
    free(job);
    if (df->interim_count) {
        df->dirty = true;
        MT_INFO("deform", "%u prebound part(s) bend while the merged ROI binds, %u with their handles added on the "
                "job thread (frame thread CPU %.2f ms)", df->interim_count, df->last_interim_deferred,
                1e3 * (mt_thread_cpu_now() - cpu0));
    }
}
