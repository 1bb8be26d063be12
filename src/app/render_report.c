// render --reference and --json: the achieved error of the render against a path-traced reference (docs/metrics.md
// "The target error") and one JSON object with the model the method chose, its predicted error, its cost and the
// achieved error (docs/model-selection.md "What render reports").
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "image/metrics.h"
#include "passes/path_target.h"

bn_result render_reference_load(const char *path, uint32_t width, uint32_t height, image *ref, float **variance)
{
    image v = {0};
    *variance = NULL;
    bn_result r = image_load(path, NULL, ref, NULL);
    if (!r && (ref->width != width || ref->height != height)) {
        log_error("render: --reference %s is %ux%u, the render %ux%u", path, ref->width, ref->height, width, height);
        r = BN_EINPUT;
    }
    // The variance of the reference's pixel mean (render --method path's layer) removes its noise from the error.
    if (!r) r = image_load(path, "variance", &v, NULL);
    if (!r && !(*variance = malloc(sizeof(float) * 3 * (size_t)width * height))) {
        log_error("render: out of memory for the variance of --reference %s", path);
        r = BN_EFAIL;
    }
    for (size_t i = 0; !r && i < (size_t)width * height; i++)
        for (int c = 0; c < 3; c++) (*variance)[3 * i + c] = v.px[4 * i + c];
    image_free(&v);
    if (r) {
        image_free(ref);
        free(*variance);
        *variance = NULL;
    }
    return r;
}

bn_result render_achieved_error(const render_job *job, const image *ref, const float *variance, double *achieved, double *sigma)
{
    uint8_t *mask;
    size_t covered;
    bn_result r = path_coverage_mask(job->scene, &job->camera, &mask, &covered);
    if (r) return r;
    *achieved = metrics_rel_rms_denoised(&job->out, ref, variance, covered ? mask : NULL, sigma);
    free(mask);
    log_verbose("render: achieved error %.4g (sd %.2g) against --reference %s over %zu covered pixels (docs/metrics.md)",
                *achieved, *sigma, job->opt->reference, covered);
    return BN_OK;
}

void render_negative_stats(const image *img, render_negative *out)
{
    double sum = 0, lo = INFINITY;
    size_t n = (size_t)img->width * img->height;
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            float v = img->px[4 * i + c];
            if (!isfinite(v)) continue;
            sum += fabs(v), lo = fmin(lo, v);
        }
    // Rounding: a lighting with minimum 0 evaluated in float, interpolated and summed over 100 coefficients leaves
    // values of order 1e-7 x the radiance below 0; 1e-4 of the mean is far above that and far below a ringing lobe
    // (the navy underside is -10 % .. -40 % of the mean).
    double mean = n ? sum / (3.0 * n) : 0, floor_v = -1e-4 * mean;
    uint64_t neg = 0;
    for (size_t i = 0; i < n; i++) {
        const float *p = img->px + 4 * i;
        neg += p[0] < floor_v || p[1] < floor_v || p[2] < floor_v;
    }
    *out = (render_negative){.pixels = neg, .minimum = isinf(lo) ? 0 : lo, .mean = mean};
}

static void model_json(json_writer *j, const render_job *job, const char *method)
{
    const render_model *m = &job->model;
    json_key(j, "model");
    json_object_begin(j);
    json_kbool(j, "chosen", m->chosen);
    if (job->opt->target_error > 0) {
        json_knumber(j, "target", job->opt->target_error);
        json_kbool(j, "target_default", job->opt->target_default);
    }
    if (!strcmp(method, "prt") && m->basis[0]) {
        json_kstring(j, "basis", m->basis);
        json_kint(j, "order", m->order);
        json_kstring(j, "window", m->window);
        json_kbool(j, "sun", m->sun);
        json_kint(j, "sources", m->sources);
        json_kint(j, "rays", m->rays);
        json_kbool(j, "rays_chosen", m->rays_chosen);
    }
    if (!strcmp(method, "path")) json_kint(j, "spp", m->spp);
    if (m->rounds) json_kint(j, "rounds", m->rounds);
    if (m->chosen) {
        json_knumber(j, "predicted_error", m->predicted);
        json_kbool(j, "predicted_meets_target", m->met);
        if (!strcmp(method, "prt")) {
            json_knumber(j, "window_error", m->window_error);
            json_knumber(j, "predicted_truncation", m->truncation);
            json_knumber(j, "predicted_noise", m->noise);
            json_knumber(j, "predicted_noise_sd", m->noise_sd);
        }
        if (!strcmp(method, "rsm")) {
            json_kint(j, "samples", m->rsm_samples);
            json_kstring(j, "filter", m->rsm_filter ? "atrous" : "none");
            json_kint(j, "lowres", m->rsm_lowres);
            json_knumber(j, "rmax", m->rsm_r_max);
            json_knumber(j, "predicted_error_sd", m->rsm_predicted_sd);
            json_knumber(j, "draw_sd", m->rsm_draw_sd);
            json_knumber(j, "pilot_ms", m->rsm_pilot_ms);
        }
    }
    json_object_end(j);
}

void render_report_json(const render_job *job, const char *method, double total_ms, double achieved, double sigma)
{
    json_writer j;
    json_begin(&j, stdout, false);
    json_object_begin(&j);
    json_kstring(&j, "method", method);
    json_kstring(&j, "out", job->opt->out);
    json_kint(&j, "width", job->camera.width);
    json_kint(&j, "height", job->camera.height);
    model_json(&j, job, method);
    render_negative neg;
    render_negative_stats(&job->out, &neg);
    json_key(&j, "image");
    json_object_begin(&j);
    json_kint(&j, "negative_pixels", (int64_t)neg.pixels);
    json_knumber(&j, "min_channel", neg.minimum);
    json_knumber(&j, "mean_channel", neg.mean);
    json_object_end(&j);
    json_key(&j, "cost");
    json_object_begin(&j);
    json_knumber(&j, "total_ms", total_ms);
    json_knumber(&j, "submit_ms", job->wall_ms);
    if (job->model.vertices) {
        json_kint(&j, "bake_vertices", job->model.vertices);
        json_kint(&j, "transport_bytes", (int64_t)job->model.bytes);
    }
    json_key(&j, "gpu_scopes"); // an array: a scope may run twice (prt.shade of the remainder and of the sun's pass)
    json_array_begin(&j);
    for (int i = 0; i < job->scope_count; i++) {
        json_object_begin(&j);
        json_kstring(&j, "name", job->scope_names[i]);
        json_knumber(&j, "ms", job->scope_ms[i]);
        json_object_end(&j);
    }
    json_array_end(&j);
    json_object_end(&j);
    if (job->opt->reference) {
        json_kstring(&j, "reference", job->opt->reference);
        json_knumber(&j, "achieved_error", achieved);
        json_knumber(&j, "achieved_error_sd", sigma);
    }
    json_object_end(&j);
    json_end(&j);
}
