// Environment decomposition (image/env_decompose.h): a generated sky's disc sun is found with its direction,
// solid angle and illuminance; the extracted light plus the remainder reproduce the map's irradiance within the
// bounds the header derives; a sun across the u = 0 seam and one across the pole are one source; two suns are both
// found, the more powerful first; maps without a
// compact source give nothing; bad parameters are refused. With the argument "shared": the sun of the shared
// sun-lit HDRs.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "image/env_decompose.h"
#include "image/envmap.h"

#define TEST_RNG_SEED 0x5eed5eed12345678ull
#include "test_rng.h"

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static double angle_deg(const double a[3], const double b[3]) { return acos(fmax(-1.0, fmin(1.0, dot3(a, b)))) * 180 / M_PI; }
static double max_luma(const image *m)
{
    double y = 0;
    for (size_t i = 0; i < (size_t)m->width * m->height; i++)
        y = fmax(y, 0.2126 * m->px[4 * i] + 0.7152 * m->px[4 * i + 1] + 0.0722 * m->px[4 * i + 2]);
    return y;
}

// E_map(n) = E_rem(n) + E max(0, n.d) + delta(n) (env_decompose.h), for `count` random normals plus normals whose
// horizon passes through the source (where the clamped cosine bends across it): |delta| within error_linear where
// the whole source is above n's horizon, within error_bound elsewhere, plus rounding (float texels summed in
// double, the fill stored as float: 1e-6 of the irradiance covers both with margin).
static void check_identity(const image *map, const image *rem, const env_decomposition *dec, int count, const char *what)
{
    int linear = 0, bent = 0, fails = 0;
    double worst_linear = 0, worst_bent = 0;
    for (int i = 0; i < count; i++) {
        double n[3];
        random_dir(n);
        if (i % 3 == 0 && dec->count) { // a normal at 90 degrees +- the radius from the brightest source
            const env_light_source *L = &dec->light[0];
            double t[3] = {-L->dir[2], 0, L->dir[0]}, tl = sqrt(t[0] * t[0] + t[2] * t[2]);
            if (tl < 1e-6) t[0] = 1, t[2] = 0, tl = 1;
            double a = (90 + (2 * urand() - 1) * L->radius_deg) * M_PI / 180;
            for (int k = 0; k < 3; k++) n[k] = cos(a) * L->dir[k] + sin(a) * t[k] / tl;
        }
        double e_map[3], e_rem[3];
        CHECK(env_irradiance_d(map, n, e_map) == BN_OK && env_irradiance_d(rem, n, e_rem) == BN_OK);
        for (int c = 0; c < 3; c++) {
            double lights = 0, allowed = 0;
            bool all_linear = true;
            for (int s = 0; s < dec->count; s++) {
                const env_light_source *L = &dec->light[s];
                double nd = dot3(n, L->dir);
                lights += L->illuminance[c] * fmax(0.0, nd);
                // Above: the clamped cosine is linear over the source; below: both sides are 0; across: the bound.
                double sr = sin(L->radius_deg * M_PI / 180);
                bool across = nd < sr && nd > -sr;
                all_linear &= !across;
                allowed += across ? L->error_bound[c] : nd >= sr ? L->error_linear[c] : 0;
            }
            double delta = fabs(e_map[c] - e_rem[c] - lights), tol = allowed + 1e-6 * (fabs(e_map[c]) + lights);
            if (delta > tol) fails++;
            double ratio = delta / tol;
            if (all_linear) linear++, worst_linear = fmax(worst_linear, ratio);
            else bent++, worst_bent = fmax(worst_bent, ratio);
        }
    }
    CHECK(fails == 0, "%s: %d of %d channel-normals off the identity", what, fails, 3 * count);
    printf("  %s: identity over %d channel-normals (%d with a source across the horizon): worst |delta| / allowed = "
           "%.3g (source above or below), %.3g (across)\n", what, linear + bent, bent, worst_linear, worst_bent);
}

