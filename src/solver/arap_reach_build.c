/* arap-reach at bind: rotation clusters, the sparse covariance and right-hand-side maps, areas, ring distances. */
#include "solver/arap_reach_internal.h"

#include "mesh/dijkstra.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Tie-break for clusters whose cells do not determine a rotation (a strip of
 * ring vertices, a collinear fan): as in arap.c, τ_c R_c^prev is added to the
 * covariance, which picks the maximiser nearest the previous rotation and
 * leaves every non-degenerate fixed point in place. */
#define REACH_TIE_BREAK 1e-7

void reach_maps_free(reach_maps_t *mp)
{
    if (!mp)
        return;
    free(mp->cluster_of);
    free(mp->cov_off);
    free(mp->cov_row);
    free(mp->cov_q);
    free(mp->cov0);
    free(mp->tie);
    free(mp->rhs_off);
    free(mp->rhs_cl);
    free(mp->rhs_u);
    free(mp->b0);
    free(mp->area);
    free(mp->ring_dist);
    memset(mp, 0, sizeof *mp);
}

/* ---- multi-source Dijkstra ------------------------------------------------- */

/* mesh/dijkstra.h's search over the ROI's CSR with its float rest positions
 * (the same lengths, bit for bit, as the double copies: rest is rest_f
 * widened): dist (n) from the nearest vertex with src[i] != 0, INFINITY where
 * unreachable. With `owner`: owner[v] = owner_seed[s] (owner_seed NULL: s)
 * for the source s whose path reaches v, recovered in settle order from a
 * neighbour u with dist[u] + |uv| == dist[v] exactly (the sum the search
 * itself formed), the first in CSR order on a tie. Bind time only. */
int reach_dijkstra(const lap_system_t *s, const double *len, const uint8_t *src, const uint32_t *owner_seed,
                   double *dist, uint32_t *owner)
{
    uint32_t n = s->n, count = 0;
    uint32_t *sources = malloc(sizeof(uint32_t) * (n ? n : 1));
    if (!sources)
        return MT_ERR_NOMEM;
    for (uint32_t i = 0; i < n; i++)
        if (src[i])
            sources[count++] = i;
    dijkstra_t ws = {0};
    const dijkstra_graph_t g = {n, s->nbr_offset, s->nbr, len, s->rest_f, NULL};
    int rc = dijkstra_reserve(&ws, n, (size_t)s->nbr_offset[n] + count + 1);
    if (!rc)
        rc = dijkstra_run(&ws, &g, sources, count, NULL);
    free(sources);
    if (rc) {
        dijkstra_free(&ws);
        return rc;
    }
    memcpy(dist, ws.dist, sizeof(double) * n);
    if (owner) {
        for (uint32_t i = 0; i < n; i++)
            owner[i] = REACH_NONE;
        for (uint32_t k = 0; k < ws.settled_count; k++) {
            uint32_t v = ws.settled[k];
            if (src[v]) {
                owner[v] = owner_seed ? owner_seed[v] : v;
                continue;
            }
            for (uint32_t e = s->nbr_offset[v]; e < s->nbr_offset[v + 1]; e++) {
                uint32_t u = s->nbr[e];
                if (owner[u] != REACH_NONE &&
                    dist[u] + dijkstra_length(s->rest_f + 3 * (size_t)u, s->rest_f + 3 * (size_t)v) == dist[v]) {
                    owner[v] = owner[u];
                    break;
                }
            }
        }
    }
    dijkstra_free(&ws);
    return 0;
}

/* ---- clusters ---------------------------------------------------------------- */

/* Greedy breadth-first tiles of `size` vertices in local order, then the
 * geodesic Voronoi cells of the tiles' centres (the member nearest each
 * tile's centroid): connected, compact clusters of about `size` vertices in
 * O(n log n), deterministic. Tiles smaller than half the size (the leftovers
 * between full ones) seed nothing; their vertices join the nearest cell. A
 * vertex no seed reaches (a piece of the ROI made only of leftovers) keeps
 * its tile. */
