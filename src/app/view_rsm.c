// Viewer mode "rsm": the foundation renderer plus one bounce from reflective shadow maps (passes/rsm.h). The
// mode's keys turn the spot and directional lights (the RSM and the shadow maps follow), toggle the indirect
// light, the pattern rotation, and change N and the low-resolution factor. The keys are GLFW's, so the file is
// compiled only with the viewer (BOUNCE_VIEWER).
#ifdef BOUNCE_HAVE_VIEWER
#include <math.h>
#include <stdlib.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "app/view.h"
#include "passes/rsm_eval.h"

typedef struct view_rsm {
    rsm_renderer r;
    bool indirect;
    char recomputed_name[32];
} view_rsm;

static bn_result create(view_shared *v, void **state)
{
    view_rsm *s = bn_xcalloc(1, sizeof *s);
    rsm_settings rs = {.width = v->width, .height = v->height, .rsm_size = RSM_DEFAULT_SIZE, .samples = RSM_DEFAULT_SAMPLES,
                       .r_max = RSM_DEFAULT_RMAX, .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES,
                       .direct = {.shadow_size = 1024, .pcf_radius = 1}, .timer_slots = v->frames_in_flight};
    bn_result r = rsm_create(v->ctx, v->gs, &rs, &s->r);
    if (r) {
        free(s);
        return r;
    }
    s->indirect = true;
    *state = s;
    return BN_OK;
}

static void destroy(view_shared *v, void *state)
{
    view_rsm *s = state;
    rsm_destroy(v->ctx, &s->r);
    free(s);
}

static bn_result resize(view_shared *v, void *state)
{
    view_rsm *s = state;
    return rsm_resize(v->ctx, &s->r, v->width, v->height);
}

static void record(view_shared *v, void *state, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    view_rsm *s = state;
    rsm_renderer *r = &s->r;
    if (v->lights_changed) r->maps_dirty = true;
    rsm_frame_begin(v->ctx, r, cmd);
    rsm_record_direct(v->ctx, cmd, r, v->gs, v->env, cam);
    if (s->indirect) {
        rsm_record_maps(v->ctx, cmd, r, v->gs);
        rsm_record_gather(v->ctx, cmd, r, cam);
    }
    out->hdr = s->indirect ? &r->hdr : &r->direct.hdr;
    out->albedo = &r->direct.gb.albedo;
    out->normal = &r->direct.gb.normal;
    out->emissive = &r->direct.gb.emissive;
    int n = 0;
    for (int i = 0; i < RASTER_SCOPE_COUNT && n < VIEW_MAX_TIMINGS; i++)
        out->timing_names[n] = raster_scope_names[i], out->timing_ms[n++] = gpu_timer_ms(&r->direct.timer, i);
    for (int i = 0; s->indirect && i < RSM_SCOPE_COUNT && n < VIEW_MAX_TIMINGS; i++) {
        if (r->settings.lowres <= 1 && (i == RSM_UPSAMPLE || i == RSM_RECOMPUTE)) continue;
        out->timing_names[n] = rsm_scope_names[i], out->timing_ms[n++] = gpu_timer_ms(&r->timer, i);
    }
    if (s->indirect && r->settings.lowres > 1 && n < VIEW_MAX_TIMINGS) {
        // The share of pixels the last completed frame gathered exactly (the title prints it like a timing).
        snprintf(s->recomputed_name, sizeof s->recomputed_name, "N %u F %u recomputed%%", r->settings.samples, r->settings.lowres);
        out->timing_names[n] = s->recomputed_name, out->timing_ms[n++] = 100.0 * r->recomputed_fraction;
    }
    out->timing_count = n;
}

static void turn_lights(view_shared *v, float yaw_deg, float pitch_deg)
{
    for (uint32_t i = 0; i < v->scene->light_count; i++)
        if (v->scene->lights[i].type != SCENE_LIGHT_POINT)
            rsm_turn_light(&v->scene->lights[i], yaw_deg * (float)(M_PI / 180), pitch_deg * (float)(M_PI / 180));
    v->lights_changed = true;
}

static bool key(view_shared *v, void *state, int glfw_key, int mods)
{
    view_rsm *s = state;
    rsm_settings *rs = &s->r.settings;
    float step = (mods & GLFW_MOD_SHIFT) ? 1.0f : 5.0f;
    switch (glfw_key) {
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
    case GLFW_KEY_F: {
        uint32_t f = rs->lowres >= 8 ? 1 : rs->lowres * 2;
        rsm_configure(v->ctx, &s->r, rs->samples, rs->r_max, rs->paper_weights, rs->rsm_size, f);
        return true;
    }
    default: return false;
    }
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
            "       P per-pixel pattern rotation, N/M halve/double the samples, F cycles the low-resolution factor 1/2/4/8",
    .create = create,
    .destroy = destroy,
    .resize = resize,
    .record = record,
    .key = key,
    .set_flags = set_flags,
};
#endif
