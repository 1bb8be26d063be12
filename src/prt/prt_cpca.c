// Clustered PCA of PRT transport (prt_cpca.h has the method and the paper).
#include "prt/prt_cpca.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"

#define LBG_EPS 0.01         // split offset, in standard deviations of the cluster
#define LLOYD_MAX_ROUNDS 64u // per split; Lloyd stops earlier when no assignment changes
#define PCA_MAX_ROUNDS 300u  // orthogonal iteration; stops earlier when the subspace's residual is 1e-10 of A Q

typedef struct work {
    const float *x;
    uint32_t n, d, k;        // points, dimension, clusters in use
    double *cent;            // [C][d]
    uint32_t *assign, *size; // [n], [C]
    double *dist;            // [C] distortion (sum of squared distances)
} work;

static double sq_dist(const float *x, const double *c, uint32_t d)
{
    double s = 0;
    for (uint32_t i = 0; i < d; i++) {
        double e = x[i] - c[i];
        s += e * e;
    }
    return s;
}

// Centroids and distortions from the assignment; an empty cluster takes the point farthest from its centroid (so
// it is no longer empty, unless every point sits on its centroid). True when a point was so moved.
static bool centroids(work *w)
{
    const uint32_t d = w->d;
    memset(w->cent, 0, (size_t)w->k * d * sizeof *w->cent);
    memset(w->size, 0, w->k * sizeof *w->size);
    for (uint32_t p = 0; p < w->n; p++) {
        double *c = w->cent + (size_t)w->assign[p] * d;
        for (uint32_t i = 0; i < d; i++) c[i] += w->x[(size_t)p * d + i];
        w->size[w->assign[p]]++;
    }
    for (uint32_t c = 0; c < w->k; c++)
        for (uint32_t i = 0; w->size[c] && i < d; i++) w->cent[(size_t)c * d + i] /= w->size[c];
    bool reseeded = false;
    for (uint32_t c = 0; c < w->k; c++) {
        if (w->size[c]) continue;
        double best = 0;
        uint32_t far = UINT32_MAX;
        for (uint32_t p = 0; p < w->n; p++) {
            if (w->size[w->assign[p]] < 2) continue;
            double e = sq_dist(w->x + (size_t)p * d, w->cent + (size_t)w->assign[p] * d, d);
            if (e > best) best = e, far = p;
        }
        if (far == UINT32_MAX) continue;
        w->size[w->assign[far]]--; // its old centroid is recomputed by the next Lloyd round
        w->assign[far] = c, w->size[c] = 1, reseeded = true;
        for (uint32_t i = 0; i < d; i++) w->cent[(size_t)c * d + i] = w->x[(size_t)far * d + i];
    }
    memset(w->dist, 0, w->k * sizeof *w->dist);
    for (uint32_t p = 0; p < w->n; p++) w->dist[w->assign[p]] += sq_dist(w->x + (size_t)p * d, w->cent + (size_t)w->assign[p] * d, d);
    return reseeded;
}

// Lloyd rounds until no point changes cluster; returns the rounds made.
static uint32_t lloyd(work *w)
{
    uint32_t round = 0;
    for (; round < LLOYD_MAX_ROUNDS; round++) {
        bool moved = false;
        for (uint32_t p = 0; p < w->n; p++) {
            double best = INFINITY;
            uint32_t bc = 0;
            for (uint32_t c = 0; c < w->k; c++) {
                double e = sq_dist(w->x + (size_t)p * w->d, w->cent + (size_t)c * w->d, w->d);
                if (e < best) best = e, bc = c;
            }
            if (bc != w->assign[p]) moved = true, w->assign[p] = bc;
        }
        if (centroids(w)) moved = true; // a reseeded cluster: its old one's centroid is stale
        if (!moved) break;
    }
    return round + 1;
}

