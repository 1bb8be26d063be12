// Suite "adapt": issue 12's adaptive subdivision of the bake mesh (prt/prt_adapt.h, docs/model-selection.md
// "Adaptive subdivision") against the uniform one at equal vertex count, with the mesh-error predictor.
//   adapt.mesh  per scene and per mesh (adaptive at --subdiv-error E = 0.3, 0.1, 0.05; uniform at edges of
//               diagonal / 8, 16, 24, 32): vertices, bake time, the measured error (relative RMS of the interpolated
//               shading against a much finer uniform bake's vertex shading, prt_adapt_measure) and the predicted
//               one (prt_adapt_predict).
// Scenes: a 1 x 0.5 x 1 m box 1 cm above a 4 x 4 m floor (a contact shadow around its foot, an open floor beyond; not
// resting on it, where the floor under the box and the box's bottom would be coplanar and the visibility between
// them a coin toss), and prt-object. Shadowed transport, order 3, 512 rays (reference: diagonal / 128, 512 rays: the
// bake noise is in every mesh's error alike, about as much as in the reference). Shading under an
// analytic sky: a constant 0.5 plus 3 max(0, d.w) toward d = (0.3, 1, 0.2) / |.|, projected to order 3 in closed form.
// Charts adapt-error-vertices (error against vertices, one line per scene and method) and adapt-predicted-measured.
// --smoke: the box only, the reference at diagonal / 32, 64 rays, E = 0.1 and two uniform meshes.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "harness.h"
#include "passes/prt_bake.h"
#include "prt/prt_adapt.h"
#include "scene/build.h"

static void adapt_light(double *l)
{
    double d[3] = {0.3, 1.0, 0.2}, n = sqrt(0.09 + 1 + 0.04);
    for (int i = 0; i < 3; i++) d[i] /= n;
    prt_unshadowed_analytic(3, d, l);
    for (int k = 0; k < 9; k++) l[k] *= M_PI * 3.0;
    l[0] += 0.5 * sqrt(4 * M_PI);
}

static double diagonal(const scene *s)
{
    double d2 = 0;
    for (int i = 0; i < 3; i++) d2 += ((double)s->bounds_max[i] - s->bounds_min[i]) * ((double)s->bounds_max[i] - s->bounds_min[i]);
    return sqrt(d2);
}

static bn_result bake(bench *b, const scene *s, prt_subdiv mode, float edge, float error, prt_data *out, double *secs)
{
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.rays = b->smoke ? 64 : 512, st.max_edge_m = edge, st.subdiv = mode, st.subdiv_error = error;
    double t0 = time_now_s();
    bn_result r = prt_bake_scene(b->ctx, s, &st, &(prt_bake_desc){.quiet = true}, out, NULL);
    *secs = time_now_s() - t0;
    return r;
}

static void mesh_row(bench *b, const char *scene_name, const prt_data *ref, const float *ref_shade, prt_subdiv mode, float edge,
                     float error, double fraction, const scene *s)
{
    prt_data d;
    double secs, l[9], measured = NAN, predicted = NAN;
    uint32_t missed = 0;
    adapt_light(l);
    bench_begin(b, "adapt.mesh");
    bench_param_str(b, "scene", scene_name);
    bench_param_str(b, "subdiv", prt_subdiv_name(mode));
    if (mode == PRT_SUBDIV_ADAPTIVE) bench_param_num(b, "subdiv_error", error);
    else bench_param_num(b, "edge_fraction_of_diagonal", fraction);
    if (bake(b, s, mode, edge, error, &d, &secs)) {
        bench_failed(b, "the bake could not be made");
        bench_end(b);
        return;
    }
    float *sh = malloc(d.mesh.vertex_count * sizeof *sh);
    if (sh) {
        prt_adapt_shade(&d, l, sh);
        predicted = prt_adapt_predict(&d.mesh, sh);
        if (prt_adapt_measure(&d.mesh, sh, &ref->mesh, ref_shade, &measured, &missed)) measured = NAN;
    }
    bench_param_num(b, "vertices", d.mesh.vertex_count);
    bench_param_num(b, "rounds", d.mesh.passes);
    bench_param_num(b, "bake_s", secs);
    bench_param_num(b, "measured_error", measured);
    bench_param_num(b, "predicted_error", predicted);
    bench_param_num(b, "reference_vertices_missed", missed);
    bench_end(b);
    char series[64], label[24];
    snprintf(series, sizeof series, "%s, %s", scene_name, prt_subdiv_name(mode));
    if (mode == PRT_SUBDIV_ADAPTIVE) snprintf(label, sizeof label, "E=%g", error);
    else snprintf(label, sizeof label, "d/%g", 1 / fraction);
    bench_chart_point(b, BENCH_CHART_ADAPT_ERROR_VERTICES, series, label, d.mesh.vertex_count, measured);
    bench_chart_point(b, BENCH_CHART_ADAPT_PREDICTED_MEASURED, scene_name, NULL, predicted, measured);
    printf("  adapt %-10s %-8s %-8s %7u vertices (%u rounds), %6.1f s: measured %.5f, predicted %.5f (ratio %.2f)\n", scene_name,
           prt_subdiv_name(mode), label, d.mesh.vertex_count, d.mesh.passes, secs, measured, predicted, measured / predicted);
    free(sh);
    prt_data_free(&d);
}

static void scene_rows(bench *b, const char *name, const scene *s)
{
    static const float errors[] = {0.3f, 0.1f, 0.05f};
    static const double fractions[] = {8, 16, 24, 32};
    double diag = diagonal(s), secs, l[9];
    adapt_light(l);
    prt_data ref;
    if (bake(b, s, PRT_SUBDIV_UNIFORM, (float)(diag / (b->smoke ? 32 : 128)), 0, &ref, &secs)) {
        bench_begin(b, "adapt.mesh");
        bench_param_str(b, "scene", name);
        bench_failed(b, "the reference bake could not be made");
        bench_end(b);
        return;
    }
    printf("  adapt %s: reference %u vertices (diagonal / %d), %.1f s\n", name, ref.mesh.vertex_count, b->smoke ? 32 : 128, secs);
    float *rs = malloc(ref.mesh.vertex_count * sizeof *rs);
    if (rs) {
        prt_adapt_shade(&ref, l, rs);
        for (size_t i = 0; i < sizeof errors / sizeof *errors; i++)
            if (!b->smoke || i == 1) mesh_row(b, name, &ref, rs, PRT_SUBDIV_ADAPTIVE, -1, errors[i], 0, s);
        for (size_t i = 0; i < sizeof fractions / sizeof *fractions; i++)
            if (!b->smoke || i < 2) mesh_row(b, name, &ref, rs, PRT_SUBDIV_UNIFORM, (float)(diag / fractions[i]), 0, 1 / fractions[i], s);
    }
    free(rs);
    prt_data_free(&ref);
}

void bench_suite_adapt(bench *b)
{
    scene s;
    scene_builder bd;
    scene_builder_init(&bd, "box-on-floor");
    scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&bd, &mt);
    scene_builder_add_quad(&bd, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 4, 4);
    scene_builder_add_box(&bd, "box", mat, m4_translate(v3(0, 0.26f, 0)), v3(1, 0.5f, 1)); // 1 cm up: no coplanar faces
    scene_builder_finish(&bd, &s);
    scene_rows(b, "box-on-floor", &s);
    scene_free(&s);
    if (!b->smoke && scene_builtin("prt-object", &s) == BN_OK) {
        scene_rows(b, "prt-object", &s);
        scene_free(&s);
    }
}
