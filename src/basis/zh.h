// Zonal harmonics as a basis (zh.c, reached through basis.h as BASIS_ZH). Sloan, Luna & Snyder 2005, "Local,
// deformable precomputed radiance transfer": a function of SH order L is approximated by N rotated zonal lobes,
//   f(w) ~ sum_i sum_l g_il sqrt((2l+1)/4pi) P_l(a_i . w),
// lobe i with unit axis a_i and one weight g_il per band l (per channel). Its SH coefficients are
//   f_lm = sum_i g_il sqrt(4pi/(2l+1)) Y_lm(a_i)                                                      (1)
// (the addition theorem), so the expansion is linear in the weights for fixed axes, and the dot product of two ZH
// vectors is the SH dot product of their expansions (1): the lobes' Gram matrix in closed form,
//   <lobe (i,l), lobe (j,l')> = delta_ll' P_l(a_i . a_j).
// Rotation g(w) = f(R^-1 w): a_i -> R a_i, weights unchanged (exact, the cheap ZH rotation).
//
// Coefficient layout (basis.h vectors, channels interleaved): lobe i takes 3 + L coefficients at i (3 + L): the
// axis (x, y, z; the same value in every channel, shared by them) then g_i0 .. g_i,L-1.
//
// The fit (zh_fit_sh), per band by least squares with axes shared by the bands and channels:
//   - for fixed axes, band l's weights solve the (2l+1) x N linear least-squares problem (1) per channel (minimum
//     norm when N > 2l + 1; band l is reproduced exactly once N >= 2l + 1 axes are in general position);
//   - the axes are chosen greedily: lobe k+1 takes the direction among 256 Fibonacci-sphere candidates that
//     leaves the least residual sum_l sum_m sum_ch (f_lm - fit)^2 after the refit of all lobes; then every lobe's
//     axis is refined by coordinate descent (moves of 0.2, 0.1, .. 0.0125 rad along two tangents, kept when the
//     refitted residual falls), two rounds;
//   - N lobes are fitted as the fit of N - 1 plus one, so the residual never grows with N.
// The residual is the squared L2 error over the sphere of the fit against the order-L projection (SH orthonormal).
#pragma once
#include <stdint.h>

// coeffs: N (3 + L) x channels (layout above); sh: L^2 x channels. Returns the residual (summed over channels).
double zh_fit_sh(int order, uint32_t lobes, const double *sh, int channels, double *coeffs);
// (1): the lobes' SH expansion, L^2 x channels.
void zh_to_sh(int order, uint32_t lobes, const double *coeffs, int channels, double *sh);
