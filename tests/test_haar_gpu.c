// The GPU Haar lighting pass (passes/haar_light.h, docs/wavelets.md "GPU lighting pass") against its C twin in
// src/basis (basis_project(BASIS_LIGHT) in double, basis_select), under validation incl. synchronization
// validation: the transform of generated cubes and of a converted lat-long sky at R = 8, 32, 128 and every tile
// size, the K-term selection by the four rules, K = 6 (the face averages) and K = all, exact ties, and refusals.
//
// Tolerance of the transform (derived, not fitted). The GPU runs the C code's operations in the same order in
// float (`precise`: no fused multiply-add), on the same float texels. Every step computes (a +- b) * r with three
// roundings (the sum, the product, and r = 1/sqrt2 itself rounded to float), each a factor (1 + d), |d| <= u =
// 2^-24. A coefficient goes through at most k = 2 log2 R steps (one row and one column step per level), so by the
// standard forward error bound of a sum of products (Higham, "Accuracy and stability", 3.1)
//     |c_gpu - c_exact| <= gamma_3k (|H| |f|)_i,   gamma_n = n u / (1 - n u),
// where |H| |f| is the transform with every step's sign made + and the texels made |f| (abs_transform below). The
// double twin is 2^-29 closer to exact than that, which the bound absorbs (gamma in float units, 1 + 2^-29 spare).
//
// Tolerance of the selection. A score is |c| w (w = 1, the support's solid angle or the transport weight), in
// float from the float coefficients. Its error is at most w (|dc| + 8 u |c|) (1 + u) + u |c| w: the coefficient
// error of the bound above over RGB, the three squares and two sums of |c|^2 (3 u), sqrt (Vulkan allows it the
// precision of 1 / inversesqrt: 2 ulp + 1 rounding, so 4 u; 8 u in all), the float weight and the product (2 u).
// The GPU keeps exactly the K largest of its scores, so a coefficient i kept by the GPU only and j kept by the CPU
// only can swap only when s_j - s_i <= eps_i + eps_j: every swap must be a near-tie at the threshold. On data whose
// scores at the threshold are further apart than that, the sets must be equal; on data with exact ties (the same
// face six times) they must be equal too, because both break ties by the coarse-to-fine order.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/haar.h"
#include "core/log.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/cube_convert.h"
#include "passes/haar_light.h"
#include "passes/sh_project.h"
#include "shared.h"

#define U_FLOAT (1.0 / 16777216.0) // 2^-24

static gpu_context ctx;
static haar_light_pass pass;

#define TEST_RNG_SEED 0x9e3779b97f4a7c15ull
#include "test_rng.h"

// A cube with all frequencies: random texels (per channel) and two small bright squares ("suns") on faces +Y, +Z.
static void make_random_cube(cubemap *c, uint32_t R)
{
    BN_CHECK(cubemap_alloc(c, R, "test cube") == BN_OK);
    for (int f = 0; f < 6; f++)
        for (uint32_t y = 0; y < R; y++)
            for (uint32_t x = 0; x < R; x++) {
                float *p = cubemap_at(c, f, x, y);
                bool sun = (f == CUBE_POS_Y && x / 2 == R / 4 && y / 2 == R / 3) || (f == CUBE_POS_Z && x == R - 2 && y == 1);
                for (int ch = 0; ch < 3; ch++) p[ch] = (float)(urand() * (1 + ch) + (sun ? 300.0 * (f + 1) : 0.0));
                p[3] = 1;
            }
}

// Zero everywhere but texel (x0, y0) of every face, the same on all six: exact ties across faces and within levels.
static void make_tie_cube(cubemap *c, uint32_t R, uint32_t x0, uint32_t y0)
{
    BN_CHECK(cubemap_alloc(c, R, "tie cube") == BN_OK);
    for (int f = 0; f < 6; f++) {
        float *p = cubemap_at(c, f, x0, y0);
        p[0] = 3, p[1] = 2, p[2] = 1, p[3] = 1;
    }
}

