#version 450
#extension GL_GOOGLE_include_directive : require
// Deferred direct lighting: Lambertian surfaces lit by the punctual lights with PCF shadow maps, plus emission;
// the environment map where no surface was drawn. Output: linear HDR radiance.
#include "common.glsl"
#include "lights.glsl"
#include "sh_basis.glsl"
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
                // Environment light without visibility: E(n) = sum_lm A_l L_lm Y_lm(n), the coefficients already
                // multiplied by A_l (Ramamoorthi & Hanrahan 2001).
                float y[9];
                sh_eval_order3(n, y);
                vec3 E = vec3(0.0);
                for (int i = 0; i < 9; i++) E += frame.sh_irradiance[i].rgb * y[i];
                // The material's ambient occlusion (G-buffer albedo alpha = 1 + occlusion) dims this term only:
                // glTF's occlusion applies to indirect light, not to the punctual lights.
                irradiance += max(E, vec3(0.0)) * clamp(albedo.a - 1.0, 0.0, 1.0);
            }
            radiance = albedo.rgb / PI * irradiance + e; // Lambert: L = rho / pi * E
        }
    }
    imageStore(out_image, px, vec4(radiance, 1.0));
}
