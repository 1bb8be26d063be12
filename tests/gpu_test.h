// GPU tests: a context on the default device (CI: lavapipe) with the validation layer on. Every validation
// message (warning or error) fails the test: gpu_test_finish() checks the count.
#pragma once
#include "check.h"
#include "gpu/gpu.h"

static inline void gpu_test_init(gpu_context *ctx, bool sync_validation)
{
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
