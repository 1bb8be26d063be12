// Zonal harmonics through basis.h (zh.h has the method). Projection: the order-L SH quadrature of sh.c, then the fit.
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/lsq.h"
#include "basis/zh.h"
#include "sh/sh.h"

#define ZH_CANDIDATES 256

static void fibonacci_dir(uint32_t i, uint32_t n, double d[3])
{
    double z = 1 - (2.0 * i + 1) / n, r = sqrt(fmax(0, 1 - z * z)), phi = i * M_PI * (3 - sqrt(5.0));
    d[0] = r * cos(phi), d[1] = z, d[2] = r * sin(phi);
}

// Residual of the best weights for `axes` (n of them); weights (n x L x channels: [i][l][ch]) when not NULL.
static double zh_residual(int order, uint32_t n, const double (*axes)[3], const double *sh, int channels, double *weights)
{
    double ys[64][SH_MAX_COEFFS];
    for (uint32_t i = 0; i < n; i++) sh_eval_d(order, axes[i], ys[i]);
    double a[(2 * SH_MAX_ORDER - 1) * 64], rhs[2 * SH_MAX_ORDER - 1], g[64], res = 0;
    for (int l = 0; l < order; l++) {
        int m = 2 * l + 1;
        double s = sqrt(4 * M_PI / m);
        for (int r = 0; r < m; r++)
            for (uint32_t i = 0; i < n; i++) a[r * n + i] = s * ys[i][l * l + r];
        for (int ch = 0; ch < channels; ch++) {
            for (int r = 0; r < m; r++) rhs[r] = sh[(size_t)(l * l + r) * channels + ch];
            lsq_solve(a, m, (int)n, rhs, g);
            for (int r = 0; r < m; r++) {
                double v = -rhs[r];
                for (uint32_t i = 0; i < n; i++) v += a[r * n + i] * g[i];
                res += v * v;
            }
            if (weights)
                for (uint32_t i = 0; i < n; i++) weights[((size_t)i * order + l) * channels + ch] = g[i];
        }
    }
    return res;
}

static void normalize3(double d[3])
{
    double s = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    d[0] /= s, d[1] /= s, d[2] /= s;
}

// Coordinate descent on lobe k's axis; returns the residual.
static double refine_axis(int order, uint32_t n, double (*axes)[3], uint32_t k, const double *sh, int channels, double res)
{
    for (double step = 0.2; step > 0.01; step *= 0.5) {
        double *a = axes[k], t1[3], t2[3];
        double up[3] = {fabs(a[1]) < 0.9 ? 0 : 1, fabs(a[1]) < 0.9 ? 1 : 0, 0};
        t1[0] = up[1] * a[2] - up[2] * a[1], t1[1] = up[2] * a[0] - up[0] * a[2], t1[2] = up[0] * a[1] - up[1] * a[0];
        normalize3(t1);
        t2[0] = a[1] * t1[2] - a[2] * t1[1], t2[1] = a[2] * t1[0] - a[0] * t1[2], t2[2] = a[0] * t1[1] - a[1] * t1[0];
        for (int move = 0; move < 4; move++) {
            const double *t = move < 2 ? t1 : t2;
            double sg = move % 2 ? -step : step, keep[3] = {a[0], a[1], a[2]};
            for (int c = 0; c < 3; c++) a[c] = keep[c] + sg * t[c];
            normalize3(a);
            double r = zh_residual(order, n, (const double(*)[3])axes, sh, channels, NULL);
            if (r < res) res = r;
            else memcpy(a, keep, sizeof keep);
        }
    }
    return res;
}

// coeffs (the layout of zh.h) from the axes and the weights [i][l][ch].
static void pack(int order, uint32_t lobes, const double (*axes)[3], const double *w, int channels, double *coeffs)
{
    uint32_t per = 3 + (uint32_t)order;
    for (uint32_t i = 0; i < lobes; i++)
        for (int ch = 0; ch < channels; ch++) {
            for (int c = 0; c < 3; c++) coeffs[((size_t)i * per + c) * channels + ch] = axes[i][c];
            for (int l = 0; l < order; l++)
                coeffs[((size_t)i * per + 3 + l) * channels + ch] = w[((size_t)i * order + l) * channels + ch];
        }
}

