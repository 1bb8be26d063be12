// Clustered PCA of PRT transport (prt/prt_cpca.h, passes/prt_cpca_render.h; Sloan, Hall, Hart & Snyder 2003), on
// lavapipe with validation: exact reconstruction when n' equals the dimension (random data and a real bake), LBG
// against an exhaustive search of all assignments, the PCA against a Jacobi eigendecomposition of the covariance,
// the error non-increasing in n' and under iterative CPCA on a real bake, the GPU shading passes against the C twin
// (diffuse one- and three-channel, glossy; the f32 weights and the 16-bit form), the 16-bit form's bound, refusals.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gpu_test.h"
#include "passes/prt_bake.h"
#include "passes/prt_cpca_render.h"
#include "scene/build.h"
#include "sh/sh.h"
#include "test_prt_common.h"

static gpu_context ctx;
static const double EPS_F = 0x1.0p-24; // half an ulp of 1 in float (unit roundoff)

static float *random_data(uint32_t n, uint32_t d, uint64_t seed)
{
    prt_test_rng = seed;
    float *x = malloc((size_t)n * d * sizeof *x);
    for (size_t i = 0; i < (size_t)n * d; i++) x[i] = (float)(2 * prt_test_rand() - 1);
    return x;
}

static double norm(const float *a, const float *b, uint32_t d)
{
    double s = 0;
    for (uint32_t i = 0; i < d; i++) {
        double e = (double)a[i] - (b ? b[i] : 0);
        s += e * e;
    }
    return sqrt(s);
}

// With n' = D the basis of each cluster spans R^D, so x = m + B B^T (x - m) up to float rounding: the basis rounded
// to float is orthonormal to |B_f^T B_f - I|_2 <= 2 sqrt(D) u (its Frobenius error is u sqrt(D)), the weights are
// rounded (u |w| = u |x - m|), and the result is (u |x|). So |x~ - x| <= (2 sqrt(D) + 1) u |x - m| + u |x|; the
// check allows twice that, with |x - m| <= |x| + |m|.
static void check_exact(const float *x, uint32_t n, uint32_t d, uint32_t clusters, const char *what)
{
    prt_cpca c;
    CHECK(prt_cpca_build(x, n, d, &(prt_cpca_desc){.clusters = clusters, .vectors = d, .refine = 2, .what = what}, &c) == BN_OK);
    float *r = malloc(d * sizeof *r);
    uint32_t bad = 0;
    double worst = 0;
    for (uint32_t p = 0; p < n; p++) {
        prt_cpca_reconstruct(&c, p, r);
        const float *xp = x + (size_t)p * d, *m = c.mean + (size_t)c.cluster[p] * d;
        double tol = 2 * ((2 * sqrt(d) + 1) * EPS_F * (norm(xp, NULL, d) + norm(m, NULL, d)) + EPS_F * norm(xp, NULL, d));
        double e = norm(r, xp, d);
        if (e > tol) bad++;
        if (tol > 0 && e / tol > worst) worst = e / tol;
    }
    CHECK(bad == 0, "%s: %u of %u vertices not reconstructed (worst %.3g of the bound)", what, bad, n);
    printf("  %s: n' = D = %u, %u clusters: reconstruction within %.3g of the float bound, relative error %.3g\n", what, d, clusters,
           worst, prt_cpca_rel_error(&c));
    free(r);
    prt_cpca_free(&c);
}

static void test_exact_random(void)
{
    float *x = random_data(300, 9, 7);
    check_exact(x, 300, 9, 1, "random 9-D, 1 cluster");
    check_exact(x, 300, 9, 5, "random 9-D, 5 clusters");
    check_exact(x, 300, 9, 40, "random 9-D, 40 clusters (some smaller than D)");
    free(x);
    // A rank-deficient cluster: every point on a 2-D plane of R^6; the directions the data does not span are filled in.
    uint32_t n = 50, d = 6;
    float *y = calloc((size_t)n * d, sizeof *y);
    for (uint32_t p = 0; p < n; p++) y[p * d + 1] = (float)p, y[p * d + 4] = (float)(p % 7);
    check_exact(y, n, d, 1, "rank 2 in 6-D");
    free(y);
}

