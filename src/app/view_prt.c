// Viewer mode "prt": precomputed radiance transfer (passes/prt_render.h) relit live. A transport is loaded from the
// cache the first time it is shown; a bake (with a message and progress on the terminal) is never of more than the
// order shown, since on a big model it costs minutes: a cache at the mode's top order (VIEW_DIFFUSE_ORDER,
// VIEW_GLOSSY_ORDER; one file per transport serves every lower order from its first coefficients) is used when it is
// there, else the cache or a bake at the order shown. Raising the order past what is loaded bakes the top order once,
// so that every later switch is free. With a map and no --order the mode starts at the model render --method prt's
// selector chooses at the default target (RENDER_PRT_DEFAULT_TARGET) or at view --target-error E (prt_model_choose,
// app/prt_model.h: the same code path as render's; prt/prt_select.h with the bake's noise,
// prt/prt_noise.h) for the map it shows (the remainder under --sun auto): that needs the order-10 bake and its noise
// partner, render's default bake, so the two share one cache; the choice is said on stderr. Turning the environment
// rotates the lighting coefficients (nothing is re-projected); once a turned or switched map is at rest the model is
// chosen again for it (model_at_rest: render --rotate's model; a bake only where the ladder moves to other rays).
// view --brdf (render --brdf's meaning): lambert keeps T to the diffuse transports; glossy and gltf show the glossy
// transport only (gltf: the glTF BRDF's, render_prt_gltf_data's cache entry at the order shown) and choose no model.
// B switches to the haar basis (passes/prt_haar_render.h): its transport (render --method prt --basis haar's: view
// --transport, default shadowed; interreflected[:B] baked on the CPU; R = view --cube-size, default 32) is loaded from
// the cache or baked on the first switch only, through render's render_prt_haar_load_or_bake; in the haar basis T
// cycles its transport (unshadowed, shadowed, interreflected with view --transport's bounces, else render's default)
// through the same function, each from the cache or baked once, K and the rule kept. K starts at render's default
// (1 % of 6 R^2) and K / Shift+K halve / double it within [6, 6 R^2], L cycles the selection rule. The haar lighting
// is the rotated map resampled into the cube, transformed and cut to K terms every frame, so turning or switching the
// map needs nothing here. O, W and P act on the SH basis only (haar shades per vertex): in haar mode they say so in
// the log. view --basis haar starts in the haar basis without the SH one: the map's SH coefficients, the selector's
// model (its order-10 bake) and the SH renderer wait for the first B (sh_setup), so the first frame does not wait for
// an SH bake. view --hysteresis H sets the haar selection's temporal coherence (haar_lighting.hysteresis) on every
// haar renderer made (the first B and each T), shown in the title when above 0.
// view --sun auto (the SH basis, as render --method prt --sun auto): the SH frame is the remainder's light only
// (shared.light_env), and the raster pass without ambient adds the sources' shadow-mapped direct light, the emission
// and the background (the whole map), summed on the GPU (passes/compose.h). The raster pass sees the viewer's scene,
// so a scene's own lights are lit too, where render's prt frame has the sources only. The haar basis keeps the whole map.
// view --basis zh|sg|pc (docs/bases.md), render --method prt --basis's code: zh is the SH mode with every transport
// at the order shown (view --order, default 3), each fitted with --terms lobes through the fit's cache
// (prt_zh_load_or_fit) to the truncation of an SH source loaded or baked by the SH mode's rule above (so the first O
// past it bakes the top order once, and every later O only truncates and refits: the fit costs 9 to 330 us a vertex
// at orders 3..6, 1..4 lobes since 2026-12-25, or a cache read), relit through the expansion (T skips glossy: no fit).
// sg and pc show that basis only, set up by render's render_prt_dense_setup (rows cached or baked, GPU lighting,
// per-vertex shading); turning or switching the map re-projects their lighting (the whole map, as haar); O, T, P, W,
// B, K and L say in the log that they do not apply.
#include <stdlib.h>
#include <string.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "app/prt_model.h"
#include "app/render.h"
#include "app/view.h"
#include "core/util.h"
#include "prt/prt_noise.h"
#include "passes/compose.h"
#include "passes/prt_bake.h"
#include "prt/prt_dense.h"
#include "passes/prt_haar_render.h"
#include "passes/prt_render.h"
#include "passes/raster.h"
#include "prt/prt_basis_cache.h"
#include "prt/prt_select.h"

#define VIEW_DIFFUSE_ORDER VIEW_PRT_DIFFUSE_ORDER
#define VIEW_GLOSSY_ORDER 4

static const char *const window_names[] = {"none", "hann", "sloan", "auto"};

