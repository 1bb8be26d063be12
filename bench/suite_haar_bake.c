// Suite "haar_bake": the shadowed Haar transport bake (passes/prt_haar_bake.h, docs/wavelets.md "The transport's
// transform on the GPU") with the rows' Haar transform on the GPU (passes/prt_haar_transform.h) against the same bake
// with the transform on the CPU in double, 1 thread (prt_haar_bake_desc.transform = PRT_BAKE_CPU: the C twin, the bake
// as it was before the GPU transform, and the default on a CPU device), both forced, on prt-object and cornell at
// R = 32 (smoke: cornell at R = 8, no subdivision).
//   haar_bake.bake   per scene and transform: the whole bake (mesh, BVH, uploads, rays, transform, readback, rows),
//                    the rays' submits, the transform alone (GPU: the submits of its dispatches, wall; CPU:
//                    basis_project over every row) and the CPU rows (threshold, default 1e-5 of the energy, f32;
//                    with the CPU transform it includes the transform); one untimed warm-up bake (the kernels' compilation, page
//                    faults), then 3 timed bakes each (smoke: 1), medians
// Timings are reported, never asserted.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "harness.h"
#include "passes/prt_bake.h"
#include "passes/prt_haar_bake.h"
#include "scene/scene.h"

enum { REPS = 3 };

static void bake_row(bench *b, const char *label, const scene *sc, uint32_t cube_size, bool cpu_transform)
{
    prt_haar_settings s;
    prt_haar_settings_default(&s, PRT_SHADOWED);
    s.cube_size = cube_size;
    if (b->smoke) s.max_edge_m = 0;
    const int reps = b->smoke ? 1 : REPS;
    double total[REPS], trace[REPS], transform[REPS], rows[REPS];
    prt_haar_bake_stats st = {0};
    uint32_t vertices = 0;
    double bytes_per_vertex = NAN;
    int n = 0;
    for (int i = -1; i < reps; i++) { // i = -1: the warm-up, not recorded
        prt_haar_data d;
        if (prt_haar_bake_scene(b->ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .transform = cpu_transform ? PRT_BAKE_CPU : PRT_BAKE_GPU}, &d, &st)) break;
        if (i < 0) {
            prt_haar_data_free(&d);
            continue;
        }
        total[n] = st.total_s * 1e3, trace[n] = st.trace_s * 1e3, transform[n] = st.transform_s * 1e3, rows[n] = st.rows_s * 1e3;
        vertices = d.mesh.vertex_count, bytes_per_vertex = prt_haar_bytes_per_vertex(&d);
        prt_haar_data_free(&d);
        n++;
    }
    bench_begin(b, "haar_bake.bake");
    bench_param_str(b, "scene", label);
    bench_param_num(b, "cube_size", cube_size);
    bench_param_str(b, "transport", "shadowed");
    bench_param_str(b, "transform", cpu_transform ? "cpu_double_1_thread" : "gpu");
    json_kint(b->json, "warmup_bakes", 1);
    if (n < reps) bench_failed(b, "a bake failed"), n = 0;
    bench_param_num(b, "vertices", n ? vertices : NAN);
    bench_param_num(b, "rays", n ? (double)st.rays : NAN);
    bench_param_num(b, "bytes_per_vertex", n ? bytes_per_vertex : NAN);
    bench_param_num(b, "device_bytes", n ? (double)st.device_bytes : NAN);
    bench_param_num(b, "batches", n ? st.dispatches : NAN);
    bench_param_str(b, "transform_ms_is", cpu_transform ? "basis_project of every row, part of rows_ms"
                                                        : "the submits of the transform's dispatches (wall), not in trace_ms");
    double copy[REPS];
    bench_stats ts, xs;
    memcpy(copy, total, sizeof copy);
    bench_stats_of(copy, n, &ts);
    memcpy(copy, transform, sizeof copy);
    bench_stats_of(copy, n, &xs);
    bench_samples(b, "bake_ms", total, n);
    bench_samples(b, "trace_ms", trace, n);
    bench_samples(b, "transform_ms", transform, n);
    bench_samples(b, "rows_ms", rows, n);
    bench_end(b);
    printf("  haar bake %-10s R %3u, transform on the %s: %6u vertices, bake median %9.1f ms, transform %8.1f ms\n", label, cube_size,
           cpu_transform ? "CPU" : "GPU", n ? vertices : 0, ts.median, xs.median);
}

void bench_suite_haar_bake(bench *b)
{
    const char *names[2] = {"prt-object", "cornell"};
    const uint32_t r = b->smoke ? 8 : 32;
    for (int i = b->smoke ? 1 : 0; i < 2; i++) {
        scene sc;
        if (scene_builtin(names[i], &sc) != BN_OK) {
            bench_begin(b, "haar_bake.bake");
            bench_param_str(b, "scene", names[i]);
            bench_failed(b, "the scene could not be made");
            bench_end(b);
            continue;
        }
        // Alternated, so that a change of the machine's load falls on both.
        for (int cpu = 0; cpu < 2; cpu++) bake_row(b, names[i], &sc, r, cpu);
        scene_free(&sc);
    }
}
