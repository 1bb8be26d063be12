// The bake's Monte Carlo noise under a lighting, and the rays per vertex a target needs (issue 12; derivation and
// measurements: docs/model-selection.md "PRT: the bake's noise and the rays per vertex").
//
// A bake's transport T_v of vertex v is an estimate from S stratified rays (prt.h). Its noise is estimated from a
// second bake, the partner, with the same settings but another jitter seed (prt_noise_partner_seed): the two are
// independent draws of the same estimator, so with D_v = (T_v - T'_v) / sqrt(2) (per coefficient and channel) and
// x_v = a_v sum_k D_vk U_k the difference of the two vertex radiances under a lighting U, divided by sqrt(2),
//     E[x_v^2] = (Var R_v + Var R'_v) / 2 = Var R_v,        R_v = a_v sum_k T_vk U_k,
// exactly, for any lighting and any stratification (no model of how the variance falls with S is needed), and by
// linearity the lighting enters only at the end: D is stored once and serves every lighting, order and window.
// The predicted relative RMS noise over the bake vertices and R, G, B is
//     e_noise = sqrt(mean_{v,c} x_vc^2) / mean_{v,c} |R_vc|,
// with the same denominator as prt_select.h's truncation predictor (the lighting `full`), so the two add in
// quadrature: the noise has zero mean and does not correlate with the truncation, E|t + n|^2 = |t|^2 + |n|^2.
// Its own spread: mean x^2 is a mean over V independent vertices (the vertices' rays are hashed independently; the
// three channels of one vertex share its rays, so they are one unit), sd(mean x^2) = sd(q_v) / sqrt(V) / 3 with q_v
// the vertex's sum of its three squares, measured from the q_v themselves; sd(e) = e sd(mean x^2) / (2 mean x^2).
// The prediction is for the bake vertices. A vertex-shaded pixel interpolates three vertices' independent noise with
// barycentric weights w (E sum w^2 = 1/2 for a point uniform in the triangle), so the image's noise is lower, about
// e_noise / sqrt(2): the predictor is conservative there.
#pragma once
#include "prt/prt.h"

// The partner's seed: a golden-ratio word xored into the high half (user seeds are 32-bit, so no user seed is a
// partner's). The jitter hashes low ^ high (prt_direction), so the partner's hash input differs in about half of its
// bits (a single flipped bit would leave pcg3d's two rounds correlated jitters: an antithetic pair, whose difference
// over-states the noise).
#define PRT_NOISE_SEED_XOR (0x9E3779B9ull << 32)
static inline uint64_t prt_noise_partner_seed(uint64_t seed) { return seed ^ PRT_NOISE_SEED_XOR; }

// D = (a - b) / sqrt(2) in a's layout ([vertex][k][channel], a's order); b must be of the same mesh and channels with
// an order >= a's. *out is allocated (caller frees). BN_EINPUT (one line naming `what`) when they do not match.
bn_result prt_noise_delta(const prt_data *a, const prt_data *b, const char *what, float **out);
// e_noise above for the lighting `used` (order <= the bake's), relative to the mean |R| under `full`. NaN without
// vertices or light. *sd (may be NULL): its standard deviation from the spread of the squares.
double prt_noise_error(const prt_data *d, const float *delta, const sh_coeffs *full, const sh_coeffs *used, double *sd);

// The ray ladder of --target-error: 64, 128, ..., 4096 (powers of two). The noise of a stratified estimator falls
// at least as fast as 1/sqrt(S) (jittered stratification never has more variance than independent samples, and its
// advantage grows with S), so a noise e0 measured at S0 rays extrapolates to at most e0 sqrt(S0 / S) at S >= S0.
#define PRT_NOISE_LADDER_MIN 64u
#define PRT_NOISE_LADDER_MAX 4096u
// The noise's share of the target: e_noise <= E / 2 (a quarter of E^2) when the rays are chosen; the truncation gets
// what the measured noise leaves, (margin x e_trunc)^2 + e_noise^2 <= E^2 (prt_select.h).
#define PRT_NOISE_SHARE 0.5
// The smallest rung S >= S0 of the ladder with e0 sqrt(S0 / S) <= budget; the top rung when none (*met false).
uint32_t prt_noise_rays(double e0, uint32_t s0, double budget, bool *met);