typedef struct prt_view {
    prt_data data[PRT_TRANSPORT_COUNT];
    bool have[PRT_TRANSPORT_COUNT];
    prt_renderer r;
    bool have_renderer;
    prt_transport transport, shown;
    int order, window;
    prt_shading shading;
    sh_coeffs map_light;       // the environment's coefficients in the map's frame, at VIEW_DIFFUSE_ORDER
    sh_window auto_window;
    bool rebuild, relight;
    bool fresh;                // data[transport] was replaced: the renderer must be made anew
    basis_kind basis;          // shown: BASIS_SH or BASIS_HAAR
    bool to_haar;              // B asked for the haar basis: made on the next frame
    bool to_sh;                // B asked for the SH basis before it was set up (a haar start): sh_setup on the next frame
    bool to_haar_transport;    // T in the haar basis asked for its next transport: made on the next frame
    prt_haar_renderer hr;      // made on the first switch to haar, kept afterwards (remade by T for its transport)
    prt_haar_settings haar;    // its transport (view --transport at the start, then T's; R = view --cube-size)
    bool have_haar;
    uint32_t terms;            // K asked for (0 = render's default until the renderer exists)
    basis_select_rule rule;
    bool reselect;             // K or the rule changed
    bool have_sun;             // view --sun auto: sun_rr's direct light + the SH frame, into sun_add.out
    raster_renderer sun_rr;
    compose_add sun_add;
    bool dense;                // view --basis sg|pc: only dr is shown
    render_prt_dense_args dargs;
    prt_dense_data dd;
    prt_renderer dr;
    prt_data zh_source[PRT_TRANSPORT_COUNT]; // zh: the SH transport the lobes are fitted to (data[]: their expansion)
    bool have_zh_source[PRT_TRANSPORT_COUNT];
    bool chosen;               // the order and window are the selector's (choose_model; O and W clear it)
    double chosen_target, chosen_predicted;
    double chosen_rotation[3][3]; // the map's rotation they were chosen for
    bool turn_pending, replaced; // the map turned (replaced: another map) since the last choice: model_at_rest
    uint32_t still_frames;     // frames since the last turn, and its time
    double still_since;
} prt_view;

static bool zh(const view_shared *v) { return v->prt_basis == BASIS_ZH; }

static int max_order(prt_transport t) { return t == PRT_GLOSSY ? VIEW_GLOSSY_ORDER : VIEW_DIFFUSE_ORDER; }

// view --brdf glossy|gltf: the mode shows the glossy transport only (render --brdf B takes --transport glossy only);
// gltf_shown: the glTF BRDF's (render_prt_gltf_data), relit with prt_render_settings.gltf.
static bool glossy_only(const view_shared *v) { return v->brdf == RENDER_BRDF_GLOSSY || v->brdf == RENDER_BRDF_GLTF; }
static bool gltf_transport(const view_shared *v, prt_transport t) { return v->brdf == RENDER_BRDF_GLTF && t == PRT_GLOSSY; }

// The glTF BRDF's glossy transport at exactly the order shown (its cache key holds the order and the materials, so no
// higher order serves it): render --method prt --transport glossy --brdf gltf's cache entry, else baked once.
static bn_result ensure_gltf(view_shared *v, prt_view *p, int want)
{
    prt_data *dst = &p->data[PRT_GLOSSY];
    if (p->have[PRT_GLOSSY] && dst->settings.order == want) return BN_OK;
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = want;
    render_job job = {.ctx = v->ctx, .scene = v->scene};
    prt_data d = {0};
    bn_result r = render_prt_gltf_data(&job, &s, 0, false, PRT_BAKE_AUTO, &d);
    if (r) return r;
    if (p->have[PRT_GLOSSY]) prt_data_free(dst);
    *dst = d;
    p->have[PRT_GLOSSY] = true;
    if (p->shown == PRT_GLOSSY) p->fresh = true;
    return BN_OK;
}

// The SH transport t with at least the order shown into *d (see the top of the file for which order is baked when):
// the SH mode's data, or zh's SH source (the lobes' input, kept beside their expansion).
static bn_result ensure_sh(view_shared *v, prt_view *p, prt_transport t, prt_data *dst, bool *have)
{
    int want = p->order < max_order(t) ? p->order : max_order(t);
    if (gltf_transport(v, t)) return ensure_gltf(v, p, want);
    if (*have && dst->settings.order >= want) return BN_OK;
    prt_settings s;
    prt_settings_default(&s, t);
    s.order = max_order(t);
    prt_data d = {0};
    char path[1024], why[256];
    bn_result r = BN_OK;
    bool top_cached = !*have && prt_cache_default_path(v->scene, &s, path, sizeof path) &&
                      prt_cache_read(path, v->scene, &s, &d, why, sizeof why) == PRT_CACHE_OK;
    if (!top_cached) {
        if (*have)
            log_info("prt view: order %d is more than the loaded order %d: loading or baking order %d, after which every "
                     "order up to it is free", want, dst->settings.order, s.order);
        else s.order = want;
        if ((r = prt_load_or_bake(v->ctx, v->scene, &s, NULL, &d, NULL))) return r;
    }
    if (*have) prt_data_free(dst);
    *dst = d;
    *have = true;
    return BN_OK;
}

// A copy of src's diffuse transport cut to its first order^2 coefficients: the first order^2 of a higher-order bake
// are bit for bit an order-`order` bake of the same rays (docs/prt.md "Cache location and reuse", test_prt_bake), so
// the lobes fitted to it, and their cache key (order, settings, mesh, hash of these floats), are the order's own.
static bn_result truncated_copy(const prt_data *src, int order, prt_data *out)
{
    *out = (prt_data){.settings = src->settings, .scene_hash = src->scene_hash, .channels = src->channels, .bake_s = src->bake_s};
    memcpy(out->device, src->device, sizeof out->device);
    out->settings.order = order;
    bn_result r = prt_mesh_copy(&src->mesh, &out->mesh);
    if (!r && (r = prt_data_alloc(out))) prt_mesh_free(&out->mesh);
    if (r) return r;
    size_t from = prt_diffuse_floats(src->settings.order, src->channels), to = prt_diffuse_floats(order, src->channels);
    for (uint32_t i = 0; i < src->mesh.vertex_count; i++) memcpy(out->diffuse + i * to, src->diffuse + i * from, to * sizeof(float));
    return BN_OK;
}

