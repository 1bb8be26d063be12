// Suite "bases": issue 11's study, part (1): irradiance from each basis's approximation of the lighting against the
// brute-force irradiance of the map itself, per basis and term count, on three map classes (docs/bases.md).
//   classes  low: moonless_golf_1k.hdr and the generated sun-less sky (sky:sun=0); medium: blender_studio.exr,
//            blender_interior.exr, polyhaven_lobby_512.exr and the generated studio; high: polyhaven_sky_512.exr,
//            blender_sunrise.exr, spot1Lux.hdr and the generated sky with its sun. Shared maps that are absent are
//            left out (the generated ones always run).
//   field    each map resampled to a cube of R = 64 (--smoke: 16; cubemap_from_latlong), the field every basis
//            projects and the reference is computed from.
//   error    irradiance E(n) = sum_t Omega_t L_t max(0, n . w_t) at the 6 x 8 x 8 texel-centre normals of a small
//            cube (--smoke: 6 x 4 x 4), from the field (reference) and from the basis's reconstruction on the same
//            cube (same quadrature, so only the basis's error remains). Reported: relative L2 over the normals
//            (solid-angle weighted, all channels), and sMAPE = mean over normals and channels of
//            2 |a - b| / (|a| + |b| + eps), eps = 0.01 x the mean reference irradiance (docs/metrics.md's form with
//            its epsilon scaled to the map). Also the radiance's relative L2, minimum and negative fraction.
//   configs  SH K = L^2, L = 1..10; Haar K in {6, 24, 96, 384, 1536} kept by magnitude; ZH order 3 with 1, 2, 3, 5
//            lobes, order 4 with 1, 2, 3, 7, order 5 with 1, 2, 4, 9 and order 6 with 1, 2, 4, 8, 11 (2L - 1 lobes
//            reproduce order L; fewer cost fewer bytes than SH at the order); SG K in {6, 12, 24, 48, 96, 192} by LS and by NNLS; PC 6 n^2,
//            n = 1, 2, 4, 8, 16.
//   time     the projection (Haar: with its selection) on the CPU in double, median of 3 calls after one untimed
//            warm-up call (1 call in smoke runs); the basis's set-up (SG: its Gram matrices) separately. Wall clock.
//   bytes    RGB as floats (approx.h): SH 12 L^2, Haar 16 K, ZH N (8 + 12 L), SG 12 K, PC 72 n^2.
//   gpu      SG and PC lighting on the GPU (passes/basis_light.h) against the CPU, end to end from the sky's lat-long
//            map: row bases.gpu_project (gpu_rows below says what each time includes).
// Rows: bases.irradiance (one per map and config), bases.gpu_project (SG and PC configs), bases.winner (per class and budget of bytes, 48 .. 18432, or of
// projection time, 1 .. 1000 ms: the config of each basis with the least mean relative L2 within the budget, and the
// winner; a budget nothing fits has no row). Charts (chart.h): per class, the mean
// relative L2 over the class's maps against terms, against bytes and against projection time, one line per basis.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/approx.h"
#include "core/util.h"
#include "harness.h"
#include "image/envmap.h"
#include "passes/basis_light.h"
#include "passes/environment.h"

enum { CLASS_LOW, CLASS_MEDIUM, CLASS_HIGH, CLASS_COUNT };
static const char *const class_names[CLASS_COUNT] = {"low", "medium", "high"};

typedef struct bases_map {
    const char *spec; // generated spec or shared path relative to ../shared/data
    bool shared;
    int cls;
} bases_map;

static const bases_map maps[] = {
    {"sky:sun=0", false, CLASS_LOW},
    {"env/moonless_golf_1k.hdr", true, CLASS_LOW},
    {"studio", false, CLASS_MEDIUM},
    {"env/blender_studio.exr", true, CLASS_MEDIUM},
    {"env/blender_interior.exr", true, CLASS_MEDIUM},
    {"env/polyhaven_lobby_512.exr", true, CLASS_MEDIUM},
    {"sky", false, CLASS_HIGH},
    {"env/polyhaven_sky_512.exr", true, CLASS_HIGH},
    {"env/blender_sunrise.exr", true, CLASS_HIGH},
    {"env/spot1Lux.hdr", true, CLASS_HIGH},
};
#define MAP_COUNT (int)(sizeof maps / sizeof *maps)

