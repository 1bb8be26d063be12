// Scene lifetime, derived data (bounds, content hash), normal generation, and scene_open().
#include "scene/scene.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hash.h"
#include "core/util.h"
#include "image/image.h"
#include "scene/scene_internal.h"

void scene_free(scene *s)
{
    if (!s) return;
    free(s->positions);
    free(s->normals);
    free(s->texcoords);
    free(s->texcoords1);
    free(s->tangents);
    free(s->colors);
    free(s->indices);
    free(s->surfaces);
    free(s->materials);
    for (uint32_t i = 0; i < s->texture_count; i++) free(s->textures[i].rgba8);
    free(s->textures);
    free(s->lights);
    free(s->cameras);
    memset(s, 0, sizeof *s);
}

void scene_release_geometry(scene *s)
{
    free(s->positions), free(s->normals), free(s->texcoords), free(s->texcoords1), free(s->tangents), free(s->colors);
    free(s->indices);
    s->positions = s->normals = s->texcoords = s->texcoords1 = s->tangents = s->colors = NULL;
    s->indices = NULL;
}

void scene_set_name(char *dst, size_t cap, const char *src)
{
    if (!cap) return;
    size_t n = src ? strlen(src) : 0;
    if (n >= cap) n = cap - 1;
    if (n) memcpy(dst, src, n);
    dst[n] = 0;
}

// The bulk arrays are hashed 8 bytes per step: FNV-1a's xor-multiply on 64-bit words followed by a xorshift
// (core's byte-wise hash64 took a fifth of the load time of a 1M-triangle scene). Not cryptographic; a cache key.
static uint64_t hash_words(uint64_t h, const void *data, size_t size)
{
    const uint8_t *p = data;
    size_t i = 0;
    for (; i + 8 <= size; i += 8) {
        uint64_t w;
        memcpy(&w, p + i, 8);
        h = (h ^ w) * 0x100000001b3ull;
        h ^= h >> 29;
    }
    return hash64(h, p + i, size - i);
}
static uint64_t hash_f(uint64_t h, const float *v, size_t n) { return hash_words(h, v, n * sizeof *v); }
static uint64_t hash_i(uint64_t h, int64_t v) { return hash64_u64(h, (uint64_t)v); }

