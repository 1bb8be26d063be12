// Suite "select": issue 12's validation study of the PRT selector (docs/model-selection.md "The study").
// Scenes x maps x targets: prt-object (and, in full runs, the shared Suzanne; not the Cornell box, below) under a
// low-frequency map (sky:sun=0), a medium one (studio), the sky with its sun with the sun taken out
// (env_decompose's remainder: what the selector orders for when it extracts the sun) and the whole sun-lit sky (SH
// only: the study of the case the selector gives up on), at targets 5, 2 and 1 %. Per scene one shadowed bake at
// order 10 (1024 rays, the automatic subdivision); per map one path-traced reference (--bounces 0: the map's direct
// light, what shadowed transport is; its noise removed by the metric, prt_accuracy.h) and the fixed maximal setting,
// SH order 10 of that bake, rendered and measured once; per target the model render --method prt --target-error E
// chooses (prt_model_choose, src/app/prt_model.h: the ray ladder from its 64-ray pilot, each rung's noise measured
// by its partner, the selection with the noise and the guard against ringing; its bakes in the cache folder)
// rendered and measured. A row per case: predicted and achieved error, achieved <= target, the rays chosen, and the
// cost against order 10: frame time (median of repeated frames) and transport bytes per vertex (n^2 x 4 per channel).
// The summary row: the fraction of the cases the selector says it meets whose achieved error is at most the
// target, the same over the cases where order 10 meets the target (the target is reachable: the error that is
// not truncation, bake noise and interpolation, is below it), and the mean cost ratios over those. Chart select-predicted-
// achieved: one point per case. --smoke: prt-object, 64 rays, no subdivision, the low-frequency map, the 5 % target,
// 32 spp, and the selection (prt_select_model) of the 64-ray bake itself, without the ladder (its bakes would be most
// of the smoke run's time; cli_prt_noise runs the ladder).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app/prt_model.h"
#include "core/util.h"
#include "image/env_decompose.h"
#include "image/envmap.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"
#include "prt/prt_select.h"
#include "prt_accuracy.h"

typedef struct sel_map {
    const char *cls, *spec;
    bool remainder; // light with the map's remainder after env_decompose (the sun taken out)
} sel_map;

static const sel_map sel_maps[] = {{"low", "sky:sun=0", false}, {"medium", "studio", false}, {"sun-removed", "sky", true},
                                   {"sun-lit", "sky", false}};
static const double sel_targets[] = {0.05, 0.02, 0.01};

typedef struct sel_totals {
    int cases, claimed, claimed_met, all_met, compared, reach_claimed, reach_claimed_met;
    double time_ratio, bytes_ratio;
} sel_totals;

typedef struct sel_frame {
    double ms, e, sigma, bytes;
} sel_frame;

static void rec(bench *b, VkCommandBuffer cmd, void *r, acc_bed *bed, bool redo)
{
    (void)redo;
    prt_renderer *pr = r;
    gpu_timer_frame_begin(b->ctx, &pr->timer, cmd);
    prt_record(b->ctx, cmd, pr, &bed->gs, &bed->env, &bed->cam);
}

// The frame of d at `order` under the map-frame lighting `map` (order 10) with window w: time, error, bytes.
static bool frame(bench *b, acc_bed *bed, const prt_data *d, const sh_coeffs *map, int order, const sh_window *w, sel_frame *out)
{
    static const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    sh_coeffs m = *map, light;
    m.order = order;
    prt_lighting_prepare(&m, id, w, &light);
    prt_renderer r;
    if (prt_renderer_create(b->ctx, d, &(prt_render_settings){.width = b->width, .height = b->height, .order = order, .timer_slots = 1}, &r))
        return false;
    prt_renderer_set_lighting(&r, &light);
    acc_point p = {.ms = NAN, .e = NAN, .sigma = NAN};
    p.ms = acc_time(b, rec, &r, bed, false);
    if (isfinite(p.ms)) acc_error(bed, &r.hdr, b, &p);
    prt_renderer_destroy(b->ctx, &r);
    *out = (sel_frame){.ms = p.ms, .e = p.e, .sigma = p.sigma, .bytes = (double)order * order * 4.0 * d->channels};
    return isfinite(p.ms) && isfinite(p.e);
}