typedef struct bases_config {
    const char *series;
    basis_approx_spec spec;
    bool smoke;
} bases_config;

#define SH(l, s) {"SH", {BASIS_SH, (l) * (l), 0, 0}, s}
#define HAAR(k, s) {"Haar (magnitude)", {BASIS_HAAR, k, 0, 0}, s}
#define ZH3(n, s) {"ZH order 3", {BASIS_ZH, n, 3, 0}, s}
#define ZH4(n, s) {"ZH order 4", {BASIS_ZH, n, 4, 0}, s}
#define ZH5(n, s) {"ZH order 5", {BASIS_ZH, n, 5, 0}, s}
#define ZH6(n, s) {"ZH order 6", {BASIS_ZH, n, 6, 0}, s}
#define SGL(k, s) {"SG least squares", {BASIS_SG, k, 0, BASIS_FIT_LS}, s}
#define SGN(k, s) {"SG NNLS", {BASIS_SG, k, 0, BASIS_FIT_NNLS}, s}
#define PC(n, s) {"piecewise constant", {BASIS_PC, 6 * (n) * (n), 0, 0}, s}
static const bases_config configs[] = {
    SH(1, true), SH(2, false), SH(3, true), SH(4, false), SH(5, false), SH(6, false), SH(7, false), SH(8, false),
    SH(9, false), SH(10, false),
    HAAR(6, true), HAAR(24, false), HAAR(96, true), HAAR(384, false), HAAR(1536, false),
    ZH3(1, true), ZH3(2, false), ZH3(3, true), ZH3(5, false), ZH4(1, false), ZH4(2, false), ZH4(3, false), ZH4(7, false),
    ZH5(1, false), ZH5(2, false), ZH5(4, false), ZH5(9, false), ZH6(1, false), ZH6(2, false), ZH6(4, false), ZH6(8, false),
    ZH6(11, false),
    SGL(6, true), SGL(12, false), SGL(24, true), SGL(48, false), SGL(96, false), SGL(192, false),
    SGN(6, true), SGN(12, false), SGN(24, true), SGN(48, false), SGN(96, false), SGN(192, false),
    PC(1, true), PC(2, true), PC(4, false), PC(8, false), PC(16, false),
};
#define CONFIG_COUNT (int)(sizeof configs / sizeof *configs)
static const double budgets[] = {48, 108, 300, 1200, 4800, 18432}; // bytes for RGB
#define BUDGET_COUNT (int)(sizeof budgets / sizeof *budgets)

// Per class and config: the sums over the class's maps.
typedef struct bases_acc {
    double rel_l2, smape, ms, bytes;
    int n;
} bases_acc;

typedef struct bases_field {
    double *field;  // RGB, 6 R^2
    double *e_ref;  // RGB at the normals
    double mean_e;  // mean reference irradiance over normals and channels
} bases_field;

typedef struct bases_normals {
    uint32_t count;
    double (*dir)[3];
    double *sr;
} bases_normals;

// E(n) for every normal from an RGB field on b's cube.
static void irradiance(const basis *b, const bases_normals *nm, const double (*tdir)[3], const double *field, double *e)
{
    for (uint32_t i = 0; i < nm->count; i++) {
        const double *n = nm->dir[i];
        double acc[3] = {0, 0, 0};
        for (uint32_t t = 0; t < b->texel_count; t++) {
            double c = n[0] * tdir[t][0] + n[1] * tdir[t][1] + n[2] * tdir[t][2];
            if (c <= 0) continue;
            double w = c * basis_texel_sr(b, t);
            for (int ch = 0; ch < 3; ch++) acc[ch] += w * field[(size_t)t * 3 + ch];
        }
        for (int ch = 0; ch < 3; ch++) e[i * 3 + ch] = acc[ch];
    }
}

static void irradiance_error(const bases_normals *nm, const bases_field *f, const double *e, double *rel_l2, double *smape)
{
    double num = 0, den = 0, sm = 0, wsum = 0, eps = 0.01 * f->mean_e;
    for (uint32_t i = 0; i < nm->count; i++) {
        for (int ch = 0; ch < 3; ch++) {
            double a = e[i * 3 + ch], r = f->e_ref[i * 3 + ch];
            num += nm->sr[i] * (a - r) * (a - r), den += nm->sr[i] * r * r;
            sm += nm->sr[i] * 2 * fabs(a - r) / (fabs(a) + fabs(r) + eps);
        }
        wsum += 3 * nm->sr[i];
    }
    *rel_l2 = sqrt(num / den), *smape = sm / wsum;
}

