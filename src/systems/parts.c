/* Parts: partitions the model on the job thread at load (the result comes back to its parts_t) and applies the part edits asked for (parts.h). */
#include "systems/parts.h"

#include "systems/world.h"

#include "core/clock.h"
#include "core/log.h"
#include "ecs/jobs.h"
#include "systems/deform.h"

#include <stdlib.h>
#include <string.h>

/* What the job thread gets: a shallow, read-only snapshot of the rest mesh
 * and its topology (their arrays are heap memory that does not move while the
 * entity lives; the app destroys the job pool before the meshes), and a place
 * for the result. The world is only touched in `done`, on the frame thread. */
typedef struct parts_job {
    ecs_world_t *world;
    const scene_components_t *sc;
    ecs_entity_t entity;
    mesh_t mesh;
    mesh_topology_t topology;
    segmentation_t result;
    mt_diag_t diag;
    atomic_uint progress; /* thousandths of the pipeline done (segment_desc_t.progress) */
} parts_job_t;

static void parts_job_progress(void *user, const char *stage, double fraction)
{
    (void)stage;
    parts_job_t *job = user;
    atomic_store_explicit(&job->progress, (unsigned)(1000.0 * (fraction < 0.0 ? 0.0 : fraction > 1.0 ? 1.0 : fraction)),
                          memory_order_relaxed);
}

/* The parts a finger grabs with: SEGMENT_GRAB_METHOD (mesh/segment.h says
 * why), and their editor, so that the first edit by hand costs one cut on the
 * frame thread, not the curvature and the editor as well (issue 14: an edit
 * answers within 100 ms at 20k vertices). The status line shows the
 * progress. */
static int parts_job_run(void *user)
{
    parts_job_t *job = user;
    const segment_desc_t desc = {.method = SEGMENT_GRAB_METHOD, .progress = parts_job_progress, .user = job};
    int err = segment_mesh(&job->mesh, &job->topology, &desc, &job->result, &job->diag);
    if (!err && segment_prepare_edits(&job->result, &job->mesh, &job->topology))
        MT_WARN("parts", "cannot prepare part edits now: the first edit will");
    return err;
}

static void parts_job_done(void *user, int status)
{
    parts_job_t *job = user;
    parts_t *p = ecs_is_alive(job->world, job->entity) ? ecs_get(job->world, job->entity, job->sc->parts) : NULL;
    if (p) {
        p->pending = false;
        p->progress = NULL; /* the job goes below */
        if (status == 0) {
            p->seg = malloc(sizeof *p->seg);
            if (p->seg) {
                *p->seg = job->result;
                memset(&job->result, 0, sizeof job->result);
                MT_INFO("parts", "partitioned %u vertices in %.3f s%s", job->mesh.vertex_count,
                        p->seg->seconds_total, p->seg->from_cache ? " (from the cache)" : "");
                if (p->seg->cache_note[0])
                    MT_WARN("parts", "%s", p->seg->cache_note);
            } else {
                p->seg = NULL;
                p->error = MT_ERR_NOMEM;
            }
        } else {
            p->error = status;
            MT_WARN("parts", "partitioning failed: %s", status == JOBS_CANCELLED ? "cancelled" : job->diag.msg);
        }
    }
    segmentation_free(&job->result);
    free(job);
}

int parts_request(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t k, bool show)
{
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    const mesh_component_t *mc = world_get(w, e, sc->mesh);
    if (!jr || !jr->jobs || !mc)
        return MT_ERR_INVALID;
    parts_t *p = ecs_add(w, e, sc->parts);
    if (!p)
        return MT_ERR_INVALID;
    p->k = k >= PARTITION_K_MIN && k <= PARTITION_K_MAX ? k : PARTITION_K_AUTO;
    p->show = show;
    if (p->pending || p->seg)
        return p->pending ? MT_ERR_BUSY : 0;
    parts_job_t *job = calloc(1, sizeof *job);
    if (!job)
        return MT_ERR_NOMEM;
    *job = (parts_job_t){.world = w, .sc = sc, .entity = e, .mesh = mc->rest, .topology = mc->topology};
    atomic_init(&job->progress, 0u);
    int err = jobs_submit(jr->jobs, parts_job_run, parts_job_done, job, NULL);
    if (err) {
        free(job);
        return err;
    }
    p->pending = true;
    p->progress = &job->progress;
    return 0;
}

