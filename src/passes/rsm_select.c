// The RSM-error predictor and the choice of N (rsm_select.h has the model; docs/model-selection.md "RSM" the
// derivation and the validation).
#include "passes/rsm_select.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/util.h"

// Spread over R frames of one setting: the mean over samples of the per-sample variance (unbiased, R - 1), and the
// relative sd over rotations of one frame's mean squared deviation D_k (sum_k D_k / (R - 1) = var).
static void spread(const float *const *x, uint32_t R, size_t pixels, const uint8_t *mask, double *var, double *draw_rel_sd)
{
    double *D = bn_xcalloc(R, sizeof *D);
    size_t m = 0;
    for (size_t p = 0; p < pixels; p++) {
        if (!mask[p]) continue;
        for (int c = 0; c < 3; c++, m++) {
            double mean = 0;
            for (uint32_t k = 0; k < R; k++) mean += x[k][4 * p + c];
            mean /= R;
            for (uint32_t k = 0; k < R; k++) {
                double d = x[k][4 * p + c] - mean;
                D[k] += d * d;
            }
        }
    }
    double s = 0, ss = 0;
    for (uint32_t k = 0; k < R; k++) {
        D[k] = m ? D[k] / (double)m * R / (R - 1.0) : 0;
        s += D[k], ss += D[k] * D[k];
    }
    double mean = s / R, v = R > 1 ? fmax(ss / R - mean * mean, 0) * R / (R - 1.0) : 0;
    *var = mean;
    *draw_rel_sd = mean > 0 ? sqrt(v) / mean : 0;
    free(D);
}

// The squared bias of x against the exact reference c at the sparse pixels: mean over their samples of
// (x-bar - c)^2 - s_x^2 / R (E[(x-bar - c)^2] = b^2 + Var(x) / R; c has no noise). *se: its standard error as the
// mean of a sample of pixels (the terms of a pixel's three channels taken together: they are correlated).
static double bias2_of(const float *const *x, uint32_t R, const float *exact, size_t pixels, const uint8_t *sparse, double *se)
{
    double sum = 0, sq = 0;
    size_t m = 0;
    for (size_t p = 0; p < pixels; p++) {
        if (!sparse[p]) continue;
        double t = 0;
        for (int c = 0; c < 3; c++) {
            double s = 0, ss = 0;
            for (uint32_t k = 0; k < R; k++) s += x[k][4 * p + c], ss += (double)x[k][4 * p + c] * x[k][4 * p + c];
            double mean = s / R, var = fmax(ss - R * mean * mean, 0) / (R - 1.0), d = mean - exact[4 * p + c];
            t += (d * d - var / R) / 3;
        }
        sum += t, sq += t * t, m++;
    }
    double mean = m ? sum / (double)m : 0;
    *se = m > 1 ? sqrt(fmax(sq / m - mean * mean, 0) / (m - 1.0)) : 0;
    return mean;
}

static void part_stats(const float *const *x0, const float *const *x1, size_t pixels, const uint8_t *mask, rsm_pilot *p,
                       rsm_pilot_part *out)
{
    double rel0;
    spread(x0, p->rotations, pixels, mask, &out->var0, &rel0);
    spread(x1, p->rotations, pixels, mask, &out->var1, &out->draw_rel_sd);
    out->var_rel_sd = out->draw_rel_sd / sqrt((double)p->rotations);
    double a = out->var0 > 0 && out->var1 > 0 ? log(out->var0 / out->var1) / log((double)p->n1 / p->n0) : 1;
    out->alpha = fmin(fmax(a, 0.5), 2.0);
}

// Two estimates of the same N-independent bias (at N0 and N1) on the same pixels: their mean; its sd the larger
// of the pixel sample's standard error (N1's: the frames' noise is smaller there) and the one from their difference
// (for two iid estimates of sd s, E|a - b| = 2 s / sqrt(pi) and the mean's sd is s / sqrt 2).
static void bias_stats(const float *const *x0, const float *const *x1, uint32_t R, const float *exact, size_t pixels,
                       const uint8_t *sparse, rsm_pilot_part *q)
{
    double se0, se1, b0 = bias2_of(x0, R, exact, pixels, sparse, &se0), b1 = bias2_of(x1, R, exact, pixels, sparse, &se1);
    q->bias2 = fmax(0.5 * (b0 + b1), 0);
    q->bias2_sd = fmax(se1, fabs(b0 - b1) * sqrt(M_PI) / (2.0 * sqrt(2.0)));
}

