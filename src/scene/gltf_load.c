// glTF 2.0 loading: the checks tinygltf does not make, and the flattening of the default scene into a `scene`.
//
// Order of work (docs/scenes.md lists every check):
//  1. read the file (max_bytes), split and check a .glb container; refuse a BOM, JSON nested too deep and
//     unsupported required extensions before tinygltf sees the JSON;
//  2. parse with tinygltf through the shim (gltf.cpp), which keeps URIs inside the scene's folder;
//  3. check the document: version, required extensions, then every object of the kinds the loader uses, whether
//     or not the scene uses it (buffers, views, accessors incl. sparse indices, meshes, nodes and their hierarchy,
//     scenes, materials, textures, samplers, images, cameras, lights);
//  4. flatten the default scene: world matrices composed down the node tree (in double), vertices transformed,
//     normals by the inverse transpose (generated, area-weighted, when absent), winding flipped under a negative
//     determinant, strips and fans triangulated, index values checked, textures decoded;
//  5. refuse a scene that has no triangle to draw.
// The first problem found is logged as one line "<path>: <problem>" and the load returns BN_EINPUT (bad or
// unsupported input) or BN_EFAIL (out of memory).
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <stb_image.h>

#include "core/util.h"
#include "image/image.h"
#include "scene/gltf.h"
#include "scene/scene.h"
#include "scene/scene_internal.h"

#define DEFAULT_MAX_BYTES (2ull << 30)

typedef struct loader {
    const char *path;
    const scene_load_opts *opts;
    uint64_t max_bytes;
    bool verbose;
    const gltf_doc *d;
    scene *s;
    bool failed;

    uint32_t vertex_cap;
    uint64_t index_cap;
    uint32_t surface_cap, light_cap, camera_cap;
    int *texture_map;   // glTF texture -> scene texture (-1 not yet, -2 none)
    int64_t *index_stats; // per accessor used as indices: {largest value, first restart position}, -1 = not yet
    uint64_t check_budget; // bytes the document checks may still read (see spend())
    int default_material; // scene index of the appended default material, -1 = not yet
    uint64_t out_bytes; // bytes of scene arrays produced so far (bounded by max_bytes)
} loader;

