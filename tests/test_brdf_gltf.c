// The glTF 2.0 metallic-roughness BRDF (shaders/brdf_gltf.h, the same text the path tracer compiles) against its
// closed forms, on the CPU:
//  - D is normalised: int D(h) (n.h) dh = 1, isotropic and anisotropic (KHR_materials_anisotropy);
//  - the distribution of visible normals is normalised: int G1(v) max(0, v.h) D(h) / (n.v) dh = 1;
//  - white furnace: the directional albedo E(mu) = int f cos of a white metal (F = 1) equals an independent
//    double-precision quadrature of the specification's formulas, is <= 1 everywhere, and what is missing
//    (1 - E: the energy of the light that scatters more than once between microfacets, which a single-scattering
//    model drops) is printed per roughness; a white dielectric against the same reference, <= 1 head on, and
//    its gain above 1 at grazing views (the specification's fresnel_mix does not conserve energy there) printed;
//  - reciprocity f(l, v) = f(v, l); Fresnel limits F(1) = F0, F(0) = 1, and the BRDF's values at normal and
//    grazing incidence;
//  - the sampler: a histogram of bg_sample over the sphere against bg_pdf integrated over each bin (chi-square);
//    bg_pdf integrates to 1 over the sphere, with the part below the horizon (samples that end a path) printed.
// Quadrature tolerances are set from the change when the resolution is halved (printed); statistical ones from
// the chi-square distribution (5 standard deviations).
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "brdf_gltf.h"
#include "check.h"

static uint64_t rng_state = 0x243F6A8885A308D3ull;
static double rnd(void) // splitmix64 -> [0, 1)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

static bg_material material(float r, float g, float b, float metallic, float roughness, float aniso, float dir_deg)
{
    float a = dir_deg * BG_PI / 180.0f;
    return (bg_material){.base = BG_V3(r, g, b), .metallic = metallic, .roughness = roughness, .anisotropy = aniso,
                         .aniso_cos = cosf(a), .aniso_sin = sinf(a)};
}

static bg_v3 dir(double theta, double phi)
{
    return BG_V3((float)(sin(theta) * cos(phi)), (float)(sin(theta) * sin(phi)), (float)cos(theta));
}

// Integral over the hemisphere z > 0 of g(w) with theta = pi/2 u^2 (points dense at the pole, where the peaked
// lobes of small alpha sit), midpoint rule in u and phi: d omega = sin(theta) pi u du dphi.
typedef double (*dir_fn)(const void *ctx, bg_v3 w);
static double hemisphere_polar(int nu, int nphi, dir_fn g, const void *ctx)
{
    double s = 0;
    for (int i = 0; i < nu; i++) {
        double u = (i + 0.5) / nu, th = M_PI / 2 * u * u, w = sin(th) * M_PI * u / nu * 2 * M_PI / nphi;
        for (int j = 0; j < nphi; j++) s += w * g(ctx, dir(th, 2 * M_PI * (j + 0.5) / nphi));
    }
    return s;
}
// Integral over theta in [0, theta_max] (pi: the sphere), midpoint rule in theta and phi.
static double sphere_theta(int nth, int nphi, double theta_max, dir_fn g, const void *ctx)
{
    double s = 0;
    for (int i = 0; i < nth; i++) {
        double th = theta_max * (i + 0.5) / nth, w = sin(th) * theta_max / nth * 2 * M_PI / nphi;
        for (int j = 0; j < nphi; j++) s += w * g(ctx, dir(th, 2 * M_PI * (j + 0.5) / nphi));
    }
    return s;
}

typedef struct lobe_ctx {
    bg_material m;
    bg_v3 v;
} lobe_ctx;

static double d_cos(const void *p, bg_v3 h) // D(h) (n.h), h in the surface frame
{
    const lobe_ctx *c = p;
    return bg_ggx_d(bg_alpha_t(c->m), bg_alpha_b(c->m), bg_to_aniso(c->m, h)) * h.z;
}
static double vndf(const void *p, bg_v3 h) // G1(v) max(0, v.h) D(h) / v_n
{
    const lobe_ctx *c = p;
    float at = bg_alpha_t(c->m), ab = bg_alpha_b(c->m);
    bg_v3 ha = bg_to_aniso(c->m, h), va = bg_to_aniso(c->m, c->v);
    double g1 = 2.0 * va.z / (va.z + bg_ggx_len(at, ab, va));
    return g1 * fmax(0.0, bg_dot(va, ha)) * bg_ggx_d(at, ab, ha) / va.z;
}