// The absolute transform |H| |f| of every face and channel (the C steps with both outputs (|a| + |b|) r).
static void abs_transform(uint32_t R, const double *field, double *out)
{
    const size_t rr = (size_t)R * R;
    for (size_t i = 0; i < 6 * rr * 3; i++) out[i] = fabs(field[i]);
    double tmp[HAAR_MAX_SIZE];
    for (int f = 0; f < 6; f++)
        for (int ch = 0; ch < 3; ch++) {
            double *v = out + f * rr * 3 + ch;
            for (uint32_t n = R; n >= 2; n /= 2) {
                for (int pass_ = 0; pass_ < 2; pass_++) // rows, then columns
                    for (uint32_t line = 0; line < n; line++) {
                        size_t base = pass_ == 0 ? (size_t)line * R * 3 : (size_t)line * 3, step = pass_ == 0 ? 3 : (size_t)R * 3;
                        for (uint32_t i = 0; i < n / 2; i++)
                            tmp[i] = tmp[n / 2 + i] = (v[base + 2 * i * step] + v[base + (2 * i + 1) * step]) * M_SQRT1_2;
                        for (uint32_t i = 0; i < n; i++) v[base + i * step] = tmp[i];
                    }
            }
        }
}

typedef struct twin {
    uint32_t R, n;
    double *field, *cpu, *gpu, *bound; // 3 x n each: texels, C twin coefficients, GPU coefficients, error bound
} twin;

static void twin_free(twin *t)
{
    free(t->field), free(t->cpu), free(t->gpu), free(t->bound);
    memset(t, 0, sizeof *t);
}

// The C twin and the bound of a cube's transform (R = l->cube_size).
static void twin_cpu(const haar_lighting *l, const cubemap *c, twin *t)
{
    const uint32_t R = l->cube_size, n = l->coeff_count;
    *t = (twin){.R = R, .n = n};
    t->field = bn_xcalloc(3 * (size_t)n, sizeof(double));
    t->cpu = bn_xcalloc(3 * (size_t)n, sizeof(double));
    t->gpu = bn_xcalloc(3 * (size_t)n, sizeof(double));
    t->bound = bn_xcalloc(3 * (size_t)n, sizeof(double));
    BN_CHECK(basis_field_from_cubemap(&l->basis, c, "test cube", t->field) == BN_OK);
    basis_project(&l->basis, BASIS_LIGHT, t->field, 3, t->cpu);
    abs_transform(R, t->field, t->bound);
    int levels = 0;
    while ((1u << levels) < R) levels++;
    const double k3 = 3.0 * 2 * levels, gamma = k3 * U_FLOAT / (1 - k3 * U_FLOAT) * (1 + 0x1p-29);
    for (size_t i = 0; i < 3 * (size_t)n; i++) t->bound[i] *= gamma;
}

// GPU coefficients within the bound of the C twin's; returns the largest |d| / bound seen.
static double check_transform(const twin *t, const char *label)
{
    double worst = 0;
    uint32_t bad = 0;
    for (size_t i = 0; i < 3 * (size_t)t->n; i++) {
        double d = fabs(t->gpu[i] - t->cpu[i]);
        if (d > t->bound[i]) bad++;
        if (t->bound[i] > 0) worst = fmax(worst, d / t->bound[i]);
        else if (d > 0) worst = INFINITY;
    }
    CHECK(bad == 0, "%s: %u coefficient values outside the float rounding bound (worst |d| / bound %.3g)", label, bad, worst);
    return worst;
}

static double score_of(const haar_lighting *l, basis_select_rule rule, const double *c, const double *w, uint32_t i)
{
    double m = sqrt(c[3 * i] * c[3 * i] + c[3 * i + 1] * c[3 * i + 1] + c[3 * i + 2] * c[3 * i + 2]);
    return rule == BASIS_SELECT_MAGNITUDE ? m : rule == BASIS_SELECT_AREA ? m * l->basis.support_sr[i]
                                            : rule == BASIS_SELECT_TRANSPORT ? m * w[i] : 0;
}

typedef struct select_stats {
    uint32_t swapped;  // coefficients the GPU kept and the CPU did not (near-ties at the threshold)
    uint32_t decided;  // selections whose threshold gap exceeded the score bounds (the sets had to be equal)
} select_stats;

