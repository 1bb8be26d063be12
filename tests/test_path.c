// The path tracer (src/passes/path.h) against closed forms, on the default device with validation on. Every
// statistical tolerance comes from the variance the renderer reports: the image mean over a set of pixels is
// compared with its closed form within Z = 5 standard deviations, sigma^2 = sum of the pixels' reported variances
// of their means / N^2 (the pixels are independent), plus 1e-5 relative for float rounding. Deterministic cases
// (zero variance) are held to 1e-4 relative. Any NaN or Inf in an output, and any validation message, fails.
//
//  - white furnace: a closed box of albedo rho, emitting Le, seen from inside: L = Le sum_{j <= B+1} rho^j, and
//    Le / (1 - rho) with unlimited bounces (Russian roulette);
//  - a diffuse plane under a constant map of radiance 1: L = rho (bounces 0), for each strategy;
//  - point (with range window), spot (glTF cone falloff) and directional lights on a plane: L = rho/pi E with
//    E = I cos / d^2 and the KHR_lights_punctual windows, pixel by pixel (zero variance: exact to 1e-4);
//  - an emissive quad over a plane: L = rho Le F, F the point-to-polygon form factor (Lambert 1760);
//  - environment importance sampling: a sky with a small sun, the plane's radiance against rho/pi times the sum
//    over texels of L times the exact integral of cos over the texel; the same under --rotate;
//  - error falls like 1/sqrt(spp) (log-log slope), and the reported variance matches the observed squared error;
//  - the same seed gives a bit-identical image whatever the split into dispatches and submissions; another seed
//    a different one;
//  - a base-colour texture (nearest, sRGB) and an alpha mask;
//  - the glossy BRDF (scene/brdf.h): a point light's highlight pixel by pixel against the C brdf_eval, and the
//    radiance at normal incidence under a sky against its closed form (the lobe integrates exactly per texel row),
//    for each strategy (so brdf_sample and brdf_pdf must agree);
//  - the RSM diagnostic: a lit wall and a floor, the floor's one-bounce radiance against the form-factor closed
//    form, unchanged by an occluder between the two (visibility ignored), while the full path tracer sees it.
//  - robustness (issue 9): test_path_robust.c.
// PATH_TEST_TIMES=1 prints the time of every render.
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

// Mean over the pixels where expected is finite against the mean of expected, per channel, within Z sigma +
// 1e-5 relative (float rounding). Largest |d| / sigma.
static double check_mean(const char *what, const result *r, const double *expected)
{
    return path_bed_check_mean(what, r, expected, Z, 1e-5);
}



// Per-pixel agreement for zero-variance images: |L - expected| <= 1e-4 |expected| + 1e-6.
static void check_exact(const char *what, const result *r, const double *expected)
{
    uint32_t bad = 0, n = 0;
    double worst = 0;
    for (size_t i = 0; i < (size_t)r->w * r->h; i++)
        for (int c = 0; c < 3; c++) {
            double e = expected[3 * i + c];
            if (!isfinite(e)) continue;
            double d = fabs(r->mean.px[4 * i + c] - e);
            n++;
            worst = fmax(worst, d / (fabs(e) + 1e-6));
            if (d > 1e-4 * fabs(e) + 1e-6) bad++;
        }
    printf("  %-52s %u samples, largest relative error %.2g\n", what, n, worst);
    CHECK(n > 0 && bad == 0, "%s: %u of %u pixel channels off the closed form by more than 1e-4", what, bad, n);
}

// ---- scenes -----------------------------------------------------------------------------------------------------






// ---- tests ------------------------------------------------------------------------------------------------------

// A closed box [-1, 1]^3 of six inward-facing quads, all emitting Le and reflecting rho.
static void test_furnace(void)
{
    const vec3 rho = v3(0.5f, 0.3f, 0.7f);
    const float Le = 1.0f;
    scene_builder b;
    scene_builder_init(&b, "furnace");
    int m = path_bed_material(&b, "wall", rho, v3(Le, Le, Le), false);
    struct { vec3 c, u, v; } q[6] = {
        {{-1, -1, 1}, {2, 0, 0}, {0, 0, -2}},  // floor, +Y
        {{-1, 1, -1}, {2, 0, 0}, {0, 0, 2}},   // ceiling, -Y
        {{-1, -1, -1}, {0, 2, 0}, {0, 0, 2}},  // x = -1, +X
        {{1, -1, -1}, {0, 0, 2}, {0, 2, 0}},   // x = +1, -X
        {{-1, -1, -1}, {2, 0, 0}, {0, 2, 0}},  // z = -1, +Z
        {{-1, -1, 1}, {0, 2, 0}, {2, 0, 0}},   // z = +1, -Z
    };
    for (int i = 0; i < 6; i++) {
        vec3 n = v3_cross(q[i].u, q[i].v);
        BN_CHECK(v3_dot(n, q[i].c) < 0); // faces the inside
        scene_builder_add_quad(&b, "wall", m, q[i].c, q[i].u, q[i].v, 2, 2);
    }
    scene s;
    scene_builder_finish(&b, &s);
    render_camera cam;
    camera_look_at(&cam, v3(0.2f, -0.1f, 0.6f), v3(-0.3f, 0.2f, -1), 1.6f, 16, 16, 0.01f, 10);
    const int bounces[] = {0, 2, PATH_BOUNCES_INFINITE};
    for (int bi = 0; bi < 3; bi++) {
        result r;
        path_settings set = path_bed_settings(bounces[bi], PATH_STRATEGY_MIS);
        if (!path_bed_render(&ctx, &s, NULL, &cam, &set, 128, &r)) continue;
        double e[3], *exp = bn_xmalloc(sizeof(double) * 3 * 16 * 16);
        for (int c = 0; c < 3; c++) {
            double rc = v3_get(rho, c);
            e[c] = bounces[bi] == PATH_BOUNCES_INFINITE ? Le / (1 - rc) : Le * (1 - pow(rc, bounces[bi] + 2)) / (1 - rc);
        }
        for (int i = 0; i < 16 * 16; i++) memcpy(exp + 3 * i, e, sizeof e);
        char what[96];
        snprintf(what, sizeof what, "furnace box, bounces %s", bounces[bi] < 0 ? "inf" : bounces[bi] == 0 ? "0" : "2");
        check_mean(what, &r, exp);
        free(exp);
        result_free(&r);
    }
    scene_free(&s);
}

