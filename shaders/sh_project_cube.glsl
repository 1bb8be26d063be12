// Cube-map SH projection, one pass over the six faces (docs/sh.md "GPU projection"; CPU reference:
// sh_project_image_d with cubemap_texel_dir_d and cubemap_texel_solid_angle_sr). Per texel: the centre direction
// exactly as cubemap_dir_d computes it, the exact solid angle of the atan2 corner formula (a table made on the CPU
// in double: one quadrant of a face, the others by symmetry), and the basis of sh_eval_d (the recurrence of sh.h on
// the constants of sh_table()).
// Octets: the 8 texels whose directions are s * d for the 8 sign patterns s in {+-1}^3 (a texel of the quadrant
// x, y < (N+1)/2 of the positive face of an axis, its mirrors x -> N-1-x and y -> N-1-y, and the same 4 on the
// opposite face) share one solid angle, and Y_lm(s * d) = +-Y_lm(d): Y_lm is even or odd in each of x, y, z
// (parity bits below). So the basis is evaluated once per octet, on d, against the octet's 8 signed sums
// P_b = sum_u (-1)^popcount(u & b) f_u (a 3-stage Hadamard transform over the sign pattern u), 1/8 of the
// recurrence steps of a texel-by-texel projection, the same sum in another order.
// Layout: workgroup (x, y = axis 0 X, 1 Y, 2 Z) holds SH_GPU_LANES quadrant rows, one per invocation, which passes
// over its row once per pair of orders; one partial sum per workgroup, at index axis * groups_x + x.
#include "sh_project_common.glsl"

layout(local_size_x = SH_GPU_LANES) in;
layout(set = 0, binding = SH_GPU_BIND_SOURCE) uniform sampler2DArray src;
layout(std430, set = 0, binding = SH_GPU_BIND_GEOMETRY) readonly buffer geometry_buffer { REAL omega_q[]; };
layout(std430, set = 0, binding = SH_GPU_BIND_PARTIALS) writeonly buffer partials_buffer { REAL part[]; };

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
// of m_b, so every pass has L+1 slots and the L^2/2 steps of an octet take ceil(L/2) passes (no idle slots for
// even L). The guards depend only on the pass (uniform); slots beyond ORDER do not exist after specialisation.
// N_l^m(z) has the parity of l - m in z: slot r of m_a takes the octet sums of z-parity r & 1, of m_b (r - na) & 1.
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
        const bool odd = r < na ? (r & 1) != 0 : ((r - na) & 1) != 0;                                 \
        ac[r] += (p1 * (r < na ? ca : cb)) * (r < na ? (odd ? wca1 : wca0) : (odd ? wcb1 : wcb0));    \
        as[r] += (p1 * (r < na ? sa : sb)) * (r < na ? (odd ? wsa1 : wsa0) : (odd ? wsb1 : wsb0));    \
    }

// Texel of sign pattern u (a literal) of the octet of quadrant texel (x, y): face 2 axis + fi, x and y mirrored
// by mx and my (kf, kx, ky: see main).
#define SH_CUBE_FETCH(u)                                                                              \
    {                                                                                                 \
        const bool fi = (bitCount(uint(u) & kf) & 1) != 0, mx = (bitCount(uint(u) & kx) & 1) != 0;          \
        const bool my = (bitCount(uint(u) & ky) & 1) != 0;                                               \
        t[u] = RVEC3(texelFetch(src, ivec3(mx ? xq : x, my ? yq : y, 2 * axis + (fi ? 1 : 0)), 0).rgb); \
    }
#define SH_CUBE_BFLY(e, o)                                                                            \
    {                                                                                                 \
        const RVEC3 te = t[e], to = t[o];                                                             \
        t[e] = te + to, t[o] = te - to;                                                               \
    }

