// scene_write_gltf: a scene as one self-contained glTF 2.0 .gltf (JSON with one embedded base64 data: buffer).
//
// Layout: one node and one mesh (of one primitive) per surface, with identity transforms (scene vertices are
// already in world space); the vertex arrays are written once (views of positions, normals, texcoords and, when
// any colour differs from 1, colours) and each primitive's accessors select its vertex range by byteOffset;
// indices are written relative to the surface's first vertex, as unsigned ints. Lights (KHR_lights_punctual) and
// cameras get a node each whose matrix carries the position and orientation (the light's -Z = its direction;
// a camera's matrix is its world_from_camera). Emission above 1 is written as emissiveFactor / strength with
// KHR_materials_emissive_strength (strength = the largest component), unlit materials with KHR_materials_unlit.
// Textures are embedded as PNG data: URIs. The environment goes into the scene's extras
// {"bounce": {"environment": "..."}}. Numbers are printed with 9 significant digits, so floats read back exactly.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <stb_image_write.h>

#include "core/json.h"
#include "core/util.h"
#include "scene/scene.h"

typedef struct bytes {
    uint8_t *p;
    size_t n, cap;
} bytes;

static size_t put(bytes *b, const void *data, size_t n)
{
    size_t at = b->n;
    if (b->n + n > b->cap) {
        b->cap = (b->n + n) * 2 + 1024;
        b->p = bn_xrealloc(b->p, b->cap);
    }
    memcpy(b->p + b->n, data, n);
    b->n += n;
    return at;
}

static void png_sink(void *ctx, void *data, int size) { put(ctx, data, (size_t)size); }

static void base64(FILE *f, const uint8_t *p, size_t n)
{
    static const char t[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)p[i] << 16 | (i + 1 < n ? (uint32_t)p[i + 1] << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
        char o[4] = {t[v >> 18 & 63], t[v >> 12 & 63], i + 1 < n ? t[v >> 6 & 63] : '=', i + 2 < n ? t[v & 63] : '='};
        fwrite(o, 1, 4, f);
    }
}

// A data: URI string value written straight to the file (a large buffer need not be built as a C string).
static void data_uri(json_writer *j, const char *mime, const uint8_t *p, size_t n)
{
    fprintf(j->f, "\"data:%s;base64,", mime);
    base64(j->f, p, n);
    fputc('"', j->f);
    j->after_key = false; // what json_string() would have done after its key
}

static void numbers(json_writer *j, const char *key, const float *v, int n)
{
    json_key(j, key);
    json_array_begin(j);
    for (int i = 0; i < n; i++) json_number(j, v[i]);
    json_array_end(j);
}

static void view(json_writer *j, size_t offset, size_t length)
{
    json_object_begin(j);
    json_kint(j, "buffer", 0);
    json_kint(j, "byteOffset", (int64_t)offset);
    json_kint(j, "byteLength", (int64_t)length);
    json_object_end(j);
}

static void accessor(json_writer *j, int view_index, size_t offset, int component, uint32_t count, const char *type,
                     const float *min, const float *max)
{
    json_object_begin(j);
    json_kint(j, "bufferView", view_index);
    if (offset) json_kint(j, "byteOffset", (int64_t)offset);
    json_kint(j, "componentType", component);
    json_kint(j, "count", count);
    json_kstring(j, "type", type);
    if (min) numbers(j, "min", min, 3), numbers(j, "max", max, 3);
    json_object_end(j);
}

// A node matrix whose -Z column is `dir` (unit), whose translation is `pos`.
static void light_matrix(const scene_light *l, float m[16])
{
    vec3 z = v3_scale(v3_load(l->direction), -1), x, y;
    v3_frame(z, &x, &y);
    memset(m, 0, 16 * sizeof *m);
    v3_store(m, x), v3_store(m + 4, y), v3_store(m + 8, z), v3_store(m + 12, v3_load(l->position));
    m[15] = 1;
}

// The binary payload: vertex arrays, then per-surface indices (relative to the surface's first vertex), nothing
// else (textures go into data: URIs). Colours only when one differs from 1.
typedef struct payload {
    bytes bin;
    size_t pos_off, nrm_off, uv_off, col_off, idx_off;
    bool has_colors;
} payload;

