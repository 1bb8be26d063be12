// Scene lifetime, derived data (bounds, content hash), normal generation, and scene_open().
#include "scene/scene.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hash.h"
#include "core/util.h"
#include "scene/scene_internal.h"

void scene_free(scene *s)
{
    if (!s) return;
    free(s->positions);
    free(s->normals);
    free(s->texcoords);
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

void scene_set_name(char *dst, size_t cap, const char *src)
{
    if (!cap) return;
    size_t n = src ? strlen(src) : 0;
    if (n >= cap) n = cap - 1;
    if (n) memcpy(dst, src, n);
    dst[n] = 0;
}

static uint64_t hash_f(uint64_t h, const float *v, size_t n) { return hash64(h, v, n * sizeof *v); }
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
    h = hash_i(h, s->index_count);
    h = hash64(h, s->indices, (size_t)s->index_count * sizeof *s->indices);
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
    }
    h = hash_i(h, s->texture_count);
    for (uint32_t i = 0; i < s->texture_count; i++) {
        const scene_texture *t = &s->textures[i];
        h = hash_i(h, t->width), h = hash_i(h, t->height);
        h = hash64(h, t->rgba8, (size_t)t->width * t->height * 4);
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

void scene_normals_area_weighted(const float *positions, const uint32_t *idx, uint64_t index_count,
                                 uint32_t first_vertex, uint32_t vertex_count, float *normals)
{
    double *acc = bn_xcalloc((size_t)vertex_count * 3 + 1, sizeof *acc);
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
        float *o = normals + 3 * ((size_t)first_vertex + k);
        if (len > 0 && isfinite(len)) o[0] = (float)(n[0] / len), o[1] = (float)(n[1] / len), o[2] = (float)(n[2] / len);
        else o[0] = 0, o[1] = 1, o[2] = 0;
    }
    free(acc);
}

void scene_generate_normals(scene *s, const scene_surface *surf)
{
    scene_normals_area_weighted(s->positions, s->indices + surf->first_index, surf->index_count, surf->first_vertex,
                                surf->vertex_count, s->normals);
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
