/* 3×3 signed SVD (one-sided Jacobi + Givens QR) and closest rotation (scaled Newton). */
#include "solver/polar.h"

#include <math.h>
#include <string.h>

/* A pair (p, q) counts as orthogonal when (b_p·b_q)² <= TOL² |b_p|² |b_q|²:
 * the cosine of the angle between the columns is below 1e-15, a few ulps.
 * Jacobi converges quadratically, so this costs one sweep more than a loose
 * tolerance and makes U, V orthonormal to rounding. */
#define POLAR3_TOL2 1e-30

static const double identity3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

/* Columns p and q of a column-major 3×3 matrix are a + 3p and a + 3q. */
static inline void rotate_columns(double *a, int p, int q, double c, double s)
{
    double *x = a + 3 * p, *y = a + 3 * q;
    for (int k = 0; k < 3; k++) {
        double xp = x[k], yq = y[k];
        x[k] = c * xp - s * yq;
        y[k] = s * xp + c * yq;
    }
}

/* Swaps columns p and q and negates the new column q, so that a determinant
 * (and "V is a rotation") is preserved. */
static inline void swap_columns(double *a, int p, int q)
{
    double *x = a + 3 * p, *y = a + 3 * q;
    for (int k = 0; k < 3; k++) {
        double t = x[k];
        x[k] = y[k];
        y[k] = -t;
    }
}

static inline double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Givens rotation on rows p and q of B (column-major) that zeroes B(q, col),
 * accumulated into U as U ← U Gᵀ so that U B stays equal to M V. When both
 * entries are zero the rotation is the identity, which is what makes the QR
 * well defined for rank-deficient B (McAdams et al. 2011). */
static inline void givens_qr_step(double *b, double *u, int p, int q, int col)
{
    double a0 = b[3 * col + p], b0 = b[3 * col + q];
    double rho2 = a0 * a0 + b0 * b0;
    if (rho2 == 0.0)
        return;
    double inv = 1.0 / sqrt(rho2);
    double c = a0 * inv, s = b0 * inv;
    for (int k = 0; k < 3; k++) { /* rows p, q of B, every column */
        double bp = b[3 * k + p], bq = b[3 * k + q];
        b[3 * k + p] = c * bp + s * bq;
        b[3 * k + q] = -s * bp + c * bq;
    }
    for (int k = 0; k < 3; k++) { /* columns p, q of U, every row */
        double up = u[3 * p + k], uq = u[3 * q + k];
        u[3 * p + k] = c * up + s * uq;
        u[3 * q + k] = -s * up + c * uq;
    }
}

int polar3_svd(const double m[9], double u[9], double s[3], double v[9])
{
    double sum = 0.0;
    for (int k = 0; k < 9; k++)
        sum += m[k];
    if (!isfinite(sum)) { /* any NaN or infinity (inf - inf is NaN too) */
        memcpy(u, identity3, sizeof identity3);
        memcpy(v, identity3, sizeof identity3);
        s[0] = s[1] = s[2] = 0.0;
        return -1;
    }

    /* Scale by a power of two (exact) so that the largest entry is in
     * [0.5, 1): the Gram entries below are squares and products of squares,
     * which would overflow or underflow for entries beyond ~1e±75. */
    double amax = 0.0;
    for (int k = 0; k < 9; k++)
        amax = fmax(amax, fabs(m[k]));
    int e2 = 0;
    if (amax > 0.0)
        frexp(amax, &e2);
    double b[9], scale = ldexp(1.0, -e2);
    for (int k = 0; k < 9; k++)
        b[k] = m[k] * scale;
    memcpy(v, identity3, sizeof identity3);

    /* One-sided Jacobi (Hestenes 1958): rotate column pairs of B = M V until
     * they are mutually orthogonal. Each rotation is the Jacobi rotation of
     * the 2×2 Gram matrix [α γ; γ β] of the pair, computed from the current
     * columns (Golub & Van Loan, Alg. 8.4.1 for the stable tangent). */
    static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    int sweep = 0;
    while (sweep < POLAR3_MAX_SWEEPS) {
        sweep++;
        int rotated = 0;
        for (int k = 0; k < 3; k++) {
            int p = pairs[k][0], q = pairs[k][1];
            double alpha = dot3(b + 3 * p, b + 3 * p);
            double beta = dot3(b + 3 * q, b + 3 * q);
            double gamma = dot3(b + 3 * p, b + 3 * q);
            if (gamma * gamma <= POLAR3_TOL2 * alpha * beta)
                continue;
            double zeta = (beta - alpha) / (2.0 * gamma);
            double t = fabs(zeta) > 1e100
                           ? 0.5 / zeta
                           : copysign(1.0, zeta) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
            double c = 1.0 / sqrt(1.0 + t * t), sn = c * t;
            rotate_columns(b, p, q, c, sn);
            rotate_columns(v, p, q, c, sn);
            rotated = 1;
        }
        if (!rotated)
            break;
    }

    /* Sort by decreasing column norm; each swap keeps det V = +1. */
    double n0 = dot3(b, b), n1 = dot3(b + 3, b + 3), n2 = dot3(b + 6, b + 6), tn;
    if (n0 < n1) {
        swap_columns(b, 0, 1), swap_columns(v, 0, 1);
        tn = n0, n0 = n1, n1 = tn;
    }
    if (n0 < n2) {
        swap_columns(b, 0, 2), swap_columns(v, 0, 2);
        tn = n0, n0 = n2, n2 = tn;
    }
    if (n1 < n2) {
        swap_columns(b, 1, 2), swap_columns(v, 1, 2);
    }

    /* QR of B by Givens rotations: B = U R with U a rotation. The columns of
     * B are orthogonal, so R is diagonal up to rounding; R(0,0) and R(1,1)
     * come out non-negative and R(2,2) carries the sign of det M. */
    memcpy(u, identity3, sizeof identity3);
    givens_qr_step(b, u, 0, 1, 0);
    givens_qr_step(b, u, 0, 2, 0);
    givens_qr_step(b, u, 1, 2, 1);
    double unscale = ldexp(1.0, e2);
    s[0] = b[0] * unscale;
    s[1] = b[4] * unscale;
    s[2] = b[8] * unscale;
    return sweep;
}