// The transport t at the order shown: the SH mode's (ensure_sh), or zh's lobes fitted to the SH source's truncation
// at exactly that order (the source is loaded or baked by the SH mode's rule, so O past it bakes the top order once).
static bn_result ensure_data(view_shared *v, prt_view *p, prt_transport t)
{
    if (!zh(v)) return ensure_sh(v, p, t, &p->data[t], &p->have[t]);
    int want = p->order < max_order(t) ? p->order : max_order(t);
    if (p->have[t] && p->data[t].settings.order == want) return BN_OK;
    bn_result r = ensure_sh(v, p, t, &p->zh_source[t], &p->have_zh_source[t]);
    prt_data d = {0};
    if (!r) r = truncated_copy(&p->zh_source[t], want, &d);
    if (r) return r;
    uint32_t lobes = v->prt_terms ? v->prt_terms : 2u;
    prt_zh_fit_info fit;
    if ((r = prt_zh_load_or_fit(v->scene, &d, lobes, false, &fit))) {
        prt_data_free(&d);
        return r;
    }
    log_info("prt view: zh basis, %u lobes at order %d (relative L2 error of the fit %.3g%s; SH source L%d)", lobes, want,
             fit.rel_error, fit.cached ? ", from the cache" : "", p->zh_source[t].settings.order);
    if (p->have[t]) prt_data_free(&p->data[t]);
    p->data[t] = d;
    p->have[t] = true;
    if (t == p->shown) p->fresh = true;
    return BN_OK;
}

// (Re)makes the renderer for the current transport, order and shading; the old one stays when this fails.
static bn_result rebuild(view_shared *v, prt_view *p)
{
    gpu_wait_idle(v->ctx);
    bn_result r = ensure_data(v, p, p->transport);
    if (r) {
        p->transport = p->shown;
        return r;
    }
    if (p->order > max_order(p->transport)) p->order = max_order(p->transport);
    if (p->have_renderer && p->shown == p->transport && !p->fresh) return prt_renderer_configure(v->ctx, &p->r, p->shading, p->order);
    prt_renderer nr;
    r = prt_renderer_create(v->ctx, &p->data[p->transport], &(prt_render_settings){.width = v->width, .height = v->height,
                                                                                   .shading = p->shading, .order = p->order,
                                                                                   .timer_slots = v->frames_in_flight,
                                                                                   .light_only = v->sun,
                                                                                   .gltf = gltf_transport(v, p->transport)}, &nr);
    if (r) {
        p->transport = p->shown;
        return r;
    }
    if (p->have_renderer) prt_renderer_destroy(v->ctx, &p->r);
    p->r = nr;
    p->have_renderer = true;
    p->shown = p->transport;
    p->fresh = false;
    p->relight = true;
    return BN_OK;
}

static void relight(view_shared *v, prt_view *p)
{
    sh_window w = {SH_WINDOW_NONE, 0};
    if (p->window == 1) w = (sh_window){SH_WINDOW_HANN, 0};
    else if (p->window == 2) w = (sh_window){SH_WINDOW_SLOAN, SH_SLOAN_DEFAULT_LAMBDA};
    else if (p->window == 3) w = p->auto_window;
    sh_coeffs map = p->map_light, world;
    map.order = p->order; // the window's defaults (hann: w = L) follow the order shown
    prt_lighting_prepare(&map, v->env->rotation, &w, &world);
    prt_renderer_set_lighting(&p->r, &world);
    p->relight = false;
}

// The environment's coefficients at VIEW_DIFFUSE_ORDER and its automatic window (on entry and after a map switch).
static bn_result project_map(view_shared *v, prt_view *p)
{
    bn_result r = prt_lighting_project(v->ctx, v->light_env, VIEW_DIFFUSE_ORDER, &p->map_light);
    p->auto_window = (sh_window){SH_WINDOW_NONE, 0};
    sh_auto_window_info info;
    if (!r && v->env->present) sh_window_auto(&p->map_light, SH_WINDOW_SLOAN, false, &p->auto_window, &info);
    return r;
}