// The generated sky with a 3 degree sun at 512 x 256 (texels 0.70 degrees: whole texels inside the disc).
static void test_sky_sun(double elev, double azim, const char *what)
{
    envmap_sky sky = envmap_sky_default;
    sky.sun_deg = 3, sky.elev_deg = elev, sky.azim_deg = azim;
    image map, rem;
    CHECK(envmap_sky_generate(&sky, 512, &map) == BN_OK);
    env_decomposition dec;
    CHECK(env_decompose(&map, NULL, &dec, &rem) == BN_OK);
    CHECK(dec.count == 1, "%s: %d sources (of %d candidates)", what, dec.count, dec.candidates);
    if (dec.count != 1) goto done;
    const env_light_source *L = &dec.light[0];
    vec3 s = envmap_sky_to_sun(&sky);
    double to_sun[3] = {s.x, s.y, s.z}, delta = sky.sun_deg / 2 * M_PI / 180;
    double disc_sr = 2 * M_PI * (1 - cos(delta)), L_sun = sky.illum / (M_PI * sin(delta) * sin(delta));
    // Direction: the coverage-weighted centroid of a symmetric disc; half a texel (0.35 degrees) bounds any
    // texel-level bias of the coverage grid.
    CHECK(angle_deg(L->dir, to_sun) < 0.5 * 180.0 / 256, "%s: direction %.4f degrees off", what, angle_deg(L->dir, to_sun));
    // Illuminance: the sky the disc hides (at most the brightest sky radiance, 1 here, over the disc) and the fill's
    // difference from the sky under the region (at most the same over the region) go into E; the cosine over the
    // disc varies by at most 1 - cos(delta) ~ delta^2 / 2 of E, which the texel sum can get wrong at most by.
    double sky_max = 1.0, tol_e = sky_max * (disc_sr + L->region_sr) + sky.illum * delta * delta / 2;
    CHECK_NEAR(L->illuminance_y, sky.illum, tol_e);
    for (int c = 0; c < 3; c++) CHECK_NEAR(L->illuminance[c], sky.illum, tol_e + L->error_linear[c]);
    // Solid angle of a uniform source of the peak radiance. The generator scales its coverages so that they sum to
    // the disc's solid angle, so a fully covered texel holds scale x L_sun (scale within a fraction of a percent of
    // 1): the source of the map's peak radiance P and the disc's power has Omega_disc L_sun / P. Off that by the same
    // sky terms as E, relative to L_sun Omega_disc, and the sky's share of the peak texel (at most sky_max / P).
    double peak = max_luma(&map), want_sr = disc_sr * L_sun / peak;
    double tol_sr = want_sr * (sky_max * (disc_sr + L->region_sr) / (L_sun * disc_sr) + 2 * sky_max / peak);
    CHECK_NEAR(L->source_sr, want_sr, tol_sr);
    CHECK(L->region_sr > disc_sr && L->region_sr < 0.01, "%s: region %.3g sr", what, L->region_sr);
    // The sun holds most of the map's flux (10 lux against the sky's ~1 x 2 pi and the ground's 0.27 x 2 pi) and most
    // of the irradiance facing it.
    CHECK(L->flux_share > 0.5 && L->flux_share < 1, "%s: flux share %.3f", what, L->flux_share);
    CHECK(L->share > L->flux_share && L->share < 1, "%s: share %.3f", what, L->share);
    // Nothing above the threshold is left: the remainder's brightest texel is sky.
    CHECK(max_luma(&rem) <= sky_max, "%s: remainder peak %.3g", what, max_luma(&rem));
    CHECK(L->error_bound[1] < 0.05 * L->illuminance[1], "%s: bound %.3g of E %.3g", what, L->error_bound[1], L->illuminance[1]);
    printf("  %s: dir %.4f deg off, E_Y %.5f (10), source %.4g sr (disc %.4g), region %.4g sr over %u texels, radius %.2f "
           "deg, share %.3f, bounds linear %.2g / across %.2g\n", what, angle_deg(L->dir, to_sun), L->illuminance_y,
           L->source_sr, disc_sr, L->region_sr, L->texels, L->radius_deg, L->share, L->error_linear[1], L->error_bound[1]);
    check_identity(&map, &rem, &dec, 90, what);
done:
    image_free(&map);
    image_free(&rem);
}

