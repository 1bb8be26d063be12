// PRT relighting on lavapipe with validation (src/passes/prt_render.h): the per-vertex dot product against the
// Ramamoorthi-Hanrahan irradiance closed form, per-pixel = per-vertex shading for diffuse transport, rotated
// coefficients = the projection of the rotated map, the glossy matrix-vector product and view-direction evaluation
// against the CPU, a glossy furnace, the light-only frame (what --method rsm adds) and the compose pass that adds
// it on the GPU, and finite images.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/compose.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"
#include "passes/raster.h"
#include "scene/brdf.h"
#include "test_prt_common.h"

static gpu_context ctx;
static bool g_light_only; // render(): PRT's light-only frame

typedef struct frame_out {
    image img;
    float *d;           // per-vertex D
    prt_renderer r;
} frame_out;

// Renders d with the lighting `light` from a camera looking at the origin from +Z; keeps the renderer for readbacks.
static void render(const scene *sc, const prt_data *d, const image *env_img, const sh_coeffs *light, prt_shading shading, int order,
                   frame_out *out)
{
    gpu_scene gs;
    gpu_environment env;
    CHECK(gpu_scene_create(&ctx, sc, &gs) == BN_OK);
    CHECK(gpu_environment_create(&ctx, env_img, 1.0f, &env) == BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0, 0.3f, 3.2f), v3(0, 0, 0), 0.6f, 96, 96, 0.05f, 20);
    CHECK(prt_renderer_create(&ctx, d, &(prt_render_settings){.width = 96, .height = 96, .shading = shading, .order = order, .timer_slots = 1,
                                                        .light_only = g_light_only}, &out->r) == BN_OK);
    prt_renderer_set_lighting(&out->r, light);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.prt");
    gpu_timer_frame_begin(&ctx, &out->r.timer, cmd);
    prt_record(&ctx, cmd, &out->r, &gs, &env, &cam);
    CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    CHECK(image_alloc(&out->img, 96, 96, "test") == BN_OK);
    CHECK(gpu_image_readback(&ctx, &out->r.hdr, 0, out->img.px, 96 * 96 * 16) == BN_OK);
    out->d = malloc(d->mesh.vertex_count * 12);
    CHECK(prt_renderer_read_diffuse(&ctx, &out->r, out->d) == BN_OK);
    uint32_t bad = 0;
    for (size_t i = 0; i < 96 * 96 * 4; i++) bad += !isfinite(out->img.px[i]);
    CHECK(bad == 0, "%u non-finite values", bad);
    gpu_environment_destroy(&ctx, &env);
    gpu_scene_destroy(&ctx, &gs);
}
static void frame_free(frame_out *f)
{
    image_free(&f->img);
    free(f->d);
    prt_renderer_destroy(&ctx, &f->r);
}

static void ball(scene *out, float metallic, float roughness)
{
    scene_builder bd;
    scene_builder_init(&bd, "ball");
    scene_material mt = scene_material_diffuse("m", 0.8f, 0.7f, 0.6f);
    mt.metallic = metallic, mt.roughness = roughness;
    scene_builder_add_uv_sphere(&bd, "ball", scene_builder_add_material(&bd, &mt), m4_identity(), 1, 32, 16);
    scene_builder_finish(&bd, out);
}

static bn_result bake(const scene *sc, prt_transport t, int order, uint32_t rays, prt_data *out)
{
    prt_settings s;
    prt_settings_default(&s, t);
    s.order = order, s.rays = rays, s.max_edge_m = 0;
    return prt_bake_scene(&ctx, sc, &s, &(prt_bake_desc){.quiet = true}, out, NULL);
}

