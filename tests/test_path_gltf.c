// The path tracer with the glTF metallic-roughness BRDF (`--brdf gltf`, shaders/brdf_gltf.h) on the default
// device with validation on (tests/CMakeLists.txt sets BOUNCE_VALIDATE=sync):
//  - GPU = C twin: a point light's highlight on a plane, pixel by pixel, against bg_eval from the same header
//    compiled as C (zero variance at pixel centres with bounces 0: held to 1e-4 relative);
//  - importance against uniform sampling: a plane under a sky at normal incidence, rendered with the
//    visible-normal sampler (BSDF only, and MIS with the environment), and with uniform hemisphere directions,
//    all against the closed form sum over texels of L int_texel f cos (C quadrature of bg_eval per texel);
//  - white furnace: a white metal plane under a constant map of 1 seen at many angles: each pixel is the
//    single-scattering albedo E(mu) (C quadrature of bg_eval), never above 1; the same for a white metal sphere
//    (the disc's mean against the mean of E(mu), with unlimited bounces);
//  - roughness 0 (alpha at its floor): a copper mirror shows the texel of each pixel's mirror direction times the
//    Fresnel term, with MIS and with BSDF sampling alone, every value finite;
//  - grazing emitters (issue 9's robustness cases): no NaN or Inf, and nothing on a floor no light reaches;
//  - the whole material per point (GPU = C twin, material_gltf.h compiled as C): a quad with 4x4 base colour,
//    metallic-roughness, normal and anisotropy textures (nearest), KHR_texture_transform and TEXCOORD_1 on some
//    slots, file tangents of either handedness, lit by a point light, pixel by pixel against the same evaluation
//    in C (barycentrics from the scene's own triangles, texels by the same wrap and sRGB decode).
// Statistical checks compare the mean over a set of pixels with its expected value within 5 standard deviations
// of the reported variance (sigma = sqrt(sum var) / N) plus 1e-4 relative for the quadrature of the reference.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "brdf_gltf.h"
#include "material_gltf.h"
#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "scene/build.h"
#include "support/path_bed.h"
#include "support/path_gltf_twin.h"

#define Z 5.0

static gpu_context ctx;

// Mean over the pixels where expected is finite against the mean of expected, per channel, within Z sigma +
// 1e-4 relative (the glTF material's float evaluation order differs from the closed forms'). Largest |d| / sigma.
static double check_mean(const char *what, const result *r, const double *expected)
{
    return path_bed_check_mean(what, r, expected, Z, 1e-4);
}


static scene plane_scene(const scene_material *m, const scene_light *light)
{
    scene_builder b;
    scene_builder_init(&b, "gltf plane");
    int id = scene_builder_add_material(&b, m);
    scene_builder_add_quad(&b, "floor", id, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1);
    if (light) scene_builder_add_light(&b, light);
    scene s;
    scene_builder_finish(&b, &s);
    return s;
}

static bg_material bg_of(const scene_material *m)
{
    return (bg_material){.base = BG_V3(m->base_color[0], m->base_color[1], m->base_color[2]), .metallic = m->metallic,
                         .roughness = m->roughness, .aniso_cos = 1};
}
// A direction in the floor's local frame (n = +y; any tangent frame: the material is isotropic).
static bg_v3 floor_local(vec3 w) { return BG_V3(w.x, w.z, w.y); }

// ---- GPU = C twin -------------------------------------------------------------------------------------------------
typedef struct light_arg {
    bg_material m;
    scene_light l;
} light_arg;

static void fill_light(vec3 p, vec3 wo, double out[3], const void *arg)
{
    const light_arg *a = arg;
    vec3 to = v3_sub(v3_load(a->l.position), p);
    double d2 = v3_dot(to, to);
    vec3 wi = v3_scale(to, 1.0f / sqrtf((float)d2));
    bg_v3 f = bg_eval(a->m, floor_local(wi), floor_local(wo));
    double E = a->l.intensity * wi.y / d2;
    out[0] = f.x * E, out[1] = f.y * E, out[2] = f.z * E;
}

