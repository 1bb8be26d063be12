// Dense least squares, NNLS and symmetric eigenvalues for the fitted bases (lsq.h).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/lsq.h"
#include "core/log.h"

bool lsq_cholesky_solve(double *a, int n, double *b)
{
    for (int j = 0; j < n; j++) {
        double d = a[j * n + j];
        for (int k = 0; k < j; k++) d -= a[j * n + k] * a[j * n + k];
        if (!(d > 0)) return false;
        d = sqrt(d);
        a[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = a[i * n + j];
            for (int k = 0; k < j; k++) s -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) { // L y = b
        double s = b[i];
        for (int k = 0; k < i; k++) s -= a[i * n + k] * b[k];
        b[i] = s / a[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) { // L^T x = y
        double s = b[i];
        for (int k = i + 1; k < n; k++) s -= a[k * n + i] * b[k];
        b[i] = s / a[i * n + i];
    }
    return true;
}

// Solves the SPD system g x = r (g: n x n, copied), with the ridge of lsq.h when g is singular.
static void spd_solve_ridge(const double *g, int n, double *r)
{
    double *a = bn_xcalloc((size_t)n * n, sizeof *a), *rb = bn_xcalloc((size_t)n, sizeof *rb);
    memcpy(a, g, sizeof *a * n * n);
    memcpy(rb, r, sizeof *rb * n);
    if (!lsq_cholesky_solve(a, n, rb)) {
        double tr = 0;
        for (int i = 0; i < n; i++) tr += g[i * n + i];
        double ridge = 1e-13 * (tr > 0 ? tr : 1) / n;
        for (int attempt = 0; attempt < 8; attempt++, ridge *= 100) {
            memcpy(a, g, sizeof *a * n * n);
            memcpy(rb, r, sizeof *rb * n);
            for (int i = 0; i < n; i++) a[i * n + i] += ridge;
            if (lsq_cholesky_solve(a, n, rb)) break;
        }
    }
    memcpy(r, rb, sizeof *r * n);
    free(a), free(rb);
}

void lsq_solve(const double *a, int m, int n, const double *b, double *x)
{
    if (n <= m) {
        double *g = bn_xcalloc((size_t)n * n, sizeof *g);
        for (int i = 0; i < n; i++) {
            double s = 0;
            for (int k = 0; k < m; k++) s += a[k * n + i] * b[k];
            x[i] = s;
            for (int j = 0; j <= i; j++) {
                double t = 0;
                for (int k = 0; k < m; k++) t += a[k * n + i] * a[k * n + j];
                g[i * n + j] = g[j * n + i] = t;
            }
        }
        spd_solve_ridge(g, n, x);
        free(g);
        return;
    }
    double *g = bn_xcalloc((size_t)m * m, sizeof *g), *y = bn_xcalloc((size_t)m, sizeof *y);
    for (int i = 0; i < m; i++) {
        y[i] = b[i];
        for (int j = 0; j <= i; j++) {
            double t = 0;
            for (int k = 0; k < n; k++) t += a[i * n + k] * a[j * n + k];
            g[i * m + j] = g[j * m + i] = t;
        }
    }
    spd_solve_ridge(g, m, y);
    for (int k = 0; k < n; k++) {
        double s = 0;
        for (int i = 0; i < m; i++) s += a[i * n + k] * y[i];
        x[k] = s;
    }
    free(g), free(y);
}

// z_P = G_PP^-1 c_P on the passive set (p[0 .. np)); z is n long, zero outside P.
static void passive_solve(const double *g, const double *c, int n, const int *p, int np, double *sub, double *z)
{
    for (int i = 0; i < np; i++) {
        for (int j = 0; j < np; j++) sub[i * np + j] = g[p[i] * n + p[j]];
        z[i] = c[p[i]];
    }
    spd_solve_ridge(sub, np, z);
    // spread back to full length, from the end so that nothing is overwritten before it is read
    double *tmp = sub; // np values are enough; the sub matrix is not needed any more
    for (int i = 0; i < np; i++) tmp[i] = z[i];
    for (int i = 0; i < n; i++) z[i] = 0;
    for (int i = 0; i < np; i++) z[p[i]] = tmp[i];
}

int lsq_nnls_gram(const double *g, const double *c, int n, double tol, double *x)
{
    double cmax = 0;
    for (int i = 0; i < n; i++) cmax = fmax(cmax, fabs(c[i]));
    if (tol <= 0) tol = 1e-12 * (cmax > 0 ? cmax : 1);
    unsigned char *passive = bn_xcalloc((size_t)n, 1), *skip = bn_xcalloc((size_t)n, 1);
    int *p = bn_xcalloc((size_t)n, sizeof *p);
    double *w = bn_xcalloc((size_t)n, sizeof *w), *z = bn_xcalloc((size_t)n, sizeof *z);
    double *sub = bn_xcalloc((size_t)n * n, sizeof *sub);
    for (int i = 0; i < n; i++) x[i] = 0;
    int outer = 0;
    for (; outer < 10 * n; outer++) {
        int best = -1;
        double wmax = tol;
        for (int i = 0; i < n; i++) {
            double s = c[i];
            for (int j = 0; j < n; j++) s -= g[i * n + j] * x[j];
            w[i] = s;
            if (!passive[i] && !skip[i] && s > wmax) wmax = s, best = i;
        }
        if (best < 0) break; // Kuhn-Tucker conditions hold: w <= tol on the active set
        passive[best] = 1;
        for (int inner = 0; inner < 3 * n; inner++) {
            int np = 0;
            for (int i = 0; i < n; i++)
                if (passive[i]) p[np++] = i;
            passive_solve(g, c, n, p, np, sub, z);
            double alpha = 1;
            int blocking = -1;
            for (int k = 0; k < np; k++) {
                int i = p[k];
                if (z[i] <= 0) {
                    double a = x[i] / (x[i] - z[i]);
                    if (blocking < 0 || a < alpha) alpha = a, blocking = i;
                }
            }
            if (blocking < 0) {
                for (int i = 0; i < n; i++) x[i] = z[i];
                memset(skip, 0, (size_t)n);
                break;
            }
            if (inner == 0 && blocking == best && alpha == 0) { // rounding: the new index cannot enter; try another
                passive[best] = 0, skip[best] = 1;
                break;
            }
            // Step to the boundary: the blocking index leaves the passive set (set to zero exactly, so that
            // rounding cannot keep it at a tiny positive value and stall the loop), and so does any other that
            // reached zero.
            for (int i = 0; i < n; i++) {
                if (!passive[i]) continue;
                x[i] += alpha * (z[i] - x[i]);
                if (i == blocking || x[i] <= 0) passive[i] = 0, x[i] = 0;
            }
        }
    }
    free(passive), free(skip), free(p), free(w), free(z), free(sub);
    return outer;
}

void lsq_sym_eigen(const double *a0, int n, double *eig)
{
    double *a = bn_xcalloc((size_t)n * n, sizeof *a);
    memcpy(a, a0, sizeof *a * n * n);
    for (int sweep = 0; sweep < 60; sweep++) {
        double off = 0, diag = 0;
        for (int i = 0; i < n; i++) {
            diag += a[i * n + i] * a[i * n + i];
            for (int j = i + 1; j < n; j++) off += a[i * n + j] * a[i * n + j];
        }
        if (off <= 1e-30 * diag) break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = a[p * n + q];
                if (apq == 0) continue;
                double theta = (a[q * n + q] - a[p * n + p]) / (2 * apq);
                double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
                double cs = 1 / sqrt(t * t + 1), sn = t * cs;
                for (int k = 0; k < n; k++) { // columns p, q
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = cs * akp - sn * akq;
                    a[k * n + q] = sn * akp + cs * akq;
                }
                for (int k = 0; k < n; k++) { // rows p, q
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = cs * apk - sn * aqk;
                    a[q * n + k] = sn * apk + cs * aqk;
                }
            }
    }
    for (int i = 0; i < n; i++) eig[i] = a[i * n + i];
    for (int i = 1; i < n; i++) // insertion sort, ascending
        for (int j = i; j > 0 && eig[j] < eig[j - 1]; j--) {
            double t = eig[j];
            eig[j] = eig[j - 1], eig[j - 1] = t;
        }
    free(a);
}
