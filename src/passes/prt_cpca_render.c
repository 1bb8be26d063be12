#include "passes/prt_cpca_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "shaders_gen.h"
#include "shared.h"

static gpu_shader blob(int id) { return (gpu_shader){shader_blobs[id].name, shader_blobs[id].code, shader_blobs[id].size}; }

static bn_result upload(gpu_context *ctx, const char *name, uint64_t size, const void *data, gpu_buffer *out)
{
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size ? size : 16, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                     .data = size ? data : NULL}, out);
}

static bn_result make_pipelines(gpu_context *ctx, prt_cpca_renderer *r)
{
    const VkDescriptorType SB = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    gpu_binding pb[] = {{PRT_CPCA_BIND_LIGHT, SB}, {PRT_CPCA_BIND_VECTORS, SB}, {PRT_CPCA_BIND_PROJ, SB}};
    bn_result res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt_cpca.project", .shader = blob(SHADER_prt_cpca_project_comp),
                                                                          .bindings = pb, .binding_count = 3,
                                                                          .push_size = sizeof(prt_cpca_params)}, &r->project);
    // prt_render.glsl's constants: ORDER (the SH evaluation towards the camera) and GLOSSY; the rest unused here.
    const uint32_t order = (uint32_t)lround(sqrt((double)r->layout.terms)), glossy = r->layout.rows > 1;
    uint32_t spec[6] = {order, 1, glossy, order, 0, 0};
    gpu_binding sb[] = {{PRT_CPCA_BIND_PROJ, SB}, {PRT_CPCA_BIND_CLUSTER, SB}, {PRT_CPCA_BIND_WEIGHTS, SB},
                        {PRT_BIND_SHADED, SB},    {PRT_BIND_VERTICES, SB},    {PRT_BIND_SH, SB}};
    if (!res)
        res = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt_cpca.shade", .shader = blob(SHADER_prt_cpca_shade_comp),
                                                                    .bindings = sb, .binding_count = 6, .spec = spec, .spec_count = 6,
                                                                    .push_size = sizeof(prt_cpca_params)}, &r->shade);
    return res;
}

static bn_result upload_compressed(gpu_context *ctx, const prt_cpca *c, const prt_cpca_q16 *q, prt_cpca_renderer *r)
{
    const uint32_t d = c->dim, nv = c->vectors;
    // Per cluster its mean, then its basis vectors: the projection pass's vector index is c (1 + n') + j.
    float *y = bn_try_alloc((size_t)c->clusters * (1 + nv) * d, sizeof *y, "cpca cluster vectors");
    if (!y) return BN_EFAIL;
    for (uint32_t k = 0; k < c->clusters; k++) {
        float *o = y + (size_t)k * (1 + nv) * d;
        memcpy(o, c->mean + (size_t)k * d, d * sizeof *o);
        memcpy(o + d, c->basis + (size_t)k * nv * d, (size_t)nv * d * sizeof *o);
    }
    bn_result res;
    if (!(res = upload(ctx, "prt_cpca.vectors", (uint64_t)c->clusters * (1 + nv) * d * 4, y, &r->vectors_buf)) &&
        !(res = upload(ctx, "prt_cpca.proj", (uint64_t)c->clusters * (1 + nv) * r->layout.rows * 16, NULL, &r->proj)) &&
        !(res = q ? upload(ctx, "prt_cpca.packed", ((uint64_t)c->count * (1 + nv) + 1) / 2 * 4, q->packed, &r->cluster)
                  : upload(ctx, "prt_cpca.cluster", (uint64_t)c->count * 4, c->cluster, &r->cluster)) &&
        !(res = q ? upload(ctx, "prt_cpca.scale", (uint64_t)c->clusters * nv * 4, q->scale, &r->weights)
                  : upload(ctx, "prt_cpca.weights", (uint64_t)c->count * nv * 4, c->weights, &r->weights)))
        res = upload(ctx, "prt_cpca.light", sizeof r->light_rgb, NULL, &r->light);
    free(y);
    return res;
}

bn_result prt_cpca_renderer_create(gpu_context *ctx, const prt_mesh *m, const prt_cpca *c, const prt_cpca_q16 *q16, const prt_cpca_layout *lay,
                                   const prt_render_settings *s, prt_cpca_renderer *out)
{
    memset(out, 0, sizeof *out);
    if (s->shading != PRT_SHADING_VERTEX) {
        log_error("prt renderer: the cpca transport is shaded per vertex only");
        return BN_EINPUT;
    }
    if (c->count != m->vertex_count || c->dim != prt_cpca_dim(lay) || lay->terms > PRT_RENDER_MAX_TERMS ||
        (q16 && (q16->count != c->count || q16->clusters != c->clusters || q16->vectors != c->vectors))) {
        log_error("prt renderer: cpca transport of %u vectors of dimension %u does not fit %u vertices and %u x %u x %u", c->count, c->dim,
                  m->vertex_count, lay->rows, lay->terms, lay->channels);
        return BN_EINPUT;
    }
    out->layout = *lay, out->clusters = c->clusters, out->vectors = c->vectors, out->q16 = q16 != NULL;
    const int order = (int)lround(sqrt((double)lay->terms));
    bn_result res = lay->rows > 1 ? prt_renderer_create_mesh_glossy(ctx, m, order, s, &out->base) : prt_renderer_create_mesh(ctx, m, s, &out->base);
    if (!res) res = upload_compressed(ctx, c, q16, out);
    if (!res) res = make_pipelines(ctx, out);
    if (res) prt_cpca_renderer_destroy(ctx, out);
    return res;
}

