#include "passes/path.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/envmap.h"
#include "passes/gpu_scene.h"
#include "scene/tangent.h"
#include "shaders_gen.h"
#include "shared.h"

#define X_NAME(id, name) name,
const char *const path_scope_names[PATH_SCOPE_COUNT] = {PATH_SCOPES(X_NAME)};
#undef X_NAME
const char *const path_strategy_names[] = {"mis", "light", "bsdf", NULL};
const char *const path_mode_names[] = {"none", "rsm", NULL};

static double luminance_d(const float *c)
{
    return 0.2126 * fmax(c[0], 0.0) + 0.7152 * fmax(c[1], 0.0) + 0.0722 * fmax(c[2], 0.0);
}

static double tri_area(const scene *s, uint32_t t)
{
    const float *a = s->positions + 3 * s->indices[3 * t], *b = s->positions + 3 * s->indices[3 * t + 1],
                *c = s->positions + 3 * s->indices[3 * t + 2];
    double e1[3] = {b[0] - (double)a[0], b[1] - (double)a[1], b[2] - (double)a[2]};
    double e2[3] = {c[0] - (double)a[0], c[1] - (double)a[1], c[2] - (double)a[2]};
    double x = e1[1] * e2[2] - e1[2] * e2[1], y = e1[2] * e2[0] - e1[0] * e2[2], z = e1[0] * e2[1] - e1[1] * e2[0];
    return 0.5 * sqrt(x * x + y * y + z * z);
}

size_t path_env_tables(const image *env, float **out)
{
    *out = NULL;
    uint32_t W = env->width, H = env->height;
    size_t n = (size_t)(H + 1) + (size_t)H * (W + 1) + (size_t)W * H;
    float *t = bn_try_alloc(n, sizeof(float), "environment sampling tables");
    double *w = bn_try_alloc((size_t)W * H, sizeof(double), "environment sampling tables");
    if (!t || !w) {
        free(t);
        free(w);
        return 0;
    }
    float *marg = t, *cond = t + H + 1, *pdf = cond + (size_t)H * (W + 1);
    double total = 0;
    double *row_sum = bn_xcalloc(H, sizeof(double));
    for (uint32_t j = 0; j < H; j++) {
        double omega = envmap_texel_solid_angle_sr(W, H, j);
        for (uint32_t i = 0; i < W; i++) {
            double v = luminance_d(image_at(env, i, j)) * omega;
            w[(size_t)j * W + i] = v;
            row_sum[j] += v;
        }
        total += row_sum[j];
    }
    // Marginal over rows, conditional over columns of each row: CDFs with their leading 0, accumulated in double
    // and rounded once. A row without weight gets a uniform conditional (it is never drawn).
    double acc = 0;
    marg[0] = 0;
    for (uint32_t j = 0; j < H; j++) {
        acc += row_sum[j];
        marg[j + 1] = total > 0 ? (float)(acc / total) : (float)(j + 1) / H;
        float *c = cond + (size_t)j * (W + 1);
        double r = 0;
        c[0] = 0;
        for (uint32_t i = 0; i < W; i++) {
            r += w[(size_t)j * W + i];
            c[i + 1] = row_sum[j] > 0 ? (float)(r / row_sum[j]) : (float)(i + 1) / W;
        }
        c[W] = 1.0f;
        double omega = envmap_texel_solid_angle_sr(W, H, j);
        for (uint32_t i = 0; i < W; i++) pdf[(size_t)j * W + i] = total > 0 ? (float)(w[(size_t)j * W + i] / (total * omega)) : 0.0f;
    }
    marg[H] = 1.0f;
    free(row_sum);
    free(w);
    *out = t;
    return n;
}

// A 3x3 rotation (row-major m[row][col]) as a column-major mat4, or its transpose (= inverse).
static void mat4_from_3x3(const double m[3][3], bool transpose, float *out16)
{
    memset(out16, 0, 16 * sizeof(float));
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) out16[c * 4 + r] = (float)(transpose ? m[c][r] : m[r][c]); // column-major
    out16[15] = 1;
}

