// Real SH basis without the Condon-Shortley phase: recurrence (double and float), closed forms, slow reference.
#include <math.h>
#include <pthread.h>
#include <string.h>

#include "sh/sh.h"

void sh_coeffs_zero(sh_coeffs *c, int order)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    memset(c, 0, sizeof *c);
    c->order = order;
}

void sh_coeffs_add(sh_coeffs *acc, const sh_coeffs *c)
{
    BN_CHECK(acc->order == c->order);
    for (int k = 0; k < sh_count(c->order); k++)
        for (int ch = 0; ch < 3; ch++) acc->c[k][ch] += c->c[k][ch];
}

void sh_band_energy(const sh_coeffs *c, double e[SH_MAX_ORDER * 3])
{
    memset(e, 0, sizeof(double) * SH_MAX_ORDER * 3);
    for (int l = 0; l < c->order; l++)
        for (int m = -l; m <= l; m++)
            for (int ch = 0; ch < 3; ch++) e[l * 3 + ch] += c->c[sh_index(l, m)][ch] * c->c[sh_index(l, m)][ch];
}

// ---- recurrence tables ---------------------------------------------------------------------------------------
// Derivation (docs/sh.md): with P_l^m the associated Legendre function without the (-1)^m phase,
// P_l^m(z) = sin^m(theta) Q_l^m(z) with Q_l^m a polynomial, and the standard recurrences
//   Q_m^m = (2m-1)!!,  Q_{m+1}^m = (2m+1) z Q_m^m,  (l-m) Q_l^m = (2l-1) z Q_{l-1}^m - (l+m-1) Q_{l-2}^m.
// Multiplying by K_lm and using K_lm / K_{l-1,m} = sqrt((2l+1)(l-m) / ((2l-1)(l+m))) turns them into
// N_l^m = a_lm (z N_{l-1}^m - b_lm N_{l-2}^m) with the a, b of sh.h; N_m^m / N_{m-1}^{m-1} = sqrt((2m+1)/(2m))
// for m >= 2, and the m = 1 step carries the extra sqrt(2) of the real functions with m != 0.
static sh_recurrence_table g_table;
static pthread_once_t g_table_once = PTHREAD_ONCE_INIT;

static void table_build(void)
{
    sh_recurrence_table *t = &g_table;
    for (int l = 0; l < SH_MAX_ORDER; l++)
        for (int m = 0; m < l; m++) {
            double l2 = (double)l * l, m2 = (double)m * m, lm1 = (double)(l - 1);
            t->a[l][m] = sqrt((4.0 * l2 - 1.0) / (l2 - m2));
            t->b[l][m] = l - 1 > m ? sqrt((lm1 * lm1 - m2) / (4.0 * lm1 * lm1 - 1.0)) : 0.0;
        }
    t->nmm[0] = 0.5 / sqrt(M_PI);
    if (SH_MAX_ORDER > 1) t->nmm[1] = sqrt(3.0 / (4.0 * M_PI));
    for (int m = 2; m < SH_MAX_ORDER; m++) t->nmm[m] = t->nmm[m - 1] * sqrt((2.0 * m + 1.0) / (2.0 * m));
    for (int l = 0; l < SH_MAX_ORDER; l++) {
        for (int m = 0; m < SH_MAX_ORDER; m++) {
            t->a_f[l][m] = (float)t->a[l][m];
            t->b_f[l][m] = (float)t->b[l][m];
        }
        t->nmm_f[l] = (float)t->nmm[l];
    }
}

const sh_recurrence_table *sh_table(void)
{
    pthread_once(&g_table_once, table_build);
    return &g_table;
}

// Loop order (mirrored by sh_eval_f and by the shaders): for m = 0 .. L-1 update (C_m, S_m) from (C_{m-1},
// S_{m-1}), then walk l = m .. L-1 up the recurrence and write Y_{l,m} and Y_{l,-m}.
void sh_eval_d(int order, const double dir[3], double *y)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    const sh_recurrence_table *t = sh_table();
    double x = dir[0], yy = dir[1], z = dir[2];
    double c = 1.0, s = 0.0; // C_m, S_m
    for (int m = 0; m < order; m++) {
        if (m > 0) {
            double cn = x * c - yy * s;
            s = x * s + yy * c;
            c = cn;
        }
        double p2 = 0.0, p1 = t->nmm[m]; // N_{l-2}^m, N_{l-1}^m (start: N_{m-1}^m = 0, N_m^m)
        for (int l = m; l < order; l++) {
            double p = p1;
            if (l > m) {
                p = t->a[l][m] * (z * p1 - t->b[l][m] * p2);
                p2 = p1;
                p1 = p;
            }
            if (m == 0) y[sh_index(l, 0)] = p;
            else {
                y[sh_index(l, m)] = p * c;
                y[sh_index(l, -m)] = p * s;
            }
        }
    }
}

