/* Cotangent weights and the per-coordinate Laplacian (shared by arap and laplacian-rot). */
#include "core/sort.h"
#include "solver/cotan.h"

#include "core/clock.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Largest ROI accepted: keeps 3n and the CSR offsets far inside uint32. */
#define LAP_MAX_VERTICES (1u << 26)

/* Position of `j` in the sorted CSR row of `i`, or UINT32_MAX. */
static uint32_t csr_find(const uint32_t *off, const uint32_t *nbr, uint32_t i, uint32_t j)
{
    return sort_find_u32(nbr, off[i], off[i + 1], j);
}

/* The same by a forward scan: a mesh row holds about six entries, where the
 * scan's loop of a compare and an increment costs fewer instructions than the
 * binary search's halvings (its row lookups were a quarter of the weights at
 * ROI 10k). */
static inline uint32_t row_scan(const uint32_t *off, const uint32_t *nbr, uint32_t i, uint32_t j)
{
    uint32_t k = off[i], end = off[i + 1];
    while (k < end && nbr[k] < j)
        k++;
    return k < end && nbr[k] == j ? k : UINT32_MAX;
}

/* Corner a of a face (pb, pq the next corners): half its cotangent added to
 * the edge (i, j) = (c[b], c[q]) opposite it, both directions; kij is the
 * entry of i→j (UINT32_MAX: absent). Returns 1 for an edge the CSR lacks. */
static inline uint32_t corner_add(const mt_solver_roi_t *roi, const uint32_t *rev, double *w_out, const double *pa,
                                  const double *pb, const double *pq, double area2, uint32_t kij, uint32_t i,
                                  uint32_t j)
{
    double dot = (pb[0] - pa[0]) * (pq[0] - pa[0]) + (pb[1] - pa[1]) * (pq[1] - pa[1]) +
                 (pb[2] - pa[2]) * (pq[2] - pa[2]);
    double half_cot = 0.5 * dot / area2;
    uint32_t kji = rev && kij != UINT32_MAX ? rev[kij] : row_scan(roi->nbr_offset, roi->nbr, j, i);
    if (kij == UINT32_MAX || kji == UINT32_MAX)
        return 1;
    w_out[kij] += half_cot;
    w_out[kji] += half_cot;
    return 0;
}

/* cotan_weights, with the reverse of each CSR entry when the caller has it
 * (lap_system_bind: half the row searches). With `slot_out` / `area2_out`
 * (cotan kind only) it also keeps what it found per ROI face for the later
 * passes of a bind over the same faces (lap_system_t.face_slot, face_area2). */
