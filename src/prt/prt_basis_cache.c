// The ZH, SG and PC transport cache (prt_basis_cache.h; docs/bases.md "The cache of ZH, SG and PC").
#include "prt/prt_basis_cache.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/zh.h"
#include "core/hash.h"
#include "core/util.h"
#include "prt/prt_dense.h"
#include "prt/prt_file.h"
#include "prt/prt_haar.h"
#include "prt/prt_part.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the basis cache reader and writer assume a little-endian host"
#endif

static const char MAGIC[8] = {'B', 'N', 'B', 'A', 'S', 'I', 'S', '\n'};
#define MAX_VERTICES (1u << 28)

typedef struct file_header {
    char magic[8];
    uint32_t version, header_bytes;
    int32_t kind, transport, order;
    uint32_t terms, channels, cube_size, vertex_count, row_values, value_bytes, pad0;
    double sharpness;
    uint64_t scene_hash, source_key, mesh_hash, input_hash, data_bytes;
    double make_s, fit_error;
    uint32_t data_crc, header_crc;
    uint8_t reserved[128];
} file_header;
_Static_assert(sizeof(file_header) == PRT_BASIS_CACHE_HEADER_BYTES, "basis cache header size");

static bool is_dense(basis_kind k) { return k == BASIS_SG || k == BASIS_PC; }

uint32_t prt_basis_cache_row_values(const prt_basis_cache_key *k)
{
    return k->kind == BASIS_ZH ? k->terms * (3u + (uint32_t)k->order) * k->channels : k->terms;
}

uint64_t prt_basis_cache_haar_key(prt_transport transport, uint32_t cube_size, float max_edge_m, uint32_t max_vertices)
{
    float e = max_edge_m < 0 ? -1.0f : max_edge_m;
    uint32_t f[4] = {(uint32_t)transport, cube_size, 0, max_vertices};
    memcpy(&f[2], &e, 4);
    return hash64_u64(hash64(HASH64_INIT, f, sizeof f), PRT_HAAR_CACHE_VERSION);
}

uint64_t prt_basis_cache_transport_hash(const prt_data *d)
{
    size_t n = prt_diffuse_floats(d->settings.order, d->channels) * d->mesh.vertex_count;
    return hash64(hash64_u64(HASH64_INIT, n), d->diffuse, n * sizeof(float));
}

static uint64_t value_bytes_of(basis_kind k) { return k == BASIS_ZH ? 8 : 4; }

static void header_of(const prt_basis_cache_key *k, file_header *h)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, MAGIC, 8);
    h->version = PRT_BASIS_CACHE_VERSION, h->header_bytes = sizeof *h;
    h->kind = (int32_t)k->kind, h->transport = (int32_t)k->transport, h->order = k->order;
    h->terms = k->terms, h->channels = k->channels, h->cube_size = k->cube_size, h->vertex_count = k->vertex_count;
    h->row_values = prt_basis_cache_row_values(k), h->value_bytes = (uint32_t)value_bytes_of(k->kind);
    h->sharpness = k->sharpness;
    h->scene_hash = k->scene_hash, h->source_key = k->source_key, h->mesh_hash = k->mesh_hash, h->input_hash = k->input_hash;
    h->data_bytes = prt_pad8((uint64_t)h->vertex_count * h->row_values * h->value_bytes);
}

typedef struct rows_ctx {
    const void *rows;
    uint64_t bytes;
} rows_ctx;

static void emit_rows(prt_emitter *e, const void *ctx)
{
    const rows_ctx *c = ctx;
    prt_emit_padded(e, c->rows, c->bytes);
}

bn_result prt_basis_cache_write(const char *path, const prt_basis_cache_key *k, const void *rows, double make_s, double fit_error,
                                bool overwrite)
{
    file_header h;
    header_of(k, &h);
    h.make_s = prt_reproducible() ? 0 : make_s; // informative: SOURCE_DATE_EPOCH leaves it out (docs/scale.md)
    h.fit_error = fit_error;
    rows_ctx c = {rows, (uint64_t)h.vertex_count * h.row_values * h.value_bytes};
    return prt_file_write(path, overwrite, &h, sizeof h, offsetof(file_header, data_crc), offsetof(file_header, header_crc), emit_rows, &c);
}

