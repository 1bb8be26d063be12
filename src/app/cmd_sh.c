// bounce sh MAP: the SH coefficients of an environment map, projected on the GPU (passes/sh_project.h), with the
// window, rotation and ringing figures of the CPU module (sh/sh.h). docs/sh.md "bounce sh" describes the output.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "app/app.h"
#include "app/commands.h"
#include "core/json.h"
#include "core/util.h"
#include "image/envmap.h"
#include "passes/sh_project.h"

static long opt_order;
static const char *opt_window, *opt_reconstruct;
static double opt_rotate[3];
static bool opt_irradiance, opt_json, opt_rotate_set;

static const cli_option sh_opts[] = {
    {"order", "L", "bands L = 1..10 (L^2 coefficients; default 3)", OPT_INT, &opt_order, 1, SH_MAX_ORDER},
    {"window", "W", "none, hann[:w], lanczos[:w], sloan[:lambda] or auto[:sloan|hann|lanczos] (default none); auto picks "
                    "the weakest window of the family whose reconstruction is non-negative", OPT_STRING, &opt_window},
    {"rotate", "YAW,PITCH,ROLL", "rotate the lighting, degrees: roll about +Z, then pitch about +X, then yaw about +Y",
     OPT_FLOAT3, opt_rotate, 0, 0, NULL, &opt_rotate_set},
    {"irradiance", NULL, "print irradiance coefficients E_lm = A_l L_lm (and reconstruct irradiance)", OPT_FLAG, &opt_irradiance},
    {"reconstruct", "OUT.exr", "write the (windowed, rotated) expansion as a lat-long EXR of the map's size", OPT_STRING, &opt_reconstruct},
    {"json", NULL, "print one JSON object instead of text", OPT_FLAG, &opt_json},
    {NULL},
};

static const cli_command sh_cmd = {
    .name = "sh",
    .usage = "MAP",
    .summary = "project an environment map onto spherical harmonics on the GPU",
    .details = "MAP: a lat-long .exr/.hdr, a cube map (folder of faces, OpenEXR envmap cube, 4:3 or 3:4 cross; projected\n"
               "face by face), or white[:V], constant:R,G,B, sky[:...], studio[:...] (512x256). Coefficients are in index\n"
               "order l(l+1)+m, real SH without the Condon-Shortley phase, of radiance unless --irradiance. Ringing figures\n"
               "(minimum, negative fraction, L2 error against the map) are those of the windowed radiance expansion.",
    .options = sh_opts,
    .min_positional = 1,
    .max_positional = 1,
};

typedef struct window_choice {
    sh_window w;
    bool is_auto, auto_ok;
    sh_window_kind family;
    sh_auto_window_info info;
} window_choice;

static bool parse_window(const char *s, window_choice *out)
{
    memset(out, 0, sizeof *out);
    if (!s) return true;
    if (!strcmp(s, "auto") || !strncmp(s, "auto:", 5)) {
        const char *f = s[4] ? s + 5 : "sloan";
        out->is_auto = true;
        if (!strcmp(f, "sloan")) out->family = SH_WINDOW_SLOAN;
        else if (!strcmp(f, "hann")) out->family = SH_WINDOW_HANN;
        else if (!strcmp(f, "lanczos")) out->family = SH_WINDOW_LANCZOS;
        else return false;
        return true;
    }
    return sh_window_parse(s, &out->w);
}

// The texels of a cube map (six N x N faces stacked) as a stream for sh_ringing_stream.
static void cube_texels(void *user, uint64_t first, uint32_t count, sh_texel *out)
{
    const cubemap *c = user;
    const uint32_t n = c->size;
    for (uint32_t i = 0; i < count; i++) {
        uint64_t k = first + i;
        uint32_t x = (uint32_t)(k % n), y = (uint32_t)(k / n);
        cubemap_texel_dir_d(n, (int)(y / n), x, y % n, out[i].dir);
        out[i].solid_angle_sr = cubemap_texel_solid_angle_sr(n, x, y % n);
        const float *p = image_at(&c->faces, x, y);
        out[i].rgb[0] = p[0], out[i].rgb[1] = p[1], out[i].rgb[2] = p[2];
    }
}