// Squared distortion of the best assignment of n points to k clusters (each cluster's mean), by trying all k^n.
static double brute_kmeans(const double *x, uint32_t n, uint32_t d, uint32_t k)
{
    uint32_t a[16] = {0};
    double best = INFINITY;
    for (;;) {
        double cent[8][4] = {{0}}, e = 0;
        uint32_t size[8] = {0};
        for (uint32_t p = 0; p < n; p++) {
            size[a[p]]++;
            for (uint32_t i = 0; i < d; i++) cent[a[p]][i] += x[p * d + i];
        }
        for (uint32_t c = 0; c < k; c++)
            for (uint32_t i = 0; size[c] && i < d; i++) cent[c][i] /= size[c];
        for (uint32_t p = 0; p < n; p++)
            for (uint32_t i = 0; i < d; i++) e += (x[p * d + i] - cent[a[p]][i]) * (x[p * d + i] - cent[a[p]][i]);
        if (e < best) best = e;
        uint32_t p = 0;
        while (p < n && ++a[p] == k) a[p++] = 0;
        if (p == n) break;
    }
    return best;
}

// LBG with n' = 0 (pure VQ) on small 2-D sets: three, then four separated blobs of uneven sizes, and a set without
// separation. The float means perturb each squared distance by at most 2 |x - m| u |m| ~ 1e-6 of the total: 1e-5.
static void test_kmeans(void)
{
    const uint32_t n = 11, d = 2;
    static const double blobs[11][2] = {{0, 0},   {0.3, 0.1}, {-0.2, 0.2}, {5, 5},    {5.2, 4.9}, {4.8, 5.3},
                                        {5.1, 5.1}, {-4, 6},  {-4.3, 6.2}, {-3.9, 5.8}, {9, -1}};
    prt_test_rng = 3;
    double spread[11][2];
    for (uint32_t p = 0; p < n; p++) spread[p][0] = prt_test_rand() * 4, spread[p][1] = prt_test_rand() * 4;
    const double *sets[2] = {&blobs[0][0], &spread[0][0]};
    for (int s = 0; s < 2; s++) {
        float x[22];
        for (uint32_t i = 0; i < n * d; i++) x[i] = (float)sets[s][i];
        double xd[22];
        for (uint32_t i = 0; i < n * d; i++) xd[i] = x[i];
        for (uint32_t k = 2; k <= 4; k++) {
            prt_cpca c;
            CHECK(prt_cpca_build(x, n, d, &(prt_cpca_desc){.clusters = k, .vectors = 0}, &c) == BN_OK);
            double best = brute_kmeans(xd, n, d, k);
            // Lloyd finds a local optimum; on the separated blobs LBG's splits reach the global one. On the spread set
            // it is only bounded below by it.
            if (s == 0) CHECK(fabs(c.sq_error - best) <= 1e-5 * best + 1e-12, "blobs, k = %u: LBG %.9g, exhaustive %.9g", k, c.sq_error, best);
            else CHECK(c.sq_error >= best * (1 - 1e-5), "spread, k = %u: LBG %.9g below the exhaustive optimum %.9g", k, c.sq_error, best);
            printf("  k-means %s k = %u: LBG %.6g, exhaustive %.6g (%u Lloyd rounds)\n", s ? "spread" : "blobs", k, c.sq_error, best,
                   c.lloyd_rounds);
            prt_cpca_free(&c);
        }
    }
}