static bn_result fail(loader *L, bn_result r, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static bn_result fail(loader *L, bn_result r, const char *fmt, ...)
{
    if (L->failed) return r;
    L->failed = true;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    log_error("%s: %s", L->path, msg);
    if (L->opts && L->opts->error && L->opts->error_cap) snprintf(L->opts->error, L->opts->error_cap, "%s: %s", L->path, msg);
    return r;
}

static void note(loader *L, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void note(loader *L, const char *fmt, ...)
{
    if (!L->verbose) return;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    log_info("%s: %s", L->path, msg);
}

#define CHECK_OR_FAIL(cond, ...)                                     \
    do {                                                             \
        if (!(cond)) return fail(L, BN_EINPUT, __VA_ARGS__);         \
    } while (0)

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
    if (length < size) note(L, ".glb: %zu bytes after the end of the GLB stream ignored", size - length);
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
            return fail(L, BN_EINPUT, ".glb: more than one JSON chunk");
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
// 3. Document checks

#define SUPPORTED_EXTENSIONS "KHR_lights_punctual, KHR_materials_emissive_strength, KHR_materials_unlit"
static const char *const supported_extensions[] = {"KHR_lights_punctual", "KHR_materials_emissive_strength",
                                                   "KHR_materials_unlit", NULL};

static bool is_supported_extension(const char *e)
{
    for (const char *const *s = supported_extensions; *s; s++)
        if (strcmp(*s, e) == 0) return true;
    return false;
}

// ---------------------------------------------------------------------------------------------------------------
// 2a. Required extensions, found before tinygltf parses anything: tinygltf 2.7 fails on a Draco-compressed file
// before the loader could name the extension ("accessor[0] invalid bufferView"). A minimal scan of the top-level
// JSON object for "extensionsRequired"; malformed JSON is left to tinygltf to report.

typedef struct jscan {
    const char *p, *end;
} jscan;

static void js_ws(jscan *j)
{
    while (j->p < j->end && (*j->p == ' ' || *j->p == '\t' || *j->p == '\n' || *j->p == '\r')) j->p++;
}

// A string token (raw, escapes kept) -> [*b, *e); false when malformed.
static bool js_string(jscan *j, const char **b, const char **e)
{
    if (j->p >= j->end || *j->p != '"') return false;
    *b = ++j->p;
    while (j->p < j->end && *j->p != '"') j->p += *j->p == '\\' ? 2 : 1;
    if (j->p >= j->end) return false;
    *e = j->p++;
    return true;
}

static bool js_skip_value(jscan *j)
{
    js_ws(j);
    if (j->p >= j->end) return false;
    if (*j->p == '"') {
        const char *b, *e;
        return js_string(j, &b, &e);
    }
    if (*j->p == '{' || *j->p == '[') {
        long depth = 0;
        while (j->p < j->end) {
            char c = *j->p;
            if (c == '"') {
                const char *b, *e;
                if (!js_string(j, &b, &e)) return false;
                continue;
            }
            if (c == '{' || c == '[') depth++;
            else if (c == '}' || c == ']') depth--;
            j->p++;
            if (depth == 0) return true;
        }
        return false;
    }
    while (j->p < j->end && *j->p != ',' && *j->p != '}' && *j->p != ']') j->p++;
    return true;
}

// Deepest nesting of arrays and objects. tinygltf 2.7 converts extras and extensions recursively and overflows
// the stack on deeply nested JSON (a 100 kB file of nested arrays crashes it); glTF itself nests about 6 deep.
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

// The first unsupported extension named in the top-level "extensionsRequired" (copied into out), or false.
static bool first_unsupported_required(const uint8_t *json, size_t size, char *out, size_t cap)
{
    jscan j = {(const char *)json, (const char *)json + size};
    if (size >= 3 && json[0] == 0xEF && json[1] == 0xBB && json[2] == 0xBF) j.p += 3;
    js_ws(&j);
    if (j.p >= j.end || *j.p != '{') return false;
    j.p++;
    for (;;) {
        const char *kb, *ke;
        js_ws(&j);
        if (!js_string(&j, &kb, &ke)) return false;
        js_ws(&j);
        if (j.p >= j.end || *j.p != ':') return false;
        j.p++;
        js_ws(&j);
        if (ke - kb == 18 && !memcmp(kb, "extensionsRequired", 18) && j.p < j.end && *j.p == '[') {
            j.p++;
            for (;;) {
                const char *b, *e;
                js_ws(&j);
                if (!js_string(&j, &b, &e)) return false;
                snprintf(out, cap, "%.*s", (int)(e - b), b);
                if (!is_supported_extension(out)) return true;
                js_ws(&j);
                if (j.p < j.end && *j.p == ',') {
                    j.p++;
                    continue;
                }
                break;
            }
            return false;
        }
        if (!js_skip_value(&j)) return false;
        js_ws(&j);
        if (j.p < j.end && *j.p == ',') {
            j.p++;
            continue;
        }
        return false;
    }
}

static bool parse_version(const char *v, long *major, long *minor)
{
    char *end;
    if (!v || !(*v >= '0' && *v <= '9')) return false;
    *major = strtol(v, &end, 10);
    if (*end != '.' || !(end[1] >= '0' && end[1] <= '9')) return false;
    *minor = strtol(end + 1, &end, 10);
    return *end == 0;
}

static int component_size(int c)
{
    switch (c) {
    case GLTF_BYTE: case GLTF_UNSIGNED_BYTE: return 1;
    case GLTF_SHORT: case GLTF_UNSIGNED_SHORT: return 2;
    case GLTF_UNSIGNED_INT: case GLTF_FLOAT: return 4;
    default: return 0; // GLTF_INT (5124) and doubles are not glTF 2.0 component types
    }
}

static int type_components(gltf_type t)
{
    static const int n[] = {0, 1, 2, 3, 4, 4, 9, 16};
    return n[t];
}

static const char *type_name(gltf_type t)
{
    static const char *const n[] = {"invalid", "SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4"};
    return n[t];
}

// Size of one element; matrix columns of 1- and 2-byte components start on 4-byte boundaries (spec 3.6.2.4).
static uint64_t element_size(gltf_type t, int comp)
{
    int cs = component_size(comp);
    if (t == GLTF_MAT2 && cs == 1) return 8;
    if (t == GLTF_MAT3 && cs == 1) return 12;
    if (t == GLTF_MAT3 && cs == 2) return 24;
    return (uint64_t)cs * (uint64_t)type_components(t);
}

// Bytes the last element occupies: a padded matrix's last column needs no padding after it (what the validator
// accepts: MAT2 of bytes 6, MAT3 of bytes 11, MAT3 of shorts 22).
static uint64_t element_extent(gltf_type t, int comp)
{
    int cs = component_size(comp);
    if (t == GLTF_MAT2 && cs == 1) return 6;
    if (t == GLTF_MAT3 && cs == 1) return 11;
    if (t == GLTF_MAT3 && cs == 2) return 22;
    return element_size(t, comp);
}

static bool valid_index(int i, int count) { return i >= 0 && i < count; }

static bn_result check_views(loader *L)
{
    const gltf_doc *d = L->d;
    for (int i = 0; i < d->view_count; i++) {
        const gltf_buffer_view *v = &d->views[i];
        CHECK_OR_FAIL(valid_index(v->buffer, d->buffer_count), "bufferView %d: buffer %d does not exist", i, v->buffer);
        CHECK_OR_FAIL(v->length >= 1, "bufferView %d: byteLength is 0", i);
        uint64_t bsize = d->buffers[v->buffer].size;
        CHECK_OR_FAIL(v->offset <= bsize && v->length <= bsize - v->offset,
                      "bufferView %d: bytes [%llu, %llu) run past the end of buffer %d (%llu bytes)", i,
                      (unsigned long long)v->offset, (unsigned long long)(v->offset + v->length), v->buffer,
                      (unsigned long long)bsize);
        CHECK_OR_FAIL(v->stride == 0 || (v->stride >= 4 && v->stride <= 252 && v->stride % 4 == 0),
                      "bufferView %d: byteStride %llu is not a multiple of 4 in [4, 252]", i, (unsigned long long)v->stride);
        CHECK_OR_FAIL(v->stride == 0 || v->target != 34963, "bufferView %d: an index buffer view (target ELEMENT_ARRAY_BUFFER) has a byteStride",
                      i);
    }
    return BN_OK;
}

static uint64_t read_uint(const uint8_t *p, int comp)
{
    if (comp == GLTF_UNSIGNED_BYTE) return p[0];
    if (comp == GLTF_UNSIGNED_SHORT) {
        uint16_t v;
        memcpy(&v, p, 2);
        return v;
    }
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

static const uint8_t *view_data(const gltf_doc *d, int view) { return d->buffers[d->views[view].buffer].data + d->views[view].offset; }

// The document checks read accessor data (floats, sparse indices, index values). Accessors may alias the same
// bytes, so a small file could make them read the same 100 MB thousands of times: the checks may read at most
// 16 times the bytes of all buffers (plus 1 MiB), far more than any real file needs (its accessors cover each
// byte about once).
static bool spend(loader *L, uint64_t bytes)
{
    if (bytes <= L->check_budget) {
        L->check_budget -= bytes;
        return true;
    }
    fail(L, BN_EINPUT, "accessors overlap too much: checking them would read more than 16 times the buffers' bytes");
    return false;
}

static bn_result check_accessor(loader *L, int i)
{
    const gltf_doc *d = L->d;
    const gltf_accessor *a = &d->accessors[i];
    CHECK_OR_FAIL(a->type != GLTF_TYPE_INVALID, "accessor %d: invalid type", i);
    int cs = component_size(a->component);
    CHECK_OR_FAIL(cs > 0, "accessor %d: componentType %d is not allowed in glTF 2.0", i, a->component);
    CHECK_OR_FAIL(a->count >= 1, "accessor %d: count is 0", i);
    CHECK_OR_FAIL(!a->normalized || (a->component != GLTF_FLOAT && a->component != GLTF_UNSIGNED_INT),
                  "accessor %d: only byte and short accessors can be normalized", i);
    uint64_t elem = element_size(a->type, a->component);
    if (a->view == -1) {
        CHECK_OR_FAIL(a->offset == 0, "accessor %d: byteOffset without a bufferView", i);
        // All zeros (plus sparse values): nothing to read, but the caller will allocate count elements.
        CHECK_OR_FAIL(a->count <= L->max_bytes / elem, "accessor %d: %llu elements without a bufferView exceed the size limit",
                      i, (unsigned long long)a->count);
    } else {
        CHECK_OR_FAIL(valid_index(a->view, d->view_count), "accessor %d: bufferView %d does not exist", i, a->view);
        const gltf_buffer_view *v = &d->views[a->view];
        CHECK_OR_FAIL(a->offset % (uint64_t)cs == 0, "accessor %d: byteOffset %llu is not a multiple of the component size %d",
                      i, (unsigned long long)a->offset, cs);
        CHECK_OR_FAIL((v->offset + a->offset) % (uint64_t)cs == 0,
                      "accessor %d: its data (bufferView offset + byteOffset = %llu) is not aligned to the component size %d",
                      i, (unsigned long long)(v->offset + a->offset), cs);
        uint64_t stride = v->stride ? v->stride : elem;
        CHECK_OR_FAIL(stride >= elem, "accessor %d: byteStride %llu of bufferView %d is smaller than the element (%llu bytes)",
                      i, (unsigned long long)stride, a->view, (unsigned long long)elem);
        CHECK_OR_FAIL(stride % (uint64_t)cs == 0, "accessor %d: byteStride %llu is not a multiple of the component size",
                      i, (unsigned long long)stride);
        // offset + stride * (count - 1) + extent <= length, without overflow (count <= length since elem >= 1).
        uint64_t extent = element_extent(a->type, a->component);
        bool fits = a->offset <= v->length && a->count <= v->length &&
                    stride * (a->count - 1) <= v->length - a->offset && extent <= v->length - a->offset - stride * (a->count - 1);
        CHECK_OR_FAIL(fits, "accessor %d: %llu elements of %llu bytes (stride %llu, offset %llu) do not fit bufferView %d (%llu bytes)",
                      i, (unsigned long long)a->count, (unsigned long long)elem, (unsigned long long)stride,
                      (unsigned long long)a->offset, a->view, (unsigned long long)v->length);
    }
    if (a->component == GLTF_FLOAT && a->view >= 0) {
        // Every float element finite (NaN and infinities are invalid glTF, whatever the accessor is used for).
        const gltf_buffer_view *v = &d->views[a->view];
        uint64_t stride = v->stride ? v->stride : elem;
        const uint8_t *base = view_data(d, a->view) + a->offset;
        int n = type_components(a->type);
        if (!spend(L, a->count * 4 * (uint64_t)n)) return BN_EINPUT;
        for (uint64_t e = 0; e < a->count; e++)
            for (int k = 0; k < n; k++) {
                float f;
                memcpy(&f, base + e * stride + (uint64_t)k * 4, 4);
                CHECK_OR_FAIL(isfinite(f), "accessor %d: element %llu is not a finite number", i, (unsigned long long)e);
            }
    }
    if (a->sparse) {
        CHECK_OR_FAIL(a->sparse_count >= 1 && (uint64_t)a->sparse_count <= a->count,
                      "accessor %d: sparse count %lld is not in [1, count = %llu]", i, (long long)a->sparse_count,
                      (unsigned long long)a->count);
        uint64_t n = (uint64_t)a->sparse_count;
        int ic = a->sparse_indices_component;
        CHECK_OR_FAIL(ic == GLTF_UNSIGNED_BYTE || ic == GLTF_UNSIGNED_SHORT || ic == GLTF_UNSIGNED_INT,
                      "accessor %d: sparse indices componentType %d is not an unsigned integer type", i, ic);
        int ics = component_size(ic);
        CHECK_OR_FAIL(valid_index(a->sparse_indices_view, d->view_count), "accessor %d: sparse indices bufferView %d does not exist",
                      i, a->sparse_indices_view);
        CHECK_OR_FAIL(valid_index(a->sparse_values_view, d->view_count), "accessor %d: sparse values bufferView %d does not exist",
                      i, a->sparse_values_view);
        const gltf_buffer_view *iv = &d->views[a->sparse_indices_view], *vv = &d->views[a->sparse_values_view];
        int64_t io = a->sparse_indices_offset, vo = a->sparse_values_offset;
        CHECK_OR_FAIL(io >= 0 && vo >= 0, "accessor %d: negative sparse byteOffset", i);
        CHECK_OR_FAIL((iv->offset + (uint64_t)io) % (uint64_t)ics == 0 && (vv->offset + (uint64_t)vo) % (uint64_t)cs == 0,
                      "accessor %d: sparse data is not aligned to its component size", i);
        CHECK_OR_FAIL((uint64_t)io <= iv->length && n <= (iv->length - (uint64_t)io) / (uint64_t)ics,
                      "accessor %d: %llu sparse indices do not fit bufferView %d", i, (unsigned long long)n, a->sparse_indices_view);
        CHECK_OR_FAIL((uint64_t)vo <= vv->length && n <= (vv->length - (uint64_t)vo) / elem,
                      "accessor %d: %llu sparse values do not fit bufferView %d", i, (unsigned long long)n, a->sparse_values_view);
        const uint8_t *p = view_data(d, a->sparse_indices_view) + io;
        if (!spend(L, n * ((uint64_t)ics + elem))) return BN_EINPUT;
        uint64_t prev = 0;
        for (uint64_t k = 0; k < n; k++) {
            uint64_t idx = read_uint(p + k * (uint64_t)ics, ic);
            CHECK_OR_FAIL(idx < a->count, "accessor %d: sparse index %llu (element %llu) is out of range (count %llu)", i,
                          (unsigned long long)idx, (unsigned long long)k, (unsigned long long)a->count);
            CHECK_OR_FAIL(k == 0 || idx > prev, "accessor %d: sparse indices are not strictly increasing (element %llu)", i,
                          (unsigned long long)k);
            prev = idx;
        }
        if (a->component == GLTF_FLOAT) {
            const uint8_t *vp = view_data(d, a->sparse_values_view) + vo;
            for (uint64_t k = 0; k < n * (uint64_t)type_components(a->type); k++) {
                float f;
                memcpy(&f, vp + 4 * k, 4);
                CHECK_OR_FAIL(isfinite(f), "accessor %d: sparse value %llu is not a finite number", i, (unsigned long long)k);
            }
        }
    }
    return BN_OK;
}

static bool all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

static bool in_unit_range(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!(v[i] >= 0 && v[i] <= 1)) return false;
    return true;
}

static bn_result check_nodes(loader *L, int *parent)
{
    const gltf_doc *d = L->d;
    for (int i = 0; i < d->node_count; i++) parent[i] = -1;
    for (int i = 0; i < d->node_count; i++) {
        const gltf_node *n = &d->nodes[i];
        CHECK_OR_FAIL(n->mesh == -1 || valid_index(n->mesh, d->mesh_count), "node %d: mesh %d does not exist", i, n->mesh);
        CHECK_OR_FAIL(n->camera == -1 || valid_index(n->camera, d->camera_count), "node %d: camera %d does not exist", i, n->camera);
        CHECK_OR_FAIL(n->skin == -1 || valid_index(n->skin, d->skin_count), "node %d: skin %d does not exist", i, n->skin);
        CHECK_OR_FAIL(n->light != GLTF_BAD_INDEX, "node %d: malformed KHR_lights_punctual extension (needs an integer \"light\")", i);
        CHECK_OR_FAIL(n->light == -1 || valid_index(n->light, d->light_count), "node %d: KHR_lights_punctual light %d does not exist",
                      i, n->light);
        CHECK_OR_FAIL(n->matrix_len == 0 || n->matrix_len == 16, "node %d: matrix has %d numbers (16 expected)", i, n->matrix_len);
        CHECK_OR_FAIL(n->translation_len == 0 || n->translation_len == 3, "node %d: translation has %d numbers (3 expected)", i,
                      n->translation_len);
        CHECK_OR_FAIL(n->rotation_len == 0 || n->rotation_len == 4, "node %d: rotation has %d numbers (4 expected)", i, n->rotation_len);
        CHECK_OR_FAIL(n->scale_len == 0 || n->scale_len == 3, "node %d: scale has %d numbers (3 expected)", i, n->scale_len);
        CHECK_OR_FAIL(!(n->matrix_len && (n->translation_len || n->rotation_len || n->scale_len)),
                      "node %d: has both a matrix and translation/rotation/scale", i);
        CHECK_OR_FAIL(all_finite(n->matrix, n->matrix_len) && all_finite(n->translation, n->translation_len) &&
                          all_finite(n->rotation, n->rotation_len) && all_finite(n->scale, n->scale_len),
                      "node %d: transform has a non-finite number", i);
        if (n->matrix_len) {
            const double *m = n->matrix; // column-major: the bottom row is m[3], m[7], m[11], m[15]
            CHECK_OR_FAIL(fabs(m[3]) <= 1e-6 && fabs(m[7]) <= 1e-6 && fabs(m[11]) <= 1e-6 && fabs(m[15] - 1) <= 1e-6,
                          "node %d: matrix is not an affine transform (bottom row %g %g %g %g)", i, m[3], m[7], m[11], m[15]);
        }
        if (n->rotation_len) {
            const double *q = n->rotation;
            double len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            CHECK_OR_FAIL(len > 1e-6, "node %d: rotation quaternion has zero length", i);
            if (fabs(len - 1) > 1e-3) note(L, "node %d: rotation quaternion of length %g normalised", i, len);
        }
        for (int c = 0; c < n->child_count; c++) {
            int ch = n->children[c];
            CHECK_OR_FAIL(valid_index(ch, d->node_count), "node %d: child %d does not exist", i, ch);
            CHECK_OR_FAIL(ch != i, "node %d: is its own child (node loop)", i);
            CHECK_OR_FAIL(parent[ch] == -1, "node %d: has two parents (nodes %d and %d); the node hierarchy must be a tree", ch,
                          parent[ch], i);
            parent[ch] = i;
        }
    }
    // With one parent each, the hierarchy is a forest unless following parents runs in a circle.
    // state: 0 = unvisited, 1 = on the current path, 2 = known to reach a root.
    uint8_t *state = bn_xcalloc((size_t)d->node_count + 1, 1);
    for (int i = 0; i < d->node_count; i++) {
        int k = i;
        while (k != -1 && state[k] == 0) state[k] = 1, k = parent[k];
        bool loop = k != -1 && state[k] == 1;
        for (int j = i; j != -1 && state[j] == 1; j = parent[j]) state[j] = 2;
        if (loop) {
            free(state);
            return fail(L, BN_EINPUT, "node %d: is part of a node loop (its ancestors lead back to it)", k);
        }
    }
    free(state);
    return BN_OK;
}

static bn_result check_texture_ref(loader *L, const char *what, int m, const gltf_texture_ref *t)
{
    CHECK_OR_FAIL(t->index == -1 || valid_index(t->index, L->d->texture_count), "material %d: %s texture %d does not exist", m, what,
                  t->index);
    CHECK_OR_FAIL(t->texcoord >= 0, "material %d: %s texCoord %d is negative", m, what, t->texcoord);
    return BN_OK;
}

static void read_indices(const gltf_doc *d, const gltf_accessor *a, uint32_t *out);

// All attributes of a primitive have the same count, and its index values are in range and are not the
// primitive restart value (checked for every primitive, drawn or not). The largest index of each accessor and
// the position of its first restart value are computed once (L->index_max), so a file whose thousands of
// primitives share one big index accessor costs one pass over it.
static bn_result check_primitive(loader *L, int mesh, int prim)
{
    const gltf_doc *d = L->d;
    const gltf_primitive *p = &d->meshes[mesh].primitives[prim];
    uint64_t n = 0;
    const char *first = NULL;
    for (int a = 0; a < p->attribute_count; a++) {
        const gltf_accessor *acc = &d->accessors[p->attributes[a].accessor];
        if (!first) n = acc->count, first = p->attributes[a].name;
        CHECK_OR_FAIL(acc->count == n, "mesh %d primitive %d: attribute %s has %llu elements but %s has %llu", mesh, prim,
                      p->attributes[a].name, (unsigned long long)acc->count, first, (unsigned long long)n);
    }
    if (p->indices < 0) return BN_OK;
    const gltf_accessor *a = &d->accessors[p->indices];
    CHECK_OR_FAIL(a->type == GLTF_SCALAR && !a->normalized &&
                      (a->component == GLTF_UNSIGNED_BYTE || a->component == GLTF_UNSIGNED_SHORT || a->component == GLTF_UNSIGNED_INT),
                  "mesh %d primitive %d: indices accessor %d must be unsigned byte/short/int scalars", mesh, prim, p->indices);
    CHECK_OR_FAIL(a->view < 0 || d->views[a->view].stride == 0, "mesh %d primitive %d: the bufferView of indices accessor %d has a byteStride",
                  mesh, prim, p->indices);
    if (!first) return BN_OK;
    int64_t *st = &L->index_stats[2 * p->indices]; // {largest index, position of the first restart value or -1}
    if (st[0] < 0) {
        if (!spend(L, a->count * (uint64_t)component_size(a->component))) return BN_EINPUT;
        uint32_t *v = malloc((size_t)a->count * sizeof *v);
        if (!v) return fail(L, BN_EFAIL, "out of memory reading %llu indices", (unsigned long long)a->count);
        read_indices(d, a, v);
        uint32_t restart = a->component == GLTF_UNSIGNED_BYTE ? 0xFFu : a->component == GLTF_UNSIGNED_SHORT ? 0xFFFFu : 0xFFFFFFFFu;
        st[0] = 0, st[1] = -1;
        for (uint64_t i = 0; i < a->count; i++) {
            if (v[i] > st[0]) st[0] = v[i];
            if (v[i] == restart && st[1] < 0) st[1] = (int64_t)i;
        }
        free(v);
    }
    CHECK_OR_FAIL(st[1] < 0, "mesh %d primitive %d: index %lld is the primitive restart value", mesh, prim, (long long)st[1]);
    CHECK_OR_FAIL((uint64_t)st[0] < n, "mesh %d primitive %d: index value %lld is out of range (%llu vertices)", mesh, prim,
                  (long long)st[0], (unsigned long long)n);
    return BN_OK;
}

static bn_result check_document(loader *L, int *parent)
{
    const gltf_doc *d = L->d;
    bn_result r;
    L->check_budget = 1u << 20;
    for (int i = 0; i < d->buffer_count; i++) L->check_budget += 16 * d->buffers[i].size;
    long major, minor;
    CHECK_OR_FAIL(parse_version(d->version, &major, &minor), "asset.version '%s' is not of the form major.minor", d->version);
    CHECK_OR_FAIL(major == 2, "unsupported glTF version %s (only 2.x)", d->version);
    if (d->min_version && *d->min_version) {
        long mj, mn;
        CHECK_OR_FAIL(parse_version(d->min_version, &mj, &mn), "asset.minVersion '%s' is not of the form major.minor", d->min_version);
        CHECK_OR_FAIL(mj == 2 && mn == 0, "asset.minVersion %s: this loader implements glTF 2.0", d->min_version);
    }
    for (int i = 0; i < d->extensions_required_count; i++)
        CHECK_OR_FAIL(is_supported_extension(d->extensions_required[i]),
                      "requires the unsupported glTF extension %s (supported: " SUPPORTED_EXTENSIONS ")", d->extensions_required[i]);
    for (int i = 0; i < d->extensions_used_count; i++)
        if (!is_supported_extension(d->extensions_used[i]))
            note(L, "ignoring the optional extension %s", d->extensions_used[i]);

    if ((r = check_views(L))) return r;
    for (int i = 0; i < d->accessor_count; i++)
        if ((r = check_accessor(L, i))) return r;
    for (int i = 0; i < d->mesh_count; i++) {
        const gltf_mesh *m = &d->meshes[i];
        CHECK_OR_FAIL(m->primitive_count >= 1, "mesh %d: has no primitives", i);
        for (int p = 0; p < m->primitive_count; p++) {
            const gltf_primitive *pr = &m->primitives[p];
            for (int a = 0; a < pr->attribute_count; a++)
                CHECK_OR_FAIL(valid_index(pr->attributes[a].accessor, d->accessor_count),
                              "mesh %d primitive %d: attribute %s: accessor %d does not exist", i, p, pr->attributes[a].name,
                              pr->attributes[a].accessor);
            CHECK_OR_FAIL(pr->indices == -1 || valid_index(pr->indices, d->accessor_count),
                          "mesh %d primitive %d: indices accessor %d does not exist", i, p, pr->indices);
            CHECK_OR_FAIL(pr->material == -1 || valid_index(pr->material, d->material_count),
                          "mesh %d primitive %d: material %d does not exist", i, p, pr->material);
            CHECK_OR_FAIL(pr->mode >= GLTF_POINTS && pr->mode <= GLTF_TRIANGLE_FAN, "mesh %d primitive %d: invalid mode %d", i, p,
                          pr->mode);
            for (int t = 0; t < pr->target_accessor_count; t++)
                CHECK_OR_FAIL(valid_index(pr->target_accessors[t], d->accessor_count),
                              "mesh %d primitive %d: morph target accessor %d does not exist", i, p, pr->target_accessors[t]);
        }
    }
    for (int i = 0; i < d->mesh_count; i++)
        for (int p = 0; p < d->meshes[i].primitive_count; p++)
            if ((r = check_primitive(L, i, p))) return r;
    if ((r = check_nodes(L, parent))) return r;
    CHECK_OR_FAIL(d->default_scene == -1 || valid_index(d->default_scene, d->scene_count), "default scene %d does not exist",
                  d->default_scene);
    int *seen = malloc(((size_t)d->node_count + 1) * sizeof *seen); // last scene that listed each node
    if (!seen) return fail(L, BN_EFAIL, "out of memory");
    for (int i = 0; i < d->node_count; i++) seen[i] = -1;
    for (int i = 0; i < d->scene_count; i++) {
        const gltf_scene *sc = &d->scenes[i];
        bool ok = !sc->bad_environment;
        if (!ok) r = fail(L, BN_EINPUT, "scene %d: extras.bounce.environment must be a string", i);
        for (int k = 0; k < sc->node_count && ok; k++) {
            int n = sc->nodes[k];
            if (!valid_index(n, d->node_count)) r = fail(L, BN_EINPUT, "scene %d: node %d does not exist", i, n), ok = false;
            else if (parent[n] != -1)
                r = fail(L, BN_EINPUT, "scene %d: node %d is not a root node (its parent is node %d)", i, n, parent[n]), ok = false;
            else if (seen[n] == i) r = fail(L, BN_EINPUT, "scene %d: lists node %d twice", i, n), ok = false;
            else seen[n] = i;
        }
        if (!ok) break;
    }
    free(seen);
    if (r) return r;
    for (int i = 0; i < d->material_count; i++) {
        const gltf_material *m = &d->materials[i];
        CHECK_OR_FAIL(m->base_color_len == 4 && all_finite(m->base_color, 4) && in_unit_range(m->base_color, 4),
                      "material %d: baseColorFactor must be 4 numbers in [0, 1]", i);
        CHECK_OR_FAIL(isfinite(m->metallic) && in_unit_range(&m->metallic, 1), "material %d: metallicFactor %g is not in [0, 1]", i,
                      m->metallic);
        CHECK_OR_FAIL(isfinite(m->roughness) && in_unit_range(&m->roughness, 1), "material %d: roughnessFactor %g is not in [0, 1]",
                      i, m->roughness);
        CHECK_OR_FAIL(m->emissive_len == 0 || (m->emissive_len == 3 && all_finite(m->emissive, 3) && in_unit_range(m->emissive, 3)),
                      "material %d: emissiveFactor must be 3 numbers in [0, 1]", i);
        CHECK_OR_FAIL(isfinite(m->emissive_strength) && m->emissive_strength >= 0,
                      "material %d: KHR_materials_emissive_strength: emissiveStrength must be a number >= 0", i);
        CHECK_OR_FAIL(!strcmp(m->alpha_mode, "OPAQUE") || !strcmp(m->alpha_mode, "MASK") || !strcmp(m->alpha_mode, "BLEND"),
                      "material %d: invalid alphaMode '%s'", i, m->alpha_mode);
        CHECK_OR_FAIL(isfinite(m->alpha_cutoff) && m->alpha_cutoff >= 0, "material %d: alphaCutoff %g is negative", i, m->alpha_cutoff);
        if ((r = check_texture_ref(L, "baseColor", i, &m->base_color_texture))) return r;
        if ((r = check_texture_ref(L, "emissive", i, &m->emissive_texture))) return r;
        if ((r = check_texture_ref(L, "metallicRoughness", i, &m->metallic_roughness_texture))) return r;
        if ((r = check_texture_ref(L, "normal", i, &m->normal_texture))) return r;
        if ((r = check_texture_ref(L, "occlusion", i, &m->occlusion_texture))) return r;
    }
    for (int i = 0; i < d->texture_count; i++) {
        const gltf_texture *t = &d->textures[i];
        CHECK_OR_FAIL(t->source == -1 || valid_index(t->source, d->image_count), "texture %d: image %d does not exist", i, t->source);
        CHECK_OR_FAIL(t->sampler == -1 || valid_index(t->sampler, d->sampler_count), "texture %d: sampler %d does not exist", i,
                      t->sampler);
    }
    for (int i = 0; i < d->sampler_count; i++) {
        const gltf_sampler *s = &d->samplers[i];
        CHECK_OR_FAIL(s->mag_filter == -1 || s->mag_filter == GLTF_NEAREST || s->mag_filter == GLTF_LINEAR,
                      "sampler %d: invalid magFilter %d", i, s->mag_filter);
        CHECK_OR_FAIL(s->min_filter == -1 || s->min_filter == GLTF_NEAREST || s->min_filter == GLTF_LINEAR ||
                          (s->min_filter >= 9984 && s->min_filter <= 9987),
                      "sampler %d: invalid minFilter %d", i, s->min_filter);
        for (int k = 0; k < 2; k++) {
            int w = k ? s->wrap_t : s->wrap_s;
            CHECK_OR_FAIL(w == GLTF_CLAMP_TO_EDGE || w == GLTF_MIRRORED_REPEAT || w == GLTF_REPEAT, "sampler %d: invalid wrap%c %d", i,
                          k ? 'T' : 'S', w);
        }
    }
    for (int i = 0; i < d->image_count; i++)
        CHECK_OR_FAIL(d->images[i].view == -1 || valid_index(d->images[i].view, d->view_count), "image %d: bufferView %d does not exist",
                      i, d->images[i].view);
    for (int i = 0; i < d->camera_count; i++) {
        const gltf_camera *c = &d->cameras[i];
        CHECK_OR_FAIL(c->type != GLTF_CAMERA_INVALID, "camera %d: type must be perspective or orthographic", i);
        if (c->type == GLTF_CAMERA_PERSPECTIVE) {
            CHECK_OR_FAIL(isfinite(c->yfov) && c->yfov > 0 && c->yfov < M_PI, "camera %d: yfov %g is not in (0, pi)", i, c->yfov);
            CHECK_OR_FAIL(isfinite(c->znear) && c->znear > 0, "camera %d: znear %g must be > 0", i, c->znear);
            CHECK_OR_FAIL(c->zfar == 0 || (isfinite(c->zfar) && c->zfar > c->znear), "camera %d: zfar %g must be greater than znear %g",
                          i, c->zfar, c->znear);
            CHECK_OR_FAIL(c->aspect == 0 || (isfinite(c->aspect) && c->aspect > 0), "camera %d: aspectRatio %g must be > 0", i, c->aspect);
        } else {
            CHECK_OR_FAIL(isfinite(c->xmag) && isfinite(c->ymag) && c->xmag != 0 && c->ymag != 0,
                          "camera %d: xmag and ymag must be finite and non-zero", i);
            CHECK_OR_FAIL(isfinite(c->znear) && c->znear >= 0, "camera %d: znear %g must be >= 0", i, c->znear);
            CHECK_OR_FAIL(isfinite(c->zfar) && c->zfar > c->znear, "camera %d: zfar %g must be greater than znear %g", i, c->zfar,
                          c->znear);
        }
    }
    for (int i = 0; i < d->light_count; i++) {
        const gltf_light *l = &d->lights[i];
        if (l->type == GLTF_LIGHT_INVALID) continue; // skipped with a warning where a node uses it
        CHECK_OR_FAIL(l->color_len == 0 || (l->color_len == 3 && all_finite(l->color, 3) && l->color[0] >= 0 && l->color[1] >= 0 &&
                                            l->color[2] >= 0),
                      "KHR_lights_punctual light %d: color must be 3 numbers >= 0", i);
        CHECK_OR_FAIL(isfinite(l->intensity) && l->intensity >= 0, "KHR_lights_punctual light %d: intensity %g must be >= 0", i,
                      l->intensity);
        CHECK_OR_FAIL(l->range == 0 || (isfinite(l->range) && l->range > 0), "KHR_lights_punctual light %d: range %g must be > 0", i,
                      l->range);
        if (l->type == GLTF_LIGHT_SPOT)
            CHECK_OR_FAIL(isfinite(l->inner_cone) && isfinite(l->outer_cone) && l->inner_cone >= 0 &&
                              l->inner_cone < l->outer_cone && l->outer_cone <= M_PI / 2,
                          "KHR_lights_punctual light %d: spot cone angles must satisfy 0 <= inner (%g) < outer (%g) <= pi/2", i,
                          l->inner_cone, l->outer_cone);
    }
    return BN_OK;
}

// ---------------------------------------------------------------------------------------------------------------
// Accessor reading (after check_document: every range below is known to be inside its buffer)

static double read_component(const uint8_t *p, int comp, bool normalized)
{
    // Normalised integers, glTF 2.0 spec 3.11 "Animations" table: f = max(c / (2^(b-1) - 1), -1) for signed,
    // f = c / (2^b - 1) for unsigned.
    switch (comp) {
    case GLTF_FLOAT: {
        float f;
        memcpy(&f, p, 4);
        return f;
    }
    case GLTF_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
    case GLTF_BYTE: {
        int8_t v;
        memcpy(&v, p, 1);
        return normalized ? fmax(v / 127.0, -1.0) : v;
    }
    case GLTF_UNSIGNED_SHORT: {
        uint16_t v;
        memcpy(&v, p, 2);
        return normalized ? v / 65535.0 : v;
    }
    case GLTF_SHORT: {
        int16_t v;
        memcpy(&v, p, 2);
        return normalized ? fmax(v / 32767.0, -1.0) : v;
    }
    default: {
        uint32_t v;
        memcpy(&v, p, 4);
        return v;
    }
    }
}

// All elements of a vector accessor as doubles (n components each, n = the accessor's component count).
static void read_accessor(const gltf_doc *d, const gltf_accessor *a, double *out)
{
    int n = type_components(a->type), cs = component_size(a->component);
    uint64_t elem = element_size(a->type, a->component);
    memset(out, 0, (size_t)a->count * (size_t)n * sizeof *out);
    if (a->view >= 0) {
        uint64_t stride = d->views[a->view].stride ? d->views[a->view].stride : elem;
        const uint8_t *base = view_data(d, a->view) + a->offset;
        for (uint64_t e = 0; e < a->count; e++)
            for (int k = 0; k < n; k++) out[e * (uint64_t)n + (uint64_t)k] = read_component(base + e * stride + (uint64_t)k * (uint64_t)cs, a->component, a->normalized);
    }
    if (a->sparse) {
        const uint8_t *ip = view_data(d, a->sparse_indices_view) + a->sparse_indices_offset;
        const uint8_t *vp = view_data(d, a->sparse_values_view) + a->sparse_values_offset;
        int ics = component_size(a->sparse_indices_component);
        for (int64_t j = 0; j < a->sparse_count; j++) {
            uint64_t e = read_uint(ip + (uint64_t)j * (uint64_t)ics, a->sparse_indices_component);
            for (int k = 0; k < n; k++)
                out[e * (uint64_t)n + (uint64_t)k] = read_component(vp + (uint64_t)j * elem + (uint64_t)k * (uint64_t)cs, a->component, a->normalized);
        }
    }
}

// An index accessor (unsigned scalars, no stride) as 32-bit values, sparse substitution included.
static void read_indices(const gltf_doc *d, const gltf_accessor *a, uint32_t *out)
{
    int cs = component_size(a->component);
    if (a->view >= 0) {
        const uint8_t *base = view_data(d, a->view) + a->offset;
        for (uint64_t e = 0; e < a->count; e++) out[e] = (uint32_t)read_uint(base + e * (uint64_t)cs, a->component);
    } else {
        memset(out, 0, (size_t)a->count * sizeof *out);
    }
    if (a->sparse) {
        const uint8_t *ip = view_data(d, a->sparse_indices_view) + a->sparse_indices_offset;
        const uint8_t *vp = view_data(d, a->sparse_values_view) + a->sparse_values_offset;
        int ics = component_size(a->sparse_indices_component);
        for (int64_t j = 0; j < a->sparse_count; j++)
            out[read_uint(ip + (uint64_t)j * (uint64_t)ics, a->sparse_indices_component)] =
                (uint32_t)read_uint(vp + (uint64_t)j * (uint64_t)cs, a->component);
    }
}

// ---------------------------------------------------------------------------------------------------------------
// 4. Flattening

typedef struct dmat { double m[16]; } dmat; // column-major, like glTF

static dmat dm_identity(void)
{
    dmat r = {{0}};
    r.m[0] = r.m[5] = r.m[10] = r.m[15] = 1;
    return r;
}

static dmat dm_mul(const dmat *a, const dmat *b)
{
    dmat r;
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += a->m[k * 4 + row] * b->m[c * 4 + k];
            r.m[c * 4 + row] = s;
        }
    return r;
}

// The node's local matrix: its matrix, or T * R * S (glTF 2.0 spec 3.5.3).
static dmat node_local(const gltf_node *n)
{
    dmat r = dm_identity();
    if (n->matrix_len == 16) {
        memcpy(r.m, n->matrix, sizeof r.m);
        r.m[3] = r.m[7] = r.m[11] = 0, r.m[15] = 1;
        return r;
    }
    double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
    if (n->translation_len == 3) memcpy(t, n->translation, sizeof t);
    if (n->rotation_len == 4) {
        double len = sqrt(n->rotation[0] * n->rotation[0] + n->rotation[1] * n->rotation[1] + n->rotation[2] * n->rotation[2] +
                          n->rotation[3] * n->rotation[3]);
        for (int k = 0; k < 4; k++) q[k] = n->rotation[k] / len;
    }
    if (n->scale_len == 3) memcpy(s, n->scale, sizeof s);
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double rot[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),  // column 0
                     2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),  // column 1
                     2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)}; // column 2
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++) r.m[c * 4 + row] = rot[c * 3 + row] * s[c];
    r.m[12] = t[0], r.m[13] = t[1], r.m[14] = t[2];
    return r;
}

