#include "app/cli.h"

#include <stdio.h>
#include <string.h>

#include "app/app.h"
#include "app/commands.h"
#include "app/render.h"
#include "core/json.h"
#include "core/util.h"
#include "image/envmap.h"

static const cli_option no_opts[] = {{NULL}};

// ---- bounce devices -----------------------------------------------------------------------------------------
static int cmd_devices(int argc, char **argv)
{
    static const cli_command c = {.name = "devices", .summary = "list the Vulkan devices and which one bounce picks", .options = no_opts};
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    gpu_print_devices(stdout);
    gpu_context ctx;
    bn_result r = app_gpu_init(&ctx, false, NULL, 0);
    if (r) return exit_code(r);
    char d[512];
    gpu_describe(&ctx, d, sizeof d);
    printf("selected: %s\n", d);
    return app_gpu_finish(&ctx, EXIT_OK);
}

// ---- bounce scenes ------------------------------------------------------------------------------------------
static int cmd_scenes(int argc, char **argv)
{
    static const cli_command c = {.name = "scenes", .summary = "list the built-in scenes", .options = no_opts};
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    for (const char *const *n = scene_builtin_names(); *n; n++)
        printf("%-14s %s%s\n", *n, scene_builtin_description(*n), strcmp(*n, SCENE_DEFAULT) ? "" : " (default)");
    return EXIT_OK;
}

// ---- bounce info SCENE --------------------------------------------------------------------------------------
static const char *const light_types[] = {"directional", "point", "spot"};

static void json_vec3(json_writer *j, const char *key, const float v[3])
{
    json_key(j, key);
    json_array_begin(j);
    for (int i = 0; i < 3; i++) json_number(j, v[i]);
    json_array_end(j);
}

// The same facts as the text, one JSON object: counts, bounds, every light and camera, the environment.
static const char *const alpha_modes[] = {"OPAQUE", "MASK", "BLEND"};

// A comma-separated list (scene_material.extensions/ignored) as a JSON array of strings.
static void json_name_list(json_writer *j, const char *key, const char *list)
{
    json_key(j, key);
    json_array_begin(j);
    while (list && *list) {
        const char *end = strchr(list, ',');
        size_t n = end ? (size_t)(end - list) : strlen(list);
        char name[128];
        snprintf(name, sizeof name, "%.*s", (int)n, list);
        json_string(j, name);
        list = end ? end + 1 + (end[1] == ' ') : NULL;
    }
    json_array_end(j);
}

// What each material uses: its textures (index, TEXCOORD set, KHR_texture_transform), alpha mode, factors of the
// optional parts, the extensions read and those ignored.
static void info_json_materials(json_writer *j, const scene *s)
{
    json_key(j, "material_list"); // "materials" is the count
    json_array_begin(j);
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        json_object_begin(j);
        json_kstring(j, "name", m->name);
        json_kstring(j, "alpha_mode", alpha_modes[m->alpha_mode]);
        if (m->alpha_mode == SCENE_ALPHA_MASK) json_knumber(j, "alpha_cutoff", m->alpha_cutoff);
        json_kbool(j, "double_sided", m->double_sided);
        json_kbool(j, "unlit", m->unlit);
        json_knumber(j, "metallic", m->metallic);
        json_knumber(j, "roughness", m->roughness);
        json_knumber(j, "emissive_strength", m->emissive_strength);
        if (m->normal_texture >= 0) json_knumber(j, "normal_scale", m->normal_scale);
        if (m->occlusion_texture >= 0) json_knumber(j, "occlusion_strength", m->occlusion_strength);
        if (m->anisotropy_strength > 0 || m->anisotropy_texture >= 0) {
            json_knumber(j, "anisotropy_strength", m->anisotropy_strength);
            json_knumber(j, "anisotropy_rotation_rad", m->anisotropy_rotation);
        }
        json_key(j, "textures");
        json_array_begin(j);
        for (int k = 0; k < SCENE_TEX_COUNT; k++) {
            int t = scene_material_texture(m, (scene_texture_slot)k);
            if (t < 0) continue;
            const scene_uv_transform *u = &m->uv[k];
            json_object_begin(j);
            json_kstring(j, "slot", scene_texture_slot_name((scene_texture_slot)k));
            json_kint(j, "texture", t);
            json_kint(j, "texcoord", u->texcoord);
            json_key(j, "transform");
            if (scene_uv_is_identity(u)) {
                json_null(j);
            } else {
                json_object_begin(j);
                json_key(j, "offset"), json_array_begin(j), json_number(j, u->offset[0]), json_number(j, u->offset[1]), json_array_end(j);
                json_knumber(j, "rotation_rad", u->rotation);
                json_key(j, "scale"), json_array_begin(j), json_number(j, u->scale[0]), json_number(j, u->scale[1]), json_array_end(j);
                json_object_end(j);
            }
            json_object_end(j);
        }
        json_array_end(j);
        json_name_list(j, "extensions", m->extensions);
        json_name_list(j, "ignored", m->ignored);
        json_object_end(j);
    }
    json_array_end(j);
    json_name_list(j, "ignored_extensions", s->ignored_extensions);
}