static void test_constant_map(void)
{
    const double rho[3] = {0.8, 0.5, 0.2};
    scene_builder b;
    scene_builder_init(&b, "plane");
    path_bed_floor(&b, path_bed_material(&b, "floor", v3(0.8f, 0.5f, 0.2f), v3(0, 0, 0), false), 1);
    scene s;
    scene_builder_finish(&b, &s);
    image env = path_bed_constant_map(1.0f);
    render_camera cam;
    path_bed_overhead_camera(&cam, 16, 16);
    double *exp = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, rho);
    for (int st = 0; st < 3; st++) {
        result r;
        path_settings set = path_bed_settings(0, (path_strategy)st);
        if (!path_bed_render(&ctx, &s, &env, &cam, &set, 64, &r)) continue;
        char what[96];
        snprintf(what, sizeof what, "plane under a constant map, %s", path_strategy_names[st]);
        check_mean(what, &r, exp);
        if (st == PATH_STRATEGY_BSDF) check_exact("  ... every BSDF ray escapes: exact", &r, exp);
        result_free(&r);
    }
    // --env-scale multiplies the map's radiance (the sampling tables do not depend on it).
    result r;
    path_settings set = path_bed_settings(0, PATH_STRATEGY_MIS);
    set.env_scale = 2.5f;
    double *exp2 = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, (double[3]){2.5 * rho[0], 2.5 * rho[1], 2.5 * rho[2]});
    if (path_bed_render(&ctx, &s, &env, &cam, &set, 64, &r)) {
        check_mean("plane under a constant map, env scale 2.5, mis", &r, exp2);
        result_free(&r);
    }
    free(exp2);
    free(exp);
    image_free(&env);
    scene_free(&s);
}

typedef struct punctual_arg {
    const scene_light *l;
    int n;
    double rho[3];
} punctual_arg;

// KHR_lights_punctual irradiance at a floor point, written from the spec (not from lights.glsl).
static void fill_punctual(vec3 p, vec3 wo, double out[3], const void *arg)
{
    const punctual_arg *a = arg;
    double E[3] = {0, 0, 0};
    for (int i = 0; i < a->n; i++) {
        const scene_light *l = &a->l[i];
        double e;
        if (l->type == SCENE_LIGHT_DIRECTIONAL) {
            e = l->intensity * fmax(0.0, -l->direction[1]);
        } else {
            double d[3] = {l->position[0] - (double)p.x, l->position[1] - (double)p.y, l->position[2] - (double)p.z};
            double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2], dist = sqrt(d2);
            e = l->intensity * fmax(0.0, d[1] / dist) / d2;
            if (l->range > 0) {
                double w = fmin(fmax(1 - pow(dist / l->range, 4), 0.0), 1.0);
                e *= w * w;
            }
            if (l->type == SCENE_LIGHT_SPOT) {
                double cd = -(l->direction[0] * d[0] + l->direction[1] * d[1] + l->direction[2] * d[2]) / dist;
                double ci = cos(l->inner_cone), co = cos(l->outer_cone);
                double t = fmin(fmax((cd - co) / fmax(0.001, ci - co), 0.0), 1.0);
                e *= t * t;
            }
        }
        for (int c = 0; c < 3; c++) E[c] += e * l->color[c];
    }
    for (int c = 0; c < 3; c++) out[c] = a->rho[c] / M_PI * E[c];
}

