#version 460
#extension GL_GOOGLE_include_directive : require
// PRT per-pixel shading: a non-indexed draw of 3 corners per triangle that pulls its vertices through the index
// buffer, so each corner knows which of the triangle's three it is: the barycentrics arrive interpolated
// (perspective-correct) in the fragment shader, which interpolates the transport of the three vertices itself.
#include "prt_render.glsl"
layout(location = 0) out vec2 out_uv;
layout(location = 1) out vec4 out_color;
layout(location = 2) out vec3 out_bary;
layout(location = 3) out vec3 out_pos;
layout(location = 4) flat out uint out_tri;
layout(std140, binding = BIND_FRAME) uniform Frame { gpu_frame frame; };
layout(std430, binding = PRT_BIND_INDICES) readonly buffer Indices { uint tri_indices[]; };
layout(std430, binding = PRT_BIND_VERTICES) readonly buffer Vertices { float vdata[]; };
void main()
{
    uint k = uint(gl_VertexIndex), v = tri_indices[k], corner = k % 3u;
    vec3 p = vec3(vdata[3u * v], vdata[3u * v + 1u], vdata[3u * v + 2u]);
    uint uo = prm.counts.y + 2u * v, co = prm.counts.z + 4u * v;
    out_uv = vec2(vdata[uo], vdata[uo + 1u]);
    out_color = vec4(vdata[co], vdata[co + 1u], vdata[co + 2u], vdata[co + 3u]);
    out_bary = vec3(corner == 0u ? 1.0 : 0.0, corner == 1u ? 1.0 : 0.0, corner == 2u ? 1.0 : 0.0);
    out_pos = p;
    out_tri = k / 3u;
    gl_Position = frame.view_proj * vec4(p, 1.0);
}
