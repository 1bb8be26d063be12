// The checks of a parsed glTF document that tinygltf 2.7 does not make (docs/scenes.md lists them): every object
// of the kinds the loader reads, whether or not the scene uses it, is checked before anything is flattened, so
// the flattening (gltf_flatten.c) and the accessor readers (gltf_accessor.c) may rely on every index and range.
// The first problem is reported (gltf_fail) and ends the load.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "scene/gltf_internal.h"

static bool parse_version(const char *v, long *major, long *minor)
{
    char *end;
    if (!v || !(*v >= '0' && *v <= '9')) return false;
    *major = strtol(v, &end, 10);
    if (*end != '.' || !(end[1] >= '0' && end[1] <= '9')) return false;
    *minor = strtol(end + 1, &end, 10);
    return *end == 0;
}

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
    gltf_fail(L, BN_EINPUT, "accessors overlap too much: checking them would read more than 16 times the buffers' bytes");
    return false;
}

static bn_result check_accessor(loader *L, int i)
{
    const gltf_doc *d = L->d;
    const gltf_accessor *a = &d->accessors[i];
    CHECK_OR_FAIL(a->type != GLTF_TYPE_INVALID, "accessor %d: invalid type", i);
    int cs = gltf_component_size(a->component);
    CHECK_OR_FAIL(cs > 0, "accessor %d: componentType %d is not allowed in glTF 2.0", i, a->component);
    CHECK_OR_FAIL(a->count >= 1, "accessor %d: count is 0", i);
    CHECK_OR_FAIL(!a->normalized || (a->component != GLTF_FLOAT && a->component != GLTF_UNSIGNED_INT),
                  "accessor %d: only byte and short accessors can be normalized", i);
    uint64_t elem = gltf_element_size(a->type, a->component);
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
        uint64_t extent = gltf_element_extent(a->type, a->component);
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
        int n = gltf_type_components(a->type);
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
        int ics = gltf_component_size(ic);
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
            uint64_t idx = gltf_read_uint(p + k * (uint64_t)ics, ic);
            CHECK_OR_FAIL(idx < a->count, "accessor %d: sparse index %llu (element %llu) is out of range (count %llu)", i,
                          (unsigned long long)idx, (unsigned long long)k, (unsigned long long)a->count);
            CHECK_OR_FAIL(k == 0 || idx > prev, "accessor %d: sparse indices are not strictly increasing (element %llu)", i,
                          (unsigned long long)k);
            prev = idx;
        }
        if (a->component == GLTF_FLOAT) {
            const uint8_t *vp = view_data(d, a->sparse_values_view) + vo;
            for (uint64_t k = 0; k < n * (uint64_t)gltf_type_components(a->type); k++) {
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
            if (fabs(len - 1) > 1e-3) gltf_note(L, "node %d: rotation quaternion of length %g normalised", i, len);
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
            return gltf_fail(L, BN_EINPUT, "node %d: is part of a node loop (its ancestors lead back to it)", k);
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
    CHECK_OR_FAIL(!t->bad_transform, "material %d: %s texture: malformed KHR_texture_transform (offset and scale are 2 numbers, "
                  "rotation a number, texCoord an integer)", m, what);
    CHECK_OR_FAIL(isfinite(t->offset[0]) && isfinite(t->offset[1]) && isfinite(t->rotation) && isfinite(t->scale[0]) &&
                      isfinite(t->scale[1]),
                  "material %d: %s texture: KHR_texture_transform has a non-finite value", m, what);
    CHECK_OR_FAIL(t->texcoord_override >= -1, "material %d: %s texture: KHR_texture_transform texCoord %d is negative", m, what,
                  t->texcoord_override);
    CHECK_OR_FAIL(isfinite(t->factor), "material %d: %s texture: scale/strength is not finite", m, what);
    return BN_OK;
}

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
        if (!spend(L, a->count * (uint64_t)gltf_component_size(a->component))) return BN_EINPUT;
        uint32_t *v = malloc((size_t)a->count * sizeof *v);
        if (!v) return gltf_fail(L, BN_EFAIL, "out of memory reading %llu indices", (unsigned long long)a->count);
        gltf_read_indices(d, a, v);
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

// asset.version and minVersion; required extensions (the shim has refused unsupported ones already, before
// tinygltf could fail on their data) and optional ones.
static bn_result check_asset(loader *L)
{
    const gltf_doc *d = L->d;
    long major, minor;
    CHECK_OR_FAIL(parse_version(d->version, &major, &minor), "asset.version '%s' is not of the form major.minor", d->version);
    CHECK_OR_FAIL(major == 2, "unsupported glTF version %s (only 2.x)", d->version);
    if (d->min_version && *d->min_version) {
        long mj, mn;
        CHECK_OR_FAIL(parse_version(d->min_version, &mj, &mn), "asset.minVersion '%s' is not of the form major.minor", d->min_version);
        CHECK_OR_FAIL(mj == 2 && mn == 0, "asset.minVersion %s: this loader implements glTF 2.0", d->min_version);
    }
    for (int i = 0; i < d->extensions_required_count; i++)
        CHECK_OR_FAIL(gltf_is_supported_extension(d->extensions_required[i]),
                      "requires the unsupported glTF extension %s (supported: " GLTF_SUPPORTED_EXTENSIONS ")", d->extensions_required[i]);
    // Unsupported optional extensions are named after the materials are read (gltf_material.c), once.
    return BN_OK;
}

// Every reference of every primitive, then their counts and index values.
static bn_result check_meshes(loader *L)
{
    const gltf_doc *d = L->d;
    bn_result r = BN_OK;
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
    return BN_OK;
}

// The default scene, and every scene: its environment, its nodes (existing roots, each listed once).
static bn_result check_scenes(loader *L, const int *parent)
{
    const gltf_doc *d = L->d;
    bn_result r = BN_OK;
    CHECK_OR_FAIL(d->default_scene == -1 || valid_index(d->default_scene, d->scene_count), "default scene %d does not exist",
                  d->default_scene);
    int *seen = malloc(((size_t)d->node_count + 1) * sizeof *seen); // last scene that listed each node
    if (!seen) return gltf_fail(L, BN_EFAIL, "out of memory");
    for (int i = 0; i < d->node_count; i++) seen[i] = -1;
    for (int i = 0; i < d->scene_count; i++) {
        const gltf_scene *sc = &d->scenes[i];
        bool ok = !sc->bad_environment;
        if (!ok) r = gltf_fail(L, BN_EINPUT, "scene %d: extras.bounce.environment must be a string", i);
        for (int k = 0; k < sc->node_count && ok; k++) {
            int n = sc->nodes[k];
            if (!valid_index(n, d->node_count)) r = gltf_fail(L, BN_EINPUT, "scene %d: node %d does not exist", i, n), ok = false;
            else if (parent[n] != -1)
                r = gltf_fail(L, BN_EINPUT, "scene %d: node %d is not a root node (its parent is node %d)", i, n, parent[n]), ok = false;
            else if (seen[n] == i) r = gltf_fail(L, BN_EINPUT, "scene %d: lists node %d twice", i, n), ok = false;
            else seen[n] = i;
        }
        if (!ok) break;
    }
    free(seen);
    if (r) return r;
    return BN_OK;
}

static bn_result check_materials(loader *L)
{
    const gltf_doc *d = L->d;
    bn_result r = BN_OK;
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
        CHECK_OR_FAIL(m->occlusion_texture.factor >= 0 && m->occlusion_texture.factor <= 1,
                      "material %d: occlusionTexture.strength %g is not in [0, 1]", i, m->occlusion_texture.factor);
        CHECK_OR_FAIL(!m->bad_anisotropy, "material %d: malformed KHR_materials_anisotropy (anisotropyStrength and anisotropyRotation "
                      "are numbers, anisotropyTexture a textureInfo)", i);
        CHECK_OR_FAIL(isfinite(m->anisotropy_strength) && m->anisotropy_strength >= 0 && isfinite(m->anisotropy_rotation),
                      "material %d: KHR_materials_anisotropy: strength %g must be >= 0 and rotation finite", i, m->anisotropy_strength);
        if ((r = check_texture_ref(L, "anisotropy", i, &m->anisotropy_texture))) return r;
    }
    return BN_OK;
}

// Textures, samplers and images.
static bn_result check_textures(loader *L)
{
    const gltf_doc *d = L->d;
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
    return BN_OK;
}

static bn_result check_cameras(loader *L)
{
    const gltf_doc *d = L->d;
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
    return BN_OK;
}

static bn_result check_lights(loader *L)
{
    const gltf_doc *d = L->d;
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

bn_result gltf_check_document(loader *L, int *parent)
{
    const gltf_doc *d = L->d;
    bn_result r;
    L->check_budget = 1u << 20;
    for (int i = 0; i < d->buffer_count; i++) L->check_budget += 16 * d->buffers[i].size;
    if ((r = check_asset(L))) return r;
    if ((r = check_views(L))) return r;
    for (int i = 0; i < d->accessor_count; i++)
        if ((r = check_accessor(L, i))) return r;
    if ((r = check_meshes(L))) return r;
    if ((r = check_nodes(L, parent))) return r;
    if ((r = check_scenes(L, parent))) return r;
    if ((r = check_materials(L))) return r;
    if ((r = check_textures(L))) return r;
    if ((r = check_cameras(L))) return r;
    return check_lights(L);
}
