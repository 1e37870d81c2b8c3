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
 *  1. features: per edge its length, the length of its dual edge, and its bend
 *     at a smoothing scale (negative = concave), from outward normals;
 *  2. regions: the Reeb chains of the geodesic sum (its level sets cut limbs
 *     across; a limb is one chain from its tip to its junction), their borders
 *     moved to graph cuts that prefer concave edges (Katz & Tal 2003);
 *  3. thickness: the shape diameter (Shapira et al. 2008) sampled over the mesh;
 *  4. hierarchy: greedy merging of adjacent regions, the least salient border
 *     first, salience from concavity (the minima rule, Hoffman & Richards 1984),
 *     a thickness change at the border, a narrow border and the part's size
 *     (Hoffman & Singh 1997);
 *  5. levels: k parts = the hierarchy with k regions; auto = stop before the
 *     first merge across a salient border (salience ≥ 0); every level's borders
 *     are cut again.
 *
 * Start from partition_salient_defaults() and change fields (a weight of 0
 * switches its cue off). */
typedef struct salient_params {
    double normal_scale;     /* normals are smoothed over this × sqrt(area) before bends */
    double concave_weight;   /* salience per unit of mean concave curvature along a border */
    double convex_weight;    /* ... taken off per unit of mean convex curvature */
    double sdf_weight;       /* salience per unit of log thickness ratio, bigger minus smaller region */
    double sdf_thicker;      /* share of it that counts when the smaller region is the thicker */
    double sdf_gate;         /* the ratio counts × local / (local + this), local = the ratio just
                              * either side of the border (a taper is no border); 0: off */
    double sdf_band;         /* "just either side": within this × sqrt(area of the component) */
    double neck_weight;      /* salience taken off per unit of log(border length / sqrt(part area)) */
    double wide_weight;      /* ... and more for a big part on a wide border: × max(neck, 0) × share / 0.2 */
    double size_weight;      /* salience per unit of log(part area / component area) */
    double bias;             /* added to every salience: moves the automatic level */
    double small_area;       /* parts below this share of their component always merge */
    double refine_band;      /* cut band half-width, × sqrt(area of the smaller part) */
    double refine_concavity; /* capacity of an edge: dual length / (1 + this × concavity / mean) */
    double border_convex;    /* share of a convex bend that counts as concavity in the cut of a part's
                              * border (levels); the Reeb chains' cuts use Katz & Tal's 0.2 */
    uint32_t refine_passes;  /* cut sweeps over all borders */
    uint32_t bands;          /* intervals of the normalised geodesic sum for the Reeb chains */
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
