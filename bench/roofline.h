// Suite "roofline" (bench/suite_roofline.c, docs/benchmarks.md "Roofline"): the machine's two limits measured in the
// same run (roofline_probe.c: an FMA probe and a bandwidth probe), then each main GPU kernel's achieved FLOP/s and
// bytes/s from an analytic count of its work, as fractions of those limits (Williams, Waterman & Patterson 2009,
// "Roofline: an insightful visual performance model for multicore architectures", CACM 52(4)).
//
// Counting rules (the same for every kernel; each count's derivation sits next to its measurement):
//   FLOP   floating-point add, sub, mul, fma (2), div, and each transcendental or sqrt / inversesqrt (cos, sin, exp:
//          1 each, although they cost several instructions; which kernels have them says so); integer and address
//          arithmetic, comparisons, min / max / clamp / floor, conversions and selects are not counted.
//   bytes  the traffic a dispatch must move at least once: every element of every buffer and image it reads or
//          writes, counted once per dispatch (repeated reads of the same texel or table entry are taken to hit the
//          caches; shared memory is not memory traffic). This is the compulsory traffic, a lower bound of what
//          reaches memory, so a kernel's bytes/s is at most its true DRAM rate.
#pragma once
#include "harness.h"

typedef struct roofline_probes {
    double flop_s, bytes_s;  // medians of the probes (FLOP/s, bytes/s); NAN when a probe failed
} roofline_probes;

// One measured kernel: what roofline_measure fills and roofline_write reports.
typedef struct roofline_timing {
    double *gpu_ms, *wall_ms;  // b->frames samples each (GPU timestamps of the kernel's scope; submit to fence)
    int n;                     // runs measured (after b->warmup warm-up runs)
} roofline_timing;

// Records one run of a kernel into cmd (its timer's frame begin included); after the submit has completed,
// `collect` reads the kernel's timer and returns the GPU milliseconds of its scope.
typedef struct roofline_kernel {
    void (*record)(gpu_context *ctx, VkCommandBuffer cmd, void *user);
    double (*collect)(gpu_context *ctx, void *user);
    void *user;
} roofline_kernel;

// b->warmup runs, then b->frames timed ones, each its own submit. Returns false when a submit failed.
bool roofline_measure(bench *b, const char *label, const roofline_kernel *k, roofline_timing *t);
void roofline_timing_free(roofline_timing *t);
// The row's measured part (call between bench_begin and bench_end): flop and bytes per run, the timings, the
// achieved rates from the median GPU time (wall time where the device has no timestamps), the intensity, and the
// fractions of the probes; also the kernel's point on the roofline chart.
void roofline_write(bench *b, const char *kernel, const roofline_probes *p, double flop, double bytes, roofline_timing *t);

// The time roofline_write's rates are from (ms): the median of the GPU timestamps, or of the wall time where they
// are missing or under half of it.
double roofline_run_ms(roofline_timing *t);

// The kernels' intensities, for the roofs' extent.
typedef struct roofline_span {
    double lo, hi;
} roofline_span;
void roofline_span_add(roofline_span *s, double flop, double bytes);
// A kernel's measurement into the open row (the caller has called bench_begin and written its sizes): measured,
// written and added to the span, true; a failed submit marks the row failed, false. The row stays open.
bool roofline_kernel_measure(bench *b, const char *kernel, const roofline_probes *p, const roofline_kernel *k, double flop, double bytes,
                             roofline_span *sp, roofline_timing *t);
// A kernel's row: roofline_kernel_measure, then the row ended; a failed submit is a failed row.
void roofline_kernel_row(bench *b, const char *kernel, const roofline_probes *p, const roofline_kernel *k, double flop, double bytes,
                         roofline_span *sp);
// The bake's kernels and the BVH traversal (roofline_bake.c): counted from the C twin's traversal of the same rays.
void roofline_measure_bake(bench *b, const roofline_probes *p, roofline_span *sp);

// The probes (roofline_probe.c): rows "roofline.probe_fma" and "roofline.probe_bandwidth", and the chart's roofs
// once the kernels' points are in (roofline_roofs).
bn_result roofline_probe_run(bench *b, roofline_probes *out);
void roofline_roofs(bench *b, const roofline_probes *p, double min_intensity, double max_intensity);
