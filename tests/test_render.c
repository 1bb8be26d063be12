// The foundation renderer against closed forms, on the default device with validation on:
//  - a spot light over a Lambertian floor: every pixel equals (rho/pi) I cos(theta) / d^2 * glTF cone falloff;
//  - the same with a box in the way: the shadowed pixels are black, the others unchanged (no acne, no leaks);
//  - a point light (cube shadow map) and a directional light (orthographic shadow map), the same checks;
//  - emission, the background and the SH environment term under constant maps (a furnace: L = rho * c);
//  - a normal map (against scene_normal_map, its C twin), KHR_texture_transform, TEXCOORD_1 and the occlusion
//    texture (ambient light only) in the G-buffer;
//  - every built-in scene renders finite, non-negative radiance.
#include <math.h>
#include <stdlib.h>

#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/raster.h"
#include "scene/build.h"
#include "scene/tangent.h"

typedef struct frame_result {
    image img;
} frame_result;

static bn_result render(gpu_context *ctx, const scene *s, const image *env, const render_camera *cam, bool shadows, image *out)
{
    gpu_scene gs;
    gpu_environment ge;
    raster_renderer rr;
    bn_result r = gpu_scene_create(ctx, s, &gs);
    if (r) return r;
    if ((r = gpu_environment_create(ctx, env, 1.0f, &ge))) goto out_scene;
    raster_settings rs = {.width = cam->width, .height = cam->height, .shadow_size = 1024, .pcf_radius = 1, .no_shadows = !shadows};
    if ((r = raster_create(ctx, &gs, &rs, &rr))) goto out_env;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "test.render");
    gpu_timer_frame_begin(ctx, &rr.timer, cmd);
    raster_record(ctx, cmd, &rr, &gs, &ge, cam);
    if (!(r = gpu_cmd_submit_wait(ctx, cmd, NULL)) && !(r = image_alloc(out, cam->width, cam->height, "test")))
        r = gpu_image_readback(ctx, &rr.hdr, 0, out->px, (size_t)cam->width * cam->height * 16);
    raster_destroy(ctx, &rr);
out_env:
    gpu_environment_destroy(ctx, &ge);
out_scene:
    gpu_scene_destroy(ctx, &gs);
    return r;
}

// The floor point a pixel sees (the plane y = 0), or false when its ray misses the floor square |x|,|z| < half.
static bool floor_point(const render_camera *cam, int x, int y, float half, vec3 *p)
{
    vec3 o, d;
    camera_pixel_ray(cam, (float)x, (float)y, &o, &d);
    if (d.y >= -1e-6f) return false;
    float t = -o.y / d.y;
    *p = v3_madd(o, d, t);
    return fabsf(p->x) < half && fabsf(p->z) < half;
}

// Renders s (under env, may be NULL) from the floor test's camera and counts the floor pixels (within half - 0.05)
// whose red channel is off `want` by more than rel * want + abs; *compared and *worst get the pixels looked at and
// the largest difference.
static int floor_off(gpu_context *ctx, const scene *s, const image *env, float half, double want, double rel, double abs,
                     int *compared, double *worst)
{
    render_camera cam;
    camera_look_at(&cam, v3(0.3f, 3.2f, 1.6f), v3(0, 0, 0), 1.2f, 96, 72, 0.05f, 20);
    image img;
    CHECK(render(ctx, s, env, &cam, false, &img) == BN_OK);
    int bad = 0;
    for (int y = 0; y < (int)cam.height; y++)
        for (int x = 0; x < (int)cam.width; x++) {
            vec3 p;
            if (!floor_point(&cam, x, y, half - 0.05f, &p)) continue;
            double err = fabs(image_at(&img, (uint32_t)x, (uint32_t)y)[0] - want);
            (*compared)++;
            bad += err > rel * want + abs;
            *worst = fmax(*worst, err);
        }
    image_free(&img);
    return bad;
}

// Closed form of a punctual light's irradiance (lux) on the floor (normal +Y), KHR_lights_punctual units.
static double irradiance_closed(const scene_light *l, vec3 p)
{
    vec3 n = v3(0, 1, 0);
    if (l->type == SCENE_LIGHT_DIRECTIONAL) return l->intensity * fmax(0.0, -v3_dot(n, v3_load(l->direction)));
    vec3 d = v3_sub(v3_load(l->position), p);
    double d2 = v3_dot(d, d), dist = sqrt(d2);
    vec3 to = v3_scale(d, (float)(1 / dist));
    double e = l->intensity * fmax(0.0, v3_dot(n, to)) / d2;
    if (l->type == SCENE_LIGHT_SPOT) {
        double cd = -v3_dot(v3_load(l->direction), to), ci = cos(l->inner_cone), co = cos(l->outer_cone);
        double a = fmin(fmax((cd - co) / fmax(0.001, ci - co), 0.0), 1.0);
        e *= a * a;
    }
    return e;
}