// Splits the s clusters of largest distortion (ties: the lower index) into c +- eps sigma.
static void split(work *w, uint32_t s)
{
    const uint32_t d = w->d;
    bool *chosen = bn_xcalloc(w->k, sizeof *chosen);
    double *sigma = bn_xcalloc(d, sizeof *sigma);
    for (uint32_t t = 0; t < s; t++) {
        uint32_t best = UINT32_MAX;
        for (uint32_t c = 0; c < w->k; c++)
            if (!chosen[c] && (best == UINT32_MAX || w->dist[c] > w->dist[best])) best = c;
        chosen[best] = true;
        uint32_t nc = w->k + t;
        double *a = w->cent + (size_t)best * d, *b = w->cent + (size_t)nc * d;
        memset(sigma, 0, d * sizeof *sigma);
        for (uint32_t p = 0; p < w->n; p++) {
            if (w->assign[p] != best) continue;
            for (uint32_t i = 0; i < d; i++) {
                double e = w->x[(size_t)p * d + i] - a[i];
                sigma[i] += e * e;
            }
        }
        for (uint32_t i = 0; i < d; i++) {
            double o = LBG_EPS * sqrt(w->size[best] ? sigma[i] / w->size[best] : 0);
            b[i] = a[i] + o, a[i] -= o;
        }
    }
    w->k += s;
    // The points go to the nearer of the two halves in the first Lloyd round.
    free(chosen), free(sigma);
}

static void lbg(work *w, uint32_t clusters, uint32_t *rounds)
{
    w->k = 1;
    memset(w->assign, 0, w->n * sizeof *w->assign);
    centroids(w);
    *rounds = 0;
    while (w->k < clusters) {
        uint32_t s = w->k < clusters - w->k ? w->k : clusters - w->k;
        split(w, s);
        *rounds += lloyd(w);
    }
}

// ---- PCA ----------------------------------------------------------------------------------------------------

// Modified Gram-Schmidt of column j of q (d x n', column-major) against columns < j, twice; a column the others
// (nearly) span is replaced by the first unit vector that is not.
static void orthonormalize(double *q, uint32_t d, uint32_t j)
{
    double *v = q + (size_t)j * d;
    for (uint32_t unit = 0;; unit++) {
        double before = 0;
        for (uint32_t i = 0; i < d; i++) before += v[i] * v[i];
        for (int pass = 0; pass < 2; pass++)
            for (uint32_t k = 0; k < j; k++) {
                const double *u = q + (size_t)k * d;
                double dot = 0;
                for (uint32_t i = 0; i < d; i++) dot += u[i] * v[i];
                for (uint32_t i = 0; i < d; i++) v[i] -= dot * u[i];
            }
        double n2 = 0;
        for (uint32_t i = 0; i < d; i++) n2 += v[i] * v[i];
        // 1e-20 of the squared norm: below that the column is rounding left over from spanned directions.
        if (n2 > 1e-20 * before && n2 > 0) {
            double s = 1 / sqrt(n2);
            for (uint32_t i = 0; i < d; i++) v[i] *= s;
            return;
        }
        if (unit >= d) return; // cannot happen: j < d unit vectors always leave one not spanned
        memset(v, 0, d * sizeof *v);
        v[unit] = 1;
    }
}

// The n' leading eigenvectors of the symmetric d x d matrix a (orthogonal iteration) into q (d x n', columns);
// tmp: d x n', res: d doubles of scratch.
static void leading_eigenvectors(const double *a, uint32_t d, uint32_t nv, double *q, double *tmp, double *res)
{
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (size_t i = 0; i < (size_t)d * nv; i++) { // a fixed start: splitmix64 values in [-1, 1)
        h += 0x9e3779b97f4a7c15ull;
        uint64_t z = h;
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        z ^= z >> 31;
        q[i] = (double)(z >> 11) / 4503599627370496.0 - 1.0;
    }
    for (uint32_t j = 0; j < nv; j++) orthonormalize(q, d, j);
    for (uint32_t round = 0; round < PCA_MAX_ROUNDS; round++) {
        for (uint32_t j = 0; j < nv; j++) {
            const double *v = q + (size_t)j * d;
            double *o = tmp + (size_t)j * d;
            for (uint32_t r = 0; r < d; r++) {
                double s = 0;
                for (uint32_t i = 0; i < d; i++) s += a[(size_t)r * d + i] * v[i];
                o[r] = s;
            }
        }
        // Converged when A Q stays in span(Q): |A Q - Q (Q^T A Q)|_F <= 1e-10 |A Q|_F (the subspace's residual).
        double r2 = 0, t2 = 0;
        for (uint32_t j = 0; j < nv; j++) {
            const double *o = tmp + (size_t)j * d;
            for (uint32_t i = 0; i < d; i++) res[i] = o[i], t2 += o[i] * o[i];
            for (uint32_t k = 0; k < nv; k++) {
                const double *u = q + (size_t)k * d;
                double m = 0;
                for (uint32_t i = 0; i < d; i++) m += u[i] * o[i];
                for (uint32_t i = 0; i < d; i++) res[i] -= m * u[i];
            }
            for (uint32_t i = 0; i < d; i++) r2 += res[i] * res[i];
        }
        memcpy(q, tmp, (size_t)d * nv * sizeof *q);
        for (uint32_t j = 0; j < nv; j++) orthonormalize(q, d, j);
        if (r2 <= 1e-20 * t2) break;
    }
}

