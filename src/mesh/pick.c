/* Picking math: unprojection of touch points through (proj·view)⁻¹ and the screen-parallel drag plane. */
#include "mesh/pick.h"

#include <math.h>
#include <stddef.h>

/* Inverse by cofactor expansion in double precision (the far plane of a
 * perspective matrix makes proj·view badly scaled; float cofactors lose the
 * digits that unprojecting the far point needs). Column-major in and out;
 * the formula is the same for either layout since (Mᵀ)⁻¹ = (M⁻¹)ᵀ. */
static bool inverse_d(const double m[16], double inv[16])
{
    inv[0] = m[5] * m[10] * m[15] - m[5] * m[11] * m[14] - m[9] * m[6] * m[15] +
             m[9] * m[7] * m[14] + m[13] * m[6] * m[11] - m[13] * m[7] * m[10];
    inv[4] = -m[4] * m[10] * m[15] + m[4] * m[11] * m[14] + m[8] * m[6] * m[15] -
             m[8] * m[7] * m[14] - m[12] * m[6] * m[11] + m[12] * m[7] * m[10];
    inv[8] = m[4] * m[9] * m[15] - m[4] * m[11] * m[13] - m[8] * m[5] * m[15] +
             m[8] * m[7] * m[13] + m[12] * m[5] * m[11] - m[12] * m[7] * m[9];
    inv[12] = -m[4] * m[9] * m[14] + m[4] * m[10] * m[13] + m[8] * m[5] * m[14] -
              m[8] * m[6] * m[13] - m[12] * m[5] * m[10] + m[12] * m[6] * m[9];
    inv[1] = -m[1] * m[10] * m[15] + m[1] * m[11] * m[14] + m[9] * m[2] * m[15] -
             m[9] * m[3] * m[14] - m[13] * m[2] * m[11] + m[13] * m[3] * m[10];
    inv[5] = m[0] * m[10] * m[15] - m[0] * m[11] * m[14] - m[8] * m[2] * m[15] +
             m[8] * m[3] * m[14] + m[12] * m[2] * m[11] - m[12] * m[3] * m[10];
    inv[9] = -m[0] * m[9] * m[15] + m[0] * m[11] * m[13] + m[8] * m[1] * m[15] -
             m[8] * m[3] * m[13] - m[12] * m[1] * m[11] + m[12] * m[3] * m[9];
    inv[13] = m[0] * m[9] * m[14] - m[0] * m[10] * m[13] - m[8] * m[1] * m[14] +
              m[8] * m[2] * m[13] + m[12] * m[1] * m[10] - m[12] * m[2] * m[9];
    inv[2] = m[1] * m[6] * m[15] - m[1] * m[7] * m[14] - m[5] * m[2] * m[15] +
             m[5] * m[3] * m[14] + m[13] * m[2] * m[7] - m[13] * m[3] * m[6];
    inv[6] = -m[0] * m[6] * m[15] + m[0] * m[7] * m[14] + m[4] * m[2] * m[15] -
             m[4] * m[3] * m[14] - m[12] * m[2] * m[7] + m[12] * m[3] * m[6];
    inv[10] = m[0] * m[5] * m[15] - m[0] * m[7] * m[13] - m[4] * m[1] * m[15] +
              m[4] * m[3] * m[13] + m[12] * m[1] * m[7] - m[12] * m[3] * m[5];
    inv[14] = -m[0] * m[5] * m[14] + m[0] * m[6] * m[13] + m[4] * m[1] * m[14] -
              m[4] * m[2] * m[13] - m[12] * m[1] * m[6] + m[12] * m[2] * m[5];
    inv[3] = -m[1] * m[6] * m[11] + m[1] * m[7] * m[10] + m[5] * m[2] * m[11] -
             m[5] * m[3] * m[10] - m[9] * m[2] * m[7] + m[9] * m[3] * m[6];
    inv[7] = m[0] * m[6] * m[11] - m[0] * m[7] * m[10] - m[4] * m[2] * m[11] +
             m[4] * m[3] * m[10] + m[8] * m[2] * m[7] - m[8] * m[3] * m[6];
    inv[11] = -m[0] * m[5] * m[11] + m[0] * m[7] * m[9] + m[4] * m[1] * m[11] -
              m[4] * m[3] * m[9] - m[8] * m[1] * m[7] + m[8] * m[3] * m[5];
    inv[15] = m[0] * m[5] * m[10] - m[0] * m[6] * m[9] - m[4] * m[1] * m[10] +
              m[4] * m[2] * m[9] + m[8] * m[1] * m[6] - m[8] * m[2] * m[5];

    double det = m[0] * inv[0] + m[1] * inv[4] + m[2] * inv[8] + m[3] * inv[12];
    if (!(det != 0.0) || !isfinite(det))
        return false;
    double r = 1.0 / det;
    for (int i = 0; i < 16; i++) {
        inv[i] *= r;
        if (!isfinite(inv[i]))
            return false;
    }
    return true;
}

