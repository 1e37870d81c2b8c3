/* arap-reach per iteration: warm-started rotations, the Woodbury global step, the energy and Anderson acceleration. */
#include "solver/arap_reach_internal.h"
#include "solver/lanes4.h"

#include "core/clock.h"
#include "solver/polar.h"

#include <math.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <stdlib.h>
#include <string.h>

/* Newton steps per local step (below), at most, and the step (radians)
 * after which the rotation counts as converged: the convergence is
 * quadratic, so the error left after a step of 1e-5 is about 1e-10. */
#define REACH_ROT_MAX_INNER 8
#define REACH_ROT_TOL 1e-5

/* ---- rotations ------------------------------------------------------------------ */

void reach_matrix_from_quat(const double q[4], double r[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    r[0] = 1 - 2 * (y * y + z * z), r[1] = 2 * (x * y + w * z), r[2] = 2 * (x * z - w * y);
    r[3] = 2 * (x * y - w * z), r[4] = 1 - 2 * (x * x + z * z), r[5] = 2 * (y * z + w * x);
    r[6] = 2 * (x * z + w * y), r[7] = 2 * (y * z - w * x), r[8] = 1 - 2 * (x * x + y * y);
}

void reach_quat_from_matrix(const double r[9], double q[4])
{
    /* R(i, j) = r[3j + i]. */
    double r00 = r[0], r11 = r[4], r22 = r[8], tr = r00 + r11 + r22, s;
    if (tr > 0) {
        s = 2 * sqrt(tr + 1);
        q[0] = s / 4, q[1] = (r[5] - r[7]) / s, q[2] = (r[6] - r[2]) / s, q[3] = (r[1] - r[3]) / s;
    } else if (r00 > r11 && r00 > r22) {
        s = 2 * sqrt(1 + r00 - r11 - r22);
        q[0] = (r[5] - r[7]) / s, q[1] = s / 4, q[2] = (r[3] + r[1]) / s, q[3] = (r[6] + r[2]) / s;
    } else if (r11 > r22) {
        s = 2 * sqrt(1 + r11 - r00 - r22);
        q[0] = (r[6] - r[2]) / s, q[1] = (r[3] + r[1]) / s, q[2] = s / 4, q[3] = (r[7] + r[5]) / s;
    } else {
        s = 2 * sqrt(1 + r22 - r00 - r11);
        q[0] = (r[1] - r[3]) / s, q[1] = (r[6] + r[2]) / s, q[2] = (r[7] + r[5]) / s, q[3] = s / 4;
    }
    double l = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int k = 0; k < 4; k++)
        q[k] /= l;
}

/* tr(Rᵀ M) and its gradient on SO(3), g = Σ_c r_c × m_c (columns): moving R
 * to exp([δ]×) R changes the trace by δ·g to first order. */
static double trace_and_gradient(const double r[9], const double m[9], double g[3])
{
    g[0] = g[1] = g[2] = 0.0;
    double t = 0.0;
    for (int c = 0; c < 3; c++) {
        const double *a = r + 3 * c, *b = m + 3 * c;
        g[0] += a[1] * b[2] - a[2] * b[1];
        g[1] += a[2] * b[0] - a[0] * b[2];
        g[2] += a[0] * b[1] - a[1] * b[0];
        t += a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    }
    return t;
}

/* One Newton step of f(R) = tr(RᵀM) on SO(3), in the body frame: with
 * S = RᵀM, f(R exp([δ]×)) = tr S + g·δ − ½ δᵀHδ + O(|δ|³) for
 * g = (S21 − S12, S02 − S20, S10 − S01) and H = tr(S) I − sym(S), so
 * δ = H⁻¹ g (by the adjugate of the symmetric 3×3 H: one division). Where H
 * is not positive definite (far from the maximum, a reflection) the
 * gradient step δ = g / tr(S) of Müller et al. 2016 is taken instead;
 * tr(S) <= 0 gives up (returns -1). The rotation is then q ⊗ (1, δ/2),
 * normalised (no trigonometry: the angle is 2 atan(|δ|/2), exact to third
 * order). Returns |δ|; *gain = ½ g·δ, the rise of f by the step to second
 * order when δ is the Newton step (0 otherwise). */
static double newton_step(double r[9], double q[4], const double m[9], double *trace, double *gain)
{
    double S[3][3];
#pragma GCC unroll 3
    for (int i = 0; i < 3; i++)
#pragma GCC unroll 3
        for (int j = 0; j < 3; j++)
            S[i][j] = r[3 * i] * m[3 * j] + r[3 * i + 1] * m[3 * j + 1] + r[3 * i + 2] * m[3 * j + 2];
    double tr = S[0][0] + S[1][1] + S[2][2];
    *trace = tr;
    *gain = 0.0;
    if (!(tr > 0))
        return -1.0;
    double g[3] = {S[2][1] - S[1][2], S[0][2] - S[2][0], S[1][0] - S[0][1]};
    double h00 = tr - S[0][0], h11 = tr - S[1][1], h22 = tr - S[2][2];
    double h01 = -0.5 * (S[0][1] + S[1][0]), h02 = -0.5 * (S[0][2] + S[2][0]), h12 = -0.5 * (S[1][2] + S[2][1]);
    /* Adjugate (symmetric) and determinant; H is positive definite iff its
     * leading minors are (Sylvester), with a margin relative to tr(S). */
    double a00 = h11 * h22 - h12 * h12, a01 = h02 * h12 - h01 * h22, a02 = h01 * h12 - h02 * h11;
    double a11 = h00 * h22 - h02 * h02, a12 = h01 * h02 - h00 * h12, a22 = h00 * h11 - h01 * h01;
    double det = h00 * a00 + h01 * a01 + h02 * a02, eps = 1e-12 * tr;
    double d[3];
    if (h00 > eps && a22 > eps * eps && det > eps * eps * eps) {
        double inv = 1.0 / det;
        d[0] = (a00 * g[0] + a01 * g[1] + a02 * g[2]) * inv;
        d[1] = (a01 * g[0] + a11 * g[1] + a12 * g[2]) * inv;
        d[2] = (a02 * g[0] + a12 * g[1] + a22 * g[2]) * inv;
        *gain = 0.5 * (g[0] * d[0] + g[1] * d[1] + g[2] * d[2]);
    } else {
        double inv = 1.0 / tr;
        d[0] = g[0] * inv, d[1] = g[1] * inv, d[2] = g[2] * inv;
    }
    double hx = 0.5 * d[0], hy = 0.5 * d[1], hz = 0.5 * d[2];
    double w = q[0], x = q[1], y = q[2], z = q[3];
    /* (w, v) ⊗ (1, h) */
    double nq[4] = {w - (x * hx + y * hy + z * hz), x + w * hx + (y * hz - z * hy), y + w * hy + (z * hx - x * hz),
                    z + w * hz + (x * hy - y * hx)};
    double il = 1.0 / sqrt(nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2] + nq[3] * nq[3]);
    for (int k = 0; k < 4; k++)
        q[k] = nq[k] * il;
    reach_matrix_from_quat(q, r);
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* The rotations of the clusters that the polar fallback takes (see
 * update_rotation): the exact polar decomposition of M + τR, tie-broken
 * towards the current R. Returns tr(RᵀM). */
