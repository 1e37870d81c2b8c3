/* Extended Arcball math: Shoemake rotation, ring velocity, dead ring, z strip (thesis §3.4.2). */
#include "input/arcball.h"

#include <math.h>
#include <string.h>

#define DEFAULT_ASPECT 1.0f
#define DEFAULT_INNER_RADIUS 0.15f
#define DEFAULT_DEAD_WIDTH 0.015f
#define DEFAULT_RING_WIDTH 0.08f
#define DEFAULT_STRIP_GAP 0.02f
#define DEFAULT_STRIP_WIDTH 0.05f
#define DEFAULT_TRANSLATE_GAIN 2.0f
#define DEFAULT_Z_GAIN 2.0f

static int check_field(float v, const char *name, mt_diag_t *diag)
{
    if (!isfinite(v) || v < 0.0f)
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "arcball_desc_t.%s is %g: expected a finite value >= 0 (0 = default)",
                           name, (double)v);
    return 0;
}

static float or_default(float v, float def) { return v == 0.0f ? def : v; }

int arcball_init(arcball_t *w, const arcball_desc_t *desc, float cx, float cy, mt_diag_t *diag)
{
    if (!w)
        return mt_diag_set(diag, MT_ERR_INVALID, "arcball_init: the widget pointer is NULL");
    arcball_desc_t d = {0};
    if (desc)
        d = *desc;
    int rc;
    if ((rc = check_field(d.aspect, "aspect", diag)) ||
        (rc = check_field(d.inner_radius, "inner_radius", diag)) ||
        (rc = check_field(d.dead_width, "dead_width", diag)) ||
        (rc = check_field(d.ring_width, "ring_width", diag)) ||
        (rc = check_field(d.strip_gap, "strip_gap", diag)) ||
        (rc = check_field(d.strip_width, "strip_width", diag)) ||
        (rc = check_field(d.strip_dead, "strip_dead", diag)) ||
        (rc = check_field(d.translate_gain, "translate_gain", diag)) ||
        (rc = check_field(d.z_gain, "z_gain", diag)))
        return rc;
    if (!isfinite(cx) || !isfinite(cy))
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "arcball_init: widget centre (%g, %g) is not finite", (double)cx,
                           (double)cy);
    /* All defaults are resolved here and nowhere else. */
    d.aspect = or_default(d.aspect, DEFAULT_ASPECT);
    d.inner_radius = or_default(d.inner_radius, DEFAULT_INNER_RADIUS);
    d.dead_width = or_default(d.dead_width, DEFAULT_DEAD_WIDTH);
    d.ring_width = or_default(d.ring_width, DEFAULT_RING_WIDTH);
    d.strip_gap = or_default(d.strip_gap, DEFAULT_STRIP_GAP);
    d.strip_width = or_default(d.strip_width, DEFAULT_STRIP_WIDTH);
    d.strip_dead = or_default(d.strip_dead, d.dead_width);
    d.translate_gain = or_default(d.translate_gain, DEFAULT_TRANSLATE_GAIN);
    d.z_gain = or_default(d.z_gain, DEFAULT_Z_GAIN);
    w->desc = d;
    w->cx = cx;
    w->cy = cy;
    return 0;
}

/* Offset from the centre in isotropic view-height units, screen y down. */
static void iso(const arcball_t *w, float x, float y, float *dx, float *dy)
{
    *dx = (x - w->cx) * w->desc.aspect;
    *dy = y - w->cy;
}

static void from_iso(const arcball_t *w, float dx, float dy, float *x, float *y)
{
    *x = w->cx + dx / w->desc.aspect;
    *y = w->cy + dy;
}

static float radius(const arcball_t *w, float x, float y)
{
    float dx, dy;
    iso(w, x, y, &dx, &dy);
    return sqrtf(dx * dx + dy * dy);
}

