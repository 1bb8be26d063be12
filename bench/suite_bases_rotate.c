// Suite "bases_rotate": issue 11's study, part (6), the cost of turning the lighting in each basis (docs/bases.md
// "The study, part (6)"), on the CPU in double, on the generated sky (its 0.53 degree sun) at R = 64 (--smoke: 16).
//   rotate     basis_rotate of the lighting's coefficients by a fixed turn (yaw 30, pitch 10, roll 5 degrees): SH the
//              exact rotation (sh_rotate, band by band), ZH the turned axes (exact), SG the turned centres sampled at
//              the texels and refitted onto the fixed ones (LS or NNLS: as costly as a projection, and approximate).
//              PC and Haar have none (basis_rotate refuses: a turned texel or wavelet is no texel of the cube).
//   reproject  what every basis can do instead and PC and Haar must: the turned map resampled at the 6 R^2 texel
//              centres (one bilinear lat-long lookup at R^T w per texel: the cheapest resample; `resample_ms` alone)
//              and projected again (Haar: with its selection of K by magnitude).
//   time       median of 3 calls after one untimed warm-up (1 call in smoke runs), one thread: wall clock and the
//              thread's CPU time (CLOCK_THREAD_CPUTIME_ID: on the shared, loaded machine the wall clock counts the waits
//              for a core too, so the CPU time is the cost; both are in the row, the CPU time is printed).
//   error      where the basis rotates, on two maps where radiance L2 means something (the sky's 0.53 degree sun is
//              a sub-texel spike at R = 64 that no smooth basis holds, and it is all of that map's L2): the studio
//              (three area lights, medium frequency) and the sun-less sky (low). Each map is projected, the
//              coefficients rotated, and the turned map resampled and projected again as above; the reconstruction
//              of each way's coefficients at the texels against the turned map there, relative L2 weighted by the
//              texels' solid angles (rotate_rel_l2_MAP, reproject_rel_l2_MAP), and of the two against each other
//              (rotate_vs_reproject_rel_l2_MAP): for SH and ZH the exact rotation differs from the reprojection
//              by the resampling only (a bilinear lookup against the box-filtered texels), so their figure is the
//              floor; SG's excess over it is the refit's own loss.
// Rows: bases.rotate, one per config: rotate_ms_median (absent where the basis cannot rotate), resample_ms_median,
// reproject_ms_median (resample + projection), each also as *_cpu_ms_median, rotation_cpu_ms: the cheaper way the
// basis has, in CPU time, and the three errors above where the basis rotates.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "basis/approx.h"
#include "core/log.h"
#include "core/util.h"
#include "harness.h"
#include "image/cubemap.h"
#include "image/envmap.h"
#include "sh/sh.h"

typedef struct rotate_config {
    const char *series;
    basis_approx_spec spec;
    bool smoke;
} rotate_config;

static const rotate_config configs[] = {
    {"SH", {BASIS_SH, 9, 0, 0}, true},           {"SH", {BASIS_SH, 36, 0, 0}, false},
    {"SH", {BASIS_SH, 100, 0, 0}, true},         {"ZH order 3", {BASIS_ZH, 2, 3, 0}, true},
    {"ZH order 3", {BASIS_ZH, 5, 3, 0}, false},  {"ZH order 6", {BASIS_ZH, 11, 6, 0}, false},
    {"SG least squares", {BASIS_SG, 24, 0, BASIS_FIT_LS}, true}, {"SG least squares", {BASIS_SG, 96, 0, BASIS_FIT_LS}, false},
    {"SG NNLS", {BASIS_SG, 24, 0, BASIS_FIT_NNLS}, false},     {"SG NNLS", {BASIS_SG, 96, 0, BASIS_FIT_NNLS}, false},
    {"piecewise constant", {BASIS_PC, 24, 0, 0}, true},         {"piecewise constant", {BASIS_PC, 384, 0, 0}, false},
    {"Haar (magnitude)", {BASIS_HAAR, 96, 0, 0}, true},         {"Haar (magnitude)", {BASIS_HAAR, 1536, 0, 0}, false},
};
#define CONFIG_COUNT (int)(sizeof configs / sizeof *configs)

static double cpu_now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double median_of(double *v, int n)
{
    bench_stats st;
    bench_stats_of(v, n, &st);
    return st.median;
}

// The turned map at b's texel centres: L'(w) = L(R^T w), one bilinear lat-long lookup each.
static void resample_rotated(const basis *b, const image *ll, const double R[3][3], double *field)
{
    for (uint32_t t = 0; t < b->texel_count; t++) {
        double w[3], d[3], rgba[4];
        basis_texel_dir(b, t, w);
        for (int i = 0; i < 3; i++) d[i] = R[0][i] * w[0] + R[1][i] * w[1] + R[2][i] * w[2];
        latlong_sample_d(ll, d, rgba);
        for (int c = 0; c < 3; c++) field[3 * (size_t)t + c] = rgba[c];
    }
}

