#define _GNU_SOURCE // strcasestr
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/util.h"
#include "gpu/gpu.h"

const char *gpu_result_string(VkResult r)
{
    switch (r) {
#define R(x) case x: return #x;
        R(VK_SUCCESS) R(VK_NOT_READY) R(VK_TIMEOUT) R(VK_EVENT_SET) R(VK_EVENT_RESET) R(VK_INCOMPLETE)
        R(VK_ERROR_OUT_OF_HOST_MEMORY) R(VK_ERROR_OUT_OF_DEVICE_MEMORY) R(VK_ERROR_INITIALIZATION_FAILED)
        R(VK_ERROR_DEVICE_LOST) R(VK_ERROR_MEMORY_MAP_FAILED) R(VK_ERROR_LAYER_NOT_PRESENT)
        R(VK_ERROR_EXTENSION_NOT_PRESENT) R(VK_ERROR_FEATURE_NOT_PRESENT) R(VK_ERROR_INCOMPATIBLE_DRIVER)
        R(VK_ERROR_TOO_MANY_OBJECTS) R(VK_ERROR_FORMAT_NOT_SUPPORTED) R(VK_ERROR_FRAGMENTED_POOL)
        R(VK_ERROR_OUT_OF_POOL_MEMORY) R(VK_ERROR_SURFACE_LOST_KHR) R(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
        R(VK_SUBOPTIMAL_KHR) R(VK_ERROR_OUT_OF_DATE_KHR)
#undef R
    default: return "VkResult(unknown)";
    }
}

const char *gpu_device_type_string(VkPhysicalDeviceType t)
{
    switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
    }
}

// Messages of the validation layer: warnings and errors are printed and counted; tests and the CLI fail on
// any (lavapipe returns VK_SUCCESS for many invalid calls, only the layer tells).
static VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                     VkDebugUtilsMessageTypeFlagsEXT types,
                                                     const VkDebugUtilsMessengerCallbackDataEXT *data, void *user)
{
    gpu_context *ctx = user;
    if (!(severity & (VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)))
        return VK_FALSE;
    __atomic_add_fetch(&ctx->validation_messages, 1, __ATOMIC_RELAXED);
    fprintf(stderr, "bounce: vulkan %s: %s\n",
            (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "validation error" : "validation warning",
            data->pMessage ? data->pMessage : "(no message)");
    return VK_FALSE;
}

static bool has_layer(const char *name)
{
    uint32_t n = 0;
    vkEnumerateInstanceLayerProperties(&n, NULL);
    VkLayerProperties *p = bn_xcalloc(n, sizeof *p);
    vkEnumerateInstanceLayerProperties(&n, p);
    bool found = false;
    for (uint32_t i = 0; i < n; i++) found |= !strcmp(p[i].layerName, name);
    free(p);
    return found;
}

static bool has_instance_extension(const char *name)
{
    uint32_t n = 0;
    vkEnumerateInstanceExtensionProperties(NULL, &n, NULL);
    VkExtensionProperties *p = bn_xcalloc(n, sizeof *p);
    vkEnumerateInstanceExtensionProperties(NULL, &n, p);
    bool found = false;
    for (uint32_t i = 0; i < n; i++) found |= !strcmp(p[i].extensionName, name);
    free(p);
    return found;
}

static bool has_device_extension(VkPhysicalDevice pd, const char *name)
{
    uint32_t n = 0;
    vkEnumerateDeviceExtensionProperties(pd, NULL, &n, NULL);
    VkExtensionProperties *p = bn_xcalloc(n, sizeof *p);
    vkEnumerateDeviceExtensionProperties(pd, NULL, &n, p);
    bool found = false;
    for (uint32_t i = 0; i < n; i++) found |= !strcmp(p[i].extensionName, name);
    free(p);
    return found;
}

// Why a device cannot run bounce, or NULL when it can.
static const char *device_unsuitable(VkPhysicalDevice pd, bool present, uint32_t *family)
{
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(pd, &props);
    if (props.apiVersion < VK_API_VERSION_1_3) return "Vulkan 1.3 is required";
    if (!has_device_extension(pd, VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME)) return "VK_KHR_push_descriptor is required";
    if (present && !has_device_extension(pd, VK_KHR_SWAPCHAIN_EXTENSION_NAME)) return "no VK_KHR_swapchain";
    VkPhysicalDeviceVulkan13Features f13 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
    VkPhysicalDeviceFeatures2 f2 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, .pNext = &f13};
    vkGetPhysicalDeviceFeatures2(pd, &f2);
    if (!f13.dynamicRendering || !f13.synchronization2) return "dynamicRendering and synchronization2 are required";
    uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, NULL);
    VkQueueFamilyProperties *q = bn_xcalloc(n, sizeof *q);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, q);
    *family = UINT32_MAX;
    for (uint32_t i = 0; i < n && *family == UINT32_MAX; i++)
        if ((q[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) && (q[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) *family = i;
    free(q);
    return *family == UINT32_MAX ? "no graphics+compute queue" : NULL;
}

static int device_rank(VkPhysicalDeviceType t)
{
    switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
    }
}

static VkInstance make_probe_instance(void)
{
    VkApplicationInfo app = {.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO, .apiVersion = VK_API_VERSION_1_3};
    VkInstanceCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO, .pApplicationInfo = &app};
    VkInstance inst = VK_NULL_HANDLE;
    if (vkCreateInstance(&ci, NULL, &inst) != VK_SUCCESS) return VK_NULL_HANDLE;
    return inst;
}