// Field by field (never whole structs: padding bytes and names must not take part). Names, the scene name,
// cameras and the environment do not change what a surface receives and reflects, so they are left out: the
// hash identifies the geometry, materials, textures and punctual lights (the key of PRT transport caches).
static uint64_t content_hash(const scene *s)
{
    uint64_t h = HASH64_INIT;
    h = hash_i(h, s->vertex_count);
    h = hash_f(h, s->positions, 3 * (size_t)s->vertex_count);
    h = hash_f(h, s->normals, 3 * (size_t)s->vertex_count);
    h = hash_f(h, s->texcoords, 2 * (size_t)s->vertex_count);
    h = hash_f(h, s->colors, 4 * (size_t)s->vertex_count);
    h = hash_i(h, s->texcoords1 != NULL), h = hash_i(h, s->tangents != NULL);
    if (s->texcoords1) h = hash_f(h, s->texcoords1, 2 * (size_t)s->vertex_count);
    if (s->tangents) h = hash_f(h, s->tangents, 4 * (size_t)s->vertex_count);
    h = hash_i(h, s->index_count);
    h = hash_words(h, s->indices, (size_t)s->index_count * sizeof *s->indices);
    h = hash_i(h, s->surface_count);
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const scene_surface *f = &s->surfaces[i];
        h = hash_i(h, f->first_index), h = hash_i(h, f->index_count);
        h = hash_i(h, f->first_vertex), h = hash_i(h, f->vertex_count), h = hash_i(h, f->material);
    }
    h = hash_i(h, s->material_count);
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        h = hash_f(h, m->base_color, 4), h = hash_i(h, m->base_color_texture);
        h = hash_f(h, &m->metallic, 1), h = hash_f(h, &m->roughness, 1);
        h = hash_f(h, m->emissive, 3), h = hash_i(h, m->emissive_texture);
        h = hash_i(h, m->double_sided), h = hash_i(h, m->unlit), h = hash_i(h, m->alpha_mode);
        h = hash_f(h, &m->alpha_cutoff, 1);
        h = hash_i(h, m->metallic_roughness_texture), h = hash_i(h, m->normal_texture), h = hash_f(h, &m->normal_scale, 1);
        h = hash_i(h, m->occlusion_texture), h = hash_f(h, &m->occlusion_strength, 1);
        h = hash_f(h, &m->anisotropy_strength, 1), h = hash_f(h, &m->anisotropy_rotation, 1), h = hash_i(h, m->anisotropy_texture);
        for (int k = 0; k < SCENE_TEX_COUNT; k++) {
            const scene_uv_transform *u = &m->uv[k];
            h = hash_i(h, u->texcoord), h = hash_f(h, u->offset, 2), h = hash_f(h, &u->rotation, 1), h = hash_f(h, u->scale, 2);
        }
    }
    h = hash_i(h, s->texture_count);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        const scene_texture *t = &s->textures[i];
        h = hash_i(h, t->width), h = hash_i(h, t->height);
        h = hash_words(h, t->rgba8, (size_t)t->width * t->height * 4);
        h = hash_i(h, t->wrap_s), h = hash_i(h, t->wrap_t), h = hash_i(h, t->nearest);
    }
    h = hash_i(h, s->light_count);
    for (uint32_t i = 0; i < s->light_count; i++) {
        const scene_light *l = &s->lights[i];
        h = hash_i(h, l->type);
        h = hash_f(h, l->color, 3), h = hash_f(h, &l->intensity, 1);
        h = hash_f(h, l->position, 3), h = hash_f(h, l->direction, 3), h = hash_f(h, &l->range, 1);
        h = hash_f(h, &l->inner_cone, 1), h = hash_f(h, &l->outer_cone, 1);
    }
    return h;
}

void scene_update_derived(scene *s)
{
    // Bounds of the vertices that triangles use (unused vertices of an accessor do not count).
    float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    for (uint32_t i = 0; i < s->index_count; i++) {
        const float *p = s->positions + 3 * (size_t)s->indices[i];
        for (int k = 0; k < 3; k++) lo[k] = p[k] < lo[k] ? p[k] : lo[k], hi[k] = p[k] > hi[k] ? p[k] : hi[k];
    }
    for (int k = 0; k < 3; k++) {
        s->bounds_min[k] = s->index_count ? lo[k] : 0;
        s->bounds_max[k] = s->index_count ? hi[k] : 0;
    }
    s->content_hash = content_hash(s);
}

bool scene_normals_area_weighted(const float *positions, const uint32_t *idx, uint64_t index_count,
                                 uint32_t first_vertex, uint32_t vertex_count, float *out)
{
    double *acc = calloc((size_t)vertex_count * 3 + 1, sizeof *acc);
    if (!acc) return false;
    for (uint64_t t = 0; t + 3 <= index_count; t += 3) {
        const float *a = positions + 3 * (size_t)idx[t], *b = positions + 3 * (size_t)idx[t + 1],
                    *c = positions + 3 * (size_t)idx[t + 2];
        double u[3] = {(double)b[0] - a[0], (double)b[1] - a[1], (double)b[2] - a[2]};
        double v[3] = {(double)c[0] - a[0], (double)c[1] - a[1], (double)c[2] - a[2]};
        double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        for (int j = 0; j < 3; j++) {
            uint32_t k = idx[t + j] - first_vertex;
            for (int d = 0; d < 3; d++) acc[3 * (size_t)k + d] += n[d];
        }
    }
    for (uint32_t k = 0; k < vertex_count; k++) {
        double *n = acc + 3 * (size_t)k;
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        float *o = out + 3 * (size_t)k;
        if (len > 0 && isfinite(len)) o[0] = (float)(n[0] / len), o[1] = (float)(n[1] / len), o[2] = (float)(n[2] / len);
        else o[0] = 0, o[1] = 1, o[2] = 0;
    }
    free(acc);
    return true;
}

