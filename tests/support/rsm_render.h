// One RSM frame for the RSM tests (test_rsm.c, test_rsm_filter.c): renders t's scene with settings s into *f and
// CHECKs creation, the frame and that it is finite. Header-only (static inline) because it CHECKs, and check.h's
// counters belong to the test's own translation unit.
#pragma once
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
