// The raster renderer's glTF material (split-sum environment light, docs/raster.md) against the path tracer
// (`--brdf gltf`, the reference) on EnvironmentTest's spheres (../shared/data/gltf-pbr; exits 77 when absent)
// under the shared HDR polyhaven_park_512.exr: the table per sphere (metallic x roughness) of issue 13, with the
// target "raster + prefiltered environment within 10 % mean relative error at roughness >= 0.4".
//
// Set-up (support/gltf_spheres.h) as test_path_gltf_shared.c: each sphere (3 rows of 11: metal, white and black dielectric, roughness 0..1
// from a metallicRoughnessTexture) is moved to 10x its centre so no neighbour shows in its reflections (< 2 degrees
// of the sky, and the path tracer's bounces 0 sees no interreflection anyway), and seen alone by an orthographic
// camera at its centre, R x R pixels over +-1.05 radius. The pixels whose centre lies within 0.9 radius of the
// sphere's centre (n.v >= 0.44) are compared: per pixel |raster - path| / path of the luminance, averaged over the
// disc (the mean relative error, MRE). The path tracer's own noise is reported with it (the mean of sigma / mean
// over the disc, PATH_SPP samples): it is part of every MRE, and the check allows for it.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "passes/raster.h"
#include "support/path_bed.h"
#include "support/gltf_spheres.h"
#include "support/path_gltf_twin.h"

#define SPHERES GLTF_SPHERES
#define R GLTF_SPHERES_R
#define PATH_SPP 256 // RASTER_TABLE_SPP overrides (the docs' table: more, on a faster device)
#define RADIUS GLTF_SPHERES_RADIUS

static gpu_context ctx;

typedef gltf_sphere sphere;

static bool raster_image(raster_renderer *rr, gpu_scene *gs, gpu_environment *env, const render_camera *cam, float *out)
{
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.raster");
    gpu_timer_frame_begin(&ctx, &rr->timer, cmd);
    raster_record(&ctx, cmd, rr, gs, env, cam);
    bn_result r = gpu_cmd_submit_wait(&ctx, cmd, NULL);
    gpu_timer_collect(&ctx, &rr->timer);
    if (!r) r = gpu_image_readback(&ctx, &rr->hdr, 0, out, (size_t)R * R * 16);
    CHECK(r == BN_OK, "raster render");
    return r == BN_OK;
}

typedef struct raster_table {
    raster_renderer *rr;
    gpu_scene *gs;
    gpu_environment *env;
    double worst_target;
    int in_target, targeted;
} raster_table;

static bool table_image(void *arg, const render_camera *cam, float *out)
{
    raster_table *t = arg;
    return raster_image(t->rr, t->gs, t->env, cam, out);
}

// The target, at roughness >= 0.4 (the texels' 0.41 for the nominal 0.4): the measured MRE is the true one plus the
// reference's noise, per pixel |a + e| <= |a| + |e| and E|e| <= sigma, so a true MRE <= 10 % measures at most 10 % + the
// mean sigma / mean (printed as the path noise).
static void table_check(void *arg, int row, const char *row_name, int k, const gltf_sphere *q, double mre, double noise)
{
    raster_table *t = arg;
    (void)row, (void)k;
    if (q->roughness < 0.4f - 0.02f) return;
    t->worst_target = fmax(t->worst_target, mre), t->in_target += mre <= 0.10, t->targeted++;
    CHECK(mre <= 0.10 + noise, "%s roughness %.2f: MRE %.1f %% > 10 %% + the reference's noise %.1f %%", row_name, q->roughness, 100 * mre,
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
    BN_CHECK(envmap_open(hdr, 0, &env) == BN_OK);
    sphere sph[3][SPHERES];
    const char *row_name[3];
    int rows = gltf_spheres_rows(&s, sph, row_name);
    CHECK(rows == 3, "EnvironmentTest: %d rows of spheres", rows);
    gpu_scene gs;
    gpu_environment genv;
    raster_renderer rr;
    BN_CHECK(gpu_scene_create(&ctx, &s, &gs) == BN_OK && gpu_environment_create(&ctx, &env, 1, &genv) == BN_OK);
    raster_settings rs = {.width = R, .height = R, .no_shadows = true, .gltf = true, .timer_slots = 1};
    BN_CHECK(raster_create(&ctx, &gs, &rs, &rr) == BN_OK && raster_prepare_ibl(&ctx, &rr, &genv) == BN_OK);
    uint32_t negative = 0;
    for (size_t i = 0; i < (size_t)env.width * env.height * 4; i++) negative += env.px[i] < 0;
    printf("environment %u x %u, %u negative texel values\n", env.width, env.height, negative);
    printf("prefilter %.1f ms, DFG table %.1f ms; per sphere: MRE of raster vs path (mean signed relative error, path noise), disc n.v >= 0.44\n",
           rr.ibl.prefilter_ms, rr.ibl.dfg_ms);
    const char *spp_env = getenv("RASTER_TABLE_SPP");
    uint32_t spp = spp_env && atoi(spp_env) > 0 ? (uint32_t)atoi(spp_env) : PATH_SPP;
    raster_table tab = {.rr = &rr, .gs = &gs, .env = &genv};
    CHECK(gltf_spheres_table(&ctx, &s, &env, sph, rows, row_name, spp, table_image, table_check, &tab));
    printf("roughness >= 0.4: %d of %d spheres within 10 %%, worst %.1f %%\n", tab.in_target, tab.targeted, 100 * tab.worst_target);
    raster_destroy(&ctx, &rr);
    gpu_environment_destroy(&ctx, &genv);
    gpu_scene_destroy(&ctx, &gs);
    image_free(&env);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
