/* Parts: the model's salient parts (issue 3), partitioned on the job thread, and the parts system that applies edits by hand (issue 14). */
#ifndef MT_SYSTEMS_PARTS_H
#define MT_SYSTEMS_PARTS_H

#include "systems/components.h"

/* Starts partitioning the model `e` on the job thread (parts_t in
 * components.h; the job results system hands the result back). Called by
 * the app after a model is spawned. Returns 0, MT_ERR_BUSY (already pending
 * or the pool is full) or MT_ERR_INVALID. */
int parts_request(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t k, bool show);

/*
 * Edits by hand (issue 14): the touch system (a swipe or a pinch in the part
 * view) and the controls system (Reset parts) queue them in parts_t.want with
 * parts_edit_want (world.h); the parts system (phase PLACEMENT) applies them in order
 * with segment_edit / segment_reset_edits, which store them with the model's
 * partition cache entry, so they survive a restart. An edit rewrites the
 * current result in place, and the bind and prebind jobs read it: so the
 * system waits until no job is outstanding (a frame or two at most; a
 * headless replay finishes its jobs between steps, so there it is the same
 * frame). Then parts_t.edit_generation bumps: the part colours are made again
 * and the deform system drops the prebound factors of the parts that changed.
 */

/* Registers the parts system (phase PLACEMENT). Returns 0 or a negative MT_ERR_*. */
int parts_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
