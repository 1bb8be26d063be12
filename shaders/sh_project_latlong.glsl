// Lat-long SH projection, one pass over the map (docs/sh.md "GPU projection"; CPU twin: sh_gpu_latlong_model_d in
// src/passes/sh_project.c, reference: sh_project_latlong_d).
//
// The map's rows have constant y (its polar axis is +Y), the basis's polar axis is +Z. In the frame
// d' = Q d = (-z, -x, y) (a rotation: det Q = +1), a texel centre of row j, column i is
//   d' = (sin th_j cos phi'_i, sin th_j sin phi'_i, cos th_j),  phi'_i = -phi_i = -2pi((i + 1/2)/W - 1/2),
// and the basis of sh.h separates:  Y'_{l,+-n}(d') = N_l^n(cos th_j) sin^n th_j * (cos n phi'_i | sin n phi'_i).
// So with the exact texel solid angle Omega_j (constant on a row) and the row moments
//   Mc_n(j) = sum_i f_ij cos(n phi'_i),  Ms_n(j) = sum_i f_ij sin(n phi'_i)     (2L-1 per texel instead of L^2)
// the frame-d' coefficients are c'_{l,+-n} = sum_j Omega_j N_l^n(cos th_j) sin^n th_j (Mc_n | Ms_n)(j), and the
// world coefficients c_l = D_l(Q^T) c'_l (Y_l(R w) = D_l(R) Y_l(w), sh_rotation_init), applied by the reduction.
// cos/sin(n phi'), cos th, sin th and Omega come from tables made on the CPU in double (GLSL has no double
// trigonometry); N_l^n is the recurrence of sh.h on the constants of sh_table().
//
// Layout: one invocation per block of rows_per_invocation consecutive rows, SH_GPU_LANES invocations (8 rows
// side by side in the SIMD lanes) per workgroup, one partial sum per workgroup.
#include "sh_project_common.glsl"

layout(local_size_x = SH_GPU_LANES) in;
layout(set = 0, binding = SH_GPU_BIND_SOURCE) uniform sampler2D src;
layout(std430, set = 0, binding = SH_GPU_BIND_GEOMETRY) readonly buffer geometry_buffer { REAL geo[]; };
layout(std430, set = 0, binding = SH_GPU_BIND_PARTIALS) writeonly buffer partials_buffer { REAL part[]; };

// Moments of order n >= 2. Double: cos and sin of n phi' by the Chebyshev recurrence from orders n-1, n-2
// (c_n = 2 cos phi' c_{n-1} - c_{n-2}, likewise s_n; rounding grows like n^2 ulp, 1e-14 at n = 9), because table
// reads are what costs most on lavapipe. Float: read from the table (the recurrence's n^2 ulp would be 5e-6).
// Written out with literal indices so the sums stay in registers.
#if SH_DOUBLE
#define SH_MOMENT(n)                                                                                  \
    if (ORDER > n) {                                                                                  \
        const REAL cn = c2 * cp - cq, sn = c2 * sp - sq;                                              \
        cq = cp, cp = cn, sq = sp, sp = sn;                                                           \
        mc[n] += f * cn;                                                                              \
        ms[n] += f * sn;                                                                              \
    }
#else
#define SH_MOMENT(n)                                                                                  \
    if (ORDER > n) {                                                                                  \
        sh_kahan(mc[n], ec[n], f * geo[col + 2u * (n - 1u)]);                                         \
        sh_kahan(ms[n], es[n], f * geo[col + 2u * (n - 1u) + 1u]);                                    \
    }
// Kahan (compensated) summation: the float row sums see a sun of 1e5 among texels of 1 (their rounding would
// otherwise reach 1e-5 of the largest coefficient); precise keeps the compiler from folding the compensation.
void sh_kahan(inout vec3 sum, inout vec3 comp, vec3 v)
{
    precise vec3 y = v - comp;
    precise vec3 t = sum + y;
    comp = (t - sum) - y;
    sum = t;
}
#endif

// Double: cos, sin of phi'_i are rotated from column to column by the step angle and re-read from the table every
// 64 columns (the rotation's rounding grows to about 64 ulp in between).
#define SH_SYNC_MASK 63u

