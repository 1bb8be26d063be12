// Tangent frames for normal maps and anisotropy: generated the MikkTSpace way when a file has no TANGENT.
//
// The algorithm follows the description in M. Mikkelsen, "Simulation of wrinkled surfaces revisited" (MSc thesis,
// Copenhagen 2008, ch. 4 and appendix; the basis glTF 2.0 prescribes), written here from that description:
//  1. per triangle, the UV-derivative tangent T = dP/du and bitangent B = dP/dv, from the edges e1, e2 and
//     their UV deltas (du1, dv1), (du2, dv2):  T = (e1 dv2 - e2 dv1) / D,  B = (e2 du1 - e1 du2) / D,
//     D = du1 dv2 - du2 dv1; the sign of D is the triangle's UV orientation (mirrored UVs have the other sign);
//  2. vertices shared by triangles of both orientations are split (scene_tangent_split), so that each vertex
//     has one handedness;
//  3. per vertex, the triangles' T projected onto the plane of the vertex normal (Gram-Schmidt), normalised,
//     and weighted by the triangle's angle at that corner, are summed; the sum is orthogonalised against the
//     normal again and normalised;
//  4. the handedness w = +-1 makes glTF's bitangent w * cross(N, T) point along -dP/dv (the corners' dP/dv,
//     projected and angle-weighted like T, summed): glTF UVs have v = 0 at the image's top while normal maps are
//     authored with green towards the image's top (+Y up).
// Where this departs from full MikkTSpace: corners are grouped by vertex index, as the file shares them (MikkTSpace
// first welds corners with equal position, normal and UV, so a mesh whose vertices are needlessly duplicated gets
// per-duplicate frames here); there is no splitting by angular threshold between face tangents (MikkTSpace's
// default threshold also merges all corners of a vertex with one orientation), no separate bitangent magnitudes
// (fMagS/fMagT, which glTF's vec4 TANGENT cannot carry anyway), and triangles whose UVs are degenerate
// (|D| tiny) contribute nothing; a vertex left without any contribution gets a tangent perpendicular to its
// normal (Frisvad/Duff orthonormal basis) and w = +1.
#pragma once
#include <stdbool.h>
#include <stdint.h>

// UV orientation of a triangle: +1, -1, or 0 for degenerate UVs (|D| <= 1e-12 x the UV edge lengths' product).
int scene_uv_orientation(const float uv0[2], const float uv1[2], const float uv2[2]);

// Step 2: `idx` (index_count global indices into vertices [base, base + n)) rewritten so that each vertex is
// used by triangles of one UV orientation only: at a vertex with both, the triangles of negative orientation are
// pointed at a new vertex base + n + k. Returns the number k of new vertices and *dup[k] = the vertex each
// copies (malloc'd, NULL when none; the caller appends the copies' attributes). Returns UINT32_MAX when out of
// memory.
uint32_t scene_tangent_split(const float *texcoords, uint32_t *idx, uint64_t index_count, uint32_t base, uint32_t n,
                             uint32_t **dup);

// Steps 1, 3, 4 over the triangles idx[0 .. index_count) whose vertices lie in [base, base + n): tangents
// (xyz, w) for those vertices into out[4 * (v - base)]. positions 3, normals 3 (unit), texcoords 2 floats per
// global vertex. Returns false when out of memory.
bool scene_tangents_generate(const float *positions, const float *normals, const float *texcoords, const uint32_t *idx,
                             uint64_t index_count, uint32_t base, uint32_t n, float *out);

// glTF's normal map (the CPU twin of shaders/gbuffer.frag's): the texel's rgb in [0, 1] -> (2 rgb - 1) scaled
// by (scale, scale, 1), in the frame T (tangent.xyz made orthogonal to n by Gram-Schmidt), B = w cross(N, T), N,
// normalised. n: the interpolated normal (any length > 0), t: the interpolated tangent with its w.
void scene_normal_map(const float n[3], const float t[4], const float rgb[3], float scale, float out[3]);

// A unit tangent perpendicular to unit normal n (Duff et al. 2017, "Building an orthonormal basis, revisited").
void scene_tangent_any(const float n[3], float t[3]);
