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

static uint32_t env_count(const char *name, uint32_t fallback)
{
    const char *e = getenv(name);
    return e && atoi(e) > 0 ? (uint32_t)atoi(e) : fallback;
}

typedef struct prt_table {
    prt_renderer *pr;
    gpu_scene *gs;
    gpu_environment *env;
    bool checked; // the shared HDR (PRT_TABLE_ENV unset): the documented table applies
    double worst_target;
    int in_target, targeted;
} prt_table;

// The same orthographic camera as the path tracer's: PRT's glossy shading takes an orthographic camera's view
// direction as the parallel one the path tracer traces (prt_render.c; before 2026-12-25 it took the direction to the
// eye point, up to 11 degrees off at 3 m, +10 ... +19 % on the rough specular lobes).
static bool table_image(void *arg, const render_camera *cam, float *out)
{
    prt_table *t = arg;
    return prt_image(t->pr, t->gs, t->env, cam, out);
}

static void table_check(void *arg, int row, const char *row_name, int k, const gltf_sphere *q, double mre, double noise)
{
    prt_table *t = arg;
    if (q->roughness < 0.4f - 0.02f) return; // the texels' 0.41 for the nominal 0.4
    t->worst_target = fmax(t->worst_target, mre), t->in_target += mre <= 0.05, t->targeted++;
    double doc = k >= 5 ? documented[row][k - 5] : 1;
    if (t->checked)
        CHECK(mre <= doc + noise + 0.005, "%s roughness %.2f: MRE %.1f %% > documented %.1f %% + noise %.1f %%", row_name, q->roughness,
              100 * mre, 100 * doc, 100 * noise);
    if (t->checked && doc <= 0.05)
        CHECK(mre <= 0.05 + noise, "%s roughness %.2f: MRE %.1f %% > the target 5 %% + noise %.1f %%", row_name, q->roughness, 100 * mre,
              100 * noise);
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
    int rows = gltf_spheres_rows(&s, sph, row_name);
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
    prt_table tab = {.pr = &pr, .gs = &gs, .env = &genv, .checked = !env_spec};
    CHECK(gltf_spheres_table(&ctx, &s, &env, sph, rows, row_name, spp, table_image, table_check, &tab));
    printf("roughness >= 0.4: %d of %d spheres within 5 %%, worst %.1f %%\n", tab.in_target, tab.targeted, 100 * tab.worst_target);
    prt_renderer_destroy(&ctx, &pr);
    prt_data_free(&d);
    gpu_environment_destroy(&ctx, &genv);
    gpu_scene_destroy(&ctx, &gs);
    image_free(&env);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
