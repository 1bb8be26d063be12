// The basis interface (basis.h): validation, cube fields, dispatch, selection and the dot product.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"

#define BASIS_SH_MAX_CUBE 512u

static const basis_ops *ops_of(basis_kind kind)
{
    switch (kind) {
    case BASIS_SH: return &basis_sh_ops;
    case BASIS_HAAR: return &basis_haar_ops;
    case BASIS_ZH: return &basis_zh_ops;
    case BASIS_SG: return &basis_sg_ops;
    case BASIS_PC: return &basis_pc_ops;
    }
    return NULL;
}

bn_result basis_init(basis *b, const basis_desc *desc)
{
    memset(b, 0, sizeof *b);
    BN_CHECK(desc->what);
    const basis_ops *ops = ops_of(desc->kind);
    BN_CHECK(ops);
    if (desc->kind != BASIS_HAAR && (desc->cube_size < 1 || desc->cube_size > BASIS_SH_MAX_CUBE)) {
        log_error("%s: %s cube size %u is out of range (1..%u)", desc->what, desc->kind == BASIS_SH ? "SH" : ops->name,
                  desc->cube_size, BASIS_SH_MAX_CUBE);
        return BN_EINPUT;
    }
    b->ops = ops;
    b->desc = *desc;
    b->cube_size = desc->cube_size;
    bn_result res = ops->init(b); // validates the rest, fills coeff_count, support_sr, linear_order, always_kept
    if (res) {
        basis_finish(b);
        return res;
    }
    uint32_t r = b->cube_size;
    b->texel_count = 6 * r * r;
    b->texel_sr = bn_xcalloc((size_t)r * r, sizeof *b->texel_sr);
    for (uint32_t y = 0; y < r; y++)
        for (uint32_t x = 0; x < r; x++) b->texel_sr[y * r + x] = cubemap_texel_solid_angle_sr(r, x, y);
    b->gram_condition = 1;
    if (ops->prepare && (res = ops->prepare(b))) {
        basis_finish(b);
        return res;
    }
    return BN_OK;
}

void basis_finish(basis *b)
{
    if (b->ops && b->ops->finish) b->ops->finish(b);
    free(b->texel_sr);
    free(b->support_sr);
    free(b->linear_order);
    memset(b, 0, sizeof *b);
}

const char *basis_kind_name(basis_kind kind) { return ops_of(kind) ? ops_of(kind)->name : "?"; }

bool basis_kind_parse(const char *s, basis_kind *out)
{
    if (!strcmp(s, "sh")) *out = BASIS_SH;
    else if (!strcmp(s, "haar")) *out = BASIS_HAAR;
    else if (!strcmp(s, "zh")) *out = BASIS_ZH;
    else if (!strcmp(s, "sg")) *out = BASIS_SG;
    else if (!strcmp(s, "pc")) *out = BASIS_PC;
    else return false;
    return true;
}

static const char *const select_names[] = {"linear", "magnitude", "area", "transport"};

const char *basis_select_name(basis_select_rule rule)
{
    return (unsigned)rule < 4 ? select_names[rule] : "?";
}

bool basis_select_parse(const char *s, basis_select_rule *out)
{
    for (int i = 0; i < 4; i++)
        if (!strcmp(s, select_names[i])) return *out = (basis_select_rule)i, true;
    return false;
}

// ---- fields -----------------------------------------------------------------------------------------------------

void basis_texel_dir(const basis *b, uint32_t t, double dir[3])
{
    uint32_t r = b->cube_size, rr = r * r;
    cubemap_texel_dir_d(r, (int)(t / rr), t % rr % r, t % rr / r, dir);
}

double basis_texel_sr(const basis *b, uint32_t t) { return b->texel_sr[t % (b->cube_size * b->cube_size)]; }

