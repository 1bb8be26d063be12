// The Haar transport cache file (prt_haar.h; docs/wavelets.md "Cache format"). Little-endian, 8-byte aligned sections:
//   header (256 bytes, below: magic "BNHAAR", format version, scene hash, every setting, counts, section sizes,
//           a CRC-32 of the header (with header_crc zero) and one of everything after it)
//   mesh:   positions f32[3V], normals f32[3V], texcoords f32[2V], colours f32[4V], indices u32[I],
//           surfaces {u32 first_index, index_count, first_vertex, vertex_count; i32 material; char name[64]}[N]
//   rows:   row_start u64[V + 1], index u32[E], then with C channels (1, or 3 for interreflected with bounces;
//           entry-major, channel-minor) bits 0: f32[E C]; bits 8: i8[E C] codes and f32[V C] scales;
//           bits 16: i16[E C] codes and f32[V C] scales (the bytes prt_haar_row_bytes counts)
// Written through a temporary file renamed into place (core/util.h out_file), like the SH cache (prt_cache.c).
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/haar.h"
#include "core/hash.h"
#include "core/util.h"
#include "prt/prt_file.h"
#include "prt/prt_haar.h"
#include "prt/prt_part.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the Haar cache reader and writer assume a little-endian host"
#endif

static const char MAGIC[8] = {'B', 'N', 'H', 'A', 'A', 'R', '\r', '\n'};
#define MAX_VERTICES (1u << 28)
#define MAX_SURFACES (1u << 20)

typedef struct file_header {
    char magic[8];
    uint32_t version, header_bytes;
    uint64_t scene_hash;
    int32_t transport, bounces, bits;
    uint32_t cube_size;
    double energy_drop;
    float max_edge_m;        // as asked (-1 = auto)
    uint32_t max_vertices;
    uint32_t vertex_count, index_count, surface_count, channels, coeff_count, pad0;
    uint64_t entry_count, mesh_bytes, rows_bytes, data_bytes;
    double bake_s;
    uint32_t data_crc, header_crc;
    uint8_t reserved[128];
} file_header;
_Static_assert(sizeof(file_header) == PRT_HAAR_CACHE_HEADER_BYTES, "Haar cache header size");
_Static_assert(offsetof(file_header, data_crc) == PRT_HAAR_CACHE_OFFSET_DATA_CRC, "data_crc offset");

static uint64_t rows_bytes(uint64_t v, uint64_t e, int bits, uint64_t ch)
{
    uint64_t b = prt_pad8((v + 1) * 8) + prt_pad8(e * 4);
    return b + (bits ? prt_pad8(e * ch * (uint64_t)bits / 8) + prt_pad8(v * ch * 4) : prt_pad8(e * ch * 4));
}

// ---- writing: every section goes once into the CRC and once into the file, through the same emitter ------------
static void emit_data(prt_emitter *e, const void *ctx)
{
    const prt_haar_data *d = ctx;
    uint64_t v = d->mesh.vertex_count * (uint64_t)d->channels, n = d->entry_count * d->channels;
    prt_emit_mesh(e, &d->mesh);
    prt_emit_padded(e, d->row_start, ((uint64_t)d->mesh.vertex_count + 1) * 8);
    prt_emit_padded(e, d->index, d->entry_count * 4);
    if (d->settings.bits == 16) {
        prt_emit_padded(e, d->code, n * 2);
    } else if (d->settings.bits == 8) {
        int8_t bytes[4096];
        for (uint64_t i = 0; i < n; i += sizeof bytes) {
            uint64_t k = n - i < sizeof bytes ? n - i : sizeof bytes;
            for (uint64_t j = 0; j < k; j++) bytes[j] = (int8_t)d->code[i + j];
            prt_emit(e, bytes, (size_t)k);
        }
        prt_emit_pad(e, n);
    } else {
        prt_emit_padded(e, d->value, n * 4);
    }
    if (d->settings.bits) prt_emit_padded(e, d->scale, v * 4);
}

