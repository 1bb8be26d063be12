// PRT glossy transport of the glTF BRDF (prt/prt_glossy_gltf.h, order 5, 1024 rays, per-vertex shading) against the
// path tracer (`--brdf gltf`, bounces 0: what shadowed glossy transport computes) on EnvironmentTest's spheres
// (../shared/data/gltf-pbr; exits 77 when absent) under the shared HDR polyhaven_park_512.exr: issue 13's table per
// sphere (metallic x roughness) and its target "PRT glossy within 5 % mean relative error at roughness >= 0.4".
// The set-up and the metric are test_raster_gltf_shared.c's (support/gltf_spheres.h): per pixel |prt - path| / path
// of the luminance over the disc n.v >= 0.44, averaged (MRE), with the path tracer's own noise reported next to it.
// PRT_TABLE_SPP sets the reference's samples (default 256), PRT_TABLE_RAYS the bake's rays (default 1024),
// PRT_TABLE_ENV another map (then only printed, not checked).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "passes/prt_render.h"
#include "passes/prt_gltf_bake.h"
#include "support/gltf_spheres.h"
#include "support/path_bed.h"

#define R GLTF_SPHERES_R
#define PATH_SPP 256

static gpu_context ctx;

// docs/prt.md's table (2026-12-25, 256 spp, 1024 rays): the MRE of the spheres at roughness >= 0.4 (the row's spheres
// 5 .. 10: 0.41, 0.52, 0.63, 0.75, 0.87, 1.00), metal, white dielectric, black dielectric. The check: each sphere stays
// within its documented MRE + the reference's noise (the mean sigma / mean over the disc: E|e| <= sigma per pixel,
// so a render whose true error is the documented one measures at most that plus the noise; + 0.5 points for
// rounding between devices), and the target (5 %) is checked the same way where the table meets it.
static const double documented[3][6] = {{0.304, 0.160, 0.085, 0.065, 0.062, 0.057},
                                        {0.043, 0.037, 0.035, 0.036, 0.035, 0.033},
                                        {0.332, 0.221, 0.134, 0.099, 0.083, 0.078}};

static bool prt_image(prt_renderer *pr, gpu_scene *gs, gpu_environment *env, const render_camera *cam, float *out)
{
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.prt_gltf");
    gpu_timer_frame_begin(&ctx, &pr->timer, cmd);
    prt_record(&ctx, cmd, pr, gs, env, cam);
    bn_result r = gpu_cmd_submit_wait(&ctx, cmd, NULL);
    gpu_timer_collect(&ctx, &pr->timer);
    if (!r) r = gpu_image_readback(&ctx, &pr->hdr, 0, out, (size_t)R * R * 16);
    CHECK(r == BN_OK, "prt render");
    return r == BN_OK;
}