// Unshadowed order 3: D at each vertex against E(n)/pi = (1/pi) sum A_l L_lm Y_lm(n), with L_lm the CPU double
// projection of the same map (the GPU projection agrees with it to rounding, docs/sh.md). The bake's stratified error
// per coefficient is below 1.5 L / S = 4.4e-3 (test_prt_bake) and mostly cancels in the sum: bound 1 % of the mean.
static void test_closed_form(const image *env, sh_coeffs *map_coeffs)
{
    scene sc;
    ball(&sc, 0, 1);
    prt_data d;
    CHECK(bake(&sc, PRT_UNSHADOWED, 3, 1024, &d) == BN_OK);
    CHECK(sh_project_latlong_d(3, env, "sky", map_coeffs) == BN_OK);
    sh_coeffs gpu_light;
    gpu_environment genv;
    CHECK(gpu_environment_create(&ctx, env, 1.0f, &genv) == BN_OK);
    CHECK(prt_lighting_project(&ctx, &genv, 3, &gpu_light) == BN_OK);
    gpu_environment_destroy(&ctx, &genv);
    double worst_proj = 0, largest = 0;
    for (int k = 0; k < 9; k++)
        for (int c = 0; c < 3; c++) {
            worst_proj = fmax(worst_proj, fabs(gpu_light.c[k][c] - map_coeffs->c[k][c]));
            largest = fmax(largest, fabs(map_coeffs->c[k][c]));
        }
    CHECK(worst_proj <= 1e-6 * largest, "GPU projection off by %g", worst_proj);
    frame_out f;
    render(&sc, &d, env, &gpu_light, PRT_SHADING_VERTEX, 3, &f);
    sh_coeffs irr;
    sh_irradiance(map_coeffs, &irr);
    double worst = 0, mean = 0;
    for (uint32_t v = 0; v < d.mesh.vertex_count; v++) {
        double n[3] = {d.mesh.normals[3 * v], d.mesh.normals[3 * v + 1], d.mesh.normals[3 * v + 2]}, e[3];
        sh_eval_sum_d(&irr, n, e);
        for (int c = 0; c < 3; c++) {
            worst = fmax(worst, fabs(f.d[3 * v + c] - e[c] / M_PI));
            mean += e[c] / M_PI / (3.0 * d.mesh.vertex_count);
        }
    }
    printf("unshadowed order 3 vs Ramamoorthi-Hanrahan: worst vertex %.3g of mean %.3g (%.3f%%)\n", worst, mean, 100 * worst / mean);
    CHECK(worst < 0.01 * mean, "closed form: %g", worst);

    // Per-pixel shading interpolates the transport before the dot product; for diffuse transport that is the same
    // linear map as interpolating D: equal to float rounding.
    frame_out g;
    render(&sc, &d, env, &gpu_light, PRT_SHADING_PIXEL, 3, &g);
    double worst_px = 0, peak = 0;
    for (size_t i = 0; i < 96 * 96 * 4; i++) {
        worst_px = fmax(worst_px, fabs(f.img.px[i] - g.img.px[i]));
        peak = fmax(peak, fabs(f.img.px[i]));
    }
    printf("per-pixel vs per-vertex shading (diffuse): max difference %.3g of %.3g\n", worst_px, peak);
    CHECK(worst_px <= 1e-4 * peak, "vertex vs pixel: %g", worst_px);
    // Pixels against the closed form at the pixel's own normal: the interpolation error of a 32 x 16 sphere.
    frame_free(&f), frame_free(&g);
    prt_data_free(&d);
    scene_free(&sc);
}

// Rotation without re-projection: yaw +90 deg moves the lat-long image left by W/4 (sh.h), so projecting the shifted
// map (an exact texel permutation) equals rotating the coefficients to rounding.
static void test_rotation(const image *env, const sh_coeffs *c)
{
    image shifted;
    CHECK(image_alloc(&shifted, env->width, env->height, "shifted") == BN_OK);
    for (uint32_t y = 0; y < env->height; y++)
        for (uint32_t x = 0; x < env->width; x++)
            memcpy(image_at(&shifted, x, y), image_at(env, (x + env->width / 4) % env->width, y), 16);
    sh_coeffs direct, rotated;
    CHECK(sh_project_latlong_d(3, &shifted, "shifted", &direct) == BN_OK);
    double R[3][3];
    sh_rotation_matrix_euler_deg(90, 0, 0, R);
    prt_lighting_prepare(c, R, NULL, &rotated);
    double worst = 0;
    for (int k = 0; k < 9; k++)
        for (int ch = 0; ch < 3; ch++) worst = fmax(worst, fabs(direct.c[k][ch] - rotated.c[k][ch]));
    CHECK(worst < 1e-12, "rotation vs re-projection: %g", worst);
    // Windowing is applied after rotation (it commutes with it: one factor per band).
    sh_window w = {SH_WINDOW_HANN, 0};
    sh_coeffs win;
    prt_lighting_prepare(c, R, &w, &win);
    double sigma[SH_MAX_ORDER];
    sh_window_weights(&w, 3, sigma);
    CHECK_NEAR(win.c[4][1], rotated.c[4][1] * sigma[2], 1e-12);
    image_free(&shifted);
}

