/* Cotangent weights and the per-coordinate Laplacian over FREE vertices, constraints eliminated. */
#ifndef MT_SOLVER_COTAN_H
#define MT_SOLVER_COTAN_H

#include "core/error.h"
#include "solver/solver_abi.h"
#include "solver/sparse.h"

#include <stddef.h>
#include <stdint.h>

/* Shared by `arap` and `laplacian-rot` (DESIGN §3.4, §10: "prefer the
 * per-coordinate Laplacian, one n×n factor, three right-hand sides").
 *
 * Weights. w_ij = (cot α_ij + cot β_ij) / 2 over the ROI triangles that hold
 * edge ij (Pinkall & Polthier 1993, as in Sorkine & Alexa 2007), or w_ij = 1
 * (uniform; with symmetric weights the uniform 1/d_i rows of the thesis are
 * the same system up to a row scaling, so the solution is the same). The
 * weight is one number per CSR entry of the ROI (roi->nbr), equal for ij and
 * ji. Policy for bad geometry, so that no NaN and no indefinite matrix can
 * come out of any input:
 *   - a degenerate triangle (a repeated or out-of-range corner, a non-finite
 *     corner, or twice its area below COTAN_DEGENERATE × its longest edge²)
 *     contributes nothing;
 *   - the edge weight is clamped into [COTAN_WEIGHT_MIN, COTAN_WEIGHT_MAX].
 *     Negative cotangent weights (the two angles facing an edge sum to more
 *     than π) keep the Dirichlet energy positive semi-definite in theory, but
 *     ARAP needs w >= 0: with a negative weight a vertex's covariance
 *     Σ w e eᵀ at rest can be indefinite and its best rotation is then not
 *     the identity, so the rest shape would not be a fixed point. Positive
 *     weights also make L a weighted graph Laplacian, positive definite after
 *     elimination whenever every free vertex is connected to a constraint,
 *     so the factorization cannot fail on a bad mesh. An edge without any
 *     ROI triangle (a ring-to-ring edge, a point set without faces) gets the
 *     minimum. The price is that the weights of badly shaped (non-Delaunay)
 *     triangles are not exactly cotangent; the counts are reported.
 *
 * Reduced system. With the constrained vertices C (BOUNDARY and HANDLE)
 * known, the rows of the free vertices F read
 *     Σ_j w_ij (x_i − x_j) = b_i            (i ∈ F)
 * i.e. L_FF x_F = b_F + Σ_{j ∈ C} w_ij x_j, with L_FF symmetric positive
 * definite (diagonal Σ_j w_ij, off-diagonal −w_ij). One factor serves the
 * x, y and z columns in one solve. */

#define COTAN_WEIGHT_MIN 1e-3
#define COTAN_WEIGHT_MAX 1e3
#define COTAN_DEGENERATE 1e-12

typedef struct cotan_weight_info {
    uint32_t degenerate_faces; /* triangles that contributed nothing */
    uint32_t clamped_low;      /* edges raised to COTAN_WEIGHT_MIN (negative, tiny or faceless) */
    uint32_t clamped_high;     /* edges lowered to COTAN_WEIGHT_MAX (slivers) */
    uint32_t unmatched_face_edges; /* triangle edges missing from the CSR (ignored) */
} cotan_weight_info_t;

/* Fills w_out (roi->nbr_offset[roi->n] entries, aligned with roi->nbr) with
 * the weights of `kind` (MT_SOLVER_WEIGHTS_UNIFORM or _COTAN) as above.
 * Assumes a ROI that passed lap_system_bind's checks (in range, sorted CSR).
 * `info` may be NULL. Returns 0 or MT_ERR_INVALID (unknown kind). No
 * allocation; thread-safe. */
int cotan_weights(const mt_solver_roi_t *roi, uint32_t kind, double *w_out,
                  cotan_weight_info_t *info);

/* A bound per-coordinate Laplacian: copies of the ROI (the host's arrays may
 * go away after bind), the weights, the free/constrained numbering and one
 * CHOLMOD factor of L_FF. Used by one thread at a time. */