static void to_d(const mat4_t *m, double out[16])
{
    for (int i = 0; i < 16; i++)
        out[i] = m->m[i];
}

/* a·b for column-major double matrices. */
static void mul_d(const double a[16], const double b[16], double out[16])
{
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += a[k * 4 + row] * b[c * 4 + k];
            out[c * 4 + row] = s;
        }
}

/* m·(x, y, z, w), dehomogenised into out[3]; false when w' is 0 or not finite. */
static bool apply_d(const double m[16], const double p[4], double out[3])
{
    double r[4];
    for (int row = 0; row < 4; row++)
        r[row] = m[row] * p[0] + m[4 + row] * p[1] + m[8 + row] * p[2] + m[12 + row] * p[3];
    if (!(r[3] != 0.0) || !isfinite(r[3]))
        return false;
    for (int k = 0; k < 3; k++) {
        out[k] = r[k] / r[3];
        if (!isfinite(out[k]))
            return false;
    }
    return true;
}

static bool finite_m4(const mat4_t *m)
{
    for (int i = 0; i < 16; i++)
        if (!isfinite(m->m[i]))
            return false;
    return true;
}

static bool finite_v3(vec3_t v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

int pick_mat4_inverse(const mat4_t *m, mat4_t *out)
{
    if (m == NULL || out == NULL)
        return MT_ERR_INVALID;
    double a[16], inv[16];
    to_d(m, a);
    if (!inverse_d(a, inv))
        return MT_ERR_RANGE;
    for (int i = 0; i < 16; i++)
        out->m[i] = (float)inv[i];
    return 0;
}

/* The ray in double precision: origin and unit direction. */
static int ray_d(const mat4_t *view, const mat4_t *proj, float sx, float sy, double o[3],
                 double dir[3])
{
    if (view == NULL || proj == NULL || !isfinite(sx) || !isfinite(sy) || !finite_m4(view) ||
        !finite_m4(proj))
        return MT_ERR_INVALID;
    double v[16], p[16], pv[16], inv[16];
    to_d(view, v);
    to_d(proj, p);
    mul_d(p, v, pv);
    if (!inverse_d(pv, inv))
        return MT_ERR_RANGE;
    /* Vulkan NDC: x right, y down, so the top-left touch (0,0) is NDC (-1,-1);
     * m4_perspective's negated y scale makes view-space +y come out on top. */
    double nx = 2.0 * sx - 1.0, ny = 2.0 * sy - 1.0;
    double nearp[3], farp[3];
    if (!apply_d(inv, (double[4]){nx, ny, 0.0, 1.0}, nearp) ||
        !apply_d(inv, (double[4]){nx, ny, 1.0, 1.0}, farp))
        return MT_ERR_RANGE;
    double d[3] = {farp[0] - nearp[0], farp[1] - nearp[1], farp[2] - nearp[2]};
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(len > 0.0) || !isfinite(len))
        return MT_ERR_RANGE;
    for (int k = 0; k < 3; k++) {
        o[k] = nearp[k];
        dir[k] = d[k] / len;
    }
    return 0;
}

int pick_ray_from_touch(const mat4_t *view, const mat4_t *proj, float sx, float sy,
                        pick_ray_t *out)
{
    if (out == NULL)
        return MT_ERR_INVALID;
    double o[3], d[3];
    int rc = ray_d(view, proj, sx, sy, o, d);
    if (rc < 0)
        return rc;
    out->origin = v3((float)o[0], (float)o[1], (float)o[2]);
    out->dir = v3((float)d[0], (float)d[1], (float)d[2]);
    return 0;
}

vec3_t pick_camera_forward(const mat4_t *view)
{
    /* The third row of the rotation is -forward (m4_look_at). */
    return v3_norm(v3(-view->m[2], -view->m[6], -view->m[10]));
}

vec3_t pick_camera_position(const mat4_t *view)
{
    /* view = [R | t] with R orthonormal: eye = -Rᵀ t. */
    const float *m = view->m;
    float tx = m[12], ty = m[13], tz = m[14];
    return v3(-(m[0] * tx + m[1] * ty + m[2] * tz), -(m[4] * tx + m[5] * ty + m[6] * tz),
              -(m[8] * tx + m[9] * ty + m[10] * tz));
}

