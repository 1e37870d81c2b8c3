/* Tests for the Arcball widget math against Shoemake's formulas and thesis §3.4.2. */
#include "helpers.h"

#include <math.h>
#include <string.h>

#include "input/arcball.h"

#define EPS 1e-5f
#define PI_F 3.14159265358979f

/* Widget at the view centre: inner radius 0.2, dead ring 0.02, ring 0.1 (outer
 * 0.32), z strip from 0.34 to 0.39 right of the centre, gains 2 (defaults). */
static arcball_t widget(float aspect)
{
    arcball_t w;
    arcball_desc_t d = {.aspect = aspect, .inner_radius = 0.2f, .dead_width = 0.02f,
                        .ring_width = 0.1f};
    assert_int_equal(arcball_init(&w, &d, 0.5f, 0.5f, NULL), 0);
    return w;
}

static void assert_v3(vec3_t a, float x, float y, float z)
{
    assert_float_equal(a.x, x, EPS);
    assert_float_equal(a.y, y, EPS);
    assert_float_equal(a.z, z, EPS);
}

/* q and -q are the same rotation. */
static void assert_quat_tol(quat_t q, float x, float y, float z, float w, float tol)
{
    float s = q.w * w + q.x * x + q.y * y + q.z * z < 0.0f ? -1.0f : 1.0f;
    assert_float_equal(s * q.x, x, tol);
    assert_float_equal(s * q.y, y, tol);
    assert_float_equal(s * q.z, z, tol);
    assert_float_equal(s * q.w, w, tol);
}
static void assert_quat_rot(quat_t q, float x, float y, float z, float w)
{
    assert_quat_tol(q, x, y, z, w, EPS);
}
/* On the circle's edge z = sqrt(1 - r²) turns a float rounding of r (~1e-7)
 * into ~3e-4, so rotations that end on the edge are compared to 1e-3. */
static void assert_quat_edge(quat_t q, float x, float y, float z, float w)
{
    assert_quat_tol(q, x, y, z, w, 1e-3f);
}

static void assert_m4(mat4_t a, mat4_t b)
{
    for (int i = 0; i < 16; i++)
        assert_float_equal(a.m[i], b.m[i], EPS);
}

static void test_arcball_map_sphere(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    assert_v3(arcball_map_sphere(&w, 0.5f, 0.5f), 0, 0, 1);
    assert_v3(arcball_map_sphere(&w, 0.6f, 0.5f), 0.5f, 0, sqrtf(0.75f));
    /* Screen y is down, view y is up. */
    assert_v3(arcball_map_sphere(&w, 0.5f, 0.4f), 0, 0.5f, sqrtf(0.75f));
    /* Outside the circle: onto the edge, z = 0. */
    assert_v3(arcball_map_sphere(&w, 0.9f, 0.5f), 1, 0, 0);
    assert_v3(arcball_map_sphere(&w, 0.5f + 0.3f, 0.5f + 0.4f), 0.6f, -0.8f, 0);
    /* Aspect 2: x offsets count double. */
    arcball_t w2 = widget(2.0f);
    assert_v3(arcball_map_sphere(&w2, 0.55f, 0.5f), 0.5f, 0, sqrtf(0.75f));
}

