// The Haar transport bake (src/passes/prt_haar_bake.h, prt_haar.h) on lavapipe with validation, at R = 8 on a floor
// under a floating box (313 vertices): GPU rows against the C twin, the unshadowed plane against the texel sum and
// pi, one bright texel, the box's shadow, thresholding and quantization against basis.h's bounds, batching.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "basis/basis.h"
#include "gpu_test.h"
#include "passes/prt_haar_bake.h"
#include "rt/bvh.h"
#include "support/haar_bound.h"
#include "scene/build.h"
#include "test_prt_common.h"

static gpu_context ctx;
static const double EPS_F = 0x1.0p-24; // half an ulp of 1 in float

static prt_haar_settings settings(prt_transport t, double energy_drop, int bits)
{
    prt_haar_settings s;
    prt_haar_settings_default(&s, t);
    s.cube_size = 8, s.energy_drop = energy_drop, s.bits = bits, s.max_edge_m = 0, s.max_vertices = 0;
    return s;
}

// cpu_transform: the rows' transform on the CPU in double (the former path; else on the GPU, forced), for the checks whose tolerance is per
// texel; the GPU transform's float rounding against it is test_prt_haar_transform's.
static void bake_on(const scene *sc, const prt_haar_settings *s, uint32_t batch, bool cpu_transform, prt_haar_data *out)
{
    prt_haar_bake_stats st;
    CHECK(prt_haar_bake_scene(&ctx, sc, s, &(prt_haar_bake_desc){.quiet = true, .batch_vertices = batch,
                                                                 .transform = cpu_transform ? PRT_BAKE_CPU : PRT_BAKE_GPU},
                              out, &st) == BN_OK);
    CHECK(out->mesh.vertex_count == 313 && out->coeff_count == 384 && out->channels == 1);
    CHECK(st.transform_on_gpu == !cpu_transform);
}

static void bake(const scene *sc, const prt_haar_settings *s, uint32_t batch, prt_haar_data *out) { bake_on(sc, s, batch, false, out); }

// The float rounding of the GPU transform (support/haar_bound.h): |dc| <= gamma_{6L} |H| |f| componentwise, and for
// f >= 0 a level maps a block's energy e to at most e (average) + 3 e (details) (each output is its sum over 2, and
// (a + b + c + d)^2 <= 4 (a^2 + b^2 + c^2 + d^2)), so || |H| f || <= sqrt(3 L + 1) ||f||; with f_t <= Omega_t,
// ||dc|| <= gamma_{6L} sqrt(3 L + 1) sqrt(sum Omega_t^2). At R = 8: L = 3.
static double transform_bound(double sum_o2) { return haar_bound_gamma(8) * sqrt(3 * 3 + 1) * sqrt(sum_o2); }

// Vertex v's row scattered into a dense vector.
static void dense_row(const prt_haar_data *d, uint32_t v, double *row)
{
    memset(row, 0, d->coeff_count * sizeof *row);
    for (uint64_t e = d->row_start[v]; e < d->row_start[v + 1]; e++) row[d->index[e]] = d->value[e];
}

