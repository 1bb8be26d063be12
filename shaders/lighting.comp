#version 450
#extension GL_GOOGLE_include_directive : require
// Deferred direct lighting: Lambertian surfaces lit by the punctual lights with PCF shadow maps, plus emission;
// the environment map where no surface was drawn. Output: linear HDR radiance. With FRAME_GLTF the glTF BRDF
// (brdf_gltf.h) for the lights and the split-sum environment light (docs/raster.md, shade_gltf below).
#include "common.glsl"
#include "lights.glsl"
#include "sh_basis.glsl"
#include "brdf_gltf.h"
layout(local_size_x = 8, local_size_y = 8) in;
layout(std140, binding = BIND_FRAME) uniform Frame { gpu_frame frame; };
layout(std430, binding = BIND_LIGHTS) readonly buffer Lights { gpu_light lights[]; };
layout(std430, binding = BIND_SHADOW_VIEWS) readonly buffer Views { gpu_shadow_view views[]; };
layout(binding = BIND_SHADOW_MAP) uniform sampler2DArrayShadow shadow_map;
layout(binding = BIND_GB_ALBEDO) uniform sampler2D gb_albedo;
layout(binding = BIND_GB_NORMAL) uniform sampler2D gb_normal;
layout(binding = BIND_GB_POSITION) uniform sampler2D gb_position;
layout(binding = BIND_GB_EMISSIVE) uniform sampler2D gb_emissive;
layout(binding = BIND_ENV) uniform sampler2D env_map;
layout(binding = BIND_OUT, rgba32f) uniform writeonly image2D out_image;
layout(binding = BIND_IBL_SPECULAR) uniform sampler2DArray ibl_specular;
layout(binding = BIND_IBL_DFG) uniform sampler2D ibl_dfg;
layout(binding = BIND_GB_ANISO) uniform sampler2D gb_aniso;

// Percentage-closer filtering: a (2r+1)^2 box of depth comparisons around the projected point. The receiver is
// pushed along its normal by a fraction of a shadow texel (normal offset, Holbein 2011) before projection; the
// caster side has slope-scaled depth bias (passes/shadow.c).
float shadow_factor(gpu_light l, vec3 p, vec3 n, vec3 to_light, float dist)
{
    int first = int(l.spot.z);
    if (first < 0 || (frame.size.w & FRAME_NO_SHADOWS) != 0u) return 1.0;
    int vi = first;
    if (int(l.direction_type.w) == LIGHT_POINT) vi += cube_face(-to_light);
    gpu_shadow_view v = views[vi];
    float texel = v.params.y > 0.5 ? v.params.x : v.params.x * dist;
    float cosl = clamp(dot(n, to_light), 0.0, 1.0);
    vec3 q = p + n * (frame.env.z * texel * (1.0 + 2.0 * sqrt(1.0 - cosl * cosl)));
    vec4 c = v.view_proj * vec4(q, 1.0);
    if (c.w <= 0.0) return 1.0;
    vec3 ndc = c.xyz / c.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0))) || ndc.z > 1.0) return 1.0;
    vec2 size = vec2(textureSize(shadow_map, 0).xy);
    int r = int(frame.env.y);
    float sum = 0.0;
    for (int y = -r; y <= r; y++)
        for (int x = -r; x <= r; x++)
            sum += texture(shadow_map, vec4(uv + vec2(x, y) / size, v.params.z, ndc.z));
    return sum / float((2 * r + 1) * (2 * r + 1));
}

vec3 sh_irradiance(vec3 n)
{
    // E(n) = sum_lm A_l L_lm Y_lm(n), the coefficients already multiplied by A_l (Ramamoorthi & Hanrahan 2001).
    float y[9];
    sh_eval_order3(n, y);
    vec3 E = vec3(0.0);
    for (int i = 0; i < 9; i++) E += frame.sh_irradiance[i].rgb * y[i];
    return max(E, vec3(0.0));
}