double zh_fit_sh_dense(int order, uint32_t lobes, const double *sh, int channels, double *coeffs)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER && lobes >= 1 && lobes <= BASIS_ZH_MAX_LOBES);
    double axes[BASIS_ZH_MAX_LOBES][3], cand[ZH_CANDIDATES][3], res = 0;
    for (uint32_t c = 0; c < ZH_CANDIDATES; c++) fibonacci_dir(c, ZH_CANDIDATES, cand[c]);
    for (uint32_t n = 1; n <= lobes; n++) {
        double best = INFINITY;
        uint32_t bc = 0;
        for (uint32_t c = 0; c < ZH_CANDIDATES; c++) {
            memcpy(axes[n - 1], cand[c], sizeof cand[c]);
            double r = zh_residual(order, n, (const double(*)[3])axes, sh, channels, NULL);
            if (r < best) best = r, bc = c;
        }
        memcpy(axes[n - 1], cand[bc], sizeof cand[bc]);
        res = best;
        for (int round = 0; round < 2; round++)
            for (uint32_t k = 0; k < n; k++) res = refine_axis(order, n, axes, k, sh, channels, res);
    }
    double *w = bn_xcalloc((size_t)lobes * order * channels, sizeof *w);
    res = zh_residual(order, lobes, (const double(*)[3])axes, sh, channels, w);
    pack(order, lobes, (const double(*)[3])axes, w, channels, coeffs);
    free(w);
    return res;
}

// ---- the search of zh_fit_sh: screened candidates, then Levenberg-Marquardt on the sphere ----------------------

#define ZH_SCREEN 8          // candidates the cheap score keeps for the full refit
#define ZH_STARTS 2          // of those, the best refitted ones that Levenberg-Marquardt starts from (the better kept)
#define ZH_LM_ITERATIONS 12  // Levenberg-Marquardt steps per start at most
#define ZH_LM_TOL 1e-6       // it stops when a step gains less than this share of the residual (5e-7 of the L2 error)
#define ZH_MAX_BAND (2 * SH_MAX_ORDER - 1)

static double g_cand_dir[ZH_CANDIDATES][3], g_cand_y[ZH_CANDIDATES][SH_MAX_COEFFS];
static pthread_once_t g_cand_once = PTHREAD_ONCE_INIT;

// The candidates' SH values at SH_MAX_ORDER: a lower order's are the prefix (the recurrence does not depend on L).
static void candidates_build(void)
{
    for (uint32_t c = 0; c < ZH_CANDIDATES; c++) {
        fibonacci_dir(c, ZH_CANDIDATES, g_cand_dir[c]);
        sh_eval_d(SH_MAX_ORDER, g_cand_dir[c], g_cand_y[c]);
    }
}

// zh.h. The forward-mode derivative of sh_eval_d's recurrence (N_l^m depends on z only; C_m, S_m on x, y).
void zh_sh_gradient(int order, const double dir[3], double *y, double (*gy)[3])
{
    const sh_recurrence_table *t = sh_table();
    double x = dir[0], yy = dir[1], z = dir[2], c = 1, s = 0, dc[3] = {0, 0, 0}, ds[3] = {0, 0, 0};
    for (int m = 0; m < order; m++) {
        if (m > 0) {
            double dcn[3], dsn[3];
            for (int k = 0; k < 3; k++) dcn[k] = x * dc[k] - yy * ds[k], dsn[k] = x * ds[k] + yy * dc[k];
            dcn[0] += c, dcn[1] -= s, dsn[0] += s, dsn[1] += c;
            double cn = x * c - yy * s;
            s = x * s + yy * c, c = cn;
            memcpy(dc, dcn, sizeof dc), memcpy(ds, dsn, sizeof ds);
        }
        double p2 = 0, p1 = t->nmm[m], dp2 = 0, dp1 = 0; // N_{l-2}^m, N_{l-1}^m and their z derivatives
        for (int l = m; l < order; l++) {
            double p = p1, dp = dp1;
            if (l > m) {
                p = t->a[l][m] * (z * p1 - t->b[l][m] * p2);
                dp = t->a[l][m] * (p1 + z * dp1 - t->b[l][m] * dp2);
                p2 = p1, dp2 = dp1, p1 = p, dp1 = dp;
            }
            int i = sh_index(l, m), j = sh_index(l, -m);
            if (m == 0) {
                y[i] = p, gy[i][0] = gy[i][1] = 0, gy[i][2] = dp;
                continue;
            }
            y[i] = p * c, y[j] = p * s;
            for (int k = 0; k < 3; k++) gy[i][k] = p * dc[k], gy[j][k] = p * ds[k];
            gy[i][2] += dp * c, gy[j][2] += dp * s;
        }
    }
}