// No --order, a map: the order-10 bake (render's default one) and the selector's model at the default target, or at
// view --target-error E, the rays from render's ladder (from the pilot for E, from 1024 for the default), for the lighting shown
// (map_light, turned as the view is): prt_model_choose, render's own code path. The bake stays loaded: every order up
// to 10 is then free. again: the map has turned (or changed) since the last choice (model_at_rest): the same call
// for the lighting as it is now, so the model is what render --rotate YAW,PITCH,0 picks; a bake of the same rays is
// the one loaded (kept), another (the ladder went to another rung) replaces it.
static bn_result choose_model(view_shared *v, prt_view *p, bool again)
{
    prt_settings s;
    prt_settings_default(&s, PRT_SHADOWED);
    s.order = PRT_MAX_ORDER;
    const bool given = v->prt_target > 0;
    const double target = given ? v->prt_target : RENDER_PRT_DEFAULT_TARGET;
    sh_coeffs full;
    prt_lighting_prepare(&p->map_light, v->env->rotation, &(sh_window){SH_WINDOW_NONE, 0}, &full);
    prt_data d = {0};
    prt_selection sel;
    double noise;
    bool rays_met;
    prt_model_want want = {.target = target, .choose_rays = true, .pilot = given, .nonneg = true}; // view has no --rays
    if (again) gpu_wait_idle(v->ctx); // the ladder's bakes (if it climbs) use the queue
    bn_result r = prt_model_choose(v->ctx, v->scene, &s, NULL, &full, &want, &d, &sel, &noise, &rays_met);
    if (r) {
        prt_data_free(&d);
        return r;
    }
    const int was_order = p->order;
    const uint32_t was_rays = p->have[PRT_SHADOWED] ? p->data[PRT_SHADOWED].settings.rays : 0;
    if (again && was_rays == d.settings.rays) {
        prt_data_free(&d); // the same cache entry as the one loaded
    } else {
        if (p->have[PRT_SHADOWED]) prt_data_free(&p->data[PRT_SHADOWED]);
        p->data[PRT_SHADOWED] = d;
        p->have[PRT_SHADOWED] = true;
        if (again && p->shown == PRT_SHADOWED) p->fresh = true;
    }
    const uint32_t rays = p->data[PRT_SHADOWED].settings.rays;
    p->order = sel.order;
    if (sel.window.kind != SH_WINDOW_NONE) p->window = 3, p->auto_window = sel.window; // W cycles on from "auto"
    else if (again) p->window = 0;
    p->chosen = true, p->chosen_predicted = sel.predicted, p->chosen_target = target;
    memcpy(p->chosen_rotation, v->env->rotation, sizeof p->chosen_rotation);
    const char *tn = given ? "--target-error" : "the default target";
    if (!rays_met && given)
        log_warn("prt view: %s %g: even %u rays per vertex leave a measured bake noise of %.4g, above the noise's share %g", tn,
                 target, rays, noise, PRT_NOISE_SHARE * target);
    else if (!rays_met)
        log_verbose("prt view: %s %g: even %u rays per vertex leave a measured bake noise of %.4g, above the noise's share %g", tn,
                    target, rays, noise, PRT_NOISE_SHARE * target);
    char turned[96] = "";
    if (again) snprintf(turned, sizeof turned, "the map at yaw %g, pitch %g (render --rotate %g,%g,0): ", v->env_yaw, v->env_pitch,
                        v->env_yaw, v->env_pitch);
    log_info("prt view: %s%s %g: SH order %d, window %s, %u rays (chosen%s), predicted error %.4g (truncation %.4g, bake noise "
             "%.4g)%s%s", turned, tn, target, sel.order, window_names[p->window], rays, again ? " again" : "",
             sel.predicted, sel.truncation, sel.noise, sel.met ? "" : ", no order below 10 is predicted to meet it",
             !again ? "; --order L starts at order L" : was_order == sel.order && was_rays == rays ? "; unchanged" : "");
    return BN_OK;
}

// The model chosen again once the map has come to rest after turning (or another map, E): VIEW_RESELECT_FRAMES frames
// or VIEW_RESELECT_S seconds without a turn, whichever comes first, so a drag (a turn every frame) chooses once at its
// end, and a map back at the rotation of the last choice chooses nothing. Only while the model is the selector's (no
// --order; O and W hand the model to the user) and the SH basis is shown (a turn in haar waits for B).
#define VIEW_RESELECT_FRAMES 8
#define VIEW_RESELECT_S 0.3
static void model_at_rest(view_shared *v, prt_view *p)
{
    if (!p->chosen) return;
    if (v->env_changed || v->env_replaced) {
        p->turn_pending = true, p->still_frames = 0, p->still_since = time_now_s();
        p->replaced |= v->env_replaced;
        return;
    }
    if (!p->turn_pending || p->basis != BASIS_SH || !v->env_image) return; // a map switched to none: nothing to choose for
    if (++p->still_frames < VIEW_RESELECT_FRAMES && time_now_s() - p->still_since < VIEW_RESELECT_S) return;
    p->turn_pending = false;
    if (!p->replaced && !memcmp(p->chosen_rotation, v->env->rotation, sizeof p->chosen_rotation)) return;
    p->replaced = false;
    if (choose_model(v, p, true) == BN_OK) p->rebuild = true;
}

// The SH basis: the map's coefficients, then the order (view --order, else the selector's model for a map: the
// order-10 bake, choose_model) and its renderer. At the start, or on the first B from a haar start (view --basis
// haar), which so shows its first frame without the SH bake; the model is then chosen for the map as it is turned
// at that moment.
static bn_result sh_setup(view_shared *v, prt_view *p)
{
    bn_result r = project_map(v, p);
    if (v->prt_order) p->order = v->prt_order;
    else if (!r && v->env_image && !zh(v) && !glossy_only(v) && !p->have[PRT_SHADOWED]) r = choose_model(v, p, false); // once: a retry keeps its choice
    if (!r) r = rebuild(v, p);
    return r;
}

// The haar transport t's settings: render --method prt --basis haar's for t at view --cube-size; interreflected takes
// view --transport's bounces (render's default without them), so T comes back to the start's transport.
static bn_result haar_settings(const view_shared *v, prt_transport t, prt_haar_settings *hs)
{
    prt_haar_settings_default(hs, t);
    if (t == PRT_INTERREFLECTED && v->haar_bounces >= 0) hs->bounces = v->haar_bounces;
    hs->cube_size = v->haar_cube_size;
    return prt_haar_settings_check(hs, "view");
}

