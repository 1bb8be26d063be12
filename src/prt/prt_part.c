// Part files of sharded bakes and their merge (prt_part.h, docs/scale.md).
#include "prt/prt_part.h"
#include "prt/prt_file.h"

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "core/hash.h"
#include "core/util.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the PRT part reader and writer assume a little-endian host"
#endif

static const char MAGIC[8] = {'B', 'N', 'S', 'H', 'A', 'R', 'D', '\n'};
#define MAX_VERTICES (1u << 28)
#define MAX_SURFACES (1u << 20)
#define MAX_PARTS (1u << 30) // as bake --shard takes

typedef struct part_header {
    char magic[8];
    uint32_t version, header_bytes;
    uint32_t index, count, first, end;
    int32_t pass, order, transport, bounces, encoding;
    uint32_t rays, max_vertices;
    float max_edge_m;
    uint64_t seed, settings_key, scene_hash, mesh_hash;
    uint32_t vertex_count, index_count, surface_count, channels;
    uint64_t mesh_bytes, diffuse_bytes, glossy_bytes, data_bytes;
    double bake_s;
    char device[96];
    uint32_t data_crc, header_crc;
} part_header;
_Static_assert(sizeof(part_header) == PRT_PART_HEADER_BYTES, "part header size");


void prt_shard_range(uint32_t vertex_count, uint32_t index, uint32_t count, uint32_t *first, uint32_t *end)
{
    *first = (uint32_t)((uint64_t)vertex_count * index / count);
    *end = (uint32_t)((uint64_t)vertex_count * (index + 1) / count);
}

uint64_t prt_mesh_hash(const prt_mesh *m)
{
    size_t v = m->vertex_count;
    uint64_t h = hash64_u64(HASH64_INIT, ((uint64_t)m->vertex_count << 32) | m->index_count);
    h = hash64(h, m->positions, v * 12);
    h = hash64(h, m->normals, v * 12);
    h = hash64(h, m->texcoords, v * 8);
    h = hash64(h, m->colors, v * 16);
    h = hash64(h, m->indices, (size_t)m->index_count * 4);
    for (uint32_t i = 0; i < m->surface_count; i++) {
        prt_file_surface fs = prt_file_surface_of(&m->surfaces[i]);
        h = hash64(h, &fs, sizeof fs);
    }
    return h;
}

bool prt_reproducible(void)
{
    const char *e = getenv("SOURCE_DATE_EPOCH");
    return e && *e;
}

// ---- writing ------------------------------------------------------------------------------------------------
typedef struct part_source {
    const prt_data *d;
    const part_header *h;
} part_source;

static void emit_part(prt_emitter *e, const void *ctx)
{
    const prt_data *d = ((const part_source *)ctx)->d;
    const part_header *h = ((const part_source *)ctx)->h;
    if (h->mesh_bytes) prt_emit_mesh(e, &d->mesh);
    size_t nd = prt_diffuse_floats(d->settings.order, d->channels), ng = prt_glossy_floats(d->settings.order, d->channels);
    prt_emit_padded(e, d->diffuse + (size_t)h->first * nd, h->diffuse_bytes);
    if (h->glossy_bytes) prt_emit_padded(e, d->glossy + (size_t)h->first * ng, h->glossy_bytes);
}

