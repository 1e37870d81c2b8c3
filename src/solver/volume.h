/* Volume preservation after a solve (von Funck et al. 2008, thesis §3.3.2, DESIGN §4): one λ per ROI from a cubic. */
#ifndef MT_SOLVER_VOLUME_H
#define MT_SOLVER_VOLUME_H

#include "core/error.h"
#include "mesh/mesh.h"
#include "solver/solver_abi.h"

#include <stdbool.h>
#include <stdint.h>

/*
 * The recipe (thesis eqs 3.27-3.33 with the corrections of DESIGN §4):
 *
 *   V(M)  = 1/6 Σ_faces v_a · (v_b × v_c)                          (eq. 3.27)
 *   d_i   = the vector from rest v_i to the closest point on the SURFACE of
 *           the axis-aligned box of its part's rest vertices (a vertex inside
 *           the box goes to the nearest face of the box, not to itself)
 *   w_i   = 1 - dist(i, nearest handle vertex) / max dist, geodesic through
 *           the ROI's edges; 1 on the handles, 0 on the boundary ring  (eq. 3.31)
 *   f_i   = w_i · L_i d_i, L_i the linear part of T_i                (eq. 3.32)
 *   V(v' + λ f) = V0  ⇔  c0 λ³ + c1 λ² + c2 λ + c3 = 0          (eqs 3.28-3.30)
 *   v''   = v' + λ f, λ the real root of smallest |λ|                (eq. 3.33)
 *
 * T_i is the similarity transform with translation of DESIGN §3.2, fitted
 * here from the REST 1-ring of i (i and its neighbours) to the same vertices'
 * positions after the solve: (s, h, t) = (AᵢᵀAᵢ)⁻¹Aᵢᵀ bᵢ, L_i = s I + [h]×.
 * The thesis writes f_i = w_i (T_i(v'_i + d_i) - T_i v_i): the translation
 * cancels and v'_i is a typo for v_i, so f_i = w_i L_i d_i. For the
 * `laplacian` solver L_i is exactly that solver's implicit T_i; for `arap`,
 * `laplacian-rot` and any plugin (which expose no T_i) it is the best
 * similarity of the vertex's 1-ring in the same least-squares sense, so the
 * correction is solver-independent. Because the fit includes a translation,
 * it separates exactly (centre the ring): s = Σ p·q / Σ|p|², h = K⁻¹ Σ p × q,
 * with p the rest ring about its centroid, q the new ring and
 * K = Σ (|p|² I - p pᵀ); bind stores, per vertex, d_i / Σ|p|² and
 * -[d_i]× K⁻¹ (times w_i in the frame), so a frame costs one pass over the
 * 1-rings (in float: f only has to be the same field that the cubic, in
 * double, then uses). A ring whose rest points are collinear gets the
 * minimum-norm rotation (pseudo-inverse of K), one collapsed to a point
 * gets L = 0.
 *
 * Cost (`morphtable bench volume`, this 2-core machine, one thread): about
 * 0.02 ms per frame at ROI 1k, 0.2 ms at 10k, 1.1 ms at 50k; bind 0.7 /
 * 6-10 / 40 ms. Where the CPU has AVX2+FMA the two per-frame passes run as
 * gathers over packed blocks (chosen at run time; the build stays
 * baseline x86-64), otherwise as portable C. One thread on purpose: the
 * app's second core runs the job thread (binds), and separate ROIs can be
 * corrected by separate threads (distinct states are independent).
 *
 * Exactness. The volume is that of the WHOLE closed mesh (every component):
 * the faces that touch no moving (FREE or HANDLE) vertex of the ROI are
 * summed once at bind (at the volume mesh's positions: boundary vertices
 * stay at rest, as the solver ABI returns them); a frame re-sums only the
 * faces around the moving vertices, in double precision, about the centre
 * of the mesh's bounding box (the terms of eq. 3.27 cancel heavily far from
 * the origin). The cubic's coefficients are the exact expansion of those
 * triple products, in double; the displayed v'' is rounded to float
 * afterwards (measured: 1e-13..1e-9 of V0, far below the 1e-6 target). The next solve never starts from v'' (thesis fig. 3.12):
 * these functions never touch solver state, and the caller keeps v'.
 *
 * What it can and cannot do: a loss of volume is given back by moving out
 * along f (which mostly points outwards), which only inflates. A large GAIN
 * sometimes cannot be: the field is tapered (w → 0 at the boundary, d → 0
 * on the box), so moving in along f dents the part before its volume is
 * back, and the cubic has no real root of sane size (c1 > 0 and the
 * quadratic part has no real root). Such
 * a λ (one that would move a vertex farther than max_displacement) is never
 * applied: the frame keeps v' and says VOLUME_NO_ROOT. Measured on the closed
 * organic meshes with the three built-in solvers (tests/test_volume.c), 2 of
 * 84 large drags, both +6..22% gains under the linearised `laplacian`.
 *
 * V0 is the volume of the mesh given to volume_mesh_create; a frame equal to
 * those positions (no handle moved) corrects nothing, bit for bit.
 *
 * Several ROIs (volume_set_t): one λ each, solved in turn against the whole
 * closed mesh, each ROI restoring the volume change it caused. See
 * volume_set_correct for why.
 *
 * Refusals: an open mesh (boundary edges), a non-manifold one, one whose
 * faces are inconsistently oriented, or one whose enclosed volume is nearly
 * zero has no meaningful enclosed volume to keep; volume_mesh_create refuses
 * it with MT_ERR_UNSUPPORTED and a sentence for the UI and the command line,
 * never a silent wrong answer.
 *
 * Threads: a volume_mesh_t is read-only after creation and may be shared by
 * states used on different threads. A volume_state_t (and a volume_set_t) is
 * used by one thread at a time; distinct states are independent.
 * cubic_smallest_real_root is thread-safe.
 */