static void test_point_light(void)
{
    static const float cases[][2] = {{0.0f, 0.3f}, {1.0f, 0.5f}, {0.4f, 0.8f}}; // metallic, roughness
    for (int k = 0; k < 3; k++) {
        scene_material m = scene_material_diffuse("gltf", 0.8f, 0.6f, 0.4f);
        m.metallic = cases[k][0], m.roughness = cases[k][1];
        light_arg a = {.m = bg_of(&m), .l = scene_light_point("bulb", v3(0.1f, 0.9f, -0.5f), 3.0f, v3(1, 1, 1))};
        scene s = plane_scene(&m, &a.l);
        render_camera cam;
        camera_look_at(&cam, v3(0, 2.2f, 1.2f), v3(0, 0, 0), 0.6f, 32, 32, 0.01f, 100);
        double *exp = floor_expected(&cam, 1, 0.02f, fill_light, &a);
        path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 3, .gltf = true};
        result r;
        if (path_bed_render(&ctx, &s, NULL, &cam, &set, 2, &r)) {
            uint32_t bad = 0, n = 0;
            double worst = 0, peak = 0;
            for (size_t i = 0; i < 32 * 32; i++)
                for (int c = 0; c < 3; c++) {
                    double e = exp[3 * i + c];
                    if (!isfinite(e)) continue;
                    double d = fabs(r.mean.px[4 * i + c] - e);
                    n++, peak = fmax(peak, e);
                    worst = fmax(worst, d / (fabs(e) + 1e-6));
                    // The same operations in GLSL and C; the GPU's sqrt, division and pow differ in the last bits.
                    bad += d > 1e-4 * fabs(e) + 1e-6;
                }
            printf("  point light, metallic %.1f roughness %.1f: %u values, largest relative error %.2g (peak %.3f)\n", cases[k][0],
                   cases[k][1], n, worst, peak);
            CHECK(n > 0 && bad == 0, "GPU and C glTF BRDF differ: %u of %u values", bad, n);
            result_free(&r);
        }
        free(exp);
        scene_free(&s);
    }
}



static void test_sky(void)
{
    scene_material m = scene_material_diffuse("gltf", 0.9f, 0.7f, 0.3f);
    m.metallic = 1.0f, m.roughness = 0.5f;
    scene s = plane_scene(&m, NULL);
    envmap_sky sky = envmap_sky_default;
    sky.sun_deg = 10, sky.elev_deg = 65, sky.illum = 20;
    image env;
    BN_CHECK(envmap_sky_generate(&sky, 64, &env) == BN_OK);
    // L(n) = sum over texels of L_texel int_texel f(l, n) l_n dl: 8 x 8 midpoint points per texel in (cos theta, phi)
    // (equal solid angle), upper hemisphere only. The map is lat-long with +Y up (envmap.h): row j covers theta in
    // [pi j / H, pi (j + 1) / H] from +Y; phi as latlong_dir.
    bg_material g = bg_of(&m);
    double val[3] = {0, 0, 0};
    bg_v3 v = BG_V3(0, 0, 1);
    for (uint32_t j = 0; j < env.height / 2; j++) {
        double c0 = cos(M_PI * j / env.height), c1 = cos(M_PI * (j + 1) / env.height);
        for (uint32_t i = 0; i < env.width; i++) {
            double acc[3] = {0, 0, 0};
            for (int a = 0; a < 8; a++)
                for (int b = 0; b < 8; b++) {
                    double ct = c0 + (c1 - c0) * (a + 0.5) / 8, st = sqrt(fmax(0, 1 - ct * ct));
                    double ph = 2 * M_PI * ((i + (b + 0.5) / 8) / env.width - 0.5);
                    vec3 w = v3((float)(st * sin(ph)), (float)ct, (float)(-st * cos(ph))); // latlong_dir
                    bg_v3 f = bg_eval(g, floor_local(w), v);
                    acc[0] += f.x * ct, acc[1] += f.y * ct, acc[2] += f.z * ct;
                }
            double omega = 2 * M_PI / env.width * (c0 - c1) / 64;
            const float *L = image_at(&env, i, j);
            for (int c = 0; c < 3; c++) val[c] += L[c] * acc[c] * omega;
        }
    }
    render_camera cam;
    path_bed_top_camera(&cam, 16, 16);
    double *exp = floor_expected(&cam, 1, 0.02f, path_bed_fill_constant, val);
    struct {
        const char *what;
        path_strategy st;
        bool uniform;
        uint32_t spp;
    } runs[] = {{"sky, metal r 0.5: BSDF only, visible normals", PATH_STRATEGY_BSDF, false, 256},
                {"sky, metal r 0.5: BSDF only, uniform hemisphere", PATH_STRATEGY_BSDF, true, 1024},
                {"sky, metal r 0.5: MIS, visible normals", PATH_STRATEGY_MIS, false, 128},
                {"sky, metal r 0.5: MIS, uniform hemisphere", PATH_STRATEGY_MIS, true, 128}};
    double var_vndf = 0, var_uniform = 0;
    for (int k = 0; k < 4; k++) {
        path_settings set = {.bounces = 0, .strategy = runs[k].st, .env_scale = 1, .seed = 11, .gltf = true, .uniform_bsdf = runs[k].uniform};
        result r;
        if (!path_bed_render(&ctx, &s, &env, &cam, &set, runs[k].spp, &r)) continue;
        check_mean(runs[k].what, &r, exp);
        double vs = 0;
        for (size_t i = 0; i < 16 * 16; i++) vs += r.var[3 * i + 1] * runs[k].spp; // variance of one sample
        if (k == 0) var_vndf = vs;
        if (k == 1) var_uniform = vs;
        result_free(&r);
    }
    printf("  per-sample variance, BSDF only: visible normals %.3g, uniform %.3g (%.1fx)\n", var_vndf / 256, var_uniform / 256,
           var_uniform / var_vndf);
    CHECK(var_vndf < var_uniform, "importance sampling should have less variance than uniform sampling");
    free(exp);
    image_free(&env);
    scene_free(&s);
}

