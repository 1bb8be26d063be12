#version 450
#extension GL_GOOGLE_include_directive : require
// Reflective shadow map: the scene seen from RSM light `draw.shadow_view` (world-space vertex streams, like the
// G-buffer; the frustum is the light's shadow view).
#include "shared.h"
layout(location = 0) in vec3 in_pos;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;
layout(location = 0) out vec3 out_pos;
layout(location = 1) out vec3 out_normal;
layout(location = 2) out vec2 out_uv;
layout(location = 3) out vec4 out_color;
layout(std430, binding = RSM_BIND_LIGHTS) readonly buffer Lights { rsm_light lights[]; };
layout(push_constant) uniform Push { gpu_draw_push draw; };
void main()
{
    out_pos = in_pos;
    out_normal = in_normal;
    out_uv = in_uv;
    out_color = in_color;
    gl_Position = lights[draw.shadow_view].view_proj * vec4(in_pos, 1.0);
}
