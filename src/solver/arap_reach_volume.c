/* arap-reach volume term: each global step projected back onto the ROI's rest volume along an ARAP-smooth field. */
#include "solver/arap_reach_internal.h"

#include "solver/volume.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/*
 * Why inside the solver. The closed organic meshes lose or gain up to 20% of
 * their volume under ARAP on 30-50% drags (hard constraints and ours alike:
 * bending compresses the inner side). The volume of what the ROI moves is
 *     V(x) = 1/6 Σ_{ROI faces} x_a · (x_b × x_c)
 * up to a constant: every face that touches a moving vertex has all its
 * corners in the ROI or its ring, and the ring is fixed, so the change of
 * this sum is the change of the whole mesh's volume, independent of the
 * origin -- provided the moving region is closed against the ring (every
 * edge with a moving end has two ROI faces, oppositely oriented), which
 * reach_volume_bind checks (else no volume term: an open patch sweeps no
 * defined volume).
 *
 * The constrained minimiser of E subject to V(x) = V0 has A x = b − μ ∇V(x)
 * (μ the multiplier, A the global step's matrix), i.e. it moves along
 * A⁻¹∇V. That needs a back substitution per iteration; instead the field
 * is precomputed at the rest shape, U = L⁻¹ ∇V(p) (one 3-column solve at
 * bind), and carried along by the current rotations, u_i = R_c(i) U_i:
 * exact for a region that turned rigidly (L is the same for x, y and z, so
 * it commutes with a rotation), first-order right where the rotations vary
 * smoothly. The handle term's Woodbury correction makes it A⁻¹ rather than
 * L⁻¹ (u ← u − W M⁻¹ Cᵀu). After every global step y the positions become
 * y − λu with λ the real root of smallest |λ| of the cubic V(y − λu) = V0
 * (the exact expansion of the triple products; volume.h's
 * cubic_smallest_real_root), so every shown pose has the rest volume to
 * rounding. A λ that would move a vertex by more than the ROI's diagonal,
 * or no real root, skips the projection for that iteration (counted).
 */

void reach_volume_free(reach_state_t *st)
{
    free(st->vol.faces);
    free(st->vol.rows);
    free(st->vol.U);
    free(st->vol.u);
    memset(&st->vol, 0, sizeof st->vol);
}

typedef struct edge_key {
    uint64_t key; /* (min << 32) | max */
    int dir;      /* +1 when the face walks min → max, −1 otherwise */
} edge_key_t;

static int cmp_edge(const void *a, const void *b)
{
    const edge_key_t *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->dir - y->dir;
}

/* Is the moving region closed against the ring? Every edge of the ROI's
 * faces with a moving end must be used by exactly two faces in opposite
 * directions (a consistently oriented manifold there). */
static int moving_region_closed(const reach_state_t *st, const uint32_t *faces, uint32_t nf, int *closed)
{
    edge_key_t *e = malloc(sizeof *e * 3 * (size_t)(nf ? nf : 1));
    if (!e)
        return MT_ERR_NOMEM;
    size_t ne = 0;
    for (uint32_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = faces[3 * f + k], b = faces[3 * f + (k + 1) % 3];
            if (st->sys.free_index[a] == UINT32_MAX && st->sys.free_index[b] == UINT32_MAX)
                continue; /* ring-ring edges never move */
            uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
            e[ne++] = (edge_key_t){((uint64_t)lo << 32) | hi, a < b ? 1 : -1};
        }
    qsort(e, ne, sizeof *e, cmp_edge);
    *closed = 1;
    for (size_t i = 0; i < ne && *closed;) {
        size_t j = i;
        while (j < ne && e[j].key == e[i].key)
            j++;
        if (j - i != 2 || e[i].dir == e[i + 1].dir)
            *closed = 0;
        i = j;
    }
    /* A vertex no face uses (a point set) cannot be closed either. */
    free(e);
    return 0;
}

/* x_a · (x_b × x_c) */
static double triple(const double *a, const double *b, const double *c)
{
    return a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

/* Position of ROI vertex i in v (n_u×3 column-major over the unknowns; fixed
 * vertices at rest; v NULL: the rest shape), about the ROI's centre (the triple products cancel less
 * far from the origin). */
static void corner(const reach_state_t *st, const double *v, uint32_t i, double p[3])
{
    uint32_t r = st->sys.free_index[i];
    for (int q = 0; q < 3; q++)
        p[q] = (r == UINT32_MAX || !v ? st->sys.rest[3 * (size_t)i + q] : v[(size_t)q * st->nu + r]) -
               st->vol.centre[q];
}

/* The same for a direction field (zero on fixed vertices). */
static void corner_dir(const reach_state_t *st, const double *u, uint32_t i, double p[3])
{
    uint32_t r = st->sys.free_index[i];
    for (int q = 0; q < 3; q++)
        p[q] = r == UINT32_MAX ? 0.0 : u[(size_t)q * st->nu + r];
}

int reach_volume_bind(reach_state_t *st, const mt_solver_roi_t *roi, mt_diag_t *d)
{
    memset(&st->vol, 0, sizeof st->vol);
    uint32_t nf = 0, n = st->n, nu = st->nu;
    if (st->par.no_volume || !nu || !roi->faces)
        return 0;
    uint32_t *faces = malloc(sizeof(uint32_t) * 3 * (size_t)(roi->face_count ? roi->face_count : 1));
    if (!faces)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    for (uint32_t f = 0; f < roi->face_count; f++) {
        const uint32_t *c = roi->faces + 3 * (size_t)f;
        if (c[0] >= n || c[1] >= n || c[2] >= n || c[0] == c[1] || c[1] == c[2] || c[0] == c[2])
            continue;
        if (st->sys.free_index[c[0]] == UINT32_MAX && st->sys.free_index[c[1]] == UINT32_MAX &&
            st->sys.free_index[c[2]] == UINT32_MAX)
            continue; /* a ring face never changes */
        memcpy(faces + 3 * (size_t)nf++, c, sizeof(uint32_t) * 3);
    }
    int closed = 0;
    int rc = moving_region_closed(st, faces, nf, &closed);
    if (rc || !closed || !nf) {
        free(faces);
        return rc ? mt_diag_set(d, rc, "out of memory for the volume term") : 0;
    }
    /* Every unknown must be on a face, or its volume gradient is undefined there. */
    uint8_t *used = calloc(nu, 1);
    if (!used) {
        free(faces);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    for (uint32_t k = 0; k < 3 * nf; k++)
        if (st->sys.free_index[faces[k]] != UINT32_MAX)
            used[st->sys.free_index[faces[k]]] = 1;
    uint32_t unused = 0;
    for (uint32_t r = 0; r < nu; r++)
        unused += !used[r];
    free(used);
    if (unused) {
        free(faces);
        return 0;
    }
    st->vol.faces = faces;
    st->vol.face_count = nf;
    st->vol.rows = malloc(sizeof(uint32_t) * 3 * (size_t)nf);
    if (!st->vol.rows) {
        reach_volume_free(st);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    for (uint32_t k = 0; k < 3 * nf; k++)
        st->vol.rows[k] = st->sys.free_index[faces[k]];
    double c[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n; i++)
        for (int q = 0; q < 3; q++)
            c[q] += st->sys.rest[3 * (size_t)i + q] / n;
    memcpy(st->vol.centre, c, sizeof c);
    st->vol.U = calloc(3 * (size_t)nu, sizeof(double));
    st->vol.u = malloc(sizeof(double) * 3 * nu);
    if (!st->vol.U || !st->vol.u) {
        reach_volume_free(st);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    /* ∇V at rest: ∂/∂x_a of x_a·(x_b × x_c) / 6 is (x_b × x_c) / 6. */
    double v0 = 0.0;
    for (uint32_t f = 0; f < nf; f++) {
        const uint32_t *t = faces + 3 * (size_t)f;
        double p[3][3];
        for (int k = 0; k < 3; k++)
            corner(st, NULL, t[k], p[k]);
        v0 += triple(p[0], p[1], p[2]) / 6.0;
        for (int k = 0; k < 3; k++) {
            uint32_t r = st->sys.free_index[t[k]];
            if (r == UINT32_MAX)
                continue;
            const double *b = p[(k + 1) % 3], *e = p[(k + 2) % 3];
            double g[3] = {b[1] * e[2] - b[2] * e[1], b[2] * e[0] - b[0] * e[2], b[0] * e[1] - b[1] * e[0]};
            for (int q = 0; q < 3; q++)
                st->vol.U[(size_t)q * nu + r] += g[q] / 6.0;
        }
    }
    st->vol.rest = v0;
    /* The part's own volume, the scale of the band: the patch closed by cones
     * from the centre of its ring (for one ring loop, nearly the flat cap). */
    double ring_c[3] = {0, 0, 0}, vp = 0.0;
    uint32_t rn = 0;
    for (uint32_t i = 0; i < n; i++)
        if (st->sys.role[i] == MT_SOLVER_BOUNDARY) {
            for (int q = 0; q < 3; q++)
                ring_c[q] += st->sys.rest[3 * (size_t)i + q];
            rn++;
        }
    for (int q = 0; q < 3; q++)
        ring_c[q] = rn ? ring_c[q] / rn : c[q];
    for (uint32_t f = 0; f < nf; f++) {
        double p[3][3];
        for (int k = 0; k < 3; k++)
            for (int q = 0; q < 3; q++)
                p[k][q] = st->sys.rest[3 * (size_t)faces[3 * f + k] + q] - ring_c[q];
        vp += triple(p[0], p[1], p[2]) / 6.0;
    }
    st->vol.part = fabs(vp);
    rc = sparse_factor_solve(st->sys.ctx, st->sys.factor, st->vol.U, st->vol.U, 3, d);
    if (rc) {
        reach_volume_free(st);
        return rc;
    }
    st->vol.active = 1;
    return 0;
}

/* V of the ROI faces at positions v (the per-iteration test of the band). */
double reach_volume_of(const reach_state_t *st, const double *v)
{
    double s = 0.0;
    uint32_t nu = st->nu;
    const double *c = st->vol.centre;
    for (uint32_t f = 0; f < st->vol.face_count; f++) {
        const uint32_t *rw = st->vol.rows + 3 * (size_t)f, *t = st->vol.faces + 3 * (size_t)f;
        double p[3][3];
        for (int k = 0; k < 3; k++) {
            uint32_t r = rw[k];
            if (r == REACH_NONE) {
                const double *q = st->sys.rest + 3 * (size_t)t[k];
                p[k][0] = q[0] - c[0], p[k][1] = q[1] - c[1], p[k][2] = q[2] - c[2];
            } else {
                p[k][0] = v[r] - c[0], p[k][1] = v[nu + r] - c[1], p[k][2] = v[2 * (size_t)nu + r] - c[2];
            }
        }
        s += triple(p[0], p[1], p[2]);
    }
    return s / 6.0;
}

int reach_volume_project(reach_state_t *st, double *y)
{
    if (!st->vol.active)
        return 0;
    /* Inside the band nothing is done (the usual case: one pass over the faces). */
    double band = st->par.volume_band * st->vol.part, v = reach_volume_of(st, y), goal;
    if (v > st->vol.rest + band)
        goal = st->vol.rest + band;
    else if (v < st->vol.rest - band)
        goal = st->vol.rest - band;
    else
        return 0;
    uint32_t nu = st->nu;
    const lap_system_t *s = &st->sys;
    double *u = st->vol.u;
    /* u_i = R_c(i) U_i */
    for (uint32_t r = 0; r < nu; r++) {
        const double *R = st->rot + 9 * (size_t)st->mp.cluster_of[s->free_vertex[r]];
        double a = st->vol.U[r], b = st->vol.U[nu + r], c = st->vol.U[2 * (size_t)nu + r];
        u[r] = R[0] * a + R[3] * b + R[6] * c;
        u[nu + r] = R[1] * a + R[4] * b + R[7] * c;
        u[2 * (size_t)nu + r] = R[2] * a + R[5] * b + R[8] * c;
    }
    reach_woodbury_direction(st, u);
    /* V(y − λu) = V0 as c0 λ³ + c1 λ² + c2 λ + c3 (each ×6). */
    double k[4] = {0, 0, 0, 0};
    for (uint32_t f = 0; f < st->vol.face_count; f++) {
        const uint32_t *t = st->vol.faces + 3 * (size_t)f;
        double p[3][3], q[3][3];
        for (int j = 0; j < 3; j++) {
            corner(st, y, t[j], p[j]);
            corner_dir(st, u, t[j], q[j]);
            for (int m = 0; m < 3; m++)
                q[j][m] = -q[j][m];
        }
        k[3] += triple(p[0], p[1], p[2]);
        k[2] += triple(q[0], p[1], p[2]) + triple(p[0], q[1], p[2]) + triple(p[0], p[1], q[2]);
        k[1] += triple(p[0], q[1], q[2]) + triple(q[0], p[1], q[2]) + triple(q[0], q[1], p[2]);
        k[0] += triple(q[0], q[1], q[2]);
    }
    /* Outside the band: back to its nearer edge. */
    double coef[4] = {k[0], k[1], k[2], k[3] - 6.0 * goal}, lambda = 0.0;
    if (cubic_smallest_real_root(coef, &lambda)) {
        st->vol.skipped++;
        return 0;
    }
    double umax = 0.0;
    for (uint32_t r = 0; r < nu; r++) {
        double m2 = u[r] * u[r] + u[nu + r] * u[nu + r] + u[2 * (size_t)nu + r] * u[2 * (size_t)nu + r];
        umax = fmax(umax, m2);
    }
    if (!(fabs(lambda) * sqrt(umax) <= s->diagonal)) {
        st->vol.skipped++;
        return 0;
    }
    for (size_t i = 0; i < 3 * (size_t)nu; i++)
        y[i] -= lambda * u[i];
    st->vol.lambda = lambda;
    return 0;
}
