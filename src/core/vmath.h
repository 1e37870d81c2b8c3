/* Small float math: vec3, quaternions and column-major 4×4 matrices (right-handed). */
#ifndef MT_CORE_VMATH_H
#define MT_CORE_VMATH_H

#include <math.h>

/* Conventions: right-handed coordinates, column-major matrices (m[col*4+row],
 * as GLSL and Vulkan expect), vectors are columns: p' = M p. Camera looks down
 * -z in view space; projection maps depth to Vulkan's [0,1] with y down in
 * clip space handled by the projection (so +y is up on screen). */

typedef struct vec3 { float x, y, z; } vec3_t;
typedef struct quat { float x, y, z, w; } quat_t;
typedef struct mat4 { float m[16]; } mat4_t;

static inline vec3_t v3(float x, float y, float z) { return (vec3_t){x, y, z}; }
static inline vec3_t v3_add(vec3_t a, vec3_t b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline vec3_t v3_sub(vec3_t a, vec3_t b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline vec3_t v3_scale(vec3_t a, float s) { return v3(a.x * s, a.y * s, a.z * s); }
static inline float v3_dot(vec3_t a, vec3_t b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline vec3_t v3_cross(vec3_t a, vec3_t b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float v3_len(vec3_t a) { return sqrtf(v3_dot(a, a)); }
static inline vec3_t v3_norm(vec3_t a)
{
    float l = v3_len(a);
    return l > 0.0f ? v3_scale(a, 1.0f / l) : a;
}

static inline mat4_t m4_identity(void)
{
    mat4_t r = {{0}};
    r.m[0] = r.m[5] = r.m[10] = r.m[15] = 1.0f;
    return r;
}

static inline mat4_t m4_mul(mat4_t a, mat4_t b)
{
    mat4_t r;
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            float s = 0.0f;
            for (int k = 0; k < 4; k++)
                s += a.m[k * 4 + row] * b.m[c * 4 + k];
            r.m[c * 4 + row] = s;
        }
    return r;
}

static inline vec3_t m4_transform_point(mat4_t a, vec3_t p)
{
    float x = a.m[0] * p.x + a.m[4] * p.y + a.m[8] * p.z + a.m[12];
    float y = a.m[1] * p.x + a.m[5] * p.y + a.m[9] * p.z + a.m[13];
    float z = a.m[2] * p.x + a.m[6] * p.y + a.m[10] * p.z + a.m[14];
    float w = a.m[3] * p.x + a.m[7] * p.y + a.m[11] * p.z + a.m[15];
    return w != 0.0f && w != 1.0f ? v3(x / w, y / w, z / w) : v3(x, y, z);
}

static inline mat4_t m4_translate(vec3_t t)
{
    mat4_t r = m4_identity();
    r.m[12] = t.x;
    r.m[13] = t.y;
    r.m[14] = t.z;
    return r;
}

static inline mat4_t m4_scale(float s)
{
    mat4_t r = m4_identity();
    r.m[0] = r.m[5] = r.m[10] = s;
    return r;
}

/* Rotation by `angle` radians about the unit axis `a` (right-hand rule). */
static inline mat4_t m4_rotate(vec3_t a, float angle)
{
    float c = cosf(angle), s = sinf(angle), t = 1.0f - c;
    mat4_t r = m4_identity();
    r.m[0] = t * a.x * a.x + c;
    r.m[1] = t * a.x * a.y + s * a.z;
    r.m[2] = t * a.x * a.z - s * a.y;
    r.m[4] = t * a.x * a.y - s * a.z;
    r.m[5] = t * a.y * a.y + c;
    r.m[6] = t * a.y * a.z + s * a.x;
    r.m[8] = t * a.x * a.z + s * a.y;
    r.m[9] = t * a.y * a.z - s * a.x;
    r.m[10] = t * a.z * a.z + c;
    return r;
}

/* View matrix of a camera at `eye` looking at `at` with `up` roughly up. */
static inline mat4_t m4_look_at(vec3_t eye, vec3_t at, vec3_t up)
{
    vec3_t f = v3_norm(v3_sub(at, eye));
    vec3_t s = v3_norm(v3_cross(f, up));
    vec3_t u = v3_cross(s, f);
    mat4_t r = m4_identity();
    r.m[0] = s.x; r.m[4] = s.y; r.m[8] = s.z;
    r.m[1] = u.x; r.m[5] = u.y; r.m[9] = u.z;
    r.m[2] = -f.x; r.m[6] = -f.y; r.m[10] = -f.z;
    r.m[12] = -v3_dot(s, eye);
    r.m[13] = -v3_dot(u, eye);
    r.m[14] = v3_dot(f, eye);
    return r;
}

/* Perspective projection for Vulkan: depth in [0,1], clip-space y flipped so
 * that view-space +y appears up on screen. `fovy` in radians. */
static inline mat4_t m4_perspective(float fovy, float aspect, float znear, float zfar)
{
    float f = 1.0f / tanf(fovy * 0.5f);
    mat4_t r = {{0}};
    r.m[0] = f / aspect;
    r.m[5] = -f;
    r.m[10] = zfar / (znear - zfar);
    r.m[11] = -1.0f;
    r.m[14] = znear * zfar / (znear - zfar);
    return r;
}

#endif
