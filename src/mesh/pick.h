/* Picking math: the camera ray through a touch point, matrix inverse, and the screen-parallel handle drag. */
#ifndef MT_MESH_PICK_H
#define MT_MESH_PICK_H

#include <stdbool.h>

#include "core/error.h"
#include "core/vmath.h"

/* Conventions (core/vmath.h, render/render.h): column-major matrices; `view`
 * maps world to view space (camera looks down -z), `proj` is m4_perspective's
 * Vulkan clip space: depth in [0,1] and clip y pointing down, so that NDC
 * (-1,-1) is the top-left corner of the framebuffer. Touch points are in
 * [0,1]² with (0,0) the top-left corner of the view and (1,1) the
 * bottom-right; they map to NDC x = 2·sx - 1, y = 2·sy - 1.
 *
 * Everything here is a pure function of its arguments: thread-safe. Errors are
 * 0 or a negative MT_ERR_*; outputs are untouched on failure. */

typedef struct pick_ray {
    vec3_t origin; /* on the near plane */
    vec3_t dir;    /* unit length in world space */
} pick_ray_t;

/* Inverse of `m` (computed in double precision by cofactors). Returns 0, or
 * MT_ERR_RANGE when `m` is singular or not finite. `out` may alias `m`. */
int pick_mat4_inverse(const mat4_t *m, mat4_t *out);

/* The world-space ray from the camera through the touch point (sx, sy):
 * unprojects the NDC points at depth 0 (near) and 1 (far) with
 * (proj·view)⁻¹. Works for perspective and orthographic projections; touch
 * points outside [0,1]² are allowed (they give rays outside the view).
 * Returns 0, MT_ERR_INVALID (NULL or non-finite arguments) or MT_ERR_RANGE
 * (singular proj·view). */
int pick_ray_from_touch(const mat4_t *view, const mat4_t *proj, float sx, float sy,
                        pick_ray_t *out);

/* The camera's forward direction (unit, world space) and position, read from
 * a rigid view matrix (m4_look_at). */
vec3_t pick_camera_forward(const mat4_t *view);
vec3_t pick_camera_position(const mat4_t *view);

/* The ray in model space for casting against model-space positions (e.g. a
 * BVH of the deforming mesh): origin and direction through `model`⁻¹. The
 * direction is deliberately not renormalised, so a ray parameter t means the
 * same point in both spaces (a model-space hit at t is world point
 * origin + t·dir). Returns 0, MT_ERR_INVALID or MT_ERR_RANGE (singular model). */
int pick_ray_to_model(const mat4_t *model, const pick_ray_t *world, pick_ray_t *out);

/* Handle drag (thesis fig. 3.9, DESIGN §5): the handle moves in the plane
 * through its current world position `handle_world` whose normal is the
 * camera's forward direction (the plane parallel to the screen). Returns in
 * *out_world the point where the ray through the new touch point (sx, sy)
 * meets that plane. Returns 0, MT_ERR_INVALID (NULL or non-finite arguments),
 * or MT_ERR_RANGE (singular matrices, or the ray parallel to the plane or
 * meeting it behind the near plane: the caller keeps the old position). */
int pick_drag_world(const mat4_t *view, const mat4_t *proj, vec3_t handle_world, float sx,
                    float sy, vec3_t *out_world);

/* The touch point [0,1]² (top-left, y down) where world point `world`
 * appears: the inverse of pick_ray_from_touch. MT_ERR_RANGE behind the eye,
 * MT_ERR_INVALID for NULL or non-finite input. */
int pick_project(const mat4_t *view, const mat4_t *proj, vec3_t world, float *sx, float *sy);

/* World -> model: `model`⁻¹ · p. Returns 0, MT_ERR_INVALID or MT_ERR_RANGE. */
int pick_world_to_model(const mat4_t *model, vec3_t world, vec3_t *out_model);

/* The whole drag for a handle given in model space: model -> world with
 * `model`, pick_drag_world, world -> model. Returns as pick_drag_world. */
int pick_drag_model(const mat4_t *model, const mat4_t *view, const mat4_t *proj,
                    vec3_t handle_model, float sx, float sy, vec3_t *out_model);

#endif
