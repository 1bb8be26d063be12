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
    // Order-3 SH of the irradiance the map delivers (E_lm = A_l L_lm, Ramamoorthi & Hanrahan 2001), already
    // multiplied by `scale`: the raster renderer's unshadowed environment term.
    float sh_irradiance[9][3];
} gpu_environment;

// img may be NULL (no environment).
bn_result gpu_environment_create(gpu_context *ctx, const image *img, float scale, gpu_environment *out);
void gpu_environment_destroy(gpu_context *ctx, gpu_environment *env);
