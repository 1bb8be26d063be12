// The Vulkan layer on the default device with validation AND synchronization validation: buffers, images,
// compute and graphics pipelines, push descriptors, specialization constants, timers, the shader table.
#include <math.h>

#include "gpu_test.h"
#include "image/image.h"
#include "shaders_gen.h"

static gpu_shader shader(shader_id id) { return (gpu_shader){shader_blobs[id].name, shader_blobs[id].code, shader_blobs[id].size}; }

static void test_shader_table(void)
{
    // Every embedded module is SPIR-V (magic number) and named after its source file.
    for (int i = 0; i < SHADER_COUNT; i++) {
        CHECK(shader_blobs[i].size >= 20 && shader_blobs[i].size % 4 == 0, "%s", shader_blobs[i].name);
        CHECK(shader_blobs[i].code[0] == 0x07230203u, "%s: SPIR-V magic", shader_blobs[i].name);
    }
    CHECK(!strcmp(shader_blobs[SHADER_test_saxpy_comp].name, "test_saxpy.comp"));
    CHECK(!strcmp(shader_blobs[SHADER_fullscreen_vert].name, "fullscreen.vert"));
}

static void test_buffers_and_compute(gpu_context *ctx)
{
    enum { N = 1000 };
    float x[N], y[N], out[N];
    for (int i = 0; i < N; i++) x[i] = (float)i, y[i] = 0.5f * (float)i;
    gpu_buffer bx, by;
    CHECK(gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "test.x", .size = sizeof x, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &bx) == BN_OK);
    CHECK(gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "test.y", .size = sizeof y, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &by) == BN_OK);
    CHECK(gpu_buffer_upload(ctx, &bx, 0, x, sizeof x) == BN_OK);
    CHECK(gpu_buffer_upload(ctx, &by, 0, y, sizeof y) == BN_OK);
    float offset = 0.25f;
    uint32_t spec[1];
    memcpy(spec, &offset, 4);
    gpu_pipeline p;
    gpu_binding b[] = {{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    CHECK(gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "test.saxpy", .shader = shader(SHADER_test_saxpy_comp),
                                                               .bindings = b, .binding_count = 2, .push_size = 8,
                                                               .spec = spec, .spec_count = 1}, &p) == BN_OK);
    const char *names[] = {"saxpy"};
    gpu_timer timer;
    CHECK(gpu_timer_create(ctx, &(gpu_timer_desc){.name = "test.timer", .scope_names = names, .scope_count = 1}, &timer) == BN_OK);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "test.saxpy");
    gpu_timer_frame_begin(ctx, &timer, cmd);
    struct { float a; uint32_t n; } push = {2.0f, N};
    // Two dispatches on the same y: the barrier between them is what synchronization validation checks.
    gpu_timer_begin(ctx, &timer, cmd, 0);
    for (int rep = 0; rep < 2; rep++) {
        if (rep) gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
        gpu_bind(ctx, cmd, &p, (gpu_descriptor[]){{.binding = 0, .buffer = &bx}, {.binding = 1, .buffer = &by}}, 2);
        gpu_push_constants(cmd, &p, &push, sizeof push);
        vkCmdDispatch(cmd, gpu_groups(N, 64), 1, 1);
    }
    gpu_timer_end(ctx, &timer, cmd, 0);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    double wall_ms = -1;
    CHECK(gpu_cmd_submit_wait(ctx, cmd, &wall_ms) == BN_OK);
    CHECK(wall_ms >= 0);
    gpu_timer_collect(ctx, &timer);
    CHECK(isfinite(gpu_timer_ms(&timer, 0)) && gpu_timer_ms(&timer, 0) >= 0, "timer %.3f ms", gpu_timer_ms(&timer, 0));
    CHECK(gpu_buffer_readback(ctx, &by, 0, out, sizeof out) == BN_OK);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        float want = y[i];
        for (int rep = 0; rep < 2; rep++) want = 2.0f * x[i] + want + offset;
        bad += fabsf(out[i] - want) > 1e-6f * fabsf(want);
    }
    CHECK(bad == 0, "%d wrong elements", bad);
    gpu_timer_destroy(ctx, &timer);
    gpu_pipeline_destroy(ctx, &p);
    gpu_buffer_destroy(ctx, &bx);
    gpu_buffer_destroy(ctx, &by);
}