// Band weights g (n x ch, [i][c]) for every channel of rhs (m x ch) against a (m x n): lsq_solve's rules (normal
// equations when n <= m, minimum norm when n > m, the ridge 1e-13 trace / k, x100 per retry, on a singular Gram),
// the Gram formed once for the channels.
static void band_solve(const double *a, int m, int n, const double *rhs, int ch, double *g)
{
    int k = n <= m ? n : m;
    double gram[ZH_MAX_BAND * ZH_MAX_BAND], f[ZH_MAX_BAND * ZH_MAX_BAND], b[ZH_MAX_BAND], tr = 0;
    for (int i = 0; i < k; i++)
        for (int j = 0; j <= i; j++) {
            double v = 0;
            if (n <= m)
                for (int r = 0; r < m; r++) v += a[r * n + i] * a[r * n + j];
            else
                for (int q = 0; q < n; q++) v += a[i * n + q] * a[j * n + q];
            gram[i * k + j] = gram[j * k + i] = v;
        }
    for (int i = 0; i < k; i++) tr += gram[i * k + i];
    for (int c = 0; c < ch; c++) {
        double ridge = 0;
        for (int attempt = 0; attempt < 9; attempt++) {
            memcpy(f, gram, sizeof *f * k * k);
            for (int i = 0; i < k; i++) {
                f[i * k + i] += ridge, b[i] = 0;
                if (n <= m)
                    for (int r = 0; r < m; r++) b[i] += a[r * n + i] * rhs[r * ch + c];
                else
                    b[i] = rhs[i * ch + c];
            }
            if (lsq_cholesky_solve(f, k, b)) break;
            ridge = ridge > 0 ? ridge * 100 : 1e-13 * (tr > 0 ? tr : 1) / k;
        }
        for (int q = 0; q < n; q++) {
            double v = 0;
            if (n <= m) v = b[q];
            else
                for (int r = 0; r < m; r++) v += a[r * n + q] * b[r];
            g[q * ch + c] = v;
        }
    }
}

// The refit for fixed axes: |f - fit|^2; the weights [i][l][ch] and the residual f - fit (sh's layout) when not NULL.
static double refit(int order, uint32_t n, const double (*axes)[3], const double *sh, int ch, double *w, double *resid)
{
    double ys[BASIS_ZH_MAX_LOBES][SH_MAX_COEFFS], a[ZH_MAX_BAND * BASIS_ZH_MAX_LOBES], rhs[ZH_MAX_BAND * BASIS_MAX_CHANNELS];
    double g[BASIS_ZH_MAX_LOBES * BASIS_MAX_CHANNELS], res = 0;
    for (uint32_t i = 0; i < n; i++) sh_eval_d(order, axes[i], ys[i]);
    for (int l = 0; l < order; l++) {
        int m = 2 * l + 1;
        double s = sqrt(4 * M_PI / m);
        for (int r = 0; r < m; r++) {
            for (uint32_t i = 0; i < n; i++) a[r * n + i] = s * ys[i][l * l + r];
            for (int c = 0; c < ch; c++) rhs[r * ch + c] = sh[(size_t)(l * l + r) * ch + c];
        }
        band_solve(a, m, (int)n, rhs, ch, g);
        for (int r = 0; r < m; r++)
            for (int c = 0; c < ch; c++) {
                double v = rhs[r * ch + c];
                for (uint32_t i = 0; i < n; i++) v -= a[r * n + i] * g[i * ch + c];
                res += v * v;
                if (resid) resid[(size_t)(l * l + r) * ch + c] = v;
            }
        if (w)
            for (uint32_t i = 0; i < n; i++)
                for (int c = 0; c < ch; c++) w[((size_t)i * order + l) * ch + c] = g[i * ch + c];
    }
    return res;
}