// The file's own consistency: magic, version, header CRC, the counts and the kind's rules, size, data CRC, values.
static prt_cache_status check_file(const uint8_t *bytes, size_t size, file_header *h, char *why, size_t cap)
{
    if (size < sizeof *h) return prt_say(why, cap, "%zu bytes: too short for a basis transport cache", size), PRT_CACHE_CORRUPT;
    memcpy(h, bytes, sizeof *h);
    if (memcmp(h->magic, MAGIC, 8)) return prt_say(why, cap, "not a bounce basis transport cache (bad magic)"), PRT_CACHE_CORRUPT;
    if (h->version != PRT_BASIS_CACHE_VERSION) {
        prt_say(why, cap, "basis cache format version %u, this bounce reads version %u", h->version, PRT_BASIS_CACHE_VERSION);
        return PRT_CACHE_CORRUPT;
    }
    uint32_t stored = h->header_crc;
    h->header_crc = 0;
    bool crc_ok = h->header_bytes == sizeof *h && crc32_bytes(0, h, sizeof *h) == stored;
    h->header_crc = stored;
    if (!crc_ok) return prt_say(why, cap, "header checksum mismatch"), PRT_CACHE_CORRUPT;
    basis_kind kind = (basis_kind)h->kind;
    prt_basis_cache_key k = {.kind = kind, .terms = h->terms, .order = h->order, .channels = h->channels};
    bool zh = kind == BASIS_ZH;
    if ((!zh && !is_dense(kind)) || h->terms < 1 || h->vertex_count < 1 || h->vertex_count > MAX_VERTICES ||
        (zh ? h->terms > BASIS_ZH_MAX_LOBES || h->order < 1 || h->order > PRT_MAX_ORDER || (h->channels != 1 && h->channels != 3)
            : h->terms > 6u * 128 * 128 || h->channels != 1 || h->order != 0) ||
        h->row_values != prt_basis_cache_row_values(&k) || h->value_bytes != value_bytes_of(kind) ||
        h->transport < 0 || h->transport >= PRT_TRANSPORT_COUNT || !isfinite(h->sharpness)) {
        prt_say(why, cap, "header fields out of range (basis %d, %u terms, order %d, %u channels)", h->kind, h->terms, h->order,
                h->channels);
        return PRT_CACHE_CORRUPT;
    }
    uint64_t n = (uint64_t)h->vertex_count * h->row_values;
    if (h->data_bytes != prt_pad8(n * h->value_bytes)) return prt_say(why, cap, "section size does not match the counts"), PRT_CACHE_CORRUPT;
    if ((uint64_t)size != sizeof *h + h->data_bytes) {
        prt_say(why, cap, "%zu bytes, the header says %llu (%s)", size, (unsigned long long)(sizeof *h + h->data_bytes),
                (uint64_t)size < sizeof *h + h->data_bytes ? "truncated" : "trailing data");
        return PRT_CACHE_CORRUPT;
    }
    if (crc32_bytes(0, bytes + sizeof *h, (size_t)h->data_bytes) != h->data_crc) return prt_say(why, cap, "data checksum mismatch"), PRT_CACHE_CORRUPT;
    const uint8_t *p = bytes + sizeof *h;
    for (uint64_t i = 0; i < n; i++) {
        double v;
        if (zh) memcpy(&v, p + 8 * i, 8);
        else {
            float f;
            memcpy(&f, p + 4 * i, 4);
            v = f;
        }
        if (!isfinite(v)) return prt_say(why, cap, "non-finite value %llu", (unsigned long long)i), PRT_CACHE_CORRUPT;
    }
    return PRT_CACHE_OK;
}

