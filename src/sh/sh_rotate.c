// Rotation of real SH coefficients by the Ivanic-Ruedenberg recurrence.
//
// J. Ivanic, K. Ruedenberg, "Rotation Matrices for Real Spherical Harmonics. Direct Determination by
// Recursion", J. Phys. Chem. 100 (1996) 6342-6347, Tables 1 and 2, with the additions/corrections of
// J. Phys. Chem. A 102 (1998) 9099-9100, and the remaining fix for V when m < 0 (the 1998 text still reads
// P(1-d) + P sqrt(1-d); it must be P(1-d) + P sqrt(1+d), the mirror of the m > 0 case) as documented in
// google/spherical-harmonics (Rotation::Create / V()) and jan-van-bergen's notes.
//
// Ivanic & Ruedenberg's real harmonics carry no Condon-Shortley phase, which is this project's convention, so
// band 1 is the rotation matrix itself with rows/columns permuted into (y, z, x) order and no sign changes
// (google/spherical-harmonics negates some entries because its basis has the (-1)^m phase):
//   Y_1(w) = k (y, z, x)^T = k P w  =>  Y_1(R w) = P R P^T Y_1(w), i.e. D_1[m][n] = R[p(m)][p(n)], p = (y, z, x).
// Bands l >= 2 follow from D_1 and D_{l-1}:
//   D_l[m][n] = u U + v V + w W, with u, v, w of ComputeUVWCoeff below (Table 1) and U, V, W from the helper
//   P(i, a, b) (Table 2). The result satisfies Y_l(R w) = D_l Y_l(w) for every band (tested against
//   re-projection of the rotated function on an exact quadrature).
#include <math.h>
#include <string.h>

#include "sh/sh.h"

static int band_offset(int l) { return l * (4 * l * l - 1) / 3; }

const double *sh_rotation_band(const sh_rotation *r, int l)
{
    BN_CHECK(l >= 0 && l < r->order);
    return r->m + band_offset(l);
}

// Element (m, n) of band l, centred indices in [-l, l].
static double el(const sh_rotation *r, int l, int m, int n) { return r->m[band_offset(l) + (m + l) * (2 * l + 1) + (n + l)]; }

static double P(const sh_rotation *r, int i, int a, int b, int l)
{
    if (b == l) return el(r, 1, i, 1) * el(r, l - 1, a, l - 1) - el(r, 1, i, -1) * el(r, l - 1, a, -l + 1);
    if (b == -l) return el(r, 1, i, 1) * el(r, l - 1, a, -l + 1) + el(r, 1, i, -1) * el(r, l - 1, a, l - 1);
    return el(r, 1, i, 0) * el(r, l - 1, a, b);
}

static double U(const sh_rotation *r, int m, int n, int l) { return P(r, 0, m, n, l); }

static double V(const sh_rotation *r, int m, int n, int l)
{
    if (m == 0) return P(r, 1, 1, n, l) + P(r, -1, -1, n, l);
    if (m > 0) {
        double d = m == 1 ? 1.0 : 0.0;
        return P(r, 1, m - 1, n, l) * sqrt(1.0 + d) - P(r, -1, -m + 1, n, l) * (1.0 - d);
    }
    double d = m == -1 ? 1.0 : 0.0;
    return P(r, 1, m + 1, n, l) * (1.0 - d) + P(r, -1, -m - 1, n, l) * sqrt(1.0 + d); // corrected (see top)
}

static double W(const sh_rotation *r, int m, int n, int l)
{
    if (m > 0) return P(r, 1, m + 1, n, l) + P(r, -1, -m - 1, n, l);
    return P(r, 1, m - 1, n, l) - P(r, -1, -m + 1, n, l); // m < 0 (w = 0 when m = 0)
}

void sh_rotation_init(sh_rotation *r, int order, const double R[3][3])
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    memset(r, 0, sizeof *r);
    r->order = order;
    r->m[0] = 1.0;
    if (order < 2) return;
    static const int p[3] = {1, 2, 0}; // m = -1, 0, 1 -> y, z, x
    double *d1 = r->m + band_offset(1);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) d1[i * 3 + j] = R[p[i]][p[j]];
    for (int l = 2; l < order; l++) {
        double *dl = r->m + band_offset(l);
        for (int m = -l; m <= l; m++)
            for (int n = -l; n <= l; n++) {
                int am = m < 0 ? -m : m;
                double delta = m == 0 ? 1.0 : 0.0;
                double denom = (n == l || n == -l) ? 2.0 * l * (2.0 * l - 1.0) : (double)(l + n) * (l - n);
                double u = sqrt((l + m) * (l - m) / denom);
                double v = 0.5 * sqrt((1.0 + delta) * (l + am - 1.0) * (l + am) / denom) * (1.0 - 2.0 * delta);
                double w = -0.5 * sqrt((l - am - 1.0) * (l - am) / denom) * (1.0 - delta);
                // Call U, V, W only where their coefficient is non-zero: elsewhere they would index outside band l-1.
                double sum = 0.0;
                if ((l + m) * (l - m) != 0) sum += u * U(r, m, n, l);
                if ((l + am - 1) * (l + am) != 0) sum += v * V(r, m, n, l);
                if (m != 0 && (l - am - 1) * (l - am) != 0) sum += w * W(r, m, n, l);
                dl[(m + l) * (2 * l + 1) + (n + l)] = sum;
            }
    }
}

void sh_rotation_apply(const sh_rotation *r, const sh_coeffs *in, sh_coeffs *out)
{
    BN_CHECK(in->order <= r->order);
    sh_coeffs tmp;
    sh_coeffs_zero(&tmp, in->order);
    for (int l = 0; l < in->order; l++) {
        const double *d = r->m + band_offset(l);
        int n = 2 * l + 1, base = l * l;
        for (int i = 0; i < n; i++)
            for (int ch = 0; ch < 3; ch++) {
                double s = 0.0;
                for (int j = 0; j < n; j++) s += d[i * n + j] * in->c[base + j][ch];
                tmp.c[base + i][ch] = s;
            }
    }
    *out = tmp;
}

void sh_rotation_matrix_euler_deg(double yaw_deg, double pitch_deg, double roll_deg, double R[3][3])
{
    double a = yaw_deg * (M_PI / 180.0), b = pitch_deg * (M_PI / 180.0), g = roll_deg * (M_PI / 180.0);
    double ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b), cg = cos(g), sg = sin(g);
    const double ry[3][3] = {{ca, 0, sa}, {0, 1, 0}, {-sa, 0, ca}};
    const double rx[3][3] = {{1, 0, 0}, {0, cb, -sb}, {0, sb, cb}};
    const double rz[3][3] = {{cg, -sg, 0}, {sg, cg, 0}, {0, 0, 1}};
    double t[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) t[i][j] = rx[i][0] * rz[0][j] + rx[i][1] * rz[1][j] + rx[i][2] * rz[2][j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) R[i][j] = ry[i][0] * t[0][j] + ry[i][1] * t[1][j] + ry[i][2] * t[2][j];
}