static int build_clusters(reach_maps_t *mp, const lap_system_t *s, uint32_t size)
{
    uint32_t n = s->n;
    mp->cluster_of = malloc(sizeof(uint32_t) * n);
    if (!mp->cluster_of)
        return MT_ERR_NOMEM;
    if (size <= 1) {
        for (uint32_t i = 0; i < n; i++)
            mp->cluster_of[i] = i;
        mp->m = n;
        return 0;
    }
    /* calloc: GCC's -fsanitize builds cannot see the REACH_NONE loop below
     * fill it (-Wmaybe-uninitialized at the reach_dijkstra call). */
    uint32_t *tile = calloc(n, sizeof(uint32_t)), *queue = malloc(sizeof(uint32_t) * n);
    uint32_t *tile_size = malloc(sizeof(uint32_t) * n), *owner = malloc(sizeof(uint32_t) * n);
    uint32_t *centre = malloc(sizeof(uint32_t) * n);
    double *sum = calloc(3 * (size_t)n, sizeof(double)), *best = malloc(sizeof(double) * n);
    double *dist = malloc(sizeof(double) * n);
    uint8_t *src = calloc(n, 1);
    int rc = MT_ERR_NOMEM;
    if (!tile || !queue || !tile_size || !owner || !centre || !sum || !best || !dist || !src)
        goto out;
    for (uint32_t i = 0; i < n; i++)
        tile[i] = REACH_NONE;
    uint32_t tiles = 0;
    for (uint32_t v = 0; v < n; v++) {
        if (tile[v] != REACH_NONE)
            continue;
        uint32_t c = tiles++, head = 0, tail = 0;
        tile[v] = c;
        queue[tail++] = v;
        while (head < tail && tail < size) {
            uint32_t i = queue[head++];
            for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1] && tail < size; k++) {
                uint32_t j = s->nbr[k];
                if (tile[j] == REACH_NONE) {
                    tile[j] = c;
                    queue[tail++] = j;
                }
            }
        }
        tile_size[c] = tail;
    }
    for (uint32_t i = 0; i < n; i++)
        for (int q = 0; q < 3; q++)
            sum[3 * (size_t)tile[i] + q] += s->rest[3 * (size_t)i + q];
    for (uint32_t c = 0; c < tiles; c++)
        best[c] = INFINITY, centre[c] = REACH_NONE;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = tile[i];
        double d2 = 0.0;
        for (int q = 0; q < 3; q++) {
            double e = s->rest[3 * (size_t)i + q] - sum[3 * (size_t)c + q] / tile_size[c];
            d2 += e * e;
        }
        if (d2 < best[c])
            best[c] = d2, centre[c] = i;
    }
    uint32_t min_seed = size / 2 ? size / 2 : 1;
    for (uint32_t c = 0; c < tiles; c++)
        if (tile_size[c] >= min_seed)
            src[centre[c]] = 1;
    /* owner_seed: the seed's own tile id. */
    if ((rc = reach_dijkstra(s, NULL, src, tile, dist, owner)))
        goto out;
    /* Compact numbering in order of first appearance. */
    for (uint32_t c = 0; c < tiles; c++)
        tile_size[c] = REACH_NONE; /* reused: new id of each old id */
    uint32_t m = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = owner[i] != REACH_NONE ? owner[i] : tile[i];
        if (tile_size[c] == REACH_NONE)
            tile_size[c] = m++;
        mp->cluster_of[i] = tile_size[c];
    }
    mp->m = m;
    rc = 0;
out:
    free(tile), free(queue), free(tile_size), free(owner), free(centre);
    free(sum), free(best), free(dist), free(src);
    return rc;
}

/* ---- maps -------------------------------------------------------------------- */

/* Is every vertex its own cluster (the default, cluster_size 1)? */
static int per_vertex(const reach_maps_t *mp, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        if (mp->cluster_of[i] != i)
            return 0;
    return 1;
}

/* The energy's constants (reach_maps_t) in vertex order, for the general
 * clusters; cov_per_vertex sums them in the same order inside its pass. */
