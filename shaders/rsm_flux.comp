#version 450
#extension GL_GOOGLE_include_directive : require
// Flux importance sampling of the RSM texels (docs/rsm.md, "Importance sampling"), once per frame before the gather:
// ROWS (one invocation per texel row of every layer) writes each row's inclusive prefix sum of the texels' flux
// luminance, MARGINAL (one invocation) the inclusive prefix over the rows of all layers, DRAW (one invocation per
// sample) inverts the two for RSM_FLUX_SETS (1) stratified set of N_f samples. shared.h, section rsm, gives the layout;
// src/passes/rsm_flux_cpu.c is the C twin, operation for operation.
#include "common.glsl"
#include "rsm_common.glsl"
layout(constant_id = 0) const uint MODE = RSM_FLUX_MODE_ROWS;
layout(local_size_x = RSM_FLUX_LOCAL) in;
layout(push_constant) uniform Push { rsm_flux_push P; };
layout(std430, binding = RSM_FLUX_BIND_LIGHTS) readonly buffer Lights { rsm_light lights[]; };
layout(binding = RSM_FLUX_BIND_NORMAL_FLUX) uniform usampler2DArray rsm_normal_flux;
layout(std430, binding = RSM_FLUX_BIND_CDF) buffer Cdf { float cdf[]; };
layout(std430, binding = RSM_FLUX_BIND_SAMPLES) writeonly buffer Samples { uvec4 head; uvec4 fs[]; };

void rows(uint r)
{
    uint S = P.size.x;
    if (r >= S * P.size.y) return;
    uint l = r / S, j = r % S;
    vec3 color = lights[l].color.rgb;
    float acc = 0.0;
    for (uint i = 0u; i < S; i++) {
        acc += rsm_texel_lum(texelFetch(rsm_normal_flux, ivec3(int(i), int(j), int(l)), 0), color);
        cdf[r * S + i] = acc;
    }
}

void marginal()
{
    uint S = P.size.x, R = S * P.size.y, base = S * R;
    float acc = 0.0;
    for (uint r = 0u; r < R; r++) {
        acc += cdf[r * S + S - 1u];
        cdf[base + r] = acc;
    }
}

// The first index in [first, first + n) whose (non-decreasing) prefix exceeds t; the last one if none does.
uint search(uint first, uint n, float t)
{
    uint lo = 0u, hi = n - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) >> 1u;
        if (cdf[first + mid] > t) hi = mid;
        else lo = mid + 1u;
    }
    return lo;
}

void draw(uint m)
{
    uint S = P.size.x, R = S * P.size.y, base = S * R, Nf = P.size.z;
    if (m >= RSM_FLUX_SETS * Nf) return;
    float total = cdf[base + R - 1u];
    if (m == 0u) head = uvec4(floatBitsToUint(total), 0u, 0u, 0u);
    uint b = m / Nf, k = m % Nf;
    // Set b (RSM_FLUX_SETS = 1: b = 0), stratum k: uniform in [k, k + 1) / N_f for a uniform offset.
    float u = (float(k) + fract(float(b) * (1.0 / 16.0) + P.offset.x)) / float(Nf);
    float t = u * total;
    uint r = search(base, R, t);
    float t2 = t - (r > 0u ? cdf[base + r - 1u] : 0.0);
    uint i = search(r * S, S, t2);
    float c0 = i > 0u ? cdf[r * S + i - 1u] : 0.0, c1 = cdf[r * S + i];
    // Where inside the texel: across the row the remainder of the inversion (uniform given the texel), along the
    // column a second stratified coordinate; both only matter for the pattern's density at the point.
    float fx = c1 > c0 ? clamp((t2 - c0) / (c1 - c0), 0.0, 0.99999994) : 0.5;
    float fy = fract(rsm_radical_inverse(k) + float(b) * (1.0 / 16.0) + P.offset.y);
    fs[m] = uvec4(i | ((r % S) << 16u), r / S, floatBitsToUint(fx), floatBitsToUint(fy));
}

void main()
{
    uint id = gl_GlobalInvocationID.x;
    if (MODE == RSM_FLUX_MODE_ROWS) rows(id);
    else if (MODE == RSM_FLUX_MODE_MARGINAL) {
        if (id == 0u) marginal();
    } else draw(id);
}
