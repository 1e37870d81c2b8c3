/* Shape diameter per patch (Shapira, Shamir, Cohen-Or 2008), sampled, for telling thick parts from thin ones. */
#include "core/error.h"
#include "mesh/bvh.h"
#include "mesh/salient_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/*
 * The shape diameter function at a surface point is the typical length of rays
 * cast inwards in a cone around the inward normal until they leave the volume
 * (Shapira et al. 2008, §3: a 120° cone, the mean of the rays within one standard
 * deviation of the median). It is the local thickness: an arm is thinner than
 * the torso it leaves, a fin thinner than the body, whether or not the junction
 * is concave. Here it is cast from about SDF_SAMPLES vertices spread over the
 * mesh, RING_RAYS + 1 rays each (the inward normal and a ring at CONE_DEG), the
 * median of the hits is the vertex's diameter, and the hierarchy compares
 * area-weighted means of log diameters, so that contrasts are ratios of
 * thickness.
 */

#define SDF_SAMPLES 6000u
#define RING_RAYS 8
#define CONE_DEG 30.0

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* An orthonormal tangent pair of unit n. */
static void tangent_frame(const double *n, double *t1, double *t2)
{
    double a[3] = {fabs(n[0]) < 0.9 ? 1.0 : 0.0, fabs(n[0]) < 0.9 ? 0.0 : 1.0, 0.0};
    t1[0] = n[1] * a[2] - n[2] * a[1];
    t1[1] = n[2] * a[0] - n[0] * a[2];
    t1[2] = n[0] * a[1] - n[1] * a[0];
    double l = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int c = 0; c < 3; c++)
        t1[c] /= l;
    t2[0] = n[1] * t1[2] - n[2] * t1[1];
    t2[1] = n[2] * t1[0] - n[0] * t1[2];
    t2[2] = n[0] * t1[1] - n[1] * t1[0];
}

int sal_vertex_sdf(const sal_features_t *f, const mesh_topology_t *t, double *log_sdf)
{
    uint32_t n = f->n;
    float *pos = malloc(sizeof(float) * 3 * (n ? n : 1));
    bvh_t *bvh = NULL;
    int err = MT_ERR_NOMEM;
    if (!pos)
        goto out;
    for (uint32_t v = 0; v < 3 * n; v++)
        pos[v] = (float)f->pos[v];
    if ((err = bvh_build(pos, n, t->faces, t->face_count, &bvh, NULL)))
        goto out;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t v = 0; v < n; v++)
        for (int c = 0; c < 3; c++) {
            if (f->pos[3 * v + c] < lo[c])
                lo[c] = f->pos[3 * v + c];
            if (f->pos[3 * v + c] > hi[c])
                hi[c] = f->pos[3 * v + c];
        }
    double diag = n ? sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                           (hi[2] - lo[2]) * (hi[2] - lo[2]))
                    : 0.0;
    const double ca = cos(CONE_DEG * M_PI / 180.0), sa = sin(CONE_DEG * M_PI / 180.0);
    const double skip = 1e-4 * diag; /* hits closer than this are the vertex's own fan */
    /* Every stride-th vertex: the ray count stays bounded on big meshes, and
     * the stride is far finer than any part. */
    uint32_t stride = n > SDF_SAMPLES ? (n + SDF_SAMPLES - 1) / SDF_SAMPLES : 1;
    for (uint32_t v = 0; v < n; v++) {
        log_sdf[v] = NAN;
        if (v % stride != 0 || f->component[v] == MESH_NONE || f->area[v] <= 0.0)
            continue;
        const double *nv = f->normal + 3 * v;
        double in[3] = {-nv[0], -nv[1], -nv[2]}, t1[3], t2[3];
        tangent_frame(in, t1, t2);
        float hits[RING_RAYS + 1];
        int nh = 0;
        for (int r = 0; r <= RING_RAYS; r++) {
            double dir[3];
            if (r == 0) {
                memcpy(dir, in, sizeof dir);
            } else {
                double ang = 2.0 * M_PI * (r - 1) / RING_RAYS, c = cos(ang), s = sin(ang);
                for (int k = 0; k < 3; k++)
                    dir[k] = ca * in[k] + sa * (c * t1[k] + s * t2[k]);
            }
            float d[3];
            for (int k = 0; k < 3; k++)
                d[k] = (float)dir[k];
            /* The first hits may be the vertex's own fan (a saddle or concave
             * vertex dips below its tangent plane): step past them. */
            double along = skip;
            for (int tries = 0; tries < 4; tries++) {
                float o[3];
                for (int k = 0; k < 3; k++)
                    o[k] = (float)(f->pos[3 * v + k] + along * dir[k]);
                bvh_hit_t hit;
                if (!bvh_raycast(bvh, pos, o, d, INFINITY, &hit))
                    break;
                const uint32_t *tri = t->faces + 3 * (size_t)hit.face;
                if (tri[0] == v || tri[1] == v || tri[2] == v || hit.t <= skip) {
                    along += hit.t + skip;
                    continue;
                }
                hits[nh++] = (float)(along + hit.t);
                break;
            }
        }
        if (nh < 3)
            continue; /* an open mesh seen from outside, or a sliver: no thickness */
        qsort(hits, (size_t)nh, sizeof hits[0], cmp_float);
        double med = hits[nh / 2];
        if (med > 0.0)
            log_sdf[v] = log(med);
    }
    err = 0;
out:
    bvh_destroy(&bvh);
    free(pos);
    return err;
}