static double dot(const double *a, const double *b, uint32_t n)
{
    double s = 0;
    for (uint32_t i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

static double norm(const double *a, uint32_t n) { return sqrt(dot(a, a, n)); }

static uint32_t vertex_at(const prt_mesh *m, float x, float y, float z, float ny)
{
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        const float *p = m->positions + 3 * (size_t)v;
        if (fabsf(p[0] - x) < 1e-6f && fabsf(p[1] - y) < 1e-6f && fabsf(p[2] - z) < 1e-6f && m->normals[3 * v + 1] == ny) return v;
    }
    return UINT32_MAX;
}

// GPU rows against the C twin. The twin computes max(0, n.w_t) Omega_t in double from the double w_t and Omega_t;
// the GPU in float from their float roundings, then both are transformed in double, so the rows differ by the GPU's
// field error (orthonormal transform: the same L2 norm). Per texel, with u = EPS_F the unit roundoff: the float dot
// of 3 terms errs by <= 3u (sum |n_i w_i| <= 1), w's rounding moves n.w by <= u, Omega's rounding and the product
// add 2u relative: |dT_t| <= 6u Omega_t, bounded by 12u Omega_t (a factor 2 to spare); and each side stores its
// coefficients as floats (<= u |c_i| each); the GPU's float transform adds transform_bound. A shadow ray that
// grazes an edge may see another visibility on the two sides: vertices beyond the bound are counted, at most 2 %.
static void test_twin(const scene *sc, basis *b)
{
    prt_transport ts[2] = {PRT_UNSHADOWED, PRT_SHADOWED};
    uint32_t n = b->coeff_count;
    double sum_o2 = 0;
    for (uint32_t t = 0; t < n; t++) sum_o2 += basis_texel_sr(b, t) * basis_texel_sr(b, t);
    double *g = malloc(n * sizeof *g), *c = malloc(n * sizeof *c);
    for (int k = 0; k < 2; k++) {
        prt_haar_settings s = settings(ts[k], 0, 0);
        prt_haar_data gd, cd = {0};
        bake(sc, &s, 0, &gd);
        CHECK(prt_mesh_build(sc, 0, 0, &cd.mesh) == BN_OK);
        CHECK(prt_haar_cpu_bake(&cd, &s) == BN_OK);
        uint32_t off = 0;
        double worst = 0;
        for (uint32_t v = 0; v < gd.mesh.vertex_count; v++) {
            dense_row(&gd, v, g), dense_row(&cd, v, c);
            double diff = 0;
            for (uint32_t i = 0; i < n; i++) diff += (g[i] - c[i]) * (g[i] - c[i]);
            diff = sqrt(diff);
            double tol = 12 * EPS_F * sqrt(sum_o2) + 2 * EPS_F * norm(c, n) + transform_bound(sum_o2);
            if (diff > tol) off++;
            else worst = fmax(worst, diff / tol);
        }
        printf("%s: GPU vs C twin: %u of %u rows beyond the rounding bound, the rest within %.2f of it\n", prt_transport_name(ts[k]),
               off, gd.mesh.vertex_count, worst);
        CHECK(off <= (ts[k] == PRT_UNSHADOWED ? 0 : gd.mesh.vertex_count / 50), "%u rows off", off);
        prt_haar_data_free(&gd), prt_haar_data_free(&cd);
    }
    free(g), free(c);
}

// Unshadowed floor under constant radiance 1: the dot product with the transform of the constant map is
// sum_t max(0, n.w_t) Omega_t (Parseval), the cube quadrature of int max(0, n.w) dw = pi. GPU against that texel sum
// in double: the per-texel bound of test_twin summed, 12 EPS_F sum Omega_t (4 pi), plus the float storage of the
// coefficients (EPS_F sum |l_i c_i|), plus the GPU transform's rounding: l is R on the six scaling coefficients and 0
// elsewhere, and for f >= 0 the bound on a face's scaling coefficient is gamma_{6L} sum_face f / R, so the dot product
// moves by at most gamma_{6L} sum_t f_t = gamma_{6L} times the texel sum. The texel sum against pi: the midpoint rule's error (the horizon of n = +Y runs
// along texel edges, so the integrand is smooth on every texel): measured 5.2e-3 relative at R = 8, bounded at 1 %.
static void test_constant_plane(const scene *sc, basis *b)
{
    uint32_t n = b->coeff_count;
    double *one = malloc(n * sizeof *one), *l = malloc(n * sizeof *l), *row = malloc(n * sizeof *row);
    for (uint32_t t = 0; t < n; t++) one[t] = 1;
    basis_project(b, BASIS_LIGHT, one, 1, l);
    double sum = 0;
    for (uint32_t t = 0; t < n; t++) {
        double w[3];
        basis_texel_dir(b, t, w);
        sum += fmax(0, w[1]) * basis_texel_sr(b, t);
    }
    printf("unshadowed plane, R = 8: texel sum %.9f, pi %.9f, quadrature error %.3e relative\n", sum, M_PI, fabs(sum - M_PI) / M_PI);
    CHECK(fabs(sum - M_PI) < 0.01 * M_PI);
    prt_haar_settings s = settings(PRT_UNSHADOWED, 0, 0);
    prt_haar_data d;
    bake(sc, &s, 0, &d);
    uint32_t checked = 0;
    double worst = 0;
    for (uint32_t v = 0; v < d.mesh.vertex_count; v++) {
        if (d.mesh.positions[3 * v + 1] != 0 || d.mesh.normals[3 * v + 1] != 1) continue; // the floor's vertices
        dense_row(&d, v, row);
        double abs_sum = 0;
        for (uint32_t i = 0; i < n; i++) abs_sum += fabs(l[i] * row[i]);
        double got = dot(l, row, n), tol = 12 * EPS_F * 4 * M_PI + EPS_F * abs_sum + haar_bound_gamma(8) * sum;
        CHECK(fabs(got - sum) <= tol, "vertex %u: %.9g vs %.9g", v, got, sum);
        worst = fmax(worst, fabs(got - sum));
        checked++;
    }
    printf("unshadowed plane: %u floor vertices, GPU dot vs texel sum within %.2e\n", checked, worst);
    CHECK(checked == 289);
    prt_haar_data_free(&d);
    free(one), free(l), free(row);
}

// One bright texel k (radiance 1 there, 0 elsewhere) lights vertex v by exactly T_k = V(w_k) max(0, n.w_k) Omega_k:
// against the C twin's field value (shadow flips excluded by comparing where the twin's row matches, test_twin),
// within the rounding of test_twin's per-texel bound plus the coefficients' float storage. The box's shadow: from the
// floor vertex at the origin every +Y-face texel is blocked (T = 0) and every other upward texel is lit. Per-texel
// bounds: the rows' transform on the CPU (bake_on); the GPU transform's own rounding spreads over the whole row.
static void test_bright_texel_and_shadow(const scene *sc, basis *b)
{
    uint32_t n = b->coeff_count, r = b->cube_size;
    prt_haar_settings s = settings(PRT_SHADOWED, 0, 0);
    prt_haar_data d;
    bake_on(sc, &s, 0, true, &d);
    float *table;
    CHECK(prt_haar_texel_table(r, &table) == BN_OK);
    rt_bvh bvh;
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "test", .positions = d.mesh.positions, .vertex_count = d.mesh.vertex_count,
                                             .indices = d.mesh.indices, .tri_count = d.mesh.index_count / 3}) == BN_OK);
    double *e = calloc(n, sizeof *e), *l = malloc(n * sizeof *l), *row = malloc(n * sizeof *row), *field = malloc(n * sizeof *field);
    uint32_t o = vertex_at(&d.mesh, 0, 0, 0, 1), lit = 0, blocked = 0, mismatched = 0;
    CHECK(o != UINT32_MAX);
    uint32_t texels[] = {0, 37, 2 * r * r + 27, 2 * r * r + 3, 4 * r * r + 9, 5 * r * r + 60, 3 * r * r + 5, r * r + 44};
    for (uint32_t v = 0; v < d.mesh.vertex_count; v += (v == o ? 1 : 7)) {
        dense_row(&d, v, row);
        prt_haar_cpu_field(&d.mesh, &bvh, b, PRT_SHADOWED, table, v, field);
        for (size_t q = 0; q < sizeof texels / sizeof *texels; q++) {
            uint32_t k = texels[q];
            e[k] = 1;
            basis_project(b, BASIS_LIGHT, e, 1, l);
            e[k] = 0;
            double abs_sum = 0;
            for (uint32_t i = 0; i < n; i++) abs_sum += fabs(l[i] * row[i]);
            double got = dot(l, row, n), tol = 12 * EPS_F * basis_texel_sr(b, k) + EPS_F * abs_sum + 1e-15;
            mismatched += fabs(got - field[k] * basis_texel_sr(b, k)) > tol;
            double w[3];
            basis_texel_dir(b, k, w);
            if (field[k] > 0) lit++;
            else if (w[0] * d.mesh.normals[3 * v] + w[1] * d.mesh.normals[3 * v + 1] + w[2] * d.mesh.normals[3 * v + 2] > 0) blocked++;
        }
    }
    printf("bright texel: %u lit and %u shadowed (vertex, texel) pairs checked, %u off\n", lit, blocked, mismatched);
    CHECK(mismatched <= 1 && lit > 20 && blocked > 5, "%u off, %u lit, %u blocked", mismatched, lit, blocked);
    // The shadow under the box, on the reconstructed row of the vertex at the origin.
    dense_row(&d, o, row);
    basis_reconstruct(b, BASIS_LIGHT, row, 1, field); // the plain inverse: the Omega-weighted field
    uint32_t top_bad = 0, side_bad = 0;
    double tmax = 0;
    for (uint32_t t = 0; t < n; t++) tmax = fmax(tmax, basis_texel_sr(b, t));
    for (uint32_t t = 0; t < n; t++) {
        double w[3];
        basis_texel_dir(b, t, w);
        double want = t / (r * r) == 2 || w[1] <= 0 ? 0 : w[1] * basis_texel_sr(b, t);
        // The GPU's bound per texel (test_twin) plus the float storage of the coefficients: <= EPS_F ||row|| per texel
        // (orthonormal inverse), doubled for the double rounding of the inverse.
        if (fabs(field[t] - want) > 12 * EPS_F * tmax + 2 * EPS_F * norm(row, n)) ++*(t / (r * r) == 2 ? &top_bad : &side_bad);
    }
    printf("box shadow at the origin: %u of %u +Y texels not zero, %u other texels off V cos Omega\n", top_bad, r * r, side_bad);
    CHECK(top_bad == 0 && side_bad == 0);
    rt_bvh_finish(&bvh);
    free(table), free(e), free(l), free(row), free(field);
    prt_haar_data_free(&d);
}

