#include <stdlib.h>
#include <string.h>

#include "gpu/gpu.h"

static bn_result make_module(gpu_context *ctx, gpu_shader sh, VkShaderModule *out)
{
    BN_CHECKF(sh.code && sh.size && sh.size % 4 == 0, "shader %s has no SPIR-V", sh.name ? sh.name : "?");
    VkShaderModuleCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO, .codeSize = sh.size, .pCode = sh.code};
    VkResult r = vkCreateShaderModule(ctx->device, &ci, NULL, out);
    if (r != VK_SUCCESS) {
        log_error("shader %s: cannot create module: %s", sh.name, gpu_result_string(r));
        return BN_EFAIL;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_SHADER_MODULE, (uint64_t)*out, sh.name);
    return BN_OK;
}

static void make_layout(gpu_context *ctx, const char *name, const gpu_binding *bindings, uint32_t count,
                        uint32_t push_size, VkShaderStageFlags stages, gpu_pipeline *p)
{
    BN_CHECK(count <= GPU_MAX_BINDINGS);
    VkDescriptorSetLayoutBinding b[GPU_MAX_BINDINGS];
    for (uint32_t i = 0; i < count; i++) {
        b[i] = (VkDescriptorSetLayoutBinding){.binding = bindings[i].binding,
                                              .descriptorType = bindings[i].type,
                                              .descriptorCount = 1,
                                              .stageFlags = stages};
        p->bindings[i] = bindings[i];
    }
    p->binding_count = count;
    VkDescriptorSetLayoutCreateInfo dl = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO,
                                          .flags = VK_DESCRIPTOR_SET_LAYOUT_CREATE_PUSH_DESCRIPTOR_BIT_KHR,
                                          .bindingCount = count,
                                          .pBindings = b};
    VK_CHECK(vkCreateDescriptorSetLayout(ctx->device, &dl, NULL, &p->set_layout));
    gpu_set_name(ctx, VK_OBJECT_TYPE_DESCRIPTOR_SET_LAYOUT, (uint64_t)p->set_layout, name);
    BN_CHECK(push_size <= ctx->props.limits.maxPushConstantsSize);
    VkPushConstantRange pr = {.stageFlags = stages, .offset = 0, .size = push_size};
    VkPipelineLayoutCreateInfo pl = {.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
                                     .setLayoutCount = 1,
                                     .pSetLayouts = &p->set_layout,
                                     .pushConstantRangeCount = push_size ? 1 : 0,
                                     .pPushConstantRanges = &pr};
    VK_CHECK(vkCreatePipelineLayout(ctx->device, &pl, NULL, &p->layout));
    gpu_set_name(ctx, VK_OBJECT_TYPE_PIPELINE_LAYOUT, (uint64_t)p->layout, name);
    p->push_size = push_size;
    p->stages = stages;
}

typedef struct spec_info {
    VkSpecializationMapEntry entries[GPU_MAX_SPEC];
    VkSpecializationInfo info;
} spec_info;

static const VkSpecializationInfo *make_spec(spec_info *s, const uint32_t *values, uint32_t count)
{
    if (!count) return NULL;
    BN_CHECK(count <= GPU_MAX_SPEC);
    for (uint32_t i = 0; i < count; i++) s->entries[i] = (VkSpecializationMapEntry){i, 4 * i, 4};
    s->info = (VkSpecializationInfo){count, s->entries, 4 * count, values};
    return &s->info;
}

// The memo of compiled compute pipelines. Creating a pipeline compiles its shader, and lavapipe's VkPipelineCache
// keeps nothing (its data is the 32-byte header), so every renderer made again (a test's or the bench's next
// configuration, the viewer's remade passes) compiled the same shaders again: about 2.4 s per RSM renderer in the
// ASan build under the validation layer (test_rsm's convergence part, 13 renderers: 31.7 s before, 0.9 s with the
// memo). A creation whose shader, specialisation, bindings, push size and name equal an
// earlier one's gets that pipeline; the context owns it until gpu_context_finish. Graphics pipelines are not
// memoised (they carry render state, and none of them is made more than once per renderer).
typedef struct gpu_pipeline_memo {
    uint64_t code_hash;
    size_t code_size;
    char *name;
    uint32_t spec[GPU_MAX_SPEC], spec_count, push_size;
    gpu_pipeline p;  // bindings and push size inside
} gpu_pipeline_memo;

