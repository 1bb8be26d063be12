// The path tracer's robustness (issue 9), split out of test_path.c (whose header comment states the tolerances:
// pixel means within Z = 5 standard deviations of the reported variance, plus 1e-5 relative for float rounding):
//  - the MIS weights of shaders/path_mis.h over extreme pdfs (CPU);
//  - grazing emitters give no NaN or Inf, and their radiance matches the closed form;
//  - no pixel-centre ray escapes a closed box of separate quads.
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "path_mis.h"
#include "scene/brdf.h"
#include "scene/build.h"
#include "sh/sh.h"
#include "support/path_bed.h"

#define Z 5.0

static gpu_context ctx;

static double check_mean(const char *what, const result *r, const double *expected)
{
    return path_bed_check_mean(what, r, expected, Z, 1e-5);
}

// ---- robustness (issue 9) ---------------------------------------------------------------------------------------

// The MIS weights and light pdf of shaders/path_mis.h (the same source the shader compiles) over extreme inputs:
// every weight in [0, 1] and finite, the two weights of a pair summing to 1 where both pdfs are in range, and the
// light pdf finite and non-negative. CPU only: the C compiler evaluates in IEEE float, with denormals.
static void test_mis_weights(void)
{
    const float v[] = {0.0f, -0.0f, 1e-45f, 1e-38f, 1e-31f, 1e-30f, 1e-20f, 1e-6f, 0.5f, 1.0f, 3.0f, 1e6f, 1e19f,
                       1e20f, 1e30f, 1e31f, 3.4028235e38f, INFINITY, -1.0f, -INFINITY, NAN};
    const int n = (int)(sizeof v / sizeof *v);
    int bad = 0, bad_sum = 0, bad_pdf = 0;
    double worst_sum = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            float w = path_mis_power(v[i], v[j]), w2 = path_mis_power(v[j], v[i]);
            bad += !(w >= 0.0f && w <= 1.0f) || !isfinite(w);
            // Both pdfs in [1e-30, 1e30] (else they are cleaned): the pair sums to 1 within a few float roundings
            // (r, r^2, 1 + r^2 and the quotient: 4 roundings of 2^-24 each, so 1e-6 is generous).
            if (v[i] >= PATH_PDF_MIN && v[i] <= PATH_PDF_MAX && v[j] >= PATH_PDF_MIN && v[j] <= PATH_PDF_MAX) {
                worst_sum = fmax(worst_sum, fabs((double)w + w2 - 1.0));
                bad_sum += fabs((double)w + w2 - 1.0) > 1e-6;
            }
            for (int k = 0; k < n; k++) {
                float p = path_light_pdf_sa(v[i], v[j], v[k]);
                bad_pdf += !isfinite(p) || p < 0 || (p != 0 && (p < PATH_PDF_MIN || p > PATH_PDF_MAX)) ||
                           (p != 0 && !(v[k] > PATH_COS_MIN));
            }
        }
    // Reference points: equal pdfs share the weight; a strategy with pdf 0 gets none and the other all of it; a
    // grazing or overflowing light pdf is 0 (skipped); the plain formula where nothing overflows.
    CHECK(path_mis_power(2.0f, 2.0f) == 0.5f && path_mis_power(0.0f, 5.0f) == 0.0f && path_mis_power(5.0f, 0.0f) == 1.0f);
    CHECK(path_mis_power(INFINITY, INFINITY) == 0.5f && path_mis_power(NAN, 1.0f) == 0.0f && path_mis_power(1.0f, NAN) == 1.0f);
    CHECK_REL(path_mis_power(3.0f, 1.0f), 0.9, 1e-6, 0);
    CHECK_REL(path_mis_power(1e-20f, 3e-20f), 0.1, 1e-6, 0);
    CHECK(path_light_pdf_sa(1.0f, 1.0f, 1e-7f) == 0.0f && path_light_pdf_sa(1e30f, 1e30f, 1.0f) == 0.0f &&
          path_light_pdf_sa(1.0f, 1.0f, 0.0f) == 0.0f && path_light_pdf_sa(2.0f, 3.0f, NAN) == 0.0f);
    CHECK_REL(path_light_pdf_sa(2.0f, 3.0f, 0.5f), 12.0, 1e-7, 0);
    printf("  %-52s %d x %d pdf pairs: %d weights outside [0, 1] or not finite, worst |w(a,b) + w(b,a) - 1| %.2g; "
           "%d bad light pdfs of %d\n", "MIS weights (path_mis.h)", n, n, bad, worst_sum, bad_pdf, n * n * n);
    CHECK(bad == 0 && bad_sum == 0 && bad_pdf == 0, "%d bad weights, %d pairs not summing to 1, %d bad light pdfs", bad,
          bad_sum, bad_pdf);
}