bn_result basis_field_from_cubemap(const basis *b, const cubemap *c, const char *what, double *field)
{
    uint32_t r = b->cube_size;
    if (c->size != r) {
        log_error("%s: cube map has %u texels per face side, the %s basis needs %u", what, c->size, b->ops->name, r);
        return BN_EINPUT;
    }
    for (uint32_t f = 0; f < 6; f++) {
        for (uint32_t y = 0; y < r; y++) {
            for (uint32_t x = 0; x < r; x++) {
                const float *p = cubemap_at(c, (int)f, x, y);
                if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) {
                    log_error("%s: texel (%u, %u) of cube face %u is not finite", what, x, y, f);
                    return BN_EINPUT;
                }
                double *o = field + 3 * (size_t)((f * r + y) * r + x);
                o[0] = p[0], o[1] = p[1], o[2] = p[2];
            }
        }
    }
    return BN_OK;
}

bn_result basis_field_from_latlong(const basis *b, const image *ll, const char *what, double *field)
{
    for (uint64_t i = 0; i < (uint64_t)ll->width * ll->height; i++) {
        const float *p = ll->px + 4 * i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) {
            log_error("%s: texel (%llu, %llu) is not finite", what, (unsigned long long)(i % ll->width),
                      (unsigned long long)(i / ll->width));
            return BN_EINPUT;
        }
    }
    cubemap c;
    bn_result res = cubemap_from_latlong(ll, b->cube_size, &c);
    if (res) return res;
    res = basis_field_from_cubemap(b, &c, what, field);
    cubemap_free(&c);
    return res;
}

// ---- operations ---------------------------------------------------------------------------------------------------

void basis_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    b->ops->project(b, role, field, channels, coeffs);
}

void basis_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    b->ops->reconstruct(b, role, coeffs, channels, field);
}

void basis_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out)
{
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    if (b->ops->eval) {
        b->ops->eval(b, coeffs, channels, dir, out);
        return;
    }
    double s, t;
    uint32_t r = b->cube_size;
    int f = cubemap_face_st_d(dir, &s, &t);
    uint32_t x = (uint32_t)fmin(s * r, r - 1), y = (uint32_t)fmin(t * r, r - 1);
    double *field = bn_xcalloc((size_t)b->texel_count * channels, sizeof *field);
    basis_reconstruct(b, BASIS_LIGHT, coeffs, channels, field);
    for (int ch = 0; ch < channels; ch++) out[ch] = field[(size_t)((f * r + y) * r + x) * channels + ch];
    free(field);
}

uint64_t basis_bytes(const basis *b, int channels)
{
    uint64_t ch = (uint64_t)channels;
    switch (b->desc.kind) {
    case BASIS_ZH: return (uint64_t)b->desc.terms * (8 + 4 * (uint64_t)b->desc.sh_order * ch);
    default: return (uint64_t)b->coeff_count * 4 * ch;
    }
}

typedef struct scored {
    double score;
    uint32_t pos; // position in linear_order
} scored;

static int by_score_desc(const void *pa, const void *pb)
{
    const scored *a = pa, *b = pb;
    if (a->score != b->score) return a->score > b->score ? -1 : 1;
    return a->pos < b->pos ? -1 : a->pos > b->pos;
}

bn_result basis_select(const basis *b, basis_select_rule rule, uint32_t k, const double *weights, double *coeffs,
                       int channels, uint32_t *kept, const char *what)
{
    return basis_select_coherent(b, rule, k, weights, coeffs, channels, NULL, 0, kept, what);
}

