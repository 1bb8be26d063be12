// The shared glossy BRDF (src/scene/brdf.h): parameters from glTF materials, reciprocity, energy, the sampler
// against its pdf, and the Funk-Hecke coefficients of the Phong lobe that the PRT bake uses, all against
// quadrature.
#include <math.h>
#include <stdint.h>

#include "check.h"
#include "scene/brdf.h"
#include "scene/build.h"
#include "sh/sh.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) // splitmix64 -> [0, 1)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}
static vec3 rnd_dir(void)
{
    double z = 1 - 2 * rnd(), p = 2 * M_PI * rnd(), s = sqrt(fmax(0, 1 - z * z));
    return v3((float)(s * cos(p)), (float)(s * sin(p)), (float)z);
}

// Integral over the sphere of g(w) by the exact product rule (sh_quadrature) of n_theta x 2 n_theta points.
typedef double (*sphere_fn)(void *user, vec3 w);
static double integrate(int n_theta, sphere_fn g, void *user)
{
    sh_quadrature q;
    BN_CHECK(sh_quadrature_create(n_theta, 2 * n_theta, &q) == BN_OK);
    double s = 0;
    for (uint32_t i = 0; i < q.count; i++)
        s += q.weight_sr[i] * g(user, v3((float)q.dir[i][0], (float)q.dir[i][1], (float)q.dir[i][2]));
    sh_quadrature_destroy(&q);
    return s;
}

typedef struct albedo_ctx {
    const brdf_params *p;
    vec3 n, wo;
    int channel;
} albedo_ctx;
static double albedo_integrand(void *user, vec3 wi)
{
    albedo_ctx *a = user;
    float f[3];
    brdf_eval(a->p, a->n, wi, a->wo, f);
    return f[a->channel] * fmax(0, v3_dot(a->n, wi));
}
static double pdf_integrand(void *user, vec3 wi)
{
    albedo_ctx *a = user;
    return brdf_pdf(a->p, a->n, wi, a->wo);
}

typedef struct fh_ctx {
    double e;
    vec3 r;
    int l, m;
} fh_ctx;
static double fh_integrand(void *user, vec3 o)
{
    fh_ctx *c = user;
    double y[SH_MAX_COEFFS], d[3] = {o.x, o.y, o.z};
    sh_eval_d(c->l + 1, d, y);
    double t = v3_dot(c->r, o);
    double lobe = t > 0 ? (c->e + 2) / (2 * M_PI) * pow(t, c->e) : 0;
    return lobe * y[sh_index(c->l, c->m)];
}