typedef struct bases_ctx {
    bench *b;
    uint32_t r;
    bases_normals nm;
    double (*tdir)[3];
    bases_acc acc[CLASS_COUNT][CONFIG_COUNT];
} bases_ctx;

static double median3(double *v, int n)
{
    bench_stats st;
    bench_stats_of(v, n, &st);
    return st.median;
}

// One map, one config: a row, and the class sums.
static void run_point(bases_ctx *cx, const bases_map *m, const char *map_name, const bases_field *f, int ci,
                      const basis *bs, uint32_t select_k, double init_ms)
{
    bench *b = cx->b;
    const bases_config *c = &configs[ci];
    double *coeffs = bn_xcalloc((size_t)bs->coeff_count * 3, sizeof *coeffs);
    double *recon = bn_xcalloc((size_t)bs->texel_count * 3, sizeof *recon);
    double *e = bn_xcalloc((size_t)cx->nm.count * 3, sizeof *e), times[3];
    // One untimed warm-up call (caches, page faults), then 3 timed calls (1 in smoke runs): the median of those.
    bn_result res = BN_OK;
    int reps = 0, want = b->smoke ? 1 : 3;
    for (int call = 0; call <= want && !res; call++) {
        double t0 = time_now_s();
        basis_project(bs, BASIS_LIGHT, f->field, 3, coeffs);
        if (select_k && select_k < bs->coeff_count)
            res = basis_select(bs, BASIS_SELECT_MAGNITUDE, select_k, NULL, coeffs, 3, NULL, "bases");
        if (call > 0) times[reps++] = 1e3 * (time_now_s() - t0);
    }
    double ms = median3(times, reps), rel = NAN, sm = NAN;
    basis_field_error fe = {NAN, NAN, NAN};
    if (!res) {
        basis_reconstruct(bs, BASIS_LIGHT, coeffs, 3, recon);
        basis_field_error_of(bs, f->field, recon, 3, &fe);
        irradiance(bs, &cx->nm, (const double(*)[3])cx->tdir, recon, e);
        irradiance_error(&cx->nm, f, e, &rel, &sm);
    }
    double bytes = (double)basis_approx_bytes(bs, select_k, 3);
    bench_begin(b, "bases.irradiance");
    bench_param_str(b, "map", map_name);
    bench_param_str(b, "class", class_names[m->cls]);
    bench_param_str(b, "basis", basis_kind_name(c->spec.kind));
    bench_param_str(b, "series", c->series);
    bench_param_num(b, "terms", c->spec.terms);
    if (c->spec.kind == BASIS_ZH) bench_param_num(b, "order", c->spec.order);
    if (c->spec.kind == BASIS_SG) bench_param_str(b, "fit", c->spec.fit == BASIS_FIT_LS ? "ls" : "nnls");
    if (c->spec.kind == BASIS_SG) bench_param_num(b, "gram_condition", bs->gram_condition);
    bench_param_num(b, "coefficients", select_k ? select_k : bs->coeff_count);
    bench_param_num(b, "bytes_rgb", bytes);
    bench_param_num(b, "cube_size", cx->r);
    bench_param_num(b, "normals", cx->nm.count);
    if (res || !isfinite(rel)) bench_failed(b, "the projection or its selection failed");
    bench_param_num(b, "irradiance_relative_l2", rel);
    bench_param_num(b, "irradiance_smape", sm);
    bench_param_num(b, "radiance_relative_l2", fe.rel_l2);
    bench_param_num(b, "radiance_min", fe.min_value);
    bench_param_num(b, "radiance_negative_fraction", fe.negative_fraction);
    bench_param_num(b, "project_ms_median", ms);
    json_kint(b->json, "project_calls", reps);
    bench_param_num(b, "init_ms", init_ms);
    bench_end(b);
    printf("  bases %-28s %-18s K %4u %7.0f B: irradiance rel L2 %.4g sMAPE %.4g, radiance rel L2 %.4g, %.3f ms\n", map_name,
           c->series, c->spec.terms, bytes, rel, sm, fe.rel_l2, ms);
    if (!res && isfinite(rel)) {
        bases_acc *a = &cx->acc[m->cls][ci];
        a->rel_l2 += rel, a->smape += sm, a->ms += ms, a->bytes = bytes, a->n++;
    }
    free(coeffs), free(recon), free(e);
}

