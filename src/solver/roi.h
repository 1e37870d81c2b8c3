/* Regions of interest for Laplacian editing: handles + salient parts -> ROIs with their fixed ring (thesis Algorithm 3.1, DESIGN §3.1). */
#ifndef MT_SOLVER_ROI_H
#define MT_SOLVER_ROI_H

#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"
#include "solver/solver_abi.h"

#include <stdbool.h>
#include <stdint.h>

/*
 * Thesis Algorithm 3.1 computes, for one handle vertex, ROI = the part (node)
 * containing it and boundary = the first-order neighbours of the ROI that lie
 * outside that part. roi_set_build generalises it to several handles
 * (DESIGN §3.1):
 *
 *  - A handle is its hit vertex plus every vertex within a geodesic radius of
 *    it (shortest paths through mesh edges, a bounded Dijkstra); a radius that
 *    covers the hit vertex's whole component is cut to half the largest
 *    distance, so that something is left to deform. A disc always holds an
 *    orientation: a frame needs three points that are not on one line, so
 *    when the radius catches fewer (one vertex on a coarse mesh, or a row of
 *    them: no vertex of the disc is ROI_DISC_MIN_HEIGHT × the disc's length
 *    off the line from the hit vertex to its farthest vertex), the disc also
 *    takes the other corners of the hit vertex's largest face inside its
 *    part, a triangle the pull holds whole (docs/deformation.md, "The
 *    handle's disc"). Not for ROI_HANDLE_VERTEX_ONLY, a radius halved on a
 *    small component, a face that would leave the part no vertex beside
 *    the disc, a part that touches no other (a whole component, which the
 *    fallback ball bounds) or a handle without a partition. A vertex
 *    within the radius of two handles goes to the nearer one (ties: the lower
 *    handle index); a hit vertex always belongs to its own handle.
 *  - Handles whose parts are equal or touch (adjacent in the part adjacency:
 *    a mesh edge joins them) form one ROI; parts that do not touch give
 *    separate ROIs, which the caller may solve independently (in parallel).
 *    Handles on different components therefore always give separate ROIs.
 *  - ROI vertices = the union of those parts plus every handle vertex of the
 *    ROI's handles: a handle whose radius spills into a neighbouring part
 *    drags those vertices too, so the ROI is extended to include them (and
 *    the ring is taken around the extended set).
 *  - Boundary = the 1-ring of the ROI vertices minus the ROI vertices; fixed.
 *  - Two ROIs that would overlap or touch after these extensions (one's
 *    vertices in the other's vertices or ring) are merged into one, so that
 *    separate ROIs never fight over a vertex.
 *
 * Ill-posed cases (DESIGN §3.1, issue 4):
 *  - No boundary (a part that is a whole component, or the whole mesh): the
 *    ROI is cut down to a geodesic ball around its handle vertices of radius
 *    `fallback_radius`; if that ball still covers the whole component, to the
 *    ball of half the largest distance reached, so that a ring always exists.
 *  - No partition (parts == NULL), or a handle whose vertex is in no part: the
 *    ROI of that handle is the fallback ball around it.
 *  - A handle with no FREE vertex in the 1-ring of its vertices (e.g. its
 *    radius swallows a tiny part): the ROI is grown by its boundary ring, at
 *    most ROI_MAX_GROW_RINGS times; if that does not help (the handle is
 *    walled in by other handles, or all vertices are handle) roi_set_build
 *    fails with MT_ERR_EMPTY and a message naming the handle.
 *
 * Everything works on WELDED vertex ids (mesh_topology_t), so duplicated
 * positions (seams, UV splits) belong to the same sets and move together;
 * roi_set_apply maps the results back to the input vertex order.
 * Degenerate faces (a repeated welded vertex) add no edges and are left out
 * of an ROI's faces. Unreferenced vertices are never in an ROI.
 *
 * The result is deterministic: it depends on the inputs only (ROI order: by
 * lowest handle index; local ids: ascending welded id).
 */

#define ROI_DEFAULT_HANDLE_RADIUS 0.02   /* × bounding-box diagonal */
#define ROI_DEFAULT_FALLBACK_RADIUS 0.25 /* × bounding-box diagonal */
#define ROI_MAX_GROW_RINGS 4u
/* A disc spans a frame when one of its vertices lies this fraction of the
 * disc's length (hit vertex to its farthest vertex) off the line between
 * them: the orientation term (arap_reach.h) then sees two directions whose
 * spreads differ by less than 16:1, not a sliver. */
#define ROI_DISC_MIN_HEIGHT 0.25
/* roi_handle_t.radius: the hit vertex alone (no face added). */
#define ROI_HANDLE_VERTEX_ONLY (-1.0f)

/* One grabbed point. */
typedef struct roi_handle {
    uint32_t vertex; /* WELDED id: mesh_topology_t.weld[input vertex] */
    /* Geodesic radius in model units: 0 = roi_desc_t.handle_radius; negative
     * (ROI_HANDLE_VERTEX_ONLY) = the hit vertex alone. Always >= the vertex. */
    float radius;
} roi_handle_t;