static void build_payload(const scene *s, payload *p)
{
    memset(p, 0, sizeof *p);
    for (size_t i = 0; i < 4 * (size_t)s->vertex_count && !p->has_colors; i++) p->has_colors = s->colors[i] != 1.0f;
    p->pos_off = put(&p->bin, s->positions, 12 * (size_t)s->vertex_count);
    p->nrm_off = put(&p->bin, s->normals, 12 * (size_t)s->vertex_count);
    p->uv_off = put(&p->bin, s->texcoords, 8 * (size_t)s->vertex_count);
    p->col_off = p->has_colors ? put(&p->bin, s->colors, 16 * (size_t)s->vertex_count) : 0;
    p->idx_off = p->bin.n;
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const scene_surface *f = &s->surfaces[i];
        for (uint32_t k = 0; k < f->index_count; k++) {
            uint32_t v = s->indices[f->first_index + k] - f->first_vertex;
            put(&p->bin, &v, 4);
        }
    }
}

// asset, extensionsUsed, the scene (every node; the environment in its extras).
static void write_asset_and_scene(json_writer *j, const scene *s)
{
    bool emissive_strength = false, unlit = false;
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        emissive_strength |= m->emissive[0] > 1 || m->emissive[1] > 1 || m->emissive[2] > 1;
        unlit |= m->unlit;
    }
    json_key(j, "asset");
    json_object_begin(j);
    json_kstring(j, "version", "2.0");
    json_kstring(j, "generator", "bounce scene_write_gltf");
    json_object_end(j);
    if (s->light_count || emissive_strength || unlit) {
        json_key(j, "extensionsUsed");
        json_array_begin(j);
        if (s->light_count) json_string(j, "KHR_lights_punctual");
        if (emissive_strength) json_string(j, "KHR_materials_emissive_strength");
        if (unlit) json_string(j, "KHR_materials_unlit");
        json_array_end(j);
    }
    json_kint(j, "scene", 0);
    uint32_t node_count = s->surface_count + s->light_count + s->camera_count;
    json_key(j, "scenes");
    json_array_begin(j);
    json_object_begin(j);
    json_kstring(j, "name", path_basename(s->name));
    json_key(j, "nodes");
    json_array_begin(j);
    for (uint32_t i = 0; i < node_count; i++) json_int(j, i);
    json_array_end(j);
    if (*s->environment) {
        json_key(j, "extras");
        json_object_begin(j);
        json_key(j, "bounce");
        json_object_begin(j);
        json_kstring(j, "environment", s->environment);
        json_object_end(j);
        json_object_end(j);
    }
    json_object_end(j);
    json_array_end(j);
}

// Nodes: one per surface (its mesh), then one per light, then one per camera.
static void write_nodes(json_writer *j, const scene *s)
{
    json_key(j, "nodes");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->surface_count; i++) {
        json_object_begin(j);
        json_kstring(j, "name", s->surfaces[i].name);
        json_kint(j, "mesh", i);
        json_object_end(j);
    }
    for (uint32_t i = 0; i < s->light_count; i++) {
        float m[16];
        light_matrix(&s->lights[i], m);
        json_object_begin(j);
        json_kstring(j, "name", s->lights[i].name);
        numbers(j, "matrix", m, 16);
        json_key(j, "extensions");
        json_object_begin(j);
        json_key(j, "KHR_lights_punctual");
        json_object_begin(j);
        json_kint(j, "light", i);
        json_object_end(j);
        json_object_end(j);
        json_object_end(j);
    }
    for (uint32_t i = 0; i < s->camera_count; i++) {
        json_object_begin(j);
        json_kstring(j, "name", s->cameras[i].name);
        numbers(j, "matrix", s->cameras[i].world_from_camera.m, 16);
        json_kint(j, "camera", i);
        json_object_end(j);
    }
    json_array_end(j);
}

