// SH reference on the shared environment maps (../shared/data/env): float projection against the double reference,
// exact texel-permuting rotation, automatic window. Skips when the data is absent; maps that image_load cannot
// read are reported and left out (the test skips when none loads).
// BOUNCE_SH_REPORT=1 also prints the ringing table of docs/sh.md (orders 3/5/10, every window; slower).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "image/image.h"
#include "sh/sh.h"

static const char *const k_maps[] = {
    "blender_city.exr",          "blender_courtyard.exr",      "blender_interior.exr",       "blender_studio.exr",
    "blender_sunrise.exr",       "blender_sunset.exr",         "polyhaven_apartment_512.exr", "polyhaven_bridge_512.exr",
    "polyhaven_dawn_512.exr",    "polyhaven_lobby_512.exr",    "polyhaven_park_512.exr",     "polyhaven_sky_512.exr",
    "polyhaven_venice_512.exr",  "polyhaven_warehouse_512.exr", "spot1Lux.hdr",               "moonless_golf_1k.hdr",
    "venice_sunset_1k.hdr"};

static double channel_max(const sh_coeffs *c, int ch)
{
    double m = 0;
    for (int k = 0; k < sh_count(c->order); k++) m = fmax(m, fabs(c->c[k][ch]));
    return m;
}

// 2x2 box average (W and H even): a quarter of the work for the slower checks.
static bool half_size(const image *in, image *out)
{
    if (image_alloc(out, in->width / 2, in->height / 2, "half map") != BN_OK) return false;
    for (uint32_t j = 0; j < out->height; j++)
        for (uint32_t i = 0; i < out->width; i++)
            for (int ch = 0; ch < 4; ch++)
                image_at(out, i, j)[ch] = 0.25f * (image_at(in, 2 * i, 2 * j)[ch] + image_at(in, 2 * i + 1, 2 * j)[ch] +
                                                   image_at(in, 2 * i, 2 * j + 1)[ch] + image_at(in, 2 * i + 1, 2 * j + 1)[ch]);
    return true;
}

static void report(const char *name, const image *img)
{
    const int orders[3] = {3, 5, 10};
    sh_coeffs c10;
    BN_CHECK(sh_project_latlong_d(10, img, name, &c10) == BN_OK);
    for (int oi = 0; oi < 3; oi++) {
        sh_coeffs c = c10;
        c.order = orders[oi];
        const sh_window ws[4] = {{SH_WINDOW_NONE, 0}, {SH_WINDOW_SLOAN, SH_SLOAN_DEFAULT_LAMBDA}, {SH_WINDOW_HANN, 0},
                                 {SH_WINDOW_LANCZOS, 0}};
        for (int wi = 0; wi < 5; wi++) {
            sh_window w = wi < 4 ? ws[wi] : (sh_window){SH_WINDOW_SLOAN, 0};
            if (wi == 4) sh_window_auto(&c, SH_WINDOW_SLOAN, false, &w, NULL);
            sh_coeffs cw = c;
            sh_window_apply(&w, &cw);
            sh_ringing r;
            BN_CHECK(sh_ringing_latlong(&cw, img, name, &r) == BN_OK);
            double rel = INFINITY, neg = 0, l2 = 0;
            for (int ch = 0; ch < 3; ch++) {
                rel = fmin(rel, r.min_value[ch] / (c.c[0][ch] / sqrt(4 * M_PI)));
                neg = fmax(neg, r.negative_fraction[ch]);
                l2 = fmax(l2, r.l2_error[ch]);
            }
            printf("  %s L=%2d %-8s param %-9.4g min/mean %8.3f  negative fraction %.4f  L2 error %.3f\n", name, c.order,
                   wi == 4 ? "auto" : sh_window_name(w.kind), w.param, rel, neg, l2);
        }
        sh_coeffs e;
        sh_irradiance(&c, &e);
        double mv[3], md[3][3], rel = INFINITY;
        sh_find_min(&e, mv, md);
        for (int ch = 0; ch < 3; ch++) rel = fmin(rel, mv[ch] / (c.c[0][ch] * sqrt(M_PI)));
        sh_window wi;
        bool ok = sh_window_auto(&c, SH_WINDOW_SLOAN, true, &wi, NULL);
        printf("  %s L=%2d irradiance min E / mean E %.4f, auto sloan for E: %s lambda %.4g\n", name, c.order, rel,
               ok ? "ok" : "impossible", wi.param);
    }
}

