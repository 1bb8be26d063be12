#version 460
#extension GL_GOOGLE_include_directive : require
// PRT per-vertex shading: interpolated D (and S) times the surface's albedo at the pixel.
#include "prt_render.glsl"
layout(location = 0) in vec2 in_uv;
layout(location = 1) in vec4 in_color;
layout(location = 2) in vec3 in_d;
layout(location = 3) in vec3 in_s;
layout(location = 0) out vec4 out_radiance;
layout(std430, binding = BIND_MATERIALS) readonly buffer Materials { gpu_material materials[]; };
layout(binding = BIND_BASE_TEX) uniform sampler2D base_tex;
layout(binding = BIND_EMISSIVE_TEX) uniform sampler2D emissive_tex;
layout(push_constant) uniform Push { gpu_draw_push draw; };
void main()
{
    gpu_material m = materials[draw.material];
    vec4 base = m.base_color * in_color;
    if (m.flags.y != 0u) base *= texture(base_tex, in_uv);
    if ((m.flags.x & MATERIAL_ALPHA_MASK) != 0u && base.a < m.params.z) discard;
    vec3 e = m.emissive.rgb;
    if (m.flags.z != 0u) e *= texture(emissive_tex, in_uv).rgb;
    out_radiance = vec4(prt_surface(m, base.rgb, e, in_d, in_s), 1.0);
}