// Does the segment p -> light pass through the axis-aligned box [lo, hi]? Distance of p from the shadow
// boundary is estimated by re-testing points nudged by `margin` in x and z.
static bool segment_hits_box(vec3 p, vec3 q, vec3 lo, vec3 hi)
{
    vec3 d = v3_sub(q, p);
    double t0 = 0, t1 = 1;
    for (int k = 0; k < 3; k++) {
        double o = v3_get(p, k), dk = v3_get(d, k), a = v3_get(lo, k), b = v3_get(hi, k);
        if (fabs(dk) < 1e-12) {
            if (o < a || o > b) return false;
            continue;
        }
        double ta = (a - o) / dk, tb = (b - o) / dk;
        if (ta > tb) { double t = ta; ta = tb; tb = t; }
        t0 = fmax(t0, ta), t1 = fmin(t1, tb);
        if (t0 > t1) return false;
    }
    return true;
}

static vec3 light_point_for(const scene_light *l, vec3 p)
{
    return l->type == SCENE_LIGHT_DIRECTIONAL ? v3_madd(p, v3_load(l->direction), -100.0f) : v3_load(l->position);
}

// Renders the floor (albedo rho) under one light, with or without a box occluder, and compares every floor pixel
// with the closed form. Pixels within `margin` metres (in x or z) of a shadow boundary are PCF penumbra: skipped.
static void check_light(gpu_context *ctx, const char *what, scene_light light, bool with_box)
{
    const float rho = 0.5f, half = 2.0f, margin = 0.06f;
    vec3 lo = v3(-0.25f, 0.4f, -0.25f), hi = v3(0.25f, 0.9f, 0.25f);
    scene_builder b;
    scene_builder_init(&b, what);
    scene_material m = scene_material_diffuse("floor", rho, rho, rho);
    int mat = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", mat, v3(-half, 0, half), v3(2 * half, 0, 0), v3(0, 0, -2 * half), 1, 1);
    if (with_box) scene_builder_add_box(&b, "box", mat, m4_translate(v3_scale(v3_add(lo, hi), 0.5f)), v3_sub(hi, lo));
    scene_builder_add_light(&b, &light);
    scene s;
    scene_builder_finish(&b, &s);
    render_camera cam;
    camera_look_at(&cam, v3(0.3f, 3.2f, 1.6f), v3(0, 0, 0), 1.2f, 160, 120, 0.05f, 20);
    image img;
    CHECK(render(ctx, &s, NULL, &cam, true, &img) == BN_OK, "%s", what);
    int compared = 0, bad = 0, shadowed = 0, lit = 0;
    double worst = 0;
    for (int y = 0; y < (int)cam.height; y++)
        for (int x = 0; x < (int)cam.width; x++) {
            vec3 p;
            if (!floor_point(&cam, x, y, half - 0.05f, &p)) continue;
            if (with_box && p.x > lo.x - margin && p.x < hi.x + margin && p.z > lo.z - margin && p.z < hi.z + margin) continue;
            // Pixels that see the box (not the floor), or see the floor too close to the box's silhouette.
            if (with_box && segment_hits_box(cam.position, p, v3_sub(lo, v3(margin, margin, margin)), v3_add(hi, v3(margin, margin, margin))))
                continue;
            double want = rho / M_PI * irradiance_closed(&light, p);
            if (with_box) {
                bool in = segment_hits_box(p, light_point_for(&light, p), lo, hi);
                bool edge = false;
                for (int k = 0; k < 4 && !edge; k++) {
                    vec3 q = v3_add(p, v3(k == 0 ? margin : k == 1 ? -margin : 0, 0, k == 2 ? margin : k == 3 ? -margin : 0));
                    edge = segment_hits_box(q, light_point_for(&light, q), lo, hi) != in;
                }
                if (edge) continue;
                if (in) want = 0, shadowed++;
                else lit += want > 0;
            }
            const float *px = image_at(&img, (uint32_t)x, (uint32_t)y);
            double err = fabs(px[0] - want);
            double tol = 2e-3 * want + 1e-6;
            // The spot's cone falloff is steep at its edges, where the float math of the shader and the double
            // closed form may differ by more: compare those pixels with a looser bound.
            if (light.type == SCENE_LIGHT_SPOT) tol += 5e-3 * rho / M_PI * light.intensity;
            compared++;
            if (err > tol) bad++;
            if (err > worst) worst = err;
            if (!(isfinite(px[0]) && px[0] >= 0 && px[0] == px[1] && px[1] == px[2])) bad++;
        }
    CHECK(compared > 3000, "%s: %d floor pixels compared", what, compared);
    CHECK(bad == 0, "%s: %d of %d pixels differ from the closed form (worst |d| = %.3g)", what, bad, compared, worst);
    if (with_box) CHECK(shadowed > 50 && lit > 500, "%s: %d shadowed and %d lit pixels", what, shadowed, lit);
    printf("%-34s %5d pixels, worst |rendered - closed form| = %.2e%s\n", what, compared, worst,
           with_box ? " (shadow pixels must be 0)" : "");
    image_free(&img);
    scene_free(&s);
}