static double dm_det3(const dmat *a)
{
    const double *m = a->m;
    return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) + m[8] * (m[1] * m[6] - m[5] * m[2]);
}

// Normal matrix: the inverse transpose of the upper 3x3 = cofactor matrix / det; the 1/det only scales (and, for
// det < 0, flips) the normal, so the cofactors times sign(det) are used and the result renormalised.
static void dm_normal_matrix(const dmat *a, double det, double n[9])
{
    const double *m = a->m;
    double s = det < 0 ? -1 : 1;
    // n is column-major 3x3; cofactor C_ij of the matrix A (A_rc = m[c*4 + r]).
#define A(r, c) m[(c) * 4 + (r)]
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
            n[c * 3 + r] = s * (A(r1, c1) * A(r2, c2) - A(r1, c2) * A(r2, c1));
        }
#undef A
}


static bool reserve(loader *L, void **p, uint64_t *cap, uint64_t need, size_t elem, const char *what)
{
    if (need <= *cap) return true;
    uint64_t c = *cap ? *cap : need;
    while (c < need) c *= 2;
    void *q = c <= SIZE_MAX / elem ? realloc(*p, (size_t)c * elem) : NULL;
    if (!q) {
        fail(L, BN_EFAIL, "out of memory for %s (%llu)", what, (unsigned long long)need);
        return false;
    }
    *p = q;
    *cap = c;
    return true;
}