static void rest_energies(reach_maps_t *mp, const lap_system_t *s)
{
    double all = 0.0, fixed = 0.0;
    for (uint32_t i = 0; i < s->n; i++)
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            const double *pi = s->rest + 3 * (size_t)i, *pj = s->rest + 3 * (size_t)j;
            double d0 = pi[0] - pj[0], d1 = pi[1] - pj[1], d2 = pi[2] - pj[2];
            double e = s->w[k] * (d0 * d0 + d1 * d1 + d2 * d2);
            all += e;
            if (j > i && s->free_index[i] == UINT32_MAX && s->free_index[j] == UINT32_MAX)
                fixed += e;
        }
    mp->rest_energy = all;
    mp->fixed_energy = fixed;
}

/* build_cov for one rotation per vertex: cluster i touches i (q_i = Σ_j w e)
 * and each neighbour j once (q_j = −w e), in the general loop's order
 * (i first, then the CSR row), each sum formed as there, so the same bits;
 * without its stamps and scatter (a fifth of the maps' time at ROI 10k).
 * Two passes over the row: q_i is needed first. The energy's constants
 * come with the first (a pass of their own was 1.2% of the bind at 10k),
 * each term and sum formed as rest_energies does: the same bits. */
static void cov_per_vertex(reach_maps_t *mp, const lap_system_t *s)
{
    size_t at = 0;
    double all = 0.0, fixed = 0.0;
    for (uint32_t i = 0; i < s->n; i++) {
        const double *pi = s->rest + 3 * (size_t)i;
        double qi[3] = {0.0, 0.0, 0.0}, tau = 0.0, *c0 = mp->cov0 + 9 * (size_t)i;
        int fixed_i = s->free_index[i] == UINT32_MAX;
        mp->cov_off[i] = (uint32_t)at;
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            const double *pj = s->rest + 3 * (size_t)s->nbr[k];
            double w = s->w[k], e[3] = {pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]};
            double we2 = w * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            tau += we2;
            all += we2;
            if (fixed_i && s->nbr[k] > i && s->free_index[s->nbr[k]] == UINT32_MAX)
                fixed += we2;
            /* Written out, here and in build_rhs: -O2 kept the loops over q. */
            qi[0] += w * e[0];
            qi[1] += w * e[1];
            qi[2] += w * e[2];
        }
        mp->tie[i] = REACH_TIE_BREAK * tau;
        if (s->free_index[i] == UINT32_MAX) {
            for (int col = 0; col < 3; col++)
                for (int r = 0; r < 3; r++)
                    c0[3 * col + r] += pi[r] * qi[col];
        } else if (s->nbr_offset[i + 1] > s->nbr_offset[i]) { /* an isolated vertex touches nothing */
            mp->cov_row[at] = s->free_index[i];
            memcpy(mp->cov_q + 3 * at, qi, sizeof qi);
            at++;
        }
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            const double *pj = s->rest + 3 * (size_t)j;
            double w = s->w[k], e[3] = {pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]};
            double qj[3] = {0.0 + -w * e[0], 0.0 + -w * e[1], 0.0 + -w * e[2]};
            if (s->free_index[j] == UINT32_MAX) {
                for (int col = 0; col < 3; col++)
                    for (int r = 0; r < 3; r++)
                        c0[3 * col + r] += pj[r] * qj[col];
            } else {
                mp->cov_row[at] = s->free_index[j];
                memcpy(mp->cov_q + 3 * at, qj, sizeof qj);
                at++;
            }
        }
    }
    mp->cov_off[s->n] = (uint32_t)at;
    mp->rest_energy = all;
    mp->fixed_energy = fixed;
}

/* Cluster c's covariance M_c = Σ_{i∈c} Σ_j w_ij (x_i − x_j) e_ijᵀ, e_ij = p_i − p_j,
 * collects q_k = Σ ±w e for every vertex k it touches (its members and their
 * neighbours): unknown k give CSR entries, fixed k the constant cov0. */
