#include <stdlib.h>
#include <string.h>

#include "gpu/gpu.h"

static int find_memory_type(const gpu_context *ctx, uint32_t type_bits, VkMemoryPropertyFlags want,
                            VkMemoryPropertyFlags prefer)
{
    int best = -1;
    for (uint32_t i = 0; i < ctx->memory.memoryTypeCount; i++) {
        VkMemoryPropertyFlags f = ctx->memory.memoryTypes[i].propertyFlags;
        if (!(type_bits & (1u << i)) || (f & want) != want) continue;
        if ((f & prefer) == prefer) return (int)i;
        if (best < 0) best = (int)i;
    }
    return best;
}

static double mib(VkDeviceSize b) { return b / 1048576.0; }

static bool out_of_memory(VkResult r)
{
    return r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY;
}

// A creation call that can fail for want of memory (create, allocate, bind, map, view): logged once, naming the
// object and its size. Anything else it returns is a bug and aborts.
static bn_result vk_result(VkResult r, const char *call, const char *name, VkDeviceSize size)
{
    if (r == VK_SUCCESS) return BN_OK;
    if (!out_of_memory(r) && r != VK_ERROR_MEMORY_MAP_FAILED) bn_abort(call, __FILE__, __LINE__, "%s: %s", name, gpu_result_string(r));
    char amount[48] = "";
    if (size) snprintf(amount, sizeof amount, " %.1f MiB", mib(size));
    log_error("%s: out of %s memory allocating%s (%s: %s)", name, r == VK_ERROR_OUT_OF_HOST_MEMORY ? "host" : "device", amount,
              call, gpu_result_string(r));
    return BN_EFAIL;
}

static bn_result allocate(gpu_context *ctx, VkMemoryRequirements req, gpu_memory kind, const char *name,
                          VkDeviceMemory *out, VkMemoryPropertyFlags *flags)
{
    VkMemoryPropertyFlags want = 0, prefer = 0;
    switch (kind) {
    case GPU_MEMORY_DEVICE: prefer = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT; break;
    case GPU_MEMORY_UPLOAD:
        want = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        prefer = want;
        break;
    case GPU_MEMORY_READBACK:
        want = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
        prefer = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_CACHED_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        break;
    }
    int type = find_memory_type(ctx, req.memoryTypeBits, want, prefer);
    if (type < 0) {
        log_error("%s: no suitable memory type", name);
        return BN_EFAIL;
    }
    // Refused before asking: more than one allocation may hold, or more than the whole heap. (Drivers may
    // overcommit past either and fail later, at bind or at first use: lavapipe's heap is system memory.)
    VkDeviceSize heap = ctx->memory.memoryHeaps[ctx->memory.memoryTypes[type].heapIndex].size;
    VkDeviceSize limit = ctx->max_allocation && ctx->max_allocation < heap ? ctx->max_allocation : heap;
    if (req.size > limit) {
        log_error("%s: out of device memory allocating %.1f MiB (the device allows %.1f MiB in one allocation)", name,
                  mib(req.size), mib(limit));
        return BN_EFAIL;
    }
    VkMemoryAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
                               .allocationSize = req.size,
                               .memoryTypeIndex = (uint32_t)type};
    bn_result r = vk_result(vkAllocateMemory(ctx->device, &ai, NULL, out), "vkAllocateMemory", name, req.size);
    if (r) {
        *out = VK_NULL_HANDLE;
        return r;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_DEVICE_MEMORY, (uint64_t)*out, name);
    *flags = ctx->memory.memoryTypes[type].propertyFlags;
    return BN_OK;
}

