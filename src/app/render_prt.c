// --method prt: precomputed radiance transfer (passes/prt_render.h, docs/prt.md). The transport comes from the cache
// (baked first when it is missing, stale or corrupt), the lighting from the GPU SH projection of the environment,
// rotated with --rotate and windowed with --window.
#include <stdlib.h>
#include <string.h>

#include "app/prt_model.h"
#include "app/render.h"
#include "core/util.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"
#include "prt/prt_adapt.h"
#include "prt/prt_basis_cache.h"
#include "prt/prt_dense.h"
#include "prt/prt_noise.h"
#include "prt/prt_select.h"

static const char *const shading_choices[] = {"vertex", "pixel", NULL};
static const char *const basis_choices[] = {"sh", "haar", "zh", "sg", "pc", NULL};            // basis_kind order
static const char *const fit_choices[] = {"nnls", "ls", NULL};                                // basis_fit order
static const char *const select_choices[] = {"linear", "magnitude", "area", "transport", NULL}; // basis_select_rule order
static const char *const bake_on_choices[] = {"auto", "gpu", "cpu", NULL};                       // prt_bake_path order
static const char *const subdiv_choices[] = {"uniform", "adaptive", NULL};                       // prt_subdiv order

static struct {
    long order, rays, max_vertices, seed, terms, cube_size;
    long bake_threads;
    int shading, basis, select, fit, bake_on, subdiv;
    double subdiv_error;
    const char *transport, *window, *max_edge, *cache;
    bool rebake, compact;
    const char *compress; // --compress cpca[:C,N] (render_prt_cpca.c)
} o;

static const cli_option prt_options[] = {
    {"order", "L", "SH order: L bands, L^2 coefficients, 1..10 diffuse, 1..5 glossy (default: chosen for --target-error, 0.02 "
     "without it, with a map and a diffuse transport; else 3)", OPT_INT, &o.order, 1, PRT_MAX_ORDER, .scope = "prt rsm"},
    {"transport", "T[:B]", "unshadowed, shadowed (default), interreflected or glossy; :B bounces of interreflection "
     "(interreflected: default 2; glossy: default 0)", OPT_STRING, &o.transport, .scope = "prt rsm"},
    {"rays", "S", "stratified directions per vertex for the bake (default 1024)", OPT_INT, &o.rays, 1, PRT_MAX_RAYS, .scope = "prt rsm"},
    {"max-edge", "M|auto", "subdivide the bake mesh to edges of at most M metres (default auto: scene diagonal / 32; 0: none)",
     OPT_STRING, &o.max_edge, .scope = "prt rsm"},
    {"max-vertices", "N", "vertex budget of the subdivision (default none)", OPT_INT, &o.max_vertices, 0, 1 << 28, .scope = "prt rsm"},
    {"bake-seed", "N", "seed of the bake's jitter (default 1)", OPT_INT, &o.seed, 0, 4294967295.0, .scope = "prt rsm"},
    {"window", "W", "window on the lighting against ringing: none (default), hann[:w], lanczos[:w], sloan[:lambda], auto",
     OPT_STRING, &o.window, .scope = "prt rsm"},
    {"shading", "vertex|pixel", "per-vertex (default) or per-pixel shading", OPT_CHOICE, &o.shading, 0, 0, shading_choices, .scope = "prt rsm"},
    {"cache", "FILE", "transport cache to use (default: the cache folder, see docs/prt.md)", OPT_STRING, &o.cache, .scope = "prt rsm"},
    {"rebake", NULL, "bake even when the cache matches", OPT_FLAG, &o.rebake, .scope = "prt rsm"},
    {"compact", NULL, "store the transport as half floats", OPT_FLAG, &o.compact, .scope = "prt rsm"},
    {"basis", "sh|haar|zh|sg|pc", "basis of transport and lighting: spherical harmonics (default), Haar wavelets on a cube "
     "(docs/wavelets.md), zonal harmonics, spherical Gaussians or piecewise constant (docs/bases.md)", OPT_CHOICE, &o.basis, 0, 0,
     basis_choices, .scope = "prt"},
    {"terms", "K", "haar: lighting terms kept per frame (default 1 % of the cube's 6 R^2); zh: lobes per vertex (default 2); "
     "sg: lobes (default 24); pc: 6 n^2 texels (default 24)", OPT_INT, &o.terms, 1, 6 * 128 * 128, .scope = "prt"},
    {"fit", "nnls|ls", "sg: the lighting's fit, non-negative (default) or plain least squares", OPT_CHOICE, &o.fit, 0, 0,
     fit_choices, .scope = "prt"},
    {"select", "RULE", "haar: how the K terms are chosen (default area)", OPT_CHOICE, &o.select, 0, 0, select_choices, .scope = "prt"},
    {"cube-size", "R", "haar, sg, pc: cube face size of the transport bake and lighting, a power of two 8..128 (default 32)", OPT_INT,
     &o.cube_size, 8, 128, .scope = "prt"},
    {"compress", "cpca[:C,N][:q16]", "sh: the transport compressed by clustered PCA, C clusters (default 64) of N PCA vectors (default 4; 0: "
     "vector quantization), cached, relit from the compressed form; q16: 16-bit cluster index and weights (docs/prt-cpca.md)", OPT_STRING,
     &o.compress, .scope = "prt"},
    {"bake-on", "WHERE", "sh, zh, haar (interreflected): where a bake runs: auto (default: the CPU when the Vulkan device is "
     "one), the gpu, or the cpu through the C twin", OPT_CHOICE, &o.bake_on, 0, 0, bake_on_choices, .scope = "prt"},
    {"bake-threads", "N", "sh, zh: threads of a CPU bake (default: every core)", OPT_INT, &o.bake_threads, 1, 256, .scope = "prt"},
    {"subdiv", "uniform|adaptive", "sh, zh: the bake mesh, uniform to --max-edge (default) or adaptive: a coarse mesh (auto: "
     "diagonal / 8) refined where neighbouring vertices' transport differs (docs/prt.md)", OPT_CHOICE, &o.subdiv, 0, 0, subdiv_choices,
     .scope = "prt"},
    {"subdiv-error", "E", "adaptive: split an edge when its ends' occluded transport differs by d with d x its length / the coarse "
         "edge > E (default 0.1)", OPT_FLOAT,
     &o.subdiv_error, 1e-6, 10, .scope = "prt"},
    {NULL},
};

