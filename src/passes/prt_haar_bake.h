// The Haar transport bake on the GPU (issue 10; prt_haar.h has the data): the bake mesh of the scene (prt_mesh_build,
// as the SH bake), a BVH over it, then per vertex one any-hit ray per cube texel direction w_t (shaders/
// prt_haar_bake.comp) giving the Omega-weighted transport V(w_t) max(0, n.w_t) Omega_t of all 6 R^2 texels. Vertices
// go in batches whose output stays within PRT_HAAR_BATCH_BYTES of device memory; each batch is Haar-transformed on the
// GPU (passes/prt_haar_transform.h: every vertex's six faces, the lighting's normalisation), read back, and every row
// is thresholded and quantized on the CPU in double (basis_row_sparsify, basis_row_quantize: prt_haar_rows_add_coeffs);
// desc->transform = PRT_BAKE_CPU reads the fields back instead and transforms them on the CPU in double (basis_project,
// the twin); AUTO, the default, does that on a CPU device (lavapipe), where it was measured 30x faster (docs/wavelets.md),
// and transforms on the GPU elsewhere. The C twin of the whole bake is prt_haar_cpu_bake (src/prt/prt_haar.c). Interreflected
// transport goes where desc->path says, as the SH bake (prt_bake_path_resolve: auto = the CPU on a CPU device, else
// the GPU): the GPU bounce pass (passes/prt_haar_bounce_gpu.h) or the C twin (prt_haar_bounce_bake, prt_haar.h).
#pragma once
#include "gpu/gpu.h"
#include "passes/prt_bake.h"
#include "prt/prt_haar.h"
#include "scene/scene.h"

#define PRT_HAAR_BATCH_BYTES (32ull << 20)

typedef struct prt_haar_bake_stats {
    double total_s;        // everything: mesh, BVH, uploads, rays, readback, rows
    double mesh_s, bvh_s;  // subdivision, BVH build
    double pipelines_s;    // pipeline creation
    double trace_s;        // the submits of the ray dispatches (wall); interreflected: the CPU rays and gather matrix
    double rows_s;         // the rows on the CPU: (CPU transform: the transform,) threshold, quantization; interreflected: also the bounces
    uint64_t rays;         // any-hit rays traced (shadowed: texels with n.w_t > 0)
    uint32_t dispatches, batch_vertices;
    uint64_t device_bytes;
    uint64_t gather_entries; // interreflected: entries of the gather matrix (prt_haar_bounce_bake)
    prt_bake_path path;      // interreflected: where it ran (PRT_BAKE_GPU or PRT_BAKE_CPU); else PRT_BAKE_GPU
    double gather_s;         // interreflected: the B bounces (part of rows_s)
    // Unshadowed and shadowed: the rows' Haar transform, on the GPU (the submits of its dispatches, wall; not in trace_s)
    // or, on the CPU transform or with dense_sink, on the CPU in double, 1 thread (basis_project; part of rows_s). Interreflected
    // on the GPU path: the transform hook's calls (uploads, submits, readbacks; part of rows_s); on the CPU path 0 (the
    // transform is inside rows_s).
    double transform_s;
    bool transform_on_gpu;
} prt_haar_bake_stats;

typedef struct prt_haar_bake_desc {
    bool quiet;               // no progress line
    uint32_t batch_vertices;  // 0: as many as PRT_HAAR_BATCH_BYTES allows; tests force small batches
    // Not NULL: each vertex's Omega-weighted dense transport (6 R^2 doubles, before the Haar transform) goes to this
    // sink instead of the Haar rows (the dense bases' post-process, prt/prt_dense.h; passes/prt_dense_bake.h).
    void (*dense_sink)(void *user, uint32_t vertex, const double *weighted);
    void *sink_user;
    prt_bake_path path;       // interreflected transport: AUTO (0) by default, GPU or CPU
    // Interreflected transport (prt_haar_bounce_report, prt/prt_haar.h): each step's name and fraction (also when
    // quiet), the lines' clock (NULL: time_now_s; tests), and on the GPU a forced texel chunk of the bounces (0: as
    // many as fit; tests; batch_vertices forces the rays' batch there).
    void (*on_progress)(void *user, const char *step, double fraction);
    void *progress_user;
    double (*clock)(void *user);
    void *clock_user;
    uint32_t chunk_texels;
    // Unshadowed and shadowed: where the rows' Haar transform runs. PRT_BAKE_CPU: in double from the read-back fields
    // (the C twin of the GPU transform; the bake before the GPU transform); PRT_BAKE_GPU: passes/prt_haar_transform.h;
    // AUTO (0): as prt_bake_path_resolve, the CPU on a CPU device, else the GPU. Rows equal to float rounding.
    prt_bake_path transform;
} prt_haar_bake_desc;

// out is overwritten (memset first; prt_haar_data_free it). stats and desc may be NULL.
bn_result prt_haar_bake_scene(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const prt_haar_bake_desc *desc,
                              prt_haar_data *out, prt_haar_bake_stats *stats);
// The bake of out->mesh (built) with settings s: out's rows (prt_haar_rows_*). Used by prt_haar_bake_scene.
bn_result prt_haar_gpu_bake(gpu_context *ctx, const prt_haar_settings *s, const prt_haar_bake_desc *desc, prt_haar_data *out,
                            prt_haar_bake_stats *stats);
