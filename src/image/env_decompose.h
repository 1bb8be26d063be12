// Environment decomposition (issue 12): the compact bright sources of a lat-long map (a sun, small area lights),
// whose energy no low SH order can hold, taken out as directional lights, and the remainder left to the basis.
// Plain C, double precision, on envmap.h's lat-long convention (texel centres, exact texel solid angles Omega_t).
//
// Detection. Y = 0.2126 R + 0.7152 G + 0.0722 B (metrics.md's weights). The threshold is T = k x the map's median
// luminance, the median weighted by solid angle (so the poles' thin rows count for what they cover). Texels with
// Y > T are joined into components, 8-connected on the sphere: columns wrap (u = 0 meets u = 1) and the top and
// bottom rows meet themselves across the pole (texel x of row 0 touches texel x + W/2 of row 0). (A map black over
// half the sphere or more, median 0, is measured against its mean radiance instead.) The components of solid angle
// at most max_solid_angle_sr are candidates, the max_lights of most flux int Y dw first; each candidate's region is
// grown by `grow` texels (the anti-aliased edge of a disc falls below T and would otherwise stay in the remainder as
// a ring) and measured (below), and it is a source when its illuminance E_Y is at least min_share of the map's own
// irradiance E_map,Y(d) on a plane facing it: a source whose light the basis would hold well enough stays in the map.
//
// Fill. The region's texels get, in the remainder, the solid-angle-weighted mean radiance F of the ring of texels
// that touch it (8-connected, outside every region): the sky the source hides, as well as the neighbourhood tells.
//
// The light. With w_t = (L_t - F) Omega_t per channel over the region (t in C) and m = sum_t w_t w_t (the first
// moment, w_t the texel's direction), the light's direction is d = m_Y / |m_Y| (the luminance-weighted centroid)
// and its illuminance at normal incidence is E = m . d per channel: for the luminance channel E_Y = |m_Y|, which is
// the definition of illuminance at normal incidence, int_C L cos(angle to d) dw, not int_C L dw (for a disc of
// angular radius delta the two differ by the factor (1 + cos delta) / 2).
//
// The identity. Discretely, E_map(n) = sum_t L_t max(0, n.w_t) Omega_t for a normal n. Since L = L_rem + (L - F) 1_C,
//     E_map(n) = E_rem(n) + E max(0, n.d) + delta(n),   delta(n) = sum_{t in C} w_t max(0, n.w_t) - E max(0, n.d),
// exactly, and the fill adds F sum_{t in C} max(0, n.w_t) Omega_t to E_rem(n) that is taken off the light (w_t is
// the excess over F): nothing is counted twice, and the total flux int L dw is split exactly. The error delta:
//   - where every texel of C is in n's upper hemisphere (n.d >= sin r, r = the largest angle between d and a texel
//     centre of C) the clamped cosine is linear, so delta(n) = n.(m - (m.d) d) = n.m_perp: zero for the luminance
//     channel, and for the others |m_perp| (the source's colour shifting across it; 0 for a grey source);
//   - elsewhere (n's horizon crosses the source), |delta(n)| <= sum_t |w_t| |w_t - d| + |sum_t w_t - E| (the clamped
//     cosine is 1-Lipschitz): a bound of the order of the flux times the source's angular radius.
// Both bounds are reported per light (error_linear, error_bound) and are what the tests hold the identity to.
//
// Solid angles reported: region_sr, the texels taken out; source_sr = (sum_t w_Y) / max_t (L_Y,t - F_Y), the solid
// angle of a uniform source of the region's peak radiance and the same power: exact for a uniform disc with at least
// one texel fully inside it (its covered texels hold c_t L_sun + (1 - c_t) L_sky with sum c_t Omega_t = Omega_disc).
#pragma once
#include <stdint.h>

#include "core/log.h"
#include "image/image.h"

#define ENV_DECOMPOSE_MAX_LIGHTS 8

typedef struct env_decompose_params {
    double k_median;           // threshold T = k_median x the solid-angle-weighted median luminance (default 100)
    double max_solid_angle_sr; // largest component taken as a source (default 0.05 sr: a cone of 7.2 degrees)
    double min_share;          // smallest E_Y / E_map,Y(d) a source must have (default 0.02)
    int grow;                  // texels added around each region (default 1)
    int max_lights;            // at most this many sources, the most powerful first (default 4, <= MAX_LIGHTS)
} env_decompose_params;
extern const env_decompose_params env_decompose_default;

typedef struct env_light_source {
    double dir[3];             // unit, towards the source, in the map's frame
    double illuminance[3];     // E per channel: lux at normal incidence (renderer units, like a glTF directional light)
    double illuminance_y;      // E_Y = |m_Y|
    double fill[3];            // F: the radiance its texels hold in the remainder
    double region_sr, source_sr;
    double radius_deg;         // r: the largest angle between dir and a texel centre of the region
    double share;              // E_Y over the map's irradiance E_map,Y(d) on a plane facing it
    double flux_share;         // its flux int (L - F)_Y dw over the map's int L_Y dw
    double error_linear[3];    // |m_perp| per channel: the identity's error where the source is above n's horizon
    double error_bound[3];     // the bound on it for every n (see above)
    uint32_t texels;
} env_light_source;

typedef struct env_decomposition {
    int count;
    env_light_source light[ENV_DECOMPOSE_MAX_LIGHTS];
    double median_y, threshold_y; // the weighted median luminance and T
    double flux_y;                // int L_Y dw over the map
    int candidates;               // components above T (kept or not)
} env_decomposition;

// Decomposes `map` (a lat-long, RGBA; alpha is ignored and copied). remainder may be NULL; otherwise it receives a
// new image of the map's size: the map with every source region replaced by its fill (the map itself when no source
// is found). p NULL = env_decompose_default. Bad parameters (k <= 1, a solid angle outside (0, 4 pi], a share outside
// [0, 1], grow outside 0..8, max_lights outside 1..ENV_DECOMPOSE_MAX_LIGHTS) or a map narrower than 4 x 2 log one
// line and return BN_EINPUT; out of memory BN_EFAIL.
bn_result env_decompose(const image *map, const env_decompose_params *p, env_decomposition *out, image *remainder);

// The brute-force (midpoint, exact texel solid angles) irradiance of a lat-long map at unit normal n, per channel:
// sum_t L_t max(0, n.w_t) Omega_t. The reference the identity above is stated in. BN_EFAIL (logged) out of memory.
bn_result env_irradiance_d(const image *map, const double n[3], double out[3]);