static void test_punctual(void)
{
    scene_light lights[4];
    lights[0] = scene_light_point("point", v3(0.3f, 1.5f, -0.2f), 5.0f, v3(1, 0.9f, 0.8f));
    lights[1] = scene_light_point("ranged", v3(-0.5f, 0.6f, 0.4f), 2.0f, v3(0.2f, 1, 0.5f));
    lights[1].range = 1.2f;
    lights[2] = scene_light_spot("spot", v3(0.1f, 1.2f, 0.1f), v3(0.2f, -1, -0.1f), 8.0f, 0.25f, 0.5f, v3(1, 1, 1));
    lights[3] = scene_light_directional("sun", v3(0.3f, -0.8f, 0.5f), 0.7f, v3(1, 0.8f, 0.6f));
    const char *names[] = {"point light: inverse square x cosine", "point light with range window",
                           "spot light: glTF cone falloff", "directional light"};
    for (int i = 0; i < 4; i++) {
        scene_builder b;
        scene_builder_init(&b, "lit plane");
        path_bed_floor(&b, path_bed_material(&b, "floor", v3(0.7f, 0.6f, 0.5f), v3(0, 0, 0), false), 1);
        scene_builder_add_light(&b, &lights[i]);
        scene s;
        scene_builder_finish(&b, &s);
        render_camera cam;
        path_bed_overhead_camera(&cam, 32, 32);
        punctual_arg a = {.l = &s.lights[0], .n = 1, .rho = {0.7, 0.6, 0.5}};
        double *exp = floor_expected(&cam, 1, 0.02f, fill_punctual, &a);
        result r;
        path_settings set = path_bed_settings(0, PATH_STRATEGY_MIS);
        if (path_bed_render(&ctx, &s, NULL, &cam, &set, 2, &r)) {
            check_exact(names[i], &r, exp);
            if (i == 2) { // the image must cover the cone's edge: full, partial and no cone light all present
                int full = 0, partial = 0, none = 0;
                const scene_light *l = &s.lights[0];
                double ci = cos(l->inner_cone), co = cos(l->outer_cone);
                for (uint32_t y = 0; y < 32; y++)
                    for (uint32_t x = 0; x < 32; x++) {
                        vec3 o, d;
                        camera_pixel_ray(&cam, (float)x, (float)y, &o, &d);
                        vec3 p = v3_madd(o, d, -o.y / d.y);
                        if (fabsf(p.x) > 0.98f || fabsf(p.z) > 0.98f) continue;
                        vec3 to = v3_norm(v3_sub(v3_load(l->position), p));
                        double cd = -v3_dot(v3_load(l->direction), to);
                        full += cd >= ci, none += cd <= co, partial += cd > co && cd < ci;
                    }
                printf("  %-52s %d pixels inside the inner cone, %d in the falloff, %d outside\n", "", full, partial, none);
                CHECK(full > 20 && partial > 20 && none > 20, "spot: %d / %d / %d pixels", full, partial, none);
            }
            result_free(&r);
        }
        free(exp);
        scene_free(&s);
    }
}

