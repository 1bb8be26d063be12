// Lat-long -> cube map conversion on the GPU (shaders/cube_from_latlong.comp; CPU twin: cubemap_from_latlong in
// image/cubemap.h, same filter in float). Each cube texel is the solid-angle-weighted mean of k x k bilinear
// lookups spread over its footprint, so the cube holds the map's mean radiance per texel and projecting it onto SH
// gives the lat-long map's coefficients within the tolerance docs/sh.md states and tests/test_sh_gpu.c checks.
// Cube images are RGBA32F 2D arrays of 6 layers in cube_face order (+X, -X, +Y, -Y, +Z, -Z), oriented by the
// rule of image/cubemap.h, sampled and storage: what sh_gpu_project(SH_GPU_CUBE, ...) reads.
#pragma once
#include "gpu/gpu.h"
#include "image/cubemap.h"

typedef struct cube_converter {
    gpu_pipeline pipeline;
    VkSampler nearest;
} cube_converter;

bn_result cube_convert_create(gpu_context *ctx, cube_converter *out);
void cube_convert_destroy(gpu_context *ctx, cube_converter *c);

// k for a W x H lat-long source and N-texel faces: the ratio of a cube texel at a face centre (2/N rad) to a
// lat-long texel (pi/H rad), rounded up, plus one (so that even a source coarser than the cube is integrated over
// the footprint, not point-sampled), at most 8.
uint32_t cube_convert_samples(uint32_t latlong_height, uint32_t size);
// An N x N x 6 cube image (size 1 .. IMAGE_MAX_DIM / 6).
bn_result cube_convert_image_create(gpu_context *ctx, uint32_t size, const char *name, gpu_image *out);
// Records the conversion of `latlong` (RGBA32F, SHADER_READ_ONLY) into `cube` with k x k samples per texel
// (0 = cube_convert_samples); `cube` is left SHADER_READ_ONLY.
void cube_convert_record(const gpu_context *ctx, VkCommandBuffer cmd, const cube_converter *c, const gpu_image *latlong,
                         gpu_image *cube, uint32_t samples);
// The same with the environment's rotation (environment.h: world direction = rotation * map direction): each cube
// texel holds the rotated map, L'(w) = L(rotation^T w); NULL = identity (cube_convert_record).
void cube_convert_record_rotated(const gpu_context *ctx, VkCommandBuffer cmd, const cube_converter *c, const gpu_image *latlong,
                                 gpu_image *cube, uint32_t samples, const double rotation[3][3]);
// The same with the kernel: CUBE_KERNEL_BOX (what the two above use) or CUBE_KERNEL_TENT (2k x 2k lookups over the
// 2 x 2 texels around each texel, tent-weighted: a feature smaller than a texel is shared between neighbours as it
// moves instead of hopping; CPU twin cubemap_from_latlong_kernel; docs/wavelets.md "Stability").
void cube_convert_record_kernel(const gpu_context *ctx, VkCommandBuffer cmd, const cube_converter *c, const gpu_image *latlong,
                                gpu_image *cube, uint32_t samples, const double rotation[3][3], uint32_t kernel);
// One call: records, submits and waits (wall_ms may be NULL).
bn_result cube_convert_run(gpu_context *ctx, const cube_converter *c, const gpu_image *latlong, gpu_image *cube,
                           uint32_t samples, double *wall_ms);
// Reads a cube image back into a cube map (allocated here); the image is left SHADER_READ_ONLY.
bn_result cube_convert_readback(gpu_context *ctx, gpu_image *cube, cubemap *out);
