#include "passes/ibl.h"

#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/util.h"
#include "image/ibl.h"
#include "shaders_gen.h"
#include "shared.h"

static bn_result prefilter(gpu_context *ctx, const gpu_environment *env, const gpu_ibl_desc *d, gpu_ibl *ibl)
{
    const shader_blob *cs = &shader_blobs[SHADER_ibl_prefilter_comp];
    const gpu_binding b[] = {{IBL_BIND_SOURCE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}, {IBL_BIND_OUT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}};
    gpu_pipeline p;
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "ibl.prefilter", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = b, .binding_count = 2,
                                                                       .push_size = sizeof(ibl_prefilter_params)}, &p);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "ibl.prefilter");
    gpu_image_to_storage(ctx, cmd, &ibl->specular);
    gpu_descriptor ds[] = {{.binding = IBL_BIND_SOURCE, .image = &env->latlong, .sampler = env->sampler},
                           {.binding = IBL_BIND_OUT, .image = &ibl->specular}};
    gpu_bind(ctx, cmd, &p, ds, 2);
    for (uint32_t k = 0; k < ibl->layers; k++) {
        ibl_prefilter_params pp = {.width = d->width, .height = d->height, .samples = d->samples, .layer = k,
                                   .roughness = d->roughness ? d->roughness[k] : (float)(k + 1) / (float)ibl->layers};
        gpu_push_constants(cmd, &p, &pp, sizeof pp);
        vkCmdDispatch(cmd, gpu_groups(d->width, IBL_LOCAL), gpu_groups(d->height, IBL_LOCAL), 1);
    }
    gpu_image_to_sampled(ctx, cmd, &ibl->specular);
    r = gpu_cmd_submit_wait(ctx, cmd, &ibl->prefilter_ms);
    gpu_pipeline_destroy(ctx, &p);
    return r;
}

bn_result gpu_ibl_create(gpu_context *ctx, const gpu_environment *env, const gpu_ibl_desc *desc, gpu_ibl *ibl)
{
    memset(ibl, 0, sizeof *ibl);
    gpu_ibl_desc d = *desc;
    if (!d.width) d.width = 128;
    if (!d.height) d.height = d.width / 2;
    if (!d.samples) d.samples = 256;
    if (!d.layers) d.layers = IBL_LAYERS;
    if (!d.dfg_size) d.dfg_size = IBL_DFG_SIZE;
    if (!d.dfg_samples) d.dfg_samples = 1024;
    ibl->layers = d.layers;
    char name[96];
    snprintf(name, sizeof name, "%s.specular", d.name ? d.name : "ibl");
    bn_result r = gpu_image_create(ctx, &(gpu_image_desc){.name = name, .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = d.width,
                                                          .height = d.height, .layers = d.layers, .array = true,
                                                          .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT}, &ibl->specular);
    if (!r) r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "ibl.sampler", .filter = VK_FILTER_LINEAR, .address = VK_SAMPLER_ADDRESS_MODE_REPEAT,
                                                            .address_v = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &ibl->sampler);
    if (!r) r = prefilter(ctx, env, &d, ibl);
    if (!r) {
        float *t = bn_xmalloc(sizeof(float) * 4 * d.dfg_size * d.dfg_size);
        double t0 = time_now_s();
        ibl_dfg_table(d.dfg_size, d.dfg_samples, t);
        ibl->dfg_ms = 1e3 * (time_now_s() - t0);
        snprintf(name, sizeof name, "%s.dfg", d.name ? d.name : "ibl");
        r = gpu_image_create(ctx, &(gpu_image_desc){.name = name, .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = d.dfg_size,
                                                    .height = d.dfg_size, .usage = VK_IMAGE_USAGE_SAMPLED_BIT, .data = t}, &ibl->dfg);
        free(t);
    }
    if (r) gpu_ibl_destroy(ctx, ibl);
    return r;
}

void gpu_ibl_destroy(gpu_context *ctx, gpu_ibl *ibl)
{
    gpu_image_destroy(ctx, &ibl->specular);
    gpu_image_destroy(ctx, &ibl->dfg);
    gpu_sampler_destroy(ctx, ibl->sampler);
    memset(ibl, 0, sizeof *ibl);
}