static uint64_t fnv1a(const void *data, size_t n)
{
    const unsigned char *b = data;
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

static gpu_pipeline_memo *memo_find(gpu_context *ctx, const gpu_compute_desc *d, uint64_t hash)
{
    for (uint32_t i = 0; i < ctx->memo_count; i++) {
        gpu_pipeline_memo *m = &ctx->memo[i];
        if (m->code_hash != hash || m->code_size != d->shader.size || m->spec_count != d->spec_count || m->push_size != d->push_size ||
            m->p.binding_count != d->binding_count || strcmp(m->name, d->name) != 0)
            continue;
        if (d->spec_count && memcmp(m->spec, d->spec, 4 * d->spec_count) != 0) continue;
        bool same = true;
        for (uint32_t k = 0; k < d->binding_count && same; k++)
            same = m->p.bindings[k].binding == d->bindings[k].binding && m->p.bindings[k].type == d->bindings[k].type;
        if (same) return m;
    }
    return NULL;
}

static void memo_add(gpu_context *ctx, const gpu_compute_desc *d, uint64_t hash, const gpu_pipeline *p)
{
    if (ctx->memo_count == ctx->memo_cap) {
        uint32_t cap = ctx->memo_cap ? 2 * ctx->memo_cap : 32;
        gpu_pipeline_memo *m = realloc(ctx->memo, cap * sizeof *m);
        if (!m) return; // not memoised: the caller keeps its own pipeline
        ctx->memo = m, ctx->memo_cap = cap;
    }
    char *name = strdup(d->name);
    if (!name) return;
    gpu_pipeline_memo *m = &ctx->memo[ctx->memo_count++];
    *m = (gpu_pipeline_memo){.code_hash = hash, .code_size = d->shader.size, .name = name, .spec_count = d->spec_count,
                             .push_size = d->push_size, .p = *p};
    if (d->spec_count) memcpy(m->spec, d->spec, 4 * d->spec_count);
    m->p.memo = true;
}

void gpu_pipeline_memo_finish(gpu_context *ctx)
{
    for (uint32_t i = 0; i < ctx->memo_count; i++) {
        ctx->memo[i].p.memo = false;
        gpu_pipeline_destroy(ctx, &ctx->memo[i].p);
        free(ctx->memo[i].name);
    }
    free(ctx->memo);
    ctx->memo = NULL, ctx->memo_count = ctx->memo_cap = 0;
}

bn_result gpu_compute_pipeline_create(gpu_context *ctx, const gpu_compute_desc *desc, gpu_pipeline *out)
{
    BN_CHECKF(desc->name, "every GPU object needs a name");
    BN_CHECK(desc->spec_count <= GPU_MAX_SPEC);
    memset(out, 0, sizeof *out);
    BN_CHECKF(desc->shader.code && desc->shader.size, "shader %s has no SPIR-V", desc->shader.name ? desc->shader.name : "?");
    uint64_t hash = fnv1a(desc->shader.code, desc->shader.size);
    const gpu_pipeline_memo *hit = memo_find(ctx, desc, hash);
    if (hit) {
        *out = hit->p;
        return BN_OK;
    }
    VkShaderModule mod;
    bn_result r = make_module(ctx, desc->shader, &mod);
    if (r) return r;
    make_layout(ctx, desc->name, desc->bindings, desc->binding_count, desc->push_size, VK_SHADER_STAGE_COMPUTE_BIT, out);
    spec_info si;
    VkComputePipelineCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO,
                                      .stage = {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                                                .stage = VK_SHADER_STAGE_COMPUTE_BIT,
                                                .module = mod,
                                                .pName = "main",
                                                .pSpecializationInfo = make_spec(&si, desc->spec, desc->spec_count)},
                                      .layout = out->layout};
    VkResult vr = vkCreateComputePipelines(ctx->device, ctx->pipeline_cache, 1, &ci, NULL, &out->pipeline);
    vkDestroyShaderModule(ctx->device, mod, NULL);
    if (vr != VK_SUCCESS) {
        log_error("%s: cannot create the compute pipeline: %s", desc->name, gpu_result_string(vr));
        gpu_pipeline_destroy(ctx, out);
        return BN_EFAIL;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_PIPELINE, (uint64_t)out->pipeline, desc->name);
    out->bind_point = VK_PIPELINE_BIND_POINT_COMPUTE;
    memo_add(ctx, desc, hash, out);
    if (ctx->memo_count && ctx->memo[ctx->memo_count - 1].p.pipeline == out->pipeline) out->memo = true;
    return BN_OK;
}

