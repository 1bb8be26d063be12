// The roofline's probes and the measurement every kernel of suite roofline shares (roofline.h).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "roofline.h"
#include "shaders_gen.h"
#include "shared.h"

#define PROBE_SCOPES(X) X(PROBE_RUN, "roofline.probe")
#define X_ENUM(id, name) id,
enum { PROBE_SCOPES(X_ENUM) PROBE_SCOPE_COUNT };
#undef X_ENUM
#define X_NAME(id, name) name,
static const char *const probe_scope_names[PROBE_SCOPE_COUNT] = {PROBE_SCOPES(X_NAME)};
#undef X_NAME

// The time of a run: the GPU timestamps' span, unless it is missing or under half the wall time per submit, which
// happens on lavapipe (docs/benchmarks.md: spans far shorter than the dispatch) and is then not the work's time; the
// wall time (submit to fence) is then used, which includes the submit and whatever else the command buffer holds, so
// the rate from it is a lower bound.
static bool stamps_cover(double gpu_ms, double wall_ms) { return isfinite(gpu_ms) && gpu_ms > 0 && gpu_ms >= 0.5 * wall_ms; }
#define TIME_SOURCE(stamped) ((stamped) ? "gpu timestamps" : "wall per submit (timestamps missing or under half of it)")

bool roofline_measure(bench *b, const char *label, const roofline_kernel *k, roofline_timing *t)
{
    t->gpu_ms = bn_xcalloc((size_t)b->frames, sizeof *t->gpu_ms);
    t->wall_ms = bn_xcalloc((size_t)b->frames, sizeof *t->wall_ms);
    t->n = 0;
    const int total = b->warmup + b->frames;
    for (int i = 0; i < total; i++) {
        VkCommandBuffer cmd = gpu_cmd_begin(b->ctx, label);
        k->record(b->ctx, cmd, k->user);
        double ms;
        if (gpu_cmd_submit_wait(b->ctx, cmd, &ms)) return false;
        double g = k->collect(b->ctx, k->user);
        if (i < b->warmup) continue;
        t->gpu_ms[t->n] = g, t->wall_ms[t->n] = ms, t->n++;
    }
    return true;
}

void roofline_timing_free(roofline_timing *t)
{
    free(t->gpu_ms), free(t->wall_ms);
    memset(t, 0, sizeof *t);
}

double roofline_run_ms(roofline_timing *t)
{
    bench_stats g, w;
    bench_stats_of(t->gpu_ms, t->n, &g);
    bench_stats_of(t->wall_ms, t->n, &w);
    return stamps_cover(g.median, w.median) ? g.median : w.median;
}

void roofline_span_add(roofline_span *s, double flop, double bytes)
{
    double x = flop / bytes;
    if (x > 0 && isfinite(x)) s->lo = fmin(s->lo, x), s->hi = fmax(s->hi, x);
}

bool roofline_kernel_measure(bench *b, const char *kernel, const roofline_probes *p, const roofline_kernel *k, double flop, double bytes,
                             roofline_span *sp, roofline_timing *t)
{
    if (!roofline_measure(b, kernel, k, t)) {
        bench_param_str(b, "kernel", kernel);
        bench_failed(b, "a submit failed");
        return false;
    }
    roofline_write(b, kernel, p, flop, bytes, t);
    roofline_span_add(sp, flop, bytes);
    return true;
}

void roofline_kernel_row(bench *b, const char *kernel, const roofline_probes *p, const roofline_kernel *k, double flop, double bytes,
                         roofline_span *sp)
{
    roofline_timing t = {0};
    roofline_kernel_measure(b, kernel, p, k, flop, bytes, sp, &t);
    roofline_timing_free(&t);
    bench_end(b);
}