// The first key field where h differs from want, NULL when none does.
static const char *differs(const file_header *h, const prt_basis_cache_key *want, char *buf, size_t cap)
{
    file_header w;
    header_of(want, &w);
#define FIELD(f, fmt, cast)                                                                                                        \
    if (h->f != w.f) return snprintf(buf, cap, #f " " fmt " (wanted " fmt ")", (cast)h->f, (cast)w.f), buf;
    FIELD(scene_hash, "%016llx", unsigned long long)
    FIELD(kind, "%d", int)
    FIELD(transport, "%d", int)
    FIELD(terms, "%u", unsigned)
    FIELD(order, "%d", int)
    FIELD(channels, "%u", unsigned)
    FIELD(cube_size, "%u", unsigned)
    FIELD(sharpness, "%.17g", double)
    FIELD(source_key, "%016llx", unsigned long long)
    FIELD(vertex_count, "%u", unsigned)
    FIELD(mesh_hash, "%016llx", unsigned long long)
    FIELD(input_hash, "%016llx", unsigned long long)
#undef FIELD
    return NULL;
}

prt_cache_status prt_basis_cache_read(const char *path, const prt_basis_cache_key *want, void **rows, double *make_s, double *fit_error,
                                      char *why, size_t cap)
{
    *rows = NULL;
    uint8_t *bytes;
    size_t size = 0;
    prt_cache_status st = prt_file_read_all(path, &bytes, &size, why, cap);
    if (st != PRT_CACHE_OK) return st;
    file_header h;
    char field[160];
    const char *d;
    if ((st = check_file(bytes, size, &h, why, cap)) == PRT_CACHE_OK && (d = differs(&h, want, field, sizeof field))) {
        prt_say(why, cap, "made for another %s (%s)", is_dense((basis_kind)h.kind) ? "bake or basis" : "transport or fit", d);
        st = PRT_CACHE_STALE;
    }
    if (st == PRT_CACHE_OK) {
        size_t n = (size_t)h.vertex_count * h.row_values * h.value_bytes;
        if (!(*rows = malloc(n ? n : 1))) {
            prt_say(why, cap, "out of memory");
            st = PRT_CACHE_CORRUPT;
        } else {
            memcpy(*rows, bytes + sizeof h, n);
            if (make_s) *make_s = h.make_s;
            if (fit_error) *fit_error = h.fit_error;
        }
    }
    free(bytes);
    return st;
}

bool prt_basis_cache_default_path(const scene *s, const prt_basis_cache_key *k, char *out, size_t cap)
{
    // The SH cache's folder, a name of its own.
    char sh_path[1024];
    if (!prt_cache_folder(s, sh_path, sizeof sh_path)) return false;
    prt_basis_cache_key named = *k;
    named.mesh_hash = named.input_hash = 0, named.vertex_count = 0;
    file_header h;
    header_of(&named, &h);
    uint64_t key = hash64(HASH64_INIT, &h, offsetof(file_header, data_bytes));
    int n = snprintf(out, cap, "%s/%016llx-%s-%s-%016llx.prtb", sh_path, (unsigned long long)s->content_hash, basis_kind_name(k->kind),
                     prt_transport_name(k->transport), (unsigned long long)key);
    return n > 0 && (size_t)n < cap;
}

void prt_zh_cache_key(const scene *sc, const prt_data *d, uint32_t lobes, prt_basis_cache_key *k)
{
    *k = (prt_basis_cache_key){.kind = BASIS_ZH, .terms = lobes, .order = d->settings.order, .channels = d->channels,
                               .transport = d->settings.transport, .scene_hash = sc->content_hash,
                               .source_key = hash64_u64(prt_settings_key(&d->settings), ZH_FIT_VERSION),
                               .mesh_hash = prt_mesh_hash(&d->mesh),
                               .input_hash = prt_basis_cache_transport_hash(d), .vertex_count = d->mesh.vertex_count};
}

bn_result prt_zh_load_or_fit(const scene *sc, prt_data *d, uint32_t lobes, bool refit, prt_zh_fit_info *info)
{
    memset(info, 0, sizeof *info);
    prt_basis_cache_key k;
    prt_zh_cache_key(sc, d, lobes, &k);
    char path[1024], why[512] = "";
    bool have_path = prt_basis_cache_default_path(sc, &k, path, sizeof path);
    prt_cache_status st = PRT_CACHE_MISSING;
    void *rows = NULL;
    if (have_path && !refit && (st = prt_basis_cache_read(path, &k, &rows, &info->seconds, &info->rel_error, why, sizeof why)) == PRT_CACHE_OK) {
        info->cached = true;
        log_verbose("prt: %s: zh fit, %u lobes at order %d (fitted in %.2f s)", path, lobes, k.order, info->seconds);
        bn_result r = prt_zh_apply_lobes(d, lobes, rows);
        free(rows);
        return r;
    }
    const char *state = refit ? "rebake asked" : st == PRT_CACHE_MISSING ? "no cache yet" : st == PRT_CACHE_STALE ? "stale" : "corrupt";
    if (!have_path) log_info("prt: no cache folder (set BOUNCE_CACHE_DIR or HOME): fitting %u zh lobes", lobes);
    else if (st == PRT_CACHE_MISSING || refit) log_info("prt: %s: %s, fitting %u zh lobes", path, state, lobes);
    else log_info("prt: %s is %s (%s): refitting %u zh lobes", path, state, why, lobes);
    double *zh;
    bn_result r = prt_zh_fit_lobes(d, lobes, &zh, &info->rel_error, &info->seconds);
    if (r) return r;
    int errors = log_error_count();
    if (have_path && prt_basis_cache_write(path, &k, zh, info->seconds, info->rel_error, true) != BN_OK && log_error_count() > errors)
        log_warn("prt: the zh fit was not stored; the next run fits again");
    r = prt_zh_apply_lobes(d, lobes, zh);
    free(zh);
    return r;
}
