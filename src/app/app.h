// What the commands share: GPU start-up with the common options, scene and environment loading, outputs.
#pragma once
#include "app/options.h"
#include "gpu/gpu.h"
#include "image/image.h"
#include "scene/scene.h"

// Exit codes of every command.
enum { EXIT_OK = 0, EXIT_FAIL = 1, EXIT_USAGE = 2, EXIT_VALIDATION = 3 };
static inline int exit_code(bn_result r) { return r == BN_OK ? EXIT_OK : r == BN_EINPUT ? EXIT_USAGE : EXIT_FAIL; }

// Device from --device, validation from --validate / BOUNCE_VALIDATE; prints the device with --verbose.
bn_result app_gpu_init(gpu_context *ctx, bool present, const char *const *exts, uint32_t ext_count);
// Finishes the context; returns EXIT_VALIDATION when the validation layer reported anything, else `code`.
int app_gpu_finish(gpu_context *ctx, int code);

// Opens SCENE (file or built-in name) and its environment: env_spec (--env) wins over the scene's own;
// env_width is the width of generated maps. env->px is NULL when there is no environment. A scene with neither
// (no --env, none of its own) that nothing lights (scene_has_own_light) gets APP_DEFAULT_ENV, said once on
// stderr; "none" asks for no environment explicitly (black where nothing else lights the scene).
#define APP_DEFAULT_ENV "studio"
bn_result app_open_scene(const char *arg, scene *s);
bn_result app_open_env(const scene *s, const char *env_spec, uint32_t env_width, image *env, char *spec_out, size_t cap);

// Writes an HDR render: FILE.exr (float or half) with the main RGBA layer and any extra layers (AOVs such as
// "direct", "indirect", "variance"), plus FILE.png next to it (the preview of the main layer): both or neither.
bn_result app_write_outputs(const char *exr_path, const image *img, const exr_layer *aovs, int aov_count, bool half,
                            float exposure_ev);
// Refuses early (before rendering) when the outputs exist without --force, their folder is missing or takes no
// files, or one of them is one of the command's inputs.
bn_result app_check_outputs(const char *exr_path, const char *const *inputs, int input_count);