bn_result prt_part_write(const char *path, const prt_data *d, uint32_t index, uint32_t count, uint32_t first, uint32_t end, int pass,
                         bool overwrite)
{
    const prt_mesh *m = &d->mesh;
    const prt_settings *st = &d->settings;
    part_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, MAGIC, 8);
    h.version = PRT_PART_VERSION, h.header_bytes = PRT_PART_HEADER_BYTES;
    h.index = index, h.count = count, h.first = first, h.end = end, h.pass = pass;
    h.order = st->order, h.transport = st->transport, h.bounces = st->bounces, h.encoding = st->encoding;
    h.rays = st->rays, h.max_vertices = st->max_vertices, h.max_edge_m = st->max_edge_m < 0 ? -1.0f : st->max_edge_m;
    h.seed = st->seed, h.settings_key = prt_settings_key(st), h.scene_hash = d->scene_hash, h.mesh_hash = prt_mesh_hash(m);
    h.vertex_count = m->vertex_count, h.index_count = m->index_count, h.surface_count = m->surface_count, h.channels = d->channels;
    h.mesh_bytes = index == 0 ? prt_mesh_section_bytes(m->vertex_count, m->index_count, m->surface_count) : 0;
    h.diffuse_bytes = (uint64_t)(end - first) * prt_diffuse_floats(st->order, d->channels) * 4;
    h.glossy_bytes = d->glossy && pass == st->bounces ? (uint64_t)(end - first) * prt_glossy_floats(st->order, d->channels) * 4 : 0;
    h.data_bytes = h.mesh_bytes + prt_pad8(h.diffuse_bytes) + prt_pad8(h.glossy_bytes);
    h.bake_s = prt_reproducible() ? 0 : d->bake_s;
    snprintf(h.device, sizeof h.device, "%.95s", d->device);
    // The header is passed as a copy: the CRCs go into it while the data still reads its ranges.
    part_header out = h;
    return prt_file_write(path, overwrite, &out, sizeof out, offsetof(part_header, data_crc), offsetof(part_header, header_crc), emit_part,
                          &(part_source){d, &h});
}

// ---- reading ------------------------------------------------------------------------------------------------

static uint8_t *read_bytes(const char *path, size_t *size, prt_cache_status *st, char *why, size_t cap)
{
    uint8_t *bytes;
    *st = prt_file_read_all(path, &bytes, size, why, cap);
    return bytes;
}

// Header fields that must hold before any section is looked at.
static bool check_header(const part_header *h, size_t size, const uint8_t *data, char *why, size_t cap)
{
    part_header c = *h;
    c.header_crc = 0;
    if (h->header_bytes != PRT_PART_HEADER_BYTES || crc32_bytes(0, &c, sizeof c) != h->header_crc) {
        prt_say(why, cap, "header checksum mismatch");
        return false;
    }
    prt_settings s = {.order = h->order, .transport = (prt_transport)h->transport, .bounces = h->bounces, .rays = h->rays,
                      .max_edge_m = h->max_edge_m, .max_vertices = h->max_vertices, .seed = h->seed, .encoding = (prt_encoding)h->encoding};
    int max_order = h->transport == PRT_GLOSSY ? PRT_MAX_GLOSSY_ORDER : PRT_MAX_ORDER;
    uint32_t first, end;
    if (h->order < 1 || h->order > max_order || h->transport < 0 || h->transport >= PRT_TRANSPORT_COUNT || h->bounces < 0 ||
        h->bounces > PRT_MAX_BOUNCES || h->encoding < 0 || h->encoding >= PRT_ENCODING_COUNT || h->rays < 1 || h->rays > PRT_MAX_RAYS ||
        h->channels != prt_channels(&s) || h->pass < 0 || h->pass > h->bounces || prt_settings_key(&s) != h->settings_key) {
        prt_say(why, cap, "header settings out of range or not matching their key");
        return false;
    }
    if (h->vertex_count < 1 || h->vertex_count > MAX_VERTICES || h->index_count < 3 || h->index_count % 3 || h->surface_count < 1 ||
        h->surface_count > MAX_SURFACES || h->count < 1 || h->count > MAX_PARTS || h->index >= h->count) {
        prt_say(why, cap, "header counts out of range (%u vertices, part %u of %u)", h->vertex_count, h->index, h->count);
        return false;
    }
    prt_shard_range(h->vertex_count, h->index, h->count, &first, &end);
    uint64_t nv = end - first, db = nv * prt_diffuse_floats(h->order, h->channels) * 4;
    uint64_t gb = h->transport == PRT_GLOSSY && h->pass == h->bounces ? nv * prt_glossy_floats(h->order, h->channels) * 4 : 0;
    uint64_t mb = h->index == 0 ? prt_mesh_section_bytes(h->vertex_count, h->index_count, h->surface_count) : 0;
    if (h->first != first || h->end != end || h->mesh_bytes != mb || h->diffuse_bytes != db || h->glossy_bytes != gb ||
        h->data_bytes != mb + prt_pad8(db) + prt_pad8(gb)) {
        prt_say(why, cap, "vertex range or section sizes do not match the counts");
        return false;
    }
    if ((uint64_t)size != PRT_PART_HEADER_BYTES + h->data_bytes) {
        prt_say(why, cap, "%zu bytes, the header says %llu", size, (unsigned long long)(PRT_PART_HEADER_BYTES + h->data_bytes));
        return false;
    }
    if (crc32_bytes(0, data, (size_t)h->data_bytes) != h->data_crc) {
        prt_say(why, cap, "data checksum mismatch");
        return false;
    }
    return true;
}

