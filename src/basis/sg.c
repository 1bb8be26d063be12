// Spherical Gaussians through basis.h (docs/bases.md). K lobes G_k(w) = exp(lambda (mu_k . w - 1)):
//   centres  mu_k, k = 0 .. K-1, the Fibonacci sphere: z_k = 1 - (2k + 1)/K, phi_k = k pi (3 - sqrt 5)
//   sharpness lambda = K ln 2 / 2: a lobe falls to 1/2 at the angle theta_c of the spherical cap of area 4 pi / K
//            (cos theta_c = 1 - 2/K), the mean share of the sphere of one lobe, so neighbours overlap by about half
//   Gram     G_ij = int G_i G_j dw = 2 pi (e^(r - 2 lambda) - e^(-r - 2 lambda)) / r, r = lambda |mu_i + mu_j|
//            (4 pi e^(-2 lambda) at r = 0): the closed form, used by basis_dot; its condition number is
//            b->gram_condition (eigenvalues by Jacobi rotations)
//   fit      the L2 fit over the field's cube, min sum_t Omega_t (f_t - sum_k a_k G_k(w_t))^2: the normal equations
//            G^q a = c, c_k = sum_t Omega_t f_t G_k(w_t), G^q_ij = sum_t Omega_t G_i(w_t) G_j(w_t) (the Gram matrix
//            by the same quadrature, so that a field in the span is reproduced to rounding); BASIS_FIT_LS solves
//            them (Cholesky), BASIS_FIT_NNLS solves them with a >= 0 per channel (lsq_nnls_gram, Lawson-Hanson).
//            G^q - G (the quadrature's error) is what separates basis_dot from the texel sum of the product.
//   rotate   the rotated function sum_k a_k G(R mu_k, w) sampled at the texels and fitted again (not exact: the
//            rotated centres are not the basis's).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/lsq.h"
#include "basis/sg.h"

typedef struct sg_impl {
    uint32_t k;
    double lambda;
    double (*mu)[3];
    double *gram;   // closed form, K x K
    double *gram_q; // the cube quadrature, K x K
} sg_impl;

double sg_sharpness(uint32_t k) { return k * log(2.0) / 2; }

static bn_result sg_init(basis *b)
{
    uint32_t k = b->desc.terms;
    if (k < 1 || k > BASIS_SG_MAX_LOBES) {
        log_error("%s: %u SG lobes is out of range (1..%u)", b->desc.what, k, BASIS_SG_MAX_LOBES);
        return BN_EINPUT;
    }
    if (b->desc.fit != BASIS_FIT_LS && b->desc.fit != BASIS_FIT_NNLS) {
        log_error("%s: unknown SG fit %d", b->desc.what, (int)b->desc.fit);
        return BN_EINPUT;
    }
    b->coeff_count = k;
    b->support_sr = bn_xcalloc(k, sizeof *b->support_sr);
    b->linear_order = bn_xcalloc(k, sizeof *b->linear_order);
    sg_impl *s = bn_xcalloc(1, sizeof *s);
    s->k = k;
    s->lambda = sg_sharpness(k);
    s->mu = bn_xcalloc(k, sizeof *s->mu);
    for (uint32_t i = 0; i < k; i++) {
        double z = 1 - (2.0 * i + 1) / k, r = sqrt(fmax(0, 1 - z * z)), phi = i * M_PI * (3 - sqrt(5.0));
        s->mu[i][0] = r * cos(phi), s->mu[i][1] = z, s->mu[i][2] = r * sin(phi);
        b->support_sr[i] = 4 * M_PI, b->linear_order[i] = i;
    }
    s->gram = bn_xcalloc((size_t)k * k, sizeof *s->gram);
    for (uint32_t i = 0; i < k; i++)
        for (uint32_t j = 0; j < k; j++) {
            double m[3] = {s->mu[i][0] + s->mu[j][0], s->mu[i][1] + s->mu[j][1], s->mu[i][2] + s->mu[j][2]};
            double r = s->lambda * sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]), l2 = 2 * s->lambda;
            s->gram[i * k + j] = r < 1e-8 ? 4 * M_PI * exp(-l2) : 2 * M_PI * (exp(r - l2) - exp(-r - l2)) / r;
        }
    b->impl = s;
    return BN_OK;
}