// One GPU selection against basis_select on the C twin's coefficients. exact: the sets must be equal.
static void check_selection(haar_lighting *l, const twin *t, basis_select_rule rule, uint32_t k, const double *w, bool exact,
                            select_stats *st)
{
    const uint32_t n = l->coeff_count;
    char label[96];
    snprintf(label, sizeof label, "R %u %s K %u", l->cube_size, basis_select_name(rule), k);
    double *light = bn_xcalloc(3 * (size_t)n, sizeof *light), *cpu = bn_xcalloc(3 * (size_t)n, sizeof *cpu);
    uint32_t *kept = bn_xcalloc(n, sizeof *kept), *kept_cpu = bn_xcalloc(n, sizeof *kept_cpu), count = 0;
    unsigned char *in_gpu = bn_xcalloc(n, 1), *in_cpu = bn_xcalloc(n, 1);
    memcpy(cpu, t->cpu, 3 * (size_t)n * sizeof *cpu);
    BN_CHECK(basis_select(&l->basis, rule, k, w, cpu, 3, kept_cpu, label) == BN_OK);
    double *values = bn_xcalloc(3 * (size_t)n, sizeof *values);
    bn_result r = haar_light_read_selection(&ctx, l, light, kept, values, &count);
    CHECK(r == BN_OK && count == k, "%s: %u kept", label, count);
    if (r || count != k) goto out;
    bool ascending = true, light_ok = true, values_ok = true;
    for (uint32_t q = 0; q < k; q++) {
        if (q && kept[q] <= kept[q - 1]) ascending = false;
        for (int ch = 0; ch < 3; ch++)
            if (kept[q] >= n || values[3 * q + ch] != t->gpu[3 * (size_t)kept[q] + ch]) values_ok = false;
        if (kept[q] < n) in_gpu[kept[q]] = 1;
    }
    for (uint32_t q = 0; q < k; q++) in_cpu[kept_cpu[q]] = 1;
    for (uint32_t i = 0; i < n; i++)
        for (int ch = 0; ch < 3; ch++)
            if (light[3 * i + ch] != (in_gpu[i] ? t->gpu[3 * i + ch] : 0.0)) light_ok = false;
    CHECK(ascending, "%s: the kept list is ascending", label);
    CHECK(light_ok, "%s: the lighting vector is the coefficient where kept, 0 elsewhere", label);
    CHECK(values_ok, "%s: the compact list holds each kept coefficient's value", label);
    for (uint32_t p = 0; p < l->basis.always_kept; p++) CHECK(in_gpu[l->basis.linear_order[p]], "%s: face average kept", label);
    // eps per coefficient (the bound at the top of this file); the swaps' scores and the threshold gap.
    double lo_gpu_only = INFINITY, hi_cpu_only = -INFINITY, tau = INFINITY, tau_out = -INFINITY;
    uint32_t swapped = 0;
    for (uint32_t i = 0; i < n; i++) {
        double s = score_of(l, rule, t->cpu, w, i), wi = rule == BASIS_SELECT_AREA ? l->basis.support_sr[i]
                                                       : rule == BASIS_SELECT_TRANSPORT ? w[i] : 1.0;
        double m = s / (wi > 0 ? wi : 1), db = sqrt(t->bound[3 * i] * t->bound[3 * i] + t->bound[3 * i + 1] * t->bound[3 * i + 1] +
                                                    t->bound[3 * i + 2] * t->bound[3 * i + 2]);
        double eps = rule == BASIS_SELECT_LINEAR ? 0 : wi * (db + 8 * U_FLOAT * m) * (1 + U_FLOAT) + 2 * U_FLOAT * s;
        bool always = haar_level(i % l->cube_size, i / l->cube_size % l->cube_size) < 0;
        if (!always && in_cpu[i]) tau = fmin(tau, s - eps);
        if (!always && !in_cpu[i]) tau_out = fmax(tau_out, s + eps);
        if (in_gpu[i] && !in_cpu[i]) swapped++, lo_gpu_only = fmin(lo_gpu_only, s + eps);
        if (in_cpu[i] && !in_gpu[i]) hi_cpu_only = fmax(hi_cpu_only, s - eps);
    }
    CHECK(hi_cpu_only <= lo_gpu_only, "%s: %u swaps, not all near-ties at the threshold", label, swapped);
    if (exact || rule == BASIS_SELECT_LINEAR) CHECK(swapped == 0, "%s: %u coefficients differ from the C twin's set", label, swapped);
    if (tau > tau_out) {
        st->decided++; // the threshold gap exceeds the bounds: no swap was possible
        CHECK(swapped == 0, "%s: sets differ across a clear gap", label);
    }
    st->swapped += swapped;
out:
    free(light), free(values), free(cpu), free(kept), free(kept_cpu), free(in_gpu), free(in_cpu);
}

