// One RSM frame for the RSM tests (test_rsm.c, test_rsm_filter.c): renders t's scene with settings s into *f and
// CHECKs creation, the frame and that it is finite. Header-only (static inline) because it CHECKs, and check.h's
// counters belong to the test's own translation unit.
#pragma once
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "support/rsm_eval.h"

static inline bool rsm_test_render(gpu_context *ctx, rsm_testbed *t, const rsm_settings *s, rsm_frame *f)
{
    rsm_renderer r;
    memset(f, 0, sizeof *f);
    if (rsm_create(ctx, &t->gs, s, &r) != BN_OK) {
        CHECK(false, "rsm_create");
        return false;
    }
    bool ok = rsm_frame_render(ctx, &r, &t->gs, &t->env, &t->cam, f) == BN_OK;
    rsm_destroy(ctx, &r);
    CHECK(ok, "frame");
    if (ok) CHECK(rsm_frame_nonfinite(f) == 0, "%u non-finite values", rsm_frame_nonfinite(f));
    return ok;
}

// The random error of a sampled frame, as a fraction of its mean: the per-pixel standard deviation of the indirect
// light over K frames at random pattern rotations (uniform() in [0, 1)), root-mean-square over the pixels that see
// geometry in frame a, over a's mean. The flicker bounds of the stability tests allow for it. -1: a render failed.
static inline double rsm_rotation_sigma(gpu_context *ctx, rsm_testbed *t, const rsm_settings *rs, const rsm_frame *a, int K,
                                        double (*uniform)(void))
{
    size_t npx = (size_t)rs->width * rs->height;
    double *s1 = calloc(npx * 3, sizeof(double)), *s2 = calloc(npx * 3, sizeof(double));
    for (int k = 0; k < K; k++) {
        rsm_settings rk = *rs;
        rk.rotation_turns = (float)uniform();
        rsm_frame f;
        if (!rsm_test_render(ctx, t, &rk, &f)) {
            free(s1), free(s2);
            return -1;
        }
        for (size_t i = 0; i < npx * 3; i++) {
            double v = f.indirect[4 * (i / 3) + i % 3];
            s1[i] += v, s2[i] += v * v;
        }
        rsm_frame_free(&f);
    }
    double var = 0, mean = 0;
    size_t cnt = 0;
    for (size_t i = 0; i < npx * 3; i++) {
        if (a->position[4 * (i / 3) + 3] == 0 || a->albedo[4 * (i / 3) + 3] == 0) continue;
        double m = s1[i] / K;
        var += fmax(0, s2[i] / K - m * m) * K / (K - 1), mean += a->indirect[4 * (i / 3) + i % 3], cnt++;
    }
    free(s1), free(s2);
    return cnt ? sqrt(var / cnt) / (mean / cnt) : 0;
}

// sigma(t, rs, a, arg): the random error of frames at settings rs, as a fraction of their mean (a: the frame at rs,
// for its pixel mask); -1 when a render failed.
typedef double (*rsm_sigma_fn)(rsm_testbed *t, const rsm_settings *rs, const rsm_frame *a, void *arg);

// The flicker bound of the stability tests (test_rsm.c's test_flicker derives it): light 0 of s (t's scene) turns by
// 0.25 degrees; on the static pixels the indirect image at settings rs changes by at most the change d of its
// exhaustive twin (samples 0: no sampling) plus sqrt 2 times its random error sigma (two frames' random errors at most
// independent), plus 25 % for the map's re-rasterisation: CHECKs flicker <= 1.25 sqrt(d^2 + 2 sigma^2) and prints the
// numbers after `what`. The light is restored. Returns false when a render failed.
static inline bool rsm_check_flicker(gpu_context *ctx, rsm_testbed *t, scene *s, const rsm_settings *rs, rsm_sigma_fn sigma_of,
                                     void *arg, const char *what)
{
    const float step = (float)(0.25 * M_PI / 180);
    scene_light saved = s->lights[0];
    rsm_settings ex = *rs;
    ex.samples = 0;
    rsm_frame a = {0}, b = {0}, ea = {0}, eb = {0};
    double sigma = -1;
    bool ok = rsm_test_render(ctx, t, rs, &a) && rsm_test_render(ctx, t, &ex, &ea) && (sigma = sigma_of(t, rs, &a, arg)) >= 0;
    if (ok) {
        rsm_turn_light(&s->lights[0], 0, step);
        ok = rsm_test_render(ctx, t, rs, &b) && rsm_test_render(ctx, t, &ex, &eb);
    }
    if (ok) {
        double fl = rsm_flicker(&a, &b), true_change = rsm_flicker(&ea, &eb);
        double bound = 1.25 * sqrt(true_change * true_change + 2 * sigma * sigma);
        printf("flicker, %s: %.4f per 0.25 degree step; exhaustive change %.4f, random error sigma %.4f, bound %.4f\n", what, fl,
               true_change, sigma, bound);
        CHECK(fl <= bound, "%s: %g > %g", what, fl, bound);
    }
    rsm_frame_free(&a), rsm_frame_free(&b), rsm_frame_free(&ea), rsm_frame_free(&eb);
    s->lights[0] = saved;
    return ok;
}
