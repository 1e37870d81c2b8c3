/* Salient parts, stage 3: region borders and their salience, thickness either side, and the greedy merge hierarchy. */
#include "core/error.h"
#include "mesh/dijkstra.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/* ---- hierarchy ----------------------------------------------------------- */

/* Border statistics between two regions. */
typedef struct border {
    uint32_t other;
    double len;     /* Σ dual length of the edges across it */
    double concave; /* Σ dual × concave bend */
    double convex;  /* Σ dual × convex bend */
    /* Thickness near the border (within sdf_band of it): Σ area × log
     * diameter and Σ area of the sampled vertices, on this region's side and
     * on the other's. */
    double sdf_mine, w_mine, sdf_other, w_other;
    double cost;    /* the merge cost across it, kept current */
    double tie;     /* second key for equal costs: the salience a sliver's border would have */
} border_t;

typedef struct region {
    border_t *b;
    uint32_t nb, cap;
    double area;
    double sdf_sum, sdf_area; /* Σ area × log diameter, Σ area, over patches with a diameter */
    uint32_t comp;
    bool alive;
} region_t;

static border_t *border_find(region_t *r, uint32_t other)
{
    for (uint32_t i = 0; i < r->nb; i++)
        if (r->b[i].other == other)
            return &r->b[i];
    return NULL;
}

static int border_add(region_t *r, const border_t *delta)
{
    uint32_t other = delta->other;
    border_t *b = border_find(r, other);
    if (!b) {
        if (r->nb == r->cap) {
            uint32_t nc = r->cap ? 2 * r->cap : 8;
            border_t *nbuf = realloc(r->b, sizeof *nbuf * nc);
            if (!nbuf)
                return MT_ERR_NOMEM;
            r->b = nbuf;
            r->cap = nc;
        }
        b = &r->b[r->nb++];
        *b = (border_t){.other = other};
    }
    b->len += delta->len;
    b->concave += delta->concave;
    b->convex += delta->convex;
    b->sdf_mine += delta->sdf_mine;
    b->w_mine += delta->w_mine;
    b->sdf_other += delta->sdf_other;
    b->w_other += delta->w_other;
    return 0;
}

static void border_remove(region_t *r, uint32_t other)
{
    for (uint32_t i = 0; i < r->nb; i++)
        if (r->b[i].other == other) {
            r->b[i] = r->b[--r->nb];
            return;
        }
}

/* The merge cost of regions a and b across border bd: the border's mean
 * concave bend (minima rule: part borders run along concave creases), less a
 * share of its convex bend, scaled down when the smaller region is a small
 * share of its component (a small bump is not a part a person names). */
static double merge_cost(const salient_params_t *p, const region_t *ra, const region_t *rb, const border_t *bd,
                         const double *comp_area, double *tie)
{
    *tie = 0.0;
    double amin = ra->area < rb->area ? ra->area : rb->area;
    double ca = comp_area[ra->comp];
    if (!(bd->len > 0.0) || !(amin > 0.0) || !(ca > 0.0))
        return -INFINITY;
    double conc = bd->concave / bd->len, conv = bd->convex / bd->len;
    /* Protrusions are thinner than what they leave: signed, large minus small. */
    const region_t *big = ra->area >= rb->area ? ra : rb, *small = big == ra ? rb : ra;
    double sdf = big->sdf_area > 0.0 && small->sdf_area > 0.0
                     ? big->sdf_sum / big->sdf_area - small->sdf_sum / small->sdf_area
                     : 0.0;
    if (sdf < 0.0)
        sdf *= -p->sdf_thicker;
    /* A thickness change that happens at the border (a limb leaving a body)
     * counts; one spread along a taper (a fish's tail stalk, a snout) counts
     * less: the contrast just either side of the border gates the regions'. */
    if (p->sdf_gate > 0.0) {
        double local = bd->w_mine > 0.0 && bd->w_other > 0.0
                           ? fabs(bd->sdf_mine / bd->w_mine - bd->sdf_other / bd->w_other)
                           : 0.0;
        sdf *= local / (local + p->sdf_gate);
    }
    double neck = log(bd->len / sqrt(amin));
    double size = log(amin / ca);
    /* A big part on a border as wide as itself is a section of a body (a
     * fish's head), not a protrusion (Hoffman & Singh 1997: salience grows
     * with protrusion, the part's length over its base). */
    double wide = (neck > 0.0 ? neck : 0.0) * (amin / ca) / 0.2;
    double cost = p->concave_weight * conc + p->sdf_weight * sdf - p->neck_weight * neck - p->wide_weight * wide +
                  p->size_weight * size - p->convex_weight * conv + p->bias;
    /* Below the smallest part a person names, a region always merges,
     * smallest first, into the neighbour it is least separated from. */
    if (amin < p->small_area * ca) {
        *tie = cost;
        return -1e6 + amin / ca;
    }
    return cost;
}

