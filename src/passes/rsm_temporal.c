#include "passes/rsm_temporal.h"

#include <math.h>
#include <string.h>

#include "shaders_gen.h"

static bn_result make_targets(gpu_context *ctx, rsm_temporal *t)
{
    const rsm_temporal_desc *d = &t->desc;
    VkDeviceSize size = sizeof(rsm_temporal_texel) * (VkDeviceSize)d->width * d->height;
    if (size > ctx->props.limits.maxStorageBufferRange) {
        log_error("%s: %ux%u pixels need a %llu-byte history, more than a storage buffer holds here (%u)", d->name, d->width, d->height,
                  (unsigned long long)size, ctx->props.limits.maxStorageBufferRange);
        return BN_EINPUT;
    }
    static const char *const hist_names[2] = {"rsm_temporal.history0", "rsm_temporal.history1"};
    VkImageUsageFlags u = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
    bn_result r = BN_OK;
    for (int i = 0; i < 2 && !r; i++)
        r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = hist_names[i], .size = size, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT},
                              &t->history[i]);
    if (!r) r = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm_temporal.out", .format = VK_FORMAT_R32G32B32A32_SFLOAT,
                                                        .width = d->width, .height = d->height, .usage = u}, &t->out);
    if (!r) r = gpu_image_create(ctx, &(gpu_image_desc){.name = "rsm_temporal.indirect", .format = VK_FORMAT_R32G32B32A32_SFLOAT,
                                                        .width = d->width, .height = d->height, .usage = u}, &t->indirect);
    t->reset = true;
    return r;
}

static void destroy_targets(gpu_context *ctx, rsm_temporal *t)
{
    for (int i = 0; i < 2; i++) gpu_buffer_destroy(ctx, &t->history[i]);
    gpu_image_destroy(ctx, &t->out);
    gpu_image_destroy(ctx, &t->indirect);
}

bn_result rsm_temporal_create(gpu_context *ctx, const rsm_temporal_desc *desc, rsm_temporal *t)
{
    memset(t, 0, sizeof *t);
    t->desc = *desc;
    rsm_temporal_desc *d = &t->desc;
    if (!d->name) d->name = "rsm_temporal";
    if (!d->max_frames) d->max_frames = RSM_TEMPORAL_DEFAULT_FRAMES;
    if (!(d->plane > 0)) d->plane = RSM_TEMPORAL_DEFAULT_PLANE;
    if (!(d->normal_cos > 0)) d->normal_cos = RSM_TEMPORAL_DEFAULT_COS;
    if (d->filter_m0 == 0) d->filter_m0 = RSM_TEMPORAL_DEFAULT_M0;
    if (d->max_frames > RSM_TEMPORAL_MAX_FRAMES || !d->width || !d->height) {
        log_error("%s: N %u frames (1..%u), %ux%u pixels: out of range", d->name, d->max_frames, RSM_TEMPORAL_MAX_FRAMES, d->width, d->height);
        return BN_EINPUT;
    }
    const VkDescriptorType TEX = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, BUF = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                           IMG = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
    const gpu_binding b[] = {{RSM_TEMPORAL_BIND_INDIRECT, TEX},    {RSM_TEMPORAL_BIND_DIRECT, TEX},      {RSM_TEMPORAL_BIND_GB_POSITION, TEX},
                             {RSM_TEMPORAL_BIND_GB_NORMAL, TEX},   {RSM_TEMPORAL_BIND_HISTORY, BUF},     {RSM_TEMPORAL_BIND_OUT_HISTORY, BUF},
                             {RSM_TEMPORAL_BIND_OUT, IMG},         {RSM_TEMPORAL_BIND_OUT_INDIRECT, IMG}};
    const shader_blob *cs = &shader_blobs[SHADER_rsm_temporal_comp];
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "rsm_temporal", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = b, .binding_count = 8,
                                                                       .push_size = sizeof(rsm_temporal_push)}, &t->pipeline);
    if (!r) r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "rsm_temporal.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE},
                                   &t->nearest);
    if (!r) r = make_targets(ctx, t);
    if (r) rsm_temporal_destroy(ctx, t);
    return r;
}

void rsm_temporal_destroy(gpu_context *ctx, rsm_temporal *t)
{
    destroy_targets(ctx, t);
    gpu_pipeline_destroy(ctx, &t->pipeline);
    gpu_sampler_destroy(ctx, t->nearest);
    memset(t, 0, sizeof *t);
}

bn_result rsm_temporal_resize(gpu_context *ctx, rsm_temporal *t, uint32_t width, uint32_t height)
{
    destroy_targets(ctx, t);
    t->desc.width = width, t->desc.height = height;
    return make_targets(ctx, t);
}

