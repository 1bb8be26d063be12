// The glossy BRDF of bounce: the GLSL twin of src/scene/brdf.h (definition, parameters, derivations there).
//   f(wi, wo) = rho_d / pi + rho_s (e + 2) / (2 pi) max(0, r . wo)^e,  r = 2 (n . wi) n - wi,  0 unless n.wi, n.wo > 0
// rho_s = F0 = 0.04 (1 - metallic) + base metallic, rho_d = base (1 - metallic) (1 - F0), e = 2 / roughness^4 - 2
// clamped to [0, BRDF_MAX_EXPONENT]. Vectors unit and pointing away from the surface. Include only.
#ifndef BRDF_GLSL
#define BRDF_GLSL

const float BRDF_DIELECTRIC_F0 = 0.04;
const float BRDF_MAX_EXPONENT = 10000.0;
const float BRDF_PI = 3.14159265358979323846;

struct brdf_params {
    vec3 diffuse;  // rho_d
    vec3 specular; // rho_s
    float exponent;
};

float brdf_exponent_from_roughness(float roughness)
{
    float a2 = roughness * roughness * roughness * roughness;
    if (!(a2 > 2.0 / (BRDF_MAX_EXPONENT + 2.0))) return BRDF_MAX_EXPONENT;
    return max(2.0 / a2 - 2.0, 0.0);
}

// base: linear base colour at the point (factor * texture * vertex colour); metallic, roughness: gpu_material.params.xy.
brdf_params brdf_from_material(vec3 base, float metallic, float roughness)
{
    brdf_params p;
    vec3 f0 = BRDF_DIELECTRIC_F0 * (1.0 - metallic) + base * metallic;
    p.specular = f0;
    p.diffuse = base * (1.0 - metallic) * (1.0 - f0);
    p.exponent = brdf_exponent_from_roughness(roughness);
    return p;
}

vec3 brdf_reflect(vec3 w, vec3 n) { return 2.0 * dot(n, w) * n - w; }

float brdf_phong_lobe(float e, float c)
{
    if (!(c > 0.0)) return 0.0;
    return (e + 2.0) / (2.0 * BRDF_PI) * pow(c, e);
}

vec3 brdf_eval(brdf_params p, vec3 n, vec3 wi, vec3 wo)
{
    if (!(dot(n, wi) > 0.0) || !(dot(n, wo) > 0.0)) return vec3(0.0);
    float lobe = brdf_phong_lobe(p.exponent, dot(brdf_reflect(wi, n), wo));
    return p.diffuse / BRDF_PI + p.specular * lobe;
}

float brdf_luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

float brdf_specular_probability(brdf_params p)
{
    float d = brdf_luminance(p.diffuse), s = brdf_luminance(p.specular);
    return d + s > 0.0 ? s / (d + s) : 0.0;
}

float brdf_pdf(brdf_params p, vec3 n, vec3 wi, vec3 wo)
{
    float ps = brdf_specular_probability(p);
    float cd = dot(n, wi), cs = dot(wi, brdf_reflect(wo, n));
    float pd = cd > 0.0 ? cd / BRDF_PI : 0.0;
    float pl = cs > 0.0 ? (p.exponent + 1.0) / (2.0 * BRDF_PI) * pow(cs, p.exponent) : 0.0;
    return (1.0 - ps) * pd + ps * pl;
}

// Duff et al. 2017 orthonormal basis (core/vmath.h v3_frame).
void brdf_frame(vec3 n, out vec3 t, out vec3 b)
{
    float s = (floatBitsToUint(n.z) & 0x80000000u) != 0u ? -1.0 : 1.0; // copysign(1, n.z), as in C
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// Density (e+1)/(2pi) cos^e about axis: cos = (1 - u1)^(1/(e+1)).
vec3 brdf_sample_power_cosine(vec3 axis, float e, float u1, float u2)
{
    float c = pow(1.0 - u1, 1.0 / (e + 1.0));
    float s = sqrt(max(0.0, 1.0 - c * c));
    float phi = 2.0 * BRDF_PI * u2;
    vec3 t, b;
    brdf_frame(axis, t, b);
    return t * (s * cos(phi)) + b * (s * sin(phi)) + axis * c;
}

bool brdf_sample(brdf_params p, vec3 n, vec3 wo, float u0, float u1, float u2, out vec3 wi, out float pdf)
{
    float ps = brdf_specular_probability(p);
    if (u0 < ps) wi = brdf_sample_power_cosine(brdf_reflect(wo, n), p.exponent, u1, u2);
    else wi = brdf_sample_power_cosine(n, 1.0, u1, u2);
    pdf = brdf_pdf(p, n, wi, wo);
    return pdf > 0.0;
}

#endif
