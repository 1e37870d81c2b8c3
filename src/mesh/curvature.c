/* Taubin 1995 curvature tensor per welded vertex, with the corrections of DESIGN §2.4. */
#include "mesh/curvature.h"

#include "core/error.h"

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/*
 * What is computed for each welded vertex i (thesis §3.2.2.2, Taubin 1995,
 * "Estimating the tensor of curvature of a surface from a polyhedral
 * approximation"), all in double precision:
 *
 * 1. N_i: normalised Σ over the non-degenerate incident faces of the cross
 *    product (b−a)×(c−a), which is 2·area·n_f (thesis eq. 3.3). Done here over
 *    welded ids, unlike mesh_vertex_normals (input vertices), so that a seam
 *    does not split the normal.
 *
 * 2. M_i = Σ_j w_ij κ_ij T_ij T_ijᵀ (eq. 3.4), with T_ij the unit tangent
 *    projection of v_j − v_i (eq. 3.5; its sign does not matter in T Tᵀ) and
 *    w_ij ∝ the summed area of the triangles incident to edge ij, normalised
 *    to Σ_j w_ij = 1 (eq. 3.7). The sum is taken face by face over vf: every
 *    incident triangle adds its area times the terms of its two edges at i,
 *    which adds up, per edge, exactly "area of the triangles incident to the
 *    edge" — one triangle on a boundary edge, two inside, three or more on a
 *    non-manifold edge — and needs no neighbour lookup. The normaliser is the
 *    sum of the weights actually used, so the weights sum to 1 in every case.
 *
 * 3. κ_ij = 2 N_iᵀ(v_i − v_j) / |v_j − v_i|². Thesis eq. 3.6 (and Taubin) write
 *    v_j − v_i, which makes a sphere with outward normals NEGATIVE; the project
 *    convention (curvature.h) is positive there, so the sign is flipped. For
 *    two points on a sphere of radius r with N radial this is exactly 1/r.
 *
 * 4. Householder frame (eq. 3.8–3.9): W = N + sign(N_x)·E1, i.e. of E1 ± N the
 *    one with the LARGER norm (|W|² = 2 + 2|N_x| >= 2). The thesis' eq. 3.9
 *    picks the smaller one, which cancels catastrophically and is 0/0 when
 *    N = E1. Columns 2 and 3 of Q = I − 2WWᵀ/|W|² are an orthonormal tangent
 *    basis T̃1, T̃2, and the 2×2 block of QᵀMQ (eq. 3.10) is m_ab = T̃aᵀ M T̃b.
 *
 * 5. The block is diagonalised with a closed-form symmetric 2×2 eigensolver
 *    (eigenvalues mid ± hypot(half-difference, m12), eigenvector from the null
 *    space of the rank-one matrix M − e1·I). Thesis eq. 3.11 is not an angle
 *    (it is cot 2θ of a Jacobi rotation, DESIGN §2.4) and is not used.
 *
 * 6. Taubin's relation between the tensor and the principal curvatures
 *    (m1 = (3κ1 + κ2)/8, m2 = (κ1 + 3κ2)/8 for a dense, even sampling of
 *    directions) inverts to κ1 = 3m1 − m2, κ2 = 3m2 − m1 (eq. 3.13); m1 >= m2
 *    gives κ1 >= κ2. The mean (κ1 + κ2)/2 = m1 + m2 is the trace of the block
 *    (= Σ_j w_ij κ_ij, the weighted mean of the normal curvatures), and is
 *    taken as the trace directly (DESIGN §2.4).
 *
 *    Accuracy: the trace needs no assumption about the directions, so the mean
 *    is good on any reasonable mesh (within 1 % on a midpoint icosphere, 2e-5
 *    on a cylinder). k1, k2 and the directions lean on the even sampling: a
 *    1-ring sheared by a few degrees is amplified 4× in k1 − k2 = 4(m1 − m2),
 *    e.g. up to 25 % on a midpoint icosphere or a diagonal-split quad grid
 *    (tests/test_curvature.c). That is Taubin's estimator, kept as specified.
 *
 * Cost: one pass over the faces fills a temporary table of cross products
 * (32 bytes per face, so each face's cross is computed once, not six times),
 * then one pass per vertex over its vf row. O(n + m) time, no global state.
 *
 * Degenerate cases never produce NaN/inf: faces with a repeated welded corner
 * and zero-area faces carry no weight; an edge of zero length, or one whose
 * tangent projection is below 1e-6 of its length (it points along N), is
 * skipped; no usable normal gives (0,0,1) and zero curvature; results are
 * clamped to ±FLT_MAX on the way to float.
 */

