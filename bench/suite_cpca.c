// Suite "cpca": issue 13's clustered PCA of PRT transport (prt/prt_cpca.h; Sloan, Hall, Hart & Snyder 2003) on
// prt-object under the sun-less sky (docs/prt.md "CPCA"): error against bytes as the paper plots it, for n' = 0
// (pure VQ), 1, 2, 4, 8, 16 PCA vectors per cluster, next to the f32 and f16 forms of the same bake.
//   cpca.point   per transport (diffuse: shadowed, order 5, D = 25; glossy: shadowed glossy, order 3, D = (1 + 9) x 9
//                = 90, the diffuse vector with the matrix) and per form (f32; f16: the bake rounded to half floats,
//                as --compact stores it; cpca with C clusters and n' vectors, relit from the compressed form on the
//                GPU; cpca16: the same compression in the paper's storage, 16-bit cluster index and weights,
//                prt_cpca_q16): transport bytes per vertex (f32 D x 4, f16 D x 2, cpca 4 + 4 n' + the clusters' C (1 +
//                n') D x 4 shared out, cpca16 2 + 2 n' + the clusters' C ((1 + n') D + n') x 4), the compression ratio against f32, the transport's relative L2 error
//                (prt_cpca_rel_error), the image's relative RMS error against the path tracer (the metric of
//                haar_accuracy: prt_accuracy.h, the reference's noise removed) and against the uncompressed (f32) PRT
//                image (geometry pixels, plain relative RMS), the CPCA build time, and the median wall time of repeated
//                frames (CPCA: the per-cluster projection + per-vertex shading + draw; f32/f16: the SH shading + draw).
// Charts cpca-diffuse-bytes and cpca-glossy-bytes: error against the path tracer over bytes per vertex, one line per
// cluster count and form (cpca, cpca16) and one point each for f32 and f16. --smoke: order 3 diffuse, glossy order 2,
// no subdivision, 16 clusters, n' 0 and 2, 16 spp. The full run: the default subdivision, C = 16, 64 and 256, 256 spp.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/envmap.h"
#include "passes/prt_bake.h"
#include "passes/prt_cpca_render.h"
#include "prt_accuracy.h"

typedef struct cp_point {
    const char *transport, *form; // "diffuse" / "glossy"; "f32", "f16", "cpca", "cpca16"
    int order;
    uint32_t dim, clusters, vectors;
    double bytes, ratio, transport_error, build_s, ms, e, sigma, e_f32;
} cp_point;

static void cp_write(bench *b, const cp_point *p, bench_chart_id chart, const char *why)
{
    bool failed = why || !isfinite(p->e) || !isfinite(p->ms);
    bool resolved = !failed && p->e > 2 * p->sigma;
    double upper = p->e + 2 * (isfinite(p->sigma) ? p->sigma : 0);
    bench_begin(b, "cpca.point");
    bench_param_str(b, "scene", "prt-object");
    bench_param_str(b, "map", "sky:sun=0");
    bench_param_str(b, "transport", p->transport);
    bench_param_num(b, "order", p->order);
    bench_param_num(b, "dimension", p->dim);
    bench_param_str(b, "form", p->form);
    const bool cpca = !strncmp(p->form, "cpca", 4); // "cpca" (u32 index, f32 weights) or "cpca16" (the 16-bit form)
    if (cpca) bench_param_num(b, "clusters", p->clusters), bench_param_num(b, "vectors", p->vectors);
    bench_param_num(b, "transport_bytes_per_vertex", p->bytes);
    bench_param_num(b, "ratio_to_f32", p->ratio);
    bench_param_num(b, "transport_relative_l2_error", p->transport_error);
    bench_param_num(b, "build_s", p->build_s);
    if (failed) bench_failed(b, why ? why : "the time or the error could not be measured");
    bench_param_num(b, "wall_median_ms", failed ? NAN : p->ms);
    bench_param_str(b, "time_includes", cpca ? "frame: per-cluster lighting projection + per-vertex shading + draw"
                                                                  : "frame: SH shading (dot product per vertex) + draw");
    json_kint(b->json, "timed_runs", b->frames);
    bench_param_num(b, "relative_rms_error", resolved ? p->e : NAN);
    bench_param_num(b, "relative_rms_error_sigma", failed ? NAN : p->sigma);
    json_kbool(b->json, "error_resolved", resolved);
    bench_param_num(b, "relative_rms_error_upper", failed ? NAN : upper);
    bench_param_num(b, "relative_rms_error_against_f32_prt", failed ? NAN : p->e_f32);
    bench_end(b);
    if (failed) return;
    char series[48], label[24];
    if (cpca) {
        snprintf(series, sizeof series, "CPCA%s, %u clusters", strcmp(p->form, "cpca16") ? "" : " 16-bit", p->clusters);
        snprintf(label, sizeof label, "n'=%u%s", p->vectors, resolved ? "" : " <=");
    } else {
        snprintf(series, sizeof series, "%s", p->form);
        snprintf(label, sizeof label, "%s%s", p->form, resolved ? "" : " <=");
    }
    bench_chart_point(b, chart, series, label, p->bytes, resolved ? p->e : upper);
    if (!strcmp(p->form, "f32"))
        printf("  cpca %-7s f32 (the reference form): %7.1f B/vertex, %7.3f ms, error %.4f +- %.4f\n", p->transport, p->bytes, p->ms, p->e,
               p->sigma);
    else
        printf("  cpca %-7s %-6s C %4u n' %2u: %7.1f B/vertex (%5.1fx), transport error %.3g, %7.3f ms, error %.4f +- %.4f (vs f32 PRT %.3g)\n",
               p->transport, p->form, p->clusters, p->vectors, p->bytes, p->ratio, p->transport_error, p->ms, p->e, p->sigma, p->e_f32);
}