/* A closed mesh whose enclosed volume is below this fraction of its
 * bounding-box diagonal cubed is refused (a flat double-sided sheet, a mesh
 * whose shells cancel). A unit cube has 1/√27 ≈ 0.19. */
#define VOLUME_DEFAULT_MIN_RELATIVE_VOLUME 1e-6

/* ---- the mesh ----------------------------------------------------------- */

typedef struct volume_mesh volume_mesh_t;

/* Zero-initialise; every zero means "default". */
typedef struct volume_mesh_desc {
    const mesh_topology_t *topology; /* required: welded faces, edges, boundary counts */
    /* Required: the mesh's input vertex_count×3 positions (welded w at
     * positions[3 * welded_rep[w]]): the shape whose volume V0 is kept. */
    const float *positions;
    /* Refusal threshold on |V0| / diagonal³; 0 = VOLUME_DEFAULT_MIN_RELATIVE_VOLUME. */
    double min_relative_volume;
} volume_mesh_desc_t;

/* Checks that the mesh encloses a volume and keeps what every ROI needs
 * (welded faces, vertex -> face lists, rest positions, V0): copies, so the
 * topology and positions may be freed afterwards. O(n + m).
 * Returns 0 or, with one line in `d` (may be NULL):
 *   MT_ERR_UNSUPPORTED  "the mesh is open (16 boundary edges): volume
 *                       preservation needs a closed mesh"; non-manifold
 *                       edges; inconsistently oriented faces; a volume below
 *                       the threshold
 *   MT_ERR_INVALID      NULL fields, a threshold that is negative or not
 *                       finite, non-finite positions
 *   MT_ERR_NOMEM
 * Thread-safe. */
int volume_mesh_create(const volume_mesh_desc_t *desc, volume_mesh_t **out, mt_diag_t *d);
/* NULL-safe; sets *m = NULL. Destroy every state bound to it first. */
void volume_mesh_destroy(volume_mesh_t **m);
/* V0, the signed volume of the mesh as created (double precision). */
double volume_mesh_rest_volume(const volume_mesh_t *m);

/* ---- one ROI ------------------------------------------------------------ */

typedef struct volume_state volume_state_t;

/* Zero-initialise; every zero means "default". */
typedef struct volume_bind_desc {
    /* Required: the ROI as the solver was bound with it (local ids 0..n-1;
     * rest, nbr_offset, nbr and role are read: HANDLE vertices are the
     * sources of the weights; handle_of, faces and handle_count are not). */
    const mt_solver_roi_t *roi;
    /* Required: n welded ids (volume mesh vertices), one per local id; the
     * 1-ring of every FREE or HANDLE vertex must be inside the ROI. */
    const uint32_t *welded;
    /* Optional: n part ids (any uint32 values) for the per-part boxes of d_i;
     * NULL = one box around all moving vertices. A box is taken over the
     * FREE and HANDLE vertices of that part inside this ROI (for an ROI made
     * of whole parts: the whole part). */
    const uint32_t *part;
    /* Guard against an absurd root: a λ that would move a vertex farther
     * than this (model units) is not applied (VOLUME_NO_ROOT). 0 = the
     * diagonal of the ROI's rest bounding box. */
    double max_displacement;
    /* VOLUME_BIND_* bits; 0 = defaults. */
    uint32_t flags;
} volume_bind_desc_t;