static void *copy_of(const uint8_t **p, size_t n)
{
    void *q = malloc(n ? n : 1);
    if (q) memcpy(q, *p, n);
    *p += prt_pad8(n);
    return q;
}

// Part 0's mesh: the arrays, then surfaces that tile the mesh with indices inside their own vertices.
static bool read_mesh(const part_header *h, const uint8_t **p, prt_mesh *m, char *why, size_t cap)
{
    size_t v = h->vertex_count;
    m->positions = copy_of(p, v * 12);
    m->normals = copy_of(p, v * 12);
    m->texcoords = copy_of(p, v * 8);
    m->colors = copy_of(p, v * 16);
    m->indices = copy_of(p, (size_t)h->index_count * 4);
    prt_file_surface *fs = copy_of(p, (size_t)h->surface_count * sizeof *fs);
    m->surfaces = calloc(h->surface_count, sizeof *m->surfaces);
    if (!m->positions || !m->normals || !m->texcoords || !m->colors || !m->indices || !fs || !m->surfaces) {
        free(fs);
        prt_say(why, cap, "out of memory");
        return false;
    }
    uint32_t next_index = 0, next_vertex = 0;
    bool ok = true;
    for (uint32_t s = 0; s < h->surface_count && ok; s++) {
        ok = fs[s].first_index == next_index && fs[s].index_count % 3 == 0 && fs[s].index_count <= h->index_count - next_index &&
             fs[s].first_vertex == next_vertex && fs[s].vertex_count <= h->vertex_count - next_vertex && fs[s].material >= 0 &&
             memchr(fs[s].name, 0, sizeof fs[s].name);
        for (uint32_t i = next_index; ok && i < next_index + fs[s].index_count; i++)
            ok = m->indices[i] >= fs[s].first_vertex && m->indices[i] < fs[s].first_vertex + fs[s].vertex_count;
        if (!ok) break; // nothing of a bad surface is read further (its name may have no terminator)
        scene_surface *sf = &m->surfaces[s];
        snprintf(sf->name, sizeof sf->name, "%s", fs[s].name);
        sf->first_index = fs[s].first_index, sf->index_count = fs[s].index_count;
        sf->first_vertex = fs[s].first_vertex, sf->vertex_count = fs[s].vertex_count, sf->material = fs[s].material;
        next_index += fs[s].index_count, next_vertex += fs[s].vertex_count;
    }
    free(fs);
    if (!ok || next_index != h->index_count || next_vertex != h->vertex_count) {
        prt_say(why, cap, "the mesh's surfaces do not tile it");
        return false;
    }
    if (prt_mesh_hash(m) != h->mesh_hash) {
        prt_say(why, cap, "the mesh does not match its hash");
        return false;
    }
    return true;
}

