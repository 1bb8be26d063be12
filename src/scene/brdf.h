// The glossy BRDF of bounce (issue 5), shared by the PRT bake (src/prt, shaders/prt_*) and the path tracer: plain C,
// mirrored operation for operation by shaders/brdf.glsl. Header only.
//
// Definition (all vectors unit, pointing AWAY from the surface: wi towards the light, wo towards the viewer;
// n the shading normal):
//
//   f(wi, wo) = rho_d / pi  +  rho_s * (e + 2) / (2 pi) * max(0, r . wo)^e,     r = 2 (n . wi) n - wi
//
// for n.wi > 0 and n.wo > 0, and 0 otherwise: a Lambertian term plus the energy-normalised ("modified") Phong lobe
// of Lewis 1994 ("Making Shaders More Physically Plausible", Computer Graphics Forum 13(2)) around the mirror
// direction r of wi. It is reciprocal (r(wi) . wo = wi . r(wo)). Its directional albedo int f cos(theta_o) dwo is
// rho_d + rho_s at normal incidence (the (e+2)/(2pi) factor normalises the cosine-weighted lobe around n) and less
// elsewhere (part of the lobe falls below the horizon), so with rho_d + rho_s <= 1 it never creates energy.
//
// Parameters from the glTF 2.0 metallic-roughness material (base = baseColorFactor * baseColorTexture * COLOR_0,
// linear; metallic, roughness the material's factors):
//   F0    = 0.04 (1 - metallic) + base * metallic          (glTF's dielectric F0 = 0.04, metals reflect their base)
//   rho_s = F0                                            (no angular Fresnel term: keeps the lobe zonal about r)
//   rho_d = base (1 - metallic) (1 - F0)                  (so rho_d + rho_s <= (1 - F0) + F0 = 1 per channel)
//   e     = 2 / alpha^2 - 2,  alpha = roughness^2,  clamped to [0, BRDF_MAX_EXPONENT]
// The exponent is the Phong exponent that Walter et al. 2007 ("Microfacet Models for Refraction through Rough
// Surfaces", EGSR, eq. 30 and the remark after it) pair with a Beckmann width alpha; roughness 1 gives e = 0 (a
// lobe of constant value rho_s / pi over the hemisphere around r), roughness 0.5 gives e = 30, 0.3 gives e = 245.
//
// Diffuse transports (PRT unshadowed / shadowed / interreflected, the path tracer's Lambertian mode) use only
// albedo = base: f = base / pi. The glossy transport and a path tracer rendering "the same glossy BRDF" use f above.
//
// What PRT needs of the lobe (Funk-Hecke): for any zonal h(r . o),  int h(r . o) Y_lm(o) do = phi_l Y_lm(r) with
// phi_l = 2 pi int_-1^1 h(t) P_l(t) dt. For the lobe h(t) = (e+2)/(2pi) max(0, t)^e that is
//   phi_l = (e + 2) I_l(e),   I_l(s) = int_0^1 t^s P_l(t) dt,   I_0 = 1/(s+1),  I_1 = 1/(s+2),
//   I_l = I_{l-2} (s - l + 2) / (s + l + 1)
// (from the closed form I_l(s) = s(s-1)..(s-l+2) / ((s+l+1)(s+l-1)..(s-l+3)), Gradshteyn & Ryzhik 7.126.2; the
// tests check it against quadrature). phi_0 = (e+2)/(e+1), phi_1 = 1.
//
// Sampling (for the path tracer): one lobe is picked with probability proportional to the luminance of its weight
// (P_s = Y(rho_s) / (Y(rho_d) + Y(rho_s)), Rec. 709 luminance), then wi is drawn from the cosine-weighted hemisphere
// about n (diffuse) or from the density (e+1)/(2pi) cos^e about r(wo) (specular); brdf_pdf is the one-sample mixture
// (1 - P_s) max(0, n.wi)/pi + P_s (e+1)/(2pi) max(0, wi.r(wo))^e, which is the density brdf_sample draws from
// (directions below the surface are possible and have f = 0).
#pragma once
#include <math.h>
#include <stdbool.h>

#include "core/vmath.h"
#include "scene/scene.h"

#define BRDF_DIELECTRIC_F0 0.04f
#define BRDF_MAX_EXPONENT 10000.0f
#define BRDF_PI 3.14159265358979323846f

typedef struct brdf_params {
    float diffuse[3];  // rho_d
    float specular[3]; // rho_s
    float exponent;    // e
} brdf_params;

static inline float brdf_exponent_from_roughness(float roughness)
{
    float a2 = roughness * roughness * roughness * roughness; // alpha^2, alpha = roughness^2
    if (!(a2 > 2.0f / (BRDF_MAX_EXPONENT + 2.0f))) return BRDF_MAX_EXPONENT;
    float e = 2.0f / a2 - 2.0f;
    return e < 0.0f ? 0.0f : e;
}