// ---- white furnace ----------------------------------------------------------------------------------------------
#define MU_TABLE 129

typedef struct furnace_arg {
    double table[MU_TABLE]; // E at mu = k / (MU_TABLE - 1)
} furnace_arg;

static void fill_furnace(vec3 p, vec3 wo, double out[3], const void *arg)
{
    const furnace_arg *a = arg;
    (void)p;
    double x = fmin(fmax(wo.y, 0.0), 1.0) * (MU_TABLE - 1);
    int k = (int)x < MU_TABLE - 1 ? (int)x : MU_TABLE - 2;
    double e = a->table[k] + (x - k) * (a->table[k + 1] - a->table[k]); // linear: error ~ (1/128)^2 E'' / 8
    out[0] = out[1] = out[2] = e;
}

static void test_white_furnace(void)
{
    image env;
    BN_CHECK(image_alloc(&env, 64, 32, "white") == BN_OK);
    for (size_t i = 0; i < 64 * 32; i++) env.px[4 * i] = env.px[4 * i + 1] = env.px[4 * i + 2] = env.px[4 * i + 3] = 1;
    static const float rough[] = {0.3f, 0.7f, 1.0f};
    for (int k = 0; k < 3; k++) {
        scene_material m = scene_material_diffuse("white metal", 1, 1, 1);
        m.metallic = 1, m.roughness = rough[k];
        scene s = plane_scene(&m, NULL);
        furnace_arg *a = bn_xmalloc(sizeof *a);
        for (int t = 0; t < MU_TABLE; t++) a->table[t] = albedo(bg_of(&m), fmax((double)t / (MU_TABLE - 1), 1e-3));
        // Looking at the plane from low and close: the pixels see it from mu ~ 0.15 to ~ 0.95.
        render_camera cam;
        camera_look_at(&cam, v3(0, 0.35f, 1.3f), v3(0, 0, -0.3f), 1.4f, 24, 24, 0.01f, 100);
        double *exp = floor_expected(&cam, 1, 0.0f, fill_furnace, a);
        path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 5, .gltf = true};
        result r;
        if (path_bed_render(&ctx, &s, &env, &cam, &set, 256, &r)) {
            char what[96];
            snprintf(what, sizeof what, "white furnace, white metal r %.1f (E(mu) %.3f .. %.3f)", rough[k], a->table[MU_TABLE / 8], a->table[MU_TABLE - 1]);
            check_mean(what, &r, exp);
            // No pixel above 1 beyond its own noise: the single-scattering model only loses energy.
            uint32_t over = 0, n = 0;
            double hi = 0;
            for (size_t i = 0; i < 24 * 24; i++) {
                if (!isfinite(exp[3 * i])) continue;
                n++;
                hi = fmax(hi, r.mean.px[4 * i + 1]);
                over += r.mean.px[4 * i + 1] > 1 + Z * sqrt(r.var[3 * i + 1]);
            }
            printf("  %-58s brightest pixel %.4f of %u\n", "", hi, n);
            CHECK(over == 0, "%u pixels above 1 beyond 5 sigma", over);
            result_free(&r);
        }
        free(exp);
        free(a);
        scene_free(&s);
    }
    image_free(&env);
}

