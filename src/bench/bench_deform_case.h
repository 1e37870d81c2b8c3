/* bench deform's case: the geodesic ball, its handles and the drags, shared with tools/reach_frames.c. */
#ifndef MT_BENCH_BENCH_DEFORM_CASE_H
#define MT_BENCH_BENCH_DEFORM_CASE_H

#include "mesh/mesh.h"
#include "solver/roi.h"

#include <stdint.h>

#define DRAG_COUNT 3 /* pull, slide, pull_far */
/* Frames of each drag, from the previous drag's targets to its own, as a finger would. */
#define DRAG_STEPS 10

/* One ROI: roi.h's geodesic ball of about roi_target vertices around a
 * fixed vertex (its 1-ring outside fixed), and what the drags need. */
typedef struct bench_roi {
    roi_t roi;
    uint32_t centre;  /* welded id */
    double radius;    /* geodesic distance of the farthest ball vertex */
    double drag_unit; /* L: Euclidean radius of the ball, at most DRAG_UNIT_MAX × diagonal */
    double *dist;     /* welded_count: distance from the centre (ball vertices), INFINITY elsewhere */
} bench_roi_t;

/* The welded vertex nearest to the centroid of the vertices. */
uint32_t bench_central_vertex(const mesh_topology_t *t, const float *pos);
/* The ball of `target` vertices around welded vertex `centre` and its ring. Returns 0 or MT_ERR_*. */
int bench_roi_build(const mesh_topology_t *t, const float *pos, uint32_t centre, uint32_t target, double diagonal,
                    bench_roi_t *r);
/* Handles of ROI/100 vertices each: one at the centre, or `count` (<= 4) spread over the ball. */
int bench_roi_set_handles(bench_roi_t *r, uint32_t count);
void bench_roi_free(bench_roi_t *r);
/* The drags' targets per handle (pull, slide, pull_far). */
void bench_drag_set(const bench_roi_t *r, float drags[DRAG_COUNT][4][3]);
/* Targets of frame f: every handle on its own small loop of 0.2 L (R = drag_unit). */
void bench_frame_targets(uint32_t f, uint32_t handles, double R, float *t);

#endif
