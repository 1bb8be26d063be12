#include "passes/cube_convert.h"

#include <math.h>
#include <string.h>

#include "shaders_gen.h"
#include "shared.h"

bn_result cube_convert_create(gpu_context *ctx, cube_converter *c)
{
    memset(c, 0, sizeof *c);
    const shader_blob *cs = &shader_blobs[SHADER_cube_from_latlong_comp];
    const gpu_binding b[] = {{CUBE_CONVERT_BIND_SOURCE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                             {CUBE_CONVERT_BIND_OUT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}};
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "cube.from_latlong", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = b, .binding_count = 2,
                                                                       .push_size = sizeof(cube_convert_params)}, &c->pipeline);
    if (!r) r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "cube.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &c->nearest);
    if (r) cube_convert_destroy(ctx, c);
    return r;
}

void cube_convert_destroy(gpu_context *ctx, cube_converter *c)
{
    gpu_pipeline_destroy(ctx, &c->pipeline);
    gpu_sampler_destroy(ctx, c->nearest);
    memset(c, 0, sizeof *c);
}

uint32_t cube_convert_samples(uint32_t latlong_height, uint32_t size)
{
    double ratio = (2.0 / size) / (M_PI / latlong_height);
    int k = (int)ceil(ratio - 1e-9) + 1;
    return (uint32_t)(k < 1 ? 1 : k > 8 ? 8 : k);
}

bn_result cube_convert_image_create(gpu_context *ctx, uint32_t size, const char *name, gpu_image *out)
{
    if (size < 1 || size > IMAGE_MAX_DIM / 6) {
        log_error("%s: cube face size %u is out of range (1..%u)", name, size, IMAGE_MAX_DIM / 6);
        return BN_EINPUT;
    }
    return gpu_image_create(ctx, &(gpu_image_desc){.name = name, .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = size, .height = size,
                                                   .layers = 6, .array = true,
                                                   .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT}, out);
}

void cube_convert_record(const gpu_context *ctx, VkCommandBuffer cmd, const cube_converter *c, const gpu_image *latlong,
                         gpu_image *cube, uint32_t samples)
{
    cube_convert_record_rotated(ctx, cmd, c, latlong, cube, samples, NULL);
}

void cube_convert_record_rotated(const gpu_context *ctx, VkCommandBuffer cmd, const cube_converter *c, const gpu_image *latlong,
                                 gpu_image *cube, uint32_t samples, const double rotation[3][3])
{
    cube_convert_record_kernel(ctx, cmd, c, latlong, cube, samples, rotation, CUBE_KERNEL_BOX);
}

void cube_convert_record_kernel(const gpu_context *ctx, VkCommandBuffer cmd, const cube_converter *c, const gpu_image *latlong,
                                gpu_image *cube, uint32_t samples, const double rotation[3][3], uint32_t kernel)
{
    BN_CHECK(kernel == CUBE_KERNEL_BOX || kernel == CUBE_KERNEL_TENT);
    BN_CHECK(cube->layers == 6 && cube->width == cube->height);
    cube_convert_params params = {.size = cube->width, .src_width = latlong->width, .src_height = latlong->height,
                                  .samples = samples ? samples : cube_convert_samples(latlong->height, cube->width),
                                  .kernel = kernel};
    // Map direction = rotation^T * world direction (the rotation is orthogonal): row i of to_map is column i of it.
    float *rows[3] = {&params.to_map[0].x, &params.to_map[1].x, &params.to_map[2].x};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) rows[i][j] = rotation ? (float)rotation[j][i] : (float)(i == j);
    gpu_image_to_storage(ctx, cmd, cube);
    gpu_descriptor d[] = {{.binding = CUBE_CONVERT_BIND_SOURCE, .image = latlong, .sampler = c->nearest},
                          {.binding = CUBE_CONVERT_BIND_OUT, .image = cube}};
    gpu_bind(ctx, cmd, &c->pipeline, d, 2);
    gpu_push_constants(cmd, &c->pipeline, &params, sizeof params);
    vkCmdDispatch(cmd, gpu_groups(cube->width, CUBE_CONVERT_LOCAL), gpu_groups(cube->width, CUBE_CONVERT_LOCAL), 6);
    gpu_image_to_sampled(ctx, cmd, cube);
}

bn_result cube_convert_run(gpu_context *ctx, const cube_converter *c, const gpu_image *latlong, gpu_image *cube,
                           uint32_t samples, double *wall_ms)
{
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "cube.convert");
    cube_convert_record(ctx, cmd, c, latlong, cube, samples);
    return gpu_cmd_submit_wait(ctx, cmd, wall_ms);
}

bn_result cube_convert_readback(gpu_context *ctx, gpu_image *cube, cubemap *out)
{
    bn_result r = cubemap_alloc(out, cube->width, "cube map readback");
    for (uint32_t f = 0; f < 6 && !r; f++)
        r = gpu_image_readback(ctx, cube, f, cubemap_at(out, (int)f, 0, 0), (size_t)cube->width * cube->width * 16);
    if (!r) { // back to SHADER_READ_ONLY, where the projection expects it
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "cube.to_sampled");
        gpu_image_to_sampled(ctx, cmd, cube);
        r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    }
    if (r) cubemap_free(out);
    return r;
}