// A white metal sphere (roughness 0.7) under the map of 1, seen by an orthographic camera: no pixel above 1 beyond
// its noise, and the disc's mean equal to the mean of E(mu) over its pixels (mu from the exact sphere at each pixel
// centre, pixels with mu < 0.2 left out: the faceted silhouette). The tessellation moves the surface the pixels
// see; its error is estimated by halving it (32 x 16 against 64 x 32 facets) and allowed on top of 5 sigma.
static void test_sphere_furnace(void)
{
    image env;
    BN_CHECK(image_alloc(&env, 64, 32, "white") == BN_OK);
    for (size_t i = 0; i < 64 * 32; i++) env.px[4 * i] = env.px[4 * i + 1] = env.px[4 * i + 2] = env.px[4 * i + 3] = 1;
    scene_material m = scene_material_diffuse("white metal", 1, 1, 1);
    m.metallic = 1, m.roughness = 0.7f;
    furnace_arg *a = bn_xmalloc(sizeof *a);
    for (int t = 0; t < MU_TABLE; t++) a->table[t] = albedo(bg_of(&m), fmax((double)t / (MU_TABLE - 1), 1e-3));
    const uint32_t W = 32;
    render_camera cam;
    memset(&cam, 0, sizeof cam);
    cam.width = cam.height = W, cam.ortho = true, cam.znear = 0.1f, cam.zfar = 10;
    cam.view = m4_look_at(v3(0, 0, 3), v3(0, 0, 0), v3(0, 1, 0));
    cam.proj = m4_ortho(1.1f, 1.1f, 0.1f, 10);
    camera_update(&cam);
    double *exp = bn_xmalloc(sizeof(double) * 3 * W * W);
    for (uint32_t i = 0; i < W * W; i++) {
        vec3 org, d;
        camera_pixel_ray(&cam, (float)(i % W), (float)(i / W), &org, &d);
        double r2 = (double)org.x * org.x + (double)org.y * org.y, mu = sqrt(fmax(0.0, 1 - r2));
        double x = fmin(fmax(mu, 0.0), 1.0) * (MU_TABLE - 1);
        int k = (int)x < MU_TABLE - 1 ? (int)x : MU_TABLE - 2;
        double v = r2 < 1 && mu >= 0.2 ? a->table[k] + (x - k) * (a->table[k + 1] - a->table[k]) : NAN;
        exp[3 * i] = exp[3 * i + 1] = exp[3 * i + 2] = v;
    }
    double mean[2] = {0, 0}, sigma = 0, ref = 0;
    uint32_t n = 0, over = 0;
    for (int t = 0; t < 2; t++) {
        scene_builder b;
        scene_builder_init(&b, "sphere");
        scene_builder_add_uv_sphere(&b, "ball", scene_builder_add_material(&b, &m), m4_identity(), 1.0f, t ? 64 : 32, t ? 32 : 16);
        scene s;
        scene_builder_finish(&b, &s);
        path_settings set = {.bounces = PATH_BOUNCES_INFINITE, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 21, .gltf = true};
        result r;
        if (path_bed_render(&ctx, &s, &env, &cam, &set, 256, &r)) {
            double sum = 0, var = 0;
            n = 0, ref = 0;
            for (uint32_t i = 0; i < W * W; i++) {
                over += r.mean.px[4 * i + 1] > 1 + Z * sqrt(r.var[3 * i + 1]);
                if (!isfinite(exp[3 * i])) continue;
                sum += r.mean.px[4 * i + 1], var += r.var[3 * i + 1], ref += exp[3 * i + 1], n++;
            }
            mean[t] = sum / n, ref /= n;
            if (t) sigma = sqrt(var) / n;
            result_free(&r);
        }
        scene_free(&s);
    }
    double tess = fabs(mean[1] - mean[0]);
    printf("  %-58s %.5f vs %.5f (sigma %.2g, tessellation %.2g, %u px); 32 x 16 facets: %.5f\n",
           "white furnace, white metal sphere r 0.7, bounces inf", mean[1], ref, sigma, tess, n, mean[0]);
    CHECK(n > 0 && fabs(mean[1] - ref) <= Z * sigma + tess, "sphere furnace: %g vs E(mu) %g", mean[1], ref);
    CHECK(over == 0, "%u sphere pixels above 1 beyond 5 sigma", over);
    free(exp);
    free(a);
    image_free(&env);
}

