#version 460
#extension GL_GOOGLE_include_directive : require
// PRT per-vertex shading: the bake mesh's streams, plus D and S that prt_shade.comp computed at each vertex,
// interpolated across the triangle (Gouraud); the albedo and texture are applied per pixel.
#include "prt_render.glsl"
layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;
layout(location = 0) out vec2 out_uv;
layout(location = 1) out vec4 out_color;
layout(location = 2) out vec3 out_d;
layout(location = 3) out vec3 out_s;
layout(std140, binding = BIND_FRAME) uniform Frame { gpu_frame frame; };
layout(std430, binding = PRT_BIND_SHADED) readonly buffer Shaded { vec4 shaded[]; };
void main()
{
    uint v = uint(gl_VertexIndex);
    out_uv = in_uv;
    out_color = in_color;
    out_d = shaded[v * STRIDE].rgb;
    out_s = shaded[v * STRIDE + 1u].rgb;
    gl_Position = frame.view_proj * vec4(in_pos, 1.0);
}