static int weights_with_rev(const mt_solver_roi_t *roi, uint32_t kind, const uint32_t *rev,
                            double *w_out, cotan_weight_info_t *info, uint32_t *slot_out, double *area2_out)
{
    cotan_weight_info_t in = {0};
    uint32_t n = roi->n, m = roi->nbr_offset[n];
    if (kind != MT_SOLVER_WEIGHTS_UNIFORM && kind != MT_SOLVER_WEIGHTS_COTAN)
        return MT_ERR_INVALID;
    if (kind == MT_SOLVER_WEIGHTS_UNIFORM) {
        for (uint32_t k = 0; k < m; k++)
            w_out[k] = 1.0;
        if (info)
            *info = in;
        return 0;
    }
    for (uint32_t k = 0; k < m; k++)
        w_out[k] = 0.0;
    for (uint32_t f = 0; f < roi->face_count; f++) {
        const uint32_t *c = roi->faces + 3 * f;
        if (slot_out)
            slot_out[3 * (size_t)f] = slot_out[3 * (size_t)f + 1] = slot_out[3 * (size_t)f + 2] = UINT32_MAX;
        if (area2_out)
            area2_out[f] = NAN;
        if (c[0] >= n || c[1] >= n || c[2] >= n || c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) {
            in.degenerate_faces++;
            continue;
        }
        /* The directed edges c0→c1, c1→c2, c2→c0; corner a's edge is the one
         * after it (c[a+1]→c[a+2]). */
        const uint32_t fk[3] = {row_scan(roi->nbr_offset, roi->nbr, c[0], c[1]),
                                row_scan(roi->nbr_offset, roi->nbr, c[1], c[2]),
                                row_scan(roi->nbr_offset, roi->nbr, c[2], c[0])};
        if (slot_out)
            memcpy(slot_out + 3 * (size_t)f, fk, sizeof fk);
        /* Written out per corner (the loops over a with (a + 1) % 3 stayed
         * loops at -O2: a tenth of the bind at ROI 10k); the same operations
         * in the same order as the loops were, so the same bits. */
        const double p0[3] = {roi->rest[3 * c[0]], roi->rest[3 * c[0] + 1], roi->rest[3 * c[0] + 2]};
        const double p1[3] = {roi->rest[3 * c[1]], roi->rest[3 * c[1] + 1], roi->rest[3 * c[1] + 2]};
        const double p2[3] = {roi->rest[3 * c[2]], roi->rest[3 * c[2] + 1], roi->rest[3 * c[2] + 2]};
        /* e_a = the edge opposite corner a: p[a+2] - p[a+1] */
        const double e0[3] = {p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]};
        const double e1[3] = {p0[0] - p2[0], p0[1] - p2[1], p0[2] - p2[2]};
        const double e2[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
        double l0 = e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2];
        double l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
        double l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
        double cx = e1[1] * e2[2] - e1[2] * e2[1];
        double cy = e1[2] * e2[0] - e1[0] * e2[2];
        double cz = e1[0] * e2[1] - e1[1] * e2[0];
        double area2 = sqrt(cx * cx + cy * cy + cz * cz); /* twice the area */
        if (area2_out)
            area2_out[f] = area2;
        /* Plain compares, not fmax calls: a NaN length comes only from a
         * NaN corner, which makes area2 NaN too, so the test below drops the
         * face either way. */
        double lmax2 = l1 > l2 ? l1 : l2;
        lmax2 = l0 > lmax2 ? l0 : lmax2;
        if (!isfinite(area2) || !isfinite(lmax2) || !(area2 > COTAN_DEGENERATE * lmax2)) {
            in.degenerate_faces++;
            continue;
        }
        /* Corner a sits between edges e[b] and e[q] (pointing away from and
         * towards it): cot a = (u·v)/|u×v| with u = p[b]-p[a], v = p[q]-p[a],
         * and |u×v| is twice the area for every corner. Corners 0, 1, 2 in
         * order, written out (as a loop it was a tenth of the weights). */
        in.unmatched_face_edges += corner_add(roi, rev, w_out, p0, p1, p2, area2, fk[1], c[1], c[2]);
        in.unmatched_face_edges += corner_add(roi, rev, w_out, p1, p2, p0, area2, fk[2], c[2], c[0]);
        in.unmatched_face_edges += corner_add(roi, rev, w_out, p2, p0, p1, area2, fk[0], c[0], c[1]);
    }
    /* An edge without a face keeps 0 and is raised like a negative one; so
     * is the diagonal of a split axis-aligned square (two right angles). */
    for (uint32_t k = 0; k < m; k++) {
        double w = w_out[k];
        if (!(w >= COTAN_WEIGHT_MIN)) { /* also catches NaN, which cannot occur here */
            w_out[k] = COTAN_WEIGHT_MIN;
            in.clamped_low++;
        } else if (w > COTAN_WEIGHT_MAX) {
            w_out[k] = COTAN_WEIGHT_MAX;
            in.clamped_high++;
        }
    }
    /* Each undirected edge is counted twice above (ij and ji). */
    in.clamped_low /= 2;
    in.clamped_high /= 2;
    if (info)
        *info = in;
    return 0;
}

int cotan_weights(const mt_solver_roi_t *roi, uint32_t kind, double *w_out,
                  cotan_weight_info_t *info)
{
    return weights_with_rev(roi, kind, NULL, w_out, info, NULL, NULL);
}

void lap_system_free(lap_system_t *s)
{
    if (!s)
        return;
    if (s->ctx) {
        sparse_factor_destroy(s->ctx, &s->factor);
        sparse_ctx_destroy(&s->ctx);
    }
    free(s->nbr_offset);
    free(s->nbr);
    free(s->rev);
    free(s->w);
    free(s->role);
    free(s->handle_of);
    free(s->free_index);
    free(s->free_vertex);
    free(s->rest_f);
    free(s->rest);
    lap_system_free_faces(s);
    memset(s, 0, sizeof *s);
}

void lap_system_free_faces(lap_system_t *s)
{
    free(s->face_slot);
    free(s->face_area2);
    s->face_slot = NULL;
    s->face_area2 = NULL;
    s->face_count = 0;
}

