/* Picking math against hand-computed projections: touch rays, matrix inverse, screen-parallel drags. */
#include "helpers.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mesh/pick.h"

#define PI_F 3.14159265358979f

static void assert_v3_near(vec3_t got, vec3_t want, float tol)
{
    if (!(fabsf(got.x - want.x) <= tol && fabsf(got.y - want.y) <= tol &&
          fabsf(got.z - want.z) <= tol))
        fail_msg("got (%.9g, %.9g, %.9g), want (%.9g, %.9g, %.9g) within %g", got.x, got.y, got.z,
                 want.x, want.y, want.z, tol);
}

/* Distance from p to the line o + t·d (d unit). */
static float line_distance(vec3_t o, vec3_t d, vec3_t p)
{
    vec3_t w = v3_sub(p, o);
    return v3_len(v3_sub(w, v3_scale(d, v3_dot(w, d))));
}

/* proj·view·p, divided by w, to touch coordinates: NDC x, y in [-1,1] with
 * Vulkan's y down, i.e. touch = (ndc + 1) / 2 from the top-left. */
static void project_to_touch(const mat4_t *view, const mat4_t *proj, vec3_t p, float *sx,
                             float *sy)
{
    mat4_t pv = m4_mul(*proj, *view);
    const float *m = pv.m;
    float x = m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12];
    float y = m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13];
    float w = m[3] * p.x + m[7] * p.y + m[11] * p.z + m[15];
    *sx = 0.5f * (x / w + 1.0f);
    *sy = 0.5f * (y / w + 1.0f);
}

/* A camera like render_view_default's: off-axis eye, looking at the model. */
static void test_camera(mat4_t *view, mat4_t *proj, vec3_t *eye, vec3_t *at)
{
    *eye = v3(1.5f, 0.8f, 3.0f);
    *at = v3(0.1f, 0.2f, -0.3f);
    *view = m4_look_at(*eye, *at, v3(0, 1, 0));
    *proj = m4_perspective(45.0f * PI_F / 180.0f, 1280.0f / 800.0f, 0.05f, 50.0f);
}

static void test_pick_centre_touch_is_camera_forward(void **state)
{
    (void)state;
    mat4_t view, proj;
    vec3_t eye, at;
    test_camera(&view, &proj, &eye, &at);
    pick_ray_t r;
    assert_int_equal(pick_ray_from_touch(&view, &proj, 0.5f, 0.5f, &r), 0);
    vec3_t f = v3_norm(v3_sub(at, eye));
    assert_v3_near(r.dir, f, 1e-5f);
    assert_v3_near(pick_camera_forward(&view), f, 1e-6f);
    assert_v3_near(pick_camera_position(&view), eye, 1e-5f);
    /* The origin is on the near plane, straight ahead of the eye. */
    assert_v3_near(r.origin, v3_add(eye, v3_scale(f, 0.05f)), 1e-5f);
    assert_true(fabsf(v3_len(r.dir) - 1.0f) < 1e-6f);
}

/* Camera at the origin looking down -z, 90° field of view, square: the
 * top-left touch is NDC (-1,-1), which m4_perspective's flipped y puts at
 * view-space direction (-1, +1, -1): left and *up*. */
