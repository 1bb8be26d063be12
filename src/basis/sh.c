// Spherical harmonics through basis.h: an adapter over src/sh (sh.h conventions, index l(l+1)+m), with the
// projection as the cube-texel quadrature c_k = sum_t Omega_t f_t Y_k(w_t) (both roles: SH coefficients are
// integrals, so the measure goes on both sides) and the rotation of sh_rotate.c.
#include <math.h>
#include <string.h>

#include "basis/basis.h"
#include "sh/sh.h"

static bn_result sh_basis_init(basis *b)
{
    int order = b->desc.sh_order;
    if (order < 1 || order > SH_MAX_ORDER) {
        log_error("%s: SH order %d is out of range (1..%d)", b->desc.what, order, SH_MAX_ORDER);
        return BN_EINPUT;
    }
    b->coeff_count = (uint32_t)sh_count(order);
    b->support_sr = bn_xcalloc(b->coeff_count, sizeof *b->support_sr);
    b->linear_order = bn_xcalloc(b->coeff_count, sizeof *b->linear_order);
    for (uint32_t i = 0; i < b->coeff_count; i++) {
        b->support_sr[i] = 4.0 * M_PI; // every Y_lm is non-zero almost everywhere
        b->linear_order[i] = i;        // band by band
    }
    b->always_kept = 0;
    return BN_OK;
}

static void sh_basis_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    (void)role;
    uint32_t n = b->coeff_count;
    double y[SH_MAX_COEFFS], d[3];
    memset(coeffs, 0, sizeof *coeffs * n * channels);
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        sh_eval_d(b->desc.sh_order, d, y);
        double w = basis_texel_sr(b, t);
        for (int ch = 0; ch < channels; ch++) {
            double v = field[(size_t)t * channels + ch] * w;
            for (uint32_t k = 0; k < n; k++) coeffs[k * channels + ch] += y[k] * v;
        }
    }
}

static void sh_basis_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    (void)role;
    double y[SH_MAX_COEFFS], d[3];
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        sh_eval_d(b->desc.sh_order, d, y);
        for (int ch = 0; ch < channels; ch++) {
            double acc = 0;
            for (uint32_t k = 0; k < b->coeff_count; k++) acc += coeffs[k * channels + ch] * y[k];
            field[(size_t)t * channels + ch] = acc;
        }
    }
}

static void sh_basis_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out)
{
    double y[SH_MAX_COEFFS];
    sh_eval_d(b->desc.sh_order, dir, y);
    for (int ch = 0; ch < channels; ch++) {
        double acc = 0;
        for (uint32_t k = 0; k < b->coeff_count; k++) acc += coeffs[k * channels + ch] * y[k];
        out[ch] = acc;
    }
}

static void sh_basis_rotate(const basis *b, const double R[3][3], const double *in, int channels, double *out)
{
    sh_rotation rot;
    sh_rotation_init(&rot, b->desc.sh_order, R);
    sh_coeffs c;
    sh_coeffs_zero(&c, b->desc.sh_order);
    for (uint32_t k = 0; k < b->coeff_count; k++)
        for (int ch = 0; ch < channels; ch++) c.c[k][ch] = in[k * channels + ch];
    sh_rotation_apply(&rot, &c, &c);
    for (uint32_t k = 0; k < b->coeff_count; k++)
        for (int ch = 0; ch < channels; ch++) out[k * channels + ch] = c.c[k][ch];
}

const basis_ops basis_sh_ops = {
    .name = "sh",
    .init = sh_basis_init,
    .project = sh_basis_project,
    .reconstruct = sh_basis_reconstruct,
    .rotate = sh_basis_rotate,
    .eval = sh_basis_eval,
    .orthonormal = true,
    .selectable = true,
};
