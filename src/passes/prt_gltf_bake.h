// The glossy transport of the glTF BRDF (prt/prt_glossy_gltf.h) baked on the GPU (shaders/prt_bake_gltf.comp), with
// the CPU bake (prt_gltf_bake, double sums) as its twin: the same stratified directions and tables, the shader sums
// the local-frame products in float, the host scales, adds the base colour and rotates in double
// (prt_gltf_vertex_finish). The tables are built on the host (threads). The two agree to float rounding and rare
// grazing-ray visibility flips (tests/test_prt_gltf_gpu.c derives the tolerance), not bit for bit.
#pragma once
#include "passes/prt_bake.h"
#include "prt/prt_glossy_gltf.h"

// prt_gltf_bake's contract (the mesh is taken over by out), on ctx's device; out->device names it.
bn_result prt_gltf_gpu_bake(gpu_context *ctx, const scene *sc, prt_mesh *m, const prt_settings *s, uint32_t threads, prt_data *out);
// The bake on the path `want` resolves to (prt_bake_path_resolve: AUTO takes the CPU where the Vulkan device is the
// CPU, lavapipe, and the GPU elsewhere, as the SH bake does; docs/prt.md has both measured); one verbose line says
// which ran and why.
bn_result prt_gltf_bake_on(gpu_context *ctx, const scene *sc, prt_mesh *m, const prt_settings *s, prt_bake_path want, uint32_t threads,
                           prt_data *out);

// The bake's kernel (prt_bake_gltf.comp) set up to be timed on its own, for the benchmark's roofline
// (bench/roofline_glossy.c): the buffers, tables and pipeline prt_gltf_gpu_bake makes (the same functions) and a
// timer scope around one dispatch of vertices [0, count) (count <= 512, the bake's batch). Its sums are the float
// A_P, A_Q of each vertex (2 L^4 floats) before the host's finish; tests/test_prt_bake_kernel.c finishes them as the
// bake does and compares with prt_gltf_gpu_bake's matrices bit for bit.
#define PRT_GLTF_KERNEL_SCOPES(X) X(PRT_GLTF_KERNEL_DISPATCH, "prt_gltf.kernel")
#define X_ENUM(id, name) id,
enum { PRT_GLTF_KERNEL_SCOPES(X_ENUM) PRT_GLTF_KERNEL_SCOPE_COUNT };
#undef X_ENUM
typedef struct prt_gltf_kernel {
    struct prt_gltf_kernel_gpu *gpu;
    gpu_timer timer;                 // PRT_GLTF_KERNEL_SCOPES
    prt_bake_push push;
    uint32_t nk;                     // L^2
    uint32_t node_count, tri_count;  // of the BVH uploaded (rt_bvh_init's build of the mesh)
    uint32_t tables;                 // lobe tables built (roughness grid points the mesh's materials use)
} prt_gltf_kernel;
bn_result prt_gltf_kernel_create(gpu_context *ctx, const scene *sc, const prt_mesh *m, const prt_settings *s, uint32_t threads,
                                 prt_gltf_kernel *out);
void prt_gltf_kernel_record(gpu_context *ctx, VkCommandBuffer cmd, prt_gltf_kernel *k, uint32_t count);
bn_result prt_gltf_kernel_read(gpu_context *ctx, const prt_gltf_kernel *k, uint32_t count, float *sums);
void prt_gltf_kernel_destroy(gpu_context *ctx, prt_gltf_kernel *k);
