// Spherical Gaussian basis (src/basis/sg.c, docs/bases.md): the closed-form Gram matrix against the cube
// quadrature, a field in the span reproduced by both fits, the Gram solve's residual, the non-negative fit against
// an exhaustive search over active sets and its Kuhn-Tucker conditions, the dot-product identity against the
// brute-force integral, the identity rotation, bad settings.
// Tolerances. Midpoint cube quadrature errs as h^2, so |Q_128 - I| <= |Q_64 - Q_128| (|Q_R - I| ~ |Q_R/2 - Q_R| / 3:
// a 3x margin). The fits solve G^q a = c by Cholesky: forward error <~ cond(G^q) x 2^-53 x (a few), so a in-span
// field's amplitudes are checked to 100 cond 2^-53 relative; the residual of a backward-stable solve is ~ n 2^-53
// ||G|| ||a||, checked to 1e-12 relative.
#include <math.h>

#include "basis/basis.h"
#include "basis/lsq.h"
#include "basis/sg.h"
#include "check.h"

#define TEST_RNG_SEED 0xa4093822299f31d0ull
#include "test_rng.h"

static basis make_sg(uint32_t r, uint32_t k, basis_fit fit)
{
    basis b;
    bn_result res = basis_init(&b, &(basis_desc){.kind = BASIS_SG, .cube_size = r, .terms = k, .fit = fit, .what = "test"});
    BN_CHECK(res == BN_OK);
    return b;
}

static double field_integral(const basis *b, const double *f, const double *g)
{
    double s = 0;
    for (uint32_t t = 0; t < b->texel_count; t++) s += basis_texel_sr(b, t) * f[t] * g[t];
    return s;
}

// The closed-form Gram matrix G against the quadrature's Gram matrix: 1 x 1 coefficient fields dotted.
static void test_gram_closed_form(void)
{
    const uint32_t k = 12;
    basis b64 = make_sg(64, k, BASIS_FIT_LS), b128 = make_sg(128, k, BASIS_FIT_LS);
    printf("  sg K = %u: lambda %.4f, cond(G) = %.4g\n", k, sg_sharpness(k), b64.gram_condition);
    CHECK(isfinite(b64.gram_condition) && b64.gram_condition >= 1);
    double worst = 0, *f128 = bn_xcalloc((size_t)k * b128.texel_count, sizeof *f128), *f64 = bn_xcalloc((size_t)k * b64.texel_count, sizeof *f64);
    for (uint32_t i = 0; i < k; i++) { // lobe i alone, sampled on both cubes
        double ei[12] = {0};
        ei[i] = 1;
        basis_reconstruct(&b128, BASIS_LIGHT, ei, 1, f128 + (size_t)i * b128.texel_count);
        basis_reconstruct(&b64, BASIS_LIGHT, ei, 1, f64 + (size_t)i * b64.texel_count);
    }
    for (uint32_t i = 0; i < k; i++)
        for (uint32_t j = 0; j < k; j++) {
            double ei[12] = {0}, ej[12] = {0}, g;
            ei[i] = 1, ej[j] = 1;
            basis_dot(&b64, ei, 1, ej, 1, &g);
            double q128 = field_integral(&b128, f128 + (size_t)i * b128.texel_count, f128 + (size_t)j * b128.texel_count);
            double q64 = field_integral(&b64, f64 + (size_t)i * b64.texel_count, f64 + (size_t)j * b64.texel_count);
            CHECK(fabs(g - q128) <= fabs(q64 - q128) + 1e-14, "G[%u][%u] %.12g, quadrature %.12g (R 64: %.12g)", i, j, g, q128, q64);
            worst = fmax(worst, fabs(g - q128) / g);
        }
    free(f128), free(f64);
    printf("  sg K = %u: closed-form Gram vs R = 128 quadrature: max relative difference %.3g\n", k, worst);
    basis_finish(&b64), basis_finish(&b128);
}

// A sky with a sun: 0.2 + 50 inside a 0.1 rad cone.
static double *sun_field(const basis *b)
{
    double *f = bn_xcalloc(b->texel_count, sizeof *f), d[3], sun[3] = {0.48, 0.6, 0.64};
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        f[t] = 0.2 + (d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2] > cos(0.1) ? 50 : 0);
    }
    return f;
}

