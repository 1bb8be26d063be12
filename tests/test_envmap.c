// Environment maps: the lat-long convention's anchors and round trip, texel solid angles, constant maps,
// strict spec parsing, the sky's sun illuminance at several resolutions, the studio lights' power, and the
// OpenEXR lat-long conversion against OpenEXR's own direction formulas.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core/util.h"
#include "image/envmap.h"

#define TEST_RNG_SEED 0x243f6a8885a308d3ull
#include "test_rng.h"
static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void test_convention(void)
{
    double d[3];
    envmap_dir_d(0.5, 0.5, d);
    CHECK(fabs(d[0]) < 1e-15 && fabs(d[1]) < 1e-15 && fabs(d[2] + 1) < 1e-15, "centre looks down -Z");
    envmap_dir_d(0.75, 0.5, d);
    CHECK(fabs(d[0] - 1) < 1e-15 && fabs(d[2]) < 1e-15, "u = 0.75 looks at +X");
    envmap_dir_d(0.25, 0.5, d);
    CHECK(fabs(d[0] + 1) < 1e-15, "u = 0.25 looks at -X");
    envmap_dir_d(0.0, 0.5, d);
    CHECK(fabs(d[2] - 1) < 1e-15, "u = 0 looks at +Z");
    envmap_dir_d(0.3, 0.0, d);
    CHECK(fabs(d[1] - 1) < 1e-15, "v = 0 (top row) is +Y");
    envmap_dir_d(0.3, 1.0, d);
    CHECK(fabs(d[1] + 1) < 1e-15, "v = 1 is -Y");
    // Round trips.
    double worst = 0, worst_uv = 0;
    for (int i = 0; i < 100000; i++) {
        double dir[3], u, v, back[3];
        random_dir(dir);
        envmap_uv_d(dir, &u, &v);
        CHECK(u >= 0 && u < 1 && v >= 0 && v <= 1);
        envmap_dir_d(u, v, back);
        worst = fmax(worst, fabs(1 - dot(dir, back)));
        double u0 = urand(), v0 = 0.001 + 0.998 * urand(), u1, v1;
        envmap_dir_d(u0, v0, back);
        envmap_uv_d(back, &u1, &v1);
        worst_uv = fmax(worst_uv, fmax(fmin(fabs(u1 - u0), 1 - fabs(u1 - u0)), fabs(v1 - v0)));
    }
    CHECK(worst < 1e-14, "dir -> uv -> dir: 1 - cos = %.3g", worst);
    CHECK(worst_uv < 1e-12, "uv -> dir -> uv: %.3g", worst_uv);
    float fu, fv;
    envmap_uv(v3(1, 0, 0), &fu, &fv);
    CHECK(fabsf(fu - 0.75f) < 1e-6f && fabsf(fv - 0.5f) < 1e-6f);
    vec3 fd = envmap_dir(0.5f, 0.5f);
    CHECK(fabsf(fd.z + 1) < 1e-6f);
    // Exact texel solid angles sum to 4 pi.
    for (uint32_t h = 1; h <= 1024; h *= 4) {
        double s = 0;
        for (uint32_t y = 0; y < h; y++) s += 2 * h * envmap_texel_solid_angle_sr(2 * h, h, y);
        CHECK_NEAR(s, 4 * M_PI, 1e-12);
    }
}

static int errors_of(const char *spec)
{
    image img;
    int before = log_error_count();
    bn_result r = envmap_open(spec, 64, &img);
    int n = log_error_count() - before;
    if (r == BN_OK) image_free(&img);
    return r == BN_EINPUT ? n : -1;
}