static void write_case(bench *b, const char *scene_name, const sel_map *m, double target, const prt_selection *s, uint32_t rays,
                       const sel_frame *f, const sel_frame *max, sel_totals *t)
{
    // An error within twice its noise is not resolved (metrics_rel_rms_denoised may then return 0): written as null
    // with its upper bound, and order 10 counts as meeting the target only by that bound.
    bool resolved = f->e > 2 * f->sigma, max_resolved = max->e > 2 * max->sigma, achieved_ok = f->e <= target;
    bool max_meets = (max_resolved ? max->e : max->e + 2 * max->sigma) <= target;
    bench_begin(b, "select.case");
    bench_param_str(b, "scene", scene_name);
    bench_param_str(b, "map", m->spec);
    bench_param_str(b, "class", m->cls);
    bench_param_num(b, "target", target);
    bench_param_num(b, "order", s->order);
    bench_param_str(b, "window", s->window.kind == SH_WINDOW_NONE ? "none" : "sloan");
    bench_param_num(b, "window_lambda", s->window.kind == SH_WINDOW_NONE ? NAN : s->window.param);
    json_kbool(b->json, "rings", s->rings);
    bench_param_num(b, "rays", rays);
    bench_param_num(b, "predicted_error", s->predicted);
    bench_param_num(b, "predicted_noise", s->noise);
    json_kbool(b->json, "predicted_meets_target", s->met);
    bench_param_num(b, "relative_rms_error", resolved ? f->e : NAN);
    bench_param_num(b, "relative_rms_error_sigma", f->sigma);
    bench_param_num(b, "relative_rms_error_upper", f->e + 2 * f->sigma);
    json_kbool(b->json, "achieved_meets_target", achieved_ok);
    bench_param_num(b, "wall_median_ms", f->ms);
    bench_param_str(b, "time_includes", "frame: shade (SH dot product per vertex at the chosen order) + draw; lighting made once before");
    json_kint(b->json, "timed_runs", b->frames);
    bench_param_num(b, "transport_bytes_per_vertex", f->bytes);
    bench_param_num(b, "order10_relative_rms_error", max_resolved ? max->e : NAN);
    bench_param_num(b, "order10_relative_rms_error_upper", max->e + 2 * max->sigma);
    bench_param_num(b, "order10_wall_median_ms", max->ms);
    bench_param_num(b, "order10_transport_bytes_per_vertex", max->bytes);
    json_kbool(b->json, "order10_meets_target", max_meets);
    bench_param_num(b, "time_ratio", max_meets ? f->ms / max->ms : NAN);
    bench_param_num(b, "bytes_ratio", max_meets ? f->bytes / max->bytes : NAN);
    bench_end(b);
    t->cases++;
    t->all_met += achieved_ok;
    if (s->met) t->claimed++, t->claimed_met += achieved_ok;
    if (max_meets) t->compared++, t->time_ratio += f->ms / max->ms, t->bytes_ratio += f->bytes / max->bytes;
    if (max_meets && s->met) t->reach_claimed++, t->reach_claimed_met += achieved_ok;
    char label[16];
    snprintf(label, sizeof label, "L=%d", s->order);
    if (s->met) bench_chart_point(b, BENCH_CHART_SELECT_PREDICTED_ACHIEVED, m->cls, label, s->predicted, resolved ? f->e : f->e + 2 * f->sigma);
    printf("  select %-10s %-11s E %.2f: %4u rays, order %2d%s, predicted %.4f%s, achieved %.4f +- %.4f (%s); %.2f ms, %4.0f B/vertex; order 10: "
           "%.4f, %.2f ms\n", scene_name, m->cls, target, rays, s->order, s->window.kind == SH_WINDOW_NONE ? "" : " (window)", s->predicted,
           s->met ? "" : " (not met: gives up)", f->e, f->sigma, achieved_ok ? "met" : "MISSED", f->ms, f->bytes, max->e, max->ms);
}

