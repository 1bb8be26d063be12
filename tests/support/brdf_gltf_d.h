// The glTF 2.0 BRDF with KHR_materials_anisotropy in double precision, written out again from the specifications
// (glTF 2.0 Appendix B; the extension's "Implementation" section), independent of shaders/brdf_gltf.h: the twin
// that test_brdf_aniso.c checks the float header (what the raster lighting pass and the path tracer both compile)
// against, and whose closed forms it checks first.
//
// Frame: z along the shading normal, x along the anisotropy direction (the tangent rotated by the material's
// rotation and texture), y = z x x. alpha = roughness^2, alpha_t = mix(alpha, 1, strength^2), alpha_b = alpha;
//   D(h)    = 1 / (pi alpha_t alpha_b (h_x^2 / alpha_t^2 + h_y^2 / alpha_b^2 + h_z^2)^2)
//   V(l, v) = 1/2 / (l_z |(alpha_t v_x, alpha_b v_y, v_z)| + v_z |(alpha_t l_x, alpha_b l_y, l_z)|)
//   f       = mix((1 - F(0.04)) base / pi + F(0.04) D V, F(base) D V, metallic), F(f0) = f0 + (1 - f0)(1 - |v.h|)^5
// Header-only (static inline): test data, not a library.
#pragma once
#include <math.h>

typedef struct bgd_material {
    double base[3], metallic, roughness, strength; // strength in [0, 1]
    double alpha_min;                              // the float header's BG_ALPHA_MIN (1e-3); 0 = none
} bgd_material;

static inline double bgd_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static inline void bgd_alphas(const bgd_material *m, double *at, double *ab)
{
    double a = fmax(m->roughness * m->roughness, m->alpha_min);
    *ab = a;
    *at = a + (1 - a) * m->strength * m->strength;
}

static inline double bgd_d(double at, double ab, const double h[3])
{
    if (!(h[2] > 0)) return 0;
    double x = h[0] / at, y = h[1] / ab, q = x * x + y * y + h[2] * h[2];
    return 1 / (M_PI * at * ab * q * q);
}

static inline double bgd_v(double at, double ab, const double l[3], const double v[3])
{
    double lv = sqrt(at * at * v[0] * v[0] + ab * ab * v[1] * v[1] + v[2] * v[2]);
    double ll = sqrt(at * at * l[0] * l[0] + ab * ab * l[1] * l[1] + l[2] * l[2]);
    return 0.5 / (l[2] * lv + v[2] * ll);
}

// f(l, v) per channel into out[3]; l, v unit, in the anisotropy frame.
static inline void bgd_eval(const bgd_material *m, const double l[3], const double v[3], double out[3])
{
    out[0] = out[1] = out[2] = 0;
    if (!(l[2] > 0) || !(v[2] > 0)) return;
    double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, hn = sqrt(bgd_dot(h, h));
    for (int i = 0; i < 3; i++) h[i] /= hn;
    double at, ab;
    bgd_alphas(m, &at, &ab);
    double c = fmin(fmax(bgd_dot(v, h), 0), 1), w5 = pow(1 - c, 5), spec = bgd_d(at, ab, h) * bgd_v(at, ab, l, v);
    double fd = 0.04 + 0.96 * w5;
    for (int i = 0; i < 3; i++) {
        double dielectric = (1 - fd) * m->base[i] / M_PI + fd * spec;
        double conductor = (m->base[i] + (1 - m->base[i]) * w5) * spec;
        out[i] = (1 - m->metallic) * dielectric + m->metallic * conductor;
    }
}
