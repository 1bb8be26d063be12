// The path tracer's test bed, shared by test_path.c, test_path_gltf.c and test_path_gltf_shared.c: one render to
// its mean image and per-pixel variance, checked finite, and the sums a comparison of pixel means is made of.
// Header-only (static inline) because it CHECKs, and check.h's counters belong to the test's own translation unit.
#pragma once
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core/util.h"
#include "passes/path.h"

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
