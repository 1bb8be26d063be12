#include "passes/gpu_scene.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "scene/tangent.h"

const gpu_vertex_attr gpu_scene_vertex_attrs[GPU_SCENE_STREAMS] = {
    {0, VK_FORMAT_R32G32B32_SFLOAT, 12},
    {1, VK_FORMAT_R32G32B32_SFLOAT, 12},
    {2, VK_FORMAT_R32G32_SFLOAT, 8},
    {3, VK_FORMAT_R32G32B32A32_SFLOAT, 16},
    {4, VK_FORMAT_R32G32B32A32_SFLOAT, 16},
    {5, VK_FORMAT_R32G32_SFLOAT, 8},
};

static bn_result stream(gpu_context *ctx, const char *name, const void *data, size_t size, VkBufferUsageFlags usage,
                        gpu_buffer *out)
{
    static const float zero[4];
    if (!size) data = zero, size = sizeof zero; // empty scenes still bind valid buffers
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size, .usage = usage | VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                     .data = data}, out);
}

// A texture slot's UV transform as gpu_material's two rows (shared.h), the expanded matrix of scene_uv_apply.
static void uv_rows(const scene_uv_transform *t, gvec4 rows[2])
{
    float c = cosf(t->rotation), s = sinf(t->rotation);
    rows[0] = (gvec4){c * t->scale[0], s * t->scale[1], t->offset[0], (float)t->texcoord};
    rows[1] = (gvec4){-s * t->scale[0], c * t->scale[1], t->offset[1], 0};
}

// Tangents for the G-buffer's normal maps; a scene without them (built-ins) gets any frame around each normal.
static bn_result tangent_stream(gpu_context *ctx, const scene *s, gpu_buffer *out)
{
    if (s->tangents) return stream(ctx, "scene.tangents", s->tangents, (size_t)s->vertex_count * 16, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, out);
    float *t = bn_xcalloc((size_t)s->vertex_count + 1, 16);
    for (uint32_t v = 0; v < s->vertex_count; v++) scene_tangent_any(s->normals + 3 * (size_t)v, t + 4 * (size_t)v), t[4 * (size_t)v + 3] = 1;
    bn_result r = stream(ctx, "scene.tangents", t, (size_t)s->vertex_count * 16, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, out);
    free(t);
    return r;
}

static bn_result texcoord1_stream(gpu_context *ctx, const scene *s, gpu_buffer *out)
{
    if (s->texcoords1) return stream(ctx, "scene.texcoords1", s->texcoords1, (size_t)s->vertex_count * 8, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, out);
    float *t = bn_xcalloc((size_t)s->vertex_count + 1, 8);
    bn_result r = stream(ctx, "scene.texcoords1", t, (size_t)s->vertex_count * 8, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, out);
    free(t);
    return r;
}

// Normal, occlusion, metallic-roughness and anisotropy maps are data, not colour: a texture only they use is uploaded UNORM (no sRGB decode). One
// that a material also uses as colour stays sRGB (said once: its data is then decoded as colour).
static bool texture_is_linear(const scene *s, uint32_t t)
{
    bool normal = false, colour = false;
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        normal = normal || m->normal_texture == (int)t || m->occlusion_texture == (int)t || m->metallic_roughness_texture == (int)t ||
                 m->anisotropy_texture == (int)t;
        colour = colour || m->base_color_texture == (int)t || m->emissive_texture == (int)t;
    }
    if (normal && colour) log_warn("scene texture %u is a normal or occlusion map and a colour texture: the G-buffer reads it as sRGB", t);
    return normal && !colour;
}

gpu_light gpu_light_from_scene(const scene_light *l, int first_shadow_view, int shadow_view_count)
{
    gpu_light g = {0};
    g.position_range = (gvec4){l->position[0], l->position[1], l->position[2], l->range};
    float type = l->type == SCENE_LIGHT_DIRECTIONAL ? LIGHT_DIRECTIONAL : l->type == SCENE_LIGHT_POINT ? LIGHT_POINT : LIGHT_SPOT;
    g.direction_type = (gvec4){l->direction[0], l->direction[1], l->direction[2], type};
    g.color = (gvec4){l->color[0] * l->intensity, l->color[1] * l->intensity, l->color[2] * l->intensity, 0};
    // KHR_lights_punctual's recommended cone falloff, as scale and offset on cos(angle).
    float ci = cosf(l->inner_cone), co = cosf(l->outer_cone);
    float scale = 1.0f / fmaxf(0.001f, ci - co);
    g.spot = (gvec4){scale, -co * scale, (float)first_shadow_view, (float)shadow_view_count};
    return g;
}

