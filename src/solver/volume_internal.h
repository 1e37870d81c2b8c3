/* Internals of the volume correction shared by its files: the mesh and state layouts, the per-frame kernels and the λ step. */
#ifndef MT_SOLVER_VOLUME_INTERNAL_H
#define MT_SOLVER_VOLUME_INTERNAL_H

#include "mesh/dijkstra.h"
#include "solver/volume.h"

#include <stdbool.h>
#include <stdint.h>

/* The recipe and its exactness are described in volume.h. Files:
 * volume_mesh.c (V0 and the refusals), volume_bind.c (one ROI: faces,
 * weights, boxes, fits, the packed blocks), volume_kernels.c (the two
 * per-frame passes, portable and AVX2), volume.c (one ROI's frame: the
 * cubic's step and v''), volume_set.c (several ROIs), volume_cubic.c (the
 * root). */

struct volume_mesh {
    uint32_t welded_count, face_count;
    uint32_t *faces;     /* face_count×3 welded */
    uint32_t *vf_offset; /* welded_count+1 */
    uint32_t *vf;
    float *positions;    /* welded_count×3 */
    double origin[3];    /* centre of the bounding box: every triple product is taken about it */
    double diagonal;
    double rest_volume;  /* V0 */
};

#define VOLUME_LANES 8u /* one AVX register of floats */

struct volume_state {
    const volume_mesh_t *mesh;
    uint32_t n;
    uint32_t *welded;     /* n */
    uint8_t *moving;      /* n: FREE or HANDLE */

    /* Moving vertices, "active" order a = 0..moving_count-1. */
    uint32_t moving_count;
    uint32_t *active;     /* local id of active a */
    uint32_t *ring_off;   /* moving_count+1 into ring_idx / ring_p (bind only) */
    uint32_t *ring_idx;   /* neighbours' local ids (bind only) */
    float *ring_p;        /* 3 per entry: rest neighbour - rest ring centroid (bind only) */
    float *unit;          /* 12 per active: d/Σ|p|² (3), then -[d]×K⁺ (9, row-major) */
    uint32_t degenerate_rings;

    /* The same rings packed for the frame loop, VOLUME_LANES moving vertices
     * per block (ELLPACK: each block's rings padded to its longest with the
     * vertex itself and p = 0, which adds nothing), structure-of-arrays so
     * that a block is one SIMD pass with gathers. */
    uint32_t block_count;
    uint32_t *blk_off;    /* block_count+1: first slot of each block */
    int32_t *ell_idx;     /* slots × lanes: 3 × neighbour local id */
    float *ell_p;         /* slots × 3 × lanes: p */
    int32_t *blk_self;    /* block_count × lanes: 3 × the vertex's local id */
    float *blk_u;         /* block_count × 12 × lanes: unit */
    float *blk_w;         /* block_count × lanes: w (0 for padding lanes) */
    float *blk_f;         /* (block_count + 1) × 3 × lanes: the frame's field; the last
                           * block stays zero (the field of every non-moving vertex) */
    int32_t *fidx;        /* n: where f_i's x is in blk_f (y, z: + lanes, + 2 lanes) */
    bool use_avx2;

    /* Weights (n floats) and what computes them. */
    float *w;
    float *d;             /* n×3 rest displacements to the box surface (0 on boundary) */
    uint32_t boxes;
    uint32_t *nbr_offset; /* copy of the ROI's CSR (n+1 / nnz) */
    uint32_t *nbr;
    double *edge_len;     /* nnz */
    uint32_t *sources;    /* n: the handle vertices of the last weights */
    dijkstra_graph_t graph; /* the ROI's edges with edge_len */
    dijkstra_t dj;        /* reserved at bind: weights never allocate */
    uint32_t handle_vertices;
    double max_distance;
    bool field_zero;      /* every w_i u_i is zero */

    /* Faces around the moving vertices, local corners, ascending face id. */
    uint32_t face_count;
    uint32_t *faces;
    double patch_rest6;   /* 6 × their volume at bind (mesh positions) */
    double max_displacement;

    /* The faces for the frame loop: 6 × face_count int32, the corners'
     * position indices (3 × local id) of all first, second, third corners,
     * then their field indices (fidx) likewise. */
    int32_t *corner;
    float *work;          /* n×3 positions with other ROIs' vertices patched in (sets) */
};

/* ---- volume_kernels.c: the per-frame passes ------------------------------ */

/* Whether this CPU runs the AVX2+FMA kernels (read at bind). */
bool volume__cpu_has_avx2(void);
/* f_i = w_i L_i d_i for every moving vertex (eq. 3.32 as corrected by
 * DESIGN §4), into s->blk_f. Returns max |f_i|² (NaN when an input is not
 * finite). */
double volume__field_pass(volume_state_t *s, const float *pos);
/* The face sums of eq. 3.29 with the current field: out[0..3] = 6 × the
 * λ³, λ², λ, 1 coefficients over the state's faces. */
void volume__face_pass(const volume_state_t *s, const float *pos, double out[4]);

/* ---- volume.c: one ROI's step ------------------------------------------- */

/* One ROI's step: the cubic (c0..c2 from the face sums, the constant term
 * c3 = the volume to give back), its λ, and the volume change Δ = P(λ) - P(0)
 * that λ makes. */
typedef struct step {
    double coef[4];
    double lambda, delta, fmax;
    uint32_t status;
} step_t;

/* λ for a constant term c3 (the volume to give back) and the cubic's other
 * coefficients already in st->coef[0..2]; st->status says what happened. */
void volume__solve_step(const volume_state_t *s, double c3, double fmax2, step_t *st);
/* v'' = v' + λ f (see volume.c); `in` and `out` may be the same array. */
void volume__apply_field(const volume_state_t *s, const float *in, float *out, double lambda);
void volume__fill_report(volume_report_t *r, double v0, double before, const step_t *st);
bool volume__finite4(const double c[4]);

#endif
