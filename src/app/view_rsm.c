// Viewer mode "rsm": the foundation renderer plus one bounce from reflective shadow maps (passes/rsm.h). The
// mode's keys turn the spot and directional lights (the RSM and the shadow maps follow), toggle the indirect
// light, the pattern rotation, temporal accumulation (passes/rsm_temporal.h: on by default, started afresh when a light
// turns or a setting changes), the filter (A) and indirect visibility (V), and change N and the low-resolution factor.
// With an environment map, PRT's shadowed environment light (the default shadowed transport, cached or baked on
// entry) is added to the frame on the GPU (passes/compose.h) instead of the raster renderer's unshadowed SH irradiance, as `render --method rsm` does. Like every view
// file it is compiled only with the viewer (BOUNCE_VIEWER, src/CMakeLists.txt).
#include <math.h>
#include <stdlib.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "app/view.h"
#include "core/log.h"
#include "passes/compose.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"
#include "passes/rsm.h"
#include "passes/rsm_temporal.h"

typedef struct view_rsm {
    rsm_renderer r;
    rsm_temporal temporal;     // the accumulation of the indirect light over frames (T toggles it)
    bool temporal_on;
    bool indirect;
    char recomputed_name[32];
    bool prt_env;              // an environment map: PRT's environment light is added
    prt_renderer prt;
    sh_coeffs map_light;       // the map's coefficients in its own frame
    compose_add compose;
} view_rsm;

static void destroy(view_shared *v, void *state);

// PRT's environment light for the scene: shadowed transport at the default order (cache or bake), light only. The
// cache file is the prt mode's and render --method rsm's (one file per transport serves every order up to its own).
static bn_result create_prt(view_shared *v, view_rsm *s)
{
    prt_settings ps;
    prt_settings_default(&ps, PRT_SHADOWED);
    int order = ps.order;
    prt_data d = {0};
    bn_result r = prt_load_or_bake(v->ctx, v->scene, &ps, NULL, &d, NULL);
    if (!r) r = prt_renderer_create(v->ctx, &d, &(prt_render_settings){.width = v->width, .height = v->height, .order = order,
                                                                       .timer_slots = v->frames_in_flight, .light_only = true}, &s->prt);
    prt_data_free(&d);
    if (!r) r = prt_lighting_project(v->ctx, v->light_env, order, &s->map_light);
    if (!r) r = compose_add_create(v->ctx, v->width, v->height, &s->compose);
    if (r) { // nothing half-made stays behind (a later map switch may try again)
        prt_renderer_destroy(v->ctx, &s->prt);
        compose_add_destroy(v->ctx, &s->compose);
    }
    return r;
}

static bn_result create(view_shared *v, void **state)
{
    view_rsm *s = bn_xcalloc(1, sizeof *s);
    rsm_settings rs = {.width = v->width, .height = v->height, .rsm_size = RSM_DEFAULT_SIZE, .samples = RSM_DEFAULT_SAMPLES,
                       .r_max = RSM_DEFAULT_RMAX, .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES,
                       .direct = {.shadow_size = 1024, .pcf_radius = 1}, .timer_slots = v->frames_in_flight,
                       .store_indirect = true}; // the temporal pass reads the frame's indirect layer
    s->prt_env = v->env->present;
    rs.direct.no_ambient = s->prt_env;
    rs.direct.gltf = view_brdf_gltf(v); // glossy receivers as render --method rsm --brdf picks them (docs/rsm.md)
    bn_result r = rsm_create(v->ctx, v->gs, &rs, &s->r);
    if (!r) r = raster_prepare_ibl(v->ctx, &s->r.direct, v->light_env);
    if (!r) r = rsm_temporal_create(v->ctx, &(rsm_temporal_desc){.name = "view.temporal", .width = v->width, .height = v->height}, &s->temporal);
    if (!r && s->prt_env) r = create_prt(v, s);
    if (r) {
        destroy(v, s);
        return r;
    }
    s->indirect = true;
    s->temporal_on = true;
    *state = s;
    return BN_OK;
}