static void test_images_and_graphics(gpu_context *ctx)
{
    // Upload an HDR image, run the display pass (full-screen triangle + tonemap.frag) into an RGBA8 target,
    // read it back and compare with the CPU tone curve tonemap_pixel().
    enum { W = 37, H = 23 };
    float *hdr = bn_xcalloc(W * H * 4, sizeof(float));
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            float *p = hdr + 4 * (y * W + x);
            p[0] = 0.01f * (float)x * (float)x, p[1] = 0.1f * (float)y, p[2] = (x + y) % 7 == 0 ? 100.0f : 0.02f, p[3] = 1;
        }
    gpu_image src, dst;
    CHECK(gpu_image_create(ctx, &(gpu_image_desc){.name = "test.hdr", .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = W, .height = H,
                                                  .usage = VK_IMAGE_USAGE_SAMPLED_BIT}, &src) == BN_OK);
    CHECK(gpu_image_create(ctx, &(gpu_image_desc){.name = "test.ldr", .format = VK_FORMAT_R8G8B8A8_UNORM, .width = W, .height = H,
                                                  .usage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT}, &dst) == BN_OK);
    CHECK(gpu_image_upload(ctx, &src, 0, hdr, W * H * 16) == BN_OK);
    float readback[W * H * 4];
    CHECK(gpu_image_readback(ctx, &src, 0, readback, sizeof readback) == BN_OK);
    CHECK(memcmp(readback, hdr, sizeof readback) == 0, "float image round trip");

    VkSampler sampler;
    CHECK(gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "test.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &sampler) == BN_OK);
    VkFormat fmt = VK_FORMAT_R8G8B8A8_UNORM;
    gpu_pipeline p;
    gpu_binding b[] = {{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    CHECK(gpu_graphics_pipeline_create(ctx, &(gpu_graphics_desc){.name = "test.tonemap", .vert = shader(SHADER_fullscreen_vert),
                                                                 .frag = shader(SHADER_tonemap_frag), .bindings = b, .binding_count = 1,
                                                                 .push_size = 16, .color_formats = &fmt, .color_count = 1}, &p) == BN_OK);
    float ev = 0.5f;
    struct { float ev; uint32_t mode, srgb_target, pad; } push = {ev, 0, 0, 0};
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "test.tonemap");
    gpu_image_to_sampled(ctx, cmd, &src);
    gpu_render_begin(ctx, cmd, &(gpu_render_desc){.color = {&dst}, .color_count = 1, .clear = true});
    gpu_bind(ctx, cmd, &p, (gpu_descriptor[]){{.binding = 0, .image = &src, .sampler = sampler}}, 1);
    gpu_push_constants(cmd, &p, &push, sizeof push);
    vkCmdDraw(cmd, 3, 1, 0, 0);
    gpu_render_end(cmd);
    CHECK(gpu_cmd_submit_wait(ctx, cmd, NULL) == BN_OK);
    uint8_t ldr[W * H * 4];
    CHECK(gpu_image_readback(ctx, &dst, 0, ldr, sizeof ldr) == BN_OK);
    int worst = 0;
    for (int i = 0; i < W * H; i++) {
        uint8_t want[3];
        tonemap_pixel(hdr + 4 * i, ev, want);
        for (int c = 0; c < 3; c++) {
            int d = abs((int)ldr[4 * i + c] - (int)want[c]);
            if (d > worst) worst = d;
        }
    }
    // UNORM conversion rounds to nearest; the CPU rounds too, float differences may flip one step.
    CHECK(worst <= 1, "GPU tone curve differs from tonemap_pixel by %d/255", worst);
    gpu_pipeline_destroy(ctx, &p);
    gpu_sampler_destroy(ctx, sampler);
    gpu_image_destroy(ctx, &src);
    gpu_image_destroy(ctx, &dst);
    free(hdr);
}

static void test_limits(gpu_context *ctx)
{
    // Absurd sizes are refused with one error line, not passed to the driver.
    int before = log_error_count();
    gpu_image img;
    CHECK(gpu_image_create(ctx, &(gpu_image_desc){.name = "test.huge", .format = VK_FORMAT_R8G8B8A8_UNORM, .width = 1u << 20,
                                                  .height = 4, .usage = VK_IMAGE_USAGE_SAMPLED_BIT}, &img) == BN_EINPUT);
    CHECK(log_error_count() == before + 1);
}

static void test_initial_data(gpu_context *ctx)
{
    // Description structs carry the initial contents (as sokol's do): a buffer, and an image of two layers.
    enum { N = 300, W = 5, H = 3 };
    uint32_t words[N], back[N];
    for (int i = 0; i < N; i++) words[i] = 0x9e3779b9u * (uint32_t)(i + 1);
    gpu_buffer buf;
    CHECK(gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "test.initial", .size = sizeof words, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                    .data = words}, &buf) == BN_OK);
    CHECK(gpu_buffer_readback(ctx, &buf, 0, back, sizeof back) == BN_OK && !memcmp(back, words, sizeof words), "buffer initial data");
    gpu_buffer_destroy(ctx, &buf);
    float texels[2 * W * H * 4], layer[W * H * 4];
    for (int i = 0; i < 2 * W * H * 4; i++) texels[i] = 0.25f * (float)i - 3.0f;
    gpu_image img;
    CHECK(gpu_image_create(ctx, &(gpu_image_desc){.name = "test.initial_layers", .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = W,
                                                  .height = H, .layers = 2, .usage = VK_IMAGE_USAGE_SAMPLED_BIT, .data = texels}, &img) == BN_OK);
    CHECK(img.layout == VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    for (uint32_t l = 0; l < 2; l++) {
        CHECK(gpu_image_readback(ctx, &img, l, layer, sizeof layer) == BN_OK);
        CHECK(!memcmp(layer, texels + l * W * H * 4, sizeof layer), "image initial data, layer %u", l);
    }
    gpu_image_destroy(ctx, &img);
}