/* Use the portable loops even where the CPU has AVX2 (tests compare the two
 * paths; the fields agree to float rounding, both corrections are exact). */
#define VOLUME_BIND_PORTABLE 1u

/* Precomputes one ROI's correction: the faces around its moving vertices and
 * the constant volume of all the others, the boxes and d_i, the geodesic
 * weights (multi-source Dijkstra from the handle vertices over the ROI's
 * edges, Euclidean rest lengths), and each moving vertex's fit. `mesh` is
 * borrowed and must outlive the state. O(n log n + faces touched).
 * An ROI without handles binds with w = 0 (no field) until
 * volume_state_set_handles gives it some.
 * Returns 0 or, with one line in `d` (may be NULL):
 *   MT_ERR_INVALID  NULL arguments or ROI arrays, n = 0, a role out of range,
 *                   a neighbour or welded id out of range, a welded id used
 *                   twice, non-finite rest positions, a moving vertex whose
 *                   face has a corner outside the ROI (names both), a
 *                   max_displacement that is negative or not finite
 *   MT_ERR_NOMEM
 * Thread-safe (reads its inputs and the mesh only). */
int volume_bind(const volume_mesh_t *mesh, const volume_bind_desc_t *desc, volume_state_t **out,
                mt_diag_t *d);
/* NULL-safe; sets *s = NULL. */
void volume_state_destroy(volume_state_t **s);

/* New handles over the same vertices (solver ABI set_handles): `handle_of`
 * (n entries, UINT32_MAX = not a handle; the FREE/HANDLE/BOUNDARY split of
 * bind is kept, a handle on a BOUNDARY vertex is MT_ERR_INVALID). Recomputes
 * the weights only: O(n log n), allocation-free. */
int volume_state_set_handles(volume_state_t *s, const uint32_t *handle_of, mt_diag_t *d);

typedef enum volume_status {
    VOLUME_CORRECTED = 0, /* λ applied: V(v'') = V0 to rounding */
    VOLUME_UNCHANGED = 1, /* nothing to correct (V(v') = V0 exactly): λ = 0, v'' = v' bit for bit */
    VOLUME_NO_FIELD = 2,  /* f ≡ 0 (no handle, every d_i = 0): λ = 0, v'' = v' */
    VOLUME_NO_ROOT = 3,   /* no real root, or its smallest one exceeds max_displacement:
                           * λ = 0, v'' = v' (the volume change stays; shown to the user) */
} volume_status_t;

/* What one correction did. Volumes are of the whole mesh, signed, double. */
typedef struct volume_report {
    double rest;     /* V0 */
    double before;   /* V(v'): after the solve */
    double after;    /* V(v' + λ f) in double (the cubic's value; the float
                      * rounding of v'' adds ~1e-8 relative on top) */
    double lambda;
    double coef[4];  /* c0..c3 of eq. 3.29 (already divided by 6) */
    double max_field;  /* max |f_i| (model units) */
    uint32_t status; /* volume_status_t */
} volume_report_t;

/* One frame: `roi_positions` is v' (n×3, local order, from the solver), and
 * `corrected` receives v'' (n×3; may be the same array). Vertices whose f_i
 * is zero (boundary, unreachable, w = 0) are copied bit for bit; when λ = 0
 * the whole output is bit-identical to the input. `r` may be NULL.
 * Allocation-free. Returns 0 (see r->status for what happened) or
 * MT_ERR_INVALID (NULL arguments, non-finite positions: output = input
 * where it can be written). */
int volume_correct(volume_state_t *s, const float *roi_positions, float *corrected,
                   volume_report_t *r);

/* ---- several ROIs --------------------------------------------------------- */

typedef struct volume_set volume_set_t;