static void test_normalisation(void)
{
    static const float cases[][3] = {{0.1f, 0, 0}, {0.3f, 0, 0}, {0.6f, 0, 0}, {1.0f, 0, 0}, {0.3f, 0.5f, 0}, {0.4f, 0.9f, 35}, {0.8f, 1.0f, 90}};
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        lobe_ctx c = {.m = material(1, 1, 1, 1, cases[k][0], cases[k][1], cases[k][2]), .v = dir(1.0, 0.3)};
        double i1 = hemisphere_polar(2048, 256, d_cos, &c), i0 = hemisphere_polar(1024, 128, d_cos, &c);
        printf("  int D (n.h) dh, roughness %.2f anisotropy %.1f: %.7f (half resolution %.7f)\n", cases[k][0], cases[k][1], i1, i0);
        // Midpoint error falls 4x per halving: |i1 - 1| ~ |i1 - i0| / 3; 1e-5 covers float evaluation of D.
        CHECK_NEAR(i1, 1.0, fabs(i1 - i0) + 1e-5);
        for (int t = 0; t < 3; t++) {
            c.v = dir((double[]){0.0, 0.9, 1.45}[t], 0.7);
            double j1 = hemisphere_polar(2048, 256, vndf, &c), j0 = hemisphere_polar(1024, 128, vndf, &c);
            if (t == 2) printf("  int D_v(h) dh (theta_v 83 deg): %.7f (half resolution %.7f)\n", j1, j0);
            CHECK_NEAR(j1, 1.0, fabs(j1 - j0) + 1e-5);
        }
    }
}

// ---- white furnace ----------------------------------------------------------------------------------------------
// The specification's isotropic formulas for a white metal (F = 1) in double, written out again (independent of
// brdf_gltf.h): f = D V.
static double ref_white_metal(double alpha, const double l[3], const double v[3])
{
    if (l[2] <= 0 || v[2] <= 0) return 0;
    double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, hn = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    double nh = h[2] / hn, a2 = alpha * alpha, q = nh * nh * (a2 - 1) + 1;
    double D = a2 / (M_PI * q * q);
    double V = 0.5 / (l[2] * sqrt(v[2] * v[2] * (1 - a2) + a2) + v[2] * sqrt(l[2] * l[2] * (1 - a2) + a2));
    return D * V;
}
// A white dielectric by the specification's fresnel_mix: (1 - F) / pi + F D V, F = Schlick(0.04, v.h).
static double ref_white_dielectric(double alpha, const double l[3], const double v[3])
{
    if (l[2] <= 0 || v[2] <= 0) return 0;
    double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, hn = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    double vh = (v[0] * h[0] + v[1] * h[1] + v[2] * h[2]) / hn, F = 0.04 + 0.96 * pow(1 - vh, 5);
    return (1 - F) / M_PI + F * ref_white_metal(alpha, l, v);
}
// E(mu) = int f(l, v) l_n dl by midpoint in (theta_l, phi_l), phi over [0, pi] twice (symmetric about v's plane).
typedef double (*ref_fn)(double alpha, const double l[3], const double v[3]);
static double ref_albedo_fn(ref_fn fn, double alpha, double mu, int nth, int nphi)
{
    double v[3] = {sqrt(1 - mu * mu), 0, mu}, s = 0;
    for (int i = 0; i < nth; i++) {
        double th = M_PI / 2 * (i + 0.5) / nth, w = sin(th) * cos(th) * (M_PI / 2 / nth) * (2 * M_PI / nphi);
        for (int j = 0; j < nphi / 2; j++) {
            double ph = 2 * M_PI * (j + 0.5) / nphi, l[3] = {sin(th) * cos(ph), sin(th) * sin(ph), cos(th)};
            s += 2 * w * fn(alpha, l, v);
        }
    }
    return s;
}
static double ref_albedo(double alpha, double mu, int nth, int nphi) { return ref_albedo_fn(ref_white_metal, alpha, mu, nth, nphi); }
// The same E(mu) from brdf_gltf.h over the half vector: l = reflect(v, h), dl = 4 (v.h) dh.
static double albedo_h(const void *p, bg_v3 h)
{
    const lobe_ctx *c = p;
    float vh = bg_dot(c->v, h);
    if (!(vh > 0)) return 0;
    bg_v3 l = bg_add(bg_scale(h, 2 * vh), bg_scale(c->v, -1));
    bg_v3 f = bg_eval(c->m, l, c->v);
    return f.y * fmax(0.0, l.z) * 4 * vh;
}

