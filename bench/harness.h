// The benchmark harness: named suites over scenes and settings. Each measurement warms up, then runs N measured
// frames or dispatches and reports per-pass GPU time (timestamps) and wall time per submit as median, p95 and
// min, with peak memory; the run records device, driver, resolution, scene and git commit. One JSON file per
// run. It never asserts timings.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "chart.h"
#include "core/json.h"
#include "gpu/gpu.h"

typedef struct bench_stats {
    double median, p95, min, mean;
    int n;
} bench_stats;

typedef struct bench {
    gpu_context *ctx;
    json_writer *json;
    int frames, warmup;   // measured and warm-up iterations per measurement
    bool smoke;           // CI: tiny sizes and counts, checks that everything runs
    uint32_t width, height;
    const char *shared;   // ../shared/data or NULL
    int measurements;
    struct bench_chart_set *charts; // chart.h: points added by the suites, written at the end of the run
} bench;

// Sorts samples in place.
void bench_stats_of(double *samples, int n, bench_stats *out);
// A measurement: an object in the suite's "results" array. Call begin, any number of params/stats, then end.
void bench_begin(bench *b, const char *name);
void bench_param_str(bench *b, const char *key, const char *value);
void bench_param_num(bench *b, const char *key, double value);
void bench_stats_write(bench *b, const char *key, const bench_stats *s); // {"median":..,"p95":..,"min":..,"mean":..,"n":..}
void bench_samples(bench *b, const char *key, double *samples, int n);     // computes and writes stats
void bench_end(bench *b);
double bench_peak_rss_mib(void);
// A shared-data path or NULL when absent.
const char *bench_shared(const bench *b, const char *rel);

// Suites, listed once: name, function, description.
#define BENCH_SUITES(X) X(raster, bench_suite_raster, "foundation renderer: shadow, G-buffer, lighting passes per scene and size") \
    X(path, bench_suite_path, "path tracer: samples per second on the built-in scenes at two resolutions, unlimited bounces and direct light") \
    X(rt, bench_suite_rt, "ray casting: BVH build time and memory; closest/any-hit rays per second, coherent and incoherent, GPU vs C (1, 2 threads) vs Embree when built in") \
    X(rsm, bench_suite_rsm, "reflective shadow maps: gather cost against N, RSM size, resolution, low-res factor, with the error of each; stability") \
    X(sh, bench_suite_sh, "GPU SH projection: texels x coefficients per second against map size and order, lat-long and cube, vs the 2-thread C baseline") \
    X(prt, bench_suite_prt, "PRT: bake time and rays per second against vertex count, order and rays; frame cost per vertex and per pixel against order next to raster; cache size; error against time next to raster and the path tracer") \
    X(haar, bench_suite_haar, "Haar lighting on the GPU: lat-long -> cube, per-face transform and K-term selection (K = 1 %) by each rule against cube size and tile, vs the 1-thread C double twin")
#define X_DECL(name, fn, desc) void fn(bench *b);
BENCH_SUITES(X_DECL)
#undef X_DECL