static inline void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Scaled Newton iteration for the orthogonal polar factor (Higham 1986,
 * "Computing the polar decomposition -- with applications", with his
 * Frobenius-norm scaling ζ = (|X⁻¹|_F / |X|_F)^½): X ← (ζX + ζ⁻¹X⁻ᵀ)/2, where X⁻ᵀ
 * is the cofactor matrix (columns b×c, c×a, a×b of X = [a b c]) over det X. It
 * converges quadratically to U Vᵀ and keeps det X > 0 when it starts there.
 * `x` has entries below 1. Gives up (returns 0) on the first step when
 * det X <= POLAR3_NEWTON_MIN_DET × (RMS singular value)³ -- the conditioning
 * where more than ~8 steps would be needed -- or when it does not converge;
 * otherwise returns the steps used. */
static int polar_newton(double *x)
{
    int scaled = 1;
    for (int it = 1; it <= POLAR3_MAX_NEWTON; it++) {
        double c[9];
        cross3(x + 3, x + 6, c);
        cross3(x + 6, x, c + 3);
        cross3(x, x + 3, c + 6);
        double det = dot3(x, c);
        double a = 0.5, b = 0.5 / det;
        if (scaled) {
            /* ζ² = |X⁻¹|_F / |X|_F = |cof X|_F / (det |X|_F). */
            double nx = 0.0, nc = 0.0;
            for (int k = 0; k < 9; k++)
                nx += x[k] * x[k], nc += c[k] * c[k];
            if (it == 1 && !(det > POLAR3_NEWTON_MIN_DET * (nx / 3.0) * sqrt(nx / 3.0)))
                return 0;
            double zeta = sqrt(sqrt(nc / nx) / det);
            a = 0.5 * zeta;
            b = 0.5 / (det * zeta);
        }
        double d2 = 0.0;
        for (int k = 0; k < 9; k++) {
            double nxk = a * x[k] + b * c[k];
            double dk = nxk - x[k];
            d2 += dk * dk;
            x[k] = nxk;
        }
        /* The error after a step is about the square of the step before it:
         * once a step is below 1e-8 the iterate is orthogonal to rounding. */
        if (d2 <= 1e-16)
            return it;
        if (d2 < 1e-4)
            scaled = 0; /* scaling only helps far from convergence */
    }
    return 0;
}

int polar3_rotation(const double m[9], double r[9], double s_out[9])
{
    double sum = 0.0, amax = 0.0;
    for (int k = 0; k < 9; k++)
        sum += m[k], amax = fmax(amax, fabs(m[k]));
    int rc = 0;
    if (isfinite(sum) && amax > 0.0) {
        int e2;
        frexp(amax, &e2);
        double x[9], c[9], scale = ldexp(1.0, -e2), nx2 = 0.0;
        for (int k = 0; k < 9; k++)
            x[k] = m[k] * scale, nx2 += x[k] * x[k];
        /* Start from X = M + cof(M)/|M|_F. With the signed SVD M = U diag(s) Vᵀ,
         * cof M = U diag(s2 s3, s1 s3, s1 s2) Vᵀ, so X has the same singular
         * vectors -- the same rotation U Vᵀ -- and signed singular values
         * s_k + (product of the other two)/|M|_F. Its smallest is about
         * s2 + s3, which is positive whenever the closest rotation is unique:
         * a flat covariance (s3 = 0, every ARAP cell on a planar patch) and a
         * mild reflection (s3 < 0, |s3| well below s2) become well-conditioned
         * matrices with det > 0 that Newton handles, instead of singular or
         * reflected ones that need the SVD. */
        cross3(x + 3, x + 6, c);
        cross3(x + 6, x, c + 3);
        cross3(x, x + 3, c + 6);
        double alpha = 1.0 / sqrt(nx2);
        for (int k = 0; k < 9; k++)
            x[k] += alpha * c[k];
        rc = polar_newton(x);
        if (rc > 0)
            memcpy(r, x, sizeof x);
    }
    if (rc == 0) {
        double u[9], v[9], sv[3];
        rc = polar3_svd(m, u, sv, v);
        /* R = U Vᵀ: R(i, j) = Σ_k U(i, k) V(j, k). */
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 3; i++)
                r[3 * j + i] = u[i] * v[j] + u[3 + i] * v[3 + j] + u[6 + i] * v[6 + j];
    }
    if (s_out) {
        if (rc < 0) {
            memset(s_out, 0, sizeof(double) * 9);
            return rc;
        }
        double st[9]; /* Rᵀ M: (i, j) = column i of R · column j of M */
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 3; i++)
                st[3 * j + i] = dot3(r + 3 * i, m + 3 * j);
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 3; i++)
                s_out[3 * j + i] = 0.5 * (st[3 * j + i] + st[3 * i + j]);
    }
    return rc;
}
