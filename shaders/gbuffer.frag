#version 450
#extension GL_GOOGLE_include_directive : require
// G-buffer: albedo (linear), world normal (facing the viewer for double-sided surfaces), world position,
// emission. Position w = 1 marks covered pixels.
#include "shared.h"
layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;
layout(location = 0) out vec4 out_albedo;
layout(location = 1) out vec4 out_normal;
layout(location = 2) out vec4 out_position;
layout(location = 3) out vec4 out_emissive;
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
    vec3 n = normalize(in_normal);
    if (!gl_FrontFacing) n = -n; // only double-sided surfaces draw back faces
    vec3 e = m.emissive.rgb;
    if (m.flags.z != 0u) e *= texture(emissive_tex, in_uv).rgb;
    out_albedo = vec4(base.rgb, (m.flags.x & MATERIAL_UNLIT) != 0u ? 0.0 : 1.0);
    out_normal = vec4(n, m.params.y);
    out_position = vec4(in_pos, 1.0);
    out_emissive = vec4(e, m.params.x);
}
