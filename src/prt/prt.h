// Precomputed radiance transfer, the CPU side (Sloan, Kautz & Snyder 2002, "Precomputed Radiance Transfer for
// Real-Time Rendering in Dynamic, Low-Frequency Lighting Environments", SIGGRAPH; GAMES202 lecture 7): the bake
// settings, the bake mesh (the scene's triangles, subdivided so that transport stored on vertices can resolve
// shadows), the stratified ray directions the GPU bake uses, the transport cache file, and CPU references of the
// transport. No Vulkan here; the GPU bake and the renderer are src/passes/prt_*.h. docs/prt.md has the formulas,
// the file format and the measured numbers.
//
// What a vertex stores. With l_k the SH coefficients of the environment's radiance (world frame, sh.h convention,
// k = l(l+1)+m) and a the albedo of the receiving point (applied at render time, so that textures can modulate it),
// the outgoing radiance of a diffuse vertex is
//     L_o = a * sum_k l_k T_k        (per channel; T_k has 1 channel, or 3 when interreflection coloured it)
//     T_k = (1/pi) int R_k(w) max(0, n.w) dw
// where R_k(w) is the radiance arriving from w when the environment is the basis function Y_k:
//     unshadowed      R_k = Y_k(w)                                  (T_k = A_l / pi Y_k(n), Ramamoorthi-Hanrahan)
//     shadowed        R_k = V(w) Y_k(w)                             (V = 1 when the ray from the vertex escapes)
//     interreflected  R_k = V Y_k + (1 - V) a_h sum_{b < B} T_k^(b)(h)  (h the first hit, a_h its albedo: Sloan 2002
//                     section 4, "interreflected transfer": bounce b gathers bounce b-1 from the hit points,
//                     interpolated with the hit's barycentrics; T = T^(0) + ... + T^(B))
// Glossy vertices add a view-dependent term (the lecture's "transport matrix"): with the shared BRDF of
// scene/brdf.h, f = rho_d/pi + rho_s lobe_e(r(w) . o),
//     L_o(o) = rho_d sum_k l_k T_k + rho_s sum_j (sum_i M_ji l_i) Y_j(o)
//     M_ji   = int R_i(w) max(0, n.w) phi_l(j) Y_j(r(w)) dw,   r(w) = 2 (n.w) n - w
// because the lobe's projection onto the outgoing basis is int lobe(r.o) Y_j(o) do = phi_l Y_j(r) (Funk-Hecke,
// brdf.h). R is that of the shadowed transport, or of the interreflected one with B bounces (the surfaces seen are
// treated as diffuse: glossy-to-glossy paths are left out).
//
// The estimators (the GPU bake, prt_cpu_bake_vertex): S directions per vertex, stratified on an sx x sy grid of the
// unit square (sx the largest divisor of S not above sqrt(S)), jittered by a hash of (seed, vertex, stratum), and
// mapped to the cosine-weighted hemisphere about the vertex normal by the concentric map (Shirley & Chiu 1997).
// The density is cos/pi, so every ray weighs the same:  T_k ~ (1/S) sum_s R_k(w_s),  M_ji ~ (pi/S) sum_s R_i phi Y_j.
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/log.h"
#include "core/vmath.h"
#include "rt/bvh.h"
#include "scene/scene.h"
#include "sh/sh.h"

#define PRT_MAX_ORDER SH_MAX_ORDER  // diffuse transports: orders 1 .. 10 (tests cover 1 .. 8)
#define PRT_MAX_GLOSSY_ORDER 5      // glossy: L_in = L_out = 1 .. 5 (625 matrix entries per channel at 5)
#define PRT_MAX_BOUNCES 8
// PRT_MAX_RAYS (S at most): shaders/shared.h
#define PRT_DEFAULT_ORDER 3
#define PRT_DEFAULT_RAYS 1024u
#define PRT_DEFAULT_BOUNCES 2       // interreflected
#define PRT_AUTO_EDGE_FRACTION 32.0 // --max-edge auto: the scene's bounding-box diagonal / 32
#define PRT_DEFAULT_MAX_VERTICES 0u   // none given: the subdivision uses PRT_DEFAULT_VERTEX_BUDGET

