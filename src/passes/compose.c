#include "passes/compose.h"

#include <string.h>

#include "shaders_gen.h"
#include "shared.h"

static bn_result make_image(gpu_context *ctx, uint32_t width, uint32_t height, gpu_image *out)
{
    return gpu_image_create(ctx, &(gpu_image_desc){.name = "compose.out", .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = width,
                                                   .height = height, .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT},
                            out);
}

bn_result compose_add_create(gpu_context *ctx, uint32_t width, uint32_t height, compose_add *c)
{
    memset(c, 0, sizeof *c);
    const shader_blob *cs = &shader_blobs[SHADER_compose_add_comp];
    const VkDescriptorType TEX = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    const gpu_binding b[] = {{COMPOSE_BIND_A, TEX}, {COMPOSE_BIND_B, TEX}, {COMPOSE_BIND_OUT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}};
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "compose.add", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = b, .binding_count = 3}, &c->pipeline);
    if (!r) r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "compose.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &c->nearest);
    if (!r) r = make_image(ctx, width, height, &c->out);
    if (r) compose_add_destroy(ctx, c);
    return r;
}

void compose_add_destroy(gpu_context *ctx, compose_add *c)
{
    gpu_image_destroy(ctx, &c->out);
    gpu_pipeline_destroy(ctx, &c->pipeline);
    gpu_sampler_destroy(ctx, c->nearest);
    memset(c, 0, sizeof *c);
}

bn_result compose_add_resize(gpu_context *ctx, compose_add *c, uint32_t width, uint32_t height)
{
    gpu_image_destroy(ctx, &c->out);
    return make_image(ctx, width, height, &c->out);
}

void compose_add_record(const gpu_context *ctx, VkCommandBuffer cmd, compose_add *c, gpu_image *a, gpu_image *b)
{
    BN_CHECK(a->width == c->out.width && a->height == c->out.height && b->width == a->width && b->height == a->height);
    gpu_barriers bar = {0};
    gpu_barriers_sampled(&bar, a); // no barrier when already sampled
    gpu_barriers_sampled(&bar, b);
    gpu_barriers_storage(&bar, &c->out);
    gpu_barriers_record(cmd, &bar);
    gpu_descriptor d[] = {{.binding = COMPOSE_BIND_A, .image = a, .sampler = c->nearest},
                          {.binding = COMPOSE_BIND_B, .image = b, .sampler = c->nearest},
                          {.binding = COMPOSE_BIND_OUT, .image = &c->out}};
    gpu_bind(ctx, cmd, &c->pipeline, d, 3);
    vkCmdDispatch(cmd, gpu_groups(c->out.width, COMPOSE_LOCAL), gpu_groups(c->out.height, COMPOSE_LOCAL), 1);
    gpu_image_to_sampled(ctx, cmd, &c->out);
}
