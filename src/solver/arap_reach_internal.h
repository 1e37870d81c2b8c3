/* Internals of the arap-reach solver shared by its two files (state; clusters and sparse maps). */
#ifndef MT_SOLVER_ARAP_REACH_INTERNAL_H
#define MT_SOLVER_ARAP_REACH_INTERNAL_H

#include "core/error.h"
#include "solver/arap_reach.h"
#include "solver/cotan.h"

#include <stdint.h>

#define REACH_NONE UINT32_MAX

/* The per-iteration kernels are built twice, for AVX2 and for baseline
 * x86-64, and the loader picks one by the CPU (GCC's target_clones): the
 * build stays portable to any x86-64 (a kiosk's) and needs no -march. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define REACH_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define REACH_CLONES
#endif

/* The per-iteration data, all built at bind from the rest shape (see
 * arap_reach_build.c). Vectors over the unknowns are column-major n_u×3
 * (x column, then y, then z), the layout of the CHOLMOD solve. */
typedef struct reach_maps {
    uint32_t m;           /* clusters */
    uint32_t *cluster_of; /* n: cluster of each ROI vertex (boundary ones too) */
    /* Covariance of cluster c, Σ_{i∈c} Σ_j w_ij (x_i − x_j)(p_i − p_j)ᵀ, is
     * linear in x: M_c = cov0_c + Σ_e x_{row e} q_eᵀ over its CSR entries. */
    uint32_t *cov_off;    /* m+1 */
    uint32_t *cov_row;    /* unknown row of each entry */
    double *cov_q;        /* 3 per entry */
    double *cov0;         /* 9 per cluster: the fixed (boundary) vertices' part, column-major */
    double *tie;          /* per cluster: τ_c, the tie-break weight (arap.c's ARAP_TIE_BREAK) */
    /* The constant parts of the energy (reach_energy): Σ_i Σ_j w_ij |p_i − p_j|²
     * and the undirected sum over edges between two fixed vertices. */
    double rest_energy, fixed_energy;
    /* Right-hand side of unknown row r: b_r = b0_r + Σ_e R_{cl e} u_e. */
    uint32_t *rhs_off;    /* n_u+1 */
    uint32_t *rhs_cl;     /* cluster of each entry */
    double *rhs_u;        /* 3 per entry */
    double *b0;           /* n_u×3 column-major: the eliminated boundary terms Σ_{j∈B} w_ij p_j */
    double *area;         /* n: barycentric area of each vertex (a third of its triangles) */
    double *ring_dist;    /* n: geodesic distance to the nearest BOUNDARY vertex through ROI edges */
    double edge_mean;     /* mean rest edge length */
    /* The fixed ring as loops (edge-connected sets of BOUNDARY vertices), the
     * joints a part swings about; the reach limit uses a ring of one loop. */
    uint32_t loops;
    double loop_centre[3]; /* centroid of the first loop's rest vertices */
} reach_maps_t;

/* Builds the clusters (greedy breadth-first tiles of `cluster_size`
 * vertices, then one geodesic Voronoi pass from their centres) and the maps
 * over the bound Laplacian `s` (its FREE vertices are the unknowns).
 * Returns 0 or MT_ERR_NOMEM (d filled). */
int reach_maps_build(reach_maps_t *mp, const lap_system_t *s, const mt_solver_roi_t *roi,
                     uint32_t cluster_size, mt_diag_t *d);
void reach_maps_free(reach_maps_t *mp);

/* Multi-source Dijkstra (mesh/dijkstra.h) over the ROI's edges: dist (n)
 * from the nearest vertex with src[i] != 0 (INFINITY where unreachable),
 * and when `owner` is given, owner[i] = owner_seed[that source] (owner_seed
 * NULL: the source's own id). `len` (may be NULL: from the positions) holds
 * each CSR entry's length as mesh/dijkstra.h computes it from rest_f.
 * Allocates (bind time only). Returns 0 or MT_ERR_NOMEM. */
int reach_dijkstra(const lap_system_t *s, const double *len, const uint8_t *src, const uint32_t *owner_seed,
                   double *dist, uint32_t *owner);

