/* Salient parts, stage 1: per-edge features (lengths, dual lengths, bends at a smoothing scale) and outward normals. */
#include "core/sort.h"
#include "core/error.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- features ------------------------------------------------------------ */

void sal_features_free(sal_features_t *f)
{
    free(f->pos);
    free(f->normal);
    free(f->len);
    free(f->dual);
    free(f->bend);
    free(f->kappa);
    free(f->area);
    memset(f, 0, sizeof *f);
}

uint32_t sal_arc(const sal_features_t *f, uint32_t a, uint32_t b)
{
    return sort_find_u32(f->adj, f->off[a], f->off[a + 1], b); /* MESH_NONE if absent */
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* Smoothing passes are capped: past this the normals of a fine mesh are smooth
 * enough, and the cost stays linear. */
#define MAX_SMOOTH_PASSES 64u

/* Concave and convex are told apart by the normals, so they must point out of
 * the volume: a component whose signed volume (1/6 Σ v_i·(v_j×v_k)) is
 * negative was wound inside out, and its normals are flipped. `vol` is n
 * doubles of scratch. */
static int orient_outward(const mesh_topology_t *t, sal_features_t *f, double *vol)
{
    uint32_t n = f->n;
    memset(vol, 0, sizeof(double) * n);
    for (uint32_t i = 0; i < t->face_count; i++) {
        const uint32_t *tri = t->faces + 3 * (size_t)i;
        const double *a = f->pos + 3 * tri[0], *b = f->pos + 3 * tri[1], *c = f->pos + 3 * tri[2];
        uint32_t comp = t->component[tri[0]];
        if (comp == MESH_NONE || comp >= n)
            continue;
        vol[comp] += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                      a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0;
    }
    for (uint32_t v = 0; v < n; v++) {
        uint32_t comp = t->component[v];
        if (comp != MESH_NONE && comp < n && vol[comp] < 0.0)
            for (int c = 0; c < 3; c++)
                f->normal[3 * v + c] = -f->normal[3 * v + c];
    }
    return 0;
}

int sal_features_build(const mesh_topology_t *t, const float *positions, const curvature_t *curv,
                       double normal_scale, sal_features_t *f)
{
    memset(f, 0, sizeof *f);
    uint32_t n = t->welded_count, arcs = t->vv_offset[n];
    int err = 0;
    f->n = n;
    f->off = t->vv_offset;
    f->adj = t->vv;
    f->component = t->component;
    f->pos = malloc(sizeof(double) * 3 * (n ? n : 1));
    f->normal = malloc(sizeof(double) * 3 * (n ? n : 1));
    f->area = malloc(sizeof(double) * (n ? n : 1));
    f->len = malloc(sizeof(double) * (arcs ? arcs : 1));
    f->dual = calloc(arcs ? arcs : 1, sizeof(double));
    f->bend = malloc(sizeof(double) * (arcs ? arcs : 1));
    f->kappa = malloc(sizeof(double) * (arcs ? arcs : 1));
    double *tmp = malloc(sizeof(double) * 3 * (n ? n : 1));
    if (!f->pos || !f->normal || !f->area || !f->len || !f->dual || !f->bend || !f->kappa || !tmp) {
        free(tmp);
        sal_features_free(f);
        return MT_ERR_NOMEM;
    }
    f->total_area = 0.0;
    for (uint32_t v = 0; v < n; v++) {
        const float *p = positions + 3 * (size_t)t->welded_rep[v];
        for (int c = 0; c < 3; c++) {
            f->pos[3 * v + c] = p[c];
            f->normal[3 * v + c] = curv->normal[3 * v + c];
        }
        if (!isfinite(f->pos[3 * v]) || !isfinite(f->pos[3 * v + 1]) || !isfinite(f->pos[3 * v + 2])) {
            err = MT_ERR_INVALID;
            goto fail;
        }
        double a = curv->area[v];
        f->area[v] = isfinite(a) && a > 0.0 ? a : 0.0;
        f->total_area += f->area[v];
    }
    if ((err = orient_outward(t, f, tmp)))
        goto fail;
    double len_sum = 0.0;
    for (uint32_t v = 0; v < n; v++)
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
            double d[3];
            for (int c = 0; c < 3; c++)
                d[c] = f->pos[3 * v + c] - f->pos[3 * f->adj[e] + c];
            f->len[e] = sqrt(dot3(d, d));
            len_sum += f->len[e];
        }
    f->mean_len = arcs ? len_sum / arcs : 0.0;
    /* Normals averaged over the 1-ring, area weighted, until they are smooth
     * at `scale`: k passes of 1-ring averaging spread a normal over about
     * sqrt(k) edge lengths, so k = (scale / mean edge)². Bends then measure the
     * turn of the surface at that scale on any resolution, and one noisy
     * triangle does not look like a crease. */
    f->scale = normal_scale * sqrt(f->total_area);
    double ratio = f->mean_len > 0.0 ? f->scale / f->mean_len : 0.0;
    uint32_t passes = ratio * ratio > MAX_SMOOTH_PASSES ? MAX_SMOOTH_PASSES : (uint32_t)ceil(ratio * ratio);
    if (f->scale < f->mean_len)
        f->scale = f->mean_len; /* a coarse mesh cannot see finer than its edges */
    for (uint32_t pass = 0; pass < passes; pass++) {
        for (uint32_t v = 0; v < n; v++) {
            double s[3] = {0, 0, 0};
            for (int c = 0; c < 3; c++)
                s[c] = f->area[v] * f->normal[3 * v + c];
            for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
                uint32_t u = f->adj[e];
                for (int c = 0; c < 3; c++)
                    s[c] += f->area[u] * f->normal[3 * u + c];
            }
            double l = sqrt(dot3(s, s));
            for (int c = 0; c < 3; c++)
                tmp[3 * v + c] = l > 0.0 ? s[c] / l : f->normal[3 * v + c];
        }
        memcpy(f->normal, tmp, sizeof(double) * 3 * n);
    }
    free(tmp);
    tmp = NULL;
    for (uint32_t v = 0; v < n; v++)
        for (uint32_t e = f->off[v]; e < f->off[v + 1]; e++) {
            uint32_t u = f->adj[e];
            double d[3], dn[3];
            for (int c = 0; c < 3; c++) {
                d[c] = f->pos[3 * v + c] - f->pos[3 * u + c];
                dn[c] = f->normal[3 * v + c] - f->normal[3 * u + c];
            }
            double l = f->len[e];
            /* (n_v − n_u)·(p_v − p_u) / |p_v − p_u|: the turn of the normal along
             * the edge, ≈ the angle between the normals, positive where the
             * surface is convex (on a sphere exactly |p_v − p_u| / r), negative
             * where it is concave. It is |edge| times Taubin's directional
             * curvature κ_ij averaged over both ends (thesis eq. 3.6). */
            f->bend[e] = l > 0.0 ? dot3(dn, d) / l : 0.0;
            f->kappa[e] = l > 0.0 ? f->bend[e] / l * f->scale : 0.0;
        }
    /* Dual edge lengths: for each triangle, centroid to edge midpoint, summed
     * over the triangles of the edge. A cut through a set of edges then has the
     * length of the dual path that separates their ends. */
    for (uint32_t fi = 0; fi < t->face_count; fi++) {
        const uint32_t *tri = t->faces + 3 * (size_t)fi;
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
            continue;
        double g[3];
        for (int c = 0; c < 3; c++)
            g[c] = (f->pos[3 * tri[0] + c] + f->pos[3 * tri[1] + c] + f->pos[3 * tri[2] + c]) / 3.0;
        for (int k = 0; k < 3; k++) {
            uint32_t a = tri[k], b = tri[(k + 1) % 3];
            double m[3];
            for (int c = 0; c < 3; c++)
                m[c] = g[c] - 0.5 * (f->pos[3 * a + c] + f->pos[3 * b + c]);
            double dl = sqrt(dot3(m, m));
            uint32_t ab = sal_arc(f, a, b), ba = sal_arc(f, b, a);
            if (ab != MESH_NONE)
                f->dual[ab] += dl;
            if (ba != MESH_NONE)
                f->dual[ba] += dl;
        }
    }
    return 0;
fail:
    free(tmp);
    sal_features_free(f);
    return err;
}