// A fixed positive lighting vector: a random map in [0, 1) per texel, transformed.
static void random_light(basis *b, double *l)
{
    uint32_t n = b->coeff_count;
    double *f = malloc(n * sizeof *f);
    uint64_t x = 0x9E3779B97F4A7C15ull;
    for (uint32_t t = 0; t < n; t++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        f[t] = (double)(x >> 11) * 0x1.0p-53;
    }
    basis_project(b, BASIS_LIGHT, f, 1, l);
    free(f);
}

// Thresholding: against the unthresholded row, the dot product moves by at most sqrt(energy_drop) ||L|| ||T||
// (basis.h; plus the float storage of both rows, EPS_F sum |L_i T_i| each), the dropped part's norm grows and the
// entry count falls monotonically with energy_drop. Quantization: within basis_row_quant_bound of the f32 row at the
// same threshold (same entries), plus the float rounding of both. Batching changes nothing (bit-identical).
static void test_threshold_quant(const scene *sc, basis *b)
{
    uint32_t n = b->coeff_count;
    double drops[] = {0, 1e-4, 1e-3, 1e-2, 1e-1};
    const int nd = sizeof drops / sizeof *drops;
    prt_haar_data d[5], q8, q16, batched;
    for (int i = 0; i < nd; i++) {
        prt_haar_settings s = settings(PRT_SHADOWED, drops[i], 0);
        bake(sc, &s, 0, &d[i]);
    }
    prt_haar_settings s = settings(PRT_SHADOWED, 1e-3, 8);
    bake(sc, &s, 0, &q8);
    s.bits = 16;
    bake(sc, &s, 0, &q16);
    s = settings(PRT_SHADOWED, 0, 0);
    bake(sc, &s, 7, &batched);
    CHECK(batched.entry_count == d[0].entry_count && !memcmp(batched.row_start, d[0].row_start, 314 * 8) &&
          !memcmp(batched.index, d[0].index, d[0].entry_count * 4) && !memcmp(batched.value, d[0].value, d[0].entry_count * 4),
          "batches of 7 vertices differ from one batch");
    double *l = malloc(n * sizeof *l), *t0 = malloc(n * sizeof *t0), *ti = malloc(n * sizeof *ti);
    random_light(b, l);
    double ln = norm(l, n);
    uint32_t bound_fail = 0, mono_fail = 0, quant_fail[2] = {0, 0};
    double worst_q[2] = {0, 0};
    for (uint32_t v = 0; v < d[0].mesh.vertex_count; v++) {
        dense_row(&d[0], v, t0);
        double tn = norm(t0, n), ref = dot(l, t0, n), prev_norm = 0, abs_sum = 0;
        for (uint32_t k = 0; k < n; k++) abs_sum += fabs(l[k] * t0[k]);
        uint64_t prev_count = UINT64_MAX;
        for (int i = 1; i < nd; i++) {
            dense_row(&d[i], v, ti);
            double err = fabs(dot(l, ti, n) - ref), dn = 0;
            for (uint32_t k = 0; k < n; k++) dn += (ti[k] - t0[k]) * (ti[k] - t0[k]);
            dn = sqrt(dn);
            bound_fail += err > sqrt(drops[i]) * ln * tn + 2 * EPS_F * abs_sum;
            uint64_t count = d[i].row_start[v + 1] - d[i].row_start[v];
            mono_fail += count > prev_count || dn + 2 * EPS_F * tn < prev_norm;
            prev_count = count, prev_norm = dn;
        }
        // Quantized rows against the f32 row at energy_drop 1e-3 (d[2]).
        const prt_haar_data *qs[2] = {&q8, &q16};
        for (int k = 0; k < 2; k++) {
            const prt_haar_data *qd = qs[k];
            uint64_t a = qd->row_start[v], e_end = qd->row_start[v + 1];
            if (e_end - a != d[2].row_start[v + 1] - d[2].row_start[v]) {
                quant_fail[k]++;
                continue;
            }
            double got = 0, f32 = 0, lsum = 0, asum = 0;
            for (uint64_t e = a; e < e_end; e++) {
                uint32_t i = qd->index[e];
                got += l[i] * qd->value[e];
                f32 += l[i] * d[2].value[d[2].row_start[v] + (e - a)];
                lsum += fabs(l[i]);
                asum += fabs(l[i] * qd->value[e]);
            }
            int qmax = basis_row_qmax(qd->settings.bits);
            double bound = (double)qd->scale[v] / (2 * qmax) * lsum + 2 * EPS_F * asum + 1e-15;
            quant_fail[k] += fabs(got - f32) > bound;
            worst_q[k] = fmax(worst_q[k], fabs(got - f32) / bound);
        }
    }
    printf("threshold: entries per vertex");
    for (int i = 0; i < nd; i++) printf(" %.1f (drop %g)", (double)d[i].entry_count / d[i].mesh.vertex_count, drops[i]);
    printf("; quantized dot within %.2f (8 bits), %.2f (16 bits) of the bound\n", worst_q[0], worst_q[1]);
    CHECK(bound_fail == 0 && mono_fail == 0, "%u bound, %u monotonicity failures", bound_fail, mono_fail);
    CHECK(quant_fail[0] == 0 && quant_fail[1] == 0, "%u / %u quantization failures", quant_fail[0], quant_fail[1]);
    CHECK(d[4].entry_count < d[0].entry_count);
    CHECK(prt_haar_bytes_per_vertex(&q8) < prt_haar_bytes_per_vertex(&q16) &&
          prt_haar_bytes_per_vertex(&q16) < prt_haar_bytes_per_vertex(&d[2]));
    for (int i = 0; i < nd; i++) prt_haar_data_free(&d[i]);
    prt_haar_data_free(&q8), prt_haar_data_free(&q16), prt_haar_data_free(&batched);
    free(l), free(t0), free(ti);
}

