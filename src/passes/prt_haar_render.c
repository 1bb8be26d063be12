#include "passes/prt_haar_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "shaders_gen.h"
#include "shared.h"

uint32_t prt_haar_default_terms(uint32_t cube_size)
{
    uint32_t k = (uint32_t)lround(0.01 * 6.0 * cube_size * cube_size);
    return k < 6 ? 6 : k;
}

void prt_haar_transport_summary(const prt_haar_data *d, double *weights)
{
    const uint32_t nv = d->mesh.vertex_count, ch = d->channels;
    memset(weights, 0, d->coeff_count * sizeof *weights);
    uint64_t longest = 0;
    for (uint32_t v = 0; v < nv; v++)
        if (d->row_start[v + 1] - d->row_start[v] > longest) longest = d->row_start[v + 1] - d->row_start[v];
    double *vals = bn_xcalloc(longest ? longest : 1, sizeof *vals);
    for (uint32_t v = 0; v < nv; v++) {
        const uint64_t e0 = d->row_start[v];
        basis_sparse_row row = {.count = (uint32_t)(d->row_start[v + 1] - e0), .index = d->index + e0, .value = vals};
        for (uint32_t c = 0; c < ch; c++) { // one channel at a time: the channels' |T| add up
            for (uint32_t e = 0; e < row.count; e++) vals[e] = d->value[(e0 + e) * ch + c];
            basis_row_add_abs(&row, weights);
        }
    }
    free(vals);
    for (uint32_t i = 0; nv && i < d->coeff_count; i++) weights[i] /= nv;
}

static bn_result check_terms(const prt_haar_renderer *r, basis_select_rule rule, uint32_t k, const char *what)
{
    const uint32_t n = r->lighting.coeff_count, lo = r->lighting.basis.always_kept;
    if ((unsigned)rule > BASIS_SELECT_TRANSPORT) {
        log_error("%s: unknown selection rule %d", what, (int)rule);
        return BN_EINPUT;
    }
    if (k < lo || k > n) {
        log_error("%s: %u terms is out of range for the haar basis at cube size %u (%u..%u)", what, k, r->lighting.cube_size, lo, n);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result prt_haar_renderer_select(prt_haar_renderer *r, basis_select_rule rule, uint32_t terms, const char *what)
{
    if (!terms) terms = prt_haar_default_terms(r->lighting.cube_size);
    bn_result res = check_terms(r, rule, terms, what);
    if (!res) r->rule = rule, r->terms = terms;
    return res;
}

static bn_result upload(gpu_context *ctx, const char *name, uint64_t size, const void *data, gpu_buffer *out)
{
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size ? size : 16, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                     .data = size ? data : NULL}, out);
}

static bn_result upload_rows(gpu_context *ctx, const prt_haar_data *d, prt_haar_renderer *r)
{
    const uint32_t nv = d->mesh.vertex_count;
    if (d->entry_count >= UINT32_MAX) {
        log_error("haar transport: %llu entries do not fit the GPU's 32-bit row offsets", (unsigned long long)d->entry_count);
        return BN_EINPUT;
    }
    uint32_t *rs = bn_try_alloc((size_t)nv + 1, sizeof *rs, "haar transport rows");
    if (!rs) return BN_EFAIL;
    for (uint32_t v = 0; v <= nv; v++) rs[v] = (uint32_t)d->row_start[v];
    bn_result res;
    if (!(res = upload(ctx, "prt_haar.row_start", ((uint64_t)nv + 1) * 4, rs, &r->row_start)) &&
        !(res = upload(ctx, "prt_haar.index", d->entry_count * 4, d->index, &r->index)))
        res = upload(ctx, "prt_haar.value", d->entry_count * d->channels * 4, d->value, &r->value);
    free(rs);
    return res;
}

bn_result prt_haar_renderer_create(gpu_context *ctx, const prt_haar_data *d, const prt_haar_render_settings *s,
                                   prt_haar_renderer *out)
{
    memset(out, 0, sizeof *out);
    if (s->base.shading != PRT_SHADING_VERTEX) {
        log_error("--shading pixel: the haar basis is shaded per vertex only");
        return BN_EINPUT;
    }
    if (d->channels != 1 && d->channels != 3) {
        log_error("haar transport: %u channels (must be 1 or 3)", d->channels);
        return BN_EINPUT;
    }
    out->channels = d->channels, out->entry_count = d->entry_count, out->walk = s->walk;
    out->mean_row = d->mesh.vertex_count ? (double)d->entry_count / d->mesh.vertex_count : 0;
    bn_result r = haar_lighting_create(ctx, &(haar_lighting_desc){.name = "--cube-size", .cube_size = d->settings.cube_size}, &out->lighting);
    if (r) return r;
    if (out->lighting.coeff_count != d->coeff_count) {
        log_error("haar transport: %u coefficients for cube size %u (expected %u)", d->coeff_count, d->settings.cube_size,
                  out->lighting.coeff_count);
        haar_lighting_destroy(ctx, &out->lighting);
        return BN_EINPUT;
    }
    double *w = bn_try_alloc(d->coeff_count, sizeof *w, "haar transport summary");
    if (!w) r = BN_EFAIL;
    else prt_haar_transport_summary(d, w), r = haar_lighting_set_weights(ctx, &out->lighting, w, "haar transport summary");
    free(w);
    const VkDescriptorType SB = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    const gpu_binding b[] = {{PRT_HAAR_BIND_ROWS, SB}, {PRT_HAAR_BIND_INDEX, SB}, {PRT_HAAR_BIND_VALUE, SB},
                             {PRT_HAAR_BIND_LIGHT, SB}, {PRT_HAAR_BIND_KEPT, SB}, {PRT_BIND_SHADED, SB}};
    const shader_blob *cs = &shader_blobs[SHADER_prt_haar_shade_comp];
    if (r || (r = prt_haar_renderer_select(out, s->rule, s->terms, "--terms")) || (r = upload_rows(ctx, d, out)) ||
        (r = haar_light_pass_create(ctx, s->base.timer_slots, &out->light_pass)) ||
        (r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt_haar.shade", .shader = {cs->name, cs->code, cs->size},
                                                                  .bindings = b, .binding_count = 6,
                                                                  .push_size = sizeof(prt_haar_shade_params)}, &out->shade)) ||
        (r = prt_renderer_create_mesh(ctx, &d->mesh, &s->base, &out->base)))
        prt_haar_renderer_destroy(ctx, out);
    return r;
}

