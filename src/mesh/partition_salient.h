/* Salient parts beyond the thesis: concavity-aware patches, minima-rule merging, an automatic k and graph-cut borders. */
#ifndef MT_MESH_PARTITION_SALIENT_H
#define MT_MESH_PARTITION_SALIENT_H

#include "mesh/curvature.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"

#include <stdint.h>

/* docs/segmentation.md describes the method, its parameters and its costs. In
 * short (per connected component, all on the welded vertex graph):
 *
 *  1. features: per edge its length, the length of its dual edge, and its bend,
 *     the signed angle between the vertex normals across it (negative = concave);
 *  2. patches: farthest-point seeds and their Voronoi cells in a metric where
 *     crossing a concave crease is expensive (Katz & Tal 2003), so cells end at
 *     creases;
 *  3. hierarchy: greedy merging of adjacent patches, cheapest first, with a cost
 *     that is the concavity of their border (the minima rule, Hoffman & Richards
 *     1984) scaled down for small parts (part salience, Hoffman & Singh 1997);
 *  4. levels: k parts = the hierarchy with k regions; auto = the level where
 *     the next merge would cross a salient border;
 *  5. refinement: every border between two parts is moved to the minimum cut of
 *     a band around it, with capacities that make concave edges cheap.
 *
 * Start from partition_salient_defaults() and change fields (a weight of 0
 * switches its cue off). */
typedef struct salient_params {
    double normal_scale;       /* normals are smoothed over this × sqrt(area) before bends */
    double convex_weight;      /* how much a convex bend counts against a border's concavity */
    double sdf_weight;         /* merge cost per unit of |log thickness ratio| between regions */
    double sdf_local_weight;   /* the same for the thickness just either side of the border */
    double sdf_gate;           /* regional contrast × local / (local + this): 0 = off */
    double sdf_thicker;        /* share of the contrast that counts when the smaller region is the thicker */
    double sdf_band;           /* "just either side": this × sqrt(area of the component) */
    double concave_weight, neck_weight, size_weight, bias;
    double small_area;         /* parts below this fraction of their component's area merge cheaply */
    double size_exponent;      /* how fast the merge cost falls for small parts */
    double auto_threshold;     /* auto stops before the first merge at or above this cost */
    double refine_band;        /* band half-width, × sqrt(area of the smaller part) */
    double refine_concavity;   /* capacity of an edge: dual length / (1 + this × concave bend) */
    uint32_t refine_passes;    /* refinement sweeps over all borders */
    double refine_cap;         /* the band half-width is at most this × sqrt(area of the mesh) */
    uint32_t bands;            /* intervals of the normalised geodesic sum for the Reeb chains */
    uint32_t refine_levels;    /* 1: refine again at every level (development) */
} salient_params_t;

/* The defaults, tuned on general grounds and checked on the development set
 * (docs/segmentation.md). */
salient_params_t partition_salient_defaults(void);

/* Optional hooks of one call (zero-initialise). */
typedef struct salient_run {
    /* Called from the calling thread between stages with the fraction done
     * (0..1, non-decreasing) and the stage about to run. */
    void (*progress)(void *user, const char *stage, double fraction);
    void *user;
    /* When *cancel becomes non-zero the call stops at the next stage and
     * returns MT_ERR_CANCELED. */
    const volatile int *cancel;
} salient_run_t;

/* Stage timings and counts of one call. */
typedef struct salient_info {
    uint32_t patch_count;
    uint32_t auto_parts;      /* parts of the automatic level */
    double seconds_features, seconds_patches, seconds_hierarchy, seconds_refine;
} salient_info_t;

/* Partitions the mesh (topology t, input positions `positions` as in
 * geodesic.h, curvature `curv` of the same positions) for every
 * k = PARTITION_K_MIN..PARTITION_K_MAX into out[k - PARTITION_K_MIN] (k parts,
 * or the component count when that is larger, or fewer when the mesh has
 * fewer patches) and for the automatic k into *auto_out (its .k is
 * PARTITION_K_AUTO; part_count says how many parts it chose). params may be
 * NULL (the defaults). Results use the layout of
 * partition_result_t: parts numbered in the order of their lowest vertex,
 * node_count = patches, rule_merges = {merges, refined vertices, 0}.
 *
 * Returns 0, MT_ERR_INVALID (NULL argument, a topology without its arrays, a
 * curvature of another size, a non-finite position) or MT_ERR_NOMEM; on
 * failure out[] and *auto_out are zeroed. Deterministic; thread-safe. */
int partition_salient(const mesh_topology_t *t, const float *positions, const curvature_t *curv,
                      const double *g, const salient_params_t *params, const salient_run_t *run,
                      partition_result_t out[PARTITION_K_COUNT], partition_result_t *auto_out, salient_info_t *info);

#endif