static bool same_rows(const prt_haar_data *a, const prt_haar_data *b)
{
    uint32_t v = a->mesh.vertex_count;
    bool same = v == b->mesh.vertex_count && a->entry_count == b->entry_count && a->coeff_count == b->coeff_count &&
                a->settings.bits == b->settings.bits && !memcmp(a->row_start, b->row_start, (v + 1) * 8ull) &&
                !memcmp(a->index, b->index, a->entry_count * 4) && !memcmp(a->value, b->value, a->entry_count * 4) &&
                !memcmp(a->mesh.positions, b->mesh.positions, v * 12ull) && !memcmp(a->mesh.normals, b->mesh.normals, v * 12ull) &&
                a->mesh.index_count == b->mesh.index_count && !memcmp(a->mesh.indices, b->mesh.indices, a->mesh.index_count * 4ull);
    if (same && a->settings.bits)
        same = !memcmp(a->code, b->code, a->entry_count * 2) && !memcmp(a->scale, b->scale, v * 4ull);
    return same;
}

static uint8_t *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    *size = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *b = malloc(*size);
    if (fread(b, 1, *size, f) != *size) *size = 0;
    fclose(f);
    return b;
}

static void spit(const char *path, const uint8_t *b, size_t size)
{
    FILE *f = fopen(path, "wb");
    fwrite(b, 1, size, f);
    fclose(f);
}

