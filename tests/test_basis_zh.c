// Zonal harmonics basis (src/basis/zh.c, zh.h, docs/bases.md): an SH function of order L is reproduced by
// N = 2L - 1 lobes (in the span); the fit's residual never grows with N and reaches rounding at N = 2L - 1; the
// rotation of the axes equals the SH rotation of the expansion; the dot product equals the integral of the
// product (brute force over the cube); bad settings are refused.
// Tolerances. The per-band weights come from the normal equations of (2l+1) x N systems, whose error is about
// cond(A_l)^2 x 2^-53 relative; with the greedy axes cond(A_l) stays below ~1e3 (measured ~10..300), hence 1e-9
// relative on the coefficients (residual norm / ||f||). The brute-force integral is the cube-texel midpoint rule,
// whose error falls as h^2: |Q_R - I| ~ |Q_R/2 - Q_R| / 3, so |Q_128 - I| <= |Q_64 - Q_128| (3x margin).
#include <math.h>

#include "basis/basis.h"
#include "basis/zh.h"
#include "check.h"
#include "sh/sh.h"

#define TEST_RNG_SEED 0x13198a2e03707344ull
#include "test_rng.h"

static void random_sh(int order, int channels, double decay, double *f)
{
    for (int l = 0; l < order; l++)
        for (int m = 0; m < 2 * l + 1; m++)
            for (int ch = 0; ch < channels; ch++) f[(l * l + m) * channels + ch] = (2 * urand() - 1) * pow(decay, l);
}

static double norm(const double *v, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s);
}

static void test_span(void)
{
    for (int order = 1; order <= 5; order++) {
        uint32_t n = 2 * (uint32_t)order - 1;
        double f[SH_MAX_COEFFS * 3], back[SH_MAX_COEFFS * 3], *c = bn_xcalloc(n * (3 + order) * 3, sizeof *c);
        random_sh(order, 3, 1.0, f);
        double res = zh_fit_sh(order, n, f, 3, c);
        zh_to_sh(order, n, c, 3, back);
        double e = 0;
        for (int i = 0; i < order * order * 3; i++) e += (back[i] - f[i]) * (back[i] - f[i]);
        double fn = norm(f, order * order * 3);
        CHECK(sqrt(e) <= 1e-9 * fn, "order %d, %u lobes: |fit - f| = %.3g of %.3g", order, n, sqrt(e), fn);
        CHECK_NEAR(res, e, 1e-9 * fn * fn);
        free(c);
    }
}

static void test_error_falls(void)
{
    const int order = 6;
    double f[SH_MAX_COEFFS], prev = INFINITY, first = 0, *c = bn_xcalloc(11 * (3 + order), sizeof *c);
    random_sh(order, 1, 0.7, f);
    double fn2 = norm(f, order * order) * norm(f, order * order);
    for (uint32_t n = 1; n <= 11; n++) {
        double res = zh_fit_sh(order, n, f, 1, c);
        printf("  zh order %d, %2u lobes: relative L2 fit error %.3e\n", order, n, sqrt(res / fn2));
        CHECK(res <= prev + 1e-12 * fn2, "%u lobes: residual %.6g after %.6g", n, res, prev);
        if (n == 1) first = res;
        prev = res;
    }
    CHECK(prev <= 1e-18 * fn2, "11 lobes reproduce order 6: %.3g", prev / fn2);
    CHECK(first > 0.1 * fn2, "one lobe does not: %.3g", first / fn2);
    free(c);
}

static void test_rotation(void)
{
    const int order = 4;
    uint32_t n = 5;
    double f[SH_MAX_COEFFS * 3], *c = bn_xcalloc(n * (3 + order) * 3, sizeof *c), *rc = bn_xcalloc(n * (3 + order) * 3, sizeof *rc);
    random_sh(order, 3, 0.8, f);
    zh_fit_sh(order, n, f, 3, c);
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_ZH, .cube_size = 4, .sh_order = order, .terms = n, .what = "test"}) == BN_OK);
    double R[3][3];
    sh_rotation_matrix_euler_deg(30, -50, 70, R);
    CHECK(basis_rotate(&b, R, c, 3, rc, "test") == BN_OK);
    double a[SH_MAX_COEFFS * 3], e[SH_MAX_COEFFS * 3];
    zh_to_sh(order, n, c, 3, a);
    zh_to_sh(order, n, rc, 3, e);
    sh_coeffs s;
    sh_coeffs_zero(&s, order);
    for (int k = 0; k < order * order; k++)
        for (int ch = 0; ch < 3; ch++) s.c[k][ch] = a[k * 3 + ch];
    sh_rotation rot;
    sh_rotation_init(&rot, order, R);
    sh_rotation_apply(&rot, &s, &s);
    double d = 0;
    for (int k = 0; k < order * order; k++)
        for (int ch = 0; ch < 3; ch++) d = fmax(d, fabs(s.c[k][ch] - e[k * 3 + ch]));
    CHECK(d <= 1e-12 * norm(a, order * order * 3), "ZH rotation vs SH rotation: %.3g", d);
    basis_finish(&b);
    free(c), free(rc);
}

