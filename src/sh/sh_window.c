// Windows against ringing, the global minimum of an expansion, the automatic window, ringing figures and
// lat-long reconstruction.
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/envmap.h"
#include "sh/sh.h"

const char *sh_window_name(sh_window_kind kind)
{
    switch (kind) {
    case SH_WINDOW_NONE: return "none";
    case SH_WINDOW_HANN: return "hann";
    case SH_WINDOW_LANCZOS: return "lanczos";
    case SH_WINDOW_SLOAN: return "sloan";
    }
    return "?";
}

bool sh_window_parse(const char *s, sh_window *out)
{
    static const sh_window_kind kinds[] = {SH_WINDOW_NONE, SH_WINDOW_HANN, SH_WINDOW_LANCZOS, SH_WINDOW_SLOAN};
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++) {
        const char *name = sh_window_name(kinds[i]);
        size_t n = strlen(name);
        if (strncmp(s, name, n) != 0 || (s[n] != 0 && s[n] != ':')) continue;
        sh_window w = {kinds[i], kinds[i] == SH_WINDOW_SLOAN ? SH_SLOAN_DEFAULT_LAMBDA : 0.0};
        if (s[n] == ':') {
            double v;
            if (kinds[i] == SH_WINDOW_NONE) return false;
            if (kinds[i] == SH_WINDOW_SLOAN ? !parse_float(s + n + 1, 0.0, 1e12, &v) : !parse_float(s + n + 1, 1e-6, 1e12, &v))
                return false;
            w.param = v;
        }
        *out = w;
        return true;
    }
    return false;
}

void sh_window_weights(const sh_window *w, int order, double sigma[SH_MAX_ORDER])
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    double cut = w->param > 0 ? w->param : order; // hann/lanczos cutoff in bands
    for (int l = 0; l < SH_MAX_ORDER; l++) {
        double s = 1.0;
        switch (w->kind) {
        case SH_WINDOW_NONE: break;
        case SH_WINDOW_HANN: s = l < cut ? 0.5 * (1.0 + cos(M_PI * l / cut)) : 0.0; break;
        case SH_WINDOW_LANCZOS: {
            double t = M_PI * l / cut;
            s = t == 0.0 ? 1.0 : l < cut ? sin(t) / t : 0.0;
            break;
        }
        case SH_WINDOW_SLOAN: s = 1.0 / (1.0 + w->param * l * l * (l + 1.0) * (l + 1.0)); break;
        }
        sigma[l] = l < order ? s : 0.0;
    }
}

void sh_window_apply(const sh_window *w, sh_coeffs *c)
{
    double sigma[SH_MAX_ORDER];
    sh_window_weights(w, c->order, sigma);
    for (int l = 0; l < c->order; l++)
        for (int m = -l; m <= l; m++)
            for (int ch = 0; ch < 3; ch++) c->c[sh_index(l, m)][ch] *= sigma[l];
}

// ---- global minimum ----------------------------------------------------------------------------------------
static double eval_channel(const sh_coeffs *c, int ch, const double dir[3])
{
    double y[SH_MAX_COEFFS], s = 0.0;
    sh_eval_d(c->order, dir, y);
    for (int k = 0; k < sh_count(c->order); k++) s += c->c[k][ch] * y[k];
    return s;
}

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= l, v[1] /= l, v[2] /= l;
}

// Point of the sphere at tangent offset (u, v) from p: normalize(p + u t1 + v t2).
static void offset_dir(const double p[3], const double t1[3], const double t2[3], double u, double v, double out[3])
{
    for (int i = 0; i < 3; i++) out[i] = p[i] + u * t1[i] + v * t2[i];
    normalize3(out);
}

static void tangent_frame(const double n[3], double t1[3], double t2[3])
{
    // Duff et al. 2017, "Building an Orthonormal Basis, Revisited"
    double s = copysign(1.0, n[2]), a = -1.0 / (s + n[2]), b = n[0] * n[1] * a;
    t1[0] = 1.0 + s * n[0] * n[0] * a, t1[1] = s * b, t1[2] = -s * n[0];
    t2[0] = b, t2[1] = s + n[1] * n[1] * a, t2[2] = -n[1];
}

