// The path tracer's test bed, shared by test_path.c, test_path_robust.c, test_path_gltf.c and test_path_gltf_shared.c:
// one render to its mean image and per-pixel variance, checked finite, the sums a comparison of pixel means is made
// of, and the small scenes, cameras and checks those tests share.
// Header-only (static inline) because it CHECKs, and check.h's counters belong to the test's own translation unit.
#pragma once
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core/util.h"
#include "passes/camera.h"
#include "passes/path.h"
#include "scene/build.h"

typedef struct result {
    image mean;
    float *var; // 3 per pixel
    uint32_t w, h;
    double wall_ms;
} result;

static inline void result_free(result *r)
{
    image_free(&r->mean);
    free(r->var);
    memset(r, 0, sizeof *r);
}

// spp samples per pixel of s under env through cam; fails (CHECK) on an error, a non-finite mean or a non-finite or
// negative variance. PATH_TEST_TIMES=1 prints the time of every render.
static inline bool path_bed_render(gpu_context *ctx, const scene *s, const image *env, const render_camera *cam,
                                   const path_settings *set, uint32_t spp, result *out)
{
    memset(out, 0, sizeof *out);
    path_tracer pt;
    double t0 = time_now_s();
    if (path_tracer_create(ctx, s, env, cam, set, &pt) != BN_OK) {
        CHECK(false, "path_tracer_create failed");
        return false;
    }
    double t1 = time_now_s();
    bool ok = path_tracer_add_samples(ctx, &pt, spp) == BN_OK && path_tracer_read(ctx, &pt, &out->mean, &out->var) == BN_OK;
    if (getenv("PATH_TEST_TIMES"))
        printf("    create %.3f s, %u spp %.3f s (%u submits, %u dispatches, wall %.1f ms)\n", t1 - t0, spp, time_now_s() - t1,
               pt.submits, pt.dispatches, pt.wall_ms);
    out->w = pt.width, out->h = pt.height;
    out->wall_ms = pt.wall_ms;
    path_tracer_destroy(ctx, &pt);
    CHECK(ok, "path tracing failed");
    if (!ok) return false;
    uint32_t bad = 0;
    for (size_t i = 0; i < (size_t)out->w * out->h; i++) {
        for (int c = 0; c < 4; c++) bad += !isfinite(out->mean.px[4 * i + c]);
        for (int c = 0; c < 3; c++) bad += !isfinite(out->var[3 * i + c]) || out->var[3 * i + c] < 0;
    }
    CHECK(bad == 0, "%u non-finite or negative values in the image or its variance", bad);
    return bad == 0;
}

// Channel c over the pixels where expected (3 per pixel) is finite: the sums of r's mean, of expected and of r's
// reported variance; returns the number of those pixels.
static inline uint64_t path_bed_sums(const result *r, const double *expected, int c, double *sum, double *ref, double *var)
{
    *sum = *ref = *var = 0;
    uint64_t n = 0;
    for (size_t i = 0; i < (size_t)r->w * r->h; i++) {
        if (!isfinite(expected[3 * i + c])) continue;
        *sum += r->mean.px[4 * i + c], *ref += expected[3 * i + c], *var += r->var[3 * i + c];
        n++;
    }
    return n;
}

// Expected values per pixel from the point of the floor y = 0 its centre sees, and the direction back to the camera:
// fn's, where that point lies within |x|, |z| < half - margin, NaN elsewhere (3 per pixel; the caller frees).
typedef void (*floor_fn)(vec3 p, vec3 wo, double out[3], const void *arg);
static inline double *floor_expected(const render_camera *cam, float half, float margin, floor_fn fn, const void *arg)
{
    double *e = bn_xmalloc(sizeof(double) * 3 * cam->width * cam->height);
    for (uint32_t y = 0; y < cam->height; y++)
        for (uint32_t x = 0; x < cam->width; x++) {
            double *o = e + 3 * ((size_t)y * cam->width + x);
            o[0] = o[1] = o[2] = NAN;
            vec3 org, d;
            camera_pixel_ray(cam, (float)x, (float)y, &org, &d);
            if (d.y >= 0) continue;
            vec3 p = v3_madd(org, d, -org.y / d.y);
            if (fabsf(p.x) < half - margin && fabsf(p.z) < half - margin) fn(p, v3_norm(v3_scale(d, -1)), o, arg);
        }
    return e;
}

