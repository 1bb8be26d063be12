// The environment map on the GPU: a lat-long RGBA32F texture (bilinear, wrapping in u, clamped in v), read by
// the background of the raster passes, the SH projection and the path tracer.
#pragma once
#include "gpu/gpu.h"
#include "image/image.h"

typedef struct gpu_environment {
    gpu_image latlong;
    VkSampler sampler;
    bool present;       // false: a 1x1 black stand-in, so bindings stay valid
    float scale;        // radiance multiplier
} gpu_environment;

// img may be NULL (no environment).
bn_result gpu_environment_create(gpu_context *ctx, const image *img, float scale, gpu_environment *out);
void gpu_environment_destroy(gpu_context *ctx, gpu_environment *env);
