#include "passes/basis_light.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "shaders_gen.h"
#include "shared.h"

bn_result basis_light_pass_create(gpu_context *ctx, basis_light_pass *p)
{
    memset(p, 0, sizeof *p);
    const shader_blob *cs = &shader_blobs[SHADER_basis_moments_comp];
    const gpu_binding b[] = {{BASIS_MOM_BIND_CUBE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                             {BASIS_MOM_BIND_TEXELS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {BASIS_MOM_BIND_LOBES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                             {BASIS_MOM_BIND_PARTIALS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "basis.moments", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = b, .binding_count = 4,
                                                                       .push_size = sizeof(basis_moments_params)}, &p->moments);
    if (!r) r = cube_convert_create(ctx, &p->convert);
    if (!r) r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "basis.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &p->nearest);
    if (r) basis_light_pass_destroy(ctx, p);
    return r;
}

void basis_light_pass_destroy(gpu_context *ctx, basis_light_pass *p)
{
    gpu_pipeline_destroy(ctx, &p->moments);
    cube_convert_destroy(ctx, &p->convert);
    gpu_sampler_destroy(ctx, p->nearest);
    memset(p, 0, sizeof *p);
}

// The per-texel table (direction, solid angle) and the lobes, from the basis's double tables rounded once.
static bn_result upload_tables(gpu_context *ctx, const basis *b, gpu_buffer *texels, gpu_buffer *lobes)
{
    float *t = bn_try_alloc(b->texel_count, 16, "basis texel table"), *l = bn_try_alloc(b->coeff_count, 16, "basis lobe table");
    bn_result r = t && l ? BN_OK : BN_EFAIL;
    for (uint32_t i = 0; !r && i < b->texel_count; i++) {
        double d[3];
        basis_texel_dir(b, i, d);
        t[4 * i] = (float)d[0], t[4 * i + 1] = (float)d[1], t[4 * i + 2] = (float)d[2], t[4 * i + 3] = (float)basis_texel_sr(b, i);
    }
    if (!r) basis_lobe_table(b, l);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "basis.texels", .size = 16ull * b->texel_count,
                                                          .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = t}, texels);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "basis.lobes", .size = 16ull * b->coeff_count,
                                                          .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = l}, lobes);
    free(t), free(l);
    return r;
}

// Records the conversion into cube and the moments into partials; submits and waits.
// Partial sums per lobe: SG one per chunk of texels, PC one (its own block).
static uint32_t chunk_count(const basis *b)
{
    return b->desc.kind == BASIS_SG ? gpu_groups(b->texel_count, BASIS_MOM_CHUNK) : 1;
}

static bn_result run_moments(gpu_context *ctx, basis_light_pass *p, const basis *b, const gpu_image *latlong, gpu_image *cube,
                             const double rotation[3][3], const gpu_buffer *texels, const gpu_buffer *lobes,
                             const gpu_buffer *partials, double *wall_ms)
{
    const uint32_t chunks = chunk_count(b);
    basis_moments_params params = {.size = b->cube_size, .kind = b->desc.kind == BASIS_SG ? BASIS_MOM_SG : BASIS_MOM_PC,
                                   .lobes = b->coeff_count, .pc_n = b->desc.kind == BASIS_PC ? b->desc.terms : 1};
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "basis.light");
    cube_convert_record_rotated(ctx, cmd, &p->convert, latlong, cube, 0, rotation);
    gpu_descriptor d[] = {{.binding = BASIS_MOM_BIND_CUBE, .image = cube, .sampler = p->nearest},
                          {.binding = BASIS_MOM_BIND_TEXELS, .buffer = texels},
                          {.binding = BASIS_MOM_BIND_LOBES, .buffer = lobes},
                          {.binding = BASIS_MOM_BIND_PARTIALS, .buffer = partials}};
    gpu_bind(ctx, cmd, &p->moments, d, 4);
    gpu_push_constants(cmd, &p->moments, &params, sizeof params);
    vkCmdDispatch(cmd, gpu_groups(b->coeff_count, BASIS_MOM_LOCAL), chunks, 1);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT |
                       VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_HOST_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
    return gpu_cmd_submit_wait(ctx, cmd, wall_ms);
}

// The partials [chunk][lobe] added in chunk order, in double; false at the first non-finite sum.
static bool add_partials(const float *part, uint32_t chunks, uint32_t k, double *m)
{
    memset(m, 0, sizeof *m * 3 * k);
    for (uint32_t c = 0; c < chunks; c++)
        for (uint32_t i = 0; i < k; i++)
            for (int ch = 0; ch < 3; ch++) m[3 * (size_t)i + ch] += part[4 * ((size_t)c * k + i) + ch];
    for (size_t i = 0; i < 3 * (size_t)k; i++)
        if (!isfinite(m[i])) return false;
    return true;
}

bn_result basis_light_project(gpu_context *ctx, basis_light_pass *p, const basis *b, const gpu_image *latlong, double scale,
                              const char *what, double *coeffs, basis_light_out *out)
{
    return basis_light_project_rotated(ctx, p, b, latlong, NULL, scale, what, coeffs, out);
}

bn_result basis_light_project_rotated(gpu_context *ctx, basis_light_pass *p, const basis *b, const gpu_image *latlong,
                                      const double rotation[3][3], double scale, const char *what, double *coeffs, basis_light_out *out)
{
    if (!basis_has_moments(b)) {
        log_error("%s: the %s basis has no GPU lobe projection (SG and PC do)", what, basis_kind_name(b->desc.kind));
        return BN_EINPUT;
    }
    const uint32_t k = b->coeff_count, chunks = chunk_count(b);
    gpu_image cube = {0};
    gpu_buffer texels = {0}, lobes = {0}, partials = {0};
    float *part = bn_try_alloc((size_t)chunks * k, 16, what);
    double *m = bn_try_alloc(3 * (size_t)k, sizeof *m, what);
    bn_result r = part && m ? BN_OK : BN_EFAIL;
    if (!r) r = cube_convert_image_create(ctx, b->cube_size, "basis.cube", &cube);
    if (!r) r = upload_tables(ctx, b, &texels, &lobes);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "basis.partials", .size = 16ull * chunks * k,
                                                          .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_READBACK}, &partials);
    if (!r) r = run_moments(ctx, p, b, latlong, &cube, rotation, &texels, &lobes, &partials, out ? &out->wall_ms : NULL);
    if (!r) r = gpu_buffer_readback(ctx, &partials, 0, part, 16ull * chunks * k);
    if (!r && !add_partials(part, chunks, k, m)) {
        log_error("%s: the map has non-finite texels (its %s moments are not finite)", what, basis_kind_name(b->desc.kind));
        r = BN_EINPUT;
    }
    if (!r) {
        basis_from_moments(b, m, 3, coeffs);
        for (size_t i = 0; i < 3 * (size_t)k; i++) coeffs[i] *= scale;
        if (out && out->moments) memcpy(out->moments, m, sizeof *m * 3 * k);
    }
    if (!r && out && out->cube) r = cube_convert_readback(ctx, &cube, out->cube);
    gpu_buffer_destroy(ctx, &partials);
    gpu_buffer_destroy(ctx, &lobes);
    gpu_buffer_destroy(ctx, &texels);
    gpu_image_destroy(ctx, &cube);
    free(part), free(m);
    return r;
}
