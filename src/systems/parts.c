/* Parts system: partitions the model on the job thread at load and hands the result back to the world. */
#include "systems/components.h"

#include "core/log.h"
#include "ecs/jobs.h"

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
} parts_job_t;

static int parts_job_run(void *user)
{
    parts_job_t *job = user;
    return segment_mesh(&job->mesh, &job->topology, NULL, &job->result, &job->diag);
}

static void parts_job_done(void *user, int status)
{
    parts_job_t *job = user;
    parts_t *p = ecs_is_alive(job->world, job->entity) ? ecs_get(job->world, job->entity, job->sc->parts) : NULL;
    if (p) {
        p->pending = false;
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

int scene_request_parts(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t k, bool show)
{
    jobs_resource_t *jr = ecs_singleton_get(w, sc->jobs);
    const mesh_component_t *mc = ecs_get(w, e, sc->mesh);
    if (!jr || !jr->jobs || !mc)
        return MT_ERR_INVALID;
    parts_t *p = ecs_add(w, e, sc->parts);
    if (!p)
        return MT_ERR_INVALID;
    p->k = k >= PARTITION_K_MIN && k <= PARTITION_K_MAX ? k : PARTITION_K_DEFAULT;
    p->show = show;
    if (p->pending || p->seg)
        return p->pending ? MT_ERR_BUSY : 0;
    parts_job_t *job = calloc(1, sizeof *job);
    if (!job)
        return MT_ERR_NOMEM;
    *job = (parts_job_t){.world = w, .sc = sc, .entity = e, .mesh = mc->rest, .topology = mc->topology};
    int err = jobs_submit(jr->jobs, parts_job_run, parts_job_done, job, NULL);
    if (err) {
        free(job);
        return err;
    }
    p->pending = true;
    return 0;
}

/* Jobs (phase INPUT, first): hands finished jobs back without waiting. */
static void jobs_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    jobs_resource_t *jr = ecs_singleton_get(w, sc->jobs);
    if (jr && jr->jobs)
        jobs_poll(jr->jobs, 16);
}

int scene_register_parts(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err;
    if ((err = ecs_component_register(w, &ECS_COMPONENT_DESC(parts_t), &sc->parts)) ||
        (err = ecs_component_register(w, &ECS_COMPONENT_DESC(jobs_resource_t), &sc->jobs)))
        return mt_diag_set(d, err, "cannot register the parts components: %s", ecs_last_error_msg(w));
    if ((err = ecs_system_register(w, &(ecs_system_desc_t){.name = "jobs", .phase = ECS_PHASE_INPUT,
                                                           .fn = jobs_system, .user = sc}, NULL)))
        return mt_diag_set(d, err, "cannot register the jobs system: %s", ecs_last_error_msg(w));
    return 0;
}
