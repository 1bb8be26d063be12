// Fuzz target: the part-file reader of sharded bakes (prt_part_read, src/prt/prt_part.h). As for the cache, every
// input is tried as given and with both CRC-32s recomputed (data, then header), so mutations reach the checks of
// settings, ranges, sizes and the mesh behind them. Besides the sanitizers, a part that reads must have its range
// inside the mesh, its transport of the range's size, and on part 0 indices inside their surfaces' vertices.
#include "core/hash.h"
#include "fuzz.h"
#include "prt/prt_part.h"

#define OFFSET_DATA_CRC 248u
#define OFFSET_HEADER_CRC 252u

static void read_back(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write_input(data, size, ".prt");
    if (!path) return;
    prt_part p;
    char why[256];
    prt_cache_status st = prt_part_read(path, &p, why, sizeof why);
    if (getenv("BOUNCE_FUZZ_LOG")) fprintf(stderr, "fuzz_prt_part: status %d%s%s\n", st, st ? ": " : "", st ? why : "");
    if (st != PRT_CACHE_OK) return;
    const prt_mesh *m = &p.data.mesh;
    if (p.index >= p.count || p.first > p.end || p.end > m->vertex_count || !p.data.diffuse) {
        fprintf(stderr, "fuzz_prt_part: part %u of %u, range %u..%u of %u vertices\n", p.index, p.count, p.first, p.end, m->vertex_count);
        abort();
    }
    // The last value of the range is readable (ASan catches a short array).
    size_t nd = prt_diffuse_floats(p.data.settings.order, p.data.channels) * (p.end - p.first);
    volatile float last = nd ? p.data.diffuse[nd - 1] : 0;
    (void)last;
    for (uint32_t s = 0; m->positions && s < m->surface_count; s++) {
        const scene_surface *f = &m->surfaces[s];
        for (uint32_t i = f->first_index; i < f->first_index + f->index_count; i++)
            if (m->indices[i] < f->first_vertex || m->indices[i] >= f->first_vertex + f->vertex_count) {
                fprintf(stderr, "fuzz_prt_part: index %u outside its surface\n", i);
                abort();
            }
    }
    prt_part_free(&p);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_quiet_log();
    read_back(data, size);
    if (size < PRT_PART_HEADER_BYTES) return 0;
    uint8_t *fixed = malloc(size);
    if (!fixed) return 0;
    memcpy(fixed, data, size);
    uint32_t crc = crc32_bytes(0, fixed + PRT_PART_HEADER_BYTES, size - PRT_PART_HEADER_BYTES), zero = 0;
    memcpy(fixed + OFFSET_DATA_CRC, &crc, 4);
    memcpy(fixed + OFFSET_HEADER_CRC, &zero, 4);
    crc = crc32_bytes(0, fixed, PRT_PART_HEADER_BYTES);
    memcpy(fixed + OFFSET_HEADER_CRC, &crc, 4);
    read_back(fixed, size);
    free(fixed);
    return 0;
}
