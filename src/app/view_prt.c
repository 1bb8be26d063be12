// Viewer mode "prt": precomputed radiance transfer (passes/prt_render.h) relit live. A transport is loaded from the
// cache the first time it is shown; a bake (with a message and progress on the terminal) is never of more than the
// order shown, since on a big model it costs minutes: a cache at the mode's top order (VIEW_DIFFUSE_ORDER,
// VIEW_GLOSSY_ORDER; one file per transport serves every lower order from its first coefficients) is used when it is
// there, else the cache or a bake at the order shown (the default order's cache is `render --method prt`'s). Raising
// the order past what is loaded bakes the top order once, so that every later switch is free. Turning the environment
// rotates the lighting coefficients; nothing is re-projected or re-baked.
#include <stdlib.h>
#include <string.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "app/view.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"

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
} prt_view;

static int max_order(prt_transport t) { return t == PRT_GLOSSY ? VIEW_GLOSSY_ORDER : VIEW_DIFFUSE_ORDER; }

// The transport t with at least the order shown (see the top of the file for which order is baked when).
static bn_result ensure_data(view_shared *v, prt_view *p, prt_transport t)
{
    int want = p->order < max_order(t) ? p->order : max_order(t);
    if (p->have[t] && p->data[t].settings.order >= want) return BN_OK;
    prt_settings s;
    prt_settings_default(&s, t);
    s.order = max_order(t);
    prt_data d = {0};
    char path[1024], why[256];
    bn_result r = BN_OK;
    bool top_cached = !p->have[t] && prt_cache_default_path(v->scene, &s, path, sizeof path) &&
                      prt_cache_read(path, v->scene, &s, &d, why, sizeof why) == PRT_CACHE_OK;
    if (!top_cached) {
        if (p->have[t])
            log_info("prt view: order %d is more than the loaded order %d: loading or baking order %d, after which every "
                     "order up to it is free", want, p->data[t].settings.order, s.order);
        else s.order = want;
        r = prt_load_or_bake(v->ctx, v->scene, &s, NULL, &d, NULL);
    }
    if (r) return r;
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
                                                                                   .timer_slots = v->frames_in_flight}, &nr);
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
    bn_result r = prt_lighting_project(v->ctx, v->env, VIEW_DIFFUSE_ORDER, &p->map_light);
    p->auto_window = (sh_window){SH_WINDOW_NONE, 0};
    sh_auto_window_info info;
    if (!r && v->env->present) sh_window_auto(&p->map_light, SH_WINDOW_SLOAN, false, &p->auto_window, &info);
    return r;
}

static bn_result create(view_shared *v, void **state)
{
    prt_view *p = bn_xcalloc(1, sizeof *p);
    p->transport = p->shown = PRT_SHADOWED;
    p->order = PRT_DEFAULT_ORDER;
    p->shading = PRT_SHADING_VERTEX;
    bn_result r = project_map(v, p);
    if (!r) r = rebuild(v, p);
    if (r) {
        for (int t = 0; t < PRT_TRANSPORT_COUNT; t++) prt_data_free(&p->data[t]);
        free(p);
        return r;
    }
    log_info("prt view: O lowers the order, Shift+O raises it, T transport, P per-vertex/per-pixel, W window (%s transport, "
             "order %d)", prt_transport_name(p->transport), p->order);
    *state = p;
    return BN_OK;
}

static void destroy(view_shared *v, void *state)
{
    prt_view *p = state;
    if (p->have_renderer) prt_renderer_destroy(v->ctx, &p->r);
    for (int t = 0; t < PRT_TRANSPORT_COUNT; t++) prt_data_free(&p->data[t]);
    free(p);
}

static bn_result resize(view_shared *v, void *state)
{
    prt_view *p = state;
    return prt_renderer_resize(v->ctx, &p->r, v->width, v->height);
}

static void record(view_shared *v, void *state, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    prt_view *p = state;
    if (p->rebuild) {
        p->rebuild = false;
        if (rebuild(v, p) == BN_OK)
            log_info("prt view: %s transport, order %d, %s shading, window %s", prt_transport_name(p->transport), p->order,
                     prt_shading_name(p->shading), window_names[p->window]);
        p->relight = true;
    }
    if (v->env_replaced) { // another map: its coefficients and automatic window
        project_map(v, p);
        p->relight = true;
    }
    if (p->relight || v->env_changed) relight(v, p);
    gpu_timer_frame_begin(v->ctx, &p->r.timer, cmd);
    prt_record(v->ctx, cmd, &p->r, v->gs, v->env, cam);
    out->hdr = &p->r.hdr;
    snprintf(out->status, sizeof out->status, "%s L%d (loaded L%d) %s window %s", prt_transport_name(p->shown), p->r.settings.order,
             p->data[p->shown].settings.order, prt_shading_name(p->r.settings.shading), window_names[p->window]);
    out->timing_count = PRT_SCOPE_COUNT;
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) {
        out->timing_names[i] = prt_scope_names[i];
        out->timing_ms[i] = gpu_timer_ms(&p->r.timer, i);
    }
}

static bool key(view_shared *v, void *state, int glfw_key, int mods)
{
    prt_view *p = state;
    switch (glfw_key) {
    case GLFW_KEY_O:
        p->order += (mods & GLFW_MOD_SHIFT) ? 1 : -1;
        if (p->order < 1) p->order = max_order(p->transport);
        if (p->order > max_order(p->transport)) p->order = 1;
        break;
    case GLFW_KEY_T: p->transport = (prt_transport)((p->transport + 1) % PRT_TRANSPORT_COUNT); break;
    case GLFW_KEY_P: p->shading = p->shading == PRT_SHADING_VERTEX ? PRT_SHADING_PIXEL : PRT_SHADING_VERTEX; break;
    case GLFW_KEY_W: p->window = (p->window + 1) % 4; break;
    default: return false;
    }
    p->rebuild = true;
    return true;
}

const view_mode view_mode_prt = {
    .name = "prt",
    .keys = "O lowers the SH order, Shift+O raises it (wrapping), T transport (loaded or baked on first use),\n"
            "       P per-vertex / per-pixel, W lighting window; no albedo/normal/emission views (Tab)",
    .create = create,
    .destroy = destroy,
    .resize = resize,
    .record = record,
    .key = key,
};