static void test_pick_corners_hand_computed(void **state)
{
    (void)state;
    mat4_t view = m4_identity();
    mat4_t proj = m4_perspective(PI_F / 2.0f, 1.0f, 0.1f, 100.0f);
    const float k = 1.0f / sqrtf(3.0f);
    const struct {
        float sx, sy;
        vec3_t dir;
    } cases[] = {
        {0, 0, {-k, k, -k}}, {1, 0, {k, k, -k}}, {0, 1, {-k, -k, -k}}, {1, 1, {k, -k, -k}},
        {0.5f, 0, {0, 1 / sqrtf(2.0f), -1 / sqrtf(2.0f)}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pick_ray_t r;
        assert_int_equal(pick_ray_from_touch(&view, &proj, cases[i].sx, cases[i].sy, &r), 0);
        assert_v3_near(r.dir, cases[i].dir, 1e-5f);
        /* Near-plane origin: z = -0.1, x and y at 0.1·tan(45°) = 0.1 in the corners. */
        assert_true(fabsf(r.origin.z + 0.1f) < 1e-6f);
        assert_true(line_distance(r.origin, r.dir, v3(0, 0, 0)) < 1e-6f);
    }
}

static void test_pick_projected_point_unprojects_through_it(void **state)
{
    (void)state;
    mat4_t view, proj;
    vec3_t eye, at;
    test_camera(&view, &proj, &eye, &at);
    const vec3_t points[] = {
        {0, 0, 0}, {0.3f, -0.2f, 0.1f}, {-0.5f, 0.6f, -0.4f}, {0.9f, 0.9f, -1.5f}, {-2, -1, -8},
    };
    for (size_t i = 0; i < sizeof points / sizeof points[0]; i++) {
        float sx, sy;
        project_to_touch(&view, &proj, points[i], &sx, &sy);
        pick_ray_t r;
        assert_int_equal(pick_ray_from_touch(&view, &proj, sx, sy, &r), 0);
        float dist = line_distance(r.origin, r.dir, points[i]);
        float range = v3_len(v3_sub(points[i], eye));
        if (dist > 1e-5f * (range > 1.0f ? range : 1.0f))
            fail_msg("point %zu (touch %.6f, %.6f): ray misses it by %g", i, sx, sy, dist);
        /* Every ray passes through the eye (perspective) and points away from it. */
        assert_true(line_distance(r.origin, r.dir, eye) < 1e-5f);
        assert_true(v3_dot(v3_sub(points[i], r.origin), r.dir) > 0.0f);
    }
    /* Screen orientation: a point above the look-at target appears in the top
     * half (sy < 0.5), one to the camera's right in the right half. */
    float sx, sy;
    project_to_touch(&view, &proj, v3_add(at, v3(0, 0.3f, 0)), &sx, &sy);
    assert_true(sy < 0.5f);
    vec3_t right = v3_norm(v3_cross(v3_sub(at, eye), v3(0, 1, 0)));
    project_to_touch(&view, &proj, v3_add(at, v3_scale(right, 0.3f)), &sx, &sy);
    assert_true(sx > 0.5f);
}

static void test_pick_ray_rejects_bad_input(void **state)
{
    (void)state;
    mat4_t view = m4_identity(), proj = m4_perspective(1.0f, 1.0f, 0.1f, 10.0f);
    mat4_t zero = {{0}};
    pick_ray_t r;
    assert_int_equal(pick_ray_from_touch(NULL, &proj, 0.5f, 0.5f, &r), MT_ERR_INVALID);
    assert_int_equal(pick_ray_from_touch(&view, &proj, 0.5f, 0.5f, NULL), MT_ERR_INVALID);
    assert_int_equal(pick_ray_from_touch(&view, &proj, NAN, 0.5f, &r), MT_ERR_INVALID);
    assert_int_equal(pick_ray_from_touch(&view, &zero, 0.5f, 0.5f, &r), MT_ERR_RANGE);
    proj.m[0] = INFINITY;
    assert_int_equal(pick_ray_from_touch(&view, &proj, 0.5f, 0.5f, &r), MT_ERR_INVALID);
}

static void test_pick_mat4_inverse(void **state)
{
    (void)state;
    mat4_t m = m4_mul(m4_translate(v3(1, -2, 3)),
                      m4_mul(m4_rotate(v3_norm(v3(1, 2, 3)), 0.8f), m4_scale(2.5f)));
    mat4_t p = m4_mul(m4_perspective(0.9f, 1.6f, 0.1f, 100.0f),
                      m4_look_at(v3(2, 1, 4), v3(0, 0, 0), v3(0, 1, 0)));
    const mat4_t *cases[] = {&m, &p};
    for (int c = 0; c < 2; c++) {
        mat4_t inv;
        assert_int_equal(pick_mat4_inverse(cases[c], &inv), 0);
        mat4_t id = m4_mul(*cases[c], inv);
        for (int i = 0; i < 16; i++)
            if (fabsf(id.m[i] - (i % 5 == 0 ? 1.0f : 0.0f)) > 1e-5f)
                fail_msg("case %d: (M·M⁻¹)[%d] = %g", c, i, id.m[i]);
    }
    mat4_t alias = m;
    assert_int_equal(pick_mat4_inverse(&alias, &alias), 0);
    assert_v3_near(m4_transform_point(alias, m4_transform_point(m, v3(0.3f, 0.4f, 0.5f))),
                   v3(0.3f, 0.4f, 0.5f), 1e-5f);
    mat4_t singular = m4_scale(0.0f), out;
    assert_int_equal(pick_mat4_inverse(&singular, &out), MT_ERR_RANGE);
    assert_int_equal(pick_mat4_inverse(NULL, &out), MT_ERR_INVALID);
}

/* Identity camera, 90° square view: the ray through touch (0.75, 0.25) is
 * NDC (0.5, -0.5), view direction (0.5, 0.5, -1); it meets the plane z = -5
 * of a handle at (0, 0, -5) at (2.5, 2.5, -5). */
static void test_pick_drag_hand_computed(void **state)
{
    (void)state;
    mat4_t view = m4_identity();
    mat4_t proj = m4_perspective(PI_F / 2.0f, 1.0f, 0.1f, 100.0f);
    vec3_t out;
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, -5), 0.75f, 0.25f, &out), 0);
    assert_v3_near(out, v3(2.5f, 2.5f, -5.0f), 1e-5f);
    /* The handle need not be on the axis: the plane is z = -2 for (1, -1, -2). */
    assert_int_equal(pick_drag_world(&view, &proj, v3(1, -1, -2), 0.25f, 0.5f, &out), 0);
    assert_v3_near(out, v3(-1.0f, 0.0f, -2.0f), 1e-5f);

    /* Camera at (3,0,0) looking at the origin, 90° vertical field, aspect 1.5:
     * forward -x, right = forward × up = -z, up +y. A handle at the origin is
     * 3 away, so a touch half way up (sy = 0.25, NDC y = -0.5) moves it to
     * y = 0.5·tan(45°)·3 = 1.5, and half way right (sx = 0.75) to
     * right·(0.5·1.5·3) = z = -2.25. */
    view = m4_look_at(v3(3, 0, 0), v3(0, 0, 0), v3(0, 1, 0));
    proj = m4_perspective(PI_F / 2.0f, 1.5f, 0.1f, 100.0f);
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, 0), 0.5f, 0.25f, &out), 0);
    assert_v3_near(out, v3(0, 1.5f, 0), 1e-5f);
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, 0), 0.75f, 0.5f, &out), 0);
    assert_v3_near(out, v3(0, 0, -2.25f), 1e-5f);
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, 0), 0.75f, 0.25f, &out), 0);
    assert_v3_near(out, v3(0, 1.5f, -2.25f), 1e-5f);
}