// Mean and basis of cluster c from its members (assign[p] == c), into out's float arrays.
static void cluster_pca(const float *x, uint32_t n, uint32_t d, const uint32_t *assign, uint32_t c, uint32_t nv, prt_cpca *out,
                        double *cov, double *mean, double *q, double *tmp)
{
    memset(mean, 0, d * sizeof *mean);
    uint32_t m = 0;
    for (uint32_t p = 0; p < n; p++) {
        if (assign[p] != c) continue;
        for (uint32_t i = 0; i < d; i++) mean[i] += x[(size_t)p * d + i];
        m++;
    }
    for (uint32_t i = 0; m && i < d; i++) mean[i] /= m;
    for (uint32_t i = 0; i < d; i++) out->mean[(size_t)c * d + i] = (float)mean[i];
    if (!nv) return;
    memset(cov, 0, (size_t)d * d * sizeof *cov);
    for (uint32_t p = 0; p < n; p++) {
        if (assign[p] != c) continue;
        const float *xp = x + (size_t)p * d;
        for (uint32_t r = 0; r < d; r++) {
            double er = xp[r] - mean[r];
            if (er == 0) continue;
            for (uint32_t i = r; i < d; i++) cov[(size_t)r * d + i] += er * (xp[i] - mean[i]);
        }
    }
    for (uint32_t r = 0; r < d; r++)
        for (uint32_t i = 0; i < r; i++) cov[(size_t)r * d + i] = cov[(size_t)i * d + r];
    leading_eigenvectors(cov, d, nv, q, tmp, tmp + (size_t)d * nv);
    for (size_t i = 0; i < (size_t)d * nv; i++) out->basis[(size_t)c * d * nv + i] = (float)q[i];
}

// The squared reconstruction error of x by cluster c of out (float form, double accumulation); weights into w.
static double residual(const prt_cpca *out, const float *x, uint32_t c, float *w)
{
    const uint32_t d = out->dim, nv = out->vectors;
    const float *m = out->mean + (size_t)c * d, *b = out->basis + (size_t)c * d * nv;
    double e2 = 0, p2 = 0;
    for (uint32_t i = 0; i < d; i++) {
        double e = (double)x[i] - m[i];
        e2 += e * e;
    }
    for (uint32_t j = 0; j < nv; j++) {
        double dot = 0;
        for (uint32_t i = 0; i < d; i++) dot += (double)b[(size_t)j * d + i] * ((double)x[i] - m[i]);
        if (w) w[j] = (float)dot;
        p2 += dot * dot;
    }
    return e2 - p2 > 0 ? e2 - p2 : 0;
}

// The exact squared error of the float reconstruction (weights as they are) and the squared norm of x.
static void measure(const float *x, prt_cpca *out)
{
    const uint32_t d = out->dim;
    float *r = bn_xcalloc(d, sizeof *r);
    out->sq_error = out->sq_norm = 0;
    for (uint32_t p = 0; p < out->count; p++) {
        prt_cpca_reconstruct(out, p, r);
        for (uint32_t i = 0; i < d; i++) {
            double xi = x[(size_t)p * d + i], e = xi - r[i];
            out->sq_error += e * e, out->sq_norm += xi * xi;
        }
    }
    free(r);
}

