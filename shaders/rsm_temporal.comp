#version 450
#extension GL_GOOGLE_include_directive : require
// Temporal accumulation of the RSM indirect light (docs/rsm.md, "Temporal accumulation"). Per pixel with a surface:
//   1. its world position x (camera G-buffer) goes through the previous frame's view-projection to the pixel p' the
//      history holds it at (pixel centres at integer + 1/2, as the rasteriser);
//   2. the four history texels around p' are weighted bilinearly, and a tap counts only where its surface is the
//      pixel's: |n . (x_t - x)| <= plane tolerance x footprint (the world size of a pixel at x) and n . n_t >= the
//      normal cosine (rsm_history.glsl, shared with the filter's relaxation). A disoccluded pixel (its history shows
//      an occluder, or the background) keeps no tap;
//   3. history h with n frames (the kept taps' normalised bilinear mean, of colours and of counts) and this frame's
//      value c blend as a running mean capped at N: m = min(n + 1, N), out = h + (c - h) / m. For n + 1 <= N this is
//      the plain mean of the m frames; after that an exponential moving average with alpha = 1/N.
// A reset (the light moved; first frame) keeps no history. src/passes/rsm_temporal.c (rsm_temporal_cpu) is the C twin,
// operation for operation.
#include "shared.h"
layout(local_size_x = RSM_TEMPORAL_LOCAL, local_size_y = RSM_TEMPORAL_LOCAL) in;
layout(push_constant) uniform Push { rsm_temporal_push P; };
layout(binding = RSM_TEMPORAL_BIND_INDIRECT) uniform sampler2D cur_indirect;
layout(binding = RSM_TEMPORAL_BIND_DIRECT) uniform sampler2D direct_hdr;
layout(binding = RSM_TEMPORAL_BIND_GB_POSITION) uniform sampler2D gb_position;
layout(binding = RSM_TEMPORAL_BIND_GB_NORMAL) uniform sampler2D gb_normal;
layout(std430, binding = RSM_TEMPORAL_BIND_HISTORY) readonly buffer History { rsm_temporal_texel hist[]; };
layout(std430, binding = RSM_TEMPORAL_BIND_OUT_HISTORY) writeonly buffer OutHistory { rsm_temporal_texel out_hist[]; };
layout(binding = RSM_TEMPORAL_BIND_OUT, rgba32f) uniform writeonly image2D out_final;
layout(binding = RSM_TEMPORAL_BIND_OUT_INDIRECT, rgba32f) uniform writeonly image2D out_indirect;

#define RSM_HISTORY_TEXEL(i) hist[i]
#include "rsm_history.glsl"

// The kept history at x (normal n): rgb colour, w frames; w = 0 where nothing is kept.
vec4 history_at(vec3 x, vec3 n)
{
    if (P.size.z != 0u) return vec4(0.0);
    float fp = P.size.w != 0u ? P.accept.w : P.camera.w * length(x - P.camera.xyz);
    return rsm_history_fetch(P.prev_view_proj, ivec2(P.size.xy), x, n, P.accept.y * fp, P.accept.z);
}

void main()
{
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(P.size.x) || px.y >= int(P.size.y)) return;
    int i = px.y * int(P.size.x) + px.x;
    vec3 c = texelFetch(cur_indirect, px, 0).rgb;
    vec4 pos = texelFetch(gb_position, px, 0);
    vec3 acc = c;
    float m = 0.0;
    vec3 n = vec3(0.0);
    if (pos.w != 0.0) {
        n = normalize(texelFetch(gb_normal, px, 0).xyz);
        vec4 h = history_at(pos.xyz, n);
        m = min(h.w + 1.0, P.accept.x);
        acc = h.rgb + (c - h.rgb) / m;
    }
    out_hist[i] = rsm_temporal_texel(vec4(acc, m), vec4(pos.xyz, pos.w != 0.0 ? 1.0 : 0.0), vec4(n, 0.0));
    imageStore(out_final, px, vec4(texelFetch(direct_hdr, px, 0).rgb + acc, 1.0));
    imageStore(out_indirect, px, vec4(acc, m));
}