// Cyclic Jacobi eigenvalues of the symmetric d x d matrix a (destroyed), into ev (unsorted): the brute-force reference.
static void jacobi_eigenvalues(double *a, uint32_t d, double *ev)
{
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0;
        for (uint32_t p = 0; p < d; p++)
            for (uint32_t q = p + 1; q < d; q++) off += a[p * d + q] * a[p * d + q];
        if (off < 1e-30) break;
        for (uint32_t p = 0; p < d; p++)
            for (uint32_t q = p + 1; q < d; q++) {
                if (fabs(a[p * d + q]) < 1e-300) continue;
                double th = (a[q * d + q] - a[p * d + p]) / (2 * a[p * d + q]);
                double t = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1)), c = 1 / sqrt(t * t + 1), s = t * c;
                for (uint32_t k = 0; k < d; k++) { // A <- A J on columns p, q, then J^T A on rows p, q
                    double akp = a[k * d + p], akq = a[k * d + q];
                    a[k * d + p] = c * akp - s * akq, a[k * d + q] = s * akp + c * akq;
                }
                for (uint32_t k = 0; k < d; k++) {
                    double apk = a[p * d + k], aqk = a[q * d + k];
                    a[p * d + k] = c * apk - s * aqk, a[q * d + k] = s * apk + c * aqk;
                }
            }
    }
    for (uint32_t i = 0; i < d; i++) ev[i] = a[i * d + i];
}

static int desc_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? 1 : x > y ? -1 : 0;
}

// One cluster: the squared error of n' vectors equals the sum of the covariance's D - n' smallest eigenvalues (the
// scatter matrix's, Eckart-Young), by Jacobi in double. Data with a spread spectrum (axis scales 8, 4, 2, 1, 0.5,
// 0.25 in a rotated frame) so the subspace iteration converges. Float data and float basis: the error is exact to
// ~u of the total scatter (the residual is a difference of squares of size |x - m|^2): 1e-5 of the total.
static void test_pca(void)
{
    const uint32_t n = 80, d = 6;
    prt_test_rng = 11;
    float *x = malloc(n * d * sizeof *x);
    double rot[36]; // a random rotation: Gram-Schmidt of random rows
    for (uint32_t i = 0; i < 36; i++) rot[i] = prt_test_rand() - 0.5;
    for (uint32_t i = 0; i < d; i++) {
        for (uint32_t k = 0; k < i; k++) {
            double dot = 0;
            for (uint32_t t = 0; t < d; t++) dot += rot[i * d + t] * rot[k * d + t];
            for (uint32_t t = 0; t < d; t++) rot[i * d + t] -= dot * rot[k * d + t];
        }
        double n2 = 0;
        for (uint32_t t = 0; t < d; t++) n2 += rot[i * d + t] * rot[i * d + t];
        for (uint32_t t = 0; t < d; t++) rot[i * d + t] /= sqrt(n2);
    }
    for (uint32_t p = 0; p < n; p++)
        for (uint32_t i = 0; i < d; i++) {
            double s = 0;
            for (uint32_t k = 0; k < d; k++) s += rot[i * d + k] * (prt_test_rand() - 0.5) * 8 / (double)(1u << k);
            x[p * d + i] = (float)(s + 0.1 * i);
        }
    double mean[6] = {0}, scatter[36] = {0}, ev[6], total = 0;
    for (uint32_t p = 0; p < n; p++)
        for (uint32_t i = 0; i < d; i++) mean[i] += x[p * d + i] / (double)n;
    for (uint32_t p = 0; p < n; p++)
        for (uint32_t i = 0; i < d; i++)
            for (uint32_t k = 0; k < d; k++) scatter[i * d + k] += (x[p * d + i] - mean[i]) * (x[p * d + k] - mean[k]);
    jacobi_eigenvalues(scatter, d, ev);
    qsort(ev, d, sizeof *ev, desc_cmp);
    for (uint32_t i = 0; i < d; i++) total += ev[i];
    for (uint32_t nv = 0; nv <= d; nv++) {
        double rest = 0;
        for (uint32_t i = nv; i < d; i++) rest += ev[i];
        prt_cpca c;
        CHECK(prt_cpca_build(x, n, d, &(prt_cpca_desc){.clusters = 1, .vectors = nv}, &c) == BN_OK);
        CHECK_NEAR(c.sq_error, rest, 1e-5 * total);
        // The basis is orthonormal (rounded to float: u sqrt(D) per product, allowed 4x).
        for (uint32_t a = 0; a < nv; a++)
            for (uint32_t b = 0; b < nv; b++) {
                double dot = 0;
                for (uint32_t i = 0; i < d; i++) dot += (double)c.basis[a * d + i] * c.basis[b * d + i];
                CHECK_NEAR(dot, a == b ? 1.0 : 0.0, 4 * sqrt(d) * EPS_F);
            }
        prt_cpca_free(&c);
    }
    printf("  pca: 1 cluster, D = 6, n' = 0..6 against Jacobi (eigenvalues %.4g .. %.4g)\n", ev[0], ev[d - 1]);
    free(x);
}

