// The bake's noise predictor and the ray ladder (prt/prt_noise.h, docs/model-selection.md "PRT: the bake's noise"),
// on the CPU twin of the bake (prt_cpu_bake: the GPU path's estimator, test_prt_bake holds the two equal).
// prt-object without subdivision, shadowed transport at order 6, lit by the sun-less sky's SH projection.
// Predicted: e_S from a bake at S rays and its partner (another jitter seed, S' rays, m = S / S'). Achieved: a bake's difference
// from a reference, the mean of two 2048-ray bakes (its own noise e_ref^2 = e_2048^2 / 2, predicted from that pair),
// as m_S^2 = mean (a sum_k (T_S - T_ref)_k L_k)^2 / mean|R|^2, whose expectation is e_S^2 + e_ref^2 (independent
// rays), so achieved = sqrt(m_S^2 - e_ref^2). Tolerance: both sides are means over V vertices; each one's sd comes
// from the spread of its own squares (prt_noise_error's sd, and the same formula here), combined in quadrature; the
// check is |expected - predicted| <= Z sd with Z = 4, where expected = sqrt((achieved_S^2 + achieved_S'^2) / (1 + m)),
// the estimator's exact expectation (prt_noise.h); for m = 1 that is the achieved noise itself, for m = 4 (the
// default's partner) predicted is an upper bound on achieved_S, at most sqrt((1 + m^2) / (1 + m)) x it, both
// checked. Then: the ladder's step from a measured point (prt_noise_step) and its rule, the 1/sqrt(S) extrapolation from 64 rays is not below
// the noise achieved at 256 (it is meant as an upper bound: stratification falls faster), the first rung's
// prediction from the pilot's fitted fall (prt_noise_fall: the 64-ray bake against its 64- and 16-ray partners)
// against what the 256-ray rung measures, the ladder's and the fall's arithmetic, and prt_select_model_noise's budget.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "check.h"
#include "image/envmap.h"
#include "prt/prt_noise.h"
#include "prt/prt_select.h"

#define Z 4.0
#define ORDER 6

static void bake(const prt_mesh *m, uint32_t rays, uint64_t seed, prt_data *out)
{
    prt_settings s;
    prt_settings_default(&s, PRT_SHADOWED);
    s.order = ORDER, s.rays = rays, s.seed = seed, s.max_edge_m = 0;
    *out = (prt_data){.mesh = *m};
    CHECK(prt_cpu_bake(m, &s, out) == BN_OK);
}