typedef enum prt_transport { PRT_UNSHADOWED, PRT_SHADOWED, PRT_INTERREFLECTED, PRT_GLOSSY, PRT_TRANSPORT_COUNT } prt_transport;
typedef enum prt_encoding { PRT_ENCODING_F32, PRT_ENCODING_F16, PRT_ENCODING_COUNT } prt_encoding;
// How the bake mesh is subdivided: uniformly to max_edge_m (the default), or adaptively by transport variation
// (prt_adapt.h: a coarse mesh refined where neighbouring vertices' transport differs by more than subdiv_error).
typedef enum prt_subdiv { PRT_SUBDIV_UNIFORM, PRT_SUBDIV_ADAPTIVE, PRT_SUBDIV_COUNT } prt_subdiv;
const char *prt_subdiv_name(prt_subdiv m);           // "uniform", "adaptive"
bool prt_subdiv_parse(const char *s, prt_subdiv *out);

const char *prt_transport_name(prt_transport t);     // "unshadowed", "shadowed", "interreflected", "glossy"
bool prt_transport_parse(const char *s, prt_transport *out);
const char *prt_encoding_name(prt_encoding e);       // "f32", "f16"

// Everything that affects a bake's result.
typedef struct prt_settings {
    int order;               // L: L^2 coefficients (glossy: L^2 x L^2 matrix entries)
    prt_transport transport;
    int bounces;             // interreflected: 1 .. PRT_MAX_BOUNCES; glossy: 0 (shadowed) .. PRT_MAX_BOUNCES; else 0
    uint32_t rays;           // S directions per vertex, 1 .. PRT_MAX_RAYS
    float max_edge_m;        // subdivide edges longer than this (metres); 0 = no target; < 0 = auto (diagonal / 32)
    uint32_t max_vertices;   // vertex budget of the subdivision (never removes vertices); 0 = the default one
    uint64_t seed;           // of the jitter
    prt_encoding encoding;   // how the cache stores the transport
    prt_subdiv subdiv;       // uniform (0, the default) or adaptive
    float subdiv_error;      // adaptive: split edges whose ends' relative transport difference exceeds this (> 0)
    uint64_t brdf_key;       // 0: the transport's own BRDF (Lambert, Phong); else the glTF BRDF's (prt_gltf_brdf_key: its
                             // tables, the order, the vertex materials), which the cache then records and matches
} prt_settings;

// order 3, 1024 rays, auto edge length, no vertex budget, seed 1, f32; 2 bounces for interreflected, else 0.
void prt_settings_default(prt_settings *s, prt_transport t);
// Ranges and combinations; one error line naming `what` (e.g. "bake") and BN_EINPUT when wrong.
bn_result prt_settings_check(const prt_settings *s, const char *what);
// "auto" (or NULL) -> -1, a length in metres >= 0 -> itself; false on anything else (no logging).
bool prt_parse_edge(const char *s, float *out);
// The edge length a setting means for a scene (auto resolved: diagonal / 32, or with adaptive subdivision the coarse
// mesh's diagonal / 8), 0 = none.
float prt_settings_edge_m(const prt_settings *s, const scene *sc);
// Hash of every setting except the order (the adaptive ones only when adaptive, so uniform keys stay as they were; a cache of a higher order serves every lower one: the first L^2
// coefficients of an order-L' bake are bit-identical to an order-L bake with the same settings).
uint64_t prt_settings_key(const prt_settings *s);
// Channels of the stored transport: 3 when interreflection colours it, else 1.
static inline uint32_t prt_channels(const prt_settings *s) { return s->bounces > 0 ? 3u : 1u; }

// The strata grid of S rays: sx * sy = S, sx the largest divisor of S with sx <= sqrt(S).
void prt_strata(uint32_t rays, uint32_t *sx, uint32_t *sy);

// ---- the bake mesh ------------------------------------------------------------------------------------------
// The scene's triangles (all surfaces, world space), subdivided: each pass splits every edge longer than the
// target (the longest ones first: a pass takes only edges longer than half the longest candidate, and when the
// budget would be exceeded, the longest ones that fit, never cutting a group of equal lengths), and replaces each
// triangle by 2, 3 or 4 according to how many of its edges were split (the 3-way case cuts the remaining quad
// along its shorter diagonal). Edges are split by vertex pairs, so the mesh stays conforming (no T-junctions)
// wherever the scene shares vertices; a new vertex interpolates position, texcoord and colour linearly and the
// normal by the normalised sum. Surfaces keep their triangles in order and their vertices contiguous.
typedef struct prt_mesh {
    uint32_t vertex_count, index_count, surface_count;
    float *positions;        // 3 per vertex
    float *normals;          // 3 per vertex, unit
    float *texcoords;        // 2 per vertex
    float *colors;           // 4 per vertex
    uint32_t *indices;
    scene_surface *surfaces; // first_index, index_count, first_vertex, vertex_count into this mesh; scene material
    // Derived from the scene (not stored in the cache): per vertex the albedo the bake gathers at hit points
    // (base colour factor * base colour texture at the vertex's texcoord * vertex colour, linear) and the Phong
    // exponent of its material (brdf.h).
    float *albedo_exponent;  // 4 per vertex
    // Derived, not stored in the cache: the scene's tangents (4 per vertex, scene.h's convention; midpoints of the
    // edge's ends, renormalised, where subdivided), NULL where the scene has none or the mesh came from a file. The
    // glTF glossy bake reads them for KHR_materials_anisotropy (prt_glossy_gltf.h).
    float *tangents;
    uint32_t passes;         // subdivision passes made
} prt_mesh;

