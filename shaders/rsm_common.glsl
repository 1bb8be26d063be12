// Reflective shadow maps: the quantities the RSM pass stores and the gather reads (docs/rsm.md derives them).
// src/passes/rsm_cpu.c mirrors every function here operation for operation.
#ifndef RSM_COMMON_GLSL
#define RSM_COMMON_GLSL
#include "shared.h"

// Solid angle (sr) seen from the light of texel (i, j) of a square perspective map of size S whose frustum has
// half-angle atan(t): the texel is the rectangle [X0, X1] x [Y0, Y1] of the plane at unit distance, with
// X = (2 i / S - 1) t, and  Omega = integral dX dY / (1 + X^2 + Y^2)^(3/2).  The exact value is a difference of
// F(X, Y) = atan(X Y / sqrt(1 + X^2 + Y^2)) at the four corners, which cancels catastrophically in float for
// small texels; we integrate with the 2 x 2 Gauss-Legendre rule instead (nodes at the centre +- h / (2 sqrt 3),
// weight h^2 / 4 each). Its relative error against the closed form (double, rsm_texel_solid_angle_exact) is float
// rounding, <= 4e-7, for S >= 128 at any fov up to 160 degrees and for S >= 64 up to 117 degrees, and at most
// 1.8e-5 at S = 64, 160 degrees (test_rsm.c checks every texel; docs/rsm.md has the table). The midpoint rule
// would be 100 to 1000 times worse.
float rsm_texel_solid_angle(vec2 texel, float S, float t)
{
    float h = 2.0 * t / S;
    vec2 c = ((texel + 0.5) * (2.0 / S) - 1.0) * t;
    float g = h * 0.28867513459481287; // h / (2 sqrt 3)
    float sum = 0.0;
    for (int k = 0; k < 4; k++) {
        vec2 p = c + vec2((k & 1) != 0 ? g : -g, (k & 2) != 0 ? g : -g);
        float r2 = 1.0 + dot(p, p);
        sum += 1.0 / (r2 * sqrt(r2));
    }
    return 0.25 * h * h * sum;
}

// The light's flux through one texel per unit of colour * intensity (the `q` of shared.h): spot lights
// intensity * cone falloff * range window * texel solid angle; directional lights the texel's area
// perpendicular to the light. `to_surface` is the unit direction from the light to the texel's surface point,
// `dist` its distance.
float rsm_texel_flux_factor(rsm_light L, vec2 texel, vec3 to_surface, float dist)
{
    if (int(L.position_type.w) == LIGHT_DIRECTIONAL) return L.params.z;
    float cd = dot(L.direction_range.xyz, to_surface);
    float a = clamp(cd * L.params.x + L.params.y, 0.0, 1.0);
    float q = a * a * rsm_texel_solid_angle(texel, L.params.w, L.params.z);
    float range = L.direction_range.w;
    if (range > 0.0) {
        float r = dist / range;
        float w = clamp(1.0 - r * r * r * r, 0.0, 1.0);
        q *= w * w;
    }
    return q;
}

// One texel's contribution to the irradiance at receiver x (normal n), without the 1/pi and the light colour:
//   w q rho max(0, n_p.(x - x_p)) max(0, n.(x_p - x)) / (|d|^2 (|d|^2 + a_p)),   d = x_p - x,
// i.e. the diffuse point emitter of Dachsbacher & Stamminger 2005, eq. 1, with |d|^4 replaced by |d|^2 (|d|^2 + a_p),
// a_p = A_p / pi: the irradiance of a facing disc of the texel's area instead of a point (the near-contact clamp),
// which bounds the term by w q rho / a_p, i.e. by the texel's exitance. Products of the two cosines' numerators
// never exceed |d|^2, so the guarded denominator cannot produce Inf or NaN.
vec3 rsm_texel_term(vec4 pos_a, uvec4 nf, vec3 x, vec3 n, float w)
{
    vec2 nxy = unpackHalf2x16(nf.x), nzr = unpackHalf2x16(nf.y), gb = unpackHalf2x16(nf.z);
    vec3 np = vec3(nxy, nzr.x);
    vec3 d = pos_a.xyz - x;
    float d2 = dot(d, d);
    float k = w * uintBitsToFloat(nf.w) * max(0.0, -dot(np, d)) * max(0.0, dot(n, d)) / max(d2 * (d2 + pos_a.w), 1e-30);
    return k * vec3(nzr.y, gb);
}

// The receiver's position in the RSM, uv in [0, 1]^2 (row 0 at the top, as the texels). Points behind a spot
// light (w <= 0) have no meaningful projection: they sample around the map's centre. Projections outside the map
// are clamped to its border.
vec2 rsm_project(rsm_light L, vec3 x)
{
    vec4 c = L.view_proj * vec4(x, 1.0);
    if (c.w <= 1e-6) return vec2(0.5);
    return clamp(c.xy / c.w * 0.5 + 0.5, vec2(0.0), vec2(1.0));
}