void prt_haar_renderer_destroy(gpu_context *ctx, prt_haar_renderer *r)
{
    prt_renderer_destroy(ctx, &r->base);
    haar_light_pass_destroy(ctx, &r->light_pass);
    haar_lighting_destroy(ctx, &r->lighting);
    gpu_buffer_destroy(ctx, &r->row_start);
    gpu_buffer_destroy(ctx, &r->index);
    gpu_buffer_destroy(ctx, &r->value);
    gpu_pipeline_destroy(ctx, &r->shade);
    memset(r, 0, sizeof *r);
}

prt_haar_walk prt_haar_walk_for(const prt_haar_renderer *r)
{
    if (r->walk != PRT_HAAR_WALK_AUTO) return r->walk;
    const double n = r->mean_row;
    return n > 0 && r->terms * (1.0 + ceil(log2(n))) < n ? PRT_HAAR_WALK_KEPT : PRT_HAAR_WALK_ROWS;
}

typedef struct shade_job {
    prt_haar_renderer *r;
    float scale;
} shade_job;

// prt_record's shading step: the sparse row products (prt_haar_shade.comp) into base.shaded.
static void record_shade(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *base, void *user)
{
    const shade_job *job = user;
    prt_haar_renderer *r = job->r;
    // The selection's compact pass wrote the lighting vector; this dispatch reads it.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_READ_BIT);
    prt_haar_shade_params prm = {.vertex_count = base->vertex_count, .channels = r->channels, .stride = PRT_SHADED_STRIDE(0u, 1u),
                                 .scale = job->scale,
                                 .product = prt_haar_walk_for(r) == PRT_HAAR_WALK_KEPT ? PRT_HAAR_PRODUCT_KEPT : PRT_HAAR_PRODUCT_ROWS};
    gpu_descriptor d[] = {{.binding = PRT_HAAR_BIND_ROWS, .buffer = &r->row_start}, {.binding = PRT_HAAR_BIND_INDEX, .buffer = &r->index},
                          {.binding = PRT_HAAR_BIND_VALUE, .buffer = &r->value}, {.binding = PRT_HAAR_BIND_LIGHT, .buffer = &r->lighting.light},
                          {.binding = PRT_HAAR_BIND_KEPT, .buffer = &r->lighting.kept}, {.binding = PRT_BIND_SHADED, .buffer = &base->shaded}};
    gpu_bind(ctx, cmd, &r->shade, d, 6);
    gpu_push_constants(cmd, &r->shade, &prm, sizeof prm);
    vkCmdDispatch(cmd, gpu_groups(base->vertex_count, PRT_SHADE_LOCAL), 1, 1);
}

void prt_haar_renderer_invalidate(prt_haar_renderer *r) { r->key_valid = false; }

static bool same_key(const prt_haar_light_key *a, const prt_haar_light_key *b)
{
    bool same = a->generation == b->generation && a->terms == b->terms && a->cube_size == b->cube_size && a->rule == b->rule;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) same = same && a->rotation[i][j] == b->rotation[i][j];
    return same;
}

void prt_haar_record(gpu_context *ctx, VkCommandBuffer cmd, prt_haar_renderer *r, const gpu_scene *g, const gpu_environment *env,
                     const render_camera *cam, const gpu_image *cube)
{
    prt_haar_light_key key = {.generation = env->generation, .terms = r->terms, .cube_size = r->lighting.cube_size, .rule = r->rule};
    memcpy(key.rotation, env->rotation, sizeof key.rotation);
    const bool reuse = !cube && r->key_valid && same_key(&key, &r->key);
    if (!reuse) {
        if (!cube) {
            haar_light_record_resample_rotated(ctx, cmd, &r->light_pass, &r->lighting, &env->latlong, env->rotation);
            cube = &r->lighting.cube;
            r->key = key, r->key_valid = true;
        } else {
            r->key_valid = false;
        }
        haar_light_record_transform(ctx, cmd, &r->light_pass, &r->lighting, cube);
        // K and the rule were checked when set, and the transport summary was uploaded at creation.
        BN_CHECK(haar_light_record_select(ctx, cmd, &r->light_pass, &r->lighting, r->rule, r->terms, "--terms") == BN_OK);
        r->lighting_runs++;
    }
    // Without a map the stand-in is black (environment.h): no light, as the SH renderer's zero vector.
    shade_job job = {.r = r, .scale = env->present ? (float)(env->scale / M_PI) : 0.0f};
    prt_record_shaded_by(ctx, cmd, &r->base, g, env, cam, record_shade, &job);
}
