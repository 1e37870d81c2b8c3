/* Parts: the model's salient parts (issue 3), partitioned on the job thread; no per-frame system of its own. */
#ifndef MT_SYSTEMS_PARTS_H
#define MT_SYSTEMS_PARTS_H

#include "systems/components.h"

/* Starts partitioning the model `e` on the job thread (parts_t in
 * components.h; the job results system hands the result back). Called by
 * the app after a model is spawned. Returns 0, MT_ERR_BUSY (already pending
 * or the pool is full) or MT_ERR_INVALID. */
int parts_request(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t k, bool show);

#endif