// Triangles (indices and material) and vertices. The triangles stay with the caller, who frees them: the
// sampling table reads their materials.
static bn_result upload_geometry(gpu_context *ctx, path_tracer *pt, const scene *s, path_prim **prims_out)
{
    *prims_out = NULL;
    uint32_t ntri = s->index_count / 3;
    path_prim *prims = bn_try_alloc(ntri ? ntri : 1, sizeof *prims, "path tracer triangles");
    path_vertex *verts = bn_try_alloc(s->vertex_count ? s->vertex_count : 1, sizeof *verts, "path tracer vertices");
    if (!prims || !verts) {
        free(prims);
        free(verts);
        return BN_EFAIL;
    }
    memset(prims, 0, sizeof *prims);
    memset(verts, 0, sizeof *verts);
    for (uint32_t si = 0; si < s->surface_count; si++) {
        const scene_surface *sf = &s->surfaces[si];
        for (uint32_t t = sf->first_index / 3; t < (sf->first_index + sf->index_count) / 3; t++)
            prims[t] = (path_prim){s->indices[3 * t], s->indices[3 * t + 1], s->indices[3 * t + 2], (uint32_t)sf->material};
    }
    for (uint32_t i = 0; i < s->vertex_count; i++) {
        const float *p = s->positions + 3 * i, *n = s->normals + 3 * i, *uv = s->texcoords + 2 * i, *c = s->colors + 4 * i;
        const float *uv1 = s->texcoords1 ? s->texcoords1 + 2 * i : (const float[2]){0, 0};
        float t[4] = {0, 0, 0, 1};
        if (s->tangents) memcpy(t, s->tangents + 4 * (size_t)i, sizeof t);
        else scene_tangent_any(n, t); // built-ins: any frame (only anisotropy or a normal map would need the file's)
        verts[i] = (path_vertex){{p[0], p[1], p[2], uv[0]}, {n[0], n[1], n[2], uv[1]}, {c[0], c[1], c[2], c[3]},
                                 {t[0], t[1], t[2], t[3]}, {uv1[0], uv1[1], 0, 0}};
    }
    bn_result r = gpu_storage_buffer_create(ctx, "path.prims", prims, sizeof *prims * (ntri ? ntri : 1), &pt->prims);
    if (!r) r = gpu_storage_buffer_create(ctx, "path.vertices", verts, sizeof *verts * (s->vertex_count ? s->vertex_count : 1), &pt->vertices);
    free(verts);
    if (r) {
        free(prims);
        return r;
    }
    *prims_out = prims;
    return BN_OK;
}

// Sampling table: emissive triangles by area x luminance of the emissive factor (the full path tracer), or
// every reflecting triangle by area (the diagnostic). Accumulated in double, rounded once. Sets table_count and
// emitter_power (or reflector_area_m2).
static bn_result upload_sampling_table(gpu_context *ctx, path_tracer *pt, const scene *s, const path_prim *prims)
{
    uint32_t ntri = s->index_count / 3;
    bool diagnostic = pt->set.mode == PATH_MODE_RSM_DIAGNOSTIC;
    double *weight = bn_try_alloc(ntri ? ntri : 1, sizeof(double), "path tracer sampling table");
    path_emitter *table = bn_try_alloc(ntri ? ntri : 1, sizeof(path_emitter), "path tracer sampling table");
    if (!weight || !table) {
        free(weight);
        free(table);
        return BN_EFAIL;
    }
    double total = 0;
    uint32_t count = 0;
    for (uint32_t t = 0; t < ntri; t++) {
        const scene_material *m = &s->materials[prims[t].material];
        double w = diagnostic ? (m->unlit ? 0.0 : 1.0) : luminance_d(m->emissive);
        w *= w > 0 ? tri_area(s, t) : 0.0;
        if (w > 0) weight[count] = w, table[count].prim = t, total += w, count++;
    }
    double acc = 0;
    for (uint32_t k = 0; k < count; k++) {
        acc += weight[k];
        table[k].cdf = k + 1 == count ? 1.0f : (float)(acc / total);
        table[k].pad0 = table[k].pad1 = 0;
    }
    if (!count) memset(table, 0, sizeof *table);
    pt->table_count = count;
    if (diagnostic) pt->reflector_area_m2 = total;
    else pt->emitter_power = total;
    free(weight);
    bn_result r = gpu_storage_buffer_create(ctx, "path.table", table, sizeof *table * (count ? count : 1), &pt->table);
    free(table);
    return r;
}

