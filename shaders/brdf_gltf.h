// The glTF 2.0 metallic-roughness BRDF (issue 13), one source read by C (tests/test_brdf_gltf.c, test_path.c) and
// by GLSL (path_trace.glsl), the way path_mis.h is shared: the twin of the GPU code is the same text, compiled
// twice. Only float arithmetic, comparisons, ?:, sqrt/min/max/cos/sin (macros below) and a 3-float vector type
// (GLSL vec3; a struct in C) whose .x .y .z mean the same in both languages.
//
// Everything works in a LOCAL frame: z along the shading normal n, x along the surface tangent t, y along b, the
// caller converts (bitangent = n x t). Vectors are unit and point AWAY from the surface: l towards the light, v
// towards the viewer, h = normalize(l + v).
//
// Definition (glTF 2.0 specification, Appendix B "BRDF Implementation"; the extension KHR_materials_anisotropy):
//   alpha   = roughness^2 (at least BG_ALPHA_MIN, see below)
//   alpha_t = mix(alpha, 1, anisotropy^2),  alpha_b = alpha      (along the anisotropy direction / across it)
//   D(h)    = 1 / (pi alpha_t alpha_b ((h_t/alpha_t)^2 + (h_b/alpha_b)^2 + h_n^2)^2)   for h_n > 0, else 0
//             (Trowbridge-Reitz / GGX; alpha_t = alpha_b = alpha gives alpha^2 / (pi ((n.h)^2 (alpha^2-1) + 1)^2))
//   V(l, v) = 1/2 / (n.l |(alpha_t v_t, alpha_b v_b, v_n)| + n.v |(alpha_t l_t, alpha_b l_b, l_n)|)
//             (height-correlated Smith, = G2 / (4 n.l n.v); isotropic: 1/2 / (n.l sqrt(alpha^2 + (1-alpha^2)(n.v)^2)
//              + n.v sqrt(alpha^2 + (1-alpha^2)(n.l)^2)) as the specification writes it)
//   specular = V D,   F_schlick(f0, c) = f0 + (1 - f0) (1 - c)^5,  c = |v.h|
//   dielectric = fresnel_mix: (1 - F(0.04, c)) base / pi + F(0.04, c) specular
//   conductor  = F(base, c) specular
//   f(l, v)    = mix(dielectric, conductor, metallic)              for n.l > 0 and n.v > 0, else 0 (no cosine factor)
// f is reciprocal (D, V and |v.h| = |l.h| are symmetric in l and v). The anisotropy direction (aniso_cos,
// aniso_sin) rotates the frame's x axis in the tangent plane: the extension's anisotropyDirection in the caller's
// (t, b) frame (1, 0 = along t). Isotropic materials do not depend on it.
//
// BG_ALPHA_MIN = 1e-3 (roughness ~0.032): below it D's peak 1 / (pi alpha^2) and the sampler's ratios lose float
// precision; a perfect mirror would need a delta lobe. Documented in docs/path.md.
//
// Sampling (for the path tracer): a lobe is picked with probability P_s (bg_specular_probability: the Fresnel
// weight of the specular lobe at n.v against the diffuse lobe's weight, both as Rec. 709 luminance), then
//   specular: h from the distribution of visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible
//             Normals", JCGT 7(4), listing 1), l = reflect(-v, h); density D_v(h) / (4 v.h) with
//             D_v(h) = G1(v) max(0, v.h) D(h) / v_n, G1(v) = 2 v_n / (v_n + |(alpha_t v_t, alpha_b v_b, v_n)|),
//             which simplifies to  p_s(l) = D(h) / (2 (v_n + |(alpha_t v_t, alpha_b v_b, v_n)|))
//   diffuse:  l cosine-weighted about n (Malley), p_d(l) = max(0, l_n) / pi
//   bg_pdf = (1 - P_s) p_d + P_s p_s: the one-sample mixture density bg_sample draws from. p_s lives on the whole
//   sphere (a visible normal reflects v to below the horizon with the probability tests/test_brdf_gltf.c
//   measures); such samples have f = 0 and end the path.
#ifndef BOUNCE_BRDF_GLTF_H
#define BOUNCE_BRDF_GLTF_H

#if defined(__STDC__) || defined(__cplusplus)
#include <math.h>
#define BG_FN static inline
typedef struct bg_v3 {
    float x, y, z;
} bg_v3;
#define BG_V3(a, b, c) ((bg_v3){(a), (b), (c)})
#define bg_sqrt sqrtf
#define bg_max fmaxf
#define bg_min fminf
#define bg_cos cosf
#define bg_sin sinf
#define BG_STRUCT(name) typedef struct name name; struct name
#else
#define BG_FN
#define bg_v3 vec3
#define BG_V3(a, b, c) vec3(a, b, c)
#define bg_sqrt sqrt
#define bg_max max
#define bg_min min
#define bg_cos cos
#define bg_sin sin
#define BG_STRUCT(name) struct name
#endif