// Cube quadrature of L(w) T(w) with both given by SH coefficients.
static double quad(uint32_t r, int order, const double *l, const double *t)
{
    basis b;
    BN_CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_SH, .cube_size = r, .sh_order = order, .what = "quad"}) == BN_OK);
    double s = 0, d[3], y[SH_MAX_COEFFS];
    for (uint32_t i = 0; i < b.texel_count; i++) {
        basis_texel_dir(&b, i, d);
        sh_eval_d(order, d, y);
        double lv = 0, tv = 0;
        for (int k = 0; k < order * order; k++) lv += l[k] * y[k], tv += t[k] * y[k];
        s += basis_texel_sr(&b, i) * lv * tv;
    }
    basis_finish(&b);
    return s;
}

static void test_dot_identity(void)
{
    const int order = 3;
    uint32_t n = 5;
    double l[SH_MAX_COEFFS], t[SH_MAX_COEFFS], cl[5 * 6], ct[5 * 6], out;
    random_sh(order, 1, 1, l);
    random_sh(order, 1, 1, t);
    zh_fit_sh(order, n, l, 1, cl);
    zh_fit_sh(order, n, t, 1, ct);
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_ZH, .cube_size = 8, .sh_order = order, .terms = n, .what = "test"}) == BN_OK);
    basis_dot(&b, cl, 1, ct, 1, &out);
    double q64 = quad(64, order, l, t), q128 = quad(128, order, l, t), exact = 0;
    for (int k = 0; k < order * order; k++) exact += l[k] * t[k];
    CHECK_NEAR(out, exact, 1e-9 * norm(l, 9) * norm(t, 9));
    CHECK(fabs(out - q128) <= fabs(q64 - q128) + 1e-12, "dot %.12g, brute force %.12g (R 64: %.12g)", out, q128, q64);
    // Through the basis: a field, its ZH projection, evaluation matches the ZH expansion's SH evaluation.
    double *field = bn_xcalloc(b.texel_count, sizeof *field), *c = bn_xcalloc(b.coeff_count, sizeof *c), d[3], y[SH_MAX_COEFFS], v;
    for (uint32_t i = 0; i < b.texel_count; i++) {
        basis_texel_dir(&b, i, d);
        sh_eval_d(order, d, y);
        field[i] = 0;
        for (int k = 0; k < 9; k++) field[i] += l[k] * y[k];
    }
    basis_project(&b, BASIS_LIGHT, field, 1, c);
    double sh[SH_MAX_COEFFS];
    zh_to_sh(order, n, c, 1, sh);
    random_dir(d);
    basis_eval(&b, c, 1, d, &v);
    sh_eval_d(order, d, y);
    double ref = 0;
    for (int k = 0; k < 9; k++) ref += sh[k] * y[k];
    CHECK_NEAR(v, ref, 1e-12 * norm(sh, 9));
    CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, 2, NULL, c, 1, NULL, "test: expected error") == BN_EINPUT);
    free(field), free(c);
    basis_finish(&b);
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_ZH, .cube_size = 8, .sh_order = 0, .terms = 2, .what = "test: expected error"}) == BN_EINPUT);
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_ZH, .cube_size = 8, .sh_order = 3, .terms = 0, .what = "test: expected error"}) == BN_EINPUT);
}

