// Sparse transport rows (basis.h): thresholding by dropped energy, per-row quantization, the relighting product.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"

typedef struct mag_entry {
    double mag;
    uint32_t index;
} mag_entry;

// Ascending magnitude; among equals the higher index first (it is dropped first).
static int by_mag_asc(const void *pa, const void *pb)
{
    const mag_entry *a = pa, *b = pb;
    if (a->mag != b->mag) return a->mag < b->mag ? -1 : 1;
    return a->index > b->index ? -1 : a->index < b->index;
}

bn_result basis_row_sparsify(const double *row, uint32_t coeff_count, double energy_drop, const char *what,
                             basis_sparse_row *out)
{
    memset(out, 0, sizeof *out);
    if (!(energy_drop >= 0 && energy_drop < 1)) {
        log_error("%s: dropped energy fraction %g is out of range [0, 1)", what, energy_drop);
        return BN_EINPUT;
    }
    double energy = 0;
    for (uint32_t i = 0; i < coeff_count; i++) {
        if (!isfinite(row[i])) {
            log_error("%s: transport coefficient %u is not finite", what, i);
            return BN_EINPUT;
        }
        energy += row[i] * row[i];
    }
    mag_entry *e = bn_try_alloc(coeff_count ? coeff_count : 1, sizeof *e, what);
    unsigned char *keep = bn_try_alloc(coeff_count ? coeff_count : 1, 1, what);
    if (!e || !keep) {
        free(e), free(keep);
        return BN_EFAIL;
    }
    for (uint32_t i = 0; i < coeff_count; i++) e[i] = (mag_entry){fabs(row[i]), i}, keep[i] = 1;
    qsort(e, coeff_count, sizeof *e, by_mag_asc);
    double dropped = 0, budget = energy_drop * energy;
    uint32_t count = coeff_count;
    for (uint32_t p = 0; p < coeff_count; p++) {
        double d = e[p].mag * e[p].mag;
        if (dropped + d > budget) break;
        dropped += d;
        keep[e[p].index] = 0;
        count--;
    }
    free(e);
    out->count = count;
    out->index = bn_try_alloc(count ? count : 1, sizeof *out->index, what);
    out->value = bn_try_alloc(count ? count : 1, sizeof *out->value, what);
    if (!out->index || !out->value) {
        free(keep);
        basis_row_finish(out);
        return BN_EFAIL;
    }
    uint32_t c = 0;
    for (uint32_t i = 0; i < coeff_count; i++)
        if (keep[i]) out->index[c] = i, out->value[c] = row[i], c++;
    free(keep);
    return BN_OK;
}

bn_result basis_row_quantize(basis_sparse_row *row, int bits, const char *what)
{
    if (bits != 8 && bits != 16) {
        log_error("%s: quantization to %d bits is not supported (8 or 16)", what, bits);
        return BN_EINPUT;
    }
    double s = 0;
    for (uint32_t e = 0; e < row->count; e++) s = fmax(s, fabs(row->value[e]));
    // Round the scale up to a float so that |value| / scale <= 1: no code clips, the half-step bound holds.
    float sf = (float)s;
    if ((double)sf < s) sf = nextafterf(sf, INFINITY);
    int16_t *code = bn_try_alloc(row->count ? row->count : 1, sizeof *code, what);
    if (!code) return BN_EFAIL;
    int qmax = basis_row_qmax(bits);
    for (uint32_t e = 0; e < row->count; e++) {
        long q = sf > 0 ? lround(row->value[e] * qmax / (double)sf) : 0;
        code[e] = (int16_t)(q > qmax ? qmax : q < -qmax ? -qmax : q);
    }
    free(row->code);
    row->code = code;
    row->bits = bits;
    row->scale = sf;
    return BN_OK;
}

void basis_row_finish(basis_sparse_row *row)
{
    free(row->index);
    free(row->value);
    free(row->code);
    memset(row, 0, sizeof *row);
}

uint64_t basis_row_bytes(const basis_sparse_row *row)
{
    uint64_t per = sizeof(uint32_t) + (row->bits ? (uint64_t)row->bits / 8 : sizeof(float));
    return 4 + (row->bits ? 4 : 0) + per * row->count; // count, scale, entries
}

void basis_row_dot(const basis_sparse_row *row, const double *light, int channels, double *out)
{
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    for (int ch = 0; ch < channels; ch++) {
        double acc = 0;
        if (row->bits) {
            for (uint32_t e = 0; e < row->count; e++) acc += row->code[e] * light[(size_t)row->index[e] * channels + ch];
            acc *= (double)row->scale / basis_row_qmax(row->bits);
        } else {
            for (uint32_t e = 0; e < row->count; e++) acc += row->value[e] * light[(size_t)row->index[e] * channels + ch];
        }
        out[ch] = acc;
    }
}

void basis_row_add_abs(const basis_sparse_row *row, double *sum)
{
    double step = row->bits ? (double)row->scale / basis_row_qmax(row->bits) : 0;
    for (uint32_t e = 0; e < row->count; e++) sum[row->index[e]] += row->bits ? fabs(row->code[e] * step) : fabs(row->value[e]);
}

void basis_row_quant_bound(const basis_sparse_row *row, const double *light, int channels, double *out)
{
    BN_CHECK(row->bits && channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    double half_step = (double)row->scale / (2.0 * basis_row_qmax(row->bits));
    for (int ch = 0; ch < channels; ch++) {
        double l1 = 0;
        for (uint32_t e = 0; e < row->count; e++) l1 += fabs(light[(size_t)row->index[e] * channels + ch]);
        out[ch] = half_step * l1;
    }
}
