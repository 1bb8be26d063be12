#include "passes/prt_render.h"

#include <stdlib.h>
#include <string.h>

#include "passes/prt_bake.h"
#include "passes/raster.h"
#include "shaders_gen.h"
#include "shared.h"

#define X_NAME(id, name) name,
const char *const prt_scope_names[PRT_SCOPE_COUNT] = {PRT_SCOPES(X_NAME)};
#undef X_NAME

_Static_assert(sizeof(((prt_render_params *)0)->light) / sizeof(gvec4) == PRT_RENDER_MAX_TERMS, "the lighting block's size");

static const VkFormat k_hdr_format = VK_FORMAT_R32G32B32A32_SFLOAT;

const char *prt_shading_name(prt_shading s) { return s == PRT_SHADING_PIXEL ? "pixel" : "vertex"; }

static void destroy_targets(gpu_context *ctx, prt_renderer *r)
{
    gpu_image_destroy(ctx, &r->hdr);
    gpu_image_destroy(ctx, &r->depth);
}

static bn_result make_targets(gpu_context *ctx, prt_renderer *r, uint32_t w, uint32_t h)
{
    r->settings.width = w, r->settings.height = h;
    bn_result res = gpu_image_create(ctx, &(gpu_image_desc){.name = "prt.hdr", .format = k_hdr_format, .width = w, .height = h,
                                                            .usage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT |
                                                                     VK_IMAGE_USAGE_STORAGE_BIT}, &r->hdr);
    if (!res)
        res = gpu_image_create(ctx, &(gpu_image_desc){.name = "prt.depth", .format = VK_FORMAT_D32_SFLOAT, .width = w, .height = h,
                                                      .usage = VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT}, &r->depth);
    return res;
}

static void destroy_pipelines(gpu_context *ctx, prt_renderer *r)
{
    gpu_pipeline_destroy(ctx, &r->shade);
    gpu_pipeline_destroy(ctx, &r->background);
    for (int i = 0; i < 2; i++) {
        gpu_pipeline_destroy(ctx, &r->draw_vertex[i]);
        gpu_pipeline_destroy(ctx, &r->draw_pixel[i]);
    }
}

static gpu_shader blob(int id) { return (gpu_shader){shader_blobs[id].name, shader_blobs[id].code, shader_blobs[id].size}; }

static bn_result make_pipelines(gpu_context *ctx, prt_renderer *r)
{
    destroy_pipelines(ctx, r);
    uint32_t spec[6] = {(uint32_t)r->settings.order, r->channels, r->glossy ? (r->settings.gltf ? 2u : 1u) : 0u, (uint32_t)r->data_order, r->settings.light_only, r->terms};
    const VkDescriptorType SB = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, UB = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
                           TEX = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    gpu_binding shade_b[] = {{PRT_BIND_PARAMS, UB}, {PRT_BIND_TRANSPORT, SB}, {PRT_BIND_GLOSSY, SB},
                             {PRT_BIND_SHADED, SB}, {PRT_BIND_VERTICES, SB}, {PRT_BIND_SH, SB}};
    bn_result res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt.shade", .shader = blob(SHADER_prt_shade_comp),
                                                                          .bindings = shade_b, .binding_count = 6, .spec = spec,
                                                                          .spec_count = 6}, &r->shade);
    gpu_binding bg_b[] = {{BIND_FRAME, UB}, {BIND_ENV, TEX}};
    if (!res)
        res = gpu_graphics_pipeline_create(ctx, &(gpu_graphics_desc){.name = "prt.background", .vert = blob(SHADER_fullscreen_vert),
                                                                     .frag = blob(SHADER_prt_background_frag), .bindings = bg_b,
                                                                     .binding_count = 2, .color_formats = &k_hdr_format, .color_count = 1,
                                                                     .depth_format = VK_FORMAT_D32_SFLOAT}, &r->background);
    gpu_binding draw_b[] = {{BIND_FRAME, UB},        {BIND_MATERIALS, SB},     {BIND_BASE_TEX, TEX},  {BIND_EMISSIVE_TEX, TEX},
                            {PRT_BIND_PARAMS, UB},   {PRT_BIND_TRANSPORT, SB}, {PRT_BIND_SHADED, SB}, {PRT_BIND_INDICES, SB},
                            {PRT_BIND_VERTICES, SB}, {PRT_BIND_SH, SB}};
    for (int ds = 0; ds < 2 && !res; ds++) {
        gpu_graphics_desc d = {.name = ds ? "prt.draw_vertex_double_sided" : "prt.draw_vertex", .vert = blob(SHADER_prt_vertex_vert),
                               .frag = blob(SHADER_prt_vertex_frag), .bindings = draw_b, .binding_count = 10,
                               .push_size = sizeof(gpu_draw_push), .spec = spec, .spec_count = 6, .attrs = gpu_scene_vertex_attrs,
                               .attr_count = 4, .color_formats = &k_hdr_format, .color_count = 1,
                               .depth_format = VK_FORMAT_D32_SFLOAT, .cull = ds ? VK_CULL_MODE_NONE : VK_CULL_MODE_BACK_BIT,
                               .depth_test = true, .depth_write = true};
        res = gpu_graphics_pipeline_create(ctx, &d, &r->draw_vertex[ds]);
        if (res) break;
        d.name = ds ? "prt.draw_pixel_double_sided" : "prt.draw_pixel";
        d.vert = blob(SHADER_prt_pixel_vert), d.frag = blob(SHADER_prt_pixel_frag);
        d.attrs = NULL, d.attr_count = 0;
        res = gpu_graphics_pipeline_create(ctx, &d, &r->draw_pixel[ds]);
    }
    return res;
}