static int build_cov(reach_maps_t *mp, const lap_system_t *s)
{
    uint32_t n = s->n, m = mp->m, nnz = s->nbr_offset[n];
    size_t cap = (size_t)n + nnz;
    uint32_t *member_off = calloc((size_t)m + 1, sizeof(uint32_t)), *member = malloc(sizeof(uint32_t) * n);
    uint32_t *fill = calloc(m ? m : 1, sizeof(uint32_t)), *stamp = malloc(sizeof(uint32_t) * n);
    uint32_t *touched = malloc(sizeof(uint32_t) * n);
    double *acc = malloc(sizeof(double) * 3 * n);
    mp->cov_off = malloc(sizeof(uint32_t) * ((size_t)m + 1));
    mp->cov_row = malloc(sizeof(uint32_t) * cap);
    mp->cov_q = malloc(sizeof(double) * 3 * cap);
    mp->cov0 = calloc(9 * (size_t)m, sizeof(double));
    mp->tie = calloc(m ? m : 1, sizeof(double));
    int rc = MT_ERR_NOMEM;
    if (!member_off || !member || !fill || !stamp || !touched || !acc || !mp->cov_off || !mp->cov_row ||
        !mp->cov_q || !mp->cov0 || !mp->tie)
        goto out;
    for (uint32_t i = 0; i < n; i++)
        member_off[mp->cluster_of[i] + 1]++;
    for (uint32_t c = 0; c < m; c++)
        member_off[c + 1] += member_off[c];
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = mp->cluster_of[i];
        member[member_off[c] + fill[c]++] = i;
    }
    for (uint32_t i = 0; i < n; i++)
        stamp[i] = REACH_NONE;
    size_t at = 0;
    if (m == n && per_vertex(mp, n)) {
        cov_per_vertex(mp, s);
        rc = 0;
        goto out;
    }
    for (uint32_t c = 0; c < m; c++) {
        uint32_t nt = 0;
        double tau = 0.0;
        mp->cov_off[c] = (uint32_t)at;
        for (uint32_t a = member_off[c]; a < member_off[c + 1]; a++) {
            uint32_t i = member[a];
            const double *pi = s->rest + 3 * (size_t)i;
            for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
                uint32_t j = s->nbr[k];
                const double *pj = s->rest + 3 * (size_t)j;
                double w = s->w[k], e[3] = {pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]};
                tau += w * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
                uint32_t ends[2] = {i, j};
                for (int side = 0; side < 2; side++) {
                    uint32_t v = ends[side];
                    double sg = side ? -w : w;
                    if (stamp[v] != c) {
                        stamp[v] = c;
                        touched[nt++] = v;
                        acc[3 * (size_t)v] = acc[3 * (size_t)v + 1] = acc[3 * (size_t)v + 2] = 0.0;
                    }
                    for (int q = 0; q < 3; q++)
                        acc[3 * (size_t)v + q] += sg * e[q];
                }
            }
        }
        mp->tie[c] = REACH_TIE_BREAK * tau;
        double *c0 = mp->cov0 + 9 * (size_t)c;
        for (uint32_t t = 0; t < nt; t++) {
            uint32_t v = touched[t];
            const double *q = acc + 3 * (size_t)v;
            uint32_t row = s->free_index[v];
            if (row == UINT32_MAX) {
                const double *pv = s->rest + 3 * (size_t)v;
                for (int col = 0; col < 3; col++)
                    for (int r = 0; r < 3; r++)
                        c0[3 * col + r] += pv[r] * q[col];
            } else {
                mp->cov_row[at] = row;
                memcpy(mp->cov_q + 3 * at, q, sizeof(double) * 3);
                at++;
            }
        }
    }
    mp->cov_off[m] = (uint32_t)at;
    rest_energies(mp, s);
    rc = 0;
out:
    free(member_off), free(member), free(fill), free(stamp), free(touched), free(acc);
    return rc;
}

/* b_k = Σ_j w_kj/2 (R_c(k) + R_c(j)) e_kj = Σ_c R_c u_{k,c} with
 * u_{k,c(k)} ∋ ½ Σ_j w_kj e_kj and u_{k,c(j)} ∋ ½ w_kj e_kj; the boundary
 * neighbours' Σ w_kj p_j goes to the constant b0. */