bn_result gpu_buffer_create(gpu_context *ctx, const gpu_buffer_desc *desc, gpu_buffer *out)
{
    BN_CHECKF(desc->name, "every GPU object needs a name");
    memset(out, 0, sizeof *out);
    if (desc->size == 0) {
        log_error("%s: empty buffer", desc->name);
        return BN_EFAIL;
    }
    VkBufferCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO,
                             .size = desc->size,
                             .usage = desc->usage | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                             .sharingMode = VK_SHARING_MODE_EXCLUSIVE};
    bn_result r = vk_result(vkCreateBuffer(ctx->device, &ci, NULL, &out->buffer), "vkCreateBuffer", desc->name, desc->size);
    if (r) {
        out->buffer = VK_NULL_HANDLE;
        return r;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_BUFFER, (uint64_t)out->buffer, desc->name);
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx->device, out->buffer, &req);
    VkMemoryPropertyFlags flags = 0;
    out->size = desc->size;
    if (!(r = allocate(ctx, req, desc->memory, desc->name, &out->memory, &flags)))
        r = vk_result(vkBindBufferMemory(ctx->device, out->buffer, out->memory, 0), "vkBindBufferMemory", desc->name, req.size);
    if (!r && (flags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)) {
        r = vk_result(vkMapMemory(ctx->device, out->memory, 0, VK_WHOLE_SIZE, 0, &out->mapped), "vkMapMemory", desc->name, req.size);
        out->coherent = (flags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT) != 0;
        if (r) out->mapped = NULL;
    }
    if (!r && desc->data) r = gpu_buffer_upload(ctx, out, 0, desc->data, desc->size);
    if (r) gpu_buffer_destroy(ctx, out);
    return r;
}

void gpu_buffer_destroy(gpu_context *ctx, gpu_buffer *buf)
{
    if (buf->buffer) vkDestroyBuffer(ctx->device, buf->buffer, NULL);
    if (buf->memory) vkFreeMemory(ctx->device, buf->memory, NULL);
    memset(buf, 0, sizeof *buf);
}

static void flush_or_invalidate(gpu_context *ctx, const gpu_buffer *b, bool flush)
{
    if (b->coherent) return;
    VkMappedMemoryRange range = {.sType = VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, .memory = b->memory, .size = VK_WHOLE_SIZE};
    if (flush) VK_CHECK(vkFlushMappedMemoryRanges(ctx->device, 1, &range));
    else VK_CHECK(vkInvalidateMappedMemoryRanges(ctx->device, 1, &range));
}

bn_result gpu_buffer_upload(gpu_context *ctx, gpu_buffer *dst, VkDeviceSize offset, const void *data, VkDeviceSize size)
{
    BN_CHECK(offset + size <= dst->size);
    if (!size) return BN_OK;
    if (dst->mapped) {
        memcpy((uint8_t *)dst->mapped + offset, data, size);
        flush_or_invalidate(ctx, dst, true);
        return BN_OK;
    }
    gpu_buffer staging;
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "staging.upload", .size = size, .memory = GPU_MEMORY_UPLOAD}, &staging);
    if (r) return r;
    memcpy(staging.mapped, data, size);
    flush_or_invalidate(ctx, &staging, true);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "upload");
    vkCmdCopyBuffer(cmd, staging.buffer, dst->buffer, 1, &(VkBufferCopy){.srcOffset = 0, .dstOffset = offset, .size = size});
    r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    gpu_buffer_destroy(ctx, &staging);
    return r;
}

bn_result gpu_storage_buffer_create(gpu_context *ctx, const char *name, const void *data, VkDeviceSize size, gpu_buffer *out)
{
    if (size > ctx->props.limits.maxStorageBufferRange) {
        log_error("%s: %.1f MiB exceeds the device's storage-buffer range (%.1f MiB)", name, size / 1048576.0,
                  ctx->props.limits.maxStorageBufferRange / 1048576.0);
        return BN_EINPUT;
    }
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = data}, out);
}

