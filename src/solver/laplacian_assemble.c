/* laplacian solver assembly: ROI checks, similarity fits, energy rows, normal matrix, pinning. */
#include "core/sort.h"
#include "solver/laplacian.h"
#include "solver/laplacian_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ small math */

/* Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations
 * (Numerical Recipes' formulation): a = V diag(w) Vᵀ, V's columns the
 * eigenvectors. Exact to rounding for the tiny matrices used here. */
static void sym3_eigen(const double in[3][3], double w[3], double V[3][3])
{
    double a[3][3];
    memcpy(a, in, sizeof a);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            V[i][j] = i == j ? 1.0 : 0.0;
    static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (int sweep = 0; sweep < 50; sweep++) {
        double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if (off == 0.0 || off <= 1e-34 * diag)
            break;
        for (int pi = 0; pi < 3; pi++) {
            int p = pairs[pi][0], q = pairs[pi][1];
            if (a[p][q] == 0.0)
                continue;
            double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
            double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
            double apq = a[p][q];
            a[p][p] -= t * apq;
            a[q][q] += t * apq;
            a[p][q] = a[q][p] = 0.0;
            for (int r = 0; r < 3; r++) {
                if (r != p && r != q) {
                    double arp = a[r][p], arq = a[r][q];
                    a[r][p] = a[p][r] = c * arp - s * arq;
                    a[r][q] = a[q][r] = s * arp + c * arq;
                }
                double vrp = V[r][p], vrq = V[r][q];
                V[r][p] = c * vrp - s * vrq;
                V[r][q] = s * vrp + c * vrq;
            }
        }
    }
    for (int i = 0; i < 3; i++)
        w[i] = a[i][i];
}

/* ----------------------------------------------------------- ring fit */

int laplacian_ring_fit(const double *pts, uint32_t m, double *q)
{
    if (!pts || !q || m < 1)
        return MT_ERR_INVALID;
    size_t cols = 3 * (size_t)m;
    memset(q, 0, 4 * cols * sizeof *q);
    double c[3] = {0, 0, 0};
    for (uint32_t k = 0; k < m; k++)
        for (int r = 0; r < 3; r++) {
            if (!isfinite(pts[3 * k + r]))
                return MT_ERR_INVALID;
            c[r] += pts[3 * k + r];
        }
    for (int r = 0; r < 3; r++)
        c[r] /= m;
    double sigma = 0.0, J[3][3] = {{0}};
    for (uint32_t k = 0; k < m; k++) {
        double u[3] = {pts[3 * k] - c[0], pts[3 * k + 1] - c[1], pts[3 * k + 2] - c[2]};
        double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        sigma += uu;
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 3; s++)
                J[r][s] += (r == s ? uu : 0.0) - u[r] * u[s];
    }
    double cn = fmax(fabs(c[0]), fmax(fabs(c[1]), fabs(c[2])));
    /* A ring collapsed to a point (to float precision): no similarity to fit. */
    if (!(sigma > 0.0) || sqrt(sigma / m) <= 1e-12 * cn)
        return 1;
    double w[3], V[3][3];
    sym3_eigen(J, w, V);
    double tr = w[0] + w[1] + w[2];
    double Jp[3][3] = {{0}};
    int regularised = 0;
    for (int e = 0; e < 3; e++) {
        if (!(w[e] > LAP_RING_EIG_REL * tr)) {
            regularised = 1;
            continue;
        }
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 3; s++)
                Jp[r][s] += V[r][e] * V[s][e] / w[e];
    }
    for (uint32_t k = 0; k < m; k++) {
        double u[3] = {pts[3 * k] - c[0], pts[3 * k + 1] - c[1], pts[3 * k + 2] - c[2]};
        /* s row: u_kᵀ / σ. */
        for (int s = 0; s < 3; s++)
            q[3 * k + s] = u[s] / sigma;
        /* h rows: J⁺ [u_k]×, since h = J⁻¹ Σ u_k × b_k. */
        double X[3][3] = {{0, -u[2], u[1]}, {u[2], 0, -u[0]}, {-u[1], u[0], 0}};
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 3; s++) {
                double v = 0.0;
                for (int p = 0; p < 3; p++)
                    v += Jp[r][p] * X[p][s];
                q[(size_t)(1 + r) * cols + 3 * k + s] = v;
            }
    }
    return regularised;
}

static const char *role_name(uint8_t role)
{
    return role == MT_SOLVER_FREE ? "FREE" : role == MT_SOLVER_HANDLE ? "HANDLE" : "BOUNDARY";
}