static bn_result buffer(gpu_context *ctx, const char *name, uint64_t size, VkBufferUsageFlags usage, const void *data, gpu_buffer *out)
{
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size ? size : 16, .usage = usage, .data = size ? data : NULL}, out);
}

// The bake mesh m with the SH transport `diffuse` (and `glossy`) of order `order`; diffuse NULL: no transport
// (prt_renderer_create_mesh: another basis's shading writes `shaded`).
// terms > 0: `diffuse` holds `terms` one-channel coefficients per vertex of another basis (order 0).
// glossy_layout: `shaded` and the draws of a glossy transport (glossy may still be NULL: another shading writes it).
static bn_result create(gpu_context *ctx, const prt_mesh *m, int order, uint32_t terms, uint32_t channels, const float *diffuse,
                        const float *glossy, bool glossy_layout, const prt_render_settings *s, prt_renderer *out)
{
    memset(out, 0, sizeof *out);
    out->settings = *s;
    out->terms = terms;
    out->data_order = order;
    out->channels = channels;
    out->glossy = glossy != NULL || glossy_layout;
    if (out->settings.order <= 0 || out->settings.order > out->data_order) out->settings.order = out->data_order;
    out->vertex_count = m->vertex_count, out->index_count = m->index_count, out->surface_count = m->surface_count;
    out->surfaces = bn_xcalloc(m->surface_count ? m->surface_count : 1, sizeof *out->surfaces);
    memcpy(out->surfaces, m->surfaces, m->surface_count * sizeof *out->surfaces);
    sh_coeffs_zero(&out->light, SH_MAX_ORDER);
    size_t v = m->vertex_count;
    const VkBufferUsageFlags VB = VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, SB = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    float *vdata = bn_try_alloc(v * 9, sizeof(float), "PRT vertex data");
    if (!vdata) return BN_EFAIL;
    memcpy(vdata, m->positions, v * 12);
    memcpy(vdata + 3 * v, m->texcoords, v * 8);
    memcpy(vdata + 5 * v, m->colors, v * 16);
    float table[PRT_SH_TABLE_FLOATS];
    prt_sh_table_floats(table);
    size_t nd = terms ? terms : prt_diffuse_floats(order, channels), ng = prt_glossy_floats(order, channels);
    bn_result r;
    if ((r = buffer(ctx, "prt.positions", v * 12, VB | SB, m->positions, &out->positions)) ||
        (r = buffer(ctx, "prt.normals", v * 12, VB, m->normals, &out->normals)) ||
        (r = buffer(ctx, "prt.texcoords", v * 8, VB, m->texcoords, &out->texcoords)) ||
        (r = buffer(ctx, "prt.colors", v * 16, VB, m->colors, &out->colors)) ||
        (r = buffer(ctx, "prt.indices", (uint64_t)m->index_count * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT | SB, m->indices, &out->indices)) ||
        (r = buffer(ctx, "prt.vertex_data", v * 36, SB, vdata, &out->vertex_data)) ||
        (r = buffer(ctx, "prt.transport", diffuse ? v * nd * 4 : 16, SB, diffuse, &out->transport)) ||
        (r = buffer(ctx, "prt.glossy", glossy ? v * ng * 4 : 16, SB, glossy, &out->glossy_transport)) ||
        (r = buffer(ctx, "prt.shaded", v * 16 * PRT_SHADED_STRIDE(out->glossy, (uint64_t)order), SB, NULL, &out->shaded)) ||
        (r = buffer(ctx, "prt.params", sizeof(prt_render_params), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, NULL, &out->params)) ||
        (r = buffer(ctx, "prt.sh_table", sizeof table, SB, table, &out->sh_table)) ||
        (r = buffer(ctx, "prt.frame", sizeof(gpu_frame), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, NULL, &out->frame_ubo)) ||
        (r = make_targets(ctx, out, s->width, s->height)) || (r = make_pipelines(ctx, out)) ||
        (r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "prt.timer", .scope_names = prt_scope_names, .scope_count = PRT_SCOPE_COUNT,
                                                     .slots = s->timer_slots}, &out->timer))) {
        free(vdata);
        prt_renderer_destroy(ctx, out);
        return r;
    }
    free(vdata);
    return BN_OK;
}

