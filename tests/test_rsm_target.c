// The RSM-error predictor and the choice of N (passes/rsm_select.h; docs/model-selection.md "RSM: the sample count"),
// with validation (and synchronization validation) on, on the built-in boxes (cornell, cornell-open) at 160 x 90,
// S 64 (the exhaustive reference stays affordable): the pilot's prediction e_p(N) against the achieved error of the
// clean-image metric (rsm_indirect_rel_rms against every texel at F = 1), and the selector's choices for 5, 2, 1 %.
//
// What is compared. For one image at rotation u, e_u^2 = (sum_i (x_i - c_i)^2 / m) / mu^2; over rotations its mean is
// E[e^2] = (B + V(N)) / mu^2, what the pilot predicts (B: the bias against the reference, from the pilot's own
// unbiased reference estimate; V: the noise). The achieved mean of e^2 over M random rotations has the standard error
// s_a = sd(e_k^2) / sqrt(M); the prediction has its own (rsm_predict_error's sd, times 2 e_p in e^2 units); the check is
// |mean e^2 - e_p^2| <= 3 sqrt(s_a^2 + s_p^2), in e^2 units.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gpu_test.h"
#include "passes/rsm_select.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"

static gpu_context ctx;
enum { W = 160, H = 90, M = 4 };

static rsm_settings defaults(void)
{
    return (rsm_settings){.width = W, .height = H, .rsm_size = 64, .samples = RSM_DEFAULT_SAMPLES, .r_max = RSM_DEFAULT_RMAX,
                          .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .store_indirect = true,
                          .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

// Mean and standard error of e^2 over M random rotations (and the image at rotation 0 when first is set) at N with
// the filter on or off. e_max: the largest single-image e.
typedef struct achieved {
    double mean_e2, se_e2, e0, e_max;
} achieved;

static bool measure(rsm_testbed *t, const rsm_frame *C, const rsm_choice *c, achieved *out)
{
    rsm_settings s = defaults();
    s.samples = c->samples, s.filter = c->filter ? RSM_FILTER_ATROUS : RSM_FILTER_NONE, s.lowres = c->lowres;
    if (c->r_max > 0) s.r_max = c->r_max;
    double e2[M + 1], sum = 0, ss = 0;
    out->e_max = 0;
    for (int k = 0; k <= M; k++) {
        s.rotation_turns = k ? (float)uniform() : 0.0f, s.jitter_turns = k ? (float)uniform() : 0.0f;
        rsm_frame f;
        if (!rsm_test_render(&ctx, t, &s, &f)) return false;
        double e = rsm_indirect_rel_rms(&f, C);
        rsm_frame_free(&f);
        e2[k] = e * e;
        out->e_max = fmax(out->e_max, e);
        if (k == 0) out->e0 = e;
        else sum += e2[k], ss += e2[k] * e2[k];
    }
    out->mean_e2 = sum / M;
    out->se_e2 = sqrt(fmax(ss / M - out->mean_e2 * out->mean_e2, 0) * M / (M - 1.0) / M);
    return true;
}

static void test_scene(const char *name)
{
    scene s;
    CHECK(scene_builtin(name, &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, W, H, W, 0.5) == BN_OK);
    rsm_settings conv = defaults();
    conv.samples = 0, conv.lowres = 1;
    rsm_frame C;
    rsm_pilot p;
    rsm_renderer r;
    rsm_settings d = defaults();
    bool ok = rsm_test_render(&ctx, &t, &conv, &C) && rsm_create(&ctx, &t.gs, &d, &r) == BN_OK;
    CHECK(ok, "converged frame and renderer");
    if (!ok) goto done;
    CHECK(rsm_pilot_run(&ctx, &r, &t.gs, &t.env, &t.cam, &p) == BN_OK);
    CHECK(r.settings.samples == RSM_DEFAULT_SAMPLES && r.filter_on, "the pilot restores the renderer's settings");
    rsm_destroy(&ctx, &r);
    printf("%s: pilot %u frames, %.0f ms, mean %.4g over %zu samples, exact at %zu (F_s %u)\n", name, p.frames, p.ms, p.mean, p.samples,
           p.sparse_samples, p.sparse_factor);
    for (int f = 0; f < 3; f++)
        printf("  family %d: var %.4g (N %u) %.4g (N %u), alpha %.3f, draw rel sd %.3f, bias^2 %.4g (sd %.2g)\n", f, p.part[f].var0,
               p.n0, p.part[f].var1, f == 2 ? p.n_ref : p.n1, p.part[f].alpha, p.part[f].draw_rel_sd, p.part[f].bias2, p.part[f].bias2_sd);
    CHECK(p.mean > 0 && p.has_filter && p.samples > 0);

    // Family 0: the defaults without the filter, 1: with it (both F 4, r_max 0.85), 2: the reference estimate's model.
    static const struct { uint32_t n; int family; } cases[] = {{32, 1}, {224, 1}, {256, 0}, {128, 2}};
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        int f = cases[k].family;
        rsm_choice c = {.samples = cases[k].n, .filter = f == 1, .lowres = f == 2 ? 1 : RSM_DEFAULT_LOWRES,
                        .r_max = f == 2 ? RSM_PILOT_REF_RMAX : 0, .family = f};
        achieved a;
        if (!measure(&t, &C, &c, &a)) break;
        double sd, e = rsm_predict_error(&p, c.samples, f, &sd), tol = 3 * hypot(a.se_e2, 2 * e * sd);
        printf("  N %4u family %d: predicted %.4f (sd %.4f); achieved rms over %d rotations %.4f (se of e^2 %.2g), rotation 0: %.4f\n",
               c.samples, f, e, sd, M, sqrt(a.mean_e2), a.se_e2, a.e0);
        CHECK(fabs(a.mean_e2 - e * e) <= tol, "%s N %u family %d: achieved e^2 %.4g, predicted %.4g, tolerance %.3g", name, c.samples, f,
              a.mean_e2, e * e, tol);
    }

    // The selector: for each target the chosen model's achieved error (RMS over rotations) is at most the target plus
    // 3 sd of the prediction and of the achieved mean; a tighter target never costs less.
    static const double targets[] = {0.05, 0.02, 0.01};
    double last_cost = 0;
    for (int k = 0; k < 3; k++) {
        rsm_choice ch;
        rsm_choose_model(&p, targets[k], -1, true, 64, RSM_DEFAULT_LOWRES, &ch);
        printf("  target %.2f: N %u filter %s F %u (family %d), predicted %.4f (sd %.4f, draw sd %.4f), cost %.1f, met %d\n", targets[k],
               ch.samples, ch.filter ? "atrous" : "none", ch.lowres, ch.family, ch.predicted, ch.predicted_sd, ch.draw_sd, ch.cost, ch.met);
        CHECK(ch.met && ch.cost >= last_cost);
        last_cost = ch.cost;
        if (ch.samples == 0) continue; // every texel at F = 1: the reference itself
        achieved a;
        if (!measure(&t, &C, &ch, &a)) break;
        double e = sqrt(a.mean_e2), tol = 3 * hypot(ch.predicted_sd, a.se_e2 / (2 * e));
        printf("    achieved rms %.4f (rotation 0: %.4f, largest %.4f)\n", e, a.e0, a.e_max);
        CHECK(e <= targets[k] + tol, "%s target %g: achieved %.4f, tolerance %.4f", name, targets[k], e, tol);
    }
done:
    rsm_frame_free(&C);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// The statistics on synthetic frames with a known answer, truth 1 everywhere: the unfiltered frames 1 + b_u + g_k, g
// of variance s^2 at N0 and s^2 / 4 at N1 = 4 N0 (alpha 1), the filtered ones 1 + b_u + b_f + g_k / 2, the reference
// estimate 1 + h_k (variance r^2): the pilot must recover var, alpha, mu and the squared biases b_u^2, (b_u + b_f)^2.
static double noise(double sd) { return sd * (uniform() - 0.5) * sqrt(12.0); }
static void test_stats(void)
{
    enum { P = 4000, R = 6 };
    float *x[5][R];
    uint8_t *mask = malloc(P);
    for (int j = 0; j < 5; j++)
        for (int k = 0; k < R; k++) x[j][k] = malloc(sizeof(float) * 4 * P);
    const double sigma = 0.2, bu = 0.04, bf = 0.05, sr = 0.3;
    for (int i = 0; i < P; i++) {
        mask[i] = i % 5 != 0;
        for (int c = 0; c < 4; c++)
            for (int k = 0; k < R; k++) {
                double g0 = noise(sigma), g1 = noise(0.5 * sigma);
                x[0][k][4 * i + c] = (float)(1 + bu + g0), x[1][k][4 * i + c] = (float)(1 + bu + g1);
                x[2][k][4 * i + c] = (float)(1 + bu + bf + 0.5 * g0), x[3][k][4 * i + c] = (float)(1 + bu + bf + 0.5 * g1);
                x[4][k][4 * i + c] = (float)(1 + noise(sr));
            }
    }
    // The exact reference (1) at every third covered pixel.
    float *exact = malloc(sizeof(float) * 4 * P);
    uint8_t *sparse = malloc(P);
    for (int i = 0; i < P; i++) {
        sparse[i] = mask[i] && i % 3 == 0;
        for (int c = 0; c < 4; c++) exact[4 * i + c] = 1.0f;
    }
    rsm_pilot p = {.n0 = 16, .n1 = 64, .n_ref = 32, .rotations = R};
    const float *const *u0 = (const float *const *)x[0], *const *u1 = (const float *const *)x[1];
    rsm_pilot_stats(u0, u1, (const float *const *)x[2], (const float *const *)x[3], (const float *const *)x[4], exact, sparse, P, mask, &p);
    printf("stats: samples %zu, mean %.5f, var0 %.5f var1 %.5f alpha %.3f, filtered var1 %.5f, ref var %.5f, bias^2 %.6f %.6f\n",
           p.samples, p.mean, p.part[0].var0, p.part[0].var1, p.part[0].alpha, p.part[1].var1, p.part[2].var1, p.part[0].bias2,
           p.part[1].bias2);
    // The variance's relative standard error over m samples is sqrt(2 / (m (R - 1))) (1.3 % here for a Gaussian,
    // less for the uniform noise used): 4 of those.
    double rel = 4 * sqrt(2.0 / (p.samples * (R - 1.0)));
    CHECK(p.samples == 3 * (P - P / 5));
    CHECK_NEAR(p.mean, 1.0, 4 * sr / sqrt((double)p.samples * R));
    CHECK_NEAR(p.part[0].var0, sigma * sigma, rel * sigma * sigma);
    CHECK_NEAR(p.part[0].var1, sigma * sigma / 4, rel * sigma * sigma / 4);
    CHECK_NEAR(p.part[0].alpha, 1.0, 2 * rel / log(4.0));
    CHECK_NEAR(p.part[1].var1, sigma * sigma / 16, rel * sigma * sigma / 16);
    CHECK_NEAR(p.part[2].var1, sr * sr, rel * sr * sr);
    // bias^2 = mean((x-bar - 1)^2 - s_x^2 / R) over the sparse samples, x-bar of variance v = s0^2 / R at most (N0, the
    // larger of the two estimates' noise); one sample's term has a variance of about 4 b^2 v + 2 v^2: 4 standard
    // errors of its mean over the samples.
    size_t n_sparse = 0;
    for (int i = 0; i < P; i++) n_sparse += sparse[i];
    CHECK(p.sparse_samples == 3 * n_sparse);
    double v = sigma * sigma / R;
    for (int f = 0; f < 2; f++) {
        double b = f ? bu + bf : bu;
        CHECK_NEAR(p.part[f].bias2, b * b, 4 * sqrt((4 * b * b * v + 2 * v * v) / p.sparse_samples));
    }
    // Family 2 (the reference estimate, unbiased): at most 4 of its own standard errors above 0.
    CHECK(p.part[2].bias2 <= 4 * p.part[2].bias2_sd, "%g (sd %g)", p.part[2].bias2, p.part[2].bias2_sd);
    // The prediction at N 256 = 4 N1 without the filter: (b_u^2 + var1 / 4^alpha) / mu^2.
    CHECK_NEAR(rsm_predict_error(&p, 256, 0, NULL), sqrt(p.part[0].bias2 + p.part[0].var1 * pow(0.25, p.part[0].alpha)) / p.mean, 1e-12);
    for (int j = 0; j < 5; j++)
        for (int k = 0; k < R; k++) free(x[j][k]);
    free(mask), free(exact), free(sparse);
}

int main(void)
{
    test_stats();
    gpu_test_init(&ctx, true);
    test_scene("cornell");
    test_scene("cornell-open");
    gpu_test_finish(&ctx);
    return check_report();
}