static double rotation_fallback(reach_state_t *st, uint32_t c, const double m[9])
{
    double *r = st->rot + 9 * (size_t)c, *q = st->quat + 4 * (size_t)c, g[3], mt[9], tau = st->mp.tie[c];
    for (int k = 0; k < 9; k++)
        mt[k] = m[k] + tau * r[k];
    polar3_rotation(mt, r, NULL);
    reach_quat_from_matrix(r, q);
    reach_matrix_from_quat(q, r);
    st->polar_fallbacks++;
    return trace_and_gradient(r, m, g);
}

/* ---- four rotations at a time ---------------------------------------------------- */

/* Why lanes: a Newton step (newton_step) is one long chain of dependent
 * operations -- products, a division, a square root, the quaternion
 * product, another root and division, the matrix -- so a cluster at a
 * time leaves most of the core idle (about 200 cycles a step at ROI 10k,
 * 2.8 steps a cluster in bench deform's frames). Four clusters run the
 * same chain side by side in 4-wide vectors (GCC's vector extension;
 * AVX2 where the CPU has it, SSE2 pairs elsewhere, by target_clones), each
 * lane with exactly the scalar step's operations in the same order (no
 * contraction in C11 mode), so every rotation is bit for bit the scalar
 * one (measured: the same poses). A lane that has converged
 * keeps its values while the others go on; a lane that needs the scalar
 * path's tail (a final trace, the polar fallback) is finished by it. */
/* Square roots of four lanes: two SSE2 square roots (baseline x86-64, and
 * exact like sqrt) where there is SSE2, else one lane at a time. */
__attribute__((always_inline)) static inline void sqrt4(v4d_t *v)
{
#if defined(__SSE2__)
    for (int l = 0; l < LANES4; l += 2) {
        __m128d p = _mm_sqrt_pd(_mm_set_pd((*v)[l + 1], (*v)[l]));
        (*v)[l] = _mm_cvtsd_f64(p), (*v)[l + 1] = _mm_cvtsd_f64(_mm_unpackhi_pd(p, p));
    }
#else
    for (int l = 0; l < LANES4; l++)
        (*v)[l] = sqrt((*v)[l]);
#endif
}

/* r ← the rotation of q, lane by lane: reach_matrix_from_quat's
 * expressions in its order, so the bits are the stored matrix's (every
 * write of st->rot is reach_matrix_from_quat of st->quat, or the identity
 * of the unit quaternion). */
__attribute__((always_inline)) static inline void matrix4_from_quat(const v4d_t q[4], v4d_t r[9])
{
    v4d_t w = q[0], x = q[1], y = q[2], z = q[3];
    r[0] = 1.0 - 2.0 * (y * y + z * z), r[1] = 2.0 * (x * y + w * z), r[2] = 2.0 * (x * z - w * y);
    r[3] = 2.0 * (x * y - w * z), r[4] = 1.0 - 2.0 * (x * x + z * z), r[5] = 2.0 * (y * z + w * x);
    r[6] = 2.0 * (x * z + w * y), r[7] = 2.0 * (y * z - w * x), r[8] = 1.0 - 2.0 * (x * x + y * y);
}

/* Clusters c0..c0+3 towards the maxima of tr(RᵀM_l), M given as 9 vectors
 * (entry k of lane l: m[k][l]); what update_rotation does for one, lane by
 * lane, except that a step counts as converged by |δ|² <= tol² (the same
 * test but for the rounding of one square root). out[l] = tr(R_lᵀ M_l). */
