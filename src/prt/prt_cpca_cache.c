// The CPCA cache (prt_cpca_cache.h; docs/prt-cpca.md "The CPCA cache").
#include "prt/prt_cpca_cache.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hash.h"
#include "core/util.h"
#include "prt/prt_file.h"
#include "prt/prt_part.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the CPCA cache reader and writer assume a little-endian host"
#endif

static const char MAGIC[8] = {'B', 'N', 'C', 'P', 'C', 'A', 0, '\n'};
#define MAX_VERTICES (1u << 28)
#define MAX_CLUSTERS (1u << 24)
#define MAX_DIM (1u << 20)

typedef struct file_header {
    char magic[8];
    uint32_t version, header_bytes;
    uint32_t algorithm, clusters, vectors, refine;
    uint32_t rows, terms, channels, vertex_count;
    int32_t order, transport;
    uint64_t scene_hash, source_key, mesh_hash, input_hash;
    uint64_t mean_bytes, basis_bytes, cluster_bytes, weight_bytes, data_bytes;
    double sq_error, sq_norm, make_s;
    uint32_t lloyd_rounds, refine_rounds;
    uint32_t data_crc, header_crc;
    uint8_t reserved[88];
} file_header;
_Static_assert(sizeof(file_header) == PRT_CPCA_CACHE_HEADER_BYTES, "cpca cache header size");
_Static_assert(offsetof(file_header, algorithm) == PRT_CPCA_CACHE_OFFSET_ALGORITHM, "algorithm offset");
_Static_assert(offsetof(file_header, header_crc) == PRT_CPCA_CACHE_OFFSET_HEADER_CRC, "header_crc offset");

uint64_t prt_cpca_cache_input_hash(const float *x, uint32_t count, uint32_t dim)
{
    size_t n = (size_t)count * dim;
    return hash64(hash64_u64(hash64_u64(HASH64_INIT, count), dim), x, n * sizeof *x);
}

static void header_of(const prt_cpca_cache_key *k, file_header *h)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, MAGIC, 8);
    h->version = PRT_CPCA_CACHE_VERSION, h->header_bytes = sizeof *h, h->algorithm = PRT_CPCA_ALGORITHM;
    h->clusters = k->clusters, h->vectors = k->vectors, h->refine = k->refine;
    h->rows = k->layout.rows, h->terms = k->layout.terms, h->channels = k->layout.channels, h->vertex_count = k->vertex_count;
    h->order = k->order, h->transport = (int32_t)k->transport;
    h->scene_hash = k->scene_hash, h->source_key = k->source_key, h->mesh_hash = k->mesh_hash, h->input_hash = k->input_hash;
    uint64_t dim = (uint64_t)k->layout.rows * k->layout.terms * k->layout.channels;
    h->mean_bytes = prt_pad8((uint64_t)k->clusters * dim * 4);
    h->basis_bytes = prt_pad8((uint64_t)k->clusters * k->vectors * dim * 4);
    h->cluster_bytes = prt_pad8((uint64_t)k->vertex_count * 4);
    h->weight_bytes = prt_pad8((uint64_t)k->vertex_count * k->vectors * 4);
    h->data_bytes = h->mean_bytes + h->basis_bytes + h->cluster_bytes + h->weight_bytes;
}

static void emit_cpca(prt_emitter *e, const void *ctx)
{
    const prt_cpca *c = ctx;
    prt_emit_padded(e, c->mean, (uint64_t)c->clusters * c->dim * 4);
    prt_emit_padded(e, c->basis, (uint64_t)c->clusters * c->vectors * c->dim * 4);
    prt_emit_padded(e, c->cluster, (uint64_t)c->count * 4);
    prt_emit_padded(e, c->weights, (uint64_t)c->count * c->vectors * 4);
}

bn_result prt_cpca_cache_write(const char *path, const prt_cpca_cache_key *k, const prt_cpca *c, double make_s, bool overwrite)
{
    BN_CHECK(c->clusters == k->clusters && c->vectors == k->vectors && c->count == k->vertex_count && c->dim == prt_cpca_dim(&k->layout));
    file_header h;
    header_of(k, &h);
    h.sq_error = c->sq_error, h.sq_norm = c->sq_norm;
    h.lloyd_rounds = c->lloyd_rounds, h.refine_rounds = c->refine_rounds;
    h.make_s = prt_reproducible() ? 0 : make_s; // informative: SOURCE_DATE_EPOCH leaves it out (docs/scale.md)
    return prt_file_write(path, overwrite, &h, sizeof h, offsetof(file_header, data_crc), offsetof(file_header, header_crc), emit_cpca, c);
}

