// SH reference: basis (recurrence, closed forms, float), orthonormality, projection of lat-long maps and texel
// streams, irradiance and the float 2-thread projection (rotation and windows: test_sh_rotation.c). Closed forms and exact quadratures are the references; tolerances are derived in
// the comments (and in docs/sh.md).
#include <math.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "core/log.h"
#include "image/envmap.h"
#include "sh/sh.h"
#include "support/sh_bed.h"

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


// ---- solid angles and projection ---------------------------------------------------------------------------------
static void test_solid_angles(void)
{
    const uint32_t sizes[][2] = {{8, 4}, {7, 3}, {128, 64}, {512, 256}, {1024, 512}, {4096, 2048}};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        uint32_t w = sizes[s][0], h = sizes[s][1];
        double sum = 0, mid = 0, worst_ratio = 0;
        for (uint32_t j = 0; j < h; j++) {
            double o = sh_latlong_solid_angle_sr(w, h, j);
            double om = (2 * M_PI / w) * (M_PI / h) * sin(M_PI * (j + 0.5) / h);
            double cosdiff = cos(M_PI * j / h) - cos(M_PI * (j + 1) / h); // loses digits to cancellation
            sum += w * o, mid += w * om;
            worst_ratio = fmax(worst_ratio, fabs(o / om - sin(M_PI / (2 * h)) / (M_PI / (2 * h))));
            CHECK_NEAR(o * w / (2 * M_PI), cosdiff, 4e-16);
        }
        CHECK_REL(sum, 4 * M_PI, 1e-13, 0);
        CHECK(worst_ratio < 1e-14, "exact = midpoint * sinc(pi/2H): %.3g", worst_ratio);
        if (h == 256) {
            printf("solid angles %ux%u: exact sum - 4pi = %.2e (relative); midpoint sum - 4pi = %.2e\n", w, h,
                   sum / (4 * M_PI) - 1, mid / (4 * M_PI) - 1);
            CHECK(mid / (4 * M_PI) - 1 > 1e-6, "the midpoint weights miss the 1e-6 requirement at H = 256");
        }
    }
}

// The quadrature bound centre_rule_tol (derived in support/sh_bed.h) sets the projection tolerances below.
typedef struct half_ctx {
    uint32_t w, h, row0; // the full map's size and the first row of this part
} half_ctx;
static void half_dir(void *user, uint32_t x, uint32_t y, double dir[3])
{
    const half_ctx *hc = user;
    envmap_dir_d((x + 0.5) / hc->w, (hc->row0 + y + 0.5) / hc->h, dir);
}
static double half_omega(void *user, uint32_t x, uint32_t y)
{
    const half_ctx *hc = user;
    return sh_latlong_solid_angle_sr(hc->w, hc->h, hc->row0 + y);
}