typedef struct lap_system {
    uint32_t n;      /* ROI vertices */
    uint32_t n_free; /* rows of the reduced system */
    uint32_t handle_count;
    uint32_t *nbr_offset;  /* n+1 */
    uint32_t *nbr;         /* nbr_offset[n] */
    uint32_t *rev;         /* nbr_offset[n]: CSR index of the reverse edge (j, i) */
    double *w;             /* nbr_offset[n]: edge weights */
    uint8_t *role;         /* n */
    uint32_t *handle_of;   /* n */
    uint32_t *free_index;  /* n: row of a FREE vertex, UINT32_MAX for constrained ones */
    uint32_t *free_vertex; /* n_free: ROI vertex of each row */
    float *rest_f;         /* n×3: the rest positions as given (exact outputs for constraints) */
    double *rest;          /* n×3 */
    /* Bind time, cotangent weights only (else NULL), until lap_system_free_faces:
     * what the weights found per ROI face f, for later passes of a bind over
     * the same faces (the volume term's closedness, the vertex areas).
     * face_slot[3f+k] is the CSR entry of the directed edge c[k]→c[k+1]
     * (UINT32_MAX: not in the CSR, or a face with a repeated or out-of-range
     * corner); face_area2[f] twice its area, sqrt(|(c1−c0)×(c2−c0)|²) in
     * doubles (NAN for such a face). */
    uint32_t face_count;
    uint32_t *face_slot;
    double *face_area2;
    double diagonal;       /* rest bounding-box diagonal of the ROI (0 for a point) */
    sparse_ctx_t *ctx;
    sparse_factor_t *factor; /* NULL when n_free = 0 */
    cotan_weight_info_t weight_info;
    double seconds_assemble, seconds_analyze, seconds_factorize;
    size_t factor_nonzeros;
} lap_system_t;

/* Checks the ROI (every message names the field: counts, NULL arrays, CSR
 * offsets and ids in range, sorted, no self-loops, symmetric; roles; handle
 * ids < handle_count; finite rest positions; every FREE vertex connected to
 * a constraint, else the matrix would be singular), copies it, computes the
 * weights and factors L_FF (then runs one 3-column solve so that later
 * solves allocate nothing). *s is overwritten. Returns 0 or MT_ERR_INVALID /
 * MT_ERR_RANGE / MT_ERR_NOMEM / a mapped CHOLMOD error, with `d` filled; on
 * failure *s is freed. */
int lap_system_bind(lap_system_t *s, const mt_solver_roi_t *roi, uint32_t weights, mt_diag_t *d);
/* The same with CHOLMOD ordering / factorization kind options (sparse.h;
 * NULL = defaults) and without the warm-up solve when `rows_only`: for a
 * caller that solves only through sparse_factor_solve_rows (its workspace
 * is made at factorization), the warm-up is a wasted back substitution
 * (3% of arap-reach's bind at ROI 10k). */
int lap_system_bind_with(lap_system_t *s, const mt_solver_roi_t *roi, uint32_t weights,
                         const sparse_options_t *sparse, int rows_only, mt_diag_t *d);
void lap_system_free(lap_system_t *s);
/* Frees face_slot / face_area2 (once the bind's passes over the faces are done). */
void lap_system_free_faces(lap_system_t *s);

/* Positions of the constrained vertices in x (n×3 interleaved doubles):
 * BOUNDARY at rest, HANDLE at rest + t[handle_of] (t: handle_count×3).
 * FREE entries are left alone. Returns 0 or MT_ERR_INVALID for a non-finite
 * translation. No allocation. */
int lap_system_set_constraints(const lap_system_t *s, const float *t, double *x);

/* b (n_free×3, column-major: x column, then y, then z) += the eliminated
 * constraint terms Σ_{j ∈ C} w_ij x_j of every free row. No allocation. */
void lap_system_add_constraint_terms(const lap_system_t *s, const double *x, double *b);

/* Solves L_FF X = B for the three columns (b and sol may alias), then
 * writes the free rows back into x (n×3 interleaved) and returns the largest
 * displacement |x_new − x_old| of a free vertex in *max_step (may be NULL).
 * Returns 0 or a mapped CHOLMOD error. No allocation. */
int lap_system_solve(lap_system_t *s, double *b, double *x, double *max_step, mt_diag_t *d);

/* out (n×3 floats) from x: FREE vertices rounded from x, BOUNDARY vertices
 * the rest floats bit for bit, HANDLE vertices rest + t in float. A
 * non-finite free position is an internal error (MT_ERR_RANGE). */
int lap_system_write(const lap_system_t *s, const double *x, const float *t, float *out);

/* The bind's share of a solver's stats (assemble, analyze, factorize
 * seconds and the factor's nonzeros) into *out; the other fields are left. */
void lap_system_stats(const lap_system_t *s, mt_solver_stats_t *out);

#endif