// Materials, after the sampling table (p_A of light sampling needs emitter_power and table_count); sets the
// alpha-mask and emitter-NEE flags.
static bn_result upload_materials(gpu_context *ctx, path_tracer *pt, const scene *s)
{
    bool diagnostic = pt->set.mode == PATH_MODE_RSM_DIAGNOSTIC;
    uint32_t count = pt->table_count;
    double total = pt->emitter_power;
    path_material *mats = bn_xcalloc(s->material_count ? s->material_count : 1, sizeof *mats);
    bool alpha_mask = false, alpha_blend = false;
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        double lum = luminance_d(m->emissive);
        mats[i].base_color = (gvec4){m->base_color[0], m->base_color[1], m->base_color[2], m->base_color[3]};
        // p_A of light sampling for every emitting triangle of this material: luminance / sum(area x luminance).
        float pa = !diagnostic && count && lum > 0 ? (float)(lum / total) : 0.0f;
        mats[i].emissive = (gvec4){m->emissive[0], m->emissive[1], m->emissive[2], pa};
        mats[i].params = (gvec4){m->metallic, m->roughness, m->alpha_cutoff, m->normal_scale};
        mats[i].flags.x = (m->unlit ? MATERIAL_UNLIT : 0) | (m->alpha_mode == SCENE_ALPHA_MASK ? MATERIAL_ALPHA_MASK : 0) |
                          (m->double_sided ? MATERIAL_DOUBLE_SIDED : 0);
        mats[i].flags.y = m->base_color_texture >= 0 ? (uint32_t)m->base_color_texture + 1 : 0;
        mats[i].flags.z = m->emissive_texture >= 0 ? (uint32_t)m->emissive_texture + 1 : 0;
        mats[i].flags.w = m->alpha_mode == SCENE_ALPHA_BLEND ? PATH_MATERIAL_BLEND : 0;
        mats[i].tex = (guvec4){(uint32_t)(m->metallic_roughness_texture + 1), (uint32_t)(m->normal_texture + 1),
                               (uint32_t)(m->anisotropy_texture + 1), 0};
        mats[i].aniso = (gvec4){m->anisotropy_strength, m->anisotropy_rotation, 0, 0};
        static const scene_texture_slot slots[PATH_SLOTS] = {SCENE_TEX_BASE_COLOR, SCENE_TEX_METALLIC_ROUGHNESS,
                                                             SCENE_TEX_NORMAL, SCENE_TEX_EMISSIVE, SCENE_TEX_ANISOTROPY};
        for (uint32_t k = 0; k < PATH_SLOTS; k++) {
            // scene_uv_apply's closed form as two rows (gpu_scene.c's uv_rows for the G-buffer does the same).
            const scene_uv_transform *t = &m->uv[slots[k]];
            float c = cosf(t->rotation), sn = sinf(t->rotation);
            mats[i].uv[2 * k] = (gvec4){c * t->scale[0], sn * t->scale[1], t->offset[0], (float)t->texcoord};
            mats[i].uv[2 * k + 1] = (gvec4){-sn * t->scale[0], c * t->scale[1], t->offset[1], 0};
        }
        alpha_blend |= m->alpha_mode == SCENE_ALPHA_BLEND;
        alpha_mask |= m->alpha_mode == SCENE_ALPHA_MASK;
    }
    // BLEND is stochastic transparency (docs/path.md): the pass-through test of MASK with a random cutoff.
    if (alpha_mask || (alpha_blend && pt->set.gltf)) pt->flags |= PATH_FLAG_ALPHA_MASK;
    if (!diagnostic && count && pt->set.strategy != PATH_STRATEGY_BSDF) pt->flags |= PATH_FLAG_EMITTER_NEE;
    bn_result r = gpu_storage_buffer_create(ctx, "path.materials", mats, sizeof *mats * (s->material_count ? s->material_count : 1), &pt->materials);
    free(mats);
    return r;
}