static void test_projection(void)
{
    // Constant map: L00 = sqrt(4pi) v (exact solid angles sum to 4pi), every other coefficient within the rule's
    // error (the constant is band-limited, so only the theta rule errs).
    const double v[3] = {0.25, 1.0, 3.5};
    image cm = make_map(128, 64, fn_const, (void *)v);
    sh_coeffs c, c2;
    CHECK(sh_project_latlong_d(10, &cm, "constant", &c) == BN_OK);
    double worst = 0;
    for (int k = 1; k < 100; k++)
        for (int ch = 0; ch < 3; ch++) worst = fmax(worst, fabs(c.c[k][ch]) / v[ch]);
    for (int ch = 0; ch < 3; ch++) CHECK_REL(c.c[0][ch], sqrt(4 * M_PI) * v[ch], 1e-12, 0);
    printf("constant 128x64 map, order 10: max |c_k|/v (k > 0) = %.2e (tolerance %.2e)\n", worst, centre_rule_tol(10, 64));
    CHECK(worst < centre_rule_tol(10, 64), "%.3g", worst);

    // Determinism and the three entry points agree bit for bit (same texel order, same batches).
    CHECK(sh_project_latlong_d(10, &cm, "constant", &c2) == BN_OK);
    CHECK(memcmp(&c, &c2, sizeof c) == 0, "same input, same bits");
    double *omega = bn_xmalloc(sizeof(double) * 128 * 64);
    for (uint32_t j = 0; j < 64; j++)
        for (uint32_t i = 0; i < 128; i++) omega[j * 128 + i] = sh_latlong_solid_angle_sr(128, 64, j);
    sh_image_mapping map;
    sh_latlong_mapping(&cm, &map);
    map.solid_angle_sr = NULL, map.solid_angles_sr = omega;
    CHECK(sh_project_image_d(10, &cm, &map, "constant", &c2) == BN_OK);
    CHECK(memcmp(&c, &c2, sizeof c) == 0, "solid-angle array = callback");
    sh_texel *tx = bn_xmalloc(sizeof(sh_texel) * 128 * 64);
    for (uint32_t j = 0; j < 64; j++)
        for (uint32_t i = 0; i < 128; i++) {
            sh_texel *t = &tx[j * 128 + i];
            envmap_dir_d((i + 0.5) / 128, (j + 0.5) / 64, t->dir);
            t->solid_angle_sr = omega[j * 128 + i];
            for (int ch = 0; ch < 3; ch++) t->rgb[ch] = image_at(&cm, i, j)[ch];
        }
    CHECK(sh_project_texels_d(10, tx, 128 * 64, "texels", &c2) == BN_OK);
    CHECK(memcmp(&c, &c2, sizeof c) == 0, "texel array = image");
    // A custom mapping (how cube faces plug in): the map cut into its top and bottom halves, each an image of its
    // own with its own direction and solid-angle callbacks, projected separately and added.
    {
        image half[2];
        half_ctx hc[2];
        sh_coeffs sum, part;
        for (int hh = 0; hh < 2; hh++) {
            BN_CHECK(image_alloc(&half[hh], 128, 32, "half") == BN_OK);
            memcpy(half[hh].px, image_at(&cm, 0, 32 * hh), sizeof(float) * 4 * 128 * 32);
            hc[hh] = (half_ctx){128, 64, 32u * hh};
            sh_image_mapping hm = {.dir = half_dir, .solid_angle_sr = half_omega, .user = &hc[hh]};
            CHECK(sh_project_image_d(10, &half[hh], &hm, "half", hh ? &part : &sum) == BN_OK);
            image_free(&half[hh]);
        }
        sh_coeffs_add(&sum, &part);
        CHECK(max_abs_diff(&sum, &c) < 1e-14, "two halves = whole: %.3g", max_abs_diff(&sum, &c));
    }
    // Bad input: one error line, BN_EINPUT, zeroed output.
    tx[77].rgb[1] = NAN;
    printf("expected error line follows (a NaN texel):\n");
    fflush(stdout);
    int errs = log_error_count();
    CHECK(sh_project_texels_d(3, tx, 128 * 64, "nan-texels", &c2) == BN_EINPUT);
    CHECK(log_error_count() == errs + 1);
    CHECK(c2.c[0][0] == 0.0);
    free(tx);
    free(omega);
    image_free(&cm);

    // A map made of one basis function projects to the unit vector, within the rule's error; the error falls as
    // Delta^2 (halving the texel size divides it by 4).
    double worst_at[2] = {0, 0};
    const uint32_t hs[2] = {32, 64};
    for (int r = 0; r < 2; r++)
        for (int k = 0; k < 100; k++) {
            sh_coeffs e;
            sh_coeffs_zero(&e, 10);
            e.c[k][0] = e.c[k][1] = e.c[k][2] = 1.0;
            image bm = make_map(2 * hs[r], hs[r], fn_sh, &e);
            CHECK(sh_project_latlong_d(10, &bm, "basis map", &c) == BN_OK);
            worst_at[r] = fmax(worst_at[r], max_abs_diff(&c, &e));
            image_free(&bm);
        }
    printf("one-basis maps, order 10: max error %.2e at 64x32 (tol %.2e), %.2e at 128x64 (tol %.2e), ratio %.2f\n",
           worst_at[0], centre_rule_tol(10, 32), worst_at[1], centre_rule_tol(10, 64), worst_at[0] / worst_at[1]);
    CHECK(worst_at[0] < centre_rule_tol(10, 32), "%.3g", worst_at[0]);
    CHECK(worst_at[1] < centre_rule_tol(10, 64), "%.3g", worst_at[1]);
    CHECK(worst_at[0] / worst_at[1] > 3.5 && worst_at[0] / worst_at[1] < 4.5, "second-order convergence");
}