// Glossy: S at each vertex (the view direction from the camera) against the CPU's sum_j (sum_i M_ji l_i) Y_j(o)
// from the same transport, and a furnace: under a white environment a metal sphere (rho_d = 0, rho_s = 1, exponent
// 13.4) seen head-on returns the lobe's directional albedo at normal incidence, 1 (truncated to order 5).
static void test_glossy(void)
{
    scene sc;
    ball(&sc, 1, 0.6f);
    sc.materials[0].base_color[0] = sc.materials[0].base_color[1] = sc.materials[0].base_color[2] = 1;
    scene_update_derived(&sc);
    prt_data d;
    CHECK(bake(&sc, PRT_GLOSSY, 5, 1024, &d) == BN_OK);
    image white;
    CHECK(envmap_open("white", 64, &white) == BN_OK);
    sh_coeffs light;
    CHECK(sh_project_latlong_d(5, &white, "white", &light) == BN_OK);
    frame_out f;
    render(&sc, &d, &white, &light, PRT_SHADING_VERTEX, 5, &f);
    // S of every vertex from the shaded buffer (index 1 of the stride).
    size_t stride = PRT_SHADED_STRIDE(1, 5u);
    float *all = malloc(d.mesh.vertex_count * stride * 16);
    CHECK(gpu_buffer_readback(&ctx, &f.r.shaded, 0, all, d.mesh.vertex_count * stride * 16) == BN_OK);
    vec3 eye = v3(0, 0.3f, 3.2f);
    double worst = 0;
    for (uint32_t v = 0; v < d.mesh.vertex_count; v++) {
        vec3 p = v3_load(d.mesh.positions + 3 * v), o = v3_norm(v3_sub(eye, p));
        double od[3] = {o.x, o.y, o.z}, y[25], s = 0;
        sh_eval_d(5, od, y);
        for (int j = 0; j < 25; j++) {
            double c = 0;
            for (int i = 0; i < 25; i++) c += d.glossy[((size_t)v * 25 + j) * 25 + i] * light.c[i][0];
            s += c * y[j];
        }
        worst = fmax(worst, fabs(all[(v * stride + 1) * 4] - s));
    }
    printf("glossy S at the vertices vs the CPU product: max difference %.3g\n", worst);
    CHECK(worst < 1e-4, "glossy shading %g", worst);
    // Furnace: the centre pixel (the sphere's point facing the camera, o = n). Under L = 1 the order-5 model returns
    // E = sum_{l<5} phi_l (2l+1)/(4pi) int_H cos(t) P_l(r(wi).n) dwi, and r(wi).n = wi.n = t, so with the
    // Funk-Hecke factors of the lobe (scene/brdf.h) phi_l = (e+2) I_l(e):
    //   E = sum_{l<5} (e+2) I_l(e) (2l+1)/2 I_l(1),  I_l(s) = int_0^1 t^s P_l(t) dt (recursion below),
    // 0.990 at e = 13.4 (the full series sums to the lobe's albedo, 1). The other common Phong normalisation,
    // (e+1)/(2pi), would give E (e+1)/(e+2), 6.5 % less: the tolerance (1.5 %: the bake's noise at 1024 rays,
    // 0.3 %, and the interpolation between vertices) is under a quarter of that, so the check tells them apart.
    double e = brdf_exponent_from_roughness(sc.materials[0].roughness), expect = 0, Ie[5], I1[5];
    for (int l = 0; l < 5; l++) {
        Ie[l] = l == 0 ? 1 / (e + 1) : l == 1 ? 1 / (e + 2) : Ie[l - 2] * (e - l + 2) / (e + l + 1);
        I1[l] = l == 0 ? 0.5 : l == 1 ? 1.0 / 3 : I1[l - 2] * (1.0 - l + 2) / (1.0 + l + 1);
        expect += (e + 2) * Ie[l] * (2 * l + 1) / 2 * I1[l];
    }
    const float *px = image_at(&f.img, 48, 48);
    printf("glossy furnace: centre pixel %.4f, order-5 closed form %.4f (the (e+1) normalisation: %.4f)\n", px[0], expect,
           expect * (e + 1) / (e + 2));
    CHECK(fabs(px[0] - expect) < 0.015, "furnace %g, expected %g", px[0], expect);
    CHECK(expect * (1 - (e + 1) / (e + 2)) > 4 * 0.015, "the furnace tolerance must separate the normalisations");
    free(all);
    frame_free(&f);
    image_free(&white);
    prt_data_free(&d);
    scene_free(&sc);
}

