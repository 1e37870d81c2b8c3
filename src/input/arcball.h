/* Extended Arcball widget math (thesis §3.4.2, figs 3.14–3.17; z strip from §5). */
#ifndef MT_INPUT_ARCBALL_H
#define MT_INPUT_ARCBALL_H

#include <stdint.h>

#include "core/error.h"
#include "core/vmath.h"

/* Conventions (vmath.h): touch points are in [0,1]² from the top-left of the
 * view, y down. Widget distances are in view heights, measured isotropically: a
 * horizontal offset dx in [0,1] coordinates counts as dx * aspect. Results are
 * in view space: x right, y up, z towards the viewer (right-handed), so the
 * screen's y is flipped. Pure functions, no allocation, thread-safe for
 * distinct objects.
 *
 * Widget layout, from the centre outwards:
 *   inner circle  r <= inner_radius                      rotation (Shoemake arcball)
 *   dead ring     inner_radius < r <= inner + dead_width  no change (thesis fig. 3.17)
 *   ring          up to inner + dead_width + ring_width  translation by velocity
 * and the z strip (the thesis' future work, §5): a vertical bar to the right of
 * the widget, strip_gap beyond the outer circle, strip_width wide, as tall as
 * the outer circle's diameter; finger up -> -z (away), finger down -> +z. */
typedef enum arcball_zone {
    ARCBALL_ZONE_OUTSIDE,
    ARCBALL_ZONE_INNER,
    ARCBALL_ZONE_DEAD,
    ARCBALL_ZONE_RING,
    ARCBALL_ZONE_ZSTRIP,
} arcball_zone_t;

/* Sizes and gains; every zero field means "the default", resolved in
 * arcball_init. */
typedef struct arcball_desc {
    float aspect;         /* view width / height; default 1 */
    float inner_radius;   /* view heights; default 0.15 */
    float dead_width;     /* view heights; default 0.015 */
    float ring_width;     /* view heights; default 0.08 */
    float strip_gap;      /* view heights between outer circle and z strip; default 0.02 */
    float strip_width;    /* view heights; default 0.05 */
    float strip_dead;     /* view heights around the strip middle ignored; default dead_width */
    float translate_gain; /* k: view-space units/s per view height of ring vector; default 2 */
    float z_gain;         /* view-space units/s per view height off the strip middle; default 2 */
} arcball_desc_t;

/* The widget: resolved parameters plus its centre (touch coordinates). */
typedef struct arcball {
    arcball_desc_t desc;
    float cx, cy;
} arcball_t;

/* Resolves defaults of `desc` (may be NULL) and places the widget at (cx, cy).
 * MT_ERR_RANGE naming the field for a negative or non-finite value, or a
 * non-finite centre; MT_ERR_INVALID for a NULL `w`. */
int arcball_init(arcball_t *w, const arcball_desc_t *desc, float cx, float cy, mt_diag_t *diag);

/* Which part of the widget the touch point (x, y) is on. Boundaries belong to
 * the inner part (r == inner_radius is INNER). Non-finite points are OUTSIDE. */
arcball_zone_t arcball_classify(const arcball_t *w, float x, float y);

/* Shoemake's mapping: the point on the unit sphere under (x, y), the sphere
 * projecting onto the inner circle; points outside the circle go to its edge
 * (z = 0). View space: screen right = +x, screen up = +y, towards viewer = +z. */
vec3_t arcball_map_sphere(const arcball_t *w, float x, float y);

/* Quaternions (x, y, z vector part, w scalar), unit for rotations. */
static inline quat_t arcball_quat_identity(void) { return (quat_t){0.0f, 0.0f, 0.0f, 1.0f}; }
/* Hamilton product a·b: rotation b first, then a. */
quat_t arcball_quat_mul(quat_t a, quat_t b);
/* Unit quaternion (identity for a zero or non-finite one). */
quat_t arcball_quat_normalize(quat_t q);
/* Shoemake 1992 / thesis eq. 3.34: q = P1 P0* = (P0 × P1, P0 · P1) for unit
 * sphere points. It rotates about P0 × P1 by TWICE the arc angle between P0 and
 * P1 (Shoemake's choice: a drag across the whole circle is a full turn, and
 * the result depends only on the end points, not on the path). */