/* ------------------------------------------------------------ validation */

int laplacian__validate_roi(const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                            mt_diag_t *d)
{
    if (!roi)
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian bind: NULL ROI");
    if (roi->n == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian bind: empty ROI (n = 0)");
    if (roi->n > LAP_MAX_VERTICES)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "laplacian bind: ROI of %u vertices exceeds the limit of %u", roi->n,
                           LAP_MAX_VERTICES);
    if (!roi->rest || !roi->nbr_offset || !roi->nbr || !roi->role)
        return mt_diag_set(
            d, MT_ERR_INVALID,
            "laplacian bind: ROI has a NULL array (rest, nbr_offset, nbr and role are "
            "required)");
    if (roi->handle_count && !roi->handle_of)
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian bind: %u handles but handle_of is NULL",
                           roi->handle_count);
    if (opt->weights > MT_SOLVER_WEIGHTS_COTAN)
        return mt_diag_set(
            d, MT_ERR_INVALID,
            "laplacian bind: options.weights = %u (expected 0 uniform or 1 cotangent)",
            opt->weights);
    if (opt->soft_handles > 1)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "laplacian bind: options.soft_handles = %u (expected 0 or 1)",
                           opt->soft_handles);
    if (!isfinite(opt->handle_weight) || opt->handle_weight < 0.0f)
        return mt_diag_set(
            d, MT_ERR_INVALID,
            "laplacian bind: options.handle_weight = %g (expected a finite value >= 0)",
            (double)opt->handle_weight);
    if (opt->weights == MT_SOLVER_WEIGHTS_COTAN && (roi->face_count == 0 || !roi->faces))
        return mt_diag_set(
            d, MT_ERR_INVALID,
            "laplacian bind: cotangent weights need the ROI's faces (face_count = %u)",
            roi->face_count);
    const uint32_t n = roi->n;
    if (roi->nbr_offset[0] != 0)
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian bind: nbr_offset[0] = %u (expected 0)",
                           roi->nbr_offset[0]);
    for (uint32_t v = 0; v < n; v++) {
        if (roi->nbr_offset[v + 1] < roi->nbr_offset[v])
            return mt_diag_set(d, MT_ERR_INVALID,
                               "laplacian bind: nbr_offset decreases at vertex %u", v);
        for (int r = 0; r < 3; r++)
            if (!isfinite(roi->rest[3 * v + r]))
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "laplacian bind: rest position of vertex %u is not finite", v);
        uint8_t role = roi->role[v];
        if (role > MT_SOLVER_HANDLE)
            return mt_diag_set(
                d, MT_ERR_INVALID,
                "laplacian bind: role of vertex %u is %u (expected 0 FREE, 1 BOUNDARY "
                "or 2 HANDLE)",
                v, role);
        uint32_t h = roi->handle_of ? roi->handle_of[v] : NONE;
        if (role == MT_SOLVER_HANDLE && h >= roi->handle_count)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "laplacian bind: HANDLE vertex %u has handle_of = %u (expected < "
                               "handle_count = %u)",
                               v, h, roi->handle_count);
        if (role != MT_SOLVER_HANDLE && h != NONE)
            return mt_diag_set(
                d, MT_ERR_INVALID,
                "laplacian bind: %s vertex %u has handle_of = %u (expected UINT32_MAX "
                "for a vertex that is not a HANDLE)",
                role_name(role), v, h);
        if (role == MT_SOLVER_BOUNDARY)
            continue;
        uint32_t b = roi->nbr_offset[v], e = roi->nbr_offset[v + 1];
        if (b == e)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "laplacian bind: %s vertex %u has no neighbour (an isolated vertex "
                               "cannot be solved for)",
                               role_name(role), v);
        for (uint32_t k = b; k < e; k++) {
            uint32_t j = roi->nbr[k];
            if (j >= n || j == v || (k > b && j <= roi->nbr[k - 1]))
                return mt_diag_set(
                    d, MT_ERR_INVALID,
                    "laplacian bind: neighbour list of vertex %u is not a sorted list "
                    "of distinct other ROI vertices (entry %u = %u)",
                    v, k - b, j);
        }
    }
    if (roi->handle_count) {
        uint32_t *seen = calloc(roi->handle_count, sizeof *seen);
        if (!seen)
            return mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory");
        for (uint32_t v = 0; v < n; v++)
            if (roi->handle_of[v] != NONE)
                seen[roi->handle_of[v]]++;
        for (uint32_t h = 0; h < roi->handle_count; h++)
            if (!seen[h]) {
                free(seen);
                return mt_diag_set(d, MT_ERR_INVALID, "laplacian bind: handle %u has no vertex", h);
            }
        free(seen);
    }
    if (roi->faces)
        for (uint32_t f = 0; f < roi->face_count; f++)
            for (int c = 0; c < 3; c++)
                if (roi->faces[3 * f + c] >= n)
                    return mt_diag_set(
                        d, MT_ERR_INVALID,
                        "laplacian bind: face %u corner %d = %u is not an ROI vertex "
                        "(n = %u)",
                        f, c, roi->faces[3 * f + c], n);
    return 0;
}