void rsm_pilot_stats(const float *const *u0, const float *const *u1, const float *const *f0, const float *const *f1,
                     const float *const *ref, const float *exact, const uint8_t *sparse, size_t pixels, const uint8_t *mask,
                     rsm_pilot *p)
{
    uint32_t R = p->rotations;
    double sum = 0;
    size_t m = 0;
    for (size_t i = 0; i < pixels; i++) {
        if (!mask[i]) continue;
        for (int c = 0; c < 3; c++, m++)
            for (uint32_t k = 0; k < R; k++) sum += ref[k][4 * i + c];
    }
    p->samples = m;
    p->mean = m ? sum / (R * (double)m) : 0;
    p->sparse_samples = 0;
    for (size_t i = 0; i < pixels; i++) p->sparse_samples += sparse[i] ? 3 : 0;
    memset(p->part, 0, sizeof p->part);
    part_stats(u0, u1, pixels, mask, p, &p->part[0]);
    bias_stats(u0, u1, R, exact, pixels, sparse, &p->part[0]);
    rsm_pilot_part *q = &p->part[2];
    spread(ref, R, pixels, mask, &q->var1, &q->draw_rel_sd);
    q->var0 = q->var1, q->alpha = p->part[0].alpha, q->var_rel_sd = q->draw_rel_sd / sqrt((double)R);
    q->bias2 = fmax(bias2_of(ref, R, exact, pixels, sparse, &q->bias2_sd), 0);
    p->has_filter = f0 && f1;
    if (!p->has_filter) return;
    part_stats(f0, f1, pixels, mask, p, &p->part[1]);
    bias_stats(f0, f1, R, exact, pixels, sparse, &p->part[1]);
}

static double noise_var(const rsm_pilot *p, int family, uint32_t n)
{
    const rsm_pilot_part *q = &p->part[family];
    return q->var1 * pow((double)(family == 2 ? p->n_ref : p->n1) / n, q->alpha);
}

double rsm_predict_error(const rsm_pilot *p, uint32_t n, int family, double *sd)
{
    const rsm_pilot_part *q = &p->part[family];
    if (!(p->mean > 0)) {
        if (sd) *sd = NAN;
        return NAN;
    }
    double v = noise_var(p, family, n), e = sqrt((q->bias2 + v) / (p->mean * p->mean));
    if (sd) {
        double s2 = hypot(v * q->var_rel_sd, q->bias2_sd) / (p->mean * p->mean);
        *sd = e > 0 ? s2 / (2 * e) : 0;
    }
    return e;
}

double rsm_predict_draw_sd(const rsm_pilot *p, uint32_t n, int family)
{
    double e = rsm_predict_error(p, n, family, NULL);
    if (!(e > 0)) return 0;
    return p->part[family].draw_rel_sd * noise_var(p, family, n) / (p->mean * p->mean) / (2 * e);
}

// Better: met and cheaper; while nothing is met, the lower predicted error.
static bool better(const rsm_choice *c, const rsm_choice *best, bool have)
{
    if (!have) return true;
    if (c->met != best->met) return c->met;
    return c->met ? c->cost < best->cost : c->predicted < best->predicted;
}