// Textures: a uvec4 header per texture (texel offset in uints, width, height, PATH_TEX_* flags), then the
// RGBA8 texels of each, row 0 at the top.
static bn_result upload_textures(gpu_context *ctx, path_tracer *pt, const scene *s)
{
    size_t words = 4 * (size_t)(s->texture_count ? s->texture_count : 1);
    for (uint32_t i = 0; i < s->texture_count; i++) words += (size_t)s->textures[i].width * s->textures[i].height;
    if (words > ctx->props.limits.maxStorageBufferRange / 4) {
        log_error("%s: textures of %.1f MiB exceed the device's storage-buffer range (%.1f MiB)", s->name, words / 262144.0,
                  ctx->props.limits.maxStorageBufferRange / 1048576.0);
        return BN_EINPUT;
    }
    uint32_t *tex = bn_try_alloc(words, 4, "path tracer textures");
    if (!tex) return BN_EFAIL;
    memset(tex, 0, 16);
    size_t at = 4 * (size_t)(s->texture_count ? s->texture_count : 1);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        const scene_texture *t = &s->textures[i];
        tex[4 * i] = (uint32_t)at, tex[4 * i + 1] = t->width, tex[4 * i + 2] = t->height;
        tex[4 * i + 3] = ((uint32_t)t->wrap_s << PATH_TEX_WRAP_S_SHIFT) | ((uint32_t)t->wrap_t << PATH_TEX_WRAP_T_SHIFT) |
                         (t->nearest ? PATH_TEX_NEAREST : 0);
        memcpy(tex + at, t->rgba8, (size_t)t->width * t->height * 4); // RGBA bytes = unpackUnorm4x8 order
        at += (size_t)t->width * t->height;
    }
    bn_result r = gpu_storage_buffer_create(ctx, "path.textures", tex, words * 4, &pt->textures);
    free(tex);
    return r;
}

static bn_result upload_lights(gpu_context *ctx, path_tracer *pt, const scene *s)
{
    gpu_light *lights = bn_xcalloc(s->light_count ? s->light_count : 1, sizeof *lights);
    for (uint32_t i = 0; i < s->light_count; i++) lights[i] = gpu_light_from_scene(&s->lights[i], -1, 0);
    bn_result r = gpu_storage_buffer_create(ctx, "path.lights", lights, sizeof *lights * (s->light_count ? s->light_count : 1), &pt->lights);
    free(lights);
    return r;
}

// Scene tables: triangles, vertices, the sampling table (emitters, or reflectors for the diagnostic), materials,
// textures, lights.
static bn_result upload_scene(gpu_context *ctx, path_tracer *pt, const scene *s)
{
    path_prim *prims;
    bn_result r = upload_geometry(ctx, pt, s, &prims);
    if (r) return r;
    r = upload_sampling_table(ctx, pt, s, prims);
    free(prims);
    if (!r) r = upload_materials(ctx, pt, s);
    if (!r) r = upload_textures(ctx, pt, s);
    if (!r) r = upload_lights(ctx, pt, s);
    return r;
}

