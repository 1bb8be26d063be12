// Suite "bases_prt": issue 11 part 2, shadowed PRT in SH, ZH, SG and PC on prt-object against the path tracer
// (docs/bases.md "The study, part (2)"), under one low-, one medium- and one high-frequency generated map (sky:sun=0,
// studio, sky with its sun) and, on prt-object in full runs, the shared HDRs of part 1's classes (low:
// moonless_golf; medium: blender_studio, blender_interior, polyhaven_lobby; high: polyhaven_sky, blender_sunrise,
// spot1Lux; absent ones left out; --smoke: polyhaven_sky alone). Per map one path-traced reference (--bounces 0:
// the map's direct light, what shadowed transport is) and the metric of haar_accuracy (prt_accuracy.h: relative RMS
// error over the geometry's pixels, the reference's noise removed; null with its upper bound when within 2 sigma of
// 0). The bakes are made once and serve every map:
//   SH   shadowed, order 6 (its first L^2 coefficients for L = 1..6), 1024 rays; bytes L^2 x 4
//   ZH   the SH bake truncated to order L (bit for bit an order-L bake of the same rays) fitted with N lobes per
//        vertex (prt_zh_fit_transport, the search of ZH_FIT_VERSION 2): L = 3 with N = 1, 2, 3 (3 reproduce it) and
//        L = 4, 5, 6 with N = 1 .. 4 (N (8 + 4 L) bytes: under SH's 4 L^2 at the same order); relit through the
//        lobes' SH expansion (the SH frame at order L); bytes N (8 + 4 L)
//   PC   K = 6, 24, 96 and SG K = 6, 12, 24, 48, 96 from one Haar-route dense bake at R = 16 (prt_dense_bake_scene);
//        the SG lighting fitted by NNLS and by LS (two points per K, the same transport); bytes K x 4
// Every point: the median wall time per submit of repeated frames (shade + draw; the lighting made once before,
// excluded) and the error. Charts bases-prt-<class>-bytes: error against transport bytes per vertex, one line per
// basis; the same on the shared Suzanne (full runs only; charts bases-prt-suzanne-<class>-bytes); on the shared HDRs
// the class means of the error against bytes and against frame time (charts bases-prt-shared-<class>-bytes, -time;
// a mean with a point below its reference's noise is drawn at its upper bound, labelled "<="). --smoke: SH
// order 3 (ZH N = 1), R = 8, PC 6 and 24, SG 6 and 24, no subdivision, 32 spp; full: 256 spp (a 2-core machine's
// budget).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/envmap.h"
#include "passes/prt_bake.h"
#include "passes/prt_dense_bake.h"
#include "passes/prt_render.h"
#include "prt_accuracy.h"

typedef struct bp_map {
    const char *cls, *spec;
    bench_chart_id chart, suzanne_chart; // generated maps: per scene; shared maps: the class's bytes chart
    bench_chart_id time_chart;           // shared maps: the class's time chart
    bool shared;                         // a path under ../shared/data: prt-object only, class means
} bp_map;

// A class mean over the shared maps: one per class and point (points come in the same order for every map).
#define BP_MAX_POINTS 64
typedef struct bp_mean {
    char series[48], label[24];
    double bytes, y, ms;
    int n;
    bool bound; // some map's error was below its noise: y sums its upper bound
} bp_mean;

typedef struct bp_point {
    acc_point a;             // method = basis name, rule = SG fit, order, terms, bytes, ms, e, sigma
    const char *scene, *map, *cls;
    bench_chart_id chart;
    double prep_s, prep_error; // ZH: fit time and fit error; PC, SG: conversion time; NAN otherwise
    bp_mean *mean;           // shared maps: this point's class mean, else NULL (the point goes on p->chart)
} bp_point;

