#version 450
#extension GL_GOOGLE_include_directive : require
// Display pass: HDR image -> exposure, ACES fit, sRGB, into a UNORM target (viewer, tests).
#include "common.glsl"
layout(location = 0) in vec2 in_uv;
layout(location = 0) out vec4 out_color;
layout(binding = 0) uniform sampler2D hdr;
layout(push_constant) uniform Push { float exposure_ev; } pc;
void main()
{
    vec3 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    out_color = vec4(display_encode(c, pc.exposure_ev), 1.0);
}