/* Groups `count` states bound to the same volume mesh (the states are
 * borrowed and must outlive the set; their order is the solving order).
 * Returns 0, MT_ERR_INVALID (count = 0, NULL, states of different meshes,
 * a vertex moved by two ROIs: names it and both ROIs) or MT_ERR_NOMEM. */
int volume_set_create(volume_state_t *const *states, uint32_t count, volume_set_t **out,
                      mt_diag_t *d);
void volume_set_destroy(volume_set_t **set);

/*
 * Corrects every ROI of the set, in order: ROI k gets one λ_k so that it
 * gives back exactly the volume change of the faces it owns (the faces
 * around its moving vertices that no earlier ROI moves), evaluated with the
 * other ROIs at their current positions (earlier ones already corrected),
 * plus whatever an earlier ROI could not give back (NO_FIELD / NO_ROOT).
 *
 * Why this and not a single λ, a joint system, or "each ROI restores the
 * whole mesh's V0": the target is the volume of the whole closed mesh, but
 * a user who drags two arms expects EACH arm to keep its volume. Restoring
 * V0 with the first ROI alone inflates it to pay for the second; one common
 * λ scales both fields together and lets a thin part pay for a fat one; a
 * joint system of K cubics has no unique smallest root. Separate ROIs
 * normally share no face (roi_set_build merges ROIs that touch: one's
 * moving vertices in the other's ring), so the volume change is a sum of
 * per-ROI changes and each cubic is independent: the result does not depend
 * on the order, equals each state's own volume_correct, the per-ROI parts
 * sum to V0 exactly, and each part keeps its own volume (tested). When ROIs
 * from elsewhere do share faces, a shared face's change is charged to the
 * first ROI in order, later ROIs see the earlier ones' corrected positions
 * (a vertex moved by ROI j is read from ROI j), and the whole mesh still
 * ends at V0 to rounding (tested). An ROI that cannot correct (NO_FIELD,
 * NO_ROOT) leaves its change to the next one.
 *
 * roi_positions[k] is v' of ROI k, corrected[k] receives its v'' (may equal
 * roi_positions[k]); reports (count entries) and total (rest = V0, before =
 * V(all v'), after = V(all v''), lambda = 0, status = the worst) may be NULL.
 * Allocation-free. Returns 0 or MT_ERR_INVALID.
 */
int volume_set_correct(volume_set_t *set, const float *const *roi_positions,
                       float *const *corrected, volume_report_t *reports, volume_report_t *total);

/* ---- building blocks, exposed for tests and benchmarks ---------------- */

/* The real root of c[0] λ³ + c[1] λ² + c[2] λ + c[3] = 0 (thesis order:
 * c[0] leads) of smallest |λ|, polished by Newton's method. Leading zeros
 * lower the degree (quadratic, linear); all-zero coefficients give λ = 0
 * (every λ solves it); c[3] = 0 gives exactly 0. Works for any coefficient
 * scale (powers of two normalise both coefficients and λ). A root of
 * multiplicity m is found to about eps^(1/m) relative. Returns 0 with *root,
 * MT_ERR_RANGE when there is no real root (a quadratic with complex roots,
 * or a nonzero constant), or MT_ERR_INVALID (NULL or non-finite
 * coefficients); *root = 0 on failure. */
int cubic_smallest_real_root(const double c[4], double *root);

/* Facts about a bound state, for messages, tests and benchmarks. */
typedef struct volume_state_info {
    uint32_t n;              /* ROI vertices */
    uint32_t moving;         /* FREE + HANDLE vertices (those with a fit) */
    uint32_t faces;          /* faces re-summed per frame */
    uint32_t handles;        /* handle vertices */
    uint32_t degenerate_rings; /* fits that needed the pseudo-inverse */
    uint32_t boxes;          /* part boxes */
    double max_distance;     /* the geodesic max dist of eq. 3.31 */
    double max_displacement; /* the guard in use */
} volume_state_info_t;
void volume_state_get_info(const volume_state_t *s, volume_state_info_t *out);

/* Read-only views into a bound state (n entries / n×3), for tests and the
 * app's debug overlay: the weights w_i and the rest displacements d_i. */
const float *volume_state_weights(const volume_state_t *s);
const float *volume_state_box_vectors(const volume_state_t *s);

/* f_i of the last volume_correct / volume_set_correct (zero where w = 0,
 * and for i >= n), for tests and debugging. */
void volume_state_field(const volume_state_t *s, uint32_t i, double f[3]);

#endif
