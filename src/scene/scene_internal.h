// Helpers shared by the glTF loader (gltf_load.c) and the scene builder (build.c); not part of the public API.
#pragma once
#include <stdint.h>

#include "scene/scene.h"

// Area-weighted vertex normals of the triangles idx[0 .. index_count) (global vertex indices, counter-clockwise
// front faces, all in [first_vertex, first_vertex + vertex_count)); the normal of vertex first_vertex + k is
// written to out[3k .. 3k+2]. Each triangle adds its unnormalised face normal (b - a) x (c - a), whose length is twice its area, to
// its three vertices; the sums are then normalised. Vertices that no triangle of non-zero area touches get
// +Y (0, 1, 0), so every normal written is unit. Sums are accumulated in double (24 bytes per vertex of
// scratch memory); returns false when that cannot be allocated (nothing written).
bool scene_normals_area_weighted(const float *positions, const uint32_t *idx, uint64_t index_count,
                                 uint32_t first_vertex, uint32_t vertex_count, float *out);

// Copies a C string into a fixed-size name field, truncating.
void scene_set_name(char *dst, size_t cap, const char *src);