bn_result prt_renderer_create(gpu_context *ctx, const prt_data *d, const prt_render_settings *s, prt_renderer *out)
{
    return create(ctx, &d->mesh, d->settings.order, 0, d->channels, d->diffuse, d->glossy, false, s, out);
}

bn_result prt_renderer_create_terms(gpu_context *ctx, const prt_mesh *m, uint32_t terms, const float *rows, const prt_render_settings *s,
                                    prt_renderer *out)
{
    if (terms < 1 || terms > PRT_RENDER_MAX_TERMS) {
        log_error("prt renderer: %u coefficients per vertex: the lighting block holds 1..%u", terms, PRT_RENDER_MAX_TERMS);
        return BN_EINPUT;
    }
    if (s->shading != PRT_SHADING_VERTEX) {
        log_error("prt renderer: a basis other than sh is shaded per vertex only");
        return BN_EINPUT;
    }
    prt_render_settings vs = *s;
    vs.order = 0;
    return create(ctx, m, 0, terms, 1, rows, NULL, false, &vs, out);
}

void prt_renderer_set_terms_lighting(prt_renderer *r, const double *light)
{
    for (uint32_t k = 0; k < r->terms; k++)
        for (int c = 0; c < 3; c++) r->term_light[k][c] = light[3 * k + c];
}

bn_result prt_renderer_create_mesh(gpu_context *ctx, const prt_mesh *m, const prt_render_settings *s, prt_renderer *out)
{
    prt_render_settings vs = *s;
    vs.shading = PRT_SHADING_VERTEX, vs.order = 1;
    return create(ctx, m, 1, 0, 1, NULL, NULL, false, &vs, out);
}

bn_result prt_renderer_create_mesh_glossy(gpu_context *ctx, const prt_mesh *m, int order, const prt_render_settings *s, prt_renderer *out)
{
    prt_render_settings vs = *s;
    vs.shading = PRT_SHADING_VERTEX, vs.order = order;
    return create(ctx, m, order, 0, 1, NULL, NULL, true, &vs, out);
}

void prt_renderer_destroy(gpu_context *ctx, prt_renderer *r)
{
    destroy_pipelines(ctx, r);
    destroy_targets(ctx, r);
    gpu_buffer *b[] = {&r->positions, &r->normals, &r->texcoords, &r->colors, &r->indices, &r->vertex_data, &r->transport,
                       &r->glossy_transport, &r->shaded, &r->params, &r->sh_table, &r->frame_ubo};
    for (size_t i = 0; i < sizeof b / sizeof *b; i++) gpu_buffer_destroy(ctx, b[i]);
    gpu_timer_destroy(ctx, &r->timer);
    free(r->surfaces);
    memset(r, 0, sizeof *r);
}

bn_result prt_renderer_resize(gpu_context *ctx, prt_renderer *r, uint32_t width, uint32_t height)
{
    destroy_targets(ctx, r);
    return make_targets(ctx, r, width, height);
}

bn_result prt_renderer_configure(gpu_context *ctx, prt_renderer *r, prt_shading shading, int order)
{
    if (order <= 0 || order > r->data_order) order = r->data_order;
    r->settings.shading = shading;
    if (order == r->settings.order && r->shade.pipeline) return BN_OK;
    r->settings.order = order;
    return make_pipelines(ctx, r);
}

void prt_renderer_set_lighting(prt_renderer *r, const sh_coeffs *light)
{
    sh_coeffs_zero(&r->light, SH_MAX_ORDER);
    for (int k = 0; k < sh_count(light->order); k++) memcpy(r->light.c[k], light->c[k], sizeof light->c[k]);
}

