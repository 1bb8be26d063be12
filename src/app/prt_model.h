// What render --method prt and bake share to choose a PRT model (docs/model-selection.md): the bake's noise from its
// partner bake (prt/prt_noise.h) and the rays per vertex a target needs.
#pragma once
#include "passes/prt_bake.h"
#include "prt/prt_select.h"

// The noise estimate D of the bake d: its partner (d's settings, prt_noise_partner_seed, prt_noise_partner_rays: a
// quarter of d's rays from 256 up, so a different cache entry from any equal-rays partner of before) from the cache folder, else
// baked and stored there (u: how a bake runs; its path is ignored: the partner always lives in the cache folder).
// *noise is allocated (caller frees).
bn_result prt_model_noise(gpu_context *ctx, const scene *sc, const prt_data *d, const prt_cache_use *u, float **noise);
// The first rung of the ladder (prt_noise.h) for target E: a pilot bake at PRT_NOISE_LADDER_MIN rays (s otherwise,
// cached like any bake) and two partners, one at its rays (the noise e0 at the pilot, exact) and one at
// PRT_NOISE_FALL_RAYS (with e0, how fast the noise falls: prt_noise_fall), under the lighting `full` (all of
// s->order's coefficients: no lower order's lighting sees more of the noise); the smallest rung whose noise, as its
// quarter-rays partner will measure it, is predicted within PRT_NOISE_SHARE x E. A prediction, not a bound: the step
// (prt_noise_step) measures the rung baked. *met false: not even the top rung is predicted within it (the top rung
// is returned).
bn_result prt_model_rays(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_cache_use *u, const sh_coeffs *full,
                         double target, uint32_t *rays, double *e0, bool *met);

// The selection for the bake d (at the selector's order, PRT_MAX_ORDER) under `full` (the map's lighting at d's
// order, unwindowed, turned as shown: what the predictors compare with): its noise from the partner (prt_model_noise)
// and prt_select_model_noise at `target` (nonneg: the guard against ringing). One code path for render --method prt
// (every transport source: the cache, a glTF bake) and view's prt mode.
bn_result prt_model_select(gpu_context *ctx, const scene *sc, const prt_data *d, const prt_cache_use *u, const sh_coeffs *full,
                           double target, bool nonneg, prt_selection *sel);

// The selector's bake and model from the cache or baked. With choose_rays the ray ladder (prt/prt_noise.h): its first
// rung is the 64-ray pilot's prediction (prt_model_rays, with pilot: an explicit target) or s->rays (the default
// target: 1024, the default bake, no pilot); every rung baked is measured (its partner's noise) and selected, and
// prt_noise_step says whether it goes up a rung (s->rays is set to the rung kept). Then the bake s is in *d
// (prt_load_or_bake; caller frees) and its selection in *sel. *noise: the kept rung's measured noise under `full`
// (NaN without choose_rays); *rays_met false when more rays were wanted above the ladder's top (or, with pilot,
// the pilot found none within the share). render --method prt (SH, not glTF) and view's prt mode both call it.
typedef struct prt_model_want {
    double target;
    bool choose_rays; // no --rays: the ray ladder
    bool pilot;       // the ladder starts from the 64-ray pilot (an explicit target) rather than at s->rays
    bool nonneg;      // the guard against ringing (off when the user gave a window)
} prt_model_want;
bn_result prt_model_choose(gpu_context *ctx, const scene *sc, prt_settings *s, const prt_cache_use *u, const sh_coeffs *full,
                           const prt_model_want *w, prt_data *d, prt_selection *sel, double *noise, bool *rays_met);
