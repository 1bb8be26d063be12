#version 460
#extension GL_GOOGLE_include_directive : require
// out = a + b: the rgb of b added to a, a's alpha kept (passes/compose.h). The viewer's rsm mode adds PRT's
// environment light (a light-only PRT frame) to the RSM image, as `render --method rsm` does on the CPU.
#include "shared.h"
layout(local_size_x = COMPOSE_LOCAL, local_size_y = COMPOSE_LOCAL) in;
layout(binding = COMPOSE_BIND_A) uniform sampler2D a;
layout(binding = COMPOSE_BIND_B) uniform sampler2D b;
layout(binding = COMPOSE_BIND_OUT, rgba32f) uniform writeonly image2D result;
void main()
{
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(result)))) return;
    vec4 x = texelFetch(a, p, 0);
    imageStore(result, p, vec4(x.rgb + texelFetch(b, p, 0).rgb, x.a));
}