/* Zero-initialise; every zero means "default". */
typedef struct roi_desc {
    const mesh_topology_t *topology; /* of the mesh below; required */
    const float *positions;          /* the mesh's input vertex_count×3 (welded w at welded_rep[w]) */
    /* Parts per WELDED vertex (segment_result()); NULL = no partition: every
     * handle gets a geodesic-ball ROI. part_of_vertex and adjacency are used. */
    const partition_result_t *parts;
    const roi_handle_t *handles;     /* handle_count >= 1 */
    uint32_t handle_count;
    float handle_radius;   /* model units; 0 = ROI_DEFAULT_HANDLE_RADIUS × diagonal */
    float fallback_radius; /* model units; 0 = ROI_DEFAULT_FALLBACK_RADIUS × diagonal */
} roi_desc_t;

/* One region of interest. Local ids 0..n-1 number the ROI and boundary
 * vertices together in ascending welded id; `view` is the solver's picture of
 * it (solver_abi.h) and points into the arrays below. */
typedef struct roi {
    uint32_t n;
    uint32_t *welded;         /* n: local -> welded id, ascending */
    float *rest;              /* n×3 rest positions (copied, local order) */
    uint32_t *nbr_offset;     /* n+1: CSR 1-ring in local ids, sorted; boundary rows hold */
    uint32_t *nbr;            /*      only their neighbours inside this local set */
    uint32_t face_count;
    uint32_t *faces;          /* face_count×3 local ids: triangles with all corners local */
    uint8_t *role;            /* n: MT_SOLVER_FREE / BOUNDARY / HANDLE */
    uint32_t *handle_of;      /* n: local handle id for HANDLE vertices, else UINT32_MAX */
    uint32_t handle_count;
    uint32_t *handle_request; /* handle_count: index into roi_desc_t.handles, ascending */

    /* The same sets as ascending welded-id lists. */
    uint32_t vertex_count;    /* FREE + HANDLE: the vertices the solver moves */
    uint32_t *vertices;
    uint32_t boundary_count;  /* BOUNDARY: fixed */
    uint32_t *boundary;
    uint32_t handle_vertex_count;
    uint32_t *handle_vertices;
    uint32_t free_count;

    uint32_t part_count;      /* the handles' parts this ROI was built from (0 without parts) */
    uint32_t *parts;          /* ascending part ids */
    bool bounded_by_radius;   /* the no-boundary / no-partition fallback ball was used */
    float bound_radius;       /* its radius (model units) when it was */
    uint32_t grown_rings;     /* rings added so that every handle has a free neighbour */

    mt_solver_roi_t view;
} roi_t;

typedef struct roi_set {
    uint32_t count;
    roi_t *rois;
    uint32_t welded_count;
    uint32_t *roi_of;         /* welded_count: ROI of each FREE/HANDLE vertex, else MESH_NONE */
    uint32_t *local_of;       /* welded_count: its local id in that ROI, else MESH_NONE */
    uint32_t handle_count;    /* = roi_desc_t.handle_count, request order below */
    uint32_t *handle_roi;     /* ROI index of each handle */
    uint32_t *handle_local;   /* its local handle id in that ROI */
    uint32_t *handle_size;    /* its vertex count (>= 1) */
    float handle_radius;      /* the resolved default radii (model units) */
    float fallback_radius;
} roi_set_t;

/* Builds the ROIs of `desc` into *out (overwritten, not freed first).
 * Returns 0 or, with `d` (may be NULL) naming the handle and the problem:
 *   MT_ERR_INVALID  NULL arguments, a radius that is negative or not finite,
 *                   a partition of another size or with ids out of range, a
 *                   handle vertex that no face uses, two handles on one vertex
 *   MT_ERR_RANGE    a handle vertex >= welded_count
 *   MT_ERR_EMPTY    no handles; a handle with no free vertex around it
 *   MT_ERR_NOMEM
 * On failure *out is zeroed. O(n) set-up plus bounded Dijkstras over the
 * handles' and ROIs' neighbourhoods. Thread-safe (reads its inputs only and
 * allocates its own workspace). */
int roi_set_build(const roi_desc_t *desc, roi_set_t *out, mt_diag_t *d);

/* Frees every array and zeroes *s; safe on NULL, zeroed or already freed sets. */
void roi_set_free(roi_set_t *s);

/* Frees one ROI's arrays (one that roi_ball_build made; those of a set go
 * with roi_set_free) and zeroes *r; safe on NULL and zeroed ROIs. */
void roi_free(roi_t *r);

/* ---- new handles on a built part (roi_rehandle.c) ----------------------------
 *
 * A ROI set of one part (built by roi_set_build, handles removed by
 * roi_set_unhandle) takes the handles of `desc` in place when roi_set_build
 * would give that same part and ring for them: every handle's vertex in the
 * part, every disc inside the part's moving vertices, each handle with a
 * FREE neighbour. Then *s equals what roi_set_build(desc) returns, field for
 * field (roles, handle_of, the handle lists and sizes, the view), at the
 * cost of the discs' bounded Dijkstras instead of the part's assembly.
 * Returns 0, MT_ERR_UNSUPPORTED (not such a case: build it with
 * roi_set_build, which also names any error in desc; *s is unchanged) or
 * MT_ERR_NOMEM (*s unchanged). */