void gpu_print_devices(FILE *f)
{
    VkInstance inst = make_probe_instance();
    if (!inst) {
        fprintf(f, "no Vulkan instance (is a Vulkan driver installed?)\n");
        return;
    }
    uint32_t n = 0;
    vkEnumeratePhysicalDevices(inst, &n, NULL);
    VkPhysicalDevice *pds = bn_xcalloc(n, sizeof *pds);
    vkEnumeratePhysicalDevices(inst, &n, pds);
    for (uint32_t i = 0; i < n; i++) {
        VkPhysicalDeviceDriverProperties drv = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
        VkPhysicalDeviceProperties2 p2 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, .pNext = &drv};
        vkGetPhysicalDeviceProperties2(pds[i], &p2);
        uint32_t fam;
        const char *why = device_unsuitable(pds[i], false, &fam);
        uint32_t v = p2.properties.apiVersion;
        fprintf(f, "%u: %s [%s] %s %s, Vulkan %u.%u.%u%s%s\n", i, p2.properties.deviceName,
                gpu_device_type_string(p2.properties.deviceType), drv.driverName, drv.driverInfo,
                VK_API_VERSION_MAJOR(v), VK_API_VERSION_MINOR(v), VK_API_VERSION_PATCH(v), why ? ": unusable: " : "",
                why ? why : "");
    }
    free(pds);
    vkDestroyInstance(inst, NULL);
}

void gpu_describe(const gpu_context *ctx, char *out, size_t cap)
{
    uint32_t v = ctx->props.apiVersion;
    snprintf(out, cap, "%.200s [%s] %.100s %.150s, Vulkan %u.%u.%u", ctx->props.deviceName,
             gpu_device_type_string(ctx->props.deviceType), ctx->driver.driverName, ctx->driver.driverInfo,
             VK_API_VERSION_MAJOR(v), VK_API_VERSION_MINOR(v), VK_API_VERSION_PATCH(v));
}

