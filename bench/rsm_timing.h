// The RSM suites' gather timing (suites rsm, rsm_clean and rsm_vis): `warmup` (at least 1) untimed gathers, then up
// to `frames` timed ones, each its own submission (rsm_record_gather: the gather, the filter passes when on, the
// upsampling). Returns the wall times written to out[] (fewer than `frames` when a submission failed).
#pragma once
#include <stdbool.h>

#include "harness.h"
#include "passes/rsm.h"

int bench_rsm_gather_times(gpu_context *ctx, rsm_renderer *r, const render_camera *cam, const char *label, int warmup, int frames,
                           double *out);

// Two settings' gather times, submitted alternately (A, B, A, B ...) so that both see the same load (suites rsm_clean
// and rsm_vis): a renderer per setting, each rendering one whole frame first; then one untimed gather of each and
// 2 x b->frames timed ones of each. Writes into the open row the two statistics under keys[0] (A) and keys[1] (B) and
// "ratio_of_medians" (B / A), marks the row failed when a frame or a submission failed (its values null), and returns
// whether all went well, with the statistics in st[] and the count of each in *n.
bool bench_rsm_time_pair(bench *b, gpu_scene *gs, const gpu_environment *env, const render_camera *cam,
                         const rsm_settings *const set[2], const char *label, const char *const keys[2], bench_stats st[2], int *n);
