// The PRT bake on the GPU (shaders/prt_bake.comp, prt_bake_glossy.comp; the estimators and passes are those of
// src/prt/prt.h, whose prt_cpu_bake_vertex is the shaders' C twin): a BVH over the bake mesh, then the direct pass
// and B gather passes (and the glossy matrices in the last pass), one workgroup per vertex. Vertices go in batches
// of one dispatch per submit, sized to about PRT_BAKE_TARGET_SUBMIT_S each, so no submit runs long and progress with
// an ETA is shown between them. Every buffer is checked against the device's limits and memory before anything is
// allocated; a bake that does not fit fails with one line saying what it needs. Results do not depend on the
// batching and are bit-identical run to run.
#pragma once
#include "gpu/gpu.h"
#include "prt/prt.h"

#define PRT_BAKE_TARGET_SUBMIT_S 0.25

// Which engine bakes: the compute shaders on the Vulkan device, or the threaded C twin on the host's cores
// (prt.h prt_cpu_bake_run). AUTO takes the CPU path where the Vulkan device is itself the CPU
// (VkPhysicalDeviceType CPU: lavapipe, SwiftShader), where the C traversal on the same cores is faster (docs/prt.md
// "CPU path"), and the GPU path elsewhere. The two agree to float rounding and rare grazing-ray visibility flips, not
// bit for bit (tests/test_prt_bake.c derives the tolerance); each is bit-identical run to run, and the CPU path for
// every thread count.
typedef enum prt_bake_path { PRT_BAKE_AUTO, PRT_BAKE_GPU, PRT_BAKE_CPU, PRT_BAKE_PATH_COUNT } prt_bake_path;
const char *prt_bake_path_name(prt_bake_path p); // "auto", "gpu", "cpu"
// The path a bake with `want` runs on ctx's device (never AUTO).
prt_bake_path prt_bake_path_resolve(const gpu_context *ctx, prt_bake_path want);

typedef struct prt_bake_desc {
    bool quiet;                  // no progress line
    prt_bake_path path;          // AUTO (0) by default
    uint32_t threads;            // CPU path: 0 = every online processor
    // Called (also when quiet) with the fraction of the bake's cost done, weighted by each pass's measured cost (a
    // pilot of each kind of pass first; docs/prt.md "ETA"), from the thread that called the bake: 0 when the progress
    // line starts (after the BVH and the pipelines, before the pilot), then after each batch, 1 after the last. May be NULL.
    void (*on_progress)(void *user, double fraction);
    void *progress_user;
    uint32_t batch_vertices;     // 0 = adaptive; otherwise every dispatch takes this many (tests: exercise splitting)
    uint32_t chunk_vertices;     // 0 = as many as one binding of maxStorageBufferRange holds; tests force small chunks
    // Shards (src/prt/prt_part.c, docs/scale.md): only vertices [range_first, range_end) are baked (both 0: all of
    // them); out->diffuse and out->glossy keep zeros elsewhere. Every vertex's direction and result depend only on its
    // index, so a range's values are bit-identical to the same vertices of a whole bake on the same device. A gather
    // pass needs the previous pass of every vertex, so a range of a transport with bounces runs one pass only:
    // single_pass with `pass` (0: the direct pass, b >= 1: gather b, glossy matrices in pass B) and, for b >= 1,
    // `previous`, the result of pass b - 1 for every vertex ([vertex][k][channel], channels 3).
    uint32_t range_first, range_end;
    bool single_pass;
    int pass;
    const float *previous;
} prt_bake_desc;