static void test_arcball_drag_rotation(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    /* Shoemake / thesis eq. 3.34: q = (P0 × P1, P0 · P1). Centre to the right
     * edge: P0 = (0,0,1), P1 = (1,0,0), q = (0,1,0; 0): a half turn about +y,
     * the axis in the screen plane perpendicular to the drag. */
    assert_int_equal(arcball_drag_begin(&w, &d, 0.5f, 0.5f, arcball_quat_identity()),
                     ARCBALL_ZONE_INNER);
    arcball_drag_update(&w, &d, 0.7f, 0.5f, &o);
    assert_quat_edge(o.orientation, 0, 1, 0, 0);
    /* A point beyond the edge maps exactly onto it: the same half turn, to float precision. */
    quat_t half = arcball_quat_from_points(arcball_map_sphere(&w, 0.5f, 0.5f),
                                           arcball_map_sphere(&w, 0.75f, 0.5f));
    assert_quat_rot(half, 0, 1, 0, 0);
    assert_v3(o.velocity, 0, 0, 0);
    /* A quarter turn is an arc of 45°: screen radius 0.2·sin 45°. The front
     * point (0,0,1) then goes to the right, (1,0,0). */
    float r45 = 0.2f * sqrtf(0.5f);
    arcball_drag_begin(&w, &d, 0.5f, 0.5f, arcball_quat_identity());
    arcball_drag_update(&w, &d, 0.5f + r45, 0.5f, &o);
    assert_quat_rot(o.orientation, 0, sinf(PI_F / 4), 0, cosf(PI_F / 4));
    assert_v3(m4_transform_point(arcball_quat_to_mat4(o.orientation), v3(0, 0, 1)), 1, 0, 0);
    /* Upwards on screen: about -x (the front point goes up). */
    arcball_drag_begin(&w, &d, 0.5f, 0.5f, arcball_quat_identity());
    arcball_drag_update(&w, &d, 0.5f, 0.5f - r45, &o);
    assert_quat_rot(o.orientation, -sinf(PI_F / 4), 0, 0, cosf(PI_F / 4));
    assert_v3(m4_transform_point(arcball_quat_to_mat4(o.orientation), v3(0, 0, 1)), 0, 1, 0);
}

static void test_arcball_zero_drag_identity(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    arcball_drag_begin(&w, &d, 0.55f, 0.42f, arcball_quat_identity());
    arcball_drag_update(&w, &d, 0.55f, 0.42f, &o);
    assert_quat_rot(o.orientation, 0, 0, 0, 1);
    assert_m4(arcball_quat_to_mat4(o.orientation), m4_identity());
    /* Any sphere point with itself is the identity. */
    vec3_t p = arcball_map_sphere(&w, 0.62f, 0.41f);
    assert_quat_rot(arcball_quat_from_points(p, p), 0, 0, 0, 1);
    /* A non-finite point changes nothing. */
    arcball_drag_update(&w, &d, NAN, 0.5f, &o);
    assert_quat_rot(o.orientation, 0, 0, 0, 1);
}

static void test_arcball_composition(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    /* Within one drag the result depends only on the end points (Shoemake). */
    arcball_drag_begin(&w, &d, 0.45f, 0.52f, arcball_quat_identity());
    arcball_drag_update(&w, &d, 0.6f, 0.35f, &o);
    arcball_drag_update(&w, &d, 0.58f, 0.6f, &o);
    quat_t via = o.orientation;
    quat_t direct = arcball_quat_normalize(arcball_quat_from_points(
        arcball_map_sphere(&w, 0.45f, 0.52f), arcball_map_sphere(&w, 0.58f, 0.6f)));
    assert_quat_rot(via, direct.x, direct.y, direct.z, direct.w);

    /* A second drag starts from the first's orientation: q = q2 · q1, and the
     * matrix is the product of the matrices (second applied after first). */
    quat_t q1 = via;
    arcball_drag_begin(&w, &d, 0.5f, 0.5f, q1);
    arcball_drag_update(&w, &d, 0.5f, 0.5f - 0.2f * sqrtf(0.5f), &o);
    quat_t q2 = {-sinf(PI_F / 4), 0, 0, cosf(PI_F / 4)};
    quat_t q21 = arcball_quat_mul(q2, q1);
    assert_quat_rot(o.orientation, q21.x, q21.y, q21.z, q21.w);
    assert_m4(arcball_quat_to_mat4(o.orientation),
              m4_mul(arcball_quat_to_mat4(q2), arcball_quat_to_mat4(q1)));
}