/* ------------------------------------------------------------ assembly */

static uint32_t find_slot(const mt_solver_roi_t *roi, uint32_t a, uint32_t b)
{
    return sort_find_u32(roi->nbr, roi->nbr_offset[a], roi->nbr_offset[a + 1], b); /* NONE if absent */
}

/* Cotangent weights per directed neighbour slot: c_ab = (cot α + cot β) / 2
 * summed over the faces at edge (a, b). Only the slots of non-boundary
 * vertices matter; their faces are all in the ROI. */
static int cotan_slots(const mt_solver_roi_t *roi, double *cw, uint8_t *bad, mt_diag_t *d)
{
    for (uint32_t f = 0; f < roi->face_count; f++) {
        const uint32_t *t = roi->faces + 3 * f;
        for (int c = 0; c < 3; c++) {
            uint32_t a = t[c], b = t[(c + 1) % 3], o = t[(c + 2) % 3];
            const float *pa = roi->rest + 3 * a, *pb = roi->rest + 3 * b, *po = roi->rest + 3 * o;
            double e1[3], e2[3];
            for (int r = 0; r < 3; r++) {
                e1[r] = (double)pa[r] - po[r];
                e2[r] = (double)pb[r] - po[r];
            }
            double dot = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
            double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                            e1[0] * e2[1] - e1[1] * e2[0]};
            double len = sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
            /* Edge (a, b) is opposite corner o. */
            uint32_t ends[2] = {a, b};
            for (int s = 0; s < 2; s++) {
                uint32_t x = ends[s], y = ends[1 - s];
                if (roi->role[x] == MT_SOLVER_BOUNDARY)
                    continue;
                uint32_t slot = find_slot(roi, x, y);
                if (slot == NONE)
                    return mt_diag_set(
                        d, MT_ERR_INVALID,
                        "laplacian bind: face %u has edge (%u, %u) but %u is not in the "
                        "neighbour list of vertex %u",
                        f, x, y, y, x);
                if (len > 0.0)
                    cw[slot] += 0.5 * dot / len;
                else
                    bad[x] = 1; /* degenerate triangle: cot undefined */
            }
        }
    }
    return 0;
}

/* Builds the row blocks R_i (3 × 3m_i, stored as m_i 3×3 blocks, row-major)
 * for every non-boundary vertex; the ring of i is i followed by nbr(i). */