// Point-to-polygon form factor (Lambert; Baum, Rushmeier & Winget 1989): from a point p with unit normal n to
// a planar polygon v[0..k-1], F = 1/(2 pi) sum_i angle(R_i, R_i+1) * n . normalize(R_i x R_i+1), R_i = v_i - p,
// taken positive (the polygon is wholly above p's plane here).
static double form_factor(vec3 p, vec3 n, const vec3 *v, int k)
{
    double f = 0;
    for (int i = 0; i < k; i++) {
        double a[3] = {v[i].x - (double)p.x, v[i].y - (double)p.y, v[i].z - (double)p.z};
        double b[3] = {v[(i + 1) % k].x - (double)p.x, v[(i + 1) % k].y - (double)p.y, v[(i + 1) % k].z - (double)p.z};
        double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
        double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
        double lc = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        double ang = atan2(lc, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
        (void)la, (void)lb;
        if (lc > 0) f += ang * (n.x * c[0] + n.y * c[1] + n.z * c[2]) / lc;
    }
    return fabs(f) / (2 * M_PI);
}

typedef struct area_arg {
    vec3 quad[4];
    double rho[3], Le;
} area_arg;

static void fill_area(vec3 p, vec3 wo, double out[3], const void *arg)
{
    const area_arg *a = arg;
    double F = form_factor(p, v3(0, 1, 0), a->quad, 4);
    for (int c = 0; c < 3; c++) out[c] = a->rho[c] * a->Le * F; // rho/pi * (Le pi F)
}

static void test_area_light(void)
{
    scene_builder b;
    scene_builder_init(&b, "area light");
    path_bed_floor(&b, path_bed_material(&b, "floor", v3(0.9f, 0.6f, 0.3f), v3(0, 0, 0), false), 1);
    area_arg a = {.rho = {0.9, 0.6, 0.3}, .Le = 3};
    // A 0.6 x 0.4 emitter at height 0.8, facing down, off-centre.
    vec3 c = v3(-0.2f, 0.8f, -0.1f), u = v3(0.6f, 0, 0), v = v3(0, 0, 0.4f);
    BN_CHECK(v3_cross(u, v).y < 0);
    int lm = path_bed_material(&b, "light", v3(0, 0, 0), v3(3, 3, 3), false);
    scene_builder_add_quad(&b, "light", lm, c, u, v, 1, 1);
    a.quad[0] = c, a.quad[1] = v3_add(c, u), a.quad[2] = v3_add(v3_add(c, u), v), a.quad[3] = v3_add(c, v);
    scene s;
    scene_builder_finish(&b, &s);
    render_camera cam;
    path_bed_overhead_camera(&cam, 16, 16);
    double *exp = floor_expected(&cam, 1, 0.02f, fill_area, &a);
    // Pixels whose view of the floor the emitter hides: the camera sees the emitter's back there.
    for (uint32_t y = 0; y < 16; y++)
        for (uint32_t x = 0; x < 16; x++) {
            vec3 o, d;
            camera_pixel_ray(&cam, (float)x, (float)y, &o, &d);
            float t = (0.8f - o.y) / d.y;
            vec3 q = v3_madd(o, d, t);
            if (q.x > -0.25f && q.x < 0.45f && q.z > -0.15f && q.z < 0.35f) exp[3 * (y * 16 + x)] = exp[3 * (y * 16 + x) + 1] = exp[3 * (y * 16 + x) + 2] = NAN;
        }
    for (int st = 0; st < 3; st++) {
        result r;
        path_settings set = path_bed_settings(0, (path_strategy)st);
        if (!path_bed_render(&ctx, &s, NULL, &cam, &set, st == PATH_STRATEGY_BSDF ? 512 : 128, &r)) continue;
        char what[96];
        snprintf(what, sizeof what, "emissive quad over a plane (form factor), %s", path_strategy_names[st]);
        check_mean(what, &r, exp);
        result_free(&r);
    }
    free(exp);
    scene_free(&s);
}

// Irradiance on a plane with unit normal n under the map (rotated: world = R map): sum over texels of L times
// the integral of max(0, n . R d) over the texel, by 8 x 8 sub-cells of equal solid angle (uniform in phi and
// cos theta); for n = +Y and no rotation this is exact per texel: the integral of cos theta over row j is
// (2 pi / W) (sin^2 theta_j+1 - sin^2 theta_j) / 2 for rows above the horizon.
static void irradiance_of_map(const image *env, const double R[3][3], vec3 n, double E[3])
{
    E[0] = E[1] = E[2] = 0;
    const int S = 8;
    for (uint32_t j = 0; j < env->height; j++) {
        double c0 = cos(M_PI * j / env->height), c1 = cos(M_PI * (j + 1) / env->height);
        double omega = envmap_texel_solid_angle_sr(env->width, env->height, j);
        for (uint32_t i = 0; i < env->width; i++) {
            double w = 0;
            for (int a = 0; a < S; a++)
                for (int b2 = 0; b2 < S; b2++) {
                    double ct = c0 + (c1 - c0) * (a + 0.5) / S, st = sqrt(fmax(0, 1 - ct * ct));
                    double phi = 2 * M_PI * ((i + (b2 + 0.5) / S) / env->width - 0.5);
                    double d[3] = {st * sin(phi), ct, -st * cos(phi)}, wd[3];
                    for (int r = 0; r < 3; r++) wd[r] = R[r][0] * d[0] + R[r][1] * d[1] + R[r][2] * d[2];
                    w += fmax(0, n.x * wd[0] + n.y * wd[1] + n.z * wd[2]);
                }
            w *= omega / (S * S);
            const float *L = image_at(env, i, j);
            for (int c = 0; c < 3; c++) E[c] += L[c] * w;
        }
    }
}

static double exact_plus_y(const image *env, int c)
{
    double E = 0;
    for (uint32_t j = 0; j < env->height / 2; j++) {
        double s0 = sin(M_PI * j / env->height), s1 = sin(M_PI * (j + 1) / env->height);
        double w = 2 * M_PI / env->width * (s1 * s1 - s0 * s0) / 2;
        for (uint32_t i = 0; i < env->width; i++) E += image_at(env, i, j)[c] * w;
    }
    return E;
}

static void test_env_sampling(void)
{
    const double rho[3] = {0.6, 0.6, 0.6};
    scene_builder b;
    scene_builder_init(&b, "plane");
    path_bed_floor(&b, path_bed_material(&b, "floor", v3(0.6f, 0.6f, 0.6f), v3(0, 0, 0), false), 1);
    scene s;
    scene_builder_finish(&b, &s);
    render_camera cam;
    path_bed_overhead_camera(&cam, 16, 16);
    const double identity[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int sun = 0; sun < 2; sun++) {
        envmap_sky sky = envmap_sky_default;
        sky.sun_deg = sun ? 10.0 : 0.53, sky.elev_deg = 40, sky.illum = 20;
        image env;
        BN_CHECK(envmap_sky_generate(&sky, 128, &env) == BN_OK);
        double E[3], Eq[3];
        irradiance_of_map(&env, identity, v3(0, 1, 0), Eq);
        for (int c = 0; c < 3; c++) E[c] = exact_plus_y(&env, c);
        CHECK_REL(Eq[0], E[0], 1e-4, 0); // the quadrature used under rotation agrees with the exact sum
        double val[3] = {rho[0] / M_PI * E[0], rho[1] / M_PI * E[1], rho[2] / M_PI * E[2]};
        double *exp = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, val);
        for (int st = 0; st < 3; st++) {
            if (st == PATH_STRATEGY_BSDF && !sun) continue; // a 0.53-degree sun is practically never hit by chance
            result r;
            path_settings set = path_bed_settings(0, (path_strategy)st);
            if (!path_bed_render(&ctx, &s, &env, &cam, &set, st == PATH_STRATEGY_BSDF ? 512 : 128, &r)) continue;
            char what[96];
            snprintf(what, sizeof what, "plane under a sky, %.2f-degree sun, %s", sky.sun_deg, path_strategy_names[st]);
            check_mean(what, &r, exp);
            result_free(&r);
        }
        free(exp);
        if (sun) { // --rotate: the sun moves; the plane's irradiance follows the rotated map
            double R[3][3];
            sh_rotation_matrix_euler_deg(70, 25, -15, R);
            irradiance_of_map(&env, R, v3(0, 1, 0), Eq);
            for (int c = 0; c < 3; c++) val[c] = rho[c] / M_PI * Eq[c];
            exp = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, val);
            result r;
            path_settings set = path_bed_settings(0, PATH_STRATEGY_MIS);
            memcpy(set.env_rotation, R, sizeof R);
            if (path_bed_render(&ctx, &s, &env, &cam, &set, 128, &r)) {
                check_mean("the same sky rotated (70, 25, -15), mis", &r, exp);
                CHECK(fabs(Eq[0] - E[0]) > 0.05 * E[0], "the rotation should change the irradiance: %g vs %g", Eq[0], E[0]);
                result_free(&r);
            }
            free(exp);
        }
        image_free(&env);
    }
    scene_free(&s);
}

