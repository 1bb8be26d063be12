#include "passes/raster.h"

#include <string.h>

#include "core/log.h"
#include "shaders_gen.h"

#define X_NAME(id, name) name,
const char *const raster_scope_names[RASTER_SCOPE_COUNT] = {RASTER_SCOPES(X_NAME)};
#undef X_NAME

static bn_result make_hdr(gpu_context *ctx, raster_renderer *r)
{
    return gpu_image_create(ctx, &(gpu_image_desc){.name = "raster.hdr", .format = VK_FORMAT_R32G32B32A32_SFLOAT,
                                                   .width = r->settings.width, .height = r->settings.height,
                                                   .usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT}, &r->hdr);
}

bn_result raster_create(gpu_context *ctx, const gpu_scene *g, const raster_settings *s, raster_renderer *r)
{
    memset(r, 0, sizeof *r);
    r->settings = *s;
    if (!r->settings.shadow_size) r->settings.shadow_size = 1024;
    bn_result res;
    if ((res = gbuffer_create(ctx, s->width, s->height, &r->gb)) ||
        (res = shadow_maps_create(ctx, g->src, r->settings.shadow_size, &r->shadows)) || (res = make_hdr(ctx, r)) ||
        (res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "raster.frame", .size = sizeof(gpu_frame), .usage = VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT}, &r->frame_ubo)) ||
        (res = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "raster.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &r->nearest)) ||
        (res = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "raster.timer", .scope_names = raster_scope_names,
                                                       .scope_count = RASTER_SCOPE_COUNT, .slots = s->timer_slots}, &r->timer)))
        goto fail;
    static const float zero[4];
    for (int i = 0; i < 2 && !res; i++)
        res = gpu_image_create(ctx, &(gpu_image_desc){.name = i ? "raster.ibl_standin.dfg" : "raster.ibl_standin.specular",
                                                      .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = 1, .height = 1, .array = !i,
                                                      .usage = VK_IMAGE_USAGE_SAMPLED_BIT, .data = zero}, &r->ibl_standin[i]);
    if (res) goto fail;
    gpu_binding b[] = {{BIND_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                       {BIND_LIGHTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                       {BIND_SHADOW_VIEWS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                       {BIND_SHADOW_MAP, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_GB_ALBEDO, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_GB_NORMAL, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_GB_POSITION, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_GB_EMISSIVE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_ENV, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_OUT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                       {BIND_IBL_SPECULAR, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_IBL_DFG, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                       {BIND_GB_ANISO, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    const shader_blob *cs = &shader_blobs[SHADER_lighting_comp];
    if ((res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "raster.lighting", .shader = {cs->name, cs->code, cs->size},
                                                                     .bindings = b, .binding_count = 13}, &r->lighting)))
        goto fail;
    r->shadows_dirty = true;
    return BN_OK;
fail:
    raster_destroy(ctx, r);
    return res;
}

void raster_destroy(gpu_context *ctx, raster_renderer *r)
{
    gbuffer_destroy(ctx, &r->gb);
    shadow_maps_destroy(ctx, &r->shadows);
    gpu_pipeline_destroy(ctx, &r->lighting);
    gpu_image_destroy(ctx, &r->hdr);
    gpu_buffer_destroy(ctx, &r->frame_ubo);
    gpu_sampler_destroy(ctx, r->nearest);
    gpu_timer_destroy(ctx, &r->timer);
    gpu_ibl_destroy(ctx, &r->ibl);
    for (int i = 0; i < 2; i++) gpu_image_destroy(ctx, &r->ibl_standin[i]);
    memset(r, 0, sizeof *r);
}

bool raster_scene_wants_gltf(const scene *s)
{
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        if (!m->unlit && (m->metallic > 0 || m->roughness < 1 || m->metallic_roughness_texture >= 0)) return true;
    }
    return false;
}

bn_result raster_prepare_ibl(gpu_context *ctx, raster_renderer *r, const gpu_environment *env)
{
    if (!r->settings.gltf || !env || !env->present || env->generation == r->ibl_generation) return BN_OK;
    if (r->ibl_generation) gpu_wait_idle(ctx); // frames in flight may still read the old one (the viewer)
    gpu_ibl_destroy(ctx, &r->ibl);
    r->ibl_generation = 0;
    gpu_ibl_desc d = r->settings.ibl;
    if (!d.name) d.name = "raster.ibl";
    bn_result res = gpu_ibl_create(ctx, env, &d, &r->ibl);
    if (!res) r->ibl_generation = env->generation;
    return res;
}

bn_result raster_resize(gpu_context *ctx, raster_renderer *r, uint32_t width, uint32_t height)
{
    gpu_wait_idle(ctx);
    r->settings.width = width;
    r->settings.height = height;
    gpu_image_destroy(ctx, &r->hdr);
    bn_result res = gbuffer_resize(ctx, &r->gb, width, height);
    return res ? res : make_hdr(ctx, r);
}

void raster_frame_uniforms(const render_camera *cam, const gpu_environment *env, uint32_t light_count, uint32_t flags,
                           const raster_settings *s, gpu_frame *f)
{
    memset(f, 0, sizeof *f);
    memcpy(f->view_proj.m, cam->view_proj.m, sizeof f->view_proj.m);
    memcpy(f->inv_view_proj.m, cam->inv_view_proj.m, sizeof f->inv_view_proj.m);
    f->camera_pos = (gvec4){cam->position.x, cam->position.y, cam->position.z, 1};
    f->size = (guvec4){cam->width, cam->height, light_count, flags | (env && env->present ? FRAME_HAS_ENV : 0)};
    f->env = (gvec4){env ? env->scale : 0, (float)(s ? s->pcf_radius : 1), s && s->normal_offset > 0 ? s->normal_offset : 1.5f,
                     (float)(s && s->gltf ? (s->ibl.layers ? s->ibl.layers : IBL_LAYERS) : 0)};
    if (s && s->gltf) f->size.w |= FRAME_GLTF;
    // GLSL mat3(m) of a column-major mat4: the map direction is R^T * world direction.
    float *m = f->env_from_world.m;
    m[15] = 1;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) m[c * 4 + r] = env ? (float)env->rotation[c][r] : (float)(r == c);
    if (env && env->present && !(s && s->no_ambient)) {
        f->size.w |= FRAME_SH_AMBIENT;
        for (int i = 0; i < 9; i++)
            f->sh_irradiance[i] = (gvec4){env->sh_irradiance[i][0], env->sh_irradiance[i][1], env->sh_irradiance[i][2], 0};
    }
}

void raster_record(gpu_context *ctx, VkCommandBuffer cmd, raster_renderer *r, gpu_scene *g, const gpu_environment *env,
                   const render_camera *cam)
{
    const raster_settings *s = &r->settings;
    uint32_t flags = (s->no_shadows ? FRAME_NO_SHADOWS : 0) | (s->no_direct ? FRAME_NO_DIRECT : 0);
    gpu_frame frame;
    raster_frame_uniforms(cam, env, g->light_count < 256 ? g->light_count : 256, flags, s, &frame);
    // Read by the G-buffer's draws and the lighting dispatch.
    gpu_cmd_update_buffer(cmd, &r->frame_ubo, &frame, sizeof frame,
                          VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                          VK_ACCESS_2_UNIFORM_READ_BIT);

    gpu_timer_begin(ctx, &r->timer, cmd, RASTER_SHADOW);
    if (r->shadows_dirty) {
        shadow_maps_update(ctx, cmd, &r->shadows, g->src);
        gpu_scene_update_lights(ctx, cmd, g, r->shadows.first_view);
        if (!s->no_shadows) shadow_maps_record(ctx, cmd, &r->shadows, g);
        r->shadows_dirty = false;
    }
    gpu_timer_end(ctx, &r->timer, cmd, RASTER_SHADOW);

    gpu_timer_begin(ctx, &r->timer, cmd, RASTER_GBUFFER);
    gbuffer_record(ctx, cmd, &r->gb, g, &r->frame_ubo);
    gpu_timer_end(ctx, &r->timer, cmd, RASTER_GBUFFER);

    gpu_timer_begin(ctx, &r->timer, cmd, RASTER_LIGHTING);
    gpu_image_to_storage(ctx, cmd, &r->hdr);
    // The split sum reads the ibl raster_prepare_ibl made; without one (no map, or its prefilter failed and the
    // caller said so) the stand-ins, whose specular environment term is black.
    bool ibl = s->gltf && env->present && r->ibl_generation != 0;
    gpu_descriptor d[] = {
        {.binding = BIND_FRAME, .buffer = &r->frame_ubo},
        {.binding = BIND_LIGHTS, .buffer = &g->lights},
        {.binding = BIND_SHADOW_VIEWS, .buffer = &r->shadows.views_buffer},
        {.binding = BIND_SHADOW_MAP, .image = &r->shadows.depth, .sampler = r->shadows.compare_sampler},
        {.binding = BIND_GB_ALBEDO, .image = &r->gb.albedo, .sampler = r->nearest},
        {.binding = BIND_GB_NORMAL, .image = &r->gb.normal, .sampler = r->nearest},
        {.binding = BIND_GB_POSITION, .image = &r->gb.position, .sampler = r->nearest},
        {.binding = BIND_GB_EMISSIVE, .image = &r->gb.emissive, .sampler = r->nearest},
        {.binding = BIND_ENV, .image = &env->latlong, .sampler = env->sampler},
        {.binding = BIND_OUT, .image = &r->hdr},
        {.binding = BIND_IBL_SPECULAR, .image = ibl ? &r->ibl.specular : &r->ibl_standin[0], .sampler = ibl ? r->ibl.sampler : r->nearest},
        {.binding = BIND_IBL_DFG, .image = ibl ? &r->ibl.dfg : &r->ibl_standin[1], .sampler = ibl ? r->ibl.sampler : r->nearest},
        {.binding = BIND_GB_ANISO, .image = &r->gb.aniso, .sampler = r->nearest},
    };
    gpu_bind(ctx, cmd, &r->lighting, d, 13);
    vkCmdDispatch(cmd, gpu_groups(s->width, 8), gpu_groups(s->height, 8), 1);
    gpu_image_to_sampled(ctx, cmd, &r->hdr);
    gpu_timer_end(ctx, &r->timer, cmd, RASTER_LIGHTING);
}
