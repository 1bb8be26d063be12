#version 450
// One triangle that covers the screen: vertices (-1,-1), (3,-1), (-1,3) in clip space.
// uv = (0,0) at the top-left pixel corner, as image rows go (Vulkan clip y points down).
layout(location = 0) out vec2 out_uv;
void main()
{
    vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    out_uv = uv;
    gl_Position = vec4(uv * 2.0 - 1.0, 0.0, 1.0);
}