// Grazing emitters (issue 9): a floor lit only by area lights seen edge-on, where the light pdf p_A d^2 / cos
// used to reach 1e30 and the power heuristic inf / inf: every pixel and variance must be finite (path_bed_render(&ctx, )
// checks), and the floor's radiance stays at its closed form, which is 0 to float precision for the emitter in
// the floor's plane lifted by 1e-25 (its form factor is of order (1e-25)^2) and for the coplanar one (exactly 0).
static void test_grazing_lights(void)
{
    for (int config = 0; config < 3; config++) {
        scene_builder b;
        scene_builder_init(&b, "grazing");
        // The floor x in [-1, 0], z in [-1, 1] (facing +Y); the emitters lie beside it, at x >= 0.5.
        scene_builder_add_quad(&b, "floor", path_bed_material(&b, "floor", v3(0.8f, 0.8f, 0.8f), v3(0, 0, 0), false), v3(-1, 0, 1),
                               v3(1, 0, 0), v3(0, 0, -2), 1, 1);
        int lm = path_bed_material(&b, "light", v3(0, 0, 0), v3(50, 50, 50), false);
        if (config == 0) // 1e-25 above the floor's plane, facing down: cos at the light about 1e-25 / d
            scene_builder_add_quad(&b, "light", lm, v3(0.5f, 1e-25f, -1), v3(1, 0, 0), v3(0, 0, 2), 1, 1);
        else if (config == 1) // in the floor's plane, facing up: cos exactly 0 towards every floor point
            scene_builder_add_quad(&b, "light", lm, v3(0.5f, 0, 1), v3(1, 0, 0), v3(0, 0, -2), 1, 1);
        else // a tiny (1e-4 m) emitter edge-on to the floor, just above it: p_A = 1e8, cos about 1e-7
            scene_builder_add_quad(&b, "light", lm, v3(0.5f, 1e-7f, -5e-5f), v3(0, 1e-4f, 0), v3(0, 0, 1e-4f), 1, 1);
        scene s;
        scene_builder_finish(&b, &s);
        render_camera cam;
        camera_look_at(&cam, v3(-0.5f, 1.5f, 1.2f), v3(-0.5f, 0, 0), 0.9f, 16, 16, 0.01f, 100);
        for (int glossy = 0; glossy < 2; glossy++) {
            result r;
            path_settings set = path_bed_settings(PATH_BOUNCES_INFINITE, PATH_STRATEGY_MIS);
            set.seed = 11 + config;
            set.glossy = glossy;
            if (glossy) s.materials[0].roughness = 0.05f, s.materials[0].metallic = 0.5f; // exponent 3.2e5, clamped to 1e4
            if (!path_bed_render(&ctx, &s, NULL, &cam, &set, 64, &r)) {
                result_free(&r);
                continue;
            }
            double zero[3] = {0, 0, 0}, *exp = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, zero);
            for (size_t i = 0; i < 16 * 16; i++) { // the floor is x in [-1, 0] only
                vec3 o, d;
                camera_pixel_ray(&cam, (float)(i % 16), (float)(i / 16), &o, &d);
                if (!(d.y < 0) || v3_madd(o, d, -o.y / d.y).x > -0.02f) exp[3 * i] = exp[3 * i + 1] = exp[3 * i + 2] = NAN;
            }
            if (config < 2) {
                char what[96];
                snprintf(what, sizeof what, "floor beside a grazing emitter (%s), %s", config ? "coplanar" : "1e-25 above",
                         glossy ? "glossy" : "Lambert");
                check_mean(what, &r, exp);
            } else {
                printf("  %-52s all %u pixels finite\n", glossy ? "tiny edge-on emitter, glossy" : "tiny edge-on emitter, Lambert",
                       r.w * r.h);
            }
            free(exp);
            result_free(&r);
        }
        scene_free(&s);
    }
}