static void test_refusals(void)
{
    float x[12] = {0};
    prt_cpca c;
    printf("  (four error lines expected)\n");
    CHECK(prt_cpca_build(x, 4, 3, &(prt_cpca_desc){.clusters = 0, .vectors = 1}, &c) == BN_EINPUT);
    CHECK(prt_cpca_build(x, 4, 3, &(prt_cpca_desc){.clusters = 5, .vectors = 1}, &c) == BN_EINPUT);
    CHECK(prt_cpca_build(x, 4, 3, &(prt_cpca_desc){.clusters = 2, .vectors = 4}, &c) == BN_EINPUT);
    CHECK(prt_cpca_build(x, 4, 3, &(prt_cpca_desc){.clusters = 1, .vectors = 3}, &c) == BN_OK); // all zero: no error, no NaN
    CHECK(c.sq_error == 0 && prt_cpca_rel_error(&c) == 0);
    prt_cpca_free(&c);
    uint32_t cl, nv;
    bool cg, vg;
    CHECK(prt_cpca_parse("cpca", &cl, &nv, &cg, &vg) && !cg && !vg && cl == PRT_CPCA_DEFAULT_CLUSTERS && nv == PRT_CPCA_DEFAULT_VECTORS);
    CHECK(prt_cpca_parse("cpca:16,0", &cl, &nv, &cg, &vg) && cg && vg && cl == 16 && nv == 0);
    CHECK(prt_cpca_parse("cpca:8", &cl, &nv, &cg, &vg) && cg && !vg && cl == 8);
    CHECK(!prt_cpca_parse("cpca:", &cl, &nv, &cg, &vg) && !prt_cpca_parse("cpca:4,", &cl, &nv, &cg, &vg) &&
          !prt_cpca_parse("cpca:-1,2", &cl, &nv, &cg, &vg) && !prt_cpca_parse("vq", &cl, &nv, &cg, &vg) &&
          !prt_cpca_parse("cpcax", &cl, &nv, &cg, &vg));
    CHECK(prt_cpca_build(x, 4, 3, &(prt_cpca_desc){.clusters = 1, .vectors = 65}, &c) == BN_EINPUT);
}

