// The glTF loader's internals, shared by its files (not part of the public API):
//   gltf_load.c      scene_load(): reading the file, the .glb container, the checks made before tinygltf parses
//                    (byte order mark, nesting depth), the order of the steps below, error reporting;
//   gltf.cpp         the tinygltf shim (parsing, URI confinement, required extensions; gltf.h);
//   gltf_check.c     the document checks tinygltf does not make (every object of the kinds the loader reads);
//   gltf_accessor.c  element sizes and the decoding of accessors (after the checks);
//   gltf_material.c  materials and the textures they use (decoded with size checks);
//   gltf_flatten.c   the default scene flattened into a `scene`: node transforms, primitives, cameras, lights.
#pragma once
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "core/log.h"
#include "scene/gltf.h"
#include "scene/scene.h"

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
    uint64_t check_budget; // bytes the document checks may still read (see spend() in gltf_check.c)
    int default_material; // scene index of the appended default material, -1 = not yet
    uint64_t out_bytes; // bytes of scene arrays produced so far (bounded by max_bytes)
} loader;

// Logs the first problem of a load as one line "<path>: <problem>" (later calls only return r).
bn_result gltf_fail(loader *L, bn_result r, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
// A verbose-only remark "<path>: <remark>".
void gltf_note(loader *L, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#define CHECK_OR_FAIL(cond, ...)                                     \
    do {                                                             \
        if (!(cond)) return gltf_fail(L, BN_EINPUT, __VA_ARGS__);    \
    } while (0)

// The extensions the loader implements (a file that requires any other is refused, naming it).
#define GLTF_SUPPORTED_EXTENSIONS                                                                                \
    "KHR_lights_punctual, KHR_materials_emissive_strength, KHR_materials_unlit, KHR_materials_anisotropy, "    \
    "KHR_texture_transform"
extern const char *const gltf_supported_extensions[]; // NULL-terminated
bool gltf_is_supported_extension(const char *e);

// gltf_check.c: every check of the parsed document (parent[] receives each node's parent, -1 for roots).
bn_result gltf_check_document(loader *L, int *parent);
// gltf_material.c: scene materials (and the textures they use) from the document's materials.
bn_result gltf_convert_materials(loader *L);
// gltf_material.c: one warning line naming every used extension that bounce ignores (after a successful load).
void gltf_report_ignored_extensions(loader *L);
// gltf_flatten.c: the default scene (or every root node) into L->s.
bn_result gltf_flatten(loader *L, const int *parent);

// ---- accessors (gltf_accessor.c) -------------------------------------------------------------------------------

int gltf_component_size(int component);       // bytes; 0 for types glTF 2.0 does not allow
int gltf_type_components(gltf_type t);
const char *gltf_type_name(gltf_type t);
uint64_t gltf_element_size(gltf_type t, int component);   // with the column padding of small matrices
uint64_t gltf_element_extent(gltf_type t, int component); // bytes the last element occupies
uint64_t gltf_read_uint(const uint8_t *p, int component); // an unsigned byte, short or int
static inline bool valid_index(int i, int count) { return i >= 0 && i < count; }
static inline const uint8_t *view_data(const gltf_doc *d, int view)
{
    return d->buffers[d->views[view].buffer].data + d->views[view].offset;
}
// After gltf_check_document (every range read is then known to be inside its buffer): all elements of an
// accessor as doubles (n components each), and an index accessor as 32-bit values, sparse substitution included.
void gltf_read_accessor(const gltf_doc *d, const gltf_accessor *a, double *out);
void gltf_read_indices(const gltf_doc *d, const gltf_accessor *a, uint32_t *out);