// Error against the closed form falls like 1/sqrt(spp), and the reported variance predicts the squared error.
static void test_convergence(void)
{
    scene_builder b;
    scene_builder_init(&b, "plane");
    path_bed_floor(&b, path_bed_material(&b, "floor", v3(0.6f, 0.6f, 0.6f), v3(0, 0, 0), false), 1);
    scene s;
    scene_builder_finish(&b, &s);
    envmap_sky sky = envmap_sky_default;
    sky.sun_deg = 3, sky.elev_deg = 30, sky.illum = 20;
    image env;
    BN_CHECK(envmap_sky_generate(&sky, 128, &env) == BN_OK);
    double val = 0.6 / M_PI * exact_plus_y(&env, 0);
    render_camera cam;
    path_bed_overhead_camera(&cam, 16, 16);
    const uint32_t spp[] = {4, 16, 64, 256};
    double rmse[4];
    for (int k = 0; k < 4; k++) {
        result r;
        path_settings set = path_bed_settings(0, PATH_STRATEGY_MIS);
        set.seed = 100 + k;
        rmse[k] = NAN;
        if (!path_bed_render(&ctx, &s, &env, &cam, &set, spp[k], &r)) continue;
        double se = 0, var = 0;
        int n = 0;
        for (uint32_t y = 0; y < 16; y++)
            for (uint32_t x = 0; x < 16; x++) {
                vec3 o, d;
                camera_pixel_ray(&cam, (float)x, (float)y, &o, &d);
                vec3 p = v3_madd(o, d, -o.y / d.y);
                if (fabsf(p.x) > 0.98f || fabsf(p.z) > 0.98f) continue;
                double e = r.mean.px[4 * (y * 16 + x)] - val;
                se += e * e, var += r.var[3 * (y * 16 + x)], n++;
            }
        rmse[k] = sqrt(se / n);
        double ratio = se / var;
        printf("  %-52s spp %3u: RMSE %.4g, observed / reported squared error %.3f\n", "convergence (sky, 3-degree sun)",
               spp[k], rmse[k], ratio);
        // sum e^2 / sum var over n pixels: for large n about N(1, 2/n) if errors are Gaussian; with the sun's heavy
        // tail allow [0.5, 2] (n ~ 250)
        CHECK(ratio > 0.5 && ratio < 2.0, "spp %u: observed / reported squared error %.3f", spp[k], ratio);
        result_free(&r);
    }
    double slope = log(rmse[3] / rmse[0]) / log((double)spp[3] / spp[0]);
    printf("  %-52s log-log slope %.3f (expected -0.5)\n", "convergence", slope);
    CHECK(slope > -0.62 && slope < -0.38, "RMSE slope %.3f", slope);
    image_free(&env);
    scene_free(&s);
}

static void test_determinism(void)
{
    scene s;
    BN_CHECK(scene_builtin("cornell", &s) == BN_OK);
    render_camera cam;
    BN_CHECK(camera_from_scene(&s, -1, 24, 16, &cam) == BN_OK);
    result a, b2, c, d;
    path_settings set = path_bed_settings(PATH_BOUNCES_INFINITE, PATH_STRATEGY_MIS);
    set.seed = 1234;
    set.jitter = true;
    bool ok = path_bed_render(&ctx, &s, NULL, &cam, &set, 6, &a);
    set.band_pixels = 8 * 24, set.submit_target_ms = 1e-3; // other bands and one dispatch per submission
    ok &= path_bed_render(&ctx, &s, NULL, &cam, &set, 6, &b2);
    set.band_pixels = 0, set.submit_target_ms = 0, set.seed = 1235;
    ok &= path_bed_render(&ctx, &s, NULL, &cam, &set, 6, &c);
    set.seed = 1234;
    // The same 6 samples added in two steps (progressive rendering) give the same bits too.
    path_tracer pt;
    ok &= path_tracer_create(&ctx, &s, NULL, &cam, &set, &pt) == BN_OK;
    ok &= path_tracer_add_samples(&ctx, &pt, 2) == BN_OK && path_tracer_add_samples(&ctx, &pt, 4) == BN_OK;
    ok &= path_tracer_read(&ctx, &pt, &d.mean, &d.var) == BN_OK;
    path_tracer_destroy(&ctx, &pt);
    CHECK(ok);
    if (ok) {
        size_t n = (size_t)24 * 16;
        bool same = !memcmp(a.mean.px, b2.mean.px, n * 16) && !memcmp(a.var, b2.var, n * 12);
        bool same_steps = !memcmp(a.mean.px, d.mean.px, n * 16) && !memcmp(a.var, d.var, n * 12);
        size_t differ = 0;
        for (size_t i = 0; i < n * 4; i++) differ += a.mean.px[i] != c.mean.px[i];
        printf("  %-52s same seed, other split: %s; in two steps: %s; another seed: %zu of %zu values differ\n",
               "determinism (cornell, jittered)", same ? "identical" : "DIFFERENT", same_steps ? "identical" : "DIFFERENT",
               differ, n * 4);
        CHECK(same, "the same seed with another split into dispatches gave a different image");
        CHECK(same_steps, "adding the samples in two steps gave a different image");
        CHECK(differ > n, "another seed should change most pixels (%zu differ)", differ);
    }
    result_free(&a), result_free(&b2), result_free(&c), result_free(&d);
    scene_free(&s);
}

