// Spherical Gaussians (sg.c; reached through basis.h as BASIS_SG): what tests and the study need beyond basis.h.
#pragma once
#include "basis/basis.h"

// The sharpness of K lobes: K ln 2 / 2 (sg.c).
double sg_sharpness(uint32_t k);
// The normal equations of the fit of a one-channel field: gram_q (K x K, the quadrature Gram matrix) and
// c (K: c_k = sum_t Omega_t f_t G_k(w_t)), so that tests can check the solve's residual.
void sg_normal_equations(const basis *b, const double *field, double *gram_q, double *c);