bn_result gpu_buffer_readback(gpu_context *ctx, const gpu_buffer *src, VkDeviceSize offset, void *data, VkDeviceSize size)
{
    BN_CHECK(offset + size <= src->size);
    if (!size) return BN_OK;
    if (src->mapped) {
        flush_or_invalidate(ctx, src, false);
        memcpy(data, (const uint8_t *)src->mapped + offset, size);
        return BN_OK;
    }
    gpu_buffer staging;
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "staging.readback", .size = size, .memory = GPU_MEMORY_READBACK}, &staging);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "readback");
    vkCmdCopyBuffer(cmd, src->buffer, staging.buffer, 1, &(VkBufferCopy){.srcOffset = offset, .dstOffset = 0, .size = size});
    r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    if (!r) {
        flush_or_invalidate(ctx, &staging, false);
        memcpy(data, staging.mapped, size);
    }
    gpu_buffer_destroy(ctx, &staging);
    return r;
}

static uint32_t texel_bytes(VkFormat f)
{
    switch (f) {
    case VK_FORMAT_R8_UNORM: return 1;
    case VK_FORMAT_R8G8B8A8_UNORM:
    case VK_FORMAT_R8G8B8A8_SRGB:
    case VK_FORMAT_B8G8R8A8_UNORM:
    case VK_FORMAT_B8G8R8A8_SRGB:
    case VK_FORMAT_A2B10G10R10_UNORM_PACK32:
    case VK_FORMAT_B10G11R11_UFLOAT_PACK32:
    case VK_FORMAT_R16G16_SFLOAT:
    case VK_FORMAT_R32_SFLOAT:
    case VK_FORMAT_R32_UINT:
    case VK_FORMAT_D32_SFLOAT: return 4;
    case VK_FORMAT_R16G16B16A16_SFLOAT:
    case VK_FORMAT_R32G32_SFLOAT: return 8;
    case VK_FORMAT_R32G32B32A32_SFLOAT:
    case VK_FORMAT_R32G32B32A32_UINT: return 16;
    default: return 0;
    }
}

uint32_t gpu_format_size(VkFormat f)
{
    uint32_t n = texel_bytes(f);
    if (!n) bn_abort("format", __FILE__, __LINE__, "gpu_format_size: unhandled VkFormat %d", (int)f);
    return n;
}

// Before vkCreateImage: what the device supports for this format and usage (vkGetPhysicalDeviceImageFormatProperties:
// extent, layers, maxResourceSize) and, for formats of known texel size, the memory it would take against one
// allocation and its heap. Too big is an error line, not a driver call that fails at bind (or a validation message).
static bn_result check_image_fits(gpu_context *ctx, const gpu_image_desc *desc, const VkImageCreateInfo *ci)
{
    VkImageFormatProperties fp;
    VkResult fr = vkGetPhysicalDeviceImageFormatProperties(ctx->physical, ci->format, ci->imageType, ci->tiling, ci->usage, ci->flags, &fp);
    if (fr == VK_ERROR_FORMAT_NOT_SUPPORTED) {
        log_error("%s: the device %s does not support VkFormat %d for this use", desc->name, ctx->props.deviceName, (int)ci->format);
        return BN_EFAIL;
    }
    if (fr != VK_SUCCESS) return vk_result(fr, "vkGetPhysicalDeviceImageFormatProperties", desc->name, 0);
    if (ci->extent.width > fp.maxExtent.width || ci->extent.height > fp.maxExtent.height || ci->arrayLayers > fp.maxArrayLayers) {
        log_error("%s: image size %ux%u x %u layers exceeds the device's limits for its format (%ux%u x %u layers)", desc->name,
                  ci->extent.width, ci->extent.height, ci->arrayLayers, fp.maxExtent.width, fp.maxExtent.height, fp.maxArrayLayers);
        return BN_EINPUT;
    }
    VkDeviceSize bytes = (VkDeviceSize)ci->extent.width * ci->extent.height * ci->arrayLayers * texel_bytes(ci->format);
    VkDeviceSize heap = 0;
    for (uint32_t i = 0; i < ctx->memory.memoryHeapCount; i++)
        if ((ctx->memory.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) && ctx->memory.memoryHeaps[i].size > heap)
            heap = ctx->memory.memoryHeaps[i].size;
    VkDeviceSize limit = fp.maxResourceSize;
    if (ctx->max_allocation && ctx->max_allocation < limit) limit = ctx->max_allocation;
    if (heap && heap < limit) limit = heap;
    if (bytes > limit) {
        log_error("%s: out of device memory allocating %.1f MiB for a %ux%u image (the device allows %.1f MiB for one)", desc->name,
                  mib(bytes), ci->extent.width, ci->extent.height, mib(limit));
        return BN_EFAIL;
    }
    return BN_OK;
}

