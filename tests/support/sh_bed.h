// Helpers shared by the SH tests (test_sh.c, test_sh_rotation.c): a deterministic splitmix64 stream, random
// directions, rotations and coefficients, 3x3 matrix products, and lat-long maps filled from a function of
// direction. Header-only: every function is static inline, so a test that does not use one does not warn.
#pragma once
#include <math.h>
#include <stdint.h>
#include <stdbool.h>

#include "check.h"
#include "image/envmap.h"
#include "sh/sh.h"

static uint64_t g_rng = 0x9e3779b97f4a7c15ull;
static inline double rnd(void) // splitmix64 -> [0, 1)
{
    uint64_t z = (g_rng += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (z >> 11) * (1.0 / 9007199254740992.0);
}
static inline void rnd_dir(double d[3])
{
    double z = 2 * rnd() - 1, p = 2 * M_PI * rnd(), r = sqrt(1 - z * z);
    d[0] = r * cos(p), d[1] = r * sin(p), d[2] = z;
}
static inline void rnd_rotation(double R[3][3]) // from a uniformly random unit quaternion (Shoemake)
{
    double u1 = rnd(), u2 = 2 * M_PI * rnd(), u3 = 2 * M_PI * rnd();
    double a = sqrt(1 - u1), b = sqrt(u1);
    double x = a * sin(u2), y = a * cos(u2), z = b * sin(u3), w = b * cos(u3);
    R[0][0] = 1 - 2 * (y * y + z * z), R[0][1] = 2 * (x * y - z * w), R[0][2] = 2 * (x * z + y * w);
    R[1][0] = 2 * (x * y + z * w), R[1][1] = 1 - 2 * (x * x + z * z), R[1][2] = 2 * (y * z - x * w);
    R[2][0] = 2 * (x * z - y * w), R[2][1] = 2 * (y * z + x * w), R[2][2] = 1 - 2 * (x * x + y * y);
}
static inline void mat_vec(const double R[3][3], const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++) out[i] = R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2];
}
static inline void mat_t_vec(const double R[3][3], const double v[3], double out[3]) // R^T v = R^-1 v
{
    for (int i = 0; i < 3; i++) out[i] = R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2];
}
static inline void mat_mul(const double A[3][3], const double B[3][3], double C[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}
static inline void rnd_coeffs(sh_coeffs *c, int order)
{
    sh_coeffs_zero(c, order);
    for (int k = 0; k < sh_count(order); k++)
        for (int ch = 0; ch < 3; ch++) c->c[k][ch] = 2 * rnd() - 1;
}
static inline double max_abs_diff(const sh_coeffs *a, const sh_coeffs *b)
{
    double m = 0;
    for (int k = 0; k < sh_count(a->order); k++)
        for (int ch = 0; ch < 3; ch++) m = fmax(m, fabs(a->c[k][ch] - b->c[k][ch]));
    return m;
}

// A lat-long image filled by f(dir) -> rgb at texel centres.
typedef void (*dir_fn)(const double d[3], void *user, double rgb[3]);
static inline image make_map(uint32_t w, uint32_t h, dir_fn f, void *user)
{
    image img;
    BN_CHECK(image_alloc(&img, w, h, "test map") == BN_OK);
    for (uint32_t j = 0; j < h; j++)
        for (uint32_t i = 0; i < w; i++) {
            double d[3], rgb[3];
            envmap_dir_d((i + 0.5) / w, (j + 0.5) / h, d);
            f(d, user, rgb);
            float *p = image_at(&img, i, j);
            p[0] = (float)rgb[0], p[1] = (float)rgb[1], p[2] = (float)rgb[2], p[3] = 1;
        }
    return img;
}
static inline void fn_sh(const double d[3], void *user, double rgb[3]) { sh_eval_sum_d(user, d, rgb); }
static inline void fn_const(const double d[3], void *user, double rgb[3])
{
    const double *v = user;
    rgb[0] = v[0], rgb[1] = v[1], rgb[2] = v[2];
}
// A small bright disk (cap of half-angle `radius` around `dir`) on a dim constant background: ringing case.
typedef struct disk {
    double dir[3], cos_radius, value[3], background;
} disk;
static inline void fn_disk(const double d[3], void *user, double rgb[3])
{
    const disk *k = user;
    bool in = d[0] * k->dir[0] + d[1] * k->dir[1] + d[2] * k->dir[2] >= k->cos_radius;
    for (int ch = 0; ch < 3; ch++) rgb[ch] = k->background + (in ? k->value[ch] : 0.0);
}
// A smooth but not band-limited sky-like function, for the float/double comparison.
static inline void fn_sky(const double d[3], void *user, double rgb[3])
{
    double up = d[1], sun = d[0] * 0.48 + d[1] * 0.6 + d[2] * -0.64;
    double s = exp(40.0 * (sun - 1.0));
    rgb[0] = 0.3 + 0.2 * up + 50.0 * s + 0.05 * sin(7 * d[0]);
    rgb[1] = 0.4 + 0.3 * up + 45.0 * s + 0.05 * cos(5 * d[2]);
    rgb[2] = 0.7 + 0.5 * up + 30.0 * s + (up < 0 ? -0.6 * up : 0.0);
}

// Quadrature error of texel-centre sampling with exact texel solid angles, for a band-limited integrand g (for
// the projection tests, the product of a basis function of band <= L-1 with a band-limited map). About the map's
// polar axis (+Y) the phi sum is exact for trigonometric degree < W, leaving 2pi gbar(theta), the phi average.
// Omega_j = (2pi/W) 2 sin(theta_j) sin(Delta/2), Delta = pi/H, so the rule is sinc(Delta/2) times the midpoint
// rule on h(theta) = 2pi gbar(theta) sin(theta); Euler-Maclaurin for the midpoint rule gives
//   M[h] = I + (Delta^2/24) (h'(0) - h'(pi)) + O(Delta^4) = I + (Delta^2/24) 2pi (g(N) + g(S)) + O(Delta^4),
//   Q = sinc(Delta/2) M[h] = I + (Delta^2/24) (2pi (g(N) + g(S)) - I) + O(Delta^4).
// For g = Y_a Y_b with bands <= l, |g| <= (2l+1)/(4pi) at any point (addition theorem) and |I| <= 1, so
//   |Q - I| <= (Delta^2/24) (2l + 2) = (Delta^2/24) 2L  (l = L-1).
// The tests allow 1.5x that (the O(Delta^4) term) plus 1e-6 for the float storage of the map.
static inline double centre_rule_tol(int order, uint32_t h)
{
    double d = M_PI / h;
    return 1.5 * d * d / 24.0 * (2.0 * (order - 1) + 2.0) + 1e-6;
}
