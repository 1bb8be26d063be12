// The transport cache file (prt.h, docs/prt.md "Cache format"). Little-endian, every section 8-byte aligned:
//   header (256 bytes, below)
//   mesh:    positions f32[3V], normals f32[3V], texcoords f32[2V], colours f32[4V], indices u32[I],
//            surfaces {u32 first_index, index_count, first_vertex, vertex_count; i32 material; char name[64]}[N]
//   diffuse: [V][L^2][channels] in f32 or f16 (IEEE binary16, round to nearest even)
//   glossy:  [V][L^2][L^2][channels] (glossy transport only)
// The header carries a CRC-32 of itself (computed with header_crc = 0) and one of everything after it.
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hash.h"
#include "core/util.h"
#include "image/image.h"
#include "prt/prt.h"
#include "prt/prt_file.h"
#include "prt/prt_part.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the PRT cache reader and writer assume a little-endian host"
#endif

static const char MAGIC[8] = {'B', 'N', 'P', 'R', 'T', 0, '\r', '\n'};
#define HEADER_BYTES 256u
#define MAX_VERTICES (1u << 28)
#define MAX_SURFACES (1u << 20)

typedef struct file_header {
    char magic[8];
    uint32_t version, header_bytes;
    uint64_t scene_hash;
    int32_t order, transport, bounces, encoding;
    uint32_t rays, max_vertices;
    float max_edge_m;        // as asked (-1 = auto)
    float edge_m;            // informative: longest edge of the bake mesh
    uint64_t seed;
    uint32_t vertex_count, index_count, surface_count, channels;
    uint64_t mesh_bytes, diffuse_bytes, glossy_bytes, data_bytes;
    double bake_s;
    char device[96];
    uint32_t data_crc, header_crc;
    uint32_t subdiv;         // prt_subdiv (0 = uniform: files written before the field read as uniform)
    float subdiv_error;      // adaptive only, else 0
    uint64_t brdf_key;       // prt_settings.brdf_key: 0 (files written before the field too), or the glTF BRDF's key
    uint8_t reserved[16];
} file_header;
_Static_assert(sizeof(file_header) == HEADER_BYTES && HEADER_BYTES == PRT_CACHE_HEADER_BYTES, "PRT cache header size");
_Static_assert(offsetof(file_header, version) == PRT_CACHE_OFFSET_VERSION, "version offset");
_Static_assert(offsetof(file_header, data_crc) == PRT_CACHE_OFFSET_DATA_CRC, "data_crc offset");
_Static_assert(offsetof(file_header, header_crc) == PRT_CACHE_OFFSET_HEADER_CRC, "header_crc offset");

static uint64_t diffuse_bytes(uint64_t v, int order, uint32_t ch, int enc)
{
    return prt_pad8(v * (uint64_t)order * order * ch * (enc == PRT_ENCODING_F16 ? 2 : 4));
}
static uint64_t glossy_bytes(uint64_t v, int order, uint32_t ch, int enc)
{
    return prt_pad8(v * (uint64_t)order * order * order * order * ch * (enc == PRT_ENCODING_F16 ? 2 : 4));
}

// ---- writing ------------------------------------------------------------------------------------------------
static void emit_floats(prt_emitter *e, const float *x, size_t n, int enc)
{
    if (enc == PRT_ENCODING_F16) {
        uint16_t halves[4096];
        for (size_t i = 0; i < n; i += 4096) {
            size_t k = n - i < 4096 ? n - i : 4096;
            for (size_t j = 0; j < k; j++) halves[j] = image_float_to_half(x[i + j]);
            prt_emit(e, halves, k * 2);
        }
        prt_emit_pad(e, (uint64_t)n * 2);
    } else {
        prt_emit_padded(e, x, (uint64_t)n * 4);
    }
}

static void emit_data(prt_emitter *e, const void *ctx)
{
    const prt_data *d = ctx;
    size_t v = d->mesh.vertex_count;
    prt_emit_mesh(e, &d->mesh);
    emit_floats(e, d->diffuse, v * prt_diffuse_floats(d->settings.order, d->channels), d->settings.encoding);
    if (d->glossy) emit_floats(e, d->glossy, v * prt_glossy_floats(d->settings.order, d->channels), d->settings.encoding);
}

