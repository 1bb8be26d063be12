// The tinygltf shim (gltf.cpp, the project's only C++ file) behind a plain C API.
//
// gltf_doc_parse() runs tinygltf 2.7 (Debian's prebuilt libtinygltf) on a .gltf or .glb held in memory and
// exposes the parsed document as plain C structs: indices are copied as tinygltf parsed them (NOT checked:
// tinygltf accepts out-of-range references, node loops, views past the end of their buffer ...), numbers and
// array lengths as found, strings and buffer bytes as pointers into the document. Every check, and the
// flattening into a `scene`, happens in C (gltf_load.c); the shim only parses.
//
// What the shim does guarantee:
//  - no C++ exception escapes (std::bad_alloc, std::out_of_range ... become a one-line error message);
//  - tinygltf opens no file outside the scene's folder: its filesystem callbacks resolve "." and ".." in a URI
//    lexically (after tinygltf's percent-decoding; "sub/../x.bin" is x.bin) and refuse absolute URIs, a ".." that
//    climbs above the folder and any symbolic link leading out of it, and refuse files larger than `max_bytes`;
//  - a document that requires an extension not in `supported_extensions` is refused by its name, even where
//    tinygltf fails on the extension's data first;
//  - images are not decoded by tinygltf: their encoded bytes are kept (decoding, with size checks, is done in C
//    only for images that a material uses), and an image stored in a buffer view is only read after the view has
//    been checked against its buffer (tinygltf 2.7 itself reads past the buffer there);
//  - tinygltf only ever sees a canonical .glb (JSON chunk, then at most one BIN chunk, lengths consistent) that
//    the shim rebuilds from chunks the C side has checked (tinygltf 2.7 reads up to 8 bytes past the end of a
//    GLB whose BIN chunk header overruns the file, and refuses valid files with unknown chunks).
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// glTF enums (the JSON values)
enum {
    GLTF_BYTE = 5120, GLTF_UNSIGNED_BYTE = 5121, GLTF_SHORT = 5122, GLTF_UNSIGNED_SHORT = 5123,
    GLTF_INT = 5124, GLTF_UNSIGNED_INT = 5125, GLTF_FLOAT = 5126,
};
enum { GLTF_POINTS, GLTF_LINES, GLTF_LINE_LOOP, GLTF_LINE_STRIP, GLTF_TRIANGLES, GLTF_TRIANGLE_STRIP, GLTF_TRIANGLE_FAN };
enum { GLTF_NEAREST = 9728, GLTF_LINEAR = 9729, GLTF_CLAMP_TO_EDGE = 33071, GLTF_MIRRORED_REPEAT = 33648, GLTF_REPEAT = 10497 };

typedef enum gltf_type { GLTF_TYPE_INVALID, GLTF_SCALAR, GLTF_VEC2, GLTF_VEC3, GLTF_VEC4, GLTF_MAT2, GLTF_MAT3, GLTF_MAT4 } gltf_type;

// An index that the JSON held but that cannot be represented (a number that is not an integer, a wrong type):
// the loader refuses it like any other out-of-range index.
#define GLTF_BAD_INDEX (-2)

typedef struct gltf_buffer {
    const char *uri;            // as written (percent-encoded), "" for the GLB BIN chunk
    const uint8_t *data;        // loaded bytes (tinygltf checked the size against byteLength for files)
    uint64_t size;
} gltf_buffer;

typedef struct gltf_buffer_view {
    int buffer;
    uint64_t offset, length;
    uint64_t stride;            // 0 = not given (tightly packed)
    int target;                 // 34962 ARRAY_BUFFER, 34963 ELEMENT_ARRAY_BUFFER, 0 = not given
} gltf_buffer_view;

typedef struct gltf_accessor {
    int view;                   // -1 = none (all zeros, or only the sparse values)
    uint64_t offset;
    int component;              // GLTF_FLOAT, GLTF_UNSIGNED_SHORT ...
    bool normalized;
    uint64_t count;
    gltf_type type;
    bool sparse;
    int64_t sparse_count;
    int sparse_indices_view, sparse_indices_component;
    int64_t sparse_indices_offset;
    int sparse_values_view;
    int64_t sparse_values_offset;
} gltf_accessor;

typedef struct gltf_attribute {
    const char *name;           // "POSITION", "NORMAL", "TEXCOORD_0", "COLOR_0", ...
    int accessor;
} gltf_attribute;

typedef struct gltf_primitive {
    gltf_attribute *attributes;
    int attribute_count;
    int indices;                // -1 = not indexed
    int material;               // -1 = default material
    int mode;                   // GLTF_TRIANGLES ...
    int target_count;           // morph targets (ignored: the base shape is drawn)
    int *target_accessors;      // the accessors of all morph target attributes (checked, not read)
    int target_accessor_count;
} gltf_primitive;

typedef struct gltf_mesh {
    const char *name;
    gltf_primitive *primitives;
    int primitive_count;
} gltf_mesh;

typedef struct gltf_node {
    const char *name;
    int mesh, camera, skin;
    int light;                  // KHR_lights_punctual light, -1 = none, GLTF_BAD_INDEX = malformed extension
    int *children;
    int child_count;
    // Array lengths as found in the file (valid: 0 or 16, 0 or 3, 0 or 4, 0 or 3); values beyond the fixed sizes
    // are dropped.
    int matrix_len, translation_len, rotation_len, scale_len;
    double matrix[16];          // column-major
    double translation[3], rotation[4], scale[3]; // rotation quaternion (x, y, z, w)
} gltf_node;

typedef struct gltf_scene {
    const char *name;
    int *nodes;
    int node_count;
    // extras {"bounce": {"environment": "..."}}; NULL = absent; bad_environment = present but not a string
    const char *environment;
    bool bad_environment;
} gltf_scene;