/* The CSR offsets, before anything is sized from them. */
static int check_offsets(const mt_solver_roi_t *roi, mt_diag_t *d)
{
    uint32_t n = roi->n;
    const uint32_t *off = roi->nbr_offset;
    if (off[0] != 0)
        return mt_diag_set(d, MT_ERR_INVALID, "roi.nbr_offset[0] is %u, expected 0", off[0]);
    for (uint32_t i = 0; i < n; i++) {
        if (off[i + 1] < off[i])
            return mt_diag_set(d, MT_ERR_INVALID,
                               "roi.nbr_offset decreases at vertex %u (%u -> %u)", i, off[i],
                               off[i + 1]);
        if (off[i + 1] - off[i] > n)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "roi.nbr_offset: vertex %u has %u neighbours in a ROI of %u", i,
                               off[i + 1] - off[i], n);
    }
    if (off[n] > 0 && !roi->nbr)
        return mt_diag_set(d, MT_ERR_INVALID, "roi.nbr is NULL with %u CSR entries", off[n]);
    return 0;
}

/* The rest of the structural checks; fills s->rev on the way. */
static int check_roi(const mt_solver_roi_t *roi, lap_system_t *s, mt_diag_t *d)
{
    uint32_t n = roi->n;
    const uint32_t *off = roi->nbr_offset;
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t k = off[i]; k < off[i + 1]; k++) {
            uint32_t j = roi->nbr[k];
            if (j >= n)
                return mt_diag_set(d, MT_ERR_RANGE,
                                   "roi.nbr: neighbour %u of vertex %u is out of range (n = %u)", j,
                                   i, n);
            if (j == i)
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "roi.nbr: vertex %u lists itself as a neighbour", i);
            if (k > off[i] && roi->nbr[k - 1] >= j)
                return mt_diag_set(
                    d, MT_ERR_INVALID,
                    "roi.nbr: neighbours of vertex %u are not sorted and unique (%u then %u)", i,
                    roi->nbr[k - 1], j);
        }
    /* The reverse of each entry by a cursor per row: rows are visited in
     * ascending i and sorted, so in a symmetric CSR the entry for i in row j
     * is the next one not yet taken there (a transpose, O(m); one binary
     * search per entry was a tenth of the bind at ROI 10k). Where the
     * cursor misses, the binary search decides, so an asymmetric ROI gets
     * the same message. s->free_index, filled after these checks, holds the
     * cursors. */
    uint32_t *cursor = s->free_index;
    memcpy(cursor, off, sizeof(uint32_t) * n);
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t k = off[i]; k < off[i + 1]; k++) {
            uint32_t j = roi->nbr[k], r = cursor[j];
            if (r < off[j + 1] && roi->nbr[r] == i)
                cursor[j]++;
            else
                r = csr_find(off, roi->nbr, j, i);
            if (r == UINT32_MAX)
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "roi.nbr is not symmetric: %u lists %u but %u does not list %u",
                                   i, j, j, i);
            s->rev[k] = r;
        }
    for (uint32_t i = 0; i < n; i++) {
        uint8_t r = roi->role[i];
        if (r > MT_SOLVER_HANDLE)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "roi.role[%u] = %u is not FREE, BOUNDARY or HANDLE", i, r);
        if (r == MT_SOLVER_HANDLE && roi->handle_of[i] >= roi->handle_count)
            return mt_diag_set(d, MT_ERR_RANGE, "roi.handle_of[%u] = %u, but handle_count is %u", i,
                               roi->handle_of[i], roi->handle_count);
        const float *p = roi->rest + 3 * (size_t)i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return mt_diag_set(d, MT_ERR_INVALID, "roi.rest: vertex %u has a non-finite coordinate", i);
    }
    if (roi->face_count > 0 && !roi->faces)
        return mt_diag_set(d, MT_ERR_INVALID, "roi.faces is NULL with face_count %u",
                           roi->face_count);
    return 0;
}

/* Every FREE vertex must reach a constrained one through edges, otherwise
 * L_FF is singular (a free island floats). Breadth-first search from all
 * constrained vertices at once; `queue` has room for n ids. */