// A 2 x 2 nearest-filtered sRGB texture on the plane, and an alpha-masked quad above it.
static void test_texture_and_mask(void)
{
    scene_builder b;
    scene_builder_init(&b, "textured");
    int m = path_bed_material(&b, "floor", v3(1, 1, 1), v3(0, 0, 0), false);
    path_bed_floor(&b, m, 1);
    scene_material masked = scene_material_diffuse("masked", 1, 1, 1);
    masked.base_color[3] = 0.2f;
    masked.alpha_mode = SCENE_ALPHA_MASK;
    masked.alpha_cutoff = 0.5f;
    int mm = scene_builder_add_material(&b, &masked);
    scene_builder_add_quad(&b, "ghost", mm, v3(-1, 0.5f, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1); // hides nothing
    scene s;
    scene_builder_finish(&b, &s);
    static const uint8_t texels[16] = {255, 0, 0, 255, 0, 128, 0, 255, 0, 0, 64, 255, 200, 200, 200, 255};
    s.textures = bn_xcalloc(1, sizeof *s.textures);
    s.texture_count = 1;
    s.textures[0].width = s.textures[0].height = 2;
    s.textures[0].rgba8 = bn_xmalloc(16);
    memcpy(s.textures[0].rgba8, texels, 16);
    s.textures[0].nearest = true;
    s.materials[m].base_color_texture = 0;
    image env = path_bed_constant_map(1.0f);
    render_camera cam;
    path_bed_overhead_camera(&cam, 32, 32);
    result r;
    path_settings set = path_bed_settings(0, PATH_STRATEGY_BSDF); // every BSDF ray escapes: exactly the albedo
    if (path_bed_render(&ctx, &s, &env, &cam, &set, 2, &r)) {
        // The builder's texcoords are (s, 1 - t) over corner + s edge_u + t edge_v: u = (x + 1) / 2, v = (z + 1) / 2
        // (glTF v = 0 at the image's top).
        double *exp = bn_xmalloc(sizeof(double) * 3 * 32 * 32);
        for (uint32_t y = 0; y < 32; y++)
            for (uint32_t x = 0; x < 32; x++) {
                double *o = exp + 3 * (y * 32 + x);
                o[0] = o[1] = o[2] = NAN;
                vec3 org, d;
                camera_pixel_ray(&cam, (float)x, (float)y, &org, &d);
                vec3 p = v3_madd(org, d, -org.y / d.y);
                double u = (p.x + 1) / 2, v = (p.z + 1) / 2;
                if (fabs(u - 0.5) < 0.03 || fabs(v - 0.5) < 0.03 || u < 0.02 || u > 0.98 || v < 0.02 || v > 0.98) continue;
                int tx = u < 0.5 ? 0 : 1, ty = v < 0.5 ? 0 : 1;
                for (int c = 0; c < 3; c++) {
                    double e = texels[4 * (ty * 2 + tx) + c] / 255.0;
                    o[c] = e <= 0.04045 ? e / 12.92 : pow((e + 0.055) / 1.055, 2.4);
                }
            }
        check_exact("sRGB texture (nearest), through an alpha-masked quad", &r, exp);
        free(exp);
        result_free(&r);
    }
    // Opaque (alpha above the cutoff), the quad hides the floor: the camera sees its white top, lit by the map.
    s.materials[mm].base_color[3] = 0.9f;
    if (path_bed_render(&ctx, &s, &env, &cam, &set, 2, &r)) {
        double *exp = bn_xmalloc(sizeof(double) * 3 * 32 * 32);
        for (uint32_t i = 0; i < 32 * 32; i++) {
            vec3 o, d;
            camera_pixel_ray(&cam, (float)(i % 32), (float)(i / 32), &o, &d);
            vec3 p = v3_madd(o, d, (0.5f - o.y) / d.y);
            bool on = fabsf(p.x) < 0.97f && fabsf(p.z) < 0.97f;
            exp[3 * i] = exp[3 * i + 1] = exp[3 * i + 2] = on ? 1.0 : NAN;
        }
        check_exact("the same quad opaque (alpha above the cutoff)", &r, exp);
        free(exp);
        result_free(&r);
    }
    image_free(&env);
    scene_free(&s);
}

typedef struct glossy_arg {
    scene_material m;
    scene_light l;
    vec3 eye;
} glossy_arg;

static void fill_glossy(vec3 p, vec3 view, double out[3], const void *arg) // its own wo, from a->eye
{
    const glossy_arg *a = arg;
    const float base[3] = {a->m.base_color[0], a->m.base_color[1], a->m.base_color[2]};
    brdf_params bp = brdf_from_material(&a->m, base);
    vec3 to = v3_sub(v3_load(a->l.position), p), wo = v3_norm(v3_sub(a->eye, p));
    double d2 = v3_dot(to, to);
    vec3 wi = v3_scale(to, 1.0f / sqrtf((float)d2));
    float f[3];
    brdf_eval(&bp, v3(0, 1, 0), wi, wo, f);
    double E = a->l.intensity * wi.y / d2;
    for (int c = 0; c < 3; c++) out[c] = f[c] * E * a->l.color[c];
}


static void test_glossy(void)
{
    scene_material m = scene_material_diffuse("glossy", 0.8f, 0.6f, 0.4f);
    m.metallic = 0.3f, m.roughness = 0.6f; // e = 2 / 0.6^4 - 2 = 13.4
    {
        scene_builder b;
        scene_builder_init(&b, "glossy plane");
        path_bed_floor(&b, scene_builder_add_material(&b, &m), 1);
        glossy_arg a = {.m = m, .l = scene_light_point("bulb", v3(0.1f, 0.9f, -0.5f), 3.0f, v3(1, 1, 1)), .eye = v3(0, 2.2f, 1.2f)};
        scene_builder_add_light(&b, &a.l);
        scene s;
        scene_builder_finish(&b, &s);
        render_camera cam;
        path_bed_overhead_camera(&cam, 32, 32);
        double *exp = floor_expected(&cam, 1, 0.02f, fill_glossy, &a);
        result r;
        path_settings set = path_bed_settings(0, PATH_STRATEGY_MIS);
        set.glossy = true;
        if (path_bed_render(&ctx, &s, NULL, &cam, &set, 2, &r)) {
            check_exact("glossy BRDF: point light, against C brdf_eval", &r, exp);
            // The diffuse term is at most rho_d / pi * I / h^2 (right under the light, h = 0.9).
            const float base[3] = {0.8f, 0.6f, 0.4f};
            brdf_params bp = brdf_from_material(&m, base);
            double peak = 0, diffuse_peak = bp.diffuse[0] / M_PI * a.l.intensity / (0.9 * 0.9);
            for (int i = 0; i < 32 * 32; i++)
                if (isfinite(exp[3 * i])) peak = fmax(peak, exp[3 * i]);
            printf("  %-52s highlight peak %.3f against the diffuse term's largest %.3f\n", "", peak, diffuse_peak);
            CHECK(peak > 1.5 * diffuse_peak, "the highlight should be in the image (%g vs %g)", peak, diffuse_peak);
            result_free(&r);
        }
        free(exp);
        scene_free(&s);
    }
    {
        scene_builder b;
        scene_builder_init(&b, "glossy plane");
        path_bed_floor(&b, scene_builder_add_material(&b, &m), 1);
        scene s;
        scene_builder_finish(&b, &s);
        envmap_sky sky = envmap_sky_default;
        sky.sun_deg = 10, sky.elev_deg = 60, sky.illum = 20;
        image env;
        BN_CHECK(envmap_sky_generate(&sky, 128, &env) == BN_OK);
        // At normal incidence (wo = n) r(wi) . wo = cos(theta_i), so f cos = rho_d/pi c + rho_s (e+2)/(2pi) c^(e+1)
        // and over a texel of row j: sum L (2pi/W) [rho_d/pi (c0^2 - c1^2)/2 + rho_s/(2pi) (c0^(e+2) - c1^(e+2))].
        const float base[3] = {0.8f, 0.6f, 0.4f};
        brdf_params bp = brdf_from_material(&m, base);
        double val[3] = {0, 0, 0}, e = bp.exponent;
        for (uint32_t j = 0; j < env.height / 2; j++) {
            double c0 = cos(M_PI * j / env.height), c1 = cos(M_PI * (j + 1) / env.height);
            for (int c = 0; c < 3; c++) {
                double w = 2 * M_PI / env.width *
                           (bp.diffuse[c] / M_PI * (c0 * c0 - c1 * c1) / 2 + bp.specular[c] / (2 * M_PI) * (pow(c0, e + 2) - pow(c1, e + 2)));
                for (uint32_t i = 0; i < env.width; i++) val[c] += image_at(&env, i, j)[c] * w;
            }
        }
        render_camera cam;
        path_bed_top_camera(&cam, 16, 16);
        double *exp = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, val);
        for (int st = 0; st < 3; st++) {
            result r;
            path_settings set = path_bed_settings(0, (path_strategy)st);
            set.glossy = true;
            if (!path_bed_render(&ctx, &s, &env, &cam, &set, st == PATH_STRATEGY_BSDF ? 512 : 128, &r)) continue;
            char what[96];
            snprintf(what, sizeof what, "glossy BRDF under a sky, normal incidence, %s", path_strategy_names[st]);
            check_mean(what, &r, exp);
            result_free(&r);
        }
        free(exp);
        image_free(&env);
        scene_free(&s);
    }
}