// All lobes at one direction.
static void lobes_at(const sg_impl *s, const double (*mu)[3], const double d[3], double *v)
{
    for (uint32_t i = 0; i < s->k; i++) v[i] = exp(s->lambda * (mu[i][0] * d[0] + mu[i][1] * d[1] + mu[i][2] * d[2] - 1));
}

static bn_result sg_prepare(basis *b)
{
    sg_impl *s = b->impl;
    uint32_t k = s->k;
    s->gram_q = bn_xcalloc((size_t)k * k, sizeof *s->gram_q);
    double *v = bn_xcalloc(k, sizeof *v), d[3];
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        lobes_at(s, (const double(*)[3])s->mu, d, v);
        double w = basis_texel_sr(b, t);
        for (uint32_t i = 0; i < k; i++) {
            double wi = w * v[i];
            for (uint32_t j = 0; j <= i; j++) s->gram_q[i * k + j] += wi * v[j];
        }
    }
    for (uint32_t i = 0; i < k; i++)
        for (uint32_t j = 0; j < i; j++) s->gram_q[j * k + i] = s->gram_q[i * k + j];
    double *eig = bn_xcalloc(k, sizeof *eig);
    lsq_sym_eigen(s->gram, (int)k, eig);
    b->gram_condition = eig[0] > 0 ? eig[k - 1] / eig[0] : INFINITY;
    free(eig), free(v);
    return BN_OK;
}

static void sg_finish(basis *b)
{
    sg_impl *s = b->impl;
    if (s) free(s->mu), free(s->gram), free(s->gram_q);
    free(s);
    b->impl = NULL;
}

// c_k = sum_t Omega_t f_t G_k(w_t), channels interleaved (K x channels).
static void sg_rhs(const basis *b, const double *field, int channels, double *c)
{
    const sg_impl *s = b->impl;
    uint32_t k = s->k;
    double *v = bn_xcalloc(k, sizeof *v), d[3];
    memset(c, 0, sizeof *c * k * channels);
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        lobes_at(s, (const double(*)[3])s->mu, d, v);
        double w = basis_texel_sr(b, t);
        for (int ch = 0; ch < channels; ch++) {
            double f = w * field[(size_t)t * channels + ch];
            for (uint32_t i = 0; i < k; i++) c[i * channels + ch] += f * v[i];
        }
    }
    free(v);
}

void sg_normal_equations(const basis *b, const double *field, double *gram_q, double *c)
{
    const sg_impl *s = b->impl;
    memcpy(gram_q, s->gram_q, sizeof *gram_q * s->k * s->k);
    sg_rhs(b, field, 1, c);
}

// The fit of sg.c's header from the moments c (channels interleaved): the normal equations against the quadrature
// Gram matrix, by NNLS or Cholesky (ridge where singular).
static void sg_from_moments(const basis *b, const double *c, int channels, double *coeffs)
{
    const sg_impl *s = b->impl;
    uint32_t k = s->k;
    double *g = bn_xcalloc((size_t)k * k, sizeof *g), *rhs = bn_xcalloc(k, sizeof *rhs), *x = bn_xcalloc(k, sizeof *x);
    for (int ch = 0; ch < channels; ch++) {
        for (uint32_t i = 0; i < k; i++) rhs[i] = c[i * channels + ch];
        if (b->desc.fit == BASIS_FIT_NNLS) {
            lsq_nnls_gram(s->gram_q, rhs, (int)k, 0, x);
        } else {
            memcpy(g, s->gram_q, sizeof *g * k * k);
            memcpy(x, rhs, sizeof *x * k);
            if (!lsq_cholesky_solve(g, (int)k, x)) lsq_solve(s->gram_q, (int)k, (int)k, rhs, x); // singular: ridge
        }
        for (uint32_t i = 0; i < k; i++) coeffs[i * channels + ch] = x[i];
    }
    free(g), free(rhs), free(x);
}