/* Anderson acceleration (Peng et al. 2018) of the fixed-point map
 * x → G(x) = global(local(x)): the last `m` differences of G and of the
 * residual f = G(x) − x, n_u×3 each, in a ring. */
#define REACH_AA_DEPTH 5u
typedef struct reach_aa {
    uint32_t len;        /* columns of dF / dG in use (<= REACH_AA_DEPTH) */
    uint32_t head;       /* next column to overwrite */
    int have_prev;       /* f_prev and g_prev hold the last iterate */
    int extrapolated;    /* the current x came from an AA step (not yet accepted) */
    double energy_prev;  /* E at the last accepted iterate */
    double *dF, *dG;     /* REACH_AA_DEPTH columns of 3 n_u */
    double *f_prev, *g_prev;
    double gram[REACH_AA_DEPTH * REACH_AA_DEPTH]; /* dFᵀdF */
} reach_aa_t;

/* The volume term (arap_reach_volume.c). */
typedef struct reach_volume {
    int active;          /* the moving region is closed against the ring and the term is on */
    uint32_t face_count; /* ROI faces with a moving corner */
    uint32_t fixed;      /* ring vertices on those faces */
    uint32_t *slot;      /* face_count×3: each corner's row of pos/dir: its unknown row, or nu + its fixed index */
    double *pos;         /* (nu + fixed)×3 interleaved: positions about centre; the fixed tail set at bind */
    double *dir;         /* (nu + fixed)×3 interleaved: the direction u; the fixed tail zero */
    double *grad;        /* nu×3 interleaved: ∇V at pos, the solve's input (transposed into u) */
    double centre[3];    /* origin of the triple products */
    double rest;         /* V0 of those faces about centre */
    double part;         /* the part's volume (the patch closed at its ring), the band's default scale */
    double scale;        /* the band's scale in use: part, or the host's (arap_reach_set_volume_scale) */
    double *u;           /* n_u×3: the direction A⁻¹∇V(y) when it was not solved with the step */
    double lambda;       /* last projection's λ */
    int hot;             /* the last global step left the band: the next one solves for its direction too */
    uint32_t skipped;    /* projections skipped or shortened (no admissible root), since bind */
} reach_volume_t;