// Damped Newton descent on the sphere from p (in/out); returns the value at the final p. Gradient and Hessian
// in the tangent plane by central differences (step h); a step that is not downhill (indefinite Hessian, or
// no decrease) falls back to a gradient step with backtracking. Steps are limited to 0.25 rad.
static double refine_min(const sh_coeffs *c, int ch, double p[3])
{
    const double h = 1e-4;
    double f0 = eval_channel(c, ch, p);
    for (int it = 0; it < 60; it++) {
        double t1[3], t2[3], q[3];
        tangent_frame(p, t1, t2);
        double f[3][3]; // f[i][j] at (u, v) = ((i-1) h, (j-1) h)
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                if (i == 1 && j == 1) {
                    f[i][j] = f0;
                    continue;
                }
                offset_dir(p, t1, t2, (i - 1) * h, (j - 1) * h, q);
                f[i][j] = eval_channel(c, ch, q);
            }
        double gu = (f[2][1] - f[0][1]) / (2 * h), gv = (f[1][2] - f[1][0]) / (2 * h);
        double huu = (f[2][1] - 2 * f0 + f[0][1]) / (h * h), hvv = (f[1][2] - 2 * f0 + f[1][0]) / (h * h);
        double huv = (f[2][2] - f[2][0] - f[0][2] + f[0][0]) / (4 * h * h);
        double det = huu * hvv - huv * huv, du, dv;
        if (huu > 0 && det > 0) {
            du = -(hvv * gu - huv * gv) / det;
            dv = -(huu * gv - huv * gu) / det;
        } else {
            double gn = sqrt(gu * gu + gv * gv);
            if (gn == 0) break;
            du = -gu / gn * 0.05, dv = -gv / gn * 0.05;
        }
        double len = sqrt(du * du + dv * dv);
        if (len > 0.25) du *= 0.25 / len, dv *= 0.25 / len, len = 0.25;
        bool moved = false;
        for (int back = 0; back < 30; back++) {
            offset_dir(p, t1, t2, du, dv, q);
            double fq = eval_channel(c, ch, q);
            if (fq <= f0) {
                memcpy(p, q, sizeof q);
                moved = fq < f0 || len < 1e-12;
                f0 = fq;
                break;
            }
            du *= 0.5, dv *= 0.5, len *= 0.5;
        }
        if (!moved || len < 1e-11) break;
    }
    return f0;
}

static double g_fib[SH_MIN_SAMPLES][3];
static pthread_once_t g_fib_once = PTHREAD_ONCE_INIT;

// Fibonacci sphere: z_i = 1 - (2i + 1)/N, phi_i = i pi (3 - sqrt 5) (Gonzalez 2010, "Measurement of areas on a
// sphere using Fibonacci and latitude-longitude lattices"): near-uniform, mean spacing sqrt(4pi/N).
static void fib_build(void)
{
    const double ga = M_PI * (3.0 - sqrt(5.0));
    for (int i = 0; i < SH_MIN_SAMPLES; i++) {
        double z = 1.0 - (2.0 * i + 1.0) / SH_MIN_SAMPLES, r = sqrt(fmax(0.0, 1.0 - z * z));
        g_fib[i][0] = r * cos(ga * i), g_fib[i][1] = r * sin(ga * i), g_fib[i][2] = z;
    }
}

typedef struct ranked {
    double v;
    int i;
} ranked;

static int ranked_cmp(const void *a, const void *b)
{
    const ranked *x = a, *y = b;
    return x->v < y->v ? -1 : x->v > y->v ? 1 : x->i - y->i;
}

