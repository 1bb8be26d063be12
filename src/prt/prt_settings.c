// Bake settings, the stratified directions, the closed-form unshadowed transport, prt_data.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hash.h"
#include "core/util.h"
#include "prt/prt.h"
#include "prt/prt_adapt.h"

static const char *const transport_names[PRT_TRANSPORT_COUNT] = {"unshadowed", "shadowed", "interreflected", "glossy"};

const char *prt_transport_name(prt_transport t) { return (unsigned)t < PRT_TRANSPORT_COUNT ? transport_names[t] : "?"; }

bool prt_transport_parse(const char *s, prt_transport *out)
{
    for (int i = 0; i < PRT_TRANSPORT_COUNT; i++)
        if (s && !strcmp(s, transport_names[i])) {
            *out = (prt_transport)i;
            return true;
        }
    return false;
}

static const char *const subdiv_names[PRT_SUBDIV_COUNT] = {"uniform", "adaptive"};

const char *prt_subdiv_name(prt_subdiv m) { return (unsigned)m < PRT_SUBDIV_COUNT ? subdiv_names[m] : "?"; }

bool prt_subdiv_parse(const char *s, prt_subdiv *out)
{
    for (int i = 0; i < PRT_SUBDIV_COUNT; i++)
        if (s && !strcmp(s, subdiv_names[i])) {
            *out = (prt_subdiv)i;
            return true;
        }
    return false;
}

const char *prt_encoding_name(prt_encoding e) { return e == PRT_ENCODING_F16 ? "f16" : e == PRT_ENCODING_F32 ? "f32" : "?"; }

void prt_settings_default(prt_settings *s, prt_transport t)
{
    memset(s, 0, sizeof *s);
    s->order = PRT_DEFAULT_ORDER;
    s->transport = t;
    s->bounces = t == PRT_INTERREFLECTED ? PRT_DEFAULT_BOUNCES : 0;
    s->rays = PRT_DEFAULT_RAYS;
    s->max_edge_m = -1;
    s->max_vertices = PRT_DEFAULT_MAX_VERTICES;
    s->seed = 1;
    s->encoding = PRT_ENCODING_F32;
    s->subdiv = PRT_SUBDIV_UNIFORM;
    s->subdiv_error = PRT_ADAPT_DEFAULT_ERROR;
}

bn_result prt_settings_check(const prt_settings *s, const char *what)
{
    if ((unsigned)s->transport >= PRT_TRANSPORT_COUNT) {
        log_error("%s: unknown transport %d", what, (int)s->transport);
        return BN_EINPUT;
    }
    int max_order = s->transport == PRT_GLOSSY ? PRT_MAX_GLOSSY_ORDER : PRT_MAX_ORDER;
    if (s->order < 1 || s->order > max_order) {
        log_error("%s: order %d is out of range for %s transport (1 .. %d)", what, s->order, prt_transport_name(s->transport),
                  max_order);
        return BN_EINPUT;
    }
    if (s->transport == PRT_INTERREFLECTED && (s->bounces < 1 || s->bounces > PRT_MAX_BOUNCES)) {
        log_error("%s: interreflected transport needs 1 .. %d bounces, not %d", what, PRT_MAX_BOUNCES, s->bounces);
        return BN_EINPUT;
    }
    if (s->transport == PRT_GLOSSY && (s->bounces < 0 || s->bounces > PRT_MAX_BOUNCES)) {
        log_error("%s: glossy transport takes 0 .. %d bounces, not %d", what, PRT_MAX_BOUNCES, s->bounces);
        return BN_EINPUT;
    }
    if ((s->transport == PRT_UNSHADOWED || s->transport == PRT_SHADOWED) && s->bounces != 0) {
        log_error("%s: --bounces applies to interreflected and glossy transport, not %s", what, prt_transport_name(s->transport));
        return BN_EINPUT;
    }
    if (s->rays < 1 || s->rays > PRT_MAX_RAYS) {
        log_error("%s: %u rays per vertex is out of range (1 .. %u)", what, s->rays, PRT_MAX_RAYS);
        return BN_EINPUT;
    }
    if (!isfinite(s->max_edge_m)) {
        log_error("%s: the edge length must be finite", what);
        return BN_EINPUT;
    }
    if ((unsigned)s->subdiv >= PRT_SUBDIV_COUNT || (s->subdiv == PRT_SUBDIV_ADAPTIVE && !(s->subdiv_error > 0 && s->subdiv_error < 1e6f))) {
        log_error("%s: --subdiv-error %g: expected a relative transport difference > 0", what, (double)s->subdiv_error);
        return BN_EINPUT;
    }
    if ((unsigned)s->encoding >= PRT_ENCODING_COUNT) {
        log_error("%s: unknown encoding %d", what, (int)s->encoding);
        return BN_EINPUT;
    }
    return BN_OK;
}

bool prt_parse_edge(const char *s, float *out)
{
    double v;
    if (!s || !strcmp(s, "auto")) {
        *out = -1;
        return true;
    }
    if (!parse_float(s, 0, 1e6, &v)) return false;
    *out = (float)v;
    return true;
}

float prt_settings_edge_m(const prt_settings *s, const scene *sc)
{
    if (s->max_edge_m >= 0) return s->max_edge_m;
    double d2 = 0;
    for (int i = 0; i < 3; i++) {
        double e = (double)sc->bounds_max[i] - sc->bounds_min[i];
        if (e > 0) d2 += e * e;
    }
    return (float)(sqrt(d2) / (s->subdiv == PRT_SUBDIV_ADAPTIVE ? PRT_ADAPT_COARSE_FRACTION : PRT_AUTO_EDGE_FRACTION));
}