static void prt_reset(void)
{
    memset(&o, 0, sizeof o);
    o.order = PRT_DEFAULT_ORDER;
    o.rays = PRT_DEFAULT_RAYS;
    o.seed = 1;
    o.basis = BASIS_SH;
    o.select = BASIS_SELECT_AREA;
    o.cube_size = PRT_HAAR_DEFAULT_CUBE_SIZE;
    o.subdiv = PRT_SUBDIV_UNIFORM;
    o.subdiv_error = PRT_ADAPT_DEFAULT_ERROR;
}

// Options that do not apply to the basis given: one line each, BN_EINPUT. ZH refits the SH bake (its options apply);
// SG and PC convert the Haar bake's dense transport (the cube size applies).
static bn_result check_basis_options(void)
{
    static const char *const not_for[] = {
        [BASIS_SH] = "terms select cube-size fit", [BASIS_HAAR] = "order rays bake-seed window compact fit bake-threads subdiv subdiv-error",
        [BASIS_ZH] = "select cube-size fit", [BASIS_SG] = "order rays bake-seed window compact select bake-on bake-threads subdiv subdiv-error",
        [BASIS_PC] = "order rays bake-seed window compact select fit bake-on bake-threads subdiv subdiv-error"};
    for (const cli_option *p = prt_options; p->name; p++) {
        if (!cli_given(p->target) || !cli_word_in(not_for[o.basis], p->name)) continue;
        log_error("render: --%s does not apply to --basis %s", p->name, basis_choices[o.basis]);
        return BN_EINPUT;
    }
    if (o.basis != BASIS_SH && o.basis != BASIS_ZH && o.shading == PRT_SHADING_PIXEL) {
        log_error("render: --shading pixel: the %s basis is shaded per vertex only", basis_choices[o.basis]);
        return BN_EINPUT;
    }
    if (o.basis == BASIS_HAAR && o.terms && o.terms < 6) {
        log_error("render: --terms %ld: the haar basis keeps at least its 6 face scaling coefficients", o.terms);
        return BN_EINPUT;
    }
    if (o.basis == BASIS_ZH && o.terms > (long)BASIS_ZH_MAX_LOBES) {
        log_error("render: --terms %ld: zh takes 1..%u lobes", o.terms, BASIS_ZH_MAX_LOBES);
        return BN_EINPUT;
    }
    return BN_OK;
}

