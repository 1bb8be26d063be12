#include "passes/prt_haar_transform.h"

#include "basis/haar.h"
#include "core/util.h"
#include "shaders_gen.h"
#include "shared.h"

_Static_assert(PRT_HAAR_TRANSFORM_MAX_TILE * PRT_HAAR_TRANSFORM_MAX_TILE / 4 <= PRT_HAAR_TRANSFORM_LOCAL,
               "one invocation per tile (T >= 2) writes the tiles' averages");

#define MAX_GROUPS_Y 65535u

// Tile of the dispatch that starts from an n x n grid per face.
static uint32_t tile_for(const prt_haar_transform_pass *p, uint32_t n) { return n < p->tile ? n : p->tile; }

bn_result prt_haar_transform_pass_create(gpu_context *ctx, uint32_t cube_size, uint32_t max_vertices, uint32_t tile,
                                         prt_haar_transform_pass *out)
{
    *out = (prt_haar_transform_pass){.cube_size = cube_size, .max_vertices = max_vertices,
                                     .tile = tile ? tile : PRT_HAAR_TRANSFORM_MAX_TILE};
    if (!haar_size_valid(cube_size)) {
        log_error("prt haar transform: cube size %u is not a power of two in %u..%u", cube_size, HAAR_MIN_SIZE, HAAR_MAX_SIZE);
        return BN_EINPUT;
    }
    if (out->tile < 2 || out->tile > PRT_HAAR_TRANSFORM_MAX_TILE || (out->tile & (out->tile - 1))) {
        log_error("prt haar transform: tile %u must be a power of two in 2..%u", out->tile, PRT_HAAR_TRANSFORM_MAX_TILE);
        return BN_EINPUT;
    }
    if (max_vertices < 1 || max_vertices > MAX_GROUPS_Y) {
        log_error("prt haar transform: %u vertices per batch, must be 1..%u", max_vertices, MAX_GROUPS_Y);
        return BN_EINPUT;
    }
    const uint64_t texels = 6ull * cube_size * cube_size, t0 = tile_for(out, cube_size);
    const uint64_t avg = (uint64_t)max_vertices * 6 * (cube_size / t0) * (cube_size / t0);
    gpu_binding b[3] = {{PRT_HAAR_TRANSFORM_BIND_IN, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {PRT_HAAR_TRANSFORM_BIND_COEFFS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {PRT_HAAR_TRANSFORM_BIND_OUT, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    const shader_blob *cs = &shader_blobs[SHADER_prt_haar_transform_comp];
    const VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt_haar.transform", .shader = {cs->name, cs->code, cs->size},
                                                                      .bindings = b, .binding_count = 3,
                                                                      .push_size = sizeof(prt_haar_transform_push)},
                                              &out->pipe);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "prt_haar.coeffs", .size = texels * max_vertices * 4, .usage = usage},
                                  &out->coeffs);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "prt_haar.avg0", .size = avg * 4, .usage = usage}, &out->avg[0]);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "prt_haar.avg1", .size = avg * 4, .usage = usage}, &out->avg[1]);
    if (r) prt_haar_transform_pass_destroy(ctx, out);
    return r;
}

void prt_haar_transform_pass_destroy(gpu_context *ctx, prt_haar_transform_pass *p)
{
    gpu_pipeline_destroy(ctx, &p->pipe);
    gpu_buffer_destroy(ctx, &p->coeffs);
    gpu_buffer_destroy(ctx, &p->avg[0]);
    gpu_buffer_destroy(ctx, &p->avg[1]);
}

void prt_haar_transform_record(const gpu_context *ctx, VkCommandBuffer cmd, prt_haar_transform_pass *p, const gpu_buffer *field,
                               uint32_t count)
{
    BN_CHECK(count >= 1 && count <= p->max_vertices);
    const VkAccessFlags2 rw = VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
    const VkPipelineStageFlags2 cs = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    const uint32_t R = p->cube_size;
    gpu_label_begin(ctx, cmd, "prt_haar.transform");
    // After the field's writer (the bake's dispatch, or an upload) and the previous batch's readback of the coefficients.
    gpu_memory_barrier(cmd, cs | VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT, cs, rw);
    // Dispatch d starts from an n x n grid per face (the texels, then the tiles' averages) and leaves (n/T)^2.
    const gpu_buffer *in = field;
    int out = 0;
    for (uint32_t n = R; n > 1;) {
        const uint32_t t = tile_for(p, n), per = PRT_HAAR_TRANSFORM_MAX_TILE * PRT_HAAR_TRANSFORM_MAX_TILE / (t * t);
        prt_haar_transform_push push = {.size = R, .n = n, .tile = t, .tiles_per_group = per ? per : 1};
        const uint32_t tiles = 6 * (n / t) * (n / t);
        gpu_descriptor d[3] = {{.binding = PRT_HAAR_TRANSFORM_BIND_IN, .buffer = in},
                               {.binding = PRT_HAAR_TRANSFORM_BIND_COEFFS, .buffer = &p->coeffs},
                               {.binding = PRT_HAAR_TRANSFORM_BIND_OUT, .buffer = &p->avg[out]}};
        gpu_bind(ctx, cmd, &p->pipe, d, 3);
        gpu_push_constants(cmd, &p->pipe, &push, sizeof push);
        vkCmdDispatch(cmd, gpu_groups(tiles, push.tiles_per_group), count, 1);
        gpu_memory_barrier(cmd, cs, rw, cs, rw);
        in = &p->avg[out];
        out ^= 1;
        n /= t;
    }
    // The readback copies what the last dispatch wrote.
    gpu_memory_barrier(cmd, cs, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_label_end(ctx, cmd);
}

bn_result prt_haar_transform_run(gpu_context *ctx, prt_haar_transform_pass *p, const float *field, uint32_t count, float *coeffs,
                                 double *submit_ms)
{
    const uint64_t bytes = 6ull * p->cube_size * p->cube_size * count * 4;
    gpu_buffer in = {0};
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "prt_haar.transform_in", .size = bytes,
                                                            .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = field}, &in);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "prt_haar.transform");
    prt_haar_transform_record(ctx, cmd, p, &in, count);
    double t0 = time_now_s();
    r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    if (submit_ms) *submit_ms = (time_now_s() - t0) * 1e3;
    if (!r) r = gpu_buffer_readback(ctx, &p->coeffs, 0, coeffs, bytes);
    gpu_buffer_destroy(ctx, &in);
    return r;
}
