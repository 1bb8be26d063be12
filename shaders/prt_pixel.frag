#version 460
#extension GL_GOOGLE_include_directive : require
// PRT per-pixel shading: the transport of the triangle's three vertices interpolated with the pixel's barycentrics,
// then the dot product with the lighting here (diffuse); glossy: the transferred coefficients c_j interpolated and
// evaluated in this pixel's view direction.
#include "prt_render.glsl"
layout(location = 0) in vec2 in_uv;
layout(location = 1) in vec4 in_color;
layout(location = 2) in vec3 in_bary;
layout(location = 3) in vec3 in_pos;
layout(location = 4) flat in uint in_tri;
layout(location = 0) out vec4 out_radiance;
layout(std140, binding = BIND_FRAME) uniform Frame { gpu_frame frame; };
layout(std430, binding = BIND_MATERIALS) readonly buffer Materials { gpu_material materials[]; };
layout(binding = BIND_BASE_TEX) uniform sampler2D base_tex;
layout(binding = BIND_EMISSIVE_TEX) uniform sampler2D emissive_tex;
layout(std430, binding = PRT_BIND_TRANSPORT) readonly buffer Transport { float t[]; };
layout(std430, binding = PRT_BIND_SHADED) readonly buffer Shaded { vec4 shaded[]; };
layout(std430, binding = PRT_BIND_INDICES) readonly buffer Indices { uint tri_indices[]; };
layout(push_constant) uniform Push { gpu_draw_push draw; };
void main()
{
    gpu_material m = materials[draw.material];
    vec4 base = m.base_color * in_color;
    if (m.flags.y != 0u) base *= texture(base_tex, in_uv);
    if ((m.flags.x & MATERIAL_ALPHA_MASK) != 0u && base.a < m.params.z) discard;
    vec3 e = m.emissive.rgb;
    if (m.flags.z != 0u) e *= texture(emissive_tex, in_uv).rgb;
    uint v0 = tri_indices[3u * in_tri], v1 = tri_indices[3u * in_tri + 1u], v2 = tri_indices[3u * in_tri + 2u];
    vec3 b = in_bary / (in_bary.x + in_bary.y + in_bary.z);
    vec3 d = vec3(0.0);
    for (uint k = 0u; k < NK; k++) {
        vec3 tk;
        if (CHANNELS == 1u) {
            tk = vec3(b.x * t[v0 * DND + k] + b.y * t[v1 * DND + k] + b.z * t[v2 * DND + k]);
        } else {
            uint o = 3u * k;
            tk = b.x * vec3(t[v0 * DND + o], t[v0 * DND + o + 1u], t[v0 * DND + o + 2u]) +
                 b.y * vec3(t[v1 * DND + o], t[v1 * DND + o + 1u], t[v1 * DND + o + 2u]) +
                 b.z * vec3(t[v2 * DND + o], t[v2 * DND + o + 1u], t[v2 * DND + o + 2u]);
        }
        d += prm.light[k].rgb * tk;
    }
    vec3 s = vec3(0.0);
    if (GLOSSY != 0u) {
        prt_sh_eval(normalize(prm.camera.xyz - in_pos * prm.camera.w));
        for (uint j = 0u; j < NK; j++) {
            vec3 c = b.x * shaded[v0 * STRIDE + 2u + j].rgb + b.y * shaded[v1 * STRIDE + 2u + j].rgb + b.z * shaded[v2 * STRIDE + 2u + j].rgb;
            s += c * g_y[j];
        }
    }
    out_radiance = vec4(prt_surface(m, base.rgb, e, d, s), 1.0);
}