void prt_cpca_renderer_destroy(gpu_context *ctx, prt_cpca_renderer *r)
{
    gpu_pipeline_destroy(ctx, &r->project);
    gpu_pipeline_destroy(ctx, &r->shade);
    gpu_buffer *b[] = {&r->light, &r->vectors_buf, &r->proj, &r->cluster, &r->weights};
    for (size_t i = 0; i < sizeof b / sizeof *b; i++) gpu_buffer_destroy(ctx, b[i]);
    prt_renderer_destroy(ctx, &r->base);
    memset(r, 0, sizeof *r);
}

void prt_cpca_renderer_set_lighting(prt_cpca_renderer *r, const sh_coeffs *light)
{
    memset(r->light_rgb, 0, sizeof r->light_rgb);
    for (uint32_t k = 0; k < r->layout.terms && (int)k < sh_count(light->order); k++)
        for (int c = 0; c < 3; c++) r->light_rgb[k][c] = (float)light->c[k][c];
}

typedef struct shade_job {
    prt_cpca_renderer *r;
    const render_camera *cam;
} shade_job;

// prt_record's shading step: the clusters' projections, then every vertex's rows into base.shaded.
static void record_shade(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *base, void *user)
{
    const shade_job *job = user;
    prt_cpca_renderer *r = job->r;
    prt_cpca_params prm = {.clusters = r->clusters, .vectors = r->vectors, .rows = r->layout.rows, .terms = r->layout.terms,
                           .channels = r->layout.channels, .vertex_count = base->vertex_count,
                           .stride = PRT_SHADED_STRIDE(base->glossy, (uint32_t)base->data_order), .flags = r->q16 ? PRT_CPCA_FLAG_Q16 : 0u,
                           .camera = {job->cam->ortho ? -job->cam->forward.x : job->cam->position.x,
                                      job->cam->ortho ? -job->cam->forward.y : job->cam->position.y,
                                      job->cam->ortho ? -job->cam->forward.z : job->cam->position.z, job->cam->ortho ? 0.0f : 1.0f}};
    // The previous frame's shading read the projections this dispatch rewrites.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_descriptor pd[] = {{.binding = PRT_CPCA_BIND_LIGHT, .buffer = &r->light}, {.binding = PRT_CPCA_BIND_VECTORS, .buffer = &r->vectors_buf},
                           {.binding = PRT_CPCA_BIND_PROJ, .buffer = &r->proj}};
    gpu_bind(ctx, cmd, &r->project, pd, 3);
    gpu_push_constants(cmd, &r->project, &prm, sizeof prm);
    vkCmdDispatch(cmd, gpu_groups(r->clusters * (1 + r->vectors) * r->layout.rows, PRT_SHADE_LOCAL), 1, 1);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
    gpu_descriptor sd[] = {{.binding = PRT_CPCA_BIND_PROJ, .buffer = &r->proj},         {.binding = PRT_CPCA_BIND_CLUSTER, .buffer = &r->cluster},
                           {.binding = PRT_CPCA_BIND_WEIGHTS, .buffer = &r->weights},   {.binding = PRT_BIND_SHADED, .buffer = &base->shaded},
                           {.binding = PRT_BIND_VERTICES, .buffer = &base->vertex_data}, {.binding = PRT_BIND_SH, .buffer = &base->sh_table}};
    gpu_bind(ctx, cmd, &r->shade, sd, 6);
    gpu_push_constants(cmd, &r->shade, &prm, sizeof prm);
    vkCmdDispatch(cmd, gpu_groups(base->vertex_count, PRT_SHADE_LOCAL), 1, 1);
}

void prt_cpca_record(gpu_context *ctx, VkCommandBuffer cmd, prt_cpca_renderer *r, const gpu_scene *g, const gpu_environment *env,
                     const render_camera *cam)
{
    gpu_cmd_update_buffer(cmd, &r->light, r->light_rgb, (VkDeviceSize)r->layout.terms * 16, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                          VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
    shade_job job = {.r = r, .cam = cam};
    prt_record_shaded_by(ctx, cmd, &r->base, g, env, cam, record_shade, &job);
}