// Albedo and base colour texture: the shared Suzanne (a textured model) under the white map with unshadowed order 1,
// where D = 1 exactly (T_00 = Y_00 for every direction), so every pixel must equal the raster G-buffer's albedo
// (same mesh, texture, sampler and interpolation; the G-buffer stores RGBA16F: half-float rounding, 2^-11 relative).
static void test_texture(void)
{
    const char *path = test_shared_or_skip("gltf/Suzanne/glTF/Suzanne.gltf");
    scene sc;
    CHECK(scene_load(path, &(scene_load_opts){0}, &sc) == BN_OK);
    CHECK(sc.texture_count > 0 && sc.materials[0].base_color_texture >= 0);
    prt_data d;
    CHECK(bake(&sc, PRT_UNSHADOWED, 1, 16, &d) == BN_OK);
    image white;
    CHECK(envmap_open("white", 32, &white) == BN_OK);
    sh_coeffs light;
    CHECK(sh_project_latlong_d(1, &white, "white", &light) == BN_OK);
    frame_out f;
    render(&sc, &d, &white, &light, PRT_SHADING_PIXEL, 1, &f);
    gpu_scene gs;
    gpu_environment env;
    raster_renderer rr;
    CHECK(gpu_scene_create(&ctx, &sc, &gs) == BN_OK);
    CHECK(gpu_environment_create(&ctx, &white, 1.0f, &env) == BN_OK);
    CHECK(raster_create(&ctx, &gs, &(raster_settings){.width = 96, .height = 96, .shadow_size = 64, .pcf_radius = 1, .timer_slots = 1}, &rr) ==
          BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0, 0.3f, 3.2f), v3(0, 0, 0), 0.6f, 96, 96, 0.05f, 20);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.raster");
    gpu_timer_frame_begin(&ctx, &rr.timer, cmd);
    raster_record(&ctx, cmd, &rr, &gs, &env, &cam);
    CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    uint16_t *alb = malloc(96 * 96 * 8), *pos = malloc(96 * 96 * 16);
    CHECK(gpu_image_readback(&ctx, &rr.gb.albedo, 0, alb, 96 * 96 * 8) == BN_OK);
    CHECK(gpu_image_readback(&ctx, &rr.gb.position, 0, pos, 96 * 96 * 16) == BN_OK);
    double worst = 0;
    int covered = 0, textured = 0;
    for (int i = 0; i < 96 * 96; i++) {
        float w;
        memcpy(&w, (const uint8_t *)pos + 16 * i + 12, 4);
        if (w == 0) continue;
        covered++;
        float a0 = image_half_to_float(alb[4 * i]);
        textured += fabsf(a0 - image_half_to_float(alb[4 * (i + 1 < 96 * 96 ? i + 1 : i)])) > 1e-3f;
        for (int c = 0; c < 3; c++) {
            float a = image_half_to_float(alb[4 * i + c]);
            worst = fmax(worst, fabs(f.img.px[4 * i + c] - a) / fmax(a, 1e-2));
        }
    }
    printf("textured Suzanne, PRT albedo vs G-buffer albedo: %d pixels, worst relative difference %.3g\n", covered, worst);
    CHECK(covered > 1000 && textured > 100, "%d covered, %d textured", covered, textured);
    CHECK(worst < 2e-3, "albedo %g", worst);
    free(alb), free(pos);
    raster_destroy(&ctx, &rr);
    gpu_environment_destroy(&ctx, &env);
    gpu_scene_destroy(&ctx, &gs);
    frame_free(&f);
    image_free(&white);
    prt_data_free(&d);
    scene_free(&sc);
}