// ---- irradiance ------------------------------------------------------------------------------------------------
static void test_irradiance(void)
{
    CHECK_NEAR(sh_cosine_lobe_A(0), M_PI, 1e-15);
    CHECK_NEAR(sh_cosine_lobe_A(1), 2 * M_PI / 3, 1e-15);
    CHECK_NEAR(sh_cosine_lobe_A(2), M_PI / 4, 1e-15);
    CHECK(sh_cosine_lobe_A(3) == 0.0 && sh_cosine_lobe_A(5) == 0.0 && sh_cosine_lobe_A(9) == 0.0);
    CHECK_NEAR(sh_cosine_lobe_A(4), -M_PI / 24, 1e-15);
    CHECK_NEAR(sh_cosine_lobe_A(6), M_PI / 64, 1e-15);
    // Against A_l = 2pi int_0^1 z P_l(z) dz by 16-node Gauss-Legendre on [0, 1] (exact to degree 31).
    double x[16], w[16], worst = 0;
    sh_gauss_legendre_d(16, x, w);
    for (int l = 0; l <= 20; l++) {
        double s = 0;
        for (int i = 0; i < 16; i++) {
            double z = 0.5 * (x[i] + 1);
            s += 0.5 * w[i] * z * sh_legendre_poly_d(l, z);
        }
        worst = fmax(worst, fabs(2 * M_PI * s - sh_cosine_lobe_A(l)));
    }
    CHECK(worst < 1e-13, "A_l closed form vs quadrature: %.3g", worst);
    // Zonal coefficients of max(cos, 0) (formulas.md 3.3): A_l = sqrt(4pi/(2l+1)) z_l.
    CHECK_NEAR(sh_cosine_lobe_A(0) / sqrt(4 * M_PI), 0.886227, 5e-7);
    CHECK_NEAR(sh_cosine_lobe_A(1) / sqrt(4 * M_PI / 3), 1.023327, 5e-7);
    CHECK_NEAR(sh_cosine_lobe_A(2) / sqrt(4 * M_PI / 5), 0.495416, 5e-7);

    // White furnace: a constant map of 1 gives E = pi in every direction, within the projection's rule error
    // carried through the A_l.
    const double one[3] = {1, 1, 1};
    image fm = make_map(256, 128, fn_const, (void *)one);
    for (int order = 1; order <= 10; order++) {
        sh_coeffs c, e;
        CHECK(sh_project_latlong_d(order, &fm, "furnace", &c) == BN_OK);
        sh_irradiance(&c, &e);
        double worst_e = 0;
        for (int t = 0; t < 50; t++) {
            double d[3], rgb[3];
            rnd_dir(d);
            sh_eval_sum_d(&e, d, rgb);
            for (int ch = 0; ch < 3; ch++) worst_e = fmax(worst_e, fabs(rgb[ch] - M_PI));
        }
        // E - pi = sum_{l>0} A_l sum_m c_lm Y_lm with |c_lm| <= rule tol and |sum_m c_lm Y_lm| <= (2l+1)/sqrt(4pi) max|c|
        double tol_e = 0;
        for (int l = 1; l < order; l++) tol_e += fabs(sh_cosine_lobe_A(l)) * (2 * l + 1) / sqrt(4 * M_PI);
        tol_e = tol_e * centre_rule_tol(order, 128) + 1e-13;
        CHECK(worst_e <= tol_e, "furnace order %d: |E - pi| = %.3g > %.3g", order, worst_e, tol_e);
        if (order == 3 || order == 10) printf("furnace 256x128, order %d: max |E - pi| = %.2e\n", order, worst_e);
    }
    image im;
    CHECK(image_alloc(&im, 16, 8, "irradiance image") == BN_OK);
    sh_coeffs c0;
    sh_coeffs_zero(&c0, 3);
    for (int ch = 0; ch < 3; ch++) c0.c[0][ch] = sqrt(4 * M_PI);
    sh_reconstruct_latlong(&c0, true, &im);
    CHECK_NEAR(image_at(&im, 5, 3)[1], M_PI, 1e-6);
    CHECK_NEAR(image_at(&im, 0, 0)[2], M_PI, 1e-6);
    image_free(&im);
    image_free(&fm);

    // Grace Cathedral, raw prefilter.c output (formulas.md 3.8) and the golden values of Eq. 13.
    static const double grace[9][3] = {
        {0.078908, 0.043710, 0.054161},    {0.039499, 0.034989, 0.060488},   {-0.033974, -0.018236, -0.026940},
        {-0.029213, -0.005562, 0.000944},  {-0.011141, -0.005090, -0.012231}, {-0.026240, -0.022401, -0.047479},
        {-0.015570, -0.009471, -0.014733}, {0.056014, 0.021444, 0.013915},    {0.021205, -0.005432, -0.030374}};
    sh_coeffs g, ge;
    sh_coeffs_zero(&g, 3);
    memcpy(g.c, grace, sizeof grace);
    sh_irradiance(&g, &ge);
    const double dirs[4][3] = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, 1, 0}};
    const double golden[4][3] = {{0.027450, 0.015383, 0.013132},
                                 {0.096983, 0.052706, 0.068268},
                                 {0.052991, 0.033061, 0.039583},
                                 {0.105110, 0.079219, 0.126579}};
    for (int i = 0; i < 4; i++) {
        double rgb[3];
        sh_eval_sum_d(&ge, dirs[i], rgb);
        for (int ch = 0; ch < 3; ch++) CHECK_NEAR(rgb[ch], golden[i][ch], 6e-7); // golden rounded to 6 decimals
    }
    // Eq. 13 with prefilter's 6-decimal c1..c5, and the quadratic form n^T M n with prefilter's printed matrices.
    static const double M[3][4][4] = {
        {{0.009098, -0.004780, 0.024033, -0.014947}, {-0.004780, -0.009098, -0.011258, 0.020210},
         {0.024033, -0.011258, -0.011570, -0.017383}, {-0.014947, 0.020210, -0.017383, 0.073787}},
        {{-0.002331, -0.002184, 0.009201, -0.002846}, {-0.002184, 0.002331, -0.009611, 0.017903},
         {0.009201, -0.009611, -0.007038, -0.009331}, {-0.002846, 0.017903, -0.009331, 0.041083}},
        {{-0.013032, -0.005248, 0.005970, 0.000483}, {-0.005248, 0.013032, -0.020370, 0.030949},
         {0.005970, -0.020370, -0.010948, -0.013784}, {0.000483, 0.030949, -0.013784, 0.051648}}};
    const double c1 = 0.429043, c2 = 0.511664, c3 = 0.743125, c4 = 0.886227, c5 = 0.247708;
    double worst13 = 0, worstM = 0;
    for (int t = 0; t < 100; t++) {
        double d[3], rgb[3];
        rnd_dir(d);
        sh_eval_sum_d(&ge, d, rgb);
        double x = d[0], y = d[1], z = d[2], n4[4] = {x, y, z, 1};
        for (int ch = 0; ch < 3; ch++) {
            const double *L = &grace[0][ch];
#define Lk(k) L[3 * (k)]
            double e13 = c1 * Lk(8) * (x * x - y * y) + c3 * Lk(6) * z * z + c4 * Lk(0) - c5 * Lk(6) +
                         2 * c1 * (Lk(4) * x * y + Lk(7) * x * z + Lk(5) * y * z) + 2 * c2 * (Lk(3) * x + Lk(1) * y + Lk(2) * z);
#undef Lk
            double eM = 0;
            for (int a = 0; a < 4; a++)
                for (int b = 0; b < 4; b++) eM += n4[a] * M[ch][a][b] * n4[b];
            worst13 = fmax(worst13, fabs(rgb[ch] - e13));
            worstM = fmax(worstM, fabs(rgb[ch] - eM));
        }
    }
    printf("Grace irradiance: max |E - Eq.13| = %.2e, max |E - n^T M n| = %.2e\n", worst13, worstM);
    CHECK(worst13 < 1e-6, "%.3g", worst13);  // c_i rounded to 6 decimals: <= 5e-7 * sum |L| terms
    CHECK(worstM < 8e-6, "%.3g", worstM);    // 16 entries of M rounded to 6 decimals
}

