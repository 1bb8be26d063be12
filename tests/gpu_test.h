// GPU tests: a context on the default device (CI: lavapipe) with the validation layer on. Every validation
// message (warning or error) fails the test: gpu_test_finish() checks the count.
#pragma once
#include <dlfcn.h>

#include "check.h"
#include "gpu/gpu.h"

// Under AddressSanitizer, keep the validation layer loaded for the whole process: the loader unloads it at
// vkDestroyInstance, and LeakSanitizer could then neither attribute nor suppress the layer's own leaks
// (synchronization validation keeps state it never frees). RTLD_LOCAL: no symbol of ours is interposed.
static inline void gpu_test_pin_layer(void)
{
#if defined(__SANITIZE_ADDRESS__)
    dlopen("libVkLayer_khronos_validation.so", RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
#endif
}

static inline void gpu_test_init(gpu_context *ctx, bool sync_validation)
{
    gpu_test_pin_layer();
    gpu_context_desc d = {.app_name = "bounce-test", .validate = true, .sync_validation = sync_validation,
                          .no_pipeline_cache_file = true};
    if (gpu_context_init(ctx, &d) != BN_OK) {
        fprintf(stderr, "FAILED: no Vulkan device with validation (install mesa-vulkan-drivers, vulkan-validationlayers)\n");
        exit(1);
    }
    char desc[512];
    gpu_describe(ctx, desc, sizeof desc);
    printf("device: %s%s\n", desc, sync_validation ? " (validation + synchronization validation)" : " (validation)");
}

static inline void gpu_test_finish(gpu_context *ctx)
{
    gpu_context_finish(ctx);
    CHECK(ctx->validation_messages == 0, "%u Vulkan validation messages", ctx->validation_messages);
}