typedef struct reach_state {
    lap_system_t sys; /* L over the unknowns: every non-BOUNDARY vertex is FREE in it */
    reach_maps_t mp;
    arap_reach_params_t par; /* resolved */
    uint32_t n, nu;
    double *x;    /* n_u×3: current positions of the unknowns */
    double *xi;   /* n×3 interleaved (x, y, z per row): x for the local step's gathers, then the
                   * ring's rest positions (rows n_u.., set at bind) */
    double *b;    /* n_u×3: right-hand side, then G(x) */
    double *rot;  /* 9 per cluster: R_c, column-major */
    double *quat; /* 4 per cluster: the same rotation as a unit quaternion (w, x, y, z) */
    double rest_energy; /* Σ_i Σ_j w_ij |p_i − p_j|², the constant of the energy */
    double fixed_energy; /* Σ over ring-ring edges of w |p_i − p_j|²: they never move */
    reach_aa_t aa;
    reach_volume_t vol;

    /* Handles (set_handles): centroid weights as CSR over unknown rows. */
    uint32_t h;
    uint32_t *handle_of; /* n: current handle of each vertex, REACH_NONE if none */
    uint32_t *hoff;      /* h+1 */
    uint32_t *hrow;      /* unknown row of each handle vertex */
    double *hw;          /* its weight (area share; Σ = 1 per handle) */
    double *hrest;       /* 3h: rest centroids */
    double *htarget;     /* 3h: targets of the current solve */
    double *hpos;        /* 3h: centroids of x */
    /* The columns of C, the handle term's linear functionals (Woodbury's
     * rank): the h centroids first (column g is handle g's c_h), then each
     * handle's orientation modes (set_handles: up to two per handle, the
     * disc's principal in-plane directions, Müller et al. 2005's moment
     * matrix A_pq = Σ a_i x_i q_iᵀ projected on them), over the handle's
     * disc. Column j is crow/cw[coff[j] .. coff[j+1]). */
    uint32_t nc;
    uint32_t *col_handle; /* nc: the handle whose pull (ω) the column shares */
    uint32_t *coff;       /* nc+1 */
    uint32_t *crow;       /* unknown row of each entry */
    double *cw;           /* its weight */
    double *otarget;      /* 3nc: rest values of the orientation columns (rows < 3h unused) */
    double *cval;         /* 3nc: the columns' values at x (handle_weights) */
    double *W;           /* n_u×nc: L⁻¹ C */
    double *S;           /* nc×nc: Cᵀ L⁻¹ C */
    double *M;           /* nc×nc: S + Ω⁻¹, factored in place per iteration */
    double *force, *r0, *reach, *invw; /* h each */
    double *radius;      /* h: how far each handle's centroid may go from the loop's centre (one loop) */
    double swing_rmax;   /* the farthest ROI vertex from the loop's centre (one loop; the swing limit) */
    double *hfinger;     /* 3h: the targets asked for (rest centroid + t), before the reach limit */
    double *hd;          /* 3nc: G − Cᵀy, then M⁻¹ (G − Cᵀy) */

    /* Strain limit of the pull (arap_reach_solve.c): every handle's force is
     * scaled by pull_scale, lowered while some edge is stretched by more
     * than par.max_strain (log l'/l), raised back below it. */
    uint32_t edges;      /* undirected edges with an unknown end (the energy and strain pass) */
    uint32_t *edge_end;  /* 2 per edge: its ends as rows of xi */
    double *edge_w;      /* its cotangent weight */
    double *edge_il;     /* 1/|p_i − p_j|², 0 for edges too short to judge */
    double pull_scale;
    double strain;       /* max log(l'/l) over the judged edges at the last local step */
    uint32_t pull_limited; /* iterations that lowered the pull (info) */
    uint32_t strain_clock; /* iterations since the controller last acted */

    uint32_t iterations;
    double tolerance;
    uint32_t polar_fallbacks; /* local steps that needed the exact polar decomposition (info) */
    uint32_t aa_rejected;     /* AA steps undone by the energy safeguard (info) */
    mt_solver_stats_t stats;
    arap_reach_info_t info;
} reach_state_t;

/* arap_reach_solve.c: one local/global iteration with Anderson acceleration
 * (the positions to show, G of the last iterate, are left in st->b), the
 * energy, and the workspace of the acceleration. */
int reach_iterate(reach_state_t *st, int first, double *step, double *t_local, double *t_global, mt_diag_t *d);
double reach_energy(reach_state_t *st);
void reach_aa_reset(reach_state_t *st);
int reach_aa_alloc(reach_state_t *st);
void reach_aa_free(reach_state_t *st);
/* u ← u − W M⁻¹ Cᵀ u with the M factored by the last global step: a
 * direction through L⁻¹ made one through A⁻¹. */
void reach_woodbury_direction(reach_state_t *st, double *u);
/* arap_reach_volume.c */
int reach_volume_bind(reach_state_t *st, const mt_solver_roi_t *roi, mt_diag_t *d);
void reach_volume_free(reach_state_t *st);
/* While the projection is active (vol.hot), ∇V(x) at the current x into
 * g (n_u×3 column-major) for the global step's solve; returns 1 then, else 0. */
int reach_volume_prepare(reach_state_t *st, double *g);
/* Projects the global step y back into the band. Lx: L⁻¹∇V(x) from the same
 * solve (reach_volume_prepare returned 1; it is overwritten), or NULL: the
 * direction is then L⁻¹∇V(y), one more solve. */
int reach_volume_project(reach_state_t *st, double *y, double *Lx);
/* V of the ROI faces at positions v (n_u×3 column-major); leaves v about the centre in vol.pos. */
double reach_volume_of(reach_state_t *st, const double *v);
/* c_hᵀ v for every handle (v: n_u×3 column-major) into out (3h). */
void reach_centroids(const reach_state_t *st, const double *v, double *out);
/* Every column of C applied to v into out (3nc): the centroids, then the orientation modes. */
void reach_columns(const reach_state_t *st, const double *v, double *out);
/* q ← the rotation of the column-major matrix r (Shepperd's method). */
void reach_quat_from_matrix(const double r[9], double q[4]);
void reach_matrix_from_quat(const double q[4], double r[9]);

#endif