// The ZH_SCREEN candidates whose lobe, added with its own best weights to the others held fixed, removes the most of
// the residual r: sum_l 4pi/(2l+1) sum_ch (r_l . Y_l(c))^2 (|sqrt(4pi/(2l+1)) Y_l(c)| = 1). Ties: the lower index.
static int screen(int order, const double *r, int ch, uint32_t top[ZH_SCREEN])
{
    double score[ZH_SCREEN];
    int kept = 0;
    for (uint32_t c = 0; c < ZH_CANDIDATES; c++) {
        double sc = 0;
        for (int l = 0; l < order; l++)
            for (int k = 0; k < ch; k++) {
                double d = 0;
                for (int q = l * l; q < (l + 1) * (l + 1); q++) d += r[q * ch + k] * g_cand_y[c][q];
                sc += 4 * M_PI / (2 * l + 1) * d * d;
            }
        int at = kept;
        while (at > 0 && score[at - 1] < sc) at--;
        if (at >= ZH_SCREEN) continue;
        for (int q = (kept < ZH_SCREEN ? kept : ZH_SCREEN - 1); q > at; q--) score[q] = score[q - 1], top[q] = top[q - 1];
        score[at] = sc, top[at] = c;
        if (kept < ZH_SCREEN) kept++;
    }
    return kept;
}

static void tangents(const double a[3], double t1[3], double t2[3])
{
    double up[3] = {fabs(a[1]) < 0.9 ? 0 : 1, fabs(a[1]) < 0.9 ? 1 : 0, 0};
    t1[0] = up[1] * a[2] - up[2] * a[1], t1[1] = up[2] * a[0] - up[0] * a[2], t1[2] = up[0] * a[1] - up[1] * a[0];
    normalize3(t1);
    t2[0] = a[1] * t1[2] - a[2] * t1[1], t2[1] = a[2] * t1[0] - a[0] * t1[2], t2[2] = a[0] * t1[1] - a[1] * t1[0];
}

// The Jacobian of the variable-projection residual r(axes) = P_perp(A) f in Kaufman's form (1975), J = -P_perp
// (dA/dtheta) g, per band; its gradient J^T r is exact (A^T r = 0). theta: two tangent angles per axis (t1, t2).
// J: rows L^2 ch (sh's layout), columns 2n.
static void jacobian(int order, uint32_t n, const double (*axes)[3], const double (*tan)[2][3], const double *w, int ch, double *jac)
{
    double ys[BASIS_ZH_MAX_LOBES][SH_MAX_COEFFS], gy[SH_MAX_COEFFS][3], q[ZH_MAX_BAND][ZH_MAX_BAND], v[ZH_MAX_BAND];
    uint32_t cols = 2 * n;
    double(*d)[2][SH_MAX_COEFFS] = bn_xcalloc(n, sizeof *d);
    for (uint32_t i = 0; i < n; i++) {
        zh_sh_gradient(order, axes[i], ys[i], gy);
        for (int k = 0; k < 2; k++)
            for (int c = 0; c < order * order; c++) d[i][k][c] = gy[c][0] * tan[i][k][0] + gy[c][1] * tan[i][k][1] + gy[c][2] * tan[i][k][2];
    }
    for (int l = 0; l < order; l++) {
        int m = 2 * l + 1, rank = 0;
        double s = sqrt(4 * M_PI / m);
        for (uint32_t i = 0; i < n && rank < m; i++) { // an orthonormal basis of the span of band l's columns (MGS, twice)
            double u[ZH_MAX_BAND], u0 = 0, un = 0;
            for (int r = 0; r < m; r++) u[r] = s * ys[i][l * l + r], u0 += u[r] * u[r];
            for (int pass = 0; pass < 2; pass++)
                for (int k = 0; k < rank; k++) {
                    double dot = 0;
                    for (int r = 0; r < m; r++) dot += q[k][r] * u[r];
                    for (int r = 0; r < m; r++) u[r] -= dot * q[k][r];
                }
            for (int r = 0; r < m; r++) un += u[r] * u[r];
            if (un <= 1e-20 * u0) continue;
            for (int r = 0; r < m; r++) q[rank][r] = u[r] / sqrt(un);
            rank++;
        }
        for (uint32_t p = 0; p < cols; p++)
            for (int c = 0; c < ch; c++) {
                uint32_t i = p / 2;
                double g = w[((size_t)i * order + l) * ch + c];
                for (int r = 0; r < m; r++) v[r] = s * d[i][p % 2][l * l + r] * g;
                for (int k = 0; k < rank; k++) {
                    double dot = 0;
                    for (int r = 0; r < m; r++) dot += q[k][r] * v[r];
                    for (int r = 0; r < m; r++) v[r] -= dot * q[k][r];
                }
                for (int r = 0; r < m; r++) jac[((size_t)(l * l + r) * ch + c) * cols + p] = -v[r];
            }
    }
    free(d);
}

