// Piecewise constant through basis.h: the texels of a coarse cube of 6 n^2 texels (desc.terms = n; n = 1 is the
// "ambient cube" of production engines), the linear baseline the other bases must beat (docs/bases.md).
//
// The field's cube (R texels per face side) must be a multiple of n: coarse texel (X, Y) of face f covers the
// s x s fine texels, s = R / n, at (X s .. X s + s - 1, Y s .. Y s + s - 1). Its coefficient is the solid-angle-
// weighted mean of the field there, c_i = sum_{t in i} Omega_t f_t / Omega_i with Omega_i = sum_{t in i} Omega_t
// (both roles). This is the L2-optimal projection onto the span of the coarse texels' indicator functions, so
//   - a field constant on every coarse texel is reproduced exactly;
//   - the integral is preserved: sum_i Omega_i c_i = sum_t Omega_t f_t (energy conservation);
//   - the dot product is the Gram product with the diagonal Gram matrix G_ii = Omega_i:
//     basis_dot(c(L), c(T)) = sum_i Omega_i L_i T_i = int Lhat That dw exactly.
// Rotation is not exact (a rotated coarse texel is not a texel of the cube): basis_rotate refuses it.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"

typedef struct pc_impl {
    uint32_t n, s;   // coarse texels per face side; fine texels per coarse texel side
    double *omega;   // n^2 coarse solid angles (the same on every face)
} pc_impl;

static bn_result pc_init(basis *b)
{
    uint32_t n = b->desc.terms, r = b->cube_size;
    if (n < 1 || n > r || r % n) {
        log_error("%s: piecewise constant n = %u must divide the cube size %u (6 n^2 coefficients)", b->desc.what, n, r);
        return BN_EINPUT;
    }
    b->coeff_count = 6 * n * n;
    b->support_sr = bn_xcalloc(b->coeff_count, sizeof *b->support_sr);
    b->linear_order = bn_xcalloc(b->coeff_count, sizeof *b->linear_order);
    pc_impl *p = bn_xcalloc(1, sizeof *p);
    p->n = n, p->s = r / n;
    p->omega = bn_xcalloc((size_t)n * n, sizeof *p->omega);
    // Summed from the fine texels (not the coarse closed form): the projection divides by the same sum.
    for (uint32_t y = 0; y < r; y++)
        for (uint32_t x = 0; x < r; x++) p->omega[(y / p->s) * n + x / p->s] += cubemap_texel_solid_angle_sr(r, x, y);
    for (uint32_t i = 0; i < b->coeff_count; i++) {
        b->support_sr[i] = p->omega[i % (n * n)];
        b->linear_order[i] = i;
    }
    b->impl = p;
    return BN_OK;
}

static void pc_finish(basis *b)
{
    pc_impl *p = b->impl;
    if (p) free(p->omega);
    free(p);
    b->impl = NULL;
}

// Coarse index of fine texel t.
static uint32_t coarse_of(const basis *b, uint32_t t)
{
    const pc_impl *p = b->impl;
    uint32_t r = b->cube_size, rr = r * r, f = t / rr, x = t % rr % r, y = t % rr / r;
    return (f * p->n + y / p->s) * p->n + x / p->s;
}

// The moments m_i = sum_{t in i} Omega_t f_t (the indicator lobes); the coefficients divide by Omega_i.
static void pc_moments(const basis *b, const double *field, int channels, double *m)
{
    memset(m, 0, sizeof *m * b->coeff_count * channels);
    for (uint32_t t = 0; t < b->texel_count; t++) {
        uint32_t i = coarse_of(b, t);
        double w = basis_texel_sr(b, t);
        for (int ch = 0; ch < channels; ch++) m[(size_t)i * channels + ch] += w * field[(size_t)t * channels + ch];
    }
}

static void pc_from_moments(const basis *b, const double *m, int channels, double *coeffs)
{
    const pc_impl *p = b->impl;
    uint32_t nn = p->n * p->n;
    for (uint32_t i = 0; i < b->coeff_count; i++)
        for (int ch = 0; ch < channels; ch++) coeffs[(size_t)i * channels + ch] = m[(size_t)i * channels + ch] / p->omega[i % nn];
}

static void pc_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    (void)role;
    pc_moments(b, field, channels, coeffs);
    pc_from_moments(b, coeffs, channels, coeffs);
}

static void pc_lobe_table(const basis *b, float *lobes) { memset(lobes, 0, sizeof *lobes * 4 * b->coeff_count); }

static void pc_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    (void)role;
    for (uint32_t t = 0; t < b->texel_count; t++) {
        uint32_t i = coarse_of(b, t);
        for (int ch = 0; ch < channels; ch++) field[(size_t)t * channels + ch] = coeffs[(size_t)i * channels + ch];
    }
}

static void pc_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out)
{
    const pc_impl *p = b->impl;
    double s, t;
    int f = cubemap_face_st_d(dir, &s, &t);
    uint32_t x = (uint32_t)fmin(s * p->n, p->n - 1), y = (uint32_t)fmin(t * p->n, p->n - 1);
    uint32_t i = ((uint32_t)f * p->n + y) * p->n + x;
    for (int ch = 0; ch < channels; ch++) out[ch] = coeffs[(size_t)i * channels + ch];
}

static void pc_dot(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
                   double *out)
{
    const pc_impl *p = b->impl;
    uint32_t nn = p->n * p->n;
    for (int ch = 0; ch < channels; ch++) {
        int tc = transport_channels == 1 ? 0 : ch;
        double acc = 0;
        for (uint32_t i = 0; i < b->coeff_count; i++)
            acc += p->omega[i % nn] * light[(size_t)i * channels + ch] * transport[(size_t)i * transport_channels + tc];
        out[ch] = acc;
    }
}

const basis_ops basis_pc_ops = {
    .name = "pc",
    .init = pc_init,
    .project = pc_project,
    .reconstruct = pc_reconstruct,
    .eval = pc_eval,
    .dot = pc_dot,
    .finish = pc_finish,
    .moments = pc_moments,
    .from_moments = pc_from_moments,
    .lobe_table = pc_lobe_table,
    .orthonormal = false,
    .selectable = true,
};
