/* Generated test shapes with known answers (a dumbbell with a concave neck), for the segmentation tests. */
#include "helpers.h"

#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

#define R 1.0
#define C 1.3
#define RN 0.3

static double profile(double y)
{
    double r = 0.0;
    for (int s = -1; s <= 1; s += 2) {
        double d = y - s * C;
        if (fabs(d) < R) {
            double q = sqrt(R * R - d * d);
            if (q > r)
                r = q;
        }
    }
    if (fabs(y) <= C && RN > r)
        r = RN;
    return r;
}

void mt_test_dumbbell(uint32_t rings, uint32_t segments, double dx, int flip, struct mesh *m)
{
    uint32_t v0 = m->vertex_count, f0 = m->face_count;
    uint32_t nv = rings * segments + 2, nf = 2 * segments * rings;
    mesh_t g = {0};
    assert_int_equal(mesh_alloc(&g, v0 + nv, f0 + nf), 0);
    if (v0) {
        memcpy(g.positions, m->positions, sizeof(float) * 3 * v0);
        memcpy(g.faces, m->faces, sizeof(uint32_t) * 3 * f0);
    }
    double ytop = C + R;
    float *p = g.positions + 3 * v0;
    uint32_t bottom = v0 + rings * segments, top = bottom + 1;
    for (uint32_t i = 0; i < rings; i++) {
        double y = -ytop + 2.0 * ytop * (i + 1) / (rings + 1);
        double r = profile(y);
        for (uint32_t j = 0; j < segments; j++) {
            double a = 2.0 * M_PI * j / segments;
            float *q = p + 3 * (i * segments + j);
            q[0] = (float)(dx + r * cos(a));
            q[1] = (float)y;
            q[2] = (float)(-r * sin(a));
        }
    }
    float *qb = p + 3 * (rings * segments), *qt = qb + 3;
    qb[0] = qt[0] = (float)dx;
    qb[1] = (float)-ytop, qt[1] = (float)ytop;
    qb[2] = qt[2] = 0.0f;
    uint32_t *f = g.faces + 3 * f0;
#define TRI(a, b, c)                                                                                           \
    do {                                                                                                       \
        f[0] = (a), f[1] = flip ? (c) : (b), f[2] = flip ? (b) : (c);                                          \
        f += 3;                                                                                                \
    } while (0)
    for (uint32_t j = 0; j < segments; j++) {
        uint32_t j1 = (j + 1) % segments;
        TRI(bottom, v0 + j1, v0 + j);
        TRI(top, v0 + (rings - 1) * segments + j, v0 + (rings - 1) * segments + j1);
        for (uint32_t i = 0; i + 1 < rings; i++) {
            uint32_t a = v0 + i * segments + j, b = v0 + i * segments + j1;
            TRI(a, b, a + segments);
            TRI(b, b + segments, a + segments);
        }
    }
#undef TRI
    mesh_free(m);
    *m = g;
}
