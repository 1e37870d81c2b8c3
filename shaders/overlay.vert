// 2D overlay, vertex stage: pixels (top-left origin, y down) to clip space, linearised colour.
#version 450

// Must match overlay_push_t in src/render/overlay.c.
layout(push_constant) uniform Target {
    vec2 size; // target size in pixels
} pc;

// render_overlay_vertex_t (src/render/render.h): 20 bytes.
layout(location = 0) in vec2 in_pos;  // pixels from the top-left
layout(location = 1) in vec2 in_uv;   // atlas coordinates; u < 0: solid colour
layout(location = 2) in vec4 in_rgba; // R8G8B8A8_UNORM: sRGB display values, straight alpha

layout(location = 0) out vec2 v_uv;
layout(location = 1) out vec4 v_color; // linear rgb, straight alpha

// The exact sRGB transfer function (IEC 61966-2-1), as in mesh.vert, so that
// an opaque overlay colour round-trips to the same PNG byte.
vec3 srgb_to_linear(vec3 c)
{
    c = clamp(c, 0.0, 1.0);
    return mix(pow((c + 0.055) / 1.055, vec3(2.4)), c / 12.92, lessThanEqual(c, vec3(0.04045)));
}

void main()
{
    v_uv = in_uv;
    // Alpha is a coverage, not an encoded value: it stays as it is.
    v_color = vec4(srgb_to_linear(in_rgba.rgb), in_rgba.a);
    // Vulkan's clip space has y down, like the pixels: no flip. z sits on the
    // far plane so that only the pipeline's depth state (test and write off)
    // puts the overlay on top: with a depth test it would vanish.
    gl_Position = vec4(in_pos * (2.0 / pc.size) - 1.0, 1.0, 1.0);
}