// The haar renderer for transport t, from its cache or baked (render_prt_haar_load_or_bake: render's message and
// the bake's progress on the terminal), at the K and rule asked for. The one path of the first switch to the basis
// (B, view --basis haar) and of T; the renderer shown stays when this fails.
static bn_result load_haar(view_shared *v, prt_view *p, prt_transport t)
{
    prt_haar_settings hs;
    bn_result r = haar_settings(v, t, &hs);
    if (r) return r;
    char bounces[48] = "";
    if (hs.transport == PRT_INTERREFLECTED) snprintf(bounces, sizeof bounces, " (%d bounces, baked on the CPU)", hs.bounces);
    log_info("prt view: haar basis: the %s transport%s at R = %u from the cache, else baked once (as render --method prt "
             "--basis haar --cube-size %u)", prt_transport_name(hs.transport), bounces, hs.cube_size, hs.cube_size);
    gpu_wait_idle(v->ctx);
    prt_haar_data d = {0};
    if ((r = render_prt_haar_load_or_bake(v->ctx, v->scene, &hs, &(render_prt_haar_args){0}, &d))) return r;
    prt_haar_renderer hr;
    r = prt_haar_renderer_create(v->ctx, &d, &(prt_haar_render_settings){.base = {.width = v->width, .height = v->height,
                                                                                  .shading = PRT_SHADING_VERTEX,
                                                                                  .timer_slots = v->frames_in_flight},
                                                                         .terms = p->terms, .rule = p->rule}, &hr);
    prt_haar_data_free(&d);
    if (r) return r;
    hr.lighting.hysteresis = v->haar_hysteresis; // view --hysteresis (the renderer's first selection has no previous one)
    if (p->have_haar) prt_haar_renderer_destroy(v->ctx, &p->hr); // idle since the wait above
    p->hr = hr;
    p->have_haar = true;
    p->haar = hs;
    p->terms = p->hr.terms;
    return BN_OK;
}

// The haar renderer on the first switch to the basis: view --transport's (default shadowed).
static bn_result ensure_haar(view_shared *v, prt_view *p)
{
    return p->have_haar ? BN_OK : load_haar(v, p, (prt_transport)v->haar_transport);
}

static void haar_status(const prt_view *p, char *buf, size_t size)
{
    const uint32_t n = p->hr.lighting.coeff_count;
    char bounces[16] = "", hyst[24] = "";
    if (p->haar.transport == PRT_INTERREFLECTED) snprintf(bounces, sizeof bounces, " B%d", p->haar.bounces);
    if (p->hr.lighting.hysteresis > 0) snprintf(hyst, sizeof hyst, " h %g", p->hr.lighting.hysteresis);
    snprintf(buf, size, "haar R%u K %u (%.2g %% of %u) %s%s, %s%s vertex", p->hr.lighting.cube_size, p->hr.terms, 100.0 * p->hr.terms / n,
             n, basis_select_name(p->hr.rule), hyst, prt_transport_name(p->haar.transport), bounces);
}

// One frame in the haar basis: the rotated map resampled, transformed and cut to K terms, then shaded and drawn.
static void record_haar(view_shared *v, prt_view *p, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    gpu_timer_frame_begin(v->ctx, &p->hr.light_pass.timer, cmd);
    gpu_timer_frame_begin(v->ctx, &p->hr.base.timer, cmd);
    prt_haar_record(v->ctx, cmd, &p->hr, v->gs, v->env, cam, NULL);
    out->hdr = &p->hr.base.hdr;
    haar_status(p, out->status, sizeof out->status);
    out->timing_count = HAAR_GPU_SCOPE_COUNT + PRT_SCOPE_COUNT;
    for (int i = 0; i < HAAR_GPU_SCOPE_COUNT; i++) {
        out->timing_names[i] = haar_gpu_scope_names[i];
        out->timing_ms[i] = gpu_timer_ms(&p->hr.light_pass.timer, i);
    }
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) {
        out->timing_names[HAAR_GPU_SCOPE_COUNT + i] = prt_scope_names[i];
        out->timing_ms[HAAR_GPU_SCOPE_COUNT + i] = gpu_timer_ms(&p->hr.base.timer, i);
    }
}

// B's switch and K / L's new selection, before the frame.
static void haar_updates(view_shared *v, prt_view *p)
{
    if (p->to_sh) { // the first B from a haar start: the SH basis as a start in it would have made it
        p->to_sh = false;
        log_info("prt view: SH basis: setting it up (loaded from the cache or baked once)");
        if (sh_setup(v, p) == BN_OK) p->basis = BASIS_SH, p->relight = true, log_info("prt view: SH basis");
    }
    if (p->to_haar) {
        p->to_haar = false;
        if (ensure_haar(v, p) == BN_OK) p->basis = BASIS_HAAR;
        p->reselect = p->basis == BASIS_HAAR;
    }
    if (p->to_haar_transport) { // T: unshadowed, shadowed, interreflected (the start's bounces), round
        p->to_haar_transport = false;
        const prt_transport next = p->haar.transport == PRT_INTERREFLECTED ? PRT_UNSHADOWED : (prt_transport)(p->haar.transport + 1);
        p->reselect = load_haar(v, p, next) == BN_OK;
    }
    if (p->reselect && p->have_haar) {
        p->reselect = false;
        if (prt_haar_renderer_select(&p->hr, p->rule, p->terms, "prt view") == BN_OK) {
            char st[160];
            haar_status(p, st, sizeof st);
            log_info("prt view: %s", st);
        }
    }
}