static void bp_write(bench *b, const bp_point *p, const char *why)
{
    const acc_point *a = &p->a;
    bool failed = why || !isfinite(a->e) || !isfinite(a->ms);
    bool resolved = !failed && a->e > 2 * a->sigma;
    double upper = a->e + 2 * (isfinite(a->sigma) ? a->sigma : 0);
    bench_begin(b, "bases_prt.point");
    bench_param_str(b, "scene", p->scene);
    bench_param_str(b, "map", p->map);
    bench_param_str(b, "class", p->cls);
    bench_param_str(b, "basis", a->method);
    if (a->rule) bench_param_str(b, "fit", a->rule);
    bench_param_num(b, "terms", a->terms);
    if (a->order) bench_param_num(b, "order", a->order);
    if (a->cube) bench_param_num(b, "cube_size", a->cube);
    bench_param_num(b, "transport_bytes_per_vertex", a->bytes);
    bench_param_num(b, "prep_s", p->prep_s);
    bench_param_num(b, "zh_fit_error", p->prep_error);
    if (failed) bench_failed(b, why ? why : "the time or the error could not be measured");
    bench_param_num(b, "wall_median_ms", failed ? NAN : a->ms);
    bench_param_str(b, "time_includes", "frame: shade (K-term dot product per vertex) + draw; the lighting made once before, excluded");
    json_kint(b->json, "timed_runs", b->frames);
    bench_param_num(b, "relative_rms_error", resolved ? a->e : NAN);
    bench_param_num(b, "relative_rms_error_sigma", failed ? NAN : a->sigma);
    json_kbool(b->json, "error_resolved", resolved);
    bench_param_num(b, "relative_rms_error_upper", failed ? NAN : upper);
    bench_end(b);
    if (failed) return;
    char label[24], series[48];
    snprintf(label, sizeof label, "%s%u", !strcmp(a->method, "sh") ? "L=" : "K=", !strcmp(a->method, "sh") ? (unsigned)a->order : a->terms);
    if (!strcmp(a->method, "sh")) snprintf(series, sizeof series, "SH");
    else if (!strcmp(a->method, "zh")) snprintf(series, sizeof series, "ZH, order %d", a->order);
    else if (!strcmp(a->method, "sg")) snprintf(series, sizeof series, "SG %s", !strcmp(a->rule, "ls") ? "LS" : "NNLS");
    else snprintf(series, sizeof series, "PC");
    if (p->mean) {
        bp_mean *m = p->mean;
        snprintf(m->series, sizeof m->series, "%s", series), snprintf(m->label, sizeof m->label, "%s", label);
        m->bytes = a->bytes, m->y += resolved ? a->e : upper, m->ms += a->ms, m->n++, m->bound |= !resolved;
    } else {
        if (!resolved) strncat(label, " <=", sizeof label - strlen(label) - 1);
        bench_chart_point(b, p->chart, series, label, a->bytes, resolved ? a->e : upper);
    }
    printf("  bases_prt %-6s %-3s %-4s terms %3u %6.0f B/vertex: %8.3f ms", p->cls, a->method, a->rule ? a->rule : "", a->terms, a->bytes,
           a->ms);
    if (resolved) printf(", error %.4f +- %.4f\n", a->e, a->sigma);
    else printf(", error below the reference's noise: <= %.4f\n", upper);
}

static void rec(bench *b, VkCommandBuffer cmd, void *r, acc_bed *bed, bool redo)
{
    (void)redo;
    prt_renderer *pr = r;
    gpu_timer_frame_begin(b->ctx, &pr->timer, cmd);
    prt_record(b->ctx, cmd, pr, &bed->gs, &bed->env, &bed->cam);
}

// Times and measures the renderer's frame, writes the row, destroys the renderer.
static void frame_point(bench *b, acc_bed *bed, prt_renderer *r, bp_point *p)
{
    p->a.ms = acc_time(b, rec, r, bed, false);
    if (isfinite(p->a.ms)) acc_error(bed, &r->hdr, b, &p->a);
    bp_write(b, p, isfinite(p->a.ms) ? NULL : "a frame's submit failed");
    prt_renderer_destroy(b->ctx, r);
}

static void sh_point(bench *b, acc_bed *bed, const prt_data *d, int order, bp_point p)
{
    p.a.order = order;
    if (!p.a.method) p.a.method = "sh", p.a.terms = (uint32_t)(order * order), p.a.bytes = order * order * 4.0;
    sh_coeffs map, light;
    prt_renderer r;
    const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    if (prt_lighting_project(b->ctx, &bed->env, order, &map) ||
        prt_renderer_create(b->ctx, d, &(prt_render_settings){.width = b->width, .height = b->height, .order = order, .timer_slots = 1}, &r)) {
        bp_write(b, &p, "the SH renderer could not be made");
        return;
    }
    prt_lighting_prepare(&map, id, NULL, &light);
    prt_renderer_set_lighting(&r, &light);
    frame_point(b, bed, &r, &p);
}

