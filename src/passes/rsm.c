#include "passes/rsm.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "shaders_gen.h"

#define RSM_GATHER_BINDINGS 16 // RSM_BIND_PARAMS .. RSM_BIND_GB_ANISO (shared.h)
#define X_NAME(id, name) name,
const char *const rsm_scope_names[RSM_SCOPE_COUNT] = {RSM_SCOPES(X_NAME)};
#undef X_NAME

static const VkFormat rsm_formats[2] = {VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32G32B32A32_UINT};

static void fill_defaults(rsm_settings *s)
{
    if (!s->rsm_size) s->rsm_size = RSM_DEFAULT_SIZE;
    if (!(s->r_max > 0)) s->r_max = RSM_DEFAULT_RMAX;
    if (!s->lowres) s->lowres = RSM_DEFAULT_LOWRES;
    if (!(s->up_cos > 0)) s->up_cos = RSM_DEFAULT_UP_COS;
    if (!(s->up_plane > 0)) s->up_plane = RSM_DEFAULT_UP_PLANE;
    if (!(s->up_dist > 0)) s->up_dist = RSM_DEFAULT_UP_DIST;
    if (!s->up_min) s->up_min = RSM_DEFAULT_UP_MIN;
    if (!s->pattern) s->pattern = RSM_DEFAULT_PATTERN;
    if (s->pattern == RSM_PATTERN_HASH) s->rotate = true;
    if (!s->filter) s->filter = s->samples ? RSM_DEFAULT_FILTER : RSM_FILTER_NONE;
    if (!s->filter_passes) s->filter_passes = RSM_DEFAULT_FILTER_PASSES;
    if (!(s->filter_normal > 0)) s->filter_normal = RSM_DEFAULT_FILTER_NORMAL;
    if (!(s->filter_plane > 0)) s->filter_plane = RSM_DEFAULT_FILTER_PLANE;
    if (!s->sampling) s->sampling = s->paper_weights ? RSM_SAMPLING_PATTERN : RSM_DEFAULT_SAMPLING; // flux has its own weights
    if (!(s->flux_share > 0)) s->flux_share = RSM_DEFAULT_FLUX_SHARE;
    if (!s->visibility) s->visibility = RSM_DEFAULT_VISIBILITY;
    if (!s->vis_steps) s->vis_steps = RSM_DEFAULT_VIS_STEPS;
    if (!(s->vis_bias > 0)) s->vis_bias = RSM_DEFAULT_VIS_BIAS;
    s->direct.width = s->width;
    s->direct.height = s->height;
    s->direct.timer_slots = s->timer_slots;
}

static bn_result make_maps(gpu_context *ctx, rsm_renderer *r)
{
    uint32_t S = r->settings.rsm_size, layers = r->light_count ? r->light_count : 1;
    VkImageUsageFlags color = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
    bn_result res;
    if ((res = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm.depth", .format = VK_FORMAT_D32_SFLOAT, .width = S, .height = S,
                                                       .layers = layers, .array = true,
                                                       .usage = VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT}, &r->depth)) ||
        (res = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm.position", .format = rsm_formats[0], .width = S, .height = S,
                                                       .layers = layers, .array = true, .usage = color}, &r->position)) ||
        (res = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm.normal_flux", .format = rsm_formats[1], .width = S, .height = S,
                                                       .layers = layers, .array = true, .usage = color}, &r->normal_flux)))
        return res;
    // Valid sampled images even before the first render (and for scenes without RSM lights: q = 0 everywhere).
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "rsm.init");
    VkClearColorValue zero = {{0}};
    VkImageSubresourceRange all = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, layers};
    gpu_image *imgs[2] = {&r->position, &r->normal_flux};
    gpu_barriers b = {0};
    for (int i = 0; i < 2; i++)
        gpu_barriers_image(&b, imgs[i], VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_CLEAR_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    gpu_barriers_record(cmd, &b);
    for (int i = 0; i < 2; i++) vkCmdClearColorImage(cmd, imgs[i]->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &zero, 1, &all);
    for (int i = 0; i < 2; i++) gpu_barriers_sampled(&b, imgs[i]);
    gpu_barriers_sampled(&b, &r->depth);
    gpu_barriers_record(cmd, &b);
    r->maps_dirty = true;
    return gpu_cmd_submit_wait(ctx, cmd, NULL);
}

static void destroy_maps(gpu_context *ctx, rsm_renderer *r)
{
    gpu_image_destroy(ctx, &r->depth);
    gpu_image_destroy(ctx, &r->position);
    gpu_image_destroy(ctx, &r->normal_flux);
}

