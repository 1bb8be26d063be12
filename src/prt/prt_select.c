#include "prt/prt_select.h"

#include <math.h>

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