static void json_rgb(json_writer *j, const double v[3])
{
    json_array_begin(j);
    for (int ch = 0; ch < 3; ch++) json_number(j, v[ch]);
    json_array_end(j);
}

// Everything `bounce sh` prints: the map, the projection, the window, the ringing figures and the timings.
typedef struct sh_run {
    const char *map_name;
    sh_gpu_map map;
    bool cube, use_double;
    uint32_t w, h;
    int order;
    window_choice win;
    sh_coeffs c, e;            // radiance (windowed, rotated) and irradiance
    sh_ringing ring;
    double e_min[3], e_dir[3][3];
    sh_gpu_timing timing;
    double t_start, t_loaded, t_gpu, t_projected, t_window, t_ringing, t_end;
} sh_run;

// Loads the map (in its own form: lat-long or cube). Returns an exit code.
static int load_map(sh_run *run)
{
    run->t_start = time_now_s();
    bn_result r = envmap_check_spec(run->map_name);
    if (r || (r = sh_gpu_map_open(run->map_name, 0, &run->map))) return exit_code(r);
    run->cube = run->map.source == SH_GPU_CUBE;
    run->w = run->cube ? run->map.cube.size : run->map.latlong.width;
    run->h = run->cube ? run->map.cube.size : run->map.latlong.height;
    run->t_loaded = time_now_s();
    return EXIT_OK;
}

// Projects the map on the GPU (run->c, unwindowed). Returns an exit code.
static int project(sh_run *run)
{
    gpu_context ctx;
    bn_result r = app_gpu_init(&ctx, false, NULL, 0);
    if (r) return exit_code(r);
    run->t_gpu = time_now_s();
    sh_gpu_projector proj;
    gpu_image img = {0};
    r = sh_gpu_projector_create(&ctx, SH_GPU_AUTO, &proj);
    if (!r) {
        run->use_double = proj.use_double;
        r = sh_gpu_map_upload(&ctx, &run->map, "sh.map", &img);
        if (!r) r = sh_gpu_project(&ctx, &proj, run->map.source, &img, run->order, run->map_name, &run->c, &run->timing);
        gpu_image_destroy(&ctx, &img);
        char device[512];
        gpu_describe(&ctx, device, sizeof device);
        log_verbose("sh: %s path on %s", proj.use_double ? "double" : "float", device);
        sh_gpu_projector_destroy(&ctx, &proj);
    }
    run->t_projected = time_now_s();
    return app_gpu_finish(&ctx, exit_code(r));
}

// Window (rotation-invariant: per band), then ringing figures of the windowed radiance against the map, then the
// rotation, then irradiance. Returns an exit code.
static int post_process(sh_run *run)
{
    window_choice *win = &run->win;
    if (win->is_auto) {
        win->auto_ok = sh_window_auto(&run->c, win->family, opt_irradiance, &win->w, &win->info);
        if (!win->auto_ok)
            log_warn("sh: no %s window makes the %s non-negative (L00 < 0 in a channel); using the strongest tried",
                     sh_window_name(win->family), opt_irradiance ? "irradiance" : "radiance");
    }
    sh_window_apply(&win->w, &run->c);
    run->t_window = time_now_s();
    bn_result r = run->cube ? sh_ringing_stream(&run->c, (uint64_t)run->w * run->h * 6, cube_texels, &run->map.cube, run->map_name, &run->ring)
                            : sh_ringing_latlong(&run->c, &run->map.latlong, run->map_name, &run->ring);
    sh_irradiance(&run->c, &run->e);
    if (!r && opt_irradiance) sh_find_min(&run->e, run->e_min, run->e_dir);
    run->t_ringing = time_now_s();
    if (r) return exit_code(r);
    double R[3][3];
    sh_rotation_matrix_euler_deg(opt_rotate[0], opt_rotate[1], opt_rotate[2], R);
    sh_rotation rot;
    sh_rotation_init(&rot, run->order, R);
    sh_rotation_apply(&rot, &run->c, &run->c);
    sh_irradiance(&run->c, &run->e);
    if (opt_reconstruct) {
        image rec;
        uint32_t rw = run->cube ? 4 * run->w : run->w, rh = run->cube ? 2 * run->w : run->h;
        if (!(r = image_alloc(&rec, rw, rh, opt_reconstruct))) {
            sh_reconstruct_latlong(&run->c, opt_irradiance, &rec);
            r = exr_write(opt_reconstruct, &rec, IMAGE_PIXEL_FLOAT, g_cli.force);
            image_free(&rec);
        }
        if (r) return exit_code(r);
        log_verbose("wrote %s (%ux%u)", opt_reconstruct, rw, rh);
    }
    run->t_end = time_now_s();
    return EXIT_OK;
}

