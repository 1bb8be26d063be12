// glTF 2.0 loading (docs/scenes.md lists every check). The steps, each in its own file (gltf_internal.h):
//  1. read the file (max_bytes), split and check a .glb container; refuse a BOM and JSON nested too deep before
//     tinygltf sees the JSON (this file);
//  2. parse with tinygltf through the shim (gltf.cpp), which keeps URIs inside the scene's folder and refuses
//     unsupported required extensions whether or not tinygltf could parse the rest;
//  3. check the document: version, then every object of the kinds the loader uses, whether or not the scene uses
//     it (buffers, views, accessors incl. sparse indices, meshes, nodes and their hierarchy, scenes, materials,
//     textures, samplers, images, cameras, lights) (gltf_check.c);
//  4. convert the materials, decoding the textures they use (gltf_material.c);
//  5. flatten the default scene: world matrices composed down the node tree (in double), vertices transformed,
//     normals by the inverse transpose (generated, area-weighted, when absent), winding flipped under a negative
//     determinant, strips and fans triangulated, index values checked (gltf_flatten.c);
//  6. refuse a scene that has no triangle to draw.
// The first problem found is logged as one line "<path>: <problem>" and the load returns BN_EINPUT (bad or
// unsupported input) or BN_EFAIL (out of memory).
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "scene/gltf_internal.h"
#include "scene/scene_internal.h"

#define DEFAULT_MAX_BYTES (2ull << 30)

const char *const gltf_supported_extensions[] = {"KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_unlit",
                                                 "KHR_materials_anisotropy", "KHR_texture_transform", NULL};

bool gltf_is_supported_extension(const char *e)
{
    for (const char *const *s = gltf_supported_extensions; *s; s++)
        if (strcmp(*s, e) == 0) return true;
    return false;
}

bn_result gltf_fail(loader *L, bn_result r, const char *fmt, ...)
{
    if (L->failed) return r;
    L->failed = true;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    log_error("%s: %s", L->path, msg);
    if (L->opts && L->opts->error && L->opts->error_cap) {
        // The same line as logged: control characters from the file escaped (log_escape).
        char line[1100];
        snprintf(line, sizeof line, "%s: %s", L->path, msg);
        log_escape(line, L->opts->error, L->opts->error_cap);
    }
    return r;
}

void gltf_note(loader *L, const char *fmt, ...)
{
    if (!L->verbose) return;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    log_info("%s: %s", L->path, msg);
}

// ---------------------------------------------------------------------------------------------------------------
// 1. .glb container (glTF 2.0 spec, "Binary glTF Layout")

static bn_result glb_split(loader *L, const uint8_t *data, size_t size, const uint8_t **json, size_t *json_size,
                           const uint8_t **bin, size_t *bin_size)
{
    *json = *bin = NULL;
    *json_size = *bin_size = 0;
    uint32_t magic, version, length;
    CHECK_OR_FAIL(size >= 12, "not a .glb file: %zu bytes, shorter than the 12-byte header", size);
    memcpy(&magic, data, 4), memcpy(&version, data + 4, 4), memcpy(&length, data + 8, 4);
    CHECK_OR_FAIL(magic == 0x46546C67u, "not a .glb file (bad magic)");
    CHECK_OR_FAIL(version == 2, "unsupported .glb container version %u (only 2)", version);
    CHECK_OR_FAIL(length >= 12 && length <= size, ".glb header length %u does not fit the file size %zu", length, size);
    if (length < size) gltf_note(L, ".glb: %zu bytes after the end of the GLB stream ignored", size - length);
    size = length;
    size_t pos = 12;
    int chunk = 0;
    while (pos < size) {
        CHECK_OR_FAIL(size - pos >= 8, ".glb chunk %d: header truncated at byte %zu", chunk, pos);
        uint32_t clen, ctype;
        memcpy(&clen, data + pos, 4), memcpy(&ctype, data + pos + 4, 4);
        CHECK_OR_FAIL(clen % 4 == 0, ".glb chunk %d: length %u is not a multiple of 4", chunk, clen);
        CHECK_OR_FAIL(clen <= size - pos - 8, ".glb chunk %d: length %u runs past the end of the file", chunk, clen);
        const uint8_t *cdata = data + pos + 8;
        if (chunk == 0) {
            CHECK_OR_FAIL(ctype == 0x4E4F534Au, ".glb: the first chunk is not JSON");
            CHECK_OR_FAIL(clen > 0, ".glb: empty JSON chunk");
            *json = cdata, *json_size = clen;
        } else if (ctype == 0x4E4F534Au) {
            return gltf_fail(L, BN_EINPUT, ".glb: more than one JSON chunk");
        } else if (ctype == 0x004E4942u) {
            CHECK_OR_FAIL(chunk == 1, ".glb: the BIN chunk is not the second chunk");
            CHECK_OR_FAIL(clen > 0, ".glb: empty BIN chunk");
            *bin = cdata, *bin_size = clen;
        } // chunks of other types are skipped, as the spec requires
        pos += 8 + (size_t)clen;
        chunk++;
    }
    CHECK_OR_FAIL(*json, ".glb: no JSON chunk");
    return BN_OK;
}