// m^2 of T against the reference transport ref (same layout), and its sd from the spread of the squares.
static double measured_sq(const prt_data *d, const float *ref, const sh_coeffs *l, double *sd)
{
    size_t nd = prt_diffuse_floats(ORDER, d->channels);
    double s2 = 0, s4 = 0, sum = 0;
    size_t n = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        double q = 0; // one vertex's three channels share its rays: one unit of the spread (prt_noise.h)
        for (int c = 0; c < 3; c++) {
            double x = 0, r = 0, a = d->mesh.albedo_exponent[4 * v + c];
            for (int k = 0; k < ORDER * ORDER; k++) {
                x += (d->diffuse[v * nd + k] - ref[v * nd + k]) * l->c[k][c];
                r += d->diffuse[v * nd + k] * l->c[k][c];
            }
            x *= a, q += x * x, sum += fabs(a * r);
        }
        s2 += q, s4 += q * q, n++;
    }
    double m = sum / (3.0 * n), mq = s2 / n;
    *sd = sqrt(fmax(s4 / n - mq * mq, 0) / n) / 3 / (m * m);
    return mq / 3 / (m * m);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    scene sc;
    CHECK(scene_builtin("prt-object", &sc) == BN_OK);
    prt_mesh mesh;
    CHECK(prt_mesh_build(&sc, 0, 0, &mesh) == BN_OK);
    CHECK(prt_mesh_derive(&sc, &mesh) == BN_OK);
    image env = {0};
    sh_coeffs light;
    CHECK(envmap_open("sky:sun=0", 128, &env) == BN_OK);
    CHECK(sh_project_latlong_d(ORDER, &env, "sky", &light) == BN_OK);
    printf("prt-object, %u bake vertices, shadowed order %d, sky:sun=0\n", mesh.vertex_count, ORDER);

    // The reference: the mean of two 2048-ray bakes with different seeds.
    prt_data r1, r2;
    bake(&mesh, 2048, 1001, &r1);
    bake(&mesh, 2048, prt_noise_partner_seed(1001), &r2);
    float *dref = NULL;
    CHECK(prt_noise_delta(&r1, &r2, "test", &dref) == BN_OK);
    double ref_sd, e2048 = prt_noise_error(&r1, dref, &light, &light, &ref_sd);
    size_t nd = prt_diffuse_floats(ORDER, r1.channels), total = (size_t)mesh.vertex_count * nd;
    float *ref = malloc(total * sizeof(float));
    for (size_t i = 0; i < total; i++) ref[i] = 0.5f * (r1.diffuse[i] + r2.diffuse[i]);
    double eref2 = e2048 * e2048 / 2;
    printf("reference: 2 x 2048 rays, e_2048 %.5f (sd %.2g), reference noise %.5f\n", e2048, ref_sd, sqrt(eref2));

    // The bakes at 16, 64 and 256 rays (seed 1) and their achieved noise against the reference.
    const uint32_t counts[] = {16, 64, 256};
    prt_data bk[3];
    double ach[3], asd[3];
    for (int i = 0; i < 3; i++) {
        bake(&mesh, counts[i], 1, &bk[i]);
        double msd, m2 = measured_sq(&bk[i], ref, &light, &msd);
        ach[i] = sqrt(fmax(m2 - eref2, 0));
        // sd of achieved from its square's: d sqrt(x) = dx / (2 sqrt(x)); the reference's noise term's own sd (as e^2/2)
        asd[i] = sqrt(msd * msd + pow(e2048 * ref_sd, 2)) / (2 * fmax(ach[i], 1e-12));
        printf("S = %4u: achieved %.5f (sd %.2g)\n", counts[i], ach[i], asd[i]);
    }
    // The partners (seed prt_noise_partner_seed(1)): 64 at 64 (m = 1, the pilot's, prt_noise_partner_rays(64)), 64
    // at 16 and 256 at 64 (m = 4, the default's, prt_noise_partner_rays(256)).
    const struct { int bake, partner; } cases[] = {{1, 1}, {1, 0}, {2, 1}};
    double predicted[3], sds[3], psds[3];
    for (int i = 0; i < 3; i++) {
        const prt_data *a = &bk[cases[i].bake];
        uint32_t sa = counts[cases[i].bake], sb = counts[cases[i].partner];
        double m = (double)sa / sb, psd;
        prt_data b;
        bake(&mesh, sb, prt_noise_partner_seed(1), &b);
        float *dn = NULL;
        CHECK(prt_noise_delta(a, &b, "test", &dn) == BN_OK);
        predicted[i] = prt_noise_error(a, dn, &light, &light, &psd);
        psds[i] = psd;
        // The exact identity: (1 + m) E[x^2] = Var R(S) + Var R(S'), i.e. predicted^2 (1 + m) against the achieved
        // squares of the bake and of the partner's ray count (the same seed's bake stands for the partner's: equal
        // in distribution). sd of the expectation by propagation; predicted's and the achieved ones' errors are
        // positively correlated (shared rays), so adding them in quadrature is conservative.
        double xa = ach[cases[i].bake], xb = ach[cases[i].partner], ex = sqrt((xa * xa + xb * xb) / (1 + m));
        double exsd = cases[i].bake == cases[i].partner ? asd[cases[i].bake] // one number twice: fully correlated
                                                        : sqrt(pow(xa * asd[cases[i].bake], 2) + pow(xb * asd[cases[i].partner], 2)) / ((1 + m) * ex);
        sds[i] = sqrt(psd * psd + exsd * exsd);
        double hi = sqrt((1 + m * m) / (1 + m)); // the bound's largest over-estimate (prt_noise.h: rho <= m)
        printf("S = %4u, partner %4u (m = %g): predicted %.5f (sd %.2g), expected from the achieved %.5f, predicted / achieved %.3f "
               "(bound: 1 .. %.3f)\n", sa, sb, m, predicted[i], psd, ex, predicted[i] / xa, hi);
        CHECK(fabs(ex - predicted[i]) <= Z * sds[i], "S %u / %u: |%.5f - %.5f| > %g x %.3g", sa, sb, ex, predicted[i], Z, sds[i]);
        // The upper bound: never below the achieved noise, and at most hi x it (each within Z of the combined sd).
        double bsd = sqrt(psd * psd + pow(asd[cases[i].bake], 2));
        CHECK(predicted[i] >= xa - Z * bsd, "S %u / %u: predicted %.5f below achieved %.5f", sa, sb, predicted[i], xa);
        CHECK(predicted[i] <= hi * xa + Z * sqrt(psd * psd + pow(hi * asd[cases[i].bake], 2)));
        // A lower order's lighting sees less of the noise (fewer noisy coefficients).
        sh_coeffs low = light;
        low.order = 2;
        CHECK(prt_noise_error(a, dn, &light, &low, NULL) < predicted[i]);
        if (i == 0) {
            // prt_select_model_noise: a target below the noise cannot be met; a loose one is, within the budget.
            prt_selection sel;
            prt_select_model_noise(a, dn, &light, predicted[0] * 0.5, false, &sel);
            CHECK(!sel.met && sel.noise > 0);
            prt_select_model_noise(a, dn, &light, 0.5, false, &sel);
            CHECK(sel.met && pow(sel.truncation * PRT_SELECT_MARGIN, 2) + pow(sel.noise, 2) <= 0.25);
            CHECK_NEAR(sel.predicted, sqrt(sel.truncation * sel.truncation + sel.noise * sel.noise), 1e-12);
        }
        free(dn);
        b.mesh = (prt_mesh){0};
        prt_data_free(&b);
    }
    // The 1/sqrt(S) extrapolation from the 64-ray pilot (its exact partner) is meant as an upper bound at 256.
    double extrap = predicted[0] * 0.5;
    printf("64 -> 256 extrapolated %.5f, achieved at 256 %.5f (ratio %.3f)\n", extrap, ach[2], ach[2] / extrap);
    CHECK(ach[2] <= extrap + Z * sds[0] * 0.5 + Z * asd[2]);
    // The 1/sqrt(S) bound from a measured point (why prt_noise_step goes one rung at a time rather than to the rung the
    // bound names): the quarter-rays partner's bound at 64 rays, e_64, names 256 rays for a budget of e_64 / 2, and
    // the bound measured there the same way (its partner at 64) is within that budget, well below it: both carry the
    // partner's over-estimate (1.30x, above), so their ratio is the noise's own fall, faster than 1/sqrt(S).
    // Tolerance: Z of the two predictions' sds in quadrature (independent bakes).
    bool step_met;
    CHECK(prt_noise_rays(predicted[1], 64, 1, predicted[1] * 0.5, &step_met) == 256 && step_met);
    printf("step 64 -> 256 from the measured bound %.5f: budget %.5f, measured there %.5f (ratio %.3f)\n", predicted[1],
           predicted[1] * 0.5, predicted[2], predicted[2] / (predicted[1] * 0.5));
    CHECK(predicted[2] <= predicted[1] * 0.5 + Z * sqrt(pow(sds[1] * 0.5, 2) + pow(sds[2], 2)));
    // The first rung's prediction (prt_model_rays): the fall alpha from the pilot's two partners (64 rays against 64:
    // predicted[0]; against 16: predicted[1]) predicts what the 256-ray rung measures against its 64-ray partner,
    // predicted[1] (64 / 256)^(alpha / 2); measured there: predicted[2]. Tolerance: Z of the prediction's sd (each
    // input moved by its own sd, in quadrature: their errors correlate positively through the shared pilot, which
    // cancels in their ratio, so this over-states it) and the measurement's, in quadrature.
    {
        double alpha = prt_noise_fall(predicted[0], predicted[1], 4), p256 = predicted[1] * pow(0.25, alpha / 2);
        double d0 = predicted[1] * pow(0.25, prt_noise_fall(predicted[0] + psds[0], predicted[1], 4) / 2) - p256;
        double d1 = (predicted[1] + psds[1]) * pow(0.25, prt_noise_fall(predicted[0], predicted[1] + psds[1], 4) / 2) - p256;
        double psd = sqrt(d0 * d0 + d1 * d1 + psds[2] * psds[2]);
        printf("the pilot's fall: alpha %.3f; 256 rays predicted to measure %.5f, measured %.5f (ratio %.3f, sd %.2g); the 1/sqrt(S) "
               "bound from the same point %.5f\n", alpha, p256, predicted[2], predicted[2] / p256, psd, predicted[1] * 0.5);
        CHECK(alpha > 1 && alpha < 2, "alpha %.3f: prt-object's visibility edges fall as about S^-1.5", alpha);
        CHECK(fabs(p256 - predicted[2]) <= Z * psd, "|%.5f - %.5f| > %g x %.2g", p256, predicted[2], Z, psd);
        bool fm;
        CHECK(prt_noise_rays(predicted[1], 64, alpha, p256 * 1.01, &fm) == 256 && fm); // the rung it names
    }
    // Its rule on the 64-ray bake and its 16-ray partner (e_64 = 0.064 measured): at E = 0.04 the noise alone keeps
    // the target (the selection misses, its share 0.02 < e_64, and an order's truncation is within E sqrt(3/4) / 1.3 =
    // 0.027: checked, the premise): one rung up, 128; at E = 0.5 the selection meets it: none;
    // at E = 0.002 no order's truncation meets E sqrt(3/4) (checked): none (more rays would not make it).
    {
        prt_data b;
        bake(&mesh, 16, prt_noise_partner_seed(1), &b);
        float *dn = NULL;
        CHECK(prt_noise_delta(&bk[1], &b, "test", &dn) == BN_OK);
        const double targets[] = {0.04, 0.5, 0.002};
        for (int i = 0; i < 3; i++) {
            prt_selection sel;
            prt_select_model_noise(&bk[1], dn, &light, targets[i], true, &sel);
            double e;
            bool m2;
            uint32_t next = prt_noise_step(&bk[1], dn, &light, targets[i], true, &sel, &e, &m2);
            printf("step at E = %g: selection %s (order %d), measured noise %.5f, next rung %u\n", targets[i], sel.met ? "met" : "not met",
                   sel.order, e, next);
            CHECK_NEAR(e, predicted[1], 1e-12);
            prt_selection trunc;
            prt_select_model(&bk[1], &light, targets[i] * sqrt(1 - PRT_NOISE_SHARE * PRT_NOISE_SHARE), true, &trunc);
            CHECK(i == 1 || (trunc.met == (i == 0) && !sel.met), "E %g: the premise (truncation met %d, selection met %d)", targets[i],
                  trunc.met, sel.met);
            CHECK(next == (i == 0 ? 128u : 0u) && m2, "E %g: next %u", targets[i], next); // one rung up
            if (i == 0) { // the same bake taken as the top rung's: no rung left, said (*met false)
                prt_data top = bk[1];
                top.settings.rays = PRT_NOISE_LADDER_MAX;
                CHECK(prt_noise_step(&top, dn, &light, targets[i], true, &sel, &e, &m2) == 0 && !m2);
            }
        }
        free(dn);
        b.mesh = (prt_mesh){0};
        prt_data_free(&b);
    }
    CHECK(prt_noise_partner_rays(1024) == 256 && prt_noise_partner_rays(256) == 64 && prt_noise_partner_rays(128) == 64 &&
          prt_noise_partner_rays(64) == 64 && prt_noise_partner_rays(32) == 32);
    for (int i = 0; i < 3; i++) bk[i].mesh = (prt_mesh){0}, prt_data_free(&bk[i]);

    // The ladder's arithmetic.
    bool met;
    CHECK(prt_noise_rays(0.04, 64, 1, 0.01, &met) == 1024 && met); // sqrt(64 / S) <= 1/4
    CHECK(prt_noise_rays(0.04, 64, 1.5, 0.01, &met) == 512 && met); // (64 / S)^0.75 <= 1/4: S >= 406
    CHECK(prt_noise_rays(0.04, 64, 1, 0.04, &met) == 64 && met);
    CHECK(prt_noise_rays(0.04, 64, 1, 0.001, &met) == PRT_NOISE_LADDER_MAX && !met);
    CHECK(prt_noise_rays(NAN, 64, 1, 0.01, &met) == 64 && met);
    // The fall's arithmetic: (1 + m) r^2 - 1 = m^alpha; clamped to [1, 2]; 1 when it cannot be read.
    CHECK_NEAR(prt_noise_fall(0.01, 0.01 * sqrt((1 + pow(4, 1.5)) / 5), 4), 1.5, 1e-12);
    CHECK(prt_noise_fall(0.01, 0.01, 4) == 1 && prt_noise_fall(0.01, 0.005, 4) == 1 && prt_noise_fall(0.01, 0.1, 4) == 2);
    CHECK(prt_noise_fall(0, 0.01, 4) == 1 && prt_noise_fall(NAN, 0.01, 4) == 1);
    CHECK(prt_noise_partner_seed(1) != 1 && prt_noise_partner_seed(prt_noise_partner_seed(7)) == 7);
    prt_data other = {0};
    float *bad = NULL;
    other.mesh.vertex_count = mesh.vertex_count + 1;
    other.channels = r1.channels, other.settings.order = ORDER, other.diffuse = ref;
    CHECK(prt_noise_delta(&r1, &other, "test", &bad) == BN_EINPUT && !bad);

    free(ref), free(dref);
    r2.mesh = (prt_mesh){0};
    prt_data_free(&r1), prt_data_free(&r2);
    image_free(&env);
    scene_free(&sc);
    return check_report();
}