// Levenberg-Marquardt on the n axes (Marquardt's scaling by diag(J^T J)); a step is kept only when the refitted
// residual falls, so res never grows. Stops after ZH_LM_ITERATIONS steps, when no damping finds a smaller residual,
// or when a step gains less than 1e-10 of it.
static double lm_refine(int order, uint32_t n, double (*axes)[3], const double *sh, int ch, double res)
{
    double floor = 0;
    for (int q = 0; q < order * order * ch; q++) floor += sh[q] * sh[q];
    floor *= 1e-26;
    uint32_t cols = 2 * n, rows = (uint32_t)(order * order * ch);
    double *jac = bn_xcalloc((size_t)rows * cols, sizeof *jac), *h = bn_xcalloc((size_t)cols * cols, sizeof *h);
    double *f = bn_xcalloc((size_t)cols * cols, sizeof *f), *grad = bn_xcalloc(cols, sizeof *grad), *step = bn_xcalloc(cols, sizeof *step);
    double w[BASIS_ZH_MAX_LOBES * SH_MAX_ORDER * BASIS_MAX_CHANNELS], r[SH_MAX_COEFFS * BASIS_MAX_CHANNELS];
    double tan[BASIS_ZH_MAX_LOBES][2][3], trial[BASIS_ZH_MAX_LOBES][3], lambda = 1e-3;
    for (int it = 0; it < ZH_LM_ITERATIONS && res > floor; it++) {
        refit(order, n, (const double(*)[3])axes, sh, ch, w, r);
        for (uint32_t i = 0; i < n; i++) tangents(axes[i], tan[i][0], tan[i][1]);
        jacobian(order, n, (const double(*)[3])axes, (const double(*)[2][3])tan, w, ch, jac);
        double tr = 0;
        for (uint32_t p = 0; p < cols; p++) {
            grad[p] = 0;
            for (uint32_t q = 0; q < rows; q++) grad[p] += jac[q * cols + p] * r[q];
            for (uint32_t p2 = 0; p2 <= p; p2++) {
                double v = 0;
                for (uint32_t q = 0; q < rows; q++) v += jac[q * cols + p] * jac[q * cols + p2];
                h[p * cols + p2] = h[p2 * cols + p] = v;
            }
            tr += h[p * cols + p];
        }
        if (!(tr > 0)) break;
        double before = res;
        for (int attempt = 0; attempt < 8; attempt++, lambda *= 10) {
            memcpy(f, h, sizeof *f * cols * cols);
            for (uint32_t p = 0; p < cols; p++) f[p * cols + p] += lambda * h[p * cols + p] + 1e-12 * tr / cols, step[p] = -grad[p];
            if (!lsq_cholesky_solve(f, (int)cols, step)) continue;
            for (uint32_t i = 0; i < n; i++) {
                for (int c = 0; c < 3; c++) trial[i][c] = axes[i][c] + step[2 * i] * tan[i][0][c] + step[2 * i + 1] * tan[i][1][c];
                normalize3(trial[i]);
            }
            double rt = refit(order, n, (const double(*)[3])trial, sh, ch, NULL, NULL);
            if (rt < res) {
                res = rt, lambda = fmax(lambda * 0.1, 1e-9);
                memcpy(axes, trial, sizeof *trial * n);
                break;
            }
        }
        if (!(res < before) || before - res <= ZH_LM_TOL * before) break;
    }
    free(jac), free(h), free(f), free(grad), free(step);
    return res;
}

