#version 460
#extension GL_GOOGLE_include_directive : require
// The environment behind the PRT draw, through each pixel's centre (as lighting.comp shows it).
#include "shared.h"
#include "common.glsl"
layout(location = 0) in vec2 in_uv;
layout(location = 0) out vec4 out_radiance;
layout(std140, binding = BIND_FRAME) uniform Frame { gpu_frame frame; };
layout(binding = BIND_ENV) uniform sampler2D env_map;
void main()
{
    vec3 radiance = vec3(0.0);
    if ((frame.size.w & FRAME_HAS_ENV) != 0u) {
        vec2 ndc = gl_FragCoord.xy / vec2(frame.size.xy) * 2.0 - 1.0;
        vec4 a = frame.inv_view_proj * vec4(ndc, 0.0, 1.0), b = frame.inv_view_proj * vec4(ndc, 0.5, 1.0);
        vec3 dir = mat3(frame.env_from_world) * (b.xyz / b.w - a.xyz / a.w);
        radiance = frame.env.x * textureLod(env_map, latlong_uv(dir), 0.0).rgb;
    }
    out_radiance = vec4(radiance, 1.0);
}