void rsm_temporal_seed(uint32_t k, float base_rotation, float base_jitter, float *rotation, float *jitter)
{
    // R2: alpha = (1/g, 1/g^2), g = 1.32471795724474602596 (the plastic number); the fraction in double, so that
    // frame 10^6 is as exact as frame 1.
    const double a1 = 0.75487766624669276005, a2 = 0.56984029099805326591;
    double r = base_rotation + a1 * k, j = base_jitter + a2 * k;
    *rotation = (float)(r - floor(r));
    *jitter = (float)(j - floor(j));
}

void rsm_temporal_frame_begin(rsm_temporal *t, rsm_renderer *r)
{
    if (t->frame == 0) t->base_rotation = r->settings.rotation_turns, t->base_jitter = r->settings.jitter_turns;
    rsm_temporal_seed(t->frame, t->base_rotation, t->base_jitter, &r->settings.rotation_turns, &r->settings.jitter_turns);
    r->settings.lowres_jitter = t->desc.fixed_grid ? 0 : t->frame;
    bool relax = !t->reset && t->desc.filter_m0 > 0 && t->desc.width == r->settings.width && t->desc.height == r->settings.height;
    r->filter_history = relax ? (rsm_filter_history){.buffer = &t->history[t->cur], .prev_view_proj = t->prev_view_proj,
                                                     .m0 = t->desc.filter_m0, .plane = t->desc.plane, .normal_cos = t->desc.normal_cos}
                              : (rsm_filter_history){0};
}

rsm_temporal_push rsm_temporal_params(const rsm_temporal *t, const render_camera *cam)
{
    rsm_temporal_push p;
    memset(&p, 0, sizeof p);
    memcpy(p.prev_view_proj.m, t->prev_view_proj.m, sizeof p.prev_view_proj.m);
    p.size = (guvec4){t->desc.width, t->desc.height, t->reset ? 1u : 0u, cam->ortho ? 1u : 0u};
    // A pixel's world size at unit distance (perspective), or in world units (orthographic: m[5] = -1/ymag), as the gather's.
    float pix = cam->ortho ? 0.0f : 2.0f * tanf(0.5f * cam->yfov) / (float)cam->height;
    float ortho_pix = cam->ortho ? 2.0f / (fabsf(cam->proj.m[5]) * (float)cam->height) : 0.0f;
    p.camera = (gvec4){cam->position.x, cam->position.y, cam->position.z, pix};
    p.accept = (gvec4){(float)t->desc.max_frames, t->desc.plane, t->desc.normal_cos, ortho_pix};
    return p;
}