// hann/lanczos with w = 0 mean w = L (sh.h); an automatic cutoff of +inf means no window was needed.
static double window_param(const sh_run *run)
{
    const sh_window *w = &run->win.w;
    return (w->kind == SH_WINDOW_HANN || w->kind == SH_WINDOW_LANCZOS) && w->param == 0 ? run->order : w->param;
}

static void print_json(const sh_run *run)
{
    const sh_coeffs *out = opt_irradiance ? &run->e : &run->c;
    const char *quantity = opt_irradiance ? "irradiance" : "radiance";
    json_writer j;
    json_begin(&j, stdout, false);
    json_object_begin(&j);
    json_kint(&j, "order", run->order);
    json_kstring(&j, "convention", SH_CONVENTION);
    json_kstring(&j, "quantity", quantity);
    json_key(&j, "coefficients");
    json_array_begin(&j);
    for (int k = 0; k < sh_count(run->order); k++) json_rgb(&j, out->c[k]);
    json_array_end(&j);
    json_key(&j, "window");
    json_object_begin(&j);
    json_kstring(&j, "kind", sh_window_name(run->win.w.kind));
    json_knumber(&j, "param", window_param(run)); // w = +inf (an automatic cutoff that changes nothing) is written as null
    json_kbool(&j, "auto", run->win.is_auto);
    if (run->win.is_auto) {
        json_kstring(&j, "family", sh_window_name(run->win.family));
        json_kstring(&j, "target", quantity);
        json_kbool(&j, "nonnegative", run->win.auto_ok);
        json_knumber(&j, "min_value", run->win.info.min_value);
    }
    json_object_end(&j);
    json_key(&j, "ringing");
    json_object_begin(&j);
    json_kstring(&j, "of", "windowed radiance expansion vs the map");
    json_key(&j, "min_value");
    json_rgb(&j, run->ring.min_value);
    json_key(&j, "min_direction");
    json_array_begin(&j);
    for (int ch = 0; ch < 3; ch++) json_rgb(&j, run->ring.min_dir[ch]);
    json_array_end(&j);
    json_key(&j, "negative_fraction");
    json_rgb(&j, run->ring.negative_fraction);
    json_key(&j, "l2_error");
    json_rgb(&j, run->ring.l2_error);
    if (opt_irradiance) {
        json_key(&j, "irradiance_min_value");
        json_rgb(&j, run->e_min);
    }
    json_object_end(&j);
    json_key(&j, "timing_ms");
    json_object_begin(&j);
    json_knumber(&j, "load", 1e3 * (run->t_loaded - run->t_start));
    json_knumber(&j, "gpu_init", 1e3 * (run->t_gpu - run->t_loaded));
    json_knumber(&j, "projection_wall", run->timing.wall_ms);
    json_knumber(&j, "projection_gpu", run->timing.project_ms + run->timing.reduce_ms);
    json_knumber(&j, "window", 1e3 * (run->t_window - run->t_projected));
    json_knumber(&j, "ringing", 1e3 * (run->t_ringing - run->t_window));
    json_knumber(&j, "total", 1e3 * (run->t_end - run->t_start));
    json_object_end(&j);
    json_kstring(&j, "map", run->map_name);
    json_kstring(&j, "source", run->cube ? "cube" : "lat-long");
    json_kint(&j, "width", run->w);
    json_kint(&j, "height", run->h);
    json_kstring(&j, "precision", run->use_double ? "double" : "float");
    json_key(&j, "rotate_deg");
    json_rgb(&j, opt_rotate);
    json_object_end(&j);
    json_end(&j);
}