void scene_generate_normals(scene *s, const scene_surface *surf)
{
    BN_CHECKF(scene_normals_area_weighted(s->positions, s->indices + surf->first_index, surf->index_count, surf->first_vertex,
                                          surf->vertex_count, s->normals + 3 * (size_t)surf->first_vertex),
              "out of memory generating normals for %u vertices", surf->vertex_count);
}

int scene_find_surface(const scene *s, const char *name)
{
    size_t n = strlen(name);
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const char *f = s->surfaces[i].name;
        if (strcmp(f, name) == 0 || (strncmp(f, name, n) == 0 && f[n] == '/')) return (int)i;
    }
    return -1;
}

static bool finite_n(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

#define INVARIANT(cond, ...)                                       \
    do {                                                           \
        if (!(cond)) {                                             \
            if (why && why_cap) snprintf(why, why_cap, __VA_ARGS__); \
            return false;                                          \
        }                                                          \
    } while (0)

// Tangents: unit (1e-5, as normals), orthogonal to the vertex normal (|dot| < 1e-3: the loader orthogonalises in
// double and rounds to float, so the residual is ~1e-7; 1e-3 leaves room for files' own TANGENT after the
// world transform has been applied to both), w exactly +-1.
static bool tangents_ok(const scene *s, char *why, size_t why_cap)
{
    for (uint32_t v = 0; v < s->vertex_count; v++) {
        const float *t = s->tangents + 4 * (size_t)v, *n = s->normals + 3 * (size_t)v;
        double l = sqrt((double)t[0] * t[0] + (double)t[1] * t[1] + (double)t[2] * t[2]);
        double d = (double)t[0] * n[0] + (double)t[1] * n[1] + (double)t[2] * n[2];
        INVARIANT(fabs(l - 1) < 1e-5, "vertex %u: tangent of length %g", v, l);
        INVARIANT(fabs(d) < 1e-3, "vertex %u: tangent not orthogonal to the normal (dot %g)", v, d);
        INVARIANT(t[3] == 1.0f || t[3] == -1.0f, "vertex %u: tangent handedness %g (must be +-1)", v, t[3]);
    }
    return true;
}

// The fields of the full metallic-roughness material: texture indices, their UV sets and transforms, factors.
static bool material_extra_ok(const scene *s, const scene_material *m, uint32_t i, char *why, size_t why_cap)
{
    for (int k = 0; k < SCENE_TEX_COUNT; k++) {
        int t = scene_material_texture(m, (scene_texture_slot)k);
        const scene_uv_transform *u = &m->uv[k];
        INVARIANT(t >= -1 && t < (int)s->texture_count, "material %u: %s texture %d", i, scene_texture_slot_name(k), t);
        INVARIANT(u->texcoord == 0 || u->texcoord == 1, "material %u: %s texture uses TEXCOORD_%d", i, scene_texture_slot_name(k),
                  u->texcoord);
        INVARIANT(t < 0 || u->texcoord == 0 || s->texcoords1, "material %u: %s texture uses TEXCOORD_1, which no vertex has", i,
                  scene_texture_slot_name(k));
        INVARIANT(finite_n(u->offset, 2) && isfinite(u->rotation) && finite_n(u->scale, 2), "material %u: %s texture transform", i,
                  scene_texture_slot_name(k));
    }
    INVARIANT(isfinite(m->normal_scale), "material %u: normal scale", i);
    INVARIANT(m->occlusion_strength >= 0 && m->occlusion_strength <= 1, "material %u: occlusion strength %g", i, m->occlusion_strength);
    INVARIANT(m->anisotropy_strength >= 0 && m->anisotropy_strength <= 1 && isfinite(m->anisotropy_rotation),
              "material %u: anisotropy", i);
    INVARIANT(isfinite(m->emissive_strength) && m->emissive_strength >= 0, "material %u: emissive strength", i);
    INVARIANT(m->normal_texture < 0 || s->tangents, "material %u: normal texture without tangents", i);
    INVARIANT((m->anisotropy_texture < 0 && m->anisotropy_strength == 0) || s->tangents, "material %u: anisotropy without tangents", i);
    return true;
}

bool scene_check(const scene *s, char *why, size_t why_cap)
{
    INVARIANT(s->index_count > 0 && s->index_count % 3 == 0 && s->vertex_count > 0, "%u indices, %u vertices", s->index_count,
              s->vertex_count);
    INVARIANT(s->positions && s->normals && s->texcoords && s->colors && s->indices, "missing arrays");
    for (uint32_t i = 0; i < s->index_count; i++)
        INVARIANT(s->indices[i] < s->vertex_count, "index %u = %u >= %u vertices", i, s->indices[i], s->vertex_count);
    INVARIANT(s->surface_count > 0 && s->material_count > 0, "%u surfaces, %u materials", s->surface_count, s->material_count);
    uint64_t next = 0;
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const scene_surface *f = &s->surfaces[i];
        INVARIANT(f->first_index == next && f->index_count % 3 == 0 && (uint64_t)f->first_index + f->index_count <= s->index_count,
                  "surface %u: index range", i);
        INVARIANT((uint64_t)f->first_vertex + f->vertex_count <= s->vertex_count, "surface %u: vertex range", i);
        INVARIANT(f->material >= 0 && (uint32_t)f->material < s->material_count, "surface %u: material %d", i, f->material);
        for (uint32_t k = 0; k < f->index_count; k++) {
            uint32_t v = s->indices[f->first_index + k];
            INVARIANT(v >= f->first_vertex && v < f->first_vertex + f->vertex_count, "surface %u: index outside its vertices", i);
        }
        next += f->index_count;
    }
    INVARIANT(next == s->index_count, "surfaces do not cover the index array");
    INVARIANT(finite_n(s->positions, 3 * (size_t)s->vertex_count), "non-finite position");
    INVARIANT(finite_n(s->texcoords, 2 * (size_t)s->vertex_count), "non-finite texcoord");
    INVARIANT(!s->texcoords1 || finite_n(s->texcoords1, 2 * (size_t)s->vertex_count), "non-finite texcoord (set 1)");
    if (s->tangents && !tangents_ok(s, why, why_cap)) return false;
    for (uint32_t v = 0; v < s->vertex_count; v++) {
        const float *n = s->normals + 3 * (size_t)v;
        double l = sqrt((double)n[0] * n[0] + (double)n[1] * n[1] + (double)n[2] * n[2]);
        INVARIANT(fabs(l - 1) < 1e-5, "vertex %u: normal of length %g", v, l);
        for (int k = 0; k < 4; k++) {
            float c = s->colors[4 * (size_t)v + k];
            INVARIANT(c >= 0 && c <= 1, "vertex %u: colour %g", v, c);
        }
    }
    for (uint32_t i = 0; i < s->material_count; i++) {
        const scene_material *m = &s->materials[i];
        for (int k = 0; k < 4; k++) INVARIANT(m->base_color[k] >= 0 && m->base_color[k] <= 1, "material %u: base colour", i);
        INVARIANT(m->metallic >= 0 && m->metallic <= 1 && m->roughness >= 0 && m->roughness <= 1, "material %u: metallic/roughness", i);
        for (int k = 0; k < 3; k++) INVARIANT(isfinite(m->emissive[k]) && m->emissive[k] >= 0, "material %u: emission", i);
        INVARIANT(m->base_color_texture >= -1 && m->base_color_texture < (int)s->texture_count, "material %u: base colour texture", i);
        INVARIANT(m->emissive_texture >= -1 && m->emissive_texture < (int)s->texture_count, "material %u: emissive texture", i);
        INVARIANT(isfinite(m->alpha_cutoff) && m->alpha_cutoff >= 0 && m->alpha_mode >= SCENE_ALPHA_OPAQUE && m->alpha_mode <= SCENE_ALPHA_BLEND,
                  "material %u: alpha", i);
        if (!material_extra_ok(s, m, i, why, why_cap)) return false;
    }
    for (uint32_t i = 0; i < s->texture_count; i++) {
        const scene_texture *t = &s->textures[i];
        INVARIANT(t->rgba8 && t->width > 0 && t->height > 0 && t->width <= IMAGE_MAX_DIM && t->height <= IMAGE_MAX_DIM,
                  "texture %u: %u x %u", i, t->width, t->height);
    }
    for (uint32_t i = 0; i < s->light_count; i++) {
        const scene_light *l = &s->lights[i];
        INVARIANT(l->type >= SCENE_LIGHT_DIRECTIONAL && l->type <= SCENE_LIGHT_SPOT, "light %u: type", i);
        INVARIANT(finite_n(l->color, 3) && finite_n(l->position, 3) && finite_n(l->direction, 3) && isfinite(l->intensity) &&
                      isfinite(l->range),
                  "light %u: not finite", i);
        INVARIANT(l->intensity >= 0 && l->range >= 0 && l->color[0] >= 0 && l->color[1] >= 0 && l->color[2] >= 0, "light %u: negative", i);
        INVARIANT(fabsf(v3_len(v3_load(l->direction)) - 1) < 1e-5f, "light %u: direction not unit", i);
        if (l->type == SCENE_LIGHT_SPOT)
            INVARIANT(l->inner_cone >= 0 && l->inner_cone < l->outer_cone && l->outer_cone <= (float)(M_PI / 2), "light %u: cone angles", i);
    }
    for (uint32_t i = 0; i < s->camera_count; i++) {
        const scene_camera *c = &s->cameras[i];
        INVARIANT(finite_n(c->world_from_camera.m, 16), "camera %u: not finite", i);
        if (c->type == SCENE_CAMERA_PERSPECTIVE)
            INVARIANT(c->yfov > 0 && c->yfov < (float)M_PI && c->znear > 0 && (c->zfar == 0 || c->zfar > c->znear) && c->aspect >= 0,
                      "camera %u: perspective", i);
        else
            INVARIANT(c->type == SCENE_CAMERA_ORTHOGRAPHIC && c->xmag != 0 && c->ymag != 0 && c->znear >= 0 && c->zfar > c->znear,
                      "camera %u: orthographic", i);
        vec3 x = v3_load(c->world_from_camera.m), y = v3_load(c->world_from_camera.m + 4), z = v3_load(c->world_from_camera.m + 8);
        INVARIANT(fabsf(v3_len(x) - 1) < 1e-5f && fabsf(v3_len(y) - 1) < 1e-5f && fabsf(v3_len(z) - 1) < 1e-5f &&
                      fabsf(v3_dot(x, y)) < 1e-5f && fabsf(v3_dot(y, z)) < 1e-5f && fabsf(v3_dot(x, z)) < 1e-5f &&
                      v3_dot(v3_cross(x, y), z) > 0.999f,
                  "camera %u: not rigid", i);
    }
    INVARIANT(finite_n(s->bounds_min, 3) && finite_n(s->bounds_max, 3) && s->bounds_min[0] <= s->bounds_max[0] &&
                  s->bounds_min[1] <= s->bounds_max[1] && s->bounds_min[2] <= s->bounds_max[2],
              "bounds");
    return true;
}