// The 16-bit form (prt_cpca_quantize) on random data: every record decodes to the vertex's cluster and to an int16 q
// whose float(q) s_cj is the weight the twin now holds; that weight is within s_cj / 2 (the rounding of q) plus the
// product's rounding (u |w^|) of the float one; each (cluster, vector) with a non-zero weight reaches |q| = 32767
// (s_cj is its largest |w| / 32767, not larger); with orthonormal basis vectors the reconstruction moves by exactly
// |w - w^|, so sqrt(sq_error) rises by at most sqrt(sum (w - w^)^2) (plus the float reconstruction's rounding, 1e-6 of
// |x|). C above 65536 is refused with one line; the ":q16" suffix is parsed off the spec.
static void test_q16(void)
{
    const uint32_t n = 400, d = 12, nv = 5, C = 7;
    float *x = random_data(n, d, 11);
    prt_cpca c, f;
    const prt_cpca_desc desc = {.clusters = C, .vectors = nv, .refine = 1};
    CHECK(prt_cpca_build(x, n, d, &desc, &c) == BN_OK && prt_cpca_build(x, n, d, &desc, &f) == BN_OK);
    prt_cpca_q16 q;
    CHECK(prt_cpca_quantize(&c, x, &q) == BN_OK);
    uint32_t bad_index = 0, bad_twin = 0, bad_bound = 0, most[7][5] = {{0}};
    double moved2 = 0;
    for (uint32_t p = 0; p < n; p++) {
        const uint16_t *rec = q.packed + (size_t)p * (1 + nv);
        bad_index += rec[0] != f.cluster[p];
        for (uint32_t j = 0; j < nv; j++) {
            int16_t v;
            memcpy(&v, &rec[1 + j], 2);
            const float s = q.scale[(size_t)f.cluster[p] * nv + j], wq = (float)v * s, w = f.weights[(size_t)p * nv + j];
            bad_twin += wq != c.weights[(size_t)p * nv + j];
            double e = fabs((double)wq - w);
            bad_bound += e > s / 2.0 + EPS_F * fabs(wq);
            moved2 += e * e;
            uint32_t a = (uint32_t)abs(v);
            if (a > most[f.cluster[p]][j]) most[f.cluster[p]][j] = a;
        }
    }
    uint32_t bad_scale = 0;
    for (uint32_t k = 0; k < C; k++)
        for (uint32_t j = 0; j < nv; j++) bad_scale += most[k][j] != 32767;
    CHECK(bad_index == 0 && bad_twin == 0, "%u indices, %u twin weights differ from the records", bad_index, bad_twin);
    CHECK(bad_bound == 0, "%u weights off by more than s / 2", bad_bound);
    CHECK(bad_scale == 0, "%u (cluster, vector) scales not the largest |w| / 32767", bad_scale);
    CHECK(c.sq_norm == f.sq_norm);
    double e32 = sqrt(f.sq_error), e16 = sqrt(c.sq_error);
    CHECK(e16 <= e32 + sqrt(moved2) + 1e-6 * sqrt(f.sq_norm), "16-bit error %.9g above %.9g + %.3g", e16, e32, sqrt(moved2));
    printf("  16-bit form, random 12-D, C = 7, n' = 5: relative error %.9g (f32 weights %.9g; weights moved by %.3g of |x|), %.2f bytes per "
           "vertex (f32 weights %.2f)\n", prt_cpca_rel_error(&c), prt_cpca_rel_error(&f), sqrt(moved2 / f.sq_norm), prt_cpca_q16_bytes(&c),
           prt_cpca_bytes(&c));
    prt_cpca_q16_free(&q);
    prt_cpca_free(&c), prt_cpca_free(&f);
    free(x);
    prt_cpca big = {.count = 70000, .clusters = 65537, .vectors = 1};
    int errors = log_error_count();
    printf("  (one error line expected)\n");
    CHECK(prt_cpca_quantize(&big, NULL, &q) == BN_EINPUT && log_error_count() == errors + 1 && !q.packed, "65537 clusters refused");
    char base[32];
    CHECK(prt_cpca_spec_q16("cpca:8,2:q16", base, sizeof base) && !strcmp(base, "cpca:8,2"));
    CHECK(prt_cpca_spec_q16("cpca:q16", base, sizeof base) && !strcmp(base, "cpca"));
    CHECK(!prt_cpca_spec_q16("cpca:8,2", base, sizeof base) && !strcmp(base, "cpca:8,2"));
    CHECK(!prt_cpca_spec_q16("cpca:8,2:q8", base, sizeof base));
}

// ---- real bakes, and the GPU against the C twin ------------------------------------------------------------