bn_result path_tracer_create(gpu_context *ctx, const scene *s, const image *env, const render_camera *cam,
                             const path_settings *set, path_tracer *pt)
{
    memset(pt, 0, sizeof *pt);
    pt->set = *set;
    if (!pt->set.rr_start) pt->set.rr_start = PATH_DEFAULT_RR_START;
    if (!(pt->set.submit_target_ms > 0)) pt->set.submit_target_ms = 250;
    if (!pt->set.band_pixels) pt->set.band_pixels = ctx->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? 16384u : 1u << 20;
    BN_CHECK(set->bounces >= PATH_BOUNCES_INFINITE && set->bounces <= PATH_MAX_BOUNCES);
    bool identity = true;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) identity &= set->env_rotation[i][j] == 0;
    if (identity)
        for (int i = 0; i < 3; i++) pt->set.env_rotation[i][i] = 1;
    pt->width = cam->width, pt->height = cam->height;
    // Bands of whole rows, a multiple of 8 rows (the accumulation buffer's band offsets are then multiples of
    // 256 bytes, the largest minStorageBufferOffsetAlignment Vulkan allows).
    uint32_t rows = pt->set.band_pixels / pt->width / 8 * 8;
    pt->band_rows = rows < 8 ? 8 : rows > pt->height ? (pt->height + 7) / 8 * 8 : rows;
    pt->dispatches_per_submit = 1;

    bn_result r;
    rt_bvh bvh;
    if ((r = rt_bvh_init_scene(&bvh, s, NULL))) return r;
    r = rt_gpu_bvh_create(ctx, &bvh, "path", &pt->bvh);
    rt_bvh_finish(&bvh);
    if (r) goto fail;
    if ((r = upload_scene(ctx, pt, s))) goto fail;

    if ((r = gpu_environment_create(ctx, env, set->env_scale, &pt->env))) goto fail;
    float *tables = NULL;
    size_t nt = 1;
    if (env) {
        pt->flags |= PATH_FLAG_ENV;
        if (set->strategy != PATH_STRATEGY_BSDF) pt->flags |= PATH_FLAG_ENV_NEE;
        if (!(nt = path_env_tables(env, &tables))) {
            r = BN_EFAIL;
            goto fail;
        }
    } else {
        tables = bn_xcalloc(1, sizeof(float));
    }
    r = gpu_storage_buffer_create(ctx, "path.env_tables", tables, nt * sizeof(float), &pt->env_tables);
    free(tables);
    if (r) goto fail;
    if (set->strategy != PATH_STRATEGY_LIGHT) pt->flags |= PATH_FLAG_BSDF_HITS;
    if (set->jitter) pt->flags |= PATH_FLAG_JITTER;
    if (set->mode == PATH_MODE_RSM_DIAGNOSTIC) pt->flags |= PATH_FLAG_RSM_DIAGNOSTIC;
    else if (set->gltf) pt->flags |= PATH_FLAG_GLTF | (set->uniform_bsdf ? PATH_FLAG_UNIFORM_BSDF : 0);
    else if (set->glossy) pt->flags |= PATH_FLAG_GLOSSY;

    path_frame f;
    memset(&f, 0, sizeof f);
    memcpy(f.inv_view_proj.m, cam->inv_view_proj.m, sizeof f.inv_view_proj.m);
    mat4_from_3x3(pt->set.env_rotation, true, f.map_from_world.m);
    mat4_from_3x3(pt->set.env_rotation, false, f.world_from_map.m);
    f.size = (guvec4){pt->width, pt->height, s->light_count, pt->flags};
    f.counts = (guvec4){set->bounces == PATH_BOUNCES_INFINITE ? PATH_BOUNCES_UNLIMITED : (uint32_t)set->bounces, pt->table_count,
                        pt->set.rr_start, PATH_MAX_REFLECTIONS};
    // Three 32-bit words of the seed (splitmix64 of it, so nearby seeds give unrelated words).
    uint64_t z = set->seed + 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    f.seed = (guvec4){(uint32_t)z, (uint32_t)(z >> 32), (uint32_t)(set->seed >> 32) ^ (uint32_t)set->seed ^ 0x5bd1e995u, 0};
    uint32_t ew = env ? env->width : 1, eh = env ? env->height : 1;
    f.env_size = (guvec4){ew, eh, eh + 1, (eh + 1) + eh * (ew + 1)};
    f.env = (gvec4){set->env_scale, (float)pt->reflector_area_m2, 0, 0};
    if ((r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "path.frame", .size = sizeof f, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                       .memory = GPU_MEMORY_UPLOAD, .data = &f}, &pt->frame)))
        goto fail;

    VkDeviceSize accum = (VkDeviceSize)pt->width * pt->height * 32;
    if ((VkDeviceSize)pt->band_rows * pt->width * 32 > ctx->props.limits.maxStorageBufferRange) {
        log_error("path tracer: %u-pixel rows are too wide for the device's storage-buffer range", pt->width);
        r = BN_EINPUT;
        goto fail;
    }
    if ((r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "path.accum", .size = accum, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &pt->accum)) ||
        (r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "path.dispatches", .size = PATH_DISPATCH_STRIDE * PATH_MAX_DISPATCHES,
                                                       .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_UPLOAD}, &pt->dispatch)))
        goto fail;

    const shader_blob *cs = &shader_blobs[ctx->shader_float64 ? SHADER_path_trace_comp : SHADER_path_trace_f_comp];
    const gpu_binding b[] = {{PATH_BIND_FRAME, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_NODES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_TRIS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_PRIMS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_VERTICES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_MATERIALS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_TEXTURES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_LIGHTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_TABLE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_ENV, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                             {PATH_BIND_ENV_TABLES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_ACCUM, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {PATH_BIND_DISPATCH, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    if ((r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "path.trace", .shader = {cs->name, cs->code, cs->size},
                                                                  .bindings = b, .binding_count = 13},
                                         &pt->pipeline)) ||
        (r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "path.timer", .scope_names = path_scope_names,
                                                     .scope_count = PATH_SCOPE_COUNT}, &pt->timer)))
        goto fail;
    pt->gpu_ms = ctx->timestamps ? 0.0 : NAN;
    return BN_OK;
