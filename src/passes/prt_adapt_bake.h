// The adaptive bake (issue 12, prt/prt_adapt.h): a coarse uniform mesh baked on the path prt_bake_mesh picks, then
// rounds that split the edges whose ends' transport differs by more than s->subdiv_error and bake only the new
// vertices (a vertex range of prt_bake_mesh on the grown mesh: its directions depend only on its index, so the old
// vertices' values stay valid), to PRT_ADAPT_MAX_LEVELS rounds or the vertex budget. The rounds bake the direct
// pass (the shadowed transport, or the unshadowed one): a gather pass needs every vertex's previous pass on the
// final mesh, so a transport with bounces (interreflected, glossy) is decided on its shadowed part and then baked
// whole on the final mesh.
#pragma once
#include "passes/prt_bake.h"
#include "prt/prt_adapt.h"

// Bakes vertices [v0, v1) of the growing mesh `a` with the direct pass of s (s must have no bounces) into
// transport + v0 * L^2 (one channel), on desc's path (GPU or the C twin): the rounds' step, and what the test of
// GPU against CPU compares.
bn_result prt_adapt_bake_range(gpu_context *ctx, const prt_adapt_mesh *a, const prt_settings *s, const prt_bake_desc *desc, uint32_t v0,
                               uint32_t v1, float *transport, prt_bake_stats *stats);
// The whole job (the coarse mesh's edge: prt_settings_edge_m, auto = diagonal / PRT_ADAPT_COARSE_FRACTION), as prt_bake_scene for s->subdiv == PRT_SUBDIV_ADAPTIVE (which calls it): out->mesh, transport,
// scene_hash; out->mesh.passes = the refinement rounds made.
bn_result prt_adapt_bake_scene(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_bake_desc *desc, prt_data *out,
                               prt_bake_stats *stats);
