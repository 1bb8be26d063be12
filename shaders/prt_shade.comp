#version 460
#extension GL_GOOGLE_include_directive : require
// PRT per-vertex shading (src/passes/prt_render.h): D = sum_k l_k T_k per vertex; glossy also c_j = sum_i M_ji l_i
// and, for per-vertex shading, S = sum_j c_j Y_j(o) towards the camera. One invocation per vertex; a dot product of
// L^2 terms (or a matrix-vector product of L^2 x L^2): the whole cost of relighting.
#include "prt_render.glsl"

layout(local_size_x = PRT_SHADE_LOCAL) in;
layout(std430, binding = PRT_BIND_TRANSPORT) readonly buffer Transport { float t[]; };
layout(std430, binding = PRT_BIND_GLOSSY) readonly buffer Glossy { float gm[]; };
layout(std430, binding = PRT_BIND_SHADED) writeonly buffer Shaded { vec4 shaded[]; };
layout(std430, binding = PRT_BIND_VERTICES) readonly buffer Vertices { float vdata[]; };

void main()
{
    uint v = gl_GlobalInvocationID.x;
    if (v >= prm.counts.x) return;
    vec3 d = vec3(0.0);
    for (uint k = 0u; k < NK; k++) {
        vec3 tk = CHANNELS == 1u ? vec3(t[v * DND + k]) : vec3(t[v * DND + 3u * k], t[v * DND + 3u * k + 1u], t[v * DND + 3u * k + 2u]);
        d += prm.light[k].rgb * tk;
    }
    shaded[v * STRIDE] = vec4(d, 0.0);
    if (GLOSSY == 0u) return;
    vec3 p = vec3(vdata[3u * v], vdata[3u * v + 1u], vdata[3u * v + 2u]);
    bool pixel = (prm.counts.w & PRT_FLAG_PIXEL) != 0u;
    if (!pixel) prt_sh_eval(normalize(prm.camera.xyz - p * prm.camera.w));
    vec3 s = vec3(0.0);
    for (uint j = 0u; j < NK; j++) {
        vec3 c = vec3(0.0);
        uint row = (v * DNK + j) * DND;
        for (uint i = 0u; i < NK; i++) {
            vec3 m = CHANNELS == 1u ? vec3(gm[row + i]) : vec3(gm[row + 3u * i], gm[row + 3u * i + 1u], gm[row + 3u * i + 2u]);
            c += m * prm.light[i].rgb;
        }
        shaded[v * STRIDE + 2u + j] = vec4(c, 0.0);
        if (!pixel) s += c * g_y[j];
    }
    shaded[v * STRIDE + 1u] = vec4(s, 0.0);
}
