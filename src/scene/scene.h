// A scene, in plain C: world-space triangle geometry, materials, textures, punctual lights and cameras.
//
// Conventions (docs/conventions.md): glTF world space, +Y up, right-handed, metres. Loading flattens the node
// hierarchy: every mesh primitive instanced by a node becomes one scene_surface whose vertices are already in
// world space (positions by the node's world matrix, normals by its inverse transpose, re-normalised; a node
// with a negative determinant has its triangles' winding flipped so that front faces stay counter-clockwise).
// All vertex attributes live in shared arrays indexed by the global vertex index; indices are global too.
//
// Units follow glTF: point and spot intensity in candela (lm/sr), directional in lux (lm/m^2), colour linear.
// Emission is material.emissive * KHR_materials_emissive_strength, read as radiance in W/(sr m^2) units of
// the renderer (the same scale as environment map texels).
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "core/log.h"
#include "core/vmath.h"

#define SCENE_NAME_MAX 64

typedef enum scene_alpha_mode { SCENE_ALPHA_OPAQUE, SCENE_ALPHA_MASK, SCENE_ALPHA_BLEND } scene_alpha_mode;

// The texture slots of the glTF 2.0 metallic-roughness material (+ KHR_materials_anisotropy), listed once.
#define SCENE_TEXTURE_SLOTS(X)                                                                                   \
    X(BASE_COLOR, base_color, "baseColor") X(METALLIC_ROUGHNESS, metallic_roughness, "metallicRoughness")        \
    X(NORMAL, normal, "normal") X(OCCLUSION, occlusion, "occlusion") X(EMISSIVE, emissive, "emissive")            \
    X(ANISOTROPY, anisotropy, "anisotropy")
#define SCENE_TEX_ENUM(up, low, gltf) SCENE_TEX_##up,
typedef enum scene_texture_slot { SCENE_TEXTURE_SLOTS(SCENE_TEX_ENUM) SCENE_TEX_COUNT } scene_texture_slot;
#undef SCENE_TEX_ENUM

// How a material samples one texture: its TEXCOORD set and its KHR_texture_transform. The transformed UV is
// uv' = T(offset) * R(rotation) * S(scale) * uv, i.e. (the extension's matrix, rows):
//     u' =  cos(r) sx u + sin(r) sy v + ox
//     v' = -sin(r) sx u + cos(r) sy v + oy
// Identity: offset 0, rotation 0, scale 1 (scene_uv_identity()); note that zero-filled memory is NOT identity.
typedef struct scene_uv_transform {
    int texcoord;            // 0 or 1: TEXCOORD_<n> (KHR_texture_transform's texCoord override already applied)
    float offset[2];
    float rotation;          // radians
    float scale[2];
} scene_uv_transform;

// The glTF 2.0 metallic-roughness material (docs/scenes.md lists what each method uses). Texture indices are
// into scene.textures, -1 = none; uv[slot] says how each is sampled. Make one with scene_material_defaults()
// (glTF's defaults) and change what differs: zero-filled memory names texture 0 and a zero UV scale.
typedef struct scene_material {
    char name[SCENE_NAME_MAX];
    float base_color[4];     // linear RGBA factor
    int base_color_texture;  // sRGB-encoded RGBA
    float metallic, roughness;
    int metallic_roughness_texture; // linear: G = roughness, B = metallic (multiply the factors)
    int normal_texture;      // tangent-space normal (linear, RGB = XYZ * 0.5 + 0.5), needs scene.tangents
    float normal_scale;      // scales the map's X and Y (normalTexture.scale, default 1)
    int occlusion_texture;   // linear R = ambient occlusion
    float occlusion_strength; // occlusion = 1 + strength * (R - 1) (default 1)
    float emissive[3];       // linear, already multiplied by KHR_materials_emissive_strength
    float emissive_strength; // KHR_materials_emissive_strength as read (1 when absent), for reports
    int emissive_texture;    // sRGB-encoded
    // KHR_materials_anisotropy: strength in [0, 1], rotation (radians, from the tangent towards the bitangent);
    // texture RG = direction in tangent space ([0,1] -> [-1,1]), B = strength multiplier (linear).
    float anisotropy_strength, anisotropy_rotation;
    int anisotropy_texture;
    scene_uv_transform uv[SCENE_TEX_COUNT];
    bool double_sided;
    bool unlit;              // KHR_materials_unlit: shade with base colour only
    scene_alpha_mode alpha_mode;
    float alpha_cutoff;      // MASK: alpha < cutoff is not drawn (default 0.5)
    // For `bounce info` (not rendering, not hashed): the material-level glTF extensions read, and those present
    // on the material (or its textures) that bounce ignores, comma-separated.
    char extensions[128];
    char ignored[128];
} scene_material;