bn_result prt_cache_write(const char *path, const prt_data *d, bool overwrite)
{
    const prt_mesh *m = &d->mesh;
    const prt_settings *st = &d->settings;
    file_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, MAGIC, 8);
    h.version = PRT_CACHE_VERSION;
    h.header_bytes = HEADER_BYTES;
    h.scene_hash = d->scene_hash;
    h.order = st->order, h.transport = st->transport, h.bounces = st->bounces, h.encoding = st->encoding;
    h.rays = st->rays, h.max_vertices = st->max_vertices;
    h.max_edge_m = st->max_edge_m < 0 ? -1.0f : st->max_edge_m;
    h.edge_m = (float)prt_mesh_max_edge(m);
    h.seed = st->seed;
    h.subdiv = (uint32_t)st->subdiv;
    h.subdiv_error = st->subdiv == PRT_SUBDIV_ADAPTIVE ? st->subdiv_error : 0.0f;
    h.brdf_key = st->brdf_key;
    h.vertex_count = m->vertex_count, h.index_count = m->index_count, h.surface_count = m->surface_count;
    h.channels = d->channels;
    h.mesh_bytes = prt_mesh_section_bytes(m->vertex_count, m->index_count, m->surface_count);
    h.diffuse_bytes = diffuse_bytes(m->vertex_count, st->order, d->channels, st->encoding);
    h.glossy_bytes = d->glossy ? glossy_bytes(m->vertex_count, st->order, d->channels, st->encoding) : 0;
    h.data_bytes = h.mesh_bytes + h.diffuse_bytes + h.glossy_bytes;
    h.bake_s = prt_reproducible() ? 0 : d->bake_s; // informative: SOURCE_DATE_EPOCH leaves it out (docs/scale.md)
    snprintf(h.device, sizeof h.device, "%.95s", d->device);
    return prt_file_write(path, overwrite, &h, sizeof h, offsetof(file_header, data_crc), offsetof(file_header, header_crc), emit_data, d);
}

// ---- reading ------------------------------------------------------------------------------------------------

static bool all_finite(const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return false;
    return true;
}
static bool all_finite_half(const uint16_t *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if ((x[i] & 0x7c00u) == 0x7c00u) return false;
    return true;
}

typedef struct layout {
    const file_header *h;
    const float *pos, *nrm, *uv, *col;
    const uint32_t *idx;
    const prt_file_surface *surf;
    const uint8_t *diffuse, *glossy;
} layout;