static bn_result pick_device(gpu_context *ctx, const gpu_context_desc *desc)
{
    uint32_t n = 0;
    vkEnumeratePhysicalDevices(ctx->instance, &n, NULL);
    if (n == 0) {
        log_error("no Vulkan device found (install mesa-vulkan-drivers for the CPU driver lavapipe)");
        return BN_EFAIL;
    }
    VkPhysicalDevice *pds = bn_xcalloc(n, sizeof *pds);
    vkEnumeratePhysicalDevices(ctx->instance, &n, pds);
    const char *want = desc->device && *desc->device ? desc->device : NULL;
    long want_index = -1;
    if (want && !parse_int(want, 0, 1000, &want_index)) want_index = -1;
    int best = -1, best_rank = -1;
    uint32_t best_family = 0;
    const char *last_why = NULL;
    for (uint32_t i = 0; i < n; i++) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(pds[i], &p);
        if (want_index >= 0 && (long)i != want_index) continue;
        if (want && want_index < 0 && !strcasestr(p.deviceName, want)) continue;
        uint32_t family;
        const char *why = device_unsuitable(pds[i], desc->present, &family);
        if (why) {
            last_why = why;
            log_verbose("device %u (%s) skipped: %s", i, p.deviceName, why);
            continue;
        }
        int rank = device_rank(p.deviceType);
        if (rank > best_rank) best = (int)i, best_rank = rank, best_family = family;
    }
    if (best < 0) {
        if (want) log_error("--device %s: no usable device matches%s%s (see bounce devices)", want,
                            last_why ? ": " : "", last_why ? last_why : "");
        else log_error("no usable Vulkan device%s%s (see bounce devices)", last_why ? ": " : "", last_why ? last_why : "");
        free(pds);
        return want ? BN_EINPUT : BN_EFAIL;
    }
    ctx->physical = pds[best];
    ctx->queue_family = best_family;
    free(pds);
    return BN_OK;
}

static void cache_path(gpu_context *ctx)
{
    const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME"), *own = getenv("BOUNCE_CACHE_DIR");
    char dir[900];
    if (own && *own) snprintf(dir, sizeof dir, "%s", own);
    else if (xdg && *xdg) snprintf(dir, sizeof dir, "%s/bounce", xdg);
    else if (home && *home) snprintf(dir, sizeof dir, "%s/.cache/bounce", home);
    else return;
    char uuid[2 * VK_UUID_SIZE + 1];
    for (unsigned i = 0; i < VK_UUID_SIZE; i++) snprintf(uuid + 2 * i, 3, "%02x", ctx->props.pipelineCacheUUID[i]);
    snprintf(ctx->pipeline_cache_path, sizeof ctx->pipeline_cache_path, "%s/pipelines-%s.bin", dir, uuid);
}

static void make_dirs(const char *path)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = 0;
        mkdir(buf, 0755);
        *p = '/';
    }
}

static void pipeline_cache_init(gpu_context *ctx, bool use_file)
{
    uint8_t *data = NULL;
    size_t size = 0;
    if (use_file) cache_path(ctx);
    if (ctx->pipeline_cache_path[0] && file_exists(ctx->pipeline_cache_path)) {
        // A damaged cache file is not an error of the user's: the driver checks its header and we fall back.
        FILE *f = fopen(ctx->pipeline_cache_path, "rb");
        if (f) {
            fseek(f, 0, SEEK_END);
            long n = ftell(f);
            fseek(f, 0, SEEK_SET);
            if (n > 32 && n < (64l << 20)) {
                data = bn_xmalloc((size_t)n);
                if (fread(data, 1, (size_t)n, f) == (size_t)n) size = (size_t)n;
            }
            fclose(f);
        }
        // VkPipelineCacheHeaderVersionOne: length, version, vendor, device, uuid. Only a matching one is used.
        if (size >= 32) {
            uint32_t hdr[4];
            memcpy(hdr, data, sizeof hdr);
            if (hdr[0] < 32 || hdr[1] != VK_PIPELINE_CACHE_HEADER_VERSION_ONE || hdr[2] != ctx->props.vendorID ||
                hdr[3] != ctx->props.deviceID || memcmp(data + 16, ctx->props.pipelineCacheUUID, VK_UUID_SIZE))
                size = 0;
        }
    }
    VkPipelineCacheCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO,
                                    .initialDataSize = size,
                                    .pInitialData = size ? data : NULL};
    if (vkCreatePipelineCache(ctx->device, &ci, NULL, &ctx->pipeline_cache) != VK_SUCCESS) {
        ci.initialDataSize = 0;
        ci.pInitialData = NULL;
        VK_CHECK(vkCreatePipelineCache(ctx->device, &ci, NULL, &ctx->pipeline_cache));
    }
    log_verbose("pipeline cache: %s (%zu bytes loaded)", ctx->pipeline_cache_path[0] ? ctx->pipeline_cache_path : "memory only", size);
    free(data);
    gpu_set_name(ctx, VK_OBJECT_TYPE_PIPELINE_CACHE, (uint64_t)ctx->pipeline_cache, "bounce.pipeline_cache");
}