int laplacian__build_rows(lap_state_t *st, const mt_solver_roi_t *roi, double *rows, mt_diag_t *d)
{
    const uint32_t n = roi->n;
    uint32_t maxdeg = 0;
    for (uint32_t v = 0; v < n; v++)
        if (roi->nbr_offset[v + 1] - roi->nbr_offset[v] > maxdeg)
            maxdeg = roi->nbr_offset[v + 1] - roi->nbr_offset[v];
    size_t mmax = (size_t)maxdeg + 1;
    double *pts = malloc(3 * mmax * sizeof *pts);
    double *q = malloc(12 * mmax * sizeof *q);
    double *w = malloc(mmax * sizeof *w);
    double *cw = NULL;
    uint8_t *bad = NULL;
    int rc = 0;
    if (!pts || !q || !w) {
        rc = mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory");
        goto done;
    }
    if (st->opt.weights == MT_SOLVER_WEIGHTS_COTAN) {
        cw = calloc(roi->nbr_offset[n] ? roi->nbr_offset[n] : 1, sizeof *cw);
        bad = calloc(n, 1);
        if (!cw || !bad) {
            rc = mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory");
            goto done;
        }
        rc = cotan_slots(roi, cw, bad, d);
        if (rc)
            goto done;
    }
    for (uint32_t i = 0; i < n; i++) {
        if (st->boundary[i])
            continue;
        uint32_t b = roi->nbr_offset[i], deg = roi->nbr_offset[i + 1] - b;
        uint32_t m = deg + 1;
        const double *vi = st->rest + 3 * (size_t)i;
        /* Weights, normalised to sum 1 (uniform; cotangent falls back to
         * uniform where it is undefined or does not sum to a positive value). */
        int uniform = 1;
        if (cw && !bad[i]) {
            double sum = 0.0;
            for (uint32_t k = 0; k < deg; k++)
                sum += cw[b + k];
            if (sum > 0.0 && isfinite(sum)) {
                for (uint32_t k = 0; k < deg; k++)
                    w[k] = cw[b + k] / sum;
                uniform = 0;
            } else {
                st->cotan_fallbacks++;
            }
        } else if (cw) {
            st->cotan_fallbacks++;
        }
        if (uniform)
            for (uint32_t k = 0; k < deg; k++)
                w[k] = 1.0 / deg;
        double delta[3] = {vi[0], vi[1], vi[2]};
        memcpy(pts, vi, 3 * sizeof *pts);
        for (uint32_t k = 0; k < deg; k++) {
            const double *vj = st->rest + 3 * (size_t)roi->nbr[b + k];
            for (int r = 0; r < 3; r++) {
                delta[r] -= w[k] * vj[r];
                pts[3 * (k + 1) + r] = vj[r];
            }
        }
        int fit = laplacian_ring_fit(pts, m, q);
        if (fit < 0) {
            rc = mt_diag_set(d, MT_ERR_INVALID,
                             "laplacian bind: similarity fit of vertex %u failed", i);
            goto done;
        }
        if (fit == 1) {
            if (st->degenerate_rings++ == 0)
                st->first_degenerate = i;
        }
        /* F(δ) (eq 3.22): T δ = s δ + h × δ = F (s, h)ᵀ. */
        const double F[3][4] = {{delta[0], 0.0, delta[2], -delta[1]},
                                {delta[1], -delta[2], 0.0, delta[0]},
                                {delta[2], delta[1], -delta[0], 0.0}};
        size_t cols = 3 * (size_t)m;
        double *Ri = rows + 9 * ((size_t)b + i);
        for (uint32_t k = 0; k < m; k++) {
            double lk = k == 0 ? 1.0 : -w[k - 1]; /* L_i: δ_i = v_i − Σ w_ij v_j */
            for (int r = 0; r < 3; r++)
                for (int s = 0; s < 3; s++) {
                    double v = 0.0;
                    for (int p = 0; p < 4; p++)
                        v += F[r][p] * q[(size_t)p * cols + 3 * k + s];
                    Ri[9 * k + 3 * r + s] = v - (r == s ? lk : 0.0);
                }
        }
    }
done:
    free(pts);
    free(q);
    free(w);
    free(cw);
    free(bad);
    return rc;
}

/* Ring k of vertex i: k = 0 is i itself, k >= 1 its (k-1)-th neighbour. */
static inline uint32_t ring_at(const mt_solver_roi_t *roi, uint32_t i, uint32_t k)
{
    return k == 0 ? i : roi->nbr[roi->nbr_offset[i] + k - 1];
}

/* N = Σ_i R_iᵀ R_i as block CSR over the rows of non-boundary vertices: row
 * a gathers, for every ring (i, k) that contains a at position k, the blocks
 * R_ikᵀ R_il at columns ring(i)[l]. */