__attribute__((always_inline)) static inline void rotations4(reach_state_t *st, uint32_t c0, const v4d_t m[9],
                                                            double out[LANES4])
{
    /* The quaternions as four vectors and a transpose; R from them (the
     * stored R is that function of q), not 52 doubles moved one by one.
     * Only q crosses a step: R is rebuilt from it at each step's start and
     * once after the last (the same expressions of the same q, so the same
     * bits), which keeps the nine vectors of R out of the live set across
     * the division and square root chain (with them, GCC 12 moved R, q and
     * the masks through the stack at every step). */
    v4d_t r[9], q[4], res = {0};
    v4d_t in[4];
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        load4(in + l, st->quat + 4 * (size_t)(c0 + l));
    transpose4(in, q);
    /* run: lanes still stepping; fin: lanes that converged (the others,
     * those that gave up at tr(S) <= 0 or ran out of steps, take the polar
     * fallback: one mask fewer carried across the steps); retrace:
     * converged lanes whose last step was not Newton's (their trace is
     * taken afresh, as update_rotation does). */
    const v4m_t none = {0};
    v4m_t run = ~none, fin = none, retrace = none;
    const double tol2 = REACH_ROT_TOL * REACH_ROT_TOL;
    for (int it = 0; it < REACH_ROT_MAX_INNER; it++) {
        v4d_t S[3][3];
        matrix4_from_quat(q, r);
#pragma GCC unroll 3
        for (int i = 0; i < 3; i++)
#pragma GCC unroll 3
            for (int j = 0; j < 3; j++)
                S[i][j] = r[3 * i] * m[3 * j] + r[3 * i + 1] * m[3 * j + 1] + r[3 * i + 2] * m[3 * j + 2];
        v4d_t tr = S[0][0] + S[1][1] + S[2][2];
        v4d_t g0 = S[2][1] - S[1][2], g1 = S[0][2] - S[2][0], g2 = S[1][0] - S[0][1];
        v4d_t h00 = tr - S[0][0], h11 = tr - S[1][1], h22 = tr - S[2][2];
        v4d_t h01 = -0.5 * (S[0][1] + S[1][0]), h02 = -0.5 * (S[0][2] + S[2][0]), h12 = -0.5 * (S[1][2] + S[2][1]);
        v4d_t a00 = h11 * h22 - h12 * h12, a01 = h02 * h12 - h01 * h22, a02 = h01 * h12 - h02 * h11;
        v4d_t a11 = h00 * h22 - h02 * h02, a12 = h01 * h02 - h00 * h12, a22 = h00 * h11 - h01 * h01;
        v4d_t det = h00 * a00 + h01 * a01 + h02 * a02, eps = 1e-12 * tr;
        v4m_t newton = (h00 > eps) & (a22 > eps * eps) & (det > eps * eps * eps);
        v4d_t ninv = 1.0 / det, ginv = 1.0 / tr;
        v4d_t n0 = (a00 * g0 + a01 * g1 + a02 * g2) * ninv, n1 = (a01 * g0 + a11 * g1 + a12 * g2) * ninv,
                 n2 = (a02 * g0 + a12 * g1 + a22 * g2) * ninv;
        v4d_t d0 = SEL4(newton, n0, g0 * ginv), d1 = SEL4(newton, n1, g1 * ginv), d2 = SEL4(newton, n2, g2 * ginv);
        v4d_t gain = SEL4(newton, 0.5 * (g0 * d0 + g1 * d1 + g2 * d2), (v4d_t){0});
        v4d_t hx = 0.5 * d0, hy = 0.5 * d1, hz = 0.5 * d2;
        v4d_t w = q[0], x = q[1], y = q[2], z = q[3];
        v4d_t nq[4] = {w - (x * hx + y * hy + z * hz), x + w * hx + (y * hz - z * hy), y + w * hy + (z * hx - x * hz),
                          z + w * hz + (x * hy - y * hx)};
        v4d_t il = nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2] + nq[3] * nq[3];
        sqrt4(&il);
        il = 1.0 / il;
        /* The step is taken where tr > 0 (else newton_step gives up before it). */
        v4m_t go = run & (tr > 0.0);
        q[0] = SEL4(go, nq[0] * il, q[0]), q[1] = SEL4(go, nq[1] * il, q[1]);
        q[2] = SEL4(go, nq[2] * il, q[2]), q[3] = SEL4(go, nq[3] * il, q[3]);
        /* A lane that did not step keeps its q, and R of it (the next
         * step's start) is the R it had (R is that function of q): no
         * select. */
        v4m_t done = go & (d0 * d0 + d1 * d1 + d2 * d2 <= tol2);
        res = SEL4(done, tr + gain, res);
        fin |= done;
        retrace |= done & ~(gain > 0.0);
        run &= go & ~done;
        long long any = 0;
        for (int l = 0; l < LANES4; l++)
            any |= run[l];
        if (!any)
            break;
    }
    v4m_t gave_up = ~fin;
    matrix4_from_quat(q, r);
    /* Back by transposes too: q whole, R's entries 0-3 and 4-7 as two
     * blocks, entry 8 one lane at a time. */
    v4d_t t[4];
    double *qo = st->quat + 4 * (size_t)c0, *ro = st->rot + 9 * (size_t)c0;
    transpose4(q, t);
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        store4(qo + 4 * l, t + l);
    transpose4(r, t);
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        store4(ro + 9 * l, t + l);
    transpose4(r + 4, t);
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        store4(ro + 9 * l + 4, t + l), ro[9 * l + 8] = r[8][l];
    for (int l = 0; l < LANES4; l++) {
        double *rl = st->rot + 9 * (size_t)(c0 + l), ml[9], g[3];
        out[l] = res[l];
        if (retrace[l] | gave_up[l]) {
            for (int k = 0; k < 9; k++)
                ml[k] = m[k][l];
            out[l] = gave_up[l] ? rotation_fallback(st, c0 + l, ml) : trace_and_gradient(rl, ml, g);
        }
    }
}

/* Moves the cluster's rotation to the one closest to M, warm-started from
 * the last: Newton steps on SO(3) (newton_step), which from the previous
 * iteration's rotation converge quadratically -- two usually reach the
 * maximiser to rounding, so that the fixed-point map of the iteration is a
 * function of the positions alone, which Anderson acceleration needs
 * (with inexact rotations it gained 1.4× instead of 7× in
 * tests/test_arap_reach.c's setting). A start where that fails (near the
 * antipode, a reflection) takes the exact polar decomposition of polar.h
 * with the tie-break of arap.c. Returns tr(RᵀM). */
