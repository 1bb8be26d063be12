// KHR_materials_anisotropy in the raster lighting pass (issue 13) against the path tracer, both `--brdf gltf`, on
// the shared AnisotropyRotationTest (../shared/data/gltf-pbr; exits 77 when absent): ten metal donuts (roughness
// 0.1, strength 0.5) whose anisotropy direction comes from the tangents, the rotation, the texture and both, and
// one isotropic donut.
//
// 1. Direct light, checked: a point light at the eye of a perspective camera that sees the donuts at an angle, so
//    that no visible point is shadowed (the segment to the light is the primary ray) and raster runs without
//    shadow maps. The path tracer at pixel centres with --bounces 0 and no environment is then exact per pixel
//    (a delta light, no random choice that changes the value: its variance is checked to be 0), so the two differ
//    only by what the raster pass stores on the way: the G-buffer's half-float normal and anisotropy direction
//    (relative rounding 2^-11 = 4.9e-4). Base-colour and normal textures are dropped for the comparison (white
//    metal; the grooved donut plain): the GPU sampler and the path tracer's own bilinear filter differ in their
//    weights' precision, which is not what this measures. Tolerance from the half floats: a normal off by
//    e = 4.9e-4 moves h_b / alpha_b by e / 0.01 = 0.05 across the highlight (alpha_b = 0.01), changing
//    D ~ 1 / (1 + x^2)^2 by at most 4 x / (1 + x^2) * 0.05 <= 10 % at one pixel and less than that on average;
//    over all covered pixels the energy-weighted error sum |raster - path| / sum path must be <= 3 % and the
//    median per-pixel relative error <= 1 %. The same raster with the anisotropy removed (the isotropic pass it
//    replaces) must be at least 5x further from the path tracer, so the check sees anisotropy at all.
// 2. Environment light, measured (printed, docs/raster.md): under polyhaven_park_512.exr, each donut material seen
//    alone (the others moved away, the labels' plane removed), path tracer --bounces 0 at ANISO_ENV_SPP (default
//    64) against raster's split sum with the bent normal, and against the isotropic raster, over the donut's
//    pixels: median, mean and energy-weighted relative error and the reference's noise. ANISO_DUMP=DIR writes the
//    images as PNG previews (docs/images/*aniso*).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "image/image.h"
#include "passes/path.h"
#include "passes/raster.h"
#include "support/path_bed.h"

#define W 160
#define H 120

static gpu_context ctx;

