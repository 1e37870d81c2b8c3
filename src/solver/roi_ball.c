/* Geodesic-ball ROIs: the vertices nearest to a centre along mesh edges, their fixed ring, and handles placed on them (the benchmarks' ROIs, DESIGN §10). */
#include "solver/roi.h"
#include "solver/roi_internal.h"

#include "mesh/dijkstra.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int check_ball_desc(const roi_ball_desc_t *desc, mt_diag_t *d)
{
    if (!desc || !desc->topology || !desc->positions)
        return mt_diag_set(d, MT_ERR_INVALID, "roi ball: no mesh given (NULL topology or positions)");
    const mesh_topology_t *t = desc->topology;
    if (t->welded_count && (!t->welded_rep || !t->vv_offset || !t->vv || !t->vf_offset || !t->vf ||
                            !t->faces || !t->component))
        return mt_diag_set(d, MT_ERR_INVALID, "roi ball: the topology has no adjacency arrays");
    if (desc->centre >= t->welded_count)
        return mt_diag_set(d, MT_ERR_RANGE,
                           "roi ball: centre %u out of range (the mesh has %u welded vertices)",
                           desc->centre, t->welded_count);
    if (t->component[desc->centre] == MESH_NONE)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "roi ball: centre %u is used by no face, nothing to deform", desc->centre);
    if (!isfinite(desc->radius) || desc->radius < 0.0)
        return mt_diag_set(d, MT_ERR_INVALID, "roi ball: radius %g: expected a finite value >= 0",
                           desc->radius);
    return 0;
}

int roi_ball_build(const roi_ball_desc_t *desc, roi_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "roi ball: NULL output");
    *out = (roi_t){0};
    int err = check_ball_desc(desc, d);
    if (err)
        return err;
    const mesh_topology_t *t = desc->topology;
    uint32_t nw = t->welded_count;
    dijkstra_graph_t g = {.n = nw,
                          .offset = t->vv_offset,
                          .adj = t->vv,
                          .positions = desc->positions,
                          .rep = t->welded_rep};
    dijkstra_bounds_t b = {.radius = desc->radius > 0.0 ? desc->radius : INFINITY,
                           .max_settled = desc->max_vertices};
    dijkstra_t dj = {0};
    uint32_t *lmap = malloc(sizeof(uint32_t) * (nw ? nw : 1));
    uint32_t *ring = NULL;
    if (!lmap) {
        err = MT_ERR_NOMEM;
        goto done;
    }
    if ((err = dijkstra_run(&dj, &g, &desc->centre, 1, &b)))
        goto done;
    /* Settled in non-decreasing distance: the ball is a prefix of them. A
     * ball that covers the component would have no ring: keep the half
     * nearest the centre (its farthest vertex then lies outside). */
    uint32_t count = dj.settled_count;
    double limit = dj.dist[dj.settled[count - 1]];
    if (dijkstra_covers_components(&dj, &g)) {
        double half = 0.5 * limit;
        while (count > 1 && dj.dist[dj.settled[count - 1]] > half)
            count--;
        limit = dj.dist[dj.settled[count - 1]];
    }
    /* The ring: neighbours of the ball outside it (dist > limit, INFINITY
     * included), each once (marked in lmap, reset below). */
    ring = malloc(sizeof(uint32_t) * (nw ? nw : 1));
    if (!ring) {
        err = MT_ERR_NOMEM;
        goto done;
    }
    for (uint32_t v = 0; v < nw; v++)
        lmap[v] = MESH_NONE;
    uint32_t ring_count = 0;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t v = dj.settled[i];
        for (uint32_t k = t->vv_offset[v]; k < t->vv_offset[v + 1]; k++) {
            uint32_t u = t->vv[k];
            if (!(dj.dist[u] <= limit) && lmap[u] == MESH_NONE) {
                lmap[u] = 0;
                ring[ring_count++] = u;
            }
        }
    }
    for (uint32_t i = 0; i < ring_count; i++)
        lmap[ring[i]] = MESH_NONE;
    if (ring_count == 0) {
        err = mt_diag_set(d, MT_ERR_EMPTY,
                          "roi ball: centre %u is alone in its component: no ring would hold a ball",
                          desc->centre);
        goto done;
    }
    if (desc->distance) {
        for (uint32_t v = 0; v < nw; v++)
            desc->distance[v] = INFINITY;
        for (uint32_t i = 0; i < count; i++)
            desc->distance[dj.settled[i]] = dj.dist[dj.settled[i]];
    }
    roi_sets_t sets = {.s = dj.settled, .s_count = count, .b = ring, .b_count = ring_count};
    if ((err = roi__assemble(t, desc->positions, &sets, lmap, out)))
        goto done;
    out->bounded_by_radius = true;
    out->bound_radius = (float)limit;
