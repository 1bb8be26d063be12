// Adds the projection's partial sums in a fixed order (group 0, 1, ...: bit-identical run to run; no atomics) and,
// for lat-long maps, turns the frame-d' coefficients into world coefficients, c_l = D_l c'_l, with the band
// rotation of sh_rotation_init (see sh_project_latlong.glsl). The float path sums with Kahan compensation.
// One workgroup; invocation k < L^2 owns coefficient k.
#include "sh_project_common.glsl"

layout(local_size_x = SH_GPU_REDUCE_LOCAL) in;
layout(std430, set = 0, binding = SH_GPU_BIND_PARTIALS) readonly buffer partials_buffer { REAL part[]; };
layout(std430, set = 0, binding = SH_GPU_BIND_RESULT) writeonly buffer result_buffer { REAL result[]; };

shared REAL sums[NCOEF * 3];

void main()
{
    const int k = int(gl_LocalInvocationID.x);
    const uint n3 = uint(NCOEF) * 3u;
    if (k < NCOEF) {
        for (int ch = 0; ch < 3; ch++) {
            precise REAL s = REAL(0), comp = REAL(0); // precise: keeps the compiler from folding the compensation
            for (uint g = 0u; g < params.group_count; g++) {
                const REAL v = part[g * n3 + uint(k * 3 + ch)];
#if SH_DOUBLE
                s += v;
#else
                precise const REAL yk = v - comp, t = s + yk; // Kahan (compensated) summation
                comp = (t - s) - yk;
                s = t;
#endif
            }
            sums[k * 3 + ch] = s;
        }
    }
    barrier();
    if (k >= NCOEF) return;
    if (params.rotate == 0u) {
        for (int ch = 0; ch < 3; ch++) result[k * 3 + ch] = sums[k * 3 + ch];
        return;
    }
    int l = 0;
    while ((l + 1) * (l + 1) <= k) l++;
    const int m = k - l * (l + 1), rowlen = 2 * l + 1;
    const uint row = SH_GPU_CONST_ROT + uint(l * (4 * l * l - 1) / 3 + (m + l) * rowlen);
    RVEC3 c = RVEC3(0);
    for (int n = 0; n < rowlen; n++) c += kc[row + uint(n)] * RVEC3(sums[(l * l + n) * 3], sums[(l * l + n) * 3 + 1], sums[(l * l + n) * 3 + 2]);
    for (int ch = 0; ch < 3; ch++) result[k * 3 + ch] = c[ch];
}