bn_result gpu_graphics_pipeline_create(gpu_context *ctx, const gpu_graphics_desc *desc, gpu_pipeline *out)
{
    BN_CHECKF(desc->name, "every GPU object needs a name");
    BN_CHECK(desc->color_count <= GPU_MAX_COLOR);
    memset(out, 0, sizeof *out);
    VkShaderModule vs, fs = VK_NULL_HANDLE;
    bn_result r = make_module(ctx, desc->vert, &vs);
    if (r) return r;
    if (desc->frag.code && (r = make_module(ctx, desc->frag, &fs))) {
        vkDestroyShaderModule(ctx->device, vs, NULL);
        return r;
    }
    VkShaderStageFlags stages = VK_SHADER_STAGE_VERTEX_BIT | (fs ? VK_SHADER_STAGE_FRAGMENT_BIT : 0);
    make_layout(ctx, desc->name, desc->bindings, desc->binding_count, desc->push_size, stages, out);

    spec_info si;
    const VkSpecializationInfo *spec = make_spec(&si, desc->spec, desc->spec_count);
    VkPipelineShaderStageCreateInfo st[2] = {
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, .stage = VK_SHADER_STAGE_VERTEX_BIT, .module = vs, .pName = "main", .pSpecializationInfo = spec},
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, .stage = VK_SHADER_STAGE_FRAGMENT_BIT, .module = fs, .pName = "main", .pSpecializationInfo = spec},
    };
    VkVertexInputBindingDescription vb[8];
    VkVertexInputAttributeDescription va[8];
    BN_CHECK(desc->attr_count <= 8);
    for (uint32_t i = 0; i < desc->attr_count; i++) {
        vb[i] = (VkVertexInputBindingDescription){i, desc->attrs[i].stride, VK_VERTEX_INPUT_RATE_VERTEX};
        va[i] = (VkVertexInputAttributeDescription){desc->attrs[i].location, i, desc->attrs[i].format, 0};
    }
    VkPipelineVertexInputStateCreateInfo vi = {.sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO,
                                               .vertexBindingDescriptionCount = desc->attr_count,
                                               .pVertexBindingDescriptions = vb,
                                               .vertexAttributeDescriptionCount = desc->attr_count,
                                               .pVertexAttributeDescriptions = va};
    VkPipelineInputAssemblyStateCreateInfo ia = {.sType = VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO,
                                                 .topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST};
    VkPipelineViewportStateCreateInfo vp = {.sType = VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO,
                                            .viewportCount = 1,
                                            .scissorCount = 1};
    VkPipelineRasterizationStateCreateInfo rs = {.sType = VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO,
                                                 .depthClampEnable = desc->depth_clamp && ctx->features.depthClamp,
                                                 .polygonMode = VK_POLYGON_MODE_FILL,
                                                 .cullMode = desc->cull,
                                                 .frontFace = desc->clockwise_front ? VK_FRONT_FACE_CLOCKWISE : VK_FRONT_FACE_COUNTER_CLOCKWISE,
                                                 .depthBiasEnable = desc->depth_bias,
                                                 .lineWidth = 1.0f};
    VkPipelineMultisampleStateCreateInfo ms = {.sType = VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO,
                                               .rasterizationSamples = VK_SAMPLE_COUNT_1_BIT};
    VkPipelineDepthStencilStateCreateInfo ds = {.sType = VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO,
                                                .depthTestEnable = desc->depth_test,
                                                .depthWriteEnable = desc->depth_write,
                                                .depthCompareOp = VK_COMPARE_OP_LESS_OR_EQUAL};
    VkPipelineColorBlendAttachmentState cb[GPU_MAX_COLOR];
    for (uint32_t i = 0; i < desc->color_count; i++)
        cb[i] = (VkPipelineColorBlendAttachmentState){
            .blendEnable = desc->additive_blend,
            .srcColorBlendFactor = VK_BLEND_FACTOR_ONE,
            .dstColorBlendFactor = VK_BLEND_FACTOR_ONE,
            .colorBlendOp = VK_BLEND_OP_ADD,
            .srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE,
            .dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE,
            .alphaBlendOp = VK_BLEND_OP_ADD,
            .colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT};
    VkPipelineColorBlendStateCreateInfo cbs = {.sType = VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO,
                                               .attachmentCount = desc->color_count,
                                               .pAttachments = cb};
    VkDynamicState dyn[3] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR, VK_DYNAMIC_STATE_DEPTH_BIAS};
    VkPipelineDynamicStateCreateInfo dy = {.sType = VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO,
                                           .dynamicStateCount = desc->depth_bias ? 3 : 2,
                                           .pDynamicStates = dyn};
    VkPipelineRenderingCreateInfo rinfo = {.sType = VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO,
                                           .colorAttachmentCount = desc->color_count,
                                           .pColorAttachmentFormats = desc->color_formats,
                                           .depthAttachmentFormat = desc->depth_format};
    VkGraphicsPipelineCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO,
                                       .pNext = &rinfo,
                                       .stageCount = fs ? 2 : 1,
                                       .pStages = st,
                                       .pVertexInputState = &vi,
                                       .pInputAssemblyState = &ia,
                                       .pViewportState = &vp,
                                       .pRasterizationState = &rs,
                                       .pMultisampleState = &ms,
                                       .pDepthStencilState = &ds,
                                       .pColorBlendState = &cbs,
                                       .pDynamicState = &dy,
                                       .layout = out->layout};
    VkResult vr = vkCreateGraphicsPipelines(ctx->device, ctx->pipeline_cache, 1, &ci, NULL, &out->pipeline);
    vkDestroyShaderModule(ctx->device, vs, NULL);
    if (fs) vkDestroyShaderModule(ctx->device, fs, NULL);
    if (vr != VK_SUCCESS) {
        log_error("%s: cannot create the graphics pipeline: %s", desc->name, gpu_result_string(vr));
        gpu_pipeline_destroy(ctx, out);
        return BN_EFAIL;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_PIPELINE, (uint64_t)out->pipeline, desc->name);
    out->bind_point = VK_PIPELINE_BIND_POINT_GRAPHICS;
    return BN_OK;
}