void roofline_write(bench *b, const char *kernel, const roofline_probes *p, double flop, double bytes, roofline_timing *t)
{
    bench_stats g, w;
    bench_stats_of(t->gpu_ms, t->n, &g);
    bench_stats_of(t->wall_ms, t->n, &w);
    const bool stamped = stamps_cover(g.median, w.median);
    const double ms = stamped ? g.median : w.median, flop_s = flop / (ms * 1e-3), bytes_s = bytes / (ms * 1e-3);
    char timing[96];
    snprintf(timing, sizeof timing, "median of %d runs after %d warm-up", t->n, b->warmup);
    bench_param_str(b, "kernel", kernel);
    bench_param_str(b, "timing", timing);
    bench_param_str(b, "time_source", TIME_SOURCE(stamped));
    bench_param_num(b, "timed_runs", t->n);
    bench_param_num(b, "warmup_runs", b->warmup);
    bench_stats_write(b, "gpu_ms", &g);
    bench_stats_write(b, "wall_ms", &w);
    bench_param_num(b, "flop_per_run", flop);
    bench_param_num(b, "bytes_per_run", bytes);
    bench_param_num(b, "intensity_flop_per_byte", bytes > 0 ? flop / bytes : NAN);
    bench_param_num(b, "flop_per_s", flop_s);
    bench_param_num(b, "bytes_per_s", bytes_s);
    bench_param_num(b, "fma_probe_flop_per_s", p->flop_s);
    bench_param_num(b, "bandwidth_probe_bytes_per_s", p->bytes_s);
    bench_param_num(b, "flop_fraction_of_fma_probe", flop_s / p->flop_s);
    bench_param_num(b, "bytes_fraction_of_bandwidth_probe", bytes_s / p->bytes_s);
    printf("  %-28s %9.3f ms  %8.3f GFLOP/s (%5.1f%% of FMA)  %8.3f GB/s (%5.1f%% of bandwidth)  %7.2f FLOP/B\n", kernel, ms,
           flop_s * 1e-9, 100 * flop_s / p->flop_s, bytes_s * 1e-9, 100 * bytes_s / p->bytes_s, flop / bytes);
    bench_chart_point(b, BENCH_CHART_ROOFLINE, kernel, NULL, flop / bytes, flop_s * 1e-9);
}

// ---- the probes -----------------------------------------------------------------------------------------------

typedef struct probe {
    gpu_pipeline pipeline;
    gpu_timer timer;
    gpu_buffer src, dst;
    roofline_fma_params fma;
    uint32_t invocations;      // FMA probe; the bandwidth probe's grid-stride loop
    VkDeviceSize chunk;        // bandwidth probe: bytes per dispatch (one binding range)
    bool bandwidth;
    bool transfer;             // bandwidth: vkCmdCopyBuffer instead of the shader
} probe;

static void probe_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    probe *p = user;
    gpu_timer_frame_begin(ctx, &p->timer, cmd);
    // The previous run wrote dst (and this one rewrites it): order the runs' writes.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT);
    gpu_timer_begin(ctx, &p->timer, cmd, PROBE_RUN);
    if (p->transfer) {
        vkCmdCopyBuffer(cmd, p->src.buffer, p->dst.buffer, 1, &(VkBufferCopy){.size = p->src.size});
    } else if (p->bandwidth) {
        for (VkDeviceSize off = 0; off < p->src.size; off += p->chunk) {
            gpu_descriptor d[] = {{.binding = 0, .buffer = &p->src, .offset = off, .range = p->chunk},
                                  {.binding = 1, .buffer = &p->dst, .offset = off, .range = p->chunk}};
            gpu_bind(ctx, cmd, &p->pipeline, d, 2);
            const roofline_copy_params cp = {.elements = (uint32_t)(p->chunk / 16)};
            gpu_push_constants(cmd, &p->pipeline, &cp, sizeof cp);
            vkCmdDispatch(cmd, p->invocations / ROOFLINE_LOCAL, 1, 1);
        }
    } else {
        gpu_descriptor d[] = {{.binding = 0, .buffer = &p->dst}};
        gpu_bind(ctx, cmd, &p->pipeline, d, 1);
        gpu_push_constants(cmd, &p->pipeline, &p->fma, sizeof p->fma);
        vkCmdDispatch(cmd, p->invocations / ROOFLINE_LOCAL, 1, 1);
    }
    gpu_timer_end(ctx, &p->timer, cmd, PROBE_RUN);
}

static double probe_collect(gpu_context *ctx, void *user)
{
    probe *p = user;
    gpu_timer_collect(ctx, &p->timer);
    return gpu_timer_ms(&p->timer, PROBE_RUN);
}

static void probe_destroy(gpu_context *ctx, probe *p)
{
    gpu_pipeline_destroy(ctx, &p->pipeline);
    gpu_timer_destroy(ctx, &p->timer);
    gpu_buffer_destroy(ctx, &p->src);
    gpu_buffer_destroy(ctx, &p->dst);
}

static bn_result probe_create(gpu_context *ctx, bool bandwidth, probe *p)
{
    memset(p, 0, sizeof *p);
    p->bandwidth = bandwidth;
    const shader_blob *cs = &shader_blobs[bandwidth ? SHADER_roofline_bandwidth_comp : SHADER_roofline_fma_comp];
    const gpu_binding bind[] = {{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = bandwidth ? "roofline.bandwidth" : "roofline.fma",
                                                                       .shader = {cs->name, cs->code, cs->size}, .bindings = bind,
                                                                       .binding_count = bandwidth ? 2 : 1,
                                                                       .push_size = bandwidth ? sizeof(roofline_copy_params) : sizeof(roofline_fma_params)},
                                              &p->pipeline);
    if (!r) r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "roofline.timer", .scope_names = probe_scope_names, .scope_count = PROBE_SCOPE_COUNT}, &p->timer);
    if (r) probe_destroy(ctx, p);
    return r;
}

