/* Internals shared by the ROI builders (roi.c: handles and parts; roi_ball.c: geodesic balls): one way to turn vertex sets into an roi_t. */
#ifndef MT_SOLVER_ROI_INTERNAL_H
#define MT_SOLVER_ROI_INTERNAL_H

#include "solver/roi.h"

#include "mesh/dijkstra.h"

/* An ROI as sets of welded vertices. */
typedef struct roi_sets {
    const uint32_t *s; /* the ROI's vertices (FREE + HANDLE), any order, no repeats */
    uint32_t s_count;
    const uint32_t *b; /* its boundary ring (fixed), disjoint from s */
    uint32_t b_count;
    /* Optional, welded_count: the handle (an index into the caller's handle
     * list) that owns each vertex of s, MESH_NONE for none. */
    const uint32_t *owner;
    /* The handles of this ROI, ascending: local handle h is members[h]
     * (copied to handle_request). Every owner in s must be one of them. */
    const uint32_t *members;
    uint32_t member_count;
} roi_sets_t;

/* Fills `r` (zeroed by the caller) from the sets: local ids in ascending
 * welded id, rest positions, the CSR 1-ring in local ids (boundary rows
 * keep their neighbours inside the set), the faces with all corners local
 * (degenerate ones left out), roles, handle_of, the sorted lists and the
 * view. Leaves parts, bounded_by_radius, bound_radius and grown_rings to
 * the caller. `lmap` (welded_count entries, all MESH_NONE) is scratch and
 * left all MESH_NONE. Returns 0, MT_ERR_NOMEM, or MT_ERR_INVALID (an owner
 * that is not a member); on failure `r` holds what was allocated (roi_free). */
int roi__assemble(const mesh_topology_t *t, const float *positions, const roi_sets_t *sets,
                  uint32_t *lmap, roi_t *r);

/* One handle's disc after its ball (dijkstra_run from `hit` within `radius`,
 * the radius already halved where it swallowed the component). */
typedef struct roi_disc {
    const mesh_topology_t *topology;
    const float *positions;
    const partition_result_t *parts; /* or NULL: no partition */
    const dijkstra_t *dj;           /* the ball's search */
    uint32_t hit;
    double radius;
    bool may_grow; /* false: the hit vertex alone was asked for, or the radius was halved */
} roi_disc_t;

/* Calls visit(ctx, v, distance) for every vertex of the disc: the ball's
 * vertices (distance <= radius, their geodesic distance) and, when they do
 * not span a frame (ROI_DISC_MIN_HEIGHT) and the disc may grow, the other
 * corners of the hit vertex's largest face with every corner in its part
 * (distance: the straight line to the hit vertex, longer than the radius),
 * unless that face leaves the part no vertex beside it, or the part touches
 * no other (a whole component, bounded by the fallback ball instead; so is
 * a handle without a partition). Stops at, and
 * returns, the first non-zero return of visit. roi.c's handles_build and
 * roi_rehandle.c's discs both take their discs from here, so that a
 * rehandled part equals roi_set_build's. */
int roi__disc_visit(const roi_disc_t *disc, int (*visit)(void *ctx, uint32_t v, double distance), void *ctx);

/* r->view from r's arrays and counts (after they change). */
void roi__refresh_view(roi_t *r);

#endif