static bool run(haar_lighting *l, const gpu_image *latlong, const gpu_image *cube, basis_select_rule rule, uint32_t k,
                haar_light_timing *timing)
{
    bn_result r = haar_light_run(&ctx, &pass, l, latlong, cube, rule, k, "test", timing);
    CHECK(r == BN_OK, "haar_light_run R %u rule %s K %u", l->cube_size, basis_select_name(rule), k);
    return r == BN_OK;
}

// The transport summary of a few synthetic vertices: rows V max(0, n.w) (V = 0 below a tilted horizon) projected
// with the solid angle (BASIS_TRANSPORT), stored sparse, |T_i| summed by basis_row_add_abs and averaged.
static double *transport_weights(const basis *b)
{
    const uint32_t n = b->coeff_count, verts = 6;
    double *w = bn_xcalloc(n, sizeof *w), *field = bn_xcalloc(n, sizeof *field), *row = bn_xcalloc(n, sizeof *row), d[3];
    for (uint32_t v = 0; v < verts; v++) {
        double a = 2 * M_PI * v / verts, nrm[3] = {0.6 * cos(a), 0.8, 0.6 * sin(a)};
        for (uint32_t t = 0; t < b->texel_count; t++) {
            basis_texel_dir(b, t, d);
            double cosn = nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2], vis = d[1] + 0.3 * d[0] * (double)v / verts > 0.1;
            field[t] = vis * fmax(0.0, cosn);
        }
        basis_project(b, BASIS_TRANSPORT, field, 1, row);
        basis_sparse_row sr;
        BN_CHECK(basis_row_sparsify(row, n, 0.0, "test row", &sr) == BN_OK);
        basis_row_add_abs(&sr, w);
        basis_row_finish(&sr);
    }
    for (uint32_t i = 0; i < n; i++) w[i] /= verts;
    free(field), free(row);
    return w;
}

static void test_size(uint32_t R, select_stats *st)
{
    haar_lighting l;
    BN_CHECK(haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "test.haar", .cube_size = R}, &l) == BN_OK);
    cubemap c;
    make_random_cube(&c, R);
    gpu_image img;
    BN_CHECK(sh_gpu_upload_cube(&ctx, &c, "test.cube", &img) == BN_OK);
    twin t;
    twin_cpu(&l, &c, &t);
    haar_light_timing tm;
    if (run(&l, NULL, &img, BASIS_SELECT_MAGNITUDE, 6, &tm) && haar_light_read_coeffs(&ctx, &l, "test", t.gpu) == BN_OK) {
        char label[48];
        snprintf(label, sizeof label, "R %u transform", R);
        double worst = check_transform(&t, label);
        // Parseval: the float transform keeps the energy to within what the coefficient bounds allow,
        // |sum g^2 - sum c^2| <= sum (2 |c| b + b^2), plus the double sums' own rounding (1e-12 relative).
        double e_tex = 0, e_coef = 0, e_bound = 0;
        for (size_t i = 0; i < 3 * (size_t)t.n; i++) {
            e_tex += t.field[i] * t.field[i], e_coef += t.gpu[i] * t.gpu[i];
            e_bound += 2 * fabs(t.cpu[i]) * t.bound[i] + t.bound[i] * t.bound[i];
        }
        CHECK_NEAR(e_coef, e_tex, e_bound + 1e-12 * e_tex);
        printf("R %3u: transform within %.3f of the float bound (largest |d| / bound), energy rel. diff %.2e, %.2f ms\n", R,
               worst, fabs(e_coef - e_tex) / e_tex, tm.wall_ms);
    }
    double *w = transport_weights(&l.basis);
    CHECK(haar_lighting_set_weights(&ctx, &l, w, "test weights") == BN_OK);
    const uint32_t n = l.coeff_count, ks[] = {6, 7, 50, n / 100, n / 3, n - 1, n};
    for (int rule = BASIS_SELECT_LINEAR; rule <= BASIS_SELECT_TRANSPORT; rule++)
        for (size_t q = 0; q < sizeof ks / sizeof *ks; q++) {
            if (ks[q] < 6 || (q && ks[q] == ks[q - 1])) continue;
            if (run(&l, NULL, &img, (basis_select_rule)rule, ks[q], NULL))
                check_selection(&l, &t, (basis_select_rule)rule, ks[q], w, false, st);
        }
    free(w);
    twin_free(&t);
    gpu_image_destroy(&ctx, &img);
    cubemap_free(&c);
    haar_lighting_destroy(&ctx, &l);
}