static double update_rotation(reach_state_t *st, uint32_t c, const double m[9])
{
    double *r = st->rot + 9 * (size_t)c, *q = st->quat + 4 * (size_t)c, g[3];
    for (int it = 0; it < REACH_ROT_MAX_INNER; it++) {
        double tr, gain, step = newton_step(r, q, m, &tr, &gain);
        if (step < 0)
            break;
        /* A Newton step this short left f at its maximum to O(|δ|³) (about
         * 1e-15 relative): tr(RᵀM) there is tr + ½ g·δ, with no pass more. */
        if (step <= REACH_ROT_TOL && gain > 0)
            return tr + gain;
        if (step <= REACH_ROT_TOL)
            return trace_and_gradient(r, m, g);
    }
    return rotation_fallback(st, c, m);
}

/* st->xi ← st->x interleaved, so that each gather of the local step and of
 * the edge pass touches one cache line. */
REACH_CLONES static void interleave(reach_state_t *st)
{
    uint32_t nu = st->nu, r = 0;
    double *xi = st->xi;
    /* Four rows at a time while a row of x follows (store_rows4). */
    for (; r + LANES4 < nu; r += LANES4) {
        v4d_t c[3];
        load4(c, st->x + r), load4(c + 1, st->x + nu + r), load4(c + 2, st->x + 2 * (size_t)nu + r);
        store_rows4(c, xi + 3 * (size_t)r);
    }
    for (; r < nu; r++) {
        xi[3 * (size_t)r] = st->x[r];
        xi[3 * (size_t)r + 1] = st->x[nu + r];
        xi[3 * (size_t)r + 2] = st->x[2 * (size_t)nu + r];
    }
}

/* The covariance of cluster c from the interleaved positions. Nine named
 * accumulators, not an array: at -O2 the array stayed on the stack with a
 * load and a store per term (perf annotate at ROI 10k). */
static inline void covariance(const reach_maps_t *mp, const double *xi, uint32_t c, double m[9])
{
    const double *m0 = mp->cov0 + 9 * (size_t)c;
    double a0 = m0[0], a1 = m0[1], a2 = m0[2], a3 = m0[3], a4 = m0[4], a5 = m0[5], a6 = m0[6], a7 = m0[7],
           a8 = m0[8];
    for (uint32_t e = mp->cov_off[c]; e < mp->cov_off[c + 1]; e++) {
        const double *q = mp->cov_q + 3 * (size_t)e, *xr = xi + 3 * (size_t)mp->cov_row[e];
        double x0 = xr[0], x1 = xr[1], x2 = xr[2], q0 = q[0], q1 = q[1], q2 = q[2];
        a0 += x0 * q0, a1 += x1 * q0, a2 += x2 * q0;
        a3 += x0 * q1, a4 += x1 * q1, a5 += x2 * q1;
        a6 += x0 * q2, a7 += x1 * q2, a8 += x2 * q2;
    }
    m[0] = a0, m[1] = a1, m[2] = a2, m[3] = a3, m[4] = a4, m[5] = a5, m[6] = a6, m[7] = a7, m[8] = a8;
}

/* The covariances of clusters c..c+3 as rotations4 takes them (entry k of
 * lane l in m[k][l]). Each entry adds x_r q_jᵀ to column j: the row x_r is
 * one vector, so a column is one product and one sum per entry (nine named
 * scalars took three times the instructions, with the shuffles GCC made of
 * them), and three transposes hand the columns to the lanes. Every entry of
 * M sees the same sum in the same order as covariance(): the same bits. */
__attribute__((always_inline)) static inline void covariance4(const reach_maps_t *mp, const double *xi, uint32_t c,
                                                              v4d_t m[9])
{
    v4d_t col[3][LANES4]; /* col[j][l]: column j of lane l's M */
    for (int l = 0; l < LANES4; l++) {
        const double *m0 = mp->cov0 + 9 * (size_t)(c + (uint32_t)l);
        v4d_t a = {m0[0], m0[1], m0[2], 0.0}, b = {m0[3], m0[4], m0[5], 0.0}, d = {m0[6], m0[7], m0[8], 0.0};
        for (uint32_t e = mp->cov_off[c + (uint32_t)l]; e < mp->cov_off[c + (uint32_t)l + 1]; e++) {
            const double *q = mp->cov_q + 3 * (size_t)e;
            v4d_t x; /* lane 3 the next row's x (xi has a double of padding): summed into lane 3, unused */
            load4(&x, xi + 3 * (size_t)mp->cov_row[e]);
            a += x * q[0], b += x * q[1], d += x * q[2];
        }
        col[0][l] = a, col[1][l] = b, col[2][l] = d;
    }
    v4d_t t[4];
    for (int j = 0; j < 3; j++) {
        transpose4(col[j], t);
        m[3 * j] = t[0], m[3 * j + 1] = t[1], m[3 * j + 2] = t[2];
    }
}

/* Local step: every cluster's covariance from the current positions and its
 * rotation, four clusters at a time (rotations4). Returns Σ_c tr(R_cᵀ M_c),
 * the part of the energy that depends on R. */
REACH_CLONES static double local_pass(reach_state_t *st)
{
    const reach_maps_t *mp = &st->mp;
    const double *xi = st->xi;
    double trsum = 0.0;
    uint32_t c = 0;
    for (; c + LANES4 <= mp->m; c += LANES4) {
        v4d_t m[9];
        double out[LANES4];
        covariance4(mp, xi, c, m);
        rotations4(st, c, m, out);
        for (int l = 0; l < LANES4; l++)
            trsum += out[l];
    }
    for (; c < mp->m; c++) {
        double m[9];
        covariance(mp, xi, c, m);
        trsum += update_rotation(st, c, m);
    }
    return trsum;
}

static double local_step(reach_state_t *st)
{
    interleave(st);
    return local_pass(st);
}

/* b = b0 + Σ R_c u (the global step's right-hand side for the current
 * rotations). A row's three sums are one vector: R's columns are three
 * loads (the third from R + 5 turned by a lane), each entry two products
 * and sums of them, as the scalar bx += R0 u0 + R3 u1 + R6 u2 in that order:
 * the same bits, about half the instructions. */