int laplacian__build_normal(lap_state_t *st, const mt_solver_roi_t *roi, const double *rows,
                            mt_diag_t *d)
{
    const uint32_t n = roi->n;
    int rc = 0;
    /* Incidence: for each vertex, the (row i, position k) pairs that contain it. */
    uint32_t *ioff = calloc((size_t)n + 1, sizeof *ioff);
    uint32_t *inc = NULL, *fill = NULL, *pos = NULL, *mark = NULL;
    st->np = calloc((size_t)n + 1, sizeof *st->np);
    if (!ioff || !st->np)
        goto nomem;
    size_t total = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (st->boundary[i])
            continue;
        uint32_t m = roi->nbr_offset[i + 1] - roi->nbr_offset[i] + 1;
        for (uint32_t k = 0; k < m; k++)
            ioff[ring_at(roi, i, k) + 1]++;
        total += m;
    }
    for (uint32_t v = 0; v < n; v++)
        ioff[v + 1] += ioff[v];
    inc = malloc((total ? total : 1) * 2 * sizeof *inc);
    fill = malloc(((size_t)n + 1) * sizeof *fill);
    pos = malloc((size_t)n * sizeof *pos);
    mark = malloc((size_t)n * sizeof *mark);
    if (!inc || !fill || !pos || !mark)
        goto nomem;
    memcpy(fill, ioff, ((size_t)n + 1) * sizeof *fill);
    for (uint32_t i = 0; i < n; i++) {
        if (st->boundary[i])
            continue;
        uint32_t m = roi->nbr_offset[i + 1] - roi->nbr_offset[i] + 1;
        for (uint32_t k = 0; k < m; k++) {
            uint32_t a = ring_at(roi, i, k);
            uint32_t s = fill[a]++;
            inc[2 * s] = i;
            inc[2 * s + 1] = k;
        }
    }
    /* Pattern: row a's columns are the union of the rings containing a. */
    for (uint32_t v = 0; v < n; v++)
        pos[v] = NONE;
    size_t nblocks = 0;
    for (uint32_t a = 0; a < n; a++) {
        if (!st->boundary[a]) {
            for (uint32_t s = ioff[a]; s < ioff[a + 1]; s++) {
                uint32_t i = inc[2 * s], m = roi->nbr_offset[i + 1] - roi->nbr_offset[i] + 1;
                for (uint32_t l = 0; l < m; l++) {
                    uint32_t bv = ring_at(roi, i, l);
                    if (pos[bv] != a) {
                        pos[bv] = a;
                        nblocks++;
                    }
                }
            }
        }
        if (nblocks > (size_t)INT32_MAX / 9) {
            rc = mt_diag_set(d, MT_ERR_LIMIT,
                             "laplacian bind: the ROI's normal matrix is too large");
            goto done;
        }
        st->np[a + 1] = (uint32_t)nblocks;
    }
    st->nj = malloc((nblocks ? nblocks : 1) * sizeof *st->nj);
    st->nv = calloc((nblocks ? nblocks : 1) * 9, sizeof *st->nv);
    if (!st->nj || !st->nv)
        goto nomem;
    for (uint32_t v = 0; v < n; v++)
        mark[v] = NONE;
    for (uint32_t a = 0; a < n; a++) {
        if (st->boundary[a])
            continue;
        uint32_t next = st->np[a];
        /* The row's columns, sorted ascending (the CSC given to CHOLMOD
         * needs ascending rows); then pos[] maps column -> slot. */
        for (uint32_t s = ioff[a]; s < ioff[a + 1]; s++) {
            uint32_t i = inc[2 * s], m = roi->nbr_offset[i + 1] - roi->nbr_offset[i] + 1;
            for (uint32_t l = 0; l < m; l++) {
                uint32_t bv = ring_at(roi, i, l);
                if (mark[bv] != a) {
                    mark[bv] = a;
                    /* insertion into the sorted row (rows hold ~20 columns) */
                    uint32_t at = next++;
                    while (at > st->np[a] && st->nj[at - 1] > bv) {
                        st->nj[at] = st->nj[at - 1];
                        at--;
                    }
                    st->nj[at] = bv;
                }
            }
        }
        for (uint32_t s = st->np[a]; s < next; s++)
            pos[st->nj[s]] = s;
        for (uint32_t s = ioff[a]; s < ioff[a + 1]; s++) {
            uint32_t i = inc[2 * s], k = inc[2 * s + 1];
            uint32_t b0 = roi->nbr_offset[i], m = roi->nbr_offset[i + 1] - b0 + 1;
            const double *Ri = rows + 9 * ((size_t)b0 + i);
            const double *Rk = Ri + 9 * k;
            for (uint32_t l = 0; l < m; l++) {
                const double *Rl = Ri + 9 * l;
                double *blk = st->nv + 9 * (size_t)pos[ring_at(roi, i, l)];
                /* blk += R_ikᵀ R_il */
                for (int r = 0; r < 3; r++)
                    for (int c = 0; c < 3; c++)
                        blk[3 * r + c] +=
                            Rk[r] * Rl[c] + Rk[3 + r] * Rl[3 + c] + Rk[6 + r] * Rl[6 + c];
            }
        }
    }
    goto done;
nomem:
    rc = mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory assembling the normal matrix");
done:
    free(ioff);
    free(inc);
    free(fill);
    free(pos);
    free(mark);
    return rc;
}

/* ------------------------------------------------------------ pinning check */

