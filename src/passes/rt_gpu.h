// Ray casting on the GPU: a flattened BVH (src/rt/bvh.h) uploaded as two storage buffers, and a pass that runs
// shaders/rt_trace.comp over a buffer of rays (closest hit or any hit), the GPU twin of rt_trace_rays().
// docs/rt.md has the layout and the traversal; tests/test_rt_gpu.c compares every ray with the C traversal.
//
// Other shaders trace rays themselves by including rt_bvh.glsl and binding rt_gpu_bvh.nodes / .tris (the path
// tracer does). Devices without shaderFloat64 get the RT_NO_FP64 variant (rt_trace_f.comp): float edge-function
// signs only, still watertight (docs/rt.md "Exact signs").
#pragma once
#include "gpu/gpu.h"
#include "rt/bvh.h"

#define RT_GPU_SCOPES(X) X(RT_GPU_SCOPE_TRACE, "rt.trace")
#define X_ENUM(id, name) id,
enum { RT_GPU_SCOPES(X_ENUM) RT_GPU_SCOPE_COUNT };
#undef X_ENUM
extern const char *const rt_gpu_scope_names[RT_GPU_SCOPE_COUNT];

// Rays per dispatch: 2^20 rays are 32 MiB of rt_ray, a quarter of lavapipe's 128 MiB storage-buffer range, and
// 16384 workgroups of 64. Longer batches are split into several dispatches (buffer offsets), so that neither the
// descriptor range nor the time of one dispatch grows with the batch.
#define RT_GPU_MAX_DISPATCH_RAYS (1u << 20)

typedef struct rt_gpu_bvh {
    gpu_buffer nodes;        // rt_node[node_count]
    gpu_buffer tris;         // rt_tri[max(tri_count, 1)]
    uint32_t node_count, tri_count;
    size_t bytes;            // both buffers
} rt_gpu_bvh;

// Uploads bvh->nodes and bvh->tris. BN_EINPUT (logged) when a buffer would exceed the device's
// maxStorageBufferRange (lavapipe: 128 MiB, i.e. about 2.8 M triangles); BN_EFAIL when memory runs out.
bn_result rt_gpu_bvh_create(gpu_context *ctx, const rt_bvh *bvh, const char *name, rt_gpu_bvh *out);
void rt_gpu_bvh_destroy(gpu_context *ctx, rt_gpu_bvh *g);

typedef struct rt_gpu_tracer {
    gpu_pipeline pipeline;
    bool fp64;               // rt_trace.comp (true) or rt_trace_f.comp
    gpu_timer timer;         // RT_GPU_SCOPES
} rt_gpu_tracer;

bn_result rt_gpu_tracer_create(gpu_context *ctx, rt_gpu_tracer *out);
void rt_gpu_tracer_destroy(gpu_context *ctx, rt_gpu_tracer *t);

// Records the trace of rays[first .. first + count) into hits[first ..] (rt_ray / rt_hit arrays in storage
// buffers; first must be a multiple of 64), split into dispatches of at most RT_GPU_MAX_DISPATCH_RAYS, with
// compute-to-compute barriers around it. flags: RT_TRACE_ANY_HIT for occlusion. The caller submits.
void rt_gpu_trace_record(const gpu_context *ctx, VkCommandBuffer cmd, const rt_gpu_tracer *t, const rt_gpu_bvh *bvh,
                         const gpu_buffer *rays, const gpu_buffer *hits, uint32_t first, uint32_t count, uint32_t flags);

// Convenience: uploads rays, traces, reads the hits back (one submission). wall_ms (optional) = submit to fence;
// gpu_ms (optional) = the timestamps around the dispatches (NaN when the queue has none).
bn_result rt_gpu_trace(gpu_context *ctx, rt_gpu_tracer *t, const rt_gpu_bvh *bvh, const rt_ray *rays, uint32_t count,
                       rt_hit *hits, uint32_t flags, double *wall_ms, double *gpu_ms);
