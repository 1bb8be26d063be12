#version 450
#extension GL_GOOGLE_include_directive : require
// Display pass: HDR image -> exposure, ACES fit, sRGB, into a UNORM target (viewer, tests).
// mode 0: tone-mapped radiance; 1: linear colour shown as is (albedo); 2: unit vectors as 0.5 + 0.5 n;
// 3: position/emission magnitudes tone-mapped. srgb_target: the target encodes sRGB itself (skip the OETF).
#include "common.glsl"
layout(location = 0) in vec2 in_uv;
layout(location = 0) out vec4 out_color;
layout(binding = 0) uniform sampler2D hdr;
layout(push_constant) uniform Push { float exposure_ev; uint mode; uint srgb_target; uint pad; } pc;
void main()
{
    vec3 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    vec3 linear;
    if (pc.mode == 1u) linear = clamp(c, 0.0, 1.0);
    else if (pc.mode == 2u) linear = srgb_decode(clamp(0.5 + 0.5 * c, 0.0, 1.0));
    else linear = tonemap_aces(max(c, vec3(0.0)) * exp2(pc.exposure_ev));
    if (any(isnan(c)) || any(isinf(c))) linear = vec3(1.0, 0.0, 1.0);
    out_color = vec4(pc.srgb_target != 0u ? linear : srgb_encode(linear), 1.0);
}
