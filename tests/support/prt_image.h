// One PRT frame for the SH PRT tests (test_prt_accuracy.c, test_prt_select.c): the transport d relit by env's
// projection at `order` and drawn with `shading` through cam into *out (RGBA float at the camera's size), every
// step CHECKed. Header-only (static inline) because it CHECKs, and check.h's counters belong to the test's own
// translation unit.
#pragma once
#include "check.h"
#include "passes/prt_render.h"

static inline void prt_test_image(gpu_context *ctx, const scene *sc, const image *env, const render_camera *cam, const prt_data *d,
                                  int order, prt_shading shading, image *out)
{
    gpu_scene gs;
    gpu_environment genv;
    prt_renderer r;
    CHECK(gpu_scene_create(ctx, sc, &gs) == BN_OK);
    CHECK(gpu_environment_create(ctx, env, 1.0f, &genv) == BN_OK);
    sh_coeffs light;
    CHECK(prt_lighting_project(ctx, &genv, order, &light) == BN_OK);
    CHECK(prt_renderer_create(ctx, d, &(prt_render_settings){.width = cam->width, .height = cam->height, .shading = shading,
                                                            .order = order, .timer_slots = 1}, &r) == BN_OK);
    prt_renderer_set_lighting(&r, &light);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "test.prt_image");
    gpu_timer_frame_begin(ctx, &r.timer, cmd);
    prt_record(ctx, cmd, &r, &gs, &genv, cam);
    CHECK(gpu_cmd_submit_wait(ctx, cmd, NULL) == BN_OK);
    CHECK(image_alloc(out, cam->width, cam->height, "prt") == BN_OK);
    CHECK(gpu_image_readback(ctx, &r.hdr, 0, out->px, (size_t)cam->width * cam->height * 16) == BN_OK);
    prt_renderer_destroy(ctx, &r);
    gpu_environment_destroy(ctx, &genv);
    gpu_scene_destroy(ctx, &gs);
}