bn_result scene_open(const char *arg, const scene_load_opts *opts, scene *out)
{
    memset(out, 0, sizeof *out);
    if (!arg || !*arg) arg = SCENE_DEFAULT;
    if (path_has_extension(arg, ".gltf") || path_has_extension(arg, ".glb")) return scene_load(arg, opts, out);
    for (const char *const *n = scene_builtin_names(); *n; n++)
        if (strcmp(*n, arg) == 0) return scene_builtin(arg, out);
    char list[512] = "";
    for (const char *const *n = scene_builtin_names(); *n; n++) {
        if (*list) strncat(list, ", ", sizeof list - strlen(list) - 1);
        strncat(list, *n, sizeof list - strlen(list) - 1);
    }
    log_error("%s: unknown scene (not a .gltf/.glb file; built-in scenes: %s)", arg, list);
    return BN_EINPUT;
}

void scene_material_defaults(scene_material *m, const char *name)
{
    memset(m, 0, sizeof *m);
    scene_set_name(m->name, sizeof m->name, name ? name : "");
    for (int k = 0; k < 4; k++) m->base_color[k] = 1;
    m->metallic = m->roughness = 1;
    m->base_color_texture = m->metallic_roughness_texture = m->normal_texture = m->occlusion_texture = m->emissive_texture =
        m->anisotropy_texture = -1;
    m->normal_scale = m->occlusion_strength = m->emissive_strength = 1;
    for (int k = 0; k < SCENE_TEX_COUNT; k++) m->uv[k] = scene_uv_identity();
    m->alpha_mode = SCENE_ALPHA_OPAQUE, m->alpha_cutoff = 0.5f;
}