static bn_result make_targets(gpu_context *ctx, rsm_renderer *r)
{
    const rsm_settings *s = &r->settings;
    uint32_t F = s->lowres;
    r->lowres_width = (s->width + F - 1) / F;
    r->lowres_height = (s->height + F - 1) / F;
    VkImageUsageFlags u = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
    bn_result res;
    // The filter runs on the gathering grid: the low-resolution samples, or at F = 1 every pixel (then gathered
    // by the LOWRES pass and "upsampled" one to one).
    r->filter_on = s->filter == RSM_FILTER_ATROUS;
    VkDeviceSize grid = (VkDeviceSize)r->lowres_width * r->lowres_height;
    VkDeviceSize lowres_size = sizeof(rsm_lowres_sample) * (F > 1 || r->filter_on ? grid : 1);
    VkDeviceSize filtered_size = sizeof(rsm_lowres_sample) * (r->filter_on ? grid : 1);
    if (lowres_size > ctx->props.limits.maxStorageBufferRange) {
        log_error("rsm: %ux%u samples at F = %u need %llu bytes, more than a storage buffer holds here (%u): use a larger --lowres",
                  r->lowres_width, r->lowres_height, F, (unsigned long long)lowres_size, ctx->props.limits.maxStorageBufferRange);
        return BN_EINPUT;
    }
    if ((res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.lowres", .size = lowres_size,
                                                         .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &r->lowres)) ||
        (res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.lowres_filtered", .size = filtered_size,
                                                         .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &r->lowres_filtered)) ||
        (res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.filter_raw", .size = 16 * (r->filter_on ? grid : 1),
                                                         .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &r->filter_raw)) ||
        (res = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm.hdr", .format = VK_FORMAT_R32G32B32A32_SFLOAT,
                                                       .width = s->width, .height = s->height, .usage = u}, &r->hdr)) ||
        (res = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm.indirect", .format = VK_FORMAT_R32G32B32A32_SFLOAT,
                                                       .width = s->width, .height = s->height, .usage = u}, &r->indirect)))
        return res;
    VkDeviceSize list_size = sizeof(rsm_list) + 4 * (VkDeviceSize)s->width * s->height;
    res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.list", .size = list_size,
                                                    .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT}, &r->list);
    if (res) return res;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "rsm.targets");
    gpu_barriers b = {0};
    gpu_barriers_sampled(&b, &r->hdr);
    gpu_barriers_sampled(&b, &r->indirect);
    gpu_barriers_record(cmd, &b);
    return gpu_cmd_submit_wait(ctx, cmd, NULL);
}

static void destroy_targets(gpu_context *ctx, rsm_renderer *r)
{
    gpu_buffer_destroy(ctx, &r->lowres);
    gpu_buffer_destroy(ctx, &r->lowres_filtered);
    gpu_buffer_destroy(ctx, &r->filter_raw);
    gpu_image_destroy(ctx, &r->hdr);
    gpu_image_destroy(ctx, &r->indirect);
    gpu_buffer_destroy(ctx, &r->list);
}

// --sampling flux: the prefix sums (L S S + L S floats) and the drawn texels (a head and RSM_FLUX_SETS N_f entries);
// 16 bytes each otherwise (the gather binds the samples either way).
static bn_result make_flux(gpu_context *ctx, rsm_renderer *r)
{
    gpu_buffer_destroy(ctx, &r->flux_cdf);
    gpu_buffer_destroy(ctx, &r->flux_samples);
    uint32_t L = r->light_count ? r->light_count : 1;
    VkDeviceSize cdf = r->flux_on ? 4 * (VkDeviceSize)rsm_flux_cdf_count(r->settings.rsm_size, L) : 16;
    VkDeviceSize drawn = r->flux_on ? 16 * (1 + (VkDeviceSize)RSM_FLUX_SETS * r->flux_nf) : 16;
    if (cdf > ctx->props.limits.maxStorageBufferRange) {
        log_error("rsm: --sampling flux over %u layers of %u^2 texels needs %llu bytes, more than a storage buffer holds here (%u)", L,
                  r->settings.rsm_size, (unsigned long long)cdf, ctx->props.limits.maxStorageBufferRange);
        return BN_EINPUT;
    }
    bn_result res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.flux_cdf", .size = cdf, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT},
                                      &r->flux_cdf);
    if (!res)
        res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.flux_samples", .size = drawn, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT},
                                &r->flux_samples);
    return res;
}

static bn_result make_samples(gpu_context *ctx, rsm_renderer *r)
{
    const rsm_settings *s = &r->settings;
    r->flux_on = s->sampling == RSM_SAMPLING_FLUX && s->samples > 0;
    r->flux_np = s->samples, r->flux_nf = 0;
    if (r->flux_on) rsm_flux_split(s->samples, s->flux_share, r->light_count, &r->flux_np, &r->flux_nf);
    // The whole RSM_MAX_SAMPLES table is bound (the shader declares a fixed-size uniform array); unused entries are 0.
    // With --sampling flux it holds the N_p pattern samples (the shader jitters their radius).
    float(*table)[4] = bn_xcalloc(RSM_MAX_SAMPLES, sizeof *table);
    rsm_sample_table(r->flux_np, table);
    r->sample_count = r->flux_np;
    r->norm_normalized = rsm_norm_normalized(r->flux_np, s->r_max, s->rsm_size);
    r->norm_paper = rsm_norm_paper((const float(*)[4])table, r->flux_np, s->r_max, s->rsm_size);
    bn_result res = make_flux(ctx, r);
    if (!r->samples.buffer)
        res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.samples", .size = RSM_MAX_SAMPLES * sizeof *table,
                                                        .usage = VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT}, &r->samples);
    if (!res) res = gpu_buffer_upload(ctx, &r->samples, 0, table, RSM_MAX_SAMPLES * sizeof *table);
    free(table);
    return res;
}

