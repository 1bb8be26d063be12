// render --method prt --target-error (src/prt/prt_select.h, docs/model-selection.md "PRT: the SH order"): the
// predicted SH truncation error against the error measured against the path tracer (--bounces 0: what shadowed
// transport is) on prt-object, under a low-frequency map (the sun-less sky) and a sun-lit one (the sky with its sun).
// The measured error at order n is m_n (relative RMS over the covered pixels, the reference's noise removed, sd s_n);
// it holds the truncation and everything else (bake noise, interpolation between vertices, the tail beyond order 10),
// whose size is the floor f = m_10. The model is m_n^2 = p_n^2 + f^2 (the two are uncorrelated), so the predictor
// is checked on p_n against t_n = sqrt(max(m_n^2 - f^2, 0)) where truncation dominates (p_n > 2 f).
// Tolerance: a selector is useful when the order it picks is right within one order, so the check is the selection
// itself: for each target E in {5 %, 2 %} the chosen order n must meet sqrt(E^2 + f^2) + Z s_n, or else order n + 1
// must (at most one order short). Where the predictor says no order below 10 meets E (the sun), order 9's measured
// error must indeed be above E (the predictor may not give up on a map that order 9 represents). The ratio t_n / p_n
// and the exact in-band error (this orientation, what the predictor averages over rotations) are printed for
// docs/model-selection.md. Z = 3.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "gpu_test.h"
#include "image/envmap.h"
#include "image/metrics.h"
#include "passes/path_target.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"
#include "support/prt_image.h"
#include "prt/prt_select.h"

#define Z 3.0
#define W 96
#define H 54

static gpu_context ctx;

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    gpu_test_init(&ctx, false);
    scene sc;
    render_camera cam;
    uint8_t *mask = NULL;
    size_t covered;
    CHECK(scene_builtin("prt-object", &sc) == BN_OK);
    CHECK(camera_from_scene(&sc, -1, W, H, &cam) == BN_OK);
    CHECK(path_coverage_mask(&sc, &cam, &mask, &covered) == BN_OK);
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = PRT_MAX_ORDER;
    prt_data d = {0};
    CHECK(prt_bake_scene(&ctx, &sc, &st, &(prt_bake_desc){.quiet = true}, &d, NULL) == BN_OK);
    const char *maps[] = {"sky:sun=0", "sky"};
    const double targets[] = {0.05, 0.02};
    for (int m = 0; m < 2; m++) {
        image env = {0}, ref = {0};
        float *var = NULL;
        CHECK(envmap_open(maps[m], 256, &env) == BN_OK);
        path_tracer pt;
        CHECK(path_tracer_create(&ctx, &sc, &env, &cam, &(path_settings){.bounces = 0, .seed = 7, .env_scale = 1}, &pt) == BN_OK);
        CHECK(path_tracer_add_samples(&ctx, &pt, 256) == BN_OK);
        CHECK(path_tracer_read(&ctx, &pt, &ref, &var) == BN_OK);
        path_tracer_destroy(&ctx, &pt);
        gpu_environment genv;
        sh_coeffs full, used;
        CHECK(gpu_environment_create(&ctx, &env, 1.0f, &genv) == BN_OK);
        CHECK(prt_lighting_project(&ctx, &genv, PRT_MAX_ORDER, &full) == BN_OK);
        gpu_environment_destroy(&ctx, &genv);
        double meas[PRT_MAX_ORDER + 1], sd[PRT_MAX_ORDER + 1], pred[PRT_MAX_ORDER + 1], exact[PRT_MAX_ORDER + 1];
        for (int n = PRT_MAX_ORDER; n >= 1; n--) {
            image img;
            prt_test_image(&ctx, &sc, &env, &cam, &d, n, PRT_SHADING_VERTEX, &img);
            meas[n] = metrics_rel_rms_denoised(&img, &ref, var, mask, &sd[n]);
            used = full, used.order = n;
            pred[n] = prt_truncation_error(&d, &full, &used, &exact[n]);
            image_free(&img);
        }
        double f = meas[PRT_MAX_ORDER];
        printf("%s: floor (order 10) %.4f +- %.4f\n", maps[m], f, sd[PRT_MAX_ORDER]);
        for (int n = 1; n <= PRT_MAX_ORDER; n++) {
            double t = sqrt(fmax(meas[n] * meas[n] - f * f, 0));
            printf("  order %2d: measured %.4f +- %.4f, truncation part %.4f, predicted %.4f (exact in-band %.4f), part / "
                   "predicted %s%.2f\n", n, meas[n], sd[n], t, pred[n], exact[n], pred[n] > 2 * f ? "" : "(floor) ",
                   pred[n] > 0 ? t / pred[n] : NAN);
            CHECK(isfinite(meas[n]) && isfinite(pred[n]), "%s order %d: not finite", maps[m], n);
        }
        for (int k = 0; k < 2; k++) {
            double p;
            bool met;
            int n = prt_select_order(&d, &full, targets[k], &p, &met);
            double bound = hypot(targets[k], f);
            printf("  target %.2f: order %d%s, predicted %.4f, measured %.4f (bound %.4f)\n", targets[k], n, met ? "" : " (not met)", p,
                   meas[n], bound);
            if (met)
                CHECK(meas[n] <= bound + Z * sd[n] || (n < PRT_MAX_ORDER && meas[n + 1] <= bound + Z * sd[n + 1]),
                      "%s target %.2f: order %d measures %.4f, order %d %.4f, above %.4f", maps[m], targets[k], n, meas[n], n + 1,
                      meas[n < PRT_MAX_ORDER ? n + 1 : n], bound);
            else
                CHECK(meas[PRT_MAX_ORDER - 1] > targets[k] - Z * sd[PRT_MAX_ORDER - 1], "%s target %.2f: gave up, but order 9 measures %.4f",
                      maps[m], targets[k], meas[PRT_MAX_ORDER - 1]);
        }
        image_free(&env);
        image_free(&ref);
        free(var);
    }
    // No light: nothing to predict, order 1 (every order renders black), not claimed as met.
    sh_coeffs dark;
    sh_coeffs_zero(&dark, PRT_MAX_ORDER);
    double p;
    bool met = true;
    int n_dark = prt_select_order(&d, &dark, 0.05, &p, &met);
    CHECK(n_dark == 1 && !met && isnan(p), "no light: order %d, met %d, predicted %g", n_dark, met, p);
    prt_data_free(&d);
    free(mask);
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