uint64_t prt_settings_key(const prt_settings *s)
{
    uint64_t h = HASH64_INIT;
    int32_t ints[4] = {(int32_t)s->transport, s->bounces, (int32_t)s->encoding, 0};
    h = hash64(h, ints, sizeof ints);
    h = hash64(h, &s->rays, sizeof s->rays);
    float e = s->max_edge_m < 0 ? -1.0f : s->max_edge_m;
    h = hash64(h, &e, sizeof e);
    h = hash64(h, &s->max_vertices, sizeof s->max_vertices);
    h = hash64_u64(h, s->seed);
    if (s->subdiv == PRT_SUBDIV_ADAPTIVE) {
        uint32_t m = (uint32_t)s->subdiv;
        h = hash64(h, &m, sizeof m);
        h = hash64(h, &s->subdiv_error, sizeof s->subdiv_error);
    }
    if (s->brdf_key) h = hash64_u64(h, s->brdf_key); // only when set: the other transports' keys stay as they were
    h = hash64_u64(h, PRT_CACHE_VERSION);
    return h;
}

void prt_strata(uint32_t rays, uint32_t *sx, uint32_t *sy)
{
    uint32_t best = 1;
    for (uint32_t d = 1; (uint64_t)d * d <= rays; d++)
        if (rays % d == 0) best = d;
    *sx = best;
    *sy = rays / best;
}

// Operation for operation as prt_common.glsl: jittered stratum -> concentric disk (Shirley & Chiu 1997, in the
// two-branch form of pbrt-v3 ConcentricSampleDisk) -> z = sqrt(1 - r^2) -> the Duff et al. frame of n.
vec3 prt_direction(uint64_t seed, uint32_t vertex, uint32_t s, uint32_t sx, uint32_t sy, vec3 n)
{
    uint32_t h[3] = {vertex, s, (uint32_t)seed ^ (uint32_t)(seed >> 32)};
    prt_pcg3d(h);
    float xi1 = (float)(h[0] >> 8) * (1.0f / 16777216.0f), xi2 = (float)(h[1] >> 8) * (1.0f / 16777216.0f);
    float u = ((float)(s % sx) + xi1) / (float)sx, v = ((float)(s / sx) + xi2) / (float)sy;
    float a = 2.0f * u - 1.0f, b = 2.0f * v - 1.0f;
    float r, phi;
    if (a == 0.0f && b == 0.0f) {
        r = 0.0f, phi = 0.0f;
    } else if (a * a > b * b) {
        r = a, phi = (float)(M_PI / 4) * (b / a);
    } else {
        r = b, phi = (float)(M_PI / 2) - (float)(M_PI / 4) * (a / b);
    }
    float dx = r * cosf(phi), dy = r * sinf(phi);
    float dz = sqrtf(fmaxf(0.0f, 1.0f - dx * dx - dy * dy));
    vec3 t, bt;
    v3_frame(n, &t, &bt);
    return v3(t.x * dx + bt.x * dy + n.x * dz, t.y * dx + bt.y * dy + n.y * dz, t.z * dx + bt.z * dy + n.z * dz);
}

void prt_unshadowed_analytic(int order, const double n[3], double *t)
{
    double y[SH_MAX_COEFFS];
    sh_eval_d(order, n, y);
    for (int l = 0; l < order; l++) {
        double a = sh_cosine_lobe_A(l) / M_PI;
        for (int m = -l; m <= l; m++) t[sh_index(l, m)] = a * y[sh_index(l, m)];
    }
}

bn_result prt_data_alloc(prt_data *d)
{
    size_t nv = d->mesh.vertex_count;
    d->diffuse = bn_try_alloc(nv * prt_diffuse_floats(d->settings.order, d->channels), sizeof(float), "PRT transport");
    if (!d->diffuse) return BN_EFAIL;
    memset(d->diffuse, 0, nv * prt_diffuse_floats(d->settings.order, d->channels) * sizeof(float));
    if (d->settings.transport == PRT_GLOSSY) {
        size_t n = nv * prt_glossy_floats(d->settings.order, d->channels);
        d->glossy = bn_try_alloc(n, sizeof(float), "PRT glossy transport");
        if (!d->glossy) {
            free(d->diffuse);
            d->diffuse = NULL;
            return BN_EFAIL;
        }
        memset(d->glossy, 0, n * sizeof(float));
    }
    return BN_OK;
}

void prt_data_free(prt_data *d)
{
    prt_mesh_free(&d->mesh);
    free(d->diffuse);
    free(d->glossy);
    memset(d, 0, sizeof *d);
}

size_t prt_data_bytes_per_vertex(const prt_settings *s)
{
    size_t f = prt_diffuse_floats(s->order, prt_channels(s));
    if (s->transport == PRT_GLOSSY) f += prt_glossy_floats(s->order, prt_channels(s));
    return f * (s->encoding == PRT_ENCODING_F16 ? 2 : 4);
}

void prt_data_truncate(prt_data *d, int order)
{
    int from = d->settings.order;
    if (order >= from) return;
    uint32_t ch = d->channels, nv = d->mesh.vertex_count;
    size_t nf = (size_t)from * from, nt = (size_t)order * order;
    // In place, front to back: every destination index is <= its source index.
    for (size_t v = 0; v < nv; v++)
        memmove(d->diffuse + v * nt * ch, d->diffuse + v * nf * ch, nt * ch * sizeof(float));
    if (d->glossy)
        for (size_t v = 0; v < nv; v++)
            for (size_t j = 0; j < nt; j++)
                memmove(d->glossy + ((v * nt + j) * nt) * ch, d->glossy + ((v * nf + j) * nf) * ch, nt * ch * sizeof(float));
    d->settings.order = order;
}