// The haar basis's keys (B, K, L, and T while it is shown) and, while it is shown, the SH-only ones (O, W, P); false
// for other keys.
static bool haar_key(prt_view *p, int glfw_key, int mods)
{
    const bool haar = p->basis == BASIS_HAAR;
    switch (glfw_key) {
    case GLFW_KEY_B:
        if (haar && !p->have_renderer) p->to_sh = true; // a haar start: the SH basis is set up on the next frame
        else if (haar) p->basis = BASIS_SH, p->relight = true, log_info("prt view: SH basis");
        else p->to_haar = true;
        return true;
    case GLFW_KEY_K:
    case GLFW_KEY_L:
        if (!haar) {
            log_info("prt view: K and L set the haar basis's lighting terms and selection rule: B switches to it");
            return true;
        }
        if (glfw_key == GLFW_KEY_L) {
            p->rule = (basis_select_rule)((p->rule + 1) % (BASIS_SELECT_TRANSPORT + 1));
        } else {
            const uint32_t lo = p->hr.lighting.basis.always_kept, hi = p->hr.lighting.coeff_count;
            uint64_t k = (mods & GLFW_MOD_SHIFT) ? 2ull * p->hr.terms : p->hr.terms / 2;
            p->terms = (uint32_t)(k < lo ? lo : k > hi ? hi : k);
        }
        p->reselect = true;
        return true;
    case GLFW_KEY_P:
        if (haar) log_info("prt view: per-pixel shading is not available in the haar basis (per-vertex only)");
        return haar;
    case GLFW_KEY_T:
        if (haar) p->to_haar_transport = true; // the haar transport, made on the next frame
        return haar;
    case GLFW_KEY_O:
    case GLFW_KEY_W:
        if (haar) log_info("prt view: O and W set the SH basis's order and window: B switches back to it");
        return haar;
    default: return false;
    }
}


// view --basis sg|pc: render's setup (rows from the cache or a bake, lighting, renderer), the map's lighting shown.
static bn_result dense_create(view_shared *v, prt_view *p)
{
    prt_haar_settings hs;
    prt_haar_settings_default(&hs, (prt_transport)v->haar_transport);
    p->dargs = (render_prt_dense_args){.haar = {.transport = hs.transport, .bounces = -1, .cube_size = v->haar_cube_size,
                                                .max_edge_m = hs.max_edge_m, .max_vertices = hs.max_vertices},
                                       .spec = {.kind = (basis_kind)v->prt_basis, .terms = v->prt_terms ? v->prt_terms : 24u,
                                                .fit = (basis_fit)v->prt_fit}};
    bn_result r = render_prt_dense_setup(v->ctx, v->scene, v->env, v->env->rotation, &p->dargs,
                                         &(prt_render_settings){.width = v->width, .height = v->height,
                                                                .timer_slots = v->frames_in_flight}, &p->dd, &p->dr);
    if (r) return r;
    p->dense = true;
    log_info("prt view: %s basis, K = %u, %s transport at R = %u (as render --method prt --basis %s); O, T, P, W, B, K and L "
             "act on the SH and haar bases only", basis_kind_name(p->dargs.spec.kind), p->dd.coeff_count,
             prt_transport_name(hs.transport), p->dargs.haar.cube_size, basis_kind_name(p->dargs.spec.kind));
    return BN_OK;
}

// One frame in sg or pc: the lighting re-projected when the map turned or changed, then shaded and drawn.
static void record_dense(view_shared *v, prt_view *p, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    if (v->env_changed || v->env_replaced) {
        double *light = bn_try_alloc(3 * (size_t)p->dd.coeff_count, sizeof *light, "prt view lighting");
        if (light && render_prt_dense_lighting(v->ctx, v->env, v->env->rotation, &p->dargs, light) == BN_OK)
            prt_renderer_set_terms_lighting(&p->dr, light);
        free(light);
    }
    gpu_timer_frame_begin(v->ctx, &p->dr.timer, cmd);
    prt_record(v->ctx, cmd, &p->dr, v->gs, v->env, cam);
    out->hdr = &p->dr.hdr;
    snprintf(out->status, sizeof out->status, "%s K %u R%u %s vertex%s", basis_kind_name(p->dargs.spec.kind), p->dd.coeff_count,
             p->dd.cube_size, prt_transport_name(p->dargs.haar.transport),
             p->dargs.spec.kind == BASIS_SG ? (p->dargs.spec.fit == BASIS_FIT_LS ? " ls" : " nnls") : "");
    out->timing_count = PRT_SCOPE_COUNT;
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) {
        out->timing_names[i] = prt_scope_names[i];
        out->timing_ms[i] = gpu_timer_ms(&p->dr.timer, i);
    }
}