static const bench_chart_id charts[CLASS_COUNT][3] = {
    {BENCH_CHART_BASES_LOW_TERMS, BENCH_CHART_BASES_LOW_BYTES, BENCH_CHART_BASES_LOW_TIME},
    {BENCH_CHART_BASES_MEDIUM_TERMS, BENCH_CHART_BASES_MEDIUM_BYTES, BENCH_CHART_BASES_MEDIUM_TIME},
    {BENCH_CHART_BASES_HIGH_TERMS, BENCH_CHART_BASES_HIGH_BYTES, BENCH_CHART_BASES_HIGH_TIME},
};

// Per class: chart points (the class means) and, per budget of bytes and of projection time, the winner.
static void write_class(bases_ctx *cx, int cls)
{
    bench *b = cx->b;
    for (int ci = 0; ci < CONFIG_COUNT; ci++) {
        const bases_acc *a = &cx->acc[cls][ci];
        if (!a->n) continue;
        char label[24];
        snprintf(label, sizeof label, "%u", configs[ci].spec.terms);
        double y = a->rel_l2 / a->n;
        bench_chart_point(b, charts[cls][0], configs[ci].series, label, configs[ci].spec.terms, y);
        bench_chart_point(b, charts[cls][1], configs[ci].series, label, a->bytes, y);
        bench_chart_point(b, charts[cls][2], configs[ci].series, label, a->ms / a->n, y);
    }
    static const double time_budgets[] = {1, 10, 100, 1000};
    for (int by_time = 0; by_time < 2; by_time++) {
        int nb = by_time ? 4 : BUDGET_COUNT;
        for (int bi = 0; bi < nb; bi++) {
            double budget = by_time ? time_budgets[bi] : budgets[bi], best = INFINITY;
            int win = -1, maps_n = 0, fits = 0;
            for (int ci = 0; ci < CONFIG_COUNT; ci++)
                fits += cx->acc[cls][ci].n && (by_time ? cx->acc[cls][ci].ms / cx->acc[cls][ci].n : cx->acc[cls][ci].bytes) <= budget;
            if (!fits) continue; // nothing this cheap: no row
            bench_begin(b, "bases.winner");
            bench_param_str(b, "class", class_names[cls]);
            bench_param_str(b, "budget", by_time ? "projection_ms" : "bytes_rgb");
            bench_param_num(b, "budget_value", budget);
            json_key(b->json, "best_per_basis");
            json_object_begin(b->json);
            for (int ci = 0; ci < CONFIG_COUNT; ci++) { // the best config of each series within the budget
                const bases_acc *a = &cx->acc[cls][ci];
                if (!a->n || (by_time ? a->ms / a->n : a->bytes) > budget) continue;
                bool first = true, better = false;
                for (int cj = 0; cj < CONFIG_COUNT; cj++) {
                    const bases_acc *o = &cx->acc[cls][cj];
                    if (strcmp(configs[cj].series, configs[ci].series) || !o->n || (by_time ? o->ms / o->n : o->bytes) > budget) continue;
                    if (o->rel_l2 / o->n < a->rel_l2 / a->n) better = true;
                    if (cj < ci && o->rel_l2 / o->n == a->rel_l2 / a->n) first = false;
                }
                if (better || !first) continue;
                json_key(b->json, configs[ci].series);
                json_object_begin(b->json);
                json_kint(b->json, "terms", configs[ci].spec.terms);
                json_knumber(b->json, "irradiance_relative_l2", a->rel_l2 / a->n);
                json_knumber(b->json, "irradiance_smape", a->smape / a->n);
                json_object_end(b->json);
                if (a->rel_l2 / a->n < best) best = a->rel_l2 / a->n, win = ci, maps_n = a->n;
            }
            json_object_end(b->json);
            bench_param_str(b, "winner", win < 0 ? "none" : configs[win].series);
            bench_param_num(b, "winner_terms", win < 0 ? NAN : configs[win].spec.terms);
            bench_param_num(b, "winner_irradiance_relative_l2", best);
            json_kint(b->json, "maps", maps_n);
            bench_end(b);
            if (win >= 0)
                printf("  bases winner, %-6s maps, %s <= %g: %s K %u (mean irradiance rel L2 %.4g)\n", class_names[cls],
                       by_time ? "projection ms" : "bytes", budget, configs[win].series, configs[win].spec.terms, best);
        }
    }
}

