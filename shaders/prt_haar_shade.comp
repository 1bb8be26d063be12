#version 460
#extension GL_GOOGLE_include_directive : require
// Haar relighting per vertex (src/passes/prt_haar_render.h): D_v = scale * sum over the entries e of row v of
// value_e * light[index_e].rgb, the sparse transport row against the lighting zero outside the kept terms, in
// ascending index order, as basis_row_dot does in double. Two ways, the same terms in the same order:
//   PRT_HAAR_PRODUCT_ROWS  every entry of the row against the dense vector (n reads per vertex, n = row length)
//   PRT_HAAR_PRODUCT_KEPT  the K kept terms (index ascending, the same for every invocation), each looked up in the
//                          row by binary search from where the previous one was found (about K log2 n reads)
// A kept term the row lacks, and a row entry outside the kept terms, contribute exactly 0 in either. One
// invocation per vertex.
#include "shared.h"

layout(local_size_x = PRT_SHADE_LOCAL) in;
layout(std430, binding = PRT_HAAR_BIND_ROWS) readonly buffer Rows { uint row_start[]; };
layout(std430, binding = PRT_HAAR_BIND_INDEX) readonly buffer Index { uint index[]; };
layout(std430, binding = PRT_HAAR_BIND_VALUE) readonly buffer Value { float value[]; };
layout(std430, binding = PRT_HAAR_BIND_LIGHT) readonly buffer Light { vec4 light[]; };
layout(std430, binding = PRT_HAAR_BIND_KEPT) readonly buffer Kept { haar_term kept[]; }; // [0] is the haar_kept header
layout(std430, binding = PRT_BIND_SHADED) writeonly buffer Shaded { vec4 shaded[]; };
layout(push_constant) uniform Push { prt_haar_shade_params prm; };

vec3 entry(uint e) { return prm.channels == 1u ? vec3(value[e]) : vec3(value[3u * e], value[3u * e + 1u], value[3u * e + 2u]); }

void main()
{
    const uint v = gl_GlobalInvocationID.x;
    if (v >= prm.vertex_count) return;
    const uint e0 = row_start[v], e1 = row_start[v + 1u];
    vec3 d = vec3(0.0);
    if (prm.product == PRT_HAAR_PRODUCT_ROWS) {
        for (uint e = e0; e < e1; e++) d += entry(e) * light[index[e]].rgb;
    } else {
        const uint k = kept[0].index; // haar_kept.count, at the header's first word
        uint lo = e0;
        for (uint q = 1u; q <= k && lo < e1; q++) {
            const haar_term t = kept[q];
            uint a = lo, b = e1; // the first entry with index >= t.index, in [lo, e1]
            while (a < b) {
                const uint m = (a + b) >> 1;
                if (index[m] < t.index) a = m + 1u;
                else b = m;
            }
            lo = a;
            if (a < e1 && index[a] == t.index) d += entry(a) * light[t.index].rgb;
        }
    }
    shaded[v * prm.stride] = vec4(prm.scale * d, 0.0);
    shaded[v * prm.stride + 1u] = vec4(0.0); // S: no glossy term
}