// Emission, background and the SH environment light, all under constant environments (exact in SH order 3).
static void check_furnace(gpu_context *ctx)
{
    scene_builder b;
    scene_builder_init(&b, "furnace");
    scene_material m = scene_material_diffuse("grey", 0.6f, 0.3f, 0.9f);
    scene_material e = scene_material_diffuse("lamp", 0.0f, 0.0f, 0.0f);
    e.emissive[0] = 2.0f, e.emissive[1] = 3.0f, e.emissive[2] = 4.0f;
    int mg = scene_builder_add_material(&b, &m), me = scene_builder_add_material(&b, &e);
    scene_builder_add_uv_sphere(&b, "ball", mg, m4_translate(v3(-0.6f, 0, 0)), 0.5f, 32, 16);
    scene_builder_add_quad(&b, "lamp", me, v3(0.3f, -0.3f, 0), v3(0.6f, 0, 0), v3(0, 0.6f, 0), 1, 1);
    scene s;
    scene_builder_finish(&b, &s);
    image env;
    // 512 x 256: the order-3 projection of a constant map is exact up to the lat-long quadrature's O(1/H^2) leak into
    // band 2 (about 1e-5 here).
    CHECK(envmap_open("constant:0.25,0.5,1.5", 512, &env) == BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0, 0, 3), v3(0, 0, 0), 0.9f, 96, 64, 0.05f, 20);
    image img;
    CHECK(render(ctx, &s, &env, &cam, true, &img) == BN_OK);
    const float c[3] = {0.25f, 0.5f, 1.5f}, rho[3] = {0.6f, 0.3f, 0.9f}, em[3] = {2, 3, 4};
    int ball = 0, lamp = 0, sky = 0, bad = 0;
    for (int y = 0; y < (int)cam.height; y++)
        for (int x = 0; x < (int)cam.width; x++) {
            vec3 o, d;
            camera_pixel_ray(&cam, (float)x, (float)y, &o, &d);
            // What the pixel sees: the sphere, the lamp quad (z = 0), or the sky; skip pixels near silhouettes.
            vec3 oc = v3_sub(o, v3(-0.6f, 0, 0));
            float bq = v3_dot(oc, d), cq = v3_dot(oc, oc) - 0.25f, disc = bq * bq - cq;
            float t = -o.z / d.z;
            vec3 q = v3_madd(o, d, t);
            bool on_lamp = q.x > 0.3f && q.x < 0.9f && q.y > -0.3f && q.y < 0.3f;
            bool near_lamp = q.x > 0.25f && q.x < 0.95f && q.y > -0.35f && q.y < 0.35f;
            const float *px = image_at(&img, (uint32_t)x, (uint32_t)y);
            for (int k = 0; k < 3; k++) {
                double want;
                if (disc > 0.01f) want = rho[k] * c[k], ball += k == 0; // E = pi c, L = rho/pi E
                else if (disc > -0.01f) continue;
                else if (on_lamp && !(q.x < 0.32f || q.x > 0.88f || q.y < -0.28f || q.y > 0.28f)) want = em[k], lamp += k == 0;
                else if (!near_lamp) want = c[k], sky += k == 0;
                else continue;
                // The G-buffer stores albedo as half floats, and lavapipe converts to half by truncation (measured:
                // 0.6 is stored as 0.59961, -6.5e-4): allow one half ulp, 2^-10 relative, plus the SH leak.
                double tol = (disc > 0.01f ? 1.0 / 1024 : 1e-4) * want + 1e-5;
                if (fabs(px[k] - want) > tol) bad++;
            }
        }
    CHECK(ball > 300 && lamp > 100 && sky > 1000, "%d ball, %d lamp, %d sky pixels", ball, lamp, sky);
    CHECK(bad == 0, "%d channel values differ from rho*c (ball), the emission (lamp) or c (background)", bad);
    printf("furnace: %d ball pixels = rho * c, %d emissive pixels, %d background pixels, %d mismatches\n", ball, lamp, sky, bad);
    image_free(&img);
    image_free(&env);
    scene_free(&s);
}