typedef struct gltf_texture_ref {
    int index;                  // -1 = none
    int texcoord;
    double factor;              // normalTexture.scale, occlusionTexture.strength (1 for the others)
    // KHR_texture_transform on this reference; bad_transform: present but malformed (not an object, a member of
    // the wrong type or length). Defaults: offset 0, rotation 0, scale 1, texcoord_override -1 (none).
    bool has_transform, bad_transform;
    double offset[2], rotation, scale[2];
    int texcoord_override;
} gltf_texture_ref;

typedef struct gltf_material {
    const char *name;
    int base_color_len;         // valid: 4
    double base_color[4];
    gltf_texture_ref base_color_texture;
    double metallic, roughness;
    int emissive_len;           // valid: 3
    double emissive[3];
    gltf_texture_ref emissive_texture;
    gltf_texture_ref metallic_roughness_texture, normal_texture, occlusion_texture;
    double emissive_strength;   // KHR_materials_emissive_strength (1 when absent, NaN when malformed)
    bool unlit;                 // KHR_materials_unlit present
    // KHR_materials_anisotropy (has_anisotropy: present; bad_anisotropy: malformed): strength (default 0),
    // rotation (radians, default 0), texture.
    bool has_anisotropy, bad_anisotropy;
    double anisotropy_strength, anisotropy_rotation;
    gltf_texture_ref anisotropy_texture;
    bool double_sided;
    const char *alpha_mode;     // "OPAQUE", "MASK", "BLEND" (anything else is invalid)
    double alpha_cutoff;
    // Names of the extensions on the material and on its texture references (each once, in the order met;
    // KHR_texture_transform included), for reporting what is used and ignored.
    const char *const *extensions;
    int extension_count;
} gltf_material;

typedef struct gltf_texture {
    int source;                 // image, -1 = none (e.g. only an extension's source)
    int sampler;                // -1 = default sampler
} gltf_texture;

typedef struct gltf_sampler {
    int mag_filter, min_filter; // -1 = not given
    int wrap_s, wrap_t;
} gltf_sampler;

typedef struct gltf_image {
    const char *name;
    const char *uri;            // "" for buffer-view images; data: URIs are decoded by tinygltf
    const char *mime_type;
    int view;                   // -1 = from the URI
    const uint8_t *data;        // encoded bytes (PNG, JPEG ...); NULL when the file could not be read
    uint64_t size;
} gltf_image;

typedef enum gltf_camera_type { GLTF_CAMERA_INVALID, GLTF_CAMERA_PERSPECTIVE, GLTF_CAMERA_ORTHOGRAPHIC } gltf_camera_type;

typedef struct gltf_camera {
    const char *name;
    gltf_camera_type type;
    double yfov, aspect;        // perspective (aspect 0 = not given)
    double xmag, ymag;          // orthographic
    double znear, zfar;         // perspective zfar 0 = not given (infinite)
} gltf_camera;

typedef enum gltf_light_type { GLTF_LIGHT_INVALID, GLTF_LIGHT_DIRECTIONAL, GLTF_LIGHT_POINT, GLTF_LIGHT_SPOT } gltf_light_type;

typedef struct gltf_light {
    const char *name;
    gltf_light_type type;
    int color_len;              // 0 = not given (white), valid: 3
    double color[3];
    double intensity;
    double range;               // 0 = not given (infinite)
    double inner_cone, outer_cone;
} gltf_light;

typedef struct gltf_doc {
    const char *version, *min_version; // asset.version, asset.minVersion ("" when absent)
    const char **extensions_used, **extensions_required;
    int extensions_used_count, extensions_required_count;
    int default_scene;          // -1 = not given

    gltf_buffer *buffers;           int buffer_count;
    gltf_buffer_view *views;        int view_count;
    gltf_accessor *accessors;       int accessor_count;
    gltf_mesh *meshes;              int mesh_count;
    gltf_node *nodes;               int node_count;
    gltf_scene *scenes;             int scene_count;
    gltf_material *materials;       int material_count;
    gltf_texture *textures;         int texture_count;
    gltf_sampler *samplers;         int sampler_count;
    gltf_image *images;             int image_count;
    gltf_camera *cameras;           int camera_count;
    gltf_light *lights;             int light_count;
    int skin_count;

    void *impl_;                // the tinygltf::Model and the shim's storage
} gltf_doc;

// Parses a glTF document: `json` (json_size bytes) is the .gltf file or the JSON chunk of a .glb (binary = true),
// `bin` the .glb's BIN chunk (NULL when it has none). The .glb container itself is checked by the caller
// (gltf_load.c); the shim hands tinygltf a canonical GLB rebuilt from the two chunks. External URIs are resolved
// in `base_dir`, which the shim never leaves; files that URIs name may not exceed `max_bytes`.
// On failure returns false and writes one line (no file name prefix, no newline) into err, or, when the document
// requires an extension missing from `supported_extensions` (NULL-terminated), that extension's name into
// `unsupported` (err then empty). On success the caller owns *doc and frees it with gltf_doc_free(); tinygltf's
// warnings, if any, are in warn (first line).
bool gltf_doc_parse(const uint8_t *json, size_t json_size, bool binary, const uint8_t *bin, size_t bin_size,
                    const char *base_dir, uint64_t max_bytes, const char *const *supported_extensions, gltf_doc *doc,
                    char *err, size_t err_cap, char *warn, size_t warn_cap, char *unsupported, size_t unsupported_cap);
void gltf_doc_free(gltf_doc *doc);

#ifdef __cplusplus
}
#endif
