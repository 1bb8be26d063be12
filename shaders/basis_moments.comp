// Lobe moments of a cube map for the SG and PC bases (src/passes/basis_light.h; C twin basis_moments of
// src/basis: sg.c's sg_rhs and pc.c's pc_moments, in double): m_i = sum_t Omega_t L_t B_i(w_t) with
// B_i(w) = exp(lambda (mu_i . w - 1)) (SG) or the indicator of coarse texel i (PC: fine texel (x, y) of face f
// lies in coarse texel (f n + y / s) n + x / s, s = R / n). Texel directions and solid angles come from the table
// the CPU fills in double (basis_texel_dir, basis_texel_sr), rounded to float once. Layout: shared.h
// "section: basis_light"; SG: each workgroup stages BASIS_MOM_LOCAL texels at a time in shared memory, every lane
// (one lobe) adds them all; PC: each invocation adds its coarse texel's block (one partial per lobe). No atomics:
// the partials are the same run to run.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = BASIS_MOM_LOCAL) in;
layout(set = 0, binding = BASIS_MOM_BIND_CUBE) uniform sampler2DArray cube;
layout(std430, set = 0, binding = BASIS_MOM_BIND_TEXELS) readonly buffer texel_buffer { vec4 texels[]; };
layout(std430, set = 0, binding = BASIS_MOM_BIND_LOBES) readonly buffer lobe_buffer { vec4 lobes[]; };
layout(std430, set = 0, binding = BASIS_MOM_BIND_PARTIALS) writeonly buffer partial_buffer { vec4 partials[]; };
layout(push_constant) uniform push_block { basis_moments_params params; };

shared vec3 s_dir[BASIS_MOM_LOCAL];   // direction
shared vec3 s_val[BASIS_MOM_LOCAL];   // rgb * Omega

// PC: the lobe's own s x s block of fine texels, in row order (one partial per lobe: chunk 0).
vec3 pc_moment(uint lobe)
{
    const uint R = params.size, n = params.pc_n, s = R / n, nn = n * n;
    const uint f = lobe / nn, X = lobe % nn % n, Y = lobe % nn / n;
    vec3 acc = vec3(0.0);
    for (uint y = Y * s; y < Y * s + s; y++)
        for (uint x = X * s; x < X * s + s; x++)
            acc += texelFetch(cube, ivec3(x, y, f), 0).rgb * texels[(f * R + y) * R + x].w;
    return acc;
}

void main()
{
    const uint lane = gl_LocalInvocationID.x, lobe = gl_GlobalInvocationID.x, chunk = gl_WorkGroupID.y;
    if (params.kind == BASIS_MOM_PC) {
        if (lobe < params.lobes) partials[lobe] = vec4(pc_moment(lobe), 0.0);
        return;
    }
    const uint R = params.size, total = 6u * R * R;
    const uint t0 = chunk * BASIS_MOM_CHUNK, t1 = min(t0 + BASIS_MOM_CHUNK, total);
    const vec4 lb = lobe < params.lobes ? lobes[lobe] : vec4(0.0);
    vec3 acc = vec3(0.0);
    for (uint base = t0; base < t1; base += BASIS_MOM_LOCAL) {
        const uint t = base + lane;
        if (t < t1) {
            const vec4 e = texels[t];
            s_dir[lane] = e.xyz;
            s_val[lane] = texelFetch(cube, ivec3(t % R, t % (R * R) / R, t / (R * R)), 0).rgb * e.w;
        }
        barrier();
        const uint count = min(BASIS_MOM_LOCAL, t1 - base);
        for (uint j = 0; j < count; j++) acc += exp(lb.w * (dot(lb.xyz, s_dir[j]) - 1.0)) * s_val[j];
        barrier();
    }
    if (lobe < params.lobes) partials[chunk * params.lobes + lobe] = vec4(acc, 0.0);
}
