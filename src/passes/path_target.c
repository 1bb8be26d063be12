#include "passes/path_target.h"

#include <math.h>
#include <stdlib.h>

#include "core/log.h"
#include "rt/bvh.h"

bn_result path_coverage_mask(const scene *s, const render_camera *cam, uint8_t **mask, size_t *covered)
{
    *mask = NULL, *covered = 0;
    uint8_t *m = calloc((size_t)cam->width * cam->height, 1);
    if (!m) {
        log_error("path: out of memory for the coverage mask (%u x %u)", cam->width, cam->height);
        return BN_EFAIL;
    }
    rt_bvh bvh;
    bn_result r = rt_bvh_init_scene(&bvh, s, NULL);
    if (r) {
        free(m);
        return r;
    }
    size_t n = 0;
    for (uint32_t y = 0; y < cam->height; y++)
        for (uint32_t x = 0; x < cam->width; x++) {
            vec3 o, dir;
            rt_hit h;
            camera_pixel_ray(cam, x + 0.5f, y + 0.5f, &o, &dir);
            n += m[(size_t)y * cam->width + x] = rt_closest_hit(&bvh, o, dir, 0, INFINITY, &h);
        }
    rt_bvh_finish(&bvh);
    *mask = m, *covered = n;
    return BN_OK;
}

double path_predicted_error(const image *mean, const float *variance, const uint8_t *mask, uint32_t n, double *sigma)
{
    double sv = 0, sv2 = 0, sum = 0;
    size_t count = 0;
    for (size_t i = 0; i < (size_t)mean->width * mean->height; i++) {
        if (mask && !mask[i]) continue;
        for (int c = 0; c < 3; c++) {
            double v = variance[3 * i + c];
            sv += v, sv2 += v * v, sum += fabs(mean->px[4 * i + c]);
        }
        count += 3;
    }
    if (sigma) *sigma = NAN;
    if (!count) return NAN;
    if (!(sv > 0)) {
        if (sigma) *sigma = 0;
        return 0;
    }
    if (!(sum > 0)) return INFINITY;
    double e = sqrt(sv / count) / (sum / count);
    if (sigma && n >= 2) *sigma = e * sqrt(2 * sv2 / (n - 1)) / (2 * sv);
    return e;
}

// Predicted error of the image in pt so far.
static bn_result predict(gpu_context *ctx, path_tracer *pt, const uint8_t *mask, double *e)
{
    image mean = {0};
    float *var = NULL;
    bn_result r = path_tracer_read(ctx, pt, &mean, &var);
    if (!r) *e = path_predicted_error(&mean, var, mask, pt->samples, NULL);
    image_free(&mean);
    free(var);
    return r;
}

bn_result path_trace_to_target(gpu_context *ctx, path_tracer *pt, const uint8_t *mask, double target, uint32_t spp_cap,
                               path_target_result *res)
{
    *res = (path_target_result){.predicted = NAN};
    if (spp_cap < 2) spp_cap = 2;
    uint32_t next = pt->samples >= 2 ? pt->samples : (spp_cap < 16 ? spp_cap : 16);
    for (;;) {
        bn_result r;
        if (next > pt->samples && (r = path_tracer_add_samples(ctx, pt, next - pt->samples))) return r;
        res->rounds++;
        if ((r = predict(ctx, pt, mask, &res->predicted))) return r;
        log_verbose("path: round %u, %u spp, predicted error %.4g (target %.4g)", res->rounds, pt->samples, res->predicted, target);
        res->spp = pt->samples;
        if (res->predicted <= target) return BN_OK;
        if (pt->samples >= spp_cap) {
            res->capped = true;
            return BN_OK;
        }
        double want = isfinite(res->predicted) ? ceil(pt->samples * (res->predicted / target) * (res->predicted / target) * 1.1)
                                               : 4.0 * pt->samples;
        double most = fmin(4.0 * pt->samples, spp_cap);
        next = (uint32_t)fmax(pt->samples + 1.0, fmin(want, most));
    }
}