static void test_constant_and_specs(void)
{
    const char *specs[3] = {"white", "white:2.5", "constant:0.1,0.2,3e-5"};
    float want[3][3] = {{1, 1, 1}, {2.5f, 2.5f, 2.5f}, {0.1f, 0.2f, 3e-5f}};
    for (int s = 0; s < 3; s++) {
        image img;
        CHECK(envmap_open(specs[s], 0, &img) == BN_OK && img.width == 512 && img.height == 256, "%s", specs[s]);
        int bad = 0;
        for (size_t i = 0; img.px && i < (size_t)img.width * img.height; i++)
            for (int c = 0; c < 4; c++) bad += img.px[4 * i + c] != (c < 3 ? want[s][c] : 1.0f);
        CHECK(bad == 0, "%s: %d texels not exactly the constant", specs[s], bad);
        image_free(&img);
    }
    CHECK(envmap_spec_is_generated("sky") && envmap_spec_is_generated("studio:key=3") &&
          envmap_spec_is_generated("white") && !envmap_spec_is_generated("sky.exr") &&
          !envmap_spec_is_generated("maps/white"));
    const char *bad_specs[] = {"sky:foo=1",   "sky:sun=abc", "sky:sun=-1", "sky:sun=1,sun=2", "sky:elev=91",
                               "sky:",        "sky:sun",     "sky:sun=1,", "sky:,sun=1",      "white:x",
                               "white:-1",    "constant",    "constant:1,2", "constant:1,2,-3", "constant:1,2,3,4",
                               "studio:key",  "studio:key=1,bogus=2", "studio:room=nan", "no/such/file.exr", ""};
    for (size_t i = 0; i < sizeof bad_specs / sizeof *bad_specs; i++)
        CHECK(errors_of(bad_specs[i]) == 1, "'%s' must be refused with one error line", bad_specs[i]);
    image img;
    int before = log_error_count();
    CHECK(envmap_open("sky", 7, &img) == BN_EINPUT && log_error_count() - before == 1, "odd width refused");
    vec3 s;
    CHECK(envmap_sky_sun_direction("sky:elev=35,azim=30", &s));
    double e = 35 * M_PI / 180, a = 30 * M_PI / 180;
    CHECK(fabsf(s.x - (float)(cos(e) * sin(a))) < 1e-6f && fabsf(s.y - (float)sin(e)) < 1e-6f &&
          fabsf(s.z + (float)(cos(e) * cos(a))) < 1e-6f);
    before = log_error_count();
    CHECK(!envmap_sky_sun_direction("sky:bad=1", &s) && !envmap_sky_sun_direction("white", &s) &&
          log_error_count() == before, "sun direction of a non-sky spec: false, silent");
}

// Illuminance at normal incidence towards `to_sun` of map `img`, with the midpoint solid angle of the brief:
// E = sum over texels of L cos(angle to the sun)^+ (2pi/W)(pi/H) sin(theta_centre).
static double illuminance(const image *img, const double to_sun[3], double centroid[3])
{
    double e = 0;
    centroid[0] = centroid[1] = centroid[2] = 0;
    for (uint32_t y = 0; y < img->height; y++) {
        double th = M_PI * (y + 0.5) / img->height, dw = (2 * M_PI / img->width) * (M_PI / img->height) * sin(th);
        for (uint32_t x = 0; x < img->width; x++) {
            double d[3];
            envmap_dir_d((x + 0.5) / img->width, (y + 0.5) / img->height, d);
            double c = dot(d, to_sun), L = image_at(img, x, y)[1];
            if (c > 0) e += L * c * dw;
            for (int k = 0; k < 3; k++) centroid[k] += L * dw * d[k];
        }
    }
    return e;
}

static void test_sky(void)
{
    struct { const char *spec; double illum, sun_deg, elev, azim; } cases[] = {
        {"sky:sky=0,ground=0", 10, 0.53, 35, 30},
        {"sky:sky=0,ground=0,illum=3,elev=89.9,azim=0", 3, 0.53, 89.9, 0}, // the pole
        {"sky:sky=0,ground=0,azim=180,elev=10", 10, 0.53, 10, 180},       // the u = 0/1 seam
        {"sky:sky=0,ground=0,sun=5,elev=60,azim=-75", 10, 5, 60, -75},
        {"sky:sky=0,ground=0,sun=0.05,elev=20", 10, 0.05, 20, 30},
    };
    uint32_t widths[] = {32, 64, 256, 1024, 2048};
    double worst = 0, worst_dir = 0;
    for (size_t c = 0; c < sizeof cases / sizeof *cases; c++) {
        double e = cases[c].elev * M_PI / 180, a = cases[c].azim * M_PI / 180;
        double s[3] = {cos(e) * sin(a), sin(e), -cos(e) * cos(a)};
        for (size_t w = 0; w < sizeof widths / sizeof *widths; w++) {
            image img;
            double t0 = time_now_s();
            CHECK(envmap_open(cases[c].spec, widths[w], &img) == BN_OK);
            double ms = 1e3 * (time_now_s() - t0), cen[3];
            double E = illuminance(&img, s, cen), len = sqrt(dot(cen, cen));
            double rel = fabs(E / cases[c].illum - 1), ang = acos(fmin(1.0, dot(cen, s) / len)) * 180 / M_PI;
            CHECK(rel < 0.01, "%s W=%u: E = %.6g, want %.6g", cases[c].spec, widths[w], E, cases[c].illum);
            // The power's centroid points at the sun within a texel (180/H degrees).
            CHECK(ang < 180.0 / (widths[w] / 2), "%s W=%u: centroid %.3f deg from the sun", cases[c].spec, widths[w],
                  ang);
            worst = fmax(worst, rel);
            worst_dir = fmax(worst_dir, ang * widths[w] / 360.0);
            if (c == 0) printf("sky W=%-5u E error %.2e, centroid %.4f deg off, %.1f ms\n", widths[w], rel, ang, ms);
            image_free(&img);
        }
    }
    printf("sky sun illuminance: worst relative error %.2e over %zu cases x %zu widths; centroid within %.3f texel\n",
           worst, sizeof cases / sizeof *cases, sizeof widths / sizeof *widths, worst_dir);
    // The default sky: sky above, darker ground below, the brightest texel holds the sun.
    image img;
    CHECK(envmap_open("sky", 256, &img) == BN_OK);
    float *up = image_at(&img, 10, 0), *down = image_at(&img, 10, 127);
    CHECK(up[2] > down[2] && down[0] < 0.35f && down[1] < up[1], "sky above, darker ground below");
    vec3 to_sun;
    CHECK(envmap_sky_sun_direction("sky", &to_sun));
    float u, v;
    envmap_uv(to_sun, &u, &v);
    uint32_t bx = 0, by = 0;
    for (uint32_t y = 0; y < img.height; y++)
        for (uint32_t x = 0; x < img.width; x++)
            if (image_at(&img, x, y)[1] > image_at(&img, bx, by)[1]) bx = x, by = y;
    CHECK(bx == (uint32_t)(u * img.width) && by == (uint32_t)(v * img.height), "brightest texel (%u,%u) at the sun",
          bx, by);
    image_free(&img);
}