static void dense_args(const prt_settings *s, bool bounces_given, render_prt_dense_args *a);

// The Haar arguments from the options (s: the shared ones, parsed by settings_from_options).
static void haar_args(const prt_settings *s, bool bounces_given, render_prt_haar_args *a)
{
    *a = (render_prt_haar_args){.transport = s->transport, .bounces = bounces_given ? s->bounces : -1,
                                .cube_size = (uint32_t)o.cube_size, .terms = (uint32_t)o.terms,
                                .rule = (basis_select_rule)o.select, .max_edge_m = s->max_edge_m,
                                .max_vertices = s->max_vertices, .cache = o.cache, .rebake = o.rebake, .bake_on = o.bake_on};
}

static void dense_args(const prt_settings *s, bool bounces_given, render_prt_dense_args *a)
{
    haar_args(s, bounces_given, &a->haar);
    a->spec = (basis_approx_spec){.kind = (basis_kind)o.basis, .terms = o.terms ? (uint32_t)o.terms : 24u, .fit = (basis_fit)o.fit};
}

// The settings of --method prt (bounce bake has the same options).
static bn_result settings_from_options(prt_settings *s, bool *bounces_given)
{
    // "T" or "T:B" (render's --bounces belongs to the path tracer: render options of all methods share one namespace).
    char name[32] = "shadowed";
    long bounces = -1;
    *bounces_given = false;
    if (o.transport) {
        const char *colon = strchr(o.transport, ':');
        size_t n = colon ? (size_t)(colon - o.transport) : strlen(o.transport);
        prt_transport t;
        snprintf(name, sizeof name, "%.*s", (int)(n < sizeof name ? n : sizeof name - 1), o.transport);
        if (!prt_transport_parse(name, &t) || (colon && !parse_int(colon + 1, 0, PRT_MAX_BOUNCES, &bounces))) {
            log_error("render: --transport %s: expected unshadowed, shadowed, interreflected[:B] or glossy[:B] (B = 0 .. %d)",
                      o.transport, PRT_MAX_BOUNCES);
            return BN_EINPUT;
        }
        *bounces_given = colon != NULL;
    }
    prt_transport t;
    prt_transport_parse(name, &t);
    prt_settings_default(s, t);
    s->order = (int)o.order;
    if (bounces >= 0) s->bounces = (int)bounces;
    s->rays = (uint32_t)o.rays;
    s->max_vertices = (uint32_t)o.max_vertices;
    s->seed = (uint64_t)o.seed;
    s->encoding = o.compact ? PRT_ENCODING_F16 : PRT_ENCODING_F32;
    s->subdiv = (prt_subdiv)o.subdiv, s->subdiv_error = (float)o.subdiv_error;
    if (!prt_parse_edge(o.max_edge, &s->max_edge_m)) {
        log_error("render: --max-edge %s: expected a length in metres (0 = no subdivision) or auto", o.max_edge);
        return BN_EINPUT;
    }
    if (cli_given(&o.subdiv_error) && s->subdiv != PRT_SUBDIV_ADAPTIVE) {
        log_error("render: --subdiv-error applies to --subdiv adaptive only");
        return BN_EINPUT;
    }
    // Haar's interreflected transport takes 0 bounces (the shadowed rows through the bounce bake, prt_haar.h), SH's
    // does not: the Haar bounce count is checked by render_prt_haar_settings, everything else here.
    prt_settings sh = *s;
    if (o.basis == BASIS_HAAR && sh.transport == PRT_INTERREFLECTED && sh.bounces == 0) sh.bounces = 1;
    return prt_settings_check(&sh, "render");
}