bn_result prt_haar_cache_write(const char *path, const prt_haar_data *d, bool overwrite)
{
    const prt_mesh *m = &d->mesh;
    const prt_haar_settings *st = &d->settings;
    file_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, MAGIC, 8);
    h.version = PRT_HAAR_CACHE_VERSION, h.header_bytes = sizeof h;
    h.scene_hash = d->scene_hash;
    h.transport = st->transport, h.bounces = st->bounces, h.bits = st->bits, h.cube_size = st->cube_size;
    h.energy_drop = st->energy_drop;
    h.max_edge_m = st->max_edge_m < 0 ? -1.0f : st->max_edge_m, h.max_vertices = st->max_vertices;
    h.vertex_count = m->vertex_count, h.index_count = m->index_count, h.surface_count = m->surface_count;
    h.channels = d->channels, h.coeff_count = d->coeff_count, h.entry_count = d->entry_count;
    h.mesh_bytes = prt_mesh_section_bytes(m->vertex_count, m->index_count, m->surface_count);
    h.rows_bytes = rows_bytes(m->vertex_count, d->entry_count, st->bits, d->channels);
    h.data_bytes = h.mesh_bytes + h.rows_bytes;
    h.bake_s = prt_reproducible() ? 0 : d->bake_s; // informative: SOURCE_DATE_EPOCH leaves it out (docs/scale.md)
    return prt_file_write(path, overwrite, &h, sizeof h, offsetof(file_header, data_crc), offsetof(file_header, header_crc), emit_data, d);
}

// ---- reading ------------------------------------------------------------------------------------------------------
typedef struct layout {
    file_header h;
    const float *pos, *nrm, *uv, *col, *value, *scale;
    const uint32_t *idx, *index;
    const prt_file_surface *surf;
    const uint64_t *row_start;
    const uint8_t *codes;
} layout;