static void fail_row(bench *b, const char *scene_name, const char *map, const char *why)
{
    bench_begin(b, "select.case");
    bench_param_str(b, "scene", scene_name);
    if (map) bench_param_str(b, "map", map);
    bench_failed(b, why);
    bench_end(b);
}

// The cases of one scene under one map: the reference, order 10, then each target's selection.
static void map_cases(bench *b, acc_bed *bed, const scene *s, const prt_data *d, const prt_settings *st, const char *scene_name,
                      const sel_map *m, sel_totals *t)
{
    image env = {0}, rest = {0};
    env_decomposition dec;
    bool ok = envmap_open(m->spec, b->smoke ? 128 : 1024, &env) == BN_OK;
    if (ok && m->remainder) ok = env_decompose(&env, NULL, &dec, &rest) == BN_OK;
    const image *light_img = m->remainder ? &rest : &env;
    bool have_env = ok && gpu_environment_create(b->ctx, light_img, 1.0f, &bed->env) == BN_OK;
    sh_coeffs map, full;
    static const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    sel_frame max;
    if (!have_env || acc_reference(b, s, light_img, b->smoke ? 32 : 256, bed) || prt_lighting_project(b->ctx, &bed->env, d->settings.order, &map) ||
        !frame(b, bed, d, &map, d->settings.order, NULL, &max)) {
        fail_row(b, scene_name, m->spec, "the map, its reference or the order-10 frame could not be made");
    } else {
        prt_lighting_prepare(&map, id, NULL, &full);
        for (int i = 0; i < (b->smoke ? 1 : 3); i++) {
            prt_selection sel;
            sel_frame f;
            prt_data dk = {0};
            prt_settings ks = *st;
            double noise;
            bool rays_met;
            const prt_data *used = &dk;
            if (b->smoke) {
                prt_select_model(d, &full, sel_targets[i], true, &sel);
                used = d;
            } else if (prt_model_choose(b->ctx, s, &ks, &(prt_cache_use){.quiet = true}, &full,
                                        &(prt_model_want){.target = sel_targets[i], .choose_rays = true, .pilot = true, .nonneg = true}, &dk,
                                        &sel, &noise, &rays_met)) {
                fail_row(b, scene_name, m->spec, "the ray ladder's bakes could not be made");
                if (dk.diffuse) prt_data_free(&dk);
                continue;
            }
            if (isnan(sel.predicted)) {
                printf("  select %s %s: the map gives the vertices no light (nothing to select)\n", scene_name, m->cls);
                if (dk.diffuse) prt_data_free(&dk);
                break;
            }
            if (!frame(b, bed, used, &map, sel.order, &sel.window, &f)) fail_row(b, scene_name, m->spec, "the selected frame could not be made");
            else write_case(b, scene_name, m, sel_targets[i], &sel, used->settings.rays, &f, &max, t);
            if (dk.diffuse) prt_data_free(&dk);
        }
    }
    image_free(&bed->ref);
    free(bed->var), free(bed->mask);
    bed->var = NULL, bed->mask = NULL;
    if (have_env) gpu_environment_destroy(b->ctx, &bed->env);
    image_free(&rest), image_free(&env);
}