// The probe's row. The FMA probe first sizes its loop so that one run takes about target_ms (a run of 1024 steps,
// scaled; at least 1024, so that the loop and not the start of the invocations is what is timed), so the same probe
// fills a CPU device and a large GPU for long enough to time. Its row counts these two runs ("calibration_runs"),
// which come before the warm-up.
static double probe_row(bench *b, probe *p, double target_ms, roofline_probes *out)
{
    bool ok = true;
    if (!p->bandwidth) {
        p->fma = (roofline_fma_params){.m = 1.0f - 1.0f / 1024.0f, .c = 1.0f / 1024.0f, .iterations = 1024};
        roofline_timing cal = {0};
        bench warm = *b;
        warm.warmup = 1, warm.frames = 1; // one untimed run (the pipeline's first dispatch), one to scale from
        ok = roofline_measure(&warm, "bench.roofline.calibrate", &(roofline_kernel){probe_record, probe_collect, p}, &cal);
        double ms = !ok ? 0 : stamps_cover(cal.gpu_ms[0], cal.wall_ms[0]) ? cal.gpu_ms[0] : cal.wall_ms[0];
        roofline_timing_free(&cal);
        double it = ms > 0 ? 1024.0 * target_ms / ms : 1024.0;
        p->fma.iterations = (uint32_t)fmin(fmax(it, 1024.0), 1 << 22);
    }
    roofline_timing t = {0};
    ok = ok && roofline_measure(b, "bench.roofline.probe", &(roofline_kernel){probe_record, probe_collect, p}, &t);
    // FMA: chains x 4 lanes x 2 FLOP per step, and the final sum (7 vec4 adds) per invocation; it stores 16 bytes.
    // Bandwidth: every byte of src read once and every byte of dst written once.
    const double inv = p->invocations;
    const double flop = p->bandwidth ? 0 : inv * ((double)p->fma.iterations * ROOFLINE_FMA_CHAINS * 4 * 2 + 7 * 4);
    const double bytes = p->bandwidth ? 2.0 * (double)p->src.size : 16 * inv;
    bench_begin(b, p->transfer ? "roofline.probe_transfer" : p->bandwidth ? "roofline.probe_bandwidth" : "roofline.probe_fma");
    if (p->bandwidth) {
        bench_param_str(b, "method", p->transfer ? "vkCmdCopyBuffer" : "compute shader (roofline_bandwidth.comp)");
        bench_param_num(b, "buffer_mib", (double)p->src.size / (1 << 20));
        if (!p->transfer) bench_param_num(b, "dispatches", (double)(p->src.size / p->chunk));
        if (!p->transfer) bench_param_num(b, "invocations", p->invocations);
    } else {
        bench_param_num(b, "invocations", inv);
        bench_param_num(b, "iterations", p->fma.iterations);
        bench_param_num(b, "chains", ROOFLINE_FMA_CHAINS);
        bench_param_num(b, "calibration_runs", 2);
    }
    double rate = NAN;
    if (!ok || t.n == 0) {
        bench_failed(b, "a probe submit failed");
    } else {
        bench_stats g, w;
        bench_stats_of(t.gpu_ms, t.n, &g);
        bench_stats_of(t.wall_ms, t.n, &w);
        const bool stamped = stamps_cover(g.median, w.median);
        const double ms = stamped ? g.median : w.median;
        char timing[96];
        snprintf(timing, sizeof timing, "median of %d runs after %d warm-up", t.n, b->warmup);
        bench_param_str(b, "timing", timing);
        bench_param_str(b, "time_source", TIME_SOURCE(stamped));
        bench_param_num(b, "timed_runs", t.n);
        bench_stats_write(b, "gpu_ms", &g);
        bench_stats_write(b, "wall_ms", &w);
        bench_param_num(b, "flop_per_run", flop);
        bench_param_num(b, "bytes_per_run", bytes);
        rate = (p->bandwidth ? bytes : flop) / (ms * 1e-3);
        bench_param_num(b, p->bandwidth ? "bytes_per_s" : "flop_per_s", rate);
        printf("  %-28s %9.3f ms  %10.3f %s\n", p->transfer ? "probe: transfer copy" : p->bandwidth ? "probe: shader copy" : "probe: FMA", ms, rate * 1e-9,
               p->bandwidth ? "GB/s" : "GFLOP/s");
    }
    bench_end(b);
    roofline_timing_free(&t);
    if (p->bandwidth) out->bytes_s = rate;
    else out->flop_s = rate;
    return rate;
}

