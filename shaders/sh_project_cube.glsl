// Cube-map SH projection, one pass over the six faces (docs/sh.md "GPU projection"; CPU reference:
// sh_project_image_d with cubemap_texel_dir_d and cubemap_texel_solid_angle_sr). Per texel: the centre direction
// exactly as cubemap_dir_d computes it, the exact solid angle of the atan2 corner formula (a table made on the CPU
// in double: one quadrant of a face, the others by symmetry), and the basis of sh_eval_d (the recurrence of sh.h on
// the constants of sh_table()), accumulated as Y_k * (rgb * Omega).
// Layout: workgroup (x, y = face) holds SH_GPU_LANES rows of one face, one row per invocation, which passes over its
// row once per order m; one partial sum per workgroup, at index face * groups_per_face + x.
#include "sh_project_common.glsl"

layout(local_size_x = SH_GPU_LANES) in;
layout(set = 0, binding = SH_GPU_BIND_SOURCE) uniform sampler2DArray src;
layout(std430, set = 0, binding = SH_GPU_BIND_GEOMETRY) readonly buffer geometry_buffer { REAL omega_q[]; };
layout(std430, set = 0, binding = SH_GPU_BIND_PARTIALS) writeonly buffer partials_buffer { REAL part[]; };

// Centre direction (cubemap_dir_d) and rgb * Omega of texel x of the invocation's row.
#define SH_CUBE_TEXEL                                                                                 \
    const REAL sc = REAL(2) * ((REAL(x) + REAL(0.5)) / REAL(N)) - REAL(1);                            \
    RVEC3 d = f0 + sc * f1;                                                                           \
    d /= sqrt(d.x * d.x + d.y * d.y + d.z * d.z);                                                     \
    const RVEC3 w = RVEC3(texelFetch(src, ivec3(x, y, face), 0).rgb) * omega_q[qrow + min(x, N - 1u - x)];

// (C_e, S_e) = (x + i y)^e by binary powering on the bits of e (0 <= e < 16; uniform: the same in every lane).
void sh_zpow(REAL x, REAL y, int e, out REAL c, out REAL s)
{
    c = REAL(1), s = REAL(0);
    REAL bc = x, bs = y;
    for (int bit = 0; bit < 4; bit++) {
        if (((e >> bit) & 1) != 0) {
            const REAL cn = c * bc - s * bs;
            s = c * bs + s * bc;
            c = cn;
        }
        const REAL bn = bc * bc - bs * bs;
        bs = REAL(2) * bc * bs;
        bc = bn;
    }
}

// Slot r (a literal) of a pass: step r of the recurrence of sh.h, accumulated into registers. A pass runs two
// orders, m_a = p and m_b = L-1-p: slots 0 .. na-1 are l = m_a .. L-1 of m_a, slots na .. na+nb-1 are l = m_b .. L-1
// of m_b, so every pass has L+1 slots and the L^2/2 steps of a texel take ceil(L/2) passes (no idle slots for
// even L). The guards depend only on the pass (uniform); slots beyond ORDER do not exist after specialisation.
#define SH_CUBE_SLOT(r)                                                                               \
    if (ORDER >= r && r < nsteps) {                                                                   \
        if (r == na) {                                                                                \
            p1 = nmm_b;                                                                               \
            p2 = REAL(0);                                                                             \
        } else if (r > 0) {                                                                           \
            const REAL p = ka[r] * (d.z * p1 - kb[r] * p2);                                           \
            p2 = p1;                                                                                  \
            p1 = p;                                                                                   \
        }                                                                                             \
        ac[r] += (p1 * (r < na ? ca : cb)) * w;                                                       \
        as[r] += (p1 * (r < na ? sa : sb)) * w;                                                       \
    }