static void test_studio(void)
{
    const envmap_studio *st = &envmap_studio_default;
    double want = 0;
    for (int i = 0; i < 3; i++) want += (st->light[i].radiance - st->room) * envmap_studio_light_solid_angle_sr(&st->light[i]);
    uint32_t widths[] = {64, 256, 1024};
    for (size_t w = 0; w < 3; w++) {
        image img;
        CHECK(envmap_open("studio", widths[w], &img) == BN_OK);
        double sum = 0;
        for (uint32_t y = 0; img.px && y < img.height; y++) {
            double om = envmap_texel_solid_angle_sr(img.width, img.height, y);
            for (uint32_t x = 0; x < img.width; x++) sum += (image_at(&img, x, y)[0] - st->room) * om;
        }
        double rel = fabs(sum / want - 1);
        // Edge texels hold 16 x 16 sampled coverage; the sampling error of the power is far below 0.5%.
        CHECK(rel < 0.005, "studio W=%u: light power %.6g, closed form %.6g", widths[w], sum, want);
        printf("studio W=%-5u light power error %.2e\n", widths[w], rel);
        // Straight down is room.
        CHECK(image_at(&img, 0, img.height - 1)[0] == (float)st->room);
        image_free(&img);
    }
    image img;
    CHECK(envmap_open("studio:key=0.5,fill=0.5,rim=0.5,room=0.5", 64, &img) == BN_OK);
    int bad = 0;
    for (size_t i = 0; img.px && i < (size_t)64 * 32; i++) bad += img.px[4 * i] != 0.5f;
    CHECK(bad == 0, "lights of the room's radiance vanish");
    image_free(&img);
}

// A map in OpenEXR's lat-long convention, made from OpenEXR's pixel -> direction formula (ImfEnvmap.cpp:
// latitude = -pi (y/(H-1) - 1/2), longitude = -2pi (x/(W-1) - 1/2), dir = (sin lon cos lat, sin lat,
// cos lon cos lat)), holding a smooth function of the direction; converted, it must hold the same function at
// our texel centres.
static double smooth_f(const double d[3], int c) { return 1.0 + 0.5 * d[c] + 0.25 * d[(c + 1) % 3] * d[(c + 2) % 3]; }

static void test_openexr_latlong(void)
{
    image src, dst;
    uint32_t w = 512, h = 256;
    CHECK(image_alloc(&src, w, h, "openexr latlong") == BN_OK);
    for (uint32_t y = 0; y < h; y++) {
        for (uint32_t x = 0; x < w; x++) {
            double lat = -M_PI * ((double)y / (h - 1) - 0.5), lon = -2 * M_PI * ((double)x / (w - 1) - 0.5);
            double d[3] = {sin(lon) * cos(lat), sin(lat), cos(lon) * cos(lat)};
            float *p = image_at(&src, x, y);
            for (int c = 0; c < 3; c++) p[c] = (float)smooth_f(d, c);
            p[3] = 1;
        }
    }
    CHECK(envmap_from_openexr_latlong(&src, &dst) == BN_OK);
    double worst = 0;
    for (uint32_t y = 0; y < h; y++) {
        for (uint32_t x = 0; x < w; x++) {
            double d[3];
            envmap_dir_d((x + 0.5) / w, (y + 0.5) / h, d);
            for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(image_at(&dst, x, y)[c] - smooth_f(d, c)));
        }
    }
    // Bilinear interpolation of a function with second derivatives <= 1 over texels of pi/256 rad:
    // error <= (1/8) h^2 |f''| ~ 2e-5 (plus float rounding).
    CHECK(worst < 1e-4, "OpenEXR lat-long conversion error %.3g", worst);
    image_free(&src);
    image_free(&dst);
}

int main(void)
{
    test_convention();
    test_constant_and_specs();
    test_sky();
    test_studio();
    test_openexr_latlong();
    return check_report();
}