// The weights of every vertex, then the error.
static void finish(const float *x, prt_cpca *out)
{
    for (uint32_t p = 0; p < out->count; p++)
        residual(out, x + (size_t)p * out->dim, out->cluster[p], out->weights + (size_t)p * out->vectors);
    measure(x, out);
}

static bn_result check(uint32_t count, uint32_t dim, const prt_cpca_desc *desc)
{
    const char *what = desc->what ? desc->what : "cpca";
    if (desc->clusters < 1 || desc->clusters > count) {
        log_error("%s: %u clusters for %u vertices: expected 1 .. %u", what, desc->clusters, count, count);
        return BN_EINPUT;
    }
    uint32_t most = dim < PRT_CPCA_MAX_VECTORS ? dim : PRT_CPCA_MAX_VECTORS;
    if (desc->vectors > most) {
        log_error("%s: %u PCA vectors per cluster for transport of dimension %u: expected 0 .. %u", what, desc->vectors, dim, most);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result prt_cpca_build(const float *x, uint32_t count, uint32_t dim, const prt_cpca_desc *desc, prt_cpca *out)
{
    memset(out, 0, sizeof *out);
    bn_result r = check(count, dim, desc);
    if (r) return r;
    const uint32_t C = desc->clusters, nv = desc->vectors, d = dim;
    *out = (prt_cpca){.count = count, .dim = d, .clusters = C, .vectors = nv};
    work w = {.x = x, .n = count, .d = d};
    w.cent = bn_try_alloc((size_t)C * d, sizeof *w.cent, "cpca centroids");
    w.assign = bn_try_alloc(count, sizeof *w.assign, "cpca assignment");
    w.size = bn_try_alloc(C, sizeof *w.size, "cpca cluster sizes");
    w.dist = bn_try_alloc(C, sizeof *w.dist, "cpca distortions");
    out->mean = bn_try_alloc((size_t)C * d, sizeof *out->mean, "cpca means");
    out->basis = bn_try_alloc((size_t)C * d * (nv ? nv : 1), sizeof *out->basis, "cpca basis");
    out->weights = bn_try_alloc((size_t)count * (nv ? nv : 1), sizeof *out->weights, "cpca weights");
    double *cov = nv ? bn_try_alloc((size_t)d * d, sizeof *cov, "cpca covariance") : NULL;
    double *scratch = bn_try_alloc((size_t)d * (2 * nv + 2), sizeof *scratch, "cpca scratch");
    if (!w.cent || !w.assign || !w.size || !w.dist || !out->mean || !out->basis || !out->weights || (nv && !cov) || !scratch) {
        free(w.cent), free(w.assign), free(w.size), free(w.dist), free(cov), free(scratch);
        prt_cpca_free(out);
        return BN_EFAIL;
    }
    lbg(&w, C, &out->lloyd_rounds);
    double *mean = scratch, *q = scratch + d, *tmp = scratch + d + (size_t)d * nv;
    for (uint32_t round = 0;; round++) {
        for (uint32_t c = 0; c < C; c++) cluster_pca(x, count, d, w.assign, c, nv, out, cov, mean, q, tmp);
        if (!nv || round >= desc->refine) break;
        // Iterative CPCA: every vertex to the cluster that reconstructs it best (ties: the one it is in, then the lower index).
        bool moved = false;
        for (uint32_t p = 0; p < count; p++) {
            uint32_t best = w.assign[p];
            double be = residual(out, x + (size_t)p * d, best, NULL);
            for (uint32_t c = 0; c < C; c++) {
                double e = c == best ? be : residual(out, x + (size_t)p * d, c, NULL);
                if (e < be) be = e, best = c;
            }
            if (best != w.assign[p]) moved = true, w.assign[p] = best;
        }
        out->refine_rounds = round + 1;
        if (!moved) break;
    }
    out->cluster = w.assign;
    free(w.cent), free(w.size), free(w.dist), free(cov), free(scratch);
    finish(x, out);
    return BN_OK;
}

void prt_cpca_free(prt_cpca *c)
{
    free(c->mean), free(c->basis), free(c->cluster), free(c->weights);
    memset(c, 0, sizeof *c);
}

void prt_cpca_reconstruct(const prt_cpca *c, uint32_t p, float *out)
{
    const uint32_t d = c->dim, nv = c->vectors, k = c->cluster[p];
    const float *m = c->mean + (size_t)k * d, *b = c->basis + (size_t)k * d * nv, *w = c->weights + (size_t)p * nv;
    for (uint32_t i = 0; i < d; i++) {
        double s = m[i];
        for (uint32_t j = 0; j < nv; j++) s += (double)w[j] * b[(size_t)j * d + i];
        out[i] = (float)s;
    }
}

double prt_cpca_rel_error(const prt_cpca *c) { return c->sq_norm > 0 ? sqrt(c->sq_error / c->sq_norm) : 0; }

double prt_cpca_bytes(const prt_cpca *c)
{
    double per_vertex = 4.0 + 4.0 * c->vectors, clusters = 4.0 * c->clusters * (1.0 + c->vectors) * c->dim;
    return c->count ? per_vertex + clusters / c->count : 0;
}

bn_result prt_cpca_quantize(prt_cpca *c, const float *x, prt_cpca_q16 *q)
{
    memset(q, 0, sizeof *q);
    const uint32_t C = c->clusters, nv = c->vectors, n = c->count;
    if (C > PRT_CPCA_Q16_MAX_CLUSTERS) {
        log_error("cpca: %u clusters, but the 16-bit form indexes at most %u", C, PRT_CPCA_Q16_MAX_CLUSTERS);
        return BN_EINPUT;
    }
    *q = (prt_cpca_q16){.count = n, .clusters = C, .vectors = nv};
    const size_t halves = (size_t)n * (1 + nv);
    q->packed = bn_try_alloc(halves + 1, sizeof *q->packed, "cpca 16-bit vertices");
    q->scale = bn_try_alloc((size_t)C * nv + 1, sizeof *q->scale, "cpca weight scales");
    if (!q->packed || !q->scale) return prt_cpca_q16_free(q), BN_EFAIL;
    float *most = q->scale; // m_cj first, then s_cj
    for (size_t i = 0; i < (size_t)C * nv; i++) most[i] = 0;
    for (uint32_t p = 0; p < n; p++)
        for (uint32_t j = 0; j < nv; j++) {
            float a = fabsf(c->weights[(size_t)p * nv + j]);
            float *m = &most[(size_t)c->cluster[p] * nv + j];
            if (a > *m) *m = a;
        }
    for (size_t i = 0; i < (size_t)C * nv; i++) q->scale[i] = most[i] > 0 ? most[i] / 32767.0f : 1.0f;
    for (uint32_t p = 0; p < n; p++) {
        uint16_t *o = q->packed + (size_t)p * (1 + nv);
        const uint32_t k = c->cluster[p];
        o[0] = (uint16_t)k;
        for (uint32_t j = 0; j < nv; j++) {
            float *w = &c->weights[(size_t)p * nv + j];
            const float s = q->scale[(size_t)k * nv + j];
            double r = nearbyint((double)*w / s);
            int16_t v = (int16_t)(r > 32767 ? 32767 : r < -32767 ? -32767 : r);
            memcpy(&o[1 + j], &v, 2);
            *w = (float)v * s; // what the shader reads: one float product
        }
    }
    q->packed[halves] = 0;
    measure(x, c);
    return BN_OK;
}

void prt_cpca_q16_free(prt_cpca_q16 *q)
{
    free(q->packed), free(q->scale);
    memset(q, 0, sizeof *q);
}

double prt_cpca_q16_bytes(const prt_cpca *c)
{
    double per_vertex = 2.0 + 2.0 * c->vectors, clusters = 4.0 * c->clusters * ((1.0 + c->vectors) * c->dim + c->vectors);
    return c->count ? per_vertex + clusters / c->count : 0;
}

bool prt_cpca_spec_q16(const char *spec, char *base, size_t cap)
{
    size_t n = spec ? strlen(spec) : 0;
    bool q16 = n >= 4 && !strcmp(spec + n - 4, ":q16");
    snprintf(base, cap, "%.*s", (int)(q16 ? n - 4 : n), spec ? spec : "");
    return q16;
}

bool prt_cpca_parse(const char *s, uint32_t *clusters, uint32_t *vectors, bool *clusters_given, bool *vectors_given)
{
    *clusters = PRT_CPCA_DEFAULT_CLUSTERS, *vectors = PRT_CPCA_DEFAULT_VECTORS;
    *clusters_given = *vectors_given = false;
    if (!s || strncmp(s, "cpca", 4)) return false;
    if (!s[4]) return true;
    if (s[4] != ':') return false;
    const char *a = s + 5, *comma = strchr(a, ',');
    char num[24];
    long c, n;
    size_t len = comma ? (size_t)(comma - a) : strlen(a);
    if (len == 0 || len >= sizeof num) return false;
    memcpy(num, a, len), num[len] = 0;
    if (!parse_int(num, 0, 1 << 30, &c)) return false;
    if (comma && !parse_int(comma + 1, 0, 1 << 30, &n)) return false;
    *clusters_given = true, *clusters = (uint32_t)c;
    if (comma) *vectors_given = true, *vectors = (uint32_t)n;
    return true;
}

float *prt_cpca_vectors(const prt_data *d, int order, prt_cpca_layout *lay)
{
    const uint32_t ch = d->channels, nk = (uint32_t)(order * order), dk = (uint32_t)(d->settings.order * d->settings.order);
    const bool glossy = d->glossy != NULL;
    *lay = (prt_cpca_layout){.rows = glossy ? 1 + nk : 1, .terms = nk, .channels = ch};
    const uint32_t dim = prt_cpca_dim(lay), nv = d->mesh.vertex_count;
    float *x = bn_try_alloc((size_t)nv * dim, sizeof *x, "cpca transport vectors");
    if (!x) return NULL;
    for (uint32_t v = 0; v < nv; v++) {
        float *o = x + (size_t)v * dim;
        memcpy(o, d->diffuse + (size_t)v * dk * ch, (size_t)nk * ch * sizeof *o);
        for (uint32_t j = 0; glossy && j < nk; j++)
            memcpy(o + (size_t)(1 + j) * nk * ch, d->glossy + ((size_t)v * dk + j) * dk * ch, (size_t)nk * ch * sizeof *o);
    }
    return x;
}

// Row r of y dotted with the lighting (rgb).
static void row_dot(const float *y, const prt_cpca_layout *lay, uint32_t r, const double (*light)[3], double *out)
{
    const uint32_t ch = lay->channels;
    const float *row = y + (size_t)r * lay->terms * ch;
    out[0] = out[1] = out[2] = 0;
    for (uint32_t k = 0; k < lay->terms; k++)
        for (uint32_t c = 0; c < 3; c++) out[c] += light[k][c] * row[k * ch + (ch == 3 ? c : 0)];
}

void prt_cpca_project(const prt_cpca *c, const prt_cpca_layout *lay, const double (*light)[3], double *proj)
{
    const uint32_t d = c->dim, nv = c->vectors, R = lay->rows;
    for (uint32_t k = 0; k < c->clusters; k++)
        for (uint32_t j = 0; j <= nv; j++) {
            const float *y = j == 0 ? c->mean + (size_t)k * d : c->basis + ((size_t)k * nv + j - 1) * d;
            for (uint32_t r = 0; r < R; r++) row_dot(y, lay, r, light, proj + (((size_t)k * (1 + nv) + j) * R + r) * 3);
        }
}

void prt_cpca_shade(const prt_cpca *c, const prt_cpca_layout *lay, const double *proj, uint32_t p, double *out)
{
    const uint32_t nv = c->vectors, R = lay->rows, k = c->cluster[p];
    const float *w = c->weights + (size_t)p * nv;
    for (uint32_t r = 0; r < R; r++)
        for (uint32_t ch = 0; ch < 3; ch++) {
            double s = proj[(((size_t)k * (1 + nv)) * R + r) * 3 + ch];
            for (uint32_t j = 0; j < nv; j++) s += (double)w[j] * proj[(((size_t)k * (1 + nv) + 1 + j) * R + r) * 3 + ch];
            out[r * 3 + ch] = s;
        }
}
