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
    float sh_irradiance[9][3];      // rotated by `rotation`
    float sh_irradiance_map[9][3];  // in the map's own frame
    // The environment's rotation: a light seen in map direction d appears in world direction rotation * d
    // (sh_rotation_matrix_euler_deg gives it from yaw, pitch, roll). Identity by default.
    double rotation[3][3];
    // Which map content this is: unique per gpu_environment_create in the process (never 0), and bumped by
    // gpu_environment_touch. Passes that keep results derived from the map (prt_haar_render.h's frame reuse) key on
    // it, not on the struct's address or the image handle, which a destroy + create can hand out again.
    uint64_t generation;
} gpu_environment;

// img may be NULL (no environment).
bn_result gpu_environment_create(gpu_context *ctx, const image *img, float scale, gpu_environment *out);
void gpu_environment_destroy(gpu_context *ctx, gpu_environment *env);
// Call after writing new texels into env->latlong in place (a new generation: derived results are stale).
void gpu_environment_touch(gpu_environment *env);
// Sets the rotation and re-rotates the SH coefficients (cheap: no re-projection).
void gpu_environment_rotate(gpu_environment *env, const double rotation[3][3]);
