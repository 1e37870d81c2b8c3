// The overlay's cached layer, fragment stage: the baked pixel, premultiplied linear colour, blended "over" (ONE, ONE_MINUS_SRC_ALPHA).
#version 450

// R16G16B16A16_SFLOAT, the size of the target: exactly one texel per pixel.
layout(set = 0, binding = 0) uniform sampler2D layer;

layout(location = 0) out vec4 out_color;

void main()
{
    out_color = texelFetch(layer, ivec2(gl_FragCoord.xy), 0);
}
