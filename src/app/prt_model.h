// What render --method prt and bake share to choose a PRT model (docs/model-selection.md): the bake's noise from its
// partner bake (prt/prt_noise.h) and the rays per vertex a target needs.
#pragma once
#include "passes/prt_bake.h"

// The noise estimate D of the bake d: its partner (d's settings, prt_noise_partner_seed) from the cache folder, else
// baked and stored there (u: how a bake runs; its path is ignored: the partner always lives in the cache folder).
// *noise is allocated (caller frees).
bn_result prt_model_noise(gpu_context *ctx, const scene *sc, const prt_data *d, const prt_cache_use *u, float **noise);
// The rays of the ladder (prt_noise.h) for target E: a pilot bake and its partner at PRT_NOISE_LADDER_MIN rays (s
// otherwise, cached like any bake), their noise e0 under the lighting `full` (all of s->order's coefficients: no
// lower order's lighting sees more of the noise), extrapolated to the smallest rung within PRT_NOISE_SHARE x E.
// *met false: not even the top rung is predicted within it (the top rung is returned).
bn_result prt_model_rays(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_cache_use *u, const sh_coeffs *full,
                         double target, uint32_t *rays, double *e0, bool *met);