static void make_normals(uint32_t size, bases_normals *nm)
{
    nm->count = 6 * size * size;
    nm->dir = bn_xcalloc(nm->count, sizeof *nm->dir);
    nm->sr = bn_xcalloc(nm->count, sizeof *nm->sr);
    for (uint32_t i = 0; i < nm->count; i++) {
        uint32_t f = i / (size * size), x = i % (size * size) % size, y = i % (size * size) / size;
        cubemap_texel_dir_d(size, (int)f, x, y, nm->dir[i]);
        nm->sr[i] = cubemap_texel_solid_angle_sr(size, x, y);
    }
}

// Loads map m into f on the cube of `probe` (a basis of the suite's R); false when absent or unreadable.
static bool load_field(bases_ctx *cx, const basis *probe, const bases_map *m, bases_field *f, const char **name)
{
    const char *path = m->shared ? bench_shared(cx->b, m->spec) : m->spec;
    *name = m->spec;
    if (!path) return false;
    image ll;
    if (envmap_open(path, m->shared ? 0 : (cx->b->smoke ? 128 : 1024), &ll)) return false;
    f->field = bn_xcalloc((size_t)probe->texel_count * 3, sizeof *f->field);
    bn_result r = basis_field_from_latlong(probe, &ll, m->spec, f->field);
    image_free(&ll);
    if (r) {
        free(f->field);
        f->field = NULL;
        return false;
    }
    f->e_ref = bn_xcalloc((size_t)cx->nm.count * 3, sizeof *f->e_ref);
    irradiance(probe, &cx->nm, (const double(*)[3])cx->tdir, f->field, f->e_ref);
    f->mean_e = 0;
    for (uint32_t i = 0; i < cx->nm.count * 3; i++) f->mean_e += f->e_ref[i] / (cx->nm.count * 3);
    return true;
}

// SG and PC lighting on the GPU (passes/basis_light.h) against the CPU, end to end from the lat-long map of the
// generated sky (the work does not depend on the content): GPU = the submission's wall time (lat-long -> cube
// conversion + moments) and the whole call (uploads of the tables, readback, the CPU solve from the moments); CPU =
// cubemap_from_latlong + basis_project in double on this machine's threads. Each: median of 3 calls after one
// untimed warm-up (1 in smoke runs).
static void gpu_rows(bases_ctx *cx)
{
    bench *b = cx->b;
    image ll;
    gpu_environment env;
    basis_light_pass pass;
    if (envmap_open("sky", b->smoke ? 128 : 1024, &ll)) return;
    bool ok = !gpu_environment_create(b->ctx, &ll, 1.0f, &env);
    bool have_pass = ok && !basis_light_pass_create(b->ctx, &pass);
    for (int ci = 0; ci < CONFIG_COUNT; ci++) {
        const bases_config *c = &configs[ci];
        if ((c->spec.kind != BASIS_SG && c->spec.kind != BASIS_PC) || (b->smoke && !c->smoke)) continue;
        basis_desc desc;
        uint32_t select_k;
        basis bs;
        bool made = have_pass && !basis_approx_desc(&c->spec, cx->r, "bases", &desc, &select_k) && !basis_init(&bs, &desc);
        double gpu[3], call[3], cpu[3];
        int reps = 0, want = b->smoke ? 1 : 3;
        bn_result res = made ? BN_OK : BN_EFAIL;
        double *coeffs = made ? bn_xcalloc((size_t)bs.coeff_count * 3, sizeof *coeffs) : NULL;
        double *field = made ? bn_xcalloc((size_t)bs.texel_count * 3, sizeof *field) : NULL;
        for (int k = 0; k <= want && !res; k++) {
            basis_light_out out = {0};
            double t0 = time_now_s();
            res = basis_light_project(b->ctx, &pass, &bs, &env.latlong, 1.0, "bases", coeffs, &out);
            double t1 = time_now_s();
            if (!res) res = basis_field_from_latlong(&bs, &ll, "sky", field);
            if (!res) basis_project(&bs, BASIS_LIGHT, field, 3, coeffs);
            if (k > 0) gpu[reps] = out.wall_ms, call[reps] = 1e3 * (t1 - t0), cpu[reps++] = 1e3 * (time_now_s() - t1);
        }
        bench_begin(b, "bases.gpu_project");
        bench_param_str(b, "map", "sky");
        bench_param_str(b, "series", c->series);
        bench_param_num(b, "terms", c->spec.terms);
        bench_param_num(b, "cube_size", cx->r);
        if (res) bench_failed(b, made ? "the GPU or CPU projection failed" : "the basis or the GPU pass could not be made");
        else {
            bench_param_num(b, "gpu_ms_median", median3(gpu, reps));
            bench_param_num(b, "call_ms_median", median3(call, reps));
            bench_param_num(b, "cpu_ms_median", median3(cpu, reps));
            printf("  bases gpu %-18s K %4u: GPU %.3f ms (call %.3f ms), CPU %.3f ms\n", c->series, c->spec.terms, median3(gpu, reps),
                   median3(call, reps), median3(cpu, reps));
        }
        bench_end(b);
        free(coeffs), free(field);
        if (made) basis_finish(&bs);
    }
    if (have_pass) basis_light_pass_destroy(b->ctx, &pass);
    if (ok) gpu_environment_destroy(b->ctx, &env);
    image_free(&ll);
}