static void destroy(view_shared *v, void *state)
{
    view_rsm *s = state;
    rsm_temporal_destroy(v->ctx, &s->temporal);
    rsm_destroy(v->ctx, &s->r);
    prt_renderer_destroy(v->ctx, &s->prt);
    compose_add_destroy(v->ctx, &s->compose);
    free(s);
}

static bn_result resize(view_shared *v, void *state)
{
    view_rsm *s = state;
    bn_result r = rsm_resize(v->ctx, &s->r, v->width, v->height);
    if (!r) r = rsm_temporal_resize(v->ctx, &s->temporal, v->width, v->height);
    if (!r && s->prt_env) r = prt_renderer_resize(v->ctx, &s->prt, v->width, v->height);
    if (!r && s->prt_env) r = compose_add_resize(v->ctx, &s->compose, v->width, v->height);
    return r;
}

// The filter and the visibility as render's options spell them (--filter none|atrous:N, --visibility MODE:K).
static void filter_name(const rsm_settings *rs, char *buf, size_t size)
{
    if (rs->filter == RSM_FILTER_ATROUS) snprintf(buf, size, "atrous:%u", rs->filter_passes);
    else snprintf(buf, size, "none");
}

static void visibility_name(const rsm_settings *rs, char *buf, size_t size)
{
    static const char *const names[] = {[RSM_VISIBILITY_NONE] = "none", [RSM_VISIBILITY_RSM] = "rsm",
                                        [RSM_VISIBILITY_SCREEN] = "screen", [RSM_VISIBILITY_BOTH] = "both"};
    if (rs->visibility == RSM_VISIBILITY_NONE || rs->visibility > RSM_VISIBILITY_BOTH) snprintf(buf, size, "none");
    else snprintf(buf, size, "%s:%u", names[rs->visibility], rs->vis_steps);
}

