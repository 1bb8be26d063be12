// PRT against the path tracer (src/passes/path.h) on the same scene, camera, map and BRDF: shadowed against
// --bounces 0, interreflected (B bounces) against --bounces B, glossy against the glossy BRDF. The error is the
// relative RMSE over the pixels that see geometry (found by casting the camera's rays on the CPU), with the path
// tracer's own noise removed: E[mse] = bias^2 + mean(var), so the reported error is sqrt(max(0, mse - mean var)) /
// mean |reference|, and the reference's noise (sqrt(mean var) / mean) is printed next to it.
// With BOUNCE_PRT_REPORT=1 the test prints the error table of docs/prt.md (more maps and orders, larger images).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gpu_test.h"
#include "image/metrics.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "passes/prt_bake.h"
#include "scene/brdf.h"
#include "passes/prt_render.h"
#include "support/prt_image.h"
#include "test_prt_common.h"

static gpu_context ctx;
static bool report;
static uint32_t W = 96, H = 54;

typedef struct reference {
    image mean;
    float *var;
    uint8_t *mask;   // 1 where the pixel's centre ray hits the scene
    double mean_abs; // over the mask
    double noise;    // sqrt(mean var) / mean_abs
} reference;

static void make_mask(const scene *sc, const render_camera *cam, uint8_t *mask)
{
    rt_bvh bvh;
    BN_CHECK(rt_bvh_init_scene(&bvh, sc, NULL) == BN_OK);
    for (uint32_t y = 0; y < cam->height; y++)
        for (uint32_t x = 0; x < cam->width; x++) {
            vec3 o, d;
            rt_hit h;
            camera_pixel_ray(cam, x + 0.5f, y + 0.5f, &o, &d);
            mask[y * cam->width + x] = rt_closest_hit(&bvh, o, d, 0, INFINITY, &h);
        }
    rt_bvh_finish(&bvh);
}

static void path_reference(const scene *sc, const image *env, const render_camera *cam, int bounces, bool glossy, uint32_t spp,
                           reference *out)
{
    path_tracer pt;
    path_settings ps = {.bounces = bounces, .seed = 7, .glossy = glossy, .env_scale = 1};
    CHECK(path_tracer_create(&ctx, sc, env, cam, &ps, &pt) == BN_OK);
    CHECK(path_tracer_add_samples(&ctx, &pt, spp) == BN_OK);
    CHECK(path_tracer_read(&ctx, &pt, &out->mean, &out->var) == BN_OK);
    path_tracer_destroy(&ctx, &pt);
    out->mask = malloc(cam->width * cam->height);
    make_mask(sc, cam, out->mask);
    double sum = 0, var = 0;
    size_t n = 0;
    for (size_t i = 0; i < (size_t)cam->width * cam->height; i++) {
        if (!out->mask[i]) continue;
        for (int c = 0; c < 3; c++) sum += fabs(out->mean.px[4 * i + c]), var += out->var[3 * i + c];
        n += 3;
    }
    out->mean_abs = sum / n;
    out->noise = sqrt(var / n) / out->mean_abs;
}

static void reference_free(reference *r)
{
    image_free(&r->mean);
    free(r->var);
    free(r->mask);
}

// The bias of a PRT image against the reference (relative, the reference's noise removed) and its standard error
// (image/metrics.h, metrics_rel_rms_denoised).
static double last_sigma;
static double error_of(const image *img, const reference *ref)
{
    return metrics_rel_rms_denoised(img, &ref->mean, ref->var, ref->mask, &last_sigma);
}

static void bake(const scene *sc, prt_transport t, int order, int bounces, uint32_t rays, prt_data *out)
{
    prt_settings s;
    prt_settings_default(&s, t);
    s.order = order, s.rays = rays, s.bounces = bounces;
    CHECK(prt_bake_scene(&ctx, sc, &s, &(prt_bake_desc){.quiet = true}, out, NULL) == BN_OK);
}