static bool finite_floats(const uint8_t *p, uint64_t n, uint64_t *at)
{
    for (uint64_t i = 0; i < n; i++) {
        float f;
        memcpy(&f, p + 4 * i, 4);
        if (!isfinite(f)) return *at = i, false;
    }
    return true;
}

// The header's own consistency: magic, version, header CRC, counts in range, section sizes that follow from them.
static prt_cache_status check_header(const uint8_t *bytes, size_t size, file_header *h, char *why, size_t cap)
{
    if (size < sizeof *h) return prt_say(why, cap, "%zu bytes: too short for a cpca cache", size), PRT_CACHE_CORRUPT;
    memcpy(h, bytes, sizeof *h);
    if (memcmp(h->magic, MAGIC, 8)) return prt_say(why, cap, "not a bounce cpca cache (bad magic)"), PRT_CACHE_CORRUPT;
    if (h->version != PRT_CPCA_CACHE_VERSION) {
        prt_say(why, cap, "cpca cache format version %u, this bounce reads version %u", h->version, PRT_CPCA_CACHE_VERSION);
        return PRT_CACHE_CORRUPT;
    }
    uint32_t stored = h->header_crc;
    h->header_crc = 0;
    bool crc_ok = h->header_bytes == sizeof *h && crc32_bytes(0, h, sizeof *h) == stored;
    h->header_crc = stored;
    if (!crc_ok) return prt_say(why, cap, "header checksum mismatch"), PRT_CACHE_CORRUPT;
    uint64_t dim = (uint64_t)h->rows * h->terms * h->channels;
    if (h->clusters < 1 || h->clusters > MAX_CLUSTERS || h->vertex_count < 1 || h->vertex_count > MAX_VERTICES || h->clusters > h->vertex_count ||
        dim < 1 || dim > MAX_DIM || h->vectors > dim || h->vectors > PRT_CPCA_MAX_VECTORS || (h->channels != 1 && h->channels != 3) ||
        h->order < 1 || h->order > PRT_MAX_ORDER || h->terms != (uint32_t)(h->order * h->order) ||
        (h->rows != 1 && h->rows != 1 + h->terms) || h->transport < 0 || h->transport >= PRT_TRANSPORT_COUNT) {
        prt_say(why, cap, "header fields out of range (%u clusters, %u vectors, %u x %u x %u, order %d)", h->clusters, h->vectors, h->rows,
                h->terms, h->channels, h->order);
        return PRT_CACHE_CORRUPT;
    }
    file_header w;
    header_of(&(prt_cpca_cache_key){.clusters = h->clusters, .vectors = h->vectors, .layout = {h->rows, h->terms, h->channels},
                                    .vertex_count = h->vertex_count},
              &w);
    if (h->mean_bytes != w.mean_bytes || h->basis_bytes != w.basis_bytes || h->cluster_bytes != w.cluster_bytes ||
        h->weight_bytes != w.weight_bytes || h->data_bytes != w.data_bytes)
        return prt_say(why, cap, "section sizes do not match the counts"), PRT_CACHE_CORRUPT;
    if ((uint64_t)size != sizeof *h + h->data_bytes) {
        prt_say(why, cap, "%zu bytes, the header says %llu (%s)", size, (unsigned long long)(sizeof *h + h->data_bytes),
                (uint64_t)size < sizeof *h + h->data_bytes ? "truncated" : "trailing data");
        return PRT_CACHE_CORRUPT;
    }
    return PRT_CACHE_OK;
}

