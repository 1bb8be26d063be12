// Materials and the textures they use: each texture's image is decoded once (stb_image), after its size has been
// checked against the limits, and only when a material uses it.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <stb_image.h>

#include "core/log.h"
#include "image/image.h"
#include "scene/gltf_internal.h"
#include "scene/scene_internal.h"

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
        gltf_note(L, "texture %d: no core image source (extension sources are not supported); ignored", t);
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
        return gltf_fail(L, BN_EFAIL, "image %d: out of memory", tex->source);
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
    if (ref->has_transform) gltf_note(L, "material %d: KHR_texture_transform of the %s texture ignored", m, what);
    return use_texture(L, ref->index, out);
}

bn_result gltf_convert_materials(loader *L)
{
    const gltf_doc *d = L->d;
    scene *s = L->s;
    s->materials = calloc((size_t)d->material_count + 1, sizeof *s->materials);
    L->texture_map = malloc(((size_t)d->texture_count + 1) * sizeof *L->texture_map);
    if (!s->materials || !L->texture_map) return gltf_fail(L, BN_EFAIL, "out of memory");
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
