// Presentation to a surface the caller made (the window stays outside the GPU layer). GPU_FRAMES_IN_FLIGHT
// command buffers, each guarded by a fence; one "rendered" semaphore per swapchain image, because an image's
// present may still wait on it when the same frame slot comes round again.
#include <string.h>

#include "core/util.h"
#include "gpu/gpu.h"

static bn_result build(gpu_context *ctx, gpu_swapchain *sc, uint32_t width, uint32_t height, VkSwapchainKHR old)
{
    VkSurfaceCapabilitiesKHR caps;
    VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(ctx->physical, sc->surface, &caps));
    VkExtent2D ext = caps.currentExtent;
    if (ext.width == UINT32_MAX) {
        ext.width = width < caps.minImageExtent.width ? caps.minImageExtent.width
                    : width > caps.maxImageExtent.width ? caps.maxImageExtent.width : width;
        ext.height = height < caps.minImageExtent.height ? caps.minImageExtent.height
                     : height > caps.maxImageExtent.height ? caps.maxImageExtent.height : height;
    }
    sc->extent = ext;
    if (ext.width == 0 || ext.height == 0) return BN_OK; // minimized: no swapchain until it has a size
    uint32_t nf = 0;
    vkGetPhysicalDeviceSurfaceFormatsKHR(ctx->physical, sc->surface, &nf, NULL);
    VkSurfaceFormatKHR fmts[64];
    if (nf > 64) nf = 64;
    vkGetPhysicalDeviceSurfaceFormatsKHR(ctx->physical, sc->surface, &nf, fmts);
    // The renderer writes display-referred values already encoded (tone curve + sRGB OETF in the shader),
    // so a UNORM format is wanted; the first format is the fallback.
    VkSurfaceFormatKHR chosen = fmts[0];
    for (uint32_t i = 0; i < nf; i++)
        if (fmts[i].format == VK_FORMAT_B8G8R8A8_UNORM || fmts[i].format == VK_FORMAT_R8G8B8A8_UNORM) {
            chosen = fmts[i];
            break;
        }
    sc->format = chosen.format;
    uint32_t count = caps.minImageCount + 1;
    if (caps.maxImageCount && count > caps.maxImageCount) count = caps.maxImageCount;
    if (count > GPU_SWAPCHAIN_MAX_IMAGES) count = GPU_SWAPCHAIN_MAX_IMAGES;
    VkSwapchainCreateInfoKHR ci = {.sType = VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR,
                                   .surface = sc->surface,
                                   .minImageCount = count,
                                   .imageFormat = chosen.format,
                                   .imageColorSpace = chosen.colorSpace,
                                   .imageExtent = ext,
                                   .imageArrayLayers = 1,
                                   .imageUsage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT |
                                                 (caps.supportedUsageFlags & VK_IMAGE_USAGE_STORAGE_BIT),
                                   .imageSharingMode = VK_SHARING_MODE_EXCLUSIVE,
                                   .preTransform = caps.currentTransform,
                                   .compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR,
                                   .presentMode = VK_PRESENT_MODE_FIFO_KHR,
                                   .clipped = VK_TRUE,
                                   .oldSwapchain = old};
    VkResult r = vkCreateSwapchainKHR(ctx->device, &ci, NULL, &sc->swapchain);
    if (r != VK_SUCCESS) {
        log_error("cannot create the swapchain (%ux%u): %s", ext.width, ext.height, gpu_result_string(r));
        return BN_EFAIL;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_SWAPCHAIN_KHR, (uint64_t)sc->swapchain, "swapchain");
    VkImage images[GPU_SWAPCHAIN_MAX_IMAGES];
    sc->image_count = GPU_SWAPCHAIN_MAX_IMAGES;
    VK_CHECK(vkGetSwapchainImagesKHR(ctx->device, sc->swapchain, &sc->image_count, images));
    for (uint32_t i = 0; i < sc->image_count; i++) {
        gpu_image *img = &sc->images[i];
        memset(img, 0, sizeof *img);
        img->image = images[i];
        img->format = chosen.format;
        img->width = ext.width;
        img->height = ext.height;
        img->layers = 1;
        img->aspect = VK_IMAGE_ASPECT_COLOR_BIT;
        char n[64];
        snprintf(n, sizeof n, "swapchain.image[%u]", i);
        gpu_set_name(ctx, VK_OBJECT_TYPE_IMAGE, (uint64_t)images[i], n);
        VkImageViewCreateInfo vi = {.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
                                    .image = images[i],
                                    .viewType = VK_IMAGE_VIEW_TYPE_2D,
                                    .format = chosen.format,
                                    .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1}};
        VK_CHECK(vkCreateImageView(ctx->device, &vi, NULL, &img->view));
        gpu_set_name(ctx, VK_OBJECT_TYPE_IMAGE_VIEW, (uint64_t)img->view, n);
        VkSemaphoreCreateInfo si = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        VK_CHECK(vkCreateSemaphore(ctx->device, &si, NULL, &sc->rendered[i]));
        snprintf(n, sizeof n, "swapchain.rendered[%u]", i);
        gpu_set_name(ctx, VK_OBJECT_TYPE_SEMAPHORE, (uint64_t)sc->rendered[i], n);
    }
    return BN_OK;
}