// ---- small scenes, cameras and checks shared by the path tests ------------------------------------------------

static inline path_settings path_bed_settings(int bounces, path_strategy st)
{
    path_settings s = {.bounces = bounces, .strategy = st, .env_scale = 1.0f, .seed = 7};
    return s;
}

// Mean over the pixels where expected[] (3 per pixel) is finite, against the mean of expected, per channel:
// |d| <= z sigma + rel |expected| (sigma from the reported variances). Prints the figures; returns the largest
// |d| / sigma.
static inline double path_bed_check_mean(const char *what, const result *r, const double *expected, double z, double rel)
{
    double zmax = 0;
    for (int c = 0; c < 3; c++) {
        double sum, ref, var;
        uint64_t n = path_bed_sums(r, expected, c, &sum, &ref, &var);
        if (!n) {
            CHECK(false, "%s: no pixels to compare", what);
            return INFINITY;
        }
        double mean = sum / n, exp = ref / n, sigma = sqrt(var) / n, d = fabs(mean - exp);
        double tol = z * sigma + rel * fabs(exp);
        zmax = fmax(zmax, sigma > 0 ? d / sigma : (d > 0 ? INFINITY : 0));
        if (c == 0 || d > tol)
            printf("  %-52s ch %d: %.6f vs %.6f (|d| %.2g, sigma %.2g, %llu px)\n", what, c, mean, exp, d, sigma, (unsigned long long)n);
        CHECK(d <= tol, "%s, channel %d: %.7g vs closed form %.7g: |d| = %.3g > %.1f sigma (%.3g) + %.0e relative", what, c, mean, exp,
              d, z, sigma, rel);
    }
    return zmax;
}

static inline int path_bed_material(scene_builder *b, const char *name, vec3 rho, vec3 emission, bool double_sided)
{
    scene_material m = scene_material_diffuse(name, rho.x, rho.y, rho.z);
    v3_store(m.emissive, emission);
    m.double_sided = double_sided;
    return scene_builder_add_material(b, &m);
}

// The floor square y = 0, |x|, |z| <= half, facing +Y.
static inline void path_bed_floor(scene_builder *b, int mat, float half)
{
    scene_builder_add_quad(b, "floor", mat, v3(-half, 0, half), v3(2 * half, 0, 0), v3(0, 0, -2 * half), 1, 1);
}

// Looking down at the origin from above and in front (camera_look_at's up is +Y, so not straight down).
static inline void path_bed_overhead_camera(render_camera *cam, uint32_t w, uint32_t h)
{
    camera_look_at(cam, v3(0, 2.2f, 1.2f), v3(0, 0, 0), 0.6f, w, h, 0.01f, 100);
}

static inline void path_bed_fill_constant(vec3 p, vec3 wo, double out[3], const void *arg)
{
    const double *c = arg;
    (void)p, (void)wo;
    out[0] = c[0], out[1] = c[1], out[2] = c[2];
}

static inline image path_bed_constant_map(float v)
{
    image m;
    BN_CHECK(image_alloc(&m, 64, 32, "test map") == BN_OK);
    for (size_t i = 0; i < 64 * 32; i++) m.px[4 * i] = m.px[4 * i + 1] = m.px[4 * i + 2] = v, m.px[4 * i + 3] = 1;
    return m;
}

// An orthographic camera looking straight down at the floor: every pixel sees it at normal incidence.
static inline void path_bed_top_camera(render_camera *c, uint32_t w, uint32_t h)
{
    memset(c, 0, sizeof *c);
    c->width = w, c->height = h, c->ortho = true, c->znear = 0.1f, c->zfar = 10;
    c->view = m4_look_at(v3(0, 3, 0), v3(0, 0, 0), v3(0, 0, -1));
    c->proj = m4_ortho(0.8f, 0.8f * h / w, 0.1f, 10);
    camera_update(c);
}

// Runs the named cases in order, printing each one's wall time.
typedef struct path_bed_case {
    const char *name;
    void (*fn)(void);
} path_bed_case;
static inline void path_bed_run(const path_bed_case *cases, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        double t0 = time_now_s();
        cases[i].fn();
        printf("[%s: %.1f s]\n", cases[i].name, time_now_s() - t0);
    }
}