// The keys that do not apply to the basis shown (sg and pc: all of the mode's; zh: B, K and L): said, used.
static bool refused_key(const view_shared *v, const prt_view *p, int glfw_key)
{
    static const char keys_all[] = {GLFW_KEY_O, GLFW_KEY_T, GLFW_KEY_P, GLFW_KEY_W, GLFW_KEY_B, GLFW_KEY_K, GLFW_KEY_L, 0};
    static const char keys_zh[] = {GLFW_KEY_B, GLFW_KEY_K, GLFW_KEY_L, 0};
    if (glfw_key <= 0 || glfw_key > 127 || !strchr(p->dense ? keys_all : zh(v) ? keys_zh : "", glfw_key)) return false;
    if (p->dense) log_info("prt view: the %s basis has its fixed K and transport (view --terms, --transport): keys O T P W B K L act "
                           "on the SH and haar bases", basis_kind_name(p->dargs.spec.kind));
    else log_info("prt view: the zh fit is made with view --terms lobes (O refits it at the new order): B, K and L act on "
                  "the SH and haar bases");
    return true;
}

static bn_result create(view_shared *v, void **state)
{
    prt_view *p = bn_xcalloc(1, sizeof *p);
    p->transport = p->shown = glossy_only(v) ? PRT_GLOSSY : PRT_SHADOWED; // --brdf glossy|gltf: render's --transport glossy
    p->order = PRT_DEFAULT_ORDER;
    p->shading = PRT_SHADING_VERTEX;
    p->basis = BASIS_SH;
    p->rule = BASIS_SELECT_AREA; // render --method prt --basis haar's default
    if (v->prt_basis == BASIS_SG || v->prt_basis == BASIS_PC) {
        bn_result r = dense_create(v, p);
        if (r) free(p);
        else *state = p;
        return r;
    }
    bn_result r = BN_OK;
    if (v->prt_basis == BASIS_HAAR) { // the SH basis waits for B (sh_setup); a haar start that fails shows SH, as B's
        p->terms = v->prt_terms;
        if (ensure_haar(v, p) == BN_OK) p->basis = BASIS_HAAR, p->reselect = true;
    }
    if (p->basis == BASIS_SH) r = sh_setup(v, p);
    if (!r && v->sun) { // render_sun_direct's raster pass, every frame
        p->have_sun = true;
        r = raster_create(v->ctx, v->gs, &(raster_settings){.width = v->width, .height = v->height, .shadow_size = 1024,
                                                           .pcf_radius = 1, .no_ambient = true, .timer_slots = v->frames_in_flight},
                          &p->sun_rr);
        if (!r) r = compose_add_create(v->ctx, v->width, v->height, &p->sun_add);
    }
    if (r) {
        if (p->have_sun) raster_destroy(v->ctx, &p->sun_rr), compose_add_destroy(v->ctx, &p->sun_add);
        if (p->have_renderer) prt_renderer_destroy(v->ctx, &p->r);
        if (p->have_haar) prt_haar_renderer_destroy(v->ctx, &p->hr);
        for (int t = 0; t < PRT_TRANSPORT_COUNT; t++) prt_data_free(&p->data[t]), prt_data_free(&p->zh_source[t]);
        free(p);
        return r;
    }
    if (p->basis == BASIS_HAAR)
        log_info("prt view: haar basis: K / Shift+K halve / double its terms, L its selection rule, T its transport; B the SH "
                 "basis (loaded or baked on the first switch), where O lowers the order, Shift+O raises it, T transport, P "
                 "per-vertex/per-pixel, W window");
    else
        log_info("prt view: O lowers the order, Shift+O raises it, T transport, P per-vertex/per-pixel, W window (%s transport, "
                 "order %d); B haar basis, K / Shift+K halve / double its terms, L its selection rule", prt_transport_name(p->transport),
                 p->order);
    *state = p;
    return BN_OK;
}

static void destroy(view_shared *v, void *state)
{
    prt_view *p = state;
    if (p->dense) prt_renderer_destroy(v->ctx, &p->dr), prt_dense_data_free(&p->dd);
    if (p->have_renderer) prt_renderer_destroy(v->ctx, &p->r);
    if (p->have_haar) prt_haar_renderer_destroy(v->ctx, &p->hr);
    if (p->have_sun) raster_destroy(v->ctx, &p->sun_rr), compose_add_destroy(v->ctx, &p->sun_add);
    for (int t = 0; t < PRT_TRANSPORT_COUNT; t++) prt_data_free(&p->data[t]), prt_data_free(&p->zh_source[t]);
    free(p);
}

static bn_result resize(view_shared *v, void *state)
{
    prt_view *p = state;
    if (p->dense) return prt_renderer_resize(v->ctx, &p->dr, v->width, v->height);
    bn_result r = p->have_renderer ? prt_renderer_resize(v->ctx, &p->r, v->width, v->height) : BN_OK; // none yet: a haar start
    if (!r && p->have_haar) r = prt_renderer_resize(v->ctx, &p->hr.base, v->width, v->height);
    if (!r && p->have_sun) r = raster_resize(v->ctx, &p->sun_rr, v->width, v->height);
    if (!r && p->have_sun) r = compose_add_resize(v->ctx, &p->sun_add, v->width, v->height);
    return r;
}