/* Whether a job may be reading the parts now: the bind and prebind jobs take
 * a pointer to the current result (systems/deform.c), which an edit rewrites
 * in place. jobs_outstanding also counts the recorder's autosave and export:
 * an edit then waits a frame or two more, which is harmless. */
static bool parts_in_use(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e)
{
    const jobs_resource_t *jr = world_resource(w, sc->jobs);
    const deform_t *df = world_get(w, e, sc->deform);
    return (df && df->bind_pending) || (jr && jr->jobs && jobs_outstanding(jr->jobs) > 0);
}

/* CPU time of the calling thread, s (the edit's own cost on a busy machine). */
static double thread_cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* One edit asked for: applied, recorded with the cache entry (segment_edit),
 * and said in the status line. Returns whether the parts changed. */
static bool apply_want(ecs_world_t *w, const scene_components_t *sc, const mesh_component_t *mc, parts_t *p,
                       const partition_edit_t *want)
{
    mt_diag_t d = {{0}};
    segmentation_t *seg = p->seg;
    if (want->kind == PARTS_EDIT_RESET) {
        if (seg->edits.count == 0) {
            notice_post(w, sc, "The parts are the automatic ones already.");
            return false;
        }
        int err = segment_reset_edits(seg, PARTITION_EDIT_ALL_K, &d);
        if (err)
            MT_WARN("parts", "%s", d.msg);
        notice_post(w, sc, "Parts reset: %u parts, as computed.", segment_result(seg, p->k)->part_count);
        return true;
    }
    seg->cache_note[0] = 0; /* the load's note was logged then; what follows is this save's */
    double t0 = mt_now(), c0 = thread_cpu_now();
    int err = segment_edit(seg, &mc->rest, &mc->topology, want, &d);
    double ms = 1e3 * (mt_now() - t0), cpu_ms = 1e3 * (thread_cpu_now() - c0);
    if (err == MT_ERR_EMPTY) {
        notice_post(w, sc, "%s", want->kind == PARTITION_EDIT_SPLIT
                                     ? "No cut there: swipe across a part, from the piece to cut off into the rest."
                                     : "Pinch two different parts together to join them.");
        MT_DEBUG("parts", "edit left the parts as they were: %s", d.msg);
        return false;
    }
    if (err) {
        MT_WARN("parts", "part edit failed: %s", d.msg);
        notice_post(w, sc, "The parts could not be edited: %s", mt_strerror(err));
        return false;
    }
    uint32_t n = segment_result(seg, p->k)->part_count;
    MT_INFO("parts", "%s in %.1f ms (%.1f ms CPU; the cache entry saved with it): %u parts",
            want->kind == PARTITION_EDIT_SPLIT ? "split" : "merged", ms, cpu_ms, n);
    const char *kind = want->kind == PARTITION_EDIT_SPLIT ? "Part split" : "Parts joined";
    if (seg->cache_note[0]) {
        /* Kept for this run; a restart will not have it. */
        MT_WARN("parts", "%s", seg->cache_note);
        notice_post(w, sc, "%s: %u parts, but not saved (%s).", kind, n, seg->cache_note);
    } else {
        notice_post(w, sc, "%s: %u parts. Reset parts undoes the edits.", kind, n);
    }
    return true;
}

/* Parts (phase PLACEMENT, after the touch system asked and before the bind
 * and prebind systems start jobs): the edits asked for, in order, once no job
 * reads the parts. */
static void parts_system(ecs_world_t *w, void *user, double dt)
{
    (void)dt;
    const scene_components_t *sc = user;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    if (!world_find_model(w, sc, &e, &mc, &tf))
        return;
    parts_t *p = world_get(w, e, sc->parts);
    if (!p || !p->want_count)
        return;
    if (!p->seg) {
        if (!p->pending) {
            p->want_count = 0; /* partitioning failed: nothing to edit */
            notice_post(w, sc, "The model has no parts to edit.");
        }
        return;
    }
    if (parts_in_use(w, sc, e))
        return;
    bool changed = false;
    for (uint32_t i = 0; i < p->want_count; i++)
        changed |= apply_want(w, sc, mc, p, &p->want[i]);
    p->want_count = 0;
    if (changed)
        p->edit_generation++;
}

int parts_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err = ecs_system_register(w, &(ecs_system_desc_t){.name = "parts", .phase = ECS_PHASE_PLACEMENT,
                                                           .fn = parts_system, .user = sc}, NULL);
    if (err)
        return mt_diag_set(d, err, "cannot register the parts system: %s", ecs_last_error_msg(w));
    return 0;
}
