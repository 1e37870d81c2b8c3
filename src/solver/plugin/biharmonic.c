/* Example solver mod "biharmonic": smooth bending by a discrete bilaplacian, with its own small sparse Cholesky; needs only solver_abi.h. */
#include "solver_abi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/*
 * What it computes. The displacement d (one 3-vector per ROI vertex) that
 * minimises the bending energy
 *
 *     E(d) = Σ_i s_i |(L d)_i|²,   (L d)_i = Σ_{j ∈ N(i)} w_ij (d_i − d_j),
 *
 * summed over the inner vertices i (FREE and HANDLE: their whole 1-ring is in
 * the ROI), with d = 0 on the BOUNDARY ring and d = t_h on the vertices of
 * handle h. It is the discrete ∫‖Δd‖² of Botsch & Sorkine 2008 (§3, the
 * "bending" energy, whose minimisers satisfy Δ²d = 0): with uniform weights
 * (w = 1, s_i = 1/deg_i²) the squared umbrella operator of Kobbelt et al. 1998;
 * with cotangent weights and s_i = 1/A_i (A_i a third of the triangle areas
 * around i) the bilaplacian L M⁻¹ L of Jacobson et al. 2010. Unlike the
 * harmonic field (min ∫‖∇d‖²), the result leaves the handle and the fixed
 * ring with a smooth falloff: the part bends instead of creasing. No
 * rotations are fitted, so large drags stretch rather than turn details.
 *
 * How. The minimiser is linear in the translations: d = Σ_h g_h t_h with one
 * scalar field g_h per handle (1 on h's vertices, 0 on the ring and on the
 * other handles), the same for x, y and z. bind solves the normal equations
 * K g_h = b_h over the free vertices (K = A_Fᵀ A_F with A the rows √s_i L_i:
 * symmetric positive definite while every free vertex is tied to a fixed one)
 * with one Cholesky factorisation K = R Rᵀ shared by all handles. The
 * factorisation is the envelope (profile) method of George & Liu 1981 (ch. 4):
 * the free vertices are numbered in reverse Cuthill–McKee order (Cuthill &
 * McKee 1969), which keeps K's entries -- 2-ring couplings -- in a band about
 * as wide as two breadth-first levels of the ROI, and Cholesky fills nothing
 * outside that band, so each row is stored from its first nonzero to the
 * diagonal. For a surface patch of n vertices that is O(n^1.5) memory and
 * O(n²) work: about a millisecond at 1k vertices, a fraction of a second at
 * 10k. A frame is then out_i = rest_i + Σ_h g_h(i) t_h, O(n × handles) with no
 * allocation: the response trick of DESIGN §3.3.
 *
 * Only solver_abi.h and the C library are used, so this file builds alone
 * with the cc line of docs/solver-mods.md.
 */

/* The factor's size limit (doubles): 256 MiB, an ROI of roughly 60k vertices. */
#define ENVELOPE_MAX_ENTRIES ((size_t)1 << 25)

typedef struct biharmonic {
    uint32_t n, handle_count;
    float *rest;          /* n×3 */
    uint8_t *role;        /* n */
    uint32_t *handle_of;  /* n */
    float *g;             /* n × handle_count: g[i * handle_count + h] = response of vertex i to handle h */
    mt_solver_stats_t stats;
} biharmonic_t;

/* The operator of E, kept only during bind. */
typedef struct bilaplacian {
    uint32_t n;
    const uint32_t *off, *nbr;
    const uint8_t *role;
    double *w;     /* per CSR entry: w_ij */
    double *wsum;  /* per vertex: Σ_j w_ij, the diagonal of L */
    double *s;     /* per vertex: the row scale s_i; 0 on the BOUNDARY (not in E) */
    double *y;     /* per vertex: scratch, S L x */
} bilaplacian_t;

/* K (then its Cholesky factor R, in place) in envelope form: row i holds the
 * columns first[i]..i, contiguously from a + start[i]. */
