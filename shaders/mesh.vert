// Shaded mesh, vertex stage: world-space position and normal; the material colour and the tint as two varyings.
#version 450

// Pipeline variants (src/render/pipeline.c, render_mesh_key): what is off is
// never computed, and lavapipe drops the varyings nobody reads (a large part
// of its per-triangle cost).
layout(constant_id = 0) const bool TEXTURED = false; // the base colour texture is sampled
layout(constant_id = 1) const bool VCOLOR = false;   // vertex colours multiply the base colour
layout(constant_id = 2) const bool TINT = false;     // a per-vertex tint is mixed in

// Must match render_ubo_t in src/render/render_internal.h (std140, vec4/mat4 only).
layout(set = 0, binding = 0) uniform Frame {
    mat4 mvp;
    mat4 model;
    mat4 normal_mat; // inverse transpose of model's 3x3, up to a positive scale
    vec4 light_dir;  // world, unit, towards the key light
    vec4 eye_pos;    // world
} u;

// Must match render_material_push_t in src/render/render_internal.h.
layout(push_constant) uniform Material {
    vec4 base_color;    // linear RGBA factor
    float alpha_cutoff; // MASK
} m;

layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec4 in_tint;  // rgb: sRGB display value; a: how much it replaces the surface
layout(location = 3) in vec2 in_uv;
layout(location = 4) in vec4 in_color; // linear RGBA

layout(location = 0) out vec3 v_world;
layout(location = 1) out vec3 v_normal;
// albedo = v_mul.rgb * texture + v_add, which is mix(base * colour * texture, tint, a)
// with the texture-free parts done here, per vertex.
layout(location = 2) out vec4 v_mul;
layout(location = 3) out vec3 v_add;
layout(location = 4) out vec2 v_uv;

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
    vec4 base = m.base_color;
    if (VCOLOR)
        base *= in_color;
    float a = TINT ? clamp(in_tint.a, 0.0, 1.0) : 0.0;
    v_mul = vec4(base.rgb * (1.0 - a), base.a);
    v_add = TINT ? srgb_to_linear(in_tint.rgb) * a : vec3(0.0);
    v_uv = TEXTURED ? in_uv : vec2(0.0);
    gl_Position = u.mvp * vec4(in_pos, 1.0);
}