// Per-pixel rotation of the sample pattern, in turns: a PCG hash of the pixel (O'Neill 2014; Jarzynski & Olano
// 2020, "Hash Functions for GPU Rendering"), i.e. white noise that does not alias on the F-strided low-resolution
// grid, plus a global offset.
float rsm_pixel_turns(uvec2 p, float offset)
{
    uint v = p.x * 1664525u + p.y * 22695477u + 1013904223u;
    uint s = v * 747796405u + 2891336453u;
    uint w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    w = (w >> 22u) ^ w;
    return fract(float(w >> 8u) * (1.0 / 16777216.0) + offset);
}

// Interleaved sampling (Keller & Heidrich 2001; Segovia et al. 2006): the 16 cells of every 4 x 4 tile of the
// gathering grid (low-resolution samples at F > 1, pixels at F = 1) use 16 rotations of the pattern, by
// (b + 1/2) / 16 turns with b the cell's index in the 4 x 4 Bayer matrix (neighbours differ by half a turn), plus a
// global offset. Over a tile the 16 patterns together are one pattern of 16 N samples (each radius ring gets 16
// angles), which the edge-stopping filter below then averages; no pixel's estimator changes its expectation.
uint rsm_bayer16(uvec2 cell)
{
    const uint bayer[16] = uint[16](0u, 8u, 2u, 10u, 12u, 4u, 14u, 6u, 3u, 11u, 1u, 9u, 15u, 7u, 13u, 5u);
    return bayer[(cell.y & 3u) * 4u + (cell.x & 3u)];
}

float rsm_interleave_turns(uvec2 cell, float offset)
{
    return fract((float(rsm_bayer16(cell)) + 0.5) * (1.0 / 16.0) + offset);
}

// Importance sampling by flux (docs/rsm.md, "Importance sampling"): a texel's weight is the luminance of its
// reflected flux, q (rho * colour) . (0.2126, 0.7152, 0.0722) (Rec. 709), positive wherever any channel of the flux is.
float rsm_texel_lum(uvec4 nf, vec3 color)
{
    vec2 nzr = unpackHalf2x16(nf.y), gb = unpackHalf2x16(nf.z);
    vec3 c = vec3(nzr.y, gb) * color;
    return max(uintBitsToFloat(nf.w), 0.0) * (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z);
}

// The radical inverse of k in base 2 to 24 bits (exact in float, < 1).
float rsm_radical_inverse(uint k)
{
    return float(bitfieldReverse(k) >> 8u) * (1.0 / 16777216.0);
}

// The a-trous filter (Dammertz et al. 2010, "Edge-avoiding A-Trous wavelet transform for fast global illumination
// filtering"): the B3-spline taps 1/16, 1/4, 3/8, 1/4, 1/16 per axis at offsets -2..2 times the pass's step.
float rsm_atrous_h(int k)
{
    return k == 0 ? 0.375 : (k == 1 || k == -1) ? 0.25 : 0.0625;
}

// Its geometry edge-stopping weight between the centre sample (n_p, x_p) and a tap (n_q, x_q, covered): the normals'
// agreement max(0, n_p.n_q)^k (k = sigma.x: 32 gives 0.6 at 10 degrees, 0 across a 90 degree corner), times a
// Gaussian in the tap's distance from the centre's tangent plane, exp(-(|n_p.(x_q - x_p)| inv)^2), times a Gaussian
// in the tap's world distance from the centre, exp(-(|x_q - x_p| inv / 4)^2), with inv = 1 / (sigma.y footprints of
// step * F pixels at x_p): taps across a depth step (a box's face over the wall behind it) lose their weight at once,
// taps on the same plane keep it out to about 4 footprints (the kernel's outer taps on a surface facing the camera,
// 2 step samples away, keep exp(-1/4)), so that a surface seen at a grazing angle (the ceiling, the floor), whose
// screen neighbours lie far apart, is not blurred over metres. No weight on the irradiance itself: the noise must
// not stop the filter (the discontinuity buffer of Segovia et al. 2006 is geometric for the same reason).
float rsm_filter_edge(vec3 np, vec3 xp, vec3 nq, vec3 xq, float covered, float k, float inv)
{
    if (covered == 0.0) return 0.0;
    float c = dot(np, nq);
    float wn = c > 0.0 ? pow(c, k) : 0.0;
    vec3 d = xq - xp;
    float t = abs(dot(np, d)) * inv, r2 = dot(d, d) * (inv * inv) * (1.0 / 16.0);
    return wn * exp(-(t * t + r2));
}
#endif
