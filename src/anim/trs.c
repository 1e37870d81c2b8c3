/* Node transforms: a similarity matrix as glTF translation / rotation / uniform scale, and their LINEAR interpolation. */
#include "anim/anim.h"

#include <math.h>

void anim_trs_from_matrix(const float m[16], anim_trs_t *out)
{
    /* A = the upper 3×3 (column-major: A[r][c] = m[c*4+r]). */
    double a[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            a[r][c] = m[c * 4 + r];
    double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                 a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    double s = cbrt(det);
    if (!(fabs(s) > 1e-30))
        s = 1.0; /* singular: keep the rotation part readable; the error check reports it */
    double q[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            q[r][c] = a[r][c] / s;
    /* Shepperd's method: pick the largest of w², x², y², z² to divide by. */
    double tr = q[0][0] + q[1][1] + q[2][2], x, y, z, w;
    if (tr > q[0][0] && tr > q[1][1] && tr > q[2][2]) {
        double k = 2.0 * sqrt(1.0 + tr);
        w = 0.25 * k;
        x = (q[2][1] - q[1][2]) / k;
        y = (q[0][2] - q[2][0]) / k;
        z = (q[1][0] - q[0][1]) / k;
    } else if (q[0][0] >= q[1][1] && q[0][0] >= q[2][2]) {
        double k = 2.0 * sqrt(fmax(1e-300, 1.0 + q[0][0] - q[1][1] - q[2][2]));
        w = (q[2][1] - q[1][2]) / k;
        x = 0.25 * k;
        y = (q[0][1] + q[1][0]) / k;
        z = (q[0][2] + q[2][0]) / k;
    } else if (q[1][1] >= q[2][2]) {
        double k = 2.0 * sqrt(fmax(1e-300, 1.0 + q[1][1] - q[0][0] - q[2][2]));
        w = (q[0][2] - q[2][0]) / k;
        x = (q[0][1] + q[1][0]) / k;
        y = 0.25 * k;
        z = (q[1][2] + q[2][1]) / k;
    } else {
        double k = 2.0 * sqrt(fmax(1e-300, 1.0 + q[2][2] - q[0][0] - q[1][1]));
        w = (q[1][0] - q[0][1]) / k;
        x = (q[0][2] + q[2][0]) / k;
        y = (q[1][2] + q[2][1]) / k;
        z = 0.25 * k;
    }
    double n = sqrt(x * x + y * y + z * z + w * w);
    if (!(n > 0.0))
        x = y = z = 0.0, w = n = 1.0;
    if (w < 0.0)
        n = -n; /* the w >= 0 hemisphere: one canonical sign */
    out->r[0] = (float)(x / n);
    out->r[1] = (float)(y / n);
    out->r[2] = (float)(z / n);
    out->r[3] = (float)(w / n);
    out->s = (float)s;
    out->t[0] = m[12];
    out->t[1] = m[13];
    out->t[2] = m[14];
}

void anim_trs_to_matrix(const anim_trs_t *trs, double m[16])
{
    double x = trs->r[0], y = trs->r[1], z = trs->r[2], w = trs->r[3], s = trs->s;
    double n = x * x + y * y + z * z + w * w;
    double k = n > 0.0 ? 2.0 / n : 0.0;
    double r[3][3] = {
        {1 - k * (y * y + z * z), k * (x * y - z * w), k * (x * z + y * w)},
        {k * (x * y + z * w), 1 - k * (x * x + z * z), k * (y * z - x * w)},
        {k * (x * z - y * w), k * (y * z + x * w), 1 - k * (x * x + y * y)},
    };
    for (int c = 0; c < 3; c++) {
        for (int row = 0; row < 3; row++)
            m[c * 4 + row] = r[row][c] * s;
        m[c * 4 + 3] = 0.0;
    }
    m[12] = trs->t[0];
    m[13] = trs->t[1];
    m[14] = trs->t[2];
    m[15] = 1.0;
}

void anim_trs_lerp(const anim_trs_t *a, const anim_trs_t *b, double u, anim_trs_t *out)
{
    for (int i = 0; i < 3; i++)
        out->t[i] = (float)(a->t[i] + u * ((double)b->t[i] - a->t[i]));
    out->s = (float)(a->s + u * ((double)b->s - a->s));
    /* Slerp on the shorter arc, as glTF's LINEAR rotation: a·b < 0 uses -b. */
    double dot = 0.0;
    for (int i = 0; i < 4; i++)
        dot += (double)a->r[i] * b->r[i];
    double sign = dot < 0.0 ? -1.0 : 1.0;
    dot = fabs(dot);
    double wa, wb;
    if (dot > 0.9999995) {
        wa = 1.0 - u; /* nearly equal: the linear blend is the slerp to double precision */
        wb = u;
    } else {
        double th = acos(dot), sn = sin(th);
        wa = sin((1.0 - u) * th) / sn;
        wb = sin(u * th) / sn;
    }
    double q[4], n = 0.0;
    for (int i = 0; i < 4; i++) {
        q[i] = wa * a->r[i] + sign * wb * b->r[i];
        n += q[i] * q[i];
    }
    n = sqrt(n);
    for (int i = 0; i < 4; i++)
        out->r[i] = (float)(n > 0.0 ? q[i] / n : (i == 3));
}