REACH_CLONES static void assemble_rhs(reach_state_t *st)
{
    const reach_maps_t *mp = &st->mp;
    uint32_t nu = st->nu;
    double *b = st->b;
    for (uint32_t r = 0; r < nu; r++) {
        v4d_t acc = {mp->b0[r], mp->b0[nu + r], mp->b0[2 * (size_t)nu + r], 0.0};
        for (uint32_t e = mp->rhs_off[r]; e < mp->rhs_off[r + 1]; e++) {
            const double *R = st->rot + 9 * (size_t)mp->rhs_cl[e], *u = mp->rhs_u + 3 * (size_t)e;
            v4d_t c0, c1, c2;
            load4(&c0, R), load4(&c1, R + 3), load4(&c2, R + 5);
            c2 = SHUF4(c2, c2, 1, 2, 3, 0);
            acc += c0 * u[0] + c1 * u[1] + c2 * u[2];
        }
        b[r] = acc[0], b[nu + r] = acc[1], b[2 * (size_t)nu + r] = acc[2];
    }
}

/* Columns 0 .. count−1 of C applied to v (n_u×3 column-major) into out. */
static void apply_columns(const reach_state_t *st, const double *v, double *out, uint32_t count)
{
    uint32_t nu = st->nu;
    for (uint32_t j = 0; j < count; j++) {
        double s0 = 0, s1 = 0, s2 = 0;
        for (uint32_t e = st->coff[j]; e < st->coff[j + 1]; e++) {
            uint32_t r = st->crow[e];
            double w = st->cw[e];
            s0 += w * v[r], s1 += w * v[nu + r], s2 += w * v[2 * (size_t)nu + r];
        }
        out[3 * j] = s0, out[3 * j + 1] = s1, out[3 * j + 2] = s2;
    }
}

/* The centroids are C's first h columns. */
void reach_centroids(const reach_state_t *st, const double *v, double *out)
{
    apply_columns(st, v, out, st->h);
}

void reach_columns(const reach_state_t *st, const double *v, double *out)
{
    apply_columns(st, v, out, st->nc);
}

/* The target of column j: its handle's (limited) target for a centroid,
 * the rest value for an orientation mode (the disc keeps its rest
 * orientation, translated with the pull, as a hard handle does). */
static const double *column_target(const reach_state_t *st, uint32_t j)
{
    return j < st->h ? st->htarget + 3 * j : st->otarget + 3 * j;
}

/* Centroids of x, the pulls' energy Σ ρ_h, and the IRLS weights there:
 * ω = ρ'(r)/r = F / √(r² + r0²), stored as 1/ω (0 for hard handles), where
 * r² = |c_hᵀx − g_h|² + Σ_k |Xᵀd_k − √λ_k v_k|² is the handle's residual
 * over its columns: the disc's offset from its target and its turn, one
 * pseudo-Huber over both, so the whole pull (the per-vertex constraints'
 * sum) stays bounded by F. */
static double handle_weights(reach_state_t *st)
{
    reach_columns(st, st->x, st->cval);
    memcpy(st->hpos, st->cval, sizeof(double) * 3 * st->h);
    double r2[ARAP_REACH_MAX_HANDLES] = {0};
    for (uint32_t j = 0; j < st->nc; j++) {
        const double *c = st->cval + 3 * j, *t = column_target(st, j);
        double d0 = c[0] - t[0], d1 = c[1] - t[1], d2 = c[2] - t[2];
        r2[st->col_handle[j]] += d0 * d0 + d1 * d1 + d2 * d2;
    }
    double e = 0.0;
    for (uint32_t g = 0; g < st->h; g++) {
        double s = sqrt(r2[g] + st->r0[g] * st->r0[g]);
        double f = st->force[g] * st->pull_scale;
        st->invw[g] = st->par.hard ? 0.0 : s / f;
        e += st->par.hard ? 0.0 : f * (s - st->r0[g]);
    }
    return e;
}

/* ---- dense h×h Cholesky (the Woodbury and Anderson systems) ------------------- */

static int small_cholesky(double *a, uint32_t k)
{
    for (uint32_t j = 0; j < k; j++) {
        double s = a[(size_t)j * k + j];
        for (uint32_t p = 0; p < j; p++)
            s -= a[(size_t)p * k + j] * a[(size_t)p * k + j];
        if (!(s > 0))
            return -1;
        double l = sqrt(s);
        a[(size_t)j * k + j] = l;
        for (uint32_t i = j + 1; i < k; i++) {
            double v = a[(size_t)j * k + i];
            for (uint32_t p = 0; p < j; p++)
                v -= a[(size_t)p * k + i] * a[(size_t)p * k + j];
            a[(size_t)j * k + i] = v / l;
        }
    }
    return 0;
}

/* x (k entries, stride `stride`) ← (L Lᵀ)⁻¹ x. */
static void small_cholesky_solve(const double *l, uint32_t k, double *x, uint32_t stride)
{
    for (uint32_t i = 0; i < k; i++) {
        double v = x[(size_t)i * stride];
        for (uint32_t p = 0; p < i; p++)
            v -= l[(size_t)p * k + i] * x[(size_t)p * stride];
        x[(size_t)i * stride] = v / l[(size_t)i * k + i];
    }
    for (uint32_t i = k; i-- > 0;) {
        double v = x[(size_t)i * stride];
        for (uint32_t p = i + 1; p < k; p++)
            v -= l[(size_t)i * k + p] * x[(size_t)p * stride];
        x[(size_t)i * stride] = v / l[(size_t)i * k + i];
    }
}