static void record(view_shared *v, void *state, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    prt_view *p = state;
    if (p->dense) {
        record_dense(v, p, cmd, cam, out);
        return;
    }
    if (v->env_replaced && p->have_renderer) { // another map: its coefficients and automatic window (else sh_setup's)
        project_map(v, p);
        p->relight = true;
    }
    model_at_rest(v, p); // after project_map: a new map's coefficients are the ones chosen for
    if (p->rebuild) {
        p->rebuild = false;
        if (rebuild(v, p) == BN_OK)
            log_info("prt view: %s transport, order %d, %s shading, window %s", prt_transport_name(p->transport), p->order,
                     prt_shading_name(p->shading), window_names[p->window]);
        p->relight = true;
    }
    haar_updates(v, p);
    if (p->basis == BASIS_HAAR) { // the SH lighting follows the map when B switches back
        p->relight |= v->env_changed;
        record_haar(v, p, cmd, cam, out);
        return;
    }
    if (p->relight || v->env_changed) relight(v, p);
    gpu_timer_frame_begin(v->ctx, &p->r.timer, cmd);
    prt_record(v->ctx, cmd, &p->r, v->gs, v->env, cam);
    out->hdr = &p->r.hdr;
    int n = snprintf(out->status, sizeof out->status, "sh %s L%d (loaded L%d) %s window %s", prt_transport_name(p->shown),
                     p->r.settings.order, p->data[p->shown].settings.order, prt_shading_name(p->r.settings.shading),
                     window_names[p->window]);
    if (v->brdf >= 0 && n > 0 && (size_t)n < sizeof out->status)
        n += snprintf(out->status + n, sizeof out->status - (size_t)n, " brdf %s", gltf_transport(v, p->shown) ? "gltf"
                      : p->shown == PRT_GLOSSY ? "glossy" : "lambert");
    if (p->chosen && n > 0 && (size_t)n < sizeof out->status) // the selector's model: for which target, and whether a turn awaits rest
        snprintf(out->status + n, sizeof out->status - (size_t)n, ", chosen for %g (predicted %.3g%s)", p->chosen_target,
                 p->chosen_predicted, p->turn_pending ? ", map turned: again at rest" : "");
    out->timing_count = PRT_SCOPE_COUNT;
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) {
        out->timing_names[i] = prt_scope_names[i];
        out->timing_ms[i] = gpu_timer_ms(&p->r.timer, i);
    }
    if (!p->have_sun) return;
    if (v->lights_changed) p->sun_rr.shadows_dirty = true;
    gpu_timer_frame_begin(v->ctx, &p->sun_rr.timer, cmd);
    raster_record(v->ctx, cmd, &p->sun_rr, v->gs, v->env, cam);
    compose_add_record(v->ctx, cmd, &p->sun_add, &p->sun_rr.hdr, &p->r.hdr);
    out->hdr = &p->sun_add.out;
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) {
        out->timing_names[out->timing_count] = raster_scope_names[i];
        out->timing_ms[out->timing_count++] = gpu_timer_ms(&p->sun_rr.timer, i);
    }
    size_t len = strlen(out->status);
    snprintf(out->status + len, sizeof out->status - len, " + sun (raster)");
}

static bool key(view_shared *v, void *state, int glfw_key, int mods)
{
    prt_view *p = state;
    if (refused_key(v, p, glfw_key) || haar_key(p, glfw_key, mods)) return true;
    switch (glfw_key) {
    case GLFW_KEY_O:
        p->order += (mods & GLFW_MOD_SHIFT) ? 1 : -1;
        if (p->order < 1) p->order = max_order(p->transport);
        if (p->order > max_order(p->transport)) p->order = 1;
        break;
    case GLFW_KEY_T:
        if (glossy_only(v)) {
            log_info("prt view: --brdf %s shows the glossy transport only (render --brdf %s takes --transport glossy only)",
                     render_brdf_names[v->brdf], render_brdf_names[v->brdf]);
            return true;
        }
        p->transport = (prt_transport)((p->transport + 1) % PRT_TRANSPORT_COUNT);
        if ((zh(v) || v->brdf == RENDER_BRDF_LAMBERT) && p->transport == PRT_GLOSSY) // lambert: the diffuse transports
            p->transport = (prt_transport)((p->transport + 1) % PRT_TRANSPORT_COUNT);
        break;
    case GLFW_KEY_P: p->shading = p->shading == PRT_SHADING_VERTEX ? PRT_SHADING_PIXEL : PRT_SHADING_VERTEX; break;
    case GLFW_KEY_W: p->window = (p->window + 1) % 4; break;
    default: return false;
    }
    if (p->chosen && (glfw_key == GLFW_KEY_O || glfw_key == GLFW_KEY_W)) {
        p->chosen = p->turn_pending = false;
        log_info("prt view: the order and window are yours now (O, W): turning the map no longer chooses the model again");
    }
    p->rebuild = true;
    return true;
}

const view_mode view_mode_prt = {
    .name = "prt",
    .keys = "O lowers the SH order, Shift+O raises it (wrapping), T transport (loaded or baked on first use; in the haar\n"
            "       basis unshadowed, shadowed, interreflected with --transport's bounces, cached or baked once each),\n"
            "       P per-vertex / per-pixel, W lighting window; no albedo/normal/emission views (Tab);\n"
            "       B SH / haar basis (haar: render's transport, --transport at --cube-size, cached or baked on the first switch),\n"
            "       K / Shift+K halve / double the haar lighting terms (6 .. 6 R^2), L haar selection rule",
    .create = create,
    .destroy = destroy,
    .resize = resize,
    .record = record,
    .key = key,
};
