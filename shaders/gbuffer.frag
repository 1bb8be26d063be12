#version 450
#extension GL_GOOGLE_include_directive : require
// G-buffer: albedo (linear; alpha 0 = unlit, else 1 + ambient occlusion in [0, 1]), world normal (facing the
// viewer for double-sided surfaces; w = roughness), world position, emission (w = metallic). Metallic and
// roughness are the factors times the metallic-roughness texel (B, G; mg_material's rule). Position w = 1 marks covered pixels. Textures are sampled at their KHR_texture_transform UVs
// (scene_uv_apply); the normal map perturbs the normal in the tangent frame (scene_normal_map is the C twin).
// Anisotropy (KHR_materials_anisotropy): the direction and strength mg_material computes from the factors and the
// anisotropy texel (the path tracer's surface_gltf), the direction turned into world space in the frame of the
// mapped normal (T = the vertex tangent Gram-Schmidt against it, B = w n x T): xyz unit direction, w strength.
#include "shared.h"
#include "brdf_gltf.h"
#include "material_gltf.h"
layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;
layout(location = 4) in vec4 in_tangent;
layout(location = 5) in vec2 in_uv1;
layout(location = 0) out vec4 out_albedo;
layout(location = 1) out vec4 out_normal;
layout(location = 2) out vec4 out_position;
layout(location = 3) out vec4 out_emissive;
layout(location = 4) out vec4 out_aniso;
layout(std430, binding = BIND_MATERIALS) readonly buffer Materials { gpu_material materials[]; };
layout(binding = BIND_BASE_TEX) uniform sampler2D base_tex;
layout(binding = BIND_EMISSIVE_TEX) uniform sampler2D emissive_tex;
layout(binding = BIND_NORMAL_TEX) uniform sampler2D normal_tex;
layout(binding = BIND_OCCLUSION_TEX) uniform sampler2D occlusion_tex;
layout(binding = BIND_MR_TEX) uniform sampler2D mr_tex;
layout(binding = BIND_ANISO_TEX) uniform sampler2D aniso_tex;
layout(push_constant) uniform Push { gpu_draw_push draw; };
// The UV a texture slot samples: its TEXCOORD set (r0.w) through its transform rows (shared.h, gpu_material);
// the transform and the normal map are material_gltf.h's, the path tracer's and the C tests' one source.
vec2 slot_uv(vec4 r0, vec4 r1)
{
    vec2 uv = r0.w != 0.0 ? in_uv1 : in_uv;
    return mg_uv(r0.xyz, r1.xyz, uv.x, uv.y).xy;
}

// The normal map in the frame of the vertex tangent; where the tangent runs along n the G-buffer keeps the
// unmapped normal (scene_normal_map and the path tracer map in an arbitrary frame there: a degenerate tangent).
vec3 normal_mapped(vec3 n, vec4 t, vec3 rgb, float scale)
{
    vec3 tt = t.xyz - n * dot(n, t.xyz);
    if (dot(tt, tt) < 1e-20) return n;
    return mg_normal_map(n, t.xyz, t.w, rgb, scale, normalize(tt));
}

// The anisotropy of the material at this pixel in world space: (direction, strength); strength 0 where the tangent
// runs along n (no frame) or the material is isotropic.
vec4 anisotropy_world(gpu_material m, vec3 n, vec4 t)
{
    if (m.aniso.x <= 0.0) return vec4(1.0, 0.0, 0.0, 0.0);
    vec3 an = (m.flags.x & MATERIAL_ANISO) != 0u ? texture(aniso_tex, slot_uv(m.uv_aniso[0], m.uv_aniso[1])).rgb : vec3(1.0, 0.5, 1.0);
    bg_material g = mg_material(vec3(1.0), 0.0, 1.0, vec3(1.0), m.aniso.x, m.aniso.y, an);
    vec3 tt = t.xyz - n * dot(n, t.xyz);
    if (dot(tt, tt) < 1e-20 || g.anisotropy <= 0.0) return vec4(1.0, 0.0, 0.0, 0.0);
    tt = normalize(tt);
    vec3 b = (t.w < 0.0 ? -1.0 : 1.0) * cross(n, tt);
    return vec4(normalize(g.aniso_cos * tt + g.aniso_sin * b), g.anisotropy);
}

void main()
{
    gpu_material m = materials[draw.material];
    vec4 base = m.base_color * in_color;
    if (m.flags.y != 0u) base *= texture(base_tex, slot_uv(m.uv_base[0], m.uv_base[1]));
    if ((m.flags.x & MATERIAL_ALPHA_MASK) != 0u && base.a < m.params.z) discard;
    vec3 n = normalize(in_normal);
    vec4 t = in_tangent;
    if (!gl_FrontFacing) n = -n, t.w = -t.w; // only double-sided surfaces draw back faces: mirror the frame too
    if (m.flags.w != 0u) n = normal_mapped(n, t, texture(normal_tex, slot_uv(m.uv_normal[0], m.uv_normal[1])).rgb, m.params.w);
    vec3 e = m.emissive.rgb;
    if (m.flags.z != 0u) e *= texture(emissive_tex, slot_uv(m.uv_emissive[0], m.uv_emissive[1])).rgb;
    // glTF occlusion: 1 + strength * (R - 1), for the environment (ambient) light only (lighting.comp).
    float ao = 1.0;
    if ((m.flags.x & MATERIAL_OCCLUSION) != 0u)
        ao = 1.0 + m.params2.x * (texture(occlusion_tex, slot_uv(m.uv_occlusion[0], m.uv_occlusion[1])).r - 1.0);
    float metallic = m.params.x, roughness = m.params.y;
    if ((m.flags.x & MATERIAL_MR) != 0u) {
        vec3 mr = texture(mr_tex, slot_uv(m.uv_mr[0], m.uv_mr[1])).rgb;
        metallic = clamp(metallic * mr.b, 0.0, 1.0), roughness = clamp(roughness * mr.g, 0.0, 1.0);
    }
    out_albedo = vec4(base.rgb, (m.flags.x & MATERIAL_UNLIT) != 0u ? 0.0 : 1.0 + ao);
    out_normal = vec4(n, roughness);
    out_position = vec4(in_pos, 1.0);
    out_emissive = vec4(e, metallic);
    out_aniso = anisotropy_world(m, n, t);
}
