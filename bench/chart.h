// Charts of a benchmark run: suites add (x, y) points to named series of the charts listed below; at the end of the
// run the harness writes each chart that got points as an SVG next to the run's JSON (`<run>-<chart>.svg`), log-log,
// one polyline per series in the order its points came. The data of every point is also in the JSON.
#pragma once

struct bench;

// Charts, listed once: id, file suffix, title, x axis, y axis.
#define BENCH_CHARTS(X)                                                                                                \
    X(RSM_ERROR_TIME, "rsm-error-time", "RSM: error of the indirect light against gather time",                     \
      "gather wall time per frame (ms, median)", "relative L1 error against the one-bounce reference")              \
    X(PRT_ERROR_TIME, "prt-error-time", "Environment light on prt-object (sun-less sky): error against time",        \
      "wall time (ms): medians of runs after a warm-up; the legend says what each run includes",                 \
      "relative RMS error against the path tracer (its noise removed)")                                          \
    X(HAAR_ERROR_TERMS, "haar-error-terms", "prt-object under the sky with a sun: error against lighting terms",   \
      "lighting terms (SH: order^2; Haar: K)", "relative RMS error against the path tracer (its noise removed)")  \
    X(HAAR_ERROR_TIME, "haar-error-time", "prt-object under the sky with a sun: error against frame time",         \
      "wall time per frame (ms, median after a warm-up); the legend says what the frame does",                   \
      "relative RMS error against the path tracer (its noise removed)")                                          \
    X(HAAR_ERROR_BYTES, "haar-error-bytes", "prt-object under the sky with a sun: error against transport size",   \
      "transport bytes per vertex (SH: order^2 x 4 x channels; Haar: the stored row, every K)",                  \
      "relative RMS error against the path tracer (its noise removed)") \
    X(BASES_LOW_TERMS, "bases-low-terms", "Irradiance, low-frequency maps: error against terms",                \
      "terms K (SH: L^2; Haar: kept; ZH, SG: lobes; PC: 6 n^2 texels)", "irradiance relative L2 error (class mean)") \
    X(BASES_LOW_BYTES, "bases-low-bytes", "Irradiance, low-frequency maps: error against bytes",                \
      "bytes of the RGB lighting vector (floats; Haar: index + RGB per kept term)", "irradiance relative L2 error (class mean)") \
    X(BASES_LOW_TIME, "bases-low-time", "Irradiance, low-frequency maps: error against projection time",        \
      "CPU projection time, double, ms (median; loaded machine)", "irradiance relative L2 error (class mean)") \
    X(BASES_MEDIUM_TERMS, "bases-medium-terms", "Irradiance, medium-frequency maps: error against terms",                \
      "terms K (SH: L^2; Haar: kept; ZH, SG: lobes; PC: 6 n^2 texels)", "irradiance relative L2 error (class mean)") \
    X(BASES_MEDIUM_BYTES, "bases-medium-bytes", "Irradiance, medium-frequency maps: error against bytes",                \
      "bytes of the RGB lighting vector (floats; Haar: index + RGB per kept term)", "irradiance relative L2 error (class mean)") \
    X(BASES_MEDIUM_TIME, "bases-medium-time", "Irradiance, medium-frequency maps: error against projection time",        \
      "CPU projection time, double, ms (median; loaded machine)", "irradiance relative L2 error (class mean)") \
    X(BASES_HIGH_TERMS, "bases-high-terms", "Irradiance, high-frequency maps: error against terms",                \
      "terms K (SH: L^2; Haar: kept; ZH, SG: lobes; PC: 6 n^2 texels)", "irradiance relative L2 error (class mean)") \
    X(BASES_HIGH_BYTES, "bases-high-bytes", "Irradiance, high-frequency maps: error against bytes",                \
      "bytes of the RGB lighting vector (floats; Haar: index + RGB per kept term)", "irradiance relative L2 error (class mean)") \
    X(BASES_HIGH_TIME, "bases-high-time", "Irradiance, high-frequency maps: error against projection time",        \
      "CPU projection time, double, ms (median; loaded machine)", "irradiance relative L2 error (class mean)") \
    X(BASES_PRT_LOW_BYTES, "bases-prt-low-bytes", "Shadowed PRT, sun-less sky: error against transport size",       \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (its noise removed)") \
    X(BASES_PRT_MEDIUM_BYTES, "bases-prt-medium-bytes", "Shadowed PRT, studio: error against transport size",       \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (its noise removed)") \
    X(BASES_PRT_HIGH_BYTES, "bases-prt-high-bytes", "Shadowed PRT, sky with a sun: error against transport size",   \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (its noise removed)") \
    X(BASES_PRT_SUZANNE_LOW_BYTES, "bases-prt-suzanne-low-bytes", "Shadowed PRT on Suzanne, sun-less sky: error against transport size", \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (its noise removed)") \
    X(BASES_PRT_SUZANNE_MEDIUM_BYTES, "bases-prt-suzanne-medium-bytes", "Shadowed PRT on Suzanne, studio: error against transport size", \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (its noise removed)") \
    X(BASES_PRT_SUZANNE_HIGH_BYTES, "bases-prt-suzanne-high-bytes", "Shadowed PRT on Suzanne, sky with a sun: error against transport size", \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (its noise removed)") \
    X(SELECT_PREDICTED_ACHIEVED, "select-predicted-achieved", "PRT selector: achieved against predicted error, one point per case", \
      "predicted truncation error of the chosen model", "achieved relative RMS error against the path tracer (its noise removed)") \
    X(CPCA_DIFFUSE_BYTES, "cpca-diffuse-bytes", "CPCA of shadowed diffuse transport (order 5), sun-less sky: error against bytes", \
      "transport bytes per vertex (CPCA: index + n' weights + the clusters' share)", "relative RMS error against the path tracer (its noise removed)") \
    X(CPCA_GLOSSY_BYTES, "cpca-glossy-bytes", "CPCA of glossy transport (order 3: vector + matrix), sun-less sky: error against bytes", \
      "transport bytes per vertex (CPCA: index + n' weights + the clusters' share)", "relative RMS error against the path tracer (its noise removed)") \
    X(ADAPT_ERROR_VERTICES, "adapt-error-vertices", "Bake mesh: adaptive against uniform subdivision, shading error against vertices", \
      "vertices of the bake mesh", "relative RMS of the interpolated shading against a much finer uniform bake") \
    X(ADAPT_PREDICTED_MEASURED, "adapt-predicted-measured", "Mesh-error predictor: measured against predicted, one point per mesh", \
      "predicted mesh error (step model)", "measured relative RMS against a much finer uniform bake") \
    X(ROOFLINE, "roofline", "Roofline: each GPU kernel against the same-run FMA and bandwidth probes", \
      "arithmetic intensity (FLOP per byte of compulsory traffic)", "achieved GFLOP/s (median of the runs after a warm-up)") \
    X(BASES_PRT_SHARED_LOW_BYTES, "bases-prt-shared-low-bytes", "Shadowed PRT, shared low-frequency HDRs: error against transport size", \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (class mean, its noise removed)") \
    X(BASES_PRT_SHARED_MEDIUM_BYTES, "bases-prt-shared-medium-bytes", "Shadowed PRT, shared medium-frequency HDRs: error against transport size", \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (class mean, its noise removed)") \
    X(BASES_PRT_SHARED_HIGH_BYTES, "bases-prt-shared-high-bytes", "Shadowed PRT, shared high-frequency HDRs: error against transport size", \
      "transport bytes per vertex (floats)", "relative RMS error against the path tracer (class mean, its noise removed)") \
    X(BASES_PRT_SHARED_LOW_TIME, "bases-prt-shared-low-time", "Shadowed PRT, shared low-frequency HDRs: error against frame time", \
      "frame wall time (ms, class mean of medians; loaded machine)", "relative RMS error against the path tracer (class mean, its noise removed)") \
    X(BASES_PRT_SHARED_MEDIUM_TIME, "bases-prt-shared-medium-time", "Shadowed PRT, shared medium-frequency HDRs: error against frame time", \
      "frame wall time (ms, class mean of medians; loaded machine)", "relative RMS error against the path tracer (class mean, its noise removed)") \
    X(BASES_PRT_SHARED_HIGH_TIME, "bases-prt-shared-high-time", "Shadowed PRT, shared high-frequency HDRs: error against frame time", \
      "frame wall time (ms, class mean of medians; loaded machine)", "relative RMS error against the path tracer (class mean, its noise removed)")

typedef enum bench_chart_id {
#define X_ENUM(id, file, title, xl, yl) BENCH_CHART_##id,
    BENCH_CHARTS(X_ENUM)
#undef X_ENUM
    BENCH_CHART_COUNT
} bench_chart_id;

// Adds a point to `series` (created on first use) of chart `id`, drawn with a short `label` (may be NULL) next to it
// (at the nearest place where it overlaps no other label and no point; left out when there is none).
// Non-positive or non-finite values are dropped (log axes). The first 12 series of a chart, 64 points each, are kept.
void bench_chart_point(struct bench *b, bench_chart_id id, const char *series, const char *label, double x, double y);
// Writes every chart with points as `<stem>-<file>.svg` (temporary file + rename) and frees them.
void bench_charts_write(struct bench *b, const char *stem);
