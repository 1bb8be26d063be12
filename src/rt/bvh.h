// Ray casting against world-space triangles: a binned-SAH BVH built on the CPU, flattened into the layout of
// shaders/shared.h (rt_node, rt_tri) that shaders/rt_bvh.glsl traverses, and a C traversal that mirrors the GLSL.
// docs/rt.md describes the build, the layout, the intersection method and the measured numbers.
//
// Upload for the GPU: bvh.nodes (node_count * sizeof(rt_node) bytes) and bvh.tris (tri_count * sizeof(rt_tri))
// as two storage buffers; an empty scene still has one node and a one-element triangle array (all zeros), so no
// buffer is ever empty.
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/json.h"
#include "core/log.h"
#include "core/vmath.h"
#include "scene/scene.h"
// shaders/ is not on bn_rt's include path (src/CMakeLists.txt gives it only to bn_passes), hence the relative path.
#include "shared.h"

// What to build from and how. Zero means the default for every parameter.
typedef struct rt_bvh_desc {
    const char *name;          // names the geometry in messages ("Suzanne.gltf"); required
    const float *positions;    // 3 floats per vertex
    uint32_t vertex_count;
    const uint32_t *indices;   // 3 per triangle; NULL = vertices 3i, 3i+1, 3i+2 form triangle i
    uint32_t tri_count;
    uint32_t bins;             // SAH bins per axis, 4..64 (default 16)
    uint32_t max_leaf;         // most triangles per leaf, 1..RT_MAX_LEAF (default 4)
    float node_cost;           // SAH cost of visiting an inner node (two box tests), relative (default 1)
    float tri_cost;            // SAH cost of one triangle test (default 1)
    uint32_t threads;          // build threads (default 2; 1 = serial; the result is identical either way)
    uint32_t max_depth;        // deepest leaf allowed, 1..RT_STACK_SIZE (default RT_STACK_SIZE): a traversal
                               // needs one stack entry per level; nodes that would go deeper split at the median
} rt_bvh_desc;

typedef struct rt_bvh_stats {
    uint32_t prim_count;       // triangles in the input
    uint32_t tri_count;        // triangles in the BVH: the input less the two kinds below (never hit)
    uint32_t skipped_count;    // left out: a NaN or infinite coordinate
    uint32_t degenerate_count; // left out: zero area (cross(v1 - v0, v2 - v0) = 0)
    uint32_t node_count;       // inner nodes (= flattened rt_node entries)
    uint32_t leaf_count;       // non-empty leaves
    uint32_t max_depth;        // deepest leaf (root children are at depth 1); <= RT_STACK_SIZE
    uint32_t max_leaf_tris;
    double avg_leaf_tris;
    double sah_cost;           // (1/A(root)) * (sum inner A(n) node_cost + sum leaves A(l) n(l) tri_cost)
    double build_s;            // wall time of rt_bvh_init (build + flatten)
    size_t node_bytes, tri_bytes; // flattened sizes (what the GPU stores)
    size_t total_bytes;        // node_bytes + tri_bytes + the CPU-side prim -> tri map + wide_bytes
    uint32_t wide_nodes;       // nodes of the CPU's 4-wide copy (rt_node4, rt_any_hit)
    size_t wide_bytes;         // their size (CPU only, not uploaded)
    uint32_t threads;          // threads the build used
    uint32_t bins, max_leaf;
} rt_bvh_stats;

// A node of the CPU's 4-wide BVH (bvh_wide.c): the binary tree with inner levels skipped, so that one node holds
// up to four children (boxes as structure of arrays for a 4-lane slab test). child[i] is a wide node index or a
// binary leaf reference (RT_LEAF_BIT, triangles in bvh.tris); slots count..3 are unused. 128 bytes, 2 cache lines.
typedef struct rt_node4 {
    _Alignas(16) float lo[3][4]; // lo[axis][child]
    float hi[3][4];
    uint32_t child[4];
    uint32_t count;              // children 1..4 (0 only for the root of an empty BVH)
    uint32_t leaf_mask;          // bit i: child[i] is a leaf
    uint32_t block_first, block_count; // the triangles of the leaf children, in bvh.blocks
} rt_node4;

// The triangles of a wide node's leaf children as structure of arrays, four lanes per block (the node's leaves one
// after the other; unused lanes have lane_bit 0). 192 bytes, 3 cache lines.
typedef struct rt_tri4 {
    _Alignas(16) float v[3][3][4]; // v[vertex][axis][lane], the vertices as in bvh.tris
    uint32_t tri[4];             // leaf-order triangle (bvh.tris) of each lane
    uint32_t lane_bit[4];        // 1 << the child slot the lane's leaf has in its node, 0 = unused lane
    uint32_t bits;               // or of lane_bit: the slots with a triangle in this block
    uint32_t pad_[3];
} rt_tri4;

typedef struct rt_bvh {
    rt_node *nodes;            // node_count entries, node 0 = root (always inner)
    uint32_t node_count;
    rt_tri *tris;              // tri_count triangles in leaf order (at least one slot allocated)
    uint32_t tri_count;
    uint32_t *tri_of_prim;     // prim_count entries: leaf-order index of an input triangle, RT_NO_HIT if left out
    uint32_t prim_count;
    rt_node4 *wide;            // wide_count nodes, node 0 = root: the 4-wide copy rt_any_hit traverses
    uint32_t wide_count;
    rt_tri4 *blocks;           // block_count blocks of the wide nodes' leaf triangles
    uint32_t block_count;
    float bounds_min[3], bounds_max[3]; // of all triangles in the BVH (min > max when empty)
    rt_bvh_stats stats;
} rt_bvh;

