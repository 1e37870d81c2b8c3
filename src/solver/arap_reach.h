/* The "arap-reach" solver (the default): clustered ARAP with soft, reach-limited handles, warm-started. */
#ifndef MT_SOLVER_ARAP_REACH_H
#define MT_SOLVER_ARAP_REACH_H

#include "solver/cotan.h"
#include "solver/solver_abi.h"

#include <stddef.h>
#include <stdint.h>

/* docs/deformation.md is the design document (the method, why, parameters,
 * costs, measurements, references); this header is the contract.
 *
 * Energy, over the ROI positions x (BOUNDARY vertices fixed at rest, every
 * other vertex -- FREE and HANDLE alike -- an unknown):
 *
 *   E(x, R) = ¼ Σ_i Σ_{j∈N(i)} w_ij |(x_i − x_j) − R_c(i) (p_i − p_j)|²
 *           + Σ_h ρ_h(√(|c_hᵀx − g_h|² + Σ_k |Xᵀd_hk − o_hk|²))
 *
 * The first term is ARAP (Sorkine & Alexa 2007) with cotangent weights
 * (cotan.h); c(i) is the rotation cluster of vertex i (one per vertex by
 * default; cluster_size > 1 gives FAST-style clusters, Jacobson et al. 2012).
 * The second pulls each handle's area-weighted centroid c_hᵀx towards its
 * target g_h with the pseudo-Huber penalty ρ_h(r) = F_h (√(r² + r0_h²) − r0_h):
 * a spring κ times stiffer than the part for small r (r0_h = σ ℓ_h / κ), a
 * pull of at most F_h beyond (F_h = σ ℓ_h / a_h, with a_h = c_hᵀ L⁻¹ c_h the
 * handle's compliance in the linearised energy and ℓ_h its geodesic distance
 * to the fixed ring). The residual also holds the disc's orientation: d_hk
 * (k = 1, 2) are its two principal moment functionals and o_hk their rest
 * values (arap_reach.c, orientation_modes), so that the pull is per-vertex
 * soft constraints Σ a_i |x_i − p_i − τ|² on the disc's affine part, their
 * sum still bounded by F_h: a grabbed disc keeps its rest orientation,
 * translated, as a hard handle's does, instead of swinging a limb about its
 * joint to put the centroid on the finger. Three limits keep a visitor from
 * breaking the part:
 *   - reach: in a ROI whose ring is one loop (a part hanging from one joint),
 *     g_h is the finger moved into the ball around the loop's centre of
 *     radius (1 + s) × max(rest distance, 0.9 × distance along the surface):
 *     past reach the part swings to point at the finger and keeps its length,
 *     its turn kept to the angle that moves its farthest vertex by
 *     ARAP_REACH_SWING_SHARE × the drag;
 *   - strain: while some edge is stretched by more than max_strain
 *     (log l'/l), every pull of the ROI is weakened (a controller acting
 *     once per solve; arap_reach_solve.c);
 *   - volume: when the ROI's moving region is closed against its ring, every
 *     global step is projected back into V0 ± band × (the part's volume)
 *     along an ARAP-smooth field (arap_reach_volume.c).
 *
 * Iterations: a local step takes each cluster's rotation (Newton steps on
 * SO(3) warm-started from the last, exact polar decomposition as fallback,
 * polar.h) through a sparse map from positions to covariances precomputed at
 * bind; a global step minimises the quadratic that majorises E at the
 * current x (ρ replaced by its IRLS quadratic ω_h/2 |c_hᵀx − g_h|²,
 * ω = ρ'(r)/r):
 *     (L + C Ω Cᵀ) x = b(R) + C Ω G
 * with L the per-coordinate cotangent Laplacian over the unknowns (one
 * simplicial CHOLMOD factor, three right-hand sides) and C the handles'
 * centroid and moment weights (up to 3 columns per handle). L is factored
 * once per ROI and never again: the handle term is a rank-(≤ 3h) update
 * solved by Woodbury, x = y + W M⁻¹ (G − Cᵀy) with y = L⁻¹ b, W = L⁻¹ C
 * (one 3-column back substitution per handle when the handles change) and
 * M = CᵀW + Ω⁻¹. So a ROI bound with no handle ("prebound") takes handles in
 * set_handles without refactoring, in ~h back substitutions.
 * The iterations are accelerated by Anderson's method (Peng et al. 2018)
 * with their energy safeguard; without the volume projection and the strain
 * limit, E never rises.
 *
 * Warm start: positions and rotations persist between solves; every solve
 * runs `iterations` iterations from where the last one ended (0 = automatic:
 * chosen at bind from the ROI's size so that a solve costs about
 * ARAP_REACH_FRAME_FLOPS), stopping early once no vertex moved more than
 * `tolerance` × the ROI's rest diagonal. A host that wants the converged
 * pose calls solve again with the same t until the positions stop changing
 * (the app does, frame by frame, after the finger stops; `deform` does at
 * once).
 *
 * Handles are soft: the vtable's "handle vertices come back at rest + t"
 * does not hold; they come back where the pull leaves them (on the target
 * within a small fraction of the drag when the part can follow without
 * much stretch). BOUNDARY vertices come back at rest, bit for bit. A ROI
 * needs at least one BOUNDARY vertex (the ring is what holds the part).
 * options: iterations (per solve; 0 = automatic); threads (ignored: one
 * thread, the app's other core renders), weights, soft_handles,
 * handle_weight and passes are ignored.
 *
 * Threads: a state is used by one thread at a time; distinct states are
 * independent. solve() allocates nothing. solver_arap_reach() is thread-safe. */