// Roughness 0 (alpha at its floor, 1e-3): a nearly perfect copper mirror under a sunless sky. Each pixel sees the
// texel of its mirror direction, times the metal's Fresnel at v.h = mu and the white-metal albedo E(mu) at that
// alpha. GGX has a long tail (the part of D's mass beyond a half-angle t is ~ alpha^2 / t^2), so pixels whose
// mirror direction is within a quarter texel of a texel edge are left out: the rest spill at most
// (1e-3 / 0.01)^2 = 1e-2 of their light into neighbours that differ by less than 10 % in a sky without a sun,
// 1e-3 relative. Over the lobe v.h moves by ~alpha, so F by at most 5 (1 - base) alpha < 2.5e-3. 5e-3 relative
// is allowed on top of 5 sigma. Also every value finite with unlimited bounces (path_bed_render(&ctx, ) checks).
static void test_mirror(void)
{
    scene_material m = scene_material_diffuse("copper mirror", 0.95f, 0.64f, 0.54f);
    m.metallic = 1, m.roughness = 0;
    scene s = plane_scene(&m, NULL);
    envmap_sky sky = envmap_sky_default;
    sky.illum = 0; // no sun: a smooth sky
    image env;
    BN_CHECK(envmap_sky_generate(&sky, 64, &env) == BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0, 1.2f, 1.6f), v3(0, 0, 0), 0.9f, 16, 16, 0.01f, 100);
    bg_material white = bg_of(&m);
    white.base = BG_V3(1, 1, 1);
    double *exp = bn_xmalloc(sizeof(double) * 3 * 16 * 16);
    for (uint32_t i = 0; i < 16 * 16; i++) {
        double *o = exp + 3 * i;
        o[0] = o[1] = o[2] = NAN;
        vec3 org, d;
        camera_pixel_ray(&cam, (float)(i % 16), (float)(i / 16), &org, &d);
        if (d.y >= 0) continue;
        vec3 p = v3_madd(org, d, -org.y / d.y);
        if (fabsf(p.x) > 0.98f || fabsf(p.z) > 0.98f) continue;
        vec3 r = v3(d.x, -d.y, d.z); // the mirror direction
        float u, v;
        envmap_uv(r, &u, &v);
        double fu = u * env.width - floor(u * env.width), fv = v * env.height - floor(v * env.height);
        if (fu < 0.25 || fu > 0.75 || fv < 0.25 || fv > 0.75) continue;
        const float *L = image_at(&env, (uint32_t)(u * env.width) % env.width, (uint32_t)(v * env.height) % env.height);
        double mu = -d.y, e = albedo(white, mu), w5 = pow(1 - mu, 5);
        for (int c = 0; c < 3; c++) o[c] = (m.base_color[c] + (1 - m.base_color[c]) * w5) * e * L[c];
    }
    for (int st = 0; st < 2; st++) {
        path_settings set = {.bounces = PATH_BOUNCES_INFINITE, .strategy = st ? PATH_STRATEGY_BSDF : PATH_STRATEGY_MIS,
                             .env_scale = 1, .seed = 4, .gltf = true};
        result r;
        if (!path_bed_render(&ctx, &s, &env, &cam, &set, 64, &r)) continue;
        uint32_t bad = 0, n = 0;
        double worst = 0;
        for (uint32_t i = 0; i < 16 * 16; i++)
            for (int c = 0; c < 3; c++) {
                double e = exp[3 * i + c];
                if (!isfinite(e)) continue;
                double dd = fabs(r.mean.px[4 * i + c] - e), tol = Z * sqrt(r.var[3 * i + c]) + 5e-3 * e;
                n++, worst = fmax(worst, dd / (e + 1e-6));
                bad += dd > tol;
            }
        printf("  roughness 0 copper mirror under a sunless sky, %-4s: %u values, largest relative error %.2g\n", st ? "bsdf" : "mis", n, worst);
        CHECK(n > 0 && bad == 0, "mirror: %u of %u values off the mirrored texel", bad, n);
        result_free(&r);
    }
    free(exp);
    image_free(&env);
    scene_free(&s);
}