fail:
    path_tracer_destroy(ctx, pt);
    return r;
}

void path_tracer_destroy(gpu_context *ctx, path_tracer *pt)
{
    rt_gpu_bvh_destroy(ctx, &pt->bvh);
    gpu_environment_destroy(ctx, &pt->env);
    gpu_buffer *bufs[] = {&pt->frame, &pt->prims, &pt->vertices, &pt->materials, &pt->textures,
                          &pt->lights, &pt->table, &pt->env_tables, &pt->accum, &pt->dispatch};
    for (size_t i = 0; i < sizeof bufs / sizeof *bufs; i++) gpu_buffer_destroy(ctx, bufs[i]);
    gpu_pipeline_destroy(ctx, &pt->pipeline);
    gpu_timer_destroy(ctx, &pt->timer);
    memset(pt, 0, sizeof *pt);
}

// Dispatch `slot` of a submission: the sample in the band, both described at that slot of the dispatch buffer.
static void record_dispatch(gpu_context *ctx, VkCommandBuffer cmd, path_tracer *pt, const path_dispatch *dp, uint32_t slot)
{
    VkDeviceSize stride = (VkDeviceSize)pt->width * 32;
    gpu_descriptor d[] = {{.binding = PATH_BIND_FRAME, .buffer = &pt->frame},
                          {.binding = PATH_BIND_NODES, .buffer = &pt->bvh.nodes},
                          {.binding = PATH_BIND_TRIS, .buffer = &pt->bvh.tris},
                          {.binding = PATH_BIND_PRIMS, .buffer = &pt->prims},
                          {.binding = PATH_BIND_VERTICES, .buffer = &pt->vertices},
                          {.binding = PATH_BIND_MATERIALS, .buffer = &pt->materials},
                          {.binding = PATH_BIND_TEXTURES, .buffer = &pt->textures},
                          {.binding = PATH_BIND_LIGHTS, .buffer = &pt->lights},
                          {.binding = PATH_BIND_TABLE, .buffer = &pt->table},
                          {.binding = PATH_BIND_ENV, .image = &pt->env.latlong, .sampler = pt->env.sampler},
                          {.binding = PATH_BIND_ENV_TABLES, .buffer = &pt->env_tables},
                          {.binding = PATH_BIND_ACCUM, .buffer = &pt->accum, .offset = dp->row0 * stride, .range = dp->rows * stride},
                          {.binding = PATH_BIND_DISPATCH, .buffer = &pt->dispatch, .offset = (VkDeviceSize)slot * PATH_DISPATCH_STRIDE,
                           .range = sizeof(path_dispatch)}};
    gpu_bind(ctx, cmd, &pt->pipeline, d, 13);
    vkCmdDispatch(cmd, gpu_groups(pt->width, PATH_LOCAL), gpu_groups(dp->rows, PATH_LOCAL), 1);
    // The next sample of this band reads what this one wrote, and the readback (a copy, or the host through the
    // mapping) what the last one did.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_READ_BIT |
                           VK_ACCESS_2_HOST_READ_BIT);
}

