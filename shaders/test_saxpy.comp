#version 450
// A fixture of tests/test_gpu.c: exercises compute pipelines, push constants, specialization constants and
// readonly/writeonly SSBOs (y = a * x + y + offset, offset a specialization constant).
layout(local_size_x = 64) in;
layout(constant_id = 0) const float offset = 0.0;
layout(binding = 0) readonly buffer X { float x[]; };
layout(binding = 1) buffer Y { float y[]; };
layout(push_constant) uniform Push { float a; uint n; } pc;
void main()
{
    uint i = gl_GlobalInvocationID.x;
    if (i < pc.n) y[i] = pc.a * x[i] + y[i] + offset;
}