static int check_pinned(const lap_system_t *s, uint32_t *queue, uint8_t *seen, mt_diag_t *d)
{
    uint32_t head = 0, tail = 0;
    for (uint32_t i = 0; i < s->n; i++) {
        seen[i] = s->role[i] != MT_SOLVER_FREE;
        if (seen[i])
            queue[tail++] = i;
    }
    while (head < tail) {
        uint32_t i = queue[head++];
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            if (!seen[j])
                seen[j] = 1, queue[tail++] = j;
        }
    }
    if (tail == s->n)
        return 0;
    uint32_t first = UINT32_MAX;
    for (uint32_t i = 0; i < s->n && first == UINT32_MAX; i++)
        if (!seen[i])
            first = i;
    return mt_diag_set(
        d, MT_ERR_INVALID,
        "%u free vertices (the first is %u) are not connected to any BOUNDARY or HANDLE vertex: "
        "nothing holds them, the system is singular (add a constraint to that piece)",
        s->n - tail, first);
}

int lap_system_bind(lap_system_t *s, const mt_solver_roi_t *roi, uint32_t weights, mt_diag_t *d)
{
    return lap_system_bind_with(s, roi, weights, NULL, 0, d);
}

int lap_system_bind_with(lap_system_t *s, const mt_solver_roi_t *roi, uint32_t weights,
                         const sparse_options_t *sparse, int rows_only, mt_diag_t *d)
{
    memset(s, 0, sizeof *s);
    if (!roi)
        return mt_diag_set(d, MT_ERR_INVALID, "roi is NULL");
    if (roi->n == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "roi.n is 0: an empty region of interest");
    if (roi->n > LAP_MAX_VERTICES)
        return mt_diag_set(d, MT_ERR_LIMIT, "roi.n = %u is over the limit of %u vertices", roi->n,
                           LAP_MAX_VERTICES);
    if (!roi->rest || !roi->nbr_offset || !roi->role || !roi->handle_of)
        return mt_diag_set(d, MT_ERR_INVALID, "roi.%s is NULL",
                           !roi->rest         ? "rest"
                           : !roi->nbr_offset ? "nbr_offset"
                           : !roi->role       ? "role"
                                              : "handle_of");
    if (weights != MT_SOLVER_WEIGHTS_UNIFORM && weights != MT_SOLVER_WEIGHTS_COTAN)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "options.weights = %u is neither uniform (0) nor cotangent (1)",
                           weights);
    int rc = check_offsets(roi, d);
    if (rc)
        return rc;
    double t0 = mt_now();
    uint32_t n = roi->n, m = roi->nbr_offset[n];
    s->n = n;
    s->handle_count = roi->handle_count;
    s->nbr_offset = malloc(sizeof(uint32_t) * (n + 1));
    s->nbr = malloc(sizeof(uint32_t) * (m ? m : 1));
    s->rev = malloc(sizeof(uint32_t) * (m ? m : 1));
    s->w = malloc(sizeof(double) * (m ? m : 1));
    s->role = malloc(n);
    s->handle_of = malloc(sizeof(uint32_t) * n);
    s->free_index = malloc(sizeof(uint32_t) * n);
    s->free_vertex = malloc(sizeof(uint32_t) * n);
    s->rest_f = malloc(sizeof(float) * 3 * n);
    s->rest = malloc(sizeof(double) * 3 * n);
    if (!s->nbr_offset || !s->nbr || !s->rev || !s->w || !s->role || !s->handle_of ||
        !s->free_index || !s->free_vertex || !s->rest_f || !s->rest) {
        lap_system_free(s);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory copying a ROI of %u vertices", n);
    }
    rc = check_roi(roi, s, d);
    if (rc) {
        lap_system_free(s);
        return rc;
    }
    memcpy(s->nbr_offset, roi->nbr_offset, sizeof(uint32_t) * (n + 1));
    if (m)
        memcpy(s->nbr, roi->nbr, sizeof(uint32_t) * m);
    memcpy(s->role, roi->role, n);
    memcpy(s->handle_of, roi->handle_of, sizeof(uint32_t) * n);
    memcpy(s->rest_f, roi->rest, sizeof(float) * 3 * n);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    /* Finite (check_roi): plain compares, no fmin calls; the coordinates
     * written out (-O2 kept the loop over them). */
    for (uint32_t i = 0; i < n; i++) {
        const float *p = roi->rest + 3 * (size_t)i;
        double *q = s->rest + 3 * (size_t)i;
        q[0] = p[0], q[1] = p[1], q[2] = p[2];
        lo[0] = q[0] < lo[0] ? q[0] : lo[0], hi[0] = q[0] > hi[0] ? q[0] : hi[0];
        lo[1] = q[1] < lo[1] ? q[1] : lo[1], hi[1] = q[1] > hi[1] ? q[1] : hi[1];
        lo[2] = q[2] < lo[2] ? q[2] : lo[2], hi[2] = q[2] > hi[2] ? q[2] : hi[2];
    }
    s->diagonal = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                       (hi[2] - lo[2]) * (hi[2] - lo[2]));
    for (uint32_t i = 0; i < n; i++) {
        s->free_index[i] = UINT32_MAX;
        if (s->role[i] == MT_SOLVER_FREE) {
            s->free_index[i] = s->n_free;
            s->free_vertex[s->n_free++] = i;
        }
    }
    uint32_t *queue = malloc(sizeof(uint32_t) * n);
    uint8_t *seen = malloc(n);
    if (!queue || !seen) {
        free(queue), free(seen);
        lap_system_free(s);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory checking a ROI of %u vertices", n);
    }
    rc = check_pinned(s, queue, seen, d);
    free(queue), free(seen);
    if (rc) {
        lap_system_free(s);
        return rc;
    }
    if (weights == MT_SOLVER_WEIGHTS_COTAN && roi->face_count) {
        s->face_count = roi->face_count;
        s->face_slot = malloc(sizeof(uint32_t) * 3 * (size_t)roi->face_count);
        s->face_area2 = malloc(sizeof(double) * roi->face_count);
        if (!s->face_slot || !s->face_area2) {
            lap_system_free(s);
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the faces of a ROI of %u vertices", n);
        }
    }
    weights_with_rev(roi, weights, s->rev, s->w, &s->weight_info, s->face_slot, s->face_area2);

    rc = sparse_ctx_create(&s->ctx, d);
    if (!rc && sparse)
        rc = sparse_ctx_set_options(s->ctx, sparse, d);
    if (rc) {
        lap_system_free(s);
        return rc;
    }
    if (s->n_free == 0) { /* everything constrained: nothing to factor */
        s->seconds_assemble = mt_now() - t0;
        return 0;
    }
    /* L_FF's lower triangle straight into CSC from the CSR (no triplets, no
     * sort): free rows are numbered in vertex order, so column c (vertex i)
     * holds the diagonal, then the free neighbours j > i in their sorted CSR
     * order, which is ascending row order. The values are the triplets' of
     * before bit for bit (w is symmetric: both halves get the same sums). */
    uint32_t nf = s->n_free;
    size_t cap = (size_t)nf + m / 2 + 1;
    uint32_t *colptr = malloc(sizeof(uint32_t) * ((size_t)nf + 1)), *rowidx = malloc(sizeof(uint32_t) * cap);
    double *val = malloc(sizeof(double) * cap);
    if (!colptr || !rowidx || !val) {
        free(colptr), free(rowidx), free(val);
        lap_system_free(s);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the Laplacian of %u free vertices", nf);
    }
    uint32_t at = 0;
    for (uint32_t c = 0; c < nf; c++) {
        uint32_t i = s->free_vertex[c], dslot = at++;
        double diag = 0.0;
        colptr[c] = dslot;
        rowidx[dslot] = c;
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            diag += s->w[k];
            if (j > i && s->free_index[j] != UINT32_MAX) { /* lower triangle, once per edge */
                rowidx[at] = s->free_index[j];
                val[at++] = -s->w[k];
            }
        }
        val[dslot] = diag;
    }
    colptr[nf] = at;
    s->seconds_assemble = mt_now() - t0;
    const sparse_csc_t lower = {nf, colptr, rowidx, val};
    rc = sparse_factor_create_csc(s->ctx, &lower, &s->factor, d);
    free(colptr), free(rowidx), free(val);
    if (rc) {
        mt_diag_prefix(d, "factorizing the per-coordinate Laplacian");
        lap_system_free(s);
        return rc;
    }
    sparse_factor_info_t fi;
    sparse_factor_get_info(s->factor, &fi);
    s->seconds_analyze = fi.seconds_analyze;
    s->seconds_factorize = fi.seconds_factorize;
    s->factor_nonzeros = fi.nonzeros;
    if (rows_only)
        return 0;
    /* One solve of the width used per frame, so that CHOLMOD's workspaces
     * exist before the first frame (sparse.h: no allocation afterwards). */
    double *tmp = calloc((size_t)s->n_free * 3, sizeof(double));
    if (!tmp) {
        lap_system_free(s);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for a solve of %u free vertices",
                           s->n_free);
    }
    rc = sparse_factor_solve(s->ctx, s->factor, tmp, tmp, 3, d);
    free(tmp);
    if (rc) {
        lap_system_free(s);
        return rc;
    }
    return 0;
}