#define BG_PI 3.14159265358979323846f
#define BG_DIELECTRIC_F0 0.04f
#define BG_ALPHA_MIN 1e-3f

// The material at one surface point, whatever it came from (factors, textures, vertex colours).
BG_STRUCT(bg_material) {
    bg_v3 base;       // linear base colour (baseColorFactor x texture x COLOR_0)
    float metallic;   // [0, 1]
    float roughness;  // perceptual roughness [0, 1]; alpha = roughness^2
    float anisotropy; // KHR_materials_anisotropy strength [0, 1]; 0 = isotropic
    float aniso_cos;  // anisotropy direction in the local (x, y) tangent plane: (cos, sin) of its angle to x
    float aniso_sin;
};

BG_FN float bg_dot(bg_v3 a, bg_v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
BG_FN bg_v3 bg_scale(bg_v3 a, float s) { return BG_V3(a.x * s, a.y * s, a.z * s); }
BG_FN bg_v3 bg_add(bg_v3 a, bg_v3 b) { return BG_V3(a.x + b.x, a.y + b.y, a.z + b.z); }
BG_FN bg_v3 bg_normalize(bg_v3 a) { return bg_scale(a, 1.0f / bg_sqrt(bg_dot(a, a))); }
BG_FN float bg_luminance(bg_v3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }
BG_FN float bg_pow5(float x) { float x2 = x * x; return x2 * x2 * x; }

BG_FN float bg_alpha_b(bg_material m) { return bg_max(m.roughness * m.roughness, BG_ALPHA_MIN); }
BG_FN float bg_alpha_t(bg_material m)
{
    float a = bg_alpha_b(m), s2 = m.anisotropy * m.anisotropy;
    return a + (1.0f - a) * s2; // mix(alpha, 1, strength^2)
}
// A local vector in the anisotropy frame (x along the anisotropy direction); the identity for (1, 0).
BG_FN bg_v3 bg_to_aniso(bg_material m, bg_v3 w)
{
    return BG_V3(m.aniso_cos * w.x + m.aniso_sin * w.y, -m.aniso_sin * w.x + m.aniso_cos * w.y, w.z);
}

// GGX D at h (anisotropy frame), per steradian of h.
BG_FN float bg_ggx_d(float at, float ab, bg_v3 h)
{
    if (!(h.z > 0.0f)) return 0.0f;
    float x = h.x / at, y = h.y / ab, q = x * x + y * y + h.z * h.z;
    return 1.0f / (BG_PI * at * ab * q * q);
}
// |(alpha_t w_t, alpha_b w_b, w_n)|: Lambda(w) = (this / w_n - 1) / 2.
BG_FN float bg_ggx_len(float at, float ab, bg_v3 w)
{
    float x = at * w.x, y = ab * w.y;
    return bg_sqrt(x * x + y * y + w.z * w.z);
}
// Height-correlated Smith visibility G2 / (4 n.l n.v) for n.l, n.v > 0.
BG_FN float bg_ggx_v(float at, float ab, bg_v3 l, bg_v3 v)
{
    return 0.5f / (l.z * bg_ggx_len(at, ab, v) + v.z * bg_ggx_len(at, ab, l));
}
BG_FN float bg_schlick(float f0, float c) { return f0 + (1.0f - f0) * bg_pow5(1.0f - c); }

// f(l, v) per channel, l and v in the local frame.
BG_FN bg_v3 bg_eval(bg_material m, bg_v3 l, bg_v3 v)
{
    if (!(l.z > 0.0f) || !(v.z > 0.0f)) return BG_V3(0.0f, 0.0f, 0.0f);
    bg_v3 la = bg_to_aniso(m, l), va = bg_to_aniso(m, v);
    float at = bg_alpha_t(m), ab = bg_alpha_b(m);
    bg_v3 h = bg_normalize(bg_add(la, va));
    float c = bg_min(bg_max(bg_dot(va, h), 0.0f), 1.0f);
    float spec = bg_ggx_d(at, ab, h) * bg_ggx_v(at, ab, la, va);
    float fd = bg_schlick(BG_DIELECTRIC_F0, c), w5 = bg_pow5(1.0f - c), k = 1.0f - m.metallic;
    float diffuse = k * (1.0f - fd) / BG_PI, dspec = k * fd * spec;
    return BG_V3(diffuse * m.base.x + dspec + m.metallic * (m.base.x + (1.0f - m.base.x) * w5) * spec,
                 diffuse * m.base.y + dspec + m.metallic * (m.base.y + (1.0f - m.base.y) * w5) * spec,
                 diffuse * m.base.z + dspec + m.metallic * (m.base.z + (1.0f - m.base.z) * w5) * spec);
}

// Probability of the specular lobe for viewer v: the luminance of the specular lobe's Fresnel weight at
// c = n.v, against the diffuse weight (1 - metallic) Y(base) (1 - F_dielectric). 1 for a metal, in (0, 1] else.
BG_FN float bg_specular_probability(bg_material m, bg_v3 v)
{
    float c = bg_min(bg_max(v.z, 0.0f), 1.0f), k = 1.0f - m.metallic;
    float yb = bg_max(bg_luminance(m.base), 0.0f), fd = bg_schlick(BG_DIELECTRIC_F0, c);
    float s = k * fd + m.metallic * bg_schlick(yb, c), d = k * yb * (1.0f - fd);
    return s + d > 0.0f ? s / (s + d) : 1.0f;
}

// Density of the specular lobe's sampler at l (per steradian of l), for v_n > 0; defined on the whole sphere.
BG_FN float bg_pdf_specular(bg_material m, bg_v3 l, bg_v3 v)
{
    bg_v3 la = bg_to_aniso(m, l), va = bg_to_aniso(m, v);
    float at = bg_alpha_t(m), ab = bg_alpha_b(m);
    bg_v3 s = bg_add(la, va);
    float n2 = bg_dot(s, s);
    if (!(n2 > 0.0f) || !(va.z > 0.0f)) return 0.0f;
    bg_v3 h = bg_scale(s, 1.0f / bg_sqrt(n2));
    return bg_ggx_d(at, ab, h) / (2.0f * (va.z + bg_ggx_len(at, ab, va)));
}

// The mixture density bg_sample draws l from.
BG_FN float bg_pdf(bg_material m, bg_v3 l, bg_v3 v)
{
    float ps = bg_specular_probability(m, v);
    return (1.0f - ps) * bg_max(l.z, 0.0f) / BG_PI + ps * bg_pdf_specular(m, l, v);
}

// A visible normal for viewer v (anisotropy frame, v_n > 0) from u1, u2 in [0, 1) (Heitz 2018, listing 1).
BG_FN bg_v3 bg_sample_vndf(float at, float ab, bg_v3 v, float u1, float u2)
{
    bg_v3 vh = bg_normalize(BG_V3(at * v.x, ab * v.y, v.z)); // the view direction stretched to the hemisphere
    float lensq = vh.x * vh.x + vh.y * vh.y;
    bg_v3 t1 = lensq > 0.0f ? bg_scale(BG_V3(-vh.y, vh.x, 0.0f), 1.0f / bg_sqrt(lensq)) : BG_V3(1.0f, 0.0f, 0.0f);
    bg_v3 t2 = BG_V3(vh.y * t1.z - vh.z * t1.y, vh.z * t1.x - vh.x * t1.z, vh.x * t1.y - vh.y * t1.x); // vh x t1
    float r = bg_sqrt(u1), phi = 2.0f * BG_PI * u2;
    float p1 = r * bg_cos(phi), p2 = r * bg_sin(phi);
    float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * bg_sqrt(bg_max(0.0f, 1.0f - p1 * p1)) + s * p2;
    float p3 = bg_sqrt(bg_max(0.0f, 1.0f - p1 * p1 - p2 * p2));
    bg_v3 nh = bg_add(bg_add(bg_scale(t1, p1), bg_scale(t2, p2)), bg_scale(vh, p3));
    return bg_normalize(BG_V3(at * nh.x, ab * nh.y, bg_max(0.0f, nh.z))); // unstretched
}

// l for viewer v (local frame, v_n > 0): u0 picks the lobe, u1, u2 the direction. The result can lie below the
// horizon (specular lobe); its density is bg_pdf(m, l, v).
BG_FN bg_v3 bg_sample(bg_material m, bg_v3 v, float u0, float u1, float u2)
{
    if (u0 < bg_specular_probability(m, v)) {
        bg_v3 va = bg_to_aniso(m, v);
        bg_v3 h = bg_sample_vndf(bg_alpha_t(m), bg_alpha_b(m), va, u1, u2);
        bg_v3 la = bg_add(bg_scale(h, 2.0f * bg_dot(va, h)), bg_scale(va, -1.0f));
        // back from the anisotropy frame: the inverse rotation
        return BG_V3(m.aniso_cos * la.x - m.aniso_sin * la.y, m.aniso_sin * la.x + m.aniso_cos * la.y, la.z);
    }
    float r = bg_sqrt(u1), phi = 2.0f * BG_PI * u2;
    return BG_V3(r * bg_cos(phi), r * bg_sin(phi), bg_sqrt(bg_max(0.0f, 1.0f - u1)));
}

#endif
