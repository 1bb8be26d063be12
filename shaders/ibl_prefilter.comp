// The prefiltered environment of the split-sum approximation (src/passes/ibl.h, docs/raster.md; C twin:
// ibl_prefilter_d in src/image/ibl.c, which this mirrors in float). One invocation per texel of one lat-long layer:
// with n = v = r = the texel's direction, the mean of the environment over `samples` GGX half vectors h (the
// Hammersley set, density D(h) (n.h)), l = 2 (n.h) h - n, each weighted by n.l (Karis 2013). Lookups are bilinear on
// texel centres with taps wrapping in u and reflected over the poles, as latlong_sample_d (cube_from_latlong.comp's
// filter), so the twin reads exactly the same texels.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = IBL_LOCAL, local_size_y = IBL_LOCAL) in;
layout(set = 0, binding = IBL_BIND_SOURCE) uniform sampler2D src;
layout(set = 0, binding = IBL_BIND_OUT, rgba32f) writeonly uniform image2DArray dst;
layout(push_constant) uniform push_block { ibl_prefilter_params params; };

const float PI = 3.14159265358979323846;

vec4 tap(int x, int y, int w, int h)
{
    if (y < 0) y = -1 - y, x += w / 2;
    if (y >= h) y = 2 * h - 1 - y, x += w / 2;
    y = clamp(y, 0, h - 1);
    x %= w;
    if (x < 0) x += w;
    return texelFetch(src, ivec2(x, y), 0);
}

vec4 latlong_bilinear(vec3 d)
{
    ivec2 size = textureSize(src, 0);
    float u = 0.5 + atan(d.x, -d.z) / (2.0 * PI);
    if (u >= 1.0) u -= 1.0;
    float v = atan(length(d.xz), d.y) / PI; // not acos(y): in float it loses 3e-4 rad near the poles
    float fx = u * float(size.x) - 0.5, fy = v * float(size.y) - 0.5;
    float x0 = floor(fx), y0 = floor(fy), wx = fx - x0, wy = fy - y0;
    int ix = int(x0), iy = int(y0);
    return tap(ix, iy, size.x, size.y) * ((1.0 - wx) * (1.0 - wy)) + tap(ix + 1, iy, size.x, size.y) * (wx * (1.0 - wy)) +
           tap(ix, iy + 1, size.x, size.y) * ((1.0 - wx) * wy) + tap(ix + 1, iy + 1, size.x, size.y) * (wx * wy);
}

void main()
{
    uvec2 id = gl_GlobalInvocationID.xy;
    if (id.x >= params.width || id.y >= params.height) return;
    float phi = 2.0 * PI * ((float(id.x) + 0.5) / float(params.width) - 0.5), theta = PI * (float(id.y) + 0.5) / float(params.height);
    vec3 n = vec3(sin(theta) * sin(phi), cos(theta), -sin(theta) * cos(phi));
    // The frame of ibl_prefilter_d (Duff et al. 2017).
    float sg = n.z >= 0.0 ? 1.0 : -1.0, a = -1.0 / (sg + n.z), b = n.x * n.y * a;
    vec3 t = vec3(1.0 + sg * n.x * n.x * a, sg * b, -sg * n.x), bt = vec3(b, sg + n.y * n.y * a, -n.y);
    float alpha = max(params.roughness * params.roughness, 1e-3), a2 = alpha * alpha;
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    for (uint k = 0u; k < params.samples; k++) {
        float u1 = (float(k) + 0.5) / float(params.samples), u2 = float(bitfieldReverse(k)) * 2.3283064365386963e-10;
        float c2 = (1.0 - u1) / (1.0 + (a2 - 1.0) * u1), c = sqrt(c2), s = sqrt(max(0.0, 1.0 - c2)), ph = 2.0 * PI * u2;
        vec3 h = s * cos(ph) * t + s * sin(ph) * bt + c * n;
        float nl = 2.0 * c * c - 1.0;
        if (nl <= 0.0) continue;
        acc += nl * latlong_bilinear(2.0 * c * h - n);
        wsum += nl;
    }
    imageStore(dst, ivec3(id, params.layer), wsum > 0.0 ? acc / wsum : vec4(0.0));
}
