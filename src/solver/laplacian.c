/* The "laplacian" solver: Laplacian surface editing, implicit similarities (Sorkine 2004). */
#include "solver/laplacian.h"

#include "core/clock.h"
#include "solver/laplacian_internal.h"
#include "solver/solver_common.h"
#include "solver/sparse.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/*
 * The math (DESIGN §3.2-3.3, thesis §3.3.1 eqs 3.15-3.26, Sorkine et al. 2004)
 * ---------------------------------------------------------------------------
 * Every ROI vertex i that is not BOUNDARY (its 1-ring N(i) lies in the ROI)
 * contributes three energy rows
 *
 *     E_i(v') = T_i(v') δ_i − L(v')_i,      δ_i = L(v)_i = Σ_j w_ij (v_i − v_j)
 *
 * with normalised weights (Σ_j w_ij = 1: uniform 1/d_i, or cotangent). T_i is
 * the linearised similarity s I + [h]× fitted, in the least-squares sense, to
 * the map of the rest ring {v_k : k ∈ {i} ∪ N(i)} onto the new ring {v'_k},
 * WITH a translation t (DESIGN: the thesis drops it, which makes the result
 * depend on the origin): A_i stacks [P(v_k) | I3] (eq 3.18 plus the identity),
 * and (s, h, t) = (A_iᵀA_i)⁻¹A_iᵀ b_i (eq 3.21). In coordinates centred on the
 * ring's centroid the P columns are orthogonal to the I3 columns (Σ P(u_k) =
 * P(Σ u_k) = 0) and P(u)ᵀP(u) = diag(|u|², |u|²I − uuᵀ), so the 7×7 normal
 * equations split exactly into
 *
 *     s = Σ_k u_kᵀ b_k / Σ_k |u_k|²,      h = J⁻¹ Σ_k u_k × b_k,
 *     J = Σ_k (|u_k|² I − u_k u_kᵀ)       (the ring's inertia tensor),
 *
 * which is what laplacian_ring_fit computes (the same matrix as the dense
 * (A_iᵀA_i)⁻¹A_iᵀ, without forming it; the test compares the two).
 * T_i δ_i = F(δ_i) (s, h)ᵀ (eq 3.22), so each row block is linear in v':
 * R_i = F(δ_i) Q_i − L_i, a 3 × 3m_i matrix (eq 3.23-3.24), right-hand side 0.
 *
 * Rest positions are a zero of the energy (s = 1, h = 0 at rest, so
 * T_i δ_i = δ_i = L(v)_i), and so is every translation and every
 * infinitesimal similarity of the whole ROI. Hence:
 *   - the base solution (all handles at rest) is the rest shape, exactly;
 *   - the ROI is well posed only if the constrained vertices touching each
 *     connected group of unknowns are at least three non-collinear points
 *     (otherwise a rotation about their line costs nothing): checked before
 *     factoring, refused with a message.
 *
 * Normal equations. N = Σ_i R_iᵀR_i over all ROI vertices (block sparse,
 * 3×3 blocks on the 2-ring graph; never dense). Split the vertices into
 * unknowns U and constrained C: K = N_UU (SPD), and the minimiser is
 * K x_U = −N_UC x_C. Hard handles and the boundary are eliminated
 * (C = BOUNDARY ∪ HANDLE); soft handles stay unknowns with rows
 * w (x_c − (rest_c + t_h)), adding w² to K's diagonal and w² (rest + t) to
 * the right-hand side.
 *
 * Per frame (DESIGN §3.3). x_U is linear in the handle translations, and the
 * base is rest, so x_U = rest_U + Σ_h G_h t_h with the 3 response columns per
 * handle G_h = K⁻¹ (−N_{U,h} 1_h) (hard) or K⁻¹ (w² E_h) (soft), computed at
 * bind in one multi-right-hand-side solve. A frame is then a dense
 * (3 n_U) × (3 handles) product: no solve, no allocation.
 *
 * Prebinding and set_handles (DESIGN §3.3). A ROI bound without handles is
 * factored with only its boundary fixed: K = N_PP over P = FREE ∪ HANDLE
 * candidates, c = −N_PB rest_B. Handles added later are the constraints
 * C x = d (C selects the 3m coordinates of the m handle vertices,
 * d = rest_H + E t, E spreads each handle's t over its vertices). Hard:
 *     minimise ½ xᵀKx − cᵀx  subject to  C x = d.
 * KKT: K x + Cᵀλ = c, C x = d  ⇒  x = K⁻¹c − K⁻¹Cᵀ λ and
 * C K⁻¹c − S λ = d with the Schur complement S = C K⁻¹ Cᵀ (3m × 3m, SPD
 * because K⁻¹ is and C selects distinct coordinates), so
 *     x = y + W S⁻¹ (d − C y),     y = K⁻¹ c,  W = K⁻¹ Cᵀ.
 * Soft (weight w): x = (K + w² CᵀC)⁻¹ (c + w² Cᵀ d). By Woodbury,
 * (K + w²CᵀC)⁻¹ = K⁻¹ − W (I/w² + S)⁻¹ W ᵀ, and expanding,
 *     x = y + W (S + I/w²)⁻¹ (d − C y),
 * the same formula with M = S + I/w² in place of S (M → S as w → ∞).
 * Since y = rest_P (rest is a zero of the energy) and d − C y = E t,
 *     x = rest_P + K⁻¹ Cᵀ (M⁻¹ E) t   ⇒   G = K⁻¹ Cᵀ Z,  Z = M⁻¹ E.
 * Cost at grab time: S needs K⁻¹Cᵀ (3 solves per handle vertex, done in
 * chunks so memory stays O(n)), one dense Cholesky of M (written here), and
 * 3 more solves per handle for G. No refactorization.
 *
 * bind() with handles eliminates them directly (one factor over the FREE
 * vertices and 3 solves per handle: cheaper than factoring P and adding the
 * handles as 3m Schur columns). bind() with handle_count = 0 prebinds.
 * set_handles picks the cheaper of the two by flop count: the Schur path
 * costs 3(m + h) solves of ≈ 4 nnz(L) flops plus (3m)³/3, a direct factor
 * its factorization flops (+ ~25% analysis). Small handles (the usual touch:
 * a vertex and its neighbours) take the Schur path; a state bound with
 * handles then factors N_PP once and every later grab is Schur-only. A
 * handle set too big for it gets a direct factor while the prebound one is
 * kept aside (2× memory meanwhile), so the next small grab needs no
 * factorization again. A ROI whose boundary alone does not pin it cannot be
 * prebound: set_handles then refactors the direct system.
 *
 * Degenerate rings. A 1-ring whose points are collinear leaves the rotation
 * about its line undetermined: J is singular. We use the pseudo-inverse
 * (minimum-norm h: no rotation about that line), which keeps rest and
 * translations exact zeros of the energy; a ring collapsed to a point has
 * δ_i = 0, so its T_i term vanishes (Q = 0). Both are counted and reported in
 * laplacian_get_info's note; they never produce NaN. A system that is still
 * singular is refused: the pinning check above, CHOLMOD's positive-definite
 * test (the message names the vertex), and a pivot-ratio check.
 */

/* Benchmark knob (laplacian_set_sparse_options); zero = defaults. */
static sparse_options_t g_sparse_options;

/* ------------------------------------------------------------ dense Cholesky */

/* In-place Cholesky of the k×k column-major SPD matrix a (lower triangle
 * used and overwritten). Returns -1-j when the pivot of column j is not
 * positive relative to the largest diagonal entry, else 0. */
static int dense_cholesky(double *a, uint32_t k)
{
    double dmax = 0.0;
    for (uint32_t j = 0; j < k; j++)
        dmax = fmax(dmax, fabs(a[(size_t)j * k + j]));
    for (uint32_t j = 0; j < k; j++) {
        double *cj = a + (size_t)j * k;
        double s = cj[j];
        for (uint32_t p = 0; p < j; p++) {
            double l = a[(size_t)p * k + j];
            s -= l * l;
        }
        if (!(s > 1e-14 * dmax))
            return -1 - (int)j;
        double l = sqrt(s);
        cj[j] = l;
        for (uint32_t i = j + 1; i < k; i++) {
            double v = cj[i];
            for (uint32_t p = 0; p < j; p++)
                v -= a[(size_t)p * k + i] * a[(size_t)p * k + j];
            cj[i] = v / l;
        }
    }
    return 0;
}

/* Solves (L Lᵀ) x = b in place for one column, L from dense_cholesky. */
static void dense_cholesky_solve(const double *L, uint32_t k, double *x)
{
    for (uint32_t i = 0; i < k; i++) {
        double v = x[i];
        for (uint32_t p = 0; p < i; p++)
            v -= L[(size_t)p * k + i] * x[p];
        x[i] = v / L[(size_t)i * k + i];
    }
    for (uint32_t i = k; i-- > 0;) {
        double v = x[i];
        const double *ci = L + (size_t)i * k;
        for (uint32_t p = i + 1; p < k; p++)
            v -= ci[p] * x[p];
        x[i] = v / ci[i];
    }
}

/* ------------------------------------------------------------ factor */

static void free_factor(lap_state_t *st)
{
    sparse_factor_destroy(st->ctx, &st->factor);
    free(st->unk_vertex);
    free(st->bs_a);
    free(st->bs_b);
    st->unk_vertex = NULL;
    st->bs_a = st->bs_b = NULL;
    st->n_unk = 0;
    st->prebound = 0;
}

static void free_response(lap_state_t *st)
{
    free(st->hv);
    free(st->mchol);
    free(st->mv_vertex);
    free(st->mv_unk);
    free(st->G);
    free(st->tvec);
    free(st->bs_z);
    st->hv = NULL;
    st->mchol = NULL;
    st->mv_vertex = st->mv_unk = NULL;
    st->G = st->tvec = st->bs_z = NULL;
    st->m = st->mv_count = 0;
}

static inline int is_handle(const lap_state_t *st, uint32_t v)
{
    return st->handle_of[v] != NONE;
}

/* Factors K = N_UU (+ w² at soft handles) for the unknown set of the mode:
 * prebound: every non-boundary vertex; direct: the non-boundary vertices
 * that are not hard handles. */
/* The unknowns of a mode (prebound: every non-boundary vertex; direct: the
 * non-boundary vertices that are not hard handles) and their buffers, for
 * the factor about to be built or restored. */
static int set_unknowns(lap_state_t *st, int prebound, mt_diag_t *d)
{
    const uint32_t n = st->n;
    int soft = st->w2 > 0.0;
    uint32_t nu = 0;
    for (uint32_t v = 0; v < n; v++) {
        int unknown = !st->boundary[v] && (prebound || soft || !is_handle(st, v));
        st->unk[v] = unknown ? nu++ : NONE;
    }
    st->n_unk = nu;
    st->prebound = prebound;
    st->unk_vertex = malloc((nu ? nu : 1) * sizeof *st->unk_vertex);
    st->bs_a = malloc((nu ? 3 * (size_t)nu : 1) * sizeof *st->bs_a);
    st->bs_b = malloc((nu ? 3 * (size_t)nu : 1) * sizeof *st->bs_b);
    if (!st->unk_vertex || !st->bs_a || !st->bs_b)
        return mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory");
    for (uint32_t v = 0; v < n; v++)
        if (st->unk[v] != NONE)
            st->unk_vertex[st->unk[v]] = v;
    return 0;
}

static int factor_build(lap_state_t *st, int prebound, mt_diag_t *d)
{
    const uint32_t n = st->n;
    free_factor(st);
    int soft = st->w2 > 0.0;
    uint8_t *pinned = calloc(n, 1);
    if (!pinned)
        return mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory");
    for (uint32_t v = 0; v < n; v++)
        pinned[v] = st->boundary[v] || (!prebound && is_handle(st, v));
    int rc = set_unknowns(st, prebound, d);
    if (!rc)
        rc = laplacian__check_pinned(st, pinned, d);
    free(pinned);
    if (rc)
        return rc;
    const uint32_t nu = st->n_unk;
    if (nu == 0)
        return 0;

    /* K's lower triangle straight into CSC: column 3ub+c holds rows 3ua+r,
     * ua >= ub, taken from block row b (N(a,b)[r][c] = N(b,a)[c][r]); rows
     * come out ascending because block rows are sorted and unk[] is
     * increasing in the vertex id. */
    double t0 = mt_now();
    size_t count = 0;
    for (uint32_t b = 0; b < n; b++) {
        uint32_t ub = st->unk[b];
        if (ub == NONE)
            continue;
        for (uint32_t s = st->np[b]; s < st->np[b + 1]; s++) {
            uint32_t ua = st->unk[st->nj[s]];
            count += ua == NONE || ua < ub ? 0 : ua == ub ? 6 : 9;
        }
    }
    if (count > UINT32_MAX - 1) {
        return mt_diag_set(d, MT_ERR_LIMIT, "laplacian bind: %zu matrix entries exceed the limit",
                           count);
    }
    uint32_t *colptr = malloc((3 * (size_t)nu + 1) * sizeof *colptr);
    uint32_t *rowidx = malloc((count ? count : 1) * sizeof *rowidx);
    double *val = malloc((count ? count : 1) * sizeof *val);
    if (!colptr || !rowidx || !val) {
        free(colptr);
        free(rowidx);
        free(val);
        return mt_diag_set(d, MT_ERR_NOMEM, "laplacian bind: out of memory for %zu matrix entries",
                           count);
    }
    uint32_t at = 0;
    colptr[0] = 0;
    for (uint32_t b = 0; b < n; b++) {
        uint32_t ub = st->unk[b];
        if (ub == NONE)
            continue;
        for (uint32_t c = 0; c < 3; c++) {
            for (uint32_t s = st->np[b]; s < st->np[b + 1]; s++) {
                uint32_t a = st->nj[s], ua = st->unk[a];
                if (ua == NONE || ua < ub)
                    continue;
                const double *blk = st->nv + 9 * (size_t)s; /* N(b, a) */
                for (uint32_t r = ua == ub ? c : 0; r < 3; r++) {
                    double v = blk[3 * c + r];
                    /* Soft rows go into K only in the direct mode; prebound
                     * keeps K = N_PP and puts them in M = S + I/w². */
                    if (soft && !prebound && ua == ub && r == c && is_handle(st, a))
                        v += st->w2;
                    rowidx[at] = 3 * ua + r;
                    val[at++] = v;
                }
            }
            colptr[3 * ub + c + 1] = at;
        }
    }
    sparse_csc_t K = {.n = 3 * nu, .colptr = colptr, .rowidx = rowidx, .val = val};
    st->stats.seconds_assemble += mt_now() - t0;
    mt_diag_t fd = {{0}};
    rc = sparse_factor_create_csc(st->ctx, &K, &st->factor, &fd);
    free(colptr);
    free(rowidx);
    free(val);
    if (rc) {
        /* Name the ROI vertex behind a failing column ("column 1234"). */
        const char *p = strstr(fd.msg, "column ");
        long col = p ? strtol(p + 7, NULL, 10) : -1;
        if (col >= 0 && (uint64_t)col < 3 * (uint64_t)nu)
            return mt_diag_set(d, rc, "laplacian bind: ROI vertex %u (coordinate %c): %s",
                               st->unk_vertex[col / 3], "xyz"[col % 3], fd.msg);
        return mt_diag_set(d, rc, "laplacian bind: %s", fd.msg);
    }
    sparse_factor_info_t info;
    sparse_factor_get_info(st->factor, &info);
    st->stats.seconds_assemble += info.seconds_convert;
    st->stats.seconds_analyze += info.seconds_analyze;
    st->stats.seconds_factorize += info.seconds_factorize;
    st->stats.factor_nonzeros = info.nonzeros;
    if (!(info.rcond >= LAP_RCOND_MIN))
        return mt_diag_set(d, MT_ERR_RANGE,
                           "laplacian bind: the %u×%u system is numerically singular (pivot ratio "
                           "%.3g < %.0e); hint: a part of the ROI is barely constrained",
                           3 * nu, 3 * nu, info.rcond, LAP_RCOND_MIN);
    return 0;
}

/* ------------------------------------------------------------ response */

static int response_alloc(lap_state_t *st, mt_diag_t *d)
{
    const uint32_t n = st->n, h = st->handle_count;
    int hard = st->w2 == 0.0;
    uint32_t m = 0, mv = 0;
    for (uint32_t v = 0; v < n; v++) {
        m += is_handle(st, v);
        mv += st->unk[v] != NONE && !(hard && is_handle(st, v));
    }
    st->m = m;
    st->mv_count = mv;
    st->hv = malloc((m ? m : 1) * sizeof *st->hv);
    st->mv_vertex = malloc((mv ? mv : 1) * sizeof *st->mv_vertex);
    st->mv_unk = malloc((mv ? mv : 1) * sizeof *st->mv_unk);
    size_t gsize = (size_t)mv * 9 * h;
    st->G = malloc((gsize ? gsize : 1) * sizeof *st->G);
    st->tvec = malloc((h ? 3 * (size_t)h : 1) * sizeof *st->tvec);
    st->bs_z = malloc((m ? 3 * (size_t)m : 1) * sizeof *st->bs_z);
    if (!st->hv || !st->mv_vertex || !st->mv_unk || !st->G || !st->tvec || !st->bs_z)
        return mt_diag_set(d, MT_ERR_NOMEM, "laplacian: out of memory for the handle response");
    uint32_t q = 0, k = 0;
    for (uint32_t v = 0; v < n; v++) {
        if (is_handle(st, v))
            st->hv[q++] = v;
        if (st->unk[v] != NONE && !(hard && is_handle(st, v))) {
            st->mv_vertex[k] = v;
            st->mv_unk[k++] = st->unk[v];
        }
    }
    return 0;
}

/* Copies the solution columns X (3 n_unk × 3h, column-major) into G's rows. */
static void store_response(lap_state_t *st, const double *X)
{
    const size_t nr = 3 * (size_t)st->n_unk, nc = 3 * (size_t)st->handle_count;
    for (uint32_t k = 0; k < st->mv_count; k++) {
        size_t u = st->mv_unk[k];
        for (int r = 0; r < 3; r++)
            for (size_t c = 0; c < nc; c++)
                st->G[(3 * (size_t)k + r) * nc + c] = X[c * nr + 3 * u + r];
    }
}

/* Direct path: G_h = K⁻¹ (−N_{U,h} 1_h) for hard handles, K⁻¹ (w² E_h) soft. */
static int response_direct(lap_state_t *st, mt_diag_t *d)
{
    int rc = response_alloc(st, d);
    if (rc || st->handle_count == 0 || st->mv_count == 0)
        return rc;
    const size_t nr = 3 * (size_t)st->n_unk, nc = 3 * (size_t)st->handle_count;
    double *B = calloc(nr * nc, sizeof *B);
    if (!B)
        return mt_diag_set(d, MT_ERR_NOMEM, "laplacian: out of memory for the handle response");
    double t0 = mt_now();
    for (uint32_t a = 0; a < st->n; a++) {
        uint32_t ua = st->unk[a];
        if (ua == NONE)
            continue;
        if (st->w2 > 0.0) {
            if (is_handle(st, a))
                for (int r = 0; r < 3; r++)
                    B[(3 * (size_t)st->handle_of[a] + r) * nr + 3 * ua + r] = st->w2;
            continue;
        }
        for (uint32_t s = st->np[a]; s < st->np[a + 1]; s++) {
            uint32_t b = st->nj[s];
            if (!is_handle(st, b))
                continue;
            const double *blk = st->nv + 9 * (size_t)s;
            for (int dd = 0; dd < 3; dd++)
                for (int r = 0; r < 3; r++)
                    B[(3 * (size_t)st->handle_of[b] + dd) * nr + 3 * ua + r] -= blk[3 * r + dd];
        }
    }
    mt_diag_t sd = {{0}};
    rc = sparse_factor_solve(st->ctx, st->factor, B, B, (uint32_t)nc, &sd);
    if (rc)
        rc = mt_diag_set(d, rc, "laplacian: handle response: %s", sd.msg);
    else
        store_response(st, B);
    free(B);
    st->stats.seconds_response += mt_now() - t0;
    return rc;
}

/* Prebound path: S = C K⁻¹ Cᵀ in column chunks, M = S (+ I/w²), Z = M⁻¹E,
 * G = K⁻¹ Cᵀ Z (see the derivation at the top). */
static int response_schur(lap_state_t *st, mt_diag_t *d)
{
    int rc = response_alloc(st, d);
    if (rc || st->handle_count == 0)
        return rc;
    const uint32_t m = st->m, k3 = 3 * m;
    const size_t nr = 3 * (size_t)st->n_unk, nc = 3 * (size_t)st->handle_count;
    double t0 = mt_now();
    st->mchol = malloc((size_t)k3 * k3 * sizeof *st->mchol);
    uint32_t chunk = k3 < LAP_SCHUR_CHUNK ? k3 : LAP_SCHUR_CHUNK;
    size_t wcols = chunk > nc ? chunk : nc;
    double *B = malloc(nr * wcols * sizeof *B);
    double *Z = malloc((size_t)k3 * nc * sizeof *Z);
    if (!st->mchol || !B || !Z) {
        rc = mt_diag_set(d, MT_ERR_NOMEM, "laplacian: out of memory for the Schur complement");
        goto done;
    }
    mt_diag_t sd = {{0}};
    for (uint32_t j0 = 0; j0 < k3; j0 += chunk) {
        uint32_t w = k3 - j0 < chunk ? k3 - j0 : chunk;
        memset(B, 0, nr * w * sizeof *B);
        for (uint32_t j = 0; j < w; j++) {
            uint32_t col = j0 + j;
            B[(size_t)j * nr + 3 * (size_t)st->unk[st->hv[col / 3]] + col % 3] = 1.0;
        }
        rc = sparse_factor_solve(st->ctx, st->factor, B, B, w, &sd);
        if (rc) {
            rc = mt_diag_set(d, rc, "laplacian: Schur complement: %s", sd.msg);
            goto done;
        }
        for (uint32_t j = 0; j < w; j++)
            for (uint32_t i = 0; i < k3; i++)
                st->mchol[(size_t)(j0 + j) * k3 + i] =
                    B[(size_t)j * nr + 3 * (size_t)st->unk[st->hv[i / 3]] + i % 3];
    }
    /* Symmetrise (rounding) and add the soft term. */
    for (uint32_t j = 0; j < k3; j++) {
        for (uint32_t i = j + 1; i < k3; i++) {
            double v = 0.5 * (st->mchol[(size_t)j * k3 + i] + st->mchol[(size_t)i * k3 + j]);
            st->mchol[(size_t)j * k3 + i] = st->mchol[(size_t)i * k3 + j] = v;
        }
        if (st->w2 > 0.0)
            st->mchol[(size_t)j * k3 + j] += 1.0 / st->w2;
    }
    int bad = dense_cholesky(st->mchol, k3);
    if (bad) {
        uint32_t col = (uint32_t)(-bad - 1);
        rc = mt_diag_set(d, MT_ERR_RANGE,
                         "laplacian: the handle constraints are dependent at vertex %u (coordinate "
                         "%c): Schur complement not positive definite",
                         st->hv[col / 3], "xyz"[col % 3]);
        goto done;
    }
    /* Z = M⁻¹ E, column (h, dd) of E is 1 at every (q, dd) with q in handle h. */
    memset(Z, 0, (size_t)k3 * nc * sizeof *Z);
    for (uint32_t q = 0; q < m; q++)
        for (int dd = 0; dd < 3; dd++)
            Z[(3 * (size_t)st->handle_of[st->hv[q]] + dd) * k3 + 3 * q + dd] = 1.0;
    for (size_t c = 0; c < nc; c++)
        dense_cholesky_solve(st->mchol, k3, Z + c * k3);
    /* G = K⁻¹ (Cᵀ Z). */
    memset(B, 0, nr * nc * sizeof *B);
    for (size_t c = 0; c < nc; c++)
        for (uint32_t i = 0; i < k3; i++)
            B[c * nr + 3 * (size_t)st->unk[st->hv[i / 3]] + i % 3] = Z[c * k3 + i];
    rc = sparse_factor_solve(st->ctx, st->factor, B, B, (uint32_t)nc, &sd);
    if (rc) {
        rc = mt_diag_set(d, rc, "laplacian: handle response: %s", sd.msg);
        goto done;
    }
    store_response(st, B);
done:
    free(B);
    free(Z);
    st->stats.seconds_response += mt_now() - t0;
    return rc;
}

/* ------------------------------------------------------------ vtable */

static void state_free(lap_state_t *st)
{
    if (!st)
        return;
    free_response(st);
    free_factor(st);
    sparse_factor_destroy(st->ctx, &st->pre_factor);
    sparse_ctx_destroy(&st->ctx);
    free(st->rest_f);
    free(st->rest);
    free(st->boundary);
    free(st->handle_of);
    free(st->np);
    free(st->nj);
    free(st->nv);
    free(st->unk);
    free(st);
}

static void lap_release(void *state)
{
    state_free(state);
}

static void set_note(lap_state_t *st)
{
    st->note[0] = '\0';
    if (st->degenerate_rings)
        snprintf(st->note, sizeof st->note,
                 "%u vertex 1-ring(s) are collinear or collapsed (first: local vertex %u): their "
                 "rotation was regularised (minimum-norm)%s",
                 st->degenerate_rings, st->first_degenerate,
                 st->cotan_fallbacks ? "; some cotangent weights fell back to uniform" : "");
    else if (st->cotan_fallbacks)
        snprintf(st->note, sizeof st->note,
                 "%u vertices have undefined or non-positive cotangent weights: uniform weights "
                 "used there",
                 st->cotan_fallbacks);
}

/* Chooses the mode for the current handle set and builds factor + response. */
static int configure(lap_state_t *st, mt_diag_t *d)
{
    free_response(st);
    int rc;
    if (st->handle_count == 0) {
        rc = factor_build(st, 1, d);
        if (!rc)
            rc = response_schur(st, d);
    } else {
        rc = factor_build(st, 0, d);
        if (!rc)
            rc = response_direct(st, d);
    }
    return rc;
}

static int lap_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt_in, void **state,
                    char *err, size_t err_len)
{
    mt_diag_t d = {{0}};
    mt_solver_options_t opt;
    int rc = solver_bind_begin("laplacian", state, opt_in, &opt, err, err_len);
    if (rc)
        return rc;
    rc = laplacian__validate_roi(roi, &opt, &d);
    if (rc)
        return solver_error(err, err_len, &d, rc);
    const uint32_t n = roi->n;
    lap_state_t *st = calloc(1, sizeof *st);
    if (!st)
        return solver_fail(err, err_len, MT_ERR_NOMEM, "laplacian bind: out of memory");
    st->n = n;
    st->opt = opt;
    if (opt.soft_handles) {
        double w = opt.handle_weight > 0.0f ? opt.handle_weight : 100.0;
        st->w2 = w * w;
    }
    st->handle_count = roi->handle_count;
    st->first_degenerate = NONE;
    st->rest_f = malloc(3 * (size_t)n * sizeof *st->rest_f);
    st->rest = malloc(3 * (size_t)n * sizeof *st->rest);
    st->boundary = malloc(n);
    st->handle_of = malloc((size_t)n * sizeof *st->handle_of);
    st->unk = malloc((size_t)n * sizeof *st->unk);
    size_t nrows = (size_t)roi->nbr_offset[n] + n;
    double *rows = malloc(9 * nrows * sizeof *rows);
    if (!st->rest_f || !st->rest || !st->boundary || !st->handle_of || !st->unk || !rows) {
        rc = mt_diag_set(&d, MT_ERR_NOMEM, "laplacian bind: out of memory for a ROI of %u vertices",
                         n);
        goto fail;
    }
    memcpy(st->rest_f, roi->rest, 3 * (size_t)n * sizeof *st->rest_f);
    for (size_t k = 0; k < 3 * (size_t)n; k++)
        st->rest[k] = roi->rest[k];
    for (uint32_t v = 0; v < n; v++) {
        st->boundary[v] = roi->role[v] == MT_SOLVER_BOUNDARY;
        st->handle_of[v] = roi->handle_of ? roi->handle_of[v] : NONE;
    }
    rc = sparse_ctx_create(&st->ctx, &d);
    if (!rc) {
        /* Order the vertex graph, not the 3× larger scalar one (DESIGN §10). */
        sparse_options_t so = g_sparse_options;
        so.block = 3;
        rc = sparse_ctx_set_options(st->ctx, &so, &d);
    }
    if (rc)
        goto fail;

    double t0 = mt_now();
    rc = laplacian__build_rows(st, roi, rows, &d);
    if (!rc)
        rc = laplacian__build_normal(st, roi, rows, &d);
    st->stats.seconds_assemble += mt_now() - t0;
    free(rows);
    rows = NULL;
    if (rc)
        goto fail;
    set_note(st);
    rc = configure(st, &d);
    if (rc)
        goto fail;
    *state = st;
    return 0;
fail:
    free(rows);
    state_free(st);
    return solver_error(err, err_len, &d, rc);
}

static int lap_set_handles(void *state, const uint32_t *handle_of, uint32_t handle_count, char *err,
                           size_t err_len)
{
    mt_diag_t d = {{0}};
    lap_state_t *st = state;
    if (!st)
        return solver_fail(err, err_len, MT_ERR_INVALID, "laplacian set_handles: NULL state");
    if (handle_count && !handle_of)
        return solver_fail(err, err_len, MT_ERR_INVALID,
                           "laplacian set_handles: %u handles but handle_of is NULL", handle_count);
    uint32_t *seen = calloc(handle_count ? handle_count : 1, sizeof *seen);
    if (!seen)
        return solver_fail(err, err_len, MT_ERR_NOMEM, "laplacian set_handles: out of memory");
    int rc = 0;
    for (uint32_t v = 0; v < st->n && handle_of; v++) {
        uint32_t h = handle_of[v];
        if (h == NONE)
            continue;
        if (h >= handle_count) {
            rc = mt_diag_set(&d, MT_ERR_INVALID,
                             "laplacian set_handles: vertex %u has handle %u (expected < %u or "
                             "UINT32_MAX)",
                             v, h, handle_count);
            break;
        }
        if (st->boundary[v]) {
            rc = mt_diag_set(&d, MT_ERR_INVALID,
                             "laplacian set_handles: vertex %u is BOUNDARY and cannot become a "
                             "handle (bind the ROI again)",
                             v);
            break;
        }
        seen[h]++;
    }
    for (uint32_t h = 0; !rc && h < handle_count; h++)
        if (!seen[h])
            rc = mt_diag_set(&d, MT_ERR_INVALID, "laplacian set_handles: handle %u has no vertex",
                             h);
    free(seen);
    if (rc)
        return solver_error(err, err_len, &d, rc);

    for (uint32_t v = 0; v < st->n; v++)
        st->handle_of[v] = handle_of ? handle_of[v] : NONE;
    st->handle_count = handle_count;
    st->stats.seconds_assemble = st->stats.seconds_analyze = 0.0;
    st->stats.seconds_factorize = st->stats.seconds_response = 0.0;
    st->refactored = 0;
    free_response(st);

    uint32_t m = 0;
    for (uint32_t v = 0; v < st->n; v++)
        m += st->handle_of[v] != NONE;
    /* Schur or refactor? The Schur path costs 3(m + h) solves (≈ 4 nnz(L)
     * flops each) and a (3m)³/3 dense Cholesky; a direct factorization costs
     * its flops plus about a quarter for the analysis. The prebound factor's
     * numbers are used when there is one, else the current (similar) one's. */
    sparse_factor_info_t fi;
    sparse_factor_get_info(st->prebound     ? st->factor
                           : st->pre_factor ? st->pre_factor
                                            : st->factor,
                           &fi);
    double km = 3.0 * m;
    double schur_cost = (km + 3.0 * handle_count) * 4.0 * (double)fi.nonzeros + km * km * km / 3.0;
    double refactor_cost = 1.25 * fi.flops + 3.0 * handle_count * 4.0 * (double)fi.nonzeros;
    int use_schur =
        m <= LAP_MAX_SCHUR_VERTICES && (fi.nonzeros == 0 || schur_cost <= refactor_cost);
    if (use_schur && st->prebound) {
        rc = response_schur(st, &d);
    } else if (use_schur && st->pre_factor) {
        /* Back to the kept prebound factor: no factorization. */
        free_factor(st);
        st->factor = st->pre_factor;
        st->pre_factor = NULL;
        rc = set_unknowns(st, 1, &d);
        if (!rc)
            rc = response_schur(st, &d);
    } else if (use_schur) {
        /* Factor with only the boundary fixed, once (later grabs are
         * Schur-only); if the boundary alone does not pin the ROI, factor
         * the direct system for these handles. */
        st->refactored = 1;
        mt_diag_t pd = {{0}};
        rc = factor_build(st, 1, &pd);
        if (rc == 0)
            rc = response_schur(st, &d);
        else if (rc == MT_ERR_INVALID || rc == MT_ERR_RANGE)
            rc = configure(st, &d);
        else
            d = pd;
    } else {
        /* Too many handle vertices for the Schur path: a direct factor for
         * this handle set, keeping the prebound one aside. */
        st->refactored = 1;
        if (st->prebound && !st->pre_factor) {
            st->pre_factor = st->factor;
            st->factor = NULL;
        }
        rc = configure(st, &d);
    }
    if (rc) {
        /* Leave a consistent, inert state: no handles, solve gives rest. */
        free_response(st);
        st->handle_count = 0;
        for (uint32_t v = 0; v < st->n; v++)
            st->handle_of[v] = NONE;
        (void)response_alloc(st, NULL);
        return solver_error(err, err_len, &d, rc);
    }
    return 0;
}

static inline int hard_handle(const lap_state_t *st, uint32_t v)
{
    return st->w2 == 0.0 && st->handle_of[v] != NONE;
}

static int check_t(const lap_state_t *st, const float *t, mt_diag_t *d)
{
    if (st->handle_count && !t)
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian solve: NULL translations for %u handles",
                           st->handle_count);
    for (uint32_t k = 0; k < 3 * st->handle_count; k++)
        if (!isfinite(t[k]))
            return mt_diag_set(d, MT_ERR_INVALID,
                               "laplacian solve: translation of handle %u is not finite", k / 3);
    return 0;
}

static int lap_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    lap_state_t *st = state;
    mt_diag_t d = {{0}};
    int rc = solver_check_solve("laplacian", st, st ? st->handle_count : 0, t, out, err, err_len);
    if (rc)
        return rc;
    rc = check_t(st, t, &d);
    if (rc)
        return solver_error(err, err_len, &d, rc);
    const uint32_t nc = 3 * st->handle_count;
    for (uint32_t c = 0; c < nc; c++)
        st->tvec[c] = t[c];
    memcpy(out, st->rest_f, 3 * (size_t)st->n * sizeof *out);
    if (nc == 0)
        return 0;
    const double *tv = st->tvec;
    for (uint32_t k = 0; k < st->mv_count; k++) {
        uint32_t v = st->mv_vertex[k];
        const double *g = st->G + 3 * (size_t)k * nc;
        for (int r = 0; r < 3; r++, g += nc) {
            double s = st->rest[3 * (size_t)v + r];
            for (uint32_t c = 0; c < nc; c++)
                s += g[c] * tv[c];
            out[3 * (size_t)v + r] = (float)s;
        }
    }
    for (uint32_t q = 0; q < st->m; q++) {
        uint32_t v = st->hv[q];
        if (!hard_handle(st, v))
            continue;
        const double *th = tv + 3 * (size_t)st->handle_of[v];
        for (int r = 0; r < 3; r++)
            out[3 * (size_t)v + r] = (float)(st->rest[3 * (size_t)v + r] + th[r]);
    }
    return 0;
}

