// Fuzz target: the PRT cache reader (prt_cache_validate on the bytes, prt_cache_read_any on a file). Random bytes
// rarely pass the two CRC-32s, so every input is tried twice: as given, and with both checksums recomputed
// (data first, then the header's), which lets the fuzzer reach the checks of sizes, ranges and contents behind
// them. The scene handed to prt_cache_read_any has the file's own content hash and two materials, so a file that
// passes every check is read all the way into a prt_data. Besides the sanitizers, a cache that reads must have
// indices inside its surfaces' vertices.
#include "core/hash.h"
#include "fuzz.h"
#include "prt/prt.h"

static void read_back(const uint8_t *data, size_t size)
{
    char why[256];
    prt_cache_validate(data, size, why, sizeof why);
    if (size < PRT_CACHE_HEADER_BYTES) return;
    const char *path = fuzz_write_input(data, size, ".prt");
    if (!path) return;
    scene sc;
    memset(&sc, 0, sizeof sc);
    scene_material mats[2];
    memset(mats, 0, sizeof mats);
    for (int i = 0; i < 2; i++) {
        scene_material_defaults(&mats[i], "m");
        for (int k = 0; k < 4; k++) mats[i].base_color[k] = 0.5f;
        mats[i].metallic = 0, mats[i].roughness = 0.5f;
    }
    sc.materials = mats, sc.material_count = 2;
    memcpy(&sc.content_hash, data + 16, 8); // file_header.scene_hash
    int32_t transport;
    memcpy(&transport, data + 28, 4);
    if (transport < 0 || transport >= PRT_TRANSPORT_COUNT) transport = 0;
    prt_data d;
    prt_cache_status st = prt_cache_read_any(path, &sc, (prt_transport)transport, 1, -1, &d, why, sizeof why);
    if (getenv("BOUNCE_FUZZ_LOG")) fprintf(stderr, "fuzz_prt_cache: status %d%s%s\n", st, st ? ": " : "", st ? why : "");
    if (st != PRT_CACHE_OK) return;
    const prt_mesh *m = &d.mesh;
    for (uint32_t s = 0; s < m->surface_count; s++) {
        const scene_surface *f = &m->surfaces[s];
        for (uint32_t i = f->first_index; i < f->first_index + f->index_count; i++)
            if (m->indices[i] < f->first_vertex || m->indices[i] >= f->first_vertex + f->vertex_count) {
                fprintf(stderr, "fuzz_prt_cache: index %u outside its surface\n", i);
                abort();
            }
    }
    prt_data_free(&d);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_quiet_log();
    read_back(data, size);
    if (size < PRT_CACHE_HEADER_BYTES) return 0;
    uint8_t *fixed = malloc(size);
    if (!fixed) return 0;
    memcpy(fixed, data, size);
    uint32_t crc = crc32_bytes(0, fixed + PRT_CACHE_HEADER_BYTES, size - PRT_CACHE_HEADER_BYTES), zero = 0;
    memcpy(fixed + PRT_CACHE_OFFSET_DATA_CRC, &crc, 4);
    memcpy(fixed + PRT_CACHE_OFFSET_HEADER_CRC, &zero, 4);
    crc = crc32_bytes(0, fixed, PRT_CACHE_HEADER_BYTES);
    memcpy(fixed + PRT_CACHE_OFFSET_HEADER_CRC, &crc, 4);
    read_back(fixed, size);
    free(fixed);
    return 0;
}