typedef enum scene_wrap { SCENE_WRAP_REPEAT, SCENE_WRAP_CLAMP, SCENE_WRAP_MIRROR } scene_wrap;

typedef struct scene_texture {
    char name[SCENE_NAME_MAX];
    uint32_t width, height;
    uint8_t *rgba8;          // width*height*4 bytes, as stored (sRGB for colour textures), row 0 = top (v = 0)
    scene_wrap wrap_s, wrap_t;
    bool nearest;            // magFilter NEAREST
} scene_texture;

typedef enum scene_light_type { SCENE_LIGHT_DIRECTIONAL, SCENE_LIGHT_POINT, SCENE_LIGHT_SPOT } scene_light_type;

typedef struct scene_light {
    char name[SCENE_NAME_MAX];
    scene_light_type type;
    float color[3];          // linear
    float intensity;         // candela (point, spot) or lux (directional)
    float position[3];       // world (point, spot)
    float direction[3];      // world, unit: the direction the light travels (the node's -Z)
    float range;             // 0 = infinite
    float inner_cone, outer_cone; // radians (spot), 0 <= inner < outer <= pi/2
} scene_light;

typedef enum scene_camera_type { SCENE_CAMERA_PERSPECTIVE, SCENE_CAMERA_ORTHOGRAPHIC } scene_camera_type;

typedef struct scene_camera {
    char name[SCENE_NAME_MAX];
    scene_camera_type type;
    float yfov;              // radians (perspective)
    float aspect;            // 0 = use the image's
    float xmag, ymag;        // orthographic half extents
    float znear, zfar;       // zfar 0 = infinite (perspective only)
    mat4 world_from_camera;  // rigid (scale removed); camera looks down its -Z, +Y up
} scene_camera;

typedef struct scene_surface {
    char name[SCENE_NAME_MAX]; // "<node>/<mesh>#<primitive>"
    uint32_t first_index, index_count;   // into scene.indices (triangle list)
    uint32_t first_vertex, vertex_count; // range of global vertices this surface uses
    int material;                        // index into scene.materials (always valid)
} scene_surface;

typedef struct scene {
    char name[256];          // file name or built-in name
    uint64_t content_hash;   // hash of everything that affects rendering (geometry, materials, lights)

    uint32_t vertex_count;
    float *positions;        // 3 per vertex, world space
    float *normals;          // 3 per vertex, world space, unit (generated when the file has none)
    float *texcoords;        // 2 per vertex (TEXCOORD_0; zeros when absent), glTF UV: (0,0) = top-left
    float *texcoords1;       // 2 per vertex (TEXCOORD_1; zeros when absent), NULL = no vertex has a second set
    // 4 per vertex, world space: xyz unit and orthogonal to the normal, w = +-1 the handedness: bitangent =
    // w * cross(normal, tangent.xyz) (glTF TANGENT). From the file (TANGENT), else generated (scene/tangent.h)
    // where the material has a normal map or anisotropy, else any frame around the normal (w = +1).
    // NULL = none (built-in scenes): a renderer that needs a frame builds one around the normal.
    float *tangents;
    float *colors;           // 4 per vertex (COLOR_0; 1 when absent), linear, multiplies base colour

    uint32_t index_count;    // multiple of 3
    uint32_t *indices;       // global vertex indices, counter-clockwise front faces

    uint32_t surface_count;
    scene_surface *surfaces;
    uint32_t material_count; // >= 1 (a default material is appended when a primitive has none)
    scene_material *materials;
    uint32_t texture_count;
    scene_texture *textures;
    uint32_t light_count;
    scene_light *lights;
    uint32_t camera_count;
    scene_camera *cameras;

    float bounds_min[3], bounds_max[3];
    // Environment this scene is meant to be seen under, as an env spec (see image/envmap.h), "" = none.
    // Read from the glTF scene's extras {"bounce": {"environment": "..."}}; --env overrides it.
    char environment[256];
    // glTF extensions the file uses that bounce ignores, comma-separated, "" = none (for `bounce info`).
    char ignored_extensions[256];
} scene;