static bool is_depth(VkFormat f)
{
    return f == VK_FORMAT_D32_SFLOAT || f == VK_FORMAT_D16_UNORM || f == VK_FORMAT_D24_UNORM_S8_UINT ||
           f == VK_FORMAT_D32_SFLOAT_S8_UINT;
}

static bn_result upload_layers(gpu_context *ctx, gpu_image *img, uint32_t layer, uint32_t count, const void *data, size_t size);

bn_result gpu_image_create(gpu_context *ctx, const gpu_image_desc *desc, gpu_image *out)
{
    BN_CHECKF(desc->name, "every GPU object needs a name");
    memset(out, 0, sizeof *out);
    uint32_t layers = desc->layers ? desc->layers : 1;
    if (desc->cube) BN_CHECK(layers == 6 && desc->width == desc->height);
    uint32_t maxdim = ctx->props.limits.maxImageDimension2D;
    if (!desc->width || !desc->height || desc->width > maxdim || desc->height > maxdim ||
        layers > ctx->props.limits.maxImageArrayLayers) {
        log_error("%s: image size %ux%u x %u layers exceeds the device's limits (%u per side)", desc->name, desc->width,
                  desc->height, layers, maxdim);
        return BN_EINPUT;
    }
    VkImageCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO,
                            .flags = desc->cube ? VK_IMAGE_CREATE_CUBE_COMPATIBLE_BIT : 0,
                            .imageType = VK_IMAGE_TYPE_2D,
                            .format = desc->format,
                            .extent = {desc->width, desc->height, 1},
                            .mipLevels = 1,
                            .arrayLayers = layers,
                            .samples = VK_SAMPLE_COUNT_1_BIT,
                            .tiling = VK_IMAGE_TILING_OPTIMAL,
                            .usage = desc->usage | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                            .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED};
    bn_result r = check_image_fits(ctx, desc, &ci);
    if (r) return r;
    r = vk_result(vkCreateImage(ctx->device, &ci, NULL, &out->image), "vkCreateImage", desc->name, 0);
    if (r) {
        out->image = VK_NULL_HANDLE;
        return r;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_IMAGE, (uint64_t)out->image, desc->name);
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(ctx->device, out->image, &req);
    VkMemoryPropertyFlags flags;
    out->format = desc->format;
    out->width = desc->width;
    out->height = desc->height;
    out->layers = layers;
    out->aspect = is_depth(desc->format) ? VK_IMAGE_ASPECT_DEPTH_BIT : VK_IMAGE_ASPECT_COLOR_BIT;
    out->layout = VK_IMAGE_LAYOUT_UNDEFINED;
    out->stage = VK_PIPELINE_STAGE_2_NONE;
    out->access = VK_ACCESS_2_NONE;
    if ((r = allocate(ctx, req, GPU_MEMORY_DEVICE, desc->name, &out->memory, &flags))) {
        vkDestroyImage(ctx->device, out->image, NULL);
        memset(out, 0, sizeof *out);
        return r;
    }
    r = vk_result(vkBindImageMemory(ctx->device, out->image, out->memory, 0), "vkBindImageMemory", desc->name, req.size);
    VkImageViewCreateInfo vi = {.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
                                .image = out->image,
                                .viewType = desc->cube ? VK_IMAGE_VIEW_TYPE_CUBE
                                            : (layers > 1 || desc->array) ? VK_IMAGE_VIEW_TYPE_2D_ARRAY
                                                         : VK_IMAGE_VIEW_TYPE_2D,
                                .format = desc->format,
                                .subresourceRange = {out->aspect, 0, 1, 0, layers}};
    if (!r && !(r = vk_result(vkCreateImageView(ctx->device, &vi, NULL, &out->view), "vkCreateImageView", desc->name, 0)))
        gpu_set_name(ctx, VK_OBJECT_TYPE_IMAGE_VIEW, (uint64_t)out->view, desc->name);
    if (!r && layers > 1) {
        out->layer_views = bn_xcalloc(layers, sizeof *out->layer_views);
        for (uint32_t l = 0; l < layers && !r; l++) {
            vi.viewType = VK_IMAGE_VIEW_TYPE_2D;
            vi.subresourceRange = (VkImageSubresourceRange){out->aspect, 0, 1, l, 1};
            if ((r = vk_result(vkCreateImageView(ctx->device, &vi, NULL, &out->layer_views[l]), "vkCreateImageView", desc->name, 0))) {
                out->layer_views[l] = VK_NULL_HANDLE;
                break;
            }
            char n[160];
            snprintf(n, sizeof n, "%s[%u]", desc->name, l);
            gpu_set_name(ctx, VK_OBJECT_TYPE_IMAGE_VIEW, (uint64_t)out->layer_views[l], n);
        }
    }
    if (!r && desc->data)
        r = upload_layers(ctx, out, 0, layers, desc->data, (size_t)desc->width * desc->height * layers * gpu_format_size(desc->format));
    if (r) gpu_image_destroy(ctx, out);
    return r;
}