void main()
{
    const uint N = params.width, Q = params.quadrant, lane = gl_LocalInvocationID.x, y = gl_GlobalInvocationID.x;
    const int axis = int(gl_WorkGroupID.y);
    const uint base = lane * uint(NCOEF) * 3u; // this invocation's sums: sh_red[base + 3 k + channel]
    [[dont_unroll]] for (uint q = 0u; q < uint(NCOEF) * 3u; q++) sh_red[base + q] = REAL(0);

    if (y < Q) {
        const REAL tc = REAL(2) * ((REAL(y) + REAL(0.5)) / REAL(N)) - REAL(1);
        // The positive face of the axis (cube_face 0, 2, 4), cubemap_dir_d as d = f0 + sc f1: the components are
        // +-1, +-sc, +-tc exactly as the CPU writes them. The opposite face (same x, y), the mirror in x and the
        // mirror in y each negate components of d: sign patterns gf, gx, gy (bit 0 x, 1 y, 2 z), which are a basis
        // of the 8 patterns u, so each u has one texel: u = fi gf ^ mx gx ^ my gy (XOR). kf, kx, ky invert that:
        // fi = popcount(u & kf) & 1, and so on (X: gf 5, gx 4, gy 2; Y: 6, 1, 4; Z: 5, 1, 2).
        RVEC3 f0, f1;
        uint kf, kx, ky;
        switch (axis) {
        case 0: f0 = RVEC3(1, -tc, 0), f1 = RVEC3(0, 0, -1), kf = 1u, kx = 5u, ky = 2u; break;
        case 1: f0 = RVEC3(0, 1, tc), f1 = RVEC3(1, 0, 0), kf = 2u, kx = 1u, ky = 6u; break;
        default: f0 = RVEC3(0, -tc, 1), f1 = RVEC3(1, 0, 0), kf = 4u, kx = 5u, ky = 2u; break;
        }
        // A middle row or column (odd N) is its own mirror: it is fetched twice and weighs half, which leaves its
        // odd sums exactly 0.
        const uint yq = N - 1u - y, qrow = y * Q;
        const REAL half_y = y == yq ? REAL(0.5) : REAL(1);
        // One pass over the row per pair of orders: the RGB sums of the pass's L+1 slots (Y_lm and Y_l,-m) stay in
        // registers (all L^2 at once would not fit, and one copy of the loop per order makes lavapipe's JIT take
        // seconds).
        [[dont_unroll]] for (int pass = 0; pass < (ORDER + 1) / 2; pass++) {
            const int ma = pass, mb = ORDER - 1 - pass, na = ORDER - ma, nb = mb > ma ? ORDER - mb : 0;
            const int nsteps = na + nb;
            const bool oa = (ma & 1) != 0, ob = (mb & 1) != 0;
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
            [[dont_unroll]] for (uint x = 0u; x < Q; x++) {
                const uint xq = N - 1u - x;
                const REAL sc = REAL(2) * ((REAL(x) + REAL(0.5)) / REAL(N)) - REAL(1);
                RVEC3 d = f0 + sc * f1;
                d *= REAL(1) / sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
                RVEC3 t[8];
                SH_CUBE_FETCH(0) SH_CUBE_FETCH(1) SH_CUBE_FETCH(2) SH_CUBE_FETCH(3)
                SH_CUBE_FETCH(4) SH_CUBE_FETCH(5) SH_CUBE_FETCH(6) SH_CUBE_FETCH(7)
                // P_b = sum_u (-1)^popcount(u & b) t_u, in place: the butterflies of bits 0, 1, 2 of u.
                SH_CUBE_BFLY(0, 1) SH_CUBE_BFLY(2, 3) SH_CUBE_BFLY(4, 5) SH_CUBE_BFLY(6, 7)
                SH_CUBE_BFLY(0, 2) SH_CUBE_BFLY(1, 3) SH_CUBE_BFLY(4, 6) SH_CUBE_BFLY(5, 7)
                SH_CUBE_BFLY(0, 4) SH_CUBE_BFLY(1, 5) SH_CUBE_BFLY(2, 6) SH_CUBE_BFLY(3, 7)
                const REAL om = omega_q[qrow + x] * (x == xq ? half_y * REAL(0.5) : half_y);
                // C_m is even in y and has the parity of m in x; S_m is odd in y and has the parity of m + 1 in x.
                const RVEC3 wca0 = om * (oa ? t[1] : t[0]), wca1 = om * (oa ? t[5] : t[4]);
                const RVEC3 wsa0 = om * (oa ? t[2] : t[3]), wsa1 = om * (oa ? t[6] : t[7]);
                const RVEC3 wcb0 = om * (ob ? t[1] : t[0]), wcb1 = om * (ob ? t[5] : t[4]);
                const RVEC3 wsb0 = om * (ob ? t[2] : t[3]), wsb1 = om * (ob ? t[6] : t[7]);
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