// Builds the BVH. Fails with one logged line: BN_EINPUT for an index out of range, more than 2^27 triangles,
// settings out of range or a max_depth too small for the triangle count; BN_EFAIL when memory runs out. On
// failure *bvh is zeroed (rt_bvh_finish is safe either way).
bn_result rt_bvh_init(rt_bvh *bvh, const rt_bvh_desc *desc);
// All triangles of a scene; prim = global triangle index (scene.indices[3*prim ..]). desc may be NULL; its
// geometry fields are ignored, its name defaults to the scene's.
bn_result rt_bvh_init_scene(rt_bvh *bvh, const scene *s, const rt_bvh_desc *desc);
// Frees the CPU-only parts of a built BVH: the 4-wide copy (rt_any_hit's) and the prim -> tri map. For a user that
// only reads nodes and tris (the GPU upload); rt_any_hit and tri_of_prim must not be used afterwards, rt_bvh_finish
// still frees the rest. stats keep describing the whole build.
void rt_bvh_release_cpu_copies(rt_bvh *bvh);
void rt_bvh_finish(rt_bvh *bvh);

// Closest hit with tmin <= t < tmax (tmin >= 0, dir nonzero and not necessarily unit: t is in units of |dir|).
// Returns false and hit->prim = RT_NO_HIT on a miss.
bool rt_closest_hit(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax, rt_hit *hit);
// Any hit with tmin <= t < tmax (occlusion), through the 4-wide BVH: the same answer as the binary walk's
// (rt_trace_rays with RT_TRACE_ANY_HIT, the GPU's) for every ray, bit for bit (bvh_wide.c says why).
bool rt_any_hit(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax);
// The same through the binary walk of rt_trace_rays and the GPU (for tests and the benchmark).
bool rt_any_hit_binary(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax);
// Collapses bvh->nodes into bvh->wide (rt_bvh_init does this; BN_EFAIL when memory runs out).
bn_result rt_bvh_wide_build(rt_bvh *bvh);
// The same traversals for a batch, as shaders/rt_trace.comp does them (flags: RT_TRACE_ANY_HIT), on `threads`
// threads (0 = 2). Any-hit results follow rt_hit's comment in shared.h.
void rt_trace_rays(const rt_bvh *bvh, const rt_ray *rays, uint32_t count, rt_hit *hits, uint32_t flags, uint32_t threads);

// rt_any_hit for a batch (occluded[i] = 1 when ray i hits something in [tmin, tmax)), on `threads` threads (0 = 2).
void rt_any_hit_rays(const rt_bvh *bvh, const rt_ray *rays, uint32_t count, uint8_t *occluded, uint32_t threads);

// Geometry of a hit triangle, from the BVH's own copy of the vertices (hit->prim must be a hit).
vec3 rt_hit_point(const rt_bvh *bvh, const rt_hit *hit);       // (1-u-v) v0 + u v1 + v v2
vec3 rt_prim_normal(const rt_bvh *bvh, uint32_t prim);         // unit geometric normal, cross(v1-v0, v2-v0)

// Stats: one log_info line, or a JSON object (for the benchmark harness).
void rt_bvh_stats_log(const rt_bvh *bvh, const char *name);
void rt_bvh_stats_json(const rt_bvh *bvh, json_writer *j);

// CPU ray-casting throughput, for the benchmark harness. Coherent rays: a pinhole camera outside the bounds
// looking at their centre, one ray per pixel of a square image, traced in 8x8 tiles. Incoherent rays: from
// uniformly chosen triangles and barycentrics, offset with rt_offset_ray, in uniformly random directions of the
// hemisphere above the geometric normal (like ambient-occlusion or PRT visibility rays), tmax = +inf.
typedef struct rt_perf_desc {
    uint32_t ray_count;        // rays per kind (default 1 << 18)
    uint32_t threads;          // default 1
    uint32_t repeats;          // timed repetitions, the median is reported (default 5)
    uint64_t seed;             // default 1
} rt_perf_desc;
typedef struct rt_perf {
    double closest_coherent_rays_s, any_coherent_rays_s;     // median rays per second
    double closest_incoherent_rays_s, any_incoherent_rays_s;
    double coherent_hit_fraction, incoherent_hit_fraction;   // closest-hit rays that hit something
    uint32_t ray_count, threads, repeats;
} rt_perf;
// Fails (BN_EINPUT, logged) only for an empty BVH; BN_EFAIL when memory runs out.
bn_result rt_measure_throughput(const rt_bvh *bvh, const rt_perf_desc *desc, rt_perf *out);
// The rays rt_measure_throughput times (so other tracers, e.g. the GPU and Embree in bench/suite_rt.c, can be
// timed on the very same rays). The BVH must not be empty.
// RT_PERF_VERTEX: the PRT bake's kind of ray: from a triangle's corner (a mesh vertex), offset with rt_offset_ray
// along that triangle's geometric normal, uniform in its hemisphere, tmax = +inf (the bake offsets along the vertex
// normal instead, which the BVH does not know).
typedef enum rt_perf_ray_kind { RT_PERF_COHERENT, RT_PERF_INCOHERENT, RT_PERF_VERTEX } rt_perf_ray_kind;
void rt_perf_make_rays(const rt_bvh *bvh, rt_perf_ray_kind kind, uint32_t count, uint64_t seed, rt_ray *rays);
void rt_perf_json(const rt_perf *p, json_writer *j);