static void test_white_furnace(void)
{
    static const float rough[] = {0.25f, 0.5f, 0.75f, 1.0f};
    static const double mus[] = {1.0, 0.7, 0.3, 0.1};
    printf("  white metal, single scattering: directional albedo E(mu) (reference in double | brdf_gltf.h) and loss 1 - E\n");
    for (size_t r = 0; r < 4; r++) {
        double alpha = (double)rough[r] * rough[r];
        printf("  roughness %.2f:", rough[r]);
        for (size_t k = 0; k < 4; k++) {
            double ref = ref_albedo(alpha, mus[k], 3000, 2000), ref0 = ref_albedo(alpha, mus[k], 1500, 1000);
            lobe_ctx c = {.m = material(1, 1, 1, 1, rough[r], 0, 0), .v = BG_V3((float)sqrt(1 - mus[k] * mus[k]), 0, (float)mus[k])};
            double e = hemisphere_polar(1024, 512, albedo_h, &c), e0 = hemisphere_polar(512, 256, albedo_h, &c);
            printf("  mu %.1f: %.4f|%.4f loss %.3f", mus[k], ref, e, 1 - ref);
            // Both quadratures' errors are bounded by their change on halving; 2e-5 for float evaluation.
            CHECK_NEAR(e, ref, 2 * (fabs(ref - ref0) + fabs(e - e0)) + 2e-5);
            CHECK(ref <= 1 + fabs(ref - ref0) && e <= 1 + 2 * fabs(e - e0) + 2e-5, "E(%g) = %g > 1", mus[k], e);
        }
        printf("\n");
    }
    // <= 1 at every roughness and angle (the single-scattering model only loses energy).
    double worst = 0;
    for (int r = 1; r <= 20; r++)
        for (int k = 1; k <= 10; k++) {
            double mu = k / 10.0;
            lobe_ctx c = {.m = material(1, 1, 1, 1, r / 20.0f, 0, 0), .v = BG_V3((float)sqrt(1 - mu * mu), 0, (float)mu)};
            worst = fmax(worst, hemisphere_polar(1024, 256, albedo_h, &c));
        }
    printf("  largest E over roughness 0.05..1 x mu 0.1..1: %.5f\n", worst);
    CHECK(worst <= 1.0 + 1e-3, "the single-scattering albedo exceeds 1: %g", worst);
    // A white dielectric, (1 - F(|v.h|)) / pi + F(|v.h|) D V: the specification's fresnel_mix weighs the diffuse
    // term by 1 - F at the half vector of each l, not by what the specular lobe reflects for this v, so the sum is
    // not bounded by 1: at grazing views the mirror lobe reflects almost everything (F -> 1 at its half vectors)
    // while the diffuse term keeps most of its weight elsewhere. Checked against the independent double
    // quadrature, at most 1 head on (where F is small everywhere), and the excess printed (docs/path.md).
    static const double dmus[] = {1.0, 0.5, 0.1};
    printf("  white dielectric (fresnel_mix), E(mu) reference | brdf_gltf.h:\n");
    for (int r = 0; r < 3; r++) {
        float dr = (float[]){0.3f, 0.6f, 1.0f}[r];
        printf("  roughness %.1f:", dr);
        for (int k = 0; k < 3; k++) {
            double ref = ref_albedo_fn(ref_white_dielectric, (double)dr * dr, dmus[k], 2000, 1000);
            double ref0 = ref_albedo_fn(ref_white_dielectric, (double)dr * dr, dmus[k], 1000, 500);
            lobe_ctx c = {.m = material(1, 1, 1, 0, dr, 0, 0), .v = BG_V3((float)sqrt(1 - dmus[k] * dmus[k]), 0, (float)dmus[k])};
            double e = hemisphere_polar(1024, 512, albedo_h, &c), e0 = hemisphere_polar(512, 256, albedo_h, &c);
            printf("  mu %.1f: %.4f|%.4f", dmus[k], ref, e);
            CHECK_NEAR(e, ref, 2 * (fabs(ref - ref0) + fabs(e - e0)) + 2e-5);
            if (k == 0) CHECK(e <= 1 + 2 * fabs(e - e0) + 2e-5, "white dielectric head on: E = %g > 1", e);
        }
        printf("\n");
    }
    lobe_ctx cg = {.m = material(1, 1, 1, 0, 0.1f, 0, 0), .v = BG_V3((float)sqrt(1 - 0.01), 0, 0.1f)};
    printf("  white dielectric, roughness 0.1, mu 0.1: E = %.3f (the model's energy gain at grazing views)\n",
           hemisphere_polar(2048, 512, albedo_h, &cg));
    // The uniform average E_avg = 2 int E(mu) mu dmu at roughness 1 (the loss Kulla & Conty 2017 compensate).
    double avg = 0;
    for (int k = 0; k < 64; k++) {
        double mu = (k + 0.5) / 64;
        avg += 2 * ref_albedo(1.0, mu, 600, 400) * mu / 64;
    }
    // The same from brdf_gltf.h over the half vector (coarser: 32 x 512 x 256).
    double avg_h = 0;
    for (int k = 0; k < 32; k++) {
        double mu = (k + 0.5) / 32;
        lobe_ctx c = {.m = material(1, 1, 1, 1, 1.0f, 0, 0), .v = BG_V3((float)sqrt(1 - mu * mu), 0, (float)mu)};
        avg_h += 2 * hemisphere_polar(512, 256, albedo_h, &c) * mu / 32;
    }
    printf("  roughness 1: hemispherical average E_avg = %.4f (brdf_gltf.h: %.4f), loss %.3f\n", avg, avg_h, 1 - avg);
    // Midpoint in mu with 64 vs 32 points: the two differ by the mu rule's error, O(1/32^2) of E's curvature.
    CHECK_NEAR(avg_h, avg, 2e-3);
}