// Light only: on the geometry the full frame minus the light-only frame is the emission (exactly: the same float
// operations but the last addition), the background is 0 in the light-only frame and the map in the full one; the
// compose pass then adds two frames exactly (one float addition per channel).
static void test_light_only(const image *env, const sh_coeffs *c)
{
    scene sc;
    scene_builder bd;
    scene_builder_init(&bd, "glowing ball");
    scene_material mt = scene_material_diffuse("m", 0.8f, 0.7f, 0.6f);
    mt.emissive[0] = 0.25f, mt.emissive[1] = 0.125f, mt.emissive[2] = 0.5f;
    scene_builder_add_uv_sphere(&bd, "ball", scene_builder_add_material(&bd, &mt), m4_identity(), 1, 32, 16);
    scene_builder_finish(&bd, &sc);
    prt_data d;
    CHECK(bake(&sc, PRT_UNSHADOWED, 3, 64, &d) == BN_OK);
    frame_out full, lo;
    g_light_only = false;
    render(&sc, &d, env, c, PRT_SHADING_VERTEX, 3, &full);
    g_light_only = true;
    render(&sc, &d, env, c, PRT_SHADING_VERTEX, 3, &lo);
    g_light_only = false;
    int geometry = 0, background = 0, bad_geometry = 0, bad_background = 0;
    for (size_t p = 0; p < 96 * 96; p++) {
        const float *a = full.img.px + 4 * p, *b = lo.img.px + 4 * p;
        if (b[3] != 0) {
            geometry++;
            for (int ch = 0; ch < 3; ch++) bad_geometry += fabsf(a[ch] - b[ch] - mt.emissive[ch]) > 1e-6f * (1 + a[ch]);
        } else {
            background++;
            bad_background += b[0] != 0 || b[1] != 0 || b[2] != 0 || !(a[0] + a[1] + a[2] > 0);
        }
    }
    CHECK(geometry > 1000 && background > 1000, "%d geometry and %d background pixels", geometry, background);
    CHECK(bad_geometry == 0, "%d geometry channels where full - light only != emission", bad_geometry);
    CHECK(bad_background == 0, "%d background pixels not 0 (light only) / the map (full)", bad_background);

    compose_add cp;
    CHECK(compose_add_create(&ctx, 96, 96, &cp) == BN_OK);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.compose");
    compose_add_record(&ctx, cmd, &cp, &full.r.hdr, &lo.r.hdr);
    CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    image sum;
    CHECK(image_alloc(&sum, 96, 96, "sum") == BN_OK);
    CHECK(gpu_image_readback(&ctx, &cp.out, 0, sum.px, 96 * 96 * 16) == BN_OK);
    int bad_sum = 0;
    for (size_t p = 0; p < 96 * 96; p++) {
        for (int ch = 0; ch < 3; ch++) bad_sum += sum.px[4 * p + ch] != full.img.px[4 * p + ch] + lo.img.px[4 * p + ch];
        bad_sum += sum.px[4 * p + 3] != full.img.px[4 * p + 3];
    }
    CHECK(bad_sum == 0, "%d values where compose != a + b", bad_sum);
    printf("light only: %d geometry pixels (full - light only = emission), %d background pixels; compose exact\n", geometry,
           background);
    image_free(&sum);
    compose_add_destroy(&ctx, &cp);
    frame_free(&full), frame_free(&lo);
    prt_data_free(&d);
    scene_free(&sc);
}

// With the argument "shared" (the ctest entry test_prt_render_shared): the textured shared Suzanne only.
int main(int argc, char **argv)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    if (test_shared_part(argc, argv)) {
        test_shared_or_skip("gltf/Suzanne/glTF/Suzanne.gltf");
        gpu_test_init(&ctx, false);
        test_texture();
        gpu_test_finish(&ctx);
        return check_report();
    }
    gpu_test_init(&ctx, false);
    image sky;
    CHECK(envmap_open("sky:sun=0", 128, &sky) == BN_OK);
    sh_coeffs c;
    test_closed_form(&sky, &c);
    test_rotation(&sky, &c);
    test_glossy();
    test_light_only(&sky, &c);
    image_free(&sky);
    gpu_test_finish(&ctx);
    return check_report();
}