static void release_images(gpu_context *ctx, gpu_swapchain *sc)
{
    for (uint32_t i = 0; i < sc->image_count; i++) {
        if (sc->images[i].view) vkDestroyImageView(ctx->device, sc->images[i].view, NULL);
        if (sc->rendered[i]) vkDestroySemaphore(ctx->device, sc->rendered[i], NULL);
        sc->images[i].view = VK_NULL_HANDLE;
        sc->rendered[i] = VK_NULL_HANDLE;
    }
    sc->image_count = 0;
}

bn_result gpu_swapchain_create(gpu_context *ctx, VkSurfaceKHR surface, uint32_t width, uint32_t height, gpu_swapchain *sc)
{
    memset(sc, 0, sizeof *sc);
    sc->surface = surface;
    VkBool32 ok = VK_FALSE;
    vkGetPhysicalDeviceSurfaceSupportKHR(ctx->physical, ctx->queue_family, surface, &ok);
    if (!ok) {
        log_error("the device's queue cannot present to this window");
        return BN_EFAIL;
    }
    VkCommandPoolCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO,
                                   .flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
                                   .queueFamilyIndex = ctx->queue_family};
    VK_CHECK(vkCreateCommandPool(ctx->device, &pci, NULL, &sc->pool));
    gpu_set_name(ctx, VK_OBJECT_TYPE_COMMAND_POOL, (uint64_t)sc->pool, "swapchain.pool");
    VkCommandBufferAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
                                      .commandPool = sc->pool,
                                      .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
                                      .commandBufferCount = GPU_FRAMES_IN_FLIGHT};
    VK_CHECK(vkAllocateCommandBuffers(ctx->device, &ai, sc->cmd));
    for (int i = 0; i < GPU_FRAMES_IN_FLIGHT; i++) {
        VkSemaphoreCreateInfo si = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        VK_CHECK(vkCreateSemaphore(ctx->device, &si, NULL, &sc->acquired[i]));
        VkFenceCreateInfo fi = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO, .flags = VK_FENCE_CREATE_SIGNALED_BIT};
        VK_CHECK(vkCreateFence(ctx->device, &fi, NULL, &sc->fences[i]));
        char n[64];
        snprintf(n, sizeof n, "frame[%d].cmd", i);
        gpu_set_name(ctx, VK_OBJECT_TYPE_COMMAND_BUFFER, (uint64_t)sc->cmd[i], n);
        snprintf(n, sizeof n, "frame[%d].acquired", i);
        gpu_set_name(ctx, VK_OBJECT_TYPE_SEMAPHORE, (uint64_t)sc->acquired[i], n);
        snprintf(n, sizeof n, "frame[%d].fence", i);
        gpu_set_name(ctx, VK_OBJECT_TYPE_FENCE, (uint64_t)sc->fences[i], n);
    }
    bn_result r = build(ctx, sc, width, height, VK_NULL_HANDLE);
    if (r) gpu_swapchain_destroy(ctx, sc);
    return r;
}

void gpu_swapchain_destroy(gpu_context *ctx, gpu_swapchain *sc)
{
    vkDeviceWaitIdle(ctx->device);
    release_images(ctx, sc);
    if (sc->swapchain) vkDestroySwapchainKHR(ctx->device, sc->swapchain, NULL);
    for (int i = 0; i < GPU_FRAMES_IN_FLIGHT; i++) {
        if (sc->acquired[i]) vkDestroySemaphore(ctx->device, sc->acquired[i], NULL);
        if (sc->fences[i]) vkDestroyFence(ctx->device, sc->fences[i], NULL);
    }
    if (sc->pool) vkDestroyCommandPool(ctx->device, sc->pool, NULL);
    VkSurfaceKHR surface = sc->surface;
    memset(sc, 0, sizeof *sc);
    sc->surface = surface;
}