// The cache: a round trip gives the same rows and mesh bit for bit (and writing what was read gives the same file);
// one changed byte anywhere (header or data) -> corrupt; truncation -> corrupt; each other setting or another scene
// -> stale; no file -> missing.
static void test_cache(const scene *sc)
{
    mkdir(BOUNCE_TEST_TMP, 0755);
    const char *path = BOUNCE_TEST_TMP "/haar.prth", *path2 = BOUNCE_TEST_TMP "/haar2.prth", *bad = BOUNCE_TEST_TMP "/haar_bad.prth";
    int bits_cases[3] = {0, 8, 16};
    for (int k = 0; k < 3; k++) {
        prt_haar_settings s = settings(PRT_SHADOWED, 1e-3, bits_cases[k]);
        prt_haar_data d, r, r2;
        bake(sc, &s, 0, &d);
        CHECK(prt_haar_cache_write(path, &d, true) == BN_OK);
        char why[256] = "";
        CHECK(prt_haar_cache_read(path, sc, &s, &r, why, sizeof why) == PRT_CACHE_OK, "%s", why);
        CHECK(same_rows(&d, &r), "bits %d: the round trip changed the rows", bits_cases[k]);
        CHECK(prt_haar_cache_write(path2, &r, true) == BN_OK);
        size_t n1 = 0, n2 = 0;
        uint8_t *b1 = slurp(path, &n1), *b2 = slurp(path2, &n2);
        CHECK(b1 && b2 && n1 == n2 && !memcmp(b1, b2, n1), "bits %d: rewriting the read cache changed the file", bits_cases[k]);
        CHECK(prt_haar_cache_read(path2, sc, &s, &r2, why, sizeof why) == PRT_CACHE_OK);
        prt_haar_data_free(&r2);
        // One flipped byte at spread positions, header and data.
        size_t pos[] = {0, 9, 40, 130, 255, 256, n1 / 3, n1 / 2, n1 - 1};
        for (size_t i = 0; i < sizeof pos / sizeof *pos; i++) {
            b1[pos[i]] ^= 0x20;
            spit(bad, b1, n1);
            b1[pos[i]] ^= 0x20;
            prt_haar_data x;
            CHECK(prt_haar_cache_read(bad, sc, &s, &x, why, sizeof why) == PRT_CACHE_CORRUPT, "byte %zu", pos[i]);
        }
        spit(bad, b1, n1 - 8);
        prt_haar_data x;
        CHECK(prt_haar_cache_read(bad, sc, &s, &x, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "truncated"), "%s", why);
        prt_haar_settings other[6] = {s, s, s, s, s, s};
        other[0].transport = PRT_UNSHADOWED, other[1].cube_size = 16, other[2].energy_drop = 1e-4, other[3].bits = bits_cases[(k + 1) % 3];
        other[4].max_edge_m = 0.5f, other[5].max_vertices = 5000;
        for (int o = 0; o < 6; o++) {
            CHECK(prt_haar_cache_read(path, sc, &other[o], &x, why, sizeof why) == PRT_CACHE_STALE, "setting %d", o);
            CHECK(strstr(why, "other settings") != NULL, "%s", why);
        }
        scene sc2;
        scene_builder bd;
        scene_builder_init(&bd, "other");
        scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
        scene_builder_add_quad(&bd, "floor", scene_builder_add_material(&bd, &mt), v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 2, 2);
        scene_builder_finish(&bd, &sc2);
        CHECK(prt_haar_cache_read(path, &sc2, &s, &x, why, sizeof why) == PRT_CACHE_STALE && strstr(why, "another scene"), "%s", why);
        scene_free(&sc2);
        free(b1), free(b2);
        prt_haar_data_free(&d), prt_haar_data_free(&r);
    }
    prt_haar_data x;
    char why[256];
    remove(bad);
    CHECK(prt_haar_cache_read(bad, sc, &(prt_haar_settings){0}, &x, why, sizeof why) == PRT_CACHE_MISSING);
    printf("cache: round trips bit-identical (f32, 8, 16 bits); damaged, truncated, stale and missing files detected\n");
}