void main()
{
    const uint W = params.width, H = params.height, lane = gl_LocalInvocationID.x;
    const uint row0 = gl_GlobalInvocationID.x * params.rows_per_invocation;
    const uint row1 = min(row0 + params.rows_per_invocation, H);
    const uint base = lane * uint(NCOEF) * 3u; // this invocation's sums: sh_red[base + 3 k + channel]
    [[dont_unroll]] for (uint q = 0u; q < uint(NCOEF) * 3u; q++) sh_red[base + q] = REAL(0);

    const REAL cd = geo[0], sd = geo[1]; // cos, sin of the column step of phi', -2pi/W
    for (uint j = row0; j < row1; j++) {
        RVEC3 mc[10], ms[10];
        for (int n = 0; n < 10; n++) mc[n] = ms[n] = RVEC3(0);
#if !SH_DOUBLE
        vec3 ec[10], es[10];
        for (int n = 0; n < 10; n++) ec[n] = es[n] = vec3(0);
#endif
        REAL c1 = REAL(1), s1 = REAL(0); // cos phi'_i, sin phi'_i
        for (uint i = 0u; i < W; i++) {
            const RVEC3 f = RVEC3(texelFetch(src, ivec2(i, j), 0).rgb);
            const uint col = SH_GPU_GEO_COLUMNS + SH_GPU_COLUMN_STRIDE * i;
#if SH_DOUBLE
            mc[0] += f;
#else
            sh_kahan(mc[0], ec[0], f);
#endif
            if (ORDER > 1) {
#if SH_DOUBLE
                if ((i & SH_SYNC_MASK) == 0u) c1 = geo[col], s1 = geo[col + 1u];
                REAL cq = REAL(1), sq = REAL(0), cp = c1, sp = s1;
                const REAL c2 = cp + cp;
                mc[1] += f * cp;
                ms[1] += f * sp;
                SH_MOMENT(2) SH_MOMENT(3) SH_MOMENT(4) SH_MOMENT(5) SH_MOMENT(6) SH_MOMENT(7) SH_MOMENT(8) SH_MOMENT(9)
                const REAL cn = c1 * cd - s1 * sd; // next column: phi' decreases by 2pi/W
                s1 = s1 * cd + c1 * sd;
                c1 = cn;
#else
                SH_MOMENT(1) SH_MOMENT(2) SH_MOMENT(3) SH_MOMENT(4) SH_MOMENT(5) SH_MOMENT(6) SH_MOMENT(7) SH_MOMENT(8)
                SH_MOMENT(9)
#endif
            }
        }
        // The row's contribution, order by order: N_l^n(cos th) by the recurrence of sh.h, l = n .. L-1. Not
        // unrolled (the moments are copied to an indexable array first, so the column loop keeps them in registers).
        RVEC3 mv[20];
        for (int n = 0; n < 10; n++) mv[2 * n] = mc[n], mv[2 * n + 1] = ms[n];
        const uint r = params.row_offset + 4u * j;
        const REAL ct = geo[r], st = geo[r + 1u];
        REAL sn = geo[r + 2u]; // Omega sin^n th
        [[dont_unroll]] for (int n = 0; n < ORDER; n++) {
            if (n > 0) sn *= st;
            const RVEC3 wc = sn * mv[2 * n], ws = sn * mv[2 * n + 1];
            REAL p2 = REAL(0), p1 = sh_nmm(n); // N_{l-2}^n, N_{l-1}^n
            [[dont_unroll]] for (int l = n; l < ORDER; l++) {
                if (l > n) {
                    const REAL p = sh_a(l, n) * (ct * p1 - sh_b(l, n) * p2);
                    p2 = p1;
                    p1 = p;
                }
                sh_acc_add(base, l * (l + 1) + n, p1 * wc);
                if (n > 0) sh_acc_add(base, l * (l + 1) - n, p1 * ws);
            }
        }
    }

    barrier();
    const uint n3 = uint(NCOEF) * 3u;
    [[dont_unroll]] for (uint q = lane; q < n3; q += SH_GPU_LANES) {
        REAL s = REAL(0);
        for (uint t = 0u; t < SH_GPU_LANES; t++) s += sh_red[t * n3 + q];
        part[gl_WorkGroupID.x * n3 + q] = s;
    }
}
