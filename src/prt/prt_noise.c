#include "prt/prt_noise.h"

#include <math.h>
#include <stdlib.h>

uint32_t prt_noise_partner_rays(uint32_t rays)
{
    uint32_t lo = rays < PRT_NOISE_LADDER_MIN ? rays : PRT_NOISE_LADDER_MIN, r = rays / PRT_NOISE_PARTNER_DIV;
    return r > lo ? r : lo;
}

bn_result prt_noise_delta(const prt_data *a, const prt_data *b, const char *what, float **out)
{
    *out = NULL;
    if (a->mesh.vertex_count != b->mesh.vertex_count || a->channels != b->channels || b->settings.order < a->settings.order ||
        !a->diffuse || !b->diffuse || !b->settings.rays || b->settings.rays > a->settings.rays) {
        log_error("%s: the noise partner bake does not match the bake (%u / %u vertices, %u / %u channels, order %d / %d, %u / %u rays)",
                  what, a->mesh.vertex_count, b->mesh.vertex_count, a->channels, b->channels, a->settings.order, b->settings.order,
                  a->settings.rays, b->settings.rays);
        return BN_EINPUT;
    }
    size_t na = prt_diffuse_floats(a->settings.order, a->channels), nb = prt_diffuse_floats(b->settings.order, b->channels);
    float *d = malloc((size_t)a->mesh.vertex_count * na * sizeof(float) + 1);
    if (!d) {
        log_error("%s: out of memory for the bake's noise (%u vertices)", what, a->mesh.vertex_count);
        return BN_EFAIL;
    }
    const float inv = (float)(1.0 / sqrt(1.0 + (double)a->settings.rays / b->settings.rays)); // prt_noise.h
    for (uint32_t v = 0; v < a->mesh.vertex_count; v++)
        for (size_t i = 0; i < na; i++) d[v * na + i] = (a->diffuse[v * na + i] - b->diffuse[v * nb + i]) * inv;
    *out = d;
    return BN_OK;
}

double prt_noise_error(const prt_data *d, const float *delta, const sh_coeffs *full, const sh_coeffs *used, double *sd)
{
    int stride = d->settings.order * d->settings.order, nf = full->order * full->order, nu = used->order * used->order;
    uint32_t ch = d->channels;
    double s2 = 0, s4 = 0, sum = 0;
    size_t n = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        const float *t = d->diffuse + (size_t)v * stride * ch, *dt = delta + (size_t)v * stride * ch;
        const float *a = d->mesh.albedo_exponent + 4 * (size_t)v;
        double q = 0; // the vertex's three squares
        for (int c = 0; c < 3; c++) {
            uint32_t tc = ch == 3 ? (uint32_t)c : 0;
            double r = 0, x = 0;
            for (int k = 0; k < nf; k++) r += t[(size_t)k * ch + tc] * full->c[k][c];
            for (int k = 0; k < nu; k++) x += dt[(size_t)k * ch + tc] * used->c[k][c];
            x *= a[c];
            q += x * x, sum += fabs(a[c] * r);
        }
        s2 += q, s4 += q * q, n++;
    }
    if (sd) *sd = NAN;
    if (!n || !(sum > 0)) return NAN;
    double mq = s2 / n, m = sum / (3.0 * n), m2 = mq / 3, e = sqrt(m2) / m;
    if (sd) {
        double var = s4 / n - mq * mq; // of one vertex's q
        *sd = mq > 0 ? e * sqrt(fmax(var, 0) / n) / (2 * mq) : 0;
    }
    return e;
}

double prt_noise_fall(double e_equal, double e_coarse, double m)
{
    double q = (1 + m) * (e_coarse / e_equal) * (e_coarse / e_equal) - 1, a = log(q) / log(m); // prt_noise.h
    return isfinite(a) ? fmin(fmax(a, 1), 2) : 1;
}

uint32_t prt_noise_rays(double e0, uint32_t s0, double alpha, double budget, bool *met)
{
    *met = true;
    for (uint32_t s = PRT_NOISE_LADDER_MIN; s <= PRT_NOISE_LADDER_MAX; s *= 2) {
        if (s < s0) continue;
        // no noise (e0 = 0, NaN: no light) needs no rays
        if (!(e0 > 0) || e0 * pow((double)s0 / s, alpha / 2) <= budget) return s;
    }
    *met = false;
    return PRT_NOISE_LADDER_MAX;
}

uint32_t prt_noise_step(const prt_data *d, const float *delta, const sh_coeffs *full, double target, bool nonneg,
                        const prt_selection *sel, double *e, bool *met)
{
    const double budget = PRT_NOISE_SHARE * target;
    *met = true;
    *e = prt_noise_error(d, delta, full, full, NULL);
    if (sel->met || !(*e > budget)) return 0; // met, or the miss is the truncation's: more rays would not make it
    prt_selection trunc;
    prt_select_model(d, full, target * sqrt(1 - PRT_NOISE_SHARE * PRT_NOISE_SHARE), nonneg, &trunc);
    if (!trunc.met) return 0; // no order meets what the noise's share leaves: the truncation misses anyway
    // One rung at a time (the next power of two), measured before another: the noise falls faster than the 1/sqrt(S)
    // bound (S^-0.73 on prt-object), so a jump to the rung the bound names over-buys where one rung already meets E.
    uint32_t next = PRT_NOISE_LADDER_MIN;
    while (next <= d->settings.rays && next < PRT_NOISE_LADDER_MAX) next *= 2;
    if (next <= d->settings.rays) *met = false; // at the top rung already
    return next > d->settings.rays ? next : 0;
}
