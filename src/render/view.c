/* Camera helpers (pure math, no Vulkan): a view that frames a bounding box. */
#include "render/render.h"

#include <math.h>

#define PI_F 3.14159265358979f
#define FOVY (35.0f * PI_F / 180.0f)

void render_view_frame_bbox(render_view_t *v, const float bmin[3], const float bmax[3],
                            uint32_t width, uint32_t height, float yaw, float pitch,
                            float fill)
{
    vec3_t lo = v3(bmin[0], bmin[1], bmin[2]), hi = v3(bmax[0], bmax[1], bmax[2]);
    vec3_t c = v3_scale(v3_add(lo, hi), 0.5f);
    float radius = 0.5f * v3_len(v3_sub(hi, lo));
    if (!(radius > 0.0f) || !isfinite(radius))
        radius = 1.0f;
    if (!(fill > 0.0f) || fill > 1.0f)
        fill = 0.9f;
    float aspect = (width && height) ? (float)width / (float)height : 1.0f;

    const float lim = 89.0f * PI_F / 180.0f; /* look_at degenerates at the poles */
    pitch = pitch > lim ? lim : (pitch < -lim ? -lim : pitch);
    vec3_t dir = v3(sinf(yaw) * cosf(pitch), sinf(pitch), cosf(yaw) * cosf(pitch));
    /* Camera basis for that direction (as m4_look_at builds it). */
    vec3_t fwd = v3_scale(dir, -1.0f);
    vec3_t right = v3_norm(v3_cross(fwd, v3(0.0f, 1.0f, 0.0f)));
    vec3_t up = v3_cross(right, fwd);

    /* Distance so that every box corner projects inside `fill` of the
     * half-extents: a corner at offset (x, y) on screen and dz towards the
     * camera needs |x| / (D − dz) ≤ fill·tan(hx), i.e. D ≥ dz + |x| / (fill·tan hx).
     * Tighter than the bounding sphere, and exact for the box. */
    float ty = tanf(0.5f * FOVY), tx = ty * aspect;
    float dist = 0.0f;
    for (int i = 0; i < 8; i++) {
        vec3_t corner = v3(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
        vec3_t o = v3_sub(corner, c);
        float x = fabsf(v3_dot(o, right)), y = fabsf(v3_dot(o, up)), dz = v3_dot(o, dir);
        dist = fmaxf(dist, dz + x / (fill * tx));
        dist = fmaxf(dist, dz + y / (fill * ty));
    }
    /* Never inside the bounding sphere (a flat box seen edge-on). */
    dist = fmaxf(dist, 1.05f * radius);
    vec3_t eye = v3_add(c, v3_scale(dir, dist));

    v->model = m4_identity();
    v->view = m4_look_at(eye, c, v3(0.0f, 1.0f, 0.0f));
    /* Near/far leave a margin of one radius around the sphere so a deformed
     * part that leaves the rest-pose box is not clipped. */
    float znear = fmaxf(dist - 2.0f * radius, 0.02f * dist);
    float zfar = dist + 2.0f * radius;
    v->proj = m4_perspective(FOVY, aspect, znear, zfar);

    /* Key light from the upper left, in front of the model: the visible
     * side is lit, the right-hand side falls off, so the form reads from
     * the shading. */
    v->light_dir = v3_norm(v3_add(v3_add(v3_scale(right, -1.0f), v3_scale(up, 0.9f)),
                                  v3_scale(dir, 0.35f)));
    v->clear_rgb[0] = 0.17f;
    v->clear_rgb[1] = 0.18f;
    v->clear_rgb[2] = 0.21f;
}

void render_view_default_facing(render_view_t *v, const float bmin[3], const float bmax[3], uint32_t width,
                                uint32_t height, bool front_pz)
{
    /* yaw 0 looks from +z. A front facing -z: 180° is a frontal view and
     * 135° the three-quarter view from its right (+x); facing +z (glTF),
     * the same view is at -45°. */
    float yaw = front_pz ? -45.0f : 135.0f;
    render_view_frame_bbox(v, bmin, bmax, width, height, yaw * PI_F / 180.0f, 20.0f * PI_F / 180.0f, 0.9f);
}

void render_view_default(render_view_t *v, const float bmin[3], const float bmax[3],
                         uint32_t width, uint32_t height)
{
    render_view_default_facing(v, bmin, bmax, width, height, false);
}

void render_view_inset(render_view_t *v, uint32_t height, float top_px, float bottom_px)
{
    if (!v || !height || !(top_px >= 0.0f) || !(bottom_px >= 0.0f) ||
        top_px + bottom_px >= 0.9f * (float)height)
        return;
    float f = ((float)height - top_px - bottom_px) / (float)height;
    float o = (top_px - bottom_px) / (float)height;
    mat4_t m = m4_identity();
    m.m[0] = f;
    m.m[5] = f;
    m.m[13] = o; /* y_clip' = f·y_clip + o·w_clip (column 3, row 1) */
    v->proj = m4_mul(m, v->proj);
}