static double lum(const float *p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

static uint32_t env_count(const char *name, uint32_t fallback)
{
    const char *e = getenv(name);
    return e && atoi(e) > 0 ? (uint32_t)atoi(e) : fallback;
}

// MRE, mean signed error and mean path noise (sigma / mean) of one sphere's disc; pixels whose reference is <= 0
// (the map has negative texels) are left out and counted.
static void disc_error(const float *prt, const result *p, double *mre, double *bias, double *noise, int *dropped)
{
    int n = 0;
    *mre = *bias = *noise = 0, *dropped = 0;
    for (int y = 0; y < R; y++)
        for (int x = 0; x < R; x++) {
            double dx = ((x + 0.5) / R * 2 - 1) * 1.05, dy = ((y + 0.5) / R * 2 - 1) * 1.05;
            if (dx * dx + dy * dy > 0.81) continue;
            size_t i = (size_t)y * R + x;
            double ref = lum(p->mean.px + 4 * i);
            double sig = sqrt(0.2126 * 0.2126 * p->var[3 * i] + 0.7152 * 0.7152 * p->var[3 * i + 1] + 0.0722 * 0.0722 * p->var[3 * i + 2]);
            if (!(ref > 0)) {
                (*dropped)++;
                continue;
            }
            *mre += fabs(lum(prt + 4 * i) - ref) / ref, *bias += (lum(prt + 4 * i) - ref) / ref, *noise += sig / ref, n++;
        }
    *mre /= n, *bias /= n, *noise /= n;
}

int main(void)
{
    const char *gl = test_shared_or_skip("gltf-pbr/EnvironmentTest/glTF/EnvironmentTest.gltf");
    const char *hdr = test_shared_or_skip("env/polyhaven_park_512.exr");
    gpu_test_init(&ctx, false);
    scene s;
    char err[512] = "";
    BN_CHECK(scene_load(gl, &(scene_load_opts){.error = err, .error_cap = sizeof err}, &s) == BN_OK);
    image env;
    const char *env_spec = getenv("PRT_TABLE_ENV"); // another map (a file or a generated one) for experiments
    BN_CHECK(envmap_open(env_spec ? env_spec : hdr, env_spec ? 256 : 0, &env) == BN_OK);
    gltf_sphere sph[3][GLTF_SPHERES];
    const char *row_name[3];
    int rows = 0;
    for (uint32_t si = 0; si < s.surface_count && rows < 3; si++) {
        const scene_surface *sf = &s.surfaces[si];
        if (s.materials[sf->material].metallic_roughness_texture < 0) continue;
        row_name[rows] = s.materials[sf->material].name;
        gltf_spheres_spread_row(&s, sf, sph[rows++]);
    }
    scene_update_derived(&s);
    CHECK(rows == 3, "EnvironmentTest: %d rows of spheres", rows);
    // The bake: order 5, no subdivision (the spheres' own tessellation), shadowed glossy.
    prt_settings set;
    prt_settings_default(&set, PRT_GLOSSY);
    set.order = 5, set.rays = env_count("PRT_TABLE_RAYS", PRT_DEFAULT_RAYS), set.max_edge_m = 0;
    prt_mesh mesh;
    prt_data d = {0};
    BN_CHECK(prt_mesh_build(&s, 0, 0, &mesh) == BN_OK);
    double t0 = time_now_s();
    BN_CHECK(prt_gltf_bake_on(&ctx, &s, &mesh, &set, PRT_BAKE_AUTO, 0, &d) == BN_OK); // the GPU where the device is one
    printf("bake: %u vertices, order 5, %u rays, %.1f s (this machine, %s)\n", d.mesh.vertex_count, set.rays, time_now_s() - t0, d.device);
    gpu_scene gs;
    gpu_environment genv;
    prt_renderer pr;
    BN_CHECK(gpu_scene_create(&ctx, &s, &gs) == BN_OK && gpu_environment_create(&ctx, &env, 1, &genv) == BN_OK);
    sh_coeffs light;
    BN_CHECK(prt_lighting_project(&ctx, &genv, 5, &light) == BN_OK);
    BN_CHECK(prt_renderer_create(&ctx, &d, &(prt_render_settings){.width = R, .height = R, .shading = PRT_SHADING_VERTEX, .order = 5,
                                                                 .timer_slots = 1, .gltf = true}, &pr) == BN_OK);
    prt_renderer_set_lighting(&pr, &light);
    uint32_t spp = env_count("PRT_TABLE_SPP", PATH_SPP);
    printf("per sphere: MRE of prt (glTF glossy, order 5) vs path (mean signed relative error, path noise), disc n.v >= 0.44\n");
    float *img = malloc(sizeof(float) * 4 * R * R);
    double worst_target = 0;
    int in_target = 0, targeted = 0;
    for (int row = 0; row < rows; row++) {
        static const char *const kind[3] = {"metal", "white dielectric", "black dielectric"};
        printf("  %s (%s):\n   ", kind[row], row_name[row]);
        for (int k = 0; k < GLTF_SPHERES; k++) {
            const gltf_sphere *q = &sph[row][k];
            if (!q->found) continue;
            render_camera cam = gltf_spheres_camera(q->centre);
            // The same orthographic camera for both: PRT's glossy shading takes an orthographic camera's view
            // direction as the parallel one the path tracer traces (prt_render.c; before 2026-12-25 it took the
            // direction to the eye point, up to 11 degrees off at 3 m, +10 ... +19 % on the rough specular lobes).
            path_settings ps = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 7 + k + 11 * row, .gltf = true};
            result p;
            if (!path_bed_render(&ctx, &s, &env, &cam, &ps, spp, &p)) continue;
            if (prt_image(&pr, &gs, &genv, &cam, img)) {
                double mre, bias, noise;
                int dropped;
                disc_error(img, &p, &mre, &bias, &noise, &dropped);
                if (dropped) printf(" [%d px <= 0 left out]", dropped);
                printf(" r%.2f %5.1f%% (%+.1f%%, %.1f%%)", q->roughness, 100 * mre, 100 * bias, 100 * noise);
                if (q->roughness >= 0.4f - 0.02f) { // the texels' 0.41 for the nominal 0.4
                    worst_target = fmax(worst_target, mre), in_target += mre <= 0.05, targeted++;
                    double doc = k >= 5 ? documented[row][k - 5] : 1;
                    if (!env_spec)
                        CHECK(mre <= doc + noise + 0.005, "%s roughness %.2f: MRE %.1f %% > documented %.1f %% + noise %.1f %%", row_name[row],
                              q->roughness, 100 * mre, 100 * doc, 100 * noise);
                    if (!env_spec && doc <= 0.05)
                        CHECK(mre <= 0.05 + noise, "%s roughness %.2f: MRE %.1f %% > the target 5 %% + noise %.1f %%", row_name[row],
                              q->roughness, 100 * mre, 100 * noise);
                }
            }
            result_free(&p);
        }
        printf("   [metallic %.2f]\n", sph[row][0].metallic);
    }
    printf("roughness >= 0.4: %d of %d spheres within 5 %%, worst %.1f %%\n", in_target, targeted, 100 * worst_target);
    free(img);
    prt_renderer_destroy(&ctx, &pr);
    prt_data_free(&d);
    gpu_environment_destroy(&ctx, &genv);
    gpu_scene_destroy(&ctx, &gs);
    image_free(&env);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
