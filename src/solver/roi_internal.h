/* Internals shared by the ROI builders (roi.c: handles and parts; roi_ball.c: geodesic balls): one way to turn vertex sets into an roi_t. */
#ifndef MT_SOLVER_ROI_INTERNAL_H
#define MT_SOLVER_ROI_INTERNAL_H

#include "solver/roi.h"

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

/* r->view from r's arrays and counts (after they change). */
void roi__refresh_view(roi_t *r);

#endif
