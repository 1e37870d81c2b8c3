/* Driving a bound solver the way a finger does: a ramp to the target, then solves until the pose settles. */
#ifndef MT_SOLVER_DRIVE_H
#define MT_SOLVER_DRIVE_H

#include "core/error.h"
#include "solver/solver_abi.h"

#include <stddef.h>
#include <stdint.h>

/* For one-shot hosts (`deform`, tests, benchmarks) of any solver. An
 * iterative, warm-started solver (arap-reach, arap) answers a solve with a
 * few iterations from where it stood: set at once to a large drag it starts
 * from the linear guess, and its pose is still moving after the call. So the
 * drag is approached in `steps` solves from rest, as a finger brings it, and
 * solved again until no vertex moves more than `tolerance` between two
 * solves. A direct solver (laplacian) returns the same pose every time and
 * settles at the first repeat. */

/* Zero-initialise; every zero means "default". */
typedef struct solver_drive_desc {
    uint32_t steps;      /* solves on the way from rest to t; 0 = SOLVER_DRIVE_STEPS */
    double tolerance;    /* model units; 0 = SOLVER_DRIVE_TOLERANCE × the ROI's rest diagonal */
    uint32_t max_solves; /* after the ramp; 0 = SOLVER_DRIVE_MAX_SOLVES */
} solver_drive_desc_t;

#define SOLVER_DRIVE_STEPS 10u
#define SOLVER_DRIVE_TOLERANCE 1e-6
#define SOLVER_DRIVE_MAX_SOLVES 3000u

/* Drives `state` (bound on `roi` by `vt`) to the handle translations t
 * (roi->handle_count×3) and leaves the settled pose in out (n×3). Every
 * solve goes through solver_solve_checked (registry.h: an error return, a
 * non-finite position or a wrong-sized result of a plugin is caught). *solves
 * (may be NULL) receives the solves made; *settled (may be NULL) whether
 * the pose settled within max_solves. Returns 0, MT_ERR_INVALID (NULL
 * arguments), MT_ERR_NOMEM or solver_solve_checked's error, with `d` (may
 * be NULL) saying why. Allocates scratch poses: not for the per-frame path. */
int solver_drive(const mt_solver_vtable_t *vt, void *state, const mt_solver_roi_t *roi, const float *t,
                 const solver_drive_desc_t *desc, float *out, uint32_t *solves, int *settled, mt_diag_t *d);

/* Tells a solver that keeps volume itself (arap-reach: its band is a share
 * of this) the volume of the whole closed mesh; a no-op for the others.
 * Returns 0 or MT_ERR_INVALID. */
int solver_set_volume_scale(const mt_solver_vtable_t *vt, void *state, double volume);

#endif
