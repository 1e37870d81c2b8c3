// The overlay's cached layer, vertex stage: one quad over its pixel box, from the vertex index (no vertex buffer).
#version 450

// Must match layer_push_t in src/render/overlay_layer.c.
layout(push_constant) uniform Box {
    vec4 box;  // x0, y0, x1, y1 in pixels from the top-left
    vec2 size; // target size in pixels
} pc;

void main()
{
    const vec2 corner[6] = vec2[](vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(1.0, 1.0), vec2(0.0, 0.0), vec2(1.0, 1.0),
                                  vec2(0.0, 1.0));
    vec2 p = mix(pc.box.xy, pc.box.zw, corner[gl_VertexIndex]);
    // As overlay.vert: pixels to clip space, z on the far plane.
    gl_Position = vec4(p * (2.0 / pc.size) - 1.0, 1.0, 1.0);
}