void rsm_choose_model(const rsm_pilot *p, double target, int filter_choice, bool full_res, uint32_t rsm_size, uint32_t lowres,
                      rsm_choice *out)
{
    // 16, 24, 32, 48, 64, 96, 128, 160, 224 (the default), 256, 384, ... 3072, 4096 (= RSM_MAX_SAMPLES).
    uint32_t ladder[24], count = 0;
    for (uint32_t n = 16; n <= RSM_MAX_SAMPLES; n *= 2) {
        ladder[count++] = n;
        if (n == 128) ladder[count++] = 160, ladder[count++] = RSM_DEFAULT_SAMPLES;
        else if (3 * n / 2 <= RSM_MAX_SAMPLES) ladder[count++] = 3 * n / 2;
    }
    double F2 = (double)lowres * lowres;
    bool filt = filter_choice != 0 && p->has_filter;
    *out = (rsm_choice){.samples = ladder[0], .filter = filt, .lowres = lowres, .family = filt, .cost = (ladder[0] + (filt ? RSM_FILTER_COST : 0)) / F2};
    if (!(p->mean > 0)) return;
    bool have = false;
    for (int f = 0; f < 3; f++) {
        if ((f == 1 && !p->has_filter) || (f == 2 && !full_res) || (filter_choice == 1 && f != 1) || (filter_choice == 0 && f == 1))
            continue;
        for (uint32_t i = 0; i < count; i++) {
            rsm_choice c = {.samples = ladder[i], .filter = f == 1, .lowres = f == 2 ? 1 : lowres, .r_max = f == 2 ? RSM_PILOT_REF_RMAX : 0,
                            .family = f};
            c.cost = f == 2 ? ladder[i] : (ladder[i] + (f == 1 ? RSM_FILTER_COST : 0)) / F2;
            c.predicted = rsm_predict_error(p, c.samples, f, &c.predicted_sd);
            c.draw_sd = rsm_predict_draw_sd(p, c.samples, f);
            // Two sd of one image's draw and of the prediction's own noise (the bias from a sample of pixels can be far
            // off where it is concentrated at edges: then the selector goes to a model whose bias it can bound).
            c.met = c.predicted + 2 * hypot(c.draw_sd, c.predicted_sd) <= target;
            if (better(&c, out, have)) *out = c, have = true;
        }
    }
    // Every texel at F = 1: the reference itself.
    rsm_choice all = {.samples = 0, .lowres = 1, .family = 3, .met = true, .cost = (double)rsm_size * rsm_size};
    if (full_res && filter_choice != 1 && better(&all, out, have)) *out = all;
}

uint32_t rsm_pilot_sparse_factor(uint32_t width, uint32_t height, uint32_t rsm_size, uint32_t layers)
{
    double budget = 64.0 * 1024 * 1024, per_cell = (double)rsm_size * rsm_size * (layers ? layers : 1);
    uint32_t F = 3;
    while (F < 63 && (double)((width + F - 1) / F) * ((height + F - 1) / F) * per_cell > budget) F += 2;
    return F;
}

// A rotation in [0, 1) for pilot frame k (splitmix64: independent, so the spread over rotations is unbiased).
static float pilot_turns(uint32_t k, uint32_t salt)
{
    uint64_t z = (uint64_t)k * 0x9E3779B97F4A7C15ull + salt * 0xBF58476D1CE4E5B9ull + 0x632BE59BD9B4E5Bull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (float)((z >> 40) * (1.0 / 16777216.0));
}

static bn_result pilot_frame(gpu_context *ctx, rsm_renderer *r, gpu_scene *g, const gpu_environment *env, const render_camera *cam,
                             float *dst, double *ms)
{
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "rsm.pilot");
    rsm_frame_begin(ctx, r, cmd);
    rsm_record(ctx, cmd, r, g, env, cam);
    double t = 0;
    bn_result res = gpu_cmd_submit_wait(ctx, cmd, &t);
    if (res) return res;
    rsm_collect(ctx, r);
    *ms += t;
    return gpu_image_readback(ctx, &r->indirect, 0, dst, (size_t)r->settings.width * r->settings.height * 16);
}

// The frames: [n][filter][k], n in {N0, N1}, the filtered ones only when the renderer's filter is on; then the R
// reference frames [4 R + k]. s is restored by the caller.
static bn_result pilot_frames(gpu_context *ctx, rsm_renderer *r, gpu_scene *g, const gpu_environment *env, const render_camera *cam,
                              rsm_pilot *p, float **frames)
{
    rsm_settings *s = &r->settings;
    bool filter = r->filter_on;
    size_t px = (size_t)s->width * s->height;
    float r_max = s->r_max;
    uint32_t F = s->lowres;
    bn_result res = BN_OK;
    for (int a = 0; a < 3 && !res; a++) {
        uint32_t n = a == 0 ? p->n0 : a == 1 ? p->n1 : p->n_ref;
        if ((res = rsm_configure(ctx, r, n, a == 2 ? RSM_PILOT_REF_RMAX : r_max, s->paper_weights, s->rsm_size, a == 2 ? 1 : F))) break;
        for (uint32_t k = 0; k < p->rotations && !res; k++) {
            s->rotation_turns = pilot_turns(k, 1 + (a == 2)), s->jitter_turns = pilot_turns(k, 3 + (a == 2));
            for (int f = 0; f < (filter && a < 2 ? 2 : 1) && !res; f++) {
                float **dst = &frames[(a * 2 + f) * p->rotations + k];
                if (!(*dst = bn_try_alloc(px * 4, sizeof(float), "RSM pilot frame"))) res = BN_EFAIL;
                r->filter_on = f == 1;
                if (!res) res = pilot_frame(ctx, r, g, env, cam, *dst, &p->ms);
                p->frames++;
            }
        }
    }
    return res;
}