typedef struct envelope {
    uint32_t n;      /* unknowns: the free vertices, in RCM order */
    uint32_t *first;
    size_t *start;   /* n + 1 */
    double *a;
} envelope_t;

/* C11's clock: this file needs no POSIX. */
static double seconds_now(void)
{
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void biharmonic_release(void *state)
{
    biharmonic_t *b = state;
    if (!b)
        return;
    free(b->rest);
    free(b->role);
    free(b->handle_of);
    free(b->g);
    free(b);
}

/* ---- the operator ------------------------------------------------------------ */

/* Position of j in the 1-ring of i (a handful of entries), or UINT32_MAX. */
static uint32_t row_find(const bilaplacian_t *op, uint32_t i, uint32_t j)
{
    for (uint32_t k = op->off[i]; k < op->off[i + 1]; k++)
        if (op->nbr[k] == j)
            return k;
    return UINT32_MAX;
}

/* Cotangent weights w_ij = (cot α_ij + cot β_ij) / 2 and barycentric areas
 * A_i, from the ROI's triangles. A degenerate triangle adds nothing. */
static void cotangent_weights(bilaplacian_t *op, const mt_solver_roi_t *roi, double *area)
{
    for (uint32_t f = 0; f < roi->face_count; f++) {
        const uint32_t *c = roi->faces + 3 * f;
        double p[3][3];
        for (int k = 0; k < 3; k++)
            for (int x = 0; x < 3; x++)
                p[k][x] = roi->rest[3 * c[k] + x];
        for (int k = 0; k < 3; k++) {
            /* The angle at corner k faces the edge (k+1, k+2). */
            const double *a = p[k], *b = p[(k + 1) % 3], *q = p[(k + 2) % 3];
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            double v[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
            double cr[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
            double twice_area = sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
            double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            if (!(twice_area > 1e-12 * (dot > 0 ? dot : -dot) + 1e-30))
                continue;
            double half_cot = 0.5 * dot / twice_area;
            uint32_t i = c[(k + 1) % 3], j = c[(k + 2) % 3];
            uint32_t ij = row_find(op, i, j), ji = row_find(op, j, i);
            if (ij != UINT32_MAX)
                op->w[ij] += half_cot;
            if (ji != UINT32_MAX)
                op->w[ji] += half_cot;
            if (k == 0)
                for (int corner = 0; corner < 3; corner++)
                    area[c[corner]] += twice_area / 6.0;
        }
    }
}

/* out_j = (K x)_j = Σ_{inner i} L_ij s_i (L x)_i for FREE j, 0 elsewhere, on
 * the full vector x: with x = e_h (1 on handle h) this is −b_h. */
static void bilaplacian_apply(const bilaplacian_t *op, const double *x, double *out)
{
    for (uint32_t i = 0; i < op->n; i++) {
        double lx = op->wsum[i] * x[i];
        for (uint32_t k = op->off[i]; k < op->off[i + 1]; k++)
            lx -= op->w[k] * x[op->nbr[k]];
        op->y[i] = op->s[i] * lx; /* 0 on the boundary: s = 0 there */
    }
    /* Column j of L over the inner rows: L_jj and −w_kj = −w_jk for k in the
     * (complete) 1-ring of the free vertex j. */
    for (uint32_t j = 0; j < op->n; j++) {
        double v = 0.0;
        if (op->role[j] == MT_SOLVER_FREE) {
            v = op->wsum[j] * op->y[j];
            for (uint32_t k = op->off[j]; k < op->off[j + 1]; k++)
                v -= op->w[k] * op->y[op->nbr[k]];
        }
        out[j] = v;
    }
}

/* Checks what this solver relies on, so a host bug gives a message, not a crash. */
static int roi_check(const mt_solver_roi_t *roi, char *err, size_t err_len)
{
    uint32_t n = roi->n;
    if (n > (1u << 26))
        return snprintf(err, err_len, "biharmonic: an ROI of %u vertices is more than this example takes", n), -1;
    if (n && (!roi->rest || !roi->nbr_offset || !roi->role || !roi->handle_of || roi->nbr_offset[0] != 0))
        return snprintf(err, err_len, "biharmonic: the ROI lacks its arrays"), -1;
    for (uint32_t i = 0; i < n; i++) {
        if (roi->nbr_offset[i + 1] < roi->nbr_offset[i])
            return snprintf(err, err_len, "biharmonic: neighbour offsets decrease at vertex %u", i), -1;
        for (uint32_t k = roi->nbr_offset[i]; k < roi->nbr_offset[i + 1]; k++)
            if (roi->nbr[k] >= n || roi->nbr[k] == i)
                return snprintf(err, err_len, "biharmonic: vertex %u has neighbour %u (n = %u)", i, roi->nbr[k], n),
                       -1;
        if (roi->role[i] > MT_SOLVER_HANDLE)
            return snprintf(err, err_len, "biharmonic: vertex %u has the unknown role %u", i, roi->role[i]), -1;
        if (roi->role[i] == MT_SOLVER_HANDLE && roi->handle_of[i] >= roi->handle_count)
            return snprintf(err, err_len, "biharmonic: vertex %u belongs to handle %u of %u", i, roi->handle_of[i],
                            roi->handle_count),
                   -1;
        for (int x = 0; x < 3; x++)
            if (!isfinite(roi->rest[3 * i + x]))
                return snprintf(err, err_len, "biharmonic: rest position of vertex %u is not finite", i), -1;
    }
    for (uint32_t f = 0; f < roi->face_count; f++)
        for (int k = 0; k < 3; k++)
            if (roi->faces[3 * f + k] >= n)
                return snprintf(err, err_len, "biharmonic: face %u has corner %u (n = %u)", f, roi->faces[3 * f + k],
                                n),
                       -1;
    return 0;
}

/* Weights, diagonal and row scales of E (see the top of the file). */
static int bilaplacian_build(bilaplacian_t *op, const mt_solver_roi_t *roi, uint32_t weights)
{
    uint32_t n = roi->n, m = n ? roi->nbr_offset[n] : 0;
    *op = (bilaplacian_t){.n = n, .off = roi->nbr_offset, .nbr = roi->nbr, .role = roi->role};
    op->w = calloc(m ? m : 1, sizeof(double));
    op->wsum = calloc(n ? n : 1, sizeof(double));
    op->s = calloc(n ? n : 1, sizeof(double));
    op->y = calloc(n ? n : 1, sizeof(double));
    double *area = weights == MT_SOLVER_WEIGHTS_COTAN ? calloc(n ? n : 1, sizeof(double)) : NULL;
    if (!op->w || !op->wsum || !op->s || !op->y || (weights == MT_SOLVER_WEIGHTS_COTAN && !area)) {
        free(area);
        return -1;
    }
    if (area) {
        cotangent_weights(op, roi, area);
    } else {
        for (uint32_t k = 0; k < m; k++)
            op->w[k] = 1.0;
    }
    double area_sum = 0.0;
    uint32_t area_count = 0;
    for (uint32_t i = 0; area && i < n; i++)
        if (area[i] > 0.0)
            area_sum += area[i], area_count++;
    for (uint32_t i = 0; i < n; i++) {
        for (uint32_t k = op->off[i]; k < op->off[i + 1]; k++)
            op->wsum[i] += op->w[k];
        uint32_t deg = op->off[i + 1] - op->off[i];
        if (roi->role[i] == MT_SOLVER_BOUNDARY || deg == 0)
            continue; /* s = 0: not a row of E */
        if (area) /* 1/A_i; a vertex whose triangles are all degenerate gets the mean area */
            op->s[i] = 1.0 / (area[i] > 0.0 ? area[i] : area_count ? area_sum / area_count : 1.0);
        else
            op->s[i] = 1.0 / ((double)deg * deg);
    }
    free(area);
    return 0;
}

static void bilaplacian_free(bilaplacian_t *op)
{
    free(op->w);
    free(op->wsum);
    free(op->s);
    free(op->y);
}

/* ---- ordering: reverse Cuthill–McKee ------------------------------------- */

/* Breadth-first search of the component of `start` over the ROI's 1-ring
 * graph, each vertex's new neighbours queued by increasing degree. Returns
 * how many it reached (queue[0..count)); *deepest is where the last level
 * starts in the queue. */
static uint32_t bfs(const mt_solver_roi_t *roi, uint32_t start, uint32_t *queue, uint32_t *seen, uint32_t stamp,
                    uint32_t *deepest)
{
    const uint32_t *off = roi->nbr_offset;
    uint32_t head = 0, tail = 0, level_end = 1;
    queue[tail++] = start;
    seen[start] = stamp;
    *deepest = 0;
    while (head < tail) {
        uint32_t v = queue[head++], fresh = tail;
        for (uint32_t k = off[v]; k < off[v + 1]; k++)
            if (seen[roi->nbr[k]] != stamp) {
                seen[roi->nbr[k]] = stamp;
                queue[tail++] = roi->nbr[k];
            }
        for (uint32_t a = fresh + 1; a < tail; a++) /* a handful: insertion sort by degree */
            for (uint32_t b = a; b > fresh; b--) {
                uint32_t x = queue[b - 1], y = queue[b];
                if (off[x + 1] - off[x] <= off[y + 1] - off[y])
                    break;
                queue[b - 1] = y, queue[b] = x;
            }
        if (head == level_end) {
            if (tail > level_end)
                *deepest = level_end;
            level_end = tail;
        }
    }
    return tail;
}

/* pos[v] = the free vertex v's row in K (0..count-1, reverse Cuthill–McKee
 * order over the whole ROI graph, so that handle and ring vertices tie the
 * free ones together), UINT32_MAX for fixed vertices. Returns the count, or
 * UINT32_MAX when out of memory. */
static uint32_t rcm_order(const mt_solver_roi_t *roi, uint32_t *pos)
{
    uint32_t n = roi->n, placed = 0, stamp = 0, free_count = 0;
    uint32_t *order = malloc(sizeof(uint32_t) * (n ? n : 1)), *queue = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *seen = calloc(n ? n : 1, sizeof(uint32_t));
    if (!order || !queue || !seen) {
        free(order), free(queue), free(seen);
        return UINT32_MAX;
    }
    for (uint32_t v = 0; v < n; v++) {
        if (seen[v])
            continue;
        /* A pseudo-peripheral start (George & Liu's heuristic, two sweeps):
         * the lowest-degree vertex of the deepest level, from anywhere. */
        uint32_t start = v, deepest, count = 0;
        for (int sweep = 0; sweep < 2; sweep++) {
            count = bfs(roi, start, queue, seen, ++stamp, &deepest);
            start = queue[deepest];
            for (uint32_t q = deepest + 1; q < count; q++)
                if (roi->nbr_offset[queue[q] + 1] - roi->nbr_offset[queue[q]] <
                    roi->nbr_offset[start + 1] - roi->nbr_offset[start])
                    start = queue[q];
        }
        count = bfs(roi, start, queue, seen, ++stamp, &deepest);
        memcpy(order + placed, queue, sizeof(uint32_t) * count);
        placed += count;
        /* Stamps only grow, so a vertex of this component never looks unseen again. */
    }
    for (uint32_t v = 0; v < n; v++)
        pos[v] = UINT32_MAX;
    for (uint32_t k = placed; k-- > 0;) /* reversed */
        if (roi->role[order[k]] == MT_SOLVER_FREE)
            pos[order[k]] = free_count++;
    free(order), free(queue), free(seen);
    return free_count;
}

/* ---- K in envelope form, its Cholesky factor, solves ------------------------- */

/* L_ij of the inner row i: the diagonal or minus the edge weight. */
static double lap_entry(const bilaplacian_t *op, uint32_t i, uint32_t k)
{
    return k == UINT32_MAX ? op->wsum[i] : -op->w[k];
}

static void envelope_free(envelope_t *e)
{
    free(e->first);
    free(e->start);
    free(e->a);
}

/* K_jk = Σ_{inner i} s_i L_ij L_ik over the free j, k of {i} ∪ N(i): sizes
 * the envelope (each row from its first coupling) and adds every product.
 * Returns 0, -1 out of memory, -2 over ENVELOPE_MAX_ENTRIES. */
static int envelope_assemble(envelope_t *e, const bilaplacian_t *op, const uint32_t *pos, uint32_t count)
{
    *e = (envelope_t){.n = count};
    e->first = malloc(sizeof(uint32_t) * (count ? count : 1));
    e->start = malloc(sizeof(size_t) * ((size_t)count + 1));
    if (!e->first || !e->start)
        return -1;
    for (uint32_t p = 0; p < count; p++)
        e->first[p] = p;
    /* The members of row i's stencil are {i} ∪ N(i): k = UINT32_MAX stands for i itself. */
    for (uint32_t i = 0; i < op->n; i++) {
        if (op->s[i] == 0.0)
            continue;
        uint32_t lo = UINT32_MAX;
        for (uint32_t k = op->off[i]; k <= op->off[i + 1]; k++) {
            uint32_t v = k == op->off[i + 1] ? i : op->nbr[k];
            if (pos[v] < lo)
                lo = pos[v];
        }
        for (uint32_t k = op->off[i]; k <= op->off[i + 1]; k++) {
            uint32_t v = k == op->off[i + 1] ? i : op->nbr[k];
            if (pos[v] != UINT32_MAX && lo < e->first[pos[v]])
                e->first[pos[v]] = lo;
        }
    }
    e->start[0] = 0;
    for (uint32_t p = 0; p < count; p++)
        e->start[p + 1] = e->start[p] + (p - e->first[p] + 1);
    if (e->start[count] > ENVELOPE_MAX_ENTRIES)
        return -2;
    e->a = calloc(e->start[count] ? e->start[count] : 1, sizeof(double));
    if (!e->a)
        return -1;
    for (uint32_t i = 0; i < op->n; i++) {
        if (op->s[i] == 0.0)
            continue;
        for (uint32_t kj = op->off[i]; kj <= op->off[i + 1]; kj++) {
            uint32_t j = kj == op->off[i + 1] ? i : op->nbr[kj];
            uint32_t pj = pos[j];
            if (pj == UINT32_MAX)
                continue;
            double lij = lap_entry(op, i, kj == op->off[i + 1] ? UINT32_MAX : kj);
            for (uint32_t kk = op->off[i]; kk <= op->off[i + 1]; kk++) {
                uint32_t k = kk == op->off[i + 1] ? i : op->nbr[kk];
                uint32_t pk = pos[k];
                if (pk == UINT32_MAX || pk > pj)
                    continue; /* the lower triangle only */
                double lik = lap_entry(op, i, kk == op->off[i + 1] ? UINT32_MAX : kk);
                e->a[e->start[pj] + (pk - e->first[pj])] += op->s[i] * lij * lik;
            }
        }
    }
    return 0;
}

/* Σ_{k0 <= k < k1} a[k] b[k] with four partial sums: the factorisation's
 * inner loop, which then pipelines without -ffast-math. */
static double dot(const double *a, const double *b, uint32_t k0, uint32_t k1)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    uint32_t k = k0;
    for (; k + 4 <= k1; k += 4) {
        s0 += a[k] * b[k];
        s1 += a[k + 1] * b[k + 1];
        s2 += a[k + 2] * b[k + 2];
        s3 += a[k + 3] * b[k + 3];
    }
    for (; k < k1; k++)
        s0 += a[k] * b[k];
    return (s0 + s1) + (s2 + s3);
}

/* K = R Rᵀ in place, row by row (the "bordering" envelope Cholesky): entry
 * (i, j) needs rows i and j only from max(first[i], first[j]). Returns 0, or
 * the row + 1 of a pivot that is not positive. */
static uint32_t envelope_factor(envelope_t *e)
{
    for (uint32_t i = 0; i < e->n; i++) {
        double *ri = e->a + e->start[i] - e->first[i]; /* ri[k] = R_ik for k >= first[i] */
        for (uint32_t j = e->first[i]; j <= i; j++) {
            const double *rj = e->a + e->start[j] - e->first[j];
            uint32_t k0 = e->first[i] > e->first[j] ? e->first[i] : e->first[j];
            double s = ri[j] - dot(ri, rj, k0, j);
            if (j < i) {
                ri[j] = s / rj[j];
            } else {
                if (!(s > 1e-13 * ri[i]))
                    return i + 1;
                ri[i] = sqrt(s);
            }
        }
    }
    return 0;
}

/* x ← K⁻¹ x: R y = x forward, then Rᵀ x = y backward (column by column). */
static void envelope_solve(const envelope_t *e, double *x)
{
    for (uint32_t i = 0; i < e->n; i++) {
        const double *ri = e->a + e->start[i] - e->first[i];
        double s = x[i];
        for (uint32_t k = e->first[i]; k < i; k++)
            s -= ri[k] * x[k];
        x[i] = s / ri[i];
    }
    for (uint32_t i = e->n; i-- > 0;) {
        const double *ri = e->a + e->start[i] - e->first[i];
        x[i] /= ri[i];
        for (uint32_t k = e->first[i]; k < i; k++)
            x[k] -= ri[k] * x[i];
    }
}

static int biharmonic_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state, char *err,
                           size_t err_len)
{
    if (!roi || !state)
        return snprintf(err, err_len, "biharmonic: bind needs an ROI and a state pointer"), -1;
    *state = NULL;
    if (roi_check(roi, err, err_len))
        return -1;
    double t0 = seconds_now();
    uint32_t n = roi->n, nh = roi->handle_count;
    uint32_t weights = opt ? opt->weights : MT_SOLVER_WEIGHTS_UNIFORM;
    size_t nn = n ? n : 1;
    biharmonic_t *bh = calloc(1, sizeof *bh);
    bilaplacian_t op = {0};
    envelope_t env = {0};
    uint32_t *pos = malloc(sizeof(uint32_t) * nn);
    double *e_h = malloc(sizeof(double) * nn), *b = malloc(sizeof(double) * nn), *x = malloc(sizeof(double) * nn);
    int rc = -1;
    if (!bh || !pos || !e_h || !b || !x)
        goto out_of_memory;
    bh->n = n;
    bh->handle_count = nh;
    bh->rest = malloc(sizeof(float) * 3 * nn);
    bh->role = malloc(nn);
    bh->handle_of = malloc(sizeof(uint32_t) * nn);
    bh->g = calloc(nn * (nh ? nh : 1), sizeof(float));
    if (!bh->rest || !bh->role || !bh->handle_of || !bh->g || bilaplacian_build(&op, roi, weights))
        goto out_of_memory;
    memcpy(bh->rest, roi->rest, sizeof(float) * 3 * n);
    memcpy(bh->role, roi->role, n);
    memcpy(bh->handle_of, roi->handle_of, sizeof(uint32_t) * n);

    uint32_t count = rcm_order(roi, pos);
    if (count == UINT32_MAX)
        goto out_of_memory;
    int ea = envelope_assemble(&env, &op, pos, count);
    if (ea == -2) {
        snprintf(err, err_len, "biharmonic: the factor of this ROI (%u free vertices) would take %zu MiB, more "
                 "than this example allows (%zu MiB)", count, env.start[count] * sizeof(double) >> 20,
                 ENVELOPE_MAX_ENTRIES * sizeof(double) >> 20);
        goto fail;
    }
    if (ea)
        goto out_of_memory;
    double t1 = seconds_now();
    uint32_t bad = envelope_factor(&env);
    double t2 = seconds_now();
    if (bad) {
        snprintf(err, err_len, "biharmonic: the bending system is singular at free vertex %u of %u: part of the "
                 "ROI is tied to neither the ring nor a handle", bad - 1, count);
        goto fail;
    }
    for (uint32_t h = 0; h < nh; h++) {
        /* b = −A_Fᵀ A_C e_h: the pull of handle h (at 1, everything else fixed at 0) on the free vertices. */
        for (uint32_t i = 0; i < n; i++)
            e_h[i] = roi->role[i] == MT_SOLVER_HANDLE && roi->handle_of[i] == h ? 1.0 : 0.0;
        bilaplacian_apply(&op, e_h, b);
        for (uint32_t i = 0; i < n; i++)
            if (pos[i] != UINT32_MAX)
                x[pos[i]] = -b[i];
        envelope_solve(&env, x);
        for (uint32_t i = 0; i < n; i++)
            bh->g[(size_t)i * nh + h] = pos[i] != UINT32_MAX ? (float)x[pos[i]] : 0.0f;
    }
    bh->stats = (mt_solver_stats_t){.seconds_assemble = t1 - t0, .seconds_factorize = t2 - t1,
                                    .seconds_response = seconds_now() - t2, .factor_nonzeros = env.start[count]};
    *state = bh;
    bh = NULL;
    rc = 0;
    goto done;
out_of_memory:
    snprintf(err, err_len, "biharmonic: out of memory for an ROI of %u vertices", n);
fail:
    rc = -1;
done:
    envelope_free(&env);
    bilaplacian_free(&op);
    free(pos);
    free(e_h);
    free(b);
    free(x);
    biharmonic_release(bh);
    return rc;
}

/* Every frame: out = rest + Σ_h g_h t_h; fixed vertices exactly where the ABI says. */
static int biharmonic_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    const biharmonic_t *bh = state;
    if (!bh)
        return snprintf(err, err_len, "biharmonic: solve before a successful bind"), -1;
    uint32_t nh = bh->handle_count;
    for (uint32_t i = 0; i < bh->n; i++) {
        const float *p = bh->rest + 3 * (size_t)i;
        float d[3] = {0.0f, 0.0f, 0.0f};
        if (bh->role[i] == MT_SOLVER_HANDLE) {
            const float *th = t + 3 * (size_t)bh->handle_of[i];
            d[0] = th[0], d[1] = th[1], d[2] = th[2];
        } else if (bh->role[i] == MT_SOLVER_FREE) {
            const float *gi = bh->g + (size_t)i * nh;
            for (uint32_t h = 0; h < nh; h++)
                for (int x = 0; x < 3; x++)
                    d[x] += gi[h] * t[3 * h + x];
        }
        for (int x = 0; x < 3; x++)
            out[3 * (size_t)i + x] = p[x] + d[x];
    }
    return 0;
}

static void biharmonic_stats(const void *state, mt_solver_stats_t *out)
{
    const biharmonic_t *bh = state;
    if (bh)
        *out = bh->stats; /* of the bind; solve does not iterate */
    else
        memset(out, 0, sizeof *out);
}

static const mt_solver_vtable_t vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION,
    .name = "biharmonic",
    .description = "biharmonic bending (Botsch & Sorkine 2008) by its own envelope Cholesky; the example plugin",
    .bind = biharmonic_bind,
    .solve = biharmonic_solve,
    .set_handles = NULL, /* each grab binds anew, off the frame thread */
    .stats = biharmonic_stats,
    .release = biharmonic_release,
};

MT_SOLVER_EXPORT const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version)
{
    /* Serve exactly the ABI this file was compiled against: an older or
     * newer host then says so instead of misreading the structs. */
    return host_abi_version == MT_SOLVER_ABI_VERSION ? &vtable : NULL;
}
