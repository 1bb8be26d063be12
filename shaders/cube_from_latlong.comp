// Lat-long -> cube map conversion (src/passes/cube_convert.h; CPU twin: cubemap_from_latlong in
// src/image/cubemap.c, which this mirrors in float). Each cube texel is the solid-angle-weighted mean of k x k
// bilinear lookups spread uniformly over it in face coordinates (a, b) = (2s - 1, 2t - 1), weighted by the
// gnomonic area element (1 + a^2 + b^2)^(-3/2), so the texel holds the mean radiance over its footprint (the box;
// CUBE_KERNEL_TENT: 2k x 2k lookups over the 2 x 2 texels around it, also weighted by the tent 1 - |offset| per axis,
// in texels from its centre, so a feature smaller than a texel moves between texels continuously). Lookups
// are bilinear on texel centres, in the direction params.to_map takes the texel's into the map's frame (identity
// unless the environment is rotated), with taps wrapping in u and reflected over the poles (the texel across a pole is
// half a turn away), as latlong_sample_d does. Face orientation: cubemap_dir_d (image/cubemap.h).
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = CUBE_CONVERT_LOCAL, local_size_y = CUBE_CONVERT_LOCAL) in;
layout(set = 0, binding = CUBE_CONVERT_BIND_SOURCE) uniform sampler2D src;
layout(set = 0, binding = CUBE_CONVERT_BIND_OUT, rgba32f) writeonly uniform image2DArray dst;
layout(push_constant) uniform push_block { cube_convert_params params; };

const float PI = 3.14159265358979323846;

vec4 tap(int x, int y)
{
    const int w = int(params.src_width), h = int(params.src_height);
    if (y < 0) y = -1 - y, x += w / 2;
    if (y >= h) y = 2 * h - 1 - y, x += w / 2;
    y = clamp(y, 0, h - 1);
    x %= w;
    if (x < 0) x += w;
    return texelFetch(src, ivec2(x, y), 0);
}

vec4 latlong_bilinear(vec3 d)
{
    float u = 0.5 + atan(d.x, -d.z) / (2.0 * PI);
    if (u >= 1.0) u -= 1.0;
    const float v = atan(length(d.xz), d.y) / PI; // not acos(y): in float it loses 3e-4 rad near the poles
    const float fx = u * float(params.src_width) - 0.5, fy = v * float(params.src_height) - 0.5;
    const float x0 = floor(fx), y0 = floor(fy), wx = fx - x0, wy = fy - y0;
    const int ix = int(x0), iy = int(y0);
    return tap(ix, iy) * ((1.0 - wx) * (1.0 - wy)) + tap(ix + 1, iy) * (wx * (1.0 - wy)) +
           tap(ix, iy + 1) * ((1.0 - wx) * wy) + tap(ix + 1, iy + 1) * (wx * wy);
}

vec3 cube_dir(int face, float sc, float tc)
{
    switch (face) {
    case 0: return vec3(1, -tc, -sc);
    case 1: return vec3(-1, -tc, sc);
    case 2: return vec3(sc, 1, tc);
    case 3: return vec3(sc, -1, -tc);
    case 4: return vec3(sc, -tc, 1);
    default: return vec3(-sc, -tc, -1);
    }
}

void main()
{
    const uint n = params.size, k = params.samples;
    const uvec3 id = gl_GlobalInvocationID;
    if (id.x >= n || id.y >= n) return;
    const int face = int(id.z);
    // Box: k samples per axis over [0, 1) texels, weight 1. Tent: 2k over [-0.5, 1.5), weight 1 - |offset from the
    // texel centre| in texels (so a sun smaller than a texel is shared between neighbours as it moves, not hopped).
    const bool tent = params.kernel == CUBE_KERNEL_TENT;
    const uint m = tent ? 2u * k : k;
    const float span = tent ? 2.0 : 1.0, lo = tent ? -0.5 : 0.0;
    vec4 acc = vec4(0);
    float wsum = 0.0;
    for (uint j = 0u; j < m; j++) {
        const float oy = lo + span * (float(j) + 0.5) / float(m);
        const float b = 2.0 * ((float(id.y) + oy) / float(n)) - 1.0, ty = tent ? 1.0 - abs(oy - 0.5) : 1.0;
        for (uint i = 0u; i < m; i++) {
            const float ox = lo + span * (float(i) + 0.5) / float(m);
            const float a = 2.0 * ((float(id.x) + ox) / float(n)) - 1.0, tx = tent ? 1.0 - abs(ox - 0.5) : 1.0;
            const float r2 = 1.0 + a * a + b * b, w = (k == 1u && !tent ? 1.0 : 1.0 / (r2 * sqrt(r2))) * tx * ty;
            const vec3 d = cube_dir(face, a, b);
            acc += w * latlong_bilinear(vec3(dot(params.to_map[0].xyz, d), dot(params.to_map[1].xyz, d), dot(params.to_map[2].xyz, d)));
            wsum += w;
        }
    }
    imageStore(dst, ivec3(id), acc / wsum);
}