static prt_cache_status check_bytes(const uint8_t *bytes, size_t size, layout *L, char *why, size_t cap)
{
    if (size < HEADER_BYTES) {
        prt_say(why, cap, "%zu bytes: too short for a PRT cache", size);
        return PRT_CACHE_CORRUPT;
    }
    file_header h;
    memcpy(&h, bytes, sizeof h);
    if (memcmp(h.magic, MAGIC, 8)) {
        if (prt_part_magic(bytes, size)) prt_say(why, cap, "a part of a sharded bake, not a cache: bounce bake --merge joins the parts");
        else prt_say(why, cap, "not a bounce PRT cache (bad magic)");
        return PRT_CACHE_CORRUPT;
    }
    if (h.version != PRT_CACHE_VERSION) {
        prt_say(why, cap, "cache format version %u, this bounce reads version %u", h.version, PRT_CACHE_VERSION);
        return PRT_CACHE_CORRUPT;
    }
    uint32_t stored = h.header_crc;
    h.header_crc = 0;
    if (h.header_bytes != HEADER_BYTES || crc32_bytes(0, &h, sizeof h) != stored) {
        prt_say(why, cap, "header checksum mismatch");
        return PRT_CACHE_CORRUPT;
    }
    h.header_crc = stored;
    bool glossy = h.transport == PRT_GLOSSY;
    int max_order = glossy ? PRT_MAX_GLOSSY_ORDER : PRT_MAX_ORDER;
    if (h.order < 1 || h.order > max_order || h.transport < 0 || h.transport >= PRT_TRANSPORT_COUNT || h.bounces < 0 ||
        h.bounces > PRT_MAX_BOUNCES || h.encoding < 0 || h.encoding >= PRT_ENCODING_COUNT || h.rays < 1 || h.rays > PRT_MAX_RAYS ||
        h.channels != (h.bounces > 0 || (glossy && h.brdf_key) ? 3u : 1u) || (h.brdf_key && !glossy) || !isfinite(h.max_edge_m) ||
        h.subdiv >= PRT_SUBDIV_COUNT || !isfinite(h.subdiv_error)) {
        prt_say(why, cap, "header settings out of range (order %d, transport %d, bounces %d, channels %u)", h.order, h.transport, h.bounces,
            h.channels);
        return PRT_CACHE_CORRUPT;
    }
    if (h.vertex_count < 1 || h.vertex_count > MAX_VERTICES || h.index_count < 3 || h.index_count % 3 ||
        h.index_count / 3 > 4ull * MAX_VERTICES || h.surface_count < 1 || h.surface_count > MAX_SURFACES) {
        prt_say(why, cap, "header counts out of range (%u vertices, %u indices, %u surfaces)", h.vertex_count, h.index_count, h.surface_count);
        return PRT_CACHE_CORRUPT;
    }
    uint64_t mb = prt_mesh_section_bytes(h.vertex_count, h.index_count, h.surface_count);
    uint64_t db = diffuse_bytes(h.vertex_count, h.order, h.channels, h.encoding);
    uint64_t gb = glossy ? glossy_bytes(h.vertex_count, h.order, h.channels, h.encoding) : 0;
    if (h.mesh_bytes != mb || h.diffuse_bytes != db || h.glossy_bytes != gb || h.data_bytes != mb + db + gb) {
        prt_say(why, cap, "section sizes do not match the counts");
        return PRT_CACHE_CORRUPT;
    }
    if ((uint64_t)size != HEADER_BYTES + h.data_bytes) {
        prt_say(why, cap, "%zu bytes, the header says %llu (%s)", size, (unsigned long long)(HEADER_BYTES + h.data_bytes),
            (uint64_t)size < HEADER_BYTES + h.data_bytes ? "truncated" : "trailing data");
        return PRT_CACHE_CORRUPT;
    }
    if (crc32_bytes(0, bytes + HEADER_BYTES, (size_t)h.data_bytes) != h.data_crc) {
        prt_say(why, cap, "data checksum mismatch");
        return PRT_CACHE_CORRUPT;
    }
    // Content: the CRC says the bytes are what was written; these say that what was written can be used safely.
    const uint8_t *p = bytes + HEADER_BYTES;
    uint64_t v = h.vertex_count;
    L->h = (const file_header *)bytes;
    L->pos = (const float *)p, p += prt_pad8(v * 12);
    L->nrm = (const float *)p, p += prt_pad8(v * 12);
    L->uv = (const float *)p, p += prt_pad8(v * 8);
    L->col = (const float *)p, p += prt_pad8(v * 16);
    L->idx = (const uint32_t *)p, p += prt_pad8((uint64_t)h.index_count * 4);
    L->surf = (const prt_file_surface *)p, p += prt_pad8((uint64_t)h.surface_count * sizeof(prt_file_surface));
    L->diffuse = p, p += db;
    L->glossy = gb ? p : NULL;
    if (!all_finite(L->pos, v * 3) || !all_finite(L->uv, v * 2) || !all_finite(L->col, v * 4)) {
        prt_say(why, cap, "non-finite vertex data");
        return PRT_CACHE_CORRUPT;
    }
    for (uint64_t i = 0; i < v; i++) {
        double l = sqrt((double)L->nrm[3 * i] * L->nrm[3 * i] + (double)L->nrm[3 * i + 1] * L->nrm[3 * i + 1] +
                        (double)L->nrm[3 * i + 2] * L->nrm[3 * i + 2]);
        if (!(fabs(l - 1) < 1e-3)) {
            prt_say(why, cap, "vertex %llu: normal of length %g", (unsigned long long)i, l);
            return PRT_CACHE_CORRUPT;
        }
    }
    uint32_t next_index = 0, next_vertex = 0;
    for (uint32_t s = 0; s < h.surface_count; s++) {
        prt_file_surface fs;
        memcpy(&fs, &L->surf[s], sizeof fs);
        if (fs.first_index != next_index || fs.index_count % 3 || fs.index_count > h.index_count - fs.first_index ||
            fs.first_vertex != next_vertex || fs.vertex_count > h.vertex_count - fs.first_vertex || fs.material < 0 ||
            memchr(fs.name, 0, sizeof fs.name) == NULL) {
            prt_say(why, cap, "surface %u: ranges do not tile the mesh", s);
            return PRT_CACHE_CORRUPT;
        }
        for (uint32_t i = fs.first_index; i < fs.first_index + fs.index_count; i++)
            if (L->idx[i] < fs.first_vertex || L->idx[i] >= fs.first_vertex + fs.vertex_count) {
                prt_say(why, cap, "index %u (%u) outside its surface's vertices", i, L->idx[i]);
                return PRT_CACHE_CORRUPT;
            }
        next_index += fs.index_count, next_vertex += fs.vertex_count;
    }
    if (next_index != h.index_count || next_vertex != h.vertex_count) {
        prt_say(why, cap, "surfaces do not cover the mesh");
        return PRT_CACHE_CORRUPT;
    }
    size_t nd = (size_t)v * prt_diffuse_floats(h.order, h.channels), ng = gb ? (size_t)v * prt_glossy_floats(h.order, h.channels) : 0;
    bool finite = h.encoding == PRT_ENCODING_F16
                      ? all_finite_half((const uint16_t *)L->diffuse, nd) && (!ng || all_finite_half((const uint16_t *)L->glossy, ng))
                      : all_finite((const float *)L->diffuse, nd) && (!ng || all_finite((const float *)L->glossy, ng));
    if (!finite) {
        prt_say(why, cap, "non-finite transport");
        return PRT_CACHE_CORRUPT;
    }
    return PRT_CACHE_OK;
}