bn_result path_tracer_add_samples(gpu_context *ctx, path_tracer *pt, uint32_t spp)
{
    uint32_t bands = (pt->height + pt->band_rows - 1) / pt->band_rows;
    uint64_t total = (uint64_t)spp * bands, done = 0;
    if ((uint64_t)pt->samples + spp > (1u << 24)) {
        log_error("path tracer: more than 2^24 samples per pixel (the running mean counts in float)");
        return BN_EINPUT;
    }
    progress prog;
    if (pt->set.progress) progress_begin(&prog, pt->set.mode == PATH_MODE_RSM_DIAGNOSTIC ? "path (rsm diagnostic)" : "path", total);
    bn_result r = BN_OK;
    while (done < total) {
        uint64_t n = total - done < pt->dispatches_per_submit ? total - done : pt->dispatches_per_submit;
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "path.trace");
        gpu_timer_frame_begin(ctx, &pt->timer, cmd);
        gpu_timer_begin(ctx, &pt->timer, cmd, PATH_SCOPE_TRACE);
        if (pt->samples == 0 && done == 0) { // sample 0 reads zeros: the shader has no branch on the sample index
            // The clear waits for earlier traces (writes) and readbacks (reads) of the buffer, the first trace for
            // the clear. Its stage is named as CLEAR and COPY (GPU_STAGE_BUFFER_WRITE): a barrier from CLEAR alone
            // left the fill and the trace unordered for the validation layer (SYNC-HAZARD-WRITE-AFTER-WRITE).
            gpu_barriers b = {0};
            gpu_barriers_buffer(&b, &pt->accum, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                                VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT);
            gpu_barriers_record(cmd, &b);
            vkCmdFillBuffer(cmd, pt->accum.buffer, 0, VK_WHOLE_SIZE, 0);
            gpu_barriers_buffer(&b, &pt->accum, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                                VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
            gpu_barriers_record(cmd, &b);
        }
        // The previous submission has completed (each one is waited for), so the dispatch buffer is free to write.
        for (uint64_t k = 0; k < n; k++) {
            uint64_t item = done + k;
            uint32_t band = (uint32_t)(item % bands), row0 = band * pt->band_rows;
            path_dispatch dp = {.row0 = row0, .rows = pt->height - row0 < pt->band_rows ? pt->height - row0 : pt->band_rows,
                                .sample_index = pt->samples + (uint32_t)(item / bands)};
            memcpy((uint8_t *)pt->dispatch.mapped + k * PATH_DISPATCH_STRIDE, &dp, sizeof dp);
            record_dispatch(ctx, cmd, pt, &dp, (uint32_t)k);
        }
        gpu_timer_end(ctx, &pt->timer, cmd, PATH_SCOPE_TRACE);
        double ms;
        if ((r = gpu_cmd_submit_wait(ctx, cmd, &ms))) break;
        gpu_timer_collect(ctx, &pt->timer);
        pt->gpu_ms += gpu_timer_ms(&pt->timer, PATH_SCOPE_TRACE);
        pt->wall_ms += ms;
        pt->submits++;
        pt->dispatches += (uint32_t)n;
        done += n;
        if (pt->set.progress) progress_update(&prog, done);
        // Aim the next submission at the target time from this one's time per dispatch.
        double per = ms / (double)n, want = per > 0 ? pt->set.submit_target_ms / per : 1024;
        pt->dispatches_per_submit = want < 1 ? 1 : want > PATH_MAX_DISPATCHES ? PATH_MAX_DISPATCHES : (uint32_t)want;
    }
    if (pt->set.progress) progress_end(&prog);
    if (!r) pt->samples += spp;
    return r;
}

bn_result path_tracer_read(gpu_context *ctx, path_tracer *pt, image *mean, float **variance)
{
    memset(mean, 0, sizeof *mean);
    if (variance) *variance = NULL;
    if (variance && pt->samples < 2) {
        log_error("path tracer: a variance estimate needs at least 2 samples per pixel (have %u)", pt->samples);
        return BN_EINPUT;
    }
    size_t px = (size_t)pt->width * pt->height;
    float *acc = bn_try_alloc(px, 32, "path tracer readback");
    if (!acc) return BN_EFAIL;
    bn_result r = gpu_buffer_readback(ctx, &pt->accum, 0, acc, px * 32);
    if (!r) r = image_alloc(mean, pt->width, pt->height, "path tracer image");
    if (!r && variance && !(*variance = bn_try_alloc(px, 3 * sizeof(float), "path tracer variance"))) r = BN_EFAIL;
    if (r) {
        image_free(mean);
        free(acc);
        return r;
    }
    double n = pt->samples;
    for (size_t i = 0; i < px; i++) {
        const float *m = acc + 8 * i, *m2 = m + 4;
        mean->px[4 * i] = m[0], mean->px[4 * i + 1] = m[1], mean->px[4 * i + 2] = m[2], mean->px[4 * i + 3] = 1;
        // Variance of the mean of n samples: s^2 / n with the unbiased s^2 = M2 / (n - 1).
        if (variance)
            for (int c = 0; c < 3; c++) (*variance)[3 * i + c] = (float)(m2[c] / ((n - 1) * n));
    }
    free(acc);
    return BN_OK;
}
