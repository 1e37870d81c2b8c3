/* The real root of smallest |λ| of a cubic (thesis eq. 3.29), robust to degenerate and badly scaled coefficients. */
#include "solver/volume.h"

#include <float.h>
#include <math.h>
#include <stdint.h>

/* ---- the real cubic ------------------------------------------------------ */

/* p[j] is the coefficient of x^j (the reverse of the thesis' order). */
static inline double poly_eval(const double *p, int deg, double x)
{
    double v = p[deg];
    for (int j = deg - 1; j >= 0; j--)
        v = v * x + p[j];
    return v;
}

static inline double poly_deriv(const double *p, int deg, double x)
{
    double v = deg * p[deg];
    for (int j = deg - 1; j >= 1; j--)
        v = v * x + j * p[j];
    return v;
}

/* Sum of |terms| at x: the scale of the rounding error of poly_eval there. */
static inline double poly_abs(const double *p, int deg, double x)
{
    double v = fabs(p[deg]), ax = fabs(x);
    for (int j = deg - 1; j >= 0; j--)
        v = v * ax + fabs(p[j]);
    return v;
}

/* Newton steps that are kept only while they reduce |P| (a polish that can
 * never make a root worse). */
static double newton_polish(const double *p, int deg, double x)
{
    double fx = poly_eval(p, deg, x);
    for (int it = 0; it < 4 && fx != 0.0; it++) {
        double dx = poly_deriv(p, deg, x);
        if (dx == 0.0 || !isfinite(dx))
            break;
        double y = x - fx / dx, fy = poly_eval(p, deg, y);
        if (!(fabs(fy) < fabs(fx)))
            break;
        x = y, fx = fy;
    }
    return x;
}

/* The root of P in [lo, hi], where P is monotone and P(lo), P(hi) differ in
 * sign (or one is zero): Newton's method, falling back to bisection whenever a
 * step leaves the bracket or does not shrink it fast enough (rtsafe). */
static double bracketed_root(const double *p, int deg, double lo, double hi)
{
    double flo = poly_eval(p, deg, lo), fhi = poly_eval(p, deg, hi);
    if (flo == 0.0)
        return lo;
    if (fhi == 0.0)
        return hi;
    double x = 0.5 * (lo + hi), prev_width = hi - lo;
    for (int it = 0; it < 500; it++) {
        double fx = poly_eval(p, deg, x);
        if (fx == 0.0)
            return x;
        if ((fx < 0.0) == (flo < 0.0))
            lo = x, flo = fx;
        else
            hi = x;
        double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi)
            break; /* lo and hi are adjacent doubles */
        double dx = poly_deriv(p, deg, x), next = mid;
        if (dx != 0.0) {
            double nx = x - fx / dx;
            if (nx > lo && nx < hi && fabs(nx - x) < 0.5 * prev_width)
                next = nx;
        }
        prev_width = fabs(next - x);
        if (next == x)
            break;
        x = next;
    }
    return x;
}

/* Roots of a quadratic without cancellation (the citardauq pair). Returns the
 * number of real roots written to r (0, 1 or 2). A discriminant that is
 * negative only by rounding counts as a double root. */
static int quadratic_roots(double a, double b, double c, double r[2])
{
    double disc = b * b - 4.0 * a * c;
    double tol = 8.0 * DBL_EPSILON * (b * b + fabs(4.0 * a * c));
    if (disc < 0.0) {
        if (-disc > tol)
            return 0;
        disc = 0.0;
    }
    double q = -0.5 * (b + copysign(sqrt(disc), b));
    if (q == 0.0) { /* b = 0 and disc = 0: c = 0 too, a double root at 0 */
        r[0] = 0.0;
        return 1;
    }
    r[0] = q / a;
    r[1] = c / q;
    return 2;
}