prt_cache_status prt_part_read(const char *path, prt_part *out, char *why, size_t cap)
{
    memset(out, 0, sizeof *out);
    size_t size = 0;
    prt_cache_status st;
    uint8_t *bytes = read_bytes(path, &size, &st, why, cap);
    if (!bytes) return st;
    part_header h;
    if (size < sizeof h || memcmp(bytes, MAGIC, 8)) {
        free(bytes);
        prt_say(why, cap, "not a bounce bake part (bad magic)");
        return PRT_CACHE_CORRUPT;
    }
    memcpy(&h, bytes, sizeof h);
    if (h.version != PRT_PART_VERSION) {
        free(bytes);
        prt_say(why, cap, "part format version %u, this bounce reads version %u", h.version, PRT_PART_VERSION);
        return PRT_CACHE_CORRUPT;
    }
    if (!check_header(&h, size, bytes + sizeof h, why, cap)) {
        free(bytes);
        return PRT_CACHE_CORRUPT;
    }
    out->index = h.index, out->count = h.count, out->first = h.first, out->end = h.end, out->pass = h.pass, out->mesh_hash = h.mesh_hash;
    prt_data *d = &out->data;
    d->settings = (prt_settings){.order = h.order, .transport = (prt_transport)h.transport, .bounces = h.bounces, .rays = h.rays,
                                 .max_edge_m = h.max_edge_m, .max_vertices = h.max_vertices, .seed = h.seed,
                                 .encoding = (prt_encoding)h.encoding};
    d->scene_hash = h.scene_hash, d->channels = h.channels, d->bake_s = h.bake_s;
    memcpy(d->device, h.device, sizeof h.device);
    d->device[sizeof h.device - 1] = 0;
    d->mesh.vertex_count = h.vertex_count, d->mesh.index_count = h.index_count, d->mesh.surface_count = h.surface_count;
    const uint8_t *p = bytes + sizeof h;
    bool ok = !h.mesh_bytes || read_mesh(&h, &p, &d->mesh, why, cap);
    if (ok) {
        d->diffuse = copy_of(&p, (size_t)h.diffuse_bytes);
        if (h.glossy_bytes) d->glossy = copy_of(&p, (size_t)h.glossy_bytes);
        if (!d->diffuse || (h.glossy_bytes && !d->glossy)) ok = false, prt_say(why, cap, "out of memory");
    }
    free(bytes);
    if (!ok) {
        prt_part_free(out);
        return PRT_CACHE_CORRUPT;
    }
    return PRT_CACHE_OK;
}

bool prt_part_magic(const uint8_t *bytes, size_t size) { return size >= 8 && !memcmp(bytes, MAGIC, 8); }

void prt_part_free(prt_part *p)
{
    prt_data_free(&p->data);
    memset(p, 0, sizeof *p);
}

// ---- merging ------------------------------------------------------------------------------------------------

// What differs between two parts that must come from one bake and one round (NULL: nothing).
static const char *part_mismatch(const prt_part *a, const prt_part *b)
{
    const prt_settings *x = &a->data.settings, *y = &b->data.settings;
    if (a->data.scene_hash != b->data.scene_hash) return "different scenes";
    if (x->order != y->order || prt_settings_key(x) != prt_settings_key(y)) return "different settings";
    if (a->mesh_hash != b->mesh_hash || a->data.mesh.vertex_count != b->data.mesh.vertex_count) return "different bake meshes";
    if (a->pass != b->pass) return "different rounds";
    if (a->count != b->count) return "different shard counts";
    return NULL;
}

static void merged_device(const prt_part *parts, int n, char *out, size_t cap)
{
    int others = 0;
    for (int i = 1; i < n; i++) others += strcmp(parts[i].data.device, parts[0].data.device) != 0;
    if (others) snprintf(out, cap, "%.80s (+%d other devices)", parts[0].data.device, others);
    else snprintf(out, cap, "%s", parts[0].data.device);
}

// Every part of one bake and one round. One error line when not.
static bn_result check_same(const char *const *paths, const prt_part *parts, int n)
{
    for (int i = 1; i < n; i++) {
        const char *what = part_mismatch(&parts[0], &parts[i]);
        if (what) {
            log_error("bake --merge: %s and %s are parts of %s", paths[0], paths[i], what);
            return BN_EINPUT;
        }
    }
    return BN_OK;
}

// At least as many parts as the count: each part once. One error line when not.
static bn_result check_set(const char *const *paths, const prt_part *parts, int n, int *by_index)
{
    uint32_t count = parts[0].count;
    for (int i = 0; i < n; i++) {
        if (by_index[parts[i].index] >= 0) {
            log_error("bake --merge: %s and %s are both part %u of %u", paths[by_index[parts[i].index]], paths[i], parts[i].index, count);
            return BN_EINPUT;
        }
        by_index[parts[i].index] = i;
    }
    return BN_OK; // n >= count distinct indices below count: every part is there (fewer: missing_from_few)
}

static int by_part_index(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return x < y ? -1 : x > y;
}