void sh_eval_f(int order, const float dir[3], float *y)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    const sh_recurrence_table *t = sh_table();
    float x = dir[0], yy = dir[1], z = dir[2];
    float c = 1.0f, s = 0.0f;
    for (int m = 0; m < order; m++) {
        if (m > 0) {
            float cn = x * c - yy * s;
            s = x * s + yy * c;
            c = cn;
        }
        float p2 = 0.0f, p1 = t->nmm_f[m];
        for (int l = m; l < order; l++) {
            float p = p1;
            if (l > m) {
                p = t->a_f[l][m] * (z * p1 - t->b_f[l][m] * p2);
                p2 = p1;
                p1 = p;
            }
            if (m == 0) y[sh_index(l, 0)] = p;
            else {
                y[sh_index(l, m)] = p * c;
                y[sh_index(l, -m)] = p * s;
            }
        }
    }
}

// ---- closed forms, l <= 4 (formulas.md 3.1; the same polynomials as google/spherical-harmonics' HardcodedSH*
// without its (-1)^m signs). Constants are written as their exact expressions and folded by the compiler. ----
void sh_eval_closed_d(int order, const double dir[3], double *y)
{
    BN_CHECK(order >= 1 && order <= 5);
    const double x = dir[0], yy = dir[1], z = dir[2], pi = M_PI;
    const double x2 = x * x, y2 = yy * yy, z2 = z * z;
    y[0] = 0.5 * sqrt(1.0 / pi);
    if (order < 2) return;
    const double k1 = sqrt(3.0 / (4.0 * pi));
    y[1] = k1 * yy;
    y[2] = k1 * z;
    y[3] = k1 * x;
    if (order < 3) return;
    y[4] = 0.5 * sqrt(15.0 / pi) * x * yy;
    y[5] = 0.5 * sqrt(15.0 / pi) * yy * z;
    y[6] = 0.25 * sqrt(5.0 / pi) * (3.0 * z2 - 1.0);
    y[7] = 0.5 * sqrt(15.0 / pi) * x * z;
    y[8] = 0.25 * sqrt(15.0 / pi) * (x2 - y2);
    if (order < 4) return;
    y[9] = 0.25 * sqrt(35.0 / (2.0 * pi)) * yy * (3.0 * x2 - y2);
    y[10] = 0.5 * sqrt(105.0 / pi) * x * yy * z;
    y[11] = 0.25 * sqrt(21.0 / (2.0 * pi)) * yy * (5.0 * z2 - 1.0);
    y[12] = 0.25 * sqrt(7.0 / pi) * z * (5.0 * z2 - 3.0);
    y[13] = 0.25 * sqrt(21.0 / (2.0 * pi)) * x * (5.0 * z2 - 1.0);
    y[14] = 0.25 * sqrt(105.0 / pi) * z * (x2 - y2);
    y[15] = 0.25 * sqrt(35.0 / (2.0 * pi)) * x * (x2 - 3.0 * y2);
    if (order < 5) return;
    y[16] = 0.75 * sqrt(35.0 / pi) * x * yy * (x2 - y2);
    y[17] = 0.75 * sqrt(35.0 / (2.0 * pi)) * yy * z * (3.0 * x2 - y2);
    y[18] = 0.75 * sqrt(5.0 / pi) * x * yy * (7.0 * z2 - 1.0);
    y[19] = 0.75 * sqrt(5.0 / (2.0 * pi)) * yy * z * (7.0 * z2 - 3.0);
    y[20] = (3.0 / 16.0) * sqrt(1.0 / pi) * (35.0 * z2 * z2 - 30.0 * z2 + 3.0);
    y[21] = 0.75 * sqrt(5.0 / (2.0 * pi)) * x * z * (7.0 * z2 - 3.0);
    y[22] = (3.0 / 8.0) * sqrt(5.0 / pi) * (x2 - y2) * (7.0 * z2 - 1.0);
    y[23] = 0.75 * sqrt(35.0 / (2.0 * pi)) * x * z * (x2 - 3.0 * y2);
    y[24] = (3.0 / 16.0) * sqrt(35.0 / pi) * (x2 * (x2 - 3.0 * y2) - y2 * (3.0 * x2 - y2));
}

