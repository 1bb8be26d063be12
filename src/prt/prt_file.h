// What the PRT file formats share (the SH cache prt_cache.c, the Haar cache prt_haar_cache.c, the part files of
// sharded bakes prt_part.c): sections padded to 8 bytes, the mesh section (positions, normals, texcoords, colours,
// indices, 84-byte surface records), the one-line reasons of the readers, and the writer that produces the data
// twice through one emitter (into the data CRC-32, then into the file) and renames the finished file into place.
#pragma once
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "core/log.h"
#include "prt/prt.h"

typedef struct prt_file_surface {
    uint32_t first_index, index_count, first_vertex, vertex_count;
    int32_t material;
    char name[64];
} prt_file_surface;
_Static_assert(sizeof(prt_file_surface) == 84, "PRT file surface record size");

static inline uint64_t prt_pad8(uint64_t n) { return (n + 7) & ~7ull; }
// Bytes of the mesh section of v vertices, i indices and s surfaces.
uint64_t prt_mesh_section_bytes(uint64_t v, uint64_t i, uint64_t s);
prt_file_surface prt_file_surface_of(const scene_surface *s);

// A reader's one-line reason (nothing when why is NULL).
void prt_say(char *why, size_t cap, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

typedef struct prt_emitter {
    FILE *f;       // NULL: the CRC only
    uint32_t crc;
    bool ok;
} prt_emitter;
void prt_emit(prt_emitter *e, const void *data, size_t n);
void prt_emit_pad(prt_emitter *e, uint64_t written); // zeros up to the next multiple of 8 after `written` bytes
static inline void prt_emit_padded(prt_emitter *e, const void *data, uint64_t n)
{
    prt_emit(e, data, (size_t)n);
    prt_emit_pad(e, n);
}
void prt_emit_mesh(prt_emitter *e, const prt_mesh *m);

// Writes header (header_bytes, with data_crc and header_crc fields at the given offsets) and the data `emit`
// produces from ctx to `path` through a temporary file (out_file: refused when it exists unless overwrite).
// The data CRC goes into the header, then the CRC of the header with its own field zero. One error line on failure.
typedef void (*prt_emit_fn)(prt_emitter *e, const void *ctx);
bn_result prt_file_write(const char *path, bool overwrite, void *header, size_t header_bytes, size_t data_crc_offset,
                         size_t header_crc_offset, prt_emit_fn emit, const void *ctx);

// The largest PRT file any reader accepts (a guard against absurd sizes, not a format limit).
#define PRT_FILE_MAX_BYTES (64ull << 30)
// The whole file at path into *bytes (malloc'd, free it) and *size: PRT_CACHE_MISSING where there is none,
// PRT_CACHE_CORRUPT (the reason in why) where it is not a readable regular file of a plausible size. Never blocks
// on a named pipe.
prt_cache_status prt_file_read_all(const char *path, uint8_t **bytes, size_t *size, char *why, size_t cap);
// The folder the default caches live in (prt_cache_default_path's, which makes it), into out; false without one.
bool prt_cache_folder(const scene *s, char *out, size_t cap);