static void test_arcball_quat_to_mat4(void **state)
{
    (void)state;
    vec3_t axis = v3_norm(v3(1, 2, -0.5f));
    float angle = 0.7f;
    quat_t q = {axis.x * sinf(angle / 2), axis.y * sinf(angle / 2), axis.z * sinf(angle / 2),
                cosf(angle / 2)};
    assert_m4(arcball_quat_to_mat4(q), m4_rotate(axis, angle));
    /* Column-major: a quarter turn about +z takes +x to +y; m[1] is (row 1, col 0). */
    quat_t qz = {0, 0, sinf(PI_F / 4), cosf(PI_F / 4)};
    mat4_t m = arcball_quat_to_mat4(qz);
    assert_float_equal(m.m[1], 1.0f, EPS);
    assert_v3(m4_transform_point(m, v3(1, 0, 0)), 0, 1, 0);
    assert_float_equal(m.m[15], 1.0f, 0);
    assert_float_equal(m.m[12], 0.0f, 0);
    assert_quat_rot(arcball_quat_normalize((quat_t){0, 0, 0, 0}), 0, 0, 0, 1);
}

static void test_arcball_ring_crossing(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    /* Fig. 3.16a: from the centre straight out to (0.75, 0.5); the finger crossed
     * the inner circle at (0.7, 0.5), so v = 2 · ((0.75, 0.5) − (0.7, 0.5)) =
     * (0.1, 0) on screen = (0.1, 0, 0) in view space. */
    arcball_drag_begin(&w, &d, 0.5f, 0.5f, arcball_quat_identity());
    arcball_drag_update(&w, &d, 0.75f, 0.5f, &o);
    assert_v3(o.velocity, 0.1f, 0, 0);
    assert_float_equal(o.anchor_x, 0.7f, EPS);
    assert_float_equal(o.anchor_y, 0.5f, EPS);
    /* The rotation ran up to the crossing (P1 = (1,0,0)) and is held in the ring. */
    assert_quat_edge(o.orientation, 0, 1, 0, 0);
    /* Same anchor while in the ring: finger at (0.75, 0.45) -> screen vector
     * (0.05, -0.05), view (0.1, +0.1, 0) (up on screen is +y). */
    arcball_drag_update(&w, &d, 0.75f, 0.45f, &o);
    assert_v3(o.velocity, 0.1f, 0.1f, 0);
    assert_float_equal(o.anchor_x, 0.7f, EPS);
    assert_quat_edge(o.orientation, 0, 1, 0, 0);
    /* Back inside: velocity stops, the position stays (thesis), rotation resumes
     * from here without a jump. */
    arcball_drag_update(&w, &d, 0.6f, 0.5f, &o);
    assert_v3(o.velocity, 0, 0, 0);
    assert_quat_edge(o.orientation, 0, 1, 0, 0);
    /* Out again, this time upwards through (0.6, 0.5 - sqrt(0.04 - 0.01)). */
    arcball_drag_update(&w, &d, 0.6f, 0.2f, &o);
    float cy = 0.5f - sqrtf(0.03f);
    assert_float_equal(o.anchor_x, 0.6f, EPS);
    assert_float_equal(o.anchor_y, cy, EPS);
    assert_v3(o.velocity, 0, 2.0f * (cy - 0.2f), 0);
    /* The crossing helper directly, on a diagonal segment. */
    float ax, ay;
    arcball_crossing(&w, 0.5f, 0.5f, 0.9f, 0.9f, &ax, &ay);
    assert_float_equal(ax, 0.5f + 0.2f * sqrtf(0.5f), EPS);
    assert_float_equal(ay, 0.5f + 0.2f * sqrtf(0.5f), EPS);
}

