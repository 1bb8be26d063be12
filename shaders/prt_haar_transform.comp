// The transport rows' Haar transform (src/passes/prt_haar_transform.h; C twin haar_face_forward in src/basis/haar.c,
// in double): haar_transform.comp's tiled non-standard decomposition on one float channel, over all 6 faces of every
// vertex of a bake batch. One level (a row step on the top-left n x n block of a face, then a column step) maps each
// 2x2 block of averages (a b / c d) at (2i, 2j) to
//     s0 = (a + b) r, d0 = (a - b) r   (row 2j)        s1 = (c + d) r, d1 = (c - d) r   (row 2j + 1)
//     (i, j) = (s0 + s1) r   (i + h, j) = (d0 + d1) r   (i, j + h) = (s0 - s1) r   (i + h, j + h) = (d0 - d1) r
// with r = 1/sqrt2 and h = n/2: the operations, in the order, of the C row and column steps, so the normalisation is
// the lighting's (orthonormal: a dot product of coefficients is the texel-space dot product, Parseval). A workgroup
// carries a tile of T x T averages of one face through log2 T levels in shared memory, writes every detail where the
// Mallat layout puts it and leaves one average per tile for the next dispatch (or, at the last level, the face's
// scaling coefficient at (0, 0)). `precise` keeps the compiler from fusing a product into the next sum.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = PRT_HAAR_TRANSFORM_LOCAL) in;
layout(std430, set = 0, binding = PRT_HAAR_TRANSFORM_BIND_IN) readonly buffer in_buffer { float avg_in[]; };
layout(std430, set = 0, binding = PRT_HAAR_TRANSFORM_BIND_COEFFS) writeonly buffer coeff_buffer { float coeffs[]; };
layout(std430, set = 0, binding = PRT_HAAR_TRANSFORM_BIND_OUT) writeonly buffer out_buffer { float avg_out[]; };
layout(push_constant) uniform push_block { prt_haar_transform_push pc; };

// Two slots: a level of side m in one, the next (m/2) in the other. Tile t of the group at level side m sits at
// [t m^2 + y m + x] of its slot.
const uint TEXELS = PRT_HAAR_TRANSFORM_MAX_TILE * PRT_HAAR_TRANSFORM_MAX_TILE;
shared float sa[TEXELS], sb[TEXELS / 4u];

float load(uint slot, uint o) { return slot == 0u ? sa[o] : sb[o]; }
void store(uint slot, uint o, float v)
{
    if (slot == 0u) sa[o] = v;
    else sb[o] = v;
}

void main()
{
    const uint R = pc.size, n = pc.n, T = pc.tile, tps = n / T, G = pc.tiles_per_group, tiles = 6u * tps * tps;
    const uint lid = gl_LocalInvocationID.x, first_tile = gl_WorkGroupID.x * G, v = gl_WorkGroupID.y;
    const float r = 0.70710678118654752440; // M_SQRT1_2 rounded once to float

    for (uint q = lid; q < G * T * T; q += PRT_HAAR_TRANSFORM_LOCAL) {
        const uint t = q / (T * T), x = q % T, y = q / T % T, tile = first_tile + t;
        if (tile >= tiles) continue;
        const uint face = v * 6u + tile / (tps * tps), tx = tile % tps, ty = tile / tps % tps;
        store(0u, q, avg_in[(face * n + ty * T + y) * n + tx * T + x]);
    }
    barrier();

    uint cur = 0u, g = n; // g: side of the face's grid of averages at this level
    for (uint m = T; m >= 2u; m /= 2u) {
        const uint hm = m / 2u, h = g / 2u;
        for (uint q = lid; q < G * hm * hm; q += PRT_HAAR_TRANSFORM_LOCAL) {
            const uint t = q / (hm * hm), bi = q % hm, bj = q / hm % hm, tile = first_tile + t;
            if (tile >= tiles) continue;
            const uint face = v * 6u + tile / (tps * tps), tx = tile % tps, ty = tile / tps % tps;
            const uint o = t * m * m + (2u * bj) * m + 2u * bi;
            const float a = load(cur, o), b = load(cur, o + 1u), c = load(cur, o + m), d = load(cur, o + m + 1u);
            precise const float s0 = (a + b) * r, d0 = (a - b) * r, s1 = (c + d) * r, d1 = (c - d) * r;
            precise const float avg = (s0 + s1) * r, dx = (d0 + d1) * r, dy = (s0 - s1) * r, dd = (d0 - d1) * r;
            const uint I = tx * hm + bi, J = ty * hm + bj, fo = face * R * R;
            coeffs[fo + J * R + I + h] = dx;
            coeffs[fo + (J + h) * R + I] = dy;
            coeffs[fo + (J + h) * R + I + h] = dd;
            store(cur ^ 1u, t * hm * hm + bj * hm + bi, avg);
        }
        barrier();
        cur ^= 1u;
        g = h;
    }

    if (lid < G) {
        const uint tile = first_tile + lid;
        if (tile < tiles) {
            const uint face = v * 6u + tile / (tps * tps), tx = tile % tps, ty = tile / tps % tps;
            const float a = load(cur, lid); // side 1: tile lid at [lid]
            if (tps == 1u) coeffs[face * R * R] = a;
            else avg_out[(face * tps + ty) * tps + tx] = a;
        }
    }
}