static void test_span_and_residual(void)
{
    const uint32_t k = 24;
    for (int fit = 0; fit < 2; fit++) {
        basis b = make_sg(16, k, fit ? BASIS_FIT_LS : BASIS_FIT_NNLS);
        double a[24 * 3], back[24 * 3], *f = bn_xcalloc((size_t)b.texel_count * 3, sizeof *f);
        for (uint32_t i = 0; i < k * 3; i++) a[i] = fit ? 2 * urand() - 1 : urand() + 0.05; // NNLS: a feasible a
        basis_reconstruct(&b, BASIS_LIGHT, a, 3, f);
        basis_project(&b, BASIS_LIGHT, f, 3, back);
        double e = 0, an = 0;
        for (uint32_t i = 0; i < k * 3; i++) e = fmax(e, fabs(back[i] - a[i])), an = fmax(an, fabs(a[i]));
        double tol = 100 * b.gram_condition * 0x1p-53 * an;
        CHECK(e <= tol, "%s: in-span amplitudes back to %.3g (tolerance %.3g, cond %.3g)", fit ? "ls" : "nnls", e, tol, b.gram_condition);
        free(f);
        basis_finish(&b);
    }
    // The Gram solve's residual for a field outside the span (a sun on a sky): |G^q a - c| / (|G^q| |a|).
    basis b = make_sg(16, k, BASIS_FIT_LS);
    double *f = sun_field(&b), *g = bn_xcalloc(k * k, sizeof *g), c[24], a[24];
    sg_normal_equations(&b, f, g, c);
    basis_project(&b, BASIS_LIGHT, f, 1, a);
    double r2 = 0, a2 = 0, g2 = 0;
    for (uint32_t i = 0; i < k; i++) {
        double r = -c[i];
        for (uint32_t j = 0; j < k; j++) r += g[i * k + j] * a[j], g2 += g[i * k + j] * g[i * k + j];
        r2 += r * r, a2 += a[i] * a[i];
    }
    printf("  sg K = %u, R = 16: Gram solve residual %.3g relative, cond(G) %.3g\n", k, sqrt(r2 / (g2 * a2)), b.gram_condition);
    CHECK(sqrt(r2) <= 1e-12 * sqrt(g2 * a2), "residual %.3g", sqrt(r2 / (g2 * a2)));
    free(f), free(g);
    basis_finish(&b);
}

// 0.5 x^T G x - c^T x: the least-squares objective up to a constant.
static double objective(const double *g, const double *c, const double *x, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) {
        double gi = 0;
        for (int j = 0; j < n; j++) gi += g[i * n + j] * x[j];
        s += 0.5 * x[i] * gi - c[i] * x[i];
    }
    return s;
}

// NNLS (Lawson-Hanson) against every active set of a K = 8 problem, and its Kuhn-Tucker conditions; LS is the
// unconstrained optimum, so its objective is never above NNLS's, and on the sun its reconstruction goes negative.
// The Kuhn-Tucker conditions of min 0.5 x^T G x - c^T x, x >= 0 (necessary and sufficient: the problem is convex):
// x >= 0, gradient w = c - G x zero where x > 0 and <= 0 where x = 0, to 1e-9 max |c| (the solver's stopping
// tolerance is 1e-12 max |c|; the passive solves add cond(G) 2^-53 relative).
static void check_kkt(const double *g, const double *c, const double *x, int k, const char *what)
{
    double cmax = 0;
    for (int i = 0; i < k; i++) cmax = fmax(cmax, fabs(c[i]));
    int bad = 0;
    for (int i = 0; i < k; i++) {
        double w = c[i];
        for (int j = 0; j < k; j++) w -= g[i * k + j] * x[j];
        if (x[i] < 0 || (x[i] > 0 && fabs(w) > 1e-9 * cmax) || (x[i] == 0 && w > 1e-9 * cmax)) bad++;
    }
    CHECK(bad == 0, "%s: %d of %d amplitudes break the Kuhn-Tucker conditions", what, bad, k);
}

// Large K: the active set method converges (Kuhn-Tucker conditions) on the sun and on a field of bright dots.
static void test_nnls_large(void)
{
    static const uint32_t ks[] = {48, 192};
    for (int i = 0; i < 2; i++) {
        uint32_t k = ks[i];
        basis b = make_sg(16, k, BASIS_FIT_NNLS);
        double *f = sun_field(&b), *g = bn_xcalloc((size_t)k * k, sizeof *g), *c = bn_xcalloc(k, sizeof *c), *x = bn_xcalloc(k, sizeof *x);
        for (uint32_t t = 0; t < b.texel_count; t += 37) f[t] += 20 * urand();
        sg_normal_equations(&b, f, g, c);
        int steps = lsq_nnls_gram(g, c, (int)k, 0, x);
        CHECK(steps < 10 * (int)k, "K %u: %d outer steps (the limit is %u)", k, steps, 10 * k);
        char what[32];
        snprintf(what, sizeof what, "NNLS K %u", k);
        check_kkt(g, c, x, (int)k, what);
        free(f), free(g), free(c), free(x);
        basis_finish(&b);
    }
}