// ---- float 2-thread projection ---------------------------------------------------------------------------------
// Agreement with the double reference, two figures per channel: the error relative to the coefficient for
// coefficients at least 1/10 of the channel's largest (must be <= 1e-5), and the error of every coefficient
// relative to the largest (must be <= 4e-6). A float projection cannot do better on the small coefficients: the
// float texel direction alone is off by ~1e-7 per component, which moves a band-9 function by ~l 1e-7 of its
// maximum; measured, that is ~8e-7 of the largest coefficient on a map dominated by a small sun (docs/sh.md).
static void float_err(const sh_coeffs *f, const sh_coeffs *d, double *rel_big, double *rel_max)
{
    *rel_big = *rel_max = 0;
    for (int ch = 0; ch < 3; ch++) {
        double big = 0;
        for (int k = 0; k < sh_count(d->order); k++) big = fmax(big, fabs(d->c[k][ch]));
        for (int k = 0; k < sh_count(d->order); k++) {
            double e = fabs(f->c[k][ch] - d->c[k][ch]);
            if (fabs(d->c[k][ch]) >= 0.1 * big) *rel_big = fmax(*rel_big, e / fabs(d->c[k][ch]));
            *rel_max = fmax(*rel_max, e / big);
        }
    }
}

static void test_float_projection(void)
{
    image sky = make_map(512, 256, fn_sky, NULL);
    disk dk = {{0.6, 0.0, -0.8}, cos(0.05), {3e4, 2e4, 1e4}, 0.2};
    image sun = make_map(100, 50, fn_disk, &dk); // width not a multiple of 8: the lane tail
    const image *maps[2] = {&sky, &sun};
    const int orders[3] = {1, 3, 10};
    for (int mi = 0; mi < 2; mi++)
        for (int oi = 0; oi < 3; oi++) {
            sh_coeffs cd, cf, cf1, cf2;
            CHECK(sh_project_latlong_d(orders[oi], maps[mi], "map", &cd) == BN_OK);
            CHECK(sh_project_latlong_f(orders[oi], maps[mi], 2, "map", &cf) == BN_OK);
            CHECK(sh_project_latlong_f(orders[oi], maps[mi], 2, "map", &cf2) == BN_OK);
            CHECK(sh_project_latlong_f(orders[oi], maps[mi], 1, "map", &cf1) == BN_OK);
            CHECK(memcmp(&cf, &cf2, sizeof cf) == 0, "deterministic");
            double e_big, e_max, e1_big, e1_max;
            float_err(&cf, &cd, &e_big, &e_max);
            float_err(&cf1, &cf, &e1_big, &e1_max);
            printf("float projection %ux%u order %d vs double: relative error %.2e (coefficients >= max/10), "
                   "%.2e of the largest (all); 1 vs 2 threads %.2e\n",
                   maps[mi]->width, maps[mi]->height, orders[oi], e_big, e_max, e1_max);
            CHECK(e_big < 1e-5, "%.3g", e_big);
            CHECK(e_max < 4e-6, "%.3g", e_max);
            CHECK(e1_max < 1e-12, "%.3g", e1_max);
        }
    // Non-finite texel: one error line.
    image_at(&sun, 3, 7)[0] = INFINITY;
    image_at(&sun, 4, 7)[0] = -INFINITY;
    printf("expected error line follows (infinite texels):\n");
    fflush(stdout);
    int errs = log_error_count();
    sh_coeffs cf;
    CHECK(sh_project_latlong_f(3, &sun, 2, "inf map", &cf) == BN_EINPUT);
    CHECK(log_error_count() == errs + 1);
    image_free(&sky);
    image_free(&sun);
}

int main(void)
{
    test_basis();
    test_solid_angles();
    test_projection();
    test_irradiance();
    test_float_projection();
    return check_report();
}