// ---------------------------------------------------------------------------------------------------------------
// Before tinygltf: the deepest nesting of arrays and objects. tinygltf 2.7 converts extras and extensions
// recursively and overflows the stack on deeply nested JSON (a 100 kB file of nested arrays crashes it), and it
// offers no depth limit, so the bytes are counted here (strings skipped); glTF itself nests about 6 deep.
#define JSON_MAX_DEPTH 256
static bool json_depth_ok(const uint8_t *json, size_t size)
{
    long depth = 0;
    bool in_string = false;
    for (size_t i = 0; i < size; i++) {
        uint8_t c = json[i];
        if (in_string) {
            if (c == '\\') i++;
            else if (c == '"') in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > JSON_MAX_DEPTH) return false;
        } else if (c == ']' || c == '}') {
            depth--;
        }
    }
    return true;
}

bn_result scene_load(const char *path, const scene_load_opts *opts, scene *out)
{
    memset(out, 0, sizeof *out);
    loader L = {0};
    L.path = path;
    L.opts = opts;
    L.max_bytes = opts && opts->max_bytes ? opts->max_bytes : DEFAULT_MAX_BYTES;
    L.verbose = (opts && opts->verbose) || log_is_verbose();
    L.default_material = -1;
    L.s = out;
    if (opts && opts->error && opts->error_cap) opts->error[0] = 0;

    uint8_t *file = NULL;
    size_t size = 0;
    bn_result r = file_read_all(path, (size_t)(L.max_bytes < SIZE_MAX ? L.max_bytes : SIZE_MAX), &file, &size);
    if (r) {
        if (opts && opts->error && opts->error_cap) snprintf(opts->error, opts->error_cap, "%s: cannot read the file", path);
        return r;
    }
    // Binary by its magic number (a .glb renamed .gltf still loads), else by its extension (so that a broken .glb
    // gets the container's messages).
    bool binary = (size >= 4 && !memcmp(file, "glTF", 4)) || path_has_extension(path, ".glb");
    const uint8_t *json = file, *bin = NULL;
    size_t json_size = size, bin_size = 0;
    if (binary && (r = glb_split(&L, file, size, &json, &json_size, &bin, &bin_size))) {
        free(file);
        return r;
    }
    if (json_size >= 3 && json[0] == 0xEF && json[1] == 0xBB && json[2] == 0xBF) {
        free(file);
        return gltf_fail(&L, BN_EINPUT, "the JSON starts with a byte order mark (glTF requires UTF-8 without BOM)");
    }
    if (!json_depth_ok(json, json_size)) {
        free(file);
        return gltf_fail(&L, BN_EINPUT, "JSON nested deeper than %d levels", JSON_MAX_DEPTH);
    }
    char base_dir[4096], err[512], warn[512], ext[128];
    path_dirname(path, base_dir, sizeof base_dir);
    gltf_doc doc;
    if (!gltf_doc_parse(json, json_size, binary, bin, bin_size, base_dir, L.max_bytes, gltf_supported_extensions, &doc, err,
                        sizeof err, warn, sizeof warn, ext, sizeof ext)) {
        free(file);
        if (*ext)
            return gltf_fail(&L, BN_EINPUT, "requires the unsupported glTF extension %s (supported: " GLTF_SUPPORTED_EXTENSIONS ")", ext);
        return gltf_fail(&L, BN_EINPUT, "%s", *err ? err : "tinygltf could not parse the file");
    }
    free(file);
    if (*warn) gltf_note(&L, "tinygltf: %s", warn);
    L.d = &doc;
    scene_set_name(out->name, sizeof out->name, path);
    int *parent = malloc(((size_t)doc.node_count + 1) * sizeof *parent);
    L.index_stats = malloc(((size_t)doc.accessor_count + 1) * 2 * sizeof *L.index_stats);
    if (!parent || !L.index_stats) r = gltf_fail(&L, BN_EFAIL, "out of memory");
    for (int i = 0; !r && i < 2 * doc.accessor_count; i++) L.index_stats[i] = -1;
    if (!r) r = gltf_check_document(&L, parent);
    if (!r) r = gltf_convert_materials(&L);
    if (!r) r = gltf_flatten(&L, parent);
    if (!r && out->index_count == 0) r = gltf_fail(&L, BN_EINPUT, "nothing to draw: the scene has no triangles");
    if (!r) gltf_report_ignored_extensions(&L);
    free(parent);
    free(L.index_stats);
    free(L.texture_map);
    gltf_doc_free(&doc);
    if (r) {
        scene_free(out);
        return r;
    }
    scene_update_derived(out);
    return BN_OK;
}