void sh_find_min(const sh_coeffs *c, double min_value[3], double min_dir[3][3])
{
    enum { N = SH_MIN_SAMPLES, K = SH_MIN_STARTS };
    pthread_once(&g_fib_once, fib_build);
    ranked *r = bn_xmalloc(sizeof(ranked) * N * 3);
    double y[SH_MAX_COEFFS];
    const int n = sh_count(c->order);
    for (int i = 0; i < N; i++) {
        sh_eval_d(c->order, g_fib[i], y);
        for (int ch = 0; ch < 3; ch++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += c->c[k][ch] * y[k];
            r[ch * N + i] = (ranked){s, i};
        }
    }
    // Starts: the K lowest samples that are at least sep radians from every lower start (so that one basin does
    // not take every start); sep = pi / (2L), about a quarter of the shortest wavelength of band L-1.
    const double cos_sep = cos(M_PI / (2.0 * c->order));
    for (int ch = 0; ch < 3; ch++) {
        ranked *rc = r + ch * N;
        qsort(rc, N, sizeof *rc, ranked_cmp);
        int starts[K], ns = 0;
        for (int k = 0; k < N && ns < K; k++) {
            const double *b = g_fib[rc[k].i];
            bool far = true;
            for (int s = 0; s < ns && far; s++) {
                const double *a = g_fib[starts[s]];
                far = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] < cos_sep;
            }
            if (far) starts[ns++] = rc[k].i;
        }
        min_value[ch] = INFINITY;
        for (int s = 0; s < ns; s++) {
            double p[3] = {g_fib[starts[s]][0], g_fib[starts[s]][1], g_fib[starts[s]][2]};
            double v = refine_min(c, ch, p);
            if (v < min_value[ch]) {
                min_value[ch] = v;
                memcpy(min_dir[ch], p, sizeof p);
            }
        }
    }
    free(r);
}

// ---- automatic window ----------------------------------------------------------------------------------------
static double windowed_min(const sh_coeffs *radiance, const sh_window *w, bool irradiance, int *calls)
{
    sh_coeffs c = *radiance;
    if (irradiance) sh_irradiance(&c, &c);
    sh_window_apply(w, &c);
    double mv[3], md[3][3];
    sh_find_min(&c, mv, md);
    (*calls)++;
    return fmin(mv[0], fmin(mv[1], mv[2]));
}

bool sh_window_auto(const sh_coeffs *radiance, sh_window_kind family, bool irradiance, sh_window *chosen,
                    sh_auto_window_info *info)
{
    BN_CHECK(family == SH_WINDOW_SLOAN || family == SH_WINDOW_HANN || family == SH_WINDOW_LANCZOS);
    int calls = 0;
    bool ok = true;
    sh_window w = {family, 0.0};
    const int steps = 36;
    if (family == SH_WINDOW_SLOAN) {
        // Smallest lambda >= 0 with min >= 0. lambda = 0 is no window; lambda -> inf leaves only L00.
        double mv = windowed_min(radiance, &w, irradiance, &calls);
        if (mv < 0) {
            double lo = 0.0, hi = 1e-4;
            for (;;) {
                w.param = hi;
                mv = windowed_min(radiance, &w, irradiance, &calls);
                if (mv >= 0) break;
                lo = hi;
                hi *= 4.0;
                if (hi > 1e8) {
                    ok = false;
                    break;
                }
            }
            if (ok) {
                for (int i = 0; i < steps; i++) {
                    double mid = lo > 0 ? sqrt(lo * hi) : 0.5 * hi; // geometric once lo > 0
                    w.param = mid;
                    if (windowed_min(radiance, &w, irradiance, &calls) >= 0) hi = mid;
                    else lo = mid;
                }
                w.param = hi;
            }
        }
    } else {
        // Largest cutoff w >= 1 with min >= 0. w = 1 keeps only L00; w = inf is no window.
        w.param = INFINITY;
        double mv = windowed_min(radiance, &w, irradiance, &calls);
        if (mv < 0) {
            double good = 1.0, bad = INFINITY;
            w.param = good;
            if (windowed_min(radiance, &w, irradiance, &calls) < 0) ok = false;
            else {
                for (double t = 2.0; t <= 1e6; t *= 2.0) { // find a failing cutoff above the good one
                    w.param = t;
                    if (windowed_min(radiance, &w, irradiance, &calls) < 0) {
                        bad = t;
                        break;
                    }
                    good = t;
                }
                if (isinf(bad)) w.param = good; // no failure found below 1e6 bands: keep the weakest that passed
                else {
                    for (int i = 0; i < steps; i++) {
                        double mid = 0.5 * (good + bad);
                        w.param = mid;
                        if (windowed_min(radiance, &w, irradiance, &calls) >= 0) good = mid;
                        else bad = mid;
                    }
                    w.param = good;
                }
            }
        }
    }
    *chosen = w;
    if (info) {
        info->min_value = windowed_min(radiance, &w, irradiance, &calls);
        info->iterations = calls;
    }
    return ok;
}