/* Back substitution from scratch. On entry `out` (n×3) holds the target of
 * every constrained vertex (boundary; handles); on exit the solution: the
 * right-hand side from the constraints, then K x = rhs (direct), or
 * y = K⁻¹c, z = M⁻¹(d − C y), x = y + K⁻¹Cᵀz (prebound). Hard handles stay
 * exactly on their targets. */
static int backsub_core(lap_state_t *st, double *out, mt_diag_t *d)
{
    const uint32_t n = st->n;
    if (st->n_unk == 0)
        return 0;
    if (!st->factor)
        return mt_diag_set(d, MT_ERR_USAGE,
                           "laplacian back substitution: the state has no factor "
                           "(its last bind or set_handles failed)");
    double *rhs = st->bs_a, *x = st->bs_b;
    memset(rhs, 0, 3 * (size_t)st->n_unk * sizeof *rhs);
    /* rhs = −N_UC x_C (in prebound and soft modes handles are unknowns). */
    for (uint32_t a = 0; a < n; a++) {
        uint32_t ua = st->unk[a];
        if (ua == NONE)
            continue;
        for (uint32_t s = st->np[a]; s < st->np[a + 1]; s++) {
            uint32_t b = st->nj[s];
            if (st->unk[b] != NONE)
                continue;
            const double *blk = st->nv + 9 * (size_t)s, *xb = out + 3 * (size_t)b;
            for (int r = 0; r < 3; r++)
                rhs[3 * (size_t)ua + r] -=
                    blk[3 * r] * xb[0] + blk[3 * r + 1] * xb[1] + blk[3 * r + 2] * xb[2];
        }
        if (!st->prebound && st->w2 > 0.0 && st->handle_of[a] != NONE)
            for (int r = 0; r < 3; r++)
                rhs[3 * (size_t)ua + r] += st->w2 * out[3 * (size_t)a + r];
    }
    mt_diag_t sd = {{0}};
    int rc = sparse_factor_solve(st->ctx, st->factor, rhs, x, 1, &sd);
    if (rc)
        return mt_diag_set(d, rc, "laplacian back substitution: %s", sd.msg);
    if (st->prebound && st->m) {
        /* z = M⁻¹ (d − C y); then x += K⁻¹ Cᵀ z. */
        double *z = st->bs_z;
        for (uint32_t q = 0; q < st->m; q++) {
            uint32_t v = st->hv[q], u = st->unk[v];
            for (int r = 0; r < 3; r++)
                z[3 * q + r] = out[3 * (size_t)v + r] - x[3 * (size_t)u + r];
        }
        dense_cholesky_solve(st->mchol, 3 * st->m, z);
        memset(rhs, 0, 3 * (size_t)st->n_unk * sizeof *rhs);
        for (uint32_t q = 0; q < st->m; q++)
            for (int r = 0; r < 3; r++)
                rhs[3 * (size_t)st->unk[st->hv[q]] + r] = z[3 * q + r];
        rc = sparse_factor_solve(st->ctx, st->factor, rhs, rhs, 1, &sd);
        if (rc)
            return mt_diag_set(d, rc, "laplacian back substitution: %s", sd.msg);
        for (size_t k = 0; k < 3 * (size_t)st->n_unk; k++)
            x[k] += rhs[k];
    }
    for (uint32_t u = 0; u < st->n_unk; u++) {
        uint32_t v = st->unk_vertex[u];
        if (hard_handle(st, v))
            continue; /* exactly on target, as in the response path */
        for (int r = 0; r < 3; r++)
            out[3 * (size_t)v + r] = x[3 * (size_t)u + r];
    }
    return 0;
}