// sqrt(sum_t Omega_t |a_t - b_t|^2 / sum_t Omega_t |b_t|^2) over the texels' rgb.
static double rel_l2(const basis *b, const double *a, const double *ref)
{
    double d = 0, n = 0;
    for (uint32_t t = 0; t < b->texel_count; t++) {
        double w = basis_texel_sr(b, t);
        for (int c = 0; c < 3; c++) {
            double x = a[3 * (size_t)t + c] - ref[3 * (size_t)t + c];
            d += w * x * x, n += w * ref[3 * (size_t)t + c] * ref[3 * (size_t)t + c];
        }
    }
    return n > 0 ? sqrt(d / n) : NAN;
}

typedef struct error_map {
    const char *name;   // the generated map's spec
    const char *key;    // the rows' suffix
    const image *ll;
    const double *field; // its box-filtered texels at the suite's R
} error_map;

// The rotation's error on one map (see the top): its coefficients rotated against the turned map resampled and
// projected again, each reconstructed at the texels, against the turned map and against each other.
static bn_result rotation_errors(bench *b, const basis *bs, const rotate_config *c, const error_map *m, const double R[3][3])
{
    const size_t n = (size_t)bs->coeff_count * 3, nt = (size_t)bs->texel_count * 3;
    double *coeffs = bn_xcalloc(n, sizeof *coeffs), *rotated = bn_xcalloc(n, sizeof *rotated), *reproj = bn_xcalloc(n, sizeof *reproj);
    double *moved = bn_xcalloc(nt, sizeof *moved), *fr = bn_xcalloc(nt, sizeof *fr), *fp = bn_xcalloc(nt, sizeof *fp);
    basis_project(bs, BASIS_LIGHT, m->field, 3, coeffs);
    bn_result e = basis_rotate(bs, R, coeffs, 3, rotated, "bases_rotate");
    resample_rotated(bs, m->ll, R, moved);
    basis_project(bs, BASIS_LIGHT, moved, 3, reproj);
    if (!e) {
        basis_reconstruct(bs, BASIS_LIGHT, rotated, 3, fr);
        basis_reconstruct(bs, BASIS_LIGHT, reproj, 3, fp);
        double er = rel_l2(bs, fr, moved), ep = rel_l2(bs, fp, moved), ex = rel_l2(bs, fr, fp);
        char key[64];
        snprintf(key, sizeof key, "rotate_rel_l2_%s", m->key);
        bench_param_num(b, key, er);
        snprintf(key, sizeof key, "reproject_rel_l2_%s", m->key);
        bench_param_num(b, key, ep);
        snprintf(key, sizeof key, "rotate_vs_reproject_rel_l2_%s", m->key);
        bench_param_num(b, key, ex);
        printf("  bases rotate %-18s K %4u, %-11s: rel L2 against the turned map: rotate %.4f, reproject %.4f; rotate against "
               "reproject %.4f\n", c->series, c->spec.terms, m->name, er, ep, ex);
    }
    free(coeffs), free(rotated), free(reproj), free(moved), free(fr), free(fp);
    return e;
}

