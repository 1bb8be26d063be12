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
//   - the axes are chosen greedily: for lobe k+1 every one of 256 Fibonacci-sphere candidates is scored by what a
//     lobe there removes from the residual of the k-lobe fit with the others held (a dot product per band against a
//     table of the candidates' SH values); the 8 best are refitted with all lobes and the least residual wins; then
//     all k+1 axes move together by Levenberg-Marquardt on the sphere (two tangent angles per axis; the
//     variable-projection residual with Kaufman's Jacobian from the analytic gradient of the SH recurrence), a step
//     kept only when the refitted residual falls;
//   - N lobes are fitted as the fit of N - 1 plus one, so the residual never grows with N.
// zh_fit_sh_dense is the search before 2026-12-25, kept as the reference the tests and the bench compare with:
// every candidate refitted with all lobes, then coordinate descent (moves of 0.2 .. 0.0125 rad, two rounds).
// The residual is the squared L2 error over the sphere of the fit against the order-L projection (SH orthonormal).
#pragma once
#include <stdint.h>

// Changes whenever zh_fit_sh's lobes change for the same input (the ZH cache's key holds it). 2: the screened
// search with Levenberg-Marquardt (2026-12-25); 1 was zh_fit_sh_dense's.
#define ZH_FIT_VERSION 2u

// coeffs: N (3 + L) x channels (layout above); sh: L^2 x channels. Returns the residual (summed over channels).
double zh_fit_sh(int order, uint32_t lobes, const double *sh, int channels, double *coeffs);
// The search before 2026-12-25 (above): the reference test_basis_zh compares zh_fit_sh with.
double zh_fit_sh_dense(int order, uint32_t lobes, const double *sh, int channels, double *coeffs);
// (1): the lobes' SH expansion, L^2 x channels.
void zh_to_sh(int order, uint32_t lobes, const double *coeffs, int channels, double *sh);
// Y_lm(dir) as sh_eval_d, and gy[k], the gradient of its polynomial extension in (x, y, z): along a tangent t of the
// sphere at dir the derivative of Y_lm is gy[k] . t (any extension's directional derivative along t is the surface
// one). The search's Jacobian; test_basis_zh checks it against central differences.
void zh_sh_gradient(int order, const double dir[3], double *y, double (*gy)[3]);