// Robustness (issue 9's cases, test_path.c "grazing lights", with the glTF BRDF): a floor x in [-1, 0] beside an
// emitter 1e-25 above its plane or in it (the floor receives nothing: 0 within the noise), and a tiny (1e-4 m)
// emitter edge-on just above it (p_A = 1e8, cos ~ 1e-7); roughness 0 and 0.5, unlimited bounces, MIS: every
// value finite (path_bed_render(&ctx, ) checks).
static void test_grazing(void)
{
    for (int config = 0; config < 3; config++)
        for (int k = 0; k < 2; k++) {
            scene_material fm = scene_material_diffuse("floor", 0.8f, 0.8f, 0.8f);
            fm.metallic = 0.5f, fm.roughness = k ? 0.5f : 0.0f;
            scene_material lm = scene_material_diffuse("light", 0, 0, 0);
            lm.emissive[0] = lm.emissive[1] = lm.emissive[2] = 50;
            scene_builder b;
            scene_builder_init(&b, "grazing");
            int f = scene_builder_add_material(&b, &fm), l = scene_builder_add_material(&b, &lm);
            scene_builder_add_quad(&b, "floor", f, v3(-1, 0, 1), v3(1, 0, 0), v3(0, 0, -2), 1, 1);
            if (config == 0) scene_builder_add_quad(&b, "light", l, v3(0.5f, 1e-25f, -1), v3(1, 0, 0), v3(0, 0, 2), 1, 1);
            else if (config == 1) scene_builder_add_quad(&b, "light", l, v3(0.5f, 0, 1), v3(1, 0, 0), v3(0, 0, -2), 1, 1);
            else scene_builder_add_quad(&b, "light", l, v3(0.5f, 1e-7f, -5e-5f), v3(0, 1e-4f, 0), v3(0, 0, 1e-4f), 1, 1);
            scene s;
            scene_builder_finish(&b, &s);
            render_camera cam;
            camera_look_at(&cam, v3(-0.5f, 1.5f, 1.2f), v3(-0.5f, 0, 0), 0.9f, 16, 16, 0.01f, 100);
            path_settings set = {.bounces = PATH_BOUNCES_INFINITE, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 13 + config, .gltf = true};
            result r;
            if (path_bed_render(&ctx, &s, NULL, &cam, &set, 64, &r)) {
                if (config < 2) {
                    double *exp = bn_xmalloc(sizeof(double) * 3 * 16 * 16);
                    for (size_t i = 0; i < 16 * 16; i++) {
                        vec3 o, d;
                        camera_pixel_ray(&cam, (float)(i % 16), (float)(i / 16), &o, &d);
                        vec3 p = v3_madd(o, d, -o.y / d.y);
                        bool floor = d.y < 0 && p.x < -0.02f && p.x > -0.98f && fabsf(p.z) < 0.98f;
                        exp[3 * i] = exp[3 * i + 1] = exp[3 * i + 2] = floor ? 0.0 : NAN;
                    }
                    char what[96];
                    snprintf(what, sizeof what, "floor beside a grazing emitter (%s), roughness %.1f", config ? "coplanar" : "1e-25 above",
                             fm.roughness);
                    check_mean(what, &r, exp);
                    free(exp);
                } else {
                    printf("  tiny edge-on emitter, roughness %.1f: all %u pixels finite\n", fm.roughness, r.w * r.h);
                }
                result_free(&r);
            }
            scene_free(&s);
        }
}

// ---- the whole material per point: GPU = C twin ----------------------------------------------------------------
typedef struct tex_arg {
    const scene *s;
    scene_light l;
    int uv_margin_bad; // set per pixel: the point lies within the margin of a texel boundary of some slot
} tex_arg;

