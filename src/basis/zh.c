// Zonal harmonics through basis.h (zh.h has the method). Projection: the order-L SH quadrature of sh.c, then the fit.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/lsq.h"
#include "basis/zh.h"
#include "sh/sh.h"

#define ZH_CANDIDATES 256

static void fibonacci_dir(uint32_t i, uint32_t n, double d[3])
{
    double z = 1 - (2.0 * i + 1) / n, r = sqrt(fmax(0, 1 - z * z)), phi = i * M_PI * (3 - sqrt(5.0));
    d[0] = r * cos(phi), d[1] = z, d[2] = r * sin(phi);
}

// Residual of the best weights for `axes` (n of them); weights (n x L x channels: [i][l][ch]) when not NULL.
static double zh_residual(int order, uint32_t n, const double (*axes)[3], const double *sh, int channels, double *weights)
{
    double ys[64][SH_MAX_COEFFS];
    for (uint32_t i = 0; i < n; i++) sh_eval_d(order, axes[i], ys[i]);
    double a[(2 * SH_MAX_ORDER - 1) * 64], rhs[2 * SH_MAX_ORDER - 1], g[64], res = 0;
    for (int l = 0; l < order; l++) {
        int m = 2 * l + 1;
        double s = sqrt(4 * M_PI / m);
        for (int r = 0; r < m; r++)
            for (uint32_t i = 0; i < n; i++) a[r * n + i] = s * ys[i][l * l + r];
        for (int ch = 0; ch < channels; ch++) {
            for (int r = 0; r < m; r++) rhs[r] = sh[(size_t)(l * l + r) * channels + ch];
            lsq_solve(a, m, (int)n, rhs, g);
            for (int r = 0; r < m; r++) {
                double v = -rhs[r];
                for (uint32_t i = 0; i < n; i++) v += a[r * n + i] * g[i];
                res += v * v;
            }
            if (weights)
                for (uint32_t i = 0; i < n; i++) weights[((size_t)i * order + l) * channels + ch] = g[i];
        }
    }
    return res;
}

static void normalize3(double d[3])
{
    double s = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    d[0] /= s, d[1] /= s, d[2] /= s;
}

// Coordinate descent on lobe k's axis; returns the residual.
static double refine_axis(int order, uint32_t n, double (*axes)[3], uint32_t k, const double *sh, int channels, double res)
{
    for (double step = 0.2; step > 0.01; step *= 0.5) {
        double *a = axes[k], t1[3], t2[3];
        double up[3] = {fabs(a[1]) < 0.9 ? 0 : 1, fabs(a[1]) < 0.9 ? 1 : 0, 0};
        t1[0] = up[1] * a[2] - up[2] * a[1], t1[1] = up[2] * a[0] - up[0] * a[2], t1[2] = up[0] * a[1] - up[1] * a[0];
        normalize3(t1);
        t2[0] = a[1] * t1[2] - a[2] * t1[1], t2[1] = a[2] * t1[0] - a[0] * t1[2], t2[2] = a[0] * t1[1] - a[1] * t1[0];
        for (int move = 0; move < 4; move++) {
            const double *t = move < 2 ? t1 : t2;
            double sg = move % 2 ? -step : step, keep[3] = {a[0], a[1], a[2]};
            for (int c = 0; c < 3; c++) a[c] = keep[c] + sg * t[c];
            normalize3(a);
            double r = zh_residual(order, n, (const double(*)[3])axes, sh, channels, NULL);
            if (r < res) res = r;
            else memcpy(a, keep, sizeof keep);
        }
    }
    return res;
}

double zh_fit_sh(int order, uint32_t lobes, const double *sh, int channels, double *coeffs)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER && lobes >= 1 && lobes <= BASIS_ZH_MAX_LOBES);
    double axes[BASIS_ZH_MAX_LOBES][3], cand[ZH_CANDIDATES][3], res = 0;
    for (uint32_t c = 0; c < ZH_CANDIDATES; c++) fibonacci_dir(c, ZH_CANDIDATES, cand[c]);
    for (uint32_t n = 1; n <= lobes; n++) {
        double best = INFINITY;
        uint32_t bc = 0;
        for (uint32_t c = 0; c < ZH_CANDIDATES; c++) {
            memcpy(axes[n - 1], cand[c], sizeof cand[c]);
            double r = zh_residual(order, n, (const double(*)[3])axes, sh, channels, NULL);
            if (r < best) best = r, bc = c;
        }
        memcpy(axes[n - 1], cand[bc], sizeof cand[bc]);
        res = best;
        for (int round = 0; round < 2; round++)
            for (uint32_t k = 0; k < n; k++) res = refine_axis(order, n, axes, k, sh, channels, res);
    }
    double *w = bn_xcalloc((size_t)lobes * order * channels, sizeof *w);
    res = zh_residual(order, lobes, (const double(*)[3])axes, sh, channels, w);
    uint32_t per = 3 + (uint32_t)order;
    for (uint32_t i = 0; i < lobes; i++)
        for (int ch = 0; ch < channels; ch++) {
            for (int c = 0; c < 3; c++) coeffs[((size_t)i * per + c) * channels + ch] = axes[i][c];
            for (int l = 0; l < order; l++)
                coeffs[((size_t)i * per + 3 + l) * channels + ch] = w[((size_t)i * order + l) * channels + ch];
        }
    free(w);
    return res;
}