static void pipeline_cache_save(gpu_context *ctx)
{
    if (!ctx->pipeline_cache_path[0]) return;
    size_t size = 0;
    if (vkGetPipelineCacheData(ctx->device, ctx->pipeline_cache, &size, NULL) != VK_SUCCESS || !size) return;
    void *data = bn_xmalloc(size);
    if (vkGetPipelineCacheData(ctx->device, ctx->pipeline_cache, &size, data) == VK_SUCCESS) {
        make_dirs(ctx->pipeline_cache_path);
        // The cache is ours, so replacing it is fine; failing to save only costs compile time next run,
        // so nothing is logged. Written to a temporary and renamed, like every output.
        char tmp[1100];
        snprintf(tmp, sizeof tmp, "%s.tmp.XXXXXX", ctx->pipeline_cache_path);
        int fd = mkstemp(tmp);
        if (fd >= 0) {
            FILE *f = fdopen(fd, "wb");
            bool ok = f && fwrite(data, 1, size, f) == size;
            if (f) ok &= fclose(f) == 0;
            else close(fd);
            if (!ok || rename(tmp, ctx->pipeline_cache_path) != 0) unlink(tmp);
        }
    }
    free(data);
}

// The instance, with the validation layer (and synchronization validation) when asked for, and its messenger.
static bn_result create_instance(gpu_context *ctx, const gpu_context_desc *desc, bool *debug_utils_out)
{
    const char *env = getenv("BOUNCE_VALIDATE");
    bool validate = desc->validate || desc->sync_validation || (env && *env && strcmp(env, "0"));
    bool sync = desc->sync_validation || (env && !strcmp(env, "sync"));

    const char *layers[1];
    uint32_t layer_count = 0;
    if (validate) {
        if (!has_layer("VK_LAYER_KHRONOS_validation")) {
            log_error("validation requested but VK_LAYER_KHRONOS_validation is not installed (vulkan-validationlayers)");
            return BN_EFAIL;
        }
        layers[layer_count++] = "VK_LAYER_KHRONOS_validation";
    }
    const char *exts[32];
    uint32_t ext_count = 0;
    bool debug_utils = has_instance_extension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    if (debug_utils) exts[ext_count++] = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
    if (validate && sync) exts[ext_count++] = VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME;
    for (uint32_t i = 0; i < desc->instance_extension_count && ext_count < 32; i++)
        exts[ext_count++] = desc->instance_extensions[i];

    VkApplicationInfo app = {.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO,
                             .pApplicationName = desc->app_name ? desc->app_name : "bounce",
                             .pEngineName = "bounce",
                             .apiVersion = VK_API_VERSION_1_3};
    VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkValidationFeaturesEXT features = {.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT,
                                        .enabledValidationFeatureCount = 1,
                                        .pEnabledValidationFeatures = enables};
    VkDebugUtilsMessengerCreateInfoEXT mci = {
        .sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT,
        .pNext = (validate && sync) ? &features : NULL,
        .messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT,
        .messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT,
        .pfnUserCallback = debug_callback,
        .pUserData = ctx};
    VkInstanceCreateInfo ici = {.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO,
                                .pNext = (validate && debug_utils) ? (const void *)&mci
                                         : (validate && sync)      ? (const void *)&features
                                                                   : NULL,
                                .pApplicationInfo = &app,
                                .enabledLayerCount = layer_count,
                                .ppEnabledLayerNames = layers,
                                .enabledExtensionCount = ext_count,
                                .ppEnabledExtensionNames = exts};
    VkResult r = vkCreateInstance(&ici, NULL, &ctx->instance);
    if (r != VK_SUCCESS) {
        log_error("cannot create a Vulkan instance: %s (is a Vulkan driver installed?)", gpu_result_string(r));
        return BN_EFAIL;
    }
    ctx->validation = validate;
    ctx->sync_validation = validate && sync;
    if (validate && debug_utils) {
        PFN_vkCreateDebugUtilsMessengerEXT create =
            (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(ctx->instance, "vkCreateDebugUtilsMessengerEXT");
        VkDebugUtilsMessengerCreateInfoEXT own = mci;
        own.pNext = NULL;
        VK_CHECK(create(ctx->instance, &own, NULL, &ctx->messenger));
    }
    *debug_utils_out = debug_utils;
    return BN_OK;
}

// Properties and memory of the picked device.
static void read_properties(gpu_context *ctx)
{
    VkPhysicalDeviceMaintenance3Properties m3 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
    ctx->driver = (VkPhysicalDeviceDriverProperties){.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES, .pNext = &m3};
    VkPhysicalDeviceProperties2 p2 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, .pNext = &ctx->driver};
    vkGetPhysicalDeviceProperties2(ctx->physical, &p2);
    ctx->props = p2.properties;
    ctx->driver.pNext = NULL;
    ctx->max_allocation = m3.maxMemoryAllocationSize;
    vkGetPhysicalDeviceMemoryProperties(ctx->physical, &ctx->memory);
}