// The float forward-error bound of one row as the passes compute it (Higham's gamma_n = n u / (1 - n u) ~ n u): the
// projection sums `terms` products per vector (gamma_terms of sum_k |l_k| |y_k|), the shading n' + 1 more
// (gamma_{n'+1} of sum_j |w_j| |P_j|, the P_j carrying their own error times |w_j|). Both the twin (double) and the
// GPU's order of additions are within it of the exact value; FMA contraction only lowers it.
static double row_bound(const prt_cpca *c, const prt_cpca_layout *lay, const double (*light)[3], uint32_t p, uint32_t r, int ch)
{
    const uint32_t nv = c->vectors, k = c->cluster[p], d = c->dim, lc = lay->channels;
    double total = 0;
    for (uint32_t j = 0; j <= nv; j++) {
        const float *y = j == 0 ? c->mean + (size_t)k * d : c->basis + ((size_t)k * nv + j - 1) * d;
        double a = 0;
        for (uint32_t t = 0; t < lay->terms; t++) a += fabs(light[t][ch]) * fabs(y[(r * lay->terms + t) * lc + (lc == 3 ? (uint32_t)ch : 0)]);
        total += (j == 0 ? 1.0 : fabs(c->weights[(size_t)p * nv + j - 1])) * a;
    }
    return 2 * (lay->terms + nv + 2) * EPS_F * total;
}