typedef struct scene_load_opts {
    bool verbose;            // print what was skipped (non-triangle primitives, unsupported optional extensions)
    uint64_t max_bytes;      // refuse files, buffers, decoded images and scene arrays bigger than this (0 = 2 GiB)
    // Optional: on failure the error line (without the "bounce: error: " prefix) is also copied here, so that
    // callers such as the corpus test can tell refusals apart.
    char *error;
    size_t error_cap;
} scene_load_opts;

// Loads a .gltf/.glb file (gltf_load.c; docs/scenes.md lists every check). On failure logs exactly one line
// "<path>: <problem>" and returns BN_EINPUT (malformed or unsupported input) or BN_EFAIL.
bn_result scene_load(const char *path, const scene_load_opts *opts, scene *out);
void scene_free(scene *s);
// Frees the per-vertex arrays and the indices (the arrays become NULL) and keeps everything else: the name, the
// content hash, the counts (for reports only), surfaces, materials, textures, lights, cameras. For a job that has
// copied the geometry it needs (a bake, once its bake mesh is built) and must not hold it twice; nothing may read the
// geometry afterwards. scene_free is still called.
void scene_release_geometry(scene *s);

// The surface named `name`, or whose name starts with "name/" (loaded files name surfaces
// "<node>/<mesh>#<primitive>", so "floor" finds both the built-in's "floor" and "floor/floor#0" of its export);
// -1 when there is none.
int scene_find_surface(const scene *s, const char *name);

// Checks the invariants every loaded or built scene satisfies, i.e. what a renderer may rely on: at least one
// triangle; every index < vertex_count; surfaces tile the index array, use only their own vertex range and a
// material that exists; positions, texcoords, colours, lights, cameras and bounds finite; normals unit (1e-5);
// colours in [0, 1]; materials' factors in range, texture indices valid, UV sets 0 or 1 (1 only with
// texcoords1), UV transforms finite, normal maps and anisotropy only with tangents; tangents (when present) unit,
// orthogonal to the normal and w = +-1; textures non-empty within
// IMAGE_MAX_DIM; light directions unit, intensities >= 0, spot cones 0 <= inner < outer <= pi/2; cameras
// rigid (orthonormal, right-handed) with valid projections. Returns false and describes the first violation in
// `why` (may be NULL). Logs nothing.
bool scene_check(const scene *s, char *why, size_t why_cap);

// glTF's material defaults: white, metallic 1, roughness 1, no textures (identity UV transforms on TEXCOORD_0),
// normal scale and occlusion strength 1, no emission, no anisotropy, opaque, cutoff 0.5, single-sided.
void scene_material_defaults(scene_material *m, const char *name);
int scene_material_texture(const scene_material *m, scene_texture_slot slot); // the slot's texture index, -1 = none
const char *scene_texture_slot_name(scene_texture_slot slot);                 // glTF's name: "baseColor", ...
scene_uv_transform scene_uv_identity(void);
bool scene_uv_is_identity(const scene_uv_transform *t);
// The UV a texture is sampled at (the closed form above), from the vertex's or interpolated TEXCOORD_0/1.
void scene_uv_apply(const scene_uv_transform *t, const float uv0[2], const float uv1[2], float out[2]);
// Whether the scene lights itself: a punctual light, or a surface whose material emits uniformly (emissive
// factor > 0 without an emissive texture: an area light such as the Cornell box's). A textured emission is read as
// surface detail (DamagedHelmet's glowing displays), not as what lights the scene.
bool scene_has_own_light(const scene *s);

// Recomputes bounds and content_hash after any change.
void scene_update_derived(scene *s);
// Area-weighted vertex normals for a surface's triangles (used when a file has no normals).
void scene_generate_normals(scene *s, const scene_surface *surf);

// Built-in scenes (scene/builtin.c), by name; see scene_builtin_names(). Returns BN_EINPUT for an unknown name.
bn_result scene_builtin(const char *name, scene *out);
const char *const *scene_builtin_names(void); // NULL-terminated
const char *scene_builtin_description(const char *name);
// SCENE arguments: a path ending in .gltf/.glb, or a built-in name. NULL or "" = the default built-in scene.
bn_result scene_open(const char *arg, const scene_load_opts *opts, scene *out);
#define SCENE_DEFAULT "cornell"

// Writes a scene as glTF 2.0 (.gltf with an embedded data: buffer): how scenes/ is produced from the built-ins.
bn_result scene_write_gltf(const scene *s, const char *path, bool overwrite);