static void dense_point(bench *b, acc_bed *bed, const prt_dense_data *d, const image *env_img, basis_fit fit, bp_point p)
{
    basis_approx_spec spec = d->spec;
    spec.fit = fit;
    p.a.method = basis_kind_name(spec.kind), p.a.rule = spec.kind == BASIS_SG ? (fit == BASIS_FIT_LS ? "ls" : "nnls") : NULL;
    p.a.terms = d->coeff_count, p.a.cube = d->cube_size, p.a.bytes = (double)prt_dense_bytes_per_vertex(d), p.prep_s = d->convert_s;
    basis bs;
    prt_renderer r;
    if (prt_dense_basis(&spec, d->cube_size, "bases_prt", &bs)) {
        bp_write(b, &p, "the basis could not be made");
        return;
    }
    double *field = malloc(3 * sizeof(double) * bs.texel_count), *light = malloc(3 * sizeof(double) * bs.coeff_count);
    bn_result res = basis_field_from_latlong(&bs, env_img, "bases_prt map", field);
    if (!res) prt_dense_light(&bs, field, 1.0, light);
    basis_finish(&bs);
    if (res || prt_renderer_create_terms(b->ctx, &d->mesh, d->coeff_count, d->rows,
                                         &(prt_render_settings){.width = b->width, .height = b->height, .timer_slots = 1}, &r)) {
        free(field), free(light);
        bp_write(b, &p, "the lighting or the renderer could not be made");
        return;
    }
    prt_renderer_set_terms_lighting(&r, light);
    free(field), free(light);
    frame_point(b, bed, &r, &p);
}

#define BP_MAX_DENSE 8
// ZH configurations: order L, N lobes.
static const struct bp_zh { int order; uint32_t lobes; } bp_zh_full[] = {
    {3, 1}, {3, 2}, {3, 3}, {4, 1}, {4, 2}, {4, 3}, {4, 4}, {5, 1}, {5, 2}, {5, 3}, {5, 4}, {6, 1}, {6, 2}, {6, 3}, {6, 4}};
#define BP_MAX_ZH (int)(sizeof bp_zh_full / sizeof *bp_zh_full)

typedef struct bp_bakes {
    prt_data sh;                          // SH order 6 (smoke: 3); ZH fits its truncations
    float *zh_rows[BP_MAX_ZH];            // the fitted expansions at their order, bp_zh_full[0 .. nz)
    double zh_s[BP_MAX_ZH], zh_err[BP_MAX_ZH];
    int nz;
    prt_dense_data dense[BP_MAX_DENSE];
    uint32_t nd;
} bp_bakes;

// d as a transport of `order` <= its own with `rows` (order^2 x channels floats per vertex) in place of its own:
// a view sharing d's mesh, never freed.
static prt_data bp_zh_view(const prt_data *d, int order, float *rows)
{
    prt_data v = *d;
    v.settings.order = order, v.diffuse = rows, v.glossy = NULL;
    return v;
}

// Fits every ZH configuration to the truncations of k->sh (the first L^2 coefficients of each vertex's row).
static bn_result fit_zh(bench *b, bp_bakes *k)
{
    k->nz = b->smoke ? 1 : BP_MAX_ZH;
    const prt_data *d = &k->sh;
    size_t from = prt_diffuse_floats(d->settings.order, d->channels);
    for (int i = 0; i < k->nz; i++) {
        int order = bp_zh_full[i].order;
        size_t to = prt_diffuse_floats(order, d->channels);
        float *rows = malloc((size_t)d->mesh.vertex_count * to * sizeof *rows);
        if (!rows) return BN_EFAIL;
        for (uint32_t v = 0; v < d->mesh.vertex_count; v++) memcpy(rows + v * to, d->diffuse + v * from, to * sizeof *rows);
        k->zh_rows[i] = rows;
        prt_data view = bp_zh_view(d, order, rows);
        bn_result r = prt_zh_fit_transport(&view, bp_zh_full[i].lobes, &k->zh_err[i], &k->zh_s[i]);
        if (r) return r;
        printf("  bases_prt zh fit: %u lobes at order %d, %u vertices, %.2f s, relative error %.4g\n", bp_zh_full[i].lobes, order,
               d->mesh.vertex_count, k->zh_s[i], k->zh_err[i]);
    }
    return BN_OK;
}