void gpu_image_destroy(gpu_context *ctx, gpu_image *img)
{
    if (img->layer_views)
        for (uint32_t l = 0; l < img->layers; l++)
            if (img->layer_views[l]) vkDestroyImageView(ctx->device, img->layer_views[l], NULL);
    free(img->layer_views);
    if (img->view) vkDestroyImageView(ctx->device, img->view, NULL);
    if (img->image && img->memory) vkDestroyImage(ctx->device, img->image, NULL);
    if (img->memory) vkFreeMemory(ctx->device, img->memory, NULL);
    memset(img, 0, sizeof *img);
}

VkImageView gpu_image_layer_view(const gpu_image *img, uint32_t layer)
{
    BN_CHECK(layer < img->layers);
    return img->layer_views ? img->layer_views[layer] : img->view;
}

static const VkAccessFlags2 WRITE_ACCESS =
    VK_ACCESS_2_SHADER_WRITE_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT |
    VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_HOST_WRITE_BIT |
    VK_ACCESS_2_MEMORY_WRITE_BIT;

void gpu_barriers_image(gpu_barriers *b, gpu_image *img, VkImageLayout layout, VkPipelineStageFlags2 stage, VkAccessFlags2 access)
{
    // Read to read in the same layout, at stages and accesses the last transition already covered: nothing to order.
    if (layout == img->layout && !(img->access & WRITE_ACCESS) && !(access & WRITE_ACCESS) && (stage & ~img->stage) == 0 &&
        (access & ~img->access) == 0)
        return;
    for (uint32_t i = 0; i < b->image_count; i++)
        BN_CHECKF(b->images[i].image != img->image, "one image twice in a barrier batch");
    BN_CHECK(b->image_count < GPU_BARRIER_MAX_IMAGES);
    b->images[b->image_count++] = (VkImageMemoryBarrier2){.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2,
                                                          .srcStageMask = img->stage,
                                                          .srcAccessMask = img->access,
                                                          .dstStageMask = stage,
                                                          .dstAccessMask = access,
                                                          .oldLayout = img->layout,
                                                          .newLayout = layout,
                                                          .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                                                          .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                                                          .image = img->image,
                                                          .subresourceRange = {img->aspect, 0, 1, 0, img->layers}};
    img->layout = layout;
    img->stage = stage;
    img->access = access;
}

