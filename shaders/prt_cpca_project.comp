#version 460
#extension GL_GOOGLE_include_directive : require
// CPCA relighting, step 1 of 2 (src/passes/prt_cpca_render.h, C twin prt_cpca_project in src/prt/prt_cpca.c): per
// frame, every cluster's mean and basis vectors projected onto the lighting, one invocation per (cluster c, vector
// j <= n', row r): proj[(c (1 + n') + j) R + r] = sum_k l_k * y_j[r][k] (rgb; one-channel transport multiplies
// every channel of l_k). The k ascending, as the twin.
#include "shared.h"

layout(local_size_x = PRT_SHADE_LOCAL) in;
layout(std430, binding = PRT_CPCA_BIND_LIGHT) readonly buffer Light { vec4 light[]; };
layout(std430, binding = PRT_CPCA_BIND_VECTORS) readonly buffer Vectors { float y[]; };
layout(std430, binding = PRT_CPCA_BIND_PROJ) writeonly buffer Proj { vec4 proj[]; };
layout(push_constant) uniform Push { prt_cpca_params prm; };

void main()
{
    const uint id = gl_GlobalInvocationID.x;
    if (id >= prm.clusters * (1u + prm.vectors) * prm.rows) return;
    const uint r = id % prm.rows, cj = id / prm.rows, ch = prm.channels;
    const uint base = (cj * prm.rows + r) * prm.terms * ch; // vector cj's row r: dim = rows * terms * channels
    vec3 s = vec3(0.0);
    for (uint k = 0u; k < prm.terms; k++) {
        const vec3 t = ch == 1u ? vec3(y[base + k]) : vec3(y[base + 3u * k], y[base + 3u * k + 1u], y[base + 3u * k + 2u]);
        s += light[k].rgb * t;
    }
    proj[id] = vec4(s, 0.0);
}