// The GPU bake's pilot model of a pass (docs/prt.md "ETA"): a submit costs fixed_s + n * vertex_s for n vertices.
// prt_bake_pilot_fit solves it from `blocks` timed submits of block_vertices each (blocks_s in all) and `singles`
// of one vertex (singles_s in all); prt_bake_pass_model_s is the time of a pass of `vertices` in the submits bake_pass
// makes (a first batch of 64, then batches of about PRT_BAKE_TARGET_SUBMIT_S, at most max_batch, within 8 slices).
// The progress fraction weighs the passes by it: each submit's fixed cost (the validation layer, ASan, the fence wait)
// is paid once per 16-64 vertices in the pilot and once per hundreds or thousands in the passes.
void prt_bake_pilot_fit(double blocks_s, uint32_t blocks, uint32_t block_vertices, double singles_s, uint32_t singles, double *fixed_s,
                        double *vertex_s);
double prt_bake_pass_model_s(double fixed_s, double vertex_s, uint32_t vertices, uint64_t max_batch);

typedef struct prt_bake_stats {
    double total_s;              // everything: mesh, BVH, uploads, passes, readback
    double mesh_s, bvh_s;        // subdivision (prt_bake_scene), BVH build
    double pipelines_s;          // pipeline creation (compilation on lavapipe)
    double passes_s;             // the submits of all passes (wall)
    uint64_t rays;               // rays traced
    uint32_t passes, dispatches;
    uint64_t device_bytes;       // device memory of the bake (0 on the CPU path)
    prt_bake_path path;          // the path that ran (GPU or CPU)
    uint32_t threads;            // CPU path: the threads it used
    uint64_t bvh_bytes;          // the BVH of the bake mesh in host memory (rt_bvh_stats.total_bytes)
} prt_bake_stats;

// Bakes the transport of out->mesh (built and derived) with settings s into out (allocated here): out->settings,
// channels, diffuse, glossy, bake_s, device (PRT_CPU_DEVICE on the CPU path), on the path desc->path resolves to;
// one verbose line says which path ran. stats may be NULL. ctx may be NULL when desc->path is PRT_BAKE_CPU (the
// CPU path opens nothing on the device: `bounce bake --bake-on cpu` then opens no Vulkan device at all).
bn_result prt_bake_mesh(gpu_context *ctx, const prt_settings *s, const prt_bake_desc *desc, prt_data *out, prt_bake_stats *stats);
// The same on the GPU path whatever desc->path says.
bn_result prt_gpu_bake(gpu_context *ctx, const prt_settings *s, const prt_bake_desc *desc, prt_data *out, prt_bake_stats *stats);
// The whole job: the bake mesh of the scene (subdivided per s), then prt_bake_mesh; out->scene_hash set.
bn_result prt_bake_scene(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_bake_desc *desc, prt_data *out,
                         prt_bake_stats *stats);
// Device memory a bake needs (an upper bound before the BVH exists), for messages and the benchmark.
uint64_t prt_bake_device_bytes(uint32_t vertex_count, uint32_t index_count, const prt_settings *s);

// Where render and view get their transport: the cache at `path` (NULL = prt_cache_default_path) when it matches the
// scene and settings (a file the user named needs to match only the scene, the transport kind, the order, and the
// bounces when match_bounces: prt_cache_read_any; out->settings are then the file's), else a new bake, with one line saying why (missing, stale, corrupt). The new bake is stored
// in the default location (replacing a stale or corrupt file there: the cache folder is bounce's own), or at an
// explicit path only when nothing is there yet; an explicit file that is stale or corrupt is left untouched (a warning
// says so: `bounce bake --force` replaces it). *baked (may be NULL) tells which happened.
typedef struct prt_cache_use {
    const char *path;
    bool rebake;       // bake even when the cache matches
    bool quiet;        // no progress line
    bool match_bounces; // a named file must also have s->bounces
    prt_bake_path path_kind; // a bake's path (AUTO by default) and CPU threads (0 = all)
    uint32_t threads;
} prt_cache_use;
bn_result prt_load_or_bake(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_cache_use *u, prt_data *out, bool *baked);
// The SH recurrence constants (sh_table) as the bake and render shaders read them: float[PRT_SH_TABLE_FLOATS] at
// shared.h's PRT_SH_A, PRT_SH_B and PRT_SH_NMM offsets.
void prt_sh_table_floats(float *table);