static void info_text_materials(const scene *s)
{
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        printf("  material %u '%s': %s", i, m->name, alpha_modes[m->alpha_mode]);
        if (m->alpha_mode == SCENE_ALPHA_MASK) printf(" (cutoff %g)", m->alpha_cutoff);
        printf("%s%s, metallic %g, roughness %g", m->double_sided ? ", double-sided" : "", m->unlit ? ", unlit" : "", m->metallic,
               m->roughness);
        if (m->emissive_strength != 1) printf(", emissive strength %g", m->emissive_strength);
        if (m->anisotropy_strength > 0 || m->anisotropy_texture >= 0)
            printf(", anisotropy %g at %g deg", m->anisotropy_strength, m->anisotropy_rotation * 57.29578f);
        printf("\n");
        for (int k = 0; k < SCENE_TEX_COUNT; k++) {
            int t = scene_material_texture(m, (scene_texture_slot)k);
            if (t < 0) continue;
            const scene_uv_transform *u = &m->uv[k];
            printf("    %s texture %d, TEXCOORD_%d", scene_texture_slot_name((scene_texture_slot)k), t, u->texcoord);
            if (k == SCENE_TEX_NORMAL) printf(", scale %g", m->normal_scale);
            if (k == SCENE_TEX_OCCLUSION) printf(", strength %g", m->occlusion_strength);
            if (!scene_uv_is_identity(u))
                printf(", transform offset (%g, %g) rotation %g rad scale (%g, %g)", u->offset[0], u->offset[1], u->rotation, u->scale[0],
                       u->scale[1]);
            printf("\n");
        }
        if (m->extensions[0]) printf("    extensions: %s\n", m->extensions);
        if (m->ignored[0]) printf("    ignored: %s\n", m->ignored);
    }
    if (s->ignored_extensions[0]) printf("  ignored extensions: %s\n", s->ignored_extensions);
}

static void info_json(const scene *s)
{
    json_writer j;
    json_begin(&j, stdout, true);
    json_object_begin(&j);
    json_kstring(&j, "scene", s->name);
    json_kint(&j, "vertices", s->vertex_count);
    json_kint(&j, "triangles", s->index_count / 3);
    json_kint(&j, "surfaces", s->surface_count);
    json_kint(&j, "materials", s->material_count);
    json_kint(&j, "textures", s->texture_count);
    json_vec3(&j, "bounds_min_m", s->bounds_min);
    json_vec3(&j, "bounds_max_m", s->bounds_max);
    json_key(&j, "lights");
    json_array_begin(&j);
    for (uint32_t i = 0; i < s->light_count; i++) {
        const scene_light *l = &s->lights[i];
        json_object_begin(&j);
        json_kstring(&j, "name", l->name);
        json_kstring(&j, "type", light_types[l->type]);
        json_knumber(&j, "intensity", l->intensity);
        json_kstring(&j, "unit", l->type == SCENE_LIGHT_DIRECTIONAL ? "lux" : "cd");
        json_vec3(&j, "color", l->color);
        if (l->type != SCENE_LIGHT_DIRECTIONAL) json_vec3(&j, "position_m", l->position);
        if (l->type != SCENE_LIGHT_POINT) json_vec3(&j, "direction", l->direction);
        if (l->type == SCENE_LIGHT_SPOT) {
            json_knumber(&j, "inner_cone_deg", l->inner_cone * 57.29578f);
            json_knumber(&j, "outer_cone_deg", l->outer_cone * 57.29578f);
        }
        json_object_end(&j);
    }
    json_array_end(&j);
    json_key(&j, "cameras");
    json_array_begin(&j);
    for (uint32_t i = 0; i < s->camera_count; i++) {
        json_object_begin(&j);
        json_kstring(&j, "name", s->cameras[i].name);
        json_kstring(&j, "type", s->cameras[i].type == SCENE_CAMERA_PERSPECTIVE ? "perspective" : "orthographic");
        json_object_end(&j);
    }
    json_array_end(&j);
    json_key(&j, "environment");
    if (s->environment[0]) json_string(&j, s->environment);
    else json_null(&j);
    json_kbool(&j, "lights_itself", scene_has_own_light(s));
    info_json_materials(&j, s);
    json_object_end(&j);
    json_end(&j);
}