// Plain relative RMS of a frame against the f32 PRT frame over the geometry's pixels.
static double rel_rms(const image *a, const image *ref, const uint8_t *mask)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < (size_t)a->width * a->height; i++)
        for (int c = 0; mask[i] && c < 3; c++) {
            double d = (double)a->px[4 * i + c] - ref->px[4 * i + c];
            num += d * d, den += (double)ref->px[4 * i + c] * ref->px[4 * i + c];
        }
    return den > 0 ? sqrt(num / den) : NAN;
}

typedef struct cp_frame {
    bool cpca;
    prt_renderer *sh;
    prt_cpca_renderer *cp;
} cp_frame;

static void rec(bench *b, VkCommandBuffer cmd, void *r, acc_bed *bed, bool redo)
{
    (void)redo;
    cp_frame *f = r;
    gpu_timer_frame_begin(b->ctx, f->cpca ? &f->cp->base.timer : &f->sh->timer, cmd);
    if (f->cpca) prt_cpca_record(b->ctx, cmd, f->cp, &bed->gs, &bed->env, &bed->cam);
    else prt_record(b->ctx, cmd, f->sh, &bed->gs, &bed->env, &bed->cam);
}

// Times the frame and measures it against the reference and (when f32 is set) the f32 PRT frame; *keep: the frame.
static void measure(bench *b, acc_bed *bed, cp_frame *f, gpu_image *hdr, const image *f32, cp_point *p, image *keep)
{
    acc_point a = {.e = NAN, .sigma = NAN};
    p->ms = acc_time(b, rec, f, bed, false);
    if (isfinite(p->ms)) acc_error(bed, hdr, b, &a);
    p->e = a.e, p->sigma = a.sigma, p->e_f32 = NAN;
    image img;
    if (image_alloc(&img, b->width, b->height, "cpca frame")) return;
    if (!gpu_image_readback(b->ctx, hdr, 0, img.px, (size_t)b->width * b->height * 16)) {
        if (f32) p->e_f32 = rel_rms(&img, f32, bed->mask);
        if (keep) {
            *keep = img;
            return;
        }
    }
    image_free(&img);
}

static void sh_point(bench *b, acc_bed *bed, const prt_data *d, const sh_coeffs *light, cp_point p, bench_chart_id chart, const image *f32,
                     image *keep)
{
    prt_renderer r;
    if (prt_renderer_create(b->ctx, d, &(prt_render_settings){.width = b->width, .height = b->height, .order = p.order, .timer_slots = 1}, &r)) {
        cp_write(b, &p, chart, "the SH renderer could not be made");
        return;
    }
    prt_renderer_set_lighting(&r, light);
    measure(b, bed, &(cp_frame){.sh = &r}, &r.hdr, f32, &p, keep);
    cp_write(b, &p, chart, isfinite(p.ms) ? NULL : "a frame's submit failed");
    prt_renderer_destroy(b->ctx, &r);
}