static void test_reciprocity_and_fresnel(void)
{
    double worst = 0;
    for (int i = 0; i < 20000; i++) {
        bg_material m = material((float)rnd(), (float)rnd(), (float)rnd(), (float)rnd(), (float)(0.05 + 0.95 * rnd()),
                                 (float)(i % 2 ? rnd() : 0), (float)(360 * rnd()));
        bg_v3 l = dir(acos(rnd()), 2 * M_PI * rnd()), v = dir(acos(rnd()), 2 * M_PI * rnd());
        bg_v3 a = bg_eval(m, l, v), b = bg_eval(m, v, l);
        double da = fabs(a.x - b.x) + fabs(a.y - b.y) + fabs(a.z - b.z), s = fabs(a.x) + fabs(a.y) + fabs(a.z);
        worst = fmax(worst, da / (s + 1e-30));
    }
    printf("  reciprocity over 20000 random pairs: largest relative |f(l,v) - f(v,l)| = %.2g\n", worst);
    CHECK(worst < 1e-5, "f(l, v) != f(v, l): %g", worst); // only |v.h| vs |l.h| differ, by float rounding

    // Fresnel limits.
    for (float f0 = 0; f0 <= 1.0f; f0 += 0.125f) {
        CHECK(bg_schlick(f0, 1.0f) == f0, "F(1) = %g, F0 = %g", bg_schlick(f0, 1.0f), f0);
        CHECK(bg_schlick(f0, 0.0f) == 1.0f, "F(0) = %g", bg_schlick(f0, 0.0f));
    }
    // At l = v = n (v.h = 1): metal f = base D(n) / 4 (V = 1/4); dielectric 0.96 base / pi + 0.04 D(n) / 4.
    bg_v3 n = BG_V3(0, 0, 1);
    bg_material metal = material(0.9f, 0.5f, 0.2f, 1, 0.5f, 0, 0), diel = material(0.9f, 0.5f, 0.2f, 0, 0.5f, 0, 0);
    double dn = 1.0 / (M_PI * 0.0625); // 1 / (pi alpha^2), alpha = 0.5^2
    CHECK_REL(bg_eval(metal, n, n).x, 0.9 * dn / 4, 1e-6, 0);
    CHECK_REL(bg_eval(diel, n, n).y, 0.96 * 0.5 / M_PI + 0.04 * dn / 4, 1e-6, 0);
    // Grazing, mirror-symmetric about n: v.h = cos(theta) -> 0, so every Fresnel term -> 1: f -> D(n) V for any base.
    double th = M_PI / 2 - 1e-4;
    bg_v3 l = dir(th, 0), v = dir(th, M_PI);
    float at = bg_alpha_t(metal), ab = bg_alpha_b(metal), spec = bg_ggx_d(at, ab, n) * bg_ggx_v(at, ab, l, v);
    CHECK_REL(bg_eval(metal, l, v).z, spec, 1e-3, 0);      // (1 - F) ~ 5e-4 x 5 terms of the Schlick polynomial
    CHECK_REL(bg_eval(diel, l, v).z, spec, 1e-3, 0);       // the diffuse term (1 - F) base / pi vanishes with it
    printf("  Fresnel limits: F(1) = F0, F(0) = 1 exactly; f at normal and grazing incidence as the closed forms\n");
}

