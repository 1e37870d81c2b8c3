/* Job results system: finished jobs handed back to the world at the start of every frame (job_results.h). */
#include "systems/job_results.h"

#include "ecs/jobs.h"
#include "systems/world.h"

/* At most this many results a frame, so that a burst never stalls one. */
#define JOB_RESULTS_PER_FRAME 16

static void job_results_system(ecs_world_t *w, void *user, double dt)
{
    (void)dt;
    const scene_components_t *sc = user;
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    if (jr && jr->jobs)
        jobs_poll(jr->jobs, JOB_RESULTS_PER_FRAME);
}

int job_results_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d)
{
    int err = ecs_system_register(w, &(ecs_system_desc_t){.name = "jobs", .phase = ECS_PHASE_INPUT,
                                                           .fn = job_results_system, .user = sc}, NULL);
    if (err)
        return mt_diag_set(d, err, "cannot register the jobs system: %s", ecs_last_error_msg(w));
    return 0;
}