// One CPCA point's frames: c (its 16-bit form q when given) relit on the GPU, timed and measured.
static void cpca_frame(bench *b, acc_bed *bed, const prt_data *d, const prt_cpca *c, const prt_cpca_q16 *q, const prt_cpca_layout *lay,
                       const sh_coeffs *light, cp_point p, bench_chart_id chart, const image *f32)
{
    prt_cpca_renderer r;
    if (prt_cpca_renderer_create(b->ctx, &d->mesh, c, q, lay, &(prt_render_settings){.width = b->width, .height = b->height, .timer_slots = 1},
                                 &r)) {
        cp_write(b, &p, chart, "the CPCA renderer could not be made");
        return;
    }
    prt_cpca_renderer_set_lighting(&r, light);
    measure(b, bed, &(cp_frame){.cpca = true, .cp = &r}, &r.base.hdr, f32, &p, NULL);
    cp_write(b, &p, chart, isfinite(p.ms) ? NULL : "a frame's submit failed");
    prt_cpca_renderer_destroy(b->ctx, &r);
}

static void cpca_point(bench *b, acc_bed *bed, const prt_data *d, const float *x, const prt_cpca_layout *lay, const sh_coeffs *light,
                       cp_point p, bench_chart_id chart, const image *f32)
{
    prt_cpca c;
    double t0 = time_now_s();
    if (prt_cpca_build(x, d->mesh.vertex_count, p.dim, &(prt_cpca_desc){.clusters = p.clusters, .vectors = p.vectors,
                                                                         .refine = PRT_CPCA_DEFAULT_REFINE, .what = "cpca suite"}, &c)) {
        cp_write(b, &p, chart, "the compression failed");
        return;
    }
    p.build_s = time_now_s() - t0;
    p.bytes = prt_cpca_bytes(&c), p.ratio = 4.0 * p.dim / p.bytes, p.transport_error = prt_cpca_rel_error(&c);
    cpca_frame(b, bed, d, &c, NULL, lay, light, p, chart, f32);
    // The same compression in the paper's storage (prt_cpca_q16: 16-bit index and weights, 2 + 2 n' bytes per vertex).
    prt_cpca_q16 q;
    p.form = "cpca16";
    if (prt_cpca_quantize(&c, x, &q)) {
        cp_write(b, &p, chart, "the 16-bit form could not be made");
    } else {
        p.bytes = prt_cpca_q16_bytes(&c), p.ratio = 4.0 * p.dim / p.bytes, p.transport_error = prt_cpca_rel_error(&c);
        cpca_frame(b, bed, d, &c, &q, lay, light, p, chart, f32);
        prt_cpca_q16_free(&q);
    }
    prt_cpca_free(&c);
}

// The transport's relative L2 error when rounded to half floats (in place: d then holds the f16 form).
static double round_to_half(prt_data *d)
{
    double num = 0, den = 0;
    size_t nd = (size_t)d->mesh.vertex_count * prt_diffuse_floats(d->settings.order, d->channels);
    size_t ng = d->glossy ? (size_t)d->mesh.vertex_count * prt_glossy_floats(d->settings.order, d->channels) : 0;
    float *arrays[2] = {d->diffuse, d->glossy};
    size_t counts[2] = {nd, ng};
    for (int a = 0; a < 2; a++)
        for (size_t i = 0; i < counts[a]; i++) {
            float h = image_half_to_float(image_float_to_half(arrays[a][i]));
            num += ((double)h - arrays[a][i]) * ((double)h - arrays[a][i]), den += (double)arrays[a][i] * arrays[a][i];
            arrays[a][i] = h;
        }
    return den > 0 ? sqrt(num / den) : 0;
}