// ---- the sampler ------------------------------------------------------------------------------------------------
#define ZB 24
#define PB 48

static double pdf_at(const void *p, bg_v3 l)
{
    const lobe_ctx *c = p;
    return bg_pdf(c->m, l, c->v);
}

// Histogram of n samples over ZB x PB bins of equal solid angle (z = cos(theta) in [-1, 1], phi) against n x the
// pdf integrated over each bin (12 x 12 midpoint points per bin). Bins expecting fewer than 20 are pooled.
static void histogram_test(const char *what, bg_material m, bg_v3 v, int n)
{
    static double expect[ZB * PB];
    static int count[ZB * PB];
    lobe_ctx c = {.m = m, .v = v};
    memset(count, 0, sizeof count);
    double below = 0, total = 0;
    for (int bz = 0; bz < ZB; bz++)
        for (int bp = 0; bp < PB; bp++) {
            double s = 0;
            for (int i = 0; i < 12; i++)
                for (int j = 0; j < 12; j++) {
                    double z = -1 + 2.0 * (bz + (i + 0.5) / 12) / ZB, ph = 2 * M_PI * (bp + (j + 0.5) / 12) / PB;
                    s += pdf_at(&c, dir(acos(z), ph));
                }
            expect[bz * PB + bp] = s / 144 * (4 * M_PI / (ZB * PB)) * n;
            total += expect[bz * PB + bp];
            if (bz < ZB / 2) below += expect[bz * PB + bp];
        }
    int bad = 0, under = 0;
    for (int i = 0; i < n; i++) {
        bg_v3 l = bg_sample(m, v, (float)rnd(), (float)rnd(), (float)rnd());
        double len = sqrt(bg_dot(l, l));
        if (!(fabs(len - 1) < 1e-5)) {
            bad++;
            continue;
        }
        under += l.z < 0;
        double z = fmin(fmax(l.z / len, -1.0), 1.0), ph = atan2(l.y, l.x);
        if (ph < 0) ph += 2 * M_PI;
        int bz = (int)((z + 1) / 2 * ZB), bp = (int)(ph / (2 * M_PI) * PB);
        count[(bz < ZB ? bz : ZB - 1) * PB + (bp < PB ? bp : PB - 1)]++;
    }
    double chi2 = 0, pool_e = 0, pool_o = 0;
    int k = 0;
    for (int i = 0; i < ZB * PB; i++) {
        if (expect[i] < 20) {
            pool_e += expect[i], pool_o += count[i];
            continue;
        }
        chi2 += (count[i] - expect[i]) * (count[i] - expect[i]) / expect[i];
        k++;
    }
    if (pool_e > 0) chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e, k++;
    // chi-square with k - 1 degrees of freedom: mean k - 1, sd sqrt(2 (k - 1)); 5 sd.
    double limit = (k - 1) + 5 * sqrt(2.0 * (k - 1));
    printf("  %-44s chi2 %.0f for %d bins (limit %.0f); pdf mass %.5f, below the horizon %.4f (samples %.4f)\n", what, chi2,
           k, limit, total / n, below / n, (double)under / n);
    CHECK(bad == 0, "%s: %d samples not unit length", what, bad);
    CHECK(chi2 <= limit, "%s: histogram does not match the pdf (chi2 %g > %g)", what, chi2, limit);
    // The binned pdf's mass: 1 up to the per-bin midpoint error (the integral test below is the precise one).
    CHECK_NEAR(total / n, 1.0, 2e-3);
    // The fraction of samples below the horizon is a binomial count: 5 sd.
    double pb = below / n;
    CHECK_NEAR((double)under / n, pb, 5 * sqrt(pb * (1 - pb) / n) + 2e-3);
}