// Every subdivision has a vertex budget: max_vertices, or without one (0) PRT_DEFAULT_VERTEX_BUDGET (or the scene's
// own count when larger). Edges are split longest first until they are at most max_edge_m or the budget is spent.
// Fails (one line, BN_EINPUT) when the budget is below the scene's vertex count, or when no budget was given and
// max_edge_m needs more vertices than the default one (prt_mesh_check_budget); BN_EFAIL when memory runs out.
#define PRT_DEFAULT_VERTEX_BUDGET (1u << 20)
bn_result prt_mesh_build(const scene *s, float max_edge_m, uint32_t max_vertices, prt_mesh *out);
// The up-front part of prt_mesh_build's checks (O(triangles), no allocation): a command calls it before long work.
// The vertices max_edge_m needs are bounded below by area: a triangle whose edges are all <= e has an area of at
// most sqrt(3)/4 e^2 (the equilateral one), so the mesh needs F >= A / (sqrt(3)/4 e^2) triangles, and a triangle
// mesh of F triangles has about F/2 vertices or more (Euler: V = F/2 + chi for a closed one, (F + B + 2)/2 for a
// disc with B boundary vertices).
bn_result prt_mesh_check_budget(const scene *s, float max_edge_m, uint32_t max_vertices);
// Recomputes albedo_exponent from the scene's materials and textures (after loading a cache).
bn_result prt_mesh_derive(const scene *s, prt_mesh *m);
// The material of bake-mesh surface i, or NULL (logged once) when its index is not the scene's.
const scene_material *prt_surface_material(const scene *s, const prt_mesh *m, uint32_t i);
// Bilinear (or nearest, as the texture says) lookup at glTF uv with the texture's wrap modes; sRGB-decoded when srgb.
void prt_texture_sample(const scene_texture *t, float u, float v, bool srgb, float rgb[3]);
void prt_mesh_free(prt_mesh *m);
// Bytes the bake mesh's arrays take in memory (positions, normals, texcoords, colours, albedo/exponent, indices,
// surfaces): the "mesh" of a bake's memory budget (docs/scale.md "Memory").
uint64_t prt_mesh_bytes(const prt_mesh *m);
double prt_mesh_max_edge(const prt_mesh *m); // longest edge (metres)

// ---- stratified directions (mirrored by shaders/prt_common.glsl) ------------------------------------------------
// pcg3d (Jarzynski & Olano 2020, "Hash Functions for GPU Rendering", JCGT 9(3)).
static inline void prt_pcg3d(uint32_t v[3])
{
    v[0] = v[0] * 1664525u + 1013904223u;
    v[1] = v[1] * 1664525u + 1013904223u;
    v[2] = v[2] * 1664525u + 1013904223u;
    v[0] += v[1] * v[2];
    v[1] += v[2] * v[0];
    v[2] += v[0] * v[1];
    v[0] ^= v[0] >> 16u;
    v[1] ^= v[1] >> 16u;
    v[2] ^= v[2] >> 16u;
    v[0] += v[1] * v[2];
    v[1] += v[2] * v[0];
    v[2] += v[0] * v[1];
}
// Direction s of vertex `vertex` about the unit normal n (world space), float, as the shader computes it.
vec3 prt_direction(uint64_t seed, uint32_t vertex, uint32_t s, uint32_t sx, uint32_t sy, vec3 n);