int laplacian_solve_targets_d(void *state, const double *targets, double *out, mt_diag_t *d)
{
    lap_state_t *st = state;
    if (!st || !targets || !out)
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian_solve_targets_d: NULL argument");
    for (uint32_t v = 0; v < st->n; v++) {
        int constrained = st->boundary[v] || st->handle_of[v] != NONE;
        for (int r = 0; r < 3; r++) {
            double x = targets[3 * (size_t)v + r];
            if (constrained && !isfinite(x))
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "laplacian_solve_targets_d: target of vertex %u is not finite",
                                   v);
            out[3 * (size_t)v + r] = constrained ? x : st->rest[3 * (size_t)v + r];
        }
    }
    return backsub_core(st, out, d);
}

int laplacian_solve_d(void *state, const double *t, double *out, int path, mt_diag_t *d)
{
    lap_state_t *st = state;
    if (!st || !out || (st->handle_count && !t))
        return mt_diag_set(d, MT_ERR_INVALID, "laplacian_solve_d: NULL argument");
    if (path != LAPLACIAN_PATH_RESPONSE && path != LAPLACIAN_PATH_BACKSUB)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "laplacian_solve_d: path %d (expected 0 response or 1 "
                           "back substitution)",
                           path);
    const uint32_t nc = 3 * st->handle_count;
    for (uint32_t c = 0; c < nc; c++)
        if (!isfinite(t[c]))
            return mt_diag_set(d, MT_ERR_INVALID,
                               "laplacian_solve_d: translation of handle %u is not finite", c / 3);
    if (path == LAPLACIAN_PATH_BACKSUB) {
        for (size_t k = 0; k < 3 * (size_t)st->n; k++)
            out[k] = st->rest[k];
        for (uint32_t q = 0; q < st->m; q++)
            for (int r = 0; r < 3; r++)
                out[3 * (size_t)st->hv[q] + r] += t[3 * (size_t)st->handle_of[st->hv[q]] + r];
        return backsub_core(st, out, d);
    }
    for (size_t k = 0; k < 3 * (size_t)st->n; k++)
        out[k] = st->rest[k];
    for (uint32_t k = 0; k < st->mv_count && nc; k++) {
        uint32_t v = st->mv_vertex[k];
        const double *g = st->G + 3 * (size_t)k * nc;
        for (int r = 0; r < 3; r++, g += nc)
            for (uint32_t c = 0; c < nc; c++)
                out[3 * (size_t)v + r] += g[c] * t[c];
    }
    for (uint32_t q = 0; q < st->m; q++) {
        uint32_t v = st->hv[q];
        if (hard_handle(st, v))
            for (int r = 0; r < 3; r++)
                out[3 * (size_t)v + r] =
                    st->rest[3 * (size_t)v + r] + t[3 * (size_t)st->handle_of[v] + r];
    }
    return 0;
}