/* Thickness on both sides of every border: a multi-source Dijkstra from the
 * border's vertices over its two regions (masked to them), out to sdf_band ×
 * sqrt(component area), sums the sampled log diameters per side. A limb
 * leaving a body changes thickness at its border; a tapering fin or tail
 * changes it gradually, so the contrast near the border is small although
 * the two regions' means differ. */
static int border_sdf(const sal_features_t *f, const salient_params_t *p, const uint32_t *patch_of, uint32_t count,
                      const double *vsdf, region_t *r, const double *comp_area)
{
    uint32_t n = f->n;
    typedef struct bv {
        uint32_t a, b, v;
    } bv_t;
    bv_t *list = NULL;
    uint32_t nl = 0, cap = 0;
    double *mask = calloc(n ? n : 1, sizeof(double));
    uint32_t *start = calloc((size_t)count + 1, sizeof(uint32_t)), *members = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *sources = malloc(sizeof(uint32_t) * (n ? n : 1));
    dijkstra_t dj = {0};
    int err = MT_ERR_NOMEM;
    if (!mask || !start || !members || !sources || dijkstra_reserve(&dj, n, (size_t)f->off[n] + n))
        goto out;
    /* The vertices of each region (CSR by region), for setting the mask. */
    for (uint32_t v = 0; v < n; v++)
        if (patch_of[v] != MESH_NONE)
            start[patch_of[v] + 1]++;
    for (uint32_t a = 0; a < count; a++)
        start[a + 1] += start[a];
    for (uint32_t v = 0; v < n; v++)
        if (patch_of[v] != MESH_NONE)
            members[start[patch_of[v]]++] = v;
    for (uint32_t a = count; a > 0; a--)
        start[a] = start[a - 1];
    start[0] = 0;
    /* (pair, border vertex) for both sides of every border, sorted by pair. */
    for (uint32_t v = 0; v < n; v++) {
        uint32_t a = patch_of[v], last = MESH_NONE;
        if (a == MESH_NONE)
            continue;
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
            uint32_t b = patch_of[f->adj[e]];
            if (b == MESH_NONE || b == a || b == last)
                continue;
            last = b;
            if (nl == cap) {
                cap = cap ? 2 * cap : 1024;
                bv_t *nb = realloc(list, sizeof *nb * cap);
                if (!nb)
                    goto out;
                list = nb;
            }
            list[nl++] = (bv_t){a < b ? a : b, a < b ? b : a, v};
        }
    }
    if (nl) /* (a, b) first: v order within does not matter */
        qsort(list, nl, sizeof *list, sal_cmp_pair);
    const dijkstra_graph_t g = {n, f->off, f->adj, f->len, NULL, NULL};
    for (uint32_t i = 0; i < nl;) {
        uint32_t j = i, a = list[i].a, b = list[i].b, ns = 0;
        while (j < nl && list[j].a == a && list[j].b == b)
            sources[ns++] = list[j++].v;
        for (uint32_t k = start[a]; k < start[a + 1]; k++)
            mask[members[k]] = INFINITY;
        for (uint32_t k = start[b]; k < start[b + 1]; k++)
            mask[members[k]] = INFINITY;
        const dijkstra_bounds_t bounds = {.radius = p->sdf_band * sqrt(comp_area[r[a].comp]), .below = mask};
        err = dijkstra_run(&dj, &g, sources, ns, &bounds);
        for (uint32_t k = start[a]; k < start[a + 1]; k++)
            mask[members[k]] = 0.0;
        for (uint32_t k = start[b]; k < start[b + 1]; k++)
            mask[members[k]] = 0.0;
        if (err)
            goto out;
        double sa = 0, wa = 0, sb = 0, wb = 0;
        for (uint32_t k = 0; k < dj.settled_count; k++) {
            uint32_t u = dj.settled[k];
            if (!isfinite(vsdf[u]))
                continue;
            if (patch_of[u] == a)
                sa += f->area[u] * vsdf[u], wa += f->area[u];
            else
                sb += f->area[u] * vsdf[u], wb += f->area[u];
        }
        border_t *ba = border_find(&r[a], b), *bb = border_find(&r[b], a);
        if (ba && bb) {
            ba->sdf_mine += sa, ba->w_mine += wa, ba->sdf_other += sb, ba->w_other += wb;
            bb->sdf_mine += sb, bb->w_mine += wb, bb->sdf_other += sa, bb->w_other += wa;
        }
        i = j;
    }
    err = 0;
out:
    free(list);
    free(mask);
    free(start);
    free(members);
    free(sources);
    dijkstra_free(&dj);
    return err;
}

void sal_hierarchy_free(sal_hierarchy_t *hy)
{
    free(hy->keep);
    free(hy->gone);
    free(hy->cost);
    memset(hy, 0, sizeof *hy);
}