void zh_to_sh(int order, uint32_t lobes, const double *coeffs, int channels, double *sh)
{
    uint32_t per = 3 + (uint32_t)order;
    double y[SH_MAX_COEFFS];
    memset(sh, 0, sizeof *sh * (size_t)order * order * channels);
    for (uint32_t i = 0; i < lobes; i++) {
        double a[3];
        for (int c = 0; c < 3; c++) a[c] = coeffs[((size_t)i * per + c) * channels];
        sh_eval_d(order, a, y);
        for (int l = 0; l < order; l++) {
            double s = sqrt(4 * M_PI / (2 * l + 1));
            for (int ch = 0; ch < channels; ch++) {
                double g = coeffs[((size_t)i * per + 3 + l) * channels + ch] * s;
                for (int m = 0; m < 2 * l + 1; m++) sh[(size_t)(l * l + m) * channels + ch] += g * y[l * l + m];
            }
        }
    }
}

static bn_result zh_init(basis *b)
{
    int order = b->desc.sh_order;
    uint32_t n = b->desc.terms;
    if (order < 1 || order > SH_MAX_ORDER) {
        log_error("%s: ZH order %d is out of range (1..%d)", b->desc.what, order, SH_MAX_ORDER);
        return BN_EINPUT;
    }
    if (n < 1 || n > BASIS_ZH_MAX_LOBES) {
        log_error("%s: %u ZH lobes is out of range (1..%u)", b->desc.what, n, BASIS_ZH_MAX_LOBES);
        return BN_EINPUT;
    }
    b->coeff_count = n * (3 + (uint32_t)order);
    b->support_sr = bn_xcalloc(b->coeff_count, sizeof *b->support_sr);
    b->linear_order = bn_xcalloc(b->coeff_count, sizeof *b->linear_order);
    for (uint32_t i = 0; i < b->coeff_count; i++) b->support_sr[i] = 4 * M_PI, b->linear_order[i] = i;
    return BN_OK;
}

static void zh_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    int order = b->desc.sh_order;
    double sh[SH_MAX_COEFFS * BASIS_MAX_CHANNELS];
    basis shb = *b; // the SH quadrature of sh.c on the same cube
    shb.ops = &basis_sh_ops, shb.coeff_count = (uint32_t)sh_count(order), shb.desc.kind = BASIS_SH;
    basis_sh_ops.project(&shb, role, field, channels, sh);
    zh_fit_sh(order, b->desc.terms, sh, channels, coeffs);
}

static void zh_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out)
{
    int order = b->desc.sh_order;
    uint32_t per = 3 + (uint32_t)order;
    for (int ch = 0; ch < channels; ch++) out[ch] = 0;
    for (uint32_t i = 0; i < b->desc.terms; i++) {
        const double *a = coeffs + (size_t)i * per * channels;
        double x = a[0] * dir[0] + a[channels] * dir[1] + a[2 * channels] * dir[2], p0 = 1, p1 = x;
        for (int l = 0; l < order; l++) {
            double pl = l == 0 ? p0 : p1;
            if (l >= 2) { // P_l = ((2l-1) x P_{l-1} - (l-1) P_{l-2}) / l
                pl = ((2 * l - 1) * x * p1 - (l - 1) * p0) / l;
                p0 = p1, p1 = pl;
            }
            double s = sqrt((2 * l + 1) / (4 * M_PI)) * pl;
            for (int ch = 0; ch < channels; ch++) out[ch] += s * a[(3 + l) * channels + ch];
        }
    }
}

static void zh_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    (void)role;
    double d[3];
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        zh_eval(b, coeffs, channels, d, field + (size_t)t * channels);
    }
}

static void zh_dot(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
                   double *out)
{
    int order = b->desc.sh_order, n = sh_count(order);
    double sl[SH_MAX_COEFFS * BASIS_MAX_CHANNELS], st[SH_MAX_COEFFS * BASIS_MAX_CHANNELS];
    zh_to_sh(order, b->desc.terms, light, channels, sl);
    zh_to_sh(order, b->desc.terms, transport, transport_channels, st);
    for (int ch = 0; ch < channels; ch++) {
        int tc = transport_channels == 1 ? 0 : ch;
        double acc = 0;
        for (int k = 0; k < n; k++) acc += sl[k * channels + ch] * st[k * transport_channels + tc];
        out[ch] = acc;
    }
}

static void zh_rotate(const basis *b, const double R[3][3], const double *in, int channels, double *out)
{
    uint32_t per = 3 + (uint32_t)b->desc.sh_order;
    memcpy(out, in, sizeof *out * b->coeff_count * channels);
    for (uint32_t i = 0; i < b->desc.terms; i++)
        for (int ch = 0; ch < channels; ch++) {
            const double *a = in + (size_t)i * per * channels + ch;
            for (int r = 0; r < 3; r++)
                out[((size_t)i * per + r) * channels + ch] = R[r][0] * a[0] + R[r][1] * a[channels] + R[r][2] * a[2 * channels];
        }
}

const basis_ops basis_zh_ops = {
    .name = "zh",
    .init = zh_init,
    .project = zh_project,
    .reconstruct = zh_reconstruct,
    .rotate = zh_rotate,
    .eval = zh_eval,
    .dot = zh_dot,
    .orthonormal = false,
    .selectable = false,
};