double zh_fit_sh(int order, uint32_t lobes, const double *sh, int channels, double *coeffs)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER && lobes >= 1 && lobes <= BASIS_ZH_MAX_LOBES && channels >= 1 &&
             channels <= BASIS_MAX_CHANNELS);
    pthread_once(&g_cand_once, candidates_build);
    double axes[BASIS_ZH_MAX_LOBES][3], r[SH_MAX_COEFFS * BASIS_MAX_CHANNELS];
    memcpy(r, sh, sizeof *r * order * order * channels);
    for (uint32_t n = 1; n <= lobes; n++) {
        uint32_t top[ZH_SCREEN];
        int kept = screen(order, r, channels, top);
        double rr[ZH_SCREEN], best = INFINITY, start[BASIS_ZH_MAX_LOBES][3];
        int order_of[ZH_SCREEN];
        for (int k = 0; k < kept; k++) { // refit, then the ZH_STARTS best by insertion (ties: the better screen rank)
            memcpy(axes[n - 1], g_cand_dir[top[k]], sizeof axes[0]);
            rr[k] = refit(order, n, (const double(*)[3])axes, sh, channels, NULL, NULL);
            int at = k;
            while (at > 0 && rr[order_of[at - 1]] > rr[k]) order_of[at] = order_of[at - 1], at--;
            order_of[at] = k;
        }
        memcpy(start, axes, sizeof *start * (n - 1));
        for (int s = 0; s < ZH_STARTS && s < kept; s++) {
            double trial[BASIS_ZH_MAX_LOBES][3];
            memcpy(trial, start, sizeof *start * (n - 1));
            memcpy(trial[n - 1], g_cand_dir[top[order_of[s]]], sizeof trial[0]);
            double res = lm_refine(order, n, trial, sh, channels, rr[order_of[s]]);
            if (res < best) best = res, memcpy(axes, trial, sizeof *trial * n);
        }
        refit(order, n, (const double(*)[3])axes, sh, channels, NULL, r);
    }
    double w[BASIS_ZH_MAX_LOBES * SH_MAX_ORDER * BASIS_MAX_CHANNELS];
    double res = refit(order, lobes, (const double(*)[3])axes, sh, channels, w, NULL);
    pack(order, lobes, (const double(*)[3])axes, w, channels, coeffs);
    return res;
}

void zh_to_sh(int order, uint32_t lobes, const double *coeffs, int channels, double *sh)
{
    uint32_t per = 3 + (uint32_t)order;
    double y[SH_MAX_COEFFS];
    memset(sh, 0, sizeof *sh * (size_t)order * order * channels);
    for (uint32_t i = 0; i < lobes; i++) {
        double a[3];
        for (int c = 0; c < 3; c++) a[c] = coeffs[((size_t)i * per + c) * channels];
        sh_eval_d(order, a, y);
        for (int l = 0; l < order; l++) {
            double s = sqrt(4 * M_PI / (2 * l + 1));
            for (int ch = 0; ch < channels; ch++) {
                double g = coeffs[((size_t)i * per + 3 + l) * channels + ch] * s;
                for (int m = 0; m < 2 * l + 1; m++) sh[(size_t)(l * l + m) * channels + ch] += g * y[l * l + m];
            }
        }
    }
}

