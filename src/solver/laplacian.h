/* The "laplacian" solver: Laplacian surface editing, implicit similarities (Sorkine 2004). */
#ifndef MT_SOLVER_LAPLACIAN_H
#define MT_SOLVER_LAPLACIAN_H

#include "core/error.h"
#include "solver/solver_abi.h"

#include <stddef.h>
#include <stdint.h>

/* The thesis-faithful solver of DESIGN §3.2-3.3 (thesis §3.3.1, eqs 3.15-3.26,
 * with DESIGN's corrections: T_i has a translation, so 7 parameters).
 *
 * bind: hard constraints are eliminated (the unknowns are the FREE vertices,
 * 3 coordinates each, one 3n×3n SPD factor), or with opt->soft_handles the
 * handle vertices stay unknowns and get weighted rows. A ROI bound with no
 * handle (handle_count = 0) is "prebound": its factor has only the boundary
 * fixed, and set_handles adds handles later without refactoring (Schur
 * complement, see laplacian.c) when that is cheaper than a factorization,
 * which it is for handles of a few vertices. Every bind/set_handles
 * precomputes the response columns, so solve() is v = rest + Σ_h G_h t_h and
 * never allocates. Soft handles: the handle vertices end near, not on, their
 * targets (the vtable's "handle vertices at rest + t" holds for hard ones).
 *
 * Threads: a state is used by one thread at a time; distinct states are
 * independent (each owns its CHOLMOD context). solver_laplacian() is
 * thread-safe (a constant table). */
const mt_solver_vtable_t *solver_laplacian(void);

/* --- Entry points beyond the vtable (tests, benchmarks, other solvers) --- */

/* Where a state stands after bind / set_handles. */
typedef struct laplacian_info {
    uint32_t unknowns;        /* vertices in the factor (FREE, or FREE+HANDLE when prebound/soft) */
    uint32_t handle_vertices; /* vertices currently constrained by a handle */
    uint32_t degenerate_rings; /* 1-rings whose similarity fit was regularised (see below) */
    uint32_t first_degenerate; /* local id of the first such vertex, UINT32_MAX if none */
    int prebound;              /* 1: handles are Schur-complement constraints on a factor with
                                * only the boundary fixed; 0: handles eliminated from the factor */
    int refactored;            /* 1 when the last set_handles had to factor again (the ROI's
                                * boundary alone does not pin it, or soft/hard mode needed it) */
    char note[256];            /* one line of warning ("" if none), e.g. regularised rings */
    /* The factor, for benchmarks: */
    double factor_flops;         /* flop count of its numeric factorization */
    double factor_rcond;         /* CHOLMOD's pivot-ratio estimate */
    int factor_supernodal;       /* 1 supernodal, 0 simplicial */
    const char *factor_ordering; /* "amd", "metis", ... ("none" without a factor) */
} laplacian_info_t;
void laplacian_get_info(const void *state, laplacian_info_t *out);

/* Solves in double precision, by the precomputed response
 * (LAPLACIAN_PATH_RESPONSE, what the vtable's solve does) or by a fresh
 * back substitution with the factor (LAPLACIAN_PATH_BACKSUB: right-hand side
 * from the constraints, then one solve; two solves and a small dense solve
 * when prebound). `t` is handle_count×3, `out` n×3. Neither path allocates
 * after the first back substitution. Returns 0, MT_ERR_INVALID or a
 * mapped solver error (message in d, may be NULL). */
enum { LAPLACIAN_PATH_RESPONSE = 0, LAPLACIAN_PATH_BACKSUB = 1 };
int laplacian_solve_d(void *state, const double *t, double *out, int path, mt_diag_t *d);

/* Back substitution for explicit constraint positions: `targets` (n×3)
 * gives the position of every BOUNDARY vertex and every handle vertex (other
 * entries are ignored), so unlike the vtable's solve it can move the
 * boundary too (tests of rigid motions; solvers built on this one). Hard
 * handles come back exactly on their targets. Returns 0, MT_ERR_INVALID
 * (NULL, non-finite target) or a mapped solver error. */
int laplacian_solve_targets_d(void *state, const double *targets, double *out, mt_diag_t *d);

/* Benchmark knob: CHOLMOD ordering and factorization kind (sparse.h's
 * SPARSE_ORDER_* / SPARSE_KIND_*) for states bound after the call; both 0
 * restore the solver's default. Process-wide: call it before any bind runs
 * on another thread (not thread-safe). Returns 0 or MT_ERR_INVALID. */
int laplacian_set_sparse_options(uint32_t ordering, uint32_t kind);

/* The per-vertex similarity fit of thesis eqs 3.16-3.21 with DESIGN's
 * translation: for ring points p_0..p_{m-1} (m×3 rest positions, p_0 the
 * vertex itself), writes the 4×3m row-major matrix Q = first four rows of
 * (A_iᵀA_i)⁻¹A_iᵀ, where A_i stacks [P(p_k) | I3] (eq 3.18), so that the
 * scale/rotation (s, h1, h2, h3) fitted to new positions b is Q b. Exposed
 * so tests can compare it with the dense 7×7 normal equations.
 * A ring whose points are collinear (rotation about their line is not
 * determined) gets the minimum-norm rotation (pseudo-inverse); a ring
 * collapsed to a point gets Q = 0. Returns 0, 1 when regularised, or
 * MT_ERR_INVALID (m < 1, NULL, non-finite input). */
int laplacian_ring_fit(const double *pts, uint32_t m, double *q);

#endif