// Two suns: the sky's 3 degree sun (10 lux) plus a 2 degree one of 5 lux elsewhere, added as the difference of two
// generated skies (with and without that sun): both found, the more powerful first, each where it was put, with its
// illuminance (tolerances as test_sky_sun's), and the identity holds for the pair.
static void test_two_suns(void)
{
    envmap_sky a = envmap_sky_default, b = envmap_sky_default, b0;
    a.sun_deg = 3, b.sun_deg = 2, b.elev_deg = 20, b.azim_deg = -120, b.illum = 5;
    b0 = b, b0.sun_deg = 0;
    image ma, mb, mb0, rem;
    CHECK(envmap_sky_generate(&a, 512, &ma) == BN_OK && envmap_sky_generate(&b, 512, &mb) == BN_OK &&
          envmap_sky_generate(&b0, 512, &mb0) == BN_OK);
    for (size_t i = 0; i < (size_t)ma.width * ma.height * 4; i++)
        if (i % 4 != 3) ma.px[i] += mb.px[i] - mb0.px[i];
    env_decomposition dec;
    CHECK(env_decompose(&ma, NULL, &dec, &rem) == BN_OK);
    CHECK(dec.count == 2, "two suns: %d sources", dec.count);
    if (dec.count == 2) {
        const envmap_sky *want[2] = {&a, &b};
        for (int s = 0; s < 2; s++) {
            vec3 t = envmap_sky_to_sun(want[s]);
            double to_sun[3] = {t.x, t.y, t.z}, delta = want[s]->sun_deg / 2 * M_PI / 180;
            double disc_sr = 2 * M_PI * (1 - cos(delta)), tol_e = 1.0 * (disc_sr + dec.light[s].region_sr) + want[s]->illum * delta * delta / 2;
            CHECK(angle_deg(dec.light[s].dir, to_sun) < 0.5 * 180.0 / 256, "sun %d: %.4f degrees off", s, angle_deg(dec.light[s].dir, to_sun));
            CHECK_NEAR(dec.light[s].illuminance_y, want[s]->illum, tol_e);
        }
        check_identity(&ma, &rem, &dec, 60, "two suns");
    }
    image_free(&ma);
    image_free(&mb);
    image_free(&mb0);
    image_free(&rem);
}

// Maps with no compact source: the sun-less sky, a constant map, a black one, and a sky whose 1 degree sun is above
// the threshold (L_sun = 0.02 / (pi sin^2 0.5 deg) = 84, most of it in the texel that holds most of the disc at
// 512 x 256, against 100 x the sky's median 0.33) but whose 0.02 lux are 1.3 % of the ~1.5 lux the sky delivers on a
// plane facing it: below min_share (2 %), so the basis keeps it.
static void test_nothing(void)
{
    const char *specs[] = {"sky:sun=0", "white", "constant:0,0,0", "sky:sun=1,illum=0.02"};
    for (int i = 0; i < 4; i++) {
        image map, rem;
        CHECK(envmap_open(specs[i], i == 3 ? 512 : 256, &map) == BN_OK);
        env_decomposition dec;
        CHECK(env_decompose(&map, NULL, &dec, &rem) == BN_OK);
        CHECK(dec.count == 0, "%s: %d sources", specs[i], dec.count);
        if (i == 3) CHECK(dec.candidates == 1, "%s: %d candidates (the faint sun should be one)", specs[i], dec.candidates);
        CHECK(memcmp(map.px, rem.px, (size_t)map.width * map.height * 16) == 0, "%s: remainder = map", specs[i]);
        image_free(&map);
        image_free(&rem);
    }
    // A source larger than the solid-angle bound is not taken: the same 3 degree sun with a bound below its disc.
    image map;
    CHECK(envmap_open("sky:sun=3", 512, &map) == BN_OK);
    env_decompose_params p = env_decompose_default;
    p.max_solid_angle_sr = 1e-3;
    env_decomposition dec;
    CHECK(env_decompose(&map, &p, &dec, NULL) == BN_OK && dec.count == 0 && dec.candidates == 1);
    image_free(&map);
}