static void print_text(const sh_run *run)
{
    const sh_coeffs *out = opt_irradiance ? &run->e : &run->c;
    const sh_ringing *g = &run->ring;
    char window_text[96];
    if (run->win.w.kind == SH_WINDOW_NONE) snprintf(window_text, sizeof window_text, "none");
    else snprintf(window_text, sizeof window_text, "%s:%.6g", sh_window_name(run->win.w.kind), window_param(run));
    if (run->cube) printf("%s: cube map, 6 faces of %ux%u\n", run->map_name, run->w, run->w);
    else printf("%s: lat-long map %ux%u\n", run->map_name, run->w, run->h);
    printf("order %d, %s coefficients, window %s%s, rotation %g,%g,%g deg (%s)\n", run->order,
           opt_irradiance ? "irradiance" : "radiance", window_text,
           run->win.is_auto ? (run->win.auto_ok ? " (auto)" : " (auto, still negative)") : "", opt_rotate[0], opt_rotate[1],
           opt_rotate[2], SH_CONVENTION);
    printf("   l   m  index %15s %15s %15s\n", "r", "g", "b");
    for (int l = 0; l < run->order; l++)
        for (int m = -l; m <= l; m++) {
            int k = sh_index(l, m);
            printf("%4d %3d %6d %15.9g %15.9g %15.9g\n", l, m, k, out->c[k][0], out->c[k][1], out->c[k][2]);
        }
    printf("ringing of the windowed radiance: minimum %.6g %.6g %.6g, negative fraction %.4g %.4g %.4g, L2 error %.4g "
           "%.4g %.4g\n", g->min_value[0], g->min_value[1], g->min_value[2], g->negative_fraction[0], g->negative_fraction[1],
           g->negative_fraction[2], g->l2_error[0], g->l2_error[1], g->l2_error[2]);
    if (opt_irradiance) printf("irradiance minimum %.6g %.6g %.6g\n", run->e_min[0], run->e_min[1], run->e_min[2]);
    printf("projection on the GPU (%s): %.2f ms wall, %.2f ms GPU; ringing figures %.0f ms; total %.0f ms\n",
           run->use_double ? "double" : "float", run->timing.wall_ms, run->timing.project_ms + run->timing.reduce_ms,
           1e3 * (run->t_ringing - run->t_window), 1e3 * (run->t_end - run->t_start));
}

int cmd_sh(int argc, char **argv)
{
    opt_order = 3, opt_window = opt_reconstruct = NULL, opt_irradiance = opt_json = opt_rotate_set = false;
    memset(opt_rotate, 0, sizeof opt_rotate);
    const char *pos[1];
    int npos, pr = cli_parse(&sh_cmd, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    static sh_run run; // large (coefficients, timings): not on the stack
    memset(&run, 0, sizeof run);
    run.map_name = pos[0], run.order = (int)opt_order;
    if (!parse_window(opt_window, &run.win)) {
        log_error("sh: --window: expected none, hann[:w], lanczos[:w], sloan[:lambda] or auto[:sloan|hann|lanczos], got '%s'",
                  opt_window);
        return EXIT_USAGE;
    }
    if (opt_reconstruct && !path_has_extension(opt_reconstruct, ".exr")) {
        log_error("%s: --reconstruct writes an .exr file", opt_reconstruct);
        return EXIT_USAGE;
    }
    // The map first (a missing map is reported as missing), then the output, before the GPU starts.
    int code = load_map(&run);
    if (code == EXIT_OK && opt_reconstruct) {
        bn_result r = out_file_not_input(opt_reconstruct, run.map_name);
        if (!r) r = out_file_check(opt_reconstruct, g_cli.force);
        code = exit_code(r);
    }
    if (code == EXIT_OK) code = project(&run);
    if (code == EXIT_OK) code = post_process(&run);
    if (code == EXIT_OK && opt_json) print_json(&run);
    else if (code == EXIT_OK) print_text(&run);
    sh_gpu_map_free(&run.map);
    return code;
}
