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
// included: the tail beyond the bake's order, the bake's Monte Carlo noise (no per-vertex variance is stored), the
// interpolation between vertices and the glossy term.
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