done:
    if (err) {
        roi_free(out);
        if (err == MT_ERR_NOMEM)
            mt_diag_set(d, err, "roi ball: out of memory");
        else if (d && !d->msg[0])
            mt_diag_set(d, err, "roi ball: %s", mt_strerror(err));
    }
    dijkstra_free(&dj);
    free(lmap);
    free(ring);
    return err;
}

/* Every FREE or HANDLE vertex FREE again, no handle lists. */
static void clear_handles(roi_t *r)
{
    for (uint32_t i = 0; i < r->n; i++) {
        if (r->role[i] != MT_SOLVER_BOUNDARY)
            r->role[i] = MT_SOLVER_FREE;
        r->handle_of[i] = UINT32_MAX;
    }
    free(r->handle_request);
    free(r->handle_vertices);
    r->handle_request = r->handle_vertices = NULL;
    r->handle_count = r->handle_vertex_count = 0;
    r->free_count = r->vertex_count;
    roi__refresh_view(r);
}

int roi_ball_set_handles(roi_t *r, const roi_ball_handle_t *handles, uint32_t count, mt_diag_t *d)
{
    if (!r || !r->role || !r->handle_of || (count && !handles))
        return mt_diag_set(d, MT_ERR_INVALID, "roi ball handles: NULL %s",
                           !r || !r->role || !r->handle_of ? "ROI" : "handles");
    clear_handles(r);
    if (count == 0)
        return 0;
    /* Paths run through the ROI's moving vertices that no handle has taken
     * (below = 0 masks the rest out), lengths from its rest positions. */
    dijkstra_graph_t g = {.n = r->n, .offset = r->nbr_offset, .adj = r->nbr, .positions = r->rest};
    double *below = malloc(sizeof(double) * (r->n ? r->n : 1));
    r->handle_request = calloc(count, sizeof(uint32_t));
    dijkstra_t dj = {0};
    int err = 0;
    if (!below || !r->handle_request) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "roi ball handles: out of memory");
        goto done;
    }
    for (uint32_t i = 0; i < r->n; i++)
        below[i] = r->role[i] == MT_SOLVER_BOUNDARY ? 0.0 : INFINITY;
    uint32_t taken = 0;
    for (uint32_t h = 0; h < count; h++) {
        uint32_t l = roi_local_of(r, handles[h].vertex);
        if (l == MESH_NONE || r->role[l] == MT_SOLVER_BOUNDARY) {
            err = mt_diag_set(d, MT_ERR_INVALID,
                              "roi ball handles: handle %u: welded vertex %u is not a free vertex "
                              "of the ROI",
                              h, handles[h].vertex);
            goto done;
        }
        if (r->role[l] == MT_SOLVER_HANDLE) {
            err = mt_diag_set(d, MT_ERR_INVALID,
                              "roi ball handles: handle %u: welded vertex %u already belongs to "
                              "handle %u",
                              h, handles[h].vertex, r->handle_of[l]);
            goto done;
        }
        dijkstra_bounds_t b = {.radius = INFINITY,
                               .max_settled = handles[h].size ? handles[h].size : 1,
                               .below = below};
        if ((err = dijkstra_run(&dj, &g, &l, 1, &b))) {
            mt_diag_set(d, err, "roi ball handles: %s", mt_strerror(err));
            goto done;
        }
        for (uint32_t i = 0; i < dj.settled_count; i++) {
            uint32_t v = dj.settled[i];
            r->role[v] = MT_SOLVER_HANDLE;
            r->handle_of[v] = h;
            below[v] = 0.0;
        }
        taken += dj.settled_count;
        r->handle_request[h] = h;
    }
    r->handle_vertices = calloc(taken ? taken : 1, sizeof(uint32_t));
    if (!r->handle_vertices) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "roi ball handles: out of memory");
        goto done;
    }
    for (uint32_t i = 0, k = 0; i < r->n; i++)
        if (r->role[i] == MT_SOLVER_HANDLE)
            r->handle_vertices[k++] = r->welded[i];
    r->handle_count = count;
    r->handle_vertex_count = taken;
    r->free_count = r->vertex_count - taken;
    roi__refresh_view(r);
done:
    if (err)
        clear_handles(r);
    dijkstra_free(&dj);
    free(below);
    return err;
}