/* Refreshes the cost of every border of region a, on both sides. */
static void costs_of(const salient_params_t *p, region_t *r, uint32_t a, const double *comp_area)
{
    for (uint32_t i = 0; i < r[a].nb; i++) {
        border_t *bd = &r[a].b[i];
        bd->cost = merge_cost(p, &r[a], &r[bd->other], bd, comp_area, &bd->tie);
        border_t *twin = border_find(&r[bd->other], a);
        twin->cost = bd->cost;
        twin->tie = bd->tie;
    }
}

int sal_hierarchy(const sal_features_t *f, const salient_params_t *p, const uint32_t *patch_of, uint32_t count,
                  const double *vsdf, sal_hierarchy_t *hy)
{
    memset(hy, 0, sizeof *hy);
    uint32_t n = f->n;
    int err = MT_ERR_NOMEM;
    region_t *r = calloc(count ? count : 1, sizeof *r);
    double *comp_area = NULL;
    uint32_t ncomp = 0;
    if (!r)
        return err;
    for (uint32_t v = 0; v < n; v++)
        if (f->component[v] != MESH_NONE && f->component[v] + 1 > ncomp)
            ncomp = f->component[v] + 1;
    comp_area = calloc(ncomp ? ncomp : 1, sizeof *comp_area);
    hy->keep = malloc(sizeof(uint32_t) * (count ? count : 1));
    hy->gone = malloc(sizeof(uint32_t) * (count ? count : 1));
    hy->cost = malloc(sizeof(double) * (count ? count : 1));
    if (!comp_area || !hy->keep || !hy->gone || !hy->cost)
        goto out;
    for (uint32_t i = 0; i < count; i++)
        r[i].alive = true;
    for (uint32_t v = 0; v < n; v++) {
        uint32_t a = patch_of[v];
        if (a == MESH_NONE)
            continue;
        r[a].area += f->area[v];
        r[a].comp = f->component[v];
        comp_area[f->component[v]] += f->area[v];
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
            uint32_t b = patch_of[f->adj[e]];
            if (b == MESH_NONE || b == a)
                continue;
            /* Each undirected edge is seen from both ends: half each. */
            double bend = f->kappa[e], d = 0.5 * f->dual[e];
            border_t delta = {.other = b, .len = d, .concave = d * (bend < 0 ? -bend : 0),
                              .convex = d * (bend > 0 ? bend : 0)};
            if (border_add(&r[a], &delta))
                goto out;
        }
    }
    if (vsdf) {
        for (uint32_t v = 0; v < n; v++)
            if (patch_of[v] != MESH_NONE && isfinite(vsdf[v])) {
                r[patch_of[v]].sdf_sum += f->area[v] * vsdf[v];
                r[patch_of[v]].sdf_area += f->area[v];
            }
        if (p->sdf_gate > 0.0 && (err = border_sdf(f, p, patch_of, count, vsdf, r, comp_area)))
            goto out;
        err = MT_ERR_NOMEM;
    }
    for (uint32_t a = 0; a < count; a++)
        costs_of(p, r, a, comp_area);
    /* Greedy: the cheapest border first, ties to the lower pair. A scan over
     * the live borders per merge: there are tens to a few hundred regions
     * (the Reeb chains), so this costs less than keeping a queue current. */
    for (;;) {
        uint32_t a = MESH_NONE, b = MESH_NONE;
        double best = INFINITY, best_tie = INFINITY;
        for (uint32_t x = 0; x < count; x++)
            for (uint32_t i = 0; r[x].alive && i < r[x].nb; i++) {
                const border_t *bd = &r[x].b[i];
                if (bd->other > x &&
                    (a == MESH_NONE || bd->cost < best || (bd->cost == best && bd->tie < best_tie) ||
                     (bd->cost == best && bd->tie == best_tie && (x < a || (x == a && bd->other < b))))) {
                    best = bd->cost;
                    best_tie = bd->tie;
                    a = x;
                    b = bd->other;
                }
            }
        if (a == MESH_NONE)
            break;
        /* Merge b into a (a < b keeps the lower id). */
        hy->keep[hy->count] = a;
        hy->gone[hy->count] = b;
        hy->cost[hy->count] = best;
        hy->count++;
        border_remove(&r[a], b);
        for (uint32_t i = 0; i < r[b].nb; i++) {
            border_t bd = r[b].b[i];
            if (bd.other == a)
                continue;
            region_t *x = &r[bd.other];
            border_t xb = *border_find(x, b);
            border_remove(x, b);
            xb.other = a;
            if (border_add(&r[a], &bd) || border_add(x, &xb))
                goto out;
        }
        r[a].area += r[b].area;
        r[a].sdf_sum += r[b].sdf_sum;
        r[a].sdf_area += r[b].sdf_area;
        r[b].alive = false;
        free(r[b].b);
        r[b].b = NULL;
        r[b].nb = r[b].cap = 0;
        costs_of(p, r, a, comp_area);
    }
    err = 0;
out:
    for (uint32_t i = 0; i < count; i++)
        free(r[i].b);
    free(r);
    free(comp_area);
    if (err)
        sal_hierarchy_free(hy);
    return err;
}
