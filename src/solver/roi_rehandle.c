/* New handles on a part's ROI that is already built: what roi_set_build would give for them, without building the part again. */
#include "solver/roi.h"
#include "solver/roi_internal.h"

#include "mesh/dijkstra.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/*
 * Why: a grab on a prebound part (systems/deform_prebind.c) needs the ROI
 * roi_set_build makes for its handles, and when every handle's disc lies
 * inside the part that is the part's own ROI (thesis Algorithm 3.1: the part
 * and its ring) with roles and handle ids added. Building it again on the
 * frame thread cost 5.3 ms of CPU for an 11.5k-vertex part of a 21.6k-vertex
 * figure, 90% of it assembling the part's CSR and faces (perf), all of which
 * the prebound ROI already holds. Here only the handles' discs are searched
 * (bounded Dijkstras, the same as roi.c's handles_build) and written in.
 */

void roi_set_unhandle(roi_set_t *s)
{
    for (uint32_t k = 0; s && k < s->count; k++) {
        roi_t *r = &s->rois[k];
        for (uint32_t i = 0; i < r->n; i++)
            if (r->role[i] == MT_SOLVER_HANDLE)
                r->role[i] = MT_SOLVER_FREE;
        for (uint32_t i = 0; i < r->n; i++)
            r->handle_of[i] = UINT32_MAX;
        r->handle_count = 0;
        r->handle_vertex_count = 0;
        r->free_count = r->vertex_count;
        roi__refresh_view(r);
    }
    if (s)
        s->handle_count = 0;
}

/* discs' visit: a disc vertex's local id in the part, the nearer hit vertex
 * taking it; MT_ERR_UNSUPPORTED where it leaves the part's moving vertices. */
typedef struct claim {
    const roi_set_t *s;
    const roi_t *r;
    double *best;
    uint32_t *owner;
    uint32_t h;
} claim_t;

static int claim(void *ctx, uint32_t v, double distance)
{
    claim_t *c = ctx;
    uint32_t l = c->s->roi_of[v] == 0 ? c->s->local_of[v] : MESH_NONE;
    if (l == MESH_NONE || c->r->role[l] == MT_SOLVER_BOUNDARY)
        return MT_ERR_UNSUPPORTED; /* the disc reaches the ring or past the part */
    if (distance < c->best[l]) {
        c->best[l] = distance;
        c->owner[l] = c->h;
    }
    return 0;
}

/* The discs of desc's handles as roi.c's handles_build makes them (the same
 * roi__disc_visit: the ball, and a face of the hit vertex where it spans no frame;
 * nearest hit vertex wins, ties to the lower handle), as owners of `r`'s
 * local vertices; MT_ERR_UNSUPPORTED where a disc leaves the part's moving
 * vertices (roi_set_build would extend the ROI) or covers its whole
 * component. */
static int discs(const roi_desc_t *desc, const roi_set_t *s, const roi_t *r, double default_radius, double *best,
                 uint32_t *owner)
{
    const mesh_topology_t *t = desc->topology;
    dijkstra_graph_t g = {.n = t->welded_count, .offset = t->vv_offset, .adj = t->vv, .positions = desc->positions,
                          .rep = t->welded_rep};
    dijkstra_t dj = {0};
    if (dijkstra_reserve(&dj, t->welded_count, 0))
        return MT_ERR_NOMEM;
    for (uint32_t i = 0; i < r->n; i++) {
        best[i] = INFINITY;
        owner[i] = UINT32_MAX;
    }
    int err = 0;
    for (uint32_t h = 0; h < desc->handle_count && !err; h++) {
        const roi_handle_t *rh = &desc->handles[h];
        double rad = rh->radius > 0.0f ? (double)rh->radius : rh->radius < 0.0f ? 0.0 : default_radius;
        if ((err = dijkstra_run(&dj, &g, &rh->vertex, 1, &(dijkstra_bounds_t){.radius = rad})))
            break;
        if (dj.settled_count > 1 && dijkstra_covers_components(&dj, &g)) {
            err = MT_ERR_UNSUPPORTED; /* roi.c halves such a radius */
            break;
        }
        roi_disc_t disc = {.topology = t, .positions = desc->positions,
                           .parts = desc->parts, .dj = &dj, .hit = rh->vertex,
                           .radius = rad, .may_grow = rh->radius >= 0.0f};
        err = roi__disc_visit(&disc, claim, &(claim_t){.s = s, .r = r, .best = best, .owner = owner, .h = h});
    }
    dijkstra_free(&dj);
    return err;
}

int roi_set_rehandle(const roi_desc_t *desc, roi_set_t *s)
{
    if (!desc || !s || !desc->topology || !desc->positions || !desc->parts || !desc->handles || s->count != 1 ||
        s->welded_count != desc->topology->welded_count || !s->roi_of || !s->local_of)
        return MT_ERR_UNSUPPORTED;
    roi_t *r = &s->rois[0];
    uint32_t hc = desc->handle_count;
    if (hc == 0 || r->part_count != 1 || r->bounded_by_radius || r->grown_rings || r->handle_count ||
        desc->parts->vertex_count != desc->topology->welded_count)
        return MT_ERR_UNSUPPORTED;
    for (uint32_t h = 0; h < hc; h++) {
        uint32_t v = desc->handles[h].vertex;
        if (v >= desc->topology->welded_count || desc->parts->part_of_vertex[v] != r->parts[0] ||
            !isfinite(desc->handles[h].radius) ||
            (desc->handles[h].radius < 0.0f && desc->handles[h].radius != ROI_HANDLE_VERTEX_ONLY))
            return MT_ERR_UNSUPPORTED;
        for (uint32_t g = 0; g < h; g++)
            if (desc->handles[g].vertex == v)
                return MT_ERR_UNSUPPORTED; /* roi_set_build says why */
    }
    /* The radius the part's set was built with, unless this one names another. */
    double radius = desc->handle_radius > 0.0f ? (double)desc->handle_radius : (double)s->handle_radius;
    if (desc->fallback_radius > 0.0f && desc->fallback_radius != s->fallback_radius)
        return MT_ERR_UNSUPPORTED;
    double *best = malloc(sizeof(double) * (r->n ? r->n : 1));
    uint32_t *owner = malloc(sizeof(uint32_t) * (r->n ? r->n : 1));
    uint32_t *request = calloc(hc, sizeof(uint32_t)), *hroi = calloc(hc, sizeof(uint32_t));
    uint32_t *hlocal = calloc(hc, sizeof(uint32_t)), *hsize = calloc(hc, sizeof(uint32_t));
    uint32_t *hv = NULL;
    int err = best && owner && request && hroi && hlocal && hsize ? 0 : MT_ERR_NOMEM;
    if (!err)
        err = discs(desc, s, r, radius, best, owner);
    uint32_t nh = 0;
    for (uint32_t i = 0; !err && i < r->n; i++)
        if (owner[i] != UINT32_MAX)
            hsize[owner[i]]++, nh++;
    /* Every handle keeps a FREE vertex beside it (roi.c's walled_in_handle;
     * roi_set_build would grow the ROI by rings instead). */
    for (uint32_t h = 0; !err && h < hc; h++) {
        bool ok = false;
        for (uint32_t i = 0; i < r->n && !ok; i++)
            for (uint32_t e = r->nbr_offset[i]; owner[i] == h && e < r->nbr_offset[i + 1] && !ok; e++)
                ok = r->role[r->nbr[e]] == MT_SOLVER_FREE && owner[r->nbr[e]] == UINT32_MAX;
        if (!ok || !hsize[h])
            err = MT_ERR_UNSUPPORTED;
    }
    if (!err && !(hv = malloc(sizeof(uint32_t) * (nh ? nh : 1))))
        err = MT_ERR_NOMEM;
    if (err) {
        free(best), free(owner), free(request), free(hroi), free(hlocal), free(hsize), free(hv);
        return err;
    }
    uint32_t k = 0;
    for (uint32_t i = 0; i < r->n; i++) {
        r->handle_of[i] = owner[i];
        if (owner[i] != UINT32_MAX) {
            r->role[i] = MT_SOLVER_HANDLE;
            hv[k++] = r->welded[i]; /* local ids are ascending welded ids */
        }
    }
    for (uint32_t h = 0; h < hc; h++)
        request[h] = hlocal[h] = h; /* one ROI: local handle h is request h */
    free(r->handle_request);
    free(r->handle_vertices);
    r->handle_request = request;
    r->handle_count = hc;
    r->handle_vertices = hv;
    r->handle_vertex_count = nh;
    r->free_count = r->vertex_count - nh;
    roi__refresh_view(r);
    free(s->handle_roi);
    free(s->handle_local);
    free(s->handle_size);
    s->handle_roi = hroi;
    s->handle_local = hlocal;
    s->handle_size = hsize;
    s->handle_count = hc;
    free(best);
    free(owner);
    return 0;
}