arcball_zone_t arcball_classify(const arcball_t *w, float x, float y)
{
    if (!w || !isfinite(x) || !isfinite(y))
        return ARCBALL_ZONE_OUTSIDE;
    const arcball_desc_t *d = &w->desc;
    float dx, dy;
    iso(w, x, y, &dx, &dy);
    float r = sqrtf(dx * dx + dy * dy);
    float dead_outer = d->inner_radius + d->dead_width;
    float outer = dead_outer + d->ring_width;
    if (r <= d->inner_radius)
        return ARCBALL_ZONE_INNER;
    if (r <= dead_outer)
        return ARCBALL_ZONE_DEAD;
    if (r <= outer)
        return ARCBALL_ZONE_RING;
    float s0 = outer + d->strip_gap, s1 = s0 + d->strip_width;
    if (dx >= s0 && dx <= s1 && fabsf(dy) <= outer)
        return ARCBALL_ZONE_ZSTRIP;
    return ARCBALL_ZONE_OUTSIDE;
}

vec3_t arcball_map_sphere(const arcball_t *w, float x, float y)
{
    float dx, dy;
    iso(w, x, y, &dx, &dy);
    /* Shoemake 1992: screen point scaled by the sphere's projected radius,
     * y flipped into view space, lifted onto the front hemisphere. */
    float px = dx / w->desc.inner_radius, py = -dy / w->desc.inner_radius;
    float r2 = px * px + py * py;
    if (!isfinite(r2))
        return v3(0.0f, 0.0f, 1.0f);
    if (r2 > 1.0f) {
        float s = 1.0f / sqrtf(r2);
        return v3(px * s, py * s, 0.0f);
    }
    return v3(px, py, sqrtf(1.0f - r2));
}

quat_t arcball_quat_mul(quat_t a, quat_t b)
{
    return (quat_t){
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    };
}

