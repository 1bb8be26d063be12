// One basis at one term count applied to a lighting field (approx.h).
#include <math.h>

#include "basis/approx.h"
#include "sh/sh.h"

bn_result basis_approx_desc(const basis_approx_spec *s, uint32_t cube_size, const char *what, basis_desc *out,
                            uint32_t *select_k)
{
    *out = (basis_desc){.kind = s->kind, .cube_size = cube_size, .what = what, .fit = s->fit};
    *select_k = 0;
    uint32_t k = s->terms;
    switch (s->kind) {
    case BASIS_SH: {
        uint32_t l = (uint32_t)lround(sqrt((double)k));
        if (k < 1 || l * l != k || l > SH_MAX_ORDER) {
            log_error("%s: SH takes a square number of terms L^2, L = 1..%d (got %u)", what, SH_MAX_ORDER, k);
            return BN_EINPUT;
        }
        out->sh_order = (int)l;
        return BN_OK;
    }
    case BASIS_HAAR:
        if (k < 6 || (uint64_t)k > 6ull * cube_size * cube_size) {
            log_error("%s: Haar keeps 6..%llu terms of the cube of %u (got %u)", what,
                      6ull * cube_size * cube_size, cube_size, k);
            return BN_EINPUT;
        }
        *select_k = k;
        return BN_OK;
    case BASIS_ZH: out->sh_order = s->order, out->terms = k; return BN_OK;
    case BASIS_SG: out->terms = k; return BN_OK;
    case BASIS_PC: {
        uint32_t n = (uint32_t)lround(sqrt(k / 6.0));
        if (k < 6 || 6 * n * n != k) {
            log_error("%s: piecewise constant takes 6 n^2 terms (6, 24, 96, 384, ...; got %u)", what, k);
            return BN_EINPUT;
        }
        out->terms = n;
        return BN_OK;
    }
    }
    log_error("%s: unknown basis", what);
    return BN_EINPUT;
}

uint64_t basis_approx_bytes(const basis *b, uint32_t select_k, int channels)
{
    if (b->desc.kind == BASIS_HAAR && select_k) return (uint64_t)select_k * (4 + 4 * (uint64_t)channels);
    return basis_bytes(b, channels);
}

bn_result basis_approx_apply(const basis *b, uint32_t select_k, const double *field, int channels, double *coeffs,
                             double *recon)
{
    basis_project(b, BASIS_LIGHT, field, channels, coeffs);
    if (select_k && select_k < b->coeff_count) {
        bn_result r = basis_select(b, BASIS_SELECT_MAGNITUDE, select_k, NULL, coeffs, channels, NULL, b->desc.what);
        if (r) return r;
    }
    basis_reconstruct(b, BASIS_LIGHT, coeffs, channels, recon);
    return BN_OK;
}

void basis_field_error_of(const basis *b, const double *field, const double *recon, int channels, basis_field_error *out)
{
    double num = 0, den = 0, neg = 0, mn = INFINITY;
    for (uint32_t t = 0; t < b->texel_count; t++) {
        double w = basis_texel_sr(b, t);
        bool negative = false;
        for (int ch = 0; ch < channels; ch++) {
            double f = field[(size_t)t * channels + ch], r = recon[(size_t)t * channels + ch];
            num += w * (r - f) * (r - f), den += w * f * f;
            mn = fmin(mn, r);
            negative |= r < 0;
        }
        if (negative) neg += w;
    }
    out->rel_l2 = den > 0 ? sqrt(num / den) : sqrt(num);
    out->min_value = mn;
    out->negative_fraction = neg / (4 * M_PI);
}
