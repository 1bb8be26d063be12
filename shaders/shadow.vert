#version 450
#extension GL_GOOGLE_include_directive : require
// Depth-only rendering of one shadow-map layer.
#include "shared.h"
layout(location = 0) in vec3 in_pos;
layout(std430, binding = BIND_SHADOW_VIEWS) readonly buffer Views { gpu_shadow_view views[]; };
layout(push_constant) uniform Push { gpu_draw_push draw; };
void main() { gl_Position = views[draw.shadow_view].view_proj * vec4(in_pos, 1.0); }
