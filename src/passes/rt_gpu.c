#include "passes/rt_gpu.h"

#include <math.h>
#include <string.h>

#include "shaders_gen.h"

#define X_NAME(id, name) name,
const char *const rt_gpu_scope_names[RT_GPU_SCOPE_COUNT] = {RT_GPU_SCOPES(X_NAME)};
#undef X_NAME

bn_result rt_gpu_bvh_create(gpu_context *ctx, const rt_bvh *bvh, const char *name, rt_gpu_bvh *g)
{
    memset(g, 0, sizeof *g);
    char n[160];
    // An empty BVH still has one node and one (zero) triangle slot (bvh.h), so neither buffer is empty.
    size_t nb = (size_t)bvh->node_count * sizeof(rt_node), tb = (size_t)(bvh->tri_count ? bvh->tri_count : 1) * sizeof(rt_tri);
    snprintf(n, sizeof n, "%s.bvh_nodes", name);
    bn_result r = gpu_storage_buffer_create(ctx, n, bvh->nodes, nb, &g->nodes);
    snprintf(n, sizeof n, "%s.bvh_tris", name);
    if (!r) r = gpu_storage_buffer_create(ctx, n, bvh->tris, tb, &g->tris);
    if (r) {
        rt_gpu_bvh_destroy(ctx, g);
        return r;
    }
    g->node_count = bvh->node_count;
    g->tri_count = bvh->tri_count;
    g->bytes = nb + tb;
    return BN_OK;
}

void rt_gpu_bvh_destroy(gpu_context *ctx, rt_gpu_bvh *g)
{
    gpu_buffer_destroy(ctx, &g->nodes);
    gpu_buffer_destroy(ctx, &g->tris);
    memset(g, 0, sizeof *g);
}

bn_result rt_gpu_tracer_create(gpu_context *ctx, rt_gpu_tracer *t)
{
    memset(t, 0, sizeof *t);
    t->fp64 = ctx->shader_float64;
    const shader_blob *cs = &shader_blobs[t->fp64 ? SHADER_rt_trace_comp : SHADER_rt_trace_f_comp];
    const gpu_binding b[] = {{RT_TRACE_BINDING_NODES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {RT_TRACE_BINDING_TRIS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {RT_TRACE_BINDING_RAYS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {RT_TRACE_BINDING_HITS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "rt.trace", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = b, .binding_count = 4,
                                                                       .push_size = sizeof(rt_trace_params)},
                                              &t->pipeline);
    if (!r) r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "rt.timer", .scope_names = rt_gpu_scope_names,
                                                        .scope_count = RT_GPU_SCOPE_COUNT}, &t->timer);
    if (r) rt_gpu_tracer_destroy(ctx, t);
    return r;
}

void rt_gpu_tracer_destroy(gpu_context *ctx, rt_gpu_tracer *t)
{
    gpu_pipeline_destroy(ctx, &t->pipeline);
    gpu_timer_destroy(ctx, &t->timer);
    memset(t, 0, sizeof *t);
}

void rt_gpu_trace_record(const gpu_context *ctx, VkCommandBuffer cmd, const rt_gpu_tracer *t, const rt_gpu_bvh *bvh,
                         const gpu_buffer *rays, const gpu_buffer *hits, uint32_t first, uint32_t count, uint32_t flags)
{
    BN_CHECK(first % RT_TRACE_LOCAL_SIZE == 0);
    BN_CHECK((VkDeviceSize)(first + count) * sizeof(rt_ray) <= rays->size && (VkDeviceSize)(first + count) * sizeof(rt_hit) <= hits->size);
    // The rays come from a copy or the host, or from an earlier trace (the hits: read by a copy or the host, or
    // written by an earlier trace).
    VkPipelineStageFlags2 around = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT;
    gpu_memory_barrier(cmd, around, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_HOST_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    for (uint32_t done = 0; done < count;) {
        uint32_t n = count - done < RT_GPU_MAX_DISPATCH_RAYS ? count - done : RT_GPU_MAX_DISPATCH_RAYS;
        VkDeviceSize at = first + done;
        // Offsets are multiples of 64 rays (2 KiB of rays, 1 KiB of hits): aligned for any device.
        gpu_descriptor d[] = {{.binding = RT_TRACE_BINDING_NODES, .buffer = &bvh->nodes},
                              {.binding = RT_TRACE_BINDING_TRIS, .buffer = &bvh->tris},
                              {.binding = RT_TRACE_BINDING_RAYS, .buffer = rays, .offset = at * sizeof(rt_ray), .range = (VkDeviceSize)n * sizeof(rt_ray)},
                              {.binding = RT_TRACE_BINDING_HITS, .buffer = hits, .offset = at * sizeof(rt_hit), .range = (VkDeviceSize)n * sizeof(rt_hit)}};
        gpu_bind(ctx, cmd, &t->pipeline, d, 4);
        rt_trace_params p = {.ray_count = n, .flags = flags};
        gpu_push_constants(cmd, &t->pipeline, &p, sizeof p);
        vkCmdDispatch(cmd, gpu_groups(n, RT_TRACE_LOCAL_SIZE), 1, 1);
        done += n;
    }
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, around,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_READ_BIT |
                           VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_HOST_READ_BIT | VK_ACCESS_2_HOST_WRITE_BIT);
}

bn_result rt_gpu_trace(gpu_context *ctx, rt_gpu_tracer *t, const rt_gpu_bvh *bvh, const rt_ray *rays, uint32_t count,
                       rt_hit *hits, uint32_t flags, double *wall_ms, double *gpu_ms)
{
    if (wall_ms) *wall_ms = NAN;
    if (gpu_ms) *gpu_ms = NAN;
    if (!count) return BN_OK;
    gpu_buffer rb = {0}, hb = {0};
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rt.rays", .size = (VkDeviceSize)count * sizeof(rt_ray),
                                                            .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = rays}, &rb);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rt.hits", .size = (VkDeviceSize)count * sizeof(rt_hit),
                                                          .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_READBACK}, &hb);
    if (!r) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "rt.trace");
        gpu_timer_frame_begin(ctx, &t->timer, cmd);
        gpu_timer_begin(ctx, &t->timer, cmd, RT_GPU_SCOPE_TRACE);
        rt_gpu_trace_record(ctx, cmd, t, bvh, &rb, &hb, 0, count, flags);
        gpu_timer_end(ctx, &t->timer, cmd, RT_GPU_SCOPE_TRACE);
        r = gpu_cmd_submit_wait(ctx, cmd, wall_ms);
        if (!r) {
            gpu_timer_collect(ctx, &t->timer);
            if (gpu_ms) *gpu_ms = gpu_timer_ms(&t->timer, RT_GPU_SCOPE_TRACE);
            r = gpu_buffer_readback(ctx, &hb, 0, hits, (VkDeviceSize)count * sizeof(rt_hit));
        }
    }
    gpu_buffer_destroy(ctx, &rb);
    gpu_buffer_destroy(ctx, &hb);
    return r;
}