// The whole file: the header, the data CRC, the values (finite floats, cluster indices below C, finite errors).
static prt_cache_status check_file(const uint8_t *bytes, size_t size, file_header *h, char *why, size_t cap)
{
    prt_cache_status st = check_header(bytes, size, h, why, cap);
    if (st != PRT_CACHE_OK) return st;
    const uint8_t *p = bytes + sizeof *h;
    if (crc32_bytes(0, p, (size_t)h->data_bytes) != h->data_crc) return prt_say(why, cap, "data checksum mismatch"), PRT_CACHE_CORRUPT;
    uint64_t dim = (uint64_t)h->rows * h->terms * h->channels, at = 0;
    if (!finite_floats(p, h->clusters * dim, &at)) return prt_say(why, cap, "non-finite mean value %llu", (unsigned long long)at), PRT_CACHE_CORRUPT;
    p += h->mean_bytes;
    if (!finite_floats(p, (uint64_t)h->clusters * h->vectors * dim, &at))
        return prt_say(why, cap, "non-finite basis value %llu", (unsigned long long)at), PRT_CACHE_CORRUPT;
    p += h->basis_bytes;
    for (uint32_t v = 0; v < h->vertex_count; v++) {
        uint32_t c;
        memcpy(&c, p + 4 * (size_t)v, 4);
        if (c >= h->clusters) return prt_say(why, cap, "vertex %u: cluster index %u of %u", v, c, h->clusters), PRT_CACHE_CORRUPT;
    }
    p += h->cluster_bytes;
    if (!finite_floats(p, (uint64_t)h->vertex_count * h->vectors, &at))
        return prt_say(why, cap, "non-finite weight %llu", (unsigned long long)at), PRT_CACHE_CORRUPT;
    if (!isfinite(h->sq_error) || !isfinite(h->sq_norm) || h->sq_error < 0 || h->sq_norm < 0)
        return prt_say(why, cap, "non-finite or negative error"), PRT_CACHE_CORRUPT;
    return PRT_CACHE_OK;
}