const mt_solver_vtable_t *solver_arap_reach(void);

/* Parameters; zero = default, resolved in one place (arap_reach.c). */
typedef struct arap_reach_params {
    uint32_t cluster_size; /* vertices per rotation cluster; 1 = one rotation per vertex */
    double stretch;        /* σ: the stretch the pull may cause, × ℓ_h */
    double stiffness;      /* κ: the spring's stiffness over the part's linear stiffness */
    uint32_t iterations;   /* per solve; 0 = automatic */
    double tolerance;      /* early stop, × ROI rest diagonal; < 0 = never stop early */
    int hard;              /* 1: centroids exactly on their targets (Ω⁻¹ = 0), no reach limit (tests) */
    int no_acceleration;   /* 1: plain local/global iterations (tests compare) */
    double reach_slack;    /* s: a target may be (1 + s) × its reach radius from a ring loop */
    int no_reach;          /* 1: targets are not limited to the reach (tests compare) */
    int no_volume;         /* 1: no volume term (tests compare) */
    double volume_band;    /* the part's volume may change by ± this share before the term acts */
    double max_strain;     /* stretch log(l'/l) an edge may reach before the pulls weaken; < 0 = none */
    int no_orientation;    /* 1: the pull holds the disc's centroid only, not its orientation (tests compare) */
} arap_reach_params_t;

#define ARAP_REACH_DEFAULT_CLUSTER_SIZE 1u
/* σ = 2: F_h is the force that moves the handle 2ℓ_h in the linearised
 * energy, whose rotations are frozen, so it resists a swing as it would a
 * stretch. A part swinging about its ring moves its handle by up to the
 * chord of a half turn, 2ℓ_h: with σ = 1 the bound stopped reachable drags
 * short (venus' head dragged by 10% of the diagonal ended 14% of the drag
 * off the finger, test_posing); past reach the reach and strain limits, not
 * F_h, keep the part whole. */
#define ARAP_REACH_DEFAULT_STRETCH 2.0
#define ARAP_REACH_DEFAULT_STIFFNESS 100.0
#define ARAP_REACH_DEFAULT_TOLERANCE 1e-6
#define ARAP_REACH_DEFAULT_SLACK 0.10
/* With the part's volume as the scale the mesh changes by less (the part is
 * inside it); with the mesh's, 0.09 keeps it under the 10% of issue 13. */
#define ARAP_REACH_DEFAULT_VOLUME_BAND 0.09
#define ARAP_REACH_DEFAULT_MAX_STRAIN 1.2
/* Edges shorter than this share of the mean are not judged by the strain limit. */
#define ARAP_REACH_STRAIN_MIN_EDGE 0.25
/* The share of the graph distance along the surface that counts as reach
 * (edge paths zigzag: they are 5-15% longer than the surface geodesic). */
#define ARAP_REACH_GEODESIC_SHARE 0.9
/* Automatic iterations per solve: as many as fit this many units of the
 * cost model (iteration_flops in arap_reach.c; about 3.5 ms of one core of
 * the 2-core reference machine: an iteration at ROI 10k is ~8e6 units and
 * ~2.5 ms), at least 1, at most ARAP_REACH_MAX_AUTO. */