static void record(view_shared *v, void *state, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    view_rsm *s = state;
    rsm_renderer *r = &s->r;
    if (v->lights_changed) r->maps_dirty = true;
    if (r->maps_dirty) rsm_temporal_reset(&s->temporal); // the indirect light changed everywhere: no history holds
    if (v->env_replaced) {
        // Another map: PRT's environment light for it (made on first need), or the SH term when there is none.
        bool want = v->env->present;
        if (want && !s->prt.shade.pipeline && create_prt(v, s) != BN_OK) want = false;
        else if (want && prt_lighting_project(v->ctx, v->light_env, s->prt.settings.order, &s->map_light) != BN_OK) want = false;
        s->prt_env = want;
        r->direct.settings.no_ambient = want;
        if (raster_prepare_ibl(v->ctx, &r->direct, v->light_env)) log_warn("view: the new map could not be prefiltered");
    }
    rsm_frame_begin(v->ctx, r, cmd);
    bool temporal = s->indirect && s->temporal_on;
    if (temporal) rsm_temporal_frame_begin(&s->temporal, r); // this frame's turn of the pattern
    rsm_record_direct(v->ctx, cmd, r, v->gs, v->env, cam);
    if (s->indirect) {
        rsm_record_maps(v->ctx, cmd, r, v->gs);
        rsm_record_gather(v->ctx, cmd, r, cam);
    }
    if (temporal) rsm_temporal_record(v->ctx, cmd, &s->temporal, r, cam);
    out->hdr = temporal ? &s->temporal.out : s->indirect ? &r->hdr : &r->direct.hdr;
    if (s->prt_env) {
        sh_coeffs world;
        prt_lighting_prepare(&s->map_light, v->env->rotation, &(sh_window){SH_WINDOW_NONE, 0}, &world);
        prt_renderer_set_lighting(&s->prt, &world);
        gpu_timer_frame_begin(v->ctx, &s->prt.timer, cmd);
        prt_record(v->ctx, cmd, &s->prt, v->gs, v->env, cam);
        compose_add_record(v->ctx, cmd, &s->compose, out->hdr, &s->prt.hdr);
        out->hdr = &s->compose.out;
    }
    out->albedo = &r->direct.gb.albedo;
    out->normal = &r->direct.gb.normal;
    out->emissive = &r->direct.gb.emissive;
    int n = 0;
    for (int i = 0; i < RASTER_SCOPE_COUNT && n < VIEW_MAX_TIMINGS; i++)
        out->timing_names[n] = raster_scope_names[i], out->timing_ms[n++] = gpu_timer_ms(&r->direct.timer, i);
    for (int i = 0; s->indirect && i < RSM_SCOPE_COUNT && n < VIEW_MAX_TIMINGS; i++) {
        if (r->settings.lowres <= 1 && (i == RSM_UPSAMPLE || i == RSM_RECOMPUTE)) continue;
        if (i == RSM_TEMPORAL && !s->temporal_on) continue;
        out->timing_names[n] = rsm_scope_names[i], out->timing_ms[n++] = gpu_timer_ms(&r->timer, i);
    }
    if (s->indirect && r->settings.lowres > 1 && n < VIEW_MAX_TIMINGS) {
        // The share of pixels the last completed frame gathered exactly (the title prints it like a timing).
        snprintf(s->recomputed_name, sizeof s->recomputed_name, "N %u F %u recomputed%%", r->settings.samples, r->settings.lowres);
        out->timing_names[n] = s->recomputed_name, out->timing_ms[n++] = 100.0 * r->recomputed_fraction;
    }
    for (int i = 0; s->prt_env && i < PRT_SCOPE_COUNT && n < VIEW_MAX_TIMINGS; i++)
        out->timing_names[n] = prt_scope_names[i], out->timing_ms[n++] = gpu_timer_ms(&s->prt.timer, i);
    out->timing_count = n;
    char filter[24], vis[24];
    filter_name(&r->settings, filter, sizeof filter);
    visibility_name(&r->settings, vis, sizeof vis);
    snprintf(out->status, sizeof out->status, "indirect %s N %u F %u rotation %s temporal %s sampling %s filter %s visibility %s "
             "receivers %s%s", s->indirect ? "on" : "off", r->settings.samples, r->settings.lowres, r->settings.rotate ? "on" : "off",
             s->temporal_on ? "on" : "off", r->settings.sampling == RSM_SAMPLING_FLUX ? "flux" : "pattern", filter, vis,
             r->direct.settings.gltf ? "gltf" : "lambert", s->prt_env ? " + PRT environment light" : "");
}

static void turn_lights(view_shared *v, float yaw_deg, float pitch_deg)
{
    for (uint32_t i = 0; i < v->scene->light_count; i++)
        if (v->scene->lights[i].type != SCENE_LIGHT_POINT)
            rsm_turn_light(&v->scene->lights[i], yaw_deg * (float)(M_PI / 180), pitch_deg * (float)(M_PI / 180));
    v->lights_changed = true;
}