// Every tile size runs the same operations in the same order: bitwise the same coefficients.
static void test_tiles(void)
{
    const uint32_t R = 32;
    cubemap c;
    make_random_cube(&c, R);
    gpu_image img;
    BN_CHECK(sh_gpu_upload_cube(&ctx, &c, "test.cube", &img) == BN_OK);
    double *ref = NULL, *got = bn_xcalloc(3 * 6 * (size_t)R * R, sizeof *got);
    for (uint32_t tile = 2; tile <= HAAR_GPU_MAX_TILE; tile *= 2) {
        haar_lighting l;
        if (haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "test.tiles", .cube_size = R, .tile = tile}, &l)) {
            CHECK(false, "tile %u", tile);
            continue;
        }
        if (run(&l, NULL, &img, BASIS_SELECT_MAGNITUDE, 100, NULL) && haar_light_read_coeffs(&ctx, &l, "test", got) == BN_OK) {
            if (!ref) {
                twin t;
                twin_cpu(&l, &c, &t);
                memcpy(t.gpu, got, 3 * (size_t)t.n * sizeof *got);
                check_transform(&t, "tile 2");
                twin_free(&t);
                ref = bn_xcalloc(3 * 6 * (size_t)R * R, sizeof *ref);
                memcpy(ref, got, 3 * 6 * (size_t)R * R * sizeof *ref);
            } else {
                CHECK(!memcmp(ref, got, 3 * 6 * (size_t)R * R * sizeof *ref), "tile %u: the same bits as tile 2", tile);
            }
        }
        haar_lighting_destroy(&ctx, &l);
    }
    free(ref), free(got);
    gpu_image_destroy(&ctx, &img);
    cubemap_free(&c);
}

// The same single texel on all six faces: 6-way ties across faces, 18-way per level; K cuts through them.
static void test_ties(void)
{
    const uint32_t R = 16;
    haar_lighting l;
    BN_CHECK(haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "test.ties", .cube_size = R}, &l) == BN_OK);
    cubemap c;
    make_tie_cube(&c, R, 5, 9);
    gpu_image img;
    BN_CHECK(sh_gpu_upload_cube(&ctx, &c, "test.cube", &img) == BN_OK);
    twin t;
    twin_cpu(&l, &c, &t);
    double *w = bn_xcalloc(l.coeff_count, sizeof *w); // identical on every face, small integers (exact in float)
    // 1, 1.25 or 1.5: a level's magnitudes are twice the next coarser one's, so no product ties across levels.
    for (uint32_t i = 0; i < l.coeff_count; i++) w[i] = 1 + 0.25 * ((i % R + i / R % R) % 3);
    CHECK(haar_lighting_set_weights(&ctx, &l, w, "test weights") == BN_OK);
    select_stats st = {0};
    // 6 averages + 18 per level (4 levels at R = 16, all non-zero), then zeros by coarse-to-fine order.
    const uint32_t ks[] = {6 + 5, 6 + 18 + 9, 6 + 3 * 18 + 1, 6 + 4 * 18 + 40};
    for (int rule = BASIS_SELECT_MAGNITUDE; rule <= BASIS_SELECT_TRANSPORT; rule++)
        for (size_t q = 0; q < sizeof ks / sizeof *ks; q++)
            if (run(&l, NULL, &img, (basis_select_rule)rule, ks[q], NULL)) {
                if (q == 0 && rule == BASIS_SELECT_MAGNITUDE) haar_light_read_coeffs(&ctx, &l, "test", t.gpu);
                check_selection(&l, &t, (basis_select_rule)rule, ks[q], w, true, &st);
            }
    printf("ties: %u selections equal to the C twin's sets\n", 4 * 3u);
    free(w);
    twin_free(&t);
    gpu_image_destroy(&ctx, &img);
    cubemap_free(&c);
    haar_lighting_destroy(&ctx, &l);
}