/* v ← v + sign Σ_g W_g z_g (v n_u×3 column-major, z 3 per column of C,
 * sign ±1). Why a kernel: with four handles C has 12 columns (centroids and
 * orientation modes), and the column-by-column loop read and wrote all of v
 * once per column, scalar: 2.3 million instructions each for the step and
 * the volume direction at ROI 10k (callgrind). Here four rows at a time
 * stay in registers over every column (one load of W, three products and
 * three sums per column), and each entry still sees v + w z_0 + w z_1 ...
 * in the columns' order, so the bits are the loop's (sign −1: v + w(−z) is
 * v − wz exactly). */
/* C's columns at most: each handle's centroid and up to two orientation modes (arap_reach.c). */
#define REACH_MAX_COLUMNS (3 * ARAP_REACH_MAX_HANDLES)
REACH_CLONES static void add_w_columns(const reach_state_t *st, double *v, const double *z, double sign)
{
    uint32_t nc = st->nc, nu = st->nu;
    double *vx = v, *vy = v + nu, *vz = v + 2 * (size_t)nu;
    v4d_t zb[3 * REACH_MAX_COLUMNS];
    for (uint32_t k = 0; k < 3 * nc; k++) {
        double c = sign * z[k];
        zb[k] = (v4d_t){c, c, c, c};
    }
    uint32_t r = 0;
    for (; r + LANES4 <= nu; r += LANES4) {
        v4d_t a, b, c;
        load4(&a, vx + r), load4(&b, vy + r), load4(&c, vz + r);
        for (uint32_t g = 0; g < nc; g++) {
            v4d_t w;
            load4(&w, st->W + (size_t)g * nu + r);
            a += w * zb[3 * g], b += w * zb[3 * g + 1], c += w * zb[3 * g + 2];
        }
        store4(vx + r, &a), store4(vy + r, &b), store4(vz + r, &c);
    }
    for (; r < nu; r++)
        for (uint32_t g = 0; g < nc; g++) {
            double w = st->W[(size_t)g * nu + r];
            vx[r] += w * zb[3 * g][0], vy[r] += w * zb[3 * g + 1][0], vz[r] += w * zb[3 * g + 2][0];
        }
}

/* y ← y + W M⁻¹ (G − Cᵀy), M = S + Ω⁻¹: the exact solution of
 * (L + C Ω Cᵀ) x = b + C Ω G from y = L⁻¹ b (Woodbury), over C's nc
 * columns (each with its handle's ω). */
static int woodbury(reach_state_t *st, double *y)
{
    uint32_t nc = st->nc;
    if (!nc)
        return 0;
    for (uint32_t i = 0; i < nc; i++)
        for (uint32_t j = 0; j < nc; j++)
            st->M[(size_t)j * nc + i] =
                st->S[(size_t)j * nc + i] + (i == j ? st->invw[st->col_handle[i]] : 0.0);
    if (small_cholesky(st->M, nc))
        return MT_ERR_RANGE;
    reach_columns(st, y, st->hd);
    for (uint32_t j = 0; j < nc; j++)
        for (int q = 0; q < 3; q++)
            st->hd[3 * j + q] = column_target(st, j)[q] - st->hd[3 * j + q];
    for (int q = 0; q < 3; q++)
        small_cholesky_solve(st->M, nc, st->hd + q, 3);
    add_w_columns(st, y, st->hd, 1.0);
    return 0;
}

void reach_woodbury_direction(reach_state_t *st, double *u)
{
    uint32_t nc = st->nc;
    if (!nc)
        return;
    reach_columns(st, u, st->hd);
    for (int q = 0; q < 3; q++)
        small_cholesky_solve(st->M, nc, st->hd + q, 3);
    add_w_columns(st, u, st->hd, -1.0);
}

/* ---- energy ----------------------------------------------------------------------- */

/* Σ over edges with an unknown end of w |x_i − x_j|², each edge once; on
 * the way, the largest stretch log(l'/l) of the judged edges into
 * st->strain. Stretch only: what a pull tears is stretched; a squeeze is the
 * inside of a bend, which ARAP makes at every joint that turns. Four edges
 * at a time: their differences as rows, transposed into lanes for |d|²;
 * the weighted lengths are added to the sum edge by edge in order (the same
 * bits as one at a time), the largest ratio kept per lane (a maximum is
 * the same in any order). */
REACH_CLONES static double edge_term(reach_state_t *st)
{
    const double *x = st->xi; /* interleaved by the local step just before */
    const uint32_t *end = st->edge_end;
    double e = 0.0, r2max = 1.0;
    v4d_t m4 = {1.0, 1.0, 1.0, 1.0};
    uint32_t k = 0;
    for (; k + LANES4 <= st->edges; k += LANES4) {
        v4d_t d[LANES4], t[LANES4], w, il;
#pragma GCC unroll 4
        for (int l = 0; l < LANES4; l++) {
            v4d_t a, b; /* lane 3 unused (xi has a double of padding) */
            load4(&a, x + 3 * (size_t)end[2 * (k + l)]), load4(&b, x + 3 * (size_t)end[2 * (k + l) + 1]);
            d[l] = a - b;
        }
        transpose4(d, t);
        v4d_t l2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
        load4(&w, st->edge_w + k), load4(&il, st->edge_il + k);
        v4d_t we = w * l2, r2 = l2 * il; /* il: 0 for edges too short to judge */
        e += we[0], e += we[1], e += we[2], e += we[3];
        m4 = SEL4(r2 > m4, r2, m4);
    }
    for (int l = 0; l < LANES4; l++)
        r2max = m4[l] > r2max ? m4[l] : r2max;
    for (; k < st->edges; k++) {
        const double *a = x + 3 * (size_t)end[2 * k], *b = x + 3 * (size_t)end[2 * k + 1];
        double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2], l2 = d0 * d0 + d1 * d1 + d2 * d2;
        e += st->edge_w[k] * l2;
        double r2 = l2 * st->edge_il[k];
        r2max = r2 > r2max ? r2 : r2max;
    }
    st->strain = 0.5 * log(r2max);
    return e;
}

