// KHR_materials_anisotropy's GGX (issue 13): the double-precision twin (tests/support/brdf_gltf_d.h) against its
// closed forms, then the float header shaders/brdf_gltf.h (what the raster lighting pass and the path tracer
// compile) against the twin. CPU only.
//  - D is normalised for anisotropic alphas: int D(h) (n.h) dh = 1 (quadrature; tolerance from halving the grid);
//  - at l = v = n, f of a white metal is 1 / (4 pi alpha_t alpha_b) exactly (D = 1 / (pi alpha_t alpha_b), V = 1/4);
//  - reciprocity f(l, v) = f(v, l), in double (1e-12) and in the float header (float rounding, below);
//  - strength 0 is the specification's isotropic BRDF as it writes it (D = alpha^2 / (pi ((n.h)^2 (alpha^2 - 1) + 1)^2),
//    V with sqrt(alpha^2 + (1 - alpha^2) (n.x)^2)), whatever the anisotropy direction;
//  - the float header's bg_eval with a rotated anisotropy direction equals the twin evaluated in the rotated frame.
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "brdf_gltf.h"
#include "check.h"
#include "support/brdf_gltf_d.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) // splitmix64 -> [0, 1)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

static void dir(double theta, double phi, double out[3])
{
    out[0] = sin(theta) * cos(phi), out[1] = sin(theta) * sin(phi), out[2] = cos(theta);
}
// A direction of the upper hemisphere, n.w >= 0.05 (away from grazing, where f's float evaluation loses digits).
static void random_upper(double out[3]) { dir(acos(0.05 + 0.95 * rnd()), 2 * M_PI * rnd(), out); }

// int D(h) h_z dh over the hemisphere, theta = pi/2 u^2 (dense at the pole), midpoint in u and phi.
static double d_integral(double at, double ab, int nu, int nphi)
{
    double s = 0;
    for (int i = 0; i < nu; i++) {
        double u = (i + 0.5) / nu, th = M_PI / 2 * u * u, w = sin(th) * M_PI * u / nu * 2 * M_PI / nphi;
        for (int j = 0; j < nphi; j++) {
            double h[3];
            dir(th, 2 * M_PI * (j + 0.5) / nphi, h);
            s += w * bgd_d(at, ab, h) * h[2];
        }
    }
    return s;
}

static void test_d_normalised(void)
{
    static const double cases[][2] = {{0.3, 0.5}, {0.5, 1.0}, {0.2, 0.8}, {0.6, 0.3}, {0.1, 0.5}}; // roughness, strength
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        bgd_material m = {.roughness = cases[k][0], .strength = cases[k][1]};
        double at, ab;
        bgd_alphas(&m, &at, &ab);
        double i1 = d_integral(at, ab, 4096, 1024), i0 = d_integral(at, ab, 2048, 512);
        printf("  int D (n.h) dh, alpha_t %.4f alpha_b %.4f: %.8f (half grid %.8f)\n", at, ab, i1, i0);
        // The midpoint rule's error falls 4x per halving, so |i1 - 1| ~ |i1 - i0| / 3: allow |i1 - i0| + 1e-7.
        CHECK_NEAR(i1, 1.0, fabs(i1 - i0) + 1e-7);
    }
}