void main()
{
    const uint N = params.width, lane = gl_LocalInvocationID.x, y = gl_GlobalInvocationID.x;
    const int face = int(gl_WorkGroupID.y);
    const uint base = lane * uint(NCOEF) * 3u; // this invocation's sums: sh_red[base + 3 k + channel]
    [[dont_unroll]] for (uint q = 0u; q < uint(NCOEF) * 3u; q++) sh_red[base + q] = REAL(0);

    if (y < N) {
        const REAL tc = REAL(2) * ((REAL(y) + REAL(0.5)) / REAL(N)) - REAL(1);
        // cubemap_dir_d as d = f0 + sc f1: the components are +-1, +-sc, +-tc exactly as the CPU writes them.
        RVEC3 f0, f1;
        switch (face) {
        case 0: f0 = RVEC3(1, -tc, 0), f1 = RVEC3(0, 0, -1); break;
        case 1: f0 = RVEC3(-1, -tc, 0), f1 = RVEC3(0, 0, 1); break;
        case 2: f0 = RVEC3(0, 1, tc), f1 = RVEC3(1, 0, 0); break;
        case 3: f0 = RVEC3(0, -1, -tc), f1 = RVEC3(1, 0, 0); break;
        case 4: f0 = RVEC3(0, -tc, 1), f1 = RVEC3(1, 0, 0); break;
        default: f0 = RVEC3(0, -tc, -1), f1 = RVEC3(-1, 0, 0); break;
        }
        const uint qrow = min(y, N - 1u - y) * params.quadrant;
        // One pass over the row per pair of orders: the RGB sums of the pass's L+1 slots (Y_lm and Y_l,-m) stay in
        // registers (all L^2 at once would not fit, and one copy of the loop per order makes lavapipe's JIT take
        // seconds).
        [[dont_unroll]] for (int pass = 0; pass < (ORDER + 1) / 2; pass++) {
            const int ma = pass, mb = ORDER - 1 - pass, na = ORDER - ma, nb = mb > ma ? ORDER - mb : 0;
            const int nsteps = na + nb;
            REAL ka[11], kb[11];
            RVEC3 ac[11], as[11];
            for (int r = 0; r < 11; r++) { // the constants in registers: buffer loads per texel are slow
                const bool in_a = r < na;
                const int m = in_a ? ma : mb, l = in_a ? ma + r : mb + r - na;
                const bool step = r < nsteps && r != 0 && r != na;
                ka[r] = step ? sh_a(l, m) : REAL(0);
                kb[r] = step ? sh_b(l, m) : REAL(0);
                ac[r] = as[r] = RVEC3(0);
            }
            const REAL nmm_a = sh_nmm(ma), nmm_b = sh_nmm(nb > 0 ? mb : ma);
            [[dont_unroll]] for (uint x = 0u; x < N; x++) {
                const REAL sc = REAL(2) * ((REAL(x) + REAL(0.5)) / REAL(N)) - REAL(1);
                RVEC3 d = f0 + sc * f1;
                d *= REAL(1) / sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
                const RVEC3 w = RVEC3(texelFetch(src, ivec3(x, y, face), 0).rgb) * omega_q[qrow + min(x, N - 1u - x)];
                REAL ca, sa, cb, sb;
                sh_zpow(d.x, d.y, ma, ca, sa);
                sh_zpow(d.x, d.y, nb > 0 ? mb : 0, cb, sb);
                REAL p2 = REAL(0), p1 = nmm_a;
                SH_CUBE_SLOT(0) SH_CUBE_SLOT(1) SH_CUBE_SLOT(2) SH_CUBE_SLOT(3) SH_CUBE_SLOT(4) SH_CUBE_SLOT(5)
                SH_CUBE_SLOT(6) SH_CUBE_SLOT(7) SH_CUBE_SLOT(8) SH_CUBE_SLOT(9) SH_CUBE_SLOT(10)
            }
            for (int r = 0; r < nsteps; r++) {
                const bool in_a = r < na;
                const int m = in_a ? ma : mb, l = in_a ? ma + r : mb + r - na;
                sh_acc_add(base, l * (l + 1) + m, ac[r]);
                if (m > 0) sh_acc_add(base, l * (l + 1) - m, as[r]);
            }
        }
    }

    barrier();
    const uint n3 = uint(NCOEF) * 3u, group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    [[dont_unroll]] for (uint q = lane; q < n3; q += SH_GPU_LANES) {
        REAL s = REAL(0);
        for (uint t = 0u; t < SH_GPU_LANES; t++) s += sh_red[t * n3 + q];
        part[group * n3 + q] = s;
    }
}