// ---- transport ----------------------------------------------------------------------------------------------
// A bake: the mesh it was made on and its transport.
typedef struct prt_data {
    prt_settings settings;   // as baked (order = the order stored)
    uint64_t scene_hash;
    prt_mesh mesh;
    uint32_t channels;       // 1 or 3
    float *diffuse;          // [vertex][k][channel], k < L^2
    float *glossy;           // glossy only: [vertex][j][i][channel], j (outgoing), i (incoming) < L^2
    double bake_s;           // wall time of the bake (informative)
    char device[128];        // what baked it (informative)
} prt_data;

static inline size_t prt_diffuse_floats(int order, uint32_t channels) { return (size_t)order * order * channels; }
static inline size_t prt_glossy_floats(int order, uint32_t channels) { return (size_t)order * order * order * order * channels; }
// Allocates diffuse (and glossy) for mesh->vertex_count vertices; zeroed.
bn_result prt_data_alloc(prt_data *d);
void prt_data_free(prt_data *d);
// Bytes of the transport arrays in memory (f32 diffuse and glossy; the cache may store f16).
uint64_t prt_data_transport_bytes(const prt_data *d);
// Bytes of transport per vertex as stored in the cache (the lecture's "big precomputation data").
size_t prt_data_bytes_per_vertex(const prt_settings *s);
// Truncates a bake of order L' >= order to `order` (in place).
void prt_data_truncate(prt_data *d, int order);

// ---- the cache file -----------------------------------------------------------------------------------------
// A versioned little-endian binary file (docs/prt.md "Cache format"): a 256-byte header (magic, format version,
// scene content hash, every setting, counts, section sizes, a CRC-32 of the header and one of the data), then the
// mesh (positions, normals, texcoords, colours, indices, surfaces) and the transport (f32 or f16). Written through a
// temporary file renamed into place.
#define PRT_CACHE_VERSION 1u
#define PRT_CACHE_HEADER_BYTES 256u
#define PRT_CACHE_OFFSET_VERSION 8u      // uint32 format version
#define PRT_CACHE_OFFSET_DATA_CRC 216u   // uint32 CRC-32 of the bytes after the header
#define PRT_CACHE_OFFSET_HEADER_CRC 220u // uint32 CRC-32 of the header with this field zero
typedef enum prt_cache_status {
    PRT_CACHE_OK,
    PRT_CACHE_MISSING,       // no such file
    PRT_CACHE_CORRUPT,       // not a cache, truncated, wrong version, checksum mismatch, inconsistent content
    PRT_CACHE_STALE,         // a good cache of another scene or other settings
} prt_cache_status;

bn_result prt_cache_write(const char *path, const prt_data *d, bool overwrite);
// Reads and checks a cache. Returns PRT_CACHE_OK and fills *out (caller frees) only when everything is
// consistent, the scene hash is s->content_hash, the settings equal `want` (any order >= want->order; the data is
// then truncated to want->order), and every surface's material exists in the scene; otherwise the status and a
// one-line reason in `why` (nothing is logged: callers say what they do about it). Never crashes on any input.
prt_cache_status prt_cache_read(const char *path, const scene *s, const prt_settings *want, prt_data *out, char *why,
                                size_t why_cap);
// The same for a file the user named: only the scene, the transport kind, the order (>= order) and, when bounces >= 0,
// the bounces must match; out->settings are then the file's.
prt_cache_status prt_cache_read_any(const char *path, const scene *s, prt_transport transport, int order, int bounces, prt_data *out,
                                    char *why, size_t why_cap);
// Just the file's own consistency (magic, version, sizes, checksums, mesh contents), on bytes in memory.
prt_cache_status prt_cache_validate(const uint8_t *bytes, size_t size, char *why, size_t why_cap);
// Default cache location: $BOUNCE_CACHE_DIR, else $XDG_CACHE_HOME/bounce, else ~/.cache/bounce; then
// prt/<scene hash>-<transport>-<settings key>.prt. Folders are created. False when no folder can be found.
bool prt_cache_default_path(const scene *s, const prt_settings *st, char *out, size_t cap);

// ---- CPU references -----------------------------------------------------------------------------------------
// Unshadowed diffuse transport in closed form: T_lm = A_l / pi * Y_lm(n) (the clamped cosine's zonal harmonics
// rotated to n, Ramamoorthi & Hanrahan 2001), double.
void prt_unshadowed_analytic(int order, const double n[3], double *t);