prt_cache_status prt_cache_validate(const uint8_t *bytes, size_t size, char *why, size_t why_cap)
{
    layout L;
    return check_bytes(bytes, size, &L, why, why_cap);
}

static void decode(const uint8_t *src, size_t n, int enc, float *dst)
{
    if (enc == PRT_ENCODING_F16) {
        const uint16_t *h = (const uint16_t *)src;
        for (size_t i = 0; i < n; i++) dst[i] = image_half_to_float(h[i]);
    } else {
        memcpy(dst, src, n * 4);
    }
}

static void *copy_of(const void *src, size_t n)
{
    void *p = malloc(n ? n : 1);
    if (p) memcpy(p, src, n);
    return p;
}

static prt_cache_status read_impl(const char *path, const scene *s, const prt_settings *want, bool loose, prt_data *out, char *why,
                                  size_t cap)
{
    memset(out, 0, sizeof *out);
    uint8_t *bytes;
    size_t size;
    prt_cache_status status = prt_file_read_all(path, &bytes, &size, why, cap);
    if (status != PRT_CACHE_OK) return status;
    layout L;
    status = check_bytes(bytes, size, &L, why, cap);
    if (status != PRT_CACHE_OK) {
        free(bytes);
        return status;
    }
    const file_header *h = L.h;
    status = PRT_CACHE_STALE;
    if (h->scene_hash != s->content_hash) {
        prt_say(why, cap, "baked for another scene (content hash %016llx, this scene %016llx)", (unsigned long long)h->scene_hash,
            (unsigned long long)s->content_hash);
    } else if (loose && (h->transport != (int)want->transport || (want->bounces >= 0 && h->bounces != want->bounces) ||
                         (h->brdf_key != 0) != (want->brdf_key != 0))) {
        prt_say(why, cap, "holds %s transport (%s BRDF) with %d bounces", prt_transport_name(h->transport), h->brdf_key ? "glTF" : "its own",
                h->bounces);
    } else if (!loose && h->brdf_key != want->brdf_key) {
        prt_say(why, cap, "baked for another BRDF (BRDF key %016llx, %016llx asked: tables, order or vertex materials changed)",
                (unsigned long long)h->brdf_key, (unsigned long long)want->brdf_key);
    } else if (!loose && (h->transport != (int)want->transport || h->bounces != want->bounces || h->rays != want->rays ||
                          h->seed != want->seed || h->encoding != (int)want->encoding || h->max_vertices != want->max_vertices ||
                          h->max_edge_m != (want->max_edge_m < 0 ? -1.0f : want->max_edge_m) || h->subdiv != (uint32_t)want->subdiv ||
                          (want->subdiv == PRT_SUBDIV_ADAPTIVE && h->subdiv_error != want->subdiv_error))) {
        prt_say(why, cap, "baked with other settings (%s, %d bounces, %u rays, seed %llu, %s, max edge %g, max vertices %u, %s subdivision)",
            prt_transport_name(h->transport), h->bounces, h->rays, (unsigned long long)h->seed, prt_encoding_name(h->encoding),
            h->max_edge_m, h->max_vertices, prt_subdiv_name((prt_subdiv)h->subdiv));
    } else if (h->order < want->order) {
        prt_say(why, cap, "baked at order %d, order %d asked", h->order, want->order);
    } else {
        status = PRT_CACHE_OK;
        for (uint32_t i = 0; i < h->surface_count; i++)
            if ((uint32_t)L.surf[i].material >= s->material_count) {
                prt_say(why, cap, "surface %u uses material %d, the scene has %u", i, L.surf[i].material, s->material_count);
                status = PRT_CACHE_CORRUPT;
                break;
            }
    }
    if (status != PRT_CACHE_OK) {
        free(bytes);
        return status;
    }
    // Everything checks: make the prt_data.
    prt_data *d = out;
    d->settings = *want;
    d->settings.transport = (prt_transport)h->transport, d->settings.bounces = h->bounces, d->settings.rays = h->rays;
    d->settings.seed = h->seed, d->settings.encoding = (prt_encoding)h->encoding, d->settings.max_vertices = h->max_vertices;
    d->settings.max_edge_m = h->max_edge_m;
    d->settings.subdiv = h->subdiv == PRT_SUBDIV_ADAPTIVE ? PRT_SUBDIV_ADAPTIVE : PRT_SUBDIV_UNIFORM;
    if (d->settings.subdiv == PRT_SUBDIV_ADAPTIVE) d->settings.subdiv_error = h->subdiv_error;
    d->settings.brdf_key = h->brdf_key;
    d->settings.order = h->order;
    d->scene_hash = h->scene_hash;
    d->channels = h->channels;
    d->bake_s = h->bake_s;
    memcpy(d->device, h->device, sizeof h->device);
    d->device[sizeof h->device - 1] = 0;
    prt_mesh *m = &d->mesh;
    size_t v = h->vertex_count;
    m->vertex_count = h->vertex_count, m->index_count = h->index_count, m->surface_count = h->surface_count;
    m->positions = copy_of(L.pos, v * 12);
    m->normals = copy_of(L.nrm, v * 12);
    m->texcoords = copy_of(L.uv, v * 8);
    m->colors = copy_of(L.col, v * 16);
    m->indices = copy_of(L.idx, (size_t)h->index_count * 4);
    m->surfaces = calloc(h->surface_count, sizeof *m->surfaces);
    m->albedo_exponent = calloc(v * 4, sizeof(float));
    bn_result r = prt_data_alloc(d);
    if (!m->positions || !m->normals || !m->texcoords || !m->colors || !m->indices || !m->surfaces || !m->albedo_exponent || r) {
        free(bytes);
        prt_data_free(d);
        prt_say(why, cap, "out of memory");
        return PRT_CACHE_CORRUPT;
    }
    for (uint32_t i = 0; i < h->surface_count; i++) {
        prt_file_surface fs;
        memcpy(&fs, &L.surf[i], sizeof fs);
        scene_surface *sf = &m->surfaces[i];
        snprintf(sf->name, sizeof sf->name, "%s", fs.name);
        sf->first_index = fs.first_index, sf->index_count = fs.index_count;
        sf->first_vertex = fs.first_vertex, sf->vertex_count = fs.vertex_count;
        sf->material = fs.material;
    }
    decode(L.diffuse, v * prt_diffuse_floats(h->order, h->channels), h->encoding, d->diffuse);
    if (L.glossy) decode(L.glossy, v * prt_glossy_floats(h->order, h->channels), h->encoding, d->glossy);
    free(bytes);
    if (prt_mesh_derive(s, m) != BN_OK) { // cannot fail: the materials were checked above
        prt_data_free(d);
        return PRT_CACHE_CORRUPT;
    }
    prt_data_truncate(d, want->order);
    return PRT_CACHE_OK;
}