void gpu_barriers_sampled(gpu_barriers *b, gpu_image *img)
{
    VkImageLayout layout = img->aspect == VK_IMAGE_ASPECT_DEPTH_BIT ? VK_IMAGE_LAYOUT_DEPTH_STENCIL_READ_ONLY_OPTIMAL
                                                                    : VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    gpu_barriers_image(b, img, layout, VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
}

void gpu_barriers_storage(gpu_barriers *b, gpu_image *img)
{
    gpu_barriers_image(b, img, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

void gpu_barriers_memory(gpu_barriers *b, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                         VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access)
{
    BN_CHECK(b->memory_count < GPU_BARRIER_MAX_MEMORY);
    b->memory[b->memory_count++] = (VkMemoryBarrier2){.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER_2,
                                                      .srcStageMask = src_stage,
                                                      .srcAccessMask = src_access,
                                                      .dstStageMask = dst_stage,
                                                      .dstAccessMask = dst_access};
}

void gpu_barriers_buffer(gpu_barriers *b, const gpu_buffer *buf, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                         VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access)
{
    BN_CHECK(b->buffer_count < GPU_BARRIER_MAX_BUFFERS);
    b->buffers[b->buffer_count++] = (VkBufferMemoryBarrier2){.sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2,
                                                             .srcStageMask = src_stage,
                                                             .srcAccessMask = src_access,
                                                             .dstStageMask = dst_stage,
                                                             .dstAccessMask = dst_access,
                                                             .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                                                             .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                                                             .buffer = buf->buffer,
                                                             .size = VK_WHOLE_SIZE};
}

void gpu_barriers_record(VkCommandBuffer cmd, gpu_barriers *b)
{
    if (b->memory_count || b->buffer_count || b->image_count) {
        VkDependencyInfo di = {.sType = VK_STRUCTURE_TYPE_DEPENDENCY_INFO,
                               .memoryBarrierCount = b->memory_count,
                               .pMemoryBarriers = b->memory,
                               .bufferMemoryBarrierCount = b->buffer_count,
                               .pBufferMemoryBarriers = b->buffers,
                               .imageMemoryBarrierCount = b->image_count,
                               .pImageMemoryBarriers = b->images};
        vkCmdPipelineBarrier2(cmd, &di);
    }
    b->memory_count = b->buffer_count = b->image_count = 0;
}

void gpu_image_barrier(const gpu_context *ctx, VkCommandBuffer cmd, gpu_image *img, VkImageLayout layout,
                       VkPipelineStageFlags2 stage, VkAccessFlags2 access)
{
    (void)ctx;
    gpu_barriers b = {0};
    gpu_barriers_image(&b, img, layout, stage, access);
    gpu_barriers_record(cmd, &b);
}

void gpu_memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                        VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access)
{
    gpu_barriers b = {0};
    gpu_barriers_memory(&b, src_stage, src_access, dst_stage, dst_access);
    gpu_barriers_record(cmd, &b);
}

void gpu_image_to_sampled(const gpu_context *ctx, VkCommandBuffer cmd, gpu_image *img)
{
    (void)ctx;
    gpu_barriers b = {0};
    gpu_barriers_sampled(&b, img);
    gpu_barriers_record(cmd, &b);
}

void gpu_image_to_storage(const gpu_context *ctx, VkCommandBuffer cmd, gpu_image *img)
{
    (void)ctx;
    gpu_barriers b = {0};
    gpu_barriers_storage(&b, img);
    gpu_barriers_record(cmd, &b);
}

void gpu_cmd_update_buffer(VkCommandBuffer cmd, gpu_buffer *buf, const void *data, VkDeviceSize size,
                           VkPipelineStageFlags2 readers, VkAccessFlags2 read_access)
{
    // Write after read: the earlier readers finish first (an execution dependency; nothing to make visible).
    gpu_barriers b = {0};
    gpu_barriers_buffer(&b, buf, readers, VK_ACCESS_2_NONE, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    gpu_barriers_record(cmd, &b);
    vkCmdUpdateBuffer(cmd, buf->buffer, 0, size, data);
    gpu_barriers_buffer(&b, buf, GPU_STAGE_BUFFER_WRITE, VK_ACCESS_2_TRANSFER_WRITE_BIT, readers, read_access);
    gpu_barriers_record(cmd, &b);
}

// `count` layers from `layer` on, tightly packed one after the other, through one staging buffer and one copy.
static bn_result upload_layers(gpu_context *ctx, gpu_image *img, uint32_t layer, uint32_t count, const void *data, size_t size)
{
    BN_CHECK(layer + count <= img->layers);
    BN_CHECK(size == (size_t)img->width * img->height * count * gpu_format_size(img->format));
    gpu_buffer staging;
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "staging.image_upload", .size = size, .memory = GPU_MEMORY_UPLOAD}, &staging);
    if (r) return r;
    memcpy(staging.mapped, data, size);
    flush_or_invalidate(ctx, &staging, true);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "image_upload");
    gpu_image_barrier(ctx, cmd, img, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_COPY_BIT,
                      VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkBufferImageCopy region = {.imageSubresource = {img->aspect, 0, layer, count}, .imageExtent = {img->width, img->height, 1}};
    vkCmdCopyBufferToImage(cmd, staging.buffer, img->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    gpu_image_to_sampled(ctx, cmd, img);
    r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    gpu_buffer_destroy(ctx, &staging);
    return r;
}

bn_result gpu_image_upload(gpu_context *ctx, gpu_image *img, uint32_t layer, const void *data, size_t size)
{
    return upload_layers(ctx, img, layer, 1, data, size);
}

void gpu_cmd_copy_image_to_buffer(VkCommandBuffer cmd, gpu_image *img, uint32_t layer, gpu_buffer *dst)
{
    BN_CHECK(dst->size >= (VkDeviceSize)img->width * img->height * gpu_format_size(img->format));
    gpu_image_barrier(NULL, cmd, img, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_COPY_BIT,
                      VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferImageCopy region = {.imageSubresource = {img->aspect, 0, layer, 1}, .imageExtent = {img->width, img->height, 1}};
    vkCmdCopyImageToBuffer(cmd, img->image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst->buffer, 1, &region);
    // The host reads the buffer after the fence; make the copy's writes visible to it.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_HOST_READ_BIT);
}

bn_result gpu_image_readback(gpu_context *ctx, gpu_image *img, uint32_t layer, void *data, size_t size)
{
    BN_CHECK(layer < img->layers);
    BN_CHECK(size == (size_t)img->width * img->height * gpu_format_size(img->format));
    gpu_buffer staging;
    bn_result r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "staging.image_readback", .size = size, .memory = GPU_MEMORY_READBACK}, &staging);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "image_readback");
    gpu_cmd_copy_image_to_buffer(cmd, img, layer, &staging);
    r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    if (!r) {
        flush_or_invalidate(ctx, &staging, false);
        memcpy(data, staging.mapped, size);
    }
    gpu_buffer_destroy(ctx, &staging);
    return r;
}

bn_result gpu_sampler_create(gpu_context *ctx, const gpu_sampler_desc *desc, VkSampler *out)
{
    BN_CHECKF(desc->name, "every GPU object needs a name");
    VkSamplerAddressMode v = desc->address_v ? desc->address_v : desc->address;
    VkSamplerCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO,
                              .magFilter = desc->filter,
                              .minFilter = desc->filter,
                              .mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST,
                              .addressModeU = desc->address,
                              .addressModeV = v,
                              .addressModeW = desc->address,
                              .compareEnable = desc->compare,
                              .compareOp = VK_COMPARE_OP_LESS_OR_EQUAL,
                              .maxLod = 0,
                              .borderColor = VK_BORDER_COLOR_FLOAT_OPAQUE_WHITE};
    VkResult r = vkCreateSampler(ctx->device, &ci, NULL, out);
    if (r != VK_SUCCESS) {
        log_error("%s: cannot create a sampler: %s", desc->name, gpu_result_string(r));
        return BN_EFAIL;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_SAMPLER, (uint64_t)*out, desc->name);
    return BN_OK;
}

void gpu_sampler_destroy(gpu_context *ctx, VkSampler s)
{
    if (s) vkDestroySampler(ctx->device, s, NULL);
}
