// One basis at one term count applied to a lighting field: what `bounce project` and the bases study share.
//
// "Terms" K per basis (the value of --terms): SH K = L^2 coefficients (K a square, L <= SH_MAX_ORDER); Haar K
// coefficients kept of the 6 R^2 by the magnitude rule (basis_select); ZH K lobes at SH order `order`; SG K lobes;
// PC K = 6 n^2 texels (n divides R). Stored bytes for RGB follow basis_bytes, except Haar's K kept coefficients:
// K x (4 index + 4 x channels) bytes.
#pragma once
#include "basis/basis.h"

typedef struct basis_approx_spec {
    basis_kind kind;
    uint32_t terms;  // K
    int order;       // ZH: SH order L of the fit
    basis_fit fit;   // SG
} basis_approx_spec;

// The basis description for K terms on a cube of R (and for Haar the K to select). Bad K: one error line naming
// `what`, BN_EINPUT.
bn_result basis_approx_desc(const basis_approx_spec *s, uint32_t cube_size, const char *what, basis_desc *out,
                            uint32_t *select_k);
uint64_t basis_approx_bytes(const basis *b, uint32_t select_k, int channels);
// field (channels x 6R^2) -> coeffs (channels x coeff_count) -> recon (channels x 6R^2). select_k: Haar's K (0 =
// none). Returns the selection's result.
bn_result basis_approx_apply(const basis *b, uint32_t select_k, const double *field, int channels, double *coeffs,
                             double *recon);

// Reconstruction error over the sphere (texel quadrature): relative L2 sqrt(sum Omega |r - f|^2 / sum Omega |f|^2)
// over all channels; the smallest value; the solid-angle fraction of texels where some channel is negative.
typedef struct basis_field_error {
    double rel_l2, min_value, negative_fraction;
} basis_field_error;
void basis_field_error_of(const basis *b, const double *field, const double *recon, int channels, basis_field_error *out);