static double lum(const float *p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

// The raster image of s through cam into out (RGBA), and where covered is given, the G-buffer's coverage.
static bool raster_image(const scene *s, const image *env_img, const render_camera *cam, float *out, bool *covered)
{
    gpu_scene gs;
    gpu_environment env;
    raster_renderer rr;
    bool ok = false;
    BN_CHECK(gpu_scene_create(&ctx, s, &gs) == BN_OK && gpu_environment_create(&ctx, env_img, 1, &env) == BN_OK);
    raster_settings rs = {.width = W, .height = H, .no_shadows = true, .no_ambient = env_img == NULL, .gltf = true, .timer_slots = 1};
    if (raster_create(&ctx, &gs, &rs, &rr) == BN_OK) {
        if (raster_prepare_ibl(&ctx, &rr, &env) == BN_OK) {
            VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.raster");
            gpu_timer_frame_begin(&ctx, &rr.timer, cmd);
            raster_record(&ctx, cmd, &rr, &gs, &env, cam);
            ok = gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK;
            gpu_timer_collect(&ctx, &rr.timer);
            ok = ok && gpu_image_readback(&ctx, &rr.hdr, 0, out, (size_t)W * H * 16) == BN_OK;
            if (ok && covered) {
                float *pos = malloc((size_t)W * H * 16);
                ok = gpu_image_readback(&ctx, &rr.gb.position, 0, pos, (size_t)W * H * 16) == BN_OK;
                for (size_t i = 0; i < (size_t)W * H; i++) covered[i] = ok && pos[4 * i + 3] > 0.5f;
                free(pos);
            }
        }
        raster_destroy(&ctx, &rr);
    }
    gpu_environment_destroy(&ctx, &env);
    gpu_scene_destroy(&ctx, &gs);
    CHECK(ok, "raster render");
    return ok;
}

// ANISO_DUMP=DIR: the three images of a view as PNG previews (the docs' pictures).
static void dump(const char *what, uint32_t k, float *ras, float *iso, const image *path)
{
    const char *dir = getenv("ANISO_DUMP");
    if (!dir) return;
    char name[512];
    image im = {.width = W, .height = H, .px = ras};
    snprintf(name, sizeof name, "%s/aniso_%s_%u_raster.png", dir, what, k);
    CHECK(png_write_preview(name, &im, 0, true) == BN_OK, "%s", name);
    im.px = iso;
    snprintf(name, sizeof name, "%s/aniso_%s_%u_iso.png", dir, what, k);
    CHECK(png_write_preview(name, &im, 0, true) == BN_OK, "%s", name);
    snprintf(name, sizeof name, "%s/aniso_%s_%u_path.png", dir, what, k);
    CHECK(png_write_preview(name, path, 0, true) == BN_OK, "%s", name);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct errors {
    double l1, median, mre, noise; // sum |r - p| / sum p; median and mean of |r - p| / p; mean sigma / p
    int n;
} errors;

// Over the pixels where mask is set (NULL: all) and the reference is > 0.
static errors compare(const float *ras, const result *p, const bool *mask)
{
    errors e = {0};
    double num = 0, den = 0;
    double *rel = malloc(sizeof(double) * W * H);
    for (size_t i = 0; i < (size_t)W * H; i++) {
        double ref = lum(p->mean.px + 4 * i), r = lum(ras + 4 * i);
        if ((mask && !mask[i]) || !(ref > 1e-6)) continue; // uncovered, or black (the map's negative texels)
        num += fabs(r - ref), den += ref;
        rel[e.n++] = fabs(r - ref) / ref;
        e.mre += fabs(r - ref) / ref;
        e.noise += sqrt(0.2126 * 0.2126 * p->var[3 * i] + 0.7152 * 0.7152 * p->var[3 * i + 1] + 0.0722 * 0.0722 * p->var[3 * i + 2]) / ref;
    }
    qsort(rel, (size_t)e.n, sizeof *rel, cmp_double);
    e.l1 = den > 0 ? num / den : 0, e.median = e.n ? rel[e.n / 2] : 0, e.mre /= e.n ? e.n : 1, e.noise /= e.n ? e.n : 1;
    free(rel);
    return e;
}

// The donut materials without their anisotropy (the control: what the isotropic raster pass rendered).
static void strip_anisotropy(scene *s)
{
    for (uint32_t i = 0; i < s->material_count; i++) s->materials[i].anisotropy_strength = 0, s->materials[i].anisotropy_texture = -1;
}

int main(void)
{
    const char *gl = test_shared_or_skip("gltf-pbr/AnisotropyRotationTest/glTF/AnisotropyRotationTest.gltf");
    const char *hdr = test_shared_or_skip("env/polyhaven_park_512.exr");
    gpu_test_init(&ctx, false);
    scene s;
    char err[512] = "";
    BN_CHECK(scene_load(gl, &(scene_load_opts){.error = err, .error_cap = sizeof err}, &s) == BN_OK);
    for (uint32_t i = 0; i < s.material_count; i++) s.materials[i].base_color_texture = -1, s.materials[i].normal_texture = -1;
    render_camera cam;
    vec3 eye = v3(2.0f, 1.5f, 9.0f);
    camera_look_at(&cam, eye, v3(0, 0, 0), 0.72f, W, H, 0.5f, 50);
    scene_light light = scene_light_point("eye", eye, 80.0f, v3(1, 1, 1));
    s.lights = realloc(s.lights, sizeof *s.lights * (s.light_count + 1));
    s.lights[s.light_count++] = light;
    scene_update_derived(&s);

    float *ras = malloc(sizeof(float) * 4 * W * H), *iso = malloc(sizeof(float) * 4 * W * H);
    path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 3, .gltf = true};
    result p;
    BN_CHECK(path_bed_render(&ctx, &s, NULL, &cam, &set, 2, &p));
    double var_max = 0;
    for (size_t i = 0; i < (size_t)3 * W * H; i++) var_max = fmax(var_max, p.var[i]);
    CHECK(var_max == 0, "the direct-light reference is exact per pixel: largest variance %g", var_max);
    scene s_iso = s; // shares the arrays; only the materials differ, copied below
    s_iso.materials = malloc(sizeof *s.materials * s.material_count);
    memcpy(s_iso.materials, s.materials, sizeof *s.materials * s.material_count);
    strip_anisotropy(&s_iso);
    if (raster_image(&s, NULL, &cam, ras, NULL) && raster_image(&s_iso, NULL, &cam, iso, NULL)) {
        errors a = compare(ras, &p, NULL), b = compare(iso, &p, NULL);
        dump("direct", 0, ras, iso, &p.mean);
        printf("direct light (point light at the eye), %d covered pixels:\n", a.n);
        printf("  anisotropic raster vs path: sum |d| / sum = %.4f, median %.4f, mean %.4f relative\n", a.l1, a.median, a.mre);
        printf("  isotropic raster vs path:   sum |d| / sum = %.4f, median %.4f, mean %.4f relative\n", b.l1, b.median, b.mre);
        CHECK(a.l1 <= 0.03 && a.median <= 0.01, "anisotropic raster vs path: %.4f / %.4f", a.l1, a.median);
        CHECK(b.l1 >= 5 * a.l1, "the isotropic raster is not further from the path tracer: %.4f vs %.4f", b.l1, a.l1);
    }
    result_free(&p);

    // 2. The environment alone, each donut material seen alone: the donuts moved to 10x their centres and the labels'
    // plane collapsed to a point, so that no other geometry shows in a reflection (the split sum has no visibility;
    // what remains of it is the torus's own, small from this side).
    image env;
    BN_CHECK(envmap_open(hdr, 0, &env) == BN_OK);
    s.light_count = 0, s_iso.light_count = 0;
    for (uint32_t si = 0; si < s.surface_count; si++) {
        const scene_surface *sf = &s.surfaces[si];
        bool label = strstr(s.materials[sf->material].name, "Label") != NULL;
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++)
            for (int c = 0; c < 3; c++) lo[c] = fminf(lo[c], s.positions[3 * v + c]), hi[c] = fmaxf(hi[c], s.positions[3 * v + c]);
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++)
            for (int c = 0; c < 3; c++) s.positions[3 * v + c] = label ? 0.0f : s.positions[3 * v + c] + 9 * 0.5f * (lo[c] + hi[c]);
    }
    scene_update_derived(&s), scene_update_derived(&s_iso);
    const char *spp_env = getenv("ANISO_ENV_SPP");
    uint32_t spp = spp_env && atoi(spp_env) > 0 ? (uint32_t)atoi(spp_env) : 64;
    bool *cov = malloc((size_t)W * H * sizeof *cov);
    printf("environment (path %u spp, bounces 0; raster: split sum, bent normal where anisotropic), per donut material:\n", spp);
    for (uint32_t mi = 0; mi < s.material_count; mi++) {
        const scene_surface *sf = NULL;
        for (uint32_t si = 0; si < s.surface_count && !sf; si++)
            if (s.surfaces[si].material == (int)mi && !strstr(s.materials[mi].name, "Label")) sf = &s.surfaces[si];
        if (!sf) continue;
        float c[3] = {0, 0, 0};
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++)
            for (int k = 0; k < 3; k++) c[k] += s.positions[3 * v + k] / (float)sf->vertex_count;
        render_camera dcam;
        camera_look_at(&dcam, v3(c[0] + 0.8f, c[1] + 0.6f, c[2] + 3.6f), v3(c[0], c[1], c[2]), 0.72f, W, H, 0.1f, 50);
        if (!path_bed_render(&ctx, &s, &env, &dcam, &set, spp, &p)) continue;
        if (raster_image(&s, &env, &dcam, ras, cov) && raster_image(&s_iso, &env, &dcam, iso, NULL)) {
            errors a = compare(ras, &p, cov), b = compare(iso, &p, cov);
            dump("env", mi, ras, iso, &p.mean);
            printf("  '%s' (%d px, noise %.3f): MRE %.4f, median %.4f, sum |d| / sum %.4f; isotropic raster: MRE %.4f, median %.4f, "
                   "sum |d| / sum %.4f\n", s.materials[mi].name, a.n, a.noise, a.mre, a.median, a.l1, b.mre, b.median, b.l1);
        }
        result_free(&p);
    }
    free(cov);
    image_free(&env);
    free(s_iso.materials);
    free(ras);
    free(iso);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