// The SH shading: D (and S) per vertex from the transport and prm.light (prt_shade.comp).
static void record_sh_shade(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *r, void *user)
{
    (void)user;
    gpu_descriptor sd[] = {{.binding = PRT_BIND_PARAMS, .buffer = &r->params},       {.binding = PRT_BIND_TRANSPORT, .buffer = &r->transport},
                           {.binding = PRT_BIND_GLOSSY, .buffer = &r->glossy_transport}, {.binding = PRT_BIND_SHADED, .buffer = &r->shaded},
                           {.binding = PRT_BIND_VERTICES, .buffer = &r->vertex_data}, {.binding = PRT_BIND_SH, .buffer = &r->sh_table}};
    gpu_bind(ctx, cmd, &r->shade, sd, 6);
    vkCmdDispatch(cmd, gpu_groups(r->vertex_count, PRT_SHADE_LOCAL), 1, 1);
}

void prt_record(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *r, const gpu_scene *g, const gpu_environment *env,
                const render_camera *cam)
{
    prt_record_shaded_by(ctx, cmd, r, g, env, cam, record_sh_shade, NULL);
}

void prt_record_shaded_by(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *r, const gpu_scene *g, const gpu_environment *env,
                          const render_camera *cam, prt_shade_fn shade, void *user)
{
    gpu_frame frame;
    raster_frame_uniforms(cam, env, 0, 0, NULL, &frame);
    prt_render_params prm;
    memset(&prm, 0, sizeof prm);
    for (int k = 0; k < sh_count(r->settings.order); k++)
        prm.light[k] = (gvec4){(float)r->light.c[k][0], (float)r->light.c[k][1], (float)r->light.c[k][2], 0};
    for (uint32_t k = 0; k < r->terms; k++)
        prm.light[k] = (gvec4){(float)r->term_light[k][0], (float)r->term_light[k][1], (float)r->term_light[k][2], 0};
    prm.counts = (guvec4){r->vertex_count, 3 * r->vertex_count, 5 * r->vertex_count,
                          r->settings.shading == PRT_SHADING_PIXEL ? PRT_FLAG_PIXEL : 0};
    // The eye as a homogeneous point (shared.h prt_params.camera): the position (w 1), or for an orthographic camera
    // the direction towards it (w 0), which is every pixel's view direction.
    prm.camera = cam->ortho ? (gvec4){-cam->forward.x, -cam->forward.y, -cam->forward.z, 0}
                            : (gvec4){cam->position.x, cam->position.y, cam->position.z, 1};
    // Both are read by the draws (vertex and fragment shaders), the parameters also by the shading dispatch.
    VkPipelineStageFlags2 readers =
        VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    gpu_barriers b = {0};
    gpu_barriers_buffer(&b, &r->frame_ubo, readers, VK_ACCESS_2_NONE, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    gpu_barriers_buffer(&b, &r->params, readers, VK_ACCESS_2_NONE, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    gpu_barriers_record(cmd, &b);
    vkCmdUpdateBuffer(cmd, r->frame_ubo.buffer, 0, sizeof frame, &frame);
    vkCmdUpdateBuffer(cmd, r->params.buffer, 0, sizeof prm, &prm);
    gpu_barriers_buffer(&b, &r->frame_ubo, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT, readers, VK_ACCESS_2_UNIFORM_READ_BIT);
    gpu_barriers_buffer(&b, &r->params, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT, readers, VK_ACCESS_2_UNIFORM_READ_BIT);

    gpu_timer_begin(ctx, &r->timer, cmd, PRT_SHADE);
    // The previous frame's draws read `shaded`; this dispatch rewrites it (in the same barrier as the updates').
    gpu_barriers_buffer(&b, &r->shaded, VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_HOST_READ_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_barriers_record(cmd, &b);
    shade(ctx, cmd, r, user);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_timer_end(ctx, &r->timer, cmd, PRT_SHADE);

    gpu_timer_begin(ctx, &r->timer, cmd, PRT_DRAW);
    gpu_render_begin(ctx, cmd, &(gpu_render_desc){.color = {&r->hdr}, .color_count = 1, .depth = &r->depth, .clear = true});
    gpu_descriptor bd[] = {{.binding = BIND_FRAME, .buffer = &r->frame_ubo}, {.binding = BIND_ENV, .image = &env->latlong, .sampler = env->sampler}};
    if (!r->settings.light_only) {
        gpu_bind(ctx, cmd, &r->background, bd, 2);
        vkCmdDraw(cmd, 3, 1, 0, 0);
    }
    bool pixel = r->settings.shading == PRT_SHADING_PIXEL;
    if (!pixel) {
        VkBuffer vb[4] = {r->positions.buffer, r->normals.buffer, r->texcoords.buffer, r->colors.buffer};
        VkDeviceSize off[4] = {0};
        vkCmdBindVertexBuffers(cmd, 0, 4, vb, off);
        vkCmdBindIndexBuffer(cmd, r->indices.buffer, 0, VK_INDEX_TYPE_UINT32);
    }
    const scene *s = g->src;
    for (uint32_t i = 0; i < r->surface_count; i++) {
        const scene_surface *surf = &r->surfaces[i];
        if (!surf->index_count) continue;
        const scene_material *m = &s->materials[surf->material];
        const gpu_pipeline *p = pixel ? &r->draw_pixel[m->double_sided] : &r->draw_vertex[m->double_sided];
        int bt = m->base_color_texture, et = m->emissive_texture;
        gpu_descriptor d[] = {
            {.binding = BIND_FRAME, .buffer = &r->frame_ubo},
            {.binding = BIND_MATERIALS, .buffer = &g->materials},
            {.binding = BIND_BASE_TEX, .image = bt >= 0 ? &g->textures[bt] : &g->white, .sampler = bt >= 0 ? g->samplers[bt] : g->default_sampler},
            {.binding = BIND_EMISSIVE_TEX, .image = et >= 0 ? &g->textures[et] : &g->white, .sampler = et >= 0 ? g->samplers[et] : g->default_sampler},
            {.binding = PRT_BIND_PARAMS, .buffer = &r->params},
            {.binding = PRT_BIND_TRANSPORT, .buffer = &r->transport},
            {.binding = PRT_BIND_SHADED, .buffer = &r->shaded},
            {.binding = PRT_BIND_INDICES, .buffer = &r->indices},
            {.binding = PRT_BIND_VERTICES, .buffer = &r->vertex_data},
            {.binding = PRT_BIND_SH, .buffer = &r->sh_table},
        };
        gpu_bind(ctx, cmd, p, d, 10);
        gpu_draw_push push = {.material = (uint32_t)surf->material};
        gpu_push_constants(cmd, p, &push, sizeof push);
        if (pixel) vkCmdDraw(cmd, surf->index_count, 1, surf->first_index, 0);
        else vkCmdDrawIndexed(cmd, surf->index_count, 1, surf->first_index, 0, 0);
    }
    gpu_render_end(cmd);
    gpu_image_to_sampled(ctx, cmd, &r->hdr);
    gpu_timer_end(ctx, &r->timer, cmd, PRT_DRAW);
}

bn_result prt_renderer_read_diffuse(gpu_context *ctx, const prt_renderer *r, float *rgb)
{
    size_t stride = PRT_SHADED_STRIDE(r->glossy, (size_t)r->data_order);
    float *all = bn_try_alloc((size_t)r->vertex_count * stride * 4, sizeof(float), "PRT shaded readback");
    if (!all) return BN_EFAIL;
    bn_result res = gpu_buffer_readback(ctx, &r->shaded, 0, all, (uint64_t)r->vertex_count * stride * 16);
    for (uint32_t v = 0; !res && v < r->vertex_count; v++) memcpy(rgb + 3 * (size_t)v, all + v * stride * 4, 12);
    free(all);
    return res;
}

bn_result prt_lighting_project(gpu_context *ctx, const gpu_environment *env, int order, sh_coeffs *out)
{
    sh_coeffs_zero(out, order);
    if (!env->present) return BN_OK;
    sh_gpu_projector proj;
    bn_result r = sh_gpu_projector_create(ctx, SH_GPU_AUTO, &proj);
    if (r) return r;
    r = sh_gpu_project(ctx, &proj, SH_GPU_LATLONG, &env->latlong, order, "environment", out, NULL);
    sh_gpu_projector_destroy(ctx, &proj);
    for (int k = 0; !r && k < sh_count(order); k++)
        for (int c = 0; c < 3; c++) out->c[k][c] *= env->scale;
    return r;
}

void prt_lighting_prepare(const sh_coeffs *map_frame, const double rotation[3][3], const sh_window *window, sh_coeffs *out)
{
    sh_rotation rot;
    sh_rotation_init(&rot, map_frame->order, rotation);
    sh_rotation_apply(&rot, map_frame, out);
    if (window) sh_window_apply(window, out);
}