/* Along any camera: the dragged point stays in the screen-parallel plane,
 * projects back to the touch, and touching where the handle already is
 * leaves it in place. */
static void test_pick_drag_stays_in_screen_plane(void **state)
{
    (void)state;
    mat4_t view, proj;
    vec3_t eye, at;
    test_camera(&view, &proj, &eye, &at);
    vec3_t f = pick_camera_forward(&view);
    const vec3_t handles[] = {{0, 0, 0}, {0.4f, 0.3f, -0.2f}, {-0.6f, -0.1f, 0.5f}};
    const float touches[][2] = {{0.1f, 0.2f}, {0.5f, 0.5f}, {0.9f, 0.7f}, {0.33f, 0.95f}};
    for (size_t h = 0; h < 3; h++) {
        float sx, sy;
        project_to_touch(&view, &proj, handles[h], &sx, &sy);
        vec3_t out;
        assert_int_equal(pick_drag_world(&view, &proj, handles[h], sx, sy, &out), 0);
        assert_v3_near(out, handles[h], 1e-5f);
        for (size_t t = 0; t < 4; t++) {
            assert_int_equal(
                pick_drag_world(&view, &proj, handles[h], touches[t][0], touches[t][1], &out), 0);
            assert_true(fabsf(v3_dot(v3_sub(out, handles[h]), f)) < 1e-5f);
            project_to_touch(&view, &proj, out, &sx, &sy);
            assert_true(fabsf(sx - touches[t][0]) < 1e-5f && fabsf(sy - touches[t][1]) < 1e-5f);
        }
    }
}

static void test_pick_drag_rejects_bad_input(void **state)
{
    (void)state;
    mat4_t view = m4_identity();
    mat4_t proj = m4_perspective(PI_F / 2.0f, 1.0f, 0.1f, 100.0f);
    vec3_t out = v3(7, 7, 7);
    /* A handle behind the camera: its plane is only met behind the eye. */
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, 5), 0.5f, 0.5f, &out), MT_ERR_RANGE);
    assert_v3_near(out, v3(7, 7, 7), 0.0f); /* untouched */
    assert_int_equal(pick_drag_world(&view, &proj, v3(NAN, 0, -5), 0.5f, 0.5f, &out),
                     MT_ERR_INVALID);
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, -5), 0.5f, INFINITY, &out),
                     MT_ERR_INVALID);
    assert_int_equal(pick_drag_world(&view, &proj, v3(0, 0, -5), 0.5f, 0.5f, NULL),
                     MT_ERR_INVALID);
    mat4_t singular = m4_scale(0.0f);
    assert_int_equal(pick_drag_world(&view, &singular, v3(0, 0, -5), 0.5f, 0.5f, &out),
                     MT_ERR_RANGE);
}