static void gpu_against_twin(const prt_data *d, const prt_cpca *c, const prt_cpca_q16 *q, const prt_cpca_layout *lay, const char *what)
{
    const int order = (int)lround(sqrt(lay->terms));
    sh_coeffs light;
    sh_coeffs_zero(&light, order);
    prt_test_rng = 5;
    double l[SH_MAX_COEFFS][3];
    for (int k = 0; k < sh_count(order); k++)
        for (int ch = 0; ch < 3; ch++) light.c[k][ch] = l[k][ch] = (float)(prt_test_rand() * 2 - 0.5); // what the GPU holds
    scene sc;
    prt_test_floor_box(&sc);
    image env_img;
    CHECK(image_alloc(&env_img, 8, 4, "test env") == BN_OK);
    for (uint32_t i = 0; i < 8 * 4 * 4; i++) env_img.px[i] = 1.0f;
    gpu_scene gs;
    gpu_environment env;
    CHECK(gpu_scene_create(&ctx, &sc, &gs) == BN_OK);
    CHECK(gpu_environment_create(&ctx, &env_img, 1.0f, &env) == BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0, 2, 4), v3(0, 0, 0), 0.8f, 48, 48, 0.05f, 20);
    prt_cpca_renderer pr;
    CHECK(prt_cpca_renderer_create(&ctx, &d->mesh, c, q, lay, &(prt_render_settings){.width = 48, .height = 48, .timer_slots = 1}, &pr) == BN_OK);
    prt_cpca_renderer_set_lighting(&pr, &light);
    for (int frame = 0; frame < 2; frame++) { // the second frame rewrites what the first's draws read (sync validation)
        VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.prt_cpca");
        gpu_timer_frame_begin(&ctx, &pr.base.timer, cmd);
        prt_cpca_record(&ctx, cmd, &pr, &gs, &env, &cam);
        CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    }
    const uint32_t nv = d->mesh.vertex_count, stride = PRT_SHADED_STRIDE(pr.base.glossy, (uint32_t)order), R = lay->rows;
    float *sh = malloc((size_t)nv * stride * 16);
    CHECK(gpu_buffer_readback(&ctx, &pr.base.shaded, 0, sh, (uint64_t)nv * stride * 16) == BN_OK);
    double *proj = malloc((size_t)c->clusters * (1 + c->vectors) * R * 3 * sizeof *proj), *row = malloc(R * 3 * sizeof *row);
    prt_cpca_project(c, lay, (const double(*)[3])l, proj);
    float *rec = malloc(c->dim * sizeof *rec);
    uint32_t bad = 0, bad_s = 0, bad_dot = 0;
    double worst = 0;
    for (uint32_t p = 0; p < nv; p++) {
        prt_cpca_shade(c, lay, proj, p, row);
        prt_cpca_reconstruct(c, p, rec);
        for (uint32_t r = 0; r < R; r++)
            for (int ch = 0; ch < 3; ch++) {
                double tol = row_bound(c, lay, (const double(*)[3])l, p, r, ch) + 1e-30;
                double gpu = sh[((size_t)p * stride + (r == 0 ? 0 : 1 + r)) * 4 + ch], e = fabs(gpu - row[r * 3 + ch]);
                if (e > tol) bad++;
                if (e / tol > worst) worst = e / tol;
                // The twin against the dot product of the (float) reconstruction: |x~| rounding u per entry, plus the twin's.
                double dot = 0, adot = 0;
                for (uint32_t t = 0; t < lay->terms; t++) {
                    double y = rec[(r * lay->terms + t) * lay->channels + (lay->channels == 3 ? (uint32_t)ch : 0)];
                    dot += l[t][ch] * y, adot += fabs(l[t][ch] * y);
                }
                if (fabs(dot - row[r * 3 + ch]) > 2 * EPS_F * adot + tol) bad_dot++;
            }
        if (R == 1) continue;
        // S = sum_j c_j Y_j(o) towards the camera, Y by sh_eval_f (the shader's float recurrence, the same operations):
        // the c_j's bounds carried by |Y_j|, plus gamma_{L^2} of sum |c_j Y_j| and a few ulps of Y from normalize().
        float dir[3] = {cam.position.x - d->mesh.positions[3 * p], cam.position.y - d->mesh.positions[3 * p + 1],
                        cam.position.z - d->mesh.positions[3 * p + 2]};
        float len = sqrtf(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
        for (int i = 0; i < 3; i++) dir[i] /= len;
        float y[SH_MAX_COEFFS];
        sh_eval_f(order, dir, y);
        for (int ch = 0; ch < 3; ch++) {
            double s = 0, as = 0, tol = 0;
            for (uint32_t j = 0; j + 1 < R; j++) {
                s += row[(1 + j) * 3 + ch] * y[j], as += fabs(row[(1 + j) * 3 + ch] * y[j]);
                tol += fabs(y[j]) * row_bound(c, lay, (const double(*)[3])l, p, 1 + j, ch);
            }
            tol += 2 * (lay->terms + 8) * EPS_F * as + 1e-30;
            if (fabs(sh[((size_t)p * stride + 1) * 4 + ch] - s) > tol) bad_s++;
        }
    }
    CHECK(bad == 0, "%s: %u GPU rows outside the float bound of the C twin (worst %.3g of it)", what, bad, worst);
    CHECK(bad_s == 0, "%s: %u vertices' S outside its bound", what, bad_s);
    CHECK(bad_dot == 0, "%s: %u twin rows differ from the reconstruction's dot product", what, bad_dot);
    printf("  %s%s: GPU = C twin on %u vertices x %u rows, C = %u, n' = %u (worst %.3g of the float bound)\n", what, q ? " (16-bit)" : "", nv,
           R, c->clusters, c->vectors, worst);
    free(sh), free(proj), free(row), free(rec);
    prt_cpca_renderer_destroy(&ctx, &pr);
    gpu_environment_destroy(&ctx, &env);
    gpu_scene_destroy(&ctx, &gs);
    image_free(&env_img);
    scene_free(&sc);
}