// The lighting at `order`: windowed by `chosen` (the selector's window) when not NULL, else by --window.
static bn_result lighting(gpu_context *ctx, const gpu_environment *env, const render_job *job, int order, const sh_window *chosen,
                          sh_coeffs *out)
{
    sh_coeffs map;
    bn_result r = prt_lighting_project(ctx, env, order, &map);
    if (r) return r;
    sh_window w = {SH_WINDOW_NONE, 0};
    if (chosen) w = *chosen;
    else if (o.window && !strcmp(o.window, "auto")) {
        sh_auto_window_info info;
        if (!sh_window_auto(&map, SH_WINDOW_SLOAN, false, &w, &info))
            log_warn("render: --window auto: no Sloan window makes the lighting non-negative; using the strongest tried");
        log_verbose("prt: automatic window sloan:%g (minimum %g)", w.param, info.min_value);
    } else if (o.window && !sh_window_parse(o.window, &w)) {
        log_error("render: --window %s: expected none, hann[:w], lanczos[:w], sloan[:lambda] or auto", o.window);
        return BN_EINPUT;
    }
    prt_lighting_prepare(&map, job->env_rotation, &w, out);
    return BN_OK;
}

// The PRT options as settings, every value checked (one error line for a bad one).
static bn_result checked_settings(prt_settings *s, bool *bounces_given)
{
    bn_result r = check_basis_options();
    if (!r) r = settings_from_options(s, bounces_given);
    sh_window probe;
    if (!r && o.window && strcmp(o.window, "auto") && !sh_window_parse(o.window, &probe)) {
        log_error("render: --window %s: expected none, hann[:w], lanczos[:w], sloan[:lambda] or auto", o.window);
        r = BN_EINPUT;
    }
    return r;
}

bn_result render_prt_check_options(const render_job *job)
{
    prt_settings s;
    bool bounces_given;
    bn_result r = checked_settings(&s, &bounces_given);
    if (!r && cli_given(&job->opt->brdf))
        r = render_prt_gltf_check(job->opt->brdf, &s, &(render_prt_gltf_flags){.sh_basis = o.basis == BASIS_SH, .compress = o.compress,
                                  .cache = o.cache != NULL, .compact = o.compact});
    if (!r && job->opt->target_error > 0 && (o.basis != BASIS_SH || s.transport == PRT_GLOSSY)) {
        log_error("render: --target-error chooses the SH order of a diffuse transport only (this render uses %s%s)",
                  o.basis != BASIS_SH ? "--basis " : "--transport glossy", o.basis != BASIS_SH ? basis_choices[o.basis] : "");
        return BN_EINPUT;
    }
    if (!r && o.basis == BASIS_HAAR) {
        render_prt_haar_args a;
        prt_haar_settings hs;
        haar_args(&s, bounces_given, &a);
        r = render_prt_haar_settings(&a, &hs);
    }
    if (!r && (o.basis == BASIS_SG || o.basis == BASIS_PC)) {
        render_prt_dense_args a;
        dense_args(&s, bounces_given, &a);
        r = render_prt_dense_check(&a, "render");
    }
    if (!r && o.basis == BASIS_ZH && s.transport == PRT_GLOSSY) {
        log_error("render: --transport glossy: the zh basis fits diffuse transport only");
        r = BN_EINPUT;
    }
    if (!r && o.compress) r = render_prt_cpca_check(o.compress, &s, o.basis == BASIS_SH, o.shading == PRT_SHADING_PIXEL);
    return r ? r : prt_mesh_check_budget(job->scene, prt_settings_edge_m(&s, job->scene), s.max_vertices);
}

const char *render_prt_given_option(void)
{
    for (const cli_option *p = prt_options; p->name; p++)
        if (cli_given(p->target)) return p->name;
    return NULL;
}

bool render_prt_takes_default(void)
{
    prt_settings s;
    bool bounces_given;
    return !cli_given(&o.order) && o.basis == BASIS_SH && !checked_settings(&s, &bounces_given) && s.transport != PRT_GLOSSY;
}

