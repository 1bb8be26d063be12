// The non-standard 2D Haar transform of the cube faces, in float (src/passes/haar_light.h; C twin: haar_face_forward
// in src/basis/haar.c, in double). One level of the decomposition (a row step on the top-left n x n block, then a
// column step) maps each 2x2 block of averages (a b / c d) at (2i, 2j) to
//     s0 = (a + b) r, d0 = (a - b) r   (row 2j)        s1 = (c + d) r, d1 = (c - d) r   (row 2j + 1)
//     (i, j) = (s0 + s1) r   (i + h, j) = (d0 + d1) r   (i, j + h) = (s0 - s1) r   (i + h, j + h) = (d0 - d1) r
// with r = 1/sqrt2 and h = n/2: exactly the operations, in the order, of the C row and column steps. The step is
// local, so a workgroup carries a tile of T x T averages through log2 T levels in shared memory, writes every
// detail where the Mallat layout puts it and leaves one average per tile for the next dispatch (or, at the last
// level, the face's scaling coefficient at (0, 0)). `precise` keeps the compiler from fusing a product into the
// next sum, so each value is rounded as the C code rounds it.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = HAAR_GPU_LOCAL) in;
layout(set = 0, binding = HAAR_BIND_CUBE) uniform sampler2DArray cube;
layout(std430, set = 0, binding = HAAR_BIND_COEFFS) writeonly buffer coeff_buffer { vec4 coeffs[]; };
layout(std430, set = 0, binding = HAAR_BIND_AVG_IN) readonly buffer avg_in_buffer { vec4 avg_in[]; };
layout(std430, set = 0, binding = HAAR_BIND_AVG_OUT) writeonly buffer avg_out_buffer { vec4 avg_out[]; };
layout(push_constant) uniform push_block { haar_params params; };

// Two slots of averages: a level of side m in one, the next (m/2) in the other, so the second slot needs a quarter
// of the first: 3 x 1.25 x 1024 floats = 15 KiB, within the 16 KiB every Vulkan device offers. Tile t of the group
// at level side m sits at [t m^2 + y m + x] of its slot.
const uint TEXELS = HAAR_GPU_MAX_TILE * HAAR_GPU_MAX_TILE; // per workgroup, in every packing
shared float ar[TEXELS], ag[TEXELS], ab[TEXELS];
shared float br[TEXELS / 4u], bg[TEXELS / 4u], bb[TEXELS / 4u];

vec3 load(uint slot, uint o) { return slot == 0u ? vec3(ar[o], ag[o], ab[o]) : vec3(br[o], bg[o], bb[o]); }
void store(uint slot, uint o, vec3 v)
{
    if (slot == 0u) ar[o] = v.x, ag[o] = v.y, ab[o] = v.z;
    else br[o] = v.x, bg[o] = v.y, bb[o] = v.z;
}

void main()
{
    const uint R = params.size, n = params.n, T = params.tile, tps = n / T, G = params.tiles_per_group;
    const uint lid = gl_LocalInvocationID.x, first_tile = gl_WorkGroupID.x * G;
    const float r = 0.70710678118654752440; // M_SQRT1_2 rounded once to float

    // Load the group's tiles: tile t of the group at shared [t T^2 + y T + x].
    for (uint q = lid; q < G * T * T; q += HAAR_GPU_LOCAL) {
        const uint t = q / (T * T), x = q % T, y = q / T % T, tile = first_tile + t;
        if (tile >= params.tiles) continue;
        const uint face = tile / (tps * tps), tx = tile % tps, ty = tile / tps % tps;
        const uint gx = tx * T + x, gy = ty * T + y;
        vec3 v;
        if (params.from_image != 0u) v = texelFetch(cube, ivec3(gx, gy, face), 0).rgb;
        else v = avg_in[(face * n + gy) * n + gx].rgb;
        store(0u, q, v);
    }
    barrier();

    uint cur = 0u, g = n; // g: side of the face's grid of averages at this level
    for (uint m = T; m >= 2u; m /= 2u) {
        const uint hm = m / 2u, h = g / 2u;
        for (uint q = lid; q < G * hm * hm; q += HAAR_GPU_LOCAL) {
            const uint t = q / (hm * hm), bi = q % hm, bj = q / hm % hm, tile = first_tile + t;
            if (tile >= params.tiles) continue;
            const uint face = tile / (tps * tps), tx = tile % tps, ty = tile / tps % tps;
            const uint o = t * m * m + (2u * bj) * m + 2u * bi;
            const vec3 a = load(cur, o), b = load(cur, o + 1u), c = load(cur, o + m), d = load(cur, o + m + 1u);
            precise const vec3 s0 = (a + b) * r, d0 = (a - b) * r, s1 = (c + d) * r, d1 = (c - d) * r;
            precise const vec3 avg = (s0 + s1) * r, dx = (d0 + d1) * r, dy = (s0 - s1) * r, dd = (d0 - d1) * r;
            const uint I = tx * hm + bi, J = ty * hm + bj, fo = face * R * R;
            coeffs[fo + J * R + I + h] = vec4(dx, 0.0);
            coeffs[fo + (J + h) * R + I] = vec4(dy, 0.0);
            coeffs[fo + (J + h) * R + I + h] = vec4(dd, 0.0);
            store(cur ^ 1u, t * hm * hm + bj * hm + bi, avg);
        }
        barrier();
        cur ^= 1u;
        g = h;
    }

    // One average per tile: the next dispatch's input, or the face's scaling coefficient.
    if (lid < G) {
        const uint tile = first_tile + lid;
        if (tile < params.tiles) {
            const uint face = tile / (tps * tps), tx = tile % tps, ty = tile / tps % tps;
            const vec3 v = load(cur, lid); // side 1: tile lid at [lid]
            if (tps == 1u) coeffs[face * R * R] = vec4(v, 0.0);
            else avg_out[(face * tps + ty) * tps + tx] = vec4(v, 0.0);
        }
    }
}