void rsm_temporal_record(gpu_context *ctx, VkCommandBuffer cmd, rsm_temporal *t, rsm_renderer *r, const render_camera *cam)
{
    BN_CHECK(r->settings.store_indirect && r->indirect.width == t->desc.width && r->indirect.height == t->desc.height);
    gpu_timer_begin(ctx, &r->timer, cmd, RSM_TEMPORAL);
    gbuffer *gb = &r->direct.gb;
    gpu_barriers b = {0};
    gpu_image *inputs[4] = {&r->indirect, &r->direct.hdr, &gb->position, &gb->normal};
    for (int i = 0; i < 4; i++) gpu_barriers_sampled(&b, inputs[i]); // no barrier when already sampled
    gpu_barriers_storage(&b, &t->out);
    gpu_barriers_storage(&b, &t->indirect);
    // The history the last frame wrote is read, the one it read is written.
    gpu_barriers_memory(&b, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_barriers_record(cmd, &b);
    uint32_t next = 1 - t->cur;
    gpu_descriptor d[8] = {{.binding = RSM_TEMPORAL_BIND_INDIRECT, .image = &r->indirect, .sampler = t->nearest},
                           {.binding = RSM_TEMPORAL_BIND_DIRECT, .image = &r->direct.hdr, .sampler = t->nearest},
                           {.binding = RSM_TEMPORAL_BIND_GB_POSITION, .image = &gb->position, .sampler = t->nearest},
                           {.binding = RSM_TEMPORAL_BIND_GB_NORMAL, .image = &gb->normal, .sampler = t->nearest},
                           {.binding = RSM_TEMPORAL_BIND_HISTORY, .buffer = &t->history[t->cur]},
                           {.binding = RSM_TEMPORAL_BIND_OUT_HISTORY, .buffer = &t->history[next]},
                           {.binding = RSM_TEMPORAL_BIND_OUT, .image = &t->out},
                           {.binding = RSM_TEMPORAL_BIND_OUT_INDIRECT, .image = &t->indirect}};
    gpu_bind(ctx, cmd, &t->pipeline, d, 8);
    rsm_temporal_push push = rsm_temporal_params(t, cam);
    gpu_push_constants(cmd, &t->pipeline, &push, sizeof push);
    vkCmdDispatch(cmd, gpu_groups(t->desc.width, RSM_TEMPORAL_LOCAL), gpu_groups(t->desc.height, RSM_TEMPORAL_LOCAL), 1);
    gpu_barriers_sampled(&b, &t->out);
    gpu_barriers_sampled(&b, &t->indirect);
    gpu_barriers_record(cmd, &b);
    gpu_timer_end(ctx, &r->timer, cmd, RSM_TEMPORAL);
    t->cur = next;
    t->prev_view_proj = cam->view_proj;
    t->reset = false;
    t->frame++;
}

// ---- the C twin ---------------------------------------------------------------------------------------------------

static float dot3(const float *a, const float *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

void rsm_history_cpu(const float *m, int w, int h, const rsm_temporal_texel *hist, const float *x, const float *n, float tol,
                     float cos_min, float *out)
{
    memset(out, 0, 4 * sizeof *out);
    float c[4]; // m column-major, as GLSL
    for (int r = 0; r < 4; r++) c[r] = m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r];
    if (c[3] <= 1e-6f) return;
    float px = (c[0] / c[3] * 0.5f + 0.5f) * (float)w - 0.5f, py = (c[1] / c[3] * 0.5f + 0.5f) * (float)h - 0.5f;
    float bx = floorf(px), by = floorf(py), fx = px - bx, fy = py - by;
    float sum[4] = {0}, wsum = 0;
    for (int k = 0; k < 4; k++) {
        int dx = k & 1, dy = k >> 1, qx = (int)bx + dx, qy = (int)by + dy;
        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
        float wt = (dx == 1 ? fx : 1.0f - fx) * (dy == 1 ? fy : 1.0f - fy);
        const rsm_temporal_texel *t = &hist[qy * w + qx];
        if (wt <= 0 || t->indirect.w <= 0 || t->position.w == 0) continue;
        float e[3] = {t->position.x - x[0], t->position.y - x[1], t->position.z - x[2]};
        if (fabsf(dot3(n, e)) > tol || dot3(n, &t->normal.x) < cos_min) continue;
        const float *ti = &t->indirect.x;
        for (int i = 0; i < 4; i++) sum[i] += wt * ti[i];
        wsum += wt;
    }
    if (wsum > 1e-4f)
        for (int i = 0; i < 4; i++) out[i] = sum[i] / wsum;
}

// history_at of rsm_temporal.comp: out = kept colour (rgb) and frames (w), all 0 when nothing is kept.
static void history_at(const rsm_temporal_push *p, const rsm_temporal_texel *hist, const float x[3], const float n[3], float out[4])
{
    memset(out, 0, 4 * sizeof *out);
    if (p->size.z != 0) return;
    float d[3] = {x[0] - p->camera.x, x[1] - p->camera.y, x[2] - p->camera.z};
    float fp = p->size.w != 0 ? p->accept.w : p->camera.w * sqrtf(dot3(d, d));
    rsm_history_cpu(p->prev_view_proj.m, (int)p->size.x, (int)p->size.y, hist, x, n, p->accept.y * fp, p->accept.z, out);
}

void rsm_temporal_cpu(const rsm_temporal_push *p, const rsm_temporal_texel *hist, const float *indirect, const float *gb_position,
                      const float *gb_normal, uint32_t x, uint32_t y, rsm_temporal_texel *out)
{
    size_t i = 4 * ((size_t)y * p->size.x + x);
    const float *c = &indirect[i], *pos = &gb_position[i];
    float acc[3] = {c[0], c[1], c[2]}, m = 0, n[3] = {0, 0, 0};
    if (pos[3] != 0) {
        const float *g = &gb_normal[i];
        float len = sqrtf(dot3(g, g));
        for (int k = 0; k < 3; k++) n[k] = g[k] / len;
        float h[4];
        history_at(p, hist, pos, n, h);
        m = fminf(h[3] + 1.0f, p->accept.x);
        for (int k = 0; k < 3; k++) acc[k] = h[k] + (c[k] - h[k]) / m;
    }
    *out = (rsm_temporal_texel){.indirect = {acc[0], acc[1], acc[2], m}, .position = {pos[0], pos[1], pos[2], pos[3] != 0 ? 1.0f : 0.0f},
                                .normal = {n[0], n[1], n[2], 0}};
}
