// The shared pieces of the PRT file formats (prt_file.h).
#include "prt/prt_file.h"

#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/hash.h"
#include "core/util.h"

uint64_t prt_mesh_section_bytes(uint64_t v, uint64_t i, uint64_t s)
{
    return prt_pad8(v * 12) * 2 + prt_pad8(v * 8) + prt_pad8(v * 16) + prt_pad8(i * 4) + prt_pad8(s * sizeof(prt_file_surface));
}

prt_file_surface prt_file_surface_of(const scene_surface *s)
{
    prt_file_surface fs = {s->first_index, s->index_count, s->first_vertex, s->vertex_count, s->material, {0}};
    snprintf(fs.name, sizeof fs.name, "%s", s->name);
    return fs;
}

void prt_say(char *why, size_t cap, const char *fmt, ...)
{
    if (!why || !cap) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, cap, fmt, ap);
    va_end(ap);
}

void prt_emit(prt_emitter *e, const void *data, size_t n)
{
    if (!n) return;
    e->crc = crc32_bytes(e->crc, data, n);
    if (e->f && fwrite(data, 1, n, e->f) != n) e->ok = false;
}

void prt_emit_pad(prt_emitter *e, uint64_t written)
{
    static const uint8_t zeros[8];
    prt_emit(e, zeros, (size_t)(prt_pad8(written) - written));
}

void prt_emit_mesh(prt_emitter *e, const prt_mesh *m)
{
    uint64_t v = m->vertex_count;
    prt_emit_padded(e, m->positions, v * 12);
    prt_emit_padded(e, m->normals, v * 12);
    prt_emit_padded(e, m->texcoords, v * 8);
    prt_emit_padded(e, m->colors, v * 16);
    prt_emit_padded(e, m->indices, (uint64_t)m->index_count * 4);
    for (uint32_t i = 0; i < m->surface_count; i++) {
        prt_file_surface fs = prt_file_surface_of(&m->surfaces[i]);
        prt_emit(e, &fs, sizeof fs);
    }
    prt_emit_pad(e, (uint64_t)m->surface_count * sizeof(prt_file_surface));
}

bn_result prt_file_write(const char *path, bool overwrite, void *header, size_t header_bytes, size_t data_crc_offset,
                         size_t header_crc_offset, prt_emit_fn emit, const void *ctx)
{
    uint8_t *h = header;
    prt_emitter e = {.ok = true};
    emit(&e, ctx);
    uint32_t zero = 0, crc = e.crc;
    memcpy(h + data_crc_offset, &crc, 4);
    memcpy(h + header_crc_offset, &zero, 4);
    crc = crc32_bytes(0, h, header_bytes);
    memcpy(h + header_crc_offset, &crc, 4);
    out_file o;
    bn_result r = out_file_begin(&o, path, overwrite);
    if (r) return r;
    FILE *f = fopen(o.tmp_path, "wb");
    if (f) {
        e = (prt_emitter){.f = f, .ok = e.ok && fwrite(h, header_bytes, 1, f) == 1};
        emit(&e, ctx);
        if (fclose(f) != 0) e.ok = false;
    }
    if (!f || !e.ok) {
        log_error("%s: write failed: %s", path, f ? strerror(errno) : "cannot create the file");
        out_file_abort(&o);
        return BN_EFAIL;
    }
    return out_file_commit(&o);
}

prt_cache_status prt_file_read_all(const char *path, uint8_t **bytes, size_t *size, char *why, size_t cap)
{
    *bytes = NULL, *size = 0;
    char problem[128];
    FILE *f = file_open_regular(path, problem, sizeof problem); // never blocks on a named pipe
    if (!f) {
        int e = errno;
        prt_say(why, cap, "%s", problem);
        return e == ENOENT ? PRT_CACHE_MISSING : PRT_CACHE_CORRUPT;
    }
    struct stat st;
    bool ok = fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && (uint64_t)st.st_size <= PRT_FILE_MAX_BYTES;
    if (ok) {
        *size = (size_t)st.st_size;
        *bytes = malloc(*size ? *size : 1);
        ok = *bytes && fread(*bytes, 1, *size, f) == *size;
    }
    fclose(f);
    if (ok) return PRT_CACHE_OK;
    free(*bytes);
    *bytes = NULL, *size = 0;
    prt_say(why, cap, "not a readable regular file of a plausible size");
    return PRT_CACHE_CORRUPT;
}

bool prt_cache_folder(const scene *s, char *out, size_t cap)
{
    prt_settings sh;
    prt_settings_default(&sh, PRT_SHADOWED);
    if (!prt_cache_default_path(s, &sh, out, cap)) return false;
    char *slash = strrchr(out, '/');
    if (!slash) return false;
    *slash = 0;
    return true;
}