// Meshes, accessors, views and the buffer. Views: 0 positions, 1 normals, 2 texcoords, 3 indices, (4 colours);
// each surface has attrs_per_surface accessors in that order (colours last).
static void write_geometry(json_writer *j, const scene *s, const payload *p)
{
    int attrs_per_surface = p->has_colors ? 5 : 4;
    json_key(j, "meshes");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->surface_count; i++) {
        int a = (int)i * attrs_per_surface;
        json_object_begin(j);
        json_kstring(j, "name", s->surfaces[i].name);
        json_key(j, "primitives");
        json_array_begin(j);
        json_object_begin(j);
        json_key(j, "attributes");
        json_object_begin(j);
        json_kint(j, "POSITION", a);
        json_kint(j, "NORMAL", a + 1);
        json_kint(j, "TEXCOORD_0", a + 2);
        if (p->has_colors) json_kint(j, "COLOR_0", a + 4);
        json_object_end(j);
        json_kint(j, "indices", a + 3);
        json_kint(j, "material", s->surfaces[i].material);
        json_object_end(j);
        json_array_end(j);
        json_object_end(j);
    }
    json_array_end(j);

    json_key(j, "accessors");
    json_array_begin(j);
    size_t idx_at = 0;
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const scene_surface *f = &s->surfaces[i];
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t v = f->first_vertex; v < f->first_vertex + f->vertex_count; v++)
            for (int k = 0; k < 3; k++) {
                float x = s->positions[3 * (size_t)v + k];
                lo[k] = x < lo[k] ? x : lo[k], hi[k] = x > hi[k] ? x : hi[k];
            }
        accessor(j, 0, 12 * (size_t)f->first_vertex, 5126, f->vertex_count, "VEC3", lo, hi);
        accessor(j, 1, 12 * (size_t)f->first_vertex, 5126, f->vertex_count, "VEC3", NULL, NULL);
        accessor(j, 2, 8 * (size_t)f->first_vertex, 5126, f->vertex_count, "VEC2", NULL, NULL);
        accessor(j, 3, idx_at, 5125, f->index_count, "SCALAR", NULL, NULL);
        if (p->has_colors) accessor(j, 4, 16 * (size_t)f->first_vertex, 5126, f->vertex_count, "VEC4", NULL, NULL);
        idx_at += 4 * (size_t)f->index_count;
    }
    json_array_end(j);

    json_key(j, "bufferViews");
    json_array_begin(j);
    view(j, p->pos_off, 12 * (size_t)s->vertex_count);
    view(j, p->nrm_off, 12 * (size_t)s->vertex_count);
    view(j, p->uv_off, 8 * (size_t)s->vertex_count);
    view(j, p->idx_off, p->bin.n - p->idx_off);
    if (p->has_colors) view(j, p->col_off, 16 * (size_t)s->vertex_count);
    json_array_end(j);

    json_key(j, "buffers");
    json_array_begin(j);
    json_object_begin(j);
    json_kint(j, "byteLength", (int64_t)p->bin.n);
    json_key(j, "uri");
    data_uri(j, "application/octet-stream", p->bin.p, p->bin.n);
    json_object_end(j);
    json_array_end(j);
}

static void texture_ref(json_writer *j, const char *key, int index)
{
    json_key(j, key);
    json_object_begin(j);
    json_kint(j, "index", index);
    json_object_end(j);
}

static void write_materials(json_writer *j, const scene *s)
{
    json_key(j, "materials");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        json_object_begin(j);
        json_kstring(j, "name", m->name);
        json_key(j, "pbrMetallicRoughness");
        json_object_begin(j);
        numbers(j, "baseColorFactor", m->base_color, 4);
        if (m->base_color_texture >= 0) texture_ref(j, "baseColorTexture", m->base_color_texture);
        json_knumber(j, "metallicFactor", m->metallic);
        json_knumber(j, "roughnessFactor", m->roughness);
        json_object_end(j);
        float strength = fmaxf(fmaxf(m->emissive[0], m->emissive[1]), fmaxf(m->emissive[2], 1.0f));
        if (m->emissive[0] > 0 || m->emissive[1] > 0 || m->emissive[2] > 0) {
            float e[3] = {m->emissive[0] / strength, m->emissive[1] / strength, m->emissive[2] / strength};
            numbers(j, "emissiveFactor", e, 3);
        }
        if (m->emissive_texture >= 0) texture_ref(j, "emissiveTexture", m->emissive_texture);
        if (m->alpha_mode != SCENE_ALPHA_OPAQUE) json_kstring(j, "alphaMode", m->alpha_mode == SCENE_ALPHA_MASK ? "MASK" : "BLEND");
        if (m->alpha_mode == SCENE_ALPHA_MASK) json_knumber(j, "alphaCutoff", m->alpha_cutoff);
        if (m->double_sided) json_kbool(j, "doubleSided", true);
        if (strength > 1 || m->unlit) {
            json_key(j, "extensions");
            json_object_begin(j);
            if (strength > 1) {
                json_key(j, "KHR_materials_emissive_strength");
                json_object_begin(j);
                json_knumber(j, "emissiveStrength", strength);
                json_object_end(j);
            }
            if (m->unlit) {
                json_key(j, "KHR_materials_unlit");
                json_object_begin(j);
                json_object_end(j);
            }
            json_object_end(j);
        }
        json_object_end(j);
    }
    json_array_end(j);
}

