// The dense bases' transport on the GPU (prt/prt_dense.h): the Haar bake's rays (passes/prt_haar_bake.h) with its
// per-vertex Omega-weighted dense transport sent to the PC or SG row conversion (prt_dense_builder, CPU double)
// instead of the Haar transform. The bake itself is not cached; render_prt_dense_load_or_bake (app/render.h) stores its rows
// in the basis cache (prt/prt_basis_cache.h, docs/bases.md).
#pragma once
#include "gpu/gpu.h"
#include "prt/prt_dense.h"
#include "prt/prt_haar.h"
#include "scene/scene.h"

// out[0 .. count) are overwritten (prt_dense_data_free each), one per spec, all from the same rays: each vertex's
// dense transport goes to every spec's conversion. s: the Haar bake's settings (transport, R, subdivision; its
// threshold and bits are not used); specs: PC or SG and K. batch_vertices as prt_haar_bake_desc (0: automatic).
#define PRT_DENSE_BAKE_MAX_SPECS 16u
bn_result prt_dense_bake_scene(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const basis_approx_spec *specs,
                               uint32_t count, bool quiet, uint32_t batch_vertices, prt_dense_data *out);