prt_cache_status prt_cache_read(const char *path, const scene *s, const prt_settings *want, prt_data *out, char *why, size_t cap)
{
    return read_impl(path, s, want, false, out, why, cap);
}

prt_cache_status prt_cache_read_any(const char *path, const scene *s, prt_transport transport, int order, int bounces, prt_data *out,
                                    char *why, size_t cap)
{
    prt_settings want;
    prt_settings_default(&want, transport);
    want.order = order, want.bounces = bounces;
    return read_impl(path, s, &want, true, out, why, cap);
}

// ---- where ----------------------------------------------------------------------------------------------------

static void make_dirs(const char *dir)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s/", dir);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = 0;
        mkdir(buf, 0755);
        *p = '/';
    }
}

bool prt_cache_default_path(const scene *s, const prt_settings *st, char *out, size_t cap)
{
    const char *own = getenv("BOUNCE_CACHE_DIR"), *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
    char dir[900];
    if (own && *own) snprintf(dir, sizeof dir, "%s/prt", own);
    else if (xdg && *xdg) snprintf(dir, sizeof dir, "%s/bounce/prt", xdg);
    else if (home && *home) snprintf(dir, sizeof dir, "%s/.cache/bounce/prt", home);
    else return false;
    make_dirs(dir);
    int n = snprintf(out, cap, "%s/%016llx-%s-%016llx.prt", dir, (unsigned long long)s->content_hash, prt_transport_name(st->transport),
                     (unsigned long long)prt_settings_key(st));
    return n > 0 && (size_t)n < cap;
}
