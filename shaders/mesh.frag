// Shaded mesh, fragment stage: base colour (factor × texture × vertex colour, tinted), alpha modes, unlit or lit (two-sided Lambert key, hemisphere ambient, fill, Blinn-Phong).
#version 450

layout(constant_id = 0) const bool TEXTURED = false;
layout(constant_id = 1) const bool VCOLOR = false;
layout(constant_id = 2) const bool TINT = false;
layout(constant_id = 3) const bool UNLIT = false; // KHR_materials_unlit: the base colour as it is
layout(constant_id = 4) const bool MASK = false;  // alphaMode MASK: below the cutoff is cut away
layout(constant_id = 5) const bool BLEND = false; // alphaMode BLEND: the pipeline blends with alpha

layout(set = 0, binding = 0) uniform Frame {
    mat4 mvp;
    mat4 model;
    mat4 normal_mat;
    vec4 light_dir;
    vec4 eye_pos;
} u;

layout(push_constant) uniform Material {
    vec4 base_color;
    float alpha_cutoff;
} m;

// The material's base colour texture (R8G8B8A8_SRGB: sampled in linear light), or a white texel.
layout(set = 1, binding = 0) uniform sampler2D base_tex;

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_mul;
layout(location = 3) in vec3 v_add;
layout(location = 4) in vec2 v_uv;

// Linear light; the sRGB attachment encodes it for display.
layout(location = 0) out vec4 out_color;

const vec3 SKY = vec3(0.15, 0.16, 0.19);    // ambient from above
const vec3 GROUND = vec3(0.05, 0.045, 0.04); // ambient from below
const vec3 KEY = vec3(0.85, 0.81, 0.75);     // warm key light
const float FILL = 0.12;                     // light from the camera: no black silhouettes
const float SPEC = 0.22;
const float SHININESS = 48.0;

void main()
{
    // Without vertex colours or a tint the per-vertex factor is the push
    // constant: reading it here lets the v_mul varying go.
    vec4 mul = (VCOLOR || TINT) ? v_mul : m.base_color;
    // Sampled in uniform control flow, before any discard (implicit derivatives stay defined).
    vec4 tex = TEXTURED ? texture(base_tex, v_uv) : vec4(1.0);
    vec3 base = mul.rgb * tex.rgb;
    if (TINT)
        base += v_add;
    float alpha = mul.a * tex.a;
    if (MASK && alpha < m.alpha_cutoff)
        discard;
    float out_alpha = BLEND ? alpha : 1.0;
    if (UNLIT) {
        out_color = vec4(clamp(base, 0.0, 1.0), out_alpha);
        return;
    }

    vec3 n = v_normal;
    float len = length(n);
    n = len > 1e-20 ? n / len : vec3(0.0, 1.0, 0.0);
    // Two-sided: a back face (the inside of an open or folded-over mesh) is
    // lit as if its normal pointed at the viewer.
    if (!gl_FrontFacing)
        n = -n;
    vec3 v = normalize(u.eye_pos.xyz - v_world);
    vec3 l = u.light_dir.xyz;

    float ndl = max(dot(n, l), 0.0);
    vec3 ambient = mix(GROUND, SKY, 0.5 + 0.5 * n.y);
    float fill = FILL * max(dot(n, v), 0.0);
    vec3 h = normalize(l + v);
    // Specular only where the key light reaches, so it never shows through
    // the dark side.
    float spec = ndl > 0.0 ? SPEC * pow(max(dot(n, h), 0.0), SHININESS) : 0.0;

    vec3 albedo = base * 0.85;
    vec3 c = albedo * (ambient + KEY * ndl + vec3(fill)) + vec3(spec);
    out_color = vec4(clamp(c, 0.0, 1.0), out_alpha);
}