// The first key field where h differs from want, NULL when none does.
static const char *differs(const file_header *h, const prt_cpca_cache_key *want, char *buf, size_t cap)
{
    file_header w;
    header_of(want, &w);
#define FIELD(f, fmt, cast)                                                                                                        \
    if (h->f != w.f) return snprintf(buf, cap, #f " " fmt " (wanted " fmt ")", (cast)h->f, (cast)w.f), buf;
    FIELD(scene_hash, "%016llx", unsigned long long)
    FIELD(algorithm, "%u", unsigned)
    FIELD(transport, "%d", int)
    FIELD(order, "%d", int)
    FIELD(rows, "%u", unsigned)
    FIELD(terms, "%u", unsigned)
    FIELD(channels, "%u", unsigned)
    FIELD(clusters, "%u", unsigned)
    FIELD(vectors, "%u", unsigned)
    FIELD(refine, "%u", unsigned)
    FIELD(source_key, "%016llx", unsigned long long)
    FIELD(vertex_count, "%u", unsigned)
    FIELD(mesh_hash, "%016llx", unsigned long long)
    FIELD(input_hash, "%016llx", unsigned long long)
#undef FIELD
    return NULL;
}

// The checked file's arrays into out (the allocation sizes prt_cpca_build makes: n' = 0 keeps one float).
static bool unpack(const uint8_t *bytes, const file_header *h, prt_cpca *out)
{
    const uint32_t C = h->clusters, nv = h->vectors, n = h->vertex_count, d = h->rows * h->terms * h->channels;
    *out = (prt_cpca){.count = n, .dim = d, .clusters = C, .vectors = nv, .sq_error = h->sq_error, .sq_norm = h->sq_norm,
                      .lloyd_rounds = h->lloyd_rounds, .refine_rounds = h->refine_rounds};
    out->mean = bn_try_alloc((size_t)C * d, sizeof *out->mean, "cpca means");
    out->basis = bn_try_alloc((size_t)C * d * (nv ? nv : 1), sizeof *out->basis, "cpca basis");
    out->cluster = bn_try_alloc(n, sizeof *out->cluster, "cpca clusters");
    out->weights = bn_try_alloc((size_t)n * (nv ? nv : 1), sizeof *out->weights, "cpca weights");
    if (!out->mean || !out->basis || !out->cluster || !out->weights) return prt_cpca_free(out), false;
    const uint8_t *p = bytes + sizeof *h;
    memcpy(out->mean, p, (size_t)C * d * 4);
    memcpy(out->basis, p += h->mean_bytes, (size_t)C * nv * d * 4);
    memcpy(out->cluster, p += h->basis_bytes, (size_t)n * 4);
    memcpy(out->weights, p + h->cluster_bytes, (size_t)n * nv * 4);
    return true;
}

prt_cache_status prt_cpca_cache_read(const char *path, const prt_cpca_cache_key *want, prt_cpca *out, double *make_s, char *why,
                                     size_t cap)
{
    memset(out, 0, sizeof *out);
    uint8_t *bytes;
    size_t size = 0;
    prt_cache_status st = prt_file_read_all(path, &bytes, &size, why, cap);
    if (st != PRT_CACHE_OK) return st;
    file_header h;
    char field[160];
    const char *d;
    if ((st = check_file(bytes, size, &h, why, cap)) == PRT_CACHE_OK && (d = differs(&h, want, field, sizeof field))) {
        prt_say(why, cap, "made for another transport or compression (%s)", d);
        st = PRT_CACHE_STALE;
    }
    if (st == PRT_CACHE_OK && !unpack(bytes, &h, out)) prt_say(why, cap, "out of memory"), st = PRT_CACHE_CORRUPT;
    if (st == PRT_CACHE_OK && make_s) *make_s = h.make_s;
    free(bytes);
    return st;
}

bool prt_cpca_cache_default_path(const scene *s, const prt_cpca_cache_key *k, char *out, size_t cap)
{
    char folder[1024];
    if (!prt_cache_folder(s, folder, sizeof folder)) return false;
    prt_cpca_cache_key named = *k;
    named.mesh_hash = named.input_hash = 0, named.vertex_count = 0;
    file_header h;
    header_of(&named, &h);
    uint64_t key = hash64(HASH64_INIT, &h, offsetof(file_header, mean_bytes));
    int n = snprintf(out, cap, "%s/%016llx-cpca-%s-%016llx.prtc", folder, (unsigned long long)s->content_hash,
                     prt_transport_name(k->transport), (unsigned long long)key);
    return n > 0 && (size_t)n < cap;
}

bn_result prt_cpca_load_or_build(const scene *sc, const prt_data *d, int order, const prt_cpca_desc *desc, bool rebuild, prt_cpca *out,
                                 prt_cpca_layout *lay, prt_cpca_info *info)
{
    memset(out, 0, sizeof *out);
    memset(info, 0, sizeof *info);
    float *x = prt_cpca_vectors(d, order, lay);
    if (!x) return BN_EFAIL;
    const uint32_t nv = d->mesh.vertex_count, dim = prt_cpca_dim(lay);
    prt_cpca_cache_key k = {.clusters = desc->clusters, .vectors = desc->vectors, .refine = desc->refine, .layout = *lay, .order = order,
                            .transport = d->settings.transport, .scene_hash = sc->content_hash, .source_key = prt_settings_key(&d->settings),
                            .mesh_hash = prt_mesh_hash(&d->mesh), .input_hash = prt_cpca_cache_input_hash(x, nv, dim), .vertex_count = nv};
    char path[1024], why[512] = "";
    bool have_path = prt_cpca_cache_default_path(sc, &k, path, sizeof path);
    prt_cache_status st = PRT_CACHE_MISSING;
    if (have_path && !rebuild && (st = prt_cpca_cache_read(path, &k, out, &info->seconds, why, sizeof why)) == PRT_CACHE_OK) {
        info->cached = true;
        log_verbose("prt: %s: cpca, %u clusters x %u vectors of dimension %u (built in %.2f s)", path, k.clusters, k.vectors, dim,
                    info->seconds);
        free(x);
        return BN_OK;
    }
    const char *state = rebuild ? "rebake asked" : st == PRT_CACHE_MISSING ? "no cache yet" : st == PRT_CACHE_STALE ? "stale" : "corrupt";
    if (!have_path) log_info("prt: no cache folder (set BOUNCE_CACHE_DIR or HOME): compressing (cpca %u x %u)", k.clusters, k.vectors);
    else if (st == PRT_CACHE_MISSING || rebuild) log_info("prt: %s: %s, compressing (cpca %u x %u)", path, state, k.clusters, k.vectors);
    else log_info("prt: %s is %s (%s): recompressing (cpca %u x %u)", path, state, why, k.clusters, k.vectors);
    double t0 = time_now_s();
    bn_result r = prt_cpca_build(x, nv, dim, desc, out);
    free(x);
    if (r) return r;
    info->seconds = time_now_s() - t0;
    int errors = log_error_count();
    if (have_path && prt_cpca_cache_write(path, &k, out, info->seconds, true) != BN_OK && log_error_count() > errors)
        log_warn("prt: the cpca compression was not stored; the next render compresses again");
    return BN_OK;
}