int scene_material_texture(const scene_material *m, scene_texture_slot slot)
{
    switch (slot) {
    case SCENE_TEX_BASE_COLOR: return m->base_color_texture;
    case SCENE_TEX_METALLIC_ROUGHNESS: return m->metallic_roughness_texture;
    case SCENE_TEX_NORMAL: return m->normal_texture;
    case SCENE_TEX_OCCLUSION: return m->occlusion_texture;
    case SCENE_TEX_EMISSIVE: return m->emissive_texture;
    case SCENE_TEX_ANISOTROPY: return m->anisotropy_texture;
    default: return -1;
    }
}

const char *scene_texture_slot_name(scene_texture_slot slot)
{
#define SLOT_NAME(up, low, gltf) gltf,
    static const char *const names[] = {SCENE_TEXTURE_SLOTS(SLOT_NAME)};
#undef SLOT_NAME
    return slot >= 0 && slot < SCENE_TEX_COUNT ? names[slot] : "?";
}

scene_uv_transform scene_uv_identity(void) { return (scene_uv_transform){.texcoord = 0, .scale = {1, 1}}; }

bool scene_uv_is_identity(const scene_uv_transform *t)
{
    return t->offset[0] == 0 && t->offset[1] == 0 && t->rotation == 0 && t->scale[0] == 1 && t->scale[1] == 1;
}

void scene_uv_apply(const scene_uv_transform *t, const float uv0[2], const float uv1[2], float out[2])
{
    const float *uv = t->texcoord == 1 && uv1 ? uv1 : uv0;
    double c = cos(t->rotation), s = sin(t->rotation), u = (double)t->scale[0] * uv[0], v = (double)t->scale[1] * uv[1];
    out[0] = (float)(c * u + s * v + t->offset[0]);
    out[1] = (float)(-s * u + c * v + t->offset[1]);
}

bool scene_has_own_light(const scene *s)
{
    if (s->light_count) return true;
    for (uint32_t i = 0; i < s->surface_count; i++) {
        const scene_material *m = &s->materials[s->surfaces[i].material];
        if (m->emissive_texture < 0 && (m->emissive[0] > 0 || m->emissive[1] > 0 || m->emissive[2] > 0)) return true;
    }
    return false;
}