static bn_result make_bakes(bench *b, const scene *po, bp_bakes *k)
{
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = b->smoke ? 3 : 6, st.rays = b->smoke ? 64 : 1024, st.max_edge_m = b->smoke ? 0 : -1;
    bn_result r = prt_bake_scene(b->ctx, po, &st, &(prt_bake_desc){.quiet = true}, &k->sh, NULL);
    if (!r) r = fit_zh(b, k);
    static const basis_approx_spec full[] = {{BASIS_PC, 6, 0, 0},  {BASIS_PC, 24, 0, 0}, {BASIS_PC, 96, 0, 0}, {BASIS_SG, 6, 0, 0},
                                             {BASIS_SG, 12, 0, 0}, {BASIS_SG, 24, 0, 0}, {BASIS_SG, 48, 0, 0}, {BASIS_SG, 96, 0, 0}};
    static const basis_approx_spec smoke[] = {{BASIS_PC, 6, 0, 0}, {BASIS_PC, 24, 0, 0}, {BASIS_SG, 6, 0, 0}, {BASIS_SG, 24, 0, 0}};
    k->nd = b->smoke ? 4 : 8;
    prt_haar_settings hs;
    prt_haar_settings_default(&hs, PRT_SHADOWED);
    hs.cube_size = b->smoke ? 8 : 16, hs.max_edge_m = b->smoke ? 0 : -1;
    double t0 = time_now_s();
    if (!r) r = prt_dense_bake_scene(b->ctx, po, &hs, b->smoke ? smoke : full, k->nd, true, 0, k->dense);
    if (!r) printf("  bases_prt dense bake: R = %u, %u vertices, %u bases, %.1f s\n", hs.cube_size, k->dense[0].mesh.vertex_count, k->nd,
                   time_now_s() - t0);
    return r;
}

static void free_bakes(bp_bakes *k)
{
    prt_data_free(&k->sh);
    for (int i = 0; i < BP_MAX_ZH; i++) free(k->zh_rows[i]);
    for (uint32_t i = 0; i < k->nd; i++) prt_dense_data_free(&k->dense[i]);
}

// p with its class mean: the n-th point of every map (the same configuration), counted by *n.
static bp_point bp_next(bp_point p, bp_mean *means, int *n)
{
    p.mean = means && *n < BP_MAX_POINTS ? &means[*n] : NULL;
    ++*n;
    return p;
}

// Every point of one map; `means` (shared maps: the class's, BP_MAX_POINTS) takes them instead of the chart.
static void map_points(bench *b, acc_bed *bed, bp_bakes *k, const char *scene_name, const bp_map *m, const image *env_img,
                       bp_mean *means)
{
    bool suz = strcmp(scene_name, "prt-object") != 0;
    bp_point base = {.a = {.ms = NAN, .redo_ms = NAN, .e = NAN, .sigma = NAN}, .scene = scene_name, .map = m->spec, .cls = m->cls,
                     .chart = suz ? m->suzanne_chart : m->chart, .prep_s = NAN, .prep_error = NAN};
    int n = 0;
    for (int order = 1; order <= k->sh.settings.order; order++) sh_point(b, bed, &k->sh, order, bp_next(base, means, &n));
    for (int i = 0; i < k->nz; i++) {
        bp_point p = base;
        int order = bp_zh_full[i].order;
        p.a.method = "zh", p.a.terms = bp_zh_full[i].lobes, p.a.bytes = (double)prt_zh_bytes_per_vertex(order, p.a.terms, 1);
        p.prep_s = k->zh_s[i], p.prep_error = k->zh_err[i];
        prt_data view = bp_zh_view(&k->sh, order, k->zh_rows[i]);
        sh_point(b, bed, &view, order, bp_next(p, means, &n));
    }
    for (uint32_t i = 0; i < k->nd; i++) {
        dense_point(b, bed, &k->dense[i], env_img, BASIS_FIT_NNLS, bp_next(base, means, &n));
        if (k->dense[i].spec.kind == BASIS_SG) dense_point(b, bed, &k->dense[i], env_img, BASIS_FIT_LS, bp_next(base, means, &n));
    }
}

// The class means of the shared maps as chart points: error against bytes and against frame time.
static void write_means(bench *b, const bp_map *m, const bp_mean *means)
{
    for (int i = 0; i < BP_MAX_POINTS; i++) {
        const bp_mean *p = &means[i];
        if (!p->n) continue;
        char label[32];
        snprintf(label, sizeof label, "%s%s", p->label, p->bound ? " <=" : "");
        bench_chart_point(b, m->chart, p->series, label, p->bytes, p->y / p->n);
        bench_chart_point(b, m->time_chart, p->series, label, p->ms / p->n, p->y / p->n);
    }
}

