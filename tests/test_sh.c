// SH reference: basis (recurrence, closed forms, float), orthonormality, projection of lat-long maps and texel
// streams, irradiance, rotation, windows, global minimum, automatic window, ringing figures, reconstruction and
// the float 2-thread projection. Closed forms and exact quadratures are the references; tolerances are derived in
// the comments (and in docs/sh.md).
#include <math.h>
#include <stdlib.h>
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
static double centre_rule_tol(int order, uint32_t h)
{
    double d = M_PI / h;
    return 1.5 * d * d / 24.0 * (2.0 * (order - 1) + 2.0) + 1e-6;
}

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

// ---- rotation --------------------------------------------------------------------------------------------------
static void rotate_reference(const sh_coeffs *f, const double R[3][3], const sh_quadrature *q, sh_coeffs *g)
{
    // g_k = int f(R^-1 w) Y_k(w) dw on the exact rule (f band-limited to the same order).
    sh_coeffs_zero(g, f->order);
    double y[SH_MAX_COEFFS];
    for (uint32_t i = 0; i < q->count; i++) {
        double src[3], v[3];
        mat_t_vec(R, q->dir[i], src);
        sh_eval_sum_d(f, src, v);
        sh_eval_d(f->order, q->dir[i], y);
        for (int k = 0; k < sh_count(f->order); k++)
            for (int ch = 0; ch < 3; ch++) g->c[k][ch] += q->weight_sr[i] * v[ch] * y[k];
    }
}