static int build_rhs(reach_maps_t *mp, const lap_system_t *s)
{
    uint32_t n = s->n, nu = s->n_free, nnz = s->nbr_offset[n];
    size_t cap = (size_t)nu + nnz;
    mp->rhs_off = malloc(sizeof(uint32_t) * ((size_t)nu + 1));
    mp->rhs_cl = malloc(sizeof(uint32_t) * (cap ? cap : 1));
    mp->rhs_u = malloc(sizeof(double) * 3 * (cap ? cap : 1));
    mp->b0 = calloc(3 * (size_t)(nu ? nu : 1), sizeof(double));
    if (!mp->rhs_off || !mp->rhs_cl || !mp->rhs_u || !mp->b0)
        return MT_ERR_NOMEM;
    size_t at = 0;
    /* One rotation per vertex: each neighbour's cluster is its own, so the
     * search for its slot (quadratic in the degree) always ends at `at`. */
    int identity = mp->m == n && per_vertex(mp, n);
    for (uint32_t r = 0; r < nu; r++) {
        uint32_t k = s->free_vertex[r];
        const double *pk = s->rest + 3 * (size_t)k;
        size_t first = at;
        mp->rhs_off[r] = (uint32_t)at;
        /* Own cluster first: entry `first`. */
        mp->rhs_cl[at] = mp->cluster_of[k];
        mp->rhs_u[3 * at] = mp->rhs_u[3 * at + 1] = mp->rhs_u[3 * at + 2] = 0.0;
        at++;
        for (uint32_t e = s->nbr_offset[k]; e < s->nbr_offset[k + 1]; e++) {
            uint32_t j = s->nbr[e];
            const double *pj = s->rest + 3 * (size_t)j;
            double w = s->w[e], h[3] = {0.5 * w * (pk[0] - pj[0]), 0.5 * w * (pk[1] - pj[1]),
                                        0.5 * w * (pk[2] - pj[2])};
            double *uf = mp->rhs_u + 3 * first;
            uf[0] += h[0];
            uf[1] += h[1];
            uf[2] += h[2];
            uint32_t cj = mp->cluster_of[j];
            size_t slot = first;
            if (identity) /* cj = j: new in this row, and not k's own */
                slot = at;
            else
                while (slot < at && mp->rhs_cl[slot] != cj)
                    slot++;
            if (slot == at) {
                mp->rhs_cl[at] = cj;
                mp->rhs_u[3 * at] = mp->rhs_u[3 * at + 1] = mp->rhs_u[3 * at + 2] = 0.0;
                at++;
            }
            double *us = mp->rhs_u + 3 * slot;
            us[0] += h[0];
            us[1] += h[1];
            us[2] += h[2];
            if (s->role[j] == MT_SOLVER_BOUNDARY) {
                mp->b0[r] += w * pj[0];
                mp->b0[(size_t)nu + r] += w * pj[1];
                mp->b0[2 * (size_t)nu + r] += w * pj[2];
            }
        }
    }
    mp->rhs_off[nu] = (uint32_t)at;
    return 0;
}

/* Barycentric areas (a third of each ROI triangle to each corner) and the
 * mean edge length; degenerate or out-of-range triangles add nothing. The
 * triangle's area comes from the cotangent pass when it kept it (the same
 * cross product, bit for bit: (c0−c2)×(c1−c0) there is (c1−c0)×(c2−c0)
 * with both factors' signs flipped, which IEEE products and differences
 * keep exact). `len` (nnz) receives each CSR entry's length, for the ring's
 * distances: the same sums as mesh/dijkstra.h's length of the float
 * positions, so the search finds the same distances without a square root
 * per relaxation. */
static int build_areas(reach_maps_t *mp, const lap_system_t *s, const mt_solver_roi_t *roi, double *len_out)
{
    uint32_t n = s->n;
    mp->area = calloc(n, sizeof(double));
    if (!mp->area)
        return MT_ERR_NOMEM;
    const double *area2 = s->face_area2 && s->face_count == roi->face_count ? s->face_area2 : NULL;
    for (uint32_t f = 0; f < roi->face_count; f++) {
        const uint32_t *c = roi->faces + 3 * (size_t)f;
        if (c[0] >= n || c[1] >= n || c[2] >= n || c[0] == c[1] || c[1] == c[2] || c[0] == c[2])
            continue;
        double third;
        if (area2) {
            third = area2[f] / 6.0;
        } else {
            const double *a = s->rest + 3 * (size_t)c[0], *b = s->rest + 3 * (size_t)c[1],
                         *d = s->rest + 3 * (size_t)c[2];
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
            double x = u[1] * v[2] - u[2] * v[1], y = u[2] * v[0] - u[0] * v[2], z = u[0] * v[1] - u[1] * v[0];
            third = sqrt(x * x + y * y + z * z) / 6.0;
        }
        if (!isfinite(third))
            continue;
        mp->area[c[0]] += third;
        mp->area[c[1]] += third;
        mp->area[c[2]] += third;
    }
    double len = 0.0;
    uint32_t nnz = s->nbr_offset[n];
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            if (j < i && s->rev[k] != UINT32_MAX) { /* |p_j − p_i|, summed in the same order */
                len += len_out[k] = len_out[s->rev[k]];
                continue;
            }
            const double *pi = s->rest + 3 * (size_t)i, *pj = s->rest + 3 * (size_t)j;
            double dx = pi[0] - pj[0], dy = pi[1] - pj[1], dz = pi[2] - pj[2];
            len += len_out[k] = sqrt(dx * dx + dy * dy + dz * dz);
        }
    mp->edge_mean = nnz ? len / nnz : 0.0;
    return 0;
}