bn_result gpu_swapchain_resize(gpu_context *ctx, gpu_swapchain *sc, uint32_t width, uint32_t height)
{
    vkDeviceWaitIdle(ctx->device);
    release_images(ctx, sc);
    VkSwapchainKHR old = sc->swapchain;
    sc->swapchain = VK_NULL_HANDLE;
    bn_result r = build(ctx, sc, width, height, old);
    if (old) vkDestroySwapchainKHR(ctx->device, old, NULL);
    // The acquire semaphores may have been left signalled by an acquire whose frame was abandoned.
    for (int i = 0; i < GPU_FRAMES_IN_FLIGHT; i++) {
        vkDestroySemaphore(ctx->device, sc->acquired[i], NULL);
        VkSemaphoreCreateInfo si = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        VK_CHECK(vkCreateSemaphore(ctx->device, &si, NULL, &sc->acquired[i]));
    }
    return r;
}

VkCommandBuffer gpu_swapchain_frame_begin(gpu_context *ctx, gpu_swapchain *sc)
{
    if (!sc->swapchain || sc->extent.width == 0 || sc->extent.height == 0) return VK_NULL_HANDLE;
    uint32_t slot = sc->frame % GPU_FRAMES_IN_FLIGHT;
    double t0 = time_now_s();
    VK_CHECK(vkWaitForFences(ctx->device, 1, &sc->fences[slot], VK_TRUE, UINT64_MAX));
    sc->last_wait_ms = 1e3 * (time_now_s() - t0);
    VkResult r = vkAcquireNextImageKHR(ctx->device, sc->swapchain, UINT64_MAX, sc->acquired[slot], VK_NULL_HANDLE,
                                       &sc->image_index);
    if (r == VK_ERROR_OUT_OF_DATE_KHR) return VK_NULL_HANDLE;
    if (r != VK_SUCCESS && r != VK_SUBOPTIMAL_KHR) bn_abort("vkAcquireNextImageKHR", __FILE__, __LINE__, "%s", gpu_result_string(r));
    VK_CHECK(vkResetFences(ctx->device, 1, &sc->fences[slot]));
    VkCommandBuffer cmd = sc->cmd[slot];
    VK_CHECK(vkResetCommandBuffer(cmd, 0));
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
    gpu_image *img = &sc->images[sc->image_index];
    img->layout = VK_IMAGE_LAYOUT_UNDEFINED; // contents are not kept between frames
    img->stage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT; // the acquire semaphore waits at this stage
    img->access = VK_ACCESS_2_NONE;
    return cmd;
}

bool gpu_swapchain_frame_end(gpu_context *ctx, gpu_swapchain *sc, VkCommandBuffer cmd)
{
    uint32_t slot = sc->frame % GPU_FRAMES_IN_FLIGHT;
    gpu_image *img = &sc->images[sc->image_index];
    gpu_image_barrier(ctx, cmd, img, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE);
    VK_CHECK(vkEndCommandBuffer(cmd));
    VkSemaphoreSubmitInfo wait = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO,
                                  .semaphore = sc->acquired[slot],
                                  .stageMask = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT |
                                               VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_BLIT_BIT};
    VkSemaphoreSubmitInfo signal = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO,
                                    .semaphore = sc->rendered[sc->image_index],
                                    .stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT};
    VkCommandBufferSubmitInfo cbi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO, .commandBuffer = cmd};
    VkSubmitInfo2 si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO_2,
                        .waitSemaphoreInfoCount = 1,
                        .pWaitSemaphoreInfos = &wait,
                        .commandBufferInfoCount = 1,
                        .pCommandBufferInfos = &cbi,
                        .signalSemaphoreInfoCount = 1,
                        .pSignalSemaphoreInfos = &signal};
    VK_CHECK(vkQueueSubmit2(ctx->queue, 1, &si, sc->fences[slot]));
    VkPresentInfoKHR pi = {.sType = VK_STRUCTURE_TYPE_PRESENT_INFO_KHR,
                           .waitSemaphoreCount = 1,
                           .pWaitSemaphores = &sc->rendered[sc->image_index],
                           .swapchainCount = 1,
                           .pSwapchains = &sc->swapchain,
                           .pImageIndices = &sc->image_index};
    VkResult r = vkQueuePresentKHR(ctx->queue, &pi);
    sc->frame++;
    if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR) return false;
    if (r != VK_SUCCESS) bn_abort("vkQueuePresentKHR", __FILE__, __LINE__, "%s", gpu_result_string(r));
    return true;
}