static bool all_finite(const float *x, uint64_t n)
{
    for (uint64_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return false;
    return true;
}

static prt_cache_status check_header(const uint8_t *bytes, size_t size, file_header *h, char *why, size_t cap)
{
    if (size < sizeof *h) {
        prt_say(why, cap, "%zu bytes: too short for a Haar transport cache", size);
        return PRT_CACHE_CORRUPT;
    }
    memcpy(h, bytes, sizeof *h);
    if (memcmp(h->magic, MAGIC, 8)) {
        prt_say(why, cap, "not a bounce Haar transport cache (bad magic)");
        return PRT_CACHE_CORRUPT;
    }
    if (h->version != PRT_HAAR_CACHE_VERSION) {
        prt_say(why, cap, "Haar cache format version %u, this bounce reads version %u", h->version, PRT_HAAR_CACHE_VERSION);
        return PRT_CACHE_CORRUPT;
    }
    uint32_t stored = h->header_crc;
    h->header_crc = 0;
    bool crc_ok = h->header_bytes == sizeof *h && crc32_bytes(0, h, sizeof *h) == stored;
    h->header_crc = stored;
    if (!crc_ok) {
        prt_say(why, cap, "header checksum mismatch");
        return PRT_CACHE_CORRUPT;
    }
    bool ir = h->transport == PRT_INTERREFLECTED;
    if (h->transport < 0 || h->transport >= PRT_TRANSPORT_COUNT || (h->transport != PRT_UNSHADOWED && h->transport != PRT_SHADOWED && !ir) ||
        (ir ? h->bounces < 0 || h->bounces > PRT_MAX_BOUNCES : h->bounces != 0) || !haar_size_valid(h->cube_size) ||
        !(h->energy_drop >= 0 && h->energy_drop < 1) || (h->bits != 0 && h->bits != 8 && h->bits != 16) ||
        h->channels != (ir && h->bounces > 0 ? 3u : 1u) || h->coeff_count != 6 * h->cube_size * h->cube_size ||
        !isfinite(h->max_edge_m)) {
        prt_say(why, cap, "header settings out of range (transport %d, R %u, bits %d, channels %u)", h->transport, h->cube_size, h->bits,
            h->channels);
        return PRT_CACHE_CORRUPT;
    }
    if (h->vertex_count < 1 || h->vertex_count > MAX_VERTICES || h->index_count < 3 || h->index_count % 3 || h->surface_count < 1 ||
        h->surface_count > MAX_SURFACES || h->entry_count > (uint64_t)h->vertex_count * h->coeff_count) {
        prt_say(why, cap, "header counts out of range (%u vertices, %u indices, %u surfaces, %llu entries)", h->vertex_count, h->index_count,
            h->surface_count, (unsigned long long)h->entry_count);
        return PRT_CACHE_CORRUPT;
    }
    uint64_t mb = prt_mesh_section_bytes(h->vertex_count, h->index_count, h->surface_count), rb = rows_bytes(h->vertex_count, h->entry_count, h->bits, h->channels);
    if (h->mesh_bytes != mb || h->rows_bytes != rb || h->data_bytes != mb + rb) {
        prt_say(why, cap, "section sizes do not match the counts");
        return PRT_CACHE_CORRUPT;
    }
    if ((uint64_t)size != sizeof *h + h->data_bytes) {
        prt_say(why, cap, "%zu bytes, the header says %llu (%s)", size, (unsigned long long)(sizeof *h + h->data_bytes),
            (uint64_t)size < sizeof *h + h->data_bytes ? "truncated" : "trailing data");
        return PRT_CACHE_CORRUPT;
    }
    if (crc32_bytes(0, bytes + sizeof *h, (size_t)h->data_bytes) != h->data_crc) {
        prt_say(why, cap, "data checksum mismatch");
        return PRT_CACHE_CORRUPT;
    }
    return PRT_CACHE_OK;
}

// The mesh and rows can be used safely (the CRC says only that they are what was written).
static prt_cache_status check_content(const layout *L, char *why, size_t cap)
{
    const file_header *h = &L->h;
    uint64_t v = h->vertex_count;
    if (!all_finite(L->pos, v * 3) || !all_finite(L->uv, v * 2) || !all_finite(L->col, v * 4)) {
        prt_say(why, cap, "non-finite vertex data");
        return PRT_CACHE_CORRUPT;
    }
    for (uint64_t i = 0; i < v; i++) {
        const float *n = L->nrm + 3 * i;
        double l = sqrt((double)n[0] * n[0] + (double)n[1] * n[1] + (double)n[2] * n[2]);
        if (!(fabs(l - 1) < 1e-3)) {
            prt_say(why, cap, "vertex %llu: normal of length %g", (unsigned long long)i, l);
            return PRT_CACHE_CORRUPT;
        }
    }
    uint32_t next_index = 0, next_vertex = 0;
    for (uint32_t s = 0; s < h->surface_count; s++) {
        prt_file_surface fs;
        memcpy(&fs, &L->surf[s], sizeof fs);
        if (fs.first_index != next_index || fs.index_count % 3 || fs.index_count > h->index_count - fs.first_index ||
            fs.first_vertex != next_vertex || fs.vertex_count > h->vertex_count - fs.first_vertex || fs.material < 0 ||
            !memchr(fs.name, 0, sizeof fs.name)) {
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
    if (next_index != h->index_count || next_vertex != h->vertex_count) {
        prt_say(why, cap, "surfaces do not cover the mesh");
        return PRT_CACHE_CORRUPT;
    }
    if (L->row_start[0] != 0 || L->row_start[v] != h->entry_count) {
        prt_say(why, cap, "row offsets do not cover the %llu entries", (unsigned long long)h->entry_count);
        return PRT_CACHE_CORRUPT;
    }
    for (uint64_t i = 0; i < v; i++) {
        uint64_t a = L->row_start[i], b = L->row_start[i + 1];
        if (b < a || b > h->entry_count || b - a > h->coeff_count) {
            prt_say(why, cap, "vertex %llu: row offsets out of order", (unsigned long long)i);
            return PRT_CACHE_CORRUPT;
        }
        for (uint64_t e = a; e < b; e++)
            if (L->index[e] >= h->coeff_count || (e > a && L->index[e] <= L->index[e - 1])) {
                prt_say(why, cap, "vertex %llu: coefficient indices not ascending below %u", (unsigned long long)i, h->coeff_count);
                return PRT_CACHE_CORRUPT;
            }
    }
    if (h->bits == 0 && !all_finite(L->value, h->entry_count * h->channels)) {
        prt_say(why, cap, "non-finite transport");
        return PRT_CACHE_CORRUPT;
    }
    if (h->bits) {
        int qmax = basis_row_qmax(h->bits);
        for (uint64_t i = 0; i < v * h->channels; i++)
            if (!isfinite(L->scale[i]) || L->scale[i] < 0) {
                prt_say(why, cap, "vertex %llu: bad row scale", (unsigned long long)(i / h->channels));
                return PRT_CACHE_CORRUPT;
            }
        for (uint64_t e = 0; e < h->entry_count * h->channels; e++) {
            int c = h->bits == 8 ? ((const int8_t *)L->codes)[e] : ((const int16_t *)L->codes)[e];
            if (c < -qmax || c > qmax) {
                prt_say(why, cap, "code %d of entry %llu outside +-%d", c, (unsigned long long)e, qmax);
                return PRT_CACHE_CORRUPT;
            }
        }
    }
    return PRT_CACHE_OK;
}

prt_cache_status prt_haar_cache_validate(const uint8_t *bytes, size_t size, char *why, size_t cap)
{
    layout L;
    prt_cache_status st = check_header(bytes, size, &L.h, why, cap);
    if (st != PRT_CACHE_OK) return st;
    const uint8_t *p = bytes + sizeof L.h;
    uint64_t v = L.h.vertex_count, n = L.h.entry_count;
    L.pos = (const float *)p, p += prt_pad8(v * 12);
    L.nrm = (const float *)p, p += prt_pad8(v * 12);
    L.uv = (const float *)p, p += prt_pad8(v * 8);
    L.col = (const float *)p, p += prt_pad8(v * 16);
    L.idx = (const uint32_t *)p, p += prt_pad8((uint64_t)L.h.index_count * 4);
    L.surf = (const prt_file_surface *)p, p += prt_pad8((uint64_t)L.h.surface_count * sizeof(prt_file_surface));
    L.row_start = (const uint64_t *)p, p += prt_pad8((v + 1) * 8);
    L.index = (const uint32_t *)p, p += prt_pad8(n * 4);
    L.value = L.h.bits ? NULL : (const float *)p;
    L.codes = L.h.bits ? p : NULL;
    p += L.h.bits ? prt_pad8(n * L.h.channels * (uint64_t)L.h.bits / 8) : prt_pad8(n * L.h.channels * 4);
    L.scale = L.h.bits ? (const float *)p : NULL;
    return check_content(&L, why, cap);
}

static void *copy_of(const void *src, size_t n)
{
    void *p = malloc(n ? n : 1);
    if (p) memcpy(p, src, n);
    return p;
}

// The prt_haar_data of a validated file (bytes checked by prt_haar_cache_validate).
static bool unpack(const uint8_t *bytes, prt_haar_data *d)
{
    file_header h;
    memcpy(&h, bytes, sizeof h);
    const uint8_t *p = bytes + sizeof h;
    uint64_t v = h.vertex_count, n = h.entry_count;
    prt_mesh *m = &d->mesh;
    m->vertex_count = h.vertex_count, m->index_count = h.index_count, m->surface_count = h.surface_count;
    m->positions = copy_of(p, v * 12), p += prt_pad8(v * 12);
    m->normals = copy_of(p, v * 12), p += prt_pad8(v * 12);
    m->texcoords = copy_of(p, v * 8), p += prt_pad8(v * 8);
    m->colors = copy_of(p, v * 16), p += prt_pad8(v * 16);
    m->indices = copy_of(p, (size_t)h.index_count * 4), p += prt_pad8((uint64_t)h.index_count * 4);
    const prt_file_surface *fsurf = (const prt_file_surface *)p;
    p += prt_pad8((uint64_t)h.surface_count * sizeof(prt_file_surface));
    m->surfaces = calloc(h.surface_count, sizeof *m->surfaces);
    m->albedo_exponent = calloc(v * 4, sizeof(float));
    d->row_start = copy_of(p, (v + 1) * 8), p += prt_pad8((v + 1) * 8);
    d->index = copy_of(p, n * 4), p += prt_pad8(n * 4);
    const uint64_t ch = h.channels, nc = n * ch;
    d->value = malloc(nc ? nc * 4 : 1);
    if (h.bits) {
        d->code = malloc(nc ? nc * 2 : 1);
        const uint8_t *codes = p;
        p += prt_pad8(nc * (uint64_t)h.bits / 8);
        d->scale = copy_of(p, v * ch * 4);
        if (d->code && d->value && d->scale && d->row_start)
            for (uint32_t i = 0; i < h.vertex_count; i++)
                for (uint64_t c = 0; c < ch; c++) {
                    double q = (double)d->scale[i * ch + c] / basis_row_qmax(h.bits);
                    for (uint64_t e = d->row_start[i] * ch + c; e < d->row_start[i + 1] * ch; e += ch) {
                        d->code[e] = h.bits == 8 ? ((const int8_t *)codes)[e] : ((const int16_t *)codes)[e];
                        d->value[e] = (float)(d->code[e] * q);
                    }
                }
    } else if (d->value) {
        memcpy(d->value, p, nc * 4);
    }
    if (!m->positions || !m->normals || !m->texcoords || !m->colors || !m->indices || !m->surfaces || !m->albedo_exponent ||
        !d->row_start || !d->index || !d->value || (h.bits && (!d->code || !d->scale)))
        return false;
    for (uint32_t i = 0; i < h.surface_count; i++) {
        prt_file_surface fs;
        memcpy(&fs, &fsurf[i], sizeof fs);
        scene_surface *sf = &m->surfaces[i];
        snprintf(sf->name, sizeof sf->name, "%s", fs.name);
        sf->first_index = fs.first_index, sf->index_count = fs.index_count;
        sf->first_vertex = fs.first_vertex, sf->vertex_count = fs.vertex_count, sf->material = fs.material;
    }
    d->settings = (prt_haar_settings){.transport = (prt_transport)h.transport, .bounces = h.bounces, .cube_size = h.cube_size,
                                      .energy_drop = h.energy_drop, .bits = h.bits, .max_edge_m = h.max_edge_m,
                                      .max_vertices = h.max_vertices};
    d->scene_hash = h.scene_hash, d->channels = h.channels, d->coeff_count = h.coeff_count, d->entry_count = n;
    d->bake_s = h.bake_s;
    return true;
}

prt_cache_status prt_haar_cache_read(const char *path, const scene *s, const prt_haar_settings *want, prt_haar_data *out, char *why,
                                     size_t cap)
{
    memset(out, 0, sizeof *out);
    uint8_t *bytes = NULL;
    size_t size = 0;
    prt_cache_status status = prt_file_read_all(path, &bytes, &size, why, cap);
    if (status != PRT_CACHE_OK) return status;
    status = prt_haar_cache_validate(bytes, size, why, cap);
    file_header h;
    if (status == PRT_CACHE_OK) {
        memcpy(&h, bytes, sizeof h);
        float want_edge = want->max_edge_m < 0 ? -1.0f : want->max_edge_m;
        status = PRT_CACHE_STALE;
        if (h.scene_hash != s->content_hash)
            prt_say(why, cap, "baked for another scene (content hash %016llx, this scene %016llx)", (unsigned long long)h.scene_hash,
                (unsigned long long)s->content_hash);
        else if (h.transport != (int)want->transport || h.bounces != want->bounces || h.cube_size != want->cube_size ||
                 h.energy_drop != want->energy_drop || h.bits != want->bits || h.max_edge_m != want_edge ||
                 h.max_vertices != want->max_vertices)
            prt_say(why, cap, "baked with other settings (%s, %d bounces, R %u, threshold %g, %d bits, max edge %g, max vertices %u)",
                prt_transport_name(h.transport), h.bounces, h.cube_size, h.energy_drop, h.bits, h.max_edge_m, h.max_vertices);
        else
            status = PRT_CACHE_OK;
    }
    if (status == PRT_CACHE_OK) {
        const prt_file_surface *fsurf = (const prt_file_surface *)(bytes + sizeof h + prt_pad8((uint64_t)h.vertex_count * 12) * 2 +
                                                           prt_pad8((uint64_t)h.vertex_count * 8) + prt_pad8((uint64_t)h.vertex_count * 16) +
                                                           prt_pad8((uint64_t)h.index_count * 4));
        for (uint32_t i = 0; i < h.surface_count && status == PRT_CACHE_OK; i++) {
            int32_t mat;
            memcpy(&mat, (const uint8_t *)&fsurf[i] + offsetof(prt_file_surface, material), sizeof mat);
            if ((uint32_t)mat >= s->material_count) {
                prt_say(why, cap, "surface %u uses material %d, the scene has %u", i, mat, s->material_count);
                status = PRT_CACHE_CORRUPT;
            }
        }
    }
    if (status == PRT_CACHE_OK && (!unpack(bytes, out) || prt_mesh_derive(s, &out->mesh) != BN_OK)) {
        prt_haar_data_free(out);
        prt_say(why, cap, "out of memory");
        status = PRT_CACHE_CORRUPT;
    }
    free(bytes);
    return status;
}

bool prt_haar_cache_default_path(const scene *s, const prt_haar_settings *st, char *out, size_t cap)
{
    // The SH cache's folder, a name of its own.
    char sh_path[1024];
    if (!prt_cache_folder(s, sh_path, sizeof sh_path)) return false;
    uint64_t key = HASH64_INIT;
    uint64_t fields[7] = {(uint64_t)st->transport, (uint64_t)st->bounces, st->cube_size, 0, (uint64_t)st->bits, 0, st->max_vertices};
    memcpy(&fields[3], &st->energy_drop, 8);
    float e = st->max_edge_m < 0 ? -1.0f : st->max_edge_m;
    memcpy(&fields[5], &e, 4);
    key = hash64(key, fields, sizeof fields);
    int n = snprintf(out, cap, "%s/%016llx-haar-%s-%016llx.prth", sh_path, (unsigned long long)s->content_hash,
                     prt_transport_name(st->transport), (unsigned long long)key);
    return n > 0 && (size_t)n < cap;
}