int pick_ray_to_model(const mat4_t *model, const pick_ray_t *world, pick_ray_t *out)
{
    if (model == NULL || world == NULL || out == NULL || !finite_m4(model) ||
        !finite_v3(world->origin) || !finite_v3(world->dir))
        return MT_ERR_INVALID;
    double a[16], inv[16];
    to_d(model, a);
    if (!inverse_d(a, inv))
        return MT_ERR_RANGE;
    double o[3];
    if (!apply_d(inv, (double[4]){world->origin.x, world->origin.y, world->origin.z, 1.0}, o))
        return MT_ERR_RANGE;
    /* A direction transforms with w = 0 (affine model matrices). */
    const double *m = inv;
    double dx = world->dir.x, dy = world->dir.y, dz = world->dir.z;
    out->origin = v3((float)o[0], (float)o[1], (float)o[2]);
    out->dir = v3((float)(m[0] * dx + m[4] * dy + m[8] * dz),
                  (float)(m[1] * dx + m[5] * dy + m[9] * dz),
                  (float)(m[2] * dx + m[6] * dy + m[10] * dz));
    return 0;
}

int pick_drag_world(const mat4_t *view, const mat4_t *proj, vec3_t handle_world, float sx,
                    float sy, vec3_t *out_world)
{
    if (out_world == NULL || !finite_v3(handle_world))
        return MT_ERR_INVALID;
    double o[3], d[3];
    int rc = ray_d(view, proj, sx, sy, o, d);
    if (rc < 0)
        return rc;
    vec3_t f = pick_camera_forward(view);
    double n[3] = {f.x, f.y, f.z};
    /* Plane n·x = n·h; ray o + t d: t = n·(h - o) / n·d. */
    double denom = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
    if (!(denom > 1e-9))
        return MT_ERR_RANGE;
    double h[3] = {handle_world.x, handle_world.y, handle_world.z};
    double t = (n[0] * (h[0] - o[0]) + n[1] * (h[1] - o[1]) + n[2] * (h[2] - o[2])) / denom;
    if (!(t >= 0.0) || !isfinite(t))
        return MT_ERR_RANGE;
    *out_world = v3((float)(o[0] + t * d[0]), (float)(o[1] + t * d[1]), (float)(o[2] + t * d[2]));
    return 0;
}

int pick_project(const mat4_t *view, const mat4_t *proj, vec3_t world, float *sx, float *sy)
{
    if (view == NULL || proj == NULL || sx == NULL || sy == NULL || !finite_m4(view) ||
        !finite_m4(proj) || !finite_v3(world))
        return MT_ERR_INVALID;
    double v[16], p[16], pv[16], c[4] = {0};
    to_d(view, v);
    to_d(proj, p);
    mul_d(p, v, pv);
    double x[4] = {world.x, world.y, world.z, 1.0};
    for (int r = 0; r < 4; r++)
        for (int k = 0; k < 4; k++)
            c[r] += pv[4 * k + r] * x[k];
    if (!(c[3] > 1e-12))
        return MT_ERR_RANGE; /* behind the eye */
    *sx = (float)(0.5 * (c[0] / c[3] + 1.0));
    *sy = (float)(0.5 * (c[1] / c[3] + 1.0));
    return isfinite(*sx) && isfinite(*sy) ? 0 : MT_ERR_RANGE;
}

int pick_world_to_model(const mat4_t *model, vec3_t world, vec3_t *out_model)
{
    if (model == NULL || out_model == NULL || !finite_m4(model) || !finite_v3(world))
        return MT_ERR_INVALID;
    double a[16], inv[16], r[3];
    to_d(model, a);
    if (!inverse_d(a, inv) || !apply_d(inv, (double[4]){world.x, world.y, world.z, 1.0}, r))
        return MT_ERR_RANGE;
    *out_model = v3((float)r[0], (float)r[1], (float)r[2]);
    return 0;
}

int pick_drag_model(const mat4_t *model, const mat4_t *view, const mat4_t *proj,
                    vec3_t handle_model, float sx, float sy, vec3_t *out_model)
{
    if (model == NULL || out_model == NULL || !finite_m4(model) || !finite_v3(handle_model))
        return MT_ERR_INVALID;
    double a[16], hw[3];
    to_d(model, a);
    if (!apply_d(a, (double[4]){handle_model.x, handle_model.y, handle_model.z, 1.0}, hw))
        return MT_ERR_RANGE;
    vec3_t w;
    int rc = pick_drag_world(view, proj, v3((float)hw[0], (float)hw[1], (float)hw[2]), sx, sy, &w);
    if (rc < 0)
        return rc;
    return pick_world_to_model(model, w, out_model);
}