/* Model matrix translate(0,0,-5)·rotate(z, 90°)·scale(2) under the identity
 * camera: the model origin sits at (0,0,-5), the drag of the hand-computed
 * case above lands at world (2.5, 2.5, -5), and back in model space that is
 * rotate(z, -90°)·(2.5, 2.5, 0) / 2 = (1.25, -1.25, 0). */
static void test_pick_drag_model_space(void **state)
{
    (void)state;
    mat4_t view = m4_identity();
    mat4_t proj = m4_perspective(PI_F / 2.0f, 1.0f, 0.1f, 100.0f);
    mat4_t model = m4_mul(m4_translate(v3(0, 0, -5)),
                          m4_mul(m4_rotate(v3(0, 0, 1), PI_F / 2.0f), m4_scale(2.0f)));
    vec3_t out;
    assert_int_equal(pick_drag_model(&model, &view, &proj, v3(0, 0, 0), 0.75f, 0.25f, &out), 0);
    assert_v3_near(out, v3(1.25f, -1.25f, 0.0f), 1e-5f);
    assert_v3_near(m4_transform_point(model, out), v3(2.5f, 2.5f, -5.0f), 1e-5f);

    /* A general rotation and scale: world_to_model inverts model. */
    mat4_t m2 = m4_mul(m4_translate(v3(0.3f, -1, -6)),
                       m4_mul(m4_rotate(v3_norm(v3(1, 1, 0)), 0.7f), m4_scale(0.4f)));
    vec3_t p = v3(0.2f, -0.7f, 1.1f), back;
    assert_int_equal(pick_world_to_model(&m2, m4_transform_point(m2, p), &back), 0);
    assert_v3_near(back, p, 1e-5f);
    /* The drag in model space equals the world drag mapped back. */
    vec3_t w, want;
    assert_int_equal(pick_drag_world(&view, &proj, m4_transform_point(m2, p), 0.3f, 0.6f, &w), 0);
    assert_int_equal(pick_world_to_model(&m2, w, &want), 0);
    assert_int_equal(pick_drag_model(&m2, &view, &proj, p, 0.3f, 0.6f, &out), 0);
    assert_v3_near(out, want, 1e-5f);

    mat4_t singular = m4_scale(0.0f);
    assert_int_equal(pick_world_to_model(&singular, p, &back), MT_ERR_RANGE);
    assert_int_equal(pick_drag_model(&singular, &view, &proj, p, 0.3f, 0.6f, &out), MT_ERR_RANGE);
    assert_int_equal(pick_drag_model(NULL, &view, &proj, p, 0.3f, 0.6f, &out), MT_ERR_INVALID);
}

/* The model-space ray keeps t: a point at parameter t is the same point in
 * both spaces. */
static void test_pick_ray_to_model_keeps_t(void **state)
{
    (void)state;
    mat4_t model = m4_mul(m4_translate(v3(1, 2, -3)),
                          m4_mul(m4_rotate(v3_norm(v3(0, 1, 1)), -1.1f), m4_scale(3.0f)));
    pick_ray_t w = {v3(0.5f, -0.2f, 4.0f), v3_norm(v3(0.1f, 0.2f, -1.0f))}, mr;
    assert_int_equal(pick_ray_to_model(&model, &w, &mr), 0);
    const float ts[] = {0.0f, 1.0f, 6.5f};
    for (int i = 0; i < 3; i++) {
        vec3_t pw = v3_add(w.origin, v3_scale(w.dir, ts[i]));
        vec3_t pm = v3_add(mr.origin, v3_scale(mr.dir, ts[i]));
        assert_v3_near(m4_transform_point(model, pm), pw, 1e-5f);
    }
    assert_true(fabsf(v3_len(mr.dir) - 1.0f / 3.0f) < 1e-6f);
    mat4_t singular = m4_scale(0.0f);
    assert_int_equal(pick_ray_to_model(&singular, &w, &mr), MT_ERR_RANGE);
    assert_int_equal(pick_ray_to_model(&model, NULL, &mr), MT_ERR_INVALID);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pick_centre_touch_is_camera_forward),
        cmocka_unit_test(test_pick_corners_hand_computed),
        cmocka_unit_test(test_pick_projected_point_unprojects_through_it),
        cmocka_unit_test(test_pick_ray_rejects_bad_input),
        cmocka_unit_test(test_pick_mat4_inverse),
        cmocka_unit_test(test_pick_drag_hand_computed),
        cmocka_unit_test(test_pick_drag_stays_in_screen_plane),
        cmocka_unit_test(test_pick_drag_rejects_bad_input),
        cmocka_unit_test(test_pick_drag_model_space),
        cmocka_unit_test(test_pick_ray_to_model_keeps_t),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