static bn_result zh_init(basis *b)
{
    int order = b->desc.sh_order;
    uint32_t n = b->desc.terms;
    if (order < 1 || order > SH_MAX_ORDER) {
        log_error("%s: ZH order %d is out of range (1..%d)", b->desc.what, order, SH_MAX_ORDER);
        return BN_EINPUT;
    }
    if (n < 1 || n > BASIS_ZH_MAX_LOBES) {
        log_error("%s: %u ZH lobes is out of range (1..%u)", b->desc.what, n, BASIS_ZH_MAX_LOBES);
        return BN_EINPUT;
    }
    b->coeff_count = n * (3 + (uint32_t)order);
    b->support_sr = bn_xcalloc(b->coeff_count, sizeof *b->support_sr);
    b->linear_order = bn_xcalloc(b->coeff_count, sizeof *b->linear_order);
    for (uint32_t i = 0; i < b->coeff_count; i++) b->support_sr[i] = 4 * M_PI, b->linear_order[i] = i;
    return BN_OK;
}

static void zh_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs)
{
    int order = b->desc.sh_order;
    double sh[SH_MAX_COEFFS * BASIS_MAX_CHANNELS];
    basis shb = *b; // the SH quadrature of sh.c on the same cube
    shb.ops = &basis_sh_ops, shb.coeff_count = (uint32_t)sh_count(order), shb.desc.kind = BASIS_SH;
    basis_sh_ops.project(&shb, role, field, channels, sh);
    zh_fit_sh(order, b->desc.terms, sh, channels, coeffs);
}

static void zh_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out)
{
    int order = b->desc.sh_order;
    uint32_t per = 3 + (uint32_t)order;
    for (int ch = 0; ch < channels; ch++) out[ch] = 0;
    for (uint32_t i = 0; i < b->desc.terms; i++) {
        const double *a = coeffs + (size_t)i * per * channels;
        double x = a[0] * dir[0] + a[channels] * dir[1] + a[2 * channels] * dir[2], p0 = 1, p1 = x;
        for (int l = 0; l < order; l++) {
            double pl = l == 0 ? p0 : p1;
            if (l >= 2) { // P_l = ((2l-1) x P_{l-1} - (l-1) P_{l-2}) / l
                pl = ((2 * l - 1) * x * p1 - (l - 1) * p0) / l;
                p0 = p1, p1 = pl;
            }
            double s = sqrt((2 * l + 1) / (4 * M_PI)) * pl;
            for (int ch = 0; ch < channels; ch++) out[ch] += s * a[(3 + l) * channels + ch];
        }
    }
}

static void zh_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field)
{
    (void)role;
    double d[3];
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        zh_eval(b, coeffs, channels, d, field + (size_t)t * channels);
    }
}

static void zh_dot(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
                   double *out)
{
    int order = b->desc.sh_order, n = sh_count(order);
    double sl[SH_MAX_COEFFS * BASIS_MAX_CHANNELS], st[SH_MAX_COEFFS * BASIS_MAX_CHANNELS];
    zh_to_sh(order, b->desc.terms, light, channels, sl);
    zh_to_sh(order, b->desc.terms, transport, transport_channels, st);
    for (int ch = 0; ch < channels; ch++) {
        int tc = transport_channels == 1 ? 0 : ch;
        double acc = 0;
        for (int k = 0; k < n; k++) acc += sl[k * channels + ch] * st[k * transport_channels + tc];
        out[ch] = acc;
    }
}

static void zh_rotate(const basis *b, const double R[3][3], const double *in, int channels, double *out)
{
    uint32_t per = 3 + (uint32_t)b->desc.sh_order;
    memcpy(out, in, sizeof *out * b->coeff_count * channels);
    for (uint32_t i = 0; i < b->desc.terms; i++)
        for (int ch = 0; ch < channels; ch++) {
            const double *a = in + (size_t)i * per * channels + ch;
            for (int r = 0; r < 3; r++)
                out[((size_t)i * per + r) * channels + ch] = R[r][0] * a[0] + R[r][1] * a[channels] + R[r][2] * a[2 * channels];
        }
}

const basis_ops basis_zh_ops = {
    .name = "zh",
    .init = zh_init,
    .project = zh_project,
    .reconstruct = zh_reconstruct,
    .rotate = zh_rotate,
    .eval = zh_eval,
    .dot = zh_dot,
    .orthonormal = false,
    .selectable = false,
};
