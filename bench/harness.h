// The benchmark harness: named suites over scenes and settings. Each measurement warms up, then runs N measured
// frames or dispatches and reports per-pass GPU time (timestamps) and wall time per submit as median, p95 and
// min over the finite samples (non-finite ones counted as "invalid"), with the peak resident memory of the work
// since the previous measurement; the run records device, driver, resolution, scene and git commit. A measurement
// that cannot be made is written as a row marked "failed" with its "error", its values null. One JSON file per
// run. It never asserts timings.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "chart.h"
#include "core/json.h"
#include "gpu/gpu.h"

typedef struct bench_stats {
    double median, p95, min, mean; // over the finite samples; NAN when there is none
    int n;                         // finite samples
    int invalid;                   // non-finite samples (NaN: a timestamp that was not written), left out
} bench_stats;

typedef struct bench {
    gpu_context *ctx;
    json_writer *json;
    int frames, warmup;   // measured and warm-up iterations per measurement
    bool smoke;           // CI: tiny sizes and counts, checks that everything runs
    uint32_t width, height;
    const char *shared;   // ../shared/data or NULL
    int measurements, failures;
    bool rss_per_measurement; // /proc/self/clear_refs resets the peak (Linux): peak_rss_mib per row, else per run
    struct bench_chart_set *charts; // chart.h: points added by the suites, written at the end of the run
} bench;

// Reorders samples in place: the finite ones first, sorted ascending; the non-finite ones after them, counted in
// out->invalid and left out of the statistics.
void bench_stats_of(double *samples, int n, bench_stats *out);
// A measurement: an object in the suite's "results" array. Call begin, any number of params/stats, then end.
void bench_begin(bench *b, const char *name);
void bench_param_str(bench *b, const char *key, const char *value);
void bench_param_num(bench *b, const char *key, double value);
// {"median":..,"p95":..,"min":..,"mean":..,"n":..,"invalid":..} (null where there is no finite sample)
void bench_stats_write(bench *b, const char *key, const bench_stats *s);
void bench_samples(bench *b, const char *key, double *samples, int n); // computes and writes stats
// Marks the measurement as failed: "failed": true and "failure": why (also printed, and counted in the run's
// "failed_measurements"). The suite writes its values as null (json_knumber writes NAN as null), never 0.
void bench_failed(bench *b, const char *why);
// Ends the measurement: writes "peak_rss_mib", the peak resident memory since the previous measurement ended (the
// work of this one, its set-up included), and resets the peak for the next.
void bench_end(bench *b);
double bench_peak_rss_mib(void); // of the process, since it started
// Fault injection for the tests (tests/cli_bench.sh): true when the environment variable BOUNCE_BENCH_FAULT lists
// `point` (comma-separated), so that the suite takes the path of a failed render or read-back at that point.
bool bench_fault(const char *point);
// A shared-data path or NULL when absent.
const char *bench_shared(const bench *b, const char *rel);