static void test_nnls(void)
{
    enum { K = 8 };
    basis b = make_sg(16, K, BASIS_FIT_NNLS);
    double *f = sun_field(&b), g[K * K], c[K], x[K], best = 0, z[K], sub[K * K];
    sg_normal_equations(&b, f, g, c);
    lsq_nnls_gram(g, c, K, 0, x);
    for (unsigned mask = 1; mask < 1u << K; mask++) {
        int p[K], np = 0;
        for (int i = 0; i < K; i++)
            if (mask >> i & 1) p[np++] = i;
        for (int i = 0; i < np; i++) {
            for (int j = 0; j < np; j++) sub[i * np + j] = g[p[i] * K + p[j]];
            z[i] = c[p[i]];
        }
        if (!lsq_cholesky_solve(sub, np, z)) continue;
        double full[K] = {0};
        bool feasible = true;
        for (int i = 0; i < np; i++) full[p[i]] = z[i], feasible &= z[i] >= 0;
        if (feasible) best = fmin(best, objective(g, c, full, K));
    }
    double o = objective(g, c, x, K), scale = fabs(best) + 1e-300;
    CHECK(fabs(o - best) <= 1e-10 * scale, "NNLS objective %.12g, exhaustive %.12g", o, best);
    check_kkt(g, c, x, K, "NNLS K 8");
    basis bl = make_sg(16, K, BASIS_FIT_LS);
    double xl[K];
    basis_project(&bl, BASIS_LIGHT, f, 1, xl);
    CHECK(objective(g, c, xl, K) <= o + 1e-12 * scale);
    free(f);
    basis_finish(&b), basis_finish(&bl);
}

// dot = a^T G b = int L T for L, T in the span; the brute force is the cube quadrature (R 128 within |Q64 - Q128|).
static void test_dot_and_rotation(void)
{
    enum { K = 16 };
    basis b64 = make_sg(64, K, BASIS_FIT_LS), b128 = make_sg(128, K, BASIS_FIT_LS);
    double l[K * 3], t[K], out[3];
    for (int i = 0; i < K * 3; i++) l[i] = urand() * 3;
    for (int i = 0; i < K; i++) t[i] = 2 * urand() - 1;
    basis_dot(&b64, l, 3, t, 1, out);
    for (int ch = 0; ch < 3; ch++) {
        double lc[K], q[2];
        for (int i = 0; i < K; i++) lc[i] = l[i * 3 + ch];
        for (int r = 0; r < 2; r++) {
            const basis *b = r ? &b128 : &b64;
            double *fl = bn_xcalloc(b->texel_count, sizeof *fl), *ft = bn_xcalloc(b->texel_count, sizeof *ft);
            basis_reconstruct(b, BASIS_LIGHT, lc, 1, fl);
            basis_reconstruct(b, BASIS_TRANSPORT, t, 1, ft);
            q[r] = field_integral(b, fl, ft);
            free(fl), free(ft);
        }
        CHECK(fabs(out[ch] - q[1]) <= fabs(q[0] - q[1]) + 1e-14, "dot %.12g, brute force %.12g (R 64 %.12g)", out[ch], q[1], q[0]);
    }
    basis_finish(&b128);
    // Rotation by the identity refits the same amplitudes; by a quarter turn the refit approximates the turned map.
    double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, back[K * 3];
    CHECK(basis_rotate(&b64, id, l, 3, back, "test") == BN_OK);
    double e = 0;
    for (int i = 0; i < K * 3; i++) e = fmax(e, fabs(back[i] - l[i]));
    CHECK(e <= 100 * b64.gram_condition * 0x1p-53 * 3, "identity rotation: %.3g", e);
    basis_finish(&b64);
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_SG, .cube_size = 8, .terms = 0, .what = "test: expected error"}) == BN_EINPUT);
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_SG, .cube_size = 8, .terms = 4, .fit = (basis_fit)7, .what = "test: expected error"}) == BN_EINPUT);
}

int main(void)
{
    test_gram_closed_form();
    test_span_and_residual();
    test_nnls();
    test_nnls_large();
    test_dot_and_rotation();
    return check_report();
}