static bool key_apply(view_shared *v, void *state, int glfw_key, int mods)
{
    view_rsm *s = state;
    rsm_settings *rs = &s->r.settings;
    float step = (mods & GLFW_MOD_SHIFT) ? 1.0f : 5.0f;
    switch (glfw_key) {
    case GLFW_KEY_T: s->temporal_on = !s->temporal_on; return true;
    case GLFW_KEY_J: turn_lights(v, step, 0); return true;
    case GLFW_KEY_L: turn_lights(v, -step, 0); return true;
    case GLFW_KEY_I: turn_lights(v, 0, step); return true;
    case GLFW_KEY_K: turn_lights(v, 0, -step); return true;
    case GLFW_KEY_G:
        s->indirect = !s->indirect;
        s->r.maps_dirty = true;
        return true;
    case GLFW_KEY_P: rs->rotate = !rs->rotate; return true;
    case GLFW_KEY_N:
    case GLFW_KEY_M: {
        uint32_t n = glfw_key == GLFW_KEY_N ? rs->samples / 2 : rs->samples * 2;
        if (n < 1) n = 1;
        if (n > RSM_MAX_SAMPLES) n = RSM_MAX_SAMPLES;
        rsm_configure(v->ctx, &s->r, n, rs->r_max, rs->paper_weights, rs->rsm_size, rs->lowres);
        return true;
    }
    case GLFW_KEY_X: { // render --sampling pattern|flux (docs/rsm.md "Importance sampling")
        uint32_t next = rs->sampling == RSM_SAMPLING_FLUX ? RSM_SAMPLING_PATTERN : RSM_SAMPLING_FLUX;
        if (next == RSM_SAMPLING_FLUX && rs->visibility != RSM_VISIBILITY_NONE) { // as render refuses the two together
            log_info("rsm view: flux sampling does not apply with indirect visibility (V back to none first)");
            return false; // nothing changed: the history stays
        }
        if (rsm_set_sampling(v->ctx, &s->r, next) == BN_OK)
            log_info("rsm view: sampling %s", next == RSM_SAMPLING_FLUX ? "flux (pattern + flux importance sampling)" : "pattern");
        return true;
    }
    case GLFW_KEY_A: { // render --filter: the defaults (atrous:2) <-> none (docs/rsm.md "Clean images")
        uint32_t next = rs->filter == RSM_FILTER_ATROUS ? RSM_FILTER_NONE : RSM_FILTER_ATROUS;
        if (rsm_set_filter(v->ctx, &s->r, next, RSM_DEFAULT_FILTER_PASSES) == BN_OK) {
            char name[24];
            filter_name(rs, name, sizeof name);
            log_info("rsm view: filter %s", name);
        }
        return true;
    }
    case GLFW_KEY_V: { // render --visibility: none -> rsm -> screen -> both -> none, K the default (docs/rsm.md "Indirect visibility")
        uint32_t next = rs->visibility >= RSM_VISIBILITY_BOTH ? RSM_VISIBILITY_NONE : rs->visibility + 1;
        if (rs->sampling == RSM_SAMPLING_FLUX) { // as render refuses it: the flux-drawn texels have no visibility yet
            log_info("rsm view: visibility does not apply with flux sampling (X back to pattern first)");
            return false; // nothing changed: the history stays
        }
        if (rsm_set_visibility(&s->r, next, RSM_DEFAULT_VIS_STEPS) == BN_OK) {
            char name[24];
            visibility_name(rs, name, sizeof name);
            log_info("rsm view: visibility %s", name);
        }
        return true;
    }
    case GLFW_KEY_F: {
        uint32_t f = rs->lowres >= 8 ? 1 : rs->lowres * 2;
        rsm_configure(v->ctx, &s->r, rs->samples, rs->r_max, rs->paper_weights, rs->rsm_size, f);
        return true;
    }
    default: return false;
    }
}

// Every key of this mode changes the indirect light's estimator or its lights: the history starts afresh, and so does
// the pattern's sequence (the frames after a key are render --temporal F's, F the frames since the key).
static bool key(view_shared *v, void *state, int glfw_key, int mods)
{
    view_rsm *s = state;
    bool used = key_apply(v, state, glfw_key, mods);
    if (used) rsm_temporal_restart(&s->temporal, &s->r);
    return used;
}

static void set_flags(void *state, bool shadows, bool direct)
{
    view_rsm *s = state;
    s->r.direct.settings.no_shadows = !shadows;
    s->r.direct.settings.no_direct = !direct;
    s->r.direct.shadows_dirty = true;
}

const view_mode view_mode_rsm = {
    .name = "rsm",
    .keys = "I/K, J/L turn the spot and directional lights (shift: 1 degree, else 5), G indirect light on/off,\n"
            "       P per-pixel pattern rotation, N/M halve/double the samples, F cycles the low-resolution factor 1/2/4/8,\n"
            "       X sampling pattern / flux (importance sampling by the texels' flux), T temporal accumulation on/off,\n"
            "       A filter atrous:2 (the default) / none, V indirect visibility none -> rsm -> screen -> both (K 3; not with flux)",
    .create = create,
    .destroy = destroy,
    .resize = resize,
    .record = record,
    .key = key,
    .set_flags = set_flags,
};
