#include "passes/environment.h"

#include <stdatomic.h>
#include <string.h>

#include "passes/sh_project.h"
#include "sh/sh.h"

static atomic_uint_fast64_t environment_generations;

void gpu_environment_touch(gpu_environment *env) { env->generation = atomic_fetch_add(&environment_generations, 1) + 1; }

bn_result gpu_environment_create(gpu_context *ctx, const image *img, float scale, gpu_environment *env)
{
    memset(env, 0, sizeof *env);
    static const float black[4] = {0, 0, 0, 1};
    uint32_t w = img ? img->width : 1, h = img ? img->height : 1;
    bn_result r = gpu_image_create(ctx, &(gpu_image_desc){.name = "environment.latlong", .format = VK_FORMAT_R32G32B32A32_SFLOAT,
                                                          .width = w, .height = h, .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT,
                                                          .data = img ? (const void *)img->px : black}, &env->latlong);
    if (!r) r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "environment.sampler", .filter = VK_FILTER_LINEAR,
                                                            .address = VK_SAMPLER_ADDRESS_MODE_REPEAT,
                                                            .address_v = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &env->sampler);
    if (r) {
        gpu_environment_destroy(ctx, env);
        return r;
    }
    env->present = img != NULL;
    env->scale = scale;
    gpu_environment_touch(env);
    if (img) {
        // The order-3 projection of the uploaded texture on the GPU (passes/sh_project.h: double precision where the
        // device has shaderFloat64, equal to sh_project_latlong_d to rounding; float otherwise).
        sh_coeffs c;
        sh_gpu_projector proj;
        if (!(r = sh_gpu_projector_create(ctx, SH_GPU_AUTO, &proj))) {
            r = sh_gpu_project(ctx, &proj, SH_GPU_LATLONG, &env->latlong, 3, "environment", &c, NULL);
            sh_gpu_projector_destroy(ctx, &proj);
        }
        if (r) {
            gpu_environment_destroy(ctx, env);
            return r;
        }
        sh_irradiance(&c, &c);
        for (int i = 0; i < 9; i++)
            for (int k = 0; k < 3; k++) env->sh_irradiance_map[i][k] = (float)(c.c[i][k] * scale);
    }
    const double identity[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    gpu_environment_rotate(env, identity);
    return BN_OK;
}

void gpu_environment_rotate(gpu_environment *env, const double rotation[3][3])
{
    memcpy(env->rotation, rotation, sizeof env->rotation);
    sh_coeffs c;
    sh_coeffs_zero(&c, 3);
    for (int i = 0; i < 9; i++)
        for (int k = 0; k < 3; k++) c.c[i][k] = env->sh_irradiance_map[i][k];
    sh_rotation rot;
    sh_rotation_init(&rot, 3, rotation);
    sh_rotation_apply(&rot, &c, &c);
    for (int i = 0; i < 9; i++)
        for (int k = 0; k < 3; k++) env->sh_irradiance[i][k] = (float)c.c[i][k];
}

void gpu_environment_destroy(gpu_context *ctx, gpu_environment *env)
{
    gpu_image_destroy(ctx, &env->latlong);
    gpu_sampler_destroy(ctx, env->sampler);
    memset(env, 0, sizeof *env);
}