// The prefiltered environment in map direction d at a roughness: roughness 0 is the map itself, layer k - 1 holds
// roughness k / layers; linear between the two layers around it (part of the method's error, docs/raster.md).
vec3 prefiltered(vec3 d, float roughness)
{
    float layers = frame.env.w, t = clamp(roughness, 0.0, 1.0) * layers;
    float k = min(floor(t), layers - 1.0), f = t - k;
    vec2 uv = latlong_uv(d);
    vec3 lo = k < 0.5 ? textureLod(env_map, uv, 0.0).rgb : textureLod(ibl_specular, vec3(uv, k - 1.0), 0.0).rgb;
    vec3 hi = textureLod(ibl_specular, vec3(uv, k), 0.0).rgb;
    return frame.env.x * mix(lo, hi, f);
}

// Radiance towards v of a glTF surface: sum over the lights of f(l, v) E_l (the full BRDF, shadowed), plus, with
// FRAME_SH_AMBIENT, the environment by the split sum: (1 - metallic) (1 - 0.04) C(n.v) base / pi E_SH(n) +
// prefiltered(r, roughness) (F0 A + B), F0 = mix(0.04, base, metallic), both times the occlusion.
// aniso: KHR_materials_anisotropy from the G-buffer (world direction, strength): the BRDF's frame has x along the
// direction, so the lights see the anisotropic GGX of brdf_gltf.h (the path tracer's); the environment's lookup
// direction comes from a bent normal (below; docs/raster.md measures its error).
vec3 shade_gltf(vec3 p, vec3 n, vec3 v, vec4 albedo, float metallic, float roughness, vec4 aniso)
{
    // A normal-mapped normal can face away from the viewer: bend it to n.v = 1e-3 (as glTF viewers clamp n.v).
    float nv = dot(n, v);
    if (nv < 1e-3) n = normalize(n + v * (1e-3 - nv));
    nv = max(dot(n, v), 1e-3);
    bg_material m;
    m.base = albedo.rgb, m.metallic = metallic, m.roughness = roughness, m.anisotropy = 0.0, m.aniso_cos = 1.0, m.aniso_sin = 0.0;
    vec3 t = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 ta = aniso.xyz - n * dot(n, aniso.xyz); // the direction again in the plane of the (bent) normal
    if (aniso.w > 0.0 && dot(ta, ta) > 1e-12) t = ta, m.anisotropy = clamp(aniso.w, 0.0, 1.0);
    t = normalize(t - n * dot(n, t));
    vec3 b = cross(n, t);
    vec3 vl = vec3(dot(v, t), dot(v, b), nv);
    vec3 radiance = vec3(0.0);
    if ((frame.size.w & FRAME_NO_DIRECT) == 0u) {
        for (uint i = 0u; i < frame.size.z; i++) {
            vec3 to_light;
            float dist;
            vec3 E = light_irradiance(lights[i], p, n, to_light, dist);
            if (max(E.r, max(E.g, E.b)) <= 0.0) continue;
            E *= shadow_factor(lights[i], p, n, to_light, dist);
            radiance += bg_eval(m, vec3(dot(to_light, t), dot(to_light, b), dot(to_light, n)), vl) * E;
        }
    }
    if ((frame.size.w & FRAME_SH_AMBIENT) != 0u) {
        float n_dfg = float(textureSize(ibl_dfg, 0).x);
        vec2 uv = (vec2(nv, roughness) * (n_dfg - 1.0) + 0.5) / n_dfg;
        vec3 dfg = textureLod(ibl_dfg, uv, 0.0).xyz;
        vec3 f0 = mix(vec3(BG_DIELECTRIC_F0), albedo.rgb, metallic);
        // The lobe's dominant direction (Lagarde & de Rousiers 2014, "Moving Frostbite to PBR", listing 23): for
        // rough surfaces the cosine pulls the lobe from the mirror direction towards n; the split sum's n = v = r
        // prefilter cannot, so the lookup moves instead (docs/raster.md measures both).
        float s = (1.0 - roughness) * (sqrt(1.0 - roughness) + roughness);
        // Anisotropy: the bent normal of Filament (section "Anisotropy" of its IBL chapter, after Revie 2011) as the
        // glTF Sample Viewer and three.js use it: a lobe stretched along t reflects as if the normal leaned towards
        // v within the plane of n and t, n_a = normalize(v - b (b.v)), by the weight 1 - (1 - strength
        // (1 - roughness))^4; the prefilter and the DFG stay isotropic at the base roughness. Exact at strength 0.
        vec3 nb = n, na = v - b * dot(b, v);
        if (m.anisotropy > 0.0 && dot(na, na) > 1e-8) {
            float bend = 1.0 - m.anisotropy * (1.0 - roughness), bend2 = bend * bend;
            nb = normalize(mix(normalize(na), n, bend2 * bend2));
        }
        vec3 r = mat3(frame.env_from_world) * normalize(mix(nb, reflect(-v, nb), s));
        vec3 diffuse = (1.0 - metallic) * (1.0 - BG_DIELECTRIC_F0) * dfg.z * albedo.rgb / PI * sh_irradiance(n);
        radiance += (diffuse + prefiltered(r, roughness) * (f0 * dfg.x + dfg.y)) * clamp(albedo.a - 1.0, 0.0, 1.0);
    }
    return radiance;
}