int lap_system_set_constraints(const lap_system_t *s, const float *t, double *x)
{
    for (uint32_t i = 0; i < s->n; i++) {
        if (s->role[i] == MT_SOLVER_FREE)
            continue;
        for (int k = 0; k < 3; k++)
            x[3 * i + k] = s->rest[3 * i + k];
        if (s->role[i] == MT_SOLVER_HANDLE) {
            const float *th = t + 3 * (size_t)s->handle_of[i];
            if (!isfinite(th[0]) || !isfinite(th[1]) || !isfinite(th[2]))
                return MT_ERR_INVALID;
            /* rest + t in float, as lap_system_write reports it, so the free
             * vertices are solved against exactly the positions returned. */
            for (int k = 0; k < 3; k++)
                x[3 * i + k] = (double)(s->rest_f[3 * i + k] + th[k]);
        }
    }
    return 0;
}

void lap_system_add_constraint_terms(const lap_system_t *s, const double *x, double *b)
{
    uint32_t nf = s->n_free;
    for (uint32_t r = 0; r < nf; r++) {
        uint32_t i = s->free_vertex[r];
        double bx = 0, by = 0, bz = 0;
        for (uint32_t k = s->nbr_offset[i]; k < s->nbr_offset[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            if (s->role[j] == MT_SOLVER_FREE)
                continue;
            double w = s->w[k];
            bx += w * x[3 * j], by += w * x[3 * j + 1], bz += w * x[3 * j + 2];
        }
        b[r] += bx, b[nf + r] += by, b[2 * (size_t)nf + r] += bz;
    }
}

int lap_system_solve(lap_system_t *s, double *b, double *x, double *max_step, mt_diag_t *d)
{
    uint32_t nf = s->n_free;
    double step2 = 0.0;
    if (nf > 0) {
        int rc = sparse_factor_solve(s->ctx, s->factor, b, b, 3, d);
        if (rc)
            return rc;
        for (uint32_t r = 0; r < nf; r++) {
            double *xi = x + 3 * (size_t)s->free_vertex[r];
            double nx = b[r], ny = b[nf + r], nz = b[2 * (size_t)nf + r];
            double dx = nx - xi[0], dy = ny - xi[1], dz = nz - xi[2];
            double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 > step2)
                step2 = d2;
            xi[0] = nx, xi[1] = ny, xi[2] = nz;
        }
    }
    if (max_step)
        *max_step = sqrt(step2);
    return 0;
}