// Samplers, textures and images (one each per scene texture, PNG data: URIs); false when a PNG cannot be encoded.
static bool write_textures(json_writer *j, const scene *s)
{
    bool ok = true;
    if (!s->texture_count) return ok;
    json_key(j, "samplers");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        static const int wrap[] = {10497, 33071, 33648};
        const scene_texture *t = &s->textures[i];
        json_object_begin(j);
        json_kint(j, "magFilter", t->nearest ? 9728 : 9729);
        json_kint(j, "wrapS", wrap[t->wrap_s]);
        json_kint(j, "wrapT", wrap[t->wrap_t]);
        json_object_end(j);
    }
    json_array_end(j);
    json_key(j, "textures");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        json_object_begin(j);
        json_kint(j, "sampler", i);
        json_kint(j, "source", i);
        json_object_end(j);
    }
    json_array_end(j);
    json_key(j, "images");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        const scene_texture *t = &s->textures[i];
        bytes png = {0};
        ok &= stbi_write_png_to_func(png_sink, &png, (int)t->width, (int)t->height, 4, t->rgba8, (int)t->width * 4) != 0;
        json_object_begin(j);
        if (*t->name) json_kstring(j, "name", t->name);
        json_key(j, "uri");
        data_uri(j, "image/png", png.p, png.n);
        json_object_end(j);
        free(png.p);
    }
    json_array_end(j);
    return ok;
}

static void write_cameras(json_writer *j, const scene *s)
{
    if (!s->camera_count) return;
    json_key(j, "cameras");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->camera_count; i++) {
        const scene_camera *c = &s->cameras[i];
        json_object_begin(j);
        json_kstring(j, "name", c->name);
        if (c->type == SCENE_CAMERA_PERSPECTIVE) {
            json_kstring(j, "type", "perspective");
            json_key(j, "perspective");
            json_object_begin(j);
            json_knumber(j, "yfov", c->yfov);
            json_knumber(j, "znear", c->znear);
            if (c->zfar > 0) json_knumber(j, "zfar", c->zfar);
            if (c->aspect > 0) json_knumber(j, "aspectRatio", c->aspect);
            json_object_end(j);
        } else {
            json_kstring(j, "type", "orthographic");
            json_key(j, "orthographic");
            json_object_begin(j);
            json_knumber(j, "xmag", c->xmag);
            json_knumber(j, "ymag", c->ymag);
            json_knumber(j, "znear", c->znear);
            json_knumber(j, "zfar", c->zfar);
            json_object_end(j);
        }
        json_object_end(j);
    }
    json_array_end(j);
}

// The document's KHR_lights_punctual extension: its list of lights.
static void write_lights(json_writer *j, const scene *s)
{
    if (!s->light_count) return;
    json_key(j, "extensions");
    json_object_begin(j);
    json_key(j, "KHR_lights_punctual");
    json_object_begin(j);
    json_key(j, "lights");
    json_array_begin(j);
    for (uint32_t i = 0; i < s->light_count; i++) {
        const scene_light *l = &s->lights[i];
        static const char *const types[] = {"directional", "point", "spot"};
        json_object_begin(j);
        json_kstring(j, "name", l->name);
        json_kstring(j, "type", types[l->type]);
        numbers(j, "color", l->color, 3);
        json_knumber(j, "intensity", l->intensity);
        if (l->range > 0 && l->type != SCENE_LIGHT_DIRECTIONAL) json_knumber(j, "range", l->range);
        if (l->type == SCENE_LIGHT_SPOT) {
            json_key(j, "spot");
            json_object_begin(j);
            json_knumber(j, "innerConeAngle", l->inner_cone);
            json_knumber(j, "outerConeAngle", l->outer_cone);
            json_object_end(j);
        }
        json_object_end(j);
    }
    json_array_end(j);
    json_object_end(j);
    json_object_end(j);
}

static bool write_json(FILE *f, const scene *s)
{
    payload p;
    build_payload(s, &p);
    json_writer jw, *j = &jw;
    json_begin(j, f, false);
    json_object_begin(j);
    write_asset_and_scene(j, s);
    write_nodes(j, s);
    write_geometry(j, s, &p);
    free(p.bin.p);
    write_materials(j, s);
    bool ok = write_textures(j, s);
    write_cameras(j, s);
    write_lights(j, s);
    json_object_end(j);
    json_end(j);
    return ok;
}

bn_result scene_write_gltf(const scene *s, const char *path, bool overwrite)
{
    out_file o;
    bn_result r = out_file_begin(&o, path, overwrite);
    if (r) return r;
    FILE *f = fopen(o.tmp_path, "wb");
    if (!f) {
        log_error("%s: cannot write", path);
        out_file_abort(&o);
        return BN_EFAIL;
    }
    bool ok = write_json(f, s);
    ok &= !ferror(f);
    ok &= fclose(f) == 0;
    if (!ok) {
        log_error("%s: write failed", path);
        out_file_abort(&o);
        return BN_EFAIL;
    }
    return out_file_commit(&o);
}