// zh_sh_gradient against central differences on the sphere, (Y(p) - Y(m)) / 2 atan(h) with p, m = normalize(d +- h t)
// (at angle atan(h) either side of d on the great circle along t): the truncation error is atan(h)^2 / 6 times the
// third derivative along the circle, which grows as l^3 |Y| (l <= 9, |Y_lm| <= 1.7 at l = 9): 1e-8 x 729 x 1.7 / 6
// ~ 2e-6 at h = 1e-4; rounding adds 2^-53 / h ~ 1e-12. Bound 1e-5 absolute; the values are sh_eval_d's to the bit.
static void test_gradient(void)
{
    double worst = 0;
    int differ = 0;
    for (int t = 0; t < 50; t++) {
        double d[3], y[SH_MAX_COEFFS], gy[SH_MAX_COEFFS][3], u[3], tt[3], p[3], m[3], yp[SH_MAX_COEFFS], ym[SH_MAX_COEFFS];
        double y0[SH_MAX_COEFFS];
        const double h = 1e-4;
        random_dir(d);
        random_dir(u);
        double ud = u[0] * d[0] + u[1] * d[1] + u[2] * d[2], tn = 0;
        for (int c = 0; c < 3; c++) tt[c] = u[c] - ud * d[c], tn += tt[c] * tt[c];
        for (int c = 0; c < 3; c++) tt[c] /= sqrt(tn);
        for (int c = 0; c < 3; c++) p[c] = d[c] + h * tt[c], m[c] = d[c] - h * tt[c];
        double pn = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        for (int c = 0; c < 3; c++) p[c] /= pn, m[c] /= pn; // |d + h t| = |d - h t|
        zh_sh_gradient(SH_MAX_ORDER, d, y, gy);
        sh_eval_d(SH_MAX_ORDER, p, yp);
        sh_eval_d(SH_MAX_ORDER, m, ym);
        sh_eval_d(SH_MAX_ORDER, d, y0);
        for (int k = 0; k < SH_MAX_COEFFS; k++) {
            double fd = (yp[k] - ym[k]) / (2 * atan(h)), an = gy[k][0] * tt[0] + gy[k][1] * tt[1] + gy[k][2] * tt[2];
            worst = fmax(worst, fabs(fd - an));
            differ += y0[k] != y[k];
        }
    }
    printf("  zh_sh_gradient: worst |analytic - central difference| %.3g (order %d)\n", worst, SH_MAX_ORDER);
    CHECK(worst <= 1e-5, "gradient off by %.3g", worst);
    CHECK(differ == 0, "%d values differ from sh_eval_d's", differ);
}

// zh_fit_sh (screened candidates, Levenberg-Marquardt) against zh_fit_sh_dense (every candidate refitted,
// coordinate descent), the search it replaced, on random functions at orders 3..6 and N = 1 .. 2L - 2 (2L - 1
// reproduces both), one and three channels. Neither search is global, so neither wins every function. Bounds:
//   - per order, the sum of the relative L2 errors over N and the functions is no more than the dense search's
//     (up to 1e-9 of rounding): measured over 100 functions per order and N (docs/bases.md) the new mean is below
//     the dense one at every order and N for one channel (by up to 5x at order 4, 3 lobes) and for three but order
//     6 with 2 and 3 lobes (0.1 % above), so 6 functions can tip one N, not an order's sum;
//   - per function e_new <= ZH_WORST_RATIO e_dense + 1e-6 (1e-6: where both are at their stopping noise): the
//     worst single-function ratio in that measurement was 7.3 (order 4, 3 lobes, one channel; at most 2.8
//     elsewhere), the bound about doubles it.
#define ZH_WORST_RATIO 15.0
static void test_against_dense(void)
{
    for (int order = 3; order <= 6; order++) {
        double total_new = 0, total_dense = 0;
        for (uint32_t n = 1; n <= 2 * (uint32_t)order - 2; n++) {
            double sum_new = 0, sum_dense = 0, worst = 0;
            for (int t = 0; t < 6; t++) {
                int ch = t % 3 == 2 ? 3 : 1;
                double f[SH_MAX_COEFFS * 3], *c = bn_xcalloc(n * (3 + order) * 3, sizeof *c);
                random_sh(order, ch, 0.7, f);
                double fn2 = norm(f, order * order * ch) * norm(f, order * order * ch);
                double en = sqrt(zh_fit_sh(order, n, f, ch, c) / fn2), ed = sqrt(zh_fit_sh_dense(order, n, f, ch, c) / fn2);
                sum_new += en, sum_dense += ed, worst = fmax(worst, (en - 1e-6) / ed);
                CHECK(en <= ZH_WORST_RATIO * ed + 1e-6, "order %d, %u lobes, function %d: error %.4g, dense search %.4g", order, n, t, en, ed);
                free(c);
            }
            printf("  zh order %d, %2u lobes: mean relative error %.4f (dense search %.4f), worst ratio %.3f\n", order, n,
                   sum_new / 6, sum_dense / 6, worst);
            total_new += sum_new, total_dense += sum_dense;
        }
        CHECK(total_new <= total_dense + 1e-9, "order %d: summed error %.6g above the dense search's %.6g", order, total_new, total_dense);
    }
}

int main(void)
{
    test_span();
    test_error_falls();
    test_rotation();
    test_dot_identity();
    test_gradient();
    test_against_dense();
    return check_report();
}