// A lat-long sky with a sun through the GPU conversion (cube_convert) into the transform; the twin transforms the
// converted cube read back, so this checks the wiring and the layout, not the conversion (test_sh_gpu does that).
static void test_latlong(void)
{
    image ll;
    BN_CHECK(envmap_open("sky:sun=2,elev=40", 256, &ll) == BN_OK);
    gpu_image src;
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &ll, "test.latlong", &src) == BN_OK);
    haar_lighting l;
    BN_CHECK(haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "test.sky", .cube_size = 32}, &l) == BN_OK);
    haar_light_timing tm;
    if (run(&l, &src, NULL, BASIS_SELECT_AREA, 60, &tm)) {
        cubemap c;
        CHECK(cube_convert_readback(&ctx, &l.cube, &c) == BN_OK);
        twin t;
        twin_cpu(&l, &c, &t);
        CHECK(haar_light_read_coeffs(&ctx, &l, "test", t.gpu) == BN_OK);
        check_transform(&t, "sky transform");
        select_stats st = {0};
        check_selection(&l, &t, BASIS_SELECT_AREA, 60, NULL, false, &st);
        CHECK(tm.wall_ms > 0);
        twin_free(&t);
        cubemap_free(&c);
    }
    haar_lighting_destroy(&ctx, &l);
    gpu_image_destroy(&ctx, &src);
    image_free(&ll);
}

// Same input, same output bits, run to run (no float atomics anywhere).
static void test_deterministic(void)
{
    const uint32_t R = 64;
    haar_lighting l;
    BN_CHECK(haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "test.det", .cube_size = R}, &l) == BN_OK);
    cubemap c;
    make_random_cube(&c, R);
    gpu_image img;
    BN_CHECK(sh_gpu_upload_cube(&ctx, &c, "test.cube", &img) == BN_OK);
    const uint32_t n = l.coeff_count, k = n / 50;
    double *a = bn_xcalloc(3 * (size_t)n, sizeof *a), *b = bn_xcalloc(3 * (size_t)n, sizeof *b);
    uint32_t *ka = bn_xcalloc(n, sizeof *ka), *kb = bn_xcalloc(n, sizeof *kb), ca = 0, cb = 0;
    if (run(&l, NULL, &img, BASIS_SELECT_MAGNITUDE, k, NULL)) haar_light_read_selection(&ctx, &l, a, ka, NULL, &ca);
    if (run(&l, NULL, &img, BASIS_SELECT_MAGNITUDE, k, NULL)) haar_light_read_selection(&ctx, &l, b, kb, NULL, &cb);
    CHECK(ca == k && cb == k && !memcmp(ka, kb, k * sizeof *ka) && !memcmp(a, b, 3 * (size_t)n * sizeof *a),
          "two runs gave different selections");
    free(a), free(b), free(ka), free(kb);
    gpu_image_destroy(&ctx, &img);
    cubemap_free(&c);
    haar_lighting_destroy(&ctx, &l);
}