quat_t arcball_quat_normalize(quat_t q)
{
    float n = sqrtf(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    if (!(n > 0.0f) || !isfinite(n))
        return arcball_quat_identity();
    float s = 1.0f / n;
    return (quat_t){q.x * s, q.y * s, q.z * s, q.w * s};
}

quat_t arcball_quat_from_points(vec3_t p0, vec3_t p1)
{
    /* Thesis eq. 3.34: q = P1 P0* = (P0 × P1, P0 · P1). */
    vec3_t c = v3_cross(p0, p1);
    return (quat_t){c.x, c.y, c.z, v3_dot(p0, p1)};
}

mat4_t arcball_quat_to_mat4(quat_t q)
{
    float x = q.x, y = q.y, z = q.z, w = q.w;
    mat4_t r = m4_identity();
    /* Column-major m[col*4+row]; the thesis prints the transpose (row vectors). */
    r.m[0] = 1.0f - 2.0f * (y * y + z * z);
    r.m[1] = 2.0f * (x * y + w * z);
    r.m[2] = 2.0f * (x * z - w * y);
    r.m[4] = 2.0f * (x * y - w * z);
    r.m[5] = 1.0f - 2.0f * (x * x + z * z);
    r.m[6] = 2.0f * (y * z + w * x);
    r.m[8] = 2.0f * (x * z + w * y);
    r.m[9] = 2.0f * (y * z - w * x);
    r.m[10] = 1.0f - 2.0f * (x * x + y * y);
    return r;
}

vec3_t arcball_ring_velocity(const arcball_t *w, float fx, float fy, float ax, float ay)
{
    float k = w->desc.translate_gain;
    float dx = (fx - ax) * w->desc.aspect, dy = fy - ay;
    return v3(k * dx, -k * dy, 0.0f);
}

void arcball_radial_anchor(const arcball_t *w, float x, float y, float *ax, float *ay)
{
    float dx, dy;
    iso(w, x, y, &dx, &dy);
    float r = sqrtf(dx * dx + dy * dy);
    float ux = 1.0f, uy = 0.0f;
    if (r > 0.0f && isfinite(r)) {
        ux = dx / r;
        uy = dy / r;
    }
    from_iso(w, ux * w->desc.inner_radius, uy * w->desc.inner_radius, ax, ay);
}

void arcball_crossing(const arcball_t *w, float x0, float y0, float x1, float y1, float *ax,
                      float *ay)
{
    float px, py, qx, qy;
    iso(w, x0, y0, &px, &py);
    iso(w, x1, y1, &qx, &qy);
    float ex = qx - px, ey = qy - py, r = w->desc.inner_radius;
    /* |p + t e| = r, t in [0, 1]; c <= 0 because p is inside, so the root is real. */
    float a = ex * ex + ey * ey, b = 2.0f * (px * ex + py * ey), c = px * px + py * py - r * r;
    if (!(a > 0.0f)) {
        arcball_radial_anchor(w, x1, y1, ax, ay);
        return;
    }
    float disc = b * b - 4.0f * a * c;
    float t = (-b + sqrtf(disc > 0.0f ? disc : 0.0f)) / (2.0f * a);
    t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
    from_iso(w, px + t * ex, py + t * ey, ax, ay);
}

vec3_t arcball_strip_velocity(const arcball_t *w, float fy)
{
    float dy = fy - w->cy;
    if (!isfinite(dy) || fabsf(dy) <= w->desc.strip_dead)
        return v3(0.0f, 0.0f, 0.0f);
    /* Screen y grows downwards: up (dy < 0) pushes the model away, -z. */
    return v3(0.0f, 0.0f, w->desc.z_gain * dy);
}

arcball_zone_t arcball_drag_begin(const arcball_t *w, arcball_drag_t *d, float x, float y,
                                  quat_t orientation)
{
    memset(d, 0, sizeof *d);
    d->start_zone = d->zone = arcball_classify(w, x, y);
    d->orientation = d->q_start = arcball_quat_normalize(orientation);
    d->last_x = x;
    d->last_y = y;
    if (d->start_zone == ARCBALL_ZONE_INNER) {
        d->arc_open = 1;
        d->p0 = arcball_map_sphere(w, x, y);
    }
    return d->start_zone;
}

/* Orientation of the running arc at the finger point (x, y). */
static quat_t arc_at(const arcball_t *w, const arcball_drag_t *d, float x, float y)
{
    quat_t q = arcball_quat_from_points(d->p0, arcball_map_sphere(w, x, y));
    return arcball_quat_normalize(arcball_quat_mul(q, d->q_start));
}

void arcball_drag_update(const arcball_t *w, arcball_drag_t *d, float x, float y,
                         arcball_output_t *out)
{
    if (!isfinite(x) || !isfinite(y)) {
        x = d->last_x;
        y = d->last_y;
    }
    out->velocity = v3(0.0f, 0.0f, 0.0f);
    out->anchor_x = x;
    out->anchor_y = y;

    if (d->start_zone == ARCBALL_ZONE_ZSTRIP) {
        d->zone = ARCBALL_ZONE_ZSTRIP;
        out->velocity = arcball_strip_velocity(w, y);
        out->anchor_x = x;
        out->anchor_y = w->cy;
    } else if (d->start_zone != ARCBALL_ZONE_OUTSIDE) {
        arcball_zone_t zone = arcball_classify(w, x, y);
        if (zone == ARCBALL_ZONE_OUTSIDE || zone == ARCBALL_ZONE_ZSTRIP)
            zone = ARCBALL_ZONE_RING; /* the touch keeps its role past the outer circle */
        float r = w->desc.inner_radius;
        if (radius(w, d->last_x, d->last_y) <= r && radius(w, x, y) > r) {
            /* Crossed the inner circle outwards (thesis fig. 3.16a): this point
             * anchors the translation vector; the arc ends there. */
            arcball_crossing(w, d->last_x, d->last_y, x, y, &d->ax, &d->ay);
            d->has_anchor = 1;
            if (d->arc_open)
                d->orientation = arc_at(w, d, d->ax, d->ay);
        }
        switch (zone) {
        case ARCBALL_ZONE_INNER:
            if (!d->arc_open) {
                /* Back inside: a new arc starts here, so the model does not jump. */
                d->arc_open = 1;
                d->p0 = arcball_map_sphere(w, x, y);
                d->q_start = d->orientation;
            }
            d->orientation = arc_at(w, d, x, y);
            break;
        case ARCBALL_ZONE_RING: {
            d->arc_open = 0;
            float ax, ay;
            if (d->has_anchor) {
                ax = d->ax;
                ay = d->ay;
            } else {
                /* Landed outside the inner circle (fig. 3.16b): the anchor is on
                 * the radius through the finger. */
                arcball_radial_anchor(w, x, y, &ax, &ay);
            }
            out->velocity = arcball_ring_velocity(w, x, y, ax, ay);
            out->anchor_x = ax;
            out->anchor_y = ay;
            break;
        }
        default: /* dead ring (fig. 3.17): no change at all */
            d->arc_open = 0;
            break;
        }
        d->zone = zone;
    }
    d->last_x = x;
    d->last_y = y;
    out->orientation = d->orientation;
}