static void test_barrier_batches(gpu_context *ctx)
{
    // A batch records what it gathered in one barrier; a transition from a read to a read it covers is left out.
    gpu_image a, b;
    gpu_image_desc d = {.name = "test.batch_a", .format = VK_FORMAT_R8G8B8A8_UNORM, .width = 8, .height = 8,
                        .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT};
    CHECK(gpu_image_create(ctx, &d, &a) == BN_OK);
    d.name = "test.batch_b";
    CHECK(gpu_image_create(ctx, &d, &b) == BN_OK);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "test.batch");
    gpu_barriers bar = {0};
    gpu_barriers_storage(&bar, &a);
    gpu_barriers_sampled(&bar, &b);
    CHECK(bar.image_count == 2);
    gpu_barriers_record(cmd, &bar);
    CHECK(bar.image_count == 0 && a.layout == VK_IMAGE_LAYOUT_GENERAL && b.layout == VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    gpu_barriers_sampled(&bar, &b); // sampled -> sampled: nothing to order
    CHECK(bar.image_count == 0, "no-op read-to-read transition emitted");
    gpu_barriers_image(&bar, &b, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT,
                       VK_ACCESS_2_SHADER_SAMPLED_READ_BIT); // a stage the last transition did not cover: kept
    gpu_barriers_sampled(&bar, &a);                            // storage (a write) -> sampled: kept
    CHECK(bar.image_count == 2);
    gpu_barriers_record(cmd, &bar);
    CHECK(gpu_cmd_submit_wait(ctx, cmd, NULL) == BN_OK);
    gpu_image_destroy(ctx, &a);
    gpu_image_destroy(ctx, &b);
}

static void test_out_of_memory(gpu_context *ctx)
{
    // More than the device has is a logged error (BN_EFAIL), not an abort, and nothing is left allocated: a buffer
    // larger than its memory heap (refused before vkAllocateMemory), and an image at the largest size the device
    // allows per side in the widest format bounce uses when that exceeds one allocation.
    VkDeviceSize heap = 0;
    for (uint32_t i = 0; i < ctx->memory.memoryHeapCount; i++)
        if (ctx->memory.memoryHeaps[i].size > heap) heap = ctx->memory.memoryHeaps[i].size;
    printf("largest heap %.1f GiB, maxMemoryAllocationSize %.1f GiB, maxImageDimension2D %u\n", heap / 1073741824.0,
           ctx->max_allocation / 1073741824.0, ctx->props.limits.maxImageDimension2D);
    int before = log_error_count();
    gpu_buffer buf;
    CHECK(gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "test.too_big", .size = heap + (64u << 20),
                                                    .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &buf) == BN_EFAIL);
    CHECK(log_error_count() == before + 1 && !buf.buffer && !buf.memory);
    uint32_t side = ctx->props.limits.maxImageDimension2D;
    if ((VkDeviceSize)side * side * 16 > ctx->max_allocation) {
        gpu_image img;
        before = log_error_count();
        CHECK(gpu_image_create(ctx, &(gpu_image_desc){.name = "test.too_big_image", .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = side,
                                                      .height = side, .usage = VK_IMAGE_USAGE_SAMPLED_BIT}, &img) == BN_EFAIL);
        CHECK(log_error_count() == before + 1 && !img.image && !img.memory);
    }
}

