// Adding one pass's light to another pass's image on the GPU (shaders/compose_add.comp): out = a + b, a's alpha.
// The viewer's rsm mode adds PRT's environment light to the RSM frame with it (render --method rsm adds the same
// images on the CPU). Images are RGBA32F of one size; the result is left SHADER_READ_ONLY.
#pragma once
#include "gpu/gpu.h"

typedef struct compose_add {
    gpu_pipeline pipeline;
    VkSampler nearest;
    gpu_image out;             // RGBA32F, storage + sampled
} compose_add;

bn_result compose_add_create(gpu_context *ctx, uint32_t width, uint32_t height, compose_add *out);
void compose_add_destroy(gpu_context *ctx, compose_add *c);
bn_result compose_add_resize(gpu_context *ctx, compose_add *c, uint32_t width, uint32_t height);
// Records c->out = a + b; a and b are transitioned to SHADER_READ_ONLY if they are not.
void compose_add_record(const gpu_context *ctx, VkCommandBuffer cmd, compose_add *c, gpu_image *a, gpu_image *b);
