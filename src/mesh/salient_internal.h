/* Internals shared by the salient partition's files (features, hierarchy, refinement, edits); not a public API. */
#ifndef MT_MESH_SALIENT_INTERNAL_H
#define MT_MESH_SALIENT_INTERNAL_H

#include "mesh/curvature.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"
#include "mesh/partition_salient.h"

#include <stdint.h>

/* Per welded vertex and per vv arc (CSR entry; both directions of an edge
 * carry the same values). The topology's arrays are borrowed. */
typedef struct sal_features {
    uint32_t n;
    const uint32_t *off, *adj; /* t->vv_offset, t->vv */
    const uint32_t *component; /* t->component */
    double *pos;    /* n×3 */
    double *normal; /* n×3, smoothed unit normals */
    double *area;   /* n: barycentric vertex area */
    double *len;    /* arcs: edge length */
    double *dual;   /* arcs: dual edge length (centroid–midpoint, summed over the edge's triangles) */
    double *bend;   /* arcs: signed normal turn across the edge (radians), < 0 concave */
    double *kappa;  /* arcs: bend / len × scale, the directional curvature at the smoothing
                     * scale made dimensionless: ≈ the crease angle for a crease, scale / radius
                     * for a smooth bend; the same on a coarse or a fine mesh of one shape */
    double total_area, mean_len, scale;
} sal_features_t;

int sal_features_build(const mesh_topology_t *t, const float *positions, const curvature_t *curv,
                       double normal_scale, sal_features_t *f);
void sal_features_free(sal_features_t *f);
/* CSR slot of edge a→b, MESH_NONE when they are not neighbours. */
uint32_t sal_arc(const sal_features_t *f, uint32_t a, uint32_t b);

/* Reeb-graph chains of the normalised geodesic sum over `bands` intervals. */
int sal_chains(const mesh_topology_t *t, const double *g_norm, uint32_t bands, uint32_t *patch_of, uint32_t *count);

/* Log shape diameter of about SDF_SAMPLES vertices spread over the mesh (n
 * entries; NAN at the others and where no thickness is known, e.g. an open sheet). */
int sal_vertex_sdf(const sal_features_t *f, const mesh_topology_t *t, double *log_sdf);

/* The greedy merge sequence: merge m joins region gone[m] into keep[m] at cost[m]. */
typedef struct sal_hierarchy {
    uint32_t count;
    uint32_t *keep, *gone;
    double *cost;
} sal_hierarchy_t;
int sal_hierarchy(const sal_features_t *f, const salient_params_t *p, const uint32_t *patch_of, uint32_t count,
                  const double *vsdf, sal_hierarchy_t *hy);
void sal_hierarchy_free(sal_hierarchy_t *hy);

/* Graph-cut refinement of every border of `label`, with a convex bend counting
 * `convex_share` of a concave one in the capacities (SAL_CONVEX_SHARE for the
 * Reeb chains, params->border_convex for part borders) (any ids < n, MESH_NONE for
 * no part), then one connected piece per label (stray pieces join the
 * neighbour they share the longest border with). *changed: vertices whose
 * label moved. */
int sal_refine(const sal_features_t *f, const salient_params_t *p, double convex_share, uint32_t *label,
               uint32_t *changed);

/* Moves the border between labels a and b to the minimum cut of the band of
 * geodesic half-width h around it (no connectivity fix). */
int sal_refine_border(const sal_features_t *f, const salient_params_t *p, uint32_t *label, uint32_t a, uint32_t b,
                      double h, uint32_t *changed);

/* A convex bend counts this much of a concave one in cut capacities (Katz &
 * Tal 2003's η). */
#define SAL_CONVEX_SHARE 0.2
/* Mean of the angular term (concave bend, or SAL_CONVEX_SHARE × convex bend)
 * over all edges: Katz & Tal normalise capacities by it. */
double sal_mean_angle(const sal_features_t *f);
double sal_mean_angle_share(const sal_features_t *f, double convex_share);

/* Cut capacity of arc e: dual length / (1 + refine_concavity · ang / avg_ang),
 * so a short and concave cut is cheap. */
double sal_cut_capacity(const sal_features_t *f, const salient_params_t *p, uint32_t e, double avg_ang);
/* The same with a convex bend counting `convex_share` of a concave one. */
double sal_cut_capacity_share(const sal_features_t *f, const salient_params_t *p, uint32_t e, double avg_ang,
                              double convex_share);

/* One connected piece per label, in place (see sal_refine). */
int sal_connect(const sal_features_t *f, uint32_t *label);

int sal_result_from_labels(const sal_features_t *f, const curvature_t *curv, const uint32_t *label, uint32_t k,
                           partition_result_t *out);
int sal_cmp_pair(const void *x, const void *y);

#endif
