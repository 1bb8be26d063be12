#include "prt/prt_select.h"

#include <math.h>

#include "prt/prt_noise.h"
#include "sh/sh.h"

double prt_truncation_error(const prt_data *d, const sh_coeffs *full, const sh_coeffs *used, double *exact)
{
    int order = full->order, nk = order * order, stride = d->settings.order * d->settings.order;
    uint32_t ch = d->channels;
    double dl[SH_MAX_ORDER][3] = {{0}}, diff[SH_MAX_COEFFS][3];
    for (int k = 0; k < nk; k++) {
        int l = (int)floor(sqrt((double)k));
        for (int c = 0; c < 3; c++) {
            diff[k][c] = full->c[k][c] - (k < used->order * used->order ? used->c[k][c] : 0);
            dl[l][c] += diff[k][c] * diff[k][c];
        }
    }
    double se = 0, sx = 0, sum = 0;
    size_t n = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        const float *t = d->diffuse + (size_t)v * stride * ch;
        const float *a = d->mesh.albedo_exponent + 4 * (size_t)v;
        for (int c = 0; c < 3; c++) {
            uint32_t tc = ch == 3 ? (uint32_t)c : 0;
            double r = 0, x = 0, e2 = 0;
            for (int l = 0; l < order; l++) {
                double tl = 0;
                for (int k = l * l; k < (l + 1) * (l + 1); k++) {
                    double tk = t[(size_t)k * ch + tc];
                    tl += tk * tk, r += tk * full->c[k][c], x += tk * diff[k][c];
                }
                e2 += tl * dl[l][c] / (2 * l + 1);
            }
            se += a[c] * a[c] * e2, sx += a[c] * a[c] * x * x, sum += fabs(a[c] * r);
            n++;
        }
    }
    if (exact) *exact = NAN;
    if (!n || !(sum > 0)) return NAN;
    double m = sum / n;
    if (exact) *exact = sqrt(sx / n) / m;
    return sqrt(se / n) / m;
}

int prt_select_order(const prt_data *d, const sh_coeffs *full, double target, double *predicted, bool *met)
{
    sh_coeffs used = *full;
    double below = NAN;
    for (int n = 1; n <= full->order; n++) {
        used.order = n;
        *predicted = prt_truncation_error(d, full, &used, NULL);
        if (isnan(*predicted)) { // no light (or no vertex): every order renders the same
            *met = false;
            return 1;
        }
        // At the bake's own order the in-band difference is 0: the predictor cannot see the tail beyond it, so
        // that order "meets" any target only as far as the predictor knows (*met false).
        if (*predicted <= target && n < full->order) {
            *met = true;
            return n;
        }
        if (n < full->order) below = *predicted;
    }
    *predicted = below;
    *met = false;
    return full->order;
}

// The lowest rendered vertex radiance a_v sum_k T_vk U_k over vertices and channels, relative to the mean |R_v|.
static double vertex_minimum(const prt_data *d, const sh_coeffs *u)
{
    int nk = u->order * u->order, stride = d->settings.order * d->settings.order;
    uint32_t ch = d->channels;
    double lo = INFINITY, sum = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        const float *t = d->diffuse + (size_t)v * stride * ch;
        const float *a = d->mesh.albedo_exponent + 4 * (size_t)v;
        for (int c = 0; c < 3; c++) {
            double r = 0;
            for (int k = 0; k < nk; k++) r += t[(size_t)k * ch + (ch == 3 ? (uint32_t)c : 0)] * u->c[k][c];
            lo = fmin(lo, a[c] * r), sum += fabs(a[c] * r);
        }
    }
    return sum > 0 ? lo / (sum / (3.0 * d->mesh.vertex_count)) : 0;
}