int cubic_smallest_real_root(const double c[4], double *root)
{
    if (root)
        *root = 0.0;
    if (!c || !root)
        return MT_ERR_INVALID;
    for (int i = 0; i < 4; i++)
        if (!isfinite(c[i]))
            return MT_ERR_INVALID;
    if (c[3] == 0.0)
        return 0; /* λ = 0 solves it, and nothing is smaller */
    double p[4] = {c[3], c[2], c[1], c[0]};
    int deg = 3;
    while (deg > 0 && p[deg] == 0.0)
        deg--;
    if (deg == 0)
        return MT_ERR_RANGE; /* a nonzero constant */

    /* Scale λ = 2^k x so that every root has |x| <= 1 (Fujiwara's bound
     * 2 max |p_j/p_D|^(1/(D-j)), with the constant term halved, rounded up to
     * a power of two), then scale the coefficients by one power of two so the
     * largest is in [1, 2). Both scalings are exact, so the roots of the
     * scaled polynomial are those of the input; nothing overflows, whatever
     * the magnitudes (computed from exponents, never from the quotients). */
    double lead = log2(fabs(p[deg])), bound = -INFINITY;
    for (int j = 0; j < deg; j++) {
        if (p[j] == 0.0)
            continue;
        double e = (log2(fabs(p[j])) - lead - (j == 0 ? 1.0 : 0.0)) / (double)(deg - j);
        bound = fmax(bound, e);
    }
    int k = (int)ceil(bound) + 1;
    int ex[4], emax = INT32_MIN;
    for (int j = 0; j <= deg; j++) {
        if (p[j] == 0.0)
            continue;
        ex[j] = ilogb(p[j]) + j * k;
        if (ex[j] > emax)
            emax = ex[j];
    }
    double q[4] = {0.0, 0.0, 0.0, 0.0};
    for (int j = 0; j <= deg; j++)
        if (p[j] != 0.0)
            q[j] = ldexp(ldexp(p[j], -ilogb(p[j])), ex[j] - emax);

    double cand[5];
    int nc = 0;
    if (deg == 1) {
        cand[nc++] = -q[0] / q[1];
    } else if (deg == 2) {
        nc = quadratic_roots(q[2], q[1], q[0], cand);
    } else {
        /* The critical points split [-2, 2] (which holds every root) into at
         * most three monotone pieces; each piece with a sign change holds
         * exactly one root. A critical value that is zero within the rounding
         * of its evaluation is a double root that the sign test would miss. */
        double crit[2], edge[4] = {-2.0, 0.0, 0.0, 2.0};
        int ncrit = quadratic_roots(3.0 * q[3], 2.0 * q[2], q[1], crit);
        int ne = 2;
        if (ncrit == 2) {
            double a = fmax(-2.0, fmin(2.0, fmin(crit[0], crit[1])));
            double b = fmax(-2.0, fmin(2.0, fmax(crit[0], crit[1])));
            edge[1] = a, edge[2] = b, edge[3] = 2.0, ne = 4;
        } else {
            edge[1] = 2.0;
        }
        for (int i = 1; i + 1 < ne; i++) {
            double x = edge[i];
            if (fabs(poly_eval(q, 3, x)) <= 8.0 * DBL_EPSILON * poly_abs(q, 3, x))
                cand[nc++] = x;
        }
        for (int i = 0; i + 1 < ne; i++) {
            double lo = edge[i], hi = edge[i + 1];
            if (!(hi > lo))
                continue;
            double flo = poly_eval(q, 3, lo), fhi = poly_eval(q, 3, hi);
            if ((flo < 0.0 && fhi < 0.0) || (flo > 0.0 && fhi > 0.0))
                continue;
            cand[nc++] = bracketed_root(q, 3, lo, hi);
        }
    }
    if (nc == 0)
        return MT_ERR_RANGE;
    double best = INFINITY;
    for (int i = 0; i < nc; i++) {
        double x = newton_polish(q, deg, cand[i]);
        if (fabs(x) < fabs(best))
            best = x;
    }
    *root = ldexp(best, k);
    return 0;
}
