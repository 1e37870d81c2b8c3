// 2D overlay, fragment stage: vertex colour times the atlas coverage, straight alpha.
#version 450

// R8_UNORM coverage atlas, or a 1×1 white texel when none is set.
layout(set = 0, binding = 0) uniform sampler2D atlas;

layout(location = 0) in vec2 v_uv;
layout(location = 1) in vec4 v_color;

// Linear light; the pipeline blends (src_alpha, one_minus_src_alpha) into the
// sRGB attachment, which decodes, blends and encodes in linear light.
layout(location = 0) out vec4 out_color;

void main()
{
    // Sampled in uniform control flow (implicit derivatives stay defined);
    // clamp to edge makes the lookup at u < 0 harmless.
    float coverage = texture(atlas, v_uv).r;
    if (v_uv.x < 0.0)
        coverage = 1.0;
    out_color = vec4(v_color.rgb, v_color.a * coverage);
}
