// bounce bake without --order (and with --target-error): the model render --method prt would choose, so that a bake
// and the render that follows use one cache (docs/model-selection.md "The default model").
#pragma once
#include "passes/prt_bake.h"
#include "prt/prt_select.h"

typedef struct bake_model {
    double target;       // the target the choice was made for
    bool target_default; // RENDER_PRT_DEFAULT_TARGET (no --target-error)
    bool rays_chosen;    // the rays came from the ladder (--target-error, no --rays)
    bool sun;            // the selector takes the map's compact sources out (render's rule), the order for the remainder
    int sources;
    prt_selection sel;
} bake_model;

// Prints a finished (or up-to-date: st NULL) bake and, when m is not NULL, the model chosen.
typedef void (*bake_print_fn)(const scene *sc, const prt_settings *s, const prt_data *d, const prt_bake_stats *st, const char *path,
                              bool json, const bake_model *m);

// The bake at PRT_MAX_ORDER with its noise partner (prt/prt_noise.h), at the rays of the ladder when target_default
// is false and rays_given is false, then the selector at `target` under the scene's map (env_spec as render's --env;
// the whole map, or, by render's rule, the remainder after its compact sources). path: the file to write (an
// explicit --out: replaced only when force), own_folder: the cache folder (an up-to-date cache there is kept unless
// force). Returns the exit code.
int bake_model_main(const scene *sc, const image *env, prt_settings *s, const prt_bake_desc *how, const char *out, bool force,
                    bool json, double target, bool target_default, bool rays_given, bake_print_fn print);