int main(void)
{
    // Exponent mapping: e = 2 / roughness^4 - 2.
    CHECK_NEAR(brdf_exponent_from_roughness(1.0f), 0.0, 1e-6);
    CHECK_REL(brdf_exponent_from_roughness(0.5f), 30.0, 1e-5, 0);
    CHECK_REL(brdf_exponent_from_roughness(0.3f), 2.0 / pow(0.3, 4) - 2.0, 1e-5, 0);
    CHECK(brdf_exponent_from_roughness(0.0f) == BRDF_MAX_EXPONENT);
    CHECK(brdf_exponent_from_roughness(0.05f) == BRDF_MAX_EXPONENT);

    // Material parameters: dielectric F0 = 0.04, metals reflect their base colour, rho_d + rho_s <= 1.
    scene_material m = scene_material_diffuse("m", 1, 1, 1);
    float white[3] = {1, 1, 1}, red[3] = {0.9f, 0.1f, 0.05f};
    brdf_params p = brdf_from_material(&m, white);
    CHECK_NEAR(p.specular[0], 0.04, 1e-7);
    CHECK_NEAR(p.diffuse[1], 0.96, 1e-7);
    m.metallic = 1;
    p = brdf_from_material(&m, red);
    CHECK_NEAR(p.specular[0], 0.9, 1e-7);
    CHECK_NEAR(p.diffuse[0], 0.0, 0);
    double worst_sum = 0;
    for (int i = 0; i <= 10; i++) {
        m.metallic = (float)i / 10;
        p = brdf_from_material(&m, white);
        for (int c = 0; c < 3; c++) worst_sum = fmax(worst_sum, p.diffuse[c] + p.specular[c]);
    }
    CHECK(worst_sum <= 1.0 + 1e-6, "rho_d + rho_s = %g", worst_sum);

    // Reciprocity and the zero below the horizon.
    m.metallic = 0.3f, m.roughness = 0.4f;
    p = brdf_from_material(&m, red);
    double worst_recip = 0;
    int below_nonzero = 0;
    for (int i = 0; i < 2000; i++) {
        vec3 n = rnd_dir(), a = rnd_dir(), b = rnd_dir();
        float fab[3], fba[3];
        brdf_eval(&p, n, a, b, fab);
        brdf_eval(&p, n, b, a, fba);
        for (int c = 0; c < 3; c++) worst_recip = fmax(worst_recip, fabs(fab[c] - fba[c]) / fmax(1e-6, fabs(fab[c])));
        if ((v3_dot(n, a) <= 0 || v3_dot(n, b) <= 0) && (fab[0] != 0 || fab[1] != 0 || fab[2] != 0)) below_nonzero++;
    }
    CHECK(worst_recip < 1e-4, "reciprocity: relative difference %g", worst_recip);
    CHECK(below_nonzero == 0);

    // Energy: directional albedo = rho_d + rho_s at normal incidence, less at grazing incidence; the pdf integrates
    // to 1. Quadrature 96 x 192 on a lobe of exponent <= 30 is accurate to about 1e-5 (checked by doubling).
    double exps[] = {0.0, 1.0, 30.0};
    for (int k = 0; k < 3; k++) {
        brdf_params q = {{0.3f, 0.3f, 0.3f}, {0.6f, 0.6f, 0.6f}, (float)exps[k]};
        vec3 n = v3(0, 0, 1);
        albedo_ctx a = {&q, n, n, 0};
        double alb = integrate(96, albedo_integrand, &a);
        CHECK_NEAR(alb, 0.9, 2e-4);
        a.wo = v3_norm(v3(0.9f, 0, 0.3f));
        double alb_grazing = integrate(96, albedo_integrand, &a);
        CHECK(alb_grazing < 0.9, "e %g: grazing albedo %g", exps[k], alb_grazing);
        CHECK_NEAR(integrate(96, pdf_integrand, &a), 1.0, 2e-4);

        // The sampler draws from brdf_pdf: the estimator f cos / pdf of the albedo agrees with quadrature within
        // 4 standard errors (the sample variance is measured).
        int ns = 200000;
        double sum = 0, sum2 = 0;
        for (int i = 0; i < ns; i++) {
            vec3 wi;
            float pdf, f[3];
            double x = 0;
            if (brdf_sample(&q, n, a.wo, (float)rnd(), (float)rnd(), (float)rnd(), &wi, &pdf)) {
                brdf_eval(&q, n, wi, a.wo, f);
                x = f[0] * fmax(0, v3_dot(n, wi)) / pdf;
            }
            sum += x, sum2 += x * x;
        }
        double mean = sum / ns, se = sqrt(fmax(0, sum2 / ns - mean * mean) / ns);
        CHECK(fabs(mean - alb_grazing) <= 4 * se + 1e-5, "e %g: sampled albedo %g vs %g (se %g)", exps[k], mean, alb_grazing, se);
    }

    // phi_l = (e + 2) int_0^1 t^e P_l(t) dt: the recurrence against 200-node Gauss-Legendre on [0, 1].
    double nodes[200], weights[200];
    sh_gauss_legendre_d(200, nodes, weights);
    double es[] = {0, 1, 2.5, 7, 30, 245};
    double worst_phi = 0;
    for (int k = 0; k < 6; k++) {
        double phi[10];
        brdf_phong_zh(es[k], 10, phi);
        for (int l = 0; l < 10; l++) {
            double s = 0;
            for (int i = 0; i < 200; i++) {
                double t = 0.5 * (nodes[i] + 1);
                s += 0.5 * weights[i] * pow(t, es[k]) * sh_legendre_poly_d(l, t);
            }
            worst_phi = fmax(worst_phi, fabs((es[k] + 2) * s - phi[l]));
        }
        CHECK_NEAR(phi[0], (es[k] + 2) / (es[k] + 1), 1e-14);
        CHECK_NEAR(phi[1], 1.0, 1e-14);
    }
    CHECK(worst_phi < 1e-10, "phi_l against quadrature: %g", worst_phi);

    // Funk-Hecke: int lobe(r . o) Y_lm(o) do = phi_l Y_lm(r), on the sphere, for a few r, l, m.
    double worst_fh = 0;
    for (int i = 0; i < 6; i++) {
        fh_ctx c = {.e = 8, .r = rnd_dir(), .l = i % 5, .m = (i % 5) - i / 3};
        if (c.m < -c.l) c.m = -c.l;
        double phi[10], y[SH_MAX_COEFFS], d[3] = {c.r.x, c.r.y, c.r.z};
        brdf_phong_zh(c.e, 10, phi);
        sh_eval_d(c.l + 1, d, y);
        worst_fh = fmax(worst_fh, fabs(integrate(128, fh_integrand, &c) - phi[c.l] * y[sh_index(c.l, c.m)]));
    }
    CHECK(worst_fh < 2e-4, "Funk-Hecke: %g", worst_fh);
    return check_report();
}
