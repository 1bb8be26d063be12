#version 460
#extension GL_GOOGLE_include_directive : require
// Haar relighting per vertex (src/passes/prt_haar_render.h): D_v = scale * sum over the entries e of row v of
// value_e * light[index_e].rgb, the sparse transport row against the dense lighting vector (zero outside the kept
// terms), in entry order (ascending index), as basis_row_dot does in double. One invocation per vertex.
#include "shared.h"

layout(local_size_x = PRT_SHADE_LOCAL) in;
layout(std430, binding = PRT_HAAR_BIND_ROWS) readonly buffer Rows { uint row_start[]; };
layout(std430, binding = PRT_HAAR_BIND_INDEX) readonly buffer Index { uint index[]; };
layout(std430, binding = PRT_HAAR_BIND_VALUE) readonly buffer Value { float value[]; };
layout(std430, binding = PRT_HAAR_BIND_LIGHT) readonly buffer Light { vec4 light[]; };
layout(std430, binding = PRT_BIND_SHADED) writeonly buffer Shaded { vec4 shaded[]; };
layout(push_constant) uniform Push { prt_haar_shade_params prm; };

void main()
{
    const uint v = gl_GlobalInvocationID.x;
    if (v >= prm.vertex_count) return;
    const uint e1 = row_start[v + 1u];
    vec3 d = vec3(0.0);
    if (prm.channels == 1u) {
        for (uint e = row_start[v]; e < e1; e++) d += value[e] * light[index[e]].rgb;
    } else {
        for (uint e = row_start[v]; e < e1; e++)
            d += vec3(value[3u * e], value[3u * e + 1u], value[3u * e + 2u]) * light[index[e]].rgb;
    }
    shaded[v * prm.stride] = vec4(prm.scale * d, 0.0);
    shaded[v * prm.stride + 1u] = vec4(0.0); // S: no glossy term
}
