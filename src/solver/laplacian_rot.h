/* The "laplacian-rot" solver: Laplacian editing with rotation fix-up passes (DESIGN §3.4). */
#ifndef MT_SOLVER_LAPLACIAN_ROT_H
#define MT_SOLVER_LAPLACIAN_ROT_H

#include "solver/cotan.h"
#include "solver/solver_abi.h"

#include <stdint.h>

/* Pass 0 is the linearised solution: by default that of the `laplacian`
 * solver (implicit similarity transforms, Sorkine et al. 2004; DESIGN §3.4's
 * "linearised error"), bound on the same ROI inside this state and evaluated
 * by its precomputed response, so pass 0 costs microseconds per frame but
 * bind pays for its 3n×3n factor too. LAPLACIAN_ROT_INIT_PLAIN instead solves
 * the plain per-coordinate Laplacian with the rest differential coordinates,
 * L x' = δ (δ_i = Σ_j w_ij (p_i − p_j)) -- cheaper to bind, but it ignores
 * rotation entirely, so the first passes start further off (measured in
 * tests/test_arap.c). The per-coordinate system has the constrained vertices
 * eliminated: one n_free×n_free factor, three right-hand sides.
 * Each further pass takes every free vertex's rotation R_i from the current
 * solution -- the weighted Procrustes fit of its 1-ring edges,
 * R_i = argmax tr(Rᵀ Σ_j w_ij (x'_i − x'_j)(p_i − p_j)ᵀ) (polar.h) -- rotates
 * its δ_i and solves again with the same factor: L x' = R δ. This is the
 * rotation estimate of Lipman et al. 2004 ("Differential coordinates for
 * interactive mesh editing") with the 1-ring fit of Sorkine & Alexa 2007 in
 * place of the normal frames. Fix-ups converge linearly (DESIGN §3.4): count
 * passes honestly. Measured (tests/test_arap.c, a 134-vertex ball of Spot
 * with every constraint rotated 30°, error of the bounding-box diagonal):
 * pass 0 = laplacian 5.9e-3, then 3.6e-3, 1.2e-3, 6.2e-4 after 1, 2, 3
 * passes (from the plain pass 0: 4.1e-2, 2.0e-2, 9.8e-3, 4.7e-3). ROI 10k:
 * about 12 ms per solve with 3 passes on the 2-core reference machine.
 *
 * options: passes (0 = LAPLACIAN_ROT_DEFAULT_PASSES), weights (uniform, the
 * default, or cotangent: cotan.h); soft_handles, handle_weight, iterations
 * and threads are ignored. Hard constraints only, so set_handles is NULL
 * (a new handle set is a new factor; the host binds again).
 *
 * A solve is a pure function of t (nothing carries over between solves).
 * Threads: one thread at a time per state; solver_laplacian_rot() is
 * thread-safe. */
const mt_solver_vtable_t *solver_laplacian_rot(void);

#define LAPLACIAN_ROT_DEFAULT_PASSES 3u
#define LAPLACIAN_ROT_MAX_PASSES 1000u /* options.passes above it: MT_ERR_RANGE */

/* --- Beyond the vtable (tests, benchmarks); `state` comes from bind --- */

/* bind with a choice of pass 0; the vtable's bind is
 * laplacian_rot_bind_init(..., LAPLACIAN_ROT_INIT_IMPLICIT, ...). When the
 * `laplacian` solver refuses the ROI, IMPLICIT falls back to PLAIN and
 * laplacian_rot_info_t.note says why. */
enum { LAPLACIAN_ROT_INIT_IMPLICIT = 0, LAPLACIAN_ROT_INIT_PLAIN = 1 };
int laplacian_rot_bind_init(const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                            uint32_t initial, void **state, char *err, size_t err_len);

/* Passes per solve; 0 is allowed here and means the plain Laplacian solve
 * alone (pass 0). Values above LAPLACIAN_ROT_MAX_PASSES are clamped. */
void laplacian_rot_set_passes(void *state, uint32_t passes);

typedef struct laplacian_rot_info {
    uint32_t n, n_free;
    uint32_t passes;          /* per solve */
    uint32_t initial;         /* LAPLACIAN_ROT_INIT_* actually used for pass 0 */
    char note[256];           /* "" or why IMPLICIT fell back to PLAIN */
    double seconds_rotations; /* last solve: Procrustes fits + rotated δ */
    double seconds_solves;    /* last solve: constraint terms + CHOLMOD solves + scatter */
    cotan_weight_info_t weights;
} laplacian_rot_info_t;
void laplacian_rot_get_info(const void *state, laplacian_rot_info_t *out);

#endif