// "--target-error E" or "the default target E" (no --target-error given, render_prt_takes_default).
static const char *target_name(const render_job *job, char *buf, size_t cap)
{
    snprintf(buf, cap, "%s %g", job->opt->target_default ? "the default target" : "--target-error", job->opt->target_error);
    return buf;
}
// What the user asked for is warned about; what the default decided is said with --verbose only.
#define SELECT_NOTE(job, ...) ((job)->opt->target_default ? log_verbose(__VA_ARGS__) : log_warn(__VA_ARGS__))

// The lighting at the bake's order, unwindowed: what the predictors compare every lighting with.
static bn_result full_lighting(const render_job *job, const gpu_environment *env, int order, sh_coeffs *full)
{
    sh_coeffs map;
    bn_result r = prt_lighting_project(job->ctx, env, order, &map);
    if (!r) prt_lighting_prepare(&map, job->env_rotation, &(sh_window){SH_WINDOW_NONE, 0}, full);
    return r;
}

// --target-error (or the default target) without --order: what the selector (prt_model_select: the lowest SH order
// whose predicted error, truncation (prt/prt_select.h) and the bake's noise (prt/prt_noise.h) in quadrature, is at
// most the target, guarded against ringing) chose, said.
static void say_order(render_job *job, const prt_data *d, const prt_selection *sel)
{
    char tn[64];
    target_name(job, tn, sizeof tn);
    if (isnan(sel->predicted)) {
        SELECT_NOTE(job, "prt: %s: the environment gives the bake vertices no light, so there is no error to predict; using order 1", tn);
        return;
    }
    char wn[48];
    snprintf(wn, sizeof wn, sel->window.kind == SH_WINDOW_NONE ? "%s" : "%s:%.4g", sh_window_name(sel->window.kind), sel->window.param);
    if (!sel->met)
        SELECT_NOTE(job, "prt: %s: no SH order below %d is predicted to meet it (order %d: %.4g with the bake's noise); using "
                    "order %d, whose error beyond order %d is not predicted", tn, d->settings.order, d->settings.order - 1,
                    sel->predicted, sel->order, d->settings.order);
    log_verbose("prt: %s: SH order %d, window %s, %u rays, predicted error %.4g: truncation %.4g, bake noise %.4g (sd %.2g) "
                "(relative RMS over %u bake vertices)", tn, sel->order, o.window ? o.window : wn, d->settings.rays, sel->predicted,
                sel->truncation, sel->noise, sel->noise_sd, d->mesh.vertex_count);
    if (o.window) log_verbose("prt: the prediction is for no window (--window %s given: a window only adds RMS error)", o.window);
    else if (sel->rings)
        log_verbose("prt: order %d renders some vertices negative (lowest %.3g of the mean: it rings), and no window keeps "
                    "the target; --window auto removes the ringing at a cost in error", sel->order, sel->minimum);
    else if (sel->window.kind != SH_WINDOW_NONE)
        log_verbose("prt: order %d's lighting goes negative (it would ring): the weakest Sloan window that lifts it, "
                    "%s, is in the prediction (its own share %.4g)", sel->order, wn, sel->window_error);
}

// No --order, no --rays: the rays came from the ladder (prt/prt_noise.h, the default target's too); said when even its
// top rung measures more noise than the noise's share and only that keeps the target from being met.
static void say_rays(const render_job *job, uint32_t rays, double noise, bool met)
{
    char tn[64];
    if (!met)
        SELECT_NOTE(job, "prt: %s: even %u rays per vertex leave a measured bake noise of %.4g, above the noise's share %g; "
                    "baking %u", target_name(job, tn, sizeof tn), rays, noise, PRT_NOISE_SHARE * job->opt->target_error, rays);
}

// Keeps the first order^2 coefficients of every vertex (diffuse transport: the selector's bake at the highest order
// serves the chosen order), so the GPU holds no more than the model uses. In place: vertex v's block moves to an
// offset no larger than its own.
static void truncate_transport(prt_data *d, int order)
{
    size_t from = prt_diffuse_floats(d->settings.order, d->channels), to = prt_diffuse_floats(order, d->channels);
    for (uint32_t v = 1; v < d->mesh.vertex_count && to < from; v++) memmove(d->diffuse + v * to, d->diffuse + v * from, to * sizeof(float));
    d->settings.order = order;
}