// A floor (u along +x, v along +z: TEXCOORD_0 (s, 1 - t) of scene_builder_add_quad with edge_v = -z) lit by a
// directional light, with one texture added by hand: the material fields of issue 13 in the G-buffer.
static void textured_floor(scene *s, float rho, float half, scene_light light, uint32_t w, uint32_t h, const uint8_t *rgba)
{
    scene_builder b;
    scene_builder_init(&b, "textured floor");
    scene_material m = scene_material_diffuse("floor", rho, rho, rho);
    int mat = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", mat, v3(-half, 0, half), v3(2 * half, 0, 0), v3(0, 0, -2 * half), 1, 1);
    scene_builder_add_light(&b, &light);
    scene_builder_finish(&b, s);
    s->textures = calloc(1, sizeof *s->textures);
    s->textures[0] = (scene_texture){.width = w, .height = h, .rgba8 = malloc((size_t)w * h * 4), .nearest = true};
    memcpy(s->textures[0].rgba8, rgba, (size_t)w * h * 4);
    s->texture_count = 1;
}

// Normal map: a constant texel tilts the floor's normal; every floor pixel must equal the Lambert closed form with
// scene_normal_map's normal (the C twin of gbuffer.frag), for scale 1 and 0.5, with the file-style tangents
// (+x, w = +1: bitangent -z = -dP/dv) and with the frame gpu_scene builds for a scene without tangents
// (scene_tangent_any around +y, w = +1; for +y that is +x again, so the image must not change).
static void check_normal_map(gpu_context *ctx)
{
    const float rho = 0.5f, half = 2.0f;
    const uint8_t texel[4] = {200, 90, 230, 255};
    scene_light sun = scene_light_directional("sun", v3(0.35f, -1, 0.2f), 3.0f, v3(1, 1, 1));
    for (int c = 0; c < 3; c++) {
        scene s;
        textured_floor(&s, rho, half, sun, 1, 1, texel);
        s.materials[0].normal_texture = 0;
        s.materials[0].normal_scale = c == 1 ? 0.5f : 1.0f;
        if (c < 2) {
            s.tangents = calloc(4 * (size_t)s.vertex_count, sizeof *s.tangents);
            for (uint32_t v = 0; v < s.vertex_count; v++) s.tangents[4 * v] = 1, s.tangents[4 * v + 3] = 1;
        }
        char why[128] = "";
        if (c < 2) CHECK(scene_check(&s, why, sizeof why), "%s", why);
        float n[3] = {0, 1, 0}, t[4] = {1, 0, 0, 1}, rgb[3] = {texel[0] / 255.0f, texel[1] / 255.0f, texel[2] / 255.0f}, np[3];
        if (c == 2) scene_tangent_any(n, t), t[3] = 1;
        scene_normal_map(n, t, rgb, s.materials[0].normal_scale, np);
        double e = sun.intensity * fmax(0.0, -(np[0] * sun.direction[0] + np[1] * sun.direction[1] + np[2] * sun.direction[2]));
        double want = rho / M_PI * e, flat = rho / M_PI * sun.intensity * -sun.direction[1];
        // check_light's bound (2e-3 relative, float shading); the normal's decode and normalisation add float
        // rounding of order 1e-6.
        int compared = 0;
        double worst = 0;
        int bad = floor_off(ctx, &s, NULL, half, want, 2e-3, 1e-6, &compared, &worst);
        CHECK(compared > 1500 && bad == 0, "normal map %d: %d of %d pixels differ from the twin (worst %.3g, want %.4f, flat %.4f)", c,
              bad, compared, worst, want, flat);
        CHECK(fabs(want - flat) > 0.05 * flat, "normal map %d: the texel changes the shading (%.4f vs flat %.4f)", c, want, flat);
        printf("normal map %d (scale %g%s): %d pixels, worst |rendered - twin| = %.2e (flat would be %.4f, mapped %.4f)\n", c,
               s.materials[0].normal_scale, c == 2 ? ", gpu_scene's frame" : "", compared, worst, flat, want);
        scene_free(&s);
    }
}