bn_result rsm_pilot_run(gpu_context *ctx, rsm_renderer *r, gpu_scene *g, const gpu_environment *env, const render_camera *cam,
                        rsm_pilot *out)
{
    rsm_settings *s = &r->settings, saved = *s;
    bool filter = r->filter_on;
    memset(out, 0, sizeof *out);
    *out = (rsm_pilot){.n0 = RSM_PILOT_N0, .n1 = RSM_PILOT_N1, .n_ref = RSM_PILOT_NREF, .rotations = RSM_PILOT_ROTATIONS};
    size_t px = (size_t)s->width * s->height;
    uint32_t R = out->rotations;
    float **frames = bn_xcalloc(5 * R, sizeof *frames), *pos = bn_try_alloc(px * 4, sizeof *pos, "RSM pilot positions");
    uint8_t *mask = bn_try_alloc(px, 1, "RSM pilot mask");
    float *exact = bn_try_alloc(px * 4, sizeof *exact, "RSM pilot reference");
    uint8_t *sparse = bn_try_alloc(px, 1, "RSM pilot mask");
    bn_result res = pos && mask && exact && sparse ? pilot_frames(ctx, r, g, env, cam, out, frames) : BN_EFAIL;
    // The exact reference at a sparse set of pixels: every texel, gathered at every F_s-th pixel (F_s odd, so that
    // the set visits every position relative to the render's F grid, not only its own samples, where interpolation
    // is exact), read where the gather wrote its exact value (indirect.w = 1) at the sample pixels F_s i + F_s / 2.
    uint32_t Fs = rsm_pilot_sparse_factor(s->width, s->height, s->rsm_size, r->light_count);
    out->sparse_factor = Fs;
    if (!res && !(res = rsm_configure(ctx, r, 0, saved.r_max, saved.paper_weights, saved.rsm_size, Fs))) {
        r->filter_on = false;
        res = pilot_frame(ctx, r, g, env, cam, exact, &out->ms);
        out->frames++;
    }
    bn_result back = rsm_configure(ctx, r, saved.samples, saved.r_max, saved.paper_weights, saved.rsm_size, saved.lowres);
    r->filter_on = filter;
    s->rotation_turns = saved.rotation_turns, s->jitter_turns = saved.jitter_turns;
    // The covered pixels: the camera G-buffer's position.w (1 where a surface was drawn), as rsm_indirect_rel_rms.
    if (!res) res = gpu_image_readback(ctx, &r->direct.gb.position, 0, pos, px * 16);
    if (!res) {
        for (size_t i = 0; i < px; i++) {
            uint32_t x = (uint32_t)(i % s->width), y = (uint32_t)(i / s->width);
            mask[i] = pos[4 * i + 3] != 0;
            sparse[i] = mask[i] && x % Fs == Fs / 2 && y % Fs == Fs / 2 && exact[4 * i + 3] == 1.0f;
        }
        const float *const *u0 = (const float *const *)frames, *const *f0 = (const float *const *)frames + R;
        const float *const *u1 = (const float *const *)frames + 2 * R, *const *f1 = (const float *const *)frames + 3 * R;
        rsm_pilot_stats(u0, u1, filter ? f0 : NULL, filter ? f1 : NULL, (const float *const *)frames + 4 * R, exact, sparse, px, mask,
                        out);
    }
    for (uint32_t i = 0; i < 5 * R; i++) free(frames[i]);
    free(frames);
    free(pos);
    free(mask);
    free(exact);
    free(sparse);
    return res ? res : back;
}
