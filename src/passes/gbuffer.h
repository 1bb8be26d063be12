// The camera G-buffer: albedo (a = 0 for unlit), world normal, world position (w = 1 where covered), emission,
// anisotropy (KHR_materials_anisotropy: unit world direction in the tangent plane, w strength), depth. Shared by the raster renderer, RSM and the PRT per-pixel path.
#pragma once
#include "passes/gpu_scene.h"

typedef struct gbuffer {
    uint32_t width, height;
    gpu_image albedo, normal, position, emissive, aniso, depth;
    gpu_pipeline culled, double_sided;
} gbuffer;

bn_result gbuffer_create(gpu_context *ctx, uint32_t width, uint32_t height, gbuffer *out);
void gbuffer_destroy(gpu_context *ctx, gbuffer *gb);
bn_result gbuffer_resize(gpu_context *ctx, gbuffer *gb, uint32_t width, uint32_t height);
// Draws every surface; frame_ubo holds the gpu_frame. Leaves the targets ready for sampling.
void gbuffer_record(const gpu_context *ctx, VkCommandBuffer cmd, gbuffer *gb, const gpu_scene *g, const gpu_buffer *frame_ubo);