// KHR_texture_transform and TEXCOORD_1 in the G-buffer: a 2x1 base colour texture (white | black, nearest,
// repeat). Offset (0.5, 0) swaps the halves; TEXCOORD_1 = (1 - u, v) with no transform mirrors them. Floor
// pixels away from the texel boundaries (u = 0, 0.5, 1, with 0.05 margin) must be white-lit or black as the
// closed form scene_uv_apply says. Third case, the alpha cutoff: white | white with alpha 64/255, MASK at 0.5,
// offset 0.5: the transparent half is discarded and shows the (black, no environment) background.
static void check_texture_transform(gpu_context *ctx)
{
    const float rho = 0.5f, half = 2.0f;
    const uint8_t texels[8] = {255, 255, 255, 255, 0, 0, 0, 255}, masked[8] = {255, 255, 255, 255, 255, 255, 255, 64};
    scene_light sun = scene_light_directional("sun", v3(0, -1, 0), 2.0f, v3(1, 1, 1));
    const char *names[3] = {"offset 0.5", "TEXCOORD_1 mirrored", "alpha cutoff, offset 0.5"};
    for (int c = 0; c < 3; c++) {
        scene s;
        textured_floor(&s, rho, half, sun, 2, 1, c == 2 ? masked : texels);
        s.materials[0].base_color_texture = 0;
        scene_uv_transform *u = &s.materials[0].uv[SCENE_TEX_BASE_COLOR];
        if (c != 1) u->offset[0] = 0.5f;
        if (c == 2) s.materials[0].alpha_mode = SCENE_ALPHA_MASK, s.materials[0].alpha_cutoff = 0.5f;
        if (c == 1) {
            u->texcoord = 1;
            s.texcoords1 = malloc(2 * (size_t)s.vertex_count * sizeof *s.texcoords1);
            for (uint32_t v = 0; v < s.vertex_count; v++)
                s.texcoords1[2 * v] = 1 - s.texcoords[2 * v], s.texcoords1[2 * v + 1] = s.texcoords[2 * v + 1];
        }
        char why[128] = "";
        CHECK(scene_check(&s, why, sizeof why), "%s", why);
        render_camera cam;
        camera_look_at(&cam, v3(0, 3.5f, 0.01f), v3(0, 0, 0), 1.2f, 96, 72, 0.05f, 20);
        image img;
        CHECK(render(ctx, &s, NULL, &cam, false, &img) == BN_OK);
        int white = 0, black = 0, bad = 0;
        double lit = rho / M_PI * sun.intensity;
        for (int y = 0; y < (int)cam.height; y++)
            for (int x = 0; x < (int)cam.width; x++) {
                vec3 p;
                if (!floor_point(&cam, x, y, half - 0.05f, &p)) continue;
                float uv0[2] = {(p.x + half) / (2 * half), (p.z + half) / (2 * half)}, uv1[2] = {1 - uv0[0], uv0[1]}, t[2];
                scene_uv_apply(u, uv0, uv1, t);
                double f = t[0] - floor(t[0]); // REPEAT
                if (fabs(f - 0.5) < 0.05 || f < 0.05 || f > 0.95) continue;
                double want = f < 0.5 ? lit : 0;
                const float *px = image_at(&img, (uint32_t)x, (uint32_t)y);
                bad += fabs(px[0] - want) > 2e-3 * lit;
                white += want > 0, black += want == 0;
            }
        CHECK(white > 500 && black > 500 && bad == 0, "%s: %d white, %d black pixels, %d wrong", names[c], white, black, bad);
        printf("texture transform (%s): %d white and %d black texels as the closed form says, %d wrong\n", names[c], white, black, bad);
        image_free(&img);
        scene_free(&s);
    }
}