bn_result basis_select_coherent(const basis *b, basis_select_rule rule, uint32_t k, const double *weights, double *coeffs,
                                int channels, const unsigned char *prev, double hysteresis, uint32_t *kept, const char *what)
{
    BN_CHECK(hysteresis >= 0 && isfinite(hysteresis));
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS && (unsigned)rule < 4);
    uint32_t n = b->coeff_count, lo = b->always_kept > 1 ? b->always_kept : 1;
    if (!b->ops->selectable) {
        log_error("%s: the %s basis has no K-term selection: its lobe count is its term count", what, b->ops->name);
        return BN_EINPUT;
    }
    if (k < lo || k > n) {
        log_error("%s: %u terms is out of range for the %s basis (%u..%u)", what, k, b->ops->name, lo, n);
        return BN_EINPUT;
    }
    if (rule == BASIS_SELECT_TRANSPORT) {
        if (!weights) {
            log_error("%s: transport-weighted selection needs the transport summary", what);
            return BN_EINPUT;
        }
        for (uint32_t i = 0; i < n; i++) {
            if (!(weights[i] >= 0) || !isfinite(weights[i])) {
                log_error("%s: transport weight %u is %g (must be finite and >= 0)", what, i, weights[i]);
                return BN_EINPUT;
            }
        }
    }
    uint32_t rest = n - b->always_kept;
    scored *s = bn_try_alloc(rest ? rest : 1, sizeof *s, what);
    unsigned char *keep = bn_try_alloc(n, 1, what);
    if (!s || !keep) {
        free(s), free(keep);
        return BN_EFAIL;
    }
    memset(keep, 0, n);
    for (uint32_t p = 0; p < rest; p++) {
        uint32_t pos = b->always_kept + p, i = b->linear_order[pos];
        double m2 = 0;
        for (int ch = 0; ch < channels; ch++) m2 += coeffs[(size_t)i * channels + ch] * coeffs[(size_t)i * channels + ch];
        double m = sqrt(m2), score = 0;
        switch (rule) {
        case BASIS_SELECT_LINEAR: score = 0; break; // ties everywhere: coarse-to-fine order decides
        case BASIS_SELECT_MAGNITUDE: score = m; break;
        case BASIS_SELECT_AREA: score = m * b->support_sr[i]; break;
        case BASIS_SELECT_TRANSPORT: score = m * weights[i]; break;
        }
        if (prev && prev[i]) score *= 1 + hysteresis;
        s[p] = (scored){score, pos};
    }
    qsort(s, rest, sizeof *s, by_score_desc);
    for (uint32_t p = 0; p < b->always_kept; p++) keep[b->linear_order[p]] = 1;
    for (uint32_t p = 0; p < k - b->always_kept; p++) keep[b->linear_order[s[p].pos]] = 1;
    uint32_t c = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (keep[i]) {
            if (kept) kept[c] = i;
            c++;
        } else {
            for (int ch = 0; ch < channels; ch++) coeffs[(size_t)i * channels + ch] = 0;
        }
    }
    BN_CHECK(c == k);
    free(s), free(keep);
    return BN_OK;
}

void basis_dot(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
               double *out)
{
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    BN_CHECK(transport_channels == 1 || transport_channels == channels);
    if (!b->ops->orthonormal) {
        b->ops->dot(b, light, channels, transport, transport_channels, out);
        return;
    }
    for (int ch = 0; ch < channels; ch++) {
        double acc = 0;
        int tc = transport_channels == 1 ? 0 : ch;
        for (uint32_t i = 0; i < b->coeff_count; i++)
            acc += light[(size_t)i * channels + ch] * transport[(size_t)i * transport_channels + tc];
        out[ch] = acc;
    }
}

bn_result basis_rotate(const basis *b, const double R[3][3], const double *in, int channels, double *out,
                       const char *what)
{
    BN_CHECK(channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    if (!b->ops->rotate) {
        log_error("%s: the %s basis cannot rotate its coefficients; rotate the map and project it again", what,
                  b->ops->name);
        return BN_EINPUT;
    }
    b->ops->rotate(b, R, in, channels, out);
    return BN_OK;
}

bool basis_has_moments(const basis *b) { return b->ops->moments != NULL; }

void basis_moments(const basis *b, const double *field, int channels, double *moments)
{
    BN_CHECK(basis_has_moments(b) && channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    b->ops->moments(b, field, channels, moments);
}

void basis_from_moments(const basis *b, const double *moments, int channels, double *coeffs)
{
    BN_CHECK(basis_has_moments(b) && channels >= 1 && channels <= BASIS_MAX_CHANNELS);
    b->ops->from_moments(b, moments, channels, coeffs);
}

void basis_lobe_table(const basis *b, float *lobes)
{
    BN_CHECK(basis_has_moments(b));
    b->ops->lobe_table(b, lobes);
}
