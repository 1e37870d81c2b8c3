/* The job results system: hands the job threads' finished work back to the world, first thing every frame. */
#ifndef MT_SYSTEMS_JOB_RESULTS_H
#define MT_SYSTEMS_JOB_RESULTS_H

#include "systems/components.h"

/* Phase INPUT, first: jobs_poll on jobs_resource_t (components.h), without
 * waiting. Every finished job's `done` callback runs here, on the frame
 * thread: the partition (parts.h), binds and prebinds (deform.h), the
 * recorder's autosave and export. Registers the system "jobs". Returns 0
 * or a negative MT_ERR_*. */
int job_results_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