// The device with the required features and the optional ones present; *host_query_reset says whether timestamps
// can be reset from the host.
static bn_result create_device(gpu_context *ctx, const gpu_context_desc *desc, bool debug_utils, bool *host_query_reset)
{
    // Features: the required ones, plus optional ones that some passes use when present.
    VkPhysicalDeviceVulkan13Features a13 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
    VkPhysicalDeviceVulkan12Features a12 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, .pNext = &a13};
    VkPhysicalDeviceVulkan11Features a11 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES, .pNext = &a12};
    VkPhysicalDeviceFeatures2 avail = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, .pNext = &a11};
    vkGetPhysicalDeviceFeatures2(ctx->physical, &avail);
    VkPhysicalDeviceFeatures core = {
        .shaderFloat64 = avail.features.shaderFloat64,
        .shaderInt64 = avail.features.shaderInt64,
        .depthClamp = avail.features.depthClamp,
        .depthBiasClamp = avail.features.depthBiasClamp,
        .fragmentStoresAndAtomics = avail.features.fragmentStoresAndAtomics,
        .vertexPipelineStoresAndAtomics = avail.features.vertexPipelineStoresAndAtomics,
        .shaderStorageImageWriteWithoutFormat = avail.features.shaderStorageImageWriteWithoutFormat,
        .independentBlend = avail.features.independentBlend,
        .samplerAnisotropy = avail.features.samplerAnisotropy,
        .multiDrawIndirect = avail.features.multiDrawIndirect,
        .shaderImageGatherExtended = avail.features.shaderImageGatherExtended,
    };
    VkPhysicalDeviceVulkan13Features e13 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES,
                                            .dynamicRendering = VK_TRUE,
                                            .synchronization2 = VK_TRUE,
                                            .maintenance4 = a13.maintenance4};
    VkPhysicalDeviceVulkan12Features e12 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES,
                                            .pNext = &e13,
                                            .scalarBlockLayout = a12.scalarBlockLayout,
                                            .hostQueryReset = a12.hostQueryReset,
                                            .timelineSemaphore = a12.timelineSemaphore,
                                            .shaderFloat16 = a12.shaderFloat16,
                                            .storageBuffer8BitAccess = a12.storageBuffer8BitAccess,
                                            .uniformAndStorageBuffer8BitAccess = a12.uniformAndStorageBuffer8BitAccess,
                                            .shaderInt8 = a12.shaderInt8};
    VkPhysicalDeviceVulkan11Features e11 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES,
                                            .pNext = &e12,
                                            .storageBuffer16BitAccess = a11.storageBuffer16BitAccess,
                                            .uniformAndStorageBuffer16BitAccess = a11.uniformAndStorageBuffer16BitAccess,
                                            .shaderDrawParameters = a11.shaderDrawParameters};
    VkPhysicalDeviceFeatures2 enable = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, .pNext = &e11, .features = core};
    ctx->features = core;
    ctx->shader_float64 = core.shaderFloat64;
    ctx->shader_int64 = core.shaderInt64;

    const char *dexts[4];
    uint32_t dext_count = 0;
    dexts[dext_count++] = VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME;
    if (desc->present) dexts[dext_count++] = VK_KHR_SWAPCHAIN_EXTENSION_NAME;
    float prio = 1.0f;
    VkDeviceQueueCreateInfo qci = {.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO,
                                   .queueFamilyIndex = ctx->queue_family,
                                   .queueCount = 1,
                                   .pQueuePriorities = &prio};
    VkDeviceCreateInfo dci = {.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO,
                              .pNext = &enable,
                              .queueCreateInfoCount = 1,
                              .pQueueCreateInfos = &qci,
                              .enabledExtensionCount = dext_count,
                              .ppEnabledExtensionNames = dexts};
    VkResult r = vkCreateDevice(ctx->physical, &dci, NULL, &ctx->device);
    if (r != VK_SUCCESS) {
        log_error("cannot create the Vulkan device on %s: %s", ctx->props.deviceName, gpu_result_string(r));
        return BN_EFAIL;
    }
    vkGetDeviceQueue(ctx->device, ctx->queue_family, 0, &ctx->queue);
    ctx->cmd_push_descriptor_set = (PFN_vkCmdPushDescriptorSetKHR)vkGetDeviceProcAddr(ctx->device, "vkCmdPushDescriptorSetKHR");
    BN_CHECK(ctx->cmd_push_descriptor_set);
    if (debug_utils) {
        ctx->set_object_name = (PFN_vkSetDebugUtilsObjectNameEXT)vkGetInstanceProcAddr(ctx->instance, "vkSetDebugUtilsObjectNameEXT");
        ctx->cmd_begin_label = (PFN_vkCmdBeginDebugUtilsLabelEXT)vkGetInstanceProcAddr(ctx->instance, "vkCmdBeginDebugUtilsLabelEXT");
        ctx->cmd_end_label = (PFN_vkCmdEndDebugUtilsLabelEXT)vkGetInstanceProcAddr(ctx->instance, "vkCmdEndDebugUtilsLabelEXT");
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_DEVICE, (uint64_t)ctx->device, "bounce.device");
    gpu_set_name(ctx, VK_OBJECT_TYPE_QUEUE, (uint64_t)ctx->queue, "bounce.queue");
    *host_query_reset = a12.hostQueryReset;
    return BN_OK;
}