static void info_text(const scene *s)
{
    printf("scene %s\n  %u vertices, %u triangles, %u surfaces, %u materials, %u textures, %u lights, %u cameras\n", s->name,
           s->vertex_count, s->index_count / 3, s->surface_count, s->material_count, s->texture_count, s->light_count,
           s->camera_count);
    printf("  bounds (%g, %g, %g) .. (%g, %g, %g) m\n", s->bounds_min[0], s->bounds_min[1], s->bounds_min[2], s->bounds_max[0],
           s->bounds_max[1], s->bounds_max[2]);
    for (uint32_t i = 0; i < s->light_count; i++) {
        const scene_light *l = &s->lights[i];
        printf("  light %u '%s': %s, %g %s, colour (%g, %g, %g)", i, l->name, light_types[l->type], l->intensity,
               l->type == SCENE_LIGHT_DIRECTIONAL ? "lux" : "cd", l->color[0], l->color[1], l->color[2]);
        if (l->type != SCENE_LIGHT_DIRECTIONAL) printf(", at (%g, %g, %g)", l->position[0], l->position[1], l->position[2]);
        if (l->type != SCENE_LIGHT_POINT) printf(", towards (%g, %g, %g)", l->direction[0], l->direction[1], l->direction[2]);
        if (l->type == SCENE_LIGHT_SPOT) printf(", cone %.1f/%.1f deg", l->inner_cone * 57.29578f, l->outer_cone * 57.29578f);
        printf("\n");
    }
    for (uint32_t i = 0; i < s->camera_count; i++)
        printf("  camera %u '%s': %s\n", i, s->cameras[i].name,
               s->cameras[i].type == SCENE_CAMERA_PERSPECTIVE ? "perspective" : "orthographic");
    if (s->environment[0]) printf("  environment: %s\n", s->environment);
    else if (!scene_has_own_light(s)) printf("  environment: none; nothing lights the scene (render uses '" APP_DEFAULT_ENV "')\n");
    info_text_materials(s);
}

static int cmd_info(int argc, char **argv)
{
    static bool json;
    static const cli_option opts[] = {{"json", NULL, "print one JSON object instead of text", OPT_FLAG, &json}, {NULL}};
    static const cli_command c = {.name = "info", .usage = "[SCENE]", .summary = "print what a scene contains",
                                  .options = opts, .max_positional = 1};
    json = false;
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    scene s;
    bn_result r = app_open_scene(npos ? pos[0] : NULL, &s);
    if (r) return exit_code(r);
    if (json) info_json(&s);
    else info_text(&s);
    scene_free(&s);
    if (fflush(stdout) != 0) {
        log_error("info: cannot write the output");
        return EXIT_FAIL;
    }
    return EXIT_OK;
}