/* E(x, R) = ¼ Σ_i Σ_j w |e'_ij − R e_ij|² + Σ ρ_h, expanded as
 * ¼ (Σ w|e'|² + Σ w|e|² − 2 Σ_c tr(R_cᵀ M_c)) with Σ w|e'|² twice the
 * undirected edge sum. */
static double energy_of(reach_state_t *st, double trsum, double pulls)
{
    double quad = 2.0 * (edge_term(st) + st->fixed_energy) + st->rest_energy - 2.0 * trsum;
    return 0.25 * (quad > 0 ? quad : 0.0) + pulls;
}

double reach_energy(reach_state_t *st)
{
    /* The rotations as they are (no local step): E(x, R). */
    interleave(st);
    const reach_maps_t *mp = &st->mp;
    const double *x = st->x;
    uint32_t nu = st->nu;
    double trsum = 0.0;
    for (uint32_t c = 0; c < mp->m; c++) {
        double m[9], g[3];
        memcpy(m, mp->cov0 + 9 * (size_t)c, sizeof m);
        for (uint32_t e = mp->cov_off[c]; e < mp->cov_off[c + 1]; e++) {
            uint32_t row = mp->cov_row[e];
            const double *q = mp->cov_q + 3 * (size_t)e;
            for (int col = 0; col < 3; col++) {
                m[3 * col] += x[row] * q[col];
                m[3 * col + 1] += x[nu + row] * q[col];
                m[3 * col + 2] += x[2 * (size_t)nu + row] * q[col];
            }
        }
        trsum += trace_and_gradient(st->rot + 9 * (size_t)c, m, g);
    }
    double pulls = 0.0;
    double *saved = st->invw; /* handle_weights writes the IRLS weights: keep them */
    double tmp[ARAP_REACH_MAX_HANDLES];
    st->invw = tmp;
    pulls = handle_weights(st);
    st->invw = saved;
    return energy_of(st, trsum, pulls);
}

/* ---- Anderson acceleration --------------------------------------------------------- */

void reach_aa_free(reach_state_t *st)
{
    free(st->aa.dF), free(st->aa.dG), free(st->aa.f_prev), free(st->aa.g_prev);
    memset(&st->aa, 0, sizeof st->aa);
}

int reach_aa_alloc(reach_state_t *st)
{
    if (st->aa.dF)
        return 0;
    size_t n3 = 3 * (size_t)(st->nu ? st->nu : 1);
    st->aa.dF = malloc(sizeof(double) * n3 * REACH_AA_DEPTH);
    st->aa.dG = malloc(sizeof(double) * n3 * REACH_AA_DEPTH);
    st->aa.f_prev = malloc(sizeof(double) * n3);
    st->aa.g_prev = malloc(sizeof(double) * n3);
    if (!st->aa.dF || !st->aa.dG || !st->aa.f_prev || !st->aa.g_prev) {
        reach_aa_free(st);
        return MT_ERR_NOMEM;
    }
    reach_aa_reset(st);
    return 0;
}

void reach_aa_reset(reach_state_t *st)
{
    st->aa.len = st->aa.head = 0;
    st->aa.have_prev = 0;
    st->aa.extrapolated = 0;
    st->aa.energy_prev = INFINITY;
}

/* Four partial sums: one sum waits on each addition's latency (at -O2 the
 * loop is not vectorised), and Anderson takes 2m of these dots over 3n
 * values per iteration. The order differs from a plain loop only by
 * rounding, which Anderson's regularised normal equations do not feel. */
static double dot(const double *a, const double *b, size_t n)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
        s2 += a[i + 2] * b[i + 2];
        s3 += a[i + 3] * b[i + 3];
    }
    for (; i < n; i++)
        s0 += a[i] * b[i];
    return (s0 + s1) + (s2 + s3);
}

/* Given g = G(x) in st->b, sets the next x: Anderson's extrapolation
 * x⁺ = g − ΔG θ, θ = argmin |f − ΔF θ| (normal equations, lightly
 * regularised), or plain x⁺ = g without a history or acceleration. */
static void aa_step(reach_state_t *st)
{
    reach_aa_t *aa = &st->aa;
    size_t n3 = 3 * (size_t)st->nu;
    double *x = st->x;
    const double *g = st->b;
    if (!aa->dF || st->par.no_acceleration) {
        memcpy(x, g, sizeof(double) * n3);
        return;
    }
    uint32_t col = aa->head;
    double *df = aa->dF + col * n3, *dg = aa->dG + col * n3;
    for (size_t i = 0; i < n3; i++) {
        double f = g[i] - x[i];
        if (aa->have_prev) {
            df[i] = f - aa->f_prev[i];
            dg[i] = g[i] - aa->g_prev[i];
        }
        aa->f_prev[i] = f;
        aa->g_prev[i] = g[i];
    }
    if (aa->have_prev) {
        if (aa->len < REACH_AA_DEPTH)
            aa->len++;
        aa->head = (aa->head + 1) % REACH_AA_DEPTH;
        for (uint32_t j = 0; j < aa->len; j++) {
            double v = dot(df, aa->dF + j * n3, n3);
            aa->gram[col * REACH_AA_DEPTH + j] = aa->gram[j * REACH_AA_DEPTH + col] = v;
        }
    }
    aa->have_prev = 1;
    memcpy(x, g, sizeof(double) * n3);
    aa->extrapolated = 0;
    uint32_t k = aa->len;
    if (!k)
        return;
    double a[REACH_AA_DEPTH * REACH_AA_DEPTH], th[REACH_AA_DEPTH], dmax = 0.0;
    for (uint32_t i = 0; i < k; i++)
        dmax = fmax(dmax, aa->gram[i * REACH_AA_DEPTH + i]);
    if (!(dmax > 0))
        return;
    for (uint32_t i = 0; i < k; i++) {
        for (uint32_t j = 0; j < k; j++)
            a[j * k + i] = aa->gram[j * REACH_AA_DEPTH + i] + (i == j ? 1e-10 * dmax : 0.0);
        th[i] = dot(aa->dF + i * n3, aa->f_prev, n3);
    }
    if (small_cholesky(a, k))
        return;
    small_cholesky_solve(a, k, th, 1);
    for (uint32_t j = 0; j < k; j++) {
        const double *dgj = aa->dG + j * n3;
        double t = th[j];
        for (size_t i = 0; i < n3; i++)
            x[i] -= t * dgj[i];
    }
    aa->extrapolated = 1;
}

