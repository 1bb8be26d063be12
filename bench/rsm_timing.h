// The RSM suites' gather timing (suites rsm and rsm_clean): `warmup` (at least 1) untimed gathers, then up to
// `frames` timed ones, each its own submission (rsm_record_gather: the gather, the filter passes when on, the
// upsampling). Returns the wall times written to out[] (fewer than `frames` when a submission failed).
#pragma once
#include "passes/rsm.h"

int bench_rsm_gather_times(gpu_context *ctx, rsm_renderer *r, const render_camera *cam, const char *label, int warmup, int frames,
                           double *out);