static void test_bad(void)
{
    image map;
    CHECK(envmap_open("sky", 64, &map) == BN_OK);
    env_decomposition dec;
    env_decompose_params bad[5];
    for (int i = 0; i < 5; i++) bad[i] = env_decompose_default;
    bad[0].k_median = 1, bad[1].max_solid_angle_sr = 0, bad[2].min_share = 1.5, bad[3].grow = 9, bad[4].max_lights = 0;
    for (int i = 0; i < 5; i++) CHECK(env_decompose(&map, &bad[i], &dec, NULL) == BN_EINPUT, "bad parameter set %d", i);
    image tiny = {.width = 2, .height = 1, .px = map.px};
    CHECK(env_decompose(&tiny, NULL, &dec, NULL) == BN_EINPUT);
    image_free(&map);
}

// The shared sun-lit HDRs: a source is found, it holds the map's brightest texel (within its radius and a texel),
// and the identity holds.
static void test_shared_maps(void)
{
    const char *files[] = {"env/polyhaven_sky_512.exr", "env/blender_sunrise.exr", "env/venice_sunset_1k.hdr",
                           "env/blender_sunset.exr", "env/spot1Lux.hdr"};
    for (int f = 0; f < 5; f++) {
        const char *path = test_shared_or_skip(files[f]);
        image map, rem;
        CHECK(envmap_open(path, 0, &map) == BN_OK);
        env_decomposition dec;
        CHECK(env_decompose(&map, NULL, &dec, &rem) == BN_OK);
        CHECK(dec.count >= 1, "%s: no source (%d candidates, median %.3g)", files[f], dec.candidates, dec.median_y);
        if (dec.count >= 1) {
            size_t best = 0;
            double by = -1;
            for (size_t i = 0; i < (size_t)map.width * map.height; i++) {
                double y = 0.2126 * map.px[4 * i] + 0.7152 * map.px[4 * i + 1] + 0.0722 * map.px[4 * i + 2];
                if (y > by) by = y, best = i;
            }
            double d[3];
            envmap_dir_d((best % map.width + 0.5) / map.width, (best / map.width + 0.5) / map.height, d);
            const env_light_source *L = &dec.light[0];
            double texel_deg = 360.0 / map.width;
            CHECK(angle_deg(d, L->dir) <= L->radius_deg + texel_deg, "%s: brightest texel %.2f deg from the source", files[f],
                  angle_deg(d, L->dir));
            printf("  %s (%ux%u): %d source(s); first: elevation %.2f deg, E_Y %.4g, source %.3g sr, region %.3g sr, radius "
                   "%.2f deg, share %.3f (median %.3g, threshold %.3g)\n", files[f], map.width, map.height, dec.count,
                   asin(L->dir[1]) * 180 / M_PI, L->illuminance_y, L->source_sr, L->region_sr, L->radius_deg, L->share,
                   dec.median_y, dec.threshold_y);
            check_identity(&map, &rem, &dec, 24, files[f]);
        }
        image_free(&map);
        image_free(&rem);
    }
}

int main(int argc, char **argv)
{
    if (test_shared_part(argc, argv)) {
        test_shared_or_skip("env");
        test_shared_maps();
        return check_report();
    }
    test_sky_sun(35, 30, "sky, sun 3 deg at 35 deg");
    test_sky_sun(10, 180, "sun across the u = 0 seam");
    test_sky_sun(89.5, 0, "sun across the pole");
    test_two_suns();
    test_nothing();
    test_bad();
    return check_report();
}