// Issue 9 item 2 end to end: a closed Cornell-sized box (x, z in [-1, 1], y in [0, 2]) whose faces are 2 x 2 grids
// of separate quads (separate meshes sharing only edge coordinates, exact in float), black, under a constant map of
// radiance 1, rendered with pixel-centre rays (no jitter). Nothing in the box reflects or emits, so a pixel is
// exactly 0 unless its camera ray escapes between two faces and sees the map (radiance 1).
//  - eyes inside, looking at the floor/wall edges and corners: every pixel must be 0 (odd sizes put the centre
//    row and column of the level view in the planes x = 0 and y = 1 of the quads' inner edges);
//  - eyes exactly in the plane of a face (ceiling, floor, a side wall), looking level along it: the centre row
//    (column) of pixels then runs exactly in that plane, along the face to the edge where it meets the far wall,
//    and must be 0 (the other rows leave the box through the plane the eye is in, legitimately). With the old
//    traversal the rays in the ceiling's and the right wall's planes all escaped (129 + 97 pixels). That the row
//    lies exactly in the plane depends on the camera arithmetic rounding exactly, as it does on lavapipe, where
//    the shader runs the same IEEE operations as C; elsewhere these views are left out.
static void test_separate_quads_no_leak(void)
{
    scene_builder b;
    scene_builder_init(&b, "box of separate quads");
    int m = path_bed_material(&b, "black", v3(0, 0, 0), v3(0, 0, 0), false);
    struct { vec3 c, u, v; } f[6] = { // corner and edges of each face, facing the inside
        {{-1, 0, 1}, {2, 0, 0}, {0, 0, -2}}, {{-1, 2, -1}, {2, 0, 0}, {0, 0, 2}}, {{-1, 0, -1}, {2, 0, 0}, {0, 2, 0}},
        {{-1, 0, 1}, {0, 0, -2}, {0, 2, 0}}, {{1, 0, -1}, {0, 0, 2}, {0, 2, 0}}, {{1, 0, 1}, {-2, 0, 0}, {0, 2, 0}},
    };
    int quads = 0;
    for (int i = 0; i < 6; i++)
        for (int a = 0; a < 2; a++)
            for (int c = 0; c < 2; c++) {
                vec3 u = v3_scale(f[i].u, 0.5f), v = v3_scale(f[i].v, 0.5f);
                scene_builder_add_quad(&b, "quad", m, v3_add(f[i].c, v3_add(v3_scale(u, (float)a), v3_scale(v, (float)c))), u, v, 1, 1);
                quads++;
            }
    scene s;
    scene_builder_finish(&b, &s);
    image env = path_bed_constant_map(1.0f);
    bool exact = ctx.driver.driverID == VK_DRIVER_ID_MESA_LLVMPIPE;
    enum { WHOLE, CENTRE_ROW, CENTRE_COLUMN };
    struct { vec3 eye, target; float fov; int check; } views[] = {
        {{0, 1, 0.9f}, {0, 1, -1}, 1.2f, WHOLE},        // level, at the back wall: centre row/column on its inner edges
        {{0, 1, 0.9f}, {0, 0, -1}, 1.4f, WHOLE},        // the floor/back wall edge
        {{0.3f, 1.2f, 0.8f}, {-1, 0, -1}, 1.0f, WHOLE}, // the corner of floor, back and left walls
        {{-0.7f, 0.4f, 0.9f}, {1, 0, 0.2f}, 1.6f, WHOLE}, // the floor/right wall edge, low and grazing the floor
        {{0, 1.9f, 0}, {1, 2, -1}, 1.6f, WHOLE},        // the ceiling's edges, nearly in its plane
        {{0, 2, 0.5f}, {0, 2, -1}, 1.2f, CENTRE_ROW},   // eye in the ceiling's plane
        {{0, 0, 0.5f}, {0, 0, -1}, 1.2f, CENTRE_ROW},   // in the floor's
        {{1, 1, 0.5f}, {1, 1, -1}, 1.2f, CENTRE_COLUMN}, // in the right wall's
        {{-1, 1, 0.5f}, {-1, 1, -1}, 1.2f, CENTRE_COLUMN}, // in the left wall's
    };
    int leaks = 0, rays = 0, nviews = 0;
    for (size_t k = 0; k < sizeof views / sizeof *views; k++) {
        if (views[k].check != WHOLE && !exact) continue;
        render_camera cam;
        camera_look_at(&cam, views[k].eye, views[k].target, views[k].fov, 129, 97, 0.01f, 100);
        result r;
        path_settings set = path_bed_settings(0, PATH_STRATEGY_MIS); // jitter off: pixel centres
        bool ok = path_bed_render(&ctx, &s, &env, &cam, &set, 2, &r); // 2: the fewest with a variance; both samples alike
        if (!ok) {
            result_free(&r);
            continue;
        }
        int n = 0, checked = 0;
        for (uint32_t y = 0; y < r.h; y++)
            for (uint32_t x = 0; x < r.w; x++) {
                if ((views[k].check == CENTRE_ROW && y != r.h / 2) || (views[k].check == CENTRE_COLUMN && x != r.w / 2)) continue;
                const float *p = r.mean.px + 4 * ((size_t)y * r.w + x);
                n += p[0] != 0 || p[1] != 0 || p[2] != 0;
                checked++;
            }
        leaks += n, rays += checked, nviews++;
        CHECK(n == 0, "view %zu: %d of %d pixels see the environment through the box of separate quads", k, n, checked);
        result_free(&r);
    }
    printf("  %-52s %d quads, %d pixel-centre rays in %d views%s: %d see the environment\n", "closed box of separate quads",
           quads, rays, nviews, exact ? " (4 in the faces' planes)" : " (not lavapipe: none in the faces' planes)", leaks);
    image_free(&env);
    scene_free(&s);
}

int main(void)
{
    gpu_test_init(&ctx, false);
    static const path_bed_case tests[] = {
        {"MIS weights", test_mis_weights}, {"grazing lights", test_grazing_lights}, {"no leaks", test_separate_quads_no_leak},
    };
    path_bed_run(tests, sizeof tests / sizeof *tests);
    gpu_test_finish(&ctx);
    return check_report();
}
