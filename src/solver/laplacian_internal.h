/* Internals of the laplacian solver shared by its two files (state, assembly). */
#ifndef MT_SOLVER_LAPLACIAN_INTERNAL_H
#define MT_SOLVER_LAPLACIAN_INTERNAL_H

#include "core/error.h"
#include "solver/solver_abi.h"
#include "solver/sparse.h"

#include <stddef.h>
#include <stdint.h>

/* The math and the modes are described at the top of laplacian.c. */

#define NONE UINT32_MAX
/* Largest ROI: 3n unknowns and CSR offsets must fit CHOLMOD's int indices. */
#define LAP_MAX_VERTICES (1u << 24)
/* The Schur path keeps a (3m)² dense matrix; beyond this set_handles refactors. */
#define LAP_MAX_SCHUR_VERTICES 1024u
/* Right-hand sides per solve when computing S = C K⁻¹ Cᵀ (memory: 3 n_U × chunk). */
#define LAP_SCHUR_CHUNK 48u
/* Pseudo-inverse cut-off of a ring's inertia tensor, relative to its trace. */
#define LAP_RING_EIG_REL 1e-10
/* Pinning check: constrained points are "collinear" below this relative eigenvalue. */
#define LAP_PIN_EIG_REL 1e-10
/* A factor whose pivot ratio (CHOLMOD's rcond) is below this is refused as singular. */
#define LAP_RCOND_MIN 1e-15

typedef struct lap_state {
    uint32_t n;
    mt_solver_options_t opt;
    double w2;           /* soft handles: weight², 0 for hard constraints */
    float *rest_f;       /* n×3 rest positions as given (output for fixed vertices) */
    double *rest;        /* n×3 */
    uint8_t *boundary;   /* n: 1 for BOUNDARY vertices (fixed for the state's life) */
    uint32_t *handle_of; /* n: current handle per vertex, NONE if not a handle */
    uint32_t handle_count;

    /* N = Σ RᵢᵀRᵢ in block CSR over the rows of non-boundary vertices
     * (boundary rows are empty), 3×3 blocks stored row-major. */
    uint32_t *np, *nj;
    double *nv;

    sparse_ctx_t *ctx;
    sparse_factor_t *factor;
    int prebound; /* factor = N_PP; handles are Schur constraints */
    /* A prebound factor kept aside while a direct factor serves a handle set
     * too large for the Schur path (set_handles), so the next small grab is
     * Schur-only again; NULL otherwise. */
    sparse_factor_t *pre_factor;
    uint32_t *unk;        /* n: unknown index, NONE when eliminated */
    uint32_t *unk_vertex; /* n_unk */
    uint32_t n_unk;

    /* Handle vertices (m), in vertex order; their handle is handle_of[hv[q]]. */
    uint32_t m;
    uint32_t *hv;
    double *mchol; /* prebound: (3m)² column-major Cholesky factor of M */

    /* Response: vertices that move (unknowns that are not hard handles) and
     * their rows of G: mv_count × 3 rows × 3·handle_count columns, row-major. */
    uint32_t mv_count;
    uint32_t *mv_vertex;
    uint32_t *mv_unk;
    double *G;
    double *tvec; /* 3·handle_count */

    /* Back substitution scratch (allocated at bind, reused). */
    double *bs_a, *bs_b; /* 3 n_unk each */
    double *bs_z;        /* 3m */

    uint32_t degenerate_rings, first_degenerate, cotan_fallbacks;
    int refactored;
    mt_solver_stats_t stats;
    char note[256];
} lap_state_t;

/* laplacian_assemble.c: checks of the ROI and options, the energy rows R_i
 * (thesis eqs 3.16-3.24 with DESIGN's translation), the normal matrix
 * N = Σ R_iᵀR_i in block CSR (rows sorted), and the pinning check. Each
 * returns 0 or a negative MT_ERR_* with a message in d. */
int laplacian__validate_roi(const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                            mt_diag_t *d);
/* rows: 9 × (nbr_offset[n] + n) doubles, the 3×3 blocks of every non-boundary ring. */
int laplacian__build_rows(lap_state_t *st, const mt_solver_roi_t *roi, double *rows, mt_diag_t *d);
int laplacian__build_normal(lap_state_t *st, const mt_solver_roi_t *roi, const double *rows,
                            mt_diag_t *d);
/* pinned[v]: constrained (boundary, or a handle the mode pins). */
int laplacian__check_pinned(const lap_state_t *st, const uint8_t *pinned, mt_diag_t *d);

#endif