void gpu_pipeline_destroy(gpu_context *ctx, gpu_pipeline *p)
{
    if (p->memo) {
        memset(p, 0, sizeof *p);
        return;
    }
    if (p->pipeline) vkDestroyPipeline(ctx->device, p->pipeline, NULL);
    if (p->layout) vkDestroyPipelineLayout(ctx->device, p->layout, NULL);
    if (p->set_layout) vkDestroyDescriptorSetLayout(ctx->device, p->set_layout, NULL);
    memset(p, 0, sizeof *p);
}

static bool is_image_type(VkDescriptorType t)
{
    return t == VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER || t == VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE ||
           t == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
}

void gpu_bind(const gpu_context *ctx, VkCommandBuffer cmd, const gpu_pipeline *p, const gpu_descriptor *d, uint32_t count)
{
    vkCmdBindPipeline(cmd, p->bind_point, p->pipeline);
    if (!count) return;
    BN_CHECK(count <= GPU_MAX_BINDINGS);
    VkWriteDescriptorSet w[GPU_MAX_BINDINGS];
    VkDescriptorBufferInfo bi[GPU_MAX_BINDINGS];
    VkDescriptorImageInfo ii[GPU_MAX_BINDINGS];
    for (uint32_t i = 0; i < count; i++) {
        int slot = -1;
        for (uint32_t j = 0; j < p->binding_count; j++)
            if (p->bindings[j].binding == d[i].binding) slot = (int)j;
        BN_CHECKF(slot >= 0, "binding %u is not in the pipeline's layout", d[i].binding);
        VkDescriptorType type = p->bindings[slot].type;
        w[i] = (VkWriteDescriptorSet){.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET,
                                      .dstBinding = d[i].binding,
                                      .descriptorCount = 1,
                                      .descriptorType = type};
        if (is_image_type(type)) {
            BN_CHECKF(d[i].image, "binding %u needs an image", d[i].binding);
            VkImageLayout layout = d[i].image->layout;
            ii[i] = (VkDescriptorImageInfo){.sampler = d[i].sampler,
                                            .imageView = d[i].view ? d[i].view : d[i].image->view,
                                            .imageLayout = layout};
            w[i].pImageInfo = &ii[i];
        } else {
            BN_CHECKF(d[i].buffer && d[i].buffer->buffer, "binding %u needs a buffer", d[i].binding);
            bi[i] = (VkDescriptorBufferInfo){.buffer = d[i].buffer->buffer,
                                             .offset = d[i].offset,
                                             .range = d[i].range ? d[i].range : VK_WHOLE_SIZE};
            w[i].pBufferInfo = &bi[i];
        }
    }
    ctx->cmd_push_descriptor_set(cmd, p->bind_point, p->layout, 0, count, w);
}

