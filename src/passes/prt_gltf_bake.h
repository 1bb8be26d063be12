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
