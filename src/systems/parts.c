/* Parts: partitions the model on the job thread at load; the result comes back to its parts_t (parts.h). */
#include "systems/parts.h"

#include "systems/world.h"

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

/* The parts a finger grabs with: SEGMENT_GRAB_METHOD (mesh/segment.h says why). */
static int parts_job_run(void *user)
{
    parts_job_t *job = user;
    const segment_desc_t desc = {.method = SEGMENT_GRAB_METHOD};
    return segment_mesh(&job->mesh, &job->topology, &desc, &job->result, &job->diag);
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
    int err = jobs_submit(jr->jobs, parts_job_run, parts_job_done, job, NULL);
    if (err) {
        free(job);
        return err;
    }
    p->pending = true;
    return 0;
}