static void real_bake(prt_transport t, int order, int bounces, const char *what)
{
    scene sc;
    prt_test_floor_box(&sc);
    prt_settings s;
    prt_settings_default(&s, t);
    s.order = order, s.bounces = bounces, s.rays = 64, s.max_edge_m = 0;
    prt_data d = {0};
    CHECK(prt_bake_scene(&ctx, &sc, &s, &(prt_bake_desc){.quiet = true}, &d, NULL) == BN_OK);
    prt_cpca_layout lay;
    float *x = prt_cpca_vectors(&d, order, &lay);
    const uint32_t dim = prt_cpca_dim(&lay), nv = d.mesh.vertex_count;
    check_exact(x, nv, dim, 8, what);
    // The error against n' on the same LBG clusters (refine 0: nested PCA subspaces, so it cannot rise beyond the
    // float residual's rounding, 1e-5 of the total), and iterative CPCA never worse than its start.
    static const uint32_t ns[] = {0, 1, 2, 4, 8, 16};
    double prev = INFINITY;
    printf("  %s (%u vertices, D = %u), 16 clusters: relative error", what, nv, dim);
    for (size_t i = 0; i < sizeof ns / sizeof *ns && ns[i] <= dim; i++) {
        prt_cpca a, b;
        CHECK(prt_cpca_build(x, nv, dim, &(prt_cpca_desc){.clusters = 16, .vectors = ns[i]}, &a) == BN_OK);
        CHECK(prt_cpca_build(x, nv, dim, &(prt_cpca_desc){.clusters = 16, .vectors = ns[i], .refine = 4}, &b) == BN_OK);
        CHECK(a.sq_error <= prev + 1e-5 * a.sq_norm, "%s: n' = %u raises the error: %.6g after %.6g", what, ns[i], a.sq_error, prev);
        CHECK(b.sq_error <= a.sq_error + 1e-5 * a.sq_norm, "%s: n' = %u: refinement raised the error %.6g -> %.6g", what, ns[i], a.sq_error,
              b.sq_error);
        printf(" n'=%u %.3g (refined %.3g)", ns[i], prt_cpca_rel_error(&a), prt_cpca_rel_error(&b));
        prev = a.sq_error;
        prt_cpca_free(&a), prt_cpca_free(&b);
    }
    printf("\n");
    static const uint32_t gv[] = {0, 3};
    for (int i = 0; i < 2; i++) {
        prt_cpca c;
        CHECK(prt_cpca_build(x, nv, dim, &(prt_cpca_desc){.clusters = 8, .vectors = gv[i], .refine = 2}, &c) == BN_OK);
        gpu_against_twin(&d, &c, NULL, &lay, what);
        // The 16-bit form (packed records, int16 weights and their scales on the GPU) against its twin: c with the
        // dequantized weights.
        prt_cpca_q16 q;
        CHECK(prt_cpca_quantize(&c, x, &q) == BN_OK);
        gpu_against_twin(&d, &c, &q, &lay, what);
        prt_cpca_q16_free(&q);
        if (i == 0) { // per-pixel shading is refused with one line
            prt_cpca_renderer pr;
            printf("  (one error line expected)\n");
            CHECK(prt_cpca_renderer_create(&ctx, &d.mesh, &c, NULL, &lay, &(prt_render_settings){.width = 8, .height = 8, .shading = PRT_SHADING_PIXEL,
                                                                                          .timer_slots = 1}, &pr) == BN_EINPUT);
        }
        prt_cpca_free(&c);
    }
    free(x);
    prt_data_free(&d);
    scene_free(&sc);
}

static void test_real_bakes(void)
{
    real_bake(PRT_SHADOWED, 3, 0, "shadowed order 3");
    real_bake(PRT_INTERREFLECTED, 3, 1, "interreflected order 3 (rgb)");
    real_bake(PRT_GLOSSY, 2, 0, "glossy order 2");
}

int main(int argc, char **argv)
{
    (void)argc, (void)argv;
    test_exact_random();
    test_kmeans();
    test_pca();
    test_refusals();
    test_q16();
    gpu_test_init(&ctx, true);
    test_real_bakes();
    gpu_test_finish(&ctx);
    return check_report();
}
