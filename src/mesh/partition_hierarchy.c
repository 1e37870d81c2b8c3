/* Salient parts, stage 3: region borders and their salience, thickness either side, and the greedy merge hierarchy. */
#include "core/error.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- hierarchy ----------------------------------------------------------- */

/* Border statistics between two regions. */
typedef struct border {
    uint32_t other;
    double len;     /* Σ dual length of the edges across it */
    double concave; /* Σ dual × concave bend */
    double convex;  /* Σ dual × convex bend */
    /* Thickness near the border (within SDF band of it): Σ area × log
     * diameter and Σ area of the sampled vertices, on this region's side and
     * on the other's. */
    double sdf_mine, w_mine, sdf_other, w_other;
} border_t;

typedef struct region {
    border_t *b;
    uint32_t nb, cap;
    double area;
    double sdf_sum, sdf_area; /* Σ area × log diameter, Σ area, over patches with a diameter */
    uint32_t comp;
    uint32_t stamp;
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
static int sal_debug_now;
static double merge_cost(const salient_params_t *p, const region_t *ra, const region_t *rb, const border_t *bd,
                         const double *comp_area)
{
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
    /* Below the smallest part a person names, a region always merges, smallest first. */
    if (amin < p->small_area * ca)
        return -1e6 + amin / ca;
    double local = bd->w_mine > 0.0 && bd->w_other > 0.0
                       ? fabs(bd->sdf_mine / bd->w_mine - bd->sdf_other / bd->w_other)
                       : 0.0;
    /* A thickness change that happens at the border (a limb leaving a body)
     * counts; one spread along a taper (a fish's tail stalk) counts less. */
    if (p->sdf_gate > 0.0)
        sdf *= local / (local + p->sdf_gate);
    double neck = log(bd->len / sqrt(amin));
    double size = log(amin / ca);
    double cost = p->concave_weight * conc + p->sdf_weight * sdf + p->sdf_local_weight * local -
                  p->neck_weight * neck + p->size_weight * size - p->convex_weight * conv + p->bias;
    if (sal_debug_now)
        fprintf(stderr, "  cost %.3f: conc %.3f sdf %.3f local %.3f neck %.3f size %.3f conv %.3f (areas %.4f %.4f)\n",
                cost, conc, sdf, local, neck, size, conv, ra->area / ca, rb->area / ca);
    return cost;
}

/* Thickness on both sides of every border: a multi-source Dijkstra from the
 * border's vertices over its two regions, out to sdf_band × sqrt(component
 * area), sums the sampled log diameters per side. A limb leaving a body
 * changes thickness at its border; a tapering fin or tail changes it
 * gradually, so the contrast near the border is small although the two
 * regions' means differ. */
static int border_sdf(const sal_features_t *f, const salient_params_t *p, const uint32_t *patch_of, const double *vsdf,
                      region_t *r, const double *comp_area)
{
    uint32_t n = f->n, arcs = f->off[n];
    typedef struct bv {
        uint32_t a, b, v;
    } bv_t;
    bv_t *list = NULL;
    uint32_t nl = 0, cap = 0;
    double *dist = malloc(sizeof(double) * (n ? n : 1));
    uint32_t *touched = malloc(sizeof(uint32_t) * (n ? n : 1));
    sal_heap_t h = {malloc(sizeof(sal_heap_entry_t) * (arcs + n + 1)), 0};
    int err = MT_ERR_NOMEM;
    if (!dist || !touched || !h.e)
        goto out;
    /* (pair, border vertex) for both sides of every border, sorted by pair. */
    for (uint32_t v = 0; v < n; v++) {
        dist[v] = INFINITY;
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
    qsort(list, nl, sizeof *list, sal_cmp_pair); /* (a, b) first: v order within does not matter */
    for (uint32_t i = 0; i < nl;) {
        uint32_t j = i, a = list[i].a, b = list[i].b, nt = 0;
        while (j < nl && list[j].a == a && list[j].b == b)
            j++;
        double band = p->sdf_band * sqrt(comp_area[r[a].comp]);
        h.count = 0;
        for (uint32_t k = i; k < j; k++)
            if (dist[list[k].v] != 0.0) {
                dist[list[k].v] = 0.0;
                touched[nt++] = list[k].v;
                sal_heap_push(&h, 0.0, list[k].v);
            }
        double sa = 0, wa = 0, sb = 0, wb = 0;
        while (h.count) {
            sal_heap_entry_t x = sal_heap_pop(&h);
            if (x.key > dist[x.id])
                continue;
            uint32_t u = x.id;
            if (isfinite(vsdf[u])) {
                if (patch_of[u] == a)
                    sa += f->area[u] * vsdf[u], wa += f->area[u];
                else
                    sb += f->area[u] * vsdf[u], wb += f->area[u];
            }
            for (uint32_t e = f->off[u]; e < f->off[u + 1]; e++) {
                uint32_t v = f->adj[e];
                double nd = x.key + f->len[e];
                if ((patch_of[v] == a || patch_of[v] == b) && nd <= band && nd < dist[v]) {
                    if (dist[v] == INFINITY)
                        touched[nt++] = v;
                    dist[v] = nd;
                    sal_heap_push(&h, nd, v);
                }
            }
        }
        for (uint32_t k = 0; k < nt; k++)
            dist[touched[k]] = INFINITY;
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
    free(dist);
    free(touched);
    free(h.e);
    return err;
}

void sal_hierarchy_free(sal_hierarchy_t *hy)
{
    free(hy->keep);
    free(hy->gone);
    free(hy->cost);
    memset(hy, 0, sizeof *hy);
}

typedef struct cand {
    uint32_t a, b, sa, sb;
} cand_t;

int sal_hierarchy(const sal_features_t *f, const salient_params_t *p, const uint32_t *patch_of, uint32_t count,
                  const double *vsdf, sal_hierarchy_t *hy)
{
    memset(hy, 0, sizeof *hy);
    uint32_t n = f->n;
    int err = MT_ERR_NOMEM;
    region_t *r = calloc(count ? count : 1, sizeof *r);
    double *comp_area = NULL;
    cand_t *cands = NULL;
    sal_heap_t h = {0};
    uint32_t ncand = 0, cand_cap = 0;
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
        if ((err = border_sdf(f, p, patch_of, vsdf, r, comp_area)))
            goto out;
        err = MT_ERR_NOMEM;
    }
    if (getenv("MT_SALIENT_DUMP")) {
        FILE *fp = fopen(getenv("MT_SALIENT_DUMP"), "w");
        if (fp) {
            fprintf(fp, "labels");
            for (uint32_t v = 0; v < n; v++)
                fprintf(fp, " %d", patch_of[v] == MESH_NONE ? -1 : (int)patch_of[v]);
            fprintf(fp, "\n");
            for (uint32_t a = 0; a < count; a++)
                fprintf(fp, "region %u %g %g %g\n", a, r[a].area, r[a].sdf_area > 0 ? r[a].sdf_sum / r[a].sdf_area : 0.0,
                        comp_area[r[a].comp]);
            for (uint32_t a = 0; a < count; a++)
                for (uint32_t i = 0; i < r[a].nb; i++)
                    if (r[a].b[i].other > a)
                        fprintf(fp, "pair %u %u %g %g %g %g\n", a, r[a].b[i].other, r[a].b[i].len, r[a].b[i].concave,
                                r[a].b[i].convex,
                                r[a].b[i].w_mine > 0 && r[a].b[i].w_other > 0
                                    ? fabs(r[a].b[i].sdf_mine / r[a].b[i].w_mine - r[a].b[i].sdf_other / r[a].b[i].w_other)
                                    : 0.0);
            fclose(fp);
        }
    }
    /* Candidates: one heap entry per (pair, stamps); stale ones are skipped. */
#define PUSH(A, B, BD)                                                                                          \
    do {                                                                                                       \
        if (ncand == cand_cap) {                                                                               \
            uint32_t nc = cand_cap ? 2 * cand_cap : 1024;                                                      \
            cand_t *nb = realloc(cands, sizeof *nb * nc);                                                      \
            sal_heap_entry_t *ne = realloc(h.e, sizeof *ne * nc);                                              \
            if (nb)                                                                                            \
                cands = nb;                                                                                    \
            if (ne)                                                                                            \
                h.e = ne;                                                                                      \
            if (!nb || !ne)                                                                                    \
                goto out;                                                                                      \
            cand_cap = nc;                                                                                     \
        }                                                                                                      \
        uint32_t lo_ = (A) < (B) ? (A) : (B), hi_ = (A) < (B) ? (B) : (A);                                     \
        cands[ncand] = (cand_t){lo_, hi_, r[lo_].stamp, r[hi_].stamp};                                         \
        sal_heap_push(&h, merge_cost(p, &r[A], &r[B], (BD), comp_area), ncand);                                \
        ncand++;                                                                                               \
    } while (0)
    for (uint32_t a = 0; a < count; a++)
        for (uint32_t i = 0; i < r[a].nb; i++)
            if (r[a].b[i].other > a)
                PUSH(a, r[a].b[i].other, &r[a].b[i]);
    while (h.count) {
        sal_heap_entry_t e = sal_heap_pop(&h);
        cand_t c = cands[e.id];
        if (!r[c.a].alive || !r[c.b].alive || r[c.a].stamp != c.sa || r[c.b].stamp != c.sb)
            continue;
        /* Merge b into a (a < b keeps the lower id). */
        uint32_t a = c.a, b = c.b;
        if (getenv("MT_SALIENT_DEBUG2") && e.key > -100) {
            sal_debug_now = 1;
            fprintf(stderr, "merge %u <- %u:", a, b);
            merge_cost(p, &r[a], &r[b], border_find(&r[a], b), comp_area);
            sal_debug_now = 0;
        }
        hy->keep[hy->count] = a;
        hy->gone[hy->count] = b;
        hy->cost[hy->count] = e.key;
        hy->count++;
        border_remove(&r[a], b);
        for (uint32_t i = 0; i < r[b].nb; i++) {
            border_t bd = r[b].b[i];
            if (bd.other == a)
                continue;
            region_t *x = &r[bd.other];
            border_t xb = *border_find(x, b); /* x's view: mine = x's side */
            border_remove(x, b);
            xb.other = a;
            if (border_add(&r[a], &bd) || border_add(x, &xb))
                goto out;
        }
        r[a].area += r[b].area;
        r[a].sdf_sum += r[b].sdf_sum;
        r[a].sdf_area += r[b].sdf_area;
        r[a].stamp++;
        r[b].alive = false;
        free(r[b].b);
        r[b].b = NULL;
        r[b].nb = r[b].cap = 0;
        for (uint32_t i = 0; i < r[a].nb; i++)
            PUSH(a, r[a].b[i].other, &r[a].b[i]);
    }
#undef PUSH
    err = 0;
out:
    for (uint32_t i = 0; i < count; i++)
        free(r[i].b);
    free(r);
    free(comp_area);
    free(cands);
    free(h.e);
    if (err)
        sal_hierarchy_free(hy);
    return err;
}