// Fewer parts than the count (not one index per part of the set): names the first missing index without a table of
// `count` entries (a damaged count could be a billion).
static bn_result missing_from_few(const prt_part *parts, int n)
{
    uint32_t *idx = malloc((size_t)n * sizeof *idx), k = 0;
    if (!idx) return BN_EFAIL;
    for (int i = 0; i < n; i++) idx[i] = parts[i].index;
    qsort(idx, (size_t)n, sizeof *idx, by_part_index);
    for (int i = 0; i < n && idx[i] <= k; i++) k = idx[i] + 1; // sorted: the first gap
    free(idx);
    log_error("bake --merge: part %u of %u is missing (%d given)", k, parts[0].count, n);
    return BN_EINPUT;
}

static bn_result assemble(prt_part *parts, int n, const int *by_index, prt_data *d)
{
    prt_part *p0 = &parts[by_index[0]];
    memset(d, 0, sizeof *d);
    d->settings = p0->data.settings, d->scene_hash = p0->data.scene_hash, d->channels = p0->data.channels;
    d->mesh = p0->data.mesh;
    memset(&p0->data.mesh, 0, sizeof p0->data.mesh);
    bn_result r = prt_data_alloc(d);
    if (r) return r;
    size_t nd = prt_diffuse_floats(d->settings.order, d->channels), ng = prt_glossy_floats(d->settings.order, d->channels);
    double bake_s = 0;
    for (int i = 0; i < n; i++) {
        const prt_part *p = &parts[i];
        size_t nv = p->end - p->first;
        memcpy(d->diffuse + (size_t)p->first * nd, p->data.diffuse, nv * nd * sizeof(float));
        if (p->data.glossy && d->glossy) memcpy(d->glossy + (size_t)p->first * ng, p->data.glossy, nv * ng * sizeof(float));
        bake_s += p->data.bake_s;
    }
    d->bake_s = prt_reproducible() ? 0 : bake_s;
    merged_device(parts, n, d->device, sizeof d->device);
    return BN_OK;
}

bn_result prt_part_merge(const char *const *paths, int n, const char *out_path, bool overwrite, prt_merge_result *summary)
{
    if (n < 1) {
        log_error("bake --merge: no parts given");
        return BN_EINPUT;
    }
    prt_part *parts = calloc((size_t)n, sizeof *parts);
    int *by_index = NULL;
    if (!parts) return BN_EFAIL;
    bn_result r = BN_OK;
    for (int i = 0; i < n && !r; i++) {
        char why[256];
        prt_cache_status st = prt_part_read(paths[i], &parts[i], why, sizeof why);
        if (st != PRT_CACHE_OK) {
            log_error("bake --merge: %s: %s (%s)", paths[i], st == PRT_CACHE_MISSING ? "no such part" : "damaged part", why);
            r = BN_EINPUT;
        }
    }
    if (!r) r = check_same(paths, parts, n);
    if (!r && parts[0].count > (uint32_t)n) r = missing_from_few(parts, n);
    if (!r && !(by_index = malloc(parts[0].count * sizeof *by_index))) r = BN_EFAIL;
    if (!r) {
        for (uint32_t k = 0; k < parts[0].count; k++) by_index[k] = -1;
        r = check_set(paths, parts, n, by_index);
    }
    prt_data d = {0};
    if (!r) r = assemble(parts, n, by_index, &d);
    bool cache = !r && parts[0].pass == d.settings.bounces;
    if (!r && cache) r = prt_cache_write(out_path, &d, overwrite);
    else if (!r) r = prt_part_write(out_path, &d, 0, 1, 0, d.mesh.vertex_count, parts[0].pass, overwrite); // a round file
    if (!r && summary) {
        double sum = 0;
        for (int i = 0; i < n; i++) sum += parts[i].data.bake_s;
        *summary = (prt_merge_result){.parts = (uint32_t)n, .vertex_count = d.mesh.vertex_count, .count = parts[0].count,
                                      .pass = parts[0].pass, .bounces = d.settings.bounces, .cache = cache, .parts_bake_s = sum};
    }
    prt_data_free(&d);
    for (int i = 0; i < n; i++) prt_part_free(&parts[i]);
    free(parts), free(by_index);
    return r;
}