static void run_config(bench *b, const rotate_config *c, uint32_t r, const image *ll, const double *field, const double R[3][3],
                       const error_map *maps, int map_count)
{
    basis_desc desc;
    uint32_t select_k;
    basis bs;
    bench_begin(b, "bases.rotate");
    bench_param_str(b, "map", "sky");
    bench_param_str(b, "basis", basis_kind_name(c->spec.kind));
    bench_param_str(b, "series", c->series);
    bench_param_num(b, "terms", c->spec.terms);
    if (c->spec.kind == BASIS_ZH) bench_param_num(b, "order", c->spec.order);
    bench_param_num(b, "cube_size", r);
    if (basis_approx_desc(&c->spec, r, "bases_rotate", &desc, &select_k) || basis_init(&bs, &desc)) {
        bench_failed(b, "the basis could not be made");
        bench_end(b);
        return;
    }
    size_t n = (size_t)bs.coeff_count * 3;
    double *coeffs = bn_xcalloc(n, sizeof *coeffs), *turned = bn_xcalloc(n, sizeof *turned);
    double *moved = bn_xcalloc((size_t)bs.texel_count * 3, sizeof *moved);
    basis_project(&bs, BASIS_LIGHT, field, 3, coeffs);
    const bool can_rotate = c->spec.kind != BASIS_PC && c->spec.kind != BASIS_HAAR;
    double rot[3], res[3], rep[3], crot[3], cres[3], crep[3];
    int reps = 0, want = b->smoke ? 1 : 3;
    bn_result e = BN_OK;
    for (int call = 0; call <= want && !e; call++) {
        double t0 = time_now_s(), c0 = cpu_now_s();
        if (can_rotate) e = basis_rotate(&bs, R, coeffs, 3, turned, "bases_rotate");
        double t1 = time_now_s(), c1 = cpu_now_s();
        resample_rotated(&bs, ll, R, moved);
        double t2 = time_now_s(), c2 = cpu_now_s();
        basis_project(&bs, BASIS_LIGHT, moved, 3, turned);
        if (select_k && select_k < bs.coeff_count && !e)
            e = basis_select(&bs, BASIS_SELECT_MAGNITUDE, select_k, NULL, turned, 3, NULL, "bases_rotate");
        double t3 = time_now_s(), c3 = cpu_now_s();
        if (call > 0) {
            rot[reps] = 1e3 * (t1 - t0), res[reps] = 1e3 * (t2 - t1), rep[reps] = 1e3 * (t3 - t1);
            crot[reps] = 1e3 * (c1 - c0), cres[reps] = 1e3 * (c2 - c1), crep[reps++] = 1e3 * (c3 - c1);
        }
    }
    if (e) bench_failed(b, "the rotation or the projection failed");
    else {
        double mr = can_rotate ? median_of(crot, reps) : NAN, ms = median_of(cres, reps), mp = median_of(crep, reps);
        if (can_rotate) bench_param_num(b, "rotate_ms_median", median_of(rot, reps));
        if (can_rotate) bench_param_num(b, "rotate_cpu_ms_median", mr);
        bench_param_num(b, "resample_ms_median", median_of(res, reps));
        bench_param_num(b, "resample_cpu_ms_median", ms);
        bench_param_num(b, "reproject_ms_median", median_of(rep, reps));
        bench_param_num(b, "reproject_cpu_ms_median", mp);
        bench_param_num(b, "rotation_cpu_ms", can_rotate && mr < mp ? mr : mp);
        bench_param_str(b, "rotation", can_rotate ? (c->spec.kind == BASIS_SG ? "refit" : "exact") : "reproject");
        json_kint(b->json, "calls", reps);
        char rs[32] = "-";
        if (can_rotate) snprintf(rs, sizeof rs, "%.4f", mr);
        printf("  bases rotate %-18s K %4u: CPU time: rotate %s ms, resample %.3f ms, reproject %.3f ms\n", c->series, c->spec.terms, rs, ms,
               mp);
        for (int i = 0; can_rotate && i < map_count; i++)
            if (rotation_errors(b, &bs, c, &maps[i], R)) bench_failed(b, "the rotation failed");
    }
    bench_end(b);
    free(coeffs), free(turned), free(moved);
    basis_finish(&bs);
}

void bench_suite_bases_rotate(bench *b)
{
    const uint32_t r = b->smoke ? 16 : 64;
    image ll;
    if (envmap_open("sky", b->smoke ? 128 : 1024, &ll)) return;
    basis probe;
    if (basis_init(&probe, &(basis_desc){.kind = BASIS_PC, .cube_size = r, .terms = 1, .what = "bases_rotate"})) {
        image_free(&ll);
        return;
    }
    double *field = bn_xcalloc((size_t)probe.texel_count * 3, sizeof *field);
    double R[3][3];
    sh_rotation_matrix_euler_deg(30, 10, 5, R);
    error_map maps[] = {{"studio", "studio", NULL, NULL}, {"sky:illum=0", "sunless_sky", NULL, NULL}};
    enum { MAP_COUNT = sizeof maps / sizeof *maps };
    image ells[MAP_COUNT] = {0};
    double *fields[MAP_COUNT] = {0};
    bool ok = basis_field_from_latlong(&probe, &ll, "sky", field) == BN_OK;
    for (int i = 0; ok && i < MAP_COUNT; i++) {
        fields[i] = bn_xcalloc((size_t)probe.texel_count * 3, sizeof *fields[i]);
        ok = envmap_open(maps[i].name, b->smoke ? 128 : 1024, &ells[i]) == BN_OK &&
             basis_field_from_latlong(&probe, &ells[i], maps[i].name, fields[i]) == BN_OK;
        maps[i].ll = &ells[i], maps[i].field = fields[i];
    }
    if (ok)
        for (int ci = 0; ci < CONFIG_COUNT; ci++)
            if (!b->smoke || configs[ci].smoke) run_config(b, &configs[ci], r, &ll, field, R, maps, MAP_COUNT);
    for (int i = 0; i < MAP_COUNT; i++) image_free(&ells[i]), free(fields[i]);
    free(field);
    basis_finish(&probe);
    image_free(&ll);
}