static void test_bad_input(void)
{
    const uint32_t bad_r[] = {0, 4, 7, 12, 256};
    for (size_t i = 0; i < sizeof bad_r / sizeof *bad_r; i++) {
        haar_lighting l;
        int before = log_error_count();
        bn_result r = haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "--cube-size", .cube_size = bad_r[i]}, &l);
        CHECK(r == BN_EINPUT && log_error_count() - before == 1, "R = %u refused with one line", bad_r[i]);
    }
    const uint32_t bad_tile[] = {1, 3, 64};
    for (size_t i = 0; i < sizeof bad_tile / sizeof *bad_tile; i++) {
        haar_lighting l;
        int before = log_error_count();
        bn_result r = haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "tile", .cube_size = 16, .tile = bad_tile[i]}, &l);
        CHECK(r == BN_EINPUT && log_error_count() - before == 1, "tile %u refused with one line", bad_tile[i]);
    }
    haar_lighting l;
    BN_CHECK(haar_lighting_create(&ctx, &(haar_lighting_desc){.name = "test.bad", .cube_size = 8}, &l) == BN_OK);
    const uint32_t n = l.coeff_count, bad_k[] = {0, 5, n + 1, UINT32_MAX};
    for (size_t i = 0; i < sizeof bad_k / sizeof *bad_k; i++) {
        int before = log_error_count();
        bn_result r = haar_light_run(&ctx, &pass, &l, NULL, &l.cube, BASIS_SELECT_MAGNITUDE, bad_k[i], "--terms", NULL);
        CHECK(r == BN_EINPUT && log_error_count() - before == 1, "K = %u refused with one line", bad_k[i]);
    }
    int before = log_error_count();
    CHECK(haar_light_run(&ctx, &pass, &l, NULL, &l.cube, BASIS_SELECT_TRANSPORT, 10, "--select", NULL) == BN_EINPUT &&
              log_error_count() - before == 1, "the transport rule without weights refused");
    before = log_error_count();
    CHECK(haar_light_run(&ctx, &pass, &l, NULL, &l.cube, (basis_select_rule)7, 10, "--select", NULL) == BN_EINPUT &&
              log_error_count() - before == 1, "an unknown rule refused");
    double *w = bn_xcalloc(n, sizeof *w);
    w[3] = -1;
    before = log_error_count();
    CHECK(haar_lighting_set_weights(&ctx, &l, w, "weights") == BN_EINPUT && log_error_count() - before == 1);
    w[3] = NAN;
    CHECK(haar_lighting_set_weights(&ctx, &l, w, "weights") == BN_EINPUT && log_error_count() - before == 2);
    w[3] = 1e300; // finite in double, not in float
    CHECK(haar_lighting_set_weights(&ctx, &l, w, "weights") == BN_EINPUT && log_error_count() - before == 3);
    free(w);
    // A map with a non-finite texel: the transform read back is refused with one line.
    cubemap c;
    BN_CHECK(cubemap_alloc(&c, 8, "nan cube") == BN_OK);
    cubemap_at(&c, CUBE_NEG_Z, 3, 4)[1] = NAN;
    gpu_image img;
    BN_CHECK(sh_gpu_upload_cube(&ctx, &c, "test.nan", &img) == BN_OK);
    double *coeffs = bn_xcalloc(3 * (size_t)n, sizeof *coeffs);
    if (run(&l, NULL, &img, BASIS_SELECT_MAGNITUDE, 6, NULL)) {
        before = log_error_count();
        CHECK(haar_light_read_coeffs(&ctx, &l, "nan map", coeffs) == BN_EINPUT && log_error_count() - before == 1,
              "a non-finite map refused with one line");
    }
    free(coeffs);
    gpu_image_destroy(&ctx, &img);
    cubemap_free(&c);
    haar_lighting_destroy(&ctx, &l);
}

int main(void)
{
    gpu_test_init(&ctx, true);
    BN_CHECK(haar_light_pass_create(&ctx, 1, &pass) == BN_OK);
    select_stats st = {0};
    const uint32_t sizes[] = {8, 32, 128};
    for (size_t i = 0; i < sizeof sizes / sizeof *sizes; i++) test_size(sizes[i], &st);
    printf("selections: %u near-tie swaps in all; %u selections had a threshold gap wider than the bounds (sets equal)\n",
           st.swapped, st.decided);
    CHECK(st.decided > 0, "some selection must be decided by a clear gap");
    test_tiles();
    test_ties();
    test_latlong();
    test_deterministic();
    test_bad_input();
    haar_light_pass_destroy(&ctx, &pass);
    gpu_test_finish(&ctx);
    return check_report();
}
