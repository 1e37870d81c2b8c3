/* Area-weighted per-vertex normals, recomputed every frame the positions change. */
#include "mesh/normals.h"

#include <math.h>
#include <string.h>

uint32_t mesh_vertex_normals(const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf,
                             float *normals_out)
{
    float *n = normals_out;
    memset(n, 0, (size_t)nv * 3 * sizeof(float));
    /* Accumulating the unnormalised face normal (|cross| = 2·area) gives the
     * area weighting for free (Max 1999 compares this with angle weights). */
    for (uint32_t f = 0; f < nf; f++) {
        uint32_t a = faces[3 * f], b = faces[3 * f + 1], c = faces[3 * f + 2];
        if (a >= nv || b >= nv || c >= nv)
            continue;
        const float *pa = pos + 3 * (size_t)a, *pb = pos + 3 * (size_t)b,
                    *pc = pos + 3 * (size_t)c;
        float e1x = pb[0] - pa[0], e1y = pb[1] - pa[1], e1z = pb[2] - pa[2];
        float e2x = pc[0] - pa[0], e2y = pc[1] - pa[1], e2z = pc[2] - pa[2];
        float cx = e1y * e2z - e1z * e2y;
        float cy = e1z * e2x - e1x * e2z;
        float cz = e1x * e2y - e1y * e2x;
        float *na = n + 3 * (size_t)a, *nb = n + 3 * (size_t)b, *nc = n + 3 * (size_t)c;
        na[0] += cx, na[1] += cy, na[2] += cz;
        nb[0] += cx, nb[1] += cy, nb[2] += cz;
        nc[0] += cx, nc[1] += cy, nc[2] += cz;
    }
    uint32_t zero = 0;
    for (uint32_t v = 0; v < nv; v++) {
        float *p = n + 3 * (size_t)v;
        /* Scale by the largest component first so that the squared length
         * neither underflows (tiny meshes) nor overflows (huge ones). */
        float m = fmaxf(fabsf(p[0]), fmaxf(fabsf(p[1]), fabsf(p[2])));
        if (m > 0.0f && isfinite(m) && !isnan(p[0]) && !isnan(p[1]) && !isnan(p[2])) {
            float x = p[0] / m, y = p[1] / m, z = p[2] / m;
            float inv = 1.0f / sqrtf(x * x + y * y + z * z);
            p[0] = x * inv, p[1] = y * inv, p[2] = z * inv;
        } else {
            p[0] = p[1] = p[2] = 0.0f;
            zero++;
        }
    }
    return zero;
}