int main(void)
{
    const char *dir = test_shared_or_skip("env");
    bool full = getenv("BOUNCE_SH_REPORT") && atoi(getenv("BOUNCE_SH_REPORT")) > 0;
    int loaded = 0;
    for (size_t mi = 0; mi < sizeof k_maps / sizeof k_maps[0]; mi++) {
        char path[4200];
        snprintf(path, sizeof path, "%s/%s", dir, k_maps[mi]);
        image img;
        image_load_info info;
        if (image_load(path, NULL, &img, &info) != BN_OK) {
            printf("%s: not loaded (the line above says why); left out\n", k_maps[mi]);
            continue;
        }
        loaded++;

        // Float projection (2 threads) against the double reference at order 10: the figures of test_sh.
        sh_coeffs cd, cf;
        CHECK(sh_project_latlong_d(10, &img, path, &cd) == BN_OK);
        CHECK(sh_project_latlong_f(10, &img, 2, path, &cf) == BN_OK);
        double rel_big = 0, rel_max = 0;
        for (int ch = 0; ch < 3; ch++) {
            double big = channel_max(&cd, ch);
            for (int k = 0; k < 100; k++) {
                double e = fabs(cf.c[k][ch] - cd.c[k][ch]);
                if (fabs(cd.c[k][ch]) >= 0.1 * big) rel_big = fmax(rel_big, e / fabs(cd.c[k][ch]));
                rel_max = fmax(rel_max, e / big);
            }
        }
        printf("%s %ux%u: L00 = (%.5g, %.5g, %.5g); float vs double at order 10: %.2e relative (>= max/10), %.2e of max\n",
               k_maps[mi], img.width, img.height, cd.c[0][0], cd.c[0][1], cd.c[0][2], rel_big, rel_max);
        CHECK(rel_big < 1e-5, "%s: %.3g", k_maps[mi], rel_big);
        CHECK(rel_max < 4e-6, "%s: %.3g", k_maps[mi], rel_max);

        image small;
        BN_CHECK(half_size(&img, &small));
        // yaw +90 degrees shifts the map left by W/4 and permutes its texels: exact to rounding (test_sh).
        image shifted;
        BN_CHECK(image_alloc(&shifted, small.width, small.height, "shifted") == BN_OK);
        for (uint32_t j = 0; j < small.height; j++)
            for (uint32_t i = 0; i < small.width; i++)
                memcpy(image_at(&shifted, (i + 3 * small.width / 4) % small.width, j), image_at(&small, i, j), 16);
        sh_coeffs cs, csh, rot;
        CHECK(sh_project_latlong_d(10, &small, path, &cs) == BN_OK);
        CHECK(sh_project_latlong_d(10, &shifted, path, &csh) == BN_OK);
        double R[3][3];
        sh_rotation_matrix_euler_deg(90, 0, 0, R);
        sh_rotation r;
        sh_rotation_init(&r, 10, R);
        sh_rotation_apply(&r, &cs, &rot);
        double worst = 0;
        for (int ch = 0; ch < 3; ch++)
            for (int k = 0; k < 100; k++) worst = fmax(worst, fabs(rot.c[k][ch] - csh.c[k][ch]) / channel_max(&cs, ch));
        CHECK(worst < 1e-12, "%s: rotated coefficients vs projection of the rotated map: %.3g", k_maps[mi], worst);
        image_free(&shifted);

        // The automatic window leaves no negative texel, and a 0.1% weaker one rings again (order 5).
        sh_coeffs c5 = cs;
        c5.order = 5;
        sh_window w;
        sh_auto_window_info ai;
        CHECK(sh_window_auto(&c5, SH_WINDOW_SLOAN, false, &w, &ai), "%s", k_maps[mi]);
        sh_coeffs cw = c5;
        sh_window_apply(&w, &cw);
        sh_ringing rg;
        CHECK(sh_ringing_latlong(&cw, &small, path, &rg) == BN_OK);
        CHECK(rg.negative_fraction[0] == 0 && rg.negative_fraction[1] == 0 && rg.negative_fraction[2] == 0, "%s",
              k_maps[mi]);
        if (w.param > 0) {
            sh_window weaker = {SH_WINDOW_SLOAN, w.param * 0.999};
            cw = c5;
            sh_window_apply(&weaker, &cw);
            double mv[3], md[3][3];
            sh_find_min(&cw, mv, md);
            CHECK(fmin(mv[0], fmin(mv[1], mv[2])) < 0, "%s: the auto window is not the weakest", k_maps[mi]);
        }
        printf("  %s: yaw-90 rotation vs re-projection %.2e of max; auto sloan (order 5) lambda %.4g, min %.2e\n",
               k_maps[mi], worst, w.param, ai.min_value);
        image_free(&small);
        if (full) report(k_maps[mi], &img);
        image_free(&img);
    }
    if (loaded == 0) test_skip("no shared environment map could be loaded");
    printf("%d of %zu shared maps loaded\n", loaded, sizeof k_maps / sizeof k_maps[0]);
    return check_report();
}
