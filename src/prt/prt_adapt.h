// Adaptive subdivision of the PRT bake mesh by transport variation (issue 12), the CPU side: a growing mesh, the
// split rule, conforming longest-edge bisection, the final renumbering, and the mesh-error predictor with the
// measurement it is tested against. No Vulkan: the bake loop that calls these is src/passes/prt_adapt_bake.h.
// docs/prt.md "Adaptive subdivision" has the rule, the derivations and the numbers.
//
// The loop: bake a coarse uniform mesh (edges of at most h0); every edge of length h whose end vertices' transport
// differs by d (prt_adapt_edge_difference) with d h / h0 > E, the budget, is marked; marks are closed (every triangle with a marked edge also marks its longest
// edge, repeated until nothing changes: Rivara's longest-edge bisection), the marked edges split at their midpoints
// and every triangle touching them replaced (prt_adapt_split); only the new vertices are baked; repeat until no edge
// is marked, PRT_ADAPT_MAX_LEVELS rounds, or the vertex budget. An edge is split by its vertex pair, so both
// triangles that share it split it at the same midpoint: the mesh stays conforming (no T-junctions) wherever the
// input is, as the uniform subdivision does.
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "prt/prt.h"

#define PRT_ADAPT_DEFAULT_ERROR 0.1f     // --subdiv-error default: relative transport difference across an edge
#define PRT_ADAPT_COARSE_FRACTION 8.0    // --max-edge auto with adaptive: the coarse mesh's edge, diagonal / 8
#define PRT_ADAPT_MAX_LEVELS 8           // refinement rounds: edges down to h0 / 16 where transport varies
#define PRT_ADAPT_RULE_ORDER 3           // the split rule compares the first min(L, 3)^2 coefficients (below)
// The 2D constant of the predictor (prt_adapt_predict): for a step of height D crossing a triangle along a line
// through a uniformly distributed point, in a uniformly random direction, the mean squared error of the linear
// interpolant over the triangle is KAPPA times the mean of the three edges' squared end differences (two edges
// see D, one 0). Measured by Monte Carlo over 3,000 random triangles x 600 points each: 0.214, with a spread of
// 0.10 per triangle (0.47 relative). The 1D analogue, a step at a uniform position along one edge, is 1/6 exactly
// (the squared error integrates to (x0^3 + (1 - x0)^3) / 3 for a step at x0, whose mean over x0 is 1/6).
#define PRT_ADAPT_KAPPA 0.214
#define PRT_ADAPT_KAPPA_REL_SD 0.47

// A bake mesh while it grows: new vertices are appended (not yet contiguous per surface), triangles are replaced by
// their children in place (so they stay in surface order). albedo_exponent of a new vertex is the mean of its
// edge's ends (only a gather pass reads it; the rounds bake the direct pass, prt_adapt_finish derives it properly).
typedef struct prt_adapt_mesh {
    uint32_t vertex_count, vertex_cap, tri_count;
    float *pos, *nrm, *uv, *col, *alb;  // 3, 3, 2, 4, 4 per vertex
    uint32_t *vsurf;                     // surface of each vertex
    uint32_t *indices;                   // 3 per triangle
    uint32_t *tsurf;                     // surface of each triangle
    uint32_t surface_count;
    scene_surface *surfaces;             // materials (ranges are recomputed by prt_adapt_finish)
    uint32_t levels;                     // refinement rounds made
} prt_adapt_mesh;

// Copies a (uniformly subdivided, derived) bake mesh.
bn_result prt_adapt_mesh_init(prt_adapt_mesh *a, const prt_mesh *m);
void prt_adapt_mesh_free(prt_adapt_mesh *a);
// A prt_mesh view of the growing mesh (no copies, no surfaces: for the bake and the BVH only; never freed).
void prt_adapt_mesh_view(const prt_adapt_mesh *a, prt_mesh *view);