quat_t arcball_quat_from_points(vec3_t p0, vec3_t p1);
/* Column-major rotation matrix of a unit quaternion (p' = M p); the thesis'
 * matrix (§3.4.2) is the same for row vectors. */
mat4_t arcball_quat_to_mat4(quat_t q);

/* The ring's velocity rule (thesis fig. 3.16): v = k · (finger − anchor), the
 * screen vector turned into view space (y flipped, z = 0). `anchor` is where
 * the finger last crossed the inner circle outwards, or, if the finger landed
 * in the ring, the point of the inner circle on the radius through the finger.
 * Units: view-space units per second; the caller adds v·dt every frame. */
vec3_t arcball_ring_velocity(const arcball_t *w, float fx, float fy, float ax, float ay);
/* The point of the inner circle on the ray from the centre through (x, y)
 * (the centre itself maps to the circle's rightmost point). */
void arcball_radial_anchor(const arcball_t *w, float x, float y, float *ax, float *ay);
/* Where the segment from (x0, y0) (inside the inner circle) to (x1, y1)
 * (outside) crosses the circle. */
void arcball_crossing(const arcball_t *w, float x0, float y0, float x1, float y1, float *ax,
                      float *ay);
/* The z strip's velocity (thesis §5, fig. 5.1: "the middle of this rectangle
 * corresponds to z = 0"): (0, 0, z_gain · (fy − cy)) with fy − cy in view
 * heights, zero while |fy − cy| <= strip_dead. Finger above the middle gives −z,
 * below gives +z. */
vec3_t arcball_strip_velocity(const arcball_t *w, float fy);

/* One finger's interaction with the widget, from down to up. The zone where it
 * went down decides its role for the whole touch: INNER / DEAD / RING drags
 * rotate and translate as the finger moves between the parts, a ZSTRIP touch
 * only moves along z, an OUTSIDE touch does nothing (the app handles it). */
typedef struct arcball_drag {
    arcball_zone_t start_zone;
    arcball_zone_t zone;  /* zone at the last update (beyond the outer circle counts as RING) */
    quat_t orientation;   /* the model's orientation now */
    quat_t q_start;       /* orientation when the current rotation arc began */
    vec3_t p0;            /* sphere point where the current arc began */
    float last_x, last_y; /* previous finger position */
    float ax, ay;         /* translation anchor (valid when has_anchor) */
    uint8_t has_anchor;   /* the finger has crossed the inner circle outwards */
    uint8_t arc_open;     /* a rotation arc is running */
} arcball_drag_t;

typedef struct arcball_output {
    quat_t orientation; /* the model's orientation now */
    vec3_t velocity;    /* translation velocity now (0 outside ring / strip) */
    float anchor_x, anchor_y; /* ring: the anchor used (for the arrow); else the finger */
} arcball_output_t;

/* Starts a drag at (x, y) with the model's current orientation; returns the
 * start zone. */
arcball_zone_t arcball_drag_begin(const arcball_t *w, arcball_drag_t *d, float x, float y,
                                  quat_t orientation);
/* Moves the finger to (x, y) and reports the orientation and velocity.
 * In the inner circle the orientation is q_arc(p0, p) · q_start (thesis: the
 * arc quaternion times the orientation when the motion began); entering the
 * inner circle again starts a new arc at the entry point, so nothing jumps.
 * In the dead ring nothing changes. In the ring the orientation is held and
 * the velocity follows arcball_ring_velocity. A non-finite point changes nothing. */
void arcball_drag_update(const arcball_t *w, arcball_drag_t *d, float x, float y,
                         arcball_output_t *out);

#endif
