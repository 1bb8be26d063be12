#include "passes/gbuffer.h"

#include <string.h>

#include "shaders_gen.h"

#define GB_TARGETS 5
static const VkFormat formats[GB_TARGETS] = {VK_FORMAT_R16G16B16A16_SFLOAT, VK_FORMAT_R16G16B16A16_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT,
                                             VK_FORMAT_R16G16B16A16_SFLOAT, VK_FORMAT_R16G16B16A16_SFLOAT};

static void destroy_targets(gpu_context *ctx, gbuffer *gb)
{
    gpu_image_destroy(ctx, &gb->albedo);
    gpu_image_destroy(ctx, &gb->normal);
    gpu_image_destroy(ctx, &gb->position);
    gpu_image_destroy(ctx, &gb->emissive);
    gpu_image_destroy(ctx, &gb->aniso);
    gpu_image_destroy(ctx, &gb->depth);
}

static bn_result make_targets(gpu_context *ctx, gbuffer *gb, uint32_t w, uint32_t h)
{
    VkImageUsageFlags color = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
    gpu_image *t[GB_TARGETS] = {&gb->albedo, &gb->normal, &gb->position, &gb->emissive, &gb->aniso};
    const char *names[GB_TARGETS] = {"gbuffer.albedo", "gbuffer.normal", "gbuffer.position", "gbuffer.emissive", "gbuffer.aniso"};
    bn_result r = BN_OK;
    for (int i = 0; i < GB_TARGETS && !r; i++)
        r = gpu_image_create(ctx, &(gpu_image_desc){.name = names[i], .format = formats[i], .width = w, .height = h, .usage = color}, t[i]);
    if (!r)
        r = gpu_image_create(ctx, &(gpu_image_desc){.name = "gbuffer.depth", .format = VK_FORMAT_D32_SFLOAT, .width = w, .height = h,
                                                    .usage = VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT}, &gb->depth);
    gb->width = w;
    gb->height = h;
    return r;
}

bn_result gbuffer_create(gpu_context *ctx, uint32_t width, uint32_t height, gbuffer *gb)
{
    memset(gb, 0, sizeof *gb);
    bn_result r = make_targets(ctx, gb, width, height);
    if (r) goto fail;
    gpu_binding b[] = {{BIND_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                       {BIND_MATERIALS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                       {BIND_BASE_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_EMISSIVE_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_NORMAL_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_OCCLUSION_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_MR_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_ANISO_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    const shader_blob *vs = &shader_blobs[SHADER_gbuffer_vert], *fs = &shader_blobs[SHADER_gbuffer_frag];
    gpu_graphics_desc d = {.name = "gbuffer.culled", .vert = {vs->name, vs->code, vs->size}, .frag = {fs->name, fs->code, fs->size},
                           .bindings = b, .binding_count = 8, .push_size = sizeof(gpu_draw_push),
                           .attrs = gpu_scene_vertex_attrs, .attr_count = GPU_SCENE_STREAMS, .color_formats = formats, .color_count = GB_TARGETS,
                           .depth_format = VK_FORMAT_D32_SFLOAT, .cull = VK_CULL_MODE_BACK_BIT, .depth_test = true, .depth_write = true};
    if ((r = gpu_graphics_pipeline_create(ctx, &d, &gb->culled))) goto fail;
    d.name = "gbuffer.double_sided";
    d.cull = VK_CULL_MODE_NONE;
    if ((r = gpu_graphics_pipeline_create(ctx, &d, &gb->double_sided))) goto fail;
    return BN_OK;
fail:
    gbuffer_destroy(ctx, gb);
    return r;
}

bn_result gbuffer_resize(gpu_context *ctx, gbuffer *gb, uint32_t width, uint32_t height)
{
    destroy_targets(ctx, gb);
    return make_targets(ctx, gb, width, height);
}

void gbuffer_destroy(gpu_context *ctx, gbuffer *gb)
{
    destroy_targets(ctx, gb);
    gpu_pipeline_destroy(ctx, &gb->culled);
    gpu_pipeline_destroy(ctx, &gb->double_sided);
    memset(gb, 0, sizeof *gb);
}

void gbuffer_record(const gpu_context *ctx, VkCommandBuffer cmd, gbuffer *gb, const gpu_scene *g, const gpu_buffer *frame_ubo)
{
    const scene *s = g->src;
    gpu_render_begin(ctx, cmd, &(gpu_render_desc){.color = {&gb->albedo, &gb->normal, &gb->position, &gb->emissive, &gb->aniso},
                                                  .color_count = GB_TARGETS, .depth = &gb->depth, .clear = true});
    gpu_scene_bind_geometry(cmd, g);
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const scene_surface *surf = &s->surfaces[i];
        if (!surf->index_count) continue;
        const scene_material *m = &s->materials[surf->material];
        const gpu_pipeline *p = m->double_sided ? &gb->double_sided : &gb->culled;
        int bt = m->base_color_texture, et = m->emissive_texture, nt = m->normal_texture, ot = m->occlusion_texture;
        int mt = m->metallic_roughness_texture, at = m->anisotropy_texture;
        gpu_descriptor d[8] = {
            {.binding = BIND_FRAME, .buffer = frame_ubo},
            {.binding = BIND_MATERIALS, .buffer = &g->materials},
            {.binding = BIND_BASE_TEX, .image = bt >= 0 ? &g->textures[bt] : &g->white, .sampler = bt >= 0 ? g->samplers[bt] : g->default_sampler},
            {.binding = BIND_EMISSIVE_TEX, .image = et >= 0 ? &g->textures[et] : &g->white, .sampler = et >= 0 ? g->samplers[et] : g->default_sampler},
            {.binding = BIND_NORMAL_TEX, .image = nt >= 0 ? &g->textures[nt] : &g->white, .sampler = nt >= 0 ? g->samplers[nt] : g->default_sampler},
            {.binding = BIND_OCCLUSION_TEX, .image = ot >= 0 ? &g->textures[ot] : &g->white, .sampler = ot >= 0 ? g->samplers[ot] : g->default_sampler},
            {.binding = BIND_MR_TEX, .image = mt >= 0 ? &g->textures[mt] : &g->white, .sampler = mt >= 0 ? g->samplers[mt] : g->default_sampler},
            {.binding = BIND_ANISO_TEX, .image = at >= 0 ? &g->textures[at] : &g->white, .sampler = at >= 0 ? g->samplers[at] : g->default_sampler},
        };
        gpu_bind(ctx, cmd, p, d, 8);
        gpu_draw_push push = {.material = (uint32_t)surf->material};
        gpu_push_constants(cmd, p, &push, sizeof push);
        vkCmdDrawIndexed(cmd, surf->index_count, 1, surf->first_index, 0, 0);
    }
    gpu_render_end(cmd);
    gpu_barriers b = {0};
    gpu_image *out[GB_TARGETS + 1] = {&gb->albedo, &gb->normal, &gb->position, &gb->emissive, &gb->aniso, &gb->depth};
    for (int i = 0; i < GB_TARGETS + 1; i++) gpu_barriers_sampled(&b, out[i]);
    gpu_barriers_record(cmd, &b);
}
