// The SH order for a target error (render --method prt --target-error; docs/model-selection.md "PRT: the SH order").
// Diffuse transports only. With T_v the transport of vertex v (its L^2 coefficients, 1 or 3 channels), a_v its
// albedo and L the lighting (world frame) at the bake's order, the vertex radiance is R_v = a_v sum_k T_vk L_k. A
// renderer given the lighting U instead (truncated to order n, perhaps windowed) is off by a_v sum_k T_vk (L_k - U_k).
// Averaged over rotations of the lighting about the vertex (band l's coefficients rotate by an orthogonal
// (2l+1)-matrix, which Haar-averages E[x x^T] = |x|^2 / (2l+1) I, and different bands do not correlate), Parseval
// per band gives the expected square
//     E_v^2 = a_v^2 sum_l |T_v,l|^2 |L_l - U_l|^2 / (2l + 1)
// with |.|^2 the band's energy (sum over its 2l+1 coefficients). The predicted relative RMS error is
//     e_pred = sqrt(mean_{v,c} E_vc^2) / mean_{v,c} |R_vc|
// over the bake vertices and R, G, B (vertices, not pixels: the mesh is the only geometry the bake knows). Not
// included here: the tail beyond the bake's order, the interpolation between vertices and the glossy term; the bake's
// Monte Carlo noise is prt_noise.h's, which prt_select_model_noise adds in quadrature.
#pragma once
#include "prt/prt.h"

// e_pred above for lighting `used` against `full` (full->order <= d's order, used->order <= full->order). NaN
// without vertices or when the radiance is 0. *exact (may be NULL) gets the same RMS of the actual in-band
// difference a_v sum_k T_vk (L_k - U_k) for this orientation (what the predictor averages).
double prt_truncation_error(const prt_data *d, const sh_coeffs *full, const sh_coeffs *used, double *exact);
// The lowest order n in 1 .. full->order - 1 whose truncation of `full` (no window) has e_pred <= target (*met true);
// else full->order (*met false: its own e_pred is 0 only because the tail beyond it is unknown; *predicted gets that
// of full->order - 1, a lower bound on the error of every lower order). *predicted: the chosen order's e_pred.
// Without light (the radiance is 0 everywhere) or vertices: order 1, *met false, *predicted NaN.
int prt_select_order(const prt_data *d, const sh_coeffs *full, double target, double *predicted, bool *met);

// The selector with its guard against ringing (render --method prt's default and --target-error without --window;
// docs/model-selection.md "The default model"). Ringing is negative rendered radiance: a truncated lighting that is
// negative in directions the vertices see. The guard looks at what the render would show, the vertex radiance
// R_v = a_v sum_k T_vk U_k (vertex and per-pixel shading interpolate it or its transport linearly, so no pixel is
// lower than the vertices around it): when some R_v < PRT_RING_FLOOR x mean |R|, the lighting gets the weakest
// Sloan window that makes the lighting itself non-negative (sh_window_auto, as --window auto). That suffices: with
// T_v(w) >= 0 (shadowed, unshadowed and interreflected transport integrate non-negative visibility, cosine and
// albedo), R_v = a_v int T_v(w) U(w) dw >= 0 wherever U >= 0. A lighting that is negative only where no vertex
// looks is left alone (a window there would only add error: the studio map at order 10, 2.5 % unwindowed, 24 %
// with the window). So for each order n = 1 .. full->order - 1 whose plain truncation is predicted to meet the
// target (a window only adds error: if the truncation misses, every windowed one does too) the guard runs, the
// prediction is redone for a windowed lighting, and the first order that still meets the target is chosen; with no
// such order, the bake's order, guarded the same way. nonneg false: no guard (window none).
// The floor: rounding leaves ~1e-7 of the mean below 0 on a lighting whose minimum is 0; the navy underside of
// prt-object at order 3 under the sky is -27 % of the mean.
#define PRT_RING_FLOOR (-1e-4)
// prt_select_model's margin: an order meets the target E when its prediction is at most E / PRT_SELECT_MARGIN. The
// rotation average is a model of one orientation, not a bound: test_prt_select measured the truncation part at
// 0.76-1.29 x the prediction under the low-frequency map, and the selector one order short at E = 5 % (order 2:
// predicted 0.042, measured 0.055). 1.3 covers the largest ratio measured; the prediction reported is unscaled.
#define PRT_SELECT_MARGIN 1.3
typedef struct prt_selection {
    int order;
    sh_window window;  // SH_WINDOW_NONE, or the Sloan window that makes the chosen lighting non-negative
    double predicted;  // e_pred of the chosen lighting (window included); NaN without light
    double minimum;    // the lowest vertex radiance of the chosen lighting over the mean |R| (window included)
    bool met;          // false: no order below full->order meets it (order = full->order, predicted = order - 1's)
    bool rings;        // the guard found no window within the target: the lighting chosen renders vertices negative
    double window_error; // the chosen window's own in-band error (e_pred of the windowed against the plain
                         // truncation at the chosen order; 0 without a window): with met false, a lower bound
    double truncation; // the truncation part of predicted (= predicted without noise)
    double noise, noise_sd; // the bake's predicted noise under the chosen lighting (prt_noise.h) and its sd; 0 without
} prt_selection;
void prt_select_model(const prt_data *d, const sh_coeffs *full, double target, bool nonneg, prt_selection *out);
// The same with the bake's noise (noise: prt_noise_delta of d, NULL = none): an order meets the target E when
// (PRT_SELECT_MARGIN e_trunc)^2 + e_noise^2 <= E^2, with e_noise that of its own lighting (a lower order's lighting
// sees less of the noise of the high coefficients); predicted = sqrt(e_trunc^2 + e_noise^2). The margin is on the
// truncation only: the noise's prediction is unbiased for its square (prt_noise.h).
void prt_select_model_noise(const prt_data *d, const float *noise, const sh_coeffs *full, double target, bool nonneg, prt_selection *out);