// Transport bytes per vertex of d: the cache's count, or for the glTF glossy transport (3 channels without bounces,
// never cached) the f32 floats the GPU holds, its diffuse vector and matrix.
static size_t bytes_per_vertex(const prt_data *d)
{
    if (d->channels == prt_channels(&d->settings)) return prt_data_bytes_per_vertex(&d->settings);
    return (prt_diffuse_floats(d->settings.order, d->channels) + prt_glossy_floats(d->settings.order, d->channels)) * sizeof(float);
}

// The model rendered, for --json (the sun fields are the caller's).
static void record_model(render_job *job, const prt_data *d, int order, const prt_selection *sel, bool rays_chosen)
{
    render_model *m = &job->model;
    m->chosen = sel != NULL;
    snprintf(m->basis, sizeof m->basis, "sh");
    m->order = order;
    sh_window w = {SH_WINDOW_NONE, 0};
    if (sel && !o.window) w = sel->window;
    if (o.window) snprintf(m->window, sizeof m->window, "%s", o.window);
    else snprintf(m->window, sizeof m->window, w.kind == SH_WINDOW_NONE ? "%s" : "%s:%.4g", sh_window_name(w.kind), w.param);
    m->predicted = sel ? sel->predicted : NAN;
    m->met = sel && sel->met;
    m->window_error = sel && !o.window ? sel->window_error : 0;
    m->rays = d->settings.rays, m->rays_chosen = rays_chosen;
    m->truncation = sel ? sel->truncation : NAN;
    m->noise = sel ? sel->noise : NAN, m->noise_sd = sel ? sel->noise_sd : NAN;
    m->vertices = d->mesh.vertex_count;
    // What the render keeps on the GPU (the cache file holds the bake's order, truncate_transport the chosen one).
    m->bytes = (uint64_t)d->mesh.vertex_count * bytes_per_vertex(d);
}