// Settings the bake refuses, one error line each.
static void test_refusals(const scene *sc)
{
    prt_haar_settings bad[4] = {settings(PRT_SHADOWED, 0, 0), settings(PRT_SHADOWED, 1.0, 0), settings(PRT_SHADOWED, 0, 4),
                                settings(PRT_GLOSSY, 0, 0)};
    bad[0].cube_size = 12;
    for (int i = 0; i < 4; i++) {
        int errors = log_error_count();
        prt_haar_data d;
        CHECK(prt_haar_bake_scene(&ctx, sc, &bad[i], &(prt_haar_bake_desc){.quiet = true}, &d, NULL) == BN_EINPUT);
        CHECK(log_error_count() == errors + 1);
    }
}

// ---- measure mode (docs/wavelets.md "Haar bake: measured"): `test_prt_haar_bake measure R` bakes prt-object (no
// subdivision) at cube size R, f32 and unthresholded, and reports per threshold and code size the mean stored bytes
// per vertex and the error each costs against that row: the dot product under the generated sky (luminance of
// `sky`, projected at R), as sum |error| / sum |reference| over vertices and the 95th percentile of the per-vertex
// relative error (vertices whose reference is at least 1 % of the mean). The rows are thresholded and quantized
// from the baked f32 row with the functions the bake uses (basis_row_sparsify, basis_row_quantize).
#include "image/envmap.h"
static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static int measure(uint32_t r)
{
    gpu_test_init(&ctx, false);
    scene sc;
    CHECK(scene_builtin("prt-object", &sc) == BN_OK);
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = r, .what = "measure"}) == BN_OK);
    uint32_t n = b.coeff_count;
    image ll;
    CHECK(envmap_open("sky", 1024, &ll) == BN_OK);
    double *rgb = malloc(3 * (size_t)n * sizeof *rgb), *lum = malloc(n * sizeof *lum), *l = malloc(n * sizeof *l);
    CHECK(basis_field_from_latlong(&b, &ll, "sky", rgb) == BN_OK);
    for (uint32_t t = 0; t < n; t++) lum[t] = 0.2126 * rgb[3 * t] + 0.7152 * rgb[3 * t + 1] + 0.0722 * rgb[3 * t + 2];
    basis_project(&b, BASIS_LIGHT, lum, 1, l);
    prt_haar_settings s = settings(PRT_SHADOWED, 0, 0);
    s.cube_size = r;
    prt_haar_data d;
    prt_haar_bake_stats st;
    CHECK(prt_haar_bake_scene(&ctx, &sc, &s, &(prt_haar_bake_desc){.quiet = true}, &d, &st) == BN_OK);
    uint32_t nv = d.mesh.vertex_count;
    printf("prt-object, R = %u: %u vertices, bake %.2f s (rays %.2f s, rows %.2f s), %.3g M rays, %.3g M rays/s; dense f32 row %u bytes\n",
           r, nv, st.total_s, st.trace_s, st.rows_s, st.rays / 1e6, st.rays / 1e6 / st.trace_s, n * 4);
    double *ref = malloc(nv * sizeof *ref), *row = malloc(n * sizeof *row), *rel = malloc(nv * sizeof *rel), mean = 0;
    for (uint32_t v = 0; v < nv; v++) {
        dense_row(&d, v, row);
        ref[v] = dot(l, row, n), mean += fabs(ref[v]) / nv;
    }
    double drops[] = {0, 1e-5, 1e-4, 1e-3, 1e-2};
    int bits[] = {0, 16, 8};
    printf("| threshold | bits | entries/vertex | bytes/vertex | sum abs err / sum ref | p95 rel err |\n|---|---|---|---|---|---|\n");
    for (size_t i = 0; i < sizeof drops / sizeof *drops; i++)
        for (size_t k = 0; k < sizeof bits / sizeof *bits; k++) {
            double bytes = 0, entries = 0, err = 0, refsum = 0;
            uint32_t nrel = 0;
            for (uint32_t v = 0; v < nv; v++) {
                dense_row(&d, v, row);
                basis_sparse_row sr;
                CHECK(basis_row_sparsify(row, n, drops[i], "measure", &sr) == BN_OK);
                if (bits[k]) CHECK(basis_row_quantize(&sr, bits[k], "measure") == BN_OK);
                double got;
                basis_row_dot(&sr, l, 1, &got);
                entries += sr.count;
                bytes += sr.count * (4.0 + (bits[k] ? bits[k] / 8 : 4)) + (bits[k] ? 4 : 0);
                err += fabs(got - ref[v]), refsum += fabs(ref[v]);
                if (fabs(ref[v]) >= 0.01 * mean) rel[nrel++] = fabs(got - ref[v]) / fabs(ref[v]);
                basis_row_finish(&sr);
            }
            qsort(rel, nrel, sizeof *rel, cmp_double);
            printf("| %g | %d | %.1f | %.0f | %.2e | %.2e |\n", drops[i], bits[k], entries / nv, bytes / nv, err / refsum,
                   nrel ? rel[(size_t)(0.95 * (nrel - 1))] : 0);
        }
    free(ref), free(row), free(rel), free(rgb), free(lum), free(l);
    image_free(&ll);
    prt_haar_data_free(&d);
    basis_finish(&b);
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}

int main(int argc, char **argv)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    if (argc > 2 && !strcmp(argv[1], "measure")) return measure((uint32_t)atoi(argv[2]));
    gpu_test_init(&ctx, true);
    scene sc;
    prt_test_floor_box(&sc);
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = 8, .what = "test"}) == BN_OK);
    test_twin(&sc, &b);
    test_constant_plane(&sc, &b);
    test_bright_texel_and_shadow(&sc, &b);
    test_threshold_quant(&sc, &b);
    test_cache(&sc);
    test_refusals(&sc);
    basis_finish(&b);
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
