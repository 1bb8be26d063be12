// render --method path --target-error (src/passes/path_target.h, docs/model-selection.md): the predictor of the
// relative RMS error over the covered pixels, e_pred = sqrt(mean v) / mean |L|, against the error achieved against
// an independent reference (another seed, many more samples) on the built-in cornell-open under its sky, at two
// targets. Tolerances come from the noise of the quantities compared (no fixed fudge):
//  - the achieved error e_a is measured with the reference's noise removed (metrics_rel_rms_denoised, its standard
//    error sigma_ref), and is itself one draw of the test image's noise: its mean squared error mean d^2 has, for
//    Gaussian per-sample noise, Var = sum 2 v_i^2 / N^2, which gives sigma_draw = sd(mean d^2) / (2 e m^2) on e;
//  - the predictor's own standard error sigma_pred (path_predicted_error: Var(v_i) = 2 v_i^2 / (n - 1)).
// Checks: the predictor says the target is met (not capped); e_a <= E + Z sigma_a; |e_a - e_pred| <= Z sigma with
// sigma^2 = sigma_a^2 + sigma_pred^2; a tighter target takes more samples; and the coverage mask against the
// scene (the open box fills the middle of the frame: some pixels covered, some not). Z = 4.
// PATH_TARGET_CASE=bsdf-sun (ctest test_path_target_bsdf_sun) is the heavy-tailed case of docs/path.md: prt-object
// under its sky with its 0.53-degree sun, --strategy bsdf (the sun found by chance). Neither target is reachable within
// the cap of 1024 spp there, so the checks are: the rounds stop at the cap and say so (capped), the predictor did not
// claim the target (pred > E), and it still agrees with the achieved error within Z sd.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "image/metrics.h"
#include "passes/path_target.h"

#define Z 4.0
#define W 32
#define H 18

static gpu_context ctx;

// sigma_draw above, from the test image's own variance layer.
static double draw_sigma(const float *var, const uint8_t *mask, const image *ref, double e)
{
    double s2 = 0, sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < (size_t)W * H; i++) {
        if (!mask[i]) continue;
        for (int c = 0; c < 3; c++) s2 += 2.0 * var[3 * i + c] * var[3 * i + c], sum += fabs(ref->px[4 * i + c]);
        n += 3;
    }
    double m = sum / n;
    return sqrt(s2) / n / (2 * e * m * m);
}