// base: the linear base colour at the point (factor * texture * vertex colour).
static inline brdf_params brdf_from_material(const scene_material *m, const float base[3])
{
    brdf_params p;
    float metal = m->metallic;
    for (int c = 0; c < 3; c++) {
        float f0 = BRDF_DIELECTRIC_F0 * (1.0f - metal) + base[c] * metal;
        p.specular[c] = f0;
        p.diffuse[c] = base[c] * (1.0f - metal) * (1.0f - f0);
    }
    p.exponent = brdf_exponent_from_roughness(m->roughness);
    return p;
}

static inline vec3 brdf_reflect(vec3 w, vec3 n) { return v3_sub(v3_scale(n, 2.0f * v3_dot(n, w)), w); }

// (e+2)/(2pi) max(0, c)^e: the normalised Phong lobe at cos(angle to the mirror direction) = c. 0^0 counts as 1.
static inline float brdf_phong_lobe(float e, float c)
{
    if (!(c > 0.0f)) return 0.0f;
    return (e + 2.0f) / (2.0f * BRDF_PI) * powf(c, e);
}

// f(wi, wo) per channel (no cosine factor).
static inline void brdf_eval(const brdf_params *p, vec3 n, vec3 wi, vec3 wo, float out[3])
{
    out[0] = out[1] = out[2] = 0.0f;
    if (!(v3_dot(n, wi) > 0.0f) || !(v3_dot(n, wo) > 0.0f)) return;
    float lobe = brdf_phong_lobe(p->exponent, v3_dot(brdf_reflect(wi, n), wo));
    for (int c = 0; c < 3; c++) out[c] = p->diffuse[c] / BRDF_PI + p->specular[c] * lobe;
}

static inline float brdf_luminance(const float c[3]) { return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2]; }

// Probability of sampling the specular lobe.
static inline float brdf_specular_probability(const brdf_params *p)
{
    float d = brdf_luminance(p->diffuse), s = brdf_luminance(p->specular);
    return d + s > 0.0f ? s / (d + s) : 0.0f;
}

static inline float brdf_pdf(const brdf_params *p, vec3 n, vec3 wi, vec3 wo)
{
    float ps = brdf_specular_probability(p);
    float cd = v3_dot(n, wi), cs = v3_dot(wi, brdf_reflect(wo, n));
    float pd = cd > 0.0f ? cd / BRDF_PI : 0.0f;
    float pl = cs > 0.0f ? (p->exponent + 1.0f) / (2.0f * BRDF_PI) * powf(cs, p->exponent) : 0.0f;
    return (1.0f - ps) * pd + ps * pl;
}

// A unit vector with density (e+1)/(2pi) cos^e(angle to axis) about `axis` from u1, u2 in [0, 1): inverting the
// distribution P(cos > c) = 1 - c^(e+1) gives cos = (1 - u1)^(1/(e+1)). e = 1 is the cosine-weighted hemisphere.
static inline vec3 brdf_sample_power_cosine(vec3 axis, float e, float u1, float u2)
{
    float c = powf(1.0f - u1, 1.0f / (e + 1.0f));
    float s = sqrtf(fmaxf(0.0f, 1.0f - c * c));
    float phi = 2.0f * BRDF_PI * u2;
    vec3 t, b;
    v3_frame(axis, &t, &b);
    return v3_add(v3_add(v3_scale(t, s * cosf(phi)), v3_scale(b, s * sinf(phi))), v3_scale(axis, c));
}

// Draws wi for a given wo; u0 picks the lobe, u1, u2 the direction; returns false when the density is 0 there.
static inline bool brdf_sample(const brdf_params *p, vec3 n, vec3 wo, float u0, float u1, float u2, vec3 *wi, float *pdf)
{
    float ps = brdf_specular_probability(p);
    if (u0 < ps) *wi = brdf_sample_power_cosine(brdf_reflect(wo, n), p->exponent, u1, u2);
    else *wi = brdf_sample_power_cosine(n, 1.0f, u1, u2);
    *pdf = brdf_pdf(p, n, *wi, wo);
    return *pdf > 0.0f;
}

// phi_l of the lobe for l = 0 .. count-1 (double: the bake's tables are made once on the CPU).
static inline void brdf_phong_zh(double e, int count, double *phi)
{
    double i_prev2 = 0, i_prev1 = 0;
    for (int l = 0; l < count; l++) {
        double il;
        if (l == 0) il = 1.0 / (e + 1.0);
        else if (l == 1) il = 1.0 / (e + 2.0);
        else il = i_prev2 * (e - l + 2.0) / (e + l + 1.0); // i_prev2 = I_{l-2}
        phi[l] = (e + 2.0) * il;
        i_prev2 = i_prev1;
        i_prev1 = il;
    }
}
