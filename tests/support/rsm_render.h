// One RSM frame for the RSM tests (test_rsm.c, test_rsm_filter.c): renders t's scene with settings s into *f and
// CHECKs creation, the frame and that it is finite. Header-only (static inline) because it CHECKs, and check.h's
// counters belong to the test's own translation unit.
#pragma once
#include <math.h>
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