static void sg_fit(const basis *b, const double *field, int channels, double *coeffs)
{
    const sg_impl *s = b->impl;
    double *c = bn_xcalloc((size_t)s->k * channels, sizeof *c);
    sg_rhs(b, field, channels, c);
    sg_from_moments(b, c, channels, coeffs);
    free(c);
}

static void sg_lobe_table(const basis *b, float *lobes)
{
    const sg_impl *s = b->impl;
    for (uint32_t i = 0; i < s->k; i++)
        for (int r = 0; r < 4; r++) lobes[4 * i + r] = (float)(r < 3 ? s->mu[i][r] : s->lambda);
}

static void sg_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    (void)role;
    sg_fit(b, field, channels, coeffs);
}

static void sg_eval_mu(const basis *b, const double (*mu)[3], const double *coeffs, int channels, const double dir[3],
                       double *out)
{
    const sg_impl *s = b->impl;
    for (int ch = 0; ch < channels; ch++) out[ch] = 0;
    for (uint32_t i = 0; i < s->k; i++) {
        double v = exp(s->lambda * (mu[i][0] * dir[0] + mu[i][1] * dir[1] + mu[i][2] * dir[2] - 1));
        for (int ch = 0; ch < channels; ch++) out[ch] += v * coeffs[i * channels + ch];
    }
}

static void sg_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out)
{
    const sg_impl *s = b->impl;
    sg_eval_mu(b, (const double(*)[3])s->mu, coeffs, channels, dir, out);
}

static void sg_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    (void)role;
    double d[3];
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        sg_eval(b, coeffs, channels, d, field + (size_t)t * channels);
    }
}

static void sg_dot(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
                   double *out)
{
    const sg_impl *s = b->impl;
    for (int ch = 0; ch < channels; ch++) {
        int tc = transport_channels == 1 ? 0 : ch;
        double acc = 0;
        for (uint32_t i = 0; i < s->k; i++) {
            double gi = 0;
            for (uint32_t j = 0; j < s->k; j++) gi += s->gram[i * s->k + j] * transport[(size_t)j * transport_channels + tc];
            acc += light[(size_t)i * channels + ch] * gi;
        }
        out[ch] = acc;
    }
}

static void sg_rotate(const basis *b, const double R[3][3], const double *in, int channels, double *out)
{
    const sg_impl *s = b->impl;
    double (*mu)[3] = bn_xcalloc(s->k, sizeof *mu), d[3];
    for (uint32_t i = 0; i < s->k; i++)
        for (int r = 0; r < 3; r++) mu[i][r] = R[r][0] * s->mu[i][0] + R[r][1] * s->mu[i][1] + R[r][2] * s->mu[i][2];
    double *field = bn_xcalloc((size_t)b->texel_count * channels, sizeof *field);
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        sg_eval_mu(b, (const double(*)[3])mu, in, channels, d, field + (size_t)t * channels);
    }
    sg_fit(b, field, channels, out);
    free(mu), free(field);
}

const basis_ops basis_sg_ops = {
    .name = "sg",
    .init = sg_init,
    .prepare = sg_prepare,
    .project = sg_project,
    .reconstruct = sg_reconstruct,
    .rotate = sg_rotate,
    .eval = sg_eval,
    .dot = sg_dot,
    .finish = sg_finish,
    .moments = sg_rhs,
    .from_moments = sg_from_moments,
    .lobe_table = sg_lobe_table,
    .orthonormal = false,
    .selectable = false,
};
