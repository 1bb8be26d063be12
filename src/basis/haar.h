// Haar wavelets on the cube: the 2D non-standard decomposition of each face, orthonormal, double precision (the
// C twin of the GPU transform). Reached by PRT through basis.h (BASIS_HAAR); named here for tests and the twin.
//
// Layout. The coefficients of face f sit where its texels were, R x R row-major at f R^2 (the "Mallat" layout of
// the non-standard decomposition): with s = 2^j,
//   (0, 0)                         the face's scaling coefficient: R x (the face's mean texel value)
//   (x, y), s <= max(x, y) < 2s    a wavelet of level j (j = 0 coarsest .. log2 R - 1 finest): x >= s differences
//                                  along x, y >= s along y, both: the diagonal one; its support is the square of
//                                  R/s x R/s texels at ((x mod s) R/s, (y mod s) R/s)
// so every basis function has a square support, and the support is texel (x mod s, y mod s) of a cube of size s.
//
// Transform (Stollnitz, DeRose & Salesin 1995, "Wavelets for computer graphics: a primer", part 1, the
// non-standard decomposition): for n = R, R/2, .., 2, on the top-left n x n block: every row, then every column,
// one step  (a, b) -> ((a + b)/sqrt2 | (a - b)/sqrt2), averages to the first half, differences to the second.
// Each step is an orthogonal 2x2 rotation-reflection applied to disjoint pairs, so the whole transform H is
// orthogonal: H^T H = I, sum_t f_t^2 = sum_i (H f)_i^2 and sum_t f_t g_t = sum_i (H f)_i (H g)_i (Parseval).
#pragma once
#include <stdbool.h>
#include <stdint.h>

#define HAAR_MIN_SIZE 8u
#define HAAR_MAX_SIZE 128u

// True when R is a power of two in [HAAR_MIN_SIZE, HAAR_MAX_SIZE].
bool haar_size_valid(uint32_t r);
// In place on one face of R x R values (R a power of two >= 1), value (x, y) at face[(y R + x) stride]
// (stride = the interleaved channel count; one channel per call). scratch: R doubles.
void haar_face_forward(double *face, uint32_t r, int stride, double *scratch);
void haar_face_inverse(double *face, uint32_t r, int stride, double *scratch);
// Level of the coefficient at (x, y) of a face: -1 for the scaling coefficient (0, 0), else j with
// 2^j <= max(x, y) < 2^(j+1).
int haar_level(uint32_t x, uint32_t y);
// Support of the coefficient at (x, y) of an R-face: origin (x0, y0) and side in texels.
void haar_support(uint32_t r, uint32_t x, uint32_t y, uint32_t *x0, uint32_t *y0, uint32_t *side);