void bench_suite_bases(bench *b)
{
    static bases_ctx cx;
    memset(&cx, 0, sizeof cx);
    cx.b = b;
    cx.r = b->smoke ? 16 : 64;
    make_normals(b->smoke ? 4 : 8, &cx.nm);
    basis probe;
    if (basis_init(&probe, &(basis_desc){.kind = BASIS_PC, .cube_size = cx.r, .terms = 1, .what = "bases"})) return;
    cx.tdir = bn_xcalloc(probe.texel_count, sizeof *cx.tdir);
    for (uint32_t t = 0; t < probe.texel_count; t++) basis_texel_dir(&probe, t, cx.tdir[t]);
    bases_field fields[MAP_COUNT] = {0};
    const char *names[MAP_COUNT];
    bool have[MAP_COUNT];
    for (int mi = 0; mi < MAP_COUNT; mi++) {
        have[mi] = (!b->smoke || !maps[mi].shared) && load_field(&cx, &probe, &maps[mi], &fields[mi], &names[mi]);
        if (!have[mi]) printf("  bases: %s left out (%s)\n", maps[mi].spec, b->smoke ? "smoke run" : "not found");
    }
    for (int ci = 0; ci < CONFIG_COUNT; ci++) {
        if (b->smoke && !configs[ci].smoke) continue;
        basis_desc desc;
        uint32_t select_k;
        basis bs;
        double t0 = time_now_s();
        bool ok = !basis_approx_desc(&configs[ci].spec, cx.r, "bases", &desc, &select_k) && !basis_init(&bs, &desc);
        double init_ms = 1e3 * (time_now_s() - t0);
        if (!ok) {
            bench_begin(b, "bases.irradiance");
            bench_param_str(b, "series", configs[ci].series);
            bench_param_num(b, "terms", configs[ci].spec.terms);
            bench_failed(b, "the basis could not be made");
            bench_end(b);
            continue;
        }
        for (int mi = 0; mi < MAP_COUNT; mi++)
            if (have[mi]) run_point(&cx, &maps[mi], names[mi], &fields[mi], ci, &bs, select_k, init_ms);
        basis_finish(&bs);
    }
    for (int cls = 0; cls < CLASS_COUNT; cls++) write_class(&cx, cls);
    gpu_rows(&cx);
    for (int mi = 0; mi < MAP_COUNT; mi++) free(fields[mi].field), free(fields[mi].e_ref);
    free(cx.tdir), free(cx.nm.dir), free(cx.nm.sr);
    basis_finish(&probe);
}