// The split rule's difference of two vertices a, b: with T their transports ([k][channel], the first
// min(L, PRT_ADAPT_RULE_ORDER)^2 coefficients compared) and U(n) the unshadowed transport of their normals in closed
// form (prt_unshadowed_analytic), the occluded part O = U(n) - T, and
//     d = |O_a - O_b| / sqrt((|T_a|^2 + |T_b|^2) / 2)        (0 when both T are zero).
// The occluded part, not T itself: T changes with the normal on every curved surface, smoothly, and the renderer's
// interpolation of vertex values follows that change to second order, so splitting there buys little; what linear
// interpolation cannot follow is visibility changing between two vertices (a shadow boundary, a contact), and an
// open vertex has O = 0 up to the estimator's noise (about 1.5 L / S per coefficient, test_prt_bake.c), so open
// floors are never split. Low bands only: the bake's noise per coefficient is about the same in every band while
// the transport's energy falls with the band, and a natural map's shading comes mostly from the low bands.
// normals: 3 floats each.
double prt_adapt_edge_difference(const float *t_a, const float *t_b, const float *n_a, const float *n_b, int order, uint32_t channels);

// One round: marks the edges whose difference d (prt_adapt_edge_difference, with the mesh's normals) times their
// length over ref_edge_m (h0, the coarse mesh's edge) exceeds `budget`. Why d h / h0: linear interpolation across a
// step of relative height d leaves a squared error of KAPPA d^2 A on the triangles beside the edge, A ~ h^2, so an
// edge's share of the RMS error is proportional to d h; a relative d alone never falls at a hard shadow edge, whose
// end vertices differ by the whole step however short the edge, and would split it to the level cap. E = 0.1 takes
// a hard edge (d ~ 1) to h ~ h0 / 10 and leaves an open floor (d ~ 0) at h0. closes the marks (longest edge of each touched
// triangle), splits them. transport: [vertex][k][channel] of every current vertex. When the split would take the
// mesh past max_vertices, the edges with the largest differences are kept (halving their number until the closure
// fits). *split = new vertices (0: nothing to split or no room). BN_EFAIL when memory runs out.
bn_result prt_adapt_split(prt_adapt_mesh *a, const float *transport, int order, uint32_t channels, float budget, float ref_edge_m,
                          uint32_t max_vertices, uint32_t *split);

// The final mesh: vertices renumbered contiguous per surface (in surface order, a vertex's relative order kept),
// derived from the scene (albedo); the transport (`floats` per vertex) permuted alike into *transport_out (malloc).
bn_result prt_adapt_finish(const prt_adapt_mesh *a, const scene *sc, const float *transport, size_t floats, prt_mesh *out,
                           float **transport_out);

// ---- the mesh-error predictor and its measurement ---------------------------------------------------------------
// Per-vertex shading under a lighting: s_v = sum_k T_vk l_k (the channels' mean for coloured transport); l: L^2
// coefficients (of the luminance).
void prt_adapt_shade(const prt_data *d, const double *light, float *shade);
// Predicted relative RMS error of interpolating `shade` linearly across m's triangles, from how much neighbouring
// vertices differ: e^2 = KAPPA sum_t A_t (D_ab^2 + D_bc^2 + D_ca^2) / 3 / sum_t A_t, over the area-weighted mean
// |s|. A step (a shadow edge) gives exactly the KAPPA model; a linear variation has no interpolation error but
// D^2 > 0, so smooth gradients are over-predicted (by D^2 KAPPA, small where edges are short against the gradient);
// bake noise of variance sigma^2 adds 2 sigma^2 to every D^2.
double prt_adapt_predict(const prt_mesh *m, const float *shade);
// Measured relative RMS error of m's interpolated shading against a reference mesh's vertex shading (a much finer
// bake of the same scene): each reference vertex (weight: a third of its triangles' area) is located on m by a ray
// from 1e-4 x the scene's size above it along -normal (then the other way), m's shading interpolated with the hit's
// barycentrics; RMS of the differences over the weighted mean |reference|. *missed: reference vertices not located.
bn_result prt_adapt_measure(const prt_mesh *m, const float *shade, const prt_mesh *ref, const float *ref_shade, double *error,
                            uint32_t *missed);