static void test_arcball_ring_landed(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    /* Fig. 3.16b: landed in the ring above the centre at (0.5, 0.25); the anchor
     * is the inner circle on that radius, (0.5, 0.3): v = 2·(0, -0.05) on
     * screen = (0, 0.1, 0) in view space. */
    assert_int_equal(arcball_drag_begin(&w, &d, 0.5f, 0.25f, arcball_quat_identity()),
                     ARCBALL_ZONE_RING);
    arcball_drag_update(&w, &d, 0.5f, 0.25f, &o);
    assert_v3(o.velocity, 0, 0.1f, 0);
    assert_float_equal(o.anchor_y, 0.3f, EPS);
    assert_quat_rot(o.orientation, 0, 0, 0, 1);
    /* Sliding round the ring to the left, (0.25, 0.5): anchor (0.3, 0.5), v = (-0.1, 0, 0). */
    arcball_drag_update(&w, &d, 0.25f, 0.5f, &o);
    assert_v3(o.velocity, -0.1f, 0, 0);
    assert_float_equal(o.anchor_x, 0.3f, EPS);
    /* Past the outer circle the touch keeps translating: (0.1, 0.5) -> v = (-0.4, 0, 0). */
    arcball_drag_update(&w, &d, 0.1f, 0.5f, &o);
    assert_v3(o.velocity, -0.4f, 0, 0);
    /* Aspect 2 with a custom gain: (0.625, 0.5) is 0.25 view heights right; anchor
     * x = 0.6; v = 3 · (0.025 · 2) = 0.15. */
    arcball_t w2;
    arcball_desc_t dd = {.aspect = 2.0f, .inner_radius = 0.2f, .translate_gain = 3.0f};
    assert_int_equal(arcball_init(&w2, &dd, 0.5f, 0.5f, NULL), 0);
    arcball_radial_anchor(&w2, 0.625f, 0.5f, &o.anchor_x, &o.anchor_y);
    assert_float_equal(o.anchor_x, 0.6f, EPS);
    assert_v3(arcball_ring_velocity(&w2, 0.625f, 0.5f, 0.6f, 0.5f), 0.15f, 0, 0);
}

static void test_arcball_dead_ring(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    /* Landed in the dead ring (r = 0.21): nothing moves, however the finger moves in it. */
    assert_int_equal(arcball_drag_begin(&w, &d, 0.71f, 0.5f, arcball_quat_identity()),
                     ARCBALL_ZONE_DEAD);
    arcball_drag_update(&w, &d, 0.5f, 0.29f, &o);
    assert_v3(o.velocity, 0, 0, 0);
    assert_quat_rot(o.orientation, 0, 0, 0, 1);
    /* From the centre into the dead ring: rotation held at the crossing, no velocity. */
    arcball_drag_begin(&w, &d, 0.5f, 0.5f, arcball_quat_identity());
    arcball_drag_update(&w, &d, 0.71f, 0.5f, &o);
    assert_v3(o.velocity, 0, 0, 0);
    assert_quat_edge(o.orientation, 0, 1, 0, 0);
    arcball_drag_update(&w, &d, 0.5f, 0.71f, &o);
    assert_v3(o.velocity, 0, 0, 0);
    assert_quat_edge(o.orientation, 0, 1, 0, 0);
    /* On into the ring below: the anchor is still the first crossing (0.7, 0.5). */
    arcball_drag_update(&w, &d, 0.5f, 0.75f, &o);
    assert_float_equal(o.anchor_x, 0.7f, EPS);
    assert_v3(o.velocity, 2.0f * -0.2f, 2.0f * -0.25f, 0);
}

static void test_arcball_zstrip(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    arcball_drag_t d;
    arcball_output_t o;
    /* The strip's middle is z = 0 (thesis §5); up 0.1 -> -z at gain 2. */
    assert_int_equal(arcball_drag_begin(&w, &d, 0.86f, 0.5f, arcball_quat_identity()),
                     ARCBALL_ZONE_ZSTRIP);
    arcball_drag_update(&w, &d, 0.86f, 0.4f, &o);
    assert_v3(o.velocity, 0, 0, -0.2f);
    arcball_drag_update(&w, &d, 0.86f, 0.6f, &o);
    assert_v3(o.velocity, 0, 0, 0.2f);
    /* Within the strip's dead band (default = dead_width 0.02): nothing. */
    arcball_drag_update(&w, &d, 0.86f, 0.51f, &o);
    assert_v3(o.velocity, 0, 0, 0);
    /* Sideways out of the strip: still a z touch. */
    arcball_drag_update(&w, &d, 0.5f, 0.7f, &o);
    assert_v3(o.velocity, 0, 0, 0.4f);
    assert_quat_rot(o.orientation, 0, 0, 0, 1);
    /* A touch that starts outside does nothing. */
    assert_int_equal(arcball_drag_begin(&w, &d, 0.1f, 0.1f, arcball_quat_identity()),
                     ARCBALL_ZONE_OUTSIDE);
    arcball_drag_update(&w, &d, 0.5f, 0.5f, &o);
    assert_v3(o.velocity, 0, 0, 0);
    assert_quat_rot(o.orientation, 0, 0, 0, 1);
}

