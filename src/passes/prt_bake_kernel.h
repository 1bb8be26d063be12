// One kernel of the GPU bake (shaders/prt_bake.comp) set up to be timed on its own, for the benchmark's roofline
// (bench/roofline_bake.c): the device buffers and the pipeline prt_gpu_bake makes for a pass (prt_bake.c, the same
// functions), and a timer scope around one dispatch. The direct pass (PRT_TRACE_ANY: shadowed, PRT_TRACE_NONE:
// unshadowed) or a gather pass (PRT_TRACE_GATHER); of a glossy transport, the pass that makes the glossy matrices
// (prt_bake_glossy.comp: the direct pass without bounces, a gather pass with them). tests/test_prt_bake_kernel.c
// checks that its outputs equal prt_gpu_bake's bit for bit, so the roofline times what the product runs.
#pragma once
#include "passes/prt_bake.h"

#define PRT_BAKE_KERNEL_SCOPES(X) X(PRT_BAKE_KERNEL_DISPATCH, "prt.bake_kernel")
#define X_ENUM(id, name) id,
enum { PRT_BAKE_KERNEL_SCOPES(X_ENUM) PRT_BAKE_KERNEL_SCOPE_COUNT };
#undef X_ENUM

typedef struct prt_bake_kernel {
    struct prt_bake_kernel_gpu *gpu; // the bake's buffers and the pass's bindings (prt_bake.c)
    gpu_pipeline pipeline;
    gpu_timer timer;                 // PRT_BAKE_KERNEL_SCOPES
    prt_bake_push push;
    uint32_t local;                  // invocations per workgroup (one vertex): the subgroup size
    uint32_t node_count, tri_count;  // of the BVH uploaded (the same build as rt_bvh_init's of the mesh)
    bool glossy;                     // the pass writes the glossy matrices (prt_bake_glossy.comp)
} prt_bake_kernel;

// The kernel of pass `trace` of a bake of m (built and derived) with settings s (order, rays, seed; transport
// diffuse). A gather pass reads `previous`, the previous pass's transport of every vertex ([vertex][k][channel],
// prt_channels(s) channels). BN_EINPUT (logged) when the bake would not fit the device, as prt_gpu_bake.
bn_result prt_bake_kernel_create(gpu_context *ctx, const prt_mesh *m, const prt_settings *s, prt_trace trace, const float *previous,
                                 prt_bake_kernel *out);
// Records the timer's frame begin, then the dispatch of vertices [first, first + count) (first a multiple of 64)
// inside the scope, ordered after the previous run's writes. The caller submits and then collects the timer.
void prt_bake_kernel_record(gpu_context *ctx, VkCommandBuffer cmd, prt_bake_kernel *k, uint32_t first, uint32_t count);
// The outputs of vertices [first, first + count) after a run has completed: the transport vector (prt_channels(s) x L^2
// floats per vertex, as prt_data.diffuse) and, for a glossy pass, the matrices (as prt_data.glossy; may be NULL).
bn_result prt_bake_kernel_read(gpu_context *ctx, const prt_bake_kernel *k, uint32_t first, uint32_t count, float *diffuse, float *glossy);
void prt_bake_kernel_destroy(gpu_context *ctx, prt_bake_kernel *k);