bn_result render_prt_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, bool light_only, image *out)
{
    gpu_context *ctx = job->ctx;
    prt_settings s;
    bool bounces_given;
    bn_result r = checked_settings(&s, &bounces_given);
    if (r) return r;
    if (o.basis == BASIS_HAAR) {
        render_prt_haar_args a;
        haar_args(&s, bounces_given, &a);
        return render_prt_haar_image(job, gs, env, &a, light_only, out);
    }
    if (o.basis == BASIS_SG || o.basis == BASIS_PC) {
        render_prt_dense_args a;
        dense_args(&s, bounces_given, &a);
        return render_prt_dense_image(job, gs, env, &a, light_only, out);
    }
    prt_data d = {0};
    prt_renderer pr;
    memset(&pr, 0, sizeof pr);
    sh_coeffs light;
    // --target-error: an explicit --order wins (said once); else the bake (or the cache) at the highest order, of which
    // the chosen order uses the first coefficients.
    bool select = job->opt->target_error > 0 && !cli_given(&o.order);
    prt_selection sel = {0};
    if (job->opt->target_error > 0 && !select)
        log_info("prt: --order %ld given: it wins over --target-error %g (no order is chosen)", o.order, job->opt->target_error);
    if (select) s.order = PRT_MAX_ORDER;
    int order = s.order;
    prt_cache_use use = {.path = o.cache, .rebake = o.rebake, .match_bounces = bounces_given, .path_kind = (prt_bake_path)o.bake_on,
                         .threads = (uint32_t)o.bake_threads};
    // Without --rays the target picks the rays (the ladder: an explicit target from the 64-ray pilot, the default from
    // the default bake's 1024, going up only when its measured noise keeps the target from being met); not for glTF.
    bool gltf = cli_given(&job->opt->brdf) && job->opt->brdf == RENDER_BRDF_GLTF;
    bool rays_chosen = select && !cli_given(&o.rays) && !gltf;
    sh_coeffs full; // the lighting at the bake's order, unwindowed: what the predictors compare every lighting with
    if (select && (r = full_lighting(job, env, s.order, &full))) goto done;
    if (gltf) {
        if ((r = render_prt_gltf_data(job, &s, (uint32_t)o.bake_threads, o.rebake, o.bake_on, &d))) goto done;
        if (select && (r = prt_model_select(ctx, job->scene, &d, &use, &full, job->opt->target_error, !o.window, &sel))) goto done;
    } else if (select) {
        double noise;
        bool met;
        prt_model_want want = {.target = job->opt->target_error, .choose_rays = rays_chosen, .pilot = !job->opt->target_default,
                               .nonneg = !o.window};
        if ((r = prt_model_choose(ctx, job->scene, &s, &use, &full, &want, &d, &sel, &noise, &met))) goto done;
        say_rays(job, s.rays, noise, met);
    } else if ((r = prt_load_or_bake(ctx, job->scene, &s, &use, &d, NULL))) {
        goto done;
    }
    if (select) say_order(job, &d, &sel);
    if (select) truncate_transport(&d, order = sel.order);
    if (o.basis == BASIS_ZH) {
        uint32_t lobes = o.terms ? (uint32_t)o.terms : 2u;
        prt_zh_fit_info fit;
        if ((r = prt_zh_load_or_fit(job->scene, &d, lobes, o.rebake, &fit))) goto done;
        log_verbose("prt: zh basis, %u lobes at order %d fitted to the SH transport in %.2f s%s (relative L2 error %.3g), "
                    "%llu bytes per vertex; relit through their SH expansion", lobes, order, fit.seconds,
                    fit.cached ? " (from the cache)" : "", fit.rel_error,
                    (unsigned long long)prt_zh_bytes_per_vertex(order, lobes, d.channels));
    }
    if ((r = lighting(ctx, env, job, order, select && !o.window ? &sel.window : NULL, &light))) goto done;
    if (o.compress) {
        r = render_prt_cpca_image(job, env, gs, &d, order, &light, o.compress, light_only, o.rebake, out);
        goto done;
    }
    prt_render_settings rs = {.width = job->camera.width, .height = job->camera.height, .shading = (prt_shading)o.shading,
                              .order = order, .timer_slots = 1, .light_only = light_only, .gltf = gltf};
    if ((r = prt_renderer_create(ctx, &d, &rs, &pr))) goto done;
    prt_renderer_set_lighting(&pr, &light);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.prt");
    gpu_timer_frame_begin(ctx, &pr.timer, cmd);
    prt_record(ctx, cmd, &pr, gs, env, &job->camera);
    if ((r = render_frame_finish(job, cmd, &pr.timer, prt_scope_names, PRT_SCOPE_COUNT, &pr.hdr, out))) goto done;
    log_verbose("prt: %s transport, order %d, %s shading, %u bake vertices (scene %u), %zu bytes of transport per vertex",
                prt_transport_name(d.settings.transport), order, prt_shading_name(pr.settings.shading), d.mesh.vertex_count,
                job->scene->vertex_count, bytes_per_vertex(&d));
    if (o.basis == BASIS_SH) record_model(job, &d, order, select ? &sel : NULL, rays_chosen);
done:
    prt_renderer_destroy(ctx, &pr);
    prt_data_free(&d);
    return r;
}

// --sun auto: the sources' shadow-mapped direct light with emission and the background (the raster pass without
// ambient, as --method rsm's direct image), plus PRT's light-only frame of the remainder (as --method rsm adds it).
static bn_result render_prt_sun(render_job *job)
{
    gpu_context *ctx = job->ctx;
    scene lit;
    scene_light *lights = NULL;
    gpu_scene gs;
    gpu_environment whole, rest;
    image light = {0};
    memset(&gs, 0, sizeof gs);
    memset(&whole, 0, sizeof whole);
    memset(&rest, 0, sizeof rest);
    bn_result r = render_sun_scene(job, false, &lit, &lights);
    if (!r) r = gpu_scene_create(ctx, &lit, &gs);
    if (!r) r = gpu_environment_create(ctx, job->env, (float)job->opt->env_scale, &whole);
    if (!r) r = gpu_environment_create(ctx, job->env_remainder, (float)job->opt->env_scale, &rest);
    if (r) goto done;
    gpu_environment_rotate(&whole, job->env_rotation);
    gpu_environment_rotate(&rest, job->env_rotation);
    if ((r = render_prt_image(job, &gs, &rest, true, &light)) || (r = render_sun_direct(job, &gs, &whole, &job->out))) goto done;
    job->model.sun = true;
    job->model.sources = (int)job->sun->count;
    for (size_t i = 0; i < (size_t)light.width * light.height * 4; i++)
        if (i % 4 != 3) job->out.px[i] += light.px[i];
done:
    image_free(&light);
    if (rest.latlong.image) gpu_environment_destroy(ctx, &rest);
    if (whole.latlong.image) gpu_environment_destroy(ctx, &whole);
    if (gs.positions.buffer) gpu_scene_destroy(ctx, &gs);
    free(lights);
    return r;
}