static void test_closed_forms(void)
{
    double worst_recip = 0, worst_iso = 0;
    for (int k = 0; k < 2000; k++) {
        bgd_material m = {.base = {rnd(), rnd(), rnd()}, .metallic = rnd(), .roughness = 0.05 + 0.95 * rnd(), .strength = rnd()};
        double l[3], v[3], a[3], b[3];
        random_upper(l), random_upper(v);
        bgd_eval(&m, l, v, a), bgd_eval(&m, v, l, b);
        for (int c = 0; c < 3; c++) worst_recip = fmax(worst_recip, fabs(a[c] - b[c]) / fmax(fabs(a[c]), 1e-300));
        // Strength 0 against the specification's isotropic text, in a frame turned by a random angle (an isotropic
        // BRDF does not see it).
        m.strength = 0;
        double phi = 2 * M_PI * rnd(), cp = cos(phi), sp = sin(phi);
        double lr[3] = {cp * l[0] + sp * l[1], -sp * l[0] + cp * l[1], l[2]}, vr[3] = {cp * v[0] + sp * v[1], -sp * v[0] + cp * v[1], v[2]};
        bgd_eval(&m, lr, vr, a);
        double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, hn = sqrt(bgd_dot(h, h));
        double nh = h[2] / hn, vh = bgd_dot(v, h) / hn, al = m.roughness * m.roughness, a2 = al * al, q = nh * nh * (a2 - 1) + 1;
        double D = a2 / (M_PI * q * q);
        double V = 0.5 / (l[2] * sqrt(a2 + (1 - a2) * v[2] * v[2]) + v[2] * sqrt(a2 + (1 - a2) * l[2] * l[2]));
        for (int c = 0; c < 3; c++) {
            double fd = 0.04 + 0.96 * pow(1 - vh, 5), fm = m.base[c] + (1 - m.base[c]) * pow(1 - vh, 5);
            double ref = (1 - m.metallic) * ((1 - fd) * m.base[c] / M_PI + fd * D * V) + m.metallic * fm * D * V;
            worst_iso = fmax(worst_iso, fabs(a[c] - ref) / ref);
        }
    }
    printf("  double twin: reciprocity worst relative difference %.2e; strength 0 vs the isotropic text %.2e\n", worst_recip, worst_iso);
    // Both are the same arithmetic in another order: a few ulps of double, amplified by D's peak at most 1e4.
    CHECK(worst_recip < 1e-12, "reciprocity (double): %.3e", worst_recip);
    CHECK(worst_iso < 1e-12, "strength 0 = isotropic (double): %.3e", worst_iso);
    // l = v = n: D = 1 / (pi alpha_t alpha_b), V = 1/2 / (1 + 1), F(white metal) = 1.
    static const double n[3] = {0, 0, 1};
    for (int k = 0; k < 4; k++) {
        bgd_material m = {.base = {1, 1, 1}, .metallic = 1, .roughness = 0.2 + 0.2 * k, .strength = 0.3 * k};
        double at, ab, f[3];
        bgd_alphas(&m, &at, &ab);
        bgd_eval(&m, n, n, f);
        CHECK_NEAR(f[0], 1 / (4 * M_PI * at * ab), 1e-12 * f[0]);
    }
}

// The float header with anisotropy direction angle psi (aniso_cos, aniso_sin) in the caller's frame against the
// twin in the frame turned by psi (x along the direction).
static void test_header_matches_twin(void)
{
    double worst = 0, worst_recip = 0;
    for (int k = 0; k < 4000; k++) {
        double psi = 2 * M_PI * rnd(), cp = cos(psi), sp = sin(psi);
        bgd_material d = {.base = {rnd(), rnd(), rnd()}, .metallic = rnd(), .roughness = 0.05 + 0.95 * rnd(), .strength = rnd(), .alpha_min = 1e-3};
        bg_material m = {.base = BG_V3((float)d.base[0], (float)d.base[1], (float)d.base[2]), .metallic = (float)d.metallic,
                         .roughness = (float)d.roughness, .anisotropy = (float)d.strength, .aniso_cos = (float)cp, .aniso_sin = (float)sp};
        // The twin reads the float inputs exactly as the header gets them.
        d.base[0] = m.base.x, d.base[1] = m.base.y, d.base[2] = m.base.z, d.metallic = m.metallic, d.roughness = m.roughness, d.strength = m.anisotropy;
        double l[3], v[3], ref[3];
        random_upper(l), random_upper(v);
        bg_v3 lf = BG_V3((float)l[0], (float)l[1], (float)l[2]), vf = BG_V3((float)v[0], (float)v[1], (float)v[2]);
        double lr[3] = {cp * lf.x + sp * lf.y, -sp * lf.x + cp * lf.y, lf.z}, vr[3] = {cp * vf.x + sp * vf.y, -sp * vf.x + cp * vf.y, vf.z};
        bgd_eval(&d, lr, vr, ref);
        bg_v3 f = bg_eval(m, lf, vf), g = bg_eval(m, vf, lf);
        double fc[3] = {f.x, f.y, f.z}, gc[3] = {g.x, g.y, g.z};
        for (int c = 0; c < 3; c++) {
            worst = fmax(worst, fabs(fc[c] - ref[c]) / ref[c]);
            worst_recip = fmax(worst_recip, fabs(fc[c] - gc[c]) / ref[c]);
        }
    }
    printf("  float header vs double twin (4000 random materials, directions, anisotropy directions): worst relative %.2e, "
           "reciprocity %.2e\n", worst, worst_recip);
    // Float evaluation: h, its rotation and D's quotient (h_x / alpha_t)^2 + (h_y / alpha_b)^2 each carry a few float
    // ulps (6e-8); the relative error of q = 1 + ... is amplified at most by the peak's steepness, 2 (q - 1) / q < 2,
    // and D squares q: a few 1e-6 (measured 8e-6). 1e-4 leaves room for other compilers' contractions; a wrong formula
    // (a swapped alpha, a missing strength^2, a rotation the wrong way) is off by more than 1 %.
    CHECK(worst < 1e-4, "bg_eval vs the twin: %.3e", worst);
    CHECK(worst_recip < 1e-4, "bg_eval reciprocity: %.3e", worst_recip);
}

int main(void)
{
    test_d_normalised();
    test_closed_forms();
    test_header_matches_twin();
    return check_report();
}