static int build_ring_distance(reach_maps_t *mp, const lap_system_t *s, const double *len)
{
    uint32_t n = s->n;
    uint8_t *src = malloc(n);
    mp->ring_dist = malloc(sizeof(double) * n);
    if (!src || !mp->ring_dist) {
        free(src);
        return MT_ERR_NOMEM;
    }
    for (uint32_t i = 0; i < n; i++)
        src[i] = s->role[i] == MT_SOLVER_BOUNDARY;
    int rc = reach_dijkstra(s, len, src, NULL, mp->ring_dist, NULL);
    free(src);
    return rc;
}

/* Loops of the ring: components of the BOUNDARY vertices through edges
 * between two of them (the host's ring around a part is a closed loop at
 * each joint). The reach limit (arap_reach.c) uses a ring of one loop: its
 * centre here; its distance field is ring_dist. */
static int build_loops(reach_maps_t *mp, const lap_system_t *s)
{
    uint32_t n = s->n;
    uint32_t *comp = malloc(sizeof(uint32_t) * (n ? n : 1)), *queue = malloc(sizeof(uint32_t) * (n ? n : 1));
    if (!comp || !queue) {
        free(comp), free(queue);
        return MT_ERR_NOMEM;
    }
    uint32_t comps = 0;
    double c[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n; i++)
        comp[i] = REACH_NONE;
    for (uint32_t v = 0; v < n; v++) {
        if (s->role[v] != MT_SOLVER_BOUNDARY || comp[v] != REACH_NONE)
            continue;
        uint32_t head = 0, tail = 0, id = comps++;
        comp[v] = id;
        queue[tail++] = v;
        while (head < tail) {
            uint32_t i = queue[head++];
            for (int q = 0; q < 3; q++)
                c[q] += s->rest[3 * (size_t)i + q];
            for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
                uint32_t j = s->nbr[k];
                if (s->role[j] == MT_SOLVER_BOUNDARY && comp[j] == REACH_NONE) {
                    comp[j] = id;
                    queue[tail++] = j;
                }
            }
        }
        if (id == 0)
            for (int q = 0; q < 3; q++)
                mp->loop_centre[q] = c[q] / tail;
    }
    mp->loops = comps;
    free(comp), free(queue);
    return 0;
}

int reach_maps_build(reach_maps_t *mp, const lap_system_t *s, const mt_solver_roi_t *roi,
                     uint32_t cluster_size, mt_diag_t *d)
{
    memset(mp, 0, sizeof *mp);
    double *len = malloc(sizeof(double) * (s->nbr_offset[s->n] ? s->nbr_offset[s->n] : 1));
    int rc = len ? build_clusters(mp, s, cluster_size) : MT_ERR_NOMEM;
    if (!rc)
        rc = build_cov(mp, s);
    if (!rc)
        rc = build_rhs(mp, s);
    if (!rc)
        rc = build_areas(mp, s, roi, len);
    if (!rc)
        rc = build_ring_distance(mp, s, len);
    free(len);
    if (!rc)
        rc = build_loops(mp, s);
    if (rc) {
        reach_maps_free(mp);
        return mt_diag_set(d, rc, "out of memory for the rotation clusters of a ROI of %u vertices", s->n);
    }
    return 0;
}