/* An edge whose tangent part is shorter than this fraction of its length
 * (squared: 1e-12) points along the normal; its T_ij would be noise. */
#define TANGENT_EPS2 1e-12
/* A summed normal shorter than this fraction of Σ|face cross| has cancelled
 * (e.g. two sheets of a non-manifold fan facing opposite ways). */
#define NORMAL_EPS 1e-12

static float to_float(double x)
{
    if (!(x == x)) /* NaN: unreachable by construction, kept as a guard. */
        return 0.0f;
    if (x > FLT_MAX)
        return FLT_MAX;
    if (x < -FLT_MAX)
        return -FLT_MAX;
    return (float)x;
}

static void store3(float *dst, const double v[3])
{
    dst[0] = to_float(v[0]);
    dst[1] = to_float(v[1]);
    dst[2] = to_float(v[2]);
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static void load(const mesh_topology_t *t, const float *positions, uint32_t w, double p[3])
{
    const float *s = positions + 3 * (size_t)t->welded_rep[w];
    p[0] = s[0];
    p[1] = s[1];
    p[2] = s[2];
}

static bool face_degenerate(const uint32_t *f)
{
    return f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
}

/* (b−a)×(c−a) of face f in its own corner order, so every vertex of the face
 * gets bit-identical values. */
static void face_cross(const mesh_topology_t *t, const float *positions, const uint32_t *f,
                       double c[3])
{
    double a[3], b[3], d[3], e1[3], e2[3];
    load(t, positions, f[0], a);
    load(t, positions, f[1], b);
    load(t, positions, f[2], d);
    for (int k = 0; k < 3; k++) {
        e1[k] = b[k] - a[k];
        e2[k] = d[k] - a[k];
    }
    cross3(e1, e2, c);
}

/* Caller mistakes get an error code, not an out-of-bounds read: every index
 * the computation follows is checked once, O(n + m). */
static int check_input(const mesh_topology_t *t, const float *positions)
{
    uint32_t wc = t->welded_count, fc = t->face_count;
    if (wc > t->vertex_count)
        return MT_ERR_INVALID;
    if (wc == 0) /* then no face can index a vertex */
        return fc ? MT_ERR_INVALID : 0;
    if (!positions || !t->welded_rep || !t->vf_offset || (fc && !t->faces))
        return MT_ERR_INVALID;
    for (uint32_t w = 0; w < wc; w++) {
        uint32_t r = t->welded_rep[w];
        if (r >= t->vertex_count)
            return MT_ERR_INVALID;
        const float *p = positions + 3 * (size_t)r;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return MT_ERR_INVALID;
        if (t->vf_offset[w + 1] < t->vf_offset[w])
            return MT_ERR_INVALID;
    }
    if (t->vf_offset[0] != 0 || (size_t)t->vf_offset[wc] > 3 * (size_t)fc)
        return MT_ERR_INVALID;
    if (t->vf_offset[wc] && !t->vf)
        return MT_ERR_INVALID;
    for (size_t i = 0; i < 3 * (size_t)fc; i++)
        if (t->faces[i] >= wc)
            return MT_ERR_INVALID;
    for (uint32_t w = 0; w < wc; w++)
        for (uint32_t k = t->vf_offset[w]; k < t->vf_offset[w + 1]; k++) {
            uint32_t f = t->vf[k];
            if (f >= fc)
                return MT_ERR_INVALID;
            const uint32_t *c = t->faces + 3 * (size_t)f;
            if (c[0] != w && c[1] != w && c[2] != w)
                return MT_ERR_INVALID;
        }
    return 0;
}

/* What one call reads: the topology, the positions and, per face, the cross
 * product (b−a)×(c−a) and its length (zero for a degenerate face), computed
 * once instead of once per corner and pass. */
typedef struct ctx {
    const mesh_topology_t *t;
    const float *positions;
    double *face; /* face_count×4: cross x, y, z, |cross| */
} ctx_t;

static void face_table(const ctx_t *x)
{
    for (uint32_t f = 0; f < x->t->face_count; f++) {
        const uint32_t *c = x->t->faces + 3 * (size_t)f;
        double *d = x->face + 4 * (size_t)f;
        if (face_degenerate(c)) {
            d[0] = d[1] = d[2] = d[3] = 0.0;
            continue;
        }
        face_cross(x->t, x->positions, c, d);
        d[3] = sqrt(dot3(d, d));
    }
}

/* Area-weighted normal (eq. 3.3) and barycentric area of welded vertex v.
 * Returns false (and N = (0,0,1)) when the normal is unusable. */
static bool vertex_normal(const ctx_t *x, uint32_t v, double n[3], double *area)
{
    const mesh_topology_t *t = x->t;
    double sum[3] = {0.0, 0.0, 0.0}, mag = 0.0;
    for (uint32_t k = t->vf_offset[v]; k < t->vf_offset[v + 1]; k++) {
        const double *c = x->face + 4 * (size_t)t->vf[k];
        sum[0] += c[0];
        sum[1] += c[1];
        sum[2] += c[2];
        mag += c[3];
    }
    *area = mag / 6.0; /* |cross| = 2·area, one third each */
    double len = sqrt(dot3(sum, sum));
    if (!(mag > 0.0) || !(len > NORMAL_EPS * mag)) {
        n[0] = 0.0, n[1] = 0.0, n[2] = 1.0;
        return false;
    }
    n[0] = sum[0] / len, n[1] = sum[1] / len, n[2] = sum[2] / len;
    return true;
}

/* Adds area·κ_ij·T_ij T_ijᵀ for edge d = v_j − v_i to the symmetric tensor m
 * (xx, xy, xz, yy, yz, zz) and the area to *wsum (eq. 3.4–3.6). */
static void add_edge(const double n[3], const double d[3], double area, double m[6],
                     double *wsum)
{
    double dd = dot3(d, d);
    if (!(dd > 0.0))
        return;
    double nd = dot3(n, d);
    double tv[3] = {d[0] - nd * n[0], d[1] - nd * n[1], d[2] - nd * n[2]};
    double tt = dot3(tv, tv);
    if (!(tt > TANGENT_EPS2 * dd))
        return;
    double kij = -2.0 * nd / dd; /* 2 Nᵀ(v_i − v_j)/|v_j − v_i|², sign: see note 3 */
    double s = area * kij / tt;  /* /tt normalises both copies of T_ij */
    m[0] += s * tv[0] * tv[0];
    m[1] += s * tv[0] * tv[1];
    m[2] += s * tv[0] * tv[2];
    m[3] += s * tv[1] * tv[1];
    m[4] += s * tv[1] * tv[2];
    m[5] += s * tv[2] * tv[2];
    *wsum += area;
}

/* Σ_j w_ij κ_ij T_ij T_ijᵀ at v (weights normalised). Returns false when no
 * edge carried weight. */
static bool vertex_tensor(const ctx_t *x, uint32_t v, const double n[3], double m[6])
{
    const mesh_topology_t *t = x->t;
    double pv[3], wsum = 0.0;
    memset(m, 0, 6 * sizeof *m);
    load(t, x->positions, v, pv);
    for (uint32_t k = t->vf_offset[v]; k < t->vf_offset[v + 1]; k++) {
        uint32_t fi = t->vf[k];
        double area = 0.5 * x->face[4 * (size_t)fi + 3];
        if (!(area > 0.0)) /* zero-area or degenerate */
            continue;
        const uint32_t *f = t->faces + 3 * (size_t)fi;
        for (int e = 0; e < 3; e++) {
            if (f[e] == v)
                continue;
            double pj[3], d[3];
            load(t, x->positions, f[e], pj);
            d[0] = pj[0] - pv[0], d[1] = pj[1] - pv[1], d[2] = pj[2] - pv[2];
            add_edge(n, d, area, m, &wsum);
        }
    }
    if (!(wsum > 0.0))
        return false;
    for (int i = 0; i < 6; i++)
        m[i] /= wsum;
    return true;
}

/* Tangent basis T̃1, T̃2: columns 2 and 3 of the Householder matrix
 * Q = I − 2WWᵀ/|W|², W = N + sign(N_x)·E1 (note 4). */
static void householder_frame(const double n[3], double t1[3], double t2[3])
{
    double w[3] = {n[0] + (n[0] >= 0.0 ? 1.0 : -1.0), n[1], n[2]};
    double s = 2.0 / dot3(w, w); /* |W|² >= 2 */
    t1[0] = -s * w[0] * w[1], t1[1] = 1.0 - s * w[1] * w[1], t1[2] = -s * w[2] * w[1];
    t2[0] = -s * w[0] * w[2], t2[1] = -s * w[1] * w[2], t2[2] = 1.0 - s * w[2] * w[2];
}

/* aᵀ M b for the packed symmetric m. */
static double quad_form(const double m[6], const double a[3], const double b[3])
{
    double mb[3] = {m[0] * b[0] + m[1] * b[1] + m[2] * b[2],
                    m[1] * b[0] + m[3] * b[1] + m[4] * b[2],
                    m[2] * b[0] + m[4] * b[1] + m[5] * b[2]};
    return dot3(a, mb);
}

/* Eigen-decomposition of the symmetric [[a, b], [b, c]]: e1 >= e2 and the
 * unit eigenvector (x, y) of e1 (note 5). */
static void sym2_eigen(double a, double b, double c, double *e1, double *e2, double *x,
                       double *y)
{
    double mid = 0.5 * (a + c), r = hypot(0.5 * (a - c), b);
    *e1 = mid + r;
    *e2 = mid - r;
    /* M − e1·I has rank <= 1; (e1 − c, b) and (b, e1 − a) are both in its null
     * space. Take the one with the larger norm (e1 − c >= e1 − a iff a >= c). */
    double vx, vy;
    if (a >= c)
        vx = *e1 - c, vy = b;
    else
        vx = b, vy = *e1 - a;
    double len = hypot(vx, vy);
    if (len > 0.0) {
        *x = vx / len;
        *y = vy / len;
    } else { /* isotropic: every direction is an eigenvector */
        *x = 1.0;
        *y = 0.0;
    }
}

static void vertex_curvature(const ctx_t *x, uint32_t v, curvature_t *out)
{
    double n[3], area, m[6], t1[3], t2[3];
    bool have_normal = vertex_normal(x, v, n, &area);
    householder_frame(n, t1, t2);

    double k1 = 0.0, k2 = 0.0, mean = 0.0, d1[3], d2[3];
    memcpy(d1, t1, sizeof d1);
    memcpy(d2, t2, sizeof d2);
    if (have_normal && vertex_tensor(x, v, n, m)) {
        double m11 = quad_form(m, t1, t1), m12 = quad_form(m, t1, t2), m22 = quad_form(m, t2, t2);
        double e1, e2, c, s;
        sym2_eigen(m11, m12, m22, &e1, &e2, &c, &s);
        k1 = 3.0 * e1 - e2; /* Taubin's relation, eq. 3.13 */
        k2 = 3.0 * e2 - e1;
        mean = m11 + m22; /* (k1 + k2)/2, DESIGN §2.4 */
        for (int i = 0; i < 3; i++) {
            d1[i] = c * t1[i] + s * t2[i];
            d2[i] = -s * t1[i] + c * t2[i];
        }
    }
    /* Q is a reflection, so make (dir1, dir2, N) right-handed explicitly. */
    double handed[3];
    cross3(d1, d2, handed);
    if (dot3(handed, n) < 0.0)
        d2[0] = -d2[0], d2[1] = -d2[1], d2[2] = -d2[2];

    if (!have_normal)
        out->fallback_count++;
    store3(out->normal + 3 * (size_t)v, n);
    store3(out->dir1 + 3 * (size_t)v, d1);
    store3(out->dir2 + 3 * (size_t)v, d2);
    out->k1[v] = to_float(k1);
    out->k2[v] = to_float(k2);
    out->mean[v] = to_float(mean);
    out->area[v] = to_float(area);
}

static float *alloc_f32(size_t count)
{
    return malloc(sizeof(float) * (count ? count : 1));
}

int curvature_taubin(const mesh_topology_t *t, const float *positions, curvature_t *out)
{
    if (!out)
        return MT_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!t)
        return MT_ERR_INVALID;
    int err = check_input(t, positions);
    if (err)
        return err;

    size_t n = t->welded_count;
    out->normal = alloc_f32(3 * n);
    out->dir1 = alloc_f32(3 * n);
    out->dir2 = alloc_f32(3 * n);
    out->k1 = alloc_f32(n);
    out->k2 = alloc_f32(n);
    out->mean = alloc_f32(n);
    out->area = alloc_f32(n);
    ctx_t x = {t, positions, malloc(sizeof(double) * 4 * ((size_t)t->face_count + 1))};
    if (!out->normal || !out->dir1 || !out->dir2 || !out->k1 || !out->k2 || !out->mean ||
        !out->area || !x.face) {
        free(x.face);
        curvature_free(out);
        return MT_ERR_NOMEM;
    }
    out->count = t->welded_count;
    face_table(&x);
    for (uint32_t v = 0; v < t->welded_count; v++)
        vertex_curvature(&x, v, out);
    free(x.face);
    return 0;
}

void curvature_free(curvature_t *c)
{
    if (!c)
        return;
    free(c->normal);
    free(c->k1);
    free(c->k2);
    free(c->dir1);
    free(c->dir2);
    free(c->mean);
    free(c->area);
    memset(c, 0, sizeof *c);
}

double curvature_area_weighted_mean(const curvature_t *c, const uint32_t *verts, uint32_t n)
{
    if (!c || !c->mean || !c->area || (n && !verts))
        return 0.0;
    double num = 0.0, den = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t v = verts[i];
        if (v >= c->count)
            continue;
        num += (double)c->area[v] * (double)c->mean[v];
        den += (double)c->area[v];
    }
    return den > 0.0 ? num / den : 0.0;
}