// Errors against orders 1 .. max for one transport and map; returns them in err[order].
static void sweep(const char *map_name, const scene *sc, const image *env, const render_camera *cam, const prt_data *d,
                  const reference *ref, int max_order, const int *orders, int norders, double *err)
{
    printf("  %-22s %-16s noise %.4f |", map_name, prt_transport_name(d->settings.transport), ref->noise);
    for (int i = 0; i < norders; i++) {
        if (orders[i] > max_order) continue;
        image img;
        prt_test_image(&ctx, sc, env, cam, d, orders[i], PRT_SHADING_VERTEX, &img);
        err[orders[i]] = error_of(&img, ref);
        printf(" L%d %.4f+-%.4f", orders[i], err[orders[i]], last_sigma);
        image_free(&img);
    }
    printf("\n");
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    const char *rep = getenv("BOUNCE_PRT_REPORT");
    report = rep && (atoi(rep) || !strcmp(rep, "noise"));
    bool noise_only = rep && !strcmp(rep, "noise"); // BOUNCE_PRT_REPORT=noise: only the bake-noise table
    if (report) W = 192, H = 108;
    gpu_test_init(&ctx, false);
    scene sc;
    CHECK(scene_builtin("prt-object", &sc) == BN_OK);
    render_camera cam;
    CHECK(camera_from_scene(&sc, -1, W, H, &cam) == BN_OK);
    uint32_t rays = 1024, spp = report ? 1024 : 128;
    int max_order = report ? 8 : 6;
    const int orders_test[] = {2, 4, 6}, orders_report[] = {1, 2, 3, 4, 5, 6, 8};
    const int *orders = report ? orders_report : orders_test;
    int norders = report ? 7 : 3;
    prt_data shadowed = {0}, inter = {0}, inter2 = {0};
    if (!noise_only) {
        bake(&sc, PRT_SHADOWED, max_order, 0, rays, &shadowed);
        bake(&sc, PRT_INTERREFLECTED, max_order, 1, rays, &inter);
    }
    if (report && !noise_only) bake(&sc, PRT_INTERREFLECTED, max_order, 2, rays, &inter2);
    const char *maps[] = {"sky:sun=0", "white", "studio", "shared:env/polyhaven_apartment_512.exr", "shared:env/blender_courtyard.exr"};
    int nmaps = noise_only ? 0 : report ? 5 : 1;
    printf("relative error against the path tracer (%ux%u, %u spp), noise removed:\n", W, H, spp);
    for (int m = 0; m < nmaps; m++) {
        image env = {0};
        if (!strncmp(maps[m], "shared:", 7)) {
            const char *p = test_shared(maps[m] + 7);
            if (!p || envmap_open(p, 512, &env) != BN_OK) continue;
        } else {
            CHECK(envmap_open(maps[m], 256, &env) == BN_OK);
        }
        reference r0, r1;
        path_reference(&sc, &env, &cam, 0, false, spp, &r0);
        path_reference(&sc, &env, &cam, 1, false, spp, &r1);
        double e_sh[11] = {0}, e_in[11] = {0}, e_sh1[11] = {0};
        const char *name = strrchr(maps[m], '/') ? strrchr(maps[m], '/') + 1 : maps[m];
        sweep(name, &sc, &env, &cam, &shadowed, &r0, max_order, orders, norders, e_sh);
        sweep(name, &sc, &env, &cam, &inter, &r1, max_order, orders, norders, e_in);
        if (report) {
            reference r2;
            double e_in2[11] = {0};
            path_reference(&sc, &env, &cam, 2, false, spp, &r2);
            printf("  (2 bounces)");
            sweep(name, &sc, &env, &cam, &inter2, &r2, max_order, orders, norders, e_in2);
            reference_free(&r2);
        }
        // Shadowed transport against the one-bounce reference: what interreflection adds.
        printf("  %-22s %-16s (vs path --bounces 1) |", name, "shadowed");
        image img;
        prt_test_image(&ctx, &sc, &env, &cam, &shadowed, max_order, PRT_SHADING_VERTEX, &img);
        e_sh1[max_order] = error_of(&img, &r1);
        printf(" L%d %.4f\n", max_order, e_sh1[max_order]);
        image_free(&img);
        if (m == 0) {
            // Low-frequency map: the error falls as the order rises and ends small; interreflection is what closes
            // the gap to the one-bounce reference. Bounds: about 3x the measured values (0.9 % for both at order 6,
            // each +-0.3 % from the reference's noise, see the +- printed; docs/prt.md), so that the bake's own
            // noise and the estimate's spread cannot fail them, while a wrong visibility or bounce (15 % without
            // interreflection) does.
            CHECK(e_sh[6] < e_sh[2] && e_sh[4] < e_sh[2], "shadowed error does not fall: %g %g %g", e_sh[2], e_sh[4], e_sh[6]);
            CHECK(e_in[6] < e_in[2], "interreflected error does not fall: %g %g", e_in[2], e_in[6]);
            CHECK(e_sh[6] < 0.03, "shadowed order 6 error %g", e_sh[6]);
            CHECK(e_in[6] < 0.03, "interreflected order 6 error %g", e_in[6]);
            CHECK(e_in[6] < 0.5 * e_sh1[max_order], "interreflection: %g vs %g without", e_in[6], e_sh1[max_order]);
        }
        reference_free(&r0), reference_free(&r1);
        image_free(&env);
    }
    prt_data_free(&shadowed), prt_data_free(&inter), prt_data_free(&inter2);

    if (report) {
        // The bake's noise in the image (two seeds, relative RMS difference / sqrt 2 over the object's pixels) against
        // the rays per vertex, shadowed order 6 on the low-frequency sky: what the default S is chosen against.
        image env;
        CHECK(envmap_open("sky:sun=0", 256, &env) == BN_OK);
        uint8_t *mask = malloc((size_t)W * H);
        make_mask(&sc, &cam, mask);
        uint32_t ss[] = {64, 256, 1024, 4096};
        for (int i = 0; i < 4; i++) {
            image a, b;
            prt_data d1, d2;
            bake(&sc, PRT_SHADOWED, 6, 0, ss[i], &d1);
            prt_settings st = d1.settings;
            st.seed = 2;
            CHECK(prt_bake_scene(&ctx, &sc, &st, &(prt_bake_desc){.quiet = true}, &d2, NULL) == BN_OK);
            prt_test_image(&ctx, &sc, &env, &cam, &d1, 6, PRT_SHADING_VERTEX, &a);
            prt_test_image(&ctx, &sc, &env, &cam, &d2, 6, PRT_SHADING_VERTEX, &b);
            double se = 0, sum = 0;
            size_t n = 0;
            for (size_t p = 0; p < (size_t)W * H; p++)
                if (mask[p])
                    for (int c = 0; c < 3; c++) {
                        double d = a.px[4 * p + c] - b.px[4 * p + c];
                        se += d * d, sum += fabs(a.px[4 * p + c]), n++;
                    }
            printf("  bake noise, shadowed order 6, %4u rays: %.5f of the mean radiance\n", ss[i], sqrt(se / n / 2) / (sum / n));
            image_free(&a), image_free(&b);
            prt_data_free(&d1), prt_data_free(&d2);
        }
        free(mask);
        image_free(&env);
    }

    if (noise_only) {
        scene_free(&sc);
        gpu_test_finish(&ctx);
        return check_report();
    }
    // Glossy: measured 5.3 % at order 4 (20.6 % at order 2): bound 10 %. The knot made of metal (rho_d = 0, rho_s = base = 0.9) of roughness 0.7 (Phong exponent 6.3), against the
    // path tracer with the same BRDF, --bounces 0; per-vertex and per-pixel shading.
    sc.materials[0].metallic = 1, sc.materials[0].roughness = 0.7f;
    for (int c = 0; c < 3; c++) sc.materials[0].base_color[c] = 0.9f;
    scene_update_derived(&sc);
    image env;
    CHECK(envmap_open("sky:sun=0", 256, &env) == BN_OK);
    reference rg;
    path_reference(&sc, &env, &cam, 0, true, spp, &rg);
    int gmax = report ? 5 : 4;
    prt_data glossy;
    bake(&sc, PRT_GLOSSY, gmax, 0, rays, &glossy);
    double e_g[11] = {0};
    const int gorders_test[] = {2, 4}, gorders_report[] = {1, 2, 3, 4, 5};
    sweep("sky:sun=0 (metal knot)", &sc, &env, &cam, &glossy, &rg, gmax, report ? gorders_report : gorders_test, report ? 5 : 2, e_g);
    image px;
    prt_test_image(&ctx, &sc, &env, &cam, &glossy, gmax, PRT_SHADING_PIXEL, &px);
    double e_px = error_of(&px, &rg);
    printf("  glossy order %d per-pixel shading: %.4f (per-vertex %.4f)\n", gmax, e_px, e_g[gmax]);
    // The lobe's normalisation: the two common Phong normalisations, (e+2)/(2pi) (Lewis 1994, bounce's) and
    // (e+1)/(2pi), differ by the factor (e+1)/(e+2) = 0.88 at e = 6.33, which an RMS bound loose enough for SH
    // truncation cannot see. The least-squares gain k = sum(prt ref) / sum(prt^2) between the per-pixel PRT image
    // and the reference (geometry pixels) can: truncation moves light around the lobe but keeps its total, so k is
    // near 1 for the right normalisation and near (e+2)/(e+1) = 1.14 for the other. The bound, half that gap,
    // tells them apart by construction.
    {
        double e = brdf_exponent_from_roughness(sc.materials[0].roughness), pr = 0, pp = 0;
        for (size_t i = 0; i < (size_t)cam.width * cam.height; i++)
            for (int c = 0; rg.mask[i] && c < 3; c++) pr += (double)px.px[4 * i + c] * rg.mean.px[4 * i + c], pp += (double)px.px[4 * i + c] * px.px[4 * i + c];
        double k = pr / pp, gap = 1 / (e + 1);
        printf("  glossy gain PRT -> path: %.4f (the other normalisation would give %.4f; bound 1 +- %.4f)\n", k,
               (e + 2) / (e + 1), gap / 2);
        CHECK(fabs(k - 1) < gap / 2, "glossy gain %.4f: the lobe's normalisation (e = %.2f) is off", k, e);
    }
    CHECK(e_g[4] < e_g[2], "glossy error does not fall: %g %g", e_g[2], e_g[4]);
    CHECK(e_g[4] < 0.1, "glossy order 4 error %g", e_g[4]);
    CHECK(e_px < 0.1, "glossy per-pixel error %g", e_px);
    image_free(&px);
    prt_data_free(&glossy);
    reference_free(&rg);
    image_free(&env);
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
