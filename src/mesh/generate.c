/* Procedural meshes. */
#include "mesh/generate.h"

#include "core/error.h"

#include <math.h>

int mesh_generate_capsule(uint32_t rings, uint32_t segments, mesh_t *out)
{
    if (rings < 2 || segments < 3 || (uint64_t)rings * segments + 2 > MESH_MAX_VERTICES)
        return MT_ERR_RANGE;
    uint32_t nv = rings * segments + 2, nf = 2 * segments * rings;
    int err = mesh_alloc(out, nv, nf);
    if (err)
        return err;
    const double pi = 3.14159265358979323846;
    float *p = out->positions;
    for (uint32_t r = 0; r < rings; r++) {
        double t = (r + 1.0) / (rings + 1.0);
        double rad = 0.35 + 0.10 * sin(5.0 * pi * t) + 0.05 * t;
        double cap = sin(pi * t); /* pinches towards the poles */
        double y = 2.0 * t - 1.0;
        for (uint32_t s = 0; s < segments; s++) {
            double a = 2.0 * pi * s / segments;
            float *q = p + 3 * (r * segments + s);
            q[0] = (float)(rad * sqrt(cap) * cos(a));
            q[1] = (float)y;
            q[2] = (float)(-rad * sqrt(cap) * sin(a));
        }
    }
    uint32_t bottom = rings * segments, top = bottom + 1;
    p[3 * bottom + 0] = 0.0f, p[3 * bottom + 1] = -1.0f, p[3 * bottom + 2] = 0.0f;
    p[3 * top + 0] = 0.0f, p[3 * top + 1] = 1.0f, p[3 * top + 2] = 0.0f;

    uint32_t *f = out->faces;
    uint32_t n = 0;
    /* Counter-clockwise seen from outside: angle a grows towards -z from +x,
     * which is counter-clockwise seen from +y (above). */
    for (uint32_t r = 0; r + 1 < rings; r++)
        for (uint32_t s = 0; s < segments; s++) {
            uint32_t s1 = (s + 1) % segments;
            uint32_t a = r * segments + s, b = r * segments + s1;
            uint32_t c = (r + 1) * segments + s, d = (r + 1) * segments + s1;
            f[3 * n + 0] = a, f[3 * n + 1] = b, f[3 * n + 2] = d, n++;
            f[3 * n + 0] = a, f[3 * n + 1] = d, f[3 * n + 2] = c, n++;
        }
    for (uint32_t s = 0; s < segments; s++) {
        uint32_t s1 = (s + 1) % segments;
        f[3 * n + 0] = bottom, f[3 * n + 1] = s1, f[3 * n + 2] = s, n++;
        uint32_t base = (rings - 1) * segments;
        f[3 * n + 0] = top, f[3 * n + 1] = base + s, f[3 * n + 2] = base + s1, n++;
    }
    out->face_count = n;
    return 0;
}