static void scene_cases(bench *b, const char *name, const scene *s, sel_totals *t)
{
    acc_bed bed = {0};
    prt_data d = {0};
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = PRT_MAX_ORDER, st.rays = b->smoke ? 64 : 1024, st.max_edge_m = b->smoke ? 0 : -1;
    camera_from_scene(s, -1, b->width, b->height, &bed.cam);
    if (gpu_scene_create(b->ctx, s, &bed.gs)) {
        fail_row(b, name, NULL, "the scene could not be made");
        return;
    }
    double t0 = time_now_s();
    // Full runs: from the cache folder, where the ladder's 1024-ray rung is the same bake.
    if (b->smoke ? prt_bake_scene(b->ctx, s, &st, &(prt_bake_desc){.quiet = true}, &d, NULL)
                 : prt_load_or_bake(b->ctx, s, &st, &(prt_cache_use){.quiet = true}, &d, NULL)) {
        fail_row(b, name, NULL, "the order-10 bake could not be made");
    } else {
        printf("  select %s: shadowed bake at order 10, %u rays, %u vertices, %.1f s\n", name, st.rays, d.mesh.vertex_count, time_now_s() - t0);
        for (size_t i = 0; i < sizeof sel_maps / sizeof *sel_maps; i++) {
            if (b->smoke && i) continue; // the smoke run: the low-frequency map only
            map_cases(b, &bed, s, &d, &st, name, &sel_maps[i], t);
        }
    }
    prt_data_free(&d);
    gpu_scene_destroy(b->ctx, &bed.gs);
}

static void write_summary(bench *b, const sel_totals *t)
{
    double frac = t->claimed ? (double)t->claimed_met / t->claimed : NAN;
    double tr = t->compared ? t->time_ratio / t->compared : NAN, br = t->compared ? t->bytes_ratio / t->compared : NAN;
    bench_begin(b, "select.summary");
    json_kint(b->json, "cases", t->cases);
    json_kint(b->json, "cases_predicted_to_meet", t->claimed);
    json_kint(b->json, "cases_predicted_to_meet_and_met", t->claimed_met);
    json_kint(b->json, "cases_met", t->all_met);
    bench_param_num(b, "fraction_met_of_predicted", frac);
    bench_param_num(b, "fraction_met_of_all", t->cases ? (double)t->all_met / t->cases : NAN);
    json_kint(b->json, "cases_where_order10_meets_target", t->compared);
    json_kint(b->json, "reachable_cases_predicted_to_meet", t->reach_claimed);
    json_kint(b->json, "reachable_cases_predicted_to_meet_and_met", t->reach_claimed_met);
    bench_param_num(b, "fraction_met_of_reachable_predicted", t->reach_claimed ? (double)t->reach_claimed_met / t->reach_claimed : NAN);
    bench_param_num(b, "mean_time_ratio", tr);
    bench_param_num(b, "mean_bytes_ratio", br);
    bench_end(b);
    printf("  select: %d cases; %d of the %d predicted to meet the target met it (%.0f %%), %d of all; where order 10 meets the "
           "target (%d cases): %d of the %d predicted met it; cost against order 10 there: time x %.2f, bytes x %.2f\n", t->cases,
           t->claimed_met, t->claimed, 100 * frac, t->all_met, t->compared, t->reach_claimed_met, t->reach_claimed, tr, br);
}

void bench_suite_select(bench *b)
{
    sel_totals t = {0};
    scene s;
    if (scene_builtin("prt-object", &s) == BN_OK) {
        scene_cases(b, "prt-object", &s, &t);
        scene_free(&s);
    }
    // The shared Suzanne (full runs only). Not the shared Cornell box: its own ceiling light, which the path tracer
    // sees and PRT (environment light only) does not, is 95 % of its covered pixels' light (measured: 0.95 at every
    // order), so the comparison would measure the light PRT leaves out, not the selector.
    const char *path = bench_shared(b, "gltf/Suzanne/glTF/Suzanne.gltf");
    if (path && !b->smoke && scene_load(path, &(scene_load_opts){0}, &s) == BN_OK) {
        scene_cases(b, "Suzanne", &s, &t);
        scene_free(&s);
    }
    write_summary(b, &t);
}