// The context's memo of compute pipelines (gpu/pipeline.c): the same description gives the same pipeline, another
// specialisation or name another one; destroying one holder leaves the pipeline to the others (and to the context).
static bool saxpy_once(gpu_context *ctx, const gpu_pipeline *p, float offset)
{
    enum { N = 256 };
    float x[N], y[N], out[N];
    for (int i = 0; i < N; i++) x[i] = (float)i, y[i] = 1;
    gpu_buffer bx, by;
    bool ok = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "memo.x", .size = sizeof x, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = x}, &bx) == BN_OK &&
              gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "memo.y", .size = sizeof y, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = y}, &by) == BN_OK;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "test.memo");
    struct { float a; uint32_t n; } push = {3.0f, N};
    gpu_bind(ctx, cmd, p, (gpu_descriptor[]){{.binding = 0, .buffer = &bx}, {.binding = 1, .buffer = &by}}, 2);
    gpu_push_constants(cmd, p, &push, sizeof push);
    vkCmdDispatch(cmd, gpu_groups(N, 64), 1, 1);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    ok = ok && gpu_cmd_submit_wait(ctx, cmd, NULL) == BN_OK && gpu_buffer_readback(ctx, &by, 0, out, sizeof out) == BN_OK;
    for (int i = 0; ok && i < N; i++) ok = fabsf(out[i] - (3.0f * x[i] + 1 + offset)) <= 1e-6f * (3.0f * x[i] + 1 + offset);
    gpu_buffer_destroy(ctx, &bx);
    gpu_buffer_destroy(ctx, &by);
    return ok;
}

static void test_pipeline_memo(gpu_context *ctx)
{
    const float offsets[2] = {0.25f, 0.5f};
    uint32_t spec[2];
    memcpy(&spec[0], &offsets[0], 4), memcpy(&spec[1], &offsets[1], 4);
    gpu_binding b[] = {{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    gpu_compute_desc d = {.name = "test.memo", .shader = shader(SHADER_test_saxpy_comp), .bindings = b, .binding_count = 2, .push_size = 8,
                          .spec = &spec[0], .spec_count = 1};
    gpu_pipeline p[4];
    uint32_t before = ctx->memo_count;
    CHECK(gpu_compute_pipeline_create(ctx, &d, &p[0]) == BN_OK && gpu_compute_pipeline_create(ctx, &d, &p[1]) == BN_OK);
    CHECK(p[0].pipeline == p[1].pipeline && p[0].layout == p[1].layout && p[1].memo, "the same description: one pipeline");
    d.spec = &spec[1];
    CHECK(gpu_compute_pipeline_create(ctx, &d, &p[2]) == BN_OK);
    d.name = "test.memo.other";
    CHECK(gpu_compute_pipeline_create(ctx, &d, &p[3]) == BN_OK);
    CHECK(p[2].pipeline != p[0].pipeline && p[3].pipeline != p[2].pipeline, "another specialisation or name: another pipeline");
    CHECK(ctx->memo_count == before + 3, "memo entries %u -> %u", before, ctx->memo_count);
    gpu_pipeline_destroy(ctx, &p[0]);
    CHECK(saxpy_once(ctx, &p[1], offsets[0]), "the pipeline outlives one holder's destroy");
    CHECK(saxpy_once(ctx, &p[2], offsets[1]), "the other specialisation's constant");
    for (int i = 1; i < 4; i++) gpu_pipeline_destroy(ctx, &p[i]);
}

int main(void)
{
    test_shader_table();
    gpu_context ctx;
    gpu_test_init(&ctx, true);
    test_buffers_and_compute(&ctx);
    test_pipeline_memo(&ctx);
    test_images_and_graphics(&ctx);
    test_limits(&ctx);
    test_initial_data(&ctx);
    test_barrier_batches(&ctx);
    test_out_of_memory(&ctx);
    gpu_test_finish(&ctx);
    return check_report();
}
