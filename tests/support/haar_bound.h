// The float rounding bound of a Haar face transform against its double twin (the C steps of basis/haar.c), for the
// GPU transforms' tests. Each level is two steps, each output of a step (a +- b) r computed in float from rounded
// inputs: the sum and the product each round once (relative u = 2^-24), and r = 1/sqrt2 is itself rounded to float
// (relative <= u); a coefficient of a cube of side R = 2^L goes through 2 L steps, so by Higham's gamma_k lemma
// (Accuracy and Stability of Numerical Algorithms, 2nd ed., section 3.1) its error is at most gamma_{6L} times the
// same transform with every term taken absolutely: |c_gpu - c| <= gamma_{6L} (|H| |f|), componentwise (the factor
// (1 + 2^-29) covers the double twin's own rounding, 2^-53 per operation). Header-only.
#pragma once
#include <math.h>
#include <stdint.h>

#include "basis/haar.h"

// gamma_{6L} for cube size R (R = 2^L).
static inline double haar_bound_gamma(uint32_t r)
{
    int levels = 0;
    while ((1u << levels) < r) levels++;
    const double u = 0x1p-24, k = 6.0 * levels;
    return k * u / (1 - k * u) * (1 + 0x1p-29);
}

// |H| |f| of one R x R face (f row-major, one channel): the C steps with both outputs (|a| + |b|) r.
static inline void haar_bound_abs_face(uint32_t r, const double *f, double *out)
{
    double tmp[HAAR_MAX_SIZE];
    for (uint32_t i = 0; i < r * r; i++) out[i] = fabs(f[i]);
    for (uint32_t n = r; n >= 2; n /= 2)
        for (int pass = 0; pass < 2; pass++) // rows, then columns
            for (uint32_t line = 0; line < n; line++) {
                const size_t base = pass == 0 ? (size_t)line * r : line, step = pass == 0 ? 1 : r;
                for (uint32_t i = 0; i < n / 2; i++)
                    tmp[i] = tmp[n / 2 + i] = (out[base + 2 * i * step] + out[base + (2 * i + 1) * step]) * M_SQRT1_2;
                for (uint32_t i = 0; i < n; i++) out[base + i * step] = tmp[i];
            }
}