void gpu_push_constants(VkCommandBuffer cmd, const gpu_pipeline *p, const void *data, uint32_t size)
{
    BN_CHECK(size <= p->push_size);
    vkCmdPushConstants(cmd, p->layout, p->stages, 0, size, data);
}

void gpu_render_begin(const gpu_context *ctx, VkCommandBuffer cmd, const gpu_render_desc *desc)
{
    VkRenderingAttachmentInfo ca[GPU_MAX_COLOR];
    (void)ctx;
    uint32_t w = desc->width, h = desc->height;
    gpu_barriers b = {0}; // every attachment's transition in one barrier
    for (uint32_t i = 0; i < desc->color_count; i++) {
        gpu_image *img = desc->color[i];
        gpu_barriers_image(&b, img, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                           VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT);
        ca[i] = (VkRenderingAttachmentInfo){.sType = VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO,
                                            .imageView = gpu_image_layer_view(img, desc->layer),
                                            .imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                                            .loadOp = desc->clear ? VK_ATTACHMENT_LOAD_OP_CLEAR : VK_ATTACHMENT_LOAD_OP_LOAD,
                                            .storeOp = VK_ATTACHMENT_STORE_OP_STORE};
        memcpy(ca[i].clearValue.color.float32, desc->clear_color, sizeof desc->clear_color);
        if (!w) w = img->width, h = img->height;
    }
    VkRenderingAttachmentInfo da = {0};
    if (desc->depth) {
        gpu_barriers_image(&b, desc->depth, VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL,
                           VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
                           VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT);
        da = (VkRenderingAttachmentInfo){.sType = VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO,
                                         .imageView = gpu_image_layer_view(desc->depth, desc->layer),
                                         .imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL,
                                         .loadOp = desc->clear ? VK_ATTACHMENT_LOAD_OP_CLEAR : VK_ATTACHMENT_LOAD_OP_LOAD,
                                         .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
                                         .clearValue.depthStencil = {1.0f, 0}};
        if (!w) w = desc->depth->width, h = desc->depth->height;
    }
    gpu_barriers_record(cmd, &b);
    VkRenderingInfo ri = {.sType = VK_STRUCTURE_TYPE_RENDERING_INFO,
                          .renderArea = {{0, 0}, {w, h}},
                          .layerCount = 1,
                          .colorAttachmentCount = desc->color_count,
                          .pColorAttachments = ca,
                          .pDepthAttachment = desc->depth ? &da : NULL};
    vkCmdBeginRendering(cmd, &ri);
    vkCmdSetViewport(cmd, 0, 1, &(VkViewport){0, 0, (float)w, (float)h, 0, 1});
    vkCmdSetScissor(cmd, 0, 1, &(VkRect2D){{0, 0}, {w, h}});
}

void gpu_render_end(VkCommandBuffer cmd) { vkCmdEndRendering(cmd); }