int main(void)
{
    gpu_test_init(&ctx, false);
    scene s;
    image env;
    render_camera cam;
    uint8_t *mask = NULL;
    size_t covered = 0;
    const char *which = getenv("PATH_TARGET_CASE");
    bool bsdf_sun = which && !strcmp(which, "bsdf-sun");
    if (scene_builtin(bsdf_sun ? "prt-object" : "cornell-open", &s) ||
        envmap_open(bsdf_sun ? "sky" : "sky:sun=0,elev=50,azim=30", 128, &env) ||
        camera_from_scene(&s, -1, W, H, &cam) || path_coverage_mask(&s, &cam, &mask, &covered)) {
        CHECK(false, "setup failed");
        gpu_test_finish(&ctx);
        return check_report();
    }
    CHECK(covered > W * H / 4 && (bsdf_sun || covered < W * H), "coverage %zu of %d pixels", covered, W * H);

    // The reference: seed 1000, 2048 spp (its noise removed by the metric; sigma_ref says how well), MIS.
    path_settings set = {.bounces = PATH_BOUNCES_INFINITE, .seed = 1000, .env_scale = 1};
    path_tracer pt;
    image ref = {0};
    float *ref_var = NULL;
    double t0 = time_now_s();
    bool ok = !path_tracer_create(&ctx, &s, &env, &cam, &set, &pt);
    ok = ok && !path_tracer_add_samples(&ctx, &pt, 2048) && !path_tracer_read(&ctx, &pt, &ref, &ref_var);
    path_tracer_destroy(&ctx, &pt);
    CHECK(ok, "reference render failed");
    printf("reference: %s, %u x %u, 2048 spp, %.1f s\n", bsdf_sun ? "prt-object, sky with sun" : "cornell-open", W, H, time_now_s() - t0);
    if (bsdf_sun) set.strategy = PATH_STRATEGY_BSDF;

    const double targets[] = {0.10, 0.05};
    uint32_t spp_prev = 0;
    for (int k = 0; ok && k < 2; k++) {
        set.seed = 1 + k;
        path_target_result res;
        image img = {0};
        float *var = NULL;
        ok = !path_tracer_create(&ctx, &s, &env, &cam, &set, &pt);
        ok = ok && !path_trace_to_target(&ctx, &pt, mask, targets[k], 1024, &res) && !path_tracer_read(&ctx, &pt, &img, &var);
        path_tracer_destroy(&ctx, &pt);
        CHECK(ok, "target %.2f: render failed", targets[k]);
        if (!ok) break;
        double sig_pred, sig_ref;
        double pred = path_predicted_error(&img, var, mask, res.spp, &sig_pred);
        double ach = metrics_rel_rms_denoised(&img, &ref, ref_var, mask, &sig_ref);
        double sig_a = hypot(sig_ref, draw_sigma(var, mask, &ref, ach)), sig = hypot(sig_a, sig_pred);
        printf("target %.3f: %u spp in %u rounds, predicted %.4f (sd %.4f), achieved %.4f (sd %.4f)\n", targets[k], res.spp,
               res.rounds, pred, sig_pred, ach, sig_a);
        if (bsdf_sun) {
            CHECK(res.capped && res.spp == 1024 && pred > targets[k], "target %.2f: not capped (%u spp, predicted %.4f)", targets[k],
                  res.spp, pred);
        } else {
            CHECK(!res.capped && pred <= targets[k], "target %.2f: capped (%u spp, predicted %.4f)", targets[k], res.spp, pred);
            CHECK(ach <= targets[k] + Z * sig_a, "target %.2f: achieved %.4f > target + %g sd (%.4f)", targets[k], ach, Z, sig_a);
            CHECK(res.spp > spp_prev, "target %.2f: %u spp, not more than %u for the looser target", targets[k], res.spp, spp_prev);
        }
        CHECK(fabs(pred - res.predicted) <= 1e-12 * pred, "target %.2f: the result's prediction %.6f is the image's %.6f", targets[k],
              res.predicted, pred);
        CHECK(fabs(ach - pred) <= Z * sig, "target %.2f: achieved %.4f vs predicted %.4f, more than %g sd (%.4f)", targets[k], ach, pred,
              Z, sig);
        spp_prev = res.spp;
        image_free(&img);
        free(var);
    }

    // The predictor in closed form: every variance 0 -> 0; a black covered mean with noise -> +Inf; no pixel -> NaN.
    image flat = {0};
    float zero[3 * 4] = {0}, one[3 * 4] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    uint8_t none[4] = {0};
    if (!image_alloc(&flat, 2, 2, "flat")) {
        CHECK(path_predicted_error(&flat, zero, NULL, 8, NULL) == 0, "zero variance predicts 0");
        CHECK(isinf(path_predicted_error(&flat, one, NULL, 8, NULL)), "black mean with noise predicts +Inf");
        CHECK(isnan(path_predicted_error(&flat, one, none, 8, NULL)), "no selected pixel predicts NaN");
        for (int i = 0; i < 4; i++) flat.px[4 * i] = flat.px[4 * i + 1] = flat.px[4 * i + 2] = 2;
        // v = 1 everywhere, mean 2: e = sqrt(1) / 2.
        CHECK_NEAR(path_predicted_error(&flat, one, NULL, 8, NULL), 0.5, 1e-12);
        image_free(&flat);
    }
    image_free(&ref);
    free(ref_var);
    free(mask);
    image_free(&env);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