bn_result gpu_scene_create(gpu_context *ctx, const scene *s, gpu_scene *g)
{
    memset(g, 0, sizeof *g);
    g->src = s;
    size_t nv = s->vertex_count;
    VkBufferUsageFlags vb = VK_BUFFER_USAGE_VERTEX_BUFFER_BIT;
    bn_result r;
    if ((r = stream(ctx, "scene.positions", s->positions, nv * 12, vb, &g->positions)) ||
        (r = stream(ctx, "scene.normals", s->normals, nv * 12, vb, &g->normals)) ||
        (r = stream(ctx, "scene.texcoords", s->texcoords, nv * 8, vb, &g->texcoords)) ||
        (r = stream(ctx, "scene.colors", s->colors, nv * 16, vb, &g->colors)) || (r = tangent_stream(ctx, s, &g->tangents)) ||
        (r = texcoord1_stream(ctx, s, &g->texcoords1)) ||
        (r = stream(ctx, "scene.indices", s->indices, (size_t)s->index_count * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT, &g->indices)))
        goto fail;

    gpu_material *mats = bn_xcalloc(s->material_count ? s->material_count : 1, sizeof *mats);
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        mats[i].base_color = (gvec4){m->base_color[0], m->base_color[1], m->base_color[2], m->base_color[3]};
        mats[i].emissive = (gvec4){m->emissive[0], m->emissive[1], m->emissive[2], 0};
        mats[i].params = (gvec4){m->metallic, m->roughness, m->alpha_cutoff, m->normal_scale};
        mats[i].flags.x = (m->unlit ? MATERIAL_UNLIT : 0) | (m->alpha_mode == SCENE_ALPHA_MASK ? MATERIAL_ALPHA_MASK : 0) |
                          (m->double_sided ? MATERIAL_DOUBLE_SIDED : 0);
        mats[i].flags.y = m->base_color_texture >= 0;
        mats[i].flags.z = m->emissive_texture >= 0;
        mats[i].flags.w = m->normal_texture >= 0;
        uv_rows(&m->uv[SCENE_TEX_BASE_COLOR], mats[i].uv_base);
        uv_rows(&m->uv[SCENE_TEX_EMISSIVE], mats[i].uv_emissive);
        uv_rows(&m->uv[SCENE_TEX_NORMAL], mats[i].uv_normal);
        uv_rows(&m->uv[SCENE_TEX_OCCLUSION], mats[i].uv_occlusion);
        mats[i].params2 = (gvec4){m->occlusion_strength, 0, 0, 0};
        if (m->occlusion_texture >= 0) mats[i].flags.x |= MATERIAL_OCCLUSION;
        uv_rows(&m->uv[SCENE_TEX_METALLIC_ROUGHNESS], mats[i].uv_mr);
        if (m->metallic_roughness_texture >= 0) mats[i].flags.x |= MATERIAL_MR;
        mats[i].aniso = (gvec4){m->anisotropy_strength, m->anisotropy_rotation, 0, 0};
        uv_rows(&m->uv[SCENE_TEX_ANISOTROPY], mats[i].uv_aniso);
        if (m->anisotropy_texture >= 0) mats[i].flags.x |= MATERIAL_ANISO;
    }
    r = stream(ctx, "scene.materials", mats, sizeof *mats * (s->material_count ? s->material_count : 1), 0, &g->materials);
    free(mats);
    if (r) goto fail;

    g->light_count = s->light_count;
    size_t lsize = sizeof(gpu_light) * (s->light_count ? s->light_count : 1);
    if ((r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "scene.lights", .size = lsize, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &g->lights)))
        goto fail;

    static const uint8_t white[4] = {255, 255, 255, 255};
    if ((r = gpu_image_create(ctx, &(gpu_image_desc){.name = "scene.white", .format = VK_FORMAT_R8G8B8A8_SRGB, .width = 1, .height = 1,
                                                     .usage = VK_IMAGE_USAGE_SAMPLED_BIT, .data = white}, &g->white)) ||
        (r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "scene.sampler", .filter = VK_FILTER_LINEAR}, &g->default_sampler)))
        goto fail;
    g->textures = bn_xcalloc(s->texture_count ? s->texture_count : 1, sizeof *g->textures);
    g->samplers = bn_xcalloc(s->texture_count ? s->texture_count : 1, sizeof *g->samplers);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        const scene_texture *t = &s->textures[i];
        char name[96];
        snprintf(name, sizeof name, "scene.texture[%u]:%s", i, t->name);
        VkFormat format = texture_is_linear(s, i) ? VK_FORMAT_R8G8B8A8_UNORM : VK_FORMAT_R8G8B8A8_SRGB;
        if ((r = gpu_image_create(ctx, &(gpu_image_desc){.name = name, .format = format, .width = t->width,
                                                         .height = t->height, .usage = VK_IMAGE_USAGE_SAMPLED_BIT, .data = t->rgba8},
                                  &g->textures[i])))
            goto fail;
        static const VkSamplerAddressMode wrap[] = {VK_SAMPLER_ADDRESS_MODE_REPEAT, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                    VK_SAMPLER_ADDRESS_MODE_MIRRORED_REPEAT};
        if ((r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = name, .filter = t->nearest ? VK_FILTER_NEAREST : VK_FILTER_LINEAR,
                                                             .address = wrap[t->wrap_s], .address_v = wrap[t->wrap_t]}, &g->samplers[i])))
            goto fail;
    }
    return BN_OK;