// Timestamp support of the queue family.
static void read_timestamps(gpu_context *ctx, bool host_query_reset)
{
    uint32_t qn = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical, &qn, NULL);
    VkQueueFamilyProperties *qp = bn_xcalloc(qn, sizeof *qp);
    vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical, &qn, qp);
    uint32_t bits = qp[ctx->queue_family].timestampValidBits;
    free(qp);
    ctx->timestamps = bits > 0 && ctx->props.limits.timestampPeriod > 0 && host_query_reset;
    ctx->timestamp_period_ns = ctx->props.limits.timestampPeriod;
    ctx->timestamp_mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
}

bn_result gpu_context_init(gpu_context *ctx, const gpu_context_desc *desc)
{
    memset(ctx, 0, sizeof *ctx);
    bool debug_utils = false, host_query_reset = false;
    bn_result res = create_instance(ctx, desc, &debug_utils);
    if (res) return res;
    if ((res = pick_device(ctx, desc))) {
        gpu_context_finish(ctx);
        return res;
    }
    read_properties(ctx);
    if ((res = create_device(ctx, desc, debug_utils, &host_query_reset))) {
        gpu_context_finish(ctx);
        return res;
    }
    read_timestamps(ctx, host_query_reset);

    VkCommandPoolCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO,
                                   .flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT |
                                            VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
                                   .queueFamilyIndex = ctx->queue_family};
    VK_CHECK(vkCreateCommandPool(ctx->device, &pci, NULL, &ctx->command_pool));
    gpu_set_name(ctx, VK_OBJECT_TYPE_COMMAND_POOL, (uint64_t)ctx->command_pool, "bounce.oneshot_pool");
    pipeline_cache_init(ctx, !desc->no_pipeline_cache_file && !getenv("BOUNCE_NO_PIPELINE_CACHE"));

    char d[512];
    gpu_describe(ctx, d, sizeof d);
    log_verbose("device: %s%s", d, ctx->validation ? (ctx->sync_validation ? " (validation + sync validation)" : " (validation)") : "");
    return BN_OK;
}