// --target-error without --sun, a map with compact sources: they are taken out (--sun auto) when no SH order below
// the bake's is predicted to meet the target on the whole map, since the sun's energy lies beyond every order
// (docs/model-selection.md). The sources' shadow-mapped light is not predicted.
static bn_result sun_needed(render_job *job, const gpu_environment *env, bool *need)
{
    prt_settings s;
    bool bounces_given;
    bn_result r = checked_settings(&s, &bounces_given);
    if (r) return r;
    s.order = PRT_MAX_ORDER;
    // When the rays will be chosen, the ladder's first bake (which that choice loads again) decides the sun: an explicit
    // target's 64-ray pilot, the default target's default bake (s.rays, 1024 without --rays).
    if (!job->opt->target_default && !cli_given(&o.rays) && !cli_given(&o.order)) s.rays = PRT_NOISE_LADDER_MIN;
    prt_data d = {0};
    sh_coeffs map, full;
    if (!(r = prt_load_or_bake(job->ctx, job->scene, &s, &(prt_cache_use){.path = o.cache, .rebake = o.rebake, .match_bounces = bounces_given,
                                                   .path_kind = (prt_bake_path)o.bake_on, .threads = (uint32_t)o.bake_threads},
                               &d, NULL)) &&
        !(r = prt_lighting_project(job->ctx, env, PRT_MAX_ORDER, &map))) {
        o.rebake = false; // the bake just made (or loaded) serves the render that follows
        prt_lighting_prepare(&map, job->env_rotation, &(sh_window){SH_WINDOW_NONE, 0}, &full);
        prt_selection sel;
        prt_select_model(&d, &full, job->opt->target_error, !o.window, &sel);
        *need = !sel.met;
        char tn[64];
        target_name(job, tn, sizeof tn);
        if (sel.met)
            log_verbose("prt: %s: SH order %d is predicted to meet it on the whole map (%.4g): --sun off", tn, sel.order, sel.predicted);
        else
            SELECT_NOTE(job, "prt: %s: no SH order below %d meets it on the whole map (order %d: %.4g): --sun auto; "
                        "the error of the sources' shadow-mapped light is not predicted, so the target may not be met",
                        tn, PRT_MAX_ORDER, PRT_MAX_ORDER - 1, sel.predicted);
    }
    prt_data_free(&d);
    return r;
}

static bn_result render_prt(render_job *job)
{
    gpu_context *ctx = job->ctx;
    gpu_scene gs;
    gpu_environment env;
    bn_result r = gpu_scene_create(ctx, job->scene, &gs);
    if (r) return r;
    if ((r = gpu_environment_create(ctx, job->env, (float)job->opt->env_scale, &env))) {
        gpu_scene_destroy(ctx, &gs);
        return r;
    }
    gpu_environment_rotate(&env, job->env_rotation);
    bool need = true;
    if (job->sun && job->sun_by_target) r = sun_needed(job, &env, &need);
    if (!r && job->sun && need) {
        gpu_environment_destroy(ctx, &env);
        gpu_scene_destroy(ctx, &gs);
        return render_prt_sun(job);
    }
    if (!r) r = render_prt_image(job, &gs, &env, false, &job->out);
    gpu_environment_destroy(ctx, &env);
    gpu_scene_destroy(ctx, &gs);
    return r;
}

const render_method render_method_prt = {
    .name = "prt",
    .summary = "precomputed radiance transfer: baked SH (or, with --basis haar, Haar wavelet) transport (cached) relit by "
               "the environment's projection in the same basis",
    .run = render_prt,
    .check = render_prt_check_options,
    .options = prt_options,
    .reset = prt_reset,
};
