#version 450
#extension GL_GOOGLE_include_directive : require
// One pass of the edge-stopping a-trous filter of the RSM irradiance (docs/rsm.md, "Clean images"): every sample of
// the gathering grid (the low-resolution samples, or every pixel at F = 1) becomes the normalised weighted mean of
// the 5 x 5 taps at offsets -2..2 times the pass's step, weighted by the B3 spline and by the geometry edge-stopping
// weight (rsm_common.glsl). Passes with steps 1, 2, 4, ... ping-pong between two buffers; the upsampling then reads
// the filtered samples.
// With the temporal pass's history (m0 = P.sigma.z > 0; docs/rsm-temporal.md, "The filter relaxes with the
// history"): the first pass keeps each sample's unfiltered irradiance U (raw), and the last pass returns
// U + w (A U - U), A U the passes' result, w = m0 / (m0 + n) with n the frames of history the temporal pass holds at
// the sample's surface (rsm_history.glsl: reprojected, kept only where the surface agrees). No history (n = 0: the
// first frame, a disoccluded surface) returns A U itself, the full filter. src/passes/rsm_cpu.c (rsm_filter_cpu) is
// the plain C twin.
#include "common.glsl"
#include "rsm_common.glsl"
layout(local_size_x = RSM_FILTER_LOCAL, local_size_y = RSM_FILTER_LOCAL) in;
layout(push_constant) uniform Push { rsm_filter_push P; };
layout(std430, binding = RSM_FILTER_BIND_SRC) readonly buffer Src { rsm_lowres_sample src[]; };
layout(std430, binding = RSM_FILTER_BIND_DST) writeonly buffer Dst { rsm_lowres_sample dst[]; };
layout(std430, binding = RSM_FILTER_BIND_RAW) buffer Raw { vec4 raw[]; };
layout(std430, binding = RSM_FILTER_BIND_HISTORY) readonly buffer History { rsm_temporal_texel history[]; };
#define RSM_HISTORY_TEXEL(i) history[i]
#include "rsm_history.glsl"

void main()
{
    ivec2 id = ivec2(gl_GlobalInvocationID.xy), size = ivec2(P.size.xy);
    if (id.x >= size.x || id.y >= size.y) return;
    int i = id.y * size.x + id.x;
    rsm_lowres_sample c = src[i];
    if (c.irradiance.w == 0.0) {
        dst[i] = c;
        return;
    }
    int step = int(P.size.z);
    float pix = P.camera.w > 0.0 ? P.camera.w * length(c.position.xyz - P.camera.xyz) : -P.camera.w;
    float inv = 1.0 / max(P.sigma.y * pix * float(P.size.w * P.size.z), 1e-30);
    vec3 sum = vec3(0.0);
    float wsum = 0.0;
    for (int dy = -2; dy <= 2; dy++)
        for (int dx = -2; dx <= 2; dx++) {
            ivec2 q = id + ivec2(dx, dy) * step;
            if (q.x < 0 || q.y < 0 || q.x >= size.x || q.y >= size.y) continue;
            rsm_lowres_sample s = src[q.y * size.x + q.x];
            float w = rsm_atrous_h(dx) * rsm_atrous_h(dy) *
                      rsm_filter_edge(c.normal.xyz, c.position.xyz, s.normal.xyz, s.position.xyz, s.irradiance.w, P.sigma.x, inv);
            sum += w * s.irradiance.rgb;
            wsum += w;
        }
    vec3 e = sum / wsum;
    if (P.sigma.z > 0.0) {
        bool last = P.sigma.w != 0.0;
        if (step == 1 && !last) raw[i] = c.irradiance; // the first of several passes: U for the last
        if (last) {
            vec3 u = step == 1 ? c.irradiance.rgb : raw[i].rgb;
            vec4 h = rsm_history_fetch(P.prev_view_proj, ivec2(P.history.xy), c.position.xyz, c.normal.xyz, P.history.z * pix, P.history.w);
            if (h.w > 0.0) e = u + P.sigma.z / (P.sigma.z + h.w) * (e - u);
        }
    }
    dst[i] = rsm_lowres_sample(vec4(e, 1.0), c.position, c.normal);
}