void main()
{
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(frame.size.x) || px.y >= int(frame.size.y)) return;
    vec4 pos = texelFetch(gb_position, px, 0);
    vec3 radiance = vec3(0.0);
    if (pos.w == 0.0) {
        // Background: the environment seen through the pixel centre.
        if ((frame.size.w & FRAME_HAS_ENV) != 0u) {
            vec2 ndc = (vec2(px) + 0.5) / vec2(frame.size.xy) * 2.0 - 1.0;
            // z = 0.5 rather than the far plane, which is at infinity for an infinite projection
            vec4 a = frame.inv_view_proj * vec4(ndc, 0.0, 1.0), b = frame.inv_view_proj * vec4(ndc, 0.5, 1.0);
            vec3 dir = b.xyz / b.w - a.xyz / a.w;
            dir = mat3(frame.env_from_world) * dir;
            radiance = frame.env.x * textureLod(env_map, latlong_uv(dir), 0.0).rgb;
        }
    } else {
        vec4 albedo = texelFetch(gb_albedo, px, 0);
        vec3 n = normalize(texelFetch(gb_normal, px, 0).xyz);
        vec3 e = texelFetch(gb_emissive, px, 0).rgb;
        if (albedo.a == 0.0) {
            radiance = albedo.rgb + e; // unlit material
        } else if ((frame.size.w & FRAME_GLTF) != 0u) {
            // v from the pixel's ray (perspective or orthographic), as the background's direction
            vec2 ndc = (vec2(px) + 0.5) / vec2(frame.size.xy) * 2.0 - 1.0;
            vec4 a = frame.inv_view_proj * vec4(ndc, 0.0, 1.0), b = frame.inv_view_proj * vec4(ndc, 0.5, 1.0);
            vec3 v = normalize(a.xyz / a.w - b.xyz / b.w);
            radiance = shade_gltf(pos.xyz, n, v, albedo, texelFetch(gb_emissive, px, 0).w, texelFetch(gb_normal, px, 0).w,
                                  texelFetch(gb_aniso, px, 0)) + e;
        } else {
            vec3 irradiance = vec3(0.0);
            if ((frame.size.w & FRAME_NO_DIRECT) == 0u) {
                for (uint i = 0u; i < frame.size.z; i++) {
                    vec3 to_light;
                    float dist;
                    vec3 E = light_irradiance(lights[i], pos.xyz, n, to_light, dist);
                    if (max(E.r, max(E.g, E.b)) > 0.0) E *= shadow_factor(lights[i], pos.xyz, n, to_light, dist);
                    irradiance += E;
                }
            }
            if ((frame.size.w & FRAME_SH_AMBIENT) != 0u) {
                // Environment light without visibility. The material's ambient occlusion (G-buffer albedo alpha =
                // 1 + occlusion) dims this term only: glTF's occlusion applies to indirect light, not to the lights.
                irradiance += sh_irradiance(n) * clamp(albedo.a - 1.0, 0.0, 1.0);
            }
            radiance = albedo.rgb / PI * irradiance + e; // Lambert: L = rho / pi * E
        }
    }
    imageStore(out_image, px, vec4(radiance, 1.0));
}
