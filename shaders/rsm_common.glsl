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
#endif