// ---- slow textbook reference -----------------------------------------------------------------------------------
double sh_legendre_d(int l, int m, double x)
{
    BN_CHECK(l >= 0 && m >= 0 && m <= l);
    // P_m^m = (2m-1)!! (1 - x^2)^(m/2) (no (-1)^m), then P_{m+1}^m = x (2m+1) P_m^m, then
    // (l-m) P_l^m = x (2l-1) P_{l-1}^m - (l+m-1) P_{l-2}^m.
    double pmm = 1.0;
    if (m > 0) {
        double df = 1.0;
        for (int k = 2 * m - 1; k > 1; k -= 2) df *= k;
        pmm = df * pow(fmax(0.0, 1.0 - x * x), 0.5 * m);
    }
    if (l == m) return pmm;
    double pmm1 = x * (2 * m + 1) * pmm;
    for (int n = m + 2; n <= l; n++) {
        double pn = (x * (2 * n - 1) * pmm1 - (n + m - 1) * pmm) / (n - m);
        pmm = pmm1;
        pmm1 = pn;
    }
    return pmm1;
}

double sh_legendre_poly_d(int l, double x) { return sh_legendre_d(l, 0, x); }

static double factorial(int n)
{
    double f = 1.0;
    for (int k = 2; k <= n; k++) f *= k;
    return f;
}

double sh_eval_slow_d(int l, int m, const double dir[3])
{
    BN_CHECK(l >= 0 && m >= -l && m <= l);
    int am = m < 0 ? -m : m;
    double z = fmax(-1.0, fmin(1.0, dir[2]));
    double theta = acos(z), phi = atan2(dir[1], dir[0]);
    double k = sqrt((2.0 * l + 1.0) / (4.0 * M_PI) * factorial(l - am) / factorial(l + am));
    double p = sh_legendre_d(l, am, cos(theta));
    if (m > 0) return sqrt(2.0) * k * cos(m * phi) * p;
    if (m < 0) return sqrt(2.0) * k * sin(am * phi) * p;
    return k * p;
}

void sh_eval_sum_d(const sh_coeffs *c, const double dir[3], double rgb[3])
{
    double y[SH_MAX_COEFFS];
    sh_eval_d(c->order, dir, y);
    double r = 0, g = 0, b = 0;
    for (int k = 0; k < sh_count(c->order); k++) {
        r += c->c[k][0] * y[k];
        g += c->c[k][1] * y[k];
        b += c->c[k][2] * y[k];
    }
    rgb[0] = r, rgb[1] = g, rgb[2] = b;
}

// ---- irradiance ------------------------------------------------------------------------------------------------
// Ramamoorthi & Hanrahan 2001, eq. 8-9: the clamped cosine max(cos theta, 0) is zonal, with Legendre coefficients
// A_l = 2pi int_0^1 z P_l(z) dz. A_0 = pi, A_1 = 2pi/3; for odd l > 1 the integrand's odd part vanishes;
// for even l >= 2, A_l = 2pi (-1)^(l/2 - 1) / ((l+2)(l-1)) * l! / (2^l ((l/2)!)^2) (Filament computeTruncatedCosSh).
double sh_cosine_lobe_A(int l)
{
    BN_CHECK(l >= 0);
    if (l == 0) return M_PI;
    if (l == 1) return 2.0 * M_PI / 3.0;
    if (l & 1) return 0.0;
    double h = factorial(l / 2);
    double r = 2.0 * M_PI / ((l + 2.0) * (l - 1.0)) * factorial(l) / (ldexp(1.0, l) * h * h);
    return ((l / 2 - 1) & 1) ? -r : r;
}

void sh_irradiance(const sh_coeffs *in, sh_coeffs *out)
{
    if (out != in) *out = *in;
    for (int l = 0; l < in->order; l++) {
        double a = sh_cosine_lobe_A(l);
        for (int m = -l; m <= l; m++)
            for (int ch = 0; ch < 3; ch++) out->c[sh_index(l, m)][ch] *= a;
    }
}