/* ---- the iteration ---------------------------------------------------------------- */

/* The strain limit, a controller on the pulls' scale: where some edge is
 * stretched by more than par.max_strain (log l'/l), the scale is lowered
 * in proportion (by at most 30% at a time: right after a jump of the finger
 * the strain overshoots before the rotations catch up); where the largest
 * strain is below 80% of the limit, it is raised in proportion (by at most
 * half) back towards full force; in between it stays, so it settles. Every
 * change of the scale is a new fixed-point map (the acceleration starts
 * again), so it acts once every REACH_STRAIN_PERIOD iterations, counted
 * across solves, and at the first iteration after the targets moved
 * (`first`; arap_reach.c's reach_solve) -- in the app, once a frame while a
 * finger moves. Returns 1 when the scale changed. */
#define REACH_STRAIN_PERIOD 8u
static int strain_control(reach_state_t *st, int first)
{
    double lim = st->par.max_strain, old = st->pull_scale;
    if (!st->h || st->par.hard || !(lim > 0))
        return 0;
    if (!first && ++st->strain_clock < REACH_STRAIN_PERIOD)
        return 0;
    st->strain_clock = 0;
    if (st->strain > lim) {
        double f = lim / st->strain;
        st->pull_scale *= f < 0.7 ? 0.7 : f;
        st->pull_limited++;
    } else if (st->strain < 0.8 * lim && st->pull_scale < 1.0) {
        double f = st->strain > 0 ? 0.9 * lim / st->strain : 1.5;
        st->pull_scale = fmin(1.0, st->pull_scale * (f > 1.5 ? 1.5 : f));
    }
    return st->pull_scale != old;
}

/* A change of the pull's scale by at most this much (|log s'/s|) keeps
 * Anderson's history. The controller acts at the start of every solve, so
 * with one iteration a frame (ROI 10k) it acts every iteration while some
 * edge is past the limit, lowering the scale by a few percent at a time:
 * restarting the acceleration at each of those turned it off for the whole
 * descent (bench deform's far pull at ROI 10k with four handles, 158
 * solves to the converged pose; 124 with the history kept, the same pose
 * and strains). The history of a map this close is still a good secant
 * model (the difference is a few percent of the pulls, a rank-h change of
 * the global step), and the energy safeguard, whose baseline is taken at
 * the new scale, undoes any step it spoils. A larger change (the
 * controller's 30% cut after a jump of the finger) restarts it. */
#define REACH_AA_KEEP_SCALE 0.1

int reach_iterate(reach_state_t *st, int first, double *step, double *t_local, double *t_global, mt_diag_t *d)
{
    double t0 = mt_now();
    double trsum = local_step(st), pulls = handle_weights(st);
    double e = st->h ? energy_of(st, trsum, pulls) : 0.0;
    if (st->aa.extrapolated) {
        /* The safeguard of Peng et al. 2018: an extrapolated iterate whose
         * energy is above the last accepted one is replaced by the plain
         * iterate G(x_prev), and the history starts again. */
        double slack = 1e-10 * fabs(st->aa.energy_prev) + 1e-14 * st->rest_energy;
        if (e > st->aa.energy_prev + slack) {
            memcpy(st->x, st->aa.g_prev, sizeof(double) * 3 * st->nu);
            reach_aa_reset(st);
            st->aa_rejected++;
            trsum = local_step(st);
            pulls = handle_weights(st);
            e = energy_of(st, trsum, pulls);
        }
    }
    double scale_before = st->pull_scale;
    if (strain_control(st, first)) {
        /* Another pull is another energy: past a small change the history
         * is of another map (REACH_AA_KEEP_SCALE). */
        if (fabs(log(st->pull_scale / scale_before)) > REACH_AA_KEEP_SCALE)
            reach_aa_reset(st);
        double p2 = handle_weights(st);
        e += p2 - pulls;
    }
    st->aa.energy_prev = e;
    assemble_rhs(st);
    double t1 = mt_now();
    /* While the volume projection is active its direction is solved for with b. */
    int cols = reach_volume_prepare(st, st->b + 3 * (size_t)st->nu) ? 6 : 3;
    int rc = sparse_factor_solve_rows(st->sys.ctx, st->sys.factor, st->b, st->b, (uint32_t)cols, d);
    if (rc)
        return rc;
    if (woodbury(st, st->b))
        return mt_diag_set(d, MT_ERR_RANGE, "the handle system is singular (internal error)");
    reach_volume_project(st, st->b, cols == 6 ? st->b + 3 * (size_t)st->nu : NULL);
    uint32_t nu = st->nu;
    double s2 = 0.0;
    for (uint32_t r = 0; r < nu; r++) {
        double dx = st->b[r] - st->x[r], dy = st->b[nu + r] - st->x[nu + r],
               dz = st->b[2 * (size_t)nu + r] - st->x[2 * (size_t)nu + r];
        double q = dx * dx + dy * dy + dz * dz;
        if (q > s2)
            s2 = q;
    }
    *step = sqrt(s2);
    aa_step(st);
    *t_local += t1 - t0;
    *t_global += mt_now() - t1;
    return 0;
}