int roi_set_rehandle(const roi_desc_t *desc, roi_set_t *s);

/* Every handle of every ROI of `s` removed: HANDLE vertices FREE again, no
 * handle ids, handle counts 0 (the arrays stay allocated). NULL-safe. */
void roi_set_unhandle(roi_set_t *s);

/* ---- geodesic balls (roi_ball.c) -------------------------------------------
 *
 * An ROI of a chosen size rather than one made of parts: the vertices
 * nearest to a centre along mesh edges (the same Dijkstra as everything
 * else, mesh/dijkstra.h), the 1-ring outside them fixed -- the ROIs of the
 * benchmarks and of DESIGN §10's peer comparison. Handles are placed
 * afterwards (roi_ball_set_handles), so one ball serves several handle sets.
 */

/* Zero-initialise; every zero means "no bound" / "not wanted". */
typedef struct roi_ball_desc {
    const mesh_topology_t *topology; /* required */
    const float *positions;          /* required: the mesh's vertex_count×3 */
    uint32_t centre;                 /* welded id; a vertex some face uses */
    uint32_t max_vertices;           /* the ball's size (FREE + HANDLE): the nearest, ties to
                                      * the lower welded id; 0 = no bound */
    double radius;                   /* geodesic radius (model units); 0 = no bound */
    /* Optional, welded_count doubles: receives the distance from the centre
     * of every ball vertex, INFINITY elsewhere (boundary included). */
    double *distance;
} roi_ball_desc_t;

/* Builds the ball of `desc` into *out (overwritten, not freed first): the
 * vertices within both bounds, all FREE, no handles; then the ring. A ball
 * that would cover the centre's whole component (nothing left to hold it)
 * keeps the vertices within half its largest distance instead, as
 * roi_set_build's fallback does. bounded_by_radius is set and bound_radius
 * is the distance of the farthest ball vertex. Local ids ascending welded,
 * like every roi_t.
 * Returns 0 or, with `d` (may be NULL) naming the problem:
 *   MT_ERR_INVALID  NULL arguments or adjacency, a radius that is negative
 *                   or not finite, a centre that no face uses
 *   MT_ERR_RANGE    centre >= welded_count
 *   MT_ERR_EMPTY    the centre's component is the centre alone
 *   MT_ERR_NOMEM
 * On failure *out is zeroed. O(ball log ball) plus its ring. Thread-safe. */
int roi_ball_build(const roi_ball_desc_t *desc, roi_t *out, mt_diag_t *d);

/* One handle on a ball. */
typedef struct roi_ball_handle {
    uint32_t vertex; /* welded id of a FREE vertex of the ROI */
    /* Its vertex count: the `size` ROI vertices nearest to `vertex` (ties
     * to the lower welded id) along paths through ROI vertices that no
     * earlier handle took; fewer when they run out. 0 = 1. */
    uint32_t size;
} roi_ball_handle_t;

/* Replaces the handles of `r` (any roi_t: every FREE or HANDLE vertex
 * becomes FREE first, the boundary stays) by `count` handles, in order:
 * role, handle_of (local handle h = handles[h]), handle_request (0..count-1),
 * handle_vertices and the counts, and the view. count = 0 clears them.
 * Returns 0 or, with `d` (may be NULL): MT_ERR_INVALID (NULL, a vertex
 * outside the ROI or on its boundary, a vertex an earlier handle took) or
 * MT_ERR_NOMEM; on failure `r` has no handles. */
int roi_ball_set_handles(roi_t *r, const roi_ball_handle_t *handles, uint32_t count, mt_diag_t *d);

/* Local id of welded vertex `w` in `r` (ROI or boundary), MESH_NONE if absent.
 * O(log n). */
uint32_t roi_local_of(const roi_t *r, uint32_t w);

/* Handle translations of ROI `r` in its local handle order, from those of the
 * request (handle_count×3, request order): t_local[3h..3h+2] =
 * t_request[3 * r->handle_request[h] ..]. */
void roi_gather_translations(const roi_t *r, const float *t_request, float *t_local);

/* Largest distance |solved_i - (rest_i + t_local[handle_of_i])| over the
 * handle vertices of `r` (solved: n×3 local order). NaN in -> NaN out. */
double roi_handle_error(const roi_t *r, const float *t_local, const float *solved);

/* Writes ROI solutions into the mesh's positions in INPUT vertex order
 * (topology t->vertex_count×3, modified in place): for each input vertex i
 * whose welded id weld[i] is a FREE or HANDLE vertex of ROI r, positions[i] =
 * solved[r][local id]; every other vertex (boundary included) is left
 * untouched, bit for bit. solved: s->count arrays of n×3. Returns 0 or
 * MT_ERR_INVALID (NULL argument, a topology of another size). */
int roi_set_apply(const roi_set_t *s, const mesh_topology_t *t, const float *const *solved,
                  float *positions);

#endif