static void test_arcball_classify(void **state)
{
    (void)state;
    arcball_t w = widget(1.0f);
    assert_int_equal(arcball_classify(&w, 0.5f, 0.5f), ARCBALL_ZONE_INNER);
    assert_int_equal(arcball_classify(&w, 0.69f, 0.5f), ARCBALL_ZONE_INNER);
    assert_int_equal(arcball_classify(&w, 0.5f, 0.29f), ARCBALL_ZONE_DEAD);
    assert_int_equal(arcball_classify(&w, 0.75f, 0.5f), ARCBALL_ZONE_RING);
    assert_int_equal(arcball_classify(&w, 0.5f, 0.81f), ARCBALL_ZONE_RING);
    assert_int_equal(arcball_classify(&w, 0.83f, 0.5f), ARCBALL_ZONE_OUTSIDE); /* the gap */
    assert_int_equal(arcball_classify(&w, 0.86f, 0.5f), ARCBALL_ZONE_ZSTRIP);
    assert_int_equal(arcball_classify(&w, 0.86f, 0.2f), ARCBALL_ZONE_ZSTRIP);
    assert_int_equal(arcball_classify(&w, 0.86f, 0.85f), ARCBALL_ZONE_OUTSIDE);
    assert_int_equal(arcball_classify(&w, 0.9f, 0.5f), ARCBALL_ZONE_OUTSIDE);
    /* The strip is on the right only. */
    assert_int_equal(arcball_classify(&w, 0.14f, 0.5f), ARCBALL_ZONE_OUTSIDE);
    assert_int_equal(arcball_classify(&w, NAN, 0.5f), ARCBALL_ZONE_OUTSIDE);
    /* Aspect 2: 0.09 in x is 0.18 view heights (inner), 0.12 is 0.24 (ring). */
    arcball_t w2 = widget(2.0f);
    assert_int_equal(arcball_classify(&w2, 0.59f, 0.5f), ARCBALL_ZONE_INNER);
    assert_int_equal(arcball_classify(&w2, 0.62f, 0.5f), ARCBALL_ZONE_RING);
    assert_int_equal(arcball_classify(&w2, 0.5f, 0.62f), ARCBALL_ZONE_INNER);
}

static void test_arcball_desc_invalid(void **state)
{
    (void)state;
    arcball_t w;
    mt_diag_t diag = {{0}};
    arcball_desc_t d = {.ring_width = -0.1f};
    assert_int_equal(arcball_init(&w, &d, 0.5f, 0.5f, &diag), MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "ring_width"));
    d = (arcball_desc_t){.z_gain = INFINITY};
    assert_int_equal(arcball_init(&w, &d, 0.5f, 0.5f, &diag), MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "z_gain"));
    assert_int_equal(arcball_init(&w, NULL, NAN, 0.5f, &diag), MT_ERR_RANGE);
    assert_int_equal(arcball_init(NULL, NULL, 0.5f, 0.5f, &diag), MT_ERR_INVALID);
    assert_int_equal(arcball_init(&w, NULL, 0.5f, 0.5f, &diag), 0);
    assert_float_equal(w.desc.inner_radius, 0.15f, 0);
    assert_float_equal(w.desc.strip_dead, w.desc.dead_width, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_arcball_map_sphere),
        cmocka_unit_test(test_arcball_drag_rotation),
        cmocka_unit_test(test_arcball_zero_drag_identity),
        cmocka_unit_test(test_arcball_composition),
        cmocka_unit_test(test_arcball_quat_to_mat4),
        cmocka_unit_test(test_arcball_ring_crossing),
        cmocka_unit_test(test_arcball_ring_landed),
        cmocka_unit_test(test_arcball_dead_ring),
        cmocka_unit_test(test_arcball_zstrip),
        cmocka_unit_test(test_arcball_classify),
        cmocka_unit_test(test_arcball_desc_invalid),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
