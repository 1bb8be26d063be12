#version 450
#extension GL_GOOGLE_include_directive : require
// G-buffer geometry: world-space vertex streams (scene.h flattens the node hierarchy on load).
#include "shared.h"
layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;
layout(location = 4) in vec4 in_tangent;
layout(location = 5) in vec2 in_uv1;
layout(location = 0) out vec3 out_pos;
layout(location = 1) out vec3 out_normal;
layout(location = 2) out vec2 out_uv;
layout(location = 3) out vec4 out_color;
layout(location = 4) out vec4 out_tangent;
layout(location = 5) out vec2 out_uv1;
layout(std140, binding = BIND_FRAME) uniform Frame { gpu_frame frame; };
void main()
{
    out_pos = in_pos;
    out_normal = in_normal;
    out_uv = in_uv;
    out_color = in_color;
    out_tangent = in_tangent;
    out_uv1 = in_uv1;
    gl_Position = frame.view_proj * vec4(in_pos, 1.0);
}