// Order n's lighting: the truncation of full; when nonneg and it renders a vertex negative (below PRT_RING_FLOOR of
// the mean), windowed by the weakest Sloan window that makes the lighting itself non-negative (which makes every
// vertex non-negative, above). *minimum: vertex_minimum of the lighting returned.
static void guarded_lighting(const prt_data *d, const sh_coeffs *full, int n, bool nonneg, sh_coeffs *used, sh_window *w,
                             double *minimum)
{
    *used = *full;
    used->order = n;
    *w = (sh_window){SH_WINDOW_NONE, 0};
    *minimum = vertex_minimum(d, used);
    if (!nonneg || *minimum >= PRT_RING_FLOOR) return;
    sh_auto_window_info info;
    sh_window_auto(used, SH_WINDOW_SLOAN, false, w, &info); // false: L00 < 0 (no light); its strongest try is kept
    sh_window_apply(w, used);
    *minimum = vertex_minimum(d, used);
}

// e_pred of the windowed lighting against the plain truncation at order n: the window's own share of the error.
static double window_error(const prt_data *d, const sh_coeffs *full, int n, const sh_coeffs *windowed)
{
    sh_coeffs plain = *full;
    plain.order = n;
    return prt_truncation_error(d, &plain, windowed, NULL);
}

// Order n meets the target when (margin x truncation)^2 + noise^2 <= E^2 (prt_select_model_noise).
static bool meets(double trunc, double noise, double target)
{
    double t = trunc * PRT_SELECT_MARGIN;
    return t * t + noise * noise <= target * target;
}

// The noise of lighting u (0 without a noise estimate) into *n and *sd.
static double noise_of(const prt_data *d, const float *noise, const sh_coeffs *full, const sh_coeffs *u, double *sd)
{
    *sd = 0;
    if (!noise) return 0;
    double e = prt_noise_error(d, noise, full, u, sd);
    return isnan(e) ? 0 : e;
}

void prt_select_model(const prt_data *d, const sh_coeffs *full, double target, bool nonneg, prt_selection *out)
{
    prt_select_model_noise(d, NULL, full, target, nonneg, out);
}

void prt_select_model_noise(const prt_data *d, const float *noise, const sh_coeffs *full, double target, bool nonneg, prt_selection *out)
{
    sh_coeffs used;
    *out = (prt_selection){.order = 1, .window = {SH_WINDOW_NONE, 0}, .predicted = NAN, .minimum = NAN, .truncation = NAN};
    double below = NAN, nsd;
    int first_plain = 0; // the lowest order whose plain truncation meets the target
    double first_plain_pred = NAN;
    for (int n = 1; n < full->order; n++) {
        used = *full;
        used.order = n;
        double plain = prt_truncation_error(d, full, &used, NULL);
        if (isnan(plain)) return; // no light (or no vertex): every order renders the same, order 1
        below = plain;
        if (!meets(plain, noise_of(d, noise, full, &used, &nsd), target)) continue;
        if (!first_plain) first_plain = n, first_plain_pred = plain;
        sh_window w;
        double minimum;
        guarded_lighting(d, full, n, nonneg, &used, &w, &minimum);
        double pred = w.kind == SH_WINDOW_NONE ? plain : prt_truncation_error(d, full, &used, NULL);
        double nz = noise_of(d, noise, full, &used, &nsd);
        if (!meets(pred, nz, target)) continue;
        *out = (prt_selection){.order = n, .window = w, .predicted = sqrt(pred * pred + nz * nz), .minimum = minimum, .met = true,
                               .truncation = pred, .noise = nz, .noise_sd = nsd};
        out->window_error = w.kind == SH_WINDOW_NONE ? 0 : window_error(d, full, n, &used);
        return;
    }
    // No window keeps the target: the window would cost more than the ringing, so the plain truncation is kept
    // (*rings says so). That of the lowest order that meets the target, else the bake's own order (its in-band error
    // is 0, the tail beyond unknown) with the prediction of the order below (a lower bound on every lower order's).
    out->order = first_plain ? first_plain : full->order;
    out->truncation = first_plain ? first_plain_pred : below;
    out->met = first_plain != 0;
    used = *full;
    used.order = out->order;
    out->noise = noise_of(d, noise, full, &used, &out->noise_sd);
    out->predicted = sqrt(out->truncation * out->truncation + out->noise * out->noise);
    out->minimum = vertex_minimum(d, &used);
    out->rings = nonneg && out->minimum < PRT_RING_FLOOR;
}