#define BP_SHARED(cls, file, c) {cls, "env/" file, BENCH_CHART_BASES_PRT_SHARED_##c##_BYTES, 0, BENCH_CHART_BASES_PRT_SHARED_##c##_TIME, true}
static const bp_map bp_maps[] = {
    {"low", "sky:sun=0", BENCH_CHART_BASES_PRT_LOW_BYTES, BENCH_CHART_BASES_PRT_SUZANNE_LOW_BYTES, 0, false},
    {"medium", "studio", BENCH_CHART_BASES_PRT_MEDIUM_BYTES, BENCH_CHART_BASES_PRT_SUZANNE_MEDIUM_BYTES, 0, false},
    {"high", "sky", BENCH_CHART_BASES_PRT_HIGH_BYTES, BENCH_CHART_BASES_PRT_SUZANNE_HIGH_BYTES, 0, false},
    BP_SHARED("low", "moonless_golf_1k.hdr", LOW),
    BP_SHARED("medium", "blender_studio.exr", MEDIUM),
    BP_SHARED("medium", "blender_interior.exr", MEDIUM),
    BP_SHARED("medium", "polyhaven_lobby_512.exr", MEDIUM),
    BP_SHARED("high", "polyhaven_sky_512.exr", HIGH),
    BP_SHARED("high", "blender_sunrise.exr", HIGH),
    BP_SHARED("high", "spot1Lux.hdr", HIGH),
};
#define BP_MAP_COUNT (int)(sizeof bp_maps / sizeof *bp_maps)
#define BP_SMOKE_SHARED "env/polyhaven_sky_512.exr" // the one shared map of smoke runs

static int class_index(const char *cls) { return !strcmp(cls, "low") ? 0 : !strcmp(cls, "medium") ? 1 : 2; }

// Every point of one scene under the generated maps and (prt-object) the shared ones that are present.
static void scene_study(bench *b, const char *name, const scene *po)
{
    acc_bed bed = {0};
    bp_bakes k = {0};
    static bp_mean means[3][BP_MAX_POINTS]; // per class, over the shared maps
    memset(means, 0, sizeof means);
    bool shared_ok = !strcmp(name, "prt-object");
    camera_from_scene(po, -1, b->width, b->height, &bed.cam);
    bool have_gs = gpu_scene_create(b->ctx, po, &bed.gs) == BN_OK;
    if (!have_gs || make_bakes(b, po, &k)) {
        bench_begin(b, "bases_prt.point");
        bench_param_str(b, "scene", name);
        bench_failed(b, "the scene or a bake could not be made");
        bench_end(b);
    }
    for (int i = 0; have_gs && k.nd && i < BP_MAP_COUNT; i++) {
        const bp_map *m = &bp_maps[i];
        const char *path = m->spec;
        if (m->shared) {
            bool want = shared_ok && (!b->smoke || !strcmp(m->spec, BP_SMOKE_SHARED));
            path = want ? bench_shared(b, m->spec) : NULL;
            if (!path) {
                if (want) printf("  bases_prt: %s left out (not found)\n", m->spec);
                continue;
            }
        }
        image env_img = {0};
        bool ok = envmap_open(path, m->shared ? 0 : (b->smoke ? 128 : 1024), &env_img) == BN_OK;
        bool have_env = ok && gpu_environment_create(b->ctx, &env_img, 1.0f, &bed.env) == BN_OK;
        // 32 spp in the smoke run; 256 in the full one (the sun's noise: the rows say when an error is not resolved).
        if (!have_env || acc_reference(b, po, &env_img, b->smoke ? 32 : 256, &bed)) {
            bench_begin(b, "bases_prt.point");
            bench_param_str(b, "scene", name);
            bench_param_str(b, "map", m->spec);
            bench_failed(b, "the map or its reference could not be made");
            bench_end(b);
        } else {
            map_points(b, &bed, &k, name, m, &env_img, m->shared ? means[class_index(m->cls)] : NULL);
        }
        image_free(&bed.ref);
        free(bed.var), free(bed.mask);
        bed.var = NULL, bed.mask = NULL;
        if (have_env) gpu_environment_destroy(b->ctx, &bed.env);
        image_free(&env_img);
    }
    for (int i = 0; i < BP_MAP_COUNT; i++) // each shared class's charts once (its first map names them)
        if (bp_maps[i].shared && (i == 0 || strcmp(bp_maps[i - 1].cls, bp_maps[i].cls)))
            write_means(b, &bp_maps[i], means[class_index(bp_maps[i].cls)]);
    free_bakes(&k);
    if (have_gs) gpu_scene_destroy(b->ctx, &bed.gs);
}

void bench_suite_bases_prt(bench *b)
{
    scene po;
    if (scene_builtin("prt-object", &po) == BN_OK) {
        scene_study(b, "prt-object", &po);
        scene_free(&po);
    }
    // The shared Suzanne (full runs only, as suite prt): the same study on a second, organic mesh.
    const char *suz = bench_shared(b, "gltf/Suzanne/glTF/Suzanne.gltf");
    scene s;
    if (suz && !b->smoke && scene_load(suz, &(scene_load_opts){0}, &s) == BN_OK) {
        scene_study(b, "Suzanne", &s);
        scene_free(&s);
    }
}