static void transport_study(bench *b, acc_bed *bed, const scene *po, prt_transport t, int order, bench_chart_id chart)
{
    const char *name = t == PRT_GLOSSY ? "glossy" : "diffuse";
    prt_settings st;
    prt_settings_default(&st, t);
    st.order = order, st.bounces = 0, st.rays = b->smoke ? 64 : 1024, st.max_edge_m = b->smoke ? 0 : -1;
    prt_data d = {0};
    sh_coeffs map, light;
    const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    cp_point base = {.transport = name, .order = order, .transport_error = NAN, .build_s = NAN, .ms = NAN, .e = NAN, .sigma = NAN,
                     .e_f32 = NAN};
    if (prt_bake_scene(b->ctx, po, &st, &(prt_bake_desc){.quiet = true}, &d, NULL) || prt_lighting_project(b->ctx, &bed->env, order, &map)) {
        base.form = "f32";
        cp_write(b, &base, chart, "the bake or the lighting could not be made");
        prt_data_free(&d);
        return;
    }
    prt_lighting_prepare(&map, id, NULL, &light);
    prt_cpca_layout lay;
    float *x = prt_cpca_vectors(&d, order, &lay);
    base.dim = prt_cpca_dim(&lay);
    printf("  cpca %s bake: order %d, %u vertices, D = %u\n", name, order, d.mesh.vertex_count, base.dim);
    image f32 = {0};
    cp_point p = base;
    p.form = "f32", p.bytes = 4.0 * base.dim, p.ratio = 1, p.transport_error = NAN; // the reference form: no error against itself
    sh_point(b, bed, &d, &light, p, chart, NULL, &f32);
    static const uint32_t full_c[] = {16, 64, 256}, smoke_c[] = {16}, full_n[] = {0, 1, 2, 4, 8, 16}, smoke_n[] = {0, 2};
    const uint32_t *cs = b->smoke ? smoke_c : full_c, *ns = b->smoke ? smoke_n : full_n;
    const int ncs = b->smoke ? 1 : 3, nns = b->smoke ? 2 : 6;
    for (int ci = 0; x && f32.px && ci < ncs; ci++)
        for (int ni = 0; ni < nns; ni++) {
            if (ns[ni] > base.dim || cs[ci] > d.mesh.vertex_count) continue;
            p = base;
            p.form = "cpca", p.clusters = cs[ci], p.vectors = ns[ni];
            cpca_point(b, bed, &d, x, &lay, &light, p, chart, &f32);
        }
    p = base;
    p.form = "f16", p.bytes = 2.0 * base.dim, p.ratio = 2, p.transport_error = round_to_half(&d);
    if (f32.px) sh_point(b, bed, &d, &light, p, chart, &f32, NULL);
    image_free(&f32);
    free(x);
    prt_data_free(&d);
}

void bench_suite_cpca(bench *b)
{
    scene po;
    acc_bed bed = {0};
    image env_img = {0};
    if (scene_builtin("prt-object", &po)) return;
    camera_from_scene(&po, -1, b->width, b->height, &bed.cam);
    bool ok = gpu_scene_create(b->ctx, &po, &bed.gs) == BN_OK;
    bool have_env = ok && envmap_open("sky:sun=0", b->smoke ? 128 : 1024, &env_img) == BN_OK &&
                    gpu_environment_create(b->ctx, &env_img, 1.0f, &bed.env) == BN_OK;
    // 16 spp in the smoke run; 256 in the full one (a 2-core machine's budget; the rows say when an error is not resolved).
    if (!have_env || acc_reference(b, &po, &env_img, b->smoke ? 16 : 256, &bed)) {
        bench_begin(b, "cpca.point");
        bench_failed(b, "the scene, the map or the reference could not be made");
        bench_end(b);
    } else {
        transport_study(b, &bed, &po, PRT_SHADOWED, b->smoke ? 3 : 5, BENCH_CHART_CPCA_DIFFUSE_BYTES);
        transport_study(b, &bed, &po, PRT_GLOSSY, b->smoke ? 2 : 3, BENCH_CHART_CPCA_GLOSSY_BYTES);
    }
    image_free(&bed.ref);
    free(bed.var), free(bed.mask);
    if (have_env) gpu_environment_destroy(b->ctx, &bed.env);
    image_free(&env_img);
    if (ok) gpu_scene_destroy(b->ctx, &bed.gs);
    scene_free(&po);
}