typedef struct diag_arg {
    vec3 wall[4];
    double L_wall[3], rho_floor[3];
} diag_arg;

static void fill_diag(vec3 p, double out[3], const void *arg)
{
    const diag_arg *a = arg;
    double F = form_factor(p, v3(0, 1, 0), a->wall, 4);
    for (int c = 0; c < 3; c++) out[c] = a->rho_floor[c] / M_PI * a->L_wall[c] * M_PI * F;
}

// A wall x = 0 (facing +X, 1 x 1 above the floor) lit by a directional light; the floor in front of it receives
// one bounce. Diagnostic: L = rho_f / pi * L_wall * pi F(x -> wall), whatever stands between them.
static void test_rsm_diagnostic(void)
{
    const vec3 rho_w = v3(0.8f, 0.4f, 0.2f), rho_f = v3(0.5f, 0.7f, 0.9f);
    const float E_perp = 3;
    vec3 ldir = v3_norm(v3(-1, -1, 0));
    diag_arg a = {.rho_floor = {rho_f.x, rho_f.y, rho_f.z}};
    for (int c = 0; c < 3; c++) a.L_wall[c] = v3_get(rho_w, c) / M_PI * E_perp * (-ldir.x); // E = E_perp cos
    a.wall[0] = v3(0, 0, -0.5f), a.wall[1] = v3(0, 1, -0.5f), a.wall[2] = v3(0, 1, 0.5f), a.wall[3] = v3(0, 0, 0.5f);
    for (int occ = 0; occ < 2; occ++) {
        scene_builder b;
        scene_builder_init(&b, "wall and floor");
        int mf = path_bed_material(&b, "floor", rho_f, v3(0, 0, 0), false);
        int mw = path_bed_material(&b, "wall", rho_w, v3(0, 0, 0), false);
        scene_builder_add_quad(&b, "floor", mf, v3(0, 0, 0.5f), v3(1, 0, 0), v3(0, 0, -1), 1, 1);
        scene_builder_add_quad(&b, "wall", mw, v3(0, 0, -0.5f), v3(0, 1, 0), v3(0, 0, 1), 1, 1);
        if (occ) { // a black block between the wall and the floor pixels (x > 0.3), low enough to leave the wall
                   // in full light (the light ray to the wall at height h passes x at height h + x)
            int mb = path_bed_material(&b, "black", v3(0, 0, 0), v3(0, 0, 0), false);
            scene_builder_add_box(&b, "block", mb, m4_translate(v3(0.2f, 0.06f, 0)), v3(0.1f, 0.12f, 1.2f));
        }
        scene_light l = scene_light_directional("sun", ldir, E_perp, v3(1, 1, 1));
        scene_builder_add_light(&b, &l);
        scene s;
        scene_builder_finish(&b, &s);
        render_camera cam;
        camera_look_at(&cam, v3(0.6f, 1.4f, 0.9f), v3(0.6f, 0, 0), 0.7f, 24, 24, 0.01f, 10);
        double *exp = bn_xmalloc(sizeof(double) * 3 * 24 * 24);
        for (size_t i = 0; i < 24 * 24; i++) { // pixels that see the floor at 0.3 < x < 0.95, |z| < 0.47
            vec3 o, d;
            camera_pixel_ray(&cam, (float)(i % 24), (float)(i / 24), &o, &d);
            vec3 p = v3_madd(o, d, -o.y / d.y);
            exp[3 * i] = exp[3 * i + 1] = exp[3 * i + 2] = NAN;
            if (p.x > 0.3f && p.x < 0.95f && fabsf(p.z) < 0.47f) fill_diag(p, exp + 3 * i, &a);
        }
        result r;
        path_settings set = path_bed_settings(1, PATH_STRATEGY_MIS);
        set.mode = PATH_MODE_RSM_DIAGNOSTIC;
        if (path_bed_render(&ctx, &s, NULL, &cam, &set, 256, &r)) {
            check_mean(occ ? "RSM diagnostic, occluder between floor and wall" : "RSM diagnostic: floor lit by a wall",
                       &r, exp);
            result_free(&r);
        }
        if (occ) { // the real one-bounce light is blocked by the occluder: the path tracer must see less
            result full, direct;
            path_settings fs = path_bed_settings(1, PATH_STRATEGY_MIS), ds = path_bed_settings(0, PATH_STRATEGY_MIS);
            if (path_bed_render(&ctx, &s, NULL, &cam, &fs, 64, &full) && path_bed_render(&ctx, &s, NULL, &cam, &ds, 64, &direct)) {
                double ind = 0, diag = 0;
                for (size_t i = 0; i < 24 * 24; i++)
                    if (isfinite(exp[3 * i])) ind += full.mean.px[4 * i] - direct.mean.px[4 * i], diag += exp[3 * i];
                printf("  %-52s path tracer one bounce / no-visibility closed form = %.3f\n", "visibility matters", ind / diag);
                CHECK(ind < 0.97 * diag, "the occluder should block part of the indirect light: %g vs %g", ind, diag);
            }
            result_free(&full), result_free(&direct);
        }
        free(exp);
        scene_free(&s);
    }
}

int main(void)
{
    gpu_test_init(&ctx, false);
    printf("path shader: %s\n", ctx.shader_float64 ? "path_trace.comp" : "path_trace_f.comp (RT_NO_FP64)");
    static const path_bed_case tests[] = {
        {"punctual lights", test_punctual}, {"constant map", test_constant_map}, {"furnace", test_furnace},
        {"area light", test_area_light}, {"environment sampling", test_env_sampling}, {"convergence", test_convergence},
        {"determinism", test_determinism}, {"texture and mask", test_texture_and_mask}, {"glossy BRDF", test_glossy}, {"RSM diagnostic", test_rsm_diagnostic},
    };
    path_bed_run(tests, sizeof tests / sizeof *tests);
    gpu_test_finish(&ctx);
    return check_report();
}