// The passes of a bake (the GPU's and the CPU twin's): the direct pass traces nothing (unshadowed) or any-hit rays
// (R = V Y); a gather pass traces closest-hit rays and forms R = V Y + (1 - V) front a_h prev(h) from the previous
// pass's transport `prev` at the hit (barycentric interpolation), so B gather passes after the direct one give
// T^(0) + ... + T^(B) (Sloan 2002's bounce series: summed, gather b adds exactly bounce b). A glossy pass also
// accumulates the matrix M from the same R.
typedef enum prt_trace { PRT_TRACE_NONE, PRT_TRACE_ANY, PRT_TRACE_GATHER } prt_trace;
// The CPU twin of the GPU bake for one vertex: the same directions, rays through the CPU BVH (rt/bvh.h, built over
// mesh with prim = triangle index), float like the shader. Writes L^2 * channels floats to out_diffuse and, when
// glossy, L^4 * channels to out_glossy. prev: [vertex][k][channel] (channels 3) for PRT_TRACE_GATHER.
void prt_cpu_bake_vertex(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, prt_trace trace, bool glossy,
                         uint32_t channels, const float *prev, uint32_t vertex, float *out_diffuse, float *out_glossy);
// The same for a group of at most PRT_CPU_GROUP vertices, direction-major (stratum s of every vertex of the group, then
// s + 1, in chunks of PRT_CPU_RAY_CHUNK strata): coherent rays, and the same result as prt_cpu_bake_vertex for each
// vertex, bit for bit. Writes vertex v's transport at out_diffuse + v * L^2 * channels (and out_glossy + v * L^4 *
// channels); scratch: prt_cpu_group_scratch_floats floats.
#define PRT_CPU_GROUP 8u
#define PRT_CPU_RAY_CHUNK 256u
size_t prt_cpu_group_scratch_floats(const prt_settings *s, uint32_t channels);
void prt_cpu_bake_group(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, prt_trace trace, bool glossy, uint32_t channels,
                        const float *prev, const uint32_t *vertices, uint32_t count, float *scratch, float *out_diffuse,
                        float *out_glossy);
// The whole bake on the CPU with the twin above (prt_cpu_bake_run on every core; builds its own BVH).
bn_result prt_cpu_bake(const prt_mesh *m, const prt_settings *s, prt_data *out);

// The threaded CPU bake (prt_bake_cpu.c): the passes of the GPU bake (the direct pass, then gathers b = 1 .. B, the
// glossy matrices in pass B) through prt_cpu_bake_vertex, blocks of vertices taken by `threads` threads from one
// counter. Each vertex is one call that depends only on its index, so the result is bit-identical for every thread
// count. Like prt_bake_desc's shards: only vertices [range_first, range_end) (both 0: all), and a range of a bake with
// bounces runs one pass (single_pass, `pass`; `previous` = pass - 1 of every vertex for pass >= 1). Writes the last
// pass's transport to diffuse ([vertex][k][channel], mesh->vertex_count vertices allocated) and, when it is pass B
// of a glossy bake, the matrices to glossy. progress (may be NULL) is called from the calling thread after each group
// with the fraction of the bake's cost done: each kind of pass is timed on a pilot of 1 % of the vertices first
// (prt_bake_cpu.c pilot), so the fraction weighs every pass by its measured cost.
typedef struct prt_cpu_run {
    uint32_t threads;            // 0 = every online processor (sysconf)
    uint32_t range_first, range_end;
    bool single_pass;
    int pass;
    const float *previous;
    void (*progress)(void *user, double fraction);
    void *user;
} prt_cpu_run;
bn_result prt_cpu_bake_run(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, const prt_cpu_run *run, float *diffuse,
                           float *glossy);
// What prt_data.device says of a CPU bake (the cache's device field: the same on every machine, so that a merge of
// shards baked on the CPU equals the one-machine bake byte for byte; the thread count is reported, not stored).
#define PRT_CPU_DEVICE "CPU: the C twin of the GPU bake"
// The threads a run with `want` (0 = all) uses: sysconf(_SC_NPROCESSORS_ONLN) for 0, at most 256.
uint32_t prt_cpu_threads(uint32_t want);

// An independent Monte Carlo estimate in double of the (continuous, not interpolated) diffuse transport at a point
// with normal n: `rays` uniformly random cosine-weighted directions per level from a splitmix64 stream; bounces
// recurse to the hit points (n_b rays at level b), the albedo at a hit interpolated from the mesh's vertices. Also
// the estimator's standard error per coefficient (from the sample variance of the top level). rgb when bounces > 0.
void prt_mc_reference(const prt_mesh *m, const rt_bvh *bvh, int order, bool shadowed, int bounces, const uint32_t *rays,
                      const double p[3], const double n[3], uint64_t seed, double *t, double *stderr_out);
