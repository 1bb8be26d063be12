#include "app/app.h"

#include <string.h>

#include "core/util.h"
#include "image/envmap.h"

bn_result app_gpu_init(gpu_context *ctx, bool present, const char *const *exts, uint32_t ext_count)
{
    gpu_context_desc d = {.app_name = "bounce",
                          .validate = g_cli.validate,
                          .device = g_cli.device,
                          .instance_extensions = exts,
                          .instance_extension_count = ext_count,
                          .present = present};
    return gpu_context_init(ctx, &d);
}

int app_gpu_finish(gpu_context *ctx, int code)
{
    gpu_context_finish(ctx);
    if (ctx->validation_messages) {
        log_error("the Vulkan validation layer reported %u message%s", ctx->validation_messages,
                  ctx->validation_messages == 1 ? "" : "s");
        return EXIT_VALIDATION;
    }
    return code;
}

bn_result app_open_scene(const char *arg, scene *s)
{
    scene_load_opts o = {.verbose = g_cli.verbose};
    return scene_open(arg, &o, s);
}

bn_result app_open_env(const scene *s, const char *env_spec, uint32_t env_width, image *env, char *spec_out, size_t cap)
{
    static bool said_default; // the viewer reopens the first map when cycling back to it: say it once per run
    memset(env, 0, sizeof *env);
    const char *spec = env_spec && *env_spec ? env_spec : s->environment;
    // A scene that nothing lights (no light, no emission, no environment given) would render black: it gets the
    // default environment instead, said once on stderr. "none" (--env or the scene's own) keeps it black.
    if ((!spec || !*spec) && !scene_has_own_light(s)) {
        spec = APP_DEFAULT_ENV;
        if (!said_default)
            log_info("%s has no light and no environment: lit by the default environment '" APP_DEFAULT_ENV
                     "' (--env none for none)", s->name);
        said_default = true;
    }
    if (spec_out) snprintf(spec_out, cap, "%s", spec ? spec : "");
    if (!spec || !*spec || !strcmp(spec, "none")) return BN_OK;
    return envmap_open(spec, env_width, env);
}

bn_result app_check_outputs(const char *exr_path, const char *const *inputs, int input_count)
{
    if (!path_has_extension(exr_path, ".exr")) {
        log_error("%s: the output must be an .exr file", exr_path);
        return BN_EINPUT;
    }
    char png[4096];
    path_replace_extension(exr_path, ".png", png, sizeof png);
    bn_result r = BN_OK;
    for (int i = 0; i < input_count && !r; i++)
        if (!(r = out_file_not_input(exr_path, inputs[i]))) r = out_file_not_input(png, inputs[i]);
    if (!r) r = out_file_check(exr_path, g_cli.force);
    return r ? r : out_file_check(png, g_cli.force);
}

bn_result app_write_outputs(const char *exr_path, const image *img, const exr_layer *aovs, int aov_count, bool half,
                            float exposure_ev)
{
    char png[4096];
    path_replace_extension(exr_path, ".png", png, sizeof png);
    exr_layer layers[16] = {{.name = "", .channels = 4, .data = img->px}};
    int n = 1;
    for (int i = 0; i < aov_count && n < 16; i++) layers[n++] = aovs[i];
    // One set: both files are written under temporary names first, then renamed together (out_file_commit_set), so
    // a failure of either (a full disk) leaves neither.
    out_file set[2];
    bn_result r = out_file_begin(&set[0], exr_path, g_cli.force);
    if (r) return r;
    if ((r = out_file_begin(&set[1], png, g_cli.force))) {
        out_file_abort(&set[0]);
        return r;
    }
    r = exr_write_layers(set[0].tmp_path, img->width, img->height, layers, n, half ? IMAGE_PIXEL_HALF : IMAGE_PIXEL_FLOAT, true);
    if (!r) r = png_write_preview(set[1].tmp_path, img, exposure_ev, true);
    if (r) {
        out_file_abort(&set[0]);
        out_file_abort(&set[1]);
        return r;
    }
    if (!(r = out_file_commit_set(set, 2))) log_verbose("wrote %s and %s", exr_path, png);
    return r;
}