// Occlusion: a floor under a constant environment (SH ambient E = pi c, exact in order 3) and a sun, with a
// one-texel occlusion map R = 100/255 at strength 1 and 0.5: L = rho/pi (E_sun + pi c ao), ao = 1 + s (R - 1); the
// sun's light is not occluded (glTF: occlusion dims indirect light only).
static void check_occlusion(gpu_context *ctx)
{
    const float rho = 0.5f, half = 2.0f, c = 0.75f;
    const uint8_t texel[4] = {100, 0, 0, 255};
    scene_light sun = scene_light_directional("sun", v3(0.2f, -1, 0.1f), 2.0f, v3(1, 1, 1));
    image env;
    CHECK(envmap_open("constant:0.75,0.75,0.75", 512, &env) == BN_OK);
    for (int k = 0; k < 2; k++) {
        scene s;
        textured_floor(&s, rho, half, sun, 1, 1, texel);
        s.materials[0].occlusion_texture = 0;
        s.materials[0].occlusion_strength = k ? 0.5f : 1.0f;
        double ao = 1 + s.materials[0].occlusion_strength * (texel[0] / 255.0 - 1);
        vec3 d = v3_norm(v3_load(sun.direction));
        double want = rho / M_PI * (sun.intensity * -d.y + M_PI * c * ao);
        // Half-float G-buffer: albedo to 2^-10 relative (check_furnace), and ao stored as 1 + ao in [1, 2], whose
        // half ulp is 2^-10 absolute (lavapipe truncates): 1e-3 of the ambient term.
        int compared = 0;
        double worst = 0;
        int bad = floor_off(ctx, &s, &env, half, want, 1.0 / 1024, 1e-3 * rho * c + 1e-5, &compared, &worst);
        CHECK(compared > 1500 && bad == 0, "occlusion %d: %d of %d pixels off (worst %.3g, want %.4f)", k, bad, compared, worst, want);
        printf("occlusion (strength %g, ao %.4f): %d pixels, worst |rendered - closed form| = %.2e of %.4f\n",
               s.materials[0].occlusion_strength, ao, compared, worst, want);
        scene_free(&s);
    }
    image_free(&env);
}

static void check_builtins(gpu_context *ctx)
{
    for (const char *const *n = scene_builtin_names(); *n; n++) {
        scene s;
        CHECK(scene_builtin(*n, &s) == BN_OK, "%s", *n);
        image env = {0};
        if (s.environment[0]) CHECK(envmap_open(s.environment, 128, &env) == BN_OK, "%s: %s", *n, s.environment);
        render_camera cam;
        CHECK(camera_from_scene(&s, -1, 80, 45, &cam) == BN_OK);
        image img;
        CHECK(render(ctx, &s, env.px ? &env : NULL, &cam, true, &img) == BN_OK, "%s", *n);
        int bad = 0, positive = 0;
        for (size_t i = 0; i < (size_t)img.width * img.height * 4; i++) {
            bad += !isfinite(img.px[i]) || img.px[i] < 0;
            positive += img.px[i] > 0;
        }
        CHECK(bad == 0, "%s: %d non-finite or negative values", *n, bad);
        CHECK(positive > (int)(img.width * img.height), "%s: the image is (nearly) black", *n);
        image_free(&img);
        image_free(&env);
        scene_free(&s);
    }
}

int main(void)
{
    gpu_context ctx;
    gpu_test_init(&ctx, false);
    const float deg = (float)M_PI / 180;
    scene_light spot = scene_light_spot("spot", v3(0.2f, 1.5f, -0.1f), v3(0, -1, 0), 6.0f, 25 * deg, 45 * deg, v3(1, 1, 1));
    scene_light spot_tilted = scene_light_spot("spot", v3(-0.8f, 1.2f, 0.3f), v3(0.5f, -1, -0.2f), 9.0f, 10 * deg, 50 * deg, v3(1, 1, 1));
    scene_light point = scene_light_point("point", v3(0.1f, 1.6f, 0.2f), 4.0f, v3(1, 1, 1));
    scene_light sun = scene_light_directional("sun", v3(0.35f, -1, 0.2f), 3.0f, v3(1, 1, 1));
    check_light(&ctx, "spot light falloff", spot, false);
    check_light(&ctx, "tilted spot light falloff", spot_tilted, false);
    check_light(&ctx, "spot light shadow", spot, true);
    check_light(&ctx, "point light (cube shadow map)", point, true);
    check_light(&ctx, "directional light (ortho shadow map)", sun, true);
    check_furnace(&ctx);
    check_normal_map(&ctx);
    check_texture_transform(&ctx);
    check_occlusion(&ctx);
    check_builtins(&ctx);
    gpu_test_finish(&ctx);
    return check_report();
}