// ---- bounce env SPEC --out FILE.exr ----------------------------------------------------------------------------
static int cmd_env(int argc, char **argv)
{
    static const char *out = NULL;
    static long width = 1024;
    static bool decompose, json;
    static const cli_option opts[] = {
        {"out", "FILE.exr", "where to write the lat-long map (required; with --decompose optional: the remainder)", OPT_STRING, &out},
        {"width", "N", "width of generated maps (height = N/2; default 1024)", OPT_INT, &width, 8, 16384},
        {"decompose", NULL, "report the map's compact bright sources (direction, solid angle, illuminance), as render --sun "
         "auto takes them out (docs/prt.md)", OPT_FLAG, &decompose},
        {"json", NULL, "with --decompose: one JSON object instead of text", OPT_FLAG, &json},
        {NULL},
    };
    static const cli_command c = {
        .name = "env", .usage = "SPEC", .summary = "write an environment map (generated or converted) as a lat-long EXR",
        .details = "SPEC: white[:V], constant:R,G,B, sky[:key=value,...], studio[:key=value,...], or a map file\n"
                   "(lat-long .exr/.hdr, or a cube map, converted). See docs/images.md for every key.",
        .options = opts, .min_positional = 1, .max_positional = 1};
    out = NULL;
    width = 1024;
    decompose = json = false;
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    if (json && !decompose) {
        log_error("env: --json applies to --decompose only");
        return EXIT_USAGE;
    }
    if (!out && !decompose) {
        log_error("env: --out FILE.exr is required");
        return EXIT_USAGE;
    }
    image img; // the input first: a missing map is reported as missing, whatever exists at --out
    bn_result r = envmap_open(pos[0], (uint32_t)width, &img);
    if (r) return exit_code(r);
    if (out) r = out_file_not_input(out, pos[0]);
    if (!r && decompose) r = cmd_env_decompose(&img, json, out, g_cli.force);
    else if (!r) r = exr_write(out, &img, IMAGE_PIXEL_FLOAT, g_cli.force);
    image_free(&img);
    return exit_code(r);
}

// ---- bounce export-scene NAME --out FILE.gltf ------------------------------------------------------------------
static int cmd_export_scene(int argc, char **argv)
{
    static const char *out = NULL;
    static const cli_option opts[] = {{"out", "FILE.gltf", "where to write the scene (required)", OPT_STRING, &out}, {NULL}};
    static const cli_command c = {.name = "export-scene", .usage = "SCENE",
                                  .summary = "write a scene (e.g. a built-in one) as glTF 2.0 with an embedded buffer",
                                  .options = opts, .min_positional = 1, .max_positional = 1};
    out = NULL;
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    if (!out) {
        log_error("export-scene: --out FILE.gltf is required");
        return EXIT_USAGE;
    }
    scene s;
    bn_result r = app_open_scene(pos[0], &s);
    if (r) return exit_code(r);
    if (!(r = out_file_not_input(out, pos[0]))) r = scene_write_gltf(&s, out, g_cli.force);
    scene_free(&s);
    return exit_code(r);
}

typedef struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} command;

// Every command, listed once (dispatch and `bounce --help`).
static const command commands[] = {
    {"render", cmd_render, "render a scene offscreen to EXR + PNG"},
#ifdef BOUNCE_HAVE_VIEWER
    {"view", cmd_view, "open the interactive viewer (GLFW window)"},
#endif
    {"scenes", cmd_scenes, "list the built-in scenes"},
    {"info", cmd_info, "print what a scene contains"},
    {"env", cmd_env, "write a generated or converted environment map"},
    {"sh", cmd_sh, "project an environment map onto spherical harmonics (GPU)"},
    {"bake", cmd_bake, "precompute the PRT transport of a scene into a cache"},
    {"diff", cmd_diff, "error metrics of an image against a reference (RMSE, relMSE, PSNR, heatmap)"},
    {"export-scene", cmd_export_scene, "write a scene as glTF"},
    {"devices", cmd_devices, "list Vulkan devices"},
    {"project", cmd_project, "project an environment map onto sh, haar, zh, sg or pc and measure it (CPU)"},
};

static void usage(FILE *f)
{
    fprintf(f, "bounce %s: real-time global illumination (PRT and reflective shadow maps) on Vulkan\n\n"
               "usage: bounce COMMAND [options] [arguments]\n\ncommands:\n", BOUNCE_VERSION);
    for (size_t i = 0; i < sizeof commands / sizeof *commands; i++) fprintf(f, "  %-14s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\n`bounce COMMAND --help` lists every option of a command. Exit codes: 0 ok, 1 failure, 2 bad input or\n"
               "usage, 3 Vulkan validation messages. Documentation: README.md and docs/.\n");
}

int cli_main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return EXIT_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return EXIT_OK;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("bounce %s\n", BOUNCE_VERSION);
        return EXIT_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof *commands; i++)
        if (!strcmp(argv[1], commands[i].name)) return commands[i].run(argc - 2, argv + 2);
#ifndef BOUNCE_HAVE_VIEWER
    if (!strcmp(argv[1], "view")) {
        log_error("view: this bounce was built without the viewer (cmake -DBOUNCE_VIEWER=OFF); use bounce render");
        return EXIT_USAGE;
    }
#endif
    log_error("unknown command '%s' (see bounce --help)", argv[1]);
    return EXIT_USAGE;
}