#define ARAP_REACH_FRAME_FLOPS 1.2e7
#define ARAP_REACH_MAX_AUTO 8u
#define ARAP_REACH_MAX_ITERATIONS 100000u
/* Past reach, the turn of the part about its joint is kept to the angle
 * that moves its farthest vertex by this share of the drag (limit_reach in
 * arap_reach.c): under the twice the drag of issue 13, with room for the
 * part's bending. */
#define ARAP_REACH_SWING_SHARE 1.5
/* A disc's orientation mode (its principal direction k, of spread λ_k in
 * its area-weighted covariance) is held when λ_k is at least this share of
 * the largest: a disc of one vertex, or of a row of vertices across its
 * second direction, has no orientation to hold there. */
#define ARAP_REACH_ORIENT_MIN_SPREAD 1e-3
/* Handles per ROI beyond which set_handles refuses (the Woodbury system is
 * at most 3h×3h: each handle's centroid and its two orientation modes). */
#define ARAP_REACH_MAX_HANDLES 64u

/* bind with explicit parameters (`params` may be NULL: defaults); the
 * vtable's bind is this with NULL. Returns 0 or a negative MT_ERR_* with one
 * line in err. */
int arap_reach_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                    const arap_reach_params_t *params, void **state, char *err, size_t err_len);

/* Iterations per solve (0 = keep) and the early-stop tolerance (× ROI rest
 * diagonal; < 0 = never stop early). */
void arap_reach_set_iterations(void *state, uint32_t iterations, double tolerance);

/* Forget the warm start: rest positions, identity rotations. */
void arap_reach_reset(void *state);
/* Warm start from `positions` (n×3, ROI order; BOUNDARY entries unused):
 * the free vertices there, the acceleration's history forgotten. NULL-safe. */
void arap_reach_warm(void *state, const float *positions);

/* The volume the band is a share of (arap_reach_params_t.volume_band): by
 * default the part's own (the ROI closed at its ring), which a host that
 * knows the whole closed mesh may replace by the mesh's volume (V0 > 0), so
 * that the band bounds the mesh's change as the host measures it (the app
 * and `deform` do). 0 restores the default. Returns 0 or MT_ERR_INVALID (a
 * negative or non-finite volume). */
int arap_reach_set_volume_scale(void *state, double volume);

/* E(x, R) of the current positions and rotations. */
double arap_reach_energy(const void *state);

typedef struct arap_reach_info {
    uint32_t n, unknowns, clusters, handles;
    uint32_t iterations;     /* per solve (resolved) */
    uint32_t iterations_run; /* last solve */
    double last_step;        /* largest vertex move of the last global step (model units) */
    double diagonal;         /* ROI rest bounding-box diagonal */
    double seconds_local, seconds_global; /* last solve */
    double seconds_clusters, seconds_handles; /* bind: clustering + maps; last set_handles */
    double flops_per_iteration;               /* the estimate behind automatic iterations */
    uint32_t polar_fallbacks;                 /* local steps that needed the exact polar (since bind) */
    uint32_t aa_rejected;                     /* accelerated steps undone by the safeguard (since bind) */
    int volume;                               /* 1: the volume term is on (the moving region is closed) */
    uint32_t volume_skipped;                  /* projections without an admissible root (since bind) */
    double pull_scale;                        /* the strain limit's scale of the pulls (1 = full) */
    double strain;                            /* max log(l'/l) of the judged edges, last iteration */
    uint32_t pull_limited;                    /* iterations that lowered the pull (since bind) */
    cotan_weight_info_t weights;
} arap_reach_info_t;
void arap_reach_get_info(const void *state, arap_reach_info_t *out);

/* Where handle h stands after the last solve: its centroid, its target, the
 * pull's reach length ℓ_h and force F_h (model units). Returns 0 or
 * MT_ERR_RANGE (h >= handle count). */
typedef struct arap_reach_handle_info {
    double centroid[3], target[3], limited[3]; /* limited: the target within reach */
    double reach_length, force, compliance;
} arap_reach_handle_info_t;
int arap_reach_get_handle(const void *state, uint32_t h, arap_reach_handle_info_t *out);

/* The cluster of each ROI vertex (n entries, ids < clusters), for tests. */
const uint32_t *arap_reach_clusters(const void *state);

#endif