// ---- ringing figures -------------------------------------------------------------------------------------------
bn_result sh_ringing_stream(const sh_coeffs *c, uint64_t texel_count, sh_texel_source_fn source, void *user,
                            const char *what, sh_ringing *out)
{
    memset(out, 0, sizeof *out);
    double neg[3] = {0}, absum[3] = {0}, err2[3] = {0}, ref2[3] = {0};
    sh_texel batch[SH_STREAM_BATCH];
    for (uint64_t first = 0; first < texel_count; first += SH_STREAM_BATCH) {
        uint32_t count = (uint32_t)(texel_count - first < SH_STREAM_BATCH ? texel_count - first : SH_STREAM_BATCH);
        source(user, first, count, batch);
        for (uint32_t i = 0; i < count; i++) {
            const sh_texel *t = &batch[i];
            double f[3];
            sh_eval_sum_d(c, t->dir, f);
            for (int ch = 0; ch < 3; ch++) {
                double w = t->solid_angle_sr, d = f[ch] - t->rgb[ch];
                neg[ch] += w * fmax(-f[ch], 0.0);
                absum[ch] += w * fabs(f[ch]);
                err2[ch] += w * d * d;
                ref2[ch] += w * t->rgb[ch] * t->rgb[ch];
            }
        }
    }
    for (int ch = 0; ch < 3; ch++) {
        if (!isfinite(err2[ch]) || !isfinite(ref2[ch])) {
            log_error("%s: non-finite texel values or coefficients", what);
            return BN_EINPUT;
        }
        out->negative_fraction[ch] = absum[ch] > 0 ? neg[ch] / absum[ch] : 0.0;
        out->l2_error[ch] = ref2[ch] > 0 ? sqrt(err2[ch] / ref2[ch]) : err2[ch] > 0 ? INFINITY : 0.0;
    }
    sh_find_min(c, out->min_value, out->min_dir);
    return BN_OK;
}

static void latlong_texels(void *user, uint64_t first, uint32_t count, sh_texel *out)
{
    const image *img = user;
    for (uint32_t i = 0; i < count; i++) {
        uint64_t k = first + i;
        uint32_t x = (uint32_t)(k % img->width), y = (uint32_t)(k / img->width);
        envmap_dir_d((x + 0.5) / img->width, (y + 0.5) / img->height, out[i].dir);
        out[i].solid_angle_sr = sh_latlong_solid_angle_sr(img->width, img->height, y);
        const float *p = image_at(img, x, y);
        out[i].rgb[0] = p[0], out[i].rgb[1] = p[1], out[i].rgb[2] = p[2];
    }
}

bn_result sh_ringing_latlong(const sh_coeffs *c, const image *map, const char *what, sh_ringing *out)
{
    return sh_ringing_stream(c, (uint64_t)map->width * map->height, latlong_texels, (void *)map, what, out);
}

void sh_reconstruct_latlong(const sh_coeffs *c, bool irradiance, image *out)
{
    sh_coeffs e = *c;
    if (irradiance) sh_irradiance(&e, &e);
    for (uint32_t j = 0; j < out->height; j++)
        for (uint32_t i = 0; i < out->width; i++) {
            double d[3], f[3];
            envmap_dir_d((i + 0.5) / out->width, (j + 0.5) / out->height, d);
            sh_eval_sum_d(&e, d, f);
            float *p = image_at(out, i, j);
            p[0] = (float)f[0], p[1] = (float)f[1], p[2] = (float)f[2], p[3] = 1.0f;
        }
}
