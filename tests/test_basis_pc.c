// Piecewise constant basis (src/basis/pc.c, docs/bases.md): a field constant on the coarse texels is reproduced,
// the integral is preserved for any field, the dot product equals the texel sum of the product of the two
// reconstructions (and of the fields themselves when they are in the span), the basis refuses to rotate, and bad
// sizes are refused. Tolerances: every check is an identity in exact arithmetic over sums of at most 6 R^2 = 1536
// terms of like sign scale, so the rounding error is below 1536 x 2^-53 ~ 2e-13 relative; 1e-12 is used.
#include <math.h>

#include "basis/basis.h"
#include "check.h"

#define TEST_RNG_SEED 0x452821e638d01377ull
#include "test_rng.h"

#define R 16u
#define TOL 1e-12

static basis make_pc(uint32_t n)
{
    basis b;
    bn_result res = basis_init(&b, &(basis_desc){.kind = BASIS_PC, .cube_size = R, .terms = n, .what = "test"});
    BN_CHECK(res == BN_OK);
    return b;
}

static double texel_integral(const basis *b, const double *f, const double *g, int ch, int channels)
{
    double s = 0;
    for (uint32_t t = 0; t < b->texel_count; t++)
        s += basis_texel_sr(b, t) * f[(size_t)t * channels + ch] * (g ? g[(size_t)t * channels + ch] : 1.0);
    return s;
}

static void test_span_and_energy(void)
{
    for (uint32_t n = 1; n <= R; n *= 2) {
        basis b = make_pc(n);
        CHECK(b.coeff_count == 6 * n * n);
        double *c = bn_xcalloc((size_t)b.coeff_count * 3, sizeof *c), *back = bn_xcalloc((size_t)b.coeff_count * 3, sizeof *back);
        double *f = bn_xcalloc((size_t)b.texel_count * 3, sizeof *f);
        for (uint32_t i = 0; i < b.coeff_count * 3; i++) c[i] = urand() * 10 - 2;
        basis_reconstruct(&b, BASIS_LIGHT, c, 3, f);
        basis_project(&b, BASIS_LIGHT, f, 3, back);
        double e = 0;
        for (uint32_t i = 0; i < b.coeff_count * 3; i++) e = fmax(e, fabs(back[i] - c[i]) / 10);
        CHECK(e <= TOL, "n %u: in-span field reproduced to %.3g", n, e);
        // Energy: any field's integral is the Omega-weighted sum of its coefficients.
        for (uint32_t i = 0; i < b.texel_count * 3; i++) f[i] = urand() * urand() * 100;
        basis_project(&b, BASIS_LIGHT, f, 3, c);
        double *rec = bn_xcalloc((size_t)b.texel_count * 3, sizeof *rec);
        basis_reconstruct(&b, BASIS_LIGHT, c, 3, rec);
        for (int ch = 0; ch < 3; ch++) CHECK_REL(texel_integral(&b, rec, NULL, ch, 3), texel_integral(&b, f, NULL, ch, 3), TOL, 0);
        // eval at a texel centre is that texel's coarse value
        double d[3], v[3];
        basis_texel_dir(&b, 5 * R * R + 3 * R + 7, d);
        basis_eval(&b, c, 3, d, v);
        for (int ch = 0; ch < 3; ch++) CHECK(v[ch] == rec[(size_t)(5 * R * R + 3 * R + 7) * 3 + ch]);
        free(rec), free(c), free(back), free(f);
        basis_finish(&b);
    }
}

// dot(c(L), c(T)) = int Lhat That = sum_t Omega_t Lhat_t That_t; for a pair in the span Lhat = L, That = T.
static void test_dot_identity(void)
{
    basis b = make_pc(4);
    double *l = bn_xcalloc((size_t)b.texel_count * 3, sizeof *l), *t = bn_xcalloc(b.texel_count, sizeof *t);
    double *cl = bn_xcalloc((size_t)b.coeff_count * 3, sizeof *cl), *ct = bn_xcalloc(b.coeff_count, sizeof *ct);
    for (uint32_t i = 0; i < b.texel_count * 3; i++) l[i] = urand() * 5;
    for (uint32_t i = 0; i < b.texel_count; i++) t[i] = urand();
    basis_project(&b, BASIS_LIGHT, l, 3, cl);
    basis_project(&b, BASIS_TRANSPORT, t, 1, ct);
    double out[3];
    basis_dot(&b, cl, 3, ct, 1, out);
    double *lr = bn_xcalloc((size_t)b.texel_count * 3, sizeof *lr), *tr = bn_xcalloc((size_t)b.texel_count * 3, sizeof *tr);
    basis_reconstruct(&b, BASIS_LIGHT, cl, 3, lr);
    double *tr1 = bn_xcalloc(b.texel_count, sizeof *tr1);
    basis_reconstruct(&b, BASIS_TRANSPORT, ct, 1, tr1);
    for (uint32_t i = 0; i < b.texel_count; i++) tr[i * 3] = tr[i * 3 + 1] = tr[i * 3 + 2] = tr1[i];
    for (int ch = 0; ch < 3; ch++) CHECK_REL(out[ch], texel_integral(&b, lr, tr, ch, 3), TOL, 0);
    // In the span (the reconstructions themselves, projected again): the integral of the fields' product.
    double *cl2 = bn_xcalloc((size_t)b.coeff_count * 3, sizeof *cl2), *ct2 = bn_xcalloc(b.coeff_count, sizeof *ct2);
    basis_project(&b, BASIS_LIGHT, lr, 3, cl2);
    basis_project(&b, BASIS_TRANSPORT, tr1, 1, ct2);
    basis_dot(&b, cl2, 3, ct2, 1, out);
    for (int ch = 0; ch < 3; ch++) CHECK_REL(out[ch], texel_integral(&b, lr, tr, ch, 3), TOL, 0);
    free(cl2), free(ct2);
    double rot[3][3] = {{0, 0, 1}, {0, 1, 0}, {-1, 0, 0}};
    CHECK(basis_rotate(&b, rot, cl, 3, lr, "test: expected error (pc rotate)") == BN_EINPUT);
    uint32_t kept[8];
    CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, 8, NULL, cl, 3, kept, "test") == BN_OK);
    free(l), free(t), free(cl), free(ct), free(lr), free(tr), free(tr1);
    basis_finish(&b);
}

static void test_bad_sizes(void)
{
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_PC, .cube_size = R, .terms = 3, .what = "test: expected error"}) == BN_EINPUT);
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_PC, .cube_size = R, .terms = 0, .what = "test: expected error"}) == BN_EINPUT);
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_PC, .cube_size = R, .terms = 2 * R, .what = "test: expected error"}) == BN_EINPUT);
}

int main(void)
{
    test_span_and_energy();
    test_dot_identity();
    test_bad_sizes();
    return check_report();
}