int lap_system_write(const lap_system_t *s, const double *x, const float *t, float *out)
{
    for (uint32_t i = 0; i < s->n; i++) {
        float *o = out + 3 * (size_t)i;
        const float *r = s->rest_f + 3 * (size_t)i;
        if (s->role[i] == MT_SOLVER_BOUNDARY) {
            o[0] = r[0], o[1] = r[1], o[2] = r[2];
        } else if (s->role[i] == MT_SOLVER_HANDLE) {
            const float *th = t + 3 * (size_t)s->handle_of[i];
            o[0] = r[0] + th[0], o[1] = r[1] + th[1], o[2] = r[2] + th[2];
        } else {
            const double *xi = x + 3 * (size_t)i;
            if (!isfinite(xi[0]) || !isfinite(xi[1]) || !isfinite(xi[2]))
                return MT_ERR_RANGE;
            o[0] = (float)xi[0], o[1] = (float)xi[1], o[2] = (float)xi[2];
        }
    }
    return 0;
}

void lap_system_stats(const lap_system_t *s, mt_solver_stats_t *out)
{
    out->seconds_assemble = s->seconds_assemble;
    out->seconds_analyze = s->seconds_analyze;
    out->seconds_factorize = s->seconds_factorize;
    out->factor_nonzeros = s->factor_nonzeros;
}
