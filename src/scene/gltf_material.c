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

// One texture reference of material m into (*out, *uv): its TEXCOORD set (KHR_texture_transform's texCoord
// override wins), its transform, its image. A set other than 0 or 1 leaves the texture out, with a warning.
static bn_result material_texture(loader *L, int m, scene_texture_slot slot, const gltf_texture_ref *ref, int *out,
                                  scene_uv_transform *uv)
{
    *out = -1;
    *uv = scene_uv_identity();
    if (ref->index < 0) return BN_OK;
    int set = ref->texcoord_override >= 0 ? ref->texcoord_override : ref->texcoord;
    if (set > 1) {
        log_warn("%s: material %d: %s texture uses TEXCOORD_%d; only TEXCOORD_0 and TEXCOORD_1 are supported, texture ignored",
                 L->path, m, scene_texture_slot_name(slot), set);
        return BN_OK;
    }
    uv->texcoord = set;
    uv->offset[0] = (float)ref->offset[0], uv->offset[1] = (float)ref->offset[1];
    uv->rotation = (float)ref->rotation;
    uv->scale[0] = (float)ref->scale[0], uv->scale[1] = (float)ref->scale[1];
    return use_texture(L, ref->index, out);
}

// The material-level extensions bounce reads; any other found on a material is listed in its `ignored`.
static const char *const read_material_extensions[] = {"KHR_materials_emissive_strength", "KHR_materials_unlit",
                                                       "KHR_materials_anisotropy", "KHR_texture_transform", NULL};

static bool in_list(const char *const *list, const char *name)
{
    for (; *list; list++)
        if (!strcmp(*list, name)) return true;
    return false;
}

static void append_name(char *list, size_t cap, const char *name)
{
    size_t n = strlen(list);
    if (n) snprintf(list + n, cap - n, ", %s", name);
    else snprintf(list, cap, "%s", name);
}

static void material_extensions(const gltf_material *g, scene_material *m)
{
    m->extensions[0] = m->ignored[0] = 0;
    for (int k = 0; k < g->extension_count; k++) {
        const char *e = g->extensions[k];
        if (in_list(read_material_extensions, e)) append_name(m->extensions, sizeof m->extensions, e);
        else append_name(m->ignored, sizeof m->ignored, e);
    }
}

static bn_result convert_material(loader *L, int i)
{
    const gltf_material *g = &L->d->materials[i];
    scene_material *m = &L->s->materials[i];
    scene_material_defaults(m, g->name);
    for (int k = 0; k < 4; k++) m->base_color[k] = (float)g->base_color[k];
    m->metallic = (float)g->metallic, m->roughness = (float)g->roughness;
    m->emissive_strength = (float)g->emissive_strength;
    for (int k = 0; k < 3; k++) m->emissive[k] = g->emissive_len == 3 ? (float)(g->emissive[k] * g->emissive_strength) : 0.0f;
    m->double_sided = g->double_sided;
    m->unlit = g->unlit;
    m->alpha_mode = !strcmp(g->alpha_mode, "MASK") ? SCENE_ALPHA_MASK : !strcmp(g->alpha_mode, "BLEND") ? SCENE_ALPHA_BLEND : SCENE_ALPHA_OPAQUE;
    m->alpha_cutoff = (float)g->alpha_cutoff;
    m->normal_scale = (float)g->normal_texture.factor;
    m->occlusion_strength = (float)g->occlusion_texture.factor;
    // KHR_materials_anisotropy: the strength is a [0, 1] weight (the extension's BRDF reads it so); larger values
    // are clamped, with a note.
    if (g->anisotropy_strength > 1) gltf_note(L, "material %d: anisotropyStrength %g clamped to 1", i, g->anisotropy_strength);
    m->anisotropy_strength = (float)(g->anisotropy_strength > 1 ? 1 : g->anisotropy_strength);
    m->anisotropy_rotation = (float)g->anisotropy_rotation;
    const gltf_texture_ref *refs[SCENE_TEX_COUNT] = {
        [SCENE_TEX_BASE_COLOR] = &g->base_color_texture, [SCENE_TEX_METALLIC_ROUGHNESS] = &g->metallic_roughness_texture,
        [SCENE_TEX_NORMAL] = &g->normal_texture,         [SCENE_TEX_OCCLUSION] = &g->occlusion_texture,
        [SCENE_TEX_EMISSIVE] = &g->emissive_texture,     [SCENE_TEX_ANISOTROPY] = &g->anisotropy_texture,
    };
    int *slots[SCENE_TEX_COUNT] = {
        [SCENE_TEX_BASE_COLOR] = &m->base_color_texture, [SCENE_TEX_METALLIC_ROUGHNESS] = &m->metallic_roughness_texture,
        [SCENE_TEX_NORMAL] = &m->normal_texture,         [SCENE_TEX_OCCLUSION] = &m->occlusion_texture,
        [SCENE_TEX_EMISSIVE] = &m->emissive_texture,     [SCENE_TEX_ANISOTROPY] = &m->anisotropy_texture,
    };
    for (int k = 0; k < SCENE_TEX_COUNT; k++) {
        bn_result r = material_texture(L, i, (scene_texture_slot)k, refs[k], slots[k], &m->uv[k]);
        if (r) return r;
    }
    material_extensions(g, m);
    CHECK_OR_FAIL(isfinite(m->emissive[0]) && isfinite(m->emissive[1]) && isfinite(m->emissive[2]), "material %d: emission is not finite",
                  i);
    return BN_OK;
}

// Every extension the file uses that bounce does not implement, named once, on one stderr line: those listed in
// extensionsUsed and those found on materials without being listed (required ones were refused before this).
// Called once the load has succeeded, so that a refused file prints its one error line and nothing else.
void gltf_report_ignored_extensions(loader *L)
{
    const gltf_doc *d = L->d;
    char list[512] = "";
    int n = 0;
    const char *seen[64];
    for (int i = 0; i < d->extensions_used_count + d->material_count && n < 64; i++) {
        if (i < d->extensions_used_count) {
            const char *e = d->extensions_used[i];
            bool dup = false;
            for (int k = 0; k < n; k++) dup = dup || !strcmp(seen[k], e);
            if (!*e || dup || gltf_is_supported_extension(e)) continue;
            seen[n++] = e;
            append_name(list, sizeof list, e);
            continue;
        }
        const gltf_material *g = &d->materials[i - d->extensions_used_count];
        for (int j = 0; j < g->extension_count && n < 64; j++) {
            const char *e = g->extensions[j];
            bool dup = false;
            for (int k = 0; k < n; k++) dup = dup || !strcmp(seen[k], e);
            if (dup || gltf_is_supported_extension(e)) continue;
            seen[n++] = e;
            append_name(list, sizeof list, e);
        }
    }
    scene_set_name(L->s->ignored_extensions, sizeof L->s->ignored_extensions, list);
    if (n) log_warn("%s: ignoring the glTF extension%s %s (not supported by bounce; `bounce info` lists what each material uses)",
                    L->path, n > 1 ? "s" : "", list);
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
        bn_result r = convert_material(L, i);
        if (r) return r;
    }
    s->material_count = (uint32_t)d->material_count;
    return BN_OK;
}
