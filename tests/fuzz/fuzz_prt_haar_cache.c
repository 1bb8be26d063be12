// Fuzz target: the Haar transport cache reader (prt_haar_cache_validate on the bytes, prt_haar_cache_read on a file;
// src/prt/prt_haar.h). As for the SH cache, every input is tried as given and with both CRC-32s recomputed (data,
// then header), so mutations reach the checks of sizes, ranges and contents behind them; the scene and the settings
// asked for are the file's own (content hash and every setting read from its header, sixteen materials), so a file
// that passes every check is read all the way into a prt_haar_data. Besides the sanitizers, a cache that reads must
// have its rows inside the entry count with ascending indices below 6 R^2, and indices inside their surfaces.
#include "core/hash.h"
#include "fuzz.h"
#include "prt/prt_haar.h"

#define OFFSET_HEADER_CRC (PRT_HAAR_CACHE_OFFSET_DATA_CRC + 4u)

static void check_read(const prt_haar_data *d)
{
    const prt_mesh *m = &d->mesh;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        if (d->row_start[v] > d->row_start[v + 1] || d->row_start[v + 1] > d->entry_count) abort();
        for (uint64_t e = d->row_start[v]; e < d->row_start[v + 1]; e++)
            if (d->index[e] >= d->coeff_count || (e > d->row_start[v] && d->index[e] <= d->index[e - 1])) {
                fprintf(stderr, "fuzz_prt_haar_cache: row %u entry %llu index %u\n", v, (unsigned long long)e, d->index[e]);
                abort();
            }
    }
    for (uint32_t s = 0; s < m->surface_count; s++) {
        const scene_surface *f = &m->surfaces[s];
        for (uint32_t i = f->first_index; i < f->first_index + f->index_count; i++)
            if (m->indices[i] < f->first_vertex || m->indices[i] >= f->first_vertex + f->vertex_count) {
                fprintf(stderr, "fuzz_prt_haar_cache: index %u outside its surface\n", i);
                abort();
            }
    }
}

static void read_back(const uint8_t *data, size_t size)
{
    char why[256];
    prt_haar_cache_validate(data, size, why, sizeof why);
    if (size < PRT_HAAR_CACHE_HEADER_BYTES) return;
    const char *path = fuzz_write_input(data, size, ".prth");
    if (!path) return;
    scene sc;
    memset(&sc, 0, sizeof sc);
    scene_material mats[16];
    memset(mats, 0, sizeof mats);
    for (int i = 0; i < 16; i++) {
        scene_material_defaults(&mats[i], "m");
        for (int k = 0; k < 4; k++) mats[i].base_color[k] = 0.5f;
        mats[i].metallic = 0, mats[i].roughness = 0.5f;
    }
    sc.materials = mats, sc.material_count = 16;
    // The header's own scene hash and settings (file_header in prt_haar_cache.c: offsets 16 .. 56).
    prt_haar_settings want;
    int32_t transport, bounces, bits;
    memcpy(&sc.content_hash, data + 16, 8);
    memcpy(&transport, data + 24, 4), memcpy(&bounces, data + 28, 4), memcpy(&bits, data + 32, 4);
    memcpy(&want.cube_size, data + 36, 4), memcpy(&want.energy_drop, data + 40, 8);
    memcpy(&want.max_edge_m, data + 48, 4), memcpy(&want.max_vertices, data + 52, 4);
    want.transport = (prt_transport)(transport >= 0 && transport < PRT_TRANSPORT_COUNT ? transport : 0);
    want.bounces = bounces, want.bits = bits;
    prt_haar_data d;
    prt_cache_status st = prt_haar_cache_read(path, &sc, &want, &d, why, sizeof why);
    if (getenv("BOUNCE_FUZZ_LOG")) fprintf(stderr, "fuzz_prt_haar_cache: status %d%s%s\n", st, st ? ": " : "", st ? why : "");
    if (st != PRT_CACHE_OK) return;
    check_read(&d);
    prt_haar_data_free(&d);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_quiet_log();
    read_back(data, size);
    if (size < PRT_HAAR_CACHE_HEADER_BYTES) return 0;
    uint8_t *fixed = malloc(size);
    if (!fixed) return 0;
    memcpy(fixed, data, size);
    uint32_t crc = crc32_bytes(0, fixed + PRT_HAAR_CACHE_HEADER_BYTES, size - PRT_HAAR_CACHE_HEADER_BYTES), zero = 0;
    memcpy(fixed + PRT_HAAR_CACHE_OFFSET_DATA_CRC, &crc, 4);
    memcpy(fixed + OFFSET_HEADER_CRC, &zero, 4);
    crc = crc32_bytes(0, fixed, PRT_HAAR_CACHE_HEADER_BYTES);
    memcpy(fixed + OFFSET_HEADER_CRC, &crc, 4);
    read_back(fixed, size);
    free(fixed);
    return 0;
}