static void test_sampling(void)
{
    histogram_test("metal r 0.5, theta_v 30 deg", material(1, 1, 1, 1, 0.5f, 0, 0), dir(M_PI / 6, 0.4), 1000000);
    histogram_test("metal r 0.5, theta_v 75 deg", material(1, 1, 1, 1, 0.5f, 0, 0), dir(75 * M_PI / 180, 2.0), 1000000);
    histogram_test("metal r 1.0, theta_v 60 deg", material(1, 1, 1, 1, 1.0f, 0, 0), dir(M_PI / 3, 0), 1000000);
    histogram_test("metal r 0.5 anisotropy 0.7 at 30 deg", material(1, 1, 1, 1, 0.5f, 0.7f, 30), dir(M_PI / 4, 1.0), 1000000);
    histogram_test("dielectric base 0.8 r 0.4, theta_v 50 deg", material(0.8f, 0.8f, 0.8f, 0, 0.4f, 0, 0), dir(50 * M_PI / 180, 0), 1000000);
    histogram_test("half metal red r 0.6, theta_v 10 deg", material(0.9f, 0.2f, 0.1f, 0.5f, 0.6f, 0, 0), dir(0.17, 3.0), 1000000);

    // The pdf integrates to 1 over the sphere of directions (the specular lobe's reflections below the horizon
    // included): by quadrature at two resolutions.
    static const float cases[][4] = {{1, 0.3f, 0, 0}, {1, 0.6f, 0, 80}, {1, 1.0f, 0, 45}, {1, 0.4f, 0.8f, 20}, {0, 0.5f, 0, 70}};
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        lobe_ctx c = {.m = material(0.7f, 0.7f, 0.7f, cases[k][0], cases[k][1], cases[k][2], 10), .v = dir(cases[k][3] * M_PI / 180, 0.2)};
        double up = sphere_theta(2048, 1024, M_PI / 2, pdf_at, &c), up0 = sphere_theta(1024, 512, M_PI / 2, pdf_at, &c);
        double all, lo = 0, lo0 = 0;
        // below the horizon: theta in (pi/2, pi], by the same rule
        for (int i = 0; i < 2; i++) {
            int nth = i ? 1024 : 2048, nph = i ? 512 : 1024;
            double s = 0;
            for (int a = 0; a < nth; a++) {
                double th = M_PI / 2 + M_PI / 2 * (a + 0.5) / nth, w = sin(th) * (M_PI / 2 / nth) * 2 * M_PI / nph;
                for (int b = 0; b < nph; b++) s += w * pdf_at(&c, dir(th, 2 * M_PI * (b + 0.5) / nph));
            }
            if (i) lo0 = s;
            else lo = s;
        }
        all = up + lo;
        double err = fabs(up - up0) + fabs(lo - lo0);
        printf("  int pdf over the sphere (metallic %.0f r %.1f aniso %.1f, theta_v %2.0f deg): %.6f, below the horizon %.4f\n",
               cases[k][0], cases[k][1], cases[k][2], cases[k][3], all, lo);
        // The halving estimate misses part of the error where the lobe meets the horizon at grazing views
        // (theta_v 80 deg: 1.0001); 2e-4 covers it.
        CHECK_NEAR(all, 1.0, 2 * err + 2e-4);
    }
}

int main(void)
{
    test_normalisation();
    test_white_furnace();
    test_reciprocity_and_fresnel();
    test_sampling();
    return check_report();
}