// Buffer size of the bandwidth probe: 256 MiB each way (512 MiB moved per run). Vulkan has no query for the size of
// the last-level cache, so the size is picked above the largest ones shipping: 32-128 MiB of L3 per CPU socket
// (lavapipe's memory is the host's; AMD's 3D V-Cache parts reach 96-128 MiB), 50-60 MiB of L2 on NVIDIA H100 / H200,
// 96-128 MiB of Infinity Cache on AMD RDNA 2/3 and 256 MiB on MI300X, which the 512 MiB working set still exceeds.
// --smoke: 4 MiB (a quick check that the probe runs; its rate may then come from the cache).
// The bandwidth roof is the faster of two copies of the same buffers: the compute shader's (roofline_bandwidth.comp)
// and vkCmdCopyBuffer's. On a GPU the shader's is the roof kernels live under; on lavapipe the shader's copy is bound
// by llvmpipe's code for storage-buffer accesses (one scalar load or store per lane, bounds-checked: 0.6-0.8 GB/s on
// the loaded 2-core machine whatever the size, 1 to 256 MiB), which kernels with other access mixes beat, while the
// transfer (a memcpy there) reaches what the memory gives.
bn_result roofline_probe_run(bench *b, roofline_probes *out)
{
    gpu_context *ctx = b->ctx;
    out->flop_s = out->bytes_s = NAN;
    probe fma, bw;
    if (probe_create(ctx, false, &fma)) return BN_EFAIL;
    // 2^20 invocations: above the resident threads of any current GPU (H100: 270k). A CPU device needs only enough
    // workgroups to keep its threads busy, and each costs lavapipe a fixed start: 64 of them (2^12 invocations).
    const bool cpu = ctx->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
    fma.invocations = cpu ? 1u << 12 : b->smoke ? 1u << 14 : 1u << 20;
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.fma.out", .size = 16ull * fma.invocations,
                                                            .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &fma.dst);
    if (!r) probe_row(b, &fma, b->smoke ? 5.0 : 50.0, out);
    probe_destroy(ctx, &fma);
    if (r || probe_create(ctx, true, &bw)) return BN_EFAIL;
    VkDeviceSize size = (b->smoke ? 4ull : 256ull) << 20;
    while (size > ctx->max_allocation) size /= 2;
    bw.chunk = size < (1ull << 27) ? size : 1ull << 27; // maxStorageBufferRange is at least 2^27 on every device
    bw.invocations = cpu ? ROOFLINE_COPY_INVOCATIONS_CPU : ROOFLINE_COPY_INVOCATIONS;
    BN_CHECK(size % bw.chunk == 0 && (bw.chunk / 16) % (4 * bw.invocations) == 0); // powers of two
    r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.bandwidth.src", .size = size, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &bw.src);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.bandwidth.dst", .size = size, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &bw.dst);
    if (!r) {
        // Defined contents (zeros) in src, so the copy moves numbers, not whatever the allocation held.
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "roofline.fill");
        vkCmdFillBuffer(cmd, bw.src.buffer, 0, VK_WHOLE_SIZE, 0);
        gpu_memory_barrier(cmd, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                           VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
        r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    }
    if (!r) probe_row(b, &bw, 0, out);
    if (!r) {
        bw.transfer = true;
        double shader = out->bytes_s;
        out->bytes_s = NAN;
        double copy = probe_row(b, &bw, 0, out);
        out->bytes_s = isfinite(shader) && isfinite(copy) ? fmax(shader, copy) : NAN;
    }
    probe_destroy(ctx, &bw);
    return r || !isfinite(out->flop_s) || !isfinite(out->bytes_s) ? BN_EFAIL : BN_OK;
}

// The two roofs on the chart: bandwidth x intensity up to the ridge (FMA / bandwidth), then the FMA probe, over the
// kernels' intensities with a factor of 4 of margin either side.
void roofline_roofs(bench *b, const roofline_probes *p, double lo, double hi)
{
    const double ridge = p->flop_s / p->bytes_s;
    lo = fmin(lo, ridge) / 4, hi = fmax(hi, ridge) * 4;
    const char *name = "roofs: bandwidth probe x intensity, FMA probe";
    bench_chart_point(b, BENCH_CHART_ROOFLINE, name, NULL, lo, p->bytes_s * lo * 1e-9);
    bench_chart_point(b, BENCH_CHART_ROOFLINE, name, "ridge", ridge, p->flop_s * 1e-9);
    bench_chart_point(b, BENCH_CHART_ROOFLINE, name, NULL, hi, p->flop_s * 1e-9);
}