static bool reserve_vertices(loader *L, uint64_t need)
{
    if (need <= L->vertex_cap) return true;
    scene *s = L->s;
    uint64_t c = L->vertex_cap ? L->vertex_cap : need;
    while (c < need) c *= 2;
    if (c > UINT32_MAX) c = UINT32_MAX;
    float **arrays[4] = {&s->positions, &s->normals, &s->texcoords, &s->colors};
    const size_t per[4] = {3, 3, 2, 4};
    for (int k = 0; k < 4; k++) {
        float *q = realloc(*arrays[k], (size_t)c * per[k] * sizeof(float));
        if (!q) {
            fail(L, BN_EFAIL, "out of memory for %llu vertices", (unsigned long long)need);
            return false;
        }
        *arrays[k] = q;
    }
    L->vertex_cap = (uint32_t)c;
    return true;
}

static bool finite_all(const double *v, uint64_t n)
{
    for (uint64_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

static const gltf_accessor *find_attribute(const gltf_doc *d, const gltf_primitive *p, const char *name)
{
    for (int a = 0; a < p->attribute_count; a++)
        if (strcmp(p->attributes[a].name, name) == 0) return &d->accessors[p->attributes[a].accessor];
    return NULL;
}

static bool is_float_or_normalized_unsigned(const gltf_accessor *a)
{
    return a->component == GLTF_FLOAT ||
           (a->normalized && (a->component == GLTF_UNSIGNED_BYTE || a->component == GLTF_UNSIGNED_SHORT));
}

// Triangle list (local indices) of a primitive: indices read and checked against the vertex count, strips and
// fans triangulated (glTF 2.0 spec 3.7.2.1: strip triangle i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}, fan triangle
// i = {v_{i+1}, v_{i+2}, v_0}). *out_count = 3 x the triangle count (0 = nothing to draw).
static bn_result primitive_triangles(loader *L, const char *where, const gltf_primitive *p, uint64_t vertex_count,
                                     uint32_t **out, uint64_t *out_count)
{
    const gltf_doc *d = L->d;
    *out = NULL;
    *out_count = 0;
    uint64_t n = vertex_count;
    uint32_t *src = NULL;
    if (p->indices >= 0) {
        // check_primitive has checked the accessor's type and every value against the vertex count.
        const gltf_accessor *a = &d->accessors[p->indices];
        n = a->count;
        src = malloc((size_t)n * sizeof *src);
        if (!src) return fail(L, BN_EFAIL, "%s: out of memory reading %llu indices", where, (unsigned long long)n);
        read_indices(d, a, src);
        for (uint64_t i = 0; i < n; i++)
            BN_CHECKF(src[i] < vertex_count, "%s: index %llu", where, (unsigned long long)i);
    }
    uint64_t tris;
    if (p->mode == GLTF_TRIANGLES) {
        tris = n / 3;
        if (n % 3) note(L, "%s: %llu trailing indices that make no triangle ignored", where, (unsigned long long)(n % 3));
    } else {
        tris = n >= 3 ? n - 2 : 0;
    }
    if (!tris) {
        free(src);
        return BN_OK;
    }
    uint32_t *t = malloc((size_t)tris * 3 * sizeof *t);
    if (!t) {
        free(src);
        return fail(L, BN_EFAIL, "%s: out of memory (%llu triangles)", where, (unsigned long long)tris);
    }
#define V(i) (src ? src[i] : (uint32_t)(i))
    for (uint64_t i = 0; i < tris; i++) {
        uint32_t *o = t + 3 * i;
        if (p->mode == GLTF_TRIANGLES) o[0] = V(3 * i), o[1] = V(3 * i + 1), o[2] = V(3 * i + 2);
        else if (p->mode == GLTF_TRIANGLE_STRIP) o[0] = V(i), o[1] = V(i + 1 + i % 2), o[2] = V(i + 2 - i % 2);
        else o[0] = V(i + 1), o[1] = V(i + 2), o[2] = V(0);
    }
#undef V
    free(src);
    *out = t;
    *out_count = tris * 3;
    return BN_OK;
}

// "<node>/<mesh>#<primitive>", unnamed nodes and meshes as node<N> and mesh<M>.
static void primitive_name(loader *L, char *out, size_t cap, int node, int mesh, int prim)
{
    const gltf_node *n = &L->d->nodes[node];
    const gltf_mesh *m = &L->d->meshes[mesh];
    char nn[32], mn[32];
    snprintf(nn, sizeof nn, "node%d", node);
    snprintf(mn, sizeof mn, "mesh%d", mesh);
    snprintf(out, cap, "%.40s/%.40s#%d", *n->name ? n->name : nn, *m->name ? m->name : mn, prim);
}

static bn_result emit_primitive(loader *L, int node, const dmat *world, int mesh, int prim)
{
    const gltf_doc *d = L->d;
    scene *s = L->s;
    const gltf_primitive *p = &d->meshes[mesh].primitives[prim];
    char where[160];
    primitive_name(L, where, sizeof where, node, mesh, prim);
    if (p->mode < GLTF_TRIANGLES) {
        static const char *const names[] = {"points", "lines", "line loop", "line strip"};
        note(L, "%s: %s primitive skipped (only triangles are drawn)", where, names[p->mode]);
        return BN_OK;
    }
    const gltf_accessor *pos = find_attribute(d, p, "POSITION");
    if (!pos) {
        note(L, "%s: primitive without POSITION skipped", where);
        return BN_OK;
    }
    const gltf_accessor *nrm = find_attribute(d, p, "NORMAL"), *uv = find_attribute(d, p, "TEXCOORD_0"),
                        *col = find_attribute(d, p, "COLOR_0");
    CHECK_OR_FAIL(pos->type == GLTF_VEC3 && pos->component == GLTF_FLOAT && !pos->normalized,
                  "%s: POSITION must be float VEC3 (found %s of componentType %d)", where, type_name(pos->type), pos->component);
    CHECK_OR_FAIL(!nrm || (nrm->type == GLTF_VEC3 && nrm->component == GLTF_FLOAT && !nrm->normalized), "%s: NORMAL must be float VEC3",
                  where);
    CHECK_OR_FAIL(!uv || (uv->type == GLTF_VEC2 && is_float_or_normalized_unsigned(uv)),
                  "%s: TEXCOORD_0 must be VEC2 of floats or normalized unsigned bytes/shorts", where);
    CHECK_OR_FAIL(!col || ((col->type == GLTF_VEC3 || col->type == GLTF_VEC4) && is_float_or_normalized_unsigned(col)),
                  "%s: COLOR_0 must be VEC3/VEC4 of floats or normalized unsigned bytes/shorts", where);
    uint64_t n = pos->count;
    for (int a = 0; a < p->attribute_count; a++) {
        const gltf_accessor *acc = &d->accessors[p->attributes[a].accessor];
        CHECK_OR_FAIL(acc->count == n, "%s: attribute %s has %llu elements but POSITION has %llu", where, p->attributes[a].name,
                      (unsigned long long)acc->count, (unsigned long long)n);
    }
    if (p->target_count) note(L, "%s: morph targets ignored (the base shape is drawn)", where);
    double det = dm_det3(world);
    if (!(fabs(det) > 1e-300) || !isfinite(det)) {
        note(L, "%s: skipped: the node's world matrix is singular (zero scale)", where);
        return BN_OK;
    }
    uint32_t *tri = NULL;
    uint64_t tri_count = 0;
    bn_result r = primitive_triangles(L, where, p, n, &tri, &tri_count);
    if (r) return r;
    if (!tri_count) {
        note(L, "%s: no triangles", where);
        return BN_OK;
    }
    // Limits: 32-bit global vertex and index counts, and max_bytes for everything the scene holds.
    uint64_t bytes = n * (12 + 12 + 8 + 16) + tri_count * 4;
    if ((uint64_t)s->vertex_count + n > UINT32_MAX || (uint64_t)s->index_count + tri_count > UINT32_MAX ||
        L->out_bytes + bytes > L->max_bytes) {
        free(tri);
        return fail(L, BN_EINPUT, "%s: the scene exceeds the size limit (%llu vertices, %llu indices, limit %llu bytes)", where,
                    (unsigned long long)(s->vertex_count + n), (unsigned long long)(s->index_count + tri_count),
                    (unsigned long long)L->max_bytes);
    }
    L->out_bytes += bytes;
    uint32_t base = s->vertex_count;
    uint64_t surface_cap = L->surface_cap;
    double *tmp = malloc((size_t)n * 4 * sizeof *tmp);
    if (!tmp || !reserve_vertices(L, base + n) || !reserve(L, (void **)&s->indices, &L->index_cap, s->index_count + tri_count, 4, "indices") ||
        !reserve(L, (void **)&s->surfaces, &surface_cap, (uint64_t)s->surface_count + 1, sizeof *s->surfaces, "surfaces")) {
        free(tmp), free(tri);
        return fail(L, BN_EFAIL, "%s: out of memory", where);
    }
    L->surface_cap = (uint32_t)surface_cap;
    const double *m = world->m;

    read_accessor(d, pos, tmp);
    if (!finite_all(tmp, 3 * n)) {
        free(tmp), free(tri);
        return fail(L, BN_EINPUT, "%s: POSITION has a non-finite value", where);
    }
    for (uint64_t v = 0; v < n; v++) {
        const double *x = tmp + 3 * v;
        float *o = s->positions + 3 * (size_t)(base + v);
        for (int k = 0; k < 3; k++) o[k] = (float)(m[k] * x[0] + m[4 + k] * x[1] + m[8 + k] * x[2] + m[12 + k]);
        if (!isfinite(o[0]) || !isfinite(o[1]) || !isfinite(o[2])) {
            free(tmp), free(tri);
            return fail(L, BN_EINPUT, "%s: vertex %llu is not finite in world space", where, (unsigned long long)v);
        }
    }
    // Winding: a mirroring world matrix (det < 0) turns counter-clockwise triangles clockwise; swap two corners.
    uint32_t *idx = s->indices + s->index_count;
    for (uint64_t t = 0; t < tri_count; t += 3) {
        idx[t] = base + tri[t];
        idx[t + 1] = base + (det < 0 ? tri[t + 2] : tri[t + 1]);
        idx[t + 2] = base + (det < 0 ? tri[t + 1] : tri[t + 2]);
    }
    free(tri);
    uint64_t degenerate_normals = 0;
    if (nrm) {
        read_accessor(d, nrm, tmp);
        if (!finite_all(tmp, 3 * n)) {
            free(tmp);
            return fail(L, BN_EINPUT, "%s: NORMAL has a non-finite value", where);
        }
        double nm[9];
        dm_normal_matrix(world, det, nm);
        for (uint64_t v = 0; v < n; v++) {
            const double *x = tmp + 3 * v;
            double y[3];
            for (int k = 0; k < 3; k++) y[k] = nm[k] * x[0] + nm[3 + k] * x[1] + nm[6 + k] * x[2];
            double len = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
            float *o = s->normals + 3 * (size_t)(base + v);
            if (len > 1e-30 && isfinite(len)) o[0] = (float)(y[0] / len), o[1] = (float)(y[1] / len), o[2] = (float)(y[2] / len);
            else o[0] = o[1] = o[2] = 0, degenerate_normals++;
        }
    }
    if (!nrm || degenerate_normals) {
        // Generated normals (area-weighted, in world space, after the winding fix); with a NORMAL attribute only
        // its zero-length normals are replaced.
        float *gen = nrm ? malloc((size_t)n * 3 * sizeof *gen) : s->normals + 3 * (size_t)base;
        if (!gen) {
            free(tmp);
            return fail(L, BN_EFAIL, "%s: out of memory", where);
        }
        if (!scene_normals_area_weighted(s->positions, idx, tri_count, base, (uint32_t)n, gen)) {
            if (nrm) free(gen);
            free(tmp);
            return fail(L, BN_EFAIL, "%s: out of memory generating normals", where);
        }
        if (nrm) {
            note(L, "%s: %llu zero-length normals replaced by generated ones", where, (unsigned long long)degenerate_normals);
            for (uint64_t v = 0; v < n; v++) {
                float *o = s->normals + 3 * (base + v);
                if (o[0] == 0 && o[1] == 0 && o[2] == 0) memcpy(o, gen + 3 * v, 3 * sizeof *o);
            }
            free(gen);
        }
    }
    if (uv) {
        read_accessor(d, uv, tmp);
        if (!finite_all(tmp, 2 * n)) {
            free(tmp);
            return fail(L, BN_EINPUT, "%s: TEXCOORD_0 has a non-finite value", where);
        }
        for (uint64_t v = 0; v < 2 * n; v++) s->texcoords[2 * (size_t)base + v] = (float)tmp[v];
    } else {
        memset(s->texcoords + 2 * (size_t)base, 0, (size_t)n * 2 * sizeof(float));
    }
    if (col) {
        int nc = type_components(col->type);
        read_accessor(d, col, tmp);
        if (!finite_all(tmp, (uint64_t)nc * n)) {
            free(tmp);
            return fail(L, BN_EINPUT, "%s: COLOR_0 has a non-finite value", where);
        }
        for (uint64_t v = 0; v < n; v++) {
            float *o = s->colors + 4 * (size_t)(base + v);
            for (int k = 0; k < 4; k++) {
                double c = k < nc ? tmp[(uint64_t)nc * v + (uint64_t)k] : 1.0;
                o[k] = (float)(c < 0 ? 0 : c > 1 ? 1 : c); // the spec's range for COLOR_0
            }
        }
    } else {
        for (uint64_t v = 0; v < 4 * n; v++) s->colors[4 * (size_t)base + v] = 1;
    }
    free(tmp);

    scene_surface *f = &s->surfaces[s->surface_count++];
    memset(f, 0, sizeof *f);
    scene_set_name(f->name, sizeof f->name, where);
    f->first_index = s->index_count, f->index_count = (uint32_t)tri_count;
    f->first_vertex = base, f->vertex_count = (uint32_t)n;
    if (p->material >= 0) {
        f->material = p->material;
    } else {
        if (L->default_material < 0) {
            scene_material *dm = &s->materials[s->material_count];
            memset(dm, 0, sizeof *dm);
            // glTF's default material: every property at its default (baseColor 1, metallic 1, roughness 1).
            scene_set_name(dm->name, sizeof dm->name, "default");
            for (int k = 0; k < 4; k++) dm->base_color[k] = 1;
            dm->metallic = dm->roughness = 1;
            dm->base_color_texture = dm->emissive_texture = -1;
            dm->alpha_mode = SCENE_ALPHA_OPAQUE, dm->alpha_cutoff = 0.5f;
            L->default_material = (int)s->material_count++;
        }
        f->material = L->default_material;
    }
    s->vertex_count = base + (uint32_t)n;
    s->index_count += (uint32_t)tri_count;
    return BN_OK;
}

// Rigid frame of a world matrix (scale and shear removed, mirroring dropped): -Z (the viewing / light direction)
// kept, +Y made orthogonal to it, X = Y x Z.
static bool rigid_frame(const dmat *w, double x[3], double y[3], double z[3])
{
    const double *m = w->m;
    double zl = sqrt(m[8] * m[8] + m[9] * m[9] + m[10] * m[10]);
    if (!(zl > 1e-30) || !isfinite(zl)) return false;
    for (int k = 0; k < 3; k++) z[k] = m[8 + k] / zl;
    double d = m[4] * z[0] + m[5] * z[1] + m[6] * z[2];
    for (int k = 0; k < 3; k++) y[k] = m[4 + k] - d * z[k];
    double yl = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
    if (!(yl > 1e-9 * zl) || !isfinite(yl)) return false;
    for (int k = 0; k < 3; k++) y[k] /= yl;
    x[0] = y[1] * z[2] - y[2] * z[1], x[1] = y[2] * z[0] - y[0] * z[2], x[2] = y[0] * z[1] - y[1] * z[0];
    return true;
}

static bn_result emit_camera(loader *L, int node, const dmat *world)
{
    const gltf_camera *c = &L->d->cameras[L->d->nodes[node].camera];
    scene *s = L->s;
    double x[3], y[3], z[3];
    CHECK_OR_FAIL(rigid_frame(world, x, y, z), "node %d: camera orientation is undefined (singular world matrix)", node);
    uint64_t cap = L->camera_cap;
    if (!reserve(L, (void **)&s->cameras, &cap, (uint64_t)s->camera_count + 1, sizeof *s->cameras, "cameras")) return BN_EFAIL;
    L->camera_cap = (uint32_t)cap;
    scene_camera *o = &s->cameras[s->camera_count++];
    memset(o, 0, sizeof *o);
    scene_set_name(o->name, sizeof o->name, *c->name ? c->name : L->d->nodes[node].name);
    o->type = c->type == GLTF_CAMERA_PERSPECTIVE ? SCENE_CAMERA_PERSPECTIVE : SCENE_CAMERA_ORTHOGRAPHIC;
    o->yfov = (float)c->yfov, o->aspect = (float)c->aspect;
    o->xmag = (float)c->xmag, o->ymag = (float)c->ymag;
    o->znear = (float)c->znear, o->zfar = (float)c->zfar;
    o->world_from_camera = m4_identity();
    for (int k = 0; k < 3; k++) {
        o->world_from_camera.m[k] = (float)x[k];
        o->world_from_camera.m[4 + k] = (float)y[k];
        o->world_from_camera.m[8 + k] = (float)z[k];
        o->world_from_camera.m[12 + k] = (float)world->m[12 + k];
    }
    for (int k = 0; k < 16; k++)
        CHECK_OR_FAIL(isfinite(o->world_from_camera.m[k]), "node %d: camera position is not finite", node);
    return BN_OK;
}

static bn_result emit_light(loader *L, int node, const dmat *world)
{
    const gltf_light *l = &L->d->lights[L->d->nodes[node].light];
    scene *s = L->s;
    if (l->type == GLTF_LIGHT_INVALID) {
        log_warn("%s: KHR_lights_punctual light %d has a type other than directional, point or spot; ignored", L->path,
                 L->d->nodes[node].light);
        return BN_OK;
    }
    // KHR_lights_punctual: the light points down the node's local -Z, i.e. along minus the world matrix's third
    // column (normalised: scale does not change a direction).
    double z[3] = {world->m[8], world->m[9], world->m[10]};
    double zl = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    if (l->type != GLTF_LIGHT_POINT)
        CHECK_OR_FAIL(zl > 1e-30 && isfinite(zl), "node %d: light direction is undefined (singular world matrix)", node);
    uint64_t cap = L->light_cap;
    if (!reserve(L, (void **)&s->lights, &cap, (uint64_t)s->light_count + 1, sizeof *s->lights, "lights")) return BN_EFAIL;
    L->light_cap = (uint32_t)cap;
    scene_light *o = &s->lights[s->light_count++];
    memset(o, 0, sizeof *o);
    scene_set_name(o->name, sizeof o->name, *l->name ? l->name : L->d->nodes[node].name);
    o->type = l->type == GLTF_LIGHT_DIRECTIONAL ? SCENE_LIGHT_DIRECTIONAL : l->type == GLTF_LIGHT_POINT ? SCENE_LIGHT_POINT : SCENE_LIGHT_SPOT;
    for (int k = 0; k < 3; k++) o->color[k] = l->color_len == 3 ? (float)l->color[k] : 1.0f;
    o->intensity = (float)l->intensity;
    o->range = (float)l->range;
    for (int k = 0; k < 3; k++) o->position[k] = (float)world->m[12 + k];
    if (l->type == GLTF_LIGHT_POINT) {
        o->direction[1] = -1; // unused; unit for safety
    } else {
        for (int k = 0; k < 3; k++) o->direction[k] = (float)(-z[k] / zl);
    }
    if (l->type == GLTF_LIGHT_SPOT) o->inner_cone = (float)l->inner_cone, o->outer_cone = (float)l->outer_cone;
    CHECK_OR_FAIL(isfinite(o->position[0]) && isfinite(o->position[1]) && isfinite(o->position[2]) && isfinite(o->intensity) &&
                      isfinite(o->range),
                  "node %d: light position or intensity is not finite", node);
    return BN_OK;
}

// Decodes the image of glTF texture `t` (once) into scene.textures; *out = its index, or -1 when the texture has
// no image this loader can decode (e.g. only an extension's source).
static bn_result use_texture(loader *L, int t, int *out)
{
    const gltf_doc *d = L->d;
    scene *s = L->s;
    *out = -1;
    if (L->texture_map[t] != -1) {
        *out = L->texture_map[t] >= 0 ? L->texture_map[t] : -1;
        return BN_OK;
    }
    L->texture_map[t] = -2;
    const gltf_texture *tex = &d->textures[t];
    if (tex->source < 0) {
        note(L, "texture %d: no core image source (extension sources are not supported); ignored", t);
        return BN_OK;
    }
    const gltf_image *im = &d->images[tex->source];
    CHECK_OR_FAIL(im->data && im->size, "image %d%s%s%s: no data (file not found or unreadable)", tex->source, *im->uri ? " ('" : "",
                  im->uri, *im->uri ? "')" : "");
    CHECK_OR_FAIL(im->size <= INT32_MAX, "image %d: encoded image too large", tex->source);
    int w = 0, h = 0, comp = 0;
    CHECK_OR_FAIL(stbi_info_from_memory(im->data, (int)im->size, &w, &h, &comp), "image %d: cannot decode (%s)", tex->source,
                  stbi_failure_reason() ? stbi_failure_reason() : "unknown format");
    CHECK_OR_FAIL(w > 0 && h > 0 && (uint32_t)w <= IMAGE_MAX_DIM && (uint32_t)h <= IMAGE_MAX_DIM &&
                      (uint64_t)w * (uint64_t)h <= IMAGE_MAX_PIXELS,
                  "image %d: %d x %d pixels exceeds the limits (%u per side, %u pixels)", tex->source, w, h, IMAGE_MAX_DIM, IMAGE_MAX_PIXELS);
    uint64_t bytes = (uint64_t)w * (uint64_t)h * 4;
    CHECK_OR_FAIL(L->out_bytes + bytes <= L->max_bytes, "image %d: %d x %d pixels exceeds the size limit of %llu bytes", tex->source, w, h,
                  (unsigned long long)L->max_bytes);
    L->out_bytes += bytes;
    int w2, h2, c2;
    uint8_t *px = stbi_load_from_memory(im->data, (int)im->size, &w2, &h2, &c2, 4);
    CHECK_OR_FAIL(px && w2 == w && h2 == h, "image %d: cannot decode (%s)", tex->source,
                  stbi_failure_reason() ? stbi_failure_reason() : "unknown error");
    uint8_t *copy = malloc((size_t)bytes);
    scene_texture *nt = realloc(s->textures, ((size_t)s->texture_count + 1) * sizeof *nt);
    if (!copy || !nt) {
        stbi_image_free(px);
        free(copy);
        if (nt) s->textures = nt;
        return fail(L, BN_EFAIL, "image %d: out of memory", tex->source);
    }
    memcpy(copy, px, (size_t)bytes);
    stbi_image_free(px);
    s->textures = nt;
    scene_texture *o = &s->textures[s->texture_count];
    memset(o, 0, sizeof *o);
    scene_set_name(o->name, sizeof o->name, *im->name ? im->name : im->uri);
    o->width = (uint32_t)w, o->height = (uint32_t)h, o->rgba8 = copy;
    o->wrap_s = o->wrap_t = SCENE_WRAP_REPEAT;
    if (tex->sampler >= 0) {
        const gltf_sampler *sm = &d->samplers[tex->sampler];
        o->wrap_s = sm->wrap_s == GLTF_CLAMP_TO_EDGE ? SCENE_WRAP_CLAMP : sm->wrap_s == GLTF_MIRRORED_REPEAT ? SCENE_WRAP_MIRROR : SCENE_WRAP_REPEAT;
        o->wrap_t = sm->wrap_t == GLTF_CLAMP_TO_EDGE ? SCENE_WRAP_CLAMP : sm->wrap_t == GLTF_MIRRORED_REPEAT ? SCENE_WRAP_MIRROR : SCENE_WRAP_REPEAT;
        o->nearest = sm->mag_filter == GLTF_NEAREST;
    }
    L->texture_map[t] = (int)s->texture_count++;
    *out = L->texture_map[t];
    return BN_OK;
}

static bn_result material_texture(loader *L, int m, const char *what, const gltf_texture_ref *ref, int *out)
{
    *out = -1;
    if (ref->index < 0) return BN_OK;
    if (ref->texcoord != 0) {
        log_warn("%s: material %d: %s texture uses TEXCOORD_%d; only TEXCOORD_0 is supported, texture ignored", L->path, m, what,
                 ref->texcoord);
        return BN_OK;
    }
    if (ref->has_transform) note(L, "material %d: KHR_texture_transform of the %s texture ignored", m, what);
    return use_texture(L, ref->index, out);
}

static bn_result convert_materials(loader *L)
{
    const gltf_doc *d = L->d;
    scene *s = L->s;
    s->materials = calloc((size_t)d->material_count + 1, sizeof *s->materials);
    L->texture_map = malloc(((size_t)d->texture_count + 1) * sizeof *L->texture_map);
    if (!s->materials || !L->texture_map) return fail(L, BN_EFAIL, "out of memory");
    for (int t = 0; t < d->texture_count; t++) L->texture_map[t] = -1;
    for (int i = 0; i < d->material_count; i++) {
        const gltf_material *g = &d->materials[i];
        scene_material *m = &s->materials[i];
        scene_set_name(m->name, sizeof m->name, g->name);
        for (int k = 0; k < 4; k++) m->base_color[k] = (float)g->base_color[k];
        m->metallic = (float)g->metallic, m->roughness = (float)g->roughness;
        for (int k = 0; k < 3; k++) m->emissive[k] = g->emissive_len == 3 ? (float)(g->emissive[k] * g->emissive_strength) : 0.0f;
        m->double_sided = g->double_sided;
        m->unlit = g->unlit;
        m->alpha_mode = !strcmp(g->alpha_mode, "MASK") ? SCENE_ALPHA_MASK : !strcmp(g->alpha_mode, "BLEND") ? SCENE_ALPHA_BLEND : SCENE_ALPHA_OPAQUE;
        m->alpha_cutoff = (float)g->alpha_cutoff;
        bn_result r;
        if ((r = material_texture(L, i, "baseColor", &g->base_color_texture, &m->base_color_texture))) return r;
        if ((r = material_texture(L, i, "emissive", &g->emissive_texture, &m->emissive_texture))) return r;
        CHECK_OR_FAIL(isfinite(m->emissive[0]) && isfinite(m->emissive[1]) && isfinite(m->emissive[2]),
                      "material %d: emission is not finite", i);
    }
    s->material_count = (uint32_t)d->material_count;
    return BN_OK;
}

typedef struct stack_item {
    int node;
    dmat parent_world;
} stack_item;

static bn_result flatten(loader *L, const int *parent)
{
    const gltf_doc *d = L->d;
    int scene_index = d->default_scene >= 0 ? d->default_scene : d->scene_count > 0 ? 0 : -1;
    const int *roots = NULL;
    int root_count = 0;
    int *all_roots = NULL;
    if (scene_index >= 0) {
        roots = d->scenes[scene_index].nodes, root_count = d->scenes[scene_index].node_count;
        if (d->scenes[scene_index].environment)
            scene_set_name(L->s->environment, sizeof L->s->environment, d->scenes[scene_index].environment);
        if (d->scene_count > 1) note(L, "drawing scene %d of %d", scene_index, d->scene_count);
    } else {
        // No scene: draw every root node (the spec leaves this to the application).
        all_roots = malloc(((size_t)d->node_count + 1) * sizeof *all_roots);
        if (!all_roots) return fail(L, BN_EFAIL, "out of memory");
        for (int i = 0; i < d->node_count; i++)
            if (parent[i] == -1) all_roots[root_count++] = i;
        roots = all_roots;
        if (root_count) note(L, "no scene defined: drawing all %d root nodes", root_count);
    }
    // Depth-first, pre-order, children in file order; the hierarchy is a tree, so each node is pushed once.
    stack_item *stack = malloc(((size_t)d->node_count + 1) * sizeof *stack);
    if (!stack) {
        free(all_roots);
        return fail(L, BN_EFAIL, "out of memory");
    }
    // A first pass counts vertices and indices, so the scene arrays are allocated once (no realloc copies).
    uint64_t nv = 0, ni = 0;
    int top = 0;
    for (int k = 0; k < root_count; k++) stack[top++].node = roots[k];
    while (top > 0) {
        const gltf_node *n = &d->nodes[stack[--top].node];
        for (int p = 0; n->mesh >= 0 && p < d->meshes[n->mesh].primitive_count; p++) {
            const gltf_primitive *pr = &d->meshes[n->mesh].primitives[p];
            const gltf_accessor *pos = find_attribute(d, pr, "POSITION");
            if (pr->mode < GLTF_TRIANGLES || !pos) continue;
            uint64_t c = pr->indices >= 0 ? d->accessors[pr->indices].count : pos->count;
            nv += pos->count;
            ni += pr->mode == GLTF_TRIANGLES ? c / 3 * 3 : c >= 3 ? 3 * (c - 2) : 0;
        }
        for (int c = 0; c < n->child_count; c++) stack[top++].node = n->children[c];
    }
    if (nv && nv <= UINT32_MAX && ni <= UINT32_MAX && nv * 48 + ni * 4 <= L->max_bytes) {
        if (!reserve_vertices(L, nv) || !reserve(L, (void **)&L->s->indices, &L->index_cap, ni, 4, "indices")) {
            free(all_roots), free(stack);
            return BN_EFAIL;
        }
    }
    top = 0;
    for (int k = root_count - 1; k >= 0; k--) stack[top].node = roots[k], stack[top++].parent_world = dm_identity();
    free(all_roots);
    bn_result r = BN_OK;
    while (top > 0 && !r) {
        stack_item it = stack[--top];
        const gltf_node *n = &d->nodes[it.node];
        dmat local = node_local(n);
        dmat world = dm_mul(&it.parent_world, &local);
        if (n->skin >= 0) note(L, "node %d: skin ignored (the mesh is drawn with the node's transform)", it.node);
        if (n->mesh >= 0)
            for (int p = 0; p < d->meshes[n->mesh].primitive_count && !r; p++) r = emit_primitive(L, it.node, &world, n->mesh, p);
        if (!r && n->camera >= 0) r = emit_camera(L, it.node, &world);
        if (!r && n->light >= 0) r = emit_light(L, it.node, &world);
        for (int c = n->child_count - 1; c >= 0 && !r; c--) stack[top].node = n->children[c], stack[top++].parent_world = world;
    }
    free(stack);
    return r;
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
        return fail(&L, BN_EINPUT, "the JSON starts with a byte order mark (glTF requires UTF-8 without BOM)");
    }
    if (!json_depth_ok(json, json_size)) {
        free(file);
        return fail(&L, BN_EINPUT, "JSON nested deeper than %d levels", JSON_MAX_DEPTH);
    }
    char ext[128];
    if (first_unsupported_required(json, json_size, ext, sizeof ext)) {
        free(file);
        return fail(&L, BN_EINPUT, "requires the unsupported glTF extension %s (supported: " SUPPORTED_EXTENSIONS ")", ext);
    }
    char base_dir[4096], err[512], warn[512];
    path_dirname(path, base_dir, sizeof base_dir);
    gltf_doc doc;
    if (!gltf_doc_parse(json, json_size, binary, bin, bin_size, base_dir, L.max_bytes, &doc, err, sizeof err, warn, sizeof warn)) {
        free(file);
        return fail(&L, BN_EINPUT, "%s", *err ? err : "tinygltf could not parse the file");
    }
    free(file);
    if (*warn) note(&L, "tinygltf: %s", warn);
    L.d = &doc;
    scene_set_name(out->name, sizeof out->name, path);
    int *parent = malloc(((size_t)doc.node_count + 1) * sizeof *parent);
    L.index_stats = malloc(((size_t)doc.accessor_count + 1) * 2 * sizeof *L.index_stats);
    if (!parent || !L.index_stats) r = fail(&L, BN_EFAIL, "out of memory");
    for (int i = 0; !r && i < 2 * doc.accessor_count; i++) L.index_stats[i] = -1;
    if (!r) r = check_document(&L, parent);
    if (!r) r = convert_materials(&L);
    if (!r) r = flatten(&L, parent);
    if (!r && out->index_count == 0) r = fail(&L, BN_EINPUT, "nothing to draw: the scene has no triangles");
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
