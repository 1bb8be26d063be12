// SH reference: basis (recurrence, closed forms, float), orthonormality, projection of lat-long maps and texel
// streams, irradiance, rotation, windows, global minimum, automatic window, ringing figures, reconstruction and
// the float 2-thread projection. Closed forms and exact quadratures are the references; tolerances are derived in
// the comments (and in docs/sh.md).
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "core/log.h"
#include "image/envmap.h"
#include "sh/sh.h"

// ---- helpers -------------------------------------------------------------------------------------------------
static uint64_t g_rng = 0x9e3779b97f4a7c15ull;
static double rnd(void) // splitmix64 -> [0, 1)
{
    uint64_t z = (g_rng += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (z >> 11) * (1.0 / 9007199254740992.0);
}
static void rnd_dir(double d[3])
{
    double z = 2 * rnd() - 1, p = 2 * M_PI * rnd(), r = sqrt(1 - z * z);
    d[0] = r * cos(p), d[1] = r * sin(p), d[2] = z;
}
static void rnd_rotation(double R[3][3]) // from a uniformly random unit quaternion (Shoemake)
{
    double u1 = rnd(), u2 = 2 * M_PI * rnd(), u3 = 2 * M_PI * rnd();
    double a = sqrt(1 - u1), b = sqrt(u1);
    double x = a * sin(u2), y = a * cos(u2), z = b * sin(u3), w = b * cos(u3);
    R[0][0] = 1 - 2 * (y * y + z * z), R[0][1] = 2 * (x * y - z * w), R[0][2] = 2 * (x * z + y * w);
    R[1][0] = 2 * (x * y + z * w), R[1][1] = 1 - 2 * (x * x + z * z), R[1][2] = 2 * (y * z - x * w);
    R[2][0] = 2 * (x * z - y * w), R[2][1] = 2 * (y * z + x * w), R[2][2] = 1 - 2 * (x * x + y * y);
}
static void mat_vec(const double R[3][3], const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++) out[i] = R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2];
}
static void mat_t_vec(const double R[3][3], const double v[3], double out[3]) // R^T v = R^-1 v
{
    for (int i = 0; i < 3; i++) out[i] = R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2];
}
static void mat_mul(const double A[3][3], const double B[3][3], double C[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}
static void rnd_coeffs(sh_coeffs *c, int order)
{
    sh_coeffs_zero(c, order);
    for (int k = 0; k < sh_count(order); k++)
        for (int ch = 0; ch < 3; ch++) c->c[k][ch] = 2 * rnd() - 1;
}
static double max_abs_diff(const sh_coeffs *a, const sh_coeffs *b)
{
    double m = 0;
    for (int k = 0; k < sh_count(a->order); k++)
        for (int ch = 0; ch < 3; ch++) m = fmax(m, fabs(a->c[k][ch] - b->c[k][ch]));
    return m;
}

// A lat-long image filled by f(dir) -> rgb at texel centres.
typedef void (*dir_fn)(const double d[3], void *user, double rgb[3]);
static image make_map(uint32_t w, uint32_t h, dir_fn f, void *user)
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
static void fn_sh(const double d[3], void *user, double rgb[3]) { sh_eval_sum_d(user, d, rgb); }
static void fn_const(const double d[3], void *user, double rgb[3])
{
    const double *v = user;
    rgb[0] = v[0], rgb[1] = v[1], rgb[2] = v[2];
}
// A small bright disk (cap of half-angle `radius` around `dir`) on a dim constant background: ringing case.
typedef struct disk {
    double dir[3], cos_radius, value[3], background;
} disk;
static void fn_disk(const double d[3], void *user, double rgb[3])
{
    const disk *k = user;
    bool in = d[0] * k->dir[0] + d[1] * k->dir[1] + d[2] * k->dir[2] >= k->cos_radius;
    for (int ch = 0; ch < 3; ch++) rgb[ch] = k->background + (in ? k->value[ch] : 0.0);
}
// A smooth but not band-limited sky-like function, for the float/double comparison.
static void fn_sky(const double d[3], void *user, double rgb[3])
{
    double up = d[1], sun = d[0] * 0.48 + d[1] * 0.6 + d[2] * -0.64;
    double s = exp(40.0 * (sun - 1.0));
    rgb[0] = 0.3 + 0.2 * up + 50.0 * s + 0.05 * sin(7 * d[0]);
    rgb[1] = 0.4 + 0.3 * up + 45.0 * s + 0.05 * cos(5 * d[2]);
    rgb[2] = 0.7 + 0.5 * up + 30.0 * s + (up < 0 ? -0.6 * up : 0.0);
}

// ---- basis ---------------------------------------------------------------------------------------------------
static void test_basis(void)
{
    const double k1 = sqrt(3.0 / (4.0 * M_PI));
    // Band-1 signs (Ramamoorthi-Hanrahan, no Condon-Shortley): Y_1,-1 = +k y, Y_1,0 = +k z, Y_1,1 = +k x.
    double y[SH_MAX_COEFFS];
    const double px[3] = {1, 0, 0}, py[3] = {0, 1, 0}, pz[3] = {0, 0, 1};
    sh_eval_d(2, px, y);
    CHECK_NEAR(y[sh_index(1, 1)], k1, 1e-15);
    CHECK_NEAR(y[sh_index(1, -1)], 0, 1e-15);
    sh_eval_d(2, py, y);
    CHECK_NEAR(y[sh_index(1, -1)], k1, 1e-15);
    sh_eval_d(2, pz, y);
    CHECK_NEAR(y[sh_index(1, 0)], k1, 1e-15);
    CHECK_NEAR(k1, 0.488603, 5e-7);
    CHECK_NEAR(y[0], 0.282095, 5e-7);
    // Y_2,1 at (x,z) = (1,1)/sqrt2 is +1.092548 / 2 (Google's would be negative).
    const double xz[3] = {M_SQRT1_2, 0, M_SQRT1_2};
    sh_eval_d(3, xz, y);
    CHECK_NEAR(y[sh_index(2, 1)], 0.5 * 0.5 * sqrt(15 / M_PI), 1e-15);
    CHECK(sh_legendre_d(1, 1, 0.0) == 1.0, "P_1^1(0) = +1 without the Condon-Shortley phase");

    // Recurrence against the textbook spherical-coordinate form (all l < 10) and the closed forms (l <= 4).
    double worst_slow = 0, worst_closed = 0, worst_f = 0;
    for (int t = 0; t < 500; t++) {
        double d[3], yc[25];
        rnd_dir(d);
        if (t == 0) d[0] = d[1] = 0, d[2] = 1; // the pole, where phi is undefined
        if (t == 1) d[0] = d[1] = 0, d[2] = -1;
        sh_eval_d(10, d, y);
        sh_eval_closed_d(5, d, yc);
        float df[3] = {(float)d[0], (float)d[1], (float)d[2]}, yf[SH_MAX_COEFFS];
        sh_eval_f(10, df, yf);
        double yd[SH_MAX_COEFFS], dd[3] = {df[0], df[1], df[2]};
        sh_eval_d(10, dd, yd); // the float's own (rounded) direction, so only the arithmetic differs
        for (int l = 0; l < 10; l++)
            for (int m = -l; m <= l; m++) {
                int k = sh_index(l, m);
                worst_slow = fmax(worst_slow, fabs(y[k] - sh_eval_slow_d(l, m, d)));
                if (l < 5) worst_closed = fmax(worst_closed, fabs(y[k] - yc[k]));
                worst_f = fmax(worst_f, fabs(yf[k] - yd[k]));
            }
    }
    printf("basis: |recurrence - slow| %.2e, |recurrence - closed| %.2e, |float - double| %.2e\n", worst_slow,
           worst_closed, worst_f);
    CHECK(worst_slow < 1e-12, "%.3g", worst_slow);
    CHECK(worst_closed < 1e-12, "%.3g", worst_closed);
    // float: |Y_lm| <= sqrt((2l+1)/4pi) = 1.23 at l = 9; about 2 l rounding steps of 6e-8 each
    CHECK(worst_f < 2e-6, "%.3g", worst_f);

    // Orthonormality on an exact product rule: the product of two order-10 functions has degree 18 in z (after the
    // phi integral kills |m| != |m'|), integrated exactly by 12 Gauss-Legendre nodes (degree 23) x 24 phi
    // (trigonometric degree < 24 >= 19).
    sh_quadrature q;
    BN_CHECK(sh_quadrature_create(12, 24, &q) == BN_OK);
    double wsum = 0;
    for (uint32_t i = 0; i < q.count; i++) wsum += q.weight_sr[i];
    CHECK_NEAR(wsum, 4 * M_PI, 1e-13);
    static double gram[SH_MAX_COEFFS][SH_MAX_COEFFS];
    memset(gram, 0, sizeof gram);
    for (uint32_t i = 0; i < q.count; i++) {
        sh_eval_d(10, q.dir[i], y);
        for (int a = 0; a < 100; a++)
            for (int b = 0; b < 100; b++) gram[a][b] += q.weight_sr[i] * y[a] * y[b];
    }
    double worst_ortho = 0;
    for (int a = 0; a < 100; a++)
        for (int b = 0; b < 100; b++) worst_ortho = fmax(worst_ortho, fabs(gram[a][b] - (a == b)));
    printf("orthonormality (100 x 100, exact quadrature): max |<Yi,Yj> - delta| = %.2e\n", worst_ortho);
    CHECK(worst_ortho < 1e-10, "%.3g", worst_ortho);
    sh_quadrature_destroy(&q);

    // Addition theorem: sum_m Y_lm(a) Y_lm(b) = (2l+1)/(4pi) P_l(a.b).
    double worst_add = 0;
    for (int t = 0; t < 200; t++) {
        double a[3], b[3], ya[SH_MAX_COEFFS], yb[SH_MAX_COEFFS];
        rnd_dir(a), rnd_dir(b);
        sh_eval_d(10, a, ya), sh_eval_d(10, b, yb);
        double ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for (int l = 0; l < 10; l++) {
            double s = 0;
            for (int m = -l; m <= l; m++) s += ya[sh_index(l, m)] * yb[sh_index(l, m)];
            worst_add = fmax(worst_add, fabs(s - (2 * l + 1) / (4 * M_PI) * sh_legendre_poly_d(l, ab)));
        }
    }
    CHECK(worst_add < 1e-12, "addition theorem %.3g", worst_add);
}

int main(void)
{
    test_basis();
    return check_report();
}