fail:
    gpu_scene_destroy(ctx, g);
    return r;
}

void gpu_scene_destroy(gpu_context *ctx, gpu_scene *g)
{
    gpu_buffer_destroy(ctx, &g->positions);
    gpu_buffer_destroy(ctx, &g->normals);
    gpu_buffer_destroy(ctx, &g->texcoords);
    gpu_buffer_destroy(ctx, &g->colors);
    gpu_buffer_destroy(ctx, &g->tangents);
    gpu_buffer_destroy(ctx, &g->texcoords1);
    gpu_buffer_destroy(ctx, &g->indices);
    gpu_buffer_destroy(ctx, &g->materials);
    gpu_buffer_destroy(ctx, &g->lights);
    if (g->textures && g->src)
        for (uint32_t i = 0; i < g->src->texture_count; i++) {
            gpu_image_destroy(ctx, &g->textures[i]);
            gpu_sampler_destroy(ctx, g->samplers[i]);
        }
    free(g->textures);
    free(g->samplers);
    gpu_image_destroy(ctx, &g->white);
    gpu_sampler_destroy(ctx, g->default_sampler);
    memset(g, 0, sizeof *g);
}

void gpu_scene_update_lights(const gpu_context *ctx, VkCommandBuffer cmd, gpu_scene *g, const int *first_shadow_view)
{
    const scene *s = g->src;
    if (!s->light_count) return;
    gpu_light lights[256];
    uint32_t n = s->light_count < 256 ? s->light_count : 256;
    for (uint32_t i = 0; i < n; i++) {
        int first = first_shadow_view ? first_shadow_view[i] : -1;
        int count = first < 0 ? 0 : s->lights[i].type == SCENE_LIGHT_POINT ? 6 : 1;
        lights[i] = gpu_light_from_scene(&s->lights[i], first, count);
    }
    // An inline update: no host write can race a frame still reading the buffer (the raster lighting dispatch).
    gpu_cmd_update_buffer(cmd, &g->lights, lights, n * sizeof(gpu_light), VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                          VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
    (void)ctx;
}

void gpu_scene_bind_geometry(VkCommandBuffer cmd, const gpu_scene *g)
{
    VkBuffer b[GPU_SCENE_STREAMS] = {g->positions.buffer, g->normals.buffer, g->texcoords.buffer,
                                     g->colors.buffer,    g->tangents.buffer, g->texcoords1.buffer};
    VkDeviceSize off[GPU_SCENE_STREAMS] = {0};
    vkCmdBindVertexBuffers(cmd, 0, GPU_SCENE_STREAMS, b, off);
    vkCmdBindIndexBuffer(cmd, g->indices.buffer, 0, VK_INDEX_TYPE_UINT32);
}