// The radiance the GPU computes at floor point p towards wo with bounces 0: surface_build + surface_gltf of
// path_trace.glsl in C, then bg_eval x the point light's irradiance on the mapped normal.
static void fill_textured(vec3 p, vec3 wo, double out[3], const void *arg)
{
    tex_arg *a = (tex_arg *)arg;
    const scene *s = a->s;
    const scene_material *m = &s->materials[0];
    out[0] = out[1] = out[2] = NAN;
    for (uint32_t tri = 0; tri < s->index_count / 3; tri++) {
        const uint32_t *ix = s->indices + 3 * tri;
        vec3 A = v3_load(s->positions + 3 * ix[0]), B = v3_load(s->positions + 3 * ix[1]), C = v3_load(s->positions + 3 * ix[2]);
        vec3 e1 = v3_sub(B, A), e2 = v3_sub(C, A), q = v3_sub(p, A), n = v3_cross(e1, e2);
        float d = v3_dot(n, n), u = v3_dot(v3_cross(q, e2), n) / d, v = v3_dot(v3_cross(e1, q), n) / d, w = 1 - u - v;
        if (u < 0 || v < 0 || w < 0) continue;
        float uv0[2], uv1[2], t[4];
        for (int c = 0; c < 2; c++) {
            uv0[c] = w * s->texcoords[2 * ix[0] + c] + u * s->texcoords[2 * ix[1] + c] + v * s->texcoords[2 * ix[2] + c];
            uv1[c] = w * s->texcoords1[2 * ix[0] + c] + u * s->texcoords1[2 * ix[1] + c] + v * s->texcoords1[2 * ix[2] + c];
        }
        for (int c = 0; c < 4; c++) t[c] = w * s->tangents[4 * ix[0] + c] + u * s->tangents[4 * ix[1] + c] + v * s->tangents[4 * ix[2] + c];
        float sw = s->tangents[4 * ix[0] + 3] < 0 ? -1.0f : 1.0f;
        bool edge = false;
        float suv[2], alpha;
        bg_v3 ng = BG_V3(0, 1, 0), ft = BG_V3(1, 0, 0), ns = ng;
        slot_uv_c(m, SCENE_TEX_BASE_COLOR, uv0, uv1, suv);
        bg_v3 base = texel_at(s, m->base_color_texture, suv, true, &alpha, &edge);
        base = BG_V3(base.x * m->base_color[0], base.y * m->base_color[1], base.z * m->base_color[2]);
        slot_uv_c(m, SCENE_TEX_NORMAL, uv0, uv1, suv);
        bg_v3 nm = mg_normal_map(ns, BG_V3(t[0], t[1], t[2]), sw, texel_at(s, m->normal_texture, suv, false, NULL, &edge), m->normal_scale, ft);
        if (bg_dot(nm, ng) > 0) ns = nm;
        slot_uv_c(m, SCENE_TEX_METALLIC_ROUGHNESS, uv0, uv1, suv);
        bg_v3 mr = texel_at(s, m->metallic_roughness_texture, suv, false, NULL, &edge);
        slot_uv_c(m, SCENE_TEX_ANISOTROPY, uv0, uv1, suv);
        bg_v3 an = texel_at(s, m->anisotropy_texture, suv, false, NULL, &edge);
        bg_material bm = mg_material(base, m->metallic, m->roughness, mr, m->anisotropy_strength, m->anisotropy_rotation, an);
        bg_v3 tt = mg_tangent(ns, BG_V3(t[0], t[1], t[2]), ft), bb = bg_scale(mg_cross(ns, tt), sw);
        vec3 to = v3_sub(v3_load(a->l.position), p);
        double d2 = v3_dot(to, to);
        vec3 wi = v3_scale(to, 1.0f / sqrtf((float)d2));
        bg_v3 l = BG_V3(wi.x, wi.y, wi.z), vv = BG_V3(wo.x, wo.y, wo.z);
        bg_v3 ll = BG_V3(bg_dot(l, tt), bg_dot(l, bb), bg_dot(l, ns)), vl = BG_V3(bg_dot(vv, tt), bg_dot(vv, bb), bg_dot(vv, ns));
        bg_v3 f = bg_eval(bm, ll, vl);
        double E = a->l.intensity * fmax(0.0, ll.z) / d2;
        if (edge) return; // NaN: not compared
        out[0] = f.x * E, out[1] = f.y * E, out[2] = f.z * E;
        return;
    }
}

static void put_texture(scene *s, int i, const uint8_t *rgba)
{
    s->textures[i] = (scene_texture){.width = 4, .height = 4, .rgba8 = malloc(64), .nearest = true};
    memcpy(s->textures[i].rgba8, rgba, 64);
}

