#version 450
#extension GL_GOOGLE_include_directive : require
// Reflective shadow map targets (shared.h, section rsm): world position + a_p = A_p / pi, and the packed normal,
// albedo and flux factor q. Reflected flux Phi_p = rho * colour * intensity * q (docs/rsm.md).
// The pass draws both faces of everything, as the shadow maps do, so every occluder occludes. A texel reflects
// when its surface faces the light on the side the light sees: front faces, and back faces of double-sided
// materials (whose normal then flips towards the light, as the G-buffer flips it towards the camera). Back faces
// of single-sided surfaces and unlit materials reflect nothing (q = 0), like the direct light of lighting.comp.
#include "common.glsl"
#include "rsm_common.glsl"
layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;
layout(location = 0) out vec4 out_position;
layout(location = 1) out uvec4 out_normal_flux;
layout(std430, binding = RSM_BIND_LIGHTS) readonly buffer Lights { rsm_light lights[]; };
layout(std430, binding = BIND_MATERIALS) readonly buffer Materials { gpu_material materials[]; };
layout(binding = BIND_BASE_TEX) uniform sampler2D base_tex;
layout(push_constant) uniform Push { gpu_draw_push draw; };
void main()
{
    // The texel's world area: the parallelogram of the position's screen derivatives (before any discard, so
    // the derivatives are taken in uniform control flow).
    float area = length(cross(dFdx(in_pos), dFdy(in_pos)));
    gpu_material m = materials[draw.material];
    vec4 base = m.base_color * in_color;
    if (m.flags.y != 0u) base *= texture(base_tex, in_uv);
    if ((m.flags.x & MATERIAL_ALPHA_MASK) != 0u && base.a < m.params.z) discard;
    rsm_light L = lights[draw.shadow_view];
    vec3 n = normalize(in_normal);
    if (!gl_FrontFacing) n = -n;
    vec3 to_surface;
    float dist = 1.0;
    if (int(L.position_type.w) == LIGHT_DIRECTIONAL) {
        to_surface = L.direction_range.xyz;
    } else {
        vec3 d = in_pos - L.position_type.xyz;
        dist = max(length(d), 1e-20);
        to_surface = d / dist;
    }
    bool reflects = (gl_FrontFacing || (m.flags.x & MATERIAL_DOUBLE_SIDED) != 0u) && (m.flags.x & MATERIAL_UNLIT) == 0u &&
                    dot(n, to_surface) < 0.0;
    float q = reflects ? rsm_texel_flux_factor(L, floor(gl_FragCoord.xy), to_surface, dist) : 0.0;
    out_position = vec4(in_pos, max(area, 1e-12) / PI);
    out_normal_flux = uvec4(packHalf2x16(n.xy), packHalf2x16(vec2(n.z, base.r)), packHalf2x16(base.gb), floatBitsToUint(q));
}