void laplacian_get_info(const void *state, laplacian_info_t *out)
{
    if (!out)
        return;
    memset(out, 0, sizeof *out);
    out->first_degenerate = NONE;
    out->factor_ordering = "none";
    const lap_state_t *st = state;
    if (!st)
        return;
    out->unknowns = st->n_unk;
    out->handle_vertices = st->m;
    out->degenerate_rings = st->degenerate_rings;
    out->first_degenerate = st->first_degenerate;
    out->prebound = st->prebound;
    out->refactored = st->refactored;
    snprintf(out->note, sizeof out->note, "%s", st->note);
    sparse_factor_info_t fi;
    sparse_factor_get_info(st->factor, &fi);
    out->factor_flops = fi.flops;
    out->factor_rcond = fi.rcond;
    out->factor_supernodal = fi.supernodal;
    out->factor_ordering = fi.ordering;
}

static void lap_stats(const void *state, mt_solver_stats_t *out)
{
    const lap_state_t *st = state;
    solver_copy_out(out, st ? &st->stats : NULL, sizeof *out);
    if (out)
        out->iterations_run = 0; /* direct: no iterations */
}

static const mt_solver_vtable_t laplacian_vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION,
    .name = "laplacian",
    .description = "Laplacian surface editing with implicit similarity transforms (Sorkine et al. "
                   "2004; the thesis' solver)",
    .bind = lap_bind,
    .solve = lap_solve,
    .set_handles = lap_set_handles,
    .stats = lap_stats,
    .release = lap_release,
};

const mt_solver_vtable_t *solver_laplacian(void)
{
    return &laplacian_vtable;
}

int laplacian_set_sparse_options(uint32_t ordering, uint32_t kind)
{
    if (ordering >= SPARSE_ORDER_COUNT || kind > SPARSE_KIND_SUPERNODAL)
        return MT_ERR_INVALID;
    g_sparse_options.ordering = ordering;
    g_sparse_options.kind = kind;
    return 0;
}