static void test_textured(void)
{
    uint8_t tex[4][64];
    uint32_t h = 12345;
    for (int k = 0; k < 4; k++)
        for (int i = 0; i < 64; i++) {
            h = h * 1664525u + 1013904223u;
            uint8_t r = (uint8_t)(h >> 24);
            // Normal map texels tilt by at most ~40 degrees (z >= 0.75), base colour and MR anywhere in (0.1, 1].
            if (k == 2) r = (uint8_t)(i % 4 == 2 ? 224 + r / 8 : 80 + r * 96 / 255);
            else r = (uint8_t)(26 + r * 229 / 255);
            tex[k][i] = (i % 4 == 3) ? 255 : r;
        }
    for (int c = 0; c < 2; c++) {
        scene_material m = scene_material_diffuse("gltf", 0.9f, 0.8f, 0.7f);
        m.metallic = 0.8f, m.roughness = 0.9f;
        m.normal_scale = c ? 0.6f : 1.0f;
        m.anisotropy_strength = 0.7f, m.anisotropy_rotation = 0.4f;
        m.uv[SCENE_TEX_METALLIC_ROUGHNESS].rotation = 0.3f, m.uv[SCENE_TEX_METALLIC_ROUGHNESS].offset[0] = 0.1f;
        m.uv[SCENE_TEX_METALLIC_ROUGHNESS].scale[1] = 1.5f;
        m.uv[SCENE_TEX_NORMAL].texcoord = 1;
        m.uv[SCENE_TEX_ANISOTROPY].texcoord = c;
        tex_arg a = {.l = scene_light_point("bulb", v3(0.3f, 1.1f, -0.2f), 4.0f, v3(1, 1, 1))};
        scene s = plane_scene(&m, &a.l); // the builder takes no textures: they are added by hand below
        scene_material *sm = &s.materials[0];
        sm->base_color_texture = 0, sm->metallic_roughness_texture = 1, sm->normal_texture = 2, sm->anisotropy_texture = 3;
        s.textures = calloc(4, sizeof *s.textures);
        for (int k = 0; k < 4; k++) put_texture(&s, k, tex[k]);
        s.texture_count = 4;
        s.texcoords1 = calloc(2 * (size_t)s.vertex_count, sizeof *s.texcoords1);
        s.tangents = calloc(4 * (size_t)s.vertex_count, sizeof *s.tangents);
        for (uint32_t v = 0; v < s.vertex_count; v++) {
            // TEXCOORD_1 = (1 - u, 2 v): mirrored; case 1 gives the tangents the other handedness.
            s.texcoords1[2 * v] = 1 - s.texcoords[2 * v], s.texcoords1[2 * v + 1] = 2 * s.texcoords[2 * v + 1];
            s.tangents[4 * v] = 1, s.tangents[4 * v + 3] = c ? -1.0f : 1.0f;
        }
        char why[128] = "";
        CHECK(scene_check(&s, why, sizeof why), "%s", why);
        a.s = &s;
        render_camera cam;
        camera_look_at(&cam, v3(0, 2.2f, 1.2f), v3(0, 0, 0), 0.6f, 48, 48, 0.01f, 100);
        double *exp = floor_expected(&cam, 1, 0.02f, fill_textured, &a);
        path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 5, .gltf = true};
        result r;
        if (path_bed_render(&ctx, &s, NULL, &cam, &set, 2, &r)) {
            uint32_t bad = 0, n = 0;
            double worst = 0, lo = INFINITY, hi = 0;
            for (size_t i = 0; i < 48 * 48; i++)
                for (int ch = 0; ch < 3; ch++) {
                    double e = exp[3 * i + ch];
                    if (!isfinite(e)) continue;
                    double d = fabs(r.mean.px[4 * i + ch] - e);
                    n++, lo = fmin(lo, e), hi = fmax(hi, e);
                    worst = fmax(worst, d / (fabs(e) + 1e-6));
                    // The same operations in GLSL and C (test_point_light's bound); the texel decode, the normal's
                    // normalisation and the frame's Gram-Schmidt add float rounding of order 1e-6 relative.
                    bad += d > 2e-4 * fabs(e) + 1e-6;
                }
            printf("  textured quad (normal scale %.1f, handedness %+d): %u values in [%.4f, %.4f], largest relative error %.2g\n",
                   m.normal_scale, c ? -1 : 1, n, lo, hi, worst);
            CHECK(n > 3000 && bad == 0, "GPU and C material evaluation differ: %u of %u values (worst %.3g)", bad, n, worst);
            // The textures matter: the values spread over more than a factor 3 (a flat factor-only quad would not).
            CHECK(hi > 3 * lo, "textured quad: values in [%.4f, %.4f] do not vary with the texels", lo, hi);
            result_free(&r);
        }
        free(exp);
        scene_free(&s);
    }
}

int main(void)
{
    gpu_test_init(&ctx, false);
    double t0 = time_now_s();
    test_point_light();
    printf("[point light: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_sky();
    printf("[sky: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_white_furnace();
    printf("[white furnace: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_sphere_furnace();
    printf("[sphere furnace: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_mirror();
    printf("[mirror: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_grazing();
    printf("[grazing lights: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_textured();
    printf("[textured quad: %.1f s]\n", time_now_s() - t0);
    gpu_test_finish(&ctx);
    return check_report();
}
