// Haar wavelets on the cube faces (haar.h) and their basis.h entry.
//
// Why the solid angle goes on the transport side only. With f_t the radiance at texel t and g_t = V(w_t)
// max(0, n.w_t) the transport integrand, the cube quadrature of the lit integral is
//     I = sum_t f_t g_t Omega_t = sum_t f_t (g_t Omega_t) = <f, h>,   h_t = g_t Omega_t,
// a plain dot product of two texel vectors. H (the per-face transform) is orthogonal, so <f, h> = <H f, H h>:
// the lighting's coefficients are H f (no weight: they reconstruct f exactly, and keeping the largest ones is
// the best K-term approximation of f in the texel L2 norm), the transport row is H (g Omega), and their dot
// product is I exactly (up to the rounding of the two transforms, about 1e-15 relative). Weighting both sides
// by sqrt(Omega) would also give I, but the lighting's coefficients would then no longer be those of the map.
#include <math.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/haar.h"

bool haar_size_valid(uint32_t r) { return r >= HAAR_MIN_SIZE && r <= HAAR_MAX_SIZE && (r & (r - 1)) == 0; }

// One step on n values v[0], v[step], ..: averages to the first n/2, differences to the second n/2.
static void step_forward(double *v, uint32_t n, int step, double *tmp)
{
    uint32_t h = n / 2;
    for (uint32_t i = 0; i < h; i++) {
        double a = v[(2 * i) * step], b = v[(2 * i + 1) * step];
        tmp[i] = (a + b) * M_SQRT1_2;
        tmp[h + i] = (a - b) * M_SQRT1_2;
    }
    for (uint32_t i = 0; i < n; i++) v[i * step] = tmp[i];
}

static void step_inverse(double *v, uint32_t n, int step, double *tmp)
{
    uint32_t h = n / 2;
    for (uint32_t i = 0; i < h; i++) {
        double s = v[i * step], d = v[(h + i) * step];
        tmp[2 * i] = (s + d) * M_SQRT1_2;
        tmp[2 * i + 1] = (s - d) * M_SQRT1_2;
    }
    for (uint32_t i = 0; i < n; i++) v[i * step] = tmp[i];
}

void haar_face_forward(double *face, uint32_t r, int stride, double *scratch)
{
    for (uint32_t n = r; n >= 2; n /= 2) {
        for (uint32_t y = 0; y < n; y++) step_forward(face + (size_t)y * r * stride, n, stride, scratch);
        for (uint32_t x = 0; x < n; x++) step_forward(face + (size_t)x * stride, n, (int)r * stride, scratch);
    }
}

void haar_face_inverse(double *face, uint32_t r, int stride, double *scratch)
{
    for (uint32_t n = 2; n <= r; n *= 2) {
        for (uint32_t x = 0; x < n; x++) step_inverse(face + (size_t)x * stride, n, (int)r * stride, scratch);
        for (uint32_t y = 0; y < n; y++) step_inverse(face + (size_t)y * r * stride, n, stride, scratch);
    }
}

int haar_level(uint32_t x, uint32_t y)
{
    uint32_t m = x > y ? x : y;
    int j = -1;
    while (m) m >>= 1, j++;
    return j;
}

void haar_support(uint32_t r, uint32_t x, uint32_t y, uint32_t *x0, uint32_t *y0, uint32_t *side)
{
    int j = haar_level(x, y);
    uint32_t s = j < 0 ? 1 : 1u << j;
    *side = r / s;
    *x0 = (x % s) * *side;
    *y0 = (y % s) * *side;
}

// ---- basis entry ------------------------------------------------------------------------------------------------

static bn_result haar_init(basis *b)
{
    uint32_t r = b->cube_size;
    if (!haar_size_valid(r)) {
        log_error("%s: Haar cube size %u must be a power of two in %u..%u", b->desc.what, r, HAAR_MIN_SIZE,
                  HAAR_MAX_SIZE);
        return BN_EINPUT;
    }
    b->coeff_count = 6 * r * r;
    b->support_sr = bn_xcalloc(b->coeff_count, sizeof *b->support_sr);
    b->linear_order = bn_xcalloc(b->coeff_count, sizeof *b->linear_order);
    uint32_t n = 0, levels = 0;
    while ((1u << levels) < r) levels++;
    for (int j = -1; j < (int)levels; j++) {
        uint32_t s = j < 0 ? 1 : 1u << j, lo = j < 0 ? 0 : s, hi = j < 0 ? 1 : 2 * s;
        for (uint32_t f = 0; f < 6; f++) {
            for (uint32_t y = 0; y < hi; y++) {
                for (uint32_t x = 0; x < hi; x++) {
                    if (x < lo && y < lo) continue; // a coarser level's coefficient
                    uint32_t i = (f * r + y) * r + x;
                    b->linear_order[n++] = i;
                    // The support is texel (x mod s, y mod s) of a cube of size s: exact solid angle.
                    b->support_sr[i] = cubemap_texel_solid_angle_sr(s, x % s, y % s);
                }
            }
        }
    }
    BN_CHECK(n == b->coeff_count);
    b->always_kept = 6; // the face scaling coefficients, level -1
    return BN_OK;
}

static void haar_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    uint32_t r = b->cube_size, rr = r * r;
    for (uint32_t t = 0; t < b->texel_count; t++) {
        double w = role == BASIS_TRANSPORT ? b->texel_sr[t % rr] : 1.0;
        for (int ch = 0; ch < channels; ch++) coeffs[(size_t)t * channels + ch] = field[(size_t)t * channels + ch] * w;
    }
    double scratch[HAAR_MAX_SIZE];
    for (uint32_t f = 0; f < 6; f++)
        for (int ch = 0; ch < channels; ch++) haar_face_forward(coeffs + (size_t)f * rr * channels + ch, r, channels, scratch);
}

static void haar_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    uint32_t r = b->cube_size, rr = r * r;
    memcpy(field, coeffs, sizeof *field * b->texel_count * channels);
    double scratch[HAAR_MAX_SIZE];
    for (uint32_t f = 0; f < 6; f++)
        for (int ch = 0; ch < channels; ch++) haar_face_inverse(field + (size_t)f * rr * channels + ch, r, channels, scratch);
    if (role == BASIS_TRANSPORT)
        for (uint32_t t = 0; t < b->texel_count; t++)
            for (int ch = 0; ch < channels; ch++) field[(size_t)t * channels + ch] /= b->texel_sr[t % rr];
}

const basis_ops basis_haar_ops = {
    .name = "haar",
    .init = haar_init,
    .project = haar_project,
    .reconstruct = haar_reconstruct,
    .rotate = NULL, // a rotated Haar function is not a Haar function of the same cube
    .orthonormal = true,
    .selectable = true,
};