static void test_rotation(void)
{
    sh_quadrature q;
    BN_CHECK(sh_quadrature_create(12, 24, &q) == BN_OK);
    double worst_proj = 0, worst_orth = 0, worst_energy = 0, worst_comp = 0;
    for (int t = 0; t < 8; t++) {
        double R[3][3], R2[3][3], R12[3][3];
        rnd_rotation(R), rnd_rotation(R2);
        mat_mul(R, R2, R12);
        sh_coeffs f, g, gref, h1, h2;
        rnd_coeffs(&f, 10);
        sh_rotation rot, rot2, rot12;
        sh_rotation_init(&rot, 10, R);
        sh_rotation_init(&rot2, 10, R2);
        sh_rotation_init(&rot12, 10, R12);
        sh_rotation_apply(&rot, &f, &g);
        rotate_reference(&f, R, &q, &gref);
        worst_proj = fmax(worst_proj, max_abs_diff(&g, &gref));
        // composition: D(R1 R2) f = D(R1) (D(R2) f)
        sh_rotation_apply(&rot2, &f, &h1);
        sh_rotation_apply(&rot, &h1, &h1);
        sh_rotation_apply(&rot12, &f, &h2);
        worst_comp = fmax(worst_comp, max_abs_diff(&h1, &h2));
        // orthogonality of each band matrix
        for (int l = 0; l < 10; l++) {
            const double *d = sh_rotation_band(&rot, l);
            int n = 2 * l + 1;
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    double s = 0;
                    for (int k = 0; k < n; k++) s += d[i * n + k] * d[j * n + k];
                    worst_orth = fmax(worst_orth, fabs(s - (i == j)));
                }
        }
        double e0[30], e1[30];
        sh_band_energy(&f, e0), sh_band_energy(&g, e1);
        for (int k = 0; k < 30; k++) worst_energy = fmax(worst_energy, fabs(e0[k] - e1[k]) / fmax(e0[k], 1e-300));
    }
    printf("rotation, order 10, 8 random rotations: |D f - reprojection| %.2e, |D(R1R2) - D(R1)D(R2)| %.2e, "
           "|D D^T - I| %.2e, band energy rel. change %.2e\n", worst_proj, worst_comp, worst_orth, worst_energy);
    CHECK(worst_proj < 1e-9, "%.3g", worst_proj);
    CHECK(worst_comp < 1e-12, "%.3g", worst_comp);
    CHECK(worst_orth < 1e-12, "%.3g", worst_orth);
    CHECK(worst_energy < 1e-12, "%.3g", worst_energy);
    // Lower orders are the leading blocks of the same matrices.
    double R[3][3];
    rnd_rotation(R);
    sh_rotation r3, r10;
    sh_rotation_init(&r3, 3, R);
    sh_rotation_init(&r10, 10, R);
    CHECK(memcmp(r3.m, r10.m, sizeof(double) * 35) == 0);
    sh_quadrature_destroy(&q);

    // Euler convention: R = Ry(yaw) Rx(pitch) Rz(roll), right-handed.
    double E[3][3], v[3];
    const double X[3] = {1, 0, 0}, Y[3] = {0, 1, 0};
    sh_rotation_matrix_euler_deg(90, 0, 0, E);
    mat_vec(E, X, v);
    CHECK(fabs(v[0]) < 1e-15 && fabs(v[1]) < 1e-15 && fabs(v[2] + 1) < 1e-15, "yaw +90: +X -> -Z");
    sh_rotation_matrix_euler_deg(0, 90, 0, E);
    mat_vec(E, Y, v);
    CHECK(fabs(v[2] - 1) < 1e-15, "pitch +90: +Y -> +Z");
    sh_rotation_matrix_euler_deg(0, 0, 90, E);
    mat_vec(E, X, v);
    CHECK(fabs(v[1] - 1) < 1e-15, "roll +90: +X -> +Y");
    double A[3][3], B[3][3], C[3][3], AB[3][3], ABC[3][3];
    sh_rotation_matrix_euler_deg(30, 0, 0, A);
    sh_rotation_matrix_euler_deg(0, -50, 0, B);
    sh_rotation_matrix_euler_deg(0, 0, 70, C);
    mat_mul(A, B, AB);
    mat_mul(AB, C, ABC);
    sh_rotation_matrix_euler_deg(30, -50, 70, E);
    double we = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) we = fmax(we, fabs(E[i][j] - ABC[i][j]));
    CHECK(we < 1e-15, "R = Ry Rx Rz");

    // A map rotated by a rotation that permutes the lat-long texels projects EXACTLY (to rounding) to the rotated
    // coefficients: the rule is invariant, so sum Omega f(R^-1 w_i) Y(w_i) = D sum Omega f(w_j) Y(w_j).
    // yaw +90 (Euler) shifts the image left by W/4; a half-turn about X maps column i to (3W/2 - 1 - i) mod W and
    // row j to H - 1 - j.
    disk dk = {{0.3, 0.8, -0.52}, cos(0.3), {4, 2, 1}, 0.1};
    double nd = sqrt(0.09 + 0.64 + 0.2704);
    for (int i = 0; i < 3; i++) dk.dir[i] /= nd;
    const uint32_t W = 128, H = 64;
    image f = make_map(W, H, fn_disk, &dk), g1, g2;
    BN_CHECK(image_alloc(&g1, W, H, "yaw") == BN_OK && image_alloc(&g2, W, H, "x180") == BN_OK);
    for (uint32_t j = 0; j < H; j++)
        for (uint32_t i = 0; i < W; i++) {
            memcpy(image_at(&g1, (i + 3 * W / 4) % W, j), image_at(&f, i, j), 16);
            memcpy(image_at(&g2, (3 * W / 2 - 1 - i) % W, H - 1 - j), image_at(&f, i, j), 16);
        }
    sh_coeffs cf, cg1, cg2, rf1, rf2;
    CHECK(sh_project_latlong_d(10, &f, "f", &cf) == BN_OK);
    CHECK(sh_project_latlong_d(10, &g1, "g1", &cg1) == BN_OK);
    CHECK(sh_project_latlong_d(10, &g2, "g2", &cg2) == BN_OK);
    const double Rx180[3][3] = {{1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
    sh_rotation_matrix_euler_deg(90, 0, 0, E);
    sh_rotation ry, rx;
    sh_rotation_init(&ry, 10, E);
    sh_rotation_init(&rx, 10, Rx180);
    sh_rotation_apply(&ry, &cf, &rf1);
    sh_rotation_apply(&rx, &cf, &rf2);
    double d1 = max_abs_diff(&rf1, &cg1), d2 = max_abs_diff(&rf2, &cg2);
    printf("permuting rotations of a 128x64 disk map: |D proj(f) - proj(f o R^-1)| = %.2e (yaw 90), %.2e (x 180)\n", d1, d2);
    CHECK(d1 < 1e-12 && d2 < 1e-12, "%.3g %.3g", d1, d2);
    double ef[30], eg[30];
    sh_band_energy(&cf, ef), sh_band_energy(&cg2, eg);
    for (int k = 0; k < 30; k++) CHECK_REL(ef[k], eg[k], 1e-11, 1e-15);
    image_free(&g1);
    image_free(&g2);

    // An arbitrary rotation of a band-limited map: the two sides differ only by the rule's error on each.
    sh_coeffs b, cb, cbr, rb;
    rnd_coeffs(&b, 5);
    double Rr[3][3];
    sh_rotation_matrix_euler_deg(37, -21, 12, Rr);
    image bm = make_map(256, 128, fn_sh, &b);
    sh_rotation r5;
    sh_rotation_init(&r5, 5, Rr);
    sh_coeffs bro;
    sh_rotation_apply(&r5, &b, &bro); // the rotated function is the band-limited expansion D b
    image bmr = make_map(256, 128, fn_sh, &bro);
    CHECK(sh_project_latlong_d(5, &bm, "b", &cb) == BN_OK);
    CHECK(sh_project_latlong_d(5, &bmr, "b rotated", &cbr) == BN_OK);
    sh_rotation_apply(&r5, &cb, &rb);
    // Each projected coefficient errs by at most sum_k |b_k| tol (per channel); D is orthogonal per band, so the
    // max-norm of D e is at most sqrt(2l+1) max|e| <= 3 max|e| at order 5; plus the other side's error.
    double dr = max_abs_diff(&rb, &cbr), scale = 0;
    for (int ch = 0; ch < 3; ch++) {
        double sc = 0;
        for (int k = 0; k < 25; k++) sc += fabs(b.c[k][ch]);
        scale = fmax(scale, sc);
    }
    double tol_rot = (3 + 1) * scale * centre_rule_tol(5, 128);
    printf("rotated 256x128 band-limited map (37,-21,12): |D proj(f) - proj(rotated)| = %.2e (tol %.2e)\n", dr, tol_rot);
    CHECK(dr < tol_rot, "%.3g", dr);
    image_free(&bm);
    image_free(&bmr);
    image_free(&f);
}

// ---- windows, global minimum, automatic window, ringing, reconstruction -------------------------------------------
static double min3(const double v[3]) { return fmin(v[0], fmin(v[1], v[2])); }
static double windowed_min_of(const sh_coeffs *c, sh_window_kind kind, double param, bool irr)
{
    sh_coeffs w = *c;
    if (irr) sh_irradiance(&w, &w);
    sh_window win = {kind, param};
    sh_window_apply(&win, &w);
    double mv[3], md[3][3];
    sh_find_min(&w, mv, md);
    return min3(mv);
}

static void test_windows(void)
{
    double sg[SH_MAX_ORDER];
    sh_window w;
    CHECK(sh_window_parse("sloan", &w) && w.kind == SH_WINDOW_SLOAN && w.param == SH_SLOAN_DEFAULT_LAMBDA);
    CHECK(sh_window_parse("sloan:0.02", &w) && w.param == 0.02);
    CHECK(sh_window_parse("hann:4.5", &w) && w.kind == SH_WINDOW_HANN && w.param == 4.5);
    CHECK(sh_window_parse("lanczos", &w) && w.kind == SH_WINDOW_LANCZOS && w.param == 0);
    CHECK(sh_window_parse("none", &w) && w.kind == SH_WINDOW_NONE);
    CHECK(!sh_window_parse("none:2", &w) && !sh_window_parse("sloan:-1", &w) && !sh_window_parse("hann:", &w) &&
          !sh_window_parse("hanning", &w) && !sh_window_parse("auto", &w) && !sh_window_parse("sloan:1x", &w));
    sh_window_weights(&(sh_window){SH_WINDOW_SLOAN, 0.005}, 10, sg);
    CHECK_NEAR(sg[0], 1, 0);
    CHECK_NEAR(sg[1], 1 / 1.02, 1e-15);
    CHECK_NEAR(sg[9], 1 / (1 + 0.005 * 81 * 100), 1e-15);
    sh_window_weights(&(sh_window){SH_WINDOW_HANN, 0}, 4, sg); // w = L = 4
    CHECK_NEAR(sg[1], 0.5 * (1 + cos(M_PI / 4)), 1e-15);
    CHECK_NEAR(sg[2], 0.5, 1e-15);
    CHECK(sg[4] == 0 && sg[9] == 0, "bands beyond the order are zero");
    sh_window_weights(&(sh_window){SH_WINDOW_LANCZOS, 3}, 10, sg);
    CHECK_NEAR(sg[1], sin(M_PI / 3) / (M_PI / 3), 1e-15);
    CHECK(sg[3] == 0 && sg[5] == 0, "lanczos cutoff");
    sh_window_weights(&(sh_window){SH_WINDOW_HANN, INFINITY}, 10, sg);
    CHECK(sg[9] == 1, "infinite cutoff = no window");

    // Global minimum, closed form: order-3 irradiance of a unit directional light along d is
    // E(t) = (1/4)(3/8 + 2t + 15t^2/8), t = n.d, minimal on the ring t = -8/15 with E = -19/480.
    sh_coeffs e;
    double d[3] = {0.2, -0.5, 0.7}, y[SH_MAX_COEFFS];
    double nd = sqrt(0.04 + 0.25 + 0.49);
    for (int i = 0; i < 3; i++) d[i] /= nd;
    sh_coeffs_zero(&e, 3);
    sh_eval_d(3, d, y);
    for (int k = 0; k < 9; k++)
        for (int ch = 0; ch < 3; ch++) e.c[k][ch] = y[k] * (ch + 1);
    sh_irradiance(&e, &e);
    double mv[3], md[3][3];
    sh_find_min(&e, mv, md);
    for (int ch = 0; ch < 3; ch++) {
        CHECK_NEAR(mv[ch], -19.0 / 480.0 * (ch + 1), 1e-12);
        CHECK_NEAR(md[ch][0] * d[0] + md[ch][1] * d[1] + md[ch][2] * d[2], -8.0 / 15.0, 1e-5);
    }
    // Random expansions against brute force on 40k random directions: the search must find at least as low.
    double worst_gap = -INFINITY;
    for (int t = 0; t < 6; t++) {
        int order = t < 2 ? 3 : t < 4 ? 6 : 10;
        sh_coeffs c;
        rnd_coeffs(&c, order);
        sh_find_min(&c, mv, md);
        double brute[3] = {INFINITY, INFINITY, INFINITY};
        for (int i = 0; i < 40000; i++) {
            double dd[3], v[3];
            rnd_dir(dd);
            sh_eval_sum_d(&c, dd, v);
            for (int ch = 0; ch < 3; ch++) brute[ch] = fmin(brute[ch], v[ch]);
        }
        for (int ch = 0; ch < 3; ch++) {
            double v[3];
            sh_eval_sum_d(&c, md[ch], v);
            CHECK_NEAR(v[ch], mv[ch], 1e-12); // the reported direction gives the reported value
            worst_gap = fmax(worst_gap, mv[ch] - brute[ch]);
        }
    }
    printf("global minimum: search - brute force (40k points), worst = %.2e (must be <= 0)\n", worst_gap);
    CHECK(worst_gap <= 1e-12, "%.3g", worst_gap);

    // Automatic windows on a ringing case: a bright disk (0.3 rad) on a dim background, order 10.
    disk dk = {{0, 0.6, 0.8}, cos(0.3), {20, 10, 5}, 0.05};
    image dm = make_map(256, 128, fn_disk, &dk);
    sh_coeffs c;
    CHECK(sh_project_latlong_d(10, &dm, "disk", &c) == BN_OK);
    double m_none = windowed_min_of(&c, SH_WINDOW_NONE, 0, false);
    CHECK(m_none < 0, "the unwindowed disk rings below zero: %.3g", m_none);
    const sh_window_kind fams[3] = {SH_WINDOW_SLOAN, SH_WINDOW_HANN, SH_WINDOW_LANCZOS};
    for (int f = 0; f < 3; f++) {
        sh_window chosen;
        sh_auto_window_info info;
        CHECK(sh_window_auto(&c, fams[f], false, &chosen, &info));
        CHECK(chosen.kind == fams[f]);
        CHECK(info.min_value >= 0, "%s: %.3g", sh_window_name(fams[f]), info.min_value);
        // weakest: a slightly weaker window of the same family rings again
        double weaker = fams[f] == SH_WINDOW_SLOAN ? chosen.param * 0.999 : chosen.param * 1.001;
        double m_weaker = windowed_min_of(&c, fams[f], weaker, false);
        CHECK(m_weaker < 0, "%s weaker than auto: %.3g", sh_window_name(fams[f]), m_weaker);
        printf("auto %s on a disk map, order 10: param %.6g, min %.2e (unwindowed %.3g, 0.1%% weaker %.2e), %d searches\n",
               sh_window_name(fams[f]), chosen.param, info.min_value, m_none, m_weaker, info.iterations);
        // ringing figures after the window: no texel is negative, so the negative fraction is exactly 0
        sh_coeffs cw = c;
        sh_window_apply(&chosen, &cw);
        sh_ringing rg;
        CHECK(sh_ringing_latlong(&cw, &dm, "disk", &rg) == BN_OK);
        CHECK(rg.negative_fraction[0] == 0 && rg.negative_fraction[1] == 0 && rg.negative_fraction[2] == 0);
        CHECK(min3(rg.min_value) >= 0);
    }
    // Irradiance target: order 3 of a directional light rings (-19/480 above), the window fixes it.
    sh_coeffs_zero(&e, 3);
    for (int k = 0; k < 9; k++)
        for (int ch = 0; ch < 3; ch++) e.c[k][ch] = y[k];
    sh_window chosen;
    sh_auto_window_info info;
    CHECK(sh_window_auto(&e, SH_WINDOW_SLOAN, true, &chosen, &info) && info.min_value >= 0 && chosen.param > 0);
    CHECK(windowed_min_of(&e, SH_WINDOW_SLOAN, chosen.param * 0.999, true) < 0);
    // Nothing to do for a non-negative expansion; impossible when L00 < 0.
    sh_coeffs pos;
    sh_coeffs_zero(&pos, 4);
    for (int ch = 0; ch < 3; ch++) pos.c[0][ch] = 1, pos.c[2][ch] = 0.3, pos.c[6][ch] = 0.1;
    CHECK(sh_window_auto(&pos, SH_WINDOW_SLOAN, false, &chosen, &info) && chosen.param == 0);
    CHECK(sh_window_auto(&pos, SH_WINDOW_HANN, false, &chosen, &info) && isinf(chosen.param));
    sh_coeffs neg = pos;
    neg.c[0][1] = -1;
    CHECK(!sh_window_auto(&neg, SH_WINDOW_SLOAN, false, &chosen, &info));
    CHECK(!sh_window_auto(&neg, SH_WINDOW_LANCZOS, false, &chosen, &info));

    // Ringing figures, unwindowed disk: recompute the negative fraction and the L2 error independently from a
    // reconstructed image (float pixels, so 1e-5).
    sh_ringing rg;
    CHECK(sh_ringing_latlong(&c, &dm, "disk", &rg) == BN_OK);
    image rec;
    BN_CHECK(image_alloc(&rec, dm.width, dm.height, "rec") == BN_OK);
    sh_reconstruct_latlong(&c, false, &rec);
    for (int ch = 0; ch < 3; ch++) {
        double neg_s = 0, abs_s = 0, e2 = 0, r2 = 0;
        for (uint32_t j = 0; j < rec.height; j++) {
            double om = sh_latlong_solid_angle_sr(rec.width, rec.height, j);
            for (uint32_t i = 0; i < rec.width; i++) {
                double fh = image_at(&rec, i, j)[ch], f0 = image_at(&dm, i, j)[ch];
                neg_s += om * fmax(-fh, 0), abs_s += om * fabs(fh), e2 += om * (fh - f0) * (fh - f0), r2 += om * f0 * f0;
            }
        }
        CHECK_REL(rg.negative_fraction[ch], neg_s / abs_s, 1e-5, 0);
        CHECK_REL(rg.l2_error[ch], sqrt(e2 / r2), 1e-5, 0);
        CHECK(rg.min_value[ch] < 0);
    }
    printf("ringing, disk order 10 unwindowed: min %.3g, negative fraction %.3g, L2 error %.3g (R)\n", rg.min_value[0],
           rg.negative_fraction[0], rg.l2_error[0]);
    image_free(&rec);
    // Exact expansion of a constant against its map: min = v, nothing negative, L2 error ~ 0; zero coefficients: 1.
    const double v[3] = {0.5, 1, 2};
    image cm = make_map(64, 32, fn_const, (void *)v);
    sh_coeffs cc;
    sh_coeffs_zero(&cc, 5);
    for (int ch = 0; ch < 3; ch++) cc.c[0][ch] = sqrt(4 * M_PI) * v[ch];
    CHECK(sh_ringing_latlong(&cc, &cm, "const", &rg) == BN_OK);
    for (int ch = 0; ch < 3; ch++) {
        CHECK_NEAR(rg.min_value[ch], v[ch], 1e-12);
        CHECK(rg.negative_fraction[ch] == 0);
        CHECK(rg.l2_error[ch] < 1e-12);
    }
    sh_coeffs_zero(&cc, 5);
    CHECK(sh_ringing_latlong(&cc, &cm, "const", &rg) == BN_OK);
    CHECK_NEAR(rg.l2_error[1], 1.0, 1e-15);
    image_free(&cm);
    image_free(&dm);

    // Reconstruction: texel centres carry the expansion; re-projection returns it within the rule's error.
    sh_coeffs b, rb;
    rnd_coeffs(&b, 5);
    image r1;
    BN_CHECK(image_alloc(&r1, 256, 128, "rec") == BN_OK);
    sh_reconstruct_latlong(&b, false, &r1);
    double dd[3], vv[3];
    envmap_dir_d((17 + 0.5) / 256, (99 + 0.5) / 128, dd);
    sh_eval_sum_d(&b, dd, vv);
    CHECK_REL(image_at(&r1, 17, 99)[2], vv[2], 1e-6, 1e-7);
    CHECK(image_at(&r1, 17, 99)[3] == 1.0f);
    CHECK(sh_project_latlong_d(5, &r1, "rec", &rb) == BN_OK);
    double sc = 0;
    for (int k = 0; k < 25; k++) sc = fmax(sc, fabs(b.c[k][0]) + fabs(b.c[k][1]) + fabs(b.c[k][2]));
    CHECK(max_abs_diff(&b, &rb) < 25 * sc * centre_rule_tol(5, 128), "%.3g", max_abs_diff(&b, &rb));
    image_free(&r1);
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
    test_rotation();
    test_windows();
    test_float_projection();
    return check_report();
}