static void select_lights(rsm_renderer *r, const scene *s)
{
    r->light_count = r->rsm_lights = 0;
    for (uint32_t i = 0; i < s->light_count; i++) {
        const scene_light *l = &s->lights[i];
        uint32_t need = l->type == SCENE_LIGHT_POINT ? RSM_LIGHT_MAX_FACES : 1;
        if (r->rsm_lights == RSM_MAX_LIGHTS || r->light_count + need > RSM_MAX_LAYERS) {
            log_warn("%s: light '%s' gets no reflective shadow map: at most %u lights and %u layers (a point light takes 6)",
                     s->name, l->name, RSM_MAX_LIGHTS, RSM_MAX_LAYERS);
            continue;
        }
        for (uint32_t k = 0; k < need; k++) r->light_index[r->light_count++] = (int)i;
        r->rsm_lights++;
    }
}

static void update_lights(rsm_renderer *r, const scene *s)
{
    for (uint32_t k = 0; k < r->light_count;)
        k += rsm_light_setup(s, &s->lights[r->light_index[k]], r->settings.rsm_size, &r->lights[k]);
}

bn_result rsm_create(gpu_context *ctx, const gpu_scene *g, const rsm_settings *s, rsm_renderer *r)
{
    memset(r, 0, sizeof *r);
    r->settings = *s;
    fill_defaults(&r->settings);
    r->recomputed_fraction = NAN;
    r->slots = s->timer_slots ? s->timer_slots : 1;
    BN_CHECK(r->slots <= GPU_TIMER_MAX_SLOTS);
    r->slot = r->slots - 1;
    const rsm_settings *rs = &r->settings;
    if (ctx->props.limits.maxUniformBufferRange < RSM_MAX_SAMPLES * 16) {
        log_error("rsm: the device's uniform buffers hold %u bytes, the sample table needs %u", ctx->props.limits.maxUniformBufferRange,
                  RSM_MAX_SAMPLES * 16);
        return BN_EFAIL;
    }
    if (rs->sampling > RSM_SAMPLING_FLUX || rs->flux_share > 1 || (rs->sampling == RSM_SAMPLING_FLUX && rs->paper_weights)) {
        log_error("rsm: sampling %u out of range, flux share %g not in (0, 1], or the paper's weights with flux sampling (it has its own)",
                  rs->sampling, rs->flux_share);
        return BN_EINPUT;
    }
    if (rs->visibility > RSM_VISIBILITY_BOTH || rs->vis_steps > RSM_MAX_VIS_STEPS ||
        (rs->visibility != RSM_VISIBILITY_NONE && rs->sampling == RSM_SAMPLING_FLUX)) {
        log_error("rsm: visibility %u or its steps %u out of range (1..%u), or visibility with flux sampling (not implemented)",
                  rs->visibility, rs->vis_steps, RSM_MAX_VIS_STEPS);
        return BN_EINPUT;
    }
    uint64_t vis_loops = (uint64_t)rs->rsm_size * rs->rsm_size * (rs->vis_steps + 1);
    if (rs->visibility != RSM_VISIBILITY_NONE && rs->samples == 0 && vis_loops > 65535 && ctx->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU)
        log_warn("rsm: every texel with --visibility runs %llu loop iterations per pixel, more than llvmpipe's 65535: the sum is cut "
                 "short (a smaller --rsm-size)", (unsigned long long)vis_loops);
    if (rs->pattern > RSM_PATTERN_INTERLEAVED || rs->filter > RSM_FILTER_ATROUS || rs->filter_passes > RSM_MAX_FILTER_PASSES) {
        log_error("rsm: pattern %u, filter %u or filter passes %u out of range (passes: 1..%u)", rs->pattern, rs->filter,
                  rs->filter_passes, RSM_MAX_FILTER_PASSES);
        return BN_EINPUT;
    }
    if (rs->rsm_size < 16 || rs->rsm_size > RSM_MAX_SIZE || rs->samples > RSM_MAX_SAMPLES || rs->lowres > 64) {
        log_error("rsm: settings out of range (RSM size %u: 16..%u; samples %u: 0..%u; lowres %u: 1..64)", rs->rsm_size,
                  RSM_MAX_SIZE, rs->samples, RSM_MAX_SAMPLES, rs->lowres);
        return BN_EINPUT;
    }
    select_lights(r, g->src);
    bn_result res;
    if ((res = raster_create(ctx, g, &r->settings.direct, &r->direct)) || (res = make_maps(ctx, r)) || (res = make_targets(ctx, r)) ||
        (res = make_samples(ctx, r)))
        goto fail;
    // Every light's data goes into the buffer once here; later updates are recorded (rsm_record_maps).
    update_lights(r, g->src);
    if ((res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.lights", .size = sizeof r->lights, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                         .data = r->lights}, &r->lights_buffer)) ||
        (res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "rsm.params", .size = sizeof(rsm_gather_params), .usage = VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT}, &r->params)) ||
        (res = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "rsm.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &r->nearest)) ||
        (res = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "rsm.timer", .scope_names = rsm_scope_names, .scope_count = RSM_SCOPE_COUNT,
                                                       .slots = r->slots}, &r->timer)))
        goto fail;
    for (uint32_t i = 0; i < r->slots; i++) {
        char name[32];
        snprintf(name, sizeof name, "rsm.list_readback[%u]", i);
        if ((res = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = sizeof(rsm_list), .memory = GPU_MEMORY_READBACK}, &r->list_readback[i])))
            goto fail;
    }

    gpu_binding rb[] = {{RSM_BIND_LIGHTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {BIND_MATERIALS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {BIND_BASE_TEX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    const shader_blob *vs = &shader_blobs[SHADER_rsm_raster_vert], *fs = &shader_blobs[SHADER_rsm_raster_frag];
    if ((res = gpu_graphics_pipeline_create(ctx, &(gpu_graphics_desc){
             .name = "rsm.raster", .vert = {vs->name, vs->code, vs->size}, .frag = {fs->name, fs->code, fs->size},
             .bindings = rb, .binding_count = 3, .push_size = sizeof(gpu_draw_push), .attrs = gpu_scene_vertex_attrs,
             .attr_count = 4, .color_formats = rsm_formats, .color_count = 2, .depth_format = VK_FORMAT_D32_SFLOAT,
             .cull = VK_CULL_MODE_NONE, .depth_test = true, .depth_write = true, .depth_clamp = true}, &r->raster)))
        goto fail;
    gpu_binding gb[] = {{RSM_BIND_PARAMS, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                        {RSM_BIND_LIGHTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_BIND_SAMPLES, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                        {RSM_BIND_POSITION, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_NORMAL_FLUX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_GB_ALBEDO, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_GB_NORMAL, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_GB_POSITION, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_DIRECT, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_LOWRES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_BIND_OUT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                        {RSM_BIND_OUT_INDIRECT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                        {RSM_BIND_LIST, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_BIND_FLUX, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_BIND_GB_EMISSIVE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_BIND_GB_ANISO, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    const shader_blob *cs = &shader_blobs[SHADER_rsm_gather_comp];
    static const char *const names[4] = {"rsm.gather.full", "rsm.gather.lowres", "rsm.gather.upsample", "rsm.gather.list"};
    for (uint32_t m = 0; m < 4; m++) {
        uint32_t spec[4] = {m, m == RSM_MODE_LIST ? 64 : RSM_GATHER_LOCAL, m == RSM_MODE_LIST ? 1 : RSM_GATHER_LOCAL, rs->store_indirect};
        if ((res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = names[m], .shader = {cs->name, cs->code, cs->size},
                                                                         .bindings = gb, .binding_count = RSM_GATHER_BINDINGS, .spec = spec,
                                                                         .spec_count = 4}, &r->gather[m])))
            goto fail;
    }
    gpu_binding fb[] = {{RSM_FILTER_BIND_SRC, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {RSM_FILTER_BIND_DST, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_FILTER_BIND_RAW, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {RSM_FILTER_BIND_HISTORY, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    const shader_blob *fcs = &shader_blobs[SHADER_rsm_filter_comp];
    if ((res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "rsm.filter", .shader = {fcs->name, fcs->code, fcs->size},
                                                                     .bindings = fb, .binding_count = 4, .push_size = sizeof(rsm_filter_push)},
                                           &r->filter)))
        goto fail;
    gpu_binding xb[] = {{RSM_FLUX_BIND_NORMAL_FLUX, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                        {RSM_FLUX_BIND_LIGHTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_FLUX_BIND_CDF, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        {RSM_FLUX_BIND_SAMPLES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    const shader_blob *xcs = &shader_blobs[SHADER_rsm_flux_comp];
    static const char *const flux_names[3] = {"rsm.flux.rows", "rsm.flux.marginal", "rsm.flux.draw"};
    for (uint32_t m = 0; m < 3; m++)
        if ((res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = flux_names[m], .shader = {xcs->name, xcs->code, xcs->size},
                                                                         .bindings = xb, .binding_count = 4, .spec = &m, .spec_count = 1,
                                                                         .push_size = sizeof(rsm_flux_push)}, &r->flux[m])))
            goto fail;
    return BN_OK;
fail:
    rsm_destroy(ctx, r);
    return res;
}

void rsm_destroy(gpu_context *ctx, rsm_renderer *r)
{
    raster_destroy(ctx, &r->direct);
    destroy_maps(ctx, r);
    destroy_targets(ctx, r);
    gpu_buffer_destroy(ctx, &r->lights_buffer);
    gpu_buffer_destroy(ctx, &r->samples);
    gpu_buffer_destroy(ctx, &r->params);
    for (uint32_t i = 0; i < GPU_TIMER_MAX_SLOTS; i++) gpu_buffer_destroy(ctx, &r->list_readback[i]);
    gpu_pipeline_destroy(ctx, &r->raster);
    for (int m = 0; m < 4; m++) gpu_pipeline_destroy(ctx, &r->gather[m]);
    gpu_pipeline_destroy(ctx, &r->filter);
    for (int m = 0; m < 3; m++) gpu_pipeline_destroy(ctx, &r->flux[m]);
    gpu_buffer_destroy(ctx, &r->flux_cdf);
    gpu_buffer_destroy(ctx, &r->flux_samples);
    gpu_sampler_destroy(ctx, r->nearest);
    gpu_timer_destroy(ctx, &r->timer);
    memset(r, 0, sizeof *r);
}

bn_result rsm_resize(gpu_context *ctx, rsm_renderer *r, uint32_t width, uint32_t height)
{
    gpu_wait_idle(ctx);
    r->settings.width = r->settings.direct.width = width;
    r->settings.height = r->settings.direct.height = height;
    destroy_targets(ctx, r);
    memset(r->list_pending, 0, sizeof r->list_pending);
    bn_result res = raster_resize(ctx, &r->direct, width, height);
    return res ? res : make_targets(ctx, r);
}

bn_result rsm_configure(gpu_context *ctx, rsm_renderer *r, uint32_t samples, float r_max, bool paper_weights,
                        uint32_t rsm_size, uint32_t lowres)
{
    if (rsm_size < 16 || rsm_size > RSM_MAX_SIZE || samples > RSM_MAX_SAMPLES || lowres < 1 || lowres > 64 || !(r_max > 0)) {
        log_error("rsm: settings out of range (RSM size %u, samples %u, lowres %u, r_max %g)", rsm_size, samples, lowres, r_max);
        return BN_EINPUT;
    }
    gpu_wait_idle(ctx);
    rsm_settings *s = &r->settings;
    bool maps = rsm_size != s->rsm_size, targets = lowres != s->lowres;
    bool table = maps || samples != s->samples || r_max != s->r_max;
    s->samples = samples, s->r_max = r_max, s->paper_weights = paper_weights, s->rsm_size = rsm_size, s->lowres = lowres;
    bn_result res = BN_OK;
    if (maps) {
        destroy_maps(ctx, r);
        if ((res = make_maps(ctx, r))) return res;
        r->maps_dirty = true;
    }
    if (targets) {
        destroy_targets(ctx, r);
        memset(r->list_pending, 0, sizeof r->list_pending);
        if ((res = make_targets(ctx, r))) return res;
    }
    if (table) res = make_samples(ctx, r);
    return res;
}

bn_result rsm_set_sampling(gpu_context *ctx, rsm_renderer *r, uint32_t sampling)
{
    if (sampling < RSM_SAMPLING_PATTERN || sampling > RSM_SAMPLING_FLUX || (sampling == RSM_SAMPLING_FLUX && r->settings.paper_weights) ||
        (sampling == RSM_SAMPLING_FLUX && r->settings.visibility != RSM_VISIBILITY_NONE)) {
        log_error("rsm: sampling %u out of range, or flux sampling with the paper's weights (it has its own) or with --visibility",
                  sampling);
        return BN_EINPUT;
    }
    gpu_wait_idle(ctx);
    r->settings.sampling = sampling;
    return make_samples(ctx, r);
}

bn_result rsm_set_filter(gpu_context *ctx, rsm_renderer *r, uint32_t filter, uint32_t passes)
{
    if (filter > RSM_FILTER_ATROUS || passes > RSM_MAX_FILTER_PASSES) {
        log_error("rsm: filter %u or its passes %u out of range (1..%u)", filter, passes, RSM_MAX_FILTER_PASSES);
        return BN_EINPUT;
    }
    gpu_wait_idle(ctx);
    rsm_settings *s = &r->settings;
    s->filter = filter ? filter : s->samples ? RSM_DEFAULT_FILTER : RSM_FILTER_NONE; // fill_defaults' rule
    s->filter_passes = passes ? passes : RSM_DEFAULT_FILTER_PASSES;
    // The filter's buffers are sized by filter_on (make_targets): remade as a change of F remakes them.
    destroy_targets(ctx, r);
    memset(r->list_pending, 0, sizeof r->list_pending);
    return make_targets(ctx, r);
}

bn_result rsm_set_visibility(rsm_renderer *r, uint32_t mode, uint32_t steps)
{
    rsm_settings *s = &r->settings;
    uint32_t m = mode ? mode : RSM_DEFAULT_VISIBILITY;
    if (m > RSM_VISIBILITY_BOTH || steps > RSM_MAX_VIS_STEPS || (m != RSM_VISIBILITY_NONE && s->sampling == RSM_SAMPLING_FLUX)) {
        log_error("rsm: visibility %u or its steps %u out of range (1..%u), or visibility with flux sampling (not implemented)", m,
                  steps, RSM_MAX_VIS_STEPS);
        return BN_EINPUT;
    }
    s->visibility = m; // read by the next gather's parameters (fill_params): nothing to remake
    s->vis_steps = steps ? steps : RSM_DEFAULT_VIS_STEPS;
    return BN_OK;
}

static void read_list(gpu_context *ctx, rsm_renderer *r);

void rsm_frame_begin(gpu_context *ctx, rsm_renderer *r, VkCommandBuffer cmd)
{
    gpu_timer_frame_begin(ctx, &r->direct.timer, cmd);
    gpu_timer_frame_begin(ctx, &r->timer, cmd);
    r->slot = (r->slot + 1) % r->slots;
    // The slot's previous frame has completed (its fence was waited for before this slot was reused).
    read_list(ctx, r);
}

void rsm_collect(gpu_context *ctx, rsm_renderer *r)
{
    gpu_timer_collect(ctx, &r->direct.timer);
    gpu_timer_collect(ctx, &r->timer);
    read_list(ctx, r);
}

static void read_list(gpu_context *ctx, rsm_renderer *r)
{
    if (!r->list_pending[r->slot]) return;
    rsm_list head;
    if (gpu_buffer_readback(ctx, &r->list_readback[r->slot], 0, &head, sizeof head) == BN_OK) {
        r->recomputed_pixels = head.count;
        r->recomputed_fraction = (double)head.count / ((double)r->settings.width * r->settings.height);
    }
    r->list_pending[r->slot] = false;
}

void rsm_record_direct(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, gpu_scene *g, const gpu_environment *env,
                       const render_camera *cam)
{
    if (r->maps_dirty) r->direct.shadows_dirty = true;
    raster_record(ctx, cmd, &r->direct, g, env, cam);
}

void rsm_record_maps(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, const gpu_scene *g)
{
    gpu_timer_begin(ctx, &r->timer, cmd, RSM_MAPS);
    if (r->maps_dirty && !r->settings.no_indirect) {
        const scene *s = g->src;
        update_lights(r, s);
        // Read by the map draws (vertex and fragment shaders) and the gather dispatches.
        gpu_cmd_update_buffer(cmd, &r->lights_buffer, r->lights, sizeof r->lights,
                              VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                              VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
        for (uint32_t l = 0; l < r->light_count; l++) {
            gpu_render_begin(ctx, cmd, &(gpu_render_desc){.color = {&r->position, &r->normal_flux}, .color_count = 2, .depth = &r->depth,
                                                          .layer = l, .clear = true});
            gpu_scene_bind_geometry(cmd, g);
            for (uint32_t i = 0; i < s->surface_count; i++) {
                const scene_surface *surf = &s->surfaces[i];
                if (!surf->index_count) continue;
                int bt = s->materials[surf->material].base_color_texture;
                gpu_descriptor d[3] = {
                    {.binding = RSM_BIND_LIGHTS, .buffer = &r->lights_buffer},
                    {.binding = BIND_MATERIALS, .buffer = &g->materials},
                    {.binding = BIND_BASE_TEX, .image = bt >= 0 ? &g->textures[bt] : &g->white, .sampler = bt >= 0 ? g->samplers[bt] : g->default_sampler},
                };
                gpu_bind(ctx, cmd, &r->raster, d, 3);
                gpu_draw_push push = {.material = (uint32_t)surf->material, .shadow_view = l};
                gpu_push_constants(cmd, &r->raster, &push, sizeof push);
                vkCmdDrawIndexed(cmd, surf->index_count, 1, surf->first_index, 0, 0);
            }
            gpu_render_end(cmd);
        }
        gpu_barriers b = {0};
        gpu_barriers_sampled(&b, &r->position);
        gpu_barriers_sampled(&b, &r->normal_flux);
        gpu_barriers_sampled(&b, &r->depth);
        gpu_barriers_record(cmd, &b);
        r->maps_dirty = false;
    }
    gpu_timer_end(ctx, &r->timer, cmd, RSM_MAPS);
}

static void fill_params(const rsm_renderer *r, const render_camera *cam, rsm_gather_params *p)
{
    const rsm_settings *s = &r->settings;
    memset(p, 0, sizeof *p);
    uint32_t flags = (s->rotate ? RSM_FLAG_ROTATE : 0) | (s->samples == 0 ? RSM_FLAG_EXHAUSTIVE : 0) |
                     (s->paper_weights ? RSM_FLAG_PAPER : 0) |
                     (!s->rotate && s->pattern == RSM_PATTERN_INTERLEAVED ? RSM_FLAG_INTERLEAVE : 0) | (r->flux_on ? RSM_FLAG_FLUX : 0) |
                     rsm_visibility_flags(s->visibility) | (s->direct.gltf ? RSM_FLAG_GLTF : 0);
    p->size = (guvec4){s->width, s->height, s->no_indirect ? 0 : r->light_count, r->flux_on ? r->flux_np : s->samples};
    p->lowres = (guvec4){s->lowres, r->lowres_width, r->lowres_height, flags};
    double norm = s->paper_weights ? r->norm_paper : r->norm_normalized;
    p->pattern = (gvec4){s->r_max, (float)norm, s->indirect_scale, s->rotation_turns};
    p->upsample = (gvec4){s->up_cos, s->up_plane, s->up_dist, (float)s->up_min};
    float pix = cam->ortho ? 0.0f : 2.0f * tanf(0.5f * cam->yfov) / (float)cam->height;
    p->camera = (gvec4){cam->position.x, cam->position.y, cam->position.z, pix};
    // An orthographic projection's m[5] is -1/ymag in Vulkan's y-down clip space: 2 ymag / H per pixel.
    float ortho_pix = cam->ortho ? 2.0f / (fabsf(cam->proj.m[5]) * (float)cam->height) : 0.0f;
    p->camera_ortho = (gvec4){cam->ortho ? 1.0f : 0.0f, ortho_pix, s->no_clamp ? 0.0f : 1.0f, 0};
    p->flux = (gvec4){(float)r->flux_nf, s->jitter_turns, 0, 0};
    memcpy(p->camera_view_proj.m, cam->view_proj.m, sizeof p->camera_view_proj.m);
    p->camera_forward = (gvec4){cam->forward.x, cam->forward.y, cam->forward.z, 0};
    p->visibility = (gvec4){(float)s->vis_steps, s->vis_bias, 1.0f / (float)s->vis_steps, 0};
    uint32_t o[2];
    rsm_lowres_offset(s->lowres, s->lowres_jitter, o);
    p->grid = (guvec4){o[0], o[1], 0, 0};
}

rsm_gather_params rsm_gather_params_of(const rsm_renderer *r, const render_camera *cam)
{
    rsm_gather_params p;
    fill_params(r, cam, &p);
    return p;
}

// rsm_flux.comp's three passes: prefix sums of the texels' flux luminance, then the frame's flux samples.
static void record_flux(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r)
{
    const rsm_settings *s = &r->settings;
    uint32_t S = s->rsm_size, L = r->light_count ? r->light_count : 1;
    gpu_descriptor d[4] = {{.binding = RSM_FLUX_BIND_NORMAL_FLUX, .image = &r->normal_flux, .sampler = r->nearest},
                           {.binding = RSM_FLUX_BIND_LIGHTS, .buffer = &r->lights_buffer},
                           {.binding = RSM_FLUX_BIND_CDF, .buffer = &r->flux_cdf},
                           {.binding = RSM_FLUX_BIND_SAMPLES, .buffer = &r->flux_samples}};
    rsm_flux_push push = {.size = {S, L, r->flux_nf, 0}, .offset = {s->rotation_turns, s->jitter_turns, 0, 0}};
    uint32_t groups[3] = {gpu_groups(S * L, RSM_FLUX_LOCAL), 1, gpu_groups(RSM_FLUX_SETS * r->flux_nf, RSM_FLUX_LOCAL)};
    for (uint32_t m = 0; m < 3; m++) {
        // Each pass reads what the previous one wrote; the first overwrites what the last frame's passes and gather read.
        gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                           VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
        gpu_bind(ctx, cmd, &r->flux[m], d, 4);
        gpu_push_constants(cmd, &r->flux[m], &push, sizeof push);
        vkCmdDispatch(cmd, groups[m], 1, 1);
    }
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
}

void rsm_record_gather(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, const render_camera *cam)
{
    const rsm_settings *s = &r->settings;
    gbuffer *gb = &r->direct.gb;
    rsm_gather_params params;
    fill_params(r, cam, &params);
    gpu_cmd_update_buffer(cmd, &r->params, &params, sizeof params, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_UNIFORM_READ_BIT);
    // The inputs are normally sampled already (no barrier then); a readback in between (tests, benchmark) leaves
    // them in TRANSFER_SRC, so say where they must be.
    gpu_barriers b = {0};
    gpu_image *inputs[8] = {&gb->albedo, &gb->normal, &gb->position, &r->direct.hdr, &r->position, &r->normal_flux, &gb->emissive, &gb->aniso};
    for (int i = 0; i < 8; i++) gpu_barriers_sampled(&b, inputs[i]);
    gpu_barriers_storage(&b, &r->hdr);
    gpu_barriers_storage(&b, &r->indirect);
    gpu_barriers_record(cmd, &b);
    gpu_timer_begin(ctx, &r->timer, cmd, RSM_FLUX);
    if (r->flux_on && r->light_count && !s->no_indirect) record_flux(ctx, cmd, r);
    gpu_timer_end(ctx, &r->timer, cmd, RSM_FLUX);
    gpu_descriptor d[RSM_GATHER_BINDINGS] = {
        {.binding = RSM_BIND_PARAMS, .buffer = &r->params},
        {.binding = RSM_BIND_LIGHTS, .buffer = &r->lights_buffer},
        {.binding = RSM_BIND_SAMPLES, .buffer = &r->samples},
        {.binding = RSM_BIND_POSITION, .image = &r->position, .sampler = r->nearest},
        {.binding = RSM_BIND_NORMAL_FLUX, .image = &r->normal_flux, .sampler = r->nearest},
        {.binding = RSM_BIND_GB_ALBEDO, .image = &gb->albedo, .sampler = r->nearest},
        {.binding = RSM_BIND_GB_NORMAL, .image = &gb->normal, .sampler = r->nearest},
        {.binding = RSM_BIND_GB_POSITION, .image = &gb->position, .sampler = r->nearest},
        {.binding = RSM_BIND_DIRECT, .image = &r->direct.hdr, .sampler = r->nearest},
        {.binding = RSM_BIND_LOWRES, .buffer = &r->lowres},
        {.binding = RSM_BIND_OUT, .image = &r->hdr},
        {.binding = RSM_BIND_OUT_INDIRECT, .image = &r->indirect},
        {.binding = RSM_BIND_LIST, .buffer = &r->list},
        {.binding = RSM_BIND_FLUX, .buffer = &r->flux_samples},
        {.binding = RSM_BIND_GB_EMISSIVE, .image = &gb->emissive, .sampler = r->nearest},
        {.binding = RSM_BIND_GB_ANISO, .image = &gb->aniso, .sampler = r->nearest},
    };
    if (s->lowres <= 1 && !r->filter_on) {
        gpu_timer_begin(ctx, &r->timer, cmd, RSM_GATHER);
        gpu_bind(ctx, cmd, &r->gather[RSM_MODE_FULL], d, RSM_GATHER_BINDINGS);
        vkCmdDispatch(cmd, gpu_groups(s->width, RSM_GATHER_LOCAL), gpu_groups(s->height, RSM_GATHER_LOCAL), 1);
        gpu_timer_end(ctx, &r->timer, cmd, RSM_GATHER);
        r->list_pending[r->slot] = false;
        r->recomputed_fraction = 1.0;
        r->recomputed_pixels = s->width * s->height;
    } else {
        gpu_timer_begin(ctx, &r->timer, cmd, RSM_GATHER);
        gpu_bind(ctx, cmd, &r->gather[RSM_MODE_LOWRES], d, RSM_GATHER_BINDINGS);
        vkCmdDispatch(cmd, gpu_groups(r->lowres_width, RSM_GATHER_LOCAL), gpu_groups(r->lowres_height, RSM_GATHER_LOCAL), 1);
        gpu_timer_end(ctx, &r->timer, cmd, RSM_GATHER);

        gpu_timer_begin(ctx, &r->timer, cmd, RSM_FILTER);
        if (r->filter_on) {
            gpu_buffer *src = &r->lowres, *dst = &r->lowres_filtered;
            for (uint32_t k = 0; k < s->filter_passes; k++) {
                rsm_record_filter_pass(ctx, cmd, r, cam, src, dst, r->lowres_width, r->lowres_height, 1u << k);
                gpu_buffer *t = src;
                src = dst, dst = t;
            }
            d[9].buffer = src; // the upsampling and the list read the filtered samples
        }
        gpu_timer_end(ctx, &r->timer, cmd, RSM_FILTER);

        gpu_timer_begin(ctx, &r->timer, cmd, RSM_UPSAMPLE);
        rsm_list head = {0, 0, 1, 1};
        // Every gather pipeline binds the list writable (one declaration), so the layer counts each dispatch as a
        // writer: order the reset after all of them, the last frame's indirect dispatch and its copy to the host.
        gpu_barriers_buffer(&b, &r->list, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                            VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT);
        gpu_barriers_record(cmd, &b);
        vkCmdUpdateBuffer(cmd, r->list.buffer, 0, sizeof head, &head);
        gpu_barriers_buffer(&b, &r->list, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                            VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
        gpu_barriers_memory(&b, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                            VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT); // low-res samples
        gpu_barriers_record(cmd, &b);
        gpu_bind(ctx, cmd, &r->gather[RSM_MODE_UPSAMPLE], d, RSM_GATHER_BINDINGS);
        // One invocation per 2 x 2 quad of pixels.
        vkCmdDispatch(cmd, gpu_groups((s->width + 1) / 2, RSM_GATHER_LOCAL), gpu_groups((s->height + 1) / 2, RSM_GATHER_LOCAL), 1);
        gpu_timer_end(ctx, &r->timer, cmd, RSM_UPSAMPLE);

        gpu_timer_begin(ctx, &r->timer, cmd, RSM_RECOMPUTE);
        // The list (indirect arguments and pixels) and the storage images were written by the upsampling pass; the
        // list pass writes other pixels of the images.
        gpu_barriers_memory(&b, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                            VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                            VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT |
                                VK_ACCESS_2_TRANSFER_READ_BIT);
        gpu_barriers_record(cmd, &b);
        gpu_bind(ctx, cmd, &r->gather[RSM_MODE_LIST], d, RSM_GATHER_BINDINGS);
        vkCmdDispatchIndirect(cmd, r->list.buffer, offsetof(rsm_list, dispatch_x));
        gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                           VK_ACCESS_2_TRANSFER_READ_BIT);
        vkCmdCopyBuffer(cmd, r->list.buffer, r->list_readback[r->slot].buffer, 1, &(VkBufferCopy){0, 0, sizeof(rsm_list)});
        gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                           VK_ACCESS_2_HOST_READ_BIT);
        r->list_pending[r->slot] = true;
        gpu_timer_end(ctx, &r->timer, cmd, RSM_RECOMPUTE);
    }
    gpu_barriers_sampled(&b, &r->hdr);
    gpu_barriers_sampled(&b, &r->indirect);
    gpu_barriers_record(cmd, &b);
    r->filter_history.buffer = NULL; // one frame's: set anew before every gather (rsm_temporal_frame_begin)
}

void rsm_record_filter_pass(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, const render_camera *cam, gpu_buffer *src,
                            gpu_buffer *dst, uint32_t w, uint32_t h, uint32_t step)
{
    // src was written and dst read (the previous pass, the previous frame's upsampling) by compute work.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    // Without a history the shader reads none: src stands in (read by this pass anyway).
    const rsm_filter_history *fh = &r->filter_history;
    gpu_descriptor d[4] = {{.binding = RSM_FILTER_BIND_SRC, .buffer = src}, {.binding = RSM_FILTER_BIND_DST, .buffer = dst},
                           {.binding = RSM_FILTER_BIND_RAW, .buffer = &r->filter_raw},
                           {.binding = RSM_FILTER_BIND_HISTORY, .buffer = fh->buffer ? fh->buffer : src}};
    gpu_bind(ctx, cmd, &r->filter, d, 4);
    rsm_filter_push push = rsm_filter_params(&r->settings, cam, w, h, step, fh);
    gpu_push_constants(cmd, &r->filter, &push, sizeof push);
    vkCmdDispatch(cmd, gpu_groups(w, RSM_FILTER_LOCAL), gpu_groups(h, RSM_FILTER_LOCAL), 1);
}

void rsm_record(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, gpu_scene *g, const gpu_environment *env,
                const render_camera *cam)
{
    rsm_record_direct(ctx, cmd, r, g, env, cam);
    rsm_record_maps(ctx, cmd, r, g);
    rsm_record_gather(ctx, cmd, r, cam);
}

void rsm_turn_light(scene_light *l, float yaw, float pitch)
{
    vec3 d = v3_norm(v3_load(l->direction));
    d = m4_dir(m4_rotate_axis(v3(0, 1, 0), yaw), d);
    vec3 side = v3_cross(d, v3(0, 1, 0));
    side = v3_len(side) > 1e-3f ? v3_norm(side) : v3(1, 0, 0); // straight up or down: tilt about +X
    v3_store(l->direction, v3_norm(m4_dir(m4_rotate_axis(side, pitch), d)));
}
