// Shaded mesh, vertex stage: world-space position and normal, linearised per-vertex colour.
#version 450

// Must match render_ubo_t in src/render/render_internal.h (std140, vec4/mat4 only).
layout(set = 0, binding = 0) uniform Frame {
    mat4 mvp;
    mat4 model;
    mat4 normal_mat; // inverse transpose of model's 3x3, up to a positive scale
    vec4 light_dir;  // world, unit, towards the key light
    vec4 eye_pos;    // world
} u;

layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec3 in_color; // sRGB display value, white by default

layout(location = 0) out vec3 v_world;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec3 v_color;

// The exact sRGB transfer function (IEC 61966-2-1), not a 2.2 gamma, so
// that an unlit colour round-trips to the same PNG byte.
vec3 srgb_to_linear(vec3 c)
{
    c = clamp(c, 0.0, 1.0);
    return mix(pow((c + 0.055) / 1.055, vec3(2.4)), c / 12.92, lessThanEqual(c, vec3(0.04045)));
}

void main()
{
    v_world = (u.model * vec4(in_pos, 1.0)).xyz;
    v_normal = mat3(u.normal_mat) * in_normal;
    v_color = srgb_to_linear(in_color);
    gl_Position = u.mvp * vec4(in_pos, 1.0);
}