// Suites, listed once: name, function, description.
#define BENCH_SUITES(X) X(raster, bench_suite_raster, "foundation renderer: shadow, G-buffer, lighting passes per scene and size") \
    X(path, bench_suite_path, "path tracer: samples per second on the built-in scenes at two resolutions, unlimited bounces and direct light") \
    X(rt, bench_suite_rt, "ray casting: BVH build time and memory; closest/any-hit rays per second, coherent and incoherent, GPU vs C (1, 2 threads) vs Embree when built in") \
    X(rsm, bench_suite_rsm, "reflective shadow maps: gather cost against N, RSM size, resolution, low-res factor, with the error of each; stability") \
    X(sh, bench_suite_sh, "GPU SH projection: texels x coefficients per second against map size and order, lat-long and cube, vs the 2-thread C baseline") \
    X(prt, bench_suite_prt, "PRT: bake time and rays per second against vertex count, order and rays; frame cost per vertex and per pixel against order next to raster; cache size; error against time next to raster and the path tracer") \
    X(haar, bench_suite_haar, "Haar lighting on the GPU: lat-long -> cube, per-face transform and K-term selection (K = 1 %) by each rule against cube size and tile, vs the 1-thread C double twin") \
    X(prt_haar, bench_suite_prt_haar, "Haar PRT frame on prt-object under the sky with a sun (resample, transform, select, sparse products, draw) at K = 0.1 / 1 / 10 % and each rule, next to the SH order-8 per-vertex frame") \
    X(haar_accuracy, bench_suite_haar_accuracy, "SH orders 1..10 and Haar K = 6..6144 on prt-object under the sky with a sun against one path-traced reference: error against lighting terms, frame time and transport bytes per vertex") \
    X(rsm_clean, bench_suite_rsm_clean, "RSM clean images: pixel-level relative RMS error of the indirect layer against the converged one (every texel) on the built-in boxes, next to the gather time") \
    X(bases, bench_suite_bases, "issue 11 part 1: irradiance error of SH, Haar, ZH, SG (LS, NNLS) and piecewise constant against brute force on low, medium and high-frequency maps, per term count, with bytes and CPU projection time; SG and PC lighting on the GPU against the CPU") \
    X(bases_prt, bench_suite_bases_prt, "issue 11 part 2: shadowed PRT in SH, ZH, SG (NNLS, LS) and piecewise constant on prt-object (and the shared Suzanne) against the path tracer under a low, a medium and a high-frequency map, and on prt-object under the shared HDRs of part 1's classes: error against transport bytes per vertex, with frame time") \
    X(select, bench_suite_select, "issue 12: the PRT selector at targets 5, 2, 1 % on prt-object (and the shared Suzanne) under low, medium, sun-removed and sun-lit maps: predicted against achieved error, cost against SH order 10") \
    X(cpca, bench_suite_cpca, "issue 13: clustered PCA of PRT transport on prt-object (sun-less sky), diffuse order 5 and glossy order 3: error against the path tracer and the f32 PRT over bytes per vertex for n' = 0 (VQ), 1, 2, 4, 8, 16 at 16, 64 and 256 clusters, next to f32 and f16, with frame time") \
    X(adapt, bench_suite_adapt, "issue 12: adaptive subdivision of the PRT bake mesh against the uniform one at equal vertex count on prt-object and a box on a floor: shading error against a much finer bake, and the mesh-error predictor against it") \
    X(rsm_vis, bench_suite_rsm_vis, "issue 14: RSM indirect visibility (--visibility): the gather time with the march (both at K = 2, 3, 4, 8; rsm, screen) against the defaults without it, alternated, on the built-in boxes") \
    X(roofline, bench_suite_roofline, "issue 15: same-run FMA and bandwidth probes, then each main GPU kernel (SH lat-long and cube projection, Haar transform, PRT shading, RSM gather; BVH traversal, Haar bake, PRT bake direct and gather passes, counted from the C twin's walk of the same rays) as achieved FLOP/s and bytes/s from an analytic count, arithmetic intensity and the fraction of each probe; a roofline chart") \
    X(rsm_temporal, bench_suite_rsm_temporal, "issue 14: RSM temporal accumulation at the defaults on the built-in boxes: the indirect layer's relative RMS error against the converged one after 1, 4, 16, 32 frames (defaults, the filter relaxation off and at m0 4 and 16, fewer filter passes, flux sampling), and the temporal pass's cost per frame") \
    X(prt_memory, bench_suite_prt_memory, "issue 15: the peak resident memory of a whole bounce bake (the shared 1M-triangle MetalRoughSpheresNoTextures; smoke: prt-object) in a child process per bake, CPU, GPU and auto path, against transport + BVH + mesh") \
    X(rsm_lights, bench_suite_rsm_lights, "issue 14: RSM gather cost against the number of lights (1, 2, 4, 8, 16 spots on the built-in box): N per light with the pattern, or N in all spent by flux (--sampling flux), each with its error against the converged image") \
    X(bases_rotate, bench_suite_bases_rotate, "issue 11 part 6: the cost of turning the lighting per basis on the CPU: SH rotation, ZH axes, SG refit, and the turned map resampled and projected again (what PC and Haar must do)") \
    X(rsm_target, bench_suite_rsm_target, "issue 12: the RSM selector (--method rsm --target-error) on the built-in boxes at targets 5, 2, 1 %: chosen N and filter, predicted against achieved error of the indirect layer (against every texel), gather time, next to the fixed default N 224") \
    X(rsm_jitter, bench_suite_rsm_jitter, "issue 14: the RSM low-resolution grid jittered per frame under temporal accumulation against the fixed grid, on the built-in boxes: the indirect layer's relative RMS error against the converged one after 1, 4, 16, 32 frames") \
    X(haar_bake, bench_suite_haar_bake, "issue 10: the shadowed Haar transport bake on prt-object and cornell at R = 32 with the rows' Haar transform on the GPU against the CPU (double, 1 thread, the bake before the GPU transform; the default on a CPU device): whole bake, rays, transform and rows")
#define X_DECL(name, fn, desc) void fn(bench *b);
BENCH_SUITES(X_DECL)
#undef X_DECL
