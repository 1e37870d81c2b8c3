/* The "arap" solver: as-rigid-as-possible surface modeling (Sorkine & Alexa 2007). */
#ifndef MT_SOLVER_ARAP_H
#define MT_SOLVER_ARAP_H

#include "solver/cotan.h"
#include "solver/solver_abi.h"

#include <stdint.h>

/* Energy (Sorkine & Alexa 2007: the rigidity energy of every vertex's cell,
 * summed; here over every ROI vertex's cell of ROI edges, constrained
 * vertices included, so that a rigid motion of all constraints has energy 0):
 *     E(x', R) = Σ_i Σ_{j ∈ N(i)} w_ij |(x'_i − x'_j) − R_i (p_i − p_j)|²
 * with cotangent weights (cotan.h: clamped positive; `options.weights` is
 * ignored -- uniform weights make the energy depend on the tessellation).
 * Constraints are hard: BOUNDARY and HANDLE vertices are eliminated, the
 * unknowns are the FREE vertices, one n_free×n_free CHOLMOD factor of the
 * per-coordinate Laplacian serves x, y and z (3 right-hand sides per solve).
 *
 * One iteration = a global step (Σ_j w_ij (x'_i − x'_j) =
 * Σ_j w_ij/2 (R_i + R_j)(p_i − p_j) for every free i, the constrained terms
 * moved to the right) followed by a local step (R_i = V_i U_iᵀ from the
 * SVD of S_i = Σ_j w_ij e_ij e'_ijᵀ, i.e. the rotation closest to
 * S_iᵀ = Σ_j w_ij (x'_i − x'_j)(p_i − p_j)ᵀ, polar.h; a reflection goes to the
 * smallest singular direction). Each step minimises E over its variables, so
 * E never rises.
 *
 * Warm start: the rotations and positions persist in the state. The first
 * solve after bind (or arap_reset) starts from R = I, so its first global
 * step is the linearised (plain Laplacian) guess; every later solve starts
 * from the previous one's positions and rotations. solve() therefore depends
 * on the previous calls (as ARAP in any interactive tool does).
 * Convergence is linear and slow after a big jump (measured in
 * tests/test_arap.c, every constraint rotated 30° at once, cold start):
 * 12 iterations to 1e-3 of the bounding-box diagonal on a 134-vertex ball of
 * Spot, 20 on a 289-vertex sphere cap, 58 until a step is below 1e-7. A host
 * that solves once (the `deform` command) should raise the iteration count
 * or use arap_set_iterations' tolerance; a drag spreads the work over frames.
 *
 * options: iterations per solve (0 = ARAP_DEFAULT_ITERATIONS), threads for
 * the local step (0 = 1; at most ARAP_MAX_THREADS, fewer on small ROIs, see
 * ARAP_MIN_VERTICES_PER_THREAD); weights, soft_handles, handle_weight and
 * passes are ignored.
 *
 * set_handles is NULL: with hard constraints the handle set decides which
 * vertices are unknowns, so a new set is a new factor and the host binds
 * again (the prebinding path of DESIGN §3.3 is `laplacian`'s).
 *
 * Threads: a state is used by one thread at a time; distinct states are
 * independent. With threads > 1 the state owns persistent worker threads
 * (created at bind, joined at release) that run the local step; solve()
 * wakes them through a condition variable and allocates nothing.
 * solver_arap() is thread-safe (a constant table). */
const mt_solver_vtable_t *solver_arap(void);

#define ARAP_DEFAULT_ITERATIONS 6u
#define ARAP_MAX_ITERATIONS 100000u /* options.iterations above it: MT_ERR_RANGE */
#define ARAP_MAX_THREADS 8u
/* Fewer threads when a share would be smaller: measured on the 2-core
 * reference machine, two threads still win at ROI 1k (local step 0.30 ->
 * 0.24 ms) because waking the persistent worker costs microseconds, while
 * creating a thread per iteration costs 10-70 µs. */
#define ARAP_MIN_VERTICES_PER_THREAD 512u

/* --- Beyond the vtable (tests, benchmarks); `state` comes from bind --- */

/* Iterations per solve, and an optional early stop: with tolerance > 0 a
 * solve stops after the first iteration whose global step moved no free
 * vertex by more than tolerance × the ROI's rest bounding-box diagonal, and
 * at max_iterations at the latest (0 = keep the current count; clamped to
 * ARAP_MAX_ITERATIONS). */
void arap_set_iterations(void *state, uint32_t max_iterations, double tolerance);

/* Forget the warm start: the next solve starts from R = I again. */
void arap_reset(void *state);

/* E(x', R) of the current positions and rotations (after the last solve's
 * final local step). */
double arap_energy(const void *state);

typedef struct arap_info {
    uint32_t n, n_free;
    uint32_t threads;        /* threads running the local step (caller included) */
    uint32_t iterations_run; /* last solve */
    double last_step;        /* largest free-vertex move of the last global step (model units) */
    double seconds_local;    /* last solve: local steps (rotations + right-hand side parts) */
    double seconds_global;   /* last solve: right-hand side gather + CHOLMOD solve + scatter */
    cotan_weight_info_t weights;
} arap_info_t;
void arap_get_info(const void *state, arap_info_t *out);

#endif