static uint32_t uf_find(uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

/* Refuses a system with an exact null space: each connected group of moving
 * unknowns (unknowns coupled through N) must touch constrained vertices that
 * span a plane, or a rigid rotation about their line (a translation, if none)
 * costs no energy. `pinned[v]` marks constrained vertices (including soft
 * handles); moving = non-boundary and not pinned. */
int laplacian__check_pinned(const lap_state_t *st, const uint8_t *pinned, mt_diag_t *d)
{
    const uint32_t n = st->n;
    uint32_t *parent = malloc((size_t)n * sizeof *parent);
    double *acc = calloc((size_t)n * 10, sizeof *acc); /* per root: W, Σp (3), Σppᵀ (6) */
    uint32_t *ref = malloc((size_t)n * sizeof *ref);
    int rc = 0;
    if (!parent || !acc || !ref) {
        rc = mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory");
        goto done;
    }
    for (uint32_t v = 0; v < n; v++) {
        parent[v] = v;
        ref[v] = NONE;
    }
    for (uint32_t a = 0; a < n; a++) {
        if (st->boundary[a] || pinned[a])
            continue;
        for (uint32_t s = st->np[a]; s < st->np[a + 1]; s++) {
            uint32_t b = st->nj[s];
            if (st->boundary[b] || pinned[b])
                continue;
            uint32_t ra = uf_find(parent, a), rb = uf_find(parent, b);
            if (ra != rb)
                parent[ra < rb ? rb : ra] = ra < rb ? ra : rb;
        }
    }
    /* Accumulate the constrained points touching each group, relative to the
     * group's first such point (no cancellation far from the origin). */
    for (uint32_t a = 0; a < n; a++) {
        if (st->boundary[a] || pinned[a])
            continue;
        uint32_t r = uf_find(parent, a);
        double *g = acc + 10 * (size_t)r;
        for (uint32_t s = st->np[a]; s < st->np[a + 1]; s++) {
            uint32_t c = st->nj[s];
            if (!(st->boundary[c] || pinned[c]))
                continue;
            if (ref[r] == NONE)
                ref[r] = c;
            const double *p0 = st->rest + 3 * (size_t)ref[r], *pc = st->rest + 3 * (size_t)c;
            double p[3] = {pc[0] - p0[0], pc[1] - p0[1], pc[2] - p0[2]};
            g[0] += 1.0;
            g[1] += p[0], g[2] += p[1], g[3] += p[2];
            g[4] += p[0] * p[0], g[5] += p[1] * p[1], g[6] += p[2] * p[2];
            g[7] += p[0] * p[1], g[8] += p[0] * p[2], g[9] += p[1] * p[2];
        }
    }
    for (uint32_t a = 0; a < n; a++) {
        if (st->boundary[a] || pinned[a] || uf_find(parent, a) != a)
            continue;
        const double *g = acc + 10 * (size_t)a;
        if (g[0] == 0.0) {
            rc =
                mt_diag_set(d, MT_ERR_INVALID,
                            "laplacian bind: ROI vertices around local vertex %u touch no BOUNDARY "
                            "or HANDLE vertex, so nothing holds them in place (the system is "
                            "singular); hint: give the region a boundary ring or a handle",
                            a);
            goto done;
        }
        double W = g[0], c[3] = {g[1] / W, g[2] / W, g[3] / W};
        double C[3][3] = {{g[4] - W * c[0] * c[0], g[7] - W * c[0] * c[1], g[8] - W * c[0] * c[2]},
                          {0, g[5] - W * c[1] * c[1], g[9] - W * c[1] * c[2]},
                          {0, 0, g[6] - W * c[2] * c[2]}};
        C[1][0] = C[0][1], C[2][0] = C[0][2], C[2][1] = C[1][2];
        double w[3], V[3][3];
        sym3_eigen(C, w, V);
        /* Inertia J = tr(C) I − C; collinear ⇔ λ_min(J) = tr(C) − λ_max(C) ≈ 0. */
        double tr = w[0] + w[1] + w[2], cmax = fmax(w[0], fmax(w[1], w[2]));
        if (!(tr - cmax > LAP_PIN_EIG_REL * 2.0 * tr)) {
            rc = mt_diag_set(
                d, MT_ERR_INVALID,
                "laplacian bind: ROI vertices around local vertex %u are held only by "
                "constrained vertices that lie on one line (or are fewer than three), so "
                "the region can rotate freely about it (the system is singular); hint: "
                "add boundary or handle vertices off that line",
                a);
            goto done;
        }
    }
done:
    free(parent);
    free(acc);
    free(ref);
    return rc;
}