void gpu_context_finish(gpu_context *ctx)
{
    if (ctx->device) {
        vkDeviceWaitIdle(ctx->device);
        gpu_pipeline_memo_finish(ctx);
        if (ctx->pipeline_cache) {
            pipeline_cache_save(ctx);
            vkDestroyPipelineCache(ctx->device, ctx->pipeline_cache, NULL);
        }
        if (ctx->command_pool) vkDestroyCommandPool(ctx->device, ctx->command_pool, NULL);
        vkDestroyDevice(ctx->device, NULL);
    }
    if (ctx->messenger) {
        PFN_vkDestroyDebugUtilsMessengerEXT destroy =
            (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(ctx->instance, "vkDestroyDebugUtilsMessengerEXT");
        destroy(ctx->instance, ctx->messenger, NULL);
    }
    if (ctx->instance) vkDestroyInstance(ctx->instance, NULL);
    uint32_t messages = ctx->validation_messages;
    memset(ctx, 0, sizeof *ctx);
    ctx->validation_messages = messages; // still readable after finish (tests and the CLI's exit code)
}

void gpu_set_name(const gpu_context *ctx, VkObjectType type, uint64_t handle, const char *name)
{
    if (!ctx->set_object_name || !handle || !name) return;
    VkDebugUtilsObjectNameInfoEXT info = {.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT,
                                          .objectType = type,
                                          .objectHandle = handle,
                                          .pObjectName = name};
    ctx->set_object_name(ctx->device, &info);
}

void gpu_wait_idle(gpu_context *ctx) { VK_CHECK(vkDeviceWaitIdle(ctx->device)); }

VkCommandBuffer gpu_cmd_begin(gpu_context *ctx, const char *name)
{
    VkCommandBufferAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
                                      .commandPool = ctx->command_pool,
                                      .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
                                      .commandBufferCount = 1};
    VkCommandBuffer cmd;
    VK_CHECK(vkAllocateCommandBuffers(ctx->device, &ai, &cmd));
    gpu_set_name(ctx, VK_OBJECT_TYPE_COMMAND_BUFFER, (uint64_t)cmd, name);
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
    return cmd;
}

bn_result gpu_cmd_submit_wait(gpu_context *ctx, VkCommandBuffer cmd, double *wall_ms)
{
    VK_CHECK(vkEndCommandBuffer(cmd));
    VkFenceCreateInfo fci = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence;
    VK_CHECK(vkCreateFence(ctx->device, &fci, NULL, &fence));
    VkCommandBufferSubmitInfo cbi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO, .commandBuffer = cmd};
    VkSubmitInfo2 si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO_2, .commandBufferInfoCount = 1, .pCommandBufferInfos = &cbi};
    double t0 = time_now_s();
    VkResult r = vkQueueSubmit2(ctx->queue, 1, &si, fence);
    if (r == VK_SUCCESS) r = vkWaitForFences(ctx->device, 1, &fence, VK_TRUE, UINT64_MAX);
    double t1 = time_now_s();
    if (wall_ms) *wall_ms = 1e3 * (t1 - t0);
    vkDestroyFence(ctx->device, fence, NULL);
    vkFreeCommandBuffers(ctx->device, ctx->command_pool, 1, &cmd);
    if (r != VK_SUCCESS) {
        log_error("GPU submission failed: %s", gpu_result_string(r));
        return BN_EFAIL;
    }
    return BN_OK;
}

void gpu_label_begin(const gpu_context *ctx, VkCommandBuffer cmd, const char *name)
{
    if (!ctx->cmd_begin_label) return;
    VkDebugUtilsLabelEXT l = {.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_LABEL_EXT, .pLabelName = name};
    ctx->cmd_begin_label(cmd, &l);
}

void gpu_label_end(const gpu_context *ctx, VkCommandBuffer cmd)
{
    if (ctx->cmd_end_label) ctx->cmd_end_label(cmd);
}
